"""The real-time preparation of a worker process and the spin margin chosen from the
measured wake-up latency (tickloop.c tl_rt_prepare, tl_wakeup_latency_ns)."""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

_CHILD = """
import ctypes, resource
from orchestrator.engine.loop import rt_prepare
libc = ctypes.CDLL(None)
before = libc.prctl(30, 0, 0, 0, 0)  # PR_GET_TIMERSLACK
rc = rt_prepare(stack_bytes=1 << 20, lock_memory=True)
after = libc.prctl(30, 0, 0, 0, 0)
locked = [l for l in open('/proc/self/status') if l.startswith('VmLck:')][0].split()[1]
print(before, after, rc, locked)
"""


def test_rt_prepare_sets_timer_slack_and_locks_where_permitted():
    # in a child: the lock and the slack are the process's own, not the test runner's
    out = subprocess.run([sys.executable, "-c", _CHILD], capture_output=True, text=True, check=True,
                         env={**os.environ, "PYTHONPATH": str(ROOT)}).stdout.split()
    before, after, rc, locked_kb = map(int, out)
    assert after == 1  # 1 ns: wake-ups are not deferred to batch timers
    if rc == 0:  # permitted (root or a memlock limit large enough): the mappings are locked
        assert locked_kb > 0
    else:  # not permitted: the errno of mlockall (ENOMEM or EPERM), nothing else changes
        assert rc in (12, 1) and locked_kb == 0


def test_spin_margin_follows_the_wake_up_latency(monkeypatch):
    from orchestrator.engine import realtime as rt

    monkeypatch.setattr(rt, "_wakeup", [20_000])  # a measured 20 us
    assert rt.spin_margin_ns(1_000_000) == 45_000  # twice it plus 5 us
    assert rt.spin_margin_ns(200_000) == 20_000  # never more than a tenth of the period
    monkeypatch.setattr(rt, "_wakeup", [0])
    assert rt.spin_margin_ns(1_000_000) == rt.SPIN_MIN_NS


def test_wakeup_latency_is_measured():
    from orchestrator.engine.loop import wakeup_latency_ns

    lat = wakeup_latency_ns(samples=20, sleep_ns=100_000, permille=500)
    assert 0 <= lat < 1_000_000_000  # an overshoot: never negative (the sleep is absolute)
    assert wakeup_latency_ns(samples=0) == -1


_AFFINITY = """
import json, os
from orchestrator.engine.workers import _keep_off_workers
mine = os.sched_getaffinity(0)
worker_cpu = max(mine)
before = _keep_off_workers([worker_cpu])
during = os.sched_getaffinity(0)
print(json.dumps([sorted(mine), sorted(before or []), sorted(during), _keep_off_workers(sorted(during)) is None,
                  _keep_off_workers([]) is None]))
"""


def test_supervisor_moves_off_the_workers_cores():
    if len(os.sched_getaffinity(0)) < 2:
        import pytest
        pytest.skip("needs two usable CPUs")
    out = subprocess.run([sys.executable, "-c", _AFFINITY], capture_output=True, text=True, check=True,
                         env={**os.environ, "PYTHONPATH": str(ROOT)}).stdout.strip()
    mine, before, during, all_taken, none_given = json.loads(out)
    assert before == mine  # what to restore
    assert during == [c for c in mine if c != max(mine)]  # every CPU but the worker's
    assert all_taken and none_given  # workers on every CPU it has, or no --cpus: it stays where it is
