"""FMUs on another machine: a remote worker hosts components, the coordinator's side
drives them over zenoh under the same stepping contract.

Roles:

  remote worker (``serve_worker``, ``rtcosim worker --listen EP``): a zenoh peer that
      listens on EP and answers one queryable, ``rtcosim/worker/rpc``. It instantiates the
      components asked of it from its own copies of the FMUs (``fmus_dir``), refusing an
      FMU whose sha256 differs from the coordinator's, and steps them when asked. All FMI
      calls happen in its main thread, in the order the requests arrive.
  proxy (``RemoteSlave``, on the coordinator's machine): stands in for the FMU in a local
      worker process of its own (one per remote host, see workers.py). It offers the Slave
      interface for initialization and, for the compiled tick loop, FMI-shaped C callbacks
      (ctypes): the set calls collect the inputs, doStep sends them with the step in one
      request and gets back the outputs the get calls then hand over. So commits,
      transfers, overrides, the hand-off between workers and the watchdog are exactly
      those of a local worker, and the results are bit-identical (JSON floats round-trip
      exactly: Python writes the shortest repr that reads back to the same double).

Placement: the SSP annotation ``<rt:Component host="tcp/10.0.0.2:7447"/>`` or
``RunOptions.remote`` ((component, host) pairs, ``--remote comp=host``; it wins over the
annotation). A host is a zenoh locator; ``10.0.0.2`` and ``10.0.0.2:7447`` mean
``tcp/10.0.0.2:7447``.

Loss: a request without a reply within ``timeout`` (half the watchdog, so the proxy
answers before the supervisor's watchdog fires), or with no worker answering at all (it
was killed: zenoh says so at once), marks the link lost; the step fails and the run
stops with one message naming the host and its components.

Zenoh defaults (as the bridges'): peer mode, multicast and gossip scouting off, no shared
memory; the worker listens on the endpoint given, the coordinator listens nowhere and
connects to each host. A zenoh json5 file (``zenoh_config``) replaces the defaults
whole: TLS, mTLS, access control are zenoh's own configuration.
"""
from __future__ import annotations

import ctypes
import hashlib
import json
import os
import queue
import signal
import sys
import threading
import time
import uuid
from ctypes import POINTER, c_bool, c_double, c_int, c_int32, c_size_t, c_uint32, c_void_p

from orchestrator.errors import ConfigError, SimulationError
from orchestrator.fmi.description import STORE_STR, WIRE_BOOL2, WIRE_F64, WIRE_I32, WIRE_STR

__all__ = ["DEFAULT_PORT", "KEY", "RemoteFactory", "RemoteLink", "RemoteSlave", "RemoteWorkerError", "fmu_sha256",
           "locator", "place_remote", "remote_hosts", "serve_worker", "session_config"]

KEY = "rtcosim/worker/rpc"
DEFAULT_PORT = 7447
CONNECT_TIMEOUT_S = 5.0  # reaching the worker, and each request during initialization
_sha_cache: dict[tuple[str, int, int], str] = {}
_ABANDONED: list = []  # sessions to lost workers, never closed (see RemoteLink.close)


class RemoteWorkerError(SimulationError):
    """A remote worker refused a request or was lost."""


def locator(host: str) -> str:
    """The zenoh locator of ``host``: 'tcp/H:P' as given; 'H' or 'H:P' -> 'tcp/H:P'."""
    host = host.strip()
    if "/" in host:
        return host
    if host.startswith("[") and "]:" in host or (host.count(":") == 1):
        return f"tcp/{host}"
    if host.count(":") > 1:  # a bare IPv6 address
        return f"tcp/[{host}]:{DEFAULT_PORT}"
    return f"tcp/{host}:{DEFAULT_PORT}"


def session_config(*, listen=(), connect=(), config_file: str | None = None):
    """A zenoh Config: ``config_file`` (zenoh's json5: TLS, mTLS, access control) with its
    endpoints replaced by ``listen``/``connect`` where given, else rtcosim's defaults."""
    import zenoh

    if config_file:
        try:
            c = zenoh.Config.from_file(config_file)
            if listen:
                c.insert_json5("listen/endpoints", json.dumps(list(listen)))
            if connect:
                c.insert_json5("connect/endpoints", json.dumps(list(connect)))
            return c
        except Exception as exc:  # noqa: BLE001 - zenoh's ZError, or a parse error of its own
            raise ConfigError(f"{config_file}: not a usable zenoh configuration ({_short(exc)}); see zenoh's "
                              "DEFAULT_CONFIG.json5 for the format") from None
    c = zenoh.Config()
    c.insert_json5("mode", '"peer"')
    c.insert_json5("listen/endpoints", json.dumps(list(listen)))
    c.insert_json5("connect/endpoints", json.dumps(list(connect)))
    c.insert_json5("scouting/multicast/enabled", "false")
    c.insert_json5("scouting/gossip/enabled", "false")
    c.insert_json5("transport/shared_memory/enabled", "false")
    return c


