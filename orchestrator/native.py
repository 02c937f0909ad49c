"""The project's compiled modules and the constants of their C headers.

Two cffi modules (out-of-line API mode), each built from one header that is the source
of truth of its C interface (see orchestrator/_build_native.py):

    orchestrator._tickloop   engine/tickloop.h   the compiled tick loop
    orchestrator._fmilog     fmi/fmilog.h        FMU log capture

They are compiled when the package is installed (``pip install .`` or ``pip install -e
.``, setup.py), so a bench PC needs no compiler at run time. ``load(name)`` returns the
module's ``(ffi, lib)`` after checking that it was built from the header and source
beside it (``rt_build_id``). When it was not (a source checkout that was never
installed, or a source edited since), the same module is built on first use with gcc
into a per-user cache keyed by that hash; a failed build or an unwritable cache is a
one-line BuildError saying what to do.

``TICKLOOP`` and ``FMILOG`` hold the integer ``#define``s of the headers, read from the
header text (no compiled module needed), under their names without the ``TL_``/``RT_``
prefix: ``TICKLOOP.WIRE_F64``, ``TICKLOOP.ST_TERMINATED``. The loader checks that the
compiled module has the same values.
"""
from __future__ import annotations

import contextlib
import importlib
import importlib.machinery
import importlib.util
import io
import os
import re
import shutil
import subprocess
import sys
import sysconfig
import tempfile
from pathlib import Path
from types import SimpleNamespace

from orchestrator import _build_native as _builder
from orchestrator.errors import BuildError

__all__ = ["TICKLOOP", "FMILOG", "load", "cache_dir", "header_defines"]

_PREFIX = {"tickloop": "TL_", "fmilog": "RT_"}
_DEFINE = re.compile(r"^\s*#\s*define\s+([A-Za-z_]\w*)\s+(-?(?:0[xX][0-9a-fA-F]+|\d+))\b")
_loaded: dict[str, tuple] = {}


def header_defines(name: str) -> dict[str, int]:
    """The integer ``#define``s of module ``name``'s header, by their full names."""
    header = _builder.MODULES[name][0]
    out = {}
    for line in header.read_text().splitlines():
        m = _DEFINE.match(line)
        if m:
            out[m.group(1)] = int(m.group(2), 0)
    return out


def _constants(name: str) -> SimpleNamespace:
    prefix = _PREFIX[name]
    return SimpleNamespace(**{k[len(prefix):]: v for k, v in header_defines(name).items() if k.startswith(prefix)})


TICKLOOP = _constants("tickloop")
FMILOG = _constants("fmilog")


def cache_dir() -> Path:
    base = os.environ.get("RTCOSIM_CACHE") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.expanduser("~/.cache"), "rtcosim")
    return Path(base) / "native"


def load(name: str):
    """``(ffi, lib)`` of the compiled module ``name`` ('tickloop' or 'fmilog'), built from
    the header and source beside this file (see the module docstring)."""
    if name in _loaded:
        return _loaded[name]
    want = _builder.build_id(name)
    module = None
    try:
        module = importlib.import_module(f"orchestrator._{name}")
    except ImportError:
        pass
    if module is None or module.ffi.string(module.lib.rt_build_id()).decode() != want:
        module = _build_in_cache(name, want)
    ffi, lib = module.ffi, module.lib
    for key, value in header_defines(name).items():
        if getattr(lib, key, None) != value:
            raise BuildError(f"orchestrator._{name}: constant {key} is {getattr(lib, key, None)} in the compiled "
                             f"module but {value} in {_builder.MODULES[name][0].name}; "
                             "reinstall with `pip install -e .`")
    _loaded[name] = (ffi, lib)
    return ffi, lib


def _build_in_cache(name: str, build_id: str):
    """Build orchestrator._<name> with gcc into the cache (once per source hash) and import it."""
    header, source, _included = _builder.MODULES[name]
    suffix = importlib.machinery.EXTENSION_SUFFIXES[0]
    folder = cache_dir() / f"{name}-{build_id}-{sys.implementation.cache_tag}"
    target = folder / f"_{name}{suffix}"
    if not target.exists():
        compiler = os.environ.get("CC", "gcc").split()[0]
        if not shutil.which(compiler):
            raise BuildError(f"orchestrator._{name} is not built for this checkout and there is no C compiler "
                             f"({compiler}) to build it: install rtcosim with `pip install -e .` (which builds it), "
                             "or install gcc")
        try:
            folder.mkdir(parents=True, exist_ok=True)
            fd, tmp = tempfile.mkstemp(dir=folder, suffix=".so.part")
            os.close(fd)
        except OSError as exc:
            raise BuildError(f"cannot write the native build cache {folder} ({exc.strerror}) to build "
                             f"orchestrator._{name} with {compiler}: set RTCOSIM_CACHE to a writable folder, or "
                             "install rtcosim with `pip install -e .` so nothing is built at run time") from None
        c_file = folder / f"_{name}.{os.getpid()}.c"
        try:
            try:
                with contextlib.redirect_stdout(io.StringIO()):  # cffi says "generating ..."
                    _builder.make_ffi(name).emit_c_code(str(c_file))
            except ImportError:
                raise BuildError(f"building orchestrator._{name} needs cffi: "
                                 "`pip install -e .` installs it") from None
            cmd = [compiler, "-shared", "-fPIC", *_builder.CFLAGS, f"-I{sysconfig.get_paths()['include']}",
                   f"-I{source.parent}", "-o", tmp, str(c_file)]
            proc = subprocess.run(cmd, capture_output=True, text=True)
            if proc.returncode != 0:
                first = next((ln for ln in proc.stderr.splitlines() if "error" in ln), proc.stderr.strip()[:300])
                raise BuildError(f"building orchestrator._{name} from {source} with {compiler} failed: "
                                 f"{first.strip()}; install gcc and the Python headers, or reinstall rtcosim "
                                 "with `pip install -e .`")
            os.replace(tmp, target)  # atomic: a process starting now never loads half a library
        finally:
            for leftover in (tmp, c_file):
                try:
                    os.unlink(leftover)
                except OSError:
                    pass
    spec = importlib.util.spec_from_file_location(f"orchestrator._{name}", target)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module
