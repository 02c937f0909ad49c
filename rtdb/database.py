"""The shared-memory real-time database: every signal of a running system, and the
one door through which every client reaches it.

    db = rtdb.create("vehicle", catalog, n_f64=..., n_i64=..., n_stats=...)   # the run (owner)
    db = rtdb.attach("vehicle")                                               # any local process
    snap = db.snapshot()          # one consistent tick: snap.tick, snap.time, snap["chassis.vx"],
                                  # snap.forced("brake.p"), snap.overrides()
    db.write("throttle", 0.3)     # takes effect at the next tick boundary, logged with its tick
    db.override("brake.p", 0.0); db.release("brake.p")
    db.pause(); db.step(10); db.resume(); db.set_rtf(2.0); db.stop()      # run control
    db.events(), db.stats(), db.catalog (rtdb.catalog.Catalog)
    db.close()                    # the owner also removes the file; safe to call twice

Who owns what: the owner (the run) creates and removes the file and is the only
writer of the working store, snapshot, event log and statistics. Clients write only
into the write queue (under an exclusive flock on the file, so several clients may
write at once) and raise ``attention``; the engine drains the queue at the next tick
boundary, in order: writes, overrides, releases and run-control commands alike, each
logged as an event with the tick it took effect at. Readers never take a lock:
snapshots (values and forced flags together) use the seqlock of ``layout``.

Back-pressure: a full write queue refuses the write (RtdbError, "retry"); it never
overwrites a write not yet applied.

Writes and overrides: a ``write`` to a signal an override holds is refused (its
forced value would silently win); release it first. The engine checks again when it
applies the write (an override queued just before) and logs a ``refused`` event.

Where: ``/dev/shm/rtcosim-<uid>/rtcosim.<name>``, in a folder of mode 0700 that only its
user can create entries in; files are mode 0600, opened without following links, and
their owner and mode are checked on every attach (another account cannot plant, read
or spoof a database). Creation is exclusive: two runs of one name cannot both start. A
file whose owner process is gone (a killed run) is stale: ``create`` reclaims it;
``attach`` refuses it. A run that
publishes nothing (``create(..., anonymous=True)``) gets the same database in private
memory, so every run has one tick source.
"""
from __future__ import annotations

import atexit
import ctypes
import errno
import fcntl
import mmap
import os
import platform
import re
import stat
import struct
import time
from dataclasses import dataclass

import numpy as np

from rtdb import layout as L
from rtdb.catalog import Catalog, Event, SignalInfo
from rtdb.codec import STORE_F64, STORE_STR, STR_WORDS, decode, encode_str, encode_word, word_value
from rtdb.errors import RtdbError

__all__ = ["Database", "Snapshot", "create", "attach", "shm_path", "list_systems", "summarize", "process_alive"]

SHM_DIR = "/dev/shm"
_NAME_RE = re.compile(r"^[A-Za-z0-9_.-]{1,100}$")


def user_dir() -> str:
    """The folder of this user's databases: ``/dev/shm/rtcosim-<uid>``, mode 0700, so no
    other account can plant, read or replace a database (``RTCOSIM_RTDB_DIR`` overrides)."""
    return os.environ.get("RTCOSIM_RTDB_DIR") or os.path.join(SHM_DIR, f"rtcosim-{os.geteuid()}")


def _check_private_dir(path: str, *, create: bool) -> None:
    try:
        st = os.lstat(path)
    except FileNotFoundError:
        if not create:
            return
        try:
            os.mkdir(path, 0o700)
        except FileExistsError:
            pass
        except OSError as exc:
            raise RtdbError(f"{path}: cannot create the database folder ({exc.strerror}); check that "
                            f"{os.path.dirname(path)} is writable") from None
        st = os.lstat(path)
    if not stat.S_ISDIR(st.st_mode) or st.st_uid != os.geteuid() or st.st_mode & 0o077:
        raise RtdbError(f"{path}: not a private folder of this user (a link, another owner, or open to others); "
                        "remove it, rtcosim makes it anew")


def _check_private_file(path: str, fd: int) -> None:
    st = os.fstat(fd)
    if not stat.S_ISREG(st.st_mode) or st.st_uid != os.geteuid() or st.st_mode & 0o077:
        raise RtdbError(f"{path}: not a database of this user (another owner, not a regular file, or open to "
                        "others); refusing to use it")


def shm_path(name: str) -> str:
    if not _NAME_RE.match(name or "") or name in (".", ".."):
        raise RtdbError(f"system name {name!r} is not usable for a database: use letters, digits, '_', '-', '.'")
    return os.path.join(user_dir(), f"rtcosim.{name}")


def list_systems() -> list[str]:
    """Names of this user's systems whose databases exist and whose run is alive."""
    out = []
    folder = user_dir()
    try:
        _check_private_dir(folder, create=False)
        names = sorted(f[len("rtcosim."):] for f in os.listdir(folder)
                       if f.startswith("rtcosim.") and not f.endswith(".part"))
    except (OSError, RtdbError):
        return []
    for name in names:
        try:
            fd = os.open(os.path.join(folder, f"rtcosim.{name}"), os.O_RDONLY | os.O_NOFOLLOW)
            try:
                _check_private_file(name, fd)
                head = os.read(fd, L.HEADER.itemsize)
            finally:
                os.close(fd)
            if len(head) < L.HEADER.itemsize or head[:8] != L.MAGIC:
                continue
            pid = int(np.frombuffer(head, dtype=L.HEADER)[0]["owner_pid"])
        except (OSError, ValueError, RtdbError):
            continue
        if process_alive(pid):
            out.append(name)
    return out


