"""Model Exchange FMUs behind the co-simulation Slave interface: rtcosim's own solver loop.

A Model Exchange FMU has no doStep: its importer integrates the continuous states and
handles the events. ``ModelExchangeSlave`` does that inside ``do_step(t, h)``, so the
engine steps it like any co-simulation slave (inputs set at the communication point t,
held over the step; outputs read after it, at t + h): the tick loop calls a doStep-shaped
callback from ``native()``, and nothing above this module asks which interface it drives.

One macro step [t, t + h] (FMI 2.0, 3.2.2 / 3.2.3):

    before integrating, the event indicators are compared with their domain at the end of
    the previous step (an input set at t may have moved one across zero: an event at t);
    repeat until t + h: integrate to min(t + h, nextEventTime), stopping at a state event
    (an event indicator changing its domain, z > 0 <-> z <= 0, located inside the step),
    then fmi2CompletedIntegratorStep (a step event when it asks for event mode); on a
    state, time or step event: fmi2EnterEventMode, the event iteration
    (fmi2NewDiscreteStates while newDiscreteStatesNeeded), fmi2EnterContinuousTimeMode,
    re-read the states if they changed and restart the solver there.

A terminateSimulation (from the event iteration or completedIntegratorStep) ends the
step at that time: ``do_step`` returns StepResult('terminated', t_event), as a
co-simulation FMU reports fmi2Terminated with its last successful time.

Solvers (``SolverOptions``, chosen per component, see ``parse_solver``):
  cvode   SUNDIALS CVode (BDF, dense Newton) through fmpy's binding ``fmpy.sundials`` with
          its root finding for state events; for an FMU with inputs the stop time is set to
          each communication point, so CVode never integrates past it with inputs that are
          about to change (without inputs it steps freely and interpolates, as fmpy does).
  rk4     classic Runge-Kutta, fixed internal step (each macro segment split into equal
          steps no longer than ``step``), state events located by bisection on the step.
  euler   explicit Euler, likewise.

Call order and ownership are the Slave's (see ``slave``); ``close()`` frees the solver
and the instance and is safe twice.
"""
from __future__ import annotations

import ctypes
import math
import os
from ctypes import CFUNCTYPE, POINTER, Structure, byref, c_bool, c_char_p, c_double, c_int, c_int32, c_size_t, c_void_p
from pathlib import Path
from dataclasses import dataclass, replace

import numpy as np

from orchestrator.errors import ConfigError, FmuCallError, FmuLoadError
from orchestrator.fmi.description import FmuDescription, read_description
from orchestrator.fmi.slave import (NativeHandle, StepResult, _address, _fmilog, _fn, _Fmi2Slave, _Fmi3Slave,
                                    _log_by_env, drain_log, open_slave)

__all__ = ["SolverOptions", "parse_solver", "ModelExchangeSlave", "open_model_exchange", "open_component",
           "cvode_available",
           "SOLVERS", "DEFAULT_TOLERANCE", "DEFAULT_FIXED_STEP"]

SOLVERS = ("cvode", "rk4", "euler")
DEFAULT_TOLERANCE = 1e-6  # CVode's relative tolerance (absolute: this times each state's nominal)
DEFAULT_FIXED_STEP = 1e-3  # rk4/euler internal step [s], at most the communication step


@dataclass(frozen=True)
class SolverOptions:
    """How rtcosim integrates one Model Exchange component."""

    method: str = "cvode"  # one of SOLVERS
    tolerance: float = DEFAULT_TOLERANCE  # cvode: relative tolerance
    step: float | None = None  # rk4/euler: internal step (None: DEFAULT_FIXED_STEP)

    def text(self) -> str:
        if self.method == "cvode":
            return f"cvode:rtol={self.tolerance:g}"
        return f"{self.method}:h={self.step or DEFAULT_FIXED_STEP:g}"


