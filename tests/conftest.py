"""Shared pytest fixtures of the rtcosim test-suite."""
from __future__ import annotations

import contextlib
import subprocess
import sys
from pathlib import Path

import pytest

REPO_ROOT = Path(__file__).resolve().parent.parent
if str(REPO_ROOT) not in sys.path:
    sys.path.insert(0, str(REPO_ROOT))

TEST_FMU_DIR = REPO_ROOT / "build" / "test-fmus"
#: Shared test data (data/teimorbit, fmus/quarter_truck) beside the project root, where CI puts it;
#: the tests that need it skip when it is absent, and only then.
SHARED = REPO_ROOT.parent / "shared"


RUN_OWN_KINDS = ("miss", "misses")  # events a real-time run logs itself (missed deadlines)


def client_events(events):
    """The events clients caused (writes, notes, commands), without the run's own missed
    deadlines, which a real-time run on a loaded machine may log at any tick."""
    return [e for e in events if e.kind not in RUN_OWN_KINDS]


@contextlib.contextmanager
def live_system(system, *, stop_timeout: float = 20):
    """``(name, Database)`` of ``system`` (an .ssd/.ssp path) running in real time until stopped,
    in a ``rtcosim run`` child process of a unique name (tests.test_run_control._start). On
    leaving, the run is stopped (killed when it has not ended ``stop_timeout`` s later) and the
    database closed. For the module fixtures that share one live system among their tests."""
    import rtdb
    from tests.test_run_control import _start

    proc, db, name = _start(system, "--stop-time", "none", "--realtime")
    try:
        yield name, db
    finally:
        try:
            db.stop()
        except rtdb.RtdbError:
            pass  # it has ended already
        try:
            proc.wait(timeout=stop_timeout)
        except subprocess.TimeoutExpired:
            proc.kill()
        db.close()


def end_child(proc: subprocess.Popen, *, timeout: float = 10) -> str:
    """End a client child process (``rtcosim gui``, ``foxglove``, ...) started with stderr
    piped: SIGTERM, SIGKILL when it has not ended after ``timeout`` s. Returns its stderr,
    which must hold no traceback."""
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            proc.kill()
    err = proc.stderr.read()
    assert "Traceback" not in err, err
    return err


@pytest.fixture(scope="session")
def test_fmus() -> dict[str, Path]:
    """The project's own test FMUs (tests/fmus/<Name>/), built into build/test-fmus/:
    ``{"Gain": Path(".../Gain.fmu"), ...}``. Incremental: only changed sources rebuild."""
    from tests.fmus.build import build_test_fmus

    return build_test_fmus(TEST_FMU_DIR)


@pytest.fixture(autouse=True)
def _cpus_unchanged():
    """Hermetic: a test leaves this process on the CPUs it found (a client that keeps off a
    run's real-time cores inside the test process must give them back at close)."""
    import os

    if not hasattr(os, "sched_getaffinity"):
        yield
        return
    before = os.sched_getaffinity(0)
    yield
    after = os.sched_getaffinity(0)
    if after != before:
        os.sched_setaffinity(0, before)
        pytest.fail(f"the test left this process on CPUs {sorted(after)} (it had {sorted(before)})")
