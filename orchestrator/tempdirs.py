"""rtcosim's private temporary folders and files, and the reclaim of those a killed run left.

Every folder (``rtcosim-run-``, ``rtcosim-ssp-``, ``rtcosim-fmu-``) and every staged output
(``.rtcosim-<pid>-*`` beside its target, mostly ``.part``) carries the pid of the process that made it:
``<prefix><pid>-<random>``. A process that ends normally removes its own; one killed by
``kill -9`` or by a crashing FMU (``--workers 0``) cannot, so the next process that makes one
of the same kind first removes those whose maker is gone (:func:`reclaim_stale`), as
``rtdb.create`` reclaims a stale database.

What is reclaimed, and only that: an entry whose name matches the pattern, that is this
user's own (``lstat``, never following a link), and whose pid is not alive. A pid reused by
an unrelated live process keeps its entry (a leak, never a wrong removal); the next reclaim
after that process ends removes it. Staged outputs of a killed run are partial files that
were never published (the target kept its previous content), so removing them loses no
result.
"""
from __future__ import annotations

import os
import re
import shutil
import stat
import tempfile
import threading

from rtdb.database import process_alive

__all__ = ["make_dir", "make_part_file", "reclaim_stale", "FOLDER_PREFIXES"]

#: The kinds of temporary folders rtcosim makes under the system temp folder.
FOLDER_PREFIXES = ("rtcosim-run-", "rtcosim-ssp-", "rtcosim-fmu-")
_FOLDER_RE = re.compile(r"^rtcosim-(?:run|ssp|fmu)-(\d+)-")
_PART_RE = re.compile(r"^\.rtcosim-(\d+)-")

_lock = threading.Lock()
_reclaimed: set[tuple[str, str]] = set()  # (folder, kind) already reclaimed by this process


def reclaim_stale(folder: str | None = None, *, parts: bool = False) -> list[str]:
    """Remove the stale rtcosim entries of ``folder`` (default: the temp folder): temporary
    folders, or with ``parts`` staged outputs. Returns the paths removed. Never raises for
    an entry it cannot inspect or remove (that one is left as it is)."""
    folder = folder or tempfile.gettempdir()
    pattern = _PART_RE if parts else _FOLDER_RE
    removed = []
    uid = os.getuid()
    try:
        entries = list(os.scandir(folder))
    except OSError:
        return removed
    for entry in entries:
        match = pattern.match(entry.name)
        if not match:
            continue
        try:
            st = entry.stat(follow_symlinks=False)
        except OSError:
            continue
        wanted = stat.S_ISREG(st.st_mode) if parts else stat.S_ISDIR(st.st_mode)
        if not wanted or st.st_uid != uid:
            continue
        pid = int(match.group(1))
        if pid == os.getpid() or process_alive(pid):
            continue
        try:
            if parts:
                os.unlink(entry.path)
            else:
                shutil.rmtree(entry.path)  # fd-based on Linux: never follows a link inside
        except OSError:
            continue
        removed.append(entry.path)
    return removed


def _reclaim_once(folder: str, parts: bool) -> None:
    key = (folder, "parts" if parts else "dirs")
    with _lock:
        if key in _reclaimed:
            return
        _reclaimed.add(key)
    reclaim_stale(folder, parts=parts)


def make_dir(prefix: str, *, dir: str | None = None) -> str:
    """A new private folder ``<dir>/<prefix><pid>-<random>`` (mode 0700, ``mkdtemp``), after
    reclaiming, once per process and folder, the stale ones of dead processes."""
    if prefix not in FOLDER_PREFIXES:
        raise ValueError(f"unknown temporary folder kind {prefix!r}")
    parent = dir or tempfile.gettempdir()
    _reclaim_once(parent, parts=False)
    return tempfile.mkdtemp(prefix=f"{prefix}{os.getpid()}-", dir=parent)


def make_part_file(folder: str, suffix: str) -> tuple[int, str]:
    """``(fd, path)`` of a new staged output ``<folder>/.rtcosim-<pid>-<random><suffix>``
    (``mkstemp``: mode 0600, created exclusively), after reclaiming the stale ones of dead
    processes in that folder once per process. ``suffix``: usually ``.part`` (``.png`` where
    a library picks the format by the name)."""
    _reclaim_once(os.path.abspath(folder), parts=True)
    return tempfile.mkstemp(dir=folder, prefix=f".rtcosim-{os.getpid()}-", suffix=suffix)
