"""The page's I/O configuration view: the bridges' mapping file of a running system,
edited, checked, saved and applied, and each endpoint's health.

HTTP (JSON, errors ``{"error": "one line"}`` as the rest of the server; a mapping's
problems ``{"error": ..., "problems": [one line each]}``):

    GET  /api/systems/NAME/io           {"file", "folder", "files", "document", "health"}: the
                                        mapping the system's bridges run (else the first file of
                                        the folder), as a JSON document {endpoints, mappings}
    POST /api/systems/NAME/io/check     {"file", "document"}: every problem at once (the file's
                                        own, by the same pydantic models, and against the system)
    POST /api/systems/NAME/io/save      {"file", "document"}: checked, then written atomically
    POST /api/systems/NAME/io/apply     {"file"}: the system's bridges stopped, `rtcosim io NAME
                                        FILE` started in their place (its first error if it fails)
    GET  /api/systems/NAME/io/health    the bridges' status from the RTDB (rate, packet age,
                                        stale and bad counts per endpoint)

Files are confined to one folder: ``GuiConfig.io_folder`` (``rtcosim gui --io-folder``)
when given, else the folder of the system's own file; a file is named by its bare name
(``bench.yaml``: letters, digits, ``_ - .``, ending .yaml/.yml/.json), never a path.
Saving rewrites the file from the document (YAML or JSON by its extension; comments of
a hand-written file are not kept). Apply stops the system's bridges with SIGTERM (those
of `rtcosim io`, which end cleanly; the run goes on; a bridge inside another program is
refused with a message) and starts the new ones as a child of this server, in its
own session.

Hooked into the server by ``io_routes(config, systems, guarded, body, GuiError)``.
"""
from __future__ import annotations

import asyncio
import json
import os
import re
import signal
import subprocess
import sys
import tempfile
import time

import rtdb
from rtdb.errors import RtdbError

__all__ = ["io_routes"]

_FILE_RE = re.compile(r"^[A-Za-z0-9_][A-Za-z0-9_.-]*\.(yaml|yml|json)$")


class _Problems(Exception):
    def __init__(self, problems: list[str]):
        super().__init__(problems[0] if problems else "the mapping has problems")
        self.problems = problems


