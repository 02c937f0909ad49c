"""Metric expressions: a small language over a run's signal traces, never Python's eval.

    final(chassis.vx)                 the value at the last tick
    max(vx * 3.6)                     arithmetic on traces is element-wise
    at(distance, 6.0) - at(distance, 0.5)
    integral(abs(yaw_rate), 1, 5)     window [from, to] in seconds (optional)
    time_above(vx, 27.78)             first time at which vx >= 27.78 (inf: never)
    max("a.b[1]")                     a signal whose name is not a dotted identifier

Grammar (parsed by Python's ``ast`` in eval mode; every other node is refused):
numbers; signal names (dotted identifiers, or a string inside a function call); the
trace ``time``; ``+ - * / **`` and unary ``-``/``+``; the functions below. Reductions
take a trace and return a number: ``max min mean final initial rms integral`` (each with
an optional window ``(trace, from, to)``), ``at(trace, t)`` (the sample nearest t, as a
scenario's ``at``), ``time_above(trace, threshold)`` and ``time_below``. ``abs`` and
``sqrt`` work on numbers and traces. A metric must be a number: a bare trace is refused
("reduce it with final(...) or max(...)").

``parse_metric(name, text)`` checks all of this at load time and raises ConfigError in
one line; ``Metric.signals`` lists the signals it reads (checked against the system by
the caller); ``Metric.evaluate(times, columns)`` computes it (float; nan when a window
holds no sample).
"""
from __future__ import annotations

import ast
import math
from dataclasses import dataclass

import numpy as np

from orchestrator.errors import ConfigError

__all__ = ["Metric", "parse_metric", "parse_metric_option", "REDUCTIONS"]

REDUCTIONS = ("max", "min", "mean", "final", "initial", "rms", "integral", "at", "time_above", "time_below")
_WINDOWED = ("max", "min", "mean", "final", "initial", "rms", "integral")
_ELEMENTWISE = {"abs": np.abs, "sqrt": np.sqrt}
_BINARY = {ast.Add: np.add, ast.Sub: np.subtract, ast.Mult: np.multiply, ast.Div: np.true_divide,
           ast.Pow: np.power}
_TRACE, _NUMBER = "trace", "number"


@dataclass(frozen=True)
class Metric:
    """A parsed metric: ``name``, its ``text``, the ``signals`` it reads (in order)."""

    name: str
    text: str
    signals: tuple[str, ...]
    _tree: object

    def evaluate(self, times: np.ndarray, columns: dict[str, np.ndarray]) -> float:
        with np.errstate(all="ignore"):
            return float(_eval(self._tree, np.asarray(times, dtype=float), columns))


def parse_metric_option(text: str) -> Metric:
    """``NAME=EXPR`` as given to ``--metric``."""
    name, sep, expr = text.partition("=")
    name = name.strip()
    if not sep or not name.isidentifier():
        raise ConfigError(f"--metric {text}: give NAME=EXPRESSION, e.g. v_end=final(chassis.vx) (NAME a plain "
                          "identifier)")
    return parse_metric(name, expr)


def parse_metric(name: str, text: str) -> Metric:
    """Parse and type-check ``text``; ConfigError (one line) naming the metric on any problem."""
    where = f"metric {name}={text.strip()}"
    try:
        tree = ast.parse(text.strip(), mode="eval").body
    except SyntaxError as exc:
        raise ConfigError(f"{where}: not an expression ({exc.msg}); e.g. max(chassis.vx)") from None
    signals: list[str] = []
    node, kind = _compile(tree, where, signals, in_call=False)
    if kind != _NUMBER:
        raise ConfigError(f"{where}: this is a trace, a metric is a number; reduce it with final(...), max(...), "
                          f"mean(...) or another of {', '.join(REDUCTIONS)}")
    return Metric(name, text.strip(), tuple(dict.fromkeys(signals)), node)


def _dotted(node) -> str | None:
    if isinstance(node, ast.Name):
        return node.id
    if isinstance(node, ast.Attribute):
        head = _dotted(node.value)
        return None if head is None else f"{head}.{node.attr}"
    return None


