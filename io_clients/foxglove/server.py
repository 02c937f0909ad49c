"""The live Foxglove server: a running system, attached through its RTDB, served with the
foxglove-sdk WebSocket server so that Foxglove opens it exactly like one of its recordings.

    with LiveServer(rtdb.attach("vehicle"), LiveConfig(port=0, allow_writes=True)) as live:
        print(live.url)          # ws://127.0.0.1:PORT: Foxglove's "Open connection" > Foxglove WebSocket
        live.serve()             # until the run stops, its process is gone, or Ctrl-C

What it serves is what a recording holds (io_clients.recording): the channel ``/signals``
(message encoding ``cdr``, schema ``rtcosim/msg/Signals`` in ``ros2msg``, built by
``layout.build_groups``), one message per tick whose bytes are made by the recorder's own
``BlockEncoder`` (so a live message and the recorded message of the same tick are byte
for byte the same), with log time = simulation time in ns (``layout.TimeBase``); and
``/rtcosim/events`` (JSON, ``EVENT_SCHEMA``) for the logged writes, overrides and
run-control commands. Server time (capability ``time``) is the simulation time too.

Threads and back-pressure (a client never blocks the tick loop): the run is another
process; this server reads the database's history ring without a lock (``history_since``),
every ``poll`` seconds, in ``serve`` (the caller's thread). Drop policy, explicitly:
  * falling behind the ring (4,096 ticks) loses the overwritten ticks: counted
    (``ticks_lost``), reported on stderr and as a warning status to the clients;
  * each client has a queue of ``backlog`` messages in the SDK; when a slow client's
    queue is full the SDK drops its oldest data message (the control queue full
    disconnects it). ``serve`` never waits for a client;
  * with no client subscribed to a channel nothing is encoded for it.

Writes (opt-in: ``allow_writes``): a client publishes JSON on ``/rtcosim/set``,
``{"name": SIGNAL, "value": V}`` or ``{"values": {SIGNAL: V, ...}}``; and Foxglove's
parameters are the system's writable signals (inputs nothing drives, system inputs,
tunable parameters), named by signal name, set with setParameters. Both go to
``Database.write``, with the checks of ``rtcosim set`` (a signal that does not exist, a
String, a driven input, an output, a fixed parameter, an overridden signal, a value of the
wrong type: refused), all values of one message checked before any is written. Every
refusal is a one-line error status to the clients (and a line on stderr); a bad message
never ends the server or touches the run. Without ``allow_writes`` every write is refused
the same way, naming ``--allow-writes``.

Address: loopback (127.0.0.1) by default; another address only when given (the protocol
has no authentication: anyone who reaches the port sees every signal, and with
``allow_writes`` sets them).
"""
from __future__ import annotations

import ipaddress
import json
import math
import os
import sys
import threading
import time
from dataclasses import dataclass

import numpy as np

from io_clients.foxglove.errors import FoxgloveError
from io_clients.recording.layout import EVENTS_TOPIC, RECORD_HEAD, BlockEncoder, TimeBase, build_groups
from io_clients.recording.recorder import EVENT_SCHEMA, event_payload, select_recorded
from io_clients.recording.errors import RecordingError
from rtdb import layout as L
from rtdb.codec import parse
from rtdb.errors import RtdbError

__all__ = ["LiveConfig", "LiveServer", "SET_TOPIC", "SUBPROTOCOL", "is_loopback"]

SET_TOPIC = "/rtcosim/set"
SUBPROTOCOL = "foxglove.sdk.v1"  # what foxglove-sdk 0.30 speaks (the successor of foxglove.websocket.v1)
MAX_ROWS = 2048  # rows per read of the ring (one poll reads everything waiting, in batches of this)
_WRITE_HELP = f'publish JSON {{"name": SIGNAL, "value": V}} or {{"values": {{SIGNAL: V, ...}}}} on {SET_TOPIC}'


def is_loopback(host: str) -> bool:
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


@dataclass(frozen=True)
class LiveConfig:
    """How to serve: address, writes, which signals (globs, default all published), every
    K-th tick, the SDK's per-client queue (messages) and the ring's poll period (s)."""

    host: str = "127.0.0.1"
    port: int = 8765
    allow_writes: bool = False
    signals: tuple[str, ...] = ()
    every: int = 1
    backlog: int = 1024
    poll: float = 0.02


