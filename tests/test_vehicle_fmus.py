"""Component tests of the bundled example vehicle FMUs (fmus/chassis, powertrain, brake,
steering, driver): each FMU on its own.

The FMUs are built from their C sources with orchestrator.fmubuild.build_fmu and driven one
at a time through their FMI 2.0 API (fmpy's FMU2Slave, with batched ctypes get/set). Everything
with more than one FMU (the vehicle system, its scenarios, ABS braking, the whole-vehicle
physics checks) runs through rtcosim itself: tests/test_vehicle_system.py. Step costs are
measured in benchmarks/vehicle.py, not asserted here.

Tolerances are derived from the physics and stated next to each check.
"""
from __future__ import annotations

import ctypes
import math
import sys
import tempfile
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
FMU_SRC = ROOT / "fmus"
BUILD = ROOT / "build" / "fmus"
SSP_DIR = ROOT / "ssp_configs" / "vehicle"
TIR = SSP_DIR / "tyre_205_55R16.tir"
NAMES = ("chassis", "powertrain", "brake", "steering", "driver", "track", "esc")
G = 9.81

sys.path.insert(0, str(FMU_SRC / "common"))
import fmigen  # noqa: E402

from fmpy import read_model_description  # noqa: E402  (fmpy is a dependency: a broken import fails)
from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,  # noqa: E402
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, fmi2StepFinishedTYPE)


# --------------------------------------------------------------------------- building


@pytest.fixture(scope="session")
def fmus() -> dict[str, Path]:
    from orchestrator.fmubuild import build_fmu

    return {name: build_fmu(FMU_SRC / name, BUILD / f"{name}.fmu") for name in NAMES}


def need(fmus, *names):
    missing = [n for n in names if n not in fmus]
    assert not missing, f"FMU(s) missing: {missing}"  # a missing FMU of the project fails, never skips


# --------------------------------------------------------------------------- raw FMI access

_libc = ctypes.CDLL(None)
_libc.calloc.restype = ctypes.c_void_p
_libc.calloc.argtypes = [ctypes.c_size_t, ctypes.c_size_t]
_libc.free.argtypes = [ctypes.c_void_p]
_UNZIPPED: dict[Path, tuple[str, object]] = {}


class Fmu:
    """One FMU instance, driven through the raw C functions with preallocated buffers."""

    def __init__(self, path: Path, name: str | None = None, params: dict | None = None,
                 init: bool = True):
        path = Path(path)
        if path not in _UNZIPPED:
            d = tempfile.mkdtemp(prefix="rtcosim-test-")
            with zipfile.ZipFile(path) as zf:
                zf.extractall(d)
            _UNZIPPED[path] = (d, read_model_description(path))
        self.unzipdir, self.md = _UNZIPPED[path]
        self.name = name or self.md.coSimulation.modelIdentifier
        self.vars = {v.name: v for v in self.md.modelVariables}
        self.messages: list[tuple[int, str]] = []

        def log(env, instance, status, category, message):
            self.messages.append((status, message.decode(errors="replace")))

        self._cb = fmi2CallbackFunctions()
        self._cb.logger = fmi2CallbackLoggerTYPE(log)
        self._cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(_libc.calloc)
        self._cb.freeMemory = fmi2CallbackFreeMemoryTYPE(_libc.free)
        self._cb.stepFinished = fmi2StepFinishedTYPE()
        self._cb.componentEnvironment = None
        self.slave = FMU2Slave(guid=self.md.guid, unzipDirectory=self.unzipdir,
                               modelIdentifier=self.md.coSimulation.modelIdentifier,
                               instanceName=self.name)
        self.slave.instantiate(callbacks=self._cb)
        self.dll = self.slave.dll
        self.c = self.slave.component
        self._dostep = self.dll.fmi2DoStep
        self.slave.setupExperiment(startTime=0.0)
        self.slave.enterInitializationMode()
        for k, v in (params or {}).items():
            self.set(k, v)
        if init:
            self.slave.exitInitializationMode()

    def vr(self, name: str) -> int:
        return self.vars[name].valueReference

    def set(self, name: str, value):
        v = self.vars[name]
        if v.type == "Real":
            self.slave.setReal([v.valueReference], [float(value)])
        elif v.type == "Integer":
            self.slave.setInteger([v.valueReference], [int(value)])
        else:
            self.slave.setBoolean([v.valueReference], [bool(value)])

    def get(self, name: str):
        v = self.vars[name]
        if v.type == "Real":
            return self.slave.getReal([v.valueReference])[0]
        if v.type == "Integer":
            return self.slave.getInteger([v.valueReference])[0]
        return bool(self.slave.getBoolean([v.valueReference])[0])

    def step(self, t: float, h: float):
        status = self._dostep(self.c, t, h, 1)
        if status > 1:
            raise RuntimeError(f"{self.name}: fmi2DoStep({t}, {h}) returned {status}: {self.messages[-3:]}")

    def reals(self, names):
        """A fast batched accessor: (getter, setter) for a fixed list of Real names."""
        n = len(names)
        vrs = (ctypes.c_uint * n)(*[self.vr(x) for x in names])
        buf = (ctypes.c_double * n)()
        get, set_ = self.dll.fmi2GetReal, self.dll.fmi2SetReal

        def getter():
            if get(self.c, vrs, n, buf) > 1:
                raise RuntimeError(f"{self.name}: fmi2GetReal({names}) failed")
            return list(buf)

        def setter(values):
            buf[:] = values
            if set_(self.c, vrs, n, buf) > 1:
                raise RuntimeError(f"{self.name}: fmi2SetReal({names}) failed")

        return getter, setter

    def free(self):
        try:
            self.slave.terminate()
        except Exception:
            pass
        self.slave.freeInstance()


# --------------------------------------------------------------------------- driving one FMU


def run_alone(fmu: Fmu, t_end: float, h: float, record: list[str], inputs: dict | None = None,
              every: int = 1, t0: float = 0.0):
    """Step one FMU on its own with inputs as functions of time."""
    getter, _ = fmu.reals(record)
    names = list(inputs or {})
    setter = fmu.reals(names)[1] if names else None
    rec = {k: [] for k in ("t", *record)}
    n = int(round(t_end / h))
    for k in range(n):
        t = t0 + k * h
        if setter:
            setter([inputs[x](t) if callable(inputs[x]) else inputs[x] for x in names])
        fmu.step(t, h)
        if (k + 1) % every == 0:
            rec["t"].append(t + h)
            for name, val in zip(record, getter()):
                rec[name].append(val)
    return rec


# --------------------------------------------------------------------------- helpers: tyre physics


def tir_values() -> dict:
    return fmigen.read_tir(TIR)


