"""Playing a recording into a real-time database (``rtcosim play run.mcap``).

The player creates an RTDB whose catalog lists the recorded signals (same names, types,
units and causalities) plus its own control signals, then publishes the recorded ticks
at their recorded times (scaled by the speed factor) under the snapshot seqlock and
into the history ring, so every client works on it as on a live run: ``rtcosim
signals``, ``get``, ``events``, and ``rtcosim record`` (which records the replay).

Control, through ordinary client writes (``rtcosim set --system NAME play.paused 1``):

    play.paused   Boolean  1 pauses (the state shows 'paused'), 0 resumes where it was
    play.speed    Float64  the speed factor (> 0), from the next tick on
    play.seek     Float64  jump to this recorded time [s] (the first tick at or after it)
    play.time     Float64  (read only) the recorded time being shown
    play.loops    Int64    (read only) how many times --loop has started over

Writes to recorded signals show until the next recorded tick replaces them; overrides
(``rtcosim override``) hold until released, like in a live run. Recorded client writes
and overrides appear in the player's event log at their ticks.
"""
from __future__ import annotations

import math
import os
import time

import numpy as np

from io_clients.recording.errors import RecordingError
from io_clients.recording.reader import open_recording
from rtdb.catalog import STORE_F64, STORE_I64, Catalog, ComponentInfo, SignalInfo
from rtdb.codec import tick_time

__all__ = ["play", "PlayResult", "player_catalog"]

CONTROL = [("play.paused", "Boolean", 1, "system_input"), ("play.speed", "Float64", 0, "system_input"),
           ("play.seek", "Float64", 0, "system_input"), ("play.time", "Float64", 0, "system_output"),
           ("play.loops", "Int64", 1, "system_output")]


class PlayResult(dict):
    pass


def play(path: str, *, speed: float = 1.0, loop: bool = False, start: float | None = None, name: str | None = None,
         hold: bool = False, report=print, should_stop=None) -> PlayResult:
    """Publish the recording at ``path``; returns when it ends (``loop``: never, until
    Ctrl-C or ``should_stop()``), after ``hold``ing the last tick until Ctrl-C if asked."""
    from rtdb import layout as L
    from rtdb.database import create

    if not (speed > 0 and math.isfinite(speed)):
        raise RecordingError(f"--speed {speed}: the speed factor must be a positive number")
    rec = open_recording(path)
    try:
        if rec.problem:
            report(f"note: {rec.problem}")
        ticks, F, I, fs, isg = rec.store_rows()
        times = rec.times
        events = rec.events
        rec_info = (rec.system, rec.base_step, rec.start_time, dict(rec.metadata))
    finally:
        rec.close()
    n = len(ticks)
    if n == 0:
        raise RecordingError(f"{path}: the recording holds no tick to play")
    catalog, slots = player_catalog(rec_info, path, fs, isg, int(ticks[0]), int(ticks[-1]))
    db_name = name or rec.system
    n_ctl_f = sum(1 for c in CONTROL if c[2] == STORE_F64)
    db = create(db_name, catalog, n_f64=len(fs) + n_ctl_f, n_i64=len(isg) + len(CONTROL) - n_ctl_f, n_stats=1)
    ev_ticks = np.array([e.tick for e in events], dtype=np.int64)
    try:
        h = db.header
        h["run_state"] = L.RUNNING
        state = _Player(db, ticks, times, F, I, slots, events, ev_ticks, speed)
        i0 = 0 if start is None else int(np.searchsorted(times, start - 1e-12 * max(1.0, abs(start)), side="left"))
        if i0 >= n:
            raise RecordingError(f"--start {start}: the recording ends at t={times[-1]:.9g} s")
        report(f"playing {path} ({n} ticks, {len(fs) + len(isg)} signals, t={times[i0]:.6g}..{times[-1]:.6g} s) as "
               f"system '{db_name}' at speed {speed:g}" + (" in a loop" if loop else "")
               + f"; pause: rtcosim set --system {db_name} play.paused 1; Ctrl-C stops")
        state.seek(i0)
        try:
            while True:
                if should_stop is not None and should_stop():
                    break
                state.poll_writes()
                if state.stop_requested:
                    break
                if state.paused:
                    time.sleep(0.01)
                    continue
                if not state.step():
                    if loop:
                        state.loops += 1
                        state.seek(i0)
                        continue
                    h["run_state"] = L.STOPPED
                    if hold:
                        report(f"end of the recording at t={times[-1]:.9g} s; holding the last tick (Ctrl-C stops)")
                        while should_stop is None or not should_stop():
                            time.sleep(0.05)
                    break
        except KeyboardInterrupt:
            pass
        if int(h["run_state"]) != L.STOPPED:
            h["run_state"] = L.STOPPED
        return PlayResult(published=state.published, loops=state.loops, name=db_name,
                          last_tick=int(state.last_tick) if state.last_tick is not None else None)
    finally:
        db.close()


