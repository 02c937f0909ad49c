"""Physical units for every layer: one representation, one conversion, one error.

* :class:`Unit` is a unit: its SI base-unit exponents (kg, m, s, A, K, mol, cd, rad)
  and the affine map ``si = value * factor + offset``, as SSP's ssc:BaseUnit and FMI's
  BaseUnit define them. Plain frozen data.
* :func:`conversion` gives the (factor, offset) between two units of the same
  dimension; :class:`UnitError` (a ConfigError) is raised for anything unit-related
  that cannot be done: different dimensions, an unknown unit.
* :data:`BUILTIN` holds the unit names vehicle models and data files use (SI and
  common non-SI ones); a system's own definitions (SSP ssd:Units, FMI
  UnitDefinitions) take precedence over it, the callers decide in which order.
* :func:`parse_unit` reads a unit name as a product of known units ('kN/mm',
  'N*s/m', 'N/(m*s)', 'kg.m2', 'm/s^2'); :func:`unit_terms` is its grammar alone, for
  callers that track something else along the terms (DataAccess's quantities).

Users: the SSP reader (:mod:`orchestrator.ssp.definitions` builds Units from
ssc:Unit), the FMI layer (UnitDefinitions), the plan (connection and parameter
conversion), DataAccess (SI values of data files) and the parameter binding.

Layering: this module sits low; it imports only :mod:`orchestrator.errors` and the
standard library.
"""
from __future__ import annotations

import math
import re
from collections.abc import Callable, Iterable
from dataclasses import dataclass

from orchestrator.errors import ConfigError

__all__ = ["BASE_UNITS", "Unit", "UnitError", "BUILTIN", "conversion", "same_dimension", "compose", "unit_terms",
           "parse_unit", "convert_between", "known_unit"]

#: The SI base units (and the radian) a unit's exponents refer to, in this order.
BASE_UNITS = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")
Dim = tuple[int, int, int, int, int, int, int, int]
_NONE: Dim = (0, 0, 0, 0, 0, 0, 0, 0)


class UnitError(ConfigError):
    """A unit is unknown, or a value cannot be converted between two units (different dimensions)."""


@dataclass(frozen=True)
class Unit:
    """A unit: SI base-unit exponents ``dim`` (in :data:`BASE_UNITS` order) and
    si = value * factor + offset."""

    name: str
    dim: Dim = _NONE
    factor: float = 1.0
    offset: float = 0.0

    @classmethod
    def of(cls, name: str, factor: float = 1.0, offset: float = 0.0, **exponents: int) -> Unit:
        """``Unit.of('kN/mm', 1e6, kg=1, s=-2)``."""
        bad = set(exponents) - set(BASE_UNITS)
        if bad:
            raise TypeError(f"unknown base unit(s) {sorted(bad)}; use {', '.join(BASE_UNITS)}")
        return cls(name, tuple(int(exponents.get(b, 0)) for b in BASE_UNITS), factor, offset)  # type: ignore[arg-type]

    def exponent(self, base: str) -> int:
        return self.dim[BASE_UNITS.index(base)]

    def dimension_text(self) -> str:
        """'m*s^-1', 'kg*m^2*s^-2', '1' (dimensionless)."""
        parts = [b if e == 1 else f"{b}^{e}" for b, e in zip(BASE_UNITS, self.dim) if e]
        return "*".join(parts) if parts else "1"


def same_dimension(a: Unit, b: Unit) -> bool:
    return a.dim == b.dim


def conversion(src: Unit, dst: Unit) -> tuple[float, float]:
    """(factor, offset) with value_dst = value_src * factor + offset.

    Raises UnitError when the dimensions differ."""
    if src.dim != dst.dim:
        raise UnitError(f"unit {src.name!r} cannot be converted to {dst.name!r} (different dimensions: "
                        f"{src.dimension_text()} and {dst.dimension_text()})")
    return src.factor / dst.factor, (src.offset - dst.offset) / dst.factor


def compose(terms: Iterable[tuple[Unit, int]], name: str) -> Unit | None:
    """The product of units raised to integer powers (None if one of them has an offset)."""
    dim = list(_NONE)
    factor = 1.0
    for u, e in terms:
        if u.offset != 0.0:
            return None
        for i, d in enumerate(u.dim):
            dim[i] += d * e
        factor *= u.factor ** e
    return Unit(name, tuple(dim), factor, 0.0)  # type: ignore[arg-type]


def _u(name, kg=0, m=0, s=0, A=0, K=0, mol=0, cd=0, rad=0, factor=1.0, offset=0.0) -> Unit:
    return Unit(name, (kg, m, s, A, K, mol, cd, rad), factor, offset)