def mf_fx0(tir: dict, fz: float, kappa: float, mu: float = 1.0) -> float:
    """MF 5.2 pure longitudinal force, written out from the formula (independent of the C code)."""
    fz0 = tir["FNOMIN"] * tir["LFZO"]
    dfz = (fz - fz0) / fz0
    c = tir["PCX1"] * tir["LCX"]
    d = (tir["PDX1"] + tir["PDX2"] * dfz) * tir["LMUX"] * mu * fz
    e = min(1.0, (tir["PEX1"] + tir["PEX2"] * dfz + tir["PEX3"] * dfz ** 2) * (1 - tir["PEX4"] * math.copysign(1, kappa)))
    k = fz * (tir["PKX1"] + tir["PKX2"] * dfz) * math.exp(tir["PKX3"] * dfz) * tir["LKX"]
    b = k / (c * d)
    return d * math.sin(c * math.atan(b * kappa - e * (b * kappa - math.atan(b * kappa))))


def mu_x_range(tir: dict, fz_lo: float, fz_hi: float, mu: float = 1.0) -> tuple[float, float, float, float]:
    """(min, max) sliding friction at kappa = -1 and (min, max) peak braking friction over a
    load range, on a road of friction scale mu (which also steepens the curve: B = K/(C*D))."""
    slide, peak = [], []
    for i in range(21):
        fz = fz_lo + (fz_hi - fz_lo) * i / 20
        slide.append(-mf_fx0(tir, fz, -1.0, mu) / fz)
        peak.append(max(-mf_fx0(tir, fz, -k / 200, mu) / fz for k in range(1, 200)))
    return min(slide), max(slide), min(peak), max(peak)


def chassis_params() -> dict:
    """Start values of the chassis FMU's parameters, from its spec."""
    spec = _load_spec("chassis")
    return {v.name: v.start for v in spec.variables() if v.causality == "parameter"}


def _load_spec(name):
    import importlib.util

    s = importlib.util.spec_from_file_location(f"spec_{name}", FMU_SRC / name / "spec.py")
    mod = importlib.util.module_from_spec(s)
    s.loader.exec_module(mod)
    return mod


def vehicle_mass(p: dict) -> float:
    return p["m_sprung"] + 2 * p["m_unsprung_f"] + 2 * p["m_unsprung_r"]


def rolling_radius(tir: dict, fz: float) -> float:
    """MF 5.2 effective rolling radius R_e(Fz) (BREFF, DREFF, FREFF), from the formula: the radius
    that defines the longitudinal slip and, in the chassis, the lever arm of F_x on the wheel."""
    fz0 = tir["FNOMIN"] * tir["LFZO"]
    fn = max(fz, 0.0) / fz0
    return tir["UNLOADED_RADIUS"] - fz0 / tir["VERTICAL_STIFFNESS"] * (
        tir["DREFF"] * math.atan(tir["BREFF"] * fn) + tir["FREFF"] * fn)


def static_radii(p: dict, tir: dict) -> tuple[float, float]:
    """Mean loaded radius R_l and effective rolling radius R_e at the static wheel loads."""
    m = vehicle_mass(p)
    fz = m * G / 4
    rl = tir["UNLOADED_RADIUS"] - fz / tir["VERTICAL_STIFFNESS"]
    return rl, rolling_radius(tir, fz)


def quadratic_drag_speed(v0: float, a: float, b: float, t: float) -> float:
    """Solution of dv/dt = -a - b v^2 (constant force plus aero drag), until standstill."""
    s = math.sqrt(a / b)
    arg = math.atan(v0 / s) - math.sqrt(a * b) * t
    return s * math.tan(arg) if arg > 0 else 0.0


WHEELS = ("fl", "fr", "rl", "rr")


# --------------------------------------------------------------------------- generic checks


def test_every_fmu_validates(fmus):
    from fmpy.validation import validate_fmu

    assert "chassis" in fmus
    for name, path in fmus.items():
        assert validate_fmu(str(path)) == [], name
        md = read_model_description(path)
        assert md.coSimulation.canGetAndSetFMUstate, name
        assert md.fmiVersion == "2.0"


def test_generated_interface_files_are_current():
    """modelDescription.xml, build.json, README tables, .ssv and .ssd are what the specs make."""
    import importlib.util

    s = importlib.util.spec_from_file_location("rtcosim_fmus_generate", FMU_SRC / "generate.py")
    gen = importlib.util.module_from_spec(s)
    s.loader.exec_module(gen)
    stale = [str(p.relative_to(ROOT)) for p, text in gen.expected_files().items()
             if not p.exists() or p.read_text() != text]
    assert stale == [], "run python fmus/generate.py"


def test_model_vars_h_from_the_model_description_is_the_one_the_spec_makes():
    """The build makes model_vars.h from the committed modelDescription.xml; that is the header
    the spec itself gives (start values, kinds, names, GUID), for every vehicle FMU."""
    import importlib.util

    for name in NAMES:
        s = importlib.util.spec_from_file_location(f"spec_{name}", FMU_SRC / name / "spec.py")
        spec = importlib.util.module_from_spec(s)
        s.loader.exec_module(spec)
        variables = spec.variables()
        from_spec = fmigen.vars_header(name, variables, fmigen.make_guid(name, variables))
        assert fmigen.model_description_vars_header(FMU_SRC / name / "modelDescription.xml") == from_spec, name


def test_the_build_generates_model_vars_h_with_the_value_references_of_the_model_description(fmus):
    """model_vars.h is made at build time (never committed) and packed into the FMU's sources/:
    every R_/I_/B_ index plus its base is the variable's valueReference in the XML."""
    import re

    for name, path in fmus.items():
        assert not (FMU_SRC / name / "sources" / "model_vars.h").exists(), "generated at build time only"
        with zipfile.ZipFile(path) as zf:
            header = zf.read("sources/model_vars.h").decode()
        md = read_model_description(path)
        base = {"R": 0, "I": int(re.search(r"#define VR_INTEGER_BASE (\d+)", header)[1]),
                "B": int(re.search(r"#define VR_BOOLEAN_BASE (\d+)", header)[1])}
        kind = {"Real": "R", "Integer": "I", "Boolean": "B"}
        macros = {(m[1], m[2]): int(m[3]) for m in re.finditer(r"#define ([RIB])_(\w+) (\d+) ", header)}
        assert len(macros) == len(md.modelVariables), name
        for v in md.modelVariables:
            k = kind[v.type]
            assert base[k] + macros[(k, v.name)] == v.valueReference, (name, v.name)
        assert f'#define MODEL_GUID "{md.guid}"' in header, name


def test_tyre_parameters_equal_the_tir_file(fmus):
    md = read_model_description(fmus["chassis"])
    starts = {v.name: v.start for v in md.modelVariables if v.causality == "parameter"}
    tir = tir_values()
    numeric = {k: v for k, v in tir.items() if isinstance(v, float) and k != "FILE_VERSION"}
    assert len(numeric) > 120
    for key, value in numeric.items():
        assert key in starts, f"{key} of the .tir is not a chassis parameter"
        assert float(starts[key]) == value, key
    for key in ("PCX1", "PDX1", "PKY1", "FNOMIN", "UNLOADED_RADIUS", "LONGVL", "QSY1", "PTX1", "PTY1"):
        assert key in starts
    # credible 205/55 R16: radius from the size code, friction and stiffness in range
    assert abs(tir["UNLOADED_RADIUS"] - (16 * 0.0254 / 2 + 0.205 * 0.55)) < 0.005
    assert 1.0 <= tir["PDX1"] <= 1.3 and 0.9 <= tir["PDY1"] <= 1.2
    assert 150e3 <= tir["VERTICAL_STIFFNESS"] <= 300e3


