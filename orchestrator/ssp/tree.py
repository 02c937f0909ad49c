"""The working tree of one SSD load: systems and components as read, before flattening.

Mutable, internal to the package; never handed out (the result is the frozen data of
:mod:`.model`). :mod:`.ssd` builds it, :mod:`.flatten` walks its connections,
:mod:`.bindings` resolves parameter names in it. Also the small helpers those three
share: finding a system's annotations and parameter bindings, naming connector keys,
resolving a dotted name below a system.
"""
from __future__ import annotations

from dataclasses import dataclass, field

from lxml import etree

from .model import Connector
from .xmlutil import SSC_NS, SSD_NS, XmlDoc, child, children

__all__ = ["Conn", "Node", "Key", "key_text", "dotted", "annotations", "bindings", "collect_components",
           "resolve_node", "resolve_in_system"]


@dataclass
class Conn:
    """A connector as declared (ssd:Connector)."""

    name: str
    kind: str
    type: str | None
    unit: str | None
    enumeration: str | None
    where: str

    def model(self) -> Connector:
        return Connector(name=self.name, kind=self.kind, type=self.type, unit=self.unit,  # type: ignore[arg-type]
                         where=self.where, enumeration=self.enumeration)


@dataclass
class Node:
    """A system or an FMU component of the tree."""

    kind: str  # 'component' | 'system'
    name: str
    path: str
    doc: XmlDoc
    el: etree._Element
    where: str
    parent: Node | None = None
    connectors: dict[str, Conn] = field(default_factory=dict)
    bindings: list[tuple[etree._Element, XmlDoc, Node | None]] = field(default_factory=list)
    source: str | None = None
    source_display: str = ""
    rate: int | None = None
    worker: int | None = None
    host: str | None = None  # remote worker's zenoh locator (project annotation)
    step_size: float | None = None
    implementation: str | None = None
    solver: str | None = None
    children: dict[str, Node] = field(default_factory=dict)
    connections: list[tuple[etree._Element, XmlDoc]] = field(default_factory=list)
    index: dict[str, Node] | None = None
    failed: set[str] = field(default_factory=set)  # elements already reported as unreadable

    def title(self) -> str:
        if self.kind == "component":
            return f"component '{self.path}'"
        return f"system '{self.path}'" if self.path else f"root system '{self.name}'"


Key = tuple[str, str, str]  # ('c', component path, connector) | ('s', system path, connector)


def key_text(k: Key) -> str:
    return f"{k[1]}.{k[2]}" if k[1] else k[2]


def dotted(parent: str, name: str) -> str:
    return f"{parent}.{name}" if parent else name


def annotations(el: etree._Element | None) -> list[etree._Element]:
    """The ssc:Annotation elements of an element's ssd:Annotations."""
    if el is None:
        return []
    anns = child(el, SSD_NS, "Annotations")
    return children(anns, SSC_NS, "Annotation") if anns is not None else []


def bindings(el: etree._Element) -> list[etree._Element]:
    """The ssd:ParameterBinding elements of an element's ssd:ParameterBindings."""
    pbs = child(el, SSD_NS, "ParameterBindings")
    return children(pbs, SSD_NS, "ParameterBinding") if pbs is not None else []


def collect_components(node: Node, out: list[Node]) -> list[Node]:
    """The FMU components below ``node``, depth first in element order."""
    for c in node.children.values():
        if c.kind == "component":
            out.append(c)
        else:
            collect_components(c, out)
    return out


def _index(sys: Node) -> dict[str, Node]:
    if sys.index is None:
        idx: dict[str, Node] = {}

        def add(n: Node, rel: str) -> None:
            for name, c in n.children.items():
                r = dotted(rel, name)
                idx.setdefault(r, c)
                if c.kind == "system":
                    add(c, r)
        add(sys, "")
        sys.index = idx
    return sys.index


def resolve_node(sys: Node, rel: str) -> Node | None:
    """The element at the dotted path ``rel`` below ``sys``."""
    return _index(sys).get(rel)


def resolve_in_system(sys: Node, name: str) -> tuple[str, Node, str] | None:
    """Resolve a hierarchical parameter name relative to ``sys``: ('comp', component, variable)
    or ('sys', system, connector)."""
    if name in sys.connectors:
        return "sys", sys, name
    idx = _index(sys)
    dots = [i for i, ch in enumerate(name) if ch == "."]
    for i in reversed(dots):
        head, tail = name[:i], name[i + 1:]
        n = idx.get(head)
        if n is None or not tail:
            continue
        if n.kind == "component":
            return "comp", n, tail
        if tail in n.connectors:
            return "sys", n, tail
    return None
