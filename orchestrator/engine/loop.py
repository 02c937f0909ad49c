"""Python face of the compiled tick loop: building it from a SystemPlan.

The C interface (constants, the shared structs, every function) is declared once, in
tickloop.h; the compiled module orchestrator._tickloop is built from it by cffi (at
install time, see orchestrator/native.py), so no signature is restated here. At load
(``_lib``) the numpy dtypes that Python lays over memory the C code also reads and
writes are checked against the compiled layout: the sync block's dtype is derived from
``tl_sync_t`` itself, and rtdb's STATS_ROW (which rtdb keeps on its own, it imports
nothing above it) must match ``tl_stats_row_t`` field by field. A mismatch is a
one-line BuildError at load, never memory corruption.

``TickLoop`` owns the C engine object and frees it in ``close()`` (idempotent); the
store arrays it points into belong to the caller and must outlive it.
"""
from __future__ import annotations

import numpy as np

from orchestrator import native
from orchestrator.errors import BuildError, SimulationError
from orchestrator.native import TICKLOOP as C
from orchestrator.plan import SystemPlan

__all__ = ["TickLoop", "sync_dtype", "sync_size", "sync_init", "sync_stop", "numpy_dtype", "check_dtype",
           "rt_prepare", "wakeup_latency_ns"]

_state: dict = {}
_NUMPY_OF = {"int8_t": "<i1", "uint8_t": "<u1", "int16_t": "<i2", "uint16_t": "<u2", "int32_t": "<i4",
             "uint32_t": "<u4", "int64_t": "<i8", "uint64_t": "<u8", "double": "<f8", "float": "<f4"}


def numpy_dtype(ffi, ctype) -> np.dtype:
    """The numpy dtype of a struct of the compiled module (its name or ctype), with the
    compiler's offsets and size."""
    t = ffi.typeof(ctype) if isinstance(ctype, str) else ctype
    names, formats, offsets = [], [], []
    for name, field in t.fields:
        ft = field.type
        if ft.kind == "array":
            item = ft.item
            base = numpy_dtype(ffi, item) if item.kind == "struct" else np.dtype(_NUMPY_OF[item.cname])
            fmt = (base, (ft.length,))
        elif ft.kind == "struct":
            fmt = numpy_dtype(ffi, ft)
        else:
            fmt = np.dtype(_NUMPY_OF[ft.cname])
        names.append(name)
        formats.append(fmt)
        offsets.append(field.offset)
    return np.dtype({"names": names, "formats": formats, "offsets": offsets, "itemsize": ffi.sizeof(t)})


def check_dtype(ffi, ctype: str, dtype: np.dtype, where: str) -> None:
    """Raise BuildError unless ``dtype`` lays out ``ctype`` exactly as the compiler did
    (size, and every field that is not padding: name, offset, type and shape)."""
    want = numpy_dtype(ffi, ctype)
    problems = []
    if dtype.itemsize != want.itemsize:
        problems.append(f"size {dtype.itemsize} bytes, compiled {want.itemsize}")
    for name, (ft, off, *_r) in want.fields.items():
        if name.startswith("pad"):
            continue
        got = dtype.fields.get(name)
        if got is None:
            problems.append(f"no field {name}")
        elif got[1] != off or got[0].base.str != ft.base.str or got[0].shape != ft.shape:
            problems.append(f"field {name} is {got[0].base.str}{list(got[0].shape) or ''} at {got[1]}, "
                            f"compiled {ft.base.str}{list(ft.shape) or ''} at {off}")
    if problems:
        raise BuildError(f"{where} does not match {ctype} of tickloop.h ({'; '.join(problems[:3])}); "
                         "make it match the header, then reinstall with `pip install -e .`")


def _lib():
    if _state:
        return _state["lib"]
    ffi, lib = native.load("tickloop")
    from rtdb import layout as L

    if L.HIST_BINS != C.HIST_BINS:
        raise BuildError(f"rtdb/layout.py HIST_BINS is {L.HIST_BINS} but tickloop.h TL_HIST_BINS is {C.HIST_BINS}; "
                         "change them together")
    check_dtype(ffi, "tl_stats_row_t", L.STATS_ROW, "rtdb/layout.py STATS_ROW")
    from rtdb.codec import STR_WORDS

    if STR_WORDS != C.STR_WORDS:
        raise BuildError(f"rtdb/codec.py STR_WORDS is {STR_WORDS} but tickloop.h TL_STR_WORDS is {C.STR_WORDS}; "
                         "change them together")
    sync = numpy_dtype(ffi, "tl_sync_t")
    if lib.tl_sync_size() != sync.itemsize:
        raise BuildError(f"tl_sync_size() is {lib.tl_sync_size()} but tl_sync_t is {sync.itemsize} bytes; "
                         "reinstall with `pip install -e .`")
    _state.update(ffi=ffi, lib=lib, sync=sync)
    return lib


