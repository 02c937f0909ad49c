"""The FMI 3.0 builds of the vehicle FMUs (fmus/<name>_fmi3/) and the vehicle system on them
(ssp_configs/vehicle_fmi3.ssp).

Each FMI 3.0 FMU is the same C model (fmus/<name>/sources/) compiled with the FMI 3.0 layer
fmus/common/fmi3_cs.c instead of fmi2_cs.c, so every result must be the FMI 2.0 one bit for
bit: any difference is a bug in one of the two layers or in rtcosim's FMI 3 path. Checked
here: the builds validate and declare the FMI 2.0 interface (Float64/Int32/Boolean for
Real/Integer/Boolean, same value references, units, start values), each FMU pair driven
through fmpy gives identical values step by step (so the layers agree without rtcosim in
between), the FMI 3 FMU states restore exactly, and the double lane change through rtcosim
(in-process and through `rtcosim run --out`) gives identical signals on both systems.
"""
from __future__ import annotations

import importlib.util
import math
import os
import struct
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from orchestrator.engine.scenario import load_scenario
from orchestrator.run import Observer, RunOptions, ScenarioCheck, load_plan, run_plan

from fmpy import extract, read_model_description  # noqa: E402
from fmpy.fmi1 import FMICallException  # noqa: E402
from fmpy.fmi2 import FMU2Slave  # noqa: E402
from fmpy.fmi3 import FMU3Slave  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
BUILD = ROOT / "build" / "fmus"
NAMES = ("chassis", "powertrain", "brake", "steering", "driver", "track", "esc")
SSP2, SSP3 = ROOT / "ssp_configs" / "vehicle.ssp", ROOT / "ssp_configs" / "vehicle_fmi3.ssp"
DLC = ROOT / "ssp_configs" / "scenarios" / "double_lane_change.json"
SYSTEM_OUTPUTS = ("x", "y", "vx", "vy", "ax", "ay", "yaw_rate", "engine_speed", "gear")


def _generate_module():
    s = importlib.util.spec_from_file_location("rtcosim_fmus_generate_fmi3", ROOT / "fmus" / "generate.py")
    gen = importlib.util.module_from_spec(s)
    s.loader.exec_module(gen)
    return gen


@pytest.fixture(scope="module")
def built() -> dict:
    """`rtcosim build`: every FMU of fmus/ (both versions) and every system of ssp_configs/."""
    from orchestrator.fmubuild import build_tree

    paths = {p.name: p for p in build_tree(ROOT)}
    for name in NAMES:
        assert f"{name}.fmu" in paths and f"{name}_fmi3.fmu" in paths, sorted(paths)
    assert "vehicle.ssp" in paths and "vehicle_fmi3.ssp" in paths, sorted(paths)
    return paths


# --------------------------------------------------------------------------- the builds


def test_every_fmi3_fmu_validates_and_has_the_fmi2_interface(built):
    from fmpy.validation import validate_fmu

    types = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean"}
    for name in NAMES:
        path3 = built[f"{name}_fmi3.fmu"]
        assert validate_fmu(str(path3)) == [], name
        md2, md3 = read_model_description(built[f"{name}.fmu"]), read_model_description(path3)
        assert md3.fmiVersion == "3.0" and md2.fmiVersion == "2.0"
        cs = md3.coSimulation
        # (fmpy reads canGetAndSetFMUState into the FMI 2 spelling canGetAndSetFMUstate)
        assert cs.modelIdentifier == name and cs.canGetAndSetFMUstate and cs.canSerializeFMUstate, name
        assert md3.instantiationToken == md2.guid, name
        assert md3.defaultExperiment.stepSize == md2.defaultExperiment.stepSize
        v2 = {v.name: v for v in md2.modelVariables}
        v3 = {v.name: v for v in md3.modelVariables}
        time = v3.pop("time")
        assert (time.causality, time.type, int(time.valueReference)) == ("independent", "Float64", len(v2)), name
        assert v3.keys() == v2.keys(), name
        for n, a in v2.items():
            b = v3[n]
            assert types[a.type] == b.type, (name, n)
            for attr in ("valueReference", "causality", "variability", "initial", "start", "unit", "min", "max",
                         "description"):
                assert getattr(a, attr) == getattr(b, attr), (name, n, attr)
        units2 = {u.name: (u.baseUnit.factor, u.baseUnit.offset) for u in md2.unitDefinitions}
        units3 = {u.name: (u.baseUnit.factor, u.baseUnit.offset) for u in md3.unitDefinitions}
        assert units3 == {**units2, "s": (1.0, 0.0)}, name
        assert sorted(int(u.variable.valueReference) for u in md3.outputs) == sorted(
            int(u.variable.valueReference) for u in md2.outputs)


