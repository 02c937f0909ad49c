"""The hostile-input suite: readers (SSP/SSD XML through ``validate``, TeimOrbit through
``data check|show``, JSON scenarios through ``run --scenario``, MCAP through ``rec info``) and
the options of ``run`` fed broken, malicious and absurd input (tests/hostile_cases.py).
The property, for every case: an exit code (an error or not), never "internal error" and
never a traceback, within 20 s, and no rtcosim temporary folder left behind. Then one
regression test for each internal error the fuzzing found. ``benchmarks/hostile.py``
runs the same generators and prints the counts."""
from __future__ import annotations

import os
import random
import subprocess
import sys

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tests.hostile_cases import TIME_LIMIT, Workbench, leftovers, private_tmpdir, run_cli, run_subprocess

EXAMPLES = int(os.environ.get("RTCOSIM_HOSTILE_EXAMPLES", "50"))
FUZZ = settings(max_examples=EXAMPLES, deadline=None, database=None,
                suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])


@pytest.fixture(scope="module")
def bench(tmp_path_factory, test_fmus):
    tmp = tmp_path_factory.mktemp("hostile-tmp")
    with private_tmpdir(tmp):
        wb = Workbench(tmp_path_factory.mktemp("hostile"), test_fmus)
        wb.tmp = tmp
        yield wb


def judge(outcome, tmp=None):
    assert not outcome.hung and outcome.seconds < TIME_LIMIT, "hang: " + outcome.describe()
    assert isinstance(outcome.code, int), outcome.describe()
    assert "internal error" not in outcome.stderr and "Traceback" not in outcome.stderr, outcome.describe()
    if tmp is not None:
        assert leftovers(tmp) == [], f"left behind {leftovers(tmp)} by {outcome.describe()}"


def attempt(bench, target, rnd):
    case = getattr(bench, target)(rnd)
    if case is None:
        return
    argv, files = case
    try:
        judge(run_cli(argv), bench.tmp)
        assert not [p for p in os.listdir(bench.folder) if p.startswith(".rtcosim-")]
    finally:
        for f in files:
            f.unlink(missing_ok=True)


@pytest.mark.parametrize("target", Workbench.TARGETS)
@FUZZ
@given(rnd=st.randoms(use_true_random=False))
def test_hostile_inputs_never_give_an_internal_error(bench, target, rnd):
    attempt(bench, target, rnd)


@pytest.mark.parametrize("target", Workbench.TARGETS)
def test_hostile_inputs_in_a_child_process(bench, target, tmp_path):
    """A few cases as a user runs them: a process of its own, TMPDIR of its own, nothing left."""
    for k in range(3):
        case = getattr(bench, target)(random.Random(f"child-{target}-{k}"))
        if case is None:
            continue
        argv, files = case
        if any("\x00" in str(a) for a in argv):
            continue  # no process can receive a NUL in its arguments
        judge(run_subprocess(argv, tmpdir=tmp_path), tmp_path)
        for f in files:
            f.unlink(missing_ok=True)


# ---- the internal errors found, one test each -------------------------------------------------------------------

def _run(bench, *opts):
    outcome = run_cli(["run", bench.ssd, *opts])
    judge(outcome)
    return outcome


@pytest.mark.parametrize("opts", [["--stop-time", "1e300"], ["--stop-time", "99999999999999999999"],
                                  ["--step", "1e-300"]])
def test_a_run_of_more_ticks_than_can_be_counted_is_refused(bench, opts):
    out = _run(bench, *opts, "--workers", "0", "--no-rtdb")
    assert out.code == 2 and "more than a run can count" in out.stderr, out.describe()


