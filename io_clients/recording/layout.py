"""What a recording holds and how its bytes are laid out: the signal table, the channel
groups with their generated ROS 2 message types, the CDR layout, the time base, and the
vectorized encoder/decoder of whole blocks of ticks.

CDR (XCDR1 little-endian, the encoding ROS 2 and Foxglove use with message encoding
"cdr"): a 4-byte encapsulation header ``00 01 00 00`` then the fields in order, each
primitive aligned to its own size counted from the end of that header. A message type
(or each nested message of one, one per component) lists its 8-byte fields first
(float64 for every floating signal, int64 for integers and enumerations, uint64 for
UInt64), then one ``bool`` per Boolean signal: every 8-byte field is then aligned with no
padding, the Booleans need none, and only a nested message that follows Booleans starts
with up to 7 padding bytes. So a message is the header, the raw little-endian 64-bit words of
the signals, then one byte per Boolean, then zero bytes up to a multiple of 8 of the
whole MCAP record (CDR readers stop after the last field; ROS 2 pads messages too).

That trailing padding is what makes encoding cheap: every record of a tick block is a
multiple of 8 bytes long, so with the block placed 5 bytes into an 8-aligned buffer
every 64-bit field of every record (payload words and the sequence/log-time/publish-time
words) is an aligned int64 of one array, written for all ticks and channels of a block
by a handful of numpy fancy-index assignments (see :class:`BlockEncoder`).
"""
from __future__ import annotations

import fnmatch
import re
from dataclasses import asdict, dataclass

import numpy as np

from rtdb.codec import STR_WORDS

__all__ = ["SigInfo", "Group", "TimeBase", "BlockEncoder", "build_groups", "field_name", "type_name",
           "select", "recordable", "RECORD_HEAD", "EVENTS_TOPIC"]

RECORD_HEAD = 31  # opcode 1, length 8, channel 2, sequence 4, log time 8, publish time 8
ENCAP = b"\x00\x01\x00\x00"  # CDR_LE
EVENTS_TOPIC = "/rtcosim/events"
_PRE = 5  # block offset inside its 8-aligned buffer: 5 + 31 + 4 = 40


@dataclass(frozen=True)
class SigInfo:
    """One recorded signal: its description, where the run keeps it, where the file does."""

    name: str
    type: str  # canonical FMI type (Float64, Int32, Boolean, UInt64, Enumeration, ...)
    unit: str | None
    causality: str
    owner: str
    store: int  # 0 float64, 1 int64, 2 String (STR_WORDS int64 words from slot on)
    slot: int  # column in the run's store rows
    variability: str = ""
    description: str = ""
    topic: str = ""
    field: str = ""
    cdr: str = ""  # float64 | int64 | uint64 | bool | string (uint8[STR_BYTES] in the message)

    @property
    def dtype(self):
        return {"float64": np.float64, "int64": np.int64, "uint64": np.uint64, "bool": np.bool_,
                "string": np.object_}[self.cdr]

    TABLE_COLUMNS = ("name", "type", "unit", "causality", "owner", "store", "slot", "variability", "description",
                     "field")

    @staticmethod
    def table(signals: list) -> dict:
        """The signal table as compact JSON: column names once, one row per signal (topic
        and CDR type follow from the channels and the type)."""
        cols = SigInfo.TABLE_COLUMNS
        return {"columns": list(cols), "rows": [[getattr(s, c) for c in cols] for s in signals]}

    @staticmethod
    def of(s) -> "SigInfo":
        """The recording's view of a catalog signal (an ``rtdb.SignalInfo``)."""
        return SigInfo(s.name, s.type, s.unit, s.causality, s.owner, int(s.store), int(s.slot), s.variability or "",
                       s.description or "")

    @staticmethod
    def from_table(t: dict) -> list:
        cols = t["columns"]
        known = set(SigInfo.__dataclass_fields__)
        out = []
        for row in t["rows"]:
            d = {c: v for c, v in zip(cols, row) if c in known}
            d.setdefault("cdr", cdr_type(int(d["store"]), d["type"]))
            out.append(SigInfo(**d))
        return out


