"""System-level tests of the example vehicle (ssp_configs/vehicle.ssp), run through rtcosim.

Every test here builds the system with ``orchestrator.run.load_plan`` and runs it with
``run_plan`` (or the ``rtcosim run`` command): the real FMUs, rtcosim's compiled tick
loop, its multi-rate stepping rules and its scenario profiles. Scenarios come from
ssp_configs/scenarios/ and their ``expect`` lists are evaluated by the engine
(``orchestrator.engine.scenario.evaluate``/``passes`` through ``ScenarioCheck``).

The physics checks compare the runs with closed-form results computed here from the
parameters the run actually used (the plan's parameter values: the .ssv sets, the .tir
binding and the scenario's ``initial``). Each tolerance is derived in the test from the
effects the closed form leaves out; none is taken from a run's output.
"""
from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from orchestrator.engine.scenario import evaluate, load_scenario, passes
from orchestrator.run import Observer, RunOptions, ScenarioCheck, load_plan, run_plan
from tests.test_vehicle_fmus import mf_fx0

ROOT = Path(__file__).resolve().parents[1]
SSP = ROOT / "ssp_configs" / "vehicle.ssp"
SSP_DIR = ROOT / "ssp_configs" / "vehicle"
SCENARIOS = ROOT / "ssp_configs" / "scenarios"
NAMES = ("driver", "chassis", "steering", "brake", "powertrain", "track", "esc")
W = ("fl", "fr", "rl", "rr")
# recorded in every run besides the system outputs
EXTRA = tuple(f"chassis.{q}_{w}" for q in ("omega", "Fz", "kappa", "Fx") for w in W) + (
    "chassis.energy", "chassis.driveline_inertia_rl", "powertrain.shifting", "powertrain.lockup",
    "powertrain.turbine_speed")


# --------------------------------------------------------------------------- running through rtcosim


@pytest.fixture(scope="session")
def vehicle() -> Path:
    """Build every FMU in fmus/ and pack ssp_configs/vehicle.ssp (what `rtcosim build` does)."""
    from orchestrator.fmubuild import build_tree

    build_tree(ROOT)
    assert SSP.exists()
    return SSP


class Recorder(Observer):
    """Collects chosen signals of every recorded tick (numpy columns)."""

    def __init__(self, names, every: int = 1):
        self.names, self.every = list(names), every
        self._t, self._ticks, self._cols = [], [], {n: [] for n in self.names}

    def on_start(self, db):
        self.catalog = db.catalog
        self.sig = {n: db.catalog.signal(n) for n in self.names}

    def on_rows(self, ticks, f64, i64):
        self._ticks.append(ticks.copy())
        self._t.append(self.catalog.start_time + ticks * self.catalog.base_step)
        for n, s in self.sig.items():
            self._cols[n].append((f64 if s.store == 0 else i64)[:, s.slot].astype(float))

    def columns(self) -> dict:
        return {"t": np.concatenate(self._t), "tick": np.concatenate(self._ticks),
                **{n: np.concatenate(c) for n, c in self._cols.items()}}


@dataclass
class Run:
    scenario: object
    plan: object
    result: object
    cols: dict
    checks: list

    def __getitem__(self, name):
        return self.cols[name]

    @property
    def t(self):
        return self.cols["t"]

    def i(self, time: float) -> int:
        """Index of the row at ``time``."""
        return int(np.argmin(np.abs(self.t - time)))

    def params(self, component: str) -> dict:
        """The parameter values the run used: FMU start values, overridden by the plan's sets."""
        comp = next(c for c in self.plan.components if c.name == component)
        out = {v.name: v.start for v in comp.description.variables if v.causality == "parameter"}
        out.update({var.name: value for var, value in comp.parameters})
        return out


def run_scenario(ssp: Path, scenario: str | Path, *, params: dict | None = None, stop_time: float | None = None,
                 workers: int = 0, signals=None, every: int = 1) -> Run:
    """Run a scenario file through rtcosim the way `rtcosim run SYSTEM --scenario FILE` does."""
    path = Path(scenario) if Path(scenario).is_absolute() else SCENARIOS / scenario
    sc = load_scenario(str(path))
    merged = {**sc.initial_inputs(), **dict(sc.initial), **(params or {})}
    stop = stop_time if stop_time is not None else sc.stop_time
    plan = load_plan(str(ssp), stop_time=stop, params=merged)
    profiles = tuple((sig.name, tuple(pos), tuple(vals), hold) for sig, pos, vals, hold in sc.profiles(plan))
    if signals is None:
        signals = [s.name for s in plan.signals if s.causality == "system_output"] + list(EXTRA)
        signals += [e.signal for e in sc.expect if e.signal not in signals]
    rec = Recorder(signals, every)
    observers = [rec]
    if sc.expect:
        observers.append(ScenarioCheck(sc, plan))
    options = RunOptions(stop_time=stop, params=merged, rtdb=False, workers=workers, profiles=profiles,
                         name=f"vehicle-test-{os.getpid()}")
    result = run_plan(plan, options, observers=observers)
    assert result.end.reason == "stop", result.end
    return Run(sc, plan, result, rec.columns(), observers[1].results if sc.expect else [])


@pytest.fixture(scope="session")
def runs(vehicle):
    """Scenario runs, each made once per session: runs("braking_abs_100kmh")."""
    cache: dict = {}

    def get(name: str) -> Run:
        if name not in cache:
            cache[name] = run_scenario(vehicle, f"{name}.json")
        return cache[name]

    return get


# --------------------------------------------------------------------------- physics helpers


def vehicle_mass(p: dict) -> float:
    return p["m_sprung"] + 2 * p["m_unsprung_f"] + 2 * p["m_unsprung_r"]


def static_loads(p: dict) -> list[float]:
    """Static wheel loads fl, fr, rl, rr: the chassis' sprung mass split by its CG position
    (lf, lr), plus the unsprung masses."""
    g, L = p["g"], p["lf"] + p["lr"]
    f = p["m_sprung"] * g * p["lr"] / (2 * L) + p["m_unsprung_f"] * g
    r = p["m_sprung"] * g * p["lf"] / (2 * L) + p["m_unsprung_r"] * g
    return [f, f, r, r]


def rolling_radius(p: dict, fz: float) -> float:
    """MF 5.2 effective rolling radius R_e: the radius of the slip definition and, in the chassis,
    the lever arm of the tyre's F_x on the wheel (Iw*omega' = T - R_e*Fx - ...)."""
    fz0 = p["FNOMIN"] * p["LFZO"]
    return p["UNLOADED_RADIUS"] - fz0 / p["VERTICAL_STIFFNESS"] * (
        p["DREFF"] * math.atan(p["BREFF"] * fz / fz0) + p["FREFF"] * fz / fz0)


def mu_peak_x(p: dict, fz: float, mu: float) -> float:
    """Peak longitudinal friction of MF 5.2 pure slip, D_x/F_z = (PDX1 + PDX2*dfz)*LMUX*mu
    (no camber). sin(C*atan(.)) reaches 1 because PCX1 > 1, so D_x is the peak."""
    dfz = (fz - p["FNOMIN"] * p["LFZO"]) / (p["FNOMIN"] * p["LFZO"])
    return (p["PDX1"] + p["PDX2"] * dfz) * p["LMUX"] * mu


def relaxation_length_x(p: dict, fz: float) -> float:
    """MF 5.2 longitudinal relaxation length sigma_k0 = Fz*(PTX1 + PTX2*dfz)*exp(-PTX3*dfz)*R0/Fz0*LSGKP."""
    fz0 = p["FNOMIN"] * p["LFZO"]
    dfz = (fz - fz0) / fz0
    return fz * (p["PTX1"] + p["PTX2"] * dfz) * math.exp(-p["PTX3"] * dfz) * p["UNLOADED_RADIUS"] / fz0 * p["LSGKP"]


def mu_slide_x(p: dict, fz: float, mu: float) -> float:
    """Friction of a locked wheel (kappa = -1)."""
    return -mf_fx0(p, fz, -1.0, mu) / fz


