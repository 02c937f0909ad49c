"""Output files: every file rtcosim writes goes through here (and the input checks that
keep a reader from blocking on a FIFO or a device).

Rules for an output path (``check_target``), checked before anything is written:

* the folder must exist;
* the target is either nothing (a new file) or a **regular file**; a directory, a
  device node, a FIFO or a socket is refused with one line naming the path;
* a read-only existing file (no write bit, also for root) is refused: "is read-only;
  remove it or choose another path"; it is never silently overwritten;
* **symbolic links are followed to a regular file, and that file is replaced, never the
  link itself** (so a link ``latest.csv -> runs/42.csv`` keeps pointing at the new
  ``runs/42.csv``); a dangling link, or a link to anything but a regular file, is
  refused.

Writing (``write_atomic``, ``AtomicOutput``): a temporary file in the folder of the
file that will be replaced, written, fsynced and renamed over it with ``os.replace``, so a
reader sees either the previous content or the complete new file. The target is
checked again just before the rename. On any write error (a full disk, a quota, an I/O
error) the target keeps its previous content, the temporary file is removed and the
error names the path: "no space left on device writing X; free space or write elsewhere".
A replaced file keeps its permission bits; a new one gets 0666 less the umask.
"""
from __future__ import annotations

import errno
import os
import stat

from orchestrator.errors import ConfigError
from orchestrator.tempdirs import make_part_file

__all__ = ["OutputError", "check_target", "write_atomic", "AtomicOutput", "check_distinct", "check_input_file",
           "read_input_bytes", "estimate_csv_bytes", "check_csv_space", "GB"]

GB = 1 << 30


class OutputError(ConfigError):
    """An output path that may not be written, or a write that failed (the target is unchanged)."""


_KINDS = ((stat.S_ISDIR, "a folder", "give a file name inside it"),
          (stat.S_ISCHR, "a character device", "choose a regular file"),
          (stat.S_ISBLK, "a block device", "choose a regular file"),
          (stat.S_ISFIFO, "a FIFO (named pipe)", "choose a regular file"),
          (stat.S_ISSOCK, "a socket", "choose a regular file"))


def _kind(mode: int) -> tuple[str, str] | None:
    for test, name, todo in _KINDS:
        if test(mode):
            return name, todo
    if not stat.S_ISREG(mode):
        return "not a regular file", "choose a regular file"
    return None


def check_target(path, what: str = "output") -> str:
    """The absolute path of the file that writing ``path`` will create or replace (for a
    symbolic link: the regular file it points to); raises OutputError when it may not be
    written (see the module docstring)."""
    text = os.fspath(path)
    if not str(text).strip():
        raise OutputError(f"{what}: empty file name; give a path")
    full = os.path.abspath(text)
    try:
        lst = os.lstat(full)
    except FileNotFoundError:
        lst = None
    except OSError as exc:
        raise OutputError(f"{text}: cannot use it as {what} ({exc.strerror}); choose another path") from None
    target = full
    if lst is not None and stat.S_ISLNK(lst.st_mode):
        real = os.path.realpath(full)
        try:
            st = os.stat(full)
        except OSError:
            raise OutputError(f"{text}: is a dangling symbolic link (to {os.readlink(full)}); remove it or choose "
                              "another path") from None
        kind = _kind(st.st_mode)
        if kind:
            raise OutputError(f"{text}: is a symbolic link to {kind[0]} ({real}); remove it or choose another path")
        target, lst = real, st
    folder = os.path.dirname(target)
    if not os.path.isdir(folder):
        raise OutputError(f"{text}: folder {folder} does not exist; create it or write elsewhere")
    if lst is not None:
        kind = _kind(lst.st_mode)
        if kind:
            raise OutputError(f"{text}: is {kind[0]}, not a file rtcosim may replace; {kind[1]}")
        if not lst.st_mode & 0o222 or not os.access(target, os.W_OK):
            raise OutputError(f"{text}: is read-only; remove it or choose another path")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise OutputError(f"{text}: folder {folder} is not writable; choose another folder")
    return target


def _write_error(text: str, exc: OSError) -> OutputError:
    if exc.errno in (errno.ENOSPC, errno.EDQUOT):
        return OutputError(f"no space left on device writing {text}; free space or write elsewhere")
    return OutputError(f"{text}: cannot write ({exc.strerror or exc}); the previous content is kept; "
                       "check the path or write elsewhere")


def _mode_for(target: str) -> int:
    try:
        return os.stat(target).st_mode & 0o7777
    except OSError:
        mask = os.umask(0)
        os.umask(mask)
        return 0o666 & ~mask


