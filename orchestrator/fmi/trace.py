"""FMI call trace (``rtcosim run --fmi-trace COMP``): every FMI call of the traced
components, with its arguments (value references, values, times) and its status.

    [brake] fmi2DoStep(currentCommunicationPoint=0.001, communicationStepSize=0.001,
            noSetFMUStatePriorToCurrentCommunicationPoint=1) -> fmi2OK        (one line)
    [brake] fmi2GetReal(vr=[3, 4], nvr=2, value=[0.5, -1.25]) -> fmi2OK

How (zero cost when off): a traced Slave replaces the ctypes functions in its function
tables by ``Tracer.wrap`` wrappers that call the real function, then write one line;
an untraced Slave keeps the bare ctypes functions, so the hot path has no branch. The
compiled tick loop calls FMI functions through pointers from ``Slave.native()``; for a
traced Slave those are ``Tracer.callback`` ctypes callbacks around the same wrappers, so
the C loop's calls are traced too (slower: a debug feature).

A line is written after the call returns (outputs are then known), as one ``write``:
to stderr, or appended to the trace file, which each process opens itself (worker
processes are forked), so lines of different processes never mix within a line. The
run truncates the file once, before any worker starts (``prepare_trace``).
"""
from __future__ import annotations

import ctypes
import os

from orchestrator.errors import ConfigError

__all__ = ["FmiTraceConfig", "Tracer", "check_trace_names", "prepare_trace", "format_call"]

ALL = "*"

# Argument names per FMI function (the standard's), and how each is shown:
#   "" the instance (left out: the line names it), "v" a value, "b" an fmi2Boolean
#   (fmi2True/fmi2False), "p" a pointer (hex), "o" an output scalar (shown after the
#   call), "[n]" an array of the length in argument n
_I = ("c", "")
_V2 = (_I, ("vr", "[nvr]"), ("nvr", "v"), ("value", "[nvr]"))
_V3 = (_I, ("valueReferences", "[nValueReferences]"), ("nValueReferences", "v"), ("values", "[nValues]"),
       ("nValues", "v"))
