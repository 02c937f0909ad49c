"""The rtcosim command line end to end: real SSD files, real FMUs, real processes.

Every error case checks the user's view: exit code not 0, one line per problem that
names the file/element/FMU, and never a Python traceback.
"""
from __future__ import annotations

import csv
import itertools
import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from tests.conftest import SHARED

SSD_HEAD = """<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"
  xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon"
  xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" version="1.0" name="{name}">
  <ssd:System name="{name}">
"""
SSD_TAIL = """    <ssd:Annotations><ssc:Annotation type="org.rtcosim"><rt:Simulation xmlns:rt="urn:rtcosim:ssp:1" baseStep="{h}"/></ssc:Annotation></ssd:Annotations>
  </ssd:System>
  <ssd:DefaultExperiment startTime="0" stopTime="{stop}"/>
</ssd:SystemStructureDescription>
"""


# the connectors each test FMU offers (SSP declares an element's connectors in the SSD)
CONNECTORS = {"Counter.fmu": [("count", "output", "Integer"), ("ramp", "output", "Real"), ("t_end", "output", "Real")],
              "Integrator.fmu": [("u", "input", "Real"), ("x", "output", "Real")],
              "Gain.fmu": [("u", "input", "Real"), ("y", "output", "Real")],
              "Loop.fmu": [("u", "input", "Real"), ("y", "output", "Real")],
              "Feedthrough.fmu": [("String_in", "input", "String"), ("String_out", "output", "String")]}


def component(name, source, *, rate=None, params=None):
    conns = "".join(f'<ssd:Connector name="{n}" kind="{k}"><ssc:{t}/></ssd:Connector>'
                    for n, k, t in CONNECTORS.get(source, []))
    conns = f"<ssd:Connectors>{conns}</ssd:Connectors>" if conns else ""
    ann = ""
    if rate:
        ann = (f'<ssd:Annotations><ssc:Annotation type="org.rtcosim"><rt:Component xmlns:rt="urn:rtcosim:ssp:1" '
               f'rate="{rate}"/></ssc:Annotation></ssd:Annotations>')
    pb = parameter_bindings(params)
    return f'      <ssd:Component name="{name}" source="{source}">{conns}{pb}{ann}</ssd:Component>\n'


def parameter_bindings(params: dict | None) -> str:
    """A component's <ssd:ParameterBindings> with one inline parameter set of Real ``params``
    ({name: value}); "" for none."""
    if not params:
        return ""
    ps = "".join(f'<ssv:Parameter name="{k}"><ssv:Real value="{v}"/></ssv:Parameter>' for k, v in params.items())
    return (f'<ssd:ParameterBindings><ssd:ParameterBinding><ssd:ParameterValues><ssv:ParameterSet version="1.0" '
            f'name="p"><ssv:Parameters>{ps}</ssv:Parameters></ssv:ParameterSet></ssd:ParameterValues>'
            f'</ssd:ParameterBinding></ssd:ParameterBindings>')


def write_ssd(folder: Path, name: str, components: list[str], connections: list[tuple], *, h=0.1, stop=1.2) -> Path:
    cons = "".join(f'      <ssd:Connection startElement="{a}" startConnector="{b}" endElement="{c}" endConnector="{d}"/>\n'
                   for a, b, c, d in connections)
    text = (SSD_HEAD.format(name=name) + "    <ssd:Elements>\n" + "".join(components) + "    </ssd:Elements>\n"
            + (f"    <ssd:Connections>\n{cons}    </ssd:Connections>\n" if connections else "")
            + SSD_TAIL.format(h=h, stop=stop))
    path = folder / f"{name}.ssd"
    path.write_text(text)
    return path


_RUN_NAMES = itertools.count()


def run_name(prefix: str = "t") -> str:
    """A database name no other process on this machine uses (other test runs, live systems)."""
    return f"{prefix}-{os.getpid()}-{next(_RUN_NAMES)}"


def rtcosim(*args, cwd=None, tmpdir=None):
    """``rtcosim ARGS...`` in a child process. A ``run`` that publishes and names no database
    gets a name of its own (``run_name``): the system's name may be in use by another run of
    this machine. ``tmpdir``: the child's TMPDIR (where its temporary folders go)."""
    args = [str(a) for a in args]
    if args[:1] == ["run"] and "--name" not in args and "--no-rtdb" not in args:
        args += ["--name", run_name()]
    env = {**os.environ, "TMPDIR": str(tmpdir)} if tmpdir is not None else None
    proc = subprocess.run([sys.executable, "-m", "io_clients.cli", *args], capture_output=True, text=True,
                          cwd=cwd, env=env, timeout=120)
    assert "Traceback" not in proc.stderr, proc.stderr
    return proc


