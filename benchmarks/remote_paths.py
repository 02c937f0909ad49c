"""Which zenoh path a remote worker's step should take: round trips of one small message.

A server process and a client process on tcp/127.0.0.1 (rtcosim's zenoh defaults: peer
mode, scouting off, shared memory off), one 44-byte message (a one-input step request)
there and back, measured by the client. Variants:

  query/reply, callback  the server answers in zenoh's thread (a Python callback)
  query/reply, channel   the server's main thread takes the query from zenoh's FIFO channel
  put/sub, channel       a put answered by a put; both main threads wait in the channel
                         (what engine/remote.py does)
  put/sub, callback      the same, the server answering in zenoh's thread
  ... express            publishers/queriers with express=True, congestion control BLOCK,
                         priority REAL_TIME
  ... no batching        transport/link/tx/queue/batching/enabled false on both sides

Each figure is the median (and p99) over N round trips in fresh processes; the headline
is the path the remote worker uses against query/reply, as a ratio.

    python benchmarks/remote_paths.py [--quick]
"""
from __future__ import annotations

import argparse
import socket
import statistics
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

SERVER = r'''
import os, sys
sys.path.insert(0, sys.argv[4])
import zenoh
from orchestrator.engine.remote import session_config
mode, host, cfg = sys.argv[1], sys.argv[2], sys.argv[3]
c = session_config(listen=[host])
if cfg == "nobatch":
    c.insert_json5("transport/link/tx/queue/batching/enabled", "false")
s = zenoh.open(c)
x = "x" in mode
kw = dict(express=True, priority=zenoh.Priority.REAL_TIME, congestion_control=zenoh.CongestionControl.BLOCK) if x else {}
if mode.startswith("q"):
    if "cb" in mode:
        def on(q):
            q.reply(q.key_expr, q.payload.to_bytes(), **({"express": True} if x else {}))
            q.drop()
        qq = s.declare_queryable("bench/echo", on)
        print("ready", flush=True)
        sys.stdin.read()
        os._exit(0)
    qq = s.declare_queryable("bench/echo")
    print("ready", flush=True)
    while True:
        q = qq.recv()
        q.reply(q.key_expr, q.payload.to_bytes())
        q.drop()
pub = s.declare_publisher("bench/pong", **kw)
if "cb" in mode:
    sub = s.declare_subscriber("bench/ping", lambda smp: pub.put(smp.payload.to_bytes()))
    print("ready", flush=True)
    sys.stdin.read()
    os._exit(0)
sub = s.declare_subscriber("bench/ping")
print("ready", flush=True)
while True:
    pub.put(sub.recv().payload.to_bytes())
'''

CLIENT = r'''
import os, statistics, sys, time
sys.path.insert(0, sys.argv[5])
import zenoh
from orchestrator.engine.remote import session_config
mode, host, cfg, n = sys.argv[1], sys.argv[2], sys.argv[3], int(sys.argv[4])
c = session_config(connect=[host])
if cfg == "nobatch":
    c.insert_json5("transport/link/tx/queue/batching/enabled", "false")
s = zenoh.open(c)
kw = (dict(express=True, priority=zenoh.Priority.REAL_TIME, congestion_control=zenoh.CongestionControl.BLOCK)
      if "x" in mode else {})
payload, lat = bytes(44), []
if mode.startswith("q"):
    q = s.declare_querier("bench/echo", timeout=2.0, **kw)
    while not q.matching_status.matching:
        time.sleep(0.001)
    for _ in range(n):
        t = time.perf_counter_ns()
        q.get(payload=payload).recv()
        lat.append(time.perf_counter_ns() - t)
else:
    sub = s.declare_subscriber("bench/pong")
    pub = s.declare_publisher("bench/ping", **kw)
    while not pub.matching_status.matching:
        time.sleep(0.001)
    time.sleep(0.2)  # the server's publisher learns of our subscriber
    for _ in range(n):
        t = time.perf_counter_ns()
        pub.put(payload)
        sub.recv()
        lat.append(time.perf_counter_ns() - t)
lat.sort()
print(f"{statistics.median(lat) / 1e3:.1f} {lat[int(0.99 * len(lat))] / 1e3:.1f}", flush=True)
os._exit(0)  # no session close: it may wait for the peer
'''

VARIANTS = [("query/reply, callback", "qcb", "default"), ("query/reply, channel", "qch", "default"),
            ("query/reply, callback, express", "qcbx", "default"), ("put/sub, channel", "psch", "default"),
            ("put/sub, callback", "pscb", "default"), ("put/sub, channel, express", "pschx", "default"),
            ("put/sub, channel, no batching", "psch", "nobatch"),
            ("put/sub, channel, express, no batching", "pschx", "nobatch")]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def round_trip(mode: str, cfg: str, n: int) -> tuple[float, float]:
    host = f"tcp/127.0.0.1:{_free_port()}"
    srv = subprocess.Popen([sys.executable, "-c", SERVER, mode, host, cfg, str(ROOT)], stdin=subprocess.PIPE,
                           stdout=subprocess.PIPE, text=True)
    try:
        if srv.stdout.readline().strip() != "ready":
            raise SystemExit(f"echo server ({mode}) did not start")
        out = subprocess.run([sys.executable, "-c", CLIENT, mode, host, cfg, str(n), str(ROOT)], capture_output=True,
                             text=True, timeout=120, check=False)
        if out.returncode != 0 or not out.stdout.strip():
            raise SystemExit(f"client ({mode}) failed: {out.stderr.strip()[-300:]}")
        med, p99 = (float(v) for v in out.stdout.split())
        return med, p99
    finally:
        srv.kill()
        srv.wait()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="fewer round trips and one pass (within 60 s)")
    args = ap.parse_args()
    n, passes = (1000, 1) if args.quick else (3000, 3)
    results: dict[str, list] = {name: [] for name, _m, _c in VARIANTS}
    for _ in range(passes):  # interleaved passes: the machine's load drifts
        for name, mode, cfg in VARIANTS:
            results[name].append(round_trip(mode, cfg, n))
    print(f"{n} round trips x {passes} pass(es), 44-byte payload, tcp/127.0.0.1; median of the passes' medians")
    print(f"{'path':42s} {'median us':>10s} {'p99 us':>8s}")
    med = {}
    for name, _m, _c in VARIANTS:
        med[name] = statistics.median(m for m, _p in results[name])
        print(f"{name:42s} {med[name]:10.1f} {statistics.median(p for _m, p in results[name]):8.1f}")
    ours, query = med["put/sub, channel, express"], med["query/reply, callback"]
    print(f"headline: put/subscribe round trip = {ours:.0f} us ({ours / query:.2f}x query/reply's {query:.0f} us)")


if __name__ == "__main__":
    sys.exit(main())