def cdr_type(store: int, typ: str) -> str:
    if store == 2:
        return "string"
    if store == 0:
        return "float64"
    if typ == "Boolean":
        return "bool"
    if typ == "UInt64":
        return "uint64"
    return "int64"


def field_name(text: str) -> str:
    """A ROS 2 field name (``[a-z][a-z0-9_]*``, no ``__``, no trailing ``_``) for a
    variable name: camelCase -> camel_case, other characters -> ``_``."""
    s = re.sub(r"(?<=[a-z0-9])(?=[A-Z])", "_", text)
    s = re.sub(r"(?<=[A-Z])(?=[A-Z][a-z])", "_", s)
    s = re.sub(r"[^a-z0-9]+", "_", s.lower()).strip("_")
    if not s or not s[0].isalpha():
        s = "f_" + s if s else "f"
    return s


def type_name(text: str) -> str:
    """A ROS 2 message name (``[A-Z][A-Za-z0-9]*``)."""
    parts = [p for p in re.split(r"[^A-Za-z0-9]+", text) if p]
    s = "".join(p[:1].upper() + p[1:] for p in parts)
    if not s or not s[0].isalpha():
        s = "S" + s
    return s


def _unique(base: str, taken: set, sep: str = "_") -> str:
    name, k = base, 2
    while name in taken:
        name = f"{base}{sep}{k}"
        k += 1
    taken.add(name)
    return name


def select(signals, patterns) -> list:
    """Signals (anything with ``.name``) matching any glob of ``patterns`` (all when empty)."""
    if not patterns:
        return list(signals)
    if isinstance(patterns, str):
        patterns = [p for p in patterns.split(",") if p]
    return [s for s in signals if any(fnmatch.fnmatchcase(s.name, p) for p in patterns)]


def recordable(signals, patterns=None) -> list:
    """The published (float, integer, Boolean, String) signals of a catalog (``rtdb.SignalInfo``)
    as SigInfo: those matching any glob of ``patterns``, else all of them (inputs, outputs,
    parameters, system connectors)."""
    return [SigInfo.of(s) for s in select([s for s in signals if s.store in (0, 1, 2)], patterns)]


STR_BYTES = 8 * STR_WORDS
_SIZE = {"float64": 8, "int64": 8, "uint64": 8, "bool": 1, "string": STR_BYTES}
_ALIGN = {"float64": 8, "int64": 8, "uint64": 8, "bool": 1, "string": 1}
_MSG_TYPE = {"string": f"uint8[{STR_BYTES}]"}
_PARAMS = ("parameter", "calculatedParameter", "structuralParameter")


