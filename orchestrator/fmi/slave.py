"""One FMU instance behind one version-neutral interface.

Two thin ctypes layers, one per FMI version (``_Fmi2Api``, ``_Fmi3Api``), each routing
every call through ``_check`` which turns a bad status into a typed ``FmuCallError``
naming the instance, the FMI function, the sim time and the FMU's own log messages.
Above them, ``Slave`` speaks in canonical types and wire codes only (see
``description``); nothing that uses a Slave asks which FMI version it drives.

Call order (the FMI state machine; the Slave enforces nothing beyond what the FMU
itself does):

    slave = open_slave(fmu_path, instance_name)      # extract, load, instantiate
    slave.setup_experiment(start, stop)              # FMI 2: setupExperiment; FMI 3: kept
    slave.set(...)                                   # parameters, start values (instantiated)
    slave.enter_initialization_mode()                # (or initialize_with(values, start, stop))
    slave.set(...) / slave.get(...)                  # inputs, initialization-mode-only values
    slave.set_array(...) / slave.get_array(...)      # FMI 3 array variables (one VR, n values)
    slave.exit_initialization()
    slave.do_step(t, h) ... or hand slave.native() to the tick loop
    slave.terminate()
    slave.close()                                    # free instance, delete extraction; idempotent

Tracing (``open_slave(..., trace=Tracer(...))``, see ``trace``): a traced Slave's
function tables hold tracing wrappers and ``native()`` hands the tick loop callbacks
around them; an untraced Slave holds the bare ctypes functions (no cost when off).

Ownership: the Slave owns the FMU instance, the loaded library and the extraction
folder; ``close()`` releases all three and may be called any number of times.
"""
from __future__ import annotations

import ctypes
import os
import shutil
import sys
import zipfile
from ctypes import (POINTER, byref, c_bool, c_char_p, c_double, c_float, c_int, c_int8, c_int16, c_int32,
                    c_int64, c_size_t, c_uint8, c_uint16, c_uint32, c_uint64, c_void_p)
from dataclasses import dataclass
from pathlib import Path

from orchestrator import native
from orchestrator.native import FMILOG
from orchestrator.errors import FmuCallError, FmuError, FmuLoadError
from orchestrator.fmi.preflight import elf_problem, missing_binary_problem, platform_folders
from orchestrator.tempdirs import make_dir
from orchestrator.fmi.description import (INT_RANGES, WIRE_BOOL, WIRE_BOOL2, WIRE_F32, WIRE_F64, WIRE_I8, WIRE_I16,
                                          WIRE_I32, WIRE_I64, WIRE_STR, WIRE_U8, WIRE_U16, WIRE_U32, WIRE_U64,
                                          FmuDescription, read_description)

__all__ = ["Slave", "open_slave", "NativeHandle", "StepResult", "drain_log", "settable_before_initialization"]

_STATUS2 = ["fmi2OK", "fmi2Warning", "fmi2Discard", "fmi2Error", "fmi2Fatal", "fmi2Pending"]
_STATUS3 = ["fmi3OK", "fmi3Warning", "fmi3Discard", "fmi3Error", "fmi3Fatal"]
MAX_FMU_BYTES = 2 << 30  # extraction limit for one FMU archive
_extraction_root: list[str | None] = [None]


def set_extraction_root(path: str | None) -> None:
    """Extract FMUs below ``path`` (None: the system temp folder). A supervisor sets a
    per-run folder before forking workers, so it can remove a crashed worker's FMUs."""
    _extraction_root[0] = path

_WIRE_CTYPES = {WIRE_F64: c_double, WIRE_F32: c_float, WIRE_I8: c_int8, WIRE_U8: c_uint8, WIRE_I16: c_int16,
                WIRE_U16: c_uint16, WIRE_I32: c_int32, WIRE_U32: c_uint32, WIRE_I64: c_int64, WIRE_U64: c_uint64,
                WIRE_BOOL: c_bool, WIRE_BOOL2: c_int32, WIRE_STR: c_char_p}


def _fmilog():
    """(ffi, lib) of the FMU log capture, orchestrator._fmilog (fmilog.h, built like the tick loop)."""
    return native.load("fmilog")


def _address(ffi, cdata) -> int:
    return int(ffi.cast("uintptr_t", cdata))


