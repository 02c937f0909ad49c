"""The Bench: start (or attach to) a system and drive it like a test plan.

    from io_clients.bench import Bench

    with Bench("ssp_configs/vehicle.ssp", params={"chassis.vx0": 27.78, "powertrain.v0": 27.78}) as bench:
        bench.set("gear_selector", 2)                 # N
        bench.wait(0.5)                               # 0.5 s of simulation time: exactly 500 ticks
        bench.set("brake_pedal_force", "500 N")
        hit = bench.wait_until("vx < 0.1 km/h", timeout=10)
        print(hit.time, bench.get("distance", "m"))
        bench.trace("yaw_rate", 0.5, hit.time).assert_within("-0.01 rad/s", "0.01 rad/s")

How it runs. ``Bench(system)`` loads the system through ``orchestrator.api`` and runs it
in a thread of this process (the FMUs in a worker process: ``workers=1``, the default;
``workers=0`` steps them in the thread) with no stop time, published in the RTDB under a
unique name (``bench.name``: `rtcosim signals --system NAME` watches it). The run is
held at tick 0 before its first step and then driven with the RTDB's run control:

* as fast as possible (default): ``wait(s)`` is ``step(round(s/h))`` and returns when the
  run is paused again at exactly that tick; a script gives the same ticks, values and
  events on every machine.
* ``realtime=True`` (``rtf``): the run is paced (tick n at t0 + n*h/rtf on the wall
  clock) and goes on by itself; ``wait(s)`` returns once the run has passed that tick, so
  the wall clock follows the simulation time. The same script runs in both modes.

``wait_until(condition, timeout)`` checks the condition at every tick (from the trace,
the bench keeps every tick), returns the first tick time at which it held
(:class:`WaitResult`) and leaves the run at most ``resolution`` seconds (default 0.01)
later; ``timeout`` is simulation time too. A condition is a callable on a row
(``lambda s: s["vx"] < 0.1``: ``s[name]`` in the signal's unit, ``s.time``, ``s.tick``)
or a text: ``"vx < 0.1"``, ``"chassis.vx <= 5 km/h and abs_active == 1"``. A text is
evaluated over all the rows of a step at once (numpy over the columns); with ``workers=0``
the run's own thread checks each step's rows and queues the next step (``_Watch``), so a
``wait_until`` costs the script one wake-up, not one per step. A callable is called per row.

``Bench.attach(name)`` drives a system that is already running (``rtcosim run ...
--name NAME``): a paused run is stepped, a running one is followed on the wall clock;
the trace then starts when the bench attached.

Values: ``set``/``override`` take numbers in the signal's declared unit or text with a
unit (``"50 km/h"``, ``"3 bar"``, ``"90 deg"``: io_clients.bench.units); ``get(name,
unit)`` converts back. Writes take effect at the next tick boundary and are logged as
events (``bench.events()``) and in ``bench.log`` (``logging`` logger ``rtcosim.bench``).

Everything is a context manager whose ``close()`` is safe twice. Leaving a ``with Bench``
by an exception stops the system, closes its recordings (kept: the exception gets a
note naming them) and re-raises.
"""
from __future__ import annotations

import difflib
import fnmatch
import itertools
import logging
import math
import operator
import os
import re
import tempfile
import threading
import time
from dataclasses import dataclass, replace

import numpy as np

import rtdb
from io_clients.bench.errors import BenchError, CheckFailed
from io_clients.bench.trace import Trace, TraceStore
from io_clients.bench.units import convert, to_signal_unit
from orchestrator.api import Observer

__all__ = ["Bench", "WaitResult", "Recording", "ScenarioResult"]

log = logging.getLogger("rtcosim.bench")

_PARAMS = ("parameter", "calculatedParameter", "structuralParameter")
_COUNTER = itertools.count(1)
_POLL_S = 0.0005
_START_ATTEMPTS = 3
_OPS = {"<=": operator.le, ">=": operator.ge, "==": operator.eq, "!=": operator.ne, "<": operator.lt,
        ">": operator.gt}
_COND = re.compile(r"^\s*([A-Za-z_][\w.\[\]]*)\s*(<=|>=|==|!=|<|>)\s*(.+?)\s*$")


@dataclass(frozen=True)
class WaitResult:
    """Where a ``wait_until`` condition first held: ``tick`` and ``time`` [s] (exact)."""

    tick: int
    time: float


@dataclass(frozen=True)
class ScenarioResult:
    """One ``expect`` entry of a scenario: the value it checks and whether it passed."""

    expectation: object
    value: float
    passed: bool
    message: str = ""


class _Row:
    """One tick of the trace, for conditions: ``row["vx"]`` (signal's unit), ``.time``, ``.tick``."""

    __slots__ = ("_chunk", "_k", "tick", "time")

    def __init__(self, chunk, k):
        self._chunk, self._k = chunk, k
        self.tick = int(chunk.ticks[k])
        self.time = chunk.bench.catalog.time_of(self.tick)

    def __getitem__(self, name: str):
        return self._chunk.value(name, self._k)


