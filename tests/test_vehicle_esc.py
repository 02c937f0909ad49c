"""Handling, ESC, road and cone-track tests of the example vehicle (issue 16), through rtcosim.

Every run here goes through ``tests.test_vehicle_system.run_scenario`` (the plan, the
compiled tick loop, the multi-rate stepping: the ESC FMU at rate 10 of the 1 ms base step).
Expected values come from the standards (FMVSS 126, ISO 3888-1/-2) and from closed forms
with the run's own parameters; each tolerance is derived where it is used.
"""
from __future__ import annotations

import importlib.util
import json
import math
from pathlib import Path

import numpy as np
import pytest

from tests.test_vehicle_system import SCENARIOS, run_scenario

ROOT = Path(__file__).resolve().parents[1]
W = ("fl", "fr", "rl", "rr")


def _swd():
    s = importlib.util.spec_from_file_location("rtcosim_sine_with_dwell", SCENARIOS / "sine_with_dwell.py")
    mod = importlib.util.module_from_spec(s)
    s.loader.exec_module(mod)
    return mod


SWD = _swd()


def write(tmp_path, sc: dict, name="scenario.json") -> Path:
    p = tmp_path / name
    p.write_text(json.dumps(sc))
    return p


# --------------------------------------------------------------------------- FMVSS 126


def fmvss126(t, yaw_rate, y, bos: float, cos: float) -> dict:
    """The FMVSS 126 S5.2 quantities from a recorded run, as the standard defines them:
    the peak yaw rate of the lobe after the steering changes sign (S5.2.1: 'the first peak
    value of yaw rate recorded after the steering wheel angle changes sign'), the yaw rate
    1.0 s and 1.75 s after the completion of steer as percentages of it, and the lateral
    displacement of the centre of gravity 1.07 s after the begin of steer (S5.2.3; the run
    starts heading along X, so it is the change of Y)."""
    t, yaw_rate, y = map(np.asarray, (t, yaw_rate, y))
    i = lambda time: int(np.argmin(np.abs(t - time)))  # noqa: E731
    sign_change = bos + 0.5 / SWD.FREQ  # the sine's first zero crossing (left first, then right)
    second_lobe = (t >= sign_change) & (t <= cos + 1.0)
    peak = float(yaw_rate[second_lobe].min())  # clockwise: negative
    return {"peak": peak,
            "ratio_1_00": float(yaw_rate[i(cos + 1.0)] / peak),
            "ratio_1_75": float(yaw_rate[i(cos + 1.75)] / peak),
            "lateral_displacement": float(y[i(bos + 1.07)] - y[i(bos)])}


def test_sine_with_dwell_scenarios_are_the_standards_profile():
    """The committed scenario files are what sine_with_dwell.py writes, and that profile is
    FMVSS 126 S7.9's: 0.7 Hz sine, peaks at +-A, 500 ms dwell at the second peak, A = 6.5 *
    delta_0.3g (below the 270 deg cap), completion of steer at BOS + 1/f + 0.5 s."""
    assert SWD.main(["--check"]) == 0, "run python ssp_configs/scenarios/sine_with_dwell.py"
    sc = json.loads((SCENARIOS / "sine_with_dwell_esc_on.json").read_text())
    pts = np.array(sc["inputs"]["steering_wheel_angle"], float)
    a = math.radians(SWD.AMPLITUDE_DEG)
    assert SWD.AMPLITUDE_DEG == pytest.approx(6.5 * SWD.DELTA_03G_DEG, abs=0.05) and SWD.AMPLITUDE_DEG <= 270
    assert pts[:, 1].max() == pytest.approx(a, rel=1e-3) and pts[:, 1].min() == pytest.approx(-a, abs=1e-6)
    dwell = pts[np.isclose(pts[:, 1], -a, rtol=0, atol=1e-6), 0]
    assert dwell.max() - dwell.min() == pytest.approx(0.5, abs=1e-9)
    assert dwell.min() - SWD.BOS == pytest.approx(0.75 / 0.7, abs=1e-4)
    assert pts[-1, 0] == pytest.approx(SWD.BOS + 1 / 0.7 + 0.5, abs=1e-4) and pts[-1, 1] == 0.0
    # sampled every 10 ms: linear interpolation of a sine of amplitude A at 0.7 Hz is off by
    # at most A*(2*pi*f*h)^2/8 = 2.1e-4*A between samples
    tt = pts[(pts[:, 0] > SWD.BOS) & (pts[:, 0] < dwell.min()), 0]
    np.testing.assert_allclose(pts[(pts[:, 0] > SWD.BOS) & (pts[:, 0] < dwell.min()), 1],
                               a * np.sin(2 * math.pi * 0.7 * (tt - SWD.BOS)), atol=1e-6)


