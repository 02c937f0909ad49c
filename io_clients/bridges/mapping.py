"""Mapping files: reading one (``load_mapping``: YAML or JSON into the frozen models of
``config``, every problem of the file at once with file:line) and checking its routes
against a running system's catalog (``resolve``: ``Route`` per mapping, every problem at
once). Call order: load_mapping(path) -> resolve(bench, db.catalog) -> Bridge."""
from __future__ import annotations

from dataclasses import dataclass
from pydantic import ValidationError as PydanticError
from io_clients.bridges.errors import BridgeError, MappingError

from io_clients.bridges import endpoints as E
from io_clients.bridges.config import (Bench, MappingEntry, PSEUDO_SIGNALS, Stale, _compose, _where)


#: deepest nesting of flow brackets ([ {) a mapping file may have; real ones have 3 or 4
MAX_DEPTH = 32


def _flow_depth(text: str) -> int:
    """The deepest nesting of [ and { outside quoted strings (an upper bound is enough: it
    only keeps the YAML reader from recursing into absurd input)."""
    depth = deepest = 0
    quote = None
    for ch in text:
        if quote:
            if ch == quote:
                quote = None
        elif ch in "\"'":
            quote = ch
        elif ch in "[{":
            depth += 1
            deepest = max(deepest, depth)
        elif ch in "]}":
            depth = max(0, depth - 1)
        elif ch == "\n" and depth == 0:
            quote = None
    return deepest


def load_mapping(path: str) -> Bench:
    """Read and check a mapping file; MappingError with every problem at once."""
    try:
        with open(path, encoding="utf-8") as fh:
            text = fh.read()
    except OSError as exc:
        raise BridgeError(f"{path}: cannot read the mapping file ({exc.strerror or exc})") from None
    except UnicodeDecodeError as exc:
        raise MappingError([f"{path}: not UTF-8 text ({exc.reason} at byte {exc.start}); save the mapping file "
                            "as UTF-8"]) from None
    return parse_mapping(text, path)


def parse_mapping(text: str, path: str) -> Bench:
    """``load_mapping`` of a text that is (or will be saved as) the file ``path``: lines
    and relative paths (DBC files) refer to it. The GUI checks an edited mapping so."""
    depth = _flow_depth(text)
    if depth > MAX_DEPTH:
        raise MappingError([f"{path}: brackets nested {depth} deep (at most {MAX_DEPTH}); a mapping file needs "
                            "a few levels: fix the file"])
    try:
        data, lines = _compose(text, path)
    except RecursionError:  # nesting by indentation beyond what the YAML reader can follow
        raise MappingError([f"{path}: nested too deep to read; a mapping file needs a few levels: fix the "
                            "file"]) from None
    if not isinstance(data, dict):
        raise MappingError([f"{path}:1: the mapping file must be a mapping with 'endpoints' and 'mappings'"])
    try:
        bench = Bench.model_validate({**data, "path": path, "lines": lines})
    except PydanticError as exc:
        problems = []
        for err in exc.errors():
            raw_loc = tuple(err["loc"])
            if err["type"] in ("union_tag_invalid", "union_tag_not_found"):
                raw_loc += ("type",)
            loc, text = _where(raw_loc, data)
            line = loc
            while line and line not in lines:
                line = line[:-1]
            msg = err["msg"].removeprefix("Value error, ")
            hint = ""
            if err["type"] == "extra_forbidden":
                hint = "; remove it or check its spelling"
            elif err["type"] == "missing":
                hint = "; add it"
            elif err["type"] in ("union_tag_invalid", "union_tag_not_found"):
                msg = f"type {err.get('input', {}).get('type')!r} is not an endpoint type" if isinstance(
                    err.get("input"), dict) else "an endpoint needs a type"
                hint = "; use udp, can or zenoh"
            problems.append(f"{path}:{lines.get(line, 1)}: {text}: {msg}{hint}")
        raise MappingError(problems) from None
    problems = _check_file(bench)
    if problems:
        raise MappingError(problems)
    return bench


def _check_file(bench: Bench) -> list[str]:
    """What the file alone decides: routes name known endpoints and fields."""
    problems = []
    for name, ep in bench.endpoints.items():
        problems += E.check_endpoint(bench, name, ep)
    for i, m in enumerate(bench.mappings):
        ep = bench.endpoints.get(m.endpoint)
        if ep is None:
            problems.append(f"{bench.line('mappings', i, 'endpoint')}: mappings[{i}]: no endpoint named "
                            f"'{m.endpoint}'; the file has {', '.join(bench.endpoints) or 'none'}")
            continue
        if m.signal in PSEUDO_SIGNALS and m.direction == "in":
            problems.append(f"{bench.line('mappings', i, 'signal')}: mappings[{i}]: '{m.signal}' can only be sent "
                            "(direction: out)")
        if m.rate is not None and m.period is not None:
            problems.append(f"{bench.line('mappings', i, 'period')}: mappings[{i}]: give rate (ticks) or period "
                            "(seconds), not both")
        if m.stale is not None and m.direction == "out":
            problems.append(f"{bench.line('mappings', i, 'stale')}: mappings[{i}]: a stale policy is for inputs "
                            "(direction: in); remove it")
        if m.unit is not None:
            from orchestrator.api import known_unit

            if not known_unit(m.unit):
                problems.append(f"{bench.line('mappings', i, 'unit')}: mappings[{i}]: unit '{m.unit}' is unknown; "
                                "give an SI unit, a common one (km/h, rpm, deg, bar) or a product of them (N*m)")
        if m.stale is not None and m.stale.policy == "default" and m.stale.value is None:
            problems.append(f"{bench.line('mappings', i, 'stale')}: mappings[{i}]: stale policy 'default' needs "
                            "a value; add stale.value")
        problems += E.check_route(bench, i, m, ep)
    return problems


