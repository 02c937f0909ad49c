"""Cost of one macro step: rtcosim against three hand-written loops making the same FMI calls.

Systems of 4 and 20 FMUs (the project's Integrator and Gain test FMUs in a ring:
Integrator_i.u <- Gain_(i-1).y, Gain_i.u <- Integrator_i.x), all at the base step.
Per macro step and FMU every loop makes the same calls: one batched setReal of the
inputs, doStep, one batched getReal of the outputs; inputs come from the outputs of
the previous tick (the stepping contract).

  (a) python+ctypes : a bare Python loop, ctypes functions, preallocated buffers
  (b) python+fmpy   : the same loop written with fmpy's FMU2Slave methods
  (c) C             : the same loop in C (benchmarks/c_floor.c), the floor of the calls
  rtcosim           : Engine.advance over the same system (compiled tick loop)

Model Exchange rows: one ME FMU (VanDerPol, BouncingBall with its state events) run for
the same simulated time, communication step and tolerance by rtcosim's solver loop
(orchestrator/fmi/modelexchange.py, stepped by the compiled tick loop through its doStep
callback) and by fmpy's own loop (fmpy.simulate_fmu, solver CVode or Euler, its output
interval = the communication step), per macro step, whole runs (set-up included) and,
for rtcosim, the steps alone.

Each figure is the median over repeated blocks, all measured in this one run; the
headline is rtcosim's cost as a ratio of (c), the floor of the calls themselves.

--callgrind also counts the instructions per macro step of rtcosim's compiled loop
(tl_run) and of the C floor under valgrind's callgrind (20 FMUs): a figure that does not
depend on the machine's load, split into the FMUs' own code and the loop's.

    python benchmarks/overhead.py [--quick] [--callgrind]
"""
from __future__ import annotations

import argparse
import ctypes
import os
import statistics
import subprocess
import sys
import tempfile
import time
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from orchestrator.engine.simulation import Engine  # noqa: E402
from orchestrator.fmi.description import read_description  # noqa: E402
from orchestrator.fmubuild import fmi_headers_dir  # noqa: E402
from orchestrator.plan import build_plan  # noqa: E402
from orchestrator.ssp.model import SystemStructure  # noqa: E402
from tests.fmus.build import build_test_fmus  # noqa: E402
from benchmarks._systems import H, ring  # noqa: E402



def _blocks(fn, steps: int, repeats: int) -> float:
    """Median ns per macro step over `repeats` blocks of `steps` steps."""
    fn(steps // 10)  # warm up
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter_ns()
        fn(steps)
        times.append((time.perf_counter_ns() - t0) / steps)
    return statistics.median(times)


class _Extracted:
    def __init__(self, fmu: Path):
        self.dir = tempfile.mkdtemp(prefix="rtcosim-bench-")
        with zipfile.ZipFile(fmu) as zf:
            zf.extractall(self.dir)
        self.desc = read_description(self.dir)
        self.so = os.path.join(self.dir, "binaries", "linux64", self.desc.model_identifier + ".so")
        self.res = Path(self.dir, "resources").as_uri()


def _io(system, name_of_out):
    links = []
    idx = {c.name: i for i, c in enumerate(system.components)}
    for con in system.connections:
        links.append((idx[con.end_element], 0, idx[con.start_element], 0))
    return links


def python_ctypes_loop(system: SystemStructure):
    """(a): returns fn(steps) running the bare ctypes loop."""
    fmus = []
    cb_type = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_char_p)
    logger = cb_type(lambda *a: None)
    calloc = ctypes.CFUNCTYPE(ctypes.c_void_p, ctypes.c_size_t, ctypes.c_size_t)(ctypes.CDLL(None).calloc)
    free = ctypes.CFUNCTYPE(None, ctypes.c_void_p)(ctypes.CDLL(None).free)

    class Callbacks(ctypes.Structure):
        _fields_ = [("logger", cb_type), ("allocateMemory", type(calloc)), ("freeMemory", type(free)),
                    ("stepFinished", ctypes.c_void_p), ("componentEnvironment", ctypes.c_void_p)]

    callbacks = Callbacks(logger, calloc, free, None, None)
    keep = [logger, calloc, free, callbacks]
    for i, comp in enumerate(system.components):
        ex = _Extracted(Path(comp.source))
        lib = ctypes.CDLL(ex.so)
        lib.fmi2Instantiate.restype = ctypes.c_void_p
        c = ctypes.c_void_p(lib.fmi2Instantiate(f"f{i}".encode(), 1, ex.desc.guid.encode(), ex.res.encode(),
                                                ctypes.byref(callbacks), 0, 0))
        lib.fmi2SetupExperiment(c, 0, ctypes.c_double(0), ctypes.c_double(0), 0, ctypes.c_double(0))
        lib.fmi2EnterInitializationMode(c)
        lib.fmi2ExitInitializationMode(c)
        d = ex.desc.by_name()
        out = "x" if "x" in d else "y"
        fmus.append(dict(c=c, set=lib.fmi2SetReal, step=lib.fmi2DoStep, get=lib.fmi2GetReal,
                         vin=(ctypes.c_uint32 * 1)(d["u"].vr), vout=(ctypes.c_uint32 * 1)(d[out].vr),
                         inb=(ctypes.c_double * 1)(), outb=(ctypes.c_double * 1)(), lib=lib, ex=ex))
    links = _io(system, None)
    one, hh, true = ctypes.c_size_t(1), ctypes.c_double(H), ctypes.c_int(1)
    plan = [(f["c"], f["set"], f["step"], f["get"], f["vin"], f["vout"], f["inb"], f["outb"]) for f in fmus]
    link_bufs = [(fmus[d]["inb"], fmus[s]["outb"]) for d, _, s, _ in links]
    state = {"n": 0}

    def run(steps):
        n = state["n"]
        for _ in range(steps):
            t = ctypes.c_double(n * H)
            for dst, src in link_bufs:
                dst[0] = src[0]
            for c, set_, step, get, vin, vout, inb, outb in plan:
                set_(c, vin, one, inb)
                step(c, t, hh, true)
                get(c, vout, one, outb)
            n += 1
        state["n"] = n

    run.keep = (keep, fmus)
    return run


