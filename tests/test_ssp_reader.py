"""Tests of the SSP / OSP system-description reader (orchestrator.ssp).

The system descriptions are hand-written text files under tests/data/ssp/; expected values
come from those files. FMUs are placeholders made here (the reader only checks that the FMU
file exists), except for the OSP tests, which pack a real modelDescription.xml because
libcosim takes the connection direction from it.
"""
from __future__ import annotations

import os
import re
import shutil
import stat
import tempfile
import zipfile
from pathlib import Path

import pytest

from orchestrator.errors import ConfigError, ValidationError
from orchestrator.ssp import archive, conversion, load_system, open_system
from orchestrator.ssp.model import SystemStructure, Transformation
from tests.conftest import SHARED

DATA = Path(__file__).parent / "data" / "ssp"
QUARTER_TRUCK = SHARED / "fmus" / "quarter_truck"


# --------------------------------------------------------------------------- helpers

def stage(tmp_path: Path, *names: str, fmus: tuple[str, ...] = ()) -> Path:
    """Copy data files/folders into tmp_path and create placeholder FMUs there."""
    for name in names:
        src = DATA / name
        if src.is_dir():
            shutil.copytree(src, tmp_path, dirs_exist_ok=True)
        else:
            shutil.copy(src, tmp_path / src.name)
    for f in fmus:
        p = tmp_path / f
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_bytes(b"placeholder FMU")
    return tmp_path


def line_of(path: Path, marker: str) -> int:
    for i, line in enumerate(path.read_text().splitlines(), 1):
        if marker in line:
            return i
    raise AssertionError(f"{marker!r} not in {path}")


def effective(params) -> dict[str, object]:
    """Apply parameters in order: the last value for a name wins."""
    out: dict[str, object] = {}
    for p in params:
        out[p.name] = p.value
    return out


def problems_of(path: Path | str) -> list[str]:
    with pytest.raises(ValidationError) as ei:
        load_system(path)
    assert isinstance(ei.value, ConfigError)
    return ei.value.problems


PROBLEM_LINE = re.compile(r"^[^\s].*?:\d+: \S[^;]*: .+; .+$")


def conn(system: SystemStructure, end_element: str, end_connector: str):
    found = [c for c in system.connections if (c.end_element, c.end_connector) == (end_element, end_connector)]
    assert len(found) == 1, found
    return found[0]


# --------------------------------------------------------------------------- SSP 1.0

BASIC_FMUS = ("resources/engine.fmu", "resources/vehicle.fmu", "resources/controller.fmu")


