"""Worker processes: identical results for every layout, and crash isolation.

Real processes, real shared memory, real crashing FMUs (the Faulty test FMUs segfault,
abort or hang on request).
"""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

from rtdb import shm_path
from tests.test_cli import component, read_csv, rtcosim, run_name, write_ssd


def _annotated(source, name, worker, rate=None, params=None):
    """A component line with the project's rate/worker annotation."""
    text = component(name, source, rate=rate, params=params)
    attrs = f'worker="{worker}"' + (f' rate="{rate}"' if rate else "")
    if rate:
        return text.replace(f'rate="{rate}"/>', f'{attrs}/>')
    return text.replace("</ssd:Component>", '<ssd:Annotations><ssc:Annotation type="org.rtcosim"><rt:Component '
                        f'xmlns:rt="urn:rtcosim:ssp:1" {attrs}/></ssc:Annotation></ssd:Annotations></ssd:Component>')


@pytest.fixture
def chain(tmp_path, test_fmus):
    """ramp (k=1) -> i1 (k=3) -> g (k=2) -> i2 (k=1), plus a free counter."""
    for name in ("Counter", "Integrator", "Gain", "Faulty"):
        shutil.copy(test_fmus[name], tmp_path / f"{name}.fmu")

    def make(name, workers=None):
        w = workers or {}
        spec = [("ramp", "Counter.fmu", None, {"slope": 2.0}), ("i1", "Integrator.fmu", 3, None),
                ("g", "Gain.fmu", 2, {"k": -0.5}), ("i2", "Integrator.fmu", None, None),
                ("cnt", "Counter.fmu", None, None)]
        comps = [(_annotated(src, n, w[n], rate, params) if n in w else component(n, src, rate=rate, params=params))
                 for n, src, rate, params in spec]
        return write_ssd(tmp_path, name, comps, [("ramp", "ramp", "i1", "u"), ("i1", "x", "g", "u"),
                                                 ("g", "y", "i2", "u")], h=0.01, stop=0.6)
    return make


def test_every_layout_gives_bit_identical_results(chain, tmp_path):
    ref = tmp_path / "ref.csv"
    assert rtcosim("run", chain("ref"), "--out", ref).returncode == 0
    expected = ref.read_bytes()
    assert len(expected.splitlines()) == 62
    layouts = [("w1", [], None), ("w2", ["--workers", "2"], None), ("w3", ["--workers", "3"], None),
               ("ann", ["--workers", "2"], {"ramp": 2, "i1": 1, "g": 2, "i2": 1, "cnt": 2}),
               ("slow_alone", ["--workers", "2"], {"ramp": 1, "i1": 2, "g": 1, "i2": 1, "cnt": 1})]
    for name, extra, ann in layouts:
        out = tmp_path / f"{name}.csv"
        args = ["run", chain(name, ann), "--out", out] + (extra or ["--workers", "1"])
        proc = rtcosim(*args)
        assert proc.returncode == 0, (name, proc.stderr)
        assert out.read_bytes() == expected, name




@pytest.mark.parametrize("mode,words", [(5, "crashed (SIGSEGV)"), (6, "crashed (SIGABRT)"), (7, "hung"),
                                        (1, "fmi2Error")])
@pytest.mark.parametrize("faulty_worker", [1, 2])
def test_a_crashing_or_hanging_fmu_stops_the_run_cleanly(tmp_path, test_fmus, mode, words, faulty_worker):
    for name in ("Counter", "Faulty"):
        shutil.copy(test_fmus[name], tmp_path / f"{name}.fmu")
    other = 3 - faulty_worker
    ssd = write_ssd(tmp_path, f"crash{mode}{faulty_worker}",
                    [_annotated("Faulty.fmu", "f", faulty_worker, params={"fail_at": 0.5}),
                     _annotated("Counter.fmu", "c", other)], [], h=0.1, stop=1.0)
    name, tmp = run_name("crash"), tmp_path / "tmp"  # this run's database and temporary folders only
    tmp.mkdir()
    out = tmp_path / "r.csv"
    t0 = time.monotonic()
    proc = rtcosim("run", ssd, "--workers", "2", "--param", f"f.mode={mode}", "--watchdog", "0.5", "--out", out,
                   "--name", name, tmpdir=tmp)
    assert time.monotonic() - t0 < 30
    assert proc.returncode != 0
    errors = [line for line in proc.stderr.splitlines() if line.startswith("error:")]
    assert len(errors) == 1, proc.stderr
    assert "'f'" in errors[0] and words in errors[0] and "t=0.5" in errors[0]
    rows = read_csv(out)  # what was computed before the failure is kept: ticks 0..5
    assert [float(r["time"]) for r in rows] == pytest.approx([0.1 * i for i in range(6)])
    assert [int(r["c.count"]) for r in rows] == list(range(6))
    assert not os.path.exists(shm_path(name))  # no shared memory left behind,
    assert list(tmp.iterdir()) == []  # no extracted FMU, no run folder


