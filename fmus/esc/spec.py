"""Interface of the ESC FMU: an electronic stability control ECU (yaw-rate control by
differential braking, traction control by engine torque reduction), stepping at 10 ms."""
from __future__ import annotations

import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "common"))
from fmigen import IN, INB, OUT, OUTB, P  # noqa: E402

STEP = 0.01
WHEELS = ("fl", "fr", "rl", "rr")


def variables():
    v = [
        INB("esc_enabled", False, "ESC (stability and traction control) switched on (off by default: the passive car; the ESC scenarios switch it on)"),
        IN("yaw_rate", 0.0, "rad/s", "yaw-rate sensor (from the chassis)"),
        IN("ay", 0.0, "m/s2", "lateral acceleration sensor (from the chassis)"),
        IN("vx", 0.0, "m/s", "vehicle speed (from the chassis; the ECU's reference speed)"),
        IN("delta_mean", 0.0, "rad", "road-wheel steer angle (steering-angle sensor over the steering ratio, from the steering)"),
        IN("p_master", 0.0, "bar", "master-cylinder pressure sensor (from the brake)"),
    ]
    for w in WHEELS:
        v.append(IN(f"omega_{w}", 0.0, "rad/s", f"wheel-speed sensor {w} (from the chassis)"))
    for w in WHEELS:
        v.append(OUT(f"pressure_request_{w}", "bar", f"brake pressure the ECU's pump builds at wheel {w} (to the brake)"))
    for w in WHEELS:
        v.append(OUT(f"pressure_cap_{w}", "bar", f"largest pressure wheel {w} may get while the driver brakes (yaw-moment limitation on split friction; p_cap_open when free)"))
    v += [
        OUT("torque_reduction", None, "fraction of the driver's throttle the ECU takes away (traction control; to the powertrain)"),
        OUT("yaw_rate_ref", "rad/s", "yaw-rate reference: bicycle model on the steer angle, limited to mu_ref*g/vx"),
        OUT("yaw_rate_error", "rad/s", "yaw rate minus its reference"),
        OUTB("esc_active", "the yaw controller brakes a wheel"),
        OUTB("tcs_active", "traction control reduces the engine torque"),
        P("wheelbase", 2.76, "m", "wheelbase of the reference model", min=0.0),
        P("understeer_gradient", 0.0054, "rad.s2/m", "understeer gradient of the reference model (the car's, ISO 4138)", min=0.0),
        P("ref_lag", 0.15, "s", "first-order lag of the yaw-rate reference (the car's yaw response time: no intervention for the car's own transient lag)", min=0.0),
        P("understeer_deadband_factor", 2.0, None, "the deadband is this much wider for understeer (inner-rear) interventions", min=1.0),
        P("mu_ref", 1.0, None, "friction the yaw-rate reference is limited to (r_ref <= mu_ref*g/vx)", min=0.0),
        P("g", 9.81, "m/s2", "gravitational acceleration", min=0.0),
        P("yaw_deadband", 0.05, "rad/s", "yaw-rate error the controller tolerates before it brakes", min=0.0),
        P("yaw_deadband_ratio", 0.1, None, "plus this fraction of the reference's magnitude", min=0.0),
        P("kp_yaw", 600.0, "bar.s/rad", "brake pressure per rad/s of yaw-rate error beyond the deadband", min=0.0),
        P("kd_yaw", 15.0, "bar.s2/rad", "brake pressure per rad/s^2 of the yaw-rate error's rate", min=0.0),
        P("p_max", 120.0, "bar", "largest pressure the pump builds at a wheel", min=0.0),
        P("p_brake_min", 5.0, "bar", "master pressure above which the driver counts as braking (the ECU then limits pressure instead of building it)", min=0.0),
        P("brake_deadband_factor", 2.0, None, "while braking, the yaw-moment limitation starts when the yaw-rate error exceeds this many deadbands", min=0.0),
        P("k_cap", 25.0, "s/rad", "yaw-moment limitation while braking: fraction of the master pressure taken off one side per rad/s of yaw-rate error", min=0.0),
        P("ki_cap", 120.0, "1/rad", "the same per rad of integrated yaw-rate error (heading error)", min=0.0),
        P("p_cap_open", 1000.0, "bar", "pressure cap that limits nothing", min=0.0),
        P("v_min", 1.5, "m/s", "speed below which the ECU does nothing", min=0.0),
        P("wheel_radius", 0.305, "m", "rolling radius the ECU converts wheel speeds with", min=0.0),
        P("tcs_slip", 0.08, None, "drive slip of a rear wheel above which traction control cuts the torque", min=0.0),
        P("kp_tcs", 5.0, None, "torque reduction per unit of drive slip beyond tcs_slip", min=0.0),
        P("ki_tcs", 20.0, "1/s", "integral gain of the torque reduction", min=0.0),
    ]
    return v


DESCRIPTION = ("ESC ECU at 10 ms: yaw-rate reference from the bicycle model limited by mu*g/v, differential brake "
               "pressure requests (outer front on oversteer, inner rear on understeer), traction control through "
               "the engine torque request")

if __name__ == "__main__":
    from fmigen import write_interface
    write_interface(HERE, "esc", DESCRIPTION, variables(), STEP)
