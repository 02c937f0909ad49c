"""Bridge commands: the bench's interfaces (UDP, CAN, zenoh) attached to a running system.

    rtcosim io SYSTEM bench.yaml [--zenoh-config FILE] [--wait S]   until the run stops (Ctrl-C: stop them)
    rtcosim io status [--system NAME]        each endpoint's rates, last packet age, stale and bad counts
                                             (from the RTDB, where every bridge publishes them)
    rtcosim io check bench.yaml [--system NAME]   every problem of a mapping file (and against a running system)

``rtcosim run SYSTEM --io bench.yaml`` starts ``rtcosim io`` as a child process with the
run and stops it with the run.
"""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

from io_clients.bridges.errors import BridgeError
from rtdb.errors import RtdbError

__all__ = ["register", "start_with_run"]


def _attach(name: str, wait: float):
    import rtdb

    deadline = time.monotonic() + wait
    while True:
        try:
            db = rtdb.attach(name)
            if db.state in ("running", "paused") or time.monotonic() > deadline:
                return db
            db.close()
        except RtdbError:
            if time.monotonic() > deadline:
                raise
        time.sleep(0.02)


def _describe(ep) -> str:
    info = ep.stats.info
    where = info.get("bound") or info.get("channel") or ", ".join(info.get("locators", ())) or ""
    return f"{ep.name} ({ep.kind}{', ' + where if where else ''})"


def _cmd_run(args) -> int:
    from io_clients.bridges import Bridge, load_mapping

    import logging

    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(logging.Formatter("note: %(message)s"))  # stale inputs, bad packets (first 10)
    logging.getLogger("rtcosim.io").addHandler(handler)
    logging.getLogger("rtcosim.io").setLevel(logging.INFO)
    bench = load_mapping(args.mapping)  # the file's own problems first, before attaching
    db = _attach(args.target, args.wait)
    bridge = None

    def on_term(signum, frame):
        raise KeyboardInterrupt

    old = signal.signal(signal.SIGTERM, on_term)
    why = None
    try:
        from rtdb.cpus import keep_off_realtime

        placed = keep_off_realtime(db)  # before the bridges' threads start
        try:
            try:
                bridge = Bridge(db, bench, zenoh_config=args.zenoh_config)
                bridge.command = "rtcosim io"  # SIGTERM stops it cleanly (the GUI's apply relies on it)
                bridge.start()
            except BridgeError:
                if args.stop_run_on_error:
                    try:
                        db.stop()
                    except RtdbError:
                        pass
                raise
            print(f"bridges of {args.mapping} attached to '{db.name}': "
                  + ", ".join(_describe(ep) for ep in bridge.endpoints.values())
                  + (f" ({placed})" if placed else ""), file=sys.stderr, flush=True)
            why = bridge.wait()
        except KeyboardInterrupt:  # Ctrl-C or SIGTERM: stop the bridges cleanly, leave the run alone
            why = "interrupted"
            if bridge is None:
                print("bridges stopped (interrupted)", file=sys.stderr)
                return 0
        bridge.close()
        for ep in bridge.endpoints.values():
            st = ep.stats
            print(f"  {ep.name:<16} rx {st.rx}  tx {st.tx}  bad {st.bad}  dropped {st.dropped}  "
                  f"refused {st.refused}  stale {st.stale}", file=sys.stderr)
        for err in bridge.errors:
            print(f"note: {err}", file=sys.stderr)
        print(f"bridges stopped ({'the run ' + why if why in ('stopped', 'failed') else why})", file=sys.stderr)
        return 0
    finally:
        signal.signal(signal.SIGTERM, old)
        if bridge is not None:
            bridge.close()
        db.close()


def _age(v) -> str:
    return "-" if v is None else f"{v:.3f} s"


