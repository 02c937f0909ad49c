"""A run: load a system, plan it, publish it in the RTDB, step it to the end, observe.

``run_plan`` owns the run's resources (the shared-memory database, the engine, the
observers) and releases them however the run ends: stop time, an FMU asking to
terminate (a clean end, not an error), a failing FMU (FmuCallError after the results
so far are saved), a missed deadline with ``on_overrun='stop'``, Ctrl-C or SIGTERM.

One run path: the coordinator's loop (``engine.coordinator.coordinate``) is the same
code whether the FMUs step in this process (``workers=0``) or in worker processes
(``workers=N``, the default 1, as on the command line: a crashing FMU cannot take the
caller down); there it runs in worker 0. Observers always read one tick source, the
RTDB's history ring (every run has a database, private memory when it is not
published), through ``engine.coordinator.Feeder``; they start after any fork. So a
run gives the same RunEnd, events and results in every layout.

Errors of the clean-up (an observer's on_end, an FMU's terminate) are collected and
raised after it (one, or ``RunErrors`` with all); none is dropped. When the run had
already failed they are added to its error as notes.
"""
from __future__ import annotations

import signal
import time
from dataclasses import dataclass, field

from orchestrator.engine.simulation import Engine, RunEnd
from orchestrator.errors import ConfigError, ObserverError, RtcosimError, combine
from orchestrator.fmi.description import STORE_STR
from orchestrator.catalog import catalog_of
from orchestrator.fmi.trace import prepare_trace
from orchestrator.plan import SystemPlan, build_plan
from orchestrator.results import CsvResult, select_signals
from rtdb.codec import tick_time

__all__ = ["RunOptions", "RunResult", "Observer", "ScenarioCheck", "load_plan", "run_system", "run_plan",
           "catalog_of", "check_run_outputs"]


@dataclass(frozen=True)
class RunOptions:
    stop_time: float | None = None
    step: float | None = None
    start_time: float | None = None
    params: dict = field(default_factory=dict)
    out_csv: str | None = None
    signals: tuple[str, ...] = ()
    every: int = 1
    realtime: bool = False
    rtf: float = 1.0  # real-time factor: 2.0 runs twice as fast as the wall clock
    on_overrun: str = "count"  # 'count' (and go on) or 'stop'
    rtdb: bool = True  # publish the run in shared memory for clients
    name: str | None = None  # database name (default: the system's name)
    workers: int = 1  # N >= 1: FMUs in N worker processes (crash isolation); 0: in this process
    cpus: tuple[int, ...] = ()  # CPUs to pin workers to (worker w -> cpus[w % len]); default: all allowed
    watchdog: float = 10.0  # seconds one FMU step may take before the FMU counts as hung (workers only)
    spin_us: float | None = None  # worker hand-off: spin this long, then sleep on a futex (None: by placement)
    rt_priority: int = 0  # workers: SCHED_FIFO priority (1..99) and locked memory; 0: normal scheduling
    # real time: spin through the whole period instead of sleeping until just before each
    # release (a core each; giving the CPU up between ticks costs the FMUs' caches, see
    # benchmarks/RESULTS.md, issue 14)
    busy_wait: bool = False
    profiles: tuple = ()  # input profiles (scenario, replay): (signal name, positions in ticks, values, hold[, force])
    fmi_trace: tuple[str, ...] = ()  # components whose FMI calls are traced ('*': all)
    fmi_trace_file: str | None = None  # where the trace goes (None: stderr)
    # how components are spread over workers: 'auto' (the previous run's step costs, else by
    # rate), 'rate', or 'measure' (step every FMU in a throw-away process first: asked for only)
    balance: str = "auto"
    solvers: dict = field(default_factory=dict)  # Model Exchange solver per component ('*': all): 'cvode', 'rk4:h=1e-4'
    remote: tuple[tuple[str, str], ...] = ()  # (component, host): a remote worker steps it (wins over the SSP's host)
    remote_zenoh_config: str | None = None  # zenoh json5 file for the links to remote workers (default: rtcosim's)


