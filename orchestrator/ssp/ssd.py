"""SSD reading: the elements of an ssd:SystemStructureDescription into the working tree.

Owner of the system tree as the files write it (:mod:`.tree`): systems, FMU components,
referenced .ssd/.ssp systems, connectors, this project's ``org.rtcosim`` annotations
(rt:Simulation, rt:IO, rt:Component), the OSP annotations inside SSP files (read by
:mod:`.ospannotations`), the DefaultExperiment and the base step.

Call order (driven by :func:`orchestrator.ssp.reader.load_into`):

1. :meth:`SsdReader.read` merges the document's units and enumerations into the
   system's :class:`~.definitions.Definitions`, reads the root system and everything
   below it (referenced files through :class:`~.sources.SourceFiles`) and checks the
   flattened names; it returns an :class:`SsdTree`;
2. :mod:`.flatten` and :mod:`.bindings` work on that tree;
3. :meth:`SsdReader.experiment` then settles start, stop and base step (their
   problems are reported after those of connections and parameters).

Problems go to the load's one :class:`~.xmlutil.Problems`; nothing is raised here
except when the document has no ssd:System at all.
"""
from __future__ import annotations

import math
import os
from dataclasses import dataclass

from lxml import etree

from ..errors import ValidationError
from .definitions import Definitions
from .ospannotations import OSP_ANNOTATION_TYPES, read_algorithm, read_step_size_hint
from .sources import SourceFiles, fmu_exists
from .structure import FLOAT_TYPES, INT_TYPES, TYPE_NAMES
from .tree import Conn, Node, annotations, bindings, collect_components, dotted
from .xmlutil import RT_NS, SSC_NS, SSD_NS, XmlDoc, child, children, fmt_list, label, parse_double, parse_int, split_tag

__all__ = ["SsdReader", "SsdTree", "DEFAULT_SSD", "FMU_TYPE", "SSD_TYPE", "SSP_TYPE", "RT_ANNOTATION_TYPE",
           "MIN_RATE", "MIN_WORKER", "is_ssd"]

DEFAULT_SSD = "SystemStructure.ssd"
FMU_TYPE = "application/x-fmu-sharedlibrary"
SSD_TYPE = "application/x-ssp-definition"
SSP_TYPE = "application/x-ssp-package"
RT_ANNOTATION_TYPE = "org.rtcosim"
#: Smallest accepted rt:Component@rate and rt:Component@worker.
MIN_RATE = 1
MIN_WORKER = 1


def is_ssd(doc: XmlDoc) -> bool:
    ns, local = split_tag(doc.root.tag)
    return ns == SSD_NS and local == "SystemStructureDescription"


@dataclass
class SsdTree:
    """What :meth:`SsdReader.read` found: the root system and its FMU components (flattened order)."""

    doc: XmlDoc
    root: Node
    components: list[Node]


