"""The system plan: a parsed system description joined with its FMUs' model descriptions.

``build_plan`` checks everything that can be checked before any FMU is instantiated
and reports every problem at once (``ValidationError``): unknown components and
connectors, type mismatches, two sources driving one input, incompatible units, step
sizes an FMU cannot take, unknown parameters and bad parameter values.

The result is plain, frozen data (``model``): the signal table (every FMU input, output
and parameter and the root system's connectors, each with its store and slot), the time
base, each component's rate and I/O slots, and the connection transfers compiled to
(kind, source slot, target slot, factor, offset). The engine turns it into running
state; the RTDB publishes the signal table as its catalog.

``build_plan`` runs the stages in this order, each appending to one list of problems:

    descriptions    read each component's modelDescription.xml        (here)
    FMU files       archive safety, this platform's binary (no load)  fmi.preflight.check_fmu_file
    time base       base step, start/stop, stop tick n_end            timebase.resolve_time_base
    signal table    FMU variables, then root connectors: store, slot  signals.SignalTable
                    (component connectors checked against the FMU's variables)
    connections     transfers with unit conversion and transformations  connections.compile_connections
    parameters      --param split by component, root start values     components.split_params
    data files      ParameterBindings read by the DataAccess layer    orchestrator.params.binding
    components      rate multiple, step checks, parameter values, I/O  components.plan_component
"""
from __future__ import annotations

import os

from orchestrator.errors import ValidationError
from orchestrator.fmi.description import FmuDescription, read_description
from orchestrator.fmi.preflight import check_fmu_file
from orchestrator.plan.interface import check_solver_names
from orchestrator.fmi.values import parse_value
from orchestrator.plan.components import ParameterSources, plan_component, split_params
from orchestrator.plan.connections import SystemUnits, compile_connections
from orchestrator.plan.model import (X_COPY_I64, X_COPY_STR, X_I64_TO_F64, X_LIN_F64, X_LIN_I64, X_MAP_I64,
                                     ComponentPlan, Signal, SystemPlan, Transfer, coerce_signal_value)
from orchestrator.plan.signals import SignalTable
from orchestrator.plan.timebase import TimeBase, resolve_time_base
from orchestrator.ssp.model import ParameterValue, SystemStructure

__all__ = ["Signal", "Transfer", "ComponentPlan", "SystemPlan", "TimeBase", "build_plan", "parse_value",
           "coerce_signal_value", "X_LIN_F64", "X_COPY_I64", "X_I64_TO_F64", "X_MAP_I64", "X_LIN_I64", "X_COPY_STR",
           "ParameterValue"]


def _read_descriptions(system: SystemStructure, given, problems: list[str]) -> dict[str, FmuDescription]:
    """Each component's model description: the given ones, else read from its FMU."""
    descriptions = dict(given or {})
    for comp in system.components:
        if comp.name not in descriptions:
            try:
                descriptions[comp.name] = read_description(comp.source)
            except Exception as exc:  # FmuLoadError or an unreadable file
                problems.append(f"{system.file}: component '{comp.name}': {exc}")
    return descriptions


def build_plan(system: SystemStructure, *, step: float | None = None, stop_time: float | None = None,
               start_time: float | None = None, params: dict[str, str] | None = None,
               descriptions: dict[str, FmuDescription] | None = None, require_stop: bool = True,
               solvers: dict[str, str] | None = None) -> SystemPlan:
    """Join ``system`` with its FMUs into a SystemPlan; raise ValidationError listing every problem.

    ``require_stop=False`` lets a system without a stop time be inspected (``info``).
    ``params`` maps dotted names (``comp.var`` or a root connector) to text values from the
    command line; they win over the system description's parameter values. ``solvers``
    maps component names (or '*') to Model Exchange solver specs (``plan.interface``).
    """
    problems: list[str] = []
    notes: list[str] = list(getattr(system, "warnings", ()) or ())
    descriptions = _read_descriptions(system, descriptions, problems)
    for comp in system.components:  # what loading the FMU would refuse, found without loading it
        if comp.name in descriptions and comp.source and os.path.exists(comp.source):
            problems.extend(f"component '{comp.name}': {p}" for p in check_fmu_file(comp.source,
                                                                                   descriptions[comp.name]))
    units = SystemUnits(system)
    tb = resolve_time_base(system, descriptions, step=step, start_time=start_time, stop_time=stop_time,
                           require_stop=require_stop, problems=problems, notes=notes)

    table = SignalTable()
    comp_vars = table.add_components(system, descriptions)
    table.check_component_connectors(system, descriptions, problems)
    root = table.add_root_connectors(system, problems)
    transfers, post = compile_connections(system, table, comp_vars, root, descriptions, units, problems)
    cli_by_comp, root_values = split_params(system, params, root, table, problems)

    # ParameterBindings whose source is a data file (TeimOrbit, JSON): the DataAccess layer
    from orchestrator.params.binding import bind_data_files

    data_values, data_problems = bind_data_files(system, descriptions)
    problems.extend(data_problems)
    sources = ParameterSources(data_values, cli_by_comp)
    comps = tuple(plan_component(comp, descriptions[comp.name], tb.h, comp_vars[comp.name], table, units, sources,
                                 transfers, post, comp.where or system.file, problems, notes, solvers)
                  for comp in system.components if comp.name in descriptions)
    check_solver_names(solvers, system.components, problems)

    signals = table.with_root_starts(root_values)
    if problems:
        raise ValidationError(problems)
    return SystemPlan(system=system, base_step=tb.h, start_time=tb.t0, n_end=tb.n_end, components=comps,
                      signals=signals, n_f64=table.counters[0], n_i64=table.counters[1], n_str=table.counters[2],
                      root_inputs=tuple(s for s in signals if s.causality == "system_input"), notes=tuple(notes),
                      timebase=tb)
