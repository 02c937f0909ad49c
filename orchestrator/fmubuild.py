"""Build FMUs from C sources: the project's own set-up, so no binary is ever committed.

A source folder holds ``modelDescription.xml`` and ``sources/*.c``. An optional
``build.json`` beside them adds ``{"sources": [globs relative to the folder],
"include_dirs": [...], "libraries": ["m"], "generate": [...]}`` for code shared between FMUs.
Each ``generate`` entry, ``{"file": "model_vars.h", "command": ["python", "gen.py", ...],
"inputs": [...]}``, is a header made at build time: the command runs in the source folder
(``python`` is this interpreter) and its standard output is the header, found by
``#include "model_vars.h"`` and packed into the archive's ``sources/`` (so nothing generated
is committed). ``inputs`` (optional, globs relative to the folder) are every file the command
reads: while they and the command are unchanged, the header of the FMU built before is
reused and the command does not run (``force`` runs it all the same). The FMI
headers come from fmpy (``fmpy/c-code``). The result is a standard .fmu archive with
the binary for this platform (``linux64`` for FMI 2.0, ``x86_64-linux`` for FMI 3.0)
and the sources, as a supplier would deliver it.

Builds are incremental: an FMU is rebuilt only when a source, the model description
or the build options changed (a content hash is stored inside the archive's folder
name-neutral ``sources/.buildhash`` entry). Writes go through ``orchestrator.outputs``
(a temporary file renamed into place), so a failed or concurrent build never leaves a
half-written FMU or SSP archive.
"""
from __future__ import annotations

import glob
import hashlib
import json
import os
import platform
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path

from lxml import etree

from orchestrator.errors import BuildError
from orchestrator.outputs import AtomicOutput, write_atomic

__all__ = ["build_fmu", "fmi_headers_dir", "platform_folder"]


def fmi_headers_dir() -> Path:
    """Folder holding fmi2Functions.h and fmi3Functions.h (shipped with fmpy)."""
    import fmpy

    return Path(fmpy.__file__).parent / "c-code"


def platform_folder(fmi_version: str) -> str:
    """Binary folder name for this machine, per the FMI standard of that version."""
    machine = platform.machine().lower()
    if not sys.platform.startswith("linux"):
        raise BuildError(f"building FMUs is supported on Linux only, not {sys.platform}")
    if fmi_version.startswith("2"):
        return "linux64" if machine in ("x86_64", "amd64", "aarch64") else "linux32"
    arch = {"amd64": "x86_64", "arm64": "aarch64"}.get(machine, machine)
    return f"{arch}-linux"


def _read_identity(md_path: Path) -> tuple[str, str]:
    try:
        root = etree.parse(str(md_path)).getroot()
    except (OSError, etree.XMLSyntaxError) as exc:
        raise BuildError(f"{md_path}: cannot read the model description ({exc})") from None
    version = root.get("fmiVersion", "")
    # a Model Exchange-only FMU names its binary in <ModelExchange>
    iface = next((el for el in (root.find("CoSimulation"), root.find("ModelExchange"))
                  if el is not None and el.get("modelIdentifier")), None)
    if iface is None:
        raise BuildError(f"{md_path}: neither <CoSimulation modelIdentifier=...> nor <ModelExchange "
                         "modelIdentifier=...> is given; add one")
    return version, iface.get("modelIdentifier")


def _build_options(src_dir: Path) -> dict:
    opts = {"sources": ["sources/*.c"], "include_dirs": [], "libraries": ["m"], "generate": []}
    bj = src_dir / "build.json"
    if bj.exists():
        try:
            opts.update(json.loads(bj.read_text()))
        except ValueError as exc:
            raise BuildError(f"{bj}: not valid JSON ({exc})") from None
    generate = opts["generate"]

    def strings(value) -> bool:
        return isinstance(value, list) and all(isinstance(a, str) for a in value)

    if not isinstance(generate, list) or not all(
            isinstance(g, dict) and {"file", "command"} <= set(g) <= {"file", "command", "inputs"}
            and isinstance(g["file"], str) and g["file"] == Path(g["file"]).name and g["file"].endswith(".h")
            and strings(g["command"]) and g["command"] and strings(g.get("inputs", []))
            for g in generate):
        raise BuildError(f'{bj}: "generate" must be a list of {{"file": "NAME.h", "command": ["program", ...], '
                         '"inputs": ["glob", ...]}} (a bare header name, the command that prints it, optionally '
                         "the files it reads)")
    return opts


