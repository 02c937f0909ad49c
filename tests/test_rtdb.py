"""The shared-memory RTDB: attach by name from other processes, consistent snapshots,
writes at tick boundaries, overrides, clean-up and stale databases."""
from __future__ import annotations

import os
import shutil
import signal
import stat
import subprocess
import sys
import time

import numpy as np
import pytest

import rtdb
from orchestrator.errors import RtdbError
from rtdb import layout as L
from tests.test_cli import component, read_csv, rtcosim, write_ssd
from tests.conftest import client_events


def start_run(ssd, *args):
    proc = subprocess.Popen([sys.executable, "-m", "io_clients.cli", "run", str(ssd), *map(str, args)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    name = ssd.stem
    deadline = time.monotonic() + 20
    while time.monotonic() < deadline:
        try:
            db = rtdb.attach(name)
            if db.state == "running":
                return proc, db
            db.close()
        except RtdbError:
            pass
        if proc.poll() is not None:
            raise AssertionError(proc.communicate())
        time.sleep(0.02)
    proc.kill()
    raise AssertionError("the run did not come up")


@pytest.fixture
def live(tmp_path, test_fmus):
    for name in ("Counter", "Integrator", "Gain"):
        shutil.copy(test_fmus[name], tmp_path / f"{name}.fmu")
    ssd = write_ssd(tmp_path, f"live{os.getpid()}", [component("cnt", "Counter.fmu", params={"slope": 1.0}),
                                                     component("i", "Integrator.fmu"),
                                                     component("g", "Gain.fmu", params={"k": 1.0})],
                    [("cnt", "ramp", "g", "u")], h=0.001, stop=20.0)
    procs = []

    def start(*args):
        proc, db = start_run(ssd, "--realtime", *args)
        procs.append((proc, db))
        return proc, db

    yield start
    for proc, db in procs:
        db.close()
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
            try:
                proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                proc.kill()


@pytest.mark.parametrize("workers", ["0", "2"])
def test_snapshots_are_one_tick_each(live, workers):
    proc, db = live("--workers", workers)
    h = db.catalog.base_step
    seen = set()
    reads, deadline = 0, time.monotonic() + 20
    # at least 3000 reads, and on until the run has moved (a loaded machine may step it slowly)
    while reads < 3000 or (len(seen) <= 10 and time.monotonic() < deadline):
        reads += 1
        snap = db.snapshot()
        # every value of one snapshot belongs to the same tick: count == tick, ramp == t_end == tick*h
        assert snap["cnt.count"] == snap.tick
        assert snap["cnt.t_end"] == pytest.approx(snap.tick * h, abs=1e-9)
        assert snap["g.u"] == snap["cnt.ramp"]  # inputs fed at the same tick from the committed values
        seen.add(snap.tick)
    assert len(seen) > 10  # the run moved while we read


def test_catalog_names_types_units_and_owners(live):
    proc, db = live()
    sig = db.signal("cnt.count")
    assert sig.type == "Int32" and sig.causality == "output" and sig.owner == "cnt"
    assert db.signal("i.u").driven_by is None and db.signal("g.u").driven_by == "cnt.ramp"
    assert db.catalog.component_names == ["cnt", "i", "g"]
    mode = stat.S_IMODE(os.stat(db.path).st_mode)
    assert mode == 0o600  # owner-only


def test_writes_take_effect_at_a_tick_boundary_and_are_logged(live):
    proc, db = live("--workers", "2")
    db.write("i.u", 4.0)
    deadline = time.monotonic() + 5
    while time.monotonic() < deadline and not db.events():
        time.sleep(0.01)
    (ev,) = db.events()
    assert ev.kind == "write" and ev.name == "i.u" and ev.value == 4.0
    time.sleep(0.2)
    snap = db.snapshot()
    # the integrator started integrating 4.0 at the logged tick: x = 4 * (tick - ev.tick) * h
    h = db.catalog.base_step
    assert snap["i.x"] == pytest.approx(4.0 * (snap.tick - ev.tick) * h, rel=1e-9)


def test_override_is_visible_to_every_client_and_released(live):
    proc, db = live()
    other = rtdb.attach(db.name)
    try:
        db.override("cnt.ramp", 7.5)
        deadline = time.monotonic() + 5
        while time.monotonic() < deadline and "cnt.ramp" not in other.overrides():
            time.sleep(0.01)
        assert other.overrides() == {"cnt.ramp": 7.5}
        forced_at = other.snapshot().tick  # the override is in force from this tick on
        deadline = time.monotonic() + 5  # a tick later (however loaded the machine) g has stepped on it
        while time.monotonic() < deadline and other.snapshot().tick < forced_at + 2:
            time.sleep(0.01)
        assert other.snapshot()["g.y"] == 7.5  # downstream sees the forced value
        db.release("cnt.ramp")
        deadline = time.monotonic() + 5
        while time.monotonic() < deadline and other.overrides():
            time.sleep(0.01)
        assert other.overrides() == {}
        assert [e.kind for e in client_events(other.events())] == ["override", "release"]
    finally:
        other.close()


def test_writes_that_cannot_work_are_refused_clearly(live):
    proc, db = live()
    with pytest.raises(RtdbError, match="driven by 'cnt.ramp'; use override"):
        db.write("g.u", 1.0)
    with pytest.raises(RtdbError, match="output; use override"):
        db.write("cnt.count", 1)
    with pytest.raises(RtdbError, match="fixed parameter"):
        db.write("cnt.slope", 2.0)
    with pytest.raises(RtdbError, match="no signal 'nope'"):
        db.write("nope", 1.0)
    with pytest.raises(RtdbError, match="not a number"):
        db.write("i.u", "abc")


def test_cli_clients_against_a_running_system(live):
    proc, db = live()
    name = db.name
    out = rtcosim("get", "--system", name, "cnt.count")
    assert out.returncode == 0 and out.stdout.startswith("cnt.count = ")
    assert rtcosim("set", "--system", name, "i.u", "2").returncode == 0
    assert rtcosim("override", "--system", name, "cnt.ramp", "1").returncode == 0
    out = rtcosim("signals", "--system", name, "cnt.*")
    assert "cnt.ramp" in out.stdout and "[override]" in out.stdout
    out = rtcosim("stats", "--system", name)
    assert "tick turnaround" in out.stdout and "deadline misses" in out.stdout
    import re

    margin = re.search(r"spin before each release: ([\d.]+) us", out.stdout)  # a paced run's adapted margin
    assert margin and 10 <= float(margin.group(1)) <= 0.1 * int(db.header["period_ns"]) / 1e3 + 1e-9
    out = rtcosim("events", "--system", name)
    assert "write" in out.stdout and "override" in out.stdout
    bad = rtcosim("get", "--system", name, "nope")
    assert bad.returncode != 0 and "no signal 'nope'" in bad.stderr
    bad = rtcosim("get", "--system", "no_such_system", "x")
    assert bad.returncode != 0 and "no running system named 'no_such_system'" in bad.stderr


def test_database_is_removed_after_ctrl_c(live):
    proc, db = live("--workers", "2")
    path = db.path
    db.close()
    proc.send_signal(signal.SIGINT)
    proc.wait(timeout=20)
    assert proc.returncode == 130
    assert not os.path.exists(path)


def test_stale_database_of_a_killed_run_is_reclaimed(tmp_path):
    name = f"stale{os.getpid()}"
    code = ("import rtdb, os, time; db = rtdb.create(%r, rtdb.Catalog(system='s', base_step=0.001), n_f64=1, n_i64=1, n_stats=1); "
            "print('ready', flush=True); time.sleep(60)" % name)
    child = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    assert child.stdout.readline().strip() == "ready"
    with pytest.raises(RtdbError, match="already running"):
        rtdb.create(name, rtdb.Catalog(system=name, base_step=0.001), n_f64=1, n_i64=1, n_stats=1)
    child.kill()
    child.wait()
    assert os.path.exists(rtdb.shm_path(name))  # kill -9 left it behind
    with pytest.raises(RtdbError, match="stale"):
        rtdb.attach(name)
    db = rtdb.create(name, rtdb.Catalog(system=name, base_step=0.001), n_f64=1, n_i64=1, n_stats=1)  # reclaimed
    db.close()
    db.close()  # safe twice
    assert not os.path.exists(rtdb.shm_path(name))


def test_client_of_another_layout_version_gets_a_clear_error():
    name = f"layout{os.getpid()}"
    db = rtdb.create(name, rtdb.Catalog(system=name, base_step=0.001), n_f64=1, n_i64=1, n_stats=1)
    try:
        db.header["layout_version"] = L.LAYOUT_VERSION + 1
        with pytest.raises(RtdbError, match="layout version"):
            rtdb.attach(name)
    finally:
        db.close()


def test_history_ring_is_lossless_or_counts_what_it_lost():
    name = f"hist{os.getpid()}"
    db = rtdb.create(name, rtdb.Catalog(system=name, base_step=0.001, signals=(
        rtdb.SignalInfo(name="x", type="Float64", unit=None, causality="output", owner="", store=0, slot=0),)), n_f64=1, n_i64=1, n_stats=1, history_cap=8)
    try:
        for k in range(20):  # what the engine does per published tick
            db.history[k % 8, 0] = k
            db.history[k % 8, 1] = np.array(k * 0.5).view(np.int64)
            db.header["history_head"] = k + 1
        rows, nxt, lost = db.history_since(0)
        assert lost == 12 and nxt == 20
        ticks, f64, _ = db.split_row(rows)
        assert list(ticks) == list(range(12, 20)) and list(f64[:, 0]) == [k * 0.5 for k in range(12, 20)]
        rows, nxt, lost = db.history_since(20)
        assert len(rows) == 0 and lost == 0
    finally:
        db.close()


def _catalog(name):
    return rtdb.Catalog(system=name, base_step=0.001, signals=(
        rtdb.SignalInfo(name="u", type="Float64", unit=None, causality="system_input", owner="", store=0, slot=0),
        rtdb.SignalInfo(name="n", type="Int32", unit=None, causality="system_input", owner="", store=1, slot=0),
        rtdb.SignalInfo(name="b", type="Boolean", unit=None, causality="system_input", owner="", store=1, slot=1)))


def test_databases_live_in_a_private_folder_and_links_are_refused(tmp_path):
    name = f"priv{os.getpid()}"
    db = rtdb.create(name, _catalog(name), n_f64=1, n_i64=2, n_stats=1)
    try:
        folder = os.path.dirname(db.path)
        assert stat.S_IMODE(os.stat(folder).st_mode) == 0o700 and os.stat(folder).st_uid == os.geteuid()
        assert stat.S_IMODE(os.stat(db.path).st_mode) == 0o600
        # a link planted in the folder is never followed
        planted = f"planted{os.getpid()}"
        os.symlink(db.path, rtdb.shm_path(planted))
        try:
            with pytest.raises(RtdbError, match="symbolic link"):
                rtdb.attach(planted)
        finally:
            os.unlink(rtdb.shm_path(planted))
        # a database readable by others is refused
        os.chmod(db.path, 0o644)
        with pytest.raises(RtdbError, match="not a database of this user"):
            rtdb.attach(name)
        os.chmod(db.path, 0o600)
    finally:
        db.close()


def test_creation_is_exclusive(monkeypatch):
    """Two runs of one name starting at the same moment: both pass the 'is it there?'
    check, only one may publish (the second's link fails)."""
    name = f"excl{os.getpid()}"
    db = rtdb.create(name, _catalog(name), n_f64=1, n_i64=2, n_stats=1)
    try:
        import rtdb.database as D

        monkeypatch.setattr(D.os.path, "lexists", lambda p: False)  # the second saw nothing yet
        with pytest.raises(RtdbError, match="already running .started at the same moment"):
            rtdb.create(name, _catalog(name), n_f64=1, n_i64=2, n_stats=1)
        monkeypatch.undo()
        assert rtdb.attach(name).catalog.system == name  # the first is untouched
        assert not [f for f in os.listdir(os.path.dirname(db.path)) if f.startswith(f"rtcosim.{name}.")]
    finally:
        db.close()


@pytest.mark.parametrize("signal,value,words", [("u", "inf", "not a finite number"), ("u", float("nan"), "finite"),
                                                ("u", "1e400", "finite"), ("u", "abc", "not a number"),
                                                ("n", 2**31, "out of range for Int32"), ("n", "2.5", "integer"),
                                                ("b", "maybe", "not a Boolean"), ("b", 2, "out of range")])
def test_values_are_checked_at_the_door(signal, value, words):
    name = f"door{os.getpid()}"
    db = rtdb.create(name, _catalog(name), n_f64=1, n_i64=2, n_stats=1)
    try:
        with pytest.raises(RtdbError, match=words):
            db.write(signal, value)
        with pytest.raises(RtdbError, match=words):
            db.override(signal, value)
        db.write("n", "-7")
        db.write("b", "true")
        db.write("u", "0.25")
        assert [(k, s.name, v) for k, s, v in db.take_writes()] == [(L.WRITE, "n", -7), (L.WRITE, "b", True),
                                                                     (L.WRITE, "u", 0.25)]
    finally:
        db.close()


def test_a_damaged_write_queue_is_dropped_not_followed():
    name = f"dmg{os.getpid()}"
    db = rtdb.create(name, _catalog(name), n_f64=1, n_i64=2, n_stats=1)
    try:
        db.write("u", 1.0)
        db.header["queue_head"] = 2**62  # a client scribbled over the index
        assert db.take_writes() == []
        assert int(db.header["queue_dropped"]) == 1
        db.write("u", 2.0)  # the queue works again
        assert [(s.name, v) for _, s, v in db.take_writes()] == [("u", 2.0)]
        e = db.queue[int(db.header["queue_head"]) % len(db.queue)]
        e["kind"], e["store"], e["slot"] = 77, 0, 0  # an entry of no known kind
        db.header["queue_head"] = int(db.header["queue_head"]) + 1
        assert db.take_writes() == [] and int(db.header["queue_dropped"]) == 2
    finally:
        db.close()


@pytest.mark.parametrize("workers", ["0", "1"])
def test_wait_for_tick_blocks_until_the_next_publication_and_never_spins(live, workers):
    """A client following the run sleeps in the kernel: it gets every new tick as it is
    published, and while the run is held it uses (almost) no CPU until its timeout."""
    proc, db = live("--workers", workers)
    db.wait_state("running", timeout=20)
    last = db.snapshot().tick
    got = []
    for _ in range(50):
        tick = db.wait_for_tick(last, timeout=5.0)
        assert tick > last  # returned because a later tick was published, not by the timeout
        assert db.snapshot().tick >= tick
        got.append(tick)
        last = tick
    assert got == sorted(got) and got[-1] - got[0] < 50 * 20  # one publication at a time, at 1 ms ticks
    db.pause()
    db.wait_state("paused", timeout=10)
    held = db.snapshot().tick
    cpu0, wall0 = time.process_time(), time.monotonic()
    assert db.wait_for_tick(held, timeout=1.0) == held  # nothing new while held: back at the timeout
    assert time.monotonic() - wall0 >= 0.95
    assert time.process_time() - cpu0 < 0.1  # slept: a poll or a spin would have burnt the second
    db.resume()
    assert db.wait_for_tick(held, timeout=5.0) > held


@pytest.mark.parametrize("workers", ["1", "2"])
def test_a_truncated_database_stops_the_run_with_a_message_not_a_bus_error(live, tmp_path, workers):
    """Truncating the live file (root, or the same user, can) used to kill the run and its
    clients with "Bus error": now the clients refuse in one line, and the run stops naming
    the file, the rows it had fed kept."""
    out = tmp_path / "out.csv"
    proc, db = live("--workers", workers, "--out", out)
    db.wait_state("running", timeout=20)
    db.wait_for_tick(db.snapshot().tick + 200, timeout=10)
    path = db.path
    os.truncate(path, 4096)
    assert not db.intact
    with pytest.raises(RtdbError, match="was truncated by another process"):
        db.snapshot()
    get = rtcosim("get", "--system", db.name, "cnt.count")
    assert get.returncode != 0 and "Bus error" not in get.stderr and get.stderr.count("\n") == 1, get.stderr
    proc.wait(timeout=30)
    err = proc.stderr.read()
    assert proc.returncode not in (0, -signal.SIGBUS) and "Traceback" not in err, err
    assert "was truncated by another process" in err and path in err, err
    rows = read_csv(out)
    counts = [int(float(r["cnt.count"])) for r in rows]
    assert len(rows) > 100 and counts == list(range(counts[0], counts[0] + len(rows)))  # every tick, no gap


def _stats_row_of(durations_ns):
    """A statistics row filled as tickloop.c's stat_add fills it (the same bin formula)."""
    row = np.zeros((), dtype=L.STATS_ROW)
    for ns in durations_ns:
        row["hist"][L.hist_bin(int(ns))] += 1
    row["count"], row["min"], row["max"], row["sum"] = len(durations_ns), min(durations_ns), max(durations_ns), \
        sum(durations_ns)
    return row


def test_histogram_bins_hold_their_durations():
    # every duration lies in [lower, upper) of its bin, and a bin is at most 1/16 of its lower edge wide
    for ns in [0, 1, 15, 16, 17, 31, 32, 1000, 18_400, 65_535, 65_536, 10**9, 2**41 - 1]:
        b = L.hist_bin(ns)
        assert L.bin_lower_ns(b) <= ns < L.bin_upper_ns(b), ns
        if ns >= 16:
            assert L.bin_upper_ns(b) - L.bin_lower_ns(b) <= L.bin_lower_ns(b) / 16
    assert L.hist_bin(2**45) == L.HIST_BINS - 1  # beyond the range: the last bin, not past the array


def test_percentiles_from_the_histogram_within_a_bin_fraction():
    from rtdb.database import summarize

    # evenly spread turnarounds 10.000-29.999 us: median 20 us, p99 29.8 us (by hand)
    even = list(range(10_000, 30_000))
    st = summarize(_stats_row_of(even))
    assert st["median"] == pytest.approx(20.0, abs=0.05)
    assert st["p99"] == pytest.approx(29.8, abs=0.05)
    assert st["min"] == 10.0 and st["max"] == 29.999
    # all alike: every percentile is that value (clamped to the min and max seen)
    st = summarize(_stats_row_of([18_300] * 100))
    assert st["median"] == st["p99.9"] == 18.3
    # two clusters: 90 % at 7 us, 10 % at 500 us: the median is 7, p99 500 (not a bin's edge)
    st = summarize(_stats_row_of([7_000] * 900 + [500_000] * 100))
    assert st["median"] == pytest.approx(7.0, rel=0.07) and st["p99"] == pytest.approx(500.0, rel=0.07)