def cornering_stiffness(p: dict, fz: float) -> float:
    """|K_y| of MF 5.2 at zero camber: PKY1*FNOMIN*sin(2*atan(Fz/(PKY2*FNOMIN)))*LKY [N/rad]."""
    fz0 = p["FNOMIN"] * p["LFZO"]
    return abs(p["PKY1"] * fz0 * math.sin(2 * math.atan(fz / (p["PKY2"] * fz0))) * p["LKY"])


def mf_fy0(p: dict, fz: float, alpha: float, mu: float = 1.0) -> float:
    """MF 5.2 pure lateral force at zero camber (ISO signs), from the formula."""
    fz0 = p["FNOMIN"] * p["LFZO"]
    dfz = (fz - fz0) / fz0
    shy = (p["PHY1"] + p["PHY2"] * dfz) * p["LHY"]
    a = alpha + shy
    c = p["PCY1"] * p["LCY"]
    d = (p["PDY1"] + p["PDY2"] * dfz) * p["LMUY"] * mu * fz
    e = min(1.0, (p["PEY1"] + p["PEY2"] * dfz) * (1 - p["PEY3"] * math.copysign(1, a)) * p["LEY"])
    k = -cornering_stiffness(p, fz)
    b = k / (c * d)
    svy = fz * (p["PVY1"] + p["PVY2"] * dfz) * p["LVY"] * p["LMUY"] * mu
    return d * math.sin(c * math.atan(b * a - e * (b * a - math.atan(b * a)))) + svy


def pneumatic_trail(p: dict, fz: float) -> float:
    """MF 5.2 pneumatic trail at zero slip and camber: D_t = Fz*(QDZ1 + QDZ2*dfz)*R0/Fz0*LTR."""
    fz0 = p["FNOMIN"] * p["LFZO"]
    return fz * (p["QDZ1"] + p["QDZ2"] * (fz - fz0) / fz0) * p["UNLOADED_RADIUS"] / fz0 * p["LTR"]


def stop_distance(v0: float, a: float, b: float) -> float:
    """Distance to stop from v0 under dv/dt = -(a + b*v^2): ln(1 + b*v0^2/a)/(2b)."""
    return math.log1p(b * v0 * v0 / a) / (2 * b)


def drag_coefficient(p: dict) -> float:
    return 0.5 * p["rho_air"] * p["cd"] * p["frontal_area"]


def pitch_transfer_factor(p: dict) -> float:
    """Longitudinal load transfer per wheel is h*sum(Fx)/(2L) times this factor: the body's
    pitch (springs in series with the tyres) lets gravity add m_s*g*h*theta."""
    cz, L = p["VERTICAL_STIFFNESS"], p["lf"] + p["lr"]
    kf = p["k_spring_f"] * cz / (p["k_spring_f"] + cz)
    kr = p["k_spring_r"] * cz / (p["k_spring_r"] + cz)
    return 1.0 / (1.0 - p["m_sprung"] * p["g"] * p["h_cg"] * (kf + kr) / (2 * kf * kr * L * L))


def braking_loads(p: dict, fx_sum: float) -> list[float]:
    """Wheel loads with a total tyre braking force fx_sum (> 0) in steady pitch."""
    d = p["h_cg"] * fx_sum / (2 * (p["lf"] + p["lr"])) * pitch_transfer_factor(p)
    f, _, r, _ = static_loads(p)
    return [f + d, f + d, r - d, r - d]


def peak_braking_loads(p: dict, mu: float) -> list[float]:
    """Loads when every tyre brakes at its peak (fixed point of the load transfer)."""
    loads = static_loads(p)
    for _ in range(30):
        loads = braking_loads(p, sum(mu_peak_x(p, fz, mu) * fz for fz in loads))
    return loads


def wot_torque(pp: dict, rpm):
    pts = sorted((int(k.rsplit("_", 1)[1]), v) for k, v in pp.items() if k.startswith("wot_torque_"))
    return np.interp(rpm, [x for x, _ in pts], [y for _, y in pts])


def wot_power(pp: dict, rpm):
    return wot_torque(pp, rpm) * np.asarray(rpm) * math.pi / 30


def integral(y, t) -> np.ndarray:
    """Running trapezoidal integral of y(t), starting at 0."""
    y, t = np.asarray(y, float), np.asarray(t, float)
    return np.concatenate([[0.0], np.cumsum(0.5 * (y[1:] + y[:-1]) * np.diff(t))])


# --------------------------------------------------------------------------- the system file


def test_vehicle_ssd_is_valid_ssp(vehicle):
    import fmpy
    from lxml import etree

    schema_dir = Path(fmpy.__file__).parent / "ssp" / "schema"
    schema = etree.XMLSchema(etree.parse(str(schema_dir / "SystemStructureDescription.xsd")))
    doc = etree.parse(str(SSP_DIR / "SystemStructure.ssd"))
    assert schema.validate(doc), schema.error_log
    ssv_schema = etree.XMLSchema(etree.parse(str(schema_dir / "SystemStructureParameterValues.xsd")))
    for ssv in SSP_DIR.glob("*.ssv"):
        assert ssv_schema.validate(etree.parse(str(ssv))), (ssv, ssv_schema.error_log)


def test_vehicle_plan_wires_every_fmu_input(vehicle):
    """rtcosim's plan of the vehicle: rates, base step, every FMU input fed exactly once,
    from an output of the same type and unit (no unit conversion needed anywhere)."""
    plan = load_plan(str(vehicle), require_stop=False)
    assert plan.base_step == 0.001 and plan.start_time == 0.0 and plan.stop_time == 10.0
    assert {c.name: c.rate for c in plan.components} == {"driver": 1, "chassis": 1, "steering": 1, "brake": 2,
                                                         "powertrain": 2, "track": 1, "esc": 10}
    assert [s.name for s in plan.root_inputs] == ["throttle", "brake_pedal_force", "steering_wheel_angle",
                                                  "gear_selector", "abs_enabled", "road_friction", "esc_enabled",
                                                  "road_friction_fl", "road_friction_fr", "road_friction_rl",
                                                  "road_friction_rr"]
    fed = {}
    for comp in plan.components:
        for t in comp.transfers:
            assert t.target not in fed, f"{t.target} is fed twice"
            fed[t.target] = t
            assert (t.factor, t.offset) == (1.0, 0.0), t
            src, dst = plan.signal(t.source), plan.signal(t.target)
            assert src.store == dst.store and src.unit == dst.unit, (t.source, t.target)
            assert (src.type == "Boolean") == (dst.type == "Boolean"), (t.source, t.target)
            assert src.causality in ("output", "system_input"), t.source
        for var, sig in comp.inputs:
            assert sig.name in fed or sig.name == "steering.steering_wheel_torque", sig.name
    outputs = {s.name for s in plan.signals if s.causality == "system_output"}
    assert {"x", "y", "vx", "vy", "ax", "ay", "yaw_rate", "engine_speed", "gear", "distance"} <= outputs


def test_build_tree_packs_the_vehicle_ssp(vehicle):
    import zipfile

    names = set(zipfile.ZipFile(vehicle).namelist())
    assert {"SystemStructure.ssd", "tyre_205_55R16.tir", "chassis.ssv", "inputs.ssv"} <= names
    assert {f"resources/{n}.fmu" for n in NAMES} <= names


# --------------------------------------------------------------------------- scenarios


def scenario_names():
    return sorted(p.stem for p in SCENARIOS.glob("*.json"))


@pytest.mark.parametrize("name", scenario_names())
def test_scenario_meets_its_expectations(runs, name):
    """Each scenario file runs through rtcosim and meets its own ``expect`` list, as the
    engine evaluates it (the same code as `rtcosim run --scenario`)."""
    run = runs(name)
    assert isinstance(run.scenario.description, str) and run.scenario.description
    assert run.t[-1] == pytest.approx(run.scenario.stop_time)
    assert len(run.checks) == len(run.scenario.expect) > 0
    failed = [(e.stat, e.signal, dict(e.options), e.min, e.max, value) for e, value, ok in run.checks if not ok]
    assert failed == []
    for e, value, ok in run.checks:  # the observer's verdict is the engine's evaluate() and passes()
        assert evaluate(e, run.t, run[e.signal]) == value and ok == passes(e, value)