class _Listener:
    """The SDK's callbacks (called on its own threads): subscriptions, client publishes,
    parameters. Every callback catches everything: a bad message is a status, never a crash."""

    def __init__(self, live: "LiveServer"):
        self.live = live

    def on_subscribe(self, client, channel) -> None:
        self.live._subscribed(channel.id, +1)

    def on_unsubscribe(self, client, channel) -> None:
        self.live._subscribed(channel.id, -1)

    def on_client_advertise(self, client, channel) -> None:
        self.live._guard(self.live._client_advertise, client.id, channel)

    def on_client_unadvertise(self, client, client_channel_id) -> None:
        self.live._client_channels.pop((client.id, client_channel_id), None)

    def on_message_data(self, client, client_channel_id, data) -> None:
        self.live._guard(self.live._client_message, client.id, client_channel_id, data)

    def on_get_parameters(self, client, param_names, request_id=None):
        return self.live._guard(self.live._get_parameters, list(param_names)) or []

    def on_set_parameters(self, client, parameters, request_id=None):
        return self.live._guard(self.live._set_parameters, list(parameters)) or []

    def on_parameters_subscribe(self, param_names) -> None:
        with self.live._lock:
            self.live._param_subs.update(param_names)

    def on_parameters_unsubscribe(self, param_names) -> None:
        with self.live._lock:
            self.live._param_subs.difference_update(param_names)

    def on_connection_graph_subscribe(self) -> None:
        return None

    def on_connection_graph_unsubscribe(self) -> None:
        return None

    def on_playback_control_request(self, request):
        return None


