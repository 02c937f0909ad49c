"""FMUs that cannot run here get one line that says why: built by re-zipping the real files
of a test FMU (its model description, its compiled library) with one thing changed."""
from __future__ import annotations

import platform
import re
import shutil
import zipfile
from pathlib import Path

import pytest

from tests.test_cli import rtcosim


def rezip(src: Path, dst: Path, *, rename=None, edit_md=None, edit_so=None) -> Path:
    """A copy of the FMU ``src`` as ``dst``: member names through ``rename`` (None: dropped),
    the model description through ``edit_md``, the library's bytes through ``edit_so``."""
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w", zipfile.ZIP_DEFLATED) as zout:
        for info in zin.infolist():
            data = zin.read(info)
            name = info.filename
            if name == "modelDescription.xml" and edit_md:
                data = edit_md(data.decode()).encode()
            if name.endswith(".so") and edit_so:
                data = edit_so(bytearray(data))
            if rename:
                name = rename(name)
            if name is not None:
                zout.writestr(name, data)
    return dst


def one_line_error(proc) -> str:
    assert proc.returncode != 0
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert "internal error" not in lines[0]
    return lines[0]


def test_no_interface_declared(tmp_path, test_fmus):
    fmu = rezip(test_fmus["Gain"], tmp_path / "NoIface.fmu",
                edit_md=lambda md: re.sub(r"<CoSimulation[^>]*/>", "", md))
    for cmd in (("info", fmu), ("run", fmu, "--no-rtdb", "--workers", "0")):
        line = one_line_error(rtcosim(*cmd))
        assert "NoIface.fmu" in line and "neither <CoSimulation> nor <ModelExchange>" in line


def test_binaries_for_other_platforms_only(tmp_path, test_fmus):
    def rename(name):  # the Linux library goes into the Windows and macOS folders
        return name.replace("binaries/linux64/", "binaries/win64/")

    first = rezip(test_fmus["Gain"], tmp_path / "a.fmu", rename=rename)
    # add a darwin64 copy too
    fmu = tmp_path / "Foreign.fmu"
    with zipfile.ZipFile(first) as zin, zipfile.ZipFile(fmu, "w") as zout:
        for info in zin.infolist():
            zout.writestr(info.filename, zin.read(info))
            if info.filename.startswith("binaries/win64/"):
                zout.writestr(info.filename.replace("win64", "darwin64").replace(".so", ".dylib"), zin.read(info))
    line = one_line_error(rtcosim("run", fmu, "--no-rtdb", "--workers", "0"))
    assert "Foreign.fmu" in line and "has binaries for darwin64, win64; this machine is linux64" in line


def test_fmi3_binaries_for_other_platforms_only(tmp_path, test_fmus):
    fmu = rezip(test_fmus["Gain3"], tmp_path / "Foreign3.fmu",
                rename=lambda n: re.sub(r"^binaries/[^/]+/", "binaries/x86_64-windows/", n))
    line = one_line_error(rtcosim("run", fmu, "--no-rtdb", "--workers", "0"))
    host = {"amd64": "x86_64", "arm64": "aarch64"}.get(platform.machine().lower(), platform.machine().lower())
    assert f"has binaries for x86_64-windows; this machine is {host}-linux" in line


def test_no_binaries_at_all(tmp_path, test_fmus):
    fmu = rezip(test_fmus["Gain"], tmp_path / "Bare.fmu", rename=lambda n: None if n.startswith("binaries/") else n)
    line = one_line_error(rtcosim("run", fmu, "--no-rtdb", "--workers", "0"))
    assert "has no binaries at all; this machine is linux64" in line


@pytest.mark.parametrize("machine,what", [(183, "64-bit aarch64"), (40, "64-bit ARM")])
def test_library_for_another_architecture(tmp_path, test_fmus, machine, what):
    """The real library with the ELF header's e_machine changed: glibc itself would say
    "cannot open shared object file: No such file or directory"."""
    if platform.machine().lower() not in ("x86_64", "amd64"):
        pytest.skip("the test names x86_64 as this machine")

    def retarget(so):
        so[18:20] = machine.to_bytes(2, "little")
        return bytes(so)

    fmu = rezip(test_fmus["Gain"], tmp_path / "Arm.fmu", edit_so=retarget)
    line = one_line_error(rtcosim("run", fmu, "--no-rtdb", "--workers", "0"))
    assert f"binaries/linux64/Gain.so is a {what} library; this machine is 64-bit x86_64" in line
    assert "No such file" not in line


def test_32_bit_library(tmp_path, test_fmus):
    def to32(so):
        so[4] = 1  # EI_CLASS: ELFCLASS32
        return bytes(so)

    fmu = rezip(test_fmus["Gain"], tmp_path / "Old.fmu", edit_so=to32)
    line = one_line_error(rtcosim("run", fmu, "--no-rtdb", "--workers", "0"))
    assert "Gain.so is a 32-bit" in line and "this machine is 64-bit" in line


def test_not_an_elf_library(tmp_path, test_fmus):
    fmu = rezip(test_fmus["Gain"], tmp_path / "Dll.fmu", edit_so=lambda so: b"MZ" + bytes(so[2:]))
    line = one_line_error(rtcosim("run", fmu, "--no-rtdb", "--workers", "0"))
    assert "Gain.so is not a Linux shared library" in line


def test_library_named_unlike_the_model_identifier(tmp_path, test_fmus):
    fmu = rezip(test_fmus["Gain"], tmp_path / "Misnamed.fmu", rename=lambda n: n.replace("Gain.so", "gain_v2.so"))
    line = one_line_error(rtcosim("run", fmu, "--no-rtdb", "--workers", "0"))
    assert "binaries/linux64 has no Gain.so" in line and "gain_v2.so" in line


def test_a_system_names_the_bad_fmu(tmp_path, test_fmus):
    from tests.test_cli import component, write_ssd

    shutil.copy(test_fmus["Gain"], tmp_path / "Gain.fmu")
    rezip(test_fmus["Gain"], tmp_path / "Foreign.fmu",
          rename=lambda n: n.replace("binaries/linux64/", "binaries/win64/"))
    ssd = write_ssd(tmp_path, "bad", [component("g", "Gain.fmu"), component("i", "Foreign.fmu")], [])
    line = one_line_error(rtcosim("run", ssd, "--no-rtdb", "--workers", "0"))
    assert "component 'i'" in line and "Foreign.fmu" in line and "win64" in line