def parse_solver(text: str, where: str) -> SolverOptions:
    """'cvode', 'cvode:rtol=1e-8', 'rk4:h=1e-4', 'euler:h=1e-5' -> SolverOptions;
    ConfigError (one line, naming ``where``) otherwise."""
    hint = "write cvode, cvode:rtol=1e-8, rk4:h=1e-4 or euler:h=1e-5"
    method, _, rest = str(text).strip().partition(":")
    method = method.strip().lower()
    if method not in SOLVERS:
        raise ConfigError(f"{where}: solver '{text}' is unknown; {hint}")
    opts = {}
    for item in filter(None, (x.strip() for x in rest.split(","))):
        key, eq, value = item.partition("=")
        key = key.strip()
        allowed = "rtol" if method == "cvode" else "h"
        if not eq or key != allowed:
            raise ConfigError(f"{where}: solver option '{item}' is not valid for {method} (it takes {allowed}=...); "
                              f"{hint}")
        try:
            number = float(value)
        except ValueError:
            number = math.nan
        if not (number > 0 and math.isfinite(number)):
            raise ConfigError(f"{where}: solver option {key}={value.strip()} must be a positive number; {hint}")
        opts[key] = number
    if method == "cvode":
        return SolverOptions("cvode", tolerance=opts.get("rtol", DEFAULT_TOLERANCE))
    return SolverOptions(method, step=opts.get("h"))


_cvode_problem: list = []


def cvode_available() -> str | None:
    """None when fmpy's SUNDIALS binding loads, else why not (one line)."""
    if not _cvode_problem:
        try:
            import fmpy.sundials  # noqa: F401
            _cvode_problem.append(None)
        except Exception as exc:  # a missing library raises OSError, a wrong version Exception
            _cvode_problem.append(f"fmpy.sundials does not load ({str(exc).splitlines()[0] if str(exc) else exc!r})")
    return _cvode_problem[0]


class _EventInfo(Structure):
    _fields_ = [("newDiscreteStatesNeeded", c_int), ("terminateSimulation", c_int),
                ("nominalsOfContinuousStatesChanged", c_int), ("valuesOfContinuousStatesChanged", c_int),
                ("nextEventTimeDefined", c_int), ("nextEventTime", c_double)]


_STEP_CB = CFUNCTYPE(c_int, c_void_p, c_double, c_double, c_int)
_BSTAT_CB = CFUNCTYPE(c_int, c_void_p, c_int, POINTER(c_int32))
_RSTAT_CB = CFUNCTYPE(c_int, c_void_p, c_int, POINTER(c_double))
_MAX_EVENT_ITERATIONS = 1000


def _close(a: float, b: float) -> bool:
    """Equal up to rounding of a time (1e-12 relative, at least 1e-12 s)."""
    return math.isfinite(a) and math.isfinite(b) and abs(a - b) <= 1e-12 * max(1.0, abs(a), abs(b))