# --------------------------------------------------------------------------- chassis


def test_chassis_rests_in_static_equilibrium(fmus):
    p = chassis_params()
    f = Fmu(fmus["chassis"])
    r = run_alone(f, 2.0, 0.001, ["z", "roll", "pitch", "vx", "x", *[f"Fz_{w}" for w in WHEELS]], every=100)
    m = vehicle_mass(p)
    # the initial state is the analytic equilibrium: nothing moves (round-off only)
    assert max(abs(z - p["h_cg"]) for z in r["z"]) < 1e-9
    assert max(abs(x) for x in r["x"] + r["vx"] + r["roll"] + r["pitch"]) < 1e-9
    fz = [r[f"Fz_{w}"][-1] for w in WHEELS]
    assert sum(fz) == pytest.approx(m * G, rel=1e-9)
    # static axle loads from the centre-of-gravity position
    L = p["lf"] + p["lr"]
    front = (p["m_sprung"] * p["lr"] / L / 2 + p["m_unsprung_f"]) * G
    assert fz[0] == pytest.approx(front, rel=1e-9) and fz[1] == pytest.approx(front, rel=1e-9)
    f.free()


def test_coast_down_matches_drag_and_rolling_resistance(fmus):
    """Zero torques from 30 m/s: (m + sum(Iw)/Re^2) dv/dt = -QSY1*m*g*R0/Re - 0.5*rho*cd*A*v^2.

    Each wheel: Iw*omega' = -Re*Fx - My (F_x acts on the wheel with the lever arm Re, the
    radius of the slip definition), omega = vx/Re at its small slip, so Fx = -My/Re - Iw*vx'/Re^2;
    My = QSY1*R0*Fz."""
    p, tir = chassis_params(), tir_values()
    f = Fmu(fmus["chassis"], params={"vx0": 30.0})
    r = run_alone(f, 20.0, 0.001, ["vx", "vy", "yaw_rate"], every=1000)
    m = vehicle_mass(p)
    _, re = static_radii(p, tir)
    m_eff = m + (2 * p["I_wheel_f"] + 2 * p["I_wheel_r"]) / re ** 2
    f_rr = tir["QSY1"] * m * G * tir["UNLOADED_RADIUS"] / re
    c = 0.5 * p["rho_air"] * p["cd"] * p["frontal_area"]
    for t, v in zip(r["t"], r["vx"]):
        expect = quadratic_drag_speed(30.0, f_rr / m_eff, c / m_eff, t)
        # The analytic model lumps the four radii into their static mean; the real ones
        # differ by < 0.1 mm of 307 mm (R_e moves by (DREFF*BREFF/(1+(BREFF*Fz/Fz0)^2) + FREFF)/Cz
        # = 0.11/Cz per N of the 100 N axle-load difference) and the wheels run at a slip of
        # ~5e-4: both change the resistances by < 0.5 %, i.e. < 0.5 % of the speed lost.
        assert abs(v - expect) < 0.005 * (30.0 - expect) + 1e-3, (t, v, expect)
    assert 23.0 < r["vx"][-1] < 26.0  # a credible coast-down: ~6 m/s lost in 20 s from 30 m/s
    assert max(abs(x) for x in r["vy"] + r["yaw_rate"]) < 1e-9  # straight means straight
    f.free()


def test_braking_below_the_friction_limit_gives_torque_over_radius(fmus):
    """300 N.m on each wheel from 20 m/s: deceleration (4*Tb/Re + rolling resistance + drag)/m_eff,
    m_eff = m + sum(Iw)/Re^2 (F_x's lever arm on the wheel is R_e, as in the coast-down)."""
    p, tir = chassis_params(), tir_values()
    tb = 300.0
    f = Fmu(fmus["chassis"], params={"vx0": 20.0})
    r = run_alone(f, 3.0, 0.001, ["vx", "kappa_fl", "kappa_rl", "pitch"],
                  inputs={f"brake_torque_{w}": tb for w in WHEELS}, every=500)
    m = vehicle_mass(p)
    _, re = static_radii(p, tir)
    m_eff = m + (2 * p["I_wheel_f"] + 2 * p["I_wheel_r"]) / re ** 2
    a = (4 * tb / re + tir["QSY1"] * m * G * tir["UNLOADED_RADIUS"] / re) / m_eff
    b = 0.5 * p["rho_air"] * p["cd"] * p["frontal_area"] / m_eff
    expect = quadratic_drag_speed(20.0, a, b, 3.0)
    # pitch moves ~400 N per wheel to the front: R_e changes by 0.11/Cz per N (see the
    # coast-down), 0.2 mm (0.07 %), which cancels to first order in the total force; slips of
    # 1-2 % change the wheels' inertia term (3 % of m_eff) by 2 %: 1 % of the speed lost is ample
    # (R_l as the lever would be 2.8 % more force: the check tells the two apart)
    assert abs(r["vx"][-1] - expect) < 0.01 * (20.0 - expect), (r["vx"][-1], expect)
    assert -0.05 < r["kappa_fl"][-1] < 0 and -0.05 < r["kappa_rl"][-1] < 0
    assert r["pitch"][-1] > 0  # nose down under braking (ISO: positive pitch)
    f.free()


@pytest.mark.parametrize("mu", [1.0, 0.5])
def test_locked_wheel_braking_is_bounded_by_tyre_friction(fmus, mu):
    """Brake torques far above the lock-up torque: all wheels lock and the deceleration is
    the sliding friction of the tyres, between min(mu_slide(Fz))*g and max(mu_slide(Fz))*g
    over the wheel loads actually seen (plus aero drag), and below the peak."""
    p, tir = chassis_params(), tir_values()
    f = Fmu(fmus["chassis"], params={"vx0": 27.78, "mu": mu})
    rec = ["vx", "ax", *[f"omega_{w}" for w in WHEELS], *[f"Fz_{w}" for w in WHEELS], *[f"kappa_{w}" for w in WHEELS]]
    r = run_alone(f, 9.0, 0.001, rec, inputs={f"brake_torque_{w}": 4000.0 for w in WHEELS}, every=1)
    m = vehicle_mass(p)
    window = [i for i, t in enumerate(r["t"]) if 0.5 <= t <= 1.5]
    fz = [r[f"Fz_{w}"][i] for w in WHEELS for i in window]
    s_lo, s_hi, pk_lo, pk_hi = mu_x_range(tir, min(fz), max(fz), mu)
    v_mean = sum(r["vx"][i] for i in window) / len(window)
    # aero drag adds to the tyre forces; rolling resistance does not: a locked wheel's
    # resisting torque only adds to the brake torque that already holds it
    extra = 0.5 * p["rho_air"] * p["cd"] * p["frontal_area"] * v_mean ** 2 / m
    decel = -sum(r["ax"][i] for i in window) / len(window)
    # sum(Fx) = sum(mu_slide(Fz_i)*Fz_i) lies between min and max of mu_slide times m*g;
    # 0.02 m/s^2 covers the pitch transient's share of the window average
    assert s_lo * G - 0.02 < decel - extra < s_hi * G + 0.02, (decel, extra, s_lo, s_hi)
    assert decel - extra < pk_lo * G  # locked wheels brake less than at the friction peak
    assert pk_hi < mu * 1.3  # the road scale really scales the friction
    for w in WHEELS:
        assert r[f"omega_{w}"][window[-1]] == 0.0 and r[f"kappa_{w}"][window[-1]] == pytest.approx(-1.0, abs=1e-6)
    # the stopped car stays stopped: no spring-back from the tyre deflection, no creep
    assert abs(r["vx"][-1]) < 0.01
    f.free()


