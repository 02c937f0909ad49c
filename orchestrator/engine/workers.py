"""FMUs in worker processes pinned to cores, supervised so a crashing FMU cannot take
the bench down.

Roles (libcosim's execution / algorithm split, across processes):

  supervisor (the process that called ``run_distributed``): owns the RTDB and the run's
      observers. It forks the workers, feeds the observers every tick from the RTDB's
      history ring (as a lossless consumer: the coordinator waits rather than overwrite a
      row it has not taken), watches the workers (exit, signal, per-step watchdog) and
      stops them all when one fails. It never steps an FMU.
  worker 0, the coordinator: steps its own FMUs and runs the tick protocol of
      tickloop.c (commits, transfers, snapshots, pacing, client writes).
  worker w > 0: steps its own FMUs, handing ticks over through shared memory.

Every worker instantiates only its own FMUs; initialization settles across all of
them (Engine._settle), so results are bit-identical to the single-process run for
any assignment of components to workers.

Hand-off: spin for ``spin_us`` then sleep on a futex (tickloop.c, wait_ge); chosen
from measurement (benchmarks/rtdb.py): a pure spin is fastest while every process has
a core of its own, and a trap as soon as processes outnumber cores. While the awaited
worker is in steps of known cost, the sleep ends shortly before they should end and the
spin starts again there (tickloop.c, wait_timeout_ns; benchmarks/parallel.py).
"""
from __future__ import annotations

import ctypes
import json
import mmap
import os
import shutil
import signal
import sys
import threading
import time
import traceback
from dataclasses import dataclass

import numpy as np

from orchestrator.engine import loop as native_loop
from orchestrator.engine.simulation import Engine, RunEnd, WorkerStopped, WriteEvent
from orchestrator.errors import ConfigError, RtcosimError, SimulationError
from orchestrator.fmi.slave import set_extraction_root
from orchestrator.tempdirs import make_dir
from orchestrator.native import TICKLOOP as TL
from orchestrator.plan import SystemPlan
from rtdb.codec import tick_time
from rtdb.cpus import set_process_cpus

__all__ = ["assign_workers", "run_distributed", "RemoteError"]

MAX_WORKERS = TL.MAX_WORKERS
DEFAULT_SPIN_US = 20.0
INIT_TIMEOUT_S = 120.0
# the sync block (tl_sync_t, tl_wslot_t) is declared in tickloop.h: see loop.sync_dtype()
#: the FMI calls a worker is watched in (Engine's call_watch names; 0: the tick loop's step)
CALLS = ("DoStep", "Instantiate", "EnterInitializationMode", "Get/Set during initialization",
         "ExitInitializationMode", "Terminate", "FreeInstance")
_SIGNALS = {getattr(signal, n): n for n in ("SIGSEGV", "SIGABRT", "SIGBUS", "SIGFPE", "SIGILL", "SIGKILL", "SIGTERM")}


class RemoteError(RtcosimError):
    """An error a worker process reported; carries that error's exit code."""

    def __init__(self, message: str, exit_code: int):
        super().__init__(message)
        self.exit_code = exit_code


def assign_workers(plan: SystemPlan, n_workers: int, costs: dict[str, float] | None = None) -> list[int]:
    """Worker index of every component: the SSP annotation's worker (1-based) where
    given, else greedy balancing (largest load first onto the least loaded worker) of
    the load per tick: the measured cost of one step (``costs``, ns) divided by the rate
    multiple, or one step per rate multiple when nothing was measured.

    A rate-k component whose measured step costs more than one base step can only span
    its period on a worker other than the coordinator (worker 0, which runs every tick's
    hand-off: a long step there holds up the ticks behind it, tickloop.c), and only keeps
    the other components' ticks on time if none share its worker. So, with more than one
    worker, such spanning components go first, onto workers 1.. (least loaded first), and
    the others are balanced over the workers holding no spanning component."""
    def load_of(i):
        c = plan.components[i]
        return (costs.get(c.name, 1.0) if costs else 1.0) / c.rate

    out = [-1] * len(plan.components)
    load = [0.0] * n_workers
    for i, c in enumerate(plan.components):
        if c.worker is not None:
            w = min(max(c.worker, 1), n_workers) - 1
            out[i] = w
            load[w] += load_of(i)
    free = sorted((i for i in range(len(out)) if out[i] < 0), key=lambda i: -load_of(i))
    base_ns = plan.base_step * 1e9
    spanning = [i for i in free if n_workers > 1 and costs and plan.components[i].rate > 1
                and costs.get(plan.components[i].name, 0.0) > base_ns]
    for i in spanning:
        w = min(range(1, n_workers), key=lambda j: (load[j], j))
        out[i] = w
        load[w] += load_of(i)
    taken = {out[i] for i in spanning}
    rest = [j for j in range(n_workers) if j not in taken] or list(range(n_workers))
    for i in free:
        if out[i] >= 0:
            continue
        w = min(rest, key=lambda j: (load[j], j))
        out[i] = w
        load[w] += load_of(i)
    return out