def _short(exc) -> str:
    """zenoh's message without its Rust source locations (' at /path/file.rs:12.')."""
    import re

    return " ".join(re.sub(r"\s+at /\S+\.rs:\d+\.?", "", str(exc)).split())


def fmu_sha256(path: str) -> str:
    st = os.stat(path)
    key = (os.path.realpath(path), st.st_size, st.st_mtime_ns)
    if key not in _sha_cache:
        h = hashlib.sha256()
        with open(path, "rb") as fh:
            for block in iter(lambda: fh.read(1 << 20), b""):
                h.update(block)
        _sha_cache[key] = h.hexdigest()
    return _sha_cache[key]


def remote_hosts(plan, remote=()) -> dict[str, str]:
    """Component name -> locator of the host that steps it: the SSP annotation's host,
    overridden by ``remote`` ((name, host) pairs). Checks every name and that no remote
    component exchanges Strings (they stay in the coordinating worker); reports all."""
    names = {c.name for c in plan.components}
    out = {c.name: locator(c.host) for c in plan.components if getattr(c, "host", None)}
    problems = []
    for name, host in remote:
        if name not in names:
            problems.append(f"--remote {name}={host}: no component '{name}' (components: {', '.join(sorted(names))})")
        elif not host.strip():
            problems.append(f"--remote {name}=: give a host, e.g. {name}=10.0.0.2 or {name}=tcp/10.0.0.2:7447")
        else:
            out[name] = locator(host)
    for c in plan.components:
        if c.name in out and any(v.wire == WIRE_STR or s.store == STORE_STR for v, s in (*c.inputs, *c.outputs)):
            problems.append(f"component '{c.name}' exchanges String values, which do not travel to a remote worker; "
                            "run it on this machine")
    if problems:
        raise ConfigError(f"{plan.system.file}: " + "; ".join(problems))
    return out


def place_remote(plan, workers: list[int], hosts: dict[str, str]) -> tuple[list[int], dict[int, str]]:
    """Worker index of every component once the remote ones are taken out: the local
    workers keep their order without gaps (worker 0 coordinates, even with no FMU of its
    own), then one proxy worker per remote host, in the order hosts first appear.
    Returns (workers, {proxy worker index: host})."""
    if not hosts:
        return workers, {}
    names = [c.name for c in plan.components]
    local = sorted({w for n, w in zip(names, workers) if n not in hosts} | {0})
    renumber = {w: i for i, w in enumerate(local)}
    order = list(dict.fromkeys(hosts[n] for n in names if n in hosts))
    proxy_of = {h: len(local) + j for j, h in enumerate(order)}
    out = [proxy_of[hosts[n]] if n in hosts else renumber[w] for n, w in zip(names, workers)]
    return out, {w: h for h, w in proxy_of.items()}


