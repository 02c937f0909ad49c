"""``rtcosim ssp new``: an SSP 2.0 archive from FMUs, read back by our reader, validated and run.

The FMUs are the compiled test FMUs with their model descriptions edited (variables renamed,
units added), re-zipped: the library only knows value references, so they run as before."""
from __future__ import annotations

import re
import zipfile
from pathlib import Path

import pytest
from lxml import etree

from tests.test_bad_fmus import one_line_error, rezip
from tests.test_cli import read_csv, rtcosim

KMH = '<Unit name="km/h"><BaseUnit m="1" s="-1" factor="0.2777777777777778"/></Unit>'
MS = '<Unit name="m/s"><BaseUnit m="1" s="-1"/></Unit>'
NS = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
      "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon"}


def variant(src: Path, dst: Path, renames: dict, units: dict, defs: list[str]) -> Path:
    """The FMU ``src`` with variables renamed, units put on variables (by the new name) and
    UnitDefinitions added to its model description."""
    def edit(md):
        for old, new in renames.items():
            md = md.replace(f'name="{old}"', f'name="{new}"')
        for var, unit in units.items():
            md = re.sub(rf'(name="{re.escape(var)}"[^>]*>\s*<Real)', rf'\1 unit="{unit}"', md)
        if defs:
            md = md.replace("<LogCategories>", f"<UnitDefinitions>{''.join(defs)}</UnitDefinitions>\n  <LogCategories>")
        return md

    return rezip(src, dst, edit_md=edit)


@pytest.fixture
def fmus(tmp_path, test_fmus):
    """sensor: y renamed speed [km/h] (= k*u, k = 2); integ: u renamed speed [m/s], x [m];
    other: a second output named speed; counter: Integer output 'count'; gauge: Real input 'count'."""
    return {
        "sensor": variant(test_fmus["Gain"], tmp_path / "sensor.fmu", {"y": "speed"}, {"speed": "km/h"}, [KMH]),
        "integ": variant(test_fmus["Integrator"], tmp_path / "integ.fmu", {"u": "speed"}, {"speed": "m/s"}, [MS]),
        "other": variant(test_fmus["Gain"], tmp_path / "other.fmu", {"y": "speed"}, {"speed": "m/s"}, [MS]),
        "counter": Path(test_fmus["Counter"]),
        "gauge": variant(test_fmus["Gain"], tmp_path / "gauge.fmu", {"u": "count"}, {}, []),
    }


def ssd_of(path: Path):
    with zipfile.ZipFile(path) as zf:
        return etree.fromstring(zf.read("SystemStructure.ssd")), zf.namelist()


def test_new_ssp_connects_by_name_converts_units_and_runs(tmp_path, fmus):
    target = tmp_path / "drive.ssp"
    proc = rtcosim("ssp", "new", target, fmus["sensor"], fmus["integ"], "--connect", "auto")
    assert proc.returncode == 0, proc.stderr
    assert "connect sensor.speed -> integ.speed" in proc.stdout
    root, members = ssd_of(target)
    assert root.get("version") == "2.0"
    assert sorted(members) == ["SystemStructure.ssd", "resources/integ.fmu", "resources/sensor.fmu"]
    # every connector, with its SSP 2.0 type and unit
    conns = {(c.getparent().getparent().get("name"), c.get("name")): (c.get("kind"), etree.QName(c[0]).localname,
                                                                     c[0].get("unit"))
             for c in root.iterfind(".//ssd:Connector", NS)}
    assert conns == {("sensor", "u"): ("input", "Float64", None), ("sensor", "k"): ("parameter", "Float64", None),
                     ("sensor", "speed"): ("output", "Float64", "km/h"),
                     ("integ", "speed"): ("input", "Float64", "m/s"), ("integ", "x0"): ("parameter", "Float64", None),
                     ("integ", "x"): ("output", "Float64", None)}
    units = {u.get("name"): dict(u[0].attrib) for u in root.iterfind("ssd:Units/ssc:Unit", NS)}
    assert units["m/s"] == {"m": "1", "s": "-1"}
    assert units["km/h"]["m"] == "1" and float(units["km/h"]["factor"]) == pytest.approx(1 / 3.6)
    (con,) = root.iterfind(".//ssd:Connection", NS)
    assert (con.get("startElement"), con.get("startConnector"), con.get("endElement"), con.get("endConnector")) == \
        ("sensor", "speed", "integ", "speed")
    de = root.find("ssd:DefaultExperiment", NS)
    assert float(de.get("startTime")) == 0.0 and float(de.get("stopTime")) == 1.0  # the FMUs' own
    assert rtcosim("validate", target).returncode == 0
    # the run: speed = k*u = 2*18 = 36 km/h = 10 m/s into the integrator: x(t) = 10 t
    out = tmp_path / "out.csv"
    run = rtcosim("run", target, "--param", "sensor.u=18", "--out", out, "--step", "0.01", "--no-rtdb",
                  "--workers", "0")
    assert run.returncode == 0, run.stderr
    rows = read_csv(out)
    assert float(rows[-1]["time"]) == pytest.approx(1.0)
    assert float(rows[-1]["integ.speed"]) == pytest.approx(10.0, rel=1e-12)
    assert float(rows[-1]["integ.x"]) == pytest.approx(10.0, rel=1e-9)


