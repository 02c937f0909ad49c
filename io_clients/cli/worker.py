"""rtcosim worker: host components of a run started on another machine.

    rtcosim worker --listen tcp/10.0.0.2:7447 [--fmus DIR] [--zenoh-config FILE.json5]
"""
from __future__ import annotations

import argparse


def _cmd_worker(args) -> int:
    from orchestrator.api import serve_worker

    try:
        serve_worker(args.listen, fmus_dir=args.fmus, config_file=args.zenoh_config)
    except KeyboardInterrupt:
        return 0
    return 0


def register(sub) -> None:
    p = sub.add_parser("worker", help="host the components a run on another machine assigns to this one (zenoh)",
                       description="Serve as a remote worker: the coordinator's `rtcosim run --remote COMP=HOST` (or "
                                   "the SSP annotation rt:Component host=\"...\") steps those components here, tick "
                                   "by tick. FMUs come from --fmus and must be byte-identical (sha256) to the "
                                   "coordinator's.")
    p.add_argument("--listen", required=True, metavar="ENDPOINT",
                   help="zenoh endpoint to listen on, e.g. tcp/10.0.0.2:7447 (HOST[:PORT] means tcp, port 7447)")
    p.add_argument("--fmus", default=".", metavar="DIR",
                   help="folder with this host's copies of the FMUs, found by file name (default: .)")
    p.add_argument("--zenoh-config", metavar="FILE.json5",
                   help="zenoh's own configuration instead of the defaults (TLS, mTLS, access control); "
                        "it listens on --listen")
    p.set_defaults(handler=_cmd_worker)


__all__ = ["argparse", "register"]