def test_generated_fmi3_files_are_current_and_checked(monkeypatch, capsys):
    """fmus/<name>_fmi3/ and ssp_configs/vehicle_fmi3/ are generated; --check catches a stale one."""
    gen = _generate_module()
    files = gen.expected_files()
    rel = {str(p.relative_to(ROOT)) for p in files}
    for name in NAMES:
        assert {f"fmus/{name}_fmi3/modelDescription.xml", f"fmus/{name}_fmi3/build.json"} <= rel
        assert f"ssp_configs/vehicle_fmi3/{name}.ssv" in rel
    assert {"ssp_configs/vehicle_fmi3/SystemStructure.ssd", "ssp_configs/vehicle_fmi3/inputs.ssv",
            "ssp_configs/vehicle_fmi3/tyre_205_55R16.tir"} <= rel
    assert gen.main(["--check"]) == 0
    target = ROOT / "fmus" / "brake_fmi3" / "modelDescription.xml"
    monkeypatch.setattr(gen, "expected_files", lambda: {**files, target: files[target] + "<!-- changed -->\n"})
    capsys.readouterr()
    assert gen.main(["--check"]) == 1
    assert "stale: fmus/brake_fmi3/modelDescription.xml" in capsys.readouterr().out


def test_the_fmi3_system_is_the_vehicle_with_other_fmus():
    """Same connectors, connections, rates, base step and data files; only the name and the
    component sources differ."""
    d2, d3 = ROOT / "ssp_configs" / "vehicle", ROOT / "ssp_configs" / "vehicle_fmi3"
    ssd2, ssd3 = (d / "SystemStructure.ssd" for d in (d2, d3))
    text3 = ssd3.read_text()
    for name in NAMES:
        assert f'source="resources/{name}_fmi3.fmu"' in text3
        text3 = text3.replace(f"resources/{name}_fmi3.fmu", f"resources/{name}.fmu")
    text3 = (text3.replace('name="vehicle_fmi3"', 'name="vehicle"')
             .replace(": the FMI 3.0 builds of the FMUs -->", " -->").replace(" (FMI 3.0 builds of the FMUs)", ""))
    assert text3 == ssd2.read_text()
    data2 = sorted(p.name for p in d2.iterdir() if p.suffix in (".ssv", ".tir"))
    assert data2 == sorted(p.name for p in d3.iterdir() if p.suffix in (".ssv", ".tir"))
    for n in data2:
        assert (d3 / n).read_bytes() == (d2 / n).read_bytes(), n


def test_rtcosim_info_shows_fmi3_for_every_component(built):
    proc = subprocess.run([sys.executable, "-m", "io_clients.cli", "info", str(SSP3)], capture_output=True,
                          text=True, cwd=ROOT, timeout=120)
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.splitlines()
    head = lines.index("components:") + 1
    assert lines[head].split()[:3] == ["name", "FMI", "model"]
    rows = [line.split() for line in lines[head + 1:lines.index("", head)]]
    assert sorted(r[0] for r in rows) == sorted(NAMES)
    assert all(r[1] == "3.0" and r[2] == r[0] for r in rows), rows


# --------------------------------------------------------------------------- the two layers, through fmpy

K = 400  # steps per FMU (0.4 s at 1 ms, 0.8 s at 2 ms)


