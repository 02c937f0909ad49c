"""``rtcosim ssp new``: an SSP 2.0 archive made from FMUs, for the integrator to edit (above
the plan and the run in the layers: it reads the FMUs and plans what it wrote).

    report = new_ssp("sys.ssp", ["a.fmu", "b.fmu"], connect="auto", force=False)

What it writes (SSP 2.0: the SSP1 namespaces, ``version="2.0"``):

* ``SystemStructure.ssd`` and ``resources/<file>.fmu`` (each FMU once, even when two
  components use it);
* one ``ssd:Component`` per FMU (named after the file, or ``NAME=file.fmu``), every
  scalar input, output and parameter of its model description declared as a connector
  with its SSP 2.0 type (``ssc:Float64``, ``ssc:Int32``, ...) and unit;
* ``ssd:Units`` with each unit the connectors use, from the FMUs' UnitDefinitions (the
  built-in table where an FMU leaves one undefined); two FMUs that define one unit name
  differently are an error;
* with ``connect="auto"``: one connection per input whose name is the name of exactly one
  output of another component of the same SSP type (and a unit of the same dimension);
  an input several outputs could feed, or one whose namesake does not fit, is reported
  and left for the user;
* ``ssd:DefaultExperiment`` from the FMUs' DefaultExperiments (earliest start, latest stop).

The archive is built in memory, read back by rtcosim's own reader and planned with its
FMUs before it replaces anything; then written atomically (orchestrator.outputs). An
existing target is refused unless ``force``.
"""
from __future__ import annotations

import io
import os
import re
import tempfile
import zipfile
from dataclasses import dataclass, field
from xml.sax.saxutils import quoteattr

from orchestrator.errors import ConfigError, RtcosimError
from orchestrator.fmi.description import FmuDescription, Variable, read_description, ssp_kind
from orchestrator.units import BASE_UNITS, BUILTIN, Unit, same_dimension

__all__ = ["new_ssp", "NewSspReport"]

SSD_NS = "http://ssp-standard.org/SSP1/SystemStructureDescription"
SSC_NS = "http://ssp-standard.org/SSP1/SystemStructureCommon"
_KINDS = ("input", "output", "parameter", "calculatedParameter", "structuralParameter")
_NAME_RE = re.compile(r"[^A-Za-z0-9_]+")


@dataclass(frozen=True)
class NewSspReport:
    """What ``new_ssp`` wrote: the archive, its components, connections made and the
    inputs it left unconnected with the reason (ambiguous, a type or unit mismatch)."""

    path: str
    components: tuple[tuple[str, str], ...]  # (name, FMU file)
    connections: tuple[tuple[str, str, str, str], ...]  # (from element, connector, to element, connector)
    unconnected: tuple[str, ...] = ()
    notes: tuple[str, ...] = field(default=())


def _component_name(stem: str, taken: set[str]) -> str:
    base = _NAME_RE.sub("_", stem).strip("_") or "component"
    if base[0].isdigit():
        base = "c_" + base
    name, k = base, 2
    while name in taken:
        name, k = f"{base}_{k}", k + 1
    taken.add(name)
    return name


def _connectors(d: FmuDescription) -> list[Variable]:
    return [v for v in d.variables if v.causality in _KINDS and not v.is_array]


def _unit_xml(u: Unit) -> str:
    attrs = "".join(f' {b}="{e}"' for b, e in zip(BASE_UNITS, u.dim) if e)
    if u.factor != 1.0:
        attrs += f' factor="{u.factor!r}"'
    if u.offset != 0.0:
        attrs += f' offset="{u.offset!r}"'
    return f'    <ssc:Unit name={quoteattr(u.name)}><ssc:BaseUnit{attrs}/></ssc:Unit>\n'


def _fits(a: Unit | None, b: Unit | None) -> bool:
    return a is None or b is None or same_dimension(a, b)


