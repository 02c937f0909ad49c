"""A remote worker's cost per tick against the same component local.

A two-FMU feedback loop (Integrator <-> Gain, h = 1 ms) runs as fast as possible with
the Gain stepped

  * local, 1 worker:     both FMUs in the coordinating worker (the baseline)
  * local, 2 workers:    the Gain in a second local worker process (shared-memory hand-off)
  * remote, loopback:    the Gain on `rtcosim worker` at tcp/127.0.0.1 (a proxy worker + zenoh)
  * remote, both:        the Gain and the Integrator on that worker (a proxy worker each: they
                         step in parallel, one round trip a tick)
  * remote, netns:       the Gain on `rtcosim worker` in a network namespace over a veth pair
                         (made and removed by this script; skipped where namespaces are not allowed)

Beside them, the machine's floor for the same path, measured in this run: the round trip
of one small zenoh message between two processes over the same link, a put answered by a
put (the path the remote worker uses; query/reply is printed too); and one binary step
request to the worker outside the tick loop (the floor plus the worker's own cost). Each
layout runs repeatedly, each time in a fresh process; the table shows the median of the
runs' mean tick (wall time / ticks) and of their median tick (the tick loop's own
histogram). The headline is the loopback remote worker's extra median tick over the
local baseline, and its ratio to the round trip; the JSON against binary line times
the former and the present encoding of one step in this process. Then the same loop in
real time at 1 ms, local and with the Gain on the loopback worker in turn: deadline
misses and turnaround (a remote step waits for threads that sleep between ticks, on
both hosts, so it costs more than as fast as possible).

    python benchmarks/remote.py [--quick]
"""
from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import os
import shutil
import socket
import statistics
import subprocess
import sys
import time
import uuid
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from tests.fmus.build import build_test_fmus  # noqa: E402 - after the path set-up

H = 1e-3


def _system(fmus: dict, gain_worker=None, gain_host=None, int_host=None):
    from orchestrator.ssp.model import Component, Connection, ParameterValue, SystemStructure

    comps = (Component("i", str(fmus["Integrator"]), parameters=(ParameterValue("x0", "Real", 1.0),), host=int_host),
             Component("g", str(fmus["Gain"]), parameters=(ParameterValue("k", "Real", -0.5),), worker=gain_worker,
                       host=gain_host))
    cons = (Connection("i", "x", "g", "u"), Connection("g", "y", "i", "u"))
    return SystemStructure(name="remotebench", file="remotebench", ssp_version="1.0", components=comps,
                           connections=cons, base_step=H, start_time=0.0, stop_time=1e9)


def _run(fmus, ticks, workers, gain_worker, gain_host, int_host, queue, realtime=False) -> None:
    from orchestrator.plan import build_plan
    from orchestrator.run import RunOptions, run_plan

    plan = build_plan(_system(fmus, gain_worker, gain_host, int_host), stop_time=ticks * H, step=H)
    res = run_plan(plan, RunOptions(workers=workers, name=f"remotebench{os.getpid()}", realtime=realtime))
    if realtime:  # deadline misses, and the turnaround's median, p99 and max
        t = res.stats["tick"]
        queue.put((t["misses"], t["median"], t["p99"], t["max"]))
        return
    # the mean (wall time / ticks) and the median tick (the tick loop's histogram, ~5 % bins, interpolated):
    # on a shared machine a few stalls of milliseconds move the mean, not the median
    queue.put((res.wall_seconds / res.ticks * 1e6, res.stats["tick"]["median"]))


def _measure(fmus, ticks, repeats, workers, gain_worker=None, gain_host=None, int_host=None) -> tuple[float, float]:
    ctx = mp.get_context("spawn")  # no zenoh session in this process before a fork
    out = []
    for _ in range(repeats):
        q = ctx.Queue()
        p = ctx.Process(target=_run, args=(fmus, ticks, workers, gain_worker, gain_host, int_host, q))
        p.start()
        out.append(_result(p, q))
    return statistics.median(m for m, _d in out), statistics.median(d for _m, d in out)


