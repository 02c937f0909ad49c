"""Systems the benchmarks share, built from the project's test FMUs."""
from __future__ import annotations

from orchestrator.ssp.model import Component, Connection, ParameterValue, SystemStructure

H = 1e-3


def ring(n: int, fmus: dict) -> SystemStructure:
    comps, cons = [], []
    for i in range(n):
        if i % 2 == 0:
            comps.append(Component(f"c{i}", str(fmus["Integrator"])))
        else:
            comps.append(Component(f"c{i}", str(fmus["Gain"]),
                                   parameters=(ParameterValue("k", "Real", 1.0 if i % 4 == 1 else -1.0),)))
    for i in range(n):
        src = (i - 1) % n
        out = "x" if src % 2 == 0 else "y"
        cons.append(Connection(f"c{src}", out, f"c{i}", "u"))
    return SystemStructure(name=f"ring{n}", file=f"ring{n}", ssp_version="1.0", components=tuple(comps),
                           connections=tuple(cons), base_step=H, start_time=0.0, stop_time=1e9)





# ---- the vehicle in real time, in the layout of a bench ------------------------------------
# Shared by benchmarks/gui.py, io.py and clients.py: each starts the vehicle in its own
# process, attaches, and compares windows with and without its clients.

import os as _os

ALL_CPUS = frozenset(_os.sched_getaffinity(0)) if hasattr(_os, "sched_getaffinity") else frozenset()
LAYOUTS = ("bench", "default")
LAYOUT_HELP = ("bench (default): the worker on the last CPU under SCHED_FIFO 80 where permitted, everything "
               "else kept off that CPU, as on a bench (README, 'A real-time bench set-up'); "
               "default: `rtcosim run --realtime` with no placement options")


def fifo_permitted() -> bool:
    """Whether this process may use SCHED_FIFO (tried in a forked child, like `rtcosim doctor`)."""
    import os

    if not hasattr(os, "sched_setscheduler"):
        return False
    pid = os.fork()
    if pid == 0:
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(1))
            os._exit(0)
        except OSError:
            os._exit(1)
    return os.waitpid(pid, 0)[1] == 0


def layout_args(layout: str) -> list[str]:
    """`rtcosim run` options of a layout (see LAYOUT_HELP)."""

    if layout == "default":
        return []
    cpu = sorted(ALL_CPUS)[-1]
    return ["--workers", "1", "--cpus", str(cpu)] + (["--rt-priority", "80"] if fifo_permitted() else [])


def describe_layout(layout: str) -> str:
    args = layout_args(layout)
    return f"layout {layout}" + (f" (rtcosim run {' '.join(args)}; clients off that CPU)" if args else
                                 " (rtcosim run --realtime, no placement options)")


def start_vehicle(root, name: str, layout: str, *, env=None, timeout: float = 60.0):
    """The vehicle (ssp_configs/vehicle.ssp) in real time until stopped, in a child
    `rtcosim run` in ``layout``; returns (process, attached database) once it runs. In the
    bench layout this process then keeps off the worker's CPU, and so does everything it
    starts afterwards (threads and child processes inherit the mask)."""
    import os
    import subprocess
    import sys

    from rtdb.cpus import keep_off_realtime

    env = env or {**os.environ, "PYTHONPATH": str(root) + os.pathsep + os.environ.get("PYTHONPATH", "")}
    proc = subprocess.Popen([sys.executable, "-m", "io_clients.cli", "run", str(root / "ssp_configs" / "vehicle.ssp"),
                             "--realtime", "--stop-time", "none", "--name", name, *layout_args(layout)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env, cwd=str(root),
                            preexec_fn=lambda: os.sched_setaffinity(0, ALL_CPUS))  # this one may be off it
    db = wait_running(proc, name, timeout)
    keep_off_realtime(db)
    return proc, db


def wait_running(proc, name: str, timeout: float = 60.0):
    """The database of the run ``proc`` publishes as ``name``, once it is running;
    SystemExit with the run's stderr when it ends first, or after ``timeout`` s."""
    import time

    import rtdb

    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        try:
            db = rtdb.attach(name)
            if db.state == "running":
                return db
            db.close()
        except rtdb.RtdbError:
            pass
        if proc.poll() is not None:
            raise SystemExit(f"error: the run '{name}' ended: {proc.communicate()[1].strip()}")
        time.sleep(0.02)
    proc.kill()
    raise SystemExit(f"error: the run '{name}' did not come up within {timeout:g} s")


class PacerFloor:
    """The empty paced C loop (benchmarks/pacer_floor.c), compiled once into a temporary
    file: what this machine itself misses beside a run, in the default layout."""

    def __init__(self, root):
        import os
        import subprocess
        import tempfile

        fd, self.exe = tempfile.mkstemp(prefix="rtcosim_pacer_floor_")
        os.close(fd)
        subprocess.run(["gcc", "-O2", "-pthread", f"-I{root / 'orchestrator' / 'engine'}", "-o", self.exe,
                        str(root / "benchmarks" / "pacer_floor.c")], check=True)

    def start(self, seconds: float, period_ns: int = 1_000_000, spin_ns: int = 30_000):
        """Run it for ``seconds`` beside whatever runs; returns a function that waits for it
        and gives its deadline misses."""
        import subprocess

        proc = subprocess.Popen([self.exe, str(period_ns), str(int(seconds * 1e9 / period_ns)), str(spin_ns)],
                                stdout=subprocess.PIPE, text=True)
        return lambda: int(proc.communicate()[0].split()[4])

    def close(self) -> None:
        import os

        if self.exe and os.path.exists(self.exe):
            os.unlink(self.exe)
        self.exe = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