def _cmd_status(args) -> int:
    from io_clients.bridges import read_status

    found = read_status(args.system)
    if not found:
        raise BridgeError("no bridges are running" + (f" for system '{args.system}'" if args.system else "")
                          + "; start them with `rtcosim io SYSTEM bench.yaml` or `rtcosim run SYSTEM --io bench.yaml`")
    for st in found:
        print(f"system {st['system']}  tick {st['tick']}  state {st['state']}  bridges of {st['mapping']} "
              f"(pid {st['pid']})")
        print(f"  {'endpoint':<16} {'type':<6} {'rate [Hz]':>10} {'rx/s':>8} {'tx/s':>8} {'rx':>8} {'tx':>8} "
              f"{'last rx':>10} {'stale':>5} {'bad':>5} {'dropped':>7}  where")
        for ep in st["endpoints"]:
            rates = ",".join(f"{r:g}" for r in ep["rates_hz"]) or "-"
            where = ep.get("bound") or ep.get("send_to") or ep.get("channel") or ",".join(ep.get("locators", []))
            print(f"  {ep['name']:<16} {ep['type']:<6} {rates:>10} {ep.get('rx_hz', 0):>8.1f} "
                  f"{ep.get('tx_hz', 0):>8.1f} {ep['rx']:>8} {ep['tx']:>8} "
                  f"{_age(ep['last_rx_age']):>10} {ep['stale_count']:>5} {ep['bad']:>5} {ep['dropped']:>7}  {where}"
                  + (f"\n  {'':<16} stale now: {', '.join(ep['stale'])}" if ep["stale"] else "")
                  + (f"\n  {'':<16} last bad: {ep['last_bad']}" if ep.get("last_bad") else ""))
    return 0


def _cmd_check(args) -> int:
    from io_clients.bridges import load_mapping, resolve

    bench = load_mapping(args.mapping)
    if args.system:
        db = _attach(args.system, 0)
        try:
            routes = resolve(bench, db.catalog)
        finally:
            db.close()
        print(f"{args.mapping}: valid for system '{args.system}' ({len(routes)} routes)")
    else:
        print(f"{args.mapping}: valid ({len(bench.endpoints)} endpoints, {len(bench.mappings)} routes); "
              "give --system NAME to check it against a running system")
    return 0


def _cmd_io(args) -> int:
    if args.target == "status":
        if args.mapping:
            args.system = args.system or args.mapping
        return _cmd_status(args)
    if args.target == "check":
        if not args.mapping:
            raise BridgeError("rtcosim io check: name the mapping file (rtcosim io check bench.yaml)")
        return _cmd_check(args)
    if not args.mapping:
        raise BridgeError(f"rtcosim io {args.target}: name the mapping file too (rtcosim io SYSTEM bench.yaml)")
    return _cmd_run(args)


class _WithRun:
    """The bridges of ``rtcosim run --io``: a child ``rtcosim io`` attaching by the run's name."""

    def __init__(self, mapping: str, name: str, *, rtdb: bool = True, plan=None):
        from io_clients.bridges import load_mapping, resolve

        if not rtdb:
            raise BridgeError("--io needs the run's database; drop --no-rtdb")
        bench = load_mapping(mapping)  # the file's own problems stop the run before it starts
        if plan is not None:  # and so do its problems against the system (signals, units, rates)
            from orchestrator.api import catalog_of

            resolve(bench, catalog_of(plan))
        self.proc = subprocess.Popen([sys.executable, "-m", "io_clients.cli", "io", name, mapping, "--wait", "120",
                                      "--stop-run-on-error"], stdin=subprocess.DEVNULL,
                                     env={**os.environ, "PYTHONPATH": os.pathsep.join(p for p in sys.path if p)})

    def finish(self) -> None:
        """After the run: the child ends by itself when the run stops; make sure of it."""
        try:
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()


def start_with_run(mapping: str, name: str, *, rtdb: bool = True, plan=None) -> _WithRun:
    return _WithRun(mapping, name, rtdb=rtdb, plan=plan)


def register(sub) -> None:
    p = sub.add_parser("io", help="attach the bench's UDP, CAN and zenoh bridges of a mapping file to a running "
                                  "system (`io status`: their counters; `io check FILE`: check a mapping)")
    p.add_argument("target", metavar="SYSTEM|status|check", help="name of the running system, or status, or check")
    p.add_argument("mapping", nargs="?", metavar="bench.yaml", help="the mapping file (YAML or JSON)")
    p.add_argument("--system", help="with status or check: the running system")
    p.add_argument("--zenoh-config", metavar="FILE.json5",
                   help="zenoh's own configuration for every zenoh endpoint (default: peer on loopback only, "
                        "no multicast scouting, no shared memory)")
    p.add_argument("--wait", type=float, default=0.0, metavar="S",
                   help="wait up to S seconds for the system to start running (default: it must be running)")
    p.add_argument("--stop-run-on-error", action="store_true", help=__import__("argparse").SUPPRESS)
    p.set_defaults(handler=_cmd_io)
