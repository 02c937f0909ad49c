"""cffi builders of the project's two compiled modules, from their headers.

    orchestrator._tickloop   engine/tickloop.h + engine/tickloop.c  (the tick loop)
    orchestrator._fmilog     fmi/fmilog.h + fmi/fmilog.c            (FMU log capture)

Each header is the one source of truth of its module's C interface: it is handed to
``FFI.cdef`` as it is, less the preprocessor lines cdef cannot read (the include guard
and the includes; only ``#define NAME <integer>`` lines are kept), so the compiled module
carries every constant, struct and function the Python side uses, laid out by the C
compiler. Each module also exports ``rt_build_id()``, a hash of its header and sources,
by which the loader (orchestrator/native.py) knows it was built from the files beside it.

Used at install time by setup.py (``cffi_modules``; cffi runs this file on its own, so it
imports nothing from the project) and, for a source checkout that was not installed, by
orchestrator/native.py to build the same module into a cache on first use.
"""
from __future__ import annotations

import hashlib
import re
from pathlib import Path

HERE = Path(__file__).resolve().parent
MODULES = {  # name: (header, source, other files the source includes)
    "tickloop": (HERE / "engine" / "tickloop.h", HERE / "engine" / "tickloop.c", (HERE / "engine" / "spin_adapt.h",)),
    "fmilog": (HERE / "fmi" / "fmilog.h", HERE / "fmi" / "fmilog.c", ()),
}
CFLAGS = ["-O2", "-std=gnu11", "-fno-wrapv"]  # the same code whichever way it is built
_DEFINE = re.compile(r"^\s*#\s*define\s+[A-Za-z_]\w*\s+-?(?:0[xX][0-9a-fA-F]+|\d+)\s*(?:/\*.*\*/\s*)?$")


def cdef_text(header: str) -> str:
    """The header as cdef reads it: preprocessor lines other than integer #defines dropped."""
    out = []
    for line in header.splitlines():
        if line.lstrip().startswith("#") and not _DEFINE.match(line):
            out.append("")  # keep line numbers for cdef's error messages
        else:
            out.append(line)
    return "\n".join(out) + "\n"


def build_id(name: str) -> str:
    """Hash of the module's header, source and compile flags (what its build depends on)."""
    digest = hashlib.sha256()
    header, source, included = MODULES[name]
    for path in (header, source, *included):
        digest.update(path.read_bytes())
    digest.update(" ".join(CFLAGS).encode())
    return digest.hexdigest()[:24]


def make_ffi(name: str):
    from cffi import FFI

    header, source, _included = MODULES[name]
    ffi = FFI()
    ffi.cdef(cdef_text(header.read_text()))
    ffi.cdef("const char *rt_build_id(void);")
    ffi.set_source(
        f"orchestrator._{name}",
        f'#include "{source.name}"\n'
        f'const char *rt_build_id(void) {{ return "{build_id(name)}"; }}\n',
        include_dirs=[str(source.parent)],
        extra_compile_args=CFLAGS,
    )
    return ffi


def tickloop_ffi():
    return make_ffi("tickloop")


def fmilog_ffi():
    return make_ffi("fmilog")
