"""``rtcosim gui``: the JSON/WebSocket API, and the page itself in a real browser.

The system under test is made of the project's test FMUs (tests/fmus/README.md), run live
at h = 0.01 s in real time: Counter's ``count`` is its number of steps, so it equals the
tick; Integrator's ``x`` grows by ``u*h`` per tick; Gain's ``y`` is ``k*u`` of Counter's
ramp. Every value checked in the page is compared with the RTDB read directly.

The browser tests drive Debian's Chromium (/usr/bin/chromium) headless with Playwright's
sync API; they skip, saying why, only when one of the two is missing. Screenshots of every
view are kept in each test's tmp folder (the path is printed: ``pytest -s``).
"""
from __future__ import annotations

import contextlib
import json
import os
import queue
import shutil
import subprocess
import sys
import threading
import time
import urllib.error
import urllib.request

import pytest

import rtdb
from tests.conftest import end_child, live_system
from tests.test_cli import component, write_ssd
from tests.test_run_control import _wait

CHROMIUM = "/usr/bin/chromium"
CHROMIUM_ARGS = ["--no-sandbox", "--disable-gpu", "--disable-background-networking", "--disable-component-update",
                 "--disable-sync", "--no-first-run"]
H = 0.01


def _system_file(folder, test_fmus, name="guisys"):
    for fmu in ("Counter", "Integrator", "Gain"):
        shutil.copy(test_fmus[fmu], folder / f"{fmu}.fmu")
    return write_ssd(folder, name, [component("cnt", "Counter.fmu", params={"slope": 1.0}),
                                    component("i", "Integrator.fmu"),
                                    component("g", "Gain.fmu", params={"k": 2.0})],
                     [("cnt", "ramp", "g", "u")], h=H, stop=1.0)


@pytest.fixture(scope="module")
def live(tmp_path_factory, test_fmus):
    """(name, Database) of a system running until stopped, in real time."""
    ssd = _system_file(tmp_path_factory.mktemp("gui-system"), test_fmus)
    with live_system(ssd) as live_run:
        yield live_run


