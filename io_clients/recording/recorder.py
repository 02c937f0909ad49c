"""Recording a run into an MCAP file: :class:`McapRecorder` (an observer of ``run_plan``)
and :class:`RecordingWriter`, the part it shares with the recorder that attaches to a
running system from another process (``io_clients.recording.attach``). Everything a
recording says about the run comes from the run's database: ``db.catalog`` (signals,
time base, components with their FMU provenance, the system file and its hash) and
``db.snapshot()`` (the parameter values).

Threads: the run calls ``on_rows`` between chunks of ticks, never inside the tick loop.
``on_rows`` only encodes the rows into CDR messages (a few numpy operations for a
whole block of ticks, a few microseconds per tick for 1,000 signals, see layout.py)
and appends them to the chunk being filled. A full chunk (``chunk_size`` bytes, or
older than ``flush_interval`` seconds) goes to a writer thread that hands each message
to the ``mcap`` library's Writer (``add_message``, the CDR bytes as they are) and ends
the chunk (``Writer.flush``: the library compresses it and writes it with its message
indexes); the compressors and file writes release the GIL, so most of this runs on
the other core while the tick loop (compiled, called without the GIL) goes on. The
queue to that thread is bounded: if the disk cannot keep up, ``on_rows`` waits (the
run's row buffer then fills and the loop pauses: ticks are never dropped).

Crash safety: the file is written in place from the start (header, metadata,
attachment, then chunk after chunk; the library puts schemas and channels in the first
chunk), each of the Writer's writes with one ``os.write`` (mcapfile.RecordFile), so after
a ``kill -9`` it reads up to its last written chunk (at most ``flush_interval`` seconds
of data lost); ``rtcosim rec recover`` rewrites it with summary and footer.
"""
from __future__ import annotations

import datetime
import json
import math
import os
import platform
import queue
import socket
import sys
import threading
import time

import numpy as np

from io_clients.recording.errors import RecordingError
from io_clients.recording.layout import (EVENTS_TOPIC, RECORD_HEAD, BlockEncoder, SigInfo, TimeBase, build_groups,
                                        recordable)
from io_clients.recording.mcapfile import RecordFile, recover, writer_compression
from rtdb.errors import RtcosimError

__all__ = ["McapRecorder", "RecordingWriter", "open_recorder", "FORMAT", "rtcosim_version", "EVENT_SCHEMA",
           "catalog_metadata", "select_recorded", "event_payload"]

FORMAT = "rtcosim-recording/1"
ROWS_PER_ENCODE = 64  # rows encoded per numpy pass (keeps the working set in cache)
EVENT_SCHEMA = {
    "title": "rtcosim.Event", "type": "object",
    "description": "A client write, override, release or refused write of a signal, a client's note on an input "
                   "(stale, fresh), or a run-control command (pause, resume, step, stop, rtf: no name), applied at "
                   "a tick boundary; or a missed deadline of a real-time run (miss: the tick reached late, value "
                   "its turnaround in ns; misses: how many more in that chunk, not itemised)",
    "properties": {"tick": {"type": "integer"}, "time": {"type": "number"},
                   "kind": {"type": "string", "enum": ["write", "override", "release", "refused", "stale", "fresh",
                                                       "pause", "resume", "step", "stop", "rtf", "miss", "misses"]},
                   "name": {"type": ["string", "null"]},
                   "value": {"type": ["number", "integer", "boolean", "null", "string"]}},
}


def check_recording_target(path: str) -> None:
    """The recording is written progressively (what a crash leaves is recoverable), not through a
    temp file: the target checks of every output (orchestrator.outputs) are made up front."""
    from orchestrator.api import OutputError, check_target

    try:
        check_target(path, "recording")
    except OutputError as exc:
        raise RecordingError(str(exc)) from None


def rtcosim_version() -> str:
    try:
        from importlib.metadata import version

        return version("rtcosim")
    except Exception:
        return "unknown"


def _jsonable(v):
    if isinstance(v, float) and not math.isfinite(v):
        return repr(v)
    if isinstance(v, (bytes, bytearray)):
        return bytes(v).hex()
    if isinstance(v, (np.integer,)):
        return int(v)
    if isinstance(v, (np.floating,)):
        return _jsonable(float(v))
    return v


def meta_strings(meta: dict) -> dict:
    """MCAP metadata is string -> string: strings stay as they are, everything else is
    JSON, and the key ``json`` lists the keys whose values are JSON."""
    out = {k: (v if isinstance(v, str) else json.dumps(v, default=_jsonable)) for k, v in meta.items()}
    out["json"] = json.dumps(sorted(k for k, v in meta.items() if not isinstance(v, str)))
    return out


