"""Connection compilation: each SSP connection becomes one ``Transfer``
(kind, source slot, target slot, factor, offset[, mapping]).

Call order (from ``build_plan``, after the signal table is complete):

    units = SystemUnits(system)
    transfers, post = compile_connections(system, table, comp_vars, root, descriptions, units, problems)

``transfers[c]`` run into component c's inputs before its step; ``post[c]`` into root
outputs after c's commit. Semantics:
  * a transfer reads the source's committed value, converts it to the target's unit,
    then applies the SSP transformation (with suppressUnitConversion the
    transformation replaces the conversion), as the SSP standard orders them;
  * Integer -> Real connections are allowed; every other type change is an error;
  * a root-system input drives component inputs; a root-system output is fed by a
    component output and updated when that output commits.
Every problem is appended to ``problems`` and the connection skipped, so all are reported.
"""
from __future__ import annotations

from typing import NamedTuple

from orchestrator.fmi.description import FmuDescription, Variable, ssp_kind
from orchestrator.plan.model import (X_COPY_I64, X_COPY_STR, X_I64_TO_F64, X_LIN_F64, X_LIN_I64, X_MAP_I64, Signal,
                                     Transfer)
from orchestrator.plan.signals import SignalTable
from orchestrator.ssp.model import Connection, Connector, SystemStructure
from orchestrator.units import BUILTIN, Unit, UnitError, conversion

__all__ = ["SystemUnits", "compile_connections"]

_INTS = ("Integer", "Enumeration")


class SystemUnits:
    """Unit lookup: the SSD's own units, then the FMU's, then the built-in table."""

    def __init__(self, system: SystemStructure):
        self.system_units = {u.name: u for u in system.units}

    def lookup(self, name: str, fmu_units=()) -> Unit | None:
        if name in self.system_units:
            return self.system_units[name]
        for u in fmu_units:
            if u.name == name:
                return u
        return BUILTIN.get(name)

    def convert(self, src: str | None, dst: str | None, src_units=(), dst_units=()) -> tuple[float, float]:
        """(factor, offset) taking a value in ``src`` to ``dst``; (1, 0) when either is unset."""
        if not src or not dst or src == dst:
            return 1.0, 0.0
        a, b = self.lookup(src, src_units), self.lookup(dst, dst_units)
        if a is None or b is None:
            unknown = src if a is None else dst
            raise UnitError(f"unit {unknown!r} is unknown; define it in the SSD's <ssd:Units>")
        return conversion(a, b)


class _Endpoints:
    """Resolves a connection end (element, connector) to (signal, causality, variable)."""

    def __init__(self, system, table: SignalTable, comp_vars, root: dict[str, Connector], problems):
        self.table, self.comp_vars, self.root, self.problems = table, comp_vars, root, problems
        self.comp_names = [c.name for c in system.components]

    def resolve(self, element: str, connector: str, where: str):
        if element == "":
            if connector not in self.root:
                self.problems.append(f"{where}: connection names system connector '{connector}', which the system "
                                     f"does not have (it has: {', '.join(sorted(self.root)) or 'none'})")
                return None
            return self.table.by_name.get(connector), self.root[connector].kind, None
        if element not in self.comp_vars:
            if element not in self.comp_names:
                self.problems.append(f"{where}: connection names component '{element}', which does not exist "
                                     f"(components: {', '.join(self.comp_names)})")
            return None
        var = self.comp_vars[element].get(connector)
        if var is None:
            near = [n for n in self.comp_vars[element] if connector.lower() in n.lower()][:5]
            hint = f"; similar: {', '.join(near)}" if near else ""
            self.problems.append(f"{where}: component '{element}' has no variable '{connector}'{hint}")
            return None
        return self.table.by_name.get(f"{element}.{connector}"), var.causality, var


def _is_source(causality: str, element: str) -> bool:
    """Can this end feed a connection? (an FMU output, or a root input)"""
    return causality in ("output", "calculatedParameter") if element else causality in ("input", "parameter", "inout")


def _is_sink(causality: str, element: str) -> bool:
    """Can this end be fed? (an FMU input, or a root output)"""
    return causality == "input" if element else causality in ("output", "inout")


