"""Hostile inputs for the readers and the command line, shared by tests/test_hostile.py
(driven by hypothesis) and benchmarks/hostile.py (a fixed number of attempts).

Every generator takes a ``random.Random`` and returns the bytes of a file or the values of
options; ``Workbench`` holds the valid seeds (a small system, a TeimOrbit file, a scenario,
a recording) that the generators mutate, and ``run_cli`` runs one command in this process
with a time limit and judges it: an exit code, never "internal error" or a traceback.
"""
from __future__ import annotations

import contextlib
import io
import json
import os
import random
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
TIME_LIMIT = 20.0  # seconds one case may take

#: option and file values a hostile user (or a broken tool) gives
HOSTILE_VALUES = [
    "nan", "NaN", "-nan", "inf", "-inf", "Infinity", "1e300", "-1e300", "1e-300", "1e400", "-1e400", "4.9e-324",
    "0", "-0", "-1", "1", "", " ", "\t", "99999999999999999999999999", "-99999999999999999999999999",
    "9" * 400, "1" + "0" * 4000, "0." + "0" * 4000 + "1", "0x10", "1_000", "1e", "e1", "--", "-", ".", "..",
    "\u0661\u0662", "\u00bd", "\U0001f697", "[" * 64, "{" * 64, "'", '"', "\\", "%s%n", "a" * 10000,
    "2**63", str(2**63), str(-2**63 - 1), str(2**64), "true", "false", "none", "null",
]

NUMBER = re.compile(rb"-?\d+(\.\d+)?([eE][-+]?\d+)?")


def hostile_value(rnd: random.Random) -> str:
    pick = rnd.random()
    if pick < 0.6:
        return rnd.choice(HOSTILE_VALUES)
    if pick < 0.75:
        return repr(rnd.choice([rnd.uniform(-1e308, 1e308), rnd.expovariate(1e-3), -rnd.random() * 1e-300]))
    if pick < 0.9:
        return str(rnd.choice([rnd.randint(-2**70, 2**70), rnd.randint(-5, 5), 2**rnd.randint(0, 200)]))
    return "".join(chr(rnd.randint(1, 0x2FFF)) for _ in range(rnd.randint(0, 20)))


def mutate(rnd: random.Random, data: bytes, *, rounds: int | None = None) -> bytes:
    """1 to 4 random edits: flip, delete, duplicate, truncate, a number or a span replaced by a
    hostile value, deep nesting spliced in."""
    buf = bytearray(data)
    for _ in range(rounds or rnd.randint(1, 4)):
        if not buf:
            buf += rnd.randbytes(rnd.randint(1, 64))
            continue
        op = rnd.randrange(8)
        i = rnd.randrange(len(buf))
        j = min(len(buf), i + rnd.randint(1, 64))
        if op == 0:
            buf[i] ^= 1 << rnd.randrange(8)
        elif op == 1:
            del buf[i:j]
        elif op == 2:
            buf[i:i] = buf[i:j] * rnd.randint(1, 50)
        elif op == 3:
            del buf[i:]
        elif op == 4:
            nums = list(NUMBER.finditer(bytes(buf)))
            if nums:
                m = rnd.choice(nums)
                buf[m.start():m.end()] = hostile_value(rnd).encode("utf-8", "surrogatepass")
        elif op == 5:
            buf[i:j] = hostile_value(rnd).encode("utf-8", "surrogatepass")
        elif op == 6:
            buf[i:i] = rnd.randbytes(rnd.randint(1, 32))
        else:
            depth = rnd.choice([10, 1000, 100000])
            opener, closer = rnd.choice([(b"[", b"]"), (b"{\"a\":", b"}"), (b"<a>", b"</a>"), (b"(", b")")])
            buf[i:i] = opener * depth + closer * rnd.choice([0, depth])
    return bytes(buf)


#: an XML prolog declaring the "billion laughs" entities a .. i (i expands to 10^9 characters)
ENTITY_BOMB = (b'<?xml version="1.0"?><!DOCTYPE l [<!ENTITY a "aaaaaaaaaa">'
               + b"".join(b'<!ENTITY %s "%s">' % (bytes([98 + k]), (b"&" + bytes([97 + k]) + b";") * 10)
                          for k in range(8))
               + b']>')