# ---- against a running system ----------------------------------------------------------------------------
@dataclass(frozen=True)
class Route:
    """A checked route of a running system: ``rate`` in ticks; ``sig`` its SignalInfo
    (None for @tick/@time); ``scale``/``offset`` from the endpoint's raw value to the
    signal's value, the unit conversion folded in."""

    index: int
    signal: str
    endpoint: str
    field: str
    direction: str
    rate: int
    scale: float
    offset: float
    stale: Stale | None
    sig: object
    integer: bool

    def to_signal(self, raw):
        """The value to write for an endpoint's raw field value."""
        v = raw * self.scale + self.offset
        if self.integer:
            if self.sig.type == "Boolean":
                return bool(round(v))
            return int(round(v))
        return float(v)

    def to_raw(self, value):
        """The endpoint's raw field value of a signal value."""
        if self.integer and self.scale == 1 and self.offset == 0:
            return int(value)
        return (float(value) - self.offset) / self.scale


def _rate(bench: Bench, i: int, m: MappingEntry, catalog) -> tuple[int | None, str | None]:
    h = catalog.base_step
    if m.period is not None:
        k = round(m.period / h)
        if k < 1 or abs(k * h - m.period) > 1e-9 * max(1.0, m.period):
            return None, (f"{bench.line('mappings', i, 'period')}: mappings[{i}]: period {m.period:g} s is not a "
                          f"whole multiple of the base step {h:g} s; use a multiple or give rate in ticks")
        return k, None
    return m.rate or 1, None


def _unit_conversion(bench: Bench, i: int, m: MappingEntry, sig) -> tuple[float, float] | str:
    """(factor, offset) from the route's unit to its signal's, by the project's units
    machinery; or the problem, one line."""
    from orchestrator.api import UnitError, convert_between

    where = f"{bench.line('mappings', i, 'unit')}: mappings[{i}]"
    if m.unit == (sig.unit or None):
        return 1.0, 0.0
    if not sig.unit:
        return (f"{where}: '{m.signal}' has no unit, so unit '{m.unit}' cannot be converted to it; leave unit out "
                "(scale/offset still apply)")
    try:
        return convert_between(m.unit, sig.unit)
    except UnitError as exc:
        return f"{where}: unit '{m.unit}' does not fit '{m.signal}' [{sig.unit}]: {exc}; give a unit of its dimension"


def resolve(bench: Bench, catalog) -> list[Route]:
    """Check the routes against a running system's catalog; MappingError with every problem."""
    problems, routes = [], []
    for i, m in enumerate(bench.mappings):
        ep = bench.endpoints[m.endpoint]
        sig = None
        where = f"{bench.line('mappings', i, 'signal')}: mappings[{i}]"
        if m.signal not in PSEUDO_SIGNALS:
            if not catalog.has(m.signal):
                close = [s.name for s in catalog.published if s.name.split(".")[-1] == m.signal.split(".")[-1]]
                hint = f" (did you mean {', '.join(close[:3])}?)" if close else "; `rtcosim signals` lists them"
                problems.append(f"{where}: system '{catalog.system}' has no signal '{m.signal}'{hint}")
                continue
            sig = catalog.signal(m.signal)
            if not sig.published:
                problems.append(f"{where}: '{m.signal}' is a {sig.type} signal; it is not in the database")
                continue
            if m.direction == "in":
                why = sig.write_refusal()
                if why:
                    problems.append(f"{where}: an input route cannot set {why}")
        scale, offset = m.scale, m.offset
        if m.unit is not None and sig is not None:
            conv = _unit_conversion(bench, i, m, sig)
            if isinstance(conv, str):
                problems.append(conv)
                continue
            factor, shift = conv  # signal = physical * factor + shift, physical = raw * scale + offset
            scale, offset = scale * factor, offset * factor + shift
        rate, bad = _rate(bench, i, m, catalog)
        if bad:
            problems.append(bad)
            continue
        integer = sig is not None and sig.store != 0
        routes.append(Route(i, m.signal, m.endpoint, E.route_field(bench, m, ep), m.direction, rate, scale,
                            offset, m.stale, sig, integer))
    problems += E.check_rates(bench, routes, catalog)
    if problems:
        raise MappingError(problems)
    return routes
