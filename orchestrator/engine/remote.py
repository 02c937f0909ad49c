"""FMUs on another machine: a remote worker hosts components, the coordinator's side
drives them over zenoh under the same stepping contract.

Roles:

  remote worker (``serve_worker``, ``rtcosim worker --listen EP``): a zenoh peer that
      listens on EP, subscribes to ``rtcosim/worker/req/<run>`` and answers each request
      on ``rtcosim/worker/rep/<run>``. It instantiates the components asked of it from its
      own copies of the FMUs (``fmus_dir``), refusing an FMU whose sha256 differs from the
      coordinator's, and steps them when asked. All FMI calls happen in its main thread,
      in the order the requests arrive; a queryable, ``rtcosim/worker/status``, answered
      in zenoh's own thread, says which step is under way (so a hung FMU is named).
  proxy (``RemoteSlave``, on the coordinator's machine): stands in for the FMU in a local
      worker process of its own (one per remote component, see place_remote). It offers the Slave
      interface for initialization and, for the compiled tick loop, FMI-shaped C callbacks
      (ctypes): the set calls copy the inputs into one request buffer, doStep sends it and
      waits for the reply, whose bytes the get calls copy out. So commits, transfers,
      overrides, the hand-off between workers and the watchdog are exactly those of a
      local worker.

Wire format. Initialization and control requests are JSON (``{"op": ..., "seq": n}``),
rare and readable. The tick's step is binary, one message each way: after the first
step (JSON, which shows the proxy the tick loop's batches: wire type and value
references of every set and get call), the two sides agree a fixed layout (op
``layout``: the worker answers the byte sizes it computed and the proxy checks them) and
from then on a step request is the header ``_STEP`` (kind, seq, component, t, h)
followed by every input batch's raw values in the wire's C type, in call order, and the
reply is ``_DONE`` (kind, status, seq, last successful time) followed by every output
batch's raw values (or, on failure, the worker's one-line message). Raw C values copy
bit for bit, so the results are bit-identical to the local run; each side checks the
length of every message against the layout (and the proxy each call's wire type, count
and value-reference array) and refuses a mismatch. No per-signal Python on either side:
one memmove per batch on the proxy, one FMI call per batch on the worker.

Transport. Put/subscribe, not query/reply: one zenoh round trip of each measured
about 120 against 160 to 190 us on loopback (benchmarks/remote_paths.py). Both sides
wait in zenoh's channel (Rust, the GIL released), not in Python callbacks. Publishers
are express (no batching delay) with congestion control BLOCK (a request is never
dropped).

Placement: the SSP annotation ``<rt:Component host="tcp/10.0.0.2:7447"/>`` or
``RunOptions.remote`` ((component, host) pairs, ``--remote comp=host``; it wins over the
annotation). A host is a zenoh locator; ``10.0.0.2`` and ``10.0.0.2:7447`` mean
``tcp/10.0.0.2:7447``.

Loss: no reply within ``timeout`` (half the watchdog, so the proxy answers before the
supervisor's watchdog fires) or the worker's subscriber gone (it was killed: zenoh says
so at once, through a matching listener) marks the link lost; the step fails and the run
stops with one message naming the host and its components. Before saying so after a
timeout, the proxy asks the worker's status queryable: a worker that answers that a
component's step is still under way is reported as that component's step not returning
(a hung FMU), one that does not answer as lost.

Zenoh defaults (as the bridges'): peer mode, multicast and gossip scouting off, no shared
memory; the worker listens on the endpoint given, the coordinator listens nowhere and
connects to each host. A zenoh json5 file (``zenoh_config``) replaces the defaults
whole: TLS, mTLS, access control are zenoh's own configuration.
"""
from __future__ import annotations

import ctypes
import functools
import hashlib
import json
import os
import signal
import struct
import sys
import threading
import time
import uuid
from ctypes import POINTER, c_bool, c_double, c_int, c_int32, c_size_t, c_uint32, c_void_p

from orchestrator.errors import ConfigError, SimulationError
from orchestrator.fmi.description import STORE_STR, WIRE_BOOL, WIRE_BOOL2, WIRE_F64, WIRE_I32, WIRE_STR