class _Chunk:
    def __init__(self, bench, first: int, last: int):
        self.bench, self.first, self.last = bench, first, last
        self.ticks = None
        self._cols: dict = {}
        self._snap = None
        self._lo = self._hi = 0
        if bench._store.signals:
            self.ticks, self._lo, self._hi = bench._store.span(first, last)

    def column(self, name: str):
        """Every row's value of ``name`` (an array), or for a signal the bench does not
        trace (a parameter) its value now (one number, the same for every row)."""
        if name not in self._cols:
            if self.bench._store.has(name):
                self._cols[name] = self.bench._store.values(name, self._lo, self._hi)
            else:  # not traced (a parameter): the value now
                self.bench._signal(name)
                if self._snap is None:
                    self._snap = self.bench._db.snapshot()
                self._cols[name] = float(self._snap[name])
        return self._cols[name]

    def value(self, name: str, k: int):
        col = self.column(name)
        return col if isinstance(col, float) else float(col[k])


class _TextCondition:
    """A text condition compiled once: ``first(chunk)`` is the index of the first row of
    the chunk where it holds (None: no row), computed over the chunk's columns at once
    (numpy), never row by row; calling it on a row (``cond(row)``) gives that row's answer."""

    def __init__(self, alternatives):
        self.alternatives = alternatives  # [[(name, op, value), ...] joined by and, ...] joined by or

    def first(self, chunk) -> int | None:
        n = 0 if chunk.ticks is None else len(chunk.ticks)
        if n == 0:
            return None
        held = None
        for terms in self.alternatives:
            ok = None
            for name, op, value in terms:
                term = op(chunk.column(name), value)  # an array, or a bool for a parameter's one value
                ok = term if ok is None else ok & term
            held = ok if held is None else held | ok
        if np.ndim(held) == 0:  # only parameters: one answer for every row
            return 0 if held else None
        k = int(np.argmax(held))
        return k if held[k] else None

    def __call__(self, row) -> bool:
        return any(all(op(float(row[name]), value) for name, op, value in terms) for terms in self.alternatives)


def _compile_condition(text: str, bench) -> _TextCondition:
    """'vx < 0.1 km/h and abs_active == 1' -> a _TextCondition (and binds tighter than or)."""
    alternatives = []
    for alt in re.split(r"\s+or\s+", text.strip()):
        terms = []
        for term in re.split(r"\s+and\s+", alt):
            m = _COND.match(term)
            if not m:
                raise BenchError(f"condition {text!r}: write 'signal < value [unit]' (operators < <= > >= == !=, "
                                 "joined by and/or)")
            name, op, rhs = m.groups()
            sig = bench._signal(name)
            low = rhs.strip().lower()
            value = 1.0 if low == "true" else 0.0 if low == "false" else float(to_signal_unit(rhs, sig.unit,
                                                                                            signal=name))
            terms.append((name, _OPS[op], value))
        alternatives.append(terms)
    return _TextCondition(alternatives)


class _Watch:
    """A text ``wait_until`` driven from the run's own thread (a bench whose FMUs step in
    this process, held, not real time): the rows of each step of ``chunk`` ticks are checked
    as the feed delivers them, between the coordinator's chunks, and the next step is queued
    from there when the condition did not hold. The script's thread waits once per
    ``wait_until``, not once per chunk, and the ticks stepped are those of the loop in
    ``Bench.wait_until`` (the same steps, the same pause: the same results)."""

    def __init__(self, bench, cond, checked: int, upto: int, end: int, chunk: int):
        self.bench, self.cond, self.end, self.chunk = bench, cond, end, chunk
        self.checked, self.upto = checked, upto  # rows up to checked are checked; the step in flight ends at upto
        self.hit = None  # (tick) where the condition held
        self.error = None
        self.done = threading.Event()

    def start(self, steps: int) -> None:
        self.bench._db.step(steps)  # rows of the step arrive in fed(), in the run's thread

    def fed(self) -> None:
        """In the run's thread, after rows reached the trace (never raises: an error ends the watch)."""
        if self.done.is_set():
            return
        try:
            bench = self.bench
            if bench._store.last_tick < self.upto - 1:
                return  # the step in flight has not delivered all its rows yet
            rows = _Chunk(bench, self.checked + 1, self.upto - 1)
            k = self.cond.first(rows)
            if k is not None:
                self.hit = int(rows.ticks[k])
                self.done.set()
                return
            self.checked = self.upto - 1
            if self.upto >= self.end:
                self.done.set()
                return
            nxt = min(self.end, self.upto + self.chunk)
            bench._db.step(nxt - self.upto)  # taken at this chunk's end: the run goes on without a pause
            self.upto = nxt
        except BaseException as exc:  # noqa: BLE001 - reported in the script's thread
            self.error = exc
            self.done.set()


class _Feed(Observer):
    """The bench's observer of its own run: every tick to the trace and the recordings."""

    wants_rows = True
    every = 1

    def __init__(self, bench):
        self.bench = bench

    def on_start(self, db):
        try:
            self.bench._hold(db)  # before the first step: the coordinator serves it at tick 0
        finally:
            self.bench._started.set()

    def on_rows(self, ticks, f64, i64):
        self.bench._rows(ticks, f64, i64)

    def on_events(self, events):
        self.bench._events_in(events)

    def on_end(self, end, stats):
        self.bench._end = end