def read_csv_columns(path, names) -> dict:
    import csv

    with open(path, newline="") as fh:
        reader = csv.reader(fh)
        header = next(reader)
        idx = {n: header.index(n) for n in names}
        rows = list(reader)
    return {n: np.array([float(r[i]) for r in rows]) for n, i in idx.items()}


def _cli(*args):
    proc = subprocess.run([sys.executable, "-m", "io_clients.cli", *map(str, args)], capture_output=True,
                          text=True, timeout=120, cwd=ROOT)
    assert "Traceback" not in proc.stderr, proc.stderr
    return proc


def test_cli_scenario_run_matches_the_in_process_run_and_fails_on_a_broken_check(vehicle, runs, tmp_path):
    """`rtcosim run vehicle.ssp --scenario F --out x.csv` (one worker process by default)
    passes its checks, writes the same trajectory bit for bit as the in-process run (the
    stepping contract: no dependence on the process layout), and exits with 1 when an
    expectation fails."""
    ref = runs("braking_abs_100kmh")
    out = tmp_path / "braking.csv"
    proc = _cli("run", vehicle, "--scenario", SCENARIOS / "braking_abs_100kmh.json", "--out", out,
                "--name", f"vehicle-cli-{os.getpid()}")
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert proc.stdout.count("  pass  ") == len(ref.scenario.expect) and "FAIL" not in proc.stdout
    cols = read_csv_columns(out, ("time", "vx", "distance", "abs_active", "chassis.omega_fl", "brake.p_fl"))
    assert len(cols["time"]) == len(ref.t)
    np.testing.assert_allclose(cols["time"], ref.t, rtol=0, atol=1e-12)
    for name in ("vx", "distance", "abs_active", "chassis.omega_fl"):
        np.testing.assert_array_equal(cols[name], ref[name], err_msg=name)

    broken = json.loads((SCENARIOS / "braking_abs_100kmh.json").read_text())
    broken["stop_time"] = 1.0
    broken["expect"] = [{"signal": "vx", "stat": "at", "t": 1.0, "max": 1.0, "note": "cannot stop in 0.5 s"}]
    path = tmp_path / "broken.json"
    path.write_text(json.dumps(broken))
    proc = _cli("run", vehicle, "--scenario", path, "--workers", "0", "--no-rtdb")
    assert proc.returncode == 1, proc.stdout + proc.stderr
    assert "FAIL  at(vx)" in proc.stdout


# --------------------------------------------------------------------------- coast-down


def test_coast_down_in_neutral_follows_drag_and_rolling_resistance(runs):
    """From 30 m/s in N, no pedals: (m + sum(I_i/Re_i^2)) dv/dt = -F_rr - 0.5*rho*cd*A*v^2,
    F_rr = sum(QSY1*LMY*R0*Fz_i/Re_i) (the rolling-resistance torque on each wheel, held by the
    tyre force with its lever arm Re_i), I_i the wheel inertias plus, at the rear, the driveline inertia the
    powertrain reports in neutral (output shaft only: 0.5*output_inertia*final_drive^2).
    Closed form: v = s*tan(atan(v0/s) - sqrt(a*b)*t), s = sqrt(a/b).

    Tolerance, from what the closed form leaves out: the wheels roll at a slip of
    F_rr/(4*K_x) ~ 5e-4 (changes the inertia term, 3 % of m_eff, by 5e-4: 1.5e-5 of the
    deceleration); the deceleration of 0.1-0.2 m/s^2 moves ~60 N between the axles, which
    changes sum(Fz_i/Re_i) by < 0.01 % (R_e moves by ~0.11/Cz per N of load); the tyre starts
    free rolling and takes sigma_kappa/v ~ 8 ms to build the rolling-resistance force
    (<= 1 mm/s of speed). Allowed: 0.5 % of the speed lost plus 2 mm/s."""
    run = runs("coast_down_neutral")
    p, pt = run.params("chassis"), run.params("powertrain")
    assert run.params("powertrain")["v0"] == 30.0 and p["vx0"] == 30.0
    m = vehicle_mass(p)
    loads = static_loads(p)
    j_neutral = 0.5 * pt["output_inertia"] * pt["final_drive"] ** 2
    assert np.all(run["chassis.driveline_inertia_rl"] == j_neutral)  # what the chassis really got
    inertia = [p["I_wheel_f"], p["I_wheel_f"], p["I_wheel_r"] + j_neutral, p["I_wheel_r"] + j_neutral]
    m_eff = m + sum(i / rolling_radius(p, fz) ** 2 for i, fz in zip(inertia, loads))
    assert p["QSY2"] == p["QSY3"] == p["QSY4"] == 0.0  # else the closed form needs those terms
    f_rr = sum(p["QSY1"] * p["LMY"] * p["UNLOADED_RADIUS"] * fz / rolling_radius(p, fz) for fz in loads)
    c = drag_coefficient(p)
    a, b, v0 = f_rr / m_eff, c / m_eff, 30.0
    s = math.sqrt(a / b)
    t, v = run.t, run["vx"]
    expect = s * np.tan(np.arctan(v0 / s) - math.sqrt(a * b) * t)
    err = np.abs(v - expect)
    assert np.all(err <= 0.005 * (v0 - expect) + 0.002), float(np.max(err / (0.005 * (v0 - expect) + 0.002)))
    assert np.all(np.diff(v) < 0)  # it only slows down
    assert np.max(np.abs(run["vy"])) < 1e-9 and np.max(np.abs(run["yaw_rate"])) < 1e-9  # straight is straight
    assert np.all(run["gear"] == 0) and np.all(run["brake_pressure"] == 0.0)

    # energy bookkeeping: the chassis' energy falls by the work of drag and rolling resistance,
    # E(0) - E(t) = integral((F_rr + c*v^2)*v dt) (the slip power of the rolling wheels is part of
    # F_rr*v: steady wheel, Fx = -My/Re). Left out: the pitch and heave energy of the new trim
    # (~1 J) and the transient-slip (carcass) energy the output does not include (< 1 J); the
    # < 0.01 % of F_rr from the load transfer as above. Allowed: 0.3 % of the energy lost plus 5 J.
    energy = run["chassis.energy"]
    lost = energy[0] - energy
    work = integral((f_rr + c * v * v) * v, t)
    assert np.all(np.abs(lost - work) <= 0.003 * work + 5.0), float(np.max(np.abs(lost - work)))
    assert np.all(np.diff(energy) < 0)  # never gains energy


# --------------------------------------------------------------------------- braking


def brake_torque_history(bp: dict, pedal_points, t_end: float, h: float) -> tuple[np.ndarray, np.ndarray]:
    """Brake torques (fl, fr, rl, rr) over time for a pedal profile, with the ABS valves open:
    booster (threshold, ratio, knee), master cylinder, rear proportioning valve, first-order
    wheel-pressure lag (exact over each brake step h), caliper torque p*A*mu_pad*r_eff*2."""
    assert bp["failed_circuit"] == 0  # both circuits intact (either split then feeds every wheel alike)
    ts, ps = zip(*[(float(a), float(b)) for a, b in pedal_points])
    a_mc = math.pi / 4 * bp["master_diameter"] ** 2
    times = np.arange(0.0, t_end + h / 2, h)
    out = np.zeros((len(times), 4))
    p_wheel = np.zeros(4)
    for k, t in enumerate(times):
        pedal = float(np.interp(t, ts, ps))
        f_in = pedal * bp["pedal_ratio"] - bp["booster_threshold"]
        f_out = 0.0 if f_in <= 0 else f_in + min((bp["booster_ratio"] - 1) * f_in, bp["booster_max_assist"])
        pm = f_out / a_mc
        knee = bp["pv_knee"] * 1e5
        pr = pm if pm <= knee else knee + bp["pv_ratio"] * (pm - knee)
        p_wheel = np.array([pm, pm, pr, pr]) + (p_wheel - np.array([pm, pm, pr, pr])) * math.exp(-h / bp["tau_apply"])
        for i in range(4):
            front = i < 2
            area = math.pi / 4 * bp["piston_diameter_f" if front else "piston_diameter_r"] ** 2
            out[k, i] = p_wheel[i] * area * bp["pad_mu_f" if front else "pad_mu_r"] * \
                bp["r_eff_f" if front else "r_eff_r"] * 2
    return times + h, out  # a step's result is committed at its end


