"""Traces: every tick of chosen signals, and assertions over a time window.

The bench feeds a :class:`TraceStore` with every published tick (from the run's history
ring: as a run observer when the bench started the system, by polling the ring when it
attached). ``bench.trace(name, start, end)`` cuts a :class:`Trace` out of it:

    tr = bench.trace("vx", 0.5, 6.0)            # times [s] and values in the signal's unit
    tr.assert_within("-1 km/h", "101 km/h")     # every sample in the band
    tr.assert_monotonic("decreasing", tol="0.01 m/s")
    tr.assert_settles(0.0, tol="0.05 m/s", within=5.0)   # in band from start+5 s to the end
    tr.assert_overshoot_below("5 %", target=0.4)
    tr.assert_max(below="101 km/h"); tr.assert_min(above=0.0)
    tr.assert_that(lambda t, v: v >= 0, "never negative")
    tr.assert_stat("max_abs", max=0.01)         # a scenario file's stats (``expect``)

Limits may be numbers in the signal's unit or text with a unit (``"5 km/h"``).
A failed assertion raises :class:`CheckFailed` (an AssertionError) whose one-line
message names the signal, the window, the worst sample (time and value) and the PNG it
wrote (the trace, the window, the limits, the worst sample marked):

    vx: not within [0, 27.8] m/s over 0.5..6 s: worst sample 27.81 m/s at t=0.5 s; plot: /tmp/.../vx-within-1.png
"""
from __future__ import annotations

import math
import os
import re
import threading

import numpy as np

from io_clients.bench.errors import BenchError, CheckFailed
from io_clients.bench.units import convert, parse_quantity

__all__ = ["TraceStore", "Trace"]

_TIME_EPS = 1e-9


class TraceStore:
    """Rows of the chosen signals, appended block by block (thread-safe). Held in arrays
    that grow by doubling, so appending a block and cutting a column out are each
    proportional to their own rows, never to the history (a ``wait_until`` reads every
    chunk of rows as it comes)."""

    def __init__(self, catalog, names):
        self.catalog = catalog
        self.signals = [catalog.signal(n) for n in names]
        self._f = [s for s in self.signals if s.store == 0]
        self._i = [s for s in self.signals if s.store == 1]
        self._col = {s.name: (0, k) for k, s in enumerate(self._f)}
        self._col.update({s.name: (1, k) for k, s in enumerate(self._i)})
        self._fslots = np.array([s.slot for s in self._f], dtype=np.intp)
        self._islots = np.array([s.slot for s in self._i], dtype=np.intp)
        self._lock = threading.Lock()
        self._ticks = np.zeros(0, np.int64)
        self._fv = np.zeros((0, len(self._f)))
        self._iv = np.zeros((0, len(self._i)), np.int64)
        self.last_tick = -1
        self.first_tick: int | None = None
        self.rows = 0

    def has(self, name: str) -> bool:
        return name in self._col

    def add(self, ticks, f64, i64) -> None:
        if not len(ticks):
            return
        n = len(ticks)
        with self._lock:
            need = self.rows + n
            if need > len(self._ticks):  # grow by doubling: readers keep the arrays they were given
                cap = max(1024, 2 * len(self._ticks), need)
                grown = (np.empty(cap, np.int64), np.empty((cap, len(self._f))), np.empty((cap, len(self._i)), np.int64))
                for old, new in zip((self._ticks, self._fv, self._iv), grown):
                    new[:self.rows] = old[:self.rows]
                self._ticks, self._fv, self._iv = grown
            lo = self.rows
            self._ticks[lo:need] = ticks
            self._fv[lo:need] = f64[:, self._fslots]
            self._iv[lo:need] = i64[:, self._islots]
            if self.first_tick is None:
                self.first_tick = int(self._ticks[0])
            self.rows = need
            self.last_tick = int(self._ticks[need - 1])

    def _arrays(self):
        with self._lock:
            n = self.rows
            return self._ticks[:n], self._fv[:n], self._iv[:n]

    def span(self, first_tick: int, last_tick: int):
        """(ticks, lo, hi): the rows from ``first_tick`` to ``last_tick`` (ticks copied) and
        their index range, for :meth:`values` (the rows below ``hi`` never change)."""
        ticks, _f, _i = self._arrays()
        lo = int(np.searchsorted(ticks, first_tick, side="left"))
        hi = int(np.searchsorted(ticks, last_tick, side="right"))
        return ticks[lo:hi].copy(), lo, hi

    def values(self, name: str, lo: int, hi: int):
        """One signal's values (floats, copied) of the rows ``lo:hi`` from :meth:`span`."""
        store, k = self._col[name]
        _t, f, i = self._arrays()
        return (f if store == 0 else i)[lo:hi, k].astype(float)

    def column(self, name: str, first_tick: int | None = None, last_tick: int | None = None):
        """(ticks, values as float) of one signal from ``first_tick`` to ``last_tick``
        (copies: later rows never change them)."""
        store, k = self._col[name]
        ticks, f, i = self._arrays()
        lo = 0 if first_tick is None else int(np.searchsorted(ticks, first_tick, side="left"))
        hi = len(ticks) if last_tick is None else int(np.searchsorted(ticks, last_tick, side="right"))
        col = (f if store == 0 else i)[lo:hi, k]
        return ticks[lo:hi].copy(), col.astype(float)


