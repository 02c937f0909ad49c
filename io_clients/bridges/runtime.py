"""The bridge runtime: a client of a running system that moves values between the RTDB
and the bench's endpoints (UDP, CAN, zenoh), in threads of a client process.

Threads (all daemons, stopped by ``Bridge.close()``):

* the **ticker** follows the system's ticks (``db.tick``, never the wall clock, so it
  works in real time and as fast as possible): when ``db.tick`` moves it takes one
  snapshot (the newest published; while the snapshot has not moved past the last one
  sent, it looks again at each poll; in real time the snapshot of tick n is visible
  from about when ``db.tick`` reaches n+1)
  and sends each output group whose rate (in ticks) came due since its last send (a
  group whose slot passed while the ticker slept is sent once, with the newest tick,
  never replayed); it checks inputs for staleness and keeps the status in the RTDB fresh;
* each endpoint's **receivers** (a socket or bus thread, zenoh's callback) decode
  packets and queue the values; a bad packet is counted and logged, never raised;
* values go from the input queue into ``db.write`` (applied at the next tick boundary
  and logged as an event, so recorders record it) in the receiving thread right after
  queueing, or by the **writer** thread (a backstop every 10 ms) when another thread
  was writing at that moment.

Back-pressure, explicit on every queue: the input queue is bounded and drops its oldest
entry when full (counted per endpoint as ``dropped``); a write the RTDB refuses because
its own queue is full is counted as ``refused`` and dropped; a datagram or frame that
cannot be sent at once (socket buffer full) is dropped and counted as ``tx_dropped``.
Nothing blocks the tick loop: the bridge only reads snapshots and queues writes.

Stale inputs: a route with a ``stale`` policy that got no packet for ``timeout`` seconds
(wall clock, counted from the bridge's start) goes stale once (counted, logged, shown in
the status) and is noted in the RTDB's event log as a ``stale`` event of that signal
(``fresh`` when a packet comes again): ``hold`` keeps the last value, ``default`` writes ``value`` once, ``stop``
stops the run (``db.stop()``). The next packet makes it fresh again.
"""
from __future__ import annotations

import logging
import os
import threading
import time

from io_clients.bridges.config import Bench
from io_clients.bridges.endpoint import Endpoint, EndpointStats, InputQueue
from io_clients.bridges.mapping import Route, resolve
from rtdb.errors import RtdbError

__all__ = ["Bridge", "EndpointStats", "Endpoint", "InputQueue"]

log = logging.getLogger("rtcosim.io")


