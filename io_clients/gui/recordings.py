"""The page's recordings: record, list, play back and compare MCAP files of one folder.

Recording and playback run as child processes of the server (``rtcosim record SYSTEM
FILE``, ``rtcosim play FILE --name NAME``), so the server's event loop never encodes a
tick and a crash of either leaves the other running; both end cleanly on SIGTERM (the
recorder closes the file with its summary and end record). Only plain file names inside
the configured folder are accepted: no path, no ``..``, never overwriting a file.

A recording belongs to the page (client id) that started it: when that page's last
WebSocket has been gone for ``GRACE_S`` (its tab was closed), the recording is stopped
cleanly. Comparison reuses ``io_clients.recording.export.compare`` / ``plot_comparison``
(what ``rtcosim compare`` prints and plots).

HTTP (JSON, errors as one line, as in server.py):

    GET  /api/recordings                      {"folder", "recordings": [metadata], "active": [...], "players": [...]}
    POST /api/recordings/start                {"system": S, "file": F, "client": C, "signals": "glob,glob"?}
    POST /api/recordings/stop                 {"file": F}
    POST /api/recordings/play                 {"file": F, "name": N?, "speed": X?, "loop": bool?}
    POST /api/recordings/compare              {"a": F, "b": F, "signals": "glob,.."?, "tol": X?, "rtol": X?}
"""
from __future__ import annotations

import asyncio
import base64
import math
import os
import re
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field

import rtdb

GRACE_S = 3.0  # how long a page may be without a WebSocket (a reload, a system switch) before it counts as closed
_FILE_RE = re.compile(r"^[A-Za-z0-9_][A-Za-z0-9_.-]{0,120}$")
_NAME_RE = re.compile(r"^[A-Za-z0-9_][A-Za-z0-9_.-]{0,63}$")


class RecordingsError(Exception):
    """A request about recordings the page can fix (shown as one line; HTTP 400)."""


def check_file_name(folder: str, name, *, must_exist: bool) -> str:
    """The path in ``folder`` of the plain file name ``name`` (``.mcap`` added when missing),
    or RecordingsError saying why not."""
    if not isinstance(name, str) or not name.strip():
        raise RecordingsError("give a file name for the recording (for example drive1.mcap)")
    name = name.strip()
    if "/" in name or "\\" in name or ".." in name:
        raise RecordingsError(f"file name {name!r}: give a plain name, without '/' or '..' (recordings go into "
                              f"{folder})")
    if not name.endswith(".mcap"):
        name += ".mcap"
    if not _FILE_RE.match(name):
        raise RecordingsError(f"file name {name!r}: use letters, digits, '_', '-' and '.'")
    path = os.path.join(folder, name)
    if must_exist and not os.path.isfile(path):
        raise RecordingsError(f"no recording {name!r} in {folder}")
    if not must_exist and os.path.lexists(path):
        raise RecordingsError(f"{name} already exists in {folder}: choose another name (recordings are never "
                              "overwritten)")
    return path


def _error_line(text: str, fallback: str) -> str:
    lines = [line.strip() for line in text.strip().splitlines() if line.strip()]
    for line in reversed(lines):
        if "error:" in line:
            return line[line.index("error:") + len("error:"):].strip()
    return lines[-1] if lines else fallback


def _number(value, what: str, *, positive: bool = False, default=None) -> float:
    if value is None or (isinstance(value, str) and not value.strip()):
        if default is not None:
            return default
        raise RecordingsError(f"give a number for {what}")
    try:
        x = float(value) if not isinstance(value, bool) else math.nan
    except (TypeError, ValueError):
        raise RecordingsError(f"{what}: {value!r} is not a number") from None
    if not math.isfinite(x) or (positive and x <= 0) or x < 0:
        raise RecordingsError(f"{what}: {value!r}: give a {'positive' if positive else 'non-negative'} number")
    return x


@dataclass
class _Child:
    proc: subprocess.Popen
    log: object  # the child's stderr (an unlinked temp file)
    file: str
    system: str
    client: str | None = None
    started: float = field(default_factory=time.time)
    stopping: bool = False

    def error_text(self) -> str:
        try:
            self.log.seek(0)
            return self.log.read()
        except (OSError, ValueError):
            return ""