_ENDED = frozenset(code for code, name in enumerate(L.STATE_NAMES) if name in ("stopped", "failed"))
_SYS_FUTEX = {"x86_64": 202, "amd64": 202, "aarch64": 98, "arm64": 98}.get(platform.machine().lower())
_libc = None


class _Timespec(ctypes.Structure):
    _fields_ = [("tv_sec", ctypes.c_long), ("tv_nsec", ctypes.c_long)]


def _futex_wait(addr: int, expected: int, timeout_s: float) -> None:
    """FUTEX_WAIT (shared: the word is in a file mapping other processes write) on the 32-bit
    word at ``addr`` while it holds ``expected``, for at most ``timeout_s``; a plain sleep
    where this machine has no known futex system call number."""
    global _libc
    if _SYS_FUTEX is None:
        time.sleep(min(timeout_s, 0.001))
        return
    if _libc is None:
        _libc = ctypes.CDLL(None, use_errno=True)
        _libc.syscall.restype = ctypes.c_long
    sec = int(timeout_s)
    ts = _Timespec(sec, int((timeout_s - sec) * 1e9))
    expected = expected - (1 << 32) if expected >= 1 << 31 else expected  # as the C int the kernel compares
    _libc.syscall(ctypes.c_long(_SYS_FUTEX), ctypes.c_void_p(addr), ctypes.c_int(0), ctypes.c_int(expected),
                  ctypes.byref(ts), None, ctypes.c_int(0))


def _futex_wake(addr: int) -> None:
    """FUTEX_WAKE every sleeper on the 32-bit word at ``addr`` (shared); nothing where this
    machine has no known futex system call number (its sleepers poll)."""
    global _libc
    if _SYS_FUTEX is None:
        return
    if _libc is None:
        _libc = ctypes.CDLL(None, use_errno=True)
        _libc.syscall.restype = ctypes.c_long
    _libc.syscall(ctypes.c_long(_SYS_FUTEX), ctypes.c_void_p(addr), ctypes.c_int(1), ctypes.c_int(2**31 - 1),
                  None, None, ctypes.c_int(0))


def process_alive(pid: int) -> bool:
    """Whether process ``pid`` exists (also when it belongs to another user)."""
    if pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


@dataclass(frozen=True)
class Snapshot:
    """One tick as published: values and forced flags of the same tick."""

    tick: int
    time: float
    f64: np.ndarray
    i64: np.ndarray
    forced_f64: np.ndarray
    forced_i64: np.ndarray
    catalog: Catalog

    def __getitem__(self, name: str):
        sig = self.catalog.signal(name)
        if sig.store == STORE_STR:
            return decode(sig, self.i64[sig.slot:sig.slot + STR_WORDS])
        return decode(sig, (self.f64 if sig.store == STORE_F64 else self.i64)[sig.slot])

    def forced(self, name: str) -> bool:
        sig = self.catalog.signal(name)
        return bool((self.forced_f64 if sig.store == STORE_F64 else self.forced_i64)[sig.slot])

    def overrides(self) -> dict:
        """name -> forced value of every signal an override holds at this tick."""
        return {s.name: self[s.name] for s in self.catalog.published
                if (self.forced_f64 if s.store == STORE_F64 else self.forced_i64)[s.slot]}

    def as_dict(self) -> dict:
        return {s.name: self[s.name] for s in self.catalog.published}