@pytest.mark.parametrize("opts,words", [
    (["--every", "0"], "--every 0: give a positive number"), (["--every", "-3"], "--every -3"),
    (["--every", str(10**30)], "give a positive number of ticks"),
    (["--realtime", "--rtf", "nan"], "positive, finite"), (["--realtime", "--rtf", "inf"], "positive, finite"),
    (["--watchdog", "nan"], "--watchdog nan"), (["--watchdog", "0"], "--watchdog 0.0"),
    (["--cpus", "99999999999999999999"], "is not one this process may use"),
    (["--cpus", "-1"], "CPU -1 is not one")])
def test_option_values_are_checked_at_the_door(bench, opts, words):
    out = _run(bench, *opts, "--workers", "0", "--no-rtdb")
    assert out.code == 2 and words in out.stderr, out.describe()


@pytest.mark.parametrize("text,words", [
    ('{"expect": Infinity}', "expect must be a list"), ('{"inputs": [1, 2]}', "inputs must be an object"),
    ('{"initial": {"g.k": [1, {"t": true}]}}', "is not a single Float64 value"),
    ('{"initial": {"g.k": null}}', "is not a single"),
    ('{"initial": ' + "[" * 100000 + "]" * 100000 + "}", "nested too deeply")])
def test_scenarios_of_the_wrong_shape_are_one_line_errors(bench, tmp_path, text, words):
    f = tmp_path / "s.json"
    f.write_text(text)
    out = _run(bench, "--scenario", f, "--workers", "0", "--no-rtdb")
    assert out.code == 2 and words in out.stderr, out.describe()