def _inputs_key(src_dir: Path, g: dict) -> str | None:
    """The digest of a generate entry's command and declared inputs; None without ``inputs``."""
    if "inputs" not in g:
        return None
    digest = hashlib.sha256(json.dumps(g["command"]).encode())
    for pattern in g["inputs"]:
        paths = sorted(glob.glob(str(src_dir / pattern)))
        if not paths:
            raise BuildError(f"{src_dir / 'build.json'}: generate input {pattern} matches no file")
        for p in paths:
            digest.update(pattern.encode())
            digest.update(Path(p).read_bytes())
    return digest.hexdigest()


def _previous_headers(out_path: Path) -> dict[str, tuple[str, bytes]]:
    """``{file: (inputs key, text)}`` of the headers generated for the FMU built before, if any."""
    try:
        with zipfile.ZipFile(out_path) as zf:
            lines = zf.read("sources/.buildhash").decode().splitlines()[1:]
            return {name: (key, zf.read(f"sources/{name}"))
                    for name, key in (line.split(" ", 1) for line in lines if " " in line)}
    except (OSError, KeyError, ValueError, zipfile.BadZipFile):
        return {}


def _generated_headers(src_dir: Path, generate: list[dict], out_path: Path,
                       reuse: bool) -> tuple[dict[str, bytes], dict]:
    """``({file: text}, {file: inputs key})`` of the build.json's generated headers: each
    command's standard output, or (``reuse``) the previous build's header while its inputs are
    unchanged."""
    headers, keys = {}, {}
    previous = _previous_headers(out_path) if reuse and any("inputs" in g for g in generate) else {}
    for g in generate:
        key = _inputs_key(src_dir, g)
        if key is not None:
            keys[g["file"]] = key
            if previous.get(g["file"], ("", b""))[0] == key:
                headers[g["file"]] = previous[g["file"]][1]
                continue
        cmd = [sys.executable if a == "python" else a for a in g["command"][:1]] + g["command"][1:]
        what = f"{src_dir / 'build.json'}: generating {g['file']} with {' '.join(g['command'])}"
        try:
            proc = subprocess.run(cmd, cwd=src_dir, capture_output=True, timeout=120, check=False)
        except (OSError, subprocess.TimeoutExpired) as exc:
            raise BuildError(f"{what} failed: {exc}") from None
        if proc.returncode != 0:
            err = proc.stderr.decode(errors="replace").strip().splitlines()
            raise BuildError(f"{what} failed (exit {proc.returncode}): {err[-1] if err else 'no message'}")
        headers[g["file"]] = proc.stdout
    return headers, keys


def build_fmu(src_dir: str | os.PathLike, out_path: str | os.PathLike, *, force: bool = False,
              cflags: tuple[str, ...] = ("-O2",)) -> Path:
    """Compile the FMU in ``src_dir`` into ``out_path`` (a .fmu file) and return its path."""
    src_dir = Path(src_dir).resolve()
    out_path = Path(out_path).resolve()
    md_path = src_dir / "modelDescription.xml"
    if not md_path.exists():
        raise BuildError(f"{src_dir}: no modelDescription.xml; an FMU source folder needs one")
    fmi_version, model_id = _read_identity(md_path)
    opts = _build_options(src_dir)
    sources: list[Path] = []
    for pattern in opts["sources"]:
        sources += [Path(p).resolve() for p in sorted(glob.glob(str(src_dir / pattern)))]
    if not sources:
        raise BuildError(f"{src_dir}: no C sources matched {opts['sources']}")
    include_dirs = [src_dir / "sources", fmi_headers_dir()] + [
        (src_dir / d).resolve() for d in opts["include_dirs"]]

    generated, input_keys = _generated_headers(src_dir, opts["generate"], out_path, reuse=not force)
    for name in generated:
        stale = next((d / name for d in include_dirs if (d / name).exists()), None)
        if stale is not None:
            raise BuildError(f"{stale}: {name} is generated at build time ({src_dir / 'build.json'}); "
                             "delete this copy")

    digest = hashlib.sha256()
    for p in [md_path, *sources, *sorted(h for d in include_dirs if d.is_dir() for h in d.glob("*.h"))]:
        digest.update(str(p.name).encode())
        digest.update(p.read_bytes())
    for name, text in sorted(generated.items()):
        digest.update(name.encode())
        digest.update(text)
    digest.update(json.dumps([opts, list(cflags)]).encode())
    build_hash = digest.hexdigest()
    if not force and out_path.exists():
        try:
            with zipfile.ZipFile(out_path) as zf:
                if zf.read("sources/.buildhash").decode().split("\n", 1)[0] == build_hash:
                    return out_path
        except (KeyError, zipfile.BadZipFile, OSError):
            pass

    out_path.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="rtcosim-build-") as tmp:
        so_path = Path(tmp) / f"{model_id}.so"
        generated_dir = Path(tmp) / "generated"
        generated_dir.mkdir()
        for name, text in generated.items():
            (generated_dir / name).write_bytes(text)
        cmd = ["gcc", "-shared", "-fPIC", "-std=c99", "-Wall", *cflags,
               *[f"-I{d}" for d in [generated_dir, *include_dirs]], "-o", str(so_path),
               *map(str, sources), *[f"-l{lib}" for lib in opts["libraries"]]]
        try:
            proc = subprocess.run(cmd, capture_output=True, text=True)
        except FileNotFoundError:
            raise BuildError("gcc not found: install a C compiler (e.g. apt-get install gcc)") from None
        if proc.returncode != 0:
            first = next((line for line in proc.stderr.splitlines() if "error" in line),
                         proc.stderr.strip().splitlines()[-1] if proc.stderr.strip() else "")
            raise BuildError(f"{src_dir}: compiling {model_id} failed: {first}")
        tmp_fmu = Path(tmp) / "out.fmu"
        with zipfile.ZipFile(tmp_fmu, "w", zipfile.ZIP_DEFLATED) as zf:
            zf.write(md_path, "modelDescription.xml")
            zf.write(so_path, f"binaries/{platform_folder(fmi_version)}/{model_id}.so")
            for s in sources:
                zf.write(s, f"sources/{s.name}")
            # the FMU's own headers and those of its shared include dirs (not the FMI headers),
            # so the shipped sources recompile
            for d in [include_dirs[0], *include_dirs[2:]]:
                for h in sorted(d.glob("*.h")) if d.is_dir() else []:
                    zf.write(h, f"sources/{h.name}")
            for name, text in sorted(generated.items()):
                zf.writestr(f"sources/{name}", text)
            for extra in ("README.md",):
                if (src_dir / extra).exists():
                    zf.write(src_dir / extra, f"documentation/{extra}")
            # the build hash, then the inputs key of each generated header (reused while unchanged)
            zf.writestr("sources/.buildhash", "\n".join([build_hash, *(f"{name} {key}" for name, key
                                                                       in sorted(input_keys.items()))]))
        write_atomic(out_path, tmp_fmu.read_bytes(), what="FMU")  # readers never see half an archive
    return out_path