_LBF = 4.4482216152605
_PSI = 6894.757293168361
BUILTIN: dict[str, Unit] = {u.name: u for u in [
    _u("1"), _u("-"), _u(""), _u("%", factor=0.01),
    _u("kg", kg=1), _u("g", kg=1, factor=1e-3), _u("t", kg=1, factor=1e3),
    _u("m", m=1), _u("mm", m=1, factor=1e-3), _u("cm", m=1, factor=1e-2), _u("km", m=1, factor=1e3),
    _u("s", s=1), _u("ms", s=1, factor=1e-3), _u("us", s=1, factor=1e-6), _u("min", s=1, factor=60.0),
    _u("h", s=1, factor=3600.0),
    _u("A", A=1), _u("V", kg=1, m=2, s=-3, A=-1), _u("Ohm", kg=1, m=2, s=-3, A=-2),
    _u("K", K=1), _u("degC", K=1, offset=273.15), _u("degF", K=1, factor=5 / 9, offset=273.15 - 32 * 5 / 9),
    _u("rad", rad=1), _u("deg", rad=1, factor=math.pi / 180), _u("rev", rad=1, factor=2 * math.pi),
    _u("rad/s", rad=1, s=-1), _u("deg/s", rad=1, s=-1, factor=math.pi / 180),
    _u("rpm", rad=1, s=-1, factor=2 * math.pi / 60), _u("1/min", rad=1, s=-1, factor=2 * math.pi / 60),
    _u("rad/s2", rad=1, s=-2),
    _u("m/s", m=1, s=-1), _u("km/h", m=1, s=-1, factor=1 / 3.6), _u("mph", m=1, s=-1, factor=0.44704),
    _u("m/s2", m=1, s=-2), _u("g_n", m=1, s=-2, factor=9.80665),
    _u("N", kg=1, m=1, s=-2), _u("kN", kg=1, m=1, s=-2, factor=1e3),
    _u("N.m", kg=1, m=2, s=-2), _u("Nm", kg=1, m=2, s=-2), _u("N*m", kg=1, m=2, s=-2),
    _u("J", kg=1, m=2, s=-2), _u("kJ", kg=1, m=2, s=-2, factor=1e3),
    _u("W", kg=1, m=2, s=-3), _u("kW", kg=1, m=2, s=-3, factor=1e3),
    _u("Pa", kg=1, m=-1, s=-2), _u("kPa", kg=1, m=-1, s=-2, factor=1e3), _u("MPa", kg=1, m=-1, s=-2, factor=1e6),
    _u("bar", kg=1, m=-1, s=-2, factor=1e5),
    _u("N/m", kg=1, s=-2), _u("N/mm", kg=1, s=-2, factor=1e3), _u("N.s/m", kg=1, s=-1),
    _u("kg.m2", kg=1, m=2), _u("kg/s", kg=1, s=-1), _u("g/s", kg=1, s=-1, factor=1e-3),
    _u("m2", m=2), _u("m3", m=3), _u("l", m=3, factor=1e-3), _u("cm3", m=3, factor=1e-6),
    _u("1/s", s=-1), _u("Hz", s=-1),
    # SI units as DataAccess (TeimOrbit/JSON files) spells them, and their Modelica spellings
    _u("N*s/m", kg=1, s=-1), _u("kg*m^2", kg=1, m=2), _u("m/s^2", m=1, s=-2),
    _u("rad/s^2", rad=1, s=-2), _u("m^2", m=2), _u("m^3", m=3), _u("kg/m^3", kg=1, m=-3), _u("kg/m3", kg=1, m=-3),
    _u("N*m/rad", kg=1, m=2, s=-2, rad=-1), _u("N.m/rad", kg=1, m=2, s=-2, rad=-1),
    _u("N*m*s/rad", kg=1, m=2, s=-1, rad=-1), _u("N.m.s/rad", kg=1, m=2, s=-1, rad=-1),
    _u("N/rad", kg=1, m=1, s=-2, rad=-1), _u("N*s^2/m", kg=1), _u("kN/mm", kg=1, s=-2, factor=1e6),
    # units data files (Adams/TeimOrbit [UNITS]) name
    _u("um", m=1, factor=1e-6), _u("mile", m=1, factor=1609.344), _u("ft", m=1, factor=0.3048),
    _u("in", m=1, factor=0.0254),
    _u("lbm", kg=1, factor=0.45359237), _u("klbm", kg=1, factor=453.59237), _u("slug", kg=1, factor=14.593902937206364),
    _u("ozm", kg=1, factor=0.028349523125),
    _u("mN", kg=1, m=1, s=-2, factor=1e-3), _u("lbf", kg=1, m=1, s=-2, factor=_LBF),
    _u("kip", kg=1, m=1, s=-2, factor=1e3 * _LBF), _u("dyn", kg=1, m=1, s=-2, factor=1e-5),
    _u("kgf", kg=1, m=1, s=-2, factor=9.80665), _u("ozf", kg=1, m=1, s=-2, factor=0.27801385095378125),
    _u("mbar", kg=1, m=-1, s=-2, factor=1e2), _u("psi", kg=1, m=-1, s=-2, factor=_PSI),
    _u("kpsi", kg=1, m=-1, s=-2, factor=1e3 * _PSI), _u("atm", kg=1, m=-1, s=-2, factor=101325.0),
]}