CALIBRATION_STEPS = 50


def measure_step_costs(plan: SystemPlan, steps: int = CALIBRATION_STEPS, timeout_s: float = 30.0) -> dict:
    """Median cost (ns) of one step of each component, stepped alone from its initial
    state in a throw-away child process (a crashing FMU cannot hurt the caller).
    Returns (costs, problem): empty costs and what went wrong when the measurement
    failed; the caller then balances by rate and reports the problem."""
    r, w = os.pipe()
    pid = os.fork()
    if pid == 0:
        os.close(r)
        code = 1
        try:
            _die_with_parent()
            signal.signal(signal.SIGINT, signal.SIG_IGN)
            from orchestrator.fmi.modelexchange import open_component

            costs = {}
            for comp in plan.components:
                with open_component(comp.fmu, comp.name, description=comp.description, solver=comp.solver) as slave:
                    slave.initialize_with(comp.parameters, plan.start_time,
                                          None if plan.unbounded else plan.stop_time)
                    slave.exit_initialization()
                    h = comp.rate * plan.base_step
                    samples = []
                    for k in range(steps):
                        t0 = time.perf_counter_ns()
                        if slave.do_step(plan.tick_time(k * comp.rate), h).status != "ok":
                            break
                        samples.append(time.perf_counter_ns() - t0)
                    if samples:
                        costs[comp.name] = sorted(samples)[len(samples) // 2]
            os.write(w, json.dumps(costs).encode())
            code = 0
        except BaseException as exc:  # reported to the caller, never dropped
            try:
                os.write(w, json.dumps({"error": str(exc).splitlines()[0] if str(exc) else type(exc).__name__})
                         .encode())
            except OSError:
                pass
        finally:
            os._exit(code)
    os.close(w)
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        done, _status = os.waitpid(pid, os.WNOHANG)
        if done:
            break
        time.sleep(0.005)
    else:
        os.kill(pid, signal.SIGKILL)
        os.waitpid(pid, 0)
        _read_all(r)
        return {}, f"the measurement did not finish within {timeout_s:g} s"
    status = _status
    text = _read_all(r)
    try:
        data = json.loads(text) if text else {}
    except ValueError:
        data = {}
    if "error" in data:
        return {}, str(data["error"])
    if os.WIFSIGNALED(status):
        return {}, f"an FMU crashed while its step cost was measured ({_SIGNALS.get(os.WTERMSIG(status), 'signal')})"
    return {k: float(v) for k, v in data.items()}, None


class _SharedBlock:
    """Anonymous shared memory inherited by forked workers: the sync block plus a few
    words for initialization."""

    def __init__(self):
        size = native_loop.sync_size()  # the loader checked it against tl_sync_t
        n_words = 8 + MAX_WORKERS
        self.mm = mmap.mmap(-1, size + 8 * n_words, mmap.MAP_SHARED, mmap.PROT_READ | mmap.PROT_WRITE)
        self.addr = ctypes.addressof(ctypes.c_char.from_buffer(self.mm))
        native_loop.sync_init(self.addr)
        self.sync = np.ndarray((), native_loop.sync_dtype(), self.mm, 0)
        # [0]: shared init verdict; [8 + w]: the FMI call worker w is in (index of CALLS;
        # 0: the tick loop's step), with the slot's cur_slave, cur_tick and step_started_ns
        self.words = np.ndarray(n_words, np.int64, self.mm, size)

    def watcher(self, me: int):
        """Engine's call_watch for worker ``me``: marks the FMI call it makes from Python in
        the slot the supervisor's watchdog reads (as the tick loop marks its steps)."""
        slot, words = self.sync["w"][me], self.words

        def watch(idx: int, call: str | None, tick: int) -> None:
            if call is None:
                slot["step_started_ns"] = 0
                words[8 + me] = 0
                return
            words[8 + me] = CALLS.index(call)
            slot["cur_slave"], slot["cur_tick"] = idx, tick
            slot["step_started_ns"] = time.monotonic_ns()
        return watch

    def stop(self):
        native_loop.sync_stop(self.addr)


class ProcessGroup:
    """The workers of one run, as Engine sees them during initialization."""

    def __init__(self, me: int, workers: list[int], barrier, block: _SharedBlock):
        self.me, self.workers, self._barrier, self._block = me, workers, barrier, block
        self.coordinator = me == 0

    def barrier(self) -> None:
        try:
            self._barrier.wait(timeout=INIT_TIMEOUT_S)
        except threading.BrokenBarrierError:
            raise WorkerStopped("another worker stopped during initialization") from None

    def share(self, value: int) -> int:
        if self.coordinator:
            self._block.words[0] = value
        self.barrier()
        shared = int(self._block.words[0])
        self.barrier()  # nobody overwrites the verdict before everyone has read it
        if shared < 0 and not self.coordinator:
            raise WorkerStopped("initialization stopped by the coordinating worker")
        return shared

    def abort(self) -> None:
        self._barrier.abort()


@dataclass
class _Child:
    worker: int
    pid: int
    report_fd: int
    status: int | None = None  # os.waitpid status once reaped
    report: dict | None = None
    hung: bool = False
    report_read: bool = False
    stopped_since: int | None = None  # monotonic ns since it is stopped (SIGSTOP), None: running
    frozen: bool = False  # killed after staying stopped past the watchdog
    components: tuple = ()  # names of the FMUs it steps
    collateral: bool = False  # killed by the supervisor while stopping the others

    @property
    def died(self) -> bool:
        """Gone without its report: killed by a signal, or exit()/_exit() called inside an FMU."""
        if self.status is None:
            return False
        return os.WIFSIGNALED(self.status) or self.frozen or (self.report_read and self.report is None)


def _pin(worker: int, cpus: list[int]) -> str | None:
    cpu = cpus[worker % len(cpus)]
    try:
        os.sched_setaffinity(0, {cpu})
        return None
    except (OSError, AttributeError) as exc:
        return f"worker {worker}: cannot pin to CPU {cpu} ({exc}); running unpinned"


def _keep_off_workers(cpus) -> set[int] | None:
    """With --cpus or in real time, the supervisor (observers, recorder, client writes)
    moves off the workers' cores while it supervises, every thread of it; returns its
    previous CPU set to restore, or None."""
    if not cpus or not hasattr(os, "sched_getaffinity"):
        return None
    mine = os.sched_getaffinity(0)
    rest = mine - set(cpus)
    if not rest or rest == mine:
        return None
    try:
        set_process_cpus(rest)
    except OSError:
        return None
    return mine


#: with --rt-priority P the supervisor feeding lossless observers runs SCHED_FIFO this much lower
SUPERVISOR_PRIORITY_BELOW = 10


def _supervisor_priority(priority: int, lossless: bool):
    """With --rt-priority and an observer taking every row, the supervisor (this thread)
    runs SCHED_FIFO below the workers: it drains the history ring, and when it falls a
    ring behind the coordinator blocks (the back-pressure policy), so its lateness is the
    run's (measured at 10 kHz on a loaded machine, benchmarks/RESULTS.md: stalls of tens
    of ms at normal priority). Below the workers, it runs only while they sleep on cores
    it shares with them. Returns the previous (policy, param) to restore, or None."""
    if not priority or not lossless or not hasattr(os, "sched_setscheduler"):
        return None
    try:
        before = (os.sched_getscheduler(0), os.sched_getparam(0))
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(max(1, priority - SUPERVISOR_PRIORITY_BELOW)))
    except OSError:
        return None  # not permitted: the workers' own warning says so
    return before


