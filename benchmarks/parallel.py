"""Parallel speed-up with heavy FMUs: 1 worker against 2, as fast as possible and in real time.

The heavy FMUs are the MassSpring test FMU (tests/fmus/MassSpring: RK4 in `substeps` internal
steps per communication step, a deterministic cost per step), its cost per sub-step
calibrated first in this run, so each system below has the step costs it names on any
machine. Springs are coupled in a ring (each one's force, scaled by 0.3, drives the next),
so every tick exchanges values between the workers.

  as fast as possible  rings of 8 springs at 50 us and at 200 us per step, 1 and 2 workers,
                       many short interleaved runs; wall time per tick (stepping only) is
                       the best of them (the run least disturbed by the other processes of
                       this machine); the median and the fastest tick are beside it, and the
                       machine's own floor for the same work: the two halves of the ring as
                       two independent runs at the same time (what 2 cores give this minute
                       with no hand-off at all)
  real time (1 ms)     a ring of 8 springs at 130 us per step: 1.04 ms of work per tick, which
                       1 worker cannot do in a 1 ms period and 2 workers can (0.52 ms each)
  rate k               a slow spring at k=10 costing 3 ms per step on a worker of its own,
                       4 springs at 50 us at k=1 on the other, 1 ms base step in real time:
                       the slow step spans its 10 ms period, which only the hand-off of
                       tickloop.c (the coordinator waits only for commits due at a tick)
                       allows; in one worker its 3 ms step makes the ticks behind it late.
                       Also with --balance auto (the previous run's step costs)
  vehicle              ssp_configs/vehicle.ssp (step steer) with a heavier chassis step
                       (chassis.max_substep = 10 us: 100 internal steps per 1 ms), 1 and 2
                       workers, as fast as possible and in real time; its speed-up is
                       bounded by its heaviest FMU (Amdahl: the total work over the larger of
                       the chassis' share and the rest), printed beside it

Real-time runs are measured beside the machine's own floor, the same way as
benchmarks/realtime.py (the empty paced loop of benchmarks/pacer_floor.c beside the run and in
bursts before and after it): misses of the run over the floor's, scaled to the run's ticks.

    python benchmarks/parallel.py [--quick]

Headline (last line): the 2-worker speed-up of the 200 us ring, wall time per tick of 1
worker over 2 (target at least 1.8 on 2 cores).
"""
from __future__ import annotations

import argparse
import os
import statistics
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from benchmarks.realtime import Layout, _merge, _ratio  # noqa: E402 - the floor measured the same way
from benchmarks.realtime import pacer_floor as _pacer_floor  # noqa: E402
from orchestrator.engine import realtime as rt  # noqa: E402
from orchestrator.plan import build_plan  # noqa: E402
from orchestrator.run import RunOptions, run_plan  # noqa: E402
from orchestrator.ssp.model import Component, Connection, ParameterValue, SystemStructure, Transformation  # noqa: E402
from tests.fmus.build import build_test_fmus  # noqa: E402

H = 1e-3
PERIOD_NS = 1_000_000
COUPLING = Transformation("linear", factor=0.3)


def spring(fmu, name: str, substeps: int, *, rate=None, worker=None) -> Component:
    # damped near critically (c = 10 with k = 100, m = 1), so the ring's loop gain stays below 1
    return Component(name, str(fmu), parameters=(ParameterValue("substeps", "Integer", substeps),
                                                 ParameterValue("c", "Real", 10.0)), rate=rate, worker=worker)


def ring(comps, seconds: float) -> SystemStructure:
    n = len(comps)
    cons = tuple(Connection(comps[i].name, "f", comps[(i + 1) % n].name, "u", COUPLING) for i in range(n))
    return SystemStructure(name="par", file="parallel.py", ssp_version="1.0", components=tuple(comps),
                           connections=cons, base_step=H, start_time=0.0, stop_time=seconds)


def calibrate(fmu) -> float:
    """ns per RK4 sub-step of MassSpring on this machine: the fastest of 500 steps of 10,000
    (the step no other process interrupted; a mean would carry this minute's load)."""
    plan = build_plan(ring([spring(fmu, "cal", 10_000)], 0.5))
    res = run_plan(plan, RunOptions(workers=0, rtdb=False))
    return res.stats["cal"]["min"] * 1e3 / 10_000


def run(system: SystemStructure, workers: int, *, realtime=False, balance="rate", tag="", cpus=()) -> dict:
    plan = build_plan(system)
    res = run_plan(plan, RunOptions(workers=workers, realtime=realtime, balance=balance, cpus=tuple(cpus),
                                    name=f"parbench{os.getpid()}{tag}w{workers}{int(realtime)}"))
    layout = next((n for n in res.notes if n.startswith("workers:")), "")
    return {"us_per_tick": res.wall_seconds / res.ticks * 1e6, "tick": res.stats["tick"], "layout": layout,
            "work": sum(res.stats[c.name]["mean"] / c.rate for c in plan.components)}  # us of steps per tick


