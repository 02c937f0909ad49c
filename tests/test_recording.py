"""Recording and playback (io_clients.recording, `rtcosim record/play/export/plot/compare/rec`).

Every recording here comes from a real run of the project's test FMUs (a system file on
disk, so its hash and the attachment are real); values read back are compared with the
run's own CSV and with the engine bit for bit. Processes are real too: a recording child
killed with SIGKILL, a recorder attached from another process, a player other processes
read and control through the RTDB.
"""
from __future__ import annotations

import hashlib
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from io_clients.recording import RecordingError, open_recorder, open_recording
from io_clients.recording.layout import field_name, type_name
from io_clients.recording.replay import ReplaySource
from orchestrator.run import RunOptions, load_plan, run_plan

REPO = Path(__file__).resolve().parents[1]

SSD = """<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"
  xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon"
  xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" version="1.0" name="{name}">
  <ssd:System name="{name}">
    <ssd:Connectors>
      <ssd:Connector name="u" kind="input"><ssc:Real unit="m/s"/></ssd:Connector>
      <ssd:Connector name="dist" kind="output"><ssc:Real unit="m"/></ssd:Connector>
    </ssd:Connectors>
    <ssd:Elements>
      <ssd:Component name="g" source="Gain.fmu">
        <ssd:Connectors><ssd:Connector name="u" kind="input"><ssc:Real/></ssd:Connector>
          <ssd:Connector name="y" kind="output"><ssc:Real/></ssd:Connector></ssd:Connectors>
        <ssd:ParameterBindings><ssd:ParameterBinding><ssd:ParameterValues><ssv:ParameterSet version="1.0" name="p">
          <ssv:Parameters><ssv:Parameter name="k"><ssv:Real value="2.0"/></ssv:Parameter></ssv:Parameters>
        </ssv:ParameterSet></ssd:ParameterValues></ssd:ParameterBinding></ssd:ParameterBindings>
      </ssd:Component>
      <ssd:Component name="int" source="Integrator.fmu">
        <ssd:Connectors><ssd:Connector name="u" kind="input"><ssc:Real/></ssd:Connector>
          <ssd:Connector name="x" kind="output"><ssc:Real/></ssd:Connector></ssd:Connectors>
      </ssd:Component>
      <ssd:Component name="cnt" source="Counter.fmu">
        <ssd:Connectors><ssd:Connector name="count" kind="output"><ssc:Integer/></ssd:Connector>
          <ssd:Connector name="ramp" kind="output"><ssc:Real/></ssd:Connector></ssd:Connectors>
      </ssd:Component>
      <ssd:Component name="ft" source="Feedthrough.fmu">
        <ssd:Connectors><ssd:Connector name="Integer_in" kind="input"><ssc:Integer/></ssd:Connector>
          <ssd:Connector name="Real_in" kind="input"><ssc:Real/></ssd:Connector></ssd:Connectors>
      </ssd:Component>
      <ssd:Component name="ft3" source="Feedthrough3.fmu"/>
    </ssd:Elements>
    <ssd:Connections>
      <ssd:Connection startElement="" startConnector="u" endElement="g" endConnector="u"/>
      <ssd:Connection startElement="g" startConnector="y" endElement="int" endConnector="u"/>
      <ssd:Connection startElement="int" startConnector="x" endElement="" endConnector="dist"/>
      <ssd:Connection startElement="cnt" startConnector="count" endElement="ft" endConnector="Integer_in"/>
      <ssd:Connection startElement="cnt" startConnector="ramp" endElement="ft" endConnector="Real_in"/>
    </ssd:Connections>
    <ssd:Annotations><ssc:Annotation type="org.rtcosim">
      <rt:Simulation xmlns:rt="urn:rtcosim:ssp:1" baseStep="{h}"/></ssc:Annotation></ssd:Annotations>
  </ssd:System>
  <ssd:Units>
    <ssc:Unit name="m/s"><ssc:BaseUnit m="1" s="-1"/></ssc:Unit>
    <ssc:Unit name="m"><ssc:BaseUnit m="1"/></ssc:Unit>
  </ssd:Units>
  <ssd:DefaultExperiment startTime="0" stopTime="{stop}"/>
</ssd:SystemStructureDescription>
"""