class Gui:
    """A ``rtcosim gui`` child process and the URL it printed."""

    def __init__(self, *args):
        self.proc = subprocess.Popen([sys.executable, "-m", "io_clients.cli", "gui", "--port", "0", *map(str, args)],
                                     stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        lines: queue.Queue = queue.Queue()
        threading.Thread(target=lambda: [lines.put(line) for line in self.proc.stdout], daemon=True).start()
        self.out = []
        try:
            while True:
                line = lines.get(timeout=30)
                self.out.append(line)
                if line.startswith("rtcosim gui: "):
                    self.url = line.split(": ", 1)[1].strip()
                    break
        except queue.Empty:
            self.close()
            raise AssertionError(f"rtcosim gui printed no URL: {self.out} {self.proc.stderr.read()}")
        self.base = self.url.split("?")[0].rstrip("/")
        self.host = self.base.split("//", 1)[1]
        if "--host" in args and "--token" not in args:  # a made token's line follows the URL
            try:
                self.out.append(lines.get(timeout=2))
            except queue.Empty:
                pass

    def close(self):
        end_child(self.proc)


@pytest.fixture(scope="module")
def gui(live):
    g = Gui(live[0])
    yield g
    g.close()


def _http(gui, path, body=None, *, headers=None, method=None):
    """(status, JSON or text) of a request to the gui server."""
    hdrs = {"Content-Type": "application/json", **(headers or {})}
    if body is not None and "Origin" not in hdrs:
        hdrs["Origin"] = f"http://{gui.host}"
    req = urllib.request.Request(gui.base + path, data=None if body is None else json.dumps(body).encode(),
                                 headers=hdrs, method=method)
    try:
        with urllib.request.urlopen(req, timeout=10) as resp:
            status, text = resp.status, resp.read().decode()
    except urllib.error.HTTPError as exc:
        status, text = exc.code, exc.read().decode()
    try:
        return status, json.loads(text)
    except ValueError:
        return status, text


def _stop_if_running(name):
    """Stop a run a failed test left (the page's runs outlive the server, as any run)."""
    if name in rtdb.list_systems():
        with rtdb.attach(name) as db:
            db.stop()
        _wait(lambda: name not in rtdb.list_systems(), timeout=20)


def _ws(gui, path, origin="self", headers=None):
    from websockets.sync.client import connect

    extra = dict(headers or {})
    kwargs = {}
    if origin == "self":
        kwargs["origin"] = f"http://{gui.host}"
    elif origin is not None:
        kwargs["origin"] = origin
    return connect(f"ws://{gui.host}{path}", additional_headers=extra, open_timeout=10, **kwargs)


# ---------------------------------------------------------------------------------------------------
# the JSON and WebSocket API, without a browser
# ---------------------------------------------------------------------------------------------------
def test_the_json_api_and_the_websocket_stream(live, gui):
    name, db = live
    status, data = _http(gui, "/api/systems")
    assert status == 200 and name in data["systems"] and data["default"] == name
    status, cat = _http(gui, f"/api/systems/{name}")
    assert status == 200
    names = [s["name"] for s in cat["signals"]]
    assert {"cnt.count", "i.u", "i.x", "g.y"} <= set(names)
    by = {s["name"]: s for s in cat["signals"]}
    assert by["g.u"]["driven_by"] == "cnt.ramp" and by["i.u"]["writable"] and not by["cnt.count"]["writable"]
    assert [c["name"] for c in cat["components"]] == ["cnt", "i", "g"]

    # the stream: every frame is one tick, and Counter's count equals that tick
    with _ws(gui, f"/ws/{name}") as ws:
        frames, kinds = [], set()
        t0 = time.monotonic()
        while time.monotonic() - t0 < 1.0:
            msg = json.loads(ws.recv(timeout=5))
            kinds.add(msg["type"])
            if msg["type"] == "snap":
                frames.append(msg)
        assert {"snap", "stats", "events"} <= kinds
        assert len(frames) >= 20, f"{len(frames)} frames in 1 s"
        for f in frames:
            assert f["values"][names.index("cnt.count")] == f["tick"]
            assert f["time"] == db.catalog.time_of(f["tick"])
        assert frames[-1]["tick"] > frames[0]["tick"]

    # writes, overrides, run control, each refusal one line
    status, r = _http(gui, f"/api/systems/{name}/write", {"signal": "i.u", "value": "0.25"})
    assert status == 200 and r["ok"]
    assert _wait(lambda: db.snapshot()["i.u"] == 0.25)
    for body, words in [({"signal": "nope", "value": 1}, "has no signal 'nope'"),
                        ({"signal": "i.u", "value": "abc"}, "'abc' is not a number"),
                        ({"signal": "cnt.count", "value": 3}, "use override"),
                        ({"signal": "i.u"}, "give a value"),
                        ({"value": 1}, "name a signal")]:
        status, r = _http(gui, f"/api/systems/{name}/write", body)
        assert status == 400 and words in r["error"] and "\n" not in r["error"], (body, r)
    status, r = _http(gui, f"/api/systems/{name}/control", {"command": "step", "n": 0})
    assert status == 400 and "whole number of ticks" in r["error"]
    status, r = _http(gui, f"/api/systems/{name}/control", {"command": "rtf", "rtf": "fast"})
    assert status == 400 and "not a number" in r["error"]
    status, r = _http(gui, f"/api/systems/{name}/control", {"command": "jump"})
    assert status == 400 and "unknown command" in r["error"]
    status, r = _http(gui, "/api/systems/nothere/snapshot")
    assert status == 400 and "no system 'nothere' is running" in r["error"]

    status, _ = _http(gui, f"/api/systems/{name}/override", {"signal": "g.y", "value": 7})
    assert status == 200 and _wait(lambda: db.snapshot().forced("g.y"))
    status, snap = _http(gui, f"/api/systems/{name}/snapshot")
    assert snap["values"][names.index("g.y")] == 7.0 and names.index("g.y") in snap["forced"]
    status, _ = _http(gui, f"/api/systems/{name}/release", {"signal": "g.y"})
    assert status == 200 and _wait(lambda: not db.snapshot().forced("g.y"))
    status, ev = _http(gui, f"/api/systems/{name}/events")
    assert [e["kind"] for e in ev["events"] if e["name"] == "g.y"][-2:] == ["override", "release"]
    status, st = _http(gui, f"/api/systems/{name}/stats")
    assert status == 200 and set(st["components"]) == {"cnt", "i", "g"} and st["components"]["cnt"]["count"] > 0

    _http(gui, f"/api/systems/{name}/control", {"command": "pause"})
    db.wait_state("paused")
    n0 = db.tick
    status, _ = _http(gui, f"/api/systems/{name}/control", {"command": "step", "n": "7"})
    assert status == 200 and _wait(lambda: db.tick == n0 + 7)
    time.sleep(0.1)
    assert db.tick == n0 + 7 and db.state == "paused"
    _http(gui, f"/api/systems/{name}/control", {"command": "resume"})
    db.wait_state("running")
    _http(gui, f"/api/systems/{name}/write", {"signal": "i.u", "value": 0})


def test_foreign_origins_hosts_and_requests_without_origin_are_refused(live, gui):
    name, db = live
    from websockets.exceptions import InvalidStatus

    for origin in ("http://evil.example", None):
        with pytest.raises(InvalidStatus) as exc:
            with _ws(gui, f"/ws/{name}", origin=origin):
                pass
        assert exc.value.response.status_code == 403
    status, r = _http(gui, f"/api/systems/{name}/control", {"command": "pause"}, headers={"Origin": "http://evil.example"})
    assert status == 403 and "Origin" in r["error"]
    time.sleep(0.05)
    assert db.state == "running"
    status, r = _http(gui, "/api/systems", headers={"Host": "evil.example"})
    assert status == 403 and "not served" in r["error"]


def test_a_token_server_refuses_requests_without_the_token(live):
    name, _ = live
    g = Gui(name, "--token", "s3cret-token-1")
    try:
        assert g.url.endswith("token=s3cret-token-1")
        assert _http(g, "/api/systems")[0] == 403
        assert _http(g, "/api/systems?token=wrong-token")[0] == 403
        status, data = _http(g, "/api/systems", headers={"X-Rtcosim-Token": "s3cret-token-1"})
        assert status == 200 and name in data["systems"]
        status, text = _http(g, "/?token=nope")
        assert status == 403 and "bad or missing token" in text
        from websockets.exceptions import InvalidStatus

        with pytest.raises(InvalidStatus):
            with _ws(g, f"/ws/{name}"):
                pass
        with _ws(g, f"/ws/{name}", headers={"Cookie": "rtcosim_gui_token=s3cret-token-1"}) as ws:
            assert json.loads(ws.recv(timeout=5))["type"] in ("snap", "stats", "events")
    finally:
        g.close()
    # bound to a non-loopback address, a token is made and printed
    g = Gui(name, "--host", "0.0.0.0")
    try:
        assert "token=" in g.url and any(line.startswith("token: ") for line in g.out), g.out
        assert _http(g, "/api/systems")[0] == 403
    finally:
        g.close()


def test_systems_start_only_from_files_of_the_configured_folder(tmp_path, test_fmus):
    folder = tmp_path / "systems"
    folder.mkdir()
    _system_file(folder, test_fmus, name="startable")
    (tmp_path / "outside.ssd").write_text((folder / "startable.ssd").read_text())
    (folder / "broken.ssd").write_text("<not a system")
    g = Gui("--ssp-folder", folder)
    name = f"started-{os.getpid()}"
    try:
        status, data = _http(g, "/api/systems")
        assert data["can_start"] and data["files"] == ["broken.ssd", "startable.ssd"]
        status, r = _http(g, "/api/start", {"file": "broken.ssd"})
        assert status == 400 and r["error"].startswith("broken.ssd did not start: error: "), r
        for bad in ("../outside.ssd", str(tmp_path / "outside.ssd"), "sub/startable.ssd", "nothere.ssd"):
            status, r = _http(g, "/api/start", {"file": bad})
            assert status == 400 and "paths are not accepted" in r["error"], r
        status, r = _http(g, "/api/start", {"file": "startable.ssd", "name": name})
        assert status == 200 and r["name"] == name, r
        assert name in rtdb.list_systems()
        status, r = _http(g, "/api/start", {"file": "startable.ssd", "name": name})
        assert status == 400 and "already running" in r["error"]
        g.close()  # a run started from the page runs on without it
        assert name in rtdb.list_systems()
        g = Gui("--ssp-folder", folder)
        _http(g, f"/api/systems/{name}/control", {"command": "stop"})
        assert _wait(lambda: name not in rtdb.list_systems(), timeout=20)
    finally:
        g.close()
        _stop_if_running(name)
    with_no_folder = Gui()
    try:
        status, r = _http(with_no_folder, "/api/start", {"file": "startable.ssd"})
        assert status == 400 and "starting systems is off" in r["error"]
    finally:
        with_no_folder.close()


# ---------------------------------------------------------------------------------------------------
# the page in headless Chromium
# ---------------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def browser():
    if not os.path.exists(CHROMIUM):
        pytest.skip(f"{CHROMIUM} is missing (apt-get install chromium): the browser tests need Debian's Chromium")
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        pytest.skip("playwright is missing (pip install -e '.[test]'): the browser tests need it")
    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS, headless=True)
        yield b
        b.close()