def with_hostile_attribute(rnd: random.Random, seed: bytes) -> bytes:
    """``seed`` (XML) with one attribute's value replaced by a hostile value, escaped for XML."""
    attrs = list(re.finditer(rb'="([^"]*)"', seed))
    m = rnd.choice(attrs)
    value = hostile_value(rnd).replace("&", "&amp;").replace("<", "&lt;").replace('"', "&quot;")
    return seed[:m.start(1)] + value.encode("utf-8", "surrogatepass") + seed[m.end(1):]


def xml_case(rnd: random.Random, seed: bytes) -> bytes:
    """An SSD: mutated bytes, an attribute replaced by a hostile value, deep nesting, entities."""
    pick = rnd.random()
    if pick < 0.4:
        return mutate(rnd, seed)
    if pick < 0.8:
        return with_hostile_attribute(rnd, seed)
    if pick < 0.9:
        depth = rnd.choice([100, 5000, 200000])
        at = seed.index(b"</ssd:Elements>")
        return seed[:at] + b"<ssd:System name='x'>" * depth + seed[at:]
    return ENTITY_BOMB + seed[seed.index(b"<ssd:SystemStructureDescription"):].replace(b'name="', b'name="&i;', 1)


def doc_case(rnd: random.Random, seed: bytes) -> bytes:
    """Any other XML document (SSV, SSM, modelDescription.xml): mutated bytes, an attribute
    replaced by a hostile value, deep nesting inside the root element, or entities."""
    pick = rnd.random()
    if pick < 0.4:
        return mutate(rnd, seed)
    if pick < 0.8:
        return with_hostile_attribute(rnd, seed)
    start = seed.index(b"<", seed.index(b"?>") + 2 if b"?>" in seed else 0)  # the root element
    inside = seed.index(b">", start) + 1
    if pick < 0.9:
        depth = rnd.choice([100, 5000, 200000])
        return seed[:inside] + b"<x>" * depth + seed[inside:]
    return ENTITY_BOMB + seed[start:inside] + b"&i;" + seed[inside:]


SSV_SEED = b"""<?xml version="1.0" encoding="UTF-8"?>
<ssv:ParameterSet xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues"
    xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon" version="1.0" name="hostile">
    <ssv:Parameters>
        <ssv:Parameter name="gain"><ssv:Real value="2.5" unit="pct"/></ssv:Parameter>
        <ssv:Parameter name="slope"><ssv:Real value="1.5"/></ssv:Parameter>
    </ssv:Parameters>
    <ssv:Units>
        <ssc:Unit name="pct"><ssc:BaseUnit factor="0.01"/></ssc:Unit>
    </ssv:Units>
</ssv:ParameterSet>
"""
SSM_SEED = b"""<?xml version="1.0" encoding="UTF-8"?>
<ssm:ParameterMapping xmlns:ssm="http://ssp-standard.org/SSP1/SystemStructureParameterMapping"
    xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon" version="1.0">
    <ssm:MappingEntry source="gain" target="g.k"><ssc:LinearTransformation factor="4" offset="1"/></ssm:MappingEntry>
    <ssm:MappingEntry source="slope" target="c.slope"/>
</ssm:ParameterMapping>
"""


MAPPING_SEED = b"""\
endpoints:
  plat:
    type: udp
    bind: 127.0.0.1:0
    send_to: 127.0.0.1:9
    receive: {byte_order: big, fields: {seq: I, u: d}}
    send: {byte_order: little, fields: {tick: q, y: d}}
  viz: {type: zenoh}
mappings:
  - {signal: g.u, endpoint: plat, direction: in, field: u, scale: 0.5, stale: {timeout: 0.2, policy: hold}}
  - {signal: "@tick", endpoint: plat, direction: out, field: tick, rate: 5}
  - {signal: g.y, endpoint: plat, direction: out, field: y, rate: 5}
  - {signal: g.y, endpoint: viz, direction: out, rate: 10}
"""


def mapping_case(rnd: random.Random, seed: bytes) -> bytes:
    """An I/O mapping file: mutated YAML, a value replaced by a hostile one, deep nesting, or
    the same as JSON with hostile values."""
    pick = rnd.random()
    if pick < 0.5:
        return mutate(rnd, seed)
    if pick < 0.8:
        spots = list(re.finditer(rb": ([^,{}\n]+)", seed))
        m = rnd.choice(spots)
        return seed[:m.start(1)] + json.dumps(hostile_value(rnd)).encode() + seed[m.end(1):]
    if pick < 0.9:
        depth = rnd.choice([100, 5000, 100000])
        return b"endpoints: " + b"[" * depth + b"]" * depth + b"\nmappings: []\n"
    return json.dumps({"endpoints": {"p": {"type": hostile_value(rnd), "bind": hostile_value(rnd)}},
                       "mappings": [{"signal": hostile_value(rnd), "endpoint": "p", "direction": "in",
                                     "scale": rnd.choice([math_nan(), 1e308, -0.0])}]}).encode()