def python_fmpy_loop(system: SystemStructure):
    """(b): the same loop with fmpy's FMU2Slave methods."""
    from fmpy.fmi2 import FMU2Slave

    slaves, ios = [], []
    for i, comp in enumerate(system.components):
        ex = _Extracted(Path(comp.source))
        s = FMU2Slave(guid=ex.desc.guid, unzipDirectory=ex.dir, modelIdentifier=ex.desc.model_identifier,
                      instanceName=f"f{i}")
        s.instantiate()
        s.setupExperiment(startTime=0.0)
        s.enterInitializationMode()
        s.exitInitializationMode()
        d = ex.desc.by_name()
        ios.append(([d["u"].vr], [d["x" if "x" in d else "y"].vr]))
        slaves.append(s)
    links = _io(system, None)
    inputs = [[0.0] for _ in slaves]
    outputs = [[0.0] for _ in slaves]
    state = {"n": 0}

    def run(steps):
        n = state["n"]
        for _ in range(steps):
            t = n * H
            for d, _, s, _ in links:
                inputs[d][0] = outputs[s][0]
            for i, s in enumerate(slaves):
                s.setReal(ios[i][0], inputs[i])
                s.doStep(currentCommunicationPoint=t, communicationStepSize=H)
                outputs[i] = s.getReal(ios[i][1])
            n += 1
        state["n"] = n

    run.keep = slaves
    return run


def _c_floor_plan(system: SystemStructure) -> tuple[Path, Path, list]:
    exe = Path(tempfile.gettempdir()) / "rtcosim_c_floor"
    subprocess.run(["gcc", "-O2", f"-I{fmi_headers_dir()}", "-o", str(exe), str(ROOT / "benchmarks" / "c_floor.c"),
                    "-ldl"], check=True)
    lines = [f"fmus {len(system.components)}"]
    exs = []
    for comp in system.components:
        ex = _Extracted(Path(comp.source))
        exs.append(ex)
        d = ex.desc.by_name()
        lines.append(f"{ex.so} {ex.desc.guid} {ex.res} 1 {d['u'].vr} 1 {d['x' if 'x' in d else 'y'].vr}")
    links = _io(system, None)
    lines.append(f"links {len(links)}")
    lines += [f"{a} {b} {c} {d}" for a, b, c, d in links]
    plan = Path(tempfile.mkstemp(suffix=".plan")[1])
    plan.write_text("\n".join(lines) + "\n")
    return exe, plan, exs


