"""The bundled vehicle in real time at a 1 ms base step, against the machine's own floor.

Runs ssp_configs/vehicle.ssp (built by `rtcosim build`) with the step-steer scenario,
paced to the monotonic clock, in one worker process and in two, each with a recorder
(an observer taking every tick, the lossless history consumer) and a client reading
snapshots at 100 Hz attached. Turnaround is completion minus release of each tick.

The floor is what this machine achieves with no work at all: an empty loop with the
same pacing (benchmarks/pacer_floor.c: absolute releases, timer slack 1 ns, the same
spin margin), measured the same way for every layout:
  alone      before the run, with nothing else of ours on the machine;
  beside     during the run, as one more process (it shares the cores with the workers,
             so it also shows what the run costs the machine);
  interleaved before and after each run (a short burst each), to catch the drift of
             the host's noise from minute to minute (the counts change tenfold per hour
             on a shared virtual machine).
The headline is the worst layout's misses over the floor's measured around that run
(beside it and the bursts before and after, pooled and scaled to the run's ticks; 1 miss
when the floor had none, so the ratio stays finite); the table also gives the ratios to
the floor beside and alone:

    python benchmarks/realtime.py [--quick]

The same run without pacing gives the cost of a tick (its median turnaround).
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

PERIOD_NS = 1_000_000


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


def snapshot_client(name: str, stop: threading.Event, rate_hz: float = 100.0) -> dict:
    """A client attached to the run's RTDB reading a consistent snapshot at ``rate_hz``."""
    from rtdb import attach

    seen = {"snapshots": 0}

    def body():
        while not stop.is_set():
            try:
                db = attach(name)
                break
            except Exception:  # noqa: BLE001 - not published yet
                time.sleep(0.01)
        else:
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


def vehicle_run(seconds: float, *, realtime: bool, workers: int, attached: bool):
    scenario = load_scenario(str(ROOT / "ssp_configs" / "scenarios" / "step_steer.json"))
    params = {**scenario.initial_inputs(), **dict(scenario.initial)}
    plan = load_plan(str(ROOT / "ssp_configs" / "vehicle.ssp"), stop_time=seconds, params=params)
    name = f"rtbench{os.getpid()}w{workers}{int(realtime)}"
    options = RunOptions(realtime=realtime, workers=workers, name=name,
                         profiles=tuple((s.name, tuple(p), tuple(v), hold) for s, p, v, hold in scenario.profiles(plan)))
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
        subprocess.run(["gcc", "-O2", "-o", exe, str(ROOT / "benchmarks" / "pacer_floor.c")], check=True)
        _EXE.append(exe)
    return _EXE[0]


def pacer_floor(seconds: float, spin_ns: int):
    """Start the empty paced loop for ``seconds``; returns a function that waits for it
    and gives its turnaround distribution (us) and misses."""
    ticks = int(seconds * 1e9 / PERIOD_NS)
    proc = subprocess.Popen([_pacer_exe(), str(PERIOD_NS), str(ticks), str(spin_ns)], stdout=subprocess.PIPE,
                            text=True)

    def result():
        out, _ = proc.communicate()
        med, p99, p999, mx, misses = out.split()
        return {"count": ticks, "median": float(med), "p99": float(p99), "p99.9": float(p999), "max": float(mx),
                "misses": int(misses)}
    return result


def _merge(a: dict, b: dict) -> dict:
    """Two floor bursts as one row: ticks and misses added, percentiles the worse."""
    return {"count": a["count"] + b["count"], "misses": a["misses"] + b["misses"],
            **{k: max(a[k], b[k]) for k in ("median", "p99", "p99.9", "max")}}


def _ratio(run: dict, floor: dict) -> float:
    """The run's misses over the floor's, the floor scaled to the run's ticks (a floor
    without a miss counts as one, so the ratio stays finite)."""
    return run["misses"] / (max(floor["misses"], 1) / floor["count"] * run["count"])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="10 s of real time per layout instead of 60 s")
    args = ap.parse_args()
    seconds = 10.0 if args.quick else 60.0
    burst = 2.0 if args.quick else 10.0
    build_tree(ROOT)
    spin_ns = rt.spin_margin_ns(PERIOD_NS)  # the margin the runs choose, from the measured wake-up latency
    lines = []
    fast, _, _ = vehicle_run(5.0 if args.quick else 10.0, realtime=False, workers=1, attached=False)
    lines.append(("as fast as possible, 1 worker", fast.stats["tick"]))
    alone = pacer_floor(seconds, spin_ns)()
    lines.append(("floor alone", alone))
    worst = None
    for workers in (1, 2):
        before = pacer_floor(burst, spin_ns)()
        beside = pacer_floor(seconds, spin_ns)
        res, rows, snaps = vehicle_run(seconds, realtime=True, workers=workers, attached=True)
        beside = beside()
        after = pacer_floor(burst, spin_ns)()
        st = res.stats["tick"]
        lines += [(f"real time, {workers} worker{'s' if workers > 1 else ''} (+rec, client)", st),
                  ("  floor beside it", beside), ("  floor before + after it", _merge(before, after))]
        around = _merge(beside, _merge(before, after))  # the floor at the time of this run
        ratio = _ratio(st, around)
        lines.append((f"  misses vs floor around it (beside + before + after) {ratio:.2f}, vs beside "
                      f"{_ratio(st, beside):.2f}, vs alone {_ratio(st, alone):.2f}; median - tick cost "
                      f"{st['median'] - fast.stats['tick']['median']:+.1f} us; recorder rows {rows}, "
                      f"client snapshots {snaps}", None))
        worst = ratio if worst is None else max(worst, ratio)
    print(f"{'run':<40} {'ticks':>7} {'median':>8} {'p99':>8} {'p99.9':>8} {'max':>9} {'misses':>7}   [turnaround us]")
    for label, st in lines:
        if st is None:
            print(label)
            continue
        print(f"{label:<40} {st['count']:>7} {st['median']:>8.1f} {st['p99']:>8.1f} {st['p99.9']:>8.1f} "
              f"{st['max']:>9.1f} {st['misses']:>7}")
    print(f"(spin margin {spin_ns / 1e3:.0f} us, chosen from the measured wake-up latency, for the runs and the floor;")
    print(" as fast as possible the turnaround is the tick's cost)")
    print(f"headline: real-time misses vs machine floor = {worst:.2f}")


if __name__ == "__main__":
    main()