def tir_case(rnd: random.Random, seed: bytes) -> bytes:
    """A TeimOrbit file: mutated, or a value replaced, or a table of hostile rows."""
    pick = rnd.random()
    if pick < 0.6:
        return mutate(rnd, seed)
    if pick < 0.85:
        lines = seed.split(b"\n")
        k = rnd.randrange(len(lines))
        if b"=" in lines[k]:
            key = lines[k].split(b"=")[0]
            lines[k] = key + b"= " + hostile_value(rnd).encode("utf-8", "surrogatepass")
        return b"\n".join(lines)
    rows = b"\n".join(b" ".join(hostile_value(rnd).encode("utf-8", "surrogatepass") for _ in range(rnd.randint(1, 4)))
                      for _ in range(rnd.randint(1, 20)))
    return seed + b"\n[SHAPE]\n{radial width}\n" + rows + b"\n"


def _hostile_json(rnd: random.Random, depth: int = 0):
    pick = rnd.random()
    if pick < 0.3 or depth > 3:
        return rnd.choice([math_nan(), float("inf"), 1e308, -1e308, 2**70, -2**64, 0, -1, True, None, "",
                           hostile_value(rnd), [], {}])
    if pick < 0.6:
        return [_hostile_json(rnd, depth + 1) for _ in range(rnd.randint(0, 4))]
    return {hostile_value(rnd) if rnd.random() < 0.3 else rnd.choice(["t", "signal", "stat", "min", "max", "from"]):
            _hostile_json(rnd, depth + 1) for _ in range(rnd.randint(0, 4))}


def math_nan() -> float:
    return float("nan")


def json_case(rnd: random.Random, seed: dict) -> bytes:
    """A scenario: one node of a valid one replaced by hostile JSON, or raw mutations, or deep nesting."""
    pick = rnd.random()
    if pick < 0.6:
        doc = json.loads(json.dumps(seed))
        parent, key, node = None, None, doc
        for _ in range(rnd.randint(1, 4)):
            keys = list(node) if isinstance(node, dict) else list(range(len(node))) if isinstance(node, list) else []
            if not keys:
                break
            parent, key = node, rnd.choice(keys)
            node = node[key]
            if rnd.random() < 0.5:
                break
        if parent is None:
            doc = _hostile_json(rnd)
        else:
            parent[key] = _hostile_json(rnd)
        return json.dumps(doc, allow_nan=True).encode()
    if pick < 0.9:
        return mutate(rnd, json.dumps(seed, indent=1).encode())
    depth = rnd.choice([1000, 100000])
    return b'{"initial": ' + b"[" * depth + b"]" * depth + b"}"


def mcap_case(rnd: random.Random, seed: bytes) -> bytes:
    """A recording: flipped bytes (CRCs, lengths, opcodes), cut short, spans duplicated."""
    pick = rnd.random()
    if pick < 0.3:
        return seed[:rnd.randrange(len(seed))]
    buf = bytearray(seed)
    if pick < 0.7:
        for _ in range(rnd.randint(1, 8)):
            i = rnd.randrange(len(buf))
            buf[i] = rnd.randrange(256)
        return bytes(buf)
    if pick < 0.85:  # a length field made huge: 8 bytes of 0xff somewhere after the magic
        i = rnd.randrange(8, max(9, len(buf) - 8))
        buf[i:i + 8] = b"\xff" * 7 + b"\x7f"
        return bytes(buf)
    return mutate(rnd, seed)


#: options of ``rtcosim run`` fuzzed, and the values that would make a legitimate but long run
RUN_OPTIONS = ["--stop-time", "--step", "--rtf", "--every", "--param", "--watchdog", "--cpus", "--signals",
               "--name", "--workers"]


def _float(text: str):
    try:
        return float(text)
    except (ValueError, OverflowError):
        return None


