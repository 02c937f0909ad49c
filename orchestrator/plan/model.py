"""The plan's frozen data: what ``build_plan`` returns and the engine, the RTDB and the
results read. Nothing here computes a plan; every record is immutable once built.

    Signal          one entry of the signal table (an FMU input, output or parameter, or a
                    root connector) with its store and slot
    Transfer        one compiled connection: kind, source slot, target slot, factor, offset
    ComponentPlan   one component: its FMU, rate, I/O slots, parameter values, transfers
    SystemPlan      all of it, with the time base (``plan.timebase``, ``plan.tick_time(n)``)
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

from orchestrator.fmi.description import STORE_F64, STORE_I64, FmuDescription, Variable
from orchestrator.fmi.values import parse_value
from orchestrator.native import TICKLOOP as _TL
from orchestrator.plan.timebase import UNBOUNDED_TICKS, TimeBase
from orchestrator.ssp.model import SystemStructure

__all__ = ["Signal", "Transfer", "ComponentPlan", "SystemPlan", "coerce_signal_value",
           "X_LIN_F64", "X_COPY_I64", "X_I64_TO_F64", "X_MAP_I64", "X_LIN_I64", "X_COPY_STR"]

# Transfer kinds: declared in engine/tickloop.h (TL_X_*).
X_LIN_F64, X_COPY_I64, X_I64_TO_F64, X_MAP_I64, X_LIN_I64, X_COPY_STR = (
    _TL.X_LIN_F64, _TL.X_COPY_I64, _TL.X_I64_TO_F64, _TL.X_MAP_I64, _TL.X_LIN_I64, _TL.X_COPY_STR)


@dataclass(frozen=True)
class Signal:
    name: str  # dotted: component.variable, or a root connector's bare name
    store: int  # STORE_F64 / STORE_I64 / STORE_STR
    slot: int
    type: str  # canonical type
    unit: str | None
    causality: str  # FMU causality, or 'system_input' / 'system_output'
    owner: str  # component name, "" for the root system
    variability: str = "continuous"
    description: str = ""
    start: object = None


@dataclass(frozen=True)
class Transfer:
    kind: int
    src: int  # slot in the source's store
    dst: int  # slot in the target's store
    factor: float = 1.0
    offset: float = 0.0
    mapping: tuple[tuple[int, int], ...] = ()
    source: str = ""  # signal names, for messages
    target: str = ""
    note: str = ""  # what it does to the value: unit conversion, SSP transformation (rtcosim info)
    source_unit: str | None = None  # the units of its ends, as the conversion read them
    target_unit: str | None = None


@dataclass(frozen=True)
class ComponentPlan:
    name: str
    fmu: str
    description: FmuDescription
    rate: int
    worker: int | None
    inputs: tuple[tuple[Variable, Signal], ...]  # set before every step
    outputs: tuple[tuple[Variable, Signal], ...]  # read after every step, committed k ticks later
    parameters: tuple[tuple[Variable, object], ...]  # set before initialization, in order; the value of an
    #   FMI 3 array (var.is_array) is a tuple of all its elements, row-major (Slave.set_array)
    transfers: tuple[Transfer, ...]  # into this component's inputs, before its step
    post_transfers: tuple[Transfer, ...] = ()  # into root outputs, after its commit
    parameter_origins: tuple[str, ...] = ()  # where each of ``parameters`` comes from (file:line, --param)
    solver: object = None  # fmi.modelexchange.SolverOptions: run its Model Exchange interface; None: co-simulation
    host: str | None = None  # a remote worker steps it (zenoh locator, engine/remote.py)


@dataclass(frozen=True)
class SystemPlan:
    system: SystemStructure
    base_step: float
    start_time: float
    n_end: int  # stop tick
    components: tuple[ComponentPlan, ...]
    signals: tuple[Signal, ...]
    n_f64: int
    n_i64: int
    n_str: int
    root_inputs: tuple[Signal, ...] = ()
    notes: tuple[str, ...] = field(default=())
    timebase: TimeBase | None = None  # exact tick times; derived from start_time and base_step when not given

    def __post_init__(self):
        if self.timebase is None:
            object.__setattr__(self, "timebase", TimeBase(self.start_time, self.base_step, self.n_end))

    @property
    def stop_time(self) -> float:
        # the float the tick loop reaches (t0 + n_end*h in double), handed to the FMUs; inf: no stop time
        return math.inf if self.unbounded else self.start_time + self.n_end * self.base_step

    @property
    def unbounded(self) -> bool:
        """No stop time: the run goes on until a client stops it."""
        return self.n_end >= UNBOUNDED_TICKS

    def signal(self, name: str) -> Signal:
        for s in self.signals:
            if s.name == name:
                return s
        raise KeyError(name)

    def tick_time(self, n: int) -> float:
        """t_n = t0 + n*h, exactly (correctly rounded; see TimeBase.time_of)."""
        return self.timebase.time_of(n)


def coerce_signal_value(value, sig: Signal):
    """A value (text from a client or the command line, or a number) as a signal's type."""
    if isinstance(value, str) and sig.type != "String":
        value = parse_value(value, sig.type)
    if sig.type == "Boolean":
        return bool(value)
    if sig.store == STORE_F64:
        return float(value)
    if sig.store == STORE_I64:
        if isinstance(value, float) and not value.is_integer():
            raise ValueError(f"{value} is not an integer")
        return int(value)
    return str(value)
