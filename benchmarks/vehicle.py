"""The example vehicle (ssp_configs/vehicle.ssp): cost of each FMU's doStep and the real-time
factor of the whole vehicle.

  (1) each FMU alone: one doStep at its own step size (rate * 1 ms) with representative
      inputs, driven directly through its FMI 2.0 C API with ctypes (preallocated buffers,
      so the figure includes one ctypes call, ~1.5 us in BASELINES.md); median over
      repeated blocks of steps
  (2) the same FMUs inside rtcosim: the per-FMU statistics of a run
      (RunResult.stats[name]["median"], the compiled tick loop's own timing of each doStep,
      a histogram bin's upper edge)
  (3) the whole vehicle: simulated time / wall time of run_plan, in a single process
      (RunOptions(workers=0, rtdb=False)) and with 1 worker process (the CLI's default),
      median over repeated runs of a closed-loop manoeuvre (the double lane change on a road
      height profile: all seven FMUs active, the ESC at rate 10); "stepping" is RunResult.wall_seconds, "end to end" adds loading,
      instantiation and (with a worker) the process start; then every scenario once

The target for (3) in a single process is at least 20x real time.

    python benchmarks/vehicle.py [--quick]      (--quick: within 60 s)
"""
from __future__ import annotations

import argparse
import ctypes
import os
import statistics
import sys
import tempfile
import time
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from orchestrator.engine.scenario import load_scenario  # noqa: E402
from orchestrator.fmi.description import read_description  # noqa: E402
from orchestrator.fmubuild import build_tree  # noqa: E402
from orchestrator.run import RunOptions, load_plan, run_plan  # noqa: E402

SSP = ROOT / "ssp_configs" / "vehicle.ssp"
SCENARIOS = ROOT / "ssp_configs" / "scenarios"
H = 0.001
WHEELS = ("fl", "fr", "rl", "rr")

# FMU -> (rate in the SSP, parameters, inputs): a representative operating point
CASES = {
    "chassis": (1, {"vx0": 25.0}, {"delta_fl": 0.03, "delta_fr": 0.03, "drive_torque_rl": 150.0,
                                   "drive_torque_rr": 150.0, "driveline_inertia_rl": 0.9,
                                   "driveline_inertia_rr": 0.9}),
    "steering": (1, {}, {"steering_wheel_angle": 0.5, "vx": 20.0, "rack_force": -1000.0}),
    "driver": (1, {"steer_mode": 1, "speed_mode": 1, "path": 2, "dlc_start": 0.0, "target_speed0": 20.0},
               {"x": 40.0, "y": 1.0, "vx": 20.0}),
    "brake": (2, {}, {"pedal_force": 300.0, "vx": 20.0, **{f"omega_{w}": 60.0 for w in WHEELS}}),
    "powertrain": (2, {"v0": 18.0}, {"throttle": 0.5, "omega_rl": 60.0, "omega_rr": 60.0}),
    "track": (1, {}, {"corner_x_fl": 40.0, "corner_y_fl": 1.0, "corner_x_fr": 40.0, "corner_y_fr": -0.8,
                      "corner_x_rl": 35.4, "corner_y_rl": 1.0, "corner_x_rr": 35.4, "corner_y_rr": -0.8}),
    "esc": (10, {}, {"yaw_rate": 0.4, "ay": 6.0, "vx": 20.0, "delta_mean": 0.02,
                     **{f"omega_{w}": 66.0 for w in WHEELS}}),
}
# a road height profile under the lane change (both wheel tracks, +-8 mm, breakpoints every
# 10 m from X = 20 m): the vertical dynamics and the profile lookup are in every run measured
_BUMPS = (0.008, -0.004, 0.0, -0.008, 0.006)
ROAD = {f"chassis.road_z_{side}_{k:02d}": _BUMPS[(k + (0 if side == "left" else 2)) % 5]
        for side in ("left", "right") for k in range(2, 24)}


