"""Bridges (io_clients.bridges): mapping files, and UDP, CAN and zenoh endpoints attached
to live runs, with real sockets on 127.0.0.1, python-can's virtual bus and real zenoh
sessions on loopback.

The systems use the project's test FMUs: Counter's ramp = slope*t at the end of its
step, Gain's y = k*u, Integrator's x += u*h. Expected values follow from those
equations: with i.u = 2.0 written from a datagram, x grows by 2.0*h per tick; g.y is
2*cnt.ramp in the same snapshot (g.u is driven by cnt.ramp, k = 2).
"""
from __future__ import annotations

import json
import os
import shutil
import socket
import struct
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

import rtdb
from io_clients.bridges import Bridge, BridgeError, MappingError, load_mapping, read_status
from tests.test_cli import component, rtcosim, write_ssd
from tests.test_run_control import _start, _wait
from tests.conftest import client_events

ROOT = Path(__file__).resolve().parents[1]


def _system(tmp_path, test_fmus, name, *, h=0.001):
    for fmu in ("Counter", "Integrator", "Gain"):
        shutil.copy(test_fmus[fmu], tmp_path / f"{fmu}.fmu")
    return write_ssd(tmp_path, name, [component("cnt", "Counter.fmu", params={"slope": 1.0}),
                                      component("i", "Integrator.fmu"),
                                      component("g", "Gain.fmu", params={"k": 2.0})],
                     [("cnt", "ramp", "g", "u")], h=h, stop=1.2)


def _mapping(tmp_path, text, name="bench.yaml"):
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return path


@pytest.fixture
def live(tmp_path, test_fmus):
    """A live real-time run (unique name) of the test system, stopped afterwards."""
    runs = []

    def start(*args, h=0.001):
        ssd = _system(tmp_path, test_fmus, "iosys", h=h)
        proc, db, name = _start(ssd, "--stop-time", "none", *args)
        runs.append((proc, db))
        return proc, db, name

    yield start
    for proc, db in runs:
        if proc.poll() is None:
            try:
                db.stop()
            except rtdb.RtdbError:
                pass
            try:
                proc.communicate(timeout=20)
            except Exception:
                proc.kill()
                proc.communicate()
        db.close()


def _udp_listener():
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    s.settimeout(5)
    return s, s.getsockname()[1]


# ---- mapping files --------------------------------------------------------------------------------------------
def test_every_problem_of_a_mapping_file_at_once_with_its_line(tmp_path):
    path = _mapping(tmp_path, """\
        endpoints:
          plat:
            type: udp
            bind: 127.0.0.1:notaport
            receive:
              byte_order: little
              fields: {u: d, v: z}
          bus:
            type: cann
        mappings:
          - signal: i.u
            endpoint: plat
            direction: in
            field: u
            stale: {timeout: -1, policy: hold}
          - signal: g.y
            endpoint: nowhere
            direction: sideways
            colour: red
        """)
    with pytest.raises(MappingError) as exc:
        load_mapping(str(path))
    problems = exc.value.problems
    text = "\n".join(problems)
    assert len(problems) == 5, text
    assert f"{path}:7: endpoints.plat.receive.fields:" in text and "'z'" in text
    assert f"{path}:9: endpoints.bus.type" in text or f"{path}:9: endpoints.bus" in text
    assert f"{path}:15: mappings[0].stale.timeout" in text
    assert f"{path}:18: mappings[1].direction" in text
    assert f"{path}:19: mappings[1].colour" in text and "remove it" in text
    assert all("\n" not in p for p in problems)
    # the second pass: the file alone (endpoint names, addresses, layout fields)
    path2 = _mapping(tmp_path, """\
        endpoints:
          plat: {type: udp, bind: "127.0.0.1:x", receive: {fields: {u: d}}}
        mappings:
          - {signal: i.u, endpoint: plat, direction: in, field: w}
          - {signal: g.y, endpoint: nowhere, direction: out}
          - {signal: "@tick", endpoint: plat, direction: in, field: u}
        """, "b2.json")
    with pytest.raises(MappingError) as exc:
        load_mapping(str(path2))
    text = "\n".join(exc.value.problems)
    assert f"{path2}:2: endpoints.plat.bind: '127.0.0.1:x' is not host:port" in text
    assert f"{path2}:4: mappings[0]: the 'receive' layout of endpoint 'plat' has no field 'w'" in text
    assert f"{path2}:5: mappings[1]: no endpoint named 'nowhere'" in text
    assert f"{path2}:6: mappings[2]: '@tick' can only be sent" in text


def test_json_mapping_files_are_read_with_lines_too(tmp_path):
    path = tmp_path / "b.json"
    path.write_text(json.dumps({"endpoints": {"p": {"type": "udp", "bind": "127.0.0.1:0",
                                                      "receive": {"fields": {"u": "d"}}}},
                                "mappings": [{"signal": "i.u", "endpoint": "p", "direction": "in", "field": "u",
                                              "rate": 0}]}, indent=1))
    with pytest.raises(MappingError) as exc:
        load_mapping(str(path))
    line = path.read_text().splitlines().index('   "rate": 0') + 1
    assert exc.value.problems == [f"{path}:{line}: mappings[0].rate: Input should be greater than or equal to 1"]


def test_mapping_checked_against_the_running_system_all_at_once(tmp_path, live):
    proc, db, name = live("--realtime")
    path = _mapping(tmp_path, """\
        endpoints:
          plat:
            type: udp
            bind: 127.0.0.1:0
            send_to: 127.0.0.1:9
            receive: {fields: {a: d, b: d, c: d}}
            send: {fields: {y: d, t: d}}
        mappings:
          - {signal: g.y, endpoint: plat, direction: in, field: a}
          - {signal: g.u, endpoint: plat, direction: in, field: b}
          - {signal: i.uu, endpoint: plat, direction: in, field: c}
          - {signal: g.y, endpoint: plat, direction: out, field: y, period: 0.0015}
          - {signal: "@time", endpoint: plat, direction: out, field: t}
          - {signal: i.x, endpoint: plat, direction: out, field: t, unit: km/h}
        """)
    bench = load_mapping(str(path))
    with pytest.raises(MappingError) as exc:
        Bridge(db, bench)
    text = "\n".join(exc.value.problems)
    assert f"{path}:9: mappings[0]: an input route cannot set 'g.y': it is an output" in text
    assert f"{path}:10: mappings[1]: an input route cannot set 'g.u': it is driven by 'cnt.ramp'" in text
    assert f"{path}:11: mappings[2]: system 'iosys' has no signal 'i.uu'" in text
    assert f"{path}:12: mappings[3]: period 0.0015 s is not a whole multiple of the base step 0.001 s" in text
    assert f"{path}:14: mappings[5]: 'i.x' has no unit, so unit 'km/h' cannot be converted to it; leave unit out" \
        in text
    assert len(exc.value.problems) == 5, text
    assert exc.value.exit_code == 2


