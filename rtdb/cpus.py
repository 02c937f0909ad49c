"""Where a process runs: the run's real-time workers pinned to CPUs of their own, and
clients (bridges, the GUI, recorders, bench scripts) kept off those CPUs.

A run started with ``--cpus`` publishes its workers' CPUs in the RTDB header
(``Database.set_realtime_cpus``); a client that attaches calls ``keep_off_realtime(db)``
before it starts its threads, so its work (and the zenoh, web or CAN threads it starts
later, which inherit the mask) never lands on a worker's core. Threads that already exist
are moved too: Linux keeps one CPU mask per thread, and ``os.sched_setaffinity(0, ...)``
sets only the calling thread's.
"""
from __future__ import annotations

import os


def set_process_cpus(cpus) -> None:
    """Pin every thread of this process to ``cpus`` (threads that end meanwhile are skipped)."""
    cpus = set(cpus)
    try:
        tids = [int(t) for t in os.listdir("/proc/self/task")]
    except OSError:
        tids = [0]
    for tid in tids:
        try:
            os.sched_setaffinity(tid, cpus)
        except ProcessLookupError:
            pass


def keep_off_realtime(db) -> str | None:
    """Move this process off the CPUs of ``db``'s real-time workers, if the run pinned
    them and this process may use other CPUs, until ``db.close()`` (which gives the
    process its CPUs back). Returns a one-line note of the move, or None when nothing
    changed (no pinned workers, or no other CPU allowed)."""
    if not hasattr(os, "sched_getaffinity"):
        return None
    workers = set(db.realtime_cpus)
    if not workers:
        return None
    mine = os.sched_getaffinity(0)
    rest = mine - workers
    if not rest or rest == mine:
        return None
    try:
        set_process_cpus(rest)
    except OSError as exc:
        return f"could not move off the real-time workers' CPUs {sorted(workers)} ({exc.strerror})"
    db._cpus_before = mine  # Database.close() gives them back (a client may live inside a longer process)
    return f"on CPUs {','.join(map(str, sorted(rest)))}, off the real-time workers' {','.join(map(str, sorted(workers)))}"
