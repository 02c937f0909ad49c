"""One variant at a time, in this process: the body of a sweep's task and an optimiser's objective.

    spec = RunSpec.make("ssp_configs/vehicle.ssp", metrics={"v_end": "final(vx)"},
                        scenario="ssp_configs/scenarios/full_throttle_acceleration.json", stop_time=20)
    with Runner(spec) as runner:                 # loads the system once (orchestrator.api.LoadedSystem)
        runner.evaluate({"chassis.m_sprung": 1300})   # -> {"v_end": 47.1}; each call one run
        runner.evaluate({"chassis.m_sprung": 1500})

In a Dask worker, ``run_variant(spec, index, params)`` keeps one Runner per RunSpec for
the life of the worker process, so the load is paid once per worker and each variant
costs its run. It never raises for a variant: a failure is a row with status 'failed'
and its one-line message (a crash of the process is seen by the sweep, see sweep.py).
"""
from __future__ import annotations

import os
import threading
import time
from dataclasses import dataclass, field

import numpy as np

from orchestrator.api import ConfigError, LoadedSystem, Observer, RtcosimError, load_scenario
from io_clients.sweep.metrics import Metric, parse_metric

__all__ = ["RunSpec", "Runner", "run_variant", "active_runs", "exit_soon"]


@dataclass(frozen=True)
class RunSpec:
    """What a worker needs to run any variant of a sweep (plain data, picklable, hashable)."""

    system: str  # absolute path: workers may run in another folder
    metrics: tuple[tuple[str, str], ...]  # (name, expression)
    scenario: str | None = None
    stop_time: float | None = None
    step: float | None = None
    base_params: tuple[tuple[str, object], ...] = field(default=())  # under every variant's own

    @classmethod
    def make(cls, system, *, metrics: dict, scenario=None, stop_time=None, step=None, base_params=None) -> "RunSpec":
        return cls(os.path.abspath(str(system)), tuple((str(k), str(v)) for k, v in metrics.items()),
                   os.path.abspath(str(scenario)) if scenario else None, stop_time, step,
                   tuple((base_params or {}).items()))


class _Traces(Observer):
    """Every tick's value of the signals the metrics read."""

    def __init__(self, slots, t0, h):
        self.slots, self.t0, self.h = slots, t0, h
        self.ticks, self.parts = [], {name: [] for name in slots}

    def on_rows(self, ticks, f64, i64):
        self.ticks.append(np.array(ticks, dtype=np.int64))
        for name, (store, slot) in self.slots.items():
            self.parts[name].append(np.array((f64 if store == 0 else i64)[:, slot], dtype=float))

    def arrays(self):
        ticks = np.concatenate(self.ticks) if self.ticks else np.zeros(0, dtype=np.int64)
        times = self.t0 + ticks * self.h  # each time from its integer tick, never a summed float
        return times, {n: (np.concatenate(p) if p else np.zeros(0)) for n, p in self.parts.items()}


