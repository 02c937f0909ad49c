"""``rtcosim foxglove [SYSTEM]``: a running system live in Foxglove (io_clients/foxglove)."""
from __future__ import annotations

import sys

from orchestrator.errors import ConfigError
from rtdb import attach, list_systems
from rtdb.errors import RtdbError


def _cmd_foxglove(args) -> int:
    from io_clients.foxglove import LiveConfig

    if not 0 <= args.port <= 65535:
        raise ConfigError(f"--port {args.port}: give 0 (any free port) to 65535")
    if args.every < 1:
        raise ConfigError(f"--every {args.every}: give a whole number of ticks >= 1")
    if args.backlog < 1:
        raise ConfigError(f"--backlog {args.backlog}: give a number of messages >= 1")
    name = args.system
    if not name:
        running = list_systems()
        if not running:
            raise RtdbError("no system is running; start one with `rtcosim run SYSTEM`")
        if len(running) > 1:
            raise RtdbError(f"several systems are running ({', '.join(running)}); name one: rtcosim foxglove NAME")
        name = running[0]
    config = LiveConfig(host=args.host, port=args.port, allow_writes=args.allow_writes,
                        signals=tuple(p for spec in (args.signals or ()) for p in spec.split(",") if p),
                        every=args.every, backlog=args.backlog)
    from rtdb.cpus import keep_off_realtime

    with attach(name) as db:
        placed = keep_off_realtime(db)  # before the server's threads start
        return _serve(db, name, config, args, placed)


def _serve(db, name, config, args, placed) -> int:
    from io_clients.foxglove import LiveServer, is_loopback

    with LiveServer(db, config) as live:
        print(f"rtcosim foxglove: {live.url}", flush=True)
        print(f"  system '{name}': channel /signals ({len(live.group.signals)} signals, every "
              f"{'tick' if live.every == 1 else f'{live.every}th tick'}) and /rtcosim/events; writes "
              f"{'allowed (/rtcosim/set, parameters)' if args.allow_writes else 'off (--allow-writes)'}; "
              "open it in Foxglove: Open connection > Foxglove WebSocket", flush=True)
        if placed:
            print(f"  {placed}", flush=True)
        if not is_loopback(args.host):
            print(f"warning: serving on {args.host}: anyone who reaches port {live.port} sees every signal"
                  + (" and can set the writable ones" if args.allow_writes else ""), file=sys.stderr, flush=True)
        reason = live.serve()
        print(f"rtcosim foxglove: {reason}; sent {live.ticks_sent} ticks, {live.ticks_lost} lost, "
              f"{live.writes} writes, {live.refusals} refused", flush=True)
    return 0


def register(sub) -> None:
    p = sub.add_parser("foxglove", help="serve a running system live to Foxglove (the recordings' /signals channel)")
    p.add_argument("system", nargs="?", help="the running system (default: the only one running)")
    p.add_argument("--host", default="127.0.0.1",
                   help="address to listen on (default 127.0.0.1; another one serves everyone who reaches it)")
    p.add_argument("--port", type=int, default=8765, help="port (default 8765, Foxglove's; 0: any free one)")
    p.add_argument("--allow-writes", action="store_true",
                   help="let clients set writable signals (publish on /rtcosim/set, or set parameters)")
    p.add_argument("--signals", action="append", metavar="PATTERN",
                   help="serve only the signals matching these globs (repeatable or comma-separated)")
    p.add_argument("--every", type=int, default=1, metavar="K", help="send every K-th tick (default 1: all)")
    p.add_argument("--backlog", type=int, default=1024, metavar="N",
                   help="messages queued per client; a slow client loses its oldest (default 1024)")
    p.set_defaults(handler=_cmd_foxglove)