def meta_values(raw: dict) -> dict:
    """The inverse of meta_strings."""
    try:
        keys = set(json.loads(raw.get("json", "[]")))
    except ValueError:
        keys = set()
    out = {}
    for k, v in raw.items():
        if k == "json":
            continue
        if k in keys:
            try:
                v = json.loads(v)
            except ValueError:
                pass
        out[k] = v
    return out


def _iso(ns: int) -> str:
    return datetime.datetime.fromtimestamp(ns / 1e9, datetime.timezone.utc).isoformat(timespec="microseconds")


def host_metadata() -> dict:
    return {"host": socket.gethostname(), "platform": platform.platform(), "python": sys.version.split()[0],
            "pid": str(os.getpid()), "rtcosim_version": rtcosim_version()}


def system_attachment(path: str | None):
    """(name, media type, bytes) of the system description file, or None."""
    if not path or not os.path.isfile(path):
        return None
    low = path.lower()
    media = "application/zip" if low.endswith(".ssp") else "application/xml" if low.endswith((".ssd", ".xml")) \
        else "application/octet-stream"
    with open(path, "rb") as fh:
        return os.path.basename(path), media, fh.read()


def event_payload(timebase: TimeBase, tick: int, kind: str, name, value) -> bytes:
    """The JSON message of one event on ``EVENTS_TOPIC`` (schema ``EVENT_SCHEMA``), as recorded and as
    served live (io_clients.foxglove)."""
    return json.dumps({"tick": int(tick), "time": timebase.time_of(tick), "kind": kind, "name": name,
                       "value": _jsonable(value)}).encode()


class _Job:
    """What the writer thread gets: ``items`` in order, each (rows: encoded block, ticks,
    log times, publish times) or (None: event, log time, publish time, payload)."""

    __slots__ = ("items",)

    def __init__(self, items):
        self.items = items


