"""Export (CSV, ASAM MDF4), plots and comparison of recordings.

CSV is written exactly like ``rtcosim run --out`` (a ``time`` column, one column per
signal, floats in full precision, Booleans as 0/1), so an exported recording and the
run's own CSV are equal byte for byte. MDF4 goes through asammdf and plots through
matplotlib (Agg backend): both are optional (``pip install asammdf`` /
``pip install matplotlib``); without them these functions raise a one-line
RecordingError saying so.

Comparison: per signal the maximum and the RMS of ``b - a`` on the common time base
(the common ticks when both recordings share base step and start time, else ``b``
interpolated at ``a``'s times inside the overlap: linearly for floats, holding the last
value for integers and Booleans), and pass/fail against the band
``|b - a| <= tol + rtol * |a|`` at every point (defaults 0: bit-for-bit equality,
which is what the stepping contract promises for identical runs). Recordings that do
not cover the same ticks (one lacks ticks of the other, or the time ranges differ)
fail on a ``time`` row of their own, saying so.
"""
from __future__ import annotations

import math
import os
from dataclasses import dataclass

import numpy as np

from io_clients.recording.errors import RecordingError
from rtdb.codec import csv_text_cell

__all__ = ["to_csv", "to_mdf", "plot", "compare", "Comparison", "plot_comparison"]


def _output(path: str, suffix: str, *, binary: bool = False):
    """An atomic output (orchestrator.outputs: only over a regular file or nothing, a link
    followed to its regular file, the target kept on any write error)."""
    from orchestrator.api import AtomicOutput, OutputError

    try:
        return AtomicOutput(path, what="output", binary=binary, suffix=suffix)
    except OutputError as exc:
        raise RecordingError(str(exc)) from None


def _commit(out) -> None:
    from orchestrator.api import OutputError

    try:
        out.commit()
    except OutputError as exc:
        raise RecordingError(str(exc)) from None


def _need(module: str, package: str, what: str):
    import importlib

    try:
        return importlib.import_module(module)
    except ImportError:
        raise RecordingError(f"{what} needs the optional package '{package}': pip install {package} "
                             f"(or pip install 'rtcosim[{'mdf' if package == 'asammdf' else 'plot'}]')") from None


def _column_text(sig, v) -> list[str]:
    if sig.cdr == "float64":
        return [repr(x) for x in v.tolist()]
    if sig.cdr == "bool":
        return ["1" if x else "0" for x in v.tolist()]
    if sig.cdr == "string":
        return [csv_text_cell(x) for x in v.tolist()]
    return [str(x) for x in v.tolist()]


def to_csv(rec, path: str, names=None, *, block: int = 4096) -> int:
    """Write the named signals (default: all) as CSV (temp file renamed into place), a block of
    rows at a time; returns the number of rows."""
    names = rec.select(names)
    rec.load(names)
    sigs = [rec.signal(n) for n in names]
    values = [rec.values(n) for n in names]
    t0, h = rec.start_time, rec.base_step
    ticks = rec.ticks.tolist()
    out = _output(path, ".csv.part")
    try:
        out.write(",".join(["time"] + names) + "\n")
        for a in range(0, len(ticks), block):
            times = [repr(float(f"{t0 + n * h:.15g}")) for n in ticks[a:a + block]]
            cols = [_column_text(s, v[a:a + block]) for s, v in zip(sigs, values)]
            out.write("".join(",".join(r) + "\n" for r in zip(times, *cols)))
    except BaseException as exc:
        out.discard()
        if type(exc).__name__ == "OutputError":
            raise RecordingError(str(exc)) from None
        raise
    _commit(out)
    return len(ticks)


def to_mdf(rec, path: str, names=None) -> int:
    """Write the named signals as an ASAM MDF 4.10 file (one channel group, common time base)."""
    asammdf = _need("asammdf", "asammdf", "--mdf (ASAM MDF4 export)")
    names = rec.select(names)
    rec.load(names)
    t = rec.times
    mdf = asammdf.MDF(version="4.10")
    sigs = []
    for n in names:
        s = rec.signal(n)
        v = rec.values(n)
        if v.dtype == np.bool_:
            v = v.astype(np.uint8)
        sigs.append(asammdf.Signal(samples=v, timestamps=t, name=n, unit=s.unit or "",
                                   comment=f"{s.type} {s.causality}" + (f": {s.description}" if s.description else "")))
    meta = rec.metadata
    mdf.append(sigs, comment=f"rtcosim recording of system '{rec.system}' ({meta.get('system_file', '')}), "
                             f"started {meta.get('start_time', '?')}", common_timebase=True)
    out = _output(path, ".part.mf4", binary=True)
    tmp = out.close_temp()
    written = tmp
    try:
        written = str(mdf.save(tmp, overwrite=True) or tmp)
        if os.path.abspath(written) != os.path.abspath(tmp):  # the library chose another name: keep ours
            os.replace(written, tmp)
    except BaseException as exc:
        out.discard()
        if os.path.exists(written) and written != tmp:
            os.unlink(written)
        if isinstance(exc, OSError):
            raise RecordingError(str(out.failed(exc))) from None
        raise
    finally:
        mdf.close()
    _commit(out)
    return len(t)


