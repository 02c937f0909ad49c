"""The bench operator's web page: a Starlette app served by uvicorn.

It reaches running systems only through the RTDB (``rtdb.list_systems``/``rtdb.attach``)
and starts one only from an SSP file of a configured folder, as a child ``rtcosim run``.

HTTP (JSON; every error is ``{"error": "one line"}`` with status 4xx/5xx, never a
traceback):

    GET  /api/systems                       running systems (and startable files)
    GET  /api/systems/NAME                  catalog: components, signals, base step
    GET  /api/systems/NAME/snapshot         one tick: tick, time, state, values, forced
    GET  /api/systems/NAME/stats            turnaround and per-FMU step-cost percentiles
    GET  /api/systems/NAME/events           the logged writes and commands
    POST /api/systems/NAME/write|override   {"signal": S, "value": V}
    POST /api/systems/NAME/release          {"signal": S}
    POST /api/systems/NAME/control          {"command": pause|resume|step|stop|rtf, "n": N, "rtf": F}
    POST /api/start                         {"file": F, "name": N} (F: a file of --ssp-folder)
    GET|POST /api/recordings[/start|stop|play|compare]   recordings of --recordings DIR (recordings.py)
    /api/systems/NAME/io...                 the I/O view's mapping editor and health (gui/iopage.py)
    WS   /ws/NAME?client=ID                 pushes {"type": "snap", ...} at ``rate`` Hz,
                                            {"type": "stats"} and {"type": "events"} twice a second;
                                            takes {"type": "write", "values": {S: V}} (the driver station)

Security: bound to a loopback address without a token, only loopback Host names are
served (no DNS rebinding); with a token (always when bound elsewhere) every request needs
it (``?token=``, once, sets a same-site cookie; or the ``X-Rtcosim-Token`` header). Every
WebSocket and every POST must come from the page's own Origin.
"""
from __future__ import annotations

import asyncio
import contextlib
import hmac
import html
import ipaddress
import json
import math
import os
import re
import secrets
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import rtdb
from rtdb.cpus import keep_off_realtime
from rtdb.errors import RtdbError

STATIC = Path(__file__).with_name("static")
COOKIE = "rtcosim_gui_token"
_SYSTEM_FILE_RE = re.compile(r"^[A-Za-z0-9_][A-Za-z0-9_.-]*\.(ssp|ssd)$")
_NAME_RE = re.compile(r"^[A-Za-z0-9_][A-Za-z0-9_.-]{0,63}$")


class GuiError(Exception):
    """A request the page can fix: shown as one line in the page (HTTP 400)."""


def is_loopback(host: str) -> bool:
    if host in ("localhost", ""):
        return host == "localhost"
    try:
        return ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:
        return False


def _json_value(v):
    if isinstance(v, float) and not math.isfinite(v):
        return str(v)  # JSON has no NaN/inf; the page shows the text
    return v


@dataclass
class GuiConfig:
    host: str = "127.0.0.1"
    port: int = 0
    token: str | None = None
    system: str | None = None  # the system the page opens first
    ssp_folder: str | None = None  # the only place systems are started from
    rate: float = 30.0  # snapshot pushes per second per WebSocket
    recordings: str = "recordings"  # the only folder recordings are written to, listed, played and compared from
    io_folder: str | None = None  # where the I/O view keeps mapping files (default: the system's folder)
    started: dict = field(default_factory=dict)  # name -> Popen of the runs started from the page (they
    # run on after this server, as any run: stop them from the page or with `rtcosim stop`)


class Systems:
    """One attached Database per running system, re-attached when its run is gone."""

    def __init__(self):
        self._dbs: dict[str, rtdb.Database] = {}

    def get(self, name: str) -> rtdb.Database:
        db = self._dbs.get(name)
        if db is not None:
            try:
                if db.owner_alive:
                    return db
            except RtdbError:
                pass
            self.drop(name)
        if name not in rtdb.list_systems():
            raise RtdbError(f"no system '{name}' is running (running: {', '.join(rtdb.list_systems()) or 'none'})")
        db = rtdb.attach(name)
        self._dbs[name] = db
        keep_off_realtime(db)  # the page's server never lands on a real-time worker's core
        return db

    def drop(self, name: str) -> None:
        db = self._dbs.pop(name, None)
        if db is not None:
            db.close()

    def close(self) -> None:
        for name in list(self._dbs):
            self.drop(name)


