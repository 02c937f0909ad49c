"""Sweeps: runs per minute of a 20 s vehicle scenario, sequential and on Dask; load against
run; fmi2Reset against re-instantiation; the bench API's overhead. All in one run, so
every ratio compares figures taken under the same machine load.

  (1) what a variant costs: loading the system (LoadedSystem.open: the .ssp unpacked, the
      model descriptions read, the FMUs extracted), then per run: the variant's plan,
      instantiation and initialization, the stepping (RunResult.wall_seconds), the rest;
      and a fresh process per variant (`rtcosim run --scenario ... --workers 0 --no-rtdb`):
      what a sweep without reuse would pay
  (2) per FMU of the vehicle: fmi2Reset against fmi2FreeInstance + fmi2Instantiate (each
      followed by nothing else), median of 200
  (3) runs per minute over N variants (a grid of chassis.m_sprung; the full-throttle
      scenario run to 20 s): sequential in this process (Sweep.run(workers=0), the floor),
      and on a LocalCluster of one process per core, warm (the cluster started before the
      clock starts; each worker's first variant pays its load) and cold (the clock includes
      starting the cluster); speed-up = Dask / sequential, sequential and Dask interleaved so
      both see the same load; and from the CPU time of each run (its thread's), the speed-up
      free cores would give: cores x CPU per run sequential / CPU per run on Dask
  (4) the bench API's overhead: Bench.wait_until("vx >= 16.67") in one process (default
      resolution 10 ms, and 100 ms) against the bare engine advanced tick by tick with the
      condition checked at every tick: "wait_until loop against the bare engine", the ratio
      of wall times, and of CPU times (this process, all threads), which a loaded machine
      disturbs less

    python benchmarks/sweep.py [--quick] [--variants N]      (--quick: within 60 s)
"""
from __future__ import annotations

import argparse
import ctypes
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

SSP = str(ROOT / "ssp_configs" / "vehicle.ssp")
SCENARIO_SRC = ROOT / "ssp_configs" / "scenarios" / "full_throttle_acceleration.json"
STOP = 20.0


def _scenario(folder: str) -> str:
    data = json.loads(SCENARIO_SRC.read_text())
    data["stop_time"] = STOP
    data["expect"] = []
    path = os.path.join(folder, "full_throttle_20s.json")
    Path(path).write_text(json.dumps(data))
    return path


def _costs(scenario, repeats):
    from orchestrator.api import LoadedSystem, load_scenario

    sc = load_scenario(scenario)
    base = {**sc.initial_inputs(), **dict(sc.initial)}
    loads, plans, runs, steps = [], [], [], []
    for _ in range(repeats):
        t0 = time.perf_counter()
        with LoadedSystem.open(SSP, stop_time=STOP) as system:
            loads.append(time.perf_counter() - t0)
            plan = system.plan(base)
            profiles = tuple((s.name, tuple(p), tuple(v), h) for s, p, v, h in sc.profiles(plan))
            for m in (1300.0, 1500.0):
                t1 = time.perf_counter()
                system.plan({**base, "chassis.m_sprung": m})
                t2 = time.perf_counter()
                result = system.run({**base, "chassis.m_sprung": m}, profiles=profiles)
                t3 = time.perf_counter()
                plans.append(t2 - t1)
                runs.append(t3 - t2)
                steps.append(result.wall_seconds)
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    procs = []
    for _ in range(2):
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-m", "io_clients.cli", "run", SSP, "--scenario", scenario, "--workers", "0",
                        "--no-rtdb", "--param", "chassis.m_sprung=1400"], check=True, capture_output=True, env=env)
        procs.append(time.perf_counter() - t0)
    med = statistics.median
    return {"load": med(loads), "plan": med(plans), "run": med(runs), "step": med(steps), "process": med(procs)}


def _reset_vs_instantiate(n=200):
    from orchestrator.api import LoadedSystem
    from orchestrator.fmi.slave import open_slave  # noqa: PLC0415 - a benchmark may look inside

    out = {}
    with LoadedSystem.open(SSP) as system:
        for comp in system.system.components:
            slave = open_slave(comp.source, comp.name, description=system.descriptions[comp.name])
            try:
                reset = getattr(slave._lib, "fmi2Reset", None)
                if reset is None:
                    continue
                reset.restype, reset.argtypes = ctypes.c_int, [ctypes.c_void_p]
                slave.setup_experiment(0.0, 1.0)
                slave.enter_initialization_mode()
                slave.exit_initialization()
                r, i = [], []
                for _ in range(n):
                    t0 = time.perf_counter_ns()
                    assert reset(slave._instance) == 0
                    r.append(time.perf_counter_ns() - t0)
                    t0 = time.perf_counter_ns()
                    slave._free()
                    slave._instantiate(False)
                    i.append(time.perf_counter_ns() - t0)
                out[comp.name] = (statistics.median(r) / 1e3, statistics.median(i) / 1e3)
            finally:
                slave.close()
    return out