def _ffi():
    _lib()
    return _state["ffi"]


def _ptr(ctype: str, where) -> object:
    """A C pointer from a numpy array, a raw address (int) or None (NULL)."""
    ffi = _ffi()
    if where is None:
        return ffi.NULL
    if isinstance(where, np.ndarray):
        where = where.ctypes.data
    return ffi.cast(ctype, where)


def _check(rc: int, what: str) -> None:
    if rc == C.OK:
        return
    why = {C.EARG: "an argument is out of range", C.ENOADAPTER: "no adapter for this wire type and FMI version",
           C.ENOMEM: "out of memory"}.get(rc, f"code {rc}")
    raise SimulationError(f"compiled tick loop refused {what}: {why}")


class TickLoop:
    """The compiled loop over the plan's components, bound to their live instances."""

    def __init__(self, plan: SystemPlan, handles: list, f64: np.ndarray, i64: np.ndarray,
                 forced_f64: np.ndarray, forced_i64: np.ndarray, *, workers: list[int] | None = None,
                 me: int = 0):
        """``handles[i]`` is component i's NativeHandle, or None when another worker
        process steps it (``workers[i]`` names that worker). Connection transfers run
        in worker 0 (the coordinator) only; post-commit transfers with their owner."""
        lib = self._lib = _lib()
        ffi = self._ffi = _state["ffi"]
        self._keep = [f64, i64, forced_f64, forced_i64]
        self._e = ffi.NULL
        e = lib.tl_create(plan.start_time, plan.base_step, plan.n_end, _ptr("double *", f64),
                          _ptr("int64_t *", i64), _ptr("uint8_t *", forced_f64), _ptr("uint8_t *", forced_i64),
                          len(plan.components))
        if e == ffi.NULL:
            raise SimulationError("compiled tick loop: out of memory creating the engine")
        self._e = e
        self._attn_cache: tuple = (None, ffi.NULL)
        try:
            self._build(plan, handles, workers, me)
        except BaseException:
            self.close()
            raise
        self.n_slaves = len(plan.components)

    def _build(self, plan: SystemPlan, handles: list, workers: list[int] | None, me: int) -> None:
        lib, ffi, e = self._lib, self._ffi, self._e
        maps: list[tuple[int, int]] = []
        coordinator = me == 0
        vp = lambda addr: ffi.cast("void *", addr or 0)  # noqa: E731  FMI function and instance pointers
        for idx, (comp, h) in enumerate(zip(plan.components, handles)):
            if h is None:
                _check(lib.tl_set_remote_slave(e, idx, comp.rate, workers[idx] if workers else 0),
                       f"component '{comp.name}' (remote)")
            else:
                _check(lib.tl_set_slave(e, idx, vp(h.instance), comp.rate, h.version, vp(h.do_step),
                                        vp(h.bool_status), vp(h.real_status)), f"component '{comp.name}'")
                for direction, table, fns in ((C.DIR_INPUT, comp.inputs, h.setters),
                                              (C.DIR_OUTPUT, comp.outputs, h.getters)):
                    by_wire: dict[int, list] = {}
                    for var, sig in table:
                        by_wire.setdefault(var.wire, []).append((var.vr, sig.slot))
                    for wire, pairs in sorted(by_wire.items()):
                        vrs = ffi.new("uint32_t[]", [p[0] for p in pairs])
                        slots = ffi.new("int64_t[]", [p[1] for p in pairs])
                        _check(lib.tl_add_batch(e, idx, direction, h.version, wire, vp(fns[wire]), len(pairs), vrs,
                                                slots),
                               f"the {'inputs' if direction == C.DIR_INPUT else 'outputs'} of wire type {wire} "
                               f"of component '{comp.name}'")
            phases = []
            if coordinator:
                phases.append((C.PHASE_INPUTS, comp.transfers))
            if h is not None:
                phases.append((C.PHASE_POST_COMMIT, comp.post_transfers))
            for phase, transfers in phases:
                for t in transfers:
                    off = len(maps)
                    maps.extend(t.mapping)
                    _check(lib.tl_add_xfer(e, idx, phase, t.kind, t.src, t.dst, t.factor, t.offset, off,
                                           len(t.mapping)), f"a transfer into component '{comp.name}'")
        flat = ffi.new("int64_t[]", [x for pair in maps for x in pair] or [0, 0])
        _check(lib.tl_set_maps(e, flat, len(maps)), "the mapping tables")

    def _attn(self, attention):
        """The attention word: a numpy array, a raw address (inside the RTDB) or None. The
        last one is kept (with a reference to it), so a repeated call costs no look-up."""
        seen, ptr = self._attn_cache
        if attention is seen or (isinstance(attention, int) and isinstance(seen, int) and attention == seen):
            return ptr
        self._attn_cache = (attention, _ptr("int32_t *", attention))
        return self._attn_cache[1]

    def commit(self, n: int) -> None:
        self._lib.tl_commit(self._e, n)

    def run(self, n_from: int, n_to: int, attention: np.ndarray | None = None) -> int:
        """Advance from tick n_from (committed) towards n_to; -1 on a failing/terminating step."""
        return self._lib.tl_run(self._e, n_from, n_to, self._attn(attention))

    def run_realtime(self, n_from: int, n_to: int, attention: np.ndarray | int | None, wall_ns0: int, n0: int,
                     period_ns: int, stop_on_overrun: bool, spin_ns: int = 0) -> int:
        """Like run(), each tick released at wall_ns0 + (n - n0) * period_ns (CLOCK_MONOTONIC).
        Returns <= -2 (as -2 - tick) when stop_on_overrun and a deadline was missed."""
        return self._lib.tl_run_rt(self._e, n_from, n_to, self._attn(attention), wall_ns0, n0, period_ns,
                                   int(stop_on_overrun), spin_ns)

    def take_misses(self) -> tuple[list[tuple[int, int]], int]:
        """The deadline misses of paced runs since the last call: [(tick, turnaround ns)],
        oldest first, and how many more there were beyond what the loop keeps (counted only)."""
        cap = int(self._lib.TL_MISS_RING)
        ticks, turns, untold = (self._ffi.new("int64_t[]", cap), self._ffi.new("int64_t[]", cap),
                                self._ffi.new("int64_t *"))
        n = int(self._lib.tl_take_misses(self._e, ticks, turns, cap, untold))
        return [(int(ticks[i]), int(turns[i])) for i in range(n)], int(untold[0])

    def set_publisher(self, f64_addr: int, i64_addr: int, n_f64: int, n_i64: int, seq_addr: int, tick_addr: int,
                      time_addr: int, forced_f64_addr: int | None = None, forced_i64_addr: int | None = None) -> None:
        """Publish each tick's snapshot into the RTDB (addresses inside its mapping): the
        values and, inside the same seqlock write, the forced flags."""
        self._lib.tl_set_publisher(self._e, _ptr("double *", f64_addr), _ptr("int64_t *", i64_addr), n_f64, n_i64,
                                   _ptr("uint8_t *", forced_f64_addr), _ptr("uint8_t *", forced_i64_addr),
                                   _ptr("uint64_t *", seq_addr), _ptr("int64_t *", tick_addr),
                                   _ptr("double *", time_addr))

    def set_publish_waiters(self, waiters_addr: int) -> None:
        """Wake the clients that sleep on the RTDB's seq after each publication (the word they set)."""
        self._lib.tl_set_publish_waiters(self._e, _ptr("int32_t *", waiters_addr))

    def set_history(self, rows_addr: int, cap: int, words: int, head_addr: int) -> None:
        """Also append every published tick to the RTDB's history ring."""
        self._lib.tl_set_history(self._e, _ptr("int64_t *", rows_addr), cap, words, _ptr("uint64_t *", head_addr))

    def set_stats(self, rows_addr: int, ticks_done_addr: int | None, misses_addr: int | None) -> None:
        """Statistics rows (rtdb STATS_ROW, checked against tl_stats_row_t at load)."""
        self._lib.tl_set_stats(self._e, _ptr("tl_stats_row_t *", rows_addr), _ptr("int64_t *", ticks_done_addr),
                               _ptr("int64_t *", misses_addr))

    def fail(self) -> tuple[int, int, int, float]:
        out = self._ffi.new("int32_t[2]"), self._ffi.new("int64_t *"), self._ffi.new("double *")
        self._lib.tl_fail(self._e, out[0], out[0] + 1, out[1], out[2])
        return out[0][0], out[0][1], out[1][0], out[2][0]

    def slave_stats(self, idx: int) -> tuple[int, int, int, int]:
        out = self._ffi.new("int64_t[4]")
        self._lib.tl_slave_stats(self._e, idx, out)
        return tuple(out)

    def set_recorder(self, rec_f64: np.ndarray, rec_i64: np.ndarray, rec_ticks: np.ndarray, every: int) -> None:
        self._keep += [rec_f64, rec_i64, rec_ticks]
        self._lib.tl_set_recorder(self._e, _ptr("double *", rec_f64), _ptr("int64_t *", rec_i64),
                                  _ptr("int64_t *", rec_ticks), len(rec_ticks), every,
                                  rec_f64.shape[1] if rec_f64.ndim == 2 else 0,
                                  rec_i64.shape[1] if rec_i64.ndim == 2 else 0)

    def publish(self, n: int) -> None:
        """Show tick n in the RTDB snapshot only (no history row, nothing recorded)."""
        self._lib.tl_publish(self._e, n)

    def finish(self, n: int) -> None:
        """The stop tick, which has no start phase: its input profiles, then its snapshot."""
        self._lib.tl_finish(self._e, n)

    def snapshot(self, n: int) -> None:
        """Hand tick n's store to the observers (done by the loop itself at every start)."""
        self._lib.tl_snapshot(self._e, n)

    def take_records(self) -> int:
        return self._lib.tl_rec_take(self._e)

    def add_profile(self, is_f64: bool, slot: int, hold: bool, positions, values, *, force: bool = False) -> None:
        """Drive a store slot from a profile (breakpoints in ticks) at every tick's start;
        ``force``: also over the slot's forced flag (a replay that stands in for the source)."""
        mode = (C.PROFILE_HOLD if hold else C.PROFILE_LINEAR) | (C.PROFILE_FORCE if force else 0)
        n = len(positions)
        _check(self._lib.tl_add_profile(self._e, int(is_f64), slot, mode, n,
                                        self._ffi.new("double[]", [float(p) for p in positions]),
                                        self._ffi.new("double[]", [float(v) for v in values])),
               f"an input profile of {n} breakpoint(s) for slot {slot}")

    def set_sync(self, sync_addr: int, me: int, n_workers: int, spin_ns: int) -> None:
        """Join a multi-worker run through the shared hand-off block at ``sync_addr``."""
        self._lib.tl_set_sync(self._e, _ptr("tl_sync_t *", sync_addr), me, n_workers, spin_ns)

    def worker_run(self, n_from: int, n_to: int) -> int:
        """A non-coordinating worker: step its slaves from n_from to n_to (see tickloop.c)."""
        return self._lib.tl_worker_run(self._e, n_from, n_to)

    def close(self) -> None:
        if self._e:
            self._lib.tl_destroy(self._e)
            self._e = self._ffi.NULL