def player_catalog(rec_info, path: str, fs, isg, first_tick: int, last_tick: int):
    """The rtdb.Catalog of the database a recording is played into: the recorded signals
    (same names, types, units, causalities; floats then integers in the stores' order),
    then the player's control signals; components and provenance from the recording's
    metadata. Returns (catalog, {control name: (store, slot)})."""
    system, h, t0, meta = rec_info
    signals = []
    for store, group in ((STORE_F64, fs), (STORE_I64, isg)):
        for j, s in enumerate(group):
            signals.append(SignalInfo(s.name, s.type, s.unit, s.causality, s.owner, store, j, s.variability,
                                      s.description, driven_by="recording" if s.causality == "input" else None))
    next_slot = {STORE_F64: len(fs), STORE_I64: len(isg)}
    slots = {}
    for cname, typ, store, caus in CONTROL:
        slot = next_slot[store]
        next_slot[store] += 1
        slots[cname] = (store, slot)
        signals.append(SignalInfo(cname, typ, "s" if cname in ("play.seek", "play.time") else None, caus, "play",
                                  store, slot, "discrete",
                                  "player control" if caus == "system_input" else "player state",
                                  driven_by=None if caus == "system_input" else "player"))
    comps = []
    for f in meta.get("fmus") or []:
        if not isinstance(f, dict) or not f.get("component"):
            continue
        worker = f.get("worker")
        comps.append(ComponentInfo(str(f["component"]), int(f.get("rate") or 1), str(f.get("fmu") or ""),
                                   str(f.get("fmi_version") or ""), str(f.get("guid") or ""),
                                   str(f.get("model_name") or ""), str(f.get("model_identifier") or ""),
                                   str(f.get("generation_tool") or ""), f.get("sha256"),
                                   int(worker) if isinstance(worker, int) else None))
    catalog = Catalog(system=system, base_step=h, start_time=t0, stop_time=tick_time(t0, h, last_tick),
                      n_end=last_tick, file=str(meta.get("system_file") or ""),
                      file_sha256=meta.get("system_sha256") or None, ssp_version=str(meta.get("ssp_version") or ""),
                      components=tuple(comps), signals=tuple(signals),
                      notes=(f"playing the recording {os.path.abspath(path)} (ticks {first_tick} to {last_tick})",))
    return catalog, slots


