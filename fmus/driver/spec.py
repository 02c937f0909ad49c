"""Interface of the driver FMU: open-loop pass-through of the scenario's input profiles and
a closed-loop driver (pure-pursuit preview steering on a path, PI speed control)."""
from __future__ import annotations

import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "common"))
from fmigen import IN, OUT, P, PI  # noqa: E402

STEP = 0.001


def variables():
    return [
        IN("throttle_in", 0.0, None, "open-loop throttle 0..1 (system input)", min=0.0, max=1.0),
        IN("brake_in", 0.0, "N", "open-loop brake pedal force (system input)", min=0.0),
        IN("steering_in", 0.0, "rad", "open-loop steering-wheel angle (system input)"),
        IN("x", 0.0, "m", "vehicle X (from the chassis)"),
        IN("y", 0.0, "m", "vehicle Y (from the chassis)"),
        IN("psi", 0.0, "rad", "vehicle heading (from the chassis)"),
        IN("vx", 0.0, "m/s", "vehicle speed (from the chassis)"),
        OUT("throttle", None, "throttle to the powertrain 0..1"),
        OUT("brake_pedal_force", "N", "brake pedal force to the brake system"),
        OUT("steering_wheel_angle", "rad", "steering-wheel angle to the steering"),
        OUT("path_error", "m", "lateral distance from the path (positive: left of it)"),
        OUT("target_speed", "m/s", "speed the speed controller aims at"),
        OUT("path_x", "m", "X of the preview (goal) point"),
        OUT("path_y", "m", "Y of the preview (goal) point"),
        PI("steer_mode", 0, "0: open loop (steering_in), 1: follow the path", min=0, max=1),
        PI("speed_mode", 0, "0: open loop (throttle_in, brake_in), 1: control the speed to target_speed0 + target_accel*t", min=0, max=1),
        PI("path", 0, "0: straight line y = path_offset, 1: circle of path_radius to the left from the origin, 2: ISO 3888-1 double lane change", min=0, max=2),
        P("path_offset", 0.0, "m", "lateral offset of the straight-line path"),
        P("path_radius", 40.0, "m", "radius of the circular path (centre at (0, R))", min=0.0),
        P("dlc_start", 20.0, "m", "X of the double lane change entry (start of section 1)"),
        P("dlc_offset", 3.5, "m", "lateral offset of the side lane's centre line (the scenarios set it from the gate geometry)"),
        P("dlc_exit_offset", 0.0, "m", "lateral offset of the exit lane's centre line (section 5 onwards)"),
        P("dlc_len_1", 15.0, "m", "lane-change path: length of section 1, the entry lane (ISO 3888-1: 15 m; ISO 3888-2: 12 m)", min=0.0),
        P("dlc_len_2", 30.0, "m", "lane-change path: length of section 2, the change-over (ISO 3888-1: 30 m; -2: 13.5 m)", min=0.0),
        P("dlc_len_3", 25.0, "m", "lane-change path: length of section 3, the side lane (ISO 3888-1: 25 m; -2: 11 m)", min=0.0),
        P("dlc_len_4", 25.0, "m", "lane-change path: length of section 4, the change-back (ISO 3888-1: 25 m; -2: 12.5 m)", min=0.0),
        P("preview_time", 0.6, "s", "preview distance = max(preview_min, preview_time * vx)", min=0.0),
        P("preview_min", 4.0, "m", "shortest preview distance", min=0.0),
        P("wheelbase", 2.76, "m", "wheelbase the driver steers with", min=0.0),
        P("steering_ratio", 15.1, None, "steering-wheel angle per road-wheel angle", min=0.0),
        P("understeer_comp", 0.0054, "rad.s2/m", "the driver's feed-forward of the car's understeer gradient: the pursuit angle is scaled by 1 + understeer_comp*vx^2/wheelbase (0: pure geometry)", min=0.0),
        P("steer_max", 8.0, "rad", "largest steering-wheel angle", min=0.0),
        P("steer_rate_max", 15.0, "rad/s", "fastest steering-wheel rate (about 860 deg/s)", min=0.0),
        P("driver_lag", 0.08, "s", "neuromuscular lag of the steering (first order)", min=0.0),
        P("target_speed0", 22.22, "m/s", "speed set point at t = 0 (80 km/h)", min=0.0),
        P("target_accel", 0.0, "m/s2", "rate of change of the speed set point"),
        P("speed_kp", 0.25, None, "speed controller gain [throttle per m/s]", min=0.0),
        P("speed_ki", 0.08, None, "speed controller integral gain [throttle per m]", min=0.0),
        P("brake_gain", 400.0, "N.s/m", "brake pedal force per m/s of overspeed", min=0.0),
        P("brake_max", 600.0, "N", "largest brake pedal force of the speed controller", min=0.0),
    ]


DESCRIPTION = ("Scenario driver: passes open-loop input profiles through, or follows a path (straight "
               "line, circle, ISO 3888-1 double lane change) with a pure-pursuit preview controller and "
               "holds a speed with a PI throttle/brake controller")

if __name__ == "__main__":
    from fmigen import write_interface
    write_interface(HERE, "driver", DESCRIPTION, variables(), STEP)
