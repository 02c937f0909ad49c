"""Heavy FMUs over workers: the MassSpring test FMU (a configurable, deterministic cost per
step) against the RK4 theory and the analytic solution, and bit-identical results for every
worker layout, also with a slow rate-k slave that spans its period on a worker of its own.

Real FMUs compiled from tests/fmus/MassSpring, real worker processes and shared memory.
"""
from __future__ import annotations

import cmath
import math

import numpy as np
import pytest

from orchestrator.plan import build_plan
from orchestrator.run import RunOptions, run_plan
from orchestrator.ssp.model import Component, Connection, ParameterValue, SystemStructure, Transformation
from tests.test_cli import run_name

M, C, K, X0, V0 = 1.0, 0.4, 100.0, 1.0, 0.0  # the FMU's defaults


def _system(components, connections=(), *, h, stop):
    return SystemStructure(name="par", file="par.ssd", ssp_version="1.0", components=tuple(components),
                           connections=tuple(connections), base_step=h, start_time=0.0, stop_time=stop)


def _spring(fmus, name, substeps, *, rate=None, worker=None, **params):
    pv = (ParameterValue("substeps", "Integer", substeps),
          *(ParameterValue(k, "Real", float(v)) for k, v in params.items()))
    return Component(name, str(fmus["MassSpring"]), parameters=pv, rate=rate, worker=worker)


def _analytic_x(t):
    """x(t) of m x'' + c x' + k x = 0 from x0, v0 (underdamped)."""
    w0 = math.sqrt(K / M)
    zeta = C / (2 * math.sqrt(K * M))
    wd = w0 * math.sqrt(1 - zeta ** 2)
    return math.exp(-zeta * w0 * t) * (X0 * math.cos(wd * t) + (V0 + zeta * w0 * X0) / wd * math.sin(wd * t))


def _rk4_theory(hs, steps):
    """x after ``steps`` RK4 steps of size hs, exactly as the method defines it (the amplification
    matrix R(hs A) = I + Z + Z^2/2 + Z^3/6 + Z^4/24 applied ``steps`` times), and a rigorous
    bound on its distance to the analytic solution: in the eigenbasis of A each mode's error
    per step is |e^z - R(z)| <= |z|^5/120 e^|z| (the Taylor remainder), and both |e^z| and
    |R(z)| are at most 1 here (a damped mode inside RK4's stability region), so after N steps
    it is at most N |z|^5/120 e^|z| times the mode's weight."""
    a = np.array([[0.0, 1.0], [-K / M, -C / M]])
    z = hs * a
    r = np.eye(2) + z + z @ z / 2 + z @ z @ z / 6 + z @ z @ z @ z / 24
    x_rk4 = (np.linalg.matrix_power(r, steps) @ np.array([X0, V0]))[0]
    lam, vecs = np.linalg.eig(a)
    weights = np.linalg.solve(vecs, np.array([X0, V0], dtype=complex))
    bound = 0.0
    for i, l in enumerate(lam):
        zi = hs * l
        assert abs(cmath.exp(zi)) <= 1 and abs(1 + zi + zi ** 2 / 2 + zi ** 3 / 6 + zi ** 4 / 24) <= 1
        bound += abs(vecs[0, i] * weights[i]) * steps * abs(zi) ** 5 / 120 * math.exp(abs(zi))
    return x_rk4, bound


@pytest.mark.parametrize("substeps", [1, 2, 8])
def test_massspring_is_rk4_and_converges_to_the_analytic_solution(test_fmus, substeps):
    h, stop = 0.01, 1.0  # omega h = 0.1: RK4's error is large enough to see its order
    plan = build_plan(_system([_spring(test_fmus, "s", substeps)], h=h, stop=stop))
    res = run_plan(plan, RunOptions(workers=0, rtdb=False))
    x = res.final["s.x"]
    steps = round(stop / h) * substeps
    x_rk4, bound = _rk4_theory(h / substeps, steps)
    assert x == pytest.approx(x_rk4, abs=1e-13)  # the method itself, to round-off
    err = abs(x - _analytic_x(stop))
    assert err <= bound
    assert err > bound / 1000  # the bound is the error's size, not a loose guess


def test_massspring_error_falls_with_the_fourth_power_of_the_substep(test_fmus):
    errs = []
    for n in (1, 2, 4):
        plan = build_plan(_system([_spring(test_fmus, "s", n)], h=0.01, stop=1.0))
        errs.append(abs(run_plan(plan, RunOptions(workers=0, rtdb=False)).final["s.x"] - _analytic_x(1.0)))
    for coarse, fine in zip(errs, errs[1:]):
        assert 12 < coarse / fine < 20  # 2^4 = 16


