"""FMU workers on another machine: `rtcosim worker` hosts components over zenoh.

Real processes, real zenoh sessions over TCP, real FMUs; the second host is a Linux
network namespace joined by a veth pair this test creates (skipped where namespaces
cannot be made), and the loopback variant always runs.
"""
from __future__ import annotations

import os
import shutil
import signal
import socket
import subprocess
import sys
import time
import uuid
from pathlib import Path

import pytest

from tests.test_cli import CONNECTORS, component, read_csv, rtcosim, run_name, write_ssd

CONNECTORS.setdefault("Integrator3.fmu", CONNECTORS["Integrator.fmu"])  # same connectors, FMI 3


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _hosted(text: str, host: str) -> str:
    """A component line with the project's host annotation."""
    return text.replace("</ssd:Component>", '<ssd:Annotations><ssc:Annotation type="org.rtcosim"><rt:Component '
                        f'xmlns:rt="urn:rtcosim:ssp:1" host="{host}"/></ssc:Annotation></ssd:Annotations>'
                        "</ssd:Component>")


@pytest.fixture
def loop_system(tmp_path, test_fmus):
    """A multi-rate feedback loop: i1 (k=3, x0=1) -> g (k=2, gain -0.5) -> back into i1,
    g -> i2 (k=1) and i3 (FMI 3, k=1), plus a counter (Integer outputs)."""
    for name in ("Counter", "Integrator", "Integrator3", "Gain"):
        shutil.copy(test_fmus[name], tmp_path / f"{name}.fmu")

    def make(name, hosts=None, stop=0.6, h=0.01):
        hosts = hosts or {}
        spec = [("i1", "Integrator.fmu", 3, {"x0": 1.0}), ("g", "Gain.fmu", 2, {"k": -0.5}),
                ("i2", "Integrator.fmu", None, None), ("i3", "Integrator3.fmu", None, None),
                ("cnt", "Counter.fmu", None, {"slope": 2.0})]
        comps = []
        for n, src, rate, params in spec:
            text = component(n, src, rate=rate, params=params)
            comps.append(_hosted(text, hosts[n]) if n in hosts and not rate else text)
            if n in hosts and rate:  # one rt:Component with both attributes
                comps[-1] = text.replace(f'rate="{rate}"/>', f'rate="{rate}" host="{hosts[n]}"/>')
        return write_ssd(tmp_path, name, comps, [("i1", "x", "g", "u"), ("g", "y", "i1", "u"), ("g", "y", "i2", "u"),
                                                 ("g", "y", "i3", "u")], h=h, stop=stop)
    return make


class Worker:
    """`rtcosim worker` in a child process (optionally inside a network namespace)."""

    def __init__(self, listen: str, fmus: Path, *, netns: str | None = None, config: Path | None = None,
                 env: dict | None = None):
        cmd = [sys.executable, "-m", "io_clients.cli", "worker", "--listen", listen, "--fmus", str(fmus)]
        if config:
            cmd += ["--zenoh-config", str(config)]
        if netns:
            cmd = ["ip", "netns", "exec", netns] + cmd
        self.proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                     start_new_session=True, env={**os.environ, **(env or {})})
        line = self.proc.stdout.readline()
        assert "listening on" in line, (line, self.proc.stderr.read() if self.proc.poll() is not None else "")

    def wait_open(self, n: int) -> None:
        """Until the worker has instantiated n components (the run is about to step)."""
        opened = 0
        while opened < n:
            line = self.proc.stdout.readline()
            assert line, self.proc.stderr.read()
            opened += ": open component " in line

    def kill(self) -> None:
        if self.proc.poll() is None:
            os.killpg(self.proc.pid, signal.SIGKILL)
        self.proc.wait(timeout=10)

    def stop(self) -> str:
        if self.proc.poll() is None:
            os.killpg(self.proc.pid, signal.SIGTERM)
        try:
            _out, err = self.proc.communicate(timeout=10)
        except subprocess.TimeoutExpired:
            self.kill()
            err = ""
        return err


