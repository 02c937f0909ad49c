"""Safe extraction of SSP archives (.ssp, zip) into private temporary folders.

Every member is checked before a single byte is written: absolute paths, paths that
climb out of the folder ('..'), symbolic links and other special files, encrypted
members, duplicates and archives that are too big (member count, total size) are all
reported at once as one :class:`ValidationError`. While writing, the real number of
bytes is counted again (a zip header can lie about sizes). On any error the half
written folder is removed before the error propagates.

Folders belong to a :class:`Workspace`; closing the workspace removes them. Folders
still alive when the interpreter exits are removed by an ``atexit`` hook, so a plain
:func:`orchestrator.ssp.load_system` (whose FMU paths point into the folder) keeps them
for the life of the process and no longer.
"""
from __future__ import annotations

import atexit
import os
import shutil
import stat
import tempfile
import threading
import zipfile

from ..errors import ValidationError
from ..tempdirs import make_dir

#: Upper limit of the sum of the uncompressed member sizes of one archive.
MAX_TOTAL_BYTES = 2 * 1024 ** 3
#: Upper limit of the number of members of one archive.
MAX_MEMBERS = 100_000
#: Longest member name accepted (characters).
MAX_NAME_LENGTH = 4096
#: Prefix of the temporary folders (under tempfile.gettempdir()).
TEMP_PREFIX = "rtcosim-ssp-"

_CHUNK = 1 << 20

_live_lock = threading.Lock()
_live_dirs: dict[str, int] = {}  # folder -> pid of the process that made it


def _remove_tree(path: str) -> None:
    shutil.rmtree(path, ignore_errors=True)


@atexit.register
def _remove_all_at_exit() -> None:
    # Only the process that made a folder removes it: a forked worker that exits normally
    # must not delete the FMUs its parent (and sibling workers) still use.
    me = os.getpid()
    with _live_lock:
        dirs = [d for d, pid in _live_dirs.items() if pid == me]
        for d in dirs:
            del _live_dirs[d]
    for d in dirs:
        _remove_tree(d)


def live_dirs() -> frozenset[str]:
    """The extraction folders that currently exist (for tests and diagnostics)."""
    with _live_lock:
        return frozenset(_live_dirs)


class Workspace:
    """Owns the temporary folders made while loading one system description."""

    def __init__(self) -> None:
        self._dirs: list[str] = []
        self._closed = False

    def new_dir(self) -> str:
        if self._closed:
            raise RuntimeError("workspace already closed")
        path = make_dir(TEMP_PREFIX)
        with _live_lock:
            _live_dirs[path] = os.getpid()
        self._dirs.append(path)
        return path

    def drop_dir(self, path: str) -> None:
        """Remove one folder of this workspace now."""
        with _live_lock:
            owner = _live_dirs.pop(path, None)
        if owner in (None, os.getpid()):
            _remove_tree(path)
        if path in self._dirs:
            self._dirs.remove(path)

    @property
    def dirs(self) -> tuple[str, ...]:
        return tuple(self._dirs)

    def close(self) -> None:
        """Remove this workspace's folders (a forked child leaves its parent's alone)."""
        for d in list(self._dirs):
            self.drop_dir(d)
        self._closed = True

    def __enter__(self) -> Workspace:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _member_parts(name: str) -> tuple[list[str] | None, str | None]:
    """Split a member name into safe path parts, or say why it is unsafe."""
    if "\x00" in name:
        return None, "its name contains a NUL character"
    if len(name) > MAX_NAME_LENGTH:
        return None, f"its name is longer than {MAX_NAME_LENGTH} characters"
    norm = name.replace("\\", "/")  # archives made on Windows sometimes use backslashes
    if norm.startswith("/") or (len(norm) >= 2 and norm[1] == ":" and norm[0].isalpha()):
        return None, "it has an absolute path"
    parts: list[str] = []
    for p in norm.split("/"):
        if p in ("", "."):
            continue
        if p == "..":
            if not parts:
                return None, "its path leads outside the archive folder ('..')"
            parts.pop()
            continue
        parts.append(p)
    return parts, None


