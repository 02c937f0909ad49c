"""``rtcosim gui``: the recordings, driver station, top view and diagram views in a real browser.

Recordings are made of the test system of test_gui.py (Counter ``count`` equals the tick,
Integrator ``x`` grows by ``u*h`` a tick) into a recordings folder of the test's own; they
are read back with the project's reader (io_clients.recording.open_recording). The driver
station, top view and diagram run on the example vehicle (ssp_configs/vehicle, built from
fmus/ by the ``vehicle`` fixture) at its 1 ms base step in real time: throttle is 0..1,
steering wheel angle in rad positive to the left, so holding the up arrow must make x grow
and holding the left arrow too must make the yaw angle psi grow.

Screenshots of each view are kept as artifacts in build/gui-screenshots/TEST/ (pytest's own
tmp folders are pruned by later runs; ``pytest -s`` prints the folder).
"""
# ruff: noqa: F811  (the fixtures imported from test_gui are parameters here)
from __future__ import annotations

import itertools
import math
import os
import time
from pathlib import Path

import pytest

import rtdb
from io_clients.recording import open_recording
from tests.conftest import live_system
from tests.test_gui import Gui, _http, browser, live, open_page, shown_page  # noqa: F401  (fixtures)
from tests.test_run_control import _wait

ROOT = Path(__file__).resolve().parents[1]
ARTIFACTS = ROOT / "build" / "gui-screenshots"


def _shots_folder(request) -> Path:
    path = ARTIFACTS / request.node.name
    path.mkdir(parents=True, exist_ok=True)
    for old in path.glob("*.png"):
        old.unlink()
    return path


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    return tmp_path_factory.mktemp("recordings")


@pytest.fixture(scope="module")
def gui(live, folder):
    g = Gui(live[0], "--recordings", folder)
    yield g
    g.close()


PAGE_TIMEOUT_MS = 20000  # the first snapshot of a page, on a loaded machine


@pytest.fixture
def page(browser, gui, request):
    with shown_page(browser, gui, _shots_folder(request), timeout_ms=PAGE_TIMEOUT_MS) as pg:
        yield pg


def _tab(pg, view):
    pg.click(f"nav .tab[data-view={view}]")


def _shot(pg, name):
    pg.wait_for_timeout(300)
    pg.screenshot(path=str(pg.shots / f"{name}.png"), full_page=True)


def _message(pg, words, kind=None):
    pg.wait_for_function("words => document.querySelector('#message').textContent.includes(words)", arg=words,
                         timeout=20000)
    text = pg.locator("#message").inner_text()
    assert "Traceback" not in text and "\n" not in text, text
    if kind:
        assert pg.locator("#message").get_attribute("class") == kind, text
    return text


def _clear_message(pg):
    pg.evaluate("document.querySelector('#message').textContent = ''")


def _record_in_page(pg, file, seconds):
    _tab(pg, "recordings")
    pg.fill("#rec-file", file)
    pg.click("#rec-start")
    _message(pg, f"into {file}")
    pg.wait_for_timeout(int(seconds * 1000))
    pg.click("#rec-stop")
    _message(pg, "the file is complete", "ok")


def _recording(gui, file):
    status, data = _http(gui, "/api/recordings")
    assert status == 200
    return next(r for r in data["recordings"] if r["file"] == file)


# ---------------------------------------------------------------------------------------------------
# recordings
# ---------------------------------------------------------------------------------------------------
def test_a_recording_started_in_the_page_is_a_valid_mcap_file_with_its_metadata_listed(page, live, gui, folder):
    _name, db = live
    _record_in_page(page, "run1", 1.5)
    path = folder / "run1.mcap"
    with open_recording(path) as rec:
        assert rec.complete and not rec.problem and rec.end["end_reason"] == "interrupted"
        assert rec.system == db.catalog.system and rec.base_step == pytest.approx(0.01)
        ticks = rec.ticks
        assert len(ticks) >= 50  # 1.5 s at 100 ticks a second, less what the load costs
        assert (ticks[1:] - ticks[:-1] == 1).all()  # every tick, none lost
        assert (rec.values("cnt.count") == ticks).all()  # Counter's count is the tick
        assert rec.times[0] == pytest.approx(db.catalog.time_of(int(ticks[0])))
        n = len(ticks)
    # and for the mcap library's own seeking reader (it needs the summary and footer): one message a tick
    from mcap.reader import make_reader

    with open(path, "rb") as fh:
        summary = make_reader(fh).get_summary()
    by_topic = {ch.id: ch.topic for ch in summary.channels.values()}
    counts = {by_topic[k]: v for k, v in summary.statistics.channel_message_counts.items()}
    assert counts["/signals"] == n
    # the list shows it with the reader's figures
    row = page.locator('#rec-table tr[data-file="run1.mcap"] td')
    page.wait_for_function("document.querySelector('#rec-table tr[data-file=\"run1.mcap\"] td:nth-child(10)')"
                           "?.textContent === 'interrupted'")
    assert row.nth(3).inner_text() == db.catalog.system and int(row.nth(4).inner_text()) == n
    assert row.nth(9).inner_text() == "interrupted"
    _shot(page, "recordings")