class ModelExchangeSlave:
    """A Model Exchange instance stepped as a co-simulation slave (module docstring): the
    solver loop, version-neutral; mixed into the FMI 2 / FMI 3 slave (_Me2Slave, _Me3Slave),
    which give the function names (``_N``), the event-iteration and completed-step calls
    and the doStep-shaped callbacks for the tick loop."""

    _interface_text = "Model Exchange"
    _N: dict = {}

    def __init__(self, fmu_path: str, name: str, *, solver: SolverOptions, description: FmuDescription,
                 logging_on: bool = False, trace=None):
        self.solver = solver
        self._solver = None
        self._callbacks_keep: list = []
        self._ended_at: float | None = None
        self.nx, self.nz = description.n_states, description.n_event_indicators
        # inputs change at communication points: CVode must not integrate past them
        self.has_inputs = any(v.causality == "input" for v in description.variables)
        # the binary named by <ModelExchange> (it may differ from the co-simulation one)
        super().__init__(fmu_path, name, description=replace(
            description, model_identifier=description.model_exchange_identifier), logging_on=logging_on, trace=trace)

    def _bind(self):
        super()._bind()
        me = self._me_functions(self._lib)
        missing = [k for k, f in me.items() if f is None]
        if missing:
            raise FmuLoadError(f"{self.fmu_path}: the binary lacks {', '.join(missing)}; it is not a complete "
                               f"FMI {self.description.fmi_version} Model Exchange FMU")
        self._f.update(me)

    def _me_functions_2(self, L):
        v, pd = c_void_p, POINTER(c_double)
        return {
            "fmi2EnterEventMode": _fn(L, "fmi2EnterEventMode", c_int, v),
            "fmi2NewDiscreteStates": _fn(L, "fmi2NewDiscreteStates", c_int, v, POINTER(_EventInfo)),
            "fmi2EnterContinuousTimeMode": _fn(L, "fmi2EnterContinuousTimeMode", c_int, v),
            "fmi2CompletedIntegratorStep": _fn(L, "fmi2CompletedIntegratorStep", c_int, v, c_int, POINTER(c_int),
                                               POINTER(c_int)),
            "fmi2SetTime": _fn(L, "fmi2SetTime", c_int, v, c_double),
            "fmi2SetContinuousStates": _fn(L, "fmi2SetContinuousStates", c_int, v, pd, c_size_t),
            "fmi2GetDerivatives": _fn(L, "fmi2GetDerivatives", c_int, v, pd, c_size_t),
            "fmi2GetEventIndicators": _fn(L, "fmi2GetEventIndicators", c_int, v, pd, c_size_t),
            "fmi2GetContinuousStates": _fn(L, "fmi2GetContinuousStates", c_int, v, pd, c_size_t),
            "fmi2GetNominalsOfContinuousStates": _fn(L, "fmi2GetNominalsOfContinuousStates", c_int, v, pd, c_size_t),
        }

    # -- FMI calls with the vectors of this instance --------------------------------------
    def _call(self, function: str, *args) -> int:
        return self._check(function, self._f[function](self._instance, *args))

    def _vec(self, function: str, arr: np.ndarray, ptr) -> np.ndarray:
        self._call(function, ptr, len(arr))
        return arr

    def _bind_hot_path(self) -> None:
        """Work vectors with their ctypes pointers, and the functions the solvers call most,
        made once (after tracing has wrapped the function table)."""
        pd = POINTER(c_double)
        self._xbuf, self._dxbuf, self._zbuf = np.empty(self.nx), np.empty(self.nx), np.empty(self.nz)
        self._xptr, self._dxptr, self._zptr = (b.ctypes.data_as(pd) for b in (self._xbuf, self._dxbuf, self._zbuf))
        f = self._f
        n = self._N
        self._fn_time, self._fn_set_x, self._fn_der = f[n["time"]], f[n["set_x"]], f[n["der"]]

    def _set_state(self, t: float, x: np.ndarray) -> None:
        inst = self._instance
        self._xbuf[:] = x
        st = self._fn_time(inst, t)
        if self.nx:
            st = max(st, self._fn_set_x(inst, self._xptr, self.nx))
        if st > 1:
            self._check(f"{self._N['time']}/{self._N['set_x']}", st)

    def derivatives(self, t: float, x: np.ndarray) -> np.ndarray:
        """dx/dt at (t, x), a new array (the FMU's time and states are left at t, x)."""
        self._set_state(t, x)
        st = self._fn_der(self._instance, self._dxptr, self.nx)
        if st > 1:
            self._check(self._N["der"], st)
        return self._dxbuf.copy()

    def indicators(self) -> np.ndarray:
        return self._vec(self._N["z"], self._zbuf, self._zptr).copy()

    def states(self) -> np.ndarray:
        return self._vec(self._N["x"], self._xbuf, self._xptr).copy()

    # -- initialization and events -------------------------------------------------------
    def exit_initialization(self):
        super().exit_initialization()  # FMI 2 and 3 ME: now in event mode
        self._bind_hot_path()
        t0 = self.time or 0.0
        self._t = t0
        self._next_event = math.inf
        self._event_iteration(t0)
        if self._ended_at is None:
            self._start_solver(t0)

    def _event_iteration(self, t: float) -> bool:
        """The FMU is in event mode at ``t``: iterate newDiscreteStates, then continuous-time
        mode. True when the continuous states or their nominals changed (restart the solver)."""
        changed = False
        for _ in range(_MAX_EVENT_ITERATIONS):
            again, terminate, states_changed, next_time = self._update_discrete()
            changed |= states_changed
            if terminate:
                self._ended_at = t
                drain_log()
                return changed
            if not again:
                break
        else:
            raise FmuCallError(self.name, self._N["update"], f"discrete states still to update after "
                               f"{_MAX_EVENT_ITERATIONS} event iterations (an event loop)", t, self.log)
        if next_time <= t and math.isfinite(next_time):
            raise FmuCallError(self.name, self._N["update"], f"nextEventTime {next_time!r} is not after the "
                               "current time", t, self.log)
        self._next_event = next_time
        self._call(self._N["cont"])
        drain_log()
        return changed

    def _handle_event(self, t: float) -> None:
        self._call(self._N["event"])
        self._event_iteration(t)
        if self._ended_at is None:
            self._restart(t)

    def _start_solver(self, t0: float) -> None:
        if self.solver.method == "cvode":
            problem = cvode_available()
            if problem is not None:
                raise FmuLoadError(f"component '{self.name}': solver cvode is not available: {problem}; "
                                   "choose a fixed-step solver (--solver NAME=rk4:h=1e-4)")
            self._solver = _CVode(self, t0)
        else:
            self._solver = _FixedStep(self, t0)
        self._z = self.indicators() if self.nz else None

    def _restart(self, t: float) -> None:
        self._solver.restart(t)
        self._z = self.indicators() if self.nz else None

    # -- the step ------------------------------------------------------------------------
    def do_step(self, t: float, h: float) -> StepResult:
        self.time = t
        if self._ended_at is not None:
            return StepResult("terminated", self._ended_at)
        t_end = t + h
        self._t = t
        if self.nz:  # an input set at t moved an indicator across zero: an event at t
            self._call(self._N["time"], t)
            z = self.indicators()
            if np.any((z > 0) != (self._z > 0)):
                self._handle_event(t)
        while self._ended_at is None and not _close(self._t, t_end) and self._t < t_end:
            stop = t_end
            if self._next_event <= t_end or _close(self._next_event, t_end):
                stop = self._next_event
            if stop <= self._t or _close(stop, self._t):  # a time event now (announced at or before t)
                self._handle_event(self._t)
                continue
            reached, state_event = self._solver.advance(self._t, stop)
            self._t = self.time = reached
            event = state_event or _close(reached, self._next_event)
            if self.description.needs_completed_integrator_step:
                enter, term = self._completed_step()
                if term:
                    self._ended_at = reached
                    break
                event |= enter
            if event:
                self._handle_event(reached)
            elif self.nz:
                self._z = self.indicators()
        drain_log()
        if self._ended_at is not None:
            return StepResult("terminated", self._ended_at)
        self.time = t_end
        return StepResult("ok")

    def _native_log(self, exc) -> None:
        """Keep a failure inside a callback as a log line (the engine reports the doStep)."""
        msgs = _log_by_env.setdefault(self._env, [])
        msgs.append(f"[rtcosim {self.solver.method}] {str(exc).splitlines()[0] if str(exc) else exc!r}")

    def close(self) -> None:
        solver, self._solver = self._solver, None
        if solver is not None:
            solver.close()
        super().close()