@dataclass
class Group:
    """One channel: a topic with a generated ros2msg type over some signals.

    ``sections``: (nested field name or "", nested type name or "", signals) in CDR
    order; a section with a name is a nested message (one per component when all
    signals share one channel), the unnamed one holds direct fields. Within a section
    the 8-byte fields come first, then the Booleans.
    """

    topic: str
    schema_name: str
    sections: list  # [(field, type, [SigInfo])]
    channel_id: int = 0

    def __post_init__(self):
        self.signals = [s for _, _, sigs in self.sections for s in sigs]
        self.offsets = {}
        off = 0
        for _, _, sigs in self.sections:
            for s in sigs:
                size, align = _SIZE[s.cdr], _ALIGN[s.cdr]
                off = (off + align - 1) // align * align  # CDR: aligned to its element size from the header
                self.offsets[s.name] = off
                off += size
        self.payload_len = off

    @property
    def record_len(self) -> int:
        return (RECORD_HEAD + 4 + self.payload_len + 7) & ~7

    def path(self, s: SigInfo) -> str:
        """Foxglove message path of a signal: /topic.field or /topic.component.field."""
        for fld, _, sigs in self.sections:
            if s in sigs:
                return f"{self.topic}.{fld + '.' if fld else ''}{s.field}"
        raise KeyError(s.name)

    def schema_text(self, system: str) -> str:
        """The ros2msg definition; a field's comment gives the signal's own name where the
        field name had to differ, and its unit."""
        def body(sigs):
            out = []
            for s in sigs:
                local = s.name[len(s.owner) + 1:] if s.owner and s.name.startswith(s.owner + ".") else s.name
                note = " ".join(x for x in (local if local not in (s.field, s.name.replace(".", "_")) else "",
                                            f"[{s.unit}]" if s.unit else "") if x)
                out.append(f"{_MSG_TYPE.get(s.cdr, s.cdr)} {s.field}" + (f"  # {note}" if note else ""))
            return out

        lines = [f"# rtcosim: signals of system '{system}', one message per recorded tick",
                 "# (log time = simulation time in ns, sequence = tick modulo 2^32)"]
        deps = []
        for fld, typ, sigs in self.sections:
            if fld:
                lines.append(f"{typ} {fld}")
                deps += ["=" * 80, f"MSG: {typ}"] + body(sigs)
            else:
                lines += body(sigs)
        return "\n".join(lines + deps) + "\n"

    def record_dtype(self) -> np.dtype:
        """numpy view of one whole MCAP message record of this channel (header fields only)."""
        return np.dtype({"names": ["op", "length", "channel", "seq", "log", "pub", "encap"],
                         "formats": ["u1", "<u8", "<u2", "<u4", "<u8", "<u8", "V4"],
                         "offsets": [0, 1, 9, 11, 15, 23, 31], "itemsize": self.record_len})


def build_groups(signals: list, *, group_by: str = "system", system: str = "system") -> list[Group]:
    """Assign topics and field names.

    ``group_by='system'``: one channel ``/signals`` whose message has one nested message
    per component (Foxglove path ``/signals.chassis.vx``) and the system's own
    connectors as direct fields; ``'component'``: one channel per component
    (``/chassis.vx``), the system's connectors on ``/system``."""
    owners = list(dict.fromkeys(s.owner for s in signals))
    by_owner = {o: [s for s in signals if s.owner == o] for o in owners}
    comps = [o for o in owners if o]

    def fields(sigs, strip_owner):
        taken: set = set()
        out = []
        for s in sigs:
            local = s.name[len(s.owner) + 1:] if (strip_owner and s.owner) else s.name
            out.append(SigInfo(**{**asdict(s), "field": _unique(field_name(local), taken),
                                  "cdr": cdr_type(s.store, s.type)}))
        # 8-byte fields first, then Booleans (no padding); parameters (mostly constant) after
        # the inputs and outputs of their kind: longer runs of equal bytes from tick to tick
        return sorted(out, key=lambda x: (x.cdr == "bool", x.cdr == "string", x.causality in _PARAMS))

    def topical(sigs, topic):
        return [SigInfo(**{**asdict(s), "topic": topic}) for s in sigs]

    if group_by == "system":
        topic = "/signals"
        sections = []
        taken_fields: set = set()
        taken_types: set = {"Signals"}
        for o in comps:
            fld = _unique(field_name(o), taken_fields)
            typ = "rtcosim/" + _unique(type_name(o), taken_types, sep="")
            sections.append((fld, typ, topical(fields(by_owner[o], True), topic)))
        if "" in by_owner:
            root = []
            for s in fields(by_owner[""], False):
                fld = _unique(s.field, taken_fields)
                root.append(SigInfo(**{**asdict(s), "field": fld, "topic": topic}))
            sections.append(("", "", root))
        return [Group(topic, "rtcosim/msg/Signals", sections)]
    if group_by != "component":
        raise ValueError(f"group_by {group_by!r}: use 'system' or 'component'")
    groups = []
    taken_topics = {EVENTS_TOPIC}
    taken_types: set = set()
    for o in comps + ([""] if "" in by_owner else []):
        base = "/" + o if o else ("/system" if "system" not in comps else "/system_connectors")
        topic = _unique(base, taken_topics)
        typ = "rtcosim/msg/" + _unique(type_name(topic), taken_types, sep="")
        groups.append(Group(topic, typ, [("", "", topical(fields(by_owner[o], True), topic))]))
    return groups