class Database:
    """One mapping of a system's database; see the module docstring."""

    def __init__(self, name: str, fd: int, mm: mmap.mmap, *, owner: bool, path: str | None):
        self.name = name
        self.path = path
        self._fd, self._mm, self.owner = fd, mm, owner
        self._closed = False
        self.header = np.ndarray((), dtype=L.HEADER, buffer=mm, offset=0)
        h = self.header
        self.n_f64, self.n_i64 = int(h["n_f64"]), int(h["n_i64"])
        raw = bytes(mm[int(h["catalog_off"]):int(h["catalog_off"]) + int(h["catalog_len"])])
        self.catalog = Catalog.from_json(raw, where=path or f"database of '{name}'")
        nf, ni = max(1, self.n_f64), max(1, self.n_i64)
        self.work_f64 = np.ndarray(nf, np.float64, mm, int(h["work_f64_off"]))
        self.work_i64 = np.ndarray(ni, np.int64, mm, int(h["work_i64_off"]))
        self.forced_f64 = np.ndarray(nf, np.uint8, mm, int(h["forced_f64_off"]))
        self.forced_i64 = np.ndarray(ni, np.uint8, mm, int(h["forced_i64_off"]))
        self.snap_f64 = np.ndarray(nf, np.float64, mm, int(h["snap_f64_off"]))
        self.snap_i64 = np.ndarray(ni, np.int64, mm, int(h["snap_i64_off"]))
        self.snap_forced_f64 = np.ndarray(nf, np.uint8, mm, int(h["snap_forced_f64_off"]))
        self.snap_forced_i64 = np.ndarray(ni, np.uint8, mm, int(h["snap_forced_i64_off"]))
        self.queue = np.ndarray(int(h["queue_cap"]), L.QUEUE_ENTRY, mm, int(h["queue_off"]))
        self.event_log = np.ndarray(int(h["event_cap"]), L.EVENT_ENTRY, mm, int(h["events_off"]))
        self.stats_rows = np.ndarray(max(1, int(h["n_stats"])), L.STATS_ROW, mm, int(h["stats_off"]))
        words = L.history_row_words(self.n_f64, self.n_i64)
        self.history = np.ndarray((int(h["history_cap"]), words), np.int64, mm, int(h["history_off"]))
        self._slots = {(s.store, s.slot): s for s in reversed(self.catalog.signals) if s.published}
        base = np.frombuffer(mm, dtype=np.uint8, count=1)
        self._base_addr = base.ctypes.data  # addresses for the compiled loop, and the futex clients sleep on
        del base

    # ---- addresses of live words, for the C engine ---------------------------------------
    def addr(self, field: str) -> int:
        return self._base_addr + L.HEADER.fields[field][1]

    def section_addr(self, off_field: str) -> int:
        return self._base_addr + int(self.header[off_field])

    # ---- catalog -----------------------------------------------------------------------------
    def signal(self, name: str) -> SignalInfo:
        return self.catalog.signal(name)

    @property
    def signals(self) -> tuple[SignalInfo, ...]:
        return self.catalog.signals

    # ---- reading -------------------------------------------------------------------------------
    def snapshot(self, *, timeout: float = 1.0) -> Snapshot:
        """A consistent copy of one tick (never half of one tick and half of the next;
        the forced flags are those of the same tick)."""
        h = self._live()
        deadline = time.monotonic() + timeout
        while True:
            s1 = int(h["seq"])
            if not s1 & 1:
                f, i = self.snap_f64.copy(), self.snap_i64.copy()
                ff, fi = self.snap_forced_f64.copy(), self.snap_forced_i64.copy()
                tick, t = int(h["snap_tick"]), float(h["snap_time"])
                if int(h["seq"]) == s1:
                    exact = self.catalog.time_of(tick) if tick >= 0 else t
                    return Snapshot(tick, exact, f, i, ff, fi, self.catalog)
            if time.monotonic() > deadline:
                raise RtdbError(f"system '{self.name}': no consistent snapshot within {timeout} s (engine stuck?)")

    def read(self, name: str):
        return self.snapshot()[name]

    def wait_for_tick(self, after: int, timeout: float = 1.0) -> int:
        """Block until a tick later than ``after`` is published (snapshot and history row),
        the run has ended, or ``timeout`` seconds passed; returns the last published tick.
        The caller sleeps in the kernel (a futex on ``seq``, woken by the engine after each
        publication), never polling or spinning, so a watching client costs the run
        nothing between ticks. Each sleep is bounded (50 ms), which also bounds the delay
        when a wake-up is lost to the race between setting the flag and the engine's check."""
        h = self._live()
        deadline = time.monotonic() + max(0.0, timeout)
        seq_addr = self._base_addr + L.HEADER.fields["seq"][1]
        while True:
            seq = int(h["seq"])
            tick = int(h["snap_tick"])
            if (tick > after and not seq & 1) or int(h["run_state"]) in _ENDED:
                return tick
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                return tick
            h["seq_waiters"] = 1
            if int(h["seq"]) != seq:  # published meanwhile: look again before sleeping
                continue
            _futex_wait(seq_addr, seq & 0xFFFFFFFF, min(remaining, 0.05))

    def history_since(self, next_row: int, max_rows: int | None = None):
        """Rows of every published tick from row index ``next_row`` on (a lossless feed for
        recorders and observers). Returns (rows, next_row, lost): ``rows`` is an int64
        array (tick, f64 bit patterns..., i64...) per row; ``lost`` counts rows that were
        overwritten before this reader got to them."""
        h = self._live()
        cap = len(self.history)
        head = int(h["history_head"])
        lost = 0
        if head - next_row > cap:
            lost = head - cap - next_row
            next_row = head - cap
        end = head if max_rows is None else min(head, next_row + max_rows)
        idx = np.arange(next_row, end) % cap
        rows = self.history[idx].copy()
        oldest_valid = int(h["history_head"]) - cap
        if oldest_valid > next_row:  # overwritten while copying
            bad = oldest_valid - next_row
            lost += bad
            rows = rows[bad:]
        return rows, end, lost

    def split_row(self, rows: np.ndarray):
        """(ticks, f64 values, i64 values) views of history rows."""
        nf, ni = max(1, self.n_f64), max(1, self.n_i64)
        return rows[:, 0], rows[:, 1:1 + nf].view(np.float64), rows[:, 1 + nf:1 + nf + ni]

    @property
    def state(self) -> str:
        return L.STATE_NAMES[int(self._live()["run_state"])]

    @property
    def tick(self) -> int:
        """The last tick completed (committed)."""
        return int(self._live()["ticks_done"])

    @property
    def rtf(self) -> float:
        return float(self._live()["rtf"])

    @property
    def realtime(self) -> bool:
        return bool(self._live()["realtime"])

    @property
    def realtime_cpus(self) -> frozenset[int]:
        """The CPUs the run's real-time workers are pinned to (empty: not pinned, or the
        run did not say)."""
        mask = int(self._live()["rt_cpus"])
        return frozenset(c for c in range(64) if mask >> c & 1)

    def set_realtime_cpus(self, cpus) -> None:
        """Owner: publish the CPUs the workers are pinned to (CPUs 0..63)."""
        self.header["rt_cpus"] = sum(1 << c for c in set(cpus) if 0 <= c < 64)

    @property
    def owner_pid(self) -> int:
        return int(self._live()["owner_pid"])

    @property
    def owner_alive(self) -> bool:
        """Whether the run that owns this database still exists."""
        return process_alive(self.owner_pid)

    def _live(self):
        if self._closed:
            raise RtdbError(f"database of system '{self.name}' is closed")
        if not self.intact:
            raise RtdbError(f"{self.path}: the database file of system '{self.name}' was truncated by another "
                            "process; it can no longer be read or written (a run stops; start it again)")
        return self.header

    @property
    def intact(self) -> bool:
        """Whether the file still backs the whole mapping. A mapping whose file was truncated
        (by any process of this user, or root) faults (SIGBUS) on the first access past the
        new end: every access goes through ``_live``, which checks this first (one fstat)."""
        if self._fd < 0 or self._closed or self.path is None:  # private memory: no file to truncate
            return not self._closed
        try:
            return os.fstat(self._fd).st_size >= len(self._mm)
        except (OSError, ValueError):
            return False

    @property
    def live(self):
        """The header, after the checks of every access (closed, truncated: RtdbError)."""
        return self._live()

    # ---- writing (clients) --------------------------------------------------------------------------
    def _enqueue(self, kind: int, sig: SignalInfo | None, raw) -> None:
        """One queue entry; a String write or override takes STR_WORDS entries in a row
        (``raw`` is then its words; entry j names word slot + j), all under one lock."""
        h = self._live()
        state = L.STATE_NAMES[int(h["run_state"])]  # self.state, without a second check of the file
        if state in ("stopped", "failed"):
            raise RtdbError(f"system '{self.name}' is {state}; it takes no more writes or commands")
        words = [int(w) for w in raw] if isinstance(raw, np.ndarray) else [raw]
        fcntl.flock(self._fd, fcntl.LOCK_EX)
        try:
            head, tail = int(h["queue_head"]), int(h["queue_tail"])
            if head - tail + len(words) > len(self.queue):
                # back-pressure policy: refuse, never overwrite a write not yet applied
                raise RtdbError(f"system '{self.name}': write queue full ({head - tail} pending); retry")
            for j, word in enumerate(words):
                e = self.queue[(head + j) % len(self.queue)]
                e["kind"], e["value"] = kind, word
                e["store"], e["slot"] = (sig.store, sig.slot + j) if sig is not None else (-1, -1)
            h["queue_head"] = head + len(words)
            h["attention"] = 1
        finally:
            fcntl.flock(self._fd, fcntl.LOCK_UN)
        _futex_wake(self.addr("attention"))  # a paused engine sleeps on it (wait_attention)

    @staticmethod
    def _word_of(sig: SignalInfo, value):
        return encode_str(sig, value) if sig.store == STORE_STR else encode_word(sig, value)

    def _published(self, name: str) -> SignalInfo:
        sig = self.signal(name)
        if not sig.published:
            raise RtdbError(f"system '{self.name}': '{name}' is a {sig.type} signal; its values are not "
                            "published in the database")
        return sig

    def write(self, name: str, value) -> None:
        """Set a system input, an unconnected input or a tunable parameter at the next tick
        boundary. Refused (RtdbError) where the value would not hold: a driven input, an
        output, a fixed parameter, or a signal an override holds."""
        sig = self._published(name)
        reason = sig.write_refusal()
        if reason:
            raise RtdbError(f"system '{self.name}': cannot set {reason}")
        if self._forced_now(sig):
            raise RtdbError(f"system '{self.name}': cannot set '{name}': an override holds it at "
                            f"{self.snapshot()[name]!r}; `rtcosim release {name}` first")
        try:
            raw = self._word_of(sig, value)
        except RtdbError as exc:
            raise RtdbError(f"system '{self.name}': cannot set {exc}") from None
        self._enqueue(L.WRITE, sig, raw)

    def override(self, name: str, value) -> None:
        """Force a signal to ``value`` from the next tick boundary until released."""
        sig = self._published(name)
        try:
            raw = self._word_of(sig, value)
        except RtdbError as exc:
            raise RtdbError(f"system '{self.name}': cannot override {exc}") from None
        self._enqueue(L.OVERRIDE, sig, raw)

    def release(self, name: str) -> None:
        self._enqueue(L.RELEASE, self._published(name), 0)

    def report_stale(self, name: str, stale: bool = True) -> None:
        """Say that the input ``name`` (which this client drives) went stale (no fresh
        value within its timeout) or, with ``stale=False``, fresh again. The engine logs
        it as a ``stale``/``fresh`` event with the tick of the next boundary; it changes
        no value."""
        self._enqueue(L.STALE if stale else L.FRESH, self._published(name), 0)

    # ---- client status (the clients section, see rtdb.layout) --------------------------------------
    def _client_slots(self) -> list[tuple[np.ndarray, int]]:
        h = self._live()
        off, n, size = int(h["clients_off"]), int(h["client_slots"]), int(h["client_slot_size"])
        if not off or not n:
            return []
        return [(np.ndarray((), L.CLIENT_HEAD, self._mm, off + i * size), off + i * size) for i in range(n)]

    def publish_status(self, kind: str, data: dict) -> None:
        """Publish this process's status of ``kind`` (e.g. "io") as JSON, replacing the last
        one; readers see it with ``client_status``. RtdbError when the section is full or
        ``data`` does not fit a slot. ``clear_status(kind)`` takes it back."""
        import json

        blob = json.dumps(data, separators=(",", ":")).encode("utf-8")
        slots = self._client_slots()
        if not slots:
            raise RtdbError(f"system '{self.name}': its database has no client status section (an older rtcosim "
                            "made it); use the same rtcosim version as the run")
        size = int(self.header["client_slot_size"]) - L.CLIENT_HEAD.itemsize
        if len(blob) > size:
            raise RtdbError(f"system '{self.name}': a status of {len(blob)} bytes does not fit a slot of {size}")
        key, pid = kind.encode()[:16], os.getpid()
        head, base = self._own_slot(slots, key, pid)
        head["seq"] = int(head["seq"]) + 1  # odd: being written
        self._mm[base + L.CLIENT_HEAD.itemsize:base + L.CLIENT_HEAD.itemsize + len(blob)] = blob
        head["len"], head["updated_ns"] = len(blob), time.time_ns()
        head["seq"] = int(head["seq"]) + 1

    def _own_slot(self, slots, key: bytes, pid: int):
        for head, base in slots:
            if int(head["pid"]) == pid and head["kind"].item() == key:
                return head, base
        fcntl.flock(self._fd, fcntl.LOCK_EX)
        try:
            for head, base in slots:
                p = int(head["pid"])
                if p == 0 or (p != pid and not process_alive(p)):
                    head["seq"] = int(head["seq"]) | 1  # nobody reads a slot being claimed
                    head["pid"], head["kind"], head["len"] = pid, key, 0
                    head["seq"] = int(head["seq"]) + 1
                    return head, base
        finally:
            fcntl.flock(self._fd, fcntl.LOCK_UN)
        raise RtdbError(f"system '{self.name}': all {len(slots)} client status slots are taken; stop a client")

    def clear_status(self, kind: str) -> None:
        """Take back this process's status of ``kind`` (safe when there is none)."""
        if self._closed:
            return
        key, pid = kind.encode()[:16], os.getpid()
        for head, _ in self._client_slots():
            if int(head["pid"]) == pid and head["kind"].item() == key:
                head["seq"] = int(head["seq"]) | 1
                head["len"] = 0
                head["pid"] = 0
                head["seq"] = int(head["seq"]) + 1

    def client_status(self, kind: str | None = None) -> list[dict]:
        """The status every live client published (of ``kind``, or all), each a dict of its
        JSON with ``pid``, ``kind`` and ``updated`` (UNIX time) added; oldest pid first."""
        import json

        out = []
        for head, base in self._client_slots():
            pid = int(head["pid"])
            if not pid or (kind is not None and head["kind"].item() != kind.encode()[:16]) or not process_alive(pid):
                continue
            for _ in range(100):
                s1 = int(head["seq"])
                if s1 & 1:
                    time.sleep(0.0001)
                    continue
                n = int(head["len"])
                blob = bytes(self._mm[base + L.CLIENT_HEAD.itemsize:base + L.CLIENT_HEAD.itemsize + max(0, n)])
                k, updated, pid2 = head["kind"].item().decode(errors="replace"), int(head["updated_ns"]), \
                    int(head["pid"])
                if int(head["seq"]) == s1:
                    break
            else:
                continue
            if pid2 != pid or n <= 0:
                continue
            try:
                data = json.loads(blob)
            except ValueError:
                continue
            if isinstance(data, dict):
                out.append({**data, "pid": pid, "kind": k, "updated": updated / 1e9})
        return sorted(out, key=lambda d: d["pid"])

    def _forced_now(self, sig: SignalInfo) -> bool:
        # a String's forced flag is its first word's (rtdb.codec)
        return bool((self.forced_f64 if sig.store == STORE_F64 else self.forced_i64)[sig.slot])

    # ---- run control (clients) ----------------------------------------------------------------------
    def pause(self) -> None:
        """Hold the run at the next tick boundary (state 'paused') until resume or step."""
        self._enqueue(L.PAUSE, None, 0)

    def resume(self) -> None:
        """Go on from a pause (real time restarts its clock at the current tick)."""
        self._enqueue(L.RESUME, None, 0)

    def step(self, n: int = 1) -> None:
        """Run ``n`` ticks more, then pause (from a pause or while running)."""
        if not isinstance(n, int) or isinstance(n, bool) or n < 1:
            raise RtdbError(f"system '{self.name}': step takes a whole number of ticks >= 1, not {n!r}")
        self._enqueue(L.STEP, None, n)

    def stop(self) -> None:
        """End the run cleanly at the next tick boundary (results so far are kept)."""
        self._enqueue(L.STOP, None, 0)

    def set_rtf(self, factor: float) -> None:
        """Change the real-time factor (2.0: twice as fast as the wall clock) at the next
        tick boundary; a run started without --realtime starts pacing at that factor;
        0 goes back to as fast as possible."""
        try:
            f = float(factor)
        except (TypeError, ValueError):
            raise RtdbError(f"system '{self.name}': real-time factor {factor!r} is not a number") from None
        if not (f >= 0 and f < float("inf")):
            raise RtdbError(f"system '{self.name}': real-time factor must be >= 0 and finite, not {factor!r}")
        self._enqueue(L.RTF, None, struct.unpack("<q", struct.pack("<d", f))[0])

    def wait_state(self, *states: str, timeout: float = 10.0) -> str:
        """Wait until the run is in one of ``states``; returns it (RtdbError on time-out).
        Sleeps on a futex on ``run_state`` (the engine wakes it when it pauses: a script
        stepping a held run sees the pause at once), each sleep bounded by 1 ms, which
        also covers state changes nobody wakes for."""
        deadline = time.monotonic() + timeout
        addr = self.addr("run_state")
        while True:
            code = int(self._live()["run_state"])
            s = L.STATE_NAMES[code]
            if s in states:
                return s
            if time.monotonic() > deadline:
                raise RtdbError(f"system '{self.name}' did not become {' or '.join(states)} within {timeout} s "
                                f"(it is {s})")
            _futex_wait(addr, code & 0xFFFFFFFF, 0.001)

    # ---- the engine's side: sleeping while paused -----------------------------------------------------
    def wait_attention(self, timeout_s: float) -> None:
        """Sleep until a client queues something (``attention`` raised: woken at once) or
        ``timeout_s`` passed (owner only: a paused engine between its polls)."""
        if not int(self.header["attention"]):
            _futex_wait(self.addr("attention"), 0, timeout_s)

    def announce_state(self) -> None:
        """Wake the clients waiting in ``wait_state`` (owner only, after writing run_state)."""
        _futex_wake(self.addr("run_state"))

    # ---- the engine's side of the queue --------------------------------------------------------------
    def take_writes(self) -> list[tuple[int, SignalInfo | None, object]]:
        """(kind, signal or None, value) of every queued entry, oldest first (owner only)."""
        h = self._live()
        fcntl.flock(self._fd, fcntl.LOCK_EX)
        try:
            h["attention"] = 0
            head, tail = int(h["queue_head"]), int(h["queue_tail"])
            if not 0 <= head - tail <= len(self.queue):
                # indices a client damaged: drop what cannot be trusted rather than read
                # (or loop over) garbage; counted like a refused write
                h["queue_dropped"] = int(h["queue_dropped"]) + 1
                h["queue_tail"] = h["queue_head"] = max(head, tail)
                return []
            entries = [self.queue[i % len(self.queue)].copy() for i in range(tail, head)]
            h["queue_tail"] = head
        finally:
            fcntl.flock(self._fd, fcntl.LOCK_UN)
        out = []
        i = 0
        while i < len(entries):
            e = entries[i]
            i += 1
            kind, raw = int(e["kind"]), int(e["value"])
            if kind in L.CONTROL_KINDS:
                value = struct.unpack("<d", struct.pack("<q", raw))[0] if kind == L.RTF else raw
                out.append((kind, None, value))
                continue
            sig = self._slots.get((int(e["store"]), int(e["slot"])))
            if sig is not None and kind == L.RELEASE:
                out.append((kind, sig, None))
            elif sig is not None and kind in L.NOTE_KINDS:
                out.append((kind, sig, None))
            elif sig is not None and kind in (L.WRITE, L.OVERRIDE) and sig.store == STORE_STR:
                text = _string_of(sig, kind, entries, i - 1)
                if text is None:
                    h["queue_dropped"] = int(h["queue_dropped"]) + 1
                else:
                    out.append((kind, sig, text))
                    i += STR_WORDS - 1
            elif sig is not None and kind in (L.WRITE, L.OVERRIDE):
                out.append((kind, sig, word_value(sig, raw)))
            else:
                h["queue_dropped"] = int(h["queue_dropped"]) + 1  # an entry no client could have made
        return out

    def log_event(self, tick: int, kind: int, sig: SignalInfo | None, value) -> None:
        """Append an applied write/override/release/command to the event ring (owner only)."""
        h = self.header
        head = int(h["event_head"])
        e = self.event_log[head % len(self.event_log)]
        e["tick"], e["kind"] = tick, kind
        if sig is None:
            e["store"], e["slot"] = -1, -1
            e["value"] = (struct.unpack("<q", struct.pack("<d", float(value)))[0] if kind == L.RTF
                          else int(value or 0))
        elif sig.store == STORE_STR and value is not None:
            # a String event takes STR_WORDS entries in a row, like its queue entries
            for j, word in enumerate(encode_str(sig, value)):
                e = self.event_log[(head + j) % len(self.event_log)]
                e["tick"], e["kind"], e["store"], e["slot"], e["value"] = tick, kind, sig.store, sig.slot + j, word
            h["event_head"] = head + STR_WORDS
            return
        else:
            e["store"], e["slot"] = sig.store, sig.slot
            e["value"] = 0 if value is None else encode_word(sig, value)
        h["event_head"] = head + 1

    def events(self, since: int | None = None, until: int | None = None) -> list[Event]:
        """The logged events still in the ring, oldest first; ``since``/``until``: only those
        logged from that ``event_head`` value up to (not including) that one (a reader that
        remembers the head it last saw decodes only what is new, not the whole ring)."""
        h = self._live()
        head = int(h["event_head"]) if until is None else min(int(until), int(h["event_head"]))
        cap = len(self.event_log)
        out = []
        first = max(0, head - cap, since or 0)
        rows = [self.event_log[i % cap].copy() for i in range(first, head)]
        i = 0
        while i < len(rows):
            e = rows[i]
            i += 1
            kind, raw = int(e["kind"]), int(e["value"])
            name = L.KIND_NAMES.get(kind, "?")
            if kind in L.CONTROL_KINDS or kind in L.RUN_KINDS:
                value = struct.unpack("<d", struct.pack("<q", raw))[0] if kind == L.RTF else (
                    raw if kind in (L.STEP, *L.RUN_KINDS) else None)
                out.append(Event(int(e["tick"]), None, value, name))
                continue
            sig = self._slots.get((int(e["store"]), int(e["slot"])))
            if sig is None:
                continue  # also the tail words of a String event whose head the ring overwrote
            if sig.store == STORE_STR and kind not in (L.RELEASE, *L.NOTE_KINDS):
                value = _string_of(sig, kind, rows, i - 1)
                if value is None:
                    continue
                i += STR_WORDS - 1
            else:
                value = None if kind in (L.RELEASE, *L.NOTE_KINDS) else word_value(sig, raw)
            out.append(Event(int(e["tick"]), sig.name, value, name))
        return out

    def overrides(self) -> dict:
        """name -> forced value of every overridden signal, as of the latest snapshot."""
        return self.snapshot().overrides()

    def stats(self) -> dict:
        """Tick turnaround and per-component step cost: count, min, median, p99, p99.9, max (us)."""
        names = ["tick"] + self.catalog.component_names
        out = {}
        for i, row in enumerate(self.stats_rows[:len(names)]):
            out[names[i]] = summarize(row)
        out["deadline_misses"] = int(self.header["deadline_misses"])
        out["ticks"] = int(self.header["ticks_done"])
        return out

    # ---- life cycle --------------------------------------------------------------------------------------
    def close(self) -> None:
        """Unmap; the owner also removes the file. Safe to call twice."""
        if self._closed:
            return
        self._closed = True
        before = getattr(self, "_cpus_before", None)
        if before:  # rtdb.cpus.keep_off_realtime moved this process while attached
            from rtdb.cpus import set_process_cpus

            try:
                set_process_cpus(before)
            except OSError:
                pass
        if self.owner and self.path:
            try:
                os.unlink(self.path)
            except FileNotFoundError:
                pass
        for attr in ("header", "work_f64", "work_i64", "forced_f64", "forced_i64", "snap_f64", "snap_i64",
                     "snap_forced_f64", "snap_forced_i64", "queue", "event_log", "stats_rows", "history"):
            setattr(self, attr, None)
        try:
            self._mm.close()
        except BufferError:
            pass  # a caller still holds a view; the mapping goes with the process
        if self._fd >= 0:
            os.close(self._fd)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def _string_of(sig: SignalInfo, kind: int, entries, start: int) -> str | None:
    """The text of the String write/override whose STR_WORDS entries start at
    ``entries[start]`` (None when they are not all there, in order)."""
    chunk = entries[start:start + STR_WORDS]
    if len(chunk) < STR_WORDS or any(int(c["kind"]) != kind or int(c["store"]) != STORE_STR
                                     or int(c["slot"]) != sig.slot + j for j, c in enumerate(chunk)):
        return None
    return decode(sig, np.array([int(c["value"]) for c in chunk], dtype=np.int64))


