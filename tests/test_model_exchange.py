"""Model Exchange FMUs under rtcosim's own solvers (issue 10): CVode (fmpy's SUNDIALS
binding) and the fixed-step RK4 / Euler, with state, time and step events, the event
iteration and terminateSimulation, alone and in systems mixing ME and CS components.

Expected values come from the physics: the bouncing ball's impact times
t_1 = sqrt(2 h0 / g), t_(k+1) = t_k + 2 e^k t_1; the Van der Pol oscillator against
scipy's solve_ivp at rtol 1e-10; the TimeEvent FMU's piecewise-linear x(t) worked out by
hand (tests/fmus/README.md gives every FMU's equations)."""
from __future__ import annotations

import math
import shutil
import zipfile

import numpy as np
import pytest

from orchestrator.errors import ValidationError
from orchestrator.plan import build_plan
from tests.test_cli import SSD_HEAD, SSD_TAIL, parameter_bindings, read_csv, rtcosim
from tests.test_engine import comp, run_ticks, system

G, E, H0 = 9.81, 0.7, 1.0


def impact_times(n: int) -> list[float]:
    t1 = math.sqrt(2 * H0 / G)
    out = [t1]
    for k in range(1, n):
        out.append(out[-1] + 2 * E ** k * t1)
    return out


def _impacts_seen(rows, name="BouncingBall"):
    """The impact times the FMU recorded (t_impact each time impacts goes up)."""
    seen, count = [], 0
    for r in rows:
        n = int(r[f"{name}.impacts"])
        if n > count:
            assert n == count + 1, "two impacts inside one communication step"
            seen.append(float(r[f"{name}.t_impact"]))
            count = n
    return seen


# (solver spec, allowed impact-time error of the k-th impact [s])
#   cvode: 10 x the relative tolerance per impact (each flight's error adds up; the states'
#          scale is 1 m and 1 s); rk4: exact for the parabola, up to the bisection (1e-13 s);
#   euler: the explicit Euler parabola lags by half a step per flight, and each flight
#          inherits the speed error of the last impact (e * the time error * g): the error
#          grows about as k^2 h / 2; bound k^2 h
BALL_SOLVERS = [("cvode:rtol=1e-6", lambda k: 10 * k * 1e-6), ("cvode:rtol=1e-9", lambda k: 10 * k * 1e-9),
                ("rk4:h=0.001", lambda k: 1e-9), ("euler:h=0.0001", lambda k: k * k * 1e-4)]


@pytest.mark.parametrize("spec,tol", BALL_SOLVERS, ids=[s for s, _ in BALL_SOLVERS])
def test_bouncing_ball_impacts_at_the_analytic_times(tmp_path, test_fmus, spec, tol):
    out = tmp_path / "ball.csv"
    proc = rtcosim("run", test_fmus["BouncingBall"], "--solver", f"BouncingBall={spec}", "--out", out)
    assert proc.returncode == 0, proc.stderr
    _check_ball(read_csv(out), tol)


@pytest.mark.parametrize("spec,tol", BALL_SOLVERS[:3:2], ids=[s for s, _ in BALL_SOLVERS[:3:2]])
def test_the_fmi3_bouncing_ball_impacts_at_the_analytic_times(tmp_path, test_fmus, spec, tol):
    out = tmp_path / "ball3.csv"
    proc = rtcosim("run", test_fmus["BouncingBall3"], "--solver", f"BouncingBall3={spec}", "--workers", "1",
                   "--out", out)
    assert proc.returncode == 0, proc.stderr
    _check_ball(read_csv(out), tol, "BouncingBall3")


def _check_ball(rows, tol, name="BouncingBall"):
    assert float(rows[-1]["time"]) == pytest.approx(2.0)  # the DefaultExperiment, step 0.01
    seen = _impacts_seen(rows, name)
    expected = impact_times(4)  # t_5 = 2.05 s is after the stop time
    assert len(seen) == 4
    for k, (got, want) in enumerate(zip(seen, expected), 1):
        assert abs(got - want) <= tol(k), (k, got, want)
    # never through the floor by more than the solver's own error
    assert min(float(r[f"{name}.h"]) for r in rows) >= -1e-3


def test_an_me_only_fmu_runs_with_cvode_by_default_in_every_worker_layout(tmp_path, test_fmus):
    for workers in ("0", "1"):
        out = tmp_path / f"w{workers}.csv"
        extra = ["--no-rtdb"] if workers == "0" else []
        proc = rtcosim("run", test_fmus["BouncingBall"], "--workers", workers, "--out", out, *extra)
        assert proc.returncode == 0, proc.stderr
        seen = _impacts_seen(read_csv(out))
        assert len(seen) == 4 and abs(seen[0] - impact_times(1)[0]) <= 1e-5  # default rtol 1e-6
    assert (tmp_path / "w0.csv").read_bytes() == (tmp_path / "w1.csv").read_bytes()