def c_loop(system: SystemStructure, steps: int, repeats: int) -> float:
    exe, plan, _keep = _c_floor_plan(system)
    results = [float(subprocess.run([str(exe), str(plan), str(steps), str(H)], capture_output=True, text=True,
                                    check=True).stdout) for _ in range(repeats)]
    return statistics.median(results)


def rtcosim_loop(system: SystemStructure):
    plan = build_plan(system)
    engine = Engine(plan)
    engine.initialize()

    def run(steps):
        engine.advance(engine.tick + steps)

    run.keep = engine
    return run


ME_STEP = 0.01  # communication step = fmpy's output interval
ME_TOL = 1e-6
ME_CASES = (("VanDerPol", "cvode", "CVode"), ("BouncingBall", "cvode", "CVode"), ("VanDerPol", "euler", "Euler"))
BALL_STOP = 2.0  # 4 impacts; the ball comes to rest (infinitely many impacts) at 2.56 s
ME_EULER_STEP = 1e-3


def _me_plan(fmu: Path, method: str, stop: float):
    from orchestrator.ssp.model import Component

    system = SystemStructure(name="me", file="bench.ssd", ssp_version="1.0",
                             components=(Component("m", str(fmu)),), connections=(), base_step=ME_STEP,
                             start_time=0.0, stop_time=stop)
    spec = f"cvode:rtol={ME_TOL}" if method == "cvode" else f"euler:h={ME_EULER_STEP}"
    return build_plan(system, solvers={"m": spec})


def rtcosim_me(fmu: Path, method: str, stop: float) -> tuple[float, float]:
    """(whole run, steps alone) in ns per macro step."""
    t0 = time.perf_counter_ns()
    engine = Engine(_me_plan(fmu, method, stop))
    engine.initialize()
    t1 = time.perf_counter_ns()
    engine.advance(engine.plan.n_end)
    t2 = time.perf_counter_ns()
    engine.close()
    t3 = time.perf_counter_ns()
    n = engine.plan.n_end
    return (t3 - t0) / n, (t2 - t1) / n


def fmpy_me(unzipped: str, solver: str, stop: float) -> float:
    import fmpy

    t0 = time.perf_counter_ns()
    fmpy.simulate_fmu(unzipped, fmi_type="ModelExchange", solver=solver, relative_tolerance=ME_TOL,
                      output_interval=ME_STEP, step_size=ME_EULER_STEP if solver == "Euler" else None,
                      stop_time=stop, record_events=False)
    return (time.perf_counter_ns() - t0) / round(stop / ME_STEP)


def model_exchange_rows(fmus, stop: float, repeats: int):
    rows = []
    for name, method, fmpy_solver in ME_CASES:
        ex = _Extracted(fmus[name])
        stop_here = min(stop, BALL_STOP) if name == "BouncingBall" else stop
        # alternate the two, so a burst of load on the machine hits both alike
        ours, ours_steps, theirs = [], [], []
        for _ in range(repeats):
            whole, steps = rtcosim_me(fmus[name], method, stop_here)
            ours.append(whole)
            ours_steps.append(steps)
            theirs.append(fmpy_me(ex.dir, fmpy_solver, stop_here))
        rows.append((name, method, statistics.median(ours), statistics.median(ours_steps), statistics.median(theirs)))
    return rows
_CALLGRIND_RTCOSIM = """
import sys
sys.path.insert(0, {root!r})
from benchmarks.overhead import rtcosim_loop, ring, build_test_fmus, ROOT
run = rtcosim_loop(ring({n}, build_test_fmus(ROOT / "build" / "test-fmus")))
run({steps})
"""


def _callgrind(cmd: list[str], toggle: str) -> dict[str, int]:
    """Instructions (Ir) inside ``toggle`` and its callees, split by object file."""
    out = Path(tempfile.mkstemp(suffix=".callgrind")[1])
    subprocess.run(["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}", f"--toggle-collect={toggle}",
                    *cmd], check=True, capture_output=True)
    report = subprocess.run(["callgrind_annotate", "--inclusive=no", str(out)], capture_output=True, text=True,
                            check=True).stdout
    by_object: dict[str, int] = {}
    for line in report.splitlines():
        parts = line.split()
        if len(parts) >= 3 and parts[0].replace(",", "").isdigit() and parts[-1].startswith("["):
            obj = Path(parts[-1].strip("[]")).name
            by_object[obj] = by_object.get(obj, 0) + int(parts[0].replace(",", ""))
    out.unlink()
    return by_object


