"""The paced multi-worker hand-off (tickloop.c tl_worker_run): a worker other than the
coordinator sleeps until just before each release and then spins through it, instead of
falling back to the futex before the coordinator has released the tick. Whatever the
hand-off, the values must be the single process's, bit for bit."""
from __future__ import annotations

import os
import shutil

import pytest

from tests.test_cli import rtcosim, run_name
from tests.test_workers import chain  # noqa: F401 - the fixture

TWO_CPUS = hasattr(os, "sched_getaffinity") and len(os.sched_getaffinity(0)) >= 2


@pytest.mark.parametrize("layout", [
    ["--workers", "2"],  # each worker pinned to a CPU of its own: the spinning hand-off
    ["--workers", "3"],  # more workers than CPUs: no spin, the futex
])
def test_paced_workers_give_the_single_process_values(chain, tmp_path, layout):  # noqa: F811
    if not TWO_CPUS:
        pytest.skip("needs two CPUs")
    ref = tmp_path / "ref.csv"
    assert rtcosim("run", chain("ref"), "--out", ref).returncode == 0
    expected = ref.read_bytes()
    assert len(expected.splitlines()) == 62  # header, t = 0 and 60 ticks of 10 ms
    out = tmp_path / "paced.csv"
    proc = rtcosim("run", chain("paced", {"ramp": 2, "i1": 1, "g": 2, "i2": 1, "cnt": 2}), "--out", out,
                   "--realtime", "--name", run_name("handoff"), *layout)
    assert proc.returncode == 0, proc.stderr
    assert out.read_bytes() == expected


def test_paced_workers_on_cores_of_their_own_under_fifo_give_the_same_values(chain, tmp_path):  # noqa: F811
    if not TWO_CPUS:
        pytest.skip("needs two CPUs")
    cpus = sorted(os.sched_getaffinity(0))[:2]
    ref = tmp_path / "ref.csv"
    assert rtcosim("run", chain("ref"), "--out", ref).returncode == 0
    out = tmp_path / "bench.csv"
    proc = rtcosim("run", chain("bench", {"ramp": 1, "i1": 2, "g": 1, "i2": 2, "cnt": 1}), "--out", out,
                   "--realtime", "--cpus", ",".join(map(str, cpus)), "--rt-priority", "10",
                   "--name", run_name("handoff"), "--workers", "2")
    assert proc.returncode == 0, proc.stderr
    assert out.read_bytes() == ref.read_bytes()


class _PolicyWatcher:
    """A lossless observer noting the scheduling policy of the thread that feeds it."""

    every = 1
    wants_rows = True

    def __init__(self):
        self.policies, self.rows = set(), 0

    def on_start(self, db):
        pass

    def on_rows(self, ticks, f64, i64):
        self.rows += len(ticks)
        self.policies.add((os.sched_getscheduler(0), os.sched_getparam(0).sched_priority))

    def on_events(self, events):
        pass

    def on_end(self, end, stats):
        pass


def _fifo_permitted() -> bool:
    import subprocess
    import sys

    return subprocess.run([sys.executable, "-c", "import os; os.sched_setscheduler(0, os.SCHED_FIFO, "
                           "os.sched_param(10))"], capture_output=True).returncode == 0


def test_the_supervisor_feeding_a_lossless_observer_runs_fifo_below_the_workers(tmp_path, test_fmus):
    if not _fifo_permitted():
        pytest.skip("SCHED_FIFO is not permitted here")
    from orchestrator.engine.workers import SUPERVISOR_PRIORITY_BELOW
    from orchestrator.run import RunOptions, load_plan, run_plan
    from tests.test_cli import component, write_ssd

    shutil.copy(test_fmus["Counter"], tmp_path / "Counter.fmu")
    ssd = write_ssd(tmp_path, "sup", [component("a", "Counter.fmu")], [], h=0.001, stop=0.3)
    before = (os.sched_getscheduler(0), os.sched_getparam(0).sched_priority)
    watcher = _PolicyWatcher()
    res = run_plan(load_plan(str(ssd)), RunOptions(realtime=True, workers=1, rt_priority=30,
                                                    name=run_name("sup")), observers=[watcher])
    assert res.ticks == 300 and watcher.rows == 301  # every row, t = 0 included
    assert watcher.policies == {(os.SCHED_FIFO, 30 - SUPERVISOR_PRIORITY_BELOW)}
    assert (os.sched_getscheduler(0), os.sched_getparam(0).sched_priority) == before  # given back after the run


