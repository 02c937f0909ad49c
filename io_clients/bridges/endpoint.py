"""What every endpoint kind shares: its counters (``EndpointStats``), the bounded input
queue (``InputQueue``, back-pressure: drop the oldest, counted) and the base class
(``Endpoint``) the UDP, CAN and zenoh endpoints derive from; the ``Bridge`` (runtime)
owns them."""
from __future__ import annotations

import collections
import logging
import threading
import time
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # annotations only
    from io_clients.bridges.mapping import Route

log = logging.getLogger("rtcosim.io")


class EndpointStats:
    """Counters of one endpoint (published into the RTDB by the bridge's status)."""

    def __init__(self, name: str, kind: str):
        self.name, self.kind = name, kind
        self.rx = self.tx = self.bad = self.dropped = self.refused = self.tx_dropped = self.stale = 0
        self.last_rx: float | None = None  # time.monotonic()
        self.last_tx: float | None = None
        self.last_bad: str = ""
        self.rate_ticks: list[int] = []
        self.info: dict = {}
        self.stale_now: set[str] = set()
        self._lock = threading.Lock()
        self._mark: tuple[float, int, int] | None = None  # (time, rx, tx) the measured rates start from
        self.rx_hz = self.tx_hz = 0.0

    def bad_packet(self, why: str) -> None:
        with self._lock:
            self.bad += 1
            self.last_bad = why
            n = self.bad
        if n <= 10 or n % 1000 == 0:  # logged, but a flood does not flood the log
            log.warning("io endpoint '%s': bad packet #%d: %s", self.name, n, why)

    def _measure(self, now: float) -> None:
        """Packets per second in and out, over the last second or more."""
        if self._mark is None:
            self._mark = (now, self.rx, self.tx)
            return
        t0, rx0, tx0 = self._mark
        if now - t0 >= 1.0:
            self.rx_hz, self.tx_hz = (self.rx - rx0) / (now - t0), (self.tx - tx0) / (now - t0)
            self._mark = (now, self.rx, self.tx)

    def as_dict(self, now: float, base_step: float) -> dict:
        self._measure(now)
        age = None if self.last_rx is None else round(now - self.last_rx, 6)
        return {"name": self.name, "type": self.kind, "rx": self.rx, "tx": self.tx, "bad": self.bad,
                "dropped": self.dropped, "refused": self.refused, "tx_dropped": self.tx_dropped,
                "stale_count": self.stale, "stale": sorted(self.stale_now), "last_rx_age": age,
                "last_tx_age": None if self.last_tx is None else round(now - self.last_tx, 6),
                "rx_hz": round(self.rx_hz, 3), "tx_hz": round(self.tx_hz, 3),
                "rates_hz": sorted({round(1.0 / (k * base_step), 6) for k in self.rate_ticks}),
                "last_bad": self.last_bad, **self.info}


class InputQueue:
    """Bounded queue of (route, value, stats) from the receivers to the RTDB; when full it
    drops the oldest entry and counts it on that entry's endpoint."""

    def __init__(self, capacity: int):
        self._q: collections.deque = collections.deque()
        self.capacity = capacity
        self._lock = threading.Lock()

    def put(self, route: Route, value, stats: EndpointStats) -> None:
        with self._lock:
            if len(self._q) >= self.capacity:
                _, _, old = self._q.popleft()
                old.dropped += 1
            self._q.append((route, value, stats))

    def take(self) -> list:
        with self._lock:
            items = list(self._q)
            self._q.clear()
            return items

    def __len__(self) -> int:
        return len(self._q)

    def wake(self) -> None:
        pass


class Endpoint:
    """Base of the endpoints. A subclass opens its transport in ``start``, calls
    ``self.deliver(route, raw)`` for every received value (from any thread), and sends
    in ``send(key, snap, routes)`` for each output group of ``groups()``."""

    kind = "?"

    def __init__(self, name: str, cfg, routes: list[Route], bridge):  # bridge: the runtime.Bridge that owns this endpoint
        self.name, self.cfg, self.bridge = name, cfg, bridge
        self.inputs = [r for r in routes if r.direction == "in"]
        self.outputs = [r for r in routes if r.direction == "out"]
        self.stats = EndpointStats(name, self.kind)
        self.stats.rate_ticks = sorted({r.rate for r in self.outputs})

    # -- to override ---------------------------------------------------------------------------------
    def start(self) -> None:
        pass

    def groups(self) -> list[tuple[object, int, list[Route]]]:
        """(key, rate in ticks, routes) of what is sent together; default: one per route."""
        return [(r.index, r.rate, [r]) for r in self.outputs]

    def send(self, key, snap, routes: list[Route]) -> None:
        raise NotImplementedError

    def close(self) -> None:
        pass

    # -- for subclasses --------------------------------------------------------------------------------
    def deliver(self, route: Route, raw) -> None:
        try:
            value = route.to_signal(raw)
        except (TypeError, ValueError, OverflowError) as exc:
            self.stats.bad_packet(f"{route.field}: value {raw!r} is not usable for {route.signal} ({exc})")
            return
        self.bridge.fresh(route)
        self.bridge.queue.put(route, value, self.stats)
        self.bridge.drain()

    def received(self) -> None:
        self.stats.rx += 1
        self.stats.last_rx = time.monotonic()

    def sent(self) -> None:
        self.stats.tx += 1
        self.stats.last_tx = time.monotonic()

    @staticmethod
    def value_of(route: Route, snap):
        if route.signal == "@tick":
            return snap.tick
        if route.signal == "@time":
            return snap.time
        return snap[route.signal]