def _half(system, which, cpu, barrier, queue):
    barrier.wait()
    queue.put((which, run(system, 1, tag=f"half{which}", cpus=(cpu,))["us_per_tick"]))


def independent_halves(halves) -> float:
    """The machine's own 2-core floor for the same work: the two halves of the system as two
    independent 1-worker runs at the same time (no hand-off between them); the slower one's
    wall time per tick."""
    import multiprocessing as mp

    ctx = mp.get_context("fork")
    barrier, queue = ctx.Barrier(2), ctx.Queue()
    cpus = sorted(os.sched_getaffinity(0))  # each half's worker on a core of its own, as the 2 workers are
    procs = [ctx.Process(target=_half, args=(h, i, cpus[i % len(cpus)], barrier, queue)) for i, h in enumerate(halves)]
    for p in procs:
        p.start()
    got = [queue.get(timeout=600) for _ in procs]
    for p in procs:
        p.join()
    return max(t for _, t in got)


def fast_rows(label, system, halves, repeats):
    """Best-of-repeats wall time per tick, the median and the fastest tick, 1 and 2 workers
    and the machine's floor (two independent halves at once), interleaved."""
    got = {1: [], 2: []}
    floor = []
    for _ in range(repeats):
        for w in (1, 2):
            got[w].append(run(system, w))
        floor.append(independent_halves(halves))
    best = {w: min(r["us_per_tick"] for r in got[w]) for w in got}
    med = {w: statistics.median(r["tick"]["median"] for r in got[w]) for w in got}
    fastest = {w: min(r["tick"]["min"] for r in got[w]) for w in got}
    return {"label": label, "best": best, "median_tick": med, "speedup": best[1] / best[2],
            "speedup_median": med[1] / med[2], "speedup_min": fastest[1] / fastest[2],
            "floor_speedup": best[1] / min(floor), "layout": got[2][-1]["layout"]}


def pacer_floor(seconds: float, spin_ns: int):
    """The empty paced loop of benchmarks/realtime.py at 1 ms, in the default layout of one
    worker (the runs here use no placement options)."""
    import os

    layout = Layout("default", 1, sorted(os.sched_getaffinity(0)), False, 0)
    return _pacer_floor(seconds, PERIOD_NS, spin_ns, layout)


def rt_row(label, runner, seconds, burst, spin_ns):
    """``runner()`` (a real-time run) beside the floor, with bursts of the floor before and after."""
    before = pacer_floor(burst, spin_ns)()
    beside = pacer_floor(seconds, spin_ns)
    r = runner()
    beside = beside()
    after = pacer_floor(burst, spin_ns)()
    around = _merge(beside, _merge(before, after))
    r.update(label=label, floor=around, ratio=_ratio(r["tick"], around))
    return r