def test_ambiguous_and_mismatched_names_are_reported_not_connected(tmp_path, fmus):
    target = tmp_path / "amb.ssp"
    proc = rtcosim("ssp", "new", target, fmus["sensor"], fmus["other"], fmus["integ"], fmus["counter"], fmus["gauge"],
                   "--connect", "auto")
    assert proc.returncode == 0, proc.stderr
    assert "left unconnected: integ.speed: ambiguous, outputs sensor.speed, other.speed match" in proc.stdout
    assert "left unconnected: gauge.count: not connected to Counter.count (Integer output, Real input)" in proc.stdout
    root, _ = ssd_of(target)
    assert root.find(".//ssd:Connections", NS) is None
    assert rtcosim("validate", target).returncode == 0


def test_without_connect_auto_nothing_is_connected(tmp_path, fmus):
    target = tmp_path / "plain.ssp"
    assert rtcosim("ssp", "new", target, f"s1={fmus['sensor']}", f"s2={fmus['sensor']}").returncode == 0
    root, members = ssd_of(target)
    assert [c.get("name") for c in root.iterfind(".//ssd:Component", NS)] == ["s1", "s2"]
    assert {c.get("source") for c in root.iterfind(".//ssd:Component", NS)} == {"resources/sensor.fmu"}
    assert members.count("resources/sensor.fmu") == 1
    assert root.find(".//ssd:Connections", NS) is None


def test_refuses_to_overwrite_and_writes_atomically(tmp_path, fmus):
    target = tmp_path / "x.ssp"
    target.write_bytes(b"keep me")
    line = one_line_error(rtcosim("ssp", "new", target, fmus["sensor"]))
    assert "x.ssp exists; give --force" in line and target.read_bytes() == b"keep me"
    assert rtcosim("ssp", "new", target, fmus["sensor"], "--force").returncode == 0
    assert zipfile.is_zipfile(target)
    assert sorted(p.name for p in tmp_path.iterdir() if "x.ssp" in p.name) == ["x.ssp"]  # no temp file left


@pytest.mark.parametrize("args,expect", [
    (("nofmu.ssp", "missing.fmu"), "missing.fmu: FMU file not found"),
    (("bad.txt", "{sensor}"), "bad.txt: name the SSP archive with the extension .ssp"),
    (("y.ssp", "{sensor}", "--connect", "maybe"), "invalid choice"),
    (("nodir/y.ssp", "{sensor}"), "nodir"),
    (("z.ssp", "a={sensor}", "a={integ}"), "component name 'a' is taken"),
])
def test_bad_arguments_are_one_line(tmp_path, fmus, args, expect):
    args = [a.format(**{k: str(v) for k, v in fmus.items()}) for a in args]
    args = [str(tmp_path / a) if a.endswith((".ssp", ".txt")) else a for a in args]
    proc = rtcosim("ssp", "new", *args, cwd=tmp_path)
    assert proc.returncode != 0 and expect in proc.stderr
    if "invalid choice" not in expect:
        one_line_error(proc)
    assert not any(p.suffix == ".ssp" for p in tmp_path.iterdir())


def test_a_bad_fmu_is_refused_before_anything_is_written(tmp_path, fmus):
    bad = rezip(fmus["sensor"], tmp_path / "noiface.fmu", edit_md=lambda md: re.sub(r"<CoSimulation[^>]*/>", "", md))
    line = one_line_error(rtcosim("ssp", "new", tmp_path / "n.ssp", fmus["sensor"], bad))
    assert "noiface.fmu" in line and not (tmp_path / "n.ssp").exists()