@pytest.fixture(scope="module")
def sysdir(tmp_path_factory, test_fmus):
    folder = tmp_path_factory.mktemp("recsys")
    for name in ("Gain", "Integrator", "Counter", "Feedthrough", "Feedthrough3"):
        shutil.copy(test_fmus[name], folder / f"{name}.fmu")
    (folder / "rec.ssd").write_text(SSD.format(name="recsys", h=0.01, stop=1.2))
    (folder / "fast.ssd").write_text(SSD.format(name="recfast", h=0.001, stop=60.0))
    return folder


def drive(engine):
    """Client writes that vary per chunk boundary: every numeric kind, with extreme values."""
    n = engine.tick
    engine.write("u", float(np.sin(0.37 * n) * (1 + n % 7)))
    engine.write("ft.Boolean_in", n % 10 == 0)
    engine.write("ft3.UInt64_in", 2**64 - 1 - n)
    engine.write("ft3.Int8_in", -(n % 100))
    engine.write("ft3.Float32_in", 0.1 * n)
    if n == 20:
        engine.override("int.u", 5.0)
    if n == 40:
        engine.release("int.u")


def record_run(path, ssd, monkeypatch, *, csv=None, params=None, chunk=5, **rec_options):
    import orchestrator.engine.realtime as rt

    monkeypatch.setattr(rt, "CHUNK_TICKS", chunk)  # writes land every `chunk` ticks
    plan = load_plan(str(ssd), params=params)
    result = run_plan(plan, RunOptions(out_csv=str(csv) if csv else None, rtdb=False, workers=0), on_chunk=drive,
                      observers=[open_recorder(str(path), **rec_options)])
    return plan, result


def rtcosim(*args, timeout=60, **kw):
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    proc = subprocess.run([sys.executable, "-m", "io_clients.cli", *map(str, args)], capture_output=True,
                          text=True, timeout=timeout, env=env, **kw)
    assert "Traceback" not in proc.stderr, proc.stderr
    return proc


def read_csv(path):
    import csv

    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def same_bits(a: np.ndarray, b: np.ndarray) -> bool:
    a, b = np.asarray(a), np.asarray(b)
    if a.dtype == np.float64:
        return a.shape == b.shape and np.array_equal(a.view(np.int64), b.astype(np.float64).view(np.int64))
    return np.array_equal(a, b)


@pytest.fixture(scope="module")
def recorded(sysdir, tmp_path_factory):
    """One real run recorded with its CSV (module scope: several tests read it)."""
    out = tmp_path_factory.mktemp("rec")
    mp = pytest.MonkeyPatch()
    try:
        plan, result = record_run(out / "run.mcap", sysdir / "rec.ssd", mp, csv=out / "run.csv")
    finally:
        mp.undo()
    return plan, result, out / "run.mcap", out / "run.csv"


# ---- what a recording holds ---------------------------------------------------------------------------

def test_values_read_back_equal_the_run_csv_bit_for_bit(recorded):
    plan, result, path, csv = recorded
    rec = open_recording(path)
    assert rec.complete and rec.problem is None
    assert rec.ticks.tolist() == list(range(plan.n_end + 1))
    assert rec.times.tolist() == [plan.tick_time(n) for n in range(plan.n_end + 1)]
    rows = read_csv(csv)
    assert len(rows) == plan.n_end + 1
    for name in rows[0]:
        if name == "time":
            continue
        sig = rec.signal(name)
        cells = [r[name] for r in rows]
        if sig.cdr == "string":  # text, as the CSV holds it
            assert list(rec.values(name)) == cells, name
            continue
        ref = np.array([float(c) for c in cells]) if sig.cdr == "float64" else \
            np.array([c == "1" for c in cells]) if sig.cdr == "bool" else \
            np.array([int(c) for c in cells], dtype=np.uint64 if sig.cdr == "uint64" else np.int64)
        assert same_bits(rec.values(name), ref), name
    # every kind of value made it: the extremes written by the client, exactly
    assert rec.values("ft3.UInt64_in").dtype == np.uint64 and int(rec.values("ft3.UInt64_in")[-1]) > 2**63
    assert rec.values("ft.Boolean_in").dtype == np.bool_ and rec.values("ft.Boolean_in").any()
    assert rec.values("ft3.Int8_in").min() < 0
    # parameters are recorded too (not in the CSV): the engine's final values
    for name in ("g.k", "ft3.UInt64_param", "ft.bool_param"):
        v = rec.values(name)
        assert v[-1] == result.final[name], name