class Observer:
    """A read-only consumer of a run's ticks (a recorder, a CSV writer, a live plot).

    Call order, all from the run's thread, between chunks of ticks (never inside the
    tick loop, so an observer can be slow without holding up a step; the loop pauses
    only when the row buffer is full, so no tick is lost):

        on_start(db)                         once, after initialization and after any fork; db is the
                                             run's rtdb.Database (its catalog says what every column is)
        on_rows(ticks, f64, i64)             every recorded tick's store: arrays of rows
        on_events(events)                    client writes, overrides and commands applied (rtdb.Event list)
        on_end(end, stats)                   once: the RunEnd (None after a failure) and statistics

    ``every`` (ticks between rows) and ``wants_rows`` are read before on_start.
    """

    every: int = 1
    wants_rows: bool = True

    def on_start(self, db) -> None:
        pass

    def on_rows(self, ticks, f64, i64) -> None:
        pass

    def on_events(self, events) -> None:
        pass

    def on_end(self, end, stats) -> None:
        pass


class _CsvObserver(Observer):
    """--out results.csv: kept (renamed into place) however the run ends."""

    def __init__(self, path, plan, patterns, every):
        chosen = select_signals(plan, patterns)
        if patterns and not chosen:
            from orchestrator.errors import ConfigError

            raise ConfigError(f"--signals {' '.join(patterns)}: no signal of system '{plan.system.name}' matches; "
                              "`rtcosim info SYSTEM` lists them")
        self.result = CsvResult(path, plan, chosen)
        self.every = max(1, every)

    def on_rows(self, ticks, f64, i64):
        self.result.write(ticks, f64, i64)

    def on_end(self, end, stats):
        self.result.finish()


class ScenarioCheck(Observer):
    """Collects the signals a scenario's expectations name and evaluates them at the end."""

    def __init__(self, scenario, plan):
        from orchestrator.engine.scenario import evaluate, passes

        self._evaluate, self._passes = evaluate, passes
        self.scenario = scenario
        self.columns = {}
        for e in scenario.expect:
            try:
                sig = plan.signal(e.signal)
            except KeyError:
                from orchestrator.errors import ConfigError

                raise ConfigError(f"{scenario.file}: expect names signal '{e.signal}', which the system does "
                                  "not have") from None
            self.columns[e.signal] = sig
        self.plan = plan
        self.times, self.values = [], {name: [] for name in self.columns}
        self.results: list[tuple] = []

    def on_rows(self, ticks, f64, i64):
        t0, h = self.plan.start_time, self.plan.base_step
        self.times.extend(tick_time(t0, h, n) for n in ticks.tolist())
        for name, sig in self.columns.items():
            col = (f64 if sig.store == 0 else i64)[:, sig.slot]
            self.values[name].extend(col.tolist())

    def on_end(self, end, stats):
        if not self.times:
            return
        for e in self.scenario.expect:
            value = self._evaluate(e, self.times, self.values[e.signal])
            self.results.append((e, value, self._passes(e, value)))


@dataclass
class RunResult:
    plan: SystemPlan
    end: RunEnd
    ticks: int
    rows: int
    step_cost: dict
    wall_seconds: float
    final: dict  # name -> value of every signal at the end
    events: list
    stats: dict = field(default_factory=dict)
    notes: list = field(default_factory=list)