class TimeBase:
    """Tick <-> MCAP log time (ns). Log time is the simulation time t0 + n*h in integer
    nanoseconds, computed exactly (t0_ns + n*h_ns) when h and t0 are whole nanoseconds,
    else rounded; shifted by ``origin`` (<= 0) only if t0 is negative (log times are
    unsigned). The message sequence number is n modulo 2^32; together they give n back."""

    def __init__(self, t0: float, h: float):
        self.t0, self.h = float(t0), float(h)
        h_ns, t0_ns = self.h * 1e9, self.t0 * 1e9
        self.exact = abs(h_ns - round(h_ns)) < 1e-6 and abs(t0_ns - round(t0_ns)) < 1e-6 and round(h_ns) > 0
        self.h_ns, self.t0_ns = int(round(h_ns)), int(round(t0_ns))
        self.origin = min(0, self.t0_ns)

    def log_time(self, ticks: np.ndarray) -> np.ndarray:
        ticks = np.asarray(ticks, dtype=np.int64)
        if self.exact:
            return ((self.t0_ns - self.origin) + ticks * self.h_ns).astype(np.uint64)
        return (np.rint((self.t0 + ticks * self.h) * 1e9) - self.origin).astype(np.uint64)

    def log_time_one(self, tick: int) -> int:
        if self.exact:
            return self.t0_ns - self.origin + tick * self.h_ns
        return int(round((self.t0 + tick * self.h) * 1e9)) - self.origin

    def ticks(self, seq: np.ndarray, log: np.ndarray) -> np.ndarray:
        log = np.asarray(log, dtype=np.uint64).astype(np.float64)
        h_ns = self.h * 1e9
        est = np.rint((log + self.origin - self.t0 * 1e9) / h_ns).astype(np.int64)
        low = np.asarray(seq, dtype=np.int64)
        diff = (low - est) % (1 << 32)
        diff = np.where(diff >= (1 << 31), diff - (1 << 32), diff)
        return est + diff

    def times(self, ticks: np.ndarray) -> np.ndarray:
        ticks = np.asarray(ticks, dtype=np.int64)
        if self.exact:  # whole ns / 1e9, one correctly rounded division: = plan.tick_time(n), no float noise
            return (self.t0_ns + ticks * self.h_ns).astype(np.float64) / 1e9
        return self.t0 + ticks * self.h

    def time_of(self, tick: int) -> float:
        return (self.t0_ns + int(tick) * self.h_ns) / 1_000_000_000 if self.exact else self.t0 + tick * self.h

    def to_json(self) -> dict:
        return {"t0": self.t0, "h": self.h, "origin_ns": self.origin, "exact": self.exact}