def test_no_energy_from_nowhere_with_damping_off(fmus):
    """Body released from a heave, roll and pitch offset, damping off, no inputs: the total
    mechanical energy is conserved. Semi-implicit Euler is symplectic: its energy error stays
    bounded, of order dt*omega of the oscillation energy; for the wheel-hop mode
    (omega = sqrt((k_s + Cz)/m_u) ~ 80 rad/s) and dt = 0.25 ms that is ~2 %: allow 1 % of the
    oscillation energy above the start value (any real energy source would grow without bound)."""
    base = Fmu(fmus["chassis"], params={"damping_enabled": False})
    e_static = base.get("energy")
    base.free()
    f = Fmu(fmus["chassis"], params={"heave0": 0.03, "roll0": 0.02, "pitch0": 0.01, "damping_enabled": False})
    r = run_alone(f, 5.0, 0.001, ["energy", "vx", "vy"], every=1)
    e0 = r["energy"][0]
    osc = e0 - e_static
    assert osc > 50.0  # the offsets store a real amount of spring energy
    assert max(r["energy"]) - e0 < 0.01 * osc
    assert abs(r["energy"][-1] - e0) < 0.01 * osc  # and it does not leak either
    f.free()
    # with damping on, the same release loses the oscillation energy and settles
    f = Fmu(fmus["chassis"], params={"heave0": 0.03, "roll0": 0.02, "pitch0": 0.01})
    r = run_alone(f, 3.0, 0.001, ["energy"], every=1)
    assert max(r["energy"]) <= r["energy"][0] + 0.01 * osc
    assert r["energy"][-1] - e_static < 0.01 * osc
    f.free()


@pytest.mark.parametrize("torque", [60.0, 150.0, 800.0])
def test_drive_torque_energy_balance_has_no_energy_from_nowhere(fmus, torque):
    """Rear-wheel drive torque T on each rear wheel from 20 m/s for 5 s, straight, default
    parameters (dampers on). Energy balance of the model, with E the `energy` output:

        E_end - E_start = W_drive - W_drag - W_rr - W_slip + W_pitch - W_damp

      * W_drive = integral(T*(omega_rl + omega_rr) dt), the work of the drive torques;
      * W_drag = integral(0.5*rho*cd*A*|V|*vx^2 dt), W_rr = integral(sum(My_i*|omega_i|) dt) with
        My = QSY1*LMY*R0*Fz (QSY2..4 = 0): the resistive losses, from the chassis' own parameters;
      * W_slip = integral(sum(Fx_i*(Re_i*omega_i - vx)) dt): what the tyres take from the wheels
        (Fx*Re*omega, F_x's lever arm being the rolling radius that defines the slip) minus
        what they give the vehicle (Fx*vx); slip dissipation plus carcass energy (not in E, zero
        at the start): >= 0. With R_l < R_e as the lever this would be a gain;
      * W_pitch = integral(-(h_cg - h_pc)*sum(Fx)*q dt): the work of the traction's pitch moment in
        the small-angle body model (the squat), which the pitch springs store and the dampers
        take (W_damp): the pitch, heave and wheel-hop energy starts at its static minimum, so
        0 <= W_damp <= W_pitch. Tens of J here.
    Hence, with e the integration error:
        upper: E_end - E_start <= W_drive - W_drag - W_rr + W_pitch + e   (W_slip, W_damp >= 0)
        lower: E_end - E_start >= W_drive - W_drag - W_rr - W_slip - e    (W_damp <= W_pitch)
    and E_end - E_start <= W_drive (the plain statement).
    e: the kinetic-energy changes of semi-implicit Euler are exact for forces held over a substep
    dt (force * dt * mean velocity); the work integrals here are trapezoids over the h = 1 ms
    samples. Both are first-order sums of each power P, off from its integral by at most
    (h/2 + dt) * TV(P) (TV: total variation over the run); the symplectic error of the vertical
    modes adds at most dt*omega_hop*W_pitch (omega_hop = sqrt((k_spring + 2*k_arb + Cz)/m_u)).
    With the loaded radius R_l as F_x's lever arm (the old chassis) the upper bound failed by
    600 J, 1900 J and 1300 J (1.5 %, 1.8 %, 0.17 % of W_drive) at 60, 150 and 800 N.m, against
    e = 0.4, 3.7 and 105 J."""
    p, tir = chassis_params(), tir_values()
    assert tir["QSY2"] == tir["QSY3"] == tir["QSY4"] == 0.0  # else My needs those terms
    h, t_end, dt = 0.001, 5.0, p["max_substep"]
    c = 0.5 * p["rho_air"] * p["cd"] * p["frontal_area"]
    arm = p["h_cg"] - p["h_pc"]
    rec = ["energy", "vx", "vy", "yaw_rate", "roll", "pitch_rate",
           *[f"{q}_{w}" for q in ("omega", "Fz", "Fx") for w in WHEELS]]
    f = Fmu(fmus["chassis"], params={"vx0": 20.0})
    start = dict(zip(rec, f.reals(rec)[0]()))
    r = run_alone(f, t_end, h, rec, inputs={"drive_torque_rl": torque, "drive_torque_rr": torque})
    f.free()
    r = {k: [start[k]] + r[k] for k in rec}
    n = len(r["vx"])
    assert max(abs(x) for k in ("vy", "yaw_rate", "roll") for x in r[k]) < 1e-9  # straight: vcx = vx
    powers = {k: [] for k in ("drive", "drag", "rr", "slip", "pitch")}
    for j in range(n):
        om = [r[f"omega_{w}"][j] for w in WHEELS]
        fz = [r[f"Fz_{w}"][j] for w in WHEELS]
        fx = [r[f"Fx_{w}"][j] for w in WHEELS]
        v = r["vx"][j]
        powers["drive"].append(torque * (om[2] + om[3]))
        powers["drag"].append(c * abs(v) * v * v)
        powers["rr"].append(sum(tir["QSY1"] * tir["LMY"] * tir["UNLOADED_RADIUS"] * fz[i] * abs(om[i]) for i in range(4)))
        powers["slip"].append(sum(fx[i] * (rolling_radius(tir, fz[i]) * om[i] - v) for i in range(4)))
        powers["pitch"].append(-arm * sum(fx) * r["pitch_rate"][j])

    def cumulative(x):
        out, s = [0.0], 0.0
        for a, b in zip(x, x[1:]):
            s += 0.5 * h * (a + b)
            out.append(s)
        return out

    work = {k: cumulative(x) for k, x in powers.items()}
    W = {k: x[-1] for k, x in work.items()}
    omega_hop = max(math.sqrt((p[f"k_spring_{a}"] + 2 * p[f"k_arb_{a}"] + tir["VERTICAL_STIFFNESS"]) / p[f"m_unsprung_{a}"])
                    for a in ("f", "r"))
    tv = sum(sum(abs(b - a) for a, b in zip(x, x[1:])) for x in powers.values())
    e = (h / 2 + dt) * tv + dt * omega_hop * abs(W["pitch"])
    gained = r["energy"][-1] - r["energy"][0]
    net = W["drive"] - W["drag"] - W["rr"]
    print(f"\nT = {torque:.0f} N.m: E gained {gained:.1f} J, W_drive {W['drive']:.1f}, drag {W['drag']:.1f}, "
          f"rr {W['rr']:.1f}, slip {W['slip']:.1f}, pitch {W['pitch']:.2f} J; "
          f"gain beyond drive - losses {100 * (gained - net) / W['drive']:+.3f} % of W_drive; "
          f"residual {gained - (net - W['slip'] + W['pitch']):.2f} J, e = {e:.2f} J")
    assert r["vx"][-1] > r["vx"][0] + 0.2  # 2T/Re beats drag and rolling resistance (~300 N at 20 m/s)
    assert gained <= W["drive"]
    # the tyres never give energy back: cumulative slip work >= 0 throughout, and it is a real loss
    assert min(work["slip"]) >= -e and W["slip"] > 0.0
    # the squat: the traction lifts the nose (q < 0 while sum(Fx) > 0), a side term of the balance
    assert 0.0 <= W["pitch"] < 1e-3 * W["drive"]
    assert gained <= net + W["pitch"] + e, (gained, net, W["pitch"], e)
    assert gained >= net - W["slip"] - e, (gained, net, W["slip"], e)