class Runner:
    """A loaded system, a scenario's profiles and parsed metrics. Call order: Runner(spec),
    evaluate(params) as often as wanted, close() (safe twice). Raises at construction
    (ValidationError, ConfigError) what is wrong with the spec, all at load time."""

    def __init__(self, spec: RunSpec):
        self.spec = spec
        self.metrics: list[Metric] = [parse_metric(n, t) for n, t in spec.metrics]
        self.scenario = load_scenario(spec.scenario) if spec.scenario else None
        stop = spec.stop_time if spec.stop_time is not None else (self.scenario.stop_time if self.scenario else None)
        t0 = time.perf_counter()
        self.system = LoadedSystem.open(spec.system, stop_time=stop, step=spec.step)
        try:
            base = {}
            if self.scenario is not None:
                base.update(self.scenario.initial_inputs())
                base.update(dict(self.scenario.initial))
            base.update(dict(spec.base_params))
            self.base_params = base
            plan = self.system.plan(base)
            self.plan = plan
            self.profiles = () if self.scenario is None else tuple(
                (sig.name, tuple(pos), tuple(vals), hold) for sig, pos, vals, hold in self.scenario.profiles(plan))
            self.slots = {}
            problems = []
            for m in self.metrics:
                for name in m.signals:
                    try:
                        sig = plan.signal(name)
                    except KeyError:
                        problems.append(f"metric {m.name}={m.text}: the system {spec.system} has no signal '{name}'; "
                                        f"`rtcosim info {spec.system}` lists them")
                        continue
                    if sig.store not in (0, 1):
                        problems.append(f"metric {m.name}={m.text}: '{name}' is a String signal; metrics read "
                                        "numbers")
                        continue
                    self.slots[name] = (sig.store, sig.slot)
            if problems:
                from orchestrator.api import ValidationError

                raise ValidationError(problems)
        except BaseException:
            self.system.close()
            raise
        self.load_seconds = time.perf_counter() - t0

    def check_params(self, params: dict) -> None:
        """Plan one variant: ValidationError naming every unknown parameter or bad value."""
        self.system.plan({**self.base_params, **params})

    def evaluate(self, params: dict) -> dict[str, float]:
        """One run with ``params`` over the base values; each metric's value. Raises the run's error."""
        traces = _Traces(self.slots, self.plan.start_time, self.plan.base_step)
        self.system.run({**self.base_params, **params}, profiles=self.profiles, observers=[traces])
        times, columns = traces.arrays()
        return {m.name: m.evaluate(times, columns) for m in self.metrics}

    def close(self) -> None:
        self.system.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


_RUNNERS: dict[RunSpec, Runner] = {}  # per worker process: one loaded system per sweep spec
_ACTIVE: dict[str, float] = {}  # per worker process: tag -> time.monotonic() when that variant's run began


def active_runs() -> dict[str, float]:
    """{tag: seconds its run has lasted so far} of the variants running in this process
    (their system already loaded). Called by the sweep's client on each worker
    (``Client.run``, in the worker's event loop, beside the thread a hung FMU holds)."""
    now = time.monotonic()
    return {tag: now - t0 for tag, t0 in list(_ACTIVE.items())}


def exit_soon(code: int = 75) -> int:
    """End this worker process in 50 ms (``os._exit``: a thread stuck in an FMU call cannot be
    stopped any other way); returns the process id at once, so the caller's ``Client.run``
    gets its answer first. The nanny starts a fresh worker, which loads the system anew."""
    threading.Timer(0.05, os._exit, (code,)).start()
    return os.getpid()


def _one_line(exc: BaseException) -> str:
    if isinstance(exc, RtcosimError) and getattr(exc, "problems", None):
        return "; ".join(exc.problems)
    text = str(exc).strip().splitlines()[0] if str(exc).strip() else ""
    return text if isinstance(exc, RtcosimError) else f"{type(exc).__name__}: {text}"


def run_variant(spec: RunSpec, index: int, params: dict, tag: str | None = None) -> dict:
    """The task of one variant: a row with 'variant', 'status' ('ok'/'failed'), 'message',
    the metrics, 'seconds' (the run's wall time), 'cpu_seconds' (its CPU time), 'load_seconds' (nonzero when this call loaded the
    system) and 'worker' (the process id). ``tag``: the name :func:`active_runs` lists the
    run under while it lasts (the sweep's per-variant timeout watches it)."""
    row = {"variant": index, "status": "ok", "message": "", "load_seconds": 0.0, "worker": os.getpid()}
    runner = _RUNNERS.get(spec)
    try:
        if runner is None:
            runner = _RUNNERS[spec] = Runner(spec)
            row["load_seconds"] = runner.load_seconds
        t0, cpu0 = time.perf_counter(), time.thread_time()
        if tag is not None:
            _ACTIVE[tag] = time.monotonic()
        try:
            row.update(runner.evaluate(params))
        finally:
            if tag is not None:
                _ACTIVE.pop(tag, None)
            row["seconds"] = time.perf_counter() - t0
            row["cpu_seconds"] = time.thread_time() - cpu0  # the run steps in this thread: its CPU cost
    except Exception as exc:  # noqa: BLE001 - any failure of one variant is that variant's row
        row.update(status="failed", message=_one_line(exc))
    return row