def sync_dtype() -> np.dtype:
    """The numpy dtype of the shared hand-off block, tl_sync_t as the compiler laid it out."""
    _lib()
    return _state["sync"]


def sync_size() -> int:
    return _lib().tl_sync_size()


def sync_init(addr: int) -> None:
    _lib().tl_sync_init(_ptr("tl_sync_t *", addr))


def sync_stop(addr: int) -> None:
    _lib().tl_sync_stop(_ptr("tl_sync_t *", addr))


def rt_prepare(*, stack_bytes: int = 256 << 10, lock_memory: bool = True) -> int:
    """Prepare the calling process for the real-time path (tickloop.h tl_rt_prepare):
    timer slack 1 ns, stack pre-faulted, memory locked and pre-faulted when permitted.
    Returns 0 or the errno of mlockall."""
    return int(_lib().tl_rt_prepare(stack_bytes, int(lock_memory)))


def wakeup_latency_ns(samples: int = 50, sleep_ns: int = 200_000, permille: int = 900) -> int:
    """This process's measured wake-up latency: the permille-th overshoot of ``samples``
    absolute sleeps of ``sleep_ns``."""
    return int(_lib().tl_wakeup_latency_ns(samples, sleep_ns, permille))


def wakeup_percentiles_ns(sleep_ns: int, permilles, samples: int = 200) -> list[int]:
    """Several percentiles (permille each) of one series of ``samples`` absolute sleeps of
    ``sleep_ns``: their overshoots in ns ([-1, ...] when they cannot be measured)."""
    from orchestrator.native import load

    ffi, lib = load("tickloop")
    want = ffi.new("int32_t[]", [int(p) for p in permilles])
    out = ffi.new("int64_t[]", len(want))
    if lib.tl_wakeup_percentiles(samples, sleep_ns, want, len(want), out) != 0:
        return [-1] * len(want)
    return [int(v) for v in out]
