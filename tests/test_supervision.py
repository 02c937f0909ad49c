"""Supervision with no gap: every way a worker can die (a signal, exit() or _exit() inside an
FMU) and every hang in any FMI call (instantiate, initialization, step, terminate, free) or a
SIGSTOPped worker is caught within the watchdog, and reported in one line naming the FMU,
the call and the simulation time, for one and for two workers.

The faults are the Faulty test FMU's: ``mode`` 9/10 (exit/_exit in doStep), and
FAULTY_LIFECYCLE=<call>:<hang|exit|segfault> for the life-cycle calls."""
from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tests.test_cli import component, read_csv, run_name, write_ssd

WATCHDOG = 1.0
#: a run that must end within the watchdog takes at most this long in all (start-up included)
LIMIT_S = 60


@pytest.fixture
def system(tmp_path, test_fmus):
    def make(fmu="Faulty"):
        shutil.copy(test_fmus[fmu], tmp_path / f"{fmu}.fmu")
        shutil.copy(test_fmus["Gain"], tmp_path / "Gain.fmu")
        return write_ssd(tmp_path, f"sup{fmu}", [component("f", f"{fmu}.fmu"), component("g", "Gain.fmu")],
                         [], h=0.1, stop=2.0)
    return make


def run(ssd, *args, env=None, timeout=LIMIT_S):
    env = {**os.environ, **(env or {})}
    t0 = time.monotonic()
    proc = subprocess.run([sys.executable, "-m", "io_clients.cli", "run", str(ssd), "--watchdog", str(WATCHDOG),
                           "--name", run_name("sup"), *map(str, args)], capture_output=True, text=True, env=env,
                          timeout=timeout)
    assert "Traceback" not in proc.stderr and "internal error" not in proc.stderr, proc.stderr
    return proc, time.monotonic() - t0


def error_line(proc) -> str:
    lines = [ln for ln in proc.stderr.splitlines() if ln.startswith("error:")]
    assert len(lines) == 1, proc.stderr
    return lines[0]


@pytest.mark.parametrize("workers", [1, 2])
@pytest.mark.parametrize("mode, code", [(9, 3), (10, 4)])
def test_exit_inside_do_step_is_reported_with_the_fmu_the_call_and_the_time(system, workers, mode, code):
    proc, _ = run(system(), "--workers", workers, "--param", f"f.mode={mode}", "--param", "f.fail_at=0.5")
    assert proc.returncode != 0
    line = error_line(proc)
    assert "FMU 'f'" in line and f"exit code {code}" in line and "its fmi2DoStep at t=0.5 s" in line, line


@pytest.mark.parametrize("workers", [1, 2])
@pytest.mark.parametrize("call", ["Instantiate", "EnterInitializationMode", "ExitInitializationMode", "Terminate",
                                  "FreeInstance"])
def test_a_hang_in_any_life_cycle_call_is_caught_by_the_watchdog(system, workers, call):
    proc, seconds = run(system(), "--workers", workers, env={"FAULTY_LIFECYCLE": f"{call}:hang"})
    assert proc.returncode != 0
    line = error_line(proc)
    at = "t=2 s" if call in ("Terminate", "FreeInstance") else "t=0 s"  # the end of the run, or its start
    assert f"FMU 'f' hung: its fmi2{call} at {at} did not return within {WATCHDOG:g} s" in line, line


@pytest.mark.parametrize("how, expect", [("exit", "ended its worker process (exit code 5, exit() called in"),
                                         ("segfault", "crashed (SIGSEGV) in")])
def test_death_in_a_life_cycle_call_names_the_call(system, how, expect):
    for call in ("Instantiate", "EnterInitializationMode", "Terminate"):
        proc, _ = run(system("Faulty3"), "--workers", 2, env={"FAULTY_LIFECYCLE": f"{call}:{how}"})
        line = error_line(proc)
        fn = "fmi3InstantiateCoSimulation" if call == "Instantiate" else f"fmi3{call}"
        assert proc.returncode != 0 and f"FMU 'f' {expect} its {fn} at t=" in line, line


def test_results_up_to_the_end_are_kept_when_terminate_hangs(system, tmp_path):
    out = tmp_path / "out.csv"
    proc, _ = run(system(), "--workers", 1, "--out", out, env={"FAULTY_LIFECYCLE": "Terminate:hang"})
    assert proc.returncode != 0 and "fmi2Terminate" in error_line(proc)
    rows = read_csv(out)
    assert [round(float(r["time"]), 9) for r in rows] == [round(0.1 * k, 9) for k in range(21)]


def _children(pid: int) -> list[int]:
    try:
        return [int(p) for p in Path(f"/proc/{pid}/task/{pid}/children").read_text().split()]
    except OSError:
        return []


@pytest.mark.parametrize("workers", [1, 2])
def test_a_sigstopped_worker_is_caught_within_the_watchdog(system, workers):
    ssd = system()
    proc = subprocess.Popen([sys.executable, "-m", "io_clients.cli", "run", str(ssd), "--watchdog", str(WATCHDOG),
                             "--workers", str(workers), "--stop-time", "none", "--realtime",
                             "--name", run_name("stop")], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 30
        kids = []
        while time.monotonic() < deadline and len(kids) < workers:
            kids = _children(proc.pid)
            time.sleep(0.05)
        assert len(kids) >= workers, "the workers did not start"
        time.sleep(0.5)  # running
        victim = kids[-1]
        t_stop = time.monotonic()
        os.kill(victim, signal.SIGSTOP)
        _, err = proc.communicate(timeout=LIMIT_S)
        seconds = time.monotonic() - t_stop
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode != 0
    line = [ln for ln in err.splitlines() if ln.startswith("error:")]
    assert len(line) == 1 and ("was stopped (SIGSTOP)" in line[0] or "hung" in line[0]), err
    assert seconds < WATCHDOG + 10, f"caught after {seconds:.1f} s"  # the watchdog plus the clean-up's grace


@pytest.mark.parametrize("workers", [0, 1, 2])
def test_ctrl_c_with_workers_and_out_is_interrupted_with_the_csv_complete(tmp_path, test_fmus, workers):
    """Ctrl-C while a run goes as fast as it can: exit code 130, 'interrupted', and a CSV whose
    rows are every tick from the start up to the last one, none cut."""
    shutil.copy(test_fmus["Counter"], tmp_path / "Counter.fmu")
    shutil.copy(test_fmus["Gain"], tmp_path / "Gain.fmu")
    ssd = write_ssd(tmp_path, "ctrlc", [component("c", "Counter.fmu"), component("g", "Gain.fmu")], [],
                    h=0.001, stop=100000.0)
    out = tmp_path / "out.csv"
    proc = subprocess.Popen([sys.executable, "-m", "io_clients.cli", "run", str(ssd), "--workers", str(workers),
                             "--out", str(out), "--name", run_name("ctrlc")],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline and not (any(out.parent.glob(".rtcosim-*.part")) and
                                                   len(_children(proc.pid)) >= workers):
            time.sleep(0.05)
        time.sleep(1.5)  # ticks are flowing
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=LIMIT_S)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 130, err
    assert "interrupted" in err and "internal error" not in err and "Traceback" not in err, err
    rows = read_csv(out)
    assert len(rows) > 10
    ticks = [round(float(r["time"]) / 0.001) for r in rows]
    assert ticks == list(range(len(rows)))  # every tick, in order, from the start
    assert all(float(r["time"]) == pytest.approx(0.001 * k, abs=1e-9) for k, r in enumerate(rows))