def brake_onset_and_full(run: Run, mu: float) -> tuple[float, float, list[float]]:
    """(t0, t_full, loads): the pedal's first rise, and the time from which every wheel's
    brake torque exceeds the torque of its tyre's peak force at the peak-braking loads,
    plus the co-simulation's transport delay driver -> brake -> chassis (k*h each)."""
    p, bp = run.params("chassis"), run.params("brake")
    points = dict(run.scenario.inputs)["brake_pedal_force"]
    t0 = next(float(t) for (t, v), (t1, v1) in zip(points, points[1:]) if v1 > v)
    rates = {c.name: c.rate for c in run.plan.components}
    h = run.plan.base_step
    times, torque = brake_torque_history(bp, points, t0 + 2.0, rates["brake"] * h)
    loads = peak_braking_loads(p, mu)
    need = [mu_peak_x(p, fz, mu) * fz * rolling_radius(p, fz) for fz in loads]  # F_x's lever arm: R_e
    full = np.all(torque >= np.array(need), axis=1)
    assert full.any(), "the pedal force does not bring every wheel to its friction limit"
    t_full = float(times[np.argmax(full)]) + (rates["driver"] + rates["brake"] + rates["chassis"]) * h
    return t0, t_full, loads


def abs_slip_band_utilization(p: dict, bp: dict, loads, mu: float) -> float:
    """The least share of its peak force a tyre gives anywhere in the slip band the ABS holds,
    [abs_slip_apply, abs_slip_dump] (ABS slip = 1 - omega*wheel_radius/vx, converted to the
    tyre's kappa with its effective rolling radius), at the given loads."""
    worst = 1.0
    for fz in loads:
        ratio = rolling_radius(p, fz) / bp["wheel_radius"]
        peak = mu_peak_x(p, fz, mu) * fz
        for k in range(101):
            lam = bp["abs_slip_apply"] + (bp["abs_slip_dump"] - bp["abs_slip_apply"]) * k / 100
            kappa = -(1 - ratio * (1 - lam))
            worst = min(worst, -mf_fx0(p, fz, kappa, mu) / peak)
    return worst


@pytest.mark.parametrize("name,mu", [("braking_abs_100kmh", 1.0), ("braking_abs_mu03_100kmh", 0.3)])
def test_abs_stopping_distance_against_the_tyre_peak_friction(runs, name, mu):
    """Full braking from 100 km/h with ABS, distance from the first pedal movement to standstill,
    against the ideal d = v^2/(2*mu_peak*g), mu_peak = (PDX1 + PDX2*dfz)*LMUX*mu_road at the
    static loads (the MF 5.2 peak: PCX1 > 1).

    Lower bound (no brake beats it): every tyre at its peak from the first instant, with the
    loads that maximise sum(mu_peak(Fz_i)*Fz_i) (equal loads: PDX2 < 0 makes it concave), plus
    aero drag; rolling resistance adds nothing at the friction limit (it only adds to the brake
    torque holding the wheel at its slip).
    Upper bound, the margins:
      * brake application: until t_full (the pedal ramp, booster, wheel-pressure lag and the
        co-simulation's 4 ms transport delay, computed from the brake parameters) count no
        deceleration at all: v0*(t_full - t0);
      * load transfer: the peak-braking loads (pitch with the tyres in series) lower the total
        friction, sum(mu_peak(Fz_i)*Fz_i), because PDX2 < 0;
      * ABS slip cycling: the slip moves through [abs_slip_apply, abs_slip_dump]; anywhere in
        that band the MF curve gives at least u_min of the peak (computed; the slip's short
        excursions below the band after a pressure dump are balanced by the time it spends
        near the peak), so the mean deceleration is at least u_min*mu_LT*g (+ drag);
      * below abs_min_speed the ABS lets the wheels lock: sliding friction for the last metres.
    The ABS also has to beat the locked wheels of the same stop without ABS, and keep the
    wheels turning while it works."""
    run = runs(name)
    off = runs(name.replace("braking_abs", "braking_no_abs"))
    p, bp = run.params("chassis"), run.params("brake")
    assert p["PCX1"] > 1.0 and p["PDX2"] <= 0.0 and p["PDX3"] == 0.0
    m, g, v0 = vehicle_mass(p), p["g"], p["vx0"]
    b = drag_coefficient(p) / m
    assert dict(run.scenario.inputs)["road_friction"] == ((0.0, mu),)
    t0, t_full, loads_lt = brake_onset_and_full(run, mu)
    t, vx = run.t, run["vx"]
    i_stop = int(np.argmax(vx < 1e-3))
    assert i_stop > 0, "the car did not stop"
    dist = float(run["distance"][i_stop] - run["distance"][run.i(t0)])

    static = static_loads(p)
    mu_static = sum(mu_peak_x(p, fz, mu) * fz for fz in static) / (m * g)
    d_ideal = v0 * v0 / (2 * mu_static * g)
    mu_equal = mu_peak_x(p, m * g / 4, mu)
    d_lo = stop_distance(v0, mu_equal * g, b)

    mu_lt = sum(mu_peak_x(p, fz, mu) * fz for fz in loads_lt) / (m * g)
    u_min = abs_slip_band_utilization(p, bp, loads_lt, mu)
    a_abs = u_min * mu_lt * g
    mu_sl = min(mu_slide_x(p, fz, mu) for fz in loads_lt + static)
    v_min = bp["abs_min_speed"]
    lock_tail = max(0.0, v_min ** 2 / 2 * (1 / (mu_sl * g) - 1 / a_abs))
    d_hi = v0 * (t_full - t0) + stop_distance(v0, a_abs, b) + lock_tail
    print(f"\n{name}: d = {dist:.2f} m; ideal v^2/(2 mu_peak g) = {d_ideal:.2f} m (mu_peak {mu_static:.4f}); "
          f"ratio {dist / d_ideal:.3f}; bounds [{d_lo:.2f}, {d_hi:.2f}] (u_min {u_min:.3f}, mu_LT {mu_lt:.4f}, "
          f"t_full - t0 = {t_full - t0:.3f} s); friction used, if all of the stop were at full braking: "
          f"{b * v0 ** 2 / math.expm1(2 * b * dist) / g / mu_lt:.3f} of mu_LT")
    assert d_lo <= dist <= d_hi, (d_lo, dist, d_hi)

    # ABS beats the locked wheels on the same road, and keeps the wheels turning while it works
    i_off = int(np.argmax(off["vx"] < 1e-3)) or len(off.t) - 1
    d_off = float(off["distance"][i_off] - off["distance"][off.i(t0)])
    assert dist < d_off, (dist, d_off)
    working = (t > t_full) & (vx > v_min + 1.0)
    for w in W:
        assert np.all(run[f"chassis.omega_{w}"][working] > 0), w
        assert np.mean(run[f"chassis.kappa_{w}"][working] < -0.5) < 0.02, w  # no lock-up phases
    assert run["abs_active"][working].max() == 1
    assert np.max(np.abs(run["yaw_rate"])) < 1e-6 and np.max(np.abs(run["y"])) < 1e-6  # symmetric car, straight stop