class Recordings:
    """The recorder and player children of one server, and the metadata of the folder's files."""

    def __init__(self, folder: str):
        self.folder = os.path.abspath(folder)
        self.active: dict[str, _Child] = {}  # file name -> recorder
        self.players: dict[str, _Child] = {}  # system name -> player
        self._meta_cache: dict[str, tuple] = {}
        self._clients: dict[str, int] = {}  # client id -> open WebSockets
        self._lost: dict[str, float] = {}  # client id -> when its last WebSocket closed

    # -- children ----------------------------------------------------------------------------------------------
    def _spawn(self, args: list[str]):
        log = tempfile.TemporaryFile(mode="w+", prefix="rtcosim-gui-child-")  # noqa: SIM115 (the child owns it: closed when reaped)
        proc = subprocess.Popen([sys.executable, "-m", "io_clients.cli", *args], stdin=subprocess.DEVNULL,
                                stdout=subprocess.DEVNULL, stderr=log, start_new_session=True)
        return proc, log

    def _reap(self) -> None:
        for table in (self.active, self.players):
            for key, child in list(table.items()):
                if child.proc.poll() is not None and not child.stopping:
                    child.log.close()
                    del table[key]

    async def start_recording(self, system, file, *, client=None, signals=None) -> dict:
        if not isinstance(system, str) or system not in rtdb.list_systems():
            raise RecordingsError(f"no system {system!r} is running: choose a running system to record")
        os.makedirs(self.folder, exist_ok=True)
        path = check_file_name(self.folder, file, must_exist=False)
        name = os.path.basename(path)
        args = ["record", system, path, "--from-now"]  # the page records from the moment asked
        if signals:
            if not isinstance(signals, str):
                raise RecordingsError("signals: give globs separated by commas (for example chassis.*,x,y)")
            for pat in (p.strip() for p in signals.split(",")):
                if pat:
                    args += ["--signals", pat]
        proc, log = self._spawn(args)
        child = _Child(proc, log, name, system, client if isinstance(client, str) else None)
        self.active[name] = child
        deadline = time.monotonic() + 20
        while time.monotonic() < deadline:  # up once the file is there (it is written from the start)
            if proc.poll() is not None:
                del self.active[name]
                msg = _error_line(child.error_text(), f"exit code {proc.returncode}")
                log.close()
                raise RecordingsError(f"recording {name} did not start: {msg}")
            if os.path.exists(path) and os.path.getsize(path) > 0:
                return {"ok": True, "file": name, "message": f"recording system '{system}' into {name}"}
            await asyncio.sleep(0.05)
        return {"ok": True, "file": name, "message": f"recording system '{system}' into {name} (starting)"}

    async def stop_recording(self, file) -> dict:
        self._reap()
        if not isinstance(file, str) or file not in self.active:
            raise RecordingsError(f"{file!r} is not being recorded (recording: {', '.join(self.active) or 'none'})")
        child = self.active[file]
        if child.stopping:
            raise RecordingsError(f"{file} is being stopped already")
        child.stopping = True  # listed as recording until its file is closed
        try:
            summary = await asyncio.to_thread(self._end, child)
        finally:
            self.active.pop(file, None)
        return {"ok": True, "file": file, "message": f"{file}: {summary}"}

    @staticmethod
    def _end(child: _Child, timeout: float = 20.0) -> str:
        """SIGTERM (the recorder and player take it as Ctrl-C: the file is closed whole) and wait."""
        if child.proc.poll() is None:
            try:
                os.kill(child.proc.pid, signal.SIGTERM)
            except ProcessLookupError:
                pass
            try:
                child.proc.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                child.proc.kill()
                child.proc.wait()
                child.log.close()
                return "the recorder did not end in time and was killed (rtcosim rec recover FILE mends the file)"
        text = child.error_text()
        child.log.close()
        if child.proc.returncode not in (0, None):
            return "ended with an error: " + _error_line(text, f"exit code {child.proc.returncode}")
        return "stopped; the file is complete"

    async def play(self, file, *, name=None, speed=None, loop=False) -> dict:
        path = check_file_name(self.folder, file, must_exist=True)
        if file in self.active:
            raise RecordingsError(f"{file} is still being recorded: stop the recording first")
        speed = _number(speed, "speed", positive=True, default=1.0)
        stem = os.path.basename(path)[:-len(".mcap")]
        name = name.strip() if isinstance(name, str) and name.strip() else f"play-{stem}"[:64]
        if not _NAME_RE.match(name):
            raise RecordingsError(f"system name {name!r}: use letters, digits, '_', '-', '.'")
        if name in rtdb.list_systems():
            raise RecordingsError(f"a system '{name}' is already running: give the playback another name")
        args = ["play", path, "--name", name, "--speed", repr(speed)] + (["--loop"] if loop else [])
        proc, log = self._spawn(args)
        child = _Child(proc, log, os.path.basename(path), name)
        self.players[name] = child
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline:
            if name in rtdb.list_systems():
                return {"ok": True, "name": name, "message": f"playing {child.file} as system '{name}' at speed "
                                                             f"{speed:g}" + (" in a loop" if loop else "")}
            if proc.poll() is not None:
                del self.players[name]
                msg = _error_line(child.error_text(), f"exit code {proc.returncode}")
                log.close()
                raise RecordingsError(f"{child.file} did not play: {msg}")
            await asyncio.sleep(0.05)
        raise RecordingsError(f"{child.file} did not come up as system '{name}' within 30 s")

    # -- the page's lifetime (closed tab: its recordings end) ---------------------------------------------------
    def client_connected(self, client: str | None) -> None:
        if client:
            self._clients[client] = self._clients.get(client, 0) + 1
            self._lost.pop(client, None)

    def client_gone(self, client: str | None) -> None:
        if not client:
            return
        n = self._clients.get(client, 0) - 1
        if n > 0:
            self._clients[client] = n
            return
        self._clients.pop(client, None)
        if any(c.client == client for c in self.active.values()):
            self._lost[client] = time.monotonic()
            asyncio.get_running_loop().call_later(GRACE_S, lambda: asyncio.ensure_future(self._orphans(client)))

    async def _orphans(self, client: str) -> None:
        if client in self._clients or client not in self._lost:
            return  # back (a reload, another system)
        if time.monotonic() - self._lost[client] < GRACE_S - 0.01:
            return
        del self._lost[client]
        for file, child in list(self.active.items()):
            if child.client == client and not child.stopping:
                child.stopping = True
                try:
                    await asyncio.to_thread(self._end, child)
                finally:
                    self.active.pop(file, None)

    # -- the folder --------------------------------------------------------------------------------------------
    def listing(self) -> dict:
        self._reap()
        out = []
        try:
            names = sorted(f for f in os.listdir(self.folder) if f.endswith(".mcap"))
        except OSError:
            names = []
        for f in names:
            path = os.path.join(self.folder, f)
            try:
                st = os.stat(path)
            except OSError:
                continue
            entry = {"file": f, "bytes": st.st_size, "modified": st.st_mtime, "recording": f in self.active}
            if f in self.active:
                c = self.active[f]
                since = time.strftime("%H:%M:%S", time.localtime(c.started))
                entry.update(database=c.system, note=f"{'stopping; ' if c.stopping else ''}recording since {since}")
            else:
                entry.update(self._meta(path, (st.st_size, st.st_mtime_ns)))
            out.append(entry)
        return {"folder": self.folder, "recordings": out, "active": sorted(self.active),
                "players": [{"name": n, "file": c.file} for n, c in sorted(self.players.items())]}

    def _meta(self, path: str, key) -> dict:
        hit = self._meta_cache.get(path)
        if hit and hit[0] == key:
            return hit[1]
        from io_clients.recording import RecordingError, open_recording

        try:
            with open_recording(path) as rec:
                s = rec.summary()
                m = rec.metadata
                meta = {"system": s["system"], "ticks": s["ticks"], "first_time": s["first_time"],
                        "last_time": s["last_time"], "base_step": s["base_step"], "signals": s["signals"],
                        "events": s["events"], "complete": s["complete"], "started": m.get("start_time"),
                        "source": m.get("source"), "database": m.get("database"), "end_reason": (rec.end or {}).get("end_reason"),
                        "ticks_lost": (rec.end or {}).get("ticks_lost"), "note": rec.problem or ""}
        except (RecordingError, OSError, ValueError) as exc:
            meta = {"note": f"cannot read: {str(exc).splitlines()[0] if str(exc) else type(exc).__name__}",
                    "complete": False}
        self._meta_cache[path] = (key, meta)
        return meta

    def compare(self, a, b, *, signals=None, tol=None, rtol=None) -> dict:
        """The tolerance report of ``rtcosim compare`` and its plot (PNG, base64)."""
        from io_clients.recording import RecordingError, open_recording
        from io_clients.recording.export import compare, plot_comparison

        pa = check_file_name(self.folder, a, must_exist=True)
        pb = check_file_name(self.folder, b, must_exist=True)
        tol = _number(tol, "tolerance", default=0.0)
        rtol = _number(rtol, "relative tolerance", default=0.0)
        if signals is not None and not isinstance(signals, str):
            raise RecordingsError("signals: give globs separated by commas")
        pats = [p.strip() for p in (signals or "").split(",") if p.strip()] or None
        try:
            with open_recording(pa) as ra, open_recording(pb) as rb:
                results, notes = compare(ra, rb, pats, tol=tol, rtol=rtol)
                png = None
                with tempfile.TemporaryDirectory(prefix="rtcosim-gui-compare-") as tmp:
                    out = os.path.join(tmp, "compare.png")
                    try:
                        plot_comparison(ra, rb, results, out, tol=tol, rtol=rtol)
                        with open(out, "rb") as fh:
                            png = base64.b64encode(fh.read()).decode("ascii")
                    except RecordingError as exc:
                        notes.append(f"no plot: {str(exc).replace(out + ': ', '')}")
        except RecordingError as exc:
            raise RecordingsError(str(exc).replace(self.folder + os.sep, "")) from None

        def num(x):
            return None if x is None or (isinstance(x, float) and not math.isfinite(x)) else x

        rows = [{"name": r.name, "unit": r.unit or "", "points": r.points, "max_abs": num(r.max_abs), "rms": num(r.rms),
                 "t_worst": num(r.t_worst), "passed": bool(r.passed), "note": r.note} for r in results]
        failed = sum(not r["passed"] for r in rows)
        notes = [n.replace(self.folder + os.sep, "") for n in notes]
        return {"a": os.path.basename(pa), "b": os.path.basename(pb), "tol": tol, "rtol": rtol, "notes": notes,
                "results": rows, "passed": len(rows) - failed, "failed": failed, "plot": png,
                "message": f"{len(rows) - failed} passed, {failed} failed (|b - a| <= {tol:g} + {rtol:g} * |a|)"}

    # -- shutdown ----------------------------------------------------------------------------------------------
    def close(self) -> None:
        """End every recording cleanly and every playback (the server is going)."""
        for table in (self.active, self.players):
            for key in list(table):
                self._end(table.pop(key))


