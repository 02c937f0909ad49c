"""The bundled vehicle in real time, in two layouts, against the machine's own floor.

Runs ssp_configs/vehicle.ssp (built by `rtcosim build`) with the step-steer scenario,
paced to the monotonic clock, in one worker process and in two, each with a recorder
(an observer taking every tick, the lossless history consumer) and a client reading
snapshots at 100 Hz attached, at a 1 ms base step and at 100 us (10 kHz: the chassis at
rate 1, the others at their multiples of it). Turnaround is completion minus release of
each tick. Two layouts:
  default  what `--workers N` gives: worker w pinned to allowed CPU w, normal
           scheduling, the supervisor, the client and this script anywhere;
  bench    `--cpus` (the workers on the last N CPUs) and `--rt-priority 80` (SCHED_FIFO,
           memory locked) when the machine permits it; the supervisor, the client and
           this script on the other CPUs (when there are any).

The floor is what this machine achieves with no work at all: an empty loop with the
same pacing (benchmarks/pacer_floor.c: absolute releases, timer slack 1 ns, the same
spin margin adapted the same way to its own wake-ups), laid out like the run: one thread per worker on that worker's CPU, at the
workers' priority (memory locked with it), a tick done when all of them are. For every
row it runs
  alone      in a burst before the run and one after it, nothing else of ours running;
  beside     while the run ticks, on the same CPUs at the same priority, its releases
             half a period away from the run's (so neither delays the other's release;
             it also shows what the run costs the machine).
The host's noise drifts tenfold within an hour on a shared virtual machine (the floor
alone: 3 misses in 100,000 ticks one hour, 55 the next), and what runs on the other CPU
counts too: a busy CPU 0 doubles the misses of the floor on CPU 1 (benchmarks/RESULTS.md).
So the floor that is measured the same way as the run is the one beside it: the same
seconds, the same CPUs and priority, the same load on the other CPUs. Each row's ratio is
the run's misses in the ticks the floor stood beside it (the run logs each miss as an event
with its tick; the floor starts once the run ticks and stops shortly before its end) over
that floor's misses, scaled to the same ticks (1 miss when the floor had none, so the
ratio stays finite), with its 95 % interval; the ratio to the floor alone (before + after)
is printed beside it, and how many runs of consecutive ticks the misses came in (one host
stall of several periods misses several ticks in a row). A busy-wait row has no floor
beside it (below), so its ratio is the whole run's to the floor alone. The headline is the
worst row's ratio:

    python benchmarks/realtime.py [--quick] [--seconds S] [--only default|bench|busy]

The full run adds the bench layout with --busy-wait (the workers spin through the period,
and so does its floor, alone only: two loops that never sleep cannot share a CPU at one
FIFO priority); with RT throttling on (the kernel's default) both lose 50 ms a second.

The median turnaround is set against the cost of a tick, the same run without pacing
(same CPUs, no priority), in pairs: a short unpaced run, then a short paced one (recorder
and client attached, no floor beside it), several times; each pair's difference of the
medians, and their median. Pairs, because the host's state drifts: the same tick costs
13 us for minutes and then 18 us, so a cost measured once, minutes away, says little;
and without the floor beside, because that loop wakes on the same CPU half a period
away and takes the run's caches (it raises the run's median by several us, which is the
floor's cost, not the run's). The table after the rows splits the pairs' medians into
the FMUs' steps (their median costs from the loop's own per-step clock, the busiest
worker's sum) and the rest (release to first step, transfers, snapshot, history row,
commits, hand-off), real time against as fast as possible.
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from orchestrator.engine import realtime as rt  # noqa: E402
from orchestrator.engine.scenario import load_scenario  # noqa: E402
from orchestrator.fmubuild import build_tree  # noqa: E402
from orchestrator.run import Observer, RunOptions, load_plan, run_plan  # noqa: E402

BENCH_PRIORITY = 80


class CountingRecorder(Observer):
    """Stands in for the recorder: takes every tick's row (losslessly) and counts them."""

    every = 1
    wants_rows = True

    def __init__(self):
        self.rows = 0

    def on_start(self, db):
        pass

    def on_rows(self, ticks, f64, i64):
        self.rows += len(ticks)

    def on_events(self, events):
        pass

    def on_end(self, end, stats):
        pass


