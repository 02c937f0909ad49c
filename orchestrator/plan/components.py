"""Component plans: each component's rate, I/O slots, parameter values and transfers.

Call order (from ``build_plan``, after the signal table and the connections):

    cli_by_comp, root_values = split_params(system, params, root, table, problems)
    data_values = data-file parameter values (orchestrator.params.binding)
    plan = plan_component(comp, description, h, comp_vars[comp.name], table, units,
                          ParameterSources(data_values, cli_by_comp), transfers, post, where, problems)

Parameter values are applied in this order, later ones winning: the data files bound
by ParameterBindings, the SSD's own values, then ``--param`` from the command line.
Every value is coerced to its variable's type and converted to its unit here, so the
plan carries values ready to hand to the FMU. A ``--param`` value may carry a unit
(``"100 km/h"``, ``"0.25 kN/mm"``): it is converted to the variable's declared unit (SI
when it declares none); a unit of another dimension is a problem.
"""
from __future__ import annotations

from dataclasses import dataclass

from orchestrator.fmi.description import FmuDescription, Variable
from orchestrator.fmi.values import coerce as _coerce
from orchestrator.plan.connections import SystemUnits
from orchestrator.plan.interface import choose_solver
from orchestrator.plan.model import ComponentPlan, Transfer, coerce_signal_value
from orchestrator.plan.signals import SignalTable
from orchestrator.plan.timebase import check_step_fits, rate_multiple
from orchestrator.ssp.model import Component, Connector, SystemStructure
from orchestrator.units import Unit, UnitError, conversion, parse_unit

__all__ = ["split_params", "ParameterSources", "plan_component", "split_value_unit"]

_SETTABLE = ("parameter", "input", "structuralParameter")


def _component_param_target(name: str, comp_names: list[str]) -> tuple[str, str] | None:
    """'comp.var' -> (comp, var), taking the longest component name that prefixes it."""
    best = None
    for c in comp_names:
        if name.startswith(c + ".") and (best is None or len(c) > len(best)):
            best = c
    return (best, name[len(best) + 1:]) if best else None


def split_params(system: SystemStructure, params: dict[str, str] | None, root: dict[str, Connector],
                 table: SignalTable, problems: list[str]) -> tuple[dict[str, list[tuple[str, str]]], dict[str, object]]:
    """Command-line values by component ({comp: [(var, text)]}) and the root connectors'
    start values ({name: value}: the system's parameters, then the command line's). In a
    system of one component (a bare FMU) a name without the component prefix is its variable."""
    comp_names = [c.name for c in system.components]
    cli_by_comp: dict[str, list[tuple[str, str]]] = {}
    root_values: dict[str, object] = {pv.name: pv.value for pv in system.system_parameters}
    for name, text in dict(params or {}).items():
        if name in root:
            try:
                root_values[name] = coerce_signal_value(text, table.by_name[name])
            except ValueError as exc:
                problems.append(f"--param {name}={text}: {exc}")
            continue
        target = _component_param_target(name, comp_names)
        if target is None and len(comp_names) == 1:
            target = (comp_names[0], name)  # one component (a bare FMU): its variable names alone
        if target is None:
            problems.append(f"--param {name}: no component or system connector of that name "
                            f"(components: {', '.join(comp_names)})")
            continue
        cli_by_comp.setdefault(target[0], []).append((target[1], text))
    return cli_by_comp, root_values


@dataclass(frozen=True)
class ParameterSources:
    data_values: dict  # {comp: [ParameterValue]} from the bound data files
    cli_by_comp: dict  # {comp: [(var, text)]} from --param