class Recording:
    """An MCAP recording of the bench's system from now on (``bench.record(path)``),
    written by io_clients.recording's writer from the bench's lossless feed; Foxglove
    and ``rtcosim plot|export`` read it. ``close()`` (safe twice) finishes the file;
    the bench closes it when the run ends or the bench closes, however that happens."""

    def __init__(self, bench, path: str, signals=None):
        from io_clients.recording.errors import RecordingError
        from io_clients.recording.recorder import RecordingWriter, catalog_metadata, select_recorded, system_attachment

        self.path = os.path.abspath(path)
        folder = os.path.dirname(self.path)
        if not os.path.isdir(folder):
            raise BenchError(f"record {path}: folder {folder} does not exist; create it first")
        cat = bench.catalog
        try:
            sigs = select_recorded(cat, ([signals] if isinstance(signals, str) else list(signals)) if signals else None)
        except RecordingError:
            raise BenchError(f"record {path}: no signal matches {signals}; bench.signals() lists them") from None
        sysfile = cat.file or ""
        meta = {**catalog_metadata(cat), "source": "bench", "database": bench.name}
        self._writer = RecordingWriter(self.path, sigs, system=cat.system, t0=cat.start_time, h=cat.base_step,
                                       metadata=meta, attachment=system_attachment(sysfile))
        self._bench = bench
        self._lock = threading.Lock()
        self.closed = False
        self.error: BaseException | None = None

    def _add(self, ticks, f64, i64):
        with self._lock:
            if not self.closed:
                self._writer.add_rows(ticks, f64, i64)

    def _add_events(self, events):
        with self._lock:
            if not self.closed:
                self._writer.add_events(events)

    @property
    def rows(self) -> int:
        return self._writer.rows

    def close(self, reason: str = "closed by the bench") -> None:
        with self._lock:
            if self.closed:
                return
            self.closed = True
            end = self._bench._end
            info = {"end_reason": getattr(end, "reason", None) or reason, "end_tick": self._writer.last_tick}
            try:
                self._writer.close(info)
            except Exception as exc:  # noqa: BLE001 - reported, the file keeps what was written
                self.error = exc
                log.error("recording %s not closed properly: %s", self.path, exc)
        self._bench._recordings_closed(self)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


