"""The bench API (io_clients.bench): units, waits in simulation time, assertions and their
reports, life cycle, scenarios, attach, and the pytest plugin.

The small system is the project's test FMUs (tests/fmus/README.md): Counter's ``count``
is the number of its steps, so at tick n it is n; Integrator integrates x += u*h at rate 2;
Gain gives y = k*u from Counter's ramp. Every expected tick follows from those.
"""
from __future__ import annotations

import math
import os
import subprocess
import sys
import time
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

from io_clients.bench import Bench, BenchError, CheckFailed, Trace, convert, parse_quantity
from io_clients.bench.units import to_signal_unit
from rtdb import RtcosimError
from tests.conftest import client_events

pytest_plugins = ["pytester"]

ROOT = Path(__file__).resolve().parents[1]
SSP = ROOT / "ssp_configs" / "vehicle.ssp"
SCENARIOS = ROOT / "ssp_configs" / "scenarios"


@pytest.fixture(scope="module")
def vehicle():
    from orchestrator.fmubuild import build_tree

    build_tree(ROOT)
    return SSP


@pytest.fixture
def fmu_dir(tmp_path, test_fmus):
    import shutil

    for fmu in ("Counter", "Faulty"):
        shutil.copy(test_fmus[fmu], tmp_path / f"{fmu}.fmu")
    return tmp_path


@pytest.fixture
def small(tmp_path, test_fmus):
    from tests.test_run_control import _system

    return _system(tmp_path, test_fmus, "benchsys", h=0.001, stop=1.0)


# --------------------------------------------------------------------------- units


@pytest.mark.parametrize("text, unit, expected", [
    ("50 km/h", "m/s", 50 / 3.6), ("3 bar", "Pa", 3e5), ("3 bar", "kPa", 300.0), ("90 deg", "rad", math.pi / 2),
    ("20 degC", "K", 293.15), ("300 K", "degC", 26.85), ("2 kN", "N", 2000.0), ("1.5 kN.m", "N.m", 1500.0),
    ("250 ms", "s", 0.25), ("3 km", "mm", 3e6), ("60 kW", "W", 6e4), ("6000 rpm", "rad/s", 200 * math.pi),
    ("9.81 m/s^2", "m/s2", 9.81), ("50 %", None, 0.5), ("100 mph", "km/h", 160.9344), ("1 rev", "deg", 360.0),
    ("2 kg.m2", "g.cm2", 2e7), ("1 bar/s", "kPa/s", 100.0),
])
def test_units_convert_to_the_declared_unit(text, unit, expected):
    value, given = parse_quantity(text)
    assert convert(value, given, unit) == pytest.approx(expected, rel=1e-12)
    # and back again
    assert convert(convert(value, given, unit), unit, given) == pytest.approx(value, rel=1e-12)


def test_a_unit_of_another_dimension_is_refused_in_one_line():
    with pytest.raises(BenchError) as exc:
        to_signal_unit("3 bar", "m/s", signal="vx")
    msg = str(exc.value)
    assert "\n" not in msg and msg.startswith("vx = 3 bar:") and "pressure" in msg and "velocity" in msg
    with pytest.raises(BenchError, match="angle.*dimensionless"):
        to_signal_unit("90 deg", None, signal="throttle")
    with pytest.raises(BenchError, match="'furlong' is not a unit"):
        to_signal_unit("3 furlong", "m", signal="x")
    with pytest.raises(BenchError, match="give a number and a unit"):
        parse_quantity("fast")
    with pytest.raises(BenchError, match="offset"):
        convert(1.0, "degC/s", "K/s")
    assert isinstance(BenchError("x"), RtcosimError)
    assert to_signal_unit(4.0, "N", signal="f") == 4.0  # a number is already in the signal's unit


# --------------------------------------------------------------------------- waits in simulation time