def _restore_priority(before) -> None:
    if before is not None:
        try:
            os.sched_setscheduler(0, before[0], before[1])
        except OSError:
            pass


def _realtime_priority(worker: int, priority: int) -> str | None:
    """SCHED_FIFO at ``priority`` and all memory locked (no page faults in the step loop)."""
    problems = []
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except (OSError, AttributeError) as exc:
        problems.append(f"SCHED_FIFO {priority} ({exc.strerror if isinstance(exc, OSError) else exc})")
    libc = ctypes.CDLL(None, use_errno=True)
    if libc.mlockall(3) != 0:  # MCL_CURRENT | MCL_FUTURE
        problems.append(f"mlockall ({os.strerror(ctypes.get_errno())})")
    if problems:
        return f"worker {worker}: no real-time priority: {', '.join(problems)}; running with normal priority"
    return None


def _die_with_parent() -> None:
    try:
        ctypes.CDLL(None).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG: no orphans if the supervisor dies
    except (OSError, AttributeError):
        pass


def _worker_main(me: int, plan, options, db, block: _SharedBlock, workers, barrier, cpus, write_fd,
                 proxies=None) -> int:
    """Body of worker ``me`` (in the forked child); ``proxies``: worker index -> remote host
    for the workers that stand in for a remote worker. Returns the exit code."""
    from rtdb import layout as L
    from orchestrator.engine import realtime as rt

    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the supervisor handles Ctrl-C and stops us
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    _die_with_parent()
    report = {"kind": "end", "worker": me}
    code = 0
    engine = None
    try:
        warnings = [w for w in ((_pin(me, cpus) if cpus else None),
                                (_realtime_priority(me, options.rt_priority) if options.rt_priority else None)) if w]
        if warnings:
            report["warning"] = "; ".join(warnings)
        local = {i for i, w in enumerate(workers) if w == me}
        group = ProcessGroup(me, workers, barrier, block)

        def log(ev: WriteEvent):
            kind = L.KIND_CODES[ev.kind]
            db.log_event(ev.tick, kind, db.signal(ev.name) if ev.name else None, ev.value)

        factory = None
        if proxies and me in proxies:  # this worker stands in for a remote host (engine/remote.py)
            from orchestrator.engine.remote import RemoteFactory

            # messages name every component on that host (each has a proxy worker of its own)
            on_host = [plan.components[i].name for i, w in enumerate(workers) if proxies.get(w) == proxies[me]]
            factory = RemoteFactory(plan, proxies[me], on_host,
                                    timeout=options.watchdog / 2, config_file=options.remote_zenoh_config).open
        engine = Engine(plan, f64=db.work_f64, i64=db.work_i64, forced_f64=db.forced_f64, forced_i64=db.forced_i64,
                        stats=db.stats_rows, on_event=log, local=local, group=group, profiles=options.profiles,
                        fmi_trace=options.fmi_trace, fmi_trace_file=options.fmi_trace_file,
                        call_watch=block.watcher(me), slave_factory=factory)
        engine.initialize()
        engine.loop.set_sync(block.addr, me, len(set(workers)) if workers else 1, int(options.spin_us * 1000))
        if options.realtime:  # timer slack 1 ns; stack and memory pre-faulted, locked where the rights allow
            from orchestrator.engine.loop import rt_prepare
            rt_prepare(lock_memory=not options.rt_priority)  # --rt-priority locked it already, MCL_FUTURE too
        if me == 0:
            from orchestrator.engine.coordinator import coordinate

            rt.attach_loop_to_rtdb(engine, db)
            t_run = time.perf_counter()
            end = coordinate(engine, db, options, sync=block.sync)
            if end.reason != "stop":
                block.stop()  # an FMU or a client ended the run early: the other workers stop where they are
            strings = {s.name: engine.read(s.name) for s in plan.signals if s.store == 2}
            report.update(tick=end.tick, reason=end.reason, component=end.component,
                          wall=time.perf_counter() - t_run, strings=strings)
        else:
            reached = engine.loop.worker_run(0, plan.n_end)
            slot = block.sync["w"][me]
            if reached < 0 and int(slot["state"]) == TL.WORKER_FAILED:
                idx, status, tick = int(slot["fail_slave"]), int(slot["fail_status"]), int(slot["fail_tick"])
                comp = plan.components[idx]
                slave = engine._slaves[idx]
                from orchestrator.fmi.slave import drain_log
                from orchestrator.errors import FmuCallError

                drain_log()
                if status == TL.ST_STR_TOO_LONG:
                    from orchestrator.engine.simulation import string_too_long

                    raise SimulationError(string_too_long(plan, idx, tick))
                v3 = comp.description.fmi_version.startswith("3")
                fn = "fmi3DoStep" if v3 else "fmi2DoStep"
                name = {TL.ST_DISCARD: "Discard", TL.ST_ERROR: "Error",
                        TL.ST_FATAL: "Fatal"}.get(status, f" status {status}")
                err = FmuCallError(comp.name, fn, ("fmi3" if v3 else "fmi2") + name, plan.tick_time(tick), slave.log)
                report = {"kind": "error", "worker": me, "message": getattr(slave, "failure", None) or str(err),
                          "exit_code": err.exit_code}
                code = err.exit_code
                block.stop()
            elif reached < 0 and int(slot["state"]) == TL.WORKER_TERMINATED:
                report.update(reason="terminated")
    except WorkerStopped as exc:
        report = {"kind": "stopped", "worker": me, "message": str(exc)}
        code = 0
    except RtcosimError as exc:
        report = {"kind": "error", "worker": me, "message": str(exc), "exit_code": exc.exit_code}
        code = exc.exit_code
        block.stop()
    except BaseException as exc:  # a bug: say where, in one line, and stop everyone
        tb = traceback.extract_tb(exc.__traceback__)[-1]
        report = {"kind": "error", "worker": me, "exit_code": 1,
                  "message": f"internal error in worker {me}: {type(exc).__name__}: {exc} "
                             f"({os.path.basename(tb.filename)}:{tb.lineno})"}
        code = 1
        block.stop()
    finally:
        if engine is not None:
            try:
                engine.close()
            except BaseException:
                pass
        slot = block.sync["w"][me]
        slot["state"] = TL.WORKER_EXITED if int(slot["state"]) == TL.WORKER_RUNNING else int(slot["state"])
        try:
            os.write(write_fd, (json.dumps(report) + "\n").encode())
        except OSError:
            pass
    return code