__all__ = ["DEFAULT_PORT", "KEY", "RemoteFactory", "RemoteLink", "RemoteSlave", "RemoteWorkerError", "fmu_sha256",
           "locator", "place_remote", "remote_hosts", "serve_worker", "session_config"]

KEY = "rtcosim/worker"  # requests on KEY/req/<run>, replies on KEY/rep/<run>, KEY/status
DEFAULT_PORT = 7447
CONNECT_TIMEOUT_S = 5.0  # reaching the worker, and each request during initialization
_STEP = struct.Struct("<BxxxIIdd")  # b"S", seq, component id, t, h; then the inputs
_DONE = struct.Struct("<BBxxId")  # b"R", status (_OK/_ENDED/_FAILED), seq, last time; then the outputs
_OK, _ENDED, _FAILED = 0, 1, 2
_TIMED_OUT, _GONE = ord("T"), ord("G")  # local marks in the proxy's reply channel (see RemoteLink)
_WAKE = "_wake"  # the worker's own wake-up samples (signals, stop()), never from the network
_sha_cache: dict[tuple[str, int, int], str] = {}
_FmuCallError = None  # orchestrator.errors.FmuCallError, imported with the first _FastStep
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
    own), then one proxy worker per remote component, in the plan's order: the
    components of one host then step in parallel, so a tick costs one round trip to that
    host, not one per component. Returns (workers, {proxy worker index: host})."""
    if not hosts:
        return workers, {}
    names = [c.name for c in plan.components]
    local = sorted({w for n, w in zip(names, workers) if n not in hosts} | {0})
    renumber = {w: i for i, w in enumerate(local)}
    proxy_of = {n: len(local) + j for j, n in enumerate(n for n in names if n in hosts)}
    out = [proxy_of[n] if n in hosts else renumber[w] for n, w in zip(names, workers)]
    return out, {w: hosts[n] for n, w in proxy_of.items()}


# ---------------------------------------------------------------------------------- coordinator side
_CALLS = {"step": "step", "open": "instantiation", "init": "initialization", "exit_init": "exit from initialization",
          "terminate": "termination", "close": "free", "set": "set call", "get": "get call", "set_value": "set call",
          "layout": "layout set-up"}


def _express(zenoh, **kw):
    return dict(express=True, congestion_control=zenoh.CongestionControl.BLOCK, **kw)


class RemoteLink:
    """One zenoh session to one remote worker (a proxy worker process owns it).
    ``call`` (JSON) and ``exchange`` (bytes) send one request and return its reply; a lost
    worker raises RemoteWorkerError and every later call fails at once.

    The reply channel is zenoh's FIFO (the caller blocks in Rust, no Python callback per
    reply). Two things besides the worker write into it, session-locally: a watch thread
    when a request's time is up (``_TIMED_OUT``, with the request's seq) and the request
    publisher's matching listener when the worker's subscriber disappears (``_GONE``)."""

    def __init__(self, host: str, components: list[str], *, timeout: float, config_file: str | None = None):
        import zenoh

        self.host, self.components, self.timeout = host, list(components), float(timeout)
        self.lost: str | None = None
        self.run_id = uuid.uuid4().hex[:12]
        self._open = 0
        self._seq = 0
        self._waiting: tuple[int, float] | None = None  # (seq, deadline) of the request in flight
        self._gone = False
        self._closed = threading.Event()
        try:
            self.session = zenoh.open(session_config(connect=[host], config_file=config_file))
        except ConfigError:
            raise
        except Exception as exc:  # noqa: BLE001 - zenoh's ZError: reported in one line
            raise RemoteWorkerError(f"remote worker {host}: cannot open a zenoh session ({_short(exc)})") from None
        s = self.session
        self._rep = s.declare_subscriber(f"{KEY}/rep/{self.run_id}")
        self._mark = s.declare_publisher(f"{KEY}/rep/{self.run_id}", allowed_destination=zenoh.Locality.SESSION_LOCAL)
        self._req = s.declare_publisher(f"{KEY}/req/{self.run_id}", **_express(zenoh))
        deadline = time.monotonic() + CONNECT_TIMEOUT_S
        while not self._req.matching_status.matching:
            if time.monotonic() > deadline:
                self.close()
                raise RemoteWorkerError(f"remote worker {host} (components {', '.join(self.components)}): not reached "
                                        f"within {CONNECT_TIMEOUT_S:g} s; start `rtcosim worker --listen {host}` there "
                                        "and check the network (and, with TLS, the certificates)")
            time.sleep(0.002)
        self._matching = self._req.declare_matching_listener(self._on_matching)
        self._watch = threading.Thread(target=self._watch_deadlines, name="rtcosim-remote-watch", daemon=True)
        self._watch.start()

    def describe(self) -> str:
        return f"remote worker {self.host} (components {', '.join(self.components)})"

    def _on_matching(self, status) -> None:  # zenoh's thread, on a change only
        if not status.matching and not self._gone:
            self._gone = True
            self._mark_reply(bytes([_GONE]))

    def _mark_reply(self, data: bytes) -> None:
        try:
            self._mark.put(data)
        except Exception:  # noqa: BLE001, S110 - the session is closing: nobody waits any more
            pass

    def _watch_deadlines(self) -> None:
        """Marks the request in flight as timed out once its deadline passed (checked every
        few ms: the step's own path pays only for storing the deadline)."""
        poll = min(0.05, max(0.005, self.timeout / 20))
        while not self._closed.wait(poll):
            w = self._waiting
            if w is not None and time.monotonic() > w[1]:
                self._waiting = None
                self._mark_reply(bytes([_TIMED_OUT]) + struct.pack("<I", w[0]))

    def next_seq(self) -> int:
        self._seq = (self._seq + 1) & 0xFFFFFFFF
        return self._seq

    def exchange(self, payload: bytes, seq: int, *, wait: float | None = None) -> bytes:
        """Send ``payload`` (a request carrying ``seq``) and return the worker's reply
        (the first one that carries ``seq``: a late reply to an earlier request is dropped)."""
        if self.lost:
            raise RemoteWorkerError(self.lost)
        wait = self.timeout if wait is None else wait
        if self._gone:
            self._lose("no reply (the worker is gone)")
        self._waiting = (seq, time.monotonic() + wait)
        try:
            self._req.put(payload)
        except Exception:  # noqa: BLE001 - zenoh's ZError: the session or its link is closed
            self._waiting = None
            self._lose("the request could not be sent (the zenoh session is closed)")
        while True:
            try:
                data = self._rep.recv().payload.to_bytes()
            except Exception:  # noqa: BLE001 - the channel closed: the session is gone
                self._waiting = None
                self._lose("no reply (the worker is gone)")
            kind = data[0] if data else 0
            if kind == _GONE:
                self._waiting = None
                self._lose("no reply (the worker is gone)")
            if kind == _TIMED_OUT:
                if len(data) == 5 and struct.unpack_from("<I", data, 1)[0] == seq:
                    self._timed_out(wait)
                continue
            if kind == ord("R") and len(data) >= _DONE.size:
                got = _DONE.unpack_from(data)[2]
            elif kind == ord("{"):
                got = json.loads(data).get("seq")
            else:
                continue
            if got == seq:
                self._waiting = None
                return data

    def _lose(self, why: str):
        self.lost = f"{self.describe()} lost: {why}"
        raise RemoteWorkerError(self.lost)

    def _timed_out(self, wait: float):
        """No reply within ``wait``: ask the worker's status queryable what it is doing."""
        probe = min(1.0, max(0.2, wait / 4))
        state = None
        try:
            for reply in self.session.get(f"{KEY}/status", payload=self.run_id, timeout=probe):
                if reply.ok is not None:
                    state = json.loads(reply.ok.payload.to_bytes())
                    break
        except Exception:  # noqa: BLE001, S110 - no answer is an answer: the worker is unreachable
            pass
        busy = (state or {}).get("busy")
        if busy:
            whose = "" if busy.get("run") == self.run_id else " (of another run)"
            call = _CALLS.get(str(busy.get("op")), f"request '{busy.get('op')}'")
            self.lost = (f"{self.describe()}: component '{busy.get('name')}'{whose} did not return from its {call} "
                         f"within {wait:g} s (its FMU hangs on that host; the worker itself answers)")
            raise RemoteWorkerError(self.lost)
        if state is not None:
            self._lose(f"no reply within {wait:g} s, though the worker answers (it dropped the request?)")
        self._lose(f"no reply within {wait:g} s (the network or the worker stopped answering)")

    def call(self, msg: dict, *, init: bool = False) -> dict:
        """One JSON request (initialization and control) and its JSON reply."""
        seq = self.next_seq()
        msg["seq"] = seq
        # initialization waits no longer than a step: the supervisor watches those calls with
        # the same watchdog, and the proxy must answer first to name the host
        data = self.exchange(json.dumps(msg, separators=(",", ":")).encode(), seq,
                             wait=min(CONNECT_TIMEOUT_S, self.timeout) if init else self.timeout)
        body = json.loads(data) if data[:1] == b"{" else {"error": "a binary reply to a JSON request"}
        if "error" in body:
            raise RemoteWorkerError(f"{self.describe()}: {body['error']}")
        return body

    def close(self) -> None:
        self._closed.set()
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


def _layout_sizes(batches) -> list[int]:
    """Byte size of each (wire, vrs) batch's values on the wire."""
    table = _wire_ctypes()
    return [ctypes.sizeof(table[int(w)]) * len(vrs) for w, vrs in batches]


class RemoteSlave:
    """The proxy of one component stepped by a remote worker (see the module docstring).
    Call order as for a Slave; ``native()`` after ``exit_initialization``. ``failure``
    holds the one-line reason after a step failed (the worker reports it).

    The tick loop's callbacks: the first step goes as JSON and each get after it asks
    on its own, which shows the batches (wire, count, value-reference array of each set
    and get call, in order); at the next call the layout is agreed with the worker and
    every later step is one binary request and reply."""

    def __init__(self, comp, link: RemoteLink, index: int):
        self.name, self.description, self.link = comp.name, comp.description, link
        self.fmu_path = comp.fmu
        self.time: float | None = None
        self.failure: str | None = None
        self.log: list[str] = []
        self._id = index
        self._closed = False
        self._callbacks: list = []
        self._terminated, self._last = False, 0.0
        # learning (the first step): the batches seen, as (wire, n, vrs address, vrs)
        self._sets_seen: list = []
        self._gets_seen: list = []
        self._stepped = False
        self._json_sets: list = []
        # agreed (every later step): slots (wire, n, vrs address, offset, bytes) and buffers
        self._fast = False
        self._set_slots: list = []
        self._get_slots: list = []
        self._set_i = self._get_i = 0
        self._req = self._rep = None
        self._req_addr = self._rep_addr = 0
        link.call({"op": "open", "id": str(index), "name": comp.name, "fmu": os.path.basename(comp.fmu),
                   "sha256": fmu_sha256(comp.fmu), "guid": comp.description.guid}, init=True)
        link._open += 1

    # -- the Slave interface (initialization, Python side) ---------------------------------
    def _call(self, msg: dict, **kw) -> dict:
        msg["id"] = str(self._id)
        return self.link.call(msg, **kw)

    def set(self, wire: int, vrs, values) -> None:
        if len(vrs):
            self._call({"op": "set", "wire": wire, "vrs": list(vrs), "values": list(values)}, init=True)

    def get(self, wire: int, vrs) -> list:
        if not len(vrs):
            return []
        return self._call({"op": "get", "wire": wire, "vrs": list(vrs)}, init=True)["values"]

    def set_value(self, var, value) -> None:
        self._call({"op": "set_value", "var": var.name, "value": list(value) if var.is_array else value}, init=True)

    def initialize_with(self, values, start: float, stop: float | None = None, tolerance: float | None = None,
                        on_set=None) -> None:
        self.time = start
        self._call({"op": "init", "start": start, "stop": stop, "tolerance": tolerance,
                    "values": [[var.name, list(v) if var.is_array else v] for var, v in values]}, init=True)
        if on_set is not None:
            for var, value in values:
                on_set(var, value)

    def exit_initialization(self) -> None:
        self._call({"op": "exit_init"}, init=True)

    def do_step(self, t: float, h: float):
        from orchestrator.fmi.slave import StepResult

        body = self._call({"op": "step", "t": t, "h": h, "sets": []})
        if "fail" in body:
            raise RemoteWorkerError(f"component '{self.name}' on {self.link.host}: {body['fail']}")
        return StepResult("terminated", body["last"]) if body["st"] == "terminated" else StepResult("ok")

    def terminate(self) -> None:
        if not self.link.lost:
            self._call({"op": "terminate"}, init=True)

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        if not self.link.lost:
            try:
                self._call({"op": "close"}, init=True)
            except SimulationError:
                pass
        self.link._open -= 1
        if self.link._open <= 0:
            self.link.close()

    # -- the tick loop's side: FMI-shaped C callbacks ---------------------------------------
    def _agree(self) -> None:
        """Agree the binary layout with the worker (after the first step's calls)."""
        sets = [[w, vrs] for w, _n, _a, vrs in self._sets_seen]
        gets = [[w, vrs] for w, _n, _a, vrs in self._gets_seen]
        body = self._call({"op": "layout", "sets": sets, "gets": gets})
        in_sizes, out_sizes = _layout_sizes(sets), _layout_sizes(gets)
        if body.get("in") != sum(in_sizes) or body.get("out") != sum(out_sizes):
            raise RemoteWorkerError(f"{self.link.describe()}: component '{self.name}': the worker computed "
                                    f"{body.get('in')}/{body.get('out')} bytes of inputs/outputs per step, this side "
                                    f"{sum(in_sizes)}/{sum(out_sizes)}; use the same rtcosim version on both hosts")
        off = _STEP.size
        for (w, n, addr, _v), size in zip(self._sets_seen, in_sizes):
            self._set_slots.append((w, n, addr, off, size))
            off += size
        self._req = ctypes.create_string_buffer(off)
        self._req_addr = ctypes.addressof(self._req)
        off = _DONE.size
        for (w, n, addr, _v), size in zip(self._gets_seen, out_sizes):
            self._get_slots.append((w, n, addr, off, size))
            off += size
        self._rep_len = off
        self._rep = ctypes.create_string_buffer(off)
        self._rep_addr = ctypes.addressof(self._rep)
        self._fast = True

    def _fail(self, exc: BaseException, t) -> int:
        if isinstance(exc, SimulationError):
            self.failure = f"{exc} at t={t:.6g} s; the run was stopped, results so far are kept"
        else:  # a bug: a callback must not raise into C
            self.failure = f"component '{self.name}' on {self.link.host}: internal error {type(exc).__name__}: {exc}"
        return 4

    def _step(self, t: float, h: float) -> int:
        try:
            self.time = t
            if not self._fast and self._stepped:
                self._agree()
            if not self._fast:
                body = self._call({"op": "step", "t": t, "h": h, "sets": self._json_sets})
                self._json_sets = []
                self._stepped = True
                if "fail" in body:
                    self.failure = f"component '{self.name}' on {self.link.host}: {body['fail']}"
                    return 3
                self._terminated = body["st"] == "terminated"
                self._last = float(body.get("last", t + h))
                return 0
            if self._set_i != len(self._set_slots):
                raise RemoteWorkerError(f"component '{self.name}': {self._set_i} input batches this step, "
                                        f"{len(self._set_slots)} agreed")
            self._set_i = self._get_i = 0
            seq = self.link.next_seq()
            _STEP.pack_into(self._req, 0, 83, seq, self._id, t, h)  # 83: b"S"
            data = self.link.exchange(self._req.raw, seq)
            _kind, status, _seq, last = _DONE.unpack_from(data)
            if status == _FAILED:
                self.failure = (f"component '{self.name}' on {self.link.host}: "
                                f"{data[_DONE.size:].decode(errors='replace')}")
                return 3
            if len(data) != self._rep_len:
                raise RemoteWorkerError(f"{self.link.describe()}: component '{self.name}': a reply of {len(data)} "
                                        f"bytes, the agreed layout has {self._rep_len}")
            ctypes.memmove(self._rep_addr, data, self._rep_len)
            self._terminated, self._last = status == _ENDED, last
            return 0
        except BaseException as exc:  # noqa: BLE001 - a callback must not raise into C
            return self._fail(exc, t)

    def _agreed(self, slots, i: int, wire: int, n: int, vr_addr: int, what: str) -> tuple[int, int]:
        """(offset, size) in the binary message of batch ``i`` of the layout agreed after the
        first step; raises when this call (wire, count, value references) is not that batch."""
        w, n_, addr, off, size = slots[i]
        if w != wire or n_ != n or addr != vr_addr:
            raise RemoteWorkerError(f"component '{self.name}': {what} batch {i} is not the agreed one")
        return off, size

    def _setter(self, wire, vr_addr, n, val_addr) -> int:
        try:
            if self._stepped and not self._fast:
                self._agree()
            if self._fast:
                off, size = self._agreed(self._set_slots, self._set_i, wire, n, vr_addr, "input")
                self._set_i += 1
                ctypes.memmove(self._req_addr + off, val_addr, size)
                return 0
            ct = _wire_ctypes()[wire]
            vrs = list((c_uint32 * n).from_address(vr_addr)) if n else []
            self._sets_seen.append((wire, n, vr_addr, vrs))
            self._json_sets.append([wire, vrs, [bool(v) if wire == WIRE_BOOL else v
                                                for v in ((ct * n).from_address(val_addr) if n else ())]])
            return 0
        except BaseException as exc:  # noqa: BLE001
            return self._fail(exc, self.time or 0.0)

    def _getter(self, wire, vr_addr, n, out_addr) -> int:
        try:
            if self._fast:
                off, size = self._agreed(self._get_slots, self._get_i, wire, n, vr_addr, "output")
                self._get_i += 1
                ctypes.memmove(out_addr, self._rep_addr + off, size)
                return 0
            vrs = list((c_uint32 * n).from_address(vr_addr)) if n else []
            if self._stepped:  # the gets after the first step are the tick's; any before are not
                self._gets_seen.append((wire, n, vr_addr, vrs))
            if not n:
                return 0
            values = self._call({"op": "get", "wire": wire, "vrs": vrs})["values"]
            out = (_wire_ctypes()[wire] * n).from_address(out_addr)
            for i, v in enumerate(values):
                out[i] = v
            return 0
        except BaseException as exc:  # noqa: BLE001
            return self._fail(exc, self.time or 0.0)

    def native(self):
        from orchestrator.fmi.slave import NativeHandle

        table = _wire_ctypes()
        v3 = self.description.fmi_version.startswith("3")
        wires = [w for w in table if w != WIRE_STR] if v3 else [WIRE_F64, WIRE_I32, WIRE_BOOL2]
        keep = self._callbacks
        setters, getters = {}, {}
        # pointers as plain addresses (c_void_p): no ctypes pointer objects per call
        for wire in wires:
            if v3:
                proto = ctypes.CFUNCTYPE(c_int, c_void_p, c_void_p, c_size_t, c_void_p, c_size_t)
                s = proto(lambda i, vr, n, val, nv, w=wire: self._setter(w, vr, n, val))
                g = proto(lambda i, vr, n, out, nv, w=wire: self._getter(w, vr, n, out))
            else:
                proto = ctypes.CFUNCTYPE(c_int, c_void_p, c_void_p, c_size_t, c_void_p)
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
        self.fast: _FastStep | None = None


class _FastStep:
    """One hosted component's binary step (the agreed layout): the request is copied into
    one buffer whose input slices are the C arrays the FMI set calls read, the get calls
    write straight into the reply buffer; one FMI call per batch, no per-value Python."""

    def __init__(self, slave, sets, gets, busy: list, run: str):
        table = _wire_ctypes()
        native = slave.native()
        v3 = native.version == 3
        global _FmuCallError
        from orchestrator.errors import FmuCallError as _FmuCallError

        self.slave, self.inst, self.busy, self.run = slave, native.instance, busy, run
        args = (c_void_p, c_void_p, c_size_t, c_void_p) + ((c_size_t,) if v3 else ())
        proto = ctypes.CFUNCTYPE(c_int, *args)

        def batches(spec, buf, start, fns, prefix):
            out, off = [], start
            for wire, vrs in spec:
                wire = int(wire)
                n = len(vrs)
                vr = (c_uint32 * n)(*[int(v) for v in vrs])
                size = ctypes.sizeof(table[wire]) * n
                fn = proto(fns[wire])
                extra = (n,) if v3 else ()
                name = ("fmi3" if v3 else "fmi2") + prefix + slave._WIRE_FN[wire]
                # the whole call bound once (functools.partial calls in C): no per-call argument Python
                out.append((functools.partial(fn, self.inst, ctypes.addressof(vr), n, ctypes.addressof(buf) + off,
                                              *extra), name, vr))
                off += size
            return out, off

        for wire, _vrs in (*sets, *gets):
            if int(wire) not in table or int(wire) == WIRE_STR or int(wire) not in native.setters:
                raise ValueError(f"wire type {wire} cannot travel in a binary step")
        self.in_size = sum(_layout_sizes(sets))
        self.out_size = sum(_layout_sizes(gets))
        self.req_len = _STEP.size + self.in_size
        self.req = ctypes.create_string_buffer(self.req_len)
        self.rep = ctypes.create_string_buffer(_DONE.size + self.out_size)
        self.sets, _ = batches(sets, self.req, _STEP.size, native.setters, "Set")
        self.gets, _ = batches(gets, self.rep, _DONE.size, native.getters, "Get")

    def step(self, data: bytes) -> bytes:
        _k, seq, _ident, t, h = _STEP.unpack_from(data)
        if len(data) != self.req_len:
            return _done(seq, _FAILED, f"a step request of {len(data)} bytes, the agreed layout has {self.req_len}")
        ctypes.memmove(self.req, data, self.req_len)
        s = self.slave
        self.busy[0] = (s.name, "step", t, time.monotonic(), self.run)  # for the status queryable
        try:
            for call, name, _keep in self.sets:
                st = call()
                if st > 1:
                    s._check(name, st)
            res = s.do_step(t, h)
            for call, name, _keep in self.gets:
                st = call()
                if st > 1:
                    s._check(name, st)
        except (_FmuCallError, ValueError) as exc:
            return _done(seq, _FAILED, str(exc).splitlines()[0])
        finally:
            self.busy[0] = None
        ended = res.status == "terminated"
        _DONE.pack_into(self.rep, 0, 82, _ENDED if ended else _OK, seq, res.last_time if ended else t + h)  # b"R"
        return self.rep.raw


def _done(seq: int, status: int, message: str) -> bytes:
    return _DONE.pack(82, status, seq, 0.0) + message.encode()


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
    replies: dict[str, object] = {}  # run -> its reply publisher
    busy: list = [None]  # (component, request, t, since, run) while the main thread is in a request
    done = threading.Event()
    waker = None
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGTERM, _stop_on_sigterm)
    try:
        def status(query):  # zenoh's thread: answers while the main thread is inside an FMU
            try:
                b = busy[0]
                body = ({"busy": {"name": b[0], "op": b[1], "t": b[2], "for_s": round(time.monotonic() - b[3], 3),
                                  "run": b[4]}} if b else {"idle": True})
                query.reply(query.key_expr, json.dumps(body))
            finally:
                query.drop()

        def reply_to(run: str):
            pub = replies.get(run)
            if pub is None:
                pub = replies[run] = session.declare_publisher(f"{KEY}/rep/{run}", **_express(zenoh))
                deadline = time.monotonic() + CONNECT_TIMEOUT_S  # the coordinator's subscriber is known
                while not pub.matching_status.matching and time.monotonic() < deadline:
                    time.sleep(0.001)
            return pub

        def answer(run: str, data: bytes) -> bytes:
            if data[0] == 83 and len(data) >= _STEP.size:  # b"S": a binary step
                _k, seq, ident, _t, _h = _STEP.unpack_from(data)
                h = hosted.get((run, str(ident)))
                if h is None or h.fast is None:
                    return _done(seq, _FAILED, "no agreed layout for this component here (the worker restarted?)")
                h.seen = time.monotonic()
                return h.fast.step(data)
            msg: dict = {}
            try:
                msg = json.loads(data)
                if not isinstance(msg, dict):
                    raise TypeError("a request must be a JSON object")
                h = hosted.get((run, str(msg.get("id", ""))))
                busy[0] = (h.slave.name if h else str(msg.get("name", "?")), str(msg.get("op")), msg.get("t"),
                           time.monotonic(), run)
                try:
                    body = _handle(msg, run, hosted, fmus_dir, idle_s, busy=busy, replies=replies)
                finally:
                    busy[0] = None
                if msg.get("op") in ("open", "close") and "error" not in body:
                    _say(out, f"run {run}: {msg['op']} component {body.get('name', '?')}")
                elif "error" in body and msg.get("op") == "open":
                    _say(out, f"run {run}: {body['error']}")
            except Exception as exc:  # noqa: BLE001 - a bad request is answered, never fatal to the worker
                body = {"error": f"{type(exc).__name__}: {exc}".splitlines()[0]}
            body["seq"] = msg.get("seq") if isinstance(msg, dict) else None
            msg = msg if isinstance(msg, dict) else {}
            if msg.get("op") == "close" and not any(h.run == run for h in hosted.values()):
                pub = replies.pop(run, None)  # the run's last component: its publisher goes after this reply
                if pub is not None:
                    pub.put(json.dumps(body, separators=(",", ":")).encode())
                    pub.undeclare()
                    return b""
            return json.dumps(body, separators=(",", ":")).encode()

        # One FIFO channel feeds the main thread, which makes every FMI call (an FMU may
        # expect one thread); it blocks in Rust, so a thread of ours wakes it every 0.2 s
        # with a session-local sample to let Ctrl-C, SIGTERM and stop() act.
        incoming = session.declare_subscriber(f"{KEY}/req/*")
        statusq = session.declare_queryable(f"{KEY}/status", status)
        wake = session.declare_publisher(f"{KEY}/req/{_WAKE}", allowed_destination=zenoh.Locality.SESSION_LOCAL)

        def wake_up():
            while not done.wait(0.2):
                try:
                    wake.put(b"")
                except Exception:  # noqa: BLE001 - the session is closing
                    return
        waker = threading.Thread(target=wake_up, name="rtcosim-worker-wake", daemon=True)
        waker.start()
        print(f"rtcosim worker: listening on {locator(listen)}{' (' + config_file + ')' if config_file else ''}, "
              f"FMUs from {os.path.abspath(fmus_dir)}", file=out, flush=True)
        while stop is None or not stop():
            sample = incoming.recv()
            run = str(sample.key_expr).rsplit("/", 1)[-1]
            if run == _WAKE:
                continue
            data = sample.payload.to_bytes()
            if not data:
                continue
            body = answer(run, data)
            if body:
                try:
                    reply_to(run).put(body)
                except Exception as exc:  # noqa: BLE001 - that coordinator is gone; the worker serves on
                    _say(out, f"run {run}: reply not sent ({_short(exc)})")
        del statusq
    except _Terminated:
        pass
    finally:
        done.set()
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


