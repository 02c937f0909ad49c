"""Interface of the chassis FMU (14-DOF vehicle with Magic Formula 5.2 tyres).

The tyre coefficients are parameters named after the keys of the .tir file; their
start values are read from ssp_configs/vehicle/tyre_205_55R16.tir.
"""
from __future__ import annotations

import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "common"))
from fmigen import IN, OUT, P, PB, PI, read_tir  # noqa: E402

TIR = HERE.parents[1] / "ssp_configs" / "vehicle" / "tyre_205_55R16.tir"
WHEELS = ("fl", "fr", "rl", "rr")
STEP = 0.001
ROAD_POINTS = 24  # breakpoints of the road height profile

# .tir keys that are not numeric model parameters
TIR_SKIP = {"FILE_TYPE", "FILE_VERSION", "FILE_FORMAT", "LENGTH", "FORCE", "ANGLE", "MASS", "TIME", "TYRESIDE"}
TIR_UNITS = {
    "LONGVL": "m/s", "VXLOW": "m/s", "UNLOADED_RADIUS": "m", "WIDTH": "m", "RIM_RADIUS": "m",
    "RIM_WIDTH": "m", "FNOMIN": "N", "VERTICAL_STIFFNESS": "N/m", "VERTICAL_DAMPING": "N.s/m",
    "ALPMIN": "rad", "ALPMAX": "rad", "CAMMIN": "rad", "CAMMAX": "rad", "FZMIN": "N", "FZMAX": "N",
}


def tyre_parameters():
    out = []
    for key, (value, section, comment) in read_tir(TIR, with_comments=True).items():
        if key in TIR_SKIP:
            continue
        desc = f"tyre [{section}] {comment}".strip()
        if key == "FITTYP":
            out.append(PI(key, int(value), desc + " (only 6 = MF 5.2 is implemented)"))
        else:
            out.append(P(key, value, TIR_UNITS.get(key), desc))
    return out