def _realtime(fmus, ticks, gain_host=None) -> tuple:
    """One real-time run at 1 ms (the loop of two, the Gain local or on ``gain_host``):
    (misses, median, p99, max turnaround in us)."""
    ctx = mp.get_context("spawn")
    q = ctx.Queue()
    p = ctx.Process(target=_run, args=(fmus, ticks, 1, None, gain_host, None, q, True))
    p.start()
    return _result(p, q)


def _result(p, q):
    """The child's figure, or SystemExit when it ended without one."""
    import queue as queue_mod

    while True:
        try:
            v = q.get(timeout=0.5)
            p.join()
            return v
        except queue_mod.Empty:
            if not p.is_alive():
                raise SystemExit(f"benchmark child failed (exit code {p.exitcode})")


def _echo_floor(host: str, n: int, kind: str, queue) -> None:
    """Median round trip (us) of a small message to the echo server at ``host``: ``pubsub``
    (a put answered by a put, the path the remote worker uses) or ``query`` (query/reply)."""
    import zenoh

    from orchestrator.engine.remote import _express, session_config

    s = zenoh.open(session_config(connect=[host]))
    payload = bytes(44)  # the size of a one-input step request
    lat = []
    if kind == "query":
        q = s.declare_querier("rtcosim/bench/echo", timeout=2.0)
        while not q.matching_status.matching:
            time.sleep(0.001)
        for _ in range(n):
            t = time.perf_counter_ns()
            r = q.get(payload=payload).recv()
            lat.append(time.perf_counter_ns() - t)
            assert r.ok is not None
    else:
        sub = s.declare_subscriber("rtcosim/bench/pong")
        pub = s.declare_publisher("rtcosim/bench/ping", **_express(zenoh))
        while not pub.matching_status.matching:
            time.sleep(0.001)
        time.sleep(0.2)  # the server's publisher learns of our subscriber
        for _ in range(n):
            t = time.perf_counter_ns()
            pub.put(payload)
            sub.recv()
            lat.append(time.perf_counter_ns() - t)
    queue.put(statistics.median(lat) / 1e3)
    queue.close()
    queue.join_thread()
    os._exit(0)  # no session close: it may wait for the peer


def _bare_requests(host: str, fmu: str, n: int, queue) -> None:
    """Median time (us) of one binary step request to the worker at ``host`` outside the
    tick loop: the floor plus the worker's own cost (its main thread, the FMI calls)."""
    import struct

    from orchestrator.engine.remote import _STEP, RemoteLink, fmu_sha256

    link = RemoteLink(host, ["g"], timeout=5.0)
    link.call({"op": "open", "id": "0", "name": "g", "fmu": os.path.basename(fmu), "sha256": fmu_sha256(fmu),
               "guid": ""}, init=True)
    link.call({"op": "init", "id": "0", "start": 0.0, "stop": None, "tolerance": None, "values": []}, init=True)
    link.call({"op": "exit_init", "id": "0"}, init=True)
    link.call({"op": "layout", "id": "0", "sets": [[0, [1]]], "gets": [[0, [3]]]}, init=True)
    lat = []
    for k in range(n):
        t = time.perf_counter_ns()
        seq = link.next_seq()
        link.exchange(_STEP.pack(83, seq, 0, k * H, H) + struct.pack("<d", 0.5), seq)
        lat.append(time.perf_counter_ns() - t)
    link.call({"op": "close", "id": "0"}, init=True)
    link.close()
    queue.put(statistics.median(lat) / 1e3)


def _bare(host: str, fmu: str, n: int) -> float:
    ctx = mp.get_context("spawn")
    q = ctx.Queue()
    p = ctx.Process(target=_bare_requests, args=(host, fmu, n, q))
    p.start()
    return _result(p, q)


ECHO_SERVER = """
import sys, time, zenoh
sys.path.insert(0, {root!r})
from orchestrator.engine.remote import _express, session_config
s = zenoh.open(session_config(listen=[{host!r}]))
def on(q):
    q.reply(q.key_expr, q.payload.to_bytes()); q.drop()
qq = s.declare_queryable("rtcosim/bench/echo", on)
pub = s.declare_publisher("rtcosim/bench/pong", **_express(zenoh))
sub = s.declare_subscriber("rtcosim/bench/ping")
print("ready", flush=True)
while True:  # as the worker: its main thread waits in zenoh's channel and answers
    pub.put(sub.recv().payload.to_bytes())
"""


