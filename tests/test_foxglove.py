"""``rtcosim foxglove``: the live Foxglove server, checked with a plain WebSocket client that
speaks the Foxglove WebSocket protocol (the foxglove-sdk 0.30 server selects subprotocol
``foxglove.sdk.v1``, the successor of ``foxglove.websocket.v1``; the messages are those of
the protocol's v1 spec: serverInfo, advertise, subscribe, binary message data (opcode 1:
subscription id u32, log time u64, payload), client advertise and client message data
(client opcode 1: channel id u32, payload), getParameters/setParameters, status).

The system is made of the project's test FMUs, live at h = 0.01 s in real time: Counter's
``count`` is its number of steps, so it equals the tick; Gain's ``y`` is ``k*u`` with ``u``
driven by Counter's ramp; Integrator's and Feedthrough's inputs are free (writable). Every
streamed value is compared with the RTDB's own history row of the same tick, decoded with
the advertised schema by an independent ROS 2 CDR decoder (mcap_ros2); and a run both
recorded and served live must give the same schema and the same message bytes per tick.
"""
from __future__ import annotations

import json
import math
import queue
import shutil
import struct
import subprocess
import sys
import threading
import time

import pytest

from tests.conftest import end_child, live_system
from tests.test_cli import component, run_name, write_ssd
from tests.test_run_control import _start, _wait

H = 0.01
SUBPROTOCOLS = ["foxglove.sdk.v1", "foxglove.websocket.v1"]


def _system_file(folder, test_fmus, name="foxsys", stop=1.0):
    for fmu in ("Counter", "Integrator", "Gain", "Feedthrough"):
        shutil.copy(test_fmus[fmu], folder / f"{fmu}.fmu")
    return write_ssd(folder, name, [component("cnt", "Counter.fmu", params={"slope": 1.0}),
                                    component("i", "Integrator.fmu"),
                                    component("g", "Gain.fmu", params={"k": 2.0}),
                                    component("ft", "Feedthrough.fmu")],
                     [("cnt", "ramp", "g", "u")], h=H, stop=stop)


@pytest.fixture(scope="module")
def live(tmp_path_factory, test_fmus):
    """(name, Database) of a system running until stopped, in real time."""
    ssd = _system_file(tmp_path_factory.mktemp("fox-system"), test_fmus)
    with live_system(ssd) as live_run:
        yield live_run


def _read_url(proc, lines: queue.Queue, out: list, prefix="rtcosim foxglove: ws://"):
    while True:
        try:
            line = lines.get(timeout=60)
        except queue.Empty:
            raise AssertionError(f"no URL printed: {out}") from None
        if line is None:
            raise AssertionError(f"ended without a URL: {out} {proc.stderr.read() if proc.stderr else ''}")
        out.append(line)
        if line.startswith(prefix):
            return line.split(": ", 1)[1].strip()


def _lines_of(stream) -> queue.Queue:
    lines: queue.Queue = queue.Queue()

    def pump():
        for line in stream:
            lines.put(line)
        lines.put(None)

    threading.Thread(target=pump, daemon=True).start()
    return lines


