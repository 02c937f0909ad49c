"""Which variants a sweep runs: a full grid, lists of values, or a Latin hypercube.

    --param chassis.m_sprung=1200:1800:7     7 values from 1200 to 1800, ends included
    --param brake.pad_mu_f=0.35,0.4,0.45     these values (text: units and integers pass through)
    --param chassis.vx0=27.78                one value, the same in every variant
    --param chassis.m_sprung=1200:1800       a range, with --lhs N (sampled, not gridded)

``grid(specs)``: the Cartesian product of every ranged or listed parameter in the order
given, the last varying fastest (itertools.product). ``latin_hypercube(specs, n, seed)``:
n variants, each range cut into n strata and each stratum sampled once
(scipy.stats.qmc.LatinHypercube, reproducible by seed), scaled to [lo, hi]. Parsing
raises ConfigError in one line naming the option.
"""
from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

from orchestrator.errors import ConfigError

__all__ = ["ParamSpec", "Span", "from_mapping", "parse_param", "grid", "latin_hypercube", "values", "linspace", "span"]

MAX_VARIANTS = 1_000_000


@dataclass(frozen=True)
class ParamSpec:
    """One swept parameter: ``name`` and either ``values`` (a list or grid) or ``span``
    (lo, hi) for a design of experiments."""

    name: str
    values: tuple = ()
    span: tuple[float, float] | None = None


def values(*items) -> tuple:
    """A list of values, for the Python API: ``{"brake.pad_mu_f": values(0.35, 0.4)}``."""
    return tuple(items)


def linspace(lo: float, hi: float, n: int) -> tuple[float, ...]:
    """``n`` values from ``lo`` to ``hi``, both included (``--param NAME=lo:hi:n``)."""
    n = int(n)
    if n < 1:
        raise ConfigError(f"grid {lo}:{hi}:{n}: give at least one point")
    if n == 1:
        return (float(lo),)
    return tuple(float(lo) + (float(hi) - float(lo)) * k / (n - 1) for k in range(n))


@dataclass(frozen=True)
class Span:
    """A range for a design of experiments: ``span(lo, hi)``."""

    lo: float
    hi: float


def span(lo: float, hi: float) -> Span:
    """A range for a design of experiments (``--param NAME=lo:hi`` with ``--lhs``)."""
    if not float(lo) <= float(hi):
        raise ConfigError(f"span({lo}, {hi}): the range ends below its start; give lo <= hi")
    return Span(float(lo), float(hi))


def _number(text: str, where: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise ConfigError(f"{where}: {text!r} is not a number") from None
    if not math.isfinite(v):
        raise ConfigError(f"{where}: {text!r} is not a finite number")
    return v


def parse_param(text: str) -> ParamSpec:
    """``NAME=lo:hi:n``, ``NAME=lo:hi``, ``NAME=a,b,c`` or ``NAME=value``."""
    name, sep, rhs = text.partition("=")
    name, rhs = name.strip(), rhs.strip()
    where = f"--param {text}"
    if not sep or not name or not rhs:
        raise ConfigError(f"{where}: give NAME=lo:hi:n (a grid), NAME=lo:hi (with --lhs), NAME=a,b,c or NAME=value")
    if ":" in rhs:
        parts = rhs.split(":")
        if len(parts) not in (2, 3):
            raise ConfigError(f"{where}: a range is lo:hi:n (a grid of n values) or lo:hi (with --lhs)")
        lo, hi = (_number(p.strip(), where) for p in parts[:2])
        if hi < lo:
            raise ConfigError(f"{where}: the range ends ({hi:g}) below its start ({lo:g}); give lo:hi with lo <= hi")
        if len(parts) == 2:
            return ParamSpec(name, span=(lo, hi))
        try:
            n = int(parts[2])
        except ValueError:
            raise ConfigError(f"{where}: the number of points {parts[2]!r} is not a whole number") from None
        if n < 1:
            raise ConfigError(f"{where}: give at least 1 point")
        return ParamSpec(name, values=linspace(lo, hi, n))
    items = [p.strip() for p in rhs.split(",")]
    if any(not p for p in items):
        raise ConfigError(f"{where}: an empty value in the list; give NAME=a,b,c")
    return ParamSpec(name, values=tuple(_typed(p) for p in items))


def _typed(text: str):
    """A listed value: a number when it reads as one (so the table's column is numeric), else text."""
    try:
        v = float(text)
    except ValueError:
        return text
    return int(text) if text.lstrip("+-").isdigit() else v


def from_mapping(params: dict) -> list[ParamSpec]:
    """The Python API's ``params``: name -> a tuple/list of values, ``span(lo, hi)`` as a
    ``(lo, hi)`` tuple only with ``lhs`` (see ``Sweep``), or one value."""
    specs = []
    for name, v in params.items():
        if isinstance(v, ParamSpec):
            specs.append(v)
        elif isinstance(v, Span):
            specs.append(ParamSpec(name, span=(v.lo, v.hi)))
        elif isinstance(v, (list, tuple)):
            if not v:
                raise ConfigError(f"params[{name!r}]: an empty list of values")
            specs.append(ParamSpec(name, values=tuple(v)))
        else:
            specs.append(ParamSpec(name, values=(v,)))
    return specs


def _check_names(specs):
    seen = set()
    for s in specs:
        if s.name in seen:
            raise ConfigError(f"--param {s.name}: given twice; give each parameter once")
        seen.add(s.name)


def grid(specs: list[ParamSpec]) -> list[dict]:
    """Every combination, the last parameter varying fastest."""
    _check_names(specs)
    for s in specs:
        if s.span is not None:
            raise ConfigError(f"--param {s.name}={s.span[0]:g}:{s.span[1]:g}: a range without a number of points "
                              "needs --lhs N; for a grid give lo:hi:n")
    count = math.prod(len(s.values) for s in specs)
    if count > MAX_VARIANTS:
        raise ConfigError(f"--param: the grid has {count} variants (more than {MAX_VARIANTS}); use fewer points "
                          "or --lhs N")
    names = [s.name for s in specs]
    return [dict(zip(names, combo)) for combo in itertools.product(*(s.values for s in specs))]


def latin_hypercube(specs: list[ParamSpec], n: int, seed: int | None = None) -> list[dict]:
    """``n`` variants over the ranged parameters; one-valued ones are held; lists are refused."""
    from scipy.stats import qmc

    _check_names(specs)
    if n < 1:
        raise ConfigError(f"--lhs {n}: give the number of variants, 1 or more")
    ranged = [s for s in specs if s.span is not None]
    for s in specs:
        if s.span is None and len(s.values) > 1:
            raise ConfigError(f"--param {s.name}: with --lhs give a range lo:hi (or one value to hold), not a list "
                              "or a grid")
    if not ranged:
        raise ConfigError("--lhs: no parameter has a range; give at least one --param NAME=lo:hi")
    sample = qmc.LatinHypercube(d=len(ranged), seed=seed).random(n)
    import numpy as np

    lows = np.array([s.span[0] for s in ranged])
    highs = np.array([s.span[1] for s in ranged])
    scaled = lows + sample * (highs - lows)  # qmc.scale, but a range lo:lo (held) is allowed too
    fixed = {s.name: s.values[0] for s in specs if s.span is None}
    out = []
    for row in scaled:
        variant = {}
        for s in specs:
            variant[s.name] = fixed[s.name] if s.span is None else float(row[ranged.index(s)])
        out.append(variant)
    return out