def test_ssp1_basic(tmp_path, monkeypatch):
    stage(tmp_path, "ssp1_basic.ssd", fmus=BASIC_FMUS)
    monkeypatch.chdir(tmp_path)
    s = load_system("ssp1_basic.ssd")
    assert s.name == "basic_bench" and s.ssp_version == "1.0" and s.file == "ssp1_basic.ssd"
    assert [c.name for c in s.components] == ["engine", "vehicle", "controller"]
    engine = s.component("engine")
    assert engine.source == str(tmp_path / "resources" / "engine.fmu") and os.path.isabs(engine.source)
    assert engine.where == "ssp1_basic.ssd:15"
    assert [(c.name, c.kind, c.type, c.unit) for c in engine.connectors] == [
        ("throttle", "input", "Real", None), ("on", "input", "Boolean", None), ("torque", "output", "Real", "N.m")]
    vehicle = s.component("vehicle")
    assert (vehicle.rate, vehicle.worker, vehicle.step_size) == (2, 1, None)
    mode = [c for c in vehicle.connectors if c.name == "mode"][0]
    assert (mode.type, mode.enumeration) == ("Enumeration", "Mode")
    assert [(c.name, c.type) for c in s.component("controller").connectors][-2:] == [("status", "String"),
                                                                                     ("raw", "Binary")]
    # root connectors
    assert [(c.name, c.kind, c.unit) for c in s.connectors] == [("throttle", "input", None), ("speed", "output", "km/h")]
    # connections and every transformation kind
    assert conn(s, "engine", "throttle").start_element == "" and conn(s, "engine", "throttle").transformation is None
    assert conn(s, "vehicle", "torque").transformation == Transformation("linear", factor=0.9, offset=0.5)
    speed = conn(s, "", "speed")
    assert (speed.start_element, speed.start_connector) == ("vehicle", "v")
    assert speed.transformation == Transformation("linear", factor=3.6) and speed.suppress_unit_conversion
    assert conn(s, "engine", "on").transformation == Transformation("boolean_map",
                                                                    mapping=((True, False), (False, True)))
    assert conn(s, "vehicle", "gear").transformation == Transformation("integer_map", mapping=((1, 10), (2, 20)))
    assert conn(s, "vehicle", "mode").transformation == Transformation("enumeration_map", mapping=(("eco", "sport"),))
    assert len(s.connections) == 6
    # units (SSD and inline SSV), enumerations, experiment, annotation
    km_h = s.unit("km/h")
    assert km_h.dim == (0, 1, -1, 0, 0, 0, 0, 0) and km_h.factor == pytest.approx(1 / 3.6)
    assert s.unit("degC").offset == 273.15 and s.unit("kg.m2").exponent("m") == 2
    assert conversion(s.unit("km/h"), s.unit("m/s")) == pytest.approx((1 / 3.6, 0.0))
    assert s.enumeration("Mode").items == (("eco", 1), ("sport", 2))
    assert (s.start_time, s.stop_time, s.base_step) == (0.5, 10.0, 0.001)
    # inline parameters converted to Python values
    values = {p.name: (p.type, p.value, p.unit) for p in engine.parameters}
    assert values == {"inertia": ("Real", 0.2, "kg.m2"), "cylinders": ("Integer", 4, None),
                      "label": ("String", "V4 test", None), "turbo": ("Boolean", True, None),
                      "mode": ("Enumeration", "eco", None), "blob": ("Binary", b"\xca\xfe\x01", None)}
    inertia_line = line_of(tmp_path / "ssp1_basic.ssd", 'name="inertia"')
    assert engine.parameters[0].where == f"ssp1_basic.ssd:{inertia_line}"
    assert s.warnings == ()


# --------------------------------------------------------------------------- SSP 2.0

def test_ssp2_with_osp_annotations_and_referenced_ssd(tmp_path):
    stage(tmp_path, "ssp2_basic.ssd", "filter_sub.ssd", fmus=("fmus/sensor.fmu", "fmus/logger.fmu",
                                                              "fmus/lowpass.fmu"))
    s = load_system(tmp_path / "ssp2_basic.ssd")
    assert s.ssp_version == "2.0" and s.name == "v2_bench"
    assert [c.name for c in s.components] == ["sensor", "logger", "filter.lowpass"]
    sensor = s.component("sensor")
    assert sensor.step_size == 0.02  # osp:StepSizeHint
    assert [(c.name, c.kind, c.type, c.unit) for c in sensor.connectors] == [
        ("value", "output", "Real", "bar"), ("count", "output", "Integer", None),
        ("rate_hz", "structuralParameter", "Integer", None)]
    assert effective(sensor.parameters) == {"gain": 1.5, "rate_hz": 200}
    # written input-first: the connector kinds decide the direction
    p = conn(s, "logger", "p")
    assert (p.start_element, p.start_connector) == ("sensor", "value")
    assert p.transformation == Transformation("linear", factor=100000.0) and p.suppress_unit_conversion
    # through the referenced system's connector to the FMU inside it
    x = conn(s, "filter.lowpass", "u")
    assert (x.start_element, x.start_connector) == ("sensor", "value")
    # the component's own binding comes after the referenced system's binding, so it wins
    lowpass = s.component("filter.lowpass")
    assert [(q.name, q.value) for q in lowpass.parameters] == [("tau", 0.1), ("order", 2), ("tau", 0.3)]
    assert effective(lowpass.parameters) == {"tau": 0.3, "order": 2}
    assert s.base_step == 0.01 and (s.start_time, s.stop_time) == (0.0, 2.0)


# --------------------------------------------------------------------------- nested systems