def _sweep_rates(scenario, n, reps):
    """Sequential and Dask sweeps interleaved (seq, dask, seq, dask, ...) so both see the
    same load; the best of each (the least disturbed) and every pair's ratio."""
    import dask
    from distributed import Client, LocalCluster

    from io_clients.sweep import Sweep, linspace
    from io_clients.sweep.sweep import _LOCAL_CONFIG, WORKER_PRELOAD

    sweep = Sweep(SSP, params={"chassis.m_sprung": linspace(1200, 1800, n)}, scenario=scenario, stop_time=STOP,
                  metrics={"v_end": "final(vx)", "t100": "time_above(vx, 27.78)"})
    cores = len(os.sched_getaffinity(0))
    seq_t, dask_t, seq_cpu, dask_cpu, loads = [], [], [], [], 0
    t0 = time.perf_counter()
    with dask.config.set(_LOCAL_CONFIG):
        with LocalCluster(n_workers=cores, threads_per_worker=1, processes=True, dashboard_address=":0",
                          silence_logs=50, preload=list(WORKER_PRELOAD)) as cluster, Client(cluster) as client:
            t_start = time.perf_counter() - t0
            import psutil  # a dependency of distributed

            me = psutil.Process()
            procs = [me, *me.children(recursive=True)]  # this process (client, scheduler), nannies, workers

            def cpu_total():
                total = 0.0
                for p in procs:
                    try:
                        c = p.cpu_times()
                        total += c.user + c.system
                    except psutil.Error:
                        pass
                return total

            extra = []
            for rep in range(reps):
                seq = sweep.run(workers=0, progress=False)
                seq_t.append(sweep.elapsed)
                seq_cpu.append(float(seq["cpu_seconds"].median()))
                c0 = cpu_total()
                warm = sweep.run(client=client, progress=False)
                dask_t.append(sweep.elapsed)
                dask_cpu.append(float(warm["cpu_seconds"].median()))
                # what Dask costs beyond the runs: all the sweep's processes' CPU minus the runs' own
                extra.append((cpu_total() - c0 - float(warm["cpu_seconds"].sum()) - float(warm["load_seconds"].sum()))
                             / len(warm))
                if rep == 0:
                    first_dask = sweep.elapsed
                    loads = int((warm["load_seconds"] > 0).sum())
                assert (seq["status"] == "ok").all() and (warm["status"] == "ok").all()
                assert list(seq["v_end"]) == list(warm["v_end"])  # the same results wherever a variant ran
    best_seq, best_dask = min(seq_t), min(dask_t)
    cpu_seq, cpu_dask = min(seq_cpu), min(dask_cpu)
    return {"n": n, "cores": cores, "seq": n / best_seq * 60, "warm": n / best_dask * 60,
            "cold": n / (t_start + first_dask) * 60, "cluster_start": t_start, "loads": loads,
            "pairs": [s_ / d_ for s_, d_ in zip(seq_t, dask_t)], "cpu_seq": cpu_seq, "cpu_dask": cpu_dask,
            "overhead_cpu": statistics.median(extra)}