def test_waits_and_steps_are_exact_tick_counts(small):
    with Bench(str(small), workers=1) as bench:
        assert bench.tick == 0 and bench.start_tick == 0 and bench.state == "paused"
        assert bench.wait(0.25) == 0.25 and bench.tick == 250
        assert bench.step(7) == 257 and bench.tick == 257
        assert bench.wait("3 ms") == 0.26 and bench.tick == 260
        assert bench.get("cnt.count") == 259  # held at tick 260: the last published row is 259's
        hit = bench.wait_until("cnt.count >= 300", timeout=1.0)
        assert (hit.tick, hit.time) == (300, 0.3)
        assert 300 < bench.tick <= 300 + 10  # at most one resolution (10 ms) later
        hit2 = bench.wait_until(lambda s: s["cnt.count"] >= 333 and s.time >= 0.333, timeout=1.0)
        assert (hit2.tick, hit2.time) == (333, 0.333)
        with pytest.raises(BenchError, match=r"'cnt.count < 0' did not hold within 0.05 s .*now cnt.count="):
            bench.wait_until("cnt.count < 0", timeout=0.05)
        tr = bench.trace("cnt.count")
        assert np.array_equal(tr.ticks, np.arange(0, bench.tick))  # every tick, none lost, none twice
        assert np.array_equal(tr.v, tr.ticks.astype(float))
        assert tr.t[123] == 0.123  # exact tick times
        steps = [e.value for e in bench.events() if e.kind == "step"]
        assert steps[:3] == [250, 7, 3]
        assert bench.trace("cnt.count", 0.1, 0.2).t[[0, -1]].tolist() == [0.1, 0.2]


def test_a_start_that_passed_tick_0_is_started_again(small, tmp_path, monkeypatch):
    """On a loaded machine the run could take steps before the bench's pause reaches it;
    the bench then starts it again, so that tick 0 is where the script begins."""
    real_hold, calls = Bench._hold, []

    def late_hold(self, db):
        calls.append(self.name)
        if len(set(calls)) == 1:  # the first start: let 5 ticks pass before holding
            with self._lock:
                if self._held:
                    return
                self._held = True
            db.step(5)
        else:
            real_hold(self, db)

    monkeypatch.setattr(Bench, "_hold", late_hold)
    with Bench(str(small), record=str(tmp_path / "again.mcap")) as bench:
        assert bench.start_tick == 0 and bench.name.endswith("-2") and bench.tick == 0
        bench.wait(0.01)
        assert bench.trace("cnt.count").ticks.tolist() == list(range(10))
    from io_clients.recording import open_recording

    assert open_recording(str(tmp_path / "again.mcap")).ticks[0] == 0


def test_the_same_script_gives_the_same_ticks_in_process_and_in_a_worker(small):
    runs = []
    for workers in (0, 1):
        with Bench(str(small), workers=workers) as bench:
            bench.wait(0.1)
            bench.set("i.u", 2.0)
            bench.wait(0.2)
            runs.append((bench.tick, bench.trace("i.x").v.tolist(), [(e.tick, e.name, e.value) for e in
                                                                       bench.events() if e.kind == "write"]))
    assert runs[0] == runs[1]
    tick, x, writes = runs[0]
    assert writes == [(100, "i.u", 2.0)]
    assert x[-1] == pytest.approx(2.0 * 0.198, abs=1e-12)  # u = 2 from t = 0.1, rate 2: last commit at 0.298


def test_real_time_follows_the_wall_clock(small):
    with Bench(str(small), realtime=True) as bench:
        t0 = time.monotonic()
        bench.wait(0.3)
        wall = time.monotonic() - t0
        assert bench.tick >= 300
        assert wall >= 0.25, wall  # paced: 0.3 s of simulation is about 0.3 s of wall time
        hit = bench.wait_until("cnt.count >= 400", timeout=1.0)
        assert hit.tick == 400