def open_page(browser, gui, shots, *, timeout_ms=15000):
    """``(context, page)``: a new browser context showing ``gui``, once its first snapshot has
    arrived. ``page.errors`` collects the page's script errors and console errors; dialogs
    are accepted; ``page.shots`` is the folder for screenshots. The caller closes the context."""
    context = browser.new_context(viewport={"width": 1400, "height": 900})
    pg = context.new_page()
    pg.errors = []
    pg.on("pageerror", lambda e: pg.errors.append(str(e)))
    # (the browser logs every refused request, 4xx, as a console error: those are expected here)
    pg.on("console", lambda m: pg.errors.append(m.text)
          if m.type == "error" and "Failed to load resource" not in m.text else None)
    pg.on("dialog", lambda d: d.accept())
    pg.shots = shots
    pg.goto(gui.url)
    pg.wait_for_function("window.gui && window.gui.snap !== null", timeout=timeout_ms)
    return context, pg


@contextlib.contextmanager
def shown_page(browser, gui, shots, *, timeout_ms=15000):
    """A page fixture's body: the page of ``open_page``; afterwards the context is closed and
    the page must have had no script or console error."""
    context, pg = open_page(browser, gui, shots, timeout_ms=timeout_ms)
    yield pg
    print(f"\nscreenshots: {shots}")
    context.close()
    assert not pg.errors, pg.errors