def test_terminate_request_from_another_worker_is_a_clean_end(tmp_path, test_fmus):
    for name in ("Counter", "Faulty3"):
        shutil.copy(test_fmus[name], tmp_path / f"{name}.fmu")
    ssd = write_ssd(tmp_path, "term2", [_annotated("Counter.fmu", "c", 1),
                                        _annotated("Faulty3.fmu", "f", 2, params={"fail_at": 0.3})], [],
                    h=0.1, stop=1.0)
    out = tmp_path / "t.csv"
    proc = rtcosim("run", ssd, "--workers", "2", "--param", "f.mode=4", "--out", out)
    assert proc.returncode == 0, proc.stderr
    assert "asked to end the simulation" in proc.stdout
    # Faulty3 completes the step from 0.3 before asking to end: it is kept, the run ends at 0.4
    assert [float(r["time"]) for r in read_csv(out)] == pytest.approx([0.0, 0.1, 0.2, 0.3, 0.4])


def _workers_of(pid: int) -> dict[int, str]:
    """The run's worker processes as they are now (forks of it: the same command line; a
    passing child such as a compiler is not one), each with its Cpus_allowed_list."""
    try:
        own = Path(f"/proc/{pid}/cmdline").read_bytes()
        kids = [int(k) for k in Path(f"/proc/{pid}/task/{pid}/children").read_text().split()]
    except OSError:
        return {}
    out = {}
    for kid in kids:
        try:
            if Path(f"/proc/{kid}/cmdline").read_bytes() != own:
                continue
            status = Path(f"/proc/{kid}/status").read_text()
        except OSError:  # gone meanwhile
            continue
        out[kid] = next(l for l in status.splitlines() if l.startswith("Cpus_allowed_list")).split(":")[1].strip()
    return out


def test_workers_are_pinned_to_cores(tmp_path, test_fmus):
    if len(os.sched_getaffinity(0)) < 2:
        pytest.skip("needs two CPUs")
    shutil.copy(test_fmus["Counter"], tmp_path / "Counter.fmu")
    # long enough to be watched however loaded the machine is; the test stops it
    ssd = write_ssd(tmp_path, "pinned", [component("a", "Counter.fmu"), component("b", "Counter.fmu")], [],
                    h=0.01, stop=60.0)
    cpus = sorted(os.sched_getaffinity(0))[:2]
    name = run_name("pinned")
    proc = subprocess.Popen([sys.executable, "-m", "io_clients.cli", "run", str(ssd), "--realtime", "--workers",
                             "2", "--cpus", f"{cpus[0]},{cpus[1]}", "--name", name], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE)
    try:
        seen: dict[int, str] = {}
        expected = sorted(str(c) for c in cpus)
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline and sorted(seen.values()) != expected:  # pinned just after fork
            assert proc.poll() is None, proc.communicate()
            seen = _workers_of(proc.pid)
            time.sleep(0.1)
        assert sorted(seen.values()) == expected, seen
    finally:
        proc.terminate()
        proc.wait(timeout=20)
    assert not os.path.exists(shm_path(name))


def test_balancing_by_measured_step_cost_and_rate(test_fmus):
    from orchestrator.engine.workers import assign_workers, measure_step_costs
    from orchestrator.plan import build_plan
    from orchestrator.ssp.model import Component, SystemStructure

    comps = tuple(Component(n, str(test_fmus["Counter"]), rate=r) for n, r in
                  (("a", 1), ("b", 1), ("c", 2), ("d", 1)))
    plan = build_plan(SystemStructure(name="bal", file="bal", ssp_version="1.0", components=comps, connections=(),
                                      base_step=0.001, start_time=0.0, stop_time=1.0))
    # loads per tick: a 100, b 10, c 80/2 = 40, d 50 -> largest first: a->0, d->1, c->1, b->1 (90 vs 100)
    assert assign_workers(plan, 2, {"a": 100, "b": 10, "c": 80, "d": 50}) == [0, 1, 1, 1]
    # without measurements every step costs the same: rate 1 weighs 1, rate 2 weighs 1/2
    assert assign_workers(plan, 2) == [0, 1, 1, 0]
    costs, problem = measure_step_costs(plan, steps=20)
    assert problem is None
    assert set(costs) == {"a", "b", "c", "d"} and all(v > 0 for v in costs.values())