def test_events_are_recorded_with_their_ticks(recorded):
    plan, result, path, _ = recorded
    rec = open_recording(path)
    got = [(e.tick, e.kind, e.name, e.value) for e in rec.events]
    want = [(e.tick, e.kind, e.name, e.value) for e in result.events]
    assert got == want and len(got) > 50
    assert ("override" in {k for _, k, _, _ in got}) and ("release" in {k for _, k, _, _ in got})
    assert all(e.time == plan.tick_time(e.tick) for e in rec.events)
    # an override at tick 20 holds int.u at 5.0 until the release at tick 40
    iu = rec.values("int.u")
    assert (iu[20:40] == 5.0).all() and iu[41] != 5.0


def test_metadata_and_the_system_file_are_in_the_file(recorded, sysdir):
    plan, _, path, _ = recorded
    rec = open_recording(path)
    m = rec.metadata
    ssd = sysdir / "rec.ssd"
    assert m["system"] == "recsys" and m["system_file"] == str(ssd)
    assert m["system_sha256"] == hashlib.sha256(ssd.read_bytes()).hexdigest()
    assert rec.system_file == ssd.read_bytes()
    assert [a[0] for a in rec.attachments] == ["rec.ssd"]
    fmus = {f["component"]: f for f in m["fmus"]}
    assert set(fmus) == {"g", "int", "cnt", "ft", "ft3"}
    for c in plan.components:
        f = fmus[c.name]
        assert f["guid"] == c.description.guid and f["fmi_version"] == c.description.fmi_version
        assert f["sha256"] == hashlib.sha256(Path(c.fmu).read_bytes()).hexdigest()
    assert m["parameters"]["g.k"] == 2.0
    assert m["rates"] == {c.name: 1 for c in plan.components}
    assert m["base_step"] == 0.01 and m["time_base"]["exact"] is True
    for key in ("rtcosim_version", "host", "start_time", "start_time_ns", "python"):
        assert m[key], key
    assert rec.end["end_reason"] == "stop" and rec.end["rows"] == plan.n_end + 1


def test_mcap_library_reads_the_file_and_its_schemas(recorded):
    from mcap.reader import make_reader  # the reference reader (mcap, a dependency: a broken import fails)

    plan, _, path, _ = recorded
    rec = open_recording(path)
    with open(path, "rb") as fh:
        reader = make_reader(fh)
        summary = reader.get_summary()
        schemas = {s.name: s.encoding for s in summary.schemas.values()}
        assert schemas == {"rtcosim/msg/Signals": "ros2msg", "rtcosim.Event": "jsonschema"}
        topics = {c.topic: c.message_encoding for c in summary.channels.values()}
        assert topics == {"/signals": "cdr", "/rtcosim/events": "json"}
        assert summary.statistics.message_count == len(rec.ticks) + len(rec.events)
        logs = [m.log_time for _, c, m in reader.iter_messages(topics=["/signals"])]
        assert logs == [round(plan.tick_time(n) * 1e9) for n in range(plan.n_end + 1)]
        assert [m.name for m in reader.iter_metadata()] == ["rtcosim", "rtcosim.end"]
        assert [a.name for a in reader.iter_attachments()] == ["rec.ssd"]
    import mcap_ros2.decoder as mcap_ros2  # an independent ros2msg parser and CDR decoder (the test extra)
    with open(path, "rb") as fh:
        reader = make_reader(fh, decoder_factories=[mcap_ros2.DecoderFactory()])
        for k, (_, _, msg, dec) in enumerate(reader.iter_decoded_messages(topics=["/signals"])):
            if k in (0, 33, plan.n_end):
                # nested message per component, then the system's connectors (after Booleans: CDR padding)
                assert dec.int.x == rec.values("int.x")[k] and dec.u == rec.values("u")[k]
                assert dec.dist == rec.values("dist")[k]
                assert dec.ft.boolean_in == rec.values("ft.Boolean_in")[k]
                assert dec.ft3.u_int64_in == int(rec.values("ft3.UInt64_in")[k])
                assert dec.ft3.float32_in == rec.values("ft3.Float32_in")[k]