@pytest.mark.parametrize("spec,tol", [("cvode:rtol=1e-8", 1e-5), ("rk4:h=0.001", 1e-8)])
def test_van_der_pol_against_a_tight_reference(tmp_path, test_fmus, spec, tol):
    from scipy.integrate import solve_ivp

    out = tmp_path / "vdp.csv"
    proc = rtcosim("run", test_fmus["VanDerPol"], "--solver", f"VanDerPol={spec}", "--step", "0.05", "--out", out)
    assert proc.returncode == 0, proc.stderr
    rows = read_csv(out)
    t = np.array([float(r["time"]) for r in rows])
    x = np.array([[float(r["VanDerPol.x0"]), float(r["VanDerPol.x1"])] for r in rows])
    assert t[-1] == pytest.approx(10.0)
    ref = solve_ivp(lambda _t, y: [y[1], (1 - y[0] ** 2) * y[1] - y[0]], (0, 10), [2.0, 0.0], method="DOP853",
                    rtol=1e-10, atol=1e-12, t_eval=t)
    assert np.max(np.abs(x - ref.y.T)) <= tol
    assert np.max(np.abs(x[:, 0])) > 1.9  # the limit cycle, amplitude about 2: it did oscillate


def _time_event_plan(fmu, spec, **params):
    from orchestrator.fmi.modelexchange import parse_solver

    plan = build_plan(system([comp("te", fmu, **params)], h=0.1, stop=1.0), solvers={"te": spec})
    assert plan.components[0].solver == parse_solver(spec, "test")
    return plan


@pytest.mark.parametrize("fmu,spec", [("TimeEvent", "cvode"), ("TimeEvent", "rk4:h=0.01"), ("TimeEvent", "euler:h=0.1"),
                                      ("TimeEvent3", "cvode"), ("TimeEvent3", "rk4:h=0.01")])
def test_a_time_event_inside_a_step_is_taken_at_its_time(test_fmus, fmu, spec):
    # x' = 1 until t_switch = 0.35 (not a communication point), -1 after: x(0.4) = 0.35 - 0.05;
    # exact for every method (the derivative is constant between events). Had the switch
    # waited for the communication point, x(0.4) would be 0.4.
    out = run_ticks(_time_event_plan(test_fmus[fmu], spec, t_switch=0.35))
    t = np.arange(11) * 0.1
    want = np.where(t <= 0.35, t, 0.7 - t)
    assert out["te.x"] == pytest.approx(want, abs=1e-9)
    assert list(out["te.switched"]) == [0, 0, 0, 0, 1, 1, 1, 1, 1, 1, 1]
    assert list(out["te.step_events"]) == [0] * 11


@pytest.mark.parametrize("fmu,spec", [("TimeEvent", "cvode"), ("TimeEvent", "rk4:h=0.01"), ("TimeEvent3", "cvode")])
def test_a_step_event_asked_by_completed_integrator_step_is_handled(test_fmus, fmu, spec):
    # the first completed integrator step at or after 0.21 asks for event mode; the event
    # iteration counts it once; the slope is unchanged, so x(t) = t throughout (t_switch far)
    out = run_ticks(_time_event_plan(test_fmus[fmu], spec, t_switch=5.0, step_event_at=0.21))
    # no step before 0.21 completes at or after it; the one ending by t = 0.3 does; once only
    assert list(out["te.step_events"]) == [0, 0, 0] + [1] * 8
    assert out["te.x"] == pytest.approx(np.arange(11) * 0.1, abs=1e-9)


@pytest.mark.parametrize("fmu,spec", [("TimeEvent", "cvode"), ("TimeEvent", "rk4:h=0.01"), ("TimeEvent3", "cvode")])
def test_terminate_simulation_at_a_time_event_ends_the_run_at_that_time(tmp_path, test_fmus, fmu, spec):
    # the time event t_stop = 0.5 asks to terminate: the step from 0.4 completed to 0.5 is
    # kept (row 0.5: x = 0.7 - 0.5 = 0.2) and the run ends there, cleanly (exit code 0)
    shutil.copy(test_fmus[fmu], tmp_path / "TimeEvent.fmu")
    out = tmp_path / "te.csv"
    proc = rtcosim("run", tmp_path / "TimeEvent.fmu", "--solver", f"TimeEvent={spec}", "--param", "t_stop=0.5",
                   "--out", out)
    assert proc.returncode == 0, proc.stderr
    assert "asked to end the simulation" in proc.stdout and "t=0.5" in proc.stdout
    rows = read_csv(out)
    assert [round(float(r["time"]), 9) for r in rows] == [0.0, 0.1, 0.2, 0.3, 0.4, 0.5]
    assert float(rows[-1]["TimeEvent.x"]) == pytest.approx(0.2, abs=1e-9)


