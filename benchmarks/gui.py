"""The operator's clients against the real-time run: the vehicle at 1 ms with the GUI page
open in headless Chromium plotting 10 traces and a Foxglove WebSocket client subscribed
to /signals, against the same run without them, interleaved in the same run.

One vehicle run (ssp_configs/vehicle.ssp, built by `rtcosim build`) goes on in real time
in its own process, with `rtcosim gui` and `rtcosim foxglove` serving it from their own
processes. In the bench layout (the default, `--layout bench`) the run's one worker has the
last CPU to itself under SCHED_FIFO where permitted, and the servers, Chromium and this
process keep off it (as `rtcosim` clients do by themselves); `--layout default` runs
`rtcosim run --realtime` with no placement options. The run is cut into windows of equal
length that take turns: "without" (no page open, no Foxglove client: both servers idle),
"with" (a page in headless Chromium showing the plots with 10 traces, and a Foxglove
protocol client, in this process, subscribed to every tick of /signals) and, in the full
run, "foxglove only" (the client without the page). The deadline misses of each window
come from the run's own counter in the RTDB; beside each window an empty C loop paced
the same way (benchmarks/pacer_floor.c) gives what this machine itself misses in that
window; the CPU time of each process group (run and worker, the two servers, Chromium,
this process) says who used the two CPUs. In every window, twice a second, a value is
set through the RTDB (the system input brake_pedal_force, 1 N and 2 N in turn, one of
the plotted traces); with the page open the time until the page shows it (its legend
text changes; the page's own clock, the same machine clock as ours) is the end-to-end
latency; with the Foxglove client, the time until a message carrying it arrives. The
page's update rate is the number of new ticks it pushed into its plots per second; its
frame rate, the animation frames it drew per second.

    python benchmarks/gui.py [--quick] [--layout bench|default]
        (--quick: 2 rounds of 4 s windows, under 60 s)
"""
from __future__ import annotations

import argparse
import json
import os
import queue
import statistics
import struct
import subprocess
import sys
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from benchmarks._systems import LAYOUT_HELP, LAYOUTS, PacerFloor, describe_layout, start_vehicle  # noqa: E402
from orchestrator.fmubuild import build_tree  # noqa: E402

CHROMIUM = "/usr/bin/chromium"
CHROMIUM_ARGS = ["--no-sandbox", "--disable-gpu", "--disable-background-networking", "--disable-component-update",
                 "--disable-sync", "--no-first-run"]
TRACES = ["chassis.vx", "chassis.vy", "chassis.ax", "chassis.ay", "chassis.yaw_rate", "chassis.x", "chassis.y",
          "chassis.psi", "driver.throttle", "brake_pedal_force"]
PROBE = "brake_pedal_force"  # a system input: 1 N and 2 N in turn (the car hardly notices)
ENV = {**os.environ, "PYTHONPATH": str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", "")}


T0 = time.monotonic()


def progress(text: str) -> None:
    print(f"[{time.monotonic() - T0:5.1f} s] {text}", file=sys.stderr, flush=True)


def pct(values, p):
    s = sorted(values)
    return s[min(len(s) - 1, int(p * len(s)))] if s else float("nan")


def comm(pid: int) -> str:
    try:
        with open(f"/proc/{pid}/comm") as fh:
            return fh.read().strip()
    except OSError:
        return ""


def procs_pids(procs) -> set:
    return {q for proc in procs for q in tree(proc.pid)}


def child(*args) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "io_clients.cli", *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=ENV, cwd=str(ROOT))


def printed(proc, prefix: str, timeout: float = 60.0) -> str:
    """The rest of the first stdout line of ``proc`` starting with ``prefix``."""
    lines: queue.Queue = queue.Queue()
    threading.Thread(target=lambda: [lines.put(x) for x in proc.stdout], daemon=True).start()
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        try:
            line = lines.get(timeout=0.5)
        except queue.Empty:
            if proc.poll() is not None:
                break
            continue
        if line.startswith(prefix):
            return line[len(prefix):].strip()
    raise SystemExit(f"error: {proc.args[3]} printed no '{prefix}' line: {proc.stderr.read() if proc.poll() else ''}")