def variables():
    v = []
    # ---- inputs
    for w in WHEELS:
        v.append(IN(f"drive_torque_{w}", 0.0, "N.m", f"drive torque on wheel {w} (positive drives forward)"))
    for w in WHEELS:
        v.append(IN(f"brake_torque_{w}", 0.0, "N.m", f"brake torque magnitude on wheel {w} (>= 0, acts against rotation)", min=0.0))
    v.append(IN("delta_fl", 0.0, "rad", "road-wheel steer angle front left (positive: to the left)"))
    v.append(IN("delta_fr", 0.0, "rad", "road-wheel steer angle front right (positive: to the left)"))
    for w in ("rl", "rr"):
        v.append(IN(f"driveline_inertia_{w}", 0.0, "kg.m2", f"driveline inertia reflected to wheel {w}, added to its spin inertia (from the powertrain)", min=0.0))
    v.append(IN("mu", 1.0, None, "road friction scale: multiplies the tyre friction LMUX, LMUY (1 = the dry surface the .tir describes)", min=0.0))
    for w in WHEELS:
        v.append(IN(f"mu_{w}", 1.0, None, f"road friction under wheel {w}, multiplies mu (mu-split: different values left and right)", min=0.0))
    # ---- outputs: body
    v += [
        OUT("x", "m", "global position of the centre of gravity, X"),
        OUT("y", "m", "global position of the centre of gravity, Y"),
        OUT("z", "m", "height of the sprung-mass centre of gravity above the road"),
        OUT("psi", "rad", "heading (yaw angle), counter-clockwise from the X axis"),
        OUT("vx", "m/s", "longitudinal velocity in body axes"),
        OUT("vy", "m/s", "lateral velocity in body axes (positive to the left)"),
        OUT("vz", "m/s", "vertical velocity of the sprung mass"),
        OUT("speed", "m/s", "horizontal speed sqrt(vx^2+vy^2)"),
        OUT("ax", "m/s2", "longitudinal acceleration in body axes (vx' - vy*r)"),
        OUT("ay", "m/s2", "lateral acceleration in body axes (vy' + vx*r)"),
        OUT("yaw_rate", "rad/s", "yaw rate r"),
        OUT("roll", "rad", "body roll angle (positive: right side down)"),
        OUT("pitch", "rad", "body pitch angle (positive: nose down)"),
        OUT("roll_rate", "rad/s", "body roll rate"),
        OUT("pitch_rate", "rad/s", "body pitch rate"),
        OUT("beta", "rad", "vehicle side-slip angle atan(vy/|vx|)"),
        OUT("distance", "m", "distance travelled along the path"),
    ]
    for w, desc in (("fl", "front left"), ("fr", "front right"), ("rl", "rear left"), ("rr", "rear right")):
        v.append(OUT(f"corner_x_{w}", "m", f"global X of the body's {desc} corner (plan view, body_width x overall length)"))
        v.append(OUT(f"corner_y_{w}", "m", f"global Y of the body's {desc} corner"))
    for q, unit, desc in (("omega", "rad/s", "wheel spin speed"),
                          ("kappa", None, "longitudinal slip (transient, ISO: positive driving)"),
                          ("alpha", "rad", "slip angle (transient, ISO: positive when the wheel moves to its left)"),
                          ("Fx", "N", "tyre longitudinal force in wheel axes"),
                          ("Fy", "N", "tyre lateral force in wheel axes"),
                          ("Fz", "N", "tyre vertical load"),
                          ("Mz", "N.m", "tyre aligning moment"),
                          ("gamma", "rad", "tyre inclination angle (ISO: positive top to the right) from roll camber"),
                          ("road_z", "m", "road height under the wheel (road profile)"),
                          ("susp_travel", "m", "suspension compression from the design position")):
        for w in WHEELS:
            v.append(OUT(f"{q}_{w}", unit, f"{desc}, {w}"))
    v += [
        OUT("rack_force", "N", "force of the steering linkage on the rack, positive towards positive rack travel (left steer)"),
        OUT("energy", "J", "total mechanical energy: kinetic + gravity (road level 0) + springs, bump stops, anti-roll bars, tyre vertical"),
    ]
    # ---- vehicle parameters
    v += [
        P("m_sprung", 1310.0, "kg", "sprung mass", min=0.0),
        P("m_unsprung_f", 36.0, "kg", "unsprung mass per front corner", min=0.0),
        P("m_unsprung_r", 40.0, "kg", "unsprung mass per rear corner", min=0.0),
        P("Ixx", 520.0, "kg.m2", "sprung-mass roll inertia about its centre of gravity", min=0.0),
        P("Iyy", 2100.0, "kg.m2", "sprung-mass pitch inertia about its centre of gravity", min=0.0),
        P("Izz", 2450.0, "kg.m2", "yaw inertia of the whole vehicle", min=0.0),
        P("lf", 1.35, "m", "centre of gravity to front axle", min=0.0),
        P("lr", 1.41, "m", "centre of gravity to rear axle", min=0.0),
        P("track_f", 1.50, "m", "front track width", min=0.0),
        P("track_r", 1.51, "m", "rear track width", min=0.0),
        P("h_cg", 0.54, "m", "height of the sprung-mass centre of gravity at rest", min=0.0),
        P("h_rc_f", 0.07, "m", "front roll-centre height"),
        P("h_rc_r", 0.10, "m", "rear roll-centre height"),
        P("h_pc", 0.0, "m", "pitch-centre height (0: no anti-dive/anti-squat)"),
        P("k_spring_f", 25000.0, "N/m", "front suspension spring rate at the wheel", min=0.0),
        P("k_spring_r", 29000.0, "N/m", "rear suspension spring rate at the wheel", min=0.0),
        P("c_bump_f", 1700.0, "N.s/m", "front damper rate at the wheel, compression", min=0.0),
        P("c_rebound_f", 2600.0, "N.s/m", "front damper rate at the wheel, rebound", min=0.0),
        P("c_bump_r", 1800.0, "N.s/m", "rear damper rate at the wheel, compression", min=0.0),
        P("c_rebound_r", 2800.0, "N.s/m", "rear damper rate at the wheel, rebound", min=0.0),
        P("k_arb_f", 10000.0, "N/m", "front anti-roll bar rate per metre of left-right travel difference", min=0.0),
        P("k_arb_r", 4500.0, "N/m", "rear anti-roll bar rate per metre of left-right travel difference", min=0.0),
        P("bump_stop_travel", 0.07, "m", "compression travel at which the bump stop engages", min=0.0),
        P("rebound_stop_travel", 0.09, "m", "extension travel at which the rebound stop engages", min=0.0),
        P("k_bump_stop", 150000.0, "N/m", "bump and rebound stop stiffness", min=0.0),
        P("I_wheel_f", 0.95, "kg.m2", "spin inertia of a front wheel (tyre, rim, disc, hub)", min=0.0),
        P("I_wheel_r", 1.15, "kg.m2", "spin inertia of a rear wheel incl. half-shaft", min=0.0),
        P("roll_steer_f", 0.04, None, "front roll steer: road-wheel angle per roll angle, towards understeer (wheels steer out of the turn)"),
        P("roll_steer_r", 0.02, None, "rear roll steer: road-wheel angle per roll angle, towards understeer (wheels steer into the turn)"),
        P("roll_camber_f", 0.8, None, "front roll camber: wheel inclination (ISO, positive top to the right) per body roll angle (1: the wheel leans with the body)"),
        P("roll_camber_r", 0.65, None, "rear roll camber: wheel inclination per body roll angle (1: the wheel leans with the body)"),
        P("compliance_steer_f", 6.109e-6, "rad/N", "front lateral-force compliance steer: road-wheel angle per newton of the wheel's lateral force, towards understeer (0.35 deg/kN)", min=0.0),
        P("compliance_steer_r", 2.618e-6, "rad/N", "rear lateral-force compliance steer: road-wheel angle per newton of the wheel's lateral force, towards understeer (0.15 deg/kN)", min=0.0),
        P("kingpin_compliance", 6.109e-5, "rad/(N.m)", "front steer angle per N.m of moment about the kingpin, rack held (tie rods, rack mounts, bushes: 0.35 deg/100 N.m)", min=0.0),
        P("caster_trail", 0.02, "m", "mechanical (caster) trail of the front wheels"),
        P("steering_arm", 0.12, "m", "steering-arm length: rack travel per radian of road-wheel angle", min=0.0),
        P("rho_air", 1.205, "kg/m3", "air density", min=0.0),
        P("cd", 0.29, None, "aerodynamic drag coefficient", min=0.0),
        P("frontal_area", 2.2, "m2", "frontal area", min=0.0),
        P("g", 9.81, "m/s2", "gravitational acceleration", min=0.0),
        P("tyre_low_speed_damping", 8000.0, "N.s/m", "tyre contact damping at standstill and nominal load (about 0.4 of critical for the carcass spring), fading out at VXLOW", min=0.0),
        P("max_substep", 0.00025, "s", "largest internal integration substep (semi-implicit Euler)", min=0.0),
        P("x0", 0.0, "m", "initial X"),
        P("y0", 0.0, "m", "initial Y"),
        P("psi0", 0.0, "rad", "initial heading"),
        P("vx0", 0.0, "m/s", "initial forward speed (wheels rolling freely)"),
        P("heave0", 0.0, "m", "initial body heave offset from static equilibrium (tests)"),
        P("roll0", 0.0, "rad", "initial roll offset from static equilibrium (tests)"),
        P("pitch0", 0.0, "rad", "initial pitch offset from static equilibrium (tests)"),
        P("body_width", 1.78, "m", "overall body width (ISO 3888 gate widths, corner outputs)", min=0.0),
        P("front_overhang", 0.84, "m", "front axle to the front of the body", min=0.0),
        P("rear_overhang", 1.03, "m", "rear axle to the rear of the body", min=0.0),
    ]
    # road height profile along global X, one track per side (linear in between, constant outside)
    v += [P(f"road_x_{k:02d}", 10.0 * k, "m", f"road profile breakpoint {k}: global X (increasing)") for k in range(ROAD_POINTS)]
    v += [P(f"road_z_left_{k:02d}", 0.0, "m", f"road height of the left wheel track at road_x_{k:02d}") for k in range(ROAD_POINTS)]
    v += [P(f"road_z_right_{k:02d}", 0.0, "m", f"road height of the right wheel track at road_x_{k:02d}") for k in range(ROAD_POINTS)]
    v += [
        PB("damping_enabled", True, "false: suspension dampers, tyre vertical and low-speed damping off (energy check)"),
    ]
    v += tyre_parameters()
    return v


DESCRIPTION = ("14-DOF passenger car: body 6 DOF, four wheels with spin and vertical travel, "
               "springs, dampers, anti-roll bars, bump stops, aero drag; Magic Formula 5.2 tyres "
               "with combined slip and relaxation lengths")

if __name__ == "__main__":
    from fmigen import write_interface
    write_interface(HERE, "chassis", DESCRIPTION, variables(), STEP)