@pytest.mark.parametrize("name,mu", [("braking_no_abs_100kmh", 1.0), ("braking_no_abs_mu03_100kmh", 0.3)])
def test_without_abs_the_wheels_lock_and_slide(runs, name, mu):
    """ABS off, the same pedal: once the brake torque passes the tyres' peak all four wheels
    lock (omega = 0 while the car still moves, kappa = -1), the ABS stays passive, and the car
    decelerates at the sliding friction of the MF curve (kappa = -1): the deceleration minus
    aero drag lies between min and max of mu_slide(Fz)*g over the wheel loads seen (sum(Fx_i) =
    sum(mu_slide(Fz_i)*Fz_i)); 0.02 m/s^2 covers the pitch oscillation's share of the window
    average. The stopping distance is at most the application delay plus the slide at the
    smallest sliding friction."""
    run = runs(name)
    p = run.params("chassis")
    m, g, v0 = vehicle_mass(p), p["g"], p["vx0"]
    t0, t_full, _ = brake_onset_and_full(run, mu)
    t, vx = run.t, run["vx"]
    assert run["abs_active"].max() == 0
    # the full pedal's brake torque exceeds every wheel's peak-force torque at the braking loads
    bp = run.params("brake")
    points = dict(run.scenario.inputs)["brake_pedal_force"]
    _, torque = brake_torque_history(bp, points, t0 + 2.0, 0.002)
    need = [mu_peak_x(p, fz, mu) * fz * rolling_radius(p, fz) for fz in peak_braking_loads(p, mu)]
    assert np.all(torque[-1] > np.array(need))
    omega = np.array([run[f"chassis.omega_{w}"] for w in W])
    locked = np.all(omega == 0.0, axis=0)
    moving = vx > 1.0
    assert (locked & moving).any(), "the wheels never locked"
    t_lock = float(t[np.argmax(locked & moving)])
    # once the load transfer has built, each wheel spins down; all four are locked long before the
    # car stops: omega = 0 while the car still has 80 % of its speed
    assert t_full <= t_lock and vx[run.i(t_lock)] > 0.8 * v0, (t_lock, vx[run.i(t_lock)])
    window = (t > t_lock) & moving
    assert window.sum() > 1000 and np.all(locked[window]), "a wheel turned again while the car slid"
    late = window & (t > t_lock + 0.3)  # the pitch has settled
    # kappa is the transient slip: once omega = 0 it relaxes to -1, each substep dt dividing
    # kappa + 1 by 1 + dt*|vx|/sigma (the chassis' implicit update), sigma at most the MF 5.2
    # relaxation length sigma_k0(Fz) (the FMU only shortens it while sliding), |vx| at least its
    # value 0.3 s after the lock: from its deviation at t_lock, kappa is within 1e-6 of -1 after
    # n_settle substeps (not at the first samples: the last wheel locks between samples)
    dt = p["max_substep"]
    fz_all = np.concatenate([run[f"chassis.Fz_{w}"][window] for w in W])
    sigma_max = max(relaxation_length_x(p, f) for f in np.linspace(fz_all.min(), fz_all.max(), 21))
    v_lo = float(vx[run.i(t_lock + 0.3)])
    i_lock = run.i(t_lock)
    for w in W:
        kap = run[f"chassis.kappa_{w}"]
        dev0 = abs(kap[i_lock] + 1.0)
        assert dev0 <= 1.0 and np.all(np.abs(kap[window] + 1.0) <= dev0 + 1e-12), w  # only towards -1
        n_settle = math.log(max(dev0, 1e-6) / 1e-6) / math.log1p(dt * v_lo / sigma_max)
        t_settle = n_settle * dt
        assert t_settle <= 0.3, (w, t_settle)
        settled = window & (t >= t_lock + t_settle)
        assert np.all(np.abs(kap[settled] + 1.0) <= 1e-6), (w, t_settle)
    fz = np.concatenate([run[f"chassis.Fz_{w}"][late] for w in W])
    grid = np.linspace(fz.min(), fz.max(), 21)
    s_lo, s_hi = min(mu_slide_x(p, f, mu) for f in grid), max(mu_slide_x(p, f, mu) for f in grid)
    decel = -run["ax"][late] - drag_coefficient(p) * vx[late] ** 2 / m
    assert s_lo * g - 0.02 < decel.mean() < s_hi * g + 0.02, (decel.mean(), s_lo * g, s_hi * g)
    i_stop = int(np.argmax(vx < 1e-3))
    assert i_stop > 0, "the car did not stop"
    dist = float(run["distance"][i_stop] - run["distance"][run.i(t0)])
    static = static_loads(p)
    mu_sl = min(mu_slide_x(p, f, mu) for f in list(grid) + static)
    d_hi = v0 * (t_full - t0) + stop_distance(v0, mu_sl * g, drag_coefficient(p) / m)
    print(f"\n{name}: d = {dist:.2f} m, slide bound {d_hi:.2f} m, decel {decel.mean() / g:.4f} g "
          f"in [{s_lo:.4f}, {s_hi:.4f}] g")
    assert dist <= d_hi


# --------------------------------------------------------------------------- steady-state cornering


def mf_lateral(p: dict, fz: float, alpha: float, gamma: float = 0.0, mu: float = 1.0) -> tuple[float, float]:
    """MF 5.2 pure-slip lateral force and aligning moment (ISO signs) at inclination gamma,
    written out from the formula (independent of the C code): (Fy, Mz)."""
    fz0 = p["FNOMIN"] * p["LFZO"]
    dfz = (fz - fz0) / fz0
    r0 = p["UNLOADED_RADIUS"]
    gy = gamma * p["LGAY"]
    shy = (p["PHY1"] + p["PHY2"] * dfz) * p["LHY"] + p["PHY3"] * gy
    ay = alpha + shy
    c = p["PCY1"] * p["LCY"]
    muy = (p["PDY1"] + p["PDY2"] * dfz) * (1 - p["PDY3"] * gy * gy) * p["LMUY"] * mu
    d = muy * fz
    e = min(1.0, (p["PEY1"] + p["PEY2"] * dfz) * (1 - (p["PEY3"] + p["PEY4"] * gy) * math.copysign(1, ay)) * p["LEY"])
    xk = fz / (p["PKY2"] * fz0)
    ky = p["PKY1"] * fz0 * (2 * xk / (1 + xk * xk)) * (1 - p["PKY3"] * abs(gy)) * p["LKY"]
    b = ky / (c * d)
    svy = fz * ((p["PVY1"] + p["PVY2"] * dfz) * p["LVY"] + (p["PVY3"] + p["PVY4"] * dfz) * gy) * p["LMUY"] * mu
    fy = d * math.sin(c * math.atan(b * ay - e * (b * ay - math.atan(b * ay)))) + svy
    gz = gamma * p["LGAZ"]
    assert p["QEZ4"] == p["QEZ5"] == 0.0  # else the trail curvature needs the sign(alpha_t) term
    sht = p["QHZ1"] + p["QHZ2"] * dfz + (p["QHZ3"] + p["QHZ4"] * dfz) * gz
    at = alpha + sht
    bt = ((p["QBZ1"] + p["QBZ2"] * dfz + p["QBZ3"] * dfz ** 2) * (1 + p["QBZ4"] * gz + p["QBZ5"] * abs(gz))
          * p["LKY"] / p["LMUY"])
    dt = fz * (p["QDZ1"] + p["QDZ2"] * dfz) * (1 + p["QDZ3"] * gz + p["QDZ4"] * gz * gz) * r0 / fz0 * p["LTR"]
    et = min(1.0, p["QEZ1"] + p["QEZ2"] * dfz + p["QEZ3"] * dfz ** 2)
    trail = dt * math.cos(p["QCZ1"] * math.atan(bt * at - et * (bt * at - math.atan(bt * at)))) * math.cos(alpha)
    ar = alpha + shy + svy / ky
    br = p["QBZ9"] * p["LKY"] / p["LMUY"] + p["QBZ10"] * b * c
    dr = fz * ((p["QDZ6"] + p["QDZ7"] * dfz) * p["LRES"] + (p["QDZ8"] + p["QDZ9"] * dfz) * gz) * r0 * p["LMUY"] * mu
    mzr = dr / math.sqrt(1 + br * br * ar * ar) * math.cos(alpha)
    return fy, -trail * fy + mzr


def camber_stiffness(p: dict, fz: float) -> float:
    """dFy/dgamma of MF 5.2 at zero slip (ISO signs: negative, a wheel leaning right pushes right):
    K_y*PHY3 + Fz*(PVY3 + PVY4*dfz), per radian of inclination."""
    fz0 = p["FNOMIN"] * p["LFZO"]
    dfz = (fz - fz0) / fz0
    return (-cornering_stiffness(p, fz) * p["PHY3"] + fz * (p["PVY3"] + p["PVY4"] * dfz) * p["LMUY"]) * p["LGAY"]