def test_stimuli_are_compiled_profiles_exact_at_every_tick(small):
    from io_clients.bench import stimuli as st

    with pytest.raises(BenchError, match="no signal 'i.w'"):
        Bench(str(small), stimuli={"i.w": st.step(at=0.1, to=1.0)})
    with pytest.raises(BenchError, match="a stimulus drives inputs"):
        Bench(str(small), stimuli={"g.y": st.step(at=0.1, to=1.0)})
    with Bench(str(small), stimuli={"i.u": st.step(at=0.1, to=2.0),
                                    "g.u": st.chirp(3.0, 1.0, 5.0, duration=0.5, offset=1.0, start=0.2)}) as bench:
        bench.wait(0.8)
        u = bench.trace("i.u")
        assert u.v[99] == 0.0 and u.v[100] == 2.0  # a jump at the tick of t = 0.1
        x = bench.trace("i.x")
        assert x.at(0.5) == pytest.approx(2.0 * 0.4, abs=1e-12)  # integral of the step, rate 2
        gu = bench.trace("g.u")  # stands in for its connection from cnt.ramp
        k = np.arange(200, 701)
        tau = k * 0.001 - 0.2
        expected = 1.0 + 3.0 * np.sin(2 * np.pi * (1.0 * tau + 4.0 * tau ** 2 / (2 * 0.5)))
        assert np.allclose(gu.v[200:701], expected, rtol=0, atol=1e-12)
        assert gu.v[100] == pytest.approx(1.0) and gu.v[750] == pytest.approx(expected[-1])
        assert bench.trace("g.y").v[401] == pytest.approx(2.0 * gu.v[400], abs=1e-12)  # y = k*u one tick later
        assert bench.get("g.u") == pytest.approx(gu.v[-1])


def test_resume_in_real_time_then_pause_and_step_again(small):
    with Bench(str(small)) as bench:
        bench.resume(rtf=2.0)  # paced at twice the wall clock from here
        assert bench.realtime and bench.state == "running"
        t0 = time.monotonic()
        bench.wait(0.2)
        assert time.monotonic() - t0 >= 0.08  # 0.2 s of simulation at x2: about 0.1 s of wall time
        bench.pause()
        held = bench.tick
        time.sleep(0.05)
        assert bench.tick == held and not bench.realtime
        assert bench.step(3) == held + 3
        kinds = [e.kind for e in client_events(bench.events())]
        assert kinds[:4] == ["pause", "rtf", "resume", "pause"] and kinds[-1] == "step"


# --------------------------------------------------------------------------- values with units on the vehicle


def test_set_get_override_with_units_on_the_vehicle(vehicle):
    with Bench(str(vehicle)) as bench:
        bench.set("steering_wheel_angle", "90 deg")
        bench.set("brake_pedal_force", "0.2 kN")
        bench.wait(0.01)
        assert bench.get("steering_wheel_angle") == pytest.approx(math.pi / 2)
        assert bench.get("brake_pedal_force", "kN") == pytest.approx(0.2)
        with pytest.raises(BenchError, match=r"brake_pedal_force = 3 bar: bar is a pressure but the signal's unit N"):
            bench.set("brake_pedal_force", "3 bar")
        with pytest.raises(BenchError, match=r"no signal 'chassis.vxx'; did you mean chassis.vx"):
            bench.get("chassis.vxx")
        with pytest.raises(BenchError, match="it is a system_output; use override"):
            bench.set("vx", 1.0)
        with pytest.raises(BenchError, match="not a whole number"):
            bench.set("gear_selector", 2.5)
        bench.override("brake.omega_fl", "600 rpm")
        bench.wait(0.01)
        assert bench.snapshot().forced("brake.omega_fl")
        assert bench.get("brake.omega_fl") == pytest.approx(20 * math.pi)
        bench.release("brake.omega_fl")
        bench.wait(0.01)
        assert not bench.snapshot().forced("brake.omega_fl")
        kinds = [(e.kind, e.name) for e in bench.events() if e.name]
        assert ("override", "brake.omega_fl") in kinds and ("release", "brake.omega_fl") in kinds
        assert any("override brake.omega_fl" in line for line in bench.log)


# --------------------------------------------------------------------------- assertions


def _trace(tmp_path, t, v, name="x.v", unit="m/s", window=None):
    t, v = np.asarray(t, float), np.asarray(v, float)
    return Trace(name, unit, np.arange(len(t)), t, v, window=window or (t[0], t[-1]), plot_dir=str(tmp_path))


def _fails(call, *fragments):
    with pytest.raises(CheckFailed) as exc:
        call()
    msg = str(exc.value)
    for f in fragments:
        assert f in msg, msg
    assert "\n" not in msg
    assert exc.value.plot and os.path.isfile(exc.value.plot) and exc.value.plot in msg
    with open(exc.value.plot, "rb") as fh:
        assert fh.read(8) == b"\x89PNG\r\n\x1a\n"
    return exc.value