class RecordingWriter:
    """The file side of a recording: signal table, channels, chunks, metadata, written
    with the ``mcap`` library's Writer (``mcap.writer.Writer``) in a thread of its own.

    ``signals``: SigInfo without topic/field (those are assigned here); ``slot`` is the
    column in the rows that ``add_rows`` gets. ``metadata``: string -> JSON-able value.
    ``compression``: the library's chunk compression ('zstd' (default), 'lz4', 'none').
    """

    def __init__(self, path: str, signals: list[SigInfo], *, system: str, t0: float, h: float, every: int = 1,
                 metadata: dict | None = None, attachment=None, compression: str = "zstd",
                 chunk_size: int = 1 << 20, flush_interval: float = 1.0, group_by: str = "system",
                 queue_chunks: int = 32):
        if not signals:
            raise RecordingError(f"{path}: no signal to record (no float, integer or Boolean signal selected)")
        from mcap.writer import Writer

        self.path = path
        self.timebase = TimeBase(t0, h)
        self.every = max(1, int(every))
        self.groups = build_groups(signals, group_by=group_by, system=system)
        # the table in the catalog's order (the messages order fields by size, see layout)
        order = {s.name: i for i, s in enumerate(signals)}
        self.signals = sorted((s for g in self.groups for s in g.signals), key=lambda s: order[s.name])
        kind = writer_compression(compression)
        check_recording_target(path)  # a regular file (or a link to one, written through) or nothing: never a device
        try:
            self.file = RecordFile(path)
        except OSError as exc:
            raise RecordingError(f"{path}: cannot create the recording ({exc.strerror})") from None
        self.chunk_size = int(chunk_size)
        self.flush_interval = float(flush_interval)
        # the library cuts a chunk only past twice our size: our flushes (size or age) set the boundaries
        self.mcap = Writer(self.file, chunk_size=2 * self.chunk_size, compression=kind)
        self.rows = 0
        self.n_events = 0
        self.n_chunks = 0
        self.bytes_uncompressed = 0
        self.encode_seconds = 0.0  # time spent in add_rows (the caller's thread)
        self.thread_seconds = 0.0  # CPU time of the writer thread (the library: records, chunks, compression, writes)
        self.first_tick: int | None = None
        self.last_tick: int | None = None
        self._pub_last = 0
        self._start_ns = time.time_ns()
        self._failed_write = False
        try:
            self._write_head(system, metadata or {}, attachment, group_by, compression)
        except OSError as exc:
            self.file.close()
            raise RecordingError(f"{path}: cannot write the recording ({exc.strerror})") from None
        self.encoder = BlockEncoder(self.groups)
        self._reset_chunk()
        self._error: BaseException | None = None
        self._dead: BaseException | None = None
        self._queue: queue.Queue = queue.Queue(maxsize=max(1, queue_chunks))
        self._thread = threading.Thread(target=self._writer_loop, name="rtcosim-recorder", daemon=True)
        self._thread.start()
        self._closed = False

    # -- head -----------------------------------------------------------------------------------------
    def _write_head(self, system, metadata, attachment, group_by, compression):
        w = self.mcap
        w.start(profile="", library=f"rtcosim {rtcosim_version()}")
        for g in self.groups:
            sid = w.register_schema(g.schema_name, "ros2msg", g.schema_text(system).encode())
            g.channel_id = w.register_channel(g.topic, "cdr", sid, {})
        esid = w.register_schema("rtcosim.Event", "jsonschema", json.dumps(EVENT_SCHEMA).encode())
        self.events_channel = w.register_channel(EVENTS_TOPIC, "json", esid, {})
        index = {s.name: k for k, s in enumerate(self.signals)}
        meta = {"format": FORMAT, **host_metadata(), "system": system,
                "start_time": _iso(self._start_ns), "start_time_ns": self._start_ns,
                "base_step": self.timebase.h, "start_time_sim": self.timebase.t0, "every": self.every,
                "time_base": self.timebase.to_json(), "group_by": group_by, "compression": compression,
                "events_topic": EVENTS_TOPIC,
                "signals": SigInfo.table(self.signals),
                "channels": [{"topic": g.topic, "schema": g.schema_name, "channel_id": g.channel_id,
                              "sections": [[fld, typ, [index[s.name] for s in sigs]] for fld, typ, sigs in g.sections]}
                             for g in self.groups]}
        for k, v in metadata.items():
            meta.setdefault(k, v)
        w.add_metadata("rtcosim", meta_strings(meta))
        if attachment is not None:
            name, media, data = attachment
            w.add_attachment(create_time=self._start_ns, log_time=self.timebase.log_time_one(0), name=name,
                             media_type=media, data=data)

    # -- data --------------------------------------------------------------------------------------------
    def _reset_chunk(self):
        self._items = []
        self._size = 0
        self._chunk_t = time.monotonic()

    def _check(self) -> bool:
        """Raise once when the writer thread failed (that stops the run with a one-line
        error); False from then on (rows are dropped quietly, the file is closed at the end)."""
        if self._dead is not None:
            return False
        if self._error is not None:
            self._dead = self._error
            raise RecordingError(f"{self.path}: writing the recording failed: {self._error}") from None
        return True

    def add_rows(self, ticks, f64, i64, *, period_ns: int = 0) -> None:
        """Rows of the run's stores (``ticks`` (n,), ``f64`` (n, >= n_f64), ``i64`` (n, >= n_i64))."""
        if not self._check():
            return
        t_enter = time.perf_counter()
        n = len(ticks)
        if not n:
            self.maybe_flush()
            return
        ticks = np.asarray(ticks, dtype=np.int64)
        now = time.time_ns()
        if period_ns > 0:  # real time: tick k completed about (last - k) periods ago
            pub = now - (int(ticks[-1]) - ticks) * period_ns
        else:
            pub = np.full(n, now, dtype=np.int64)
        pub = np.maximum(pub, self._pub_last).astype(np.uint64)
        self._pub_last = int(pub[-1])
        log = self.timebase.log_time(ticks)
        S = self.encoder.block
        for a in range(0, n, ROWS_PER_ENCODE):
            b = min(n, a + ROWS_PER_ENCODE)
            rec = self.encoder.encode(ticks[a:b], f64[a:b], i64[a:b], log[a:b], pub[a:b])
            self._items.append((rec, ticks[a:b], log[a:b], pub[a:b]))
            self._size += (b - a) * S
            if self._size >= self.chunk_size:
                self.flush()
        if self.first_tick is None:
            self.first_tick = int(ticks[0])
        self.last_tick = int(ticks[-1])
        self.rows += n
        self.maybe_flush()
        self.encode_seconds += time.perf_counter() - t_enter

    def add_events(self, events) -> None:
        """Events (``rtdb.Event``: tick, name, value, kind) or (tick, kind, name, value) tuples."""
        if not self._check():
            return
        now = time.time_ns()
        for ev in events:
            tick, kind, name, value = (ev.tick, ev.kind, ev.name, ev.value) if hasattr(ev, "tick") else ev
            payload = event_payload(self.timebase, tick, kind, name, value)
            self._items.append((None, self.timebase.log_time_one(int(tick)), now, payload))
            self._size += 31 + len(payload)
            self.n_events += 1
        self.maybe_flush()

    def maybe_flush(self) -> None:
        if self._items and (self._size >= self.chunk_size or time.monotonic() - self._chunk_t >= self.flush_interval):
            self.flush()

    def flush(self) -> None:
        """Hand the chunk being filled to the writer thread."""
        if not self._items:
            return
        job = _Job(self._items)
        self._reset_chunk()
        while True:
            if not self._check():
                return
            if not self._thread.is_alive():
                raise RecordingError(f"{self.path}: the recording's writer thread has stopped")
            try:
                self._queue.put(job, timeout=0.1)
                return
            except queue.Full:
                continue

    def _writer_loop(self):
        """The writer thread: one ``add_message`` per message, then the chunk is finished
        (the library compresses it and writes it with its message indexes)."""
        w = self.mcap
        S = self.encoder.block
        spans = [(g.channel_id, r + RECORD_HEAD, r + g.record_len) for g, r in zip(self.groups, self.encoder.rec_off)]
        ev_channel = self.events_channel
        ev_seq = 0
        while True:
            job = self._queue.get()
            if job is None:
                return
            t = time.thread_time()
            try:
                for item in job.items:
                    if item[0] is None:  # an event
                        _, log, pub, payload = item
                        w.add_message(ev_channel, log, payload, pub, ev_seq & 0xFFFFFFFF)
                        ev_seq += 1
                        self.bytes_uncompressed += 31 + len(payload)
                        continue
                    rec, ticks, logs, pubs = item
                    view = memoryview(rec)
                    for k, (tick, log, pub) in enumerate(zip(ticks.tolist(), logs.tolist(), pubs.tolist())):
                        base = k * S
                        seq = tick & 0xFFFFFFFF
                        for cid, a, b in spans:
                            w.add_message(cid, log, view[base + a:base + b], pub, seq)
                    self.bytes_uncompressed += len(view)
                w.flush()  # one chunk per job
                self.n_chunks += 1
            except BaseException as exc:  # noqa: BLE001 - reported to the run's thread
                self._failed_write = True
                self._error = exc if not isinstance(exc, OSError) else OSError(exc.strerror or str(exc))
                return
            finally:
                self.thread_seconds += time.thread_time() - t

    # -- end ------------------------------------------------------------------------------------------------
    def close(self, end: dict | None = None) -> None:
        """Write what is pending, the end metadata, the summary and the footer. Idempotent.
        After a failed write (full disk) the library's Writer cannot go on: the file is
        then rewritten whole from what reached it, as ``rtcosim rec recover`` does, if
        the disk takes it (else it stays readable up to its last complete chunk)."""
        if self._closed:
            return
        self._closed = True
        err = None
        try:
            self.flush()
        except RecordingError as exc:
            err = exc
        if self._thread.is_alive():
            self._queue.put(None)
        self._thread.join()
        failure = self._error or self._dead
        if failure is not None and err is None:
            err = RecordingError(f"{self.path}: writing the recording failed: {failure}")
        now = time.time_ns()
        info = {"end_time": _iso(now), "end_time_ns": now, "rows": self.rows, "events": self.n_events,
                "first_tick": self.first_tick, "last_tick": self.last_tick, "chunks": self.n_chunks,
                "bytes_uncompressed": self.bytes_uncompressed, **(end or {})}
        if self._failed_write:
            self.file.close()
            try:
                recover(self.path, extra_metadata=[("rtcosim.end", meta_strings(info))])
            except (OSError, RecordingError):
                pass
        else:
            try:
                self.mcap.add_metadata("rtcosim.end", meta_strings(info))
                self.mcap.finish()
            except OSError as exc:
                err = err or RecordingError(f"{self.path}: closing the recording failed ({exc.strerror})")
            finally:
                self.file.close()
        if err is not None:
            raise err

    def abandon(self) -> None:
        """Close the file as it is, like a crash would (tests; never needed otherwise)."""
        self._closed = True
        self._queue.put(None)
        self._thread.join()
        self.file.close()