def _floor(host: str, n: int, netns: str | None = None, kind: str = "pubsub") -> float:
    cmd = [sys.executable, "-c", ECHO_SERVER.format(root=str(ROOT), host=host)]
    if netns:
        cmd = ["ip", "netns", "exec", netns] + cmd
    server = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, text=True)
    try:
        assert server.stdout.readline().strip() == "ready"
        ctx = mp.get_context("spawn")
        q = ctx.Queue()
        p = ctx.Process(target=_echo_floor, args=(host, n, kind, q))
        p.start()
        return _result(p, q)
    finally:
        server.kill()
        server.wait()


class _Worker:
    def __init__(self, host: str, fmus_dir: Path, netns: str | None = None):
        cmd = [sys.executable, "-m", "io_clients.cli", "worker", "--listen", host, "--fmus", str(fmus_dir)]
        if netns:
            cmd = ["ip", "netns", "exec", netns] + cmd
        env = {**os.environ, "PYTHONPATH": str(ROOT)}
        self.proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True, env=env)
        assert "listening" in self.proc.stdout.readline()
        self.proc.stdout.close()  # its per-run log lines are not needed here (the worker goes on without)

    def stop(self):
        self.proc.terminate()
        self.proc.wait(timeout=10)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _netns():
    """(namespace, address, cleanup) of a veth-connected namespace, or None."""
    if shutil.which("ip") is None:
        return None
    tag = uuid.uuid4().hex[:6]
    ns, a, b = f"rtb{tag}", f"rtb{tag}a", f"rtb{tag}b"
    net = f"10.{200 + int(tag[0], 16)}.{int(tag[1:3], 16) % 250 + 2}"

    def ip(*args):
        return subprocess.run(["ip", *args], capture_output=True, check=False).returncode == 0

    def cleanup():
        ip("link", "del", a)
        ip("netns", "del", ns)
    if not ip("netns", "add", ns):
        return None
    ok = all(ip(*c) for c in (["link", "add", a, "type", "veth", "peer", "name", b], ["link", "set", b, "netns", ns],
                              ["addr", "add", f"{net}.1/24", "dev", a], ["link", "set", a, "up"],
                              ["netns", "exec", ns, "ip", "addr", "add", f"{net}.2/24", "dev", b],
                              ["netns", "exec", ns, "ip", "link", "set", b, "up"],
                              ["netns", "exec", ns, "ip", "link", "set", "lo", "up"]))
    if not ok:
        cleanup()
        return None
    return ns, f"{net}.2", cleanup