def _pyplot():
    mpl = _need("matplotlib", "matplotlib", "plotting")
    mpl.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot(rec, names, out: str, *, title: str | None = None) -> int:
    """One panel per unit (shared time axis, unit on the y axis); returns the number of panels."""
    names = rec.select(names)
    if not names:
        raise RecordingError("plot: name at least one signal (globs work: 'chassis.*')")
    plt = _pyplot()
    rec.load(names)
    by_unit: dict[str, list[str]] = {}
    for n in names:
        by_unit.setdefault(rec.signal(n).unit or "", []).append(n)
    t = rec.times
    fig, axes = plt.subplots(len(by_unit), 1, sharex=True, squeeze=False,
                             figsize=(10, 2.6 * len(by_unit) + 0.8))
    for ax, (unit, group) in zip(axes[:, 0], by_unit.items()):
        for n in group:
            v = rec.values(n)
            kind = rec.signal(n).cdr
            ax.plot(t, v.astype(np.float64), label=n, drawstyle="default" if kind == "float64" else "steps-post")
        ax.set_ylabel(f"[{unit}]" if unit else "(no unit)")
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize="small")
    axes[-1, 0].set_xlabel("time [s]")
    fig.suptitle(title or f"{rec.system}: {os.path.basename(rec.path)}")
    fig.tight_layout()
    save_figure(fig, out)
    plt.close(fig)
    return len(by_unit)


def save_figure(fig, out: str) -> None:
    ext = os.path.splitext(out)[1] or ".png"
    target = _output(out, ext, binary=True)
    tmp = target.close_temp()
    try:
        fig.savefig(tmp, dpi=110, format=ext.lstrip(".") or "png")
    except ValueError as exc:
        target.discard()
        raise RecordingError(f"{out}: cannot write a plot in this format ({exc})") from None
    except OSError as exc:
        raise RecordingError(str(target.failed(exc))) from None
    except BaseException:
        target.discard()
        raise
    _commit(target)


# ---- comparison -----------------------------------------------------------------------------------------

@dataclass
class Comparison:
    name: str
    unit: str | None
    points: int
    max_abs: float
    rms: float
    t_worst: float | None
    passed: bool
    note: str = ""


def _aligned(a, b):
    """(times, index into a, index into b or None, how) of the common time base."""
    same = math.isclose(a.base_step, b.base_step, rel_tol=1e-12) and math.isclose(a.start_time, b.start_time,
                                                                               rel_tol=0, abs_tol=1e-12)
    if same:
        common, ia, ib = np.intersect1d(a.ticks, b.ticks, assume_unique=True, return_indices=True)
        return a.timebase.times(common), ia, ib, "common ticks"
    ta, tb = a.times, b.times
    if not len(ta) or not len(tb):
        return np.zeros(0), np.zeros(0, np.int64), None, "no overlap"
    lo, hi = max(ta[0], tb[0]), min(ta[-1], tb[-1])
    ia = np.nonzero((ta >= lo) & (ta <= hi))[0]
    return ta[ia], ia, None, f"{os.path.basename(b.path)} interpolated at {os.path.basename(a.path)}'s times"


def _span(rec) -> str:
    t = rec.times
    return f"{len(t)} ticks, t={t[0]:.9g}..{t[-1]:.9g} s" if len(t) else "no tick"


def _coverage_gap(a, b) -> str:
    """Why the two recordings do not cover the same ticks ('' when they do): on a common
    time base, the ticks only one of them has; else the time ranges."""
    ta, tb = a.times, b.times
    if not len(ta) or not len(tb):
        return "" if len(ta) == len(tb) else f"a has {_span(a)}, b has {_span(b)}"
    same = math.isclose(a.base_step, b.base_step, rel_tol=1e-12) and math.isclose(a.start_time, b.start_time,
                                                                               rel_tol=0, abs_tol=1e-12)
    if same:
        only_a = len(np.setdiff1d(a.ticks, b.ticks, assume_unique=True))
        only_b = len(np.setdiff1d(b.ticks, a.ticks, assume_unique=True))
        if not only_a and not only_b:
            return ""
        return (f"recordings differ in ticks: a has {_span(a)}, b has {_span(b)}; {only_a} ticks of a missing in b, "
                f"{only_b} of b missing in a")
    slack = 0.5 * max(a.base_step, b.base_step)
    if abs(ta[0] - tb[0]) > slack or abs(ta[-1] - tb[-1]) > slack:
        return f"recordings differ in time range: a has {_span(a)}, b has {_span(b)}"
    return ""