_env_counter = [0]
_log_by_env: dict[int, list[str]] = {}
_pop_buffers: list = []


def drain_log() -> None:
    """Move messages from the C ring buffer to each instance's Python-side log."""
    ffi, lib = _fmilog()
    if not _pop_buffers:
        _pop_buffers.extend((ffi.new("int64_t *"), ffi.new("int32_t *"), ffi.new("char[]", FMILOG.LOG_CATEGORY_LEN),
                             ffi.new("char[]", FMILOG.LOG_TEXT_LEN)))
    env, status, cat, text = _pop_buffers
    while lib.rt_log_pop(env, status, cat, len(cat), text, len(text)):
        msgs = _log_by_env.setdefault(env[0], [])
        msgs.append(f"[{ffi.string(cat).decode(errors='replace')}] {ffi.string(text).decode(errors='replace')}")
        del msgs[:-200]  # keep the newest 200 per instance


@dataclass(frozen=True)
class StepResult:
    status: str  # 'ok', 'terminated'
    last_time: float | None = None


@dataclass(frozen=True)
class NativeHandle:
    """What the compiled tick loop needs to drive this instance without Python."""

    instance: int
    version: int  # 2 or 3: selects the C adapters once, at plan-build time
    do_step: int
    bool_status: int  # FMI 2 fmi2GetBooleanStatus (0 for FMI 3)
    real_status: int  # FMI 2 fmi2GetRealStatus
    getters: dict  # wire -> function address
    setters: dict


def settable_before_initialization(var) -> bool:
    """May ``var`` be set in the instantiated state, before EnterInitializationMode?
    FMI 2.0 (4.2.4) and FMI 3.0 (the Instantiated state): every variable with variability
    other than constant whose initial is exact or approx; parameters default to exact
    (2.0 table 4.2.2 / 3.0 2.4.7.5); inputs (which must have a start value) too, as fmpy
    and libcosim set them there. Everything else (a calculated parameter's initial
    calculated, a variable without initial or start) is left for initialization mode."""
    if var.variability == "constant":
        return False
    initial = var.initial
    if initial is None:
        if var.causality in ("parameter", "structuralParameter", "input"):
            return True
        if var.causality in ("output", "local") and var.start is not None:
            return True  # with a start value the default initial is exact or approx
        return False
    return initial in ("exact", "approx")


class _Extraction:
    """An FMU archive extracted into a private temp folder, safely (no zip-slip)."""

    def __init__(self, fmu_path: str):
        self.fmu_path = fmu_path
        if os.path.isdir(fmu_path):
            self.dir, self.owned = fmu_path, False
            return
        if not os.path.exists(fmu_path):
            raise FmuLoadError(f"{fmu_path}: FMU file not found; check the component's source path")
        self.dir, self.owned = make_dir("rtcosim-fmu-", dir=_extraction_root[0]), True
        try:
            with zipfile.ZipFile(fmu_path) as zf:
                total = 0
                root = os.path.realpath(self.dir)
                for info in zf.infolist():
                    target = os.path.realpath(os.path.join(root, info.filename))
                    if not (target == root or target.startswith(root + os.sep)):
                        raise FmuLoadError(f"{fmu_path}: archive member {info.filename!r} would land outside "
                                           "the extraction folder; the FMU is malformed or malicious")
                    total += info.file_size
                    if total > MAX_FMU_BYTES:
                        raise FmuLoadError(f"{fmu_path}: archive unpacks to more than {MAX_FMU_BYTES} bytes")
                zf.extractall(self.dir)
        except zipfile.BadZipFile:
            self.remove()
            raise FmuLoadError(f"{fmu_path}: not an FMU (not a zip archive); re-export it") from None
        except OSError as exc:
            self.remove()
            raise FmuLoadError(f"{fmu_path}: cannot extract ({exc.strerror})") from None
        except FmuLoadError:
            self.remove()
            raise

    def remove(self):
        if self.owned and self.dir and os.path.isdir(self.dir):
            shutil.rmtree(self.dir, ignore_errors=True)
        self.dir = None


#: ELF e_machine codes of the machines rtcosim may run on, for messages about binaries
def _platform_names(desc: FmuDescription) -> list[str]:
    """The binaries/ folder names this machine loads, in the FMU's FMI version."""
    return platform_folders(desc.fmi_version)