def test_realtime_priority_is_applied_or_reported(tmp_path, test_fmus):
    shutil.copy(test_fmus["Counter"], tmp_path / "Counter.fmu")
    ssd = write_ssd(tmp_path, "prio", [component("a", "Counter.fmu")], [], h=0.001, stop=0.2)
    proc = rtcosim("run", ssd, "--realtime", "--workers", "1", "--rt-priority", "10")
    assert proc.returncode == 0, proc.stderr
    allowed = True
    try:  # can this process take SCHED_FIFO at all? then the worker must have had it
        child = subprocess.run([sys.executable, "-c", "import os; os.sched_setscheduler(0, os.SCHED_FIFO, "
                                "os.sched_param(10))"], capture_output=True)
        allowed = child.returncode == 0
    except OSError:
        allowed = False
    if allowed:
        assert "no real-time priority" not in proc.stderr
    else:
        assert "no real-time priority" in proc.stderr
    bad = rtcosim("run", ssd, "--workers", "0", "--rt-priority", "10")
    assert bad.returncode == 2 and "--rt-priority 10" in bad.stderr


def test_parameter_values_in_the_store_do_not_depend_on_worker_start_order(chain, tmp_path):
    """Every worker writes only its own components' start values: a late worker must not
    put an FMU default over a parameter another worker has already set (seen as a flaky
    parameter value in the CSV). Run a few times, since it depends on timing."""
    ref = tmp_path / "ref.csv"
    assert rtcosim("run", chain("pref"), "--workers", "0", "--out", ref, "--signals", "*").returncode == 0
    for k in range(12):
        out = tmp_path / f"p{k}.csv"
        proc = rtcosim("run", chain(f"p{k}"), "--workers", "3", "--out", out, "--signals", "*")
        assert proc.returncode == 0, proc.stderr
        assert out.read_bytes() == ref.read_bytes(), k


def test_components_exchanging_strings_may_step_in_any_worker(tmp_path, test_fmus):
    # Strings live in the shared int64 store (rtdb.codec STR_WORDS), so a and b may step in
    # different workers; the rows are those of --workers 0
    for name in ("Feedthrough", "Counter"):
        shutil.copy(test_fmus[name], tmp_path / f"{name}.fmu")
    conns = [("a", "String_out", "b", "String_in")]
    spread = write_ssd(tmp_path, "strs2", [_annotated("Feedthrough.fmu", "a", 1), _annotated("Feedthrough.fmu", "b", 2),
                                           component("c", "Counter.fmu")], conns, h=0.1, stop=0.5)
    texts = []
    for workers in ("0", "2"):
        out = tmp_path / f"s{workers}.csv"
        proc = rtcosim("run", spread, "--workers", workers, "--param", "a.String_in=hi", "--out", out)
        assert proc.returncode == 0, proc.stderr
        texts.append(out.read_text())
        assert {r["b.String_out"] for r in read_csv(out)} == {"hi"}
    assert texts[0] == texts[1]


_forks = [0]
os.register_at_fork(after_in_parent=lambda: _forks.__setitem__(0, _forks[0] + 1))


def test_no_fmu_steps_outside_the_run_unless_balance_measure_is_asked(tmp_path, test_fmus, monkeypatch):
    """On a HIL bench an FMU may drive hardware: by default the workers are balanced by the
    previous run's step costs (or by rate) and no process but the run's own workers ever
    loads an FMU; --balance measure adds one throw-away process that steps them all."""
    from orchestrator.run import RunOptions, load_plan, run_plan

    monkeypatch.setenv("RTCOSIM_CACHE", str(tmp_path / "cache"))
    shutil.copy(test_fmus["Counter"], tmp_path / "Counter.fmu")
    ssd = write_ssd(tmp_path, "bal", [component("a", "Counter.fmu"), component("b", "Counter.fmu"),
                                      component("c", "Counter.fmu")], [], h=0.01, stop=0.1)

    def run(balance):
        before = _forks[0]
        result = run_plan(load_plan(str(ssd)), RunOptions(workers=2, balance=balance, name=run_name("bal")))
        return _forks[0] - before, " ".join(result.notes)

    forks, notes = run("auto")  # nothing remembered yet: by rate
    assert forks == 2 and "balanced by rate" in notes
    memory = json.loads((tmp_path / "cache" / "step-costs.json").read_text())
    assert len(memory) == 1 and all(v["ns"] > 0 for v in memory.values())  # one FMU at one step size
    forks, notes = run("auto")  # the first run's costs balance the second
    assert forks == 2 and "balanced by the previous run's step costs" in notes
    forks, notes = run("rate")
    assert forks == 2 and "balanced by rate" in notes
    forks, notes = run("measure")  # asked for: one more process, which steps every FMU
    assert forks == 3 and "balanced by measured step cost" in notes