class Bench:
    """A system on the bench; see the module docstring.

    ``Bench(system, *, params=None, scenario=None, realtime=False, rtf=1.0, workers=1,
    name=None, trace=None, record=None, out_dir=None, resolution=0.01)``:
    ``params`` {"comp.var": value} before initialization; ``stimuli`` {signal: stimulus}
    (io_clients.bench.stimuli: step, ramp, sine, chirp, table, replay; compiled into the
    tick loop); ``scenario`` a scenario file
    (its parameters, input profiles and checks: :meth:`run_scenario`); ``trace`` glob
    patterns of the signals to keep every tick of (default: every published signal but
    the parameters); ``record`` an MCAP file recording from tick 0; ``out_dir`` where
    plots of failed checks go (default: next to ``record``, or a temporary folder).
    """

    def __init__(self, system: str, *, params: dict | None = None, scenario: str | None = None,
                 realtime: bool = False, rtf: float = 1.0, workers: int = 1, name: str | None = None,
                 trace=None, record: str | None = None, out_dir: str | None = None, resolution: float = 0.01,
                 stimuli: dict | None = None, start_timeout: float = 120.0):
        self._init_common(out_dir or (os.path.dirname(os.path.abspath(record)) if record else None), resolution)
        from orchestrator.api import RunOptions, load_plan, load_scenario, run_plan

        self.system = str(system)
        self.owned = True
        self.scenario = load_scenario(str(scenario)) if scenario else None
        merged = dict(params or {})
        if self.scenario is not None:
            merged = {**self.scenario.initial_inputs(), **dict(self.scenario.initial), **merged}
        self.name = name or f"bench-{os.getpid()}-{next(_COUNTER)}"
        plan = load_plan(self.system, stop_time=math.inf, params=merged)
        profiles = ()
        if self.scenario is not None:
            profiles = tuple((sig.name, tuple(pos), tuple(vals), hold)
                             for sig, pos, vals, hold in self.scenario.profiles(plan))
        if stimuli:
            from io_clients.bench.stimuli import profiles_of

            more, initial = profiles_of(stimuli, plan)
            twice = sorted({p[0] for p in profiles} & {p[0] for p in more})
            if twice:
                raise BenchError(f"stimuli: {', '.join(twice)} already follow the scenario's inputs; drive each "
                                 "signal once")
            profiles += more
            initial = {k: v for k, v in initial.items() if k not in (params or {})}
            if initial:  # a stimulus' first value is its input's value in initialization too
                merged = {**merged, **initial}
                plan = load_plan(self.system, stop_time=math.inf, params=merged)
        self.realtime, self.rtf = bool(realtime), float(rtf)
        if self.realtime and not self.rtf > 0:
            raise BenchError(f"Bench({system}): rtf {rtf!r} must be > 0 in real time")
        self._in_thread = workers == 0
        options = RunOptions(stop_time=math.inf, params=merged, name=self.name, workers=workers,
                             realtime=self.realtime, rtf=self.rtf if self.realtime else 1.0, profiles=profiles)
        from orchestrator.api import catalog_of

        self.catalog = catalog_of(plan)
        extra = [e.signal for e in self.scenario.expect] if self.scenario else ()
        self._feed = _Feed(self)
        base = self.name
        for attempt in range(_START_ATTEMPTS):
            if attempt:
                self.name = f"{base}-{attempt + 1}"
                options = replace(options, name=self.name)
            self._make_store(trace, extra=extra)
            if record:
                self._recordings.append(Recording(self, record))
            self._launch(plan, options, run_plan, start_timeout)
            if self.start_tick == 0:
                break
            # the run took its first steps before the pause reached it (a loaded machine):
            # start again, so that times and profiles line up with tick 0
            log.warning("%s: the run passed tick %d before the bench held it; starting again", self.name,
                        self.start_tick)
            self._shut(discard=True)
        else:
            self.close()
            raise BenchError(f"{system}: the run could not be held at tick 0 in {_START_ATTEMPTS} starts "
                             "(machine overloaded?); try workers=0")
        self._say(f"started {self.system} as '{self.name}'" + (f" with scenario {scenario}" if scenario else "")
                  + (f", real time x{self.rtf:g}" if self.realtime else ", as fast as possible"))
        if self.realtime:
            self._db.resume()

    def _launch(self, plan, options, run_plan, start_timeout) -> None:
        """Start the run in a thread and hold it at its first tick boundary (the pause is
        queued as soon as the database exists, and again when the observers start)."""
        self._started = threading.Event()
        self._done = threading.Event()
        self._held = False
        self._end = None
        self._events = []
        self._error, self._error_raised, self._result = None, False, None

        def run():
            try:
                self._result = run_plan(plan, options, observers=[self._feed])
            except BaseException as exc:  # noqa: BLE001 - re-raised in the bench's thread
                self._error = exc
            finally:
                self._started.set()
                self._done.set()

        self._thread = threading.Thread(target=run, name=f"rtcosim-bench-{self.name}", daemon=True)
        self._thread.start()
        try:
            deadline = time.monotonic() + start_timeout
            while self._db is None and not self._done.is_set():
                try:
                    self._db = rtdb.attach(self.name)
                except rtdb.RtdbError:
                    if time.monotonic() > deadline:
                        raise BenchError(f"{self.system}: the run did not start within {start_timeout} s") from None
                    time.sleep(0.0002)
            if self._db is not None:
                self._hold(self._db)
            if not self._started.wait(max(0.0, deadline - time.monotonic())):
                raise BenchError(f"{self.system}: the run did not start within {start_timeout} s")
            self._raise_run_error()
            self._db.wait_state("paused", "stopped", "failed", timeout=start_timeout)
            self._raise_run_error()
            self.start_tick = self._db.tick
        except BaseException:
            self.close()
            raise

    def _hold(self, db) -> None:
        """Queue the pause that holds the run at tick 0, once (either thread may come first)."""
        with self._lock:
            if self._held:
                return
            self._held = True
        db.pause()

    def _shut(self, *, discard: bool = False) -> None:
        """Stop and forget one started run (a start that passed tick 0)."""
        try:
            if self._db is not None and self._db.state not in ("stopped", "failed"):
                self._db.stop()
        except rtdb.RtdbError:
            pass
        self._thread.join(60)
        with self._lock:
            recs, self._recordings = list(self._recordings), []
        for r in recs:
            r.close()
            if discard:
                try:
                    os.unlink(r.path)
                except OSError:
                    pass
        with self._lock:
            self._all_recordings = [p for p in self._all_recordings if p not in {r.path for r in recs}]
        if self._db is not None:
            self._db.close()
            self._db = None

    # ------------------------------------------------------------------ construction helpers
    def _init_common(self, out_dir, resolution):
        self._closed = False
        self._db = None
        self._thread = None
        self._poller = None
        self._end = None
        self._done = threading.Event()
        self._lock = threading.Lock()
        self._fed = threading.Condition()  # notified whenever rows reach the trace
        self._watch = None  # a wait_until the run's own thread drives (_Watch), while one lasts
        self._in_thread = False  # the bench's run steps its FMUs in this process: rows come at chunk ends
        self._recordings: list[Recording] = []
        self._all_recordings: list[str] = []
        self._held = False
        self._events: list = []
        self.log: list[str] = []
        self.scenario = None
        self.start_tick = 0
        self._out_dir = out_dir
        self._resolution = float(resolution)
        self._plot_counter = [0]
        self._error = None
        self._error_raised = False
        self._result = None

    def _make_store(self, patterns, extra=()):
        cat = self.catalog
        if patterns:
            pats = [patterns] if isinstance(patterns, str) else list(patterns)
            names = [s.name for s in cat.published if any(fnmatch.fnmatchcase(s.name, p) for p in pats)]
            if not names:
                raise BenchError(f"trace={pats}: no published signal of '{cat.system}' matches")
        else:
            names = [s.name for s in cat.published if s.causality not in _PARAMS]
        names += [n for n in extra if n not in names and cat.has(n) and cat.signal(n).published]
        self._store = TraceStore(cat, names)

    @classmethod
    def attach(cls, name: str, *, trace=None, out_dir: str | None = None, resolution: float = 0.01,
               keep_off_realtime: bool = False) -> "Bench":
        """Drive a system already running under ``name`` (rtcosim run ... --name NAME).
        ``keep_off_realtime``: while attached, this process (every thread) keeps off the
        CPUs of the run's real-time workers (rtdb.cpus), as the CLI clients do; its CPU
        set comes back at close()."""
        self = cls.__new__(cls)
        self._init_common(out_dir, resolution)
        self.owned = False
        self.name = name
        self.system = name
        try:
            self._db = rtdb.attach(name)
        except rtdb.RtdbError as exc:
            raise BenchError(f"attach {name}: {exc}") from None
        if keep_off_realtime:
            from rtdb.cpus import keep_off_realtime as keep_off

            keep_off(self._db)
        self.catalog = self._db.catalog
        self.realtime = self._db.state == "running"
        self.rtf = self._db.rtf
        self._make_store(trace)
        self.start_tick = self._db.tick
        self._stop_poll = threading.Event()
        self._poller = threading.Thread(target=self._poll, name=f"rtcosim-bench-poll-{name}", daemon=True)
        self._poller.start()
        self._say(f"attached to '{name}' at tick {self.start_tick} ({self._db.state})")
        return self

    def _poll(self):
        db = self._db
        next_row = int(db.header["history_head"])
        ev_head = int(db.header["event_head"])
        try:
            while True:
                rows, next_row, lost = db.history_since(next_row)
                if lost:
                    log.warning("%s: the bench fell behind, %d ticks lost from its trace", self.name, lost)
                if len(rows):
                    ticks, f, i = db.split_row(rows)
                    self._rows(ticks, f, i)
                head = int(db.header["event_head"])
                if head != ev_head:
                    evs = db.events()
                    self._events_in(evs[len(evs) - min(len(evs), head - ev_head):])
                    ev_head = head
                if self._stop_poll.is_set() or (db.state in ("stopped", "failed") and
                                                next_row >= int(db.header["history_head"])):
                    break
                # sleep in the kernel until the next tick is published (no polling); the
                # bound lets events of a held run and the stop request through
                db.wait_for_tick(int(db.header["snap_tick"]), timeout=0.01)
        except Exception as exc:  # noqa: BLE001 - the database went away: the bench says so on its next call
            self._error = exc
        finally:
            self._done.set()

    # ------------------------------------------------------------------ feed (run thread)
    def _rows(self, ticks, f64, i64):
        self._store.add(ticks, f64, i64)
        with self._lock:
            recs = list(self._recordings)
        for r in recs:
            r._add(ticks, f64, i64)
        watch = self._watch
        if watch is not None:
            watch.fed()
        with self._fed:  # wakes a test thread blocked in _await_tick
            self._fed.notify_all()

    def _events_in(self, events):
        self._events.extend(events)
        with self._lock:
            recs = list(self._recordings)
        for r in recs:
            r._add_events(events)

    def _recordings_closed(self, rec):
        with self._lock:
            if rec in self._recordings:
                self._recordings.remove(rec)
            if rec.path not in self._all_recordings:
                self._all_recordings.append(rec.path)

    # ------------------------------------------------------------------ helpers
    def _say(self, text: str) -> None:
        line = f"[t={self.time:.6g} s] {text}" if self._db is not None else text
        self.log.append(line)
        log.info("%s: %s", self.name, line)

    def _signal(self, name: str):
        if not self.catalog.has(name):
            close = difflib.get_close_matches(name, [s.name for s in self.catalog.signals], n=3)
            hint = f"; did you mean {', '.join(close)}?" if close else "; bench.signals() lists them"
            raise BenchError(f"system '{self.catalog.system}' has no signal '{name}'{hint}")
        return self.catalog.signal(name)

    def _live(self):
        if self._closed:
            raise BenchError(f"bench '{self.name}' is closed")
        self._raise_run_error()
        return self._db

    def _raise_run_error(self):
        if self._error is not None and not self._error_raised:
            self._error_raised = True
            err = self._error
            if isinstance(err, rtdb.RtcosimError):
                raise err
            raise BenchError(f"bench '{self.name}': the run failed: {type(err).__name__}: {err}") from err

    def _check_running(self, what: str):
        db = self._live()
        state = db.state
        if state in ("stopped", "failed"):
            self._done.wait(5)
            self._raise_run_error()
            raise BenchError(f"bench '{self.name}': cannot {what}: the system is {state} (at t={self.time:g} s)")
        return db

    @property
    def base_step(self) -> float:
        return self.catalog.base_step

    @property
    def tick(self) -> int:
        return self._live().tick

    @property
    def time(self) -> float:
        """Simulation time [s] of the last committed tick (exact)."""
        return self.catalog.time_of(self._db.tick)

    @property
    def state(self) -> str:
        return self._live().state

    @property
    def plot_dir(self) -> str:
        if self._out_dir is None:
            self._out_dir = tempfile.mkdtemp(prefix=f"rtcosim-bench-{self.name}-")
        return self._out_dir

    @property
    def recordings(self) -> list[str]:
        """Paths of every recording this bench wrote or is writing."""
        with self._lock:
            return list(self._all_recordings) + [r.path for r in self._recordings if r.path not in
                                                 self._all_recordings]

    def signals(self, pattern: str = "*") -> list[str]:
        return [s.name for s in self.catalog.signals if fnmatch.fnmatchcase(s.name, pattern)]

    # ------------------------------------------------------------------ values
    def get(self, name: str, unit: str | None = None):
        """The signal's value at the last committed tick, in its unit (or in ``unit``)."""
        sig = self._signal(name)
        value = self._live().snapshot()[name]
        if unit is not None:
            return convert(float(value), sig.unit, unit, where=f"{name} in {unit}")
        return value

    def snapshot(self):
        return self._live().snapshot()

    def _value(self, name: str, value):
        sig = self._signal(name)
        if sig.type == "Boolean":
            if isinstance(value, str):
                low = value.strip().lower()
                if low not in ("true", "false", "on", "off", "1", "0"):
                    raise BenchError(f"{name}: {value!r} is not a Boolean (true/false)")
                return low in ("true", "on", "1")
            return bool(value)
        v = to_signal_unit(value, sig.unit, signal=name)
        if sig.store == 1:
            if float(v) != round(float(v)):
                raise BenchError(f"{name} is an {sig.type} signal; {value!r} is not a whole number")
            return int(round(float(v)))
        return float(v)

    def set(self, name: str, value) -> None:
        """Write a system input, an unconnected input or a tunable parameter at the next
        tick boundary: ``bench.set("brake_pedal_force", "500 N")``."""
        db = self._check_running(f"set {name}")
        v = self._value(name, value)
        try:
            db.write(name, v)
        except rtdb.RtdbError as exc:
            raise BenchError(str(exc)) from None
        self._say(f"set {name} = {value!r}" + (f" ({v!r} {self.catalog.signal(name).unit or ''})".rstrip()
                                                if isinstance(value, str) else ""))

    def override(self, name: str, value) -> None:
        """Force any published signal (a stuck sensor, a cut wire) until released."""
        db = self._check_running(f"override {name}")
        v = self._value(name, value)
        try:
            db.override(name, v)
        except rtdb.RtdbError as exc:
            raise BenchError(str(exc)) from None
        self._say(f"override {name} = {value!r}")

    def release(self, name: str) -> None:
        db = self._check_running(f"release {name}")
        self._signal(name)
        db.release(name)
        self._say(f"release {name}")

    def events(self) -> list:
        """Writes, overrides, releases and run-control commands applied, with their ticks (rtdb.Event)."""
        return self._live().events()

    # ------------------------------------------------------------------ run control
    def pause(self) -> None:
        db = self._check_running("pause")
        db.pause()
        db.wait_state("paused", "stopped", "failed")
        self.realtime = False
        self._say("pause")

    def resume(self, rtf: float | None = None) -> None:
        """Go on in real time (at ``rtf``, default the bench's) until paused."""
        db = self._check_running("resume")
        if rtf is not None:
            self.rtf = float(rtf)
        if self.rtf > 0 and db.rtf != self.rtf:
            db.set_rtf(self.rtf)
        db.resume()
        db.wait_state("running", "stopped", "failed")
        self.realtime = True
        self._say(f"resume x{self.rtf:g}")

    def step(self, n: int = 1) -> int:
        """Run exactly ``n`` ticks (from a pause) and hold; returns the tick reached."""
        if not isinstance(n, int) or isinstance(n, bool) or n < 1:
            raise BenchError(f"bench '{self.name}': step takes a whole number of ticks >= 1, not {n!r}")
        db = self._check_running("step")
        if self._settled_state(db) == "running":
            raise BenchError(f"bench '{self.name}': step needs a paused run (it runs in real time); pause() first")
        target = db.tick + n
        db.step(n)
        self._await_tick(target)
        return target

    def stop(self) -> None:
        """End the run at the next tick boundary (recordings are finished)."""
        if self._db is None or self._db.state in ("stopped", "failed"):
            return
        try:
            self._db.stop()
        except rtdb.RtdbError:
            return
        self._say("stop")
        self._done.wait(30) if self.owned else self._db.wait_state("stopped", "failed", timeout=30)

    def set_rtf(self, factor: float) -> None:
        self._check_running("set_rtf").set_rtf(factor)
        self.rtf = float(factor)

    def _await_tick(self, target: int, *, wall_timeout: float | None = None) -> None:
        """Until the run has committed tick ``target`` and the trace holds every row
        before it (tick n's row is published when tick n starts: while the run is held
        at n, the last row, the snapshot and ``get`` are those of n - 1)."""
        db = self._db
        h = self.catalog.base_step
        if wall_timeout is None:
            ahead = max(0, target - db.tick) * h
            wall_timeout = 60.0 + (ahead / self.rtf * 1.5 if self.realtime and self.rtf > 0 else ahead * 10)
        deadline = time.monotonic() + wall_timeout
        while db.tick < target or self._store.last_tick < target - 1:
            if db.state in ("stopped", "failed") and (db.tick < target or self._done.is_set()):
                self._done.wait(5)
                if self._store.last_tick >= target - 1 and db.tick >= target:
                    return
                self._raise_run_error()
                raise BenchError(f"bench '{self.name}': the system {db.state} at t={self.time:g} s, before "
                                 f"t={self.catalog.time_of(target):g} s")
            if self._error is not None:
                self._raise_run_error()
            if time.monotonic() > deadline:
                raise BenchError(f"bench '{self.name}': tick {target} not reached within {wall_timeout:.0f} s of "
                                 f"wall time (at tick {db.tick}); the system is {db.state}")
            with self._fed:  # blocked until the feed brings rows (bounded: the commit may come first)
                if self._store.last_tick < target - 1 or db.tick < target:
                    self._fed.wait(_POLL_S)

    def _ticks(self, seconds: float, what: str) -> int:
        h = self.catalog.base_step
        n = round(float(seconds) / h)
        if n < 0 or not math.isfinite(float(seconds)):
            raise BenchError(f"bench '{self.name}': {what} {seconds!r} s: give a time >= 0")
        return n

    def _settled_state(self, db) -> str:
        """The run's state; while the bench holds it (not real time), once the last step's
        budget is spent: the run publishes its last tick a moment before it says 'paused',
        and a step sent in that moment would be taken for a step of a running system."""
        if self.realtime:
            return db.state
        return db.wait_state("paused", "stopped", "failed", timeout=60.0)

    def _advance_to(self, target: int) -> int:
        """On to tick ``target``: stepped when the bench holds the run, followed when it
        goes on by itself (real time)."""
        db = self._check_running("wait")
        now = db.tick
        if target > now:
            state = self._settled_state(db)
            if state == "paused" and not self.realtime:
                db.step(target - now)
            elif state == "paused":  # real time, but held by someone else: go on
                db.resume()
        self._await_tick(target)
        return target

    def wait(self, seconds) -> float:
        """Let ``seconds`` of simulation time pass (exactly round(seconds/h) ticks; in
        real time the wall clock follows). Text with a time unit works: ``"250 ms"``.
        Returns the simulation time reached."""
        if isinstance(seconds, str):
            seconds = to_signal_unit(seconds, "s", signal="wait")
        target = self._advance_to(self._live().tick + self._ticks(seconds, "wait"))
        return self.catalog.time_of(target)

    def wait_until(self, condition, timeout: float, *, resolution: float | None = None) -> WaitResult:
        """Run until ``condition`` holds at a tick (checked at every tick), at most
        ``timeout`` seconds of simulation time; see the module docstring. BenchError
        naming the condition when it never held."""
        cond = _compile_condition(condition, self) if isinstance(condition, str) else condition
        label = condition if isinstance(condition, str) else getattr(condition, "__name__", "condition")
        start = self._check_running("wait_until").tick
        end = start + self._ticks(timeout, "timeout")
        chunk = max(1, round((self._resolution if resolution is None else resolution) / self.catalog.base_step))
        self._await_tick(start)
        checked = start - 2  # rows up to here are checked; the last published one (start - 1) first
        upto = start
        if (isinstance(cond, _TextCondition) and self.owned and self._in_thread and not self.realtime
                and start < end):
            k = cond.first(_Chunk(self, checked + 1, upto - 1))
            if k is None:
                hit = self._watched_until(cond, label, timeout, start, end, chunk)
                if hit is not None:
                    return hit
        while True:
            rows = _Chunk(self, checked + 1, upto - 1)
            if isinstance(cond, _TextCondition):  # over the chunk's columns at once
                k = cond.first(rows)
            else:  # a callable: row by row
                k = next((k for k in range(0 if rows.ticks is None else len(rows.ticks)) if cond(_Row(rows, k))),
                         None)
            if k is not None:
                row = _Row(rows, k)
                hit = WaitResult(row.tick, row.time)
                self._say(f"wait_until {label}: held at t={hit.time:.6g} s")
                return hit
            checked = upto - 1
            if upto >= end:
                break
            upto = self._advance_to(min(end, upto + chunk))
        now = self.snapshot()
        shown = ", ".join(f"{n}={now[n]:.6g}" for n in _names_in(label, self.catalog))
        raise BenchError(f"bench '{self.name}': {label!r} did not hold within {timeout:g} s of simulation time "
                         f"(t={self.catalog.time_of(max(0, start - 1)):g}..{self.catalog.time_of(max(0, checked)):g} s)"
                         + (f"; now {shown}" if shown else ""))

    def _watched_until(self, cond, label, timeout, start, end, chunk) -> WaitResult | None:
        """wait_until's loop run from the run's thread (_Watch): the same steps, checked there.
        None when the run is not held (another client resumed it): the caller's loop follows it."""
        db = self._check_running("wait_until")
        upto = min(end, start + chunk)
        watch = _Watch(self, cond, start - 1, upto, end, chunk)
        if self._settled_state(db) != "paused":
            return None
        self._watch = watch
        try:
            watch.start(upto - start)
            while not watch.done.wait(0.05):
                if self._error is not None or self._done.is_set() or db.state in ("stopped", "failed"):
                    break
        finally:
            self._watch = None
        if watch.error is not None:
            raise watch.error
        if not watch.done.is_set():
            self._await_tick(watch.upto)  # raises what ended the run
        if watch.hit is not None:
            hit = WaitResult(watch.hit, self.catalog.time_of(watch.hit))
            self._say(f"wait_until {label}: held at t={hit.time:.6g} s")
            return hit
        now = self.snapshot()
        shown = ", ".join(f"{n}={now[n]:.6g}" for n in _names_in(label, self.catalog))
        raise BenchError(f"bench '{self.name}': {label!r} did not hold within {timeout:g} s of simulation time "
                         f"(t={self.catalog.time_of(max(0, start - 1)):g}..{self.catalog.time_of(max(0, watch.checked)):g} s)"
                         + (f"; now {shown}" if shown else ""))

    # ------------------------------------------------------------------ traces, checks, scenario
    def trace(self, name: str, start: float | None = None, end: float | None = None) -> Trace:
        """Every tick of ``name`` from ``start`` to ``end`` [s] (default: all the bench kept)."""
        sig = self._signal(name)
        if not self._store.has(name):
            raise BenchError(f"'{name}' is not traced; start the bench with trace=[..., '{name}'] "
                             "(parameters are not traced by default)")
        cat = self.catalog
        h, t0 = cat.base_step, cat.start_time
        lo = None if start is None else math.ceil((start - t0) / h - 1e-9)
        hi = None if end is None else math.floor((end - t0) / h + 1e-9)
        ticks, v = self._store.column(name, lo, hi)
        t = _tick_times(cat, ticks)
        window = (start if start is not None else (t[0] if len(t) else None),
                  end if end is not None else (t[-1] if len(t) else None))
        return Trace(name, sig.unit, ticks, t, v, window=window, plot_dir=lambda: self.plot_dir,
                     counter=self._plot_counter)

    def run_scenario(self, path: str | None = None, *, check: bool = True) -> list[ScenarioResult]:
        """Run the bench's scenario (``Bench(system, scenario=path)``: its profiles drive
        the inputs from tick 0) to its stop time and evaluate its ``expect`` list with the
        trace assertions (``Trace.assert_stat``). ``check``: raise CheckFailed naming every
        failed entry (each with its plot); otherwise return the results."""
        sc = self.scenario
        if sc is None or (path is not None and os.path.abspath(path) != os.path.abspath(sc.file)):
            raise BenchError(f"run_scenario({path or ''}): start the bench with Bench(system, scenario="
                             f"{path or 'FILE'!r}); the profiles are compiled into the tick loop at the start")
        if self.start_tick != 0:
            raise BenchError(f"{sc.file}: the run passed tick {self.start_tick} before the bench held it; the "
                             "scenario's times would not line up")
        if sc.stop_time is not None and self.time < sc.stop_time:
            self.wait(sc.stop_time - self.time)
        results, failures = [], []
        for e in sc.expect:
            opts = dict(e.options)
            kw = {("from_" if k == "from" else k): v for k, v in opts.items()}
            tr = self.trace(e.signal, None, sc.stop_time)
            try:
                value = tr.assert_stat(e.stat, min=e.min, max=e.max, note=e.note, **kw)
                results.append(ScenarioResult(e, value, True))
            except CheckFailed as exc:
                from orchestrator.api import evaluate_expectation

                results.append(ScenarioResult(e, evaluate_expectation(e, tr.t, tr.v), False, str(exc)))
                failures.append(exc)
        self._say(f"scenario {sc.file}: {sum(r.passed for r in results)} of {len(results)} checks passed")
        if check and failures:
            msg = f"{sc.file}: {len(failures)} of {len(results)} checks failed: " + " | ".join(map(str, failures))
            raise CheckFailed(msg, signal=failures[0].signal, window=failures[0].window, worst=failures[0].worst,
                              plot=failures[0].plot)
        return results

    # ------------------------------------------------------------------ recording
    def record(self, path: str, *, signals=None) -> Recording:
        """Record the system from the next tick on into an MCAP file; a context manager:
        ``with bench.record("brake.mcap"): ...``. Kept however the bench ends."""
        self._live()
        rec = Recording(self, path, signals)
        with self._lock:
            self._recordings.append(rec)
        self._say(f"recording into {rec.path}")
        return rec

    # ------------------------------------------------------------------ life cycle
    def close(self) -> None:
        """Stop the system (if the bench started it), finish the recordings, detach.
        Safe to call twice. Raises the run's own error if it failed and nobody saw it."""
        if self._closed:
            return
        self._closed = True
        try:
            if self.owned and self._db is not None:
                try:
                    if self._db.state not in ("stopped", "failed"):
                        self._db.stop()
                except rtdb.RtdbError:
                    pass
            if self._thread is not None:
                self._thread.join(60)
            if self._poller is not None:
                self._stop_poll.set()
                self._poller.join(10)
        finally:
            with self._lock:
                recs = list(self._recordings)
            for r in recs:
                r.close()
            if self._db is not None:
                self._db.close()
        if self._error is not None and not self._error_raised and self.owned:
            self._error_raised = True
            raise self._error

    def __enter__(self):
        return self

    def __exit__(self, exc_type, exc, tb):
        try:
            self.close()
        except BaseException as close_exc:
            if exc is None:
                raise
            exc.add_note(f"also, closing the bench: {close_exc}")
        if exc is not None and self.recordings and isinstance(exc, BaseException):
            exc.add_note(f"bench '{self.name}' stopped; recording kept in {', '.join(self.recordings)}")
        return False

    def __repr__(self):
        state = "closed" if self._closed else (self._db.state if self._db is not None else "starting")
        return f"Bench({self.system!r}, name={self.name!r}, {state})"