def run_distributed(plan: SystemPlan, options, db, observers, started: list, errors: list):
    """Run ``plan`` in ``options.workers`` worker processes (see the module docstring);
    returns (RunEnd, wall seconds, notes, feeder, String values at the end). Observers
    start after the fork (appended to ``started``). Raises on failure after stopping
    everyone."""
    import multiprocessing as mp

    # the workers extract their FMUs below a folder of this run, removed whatever happens to them
    run_dir = make_dir("rtcosim-run-")
    set_extraction_root(run_dir)
    try:
        return _distribute(plan, options, db, observers, started, options.workers, mp)
    finally:
        set_extraction_root(None)
        shutil.rmtree(run_dir, ignore_errors=True)


def _distribute(plan, options, db, observers, started, n_workers, mp):
    from orchestrator.engine.remote import place_remote, remote_hosts

    hosts = remote_hosts(plan, options.remote)  # checked before anything is measured or forked
    costs = {}
    notes = []
    if n_workers > 1 and any(c.worker is None for c in plan.components):
        if options.balance == "measure":  # steps every FMU outside the run: only when asked
            costs, problem = measure_step_costs(plan)
            if problem:
                notes.append(f"step costs not measured ({problem}); workers balanced by rate")
        elif options.balance == "auto":
            from orchestrator.engine.costs import remembered_costs

            costs = remembered_costs(plan)  # {} (balance by rate) until a run of these FMUs is remembered
    workers = assign_workers(plan, n_workers, costs)
    workers, proxies = place_remote(plan, workers, hosts)
    n_workers = max(workers) + 1 if workers else 1
    if n_workers > MAX_WORKERS:
        raise ConfigError(f"{plan.system.file}: {n_workers} worker processes (with one per remote component); at most "
                          f"{MAX_WORKERS}")
    cpus = list(options.cpus) if options.cpus else sorted(os.sched_getaffinity(0))
    if options.spin_us is None:
        # measured (benchmarks/rtdb.py): on cores of their own, a 20 us spin hands a tick over
        # in under 1 us where a futex wake alone takes ~80 us on this kind of VM; workers that
        # share a core must not spin on each other (20 us of spinning costs ~45 us a tick
        # there, a futex wait ~5 us)
        from dataclasses import replace

        shared = len({cpus[w % len(cpus)] for w in range(n_workers)}) < n_workers
        options = replace(options, spin_us=0.0 if shared else DEFAULT_SPIN_US)
    block = _SharedBlock()
    if any(o.wants_rows for o in observers):
        block.sync["hist_consumed"] = 0  # lossless: the coordinator waits for us
    barrier = mp.get_context("fork").Barrier(n_workers)
    end, wall, more, feeder, strings = _fork_and_supervise(plan, options, db, observers, started, workers, n_workers,
                                                           cpus, block, barrier, proxies)
    notes += more
    if n_workers > 1:
        layout = ", ".join(f"{c.name}->{w + 1}" + (f" ({hosts[c.name]})" if c.name in hosts else "")
                           for c, w in zip(plan.components, workers))
        how = ("rate" if not costs else "measured step cost" if options.balance == "measure"
               else "the previous run's step costs")
        notes.append(f"workers: {layout} (balanced by {how} where the SSP annotation gives no worker)")
    return end, wall, notes, feeder, strings