def test_bad_file_names_and_values_get_a_message_in_the_page(page, live, gui, folder):
    name, _db = live
    if not any(f.endswith(".mcap") for f in os.listdir(folder)):  # one to play and to refuse overwriting
        assert _http(gui, "/api/recordings/start", {"system": name, "file": "run1"})[0] == 200
        time.sleep(0.3)
        assert _http(gui, "/api/recordings/stop", {"file": "run1.mcap"})[0] == 200
    _tab(page, "recordings")
    page.wait_for_selector(".play-btn")
    before = sorted(os.listdir(folder))
    for bad, words in [("../escape", "without '/' or '..'"), ("sub/dir", "without '/' or '..'"),
                       ("/tmp/abs", "without '/' or '..'"), ("", "give a file name"),
                       ("bad name!", "use letters, digits")]:
        _clear_message(page)
        page.fill("#rec-file", bad)
        page.click("#rec-start")
        _message(page, words, "error")
    if "run1.mcap" in before:  # never overwritten (else another test's recordings are there)
        _clear_message(page)
        page.fill("#rec-file", "run1.mcap")
        page.click("#rec-start")
        _message(page, "already exists", "error")
    _clear_message(page)
    page.fill("#rec-file", "no-such-signals")
    page.fill("#rec-signals", "nope.*")
    page.click("#rec-start")
    text = _message(page, "recording no-such-signals.mcap did not start", "error")
    assert "nope.*" in text
    page.fill("#rec-signals", "")
    _shot(page, "recordings-bad-name")
    assert sorted(os.listdir(folder)) == before and not (folder.parent / "escape.mcap").exists()
    # the player's and compare's numbers
    _clear_message(page)
    page.fill("#play-speed", "fast")
    page.locator(".play-btn").first.click()
    _message(page, "'fast' is not a number", "error")
    page.fill("#play-speed", "1")
    _clear_message(page)
    page.fill("#cmp-tol", "-1")
    page.click("#cmp-btn")
    _message(page, "give a non-negative number", "error")
    page.fill("#cmp-tol", "0")
    # the top view's and driver station's signal names
    _tab(page, "topview")
    _clear_message(page)
    page.fill("#tv-x", "nope.x")
    page.click("#tv-set")
    _message(page, "top view: x: no signal 'nope.x'", "error")
    _shot(page, "topview-bad-signal")
    # through the API too: names outside the folder are refused for every action
    for path, body in [("/api/recordings/play", {"file": "../x.mcap"}), ("/api/recordings/compare", {"a": "/etc/passwd", "b": "x"}),
                       ("/api/recordings/start", {"system": name, "file": "..\\x"}),
                       ("/api/recordings/start", {"system": "nothere", "file": "ok"}),
                       ("/api/recordings/stop", {"file": "never.mcap"})]:
        status, r = _http(gui, path, body)
        assert status == 400 and "\n" not in r["error"] and "Traceback" not in r["error"], r


