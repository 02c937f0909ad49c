"""Temporary folders and staged outputs of a killed run are reclaimed by the next run
(orchestrator/tempdirs.py), and only those: a live process's, another user's, and a link
named like one are left alone."""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

from rtdb.database import shm_path

from tests.test_cli import component, fmu_dir, read_csv, rtcosim, run_name, write_ssd  # noqa: F401 (fixture)


def _dead_pid() -> int:
    proc = subprocess.Popen([sys.executable, "-c", "pass"])
    proc.wait()
    return proc.pid


def _entries(folder, prefix):
    return sorted(p for p in os.listdir(folder) if p.startswith(prefix))


def test_a_crashed_runs_leftovers_are_reclaimed_by_the_next_run(fmu_dir, tmp_path):
    tmp = tmp_path / "tmp"
    out_dir = tmp_path / "out"
    tmp.mkdir()
    out_dir.mkdir()
    crash = write_ssd(fmu_dir, "crash", [component("f", "Faulty.fmu")], [], h=0.1, stop=1.0)
    # FMU in this very process (--workers 0) segfaults at t = 0.5: nothing can clean up after it
    name = run_name("crash")
    proc = rtcosim("run", crash, "--workers", "0", "--param", "f.mode=5", "--param", "f.fail_at=0.5",
                   "--out", out_dir / "crash.csv", "--name", name, tmpdir=tmp)
    Path(shm_path(name)).unlink(missing_ok=True)  # the crashed run's database (reclaimed by a run of that name)
    assert proc.returncode < 0, proc.stderr  # killed by its signal
    left_dirs = _entries(tmp, "rtcosim-")
    left_parts = _entries(out_dir, ".rtcosim-")
    assert left_dirs and left_parts, "the crash left nothing behind: the test does not test the reclaim"
    assert not (out_dir / "crash.csv").exists()  # never published half-written

    # what must survive the reclaim
    sleeper = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(120)"])
    try:
        live = tmp / f"rtcosim-fmu-{sleeper.pid}-live"
        live.mkdir()
        foreign = tmp / f"rtcosim-ssp-{_dead_pid()}-foreign"
        foreign.mkdir()
        os.chown(foreign, 65534, 65534) if os.getuid() == 0 else None
        precious = tmp_path / "precious"
        precious.mkdir()
        (precious / "data.txt").write_text("keep me")
        os.symlink(precious, tmp / f"rtcosim-run-{_dead_pid()}-link")
        stale_part = out_dir / f".rtcosim-{_dead_pid()}-x.csv.part"
        stale_part.write_text("time\n")

        ok = write_ssd(fmu_dir, "ok", [component("g", "Gain.fmu")], [], h=0.1, stop=1.0)
        proc = rtcosim("run", ok, "--out", out_dir / "ok.csv", tmpdir=tmp)
        assert proc.returncode == 0, proc.stderr
        assert len(read_csv(out_dir / "ok.csv")) == 11  # t = 0, 0.1, ..., 1.0

        remaining = set(_entries(tmp, "rtcosim-"))
        assert not remaining & set(left_dirs), f"the crashed run's folders were not reclaimed: {remaining}"
        assert live.name in remaining  # its process lives
        assert (precious / "data.txt").read_text() == "keep me"  # a link is never followed
        assert os.path.islink(tmp / next(p for p in remaining if p.endswith("-link")))
        if os.getuid() == 0:
            assert foreign.name in remaining  # another user's
        assert _entries(out_dir, ".rtcosim-") == []
    finally:
        sleeper.kill()
        sleeper.wait()