def new_ssp(target: str, fmus: list[str], *, connect: str | None = None, force: bool = False,
            name: str | None = None) -> NewSspReport:
    """Write the SSP archive ``target`` from ``fmus`` (paths, or ``NAME=path``); see the
    module docstring. Raises ConfigError (one line) for a bad argument or FMU."""
    from orchestrator.outputs import check_target, write_atomic

    target = os.fspath(target)
    if not target.endswith(".ssp"):
        raise ConfigError(f"{target}: name the SSP archive with the extension .ssp")
    if connect not in (None, "auto", "none"):
        raise ConfigError(f"--connect {connect}: give auto (match inputs to outputs by name and type) or none")
    if not fmus:
        raise ConfigError(f"{target}: give at least one FMU")
    if os.path.lexists(target) and not force:
        raise ConfigError(f"{target} exists; give --force to replace it")
    check_target(target, "the SSP archive")

    taken: set[str] = set()
    comps: list[tuple[str, str, FmuDescription, str]] = []  # name, path, description, resource name
    resources: dict[str, str] = {}  # real path -> resource member
    for item in fmus:
        cname, sep, path = item.partition("=")
        if not sep:
            cname, path = "", item
        if not path.endswith(".fmu"):
            raise ConfigError(f"{path}: not an .fmu file; give FMU files (or NAME=file.fmu)")
        if not os.path.isfile(path):
            raise ConfigError(f"{path}: FMU file not found")
        d = read_description(path)
        if cname:
            if cname in taken or _NAME_RE.search(cname):
                raise ConfigError(f"{item}: the component name '{cname}' is taken or not a plain name "
                                  "(letters, digits, _)")
            taken.add(cname)
        else:
            cname = _component_name(os.path.splitext(os.path.basename(path))[0], taken)
        real = os.path.realpath(path)
        if real not in resources:
            member = f"resources/{os.path.basename(path)}"
            k = 2
            while member in resources.values():
                member, k = f"resources/{k}_{os.path.basename(path)}", k + 1
            resources[real] = member
        comps.append((cname, path, d, resources[real]))

    # units: every connector's, from its FMU (built-ins where an FMU leaves one undefined)
    units: dict[str, tuple[Unit, str]] = {}
    notes: list[str] = []
    for cname, path, d, _ in comps:
        own = {u.name: u for u in d.units}
        for v in _connectors(d):
            if not v.unit:
                continue
            u = own.get(v.unit) or BUILTIN.get(v.unit)
            if u is None:
                notes.append(f"{path}: unit '{v.unit}' of {v.name} has no definition; it is declared on the "
                             "connector only")
                continue
            have = units.get(v.unit)
            if have is None:
                units[v.unit] = (u, path)
            elif (have[0].dim, have[0].factor, have[0].offset) != (u.dim, u.factor, u.offset):
                raise ConfigError(f"{path}: unit '{v.unit}' is defined differently in {have[1]}; rename it in one "
                                  "of the FMUs or edit the SSD by hand")

    def unit_of(v):
        return units[v.unit][0] if v.unit in units else None

    connections: list[tuple[str, str, str, str]] = []
    unconnected: list[str] = []
    if connect == "auto":
        outputs: dict[str, list[tuple[str, Variable]]] = {}
        for cname, _p, d, _ in comps:
            for v in _connectors(d):
                if v.causality == "output":
                    outputs.setdefault(v.name, []).append((cname, v))
        for cname, _p, d, _ in comps:
            for v in _connectors(d):
                if v.causality != "input":
                    continue
                cands = [(c, o) for c, o in outputs.get(v.name, []) if c != cname]
                fit = [(c, o) for c, o in cands if ssp_kind(o.type) == ssp_kind(v.type) and _fits(unit_of(o),
                                                                                              unit_of(v))]
                if len(fit) == 1:
                    connections.append((fit[0][0], v.name, cname, v.name))
                elif len(fit) > 1:
                    unconnected.append(f"{cname}.{v.name}: ambiguous, outputs "
                                       + ", ".join(f"{c}.{o.name}" for c, o in fit) + " match; connect one by hand")
                elif cands:
                    c, o = cands[0]
                    why = (f"{ssp_kind(o.type)} output, {ssp_kind(v.type)} input" if ssp_kind(o.type) != ssp_kind(v.type)
                           else f"unit {o.unit} cannot convert to {v.unit}")
                    unconnected.append(f"{cname}.{v.name}: not connected to {c}.{o.name} ({why})")

    sys_name = name or _component_name(os.path.splitext(os.path.basename(target))[0], set())
    ssd = _ssd_text(sys_name, comps, connections, units)
    blob = io.BytesIO()
    with zipfile.ZipFile(blob, "w", zipfile.ZIP_DEFLATED) as zf:
        zf.writestr("SystemStructure.ssd", ssd)
        for real, member in resources.items():
            zf.write(real, member)
    data = blob.getvalue()
    _self_check(target, data)
    write_atomic(target, data, what="the SSP archive")
    return NewSspReport(os.path.abspath(target), tuple((c, p) for c, p, _d, _r in comps), tuple(connections),
                        tuple(unconnected), tuple(notes))