def _binary_path(ext: _Extraction, desc: FmuDescription) -> str:
    wanted = _platform_names(desc)
    bindir = os.path.join(ext.dir, "binaries")
    for folder in wanted:
        candidate = os.path.join(bindir, folder, desc.model_identifier + ".so")
        if os.path.exists(candidate):
            return candidate
    folders = {d: os.listdir(os.path.join(bindir, d)) for d in os.listdir(bindir)
               if os.path.isdir(os.path.join(bindir, d))} if os.path.isdir(bindir) else {}
    raise FmuLoadError(missing_binary_problem(ext.fmu_path, wanted, folders, desc.model_identifier + ".so"))


def _load_binary(path: str, fmu_path: str):
    """ctypes.CDLL of the FMU's shared library, after checking that it is an ELF file for
    this machine: the loader's own message for another architecture is "No such file or
    directory" or "wrong ELF class", which misleads."""
    rel = path[path.index("binaries"):] if "binaries" in path else os.path.basename(path)  # as preflight names it
    try:
        with open(path, "rb") as fh:
            head = fh.read(20)
    except OSError as exc:
        raise FmuLoadError(f"{fmu_path}: cannot read {rel} ({exc.strerror})") from None
    problem = elf_problem(head, fmu_path, rel)
    if problem:
        raise FmuLoadError(problem)
    try:
        return ctypes.CDLL(path)
    except OSError as exc:
        why = str(exc).replace(path, rel)
        raise FmuLoadError(f"{fmu_path}: cannot load {rel} ({why}); a library it needs may be missing "
                           "(check with `ldd`)") from None