def _handle(msg: dict, run: str, hosted: dict, fmus_dir: str, idle_s: float, *, busy: list, replies: dict) -> dict:
    """One JSON request of ``run``; ``busy`` is the worker's slot for the status queryable,
    ``replies`` its reply publishers by run (an idle run's goes with its instances)."""
    from orchestrator.errors import FmuCallError
    from orchestrator.fmi.slave import open_slave

    op, key = msg.get("op"), (run, str(msg.get("id", "")))
    now = time.monotonic()
    if op == "open":
        for k in [k for k, h in hosted.items() if h.run != run and now - h.seen > idle_s]:
            hosted.pop(k).slave.close()
            if not any(h.run == k[0] for h in hosted.values()):
                pub = replies.pop(k[0], None)  # that run's reply publisher goes with its last instance
                if pub is not None:
                    pub.undeclare()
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
        if op == "step":  # the first step (JSON); the tick loop's gets follow as "get"
            for wire, vrs, values in msg["sets"]:
                s.set(wire, vrs, values)
            res = s.do_step(msg["t"], msg["h"])
            body = {"st": res.status}
            if res.status == "terminated":
                body["last"] = res.last_time
            return body
        if op == "layout":
            h.fast = _FastStep(s, msg["sets"], msg["gets"], busy, run)
            return {"in": h.fast.in_size, "out": h.fast.out_size}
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