def test_nested_flattening_composes_linear_transformations(tmp_path):
    stage(tmp_path, "nested.ssd", fmus=("a.fmu", "b.fmu", "c.fmu", "d.fmu"))
    s = load_system(tmp_path / "nested.ssd")
    assert [c.name for c in s.components] == ["A", "sub.B", "sub.inner.C", "D"]
    to_b = conn(s, "sub.B", "u")
    assert (to_b.start_element, to_b.start_connector) == ("A", "y")
    assert to_b.transformation.kind == "linear"
    assert (to_b.transformation.factor, to_b.transformation.offset) == pytest.approx((6.0, 3.0))  # 3*(2x+1)
    to_c = conn(s, "sub.inner.C", "v")
    assert (to_c.start_element, to_c.start_connector) == ("A", "y")
    assert (to_c.transformation.factor, to_c.transformation.offset) == pytest.approx((1.0, -0.5))  # (2x+1)/2-1
    d = conn(s, "D", "u")  # sub.B.y -> sub.y (written end-to-start) -> D.u
    assert (d.start_element, d.start_connector, d.transformation) == ("sub.B", "y", None)
    out = conn(s, "", "out")
    assert (out.start_element, out.start_connector) == ("D", "y")
    assert len(s.connections) == 4
    assert not any(c.start_element == "sub" or c.end_element == "sub" for c in s.connections)
    # a root binding on the nested system connector sub.gain reaches sub.B.k through the connection
    assert effective(s.component("sub.B").parameters) == {"k": 5.0}
    assert effective(s.component("sub.inner.C").parameters) == {"k": 7.0}
    assert s.warnings == ()


# --------------------------------------------------------------------------- parameters

def test_parameter_precedence_external_ssv_ssm_and_data_bindings(tmp_path):
    stage(tmp_path, "params", fmus=("plant.fmu", "tire.fmu"))
    s = load_system(tmp_path / "params.ssd")
    plant = s.component("plant")
    # component bindings first (later wins), then the system's bindings (over the component's)
    assert [(p.name, p.value) for p in plant.parameters] == [
        ("mass", 1.0), ("damping", 0.1), ("mass", 2.0),  # component level, in order
        ("mass", 3.0), ("k", 100.0), ("on", False),  # plant.ssv with prefix 'plant.'
        ("k", 200.0), ("gear", 3),  # raw.ssv through raw_to_plant.ssm (x4, 2->3); 'Unused' dropped
        ("T_ambient", 20.0)]  # inline values with inline mapping
    assert effective(plant.parameters) == {"mass": 3.0, "damping": 0.1, "k": 200.0, "on": False, "gear": 3,
                                           "T_ambient": 20.0}
    units = {p.name: p.unit for p in plant.parameters}
    assert units["T_ambient"] == "degC" and [p.unit for p in plant.parameters if p.name == "mass"] == [None, None, "g"]
    assert s.unit("g").factor == 0.001  # unit of the external .ssv joins the table
    assert plant.parameters[3].where == f"{tmp_path / 'plant.ssv'}:5"
    # root connector value
    assert [(p.name, p.value) for p in s.system_parameters] == [("amplitude", 0.75)]
    # data-file bindings are recorded, not read
    tire = s.component("tire")
    assert tire.parameters == ()
    tir = str(tmp_path / "data" / "tire.tir")
    assert [(b.source, b.mime_type, b.prefix) for b in tire.data_bindings] == [
        (tir, "application/x-teimorbit", ""),  # the component's own binding
        (tir, "application/x-teimorbit", "")]  # the system binding with prefix 'tire.'
    assert tire.data_bindings[0].mapping == (("UNLOADED_RADIUS", "r0", Transformation("linear", factor=1000.0)),)
    assert [(b.source, b.mime_type, b.prefix) for b in s.data_bindings] == [
        (str(tmp_path / "data" / "road.json"), "application/json", "road.")]
    # a name that matches nothing is ignored (SSP), with a warning
    assert len(s.warnings) == 1 and "nobody.x" in s.warnings[0]
    assert s.warnings[0].startswith(f"{tmp_path / 'params.ssd'}:{line_of(tmp_path / 'params.ssd', 'nobody.x')}: ")


# --------------------------------------------------------------------------- archives

def make_archive(path: Path, files: dict[str, bytes | str]) -> Path:
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as zf:
        for name, data in files.items():
            zf.writestr(name, data)
    return path


def basic_archive(tmp_path: Path) -> Path:
    files: dict[str, bytes | str] = {"SystemStructure.ssd": (DATA / "ssp1_basic.ssd").read_text()}
    files.update({f: b"placeholder FMU" for f in BASIC_FMUS})
    return make_archive(tmp_path / "basic.ssp", files)


