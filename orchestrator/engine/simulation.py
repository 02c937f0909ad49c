"""The engine: running state of one system, stepped by the compiled tick loop.

Call order:

    engine = Engine(plan)             # allocates the signal store (or adopts the caller's)
    engine.initialize()               # instantiate, parameters, settle initial values, exit init
    engine.advance(to_tick)           # as often as wanted; returns the tick reached
    engine.write(name, value)         # takes effect at the next tick boundary, logged with it
    engine.override(name, value) / engine.release(name)
    engine.close()                    # terminate and free every FMU; idempotent

Ownership: the Engine owns its Slaves and the C loop. The store arrays (float64 and
int64 values, forced flags) are the engine's unless passed in, in which case the
caller (e.g. the RTDB's shared memory) owns them and must keep them alive.

Results never depend on the order of components: see tickloop.c for why.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from orchestrator.errors import FmuCallError, SimulationError
from orchestrator.fmi.description import STORE_F64, STORE_STR
from orchestrator.fmi.modelexchange import open_component
from orchestrator.fmi.slave import Slave, drain_log
from orchestrator.fmi.trace import FmiTraceConfig
from orchestrator.engine.loop import TickLoop
from orchestrator.native import TICKLOOP as TL
from rtdb.catalog import Event
from rtdb.codec import STR_MAX_BYTES, STR_WORDS, decode_str, encode_str, tick_time
from rtdb.errors import RtdbError
from orchestrator.plan import (SystemPlan, Transfer, X_COPY_I64, X_COPY_STR, X_I64_TO_F64, X_LIN_F64, X_LIN_I64,
                               X_MAP_I64, coerce_signal_value)

__all__ = ["Engine", "RunEnd", "WriteEvent", "SoloGroup", "WorkerStopped"]

_STATUS = {TL.ST_DISCARD: "Discard", TL.ST_ERROR: "Error", TL.ST_FATAL: "Fatal"}
SETTLE_ITERATIONS = 100
SETTLE_RTOL = 1e-12


WriteEvent = Event  # rtdb.catalog.Event: (tick, name, value, kind), what clients see in the event log


@dataclass(frozen=True)
class RunEnd:
    """How a run ended: at ``tick`` (``time`` = t0 + tick*h, exact), because of ``reason``:
    'stop' (the stop time), 'terminated' (``component`` asked to end the simulation: at the
    tick its last step reached when it completed that step, else at the tick the step
    began) or 'stopped' (a client's stop command)."""

    tick: int
    reason: str
    component: str | None = None
    time: float | None = None


class WorkerStopped(SimulationError):
    """This worker stops because another one failed or the supervisor said so."""


class SoloGroup:
    """The process group of a single-process run: one member, the coordinator."""

    me = 0
    coordinator = True
    workers = None

    def barrier(self) -> None:
        pass

    def share(self, value: int) -> int:
        return value

    def abort(self) -> None:
        pass


def string_too_long(plan: SystemPlan, idx: int, tick: int) -> str:
    """The one-line error of a String output longer than the database holds."""
    comp = plan.components[idx]
    names = ", ".join(sig.name for _var, sig in comp.outputs if sig.store == STORE_STR)
    return (f"component '{comp.name}' gave a String output ({names}) longer than {STR_MAX_BYTES} bytes in its "
            f"step from t={plan.tick_time(tick):.6g} s; rtcosim holds at most {STR_MAX_BYTES} bytes of UTF-8 per "
            "String signal")


class Engine:
    def __init__(self, plan: SystemPlan, *, f64: np.ndarray | None = None, i64: np.ndarray | None = None,
                 forced_f64: np.ndarray | None = None, forced_i64: np.ndarray | None = None,
                 stats: np.ndarray | None = None, on_event=None, logging_on: bool = False,
                 local: set[int] | None = None, group=None, profiles=(), fmi_trace=(), fmi_trace_file=None,
                 call_watch=None, slave_factory=None):
        self.plan = plan
        # call_watch(component index, call, tick) before each FMI call this object makes from
        # Python (instantiate, initialization, terminate, free), call_watch(-1, None, 0) after:
        # a supervisor's watchdog sees which FMU is in which call (the tick loop's own calls
        # are watched in C); index -2: one of this process's FMUs; tick -1: at the end of the run
        self._watch = call_watch or (lambda idx, call, tick: None)
        # slave_factory(index, comp) -> a Slave-like proxy for this process's component, or None
        # for the FMU itself (remote workers: engine/remote.py)
        self._slave_factory = slave_factory
        self._fmi_trace = FmiTraceConfig(fmi_trace, fmi_trace_file)  # components whose FMI calls are traced
        self._profiles = list(profiles)  # (signal name, positions in ticks, values, hold[, force])
        # which components this process instantiates and steps (all, unless a worker)
        self.local = set(range(len(plan.components))) if local is None else set(local)
        self.group = group if group is not None else SoloGroup()
        self.f64 = f64 if f64 is not None else np.zeros(max(1, plan.n_f64))
        self.i64 = i64 if i64 is not None else np.zeros(max(1, plan.n_i64), dtype=np.int64)
        self.forced_f64 = forced_f64 if forced_f64 is not None else np.zeros(max(1, plan.n_f64), dtype=np.uint8)
        self.forced_i64 = forced_i64 if forced_i64 is not None else np.zeros(max(1, plan.n_i64), dtype=np.uint8)
        # statistics rows (rtdb.layout.STATS_ROW): tick turnaround, then one per component
        from rtdb.layout import STATS_ROW
        self.stats = stats if stats is not None else np.zeros(1 + len(plan.components), dtype=STATS_ROW)
        self._on_event = on_event
        self.tick = 0
        self.ended: RunEnd | None = None
        # the run ended at a tick whose commits are done but whose snapshot (history row,
        # RTDB publication) is not: a stop, or an FMU that ended after completing its step
        self.last_tick_pending = False
        self.events: list[WriteEvent] = []
        self.overrides: dict[str, object] = {}
        self._queue: list[WriteEvent] = []
        self._signals = {s.name: s for s in plan.signals}
        from orchestrator.catalog import signal_infos

        self._info = {s.name: s for s in signal_infos(plan)}
        self._owner_slave: dict[str, int] = {c.name: i for i, c in enumerate(plan.components)}
        self._slaves: list[Slave] = []
        self._loop: TickLoop | None = None
        self._logging_on = logging_on
        self._closed = False
        self._initialized = False
        # errors of terminate/free in close(): close never raises (it runs on error paths
        # too); the run re-raises them after clean-up so none is dropped
        self.close_errors: list[Exception] = []

    # -- signal access ---------------------------------------------------------------------
    def signal(self, name: str):
        try:
            return self._signals[name]
        except KeyError:
            raise KeyError(f"no signal named '{name}'") from None

    def read(self, name: str):
        s = self.signal(name)
        return self._get_store(s)

    def _get_store(self, s):
        if s.store == STORE_F64:
            return float(self.f64[s.slot])
        if s.store == STORE_STR:  # STR_WORDS words of the i64 store (rtdb.codec)
            return decode_str(self.i64[s.slot:s.slot + STR_WORDS])
        raw = int(self.i64[s.slot])
        if s.type == "Boolean":
            return bool(raw)
        if s.type == "UInt64" and raw < 0:
            return raw + 2**64
        return raw

    def _put_store(self, s, value):
        if s.store == STORE_F64:
            self.f64[s.slot] = float(value)
        elif s.store == STORE_STR:
            try:
                self.i64[s.slot:s.slot + STR_WORDS] = encode_str(s, str(value))
            except RtdbError as exc:
                raise SimulationError(str(exc)) from None
        else:
            v = int(value)
            self.i64[s.slot] = v - 2**64 if v >= 2**63 else v

    def write(self, name: str, value) -> None:
        """Queue a write; it takes effect at the next tick boundary and is logged with it.
        Writable: system inputs, inputs no connection drives, tunable parameters."""
        s = self.signal(name)
        reason = self._info[name].write_refusal()
        if reason:
            raise ValueError(f"cannot set {reason}")
        if (self.forced_f64 if s.store == STORE_F64 else self.forced_i64)[s.slot]:
            raise ValueError(f"cannot set '{name}': an override holds it; release it first")
        self._queue.append(WriteEvent(-1, name, self._checked(s, value), "write"))

    def override(self, name: str, value) -> None:
        s = self.signal(name)
        self._queue.append(WriteEvent(-1, name, self._checked(s, value), "override"))

    @staticmethod
    def _checked(s, value):
        """The value as the signal's type; a String must fit its slot (refused now, not when applied)."""
        value = coerce_signal_value(value, s)
        if s.store == STORE_STR:
            try:
                encode_str(s, value)
            except RtdbError as exc:
                raise ValueError(str(exc)) from None
        return value

    def release(self, name: str) -> None:
        self.signal(name)
        self._queue.append(WriteEvent(-1, name, None, "release"))

    def _apply_queue(self) -> None:
        for ev in self._queue:
            s = self._signals[ev.name]
            forced = self.forced_f64 if s.store == STORE_F64 else self.forced_i64
            if ev.kind == "write" and forced[s.slot]:
                # an override queued before this write holds the signal: the write would be
                # silently lost under the forced value, so it is refused and logged as such
                ev = WriteEvent(-1, ev.name, ev.value, "refused")
            elif ev.kind == "release":
                forced[s.slot] = 0
                self.overrides.pop(ev.name, None)
            else:
                self._put_store(s, ev.value)
                if (s.causality in ("parameter", "structuralParameter") and s.owner
                        and self._slaves[self._owner_slave[s.owner]] is not None):
                    comp = self.plan.components[self._owner_slave[s.owner]]
                    var = comp.description.variable(s.name[len(s.owner) + 1:])
                    self._slaves[self._owner_slave[s.owner]].set(var.wire, [var.vr], [ev.value])
                if ev.kind == "override":
                    forced[s.slot] = 1
                    self.overrides[ev.name] = ev.value
            applied = WriteEvent(self.tick, ev.name, ev.value, ev.kind)
            self.events.append(applied)
            if self._on_event is not None:
                self._on_event(applied)
        self._queue.clear()

    # -- initialization ----------------------------------------------------------------------
    def initialize(self) -> None:
        """Instantiate this process's FMUs, set parameters (before entering initialization
        mode where FMI allows: ``Slave.initialize_with``), settle initial values across
        every component (all workers take part: see ``group``), exit initialization."""
        plan, group = self.plan, self.group
        # start values: each worker writes those of its own components, the coordinator the
        # system's connectors, so no worker overwrites what another has already set
        mine = {c.name for i, c in enumerate(plan.components) if i in self.local}
        for s in plan.signals:
            if s.start is not None and (s.owner in mine or (s.owner == "" and group.coordinator)):
                self._put_store(s, s.start)
        try:
            watch = self._watch
            for idx, comp in enumerate(plan.components):
                if idx not in self.local:
                    self._slaves.append(None)
                    continue
                # a remote proxy times its own requests (it reports a lost worker by host)
                proxy = self._slave_factory(idx, comp) if self._slave_factory else None
                if proxy is not None:
                    self._slaves.append(proxy)
                    continue
                watch(idx, "Instantiate", 0)
                self._slaves.append(open_component(comp.fmu, comp.name, description=comp.description,
                                                   logging_on=self._logging_on,
                                                   trace=self._fmi_trace.tracer(comp.name), solver=comp.solver))
                watch(-1, None, 0)
            for idx, (comp, slave) in enumerate(zip(plan.components, self._slaves)):
                if slave is None:
                    continue
                # parameters and start values before EnterInitializationMode where FMI allows
                # it (an FMU may read them when it enters initialization mode), the rest in it
                def publish(var, value, comp=comp):
                    if not var.is_array:  # FMI 3 arrays are set whole and are not signals
                        self._put_store(self._signals[f"{comp.name}.{var.name}"], value)
                watch(idx, "EnterInitializationMode", 0)
                slave.initialize_with(comp.parameters, plan.start_time, None if plan.unbounded else plan.stop_time,
                                      on_set=publish)
                watch(-1, None, 0)
            group.barrier()
            watch(-2, "Get/Set during initialization", 0)  # -2: one of this process's FMUs
            self._settle()
            watch(-1, None, 0)
            for idx, slave in enumerate(self._slaves):
                if slave is not None:
                    watch(idx, "ExitInitializationMode", 0)
                    slave.exit_initialization()
                    watch(-1, None, 0)
            self._read_outputs()
            for comp, _slave in self._local_pairs():
                for t in comp.post_transfers:
                    self._transfer(t)
            group.barrier()
            handles = [s.native() if s is not None else None for s in self._slaves]
            self._loop = TickLoop(plan, handles, self.f64, self.i64, self.forced_f64, self.forced_i64,
                                  workers=group.workers, me=group.me)
            self._loop.set_stats(self.stats.ctypes.data, None, None)
            for profile in self._profiles:
                name, positions, values, hold = profile[:4]
                force = len(profile) > 4 and profile[4]
                sig = self.signal(name)
                if force:  # stands in for the signal's source: commits and transfers leave it alone
                    (self.forced_f64 if sig.store == STORE_F64 else self.forced_i64)[sig.slot] = 1
                    self.overrides[name] = "replay"
                if group.coordinator:
                    self._loop.add_profile(sig.store == STORE_F64, sig.slot, hold, positions, values, force=force)
            self._initialized = True
        except BaseException:
            self._watch(-1, None, 0)  # the call returned (with an error): nothing is hung
            group.abort()
            self.close()
            raise

    def _local_pairs(self):
        return [(c, s) for c, s in zip(self.plan.components, self._slaves) if s is not None]

    def _read_outputs(self) -> None:
        for comp, slave in self._local_pairs():
            self._read_vars(comp.outputs, slave)

    def _read_vars(self, table, slave) -> None:
        by_wire: dict[int, list] = {}
        for var, sig in table:
            by_wire.setdefault(var.wire, []).append((var, sig))
        for wire, items in by_wire.items():
            values = slave.get(wire, [v.vr for v, _ in items])
            for (_, sig), value in zip(items, values):
                self._put_store(sig, value)

    def _transfer(self, t: Transfer) -> None:
        if t.kind == X_LIN_F64:
            self.f64[t.dst] = self.f64[t.src] * t.factor + t.offset
        elif t.kind == X_I64_TO_F64:
            self.f64[t.dst] = float(self.i64[t.src]) * t.factor + t.offset
        elif t.kind == X_COPY_I64:
            self.i64[t.dst] = self.i64[t.src]
        elif t.kind == X_LIN_I64:
            v = float(self.i64[t.src]) * t.factor + t.offset
            self.i64[t.dst] = int(math.floor(v + 0.5)) if v >= 0 else -int(math.floor(-v + 0.5))
        elif t.kind == X_MAP_I64:
            v = int(self.i64[t.src])
            self.i64[t.dst] = dict(t.mapping).get(v, v)
        elif t.kind == X_COPY_STR:
            self.i64[t.dst:t.dst + STR_WORDS] = self.i64[t.src:t.src + STR_WORDS]

    def _set_local_inputs(self, comp, slave) -> None:
        by_wire: dict[int, list] = {}
        for var, sig in comp.inputs:
            by_wire.setdefault(var.wire, []).append((var.vr, self._get_store(sig)))
        for wire, items in by_wire.items():
            slave.set(wire, [vr for vr, _ in items], [v for _, v in items])

    def _settle(self) -> None:
        """Initialization mode: feed each input from its source's initial output until
        nothing changes. Jacobi iteration (all outputs read, then all inputs fed), so the
        order of components and their spread over worker processes cannot matter; the
        coordinator (worker 0) judges and does the transfers, every worker reads and sets
        its own FMUs."""
        group, plan = self.group, self.plan
        any_transfers = any(c.transfers for c in plan.components)
        previous = changing_prev = None
        for _iteration in range(SETTLE_ITERATIONS):
            self._read_outputs()
            group.barrier()
            verdict = 0
            if group.coordinator:
                snapshot = (self.f64.copy(), self.i64.copy())
                settled = not any_transfers or (previous is not None and np.array_equal(snapshot[1], previous[1])
                                                and np.allclose(snapshot[0], previous[0], rtol=SETTLE_RTOL, atol=0.0,
                                                                equal_nan=True))
                changing_prev, previous = previous, snapshot
                if not settled:
                    for comp in plan.components:
                        for t in comp.transfers:
                            self._transfer(t)
                verdict = 1 if settled else 0
            if group.share(verdict):
                return
            for comp, slave in self._local_pairs():
                self._set_local_inputs(comp, slave)
        group.share(-1)  # the other workers stop (share raises there); the coordinator reports the loop
        # did not settle: name the loop
        changed = set()
        f_now, i_now = previous
        f_old, i_old = changing_prev
        for comp in plan.components:
            for var, sig in comp.outputs:
                arr_now, arr_old = (f_now, f_old) if sig.store == STORE_F64 else (i_now, i_old)
                if arr_now[sig.slot] != arr_old[sig.slot]:
                    changed.add(comp.name)
        loop = self._find_loop(changed)
        raise SimulationError(f"{plan.system.file}: initial values did not settle after {SETTLE_ITERATIONS} "
                              f"iterations around the loop {loop}; break the algebraic loop (e.g. give one "
                              "component a rate so its output is delayed, or change its start values)")

    def _find_loop(self, changed: set) -> str:
        edges: dict[str, list[tuple[str, str]]] = {}
        for comp in self.plan.components:
            for t in comp.transfers:
                src_owner = self._signals[t.source].owner
                if src_owner in changed and comp.name in changed:
                    edges.setdefault(src_owner, []).append((comp.name, f"{t.source} -> {t.target}"))
        for start in sorted(changed):
            stack, seen = [(start, [])], set()
            while stack:
                node, path = stack.pop()
                for nxt, label in edges.get(node, []):
                    if nxt == start:
                        return " -> ".join([p for p in path + [label]])
                    if nxt not in seen:
                        seen.add(nxt)
                        stack.append((nxt, path + [label]))
        return ", ".join(sorted(changed)) or "(unknown)"

    # -- stepping ------------------------------------------------------------------------------
    def advance(self, to_tick: int, attention=None, *, pacing: tuple | None = None) -> int:
        """Run towards ``to_tick`` (capped at the plan's stop tick). Returns the tick reached;
        sets ``self.ended`` when the run is over (stop tick or an FMU asked to terminate).
        Returns early at a tick boundary when the ``attention`` word is set (a client wrote).
        ``pacing`` = (wall_ns0, n0, period_ns, stop_on_overrun) paces ticks to the monotonic
        clock. Raises FmuCallError when an FMU step fails (the store then holds tick
        ``self.tick``) and SimulationError on a missed deadline with stop_on_overrun."""
        if not self._initialized:
            raise SimulationError("Engine.advance() before initialize()")
        if self.ended:
            return self.tick
        to_tick = min(to_tick, self.plan.n_end)
        if self._queue:
            self._apply_queue()
        if pacing is None:
            reached = self._loop.run(self.tick, to_tick, attention)
        else:
            reached = self._loop.run_realtime(self.tick, to_tick, attention, *pacing)
            self._log_misses()
        if reached <= TL.RUN_OVERRUN:
            self.tick = TL.RUN_OVERRUN - reached
            raise SimulationError(f"deadline missed at tick {self.tick} (t={self.plan.tick_time(self.tick):.6g} s): "
                                  "the tick took longer than its period; stopping (--on-overrun stop)")
        if reached < 0:
            idx, status, tick, last = self._loop.fail()
            if idx < 0:
                raise WorkerStopped("the run was stopped by its supervisor")
            comp = self.plan.components[idx]
            self.tick = tick
            if status == TL.ST_STR_TOO_LONG:
                raise SimulationError(string_too_long(self.plan, idx, tick))
            if status in (TL.ST_TERMINATED, TL.ST_ENDED):
                # ST_ENDED: the FMU completed its step to tick `tick` before asking to end:
                # that step's outputs are committed and the tick's snapshot is still to take
                self.last_tick_pending = status == TL.ST_ENDED
                self.ended = RunEnd(tick, "terminated", comp.name, self.time_of(tick))
                return tick
            if self._slaves[idx] is None:  # stepped by another worker, which reports the details
                raise WorkerStopped(f"component '{comp.name}' failed in another worker at tick {tick}")
            drain_log()
            slave = self._slaves[idx]
            fn = "fmi3DoStep" if comp.description.fmi_version.startswith("3") else "fmi2DoStep"
            if status not in _STATUS:
                fn = f"{fn} or a get/set around it"
            prefix = "fmi3" if comp.description.fmi_version.startswith("3") else "fmi2"
            raise FmuCallError(comp.name, fn, prefix + _STATUS.get(status, f"status {status}"),
                               self.plan.tick_time(tick), slave.log)
        self.tick = reached
        if reached >= self.plan.n_end:
            self.ended = RunEnd(reached, "stop", None, self.time_of(reached))
            self.last_tick_pending = True
        return reached

    def time_of(self, n: int) -> float:
        """t0 + n*h without float noise (what users are shown: RunEnd, events, CSV)."""
        return tick_time(self.plan.start_time, self.plan.base_step, n)

    def stop(self, reason: str = "stopped") -> RunEnd:
        """End the run at the current tick boundary (writes queued so far are applied
        and logged first, so none is lost silently)."""
        if self.ended is None:
            if self._queue:
                self._apply_queue()
            self.ended = RunEnd(self.tick, reason, None, self.time_of(self.tick))
            self.last_tick_pending = True
        return self.ended

    def _log_misses(self) -> None:
        """Each deadline the paced loop missed since the last chunk, as a "miss" event at
        the tick reached late (value: its turnaround, ns); beyond the 256 the loop keeps
        between chunks, one "misses" event with the count."""
        misses, untold = self._loop.take_misses()
        for tick, turnaround_ns in misses:
            self._log(Event(tick, None, turnaround_ns, "miss"))
        if untold:
            self._log(Event(misses[-1][0] if misses else self.tick, None, untold, "misses"))

    def _log(self, ev) -> None:
        self.events.append(ev)
        if self._on_event is not None:
            self._on_event(ev)

    def log_control(self, kind: str, value=None, *, name: str | None = None) -> None:
        """Log a run-control command (or a refused write) applied at this tick boundary."""
        self._log(Event(self.tick, name, value, kind))

    def step_cost(self) -> dict[str, tuple[int, int, int, int]]:
        """Per component stepped here: (steps, last ns, max ns, total ns)."""
        if not self._loop:
            return {}
        return {c.name: self._loop.slave_stats(i) for i, c in enumerate(self.plan.components) if i in self.local}

    @property
    def loop(self) -> TickLoop:
        return self._loop

    def close(self) -> None:
        """Terminate and free every FMU; safe to call twice and after a failure."""
        if self._closed:
            return
        self._closed = True
        if self._loop is not None:
            self._loop.close()
            self._loop = None
        for idx, slave in enumerate(self._slaves):
            if slave is None:
                continue
            try:
                if self._initialized:
                    self._watch(idx, "Terminate", -1)
                    slave.terminate()
            except Exception as exc:  # noqa: BLE001 - kept for the run to report after clean-up
                self.close_errors.append(exc)
            try:
                self._watch(idx, "FreeInstance", -1)
                slave.close()
            except Exception as exc:  # noqa: BLE001
                self.close_errors.append(exc)
            self._watch(-1, None, 0)
        self._slaves.clear()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