@pytest.fixture
def page(browser, gui, tmp_path):
    with shown_page(browser, gui, tmp_path) as pg:
        yield pg


def _shot(pg, view, name=None):
    if view:
        pg.click(f"nav .tab[data-view={view}]")
        pg.wait_for_timeout(600)
    pg.screenshot(path=str(pg.shots / f"{name or view}.png"), full_page=True)


def _row(pg, signal):
    return pg.locator(f'#signals tr[data-signal="{signal}"]')


def _page_tick(pg):
    return pg.evaluate("window.gui.snap.tick")


def test_the_page_lists_the_system_and_shows_every_view(page, live):
    name, db = live
    assert name in page.locator("#system-select option").all_inner_texts()
    assert page.locator("#system-select").input_value() == name
    page.wait_for_function("document.querySelector('#state').textContent === 'running'")
    assert _row(page, "cnt.count").count() == 1
    # the search filters by name, unit, component and causality
    visible = lambda: page.locator("#signals tbody tr:not([hidden])").evaluate_all(  # noqa: E731
        "rs => rs.map(r => r.dataset.signal)")
    page.fill("#filter-name", "cnt.count")
    assert visible() == ["cnt.count"]
    page.fill("#filter-name", "")
    units = sorted({s.unit for s in db.catalog.published if s.unit})
    if units:
        page.fill("#filter-unit", units[0])
        assert visible() and all(units[0] in (db.catalog.signal(s).unit or "") for s in visible())
        page.fill("#filter-unit", "")
    page.select_option("#filter-component", "g")
    shown = visible()
    assert shown and all(s.startswith("g.") for s in shown)
    page.select_option("#filter-causality", "output")
    assert visible() == ["g.y"]
    page.select_option("#filter-component", "")
    page.select_option("#filter-causality", "")
    _shot(page, "signals")
    # the diagram: one box per component, the connection with its live value, colour by u
    _shot(page, "diagram", "diagram-plain")
    assert page.locator("#diagram .box").count() == 3
    assert page.locator('#diagram text[data-link="g.u"]').count() == 1
    page.wait_for_function("document.querySelector('#diagram text[data-link=\"g.u\"]').textContent.startsWith('u = ')")
    page.select_option("#color-by", "u")
    page.wait_for_function("document.querySelector('#diagram .box[data-component=\"g\"] .color-value').textContent"
                           ".startsWith('u = ')")
    fills = page.locator("#diagram .box rect").evaluate_all("rs => rs.map(r => r.getAttribute('fill'))")
    assert fills.count("#eaeef2") == 1  # cnt has no u
    _shot(page, None, "diagram")
    # statistics: every FMU's step-cost percentiles, live
    page.click("nav .tab[data-view=stats]")
    page.wait_for_function("document.querySelectorAll('#stats-table tbody tr').length === 4")
    rows = page.locator("#stats-table tbody tr").evaluate_all("rs => rs.map(r => r.dataset.stat)")
    assert rows == ["tick turnaround", "cnt", "i", "g"]
    c1 = int(page.locator('#stats-table tr[data-stat="cnt"] td').nth(1).inner_text())
    page.wait_for_function(f"Number(document.querySelector('#stats-table tr[data-stat=\"cnt\"] td:nth-child(2)')"
                           f".textContent) > {c1}")
    assert page.locator("#deadline-misses").inner_text().isdigit()
    _shot(page, None, "stats")
    _shot(page, "events")