class _Me2Slave(ModelExchangeSlave, _Fmi2Slave):
    """FMI 2.0 Model Exchange."""

    _FMU_TYPE = 0  # fmi2ModelExchange
    _OPTIONAL = ("fmi2GetBooleanStatus", "fmi2GetRealStatus", "fmi2DoStep")
    _N = {"time": "fmi2SetTime", "set_x": "fmi2SetContinuousStates", "der": "fmi2GetDerivatives",
          "z": "fmi2GetEventIndicators", "x": "fmi2GetContinuousStates", "nom": "fmi2GetNominalsOfContinuousStates",
          "event": "fmi2EnterEventMode", "cont": "fmi2EnterContinuousTimeMode", "update": "fmi2NewDiscreteStates",
          "done": "fmi2CompletedIntegratorStep"}

    def _me_functions(self, L):
        return self._me_functions_2(L)

    def _update_discrete(self):
        info = _EventInfo()
        info.newDiscreteStatesNeeded = 1
        self._call("fmi2NewDiscreteStates", byref(info))
        return (bool(info.newDiscreteStatesNeeded), bool(info.terminateSimulation),
                bool(info.valuesOfContinuousStatesChanged or info.nominalsOfContinuousStatesChanged),
                info.nextEventTime if info.nextEventTimeDefined else math.inf)

    def _completed_step(self):
        enter, term = c_int(0), c_int(0)
        self._call("fmi2CompletedIntegratorStep", 1, byref(enter), byref(term))
        return bool(enter.value), bool(term.value)

    # -- the tick loop's view (FMI 2 adapter: discard + fmi2Terminated): doStep-shaped callbacks around do_step --------------------
    def native(self) -> NativeHandle:
        h = super().native()

        def step(_inst, t, step_size, _no_set_prior):
            try:
                return 0 if self.do_step(t, step_size).status == "ok" else 2  # discard + terminated
            except Exception as exc:  # reported by the engine as fmi2DoStep failing, with this log line
                self._native_log(exc)
                return 3

        def bool_status(_inst, kind, value):
            value[0] = int(kind == 3 and self._ended_at is not None)  # fmi2Terminated
            return 0

        def real_status(_inst, kind, value):
            value[0] = self._ended_at if self._ended_at is not None else (self.time or 0.0)  # last successful time
            return 0

        cbs = (_STEP_CB(step), _BSTAT_CB(bool_status), _RSTAT_CB(real_status))
        self._callbacks_keep.append(cbs)
        addr = [ctypes.cast(cb, c_void_p).value for cb in cbs]
        return replace(h, do_step=addr[0], bool_status=addr[1], real_status=addr[2])



