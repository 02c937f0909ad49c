"""Sweeps: designs, metric expressions, runs on a real Dask LocalCluster of processes, a
variant whose FMU segfaults its worker, the results table on disk, the CLI's one-line errors.

The test system is an Integrator (x0 fixed parameter, input u held by --param, x += u*h)
beside a Faulty FMU (mode 5: a segmentation fault at fail_at, mode 1: an FMI error). With
h = 0.1 s and a stop time of 1.2 s, x(T) = x0 + u*T and the integral of x over [0, T] is
x0*T + u*T^2/2 (x is linear in t, so the trapezoid rule is exact).
"""
from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from orchestrator.errors import ConfigError, ValidationError
from io_clients.sweep import Sweep, linspace, parse_metric, span
from io_clients.sweep.design import grid, latin_hypercube, parse_param
from io_clients.sweep.metrics import parse_metric_option
from tests.test_cli import component, fmu_dir, rtcosim, write_ssd  # noqa: F401 - fmu_dir: a fixture

T = 1.2


@pytest.fixture
def system(fmu_dir):
    return write_ssd(fmu_dir, "sweepsys", [component("integ", "Integrator.fmu"),
                                          component("fault", "Faulty.fmu", params={"fail_at": 0.5})], [], h=0.1, stop=T)


@pytest.fixture(scope="module")
def cluster(dask_scheduler):
    from distributed import Client

    with Client(dask_scheduler) as client:
        yield client


# -- designs ---------------------------------------------------------------------------------
def test_a_grid_is_every_combination_last_fastest_with_ends_included():
    specs = [parse_param("chassis.m_sprung=1200:1800:7"), parse_param("brake.mode=1,2"), parse_param("c.k=0.5")]
    assert specs[0].values == (1200.0, 1300.0, 1400.0, 1500.0, 1600.0, 1700.0, 1800.0)
    variants = grid(specs)
    assert len(variants) == 14
    assert variants[0] == {"chassis.m_sprung": 1200.0, "brake.mode": 1, "c.k": 0.5}
    assert variants[1] == {"chassis.m_sprung": 1200.0, "brake.mode": 2, "c.k": 0.5}
    assert variants[-1] == {"chassis.m_sprung": 1800.0, "brake.mode": 2, "c.k": 0.5}
    assert parse_param("x=50 km/h,60 km/h").values == ("50 km/h", "60 km/h")  # text passes through (units)


def test_a_latin_hypercube_samples_each_stratum_once_reproducibly():
    specs = [parse_param("a=0:10"), parse_param("b=100:200"), parse_param("c=7")]
    first = latin_hypercube(specs, 5, seed=3)
    assert first == latin_hypercube(specs, 5, seed=3)
    assert first != latin_hypercube(specs, 5, seed=4)
    for name, lo, hi in (("a", 0, 10), ("b", 100, 200)):
        strata = sorted(int((v[name] - lo) / (hi - lo) * 5) for v in first)
        assert strata == [0, 1, 2, 3, 4]  # one sample in each fifth of the range
    assert all(v["c"] == 7 for v in first)


@pytest.mark.parametrize("option, fragment", [
    ("m=1800:1200:3", "below its start"), ("m=a:b:3", "not a number"), ("m=1:2:x", "whole number"),
    ("m=1:2:0", "at least 1"), ("m", "NAME=lo:hi:n"), ("m=1,,2", "empty value"), ("m=1:2:3:4", "a range is"),
])
def test_bad_param_options_are_one_line_errors(option, fragment):
    with pytest.raises(ConfigError, match=fragment) as info:
        parse_param(option)
    assert "\n" not in str(info.value) and option in str(info.value)


def test_lhs_refuses_lists_and_a_grid_refuses_bare_ranges():
    with pytest.raises(ConfigError, match="with --lhs give a range"):
        latin_hypercube([parse_param("a=1,2")], 4)
    with pytest.raises(ConfigError, match="needs --lhs"):
        grid([parse_param("a=1:2")])


