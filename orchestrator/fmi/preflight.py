"""What can be checked of an FMU file without running any of its code: the archive (no
member out of the extraction folder, size limits) and the binary for this platform (there,
named after the modelIdentifier, an ELF shared object of this machine's class and
architecture). ``build_plan`` runs it for every component, so ``rtcosim validate`` refuses
what ``rtcosim run`` would refuse when it loads the FMU; the slave (``fmi.slave``) uses the
same message functions when it loads, so both say the same thing.

Nothing is extracted and nothing is loaded: on a HIL bench even a library's constructors
may drive hardware, so only the file's bytes are read.
"""
from __future__ import annotations

import os
import platform
import posixpath
import sys
import zipfile

from orchestrator.fmi.description import FmuDescription

__all__ = ["check_fmu_file", "platform_folders", "missing_binary_problem", "elf_problem", "MAX_FMU_BYTES"]

MAX_FMU_BYTES = 2 << 30  # extraction limit for one FMU archive (as fmi.slave)
_ELF_MACHINES = {3: "x86", 40: "ARM", 62: "x86_64", 183: "aarch64", 243: "riscv", 21: "ppc64",
                 8: "mips", 22: "s390x"}
_HOST_ELF = {"x86_64": 62, "amd64": 62, "aarch64": 183, "arm64": 183, "i386": 3, "i686": 3, "riscv64": 243,
             "ppc64le": 21, "ppc64": 21, "s390x": 22}


def platform_folders(fmi_version: str) -> list[str]:
    """The binaries/ folder names this machine loads, in the FMU's FMI version (FMI 2:
    linux64; FMI 3: <arch>-linux)."""
    machine = platform.machine().lower()
    if fmi_version.startswith("2"):
        return ["linux64"] if sys.maxsize > 2**32 else ["linux32"]
    return [f"{ {'amd64': 'x86_64', 'arm64': 'aarch64'}.get(machine, machine)}-linux"]


def missing_binary_problem(fmu_path: str, wanted: list[str], folders: dict[str, list[str]], lib: str) -> str:
    """Why no ``binaries/<wanted>/<lib>`` is there, given the archive's binaries/ folders
    and their files (``folders``)."""
    if wanted[0] in folders:
        present = sorted(folders[wanted[0]])
        return (f"{fmu_path}: binaries/{wanted[0]} has no {lib} (the model identifier of its "
                f"modelDescription.xml); it holds {', '.join(present) if present else 'nothing'}; re-export the FMU")
    have = sorted(folders)
    return (f"{fmu_path}: " + (f"has binaries for {', '.join(have)}" if have else "has no binaries at all")
            + f"; this machine is {wanted[0]}; ask the supplier for a {wanted[0]} build"
            + (" (or an FMU with sources)" if not have else ""))


def elf_problem(head: bytes, fmu_path: str, rel: str) -> str | None:
    """Why ``head`` (the first bytes of ``rel`` in the FMU) is no shared library this machine
    loads, or None. The loader's own message for another architecture ("No such file or
    directory", "wrong ELF class") misleads, so this is said first."""
    if head[:4] != b"\x7fELF" or len(head) < 20:
        return (f"{fmu_path}: {rel} is not a Linux shared library (no ELF header); the binary is for another "
                "system; ask the supplier for a Linux build")
    bits = {1: 32, 2: 64}.get(head[4], 0)
    machine = int.from_bytes(head[18:20], "little" if head[5] == 1 else "big")
    host = _HOST_ELF.get(platform.machine().lower())
    host_bits = 64 if sys.maxsize > 2**32 else 32
    if (host is not None and machine != host) or bits != host_bits:
        what = _ELF_MACHINES.get(machine, f"machine code {machine}")
        return (f"{fmu_path}: {rel} is a {bits}-bit {what} library; this machine is {host_bits}-bit "
                f"{platform.machine()}; ask the supplier for a build for this machine")
    return None


def _unsafe_member(name: str) -> bool:
    norm = name.replace("\\", "/")
    if norm.startswith("/") or (len(norm) >= 2 and norm[1] == ":") or "\x00" in norm:
        return True
    return ".." in posixpath.normpath(norm).split("/")


def check_fmu_file(path: str, description: FmuDescription) -> list[str]:
    """Problems of the FMU at ``path`` (an .fmu archive or an unpacked folder) that would stop
    it from loading; [] when none. Each names the file and says what to do."""
    wanted = platform_folders(description.fmi_version)
    lib = description.model_identifier + ".so"
    if os.path.isdir(path):
        names = {os.path.relpath(os.path.join(r, f), path).replace(os.sep, "/")
                 for r, _, fs in os.walk(path) for f in fs}

        def head_of(member):
            with open(os.path.join(path, member), "rb") as fh:
                return fh.read(64)
        return _binary_problems(path, names, wanted, lib, head_of)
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
            return _binary_problems(path, names, wanted, lib, head_of)
    except (zipfile.BadZipFile, zipfile.LargeZipFile, OSError, EOFError, ValueError, RuntimeError,
            NotImplementedError) as exc:  # damaged, encrypted (RuntimeError), unknown compression
        return [f"{path}: not a readable FMU archive ({exc}); re-export it"]


def _binary_problems(path, names, wanted, lib, head_of) -> list[str]:
    for folder in wanted:
        member = f"binaries/{folder}/{lib}"
        if member in names:
            problem = elf_problem(head_of(member), path, member)
            return [problem] if problem else []
    folders: dict[str, list[str]] = {}
    for n in names:
        parts = n.split("/")
        if parts[0] == "binaries" and len(parts) >= 3 and parts[1]:
            folders.setdefault(parts[1], []).append(parts[-1]) if parts[-1] else folders.setdefault(parts[1], [])
    return [missing_binary_problem(path, wanted, folders, lib)]