def _stimulus(name: str, k: int) -> dict:
    """Inputs at step k: enough to move every model (braking into ABS, shifting, steering)."""
    if name == "chassis":
        d = 0.04 * math.sin(0.01 * k)
        torque = 400.0 if k > 200 else 0.0
        return {"delta_fl": d, "delta_fr": d, "mu": 0.8 if k > 100 else 1.0,
                **{f"brake_torque_{w}": torque for w in ("fl", "fr", "rl", "rr")}}
    if name == "powertrain":
        omega = (10.0 + 0.02 * k) / 0.307
        return {"throttle": min(1.0, k / 100.0), "omega_rl": omega, "omega_rr": omega,
                "gear_selector": 3 if k < 350 else 2}
    if name == "brake":
        vx = 25.0 - 0.01 * k
        slip = 0.7 if 150 < k < 250 else 1.0
        return {"pedal_force": min(1500.0, 20.0 * k), "vx": vx, "abs_enabled": k < 300,
                **{f"omega_{w}": vx / 0.307 * slip for w in ("fl", "fr", "rl", "rr")}}
    if name == "steering":
        return {"steering_wheel_angle": 0.5 * math.sin(0.02 * k), "vx": 15.0,
                "rack_force": 1000.0 * math.sin(0.02 * k)}
    if name == "track":  # a car driving through the entry gate and drifting out of it
        x, y = 5.0 + 0.05 * k, 0.002 * k
        return {"corner_x_fl": x + 4.6, "corner_y_fl": y + 0.89, "corner_x_fr": x + 4.6, "corner_y_fr": y - 0.89,
                "corner_x_rl": x, "corner_y_rl": y + 0.89, "corner_x_rr": x, "corner_y_rr": y - 0.89}
    if name == "esc":  # oversteer, then braking, then wheel spin
        return {"esc_enabled": True, "vx": 20.0, "yaw_rate": 0.5 * math.sin(0.02 * k), "ay": 3.0,
                "delta_mean": 0.01, "p_master": 30.0 if 200 < k < 300 else 0.0,
                **{f"omega_{w}": 20.0 / 0.305 * (1.2 if (w[0] == "r" and k > 300) else 1.0)
                   for w in ("fl", "fr", "rl", "rr")}}
    return {"throttle_in": 0.3, "brake_in": 50.0 if k > 300 else 0.0, "steering_in": 0.1 * math.sin(0.01 * k),
            "x": 0.02 * k, "vx": 20.0}


PARAMS = {"chassis": {"vx0": 20.0}, "powertrain": {"v0": 10.0}, "brake": {}, "steering": {}, "driver": {},
          "track": {}, "esc": {}}


class _Pair:
    """One FMU as FMI 2.0 and as FMI 3.0 instance (fmpy), set and read the same way."""

    def __init__(self, built, name, tmp):
        self.name = name
        self.md2, self.md3 = (read_model_description(built[f]) for f in (f"{name}.fmu", f"{name}_fmi3.fmu"))
        self.vars = {v.name: v for v in self.md2.modelVariables}
        self.by_type = {t: [int(v.valueReference) for v in self.md2.modelVariables if v.type == t]
                        for t in ("Real", "Integer", "Boolean")}
        self.step = float(self.md2.defaultExperiment.stepSize)
        self.log3: list[tuple[int, str]] = []
        d2 = extract(str(built[f"{name}.fmu"]), os.path.join(tmp, f"{name}2"))
        d3 = extract(str(built[f"{name}_fmi3.fmu"]), os.path.join(tmp, f"{name}3"))
        self.f2 = FMU2Slave(guid=self.md2.guid, unzipDirectory=d2, modelIdentifier=name, instanceName=name)
        self.f3 = FMU3Slave(guid=self.md3.instantiationToken, unzipDirectory=d3, modelIdentifier=name,
                            instanceName=name)
        self.f2.instantiate()
        self.f3.instantiate(logMessage=lambda env, status, cat, msg: self.log3.append((status, msg.decode())))

    def init(self, params):
        self.f2.setupExperiment(startTime=0.0)
        self.f2.enterInitializationMode()
        self.f3.enterInitializationMode(startTime=0.0)
        self.set(params)
        self.f2.exitInitializationMode()
        self.f3.exitInitializationMode()

    def set(self, values: dict):
        for n, value in values.items():
            v = self.vars[n]
            vr = [int(v.valueReference)]
            if v.type == "Real":
                self.f2.setReal(vr, [value]), self.f3.setFloat64(vr, [value])
            elif v.type == "Integer":
                self.f2.setInteger(vr, [value]), self.f3.setInt32(vr, [value])
            else:
                self.f2.setBoolean(vr, [value]), self.f3.setBoolean(vr, [value])

    def values2(self):
        r, i, b = (self.by_type[t] for t in ("Real", "Integer", "Boolean"))
        return (np.array(self.f2.getReal(r)), self.f2.getInteger(i), [bool(x) for x in self.f2.getBoolean(b)])

    def values3(self):
        r, i, b = (self.by_type[t] for t in ("Real", "Integer", "Boolean"))
        return (np.array(self.f3.getFloat64(r)), self.f3.getInt32(i), [bool(x) for x in self.f3.getBoolean(b)])

    def free(self):
        for f in (self.f2, self.f3):
            try:
                f.terminate()
            except FMICallException:  # not initialized (or failed): terminate is not allowed there
                pass
            f.freeInstance()