class SsdReader:
    def __init__(self, files: SourceFiles, defs: Definitions) -> None:
        self.files = files
        self.defs = defs
        self.problems = files.problems
        self.ssd_stack: list[str] = []
        self.base_steps: list[tuple[float, str, str]] = []  # (value, where, origin)
        self.start_time: float | None = None
        self.stop_time: float | None = None
        self.io_mapping: str | None = None  # rt:IO@mapping, resolved against the .ssd's folder

    def read(self, doc: XmlDoc) -> SsdTree:
        root_el = doc.root
        self.ssd_stack.append(doc.path)
        self.defs.merge(doc, child(root_el, SSD_NS, "Units"), child(root_el, SSD_NS, "Enumerations"))
        sys_el = child(root_el, SSD_NS, "System")
        if sys_el is None:
            raise ValidationError(self.problems.items or [
                f"{doc.at(root_el)}: ssd:SystemStructureDescription: has no ssd:System; add the root system"])
        root = self._read_system(doc, sys_el, "", None)
        self._read_default_experiment(doc, child(root_el, SSD_NS, "DefaultExperiment"))
        for ann in annotations(root_el):
            self._system_annotation(doc, ann, "ssd:SystemStructureDescription")
        for ann in annotations(sys_el):
            self._system_annotation(doc, ann, "ssd:System")
        self.ssd_stack.pop()
        comps = collect_components(root, [])
        self._check_flat_names(root, comps)
        return SsdTree(doc, root, comps)

    def experiment(self, doc: XmlDoc) -> tuple[float | None, float | None, float | None]:
        """(start time, stop time, base step) of the system read from ``doc``."""
        base_step = self._base_step()
        if self.start_time is not None and self.stop_time is not None and self.stop_time < self.start_time:
            de = child(doc.root, SSD_NS, "DefaultExperiment")
            self.problems.add(doc.at(de), "ssd:DefaultExperiment@stopTime",
                              f"{self.stop_time:g} is before startTime {self.start_time:g}",
                              "make stopTime later than startTime")
        return self.start_time, self.stop_time, base_step

    def _read_system(self, doc: XmlDoc, el: etree._Element, path: str, parent: Node | None,
                     name: str | None = None) -> Node:
        name = name or el.get("name") or "?"
        node = Node("system", name, path, doc, el, doc.at(el), parent=parent)
        node.connectors = self._read_connectors(doc, el, node)
        node.bindings = [(b, doc, None) for b in bindings(el)]
        elements = child(el, SSD_NS, "Elements")
        if elements is not None:
            for e in children(elements):
                ns, local = split_tag(e.tag)
                if ns != SSD_NS:
                    continue
                ename = e.get("name")
                if ename is None:
                    continue  # reported by validation
                if ename in node.children:
                    self.problems.add(doc.at(e), f"{label(e.tag)} '{ename}'",
                                      f"has the same name as the element at {node.children[ename].where} in "
                                      f"{node.title()}", "give every element of a system a unique name")
                    continue
                cpath = dotted(path, ename)
                if local == "Component":
                    cnode = self._read_component(doc, e, cpath, node)
                elif local == "System":
                    cnode = self._read_system(doc, e, cpath, node)
                elif local == "SignalDictionaryReference":
                    self.problems.add(doc.at(e), f"ssd:SignalDictionaryReference '{ename}'",
                                      "signal dictionaries are not supported by rtcosim",
                                      "connect the components directly instead")
                    node.failed.add(ename)
                    continue
                else:
                    continue
                if cnode is not None:
                    node.children[ename] = cnode
                else:
                    node.failed.add(ename)
        conns = child(el, SSD_NS, "Connections")
        if conns is not None:
            node.connections = [(c, doc) for c in children(conns, SSD_NS, "Connection")]
        if child(el, SSD_NS, "SignalDictionaries") is not None:
            sd = child(el, SSD_NS, "SignalDictionaries")
            self.problems.add(doc.at(sd), "ssd:SignalDictionaries", "signal dictionaries are not supported by rtcosim",
                              "connect the components directly instead")
        for ann in annotations(el):
            if ann.get("type") == RT_ANNOTATION_TYPE and parent is not None:
                for x in children(ann, RT_NS):
                    self.problems.add(doc.at(x), label(x.tag), f"is on nested {node.title()}",
                                      "put rt:Simulation on the root system and rt:Component on components")
        return node

    def _read_connectors(self, doc: XmlDoc, el: etree._Element, owner: Node) -> dict[str, Conn]:
        out: dict[str, Conn] = {}
        cons = child(el, SSD_NS, "Connectors")
        if cons is None:
            return out
        units = doc.extra.get("units", {})
        enums = doc.extra.get("enums", {})
        for c in children(cons, SSD_NS, "Connector"):
            name, kind = c.get("name"), c.get("kind")
            if name is None or kind is None:
                continue
            where = doc.at(c)
            if name in out:
                self.problems.add(where, f"ssd:Connector '{name}'",
                                  f"is declared twice on {owner.title()} (first at {out[name].where})",
                                  "declare each connector once")
                continue
            ctype = unit = enum = None
            for t in children(c, SSC_NS):
                local = split_tag(t.tag)[1]
                if local not in TYPE_NAMES:
                    if local == "Dimension":
                        self.problems.add(doc.at(t), f"ssd:Connector '{name}'", "array connectors are not supported",
                                          "connect the array elements as scalar connectors")
                    continue
                if local == "Clock":
                    self.problems.add(doc.at(t), f"ssd:Connector '{name}'", "clock connectors are not supported",
                                      "remove the clock connector")
                    break
                if local in FLOAT_TYPES:
                    ctype, unit = "Real", t.get("unit")
                elif local in INT_TYPES:
                    ctype = "Integer"
                else:
                    ctype = local
                if local == "Enumeration":
                    enum = t.get("name")
                    if enum is not None and enum not in enums:
                        self.problems.add(doc.at(t), "ssc:Enumeration@name",
                                          f"connector '{name}' refers to the unknown enumeration '{enum}' "
                                          f"(defined: {fmt_list(sorted(enums))})",
                                          "define it in ssd:Enumerations or correct the name")
                if unit is not None and unit not in units:
                    self.problems.add(doc.at(t), f"{label(t.tag)}@unit",
                                      f"connector '{name}' uses the unknown unit '{unit}' "
                                      f"(defined: {fmt_list(sorted(units))})",
                                      "define it in ssd:Units or correct the name")
                break
            out[name] = Conn(name, kind, ctype, unit, enum, where)
        return out

    def _read_component(self, doc: XmlDoc, el: etree._Element, path: str, parent: Node) -> Node | None:
        name = el.get("name") or "?"
        ctype = (el.get("type") or FMU_TYPE).strip()
        where = doc.at(el)
        title = f"ssd:Component '{path}'"
        src_attr = el.get("source")
        if src_attr is None:
            self.problems.add(where, f"{title}@source", "is missing",
                              "give the FMU (e.g. resources/model.fmu); rtcosim cannot run a component without one")
            return None
        source, frag = self.files.resolve_uri(doc, src_attr, el, "source")
        if ctype in (SSD_TYPE, SSP_TYPE):
            return self._read_referenced_system(doc, el, path, parent, ctype, source, frag)
        if ctype != FMU_TYPE:
            self.problems.add(where, f"{title}@type", f"the component type '{ctype}' is not supported",
                              f"use an FMU ({FMU_TYPE}), an .ssd ({SSD_TYPE}) or an .ssp ({SSP_TYPE})")
            return None
        node = Node("component", name, path, doc, el, where, parent=parent)
        node.connectors = self._read_connectors(doc, el, node)
        node.bindings = [(b, doc, None) for b in bindings(el)]
        node.implementation = el.get("implementation")  # the plan checks it against the FMU's interfaces
        if source is not None:
            node.source = source
            node.source_display = self.files.display(source)
            if not fmu_exists(source):
                self.problems.add(where, f"{title}@source",
                                  f"the FMU '{src_attr}' of component '{path}' does not exist (looked for "
                                  f"{os.path.abspath(source)})", "put the FMU there or correct the path")
        self._component_annotations(doc, el, node)
        return node

    def _read_referenced_system(self, doc: XmlDoc, el: etree._Element, path: str, parent: Node, ctype: str,
                                source: str | None, frag: str) -> Node | None:
        where = doc.at(el)
        title = f"ssd:Component '{path}'"
        if source is None:
            return None
        if not os.path.isfile(source):
            self.problems.add(where, f"{title}@source", f"the referenced file '{el.get('source')}' does not exist "
                              f"(looked for {self.files.display(source)})", "put the file there or correct the path")
            return None
        if ctype == SSP_TYPE:
            sub_display = self.files.display(source)
            try:
                dest = self.files.extract(source, sub_display)
            except ValidationError as e:
                for p in e.problems:
                    self.problems.add_line(p)
                return None
            ssd_path = os.path.join(dest, frag or DEFAULT_SSD)
            confine = dest
            if not os.path.isfile(ssd_path):
                self.problems.add(where, f"{title}@source", f"the package has no {frag or DEFAULT_SSD}",
                                  "name an .ssd that the package holds after '#'")
                return None
        else:
            ssd_path, confine = source, doc.confine
        real = os.path.realpath(ssd_path)
        if real in self.ssd_stack:
            self.problems.add(where, f"{title}@source", "the system references itself (directly or through other "
                              "files)", "break the cycle of referenced system descriptions")
            return None
        sub = self.files.read_xml(ssd_path, confine=confine)
        if sub is None:
            return None
        ns, local = split_tag(sub.root.tag)
        if ns != SSD_NS or local != "SystemStructureDescription":
            self.problems.add(sub.at(sub.root), label(sub.root.tag), "is not an ssd:SystemStructureDescription",
                              f"reference an .ssd file from component '{path}'")
            return None
        sys_el = child(sub.root, SSD_NS, "System")
        if sys_el is None:
            return None
        self.ssd_stack.append(real)
        self.defs.merge(sub, child(sub.root, SSD_NS, "Units"), child(sub.root, SSD_NS, "Enumerations"))
        node = self._read_system(sub, sys_el, path, parent, name=el.get("name"))
        self.ssd_stack.pop()
        node.where = where
        # SSP: the component's own bindings act as if placed in the referenced top-level system, after its own
        node.bindings.extend((b, doc, None) for b in bindings(el))
        declared = self._read_connectors(doc, el, node)
        for cname, c in declared.items():
            inner = node.connectors.get(cname)
            if inner is None:
                self.problems.add(c.where, f"ssd:Connector '{cname}'",
                                  f"component '{path}' declares a connector that its system description "
                                  f"{sub.display} does not have (it has: {fmt_list(node.connectors)})",
                                  "remove it or add it to the referenced system")
            elif inner.kind != c.kind:
                self.problems.add(c.where, f"ssd:Connector '{cname}'@kind",
                                  f"is '{c.kind}' here but '{inner.kind}' in {sub.display}", "make them equal")
        for ann in annotations(el):
            if ann.get("type") == RT_ANNOTATION_TYPE:
                for x in children(ann, RT_NS):
                    self.problems.add(doc.at(x), label(x.tag), f"is on '{path}', which is a system, not an FMU",
                                      "put rt:Component on the FMU components inside it")
        return node

    # ---------------------------------------------------------------- annotations

    def _component_annotations(self, doc: XmlDoc, el: etree._Element, node: Node) -> None:
        for ann in annotations(el):
            atype = ann.get("type")
            if atype == RT_ANNOTATION_TYPE:
                for x in self._rt_children(doc, ann, ("Component",), "on a component"):
                    node.rate = self._rt_int(doc, x, "rate", MIN_RATE, node.rate)
                    node.worker = self._rt_int(doc, x, "worker", MIN_WORKER, node.worker)
                    node.solver = x.get("solver", node.solver)  # checked by the plan (parse_solver)
                    host = x.get("host")
                    if host is not None:
                        if host.strip():
                            node.host = host.strip()
                        else:
                            self.problems.add(doc.at(x), "rt:Component@host", "is empty",
                                              "give the remote worker's zenoh locator, e.g. tcp/10.0.0.2:7447")
                    for a in x.attrib:
                        if a not in ("rate", "worker", "solver", "host"):
                            self.problems.add(doc.at(x), f"rt:Component@{a}", "is not a known attribute",
                                              "use rate=\"N\", worker=\"N\", solver=\"cvode|rk4:h=..|euler:h=..\" "
                                              "and/or host=\"LOCATOR\"")
            elif atype in OSP_ANNOTATION_TYPES:
                step = read_step_size_hint(doc, ann, self.problems)
                if step is not None:
                    node.step_size = step

    def _rt_int(self, doc: XmlDoc, x: etree._Element, attr: str, lo: int, old: int | None) -> int | None:
        text = x.get(attr)
        if text is None:
            return old
        v = parse_int(text)
        if v is None or v < lo:
            self.problems.add(doc.at(x), f"rt:Component@{attr}", f"'{text}' is not an integer >= {lo}",
                              f"give a whole number of at least {lo}")
            return old
        return v

    def _system_annotation(self, doc: XmlDoc, ann: etree._Element, where_label: str) -> None:
        atype = ann.get("type")
        if atype == RT_ANNOTATION_TYPE:
            for x in self._rt_children(doc, ann, ("Simulation", "IO"), f"in {where_label}"):
                if split_tag(x.tag)[1] == "IO":
                    self._rt_io(doc, x)
                else:
                    self._rt_simulation(doc, x)
        elif atype in OSP_ANNOTATION_TYPES:
            step = read_algorithm(doc, ann, self.problems)
            if step is not None:
                self.base_steps.append((step, doc.at(ann), "OSP annotation"))

    def _rt_io(self, doc: XmlDoc, x: etree._Element) -> None:
        """rt:IO mapping="bench.yaml": the I/O mapping file the bridges run with (data only:
        the orchestrator neither reads nor checks the file; `rtcosim run` hands it to them)."""
        for a in x.attrib:
            if a != "mapping":
                self.problems.add(doc.at(x), f"rt:IO@{a}", "is not a known attribute", "use mapping=\"bench.yaml\"")
        if self.io_mapping is not None:
            self.problems.add(doc.at(x), "rt:IO", "is given twice", "keep one rt:IO on the root system")
            return
        if x.get("mapping") is None:
            self.problems.add(doc.at(x), "rt:IO@mapping", "is missing",
                              "give the mapping file relative to the .ssd, e.g. mapping=\"bench.yaml\"")
            return
        path, _ = self.files.resolve_uri(doc, x.get("mapping"), x, "mapping")
        if path is not None and not os.path.isfile(path):
            self.problems.add(doc.at(x), "rt:IO@mapping", f"'{x.get('mapping')}' is not a file",
                              "give the mapping file's path relative to the .ssd file")
            return
        self.io_mapping = path

    def _rt_simulation(self, doc: XmlDoc, x: etree._Element) -> None:
        for a in x.attrib:
            if a != "baseStep":
                self.problems.add(doc.at(x), f"rt:Simulation@{a}", "is not a known attribute", "use baseStep=\"...\"")
        text = x.get("baseStep")
        if text is None:
            self.problems.add(doc.at(x), "rt:Simulation@baseStep", "is missing", "give the base step in seconds")
            return
        v = parse_double(text)
        if v is None or not math.isfinite(v) or v <= 0:
            self.problems.add(doc.at(x), "rt:Simulation@baseStep", f"'{text}' is not a positive number of seconds",
                              "give the base step in seconds, e.g. 0.001")
            return
        self.base_steps.append((v, doc.at(x), "rt:Simulation"))

    def _read_default_experiment(self, doc: XmlDoc, de: etree._Element | None) -> None:
        if de is None:
            return
        for attr in ("startTime", "stopTime"):
            text = de.get(attr)
            if text is None:
                continue
            v = parse_double(text)
            if v is None or not math.isfinite(v):
                if not doc.checked or v is not None:
                    self.problems.add(doc.at(de), f"ssd:DefaultExperiment@{attr}", f"'{text}' is not a finite number",
                                      "give the time in seconds")
                continue
            if attr == "startTime":
                self.start_time = v
            else:
                self.stop_time = v
        for ann in annotations(de):
            self._system_annotation(doc, ann, "ssd:DefaultExperiment")

    def _base_step(self) -> float | None:
        if not self.base_steps:
            return None
        rt = [b for b in self.base_steps if b[2] == "rt:Simulation"]
        chosen = rt[0] if rt else self.base_steps[0]
        for v, where, origin in self.base_steps:
            if not math.isclose(v, chosen[0], rel_tol=1e-12):
                self.problems.add(where, origin, f"gives the base step {v:g} s but {chosen[2]} at {chosen[1]} "
                                  f"gives {chosen[0]:g} s", "give one base step")
        return chosen[0]

    def _check_flat_names(self, root: Node, comps: list[Node]) -> None:
        seen: dict[str, Node] = {}
        stack = list(root.children.values())
        while stack:
            n = stack.pop(0)
            other = seen.get(n.path)
            if other is not None:
                self.problems.add(n.where, f"ssd:{'Component' if n.kind == 'component' else 'System'} '{n.name}'",
                                  f"its flattened name '{n.path}' is also the name of the element at {other.where}",
                                  "rename one of them (dots in element names clash with nested systems)")
            else:
                seen[n.path] = n
            stack.extend(n.children.values())

    def _rt_children(self, doc: XmlDoc, ann: etree._Element, allowed: tuple[str, ...],
                     place: str) -> list[etree._Element]:
        out = []
        for x in children(ann):
            ns, local = split_tag(x.tag)
            if ns != RT_NS:
                self.problems.add(doc.at(x), label(x.tag), f"is not in the rtcosim namespace {RT_NS}",
                                  f"declare xmlns:rt=\"{RT_NS}\" and write rt:{allowed[0]}")
                continue
            if local not in allowed:
                self.problems.add(doc.at(x), label(x.tag), f"is not allowed {place}",
                                  f"use {' or '.join('rt:' + a for a in allowed)} here")
                continue
            out.append(x)
        return out