def summarize(row) -> dict:
    count = int(row["count"])
    if count == 0:
        return {"count": 0}
    hist = np.asarray(row["hist"])
    cum = np.cumsum(hist)

    lo_ns, hi_ns = float(row["min"]), float(row["max"])

    def pct(p):
        # the bin holding the p-quantile, then linearly within it (durations taken as
        # spread evenly over the bin), clamped to the min and max seen
        target = p * count
        b = int(np.searchsorted(cum, target, side="left"))
        below = float(cum[b - 1]) if b > 0 else 0.0
        inside = float(hist[b]) or 1.0
        lower, upper = max(L.bin_lower_ns(b), lo_ns), min(L.bin_upper_ns(b), hi_ns)  # the part of the bin seen
        at = lower + max(0.0, upper - lower) * min(1.0, max(0.0, (target - below) / inside))
        return min(max(at, lo_ns), hi_ns) / 1e3

    out = {"count": count, "min": int(row["min"]) / 1e3, "median": pct(0.5), "p99": pct(0.99),
           "p99.9": pct(0.999), "max": int(row["max"]) / 1e3, "mean": int(row["sum"]) / count / 1e3,
           "misses": int(row["misses"])}
    if row["spin_margin"]:  # the tick row of a paced run
        out["spin_margin"] = int(row["spin_margin"]) / 1e3
    return out


