"""What can be checked of an FMU file without running any of its code: the archive (no
member out of the extraction folder, size limits) and the binary for this platform (there,
named after the modelIdentifier, an ELF shared object of this machine's class and
architecture). ``build_plan`` runs it for every component, so ``rtcosim validate`` refuses
what ``rtcosim run`` would refuse when it loads the FMU, and both say the same thing.

Nothing is extracted and nothing is loaded: on a HIL bench even a library's constructors
may drive hardware, so only the file's bytes are read.
"""
from __future__ import annotations

import os
import platform
import posixpath
import struct
import zipfile

from orchestrator.fmi.description import FmuDescription

__all__ = ["check_fmu_file", "platform_folders", "MAX_FMU_BYTES"]

MAX_FMU_BYTES = 2 << 30  # extraction limit for one FMU archive (as fmi.slave)
_ELF_MACHINES = {3: "i386", 40: "arm", 62: "x86_64", 183: "aarch64", 243: "riscv64", 8: "mips", 21: "ppc64"}
_HOST_MACHINE = {"amd64": "x86_64", "arm64": "aarch64"}.get(platform.machine().lower(), platform.machine().lower())


def platform_folders(fmi_version: str) -> list[str]:
    """binaries/<folder> names this machine runs, per FMI version (FMI 2: linux64; FMI 3:
    <arch>-linux)."""
    return ["linux64"] if fmi_version.startswith("2") else [f"{_HOST_MACHINE}-linux"]


def _unsafe_member(name: str) -> bool:
    norm = name.replace("\\", "/")
    if norm.startswith("/") or (len(norm) >= 2 and norm[1] == ":") or "\x00" in norm:
        return True
    return ".." in posixpath.normpath(norm).split("/")


def _elf_problem(head: bytes, shown: str) -> str | None:
    """Why ``head`` (the first 64 bytes of a file) is no shared library this machine loads."""
    if len(head) < 20 or head[:4] != b"\x7fELF":
        return f"{shown} is not an ELF shared library (file too short or not ELF); the FMU is damaged or " \
               "built for another system: ask the supplier for a Linux build"
    bits = {1: 32, 2: 64}.get(head[4])
    order = "<" if head[5] == 1 else ">"
    machine = struct.unpack(order + "H", head[18:20])[0]
    arch = _ELF_MACHINES.get(machine, f"machine {machine}")
    if arch != _HOST_MACHINE or bits != 64:
        return (f"{shown} is built for {arch} ({bits}-bit), this machine is {_HOST_MACHINE} (64-bit); ask the "
                f"supplier for an {_HOST_MACHINE} build")
    if struct.unpack(order + "H", head[16:18])[0] != 3:  # ET_DYN
        return f"{shown} is an ELF file but not a shared library; the FMU is damaged"
    return None


def check_fmu_file(path: str, description: FmuDescription) -> list[str]:
    """Problems of the FMU at ``path`` (an .fmu archive or an unpacked folder) that would stop
    it from loading; [] when none. Each names the file and says what to do."""
    folders = platform_folders(description.fmi_version)
    lib = description.model_identifier + ".so"
    if os.path.isdir(path):
        names = {os.path.relpath(os.path.join(r, f), path).replace(os.sep, "/")
                 for r, _, fs in os.walk(path) for f in fs}

        def head_of(member):
            with open(os.path.join(path, member), "rb") as fh:
                return fh.read(64)
        return _binary_problems(path, names, folders, lib, head_of)
    try:
        with zipfile.ZipFile(path) as zf:
            infos = zf.infolist()
            problems = [f"{path}: archive member {i.filename!r} would land outside the extraction folder; the FMU "
                        "is malformed or malicious" for i in infos if _unsafe_member(i.filename)][:3]
            if sum(i.file_size for i in infos) > MAX_FMU_BYTES:
                problems.append(f"{path}: archive unpacks to more than {MAX_FMU_BYTES} bytes")
            if problems:
                return problems
            names = {i.filename for i in infos}

            def head_of(member):
                with zf.open(member) as fh:
                    return fh.read(64)
            return _binary_problems(path, names, folders, lib, head_of)
    except (zipfile.BadZipFile, zipfile.LargeZipFile, OSError, EOFError, ValueError, RuntimeError,
            NotImplementedError) as exc:  # damaged, encrypted (RuntimeError), unknown compression
        return [f"{path}: not a readable FMU archive ({exc}); re-export it"]


def _binary_problems(path, names, folders, lib, head_of) -> list[str]:
    for folder in folders:
        member = f"binaries/{folder}/{lib}"
        if member in names:
            problem = _elf_problem(head_of(member), f"{path}: {member}")
            return [problem] if problem else []
    have = sorted({n.split("/")[1] for n in names if n.startswith("binaries/") and n.count("/") >= 2})
    here = [n for n in names if any(n.startswith(f"binaries/{f}/") and n.endswith(".so") for f in folders)]
    if here:
        return [f"{path}: binaries/{folders[0]}/ has {', '.join(sorted(posixpath.basename(n) for n in here))} "
                f"but no {lib} (the modelIdentifier); the model description and the binary do not match: "
                "re-export the FMU"]
    return [f"{path}: no binary for this platform ({folders[0]}); the FMU has "
            f"{', '.join(have) if have else 'no binaries at all'}; ask the supplier for a {folders[0]} build"]