class BlockEncoder:
    """Encodes rows of the run's stores (one row per tick) into MCAP message records:
    per tick one record per group, in group order, all of fixed size (see the module
    docstring for why this is a few vectorized assignments)."""

    def __init__(self, groups: list[Group]):
        self.groups = groups
        self.rec_off = []
        off = 0
        for g in groups:
            self.rec_off.append(off)
            off += g.record_len
        self.block = S = off  # bytes per tick, a multiple of 8
        self.S8 = S // 8
        t = np.zeros(S, np.uint8)
        for g, r in zip(groups, self.rec_off):
            t[r] = 5  # opcode: message
            t[r + 1:r + 9] = np.frombuffer(np.uint64(g.record_len - 9).tobytes(), np.uint8)
            t[r + 9:r + 11] = np.frombuffer(np.uint16(g.channel_id).tobytes(), np.uint8)
            t[r + 31:r + 35] = np.frombuffer(ENCAP, np.uint8)
        self.template = np.roll(t, _PRE)  # block byte p sits at frame byte (p + 5) % S, one row on if it wraps

        def place(ps):
            q = np.asarray(ps, dtype=np.int64) + _PRE
            return q // S, q % S

        hdr = {k: [] for k in "ABC"}
        fw_pos, fw_src, iw_pos, iw_src, b_pos, b_src = [], [], [], [], [], []
        for g, r in zip(groups, self.rec_off):
            hdr["A"].append(r + 11)
            hdr["B"].append(r + 19)
            hdr["C"].append(r + 27)
            for s in g.signals:
                p = r + RECORD_HEAD + 4 + g.offsets[s.name]
                if s.cdr == "bool":
                    b_pos.append(p)
                    b_src.append(s.slot)
                elif s.cdr == "string":  # its STR_WORDS words as they are in the store
                    iw_pos.extend(p + 8 * j for j in range(STR_WORDS))
                    iw_src.extend(s.slot + j for j in range(STR_WORDS))
                elif s.store == 0:
                    fw_pos.append(p)
                    fw_src.append(s.slot)
                else:
                    iw_pos.append(p)
                    iw_src.append(s.slot)

        def word_sets(ps, src):
            rows, cols = place(ps)
            assert np.all(cols % 8 == 0)
            src = np.asarray(src, dtype=np.int64)
            return [(int(k), cols[rows == k] // 8, src[rows == k]) for k in (0, 1) if np.any(rows == k)]

        def byte_sets(ps, src):
            rows, cols = place(ps)
            src = np.asarray(src, dtype=np.int64)
            return [(int(k), cols[rows == k], src[rows == k]) for k in (0, 1) if np.any(rows == k)]

        self._hdr = {k: word_sets(v, np.zeros(len(v), np.int64)) for k, v in hdr.items()}
        self._fw = word_sets(fw_pos, fw_src) if fw_pos else []
        self._iw = word_sets(iw_pos, iw_src) if iw_pos else []
        self._b = byte_sets(b_pos, b_src) if b_pos else []

    def encode(self, ticks: np.ndarray, f64: np.ndarray, i64: np.ndarray, log: np.ndarray,
               pub: np.ndarray) -> np.ndarray:
        """uint8 array of len(ticks) * block bytes: the records of every tick, in order."""
        n = len(ticks)
        S = self.block
        frame = np.empty((n + 1, S), np.uint8)
        frame[:] = self.template
        W = frame.view(np.int64)
        ticks = np.asarray(ticks, dtype=np.int64)
        log = np.asarray(log, dtype=np.uint64)
        pub = np.asarray(pub, dtype=np.uint64)
        m32 = np.uint64(0xFFFFFFFF)
        s32 = np.uint64(32)
        seq = ticks.astype(np.uint64) & m32
        words = {"A": (seq | ((log & m32) << s32)).view(np.int64),
                 "B": ((log >> s32) | ((pub & m32) << s32)).view(np.int64),
                 "C": ((pub >> s32) | (np.uint64(int.from_bytes(ENCAP, "little")) << s32)).view(np.int64)}
        for k, sets in self._hdr.items():
            col = words[k][:, None]
            for row, cols, _ in sets:
                W[row:row + n, cols] = col
        if self._fw:
            fv = np.ascontiguousarray(f64).view(np.int64)
            for row, cols, src in self._fw:
                W[row:row + n, cols] = fv[:, src]
        for row, cols, src in self._iw:
            W[row:row + n, cols] = i64[:, src]
        for row, cols, src in self._b:
            frame[row:row + n, cols] = i64[:, src] != 0
        return frame.reshape(-1)[_PRE:_PRE + n * S]