def catalog_json(db: rtdb.Database) -> dict:
    cat = db.catalog
    published = cat.published
    return {
        "system": cat.system, "name": db.name, "file": os.path.basename(cat.file or ""),
        "base_step": cat.base_step, "start_time": cat.start_time, "stop_time": cat.stop_time,
        "n_end": cat.n_end,
        "components": [{"name": c.name, "rate": c.rate, "fmu": os.path.basename(c.fmu or ""),
                        "fmi_version": c.fmi_version, "model_name": c.model_name, "worker": c.worker}
                       for c in cat.components],
        # values in the WebSocket frames come in this order
        "signals": [{"name": s.name, "type": s.type, "unit": s.unit or "", "causality": s.causality,
                     "owner": s.owner, "variability": s.variability, "description": s.description,
                     "driven_by": s.driven_by, "writable": s.write_refusal() is None}
                    for s in published],
    }


def snapshot_json(db: rtdb.Database) -> dict:
    snap = db.snapshot()
    published = db.catalog.published
    values, forced = [], []
    for i, s in enumerate(published):
        values.append(_json_value(snap[s.name]))
        if snap.forced(s.name):
            forced.append(i)
    return {"type": "snap", "tick": snap.tick, "time": snap.time, "state": db.state, "rtf": db.rtf,
            "realtime": db.realtime, "values": values, "forced": forced}


def stats_json(db: rtdb.Database) -> dict:
    stats = db.stats()
    comps = {k: v for k, v in stats.items() if k not in ("tick", "deadline_misses", "ticks")}
    return {"type": "stats", "ticks": stats["ticks"], "deadline_misses": stats["deadline_misses"],
            "turnaround": stats.get("tick", {}), "components": comps}


def events_json(db: rtdb.Database, since: int = 0) -> dict:
    events = db.events()
    return {"type": "events", "events": [{"tick": e.tick, "time": db.catalog.time_of(e.tick), "name": e.name,
                                          "value": _json_value(e.value), "kind": e.kind} for e in events]}


def startable_files(config: GuiConfig) -> list[str]:
    if not config.ssp_folder:
        return []
    try:
        return sorted(f for f in os.listdir(config.ssp_folder)
                      if _SYSTEM_FILE_RE.match(f) and os.path.isfile(os.path.join(config.ssp_folder, f)))
    except OSError:
        return []