def io_routes(config, systems, guarded, body, GuiError) -> list:  # noqa: N803 (the server's error class)
    """The Starlette routes of the I/O view (see the module docstring). The server passes
    its GuiConfig, Systems, its ``guarded`` and ``body`` helpers and GuiError (a request
    the page can fix), so that this module does not import the server."""
    from starlette.responses import JSONResponse
    from starlette.routing import Route

    started: dict[str, subprocess.Popen] = {}  # system -> the bridges this server started

    def folder_of(db) -> str:
        if getattr(config, "io_folder", None):
            return config.io_folder
        file = db.catalog.file or ""
        if not file:
            raise GuiError(f"system '{db.name}' has no file to keep its mapping beside; start the gui with "
                           "--io-folder DIR")
        return os.path.dirname(os.path.abspath(file))

    def confined(db, file) -> str:
        if not isinstance(file, str) or not _FILE_RE.match(file) or ".." in file:
            raise GuiError(f"mapping file name {file!r}: give a bare name such as bench.yaml (letters, digits, "
                           "'_', '-', '.'; .yaml, .yml or .json), no folders")
        return os.path.join(folder_of(db), file)

    def health(db) -> list[dict]:
        try:
            return db.client_status("io")
        except RtdbError:
            return []

    def check(db, path: str, document) -> tuple[str, object]:
        """(the file's text, the checked Bench) of a document, or _Problems with all of them."""
        import yaml

        from io_clients.bridges.errors import BridgeError, MappingError
        from io_clients.bridges.mapping import parse_mapping, resolve

        if not isinstance(document, dict):
            raise GuiError("the mapping must be a JSON object with 'endpoints' and 'mappings'")
        if path.endswith(".json"):
            text = json.dumps(document, indent=2) + "\n"
        else:
            text = yaml.safe_dump(document, sort_keys=False, default_flow_style=None, width=110)
        try:
            bench = parse_mapping(text, path)
            resolve(bench, db.catalog)
        except MappingError as exc:
            raise _Problems(list(exc.problems)) from None
        except BridgeError as exc:
            raise _Problems([str(exc)]) from None
        return text, bench

    def problems_response(exc: _Problems):
        return JSONResponse({"error": f"{len(exc.problems)} problem(s) in the mapping", "problems": exc.problems},
                            status_code=400)

    async def view(request):
        name = request.path_params["name"]
        db = systems.get(name)
        folder = folder_of(db)
        files = sorted(f for f in os.listdir(folder) if _FILE_RE.match(f)
                       and os.path.isfile(os.path.join(folder, f))) if os.path.isdir(folder) else []
        running = [h.get("mapping") for h in health(db) if h.get("mapping")]
        file = request.query_params.get("file")
        if not file:
            here = [os.path.basename(m) for m in running if os.path.dirname(os.path.abspath(m)) == folder]
            file = here[0] if here else (files[0] if files else "bench.yaml")
        path = confined(db, file)
        document = {"endpoints": {}, "mappings": []}
        note = ""
        if os.path.isfile(path):
            import yaml

            try:
                with open(path, encoding="utf-8") as fh:
                    loaded = yaml.safe_load(fh)
                if isinstance(loaded, dict):
                    document = loaded
                else:
                    note = f"{file} is not a mapping of endpoints and mappings; the page starts an empty one"
            except (OSError, UnicodeDecodeError, yaml.YAMLError) as exc:
                note = f"{file} cannot be read ({type(exc).__name__}); the page starts an empty one"
        return JSONResponse({"system": name, "file": file, "folder": folder, "files": files, "document": document,
                             "running": running, "note": note, "health": health(db)})

    async def check_route(request):
        name = request.path_params["name"]
        data = await body(request)
        db = systems.get(name)
        path = confined(db, data.get("file"))
        try:
            _, bench = check(db, path, data.get("document"))
        except _Problems as exc:
            return problems_response(exc)
        return JSONResponse({"ok": True, "message": f"{os.path.basename(path)}: valid for '{name}' "
                             f"({len(bench.mappings)} routes)"})

    async def save(request):
        from orchestrator.api import OutputError, write_atomic

        name = request.path_params["name"]
        data = await body(request)
        db = systems.get(name)
        path = confined(db, data.get("file"))
        try:
            text, bench = check(db, path, data.get("document"))
        except _Problems as exc:
            return problems_response(exc)
        try:
            write_atomic(path, text, what="mapping file")
        except (OutputError, OSError) as exc:
            raise GuiError(f"{os.path.basename(path)}: not saved ({getattr(exc, 'strerror', None) or exc})") from None
        return JSONResponse({"ok": True, "message": f"saved {os.path.basename(path)} ({len(bench.mappings)} routes)"})

    async def apply(request):
        name = request.path_params["name"]
        data = await body(request)
        db = systems.get(name)
        path = confined(db, data.get("file"))
        if not os.path.isfile(path):
            raise GuiError(f"{os.path.basename(path)} is not saved yet: save it first")
        # stop the system's bridges (SIGTERM: `rtcosim io` ends cleanly, the run goes on); a
        # bridge inside another program is that program's to stop
        running = [h for h in health(db) if isinstance(h.get("pid"), int)]
        foreign = [h["pid"] for h in running if h.get("command") != "rtcosim io"]
        if foreign:
            raise GuiError(f"bridges run inside another program (pid {', '.join(map(str, foreign))}), not as "
                           "`rtcosim io`; stop them there, then apply")
        old = [h["pid"] for h in running]
        for pid in old:
            try:
                os.kill(pid, signal.SIGTERM)
            except ProcessLookupError:
                pass
        prev = started.pop(name, None)
        deadline = time.monotonic() + 15
        while time.monotonic() < deadline and any(h["pid"] in old for h in health(db)):
            await asyncio.sleep(0.05)
        if prev is not None:
            try:
                prev.wait(timeout=5)
            except subprocess.TimeoutExpired:
                prev.kill()
        log = tempfile.TemporaryFile(mode="w+", prefix="rtcosim-gui-io-")
        try:
            proc = subprocess.Popen([sys.executable, "-m", "io_clients.cli", "io", name, path],
                                    stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=log,
                                    start_new_session=True)
            deadline = time.monotonic() + 30
            while time.monotonic() < deadline:
                if any(h.get("pid") == proc.pid for h in health(db)):
                    started[name] = proc
                    return JSONResponse({"ok": True, "pid": proc.pid, "stopped": old,
                                         "message": f"bridges of {os.path.basename(path)} running (pid {proc.pid})"})
                if proc.poll() is not None:
                    log.seek(0)
                    lines = log.read().strip().splitlines()
                    errors = [x.removeprefix("error: ") for x in lines if x.startswith("error:")]
                    raise _Problems(errors or lines[-1:] or [f"rtcosim io ended with code {proc.returncode}"])
                await asyncio.sleep(0.05)
            proc.terminate()
            raise GuiError(f"the bridges of {os.path.basename(path)} did not come up within 30 s")
        except _Problems as exc:
            return problems_response(exc)
        finally:
            log.close()

    async def health_route(request):
        db = systems.get(request.path_params["name"])
        return JSONResponse({"health": health(db), "time": time.time()})

    return [
        Route("/api/systems/{name}/io", guarded(view)),
        Route("/api/systems/{name}/io/health", guarded(health_route)),
        Route("/api/systems/{name}/io/check", guarded(check_route), methods=["POST"]),
        Route("/api/systems/{name}/io/save", guarded(save), methods=["POST"]),
        Route("/api/systems/{name}/io/apply", guarded(apply), methods=["POST"]),
    ]