class Slave:
    """Version-neutral FMU co-simulation instance (see the module docstring)."""

    def __init__(self, fmu_path: str, name: str, *, description: FmuDescription | None = None,
                 logging_on: bool = False, trace=None):
        self.name = name
        self._trace = trace
        self.fmu_path = fmu_path
        self._ext = _Extraction(fmu_path)
        self._closed = False
        self._instance = None
        self.time: float | None = None
        try:
            self.description = description or read_description(self._ext.dir)
            self._lib = _load_binary(_binary_path(self._ext, self.description), fmu_path)
            _env_counter[0] += 1
            self._env = _env_counter[0]
            _log_by_env[self._env] = []
            self._bind()
            if trace is not None:
                self._trace_tables()
            self._instantiate(logging_on)
        except BaseException:
            self.close()
            raise

    # -- status checking: every FMI call goes through here ----------------------------
    def _check(self, function: str, status: int) -> int:
        if status > 1:  # worse than warning
            drain_log()
            raise FmuCallError(self.name, function, self._status_name(status), self.time, self.log)
        return status

    def _trace_tables(self) -> None:
        """Replace every FMI function in the tables by a tracing wrapper (traced slaves only)."""
        wrap = lambda name, f: self._trace.wrap(name, f, self._status_name)  # noqa: E731
        self._f = {name: wrap(name, f) for name, f in self._f.items()}
        for table, prefix in ((self._setters, "Set"), (self._getters, "Get")):
            for wire, f in table.items():
                table[wire] = wrap(self._fmi_prefix + prefix + self._WIRE_FN[wire], f)

    def _address(self, f) -> int:
        """The C address of FMI function ``f`` for the tick loop: a tracing callback when traced."""
        if f is None:
            return 0
        if hasattr(f, "fmi_real"):
            return self._trace.callback(f)
        return ctypes.cast(f, c_void_p).value

    @property
    def log(self) -> list[str]:
        return list(_log_by_env.get(getattr(self, "_env", -1), []))

    # -- values -----------------------------------------------------------------------
    @staticmethod
    def _pack(wire: int, values: list):
        """A C array of ``values`` for this wire type; integers are range-checked."""
        n = len(values)
        if wire == WIRE_STR:
            return (c_char_p * n)(*[str(v).encode() for v in values])
        if wire in INT_RANGES:
            lo, hi = INT_RANGES[wire]
            for v in values:
                if not lo <= int(v) <= hi:
                    raise ValueError(f"value {v} out of range for this variable ({lo}..{hi})")
        return (_WIRE_CTYPES[wire] * n)(*values)

    @staticmethod
    def _unpack(wire: int, arr) -> list:
        if wire == WIRE_STR:
            return [(s or b"").decode(errors="replace") for s in arr]
        if wire in (WIRE_BOOL, WIRE_BOOL2):
            return [bool(x) for x in arr]
        return list(arr)

    def set(self, wire: int, vrs, values) -> None:
        """Set values of one wire type. Integers are range-checked against the wire type."""
        n = len(vrs)
        if n == 0:
            return
        arr = self._pack(wire, list(values))
        self._check(self._setter_name(wire), self._setters[wire](self._instance, (c_uint32 * n)(*vrs), n, arr))

    def get(self, wire: int, vrs) -> list:
        n = len(vrs)
        if n == 0:
            return []
        arr = (_WIRE_CTYPES[wire] * n)()
        self._check(self._getter_name(wire), self._getters[wire](self._instance, (c_uint32 * n)(*vrs), n, arr))
        return self._unpack(wire, arr)

    def set_array(self, wire: int, vr: int, values) -> None:
        """Set all elements of the array variable ``vr`` (row-major; FMI 3 only: an FMU
        without array variables raises FmuError). Integers are range-checked."""
        values = list(values)
        if not values:
            return
        self._array_call(self._setter_name(wire), True, wire, int(vr), self._pack(wire, values), len(values))

    def get_array(self, wire: int, vr: int, n: int) -> list:
        """The ``n`` elements of the array variable ``vr`` (row-major; FMI 3 only)."""
        if n <= 0:
            return []
        arr = (_WIRE_CTYPES[wire] * n)()
        self._array_call(self._getter_name(wire), False, wire, int(vr), arr, n)
        return self._unpack(wire, arr)

    # -- lifecycle: implemented per version --------------------------------------------
    def enter_initialization(self, start: float, stop: float | None = None, tolerance: float | None = None):
        """setup_experiment + enter_initialization_mode, with no values set in between."""
        self.setup_experiment(start, stop, tolerance)
        self.enter_initialization_mode()

    def set_value(self, var, value) -> None:
        """Set one variable of the model description: a scalar, or an FMI 3 array whole."""
        if var.is_array:
            self.set_array(var.wire, var.vr, value)
        else:
            self.set(var.wire, [var.vr], [value])

    def initialize_with(self, values, start: float, stop: float | None = None, tolerance: float | None = None,
                        on_set=None) -> None:
        """Set up the experiment and enter initialization mode, setting each (variable,
        value) of ``values`` (in order) at its earliest legal point, as fmpy and libcosim
        do: in the instantiated state (between setupExperiment and EnterInitializationMode)
        every value ``settable_before_initialization`` allows, the others in initialization
        mode. So an FMU that reads its parameters when it enters initialization mode sees
        them. ``on_set(var, value)`` is called after each set."""
        self.setup_experiment(start, stop, tolerance)
        later = []
        for var, value in values:
            if settable_before_initialization(var):
                self.set_value(var, value)
                if on_set is not None:
                    on_set(var, value)
            else:
                later.append((var, value))
        self.enter_initialization_mode()
        for var, value in later:
            self.set_value(var, value)
            if on_set is not None:
                on_set(var, value)

    def close(self) -> None:
        """Free the instance and delete the extraction. Safe to call twice."""
        if self._closed:
            return
        self._closed = True
        if self._instance:
            try:
                self._free()
            except Exception:
                pass
            self._instance = None
        if getattr(self, "_ext", None) is not None:
            self._ext.remove()
        _log_by_env.pop(getattr(self, "_env", -1), None)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def _fn(lib, name, restype, *argtypes):
    try:
        f = getattr(lib, name)
    except AttributeError:
        return None
    f.restype, f.argtypes = restype, list(argtypes)
    return f