def create_app(config: GuiConfig):
    from starlette.applications import Starlette
    from starlette.requests import Request
    from starlette.responses import FileResponse, HTMLResponse, JSONResponse, Response
    from starlette.routing import Mount, Route, WebSocketRoute
    from starlette.staticfiles import StaticFiles
    from starlette.websockets import WebSocket, WebSocketDisconnect

    from io_clients.gui import recordings as recmod

    systems = Systems()
    recordings = recmod.Recordings(config.recordings)

    def error(msg: str, status: int = 400) -> JSONResponse:
        return JSONResponse({"error": msg}, status_code=status)

    async def body(request: Request) -> dict:
        try:
            data = await request.json()
        except ValueError:
            raise GuiError("the request body is not JSON") from None
        if not isinstance(data, dict):
            raise GuiError("the request body must be a JSON object")
        return data

    def guarded(fn):
        async def handler(request: Request):
            try:
                return await fn(request)
            except (RtdbError, GuiError, recmod.RecordingsError) as exc:
                return error(str(exc))
            except Exception as exc:  # a bug: one line for the page, never a traceback
                return error(f"internal error ({type(exc).__name__}: {exc})", 500)
        return handler

    async def index(request: Request):
        resp = FileResponse(STATIC / "index.html", headers={"Cache-Control": "no-store"})
        if config.token and request.query_params.get("token") == config.token:
            resp.set_cookie(COOKIE, config.token, httponly=True, samesite="strict")
        return resp

    async def list_(request: Request):
        return JSONResponse({"systems": rtdb.list_systems(), "default": config.system,
                             "files": startable_files(config), "can_start": bool(config.ssp_folder)})

    async def catalog(request: Request):
        return JSONResponse(catalog_json(systems.get(request.path_params["name"])))

    async def snapshot(request: Request):
        return JSONResponse(snapshot_json(systems.get(request.path_params["name"])))

    async def stats(request: Request):
        return JSONResponse(stats_json(systems.get(request.path_params["name"])))

    async def events(request: Request):
        return JSONResponse(events_json(systems.get(request.path_params["name"])))

    def _signal(data: dict) -> str:
        name = data.get("signal")
        if not isinstance(name, str) or not name.strip():
            raise GuiError("name a signal")
        return name.strip()

    def _value(data: dict):
        if "value" not in data or data["value"] is None or (isinstance(data["value"], str)
                                                            and not data["value"].strip()):
            raise GuiError("give a value")
        value = data["value"]
        if not isinstance(value, (str, int, float, bool)):
            raise GuiError(f"{value!r} is not a value: give a number, or true/false")
        return value

    async def write(request: Request):
        db, data = systems.get(request.path_params["name"]), await body(request)
        name, value = _signal(data), _value(data)
        db.write(name, value)
        return JSONResponse({"ok": True, "message": f"{name} = {value} at the next tick"})

    async def override(request: Request):
        db, data = systems.get(request.path_params["name"]), await body(request)
        name, value = _signal(data), _value(data)
        db.override(name, value)
        return JSONResponse({"ok": True, "message": f"{name} forced to {value}"})

    async def release(request: Request):
        db, data = systems.get(request.path_params["name"]), await body(request)
        name = _signal(data)
        db.release(name)
        return JSONResponse({"ok": True, "message": f"{name} released"})

    async def control(request: Request):
        db, data = systems.get(request.path_params["name"]), await body(request)
        cmd = data.get("command")
        if cmd == "pause":
            db.pause()
        elif cmd == "resume":
            db.resume()
        elif cmd == "stop":
            db.stop()
        elif cmd == "step":
            n = data.get("n", 1)
            try:
                n = int(n) if isinstance(n, str) and n.strip().isdigit() else n
            except ValueError:
                pass
            db.step(n)
        elif cmd == "rtf":
            db.set_rtf(data.get("rtf"))
        else:
            raise GuiError(f"unknown command {cmd!r}: pause, resume, step, stop or rtf")
        return JSONResponse({"ok": True, "message": f"{cmd} sent"})

    async def start(request: Request):
        if not config.ssp_folder:
            raise GuiError("starting systems is off: run `rtcosim gui --ssp-folder DIR` to start files of DIR")
        data = await body(request)
        file = data.get("file")
        if not isinstance(file, str) or file not in startable_files(config):
            raise GuiError(f"{file!r} is not a system file of the configured folder (give one of: "
                           f"{', '.join(startable_files(config)) or 'none'}); paths are not accepted")
        name = data.get("name") or Path(file).stem
        if not isinstance(name, str) or not _NAME_RE.match(name):
            raise GuiError(f"system name {name!r}: use letters, digits, '_', '-', '.'")
        if name in rtdb.list_systems():
            raise GuiError(f"a system '{name}' is already running")
        path = os.path.join(config.ssp_folder, file)
        args = [sys.executable, "-m", "io_clients.cli", "run", path, "--name", name, "--stop-time", "none",
                "--realtime"]
        # the run is on its own (its own session; it outlives this server, like any run); its
        # stderr goes to an unlinked file, read here only when it does not come up
        log = tempfile.TemporaryFile(mode="w+", prefix="rtcosim-gui-start-")
        try:
            proc = subprocess.Popen(args, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=log,
                                    start_new_session=True)
            config.started[name] = proc
            deadline = time.monotonic() + 30
            while time.monotonic() < deadline:
                if name in rtdb.list_systems():
                    return JSONResponse({"ok": True, "name": name, "message": f"started {file} as '{name}'"})
                if proc.poll() is not None:
                    log.seek(0)
                    err = log.read().strip().splitlines()
                    msg = next((line for line in reversed(err) if line.startswith("error:")), err[-1] if err else "")
                    raise GuiError(f"{file} did not start: {msg or f'exit code {proc.returncode}'}")
                await asyncio.sleep(0.05)
        finally:
            log.close()
        raise GuiError(f"{file} did not come up within 30 s")

    async def receive(websocket: WebSocket, db, rest: dict) -> None:
        """The page's writes over the WebSocket (the driver station's, at its frame rate):
        ``{"type": "write", "values": {signal: value}, "rest": {signal: value}}``; a refusal
        comes back once per distinct reason as ``{"type": "error", "source": "write"}``.
        ``rest``: what to write when this connection ends (a closed tab leaves no pedal pressed)."""
        said = set()
        while True:
            text = await websocket.receive_text()
            try:
                msg = json.loads(text)
            except ValueError:
                continue
            if not isinstance(msg, dict) or msg.get("type") != "write" or not isinstance(msg.get("values"), dict):
                continue
            if isinstance(msg.get("rest"), dict):
                rest.clear()
                rest.update({k: v for k, v in msg["rest"].items() if isinstance(v, (int, float)) and math.isfinite(v)})
            for sig, value in msg["values"].items():
                try:
                    if not isinstance(value, (int, float, bool)) or isinstance(value, float) and not math.isfinite(value):
                        raise GuiError(f"{sig}: {value!r} is not a number")
                    db.write(sig, value)
                except (RtdbError, GuiError) as exc:
                    if str(exc) not in said:
                        said.add(str(exc))
                        await websocket.send_json({"type": "error", "source": "write", "error": str(exc)})

    async def ws(websocket: WebSocket):
        name = websocket.path_params["name"]
        client = websocket.query_params.get("client") or None
        await websocket.accept()
        recordings.client_connected(client)
        receiver = None
        rest: dict = {}
        db = None
        try:
            try:
                db = systems.get(name)
            except RtdbError as exc:
                await websocket.send_json({"type": "error", "error": str(exc)})
                await websocket.close()
                return
            period = 1.0 / config.rate
            next_slow = 0.0
            n_events = -1
            receiver = asyncio.ensure_future(receive(websocket, db, rest))
            while True:
                if receiver.done():
                    return  # the page closed it (or went away)
                t = time.monotonic()
                if not db.owner_alive:
                    systems.drop(name)
                    await websocket.send_json({"type": "gone", "error": f"system '{name}' has ended"})
                    await websocket.close()
                    return
                try:
                    await websocket.send_text(json.dumps(snapshot_json(db)))
                    if t >= next_slow:
                        next_slow = t + 0.5
                        await websocket.send_text(json.dumps(stats_json(db)))
                        ev = events_json(db)
                        if len(ev["events"]) != n_events:
                            n_events = len(ev["events"])
                            await websocket.send_text(json.dumps(ev))
                except RtdbError as exc:
                    await websocket.send_json({"type": "error", "error": str(exc)})
                await asyncio.sleep(max(0.0, period - (time.monotonic() - t)))
        except (WebSocketDisconnect, RuntimeError, OSError):
            return
        finally:
            if receiver is not None:
                receiver.cancel()
                with contextlib.suppress(BaseException):
                    await receiver
            recordings.client_gone(client)
            for sig, value in rest.items():  # the driver station's inputs back at rest
                with contextlib.suppress(RtdbError):
                    db.write(sig, value)

    async def forbidden_page(msg: str, scope, receive, send, status=403):
        if scope["type"] == "websocket":
            await send({"type": "websocket.close", "code": 1008, "reason": msg[:120]})
            return
        if scope["path"].startswith("/api/"):
            resp: Response = JSONResponse({"error": msg}, status_code=status)
        else:
            resp = HTMLResponse(f"<!doctype html><title>rtcosim gui</title><h1>Refused</h1><p id='refused'>{html.escape(msg)}</p>",
                                status_code=status)
        await resp(scope, receive, send)

    def check(scope) -> str | None:
        """Why a request is refused (None: it is served)."""
        headers = {k.decode("latin-1").lower(): v.decode("latin-1") for k, v in scope.get("headers", [])}
        host = headers.get("host", "")
        hostname = host.rsplit(":", 1)[0] if not host.startswith("[") else host.split("]")[0] + "]"
        if not config.token and not is_loopback(hostname):
            return f"host '{hostname}' is not served: open the page on 127.0.0.1"
        if config.token:
            from http.cookies import SimpleCookie

            given = []
            qs = scope.get("query_string", b"").decode("latin-1")
            for part in qs.split("&"):
                k, _, v = part.partition("=")
                if k == "token":
                    from urllib.parse import unquote

                    given.append(unquote(v))
            if "x-rtcosim-token" in headers:
                given.append(headers["x-rtcosim-token"])
            if "cookie" in headers:
                jar = SimpleCookie()
                try:
                    jar.load(headers["cookie"])
                except Exception:
                    pass
                if COOKIE in jar:
                    given.append(jar[COOKIE].value)
            if not any(hmac.compare_digest(g.encode(), config.token.encode()) for g in given):
                return ("bad or missing token: open the URL that `rtcosim gui` printed (it ends in ?token=...)"
                        if given else "a token is required: open the URL that `rtcosim gui` printed "
                        "(it ends in ?token=...)")
        origin = headers.get("origin")
        needs_origin = scope["type"] == "websocket" or scope.get("method") == "POST"
        if needs_origin:
            if origin is None:
                if config.token or scope["type"] == "websocket":
                    return "refused: no Origin header"
            elif origin not in (f"http://{host}", f"https://{host}"):
                return f"refused: Origin {origin} is not this page's ({'http://' + host})"
        return None

    routes = [
        Route("/", index),
        Route("/favicon.ico", lambda request: Response(status_code=204)),
        Route("/api/systems", guarded(list_)),
        Route("/api/systems/{name}", guarded(catalog)),
        Route("/api/systems/{name}/snapshot", guarded(snapshot)),
        Route("/api/systems/{name}/stats", guarded(stats)),
        Route("/api/systems/{name}/events", guarded(events)),
        Route("/api/systems/{name}/write", guarded(write), methods=["POST"]),
        Route("/api/systems/{name}/override", guarded(override), methods=["POST"]),
        Route("/api/systems/{name}/release", guarded(release), methods=["POST"]),
        Route("/api/systems/{name}/control", guarded(control), methods=["POST"]),
        Route("/api/start", guarded(start), methods=["POST"]),
        *recmod.routes(recordings, guarded, body),
        WebSocketRoute("/ws/{name}", ws),
        Mount("/static", StaticFiles(directory=STATIC)),
    ]
    from io_clients.gui.iopage import io_routes  # the I/O view: mapping editor and endpoint health

    routes[-1:-1] = io_routes(config, systems, guarded, body, GuiError)
    @contextlib.asynccontextmanager
    async def lifespan(app):
        yield
        await asyncio.to_thread(recordings.close)
        systems.close()

    inner = Starlette(routes=routes, lifespan=lifespan)

    async def app(scope, receive, send):
        if scope["type"] in ("http", "websocket"):
            why = check(scope)
            if why:
                await forbidden_page(why, scope, receive, send)
                return
        await inner(scope, receive, send)

    app.systems = systems
    app.recordings = recordings
    return app