# ---------------------------------------------------------------------------------- coordinator side
class RemoteLink:
    """One zenoh session to one remote worker (a proxy worker process owns it).
    ``call`` sends one request and returns the reply; a lost worker raises
    RemoteWorkerError and every later call fails at once."""

    def __init__(self, host: str, components: list[str], *, timeout: float, config_file: str | None = None):
        import zenoh

        self.host, self.components, self.timeout = host, list(components), float(timeout)
        self.lost: str | None = None
        self.run_id = uuid.uuid4().hex[:12]
        self._open = 0
        try:
            self.session = zenoh.open(session_config(connect=[host], config_file=config_file))
        except ConfigError:
            raise
        except Exception as exc:  # noqa: BLE001 - zenoh's ZError: reported in one line
            raise RemoteWorkerError(f"remote worker {host}: cannot open a zenoh session ({_short(exc)})") from None
        self._querier = self.session.declare_querier(KEY, timeout=self.timeout)
        self._init_querier = self.session.declare_querier(KEY, timeout=CONNECT_TIMEOUT_S)
        deadline = time.monotonic() + CONNECT_TIMEOUT_S
        while not self._init_querier.matching_status.matching:
            if time.monotonic() > deadline:
                self.close()
                raise RemoteWorkerError(f"remote worker {host} (components {', '.join(self.components)}): not reached "
                                        f"within {CONNECT_TIMEOUT_S:g} s; start `rtcosim worker --listen {host}` there "
                                        "and check the network (and, with TLS, the certificates)")
            time.sleep(0.002)

    def describe(self) -> str:
        return f"remote worker {self.host} (components {', '.join(self.components)})"

    def call(self, msg: dict, *, init: bool = False) -> dict:
        if self.lost:
            raise RemoteWorkerError(self.lost)
        msg["run"] = self.run_id
        querier = self._init_querier if init else self._querier
        wait = CONNECT_TIMEOUT_S if init else self.timeout
        try:
            reply = querier.get(payload=json.dumps(msg, separators=(",", ":"))).recv()
        except Exception:  # noqa: BLE001 - the handler closed without a reply: nobody answered (worker gone)
            reply = None
        if reply is None or reply.ok is None:
            why = ("no reply (the worker is gone)" if reply is None else
                   f"no reply within {wait:g} s (the network, the worker or its FMU stopped answering)")
            self.lost = f"{self.describe()} lost: {why}"
            raise RemoteWorkerError(self.lost)
        body = json.loads(reply.ok.payload.to_bytes())
        if "error" in body:
            raise RemoteWorkerError(f"{self.describe()}: {body['error']}")
        return body

    def close(self) -> None:
        s, self.session = getattr(self, "session", None), None
        if s is not None and self.lost:
            # closing (or dropping) the session would wait ~10 s for a peer that is gone, then
            # panic: keep it referenced; the proxy worker process ends with os._exit soon after
            _ABANDONED.append(s)
            return
        if s is not None:
            try:
                s.close()
            except Exception:  # noqa: BLE001, S110 - close runs on error paths and must not raise
                pass


_WIRE_CTYPES = None


def _wire_ctypes():
    global _WIRE_CTYPES
    if _WIRE_CTYPES is None:
        from orchestrator.fmi.slave import (
            _WIRE_CTYPES as table,  # one table of wire C types
        )

        _WIRE_CTYPES = table
    return _WIRE_CTYPES