# ---- UDP -------------------------------------------------------------------------------------------------------
def test_udp_datagram_drives_an_input_and_outputs_arrive_with_their_tick(tmp_path, live):
    proc, db, name = live("--realtime")
    listener, port = _udp_listener()
    path = _mapping(tmp_path, f"""\
        endpoints:
          plat:
            type: udp
            bind: 127.0.0.1:0
            send_to: 127.0.0.1:{port}
            receive: {{byte_order: big, fields: {{seq: I, u: d}}}}
            send: {{byte_order: little, fields: {{tick: q, time: d, y: d, ramp: f, x: d}}}}
        mappings:
          - {{signal: i.u, endpoint: plat, direction: in, field: u, scale: 0.5}}
          - {{signal: "@tick", endpoint: plat, direction: out, field: tick, rate: 5}}
          - {{signal: "@time", endpoint: plat, direction: out, field: time, rate: 5}}
          - {{signal: g.y, endpoint: plat, direction: out, field: y, rate: 5}}
          - {{signal: cnt.ramp, endpoint: plat, direction: out, field: ramp, rate: 5}}
          - {{signal: i.x, endpoint: plat, direction: out, field: x, rate: 5}}
        """)
    with Bridge(db, load_mapping(str(path))) as bridge:
        bridge.start()
        addr = bridge.endpoints["plat"].address
        tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        tx.sendto(struct.pack(">Id", 1, 4.0), addr)  # u = 4.0 * 0.5 = 2.0
        assert _wait(lambda: db.snapshot()["i.u"] == 2.0)
        ev = [e for e in db.events() if e.name == "i.u"]
        assert ev and ev[0].kind == "write" and ev[0].value == 2.0
        n0 = ev[0].tick
        # Integrator: from the tick the write took effect, x grows by u*h = 2.0*0.001 per tick
        assert _wait(lambda: db.tick > n0 + 50)
        snap = db.snapshot()
        assert snap["i.x"] == pytest.approx(2.0 * 0.001 * (snap.tick - n0), abs=1e-9)
        # outputs: every datagram is one snapshot of one tick; ramp = t_end = tick*h
        got = []
        while len(got) < 5:
            data = listener.recv(1000)
            assert len(data) == struct.calcsize("<qddfd")
            got.append(struct.unpack("<qddfd", data))
        for tick, t, y, ramp, x in got:
            assert t == pytest.approx(tick * 0.001, abs=1e-12)
            assert ramp == pytest.approx(t, rel=1e-6)  # float32 field
            # g.u is fed cnt.ramp committed at tick n-1 (stepping contract): y(n) = k*ramp(n-1)
            assert y == pytest.approx(2.0 * (tick - 1) * 0.001, abs=1e-12)
            if tick >= n0:
                assert x == pytest.approx(2.0 * 0.001 * (tick - n0), abs=1e-9)
        ticks = [g[0] for g in got]
        slots = [t // 5 for t in ticks]  # one datagram per 5-tick slot at most (a slot the machine's load
        assert slots == sorted(set(slots))  # made the ticker miss is not replayed)
        # bad datagrams are counted, never crash the bridge
        tx.sendto(b"short", addr)
        tx.sendto(b"x" * 100, addr)
        assert _wait(lambda: bridge.endpoints["plat"].stats.bad == 2)
        tx.sendto(struct.pack(">Id", 2, 1.0), addr)
        assert _wait(lambda: db.snapshot()["i.u"] == 0.5)
        st = bridge.status()
        ep = st["endpoints"][0]
        assert ep["rx"] == 4 and ep["bad"] == 2 and ep["tx"] >= 5 and ep["rates_hz"] == [200.0]
        tx.close()
    listener.close()


# ---- zenoh -----------------------------------------------------------------------------------------------------
def _sockets_of_this_process():
    """(family, local address hex, state) of every inet socket this process holds."""
    from io_clients.bridges.zenohbridge import own_sockets

    mine, out = own_sockets(), []
    for fam in ("tcp", "tcp6", "udp", "udp6"):
        with open(f"/proc/net/{fam}") as fh:
            for line in fh.read().splitlines()[1:]:
                p = line.split()
                if p[9] in mine:
                    out.append((fam, p[1].split(":")[0], p[3]))
    return out


def _loopback(fam, addr):
    if fam in ("tcp", "udp"):
        return addr[6:8] == "7F"  # 127.x.x.x, little-endian hex
    return addr == "0" * 24 + "01000000" or addr[-8:] == "0100007F" and addr.startswith("0" * 16 + "0000FFFF")


def test_zenoh_publishes_outputs_subscribes_inputs_answers_queries_on_loopback_only(tmp_path, live):
    import zenoh

    from io_clients.bridges.zenohbridge import default_config

    proc, db, name = live("--realtime")
    path = _mapping(tmp_path, """\
        endpoints:
          viz: {type: zenoh}
        mappings:
          - {signal: g.y, endpoint: viz, direction: out, rate: 10}
          - {signal: cnt.count, endpoint: viz, direction: out, rate: 10}
          - {signal: i.u, endpoint: viz, direction: in}
        """)
    before = set(_sockets_of_this_process())
    with Bridge(db, load_mapping(str(path))) as bridge:
        bridge.start()
        ep = bridge.endpoints["viz"]
        # the default session opens no socket beyond loopback
        new = set(_sockets_of_this_process()) - before
        assert new and all(_loopback(fam, addr) for fam, addr, _ in new), new
        assert ep.locators and all(loc.startswith("tcp/127.0.0.1:") for loc in ep.locators)
        samples = []
        with zenoh.open(default_config(listen=(), connect=ep.locators)) as s:
            sub = s.declare_subscriber(f"rtcosim/{name}/**", lambda smp: samples.append(
                (str(smp.key_expr), json.loads(smp.payload.to_string()))))
            assert _wait(lambda: len(samples) >= 10)
            for key, body in list(samples):
                tick = body["tick"]
                assert body["time"] == pytest.approx(tick * 0.001, abs=1e-12)
                if key.endswith("/g.y"):
                    assert body["value"] == pytest.approx(2.0 * (tick - 1) * 0.001, abs=1e-12)
                else:
                    assert key == f"rtcosim/{name}/cnt.count" and body["value"] == tick
            # an input sample lands at the next tick boundary, logged as an event
            s.put(f"rtcosim/{name}/i.u", "2.0")
            assert _wait(lambda: db.snapshot()["i.u"] == 2.0)
            s.put(f"rtcosim/{name}/i.u", json.dumps({"value": 3}))
            assert _wait(lambda: db.snapshot()["i.u"] == 3.0)
            s.put(f"rtcosim/{name}/i.u", "not json")
            assert _wait(lambda: ep.stats.bad == 1)
            assert [e.value for e in db.events() if e.name == "i.u"] == [2.0, 3.0]
            cat = [r.ok.payload.to_string() for r in s.get(f"rtcosim/{name}/@catalog", timeout=5) if r.ok]
            assert cat and rtdb.Catalog.from_json(cat[0]).signal("g.y").causality == "output"
            vals = [json.loads(r.ok.payload.to_string()) for r in s.get(f"rtcosim/{name}/@values", timeout=5) if r.ok]
            assert vals and vals[0]["values"]["i.u"] == 3.0 and vals[0]["tick"] <= db.tick
            sub.undeclare()


# ---- stale inputs ----------------------------------------------------------------------------------------------
def test_stale_default_writes_its_value_once_and_hold_does_nothing(tmp_path, live):
    proc, db, name = live("--realtime")
    path = _mapping(tmp_path, """\
        endpoints:
          plat: {type: udp, bind: "127.0.0.1:0", receive: {fields: {u: d, k: d}}}
        mappings:
          - {signal: i.u, endpoint: plat, direction: in, field: u, stale: {timeout: 0.2, policy: default, value: -1.5}}
          - {signal: g.k, endpoint: plat, direction: in, field: k, stale: {timeout: 0.2, policy: hold}}
        """)
    with Bridge(db, load_mapping(str(path))) as bridge:
        bridge.start()
        tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        tx.sendto(struct.pack("<dd", 1.0, 3.0), bridge.endpoints["plat"].address)
        assert _wait(lambda: db.snapshot()["g.k"] == 3.0 and db.snapshot()["i.u"] == 1.0)
        st = bridge.endpoints["plat"].stats
        assert _wait(lambda: st.stale == 2, timeout=5)
        assert _wait(lambda: db.snapshot()["i.u"] == -1.5)
        time.sleep(0.3)
        writes = [(e.name, e.value) for e in db.events() if e.kind == "write"]
        assert writes == [("i.u", 1.0), ("g.k", 3.0), ("i.u", -1.5)]  # once; hold writes nothing
        assert db.snapshot()["g.k"] == 3.0 and st.stale_now == {"i.u", "g.k"}
        tx.sendto(struct.pack("<dd", 0.5, 4.0), bridge.endpoints["plat"].address)
        assert _wait(lambda: db.snapshot()["i.u"] == 0.5)
        assert "i.u" not in st.stale_now
        tx.close()
        # every transition is an event in the RTDB, at a tick boundary, in order
        assert _wait(lambda: len([e for e in db.events() if e.kind == "fresh"]) == 2)
        notes = [(e.kind, e.name) for e in db.events() if e.kind in ("stale", "fresh")]
        assert sorted(notes[:2]) == [("stale", "g.k"), ("stale", "i.u")] and sorted(notes[2:]) == [("fresh", "g.k"), ("fresh", "i.u")]
        first = {}
        for e in db.events():
            first.setdefault((e.kind, e.name), e.tick)
        # stale 0.2 s (wall clock) after the first packet: in real time at 1 ms ticks, about 200 ticks later
        assert first[("stale", "i.u")] - first[("write", "i.u")] >= 150


def test_stale_stop_stops_the_run_from_the_io_command(tmp_path, live):
    proc, db, name = live("--realtime")
    path = _mapping(tmp_path, """\
        endpoints:
          plat: {type: udp, bind: "127.0.0.1:0", receive: {fields: {u: d}}}
        mappings:
          - {signal: i.u, endpoint: plat, direction: in, field: u, stale: {timeout: 0.3, policy: stop}}
        """)
    r = rtcosim("io", name, path)
    assert r.returncode == 0, r.stderr
    assert "attached to" in r.stderr and "bridges stopped (the run stopped)" in r.stderr
    assert "stale 1" in r.stderr
    stdout, stderr = proc.communicate(timeout=30)
    assert proc.returncode == 0 and "stopped by a client" in stdout, stderr
    assert [(e.kind, e.name) for e in client_events(db.events())] == [("stale", "i.u"), ("stop", None)]


# ---- the CLI ---------------------------------------------------------------------------------------------------
def test_run_with_io_starts_the_bridges_status_shows_them_and_they_stop_with_the_run(tmp_path, test_fmus):
    ssd = _system(tmp_path, test_fmus, "iorun")
    path = _mapping(tmp_path, """\
        endpoints:
          plat: {type: udp, bind: "127.0.0.1:0", receive: {fields: {u: d}}}
          viz: {type: zenoh}
        mappings:
          - {signal: i.u, endpoint: plat, direction: in, field: u}
          - {signal: g.y, endpoint: viz, direction: out, rate: 100}
        """)
    proc, db, name = _start(ssd, "--stop-time", "none", "--realtime", "--io", path)
    try:
        status = {}

        def up():
            r = rtcosim("io", "status", "--system", name)
            status["r"] = r
            return r.returncode == 0 and "127.0.0.1:" in r.stdout and "tcp/127.0.0.1:" in r.stdout
        assert _wait(up, timeout=30), status["r"].stderr
        out = status["r"].stdout
        assert f"system {name}" in out and "plat" in out and "viz" in out and "10" in out  # 10 Hz publisher
        port = int(out.split("127.0.0.1:")[1].split()[0])
        tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        tx.sendto(struct.pack("<d", 2.0), ("127.0.0.1", port))
        assert _wait(lambda: db.snapshot()["i.u"] == 2.0)
        tx.close()
        db.stop()
        stdout, stderr = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == 0, stderr
    assert "bridges stopped (the run stopped)" in stderr
    assert not read_status(name)  # the status file went with the bridges
    assert not [f for f in os.listdir("/dev/shm") if f.startswith(f"rtcosim-io.{name}.")]
    db.close()


def test_cli_errors_are_one_line_each(tmp_path, live):
    bad = _mapping(tmp_path, """\
        endpoints:
          plat: {type: udp, bind: "127.0.0.1:0", receive: {fields: {u: d}}}
        mappings:
          - {signal: i.u, endpoint: plat, direction: in, field: q}
          - {signal: i.u, endpoint: plat, direction: up}
        """)
    r = rtcosim("io", "anything", bad)
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and f"error: {bad}:5: mappings[1].direction" in r.stderr
    r = rtcosim("io", "check", tmp_path / "nofile.yaml")
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "cannot read the mapping file" in r.stderr
    r = rtcosim("io", "status", "--system", "no-such-system-io")
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "no bridges are running" in r.stderr
    good = _mapping(tmp_path, """\
        endpoints:
          plat: {type: udp, bind: "127.0.0.1:0", receive: {fields: {u: d}}}
        mappings:
          - {signal: g.u, endpoint: plat, direction: in, field: u}
          - {signal: i.nope, endpoint: plat, direction: in, field: u}
        """, "good.yaml")
    r = rtcosim("io", "no-such-system-io", good)
    assert r.returncode == 5 and r.stderr.count("\n") == 1 and "no running system named" in r.stderr
    proc, db, name = live("--realtime")
    r = rtcosim("io", name, good)
    assert r.returncode == 2 and r.stderr.count("\n") == 2 and "Traceback" not in r.stderr
    assert f"error: {good}:4: mappings[0]: an input route cannot set 'g.u'" in r.stderr
    assert f"error: {good}:5: mappings[1]: system 'iosys' has no signal 'i.nope'" in r.stderr
    r = rtcosim("io", "check", good, "--system", name)
    assert r.returncode == 2 and r.stderr.count("\n") == 2
    assert db.state == "running"  # a bridge that cannot start leaves a run alone (without --io)


# ---- CAN -------------------------------------------------------------------------------------------------------
DBC = """\
VERSION ""

NS_ :

BS_:

BU_: SIM ECU

BO_ 256 SimOut: 8 SIM
 SG_ y : 0|32@1- (0.001,0) [-100000|100000] "" ECU
 SG_ count : 32|16@1+ (1,0) [0|65535] "" ECU
 SG_ alive : 48|4@1+ (1,0) [0|15] "" ECU
 SG_ crc : 56|8@1+ (1,0) [0|255] "" ECU

BO_ 512 EcuCmd: 4 ECU
 SG_ u : 0|16@1- (0.01,0) [-300|300] "" SIM
 SG_ alive : 16|4@1+ (1,0) [0|15] "" SIM
 SG_ crc : 24|8@1+ (1,0) [0|255] "" SIM

BA_DEF_ BO_  "GenMsgCycleTime" INT 0 65535;
BA_DEF_DEF_  "GenMsgCycleTime" 0;
BA_ "GenMsgCycleTime" BO_ 256 10;
"""


def test_can_frames_at_their_cycle_time_with_e2e_and_inputs_from_the_bus(tmp_path, live):
    can = pytest.importorskip("can")
    import cantools

    from io_clients.bridges.can import crc8_j1850

    proc, db, name = live("--realtime")
    (tmp_path / "bench.dbc").write_text(DBC)
    channel = f"rtcosim-test-{os.getpid()}-{time.monotonic_ns()}"
    path = _mapping(tmp_path, f"""\
        endpoints:
          ecu:
            type: can
            interface: virtual
            channel: {channel}
            dbc: bench.dbc
            e2e:
              SimOut: {{counter: alive, crc: crc, data_id: 0x123}}
              EcuCmd: {{counter: alive, crc: crc, data_id: 0x200}}
        mappings:
          - {{signal: g.y, endpoint: ecu, direction: out, field: SimOut.y}}
          - {{signal: cnt.count, endpoint: ecu, direction: out, field: SimOut.count}}
          - {{signal: i.u, endpoint: ecu, direction: in, field: EcuCmd.u}}
        """)
    dbc = cantools.database.load_file(str(tmp_path / "bench.dbc"))
    out_msg, cmd = dbc.get_message_by_name("SimOut"), dbc.get_message_by_name("EcuCmd")
    bus = can.Bus(interface="virtual", channel=channel)
    try:
        with Bridge(db, load_mapping(str(path))) as bridge:
            bridge.start()
            frames = []
            while len(frames) < 8:
                f = bus.recv(timeout=5)
                assert f is not None
                frames.append(f)
            alive = []
            for f in frames:
                assert f.arbitration_id == 256 and len(f.data) == 8
                v = out_msg.decode(bytes(f.data))
                tick = v["count"]  # Counter's count is its tick (rate 1)
                assert v["y"] == pytest.approx(2.0 * (tick - 1) * 0.001, abs=1e-9)  # y(n) = k*ramp(n-1)
                zeroed = bytes(f.data[:7]) + b"\0"
                assert v["crc"] == crc8_j1850(bytes([0x23, 0x01]) + zeroed)
                alive.append(v["alive"])
            assert alive == [(alive[0] + i) % 16 for i in range(8)]
            slots = [out_msg.decode(bytes(f.data))["count"] // 10 for f in frames]  # 10 ms cycle, 1 ms ticks
            assert slots == sorted(set(slots))

            def command(u, counter, *, good_crc=True):
                data = bytearray(cmd.encode({"u": u, "alive": counter, "crc": 0}))
                crc = crc8_j1850(bytes([0x00, 0x02]) + bytes(data))
                data[3] = crc if good_crc else crc ^ 0x55
                return can.Message(arbitration_id=512, is_extended_id=False, data=bytes(data))

            stats = bridge.endpoints["ecu"].stats
            bus.send(command(2.0, 1))
            assert _wait(lambda: db.snapshot()["i.u"] == 2.0)
            bus.send(command(3.0, 2, good_crc=False))   # bad CRC
            bus.send(command(3.0, 1))                   # a frozen counter
            bus.send(can.Message(arbitration_id=0x7FF, is_extended_id=False, data=b"\1\2"))  # unknown id
            bus.send(can.Message(arbitration_id=512, is_extended_id=False, data=b"\1\2"))    # wrong length
            assert _wait(lambda: stats.bad == 4), stats.last_bad
            bus.send(command(-1.25, 2))
            assert _wait(lambda: db.snapshot()["i.u"] == -1.25)
            assert [e.value for e in db.events() if e.name == "i.u"] == [2.0, -1.25]
            assert bridge.status()["endpoints"][0]["rates_hz"] == [100.0]
    finally:
        bus.shutdown()


def test_can_e2e_hook_and_dbc_problems(tmp_path, live):
    can = pytest.importorskip("can")
    (tmp_path / "bench.dbc").write_text(DBC)
    (tmp_path / "myhook.py").write_text(textwrap.dedent("""\
        CALLS = []
        def protect(name, data, sending):
            CALLS.append((name, sending))
            if sending:
                return data[:-1] + bytes([0xAA])
            return data if data[-1] == 0xAA else None
        """))
    bad = _mapping(tmp_path, """\
        endpoints:
          ecu:
            type: can
            interface: virtual
            channel: x
            dbc: bench.dbc
            e2e: {Nope: {counter: alive}, SimOut: {crc: crcc}}
        mappings:
          - {signal: g.y, endpoint: ecu, direction: out, field: SimOut.yy}
          - {signal: g.y, endpoint: ecu, direction: out, field: Other.y}
        """, "bad.yaml")
    with pytest.raises(MappingError) as exc:
        load_mapping(str(bad))
    text = "\n".join(exc.value.problems)
    assert len(exc.value.problems) == 4, text
    assert f"{bad}:7: endpoints.ecu.e2e: the DBC has no message 'Nope'" in text
    assert "message 'SimOut' has no signal 'crcc'" in text
    assert f"{bad}:9: mappings[0]: message 'SimOut' has no signal 'yy'" in text
    assert f"{bad}:10: mappings[1]: the DBC has no message 'Other'" in text
    proc, db, name = live("--realtime")
    channel = f"rtcosim-hook-{os.getpid()}-{time.monotonic_ns()}"
    path = _mapping(tmp_path, f"""\
        endpoints:
          ecu: {{type: can, interface: virtual, channel: {channel}, dbc: bench.dbc,
                e2e: {{EcuCmd: {{hook: "myhook:protect"}}, SimOut: {{hook: "myhook:protect"}}}}}}
        mappings:
          - {{signal: cnt.count, endpoint: ecu, direction: out, field: SimOut.count}}
          - {{signal: i.u, endpoint: ecu, direction: in, field: EcuCmd.u}}
        """)
    bus = can.Bus(interface="virtual", channel=channel)
    try:
        with Bridge(db, load_mapping(str(path))) as bridge:
            bridge.start()
            f = bus.recv(timeout=5)
            assert f is not None and f.data[-1] == 0xAA
            bus.send(can.Message(arbitration_id=512, is_extended_id=False, data=b"\x64\x00\x00\x55"))  # rejected
            bus.send(can.Message(arbitration_id=512, is_extended_id=False, data=b"\x64\x00\x00\xAA"))  # u = 1.0
            assert _wait(lambda: db.snapshot()["i.u"] == 1.0)
            assert bridge.endpoints["ecu"].stats.bad == 1
    finally:
        bus.shutdown()


def test_can_on_socketcan_vcan_across_processes(tmp_path, live):
    """The same bridge on SocketCAN (vcan0, which the machine must provide: `ip link add
    dev vcan0 type vcan`), run by `rtcosim io` in its own process; skipped without it."""
    can = pytest.importorskip("can")
    try:
        bus = can.Bus(interface="socketcan", channel="vcan0")
    except Exception as exc:
        pytest.skip(f"no SocketCAN vcan0 here ({exc})")
    import subprocess
    import sys

    try:
        (tmp_path / "bench.dbc").write_text(DBC)
        proc, db, name = live("--realtime")
        path = _mapping(tmp_path, """\
            endpoints:
              ecu: {type: can, interface: socketcan, channel: vcan0, dbc: bench.dbc}
            mappings:
              - {signal: i.u, endpoint: ecu, direction: in, field: EcuCmd.u}
            """)
        io = subprocess.Popen([sys.executable, "-m", "io_clients.cli", "io", name, str(path)],
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        assert _wait(lambda: read_status(name), timeout=30)
        bus.send(can.Message(arbitration_id=512, is_extended_id=False, data=b"\xc8\x00\x00\x00"))  # u = 2.0
        assert _wait(lambda: db.snapshot()["i.u"] == 2.0)
        db.stop()
        io.communicate(timeout=30)
        assert io.returncode == 0
    finally:
        bus.shutdown()


# ---- back-pressure, status file, as fast as possible -----------------------------------------------------------
def test_the_input_queue_drops_its_oldest_entries_and_counts_them():
    from io_clients.bridges.runtime import EndpointStats, InputQueue

    q = InputQueue(3)
    a, b = EndpointStats("a", "udp"), EndpointStats("b", "udp")
    for i in range(5):
        q.put("route", i, a if i < 2 else b)
    assert [v for _, v, _ in q.take()] == [2, 3, 4]
    assert (a.dropped, b.dropped) == (2, 0) and len(q) == 0


def test_status_lives_in_the_rtdb_and_goes_with_the_bridge(tmp_path, live):
    proc, db, name = live()  # as fast as possible: outputs follow the ticks, not the wall clock
    listener, port = _udp_listener()
    path = _mapping(tmp_path, f"""\
        endpoints:
          plat: {{type: udp, send_to: "127.0.0.1:{port}", send: {{fields: {{tick: q, y: d}}}}}}
        mappings:
          - {{signal: "@tick", endpoint: plat, direction: out, field: tick, rate: 1000}}
          - {{signal: g.y, endpoint: plat, direction: out, field: y, rate: 1000}}
        """)
    with Bridge(db, load_mapping(str(path))) as bridge:
        bridge.start()
        assert _wait(lambda: read_status(name))
        # in the RTDB's client section, read by another attachment (as the GUI and `io status` do)
        with rtdb.attach(name) as other:
            (st,) = other.client_status("io")
        assert st["pid"] == os.getpid() and st["mapping"] == str(path) and st["system"] == name
        assert not [f for f in os.listdir(os.environ.get("XDG_RUNTIME_DIR") or "/dev/shm")
                    if f.startswith(f"rtcosim-io.{name}.")]  # no side file
        got = [struct.unpack("<qd", listener.recv(100)) for _ in range(5)]
        for tick, y in got:
            assert y == pytest.approx(2.0 * (tick - 1) * 0.001, abs=1e-9)
        slots = [t // 1000 for t, _ in got]
        assert slots == sorted(set(slots))  # at most one datagram per 1000 ticks, however fast they go
        st = read_status(name)[0]
        assert st["endpoints"][0]["rates_hz"] == [1.0] and st["state"] == "running"
    assert not read_status(name)
    listener.close()


def test_client_status_slots_are_claimed_replaced_and_given_back(tmp_path, live):
    proc, db, name = live()
    with rtdb.attach(name) as a, rtdb.attach(name) as b:
        a.publish_status("io", {"n": 1})
        a.publish_status("io", {"n": 2})  # replaces, in the same slot
        a.publish_status("gui", {"x": "y"})
        assert [(s["kind"], s.get("n")) for s in b.client_status()] == [("io", 2), ("gui", None)]
        assert [s["n"] for s in b.client_status("io")] == [2]
        with pytest.raises(rtdb.RtdbError, match="does not fit"):
            a.publish_status("io", {"big": "x" * 20000})
        assert [s["n"] for s in b.client_status("io")] == [2]  # the last good one stays
        a.clear_status("io")
        a.clear_status("io")  # safe twice
        assert [s["kind"] for s in b.client_status()] == ["gui"]
        a.clear_status("gui")
        assert b.client_status() == []


def test_run_with_io_whose_mapping_does_not_fit_the_system_does_not_start(tmp_path, test_fmus):
    ssd = _system(tmp_path, test_fmus, "iobad")
    path = _mapping(tmp_path, """\
        endpoints:
          plat: {type: udp, bind: "127.0.0.1:0", receive: {fields: {u: d}}}
        mappings:
          - {signal: g.y, endpoint: plat, direction: in, field: u}
        """)
    r = rtcosim("run", ssd, "--stop-time", "none", "--realtime", "--io", path, "--name",
                f"iobad-{os.getpid()}-{time.monotonic_ns() % 10**6}")
    assert r.returncode == 2, r.stderr  # checked against the system's catalog before the run starts
    assert f"error: {path}:4: mappings[0]: an input route cannot set 'g.y'" in r.stderr
    assert "ran " not in r.stdout and "Traceback" not in r.stderr
    bad = _mapping(tmp_path, "endpoints: {}\nmappings: [{signal: g.y}]\n", "worse.yaml")
    r = rtcosim("run", ssd, "--stop-time", "none", "--io", bad)
    assert r.returncode == 2 and f"error: {bad}:2: mappings[0].endpoint: Field required; add it" in r.stderr


def test_ctrl_c_stops_the_io_command_cleanly_and_leaves_the_run_alone(tmp_path, live):
    import signal
    import subprocess
    import sys

    proc, db, name = live("--realtime")
    path = _mapping(tmp_path, """\
        endpoints:
          viz: {type: zenoh}
        mappings:
          - {signal: g.y, endpoint: viz, direction: out, rate: 10}
        """)
    io = subprocess.Popen([sys.executable, "-m", "io_clients.cli", "io", name, str(path)],
                          stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert _wait(lambda: read_status(name), timeout=30)
        io.send_signal(signal.SIGINT)
        _, err = io.communicate(timeout=30)
    finally:
        if io.poll() is None:
            io.kill()
            io.communicate()
    assert io.returncode == 0 and "bridges stopped (interrupted)" in err and "Traceback" not in err, err
    assert not read_status(name) and db.state == "running"


def test_can_fd_frames(tmp_path, live):
    can = pytest.importorskip("can")
    import cantools

    (tmp_path / "fd.dbc").write_text(textwrap.dedent("""\
        VERSION ""
        NS_ :
        BS_:
        BU_: SIM ECU
        BO_ 768 Wide: 64 SIM
         SG_ x : 0|64@1- (1,0) [0|0] "" ECU
         SG_ count : 448|32@1+ (1,0) [0|4294967295] "" ECU
        BA_DEF_ BO_ "VFrameFormat" ENUM "StandardCAN","ExtendedCAN","reserved","reserved","reserved","reserved","reserved","reserved","reserved","reserved","reserved","reserved","reserved","reserved","StandardCAN_FD","ExtendedCAN_FD";
        BA_DEF_DEF_ "VFrameFormat" "StandardCAN";
        BA_ "VFrameFormat" BO_ 768 14;
        """))
    proc, db, name = live("--realtime")
    channel = f"rtcosim-fd-{os.getpid()}-{time.monotonic_ns()}"
    path = _mapping(tmp_path, f"""\
        endpoints:
          ecu: {{type: can, interface: virtual, channel: {channel}, dbc: fd.dbc, fd: true}}
        mappings:
          - {{signal: cnt.count, endpoint: ecu, direction: out, field: Wide.count, rate: 20}}
          - {{signal: i.x, endpoint: ecu, direction: out, field: Wide.x, rate: 20, scale: 0.001}}
        """)
    msg = cantools.database.load_file(str(tmp_path / "fd.dbc")).get_message_by_name("Wide")
    bus = can.Bus(interface="virtual", channel=channel, fd=True)
    try:
        with Bridge(db, load_mapping(str(path))) as bridge:
            bridge.start()
            f = bus.recv(timeout=5)
            assert f is not None and f.is_fd and len(f.data) == 64
            v = msg.decode(bytes(f.data))
            assert v["count"] > 0 and v["x"] == 0  # i.u is 0, so x stays 0
    finally:
        bus.shutdown()


def test_zenoh_bundle_publishes_one_sample_per_tick_with_every_output(tmp_path, live):
    import zenoh

    from io_clients.bridges.zenohbridge import default_config

    proc, db, name = live("--realtime")
    path = _mapping(tmp_path, """\
        endpoints:
          viz: {type: zenoh, bundle: "rtcosim/{system}/@outputs"}
        mappings:
          - {signal: g.y, endpoint: viz, direction: out, rate: 10}
          - {signal: cnt.count, endpoint: viz, direction: out, rate: 10}
          - {signal: i.x, endpoint: viz, direction: out, rate: 20}
        """)
    with Bridge(db, load_mapping(str(path))) as bridge:
        bridge.start()
        got = []
        with zenoh.open(default_config(listen=(), connect=bridge.endpoints["viz"].locators)) as s:
            sub = s.declare_subscriber(f"rtcosim/{name}/@outputs",
                                       lambda smp: got.append(json.loads(smp.payload.to_string())))
            assert _wait(lambda: len(got) >= 6)
            sub.undeclare()
        for body in got:
            v = body["values"]
            assert set(v) in ({"g.y", "cnt.count"}, {"i.x"})
            if "g.y" in v:
                assert v["cnt.count"] == body["tick"]
                assert v["g.y"] == pytest.approx(2.0 * (body["tick"] - 1) * 0.001, abs=1e-12)
    bad = _mapping(tmp_path, "endpoints: {viz: {type: zenoh, bundle: 'a//b'}}\nmappings: []\n", "bad.yaml")
    with pytest.raises(MappingError) as exc:
        load_mapping(str(bad))
    assert exc.value.problems[0].startswith(f"{bad}:1: endpoints.viz.bundle: 'a//b' is not a zenoh key expression")


# ---- units, and the mapping named in the SSD -----------------------------------------------------------------
UNIT_SSD = """<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"
  xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon" version="1.0" name="{name}">
  <ssd:System name="{name}">
    <ssd:Connectors>
      <ssd:Connector name="speed" kind="input"><ssc:Real unit="m/s"/></ssd:Connector>
      <ssd:Connector name="temp" kind="input"><ssc:Real unit="K"/></ssd:Connector>
      <ssd:Connector name="dist" kind="output"><ssc:Real unit="m"/></ssd:Connector>
    </ssd:Connectors>
    <ssd:Elements>
      <ssd:Component name="i" source="Integrator.fmu"><ssd:Connectors>
        <ssd:Connector name="u" kind="input"><ssc:Real/></ssd:Connector>
        <ssd:Connector name="x" kind="output"><ssc:Real/></ssd:Connector></ssd:Connectors></ssd:Component>
      <ssd:Component name="g" source="Gain.fmu"><ssd:Connectors>
        <ssd:Connector name="u" kind="input"><ssc:Real/></ssd:Connector>
        <ssd:Connector name="y" kind="output"><ssc:Real/></ssd:Connector></ssd:Connectors></ssd:Component>
    </ssd:Elements>
    <ssd:Connections>
      <ssd:Connection startConnector="speed" endElement="i" endConnector="u"/>
      <ssd:Connection startConnector="temp" endElement="g" endConnector="u"/>
      <ssd:Connection startElement="i" startConnector="x" endConnector="dist"/>
    </ssd:Connections>
    <ssd:Annotations><ssc:Annotation type="org.rtcosim">
      <rt:Simulation xmlns:rt="urn:rtcosim:ssp:1" baseStep="0.001"/></ssc:Annotation>{io}</ssd:Annotations>
  </ssd:System>
  <ssd:Units>
    <ssc:Unit name="m/s"><ssc:BaseUnit m="1" s="-1"/></ssc:Unit>
    <ssc:Unit name="m"><ssc:BaseUnit m="1"/></ssc:Unit>
    <ssc:Unit name="K"><ssc:BaseUnit K="1"/></ssc:Unit>
  </ssd:Units>
  <ssd:DefaultExperiment startTime="0" stopTime="1"/>
</ssd:SystemStructureDescription>
"""


def _unit_system(tmp_path, test_fmus, io=""):
    for fmu in ("Integrator", "Gain"):
        shutil.copy(test_fmus[fmu], tmp_path / f"{fmu}.fmu")
    path = tmp_path / "units.ssd"
    path.write_text(UNIT_SSD.format(name="iounits", io=io))
    return path


UNIT_MAPPING = """\
    endpoints:
      plat: {{type: udp, bind: "127.0.0.1:0", receive: {{fields: {{v: d, t: d}}}},
             send_to: "127.0.0.1:{port}", send: {{fields: {{tick: q, d: d}}}}}}
    mappings:
      - {{signal: speed, endpoint: plat, direction: in, field: v, unit: km/h}}
      - {{signal: temp, endpoint: plat, direction: in, field: t, unit: degC, scale: 0.5}}
      - {{signal: "@tick", endpoint: plat, direction: out, field: tick}}
      - {{signal: dist, endpoint: plat, direction: out, field: d, unit: mm}}
    """


def test_units_on_the_wire_are_converted_into_the_signals_units(tmp_path, test_fmus):
    ssd = _unit_system(tmp_path, test_fmus)
    proc, db, name = _start(ssd, "--stop-time", "none", "--realtime")
    listener, port = _udp_listener()
    try:
        path = _mapping(tmp_path, UNIT_MAPPING.format(port=port))
        with Bridge(db, load_mapping(str(path))) as bridge:
            bridge.start()
            tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            # 72 km/h = 72 / 3.6 = 20 m/s; raw 50 * scale 0.5 = 25 degC = 298.15 K
            tx.sendto(struct.pack("<dd", 72.0, 50.0), bridge.endpoints["plat"].address)
            assert _wait(lambda: db.snapshot()["speed"] != 0.0)
            snap = db.snapshot()
            assert snap["speed"] == pytest.approx(20.0, rel=1e-12)
            assert snap["temp"] == pytest.approx(298.15, rel=1e-12)
            # dist (m) goes out in mm: 1000 times the RTDB value of the tick the datagram names
            time.sleep(0.2)
            for _ in range(50):
                tick, d_mm = struct.unpack("<qd", listener.recv(100))
            x_m = d_mm / 1000.0
            # the integrator's x grows by 20 m/s * 1 ms per tick once the speed is set
            assert x_m > 0 and x_m == pytest.approx(round(x_m / 0.02) * 0.02, abs=1e-9)
            assert x_m <= db.snapshot()["dist"]
            tx.close()
    finally:
        listener.close()
        db.stop()
        proc.communicate(timeout=30)


def test_a_unit_of_another_dimension_is_a_one_line_error_before_the_run(tmp_path, test_fmus):
    ssd = _unit_system(tmp_path, test_fmus)
    bad = _mapping(tmp_path, """\
        endpoints:
          plat: {type: udp, bind: "127.0.0.1:0", receive: {fields: {v: d}}}
        mappings:
          - {signal: speed, endpoint: plat, direction: in, field: v,
             unit: N}
          - {signal: temp, endpoint: plat, direction: in, field: v, unit: furlongs}
        """)
    r = rtcosim("io", "check", bad)  # the unknown unit is the file's own problem
    assert r.returncode == 2
    assert r.stderr.strip().splitlines() == [
        f"error: {bad}:6: mappings[1]: unit 'furlongs' is unknown; give an SI unit, a common one (km/h, rpm, deg, "
        "bar) or a product of them (N*m)"]
    bad.write_text(bad.read_text().replace("furlongs", "K"))
    r = rtcosim("run", ssd, "--stop-time", "none", "--io", bad, "--name", f"iounits-{os.getpid()}")
    assert r.returncode == 2 and "ran " not in r.stdout and "Traceback" not in r.stderr
    (line,) = [x for x in r.stderr.splitlines() if x.startswith("error:")]
    assert line.startswith(f"error: {bad}:5: mappings[0]: unit 'N' does not fit 'speed' [m/s]: ")
    assert "different dimensions" in line


def test_the_mapping_named_in_the_ssd_annotation_runs_and_io_overrides_it(tmp_path, test_fmus):
    listener, port = _udp_listener()
    _mapping(tmp_path, UNIT_MAPPING.format(port=port), "bench.yaml")
    ssd = _unit_system(tmp_path, test_fmus, io='<ssc:Annotation type="org.rtcosim"><rt:IO xmlns:rt="urn:rtcosim:ssp:1" '
                                                   'mapping="bench.yaml"/></ssc:Annotation>')
    name = f"iossd-{os.getpid()}"
    proc = subprocess.Popen([sys.executable, "-m", "io_clients.cli", "run", str(ssd), "--stop-time", "none",
                             "--realtime", "--name", name], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, env={**os.environ, "PYTHONPATH": str(ROOT)})
    try:
        listener.settimeout(60)
        tick, _ = struct.unpack("<qd", listener.recv(100))  # the annotation's bridges send
        assert tick >= 0
    finally:
        try:
            with rtdb.attach(name) as db:
                db.stop()
        except rtdb.RtdbError:
            pass
        out, err = proc.communicate(timeout=60)
        listener.close()
    assert proc.returncode == 0, err
    assert "bridges of" in err and "bench.yaml" in err
    r = rtcosim("info", ssd)
    assert r.returncode == 0 and f"I/O mapping (rt:IO, started by `rtcosim run`): {tmp_path / 'bench.yaml'}" in r.stdout
    # --io wins over the annotation: a file with a problem of its own shows that it is the one read
    other = _mapping(tmp_path, "endpoints: {}\nmappings: [{signal: speed}]\n", "other.yaml")
    r = rtcosim("run", ssd, "--stop-time", "0.1", "--io", other)
    assert r.returncode == 2 and f"error: {other}:2: mappings[0].endpoint: Field required; add it" in r.stderr
    # a missing file named by the annotation: one line naming the SSD element
    ssd.write_text(ssd.read_text().replace('mapping="bench.yaml"', 'mapping="nope.yaml"'))
    r = rtcosim("run", ssd, "--stop-time", "0.1")
    (line,) = [x for x in r.stderr.splitlines() if x.startswith("error:")]
    assert r.returncode == 2 and "rt:IO@mapping" in line and "'nope.yaml' is not a file" in line


def test_the_rt_io_annotation_is_read_as_data_with_its_problems_in_one_line_each(tmp_path, test_fmus):
    import zipfile

    from orchestrator.api import ValidationError, open_system

    io = ('<ssc:Annotation type="org.rtcosim"><rt:IO xmlns:rt="urn:rtcosim:ssp:1" '
          'mapping="{m}"{extra}/></ssc:Annotation>')
    (tmp_path / "bench.yaml").write_text("endpoints: {}\nmappings: []\n")
    ssd = _unit_system(tmp_path, test_fmus, io=io.format(m="bench.yaml", extra=""))
    with open_system(str(ssd)) as system:
        assert system.io_mapping == str(tmp_path / "bench.yaml")
    # inside an .ssp archive: the archive's own file, and nothing outside it
    ssp = tmp_path / "units.ssp"
    with zipfile.ZipFile(ssp, "w") as z:
        z.writestr("SystemStructure.ssd", ssd.read_text().replace('source="', 'source="resources/'))
        for f in ("Integrator.fmu", "Gain.fmu"):
            z.write(tmp_path / f, f"resources/{f}")
        z.writestr("bench.yaml", "endpoints: {}\nmappings: []\n")
    with open_system(str(ssp)) as system:
        assert os.path.basename(system.io_mapping) == "bench.yaml" and os.path.isfile(system.io_mapping)
        assert not system.io_mapping.startswith(str(tmp_path))  # the extracted copy
    ssd.write_text(UNIT_SSD.format(name="iounits", io=io.format(m="bench.yaml", extra=' rate="1"')
                                   + io.format(m="bench.yaml", extra="")))
    with pytest.raises(ValidationError) as exc:
        with open_system(str(ssd)):
            pass
    problems = exc.value.problems
    assert any("rt:IO@rate" in p and "is not a known attribute" in p for p in problems), problems
    assert any("rt:IO" in p and "is given twice" in p for p in problems), problems
    assert all("\n" not in p for p in problems)