# -- metrics ---------------------------------------------------------------------------------
def test_metrics_compute_from_traces_as_by_hand():
    t = np.arange(0, 11) * 0.1  # 0 .. 1.0 s
    cols = {"a.v": 2.0 * t, "b": np.where(t > 0.45, 1.0, 0.0)}
    ev = lambda text: parse_metric("m", text).evaluate(t, cols)  # noqa: E731
    assert ev("final(a.v)") == pytest.approx(2.0)
    assert ev("max(a.v * 3.6) - min(a.v)") == pytest.approx(7.2)
    assert ev("integral(a.v)") == pytest.approx(1.0)  # int_0^1 2t dt
    assert ev("integral(a.v, 0.5, 1.0)") == pytest.approx(0.75)
    assert ev("at(a.v, 0.33)") == pytest.approx(0.6)  # nearest sample, t = 0.3
    assert ev("time_above(b, 0.5)") == pytest.approx(0.5)
    assert ev("time_above(a.v, 99)") == math.inf
    assert ev("mean(\"b\")") == pytest.approx(6 / 11)
    assert ev("sqrt(rms(a.v) ** 2)") == pytest.approx(math.sqrt(np.mean((2 * t) ** 2)))
    assert ev("-initial(a.v) + 1") == 1.0
    assert parse_metric("m", "max(a.v) + at(b, 1)").signals == ("a.v", "b")


@pytest.mark.parametrize("text, fragment", [
    ("__import__('os').system('true')", "unknown function"),
    ("final(x", "not an expression"),
    ("x + 1", "this is a trace"),
    ("max()", "needs a signal"),
    ("at(x)", "takes a trace and a time"),
    ("max(x, 5, 1)", "window ends"),
    ("max(x, y)", "must be a number"),
    ("max(x)[0]", "not allowed"),
    ("(lambda: 1)()", "unknown function"),
    ("max(x, key=1)", "positional"),
    ("'x'", "inside a function"),
    ("max(1)", "must be a signal"),
])
def test_bad_metric_expressions_are_one_line_errors_never_run(text, fragment):
    with pytest.raises(ConfigError, match=fragment) as info:
        parse_metric("m", text)
    assert "\n" not in str(info.value)
    with pytest.raises(ConfigError, match="NAME=EXPRESSION"):
        parse_metric_option("max(x)")


# -- runs ------------------------------------------------------------------------------------
def test_each_variants_metrics_match_the_hand_calculation_in_one_process(system, tmp_path):
    sweep = Sweep(system, params={"integ.x0": linspace(0, 2, 3), "integ.u": (1.0, 3.0)},
                  metrics={"x_end": "final(integ.x)", "area": "integral(integ.x)", "x_half": "at(integ.x, 0.6)"})
    table = sweep.run(workers=0, out=tmp_path / "r.csv")
    assert list(table["status"]) == ["ok"] * 6
    assert list(table.columns[:3]) == ["variant", "integ.x0", "integ.u"]
    for _, row in table.iterrows():
        x0, u = row["integ.x0"], row["integ.u"]
        assert row["x_end"] == pytest.approx(x0 + u * T, abs=1e-9)
        assert row["area"] == pytest.approx(x0 * T + u * T * T / 2, abs=1e-9)
        assert row["x_half"] == pytest.approx(x0 + u * 0.6, abs=1e-9)
    assert table["load_seconds"].iloc[0] > 0 and (table["load_seconds"].iloc[1:] == 0).all()  # loaded once
    back = pd.read_csv(tmp_path / "r.csv")
    assert back["x_end"].tolist() == pytest.approx(table["x_end"].tolist())


_CRASH_SWEEP = """
import sys
import dask
from distributed import Client, LocalCluster
from io_clients.sweep import Sweep
from io_clients.sweep.sweep import _LOCAL_CONFIG

system, out = sys.argv[1], sys.argv[2]
modes = [0, 5, 0, 1, 0, 0]
sweep = Sweep(system, variants=[{"fault.mode": m, "integ.u": float(k), "integ.x0": 1.0} for k, m in
                                enumerate(modes)], metrics={"x_end": "final(integ.x)"})
if __name__ == "__main__":
    with dask.config.set(_LOCAL_CONFIG):
        with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0",
                          silence_logs=50) as lc, Client(lc) as client:
            sweep.run(client=client, out=out, progress=False)
"""


