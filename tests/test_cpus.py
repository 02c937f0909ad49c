"""Real-time workers on cores of their own, clients kept off them (rtdb.cpus).

A real-time run publishes the CPUs its workers are pinned to in the RTDB header; its
supervisor (every thread) and the clients that attach (`rtcosim io`, `gui`, `foxglove`,
`signals`, `record`, bench scripts) move to the other CPUs the process may use. Checked
on processes this test starts, through their own /proc/<pid>/task entries.
"""
from __future__ import annotations

import os
import subprocess
import sys
import textwrap
import time

import pytest

import rtdb

from tests.test_run_control import _start, _system

pytestmark = pytest.mark.skipif(not hasattr(os, "sched_getaffinity") or len(os.sched_getaffinity(0)) < 2,
                                reason="needs two CPUs this process may use")


def _cpus_of_threads(pid: int) -> dict[int, set[int]]:
    """{thread id: its allowed CPUs} from /proc/<pid>/task/<tid>/status."""
    out = {}
    for tid in os.listdir(f"/proc/{pid}/task"):
        try:
            text = open(f"/proc/{pid}/task/{tid}/status").read()
        except OSError:
            continue
        spec = next(line.split(":", 1)[1].strip() for line in text.splitlines() if line.startswith("Cpus_allowed_list"))
        cpus = set()
        for part in spec.split(","):
            a, _, b = part.partition("-")
            cpus.update(range(int(a), int(b or a) + 1))
        out[int(tid)] = cpus
    return out


def test_realtime_run_publishes_its_worker_cpus_and_its_supervisor_keeps_off_them(tmp_path, test_fmus):
    allowed = sorted(os.sched_getaffinity(0))
    worker_cpu, rest = allowed[-1], set(allowed[:-1])
    ssd = _system(tmp_path, test_fmus, "cpus", stop=1e9)
    proc, db, name = _start(ssd, "--realtime", "--stop-time", "none", "--cpus", worker_cpu)
    try:
        assert db.realtime_cpus == frozenset({worker_cpu})
        # the supervisor moves once every worker is forked; the run may report 'running' just before
        deadline = time.monotonic() + 10
        while True:
            supervisor = _cpus_of_threads(proc.pid)
            if supervisor and all(cpus == rest for cpus in supervisor.values()):
                break
            assert time.monotonic() < deadline, supervisor
            time.sleep(0.05)
    finally:
        db.stop()
        proc.communicate(timeout=30)
        db.close()


def test_a_client_moves_every_thread_off_the_workers_cpus(tmp_path, test_fmus):
    allowed = sorted(os.sched_getaffinity(0))
    worker_cpu, rest = allowed[-1], set(allowed[:-1])
    ssd = _system(tmp_path, test_fmus, "cpuclient", stop=1e9)
    proc, db, name = _start(ssd, "--realtime", "--stop-time", "none", "--cpus", worker_cpu)
    # a thread that exists before the client attaches must move too (Linux keeps a mask per thread)
    client = subprocess.Popen([sys.executable, "-c", textwrap.dedent(f"""
        import os, sys, threading, time
        import rtdb
        from rtdb.cpus import keep_off_realtime
        stop = threading.Event()
        t = threading.Thread(target=stop.wait); t.start()
        db = rtdb.attach({name!r})
        print(keep_off_realtime(db), flush=True)
        print("ready", flush=True)
        sys.stdin.readline()
        db.close()  # gives the process its CPUs back
        print(",".join(map(str, sorted(os.sched_getaffinity(0)))), flush=True)
        stop.set(); t.join()
        """)], stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        note = client.stdout.readline().strip()
        assert client.stdout.readline().strip() == "ready", client.stderr.read()
        assert f"off the real-time workers' {worker_cpu}" in note
        threads = _cpus_of_threads(client.pid)
        assert len(threads) >= 2 and all(cpus == rest for cpus in threads.values()), threads
        back = client.communicate("\n", timeout=30)[0].strip()
        assert back == ",".join(map(str, allowed)), back
    finally:
        if client.poll() is None:
            client.kill()
            client.communicate()
        db.stop()
        proc.communicate(timeout=30)
        db.close()


def test_as_fast_as_possible_nothing_is_published_and_nobody_moves(tmp_path, test_fmus):
    ssd = _system(tmp_path, test_fmus, "cpusafap", stop=1e9)
    proc, db, name = _start(ssd, "--stop-time", "none")
    try:
        assert db.realtime_cpus == frozenset()
        from rtdb.cpus import keep_off_realtime

        assert keep_off_realtime(db) is None
    finally:
        db.stop()
        proc.communicate(timeout=30)
        db.close()


def test_an_attached_client_gives_its_cpus_back_at_close(tmp_path, test_fmus):
    """A client living inside a longer process (a test session, a bench script) is only
    moved while it is attached."""
    from rtdb.cpus import keep_off_realtime

    allowed = os.sched_getaffinity(0)
    worker_cpu = sorted(allowed)[-1]
    ssd = _system(tmp_path, test_fmus, "cpuback", stop=1e9)
    proc, db, name = _start(ssd, "--realtime", "--stop-time", "none", "--cpus", worker_cpu)
    try:
        client = rtdb.attach(name)
        try:
            assert keep_off_realtime(client) is not None
            assert os.sched_getaffinity(0) == allowed - {worker_cpu}
        finally:
            client.close()
        assert os.sched_getaffinity(0) == allowed
    finally:
        os.sched_setaffinity(0, allowed)
        db.stop()
        proc.communicate(timeout=30)
        db.close()