def test_live_traces_match_the_rtdb(page, live):
    name, db = live
    _row(page, "cnt.count").locator(".plot-check").check()
    page.click("nav .tab[data-view=plots]")
    published = [s.name for s in db.catalog.published]
    for sig in published:
        if sig != "cnt.count":
            page.fill("#trace-add", sig)
            page.click("#trace-add-btn")
    assert page.locator("#legend .item").count() == len(published) >= 10
    page.fill("#xy-x", "cnt.t_end")
    page.fill("#xy-y", "g.y")
    page.click("#xy-set")
    # 20 Hz or better: distinct ticks pushed into the plots in one second of wall time
    f0 = page.evaluate("window.gui.frames")
    page.wait_for_timeout(1000)
    frames = page.evaluate("window.gui.frames") - f0
    assert frames >= 20, f"{frames} plot updates in 1 s"
    fps = page.evaluate("window.gui.frameTimes.length")
    _shot(page, None, "plots")
    # every point of the count trace is (time of tick n, n)
    points = page.evaluate("""(() => { const t = window.gui.plot.traces.find(t => t.name === 'cnt.count');
                               const out = []; for (let k = 0; k < t.ring.len; k++) out.push(t.ring.at(k)); return out; })()""")
    assert len(points) >= 20
    for t, v in points:
        assert t == db.catalog.time_of(int(v)), (t, v)
    # paused, the page's last point is the RTDB's snapshot
    db.pause()
    db.wait_state("paused")
    n = db.snapshot().tick  # (db.tick counts the ticks done: one more)
    page.wait_for_function(f"window.gui.snap.tick === {n} && window.gui.snap.state === 'paused'")
    snap = db.snapshot()
    last = page.evaluate("window.gui.plot.traces.find(t => t.name === 'cnt.count').ring.last()")
    assert last == [snap.time, snap["cnt.count"]] and snap["cnt.count"] == n
    legend = page.locator('#legend .item[data-trace="g.y"] .trace-value').inner_text()
    assert float(legend) == pytest.approx(snap["g.y"], rel=1e-6)
    xy_last = page.evaluate("window.gui.xy.ring.last()")
    assert xy_last == [snap["cnt.t_end"], snap["g.y"]]
    db.resume()
    db.wait_state("running")
    assert fps >= 20, f"the page drew {fps} frames in the last second"