def test_steady_cornering_is_consistent_and_understeers(fmus):
    p = chassis_params()
    L = p["lf"] + p["lr"]
    delta = 0.02
    f = Fmu(fmus["chassis"], params={"vx0": 20.0})
    r = run_alone(f, 4.0, 0.001, ["vx", "vy", "yaw_rate", "ay", "roll", "alpha_fl", "alpha_rl", "Fy_fl",
                                  "Fz_fl", "Fz_fr", "rack_force"],
                  inputs={"delta_fl": delta, "delta_fr": delta}, every=100)
    v, yaw, ay = r["vx"][-1], r["yaw_rate"][-1], r["ay"][-1]
    assert yaw > 0 and ay > 0  # left steer turns left (ISO)
    assert ay == pytest.approx(v * yaw, rel=0.03)  # steady state: ay = v*r (vy' ~ 0)
    assert r["roll"][-1] > 0  # rolls out of the turn: right side down
    assert r["Fz_fr"][-1] > r["Fz_fl"][-1]  # load moves to the outer wheels
    assert r["alpha_fl"][-1] < 0 < r["Fy_fl"][-1]  # ISO: negative slip angle, positive side force
    assert r["rack_force"][-1] < 0  # the tyres push the rack back to the centre
    k_us = (delta - L * yaw / v) / ay  # understeer gradient, rad per m/s^2
    assert 0.0005 < k_us < 0.01, k_us
    f.free()


def test_chassis_rejects_bad_parameters_through_the_logger(fmus):
    from fmpy.fmi1 import FMICallException

    for name, value, words in (("m_sprung", -1310.0, "m_sprung"), ("PKY1", 20.0, "PKY1"),
                               ("max_substep", 0.01, "max_substep")):
        f = Fmu(fmus["chassis"], params={name: value}, init=False)
        with pytest.raises(FMICallException):
            f.slave.exitInitializationMode()
        errors = [msg for status, msg in f.messages if status >= 3]
        assert any(words in msg for msg in errors), f.messages
        f.slave.freeInstance()


# --------------------------------------------------------------------------- powertrain


def powertrain_params() -> dict:
    return {v.name: v.start for v in _load_spec("powertrain").variables() if v.causality == "parameter"}


def wot_curve(p: dict, rpm: float) -> float:
    """Linear interpolation in the full-load table (the parameters wot_torque_<rpm>)."""
    pts = sorted((int(k.split("_")[-1]), v) for k, v in p.items() if k.startswith("wot_torque_"))
    xs, ys = [x for x, _ in pts], [y for _, y in pts]
    if rpm <= xs[0]:
        return ys[0]
    for (x0, y0), (x1, y1) in zip(pts, pts[1:]):
        if rpm <= x1:
            return y0 + (y1 - y0) * (rpm - x0) / (x1 - x0)
    return ys[-1]


def friction(p: dict, rpm: float) -> float:
    n = rpm / 1000
    return -(p["friction_c0"] + p["friction_c1"] * n + p["friction_c2"] * n * n)


@pytest.mark.parametrize("rpm", [1100, 2000, 3700, 4750, 5800, 6500])
def test_engine_torque_is_the_full_load_map_interpolated_by_throttle(fmus, rpm):
    """Dyno mode holds the engine speed: after the turbo has settled (5 s >> tau_turbo) the
    torque is T_fric(n) + throttle*(T_wot(n) - T_fric(n)) with T_wot linear between breakpoints."""
    need(fmus, "powertrain")
    p = powertrain_params()
    for thr in (1.0, 0.6, 0.25, 0.0):
        f = Fmu(fmus["powertrain"], params={"dyno_mode": True, "dyno_speed": rpm})
        r = run_alone(f, 5.0, 0.002, ["engine_torque", "engine_speed", "drive_torque_rl", "fuel_flow"],
                      inputs={"throttle": thr}, every=2500)
        expect = friction(p, rpm) + thr * (wot_curve(p, rpm) - friction(p, rpm))
        # turbo lag residue after 5 s: exp(-5/tau) with tau <= 0.35*2500/1100 s: < 0.2 % of the boosted part
        assert r["engine_torque"][-1] == pytest.approx(expect, abs=0.002 * wot_curve(p, rpm) + 1e-9)
        assert r["engine_speed"][-1] == pytest.approx(rpm)
        assert r["drive_torque_rl"][-1] == 0.0
        if thr == 0.0:
            assert r["fuel_flow"][-1] == 0.0  # overrun fuel cut-off
        else:  # g/s from the BSFC map: between 200 and 1400 g/kWh of the brake power
            pw = max(r["engine_torque"][-1], 10.0) * rpm * math.pi / 30 / 1000
            assert 200 * pw / 3600 < r["fuel_flow"][-1] < 1400 * pw / 3600
        f.free()