def _fork_and_supervise(plan, options, db, observers, started, workers, n_workers, cpus, block, barrier,
                        proxies=None):
    from orchestrator.engine.coordinator import Feeder

    children: list[_Child] = []
    pinned = sorted({cpus[w % len(cpus)] for w in range(n_workers)})
    keep_off = bool(options.cpus or options.realtime)
    if keep_off and db is not None:  # before the run starts: clients that attach keep off these cores
        db.set_realtime_cpus(pinned)  # (rtdb.cpus.keep_off_realtime)
    sys.stdout.flush()
    sys.stderr.flush()
    for w in range(n_workers):
        r, wfd = os.pipe()
        pid = os.fork()
        if pid == 0:  # the worker
            os.close(r)
            code = 1
            try:
                code = _worker_main(w, plan, options, db, block, workers, barrier, cpus, wfd, proxies)
            finally:
                os._exit(code)
        os.close(wfd)
        children.append(_Child(w, pid, r, components=tuple(c.name for c, k in zip(plan.components, workers)
                                                           if k == w)))

    def consumed(next_row):
        block.sync["hist_consumed"] = next_row

    feeder = Feeder(db, observers, limit=lambda: _last_safe(block, n_workers, db), on_consumed=consumed)
    t0 = time.perf_counter()
    interrupted = False
    own_cpus = _keep_off_workers(pinned) if keep_off else None
    own_priority = _supervisor_priority(options.rt_priority, any(o.wants_rows for o in observers))
    try:
        # observers (and their threads) start only now, after every fork
        for o in observers:
            o.on_start(db)
            started.append(o)
        with _Interrupts() as interrupts:
            _supervise(children, block, feeder, options.watchdog, db=db, interrupts=interrupts)
        interrupted = interrupts.count > 0
    except KeyboardInterrupt:  # before the handler was in place, or not the main thread
        interrupted = True
        block.stop()
        _reap_all(children, grace=2.0)
    except BaseException:
        block.stop()
        _reap_all(children, grace=2.0)
        raise
    finally:
        _restore_priority(own_priority)
        if own_cpus:
            set_process_cpus(own_cpus)
    wall = time.perf_counter() - t0
    for c in children:
        _take_report(c)
    if children[0].report and "wall" in children[0].report:
        wall = float(children[0].report["wall"])  # stepping only, as in a single-process run
    end, failure = _outcome(plan, children, block, options.watchdog)
    feeder.feed(final_tick=(end.tick if end else None) if not failure else _last_safe(block, n_workers, db))
    notes = [c.report["warning"] for c in children if c.report and c.report.get("warning")]
    strings = (children[0].report or {}).get("strings", {})
    if interrupted:
        raise KeyboardInterrupt
    if failure:
        raise failure
    return end, wall, notes, feeder, strings


