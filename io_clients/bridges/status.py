"""The bridges' status, for `rtcosim io status` and the GUI: each bridge process publishes
its endpoints' counters into the running system's RTDB (``db.publish_status("io", ...)``,
the database's client status section, see rtdb.layout) a few times a second, and takes
them back when it ends; a reader finds them with ``read_status`` (through ``rtdb`` only).
A status bigger than a slot loses its per-signal lists (the counts stay)."""
from __future__ import annotations

import rtdb
from rtdb.errors import RtdbError

__all__ = ["RtdbStatus", "read_status", "KIND"]

KIND = "io"


class RtdbStatus:
    """The status of one bridge process in its system's RTDB. ``write`` (the bridge's
    ticker thread), ``remove`` when the bridge ends (safe twice)."""

    def __init__(self, db):
        self.db = db
        self.failed: str | None = None  # why the last write did not land (shown by nobody, kept for tests)

    def write(self, data: dict) -> None:
        try:
            self.db.publish_status(KIND, data)
            self.failed = None
        except RtdbError as exc:
            if "does not fit" in str(exc):  # too many stale signals to list: the counts alone
                slim = {**data, "endpoints": [{**ep, "stale": ep.get("stale", [])[:8], "stale_truncated": True}
                                              for ep in data.get("endpoints", [])]}
                try:
                    self.db.publish_status(KIND, slim)
                    self.failed = None
                    return
                except RtdbError as again:
                    exc = again
            self.failed = str(exc)  # best effort: the bridge goes on

    def remove(self) -> None:
        try:
            self.db.clear_status(KIND)
        except RtdbError:
            pass


def read_status(system: str | None = None) -> list[dict]:
    """The status of every live bridge (of ``system``, or of every running system), oldest
    pid first; each a dict with system, mapping, pid, tick, state, endpoints."""
    names = [system] if system is not None else rtdb.list_systems()
    out = []
    for name in names:
        try:
            db = rtdb.attach(name)
        except (RtdbError, OSError):
            continue
        try:
            out += db.client_status(KIND)
        except RtdbError:
            pass
        finally:
            db.close()
    return out