def test_turbo_lag_delays_the_boosted_torque(fmus):
    need(fmus, "powertrain")
    p = powertrain_params()
    f = Fmu(fmus["powertrain"], params={"dyno_mode": True, "dyno_speed": 3000.0})
    r = run_alone(f, 3.0, 0.002, ["engine_torque", "boost"], inputs={"throttle": lambda t: 0.0 if t < 1.0 else 1.0},
                  every=1)
    t = r["t"]
    first = next(i for i, x in enumerate(t) if x > 1.0 + 1e-9)
    t_wot = wot_curve(p, 3000)
    # the naturally aspirated share comes at once, the rest with the turbo time constant
    assert r["engine_torque"][first] == pytest.approx(p["na_fraction"] * t_wot, rel=0.02)
    i_tau = next(i for i, x in enumerate(t) if x >= 1.0 + p["tau_turbo"] - 1e-9)
    share = (r["engine_torque"][i_tau] - p["na_fraction"] * t_wot) / ((1 - p["na_fraction"]) * t_wot)
    assert share == pytest.approx(1 - math.exp(-1), abs=0.02)  # one time constant: 63 %
    f.free()


def test_converter_stall_and_creep(fmus):
    """Vehicle held still in D: the engine settles where its torque equals the converter
    capacity, n_stall = K_stall*sqrt(T_engine), and each rear wheel gets
    TR_stall*T_engine*i_1*i_fd*eta/2 (open differential)."""
    need(fmus, "powertrain")
    p = powertrain_params()
    f = Fmu(fmus["powertrain"])
    r = run_alone(f, 4.0, 0.002, ["engine_speed", "engine_torque", "drive_torque_rl", "drive_torque_rr",
                                  "drive_torque_fl"], inputs={"throttle": 1.0, "omega_rl": 0.0, "omega_rr": 0.0},
                  every=100)
    te, n = r["engine_torque"][-1], r["engine_speed"][-1]
    assert n == pytest.approx(p["tc_k_stall"] * math.sqrt(te), rel=0.005)
    wheel = p["tc_tr_stall"] * te * p["gear_ratio_1"] * p["final_drive"] * p["efficiency"] / 2
    assert r["drive_torque_rl"][-1] == pytest.approx(wheel, rel=0.005)
    assert r["drive_torque_rr"][-1] == r["drive_torque_rl"][-1] and r["drive_torque_fl"][-1] == 0.0
    assert 1800 < n < 2800  # a credible stall speed for a 2.0 l turbo automatic
    f.free()
    # idle: the idle controller holds idle_speed in N and against the creep load in D
    for sel, sign in ((2, 0), (3, 1), (1, -1)):
        f = Fmu(fmus["powertrain"], params={"gear_selector": sel})
        r = run_alone(f, 6.0, 0.002, ["engine_speed", "drive_torque_rl"], every=100,
                      inputs={"throttle": 0.0, "omega_rl": 0.0, "omega_rr": 0.0})
        assert r["engine_speed"][-1] == pytest.approx(p["idle_speed"], abs=5.0)
        assert (r["drive_torque_rl"][-1] > 50) if sign > 0 else (r["drive_torque_rl"][-1] < -50 if sign < 0
                                                                   else r["drive_torque_rl"][-1] == 0.0)
        f.free()


def test_park_lock_resists_rolling(fmus):
    need(fmus, "powertrain")
    f = Fmu(fmus["powertrain"], params={"gear_selector": 0})
    f.set("omega_rl", 2.0)
    f.set("omega_rr", -1.0)
    f.step(0.0, 0.002)
    assert f.get("drive_torque_rl") < 0 < f.get("drive_torque_rr") and f.get("gear") == 0
    f.free()


@pytest.mark.parametrize("thr", [0.0, 0.3, 1.0])
def test_shift_schedule(fmus, thr):
    """Wheel speed ramped up then down at constant throttle: every upshift k->k+1 starts at
    v_up = up_v0 + (up_v1 - up_v0)*throttle, every downshift at the matching down line
    (to within the 0.014 km/h the ramp moves in one 2 ms step), one gear at a time."""
    need(fmus, "powertrain")
    p = powertrain_params()
    f = Fmu(fmus["powertrain"])
    rw = p["wheel_radius"]
    vmax = 250 / 3.6 if thr > 0.5 else 140 / 3.6
    rate = 2.0  # m/s^2
    t_up = vmax / rate
    ramp = lambda t: (rate * t if t < t_up else max(0.0, vmax - rate * (t - t_up))) / rw  # noqa: E731
    gear_vr = f.vr("gear")
    setter = f.reals(["throttle", "omega_rl", "omega_rr"])[1]
    gear = (ctypes.c_int * 1)()
    vr = (ctypes.c_uint * 1)(gear_vr)
    prev, events, h = f.get("gear"), [], 0.002
    for k in range(int(2 * t_up / h) + 500):
        t = k * h
        w = ramp(t)
        setter([thr, w, w])
        f.step(t, h)
        f.dll.fmi2GetInteger(f.c, vr, 1, gear)
        if gear[0] != prev:
            events.append((prev, gear[0], w * rw * 3.6))
            prev = gear[0]
    ups = [(a, b, v) for a, b, v in events if b > a]
    downs = [(a, b, v) for a, b, v in events if b < a]
    assert [(a, b) for a, b, _ in ups] == [(k, k + 1) for k in range(1, 6)]  # vmax is above every line
    for a, b, v in ups:
        line = p[f"up{a}{b}_v0"] + (p[f"up{a}{b}_v1"] - p[f"up{a}{b}_v0"]) * thr
        assert line < v < line + 0.02, (a, b, v, line)
    for a, b, v in downs:
        line = p[f"dn{a}{b}_v0"] + (p[f"dn{a}{b}_v1"] - p[f"dn{a}{b}_v0"]) * thr
        assert line - 0.02 < v < line, (a, b, v, line)
    assert [(a, b) for a, b, _ in downs] == [(k + 1, k) for k in range(len(downs), 0, -1)]
    assert prev == 1
    f.free()


def test_powertrain_rejects_bad_parameters(fmus):
    need(fmus, "powertrain")
    from fmpy.fmi1 import FMICallException

    for name, value in (("engine_inertia", -0.2), ("dn21_v0", 20.0), ("gear_ratio_3", 2.5), ("efficiency", 1.5)):
        f = Fmu(fmus["powertrain"], params={name: value}, init=False)
        with pytest.raises(FMICallException):
            f.slave.exitInitializationMode()
        assert any(status >= 3 for status, _ in f.messages)
        f.slave.freeInstance()


# --------------------------------------------------------------------------- brake


def brake_params() -> dict:
    return {v.name: v.start for v in _load_spec("brake").variables() if v.causality == "parameter"}


def booster_out(p: dict, pedal: float) -> float:
    f_in = pedal * p["pedal_ratio"] - p["booster_threshold"]
    if f_in <= 0:
        return 0.0
    return f_in + min((p["booster_ratio"] - 1) * f_in, p["booster_max_assist"])