def test_archive_load_and_cleanup(tmp_path):
    ssp = basic_archive(tmp_path)
    before = archive.live_dirs()
    s = load_system(ssp)
    new = archive.live_dirs() - before
    assert len(new) == 1
    folder = next(iter(new))
    engine = s.component("engine")
    assert engine.source == os.path.join(folder, "resources", "engine.fmu") and os.path.isfile(engine.source)
    assert engine.where == f"{ssp}!SystemStructure.ssd:15"
    assert conn(s, "vehicle", "torque").transformation == Transformation("linear", factor=0.9, offset=0.5)
    archive._remove_all_at_exit()  # what atexit does
    assert not os.path.exists(folder) and archive.live_dirs() == frozenset()

    with open_system(ssp) as s2:
        folder2 = os.path.dirname(os.path.dirname(s2.component("vehicle").source))
        assert os.path.isdir(folder2) and folder2 in archive.live_dirs()
    assert not os.path.exists(folder2) and folder2 not in archive.live_dirs()


def test_archive_with_external_files(tmp_path):
    files: dict[str, bytes | str] = {}
    for p in (DATA / "params").rglob("*"):
        if p.is_file():
            name = p.relative_to(DATA / "params").as_posix()
            files["SystemStructure.ssd" if name == "params.ssd" else name] = p.read_bytes()
    files["plant.fmu"] = files["tire.fmu"] = b"placeholder"
    ssp = make_archive(tmp_path / "params.ssp", files)
    with open_system(ssp) as s:
        assert effective(s.component("plant").parameters)["k"] == 200.0
        assert s.component("plant").parameters[3].where == f"{ssp}!plant.ssv:5"
        assert os.path.isfile(s.component("tire").data_bindings[0].source)


@pytest.mark.parametrize("member, why", [
    ("../evil.txt", "outside the archive"),
    ("resources/../../evil.txt", "outside the archive"),
    ("{tmp}/rtcosim-evil.txt", "absolute path"),
    ("C:/evil.txt", "absolute path"),
])
def test_zip_slip_rejected(tmp_path, monkeypatch, member, why):
    # only this test's folder is looked at: extraction goes below tmp_path/t, so a member that
    # escaped it would land in tmp_path, and the absolute member names a path inside tmp_path
    (tmp_path / "t").mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path / "t"))
    member = member.format(tmp=tmp_path)
    ssp = make_archive(tmp_path / "evil.ssp", {"SystemStructure.ssd": "<x/>", member: b"owned"})
    before = archive.live_dirs()
    problems = problems_of(ssp)
    assert len(problems) == 1
    assert problems[0].startswith(f"{ssp}: member '{member}': ") and why in problems[0]
    assert archive.live_dirs() == before
    assert not (tmp_path / "evil.txt").exists() and not (tmp_path / "rtcosim-evil.txt").exists()


def test_archive_symlink_and_all_member_problems_at_once(tmp_path):
    ssp = tmp_path / "links.ssp"
    with zipfile.ZipFile(ssp, "w") as zf:
        zf.writestr("SystemStructure.ssd", "<x/>")
        link = zipfile.ZipInfo("resources/a.fmu")
        link.create_system = 3
        link.external_attr = (stat.S_IFLNK | 0o777) << 16
        zf.writestr(link, "/etc/passwd")
        zf.writestr("../up.txt", b"x")
    problems = problems_of(ssp)
    assert len(problems) == 2
    assert "member 'resources/a.fmu': it is a symbolic link" in problems[0]
    assert "member '../up.txt'" in problems[1]


def test_archive_limits(tmp_path, monkeypatch):
    ssp = basic_archive(tmp_path)
    monkeypatch.setattr(archive, "MAX_MEMBERS", 2)
    assert "more than the limit of 2" in problems_of(ssp)[0]
    monkeypatch.setattr(archive, "MAX_MEMBERS", 100)
    monkeypatch.setattr(archive, "MAX_TOTAL_BYTES", 100)
    problems = problems_of(ssp)
    assert len(problems) == 1 and "more than the limit of 100 bytes" in problems[0]


def test_failed_extraction_leaves_nothing(tmp_path, monkeypatch):
    ssp = basic_archive(tmp_path)
    seen = []

    def half_then_fail(zf, plan, dest, display):
        (Path(dest) / "partial").write_bytes(b"x")
        seen.append(dest)
        raise ValidationError([f"{display}: member 'x': cannot be extracted; test"])

    monkeypatch.setattr(archive, "_write_members", half_then_fail)
    before = archive.live_dirs()
    problems_of(ssp)
    assert seen and not os.path.exists(seen[0]) and archive.live_dirs() == before