def _bench_overhead(repeats):
    """Wall and CPU time (this process's, all threads: the bench's and its run's) of
    Bench.wait_until against the bare engine stepped tick by tick, medians of ``repeats``;
    the CPU ratio is the one a loaded machine disturbs least."""
    import numpy as np

    from io_clients.bench import Bench
    from orchestrator.api import load_plan, load_scenario
    from orchestrator.engine.simulation import Engine  # noqa: PLC0415 - the bare engine is the floor

    scenario = str(SCENARIO_SRC)
    sc = load_scenario(scenario)
    params = {**sc.initial_inputs(), **dict(sc.initial)}
    wall = {"bench": [], "coarse": [], "bare": []}
    cpu = {"bench": [], "coarse": [], "bare": []}
    hits = []
    for _ in range(repeats):
        for resolution, key in ((0.01, "bench"), (0.1, "coarse")):
            with Bench(SSP, scenario=scenario, workers=0, trace=["vx"], resolution=resolution) as bench:
                t0, c0 = time.perf_counter(), time.process_time()
                hit = bench.wait_until("vx >= 16.67", timeout=15)
                wall[key].append(time.perf_counter() - t0)
                cpu[key].append(time.process_time() - c0)
                hits.append(hit.tick)
        plan = load_plan(SSP, stop_time=15.0, params=params)
        profiles = [(s.name, p, v, h) for s, p, v, h in sc.profiles(plan)]
        vx = plan.signal("vx")
        with Engine(plan, profiles=profiles) as engine:
            engine.initialize()
            t0, c0 = time.perf_counter(), time.process_time()
            found = None
            while found is None and engine.tick < plan.n_end:
                start = engine.tick
                trace = np.empty(10)
                for k in range(10):  # one tick at a time: the value at every tick, as wait_until checks
                    engine.advance(start + k + 1)
                    trace[k] = engine.f64[vx.slot]
                above = np.nonzero(trace >= 16.67)[0]
                if len(above):
                    found = start + int(above[0]) + 1
            wall["bare"].append(time.perf_counter() - t0)
            cpu["bare"].append(time.process_time() - c0)
    assert len(set(hits)) == 1  # the same tick at either resolution: the condition is checked at every tick
    med = statistics.median
    out = {k: med(v) for k, v in wall.items()}
    out.update({f"cpu_{k}": med(v) for k, v in cpu.items()})
    out.update(hit_bench=hits[0], hit_bare=found)
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="fewer variants and repeats (within 60 s)")
    ap.add_argument("--variants", type=int, help="variants of the sweep (default 24, --quick 8)")
    args = ap.parse_args()
    n = args.variants or (8 if args.quick else 24)
    from orchestrator.api import build_tree

    build_tree(str(ROOT))
    load0 = os.getloadavg()
    with tempfile.TemporaryDirectory() as tmp:
        scenario = _scenario(tmp)
        costs = _costs(scenario, 1 if args.quick else 3)
        resets = _reset_vs_instantiate(50 if args.quick else 200)
        rates = _sweep_rates(scenario, n, 1 if args.quick else 3)
        over = _bench_overhead(1 if args.quick else 3)
    load1 = os.getloadavg()

    print(f"machine: {rates['cores']} cores, load average {load0[0]:.1f} at the start, {load1[0]:.1f} at the end "
          "(shared with other work)")
    print("\n(1) a variant of the 20 s full-throttle scenario [s]")
    print(f"  load (LoadedSystem.open, once per worker)     {costs['load']:8.3f}")
    print(f"  plan of one variant                           {costs['plan']:8.3f}")
    print(f"  run of one variant (plan, instantiate, step)  {costs['run']:8.3f}   of which stepping {costs['step']:.3f}")
    print(f"  load + run                                    {costs['load'] + costs['run']:8.3f}   "
          f"run / (load + run) = {costs['run'] / (costs['load'] + costs['run']):.2f}")
    print(f"  a fresh process per variant (rtcosim run)     {costs['process']:8.3f}   "
          f"{costs['process'] / costs['run']:.1f}x a reused run")
    print("\n(2) fmi2Reset against re-instantiation [us, median]")
    print(f"  {'FMU':<12} {'reset':>8} {'free+instantiate':>17}")
    for name, (r, i) in resets.items():
        print(f"  {name:<12} {r:8.2f} {i:17.2f}")
    print(f"\n(3) runs per minute, {rates['n']} variants, best of {len(rates['pairs'])} interleaved pairs")
    print(f"  sequential, one process                       {rates['seq']:8.1f}   (CPU per run {rates['cpu_seq']:.3f} s)")
    print(f"  Dask LocalCluster, {rates['cores']} workers, warm           {rates['warm']:8.1f}   "
          f"speed-up {rates['warm'] / rates['seq']:.2f}x  (CPU per run {rates['cpu_dask']:.3f} s, "
          f"{rates['loads']} loads)")
    print(f"  Dask LocalCluster, cold (+{rates['cluster_start']:.1f} s start)       {rates['cold']:8.1f}   "
          f"speed-up {rates['cold'] / rates['seq']:.2f}x")
    print(f"  speed-up of each pair                         " + ", ".join(f"{p:.2f}x" for p in rates["pairs"]))
    print(f"  Dask's CPU per variant beyond its run (client, scheduler, workers)  {rates['overhead_cpu'] * 1e3:.1f} ms "
          f"({rates['overhead_cpu'] / rates['cpu_dask'] * 100:.1f} % of a run)")
    cap = rates["cores"] * rates["cpu_seq"] / rates["cpu_dask"]
    print(f"  CPU-bound speed-up (cores x CPU per run sequential / on Dask)  {cap:.2f}x: what {rates['cores']} "
          "free cores would give")
    print('\n(4) wait_until loop against the bare engine: wait_until("vx >= 16.67") from t=0 [s]')
    print(f"  Bench.wait_until (workers=0)                  {over['bench']:8.3f}   held at tick {over['hit_bench']}")
    print(f"  Bench.wait_until, resolution=0.1              {over['coarse']:8.3f}")
    print(f"  bare Engine, tick by tick                     {over['bare']:8.3f}   held at tick {over['hit_bare']}")
    print(f"  wait_until loop against the bare engine       {over['bench'] / over['bare']:8.2f}x  "
          f"(resolution 0.1: {over['coarse'] / over['bare']:.2f}x)")
    print(f"  the same in CPU time (all threads)            {over['cpu_bench'] / over['cpu_bare']:8.2f}x  "
          f"(resolution 0.1: {over['cpu_coarse'] / over['cpu_bare']:.2f}x; bare {over['cpu_bare']:.3f} s)")
    print(f"headline: sweep runs per minute ({rates['cores']} cores) = {rates['warm']:.0f} runs/min "
          f"(speed-up {rates['warm'] / rates['seq']:.2f}x over sequential in the same run)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