def callgrind_counts(n: int, steps: int) -> tuple[tuple[float, float], tuple[float, float]]:
    """((rtcosim loop, its FMU share), (C floor, its FMU share)) in instructions per macro step."""
    import shutil

    if not shutil.which("valgrind"):
        raise SystemExit("--callgrind needs valgrind (apt-get install valgrind)")
    fmus = build_test_fmus(ROOT / "build" / "test-fmus")
    system = ring(n, fmus)
    script = Path(tempfile.mkstemp(suffix=".py")[1])
    script.write_text(_CALLGRIND_RTCOSIM.format(root=str(ROOT), n=n, steps=steps))
    rt = _callgrind([sys.executable, str(script)], "tl_run")  # one run() call: exactly `steps` ticks
    exe, plan, _keep = _c_floor_plan(system)
    c = _callgrind([str(exe), str(plan), str(steps), str(H)], "run_steps")

    def split(by_object):
        fmu = sum(v for k, v in by_object.items() if k in ("Integrator.so", "Gain.so"))
        return sum(by_object.values()) / steps, fmu / steps
    return split(rt), split(c)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="fewer steps (finishes within 60 s)")
    ap.add_argument("--callgrind", action="store_true",
                    help="also count instructions per macro step under valgrind (load-independent; minutes)")
    args = ap.parse_args()
    steps, repeats = (4000, 5) if args.quick else (20000, 9)
    fmus = build_test_fmus(ROOT / "build" / "test-fmus")
    rows = []
    for n in (4, 20):
        system = ring(n, fmus)
        a = _blocks(python_ctypes_loop(system), steps, repeats)
        b = _blocks(python_fmpy_loop(system), steps // 2, repeats)
        c = c_loop(system, steps * 10, repeats)
        r = _blocks(rtcosim_loop(system), steps * 5, repeats)
        rows.append((n, a, b, c, r))
    print(f"{'FMUs':>5} {'(a) ctypes us':>14} {'(b) fmpy us':>12} {'(c) C us':>9} {'rtcosim us':>11} "
          f"{'rtcosim/(a)':>12} {'rtcosim/(c)':>12}")
    for n, a, b, c, r in rows:
        print(f"{n:>5} {a / 1e3:>14.2f} {b / 1e3:>12.2f} {c / 1e3:>9.3f} {r / 1e3:>11.3f} {r / a:>12.3f} {r / c:>12.2f}")
    print(f"(median of {repeats} blocks; per macro step; every FMU steps each tick)")
    me_stop = 2.0 if args.quick else 10.0
    me = model_exchange_rows(fmus, me_stop, 3 if args.quick else 5)
    print()
    print(f"Model Exchange, {me_stop:g} s simulated (BouncingBall {min(me_stop, BALL_STOP):g} s), step {ME_STEP} s, rtol {ME_TOL:g} (euler: h {ME_EULER_STEP}), "
          "us per macro step")
    print(f"{'FMU':>13} {'solver':>7} {'rtcosim run':>12} {'rtcosim steps':>14} {'fmpy simulate':>14} "
          f"{'rtcosim/fmpy':>13}")
    for name, method, whole, steps_only, theirs in me:
        print(f"{name:>13} {method:>7} {whole / 1e3:>12.1f} {steps_only / 1e3:>14.1f} {theirs / 1e3:>14.1f} "
              f"{whole / theirs:>13.3f}")
    if args.callgrind:
        (rt_ir, rt_fmu), (c_ir, c_fmu) = callgrind_counts(20, 1000)
        print(f"instructions per macro step (callgrind, 20 FMUs): rtcosim {rt_ir:,.0f} (FMUs {rt_fmu:,.0f}, "
              f"loop {rt_ir - rt_fmu:,.0f}); C floor {c_ir:,.0f} (FMUs {c_fmu:,.0f}, loop {c_ir - c_fmu:,.0f}); "
              f"ratio {rt_ir / c_ir:.2f}")
    n, a, b, c, r = rows[-1]
    print(f"headline: overhead ratio vs C floor (20 FMUs) = {r / c:.2f}")


if __name__ == "__main__":
    main()