def _open_map(path: str, size: int | None):
    try:
        fd = os.open(path, os.O_RDWR | os.O_NOFOLLOW)
    except OSError as exc:
        if exc.errno == errno.ELOOP:
            raise RtdbError(f"{path} is a symbolic link, not a database; refusing to follow it") from None
        raise
    try:
        _check_private_file(path, fd)
        size = size or os.fstat(fd).st_size
        mm = mmap.mmap(fd, size, mmap.MAP_SHARED, mmap.PROT_READ | mmap.PROT_WRITE)
    except BaseException:
        os.close(fd)
        raise
    return fd, mm


def _init_header(mm, offs: dict, blob: bytes, *, n_f64: int, n_i64: int, n_stats: int, history_cap: int,
                 n_end: int | None) -> None:
    h = np.ndarray((), dtype=L.HEADER, buffer=mm, offset=0)
    h["magic"], h["layout_version"], h["header_size"] = L.MAGIC, L.LAYOUT_VERSION, L.HEADER_SIZE
    h["total_size"], h["owner_pid"], h["created_ns"] = offs["total_size"], os.getpid(), time.time_ns()
    h["n_f64"], h["n_i64"], h["n_stats"] = n_f64, n_i64, n_stats
    for k, v in offs.items():
        if k != "total_size":
            h[k] = v
    h["catalog_len"] = len(blob)
    h["queue_cap"], h["event_cap"], h["history_cap"] = L.QUEUE_CAP, L.EVENT_CAP, history_cap
    h["client_slots"], h["client_slot_size"] = L.CLIENT_SLOTS, L.CLIENT_SLOT_SIZE
    h["snap_tick"] = -1
    h["n_end"] = -1 if n_end is None else n_end
    h["rtf"] = 1.0
    mm[offs["catalog_off"]:offs["catalog_off"] + len(blob)] = blob
    del h