def test_slowly_increasing_steer_gives_the_amplitude_of_the_scenarios(tmp_path):
    """FMVSS 126 S7.6: at 80 km/h the hand wheel turns at 13.5 deg/s; delta_0.3g is the
    hand-wheel angle at 0.3 g from a linear fit of ay over the angle (0.1-0.375 g). It must be
    the one the sine-with-dwell scenarios are scaled from (to 2 %, the fit's spread), and
    agree with the steady-state bicycle relation at the hand wheel,
    delta_sw = i_s*(L/v^2 + K)*ay + T_sw/k_torsion_bar (the ESC's reference K, the car's ISO
    4138 value to 4 %, and the torsion-bar twist under the recorded steering torque), plus
    the ramp's lag: ay follows the hand wheel with the car's yaw/lateral response time
    (below 0.25 s, examples/test_step_steer.py), so at 13.5 deg/s the angle read at 0.3 g is
    up to 13.5 * 0.25 = 3.4 deg larger; K's 4 % on both sides."""
    sc = {"description": "FMVSS 126 slowly increasing steer", "stop_time": 14.0,
          "initial": {"chassis.vx0": 22.22, "powertrain.v0": 22.22, "driver.speed_mode": 1,
                      "driver.target_speed0": 22.22},
          "inputs": {"steering_wheel_angle": [[0.0, 0.0], [1.0, 0.0], [14.0, math.radians(13.5 * 13.0)]],
                     "esc_enabled": [[0.0, False]]}}
    run = run_scenario(_vehicle_ssp(), write(tmp_path, sc), signals=["ay", "steering_wheel_angle_applied", "vx", "steering_torque"])
    ay, sw = run["ay"], run["steering_wheel_angle_applied"]
    g = run.params("chassis")["g"]
    sel = (ay >= 0.1 * g) & (ay <= 0.375 * g)
    assert sel.sum() > 1000
    slope, icpt = np.polyfit(ay[sel], sw[sel], 1)
    d03 = math.degrees(slope * 0.3 * g + icpt)
    assert d03 == pytest.approx(SWD.DELTA_03G_DEG, rel=0.02)
    p, sp, esc = run.params("chassis"), run.params("steering"), run.params("esc")
    L, v = p["lf"] + p["lr"], float(run["vx"][sel].mean())
    ratio = sp["steering_arm"] / sp["pinion_radius"]
    t_sw = np.polyval(np.polyfit(ay[sel], run["steering_torque"][sel], 1), 0.3 * g)
    bicycle = math.degrees(ratio * (L / v ** 2 + esc["understeer_gradient"]) * 0.3 * g
                           + t_sw / sp["torsion_bar_stiffness"])
    assert 0.96 * bicycle <= d03 <= 1.04 * bicycle + 13.5 * 0.25, (d03, bicycle)


def _vehicle_ssp():
    from orchestrator.fmubuild import build_tree

    build_tree(ROOT)
    return ROOT / "ssp_configs" / "vehicle.ssp"


@pytest.fixture(scope="module")
def ssp():
    return _vehicle_ssp()


SWD_SIGNALS = ["yaw_rate", "y", "esc_active", "esc.pressure_request_fl", "esc.pressure_request_fr",
               "brake.p_fl", "brake.p_fr", "vx"]


def test_sine_with_dwell_with_esc_passes_fmvss126(ssp):
    """ESC on: yaw rate at COS + 1.0 s <= 35 % and at COS + 1.75 s <= 20 % of the peak,
    lateral displacement >= 1.83 m at BOS + 1.07 s (GVWR <= 3500 kg). The ESC brakes a front
    wheel: its pressure requests arrive every 10 ms (rate 10 of the 1 ms base: the
    recorded request changes only on ticks that are multiples of 10)."""
    run = run_scenario(ssp, "sine_with_dwell_esc_on.json", signals=SWD_SIGNALS)
    m = fmvss126(run.t, run["yaw_rate"], run["y"], SWD.BOS, SWD.COS)
    print(f"\nFMVSS 126, ESC on: {m}")
    assert m["peak"] < -0.3  # a real second lobe
    assert m["ratio_1_00"] <= 0.35 and m["ratio_1_75"] <= 0.20
    assert m["lateral_displacement"] >= 1.83
    req = run["esc.pressure_request_fr"] + run["esc.pressure_request_fl"]
    assert req.max() > 10.0  # bar: it did brake
    changed = np.nonzero(np.diff(req) != 0.0)[0] + 1
    assert len(changed) > 5 and np.all(run["tick"][changed] % 10 == 0)
    assert run["brake.p_fr"].max() > 10.0 or run["brake.p_fl"].max() > 10.0  # the brake FMU built it