@pytest.mark.parametrize("pedal", [60.0, 150.0, 300.0, 600.0])
def test_brake_pressure_and_caliper_torque(fmus, pedal):
    """Static pedal force: p_master = booster(F*i_pedal)/A_mc; rear pressure through the
    proportioning valve; caliper torque = p * A_piston * mu_pad * r_eff * 2 at every wheel."""
    need(fmus, "brake")
    p = brake_params()
    f = Fmu(fmus["brake"])
    r = run_alone(f, 0.6, 0.002, ["p_master", "booster_force", "pedal_travel", *[f"p_{w}" for w in WHEELS],
                                  *[f"brake_torque_{w}" for w in WHEELS]], inputs={"pedal_force": pedal}, every=300)
    a_mc = math.pi / 4 * p["master_diameter"] ** 2
    pm = booster_out(p, pedal) / a_mc / 1e5
    assert r["booster_force"][-1] == pytest.approx(booster_out(p, pedal))
    assert r["p_master"][-1] == pytest.approx(pm, rel=1e-12)
    knee = p["pv_knee"]
    p_rear = pm if pm <= knee else knee + p["pv_ratio"] * (pm - knee)
    # 0.6 s after the step the wheel pressure has settled: exp(-0.6/tau_apply) ~ 3e-7
    for w, pe in zip(WHEELS, (pm, pm, p_rear, p_rear)):
        assert r[f"p_{w}"][-1] == pytest.approx(pe, rel=1e-5)
        front = w in ("fl", "fr")
        area = math.pi / 4 * p["piston_diameter_f" if front else "piston_diameter_r"] ** 2
        mu = p["pad_mu_f" if front else "pad_mu_r"]
        reff = p["r_eff_f" if front else "r_eff_r"]
        assert r[f"brake_torque_{w}"][-1] == pytest.approx(r[f"p_{w}"][-1] * 1e5 * area * mu * reff * 2, rel=1e-12)
    assert 0.01 < r["pedal_travel"][-1] < 0.15  # credible pedal travel
    f.free()


def test_booster_knee_point_and_front_bias(fmus):
    need(fmus, "brake")
    p = brake_params()
    knee_pedal = (p["booster_max_assist"] / (p["booster_ratio"] - 1) + p["booster_threshold"]) / p["pedal_ratio"]
    forces = [knee_pedal * k for k in (0.5, 0.9, 1.1, 1.5)]
    out = []
    for pedal in forces:
        f = Fmu(fmus["brake"])
        f.set("pedal_force", pedal)
        f.step(0.0, 0.002)
        out.append((f.get("booster_force"), f.get("brake_torque_fl"), f.get("brake_torque_rl")))
        f.free()
    below = (out[1][0] - out[0][0]) / ((forces[1] - forces[0]) * p["pedal_ratio"])
    above = (out[3][0] - out[2][0]) / ((forces[3] - forces[2]) * p["pedal_ratio"])
    assert below == pytest.approx(p["booster_ratio"]) and above == pytest.approx(1.0)  # run-out
    # the front axle brakes more than its static share at every pressure: it locks first
    pp = chassis_params()
    static_front = pp["lr"] / (pp["lf"] + pp["lr"])
    for _, tf, tr in out:
        assert tf / (tf + tr) > static_front


@pytest.mark.parametrize("split,failed,dead", [(0, 1, ("fl", "fr")), (0, 2, ("rl", "rr")), (1, 1, ("fl", "rr")),
                                               (1, 2, ("fr", "rl"))])
def test_brake_circuit_split_and_failure(fmus, split, failed, dead):
    need(fmus, "brake")
    f = Fmu(fmus["brake"], params={"split": split, "failed_circuit": failed})
    r = run_alone(f, 0.5, 0.002, [f"brake_torque_{w}" for w in WHEELS], inputs={"pedal_force": 200.0}, every=250)
    for w in WHEELS:
        assert (r[f"brake_torque_{w}"][-1] == 0.0) == (w in dead), w
    f.free()


# --------------------------------------------------------------------------- steering


def steering_params() -> dict:
    return {v.name: v.start for v in _load_spec("steering").variables() if v.causality == "parameter"}


@pytest.mark.parametrize("ack", [1.0, 0.5, 0.0])
def test_ackermann_angles_for_the_rack_travel(fmus, ack):
    """Road-wheel angles from the rack travel x: delta0 = x/arm, full Ackermann gives
    cot(delta_outer) - cot(delta_inner) = track/wheelbase; the share mixes with parallel steer."""
    need(fmus, "steering")
    p = steering_params()
    L, t = p["wheelbase"], p["track_f"]
    for theta in (0.3, 2.0, -4.0, 8.0):
        f = Fmu(fmus["steering"], params={"ackermann": ack})
        r = run_alone(f, 0.5, 0.001, ["rack_position", "delta_fl", "delta_fr", "delta_mean"],
                      inputs={"steering_wheel_angle": theta, "vx": 10.0, "rack_force": 0.0}, every=500)
        x = r["rack_position"][-1]
        d0 = x / p["steering_arm"]
        assert r["delta_mean"][-1] == pytest.approx(d0)
        di = math.atan(L * math.tan(d0) / (L - t / 2 * math.tan(d0)))  # left wheel (inner in a left turn)
        do = math.atan(L * math.tan(d0) / (L + t / 2 * math.tan(d0)))
        if ack == 1.0:
            assert 1 / math.tan(r["delta_fr"][-1]) - 1 / math.tan(r["delta_fl"][-1]) == pytest.approx(t / L, rel=1e-9)
        assert r["delta_fl"][-1] == pytest.approx(d0 + ack * (di - d0), rel=1e-12)
        assert r["delta_fr"][-1] == pytest.approx(d0 + ack * (do - d0), rel=1e-12)
        # the rack follows the hand wheel through the pinion, up to the end stops; without
        # load only rack friction twists the torsion bar: |x - r_p*theta| <= r_p * (F_fric*r_p)/k_tb
        x_free = max(-p["rack_travel_max"], min(p["rack_travel_max"], p["pinion_radius"] * theta))
        tol = p["pinion_radius"] * p["rack_friction"] * p["pinion_radius"] / p["torsion_bar_stiffness"]
        end_stop = 0.01 * p["rack_travel_max"] if abs(x_free) >= p["rack_travel_max"] else 0.0
        assert abs(x - x_free) <= tol + end_stop + 1e-12, (theta, x, x_free)
        f.free()


def test_eps_assist_balances_the_rack_force_and_fades_with_speed(fmus):
    """Static balance on the pinion: (T_torsion_bar + T_assist)/r_p = -F_rack (within the
    rack friction), and the driver's share grows with speed."""
    need(fmus, "steering")
    p = steering_params()
    hand = []
    for vx in (0.0, 8.0, 30.0):
        f = Fmu(fmus["steering"])
        r = run_alone(f, 0.5, 0.001, ["steering_torque", "assist_torque", "rack_position"],
                      inputs={"steering_wheel_angle": 1.0, "vx": vx, "rack_force": -2500.0}, every=500)
        tb, ta = r["steering_torque"][-1], r["assist_torque"][-1]
        assert abs((tb + ta) / p["pinion_radius"] - 2500.0) <= p["rack_friction"] + 1e-6
        assert tb > 0 and ta > 0
        hand.append(tb)
        f.free()
    assert hand[0] < hand[1] < hand[2]
    assert 0.5 < hand[0] and hand[2] < 8.0  # N.m at the wheel: light at parking speed, firm at speed
    # no assist: the driver carries the whole load
    f = Fmu(fmus["steering"], params={"assist_gain": 0.0})
    r = run_alone(f, 0.5, 0.001, ["steering_torque"], inputs={"steering_wheel_angle": 1.0, "rack_force": -2500.0},
                  every=500)
    assert abs(r["steering_torque"][-1] / p["pinion_radius"] - 2500.0) <= p["rack_friction"] + 1e-6
    f.free()