def check_run_outputs(plan: SystemPlan, outputs: dict, *, inputs: dict | None = None, out_csv: str | None = None,
                      signals=(), every: int = 1, force_size: bool = False) -> list[str]:
    """Before a run starts: every output (label -> path) may be written (orchestrator.outputs:
    a regular file or nothing, its folder existing), no two share a file and none is an input;
    ``out_csv``'s estimated size fits the free space of its file system (unless
    ``force_size``). Returns notes (a CSV above 1 GB); raises OutputError."""
    from orchestrator.outputs import check_csv_space, check_distinct, check_target

    for label, path in outputs.items():
        if path is not None:
            check_target(path, label)
    check_distinct(outputs, inputs)
    notes = []
    if out_csv and not plan.unbounded:
        columns = len(select_signals(plan, list(signals) or None))
        rows = plan.n_end // max(1, int(every)) + 1
        note = check_csv_space(out_csv, rows, columns, force=force_size)
        if note:
            notes.append(note)
    return notes


def load_plan(path: str, *, stop_time=None, step=None, start_time=None, params=None,
              require_stop: bool = True, allow_external: bool = False, solvers=None) -> SystemPlan:
    from orchestrator.ssp import load_system

    system = load_system(path, allow_external=allow_external)
    return build_plan(system, step=step, stop_time=stop_time, start_time=start_time, params=params,
                      require_stop=require_stop, solvers=solvers)




class _Terminate(Exception):
    pass


def _on_sigterm(signum, frame):
    raise _Terminate()


def run_plan(plan: SystemPlan, options: RunOptions = RunOptions(), *, on_chunk=None,
             observers: list[Observer] = ()) -> RunResult:
    """Run ``plan`` to its end; see the module docstring. ``on_chunk(engine)`` is called
    between chunks of ticks (one process only: a test's or script's hook)."""
    from rtdb import layout as L
    from rtdb.database import create

    if on_chunk is not None and options.workers:
        raise ConfigError("run_plan: on_chunk needs the FMUs in this process (workers=0); with workers, drive "
                          "the run through its database (rtdb.attach) instead")
    db = csv = engine = old_term = None
    observers = list(observers)
    started: list[Observer] = []
    errors: list[BaseException] = []
    result = None
    prepare_trace(options.fmi_trace, options.fmi_trace_file, plan.components)
    if not options.workers and (options.remote or any(c.host for c in plan.components)):
        raise ConfigError(f"{plan.system.file}: components on remote workers need worker processes; drop --workers 0")
    try:
        if _is_main_thread():
            old_term = signal.signal(signal.SIGTERM, _on_sigterm)
        if options.out_csv:
            csv = _CsvObserver(options.out_csv, plan, list(options.signals) or None, options.every)
            observers.insert(0, csv)
        db = create(options.name or plan.system.name, catalog_of(plan), n_f64=plan.n_f64, n_i64=plan.n_i64,
                    n_stats=1 + len(plan.components), anonymous=not (options.rtdb or options.workers))
        db.header["run_state"] = L.INITIALIZING
        if options.workers:
            from orchestrator.engine.workers import run_distributed

            end, wall, notes, feeder, strings = run_distributed(plan, options, db, observers, started, errors)
        else:
            end, wall, notes, feeder, strings, engine = _run_here(plan, options, db, observers, started, on_chunk)
        result = _result(plan, db, end, wall, feeder, csv, notes, strings)
        if options.workers:
            from orchestrator.engine.costs import remember_costs

            remember_costs(plan, db.stats_rows)  # balances the next run without stepping any FMU outside it
        _end_observers(started, end, result.stats, errors)
        db.header["run_state"] = L.STOPPED
    except _Terminate:
        _end_observers(started, None, {}, errors)
        raise KeyboardInterrupt from None
    except BaseException as exc:
        stats = _stats(plan, db.stats_rows) if db is not None and db.stats_rows is not None and db.intact else {}
        _end_observers(started, None, stats, errors)
        if db is not None and db.header is not None and db.intact:
            db.header["run_state"] = L.FAILED
        if isinstance(exc, RtcosimError):
            exc.stats = stats  # the statistics so far, for the report of a failed run
        for e in errors:  # the clean-up's own errors go with the run's error, never dropped
            exc.add_note(f"also: {e}")
        raise
    finally:
        if engine is not None:
            engine.close()
            errors.extend(engine.close_errors)
        if db is not None:
            db.close()
        if csv is not None:
            csv.result.finish()  # keep what was computed however the run ended
        if old_term is not None:
            signal.signal(signal.SIGTERM, old_term)
    failure = combine(errors)
    if failure is not None:  # the run itself went well; an end hook or terminate did not
        if isinstance(failure, RtcosimError):
            failure.stats = result.stats
        raise failure
    return result