def understeer_prediction(p: dict, driver: dict, v_min: float, v_max: float, radius: float) -> dict:
    """Understeer gradient K [rad/(m/s^2)] of the quasi-static bicycle model with the chassis'
    parameters, and the effects it leaves out (each signed; >0: more understeer).

    The steer angle the circle needs at lateral acceleration ay, beyond the kinematic L*r/vx:
        delta - L*r/vx = (|alpha_f| - |alpha_r|) + (rs_f + rs_r)*phi
                         + cs_f*Fy_f + cs_r*Fy_r - c_kp*(Mz_f - caster*Fy_f)
    (mean per wheel), with the axle forces from the yaw balance lf*Yf - lr*Yr + sum Mz = 0,
    Yf + Yr = m*ay; the slip angles from the MF 5.2 formula (mf_lateral) at the operating
    loads: static plus the lateral load transfer of the roll stiffness distribution (springs
    and bars in series with the tyres, the roll-centre links) and at the inclination the roll
    camber gives (gamma = rc*phi, phi = roll gradient * ay); roll steer rs, lateral-force
    compliance steer cs and kingpin compliance c_kp as the chassis applies them.
    The model's K is the least-squares slope of that over the window the run is fitted on
    (uniform in speed, as the ramp drives it), so load sensitivity and tyre curvature are
    in it. K_linear is its slope at ay -> 0, and its terms in closed form are the bicycle
    relation K = Wf/Cf - Wr/Cr (with trails) plus the steer and camber terms."""
    g, L, m, ms = p["g"], p["lf"] + p["lr"], vehicle_mass(p), p["m_sprung"]
    cz = p["VERTICAL_STIFFNESS"]
    fzf, _, fzr, _ = static_loads(p)
    cf, cr = 2 * cornering_stiffness(p, fzf), 2 * cornering_stiffness(p, fzr)
    tf_, tr_ = pneumatic_trail(p, fzf), pneumatic_trail(p, fzr)
    lp = L + tr_ - tf_
    mf, mr = m * (p["lr"] + tr_) / lp, m * (p["lf"] - tf_) / lp
    k_plain = m * p["lr"] / L / cf - m * p["lf"] / L / cr
    k_tyres = mf / cf - mr / cr
    # roll: per axle the springs plus twice the bar, in series with the tyres
    h = p["h_cg"]
    h_rc_cg = p["h_rc_f"] + (p["h_rc_r"] - p["h_rc_f"]) * p["lf"] / L
    kf = (p["k_spring_f"] + 2 * p["k_arb_f"]) * cz / (cz + p["k_spring_f"] + 2 * p["k_arb_f"])
    kr = (p["k_spring_r"] + 2 * p["k_arb_r"]) * cz / (cz + p["k_spring_r"] + 2 * p["k_arb_r"])
    stiff_f, stiff_r = p["track_f"] ** 2 / 2 * kf, p["track_r"] ** 2 / 2 * kr
    stiffness = stiff_f + stiff_r - ms * g * (h - h_rc_cg)
    moment = mf * (h - p["h_rc_f"]) + mr * (h - p["h_rc_r"]) + kf * mf * p["h_rc_f"] / cz + kr * mr * p["h_rc_r"] / cz
    roll_gradient = moment / stiffness
    k_roll_steer = (p["roll_steer_f"] + p["roll_steer_r"]) * roll_gradient
    k_compliance = p["compliance_steer_f"] * mf / 2 + p["compliance_steer_r"] * mr / 2
    k_kingpin = p["kingpin_compliance"] * (tf_ + p["caster_trail"]) * mf / 2
    k_camber = (abs(camber_stiffness(p, fzf)) / cornering_stiffness(p, fzf) * p["roll_camber_f"]
                - abs(camber_stiffness(p, fzr)) / cornering_stiffness(p, fzr) * p["roll_camber_r"]) * roll_gradient
    # wheel-load change per m/s^2 of lateral acceleration (left wheel; the right one gets the opposite)
    dfz = []
    for k_ax, m_ax, h_rc, track in ((kf, mf, p["h_rc_f"], p["track_f"]), (kr, mr, p["h_rc_r"], p["track_r"])):
        link = m_ax * h_rc / track
        dfz.append((k_ax * (2 * link / cz - track * roll_gradient) - 2 * link) / 2)

    def axle(force, loads, gamma):
        """Common slip angle (< 0 in a left turn) giving the axle lateral force; per-wheel (Fy, Mz)."""
        lo, hi = -0.3, 0.0
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            if sum(mf_lateral(p, fz, mid, gamma)[0] for fz in loads) > force:
                lo = mid
            else:
                hi = mid
        a = 0.5 * (lo + hi)
        return a, [mf_lateral(p, fz, a, gamma) for fz in loads]

    def steer_needed(ay):
        phi = roll_gradient * ay
        lf_, lr_ = [fzf + dfz[0] * ay, fzf - dfz[0] * ay], [fzr + dfz[1] * ay, fzr - dfz[1] * ay]
        mz = 0.0
        for _ in range(6):  # yaw balance with the aligning moments of the last iteration
            yf = (m * ay * p["lr"] - mz) / L
            a_f, front = axle(yf, lf_, p["roll_camber_f"] * phi)
            a_r, rear = axle(m * ay - yf, lr_, p["roll_camber_r"] * phi)
            mz = sum(w[1] for w in front + rear)
        fy_f, fy_r = sum(w[0] for w in front) / 2, sum(w[0] for w in rear) / 2
        mk_f = sum(w[1] for w in front) / 2 - p["caster_trail"] * fy_f
        return ((a_r - a_f) + (p["roll_steer_f"] + p["roll_steer_r"]) * phi + p["compliance_steer_f"] * fy_f
                + p["compliance_steer_r"] * fy_r - p["kingpin_compliance"] * mk_f)

    k_linear = steer_needed(0.02) / 0.02  # (steer_needed(0) = 0: a straight line needs no steer)
    speeds = np.linspace(v_min, v_max, 25)
    ays = speeds ** 2 / radius
    k_model = float(np.polyfit(ays, [steer_needed(a) for a in ays], 1)[0])
    # (2) the speed ramp: longitudinal load transfer from m*a_x + drag moves load to the rear
    fx_sum = m * driver["target_accel"] + drag_coefficient(p) * v_max ** 2
    d = p["h_cg"] * fx_sum / (2 * L) * pitch_transfer_factor(p)
    k_ramp = mf / (2 * cornering_stiffness(p, fzf - d)) - mr / (2 * cornering_stiffness(p, fzr + d)) - k_tyres
    # (3) yaw moment of the longitudinal forces under lateral load transfer: rolling resistance
    #     -QSY1*R0*Fz/Re at the free front wheels; equal drive torques (open differential) on
    #     the rear wheels, minus their rolling resistance, over unequal rolling radii (R_e: F_x's
    #     lever arm on the wheel)
    ay_max = v_max ** 2 / radius

    def yaw_moment(ay):
        ld = [fzf + dfz[0] * ay, fzf - dfz[0] * ay, fzr + dfz[1] * ay, fzr - dfz[1] * ay]
        y = [p["track_f"] / 2, -p["track_f"] / 2, p["track_r"] / 2, -p["track_r"] / 2]
        re = [rolling_radius(p, f) for f in ld]
        my = [p["QSY1"] * p["LMY"] * p["UNLOADED_RADIUS"] * f for f in ld]
        fx = [-my[0] / re[0], -my[1] / re[1], 0.0, 0.0]
        rear_needed = fx_sum - fx[0] - fx[1]
        td = (rear_needed + my[2] / re[2] + my[3] / re[3]) / (1 / re[2] + 1 / re[3])
        fx[2], fx[3] = (td - my[2]) / re[2], (td - my[3]) / re[3]
        return sum(-yi * fxi for yi, fxi in zip(y, fx))

    dm = (yaw_moment(ay_max) - yaw_moment(0.0)) / ay_max
    k_yaw = -dm / lp * (1 / cf + 1 / cr)
    terms = {"tyres with trail (Wf/Cf - Wr/Cr)": k_tyres, "roll steer": k_roll_steer,
             "lateral-force compliance steer": k_compliance, "kingpin compliance": k_kingpin, "roll camber": k_camber}
    return {"K_plain_bicycle": k_plain, "K_tyres_with_trail": k_tyres, "K_roll_steer": k_roll_steer,
            "terms": terms, "K_linear": k_linear, "K_model": k_model, "roll_gradient": roll_gradient,
            "roll_stiffness_front_share": stiff_f / (stiff_f + stiff_r),
            "left_out": {"speed-ramp load transfer": k_ramp, "yaw moment of rolling resistance/drive": k_yaw}}