def _tick_times(catalog, ticks):
    """Exact tick times t0 + n*h of an array of ticks, equal to ``catalog.time_of(n)``:
    with t0 = a/d and h = b/d from their shortest decimal texts, (a + n*b) / d is one
    correctly rounded division while a + n*b and d are exact in float64 (below 2**53);
    otherwise tick by tick."""
    import numpy as np
    from fractions import Fraction

    fa, fb = Fraction(repr(float(catalog.start_time))), Fraction(repr(float(catalog.base_step)))
    d = math.lcm(fa.denominator, fb.denominator)
    a, b = int(fa * d), int(fb * d)
    n = np.asarray(ticks, dtype=np.int64)
    if len(n) and d < 2**53 and max(abs(a + int(n.min()) * b), abs(a + int(n.max()) * b)) < 2**53:
        t = (a + n * b).astype(np.float64) / float(d)
        if t[0] == catalog.time_of(int(n[0])) and t[-1] == catalog.time_of(int(n[-1])):
            return t
    return np.array([catalog.time_of(int(k)) for k in n], dtype=float)


def _names_in(label, catalog) -> list[str]:
    if not isinstance(label, str):
        return []
    return [w for w in dict.fromkeys(re.findall(r"[A-Za-z_][\w.\[\]]*", label)) if catalog.has(w)]