def _kind(info: zipfile.ZipInfo) -> str:
    mode = (info.external_attr >> 16) & 0xFFFF
    fmt = stat.S_IFMT(mode)
    if info.is_dir():
        return "dir"
    if fmt == stat.S_IFLNK:
        return "symlink"
    if fmt not in (0, stat.S_IFREG, stat.S_IFDIR):
        return "special"
    return "file"


def check_archive(zf: zipfile.ZipFile, display: str) -> tuple[list[tuple[zipfile.ZipInfo, list[str]]], list[str]]:
    """Check every member; returns (plan of (member, path parts), problems)."""
    problems: list[str] = []
    infos = zf.infolist()
    todo = "rebuild the archive without it"
    if len(infos) > MAX_MEMBERS:
        problems.append(f"{display}: archive: it has {len(infos)} members, more than the limit of {MAX_MEMBERS}; "
                        "split the package or remove unused files")
        return [], problems
    plan: list[tuple[zipfile.ZipInfo, list[str]]] = []
    seen: dict[str, str] = {}
    total = 0
    for info in infos:
        parts, why = _member_parts(info.filename)
        where = f"{display}: member '{info.filename}'"
        if why is not None:
            problems.append(f"{where}: {why}; {todo} (only relative paths inside the package are allowed)")
            continue
        kind = _kind(info)
        if kind == "symlink":
            problems.append(f"{where}: it is a symbolic link; {todo}, storing the file itself instead")
            continue
        if kind == "special":
            problems.append(f"{where}: it is not a regular file or folder; {todo}")
            continue
        if info.flag_bits & 0x1:
            problems.append(f"{where}: it is encrypted; rebuild the archive without encryption")
            continue
        if not parts:
            continue  # the archive root itself
        key = "/".join(parts)
        if key in seen and kind == "file":
            problems.append(f"{where}: it has the same path as member '{seen[key]}'; {todo} (keep one of them)")
            continue
        seen[key] = info.filename
        if kind == "file":
            total += info.file_size
        plan.append((info, parts))
    if total > MAX_TOTAL_BYTES:
        problems.append(f"{display}: archive: its members add up to {total} bytes, more than the limit of "
                        f"{MAX_TOTAL_BYTES} bytes; remove unused files from the package")
    return plan, problems


def extract_archive(path: str, display: str, workspace: Workspace) -> str:
    """Extract the archive ``path`` into a new folder of ``workspace`` and return the folder.

    Raises ValidationError (listing every unsafe member) and leaves nothing behind."""
    try:
        zf = zipfile.ZipFile(path)
    except (zipfile.BadZipFile, OSError) as e:
        raise ValidationError([f"{display}: archive: cannot be opened as a zip archive ({e}); "
                               "give an .ssp file made by a zip tool, an .ssd file or an OspSystemStructure.xml"])
    with zf:
        plan, problems = check_archive(zf, display)
        if problems:
            raise ValidationError(problems)
        dest = workspace.new_dir()
        try:
            _write_members(zf, plan, dest, display)
        except BaseException:
            workspace.drop_dir(dest)
            raise
    return dest


def _write_members(zf: zipfile.ZipFile, plan: list[tuple[zipfile.ZipInfo, list[str]]], dest: str,
                   display: str) -> None:
    root = os.path.realpath(dest)
    written = 0
    for info, parts in plan:
        target = os.path.join(root, *parts)
        where = f"{display}: member '{info.filename}'"
        parent = os.path.realpath(os.path.dirname(target))
        if parent != root and not parent.startswith(root + os.sep):
            raise ValidationError([f"{where}: its path leads outside the archive folder; rebuild the archive without it"])
        try:
            if info.is_dir():
                os.makedirs(target, exist_ok=True)
                continue
            os.makedirs(os.path.dirname(target), exist_ok=True)
            with zf.open(info) as src, open(target, "xb") as out:
                while True:
                    chunk = src.read(_CHUNK)
                    if not chunk:
                        break
                    written += len(chunk)
                    if written > MAX_TOTAL_BYTES:
                        raise ValidationError([f"{where}: the archive unpacks to more than {MAX_TOTAL_BYTES} bytes; "
                                               "remove unused files from the package"])
                    out.write(chunk)
        except ValidationError:
            raise
        except (zipfile.BadZipFile, OSError, EOFError, RuntimeError, NotImplementedError) as e:
            raise ValidationError([f"{where}: cannot be extracted ({e}); rebuild the archive with a standard zip tool"])