def test_archive_without_default_ssd(tmp_path):
    ssp = make_archive(tmp_path / "odd.ssp", {"Variant.ssd": "<x/>"})
    problems = problems_of(ssp)
    assert len(problems) == 1 and "has no SystemStructure.ssd" in problems[0] and "Variant.ssd" in problems[0]


def test_archive_component_outside_package(tmp_path):
    text = (DATA / "ssp1_basic.ssd").read_text().replace("resources/engine.fmu", "../engine.fmu")
    files: dict[str, bytes | str] = {"SystemStructure.ssd": text}
    files.update({f: b"x" for f in BASIC_FMUS})
    (tmp_path / "engine.fmu").write_bytes(b"x")
    problems = problems_of(make_archive(tmp_path / "out.ssp", files))
    assert len(problems) == 1 and "points outside the package" in problems[0]


@pytest.mark.parametrize("how", ["absolute", "file-uri", "relative"])
def test_archive_references_out_of_the_package_are_refused_unless_allowed(tmp_path, how):
    """A package is self-contained: '../', an absolute path and a file: URI out of it are all
    refused (all at once, naming the element), and all load with allow_external."""
    outside = tmp_path / "engine.fmu"
    outside.write_bytes(b"x")
    ref = {"absolute": str(outside), "file-uri": outside.as_uri(), "relative": "../engine.fmu"}[how]
    text = (DATA / "ssp1_basic.ssd").read_text().replace("resources/engine.fmu", ref)
    files: dict[str, bytes | str] = {"SystemStructure.ssd": text}
    files.update({f: b"x" for f in BASIC_FMUS})
    ssp = make_archive(tmp_path / "out.ssp", files)
    problems = problems_of(ssp)
    assert len(problems) == 1 and "points outside the package" in problems[0] and "--allow-external" in problems[0]
    assert "ssd:Component@source" in problems[0]
    if how != "relative":  # '../' from the extraction folder names nothing the user meant
        with open_system(ssp, allow_external=True) as s:
            assert any(os.path.samefile(c.source, outside) for c in s.components if c.source)


def test_nested_ssp_package_component(tmp_path):
    inner = make_archive(tmp_path / "inner.ssp", {"SystemStructure.ssd": (DATA / "filter_sub.ssd").read_text(),
                                                  "fmus/lowpass.fmu": b"x"})
    outer_ssd = (DATA / "ssp2_basic.ssd").read_text().replace(
        'type="application/x-ssp-definition" source="filter_sub.ssd"',
        'type="application/x-ssp-package" source="resources/inner.ssp"')
    outer = make_archive(tmp_path / "outer.ssp", {"SystemStructure.ssd": outer_ssd, "resources/inner.ssp":
                                                  inner.read_bytes(), "fmus/sensor.fmu": b"x", "fmus/logger.fmu": b"x"})
    before = archive.live_dirs()
    with open_system(outer) as s:
        lowpass = s.component("filter.lowpass")
        assert os.path.isfile(lowpass.source) and len(archive.live_dirs() - before) == 2
        lowpass_line = line_of(DATA / "filter_sub.ssd", 'name="lowpass"')
        assert lowpass.where == f"{outer}!resources/inner.ssp!SystemStructure.ssd:{lowpass_line}"
        assert effective(lowpass.parameters) == {"tau": 0.3, "order": 2}
        assert (conn(s, "filter.lowpass", "u").start_element, conn(s, "filter.lowpass", "u").start_connector) == (
            "sensor", "value")
    assert archive.live_dirs() == before


def test_exit_hook_of_a_forked_child_keeps_the_parents_folders(tmp_path, monkeypatch):
    s = load_system(basic_archive(tmp_path))
    folder = os.path.dirname(os.path.dirname(s.component("engine").source))
    real_pid = os.getpid()
    monkeypatch.setattr(os, "getpid", lambda: real_pid + 1)  # as seen in a forked worker
    archive._remove_all_at_exit()
    assert os.path.isdir(folder)
    monkeypatch.setattr(os, "getpid", lambda: real_pid)
    archive._remove_all_at_exit()
    assert not os.path.exists(folder)


