"""Running an engine live: the compiled loop publishing into the RTDB, and the chunk
and spin sizes the coordinator (engine/coordinator.py) paces with.

Shared by the single-process run and the coordinating worker of a multi-worker run.
"""
from __future__ import annotations

from orchestrator.engine.simulation import Engine

CHUNK_TICKS = 2000
CHUNK_WALL_S = 0.05  # paced, with observers fed between chunks (one process)
CHUNK_WALL_WORKER_S = 0.5  # paced, a worker process (nothing to feed between chunks)
SPIN_MIN_NS = 10_000
_wakeup: list[int] = []  # this process's measured wake-up latency (measured once)


def spin_margin_ns(period_ns: int) -> int:
    """The initial spin before each release: twice this process's measured wake-up
    latency (its 90th percentile over 50 sleeps of 200 us, measured once, ~15 ms) plus
    5 us, at least 10 us and at most a tenth of the period (the spin's share of one core).
    Only a start: the paced loop measures each of its own wake-ups and keeps the margin at
    their 99th percentile + 5 us within the same bounds (engine/spin_adapt.h), because a
    sleep of most of a 1 ms period wakes several times later than a 200 us one here."""
    from orchestrator.engine.loop import wakeup_latency_ns

    if not _wakeup:
        _wakeup.append(max(0, wakeup_latency_ns()))
    return int(max(SPIN_MIN_NS, min(2 * _wakeup[0] + 5_000, period_ns // 10)))


def attach_loop_to_rtdb(engine: Engine, db) -> None:
    """Make the compiled loop publish every tick's snapshot, history row and statistics."""
    plan = engine.plan
    engine.loop.set_publisher(db.section_addr("snap_f64_off"), db.section_addr("snap_i64_off"), plan.n_f64,
                              plan.n_i64, db.addr("seq"), db.addr("snap_tick"), db.addr("snap_time"),
                              db.section_addr("snap_forced_f64_off"), db.section_addr("snap_forced_i64_off"))
    engine.loop.set_history(db.history.ctypes.data, db.history.shape[0], db.history.shape[1],
                            db.addr("history_head"))
    engine.loop.set_publish_waiters(db.addr("seq_waiters"))
    engine.loop.set_stats(db.stats_rows.ctypes.data, db.addr("ticks_done"), db.addr("deadline_misses"))
    engine.loop.publish(engine.tick)  # clients see the initial values at once