@pytest.fixture
def loopback_worker(tmp_path):
    workers = []

    def start(fmus=tmp_path):
        port = _free_port()
        w = Worker(f"tcp/127.0.0.1:{port}", fmus)
        w.host = f"tcp/127.0.0.1:{port}"
        workers.append(w)
        return w
    yield start
    for w in workers:
        w.stop()


def _ip(*args, check=True):
    return subprocess.run(["ip", *args], capture_output=True, text=True, check=check)


@pytest.fixture
def netns_host():
    """A second host: network namespace + veth pair, unique names, removed afterwards.
    Yields (namespace, its address); skips where namespaces cannot be made."""
    if shutil.which("ip") is None:
        pytest.skip("no `ip` command (iproute2)")
    tag = uuid.uuid4().hex[:6]
    ns, here, there = f"rtc{tag}", f"rtc{tag}a", f"rtc{tag}b"
    octet = int(tag[:2], 16) % 250 + 2
    net = f"10.{200 + int(tag[2], 16) % 50}.{octet}"
    made = _ip("netns", "add", ns, check=False)
    if made.returncode != 0:
        pytest.skip(f"network namespaces not allowed here ({made.stderr.strip()})")
    try:
        for cmd in (["link", "add", here, "type", "veth", "peer", "name", there],
                    ["link", "set", there, "netns", ns],
                    ["addr", "add", f"{net}.1/24", "dev", here], ["link", "set", here, "up"],
                    ["netns", "exec", ns, "ip", "addr", "add", f"{net}.2/24", "dev", there],
                    ["netns", "exec", ns, "ip", "link", "set", there, "up"],
                    ["netns", "exec", ns, "ip", "link", "set", "lo", "up"]):
            res = _ip(*cmd, check=False)
            if res.returncode != 0:
                pytest.skip(f"cannot set up the veth pair (ip {' '.join(cmd)}: {res.stderr.strip()})")
        yield ns, f"{net}.2", there
    finally:
        _ip("link", "del", here, check=False)
        _ip("netns", "del", ns, check=False)


def _errors(stderr: str) -> list[str]:
    """The error lines (the run also says on stderr that it is attachable)."""
    return [line for line in stderr.splitlines() if line.startswith("error:")]


def _run_remote(ssd, out, *extra):
    return rtcosim("run", ssd, "--out", out, "--watchdog", "4", *extra)


def test_remote_components_over_loopback_give_bit_identical_results(loop_system, loopback_worker, tmp_path):
    ref = tmp_path / "local.csv"
    proc = rtcosim("run", loop_system("local"), "--out", ref)
    assert proc.returncode == 0, proc.stderr
    rows = read_csv(ref)
    assert len(rows) == 61
    # the loop decays: x' = -0.5 x, sampled (i1 every 3 ticks, g every 2), so i1.x falls from 1 towards 0
    assert float(rows[0]["i1.x"]) == 1.0 and 0.5 < float(rows[-1]["i1.x"]) < 0.9
    w = loopback_worker()
    # g and i1 (the loop, two rates) on the worker by the SSP annotation, i3 (FMI 3) by --remote
    out = tmp_path / "remote.csv"
    proc = _run_remote(loop_system("remote", {"g": w.host, "i1": w.host}), out, "--remote", f"i3={w.host}")
    assert proc.returncode == 0, proc.stderr
    assert out.read_bytes() == ref.read_bytes()
    # also with two local workers beside the remote one
    out2 = tmp_path / "remote2.csv"
    proc = _run_remote(loop_system("remote2"), out2, "--workers", "2", "--remote", f"g={w.host}",
                       "--remote", f"i2={w.host}")
    assert proc.returncode == 0, proc.stderr
    assert out2.read_bytes() == ref.read_bytes()