def build_ssp_archive(ssd_dir: str | os.PathLike, fmu_dir: str | os.PathLike, out_path: str | os.PathLike) -> Path:
    """Pack ``ssd_dir`` (SystemStructure.ssd plus data files) into an .ssp archive.

    Every ``resources/<name>.fmu`` that the SSD names is taken from ``fmu_dir/<name>.fmu``
    (built before); other files of ``ssd_dir`` (parameter sets, .tir files) go in as they
    are. Written to a temporary file and renamed, so a failure leaves no partial archive.
    """
    ssd_dir, fmu_dir, out_path = Path(ssd_dir), Path(fmu_dir), Path(out_path)
    ssd = ssd_dir / "SystemStructure.ssd"
    if not ssd.exists():
        raise BuildError(f"{ssd_dir}: no SystemStructure.ssd to pack")
    root = etree.parse(str(ssd)).getroot()
    wanted = sorted({el.get("source") for el in root.iter() if (el.get("source") or "").endswith(".fmu")})
    with (AtomicOutput(out_path, what="SSP archive", binary=True) as staged,
          zipfile.ZipFile(staged.close_temp(), "w", zipfile.ZIP_DEFLATED) as zf):
        for path in sorted(ssd_dir.rglob("*")):
            if path.is_file():
                zf.write(path, path.relative_to(ssd_dir).as_posix())
        for source in wanted:
            fmu = fmu_dir / Path(source).name
            if not fmu.exists():
                raise BuildError(f"{ssd}: component source {source} has no built FMU {fmu}; "
                                 f"add fmus/{Path(source).stem}/")
            zf.write(fmu, source)
    return out_path


def build_tree(root: str | os.PathLike = ".", *, force: bool = False) -> list[Path]:
    """The project's set-up: build every ``fmus/<name>/`` into ``build/fmus/<name>.fmu``,
    then pack every ``ssp_configs/<name>/SystemStructure.ssd`` into ``ssp_configs/<name>.ssp``."""
    root = Path(root).resolve()
    out_dir = root / "build" / "fmus"
    built = []
    for src in sorted((root / "fmus").glob("*/modelDescription.xml")):
        built.append(build_fmu(src.parent, out_dir / f"{src.parent.name}.fmu", force=force))
    for ssd in sorted((root / "ssp_configs").glob("*/SystemStructure.ssd")):
        built.append(build_ssp_archive(ssd.parent, out_dir, root / "ssp_configs" / f"{ssd.parent.name}.ssp"))
    return built