class FoxgloveClient(threading.Thread):
    """A Foxglove WebSocket protocol client subscribed to /signals; counts the messages and,
    while a probe is pending (``expect``), decodes them with the advertised schema (mcap_ros2,
    the test extra's ROS 2 CDR decoder) until the probed value shows: the write's latency to
    this client is its receive time minus ``sent``."""

    def __init__(self, url: str):
        super().__init__(daemon=True)
        from websockets.sync.client import connect

        self.ws = connect(url, subprotocols=["foxglove.sdk.v1", "foxglove.websocket.v1"],
                          open_timeout=20).__enter__()  # closed by close()
        self.messages = 0
        self.ticks: list[int] = []  # of every message received (log time = simulation time, 1 ms ticks)
        self.stop = threading.Event()
        channels = {}
        while "/signals" not in channels:
            msg = self.ws.recv(timeout=10)
            if isinstance(msg, str):
                m = json.loads(msg)
                if m.get("op") == "advertise":
                    channels.update({c["topic"]: c for c in m["channels"]})
        from mcap_ros2._dynamic import generate_dynamic

        sig = channels["/signals"]
        self.decode = generate_dynamic(sig["schemaName"], sig["schema"])[sig["schemaName"]]
        self.expect: tuple[float, float] | None = None  # (value, ms of the write, epoch)
        self.latencies: list[float] = []
        self.ws.send(json.dumps({"op": "subscribe", "subscriptions": [{"id": 1, "channelId": sig["id"]}]}))
        self.start()

    def run(self):
        while not self.stop.is_set():
            try:
                msg = self.ws.recv(timeout=0.2)
            except TimeoutError:
                continue
            except Exception:
                return
            if isinstance(msg, bytes) and msg[:1] == b"\x01":
                self.messages += 1
                self.ticks.append(struct.unpack_from("<Q", msg, 5)[0] // 1_000_000)
                expect = self.expect
                if expect is not None and getattr(self.decode(msg[13:]), PROBE) == expect[0]:
                    self.latencies.append(time.time() * 1000.0 - expect[1])
                    self.expect = None

    def close(self):
        self.stop.set()
        self.ws.close()  # from this thread: the receiving one then ends at once
        self.join(timeout=5)


def open_page(browser, url: str):
    context = browser.new_context(viewport={"width": 1400, "height": 900})
    page = context.new_page()
    page.goto(url)
    page.wait_for_function("window.gui && window.gui.snap !== null", timeout=30000)
    progress("page loaded")
    # the page's own tab and "add trace" controls, clicked from the page in one round trip (Playwright's
    # click first waits for the element to be stable over animation frames: seconds on this loaded machine)
    page.evaluate("document.querySelector('nav .tab[data-view=plots]').click()")
    page.evaluate("""(names) => { for (const n of names) {
        document.querySelector('#trace-add').value = n; document.querySelector('#trace-add-btn').click(); } }""",
                  TRACES)
    n = page.locator("#legend .item").count()
    if n != len(TRACES):
        raise SystemExit(f"error: the page plots {n} traces, not {len(TRACES)}")
    # the end-to-end probe: the page's clock when the legend shows the value asked for
    page.evaluate("""(name) => {
        window.__probe = {want: null, seen: null};
        const item = document.querySelector(`#legend .item[data-trace="${name}"] .trace-value`);
        new MutationObserver(() => { const p = window.__probe;
            if (p.want !== null && p.seen === null && item.textContent === p.want)
                p.seen = performance.timeOrigin + performance.now(); })
            .observe(item, {childList: true, characterData: true, subtree: true}); }""", PROBE)
    return context, page


CLK = os.sysconf("SC_CLK_TCK")


def tree(pid: int) -> list[int]:
    """``pid`` and all its descendants (from /proc)."""
    children: dict[int, list[int]] = {}
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                with open(f"/proc/{entry}/stat") as fh:
                    ppid = int(fh.read().rsplit(")", 1)[1].split()[1])
            except (OSError, IndexError, ValueError):
                continue
            children.setdefault(ppid, []).append(int(entry))
    out, todo = [], [pid]
    while todo:
        p = todo.pop()
        out.append(p)
        todo += children.get(p, [])
    return out


def cpu_seconds(pids) -> float:
    total = 0
    for pid in pids:
        try:
            with open(f"/proc/{pid}/stat") as fh:
                f = fh.read().rsplit(")", 1)[1].split()
            total += int(f[11]) + int(f[12])  # utime, stime
        except (OSError, IndexError, ValueError):
            pass
    return total / CLK


def window(db, seconds: float, *, groups: dict, page=None, client=None, probe_value: list,
           floor: PacerFloor | None) -> dict:
    """One measured window: the run's misses, the machine floor's (``floor``: in the default
    layout only; in the bench layout the worker's CPU is its own, and the windows without
    clients are the baseline), the CPU seconds of each
    process group (name -> callable giving its pids) and, with a page, the page's update and
    frame rates and the probe latencies."""
    floor = floor.start(seconds) if floor else (lambda: 0)
    time.sleep(0.05)
    pids = {g: fn() for g, fn in groups.items()}
    c0 = {g: cpu_seconds(p) for g, p in pids.items()}
    m0, t0 = int(db.header["deadline_misses"]), int(db.header["ticks_done"])
    f0 = page.evaluate("window.gui.frames") if page else 0
    w0 = time.monotonic()
    latencies, fps = [], []
    next_probe = w0 + 0.25
    while time.monotonic() - w0 < seconds:
        if time.monotonic() >= next_probe:
            next_probe += 0.5
            probe_value[0] = 3.0 - probe_value[0] if probe_value[0] else 1.0
            v = probe_value[0]
            if page is not None:
                page.evaluate(f"window.__probe = {{want: '{int(v)}', seen: null}}")
            sent = time.time() * 1000.0
            if client is not None:
                client.expect = (v, sent)
            db.write(PROBE, v)
            if page is not None:  # the latency is the page's own time stamp: this poll only collects it
                deadline = time.monotonic() + 2.0
                while time.monotonic() < deadline:
                    time.sleep(0.02)
                    seen = page.evaluate("window.__probe.seen")
                    if seen is not None:
                        latencies.append(seen - sent)
                        break
                fps.append(page.evaluate("window.gui.frameTimes.length"))
        time.sleep(0.01)
    wall = time.monotonic() - w0
    out = {"seconds": wall, "ticks": int(db.header["ticks_done"]) - t0,
           "misses": int(db.header["deadline_misses"]) - m0,
           "latencies": latencies, "fps": fps,
           # (a process that ended in the window takes its time with it: a group's figure never goes below 0)
           "cpu": {g: max(0.0, cpu_seconds(pids[g]) - c0[g]) / wall for g in pids}}
    if page is not None:
        out["updates_per_s"] = (page.evaluate("window.gui.frames") - f0) / wall
    out["floor"] = floor()
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="2 rounds of 4 s windows (under 60 s) instead of 5 of 20 s")
    ap.add_argument("--layout", choices=LAYOUTS, default="bench", help=LAYOUT_HELP)
    args = ap.parse_args()
    rounds, seconds = (2, 4.0) if args.quick else (5, 20.0)
    if not os.path.exists(CHROMIUM):
        raise SystemExit(f"error: {CHROMIUM} is missing (apt-get install chromium)")
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        raise SystemExit("error: playwright is missing (pip install -e '.[test]')") from None
    build_tree(ROOT)
    pacer = PacerFloor(ROOT)
    name = f"guibench{os.getpid()}"
    run, db = start_vehicle(ROOT, name, args.layout, env=ENV)
    procs = [run]
    try:
        progress("vehicle running")
        db.write("throttle", 0.3)  # it drives off: the plotted signals move
        gui = child("gui", name, "--port", "0")
        procs.append(gui)
        fox = child("foxglove", name, "--port", "0")
        procs.append(fox)
        gui_url = printed(gui, "rtcosim gui: ")
        fox_url = printed(fox, "rtcosim foxglove: ")
        progress("gui and foxglove servers up")
        kinds = ["without", "with"] + ([] if args.quick else ["foxglove only"])
        results = {k: [] for k in kinds}
        probe_value = [0.0]
        fox_rates = []
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS, headless=True)
            groups = {"run": lambda: tree(run.pid), "gui server": lambda: tree(gui.pid),
                      "foxglove server": lambda: tree(fox.pid),
                      "chromium": lambda: [q for q in tree(os.getpid()) if q not in procs_pids(procs)
                                           and "chrom" in comm(q)],
                      "this process": lambda: [os.getpid()]}
            time.sleep(0.5)  # let the start settle before the first window
            order = [k for _ in range(rounds) for k in kinds]  # in turn, so drift of the machine's load hits all
            for n, kind in enumerate(order):
                progress(f"window {n + 1} of {len(order)}: {kind}")
                context = page = client = None
                if kind == "with":
                    context, page = open_page(browser, gui_url)
                if kind in ("with", "foxglove only"):
                    client = FoxgloveClient(fox_url)
                    progress("foxglove client subscribed")
                    time.sleep(0.5)
                n0 = client.messages if client else 0
                res = window(db, seconds, groups=groups, page=page, client=client, probe_value=probe_value,
                             floor=pacer if args.layout == "default" else None)
                if client is not None:
                    res["foxglove_per_s"] = (client.messages - n0) / res["seconds"]
                    client.close()
                    res["fox_latencies"] = list(client.latencies)
                    got = client.ticks  # the share of the ticks from the first to the last received that came
                    fox_rates.append(len(set(got)) / (max(got) - min(got) + 1) if got else 0.0)
                if context is not None:
                    context.close()
                results[kind].append(res)
            browser.close()
        db.stop()
        run.wait(timeout=30)
        db.close()
    finally:
        pacer.close()
        for proc in reversed(procs):
            if proc.poll() is None:
                proc.terminate()
                try:
                    proc.wait(timeout=10)
                except subprocess.TimeoutExpired:
                    proc.kill()

    print(f"vehicle at 1 ms in real time, {describe_layout(args.layout)}")
    print(f"{rounds} rounds of {len(kinds)} windows of {seconds:g} s in turn "
          f"({', '.join(kinds)}), in one run")
    print(f"{'window':<14} {'s':>5} {'ticks':>6} {'misses':>6} {'floor':>6} {'page Hz':>7} {'fps':>4} "
          f"{'fox msg/s':>9} {'latency med/max [ms]':>20}  CPU [% of a core]: run, gui, foxglove, chromium, bench")
    for k in range(rounds):
        for kind in kinds:
            r = results[kind][k]
            lat = r["latencies"]
            cpu = " ".join(f"{100 * r['cpu'][g]:>4.0f}" for g in ("run", "gui server", "foxglove server", "chromium",
                                                                   "this process"))
            print(f"{kind:<14} {r['seconds']:>5.1f} {r['ticks']:>6} {r['misses']:>6} {r['floor']:>6} "
                  + (f"{r['updates_per_s']:>7.1f} {statistics.median(r['fps']):>4.0f} " if lat
                     else f"{'-':>7} {'-':>4} ")
                  + (f"{r['foxglove_per_s']:>9.0f} " if "foxglove_per_s" in r else f"{'-':>9} ")
                  + (f"{statistics.median(lat):>9.1f} / {max(lat):>8.1f}" if lat else f"{'-':>20}") + "  " + cpu)
    tot = {kind: {f: sum(r[f] for r in results[kind]) for f in ("ticks", "misses", "floor")} for kind in kinds}
    for kind in kinds:
        t = tot[kind]
        print(f"{'all ' + kind:<14} {'':>5} {t['ticks']:>6} {t['misses']:>6} {t['floor']:>6}")
    lat = [x for r in results["with"] for x in r["latencies"]]
    rates = [r["updates_per_s"] for r in results["with"]]
    fps = [x for r in results["with"] for x in r["fps"]]
    print(f"page: {statistics.median(rates):.1f} plot updates/s (new ticks pushed; the server's --rate is 30), "
          f"{statistics.median(fps):.0f} frames/s drawn; RTDB write -> page shows it: median "
          f"{statistics.median(lat):.1f} ms, p90 {pct(lat, 0.9):.1f} ms, max {max(lat):.1f} ms ({len(lat)} probes)")
    fl = [x for kind in kinds for r in results[kind] for x in r.get("fox_latencies", [])]
    print(f"foxglove client: {min(fox_rates) * 100:.1f} % of the ticks received in the worst window (every tick is "
          "sent; what a slow client cannot take is dropped, oldest first); RTDB write -> message received: median "
          f"{statistics.median(fl):.1f} ms, p90 {pct(fl, 0.9):.1f} ms, max {max(fl):.1f} ms ({len(fl)} probes)")
    added = tot["with"]["misses"] - tot["without"]["misses"]
    floor_diff = tot["with"]["floor"] - tot["without"]["floor"]
    print(f"misses with/without: {tot['with']['misses']}/{tot['without']['misses']}; the empty paced loop's in the "
          f"same windows: {tot['with']['floor']}/{tot['without']['floor']} ({floor_diff:+d})")
    if "foxglove only" in tot:
        t = tot["foxglove only"]
        print(f"foxglove client alone adds {t['misses'] - tot['without']['misses']:+d} misses "
              f"(empty loop: {t['floor'] - tot['without']['floor']:+d})")
    if args.layout == "default":
        print(f"beyond what the empty loop beside the run got in the same windows: {added - floor_diff:+d}")
        print(f"headline: GUI adds deadline misses = {added} (empty paced loop beside it, same windows: "
              f"{floor_diff:+d})")
    else:
        print(f"headline: GUI adds deadline misses = {added} (with {tot['with']['misses']}, without "
              f"{tot['without']['misses']} in {tot['with']['ticks']} / {tot['without']['ticks']} ticks; bench layout)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