def _ssd_text(sys_name, comps, connections, units) -> str:
    starts = [d.default_start for _c, _p, d, _r in comps if d.default_start is not None]
    stops = [d.default_stop for _c, _p, d, _r in comps if d.default_stop is not None]
    out = ['<?xml version="1.0" encoding="UTF-8"?>\n',
           f'<ssd:SystemStructureDescription xmlns:ssd="{SSD_NS}" xmlns:ssc="{SSC_NS}" version="2.0" '
           f'name={quoteattr(sys_name)} generationTool="rtcosim ssp new">\n',
           f'  <ssd:System name={quoteattr(sys_name)}>\n    <ssd:Elements>\n']
    enums: list[tuple[str, tuple]] = []
    for cname, _p, d, member in comps:
        impl = "CoSimulation"
        out.append(f'      <ssd:Component name={quoteattr(cname)} type="application/x-fmu-sharedlibrary" '
                   f'source={quoteattr(member)} implementation="{impl}">\n        <ssd:Connectors>\n')
        for v in _connectors(d):
            typ = v.type  # canonical: the SSP 2.0 type names (Float64, Int32, ..., Boolean, String)
            if typ == "Enumeration":
                ename = f"{cname}.{v.name}"
                enums.append((ename, v.enum_items))
                body = f"<ssc:Enumeration name={quoteattr(ename)}/>"
            else:
                unit = f" unit={quoteattr(v.unit)}" if v.unit and typ.startswith("Float") else ""
                body = f"<ssc:{typ}{unit}/>"
            out.append(f'          <ssd:Connector name={quoteattr(v.name)} kind="{v.causality}">{body}'
                       "</ssd:Connector>\n")
        out.append("        </ssd:Connectors>\n      </ssd:Component>\n")
    out.append("    </ssd:Elements>\n")
    if connections:
        out.append("    <ssd:Connections>\n")
        for a, b, c, e in connections:
            out.append(f"      <ssd:Connection startElement={quoteattr(a)} startConnector={quoteattr(b)} "
                       f"endElement={quoteattr(c)} endConnector={quoteattr(e)}/>\n")
        out.append("    </ssd:Connections>\n")
    out.append("  </ssd:System>\n")
    if enums:
        out.append("  <ssd:Enumerations>\n")
        for ename, items in enums:
            its = "".join(f"<ssc:Item name={quoteattr(n)} value=\"{int(k)}\"/>" for n, k in items)
            out.append(f"    <ssc:Enumeration name={quoteattr(ename)}>{its}</ssc:Enumeration>\n")
        out.append("  </ssd:Enumerations>\n")
    if units:
        out.append("  <ssd:Units>\n" + "".join(_unit_xml(u) for u, _p in units.values()) + "  </ssd:Units>\n")
    attrs = (f' startTime="{min(starts)!r}"' if starts else ' startTime="0.0"') + \
        (f' stopTime="{max(stops)!r}"' if stops else "")
    out.append(f"  <ssd:DefaultExperiment{attrs}/>\n</ssd:SystemStructureDescription>\n")
    return "".join(out)


def _self_check(target: str, data: bytes) -> None:
    """Read the archive back and plan it with its FMUs before it replaces anything: a file
    rtcosim cannot read itself is never written."""
    from orchestrator.run import load_plan

    with tempfile.TemporaryDirectory(prefix="rtcosim-ssp-new-") as tmp:
        path = os.path.join(tmp, os.path.basename(target))
        with open(path, "wb") as fh:
            fh.write(data)
        try:
            load_plan(path, require_stop=False)
        except RtcosimError as exc:
            raise ConfigError(f"{target}: the SSP made from these FMUs does not read back "
                              f"({str(exc).splitlines()[0]}); nothing was written") from None