def test_assertions_pass_and_fail_with_signal_window_worst_sample_and_plot(tmp_path):
    t = np.arange(0, 2.001, 0.001)
    step = 1 - np.exp(-t / 0.1) * np.cos(20 * t)  # a step response with overshoot, settling to 1
    tr = _trace(tmp_path, t, step)
    tr.assert_within(-0.5, 2.0).assert_settles(1.0, tol=0.02, within=0.5).assert_max(below=1.5)
    tr.assert_min(above="-1 km/h")
    err = _fails(lambda: tr.assert_within(0.0, 1.2), "x.v: not within [0, 1.2] m/s over 0..2 s",
                 "worst sample 1.", "at t=0.1")
    assert err.signal == "x.v" and err.window == (0.0, 2.0) and abs(err.worst[0] - 0.134) < 0.002  # peak: tan(20 t) = -1/2
    _fails(lambda: tr.assert_settles(1.0, tol=0.001, within=0.3), "not settled to 1 +- 0.001 m/s within 0.3 s")
    peak = float(step.max() - 1.0)
    tr.assert_overshoot_below(f"{peak * 100 + 1} %", target=1.0)
    _fails(lambda: tr.assert_overshoot_below("10 %", target=1.0), "overshoot past 1 m/s is", "limit 10 %")
    _fails(lambda: tr.assert_overshoot_below("0.1 km/h", target=1.0), "overshoot past 1 m/s")
    _fails(lambda: tr.assert_monotonic("increasing"), "not increasing")
    tr.between(0, 0.07).assert_monotonic("increasing")
    _fails(lambda: tr.assert_max(below="3.6 km/h"), "maximum above 1 m/s")
    _fails(lambda: tr.assert_min(above=0.5), "minimum below 0.5")
    _fails(lambda: tr.assert_that(lambda t, v: v < 1.2, "below 1.2"), "below 1.2 does not hold")
    tr.assert_that(lambda t, v: float(v) > -1, "scalar predicate")  # a per-sample predicate works too
    assert tr.assert_stat("max_abs", max=1.5) == pytest.approx(step.max())
    _fails(lambda: tr.assert_stat("at", t=1.0, min=2.0), "at(t=1) = ", "not in [2 .. ]")
    _fails(lambda: tr.between(1.0, 2.0).assert_within(2, 3), "over 1..2 s")
    with pytest.raises(CheckFailed, match="no sample in the window"):
        tr.between(5, 6).assert_within(0, 1)
    assert len(list(tmp_path.glob("*.png"))) >= 10


# --------------------------------------------------------------------------- life cycle


def test_close_is_safe_twice_and_a_closed_bench_says_so(small):
    bench = Bench(str(small))
    bench.wait(0.01)
    bench.close()
    bench.close()
    with pytest.raises(BenchError, match="is closed"):
        bench.wait(0.01)
    rec = None
    with Bench(str(small)) as b2:
        rec = b2.record(str(small.parent / "part.mcap"))
        with rec:
            b2.wait(0.05)
        rec.close()
        b2.wait(0.05)
    assert rec.closed and rec.rows == 50


def test_an_exception_inside_the_bench_stops_the_system_and_keeps_its_recording(small, tmp_path):
    import rtdb
    from io_clients.recording import open_recording

    path = tmp_path / "kept.mcap"
    with pytest.raises(ZeroDivisionError) as exc:
        with Bench(str(small), record=str(path)) as bench:
            bench.wait(0.2)
            name = bench.name
            thread = bench._thread
            1 / 0
    assert not thread.is_alive()  # the run ended
    with pytest.raises(rtdb.RtdbError):
        rtdb.attach(name)  # and its database is gone
    assert any(str(path) in note for note in exc.value.__notes__)
    rec = open_recording(str(path))
    assert rec.complete and rec.ticks[0] == 0 and rec.ticks[-1] >= 199
    assert np.array_equal(rec.values("cnt.count")[:200], np.arange(200))


def test_a_failed_check_inside_the_bench_keeps_recording_and_plot(small, tmp_path):
    with pytest.raises(CheckFailed) as exc:
        with Bench(str(small), record=str(tmp_path / "run.mcap")) as bench:
            bench.wait(0.1)
            bench.trace("cnt.ramp").assert_max(below=0.01)
    assert exc.value.plot.startswith(str(tmp_path)) and os.path.isfile(exc.value.plot)
    assert (tmp_path / "run.mcap").stat().st_size > 0