def test_ssp_that_is_not_a_zip(tmp_path):
    (tmp_path / "fake.ssp").write_text("<xml/>")
    problems = problems_of(tmp_path / "fake.ssp")
    assert len(problems) == 1 and "is not a zip archive" in problems[0]


def test_conflicting_base_steps(tmp_path, monkeypatch):
    stage(tmp_path, fmus=BASIC_FMUS)
    text = (DATA / "ssp1_basic.ssd").read_text().replace("    </ssd:System>\n    <ssd:Enumerations>", """\
        <ssd:Annotations>
            <ssc:Annotation type="org.open-simulation-platform">
                <osp:SimulationInformation xmlns:osp="http://opensimulationplatform.com/SSP/OSPAnnotations">
                    <osp:FixedStepMaster description="FixedStepAlgorithm" stepSize="0.002"/>
                </osp:SimulationInformation>
            </ssc:Annotation>
        </ssd:Annotations>
    </ssd:System>
    <ssd:Enumerations>""")
    (tmp_path / "x.ssd").write_text(text)
    monkeypatch.chdir(tmp_path)
    problems = problems_of("x.ssd")
    assert len(problems) == 1
    assert problems[0].startswith(f"x.ssd:{line_of(tmp_path / 'x.ssd', 'org.open-simulation-platform')}: ")
    assert "0.002 s" in problems[0] and "0.001 s" in problems[0]


def test_referenced_ssd_cycle(tmp_path, monkeypatch):
    text = (DATA / "filter_sub.ssd").read_text().replace(
        '<ssd:Component name="lowpass" source="fmus/lowpass.fmu">',
        '<ssd:Component name="lowpass" type="application/x-ssp-definition" source="loop.ssd">')
    (tmp_path / "loop.ssd").write_text(text)
    monkeypatch.chdir(tmp_path)
    problems = problems_of("loop.ssd")
    assert len(problems) == 1 and "references itself" in problems[0]


# --------------------------------------------------------------------------- bad inputs

BAD = DATA / "bad"


@pytest.mark.parametrize("name, marker, element, text", [
    ("unknown_element.ssd", "FAULT", "ssd:Connection@endElement", "has no element 'Bx' (it has: A, B)"),
    ("unknown_connector.ssd", "FAULT", "ssd:Connection@endConnector", "element 'B' has no connector 'w' (it has: u)"),
    ("schema_kind.ssd", "FAULT", "ssd:Connector@kind", "The value 'inptu' is not an element of the set"),
    ("missing_fmu.ssd", "FAULT", "ssd:Component 'B'@source", "the FMU 'resources/missing.fmu' of component 'B' does "
                                                             "not exist"),
    ("unknown_unit.ssd", "FAULT", "ssc:Real@unit", "unknown unit 'furlong'"),
    ("bad_rate.ssd", "FAULT", "rt:Component@rate", "'0' is not an integer >= 1"),
    ("bad_base_step.ssd", "FAULT", "rt:Simulation@baseStep", "'-0.001' is not a positive number"),
    ("bad_number_v2.ssd", "FAULT", "ssc:LinearTransformation@factor", "'1,5' is not a number"),
    ("unknown_element_v2.ssd", "FAULT", "ssc:Float128", "is not allowed inside ssd:Connector"),
    ("direction.ssd", "FAULT", "ssd:Connection", "both ends send data: 'A.y' (output) and 'A2.y' (output)"),
    ("not_xml.ssd", "FAULT", "XML", "not well-formed XML"),
    ("missing_ssv.ssd", "FAULT", "ssd:ParameterBinding@source", "the file 'nowhere.ssv' does not exist"),
])
def test_bad_input_one_clear_problem(tmp_path, monkeypatch, name, marker, element, text):
    stage(tmp_path, f"bad/{name}", fmus=("a.fmu", "b.fmu"))
    monkeypatch.chdir(tmp_path)
    problems = problems_of(name)
    assert len(problems) == 1, problems
    line = line_of(tmp_path / name, marker)
    assert problems[0].startswith(f"{name}:{line}: {element}: "), problems[0]
    assert text in problems[0]
    assert PROBLEM_LINE.match(problems[0]), problems[0]