# ---- the observer ---------------------------------------------------------------------------------------

_PARAMETERS = ("parameter", "structuralParameter")


def catalog_metadata(catalog, snapshot=None) -> dict:
    """The run's provenance, all from the database's catalog (``rtdb.Catalog``): system file
    and its hash, FMUs (names, GUIDs, hashes, rates, workers), base step, stop; plus the
    parameter values of ``snapshot`` (an ``rtdb.Snapshot``) when given."""
    fmus = [{"component": c.name, "fmu": c.fmu, "model_name": c.model_name, "model_identifier": c.model_identifier,
             "guid": c.guid, "fmi_version": c.fmi_version, "generation_tool": c.generation_tool,
             "sha256": c.sha256, "rate": c.rate, "worker": c.worker} for c in catalog.components]
    params = {}
    if snapshot is not None:
        for s in catalog.signals:
            if s.causality in _PARAMETERS and s.published:
                params[s.name] = _jsonable(snapshot[s.name])
    return {"system_file": catalog.file, "system_sha256": catalog.file_sha256, "ssp_version": catalog.ssp_version,
            "fmus": fmus, "rates": catalog.rates, "parameters": params, "stop_time": catalog.stop_time,
            "n_end": catalog.n_end, "notes": list(catalog.notes)}


def select_recorded(catalog, patterns=None) -> list[SigInfo]:
    """The catalog's signals to record (globs; default every published one), or a
    RecordingError naming the system when none matches."""
    sigs = recordable(catalog.signals, patterns)
    if not sigs:
        raise RecordingError(f"no signal of system '{catalog.system}' matches {', '.join(patterns or [])}; "
                             "`rtcosim info` or `rtcosim signals` lists them")
    return sigs