class _Assigner:
    """Collects one component's (Variable, value) pairs, each checked, coerced and in its unit."""

    def __init__(self, comp: Component, d: FmuDescription, vars_: dict[str, Variable], units: SystemUnits,
                 problems: list[str]):
        self.comp, self.d, self.vars, self.units, self.problems = comp, d, vars_, units, problems
        self.assigned: list[tuple[Variable, object]] = []
        self.origins: list[str] = []  # where each assigned value comes from (for `rtcosim info`)

    def assign(self, name, value, unit, origin) -> None:
        comp, problems = self.comp.name, self.problems
        var = self.vars.get(name)
        if var is None:
            problems.append(f"{origin}: component '{comp}' has no variable '{name}'")
            return
        if var.causality not in _SETTABLE and var.initial not in ("exact", "approx"):
            problems.append(f"{origin}: '{comp}.{name}' is a{'n' if var.causality[0] in 'aeiou' else ''} "
                            f"{var.causality} and cannot be set; set a parameter or input")
            return
        try:
            val = _coerce(value, var)
            if unit and var.unit and unit != var.unit and var.type.startswith("Float"):
                f, o = self.units.convert(unit, var.unit, (), self.d.units)
                val = tuple(x * f + o for x in val) if var.is_array else val * f + o
        except (ValueError, UnitError) as exc:
            problems.append(f"{origin}: '{comp}.{name}': {exc}")
            return
        if not _finite(val):  # NaN or inf into an FMU is not a value (it settled as an "algebraic loop")
            problems.append(f"{origin}: '{comp}.{name}' = {value!r} is not a finite number; give a finite value")
            return
        self.assigned.append((var, val))
        self.origins.append(origin)

    def assign_text(self, name, text, origin) -> None:
        """A command-line value: a number (or numbers) with an optional unit, "100 km/h",
        converted to the variable's declared unit (to SI when it declares none)."""
        var = self.vars.get(name)
        value, unit = split_value_unit(text)
        if var is None or unit is None or not var.type.startswith(("Float", "Int", "UInt")):
            self.assign(name, text, None, origin)  # a String or Boolean value is taken as it is
            return
        where = f"{origin}: '{self.comp.name}.{name}'"
        if not var.type.startswith("Float"):
            self.problems.append(f"{where}: a unit ({unit!r}) is given, but the variable is {var.type}; only "
                                 "Float values take a unit")
            return
        lookup = lambda n: self.units.lookup(n, self.d.units)  # noqa: E731 - the SSD's, the FMU's, built-in
        src = parse_unit(unit, lookup)
        if src is None:
            self.problems.append(f"{where}: unit {unit!r} is unknown; write a unit such as m, km/h, N/mm or 1/s "
                                 "(or define it in the SSD's <ssd:Units>)")
            return
        dst = parse_unit(var.unit, lookup) if var.unit else Unit(var.unit or "SI", src.dim)
        if dst is None:
            self.problems.append(f"{where}: the variable's unit {var.unit!r} is unknown, so {unit!r} cannot be "
                                 "converted to it; give the value without a unit")
            return
        try:
            f, o = conversion(src, dst)
            val = _coerce(value, var)
        except (ValueError, UnitError) as exc:
            self.problems.append(f"{where}: {exc}")
            return
        val = tuple(x * f + o for x in val) if var.is_array else val * f + o
        if not _finite(val):
            self.problems.append(f"{where}: {text!r} is not a finite number; give a finite value")
            return
        self.assigned.append((var, val))
        self.origins.append(origin)


def _parameters(comp, d, vars_, units, sources: ParameterSources, where, problems) -> tuple[tuple, tuple]:
    """The component's parameter values in the order they are set (data files, SSD, --param),
    and where each comes from."""
    a = _Assigner(comp, d, vars_, units, problems)
    for pv in sources.data_values.get(comp.name, ()):  # data files first: the SSD's own values win
        a.assign(pv.name, pv.value, pv.unit, pv.where or where)
    for pv in comp.parameters:
        a.assign(pv.name, pv.value, pv.unit, pv.where or where)
    for name, text in sources.cli_by_comp.get(comp.name, []):
        a.assign_text(name, text, f"--param {comp.name}.{name}")
    return tuple(a.assigned), tuple(a.origins)


def _finite(val) -> bool:
    """Whether a Float value (or every element of an array) is finite; other types are."""
    import math

    vals = val if isinstance(val, tuple) else (val,)
    return all(not isinstance(x, float) or math.isfinite(x) for x in vals)


def _is_number(token: str) -> bool:
    try:
        float(token)
    except ValueError:
        return False
    return True


def split_value_unit(text: str) -> tuple[str, str | None]:
    """'100 km/h' -> ('100', 'km/h'); '1 2 3 mm' -> ('1 2 3', 'mm'); '2' -> ('2', None).
    The value is the leading whitespace-separated numbers, the unit the rest (None when
    every token is a number, or none is)."""
    parts = str(text).split()
    k = 0
    while k < len(parts) and _is_number(parts[k]):
        k += 1
    if k == 0 or k == len(parts):
        return str(text), None
    return " ".join(parts[:k]), " ".join(parts[k:])


def _io(comp_name: str, d: FmuDescription, table: SignalTable, causality: str) -> tuple:
    return tuple((v, table.by_name[f"{comp_name}.{v.name}"]) for v in d.variables
                 if v.causality == causality and not v.is_array)


def plan_component(comp: Component, d: FmuDescription, h: float, vars_: dict[str, Variable], table: SignalTable,
                   units: SystemUnits, sources: ParameterSources, transfers: dict[str, list[Transfer]],
                   post: dict[str, list[Transfer]], where: str, problems: list[str],
                   notes: list[str] | None = None, solvers: dict | None = None) -> ComponentPlan:
    """One component's plan: rate (and whether the FMU can take that step), parameters, I/O."""
    k = rate_multiple(comp, h, where, problems)
    check_step_fits(comp.name, d, k * h, where, problems, notes)
    parameters, origins = _parameters(comp, d, vars_, units, sources, where, problems)
    solver = choose_solver(comp, d, solvers, where, problems)
    return ComponentPlan(comp.name, comp.source, d, k, comp.worker, _io(comp.name, d, table, "input"),
                         _io(comp.name, d, table, "output"), parameters, tuple(transfers[comp.name]),
                         tuple(post[comp.name]), parameter_origins=origins, solver=solver,
                         host=getattr(comp, "host", None))