class _Fmu:
    """One FMU instance through its C functions (ctypes), as a plain master would call it."""

    _CB = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_char_p)

    def __init__(self, fmu: Path, params: dict, inputs: dict):
        self.dir = tempfile.mkdtemp(prefix="rtcosim-bench-vehicle-")
        with zipfile.ZipFile(fmu) as zf:
            zf.extractall(self.dir)
        desc = read_description(self.dir)
        so = os.path.join(self.dir, "binaries", "linux64", desc.model_identifier + ".so")
        self.lib = lib = ctypes.CDLL(so)
        libc = ctypes.CDLL(None)
        self._logger = self._CB(lambda *a: None)
        # the C functions themselves (by address), not Python callbacks around them
        self._calloc = ctypes.CFUNCTYPE(ctypes.c_void_p, ctypes.c_size_t, ctypes.c_size_t)(
            ctypes.cast(libc.calloc, ctypes.c_void_p).value)
        self._free = ctypes.CFUNCTYPE(None, ctypes.c_void_p)(ctypes.cast(libc.free, ctypes.c_void_p).value)

        class Callbacks(ctypes.Structure):
            _fields_ = [("logger", self._CB), ("allocateMemory", type(self._calloc)),
                        ("freeMemory", type(self._free)), ("stepFinished", ctypes.c_void_p),
                        ("componentEnvironment", ctypes.c_void_p)]

        self._callbacks = Callbacks(self._logger, self._calloc, self._free, None, None)
        lib.fmi2Instantiate.restype = ctypes.c_void_p
        res = Path(self.dir, "resources").as_uri().encode()
        self.c = ctypes.c_void_p(lib.fmi2Instantiate(b"bench", 1, desc.guid.encode(), res,
                                                     ctypes.byref(self._callbacks), 0, 0))
        if not self.c.value:
            raise RuntimeError(f"{fmu}: fmi2Instantiate failed")
        lib.fmi2SetupExperiment(self.c, 0, ctypes.c_double(0.0), ctypes.c_double(0.0), 0, ctypes.c_double(0.0))
        lib.fmi2EnterInitializationMode(self.c)
        by_name = desc.by_name()
        for name, value in {**params, **inputs}.items():
            var = by_name[name]
            vr = (ctypes.c_uint32 * 1)(var.vr)
            if var.type == "Float64":
                status = lib.fmi2SetReal(self.c, vr, 1, (ctypes.c_double * 1)(float(value)))
            elif var.type == "Boolean":
                status = lib.fmi2SetBoolean(self.c, vr, 1, (ctypes.c_int * 1)(int(bool(value))))
            else:
                status = lib.fmi2SetInteger(self.c, vr, 1, (ctypes.c_int * 1)(int(value)))
            if status > 1:
                raise RuntimeError(f"{fmu}: cannot set {name}")
        if lib.fmi2ExitInitializationMode(self.c) > 1:
            raise RuntimeError(f"{fmu}: fmi2ExitInitializationMode failed")
        self.t = 0.0

    def block(self, steps: int, h: float) -> float:
        """Seconds for `steps` doSteps of size h (continuing the simulation)."""
        step, c, true = self.lib.fmi2DoStep, self.c, ctypes.c_int(1)
        hh = ctypes.c_double(h)
        n0 = int(round(self.t / h))
        t0 = time.perf_counter()
        for k in range(n0, n0 + steps):
            if step(c, ctypes.c_double(k * h), hh, true) > 1:
                raise RuntimeError(f"doStep failed at t={k * h}")
        elapsed = time.perf_counter() - t0
        self.t = (n0 + steps) * h
        return elapsed

    def free(self):
        self.lib.fmi2Terminate(self.c)
        self.lib.fmi2FreeInstance(self.c)


