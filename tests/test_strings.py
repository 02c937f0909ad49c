"""String signals end to end: the RTDB (get/set/override/release, events), the CSV and the
MCAP recording, in one process and with worker processes, FMI 2 and FMI 3.

The test FMUs Feedthrough (FMI 2) and Feedthrough3 (FMI 3) echo String_in to String_out and
String_param to String_param_out (tests/fmus/README.md). A String takes rtdb.codec.STR_WORDS
words of the int64 store: at most 255 bytes of UTF-8; a longer value is refused in one line.
"""
from __future__ import annotations

import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

import rtdb
from rtdb.codec import STR_MAX_BYTES
from rtdb.errors import RtdbError
from tests.test_cli import component, read_csv, rtcosim, run_name, write_ssd

# a.String_out feeds b.String_in; b steps at rate 2 (every other tick of 0.1 s)
CONNECT = [("a", "String_out", "b", "String_in")]


class _Ssd(type(Path())):
    """The SSD path, with the name of the FMU's String parameter (``param``)."""

    def __new__(cls, path, param):
        self = super().__new__(cls, path)
        self.param = param
        return self

    def __init__(self, path, param):
        super().__init__(path) if sys.version_info >= (3, 12) else None


@pytest.fixture(params=["Feedthrough", "Feedthrough3"])
def strings_ssd(request, tmp_path, test_fmus):
    name = request.param
    shutil.copy(test_fmus[name], tmp_path / "Feedthrough.fmu")
    path = write_ssd(tmp_path, f"strs{name[-1]}", [component("a", "Feedthrough.fmu"),
                                                    component("b", "Feedthrough.fmu", rate=2)],
                     CONNECT, h=0.1, stop=0.6)
    return _Ssd(path, "String_param" if name.endswith("3") else "string_param")  # the FMUs' own names


TEXT = 'hé, "x"\tz'  # a comma, quotes, a tab and a non-ASCII letter: CSV quoting and UTF-8


@pytest.mark.parametrize("workers", ["0", "2"])
def test_strings_in_the_csv_and_the_recording(strings_ssd, tmp_path, workers):
    out, rec = tmp_path / f"o{workers}.csv", tmp_path / f"o{workers}.mcap"
    proc = rtcosim("run", strings_ssd, "--param", f"a.String_in={TEXT}", "--param", f"b.{strings_ssd.param}=bee",
                   "--out", out, "--record", rec, "--signals", "*tring*", "--workers", workers)
    assert proc.returncode == 0, proc.stderr
    rows = read_csv(out)
    assert len(rows) == 7
    for r in rows:
        assert r["a.String_out"] == TEXT and r["b.String_in"] == TEXT and r["b.String_out"] == TEXT
        assert r[f"b.{strings_ssd.param}_out"] == "bee" and r[f"a.{strings_ssd.param}_out"] == "param"  # its start
    from io_clients.recording import open_recording

    with open_recording(rec) as r:
        assert list(r.values("b.String_out")) == [TEXT] * 7
        assert list(r.values(f"a.{strings_ssd.param}_out")) == ["param"] * 7
        assert r.signal("a.String_in").cdr == "string"
        g = r._group_of["a.String_in"]
        assert "uint8[256] string_in" in g.schema_text("s")


def test_recording_decodes_with_the_ros2_library(strings_ssd, tmp_path):
    """The schema is a valid ros2msg and the field holds the NUL-terminated UTF-8 bytes."""
    pytest.importorskip("mcap_ros2")
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    rec = tmp_path / "r.mcap"
    proc = rtcosim("run", strings_ssd, "--param", "a.String_in=wörld", "--record", rec, "--no-rtdb", "--workers", "0")
    assert proc.returncode == 0, proc.stderr
    with open(rec, "rb") as fh:
        msgs = [m for _s, ch, _m, m in make_reader(fh, decoder_factories=[DecoderFactory()]).iter_decoded_messages()
                if ch.topic == "/signals"]
    assert len(msgs) == 7
    raw = bytes(msgs[-1].a.string_out)
    assert len(raw) == STR_MAX_BYTES + 1 and raw.split(b"\0")[0].decode() == "wörld"