def test_a_worker_refuses_an_fmu_whose_hash_differs(loop_system, loopback_worker, tmp_path, test_fmus):
    other = tmp_path / "other"
    other.mkdir()
    shutil.copy(test_fmus["Integrator"], other / "Gain.fmu")  # same name, other bytes
    w = loopback_worker(other)
    out = tmp_path / "r.csv"
    proc = _run_remote(loop_system("hash"), out, "--remote", f"g={w.host}")
    assert proc.returncode != 0
    err = _errors(proc.stderr)
    assert len(err) == 1, proc.stderr
    assert "refused" in err[0] and "Gain.fmu" in err[0] and "sha256" in err[0] and w.host in err[0]
    missing = _run_remote(loop_system("hash2"), out, "--remote", f"i1={w.host}")  # no Integrator.fmu there
    assert missing.returncode != 0 and "no FMU 'Integrator.fmu'" in missing.stderr


def test_bad_remote_options_are_one_line_errors(loop_system, tmp_path, test_fmus):
    ssd = loop_system("bad")
    for args, words in ((["--remote", "nosuch=127.0.0.1"], "no component 'nosuch'"),
                        (["--remote", "g"], "give COMP=HOST"),
                        (["--remote", "g=127.0.0.1", "--workers", "0"], "need worker processes")):
        proc = rtcosim("run", ssd, *args)
        assert proc.returncode != 0
        assert len(_errors(proc.stderr)) == 1 and words in proc.stderr, (args, proc.stderr)
    (tmp_path / "bad.json5").write_text("{ listen: ")
    for args, words in ((["--fmus", str(tmp_path / "nosuch")], "no such folder"),
                        (["--zenoh-config", str(tmp_path / "bad.json5")], "not a usable zenoh configuration")):
        proc = rtcosim("worker", "--listen", f"tcp/127.0.0.1:{_free_port()}", *args)
        assert proc.returncode != 0 and len(_errors(proc.stderr)) == 1 and words in proc.stderr, proc.stderr
    shutil.copy(test_fmus["Feedthrough"], tmp_path / "Feedthrough.fmu")
    strings = write_ssd(tmp_path, "strs", [component("a", "Feedthrough.fmu")], [])
    proc = rtcosim("run", strings, "--remote", "a=127.0.0.1")
    assert proc.returncode != 0 and len(_errors(proc.stderr)) == 1 and "String" in proc.stderr, proc.stderr
    port = _free_port()  # nobody listens there
    proc = rtcosim("run", ssd, "--remote", f"g=tcp/127.0.0.1:{port}")
    assert proc.returncode != 0 and "not reached" in proc.stderr and f"127.0.0.1:{port}" in proc.stderr


def _assert_clean_loss(proc, out, host, comps):
    assert proc.returncode != 0
    err = _errors(proc.stderr)
    assert len(err) == 1 and "Traceback" not in proc.stderr, proc.stderr
    assert host in err[0] and "lost" in err[0] and all(c in err[0] for c in comps), err[0]
    rows = read_csv(out)
    assert rows, "the CSV lost its rows"
    ticks = [round(float(r["time"]) / 0.01) for r in rows]
    assert ticks == list(range(len(ticks)))  # every tick up to the last complete one, no gap
    assert 0 < len(ticks) < 2001


