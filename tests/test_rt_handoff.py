"""The paced multi-worker hand-off (tickloop.c tl_worker_run): a worker other than the
coordinator sleeps until just before each release and then spins through it, instead of
falling back to the futex before the coordinator has released the tick. Whatever the
hand-off, the values must be the single process's, bit for bit."""
from __future__ import annotations

import os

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
