"""The page's I/O view (io_clients/gui/iopage.py) in headless Chromium, and its JSON API:
the mapping of a live system edited in the page, its problems listed at once, saved into
the system's folder, applied (the bridges restarted) and each endpoint's health live.

The system is tests/test_gui.py's (Counter, Integrator, Gain at h = 0.01 s in real time);
a datagram carrying u = 1.5 on the UDP endpoint sets i.u to 1.5 in the RTDB; with the
stale policy ``default`` (value -1, timeout 0.3 s) i.u becomes -1 once no datagram came
for 0.3 s, and the RTDB logs a ``stale`` event of i.u.
"""
from __future__ import annotations

import os
import socket
import struct
import subprocess
import sys
import textwrap

import pytest
import yaml

import rtdb
from io_clients.bridges import load_mapping, read_status
from tests.test_gui import CHROMIUM, Gui, _http, _system_file
from tests.test_gui import browser  # noqa: F401  (the fixture)
from tests.test_run_control import _start, _wait

BENCH = """\
endpoints:
  plat: {type: udp, bind: "127.0.0.1:0", receive: {fields: {u: d}}}
mappings:
  - {signal: i.u, endpoint: plat, field: u, direction: in}
"""


@pytest.fixture
def system(tmp_path, test_fmus):
    ssd = _system_file(tmp_path, test_fmus, "guiio")
    (tmp_path / "bench.yaml").write_text(BENCH)
    proc, db, name = _start(ssd.resolve(), "--stop-time", "none", "--realtime")
    old = subprocess.Popen([sys.executable, "-m", "io_clients.cli", "io", name, str(tmp_path / "bench.yaml")],
                           stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    assert _wait(lambda: read_status(name), timeout=30)
    gui = Gui(name)
    yield name, db, tmp_path, gui, old
    gui.close()
    try:
        db.stop()
    except rtdb.RtdbError:
        pass
    proc.communicate(timeout=30)
    for p in [old]:
        try:
            p.communicate(timeout=20)
        except subprocess.TimeoutExpired:
            p.kill()
            p.communicate()
    db.close()


def test_the_io_api_checks_saves_only_in_the_folder_and_reports_every_problem(system):
    name, db, folder, gui, old = system
    status, got = _http(gui, f"/api/systems/{name}/io")
    assert status == 200 and got["file"] == "bench.yaml" and got["folder"] == str(folder)
    assert got["document"]["mappings"] == [{"signal": "i.u", "endpoint": "plat", "field": "u", "direction": "in"}]
    assert [h["pid"] for h in got["health"]] == [old.pid]
    doc = got["document"]
    bad = {**doc, "mappings": [{**doc["mappings"][0], "unit": "furlongs"},
                               {"signal": "g.y", "endpoint": "nowhere", "direction": "out"}]}
    status, got = _http(gui, f"/api/systems/{name}/io/save", {"file": "bench.yaml", "document": bad})
    assert status == 400 and len(got["problems"]) == 2  # both at once, with the lines of the file to be saved
    assert any("mappings[0]: unit 'furlongs' is unknown" in p for p in got["problems"])
    assert any("mappings[1]: no endpoint named 'nowhere'" in p for p in got["problems"])
    assert (folder / "bench.yaml").read_text() == BENCH  # nothing written
    for file in ("../bench.yaml", "/tmp/x.yaml", "sub/x.yaml", "x.txt"):
        status, got = _http(gui, f"/api/systems/{name}/io/save", {"file": file, "document": doc})
        assert status == 400 and "give a bare name" in got["error"], file
    # against the system too: a signal it does not have
    status, got = _http(gui, f"/api/systems/{name}/io/check",
                        {"file": "b.yaml", "document": {**doc, "mappings": [{**doc["mappings"][0], "signal": "i.q"}]}})
    assert status == 400 and "has no signal 'i.q'" in got["problems"][0]
    # apply never signals a bridge that runs inside another program (here: this test's process)
    from io_clients.bridges import Bridge

    with Bridge(db, load_mapping(str(folder / "bench.yaml"))) as mine:
        mine.start()
        assert _wait(lambda: len(read_status(name)) == 2, timeout=10)
        status, got = _http(gui, f"/api/systems/{name}/io/apply", {"file": "bench.yaml"})
        assert status == 400 and f"inside another program (pid {os.getpid()})" in got["error"]
        assert old.poll() is None  # nothing was stopped


def test_edit_validate_save_apply_and_health_in_the_page(browser, system):  # noqa: F811
    name, db, folder, gui, old = system
    context = browser.new_context(viewport={"width": 1500, "height": 1000})
    pg = context.new_page()
    errors = []
    pg.on("pageerror", lambda e: errors.append(str(e)))
    shots = folder / "shots"
    shots.mkdir()
    try:
        pg.goto(gui.url)
        pg.wait_for_function("window.gui && window.gui.snap !== null", timeout=15000)
        pg.click("nav .tab[data-view=io]")
        pg.wait_for_function("document.querySelectorAll('#io-rows tbody tr').length === 1", timeout=10000)
        assert pg.input_value("#io-file") == "bench.yaml"
        assert pg.input_value('#io-rows tbody tr >> nth=0 >> [data-col="signal"]') == "i.u"
        # the running bridge's health is there already
        pg.wait_for_selector(f'#io-health tr[data-endpoint="plat"] td.pid:text("{old.pid}")', timeout=10000)
        # edit: a unit nobody knows on row 0, a new row towards an endpoint that does not exist
        row0 = pg.locator("#io-rows tbody tr").nth(0)
        row0.locator('[data-col="unit"]').fill("furlongs")
        pg.click("#io-add-row")
        row1 = pg.locator("#io-rows tbody tr").nth(1)
        row1.locator('[data-col="signal"]').fill("g.y")
        row1.locator('[data-col="endpoint"]').fill("viz")
        row1.locator('[data-col="direction"]').select_option("out")
        pg.click("#io-add-row")  # a row added and removed again leaves no trace
        pg.locator("#io-rows tbody tr").nth(2).locator(".io-remove").click()
        assert pg.locator("#io-rows tbody tr").count() == 2
        pg.click("#io-save")
        pg.wait_for_selector("#io-problems li", timeout=10000)
        problems = pg.locator("#io-problems li").all_inner_texts()
        assert len(problems) == 2, problems  # every problem at once
        assert "mappings[0]: unit 'furlongs' is unknown" in problems[0] or "furlongs" in problems[1]
        assert any("no endpoint named 'viz'" in p for p in problems)
        assert pg.locator("#io-rows tbody tr.bad").count() == 2
        assert (folder / "bench.yaml").read_text() == BENCH  # not saved
        pg.screenshot(path=str(shots / "io-problems.png"), full_page=True)
        # a broken endpoints text is caught in the page, one line
        pg.fill("#io-endpoints", "{nope")
        pg.click("#io-check")
        assert "endpoints: not valid JSON" in pg.locator("#io-problems li").first.inner_text()
        # fix: the zenoh endpoint added, the unit gone, a stale policy on the input
        pg.fill("#io-endpoints", '{"plat": {"type": "udp", "bind": "127.0.0.1:0", "receive": {"fields": {"u": "d"}}},'
                                 ' "viz": {"type": "zenoh"}}')
        row0.locator('[data-col="unit"]').fill("")
        row0.locator('[data-col="stale.policy"]').select_option("default")
        row0.locator('[data-col="stale.timeout"]').fill("0.3")
        row0.locator('[data-col="stale.value"]').fill("-1")
        row1.locator('[data-col="rate"]').fill("10")
        pg.click("#io-save")
        pg.wait_for_function("document.querySelector('#io-message').textContent.startsWith('saved bench.yaml')",
                             timeout=10000)
        assert pg.locator("#io-problems li").count() == 0
        saved = load_mapping(str(folder / "bench.yaml"))  # what the page saved is a valid mapping file
        assert [(m.signal, m.endpoint, m.direction) for m in saved.mappings] == [("i.u", "plat", "in"),
                                                                                ("g.y", "viz", "out")]
        assert saved.mappings[0].stale.policy == "default" and saved.mappings[0].stale.value == -1
        assert saved.mappings[1].rate == 10
        assert yaml.safe_load((folder / "bench.yaml").read_text())["endpoints"]["viz"] == {"type": "zenoh"}
        # apply: the old bridge stops (the run goes on), the new one runs both endpoints
        pg.click("#io-apply")
        pg.wait_for_function("document.querySelector('#io-message').textContent.startsWith('bridges of bench.yaml')",
                             timeout=40000)
        assert old.wait(timeout=20) == 0 and db.state == "running"
        (new,) = read_status(name)
        assert new["pid"] != old.pid and [e["name"] for e in new["endpoints"]] == ["plat", "viz"]
        pg.wait_for_selector(f'#io-health tr[data-endpoint="viz"] td.pid:text("{new["pid"]}")', timeout=10000)
        # health, live: a datagram drives i.u, then the input goes stale and takes its default
        port = int(new["endpoints"][0]["bound"].rpartition(":")[2])
        tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        tx.sendto(struct.pack("<d", 1.5), ("127.0.0.1", port))
        tx.close()
        assert _wait(lambda: db.snapshot()["i.u"] == 1.5, timeout=10)
        pg.wait_for_selector('#io-health tr[data-endpoint="plat"] td.rx:text("1")', timeout=10000)
        pg.wait_for_selector('#io-health tr[data-endpoint="plat"] td.stale-count:text("1")', timeout=10000)
        assert pg.inner_text('#io-health tr[data-endpoint="plat"] td.stale-now') == "i.u"
        assert _wait(lambda: db.snapshot()["i.u"] == -1.0, timeout=10)
        assert ("stale", "i.u") in [(e.kind, e.name) for e in db.events()]
        # the zenoh publisher at 10 Hz: its measured send rate shows (within the machine's noise)
        pg.wait_for_function("Number(document.querySelector('#io-health tr[data-endpoint=\"viz\"] td.txhz')"
                             ".textContent) > 5", timeout=15000)
        age = float(pg.inner_text('#io-health tr[data-endpoint="plat"] td.age'))
        assert age > 0.3  # the last datagram is older than the stale timeout
        pg.screenshot(path=str(shots / "io-health.png"), full_page=True)
        print(f"\nscreenshots: {shots}")
    finally:
        context.close()
    assert not errors, errors
    for h in read_status(name):  # the bridges the page started end with the run (own session)
        assert h["pid"] != old.pid