class Fox:
    """A ``rtcosim foxglove NAME --port 0`` child process and the URL it printed."""

    def __init__(self, *args):
        self.proc = subprocess.Popen([sys.executable, "-m", "io_clients.cli", "foxglove", "--port", "0",
                                      *map(str, args)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        self.out: list = []
        self.lines = _lines_of(self.proc.stdout)
        try:
            self.url = _read_url(self.proc, self.lines, self.out)
        except AssertionError:
            self.proc.kill()
            raise

    def close(self) -> str:
        return end_child(self.proc)


class Client:
    """A Foxglove WebSocket protocol client on the ``websockets`` sync API."""

    def __init__(self, url):
        from websockets.sync.client import connect

        self.ws = connect(url, subprotocols=SUBPROTOCOLS, open_timeout=20).__enter__()  # closed by close()
        self.texts: list[dict] = []
        self.server_info = self.wait_op("serverInfo")
        self.channels = {}
        adv = self.wait_op("advertise")
        for ch in adv["channels"]:
            self.channels[ch["topic"]] = ch

    def recv(self, timeout):
        msg = self.ws.recv(timeout=timeout)
        if isinstance(msg, str):
            msg = json.loads(msg)
            self.texts.append(msg)
        return msg

    def wait_op(self, op, timeout=20.0, pred=lambda m: True):
        for m in self.texts:
            if m.get("op") == op and pred(m):
                self.texts.remove(m)
                return m
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            try:
                m = self.recv(max(0.01, deadline - time.monotonic()))
            except TimeoutError:
                break
            if isinstance(m, dict) and m.get("op") == op and pred(m):
                self.texts.remove(m)
                return m
        raise AssertionError(f"no {op} within {timeout} s; got {self.texts[-5:]}")

    def statuses(self, timeout=3.0, *, until=None):
        """Status messages received within ``timeout`` (or until one matches ``until``)."""
        out = [m for m in self.texts if m.get("op") == "status"]
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline and not (until and any(until(m["message"]) for m in out)):
            try:
                m = self.recv(0.1)
            except TimeoutError:
                continue
            if isinstance(m, dict) and m.get("op") == "status":
                out.append(m)
        return out

    def send(self, obj):
        self.ws.send(json.dumps(obj))

    def subscribe(self, topic, sub_id=1):
        self.send({"op": "subscribe", "subscriptions": [{"id": sub_id, "channelId": self.channels[topic]["id"]}]})

    def messages(self, sub_id, n, timeout=20.0):
        """(log time, payload) of the next ``n`` binary messages of subscription ``sub_id``."""
        out = []
        deadline = time.monotonic() + timeout
        while len(out) < n and time.monotonic() < deadline:
            try:
                m = self.recv(0.5)
            except TimeoutError:
                continue
            if isinstance(m, bytes) and m[0] == 1:
                sid, log = struct.unpack_from("<IQ", m, 1)
                if sid == sub_id:
                    out.append((log, m[13:]))
        assert len(out) == n, f"{len(out)} of {n} messages within {timeout} s"
        return out

    def advertise(self, topic="/rtcosim/set", channel_id=1, encoding="json"):
        self.send({"op": "advertise", "channels": [{"id": channel_id, "topic": topic, "encoding": encoding,
                                                    "schemaName": "rtcosim.Set"}]})

    def publish(self, obj, channel_id=1):
        data = obj if isinstance(obj, bytes) else json.dumps(obj).encode()
        self.ws.send(b"\x01" + struct.pack("<I", channel_id) + data)  # client message data: opcode 1

    def close(self):
        self.ws.close()


@pytest.fixture(scope="module")
def fox(live):
    f = Fox(live[0])
    yield f
    f.close()


@pytest.fixture(scope="module")
def fox_writes(live):
    f = Fox(live[0], "--allow-writes")
    yield f
    f.close()


def _decoder(channel):
    from mcap_ros2._dynamic import generate_dynamic

    return generate_dynamic(channel["schemaName"], channel["schema"])[channel["schemaName"]]


def _field(msg, path):
    for part in path.split("."):
        msg = getattr(msg, part)
    return msg


def test_advertises_signals_and_events_like_a_recording(fox):
    c = Client(fox.url)
    try:
        assert c.ws.subprotocol == "foxglove.sdk.v1"
        caps = set(c.server_info["capabilities"])
        assert {"time", "parameters", "clientPublish"} <= caps
        sig = c.channels["/signals"]
        assert (sig["encoding"], sig["schemaName"], sig["schemaEncoding"]) == ("cdr", "rtcosim/msg/Signals", "ros2msg")
        # one nested message per component, the components' fields named after their variables
        for typ, fields in (("Cnt", ["count", "ramp"]), ("I", ["u", "x"]), ("G", ["u", "k", "y"]),
                            ("Ft", ["real_in", "integer_in", "boolean_in"])):
            assert f"rtcosim/{typ} {typ.lower()}" in sig["schema"]
            block = sig["schema"].split(f"MSG: rtcosim/{typ}\n", 1)[1].split("=" * 80, 1)[0]
            for f in fields:
                assert any(line.split()[1] == f for line in block.splitlines() if line and not line.startswith("#")), \
                    (typ, f, block)
        # String signals are published too, as in a recording: fixed 256-byte text fields
        assert "uint8[256] string_in" in sig["schema"] and "uint8[256] string_out" in sig["schema"]
        ev = c.channels["/rtcosim/events"]
        assert ev["encoding"] == "json" and json.loads(ev["schema"])["title"] == "rtcosim.Event"
    finally:
        c.close()


def test_streams_messages_that_decode_with_the_schema_and_match_the_rtdb(live, fox):
    name, db = live
    c = Client(fox.url)
    try:
        sig = c.channels["/signals"]
        decode = _decoder(sig)
        c.subscribe("/signals", 7)
        msgs = c.messages(7, 60)
    finally:
        c.close()
    cap = len(db.history)
    rows, _, _ = db.history_since(max(0, int(db.header["history_head"]) - cap))
    ticks, f64, i64 = db.split_row(rows)
    by_tick = {int(t): k for k, t in enumerate(ticks)}
    logs = [log for log, _ in msgs]
    assert logs == sorted(logs)
    steps = {b - a for a, b in zip(logs, logs[1:])}
    assert steps == {10_000_000}, steps  # every tick, h = 0.01 s apart in log time (ns)
    checked = 0
    u_before = None
    for log, payload in msgs:
        tick = log // 10_000_000
        m = decode(payload)
        assert m.cnt.count == tick  # Counter counts its steps
        # each tick's row holds the outputs of its step and the inputs passed on for the next one: g.u is
        # this tick's ramp, g.y = k*u of the u its step ran with (the one of the tick before)
        assert m.g.u == m.cnt.ramp
        if u_before is not None:
            assert m.g.y == pytest.approx(m.g.k * u_before)
        u_before = m.g.u
        k = by_tick.get(tick)
        if k is None:
            continue
        for s in db.catalog.published:
            if s.type == "String":  # text in 32 words of the row: the recording test compares the bytes
                continue
            comp, _, var = s.name.partition(".")
            field = var.lower()  # ROS 2 field names: these variables are snake_case already but for case
            got = _field(m, f"{comp}.{field}")
            want = float(f64[k, s.slot]) if s.store == 0 else int(i64[k, s.slot])
            if s.type == "Boolean":
                want = bool(want)
            assert got == want or (isinstance(want, float) and math.isnan(want) and math.isnan(got)), s.name
        checked += 1
    assert checked >= 30  # the ring (4,096 ticks) still holds the ticks just streamed


def test_client_publish_and_parameters_write_into_the_rtdb(live, fox_writes):
    name, db = live
    c = Client(fox_writes.url)
    try:
        c.subscribe("/rtcosim/events", 2)
        time.sleep(0.2)
        c.advertise()
        c.publish({"name": "i.u", "value": 0.5})
        assert _wait(lambda: db.read("i.u") == 0.5), db.read("i.u")
        # the write is logged, and served on /rtcosim/events like a recording's event, at its tick's log time
        log, payload = c.messages(2, 1)[0]
        event = json.loads(payload)
        assert (event["kind"], event["name"], event["value"]) == ("write", "i.u", 0.5)
        assert log == event["tick"] * 10_000_000 and event["time"] == pytest.approx(event["tick"] * H)
        c.publish({"values": {"ft.Boolean_in": True, "ft.Integer_in": 7}})
        assert _wait(lambda: db.read("ft.Boolean_in") is True and db.read("ft.Integer_in") == 7)
        assert _wait(lambda: db.read("ft.Boolean_out") is True and db.read("ft.Integer_out") == 7)  # the FMU got it
        x0 = db.read("i.x")
        time.sleep(0.3)
        assert db.read("i.x") > x0  # the integrator integrates u = 0.5 (x += u*h)
        ev = [e for e in db.events() if e.kind == "write" and e.name == "i.u"]
        assert ev and ev[-1].value == 0.5
        # parameters: the writable signals, by name, with their values
        c.send({"op": "getParameters", "parameterNames": [], "id": "all"})
        got = {p["name"]: p["value"] for p in c.wait_op("parameterValues", pred=lambda m: m.get("id") == "all")
               ["parameters"]}
        assert got["i.u"] == 0.5 and got["g.k"] == 2.0 and got["ft.Integer_in"] == 7
        assert "g.y" not in got and "g.u" not in got and "cnt.count" not in got  # outputs, driven inputs: not writable
        c.send({"op": "setParameters", "parameters": [{"name": "g.k", "value": 3}], "id": "k"})
        back = c.wait_op("parameterValues", pred=lambda m: m.get("id") == "k")["parameters"]
        assert back == [{"name": "g.k", "type": "float64", "value": 3.0}] or back[0]["value"] == 3
        assert _wait(lambda: db.read("g.k") == 3.0)

        def gain_uses_new_k():  # y of a tick = k * the u its step ran with (the ramp of the tick before)
            snap = db.snapshot()
            return snap["g.y"] == pytest.approx(3.0 * (snap["cnt.ramp"] - H))

        assert _wait(gain_uses_new_k)
    finally:
        c.close()


@pytest.mark.parametrize("message, words", [
    ({"name": "nosuch.signal", "value": 1.0}, ["no signal 'nosuch.signal'"]),
    ({"name": "i.u", "value": "fast"}, ["i.u", "'fast' is not a number"]),
    ({"name": "i.u", "value": [1, 2]}, ["i.u", "not a"]),
    ({"name": "ft.Integer_in", "value": 1.5}, ["ft.Integer_in", "not an integer"]),
    ({"name": "ft.Boolean_in", "value": "maybe"}, ["ft.Boolean_in", "not a Boolean"]),
    ({"name": "g.y", "value": 1.0}, ["cannot set 'g.y'", "output"]),
    ({"name": "g.u", "value": 1.0}, ["cannot set 'g.u'", "driven by 'cnt.ramp'"]),
    ({"name": "ft.String_in", "value": "x" * 300}, ["ft.String_in", "at most"]),  # text fits 255 bytes
    ({"values": {"i.u": 9.0, "nosuch": 1}}, ["nothing written", "no signal 'nosuch'"]),
    ({"value": 1.0}, ["is not a write", '"name"']),
    (b"\xff not json", ["not JSON"]),
])
def test_bad_writes_get_a_clear_status_and_change_nothing(live, fox_writes, message, words):
    name, db = live
    before = db.snapshot()
    c = Client(fox_writes.url)
    try:
        c.advertise()
        c.publish(message)
        statuses = c.statuses(10, until=lambda text: all(w in text for w in words))
        errors = [s["message"] for s in statuses if s["level"] == 2]
        assert any(all(w in e for w in words) for e in errors), errors
        assert all("\n" not in e and "Traceback" not in e for e in errors)
    finally:
        c.close()
    time.sleep(0.1)
    after = db.snapshot()
    for s in ("i.u", "ft.Integer_in", "ft.Boolean_in"):
        assert after[s] == before[s], s  # nothing of a refused message is written (also not i.u = 9)
    assert fox_writes.proc.poll() is None and db.state == "running"  # neither the server nor the run ends


def test_bad_parameter_set_is_refused_with_a_status(live, fox_writes):
    name, db = live
    c = Client(fox_writes.url)
    try:
        y = db.read("g.y")
        c.send({"op": "setParameters", "parameters": [{"name": "g.y", "value": 5.0}], "id": "y"})
        c.wait_op("parameterValues", pred=lambda m: m.get("id") == "y")
        errors = [s["message"] for s in c.statuses(10, until=lambda t: "g.y" in t) if s["level"] == 2]
        assert any("cannot set 'g.y'" in e for e in errors), errors
        assert db.read("g.y") != 5.0 or y == 5.0
    finally:
        c.close()


def test_writes_are_refused_unless_allowed(live, fox):
    name, db = live
    c = Client(fox.url)
    try:
        u = db.read("ft.Real_in")
        c.advertise()
        c.publish({"name": "ft.Real_in", "value": u + 1.0})
        c.send({"op": "setParameters", "parameters": [{"name": "ft.Real_in", "value": u + 2.0}], "id": "p"})
        c.wait_op("parameterValues", pred=lambda m: m.get("id") == "p")
        errors = [s["message"] for s in c.statuses(5) if s["level"] == 2]
        assert errors and all("--allow-writes" in e for e in errors), errors
        time.sleep(0.2)
        assert db.read("ft.Real_in") == u
        assert not [e for e in db.events() if e.name == "ft.Real_in"]
    finally:
        c.close()


def test_live_messages_are_the_recorded_messages(tmp_path, test_fmus):
    """``rtcosim run --record F --foxglove``: the schema and, tick by tick, the message bytes
    served live are those the recording holds."""
    from mcap.reader import make_reader

    ssd = _system_file(tmp_path, test_fmus, name="foxrec", stop=6.0)
    rec = tmp_path / "run.mcap"
    name = run_name("foxrec")
    proc = subprocess.Popen([sys.executable, "-m", "io_clients.cli", "run", str(ssd), "--name", name, "--realtime",
                             "--record", str(rec), "--foxglove", "--foxglove-port", "0"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        url = _read_url(proc, _lines_of(proc.stdout), [])
        c = Client(url)
        try:
            c.subscribe("/signals", 3)
            live_msgs = c.messages(3, 50)
            schema = c.channels["/signals"]["schema"]
        finally:
            c.close()
        proc.wait(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, proc.stderr.read()
    with open(rec, "rb") as fh:
        reader = make_reader(fh)
        recorded = {}
        for sch, ch, msg in reader.iter_messages(topics=["/signals"]):
            recorded[msg.log_time] = msg.data
            rec_schema = sch.data.decode()
    assert schema == rec_schema
    for log, payload in live_msgs:
        assert payload == recorded[log], log


def test_cli_errors_are_one_line(live, fox):
    def run(*args):
        p = subprocess.run([sys.executable, "-m", "io_clients.cli", "foxglove", *args], capture_output=True, text=True,
                           timeout=60)
        return p.returncode, p.stderr.strip()

    port = fox.url.rsplit(":", 1)[1]
    code, err = run(live[0], "--port", port)  # taken by the module's server
    assert code != 0 and err.startswith("error: cannot serve on 127.0.0.1:" + port) and "\n" not in err, err
    code, err = run(f"nosuch-{time.monotonic_ns()}")
    assert code != 0 and err.startswith("error: ") and "\n" not in err and "Traceback" not in err, err
    code, err = run(live[0], "--port", "70000")
    assert code != 0 and "--port 70000" in err and "\n" not in err, err
    code, err = run(live[0], "--host", "256.1.1.1", "--port", "0")
    assert code != 0 and err.startswith("error: cannot serve on 256.1.1.1:0") and "\n" not in err, err
    code, err = run(live[0], "--signals", "nothing.matches.*", "--port", "0")
    assert code != 0 and "nothing.matches.*" in err and "\n" not in err, err


def test_run_foxglove_options_are_checked(tmp_path, test_fmus):
    ssd = _system_file(tmp_path, test_fmus, name="foxopt")
    for args, words in ((["--foxglove", "--no-rtdb", "--workers", "0"], "--foxglove needs the RTDB"),
                        (["--foxglove-allow-writes"], "--foxglove-allow-writes goes with --foxglove"),
                        (["--foxglove", "--foxglove-port", "-1"], "--foxglove-port -1")):
        p = subprocess.run([sys.executable, "-m", "io_clients.cli", "run", str(ssd), *args], capture_output=True,
                           text=True, timeout=120)
        err = p.stderr.strip().splitlines()
        assert p.returncode == 2 and err and err[-1].startswith("error: ") and words in err[-1], p.stderr


def test_every_kth_tick_and_a_stalled_client_holds_back_no_one(live):
    """``--every 2``: every other tick; a client that stops reading (its queue of ``--backlog``
    messages fills, then loses its oldest) neither stalls another client nor the run."""
    name, db = live
    f = Fox(name, "--every", "2", "--backlog", "16")
    try:
        stalled, reader = Client(f.url), Client(f.url)
        try:
            stalled.subscribe("/signals", 1)
            reader.subscribe("/signals", 1)
            tick0 = db.tick
            t0 = time.monotonic()
            msgs = reader.messages(1, 100, timeout=30)  # 200 ticks of 10 ms: 2 s of the run, stalled reads nothing
            took = time.monotonic() - t0
            ticks = [log // 10_000_000 for log, _ in msgs]
            assert all(t % 2 == 0 for t in ticks) and {b - a for a, b in zip(ticks, ticks[1:])} == {2}, ticks
            assert db.tick - tick0 >= 190 and took < 20  # the run went on in real time meanwhile
        finally:
            stalled.close()
            reader.close()
    finally:
        f.close()


def test_the_server_ends_with_the_run(tmp_path, test_fmus):
    ssd = _system_file(tmp_path, test_fmus, name="foxend", stop=3.0)
    proc, db, name = _start(ssd, "--realtime")
    db.close()
    f = Fox(name)
    try:
        c = Client(f.url)
        c.subscribe("/signals", 1)
        c.messages(1, 5)
        statuses = c.statuses(30, until=lambda text: "ended" in text)
        assert any(f"system '{name}' ended" in s["message"] for s in statuses), statuses
        f.proc.wait(timeout=30)
        c.close()
    finally:
        err = f.close()
        proc.wait(timeout=30)
    assert f.proc.returncode == 0, err
    last = [line for line in f.lines.queue if line][-1]
    assert last.startswith("rtcosim foxglove: ") and "ticks" in last and "0 lost" in last, last