class McapRecorder:
    """Records a run into an MCAP file (an observer of the public API's ``run_plan``): everything
    it writes comes from the run's database (``on_start(db)``): signals and time base from
    ``db.catalog``, parameter values from ``db.snapshot()``.

    ``signals``: glob patterns (list, or one comma-separated string); default: every
    float, integer and Boolean signal (inputs, outputs, parameters, system connectors).
    ``every``: record every K-th tick. Options (see :class:`RecordingWriter`):
    ``compression`` ('zstd' (default), 'lz4', 'none'), ``chunk_size`` (bytes,
    default 1 MiB), ``flush_interval`` (s, default 1: the most a crash can lose),
    ``group_by`` ('system' (default): one channel ``/signals``, one nested message per
    component; 'component': one channel per component, so one message per component
    per tick: the mcap library spends ~8 us of the writer thread per message, so with
    100+ components at 1 kHz this layout holds the run back; see benchmarks/RESULTS.md).

    After the run, ``writer`` holds the figures (rows, events, encode and writer-thread time) and
    ``error`` a RecordingError if the file could not be closed properly.
    """

    wants_rows = True

    def __init__(self, path: str, *, signals=None, every: int = 1, **options):
        self.path = os.path.abspath(path)
        if isinstance(signals, str):
            signals = [p for p in signals.split(",") if p]
        self.patterns = list(signals) if signals else None
        self.every = max(1, int(every))
        self.options = options
        self.writer: RecordingWriter | None = None
        self.error: RecordingError | None = None  # set when closing the file failed
        self._db = None
        check_recording_target(path)  # refused before the run starts, not when the first row comes

    def on_start(self, db) -> None:
        catalog = db.catalog
        try:
            sigs = select_recorded(catalog, self.patterns)
        except RecordingError as exc:
            raise RecordingError(f"{self.path}: {exc}") from None
        try:
            snap = db.snapshot()
        except RtcosimError:
            snap = None
        meta = {**catalog_metadata(catalog, snap), "source": "run", "database": db.name if db.path else None,
                "parameters_source": "snapshot of the parameter signals after initialization"}
        if self.patterns:
            meta["signal_patterns"] = self.patterns
        self._db = db
        self.writer = RecordingWriter(self.path, sigs, system=catalog.system, t0=catalog.start_time,
                                      h=catalog.base_step, every=self.every, metadata=meta,
                                      attachment=system_attachment(catalog.file), **self.options)

    def on_rows(self, ticks, f64, i64) -> None:
        period = 0
        if self._db is not None and self._db.header is not None:
            period = int(self._db.header["period_ns"])
        self.writer.add_rows(ticks, f64, i64, period_ns=period)

    def on_events(self, events) -> None:
        self.writer.add_events(events)

    def on_end(self, end, stats) -> None:
        if self.writer is None:
            return
        info = {"end_reason": end.reason if end is not None else "failed",
                "end_tick": end.tick if end is not None else self.writer.last_tick,
                "end_component": end.component if end is not None else None, "stats": stats or {}}
        try:
            self.writer.close(info)
        except RecordingError as exc:
            # the run's own outcome (result or error) goes on; say that the file is not whole
            self.error = exc
            print(f"error: {exc}", file=sys.stderr)


def open_recorder(path: str, *, signals=None, every: int = 1, **options) -> McapRecorder:
    """A recorder to pass to ``run_plan(..., observers=[...])``; see :class:`McapRecorder`."""
    return McapRecorder(path, signals=signals, every=every, **options)