# ---- a system mixing Model Exchange and co-simulation components ---------------------------

_CONNS = {"Gain.fmu": [("u", "input"), ("y", "output")],
          "TimeEvent.fmu": [("u", "input"), ("x", "output")],
          "TimeEvent3.fmu": [("u", "input"), ("x", "output")],
          "BouncingBall.fmu": [("h", "output")]}


def _component(name, source, *, params=None, implementation=None, rt=None):
    conns = "".join(f'<ssd:Connector name="{n}" kind="{k}"><ssc:Real/></ssd:Connector>'
                    for n, k in _CONNS[source])
    ann = ""
    if rt:
        attrs = " ".join(f'{k}="{v}"' for k, v in rt.items())
        ann = (f'<ssd:Annotations><ssc:Annotation type="org.rtcosim"><rt:Component xmlns:rt="urn:rtcosim:ssp:1" '
               f'{attrs}/></ssc:Annotation></ssd:Annotations>')
    impl = f' implementation="{implementation}"' if implementation else ""
    return (f'      <ssd:Component name="{name}" source="{source}"{impl}><ssd:Connectors>{conns}</ssd:Connectors>'
            f'{parameter_bindings(params)}{ann}</ssd:Component>\n')


def _write(folder, name, comps, connections, *, h=0.1, stop=1.0):
    cons = "".join(f'      <ssd:Connection startElement="{a}" startConnector="{b}" endElement="{c}" endConnector="{d}"/>\n'
                   for a, b, c, d in connections)
    text = (SSD_HEAD.format(name=name) + "    <ssd:Elements>\n" + "".join(comps) + "    </ssd:Elements>\n"
            + f"    <ssd:Connections>\n{cons}    </ssd:Connections>\n" + SSD_TAIL.format(h=h, stop=stop))
    path = folder / f"{name}.ssd"
    path.write_text(text)
    return path


@pytest.fixture
def mixed(tmp_path, test_fmus):
    """src (Gain, CS: y = 2 * 0.75) -> te (TimeEvent, ME) -> dbl (Gain, CS: y = 2 * x)."""
    for name in ("Gain", "TimeEvent", "TimeEvent3"):
        shutil.copy(test_fmus[name], tmp_path / f"{name}.fmu")

    def make(name, te_rt=None, te_impl="ModelExchange", te_fmu="TimeEvent.fmu"):
        comps = [_component("src", "Gain.fmu", params={"u": 0.75, "k": 2.0}),
                 _component("te", te_fmu, implementation=te_impl, rt=te_rt),
                 _component("dbl", "Gain.fmu", params={"k": 2.0})]
        return _write(tmp_path, name, comps, [("src", "y", "te", "u"), ("te", "x", "dbl", "u")])
    return make


def _check_mixed(rows):
    # te.u = 1.5 from the start: x = 1.5 t until 0.35, then 1.5 (0.7 - t); dbl steps from
    # tick n with u = x(t_n) and commits y = 2 x(t_n) at tick n + 1
    t = np.array([float(r["time"]) for r in rows])
    x = np.array([float(r["te.x"]) for r in rows])
    y = np.array([float(r["dbl.y"]) for r in rows])
    assert len(t) == 11
    assert x == pytest.approx(np.where(t <= 0.35, 1.5 * t, 1.5 * (0.7 - t)), abs=1e-9)
    assert y[1:] == pytest.approx(2 * x[:-1], abs=1e-12)


@pytest.mark.parametrize("workers", ["1", "2"])
def test_a_system_mixing_model_exchange_and_co_simulation(tmp_path, mixed, workers):
    # te in worker 2 when there are two; its solver from the SSD annotation (rk4)
    rt = {"solver": "rk4:h=0.02"} if workers == "1" else {"solver": "rk4:h=0.02", "worker": "2"}
    out = tmp_path / f"mixed{workers}.csv"
    proc = rtcosim("run", mixed(f"mixed{workers}", te_rt=rt), "--workers", workers, "--out", out)
    assert proc.returncode == 0, proc.stderr
    _check_mixed(read_csv(out))


def test_an_fmi3_model_exchange_component_between_fmi2_co_simulation_ones(tmp_path, mixed):
    out = tmp_path / "mixed3.csv"
    proc = rtcosim("run", mixed("mixed3", te_rt={"worker": "2"}, te_fmu="TimeEvent3.fmu"), "--workers", "2",
                   "--out", out)
    assert proc.returncode == 0, proc.stderr
    _check_mixed(read_csv(out))


def test_the_command_line_solver_wins_over_the_annotation(tmp_path, mixed):
    out = tmp_path / "cli.csv"
    proc = rtcosim("run", mixed("cli", te_rt={"solver": "euler:h=0.5"}), "--solver", "te=cvode:rtol=1e-8",
                   "--out", out)
    assert proc.returncode == 0, proc.stderr
    _check_mixed(read_csv(out))