def _same(a, b) -> bool:
    return a[0].tobytes() == b[0].tobytes() and list(a[1]) == list(b[1]) and list(a[2]) == list(b[2])


@pytest.mark.parametrize("name", NAMES)
def test_fmi2_and_fmi3_layers_give_identical_values_step_by_step(built, name, tmp_path):
    p = _Pair(built, name, str(tmp_path))
    try:
        p.init(PARAMS[name])
        assert _same(p.values2(), p.values3()), "after initialization"
        first = b = p.values3()
        for k in range(K):
            p.set(_stimulus(name, k))
            t = k * p.step
            p.f2.doStep(t, p.step)
            ev, term, early, last = p.f3.doStep(t, p.step)
            assert (ev, term, early, last) == (False, False, False, t + p.step)
            a, b = p.values2(), p.values3()
            assert _same(a, b), f"{name}: step {k}: FMI 2 and FMI 3 differ"
            assert p.f3.getFloat64([len(p.vars)]) == [t + p.step]  # the independent variable time
        changed = int(np.sum(b[0] != first[0]))
        assert changed >= 5, f"{name}: the stimulus moved only {changed} values"
    finally:
        p.free()


def test_fmi3_fmu_state_restores_and_serializes_exactly(built, tmp_path):
    p = _Pair(built, "brake", str(tmp_path))  # ABS state machine, pressures, timers: a rich state
    try:
        p.init({})
        f3 = p.f3

        def run(k0, k1):
            out = []
            for k in range(k0, k1):
                p.set(_stimulus("brake", k))
                f3.doStep(k * p.step, p.step)
                out.append(p.values3())
            return out

        run(0, 140)
        state = f3.getFMUState()
        blob = f3.serializeFMUState(state)
        ref = run(140, 320)  # through the ABS cycles and the switch-off
        assert len({tuple(v[1][:4]) for v in ref}) > 2  # the ABS valve states moved
        f3.setFMUState(state)
        assert all(_same(a, b) for a, b in zip(run(140, 320), ref)), "restored state differs"
        restored = f3.deserializeFMUState(blob)
        f3.setFMUState(restored)
        assert all(_same(a, b) for a, b in zip(run(140, 320), ref)), "deserialized state differs"
        f3.freeFMUState(restored)
        f3.freeFMUState(state)
        bad = bytearray(blob)
        bad[:4] = struct.pack("<I", 0x53435452)  # the FMI 2 layer's magic: not an FMI 3 state of this FMU
        with pytest.raises(FMICallException):
            f3.deserializeFMUState(bytes(bad))
        assert any("not a state of brake" in m for _, m in p.log3)
    finally:
        p.free()


def test_fmi3_layer_refuses_what_the_fmi2_layer_refuses(built, tmp_path):
    p = _Pair(built, "chassis", str(tmp_path))
    try:
        f3, v = p.f3, p.vars
        out_vr = int(v["vx"].valueReference)
        with pytest.raises(FMICallException):
            f3.setFloat64([out_vr], [1.0])  # an output
        assert any("vx is not an input or parameter" in m for _, m in p.log3)
        f3.enterInitializationMode(startTime=0.0)
        f3.setFloat64([int(v["m_sprung"].valueReference)], [-1.0])
        with pytest.raises(FMICallException):
            f3.exitInitializationMode()
        assert any(status == 3 and "m_sprung" in m for status, m in p.log3), p.log3
        f3.reset()
        p.log3.clear()
        f3.enterInitializationMode(startTime=0.0)
        f3.exitInitializationMode()
        with pytest.raises(FMICallException):
            f3.setFloat64([int(v["vx0"].valueReference)], [3.0])  # fixed, after initialization
        with pytest.raises(FMICallException):
            f3.getFloat64([0, 1], nValues=3)  # no arrays
        with pytest.raises(FMICallException):
            f3.getFloat32([0])  # no Float32 variables
        assert f3.getFloat32([]) == []
    finally:
        p.free()
    # a wrong instantiationToken and event mode are refused at instantiation, with a message
    md3 = read_model_description(built["chassis_fmi3.fmu"])
    d3 = extract(str(built["chassis_fmi3.fmu"]), str(tmp_path / "again"))
    for token, event_mode, words in (("{00000000-0000-0000-0000-000000000000}", False, "does not match"),
                                     (md3.instantiationToken, True, "no event mode")):
        log = []
        f = FMU3Slave(guid=token, unzipDirectory=d3, modelIdentifier="chassis", instanceName="c")
        with pytest.raises(Exception, match="instantiate"):
            f.instantiate(eventModeUsed=event_mode, logMessage=lambda e, s, c, m: log.append(m.decode()))
        assert any(words in m for m in log), log
        f.freeLibrary()