def test_understeer_gradient_on_the_circle_matches_the_bicycle_model(runs):
    """ISO 4138 constant radius (40 m, speed rising at 0.2 m/s^2), through rtcosim with the
    closed-loop driver. Measured at the road wheels, K = d(delta_mean - L*r/vx)/d(ay) over the
    window 0.5 <= ay <= 2 m/s^2 (<= 1/5 of the friction limit; t >= 5 s: the driver has settled
    on the circle); L*r/vx is the kinematic (Ackermann) angle of the circle actually driven, so
    the driver's small path error drops out.

    The prediction is the quasi-static bicycle model with the parameters of the run, the
    cornering stiffnesses taken from the .tir's MF 5.2 at the operating loads (see
    understeer_prediction): its K over the same window. Its linear part must be the sum of
    the closed-form terms (bicycle relation Wf/Cf - Wr/Cr with trails, roll steer, compliance
    steer, kingpin compliance, roll camber) to 2 % (the closed form leaves out the yaw moment
    of the camber moments and uses the static trails). Tolerance on the run: the effects the
    model leaves out, each computed from the parameters (the load the speed ramp moves to the
    rear; the yaw moment of unequal rolling-resistance and drive forces), added on the side
    they act, plus 3 % of K for the quasi-steady manoeuvre (the driver's corrections, the
    ramp's yaw acceleration, the compliance acting on forces one substep old, cos(delta) of
    the front forces, 0.25 %) and three standard errors of the fitted slope. The roll
    gradient is checked on its own: within 2 % (small-angle roll model).

    Design target (issue 16): a passenger car's 2.5-4 deg/g, from physical causes."""
    run = runs("steady_state_circle")
    p, sp, drv = run.params("chassis"), run.params("steering"), run.params("driver")
    assert dict(run.scenario.inputs)["road_friction"] == ((0.0, 1.0),) and drv["path"] == 1
    L = p["lf"] + p["lr"]
    t, ay, vx = run.t, run["ay"], run["vx"]
    window = (t >= 5.0) & (ay >= 0.5) & (ay <= 2.0)
    assert window.sum() > 5000
    delta = 0.5 * (run["delta_fl"] + run["delta_fr"])
    us = delta - L * run["yaw_rate"] / vx
    (k_meas, c0), cov = np.polyfit(ay[window], us[window], 1, cov=True)
    k_se = math.sqrt(cov[0, 0])
    roll_meas = np.polyfit(ay[window], run["roll"][window], 1)[0]
    pred = understeer_prediction(p, drv, float(vx[window].min()), float(vx[window].max()), drv["path_radius"])
    k_model = pred["K_model"]
    assert sum(pred["terms"].values()) == pytest.approx(pred["K_linear"], rel=0.02), pred
    left_out = pred["left_out"].values()
    hi = k_model + sum(x for x in left_out if x > 0) + 0.03 * k_model + 3 * k_se
    lo = k_model + sum(x for x in left_out if x < 0) - 0.03 * k_model - 3 * k_se
    deg_per_g = math.degrees(k_meas) * p["g"]
    print(f"\nundersteer: measured K = {k_meas:.4e} rad/(m/s^2) = {deg_per_g:.2f} deg/g; model {k_model:.4e} "
          f"(linear {pred['K_linear']:.4e} = {pred['terms']}; plain bicycle {pred['K_plain_bicycle']:.3e}); "
          f"allowed [{lo:.4e}, {hi:.4e}]; left out {pred['left_out']}; roll gradient {roll_meas:.5f} vs "
          f"{pred['roll_gradient']:.5f} rad/(m/s^2); front roll stiffness share "
          f"{pred['roll_stiffness_front_share']:.3f}")
    assert lo <= k_meas <= hi, (lo, k_meas, hi)
    assert roll_meas == pytest.approx(pred["roll_gradient"], rel=0.02)
    assert 2.5 <= deg_per_g <= 4.0, deg_per_g
    # the hand-wheel angle is the road-wheel angle times the steering ratio (steering_arm /
    # pinion_radius) plus the torsion-bar twist of the steering column: the gradient at the hand
    # wheel is larger than ratio * K (the compliance adds understeer), never smaller
    ratio = sp["steering_arm"] / sp["pinion_radius"]
    k_sw = np.polyfit(ay[window], run["steering_wheel_angle_applied"][window], 1)[0]
    assert k_sw > ratio * k_meas * 0.99, (k_sw, ratio * k_meas)


# --------------------------------------------------------------------------- acceleration