_STEP3_CB = CFUNCTYPE(c_int, c_void_p, c_double, c_double, c_bool, POINTER(c_bool), POINTER(c_bool), POINTER(c_bool),
                      POINTER(c_double))


class _Me3Slave(ModelExchangeSlave, _Fmi3Slave):
    """FMI 3.0 Model Exchange."""

    _OPTIONAL = ("fmi3InstantiateCoSimulation", "fmi3DoStep")
    _N = {"time": "fmi3SetTime", "set_x": "fmi3SetContinuousStates", "der": "fmi3GetContinuousStateDerivatives",
          "z": "fmi3GetEventIndicators", "x": "fmi3GetContinuousStates", "nom": "fmi3GetNominalsOfContinuousStates",
          "event": "fmi3EnterEventMode", "cont": "fmi3EnterContinuousTimeMode", "update": "fmi3UpdateDiscreteStates",
          "done": "fmi3CompletedIntegratorStep"}

    def _me_functions(self, L):
        v, pd, pb = c_void_p, POINTER(c_double), POINTER(c_bool)
        f = {name: _fn(L, name, c_int, v, pd, c_size_t) for name in (
            "fmi3SetContinuousStates", "fmi3GetContinuousStateDerivatives", "fmi3GetEventIndicators",
            "fmi3GetContinuousStates", "fmi3GetNominalsOfContinuousStates")}
        f.update({
            "fmi3InstantiateModelExchange": _fn(L, "fmi3InstantiateModelExchange", v, c_char_p, c_char_p, c_char_p,
                                                c_bool, c_bool, v, v),
            "fmi3SetTime": _fn(L, "fmi3SetTime", c_int, v, c_double),
            "fmi3EnterEventMode": _fn(L, "fmi3EnterEventMode", c_int, v),
            "fmi3EnterContinuousTimeMode": _fn(L, "fmi3EnterContinuousTimeMode", c_int, v),
            "fmi3UpdateDiscreteStates": _fn(L, "fmi3UpdateDiscreteStates", c_int, v, pb, pb, pb, pb, pb, pd),
            "fmi3CompletedIntegratorStep": _fn(L, "fmi3CompletedIntegratorStep", c_int, v, c_bool, pb, pb),
        })
        return f

    def _instantiate(self, logging_on):
        ffi, log = _fmilog()
        self._log_cb = c_void_p(_address(ffi, ffi.addressof(log, "rt_fmi3_log")))
        res = str(Path(self._ext.dir, "resources").resolve()) + os.sep
        self._instance = self._f["fmi3InstantiateModelExchange"](
            self.name.encode(), self.description.guid.encode(), res.encode(), False, bool(logging_on),
            c_void_p(self._env), self._log_cb)
        drain_log()
        if not self._instance:
            raise FmuCallError(self.name, "fmi3InstantiateModelExchange", "NULL (instantiation failed)", None, self.log)

    def _update_discrete(self):
        again, term, nominals, values, defined, next_time = (c_bool(), c_bool(), c_bool(), c_bool(), c_bool(),
                                                             c_double())
        self._call("fmi3UpdateDiscreteStates", byref(again), byref(term), byref(nominals), byref(values),
                   byref(defined), byref(next_time))
        return again.value, term.value, nominals.value or values.value, next_time.value if defined.value else math.inf

    def _completed_step(self):
        enter, term = c_bool(), c_bool()
        self._call("fmi3CompletedIntegratorStep", True, byref(enter), byref(term))
        return enter.value, term.value

    def native(self) -> NativeHandle:
        h = super().native()

        def step(_inst, t, step_size, _no_set_prior, event, terminate, early, last):
            try:
                r = self.do_step(t, step_size)
            except Exception as exc:  # reported by the engine as fmi3DoStep failing, with this log line
                self._native_log(exc)
                return 3
            event[0], early[0] = False, False
            terminate[0] = r.status != "ok"
            last[0] = r.last_time if r.last_time is not None else t + step_size
            return 0

        cb = _STEP3_CB(step)
        self._callbacks_keep.append(cb)
        return replace(h, do_step=ctypes.cast(cb, c_void_p).value)