def test_a_value_set_in_the_page_reaches_the_simulation_and_pause_and_step_work(page, live):
    name, db = live
    row = _row(page, "i.u")
    row.locator("input.new-value").fill("0.5")
    row.locator(".set-btn").click()
    page.wait_for_function("document.querySelector('#message').textContent.includes('i.u = 0.5')")
    assert _wait(lambda: db.snapshot()["i.u"] == 0.5)
    page.wait_for_function("document.querySelector('#signals tr[data-signal=\"i.u\"] td.value').textContent === '0.5'")
    page.click("#pause-btn")
    page.wait_for_function("document.querySelector('#state').textContent === 'paused'")
    assert db.state == "paused"
    snap0 = db.snapshot()
    n0, x0 = snap0.tick, snap0["i.x"]
    page.fill("#step-n", "25")
    page.click("#step-btn")
    assert _wait(lambda: db.snapshot().tick == n0 + 25)
    page.wait_for_function(f"document.querySelector('#tick').textContent === '{n0 + 25}'")
    time.sleep(0.2)
    assert db.snapshot().tick == n0 + 25 and db.state == "paused"
    x1 = db.snapshot()["i.x"]
    assert x1 - x0 == pytest.approx(0.5 * H * 25, rel=1e-9)  # Integrator: x += u*h every tick
    shown = float(_row(page, "i.x").locator("td.value").inner_text())
    assert shown == pytest.approx(x1, rel=1e-6)
    page.fill("#step-n", "1")
    page.click("#step-btn")  # one more: exactly one tick
    assert _wait(lambda: db.snapshot().tick == n0 + 26)
    time.sleep(0.2)
    assert db.snapshot().tick == n0 + 26 and db.state == "paused"
    _shot(page, "signals", "paused-after-steps")
    events = [e for e in db.events() if e.kind == "step"]
    assert [e.value for e in events[-2:]] == [25, 1]
    # the real-time factor
    page.fill("#rtf-input", "2")
    page.click("#rtf-btn")
    page.click("#resume-btn")
    page.wait_for_function("document.querySelector('#state').textContent === 'running'")
    assert _wait(lambda: db.rtf == 2.0)
    page.wait_for_function("document.querySelector('#rt-info').textContent.includes('x2')")
    page.fill("#rtf-input", "1")
    page.click("#rtf-btn")
    assert _wait(lambda: db.rtf == 1.0)
    db.write("i.u", 0)


def test_an_override_shows_and_releases(page, live):
    name, db = live
    row = _row(page, "g.y")
    row.locator("input.new-value").fill("42")
    row.locator(".override-btn").click()
    assert _wait(lambda: db.snapshot().forced("g.y"))
    page.wait_for_function("document.querySelector('#signals tr[data-signal=\"g.y\"]').classList.contains('forced')")
    assert row.locator(".forced-badge").inner_text() == "forced"
    assert row.locator("td.value").inner_text() == "42"
    assert db.snapshot()["g.y"] == 42.0
    # shown in the plots' legend too
    page.click("nav .tab[data-view=plots]")
    page.fill("#trace-add", "g.y")
    page.click("#trace-add-btn")
    page.wait_for_function("document.querySelector('#legend .item[data-trace=\"g.y\"] .trace-value')"
                           ".textContent === '42 (forced)'")
    _shot(page, "signals", "override")
    # a set on it is refused while the override holds, with the reason in the page
    row.locator("input.new-value").fill("1")
    row.locator(".set-btn").click()
    page.wait_for_function("document.querySelector('#message').className === 'error'")
    assert "use override" in page.locator("#message").inner_text()
    row.locator(".release-btn").click()
    assert _wait(lambda: not db.snapshot().forced("g.y"))
    page.wait_for_function("!document.querySelector('#signals tr[data-signal=\"g.y\"]').classList.contains('forced')")
    assert row.locator(".forced-badge").count() == 0
    _shot(page, None, "released")


def test_bad_input_gives_a_clear_message_in_the_page(page, live):
    name, db = live
    cases = [(lambda: (_row(page, "i.u").locator("input.new-value").fill("abc"),
                       _row(page, "i.u").locator(".set-btn").click()), "'abc' is not a number"),
             (lambda: (_row(page, "cnt.count").locator("input.new-value").fill("1.5"),
                       _row(page, "cnt.count").locator(".override-btn").click()), "is not an integer"),
             (lambda: (_row(page, "cnt.count").locator("input.new-value").fill("3"),
                       _row(page, "cnt.count").locator(".set-btn").click()), "it is an output; use override"),
             (lambda: (_row(page, "i.u").locator("input.new-value").fill(""),
                       _row(page, "i.u").locator(".set-btn").click()), "give a value"),
             (lambda: (page.fill("#step-n", "0"), page.click("#step-btn")), "whole number of ticks"),
             (lambda: (page.fill("#rtf-input", "fast"), page.click("#rtf-btn")), "is not a number")]
    for i, (act, words) in enumerate(cases):
        page.evaluate("document.querySelector('#message').textContent = ''")
        act()
        page.wait_for_function("document.querySelector('#message').textContent !== ''")
        text = page.locator("#message").inner_text()
        assert words in text and page.locator("#message").get_attribute("class") == "error", (words, text)
        assert "Traceback" not in text and "\n" not in text
        if i == 0:
            _shot(page, None, "bad-value")
    page.click("nav .tab[data-view=plots]")
    page.fill("#trace-add", "nope.nothing")
    page.click("#trace-add-btn")
    page.wait_for_function("document.querySelector('#message').textContent.includes(\"no signal 'nope.nothing'\")")
    _shot(page, None, "bad-signal")
    assert db.state == "running" and not db.snapshot().forced("cnt.count")


