"""Design optimisation over a manoeuvre, as in target cascading (SQP on a vehicle simulation):
the smallest brake-pedal lever ratio that still stops the car from 100 km/h within a
target distance at a moderate pedal force.

    minimise    x = brake.pedal_ratio                 (a shorter lever: less pedal travel, a lighter pedal box)
    subject to  d(x) <= D_TARGET                      (stopping distance of the manoeuvre below)
                2.5 <= x <= 4.5

The manoeuvre: 100 km/h, gearbox in N, ABS off, dry road; a driver pushes the pedal with
100 N from t = 0.5 s (ramped over 0.15 s); d = distance travelled from 0.5 s to 8 s (the
car has stopped by then). In this range the wheels do not lock, so d falls smoothly as the
ratio rises and the optimum lies on the constraint: d(x*) = D_TARGET.

Each evaluation of d is one run of the vehicle (io_clients.sweep.Runner: the system is
loaded once and every run re-instantiates its FMUs). scipy.optimize's SLSQP takes finite
differences with a step of 1e-3 (the distance is exact only to the tick, 1 ms, so the
default step of 1.5e-8 would differentiate rounding). The reference: d on a fine grid
(0.05 apart, run as a sweep on the local Dask cluster), its crossing of D_TARGET found by
linear interpolation between the two grid points around it (d is convex here: its
curvature, about 13 m per unit of ratio squared, makes that interpolation's error in x
below 2e-4, far inside the 0.01 the test allows). SLSQP converged in 20 runs when this
was written.
"""
from __future__ import annotations

import json

import numpy as np
import pytest

from io_clients.sweep import Runner, RunSpec, Sweep, linspace

D_TARGET = 60.0  # m
V0 = 27.78  # m/s, 100 km/h
PEDAL_FORCE = 100.0  # N
METRICS = {"d": "at(distance, 8) - at(distance, 0.5)", "v_end": "final(vx)", "decel": "-min(ax)"}


@pytest.fixture
def manoeuvre(tmp_path):
    path = tmp_path / "partial_braking_100kmh.json"
    path.write_text(json.dumps({
        "description": "100 km/h, 100 N on the brake pedal from 0.5 s, N, ABS off, dry road",
        "stop_time": 8.0,
        "initial": {"chassis.vx0": V0, "powertrain.v0": V0},
        "inputs": {"gear_selector": [[0.0, 2]], "throttle": [[0.0, 0.0]],
                   "brake_pedal_force": [[0.0, 0.0], [0.5, 0.0], [0.65, PEDAL_FORCE]],
                   "steering_wheel_angle": [[0.0, 0.0]], "abs_enabled": [[0.0, False]],
                   "road_friction": [[0.0, 1.0]]}}))
    return str(path)


def test_slsqp_finds_the_smallest_pedal_ratio_that_meets_the_stopping_target(manoeuvre, dask_scheduler):
    from scipy.optimize import minimize

    spec = RunSpec.make("ssp_configs/vehicle.ssp", metrics=METRICS, scenario=manoeuvre)
    runs = []
    with Runner(spec) as runner:
        def distance(x) -> float:
            m = runner.evaluate({"brake.pedal_ratio": float(x[0])})
            runs.append((float(x[0]), m))
            return m["d"]

        result = minimize(lambda x: x[0], x0=[4.2], method="SLSQP", bounds=[(2.5, 4.5)],
                          constraints=[{"type": "ineq", "fun": lambda x: D_TARGET - distance(x)}],
                          options={"eps": 1e-3, "ftol": 1e-6, "maxiter": 50})
    assert result.success, result.message
    x_opt = float(result.x[0])
    assert len(runs) < 60  # each evaluation a run: a few tens, not a grid's worth

    # the reference: a fine grid as a sweep on the local Dask cluster (one worker per core)
    xs = linspace(3.0, 3.6, 13)
    table = Sweep("ssp_configs/vehicle.ssp", params={"brake.pedal_ratio": xs}, metrics=METRICS,
                  scenario=manoeuvre).run(scheduler=dask_scheduler, progress=False)
    assert (table["status"] == "ok").all(), table["message"].tolist()
    d = table["d"].to_numpy()
    assert np.all(np.diff(d) < 0)  # more lever, shorter stop: the constraint is active at the optimum
    assert (table["v_end"].abs() < 0.01).all()  # stopped before 8 s in every variant
    k = int(np.nonzero(d <= D_TARGET)[0][0])
    x_ref = xs[k - 1] + (D_TARGET - d[k - 1]) * (xs[k] - xs[k - 1]) / (d[k] - d[k - 1])

    assert x_opt == pytest.approx(x_ref, abs=0.01)
    d_opt = next(m["d"] for x, m in reversed(runs) if x == pytest.approx(x_opt, abs=1e-9))
    assert d_opt == pytest.approx(D_TARGET, abs=0.1)  # on the constraint, not inside it
    # plausibility by hand: a stop of 60 m from 100 km/h, after ~0.1 s of pedal ramp-up, needs a
    # mean deceleration of about v0^2 / (2 * (60 - 0.1 * v0)) = 6.8 m/s^2: the peak is a bit above
    peak = next(m["decel"] for x, m in reversed(runs) if x == pytest.approx(x_opt, abs=1e-9))
    assert V0 ** 2 / (2 * (D_TARGET - 0.1 * V0)) < peak < 9.81
