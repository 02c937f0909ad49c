"""`rtcosim validate` runs every check `rtcosim run` runs before instantiating anything, and
both refuse in the same one line: an FMU whose archive would escape its folder (zip-slip), a
binary that cannot load (not ELF, another architecture, not named after the
modelIdentifier), an SSD connector whose type contradicts the FMU's variable."""
from __future__ import annotations

import platform
import shutil
import struct
import zipfile

import pytest

from tests.test_cli import component, rtcosim, write_ssd

HOST = {"amd64": "x86_64", "arm64": "aarch64"}.get(platform.machine().lower(), platform.machine().lower())


def repack(src, dst, *, change=None, extra=None):
    """A copy of the FMU ``src`` with members changed (name -> new name, new bytes) or added."""
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w") as zout:
        for info in zin.infolist():
            name, data = info.filename, zin.read(info)
            if change and name in change:
                name, data = change[name](data)
            zout.writestr(name, data)
        for name, data in (extra or {}).items():
            zout.writestr(name, data)
    return dst


def other_machine(data: bytes) -> bytes:
    """The same ELF file claiming another architecture (e_machine)."""
    other = 183 if HOST == "x86_64" else 62
    return data[:18] + struct.pack("<H", other) + data[20:]


SO = "binaries/linux64/Gain.so"
CASES = {
    "zip-slip": (dict(extra={"../../evil.txt": b"x"}), "archive member '../../evil.txt' would land outside"),
    "not-elf": (dict(change={SO: lambda d: (SO, b"\x7fELF short")}),
                "binaries/linux64/Gain.so is not a Linux shared library (no ELF header)"),
    "arch": (dict(change={SO: lambda d: (SO, other_machine(d))}),
             f"is a 64-bit {'aarch64' if HOST == 'x86_64' else 'x86_64'} library; this machine is 64-bit"),
    "identifier": (dict(change={SO: lambda d: ("binaries/linux64/gain_v2.so", d)}),
                   "binaries/linux64 has no Gain.so (the model identifier of its modelDescription.xml); it holds "
                   "gain_v2.so"),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_validate_refuses_what_run_refuses_when_loading_the_fmu(tmp_path, test_fmus, case):
    kwargs, expect = CASES[case]
    repack(test_fmus["Gain"], tmp_path / "Gain.fmu", **kwargs)
    ssd = write_ssd(tmp_path, "pre", [component("g", "Gain.fmu")], [], h=0.1, stop=1.0)
    validate = rtcosim("validate", ssd)
    run = rtcosim("run", ssd, "--workers", "1")
    for proc in (validate, run):
        assert proc.returncode == 2, proc.stderr
        lines = [ln for ln in proc.stderr.splitlines() if ln.startswith("error:")]
        assert len(lines) == 1 and "component 'g'" in lines[0] and expect in lines[0], proc.stderr
        assert "internal error" not in proc.stderr
    assert "valid (" not in validate.stdout
    assert not (tmp_path.parent / "evil.txt").exists()


def test_a_connector_type_that_contradicts_the_fmu_is_refused_by_validate_and_run(tmp_path, test_fmus):
    shutil.copy(test_fmus["Gain"], tmp_path / "Gain.fmu")
    comp = ('      <ssd:Component name="g" source="Gain.fmu"><ssd:Connectors>'
            '<ssd:Connector name="u" kind="input"><ssc:Integer/></ssd:Connector>'
            '<ssd:Connector name="nope" kind="output"><ssc:Real/></ssd:Connector>'
            '</ssd:Connectors></ssd:Component>\n')
    ssd = write_ssd(tmp_path, "mis", [comp], [], h=0.1, stop=1.0)
    for proc in (rtcosim("validate", ssd), rtcosim("run", ssd)):
        assert proc.returncode == 2, proc.stderr
        assert "ssd:Connector 'g.u' is declared Integer, but the FMU's variable 'u' is Float64; declare it " \
               "ssc:Real" in proc.stderr
        assert "ssd:Connector 'g.nope': the FMU (Gain) has no variable 'nope'" in proc.stderr  # all at once
