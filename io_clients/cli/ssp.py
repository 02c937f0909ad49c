"""``rtcosim ssp new SYS.ssp A.fmu B.fmu [--connect auto] [--force]``: an SSP 2.0 archive from
FMUs (orchestrator.ssp.writer through the public API), for the integrator to edit."""
from __future__ import annotations

import sys


def _cmd_new(args) -> int:
    from orchestrator.api import new_ssp

    report = new_ssp(args.target, args.fmus, connect=args.connect, force=args.force, name=args.name)
    for note in report.notes:
        print(f"note: {note}", file=sys.stderr)
    print(f"wrote {report.path}: {len(report.components)} component(s), {len(report.connections)} connection(s)")
    for name, fmu in report.components:
        print(f"  component {name} <- {fmu}")
    for a, b, c, d in report.connections:
        print(f"  connect {a}.{b} -> {c}.{d}")
    for line in report.unconnected:
        print(f"  left unconnected: {line}")
    return 0


def register(sub) -> None:
    p = sub.add_parser("ssp", help="make SSP files: ssp new SYS.ssp A.fmu B.fmu [--connect auto]")
    ssub = p.add_subparsers(dest="ssp_command", metavar="COMMAND")
    ssub.required = True
    q = ssub.add_parser("new", help="write an SSP 2.0 archive declaring every connector of the FMUs (units from "
                                    "their model descriptions); --connect auto joins inputs to outputs of the same "
                                    "name and type")
    q.add_argument("target", metavar="SYS.ssp")
    q.add_argument("fmus", nargs="+", metavar="[NAME=]FMU", help="the FMUs (a component each; NAME= names it)")
    q.add_argument("--connect", choices=("auto", "none"), default="none",
                   help="auto: connect each input to the one output of another component with its name and type")
    q.add_argument("--name", help="the system's name (default: the file's)")
    q.add_argument("--force", action="store_true", help="replace SYS.ssp if it exists")
    q.set_defaults(handler=_cmd_new)