def test_busy_wait_gives_the_same_values_and_needs_realtime(chain, tmp_path):  # noqa: F811
    ref = tmp_path / "ref.csv"
    assert rtcosim("run", chain("ref"), "--out", ref).returncode == 0
    out = tmp_path / "busy.csv"
    # 60 ticks of 10 ms spun through, not slept: 0.6 s of one core per worker
    proc = rtcosim("run", chain("busy", {"ramp": 1, "i1": 2, "g": 1, "i2": 2, "cnt": 1}), "--out", out,
                   "--realtime", "--busy-wait", "--workers", "2", "--name", run_name("busy"))
    assert proc.returncode == 0, proc.stderr
    assert out.read_bytes() == ref.read_bytes()
    import re

    wall = re.search(r"ran 60 ticks .* in ([\d.]+) s wall", proc.stdout)
    assert wall and float(wall.group(1)) >= 0.59  # paced: 60 ticks of 10 ms take at least 0.59 s
    bad = rtcosim("run", chain("bad"), "--busy-wait")
    assert bad.returncode == 2 and len(bad.stderr.strip().splitlines()) == 1
    assert "--busy-wait needs --realtime" in bad.stderr


@pytest.mark.parametrize("workers", [0, 1])
def test_the_spin_margin_adapts_to_the_wake_ups_within_its_bounds(tmp_path, test_fmus, workers):
    """A paced run measures every wake-up and keeps its spin margin at their 99th
    percentile + 5 us, within [10 us, a tenth of the period]: the tick row says which."""
    from orchestrator.run import RunOptions, load_plan, run_plan
    from tests.test_cli import component, write_ssd

    shutil.copy(test_fmus["Counter"], tmp_path / "Counter.fmu")
    ssd = write_ssd(tmp_path, "margin", [component("a", "Counter.fmu")], [], h=0.001, stop=0.5)
    res = run_plan(load_plan(str(ssd)), RunOptions(realtime=True, workers=workers, name=run_name("margin")))
    tick = res.stats["tick"]
    assert tick["count"] == 500
    assert 10.0 <= tick["spin_margin"] <= 100.0  # us: 1 ms period
    # at 10 kHz a tenth of the period is 10 us, the least margin too: exactly 10 us
    ssd10 = write_ssd(tmp_path, "margin10k", [component("a", "Counter.fmu")], [], h=0.0001, stop=0.05)
    res10 = run_plan(load_plan(str(ssd10)), RunOptions(realtime=True, workers=workers, name=run_name("margin10k")))
    assert res10.stats["tick"]["spin_margin"] == 10.0
    # as fast as possible: no pacing, no margin reported
    fast = run_plan(load_plan(str(ssd)), RunOptions(workers=workers, name=run_name("margin_fast")))
    assert "spin_margin" not in fast.stats["tick"]


@pytest.mark.parametrize("workers", [0, 1])
def test_every_missed_deadline_is_an_event_with_its_tick_and_turnaround(test_fmus, workers):
    """A step that costs about 20 periods (MassSpring, 100,000 RK4 sub-steps of ~20 ns at a
    100 us period) misses every deadline: each is a "miss" event at the tick reached late,
    its value the turnaround (> the period); beyond the 256 the loop keeps per chunk, one
    "misses" event counts the rest, so the events account for every miss counted."""
    from orchestrator.plan import build_plan
    from orchestrator.run import RunOptions, run_plan
    from tests.test_parallel import _spring, _system

    plan = build_plan(_system([_spring(test_fmus, "s", 100_000)], h=1e-4, stop=0.03))
    res = run_plan(plan, RunOptions(realtime=True, workers=workers, name=run_name("misses")))
    tick = res.stats["tick"]
    assert tick["count"] == 300 and tick["misses"] == 300
    itemised = [e for e in res.events if e.kind == "miss"]
    counted = [e for e in res.events if e.kind == "misses"]
    assert len(itemised) == 256 and [e.tick for e in itemised] == list(range(1, 257))  # all 300 ticks: one chunk
    assert all(e.value > 100_000 for e in itemised) and all(e.name is None for e in itemised)
    assert [e.value for e in itemised] == sorted(e.value for e in itemised)  # absolute deadlines: later and later
    assert len(counted) == 1 and counted[0].value == 300 - 256
