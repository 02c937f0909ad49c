"""End-to-end latency of the bridges (io_clients.bridges), median and p99.

A test system (Counter, Integrator, Gain; 1 ms base step) runs in real time in a child
process (`rtcosim run --realtime`), its bridges in another (`rtcosim io`, as on a bench);
this process plays the bench:

1. UDP -> RTDB: a datagram carrying a new value of the input i.u is sent to the bridge;
   the latency ends when this process sees the value in a snapshot (so it includes the
   wait for the next tick boundary, up to one 1 ms tick, and the tick's own step).
2. RTDB -> zenoh: the bridge publishes g.y every tick; the latency is from the moment
   this process first sees a tick in the RTDB (a watcher thread polling snapshots) to the
   arrival of that tick's sample at a zenoh subscriber connected over loopback.
3. CAN -> RTDB: a frame on python-can's virtual bus (in-process only, so this bridge
   runs in this process) to the value in a snapshot, as in 1.
4. Deadline misses: the bundled vehicle (ssp_configs/vehicle.ssp, `rtcosim build` makes
   it) at 1 ms in real time, once alone and once with bridges attached (`rtcosim io` in
   its own process): a UDP input stream at 1 kHz into the system input throttle, 20 outputs in
   10 CAN frames every 10 ms (virtual bus, nobody listening) and a zenoh publisher of 100
   outputs every tick with a subscriber in this process; misses counted over the same
   window of wall time in each run; then the same with the 100 zenoh outputs bundled
   in one sample per tick (`bundle:`). The runs interleave (alone, with, bundled, then
   the reverse order, three rounds; --quick: one round of alone and with) so that the
   machine's changing load falls on each kind alike; the headline is the misses with
   bridges minus those alone, summed over the rounds. In the bench layout (the default,
   `--layout bench`) the vehicle's one worker has the last CPU to itself under SCHED_FIFO
   where permitted and everything else (`rtcosim io`, this process and its threads) keeps
   off it, as on a bench; `--layout default` runs `rtcosim run --realtime` with no
   placement options.

    python benchmarks/io.py [--quick] [--layout bench|default]
"""
from __future__ import annotations

import argparse
import json
import os
import random
import socket
import statistics
import struct
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import rtdb  # noqa: E402
from benchmarks._systems import LAYOUT_HELP, LAYOUTS, describe_layout, start_vehicle, wait_running  # noqa: E402
from tests.fmus.build import build_test_fmus  # noqa: E402
from tests.test_cli import component, write_ssd  # noqa: E402

H = 1e-3
DBC = """VERSION ""
NS_ :
BS_:
BU_: SIM ECU
BO_ 512 EcuCmd: 4 ECU
 SG_ u : 0|32@1- (0.001,0) [-1000000|1000000] "" SIM
"""


def pct(values, p):
    s = sorted(values)
    return s[min(len(s) - 1, int(round(p / 100 * (len(s) - 1))))]