def test_torque_mode_turns_the_wheel_towards_the_torque(fmus):
    need(fmus, "steering")
    f = Fmu(fmus["steering"], params={"mode": 1})
    r = run_alone(f, 1.0, 0.001, ["steering_wheel_angle_out", "delta_fl", "steering_torque"],
                  inputs={"steering_wheel_torque": 2.0, "vx": 10.0,
                          "rack_force": lambda t: -60000.0 * f.get("rack_position")}, every=100)
    assert r["steering_wheel_angle_out"][-1] > 0.05 and r["delta_fl"][-1] > 0
    assert r["steering_torque"][-1] == pytest.approx(2.0, abs=0.3)  # the torsion bar carries the hand torque
    f.free()


# --------------------------------------------------------------------------- driver


def test_driver_passes_open_loop_inputs_through(fmus):
    need(fmus, "driver")
    f = Fmu(fmus["driver"])
    f.set("throttle_in", 0.4)
    f.set("brake_in", 120.0)
    f.set("steering_in", -0.3)
    f.step(0.0, 0.001)
    assert (f.get("throttle"), f.get("brake_pedal_force"), f.get("steering_wheel_angle")) == (0.4, 120.0, -0.3)
    f.free()


def test_driver_steers_towards_the_path(fmus):
    need(fmus, "driver")
    for y, sign in ((-1.0, 1), (1.0, -1)):  # right of a straight path: steer left, and vice versa
        f = Fmu(fmus["driver"], params={"steer_mode": 1, "path": 0})
        r = run_alone(f, 0.5, 0.001, ["steering_wheel_angle", "path_error"],
                      inputs={"x": 0.0, "y": y, "psi": 0.0, "vx": 20.0}, every=500)
        assert sign * r["steering_wheel_angle"][-1] > 0.05 and r["path_error"][-1] == pytest.approx(y)
        f.free()


# --------------------------------------------------------------------------- FMU state

STATE_CASES = {
    "chassis": ({"vx0": 20.0}, 0.001, {
        "delta_fl": lambda t: 0.04 * math.sin(3 * t), "delta_fr": lambda t: 0.04 * math.sin(3 * t),
        "drive_torque_rl": 150.0, "drive_torque_rr": 150.0,
        "brake_torque_fl": lambda t: 2500.0 if t > 0.8 else 0.0, "brake_torque_fr": lambda t: 2500.0 if t > 0.8 else 0.0}),
    "powertrain": ({}, 0.002, {"throttle": 0.9, "omega_rl": lambda t: 30 * t, "omega_rr": lambda t: 30 * t}),
    "brake": ({}, 0.002, {"pedal_force": lambda t: 400.0 if t > 0.3 else 0.0, "vx": 20.0,
                          **{f"omega_{w}": (lambda t: 65.0 * max(0.0, 1.0 - 1.5 * t)) for w in WHEELS}}),
    "steering": ({}, 0.001, {"steering_wheel_angle": lambda t: math.sin(3 * t), "vx": 15.0,
                             "rack_force": lambda t: -1500.0 * math.sin(3 * t)}),
    "driver": ({"steer_mode": 1, "speed_mode": 1, "path": 2, "dlc_start": 0.0}, 0.001,
               {"x": lambda t: 22.0 * t, "y": 0.3, "psi": 0.0, "vx": 21.0}),
}


@pytest.mark.parametrize("name", list(STATE_CASES))
def test_get_set_fmu_state_restores_the_same_trajectory(fmus, name):
    need(fmus, name)
    params, h, inputs = STATE_CASES[name]
    f = Fmu(fmus[name], params=params)
    outs = [v.name for v in f.md.modelVariables if v.causality == "output" and v.type == "Real"]
    ints = [v.name for v in f.md.modelVariables if v.causality == "output" and v.type != "Real"]
    run_alone(f, 0.5, h, outs[:1], inputs=inputs)
    state = f.slave.getFMUstate()
    first = run_alone(f, 1.0, h, outs, inputs=inputs, t0=0.5)
    first_ints = [f.get(x) for x in ints]
    f.slave.setFMUstate(state)
    again = run_alone(f, 1.0, h, outs, inputs=inputs, t0=0.5)
    assert again == first  # bit for bit
    assert [f.get(x) for x in ints] == first_ints
    blob = f.slave.serializeFMUstate(state)
    restored = f.slave.deSerializeFMUstate(blob)
    f.slave.setFMUstate(restored)
    assert run_alone(f, 1.0, h, outs, inputs=inputs, t0=0.5) == first
    f.slave.freeFMUstate(state)
    f.slave.freeFMUstate(restored)
    f.free()
    # and a fresh instance run straight through is the same trajectory
    g = Fmu(fmus[name], params=params)
    run_alone(g, 0.5, h, outs[:1], inputs=inputs)
    assert run_alone(g, 1.0, h, outs, inputs=inputs, t0=0.5) == first
    g.free()


@pytest.mark.parametrize("name,param,value", [
    ("brake", "master_diameter", -0.02), ("brake", "pv_ratio", 1.5), ("brake", "split", 3),
    ("steering", "rack_mass", -15.0), ("steering", "mode", 2), ("steering", "torsion_bar_stiffness", 0.0),
    ("driver", "wheelbase", -2.7), ("driver", "path", 7),
    ("chassis", "Izz", float("nan")), ("powertrain", "rev_limit", 900.0),
    ("chassis", "road_x_05", 5.0), ("chassis", "compliance_steer_f", -1e-6), ("chassis", "road_z_left_00", 0.05),
    ("track", "layout", 3), ("track", "vehicle_width", 0.0), ("esc", "kp_yaw", -1.0), ("esc", "wheelbase", 0.0)])
def test_bad_parameters_are_logged_errors_not_crashes(fmus, name, param, value):
    need(fmus, name)
    from fmpy.fmi1 import FMICallException

    f = Fmu(fmus[name], params={param: value}, init=False)
    with pytest.raises(FMICallException):
        f.slave.exitInitializationMode()
    errors = [msg for status, msg in f.messages if status >= 3]
    assert errors and any(param in msg for msg in errors), f.messages
    with pytest.raises(FMICallException):  # and it stays in the error state: no step
        f.slave.doStep(0.0, 0.001)
    f.slave.freeInstance()


def test_fixed_parameters_cannot_change_after_initialization(fmus):
    from fmpy.fmi1 import FMICallException

    f = Fmu(fmus["chassis"])
    with pytest.raises(FMICallException):
        f.set("m_sprung", 2000.0)
    with pytest.raises(FMICallException):
        f.slave.setReal([f.vr("vx")], [3.0])  # an output
    f.set("mu", 0.5)  # inputs can
    f.free()