def serve(config: GuiConfig, *, ready=None) -> None:
    """Serve until interrupted; prints the URL (``ready(url)`` is called instead when given)."""
    import socket

    import uvicorn

    if not is_loopback(config.host) and not config.token:
        config.token = secrets.token_urlsafe(24)
    family = socket.AF_INET6 if ":" in config.host else socket.AF_INET
    sock = socket.socket(family, socket.SOCK_STREAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    try:
        sock.bind((config.host, config.port))
    except OSError as exc:
        sock.close()
        raise GuiError(f"cannot listen on {config.host}:{config.port}: {exc.strerror or exc}") from None
    sock.listen(64)
    port = sock.getsockname()[1]
    shown = "127.0.0.1" if config.host in ("0.0.0.0", "") else config.host
    shown = f"[{shown}]" if ":" in shown else shown
    url = f"http://{shown}:{port}/"
    query = []
    if config.system:
        query.append(f"system={config.system}")
    if config.token:
        query.append(f"token={config.token}")
    if query:
        url += "?" + "&".join(query)
    app = create_app(config)
    uv = uvicorn.Config(app, log_level="warning", ws="websockets-sansio" if _has_sansio() else "websockets",
                        lifespan="on", ws_ping_interval=None)
    server = uvicorn.Server(uv)
    if ready:
        ready(url)
    else:
        print(f"rtcosim gui: {url}", flush=True)
        if config.token:
            print(f"token: {config.token} (every request needs it)", flush=True)
    try:
        server.run(sockets=[sock])
    finally:
        sock.close()


def _has_sansio() -> bool:
    try:
        from uvicorn.protocols.websockets import websockets_sansio_impl  # noqa: F401
        return True
    except ImportError:
        return False