def option_case(rnd: random.Random, params=("c.slope", "g.k")) -> list[str] | None:
    """Option values for ``rtcosim run SYSTEM`` (h=0.1 s, stop 0.5 s); None for a value that asks
    for a long run on purpose (a huge stop time, a tiny step, a slow real-time factor)."""
    opt = rnd.choice(RUN_OPTIONS)
    value = hostile_value(rnd)
    if opt == "--param":
        return ["--param", f"{rnd.choice(params + ('nope.x', ''))}={value}", "--workers", "0", "--no-rtdb"]
    f = _float(value)
    if opt == "--stop-time":
        if value.strip().lower() in ("none", "inf", "infinity", "+inf") or (f is not None and 100 < f < 1e18):
            return None
        return [opt, value, "--workers", "0", "--no-rtdb"]
    if opt == "--step":
        if f is not None and 0 < f < 1e-4 and 0.5 / f < 2**62:
            return None
        return [opt, value, "--workers", "0", "--no-rtdb"]
    if opt == "--rtf":
        if f is not None and 0 < f < 0.5:
            return None
        return ["--realtime", opt, value, "--workers", "0", "--no-rtdb"]
    if opt == "--workers":
        n = _float(value)
        if n is not None and 2 < n:  # more worker processes than a test machine should fork
            return None
        return [opt, value]
    if opt == "--watchdog":
        return [opt, value]
    return [opt, value, "--workers", "0", "--no-rtdb"]


@dataclass
class Outcome:
    argv: list
    code: object
    stderr: str
    seconds: float
    hung: bool = False

    @property
    def internal(self) -> bool:
        return "internal error" in self.stderr or "Traceback" in self.stderr

    def describe(self) -> str:
        args = " ".join(repr(a)[:80] for a in self.argv)
        return f"rtcosim {args}: exit {self.code} in {self.seconds:.1f} s: {self.stderr.strip()[-600:]}"


class _Hang(BaseException):
    pass


def _alarm(signum, frame):
    raise _Hang()


def run_cli(argv, timeout: float = TIME_LIMIT) -> Outcome:
    """``rtcosim ARGV`` in this process (io_clients.cli.main), stdout and stderr captured,
    stopped after ``timeout`` seconds (SIGALRM) and then counted as a hang."""
    from io_clients.cli import main

    argv = [str(a) for a in argv]
    err, out = io.StringIO(), io.StringIO()
    old = signal.signal(signal.SIGALRM, _alarm)
    signal.setitimer(signal.ITIMER_REAL, timeout)
    t0 = time.monotonic()
    hung = False
    try:
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(out):
            try:
                code = main(argv)
            except SystemExit as exc:  # argparse's own usage errors
                code = exc.code
    except _Hang:
        code, hung = None, True
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)
    return Outcome(argv, code, err.getvalue(), time.monotonic() - t0, hung)


def run_subprocess(argv, *, tmpdir, timeout: float = TIME_LIMIT) -> Outcome:
    """The same in a child process (TMPDIR of its own); a hang is a timeout."""
    argv = [str(a) for a in argv]
    env = {**os.environ, "TMPDIR": str(tmpdir), "PYTHONPATH": str(REPO)}
    t0 = time.monotonic()
    try:
        proc = subprocess.run([sys.executable, "-m", "io_clients.cli", *argv], capture_output=True, text=True,
                              env=env, timeout=timeout, errors="replace")
    except subprocess.TimeoutExpired as exc:
        return Outcome(argv, None, str(exc.stderr or ""), time.monotonic() - t0, True)
    return Outcome(argv, proc.returncode, proc.stderr, time.monotonic() - t0)


SSD_SEED_SYSTEM = "hostile"