_SPECS = {
    "fmi2Instantiate": (("instanceName", "v"), ("fmuType", "t"), ("fmuGUID", "v"), ("fmuResourceLocation", "v"),
                        ("functions", "p"), ("visible", "b"), ("loggingOn", "b")),
    "fmi2FreeInstance": (_I,),
    "fmi2SetupExperiment": (_I, ("toleranceDefined", "b"), ("tolerance", "v"), ("startTime", "v"),
                            ("stopTimeDefined", "b"), ("stopTime", "v")),
    "fmi2EnterInitializationMode": (_I,),
    "fmi2ExitInitializationMode": (_I,),
    "fmi2Terminate": (_I,),
    "fmi2DoStep": (_I, ("currentCommunicationPoint", "v"), ("communicationStepSize", "v"),
                   ("noSetFMUStatePriorToCurrentCommunicationPoint", "b")),
    "fmi2GetBooleanStatus": (_I, ("s", "v"), ("value", "o")),
    "fmi2GetRealStatus": (_I, ("s", "v"), ("value", "o")),
    "fmi3InstantiateCoSimulation": (("instanceName", "v"), ("instantiationToken", "v"), ("resourcePath", "v"),
                                    ("visible", "v"), ("loggingOn", "v"), ("eventModeUsed", "v"),
                                    ("earlyReturnAllowed", "v"), ("requiredIntermediateVariables", "p"),
                                    ("nRequiredIntermediateVariables", "v"), ("instanceEnvironment", "p"),
                                    ("logMessage", "p"), ("intermediateUpdate", "p")),
    "fmi3FreeInstance": (_I,),
    "fmi3EnterInitializationMode": (_I, ("toleranceDefined", "v"), ("tolerance", "v"), ("startTime", "v"),
                                    ("stopTimeDefined", "v"), ("stopTime", "v")),
    "fmi3ExitInitializationMode": (_I,),
    "fmi3Terminate": (_I,),
    "fmi3DoStep": (_I, ("currentCommunicationPoint", "v"), ("communicationStepSize", "v"),
                   ("noSetFMUStatePriorToCurrentCommunicationPoint", "v"), ("eventHandlingNeeded", "o"),
                   ("terminateSimulation", "o"), ("earlyReturn", "o"), ("lastSuccessfulTime", "o")),
}
# Model Exchange (the solver loop of fmi/modelexchange.py)
_SPECS.update({
    "fmi2SetTime": (_I, ("time", "v")), "fmi3SetTime": (_I, ("time", "v")),
    "fmi2EnterEventMode": (_I,), "fmi2EnterContinuousTimeMode": (_I,),
    "fmi3EnterEventMode": (_I,), "fmi3EnterContinuousTimeMode": (_I,),
    "fmi2NewDiscreteStates": (_I, ("fmi2eventInfo", "p")),
    "fmi2CompletedIntegratorStep": (_I, ("noSetFMUStatePriorToCurrentPoint", "b"), ("enterEventMode", "o"),
                                    ("terminateSimulation", "o")),
    "fmi3CompletedIntegratorStep": (_I, ("noSetFMUStatePriorToCurrentPoint", "v"), ("enterEventMode", "o"),
                                    ("terminateSimulation", "o")),
    "fmi3UpdateDiscreteStates": (_I, ("discreteStatesNeedUpdate", "o"), ("terminateSimulation", "o"),
                                 ("nominalsOfContinuousStatesChanged", "o"), ("valuesOfContinuousStatesChanged", "o"),
                                 ("nextEventTimeDefined", "o"), ("nextEventTime", "o")),
    "fmi3InstantiateModelExchange": (("instanceName", "v"), ("instantiationToken", "v"), ("resourcePath", "v"),
                                     ("visible", "v"), ("loggingOn", "v"), ("instanceEnvironment", "p"),
                                     ("logMessage", "p")),
})
for _v, _n in (("2", "nx"), ("3", "nContinuousStates")):
    for _fn, _arg in (("SetContinuousStates", "x"), ("GetContinuousStates", "x"),
                      ("GetNominalsOfContinuousStates", "x_nominal"),
                      ("GetDerivatives" if _v == "2" else "GetContinuousStateDerivatives", "derivatives")):
        _SPECS[f"fmi{_v}{_fn}"] = (_I, (_arg, f"[{_n}]"), (_n, "v"))
    _ni = "ni" if _v == "2" else "nEventIndicators"
    _SPECS[f"fmi{_v}GetEventIndicators"] = (_I, ("eventIndicators", f"[{_ni}]"), (_ni, "v"))


def _spec(function: str):
    if function in _SPECS:
        return _SPECS[function]
    if function.startswith(("fmi2Get", "fmi2Set")):
        return _V2
    if function.startswith(("fmi3Get", "fmi3Set")):
        return _V3
    return None  # unknown shape: arguments shown positionally


# ---- where lines go ----------------------------------------------------------------------------------

_fds: dict[tuple[int, str], int] = {}  # (pid, path) -> fd: each process opens the file itself


def _write_line(path: str | None, line: str) -> None:
    data = (line + "\n").encode(errors="replace")
    if path is None:
        fd = 2
    else:
        key = (os.getpid(), path)
        fd = _fds.get(key)
        if fd is None:
            fd = _fds[key] = os.open(path, os.O_WRONLY | os.O_APPEND | os.O_CREAT | os.O_CLOEXEC, 0o644)
    while data:  # one write for a line (O_APPEND: atomic for a regular file); loop only if cut short
        data = data[os.write(fd, data):]


# ---- formatting --------------------------------------------------------------------------------------

def _ptr(x) -> str:
    x = getattr(x, "value", x)  # c_void_p
    if not x:
        return "NULL"
    return hex(x if isinstance(x, int) else ctypes.cast(x, ctypes.c_void_p).value)


