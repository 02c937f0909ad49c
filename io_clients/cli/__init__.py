"""The ``rtcosim`` command line. Every command module registers its sub-commands with
``register(subparsers)``; handlers return an exit code. Errors the user can cause
(RtcosimError) are printed as one line, ``error: ...``, never as a traceback."""
from __future__ import annotations

import argparse
import importlib
import os
import sys

from orchestrator.errors import RtcosimError, ValidationError

COMMAND_MODULES = ["io_clients.cli.system", "io_clients.cli.clients", "io_clients.cli.data",
                   "io_clients.cli.recording", "io_clients.cli.io", "io_clients.cli.gui",
                   "io_clients.cli.foxglove", "io_clients.cli.ssp", "io_clients.cli.sweep", "io_clients.cli.worker",
                   "io_clients.cli.doctor"]


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="rtcosim", description="Real-time FMI co-simulation of SSP systems.")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for name in COMMAND_MODULES:
        try:
            module = importlib.import_module(name)
        except ModuleNotFoundError as exc:
            if exc.name == name:
                continue
            raise
        module.register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.handler(args) or 0)
    except ValidationError as exc:
        for problem in exc.problems:
            print(f"error: {problem}", file=sys.stderr)
        return exc.exit_code
    except RtcosimError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        return 0
    except OSError as exc:  # a file the user named could not be read or written
        print(f"error: {exc.filename or ''}{': ' if exc.filename else ''}{exc.strerror or exc}", file=sys.stderr)
        return 1
    except Exception as exc:  # a bug: one line, the traceback only on request
        if os.environ.get("RTCOSIM_DEBUG"):
            raise
        print(f"error: internal error ({type(exc).__name__}: {exc}); rerun with RTCOSIM_DEBUG=1 for the "
              "traceback and report it", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
