"""The C interface: one header per compiled module, checked at load, built at install."""
from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from orchestrator import _build_native as builder
from orchestrator import native
from orchestrator.engine import loop
from orchestrator.errors import BuildError, RtcosimError
from orchestrator.fmi import description
from orchestrator import plan as plan_mod
from rtdb import layout as L

ROOT = Path(__file__).resolve().parents[1]


def test_python_constants_come_from_the_header_and_match_the_compiled_module():
    ffi, lib = native.load("tickloop")
    defines = native.header_defines("tickloop")
    for key, value in defines.items():
        assert getattr(lib, key) == value, key
    assert description.WIRE_STR == defines["TL_WIRE_STR"] == native.TICKLOOP.WIRE_STR
    assert description.WIRE_BOOL2 == defines["TL_WIRE_BOOL2"]
    assert plan_mod.X_COPY_STR == defines["TL_X_COPY_STR"]
    assert plan_mod.X_MAP_I64 == defines["TL_X_MAP_I64"]
    assert native.TICKLOOP.ST_TERMINATED == 100
    assert L.HIST_BINS == native.TICKLOOP.HIST_BINS


def test_the_header_is_what_cdef_reads():
    text = builder.cdef_text(builder.MODULES["tickloop"][0].read_text())
    assert "#include" not in text and "#ifndef" not in text
    assert "#define TL_WIRE_F64 0" in text
    # every function the Python side calls is declared in the header, none by hand
    used = set(re.findall(r"\blib\.(tl_\w+)", (ROOT / "orchestrator/engine/loop.py").read_text()))
    declared = set(re.findall(r"\b(tl_\w+)\s*\(", builder.MODULES["tickloop"][0].read_text()))
    assert used and used <= declared


def test_shared_struct_dtypes_match_the_compiled_layout():
    ffi, lib = native.load("tickloop")
    sync = loop.sync_dtype()
    assert sync.itemsize == lib.tl_sync_size() == ffi.sizeof("tl_sync_t")
    assert sync.fields["w"][1] == ffi.offsetof("tl_sync_t", "w")
    assert sync["w"].base.fields["progress"][1] == ffi.offsetof("tl_wslot_t", "progress")
    assert sync["w"].shape == (native.TICKLOOP.MAX_WORKERS,)
    loop.check_dtype(ffi, "tl_stats_row_t", L.STATS_ROW, "STATS_ROW")  # the load-time check passes
    assert L.STATS_ROW.itemsize == ffi.sizeof("tl_stats_row_t")


def test_a_layout_mismatch_is_a_one_line_error_at_load():
    ffi, _lib = native.load("tickloop")
    shifted = np.dtype([("count", "<i8"), ("min", "<i8"), ("last", "<i8"), ("max", "<i8"), ("sum", "<i8"),
                        ("misses", "<i8"), ("_pad", "<i8", 2), ("hist", "<i8", L.HIST_BINS)])
    with pytest.raises(BuildError) as err:
        loop.check_dtype(ffi, "tl_stats_row_t", shifted, "rtdb/layout.py STATS_ROW")
    msg = str(err.value)
    assert "\n" not in msg
    assert "rtdb/layout.py STATS_ROW does not match tl_stats_row_t" in msg and "field last" in msg
    short = np.dtype([("count", "<i8"), ("hist", "<i8", 10)])
    # tl_stats_row_t: eight int64 fields (count ... pad[2]) and the histogram's bins
    with pytest.raises(BuildError, match=f"size 88 bytes, compiled {8 * 8 + 8 * L.HIST_BINS}"):
        loop.check_dtype(ffi, "tl_stats_row_t", short, "STATS_ROW")


def _fake_plan(n_f64=3, n_i64=2):
    return SimpleNamespace(start_time=0.0, base_step=0.5, n_end=10, components=[], n_str=0, n_f64=n_f64,
                           n_i64=n_i64)


