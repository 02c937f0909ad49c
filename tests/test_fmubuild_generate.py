"""The build step of orchestrator.fmubuild that makes headers at build time (build.json
``generate``, as the vehicle FMUs' model_vars.h): the header reaches the compiler and the
archive's sources/, it is made again only when a declared input changed, and a bad entry, a
failing generator or a stale copy of the header is a one-line BuildError naming the file, with
no FMU written."""
from __future__ import annotations

import ctypes
import json
import shutil
import zipfile
from pathlib import Path

import pytest

from orchestrator.errors import BuildError
from orchestrator.fmubuild import build_fmu

TEST_FMUS = Path(__file__).resolve().parent / "fmus"
PROBE_C = '#include "probe.h"\nint probe_value(void) { return PROBE_VALUE; }\n'


def _gain_with(folder: Path, generate) -> Path:
    """The Gain test FMU's sources plus sources/probe.c, which needs the generated probe.h."""
    src = folder / "Gain"
    shutil.copytree(TEST_FMUS / "Gain", src)
    (src / "sources" / "probe.c").write_text(PROBE_C)
    (src / "build.json").write_text(json.dumps({"include_dirs": [str(TEST_FMUS / "common")], "generate": generate}))
    return src


def test_a_generated_header_is_compiled_in_and_packed(tmp_path):
    src = _gain_with(tmp_path, [{"file": "probe.h", "command": ["python", "-c", "print('#define PROBE_VALUE 42')"]}])
    fmu = build_fmu(src, tmp_path / "Gain.fmu")
    with zipfile.ZipFile(fmu) as zf:
        assert zf.read("sources/probe.h") == b"#define PROBE_VALUE 42\n"
        zf.extract("binaries/linux64/Gain.so", tmp_path / "x")
    assert ctypes.CDLL(str(tmp_path / "x/binaries/linux64/Gain.so")).probe_value() == 42
    assert not (src / "sources" / "probe.h").exists()  # nothing generated lands in the sources


def test_with_inputs_the_generator_runs_again_only_when_an_input_changed(tmp_path):
    (tmp_path / "value.txt").write_text("7")
    runs = tmp_path / "runs.txt"
    gen = ("import pathlib, sys; pathlib.Path(sys.argv[2]).open('a').write('x'); "
           "print('#define PROBE_VALUE', pathlib.Path(sys.argv[1]).read_text())")
    src = _gain_with(tmp_path, [{"file": "probe.h", "command": ["python", "-c", gen, "../value.txt", str(runs)],
                                 "inputs": ["../value.txt"]}])
    fmu = tmp_path / "Gain.fmu"
    build_fmu(src, fmu)
    build_fmu(src, fmu)
    assert runs.read_text() == "x"  # the second build reused the header
    (tmp_path / "value.txt").write_text("8")
    build_fmu(src, fmu)
    assert runs.read_text() == "xx"
    build_fmu(src, fmu, force=True)
    assert runs.read_text() == "xxx"  # a forced build makes everything again
    with zipfile.ZipFile(fmu) as zf:
        assert zf.read("sources/probe.h") == b"#define PROBE_VALUE 8\n"
        zf.extract("binaries/linux64/Gain.so", tmp_path / "x")
    assert ctypes.CDLL(str(tmp_path / "x/binaries/linux64/Gain.so")).probe_value() == 8


@pytest.mark.parametrize("generate,message", [
    ([{"file": "probe.h", "command": ["python", "-c", "import sys; sys.exit('no spec here')"]}],
     r"build.json: generating probe.h with python -c .* failed \(exit 1\): no spec here$"),
    ([{"file": "probe.h", "command": ["/nonexistent/generator"]}],
     r"build.json: generating probe.h with /nonexistent/generator failed: .*No such file"),
    ([{"file": "../probe.h", "command": ["python"]}], r'build.json: "generate" must be a list of'),
    ({"file": "probe.h"}, r'build.json: "generate" must be a list of'),
    ([{"file": "probe.h", "command": "python gen.py"}], r'build.json: "generate" must be a list of'),
    ([{"file": "probe.h", "command": ["python"], "inputs": "gen.py"}], r'build.json: "generate" must be a list of'),
    ([{"file": "probe.h", "command": ["python", "gen.py"], "inputs": ["gen.py"]}],
     r"build.json: generate input gen.py matches no file$"),
])
def test_a_bad_generate_entry_or_a_failing_generator_is_a_one_line_error(tmp_path, generate, message):
    src = _gain_with(tmp_path, generate)
    with pytest.raises(BuildError, match=message) as exc:
        build_fmu(src, tmp_path / "Gain.fmu")
    assert "\n" not in str(exc.value) and str(src) in str(exc.value)
    assert not (tmp_path / "Gain.fmu").exists()


def test_a_stale_copy_of_a_generated_header_is_refused(tmp_path):
    src = _gain_with(tmp_path, [{"file": "probe.h", "command": ["python", "-c", "print('#define PROBE_VALUE 1')"]}])
    (src / "sources" / "probe.h").write_text("#define PROBE_VALUE 2\n")  # would win the #include "..." search
    with pytest.raises(BuildError, match=r"sources/probe.h: probe.h is generated at build time .*delete this copy"):
        build_fmu(src, tmp_path / "Gain.fmu")
    assert not (tmp_path / "Gain.fmu").exists()