class RemoteSlave:
    """The proxy of one component stepped by a remote worker (see the module docstring).
    Call order as for a Slave; ``native()`` after ``exit_initialization``. ``failure``
    holds the one-line reason after a step failed (the worker reports it)."""

    def __init__(self, comp, link: RemoteLink, index: int):
        self.name, self.description, self.link = comp.name, comp.description, link
        self.fmu_path = comp.fmu
        self.time: float | None = None
        self.failure: str | None = None
        self.log: list[str] = []
        self._id = f"{index}"
        self._closed = False
        self._sets: list = []
        self._gets: list = []  # (wire, vrs) the tick loop asked after the last step, in order
        self._prefetched: list = []
        self._terminated, self._last = False, 0.0
        self._callbacks: list = []
        link.call({"op": "open", "id": self._id, "name": comp.name, "fmu": os.path.basename(comp.fmu),
                   "sha256": fmu_sha256(comp.fmu), "guid": comp.description.guid}, init=True)
        link._open += 1

    # -- the Slave interface (initialization, Python side) ---------------------------------
    def set(self, wire: int, vrs, values) -> None:
        if len(vrs):
            self.link.call({"op": "set", "id": self._id, "wire": wire, "vrs": list(vrs), "values": list(values)},
                           init=True)

    def get(self, wire: int, vrs) -> list:
        if not len(vrs):
            return []
        return self.link.call({"op": "get", "id": self._id, "wire": wire, "vrs": list(vrs)}, init=True)["values"]

    def set_value(self, var, value) -> None:
        self.link.call({"op": "set_value", "id": self._id, "var": var.name,
                        "value": list(value) if var.is_array else value}, init=True)

    def initialize_with(self, values, start: float, stop: float | None = None, tolerance: float | None = None,
                        on_set=None) -> None:
        self.time = start
        self.link.call({"op": "init", "id": self._id, "start": start, "stop": stop, "tolerance": tolerance,
                        "values": [[var.name, list(v) if var.is_array else v] for var, v in values]}, init=True)
        if on_set is not None:
            for var, value in values:
                on_set(var, value)

    def exit_initialization(self) -> None:
        self.link.call({"op": "exit_init", "id": self._id}, init=True)

    def do_step(self, t: float, h: float):
        from orchestrator.fmi.slave import StepResult

        body = self.link.call({"op": "step", "id": self._id, "t": t, "h": h, "sets": [], "gets": []})
        return StepResult("terminated", body["last"]) if body["st"] == "terminated" else StepResult("ok")

    def terminate(self) -> None:
        if not self.link.lost:
            self.link.call({"op": "terminate", "id": self._id}, init=True)

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        if not self.link.lost:
            try:
                self.link.call({"op": "close", "id": self._id}, init=True)
            except SimulationError:
                pass
        self.link._open -= 1
        if self.link._open <= 0:
            self.link.close()

    # -- the tick loop's side: FMI-shaped C callbacks ---------------------------------------
    def _step(self, t: float, h: float) -> int:
        try:
            self.time = t
            self._prefetched = []
            body = self.link.call({"op": "step", "id": self._id, "t": t, "h": h, "sets": self._sets,
                                   "gets": self._gets})
            self._sets = []
            if "fail" in body:
                self.failure = f"component '{self.name}' on {self.link.host}: {body['fail']}"
                return 3
            self._prefetched = list(zip(self._gets, body["out"]))
            self._terminated = body["st"] == "terminated"
            self._last = float(body.get("last", t + h))
            return 0
        except SimulationError as exc:
            self.failure = f"{exc} at t={t:.6g} s; the run was stopped, results so far are kept"
            return 4
        except BaseException as exc:  # noqa: BLE001 - a callback must not raise into C
            self.failure = f"component '{self.name}' on {self.link.host}: internal error {type(exc).__name__}: {exc}"
            return 4

    def _getter(self, wire, vrs_p, n, out):
        try:
            vrs = [vrs_p[i] for i in range(n)]
            if self._prefetched and self._prefetched[0][0] == [wire, vrs]:
                values = self._prefetched.pop(0)[1]
            else:  # first step: ask, and fetch with every later step
                self._gets.append([wire, vrs])
                values = self.link.call({"op": "get", "id": self._id, "wire": wire, "vrs": vrs})["values"]
            for i, v in enumerate(values):
                out[i] = v
            return 0
        except SimulationError as exc:
            self.failure = f"{exc} at t={self.time:.6g} s; the run was stopped, results so far are kept"
            return 4
        except BaseException as exc:  # noqa: BLE001
            self.failure = f"component '{self.name}': internal error {type(exc).__name__}: {exc}"
            return 4

    def _setter(self, wire, vrs_p, n, values):
        try:
            self._sets.append([wire, [vrs_p[i] for i in range(n)], [values[i] for i in range(n)]])
            return 0
        except BaseException:  # noqa: BLE001
            return 4

    def native(self):
        from orchestrator.fmi.slave import NativeHandle

        table = _wire_ctypes()
        v3 = self.description.fmi_version.startswith("3")
        wires = [w for w in table if w != WIRE_STR] if v3 else [WIRE_F64, WIRE_I32, WIRE_BOOL2]
        keep = self._callbacks
        setters, getters = {}, {}
        for wire in wires:
            ct = table[wire]
            if v3:
                proto = ctypes.CFUNCTYPE(c_int, c_void_p, POINTER(c_uint32), c_size_t, POINTER(ct), c_size_t)
                s = proto(lambda i, vr, n, val, nv, w=wire: self._setter(w, vr, n, val))
                g = proto(lambda i, vr, n, out, nv, w=wire: self._getter(w, vr, n, out))
            else:
                proto = ctypes.CFUNCTYPE(c_int, c_void_p, POINTER(c_uint32), c_size_t, POINTER(ct))
                s = proto(lambda i, vr, n, val, w=wire: self._setter(w, vr, n, val))
                g = proto(lambda i, vr, n, out, w=wire: self._getter(w, vr, n, out))
            keep += [s, g]
            setters[wire] = ctypes.cast(s, c_void_p).value
            getters[wire] = ctypes.cast(g, c_void_p).value
        if v3:
            def step3(inst, t, h, no_set, event, terminate, early, last):
                st = self._step(t, h)
                if st == 0:
                    terminate[0] = self._terminated
                    last[0] = self._last
                return st
            step = ctypes.CFUNCTYPE(c_int, c_void_p, c_double, c_double, c_bool, POINTER(c_bool), POINTER(c_bool),
                                    POINTER(c_bool), POINTER(c_double))(step3)
            keep.append(step)
            return NativeHandle(1, 3, ctypes.cast(step, c_void_p).value, 0, 0, getters, setters)

        def step2(inst, t, h, no_set):
            st = self._step(t, h)
            return 2 if st == 0 and self._terminated else st

        def bool_status(inst, kind, value):
            value[0] = 1 if self._terminated else 0
            return 0

        def real_status(inst, kind, value):
            value[0] = self._last
            return 0
        step = ctypes.CFUNCTYPE(c_int, c_void_p, c_double, c_double, c_int)(step2)
        bstat = ctypes.CFUNCTYPE(c_int, c_void_p, c_int, POINTER(c_int32))(bool_status)
        rstat = ctypes.CFUNCTYPE(c_int, c_void_p, c_int, POINTER(c_double))(real_status)
        keep += [step, bstat, rstat]
        addr = lambda f: ctypes.cast(f, c_void_p).value
        # instance 1: any non-NULL value marks the slave as this worker's; the callbacks ignore it
        return NativeHandle(1, 2, addr(step), addr(bstat), addr(rstat), getters, setters)