def test_a_failing_fmu_raises_its_error_at_the_next_call_and_keeps_the_recording(fmu_dir, tmp_path):
    from tests.test_cli import component, write_ssd

    ssd = write_ssd(fmu_dir, "benchfail", [component("f", "Faulty.fmu", params={"fail_at": 0.5}),
                                           component("c", "Counter.fmu")], [], h=0.01, stop=1.0)
    path = tmp_path / "failed.mcap"
    with pytest.raises(RtcosimError, match=r"FMU 'f': fmi2DoStep returned fmi2Error at t=0\.5") as exc:
        with Bench(str(ssd), params={"f.mode": 1}, record=str(path)) as bench:
            bench.wait(0.3)
            bench.wait(1.0)  # the FMU fails at 0.5 s on the way
    assert exc.value.exit_code == 3 and any(str(path) in note for note in exc.value.__notes__)
    from io_clients.recording import open_recording

    rec = open_recording(str(path))
    assert rec.ticks[0] == 0 and 49 <= rec.ticks[-1] <= 50  # every tick up to the failure


# --------------------------------------------------------------------------- scenarios


def test_a_scenario_drives_the_bench_and_its_expectations_are_the_assertions(vehicle, tmp_path):
    sc = SCENARIOS / "braking_abs_100kmh.json"
    with Bench(str(vehicle), scenario=str(sc)) as bench:
        results = bench.run_scenario()
        assert bench.time == 6.0
        assert [r.passed for r in results] == [True] * 4
        assert 32.0 <= results[0].value <= 43.0  # distance change 0.5..6 s
        assert bench.trace("brake_pedal_force").at(0.65) == pytest.approx(500.0)  # the profile drove it
    import json

    data = json.loads(sc.read_text())
    data["stop_time"] = 2.0
    data["expect"] = [{"signal": "vx", "stat": "at", "t": 2.0, "max": 0.05, "note": "not stopped after 1.5 s"}]
    bad = tmp_path / "too_short.json"
    bad.write_text(json.dumps(data))
    with Bench(str(vehicle), scenario=str(bad), out_dir=str(tmp_path)) as bench:
        with pytest.raises(CheckFailed, match=r"too_short.json: 1 of 1 checks failed: vx: at\(t=2\) = .* not in "
                                              r"\[ \.\. 0.05\]") as exc:
            bench.run_scenario()
        assert os.path.isfile(exc.value.plot)
        results = bench.run_scenario(check=False)
        assert not results[0].passed and results[0].value > 5
        with pytest.raises(BenchError, match="start the bench with Bench"):
            bench.run_scenario(str(sc))


# --------------------------------------------------------------------------- attach


def test_attach_to_a_running_system(small):
    from tests.test_run_control import _start

    proc, db, name = _start(small, "--stop-time", "none", "--realtime")
    try:
        with Bench.attach(name) as bench:
            assert not bench.owned and bench.realtime
            t0 = bench.tick
            bench.wait(0.1)
            assert bench.tick >= t0 + 100
            bench.set("i.u", 1.0)
            hit = bench.wait_until("i.u >= 1", timeout=1.0)
            assert hit.tick >= t0
            assert bench.trace("cnt.count").v[-1] >= t0 + 99
        assert db.state == "running"  # the bench did not own it: it goes on
        db.stop()
        proc.communicate(timeout=30)
        assert proc.returncode == 0
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
        db.close()


# --------------------------------------------------------------------------- pytest plugin


def _plugin_args():
    from importlib.metadata import entry_points

    installed = any(ep.value == "io_clients.bench.pytest_plugin" for ep in entry_points(group="pytest11"))
    return [] if installed else ["-p", "io_clients.bench.pytest_plugin"]


