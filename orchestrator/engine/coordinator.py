"""The coordinator's loop and the observers' one tick source.

``coordinate`` owns the stepping of a run: the same code whether the FMUs step in
this process (``workers=0``) or in worker processes (there it runs in worker 0, the
coordinator). Between calls into the compiled loop it serves the RTDB's write queue:
client writes, overrides and releases go to the engine, run-control commands are
applied here, all at the tick boundary the loop returned at, and logged with it.

Run control (rtdb.Database.pause/resume/step/stop/set_rtf, `rtcosim pause|...`):

    pause      hold at the next tick boundary (state 'paused'); observers are still served
    resume     go on; real time restarts its clock at the current tick (no burst of late ticks)
    step N     run N ticks more, then pause (from a pause or while running)
    stop       end the run cleanly at this tick boundary (RunEnd reason 'stopped')
    rtf F      pace at F times the wall clock from this tick on; 0: as fast as possible

``Feeder`` hands observers every published tick from the RTDB's history ring, as far
as rows are final, and the logged events; in one process it runs between chunks
(the chunk is at most half the ring, so no row is overwritten before it is read),
with workers in the supervisor while they run (as a lossless consumer: the
coordinator waits rather than overwrite a row not yet taken).
"""
from __future__ import annotations

import time

import numpy as np

from orchestrator.engine import realtime as rt  # chunk sizes and spin, read at each run (tests tune them)
from orchestrator.engine.simulation import Engine, RunEnd
from orchestrator.errors import SimulationError
from rtdb import layout as L

__all__ = ["coordinate", "Feeder", "PAUSE_POLL_S"]

PAUSE_POLL_S = 0.001