def _attach_once_published(name: str, go_on):
    """The run ``name``'s RTDB once it is published (tried every 10 ms while ``go_on()``);
    None when ``go_on()`` turned false first."""
    from rtdb import attach

    while go_on():
        try:
            return attach(name)
        except Exception:  # noqa: BLE001 - not published yet
            time.sleep(0.01)
    return None


def snapshot_client(name: str, stop: threading.Event, rate_hz: float = 100.0) -> dict:
    """A client attached to the run's RTDB reading a consistent snapshot at ``rate_hz``."""
    seen = {"snapshots": 0}

    def body():
        db = _attach_once_published(name, lambda: not stop.is_set())
        if db is None:
            return
        with db:
            nxt = time.monotonic()
            while not stop.is_set():
                try:
                    db.snapshot()
                    seen["snapshots"] += 1
                except Exception:  # noqa: BLE001 - the run ended under us
                    break
                nxt += 1.0 / rate_hz
                time.sleep(max(0.0, nxt - time.monotonic()))
    seen["thread"] = threading.Thread(target=body, daemon=True)
    seen["thread"].start()
    return seen


class Layout:
    """Where the workers run and at which priority, and where everything else of ours runs."""

    def __init__(self, name: str, workers: int, allowed: list[int], bench: bool, priority: int,
                 busy_wait: bool = False):
        self.name, self.workers, self.busy_wait = name, workers, busy_wait
        if bench:
            self.cpus = allowed[-workers:] if len(allowed) >= workers else allowed
            self.priority = priority
            self.others = sorted(set(allowed) - set(self.cpus)) or None  # None: nowhere else to go
        else:
            self.cpus = [allowed[w % len(allowed)] for w in range(workers)]  # what the run pins to anyway
            self.priority = 0
            self.others = None
        self.bench = bench

    def options(self) -> dict:
        if not self.bench:
            return {}
        return {"cpus": tuple(self.cpus), "rt_priority": self.priority, "busy_wait": self.busy_wait}


def run_name(step: float, layout: Layout) -> str:
    return f"rtbench{os.getpid()}w{layout.workers}{layout.name}{round(1 / step)}"


def vehicle_run(seconds: float, step: float, layout: Layout, *, realtime: bool, attached: bool):
    scenario = load_scenario(str(ROOT / "ssp_configs" / "scenarios" / "step_steer.json"))
    params = {**scenario.initial_inputs(), **dict(scenario.initial)}
    plan = load_plan(str(ROOT / "ssp_configs" / "vehicle.ssp"), stop_time=seconds, step=step, params=params)
    name = run_name(step, layout) if realtime else run_name(step, layout) + "fast"
    opts = layout.options() if realtime else {"cpus": tuple(layout.cpus)}
    options = RunOptions(realtime=realtime, workers=layout.workers, name=name,
                         profiles=tuple((s.name, tuple(p), tuple(v), hold) for s, p, v, hold in scenario.profiles(plan)),
                         **opts)
    recorder = CountingRecorder()
    stop = threading.Event()
    client = snapshot_client(name, stop) if attached else None
    try:
        res = run_plan(plan, options, observers=[recorder] if attached else [])
    finally:
        stop.set()
        if client:
            client["thread"].join(2)
    return res, recorder.rows, (client or {}).get("snapshots", 0)


_EXE: list[str] = []


def _pacer_exe() -> str:
    if not _EXE:
        exe = os.path.join(tempfile.gettempdir(), f"rtcosim_pacer_floor{os.getpid()}")
        subprocess.run(["gcc", "-O2", "-pthread", f"-I{ROOT / 'orchestrator' / 'engine'}", "-o", exe,
                        str(ROOT / "benchmarks" / "pacer_floor.c")], check=True)
        _EXE.append(exe)
    return _EXE[0]


