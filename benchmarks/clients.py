"""Clients that watch a real-time run every tick, against the same run without them.

One vehicle run (ssp_configs/vehicle.ssp, built by `rtcosim build`) goes on in real time at
1 ms in its own process. In the bench layout (the default, `--layout bench`) its one worker
has the last CPU to itself under SCHED_FIFO where permitted and the clients keep off it (as
every rtcosim client does by itself); `--layout default` runs `rtcosim run --realtime` with
no placement options. The run is cut into windows of equal length that take turns:

* "no clients";
* "5 blocking clients": five processes, each attached through rtdb and reading the snapshot
  of every tick, sleeping in the kernel between ticks (``Database.wait_for_tick``: a futex
  on the snapshot's sequence word, woken by the engine after each publication);
* "5 polling clients" (full run only): the same five doing what clients did before, polling
  the sequence word every 0.2 ms (``time.sleep``), for comparison.

The deadline misses of each window come from the run's own counter in the RTDB; in the
default layout, beside each window an empty C loop paced the same way
(benchmarks/pacer_floor.c) gives what this machine itself misses in that window (in the
bench layout the worker's CPU is its own and the windows without clients are the
baseline). The clients report the distinct ticks they saw per second (the slowest client; 1,000
means every tick) and their CPU time (all five together, in % of one CPU).

    python benchmarks/clients.py [--quick] [--layout bench|default]
        (--quick: 2 rounds of 5 s windows, under 60 s)

The last line is ``headline: 5 watching clients add deadline misses = N`` where N is the
run's misses with the blocking clients minus those without, each less its own window's
floor (target 0 beyond the machine's own).
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from benchmarks._systems import LAYOUT_HELP, LAYOUTS, PacerFloor, describe_layout, start_vehicle  # noqa: E402
from orchestrator.fmubuild import build_tree  # noqa: E402

ENV = {**os.environ, "PYTHONPATH": str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", "")}
CLIENTS = 5

CLIENT = r"""
import sys, time, rtdb
name, seconds, mode = sys.argv[1], float(sys.argv[2]), sys.argv[3]
db = rtdb.attach(name)
last = db.snapshot().tick
seen = 0
end = time.monotonic() + seconds
print("ready", flush=True)
while time.monotonic() < end:
    if mode == "block":
        tick = db.wait_for_tick(last, timeout=0.1)
    else:  # the old way: poll
        time.sleep(0.0002)
        tick = int(db.header["snap_tick"])
    if tick > last:
        db.snapshot()
        seen += 1  # a distinct tick observed
        last = tick
print(seen, time.process_time(), flush=True)
"""


def window(db, name: str, seconds: float, mode: str | None, floor: PacerFloor | None) -> dict:
    clients = []
    if mode:
        clients = [subprocess.Popen([sys.executable, "-c", CLIENT, name, str(seconds + 0.5), mode], env=ENV,
                                    stdout=subprocess.PIPE, text=True) for _ in range(CLIENTS)]
        for c in clients:
            c.stdout.readline()  # attached
    floor = floor.start(seconds) if floor else (lambda: 0)
    m0, t0 = int(db.header["deadline_misses"]), int(db.header["ticks_done"])
    time.sleep(seconds)
    out = {"ticks": int(db.header["ticks_done"]) - t0, "misses": int(db.header["deadline_misses"]) - m0}
    out["floor"] = floor()
    seen, cpu = [], []
    for c in clients:
        s, t = c.communicate()[0].split()
        seen.append(int(s))
        cpu.append(float(t))
    out["seen_per_s"] = min(seen) / (seconds + 0.5) if seen else None  # the slowest client
    out["client_cpu_pct"] = sum(cpu) / (seconds + 0.5) * 100 if cpu else 0.0
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="2 rounds of 5 s windows instead of 4 rounds of 15 s")
    ap.add_argument("--layout", choices=LAYOUTS, default="bench", help=LAYOUT_HELP)
    args = ap.parse_args()
    rounds, seconds = (2, 5.0) if args.quick else (4, 15.0)
    build_tree(ROOT)
    name = f"clientsbench{os.getpid()}"
    with PacerFloor(ROOT) as pacer:
        floor = pacer if args.layout == "default" else None
        run, db = start_vehicle(ROOT, name, args.layout, env=ENV)
        try:
            kinds = ["no clients", "5 blocking clients"] + ([] if args.quick else ["5 polling clients"])
            modes = {"no clients": None, "5 blocking clients": "block", "5 polling clients": "poll"}
            results = {k: [] for k in kinds}
            for _ in range(rounds):  # in turn, so drift of the machine's load hits every kind
                for kind in kinds:
                    results[kind].append(window(db, name, seconds, modes[kind], floor))
            db.stop()
        finally:
            if run.poll() is None:
                run.terminate()
            run.wait(timeout=30)
    print(f"vehicle at 1 ms in real time, {describe_layout(args.layout)}; {rounds} rounds of {seconds:g} s windows "
          "per kind, interleaved")
    print(f"{'window':<20} {'ticks':>7} {'misses':>7} {'floor':>6} {'over floor':>10} {'ticks seen/s':>12} "
          f"{'clients CPU':>11}")
    over = {}
    for kind in kinds:
        rs = results[kind]
        ticks, misses, floor = (sum(r[k] for r in rs) for k in ("ticks", "misses", "floor"))
        seen = min(r["seen_per_s"] for r in rs) if rs[0]["seen_per_s"] is not None else None
        cpu = sum(r["client_cpu_pct"] for r in rs) / len(rs)
        over[kind] = misses - floor
        print(f"{kind:<20} {ticks:>7} {misses:>7} {floor:>6} {misses - floor:>10} "
              f"{'-' if seen is None else f'{seen:.0f}':>12} {cpu:>10.1f}%")
    added = max(0, over["5 blocking clients"] - over["no clients"])
    print(f"headline: {CLIENTS} watching clients add deadline misses = {added}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