class _FixedStep:
    """Explicit Runge-Kutta (rk4) or Euler with a fixed internal step; state events located
    by bisection of the step's length (the step is re-taken from its start)."""

    def __init__(self, slave: ModelExchangeSlave, t0: float):
        self.s = slave
        self.h = slave.solver.step or DEFAULT_FIXED_STEP
        self.rk4 = slave.solver.method == "rk4"
        self.x = slave.states() if slave.nx else np.empty(0)

    def restart(self, t: float) -> None:
        self.x = self.s.states() if self.s.nx else np.empty(0)

    def _step(self, t: float, x: np.ndarray, dt: float) -> np.ndarray:
        f = self.s.derivatives
        if not self.rk4:
            return x + dt * f(t, x)
        k1 = f(t, x)
        k2 = f(t + dt / 2, x + dt / 2 * k1)
        k3 = f(t + dt / 2, x + dt / 2 * k2)
        k4 = f(t + dt, x + dt * k3)
        return x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)

    def _z_at(self, t: float, x: np.ndarray) -> np.ndarray:
        self.s._set_state(t, x)
        return self.s.indicators()

    def advance(self, t0: float, t1: float) -> tuple[float, bool]:
        """Integrate from t0 to t1; stops early at the first state event. Leaves the FMU at
        the returned time and states."""
        s, x = self.s, self.x
        n = max(1, math.ceil((t1 - t0) / self.h - 1e-9))
        dt = (t1 - t0) / n
        z0 = s._z
        for i in range(n):
            ta = t0 + i * dt
            tb = t1 if i == n - 1 else t0 + (i + 1) * dt  # from the index, never summed
            xb = self._step(ta, x, tb - ta)
            if s.nz:
                zb = self._z_at(tb, xb)
                if np.any((zb > 0) != (z0 > 0)):
                    tb, xb = self._locate(ta, x, tb, xb, z0)
                    self.x = xb
                    s._set_state(tb, xb)
                    return tb, True
                z0 = zb
            x = xb
        self.x = x
        s._set_state(t1, x)
        return t1, False

    def _locate(self, ta, xa, tb, xb, za):
        """Bisect [ta, tb] for the first domain change of an indicator; returns the time
        just after it (the indicator in its new domain) and the states there."""
        lo, hi, x_hi = ta, tb, xb
        for _ in range(100):
            if hi - lo <= 1e-13 * max(1.0, abs(hi)):
                break
            mid = 0.5 * (lo + hi)
            xm = self._step(ta, xa, mid - ta)
            if np.any((self._z_at(mid, xm) > 0) != (za > 0)):
                hi, x_hi = mid, xm
            else:
                lo = mid
        return hi, x_hi

    def close(self) -> None:
        pass