class _Player:
    def __init__(self, db, ticks, times, F, I, slots, events, ev_ticks, speed):
        self.db, self.ticks, self.times, self.F, self.I = db, ticks, times, F, I
        self.nf, self.ni = F.shape[1], I.shape[1]
        self.slots = slots
        self.events, self.ev_ticks = events, ev_ticks
        self.speed = speed
        self.paused = False
        self.stop_requested = False
        self.loops = 0
        self.published = 0
        self.last_tick = None
        self.i = 0
        self.forced: dict[tuple[int, int], object] = {}
        self.seek_value = float("nan")
        self.cap = len(db.history)
        self.words = db.history.shape[1]
        self.n_f = max(1, int(db.n_f64))
        self._by_name = {s.name: s for s in db.signals}

    # -- timing -----------------------------------------------------------------------------------------
    def seek(self, i: int) -> None:
        self.i = max(0, min(i, len(self.ticks) - 1))
        self._rebase()

    def _rebase(self) -> None:
        self.wall_ref = time.monotonic()
        self.t_ref = float(self.times[self.i]) if self.i < len(self.times) else float(self.times[-1])

    def step(self) -> bool:
        """Publish every tick that is due; sleep a little if none is. False at the end."""
        n = len(self.ticks)
        if self.i >= n:
            return False
        t_now = self.t_ref + (time.monotonic() - self.wall_ref) * self.speed
        j = int(np.searchsorted(self.times, t_now + 1e-12, side="right"))  # rows with time <= t_now
        if j > self.i:
            self._publish(self.i, j)
            self.i = j
            if self.i >= n:
                return False
        wait = (float(self.times[self.i]) - t_now) / self.speed
        time.sleep(min(max(wait, 0.0), 0.02))
        return True

    # -- output --------------------------------------------------------------------------------------------
    def _publish(self, a: int, b: int) -> None:
        from rtdb import layout as L

        db, h = self.db, self.db.header
        F, I = self.F[a:b], self.I[a:b]
        if self.forced:
            F, I = F.copy(), I.copy()
            for (store, slot), v in self.forced.items():
                if store == 0 and slot < self.nf:
                    F[:, slot] = v
                elif store == 1 and slot < self.ni:
                    I[:, slot] = v
        ctl_f, ctl_i = self._controls(float(self.times[b - 1]))
        # history ring: every published tick
        head = int(h["history_head"])
        m = b - a
        rows = np.zeros((m, self.words), np.int64)
        rows[:, 0] = self.ticks[a:b]
        rows[:, 1:1 + self.nf] = F.view(np.int64)
        rows[:, 1 + self.nf:1 + self.nf + len(ctl_f)] = np.array(ctl_f, np.float64).view(np.int64)
        rows[:, 1 + self.n_f:1 + self.n_f + self.ni] = I
        rows[:, 1 + self.n_f + self.ni:1 + self.n_f + self.ni + len(ctl_i)] = ctl_i
        if m > self.cap:
            rows, head = rows[-self.cap:], head + (m - self.cap)
        idx = (head + np.arange(len(rows))) % self.cap
        db.history[idx] = rows
        # snapshot of the last one (seqlock)
        seq = int(h["seq"])
        h["seq"] = seq + 1
        db.snap_f64[:self.nf] = F[-1]
        db.snap_f64[self.nf:self.nf + len(ctl_f)] = ctl_f
        db.snap_i64[:self.ni] = I[-1]
        db.snap_i64[self.ni:self.ni + len(ctl_i)] = ctl_i
        db.work_f64[:] = db.snap_f64
        db.work_i64[:] = db.snap_i64
        db.snap_forced_f64[:] = db.forced_f64
        db.snap_forced_i64[:] = db.forced_i64
        h["snap_tick"] = int(self.ticks[b - 1])
        h["snap_time"] = float(self.times[b - 1])
        h["seq"] = seq + 2
        h["history_head"] = head + len(rows)
        self.published += m
        h["ticks_done"] = self.published
        lo = self.last_tick
        self.last_tick = int(self.ticks[b - 1])
        # recorded events of these ticks
        if len(self.ev_ticks):
            lo_t = int(self.ticks[a]) if lo is None or lo >= int(self.ticks[a]) else lo + 1
            for k in range(int(np.searchsorted(self.ev_ticks, lo_t, "left")),
                           int(np.searchsorted(self.ev_ticks, self.last_tick, "right"))):
                e = self.events[k]
                code = L.KIND_CODES.get(e.kind)
                if code is None:
                    continue
                if code in L.CONTROL_KINDS or code in L.RUN_KINDS:  # shown as they were logged, never applied
                    db.log_event(e.tick, code, None, e.value)
                    continue
                sig = self._by_name.get(e.name)
                if sig is not None:
                    db.log_event(e.tick, code, sig, None if code == L.RELEASE else e.value)

    def _controls(self, t: float):
        return ([self.speed, self.seek_value, t], [int(self.paused), self.loops])

    def _republish(self) -> None:
        """Show the control values (and a one-shot write) at once, on the current tick."""
        h, db = self.db.header, self.db
        ctl_f, ctl_i = self._controls(float(h["snap_time"]))
        seq = int(h["seq"])
        h["seq"] = seq + 1
        db.snap_f64[self.nf:self.nf + len(ctl_f)] = ctl_f
        db.snap_i64[self.ni:self.ni + len(ctl_i)] = ctl_i
        h["seq"] = seq + 2

    # -- client writes ------------------------------------------------------------------------------------
    def poll_writes(self) -> None:
        from rtdb import layout as L

        db, h = self.db, self.db.header
        if not h["attention"]:
            return
        tick = self.last_tick if self.last_tick is not None else int(self.ticks[0])
        for kind, sig, value in db.take_writes():
            if sig is None:  # run control (rtcosim pause/resume/stop/rtf) drives the player too
                if kind in (L.PAUSE, L.RESUME):
                    self._pause(kind == L.PAUSE)
                elif kind == L.STOP:
                    self.stop_requested = True
                elif kind == L.RTF and isinstance(value, float) and value > 0 and math.isfinite(value):
                    self._set_speed(value)
                db.log_event(tick, kind, None, value)
                continue
            name = sig.name
            key = (int(sig.store), int(sig.slot))
            if name == "play.paused" and kind == L.WRITE:
                self._pause(bool(value))
            elif name == "play.speed" and kind == L.WRITE:
                if isinstance(value, float) and value > 0 and math.isfinite(value):
                    self._set_speed(value)
            elif name == "play.seek" and kind == L.WRITE:
                self.seek_value = float(value)
                self.seek(int(np.searchsorted(self.times, float(value) - 1e-12, side="left")))
            elif name.startswith("play."):
                continue
            elif kind in L.NOTE_KINDS:  # a bridge's stale/fresh note: logged only
                pass
            elif kind == L.OVERRIDE:
                self.forced[key] = _raw(value)
                (db.forced_f64 if key[0] == 0 else db.forced_i64)[key[1]] = 1
                self._set_now(key, value)
            elif kind == L.RELEASE:
                self.forced.pop(key, None)
                (db.forced_f64 if key[0] == 0 else db.forced_i64)[key[1]] = 0
            else:
                self._set_now(key, value)
            db.log_event(tick, kind, sig, value)
        self._republish()

    def _pause(self, paused: bool) -> None:
        from rtdb import layout as L

        was, self.paused = self.paused, paused
        self.db.header["run_state"] = L.PAUSED if paused else L.RUNNING
        if was and not paused:
            self.t_ref = float(self.times[min(self.i, len(self.times) - 1)])
            self.wall_ref = time.monotonic()

    def _set_speed(self, value: float) -> None:
        t_now = self.t_ref + (time.monotonic() - self.wall_ref) * self.speed
        self.speed = value
        self.t_ref, self.wall_ref = t_now, time.monotonic()

    def _set_now(self, key, value) -> None:
        h, db = self.db.header, self.db
        seq = int(h["seq"])
        h["seq"] = seq + 1
        if key[0] == 0:
            db.snap_f64[key[1]] = float(value)
        else:
            db.snap_i64[key[1]] = _raw(value)
        h["seq"] = seq + 2


def _raw(value):
    if isinstance(value, float):
        return value
    v = int(value)
    return v - 2**64 if v >= 2**63 else v