def test_a_closed_tab_ends_its_recording_with_a_complete_file(browser, live, gui, folder, request):
    context, pg = open_page(browser, gui, _shots_folder(request), timeout_ms=PAGE_TIMEOUT_MS)
    _tab(pg, "recordings")
    pg.fill("#rec-file", "closed-tab")
    pg.click("#rec-start")
    _message(pg, "into closed-tab.mcap")
    pg.wait_for_timeout(1000)
    assert _recording(gui, "closed-tab.mcap")["recording"]
    _shot(pg, "recording-before-the-tab-closes")
    context.close()  # the tab goes, mid-recording
    assert _wait(lambda: not _recording(gui, "closed-tab.mcap")["recording"], timeout=30)
    with open_recording(folder / "closed-tab.mcap") as rec:
        assert rec.complete and not rec.problem and rec.end["end_reason"] == "interrupted"
        assert len(rec.ticks) >= 30 and (rec.values("cnt.count") == rec.ticks).all()
    r = _recording(gui, "closed-tab.mcap")
    assert r["complete"] and r["end_reason"] == "interrupted"


def test_playback_moves_rtdb_values_with_pause_seek_speed_and_loop(page, live, gui, folder):
    _name, _db = live
    if not (folder / "play-src.mcap").exists():
        _record_in_page(page, "play-src", 2.0)
    with open_recording(folder / "play-src.mcap") as rec:
        t_first, t_last = float(rec.times[0]), float(rec.times[-1])
        first_tick, last_tick = int(rec.ticks[0]), int(rec.ticks[-1])
    player = "play-play-src"
    try:
        _tab(page, "recordings")
        page.fill("#play-speed", "1")
        page.check("#play-loop")
        page.locator('#rec-table tr[data-file="play-src.mcap"] .play-btn').click()
        page.wait_for_function(f"window.gui.system === '{player}' && window.gui.snap && window.gui.snap.state === 'running'",
                               timeout=30000)
        assert player in rtdb.list_systems()
        with rtdb.attach(player) as pdb:
            # the recorded values, published: Counter's count is the recorded tick
            s0 = pdb.snapshot()
            assert first_tick <= s0.tick <= last_tick and s0["cnt.count"] == s0.tick
            assert _wait(lambda: pdb.snapshot().tick != s0.tick, timeout=5)
            assert not page.locator("#pb-panel").is_hidden()
            _tab(page, "recordings")
            _shot(page, "playback")
            # pause: the published tick holds
            page.click("#pb-pause")
            assert _wait(lambda: pdb.snapshot()["play.paused"], timeout=5)
            held = pdb.snapshot().tick
            time.sleep(0.3)
            assert pdb.snapshot().tick == held and pdb.state == "paused"
            # seek, while paused: the first recorded tick at or after the time asked for
            t_seek = round(t_first + 0.5 * (t_last - t_first), 2)
            page.fill("#pb-seek-t", str(t_seek))
            page.click("#pb-seek-btn")
            assert _wait(lambda: pdb.snapshot()["play.seek"] == pytest.approx(t_seek), timeout=5)
            page.click("#pb-resume")
            assert _wait(lambda: not pdb.snapshot()["play.paused"], timeout=5)
            s1 = pdb.snapshot()
            assert s1["play.time"] >= t_seek - 1e-9 and s1.tick >= first_tick + round((t_seek - t_first) / 0.01) - 1
            # speed 4: the recorded time runs 4x the wall clock, and the loop starts over
            page.fill("#pb-speed", "4")
            page.click("#pb-speed-btn")
            assert _wait(lambda: pdb.snapshot()["play.speed"] == 4.0, timeout=5)
            a = pdb.snapshot()
            w0 = time.monotonic()
            time.sleep(0.25)
            b = pdb.snapshot()
            if b["play.loops"] == a["play.loops"]:  # (not across a loop's start)
                rate = (b["play.time"] - a["play.time"]) / (time.monotonic() - w0)
                assert 2.0 < rate < 5.0, rate  # 4x, blurred by the poll of the snapshot on a loaded machine
            assert _wait(lambda: pdb.snapshot()["play.loops"] >= 1, timeout=20)
            page.wait_for_function("Number(document.querySelector('#pb-loops').textContent) >= 1")
            page.click("#pb-stop")
        assert _wait(lambda: player not in rtdb.list_systems(), timeout=20)
    finally:
        if player in rtdb.list_systems():
            with rtdb.attach(player) as pdb:
                pdb.stop()