# ---- one-line errors -----------------------------------------------------------------------

def _one_line(proc, *words):
    assert proc.returncode != 0
    err = proc.stderr.strip()
    assert len(err.splitlines()) == 1, err
    assert "internal error" not in err
    for w in words:
        assert w in err, err
    return err


def test_bad_solver_options_are_one_line(tmp_path, test_fmus, mixed):
    ball = test_fmus["BouncingBall"]
    _one_line(rtcosim("run", ball, "--solver", "BouncingBall=magic", "--no-rtdb", "--workers", "0"),
              "solver 'magic' is unknown", "rk4:h=1e-4")
    _one_line(rtcosim("run", ball, "--solver", "BouncingBall=rk4:h=-1", "--no-rtdb", "--workers", "0"),
              "h=-1", "positive")
    _one_line(rtcosim("run", ball, "--solver", "BouncingBall=cvode:h=0.1", "--no-rtdb", "--workers", "0"),
              "not valid for cvode", "rtol=")
    _one_line(rtcosim("run", ball, "--solver", "nosuch=cvode", "--no-rtdb", "--workers", "0"),
              "--solver nosuch", "no component")
    shutil.copy(test_fmus["Gain"], tmp_path / "Gain.fmu")
    _one_line(rtcosim("run", tmp_path / "Gain.fmu", "--solver", "Gain=cvode", "--no-rtdb", "--workers", "0"),
              "no Model Exchange interface")
    # the SSD asks for co-simulation of an ME-only FMU
    err = _one_line(rtcosim("validate", mixed("cs", te_impl="CoSimulation")), "te", "CoSimulation",
                    "only a Model Exchange interface")
    assert "ssd" in err.lower()


def test_an_fmu_declaring_neither_interface_is_one_line(tmp_path, test_fmus):
    bad = tmp_path / "Neither.fmu"
    with zipfile.ZipFile(test_fmus["BouncingBall"]) as src, zipfile.ZipFile(bad, "w") as dst:
        for item in src.infolist():
            data = src.read(item)
            if item.filename == "modelDescription.xml":
                data = data.replace(b'<ModelExchange modelIdentifier="BouncingBall" '
                                    b'canNotUseMemoryManagementFunctions="true"/>', b"")
            dst.writestr(item, data)
    _one_line(rtcosim("run", bad, "--no-rtdb", "--workers", "0"), "Neither.fmu", "neither", "ModelExchange")


def test_an_me_only_fmu_without_a_usable_solver_is_one_problem(test_fmus, monkeypatch):
    from orchestrator.fmi import modelexchange

    monkeypatch.setattr(modelexchange, "_cvode_problem", ["fmpy.sundials does not load (test)"])
    with pytest.raises(ValidationError) as info:
        build_plan(system([comp("ball", test_fmus["BouncingBall"])], h=0.01, stop=1.0))
    text = str(info.value)
    assert "ball" in text and "cvode is not usable" in text and "rk4:h=" in text
    # a fixed-step solver needs nothing more
    plan = build_plan(system([comp("ball", test_fmus["BouncingBall"])], h=0.01, stop=1.0),
                      solvers={"ball": "rk4"})
    assert plan.components[0].solver.method == "rk4"


def test_the_fmi_trace_shows_the_solver_loop_and_the_time_event(tmp_path, test_fmus):
    # TimeEvent, rk4 with one internal step per 0.1 s segment: the step from 0.3 stops at the
    # time event 0.35 (SetTime(0.35), CompletedIntegratorStep, EnterEventMode, the event
    # iteration, back to continuous time) and then goes on to 0.4
    trace = tmp_path / "trace.txt"
    proc = rtcosim("run", test_fmus["TimeEvent"], "--solver", "rk4:h=0.1", "--stop-time", "0.4", "--fmi-trace",
                   "TimeEvent", "--fmi-trace-file", trace, "--no-rtdb", "--workers", "0")
    assert proc.returncode == 0, proc.stderr
    lines = [ln.split("(")[0].split("] ")[1] + ("(0.35)" if "time=0.35)" in ln else "")
             for ln in trace.read_text().splitlines()]
    at = lines.index("fmi2SetTime(0.35)")
    after = [ln for ln in lines[at:] if not ln.startswith(("fmi2Get", "fmi2SetTime", "fmi2SetContinuous"))]
    assert after[:4] == ["fmi2CompletedIntegratorStep", "fmi2EnterEventMode", "fmi2NewDiscreteStates",
                         "fmi2EnterContinuousTimeMode"]
    assert "fmi2DoStep" not in lines  # a Model Exchange FMU has no doStep