# --------------------------------------------------------------------------- the system, through rtcosim


class _Rows(Observer):
    """Every recorded tick's whole store."""

    def __init__(self):
        self.ticks, self.f64, self.i64 = [], [], []

    def on_rows(self, ticks, f64, i64):
        self.ticks.append(ticks.copy())
        self.f64.append(f64.copy())
        self.i64.append(i64.copy())


def _run_dlc(ssp: Path) -> tuple:
    sc = load_scenario(str(DLC))
    params = {**sc.initial_inputs(), **dict(sc.initial)}
    plan = load_plan(str(ssp), stop_time=sc.stop_time, params=params)
    profiles = tuple((sig.name, tuple(pos), tuple(vals), hold) for sig, pos, vals, hold in sc.profiles(plan))
    rows, check = _Rows(), ScenarioCheck(sc, plan)
    result = run_plan(plan, RunOptions(stop_time=sc.stop_time, params=params, rtdb=False, workers=0,
                                       profiles=profiles, name=f"fmi3-test-{os.getpid()}"),
                      observers=[rows, check])
    assert result.end.reason == "stop", result.end
    f64, i64 = np.concatenate(rows.f64), np.concatenate(rows.i64)
    cols = {}
    for s in plan.signals:
        if s.store == 0:
            cols[s.name] = f64[:, s.slot].view(np.uint64)  # compared bit for bit
        elif s.store == 1:
            cols[s.name] = i64[:, s.slot]
    return plan, np.concatenate(rows.ticks), cols, check.results


def test_double_lane_change_is_bit_identical_on_fmi2_and_fmi3(built):
    plan2, ticks2, cols2, checks2 = _run_dlc(SSP2)
    plan3, ticks3, cols3, checks3 = _run_dlc(SSP3)
    assert {c.description.fmi_version for c in plan2.components} == {"2.0"}
    assert {c.description.fmi_version for c in plan3.components} == {"3.0"}
    assert len(ticks2) == plan2.n_end + 1 and np.array_equal(ticks2, ticks3)
    assert cols2.keys() == cols3.keys()
    for name in SYSTEM_OUTPUTS:
        assert np.array_equal(cols2[name], cols3[name]), name
    differ = [n for n in cols2 if not np.array_equal(cols2[n], cols3[n])]
    assert differ == [], f"{len(differ)} of {len(cols2)} signals differ: {differ[:10]}"
    # the run did something: the lane change happened, and both pass the scenario's checks
    y = cols3["y"].view(np.float64)
    assert y.max() > 3.0
    assert checks3 and all(ok for _, _, ok in checks3) and [v for _, v, _ in checks2] == [v for _, v, _ in checks3]


def test_rtcosim_run_writes_identical_csv_for_both_systems(built, tmp_path):
    """The CLI path: `rtcosim run SYSTEM --scenario ... --out` (one worker process, RTDB on)."""
    outs = []
    for ssp in (SSP2, SSP3):
        out = tmp_path / f"{ssp.stem}.csv"
        cmd = [sys.executable, "-m", "io_clients.cli", "run", str(ssp), "--scenario", str(DLC), "--out", str(out),
               "--name", f"fmi3-cli-{ssp.stem}-{os.getpid()}"]
        for s in SYSTEM_OUTPUTS + ("path_error", "brake_pressure", "abs_active"):
            cmd += ["--signals", s]
        proc = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT, timeout=120)
        assert proc.returncode == 0, proc.stdout + proc.stderr
        assert "FAIL" not in proc.stdout
        outs.append(out)
    a, b = (o.read_bytes() for o in outs)
    header = a.split(b"\n", 1)[0].decode().split(",")
    assert header[0] == "time" and set(SYSTEM_OUTPUTS) <= set(header)
    assert a.count(b"\n") == 8002  # header + ticks 0..8000
    assert a == b
