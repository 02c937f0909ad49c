"""Reading a recording: ``open_recording(path)`` -> :class:`Recording`.

The file is read with the ``mcap`` library's stream reader, which does not need the
summary; a file cut short by a crash is read up to its last complete record (see
mcapfile.McapScan), so up to its last complete chunk (``complete`` is then False and
``problem`` says so; ``rtcosim rec recover`` makes the file whole for other tools).
Chunks are kept as read (compressed) and opened, CRC checked, by the library on first
use of the values; each channel's CDR payloads (fixed size, see layout.py) are then
joined into one numpy matrix and decoded column by column.

Errors (a RecordingError, one line): not an MCAP file, an MCAP file of another tool
(no ``rtcosim`` metadata record), a damaged chunk (CRC), a signal not in the recording.
"""
from __future__ import annotations

import fnmatch
import json
from dataclasses import dataclass

import numpy as np

from io_clients.recording.errors import RecordingError
from io_clients.recording.layout import EVENTS_TOPIC, RECORD_HEAD, Group, SigInfo, TimeBase
from io_clients.recording.mcapfile import McapScan, chunk_messages, iter_records
from io_clients.recording.recorder import FORMAT, meta_values
from rtdb.codec import STR_WORDS

__all__ = ["Recording", "RecordedEvent", "open_recording"]


@dataclass(frozen=True)
class RecordedEvent:
    tick: int
    time: float
    kind: str  # write | override | release | refused, or run control: pause | resume | step | stop | rtf
    name: str | None  # None for run control
    value: object


