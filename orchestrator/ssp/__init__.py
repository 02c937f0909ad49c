"""System descriptions: SSP 1.0/2.0 (.ssp archives, .ssd files) and libcosim's
OspSystemStructure.xml, read into the frozen data of :mod:`orchestrator.ssp.model`.

    system = load_system("bench.ssp")          # temp folders live until the interpreter exits

    with open_system("bench.ssp") as system:   # temp folders removed when the block ends
        ...

Both raise :class:`orchestrator.errors.ValidationError` whose ``problems`` lists every
problem found in all files at once, one line each:
``file:line: element/attribute: what is wrong; what to do``.
"""
from __future__ import annotations

import os
from collections.abc import Iterator
from contextlib import contextmanager

from ..units import Unit, conversion
from .archive import MAX_MEMBERS, MAX_TOTAL_BYTES, Workspace
from .model import (Component, Connection, Connector, DataBinding, Enumeration, ParameterValue, SystemStructure,
                    Transformation)
from .reader import load_into

__all__ = [
    "load_system", "open_system", "conversion", "MAX_MEMBERS", "MAX_TOTAL_BYTES",
    "Component", "Connection", "Connector", "DataBinding", "Enumeration", "ParameterValue",
    "SystemStructure", "Transformation", "Unit",
]


def load_system(path: str | os.PathLike[str], *, allow_external: bool = False) -> SystemStructure:
    """Read the system description at ``path`` (.ssp, .ssd, OspSystemStructure.xml, or a folder
    holding one of them).

    Files extracted from an archive stay on disk until the interpreter exits (the
    returned component sources point there); use :func:`open_system` to remove them
    earlier. Nothing is left behind when loading fails. A package (.ssp) is self-contained:
    a reference out of it ('../', an absolute path, file:) is refused unless ``allow_external``."""
    ws = Workspace()
    try:
        return load_into(path, ws, allow_external=allow_external)
    except BaseException:
        ws.close()
        raise


@contextmanager
def open_system(path: str | os.PathLike[str], *, allow_external: bool = False) -> Iterator[SystemStructure]:
    """Like :func:`load_system`, but removes the extracted files when the block ends."""
    ws = Workspace()
    try:
        yield load_into(path, ws, allow_external=allow_external)
    finally:
        ws.close()