def _transfer_kind(sa: Signal, sb: Signal, con: Connection, where: str, problems: list[str]) -> int | None:
    """The kind for the two ends' types, before any transformation; None on a mismatch."""
    ta, tb = ssp_kind(sa.type), ssp_kind(sb.type)
    if ta == "String" or tb == "String":
        if ta != tb or con.transformation is not None:
            problems.append(f"{where}: type mismatch: {sa.name} is {sa.type}, {sb.name} is {sb.type}"
                            + ("" if ta != tb else "; a String connection takes no transformation"))
            return None
        return X_COPY_STR
    if ta == "Real" and tb == "Real":
        return X_LIN_F64
    if ta in _INTS and tb == "Real":
        return X_I64_TO_F64
    if (ta in _INTS and tb in _INTS) or (ta == "Boolean" and tb == "Boolean"):
        return X_COPY_I64
    problems.append(f"{where}: type mismatch: {sa.name} is {sa.type}, {sb.name} is {sb.type}; "
                    "connect signals of the same type")
    return None


def _apply_transformation(kind, sa, sb, va, vb, con, where, problems):
    """(kind, factor, offset, mapping) after the connection's SSP transformation."""
    tr = con.transformation
    factor, offset, mapping = 1.0, 0.0, ()
    if tr is None or kind == X_COPY_STR:
        return kind, factor, offset, mapping
    if tr.kind == "linear":
        if kind == X_COPY_I64:
            kind = X_LIN_I64
        factor, offset = tr.factor, tr.offset
    elif tr.kind in ("boolean_map", "integer_map"):
        kind = X_MAP_I64
        mapping = tuple((int(x), int(y)) for x, y in tr.mapping)
    elif tr.kind == "enumeration_map":
        items_a = dict(va.enum_items) if va else {}
        items_b = dict(vb.enum_items) if vb else {}
        pairs = []
        for x, y in tr.mapping:
            if x not in items_a or y not in items_b:
                problems.append(f"{where}: enumeration mapping {x} -> {y}: item not declared by "
                                f"{sa.name} or {sb.name}")
                continue
            pairs.append((items_a[x], items_b[y]))
        kind, mapping = X_MAP_I64, tuple(pairs)
    return kind, factor, offset, mapping


def _end_units(sa, sb, va, vb, key_a, key_b, ssd_unit) -> tuple[str | None, str | None]:
    """The units of a connection's ends: the FMU's unit, else the SSD connector's, else the signal's."""
    return ((va.unit if va else None) or ssd_unit.get(key_a) or sa.unit,
            (vb.unit if vb else None) or ssd_unit.get(key_b) or sb.unit)


def _unit_conversion(sa, sb, ua, ub, descriptions, units: SystemUnits) -> tuple[float, float]:
    """(factor, offset) from the source's unit ``ua`` to the target's ``ub``. Raises UnitError."""
    return units.convert(ua, ub, descriptions[sa.owner].units if sa.owner in descriptions else (),
                         descriptions[sb.owner].units if sb.owner in descriptions else ())


def _describe(con, kind, ua, ub, conv, suppressed) -> str:
    """What a connection does to the value, for `rtcosim info`: its unit conversion and its
    SSP transformation, in the order they apply ("" when it copies the value)."""
    parts = []
    if suppressed:
        parts.append(f"unit conversion {ua} -> {ub} suppressed")
    elif conv != (1.0, 0.0):
        parts.append(f"unit {ua} -> {ub}: x{conv[0]:.10g}" + (f" {conv[1]:+.10g}" if conv[1] else ""))
    tr = con.transformation
    if tr is not None and kind != X_COPY_STR:
        if tr.kind == "linear":
            parts.append(f"linear: x{tr.factor:.10g}" + (f" {tr.offset:+.10g}" if tr.offset else ""))
        else:
            pairs = ", ".join(f"{x}->{y}" for x, y in tr.mapping)
            parts.append(f"{tr.kind.replace('_', ' ')}: {pairs}")
    return "; ".join(parts)