class _Fmi2Slave(Slave):
    _fmi_prefix = "fmi2"
    _FMU_TYPE = 1  # fmi2CoSimulation (the Model Exchange slave instantiates fmi2ModelExchange)
    _OPTIONAL = ("fmi2GetBooleanStatus", "fmi2GetRealStatus")
    _interface_text = "co-simulation"
    _status_name = staticmethod(lambda s: _STATUS2[s] if 0 <= s < len(_STATUS2) else f"status {s}")
    _WIRE_FN = {WIRE_F64: "Real", WIRE_I32: "Integer", WIRE_BOOL2: "Boolean", WIRE_STR: "String"}

    def _setter_name(self, wire):
        return "fmi2Set" + self._WIRE_FN[wire]

    def _getter_name(self, wire):
        return "fmi2Get" + self._WIRE_FN[wire]

    def _array_call(self, function, is_set, wire, vr, arr, n):
        raise FmuError(f"FMU '{self.name}': {function} of an array (value reference {vr}, {n} values): FMI 2.0 "
                       "has no array variables; an FMI 2 FMU takes a table as scalar parameters (T[i,j])")

    def _bind(self):
        L, v = self._lib, c_void_p
        self._f = {
            "fmi2Instantiate": _fn(L, "fmi2Instantiate", v, c_char_p, c_int, c_char_p, c_char_p, v, c_int, c_int),
            "fmi2FreeInstance": _fn(L, "fmi2FreeInstance", None, v),
            "fmi2SetupExperiment": _fn(L, "fmi2SetupExperiment", c_int, v, c_int, c_double, c_double, c_int, c_double),
            "fmi2EnterInitializationMode": _fn(L, "fmi2EnterInitializationMode", c_int, v),
            "fmi2ExitInitializationMode": _fn(L, "fmi2ExitInitializationMode", c_int, v),
            "fmi2Terminate": _fn(L, "fmi2Terminate", c_int, v),
            "fmi2DoStep": _fn(L, "fmi2DoStep", c_int, v, c_double, c_double, c_int),
            "fmi2GetBooleanStatus": _fn(L, "fmi2GetBooleanStatus", c_int, v, c_int, POINTER(c_int32)),
            "fmi2GetRealStatus": _fn(L, "fmi2GetRealStatus", c_int, v, c_int, POINTER(c_double)),
        }
        missing = [k for k, f in self._f.items() if f is None and k not in self._OPTIONAL]
        self._setters, self._getters = {}, {}
        for wire, suffix in self._WIRE_FN.items():
            ct = _WIRE_CTYPES[wire]
            s = _fn(L, "fmi2Set" + suffix, c_int, v, POINTER(c_uint32), c_size_t, POINTER(ct))
            g = _fn(L, "fmi2Get" + suffix, c_int, v, POINTER(c_uint32), c_size_t, POINTER(ct))
            if s is None or g is None:
                missing.append(f"fmi2Set/Get{suffix}")
            self._setters[wire], self._getters[wire] = s, g
        if missing:
            raise FmuLoadError(f"{self.fmu_path}: the binary lacks {', '.join(missing)}; it is not a complete "
                               f"FMI 2.0 {self._interface_text} FMU")

    def _instantiate(self, logging_on):
        ffi, log = _fmilog()
        callbacks = log.rt_fmi2_make_callbacks(self._env)
        if callbacks == ffi.NULL:
            raise FmuLoadError(f"{self.fmu_path}: out of memory allocating the FMI 2 callbacks of '{self.name}'")
        self._callbacks = _address(ffi, callbacks)
        res = Path(self._ext.dir, "resources").resolve().as_uri() + "/"
        self._instance = self._f["fmi2Instantiate"](self.name.encode(), self._FMU_TYPE, self.description.guid.encode(),
                                                    res.encode(), self._callbacks, 0, int(logging_on))
        drain_log()
        if not self._instance:
            raise FmuCallError(self.name, "fmi2Instantiate", "NULL (instantiation failed)", None, self.log)

    def setup_experiment(self, start: float, stop: float | None = None, tolerance: float | None = None):
        self.time = start
        self._check("fmi2SetupExperiment", self._f["fmi2SetupExperiment"](
            self._instance, int(tolerance is not None), tolerance or 0.0, start, int(stop is not None), stop or 0.0))
        drain_log()

    def enter_initialization_mode(self):
        self._check("fmi2EnterInitializationMode", self._f["fmi2EnterInitializationMode"](self._instance))
        drain_log()

    def exit_initialization(self):
        self._check("fmi2ExitInitializationMode", self._f["fmi2ExitInitializationMode"](self._instance))
        drain_log()

    def do_step(self, t: float, h: float) -> StepResult:
        self.time = t
        status = self._f["fmi2DoStep"](self._instance, t, h, 1)
        if status == 2 and self._f["fmi2GetBooleanStatus"] is not None:
            flag = c_int32(0)
            if self._f["fmi2GetBooleanStatus"](self._instance, 3, byref(flag)) == 0 and flag.value:
                last = c_double(t)
                if self._f["fmi2GetRealStatus"] is not None:
                    self._f["fmi2GetRealStatus"](self._instance, 2, byref(last))
                return StepResult("terminated", last.value)
        self._check("fmi2DoStep", status)
        return StepResult("ok")

    def terminate(self):
        self._check("fmi2Terminate", self._f["fmi2Terminate"](self._instance))
        drain_log()

    def _free(self):
        self._f["fmi2FreeInstance"](self._instance)
        if getattr(self, "_callbacks", None):
            ffi, log = _fmilog()
            log.rt_fmi2_free_callbacks(ffi.cast("void *", self._callbacks))
            self._callbacks = None

    def native(self) -> NativeHandle:
        addr = self._address
        return NativeHandle(self._instance, 2, addr(self._f["fmi2DoStep"]), addr(self._f["fmi2GetBooleanStatus"]),
                            addr(self._f["fmi2GetRealStatus"]),
                            {w: addr(f) for w, f in self._getters.items()}, {w: addr(f) for w, f in self._setters.items()})