def test_massspring_refuses_zero_substeps_in_one_line(test_fmus):
    from orchestrator.errors import RtcosimError

    plan = build_plan(_system([_spring(test_fmus, "s", 0)], h=0.01, stop=0.1))
    with pytest.raises(RtcosimError, match="substeps must be at least 1"):
        run_plan(plan, RunOptions(workers=0, rtdb=False))


def _coupled(fmus, workers=None, *, slow_rate=10):
    """A ring of four heavy springs, each driven by the force its neighbour passes on (scaled
    by 0.3 and well damped, so the ring is stable: its loop gain is below 0.1): a -> slow ->
    b -> c -> a. a, b and c step every tick, slow at k=slow_rate with a step of 150,000 RK4
    sub-steps (about 3 ms, three base steps: on a worker of its own it spans its period). Every layout exchanges values across workers at every tick, and the slow slave's
    step spans its period."""
    w = workers or {}
    damped = {"c": 10.0}
    comps = [_spring(fmus, "a", 200, worker=w.get("a"), **damped),
             _spring(fmus, "b", 200, worker=w.get("b"), x0=-0.5, **damped),
             _spring(fmus, "c", 200, worker=w.get("c"), x0=0.25, **damped),
             _spring(fmus, "slow", 150_000, rate=slow_rate, worker=w.get("slow"), x0=0.0, v0=1.0, **damped)]
    scaled = Transformation("linear", factor=0.3)
    cons = [Connection("a", "f", "slow", "u", scaled), Connection("slow", "f", "b", "u", scaled),
            Connection("b", "f", "c", "u", scaled), Connection("c", "f", "a", "u", scaled)]
    return _system(comps, cons, h=0.001, stop=0.2)


def test_heavy_springs_give_bit_identical_results_in_every_layout(test_fmus, tmp_path):
    layouts = [("inproc", 0, None), ("w1", 1, None), ("w2", 2, None),
               ("slow_alone", 2, {"a": 1, "b": 1, "c": 1, "slow": 2}),
               ("split", 2, {"a": 1, "b": 2, "c": 1, "slow": 2})]
    outputs = {}
    for label, n, ann in layouts:
        out = tmp_path / f"{label}.csv"
        plan = build_plan(_coupled(test_fmus, ann))
        res = run_plan(plan, RunOptions(workers=n, out_csv=str(out), name=run_name("par"), balance="rate"))
        assert res.ticks == 200, label
        outputs[label] = out.read_bytes()
    ref = outputs["inproc"]
    assert len(ref.splitlines()) == 202  # header + ticks 0..200
    for label, data in outputs.items():
        assert data == ref, label
    # the slow slave's output holds over its period and changes only at multiples of 10 ticks
    rows = [line.split(b",") for line in ref.splitlines()]
    col = rows[0].index(b"slow.x")
    xs = [float(r[col]) for r in rows[1:]]
    assert all(xs[i] == xs[i - 1] for i in range(1, len(xs)) if i % 10)
    assert all(xs[i] != xs[i - 1] for i in range(10, len(xs), 10))


def test_a_spanning_slow_component_gets_a_worker_of_its_own_off_the_coordinator(test_fmus):
    from orchestrator.engine.workers import assign_workers

    plan = build_plan(_system([_spring(test_fmus, f"s{i}", 1) for i in range(2)]
                              + [_spring(test_fmus, "slow", 1, rate=10)]
                              + [_spring(test_fmus, f"s{i}", 1) for i in range(2, 4)], h=0.001, stop=0.1))
    costs = {"s0": 50e3, "s1": 50e3, "slow": 3e6, "s2": 50e3, "s3": 50e3}  # ns; slow: 3 base steps
    # by load per tick alone slow (300 us/tick) would share the coordinator with one spring;
    # its 3 ms step can only span its 10 ms period on worker 1, alone there
    assert assign_workers(plan, 2, costs) == [0, 0, 1, 0, 0]
    assert assign_workers(plan, 3, costs) == [0, 2, 1, 0, 2]
    # a slow component whose step fits in one base step is balanced like any other, by load
    # per tick, largest first: slow (90 us/tick) -> 0, s0 -> 1, s1 -> 1 (100), s2 -> 0 (140), s3 -> 1
    assert assign_workers(plan, 2, {**costs, "slow": 0.9e6}) == [1, 1, 0, 0, 1]
    assert assign_workers(plan, 1, costs) == [0] * 5