def _start_realtime(ssd, out, *extra):
    return subprocess.Popen([sys.executable, "-m", "io_clients.cli", "run", str(ssd), "--out", str(out), "--realtime",
                             "--watchdog", "4", "--name", run_name(), *extra],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def test_killing_the_remote_worker_stops_the_run_cleanly(loop_system, loopback_worker, tmp_path):
    w = loopback_worker()
    out, rec = tmp_path / "k.csv", tmp_path / "k.mcap"
    run = _start_realtime(loop_system("kill", stop=20.0), out, "--remote", f"g={w.host}", "--remote", f"i1={w.host}",
                          "--record", rec)
    w.wait_open(2)
    time.sleep(1.0)
    assert run.poll() is None, run.communicate()
    w.kill()
    _o, err = run.communicate(timeout=30)
    run.stderr = err
    run.returncode = run.returncode
    _assert_clean_loss(run, out, w.host, ["g", "i1"])
    info = rtcosim("rec", "info", rec)  # the recording is whole too, up to the same tick
    assert info.returncode == 0, info.stderr
    n = len(read_csv(out))
    assert f"{n} ticks, t=0..{(n - 1) / 100:g} s" in info.stdout and "ended: failed" in info.stdout, info.stdout


def test_a_remote_worker_in_a_network_namespace(loop_system, netns_host, tmp_path):
    ns, addr, dev = netns_host
    ref = tmp_path / "local.csv"
    assert rtcosim("run", loop_system("nlocal"), "--out", ref).returncode == 0
    host = f"tcp/{addr}:7447"
    w = Worker(host, tmp_path, netns=ns)
    try:
        out = tmp_path / "ns.csv"
        proc = _run_remote(loop_system("ns"), out, "--remote", f"g={host}", "--remote", f"i3={addr}")
        assert proc.returncode == 0, proc.stderr
        assert out.read_bytes() == ref.read_bytes()
        w.wait_open(2)  # that run's two
        # the network cut: the link goes down in the namespace while a real-time run is on
        out = tmp_path / "cut.csv"
        run = _start_realtime(loop_system("cut", stop=20.0), out, "--remote", f"g={host}", "--remote",
                              f"i1={host}")
        w.wait_open(2)
        time.sleep(1.0)
        assert run.poll() is None, run.communicate()
        _ip("netns", "exec", ns, "ip", "link", "set", dev, "down")
        t0 = time.monotonic()
        _o, err = run.communicate(timeout=60)
        took = time.monotonic() - t0
        run.stderr = err
        assert took < 4 + 2, (took, err)  # within the watchdog (plus the run's own clean-up)
        _assert_clean_loss(run, out, host, ["g", "i1"])
    finally:
        w.kill()


def test_info_shows_the_annotated_host(loop_system):
    proc = rtcosim("info", loop_system("info", {"g": "tcp/10.0.0.2:7447"}))
    assert proc.returncode == 0, proc.stderr
    line = [x for x in proc.stdout.splitlines() if x.strip().startswith("g ")]
    assert len(line) == 1 and line[0].endswith("on tcp/10.0.0.2:7447"), proc.stdout


def test_an_empty_host_annotation_is_reported_with_its_line(loop_system, tmp_path):
    ssd = loop_system("emptyhost", {"i2": " "})
    proc = rtcosim("validate", ssd)
    assert proc.returncode == 2
    line = [x for x in proc.stderr.splitlines() if "rt:Component@host" in x]
    assert len(line) == 1 and "emptyhost.ssd:" in line[0] and "is empty" in line[0], proc.stderr


def _certificates(folder: Path) -> bool:
    """A test CA and a server and client certificate for 127.0.0.1 (openssl)."""
    if shutil.which("openssl") is None:
        return False
    run = lambda *a: subprocess.run(["openssl", *a], cwd=folder, capture_output=True, check=True)
    run("req", "-x509", "-newkey", "rsa:2048", "-nodes", "-keyout", "ca.key", "-out", "ca.pem", "-days", "2",
        "-subj", "/CN=rtcosim test CA")
    for who in ("server", "client"):
        run("req", "-newkey", "rsa:2048", "-nodes", "-keyout", f"{who}.key", "-out", f"{who}.csr", "-subj",
            "/CN=localhost")
        (folder / f"{who}.ext").write_text("subjectAltName=DNS:localhost,IP:127.0.0.1\n")
        run("x509", "-req", "-in", f"{who}.csr", "-CA", "ca.pem", "-CAkey", "ca.key", "-CAcreateserial", "-out",
            f"{who}.pem", "-days", "2", "-extfile", f"{who}.ext")
    return True


def _tls_config(folder: Path, name: str, tls: dict) -> Path:
    import json

    body = {"mode": "peer", "scouting": {"multicast": {"enabled": False}, "gossip": {"enabled": False}},
            "transport": {"link": {"tls": {k: (str(folder / v) if isinstance(v, str) else v) for k, v in tls.items()}}}}
    path = folder / f"{name}.json5"
    path.write_text(json.dumps(body))
    return path


def test_a_remote_worker_over_mutual_tls(loop_system, tmp_path):
    certs = tmp_path / "certs"
    certs.mkdir()
    if not _certificates(certs):
        pytest.skip("no openssl to make test certificates")
    server = _tls_config(certs, "server", {"root_ca_certificate": "ca.pem", "listen_private_key": "server.key",
                                           "listen_certificate": "server.pem", "enable_mtls": True})
    client = _tls_config(certs, "client", {"root_ca_certificate": "ca.pem", "enable_mtls": True,
                                           "connect_private_key": "client.key", "connect_certificate": "client.pem"})
    anonymous = _tls_config(certs, "anonymous", {"root_ca_certificate": "ca.pem"})
    host = f"tls/127.0.0.1:{_free_port()}"
    ref = tmp_path / "local.csv"
    assert rtcosim("run", loop_system("tlocal"), "--out", ref).returncode == 0
    w = Worker(host, tmp_path, config=server)
    try:
        out = tmp_path / "tls.csv"
        proc = _run_remote(loop_system("tls"), out, "--remote", f"g={host}", "--remote-zenoh-config", client)
        assert proc.returncode == 0, proc.stderr
        assert out.read_bytes() == ref.read_bytes()
        # without a client certificate, or in the clear, the worker is not reached
        for extra in (["--remote", f"g={host}", "--remote-zenoh-config", anonymous],
                      ["--remote", f"g={host.replace('tls/', 'tcp/')}"]):
            proc = _run_remote(loop_system("tlsno"), tmp_path / "no.csv", *extra)
            assert proc.returncode != 0 and "not reached" in proc.stderr, proc.stderr
    finally:
        w.kill()


@pytest.mark.parametrize("faulty", ["Faulty", "Faulty3"])
def test_a_remote_fmu_ending_or_failing_behaves_as_a_local_one(tmp_path, test_fmus, loopback_worker, faulty):
    for name in ("Counter", faulty):
        shutil.copy(test_fmus[name], tmp_path / f"{name}.fmu")
    ssd = write_ssd(tmp_path, f"term{faulty}", [component("c", "Counter.fmu"),
                                                component("f", f"{faulty}.fmu", params={"fail_at": 0.3})], [],
                    h=0.1, stop=1.0)
    w = loopback_worker()
    ref, out = tmp_path / "local.csv", tmp_path / "remote.csv"
    local = rtcosim("run", ssd, "--param", "f.mode=4", "--out", ref)
    remote = _run_remote(ssd, out, "--param", "f.mode=4", "--remote", f"f={w.host}")
    assert local.returncode == 0 and remote.returncode == 0, remote.stderr
    assert "asked to end the simulation" in remote.stdout
    assert out.read_bytes() == ref.read_bytes()
    failing = _run_remote(ssd, out, "--param", "f.mode=1", "--remote", f"f={w.host}")  # the step returns Error
    err = _errors(failing.stderr)
    assert failing.returncode != 0 and len(err) == 1, failing.stderr
    assert "component 'f'" in err[0] and w.host in err[0] and "Error" in err[0], err[0]


def test_host_spellings_and_the_placement_of_remote_components():
    from types import SimpleNamespace

    from orchestrator.engine.remote import locator, place_remote

    assert locator("10.0.0.2") == "tcp/10.0.0.2:7447"
    assert locator("10.0.0.2:9000") == "tcp/10.0.0.2:9000"
    assert locator("bench-pc") == "tcp/bench-pc:7447"
    assert locator("tls/10.0.0.2:7447") == "tls/10.0.0.2:7447"
    assert locator("fe80::1") == "tcp/[fe80::1]:7447" and locator("[fe80::1]:9") == "tcp/[fe80::1]:9"
    plan = SimpleNamespace(components=[SimpleNamespace(name=n) for n in "abcde"])
    # balanced onto local workers 0, 1, 2; b and d go to host x, e to host y: a stays in 0, c in 1,
    # worker 2 (it had only b and d) is gone, then one proxy worker per remote component, in order
    workers, proxies = place_remote(plan, [0, 2, 1, 2, 0], {"b": "tcp/x:1", "d": "tcp/x:1", "e": "tcp/y:1"})
    assert workers == [0, 2, 1, 3, 4] and proxies == {2: "tcp/x:1", 3: "tcp/x:1", 4: "tcp/y:1"}
    assert place_remote(plan, [0, 0, 0, 0, 0], {}) == ([0, 0, 0, 0, 0], {})


LISTEN_CHECK = """
import json, os, sys, time
import zenoh
from io_clients.bridges.zenohbridge import own_sockets, _listening
from orchestrator.engine.remote import session_config
before = own_sockets()
s = zenoh.open(session_config(connect=[sys.argv[1]]))  # what RemoteLink opens
time.sleep(0.5)
print(json.dumps(_listening(own_sockets() - before)), flush=True)
w = zenoh.open(session_config(listen=[sys.argv[2]]))  # and the worker, for contrast
time.sleep(0.5)
print(json.dumps(_listening(own_sockets() - before)), flush=True)
os._exit(0)
"""


def test_the_coordinator_side_listens_on_no_socket():
    """rtcosim's default for the links to remote workers: connect only, never listen."""
    worker = f"tcp/127.0.0.1:{_free_port()}"
    proc = subprocess.run([sys.executable, "-c", LISTEN_CHECK, f"tcp/127.0.0.1:{_free_port()}", worker],
                          capture_output=True, text=True, timeout=60, check=False)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.split() == ["[]", f'["{worker}"]'], proc.stdout


@pytest.mark.parametrize("faulty", ["Faulty", "Faulty3"])
def test_a_remote_fmu_whose_step_hangs_is_named_by_host_and_component(tmp_path, test_fmus, loopback_worker, faulty):
    """Faulty mode 7: the step at t >= 0.3 never returns on the worker. The run stops within
    the watchdog (2 s) with one message naming the host and the component and saying its
    step did not return (not "no reply"), the CSV and the recording whole up to tick 2."""
    for name in ("Counter", faulty):
        shutil.copy(test_fmus[name], tmp_path / f"{name}.fmu")
    ssd = write_ssd(tmp_path, f"hang{faulty}", [component("c", "Counter.fmu"),
                                                component("f", f"{faulty}.fmu", params={"fail_at": 0.3})], [],
                    h=0.1, stop=5.0)
    w = loopback_worker()
    out, rec = tmp_path / "h.csv", tmp_path / "h.mcap"
    t0 = time.monotonic()
    proc = rtcosim("run", ssd, "--out", out, "--record", rec, "--watchdog", "2", "--param", "f.mode=7",
                   "--remote", f"f={w.host}")
    took = time.monotonic() - t0
    w.kill()  # its main thread is inside the FMU for good: SIGTERM cannot end it
    assert proc.returncode != 0
    err = _errors(proc.stderr)
    assert len(err) == 1 and "Traceback" not in proc.stderr, proc.stderr
    assert w.host in err[0] and "component 'f'" in err[0] and "did not return from its step" in err[0], err[0]
    assert "no reply" not in err[0] and "t=0.3" in err[0], err[0]
    rows = read_csv(out)
    assert [round(float(r["time"]) / 0.1) for r in rows] == [0, 1, 2, 3]  # the steps from t=0, 0.1, 0.2 committed
    info = rtcosim("rec", "info", rec)
    assert info.returncode == 0 and "4 ticks, t=0..0.3 s" in info.stdout and "ended: failed" in info.stdout, info.stdout
    assert took < 15, took  # start-up, the proxy's half-watchdog wait and its probe; never the 5 s of the run


def test_a_binary_step_off_the_agreed_layout_is_refused(tmp_path, test_fmus, loopback_worker):
    """The worker checks every binary step against the layout agreed for that component:
    a short or long request, or one for a component without a layout, is answered with a
    failure and never stepped; a step in the layout gives the FMU's output (Gain: y = k u)."""
    import struct

    from orchestrator.engine.remote import (
        _DONE,
        _FAILED,
        _OK,
        _STEP,
        RemoteLink,
        RemoteWorkerError,
        fmu_sha256,
    )

    shutil.copy(test_fmus["Gain"], tmp_path / "Gain.fmu")
    w = loopback_worker()
    link = RemoteLink(w.host, ["g"], timeout=5.0)
    try:
        fmu = str(tmp_path / "Gain.fmu")
        link.call({"op": "open", "id": "0", "name": "g", "fmu": "Gain.fmu", "sha256": fmu_sha256(fmu), "guid": ""},
                  init=True)
        link.call({"op": "init", "id": "0", "start": 0.0, "stop": None, "tolerance": None,
                   "values": [["k", -0.5]]}, init=True)
        link.call({"op": "exit_init", "id": "0"}, init=True)

        def step(payload_values: bytes, t=0.0, ident=0):
            seq = link.next_seq()
            data = link.exchange(_STEP.pack(83, seq, ident, t, 0.01) + payload_values, seq)
            return _DONE.unpack_from(data), data[_DONE.size:]
        (_k, status, _s, _l), text = step(struct.pack("<d", 2.0))
        assert status == _FAILED and b"no agreed layout" in text
        with pytest.raises(RemoteWorkerError, match="wire type 99"):
            link.call({"op": "layout", "id": "0", "sets": [[99, [1]]], "gets": []})
        assert link.call({"op": "layout", "id": "0", "sets": [[0, [1]]], "gets": [[0, [3]]]})["in"] == 8
        for wrong in (b"", struct.pack("<dd", 2.0, 3.0), b"\0" * 7):
            (_k, status, _s, _l), text = step(wrong)
            assert status == _FAILED and f"the agreed layout has {_STEP.size + 8}".encode() in text, text
        (_k, status, _s, last), out = step(struct.pack("<d", 2.0))
        assert status == _OK and last == 0.01 and struct.unpack("<d", out) == (-1.0,)
        link.call({"op": "close", "id": "0"}, init=True)
    finally:
        link.close()


def test_a_remote_fmu_hanging_in_initialization_is_named_by_host_and_component(tmp_path, test_fmus):
    """FAULTY_LIFECYCLE on the worker: fmi2ExitInitializationMode never returns there. The
    proxy answers within half the watchdog, before the supervisor's own watch of that call,
    and names the host, the component and the call."""
    for name in ("Counter", "Faulty"):
        shutil.copy(test_fmus[name], tmp_path / f"{name}.fmu")
    ssd = write_ssd(tmp_path, "hanginit", [component("c", "Counter.fmu"), component("f", "Faulty.fmu")], [],
                    h=0.1, stop=1.0)
    host = f"tcp/127.0.0.1:{_free_port()}"
    w = Worker(host, tmp_path, env={"FAULTY_LIFECYCLE": "ExitInitializationMode:hang"})
    try:
        proc = rtcosim("run", ssd, "--out", tmp_path / "o.csv", "--watchdog", "2", "--remote", f"f={host}")
    finally:
        w.kill()
    err = _errors(proc.stderr)
    assert proc.returncode != 0 and len(err) == 1 and "Traceback" not in proc.stderr, proc.stderr
    assert host in err[0] and "component 'f'" in err[0] and "exit from initialization" in err[0], err[0]
