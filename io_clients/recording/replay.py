"""Replaying recorded signals into a live engine: :class:`ReplaySource`.

    src = ReplaySource("drive.mcap", "u,driver.*")      # the recorded signals to drive (default:
                                                         # system inputs and signals clients wrote)
    src.check(plan)                                      # every one must be writable there (plan or catalog)
    for each tick boundary n of the live run:
        for name, value in src.changes_at(n).items():
            engine.write(name, value)                    # applied at n, before n's steps

The value written at tick n is the value recorded at tick n (held from the latest
recorded tick <= n when the recording has every K-th tick only). A recorded row holds
the store as the steps of its tick saw it (client writes of that tick included), so
writing the recorded inputs of a run at the same ticks into the same system reproduces
its outputs bit for bit. ``changes_at`` gives only what changed since tick n-1 (compared
bit for bit, so a NaN or -0.0 counts too), keeping the event log short;
``values_at`` gives every chosen signal. ``change_ticks`` / ``next_change(n)`` let a run
stop its tick loop exactly where a write is due. ``profiles()`` gives the same as input
profiles that the compiled tick loop applies itself at each tick (no Python per tick,
no events logged; floats, Booleans and integers up to 2**53).
"""
from __future__ import annotations

import numpy as np

from io_clients.recording.errors import RecordingError
from io_clients.recording.reader import Recording, open_recording, python_value
from rtdb.errors import RtcosimError

__all__ = ["ReplaySource"]


class ReplaySource:
    def __init__(self, recording, pattern=None):
        self.recording = rec = recording if isinstance(recording, Recording) else open_recording(recording)
        if pattern:
            self.names = rec.select(pattern)
        else:  # the run's external inputs: the system's inputs and whatever clients wrote
            written = {e.name for e in rec.events if e.kind == "write"}
            self.names = [s.name for s in rec.signals if s.causality == "system_input" or s.name in written]
        # input profiles carry numbers: String signals are not replayed
        self.names = [n for n in self.names if rec.signal(n).cdr != "string"]
        if not self.names:
            raise RecordingError(f"{rec.path}: no recorded signal to replay"
                                 + (f" matches '{pattern}'" if pattern else
                                    " (no system input and no client write); name them with FILE:PATTERN"))
        self.signals = [rec.signal(n) for n in self.names]
        rec.load(self.names)
        self.ticks = rec.ticks.copy()
        if not len(self.ticks):
            raise RecordingError(f"{rec.path}: the recording holds no tick to replay")
        self._values = [rec.values(n) for n in self.names]
        # bit patterns for exact change detection (NaN == NaN, -0.0 != 0.0)
        bits = np.stack([v.view(np.int64) if v.dtype in (np.float64, np.uint64) else v.astype(np.int64)
                         for v in self._values], axis=1)
        changed = np.ones_like(bits, dtype=bool)
        changed[1:] = bits[1:] != bits[:-1]
        self._changed = changed
        any_change = changed.any(axis=1)
        self.change_ticks = self.ticks[any_change]

    @property
    def first_tick(self) -> int:
        return int(self.ticks[0])

    @property
    def last_tick(self) -> int:
        return int(self.ticks[-1])

    def _row(self, tick: int) -> int:
        return int(np.searchsorted(self.ticks, tick, side="right")) - 1

    def values_at(self, tick: int) -> dict:
        """Every chosen signal's value at ``tick`` (held from the latest recorded tick <= tick;
        {} before the first recorded tick)."""
        i = self._row(tick)
        if i < 0:
            return {}
        return {s.name: python_value(s, v[i]) for s, v in zip(self.signals, self._values)}

    def changes_at(self, tick: int) -> dict:
        """The chosen signals whose value at ``tick`` differs from the value at ``tick - 1``
        (all of them at the first recorded tick)."""
        i = self._row(tick)
        if i < 0 or int(self.ticks[i]) != tick:
            return {}
        row = self._changed[i]
        return {s.name: python_value(s, v[i]) for s, v, c in zip(self.signals, self._values, row) if c}

    def next_change(self, after: int) -> int | None:
        """The first tick > ``after`` at which some chosen signal changes (None: no more)."""
        j = int(np.searchsorted(self.change_ticks, after, side="right"))
        return int(self.change_ticks[j]) if j < len(self.change_ticks) else None

    def __iter__(self):
        """(tick, changes) for every tick at which something changes."""
        for t in self.change_ticks.tolist():
            yield t, self.changes_at(t)

    def profiles(self) -> list[tuple[str, list[float], list[float], bool]]:
        """The chosen signals as input profiles for the compiled tick loop (``RunOptions.profiles``
        / ``Engine(profiles=...)``): per signal (name, breakpoints in ticks, values, hold=True),
        one breakpoint per change, so the loop writes each recorded value at its tick with no
        Python per tick. A profile with ``force`` (5th element, True here) stands in for the
        signal's source: an output's commit or an input's connection no longer writes it. Values travel as float64: an integer beyond 2**53 cannot, and raises
        RecordingError (replay those with ``changes_at``)."""
        out = []
        for k, (s, v) in enumerate(zip(self.signals, self._values)):
            rows = np.nonzero(self._changed[:, k])[0]
            vals = v[rows]
            if s.cdr != "float64":
                ints = vals.astype(np.int64) if vals.dtype != np.uint64 else vals
                if len(ints) and (np.abs(ints.astype(np.float64)) > 2.0**53).any():
                    raise RecordingError(f"{self.recording.path}: '{s.name}' holds integers beyond 2**53, which an "
                                         "input profile (float64) cannot carry exactly; replay it with writes")
                vals = ints.astype(np.float64)
            out.append((s.name, self.ticks[rows].astype(np.float64).tolist(), vals.astype(np.float64).tolist(), True,
                        True))
        return out

    def check(self, system) -> None:
        """Raise RecordingError unless every chosen signal can be replayed in the system: any
        numeric signal (it then stands in for its source) but a fixed parameter. ``system``:
        its ``rtdb.Catalog`` or the plan that the public API's ``load_plan`` gave
        (anything with ``signal(name)``)."""
        sys_name = getattr(system.system, "name", system.system)
        problems = []
        for name in self.names:
            try:
                s = system.signal(name)
            except (KeyError, RtcosimError):
                problems.append(f"'{name}' is not a signal of system '{sys_name}'")
                continue
            if s.causality in ("parameter", "structuralParameter", "calculatedParameter") and s.variability != "tunable":
                problems.append(f"cannot replay into '{name}', a {s.variability} parameter")
            elif s.store == 2:
                problems.append(f"cannot replay into '{name}': String signals are not recorded")
        if problems:
            more = f" (and {len(problems) - 1} more)" if len(problems) > 1 else ""
            raise RecordingError(f"{self.recording.path}: {problems[0]}{more}; choose the signals to replay with "
                                 "FILE:PATTERN")

    def apply(self, engine) -> int:
        """Write what changes at the engine's current tick into it; returns how many writes."""
        changes = self.changes_at(engine.tick)
        for name, value in changes.items():
            engine.write(name, value)
        return len(changes)