class Trace:
    """One signal over a time window: ``t`` (s, exact tick times), ``v`` (floats in the
    signal's unit; Booleans 0/1), ``ticks``; assertions raise CheckFailed."""

    def __init__(self, name: str, unit: str | None, ticks, t, v, *, window, plot_dir=None, counter=None):
        self.name, self.unit = name, unit
        self.ticks, self.t, self.v = ticks, t, v
        self.window = window
        self._plot_dir = plot_dir
        self._counter = counter if counter is not None else [0]

    def __len__(self):
        return len(self.t)

    def __repr__(self):
        return f"Trace({self.name!r}, {len(self)} samples over {self._where()})"

    # ------------------------------------------------------------------ values
    def _q(self, value, *, delta: bool = False) -> float:
        """A limit in the signal's unit: a number as is, text with a unit converted
        (``delta``: a difference, so no temperature offset)."""
        if value is None:
            return None
        if isinstance(value, str):
            number, unit = parse_quantity(value)
            if unit is None:
                return number
            where = f"{self.name}: limit '{value}'"
            if delta:
                return convert(number, unit, self.unit, where=where) - convert(0.0, unit, self.unit, where=where)
            return convert(number, unit, self.unit, where=where)
        return float(value)

    def between(self, start: float | None = None, end: float | None = None) -> "Trace":
        lo = -math.inf if start is None else start - _TIME_EPS
        hi = math.inf if end is None else end + _TIME_EPS
        keep = (self.t >= lo) & (self.t <= hi)
        return Trace(self.name, self.unit, self.ticks[keep], self.t[keep], self.v[keep],
                     window=(self.t[keep][0] if keep.any() else start, self.t[keep][-1] if keep.any() else end),
                     plot_dir=self._plot_dir, counter=self._counter)

    def at(self, time: float) -> float:
        self._need()
        return float(self.v[int(np.argmin(np.abs(self.t - time)))])

    def max(self) -> float:
        self._need()
        return float(self.v.max())

    def min(self) -> float:
        self._need()
        return float(self.v.min())

    def mean(self) -> float:
        self._need()
        return float(self.v.mean())

    def final(self) -> float:
        self._need()
        return float(self.v[-1])

    def first_time(self, predicate) -> float | None:
        """First time at which ``predicate(v)`` (vectorised over the values) holds."""
        hit = np.flatnonzero(np.asarray(predicate(self.v), dtype=bool))
        return float(self.t[hit[0]]) if len(hit) else None

    # ------------------------------------------------------------------ assertions
    def assert_within(self, lo, hi) -> "Trace":
        """Every sample in [lo, hi]."""
        lo, hi = self._q(lo), self._q(hi)
        self._need()
        lo_ = -math.inf if lo is None else lo
        hi_ = math.inf if hi is None else hi
        excess = np.maximum(lo_ - self.v, self.v - hi_)
        k = int(np.argmax(excess))
        if excess[k] > 0:
            self._fail(f"not within [{_g(lo)}, {_g(hi)}] {self._u()}", k, "within", lines=(lo, hi))
        return self

    def assert_max(self, *, below=None, above=None) -> "Trace":
        """The largest sample is below ``below`` (<=) and/or above ``above`` (>=)."""
        below, above = self._q(below), self._q(above)
        self._need()
        k = int(np.argmax(self.v))
        if below is not None and self.v[k] > below:
            self._fail(f"maximum above {_g(below)} {self._u()}", k, "max", lines=(below,))
        if above is not None and self.v[k] < above:
            self._fail(f"maximum {_g(self.v[k])} below {_g(above)} {self._u()}", k, "max", lines=(above,))
        return self

    def assert_min(self, *, above=None, below=None) -> "Trace":
        """The smallest sample is above ``above`` (>=) and/or below ``below`` (<=)."""
        above, below = self._q(above), self._q(below)
        self._need()
        k = int(np.argmin(self.v))
        if above is not None and self.v[k] < above:
            self._fail(f"minimum below {_g(above)} {self._u()}", k, "min", lines=(above,))
        if below is not None and self.v[k] > below:
            self._fail(f"minimum {_g(self.v[k])} above {_g(below)} {self._u()}", k, "min", lines=(below,))
        return self

    def assert_settles(self, target, tol, within: float) -> "Trace":
        """From ``within`` seconds after the window's start to its end, every sample is in
        target +- tol (it has settled and stays settled)."""
        target, tol = self._q(target), self._q(tol, delta=True)
        self._need()
        t_settle = self.t[0] + within
        after = self.t >= t_settle - _TIME_EPS
        if not after.any():
            raise CheckFailed(f"{self.name}: the window {self._where()} ends before the settling time "
                              f"{_g(t_settle)} s; wait longer or widen the window", signal=self.name,
                              window=self.window)
        err = np.where(after, np.abs(self.v - target), -np.inf)
        k = int(np.argmax(err))
        if err[k] > tol:
            last_out = np.flatnonzero(np.abs(self.v - target) > tol)
            settled = self.t[last_out[-1]] if len(last_out) else self.t[0]
            self._fail(f"not settled to {_g(target)} +- {_g(tol)} {self._u()} within {_g(within)} s (last outside "
                       f"the band at t={_g(settled)} s)", k, "settles", lines=(target - tol, target + tol),
                       vline=t_settle)
        return self

    def assert_overshoot_below(self, limit, *, target=None) -> "Trace":
        """Overshoot past ``target`` (default: the window's last value), as a fraction
        of the step from the window's first value to the target (``"10 %"`` or 0.1), or
        as an absolute amount with a unit of the signal (``"0.5 m/s"``)."""
        target = self.final() if target is None else self._q(target)
        self._need()
        v0 = float(self.v[0])
        step = target - v0
        if step == 0:
            raise CheckFailed(f"{self.name}: no step over {self._where()} (first value = target = {_g(target)}); "
                              "give target=", signal=self.name, window=self.window)
        past = (self.v - target) * math.copysign(1.0, step)
        k = int(np.argmax(past))
        if isinstance(limit, str) and parse_quantity(limit)[1] not in (None, "%"):
            relative = False  # an amount in a unit of the signal
            value, lim = past[k], self._q(limit, delta=True)
            shown = f"{_g(value)} {self._u()} (limit {_g(lim)} {self._u()})"
        else:  # a fraction of the step: 0.1 or "10 %"
            relative = True
            number, unit = parse_quantity(limit) if isinstance(limit, str) else (float(limit), None)
            lim = number / 100 if unit == "%" else number
            value = past[k] / abs(step)
            shown = f"{value * 100:.3g} % of the {_g(abs(step))} {self._u()} step (limit {lim * 100:.3g} %)"
        if value >= lim:
            edge = target + math.copysign(lim * (abs(step) if relative else 1.0), step)
            self._fail(f"overshoot past {_g(target)} {self._u()} is {shown}", k, "overshoot", lines=(target, edge))
        return self

    def assert_monotonic(self, direction: str = "increasing", *, tol=0.0, strict: bool = False) -> "Trace":
        """Never goes the wrong way by more than ``tol`` from one sample to the next
        (``strict``: must move the right way at every sample)."""
        if direction not in ("increasing", "decreasing"):
            raise BenchError(f"{self.name}: assert_monotonic direction is 'increasing' or 'decreasing', "
                             f"not {direction!r}")
        tol = self._q(tol, delta=True)
        self._need()
        if len(self.v) < 2:
            return self
        d = np.diff(self.v) * (1.0 if direction == "increasing" else -1.0)
        bad = -d if not strict else np.where(d <= 0, -d + 1e-300, -np.inf)
        k = int(np.argmax(bad))
        if bad[k] > tol or (strict and d[k] <= 0):
            self._fail(f"not {'strictly ' if strict else ''}{direction} (changes by {_g(self.v[k + 1] - self.v[k])} "
                       f"{self._u()} from t={_g(self.t[k])} s; tolerance {_g(tol)})", k + 1, "monotonic")
        return self

    def assert_that(self, predicate, what: str = "predicate") -> "Trace":
        """``predicate(t, v)`` holds for every sample: called with the numpy arrays (must
        return an array of bools) or, when that fails, sample by sample with floats."""
        self._need()
        try:
            ok = np.asarray(predicate(self.t, self.v), dtype=bool)
            if ok.shape != self.v.shape:
                raise ValueError
        except Exception:  # noqa: BLE001 - a scalar predicate: evaluate per sample
            ok = np.array([bool(predicate(float(t), float(v))) for t, v in zip(self.t, self.v)])
        bad = np.flatnonzero(~ok)
        if len(bad):
            self._fail(f"{what} does not hold ({len(bad)} of {len(ok)} samples; first)", int(bad[0]), "predicate")
        return self

    def assert_stat(self, stat: str, *, min=None, max=None, note: str = "", **options) -> float:
        """A scenario file's check (``expect`` entry: ssp_configs/scenarios/README.md):
        ``stat`` at/change/max/min/mean/max_abs/time_above/time_below with ``t``,
        ``from``/``to`` (pass ``from_``), ``threshold``; passes when min <= value <= max.
        Evaluated by the scenario code itself (orchestrator.api.evaluate_expectation)."""
        from orchestrator.api import Expectation, evaluate_expectation, expectation_passes

        opts = {("from" if k == "from_" else k): self._q(v) if k in ("threshold",) else float(v)
                for k, v in options.items() if v is not None}
        lo, hi = self._q(min), self._q(max)
        exp = Expectation(self.name, stat, tuple(opts.items()), lo, hi, note)
        self._need()
        value = evaluate_expectation(exp, self.t, self.v)
        if not expectation_passes(exp, value):
            k = self._stat_sample(stat, opts)
            args = ", ".join(f"{key}={_g(v)}" for key, v in opts.items())
            bounds = f"[{'' if lo is None else _g(lo)} .. {'' if hi is None else _g(hi)}]"
            self._fail(f"{stat}({args}) = {_g(value)} {self._u()} not in {bounds}" + (f" ({note})" if note else ""),
                       k, stat, lines=tuple(x for x in (lo, hi) if x is not None and stat not in
                                            ("change", "time_above", "time_below")))
        return value

    # ------------------------------------------------------------------ failure reports
    def _stat_sample(self, stat, opts) -> int:
        t, v = self.t, self.v
        lo, hi = opts.get("from", -math.inf), opts.get("to", math.inf)
        inw = (t >= lo - _TIME_EPS) & (t <= hi + _TIME_EPS)
        idx = np.flatnonzero(inw) if inw.any() else np.arange(len(t))
        if stat == "at":
            return int(np.argmin(np.abs(t - opts["t"])))
        if stat == "change":
            return int(np.argmin(np.abs(t - opts["to"])))
        if stat in ("time_above", "time_below"):
            return int(np.argmax(v) if stat == "time_above" else np.argmin(v))
        sub = v[idx]
        pick = {"max": np.argmax, "min": np.argmin, "max_abs": lambda a: np.argmax(np.abs(a))}.get(stat)
        return int(idx[pick(sub)]) if pick else int(idx[len(idx) // 2])

    def _need(self):
        if not len(self.t):
            raise CheckFailed(f"{self.name}: no sample in the window {self._where()}; the bench did not run there "
                              "(wait first) or the window is outside the run", signal=self.name, window=self.window)

    def _u(self) -> str:
        return self.unit or ""

    def _where(self) -> str:
        a, b = self.window
        return f"{_g(a)}..{_g(b)} s"

    def _fail(self, what: str, k: int, kind: str, *, lines=(), vline=None):
        worst = (float(self.t[k]), float(self.v[k]))
        plot = self._plot(kind, worst, lines, vline, what)  # a path, or why not in brackets
        raise CheckFailed(f"{self.name}: {what} over {self._where()}: worst sample {_g(worst[1])} {self._u()} at "
                          f"t={_g(worst[0])} s; plot: {plot}".replace("  ", " "), signal=self.name, window=self.window,
                          worst=worst, plot=None if plot.startswith("(") else plot)

    def _plot(self, kind, worst, lines, vline, what) -> str:
        """Write the PNG of a failed check; returns its path (or why not, in brackets)."""
        try:
            import matplotlib

            matplotlib.use("Agg", force=False)
            import matplotlib.pyplot as plt
        except ImportError:
            return "(not written: matplotlib is not installed; pip install 'rtcosim[plot]')"
        folder = self._plot_dir() if callable(self._plot_dir) else (self._plot_dir or os.getcwd())
        os.makedirs(folder, exist_ok=True)
        self._counter[0] += 1
        safe = re.sub(r"[^A-Za-z0-9_.-]+", "_", self.name)
        path = os.path.join(folder, f"{safe}-{kind}-{self._counter[0]}.png")
        fig, ax = plt.subplots(figsize=(8, 4.5), dpi=100)
        try:
            ax.plot(self.t, self.v, lw=1.2, label=self.name)
            for y in lines:
                if y is not None and math.isfinite(y):
                    ax.axhline(y, color="tab:red", ls="--", lw=0.9)
            if vline is not None:
                ax.axvline(vline, color="tab:gray", ls=":", lw=0.9)
            a, b = self.window
            if a is not None and b is not None:
                ax.axvspan(a, b, color="tab:orange", alpha=0.08, label="window")
            ax.plot([worst[0]], [worst[1]], "o", color="tab:red", ms=7, label=f"worst: {worst[1]:.6g} at {worst[0]:.6g} s")
            ax.set_xlabel("time [s]")
            ax.set_ylabel(f"{self.name} [{self.unit}]" if self.unit else self.name)
            ax.set_title(what, fontsize=9)
            ax.grid(True, alpha=0.3)
            ax.legend(fontsize=8, loc="best")
            fig.tight_layout()
            from io_clients.recording.export import save_figure

            save_figure(fig, str(path))  # atomically, only over a regular file or nothing (orchestrator.outputs)
        finally:
            plt.close(fig)
        return path


def _g(x) -> str:
    if x is None:
        return ""
    return f"{float(x):.6g}"