def test_bad_value_in_external_ssv_names_that_file(tmp_path, monkeypatch):
    stage(tmp_path, "bad/external_ssv.ssd", "bad/bad_values.ssv", fmus=("a.fmu",))
    monkeypatch.chdir(tmp_path)
    problems = problems_of("external_ssv.ssd")
    assert problems == [f"bad_values.ssv:{line_of(BAD / 'bad_values.ssv', 'FAULT')}: ssv:Real@value: '1.5.2' is not "
                        "a valid value of the atomic type 'xs:double'; fix the file so that it conforms to the SSP 1.0 "
                        "XML schema"]


def test_two_connections_into_one_input_reports_both(tmp_path, monkeypatch):
    stage(tmp_path, "bad/double_driver.ssd", fmus=("a.fmu", "b.fmu"))
    monkeypatch.chdir(tmp_path)
    problems = problems_of("double_driver.ssd")
    first = line_of(tmp_path / "double_driver.ssd", 'startElement="A" ')
    second = line_of(tmp_path / "double_driver.ssd", 'startElement="A2"')
    assert len(problems) == 2
    assert problems[0].startswith(f"double_driver.ssd:{first}: ssd:Connection: input 'B.u' is driven by 2")
    assert problems[1].startswith(f"double_driver.ssd:{second}: ssd:Connection: input 'B.u' is driven by 2")
    assert f"double_driver.ssd:{second}" in problems[0] and f"double_driver.ssd:{first}" in problems[1]


def test_duplicate_component_and_connector(tmp_path, monkeypatch):
    stage(tmp_path, "bad/duplicates.ssd", fmus=("a.fmu", "b.fmu"))
    monkeypatch.chdir(tmp_path)
    problems = problems_of("duplicates.ssd")
    f = tmp_path / "duplicates.ssd"
    assert len(problems) == 2
    assert problems[0].startswith(f"duplicates.ssd:{line_of(f, 'FAULT1')}: ssd:Component 'A': has the same name")
    assert problems[1].startswith(f"duplicates.ssd:{line_of(f, 'FAULT2')}: ssd:Connector 'u': is declared twice")


def test_several_problems_reported_at_once(tmp_path, monkeypatch):
    stage(tmp_path, "bad/many.ssd", fmus=("a.fmu", "b.fmu"))
    monkeypatch.chdir(tmp_path)
    with pytest.raises(ValidationError) as ei:
        load_system("many.ssd")
    problems = ei.value.problems
    f = tmp_path / "many.ssd"
    expected = [
        (line_of(f, "FAULT schema"), "ssd:Component@colour", "The attribute 'colour' is not allowed"),
        (line_of(f, "FAULT rate"), "rt:Component@rate", "'fast' is not an integer"),
        (line_of(f, "FAULT fmu"), "ssd:Component 'B'@source", "resources/nowhere.fmu"),
        (line_of(f, "FAULT element"), "ssd:Connection@endElement", "has no element 'C'"),
        (line_of(f, "FAULT connector"), "ssd:Connection@startConnector", "has no connector 'q'"),
    ]
    assert len(problems) == len(expected), problems
    for (line, element, text), p in zip(expected, problems):
        assert p.startswith(f"many.ssd:{line}: {element}: ") and text in p, p
        assert PROBLEM_LINE.match(p), p
    assert str(ei.value).endswith("(and 4 more problem(s))")


def test_missing_input_path(tmp_path):
    problems = problems_of(tmp_path / "nope.ssp")
    assert len(problems) == 1 and "does not exist" in problems[0]


def test_unknown_root_element(tmp_path):
    (tmp_path / "x.xml").write_text("<?xml version='1.0'?>\n<modelDescription/>\n")
    problems = problems_of(tmp_path / "x.xml")
    assert len(problems) == 1 and "is neither an SSP" in problems[0]


# --------------------------------------------------------------------------- OSP

def pack_fmus(folder: Path) -> None:
    for name in ("ctrl", "plant"):
        with zipfile.ZipFile(folder / f"{name}.fmu", "w") as zf:
            zf.write(folder / f"{name}_modelDescription.xml", "modelDescription.xml")