def compare(a, b, names=None, *, tol: float = 0.0, rtol: float = 0.0):
    """(list of Comparison, notes). ``names``: globs; default: every signal in both."""
    if tol < 0 or rtol < 0:
        raise RecordingError("compare: --tol and --rtol must not be negative")
    notes = []
    if names:
        wanted = a.select(names, strict=False)
        wanted += [n for n in b.select(names, strict=False) if n not in wanted]
        if not wanted:
            raise RecordingError(f"compare: no signal of either recording matches {', '.join(names)}")
    else:
        in_b = set(b.names)
        wanted = [n for n in a.names if n in in_b]
        only = (len(a.names) - len(wanted), len(set(b.names) - set(a.names)))
        if only != (0, 0):
            notes.append(f"{only[0]} signals only in {a.path}, {only[1]} only in {b.path}: not compared")
        if not wanted:
            raise RecordingError(f"compare: {a.path} and {b.path} have no signal in common")
    times, ia, ib, how = _aligned(a, b)
    notes.append(f"{len(times)} points ({how})")
    common = [n for n in wanted if n in a._by_name and n in b._by_name]
    a.load(common)
    b.load(common)
    tb = b.times
    out = []
    gap = _coverage_gap(a, b)
    if gap:  # one recording lacks ticks of the other: a failure of its own, whatever the values
        out.append(Comparison("time", "s", 0, math.nan, math.nan, None, False, gap))
    for n in wanted:
        sa, sb = a._by_name.get(n), b._by_name.get(n)
        if sa is None or sb is None:
            out.append(Comparison(n, (sa or sb).unit, 0, math.inf, math.inf, None, False,
                                  f"only in {a.path if sa else b.path}"))
            continue
        va = a.values(n)[ia]
        vb_all = b.values(n)
        if ib is not None:
            vb = vb_all[ib]
        elif sb.cdr == "float64":
            vb = np.interp(times, tb, vb_all.astype(np.float64))
        else:
            k = np.clip(np.searchsorted(tb, times + 1e-12, side="right") - 1, 0, len(tb) - 1)
            vb = vb_all[k]
        if not len(va):
            out.append(Comparison(n, sa.unit, 0, math.nan, math.nan, None, False, "no common time"))
            continue
        if sa.cdr == "string" or sb.cdr == "string":  # text: equal or not
            d = np.where(np.asarray(va, dtype=object) == np.asarray(vb, dtype=object), 0.0, math.inf)
            ref = np.zeros(len(d))
        elif sa.cdr != "float64" and sb.cdr != "float64":
            d = (vb.astype(np.int64) - va.astype(np.int64)).astype(np.float64)
            ref = np.abs(va.astype(np.float64))
        else:
            fa, fb = va.astype(np.float64), vb.astype(np.float64)
            with np.errstate(invalid="ignore"):
                d = fb - fa
            both_nan = np.isnan(fa) & np.isnan(fb)
            same_inf = np.isinf(fa) & (fa == fb)
            d[both_nan | same_inf] = 0.0
            d[np.isnan(d)] = math.inf
            ref = np.abs(np.where(np.isfinite(fa), fa, 0.0))
        ad = np.abs(d)
        band = tol + rtol * ref
        ok = bool(np.all(ad <= band))
        j = int(np.argmax(ad))
        with np.errstate(over="ignore", invalid="ignore"):
            rms = float(np.sqrt(np.mean(np.square(d)))) if np.all(np.isfinite(d)) else math.inf
        worst = float(ad[j])
        out.append(Comparison(n, sa.unit, len(d), worst, rms, float(times[j]) if worst > 0 else None, ok))
    return out, notes


def plot_comparison(a, b, results, out: str, *, tol: float = 0.0, rtol: float = 0.0, max_panels: int = 8) -> None:
    plt = _pyplot()
    shown = [r for r in results if not r.passed and r.points] + [r for r in results if r.passed and r.points]
    shown = [r for r in shown if a.signal(r.name).cdr != "string"][:max_panels]  # text is not plotted
    if not shown:
        raise RecordingError(f"{out}: nothing to plot (no signal with common points)")
    times, ia, ib, _ = _aligned(a, b)
    fig, axes = plt.subplots(len(shown), 2, sharex=True, squeeze=False, figsize=(12, 2.4 * len(shown) + 0.8))
    tb = b.times
    for row, r in zip(axes, shown):
        va = a.values(r.name).astype(np.float64)
        vb = b.values(r.name).astype(np.float64)
        row[0].plot(a.times, va, label=os.path.basename(a.path))
        row[0].plot(tb, vb, "--", label=os.path.basename(b.path))
        row[0].set_ylabel(f"{r.name}\n[{r.unit}]" if r.unit else r.name, fontsize="small")
        row[0].legend(loc="best", fontsize="x-small")
        row[0].grid(True, alpha=0.3)
        pa = va[ia]
        pb = vb[ib] if ib is not None else np.interp(times, tb, vb)
        with np.errstate(invalid="ignore"):
            d = pb - pa
        band = tol + rtol * np.abs(pa)
        row[1].plot(times, d, color="C3", label="b - a")
        row[1].fill_between(times, -band, band, color="C2", alpha=0.2, label="tolerance")
        row[1].set_title(f"{'pass' if r.passed else 'FAIL'}: max {r.max_abs:.3g}, rms {r.rms:.3g}", fontsize="small")
        row[1].grid(True, alpha=0.3)
    axes[-1, 0].set_xlabel("time [s]")
    axes[-1, 1].set_xlabel("time [s]")
    fig.suptitle(f"{a.path} vs {b.path}")
    fig.tight_layout()
    save_figure(fig, out)
    plt.close(fig)