def test_sine_with_dwell_without_esc_fails_fmvss126(ssp):
    """ESC off (the esc_enabled input): the same manoeuvre spins the car. The passive car
    understeers in the linear range (3 deg/g) but, rear-wheel drive and coasting, its rear
    tyres saturate first at this amplitude: the yaw rate 1 s after the steer is still above
    35 % of the peak (the car is yawing away), and the ECU never asked for pressure."""
    run = run_scenario(ssp, "sine_with_dwell_esc_off.json", signals=SWD_SIGNALS)
    m = fmvss126(run.t, run["yaw_rate"], run["y"], SWD.BOS, SWD.COS)
    print(f"\nFMVSS 126, ESC off: {m}")
    assert m["ratio_1_00"] > 0.35
    assert np.all(run["esc.pressure_request_fl"] == 0.0) and np.all(run["esc.pressure_request_fr"] == 0.0)
    assert np.all(run["esc_active"] == 0.0)


# --------------------------------------------------------------------------- split friction


def test_mu_split_stop_stays_straight_with_esc_and_turns_without(ssp, tmp_path):
    """Hands off, left wheels on 0.3, right on 1.0, ABS braking from 100 km/h. With ESC the
    heading stays within 3 deg (its scenario); without it the unequal braking forces,
    about (1.0 - 0.3)*m*g/2 * track/2 ~ 2.7 kN.m of yaw moment, turn the car by more than
    10 deg within 2 s of the pedal; left to go on, the spinning car slides sideways on the
    dry side until its trailing wheels lift, and the chassis stops the run with a clear
    error (its roll model is small-angle) rather than diverging."""
    from orchestrator.errors import FmuCallError

    on = run_scenario(ssp, "braking_mu_split_esc.json",
                      signals=["psi", "y", "vx", "esc_active"])
    failed = [(e.signal, value) for e, value, ok in on.checks if not ok]
    assert failed == []
    sc = json.loads((SCENARIOS / "braking_mu_split_esc.json").read_text())
    sc["inputs"]["esc_enabled"] = [[0.0, False]]
    sc["stop_time"] = 2.5
    sc["expect"] = []
    off = run_scenario(ssp, write(tmp_path, sc), signals=["psi", "y", "vx", "esc_active"])
    sc["stop_time"] = 10.0
    with pytest.raises(FmuCallError, match="beyond the small-angle model"):
        run_scenario(ssp, write(tmp_path, sc, "spin.json"), signals=["psi"])
    assert np.abs(off["psi"]).max() > math.radians(10.0)
    assert np.abs(on["psi"]).max() < math.radians(3.0)
    assert np.all(off["esc_active"] == 0.0)


def test_friction_is_per_wheel(ssp, tmp_path):
    """road_friction_<wheel> scales that wheel's tyre friction only: braking without ABS
    locks every wheel, and then each tyre's longitudinal force is its sliding force
    Fx0(Fz, kappa = -1, mu_wheel): the force ratio of a left wheel (0.3) to the right one
    (1.0) is that of their sliding forces at their own loads."""
    from tests.test_vehicle_system import mu_slide_x

    sc = json.loads((SCENARIOS / "braking_mu_split_abs.json").read_text())
    sc["inputs"]["abs_enabled"] = [[0.0, False]]
    sc["initial"] = {"chassis.vx0": 27.78, "powertrain.v0": 27.78}
    sc["stop_time"] = 1.5
    sc["expect"] = []
    run = run_scenario(ssp, write(tmp_path, sc),
                       signals=[f"chassis.{q}_{w}" for q in ("Fx", "Fz", "kappa") for w in W])
    late = run.t >= 1.2
    p = run.params("chassis")
    for left, right in (("fl", "fr"), ("rl", "rr")):
        assert np.all(run[f"chassis.kappa_{left}"][late] < -0.9)  # locked
        fz_l, fz_r = run[f"chassis.Fz_{left}"][late], run[f"chassis.Fz_{right}"][late]
        # (on 0.3 the Magic Formula's curve is also steeper, B = K/(C*D): mu_slide_x(fz, 0.3))
        expect = np.array([mu_slide_x(p, a, 0.3) * a for a in fz_l]) / np.array(
            [mu_slide_x(p, b, 1.0) * b for b in fz_r])
        got = run[f"chassis.Fx_{left}"][late] / run[f"chassis.Fx_{right}"][late]
        np.testing.assert_allclose(got, expect, rtol=0.02)  # transient slip and kappa != -1 exactly