def fmu_alone(name: str, steps: int, repeats: int) -> tuple[float, float]:
    rate, params, inputs = CASES[name]
    f = _Fmu(ROOT / "build" / "fmus" / f"{name}.fmu", params, inputs)
    try:
        f.block(max(1, steps // 10), rate * H)  # warm up
        per = [f.block(steps, rate * H) / steps for _ in range(repeats)]
    finally:
        f.free()
    return statistics.median(per) * 1e6, min(per) * 1e6


def vehicle_run(scenario: str, workers: int, road: bool = False):
    """(simulated s, stepping wall s, end-to-end wall s, stats) of one run of a scenario
    (road: on the ROAD height profile, with the ESC switched on)."""
    t_start = time.perf_counter()
    sc = load_scenario(str(SCENARIOS / f"{scenario}.json"))
    params = {**sc.initial_inputs(), **dict(sc.initial), **(ROAD if road else {})}
    if road:
        params["esc_enabled"] = True  # the ESC computing (and braking where it must) every 10 ms
    plan = load_plan(str(SSP), stop_time=sc.stop_time, params=params)
    profiles = tuple((s.name, tuple(p), tuple(v), hold) for s, p, v, hold in sc.profiles(plan))
    options = RunOptions(stop_time=sc.stop_time, params=params, profiles=profiles, workers=workers,
                         rtdb=False, name=f"vehicle-bench-{os.getpid()}")
    result = run_plan(plan, options)
    total = time.perf_counter() - t_start
    sim = plan.tick_time(result.end.tick) - plan.start_time
    return sim, result.wall_seconds, total, result.stats


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="fewer steps and runs (finishes within 60 s)")
    args = ap.parse_args()
    steps, repeats, runs = (3000, 5, 3) if args.quick else (20000, 9, 7)
    scenario = "double_lane_change"
    build_tree(ROOT)

    alone = {name: fmu_alone(name, steps, repeats) for name in CASES}

    single, worker, passive = [], [], []
    stats = None
    for _ in range(runs):
        sim, wall, total, st = vehicle_run(scenario, 0, road=True)
        single.append((sim / wall, sim / total))
        stats = st if stats is None else stats
        # interleaved baseline on the same loaded machine: the passive car (ESC off) on the
        # flat road, the configuration of the earlier headline
        sim0, wall0, _, _ = vehicle_run(scenario, 0)
        passive.append(sim0 / wall0)
    for _ in range(max(1, runs // 2) if args.quick else runs):
        sim, wall, total, st = vehicle_run(scenario, 1, road=True)
        worker.append((sim / wall, sim / total))

    print(f"one doStep of each FMU [us]: alone = driven by ctypes (median of {repeats} blocks of {steps} steps, "
          f"min in brackets); in rtcosim = RunResult.stats median of the '{scenario}' run")
    print(f"{'FMU':<12} {'rate':>4} {'step [ms]':>9} {'alone us':>16} {'in rtcosim us':>14} {'p99 us':>8} "
          f"{'us per 1 ms tick':>17}")
    per_tick = 0.0
    for name, (rate, _, _) in CASES.items():
        med, best = alone[name]
        st = stats[name]
        per_tick += st["median"] / rate
        print(f"{name:<12} {rate:>4} {rate * H * 1e3:>9g} {med:>8.2f} ({best:>5.2f}) {st['median']:>14.2f} "
              f"{st['p99']:>8.2f} {st['median'] / rate:>17.2f}")
    tick = stats["tick"]
    print(f"{'tick':<12} {'':>4} {'':>9} {'':>16} {tick['median']:>14.2f} {tick['p99']:>8.2f} "
          f"{tick['median']:>17.2f}")
    print(f"sum of the FMUs' medians per 1 ms tick: {per_tick:.2f} us; whole tick (loop, transfers, profiles): "
          f"{tick['median']:.2f} us")
    print()
    print(f"whole vehicle (7 FMUs, the ESC at 10 ms), '{scenario}' on a road height profile ({sim:g} s simulated), real-time factor = simulated time / wall time, "
          f"median of {len(single)} / {len(worker)} runs")
    print(f"{'layout':<34} {'stepping':>10} {'end to end':>11}")
    rtf = statistics.median(x for x, _ in single)
    print(f"{'single process (workers=0, no RTDB)':<34} {rtf:>9.1f}x {statistics.median(y for _, y in single):>10.1f}x")
    print(f"{'1 worker process':<34} {statistics.median(x for x, _ in worker):>9.1f}x "
          f"{statistics.median(y for _, y in worker):>10.1f}x")
    base = statistics.median(passive)
    print(f"{'baseline, interleaved: ESC off, flat':<34} {base:>9.1f}x   (ESC + road profile cost: "
          f"{rtf / base:.3f} of the baseline's speed; load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs)")
    print()
    print("every scenario once, single process (stepping / end to end):")
    for path in sorted(SCENARIOS.glob("*.json")):
        sim_s, wall_s, total_s, _ = vehicle_run(path.stem, 0)
        print(f"  {path.stem:<30} {sim_s:>5g} s simulated {sim_s / wall_s:>8.1f}x {sim_s / total_s:>8.1f}x")
    print(f"target: >= 20x in a single process: {'met' if rtf >= 20 else 'NOT met'}"
          f"{'' if rtf >= 20 else ' on this loaded machine (compare the interleaved baseline)'}")
    print(f"headline: vehicle real-time factor = {rtf:.1f}")


if __name__ == "__main__":
    main()