def _compile(node, where, signals, *, in_call):
    """(compiled node, kind). Compiled nodes are tuples: ('num', v), ('sig', name), ('time',),
    ('bin', op, a, b), ('neg', a), ('elem', fn, a), ('red', fn, trace, args)."""
    if isinstance(node, ast.Constant):
        if isinstance(node.value, bool) or not isinstance(node.value, (int, float, str)):
            raise ConfigError(f"{where}: {node.value!r} is not allowed; use numbers and signal names")
        if isinstance(node.value, str):
            if not in_call:
                raise ConfigError(f"{where}: a quoted signal name goes inside a function, e.g. max(\"{node.value}\")")
            signals.append(node.value)
            return ("sig", node.value), _TRACE
        return ("num", float(node.value)), _NUMBER
    name = _dotted(node)
    if name is not None:
        if name == "time":
            return ("time",), _TRACE
        signals.append(name)
        return ("sig", name), _TRACE
    if isinstance(node, ast.BinOp) and type(node.op) in _BINARY:
        a, ka = _compile(node.left, where, signals, in_call=in_call)
        b, kb = _compile(node.right, where, signals, in_call=in_call)
        return ("bin", _BINARY[type(node.op)], a, b), (_TRACE if _TRACE in (ka, kb) else _NUMBER)
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
        a, ka = _compile(node.operand, where, signals, in_call=in_call)
        return (("neg", a) if isinstance(node.op, ast.USub) else a), ka
    if isinstance(node, ast.Call):
        fn = _dotted(node.func) if isinstance(node.func, ast.Name) else None
        if node.keywords:
            raise ConfigError(f"{where}: {fn or 'a function'}() takes positional arguments only")
        if fn in _ELEMENTWISE:
            if len(node.args) != 1:
                raise ConfigError(f"{where}: {fn}() takes one argument")
            a, ka = _compile(node.args[0], where, signals, in_call=True)
            return ("elem", _ELEMENTWISE[fn], a), ka
        if fn in REDUCTIONS:
            return _compile_reduction(fn, node.args, where, signals)
        allowed = ", ".join(REDUCTIONS + tuple(_ELEMENTWISE))
        raise ConfigError(f"{where}: unknown function {fn or ast.unparse(node.func)!r}; use one of {allowed}")
    raise ConfigError(f"{where}: {ast.unparse(node)!r} is not allowed; use numbers, signal names, + - * / ** and "
                      f"the functions {', '.join(REDUCTIONS)}")


def _compile_reduction(fn, args, where, signals):
    if not args:
        raise ConfigError(f"{where}: {fn}() needs a signal, e.g. {fn}(chassis.vx)")
    trace, kind = _compile(args[0], where, signals, in_call=True)
    if kind != _TRACE:
        raise ConfigError(f"{where}: the first argument of {fn}() must be a signal or an expression of signals")
    rest = []
    for a in args[1:]:
        c, k = _compile(a, where, [], in_call=False)
        if k != _NUMBER or not _constant(c):
            raise ConfigError(f"{where}: {fn}(): {ast.unparse(a)!r} must be a number")
        rest.append(_eval(c, None, {}))
    if fn in _WINDOWED:
        if len(rest) not in (0, 2):
            raise ConfigError(f"{where}: {fn}() takes a trace, or a trace and a window (from, to) in seconds")
        if rest and not rest[0] <= rest[1]:
            raise ConfigError(f"{where}: {fn}(): the window ends ({rest[1]:g} s) before it starts ({rest[0]:g} s)")
    elif len(rest) != 1:
        what = "a time t in seconds" if fn == "at" else "a threshold"
        raise ConfigError(f"{where}: {fn}() takes a trace and {what}")
    return ("red", fn, trace, tuple(rest)), _NUMBER


def _constant(c) -> bool:
    if c[0] == "num":
        return True
    if c[0] in ("sig", "time", "red"):
        return False
    return all(_constant(x) for x in c[1:] if isinstance(x, tuple))


def _eval(c, times, columns):
    op = c[0]
    if op == "num":
        return c[1]
    if op == "sig":
        return columns[c[1]]
    if op == "time":
        return times
    if op == "bin":
        return c[1](_eval(c[2], times, columns), _eval(c[3], times, columns))
    if op == "neg":
        return -_eval(c[1], times, columns)
    if op == "elem":
        return c[1](_eval(c[2], times, columns))
    fn, args = c[1], c[3]
    y = np.broadcast_to(np.asarray(_eval(c[2], times, columns), dtype=float), times.shape)
    t = times
    if fn in _WINDOWED and args:
        keep = (t >= args[0] - 1e-9) & (t <= args[1] + 1e-9)
        t, y = t[keep], y[keep]
    if len(y) == 0:
        return math.nan
    if fn == "max":
        return y.max()
    if fn == "min":
        return y.min()
    if fn == "mean":
        return y.mean()
    if fn == "final":
        return y[-1]
    if fn == "initial":
        return y[0]
    if fn == "rms":
        return math.sqrt(float(np.mean(y * y)))
    if fn == "integral":
        return float(np.sum((y[1:] + y[:-1]) * np.diff(t)) / 2.0) if len(y) > 1 else 0.0
    if fn == "at":
        return y[int(np.argmin(np.abs(t - args[0])))]
    hit = np.nonzero(y >= args[0] if fn == "time_above" else y <= args[0])[0]
    return float(t[hit[0]]) if len(hit) else math.inf