# --------------------------------------------------------------------------- traction control


def test_traction_control_limits_the_drive_slip_on_low_friction(ssp, tmp_path):
    """Full throttle from 5 m/s in D on a road of 0.3: without traction control the rear
    (driven) wheels spin up (drive slip far above the tyre's peak, ~0.1); with it the ESC's
    torque reduction holds the slip near its threshold tcs_slip (0.08) and the car
    accelerates at least as hard (the tyres stay near their peak)."""
    def run(esc: bool):
        sc = {"description": "launch on 0.3", "stop_time": 3.0,
              "initial": {"chassis.vx0": 5.0, "powertrain.v0": 5.0},
              "inputs": {"throttle": [[0.0, 0.0], [0.5, 0.0], [0.6, 1.0]], "road_friction": [[0.0, 0.3]],
                         "esc_enabled": [[0.0, esc]]}}
        return run_scenario(ssp, write(tmp_path, sc, f"launch_{esc}.json"),
                            signals=["vx", "tcs_active", "chassis.kappa_rl", "chassis.kappa_rr",
                                     "esc.torque_reduction"])
    off, on = run(False), run(True)
    late = off.t >= 1.5
    slip_off = np.maximum(off["chassis.kappa_rl"], off["chassis.kappa_rr"])[late].mean()
    slip_on = np.maximum(on["chassis.kappa_rl"], on["chassis.kappa_rr"])[late].mean()
    print(f"\ndrive slip on 0.3: TCS off {slip_off:.3f}, on {slip_on:.3f}; "
          f"v(3 s) {off['vx'][-1]:.2f} / {on['vx'][-1]:.2f} m/s")
    assert slip_off > 0.3
    assert slip_on < 0.2
    assert on["tcs_active"].max() == 1.0 and on["esc.torque_reduction"].max() > 0.1
    assert on["vx"][-1] >= off["vx"][-1] - 0.05


# --------------------------------------------------------------------------- road profile


def test_road_profile_lifts_and_tilts_the_car_by_the_statics(ssp):
    """The road_profile scenario: onto a plateau 0.06 m high under the left wheels and
    0.02 m under the right ones. Static equilibrium there: every wheel load back at its
    flat-road value (the plateau is level along X), the body lifted by the mean height, and
    rolled by the cross slope theta = 0.04/track times the tilt-table factor
    K/(K - m_s*g*(h_cg - h_rc)) of the small-angle roll model, K the roll stiffness of the
    springs and bars in series with the tyres (computed from the run's parameters)."""
    from tests.test_vehicle_system import static_loads

    run = run_scenario(ssp, "road_profile.json",
                       signals=["roll", "chassis.z", "vx"] + [f"chassis.{q}_{w}" for q in ("Fz", "road_z") for w in W])
    assert [(e.signal, ok) for e, _, ok in run.checks if not ok] == []
    p = run.params("chassis")
    late = run.t >= 7.5
    assert run["chassis.road_z_fl"][late].min() == pytest.approx(0.06) and run["chassis.road_z_rr"][late].max() == \
        pytest.approx(0.02)
    cz = p["VERTICAL_STIFFNESS"]
    kf = (p["k_spring_f"] + 2 * p["k_arb_f"]) * cz / (cz + p["k_spring_f"] + 2 * p["k_arb_f"])
    kr = (p["k_spring_r"] + 2 * p["k_arb_r"]) * cz / (cz + p["k_spring_r"] + 2 * p["k_arb_r"])
    k_roll = p["track_f"] ** 2 / 2 * kf + p["track_r"] ** 2 / 2 * kr
    L = p["lf"] + p["lr"]
    h_rc = p["h_rc_f"] + (p["h_rc_r"] - p["h_rc_f"]) * p["lf"] / L
    gravity = p["m_sprung"] * p["g"] * (p["h_cg"] - h_rc)
    theta = 0.04 / (0.5 * (p["track_f"] + p["track_r"]))
    roll = theta * k_roll / (k_roll - gravity)
    # tolerance: front and rear cross slopes differ by the tracks' 0.7 %, and the body's
    # residual motion after 3.5 s of damped settling (< 1 %)
    assert run["roll"][late].mean() == pytest.approx(roll, rel=0.02)
    z0 = run["chassis.z"][run.i(2.5)]
    assert run["chassis.z"][late].mean() - z0 == pytest.approx(0.04, abs=0.002)
    for w, fz in zip(W, static_loads(p)):
        # the drive force's squat and the roll's link forces move ~1 % of the load
        assert run[f"chassis.Fz_{w}"][late].mean() == pytest.approx(fz, rel=0.03), w