class _NoInput:
    """fmpy's CVodeSolver applies inputs in its root function: ours are held over the step."""

    @staticmethod
    def apply(t):
        pass


class _CVode:
    """SUNDIALS CVode through fmpy.sundials (its CVodeSolver and libraries, used as they are)."""

    def __init__(self, slave: ModelExchangeSlave, t0: float):
        from fmpy.sundials import CVodeSolver
        from fmpy.sundials import cvode as _cv

        self.s = slave
        self._error: list = []
        self._set_stop = _fn(_cv.sundials_cvode, "CVodeSetStopTime", c_int, c_void_p, c_double)
        s = slave

        def guarded(f):
            def call(*args):
                if self._error:
                    return
                try:
                    f(*args)
                except Exception as exc:  # raised after CVode returns (never through the C frames)
                    self._error.append(exc)
            return call

        N = slave._N
        # fmpy hands the callbacks POINTER(c_double) vectors of its N_Vectors, passed on as they are
        self.solver = CVodeSolver(
            nx=s.nx, nz=s.nz,
            get_x=guarded(lambda p, n: s._call(N["x"], p, n)),
            set_x=guarded(lambda p, n: s._call(N["set_x"], p, n)),
            get_dx=guarded(lambda p, n: s._call(N["der"], p, n)),
            get_z=guarded(lambda p, n: s._call(N["z"], p, n)),
            get_nominals=guarded(lambda p, n: s._call(N["nom"], p, n)),
            set_time=guarded(lambda t: s._call(N["time"], t)),
            input=_NoInput(), startTime=t0, relativeTolerance=slave.solver.tolerance, maxNumSteps=100000)
        self._raise()

    def _raise(self):
        if self._error:
            exc = self._error.pop()
            self._error.clear()
            raise exc

    def restart(self, t: float) -> None:
        self.solver.reset(t)
        self._raise()

    def advance(self, t0: float, t1: float) -> tuple[float, bool]:
        if self.s.has_inputs:  # never past the communication point, where inputs may change
            self._set_stop(self.solver.cvode_mem, t1)
        try:
            _flag, roots, reached = self.solver.step(t0, t1)
        except RuntimeError as exc:  # fmpy's message names the CVode error
            self._raise()
            raise FmuCallError(self.s.name, "CVode", str(exc).splitlines()[0], t0, self.s.log) from None
        self._raise()
        if _close(reached, t1):
            reached = t1
        # CVodeSolver.step has set the FMU's states; its time is set here (roots: a state event)
        self.s._call(self.s._N["time"], reached)
        return reached, bool(np.any(roots))

    def close(self) -> None:
        self.solver = None  # fmpy's CVodeSolver frees CVode's memory when collected


def open_model_exchange(fmu_path: str, name: str, *, solver: SolverOptions, description: FmuDescription,
                        logging_on: bool = False, trace=None) -> ModelExchangeSlave:
    """Instantiate the FMU's Model Exchange interface, stepped by ``solver``."""
    if not description.has_model_exchange:
        raise FmuLoadError(f"{fmu_path}: component '{name}' is to run as Model Exchange (solver "
                           f"{solver.method}), but the FMU has no <ModelExchange> interface; drop the solver option")
    cls = _Me3Slave if description.fmi_version.startswith("3") else _Me2Slave
    return cls(fmu_path, name, solver=solver, description=description, logging_on=logging_on,
                              trace=trace)


def open_component(fmu_path: str, name: str, *, description: FmuDescription | None = None, logging_on: bool = False,
                   trace=None, solver: SolverOptions | None = None):
    """The slave of one planned component: its Model Exchange interface stepped by
    ``solver`` when one is given (``ComponentPlan.solver``), else ``slave.open_slave``."""
    if solver is None:
        return open_slave(fmu_path, name, description=description, logging_on=logging_on, trace=trace)
    if description is None:
        description = read_description(fmu_path)
    return open_model_exchange(fmu_path, name, solver=solver, description=description, logging_on=logging_on,
                               trace=trace)