class RemoteFactory:
    """Opens the proxies of one proxy worker process (all its components are on ``host``)."""

    def __init__(self, plan, host: str, names: list[str], *, timeout: float, config_file: str | None = None):
        self.plan, self.host, self.names = plan, host, list(names)
        self.timeout, self.config_file = timeout, config_file
        self.link: RemoteLink | None = None

    def open(self, index: int, comp) -> RemoteSlave:
        if self.link is None:
            self.link = RemoteLink(self.host, self.names, timeout=self.timeout, config_file=self.config_file)
        return RemoteSlave(comp, self.link, index)


# ---------------------------------------------------------------------------------- the remote worker
class _Hosted:
    def __init__(self, slave, run: str):
        self.slave, self.run, self.seen = slave, run, time.monotonic()


def serve_worker(listen: str, *, fmus_dir: str = ".", config_file: str | None = None, out=None,
                 stop=None, idle_s: float = 60.0) -> None:
    """Serve as a remote worker on zenoh endpoint ``listen`` until ``stop()`` is true (or
    forever; Ctrl-C/SIGTERM end it). FMUs come from ``fmus_dir`` by file name and must
    have the coordinator's sha256. Instances of a run silent for ``idle_s`` while another
    run asks are freed (a coordinator that died leaves no FMUs behind for long)."""
    import zenoh

    out = out or sys.stdout
    if not os.path.isdir(fmus_dir):
        raise ConfigError(f"--fmus {fmus_dir}: no such folder; give the folder holding this host's copies of the FMUs")
    try:
        session = zenoh.open(session_config(listen=[locator(listen)], config_file=config_file))
    except ConfigError:
        raise
    except Exception as exc:  # noqa: BLE001 - zenoh's ZError: reported in one line
        raise ConfigError(f"--listen {listen}: zenoh cannot listen there ({_short(exc)}); give an address of this "
                          "host, e.g. tcp/10.0.0.2:7447") from None
    hosted: dict[tuple[str, str], _Hosted] = {}
    queryable = None
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGTERM, _stop_on_sigterm)
    try:
        def answer(query):
            try:
                msg = json.loads(query.payload.to_bytes()) if query.payload is not None else {}
                body = _handle(msg, hosted, fmus_dir, idle_s)
                if msg.get("op") in ("open", "close") and "error" not in body:
                    _say(out, f"run {msg.get('run')}: {msg['op']} component {body.get('name', '?')}")
                elif "error" in body and msg.get("op") == "open":
                    _say(out, f"run {msg.get('run')}: {body['error']}")
            except Exception as exc:  # noqa: BLE001 - a bad request is answered, never fatal to the worker
                body = {"error": f"{type(exc).__name__}: {exc}".splitlines()[0]}
            try:
                query.reply(query.key_expr, json.dumps(body, separators=(",", ":")))
            finally:
                query.drop()

        # zenoh's thread hands each query to the main thread, which makes every FMI call (an
        # FMU may expect one thread); the queue's timeout keeps Ctrl-C and SIGTERM working.
        # Answering in zenoh's thread instead measured no faster here (benchmarks/remote.py).
        incoming: queue.SimpleQueue = queue.SimpleQueue()
        queryable = session.declare_queryable(KEY, incoming.put)
        print(f"rtcosim worker: listening on {locator(listen)}{' (' + config_file + ')' if config_file else ''}, "
              f"FMUs from {os.path.abspath(fmus_dir)}", file=out, flush=True)
        while stop is None or not stop():
            try:
                answer(incoming.get(timeout=0.2))
            except queue.Empty:
                continue
    except _Terminated:
        pass
    finally:
        if queryable is not None:
            queryable.undeclare()
        for h in hosted.values():
            try:
                h.slave.close()
            except Exception:  # noqa: BLE001, S110 - freeing the rest matters more than one FMU's error
                pass
        session.close()