def _val(x) -> str:
    x = getattr(x, "value", x)  # ctypes scalars
    if isinstance(x, bytes):
        x = x.decode(errors="replace")
    if isinstance(x, str):
        return repr(x)
    if x is None:
        return "NULL"
    return repr(x)


def _deref(p):
    """The value behind an output pointer: a byref() (Python caller) or a POINTER (C caller)."""
    obj = getattr(p, "_obj", None)
    if obj is not None:
        return _val(obj)
    return _val(p[0]) if p else "NULL"


def _array(p, n) -> str:
    if not p or not n:
        return "[]"
    return "[" + ", ".join(_val(p[i]) for i in range(int(n))) + "]"


def format_call(instance: str, function: str, args, result, status_name) -> str:
    spec = _spec(function)
    shown = []
    if spec is None:
        shown = [_val(a) for a in args[1:]]
    else:
        named = {name: a for (name, _), a in zip(spec, args)}
        for (name, how), a in zip(spec, args):
            if how == "":
                continue
            if how == "v":
                text = _val(a)
            elif how == "b":
                text = "fmi2True" if a else "fmi2False"
            elif how == "t":
                text = {0: "fmi2ModelExchange", 1: "fmi2CoSimulation"}.get(a, _val(a))
            elif how == "p":
                text = _ptr(a)
            elif how == "o":
                text = _deref(a)
            else:  # "[n]"
                text = _array(a, named.get(how[1:-1], 0))
            shown.append(f"{name}={text}")
    line = f"[{instance}] {function}({', '.join(shown)})"
    if function.endswith(("Instantiate", "InstantiateCoSimulation")):
        return f"{line} -> {_ptr(result)}"
    if result is None:
        return line
    return f"{line} -> {status_name(result)}"


# ---- tracing a Slave ---------------------------------------------------------------------------------

class Tracer:
    """Traces one FMU instance's calls (see the module docstring)."""

    def __init__(self, instance: str, path: str | None = None):
        self.instance, self.path = instance, path
        self._callbacks: list = []  # ctypes callbacks handed to C: kept alive with the Slave

    def wrap(self, function: str, real, status_name):
        """``real`` (a ctypes function with argtypes/restype) with every call traced."""
        if real is None or hasattr(real, "fmi_real"):
            return real
        instance, path = self.instance, self.path

        def traced(*args):
            result = real(*args)
            try:
                _write_line(path, format_call(instance, function, args, result, status_name))
            except Exception:  # noqa: BLE001 - a trace must never change what the call did
                pass
            return result

        traced.fmi_real = real
        traced.__name__ = function
        return traced

    def callback(self, traced) -> int:
        """The address of a C-callable function pointer that runs ``traced``."""
        real = traced.fmi_real
        cb = ctypes.CFUNCTYPE(real.restype, *real.argtypes)(traced)
        self._callbacks.append(cb)
        return ctypes.cast(cb, ctypes.c_void_p).value


class FmiTraceConfig:
    """Which components to trace (names, or "*" for all) and where (None: stderr)."""

    def __init__(self, names=(), path: str | None = None):
        self.names, self.path = tuple(names or ()), path or None

    def __bool__(self):
        return bool(self.names)

    def tracer(self, component: str) -> Tracer | None:
        if ALL in self.names or component in self.names:
            return Tracer(component, self.path)
        return None


def check_trace_names(names, components) -> None:
    """ConfigError naming the first traced name that is not a component (nor '*')."""
    known = [c.name for c in components]
    for name in names or ():
        if name != ALL and name not in known:
            raise ConfigError(f"--fmi-trace {name}: no component of that name (components: "
                              f"{', '.join(known) or 'none'}; '*' traces all)")


def prepare_trace(names, path: str | None, components) -> None:
    """Check the traced names against the system's components and start the trace file
    empty. Call once per run, before any worker starts."""
    check_trace_names(names, components)
    if names and path:
        try:
            with open(path, "w"):
                pass
        except OSError as exc:
            raise ConfigError(f"--fmi-trace-file {path}: cannot write it ({exc.strerror})") from None