def test_selection_every_k_and_other_layouts(sysdir, tmp_path, monkeypatch, recorded):
    _, _, full_path, _ = recorded
    full = open_recording(full_path)
    path = tmp_path / "sel.mcap"
    record_run(path, sysdir / "rec.ssd", monkeypatch, signals=["int.*", "u", "ft3.UInt64_*"], every=3,
               group_by="component", compression="lz4")
    rec = open_recording(path)
    assert set(rec.names) == {"int.u", "int.x", "int.x0", "u", "ft3.UInt64_in", "ft3.UInt64_out", "ft3.UInt64_param",
                              "ft3.UInt64_param_out"}
    assert rec.ticks.tolist() == list(range(0, 121, 3))
    for name in rec.names:
        assert same_bits(rec.values(name), full.values(name)[::3]), name
    assert {g.topic for g in rec.groups} == {"/int", "/system", "/ft3"}
    with pytest.raises(RecordingError, match="no signal"):
        record_run(tmp_path / "none.mcap", sysdir / "rec.ssd", monkeypatch, signals=["nothing.*"])
    with pytest.raises(RecordingError, match="does not exist"):
        open_recorder(tmp_path / "missing" / "x.mcap")


def test_a_failing_disk_stops_the_run_with_one_line_and_keeps_what_was_written(sysdir, tmp_path, monkeypatch):
    from io_clients.recording import mcapfile

    real = mcapfile.RecordFile.write
    path = tmp_path / "full.mcap"
    calls = []

    def write(self, data):  # the disk fills up at the third chunk of this recording
        if self.path == str(path) and bytes(data[:1]) == b"\x06":
            calls.append(1)
            if len(calls) > 2:
                raise OSError(28, "No space left on device")
        return real(self, data)

    monkeypatch.setattr(mcapfile.RecordFile, "write", write)
    with pytest.raises(RecordingError, match="writing the recording failed: No space left on device"):
        record_run(path, sysdir / "rec.ssd", monkeypatch, chunk_size=2000, chunk=1)
    rec = open_recording(path)  # closed properly: the chunks written before the failure
    assert rec.complete and rec.end["end_reason"] == "failed"
    assert rec.metadata_names == ["rtcosim", "rtcosim.end", "rtcosim.recovered"]
    assert 0 < len(rec.ticks) < 121 and rec.ticks.tolist() == list(range(len(rec.ticks)))


def test_field_and_type_names_follow_ros2_rules():
    assert field_name("Real_in") == "real_in" and field_name("vehicleSpeed") == "vehicle_speed"
    assert field_name("der(x)") == "der_x" and field_name("a.b[3]") == "a_b_3" and field_name("3d") == "f_3d"
    assert field_name("ABSActive") == "abs_active" and field_name("__") == "f"
    assert type_name("brake.front") == "BrakeFront" and type_name("9x") == "S9x"


# ---- replay into a live engine ----------------------------------------------------------------------------

def _step_by_step(plan, each_tick, recorder=None):
    """Run the plan tick by tick with the Engine (writes at every boundary), feeding an
    observer like run_plan does; returns the engine's rows of every tick."""
    from orchestrator.engine.simulation import Engine
    from orchestrator.results import TickRecorder

    from orchestrator.api import catalog_of
    from rtdb import create

    engine = Engine(plan)
    engine.initialize()
    rows = TickRecorder(engine, capacity=plan.n_end + 2)
    db = create(plan.system.name, catalog_of(plan), n_f64=plan.n_f64, n_i64=plan.n_i64, n_stats=1, anonymous=True)
    if recorder is not None:
        recorder.on_start(db)
    seen = 0
    kept = []
    try:
        while engine.tick < plan.n_end:
            each_tick(engine)
            engine.advance(engine.tick + 1)
            kept.append(rows.drain())
            if recorder is not None:
                recorder.on_rows(*kept[-1])
                if len(engine.events) > seen:
                    recorder.on_events(engine.events[seen:])
                    seen = len(engine.events)
        engine.loop.snapshot(engine.tick)
        kept.append(rows.drain())
        if recorder is not None:
            recorder.on_rows(*kept[-1])
            recorder.on_end(engine.ended, {})
    finally:
        engine.close()
        db.close()
    return (np.concatenate([k[0] for k in kept]), np.concatenate([k[1] for k in kept]),
            np.concatenate([k[2] for k in kept]))