class Bridge:
    """The bridges of one mapping file attached to one running system (``db``, from
    ``rtdb.attach``). ``start()`` runs them in threads; ``wait()`` until the run ends;
    ``close()`` stops them (safe twice; also a context manager)."""

    def __init__(self, db, bench: Bench, *, zenoh_config: str | None = None, status: bool = True,
                 queue: int | None = None):
        from io_clients.bridges.backends import make_endpoint

        self.db, self.bench = db, bench
        self.catalog = db.catalog
        self.routes = resolve(bench, self.catalog)
        self.zenoh_config = zenoh_config
        cap = queue or max([getattr(ep, "queue", 256) for ep in bench.endpoints.values()] or [256])
        self.queue = InputQueue(cap)
        self._db_lock = threading.Lock()  # flock does not exclude threads of one process
        self._drain_lock = threading.Lock()
        self._stop = threading.Event()
        self._threads: list[threading.Thread] = []
        self._started = time.monotonic()
        self._last_rx: dict[int, float] = {}
        self._stale: set[int] = set()
        # what hosts this bridge, in its status: "rtcosim io" (stops cleanly on SIGTERM, so the
        # GUI's apply may stop it) or None (a library user's process: left alone)
        self.command: str | None = None
        self.ended: str | None = None  # why the bridge ended: 'stopped', 'failed', 'gone', 'closed'
        self.errors: list[str] = []
        self.endpoints = {}
        self._status = None
        try:
            for name, cfg in bench.endpoints.items():
                rs = [r for r in self.routes if r.endpoint == name]
                self.endpoints[name] = make_endpoint(name, cfg, rs, self)
            if status:
                from io_clients.bridges.status import RtdbStatus

                self._status = RtdbStatus(db)
        except BaseException:
            self.close()
            raise

    # -- life cycle ------------------------------------------------------------------------------------------
    def start(self) -> "Bridge":
        try:
            for ep in self.endpoints.values():
                ep.start()
        except BaseException:
            self.close()
            raise
        self._started = time.monotonic()
        for target, name in ((self._tick_loop, "io-ticker"), (self._write_loop, "io-writer")):
            t = threading.Thread(target=target, name=name, daemon=True)
            t.start()
            self._threads.append(t)
        return self

    def wait(self, timeout: float | None = None) -> str | None:
        """Wait until the run ends (or ``timeout``); returns why the bridge ended."""
        self._stop.wait(timeout)
        return self.ended

    def close(self) -> None:
        if self.ended is None:
            self.ended = "closed"
        self._stop.set()
        self.queue.wake()
        for t in self._threads:
            if t is not threading.current_thread():
                t.join(timeout=5)
        self._threads = []
        for ep in list(self.endpoints.values()):
            try:
                ep.close()
            except Exception as exc:  # collected, never dropped
                self.errors.append(f"endpoint '{ep.name}': closing failed ({exc})")
        if self._status is not None:
            try:
                self._status.remove()
            except Exception:  # the database may be gone with its run
                pass
            self._status = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    # -- inputs ------------------------------------------------------------------------------------------------
    def fresh(self, route: Route) -> None:
        self._last_rx[route.index] = time.monotonic()
        if route.index in self._stale:
            self._stale.discard(route.index)
            self.endpoints[route.endpoint].stats.stale_now.discard(route.signal)
            log.info("io: input '%s' from '%s' is fresh again", route.signal, route.endpoint)
            self._note(route, stale=False)

    def _note(self, route: Route, *, stale: bool) -> None:
        """A stale/fresh transition into the RTDB's event log (the engine logs it with its tick)."""
        try:
            with self._db_lock:
                self.db.report_stale(route.signal, stale)
        except RtdbError as exc:
            log.warning("io: the %s note of '%s' did not reach the RTDB: %s", "stale" if stale else "fresh",
                        route.signal, exc)

    def drain(self) -> None:
        """Write what the input queue holds. The receiving thread calls it right after
        queueing (no thread hop on the way to the RTDB); when another thread is already
        writing, it leaves the entries to that one (or to the writer thread's backstop)."""
        while len(self.queue) and self._drain_lock.acquire(blocking=False):
            try:
                for route, value, stats in self.queue.take():
                    self._write(route, value, stats)
            finally:
                self._drain_lock.release()

    def _write_loop(self) -> None:
        while not self._stop.wait(0.01):
            self.drain()

    def _write(self, route: Route, value, stats: EndpointStats) -> bool:
        try:
            with self._db_lock:
                self.db.write(route.signal, value)
            return True
        except RtdbError as exc:
            stats.refused += 1
            if stats.refused <= 10:
                log.warning("io endpoint '%s': write of %s refused: %s", stats.name, route.signal, exc)
            return False

    def _check_stale(self, now: float) -> None:
        for ep in self.endpoints.values():
            for r in ep.inputs:
                if r.stale is None or r.index in self._stale:
                    continue
                last = self._last_rx.get(r.index, self._started)
                if now - last <= r.stale.timeout:
                    continue
                self._stale.add(r.index)
                ep.stats.stale += 1
                ep.stats.stale_now.add(r.signal)
                log.warning("io: input '%s' from '%s' is stale (no packet for %.3g s): %s", r.signal, ep.name,
                            now - last, r.stale.policy)
                self._note(r, stale=True)
                if r.stale.policy == "default":
                    self._write(r, r.to_signal((r.stale.value - r.offset) / r.scale), ep.stats)
                elif r.stale.policy == "stop":
                    try:
                        with self._db_lock:
                            self.db.stop()
                    except RtdbError:
                        pass

    # -- outputs and supervision ---------------------------------------------------------------------------
    def _tick_loop(self) -> None:
        db = self.db
        groups = [(ep, key, rate, routes) for ep in self.endpoints.values() for key, rate, routes in ep.groups()]
        slots = [-1] * len(groups)
        h = self.catalog.base_step
        poll = max(0.0002, min(h / 4, 0.002))
        last_tick, last_db_tick, pending, next_status, next_check = -1, None, False, 0.0, 0.0
        try:
            state, next_state, rtf = db.state, 0.0, 0.0
            while not self._stop.is_set():
                if time.monotonic() >= next_state:  # the run's state and life, every 10 ms
                    state = db.state
                    if state in ("stopped", "failed") or not db.owner_alive:
                        self.ended = state if state in ("stopped", "failed") else "gone"
                        break
                    next_state = time.monotonic() + 0.01
                    rtf = db.rtf if db.realtime else 0.0
                tick = db.tick  # the last tick committed; the snapshots follow it (see the module docstring)
                if (tick != last_db_tick or pending) and groups and state in ("running", "paused"):
                    last_db_tick = tick
                    snap = db.snapshot()
                    pending = snap.tick <= last_tick  # no newer snapshot yet: look again at the next poll
                    if not pending:
                        last_tick = snap.tick
                        for i, (ep, key, rate, routes) in enumerate(groups):
                            slot = snap.tick // rate
                            if slot != slots[i]:
                                slots[i] = slot
                                try:
                                    ep.send(key, snap, routes)
                                except Exception as exc:  # an endpoint's failure never stops the others
                                    ep.stats.tx_dropped += 1
                                    if ep.stats.tx_dropped <= 10:
                                        log.warning("io endpoint '%s': send failed: %s", ep.name, exc)
                now = time.monotonic()
                if now >= next_check:
                    if state == "running":
                        self._check_stale(now)
                    next_check = now + 0.005
                if now >= next_status and self._status is not None:
                    self._status.write(self.status(now))
                    next_status = now + 0.2
                nap = poll
                if rtf > 0 and groups and last_db_tick is not None and not pending:
                    # paced: nothing to send before the next due slot's snapshot (visible about
                    # one tick after its tick): sleep most of the way there, at most 5 ms
                    due = min((slot + 1) * g[2] for slot, g in zip(slots, groups))
                    ahead = due + 1 - last_db_tick
                    if ahead > 2:
                        nap = min(0.005, max(poll, (ahead - 1.5) * h / rtf))
                time.sleep(nap)
        except RtdbError as exc:
            self.ended = "gone"
            self.errors.append(str(exc))
        finally:
            self._stop.set()
            self.queue.wake()

    def status(self, now: float | None = None) -> dict:
        now = time.monotonic() if now is None else now
        try:
            tick, state = self.db.tick, self.db.state
        except RtdbError:
            tick, state = None, "gone"
        return {"system": self.db.name, "mapping": self.bench.path, "pid": os.getpid(), "command": self.command,
                "tick": tick, "state": state, "queue": len(self.queue),
                "endpoints": [ep.stats.as_dict(now, self.catalog.base_step) for ep in self.endpoints.values()]}