def test_compare_shows_the_tolerance_report_and_plot(page, live, gui, folder):
    name, _db = live
    # two recordings of overlapping stretches of the run: a from 0 to 1 s, b from 0.5 to 1.5 s
    if not (folder / "cmp-b.mcap").exists():
        for what, body in [("start", {"system": name, "file": "cmp-a"}), ("start", {"system": name, "file": "cmp-b"}),
                           ("stop", {"file": "cmp-a.mcap"}), ("stop", {"file": "cmp-b.mcap"})]:
            status, r = _http(gui, f"/api/recordings/{what}", body)
            assert status == 200, r
            time.sleep(0.5)
    _tab(page, "recordings")
    page.wait_for_selector('#cmp-a option[value="cmp-a.mcap"]', state="attached")
    # a recording against itself: every signal inside a zero tolerance
    page.select_option("#cmp-a", "cmp-a.mcap")
    page.select_option("#cmp-b", "cmp-a.mcap")
    page.click("#cmp-btn")
    page.wait_for_function("window.gui.rec.lastCompare && window.gui.rec.lastCompare.b === 'cmp-a.mcap'", timeout=60000)
    r = page.evaluate("window.gui.rec.lastCompare")
    with open_recording(folder / "cmp-a.mcap") as rec:
        n_signals = len(rec.names)
    assert r["failed"] == 0 and r["passed"] == n_signals == page.locator("#cmp-table tbody tr").count()
    assert all(x["max_abs"] == 0 for x in r["results"])
    page.wait_for_function("document.querySelector('#cmp-plot').naturalWidth > 100")
    _shot(page, "compare-same")
    # the overlapping recordings: equal on their common ticks, but not the same ticks (the 'time' row fails)
    page.select_option("#cmp-b", "cmp-b.mcap")
    page.fill("#cmp-signals", "cnt.count,i.x")
    page.click("#cmp-btn")
    page.wait_for_function("window.gui.rec.lastCompare.b === 'cmp-b.mcap'", timeout=60000)
    r = page.evaluate("window.gui.rec.lastCompare")
    rows = {x["name"]: x for x in r["results"]}
    assert set(rows) == {"time", "cnt.count", "i.x"} and not rows["time"]["passed"] and r["failed"] == 1
    assert rows["cnt.count"]["passed"] and rows["cnt.count"]["max_abs"] == 0 and rows["cnt.count"]["points"] >= 20
    assert "differ in ticks" in rows["time"]["note"]
    assert page.locator('#cmp-table tr[data-signal="time"] td').nth(6).inner_text() == "FAIL"
    assert "failed" in page.locator("#cmp-summary").inner_text()
    page.wait_for_function("document.querySelector('#cmp-plot').naturalWidth > 100")
    _shot(page, "compare")


# ---------------------------------------------------------------------------------------------------
# the vehicle: diagram, top view, driver station
# ---------------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def vehicle(tmp_path_factory):
    from orchestrator.fmubuild import build_tree

    build_tree(ROOT)
    ssp = ROOT / "ssp_configs" / "vehicle.ssp"
    with live_system(ssp, stop_timeout=30) as live_run:
        yield live_run


@pytest.fixture(scope="module")
def vgui(vehicle, tmp_path_factory):
    g = Gui(vehicle[0], "--recordings", tmp_path_factory.mktemp("vrec"))
    yield g
    g.close()


@pytest.fixture
def vpage(browser, vgui, request):
    with shown_page(browser, vgui, _shots_folder(request), timeout_ms=PAGE_TIMEOUT_MS) as pg:
        yield pg


def _overlap(a, b, pad=0.0):
    return (a["x"] < b["x"] + b["width"] + pad and b["x"] < a["x"] + a["width"] + pad
            and a["y"] < b["y"] + b["height"] + pad and b["y"] < a["y"] + a["height"] + pad)