def create(name: str, catalog: Catalog, *, n_f64: int, n_i64: int, n_stats: int,
           history_cap: int = L.HISTORY_ROWS, anonymous: bool = False) -> Database:
    """Create the database of system ``name`` (the run's side). Reclaims a stale one.
    ``anonymous``: in private memory, visible to no other process (a run that publishes
    nothing still has its one tick source)."""
    blob = catalog.to_json()
    offs = L.plan_layout(n_f64, n_i64, n_stats, len(blob), history_cap)
    opts = dict(n_f64=n_f64, n_i64=n_i64, n_stats=n_stats, history_cap=history_cap, n_end=catalog.n_end)
    if anonymous:
        mm = mmap.mmap(-1, offs["total_size"], mmap.MAP_SHARED, mmap.PROT_READ | mmap.PROT_WRITE)
        _init_header(mm, offs, blob, **opts)
        fd = os.open("/dev/null", os.O_RDONLY)  # a descriptor for flock; private memory needs no lock file
        return Database(name, fd, mm, owner=True, path=None)
    path = shm_path(name)
    _check_private_dir(os.path.dirname(path), create=True)
    if os.path.lexists(path):
        pid = 0
        try:
            fd, mm = _open_map(path, None)
            try:
                if len(mm) >= L.HEADER.itemsize and bytes(mm[:8]) == L.MAGIC:
                    hdr = np.ndarray((), dtype=L.HEADER, buffer=mm, offset=0)
                    pid = int(hdr["owner_pid"])
                    del hdr
            finally:
                mm.close()
                os.close(fd)
        except (OSError, ValueError, RtdbError):
            pid = 0  # not a database of ours: it is replaced (the folder is ours alone)
        if process_alive(pid) and pid != os.getpid():
            raise RtdbError(f"system '{name}' is already running (pid {pid}); stop it or choose another name "
                            "(--name)")
        try:
            os.unlink(path)  # stale: its run was killed
        except OSError as exc:
            raise RtdbError(f"{path}: a stale database cannot be removed ({exc.strerror}); remove it by hand") \
                from None
    tmp = f"{path}.{os.getpid()}.part"
    try:
        fd = os.open(tmp, os.O_CREAT | os.O_EXCL | os.O_RDWR | os.O_NOFOLLOW, 0o600)
    except OSError as exc:
        raise RtdbError(f"{tmp}: cannot create the database ({exc.strerror}); is {SHM_DIR} writable?") from None
    try:
        os.ftruncate(fd, offs["total_size"])
        mm = mmap.mmap(fd, offs["total_size"], mmap.MAP_SHARED, mmap.PROT_READ | mmap.PROT_WRITE)
        _init_header(mm, offs, blob, **opts)
        try:
            os.link(tmp, path)  # visible to clients only once complete; exclusive: one run per name
        except FileExistsError:
            raise RtdbError(f"system '{name}' is already running (started at the same moment); stop it or "
                            "choose another name (--name)") from None
        finally:
            os.unlink(tmp)
    except BaseException as exc:
        os.close(fd)
        if os.path.lexists(tmp):
            os.unlink(tmp)
        if isinstance(exc, OSError):
            raise RtdbError(f"{path}: cannot create the database ({exc.strerror}); free space in {SHM_DIR}") \
                from None
        raise
    db = Database(name, fd, mm, owner=True, path=path)
    atexit.register(db.close)
    return db