def test_full_throttle_0_100_is_consistent_with_the_power_curve_and_the_gear_ratios(runs):
    """Standing start, full throttle from t0 = 0.5 s in D (the car creeps at idle before).
    Energy the car needs up to 100 km/h, from the run's speed trace:
        E_road(t) = 0.5*m_eff*(v^2 - v0^2) + integral(c*v^3 + F_rr*v) dt,
    m_eff with the wheels' spin inertia only (the driveline's rotating energy is counted with
    the losses). The engine could give at most P_wot(n) (the full-load curve) at the speed n it
    runs at, through the gearbox efficiency eta:
      * lower bound from the maximum power: t100 - t0 >= E_road/(eta*P_max);
      * energy balance at every instant (nothing from nowhere): E_road(t) <=
        eta*(integral(P_wot(n(t))) + the engine's kinetic energy given up since t0);
      * upper bound with stated losses: the power that surely reaches the road is
        eta*SR*b_lo*(1 - r_shift*shifting)*P_wot(n)/(1 + kappa_pk), with SR = n_turbine/n_engine
        (converter and lock-up clutch pass at least SR of the power: torque ratio >= 1), b_lo the
        slowest possible turbo build-up from the moment the pedal is fully down (time constant
        tau_turbo*2500/n_min, nothing counted before), the shift torque reduction while
        shifting, the slip power of driven tyres below their friction peak (kappa <= kappa_pk,
        checked); minus eta*(every rise of the engine's kinetic energy) and the rotating energy of
        the driveline in each gear used (0.5*2*J_k*omega^2 at the speeds reached in it); t100
        must come no later than that power has delivered E_road.
    And the gear ratios: off the shifts the converter turbine turns at the rear wheel speed times
    gear_ratio_k*final_drive, and the engine faster than that (converter slip; the lock-up
    clutch's controlled slip when it is closed)."""
    run = runs("full_throttle_acceleration")
    p, pt = run.params("chassis"), run.params("powertrain")
    t, v, n_e = run.t, run["vx"], run["engine_speed"]
    thr = dict(run.scenario.inputs)["throttle"]
    t0 = next(float(a) for (a, x), (b, y) in zip(thr, thr[1:]) if y > x)
    i0 = run.i(t0)
    v100 = 100 / 3.6
    i100 = int(np.argmax(v >= v100))
    assert i100 > i0
    t100 = float(t[i100])
    m = vehicle_mass(p)
    loads = static_loads(p)
    m_eff = m + sum(p["I_wheel_f" if k < 2 else "I_wheel_r"] / rolling_radius(p, fz) ** 2
                    for k, fz in enumerate(loads))
    f_rr = sum(p["QSY1"] * p["LMY"] * p["UNLOADED_RADIUS"] * fz / rolling_radius(p, fz) for fz in loads)
    c = drag_coefficient(p)
    sl = slice(i0, None)
    ts, vs = t[sl], v[sl]
    e_road = 0.5 * m_eff * (vs ** 2 - vs[0] ** 2) + integral(c * vs ** 3 + f_rr * vs, ts)
    eta = pt["efficiency"]
    rpm_grid = np.arange(pt["idle_speed"], pt["rev_limit"] + 1.0, 1.0)
    p_max = float(np.max(wot_power(pt, rpm_grid)))
    k100 = i100 - i0

    # lower bound from the maximum power
    t_lo = t0 + e_road[k100] / (eta * p_max)
    # energy balance
    we = n_e[sl] * math.pi / 30
    ke_engine = 0.5 * pt["engine_inertia"] * we ** 2
    e_avail = eta * (integral(wot_power(pt, n_e[sl]), ts) + np.maximum(0.0, ke_engine[0] - ke_engine))
    assert np.all(e_road[: k100 + 1] <= e_avail[: k100 + 1] + 100.0), float(np.max(e_road[:k100 + 1] - e_avail[:k100 + 1]))

    # upper bound with stated losses
    kappa_pk = max(max(range(1, 1000), key=lambda k: mf_fx0(p, fz, k / 2000)) / 2000 for fz in loads)
    kappa_rear = np.maximum(run["chassis.kappa_rl"][sl], run["chassis.kappa_rr"][sl])
    assert kappa_rear[: k100 + 1].max() <= kappa_pk, "the driven wheels spun past the friction peak"
    sr = np.clip(run["powertrain.turbine_speed"][sl] / np.maximum(n_e[sl], 1.0), 0.0, 1.0)
    n_min = max(500.0, float(n_e[sl][: k100 + 1].min()))
    assert n_e[sl][: k100 + 1].max() < pt["rev_limit"]  # no fuel cut on the way
    tau = pt["tau_turbo"] * max(1.0, 2500.0 / n_min)
    t_wot = next(float(a) for a, x in thr if x >= 1.0)  # the pedal is fully down from here
    b_lo = np.where(ts >= t_wot, pt["na_fraction"] + (1 - pt["na_fraction"]) * (1 - np.exp(-(ts - t_wot) / tau)), 0.0)
    shifting = run["powertrain.shifting"][sl]
    p_sure = eta * sr * b_lo * (1 - pt["shift_torque_reduction"] * shifting) * wot_power(pt, n_e[sl]) / (1 + kappa_pk)
    ke_rises = np.concatenate([[0.0], np.cumsum(np.maximum(0.0, np.diff(ke_engine)))])
    gear = run["gear"][sl]
    omega_rear = 0.5 * (run["chassis.omega_rl"][sl] + run["chassis.omega_rr"][sl])
    driveline = np.zeros_like(ts)
    for k in range(1, 7):
        in_k = gear == k
        if in_k.any():
            j_k = 0.5 * (pt["turbine_inertia"] * pt[f"gear_ratio_{k}"] ** 2 + pt["output_inertia"]) * pt["final_drive"] ** 2
            reached = np.maximum.accumulate(np.where(in_k, omega_rear, 0.0))
            driveline += 0.5 * 2 * j_k * reached ** 2
    delivered = integral(p_sure, ts) - eta * ke_rises - driveline
    done = delivered >= e_road[k100] + (c * v100 ** 2 + f_rr) * v100 * np.maximum(0.0, ts - t100)
    assert done.any(), "the stated losses leave too little power to reach 100 km/h within the run"
    t_hi = float(ts[np.argmax(done)])
    print(f"\n0-100 km/h: {t100 - t0:.3f} s from the throttle step; bounds [{t_lo - t0:.3f}, {t_hi - t0:.3f}] s "
          f"(E_road {e_road[k100] / 1e3:.1f} kJ, P_max {p_max / 1e3:.1f} kW, engine could give "
          f"{e_avail[k100] / 1e3:.1f} kJ)")
    assert t_lo <= t100 <= t_hi

    # the gear ratios: off the shifts (the ratio blends while shifting) the turbine turns at the
    # mean rear wheel speed times gear_ratio_k*final_drive, the wheel speed the powertrain read
    # at the start of its step (committed k*h before its output: the stepping contract); the
    # engine turns faster than the turbine (the pump drives it) and, with the lock-up clutch
    # closed, by the controlled slip lockup_slip
    k = next(c.rate for c in run.plan.components if c.name == "powertrain")
    ticks = run["tick"].astype(int)
    omega_all = 0.5 * (run["chassis.omega_rl"] + run["chassis.omega_rr"])
    read_at = k * (ticks // k) - k  # the tick whose wheel speed the committed output was computed from
    gear_all = run["gear"].astype(int)
    shift_all = run["powertrain.shifting"]
    near_shift = np.zeros(len(ticks), bool)
    for e in np.flatnonzero(np.diff(shift_all) != 0):
        near_shift[max(0, e - 2 * k):e + 3 * k] = True
    sel = (read_at >= 0) & (gear_all >= 1) & (shift_all == 0) & ~near_shift
    ratios = np.array([pt[f"gear_ratio_{g}"] if g >= 1 else 0.0 for g in gear_all])
    n_kin = omega_all[np.clip(read_at, 0, None)] * ratios * pt["final_drive"] * 30 / math.pi
    n_t = run["powertrain.turbine_speed"]
    assert sel.sum() > 10000 and sorted(set(gear_all[sel])) == [1, 2, 3, 4]
    np.testing.assert_allclose(n_t[sel], n_kin[sel], rtol=1e-9, atol=1e-9)
    driving = t > t0 + 0.1
    assert np.all(n_e[driving] > n_t[driving])
    locked = driving & (run["powertrain.lockup"] == 1.0)
    assert locked.sum() > 1000
    slip = n_e[locked] - n_t[locked]
    assert np.all((slip > 0) & (slip < 2 * pt["lockup_slip"])), (slip.min(), slip.max())
    assert sorted(set(gear[: k100 + 1].astype(int))) == [1, 2, 3]  # 1 -> 2 -> 3 by 100 km/h at full throttle


# --------------------------------------------------------------------------- energy


def test_no_energy_from_nowhere_with_damping_off(vehicle):
    """The whole vehicle at rest in N, nothing on its inputs, dampers (and tyre damping) off, the
    body released from a heave, roll and pitch offset: the chassis' total mechanical energy
    must not grow. Semi-implicit Euler keeps a modified energy exactly; the true energy
    oscillates about it by at most dt*omega/2 of the oscillation energy per mode, so it can
    exceed its start value by at most dt*omega_max*E_osc, omega_max the wheel-hop mode
    sqrt((k_spring + 2*k_arb + Cz)/m_unsprung), dt the chassis' substep. With damping on, the
    same release only loses energy and settles."""
    release = {"chassis.heave0": 0.03, "chassis.roll0": 0.02, "chassis.pitch0": 0.01}
    free = run_scenario(vehicle, SCENARIOS / "coast_down_neutral.json", stop_time=5.0,
                        params={**release, "chassis.vx0": 0.0, "powertrain.v0": 0.0,
                                "chassis.damping_enabled": False})
    rest = run_scenario(vehicle, SCENARIOS / "coast_down_neutral.json", stop_time=0.01,
                        params={"chassis.vx0": 0.0, "powertrain.v0": 0.0, "chassis.damping_enabled": False})
    p = free.params("chassis")
    e = free["chassis.energy"]
    e_osc = e[0] - rest["chassis.energy"][0]
    assert e_osc > 50.0  # the offsets store a real amount of spring energy
    dt = p["max_substep"]
    omega_max = max(math.sqrt((p[f"k_spring_{a}"] + 2 * p[f"k_arb_{a}"] + p["VERTICAL_STIFFNESS"]) / p[f"m_unsprung_{a}"])
                    for a in ("f", "r"))
    bound = dt * omega_max * e_osc
    print(f"\nenergy: oscillation {e_osc:.2f} J, largest rise {e.max() - e[0]:.4f} J, allowed {bound:.3f} J")
    assert e.max() - e[0] <= bound
    assert abs(e[-1] - e[0]) <= bound  # no leak either
    for name in ("vx", "x", "y", "yaw_rate", "delta_fl", "chassis.omega_fl"):
        assert np.max(np.abs(free[name])) < 1e-9, name  # nothing drives it anywhere
    damped = run_scenario(vehicle, SCENARIOS / "coast_down_neutral.json", stop_time=3.0,
                          params={**release, "chassis.vx0": 0.0, "powertrain.v0": 0.0})
    ed = damped["chassis.energy"]
    assert ed.max() - ed[0] <= bound
    assert ed[-1] - rest["chassis.energy"][0] < 0.01 * e_osc  # the dampers took (nearly) all of it