def _run_here(plan, options, db, observers, started, on_chunk):
    """The FMUs step in this process: the coordinator's loop here, the observers fed
    between chunks from the same tick source as with workers (the RTDB history)."""
    from rtdb import layout as L
    from orchestrator.engine.coordinator import Feeder, coordinate
    from orchestrator.engine.realtime import attach_loop_to_rtdb

    def log(ev):
        db.log_event(ev.tick, L.KIND_CODES[ev.kind], db.signal(ev.name) if ev.name else None, ev.value)

    engine = Engine(plan, f64=db.work_f64, i64=db.work_i64, forced_f64=db.forced_f64, forced_i64=db.forced_i64,
                    stats=db.stats_rows, on_event=log, profiles=options.profiles, fmi_trace=options.fmi_trace,
                    fmi_trace_file=options.fmi_trace_file)
    try:
        engine.initialize()
        attach_loop_to_rtdb(engine, db)
        feeder = Feeder(db, observers)  # in one process every published row is final
        _start_observers(observers, db, started)

        def serve():
            feeder.feed()
            if on_chunk is not None:
                on_chunk(engine)

        t0 = time.perf_counter()
        try:
            end = coordinate(engine, db, options, serve=serve)
        finally:
            feeder.feed()
        wall = time.perf_counter() - t0
        strings = {s.name: engine.read(s.name) for s in plan.signals if s.store == STORE_STR}
    except BaseException as exc:
        engine.close()
        for e in engine.close_errors:  # the run's own error comes first; terminate's go with it
            exc.add_note(f"also: {e}")
        raise
    return end, wall, [], feeder, strings, engine


def _start_observers(observers, db, started) -> None:
    for o in observers:
        o.on_start(db)
        started.append(o)


def _result(plan, db, end, wall, feeder, csv, notes, strings) -> RunResult:
    snap = db.snapshot()
    final = {**snap.as_dict(), **strings}
    final = {s.name: final[s.name] for s in plan.signals if s.name in final}
    stats = _stats(plan, db.stats_rows)
    cost = {c.name: (int(r["count"]), int(r["last"]), int(r["max"]), int(r["sum"]))
            for c, r in zip(plan.components, db.stats_rows[1:])}
    return RunResult(plan, end, end.tick, csv.result.rows if csv else 0, cost, wall, final, list(feeder.events),
                     stats, list(notes))


def _end_observers(started: list, end, stats, errors: list) -> None:
    """on_end of every started observer, each once; their errors are collected."""
    while started:
        o = started.pop(0)
        try:
            o.on_end(end, stats)
        except Exception as exc:  # noqa: BLE001 - collected, re-raised after clean-up
            if isinstance(exc, RtcosimError):
                errors.append(exc)
            else:
                errors.append(ObserverError(type(o).__name__, f"observer {type(o).__name__} failed at the end of "
                                            f"the run: {type(exc).__name__}: {exc}"))


def _is_main_thread() -> bool:
    import threading

    return threading.current_thread() is threading.main_thread()


def _stats(plan, rows) -> dict:
    from rtdb.database import summarize

    names = ["tick"] + [c.name for c in plan.components]
    return {n: summarize(row) for n, row in zip(names, rows)}


def run_system(path: str, options: RunOptions = RunOptions()) -> RunResult:
    plan = load_plan(path, stop_time=options.stop_time, step=options.step, start_time=options.start_time,
                     params=options.params, solvers=options.solvers)
    return run_plan(plan, options)