class Workbench:
    """The valid seeds, built once in ``folder``: a two-FMU system (Counter -> Gain, h=0.1 s,
    stop 0.5 s), a TeimOrbit file, a scenario for the system and a recording of it."""

    def __init__(self, folder: Path, test_fmus: dict):
        from tests.test_cli import component, write_ssd

        self.folder = Path(folder)
        self.folder.mkdir(parents=True, exist_ok=True)
        for name in ("Counter", "Gain"):
            shutil.copy(test_fmus[name], self.folder / f"{name}.fmu")
        self.ssd = write_ssd(self.folder, SSD_SEED_SYSTEM, [component("c", "Counter.fmu"),
                                                            component("g", "Gain.fmu", params={"k": 2.0})],
                             [("c", "ramp", "g", "u")], h=0.1, stop=0.5)
        self.ssd_bytes = self.ssd.read_bytes()
        self.tir_bytes = (REPO / "tests" / "data" / "dataaccess" / "tire_params.tir").read_bytes()
        self.scenario = {"description": "hostile seed", "stop_time": 0.5, "initial": {"g.k": 3.0, "c.slope": 1.0},
                         "expect": [{"signal": "g.y", "stat": "max", "min": -1e9, "max": 1e9},
                                    {"signal": "g.y", "stat": "at", "t": 0.3, "max": 1e9}]}
        self.recording = self.folder / "seed.mcap"
        outcome = run_cli(["run", self.ssd, "--record", self.recording, "--workers", "0", "--no-rtdb"])
        assert outcome.code == 0, outcome.describe()
        self.mcap_bytes = self.recording.read_bytes()
        self._n = 0

    def file(self, suffix: str, data: bytes) -> Path:
        self._n += 1
        path = self.folder / f"case{self._n}{suffix}"
        path.write_bytes(data)
        return path

    # one attempt of each target: (argv, files to remove afterwards); None: a case not to run
    def validate_xml(self, rnd):
        f = self.file(".ssd", xml_case(rnd, self.ssd_bytes))
        return ["validate", f], [f]

    def data_check(self, rnd):
        f = self.file(".tir", tir_case(rnd, self.tir_bytes))
        return ["data", rnd.choice(["check", "show"]), f], [f]

    def run_scenario(self, rnd):
        f = self.file(".json", json_case(rnd, self.scenario))
        return ["run", self.ssd, "--scenario", f, "--workers", "0", "--no-rtdb"], [f]

    def validate_ssv_ssm(self, rnd):
        """The seed system with its parameters from an external .ssv through an .ssm, one of
        the two broken."""
        ssv, ssm = SSV_SEED, SSM_SEED
        if rnd.random() < 0.5:
            ssv = doc_case(rnd, ssv)
        else:
            ssm = doc_case(rnd, ssm)
        fv, fm = self.file(".ssv", ssv), self.file(".ssm", ssm)
        binding = (f'<ssd:ParameterBindings><ssd:ParameterBinding source="{fv.name}"><ssd:ParameterMapping '
                   f'source="{fm.name}"/></ssd:ParameterBinding></ssd:ParameterBindings>').encode()
        at = self.ssd_bytes.index(b"<ssd:Elements>")
        f = self.file(".ssd", self.ssd_bytes[:at] + binding + self.ssd_bytes[at:])
        return ["validate", f], [fv, fm, f]

    def model_description(self, rnd):
        """A copy of the Gain FMU with a broken modelDescription.xml, given bare to info or validate."""
        import zipfile

        f = self.file(".fmu", b"")
        with zipfile.ZipFile(self.folder / "Gain.fmu") as zin, zipfile.ZipFile(f, "w") as zout:
            for info in zin.infolist():
                data = zin.read(info)
                if info.filename == "modelDescription.xml":
                    data = doc_case(rnd, data)
                zout.writestr(info.filename, data)
        return [rnd.choice(["info", "validate"]), f], [f]

    def io_check(self, rnd):
        f = self.file(rnd.choice([".yaml", ".json"]), mapping_case(rnd, MAPPING_SEED))
        return ["io", "check", f], [f]

    def rec_info(self, rnd):
        f = self.file(".mcap", mcap_case(rnd, self.mcap_bytes))
        return ["rec", "info", f, "--signals"], [f]

    def run_options(self, rnd):
        opts = option_case(rnd)
        if opts is None:
            return None
        if "--no-rtdb" not in opts and "--name" not in opts:  # published: a name no other run uses
            opts += ["--name", f"hostile-{os.getpid()}-{self._n}"]
            self._n += 1
        return ["run", self.ssd, *opts], []

    TARGETS = ("validate_xml", "validate_ssv_ssm", "model_description", "io_check", "data_check", "run_scenario", "rec_info",
               "run_options")


def leftovers(tmpdir) -> list[str]:
    """rtcosim temporary folders and files left in ``tmpdir``."""
    return sorted(p for p in os.listdir(tmpdir) if p.startswith(("rtcosim-", ".rtcosim-")))


@contextlib.contextmanager
def private_tmpdir(folder):
    """tempfile's folder set to ``folder`` for this process (in-process leak counting)."""
    old_env, old = os.environ.get("TMPDIR"), tempfile.tempdir
    os.environ["TMPDIR"] = str(folder)
    tempfile.tempdir = str(folder)
    try:
        yield Path(folder)
    finally:
        tempfile.tempdir = old
        if old_env is None:
            os.environ.pop("TMPDIR", None)
        else:
            os.environ["TMPDIR"] = old_env
