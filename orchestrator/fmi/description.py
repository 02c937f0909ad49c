"""An FMU's model description as plain, frozen data (FMI 2.0 and 3.0 alike).

fmpy reads the XML; this module turns its mutable objects into frozen records with
one canonical type vocabulary, so nothing above the FMI binding ever asks which FMI
version an FMU is:

    canonical type   FMI 2.0 type       wire (how the value crosses the C API)
    Float64          Real               WIRE_F64
    Float32          -                  WIRE_F32
    Int8..UInt64     Integer -> Int32   WIRE_I8 .. WIRE_U64
    Boolean          Boolean            WIRE_BOOL2 (int) / WIRE_BOOL (C bool)
    Enumeration      Enumeration        WIRE_I32 (FMI 2) / WIRE_I64 (FMI 3)
    String           String             WIRE_STR

Values are held in one of two stores: floating types in float64, every integer,
Boolean and enumeration type in int64 (uint64 as its bit pattern, so 2**64-1
round-trips exactly). Strings are held as Python str.

FMI 3 arrays: ``is_array`` with ``shape`` (one size per <Dimension>: its ``start``, or
the start value of the structural parameter its ``valueReference`` names) and ``start``
as a tuple of all elements in row-major order (None without a start attribute). An array
is one value reference carrying prod(shape) values (``Slave.set_array``/``get_array``).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from orchestrator.errors import FmuLoadError
from orchestrator.native import TICKLOOP as _TL
from orchestrator.units import BASE_UNITS, Unit

# Wire type codes: declared in engine/tickloop.h (TL_WIRE_*), the C interface they cross.
WIRE_F64, WIRE_F32, WIRE_I8, WIRE_U8, WIRE_I16, WIRE_U16, WIRE_I32, WIRE_U32, WIRE_I64, WIRE_U64, \
    WIRE_BOOL, WIRE_BOOL2, WIRE_STR = (
        _TL.WIRE_F64, _TL.WIRE_F32, _TL.WIRE_I8, _TL.WIRE_U8, _TL.WIRE_I16, _TL.WIRE_U16, _TL.WIRE_I32,
        _TL.WIRE_U32, _TL.WIRE_I64, _TL.WIRE_U64, _TL.WIRE_BOOL, _TL.WIRE_BOOL2, _TL.WIRE_STR)
STORE_F64, STORE_I64, STORE_STR = 0, 1, 2

_FMI3_WIRES = {
    "Float64": WIRE_F64, "Float32": WIRE_F32, "Int8": WIRE_I8, "UInt8": WIRE_U8, "Int16": WIRE_I16,
    "UInt16": WIRE_U16, "Int32": WIRE_I32, "UInt32": WIRE_U32, "Int64": WIRE_I64, "UInt64": WIRE_U64,
    "Boolean": WIRE_BOOL, "Enumeration": WIRE_I64, "String": WIRE_STR,
}
_FMI2_TYPES = {"Real": ("Float64", WIRE_F64), "Integer": ("Int32", WIRE_I32),
               "Boolean": ("Boolean", WIRE_BOOL2), "Enumeration": ("Enumeration", WIRE_I32),
               "String": ("String", WIRE_STR)}
INT_RANGES = {WIRE_I8: (-2**7, 2**7 - 1), WIRE_U8: (0, 2**8 - 1), WIRE_I16: (-2**15, 2**15 - 1),
              WIRE_U16: (0, 2**16 - 1), WIRE_I32: (-2**31, 2**31 - 1), WIRE_U32: (0, 2**32 - 1),
              WIRE_I64: (-2**63, 2**63 - 1), WIRE_U64: (0, 2**64 - 1), WIRE_BOOL: (0, 1), WIRE_BOOL2: (0, 1)}


def store_of(wire: int) -> int:
    if wire in (WIRE_F64, WIRE_F32):
        return STORE_F64
    if wire == WIRE_STR:
        return STORE_STR
    return STORE_I64


def ssp_kind(canonical: str) -> str:
    """The SSP connector type a canonical FMI type corresponds to."""
    if canonical.startswith("Float"):
        return "Real"
    if canonical.startswith(("Int", "UInt")):
        return "Integer"
    return canonical  # Boolean, Enumeration, String


@dataclass(frozen=True)
class Variable:
    name: str
    vr: int
    type: str  # canonical type name (see module docstring)
    wire: int
    causality: str  # parameter, calculatedParameter, input, output, local, independent, structuralParameter
    variability: str  # constant, fixed, tunable, discrete, continuous
    initial: str | None
    start: object  # Python value or None; an FMI 3 array: a tuple of all its elements (row-major) or None
    unit: str | None = None
    description: str = ""
    enum_items: tuple[tuple[str, int], ...] = ()
    is_array: bool = False
    shape: tuple[int, ...] = ()  # FMI 3 array: the size of each dimension; () for a scalar

    @property
    def store(self) -> int:
        return store_of(self.wire)

    @property
    def size(self) -> int:
        """Number of values: the product of the shape for an array, 1 for a scalar."""
        n = 1
        for k in self.shape:
            n *= k
        return n

    @property
    def shape_text(self) -> str:
        """'3x2' for an array of shape (3, 2) (for messages)."""
        return "x".join(str(k) for k in self.shape) if self.shape else "scalar"


@dataclass(frozen=True)
class FmuDescription:
    fmi_version: str  # '2.0' or '3.0'
    model_name: str
    model_identifier: str
    guid: str  # FMI 2 guid / FMI 3 instantiationToken
    generation_tool: str
    variables: tuple[Variable, ...]
    can_handle_variable_step: bool
    can_get_set_state: bool
    only_once_per_process: bool
    fixed_internal_step: float | None  # FMI 3 only
    default_start: float | None
    default_stop: float | None
    default_step: float | None
    units: tuple[Unit, ...] = ()  # the FMU's UnitDefinitions
    # the interfaces the model description declares; an FMU with only Model Exchange has
    # model_identifier (and the capability flags above) from <ModelExchange>
    has_co_simulation: bool = True
    model_exchange_identifier: str | None = None  # None: no Model Exchange interface
    n_states: int = 0  # continuous states (ModelStructure/Derivatives)
    n_event_indicators: int = 0
    needs_completed_integrator_step: bool = True  # FMI 2 ME completedIntegratorStepNotNeeded, negated

    @property
    def has_model_exchange(self) -> bool:
        return self.model_exchange_identifier is not None

    def variable(self, name: str) -> Variable:
        for v in self.variables:
            if v.name == name:
                return v
        raise KeyError(name)

    def by_name(self) -> dict[str, Variable]:
        return {v.name: v for v in self.variables}


def parse_start(text, canonical: str):
    """Convert a start attribute (string from the XML) to a Python value."""
    if text is None:
        return None
    if canonical.startswith("Float"):
        return float(text)
    if canonical.startswith(("Int", "UInt")) or canonical == "Enumeration":
        return int(text)
    if canonical == "Boolean":
        return text in ("true", "1", True)
    return str(text)


def parse_array_start(text, canonical: str) -> tuple | None:
    """The elements of an FMI 3 array's start attribute (whitespace-separated) as a tuple.
    (fmpy gives a list for String arrays, whose starts are <Start value=...> elements.)"""
    if text is None:
        return None
    items = list(text) if isinstance(text, (list, tuple)) else str(text).split()
    return tuple(parse_start(x, canonical) for x in items)


def _array_shape(path: str, mv, by_vr: dict) -> tuple[int, ...]:
    """Sizes of an FMI 3 array's dimensions: a fixed ``start``, or the start value of the
    structural parameter named by ``valueReference``."""
    shape = []
    for k, dim in enumerate(mv.dimensions, 1):
        size = getattr(dim, "start", None)
        if size is None:
            ref = by_vr.get(getattr(dim, "valueReference", None))
            if ref is None or ref.start in (None, ""):
                what = (f"valueReference {dim.valueReference}, which has no start value" if ref is not None
                        else f"valueReference {getattr(dim, 'valueReference', None)}, which no variable has")
                raise FmuLoadError(f"{path}: array {mv.name}: dimension {k} is given by {what}; "
                                   "give the structural parameter a start value")
            size = ref.start
        try:
            size = int(size)
        except (TypeError, ValueError):
            raise FmuLoadError(f"{path}: array {mv.name}: dimension {k} has size {size!r}, "
                               "not a whole number") from None
        if size < 0:
            raise FmuLoadError(f"{path}: array {mv.name}: dimension {k} has negative size {size}")
        shape.append(size)
    return tuple(shape)


def read_description(path: str) -> FmuDescription:
    """Read the model description of an extracted FMU folder or an .fmu file."""
    import fmpy

    try:
        md = fmpy.read_model_description(path, validate=False)
    except Exception as exc:  # fmpy raises bare Exceptions for schema and XML problems
        raise FmuLoadError(f"{path}: cannot read modelDescription.xml ({str(exc).splitlines()[0]})") from None
    if md.coSimulation is None and md.modelExchange is None and getattr(md, "scheduledExecution", None) is None:
        raise FmuLoadError(f"{path}: modelDescription.xml declares neither <CoSimulation> nor <ModelExchange>, "
                           "so the FMU has no interface to run; re-export the FMU with one of the two interfaces")
    v3 = md.fmiVersion.startswith("3")
    variables = []
    by_vr = {int(mv.valueReference): mv for mv in md.modelVariables if mv.valueReference is not None}
    for mv in md.modelVariables:
        if v3:
            canonical = mv.type
            if canonical not in _FMI3_WIRES:
                continue  # Binary, Clock: not exchanged by rtcosim
            wire = _FMI3_WIRES[canonical]
        else:
            if mv.type not in _FMI2_TYPES:
                continue
            canonical, wire = _FMI2_TYPES[mv.type]
        dt = mv.declaredType
        unit = getattr(mv, "unit", None) or (getattr(dt, "unit", None) if dt is not None else None)
        items = tuple((it.name, int(it.value)) for it in (dt.items if dt is not None and getattr(dt, "items", None) else ()))
        start = mv.start
        is_array = bool(getattr(mv, "dimensions", None))
        shape = _array_shape(path, mv, by_vr) if is_array else ()
        try:
            if is_array:
                start_value = parse_array_start(start, canonical)
            else:
                start_value = parse_start(start, canonical) if not isinstance(start, (list, tuple)) else None
        except ValueError:
            raise FmuLoadError(f"{path}: variable {mv.name}: start value {start!r} is not a {canonical}"
                               + (" array" if is_array else "")) from None
        variables.append(Variable(
            name=mv.name, vr=int(mv.valueReference), type=canonical, wire=wire,
            causality=mv.causality or "local", variability=mv.variability or "continuous",
            initial=mv.initial, start=start_value, unit=unit, description=mv.description or "",
            enum_items=items, is_array=is_array, shape=shape))
    me = md.modelExchange
    cs = md.coSimulation or me  # a Model Exchange-only FMU: identity and flags from <ModelExchange>
    de = md.defaultExperiment

    def fnum(x, where: str = "fixedInternalStepSize"):
        if x in (None, ""):
            return None
        try:
            value = float(x)
        except (TypeError, ValueError):
            value = math.nan
        if not math.isfinite(value):  # a start, stop or step of inf/nan would only fail later, obscurely
            raise FmuLoadError(f"{path}: modelDescription.xml: {where}={x!r} is not a finite number; "
                               "give a finite time or leave the attribute out")
        return value

    units = []
    for ud in getattr(md, "unitDefinitions", None) or ():
        bu = ud.baseUnit
        if bu is None:
            continue
        dim = tuple(int(getattr(bu, k, 0) or 0) for k in BASE_UNITS)
        units.append(Unit(ud.name, dim, float(getattr(bu, "factor", 1.0) or 1.0),  # type: ignore[arg-type]
                          float(getattr(bu, "offset", 0.0) or 0.0)))
    return FmuDescription(
        units=tuple(units),
        fmi_version="3.0" if v3 else "2.0",
        model_name=md.modelName or cs.modelIdentifier,
        model_identifier=cs.modelIdentifier,
        guid=(md.instantiationToken if v3 else md.guid) or "",
        generation_tool=md.generationTool or "",
        variables=tuple(variables),
        # an ME FMU is stepped by rtcosim's own solver, which takes any step
        can_handle_variable_step=bool(getattr(cs, "canHandleVariableCommunicationStepSize", True)) or cs is me,
        can_get_set_state=bool(cs.canGetAndSetFMUstate),
        only_once_per_process=bool(cs.canBeInstantiatedOnlyOncePerProcess),
        fixed_internal_step=fnum(getattr(cs, "fixedInternalStepSize", None), "fixedInternalStepSize"),
        default_start=fnum(de.startTime, "DefaultExperiment startTime") if de else None,
        default_stop=fnum(de.stopTime, "DefaultExperiment stopTime") if de else None,
        default_step=fnum(de.stepSize, "DefaultExperiment stepSize") if de else None,
        has_co_simulation=md.coSimulation is not None,
        model_exchange_identifier=me.modelIdentifier if me is not None else None,
        n_states=len(getattr(md, "derivatives", None) or ()),
        n_event_indicators=int(md.numberOfEventIndicators or 0),
        needs_completed_integrator_step=not bool(getattr(me, "completedIntegratorStepNotNeeded", False)),
    )