def _codec_costs(n: int = 20000) -> tuple[float, float]:
    """Per step (us), in this process: the former JSON request and reply (encode and decode
    both ways, one input and one output) against the binary header and values."""
    import struct

    from orchestrator.engine.remote import _DONE, _STEP

    def per(fn):
        t = time.perf_counter_ns()
        for k in range(n):
            fn(k)
        return (time.perf_counter_ns() - t) / n / 1e3

    def as_json(k):
        req = json.dumps({"op": "step", "id": "0", "t": k * H, "h": H, "sets": [[0, [1], [0.5 + k]]],
                          "gets": [[0, [3]]], "run": "abcdef012345"}, separators=(",", ":"))
        m = json.loads(req)
        rep = json.dumps({"st": "ok", "out": [[-0.25 * m["sets"][0][2][0]]]}, separators=(",", ":"))
        return json.loads(rep)["out"][0][0]

    def as_binary(k):
        req = _STEP.pack(83, k, 0, k * H, H) + struct.pack("<d", 0.5 + k)
        _STEP.unpack_from(req)
        rep = _DONE.pack(82, 0, k, k * H + H) + struct.pack("<d", -0.25)
        return _DONE.unpack_from(rep)[2]
    return per(as_json), per(as_binary)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="fewer ticks and repeats (finishes within 60 s)")
    args = ap.parse_args()
    ticks, repeats, echoes = (1000, 1, 500) if args.quick else (5000, 3, 3000)
    fmus_dir = ROOT / "build" / "test-fmus"
    fmus = {k: str(v) for k, v in build_test_fmus(fmus_dir).items()}
    rows = []
    local1, local1_med = _measure(fmus, ticks, repeats, 1)
    rows.append(("local, 1 worker", (local1, local1_med), None))
    rows.append(("local, 2 workers (g in worker 2)", _measure(fmus, ticks, repeats, 2, gain_worker=2), None))
    loop_host = f"tcp/127.0.0.1:{_free_port()}"
    w = _Worker(loop_host, fmus_dir)
    try:
        loop = _measure(fmus, ticks, repeats, 1, gain_host=loop_host)
        both = _measure(fmus, ticks, repeats, 1, gain_host=loop_host, int_host=loop_host)
        bare = _bare(loop_host, fmus["Gain"], echoes)
        # in real time at 1 kHz, local and remote in turn (the machine's load falls on both alike)
        rt_ticks = 2000 if args.quick else 10000
        rt_rows = []
        for _ in range(1 if args.quick else 2):
            rt_rows.append(("local", _realtime(fmus, rt_ticks)))
            rt_rows.append(("remote, loopback", _realtime(fmus, rt_ticks, gain_host=loop_host)))
    finally:
        w.stop()
    floor_host = f"tcp/127.0.0.1:{_free_port()}"
    loop_floor = _floor(floor_host, echoes)
    query_floor = _floor(f"tcp/127.0.0.1:{_free_port()}", echoes, kind="query")
    rows.append(("remote, loopback", loop, loop_floor))
    rows.append(("remote, loopback, i and g both", both, loop_floor))
    ns = _netns()
    if ns is not None:
        name, addr, cleanup = ns
        try:
            host = f"tcp/{addr}:7447"
            w = _Worker(host, fmus_dir, netns=name)
            try:
                rows.append(("remote, netns veth", _measure(fmus, ticks, repeats, 1, gain_host=host),
                             _floor(f"tcp/{addr}:7448", echoes, netns=name)))
                ns_bare = _bare(host, fmus["Gain"], echoes)
            finally:
                w.stop()
        finally:
            cleanup()
    else:
        print("(network namespaces not allowed here: no netns row)")
    print(f"{ticks} ticks x {repeats} run(s), h = 1 ms, as fast as possible; median us per tick")
    print(f"{'layout':36s} {'mean us/tick':>12s} {'median tick':>12s} {'extra (median)':>15s} "
          f"{'zenoh RTT floor':>16s} {'extra/floor':>12s}")
    for name, (us, med), floor in rows:
        extra = med - local1_med
        fl = f"{floor:16.1f}" if floor else f"{'':16s}"
        ratio = f"{extra / floor:12.2f}" if floor else f"{'':12s}"
        print(f"{name:36s} {us:12.1f} {med:12.1f} {extra:15.1f} {fl} {ratio}")
    print(f"one step request to the worker outside the tick loop: {bare:.1f} us over loopback "
          f"(floor {loop_floor:.1f})" + (f", {ns_bare:.1f} us over the veth link" if ns is not None else ""))
    print(f"zenoh round trip by query/reply instead of put/subscribe: {query_floor:.1f} us over loopback")
    print(f"\nin real time at 1 ms ({rt_ticks} ticks a run, local and remote in turn): deadline misses and "
          "tick turnaround [us]")
    print(f"{'run':20s} {'misses':>7s} {'median':>8s} {'p99':>8s} {'max':>9s}")
    for name, (misses, med, p99, mx) in rt_rows:
        print(f"{name:20s} {misses:7d} {med:8.1f} {p99:8.1f} {mx:9.1f}")
    rt_local = sum(r[1][0] for r in rt_rows if r[0] == "local")
    rt_remote = sum(r[1][0] for r in rt_rows if r[0] != "local")
    print(f"a remote worker at 1 kHz in real time adds deadline misses = {rt_remote - rt_local} "
          f"({rt_remote} against {rt_local} local)")
    js, binary = _codec_costs()
    print(f"encoding and decoding one step's request and reply: JSON {js:.1f} us, binary {binary:.1f} us")
    print(json.dumps({n: [round(u, 2), round(d, 2)] for n, (u, d), _f in rows}))
    print(f"headline: remote worker cost per tick = {loop[1] - local1_med:.0f} us (median tick over loopback, "
          f"{(loop[1] - local1_med) / loop_floor:.2f}x the put/subscribe round trip; mean {loop[0] - local1:.0f} us)")


if __name__ == "__main__":
    main()
