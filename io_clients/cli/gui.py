"""``rtcosim gui [SYSTEM]``: the operator's web page on a local server (io_clients/gui)."""
from __future__ import annotations

import os

from orchestrator.errors import ConfigError


def _cmd_gui(args) -> int:
    try:
        from io_clients.gui.server import GuiConfig, GuiError, serve
    except ImportError as exc:  # starlette/uvicorn missing from a partial install
        raise ConfigError(f"rtcosim gui needs {exc.name}: pip install -e . (it is a dependency)") from None
    if args.ssp_folder and not os.path.isdir(args.ssp_folder):
        raise ConfigError(f"--ssp-folder {args.ssp_folder}: no such folder")
    if args.io_folder and not os.path.isdir(args.io_folder):
        raise ConfigError(f"--io-folder {args.io_folder}: no such folder")
    if not 0 <= args.port <= 65535:
        raise ConfigError(f"--port {args.port}: give 0 (any free port) to 65535")
    if args.token is not None and len(args.token) < 8:
        raise ConfigError("--token: give at least 8 characters")
    if args.rate <= 0 or args.rate > 200:
        raise ConfigError(f"--rate {args.rate}: give 1 to 200 updates per second")
    config = GuiConfig(host=args.host, port=args.port, token=args.token, system=args.system,
                       ssp_folder=os.path.abspath(args.ssp_folder) if args.ssp_folder else None, rate=args.rate,
                       recordings=os.path.abspath(args.recordings),
                       io_folder=os.path.abspath(args.io_folder) if args.io_folder else None)
    if os.path.exists(config.recordings) and not os.path.isdir(config.recordings):
        raise ConfigError(f"--recordings {args.recordings}: not a folder")
    try:
        serve(config)
    except GuiError as exc:
        raise ConfigError(str(exc)) from None
    except KeyboardInterrupt:
        pass
    return 0


def register(sub) -> None:
    p = sub.add_parser("gui", help="the operator's web page: watch, plot, poke and run-control running systems")
    p.add_argument("system", nargs="?", help="the running system to open first (the page lists them all)")
    p.add_argument("--host", default="127.0.0.1",
                   help="address to listen on (default 127.0.0.1; any other needs the printed token)")
    p.add_argument("--port", type=int, default=0, help="port (default 0: any free one; the URL is printed)")
    p.add_argument("--token", help="require this token on every request also on loopback (default: a random "
                   "one when --host is not a loopback address)")
    p.add_argument("--ssp-folder", metavar="DIR", help="let the page start the .ssp/.ssd files of DIR (only those)")
    p.add_argument("--recordings", metavar="DIR", default="recordings",
                   help="the folder the page records into and plays and compares from (default ./recordings; "
                   "made on the first recording)")
    p.add_argument("--io-folder", metavar="DIR", help="where the I/O view reads and saves mapping files (default: "
                   "the folder of the system's file)")
    p.add_argument("--rate", type=float, default=30.0, help="live updates per second (default 30)")
    p.set_defaults(handler=_cmd_gui)