def test_replaying_recorded_inputs_reproduces_the_outputs_bit_for_bit(sysdir, tmp_path):
    plan = load_plan(str(sysdir / "rec.ssd"))

    def live(engine):  # a root input and an FMU input driven by writes that vary per tick
        n = engine.tick
        engine.write("u", float(np.sin(0.37 * n) * (1 + n % 7)))
        if n % 9 == 4:
            engine.write("ft.Boolean_in", n % 2 == 0)
        engine.write("ft3.Int16_in", (n * 7919) % 30000 - 15000)

    path = tmp_path / "drive.mcap"
    _step_by_step(plan, live, open_recorder(str(path)))
    rec = open_recording(path)
    src = ReplaySource(path)  # default: the system's inputs and what clients wrote
    src.check(plan)
    assert sorted(src.names) == sorted(["u", "ft.Boolean_in", "ft3.Int16_in"])
    src = ReplaySource(path, "u,ft.Boolean_in,ft3.Int16_in")
    assert src.names == ["u", "ft.Boolean_in", "ft3.Int16_in"]
    assert src.values_at(0) == {"u": 0.0, "ft.Boolean_in": False, "ft3.Int16_in": -15000}
    assert set(src.changes_at(4)) == {"u", "ft.Boolean_in", "ft3.Int16_in"} and "ft.Boolean_in" not in src.changes_at(5)
    assert src.next_change(5) == 6 and src.values_at(10**6) == src.values_at(plan.n_end)

    ticks, f64, i64 = _step_by_step(plan, src.apply)  # a fresh engine, driven only by the recording
    assert ticks.tolist() == rec.ticks.tolist()
    for s in plan.signals:
        if s.store in (0, 1):
            mine = (f64 if s.store == 0 else i64)[:, s.slot]
            theirs = rec.values(s.name)
            assert same_bits(mine, theirs.view(np.int64) if theirs.dtype == np.uint64 else
                             theirs.astype(np.int64) if theirs.dtype == np.bool_ else theirs), s.name
    from orchestrator.engine.simulation import Engine
    from orchestrator.results import TickRecorder

    engine = Engine(plan, profiles=src.profiles())  # the same, applied by the compiled loop itself
    engine.initialize()
    rows = TickRecorder(engine, capacity=plan.n_end + 2)
    try:
        engine.advance(plan.n_end)
        engine.loop.finish(engine.tick)
        _, pf, pi = rows.drain()
    finally:
        engine.close()
    assert same_bits(pf, f64) and np.array_equal(pi, i64)
    ReplaySource(path, "int.u").check(plan)  # a driven input may be replayed in place of its source
    with pytest.raises(RecordingError, match="no signal"):
        ReplaySource(path, "nope.*")


# ---- crash safety -------------------------------------------------------------------------------------------

CHILD = """
import sys
sys.path.insert(0, {repo!r})
from orchestrator.run import RunOptions, load_plan, run_plan
from io_clients.recording import open_recorder
plan = load_plan({ssd!r})
run_plan(plan, RunOptions(realtime=True, rtdb=False), observers=[open_recorder({out!r}, flush_interval=0.1)])
"""