def test_the_vehicle_diagram_is_readable_and_coloured_by_a_signal(vpage, vehicle):
    _name, db = vehicle
    _tab(vpage, "diagram")
    comps = [c.name for c in db.catalog.components]
    boxes = vpage.locator("#diagram .box").evaluate_all("gs => gs.map(g => g.dataset.component)")
    assert sorted(boxes) == sorted(comps + ["(system inputs)", "(system outputs)"])
    vpage.wait_for_function("[...document.querySelectorAll('#diagram .edge text[data-link]')].every(t => t.textContent.includes(' = '))")
    boxes = vpage.evaluate("[...document.querySelectorAll('#diagram .box')].map(g => { const b = g.getBBox(); "
                           "const m = g.transform.baseVal.consolidate().matrix; return {n: g.dataset.component, "
                           "x: b.x + m.e, y: b.y + m.f, width: b.width, height: b.height}; })")
    labels = vpage.evaluate("[...document.querySelectorAll('#diagram g.edge > rect.label-bg')].map(r => r.getBBox())"
                            ".map(b => ({x: b.x, y: b.y, width: b.width, height: b.height}))")
    view = vpage.evaluate("(() => { const v = document.querySelector('#diagram').viewBox.baseVal; "
                          "return {width: v.width, height: v.height}; })()")
    _shot(vpage, "vehicle-diagram")
    # no connection runs through a component: points along each line, but near its own ends
    crossings = vpage.evaluate("""(boxes) => { const out = [];
        for (const g of document.querySelectorAll('#diagram g.edge')) { const path = g.querySelector('path'); if (!path) continue;
          const L = path.getTotalLength();
          for (let i = 1; i < 60; i++) { const p = path.getPointAtLength(L * i / 60);
            for (const b of boxes) if (p.x > b.x + 3 && p.x < b.x + b.width - 3 && p.y > b.y + 3 && p.y < b.y + b.height - 3)
              out.push([g.dataset.src, g.dataset.dst, b.n]); } }
        return out; }""", boxes)
    assert not crossings, crossings
    for i, a in enumerate(boxes):  # no two components overlap, and every one is inside the drawing
        assert a["x"] >= 0 and a["y"] >= 0 and a["x"] + a["width"] <= view["width"] + 1
        assert a["y"] + a["height"] <= view["height"] + 1, a
        for b in boxes[i + 1:]:
            assert not _overlap(a, b, pad=10), (a, b)
    for i, a in enumerate(labels):  # the connections' value labels cover no component and no other label
        for b in boxes:
            assert not _overlap(a, b), (a, b)
        for b in labels[i + 1:]:
            assert not _overlap(a, b), (a, b)
    # coloured by vx: the components that have it, on a blue-to-red scale by value
    vpage.select_option("#color-by", "vx")
    vpage.wait_for_function("document.querySelector('#diagram .box[data-component=\"chassis\"] .color-value')"
                            ".textContent.startsWith('vx = ')")
    fills = dict(vpage.evaluate("[...document.querySelectorAll('#diagram .box')].map(g => [g.dataset.component, "
                                "g.querySelector('rect').getAttribute('fill')])"))
    have_vx = {c for c in comps if f"{c}.vx" in {s.name for s in db.catalog.published}}
    assert have_vx >= {"chassis", "driver", "steering", "brake"}
    assert all(fills[c].startswith("hsl(") for c in have_vx) and fills["powertrain"] == "#eaeef2"
    _shot(vpage, "vehicle-diagram-vx")


def test_the_top_view_draws_the_pose_interpolated_between_snapshots(vpage, vehicle):
    _name, db = vehicle
    _tab(vpage, "topview")
    vpage.wait_for_function("window.gui.topview.shown !== null && window.gui.topview.samples.length > 5")
    assert vpage.evaluate("window.gui.topview.sig") == {"x": "chassis.x", "y": "chassis.y", "yaw": "chassis.psi"}
    # between snapshots, the pose drawn lies between the two snapshots around it
    trace = vpage.evaluate("""() => new Promise(done => { const out = []; const f = () => {
        const s = window.gui.topview.samples; out.push({shown: window.gui.topview.shown,
          snaps: s.slice(-20).map(p => ({tick: p.tick, x: p.x}))});  // a slow frame may draw between older ones
        if (out.length < 90) requestAnimationFrame(f); else done(out); }; requestAnimationFrame(f); })""")
    shown_x = [t["shown"]["x"] for t in trace]
    snaps = {s["tick"]: s["x"] for t in trace for s in t["snaps"]}
    lo, hi = min(snaps.values()), max(snaps.values())
    assert all(lo - 1e-9 <= x <= hi + 1e-9 for x in shown_x)  # never ahead of the server, never made up
    assert all(b >= a - 1e-9 for a, b in itertools.pairwise(shown_x))  # the car creeps forward: x only grows
    interpolated = [t for t in trace if not t["shown"]["exact"]]
    print(f"\ntop view: {len(trace)} frames drew {len(set(shown_x))} distinct poses from {len(snaps)} snapshots "
          f"({len(interpolated)} interpolated)")
    assert len(set(shown_x)) > len({t["shown"]["tick"] for t in trace}) or len(interpolated) > 10, \
        "the view moves only when a snapshot comes"
    _shot(vpage, "topview")
    # paused, the view is exactly the server's pose
    db.pause()
    db.wait_state("paused")
    snap = db.snapshot()
    vpage.wait_for_function(f"window.gui.snap.tick === {snap.tick} && window.gui.topview.shown.exact")
    shown = vpage.evaluate("window.gui.topview.shown")
    assert (shown["x"], shown["y"], shown["yaw"]) == (snap["chassis.x"], snap["chassis.y"], snap["chassis.psi"])
    # the car is drawn (red) at the centre of the canvas (the view follows it)
    red = vpage.evaluate("""() => { const c = document.querySelector('#topview'), ctx = c.getContext('2d');
        const d = ctx.getImageData(Math.floor(c.width / 2) - 4, Math.floor(c.height / 2) - 4, 9, 9).data; let n = 0;
        for (let i = 0; i < d.length; i += 4) if (d[i] > 180 && d[i + 1] < 80 && d[i + 2] < 80) n++; return n; }""")
    assert red > 20, red
    db.resume()
    db.wait_state("running")