@pytest.fixture
def fmu_dir(tmp_path, test_fmus):
    for name in ("Counter", "Integrator", "Gain", "Faulty", "Faulty3", "Loop"):
        shutil.copy(test_fmus[name], tmp_path / f"{name}.fmu")
    return tmp_path


def read_csv(path):
    with open(path, newline="") as fh:
        rows = list(csv.DictReader(fh))
    return rows


def test_run_multirate_system_writes_every_tick(fmu_dir):
    ssd = write_ssd(fmu_dir, "multirate", [component("ramp", "Counter.fmu", params={"slope": 1.0}),
                                           component("int", "Integrator.fmu", rate=3)],
                    [("ramp", "ramp", "int", "u")])
    out = fmu_dir / "out.csv"
    proc = rtcosim("run", ssd, "--out", out)
    assert proc.returncode == 0, proc.stderr
    rows = read_csv(out)
    assert [float(r["time"]) for r in rows] == pytest.approx([m * 0.1 for m in range(13)])
    assert list(rows[0].keys())[0] == "time" and "int.x" in rows[0] and "ramp.ramp" in rows[0]
    # hand calculation (see test_engine): x holds 0 until tick 6, then 0.09; 0.27 from tick 9; 0.54 at 12
    x = [float(r["int.x"]) for r in rows]
    assert x == pytest.approx([0] * 6 + [0.09] * 3 + [0.27] * 3 + [0.54], abs=1e-12)


def test_param_on_the_command_line_wins_over_the_file(fmu_dir):
    ssd = write_ssd(fmu_dir, "gain", [component("src", "Counter.fmu"), component("g", "Gain.fmu", params={"k": 2.0})],
                    [("src", "ramp", "g", "u")], h=0.5, stop=1.0)
    out = fmu_dir / "g.csv"
    assert rtcosim("run", ssd, "--param", "g.k=10", "--out", out).returncode == 0
    rows = read_csv(out)
    # g steps at tick 1 reading ramp(1) = 0.5 and commits 10 * 0.5 at tick 2
    assert float(rows[-1]["g.y"]) == pytest.approx(5.0)


def test_info_lists_components_rates_and_signals(fmu_dir):
    ssd = write_ssd(fmu_dir, "info", [component("ramp", "Counter.fmu"), component("int", "Integrator.fmu", rate=3)],
                    [("ramp", "ramp", "int", "u")])
    proc = rtcosim("info", ssd)
    assert proc.returncode == 0, proc.stderr
    assert "int" in proc.stdout and "Integrator" in proc.stdout and "ramp.ramp -> int.u" in proc.stdout
    line = next(l for l in proc.stdout.splitlines() if l.strip().startswith("int "))
    assert " 3 " in line and "0.3" in line  # rate 3 at base step 0.1


def test_validate_reports_every_problem_at_once(fmu_dir):
    ssd = write_ssd(fmu_dir, "bad", [component("g", "Gain.fmu"), component("i", "Integrator.fmu"),
                                     component("c", "Counter.fmu")],
                    [("g", "nope", "i", "u"), ("g", "y", "i", "u"), ("c", "ramp", "i", "u")])
    proc = rtcosim("validate", ssd)
    assert proc.returncode == 2
    lines = [l for l in proc.stderr.splitlines() if l.startswith("error:")]
    assert len(lines) >= 2
    assert any("nope" in l for l in lines) and any("driven by" in l for l in lines)
    assert all("bad.ssd" in l for l in lines)


def test_missing_fmu_is_one_line_naming_component_and_path(fmu_dir):
    ssd = write_ssd(fmu_dir, "missing", [component("ghost", "Nowhere.fmu")], [])
    proc = rtcosim("run", ssd)
    assert proc.returncode != 0
    assert "ghost" in proc.stderr and "Nowhere.fmu" in proc.stderr
    assert len(proc.stderr.strip().splitlines()) <= 2


def test_fmu_without_a_binary_for_this_platform_lists_what_it_has(fmu_dir, tmp_path):
    src = fmu_dir / "Gain.fmu"
    win = fmu_dir / "GainWin.fmu"
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(win, "w") as zout:
        for item in zin.infolist():
            data = zin.read(item)
            name = item.filename.replace("binaries/linux64/", "binaries/win64/").replace(".so", ".dll")
            zout.writestr(name, data)
    ssd = write_ssd(fmu_dir, "win", [component("g", "GainWin.fmu")], [])
    for cmd in ("validate", "run"):  # found before anything is loaded: a problem of the files (exit 2)
        proc = rtcosim(cmd, ssd)
        assert proc.returncode == 2
        assert "has binaries for win64; this machine is linux64" in proc.stderr