def test_publish_copies_the_forced_flags_inside_the_seqlock():
    p = _fake_plan()
    f64, i64 = np.array([1.0, 2.0, 3.0]), np.array([7, 8], dtype=np.int64)
    forced_f64, forced_i64 = np.array([0, 1, 0], np.uint8), np.array([1, 0], np.uint8)
    snap_f64, snap_i64 = np.zeros(3), np.zeros(2, np.int64)
    snap_forced_f64, snap_forced_i64 = np.full(3, 9, np.uint8), np.full(2, 9, np.uint8)
    seq, tick, time = np.array([4], np.uint64), np.zeros(1, np.int64), np.zeros(1)
    tl = loop.TickLoop(p, [], f64, i64, forced_f64, forced_i64)
    try:
        tl.set_publisher(snap_f64.ctypes.data, snap_i64.ctypes.data, 3, 2, seq.ctypes.data, tick.ctypes.data,
                         time.ctypes.data, snap_forced_f64.ctypes.data, snap_forced_i64.ctypes.data)
        tl.publish(4)
        assert seq[0] == 6  # odd while written, even again: one consistent write
        assert tick[0] == 4 and time[0] == 2.0
        assert snap_f64.tolist() == [1.0, 2.0, 3.0] and snap_i64.tolist() == [7, 8]
        assert snap_forced_f64.tolist() == [0, 1, 0] and snap_forced_i64.tolist() == [1, 0]
        forced_f64[1] = 0
        tl.publish(5)
        assert seq[0] == 8 and snap_forced_f64.tolist() == [0, 0, 0]
        # without the forced sections the values are still published
        tl.set_publisher(snap_f64.ctypes.data, snap_i64.ctypes.data, 3, 2, seq.ctypes.data, tick.ctypes.data,
                         time.ctypes.data)
        f64[0] = 5.0
        tl.publish(6)
        assert snap_f64[0] == 5.0 and seq[0] == 10
    finally:
        tl.close()
        tl.close()  # idempotent


def test_a_refused_setup_call_is_a_typed_one_line_error():
    p = _fake_plan()
    store = np.zeros(3), np.zeros(2, np.int64), np.zeros(3, np.uint8), np.zeros(2, np.uint8)
    tl = loop.TickLoop(p, [], *store)
    try:
        with pytest.raises(RtcosimError, match="refused an input profile of 0 breakpoint.*out of range"):
            tl.add_profile(True, 0, False, [], [])
    finally:
        tl.close()


def test_fmilog_needs_no_headers_of_another_package():
    src = (ROOT / "orchestrator/fmi/fmilog.c").read_text()
    includes = re.findall(r'#include\s+[<"]([^>"]+)[>"]', src)
    assert set(includes) <= {"stdarg.h", "stdint.h", "stddef.h", "stdio.h", "stdlib.h", "string.h", "fmilog.h"}
    ffi, lib = native.load("fmilog")
    cb = lib.rt_fmi2_make_callbacks(42)
    assert cb != ffi.NULL
    lib.rt_fmi2_free_callbacks(cb)
    lib.rt_fmi3_log(ffi.cast("void *", 42), 3, b"cat", b"hello")
    from orchestrator.fmi.slave import _log_by_env, drain_log

    drain_log()
    assert _log_by_env[42][-1] == "[cat] hello"


def test_built_on_first_use_when_not_installed(tmp_path, monkeypatch):
    monkeypatch.setenv("RTCOSIM_CACHE", str(tmp_path / "cache"))
    module = native._build_in_cache("fmilog", builder.build_id("fmilog"))
    assert module.ffi.string(module.lib.rt_build_id()).decode() == builder.build_id("fmilog")
    assert list((tmp_path / "cache" / "native").glob("fmilog-*/_fmilog*.so"))
    assert not list((tmp_path / "cache" / "native").glob("fmilog-*/*.c"))  # no leftovers


def test_no_compiler_or_unwritable_cache_is_a_one_line_error(tmp_path, monkeypatch):
    monkeypatch.setenv("RTCOSIM_CACHE", str(tmp_path / "cache"))
    monkeypatch.setenv("CC", "no-such-compiler")
    with pytest.raises(BuildError) as err:
        native._build_in_cache("fmilog", "0" * 24)
    assert "\n" not in str(err.value) and "no-such-compiler" in str(err.value)
    assert "pip install -e ." in str(err.value)
    monkeypatch.delenv("CC")
    blocker = tmp_path / "file"
    blocker.write_text("")
    monkeypatch.setenv("RTCOSIM_CACHE", str(blocker))  # a file where the cache folder should be
    with pytest.raises(BuildError, match="cannot write the native build cache .*RTCOSIM_CACHE"):
        native._build_in_cache("fmilog", "1" * 24)