def compile_connections(system: SystemStructure, table: SignalTable, comp_vars: dict[str, dict[str, Variable]],
                        root: dict[str, Connector], descriptions: dict[str, FmuDescription], units: SystemUnits,
                        problems: list[str]) -> tuple[dict[str, list[Transfer]], dict[str, list[Transfer]]]:
    """Every connection as a Transfer: ({component: transfers into its inputs},
    {component: transfers from its outputs into root outputs})."""
    comp_names = [c.name for c in system.components]
    transfers: dict[str, list[Transfer]] = {n: [] for n in comp_names}
    post: dict[str, list[Transfer]] = {n: [] for n in comp_names}
    driven: dict[str, str] = {}
    # units declared on the SSD's connectors, used where the FMU declares none
    ssd_unit = {(c.name, k.name): k.unit for c in system.components for k in c.connectors if k.unit}
    ssd_unit.update({("", k.name): k.unit for k in system.connectors if k.unit})
    endpoints = _Endpoints(system, table, comp_vars, root, problems)
    for con in system.connections:
        where = con.where or system.file
        compiled = _compile_one(con, where, endpoints, driven, ssd_unit, descriptions, units, problems)
        if compiled is None:
            continue
        t, sa, sb = compiled
        if sb.owner:
            transfers[sb.owner].append(t)
        elif sa.owner:
            post[sa.owner].append(t)
        else:
            problems.append(f"{where}: system input '{sa.name}' connected straight to system output "
                            f"'{sb.name}'; route it through a component")
    return transfers, post


class _End(NamedTuple):
    """One end of a connection: its signal, its FMU variable (None for a root connector)
    and its (element, connector) key in the SSD."""
    sig: Signal
    var: Variable | None
    key: tuple[str, str]


def _oriented(con, where, endpoints: _Endpoints, problems) -> tuple[_End, _End] | None:
    """The connection's (source, target) ends, following the causalities (an SSD may
    write a connection end-to-start); None if an end is unknown or neither way fits."""
    a = endpoints.resolve(con.start_element, con.start_connector, where)
    b = endpoints.resolve(con.end_element, con.end_connector, where)
    if a is None or b is None:
        return None
    (sa, ka, va), (sb, kb, vb) = a, b
    if sa is None or sb is None:
        problems.append(f"{where}: connection {con.start_element}.{con.start_connector} -> "
                        f"{con.end_element}.{con.end_connector} uses an array or unsupported variable")
        return None
    start = _End(sa, va, (con.start_element, con.start_connector))
    end = _End(sb, vb, (con.end_element, con.end_connector))
    if _is_source(ka, con.start_element) and _is_sink(kb, con.end_element):
        return start, end
    if _is_source(kb, con.end_element) and _is_sink(ka, con.start_element):
        return end, start  # written end-to-start
    problems.append(f"{where}: connection {sa.name} ({ka}) -> {sb.name} ({kb}) does not go from an "
                    "output to an input; swap or fix the connectors")
    return None


def _compile_one(con, where, endpoints: _Endpoints, driven, ssd_unit, descriptions, units,
                 problems) -> tuple[Transfer, Signal, Signal] | None:
    """One connection's (Transfer, source, target) oriented source to target, or None
    (its problems appended)."""
    ends = _oriented(con, where, endpoints, problems)
    if ends is None:
        return None
    (sa, va, key_a), (sb, vb, key_b) = ends
    if sb.name in driven:
        problems.append(f"{where}: input '{sb.name}' is driven by two sources ({driven[sb.name]} and "
                        f"{sa.name}); remove one connection")
        return None
    driven[sb.name] = sa.name
    kind = _transfer_kind(sa, sb, con, where, problems)
    if kind is None:
        return None
    kind, factor, offset, mapping = _apply_transformation(kind, sa, sb, va, vb, con, where, problems)
    ua, ub = _end_units(sa, sb, va, vb, key_a, key_b, ssd_unit)
    conv, suppressed = (1.0, 0.0), False
    if kind in (X_LIN_F64, X_I64_TO_F64, X_LIN_I64):
        try:
            cf, co = _unit_conversion(sa, sb, ua, ub, descriptions, units)
        except UnitError as exc:
            problems.append(f"{where}: connection {sa.name} -> {sb.name}: incompatible units: {exc}")
            return None
        if getattr(con, "suppress_unit_conversion", False) and con.transformation is not None:
            suppressed = (cf, co) != (1.0, 0.0)
            cf, co = 1.0, 0.0  # SSP: the transformation replaces the unit conversion
        conv = (cf, co)
        # SSP: convert to the target's unit first, then apply the transformation
        factor, offset = factor * cf, factor * co + offset
    note = _describe(con, kind, ua, ub, conv, suppressed)
    return Transfer(kind, sa.slot, sb.slot, factor, offset, mapping, sa.name, sb.name, note=note,
                    source_unit=ua, target_unit=ub), sa, sb