def pacer_floor(seconds: float, period_ns: int, spin_ns: int, layout: Layout, first_release_ns: int = 0):
    """Start the empty paced loop for ``seconds``, laid out like ``layout``'s workers
    (from ``first_release_ns`` on CLOCK_MONOTONIC, modulo the period, when given);
    returns a function that waits for it and gives its turnaround distribution (us) and
    misses (None when the layout's CPU or priority could not be had)."""
    ticks = max(1, int(seconds * 1e9 / period_ns))
    proc = subprocess.Popen([_pacer_exe(), str(period_ns), str(ticks), str(spin_ns),
                             ",".join(map(str, layout.cpus)), str(layout.priority), str(first_release_ns)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)

    def result():
        out, err = proc.communicate()
        if proc.returncode != 0:
            return None
        med, p99, p999, mx, misses, margin, episodes, first = out.split()
        return {"count": ticks, "median": float(med), "p99": float(p99), "p99.9": float(p999), "max": float(mx),
                "misses": int(misses), "margin": float(margin), "episodes": int(episodes), "first_ns": int(first)}
    return result


def release_phase_ns(db, period_ns: int, samples: int = 30) -> int:
    """A release time of the run ``db`` is ticking (CLOCK_MONOTONIC ns), within a few us:
    the earliest of its tick completions seen by polling, modulo the period (completion =
    release + turnaround, so the earliest is the closest to a release)."""
    seen, last, ref, best = 0, db.tick, None, None
    deadline = time.monotonic() + 2.0
    while seen < samples and time.monotonic() < deadline:
        tick = db.tick
        if tick == last:
            continue
        t = time.monotonic_ns()
        last = tick
        seen += 1
        if ref is None:
            ref = t
        d = (t - ref) % period_ns
        d = d - period_ns if d > period_ns // 2 else d
        best = d if best is None else min(best, d)
    return (ref or time.monotonic_ns()) + (best or 0)


def floor_beside(name: str, seconds: float, period_ns: int, spin_ns: int, layout: Layout):
    """The floor beside the run ``name``: once it ticks, the empty loop on its CPUs at its
    priority, its releases half a period away from the run's, until shortly before the run
    ends. Returns a function that waits for it and gives its row (None: not measured)."""
    out: dict = {}

    def body():
        give_up = time.monotonic() + 30.0
        db = _attach_once_published(name, lambda: time.monotonic() < give_up)
        if db is None:
            return
        with db:
            while db.tick < 20 and time.monotonic() < give_up:  # ticking, past its start
                time.sleep(0.005)
            first = release_phase_ns(db, period_ns) + period_ns // 2
            tick_at, t_at = int(db.tick), time.monotonic_ns()
            left = seconds - tick_at * period_ns / 1e9 - 0.3  # until shortly before the run's end
        if left > 0.1:
            row = pacer_floor(left, period_ns, spin_ns, layout, first)()
            if row:  # the run's ticks it stood beside: from its first release on, as many as it ran
                row["from_tick"] = tick_at + (row["first_ns"] - t_at) // period_ns
            out["row"] = row
    thread = threading.Thread(target=body, daemon=True)
    thread.start()

    def result():
        thread.join()
        return out.get("row")
    return result


def fifo_permitted(allowed: list[int]) -> bool:
    """Whether SCHED_FIFO at the bench priority (and mlockall) is permitted: the floor tries it."""
    probe = Layout("probe", 1, allowed, True, BENCH_PRIORITY)
    return pacer_floor(0.002, 1_000_000, 10_000, probe)() is not None


def _merge(*rows: dict) -> dict:
    """Floor runs as one row: ticks, misses and episodes added, percentiles the worse."""
    return {"count": sum(r["count"] for r in rows), "misses": sum(r["misses"] for r in rows),
            "episodes": sum(r["episodes"] for r in rows),
            **{k: max(r[k] for r in rows) for k in ("median", "p99", "p99.9", "max")}}


def _ratio_interval(run: dict, floor: dict) -> tuple[float, float]:
    """95 % interval of the ratio of the run's miss rate to the floor's. With equal rates,
    the run's share of all misses is binomial (k = both counts, p = the run's share of the
    ticks); the Clopper-Pearson interval of that share, turned into a rate ratio. A few
    misses on each side give a wide interval: the ratio alone then says little."""
    from scipy.stats import beta

    a, b = run["misses"], floor["misses"]
    ta, tb = run["count"], floor["count"]
    k = a + b
    if k == 0:
        return 0.0, float("inf")
    lo = beta.ppf(0.025, a, k - a + 1) if a > 0 else 0.0
    hi = beta.ppf(0.975, a + 1, k - a) if a < k else 1.0
    to_ratio = lambda p: float("inf") if p >= 1.0 else p / (1.0 - p) * tb / ta  # noqa: E731
    return to_ratio(lo), to_ratio(hi)


def _episodes(ticks: list[int]) -> int:
    """Runs of consecutive ticks among the sorted ``ticks`` (one stall misses several)."""
    return sum(1 for i, t in enumerate(ticks) if i == 0 or t != ticks[i - 1] + 1)


def _run_misses(res, window: tuple[int, int] | None = None) -> list[int]:
    """The ticks the run reached late (its "miss" events; a "misses" count at its tick),
    within ``window`` = [first, end) when given."""
    out = []
    for e in res.events:
        if e.kind in ("miss", "misses") and (window is None or window[0] <= e.tick < window[1]):
            out.extend([e.tick] * (1 if e.kind == "miss" else int(e.value)))
    return sorted(out)


def _ratio(run: dict, floor: dict) -> float:
    """The run's misses over the floor's, the floor scaled to the run's ticks (a floor
    without a miss counts as one, so the ratio stays finite)."""
    return run["misses"] / (max(floor["misses"], 1) / floor["count"] * run["count"])


def _assignment(notes) -> dict:
    """Component -> worker, from the run's note "workers: driver->2, chassis->1, ..."."""
    for note in notes:
        if note.startswith("workers: "):
            pairs = note[len("workers: "):].split(" (balanced")[0].split(", ")
            return {c: int(w.split()[0]) for c, w in (p.split("->") for p in pairs)}
    return {}


def _steps(res) -> float:
    """The FMUs' share of a tick's median turnaround: each component's median step cost
    times the share of ticks it steps at, summed per worker; the busiest worker's (the
    workers step side by side)."""
    stats, where = res.stats, _assignment(res.notes)
    ticks = stats["tick"]["count"]
    per: dict = {}
    for n, s in stats.items():
        if n != "tick" and s.get("count"):
            per[where.get(n, 1)] = per.get(where.get(n, 1), 0.0) + s["median"] * s["count"] / ticks
    return max(per.values()) if per else 0.0


def _in(cpus):
    """Move this process (and the threads and processes it starts) to ``cpus``; returns
    the previous set to restore (None: nothing moved)."""
    if not cpus:
        return None
    mine = os.sched_getaffinity(0)
    os.sched_setaffinity(0, set(cpus))
    return mine


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="5 s per 1 kHz row (2.5 s at 10 kHz) instead of 60 s (30 s)")
    ap.add_argument("--seconds", type=float, metavar="S",
                    help="seconds per 1 kHz row (10 kHz rows half of it), for counts large enough to compare")
    ap.add_argument("--only", choices=("default", "bench", "busy"),
                    help="only the rows of this layout (default, bench, or bench --busy-wait)")
    args = ap.parse_args()
    seconds = args.seconds if args.seconds and args.seconds > 0 else 5.0 if args.quick else 60.0
    burst = 1.0 if args.quick else 10.0
    build_tree(ROOT)
    allowed = sorted(os.sched_getaffinity(0))
    fifo = fifo_permitted(allowed)
    prio = BENCH_PRIORITY if fifo else 0
    rows = []  # (label, stats) or (text, None)
    splits = []
    worst = worst_cost = None
    n_pairs, pair_s = (3, 1.0) if args.quick else (5, 4.0)
    plan_rows = [(1e-3, 1, False, False), (1e-3, 1, True, False), (1e-3, 2, False, False), (1e-3, 2, True, False),
                 (1e-4, 1, False, False), (1e-4, 1, True, False)]
    if not args.quick or args.only == "busy":  # --busy-wait: the tick's cost paced (it needs RT throttling off)
        plan_rows.append((1e-3, 1, True, True))
    if args.only:
        plan_rows = [r for r in plan_rows if {"default": not r[2], "bench": r[2] and not r[3], "busy": r[3]}[args.only]]
    for step, workers, bench, busy in plan_rows:
        if bench and len(allowed) < 2:
            continue
        layout = Layout("busy" if busy else "bench" if bench else "default", workers, allowed, bench, prio, busy)
        period_ns = int(round(step * 1e9))
        # the margin the runs start from (both then adapt it to their wake-ups; --busy-wait: the whole period)
        spin_ns = period_ns if busy else rt.spin_margin_ns(period_ns)
        secs = seconds if step >= 1e-3 else seconds / 2
        restore = _in(layout.others)
        try:
            # the tick's cost beside the paced median, in pairs (see the docstring)
            pairs = [(vehicle_run(pair_s, step, layout, realtime=False, attached=False)[0],
                      vehicle_run(pair_s, step, layout, realtime=True, attached=True)[0]) for _ in range(n_pairs)]
            before = pacer_floor(burst * secs / seconds, period_ns, spin_ns, layout)()
            # two loops that never sleep cannot share a CPU at one FIFO priority (the first
            # holds it): a busy-wait row has its floor alone only
            beside = None if busy else floor_beside(run_name(step, layout), secs, period_ns, spin_ns, layout)
            res, recorded, snaps = vehicle_run(secs, step, layout, realtime=True, attached=True)
            beside = beside() if beside else None
            after = pacer_floor(burst * secs / seconds, period_ns, spin_ns, layout)()
        finally:
            if restore:
                os.sched_setaffinity(0, restore)
        st = res.stats["tick"]
        rate = f"{1 / step / 1e3:g} kHz"
        where = f"CPU {','.join(map(str, layout.cpus))}" + (f" FIFO {layout.priority}" if layout.priority else "")
        label = f"{rate}, {workers}w, {'bench --busy-wait' if busy else layout.name} ({where})"
        rows.append((label, st))
        diffs = sorted(r.stats["tick"]["median"] - f.stats["tick"]["median"] for f, r in pairs)
        cost_diff = diffs[len(diffs) // 2] if len(diffs) % 2 else (diffs[len(diffs) // 2 - 1] + diffs[len(diffs) // 2]) / 2
        cost = sorted(f.stats["tick"]["median"] for f, _r in pairs)[len(pairs) // 2]
        rows.append((f"  paced median - tick cost, {n_pairs} pairs of {pair_s:g} s: "
                     f"{', '.join(f'{d:+.1f}' for d in diffs)} us; median {cost_diff:+.1f} us (tick cost {cost:.1f} us)",
                     None))
        if worst_cost is None or cost_diff > worst_cost[0]:
            worst_cost = (cost_diff, label)
        if not (before and after and (beside or busy)):
            rows.append(("  floor: the layout's CPU or priority could not be had", None))
            continue
        alone = _merge(before, after)
        if beside:
            rows.append(("  floor beside it", beside))
        rows.append(("  floor alone, before + after", alone))
        floor = beside or alone  # measured the same way: at the same time (see the docstring)
        if beside:  # the run's misses in the ticks the floor stood beside it
            window = (beside["from_tick"], beside["from_tick"] + beside["count"])
            late = _run_misses(res, window)
            same = {"misses": len(late), "count": beside["count"]}
        else:
            late = _run_misses(res)
            same = {"misses": len(late), "count": st["count"]}
        ratio = _ratio(same, floor)
        lo, hi = _ratio_interval(same, floor)
        outside = st["misses"] - len(late) if beside else 0
        rows.append((f"  misses {same['misses']} (in {_episodes(late)} runs of consecutive ticks) vs the floor "
                     f"{'beside' if beside else 'alone'} {floor['misses']} (in {floor['episodes']}) in "
                     f"{floor['count']} ticks: ratio {ratio:.2f}, 95 % interval {lo:.2f}-{hi:.2f}"
                     + (f"; {outside} more outside the floor's window (start, end)" if beside else "")
                     + (f"; vs the floor alone {_ratio(st, alone):.2f} ({alone['misses']} in {alone['count']})"
                        if beside else "") + f"; rows {recorded}, snapshots {snaps}", None))
        margins = [r["margin"] for r in (before, beside, after) if r and "margin" in r]
        if not busy and margins:
            rows.append((f"  spin margin at the end (adapted to the wake-ups): run {st.get('spin_margin', 0):.0f} us, "
                         f"floor {'/'.join(f'{m:.0f}' for m in margins)} us (before/beside/after)", None))
        for note in res.notes:
            if "priority" in note or "pin" in note:
                rows.append((f"  note: {note}", None))
        splits.append((label, pairs))
        if worst is None or ratio > worst[0]:
            worst = (ratio, lo, hi, label, same["misses"], floor["misses"])
    print(f"{'run':<40} {'ticks':>7} {'median':>8} {'p99':>8} {'p99.9':>8} {'max':>9} {'misses':>7}   [turnaround us]")
    for label, st in rows:
        if st is None:
            print(label)
            continue
        print(f"{label:<40} {st['count']:>7} {st['median']:>8.1f} {st['p99']:>8.1f} {st['p99.9']:>8.1f} "
              f"{st['max']:>9.1f} {st['misses']:>7}")
    print()
    print(f"{'median turnaround split [us]':<40} {'fast':>7} {'steps':>7} {'rest':>7}   {'real t.':>7} {'steps':>7} "
          f"{'rest':>7}")
    mid = lambda xs: sorted(xs)[len(xs) // 2]  # noqa: E731
    for label, pairs in splits:  # each figure: the median over the pairs
        fs, rs = mid([_steps(f) for f, _ in pairs]), mid([_steps(r) for _, r in pairs])
        fm, rm = mid([f.stats["tick"]["median"] for f, _ in pairs]), mid([r.stats["tick"]["median"] for _, r in pairs])
        print(f"{label:<40} {fm:>7.1f} {fs:>7.1f} {fm - fs:>7.1f}   {rm:>7.1f} {rs:>7.1f} {rm - rs:>7.1f}")
    print(f"(the runs' and the floor's spin margins adapt alike to their measured wake-ups; SCHED_FIFO "
          f"{'permitted' if fifo else 'NOT permitted: the bench rows ran at normal priority'}; medians are "
          "read off 3-6 % wide histogram bins, interpolated)")
    print(f"worst paced median - tick cost: {worst_cost[0]:+.1f} us ({worst_cost[1]}; target within 2 us)")
    ratio, lo, hi, label, a, b = worst
    print(f"worst row: {label}, {a} misses against the floor's {b}: the ratio's 95 % interval is {lo:.2f}-{hi:.2f}"
          + (" (it holds 1: no more misses than the machine's own, within the statistics)" if lo <= 1.0 <= hi else ""))
    print(f"headline: real-time misses vs machine floor = {ratio:.2f} (95 % interval {lo:.2f}-{hi:.2f}, {a} against "
          f"{b} misses)")


if __name__ == "__main__":
    main()