def test_kill_9_leaves_a_readable_file_and_recover_makes_it_whole(sysdir, tmp_path):
    from io_clients.recording.mcapfile import McapScan

    out = tmp_path / "killed.mcap"
    script = tmp_path / "child.py"
    script.write_text(CHILD.format(repo=str(REPO), ssd=str(sysdir / "fast.ssd"), out=str(out)))
    child = subprocess.Popen([sys.executable, str(script)], stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline:
            if out.exists() and out.stat().st_size > 64:  # past the magic and header being written
                try:
                    scan = McapScan(str(out))
                except RecordingError:  # caught between two writes of the child: look again
                    time.sleep(0.05)
                    continue
                n = len(scan.chunks)
                scan.close()
                if n >= 4:
                    break
            assert child.poll() is None, child.stderr.read().decode()
            time.sleep(0.05)
        else:
            pytest.fail("the recording child wrote no chunks")
        time.sleep(0.05)
    finally:
        child.kill()  # SIGKILL: no clean-up of any kind
        child.wait()
    assert child.returncode == -signal.SIGKILL
    rec = open_recording(out)
    assert not rec.complete and "rec recover" in rec.problem
    n = len(rec.ticks)
    assert n >= 4 and rec.ticks.tolist() == list(range(n))
    assert rec.values("cnt.count").tolist() == list(range(n))  # the counter counts its steps
    assert rec.end is None

    proc = rtcosim("rec", "recover", out)
    assert proc.returncode == 0 and "recovered" in proc.stdout, proc.stderr
    whole = open_recording(out)
    assert whole.complete and whole.ticks.tolist() == rec.ticks.tolist()
    assert same_bits(whole.values("int.x"), rec.values("int.x"))
    assert whole.metadata_names == ["rtcosim", "rtcosim.recovered"]
    assert "complete; nothing to do" in rtcosim("rec", "recover", out).stdout
    import mcap.reader as mcap_reader
    with open(out, "rb") as fh:
        reader = mcap_reader.make_reader(fh)
        assert reader.get_summary().statistics.channel_message_counts[1] == n
        assert sum(1 for _ in reader.iter_messages(topics=["/signals"])) == n


# ---- bad files -------------------------------------------------------------------------------------------------

def test_bad_files_give_one_clean_line(recorded, tmp_path):
    _, _, good, csv = recorded
    empty = tmp_path / "empty.mcap"
    empty.write_bytes(b"")
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(good.read_bytes()[:20])
    other = tmp_path / "other.mcap"  # another tool's MCAP: none of our records
    from mcap.writer import Writer

    from io_clients.recording.mcapfile import McapScan

    with open(other, "wb") as fh:
        w = Writer(fh)
        w.start(library="some-other-tool")
        ch = w.register_channel("/imu", "json", 0)
        w.add_message(ch, log_time=0, data=b'{"a": 1}', publish_time=0)
        w.finish()
    damaged = tmp_path / "damaged.mcap"
    data = bytearray(good.read_bytes())
    scan_off = McapScan(str(good)).chunks[0].data_off
    data[scan_off + 100:scan_off + 110] = b"\xff" * 10
    damaged.write_bytes(bytes(data))
    cases = {csv: "not an MCAP file", empty: "not an MCAP file", tmp_path / "missing.mcap": "no such file",
             cut: "ends before its metadata", other: "not an rtcosim recording", tmp_path: "folder"}
    for path, message in cases.items():
        with pytest.raises(RecordingError, match=message):
            open_recording(path)
        proc = rtcosim("rec", "info", path)
        assert proc.returncode == 2 and proc.stderr.startswith("error: ") and message in proc.stderr
        assert len(proc.stderr.strip().splitlines()) == 1, proc.stderr
    with pytest.raises(RecordingError, match="damaged|CRC"):
        open_recording(damaged).values("int.x")
    proc = rtcosim("export", damaged, "--csv", tmp_path / "d.csv")
    assert proc.returncode == 2 and len(proc.stderr.strip().splitlines()) == 1 and "damaged" in proc.stderr
    assert "CRC" in proc.stderr or "does not decompress" in proc.stderr  # zstd's frame check may see it first
    with pytest.raises(RecordingError, match="no signal 'int.y'.*similar: int"):
        open_recording(good).values("int.y")


# ---- export, plot, compare ----------------------------------------------------------------------------------------

def test_export_csv_matches_the_run_csv_and_mdf_reads_back(recorded, tmp_path):
    _, _, path, csv = recorded
    out = tmp_path / "export.csv"
    proc = rtcosim("export", path, "--csv", out)
    assert proc.returncode == 0, proc.stderr
    assert out.read_bytes() == csv.read_bytes()
    import asammdf  # the test extra: a broken import fails
    mf4 = tmp_path / "export.mf4"
    proc = rtcosim("export", path, "--mdf", mf4, "--signals", "int.*,dist,ft3.UInt64_out")
    assert proc.returncode == 0, proc.stderr
    rec = open_recording(path)
    mdf = asammdf.MDF(str(mf4))
    try:
        for name in ("int.x", "dist", "ft3.UInt64_out"):
            s = mdf.get(name)
            assert same_bits(s.samples, rec.values(name)) and np.array_equal(s.timestamps, rec.times)
        assert mdf.get("dist").unit == "m"
    finally:
        mdf.close()


def test_plot_has_one_panel_per_unit(recorded, tmp_path):
    import matplotlib  # noqa: F401  (the test extra: a broken import fails)
    from io_clients.recording.export import plot

    _, _, path, _ = recorded
    png = tmp_path / "plot.png"
    proc = rtcosim("plot", path, "u", "dist", "int.*", "-o", png)
    assert proc.returncode == 0 and "in 3 panel(s)" in proc.stdout, proc.stderr  # m/s, m, none
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    with open_recording(path) as rec:
        assert plot(rec, ["u", "dist"], str(tmp_path / "two.png")) == 2
    proc = rtcosim("plot", path, "nope.*", "-o", png)
    assert proc.returncode == 2 and "no signal" in proc.stderr


def test_compare_passes_on_identical_runs_and_fails_on_a_changed_parameter(sysdir, tmp_path, monkeypatch, recorded):
    _, _, a, _ = recorded
    b = tmp_path / "same.mcap"
    c = tmp_path / "changed.mcap"
    record_run(b, sysdir / "rec.ssd", monkeypatch)
    record_run(c, sysdir / "rec.ssd", monkeypatch, params={"g.k": "3"})
    proc = rtcosim("compare", a, b)
    assert proc.returncode == 0 and " 0 failed" in proc.stdout, proc.stdout + proc.stderr
    proc = rtcosim("compare", a, c, "-o", tmp_path / "cmp.png")
    assert proc.returncode == 1, proc.stdout + proc.stderr
    failed = {line.split()[0] for line in proc.stdout.splitlines() if "FAIL" in line}
    assert {"g.k", "g.y", "int.x", "dist"} <= failed and "cnt.count" not in failed
    assert (tmp_path / "cmp.png").stat().st_size > 1000
    proc = rtcosim("compare", a, c, "cnt.*", "ft.*")
    assert proc.returncode == 0, proc.stdout
    proc = rtcosim("compare", a, c, "dist", "--tol", "1e9")
    assert proc.returncode == 0, proc.stdout
    line = next(x for x in proc.stdout.splitlines() if x.strip().startswith("dist"))
    assert float(line.split()[1]) > 0  # the difference is reported, inside the band


# ---- other processes: attached recorder, player ---------------------------------------------------------------------

LIVE = """
import sys
sys.path.insert(0, {repo!r})
from orchestrator.run import RunOptions, load_plan, run_plan
plan = load_plan({ssd!r}, stop_time={stop})
def drive(engine):
    engine.write("u", 0.001 * engine.tick)
run_plan(plan, RunOptions(realtime=True, name={name!r}, out_csv={csv!r}, workers=0), on_chunk=drive)
"""


def _wait_for_db(name, proc, timeout=30.0):
    from rtdb.database import shm_path

    deadline = time.monotonic() + timeout
    while not os.path.exists(shm_path(name)):
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < deadline, f"database {name} never appeared"
        time.sleep(0.02)


def test_recorder_attached_from_another_process_gets_every_tick(sysdir, tmp_path):
    name = f"rec-live-{os.getpid()}"
    csv = tmp_path / "live.csv"
    script = tmp_path / "live.py"
    script.write_text(LIVE.format(repo=str(REPO), ssd=str(sysdir / "fast.ssd"), stop=2.0, name=name, csv=str(csv)))
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    run = subprocess.Popen([sys.executable, str(script)], stderr=subprocess.PIPE, env=env)
    _wait_for_db(name, run)
    out = tmp_path / "attached.mcap"
    proc = rtcosim("record", name, out, "--signals", "u,int.*,cnt.count,dist", timeout=60)
    assert run.wait(timeout=30) == 0
    assert proc.returncode == 0 and "none lost" in proc.stdout and "stopped: stopped" in proc.stdout, \
        proc.stdout + proc.stderr
    rec = open_recording(out)
    rows = read_csv(csv)
    # the run was attached within the history ring's reach: every tick from 0 to the end
    assert rec.ticks.tolist() == list(range(len(rows)))
    assert rec.end["ticks_lost"] == 0 and rec.metadata["source"] == "attached"
    for col in ("u", "int.x", "dist", "cnt.count"):
        ref = [float(r[col]) for r in rows] if col != "cnt.count" else [int(r[col]) for r in rows]
        assert same_bits(rec.values(col), np.array(ref)), col
    writes = [e for e in rec.events if e.kind not in ("miss", "misses")]  # the run's own misses (real time) aside
    assert writes and all(e.name == "u" and e.kind == "write" for e in writes)
    assert rec.metadata["fmus"][0]["guid"]  # provenance read from the system file the catalog names


def test_play_publishes_the_recording_for_clients_and_obeys_pause(recorded, tmp_path):
    from rtdb import attach

    _, _, path, _ = recorded
    rec = open_recording(path)
    name = f"rec-play-{os.getpid()}"
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    player = subprocess.Popen([sys.executable, "-m", "io_clients.cli", "play", str(path), "--name", name,
                               "--speed", "0.25", "--start", "0.3", "--hold"], stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True, env=env)
    try:
        _wait_for_db(name, player)
        db = attach(name)
        try:
            sigs = {s.name: s for s in db.signals}
            assert sigs["int.x"].type == "Float64" and sigs["u"].unit == "m/s"
            assert db.catalog.n_end == 120 and db.catalog.base_step == rec.base_step
            assert {c.name for c in db.catalog.components} == {"g", "int", "cnt", "ft", "ft3"}
            assert all(c.guid for c in db.catalog.components)
            assert {"play.paused", "play.speed", "play.seek"} <= set(sigs)
            time.sleep(0.3)
            assert rtcosim("set", "--system", name, "play.paused", "1").returncode == 0
            time.sleep(0.2)
            assert db.state == "paused"
            t1 = db.snapshot().tick
            time.sleep(0.3)
            snap = db.snapshot()
            assert snap.tick == t1 and 30 <= t1 < 120
            k = rec.ticks.tolist().index(t1)
            assert snap["int.x"] == rec.values("int.x")[k]
            assert snap["ft3.UInt64_in"] == int(rec.values("ft3.UInt64_in")[k])
            proc = rtcosim("get", "--system", name, "cnt.count", "play.time")
            assert f"cnt.count = {t1}" in proc.stdout, proc.stdout + proc.stderr
            assert rtcosim("set", "--system", name, "play.speed", "8").returncode == 0
            assert rtcosim("set", "--system", name, "play.paused", "0").returncode == 0
            deadline = time.monotonic() + 20
            while db.state != "stopped":
                assert time.monotonic() < deadline and player.poll() is None
                time.sleep(0.05)
            last = db.snapshot()
            assert last.tick == 120 and last["dist"] == rec.values("dist")[-1]
            rows, _, lost = db.history_since(0)
            ticks = db.split_row(rows)[0].tolist()
            assert lost == 0 and ticks == list(range(30, 121))  # --start 0.3: from tick 30, each once
            evs = db.events()
            assert evs and {e.tick for e in evs} >= {e.tick for e in rec.events if e.tick >= 30 and e.name == "u"}
        finally:
            db.close()
    finally:
        player.send_signal(signal.SIGTERM)
        out, err = player.communicate(timeout=20)
    assert player.returncode == 0 and "published 91 ticks" in out, out + err
    assert "Traceback" not in err
    from rtdb.database import shm_path

    assert not os.path.exists(shm_path(name))


def test_cli_errors_are_one_line(recorded, tmp_path):
    _, _, path, _ = recorded
    cases = [(("play", path, "--speed", "0"), "speed"), (("export", path), "--csv"),
             (("record", "no-such-system-xyz", tmp_path / "x.mcap"), "no running system"),
             (("compare", path, path, "nothing.*"), "no signal"), (("play", path, "--start", "99"), "ends at")]
    for args, message in cases:
        proc = rtcosim(*args)
        assert proc.returncode != 0 and message in proc.stderr, (args, proc.stderr)
        assert len(proc.stderr.strip().splitlines()) == 1, proc.stderr
    info = rtcosim("rec", "info", path, "--signals")
    assert info.returncode == 0 and "/signals.int.x" in info.stdout and "121 ticks" in info.stdout


def test_cli_record_then_replay_a_component_output_in_place_of_its_source(tmp_path, test_fmus):
    """`rtcosim run --replay rec.mcap:ramp.ramp` stands the recording in for the ramp FMU:
    with the FMU's own slope changed, everything downstream is still bit for bit the same."""
    import shutil

    from tests.test_cli import component, rtcosim, write_ssd

    for name in ("Counter", "Integrator", "Gain"):
        shutil.copy(test_fmus[name], tmp_path / f"{name}.fmu")
    ssd = write_ssd(tmp_path, "replaycli", [component("ramp", "Counter.fmu", params={"slope": 1.5}),
                                            component("i", "Integrator.fmu", rate=2),
                                            component("g", "Gain.fmu", params={"k": 3.0})],
                    [("ramp", "ramp", "i", "u"), ("i", "x", "g", "u")], h=0.01, stop=0.5)
    a, b = tmp_path / "a.mcap", tmp_path / "b.mcap"
    assert rtcosim("run", ssd, "--record", a).returncode == 0
    proc = rtcosim("run", ssd, "--param", "ramp.slope=-7", "--replay", f"{a}:ramp.ramp", "--record", b)
    assert proc.returncode == 0, proc.stderr
    same = rtcosim("compare", a, b, "ramp.ramp", "i.x", "g.y")
    assert same.returncode == 0, same.stdout
    # and the replay really replaced the FMU's output: without it the slope change shows
    c = tmp_path / "c.mcap"
    assert rtcosim("run", ssd, "--param", "ramp.slope=-7", "--record", c).returncode == 0
    assert rtcosim("compare", a, c, "i.x").returncode == 1
    bad = rtcosim("run", ssd, "--replay", f"{a}:ramp.slope")
    assert bad.returncode != 0 and "fixed parameter" in bad.stderr
