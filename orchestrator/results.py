"""Result observers: read-only consumers of committed ticks that never hold up the step.

Observers get their rows from the RTDB's history ring (engine.coordinator.Feeder).
``CsvResult`` writes the drained rows: a ``time``
column, then one column per selected signal by its dotted name. It writes to a
temporary file renamed into place by ``finish()`` (orchestrator.outputs: only over a
regular file or nothing), so a reader never sees a half-written file, and what was
computed before a failure is still kept.
"""
from __future__ import annotations

import csv
import fnmatch
import io
import os

import numpy as np

from orchestrator.fmi.description import STORE_F64, STORE_I64, STORE_STR
from orchestrator.outputs import AtomicOutput
from orchestrator.plan import Signal, SystemPlan
from rtdb.codec import STR_WORDS, csv_text_cell as _csv_cell, decode_str, format_time

__all__ = ["TickRecorder", "CsvResult", "select_signals"]


def select_signals(plan: SystemPlan, patterns: list[str] | None = None, *, parameters: bool = False) -> list[Signal]:
    """Signals to record: those matching any glob pattern, else every input, output and
    system connector (and parameters when asked)."""
    chosen = []
    for s in plan.signals:
        if s.store not in (STORE_F64, STORE_I64, STORE_STR):
            continue
        if patterns:
            if any(fnmatch.fnmatchcase(s.name, p) for p in patterns):
                chosen.append(s)
        elif parameters or s.causality in ("input", "output", "system_input", "system_output"):
            chosen.append(s)
    return chosen


class TickRecorder:
    """Every recorded tick of an Engine stepped directly (a script or test without a run):
    buffers for the compiled loop's store copies (capacity rows; back-pressure: the loop
    stops at a full buffer until drained). Runs give observers the RTDB history instead."""

    def __init__(self, engine, *, every: int = 1, capacity: int = 4096):
        plan = engine.plan
        self.plan = plan
        self.f64 = np.zeros((capacity, max(1, plan.n_f64)))
        self.i64 = np.zeros((capacity, max(1, plan.n_i64)), dtype=np.int64)
        self.ticks = np.zeros(capacity, dtype=np.int64)
        self.every = every
        engine.loop.set_recorder(self.f64, self.i64, self.ticks, every)
        self._loop = engine.loop

    def drain(self):
        """Return (ticks, f64 rows, i64 rows) recorded since the last drain (copies)."""
        n = self._loop.take_records()
        return self.ticks[:n].copy(), self.f64[:n].copy(), self.i64[:n].copy()


class CsvResult:
    def __init__(self, path: str, plan: SystemPlan, signals: list[Signal]):
        self.path = os.path.abspath(path)
        self.plan = plan
        self.signals = signals
        # a regular file or nothing at the target (orchestrator.outputs), checked now and at the rename
        self._out = AtomicOutput(path, what="--out", suffix=".csv.part")
        self._tmp = self._out.temp_path
        self._fh = self._out
        # names may hold commas (``tire.CURVE[2,2]``): the header is quoted as CSV needs
        header = io.StringIO()
        csv.writer(header, lineterminator="\n").writerow(["time"] + [s.name for s in signals])
        self._fh.write(header.getvalue())
        self._f_cols = [(i, s.slot) for i, s in enumerate(signals) if s.store == STORE_F64]
        self._i_cols = [(i, s.slot, s.type) for i, s in enumerate(signals) if s.store == STORE_I64]
        self._s_cols = [(i, s.slot) for i, s in enumerate(signals) if s.store == STORE_STR]
        self.rows = 0

    def write(self, ticks: np.ndarray, f64: np.ndarray, i64: np.ndarray) -> None:
        t0, h = self.plan.start_time, self.plan.base_step
        width = len(self.signals)
        out = []
        for r, n in enumerate(ticks.tolist()):
            cells = [""] * width
            frow = f64[r]
            irow = i64[r]
            for i, slot in self._f_cols:
                cells[i] = repr(float(frow[slot]))
            for i, slot, typ in self._i_cols:
                v = int(irow[slot])
                cells[i] = str(v + 2**64 if (typ == "UInt64" and v < 0) else v)
            for i, slot in self._s_cols:  # text, quoted as CSV needs (commas, quotes, line breaks)
                cells[i] = _csv_cell(decode_str(irow[slot:slot + STR_WORDS]))
            t = format_time(t0, h, n)  # t0 + n*h from the tick count, exact (no float noise)
            out.append(t + "," + ",".join(cells) if cells else t)
        if out:
            self._fh.write("\n".join(out) + "\n")
        self.rows += len(out)

    def finish(self) -> None:
        """Flush and rename into place (keeps what was computed even after a failure); on a
        write error the target keeps its previous content and the error names it."""
        if self._fh is None:
            return
        self._fh = None
        self._out.commit()

    def discard(self) -> None:
        if self._fh is not None:
            self._fh = None
            self._out.discard()