# --------------------------------------------------------------------------- ISO 3888 gates


def iso3888_gates(layout: int, width: float, x0: float, y_right: float) -> list[tuple[float, float, float, float]]:
    """(x_start, x_end, y_right, y_left) of the gated sections 1, 3, 5, from the standards'
    tables (ISO 3888-1: 15/30/25/25/15 m, widths 1.1w+0.25, 1.2w+0.25, 1.3w+0.25, offset 3.5
    m; ISO 3888-2: 12/13.5/11/12.5/12 m, widths 1.1w+0.25, w+1, max(1.3w+0.25, 3), offset 1 m)."""
    if layout == 1:
        lens, w1, w3, w5 = (15, 30, 25, 25, 15), 1.1 * width + 0.25, 1.2 * width + 0.25, 1.3 * width + 0.25
        r3 = y_right + 3.5
    else:
        lens, w1, w3, w5 = (12, 13.5, 11, 12.5, 12), 1.1 * width + 0.25, width + 1.0, max(1.3 * width + 0.25, 3.0)
        r3 = y_right + w1 + 1.0
    xs = np.concatenate([[x0], x0 + np.cumsum(lens)])
    return [(xs[0], xs[1], y_right, y_right + w1), (xs[2], xs[3], r3, r3 + w3), (xs[4], xs[5], y_right, y_right + w5)]


@pytest.mark.parametrize("name,layout", [("double_lane_change", 1), ("obstacle_avoidance", 2)])
def test_car_passes_inside_the_iso3888_gates(ssp, name, layout):
    """The gates of the track FMU are the standard's for the car's width (the chassis'
    body_width), and the car's body stays inside them: recomputed here from the recorded
    corners (sampled every 1 ms: a point of the outline between samples moves by < 25 mm *
    sin(heading), so the corners inside a section are checked with the outline's edge points
    at the section ends interpolated), independent of the FMU's own clipping."""
    run = run_scenario(ssp, f"{name}.json",
                       signals=[f"chassis.corner_{q}_{w}" for w in W for q in ("x", "y")]
                       + [f"track.gate{k}_{s}" for k in (1, 3, 5) for s in ("left", "right", "x_start", "x_end")]
                       + ["gate1_clearance", "gate3_clearance", "gate5_clearance"])
    assert [(e.signal, value) for e, value, ok in run.checks if not ok] == []
    p, tr = run.params("chassis"), run.params("track")
    assert tr["vehicle_width"] == p["body_width"] and tr["layout"] == layout
    gates = iso3888_gates(layout, p["body_width"], tr["x_start"], tr["y_right"])
    for k, (xa, xb, yr, yl) in zip((1, 3, 5), gates):
        assert run[f"track.gate{k}_x_start"][0] == pytest.approx(xa) and run[f"track.gate{k}_x_end"][0] == \
            pytest.approx(xb)
        assert run[f"track.gate{k}_right"][0] == pytest.approx(yr) and run[f"track.gate{k}_left"][0] == \
            pytest.approx(yl)
        clearance = np.inf
        edges = (("fl", "fr"), ("fr", "rr"), ("rr", "rl"), ("rl", "fl"))
        for a, b in edges:
            xa_, ya_ = run[f"chassis.corner_x_{a}"], run[f"chassis.corner_y_{a}"]
            xb_, yb_ = run[f"chassis.corner_x_{b}"], run[f"chassis.corner_y_{b}"]
            for s in np.linspace(0.0, 1.0, 41):  # points along the edge
                x, y = xa_ + s * (xb_ - xa_), ya_ + s * (yb_ - ya_)
                inside = (x >= xa) & (x <= xb)
                if inside.any():
                    clearance = min(clearance, float(np.min(np.minimum(y[inside] - yr, yl - y[inside]))))
        # the FMU clips exactly at the section ends; points every 1/40 of an edge miss at most
        # (edge length / 40) * sin(heading) ~ 5 mm of the clipped end
        assert clearance == pytest.approx(run[f"gate{k}_clearance"][-1], abs=0.006), k
        assert clearance > 0.0, (name, k, clearance)