def vehicle(seconds: float, workers: int, max_substep: float, *, realtime=False) -> dict:
    from orchestrator.engine.scenario import load_scenario
    from orchestrator.run import load_plan

    scenario = load_scenario(str(ROOT / "ssp_configs" / "scenarios" / "step_steer.json"))
    params = {**scenario.initial_inputs(), **dict(scenario.initial), "chassis.max_substep": max_substep}
    plan = load_plan(str(ROOT / "ssp_configs" / "vehicle.ssp"), stop_time=seconds, params=params)
    profiles = tuple((s.name, tuple(p), tuple(v), hold) for s, p, v, hold in scenario.profiles(plan))
    res = run_plan(plan, RunOptions(workers=workers, balance="rate", profiles=profiles, realtime=realtime,
                                    name=f"parveh{os.getpid()}w{workers}{int(realtime)}"))
    costs = {c.name: res.stats[c.name]["mean"] * res.stats[c.name]["count"] for c in plan.components}
    layout = next((n for n in res.notes if n.startswith("workers:")), "")
    return {"us_per_tick": res.wall_seconds / res.ticks * 1e6, "tick": res.stats["tick"], "busy": costs,
            "layout": layout, "work": sum(costs.values()) / res.ticks}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="shorter runs and fewer repeats (within 60 s)")
    args = ap.parse_args()
    q = args.quick
    fmu = build_test_fmus(ROOT / "build" / "test-fmus")["MassSpring"]
    ns_sub = calibrate(fmu)

    def subs(us):
        return max(1, round(us * 1e3 / ns_sub))

    out = []
    # -- as fast as possible
    # many short runs: on a shared machine the best of them is the one least disturbed
    ticks, repeats = (300, 5) if q else (1000, 15)
    fast = []
    for us in (50, 200):
        springs = [spring(fmu, f"s{i}", subs(us)) for i in range(8)]
        halves = [ring(springs[:4], ticks * H), ring(springs[4:], ticks * H)]
        fast.append(fast_rows(f"ring of 8 x {us} us", ring(springs, ticks * H), halves, repeats))
    # -- vehicle, heavier chassis
    from orchestrator.fmubuild import build_tree

    build_tree(ROOT)
    veh = {w: vehicle(1.0 if q else 5.0, w, 1e-5) for w in (1, 2)}
    # -- real time, beside the floor
    seconds, burst = (2.0, 0.5) if q else (20.0, 5.0)
    spin_ns = rt.spin_margin_ns(PERIOD_NS)
    heavy = ring([spring(fmu, f"s{i}", subs(130)) for i in range(8)], seconds)
    rows_rt = [rt_row(f"ring 8 x 130 us, {w} worker{'s' * (w > 1)}", lambda w=w: run(heavy, w, realtime=True),
                      seconds, burst, spin_ns) for w in (1, 2)]

    def rate_k(own: bool):
        comps = [spring(fmu, f"s{i}", subs(50), worker=1 if own else None) for i in range(4)]
        comps.insert(2, spring(fmu, "slow", subs(3000), rate=10, worker=2 if own else None))
        return ring(comps, seconds)
    rows_rt += [rt_row("rate k: slow k=10 3 ms + 4 x 50 us, 1 worker", lambda: run(rate_k(False), 1, realtime=True),
                       seconds, burst, spin_ns),
                rt_row("rate k: slow on its own worker (2)", lambda: run(rate_k(True), 2, realtime=True),
                       seconds, burst, spin_ns),
                rt_row("rate k: 2 workers, --balance auto", lambda: run(rate_k(False), 2, realtime=True,
                                                                      balance="auto", tag="auto"),
                       seconds, burst, spin_ns)]
    rows_rt += [rt_row(f"vehicle, chassis 100 substeps, {w} worker{'s' * (w > 1)}",
                       lambda w=w: vehicle(seconds, w, 1e-5, realtime=True), seconds, burst, spin_ns) for w in (1, 2)]

    out.append(f"MassSpring: {ns_sub:.1f} ns per RK4 sub-step on this machine (calibrated in this run)")
    out.append("")
    out.append(f"{'as fast as possible':<28} {'1 worker':>9} {'2 workers':>9} {'speed-up':>9} {'med 1':>8} "
               f"{'med 2':>8} {'speed-up':>9} {'fastest':>8} {'floor':>6}")
    for r in fast:
        out.append(f"{r['label']:<28} {r['best'][1]:>9.1f} {r['best'][2]:>9.1f} {r['speedup']:>9.2f} "
                   f"{r['median_tick'][1]:>8.1f} {r['median_tick'][2]:>8.1f} {r['speedup_median']:>9.2f} "
                   f"{r['speedup_min']:>8.2f} {r['floor_speedup']:>6.2f}")
    w1, w2 = veh[1], veh[2]
    total = sum(w1["busy"].values())
    heaviest = max(w1["busy"].values())
    bound = total / max(heaviest, total - heaviest)
    out.append(f"{'vehicle, chassis 100 substeps':<28} {w1['us_per_tick']:>9.1f} {w2['us_per_tick']:>9.1f} "
               f"{w1['us_per_tick'] / w2['us_per_tick']:>9.2f} {w1['tick']['median']:>8.1f} {w2['tick']['median']:>8.1f} "
               f"{w1['tick']['median'] / w2['tick']['median']:>9.2f}   (Amdahl bound {bound:.2f}: chassis "
               f"{heaviest / total:.0%} of the work)")
    out.append(f"(us per tick: wall time, best of {repeats} runs; med: median tick turnaround (histogram bins about "
               "3-6 % wide, interpolated); fastest: speed-up of the fastest tick of any run, the tick least disturbed; floor: the "
               "speed-up this machine gave in the same minutes for the same work with no hand-off at all, the two "
               "halves of the ring as two independent 1-worker runs at once)")
    out.append("")
    out.append(f"{'real time, 1 ms base step':<46} {'work':>6} {'ticks':>6} {'median':>8} {'p99':>8} {'p99.9':>8} "
               f"{'misses':>7} {'floor':>6} {'ratio':>7}")
    for r in rows_rt:
        st, fl = r["tick"], r["floor"]
        floor_scaled = fl["misses"] / fl["count"] * st["count"]
        out.append(f"{r['label']:<46} {r['work']:>6.0f} {st['count']:>6} {st['median']:>8.1f} {st['p99']:>8.1f} {st['p99.9']:>8.1f} "
                   f"{st['misses']:>7} {floor_scaled:>6.1f} {r['ratio']:>7.2f}")
        if r["layout"]:
            out.append(f"    {r['layout']}")
    out.append("(work: the run's mean step costs per tick, us, all workers together: above the nominal figures when "
               "other processes slow the FMUs; turnaround in us)")
    out.append(f"(floor: misses of the empty paced loop beside the run and in {burst:.1f} s bursts before and after "
               f"it, scaled to the run's ticks; ratio = run misses / floor misses (a floor of 0 counts as 1); "
               f"spin margin {spin_ns / 1e3:.0f} us)")
    print("\n".join(out))
    print(f"headline: 2-worker speed-up (heavy FMUs) = {fast[1]['speedup']:.2f}")


if __name__ == "__main__":
    main()
