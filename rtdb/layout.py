"""Byte layout of the shared-memory real-time database (version 3).

One file per running system, ``/dev/shm/rtcosim-<uid>/rtcosim.<name>``, mode 0600:

    header        HEADER (below), 4096 bytes
    catalog       UTF-8 JSON: {"system", "base_step", "start_time", "signals": [...]}
    work_f64      the engine's working store (float64), written only by the engine
    work_i64      the engine's working store (int64; a String takes STR_WORDS words, rtdb.codec)
    forced_f64    uint8 per f64 slot: 1 while an override holds it
    forced_i64    uint8 per i64 slot
    snap_f64      the published snapshot of one tick (seqlock-protected)
    snap_i64
    snap_forced_f64  the forced flags as they were at that tick (inside the same seqlock)
    snap_forced_i64
    queue         QUEUE_CAP write entries from clients (ring; producers take flock; a String
                  write takes STR_WORDS entries in a row, entry j carrying word j)
    events        EVENT_CAP applied writes/overrides/releases with their tick (ring)
    stats         STATS rows: row 0 the tick turnaround, row 1+i component i's step cost
    history       HISTORY rows, a ring: every published tick as (tick, f64 values, i64 values),
                  so a recorder in another process gets every tick, not only the latest
    clients       CLIENT_SLOTS slots of CLIENT_SLOT_SIZE bytes where clients publish their status
                  (the I/O bridges' endpoint counters, for `rtcosim io status` and the GUI):
                  CLIENT_HEAD (pid, seq, len, updated_ns, kind) then ``len`` bytes of UTF-8 JSON

Every section starts on a 64-byte boundary. All integers are little-endian. A client
checks ``magic`` and ``layout_version`` before it reads anything else.

History protocol: the engine writes row ``k % history_cap`` and then sets
``history_head = k + 1``. A reader that wants row k copies it and checks that
``history_head - history_cap <= k`` still holds afterwards (else the row was
overwritten while it read: lost, and counted by the reader).

Client status protocol: a client claims a free slot (pid 0, or a pid no longer alive)
under the file's flock by writing its pid there; it alone writes that slot afterwards,
under a seqlock of its own (``seq`` odd while it writes, even again after), and gives
it back (pid 0) when it ends. Readers copy the payload between two reads of ``seq``. A
database made before this section existed has ``clients_off`` 0: no status there.

Snapshot protocol (seqlock): the engine makes ``seq`` odd, copies the working store
and the forced flags into the snapshot, sets ``snap_tick``/``snap_time`` and makes ``seq`` even again. A
reader copies the snapshot between two reads of ``seq`` and retries when they differ
or are odd; readers never block the engine.
"""
from __future__ import annotations

import numpy as np

MAGIC = b"RTCOSIM\x00"
LAYOUT_VERSION = 4  # 3: String values in the int64 store (rtdb.codec STR_WORDS); 4: finer histograms
HEADER_SIZE = 4096
QUEUE_CAP = 4096
EVENT_CAP = 8192
HIST_SUB_BITS = 4  # bin b covers durations whose top bits give 16*msb + the next 4 bits (3-6 % wide)
HIST_BINS = 656  # up to 2^41 ns; longer durations share the last bin (tickloop.h TL_HIST_BINS)

# run states
CREATED, INITIALIZING, RUNNING, PAUSED, STOPPED, FAILED = range(6)
STATE_NAMES = ["created", "initializing", "running", "paused", "stopped", "failed"]

# queue/event kinds: signal writes (store, slot name the signal) and run control
# (store = slot = -1; value: STEP's tick count, RTF's factor as float64 bits)
# STALE/FRESH: a client (an I/O bridge) says an input it drives went stale / fresh again;
# the engine only logs them, with the tick they were seen at (value: none)
# MISS/MISSES: the run's own, never queued by a client: a missed deadline (tick n reached
# after the release of tick n + 1; value: its turnaround in ns), and MISSES, the count of
# those beyond what the loop itemises between two chunks (256; value: the count)
WRITE, OVERRIDE, RELEASE, PAUSE, RESUME, STEP, STOP, RTF, REFUSED, STALE, FRESH, MISS, MISSES = range(1, 14)
KIND_NAMES = {WRITE: "write", OVERRIDE: "override", RELEASE: "release", PAUSE: "pause", RESUME: "resume",
              STEP: "step", STOP: "stop", RTF: "rtf", REFUSED: "refused", STALE: "stale", FRESH: "fresh",
              MISS: "miss", MISSES: "misses"}
RUN_KINDS = (MISS, MISSES)  # logged by the run itself, with an integer value
SIGNAL_KINDS = (WRITE, OVERRIDE, RELEASE, STALE, FRESH)  # queue entries that name a signal
NOTE_KINDS = (STALE, FRESH)  # logged only: they change no value
CONTROL_KINDS = (PAUSE, RESUME, STEP, STOP, RTF)
KIND_CODES = {name: code for code, name in KIND_NAMES.items()}

