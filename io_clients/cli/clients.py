"""Client commands: reach a running system only through its shared-memory database.

    rtcosim signals [--watch] [PATTERN]     rtcosim get NAME      rtcosim set NAME VALUE
    rtcosim override NAME VALUE             rtcosim release NAME  rtcosim stats
    rtcosim events                          rtcosim pause | resume | step [N] | stop | rtf F

``--system NAME`` picks the system; without it the only running system is used.
Run-control commands take effect at the next tick boundary and show in ``events``.
"""
from __future__ import annotations

import fnmatch
import json
import sys
import time

from rtdb.errors import RtdbError
from rtdb import attach, list_systems


def _open(args):
    name = args.system
    if not name:
        running = list_systems()
        if not running:
            raise RtdbError("no system is running; start one with `rtcosim run SYSTEM`")
        if len(running) > 1:
            raise RtdbError(f"several systems are running ({', '.join(running)}); choose one with --system")
        name = running[0]
    db = attach(name)
    from rtdb.cpus import keep_off_realtime

    keep_off_realtime(db)  # a watching or recording client never lands on a real-time worker's core
    return db


def _fmt(value) -> str:
    if isinstance(value, float):
        return f"{value:.10g}"
    if isinstance(value, str):  # quoted, so an empty or blank-edged String shows
        return json.dumps(value, ensure_ascii=False)
    return str(value)


def _cmd_signals(args) -> int:
    with _open(args) as db:
        chosen = [s for s in db.catalog.published if not args.pattern or fnmatch.fnmatchcase(s.name, args.pattern)]
        if args.pattern and not chosen:
            raise RtdbError(f"system '{db.name}' has no signal matching '{args.pattern}'")
        while True:
            snap = db.snapshot()
            forced = snap.overrides()  # the flags of the same tick as the values
            lines = [f"system {db.name}  tick {snap.tick}  t={snap.time:.6f} s  state {db.state}"]
            for s in chosen:
                mark = "  [override]" if s.name in forced else ""
                unit = f" {s.unit}" if s.unit else ""
                lines.append(f"  {s.name:<40} {_fmt(snap[s.name]):>16}{unit:<8} {s.causality}{mark}")
            if args.watch:
                sys.stdout.write("\x1b[H\x1b[2J" + "\n".join(lines) + "\n")
                sys.stdout.flush()
                time.sleep(args.interval)
                if db.state in ("stopped", "failed"):
                    return 0
            else:
                print("\n".join(lines))
                return 0


def _cmd_get(args) -> int:
    with _open(args) as db:
        snap = db.snapshot()
        for name in args.names:
            mark = "  [override]" if snap.forced(name) else ""
            print(f"{name} = {_fmt(snap[name])}{mark}")
    return 0


def _cmd_set(args) -> int:
    with _open(args) as db:
        db.write(args.name, args.value)
        print(f"{args.name} <- {args.value} (at the next tick boundary)")
    return 0


def _cmd_override(args) -> int:
    with _open(args) as db:
        db.override(args.name, args.value)
        print(f"{args.name} forced to {args.value} until released")
    return 0


def _cmd_release(args) -> int:
    with _open(args) as db:
        db.signal(args.name)
        db.release(args.name)
        print(f"{args.name} released")
    return 0


def _cmd_events(args) -> int:
    with _open(args) as db:
        for ev in db.events():
            value = "" if ev.value is None else f" {_fmt(ev.value)}"
            if ev.kind == "miss":
                value = f" turnaround {ev.value / 1e3:.1f} us"
            elif ev.kind == "misses":
                value = f" {ev.value} more in that chunk (not itemised)"
            print(f"tick {ev.tick:>10}  {ev.kind:<8} {ev.name or '(run)'}{value}")
    return 0


def _cmd_stats(args) -> int:
    from io_clients.cli.system import format_stats

    with _open(args) as db:
        st = db.stats()
        period = int(db.header["period_ns"])
        print(f"system {db.name}: {st['ticks']} ticks, state {db.state}, "
              + (f"real time at {period / 1e3:g} us per tick, {st['deadline_misses']} deadline misses"
                 if period else "as fast as possible"))
        print(format_stats({k: v for k, v in st.items() if isinstance(v, dict)}, realtime=bool(period)))
    return 0


def _control(what):
    def handler(args) -> int:
        with _open(args) as db:
            if what == "step":
                db.step(args.ticks)
                print(f"system {db.name}: {args.ticks} tick(s) more, then paused")
            elif what == "rtf":
                db.set_rtf(args.factor)
                print(f"system {db.name}: real-time factor {args.factor:g} from the next tick"
                      + (" (as fast as possible)" if args.factor == 0 else ""))
            else:
                getattr(db, what)()
                print(f"system {db.name}: {what} at the next tick boundary")
        return 0
    return handler


def _checked(convert, ok, what: str, need: str):
    """An argparse type: ``convert(text)``, then ``ok(value)``, else a one-line usage error."""
    import argparse

    def parse(text: str):
        try:
            value = convert(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not {what}") from None
        if not ok(value):
            raise argparse.ArgumentTypeError(f"{text}: {need}")
        return value
    return parse


_positive_int = _checked(int, lambda n: n >= 1, "a whole number", "give 1 or more ticks")
_factor = _checked(float, lambda f: f >= 0 and f != float("inf"), "a number",
                   "give a finite factor >= 0 (0: as fast as possible)")


def register(sub) -> None:
    def add(name, handler, help_):
        p = sub.add_parser(name, help=help_)
        p.add_argument("--system", help="name of the running system (default: the only one)")
        p.set_defaults(handler=handler)
        return p

    p = add("signals", _cmd_signals, "list the signals of a running system with their values")
    p.add_argument("pattern", nargs="?", help="glob, e.g. 'chassis.*'")
    p.add_argument("--watch", action="store_true", help="refresh until the run ends")
    p.add_argument("--interval", type=float, default=0.2, help="refresh period with --watch [s]")
    p = add("get", _cmd_get, "read signals of a running system")
    p.add_argument("names", nargs="+")
    p = add("set", _cmd_set, "write an input or tunable parameter (takes effect at the next tick)")
    p.add_argument("name")
    p.add_argument("value")
    p = add("override", _cmd_override, "force a signal to a value until released (fault injection)")
    p.add_argument("name")
    p.add_argument("value")
    p = add("release", _cmd_release, "release an override")
    p.add_argument("name")
    add("events", _cmd_events, "writes, overrides, commands and missed deadlines so far, with their ticks")
    add("stats", _cmd_stats, "tick turnaround and per-FMU step cost of a running system")
    add("pause", _control("pause"), "hold a running system at the next tick boundary")
    add("resume", _control("resume"), "go on after a pause")
    p = add("step", _control("step"), "run N ticks (default 1), then pause")
    p.add_argument("ticks", nargs="?", type=_positive_int, default=1)
    add("stop", _control("stop"), "end a running system cleanly at the next tick boundary")
    p = add("rtf", _control("rtf"), "change the real-time factor of a running system (0: as fast as possible)")
    p.add_argument("factor", type=_factor)