def test_osp_handwritten(tmp_path):
    stage(tmp_path, "osp")
    pack_fmus(tmp_path)
    s = load_system(tmp_path)  # a folder holding OspSystemStructure.xml
    assert s.ssp_version == "osp-0.1" and s.name == tmp_path.name
    assert (s.start_time, s.stop_time, s.base_step) == (1.0, 5.0, 0.001) and s.warnings == ()
    ctrl = s.component("ctrl")
    assert ctrl.step_size == 0.002 and ctrl.source == str(tmp_path / "ctrl.fmu")
    assert [(p.name, p.type, p.value) for p in ctrl.parameters] == [
        ("kp", "Real", 2.5), ("mode", "Integer", 3), ("active", "Boolean", True), ("tag", "String", "test rig")]
    # listed input-first, but the FMU says ctrl.y is the output (libcosim's rule)
    y = conn(s, "plant", "u")
    assert (y.start_element, y.start_connector) == ("ctrl", "y")
    m = conn(s, "ctrl", "measurement")
    assert (m.start_element, m.start_connector) == ("plant", "x")
    # LinearTransformation function between ctrl.y2 and plant.u2
    u2 = conn(s, "plant", "u2")
    assert (u2.start_element, u2.start_connector) == ("ctrl", "y2")
    assert u2.transformation == Transformation("linear", factor=2.0, offset=1.0)
    # VariableGroupConnection through the <modelName>_OspModelDescription.xml files
    assert [(c.start_connector, c.end_connector) for c in s.connections if c.end_connector.startswith("g")] == [
        ("f1", "g1"), ("f2", "g2")]
    kinds = {c.name: c.kind for c in s.component("plant").connectors}
    assert kinds == {"u": "input", "x": "output", "g1": "input", "g2": "input", "u2": "input"}


def test_osp_without_model_descriptions_falls_back_to_first_variable(tmp_path):
    stage(tmp_path, "osp/osp_fallback.xml", fmus=("ctrl.fmu", "plant.fmu"))
    s = load_system(tmp_path / "osp_fallback.xml")
    c = conn(s, "plant", "u")
    assert (c.start_element, c.start_connector) == ("ctrl", "y")
    assert s.base_step == 0.1  # libcosim's default
    assert any("first Variable" in w for w in s.warnings) and any("BaseStepSize" in w for w in s.warnings)


def test_osp_problems_at_once(tmp_path, monkeypatch):
    stage(tmp_path, "osp")
    pack_fmus(tmp_path)
    monkeypatch.chdir(tmp_path)
    problems = problems_of("osp_bad.xml")
    f = tmp_path / "osp_bad.xml"
    expected = [("FAULT base", "BaseStepSize", "0 is not positive"),
                ("FAULT algorithm", "Algorithm", "'magic'"),
                ("FAULT step", "Simulator 'ctrl'@stepSize", "'-1' is not a positive step size"),
                ("FAULT fmu", "Simulator 'ghost'@source", "ghost.fmu"),
                ("FAULT simulator", "Variable@simulator", "there is no simulator 'plnat'")]
    assert len(problems) == len(expected), problems
    for (marker, element, text), p in zip(expected, problems):
        assert p.startswith(f"osp_bad.xml:{line_of(f, marker)}: {element}: ") and text in p, p


@pytest.mark.skipif(not (QUARTER_TRUCK / "OspSystemStructure.xml").is_file(), reason=f"{QUARTER_TRUCK} is absent")
def test_osp_quarter_truck():
    s = load_system(QUARTER_TRUCK / "OspSystemStructure.xml")
    assert s.ssp_version == "osp-0.1" and s.name == "quarter_truck"
    assert s.base_step == 1e-4
    assert [c.name for c in s.components] == ["chassis", "wheel"]
    # (resolved: ../shared may be a symbolic link)
    assert Path(s.component("chassis").source).resolve() == (QUARTER_TRUCK / "Chassis.fmu").resolve()
    assert Path(s.component("wheel").source).resolve() == (QUARTER_TRUCK / "Wheel.fmu").resolve()
    assert [(p.name, p.value) for p in s.component("chassis").parameters] == [
        ("mass", 400.0), ("solverType", "Euler"), ("timeStep", 1e-5)]
    assert effective(s.component("wheel").parameters) == {"mass": 40.0, "solverType": "Euler", "timeStep": 1e-5}
    # the file's causality attributes are the reverse of the FMUs'; the FMUs decide (as in libcosim)
    assert [(c.start_element, c.start_connector, c.end_element, c.end_connector) for c in s.connections] == [
        ("chassis", "velocity", "wheel", "in_vel"), ("wheel", "out_spring_damper_f", "chassis", "force")]
    assert any("'ecco'" in w and "fixed-step" in w for w in s.warnings)