def attach(name: str) -> Database:
    """Attach to the database of the running system ``name`` (any local process)."""
    path = shm_path(name)
    _check_private_dir(os.path.dirname(path), create=False)
    if not os.path.lexists(path):
        running = list_systems()
        hint = f"running: {', '.join(running)}" if running else "no system is running"
        raise RtdbError(f"no running system named '{name}' ({hint})")
    try:
        fd, mm = _open_map(path, None)
    except RtdbError:
        raise
    except PermissionError:
        raise RtdbError(f"system '{name}': no permission to open {path} (it belongs to another user)") from None
    except (OSError, ValueError) as exc:
        raise RtdbError(f"system '{name}': cannot open {path} ({getattr(exc, 'strerror', None) or exc})") from None

    def refuse(msg):
        mm.close()
        os.close(fd)
        raise RtdbError(msg)

    if len(mm) < L.HEADER.itemsize or bytes(mm[:8]) != L.MAGIC:
        refuse(f"{path} is not an rtcosim database")
    hdr = np.ndarray((), dtype=L.HEADER, buffer=mm, offset=0)
    version, pid, total = int(hdr["layout_version"]), int(hdr["owner_pid"]), int(hdr["total_size"])
    del hdr
    if version != L.LAYOUT_VERSION:
        refuse(f"system '{name}' uses database layout version {version}, this rtcosim reads version "
               f"{L.LAYOUT_VERSION}; use the same rtcosim version as the run")
    if total != len(mm):
        refuse(f"{path}: the database is damaged (size {len(mm)}, header says {total}); restart the run")
    if not process_alive(pid):
        refuse(f"system '{name}' is stale: its run (pid {pid}) is gone; the next run reclaims it")
    return Database(name, fd, mm, owner=False, path=path)