def routes(recordings: Recordings, guarded, body):
    """The Starlette routes of the recordings API (``guarded``/``body`` from server.create_app)."""
    from starlette.responses import JSONResponse
    from starlette.routing import Route

    async def listing(request):
        return JSONResponse(await asyncio.to_thread(recordings.listing))

    async def start(request):
        d = await body(request)
        return JSONResponse(await recordings.start_recording(d.get("system"), d.get("file"), client=d.get("client"),
                                                             signals=d.get("signals")))

    async def stop(request):
        d = await body(request)
        return JSONResponse(await recordings.stop_recording(d.get("file")))

    async def play(request):
        d = await body(request)
        return JSONResponse(await recordings.play(d.get("file"), name=d.get("name"), speed=d.get("speed"),
                                                  loop=bool(d.get("loop"))))

    async def compare(request):
        d = await body(request)
        return JSONResponse(await asyncio.to_thread(recordings.compare, d.get("a"), d.get("b"),
                                                    signals=d.get("signals"), tol=d.get("tol"), rtol=d.get("rtol")))

    return [Route("/api/recordings", guarded(listing)),
            Route("/api/recordings/start", guarded(start), methods=["POST"]),
            Route("/api/recordings/stop", guarded(stop), methods=["POST"]),
            Route("/api/recordings/play", guarded(play), methods=["POST"]),
            Route("/api/recordings/compare", guarded(compare), methods=["POST"])]