def _start_live(ssd, name, workers="0"):
    """A run without a stop time, paced to the wall clock, published as ``name``."""
    proc = subprocess.Popen([sys.executable, "-m", "io_clients.cli", "run", str(ssd), "--stop-time", "none",
                             "--realtime", "--name", name, "--workers", workers],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        try:
            db = rtdb.attach(name)
            if db.state == "running" and db.tick > 0:
                return proc, db
            db.close()
        except RtdbError:
            pass
        if proc.poll() is not None:
            raise AssertionError(proc.stderr.read())
        time.sleep(0.05)
    proc.kill()
    raise AssertionError("the run did not start")


def _wait_for(db, name, value, timeout=20.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if db.read(name) == value:
            return
        time.sleep(0.02)
    raise AssertionError(f"{name} is {db.read(name)!r}, not {value!r}")


@pytest.mark.parametrize("workers", ["0", "2"])
def test_strings_through_the_database(strings_ssd, workers):
    name = run_name("str")
    proc, db = _start_live(strings_ssd, name, workers)
    try:
        assert db.read("a.String_out") == "" and db.signal("a.String_in").published
        longest = "é" * (STR_MAX_BYTES // 2) + "z"  # 255 bytes: the most a String holds
        db.write("a.String_in", longest)
        _wait_for(db, "b.String_out", longest)  # a echoes it, the connection carries it, b echoes it
        # one byte more is refused in one line, and nothing is queued
        with pytest.raises(RtdbError) as exc:
            db.write("a.String_in", longest + "y")
        assert "256 bytes" in str(exc.value) and "at most 255" in str(exc.value) and "\n" not in str(exc.value)
        # a driven input: override it, then release it
        db.override("b.String_in", "forced")
        _wait_for(db, "b.String_out", "forced")
        assert db.snapshot().forced("b.String_in") and db.overrides() == {"b.String_in": "forced"}
        with pytest.raises(RtdbError, match="driven by"):
            db.write("b.String_in", "no")
        db.release("b.String_in")
        _wait_for(db, "b.String_out", longest)
        events = [(e.kind, e.name, e.value) for e in db.events() if e.name]
        assert events == [("write", "a.String_in", longest), ("override", "b.String_in", "forced"),
                          ("release", "b.String_in", None)]
        # the command line: get shows the text quoted, set writes it, an over-long one is refused
        ok = rtcosim("set", "--system", name, "a.String_in", "from cli")
        assert ok.returncode == 0, ok.stderr
        _wait_for(db, "a.String_out", "from cli")
        got = rtcosim("get", "--system", name, "a.String_out")
        assert got.stdout.strip() == 'a.String_out = "from cli"'
        bad = rtcosim("set", "--system", name, "a.String_in", "x" * 300)
        assert bad.returncode != 0 and len(bad.stderr.strip().splitlines()) == 1 and "at most 255" in bad.stderr
        db.stop()
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
        proc.wait()
        db.close()
    assert proc.returncode == 0, proc.stderr.read()


def test_an_over_long_string_parameter_is_a_one_line_error(strings_ssd):
    proc = rtcosim("run", strings_ssd, "--param", f"a.{strings_ssd.param}=" + "x" * 256, "--no-rtdb",
                   "--workers", "0")
    assert proc.returncode != 0
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and f"a.{strings_ssd.param}" in lines[0] and "at most 255 bytes" in lines[0], proc.stderr


@pytest.mark.parametrize("workers", ["0", "2"])
def test_an_over_long_string_output_fails_the_run_in_one_line(tmp_path, test_fmus, workers):
    """Repeat: out = text repeated n times; n follows the Counter (0, 1, 2, ... per 0.1 s step)
    and text is 16 bytes, so out is 16 n bytes: 240 at n = 15 (fits), 256 in the step from
    t = 1.6 s (n = 16), which fails the run; the rows before it are kept."""
    import tests.test_cli as tc

    for name in ("Counter", "Repeat"):
        shutil.copy(test_fmus[name], tmp_path / f"{name}.fmu")
    conns = {"Repeat.fmu": [("n", "input", "Integer"), ("text", "input", "String"), ("out", "output", "String")]}
    old = dict(tc.CONNECTORS)
    tc.CONNECTORS.update(conns)
    try:
        ssd = write_ssd(tmp_path, "rep", [component("c", "Counter.fmu"), component("r", "Repeat.fmu")],
                        [("c", "count", "r", "n")], h=0.1, stop=3.0)
    finally:
        tc.CONNECTORS.clear()
        tc.CONNECTORS.update(old)
    out = tmp_path / "rep.csv"
    proc = rtcosim("run", ssd, "--param", "r.text=0123456789abcdef", "--out", out, "--workers", workers)
    assert proc.returncode == 4
    errors = [line for line in proc.stderr.splitlines() if line.startswith("error:")]
    assert errors == ["error: component 'r' gave a String output (r.out) longer than 255 bytes in its step from "
                      "t=1.6 s; rtcosim holds at most 255 bytes of UTF-8 per String signal"]
    rows = read_csv(out)
    assert float(rows[-1]["time"]) == pytest.approx(1.6)
    # the output committed at a tick is the step's from the tick before (the contract): its n
    n = [int(r["r.n"]) for r in rows]
    assert [len(r["r.out"]) for r in rows] == [16 * k for k in [n[0]] + n[:-1]]
    assert max(len(r["r.out"]) for r in rows) == 240


def test_engine_refuses_an_over_long_string_when_written(test_fmus):
    """The Engine's own write (scripts, the bench API) refuses at once, like the database."""
    from orchestrator.engine.simulation import Engine
    from orchestrator.plan import build_plan
    from tests.test_engine import comp, system

    plan = build_plan(system([comp("a", test_fmus["Feedthrough"])], h=0.1, stop=0.3))
    with Engine(plan) as engine:
        engine.initialize()
        with pytest.raises(ValueError, match="at most 255 bytes"):
            engine.write("a.String_in", "x" * 256)
        engine.write("a.String_in", "ü" * 127)  # 254 bytes
        engine.advance(1)
        assert engine.read("a.String_out") == "ü" * 127
