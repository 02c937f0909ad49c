"""The parsed system description: plain, frozen data (no runtime state, no behaviour).

Produced by :func:`orchestrator.ssp.load_system` from an SSP archive (.ssp), an
unpacked .ssd file or a libcosim OspSystemStructure.xml; consumed by the system plan
(orchestrator.plan), which adds what only the FMUs know (types, value references).

Naming: a component's ``name`` is its dotted path below the root system (nested
systems are flattened: ``powertrain.engine``); a signal is ``<component>.<variable>``;
the root system's own connectors (the system's external inputs and outputs) are
named by their bare connector name (``throttle``).

Locations (``where``) are ``file:line`` strings for error messages. Units are
:class:`orchestrator.units.Unit` (plain frozen data as well).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

from ..units import Unit  # the one unit representation (SI exponents, factor, offset)

Causality = Literal["input", "output", "inout", "parameter", "calculatedParameter", "structuralParameter", "local",
                    "constant", "unspecified"]  # the last two: SSP 2.0 connector kinds
ScalarType = Literal["Real", "Integer", "Boolean", "String", "Enumeration", "Binary"]


@dataclass(frozen=True)
class Connector:
    """A connector of a component or system. ``type``/``unit`` are None when the SSD omits
    them (the FMU's model description then decides)."""

    name: str
    kind: Causality
    type: ScalarType | None = None
    unit: str | None = None
    where: str = ""
    enumeration: str | None = None  # for type 'Enumeration': the ssc:Enumeration name


@dataclass(frozen=True)
class Transformation:
    """SSP connection transformation.

    kind 'linear': target = source * factor + offset.
    kind 'boolean_map' / 'integer_map': ``mapping`` is a tuple of (source, target) pairs.
    kind 'enumeration_map': ``mapping`` is a tuple of (source item name, target item name).
    """

    kind: Literal["linear", "boolean_map", "integer_map", "enumeration_map"]
    factor: float = 1.0
    offset: float = 0.0
    mapping: tuple[tuple[object, object], ...] = ()


@dataclass(frozen=True)
class Connection:
    """A connection after flattening: from a leaf component's (or the root system's)
    connector to another. ``start_element``/``end_element`` are dotted component names,
    or "" for a connector of the root system. Chains through nested systems' connectors
    are resolved; their linear transformations composed in order."""

    start_element: str
    start_connector: str
    end_element: str
    end_connector: str
    transformation: Transformation | None = None
    where: str = ""
    # True when any hop of the chain says suppressUnitConversion="true": the plan must not
    # add a unit conversion between the two ends (the transformation replaces it).
    suppress_unit_conversion: bool = False


@dataclass(frozen=True)
class Enumeration:
    """An ssc:Enumeration of the SSD (or of an SSV): item names and their integer values."""

    name: str
    items: tuple[tuple[str, int], ...] = ()


@dataclass(frozen=True)
class ParameterValue:
    """One value to assign to a variable of a component before initialization.

    ``name`` is the FMU variable name (no component prefix); ``value`` is a Python
    bool, int, float or str already converted from the SSV text; ``unit`` is the unit
    the value is written in (None: the variable's own unit).

    Enumeration values are the item name (str) when they come from an SSV and the
    integer value when they come from an OspSystemStructure.xml; Binary values are bytes."""

    name: str
    type: ScalarType
    value: object
    unit: str | None = None
    where: str = ""


@dataclass(frozen=True)
class DataBinding:
    """A ParameterBinding whose source is a data file the SSP layer does not read itself
    (TeimOrbit, JSON): handed to the DataAccess layer. ``mapping`` holds the .ssm
    entries as (source name, target variable, transformation or None)."""

    source: str  # absolute path
    mime_type: str
    prefix: str = ""
    mapping: tuple[tuple[str, str, Transformation | None], ...] = ()
    where: str = ""


@dataclass(frozen=True)
class Component:
    name: str  # dotted path below the root system
    source: str  # absolute path of the FMU file
    connectors: tuple[Connector, ...] = ()
    parameters: tuple[ParameterValue, ...] = ()  # in order of application (later wins)
    data_bindings: tuple[DataBinding, ...] = ()
    rate: int | None = None  # rate multiple of the base step (project annotation)
    step_size: float | None = None  # OSP per-component stepSize, seconds
    worker: int | None = None  # worker process index (project annotation)
    host: str | None = None  # remote worker that steps it: a zenoh locator (project annotation)
    where: str = ""
    implementation: str | None = None  # ssd:Component@implementation: None/'any', 'ModelExchange', 'CoSimulation'
    solver: str | None = None  # rt:Component@solver: a Model Exchange solver ('cvode', 'rk4:h=1e-4', ...)


@dataclass(frozen=True)
class SystemStructure:
    name: str
    file: str  # the file the user named
    ssp_version: str  # '1.0', '2.0' or 'osp-0.1'
    components: tuple[Component, ...]
    connections: tuple[Connection, ...]
    connectors: tuple[Connector, ...] = ()  # the root system's external inputs/outputs
    units: tuple[Unit, ...] = ()
    start_time: float | None = None
    stop_time: float | None = None
    base_step: float | None = None  # project annotation or osp:FixedStepAlgorithm/BaseStepSize
    system_parameters: tuple[ParameterValue, ...] = field(default=())  # for root connectors
    enumerations: tuple[Enumeration, ...] = ()
    # ParameterBindings of data files found on systems (not aimed at a single component):
    # ``prefix`` and mapping targets are made relative to the root system.
    data_bindings: tuple[DataBinding, ...] = ()
    # Things the user should know but that do not stop the run (e.g. libcosim's 'ecco'
    # algorithm read as a fixed-step run, parameter names that match nothing).
    warnings: tuple[str, ...] = ()
    # The I/O mapping file the root system's rt:IO annotation names (absolute path), for
    # the bridges (io_clients); the orchestrator only carries it.
    io_mapping: str | None = None

    def component(self, name: str) -> Component:
        for c in self.components:
            if c.name == name:
                return c
        raise KeyError(name)

    def unit(self, name: str) -> Unit | None:
        for u in self.units:
            if u.name == name:
                return u
        return None

    def enumeration(self, name: str) -> Enumeration | None:
        for e in self.enumerations:
            if e.name == name:
                return e
        return None