HEADER = np.dtype([
    ("magic", "S8"), ("layout_version", "<u4"), ("header_size", "<u4"), ("total_size", "<u8"),
    ("owner_pid", "<i8"), ("created_ns", "<i8"),
    ("n_f64", "<i8"), ("n_i64", "<i8"), ("n_stats", "<i8"),
    ("catalog_off", "<i8"), ("catalog_len", "<i8"),
    ("work_f64_off", "<i8"), ("work_i64_off", "<i8"), ("forced_f64_off", "<i8"), ("forced_i64_off", "<i8"),
    ("snap_f64_off", "<i8"), ("snap_i64_off", "<i8"), ("snap_forced_f64_off", "<i8"), ("snap_forced_i64_off", "<i8"),
    ("queue_off", "<i8"), ("queue_cap", "<i8"), ("events_off", "<i8"), ("event_cap", "<i8"),
    ("stats_off", "<i8"),
    # live words (each on its own 64-byte line to avoid false sharing)
    ("_pad0", "S8"),
    ("seq", "<u8"), ("snap_tick", "<i8"), ("snap_time", "<f8"), ("seq_waiters", "<i4"), ("_pad1", "S36"),
    ("attention", "<i4"), ("run_state", "<i4"), ("_pad2", "S56"),
    ("queue_head", "<u8"), ("queue_tail", "<u8"), ("_pad3", "S48"),
    ("event_head", "<u8"), ("_pad4", "S56"),
    ("deadline_misses", "<i8"), ("period_ns", "<i8"), ("ticks_done", "<i8"), ("n_end", "<i8"),
    ("queue_dropped", "<i8"), ("rtf", "<f8"), ("realtime", "<i4"), ("_pad5", "S12"),
    ("history_off", "<i8"), ("history_cap", "<i8"), ("history_head", "<u8"), ("_pad6", "S40"),
    ("clients_off", "<i8"), ("client_slots", "<i8"), ("client_slot_size", "<i8"), ("_pad7", "S40"),
    # the CPUs the run's real-time workers are pinned to (bit c: CPU c; 0: not pinned), so
    # clients attaching can keep off them (rtdb.cpus.keep_off_realtime)
    ("rt_cpus", "<u8"), ("_pad8", "S56"),
])
if HEADER.itemsize > HEADER_SIZE:  # a layout edit that breaks the format must fail at import
    raise ImportError(f"rtdb.layout: header of {HEADER.itemsize} bytes exceeds {HEADER_SIZE}")

QUEUE_ENTRY = np.dtype([("kind", "<i4"), ("store", "<i4"), ("slot", "<i8"), ("value", "<i8")])
EVENT_ENTRY = np.dtype([("tick", "<i8"), ("kind", "<i4"), ("store", "<i4"), ("slot", "<i8"), ("value", "<i8")])
# one statistics row: count, last, min, max, sum (ns), then the histogram. The compiled loop
# writes these rows as tl_stats_row_t (orchestrator/engine/tickloop.h); rtdb keeps its own
# dtype (it imports nothing above it) and the engine's loader checks the two match at load.
STATS_ROW = np.dtype([("count", "<i8"), ("last", "<i8"), ("min", "<i8"), ("max", "<i8"), ("sum", "<i8"),
                      ("misses", "<i8"), ("spin_margin", "<i8"), ("_pad", "<i8"), ("hist", "<i8", HIST_BINS)])
# spin_margin: row 0 of a paced run, the spin margin its loop uses now (ns, adapted to its wake-ups)


CLIENT_SLOTS = 16
CLIENT_SLOT_SIZE = 16384
CLIENT_HEAD = np.dtype([("pid", "<i8"), ("seq", "<u8"), ("len", "<i8"), ("updated_ns", "<i8"), ("kind", "S16"),
                        ("_pad", "S16")])  # 64 bytes, then the payload


def align(n: int) -> int:
    return (n + 63) & ~63


HISTORY_ROWS = 4096


def history_row_words(n_f64: int, n_i64: int) -> int:
    return 1 + max(1, n_f64) + max(1, n_i64)


def plan_layout(n_f64: int, n_i64: int, n_stats: int, catalog_len: int, history_cap: int = HISTORY_ROWS) -> dict:
    """Offsets of every section for the given sizes."""
    off = HEADER_SIZE
    out = {}

    def take(name, size):
        nonlocal off
        out[name] = off
        off = align(off + size)

    take("catalog_off", catalog_len)
    take("work_f64_off", 8 * max(1, n_f64))
    take("work_i64_off", 8 * max(1, n_i64))
    take("forced_f64_off", max(1, n_f64))
    take("forced_i64_off", max(1, n_i64))
    take("snap_f64_off", 8 * max(1, n_f64))
    take("snap_i64_off", 8 * max(1, n_i64))
    take("snap_forced_f64_off", max(1, n_f64))
    take("snap_forced_i64_off", max(1, n_i64))
    take("queue_off", QUEUE_ENTRY.itemsize * QUEUE_CAP)
    take("events_off", EVENT_ENTRY.itemsize * EVENT_CAP)
    take("stats_off", STATS_ROW.itemsize * max(1, n_stats))
    take("history_off", 8 * history_row_words(n_f64, n_i64) * history_cap)
    take("clients_off", CLIENT_SLOTS * CLIENT_SLOT_SIZE)
    out["total_size"] = off
    return out


_SUB = 1 << HIST_SUB_BITS


def hist_bin(ns: int) -> int:
    """The histogram bin of a duration in ns (same formula as tickloop.c)."""
    if ns < _SUB:
        return max(0, int(ns))
    msb = ns.bit_length() - 1
    return min(HIST_BINS - 1, msb * _SUB + ((ns >> (msb - HIST_SUB_BITS)) & (_SUB - 1)))


def bin_lower_ns(b: int) -> float:
    """Lower edge of bin b in ns (the durations it counts are at least this)."""
    if b < _SUB:
        return float(b)
    msb, frac = divmod(b, _SUB)
    return float((_SUB + frac) << (msb - HIST_SUB_BITS))


def bin_upper_ns(b: int) -> float:
    """Upper edge of bin b in ns (the durations it counts are below this)."""
    if b < _SUB:
        return float(b + 1)
    msb, frac = divmod(b, _SUB)
    return float((_SUB + frac + 1) << (msb - HIST_SUB_BITS))