def start_run(folder: Path, fmus) -> tuple[subprocess.Popen, object, str]:
    import shutil

    for fmu in ("Counter", "Integrator", "Gain"):
        shutil.copy(fmus[fmu], folder / f"{fmu}.fmu")
    ssd = write_ssd(folder, "iobench", [component("cnt", "Counter.fmu", params={"slope": 1.0}),
                                        component("i", "Integrator.fmu"),
                                        component("g", "Gain.fmu", params={"k": 2.0})],
                    [("cnt", "ramp", "g", "u")], h=H, stop=1.0)
    name = f"iobench-{os.getpid()}"
    proc = subprocess.Popen([sys.executable, "-m", "io_clients.cli", "run", str(ssd), "--name", name, "--realtime",
                             "--stop-time", "none"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env={**os.environ, "PYTHONPATH": str(ROOT)})
    return proc, wait_running(proc, name), name


def wait_value(db, name, value, timeout=2.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if db.snapshot()[name] == value:
            return time.monotonic()
        time.sleep(0.0001)  # never hog the GIL or a core: the bridge and the run need them
    return None


def udp_latency(db, port, n) -> tuple[list[float], int]:
    tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    out, lost = [], 0
    for k in range(1, n + 1):
        time.sleep(random.uniform(0.002, 0.006))  # a random phase against the tick
        value = float(k)
        t0 = time.monotonic()
        tx.sendto(struct.pack("<d", value), ("127.0.0.1", port))
        t1 = wait_value(db, "i.u", value)
        if t1 is None:
            lost += 1
        else:
            out.append((t1 - t0) * 1e6)
    tx.close()
    return out, lost


def direct_latency(db, n) -> tuple[list[float], int]:
    """The floor: this process's own db.write to the value in a snapshot (no bridge)."""
    out, lost = [], 0
    for k in range(1, n + 1):
        time.sleep(random.uniform(0.002, 0.006))
        value = 1e6 + k
        t0 = time.monotonic()
        db.write("g.k", value)
        t1 = wait_value(db, "g.k", value)
        if t1 is None:
            lost += 1
        else:
            out.append((t1 - t0) * 1e6)
    return out, lost


def zenoh_latency(db, locators, name, seconds) -> tuple[list[float], int]:
    import zenoh

    from io_clients.bridges.zenohbridge import default_config

    seen: dict[int, float] = {}
    arrived: list[tuple[int, float]] = []
    stop = threading.Event()

    def watch():
        last = -1
        while not stop.is_set():
            t = db.snapshot().tick  # the tick readers see
            if t != last:
                seen.setdefault(t, time.monotonic())
                last = t
            time.sleep(0.00005)

    def on_sample(sample):
        arrived.append((json.loads(sample.payload.to_string())["tick"], time.monotonic()))

    w = threading.Thread(target=watch, daemon=True)
    with zenoh.open(default_config(listen=(), connect=locators)) as s:
        sub = s.declare_subscriber(f"rtcosim/{name}/g.y", on_sample)
        time.sleep(0.5)  # the subscription reaches the bridge
        arrived.clear()
        w.start()
        time.sleep(seconds)
        stop.set()
        w.join()
        sub.undeclare()
    lat = [(t - seen[tick]) * 1e6 for tick, t in arrived if tick in seen and t >= seen[tick]]
    return lat, len(arrived)


def can_latency(db, folder: Path, n) -> tuple[list[float], int]:
    import can
    import cantools

    from io_clients.bridges import Bridge, load_mapping

    (folder / "bench.dbc").write_text(DBC)
    channel = f"iobench-{os.getpid()}"
    (folder / "can.yaml").write_text(f"""endpoints:
  ecu: {{type: can, interface: virtual, channel: {channel}, dbc: bench.dbc}}
mappings:
  - {{signal: g.k, endpoint: ecu, direction: in, field: EcuCmd.u}}
""")
    msg = cantools.database.load_file(str(folder / "bench.dbc")).get_message_by_name("EcuCmd")
    bus = can.Bus(interface="virtual", channel=channel)
    out, lost = [], 0
    with Bridge(db, load_mapping(str(folder / "can.yaml")), status=False) as bridge:
        bridge.start()
        for k in range(1, n + 1):
            time.sleep(random.uniform(0.002, 0.006))
            value = k * 0.001 + 3.0
            frame = can.Message(arbitration_id=512, is_extended_id=False, data=msg.encode({"u": value}))
            t0 = time.monotonic()
            bus.send(frame)
            t1 = wait_value(db, "g.k", msg.decode(frame.data)["u"])
            if t1 is None:
                lost += 1
            else:
                out.append((t1 - t0) * 1e6)
    bus.shutdown()
    return out, lost


VEHICLE = ROOT / "ssp_configs" / "vehicle.ssp"


def vehicle_misses(folder: Path, seconds: float, bridges: bool, bundle: bool = False, *,
                   layout: str = "bench") -> tuple[int, int, int]:
    """(deadline misses, ticks, zenoh samples received) in a window of ``seconds``; with
    ``bundle`` the 100 zenoh outputs go out as one sample per tick."""
    name = f"iobench-vehicle-{os.getpid()}-{int(bridges)}{int(bundle)}"
    proc, db = start_vehicle(ROOT, name, layout, env={**os.environ, "PYTHONPATH": str(ROOT)})
    io = None
    samples = [0]
    try:
        stop = threading.Event()
        threads = []
        zsession = None
        if bridges:
            outs = [s.name for s in db.catalog.published if s.causality == "output" and s.store == 0]
            dbc = ['VERSION ""', "NS_ :", "BS_:", "BU_: SIM ECU"]
            for m in range(10):
                dbc.append(f"BO_ {0x100 + m} Out{m}: 8 SIM")
                dbc.append(' SG_ a : 0|32@1- (0.001,0) [-2000000|2000000] "" ECU')
                dbc.append(' SG_ b : 32|32@1- (0.001,0) [-2000000|2000000] "" ECU')
            dbc += ['BA_DEF_ BO_ "GenMsgCycleTime" INT 0 65535;', 'BA_DEF_DEF_ "GenMsgCycleTime" 10;']
            (folder / "vehicle.dbc").write_text("\n".join(dbc) + "\n")
            lines = ["endpoints:",
                     '  plat: {type: udp, bind: "127.0.0.1:0", receive: {fields: {throttle: d}}}',
                     f"  ecu: {{type: can, interface: virtual, channel: {name}, dbc: vehicle.dbc}}",
                     "  viz: {type: zenoh" + (', bundle: "rtcosim/{system}/@outputs"}' if bundle else "}"),
                     "mappings:",
                     "  - {signal: throttle, endpoint: plat, direction: in, field: throttle}"]
            for i, sig in enumerate(outs[:20]):
                lines.append(f"  - {{signal: {sig}, endpoint: ecu, direction: out, field: Out{i // 2}.{'ab'[i % 2]}}}")
            for sig in outs[:100]:
                lines.append(f"  - {{signal: {sig}, endpoint: viz, direction: out}}")
            (folder / "vehicle.yaml").write_text("\n".join(lines) + "\n")
            io = subprocess.Popen([sys.executable, "-m", "io_clients.cli", "io", name, str(folder / "vehicle.yaml")],
                                  stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                  env={**os.environ, "PYTHONPATH": str(ROOT)})
            from io_clients.bridges import read_status

            status = []
            deadline = time.monotonic() + 60
            while time.monotonic() < deadline and not status:
                status = read_status(name)
                time.sleep(0.05)
            if not status:
                raise SystemExit(f"the vehicle's bridges did not start: {io.communicate(timeout=10)[1]}")
            eps = {e["name"]: e for e in status[0]["endpoints"]}
            port = int(eps["plat"]["bound"].rpartition(":")[2])

            def udp_stream():
                tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
                k, t0 = 0, time.monotonic()
                while not stop.is_set():
                    k += 1
                    tx.sendto(struct.pack("<d", 0.3 + 0.1 * (k % 2)), ("127.0.0.1", port))
                    time.sleep(max(0.0, t0 + k * 0.001 - time.monotonic()))
                tx.close()

            threads.append(threading.Thread(target=udp_stream, daemon=True))
            import zenoh

            from io_clients.bridges.zenohbridge import default_config

            zsession = zenoh.open(default_config(listen=(), connect=eps["viz"]["locators"]))

            def count(sample):
                samples[0] += 1

            zsession.declare_subscriber(f"rtcosim/{name}/@outputs" if bundle else f"rtcosim/{name}/**", count)
            for t in threads:
                t.start()
        time.sleep(1.0)  # warm-up
        m0, n0, z0 = int(db.stats()["deadline_misses"]), db.tick, samples[0]
        time.sleep(seconds)
        m1, n1, z1 = int(db.stats()["deadline_misses"]), db.tick, samples[0]
        stop.set()
        for t in threads:
            t.join()
        if zsession is not None:
            zsession.close()
        db.stop()
        proc.communicate(timeout=60)
        db.close()
        return m1 - m0, n1 - n0, z1 - z0
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
        if io is not None:
            try:
                io.communicate(timeout=30)
            except subprocess.TimeoutExpired:
                io.kill()
                io.communicate()


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer samples (finishes within a minute)")
    ap.add_argument("--layout", choices=LAYOUTS, default="bench", help=LAYOUT_HELP)
    args = ap.parse_args()
    n = 150 if args.quick else 1000
    zen_seconds = 2.0 if args.quick else 10.0
    fmus = build_test_fmus(ROOT / "build" / "test-fmus")
    with tempfile.TemporaryDirectory(prefix="rtcosim-iobench-") as tmp:
        folder = Path(tmp)
        proc, db, name = start_run(folder, fmus)
        io = None
        try:
            (folder / "bench.yaml").write_text("""endpoints:
  plat: {type: udp, bind: "127.0.0.1:0", receive: {fields: {u: d}}}
  viz: {type: zenoh}
mappings:
  - {signal: i.u, endpoint: plat, direction: in, field: u}
  - {signal: g.y, endpoint: viz, direction: out}
""")
            io = subprocess.Popen([sys.executable, "-m", "io_clients.cli", "io", name, str(folder / "bench.yaml")],
                                  stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                  env={**os.environ, "PYTHONPATH": str(ROOT)})
            from io_clients.bridges import read_status

            deadline = time.monotonic() + 60
            status = []
            while time.monotonic() < deadline and not status:
                status = read_status(name)
                time.sleep(0.05)
            if not status:
                raise SystemExit(f"the bridges did not start: {io.communicate(timeout=5)[1] if io.poll() else ''}")
            eps = {e["name"]: e for e in status[0]["endpoints"]}
            port = int(eps["plat"]["bound"].rpartition(":")[2])
            direct, direct_lost = direct_latency(db, n)
            udp, udp_lost = udp_latency(db, port, n)
            zen, zen_n = zenoh_latency(db, eps["viz"]["locators"], name, zen_seconds)
            canl, can_lost = can_latency(db, folder, n // 2)
        finally:
            try:
                db.stop()
            except rtdb.RtdbError:
                pass
            proc.communicate(timeout=30)
            if io is not None:
                try:
                    io.communicate(timeout=30)
                except subprocess.TimeoutExpired:
                    io.kill()
            db.close()
    vehicle = None
    if VEHICLE.exists():
        # interleaved (alone, with, bundled, then the reverse, ...) so that a change of the
        # machine's load during the benchmark falls on every kind of run alike
        seconds = 6.0 if args.quick else 20.0
        rounds = 1 if args.quick else 3
        kinds = ["alone", "with"] if args.quick else ["alone", "with", "bundled"]
        runs: dict[str, list] = {k: [] for k in kinds}
        with tempfile.TemporaryDirectory(prefix="rtcosim-iobench-") as tmp:
            for r in range(rounds):
                for kind in (kinds if r % 2 == 0 else kinds[::-1]):
                    runs[kind].append(vehicle_misses(Path(tmp), seconds, kind != "alone", bundle=kind == "bundled",
                                                     layout=args.layout))
        vehicle = (seconds, rounds, runs)
    print(f"end-to-end latency, 1 ms ticks in real time, {os.cpu_count()} CPUs shared with other work [us]")
    print("| path | samples | lost | median | p99 | max |")
    print("|---|---|---|---|---|---|")
    rows = [("floor: db.write -> RTDB input, no bridge", direct, direct_lost),
            ("UDP datagram -> RTDB input (seen in a snapshot)", udp, udp_lost),
            ("RTDB output -> zenoh subscriber (loopback)", zen, max(0, zen_n - len(zen))),  # 'lost': unmatched ticks
            ("CAN frame (virtual bus) -> RTDB input", canl, can_lost)]
    for label, vals, lost in rows:
        if vals:
            print(f"| {label} | {len(vals)} | {lost} | {statistics.median(vals):.0f} | {pct(vals, 99):.0f} | "
                  f"{max(vals):.0f} |")
        else:
            print(f"| {label} | 0 | {lost} | - | - | - |")
    if vehicle is None:
        print("vehicle: ssp_configs/vehicle.ssp is missing (run `rtcosim build`); deadline part skipped")
    else:
        seconds, rounds, runs = vehicle
        print(f"\nvehicle at 1 ms in real time, deadline misses per run of {seconds:g} s of wall time, "
              f"{rounds} interleaved round(s), {describe_layout(args.layout)}")
        print("| run | ticks | deadline misses (each run) | total | zenoh samples received |")
        print("|---|---|---|---|---|")
        labels = {"alone": "alone (the machine's own)",
                  "with": "with bridges (UDP 1 kHz in, 10 CAN frames / 10 ms, zenoh 100 signals / tick)",
                  "bundled": "the same, zenoh's 100 signals bundled in one sample per tick"}
        totals = {}
        for kind, rs in runs.items():
            totals[kind] = sum(r[0] for r in rs)
            zs = "-" if kind == "alone" else str(sum(r[2] for r in rs))
            print(f"| {labels[kind]} | {sum(r[1] for r in rs)} | {', '.join(str(r[0]) for r in rs)} | "
                  f"{totals[kind]} | {zs} |")
        if "bundled" in totals:
            print(f"bundled: bridges add deadline misses = {totals['bundled'] - totals['alone']}")
        ratio = (totals["with"] + 1) / (totals["alone"] + 1)
        print(f"(with bridges / alone, +1 each: {ratio:.2f})")
    print(f"UDP datagram -> RTDB input latency median = {statistics.median(udp) / 1000:.2f} ms "
          f"(p99 {pct(udp, 99) / 1000:.2f} ms)")
    if vehicle is None:
        print("headline: bridges add deadline misses = n/a (ssp_configs/vehicle.ssp missing: rtcosim build)")
    else:
        print(f"headline: bridges add deadline misses = {totals['with'] - totals['alone']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