def test_the_plugin_fixture_marker_options_and_junit_report(pytester, small):
    pytester.makepyfile(test_plugged=f"""
        import pytest

        SYSTEM = {str(small)!r}

        @pytest.mark.system(SYSTEM, workers=0)
        def test_passes(bench):
            bench.wait(0.05)
            assert bench.tick == 50

        @pytest.mark.system(SYSTEM)
        def test_fails(bench):
            bench.wait(0.05)
            bench.trace("cnt.count").assert_max(below=10)

        def test_from_the_command_line(bench):
            assert bench.system == SYSTEM and not bench.realtime

        @pytest.mark.parametrize("k", [1, 2])
        @pytest.mark.system(SYSTEM)
        def test_variants(bench, k):
            bench.wait(0.01 * k)
            assert bench.tick == 10 * k
    """)
    xml = pytester.path / "report.xml"
    result = pytester.runpytest_subprocess(*_plugin_args(), "--system", str(small), f"--junitxml={xml}",
                                           "-p", "no:cacheprovider")
    result.assert_outcomes(passed=4, failed=1)
    result.stdout.fnmatch_lines(["*cnt.count: maximum above 10 over 0..0.049 s: worst sample 49 at t=0.049 s*",
                                 "*bench_recording: *test_fails.mcap*"])
    case = next(c for c in ET.parse(xml).getroot().iter("testcase") if c.get("name") == "test_fails")
    props = {p.get("name"): p.get("value") for p in case.iter("property")}
    assert os.path.isfile(props["bench_recording"]) and os.path.getsize(props["bench_recording"]) > 0
    assert props["bench_plot"].endswith(".png") and os.path.isfile(props["bench_plot"])
    ok = next(c for c in ET.parse(xml).getroot().iter("testcase") if c.get("name") == "test_passes")
    assert not list(ok.iter("property"))

    pytester.makepyfile(test_plugged=f"""
        def test_real_time(bench):
            assert bench.realtime and bench.rtf == 4.0
            bench.wait(0.05)
            assert bench.tick >= 50
    """)
    result = pytester.runpytest_subprocess(*_plugin_args(), "--system", str(small), "--realtime", "--rtf", "4",
                                           "--no-bench-record", "-p", "no:cacheprovider")
    result.assert_outcomes(passed=1)


def test_the_plugin_needs_a_system(pytester):
    pytester.makepyfile(test_nosys="def test_x(bench):\n    pass\n")
    result = pytester.runpytest_subprocess(*_plugin_args(), "-p", "no:cacheprovider")
    assert result.ret != 0
    result.stdout.fnmatch_lines(["*needs a system*mark.system*--system*"])


# --------------------------------------------------------------------------- wait_until: the first tick
def test_wait_until_finds_the_first_tick_where_the_condition_holds(tmp_path, test_fmus):
    # An Integrator alone, h = 0.125 s, u = 0.5, x0 = 0: x += 0.0625 per step, exactly (binary
    # fractions), so the row of tick n holds x = n/16: x >= 1 first at tick 16, x > 1.5 first at
    # 25 (1.5 itself at 24), x >= 2 at 32, x > 2.25 at 37. resolution 0.375 s: the run is stepped
    # 3 ticks at a time, so hits fall inside chunks and at their edges; text conditions are
    # evaluated over each chunk at once, a callable row by row: the same first tick.
    import shutil

    from tests.test_cli import component, write_ssd

    shutil.copy(test_fmus["Integrator"], tmp_path / "Integrator.fmu")
    ssd = write_ssd(tmp_path, "waitsys", [component("integ", "Integrator.fmu")], [], h=0.125, stop=100)
    with Bench(str(ssd), workers=0, params={"integ.u": 0.5, "integ.x0": 0.0}, resolution=0.375) as bench:
        for condition, tick in (("integ.x >= 0.5 and integ.x <= 0.5", 8), ("integ.x >= 1", 16),
                                ("integ.x > 1.5 or integ.x < -1", 25), ("integ.x0 > 5 or integ.x >= 2", 32),
                                (lambda s: s["integ.x"] > 2.25, 37)):
            hit = bench.wait_until(condition, timeout=10)
            assert (hit.tick, hit.time) == (tick, tick * 0.125), condition
            assert bench.get("integ.x") >= tick / 16 and hit.tick < bench.tick <= hit.tick + 3
        with pytest.raises(BenchError, match="did not hold"):
            bench.wait_until("integ.x0 != 0 and integ.x > 0", timeout=1)  # the parameter holds it false