def test_the_driver_station_keys_move_the_vehicle(vpage, vehicle):
    _name, db = vehicle
    _tab(vpage, "driver")
    m = vpage.evaluate("Object.fromEntries(Object.entries(window.gui.driver.map).map(([k, v]) => [k, v.signal]))")
    assert m == {"throttle": "throttle", "brake": "brake_pedal_force", "steer": "steering_wheel_angle",
                 "gear": "gear_selector"}
    # a mapping to a signal that is not there is refused with every problem named
    vpage.fill('#drv-map input[data-ctl="throttle"][data-key="signal"]', "nope.throttle")
    vpage.fill('#drv-map input[data-ctl="steer"][data-key="max"]', "lots")
    vpage.click("#drv-apply")
    text = _message(vpage, "driver mapping not applied", "error")
    assert "no signal 'nope.throttle'" in text and "'lots' is not a positive number" in text
    _shot(vpage, "driver-bad-mapping")
    vpage.click("#drv-defaults")
    vpage.check("#drv-enable")
    s0 = db.snapshot()
    x0, psi0, v0 = s0["chassis.x"], s0["chassis.psi"], s0["chassis.vx"]
    # throttle: up arrow held; the pedal rises at its rate limit (1.5 /s), not at once
    vpage.keyboard.down("ArrowUp")
    t0 = time.monotonic()
    assert _wait(lambda: db.snapshot()["throttle"] > 0, timeout=5)
    early = db.snapshot()["throttle"]
    assert early <= 1.5 * (time.monotonic() - t0) + 0.05, early
    assert _wait(lambda: db.snapshot()["throttle"] == 1.0, timeout=5)
    time.sleep(2.0)
    s1 = db.snapshot()
    assert s1["chassis.vx"] > v0 + 1.0 and s1["chassis.x"] > x0 + 2.0  # full throttle: faster, further along x
    assert abs(s1["chassis.psi"] - psi0) < 0.01  # straight on
    _shot(vpage, "driver")
    # left arrow too: the wheel turns left (positive), and so does the car (psi grows)
    vpage.keyboard.down("ArrowLeft")
    assert _wait(lambda: db.snapshot()["steering_wheel_angle"] == 1.0, timeout=5)
    time.sleep(1.5)
    s2 = db.snapshot()
    assert s2["chassis.psi"] > s1["chassis.psi"] + 0.1 and s2["chassis.yaw_rate"] > 0
    _tab(vpage, "topview")
    vpage.fill("#tv-width", "120")
    _shot(vpage, "topview-turning-left")  # the trail bends left (up on the screen)
    shown = vpage.evaluate("window.gui.topview.shown")
    assert shown["yaw"] > 0.1 and shown["y"] > 0
    _tab(vpage, "driver")
    vpage.keyboard.up("ArrowLeft")
    vpage.keyboard.up("ArrowUp")
    assert _wait(lambda: db.snapshot()["throttle"] == 0 and db.snapshot()["steering_wheel_angle"] == 0, timeout=5)
    # brake: down arrow; the car slows
    vpage.keyboard.down("ArrowDown")
    assert _wait(lambda: db.snapshot()["brake_pedal_force"] == 400.0, timeout=5)
    va = db.snapshot()["chassis.speed"]
    time.sleep(0.8)
    assert db.snapshot()["chassis.speed"] < va - 0.5
    vpage.keyboard.up("ArrowDown")
    assert _wait(lambda: db.snapshot()["brake_pedal_force"] == 0, timeout=5)
    # gear: Q down to N, E back up to D
    vpage.keyboard.press("q")
    assert _wait(lambda: db.snapshot()["gear_selector"] == 2, timeout=5)
    vpage.wait_for_function("document.querySelector('#drv-gear').textContent === 'N'")
    vpage.keyboard.press("e")
    assert _wait(lambda: db.snapshot()["gear_selector"] == 3, timeout=5)
    # unticked, keys do nothing
    vpage.uncheck("#drv-enable")
    vpage.keyboard.down("ArrowUp")
    time.sleep(0.3)
    vpage.keyboard.up("ArrowUp")
    assert db.snapshot()["throttle"] == 0
    assert math.isfinite(db.snapshot()["chassis.x"])