class LiveServer:
    """Serves one attached database (``db``, an ``rtdb.Database``; the caller keeps owning
    it and closes it after this). Call order: construct (starts the WebSocket server and
    advertises the channels), ``serve()`` or ``pump()`` repeatedly, ``close()`` (safe twice;
    also the context manager's exit)."""

    def __init__(self, db, config: LiveConfig = LiveConfig(), *, report=None):
        try:
            import foxglove
            from foxglove import Context, Schema
            from foxglove.websocket import Capability
        except ImportError as exc:
            raise FoxgloveError(f"rtcosim foxglove needs foxglove-sdk ({exc}): pip install -e . (it is a "
                                "dependency)") from None
        self._fg = foxglove
        self.db = db
        self.config = config
        self.report = report or (lambda text: print(text, file=sys.stderr))
        catalog = db.catalog
        try:
            sigs = select_recorded(catalog, list(config.signals) or None)
        except RecordingError as exc:
            raise FoxgloveError(str(exc)) from None
        self.group = build_groups(sigs, group_by="system", system=catalog.system)[0]
        self.encoder = BlockEncoder([self.group])
        self.timebase = TimeBase(catalog.start_time, catalog.base_step)
        self.every = max(1, int(config.every))
        self.ticks_sent = 0
        self.ticks_lost = 0
        self.writes = 0
        self.refusals = 0
        self._lock = threading.Lock()
        self._subs: dict[int, int] = {}
        self._param_subs: set[str] = set()
        self._client_channels: dict = {}
        self._closed = False
        self._server = None
        self.context = Context()  # this server's own: channels of other servers in the process stay apart
        schema = Schema(name=self.group.schema_name, encoding="ros2msg",
                        data=self.group.schema_text(catalog.system).encode())
        self.signals_channel = foxglove.Channel(self.group.topic, schema=schema, message_encoding="cdr",
                                                context=self.context)
        self.events_channel = foxglove.Channel(EVENTS_TOPIC, schema=EVENT_SCHEMA, context=self.context)
        caps = [Capability.Time, Capability.Parameters, Capability.ClientPublish]
        try:
            self._server = foxglove.start_server(
                name=f"rtcosim {catalog.system}", host=config.host, port=config.port, capabilities=caps,
                server_listener=_Listener(self), supported_encodings=["json"], context=self.context,
                message_backlog_size=max(1, int(config.backlog)))
        except Exception as exc:  # the SDK raises its own RuntimeError/ValueError for a bad address or a taken port
            self.close()
            why = str(exc).strip() or type(exc).__name__
            raise FoxgloveError(f"cannot serve on {config.host}:{config.port} ({why}); give another --port "
                                "(0: any free one) or --host") from None
        self.port = self._server.port
        host = f"[{config.host}]" if ":" in config.host else config.host
        self.url = f"ws://{host}:{self.port}"
        self._next_row = int(db.header["history_head"])  # live: from now on
        self._event_head = int(db.header["event_head"])
        self._last_params = 0.0

    # ---- feeding the channels ------------------------------------------------------------------------
    def _subscribed(self, channel_id: int, delta: int) -> None:
        with self._lock:
            self._subs[channel_id] = max(0, self._subs.get(channel_id, 0) + delta)

    def _wanted(self, channel) -> bool:
        return self._subs.get(channel.id(), 0) > 0

    def pump(self) -> str | None:
        """Send what the run published since the last call; returns why the run ended (its
        state, or that its process or database is gone) or None while it goes on."""
        db = self.db
        state = int(db.header["run_state"])
        while True:
            rows, self._next_row, gone = db.history_since(self._next_row, max_rows=MAX_ROWS)
            if gone:
                self.ticks_lost += gone
                self._status(f"the live feed fell behind the run: {gone} ticks not sent ({self.ticks_lost} in all)",
                             level="Warning")
            if len(rows):
                self._send_rows(rows)
            if len(rows) < MAX_ROWS:
                break
        self._send_events()
        now = time.monotonic()
        if now - self._last_params > 0.25:
            self._last_params = now
            self._publish_subscribed_parameters()
        if state in (L.STOPPED, L.FAILED) and self._next_row >= int(db.header["history_head"]):
            return L.STATE_NAMES[state]
        if not db.owner_alive:
            return "the run's process is gone"
        if not os.path.exists(db.path):
            return "the database was removed"
        return None

    def _send_rows(self, rows) -> None:
        ticks, f, i = self.db.split_row(rows)
        if self.every > 1:
            keep = ticks % self.every == 0
            ticks, f, i = ticks[keep], f[keep], i[keep]
        if not len(ticks):
            return
        log = self.timebase.log_time(ticks)
        if self._wanted(self.signals_channel):
            pub = np.full(len(ticks), time.time_ns(), dtype=np.uint64)
            S = self.encoder.block
            records = self.encoder.encode(ticks, f, i, log, pub).reshape(len(ticks), S)
            payloads = records[:, RECORD_HEAD:self.group.record_len]  # the recorder's message bytes, as they are
            channel = self.signals_channel
            for k, t in enumerate(log.tolist()):
                channel.log(payloads[k].tobytes(), log_time=t)
            self.ticks_sent += len(ticks)
        self._server.broadcast_time(int(log[-1]))

    def _send_events(self) -> None:
        head = int(self.db.header["event_head"])
        if head == self._event_head:
            return
        n_new = head - self._event_head
        self._event_head = head
        if not self._wanted(self.events_channel):
            return
        events = self.db.events()
        for ev in (events[-n_new:] if n_new <= len(events) else events):
            self.events_channel.log(event_payload(self.timebase, ev.tick, ev.kind, ev.name, ev.value),
                                    log_time=self.timebase.log_time_one(int(ev.tick)))

    def serve(self, *, until=None) -> str:
        """Pump every ``poll`` seconds until the run ends (returns why), ``until()`` is true
        (returns "stopped") or Ctrl-C (returns "interrupted")."""
        try:
            while True:
                reason = self.pump()
                if reason is not None:
                    self._status(f"system '{self.db.name}' ended ({reason}); the live server stops", level="Info")
                    time.sleep(0.2)  # the status goes out before the server closes its connections
                    return reason
                if until is not None and until():
                    return "stopped"
                time.sleep(self.config.poll)
        except KeyboardInterrupt:
            return "interrupted"

    # ---- writes ---------------------------------------------------------------------------------------------
    def _guard(self, fn, *args):
        try:
            return fn(*args)
        except Exception as exc:  # a callback must not raise into the SDK: say what happened, go on
            self._refuse(f"{type(exc).__name__}: {exc}" if not isinstance(exc, RtdbError) else str(exc))
            return None

    def _refuse(self, problem: str) -> None:
        self.refusals += 1
        self._status(problem, level="Error")

    def _status(self, message: str, *, level: str) -> None:
        text = f"rtcosim: {message}"
        self.report(f"rtcosim foxglove: {message}")
        if self._server is not None and not self._closed:
            self._server.publish_status(text, getattr(self._fg.StatusLevel, level))

    def _writes_off(self) -> bool:
        if self.config.allow_writes:
            return False
        self._refuse("writes are off: start `rtcosim foxglove` with --allow-writes to set signals from Foxglove")
        return True

    def _client_advertise(self, client_id: int, channel) -> None:
        if self._writes_off():
            return
        if channel.topic != SET_TOPIC:
            self._refuse(f"client topic '{channel.topic}' is not served: {_WRITE_HELP}")
            return
        if channel.encoding != "json":
            self._refuse(f"client topic '{channel.topic}' has encoding '{channel.encoding}': {_WRITE_HELP}")
            return
        self._client_channels[(client_id, channel.id)] = channel.topic

    def _client_message(self, client_id: int, channel_id: int, data: bytes) -> None:
        if self._writes_off():
            return
        if (client_id, channel_id) not in self._client_channels:
            self._refuse(f"a message on a client channel that was refused: {_WRITE_HELP}")
            return
        try:
            message = json.loads(bytes(data).decode("utf-8"))
        except (ValueError, UnicodeDecodeError):
            self._refuse(f"{SET_TOPIC}: the message is not JSON: {_WRITE_HELP}")
            return
        if isinstance(message, dict) and "name" in message:
            if "value" not in message:
                self._refuse(f"{SET_TOPIC}: '{message['name']}' has no \"value\": {_WRITE_HELP}")
                return
            pairs = [(message["name"], message["value"])]
        elif isinstance(message, dict) and isinstance(message.get("values"), dict):
            pairs = list(message["values"].items())
        else:
            self._refuse(f"{SET_TOPIC}: {_short(message)} is not a write: {_WRITE_HELP}")
            return
        self._write_all(pairs, where=SET_TOPIC)

    def _check(self, name, value) -> str | None:
        """Why writing ``value`` to ``name`` is refused (None: it would be written); the checks of
        ``Database.write`` (``rtcosim set``), made before any value of a message is written."""
        catalog = self.db.catalog
        if not isinstance(name, str) or not catalog.has(name):
            return f"system '{catalog.system}' has no signal {name!r}; `rtcosim signals` lists them"
        sig = catalog.signal(name)
        if not sig.published:
            return f"'{name}' is a {sig.type} signal; String values are not published in the database"
        reason = sig.write_refusal()
        if reason:
            return f"cannot set {reason}"
        if isinstance(value, (dict, list)) or value is None:
            return f"{name}: {_short(value)} is not a {sig.type} value"
        try:
            parse(sig, value)
        except RtdbError as exc:
            return str(exc)
        return None

    def _write_all(self, pairs, *, where: str) -> bool:
        problems = [p for p in (self._check(n, v) for n, v in pairs) if p]
        if problems:  # all problems at once, nothing written
            self._refuse(f"{where}: nothing written: " + "; ".join(problems))
            return False
        for name, value in pairs:
            try:
                self.db.write(name, value)
            except RtdbError as exc:  # an override taken meanwhile, a full queue, a stopped run
                self._refuse(f"{where}: {exc}")
                return False
            self.writes += 1
        return True

    # ---- parameters ----------------------------------------------------------------------------------------
    def _writable(self):
        return [s for s in self.db.catalog.published if s.write_refusal() is None]

    def _parameter(self, sig, value):
        fg = self._fg
        if sig.store == 0:
            return fg.Parameter(sig.name, value=float(value), type=fg.ParameterType.Float64)
        if sig.type == "String":  # text signals are published too (fixed 255-byte slots)
            return fg.Parameter(sig.name, value=str(value))
        return fg.Parameter(sig.name, value=bool(value) if sig.type == "Boolean" else int(value))

    def _get_parameters(self, names: list[str]):
        catalog = self.db.catalog
        snap = self.db.snapshot()
        if not names:
            chosen = self._writable()
        else:
            unknown = [n for n in names if not catalog.has(n) or not catalog.signal(n).published]
            if unknown:
                self._status("no published signal " + ", ".join(map(repr, unknown)) + "; `rtcosim signals` lists "
                             "them", level="Warning")
            chosen = [catalog.signal(n) for n in names if n not in unknown]
        return [self._parameter(s, snap[s.name]) for s in chosen]

    def _set_parameters(self, parameters):
        catalog = self.db.catalog
        pairs = [(p.name, p.get_value()) for p in parameters]
        written = not self._writes_off() and self._write_all(pairs, where="setParameters")
        # what the clients see: the values the run will have (the written ones), else the current ones
        snap = self.db.snapshot()
        out = []
        for name, value in pairs:
            if catalog.has(name) and catalog.signal(name).published:
                sig = catalog.signal(name)
                shown = snap[name]
                if written:
                    shown = parse(sig, value)
                out.append(self._parameter(sig, shown))
        return out

    def _publish_subscribed_parameters(self) -> None:
        with self._lock:
            names = sorted(self._param_subs)
        catalog = self.db.catalog
        names = [n for n in names if catalog.has(n) and catalog.signal(n).published]
        if names:
            snap = self.db.snapshot()
            self._server.publish_parameter_values([self._parameter(catalog.signal(n), snap[n]) for n in names])

    # ---- end -------------------------------------------------------------------------------------------------
    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        if self._server is not None:
            self._server.stop()
        for channel in (getattr(self, "signals_channel", None), getattr(self, "events_channel", None)):
            if channel is not None:
                channel.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def _short(value) -> str:
    text = json.dumps(value) if not isinstance(value, float) or math.isfinite(value) else repr(value)
    return text if len(text) <= 60 else text[:57] + "..."