class AtomicOutput:
    """A file written progressively and published whole: ``write`` (str or bytes, by
    ``binary``), then ``commit()`` (fsync, rename into place) or ``discard()``.
    ``temp_path`` may also be handed to a library that writes a file by name
    (``write_into_temp``)."""

    def __init__(self, path, *, what: str = "output", binary: bool = False, suffix: str = ".part"):
        self.text = os.fspath(path)
        self.what = what
        self.target = check_target(path, what)
        folder = os.path.dirname(self.target)
        try:
            fd, self.temp_path = make_part_file(folder, suffix)
        except OSError as exc:
            raise _write_error(self.text, exc) from None
        self._fh = os.fdopen(fd, "wb" if binary else "w", newline=None if binary else "")
        self.closed = False

    def write(self, data) -> None:
        try:
            self._fh.write(data)
        except OSError as exc:
            self.discard()
            raise _write_error(self.text, exc) from None

    def commit(self) -> str:
        """Flush, fsync and rename over the target (checked again first); returns the target."""
        if self.closed:
            return self.target
        try:
            if self._fh is not None:
                self._fh.flush()
                os.fsync(self._fh.fileno())
                self._fh.close()
                self._fh = None
            else:  # written by name (close_temp): make it durable all the same
                fd = os.open(self.temp_path, os.O_RDONLY)
                try:
                    os.fsync(fd)
                finally:
                    os.close(fd)
            target = check_target(self.text, self.what)  # nothing planted there meanwhile
            os.chmod(self.temp_path, _mode_for(target))
            os.replace(self.temp_path, target)
        except OSError as exc:
            self.discard()
            raise _write_error(self.text, exc) from None
        except BaseException:
            self.discard()
            raise
        self.closed = True
        return target

    def discard(self) -> None:
        if self.closed:
            return
        self.closed = True
        if self._fh is not None:
            try:
                self._fh.close()
            except OSError:
                pass
            self._fh = None
        try:
            os.unlink(self.temp_path)
        except OSError:
            pass

    def failed(self, exc: OSError) -> OutputError:
        """Discard the temp file; the error to raise for ``exc`` (naming the path)."""
        self.discard()
        return _write_error(self.text, exc)

    def close_temp(self) -> str:
        """Close the temp file (for a library that then writes ``temp_path`` by name)."""
        if self._fh is not None:
            self._fh.close()
            self._fh = None
        return self.temp_path

    def __enter__(self):
        return self

    def __exit__(self, kind, exc, tb):
        if kind is None:
            self.commit()
        else:
            self.discard()
        return False


def write_atomic(path, data, *, what: str = "output") -> str:
    """Write ``data`` (bytes or str) to ``path`` atomically; returns the file replaced."""
    with AtomicOutput(path, what=what, binary=isinstance(data, (bytes, bytearray, memoryview))) as out:
        out.write(data)
    return out.target


def check_distinct(outputs: dict, inputs: dict | None = None) -> None:
    """Two outputs of one run may not be one file, nor may an output be one of the run's
    inputs (compared by real path: links and relative spellings count). ``outputs`` and
    ``inputs``: label (e.g. '--out') -> path or None."""
    seen: dict[str, str] = {}
    for label, path in (inputs or {}).items():
        if path:
            seen.setdefault(os.path.realpath(path), f"the input {label} {path}")
    for label, path in outputs.items():
        if not path:
            continue
        real = os.path.realpath(path)
        if real in seen:
            raise OutputError(f"{label} {path}: is the same file as {seen[real]}; give each output its own path")
        seen[real] = f"{label} {path}"


def check_input_file(path, what: str = "input") -> None:
    """Refuse an input that is not a regular file (a FIFO or a device would block or never end)."""
    text = os.fspath(path)
    try:
        st = os.stat(text)
    except OSError:
        return  # the reader says what is wrong with a missing or unreadable file
    kind = _kind(st.st_mode)
    if kind:
        raise OutputError(f"{text}: is {kind[0]}, not a file; give a regular {what} file")


def read_input_bytes(path, what: str = "input") -> bytes:
    """The bytes of a regular file; refuses FIFOs, devices, sockets and directories without
    blocking (opened non-blocking, checked on the open descriptor). OSError for the rest."""
    text = os.fspath(path)
    check_input_file(text, what)
    fd = os.open(text, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    try:
        st = os.fstat(fd)
        kind = _kind(st.st_mode)
        if kind:
            raise OutputError(f"{text}: is {kind[0]}, not a file; give a regular {what} file")
        os.set_blocking(fd, True)
        with os.fdopen(fd, "rb", closefd=False) as f:
            return f.read()
    finally:
        os.close(fd)


def estimate_csv_bytes(rows: int, columns: int) -> int:
    """A CSV's size: about 20 bytes per cell (full-precision floats), plus the time column."""
    return int(rows) * (int(columns) + 1) * 20


def _size(n: float) -> str:
    for unit, k in (("TB", 1 << 40), ("GB", GB), ("MB", 1 << 20), ("kB", 1 << 10)):
        if n >= k:
            return f"{n / k:.1f} {unit}"
    return f"{int(n)} bytes"


def check_csv_space(path, rows: int, columns: int, *, force: bool = False, option: str = "--out") -> str | None:
    """Refuse a CSV whose estimated size exceeds the free space of its file system (unless
    ``force``); returns a note when it is above 1 GB (else None)."""
    est = estimate_csv_bytes(rows, columns)
    target = check_target(path, option)
    try:
        vfs = os.statvfs(os.path.dirname(target))
        free = vfs.f_bavail * vfs.f_frsize
    except OSError:
        free = None
    if free is not None and est > free and not force:
        raise OutputError(f"{option} {path}: the CSV would be about {_size(est)} ({rows} rows x {columns + 1} "
                          f"columns), more than the {_size(free)} free there; write fewer rows (--every, --signals, "
                          "--stop-time), write elsewhere, or add --force-size")
    if est > GB:
        return (f"{option} {path}: the CSV will be about {_size(est)} ({rows} rows x {columns + 1} columns)"
                + (f"; {_size(free)} free there" if free is not None else ""))
    return None