def test_a_bad_token_is_refused_and_the_right_one_opens_the_page(browser, live, tmp_path):
    name, db = live
    g = Gui(name, "--token", "page-token-1234")
    try:
        context = browser.new_context()
        pg = context.new_page()
        for url in (g.base + "/", g.base + "/?token=wrong"):
            resp = pg.goto(url)
            assert resp.status == 403
            assert "token" in pg.locator("#refused").inner_text()
        pg.screenshot(path=str(tmp_path / "bad-token.png"))
        resp = pg.goto(g.url)
        assert resp.status == 200
        pg.wait_for_function("window.gui && window.gui.snap !== null", timeout=15000)  # the WebSocket got in too
        assert pg.locator("#system-select").input_value() == name
        pg.screenshot(path=str(tmp_path / "good-token.png"))
        print(f"\nscreenshots: {tmp_path}")
        context.close()
    finally:
        g.close()


def test_start_and_stop_from_the_page(browser, tmp_path, test_fmus):
    folder = tmp_path / "systems"
    folder.mkdir()
    _system_file(folder, test_fmus, name="fromthepage")
    g = Gui("--ssp-folder", folder)
    name = f"page-{os.getpid()}"
    try:
        context = browser.new_context(viewport={"width": 1400, "height": 900})
        pg = context.new_page()
        pg.on("dialog", lambda d: d.accept())
        pg.goto(g.url)
        pg.wait_for_selector("#start-box:not([hidden])")
        assert pg.locator("#start-file option").all_inner_texts() == ["fromthepage.ssd"]
        pg.fill("#start-name", name)
        pg.click("#start-btn")
        pg.wait_for_function(f"window.gui.system === '{name}' && window.gui.catalog.name === '{name}' && "
                             "window.gui.snap && window.gui.snap.state === 'running'", timeout=30000)
        assert pg.locator("#system-select").input_value() == name and name in rtdb.list_systems()
        pg.screenshot(path=str(tmp_path / "started.png"))
        pg.click("#stop-btn")
        assert _wait(lambda: name not in rtdb.list_systems(), timeout=20)
        context.close()
    finally:
        g.close()
        _stop_if_running(name)


def test_run_with_gui_serves_the_page_for_the_run_and_ends_it_with_the_run(tmp_path, test_fmus):
    ssd = _system_file(tmp_path, test_fmus, name="withgui")
    name = f"withgui-{os.getpid()}"
    proc = subprocess.Popen([sys.executable, "-m", "io_clients.cli", "run", str(ssd), "--name", name, "--gui",
                             "--realtime", "--stop-time", "none"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    try:
        line = proc.stdout.readline()
        assert line.startswith("rtcosim gui: ") and f"system={name}" in line, line
        g = type("G", (), {})()
        g.base = line.split(": ", 1)[1].split("?")[0].rstrip("/")
        g.host = g.base.split("//", 1)[1]
        assert _wait(lambda: name in rtdb.list_systems(), timeout=30)
        status, data = _http(g, "/api/systems")
        assert status == 200 and name in data["systems"]
        status, _ = _http(g, f"/api/systems/{name}/control", {"command": "stop"})
        assert status == 200
        out, err = proc.communicate(timeout=30)
        assert proc.returncode == 0 and "stopped by a client" in out and "Traceback" not in err, err
        with pytest.raises(urllib.error.URLError):
            urllib.request.urlopen(g.base + "/api/systems", timeout=5)
    finally:
        if proc.poll() is None:
            proc.kill()


def test_which_hosts_count_as_loopback():
    from io_clients.gui.server import is_loopback

    assert all(is_loopback(h) for h in ("127.0.0.1", "127.0.0.2", "localhost", "::1", "[::1]"))
    assert not any(is_loopback(h) for h in ("0.0.0.0", "", "192.168.1.4", "evil.example", "localhost.evil.example"))