def test_failing_fmu_stops_the_run_and_keeps_results(fmu_dir):
    ssd = write_ssd(fmu_dir, "fail", [component("f", "Faulty.fmu", params={"fail_at": 0.5}),
                                      component("c", "Counter.fmu")], [], h=0.1, stop=1.0)
    out = fmu_dir / "fail.csv"
    proc = rtcosim("run", ssd, "--param", "f.mode=1", "--out", out)
    assert proc.returncode == 3
    err = [l for l in proc.stderr.splitlines() if l.startswith("error:")]
    assert len(err) == 1 and "'f'" in err[0] and "fmi2Error" in err[0] and "t=0.5" in err[0]
    rows = read_csv(out)  # everything up to the failing tick is kept
    assert float(rows[-1]["time"]) == pytest.approx(0.5) and len(rows) == 6
    assert not [p for p in os.listdir(fmu_dir) if p.endswith(".part")]


def test_fmu_asking_to_end_the_simulation_is_a_clean_end(fmu_dir):
    ssd = write_ssd(fmu_dir, "term", [component("f", "Faulty3.fmu", params={"fail_at": 0.3})], [], h=0.1, stop=1.0)
    proc = rtcosim("run", ssd, "--param", "f.mode=4")
    assert proc.returncode == 0, proc.stderr
    # Faulty3 completes the step from 0.3 (lastSuccessfulTime 0.4): the step is kept
    assert "asked to end the simulation" in proc.stdout and "t=0.4" in proc.stdout


def test_loop_that_does_not_settle_names_the_loop(fmu_dir):
    ssd = write_ssd(fmu_dir, "loop", [component("a", "Loop.fmu", params={"a": 1.0}),
                                      component("b", "Loop.fmu", params={"a": 1.0})],
                    [("a", "y", "b", "u"), ("b", "y", "a", "u")])
    proc = rtcosim("run", ssd)
    assert proc.returncode == 4
    assert "did not settle" in proc.stderr and "a.y -> b.u" in proc.stderr


def test_bad_param_value_and_unknown_param(fmu_dir):
    ssd = write_ssd(fmu_dir, "p", [component("g", "Gain.fmu")], [])
    proc = rtcosim("run", ssd, "--param", "g.k=abc", "--param", "g.zz=1", "--param", "nocomp.k=1")
    assert proc.returncode == 2
    assert "g.k" in proc.stderr and "zz" in proc.stderr and "nocomp" in proc.stderr


@pytest.mark.skipif(not (SHARED / "fmus" / "quarter_truck").exists(), reason="../shared is absent")
def test_quarter_truck_runs_from_its_osp_system_structure(tmp_path):
    out = tmp_path / "qt.csv"
    proc = rtcosim("run", SHARED / "fmus" / "quarter_truck" / "OspSystemStructure.xml", "--stop-time", "0.5",
                   "--out", out)
    assert proc.returncode == 0, proc.stderr
    rows = read_csv(out)
    assert len(rows) == 5001  # base step 1e-4 s from the file
    for r in rows[::97]:
        # each input is fed from its source's value committed at the same tick
        assert r["wheel.in_vel"] == r["chassis.velocity"]
        assert r["chassis.force"] == r["wheel.out_spring_damper_f"]
    # the wheel (40 kg) and chassis (400 kg) sag under gravity: the chassis moves
    assert any(float(r["chassis.position"]) != 0.0 for r in rows)


def test_bad_outputs_and_options_are_one_line_errors(fmu_dir):
    ssd = write_ssd(fmu_dir, "outs", [component("c", "Counter.fmu")], [])
    cases = [(["--out", fmu_dir / "missing" / "x.csv"], "does not exist"),
             (["--step", "0"], "base step must be a positive"),
             (["--signals", "nomatch*", "--out", fmu_dir / "x.csv"], "no signal of system 'outs' matches"),
             (["--workers", "-1"], "--workers -1"),
             (["--scenario", fmu_dir / "nope.json"], "scenario file not found")]
    for extra, words in cases:
        proc = rtcosim("run", ssd, *extra)
        assert proc.returncode != 0, extra
        errors = [line for line in proc.stderr.splitlines() if line.startswith("error:")]
        assert len(errors) == 1 and words in errors[0], (extra, proc.stderr)
    assert not (fmu_dir / "x.csv").exists()  # nothing half-written