def _read_all(fd: int) -> str:
    chunks = []
    while True:
        try:
            b = os.read(fd, 65536)
        except OSError:
            break
        if not b:
            break
        chunks.append(b)
    os.close(fd)
    return b"".join(chunks).decode(errors="replace").strip()


def _read_report(fd: int) -> dict | None:
    text = _read_all(fd)
    try:
        return json.loads(text.splitlines()[-1]) if text else None
    except ValueError:
        return None


def _take_report(c: _Child) -> None:
    """Read a reaped worker's report once (the pipe holds all of it: its only writer is gone)."""
    if not c.report_read:
        c.report = _read_report(c.report_fd)
        c.report_read = True


def _reap(c: _Child, block=None) -> None:
    """Note an exit (reading the report), a stop (SIGSTOP) or a continue of worker ``c``."""
    if c.status is not None:
        return
    try:
        pid, status = os.waitpid(c.pid, os.WNOHANG | os.WUNTRACED | os.WCONTINUED)
    except ChildProcessError:
        return
    if not pid:
        return
    if os.WIFSTOPPED(status):
        c.stopped_since = c.stopped_since or time.monotonic_ns()
    elif os.WIFCONTINUED(status):
        c.stopped_since = None
    else:
        c.status = status
        _take_report(c)


def _reap_all(children, grace: float) -> None:
    deadline = time.monotonic() + grace
    while any(c.status is None for c in children) and time.monotonic() < deadline:
        for c in children:
            _reap(c)
        time.sleep(0.005)
    for c in children:
        if c.status is None:
            c.collateral = True  # killed by us after another worker failed: not the cause
            try:
                os.kill(c.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            while c.status is None:
                _, status = os.waitpid(c.pid, 0)
                if os.WIFEXITED(status) or os.WIFSIGNALED(status):
                    c.status = status


class _Interrupts:
    """Ctrl-C during supervision as a count, not an exception: an exception could land in the
    middle of feeding an observer (a row written twice, or a CSV cut mid-line). The first
    asks the run to stop cleanly at the next tick boundary (as ``rtcosim stop``), a second
    stops it at once. Only the main thread can take signals; elsewhere nothing changes."""

    def __init__(self):
        self.count = 0
        self._old = None

    def _on_sigint(self, signum, frame):
        self.count += 1

    def __enter__(self):
        if threading.current_thread() is threading.main_thread():
            self._old = signal.signal(signal.SIGINT, self._on_sigint)
        return self

    def __exit__(self, *exc):
        if self._old is not None:
            signal.signal(signal.SIGINT, self._old)
            self._old = None


def _supervise(children, block: _SharedBlock, feeder, watchdog_s: float, *, db=None, interrupts=None) -> None:
    """Until every worker has exited: reap, watch, feed. A worker that dies (signal, exit())
    or hangs in an FMI call past the watchdog, or stays stopped (SIGSTOP) past it, stops all
    the others. A Ctrl-C (``interrupts``) stops the run cleanly through the RTDB's run
    control, so every tick until the stop reaches the observers; a second one, or a clean
    stop that takes longer than the watchdog (at least 5 s), stops it at once."""
    from rtdb.errors import RtdbError

    stop_deadline = None
    while True:
        if interrupts is not None and interrupts.count:
            if stop_deadline is None:
                stop_deadline = time.monotonic() + max(5.0, watchdog_s)
                try:
                    db.stop()  # the coordinator ends the run at the next tick boundary
                except (RtdbError, AttributeError):
                    interrupts.count += 1
            if interrupts.count > 1 or time.monotonic() > stop_deadline:
                block.stop()
                _reap_all(children, grace=2.0)
                return
        for c in children:
            _reap(c)
        if any(c.died for c in children):
            block.stop()
            _reap_all(children, grace=1.0)
            return
        if all(c.status is not None for c in children):
            return
        now = time.monotonic_ns()
        for c in children:
            if c.status is not None or watchdog_s <= 0:
                continue
            started = int(block.sync["w"][c.worker]["step_started_ns"])
            if started and now - started > watchdog_s * 1e9:  # hung in an FMI call (any call: see CALLS)
                c.hung = True
                os.kill(c.pid, signal.SIGKILL)
            elif c.stopped_since and now - c.stopped_since > watchdog_s * 1e9:  # SIGSTOP, never continued
                c.frozen = True
                os.kill(c.pid, signal.SIGKILL)
        feeder.feed()
        time.sleep(0.002)


def _in_call(plan, block, c: _Child) -> tuple[str, str | None]:
    """(who, "its <FMI call> at t=<time> s") of the call worker ``c`` was in when it died or
    hung, from its slot; (worker, None) between calls."""
    slot = block.sync["w"][c.worker]
    if int(slot["step_started_ns"]) == 0 and not c.hung:
        return f"worker {c.worker}" + (f" ({', '.join(c.components)})" if c.components else ""), None
    idx, tick = int(slot["cur_slave"]), int(slot["cur_tick"])
    code = int(block.words[8 + c.worker])
    name = CALLS[code] if 0 <= code < len(CALLS) else "an FMI call"
    if tick < 0 and 0 <= idx < len(plan.components):  # at the end: where the FMU's last step took it
        rate = plan.components[idx].rate
        last_started = max(0, max(int(w["progress"]) for w in block.sync["w"])) // rate * rate
        tick = min(last_started + rate, plan.n_end)
    at = f" at t={plan.tick_time(max(tick, 0)):.6g} s"
    if 0 <= idx < len(plan.components):
        comp = plan.components[idx]
        prefix = "fmi3" if comp.description.fmi_version.startswith("3") else "fmi2"
        if prefix == "fmi3" and name == "Instantiate":
            name = "InstantiateCoSimulation"
        return f"FMU '{comp.name}'", f"its {prefix}{name}{at}"
    return f"an FMU of worker {c.worker}", f"{name}{at}"


def _last_safe(block, n_workers, db) -> int:
    """The last tick whose row can no longer change: every step started before it returned."""
    prog = [int(block.sync["w"][w]["progress"]) for w in range(n_workers)]
    return min(prog) + 1


def _outcome(plan, children, block, watchdog_s):
    """(RunEnd or None, exception or None) from the workers' exits and reports."""
    w0 = children[0].report or {}
    # deaths and hangs first, the cause before the workers stopped because of it: the FMU in
    # the call, the call and the time are named
    for c in sorted(children, key=lambda c: (not c.hung and not c.frozen, c.collateral, c.worker)):
        if not (c.died or c.hung) or (c.collateral and not c.hung):
            continue
        st = c.status
        what, call = _in_call(plan, block, c)
        if c.hung:
            how = f"hung: {call} did not return within {watchdog_s:g} s"
        elif c.frozen:
            how = (f"was stopped (SIGSTOP) for more than the watchdog's {watchdog_s:g} s"
                   + (f", in {call}" if call else ""))
        elif os.WIFSIGNALED(st):
            sig = os.WTERMSIG(st)
            how = f"crashed ({_SIGNALS.get(sig, f'signal {sig}')})" + (f" in {call}" if call else "")
        else:
            how = (f"ended its worker process (exit code {os.WEXITSTATUS(st)}, exit() called"
                   + (f" in {call})" if call else ")"))
        return None, SimulationError(f"{what} {how} (worker {c.worker}); the run was stopped, results so "
                                     "far are kept")
    errors = [c.report for c in children if c.report and c.report.get("kind") == "error"]
    if errors:
        first = min(errors, key=lambda r: r["worker"] if "another worker" not in r["message"] else 99)
        return None, RemoteError(first["message"], int(first.get("exit_code", 1)))
    if w0.get("kind") == "end" and "tick" in w0:
        tick = int(w0["tick"])
        return RunEnd(tick, w0["reason"], w0.get("component"), tick_time(plan.start_time, plan.base_step, tick)), None
    if all(c.report is None for c in children):
        return None, SimulationError("the workers ended without a report")
    return None, SimulationError("the run was stopped")