# -- unit expressions ------------------------------------------------------------------------------
# expr     := factor (('*' | '.' | '/') factor)*      left to right; '/' divides by the next factor
# factor   := ( '(' expr ')' | atom ) exponent?
# atom     := a known unit name without '*', '.', '/', '^', '(' or ')'; '1' is dimensionless
# exponent := ('^' | '**') integer | trailing digits ('m2', 's-1')
_TOKEN = re.compile(r"\s*(\(|\)|\*\*|\*|\.|/|\^|[^\s()*./^]+)")
_ATOM_EXP = re.compile(r"(.*?[^\d\-+])([-+]?\d+)")
_OPS = (")", "*", "**", ".", "/", "^")


def _tokens(text: str) -> list[str] | None:
    out, pos = [], 0
    text = text.strip()
    while pos < len(text):
        m = _TOKEN.match(text, pos)
        if m is None:
            return None
        out.append(m.group(1))
        pos = m.end()
    return out


def unit_terms(text: str, known: Callable[[str], bool]) -> list[tuple[str, int]] | None:
    """A unit expression as (atom, exponent) terms, in order: 'N/(m*s)' -> [('N', 1), ('m', -1),
    ('s', -1)]; '1' gives no term. ``known`` says whether an atom is a unit name (else trailing
    digits are read as its exponent: 'm2'). None when the text does not parse or an atom is unknown."""
    toks = _tokens(text)
    if not toks:
        return None
    pos = 0

    def power(terms: list[tuple[str, int]]) -> list[tuple[str, int]] | None:
        nonlocal pos
        if pos < len(toks) and toks[pos] in ("^", "**"):
            if pos + 1 >= len(toks):
                return None
            try:
                e = int(toks[pos + 1])
            except ValueError:
                return None
            pos += 2
            return [(a, x * e) for a, x in terms]
        return terms

    def factor() -> list[tuple[str, int]] | None:
        nonlocal pos
        if pos >= len(toks):
            return None
        t = toks[pos]
        if t == "(":
            pos += 1
            inner = expr()
            if inner is None or pos >= len(toks) or toks[pos] != ")":
                return None
            pos += 1
            return power(inner)
        if t in _OPS:
            return None
        pos += 1
        if t == "1":
            base: list[tuple[str, int]] = []
        elif known(t):
            base = [(t, 1)]
        else:
            m = _ATOM_EXP.fullmatch(t)
            if m is None or not known(m.group(1)):
                return None
            base = [(m.group(1), int(m.group(2)))]
        return power(base)

    def expr() -> list[tuple[str, int]] | None:
        nonlocal pos
        acc = factor()
        if acc is None:
            return None
        while pos < len(toks) and toks[pos] in ("*", ".", "/"):
            op = toks[pos]
            pos += 1
            nxt = factor()
            if nxt is None:
                return None
            sign = -1 if op == "/" else 1
            acc = acc + [(a, sign * e) for a, e in nxt]
        return acc

    got = expr()
    if got is None or pos != len(toks):
        return None
    return got


def parse_unit(name: str | None, lookup: Callable[[str], Unit | None]) -> Unit | None:
    """The unit a name means: ``lookup`` (the system's, the FMU's, then the built-in unit
    definitions, as the plan does) for the whole name first; failing that the name read as a
    product of known units (:func:`unit_terms`). A unit with an offset (degC, degF) can only
    stand alone. None when a part is unknown or the text does not parse."""
    if name is None:
        return None
    whole = lookup(name)
    if whole is not None:
        return whole
    terms = unit_terms(name, lambda a: lookup(a) is not None)
    if terms is None:
        return None
    units = [(lookup(a), e) for a, e in terms]
    return compose(units, name)  # type: ignore[arg-type]


def convert_between(src: str, dst: str, units: Iterable[Unit] = ()) -> tuple[float, float]:
    """(factor, offset) with value_dst = value_src * factor + offset, for two unit *names*
    (``'km/h'`` -> ``'m/s'``), looked up in ``units`` (a system's own definitions) and then
    :data:`BUILTIN`, products of known units allowed (:func:`parse_unit`). UnitError (one
    sentence) for an unknown unit or different dimensions."""
    own = {u.name: u for u in units}

    def lookup(name: str) -> Unit | None:
        return own.get(name) or BUILTIN.get(name)

    found = []
    for name in (src, dst):
        u = parse_unit(name, lookup)
        if u is None:
            raise UnitError(f"unit {name!r} is unknown (known: SI units, their prefixes and products such as "
                            "'km/h', 'N*m', 'm/s^2')")
        found.append(u)
    return conversion(found[0], found[1])


def known_unit(name: str, units: Iterable[Unit] = ()) -> bool:
    """Whether :func:`convert_between` knows the unit ``name``."""
    own = {u.name: u for u in units}
    return parse_unit(name, lambda n: own.get(n) or BUILTIN.get(n)) is not None