class _Control:
    """Run-control state of one run (the coordinator's only)."""

    def __init__(self, engine: Engine, db, options, sync, *, fed_elsewhere: bool = False):
        self.engine, self.db, self.sync = engine, db, sync
        # fed_elsewhere: no serve() between chunks (a worker process; the supervisor feeds
        # the observers from the history ring, the loop itself waits for it): the chunks
        # can be long, see rebase()
        self.fed_elsewhere = fed_elsewhere
        self.paused = False
        self.budget = 0  # ticks still to run before pausing again (step N)
        self.stop_on_overrun = options.on_overrun == "stop"
        self.rtf = float(options.rtf) if options.realtime else 0.0
        self.busy_wait = bool(getattr(options, "busy_wait", False))
        self.pacing = None
        self.chunk = rt.CHUNK_TICKS
        self._history_chunk = max(1, len(db.history) // 2)
        self.rebase()

    def rebase(self) -> None:
        """(Re)start pacing at the current tick: tick n is released at
        wall0 + (n - n0) * period, with period = h / rtf (absolute deadlines: lateness
        never accumulates into drift)."""
        db, plan = self.db, self.engine.plan
        if self.sync is not None:
            self.sync["rt_period"] = 0  # the other workers stop pacing before wall0/n0 change
        if self.rtf > 0:
            period_ns = max(1, round(plan.base_step * 1e9 / self.rtf))
            # from the measured wake-up latency; --busy-wait: the whole period (never sleeps)
            spin_ns = period_ns if self.busy_wait else rt.spin_margin_ns(period_ns)
            self.pacing = (time.monotonic_ns() + 1_000_000, self.engine.tick, period_ns, self.stop_on_overrun,
                           spin_ns)
            # between two chunks this process runs Python at the workers' priority on their
            # CPU, tens of us (measured: 20 us median, 130 us at worst): at 10 kHz with
            # 50 ms chunks that delayed the tick after every boundary and whatever else was
            # due on that CPU then (benchmarks/RESULTS.md), so a worker process that feeds
            # nothing comes back 2 times a second, not 20; clients' writes and commands
            # still reach it at the next tick (the attention word ends a chunk early)
            wall = rt.CHUNK_WALL_WORKER_S if self.fed_elsewhere else rt.CHUNK_WALL_S
            self.chunk = max(1, round(wall * 1e9 / period_ns))
        else:
            period_ns = 0
            self.pacing = None
            self.chunk = rt.CHUNK_TICKS
        if not self.fed_elsewhere:  # serve() drains the history ring between chunks
            self.chunk = min(self.chunk, self._history_chunk)
        db.header["period_ns"] = period_ns
        db.header["rtf"] = self.rtf if self.rtf > 0 else 0.0
        db.header["realtime"] = 1 if self.rtf > 0 else 0

    def serve_queue(self) -> None:
        """Apply what clients queued, in order, at this tick boundary."""
        engine = self.engine
        for kind, sig, value in self.db.take_writes():
            if kind == L.WRITE:
                try:
                    engine.write(sig.name, value)
                except (KeyError, ValueError):  # checked by the client; refused here: logged
                    engine.log_control("refused", value, name=sig.name)
            elif kind == L.OVERRIDE:
                engine.override(sig.name, value)
            elif kind == L.RELEASE:
                engine.release(sig.name)
            elif kind in L.NOTE_KINDS:  # a client's note on an input (stale/fresh): logged, nothing changes
                engine.log_control(L.KIND_NAMES[kind], name=sig.name)
            elif kind == L.PAUSE:
                self.paused, self.budget = True, 0
                engine.log_control("pause")
            elif kind == L.RESUME:
                was = self.paused
                self.paused, self.budget = False, 0
                engine.log_control("resume")
                if was and self.pacing is not None:
                    self.rebase()
            elif kind == L.STEP:
                self.budget = int(value)
                if self.paused and self.pacing is not None:
                    self.rebase()
                self.paused = True  # after the budget, pause again
                engine.log_control("step", int(value))
            elif kind == L.STOP:
                engine.log_control("stop")
                engine.stop("stopped")
                return
            elif kind == L.RTF:
                self.rtf = float(value)
                engine.log_control("rtf", float(value))
                self.rebase()

    @property
    def holding(self) -> bool:
        return self.paused and self.budget == 0


def coordinate(engine: Engine, db, options, *, serve=None, sync=None) -> RunEnd:
    """Step ``engine`` (initialized, its loop publishing into ``db``) until the run ends:
    stop tick, an FMU asking to end, or a client's stop. ``serve()`` is called between
    chunks (in one process: feed the observers); ``sync`` is the multi-worker hand-off
    block (numpy view), whose pacing words the other workers read. Raises what
    ``Engine.advance`` raises (a failing FMU, a missed deadline with on_overrun='stop')."""
    ctl = _Control(engine, db, options, sync, fed_elsewhere=serve is None)
    attention = db.addr("attention")
    header = db.header
    header["run_state"] = L.RUNNING
    while engine.ended is None:
        if header["attention"]:
            ctl.serve_queue()
            if engine.ended is not None:
                break
        if ctl.holding:
            # writes made while paused take effect when the run goes on, at this boundary
            if header["run_state"] != L.PAUSED:
                header["run_state"] = L.PAUSED
                db.announce_state()  # a script stepping the held run sees the pause at once
            if serve is not None:
                serve()
            db.wait_attention(PAUSE_POLL_S)  # woken by the next command: no poll's delay per step
            continue
        header["run_state"] = L.RUNNING
        target = engine.tick + ctl.chunk
        if ctl.budget:
            target = min(target, engine.tick + ctl.budget)
        before = engine.tick
        engine.advance(target, attention, pacing=ctl.pacing)
        if ctl.budget:
            ctl.budget = max(0, ctl.budget - (engine.tick - before))
        if serve is not None:
            serve()
    if engine.last_tick_pending:
        engine.loop.finish(engine.tick)  # the last tick has no start phase: publish its snapshot
    return engine.ended


class Feeder:
    """Feeds observers from the RTDB history ring and event log, as far as rows are
    final: ``limit()`` gives the last tick whose row can no longer change (None: every
    published row). Collects every event it saw (``events``)."""

    def __init__(self, db, observers, *, limit=None, on_consumed=None):
        self.db, self.observers = db, list(observers)
        self.rows = [o for o in self.observers if o.wants_rows]
        self.limit, self.on_consumed = limit, on_consumed
        self.next_row = 0
        self.n_events = 0
        self.events: list = []

    def feed(self, final_tick: int | None = None) -> None:
        db = self.db
        head = int(db.live["history_head"])  # checked: the file may have been truncated under us
        if head > self.next_row and not self.rows:
            self.next_row = head  # nobody takes rows: nothing to copy (the hot path of a bare run)
            if self.on_consumed is not None:
                self.on_consumed(self.next_row)
        elif head > self.next_row:
            rows, _end, lost = db.history_since(self.next_row)
            if lost:  # the chunk size (one process) or hist_consumed (workers) prevents this: a bug if not
                raise SimulationError(f"the RTDB history ring overwrote {lost} row(s) the observers had not "
                                      "taken; the results would have a gap, so the run was stopped")
            ticks, f64, i64 = db.split_row(rows)
            limit = final_tick if final_tick is not None else (self.limit() if self.limit else None)
            take = len(ticks) if limit is None else int(np.searchsorted(ticks, limit, side="right"))
            if take:
                ticks = ticks[:take].copy()
                for o in self.rows:
                    if o.every <= 1:  # every row (the bench's feed): no mask to build
                        o.on_rows(ticks, f64[:take].copy(), i64[:take].copy())
                        continue
                    keep = ticks % o.every == 0
                    o.on_rows(ticks[keep], f64[:take][keep].copy(), i64[:take][keep].copy())
                self.next_row += take
                if self.on_consumed is not None:
                    self.on_consumed(self.next_row)
        head_ev = int(db.live["event_head"])
        if head_ev > self.n_events:
            fresh = db.events(since=self.n_events, until=head_ev)  # only the new entries decoded (a step per chunk logs one)
            self.n_events = head_ev
            self.events.extend(fresh)
            for o in self.observers:
                o.on_events(fresh)
