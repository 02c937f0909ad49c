"""Run control through the RTDB, one run path across layouts, exact times at the edges.

Systems are built from the project's test FMUs (tests/fmus/README.md): Counter's count
is the number of its steps (= the tick with rate 1), Integrator integrates x += u*h,
Gain gives y = k*u. Every expected value follows from those equations.
"""
from __future__ import annotations

import csv
import os
import shutil
import subprocess
import sys
import time

import pytest

import rtdb
from orchestrator.api import Observer, RunOptions, load_plan, run_plan
from orchestrator.errors import ConfigError, ObserverError
from rtdb import RtdbError
from tests.test_cli import component, rtcosim, write_ssd
from tests.conftest import client_events


def _system(tmp_path, test_fmus, name, *, h=0.001, stop=1.2):
    for fmu in ("Counter", "Integrator", "Gain"):
        shutil.copy(test_fmus[fmu], tmp_path / f"{fmu}.fmu")
    return write_ssd(tmp_path, name, [component("cnt", "Counter.fmu", params={"slope": 1.0}),
                                      component("i", "Integrator.fmu", rate=2),
                                      component("g", "Gain.fmu", params={"k": 2.0})],
                     [("cnt", "ramp", "g", "u")], h=h, stop=stop)


def _start(ssd, *args):
    """A live run of ``ssd`` (unique name) in a child process, and its database once running."""
    name = f"{ssd.stem}-{os.getpid()}-{time.monotonic_ns() % 10**6}"
    proc = subprocess.Popen([sys.executable, "-m", "io_clients.cli", "run", str(ssd), "--name", name, *map(str, args)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline:
        try:
            db = rtdb.attach(name)
            if db.state in ("running", "paused"):
                return proc, db, name
            db.close()
        except RtdbError:
            pass
        if proc.poll() is not None:
            raise AssertionError(proc.communicate())
        time.sleep(0.01)
    proc.kill()
    raise AssertionError("the run did not come up")


def _wait(pred, timeout=10.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if pred():
            return True
        time.sleep(0.005)
    return False


@pytest.mark.parametrize("workers", ["0", "1", "2"])
def test_pause_step_resume_rtf_and_stop_from_a_client(tmp_path, test_fmus, workers):
    ssd = _system(tmp_path, test_fmus, "ctl")
    out = tmp_path / "out.csv"
    proc, db, name = _start(ssd, "--stop-time", "none", "--realtime", "--workers", workers, "--out", out)
    try:
        db.pause()
        assert db.wait_state("paused") == "paused"
        held = db.tick
        time.sleep(0.2)  # 200 ticks of real time: none may pass while paused
        assert db.tick == held
        db.step(5)
        assert _wait(lambda: db.tick == held + 5 and db.state == "paused")
        time.sleep(0.05)
        assert db.tick == held + 5  # and then it holds again
        db.set_rtf(0)  # as fast as possible
        db.resume()
        assert _wait(lambda: db.tick > held + 3000, timeout=20)  # far faster than 1 tick/ms
        assert db.rtf == 0.0 and not db.realtime
        db.stop()
        stdout, stderr = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == 0, stderr
    assert "stopped by a client" in stdout
    kinds = [e.kind for e in client_events(db.events())]
    assert kinds == ["pause", "step", "rtf", "resume", "stop"]
    steps = [e for e in db.events() if e.kind == "step"]
    assert steps[0].value == 5 and steps[0].name is None
    db.close()
    with open(out) as fh:
        rows = list(csv.DictReader(fh))
    # every tick once, in order, up to the tick the stop took effect at; times exact
    ticks = [int(r["cnt.count"]) for r in rows]
    assert ticks == list(range(len(rows)))
    assert all(r["time"] == repr(float(f"{n}e-3")) for n, r in zip(ticks, rows))


def test_run_control_commands_of_the_cli(tmp_path, test_fmus):
    ssd = _system(tmp_path, test_fmus, "cli")
    proc, db, name = _start(ssd, "--stop-time", "none", "--realtime")
    try:
        r = rtcosim("pause", "--system", name)
        assert r.returncode == 0 and "pause" in r.stdout, r.stderr
        db.wait_state("paused")
        r = rtcosim("step", "3", "--system", name)
        assert r.returncode == 0, r.stderr
        r = rtcosim("step", "0", "--system", name)
        assert r.returncode == 2 and "1 or more" in r.stderr and "Traceback" not in r.stderr
        r = rtcosim("rtf", "-1", "--system", name)
        assert r.returncode == 2 and ">= 0" in r.stderr
        r = rtcosim("rtf", "2", "--system", name)
        assert r.returncode == 0
        r = rtcosim("resume", "--system", name)
        assert r.returncode == 0
        assert _wait(lambda: db.rtf == 2.0 and db.state == "running")
        r = rtcosim("stop", "--system", name)
        assert r.returncode == 0
        proc.communicate(timeout=30)
        assert proc.returncode == 0
        r = rtcosim("pause", "--system", name)
        assert r.returncode == 5 and r.stderr.count("\n") == 1 and "Traceback" not in r.stderr
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
        db.close()


def test_a_write_to_an_overridden_signal_is_refused(tmp_path, test_fmus):
    ssd = _system(tmp_path, test_fmus, "ovr")
    proc, db, name = _start(ssd, "--stop-time", "none", "--realtime")
    try:
        db.override("i.u", 3.0)
        assert _wait(lambda: db.snapshot().forced("i.u"))
        snap = db.snapshot()
        assert snap.overrides() == {"i.u": 3.0} and snap["i.u"] == 3.0  # flags and values of one tick
        with pytest.raises(RtdbError, match=r"an override holds it at 3\.0.*release i\.u"):
            db.write("i.u", 1.0)
        r = rtcosim("set", "i.u", "1", "--system", name)
        assert r.returncode == 5 and "override holds it" in r.stderr
        db.release("i.u")
        assert _wait(lambda: not db.snapshot().forced("i.u"))
        db.write("i.u", 1.0)  # accepted once released
        assert _wait(lambda: any(e.kind == "write" for e in db.events()))
        db.stop()
        proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
        db.close()


def test_a_write_queued_behind_an_override_is_refused_and_logged(tmp_path, test_fmus):
    """Override and write arrive in the same tick boundary: the forced value holds and
    the write is logged as refused, not silently lost."""
    plan = load_plan(str(_system(tmp_path, test_fmus, "queued", stop=3.0)))  # more than one chunk
    done = []

    def drive(engine):
        if not done:
            engine.override("i.u", 3.0)
            engine.write("i.u", 1.0)  # accepted here: the override is not applied yet
            done.append(1)

    result = run_plan(plan, RunOptions(workers=0, rtdb=False), on_chunk=drive)
    assert [(e.kind, e.name, e.value) for e in result.events] == [("override", "i.u", 3.0), ("refused", "i.u", 1.0)]


def _layout_run(ssd, workers, tmp_path):
    out = tmp_path / f"w{workers}.csv"
    plan = load_plan(str(ssd))
    result = run_plan(plan, RunOptions(workers=workers, rtdb=workers > 0, name=f"lay{workers}-{os.getpid()}",
                                       out_csv=str(out), profiles=(("i.u", (0.0, 600.0), (0.0, 6.0), False),)))
    return result, out.read_bytes()


def test_the_same_run_gives_the_same_end_events_and_results_in_every_layout(tmp_path, test_fmus):
    ssd = _system(tmp_path, test_fmus, "layouts", h=0.001, stop=1.2)
    runs = [_layout_run(ssd, w, tmp_path) for w in (0, 1, 2)]
    ends = {r.end for r, _ in runs}
    assert len(ends) == 1
    (end,) = ends
    # exact time at the edges: tick 1200 of h = 1 ms is 1.2 s, not 1.2000000000000002
    assert end.tick == 1200 and end.reason == "stop" and end.time == 1.2
    assert len({csv_bytes for _, csv_bytes in runs}) == 1  # bit for bit
    assert len({tuple(sorted(r.final.items())) for r, _ in runs}) == 1
    assert len({tuple(r.events) for r, _ in runs}) == 1
    last = runs[0][1].decode().splitlines()[-1].split(",")
    assert last[0] == "1.2"


def test_stop_time_inf_and_none_run_until_stopped(tmp_path, test_fmus):
    ssd = _system(tmp_path, test_fmus, "inf")
    for spelling in ("inf", "none"):
        proc, db, name = _start(ssd, "--stop-time", spelling, "--workers", "0")
        assert db.catalog.n_end is None and db.catalog.stop_time is None
        assert _wait(lambda: db.tick > 2000)  # past the file's stop time of 1.2 s
        db.stop()
        out, err = proc.communicate(timeout=30)
        assert proc.returncode == 0, err
        db.close()
    r = rtcosim("run", ssd, "--stop-time", "nan")
    assert r.returncode == 2 and "--stop-time" in r.stderr and "Traceback" not in r.stderr


class _FailsAtEnd(Observer):
    wants_rows = False

    def on_end(self, end, stats):
        raise RuntimeError("disk went away")


def test_an_observer_failing_at_the_end_fails_the_run_with_its_message(tmp_path, test_fmus):
    plan = load_plan(str(_system(tmp_path, test_fmus, "obsfail", stop=0.01)))
    out = tmp_path / "kept.csv"
    with pytest.raises(ObserverError, match="_FailsAtEnd failed at the end of the run: RuntimeError: disk went away"):
        run_plan(plan, RunOptions(workers=1, rtdb=True, name=f"obsfail{os.getpid()}", out_csv=str(out)),
                 observers=[_FailsAtEnd()])
    assert len(out.read_text().splitlines()) == 1 + 11  # the results were still kept: ticks 0..10


def test_on_chunk_needs_the_fmus_in_this_process(tmp_path, test_fmus):
    plan = load_plan(str(_system(tmp_path, test_fmus, "chunk", stop=0.01)))
    with pytest.raises(ConfigError, match="workers=0"):
        run_plan(plan, RunOptions(workers=1), on_chunk=lambda engine: None)