def test_a_scenario_that_is_a_fifo_is_refused_without_blocking(bench, tmp_path):
    fifo = tmp_path / "s.json"
    os.mkfifo(fifo)
    proc = subprocess.run([sys.executable, "-m", "io_clients.cli", "run", str(bench.ssd), "--scenario", str(fifo),
                           "--workers", "0", "--no-rtdb"], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2 and "is a FIFO" in proc.stderr, proc.stderr


def test_a_huge_integer_in_a_table_shows_as_infinite_si(bench, tmp_path):
    text = bench.tir_bytes.decode().replace(" 20.0    5.5", " " + "9" * 400 + "    5.5")
    assert "9" * 400 in text
    f = tmp_path / "big.tir"
    f.write_text(text)
    out = run_cli(["data", "show", f])
    judge(out)
    assert out.code == 0


def test_a_huge_integer_value_is_shown_unconverted(bench, tmp_path):
    text = bench.tir_bytes.decode()
    start = text.index("FNOMIN")
    end = text.index("$", start)
    f = tmp_path / "big.tir"
    f.write_text(text[:start] + "FNOMIN = " + "9" * 400 + " " + text[end:])
    out = run_cli(["data", "show", f, "VERTICAL.FNOMIN"])
    judge(out)
    assert out.code == 0
    for args in (["data", "show", f], ["data", "check", f]):
        judge(run_cli(args))


def test_a_record_length_beyond_the_file_is_a_damaged_file(bench, tmp_path):
    data = bytearray(bench.mcap_bytes)
    p = data.index(b"application/xml") + len(b"application/xml")  # the attachment's u64 data length
    data[p:p + 8] = b"\xff" * 7 + b"\x7f"
    f = tmp_path / "long.mcap"
    f.write_bytes(bytes(data))
    out = run_cli(["rec", "info", f])
    judge(out)
    assert out.code == 2 and "claims a length beyond the file" in out.stderr, out.describe()


def test_fmu_metadata_of_the_wrong_shape_is_shown_not_crashed_on(bench, tmp_path):
    import re

    data = bench.mcap_bytes
    m = re.search(rb'fmus(....)(\[\{.*?\}\])', data, re.S)
    length = len(m.group(2))
    fake = b'["}", "]"]'.ljust(length)
    f = tmp_path / "meta.mcap"
    f.write_bytes(data[:m.start(2)] + fake + data[m.end(2):])
    out = run_cli(["rec", "info", f, "--signals"])
    judge(out)
    assert out.code == 0, out.describe()


def test_a_scenario_number_beyond_the_float_range_is_a_one_line_error(bench, tmp_path):
    f = tmp_path / "s.json"
    f.write_text('{"expect": [{"signal": "g.y", "stat": "max", "max": 1' + "0" * 400 + '}]}')
    out = _run(bench, "--scenario", f, "--workers", "0", "--no-rtdb")
    assert out.code == 2 and "beyond the floating-point range" in out.stderr, out.describe()


@pytest.mark.parametrize("data,words", [
    (b"endpoints: {}\nmappings: [{signal: \xe5x}]\n",  # 14 + 20 bytes before the bad one
     "not UTF-8 text (invalid continuation byte at byte 34)"),
    (b"endpoints: " + b"[" * 5000 + b"]" * 5000 + b"\nmappings: []\n", "brackets nested 5000 deep (at most 32)"),
    (b"endpoints:\n" + b"".join(b" " * k + b"a:\n" for k in range(1, 3000)) + b"mappings: []\n",
     "nested too deep to read")])
def test_mapping_files_that_are_not_text_or_absurdly_deep_are_one_line_errors(bench, tmp_path, data, words):
    """Found by the io_check fuzz target: a UnicodeDecodeError and a RecursionError were internal errors."""
    f = tmp_path / "bench.yaml"
    f.write_bytes(data)
    out = run_cli(["io", "check", f])
    judge(out)
    assert out.code == 2 and words in out.stderr and str(f) in out.stderr, out.describe()


@pytest.mark.parametrize("value", ["nan", "inf", "-inf", "1e400"])
def test_a_non_finite_parameter_is_refused_not_reported_as_an_algebraic_loop(bench, tmp_path, value):
    """A NaN parameter in a system with no loop was reported as an algebraic loop "around the
    loop g" (NaN never equals itself, so the initial values never 'settled')."""
    out = _run(bench, "--param", f"g.k={value}", "--workers", "0", "--no-rtdb")
    assert out.code == 2 and "'g.k'" in out.stderr and "is not a finite number" in out.stderr, out.describe()
    assert "algebraic loop" not in out.stderr
    import shutil

    from tests.test_cli import component, write_ssd

    for fmu in ("Counter.fmu", "Gain.fmu"):
        shutil.copy(bench.folder / fmu, tmp_path / fmu)
    ssd = write_ssd(tmp_path, "nanfile", [component("c", "Counter.fmu"),
                                          component("g", "Gain.fmu", params={"k": "NaN"})],
                    [("c", "ramp", "g", "u")], h=0.1, stop=0.5)
    out = run_cli(["validate", ssd])
    judge(out)
    assert out.code == 2 and "'g.k' = nan is not a finite number" in out.stderr, out.describe()


@pytest.mark.parametrize("attr", ["startTime", "stopTime", "stepSize"])
@pytest.mark.parametrize("command", ["validate", "info"])
def test_an_fmu_whose_default_experiment_is_not_finite_is_a_one_line_error(bench, tmp_path, attr, command):
    import re
    import zipfile

    f = tmp_path / "Gain.fmu"
    with zipfile.ZipFile(bench.folder / "Gain.fmu") as zin, zipfile.ZipFile(f, "w") as zout:
        for info in zin.infolist():
            data = zin.read(info)
            if info.filename == "modelDescription.xml":
                text = re.sub(r"<DefaultExperiment[^>]*/>", "", data.decode())
                times = {"startTime": "0", "stopTime": "1", "stepSize": "0.01", attr: "inf"}
                de = "<DefaultExperiment " + " ".join(f'{k}="{v}"' for k, v in times.items()) + "/>"
                data = re.sub(r"(</fmiModelDescription>)", de + r"\1", text).encode()
            zout.writestr(info.filename, data)
    out = run_cli([command, f])
    judge(out)
    assert out.code != 0 and f"{attr}='inf'" in out.stderr and len(out.stderr.strip().splitlines()) == 1, \
        out.describe()