def test_on_dask_a_segfaulting_variant_is_recorded_and_the_others_succeed(system, tmp_path):
    # In a process of its own, with a cluster of its own: a long test session's process (hundreds of
    # forks, threads and signal handlers of other tests behind it) is no place to watch Dask's nanny
    # restart a worker whose FMU segfaulted.
    import subprocess
    import sys

    out = tmp_path / "results.parquet"
    script = tmp_path / "crash_sweep.py"
    script.write_text(_CRASH_SWEEP)
    proc = subprocess.run([sys.executable, str(script), str(system), str(out)], capture_output=True, text=True,
                          timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    table = pd.read_parquet(out)
    assert list(table["status"]) == ["ok", "crashed", "ok", "failed", "ok", "ok"]
    assert "worker process died" in table["message"][1] and "twice" in table["message"][1]
    assert "Faulty" in table["message"][3] and "\n" not in table["message"][3]
    for k in (0, 2, 4, 5):
        assert table["x_end"][k] == pytest.approx(1.0 + k * T, abs=1e-9)
    assert math.isnan(table["x_end"][1]) and math.isnan(table["x_end"][3])
    # a worker reused its loaded system: fewer loads than variants that ran there
    ok = table[table["status"] == "ok"]
    assert (ok["load_seconds"] == 0).any()
    back = pd.read_parquet(out)
    assert list(back["status"]) == list(table["status"])
    assert back["x_end"][4] == pytest.approx(1.0 + 4 * T, abs=1e-9)


def test_a_latin_hypercube_runs_on_a_local_cluster(system, dask_scheduler):
    sweep = Sweep(system, params={"integ.u": span(0.0, 2.0), "integ.x0": 0.5}, lhs=4, seed=1,
                  metrics={"x_end": "final(integ.x)"})
    table = sweep.run(scheduler=dask_scheduler, progress=False)  # a cluster of its own: the CLI test below
    assert list(table["status"]) == ["ok"] * 4
    assert table["x_end"].tolist() == pytest.approx((0.5 + table["integ.u"] * T).tolist(), abs=1e-9)
    assert sorted(int(u / 2.0 * 4) for u in table["integ.u"]) == [0, 1, 2, 3]


def test_bad_names_are_found_before_any_run(system, tmp_path):
    with pytest.raises(ValidationError, match="no signal 'integ.y'"):
        Sweep(system, params={"integ.u": (1.0,)}, metrics={"m": "final(integ.y)"})
    with pytest.raises(ValidationError, match="integ.nope"):
        Sweep(system, params={"integ.nope": (1.0,)}, metrics={"m": "final(integ.x)"})
    with pytest.raises(ConfigError, match=r"\.parquet or \.csv"):
        Sweep(system, params={"integ.u": (1.0,)}, metrics={"m": "final(integ.x)"}, out=tmp_path / "r.xlsx")


# -- the command line ------------------------------------------------------------------------
def test_the_sweep_command_writes_the_table(system, tmp_path):
    out = tmp_path / "s.csv"
    proc = rtcosim("sweep", system, "--param", "integ.u=0:2", "--param", "integ.x0=1", "--lhs", "3", "--seed", "2",
                   "--metric", "x_end=final(integ.x)", "--workers", "0", "--out", out)
    assert proc.returncode == 0, proc.stderr
    table = pd.read_csv(out)
    assert len(table) == 3
    assert table["x_end"].tolist() == pytest.approx((1 + table["integ.u"] * T).tolist(), abs=1e-9)
    assert "3 variants: 3 ok, 0 failed" in proc.stdout


def test_the_sweep_command_on_its_local_cluster_reports_a_crash_and_exits_1(system, tmp_path):
    out = tmp_path / "s.parquet"
    proc = rtcosim("sweep", system, "--param", "fault.mode=0,5", "--param", "integ.u=2", "--metric",
                   "x_end=final(integ.x)", "--workers", "2", "--out", out)
    assert proc.returncode == 1, proc.stderr
    assert "variant 1: crashed: the worker process died" in proc.stderr
    table = pd.read_parquet(out)
    assert list(table["status"]) == ["ok", "crashed"]
    assert table["x_end"][0] == pytest.approx(2 * T, abs=1e-9)
    assert "2 variants: 1 ok, 1 failed" in proc.stdout


@pytest.mark.parametrize("args, fragment", [
    (["--param", "integ.u=1:0:3", "--metric", "m=final(integ.x)"], "below its start"),
    (["--param", "integ.u=1,2", "--metric", "m=final(integ.x"], "not an expression"),
    (["--param", "integ.u=1,2", "--metric", "m=open('x')"], "unknown function"),
    (["--param", "integ.u=1,2", "--metric", "m=final(nosuch.x)"], "no signal 'nosuch.x'"),
    (["--param", "integ.nope=1,2", "--metric", "m=final(integ.x)"], "integ.nope"),
    (["--param", "integ.u=1,2", "--metric", "m=final(integ.x)", "--out", "r.txt"], ".parquet or .csv"),
    (["--param", "integ.u=1,2", "--metric", "m=final(integ.x)", "--seed", "3"], "--seed needs --lhs"),
    (["--param", "integ.u=1,2", "--metric", "m=final(integ.x)", "--workers", "-1"], "--workers -1"),
    (["--param", "integ.u=1,2", "--metric", "m=final(integ.x)", "--lhs", "4"], "with --lhs give a range"),
    (["--param", "integ.u=1,2"], "at least one --metric"),
    (["--param", "integ.u=1,2", "--metric", "m=final(integ.x)", "--metric", "m=max(integ.x)"], "given twice"),
])
def test_bad_sweep_options_are_one_line_errors(system, tmp_path, args, fragment):
    proc = rtcosim("sweep", system, *args, "--workers" if "--workers" not in args else "--no-progress",
                   *(["0"] if "--workers" not in args else []), cwd=tmp_path)
    assert proc.returncode != 0
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and fragment in lines[0], proc.stderr
    assert "internal error" not in proc.stderr
    assert not list(tmp_path.glob("r.*"))


def test_a_running_scheduler_by_address_and_one_that_is_not_there(system, dask_scheduler):
    sweep = Sweep(system, params={"integ.u": (1.0, 2.0)}, metrics={"x_end": "final(integ.x)"})
    table = sweep.run(scheduler=dask_scheduler, progress=False)
    assert table["x_end"].tolist() == pytest.approx([1.0 * T, 2.0 * T], abs=1e-9)
    with pytest.raises(ConfigError, match="cannot reach a Dask scheduler") as info:
        sweep.run(scheduler="tcp://127.0.0.1:9", progress=False)
    assert "\n" not in str(info.value)


# -- a variant that hangs: the per-variant timeout ----------------------------------------------
def test_on_dask_hung_variants_time_out_and_the_sweep_goes_on_on_restarted_workers(system, dask_scheduler):
    # modes 7: the Faulty FMU's doStep at t = 0.5 s never returns. Two hang at once, so both
    # workers of the cluster are ended: the variants after them can only run on the fresh
    # workers the nanny starts, which load the system again.
    from distributed import Client

    modes = [0, 7, 7, 0, 0, 0]
    sweep = Sweep(system, variants=[{"fault.mode": m, "integ.u": float(k), "integ.x0": 1.0} for k, m in
                                    enumerate(modes)], metrics={"x_end": "final(integ.x)"})
    with Client(dask_scheduler) as client:
        before = set(client.run(__import__("os").getpid).values())
        table = sweep.run(client=client, progress=False, variant_timeout=1.5)
    assert list(table["status"]) == ["ok", "failed", "failed", "ok", "ok", "ok"]
    for k in (1, 2):
        assert table["message"][k].startswith("timed out after 1.5 s"), table["message"][k]
        assert math.isnan(table["x_end"][k])
    for k in (0, 3, 4, 5):
        assert table["x_end"][k] == pytest.approx(1.0 + k * T, abs=1e-9)
    later = table.iloc[3:]
    assert not set(later["worker"]) & before  # run by new processes, not the ended ones
    assert (later["load_seconds"] > 0).any()  # which loaded the system anew


def test_the_sweep_command_times_out_a_hung_variant_and_exits_1(system, tmp_path):
    out = tmp_path / "s.csv"
    proc = rtcosim("sweep", system, "--param", "fault.mode=7,0", "--param", "integ.u=2", "--metric",
                   "x_end=final(integ.x)", "--workers", "1", "--variant-timeout", "1", "--no-progress", "--out", out)
    assert proc.returncode == 1, proc.stderr
    assert "variant 0: failed: timed out after 1 s" in proc.stderr
    table = pd.read_csv(out)
    assert list(table["status"]) == ["failed", "ok"]
    assert table["x_end"][1] == pytest.approx(2 * T, abs=1e-9)  # on the restarted worker


@pytest.mark.parametrize("value", ["0", "-2", "inf", "soon"])
def test_a_bad_variant_timeout_is_a_one_line_error(system, value):
    with pytest.raises(ConfigError, match="--variant-timeout") as info:
        Sweep(system, params={"integ.u": (1.0,)}, metrics={"m": "final(integ.x)"}).run(variant_timeout=value,
                                                                                       workers=1)
    assert "\n" not in str(info.value)


def test_a_variant_timeout_in_this_process_is_refused_before_any_run(system):
    proc = rtcosim("sweep", system, "--param", "integ.u=1", "--metric", "m=final(integ.x)", "--workers", "0",
                   "--variant-timeout", "5")
    assert proc.returncode != 0
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "needs Dask workers" in lines[0] and "internal error" not in proc.stderr