class Recording:
    """One recording. ``signals`` (SigInfo: name, type, unit, causality, owner, ...),
    ``names``, ``ticks`` and ``times`` (of every recorded tick), ``values(name)``,
    ``events``, ``metadata`` (the run's provenance), ``end`` (how the run ended, None if
    the file was not closed), ``attachments`` and ``system_file`` (the system description)."""

    def __init__(self, path: str):
        self.path = str(path)
        self._scan = scan = McapScan(self.path)
        self._read_records(scan)
        self._setup(scan)

    def _read_records(self, scan: McapScan) -> None:
        """One pass of the library's stream reader over the file (chunks kept closed)."""
        from mcap.records import Attachment, Channel, Chunk, DataEnd, Header, Message, Metadata

        self.library = ""
        self._channels: dict = {}  # id -> mcap Channel
        self._meta_records: list[tuple[str, dict]] = []
        self._attachments: list = []
        self._chunks: list = []  # (mcap Chunk, byte offset)
        self._loose: list = []  # messages outside chunks (other writers)
        summary = False
        for rec in iter_records(scan):
            if summary:
                continue
            if isinstance(rec, Chunk):
                k = len(self._chunks)
                self._chunks.append((rec, scan.chunks[k].offset if k < len(scan.chunks) else None))
            elif isinstance(rec, Message):
                self._loose.append(rec)
            elif isinstance(rec, Channel):
                self._channels.setdefault(rec.id, rec)
            elif isinstance(rec, Metadata):
                self._meta_records.append((rec.name, dict(rec.metadata)))
            elif isinstance(rec, Attachment):
                self._attachments.append(rec)
            elif isinstance(rec, Header):
                self.library = rec.library
            elif isinstance(rec, DataEnd):
                summary = True

    def _setup(self, scan: McapScan) -> None:
        raw = next((m for n, m in self._meta_records if n == "rtcosim"), None)
        if raw is None:
            if scan.truncated and not self._chunks and not self._meta_records:
                raise RecordingError(f"{self.path}: the file ends before its metadata (the recording was cut off "
                                     "right at its start); nothing to read")
            if not self._channels and self._chunks:
                try:  # another writer's channels may be inside its first chunk
                    self._open_chunk(0)
                except RecordingError:
                    pass
            topics = ", ".join(sorted({f"{c.topic} ({c.message_encoding})" for c in self._channels.values()})[:5])
            raise RecordingError(f"{self.path}: an MCAP file, but not an rtcosim recording (no 'rtcosim' metadata; "
                                 f"written by '{self.library or 'unknown'}'"
                                 + (f", channels: {topics}" if topics else "") + ")")
        self.metadata = meta_values(raw)
        fmt = str(self.metadata.get("format", ""))
        if fmt.split("/")[0] != FORMAT.split("/")[0] or fmt != FORMAT:
            raise RecordingError(f"{self.path}: recording format {fmt!r} is not {FORMAT!r}; read it with the "
                                 "rtcosim version that wrote it")
        end = next((m for n, m in self._meta_records if n == "rtcosim.end"), None)
        self.end = meta_values(end) if end is not None else None
        self.complete = scan.complete
        if scan.complete:
            self.problem = None
        else:
            self.problem = (f"{self.path}: the file was not closed (the recording was interrupted); read up to its "
                            f"last complete chunk ({len(self._chunks)} chunks); `rtcosim rec recover {self.path}` "
                            "makes it whole")
        try:
            self.signals = SigInfo.from_table(self.metadata["signals"])
            tb = self.metadata["time_base"]
            self.timebase = TimeBase(tb["t0"], tb["h"])
            chans = self.metadata["channels"]
        except (KeyError, TypeError) as exc:
            raise RecordingError(f"{self.path}: the rtcosim metadata is incomplete ({exc}); the file is damaged") \
                from None
        try:
            topic = {int(k): c["topic"] for c in chans for _, _, idx in c["sections"] for k in idx}
        except (KeyError, ValueError, TypeError):
            raise RecordingError(f"{self.path}: the channel table of the metadata is damaged") from None
        self.signals = [SigInfo(**{**s.__dict__, "topic": topic.get(k, "")}) for k, s in enumerate(self.signals)]
        self._by_name = {s.name: s for s in self.signals}
        self.groups: list[Group] = []
        for c in chans:
            try:
                sections = [(fld, typ, [self.signals[int(k)] for k in idx]) for fld, typ, idx in c["sections"]]
            except (KeyError, ValueError, TypeError, IndexError):
                raise RecordingError(f"{self.path}: channel {c['topic']}: its signals are not in the metadata; the "
                                     "file is damaged") from None
            g = Group(c["topic"], c["schema"], sections, int(c["channel_id"]))
            self.groups.append(g)
        self._group_of = {s.name: g for g in self.groups for s in g.signals}
        self.system = self.metadata.get("system", "")
        self.base_step = float(self.timebase.h)
        self.start_time = float(self.timebase.t0)
        self.every = int(self.metadata.get("every", 1))
        self.names = [s.name for s in self.signals]
        self._data: dict | None = None
        self._events = None
        self._ticks = None

    # -- catalog ---------------------------------------------------------------------------------------
    def signal(self, name: str) -> SigInfo:
        try:
            return self._by_name[name]
        except KeyError:
            import difflib

            near = difflib.get_close_matches(name, self.names, n=5, cutoff=0.6)
            hint = f"; similar: {', '.join(near)}" if near else f"; it has {len(self.names)} signals " \
                "(`rtcosim rec info` lists them)"
            raise RecordingError(f"{self.path}: no signal '{name}' in the recording{hint}") from None

    def select(self, patterns=None, *, strict: bool = True) -> list[str]:
        """Names matching any of the glob patterns (all names when none given)."""
        if not patterns:
            return list(self.names)
        if isinstance(patterns, str):
            patterns = [p for p in patterns.split(",") if p]
        out = []
        for p in patterns:
            hit = [n for n in self.names if fnmatch.fnmatchcase(n, p)]
            if not hit and strict:
                if any(c in p for c in "*?["):
                    raise RecordingError(f"{self.path}: no signal of the recording matches '{p}'")
                self.signal(p)
            out += [n for n in hit if n not in out]
        return out

    def message_path(self, name: str) -> str:
        """Where Foxglove finds the signal: ``/signals.chassis.vx`` (topic, nested fields)."""
        return self._group_of[self.signal(name).name].path(self._by_name[name])

    def io_names(self) -> list[str]:
        """Inputs, outputs and system connectors (what ``rtcosim run --out`` writes by default)."""
        return [s.name for s in self.signals if s.causality in ("input", "output", "system_input", "system_output")]

    # -- data ----------------------------------------------------------------------------------------------
    @property
    def ticks(self) -> np.ndarray:
        self.load()
        return self._ticks

    @property
    def times(self) -> np.ndarray:
        return self.timebase.times(self.ticks)

    def __len__(self) -> int:
        return len(self.ticks)

    def values(self, name: str) -> np.ndarray:
        """Every recorded value of the signal, one per tick of ``ticks``, in its own type
        (float64, int64, uint64 or bool)."""
        s = self.signal(name)
        g = self._group_of[name]
        self.load()
        raw = self._data[g.channel_id][1]
        off = g.offsets[name]
        if s.cdr == "bool":
            return raw[:, off] != 0
        if s.cdr == "string":
            cells = np.ascontiguousarray(raw[:, off:off + 8 * STR_WORDS])
            return np.array([bytes(r).split(b"\0", 1)[0].decode("utf-8", errors="replace") for r in cells],
                            dtype=object)
        col = np.ascontiguousarray(raw[:, off:off + 8]).view("<i8").reshape(-1)
        if s.cdr == "float64":
            return col.view(np.float64)
        if s.cdr == "uint64":
            return col.view(np.uint64)
        return col

    def load(self, names=None) -> None:
        """Decode the recording (every channel, in one pass over its chunks) if not done yet;
        ``names`` only checks that the signals are in the recording."""
        for n in names or ():
            self.signal(n)
        if self._data is not None:
            return
        self._data = self._decode()
        self._ticks = self._data[self.groups[0].channel_id][0] if self.groups else np.zeros(0, np.int64)
        for g in self.groups:
            t = self._data[g.channel_id][0]
            if len(t) != len(self._ticks) or not np.array_equal(t, self._ticks):
                raise RecordingError(f"{self.path}: channel {g.topic} has {len(t)} messages, the others "
                                     f"{len(self._ticks)}; the file is inconsistent")

    def _open_chunk(self, k: int) -> list:
        """The records of chunk k (the library opens it: decompression, CRC); channels found
        inside are added to the file's."""
        from mcap.records import Channel

        chunk, where = self._chunks[k]
        records = chunk_messages(self.path, chunk, where)
        for r in records:
            if isinstance(r, Channel):
                self._channels.setdefault(r.id, r)
        return records

    def _decode(self) -> dict:
        """channel id -> (ticks, uint8 matrix of the CDR payloads after the 4-byte header) per
        group, and the events channel's messages under the key "events"."""
        from mcap.records import Message

        by_channel: dict[int, list] = {}
        for k in range(len(self._chunks)):
            for r in self._open_chunk(k):
                if isinstance(r, Message):
                    by_channel.setdefault(r.channel_id, []).append(r)
        for m in self._loose:
            by_channel.setdefault(m.channel_id, []).append(m)
        out = {}
        for g in self.groups:
            msgs = by_channel.get(g.channel_id, [])
            ch = self._channels.get(g.channel_id)
            if msgs and (ch is None or ch.topic != g.topic or ch.message_encoding != "cdr"):
                raise RecordingError(f"{self.path}: channel {g.topic} of the metadata is not in the file; the "
                                     "file is damaged")
            size = g.record_len - RECORD_HEAD  # CDR header, payload, padding
            if any(len(m.data) != size for m in msgs):
                raise RecordingError(f"{self.path}: messages on {g.topic} do not have the layout the metadata "
                                     "describes; the file is damaged")
            seq = np.fromiter((m.sequence for m in msgs), np.int64, len(msgs))
            log = np.fromiter((m.log_time for m in msgs), np.uint64, len(msgs))
            ticks = self.timebase.ticks(seq, log)
            raw = np.frombuffer(b"".join(m.data for m in msgs), np.uint8).reshape(len(msgs), size)[:, 4:4 + g.payload_len]
            if len(ticks) > 1 and not np.all(ticks[1:] > ticks[:-1]):
                order = np.argsort(ticks, kind="stable")
                ticks, raw = ticks[order], raw[order]
            out[g.channel_id] = (ticks, raw)
        ev = next((c.id for c in self._channels.values() if c.topic == EVENTS_TOPIC), None)
        out["events"] = by_channel.get(ev, []) if ev is not None else []
        return out

    def store_rows(self, names=None):
        """(ticks, float64 matrix, int64 matrix, float signals, integer signals) of the named
        signals (all by default): the recording as rows of a store."""
        names = self.select(names) if names else list(self.names)
        self.load(names)
        fs = [self._by_name[n] for n in names if self._by_name[n].store == 0]
        isg = [self._by_name[n] for n in names if self._by_name[n].store == 1]  # Strings: values()
        n = len(self.ticks)
        F = np.empty((n, len(fs)), np.float64)
        I = np.empty((n, len(isg)), np.int64)
        for j, s in enumerate(fs):
            F[:, j] = self.values(s.name)
        for j, s in enumerate(isg):
            v = self.values(s.name)
            I[:, j] = v.view(np.int64) if v.dtype == np.uint64 else v
        return self.ticks.copy(), F, I, fs, isg

    # -- events, attachments -----------------------------------------------------------------------------
    @property
    def events(self) -> list[RecordedEvent]:
        if self._events is None:
            self._events = self._read_events()
        return self._events

    def _read_events(self) -> list[RecordedEvent]:
        self.load()
        found = []
        for m in self._data["events"]:
            try:
                d = json.loads(m.data)
            except ValueError:
                raise RecordingError(f"{self.path}: an event is not valid JSON; the file is damaged") from None
            found.append((int(d["tick"]), m.sequence, d))
        found.sort(key=lambda x: (x[0], x[1]))
        out = []
        for tick, _, d in found:
            value = d.get("value")
            s = self._by_name.get(d.get("name"))
            if isinstance(value, str) and value in ("nan", "inf", "-inf"):
                value = float(value)
            elif s is not None and value is not None:
                value = (float(value) if s.store == 0 else str(value) if s.store == 2
                         else bool(value) if s.type == "Boolean" else int(value))
            out.append(RecordedEvent(tick, float(d.get("time", self.start_time + tick * self.base_step)),
                                     d.get("kind", "?"), d.get("name"), value))
        return out

    @property
    def attachments(self) -> list[tuple[str, str, bytes]]:
        return [(a.name, a.media_type, a.data) for a in self._attachments]

    @property
    def metadata_names(self) -> list[str]:
        """Names of the file's metadata records, in file order (rtcosim, rtcosim.end, ...)."""
        return [n for n, _ in self._meta_records]

    @property
    def system_file(self) -> bytes | None:
        """The system description file recorded with the run (None if it was not attached)."""
        name = str(self.metadata.get("system_file") or "")
        for a in self._attachments:
            if not name or name.endswith(a.name):
                return a.data
        return None

    def summary(self) -> dict:
        n = len(self.ticks)
        return {"system": self.system, "signals": len(self.signals), "channels": len(self.groups), "ticks": n,
                "first_time": float(self.times[0]) if n else None, "last_time": float(self.times[-1]) if n else None,
                "base_step": self.base_step, "every": self.every, "events": len(self.events),
                "chunks": len(self._chunks), "complete": self.complete, "bytes": self._scan.size}

    def close(self) -> None:
        self._data = None
        self._chunks = []

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def open_recording(path) -> Recording:
    """Open a recording written by rtcosim (complete, or cut short by a crash)."""
    return Recording(str(path))


def python_value(sig: SigInfo, v):
    """A numpy scalar of a recorded signal as the Python value an engine write takes."""
    if sig.cdr == "float64":
        return float(v)
    if sig.cdr == "bool":
        return bool(v)
    if sig.cdr == "string":
        return str(v)
    return int(v)


__all__ += ["python_value"]