def _say(out, text: str) -> None:
    """One log line; a closed or full output never stops the worker."""
    try:
        print(f"rtcosim worker: {text}", file=out, flush=True)
    except (OSError, ValueError):
        pass


class _Terminated(BaseException):
    pass


def _stop_on_sigterm(signum, frame):
    raise _Terminated()


def _handle(msg: dict, hosted: dict, fmus_dir: str, idle_s: float) -> dict:
    from orchestrator.errors import FmuCallError
    from orchestrator.fmi.slave import open_slave

    op, run, key = msg.get("op"), str(msg.get("run", "")), (str(msg.get("run", "")), str(msg.get("id", "")))
    now = time.monotonic()
    if op == "open":
        for k in [k for k, h in hosted.items() if h.run != run and now - h.seen > idle_s]:
            hosted.pop(k).slave.close()
        fmu = os.path.basename(str(msg["fmu"]))
        path = os.path.join(fmus_dir, fmu)
        if not os.path.isfile(path):
            return {"error": f"component '{msg['name']}': no FMU '{fmu}' in {os.path.abspath(fmus_dir)}; copy it "
                             "there (the same file as on the coordinator)"}
        mine = fmu_sha256(path)
        if mine != msg["sha256"]:
            return {"error": f"component '{msg['name']}': refused, FMU '{fmu}' differs from the coordinator's "
                             f"(sha256 {mine[:12]}... here, {str(msg['sha256'])[:12]}... there); copy the same FMU "
                             "to both hosts"}
        if key in hosted:
            hosted.pop(key).slave.close()
        hosted[key] = _Hosted(open_slave(path, str(msg["name"])), run)
        return {"ok": 1, "name": str(msg["name"])}
    h = hosted.get(key)
    if h is None:
        return {"error": f"no instance '{msg.get('id')}' of this run here (the worker restarted?)"}
    h.seen = now
    s = h.slave
    try:
        if op == "step":
            for wire, vrs, values in msg["sets"]:
                s.set(wire, vrs, values)
            res = s.do_step(msg["t"], msg["h"])
            body = {"st": res.status, "out": [s.get(wire, vrs) for wire, vrs in msg["gets"]]}
            if res.status == "terminated":
                body["last"] = res.last_time
            return body
        if op == "set":
            s.set(msg["wire"], msg["vrs"], msg["values"])
            return {"ok": 1}
        if op == "get":
            return {"values": s.get(msg["wire"], msg["vrs"])}
        if op == "set_value":
            var = s.description.variable(msg["var"])
            s.set_value(var, tuple(msg["value"]) if var.is_array else msg["value"])
            return {"ok": 1}
        if op == "init":
            values = []
            for name, v in msg["values"]:
                var = s.description.variable(name)
                values.append((var, tuple(v) if var.is_array else v))
            s.initialize_with(values, msg["start"], msg["stop"], msg["tolerance"])
            return {"ok": 1}
        if op == "exit_init":
            s.exit_initialization()
            return {"ok": 1}
        if op == "terminate":
            s.terminate()
            return {"ok": 1}
        if op == "close":
            hosted.pop(key).slave.close()
            return {"ok": 1, "name": s.name}
    except (FmuCallError, ValueError, KeyError) as exc:
        if op == "step":
            return {"fail": str(exc).splitlines()[0]}
        return {"error": str(exc).splitlines()[0]}
    return {"error": f"unknown request '{op}'"}