def test_a_failing_build_names_the_compiler_and_what_to_do(tmp_path, monkeypatch):
    monkeypatch.setenv("RTCOSIM_CACHE", str(tmp_path / "cache"))
    bad = tmp_path / "bad.c"
    bad.write_text("this is not C;\n")
    header = tmp_path / "bad.h"
    header.write_text("#define RT_X 1\n")
    monkeypatch.setitem(builder.MODULES, "fmilog", (header, bad, ()))
    with pytest.raises(BuildError) as err:
        native._build_in_cache("fmilog", builder.build_id("fmilog"))
    msg = str(err.value)
    assert "\n" not in msg and "with gcc failed" in msg and "bad.c" in msg and "pip install -e ." in msg


def test_the_build_id_covers_the_files_the_source_includes(tmp_path, monkeypatch):
    # an edit of an included header (tickloop.c includes spin_adapt.h) must rebuild the module
    header, source, included = builder.MODULES["tickloop"]
    assert [p.name for p in included] == ["spin_adapt.h"]
    extra = tmp_path / "spin_adapt.h"
    extra.write_text(included[0].read_text())
    monkeypatch.setitem(builder.MODULES, "tickloop", (header, source, (extra,)))
    before = builder.build_id("tickloop")
    extra.write_text(extra.read_text() + "/* edited */\n")
    assert builder.build_id("tickloop") != before


def test_the_loader_refuses_a_module_built_from_other_sources(tmp_path):
    """A stale installed module (sources edited since) is not loaded: it is rebuilt."""
    code = ("import orchestrator.native as n, orchestrator._build_native as b; "
            "b.build_id = lambda name: 'x' * 24; "
            "f, l = n.load('fmilog'); print(f.string(l.rt_build_id()).decode())")
    env = dict(os.environ, RTCOSIM_CACHE=str(tmp_path / "cache"), PYTHONPATH=str(ROOT))
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "x" * 24


def test_a_live_run_publishes_the_forced_flags_with_the_snapshot(tmp_path, test_fmus):
    import shutil
    import time

    import rtdb
    from tests.test_cli import component, write_ssd
    from tests.test_rtdb import start_run

    for name in ("Counter", "Gain"):
        shutil.copy(test_fmus[name], tmp_path / f"{name}.fmu")
    ssd = write_ssd(tmp_path, f"forced{os.getpid()}", [component("cnt", "Counter.fmu", params={"slope": 1.0}),
                                                       component("g", "Gain.fmu", params={"k": 1.0})],
                    [("cnt", "ramp", "g", "u")], h=0.001, stop=20.0)
    proc, db = start_run(ssd, "--realtime")
    try:
        sig = db.signal("cnt.ramp")
        off = "snap_forced_f64_off" if sig.store == 0 else "snap_forced_i64_off"
        n = max(1, db.n_f64 if sig.store == 0 else db.n_i64)
        flags = np.ndarray(n, np.uint8, db._mm, int(db.header[off]))

        def wait_for(value):
            deadline = time.monotonic() + 5
            while time.monotonic() < deadline and flags[sig.slot] != value:
                time.sleep(0.01)
            return int(flags[sig.slot])

        assert wait_for(0) == 0
        db.override("cnt.ramp", 7.5)
        assert wait_for(1) == 1
        assert int(flags.sum()) == 1  # only that signal
        db.release("cnt.ramp")
        assert wait_for(0) == 0
    finally:
        db.close()
        proc.terminate()
        proc.wait(timeout=20)
    assert not os.path.exists(rtdb.shm_path(ssd.stem))


def test_the_attention_word_stops_the_loop_at_a_tick_boundary():
    p = _fake_plan()
    store = np.zeros(3), np.zeros(2, np.int64), np.zeros(3, np.uint8), np.zeros(2, np.uint8)
    tl = loop.TickLoop(p, [], *store)
    try:
        attn = np.zeros(1, np.int32)
        assert tl.run(0, 5, attn) == 5
        attn[0] = 1
        assert tl.run(5, 8, attn) == 6  # the same array, cached: still read live
        assert tl.run(6, 8, attn.ctypes.data) == 7  # a raw address
        assert tl.run(7, 9, None) == 9
    finally:
        tl.close()