_FMI3_LOG = ctypes.CFUNCTYPE(None, c_void_p, c_int, c_char_p, c_char_p)


class _Fmi3Slave(Slave):
    _fmi_prefix = "fmi3"
    _OPTIONAL: tuple = ()  # functions the binary may lack (the Model Exchange slave: the co-simulation ones)
    _interface_text = "co-simulation"
    _status_name = staticmethod(lambda s: _STATUS3[s] if 0 <= s < len(_STATUS3) else f"status {s}")
    _WIRE_FN = {WIRE_F64: "Float64", WIRE_F32: "Float32", WIRE_I8: "Int8", WIRE_U8: "UInt8", WIRE_I16: "Int16",
                WIRE_U16: "UInt16", WIRE_I32: "Int32", WIRE_U32: "UInt32", WIRE_I64: "Int64", WIRE_U64: "UInt64",
                WIRE_BOOL: "Boolean", WIRE_STR: "String"}

    def _setter_name(self, wire):
        return "fmi3Set" + self._WIRE_FN[wire]

    def _getter_name(self, wire):
        return "fmi3Get" + self._WIRE_FN[wire]

    def _array_call(self, function, is_set, wire, vr, arr, n):
        """One value reference, nValues = n, through the unwrapped FMI 3 function."""
        f = (self._raw_setters if is_set else self._raw_getters)[wire]
        self._check(function, f(self._instance, (c_uint32 * 1)(vr), 1, arr, n))

    def _bind(self):
        L, v = self._lib, c_void_p
        self._f = {
            "fmi3InstantiateCoSimulation": _fn(L, "fmi3InstantiateCoSimulation", v, c_char_p, c_char_p, c_char_p, c_bool,
                                               c_bool, c_bool, c_bool, POINTER(c_uint32), c_size_t, v, v, v),
            "fmi3FreeInstance": _fn(L, "fmi3FreeInstance", None, v),
            "fmi3EnterInitializationMode": _fn(L, "fmi3EnterInitializationMode", c_int, v, c_bool, c_double, c_double,
                                               c_bool, c_double),
            "fmi3ExitInitializationMode": _fn(L, "fmi3ExitInitializationMode", c_int, v),
            "fmi3Terminate": _fn(L, "fmi3Terminate", c_int, v),
            "fmi3DoStep": _fn(L, "fmi3DoStep", c_int, v, c_double, c_double, c_bool, POINTER(c_bool), POINTER(c_bool),
                              POINTER(c_bool), POINTER(c_double)),
        }
        missing = [k for k, f in self._f.items() if f is None and k not in self._OPTIONAL]
        self._setters, self._getters = {}, {}
        for wire, suffix in self._WIRE_FN.items():
            ct = _WIRE_CTYPES[wire]
            s = _fn(L, "fmi3Set" + suffix, c_int, v, POINTER(c_uint32), c_size_t, POINTER(ct), c_size_t)
            g = _fn(L, "fmi3Get" + suffix, c_int, v, POINTER(c_uint32), c_size_t, POINTER(ct), c_size_t)
            if s is None or g is None:
                missing.append(f"fmi3Set/Get{suffix}")
            self._setters[wire], self._getters[wire] = s, g
        if missing:
            raise FmuLoadError(f"{self.fmu_path}: the binary lacks {', '.join(missing)}; it is not a complete "
                               f"FMI 3.0 {self._interface_text} FMU")
        self._shape_get_set()

    def _shape_get_set(self):
        # FMI 3 get/set take an extra nValues argument: wrap to the common 4-argument shape
        # (nValues = number of value references: scalars); arrays use the raw functions.
        self._raw_setters, self._raw_getters = dict(self._setters), dict(self._getters)
        for table in (self._setters, self._getters):
            for wire, f in list(table.items()):
                table[wire] = (lambda fn: lambda inst, vrs, n, arr: fn(inst, vrs, n, arr, n))(f)

    def _trace_tables(self):
        self._setters, self._getters = dict(self._raw_setters), dict(self._raw_getters)
        super()._trace_tables()  # the raw 5-argument functions, traced
        self._shape_get_set()

    def _instantiate(self, logging_on):
        ffi, log = _fmilog()
        self._log_cb = c_void_p(_address(ffi, ffi.addressof(log, "rt_fmi3_log")))
        res = str(Path(self._ext.dir, "resources").resolve()) + os.sep
        self._instance = self._f["fmi3InstantiateCoSimulation"](
            self.name.encode(), self.description.guid.encode(), res.encode(), False, bool(logging_on), False, False,
            None, 0, c_void_p(self._env), self._log_cb, None)
        drain_log()
        if not self._instance:
            raise FmuCallError(self.name, "fmi3InstantiateCoSimulation", "NULL (instantiation failed)", None, self.log)

    def setup_experiment(self, start: float, stop: float | None = None, tolerance: float | None = None):
        """FMI 3 has no setupExperiment: the times go with fmi3EnterInitializationMode."""
        self.time = start
        self._experiment = (start, stop, tolerance)

    def enter_initialization_mode(self):
        start, stop, tolerance = getattr(self, "_experiment", (self.time or 0.0, None, None))
        self._check("fmi3EnterInitializationMode", self._f["fmi3EnterInitializationMode"](
            self._instance, tolerance is not None, tolerance or 0.0, start, stop is not None, stop or 0.0))
        drain_log()

    def exit_initialization(self):
        self._check("fmi3ExitInitializationMode", self._f["fmi3ExitInitializationMode"](self._instance))
        drain_log()

    def do_step(self, t: float, h: float) -> StepResult:
        self.time = t
        ev, term, early, last = c_bool(), c_bool(), c_bool(), c_double()
        status = self._f["fmi3DoStep"](self._instance, t, h, True, byref(ev), byref(term), byref(early), byref(last))
        if term.value and status <= 1:
            return StepResult("terminated", last.value)
        self._check("fmi3DoStep", status)
        return StepResult("ok")

    def terminate(self):
        self._check("fmi3Terminate", self._f["fmi3Terminate"](self._instance))
        drain_log()

    def _free(self):
        self._f["fmi3FreeInstance"](self._instance)

    def native(self) -> NativeHandle:
        addr = self._address
        return NativeHandle(self._instance, 3, addr(self._f["fmi3DoStep"]), 0, 0,
                            {w: addr(self._raw_getters[w]) for w in self._WIRE_FN},
                            {w: addr(self._raw_setters[w]) for w in self._WIRE_FN})


def open_slave(fmu_path: str, name: str, *, description: FmuDescription | None = None,
               logging_on: bool = False, trace=None) -> Slave:
    """Extract, load and instantiate the FMU at ``fmu_path`` as instance ``name`` (its
    co-simulation interface; ``modelexchange.open_component`` also runs Model Exchange);
    ``trace`` (a ``trace.Tracer``, or None) traces every FMI call it makes."""
    if description is None:
        if not os.path.exists(fmu_path):
            raise FmuLoadError(f"{fmu_path}: FMU file not found; check the component's source path")
        description = read_description(fmu_path)
    if not description.has_co_simulation:
        raise FmuLoadError(f"{fmu_path}: component '{name}': the FMU has only a Model Exchange interface; "
                           "give it a solver (--solver NAME=cvode) or let the plan choose one")
    cls = _Fmi3Slave if description.fmi_version.startswith("3") else _Fmi2Slave
    return cls(fmu_path, name, description=description, logging_on=logging_on, trace=trace)