def test_a_gamepad_maps_to_the_same_controls(browser, vgui, vehicle, request):
    """No gamepad can be plugged into this machine: the page's navigator.getGamepads() is
    given one standard-mapping pad whose buttons and axes the test sets (the Gamepad API's
    own objects, read by the page's code as from a real pad)."""
    _name, db = vehicle
    context = browser.new_context(viewport={"width": 1400, "height": 900})
    context.add_init_script("""
        window.testPad = { id: 'test pad (STANDARD GAMEPAD)', connected: true, mapping: 'standard',
          axes: [0, 0, 0, 0], buttons: Array.from({ length: 17 }, () => ({ value: 0, pressed: false })) };
        navigator.getGamepads = () => [window.testPad];""")
    pg = context.new_page()
    errors = []
    pg.on("pageerror", lambda e: errors.append(str(e)))
    try:
        pg.goto(vgui.url)
        pg.wait_for_function("window.gui && window.gui.snap !== null", timeout=20000)
        _tab(pg, "driver")
        pg.check("#drv-enable")
        pg.wait_for_function("document.querySelector('#drv-pad').textContent.includes('test pad')")
        s0 = db.snapshot()
        pg.evaluate("window.testPad.buttons[7] = { value: 0.5, pressed: true }")  # right trigger half way
        assert _wait(lambda: db.snapshot()["throttle"] == 0.5, timeout=5)
        pg.evaluate("window.testPad.axes[0] = -1")  # left stick full left: steer left, positive
        assert _wait(lambda: db.snapshot()["steering_wheel_angle"] == 1.0, timeout=5)
        pg.evaluate("window.testPad.buttons[4] = { value: 1, pressed: true }")  # left bumper: one gear down
        assert _wait(lambda: db.snapshot()["gear_selector"] == s0["gear_selector"] - 1, timeout=5)
        pg.evaluate("window.testPad.buttons[4] = { value: 0, pressed: false }; window.testPad.buttons[5] = "
                    "{ value: 1, pressed: true }")
        assert _wait(lambda: db.snapshot()["gear_selector"] == s0["gear_selector"], timeout=5)
        pg.screenshot(path=str(_shots_folder(request) / "driver-gamepad.png"))
    finally:
        context.close()  # mid-drive, half throttle and the wheel turned: the server puts them back at rest
    assert _wait(lambda: db.snapshot()["throttle"] == 0 and db.snapshot()["steering_wheel_angle"] == 0, timeout=5)
    assert not errors, errors


def test_the_servers_end_ends_its_recordings_with_complete_files(live, tmp_path):
    name, _db = live
    g = Gui(name, "--recordings", tmp_path)
    try:
        status, r = _http(g, "/api/recordings/start", {"system": name, "file": "server-end"})
        assert status == 200, r
        time.sleep(0.5)
    finally:
        g.close()  # SIGTERM: the server stops its recorders before it goes
    with open_recording(tmp_path / "server-end.mcap") as rec:
        assert rec.complete and not rec.problem and rec.end["end_reason"] == "interrupted" and len(rec.ticks) > 0
