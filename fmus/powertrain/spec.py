"""Interface of the powertrain FMU: turbocharged 2.0 l petrol engine, torque converter with
slip-controlled lock-up, 6-speed automatic gearbox, final drive and open differential to
the rear wheels."""
from __future__ import annotations

import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "common"))
from fmigen import IN, INI, OUT, OUTB, OUTI, P, PB, PI  # noqa: E402

STEP = 0.002

# full-load (wide-open throttle) torque curve: fixed speed breakpoints, torque parameters
WOT_RPM = (800, 1000, 1250, 1500, 2000, 3000, 4000, 4500, 5000, 5500, 6000, 6500, 7000)
WOT_NM = (130, 180, 270, 270, 270, 270, 270, 270, 262, 232, 205, 180, 150)
GEARS = (4.17, 2.34, 1.52, 1.14, 0.87, 0.69)
# shift schedule, vehicle speed [km/h] at throttle 0 and 1, for the pair k <-> k+1
UP_V0 = (15.0, 30.0, 45.0, 60.0, 75.0)
UP_V1 = (50.0, 90.0, 138.0, 185.0, 240.0)
DN_V0 = (8.0, 20.0, 32.0, 45.0, 58.0)
DN_V1 = (35.0, 70.0, 110.0, 150.0, 190.0)


def variables():
    v = [
        IN("throttle", 0.0, None, "accelerator pedal 0..1", min=0.0, max=1.0),
        IN("torque_reduction", 0.0, None, "fraction of the throttle the traction control takes away 0..1 (from the ESC; the shift schedule still sees the pedal)", min=0.0, max=1.0),
        INI("gear_selector", 3, "selector lever: 0 = P, 1 = R, 2 = N, 3 = D", min=0, max=3),
        IN("omega_rl", 0.0, "rad/s", "rear-left wheel speed (from the chassis)"),
        IN("omega_rr", 0.0, "rad/s", "rear-right wheel speed (from the chassis)"),
        OUT("drive_torque_fl", "N.m", "drive torque front left (always 0: rear-wheel drive)"),
        OUT("drive_torque_fr", "N.m", "drive torque front right (always 0: rear-wheel drive)"),
        OUT("drive_torque_rl", "N.m", "drive torque on the rear-left wheel"),
        OUT("drive_torque_rr", "N.m", "drive torque on the rear-right wheel"),
        OUT("driveline_inertia_rl", "kg.m2", "turbine, gearbox and propshaft inertia reflected to the rear-left wheel (to the chassis)"),
        OUT("driveline_inertia_rr", "kg.m2", "turbine, gearbox and propshaft inertia reflected to the rear-right wheel (to the chassis)"),
        OUT("engine_speed", "rpm", "engine (and converter pump) speed"),
        OUT("engine_torque", "N.m", "engine brake torque (after friction)"),
        OUT("turbine_speed", "rpm", "converter turbine (gearbox input) speed"),
        OUT("converter_torque", "N.m", "torque on the converter turbine"),
        OUT("lockup", None, "lock-up clutch engagement 0..1"),
        OUT("boost", None, "turbocharger state 0..1 (share of the boosted torque available)"),
        OUT("fuel_flow", "g/s", "fuel mass flow from the BSFC map"),
        OUT("fuel_used", "g", "fuel used since the start"),
        OUT("vehicle_speed", "m/s", "vehicle speed as the gearbox control sees it (output-shaft speed * wheel_radius)"),
        OUTI("gear", "engaged gear: -1 reverse, 0 neutral or park, 1..6"),
        OUTB("shifting", "a gear change is in progress"),
        # engine
        P("engine_inertia", 0.20, "kg.m2", "engine, flywheel and converter pump inertia", min=0.0),
        P("turbine_inertia", 0.06, "kg.m2", "converter turbine and gearbox input inertia", min=0.0),
        P("output_inertia", 0.03, "kg.m2", "gearbox output shaft and propshaft inertia", min=0.0),
        P("idle_speed", 750.0, "rpm", "idle speed set point", min=0.0),
        P("rev_limit", 6800.0, "rpm", "fuel cut above this speed; resumes 150 rpm below", min=0.0),
        P("engine_speed0", 750.0, "rpm", "initial engine speed (when the vehicle starts at rest)", min=0.0),
    ]
    for rpm, nm in zip(WOT_RPM, WOT_NM):
        v.append(P(f"wot_torque_{rpm}", nm, "N.m", f"full-load torque at {rpm} rpm", min=0.0))
    v += [
        P("friction_c0", 11.0, "N.m", "engine friction torque: c0 + c1*n + c2*n^2, n in 1000 rpm"),
        P("friction_c1", 3.5, "N.m", "engine friction torque, linear coefficient per 1000 rpm"),
        P("friction_c2", 0.35, "N.m", "engine friction torque, quadratic coefficient per (1000 rpm)^2"),
        P("na_fraction", 0.55, None, "share of the full-load torque available without boost", min=0.0, max=1.0),
        P("tau_turbo", 0.35, "s", "turbo lag time constant at and above 2500 rpm (grows as 2500/n below)", min=0.0),
        P("idle_kp", 0.002, None, "idle controller proportional gain [throttle per rpm]", min=0.0),
        P("idle_ki", 0.004, None, "idle controller integral gain [throttle per rpm and second]", min=0.0),
        P("bsfc_scale", 1.0, None, "scale of the BSFC map", min=0.0),
        # converter
        P("tc_k_stall", 140.0, None, "converter capacity (K-factor) at stall [rpm/sqrt(N.m)]", min=0.0),
        P("tc_tr_stall", 2.1, None, "converter torque ratio at stall", min=1.0),
        P("tc_coupling_sr", 0.87, None, "speed ratio of the coupling point (torque ratio 1 above)", min=0.1, max=0.99),
        PI("lockup_min_gear", 3, "lowest gear in which the lock-up clutch closes", min=1, max=6),
        P("lockup_min_speed", 12.0, "m/s", "lock-up closes above this vehicle speed", min=0.0),
        P("lockup_max_torque", 450.0, "N.m", "lock-up clutch capacity", min=0.0),
        P("lockup_slip", 30.0, "rpm", "controlled slip of the closed lock-up clutch", min=0.0),
        # gearbox and final drive
    ]
    for k, ratio in enumerate(GEARS, start=1):
        v.append(P(f"gear_ratio_{k}", ratio, None, f"gearbox ratio of gear {k}", min=0.0))
    v += [
        P("gear_ratio_R", 3.40, None, "gearbox ratio of reverse (magnitude)", min=0.0),
        P("final_drive", 3.23, None, "final drive (differential) ratio", min=0.0),
        P("efficiency", 0.94, None, "gearbox and final drive efficiency", min=0.01, max=1.0),
        P("shift_time", 0.35, "s", "duration of a gear change (ratio change and torque reduction)", min=0.0),
        P("shift_torque_reduction", 0.3, None, "engine torque reduction during an upshift", min=0.0, max=1.0),
        P("min_gear_hold", 1.0, "s", "shortest time in a gear before the next automatic shift", min=0.0),
        P("wheel_radius", 0.307, "m", "wheel radius for the vehicle-speed estimate", min=0.0),
        P("park_damping", 200.0, "N.m.s/rad", "park lock: holding torque per wheel speed", min=0.0),
        P("park_max_torque", 2500.0, "N.m", "park lock: largest holding torque per wheel", min=0.0),
    ]
    for k in range(5):
        v += [P(f"up{k + 1}{k + 2}_v0", UP_V0[k], "km/h", f"upshift {k + 1}->{k + 2} speed at throttle 0", min=0.0),
              P(f"up{k + 1}{k + 2}_v1", UP_V1[k], "km/h", f"upshift {k + 1}->{k + 2} speed at full throttle", min=0.0)]
    for k in range(5):
        v += [P(f"dn{k + 2}{k + 1}_v0", DN_V0[k], "km/h", f"downshift {k + 2}->{k + 1} speed at throttle 0", min=0.0),
              P(f"dn{k + 2}{k + 1}_v1", DN_V1[k], "km/h", f"downshift {k + 2}->{k + 1} speed at full throttle", min=0.0)]
    v += [
        P("v0", 0.0, "m/s", "initial vehicle speed: selects the initial gear and engine speed (match chassis.vx0)", min=0.0),
        PB("dyno_mode", False, "engine test bench: engine held at dyno_speed, gearbox disconnected"),
        P("dyno_speed", 2000.0, "rpm", "engine speed in dyno mode", min=0.0),
    ]
    return v


DESCRIPTION = ("Rear-wheel-drive powertrain: 2.0 l turbo petrol engine (full-load map, throttle "
               "interpolation, idle control, rev limiter, turbo lag, BSFC fuel map), torque converter "
               "with slip-controlled lock-up, 6-speed automatic with shift schedule and PRNDL selector, "
               "final drive and open differential")

if __name__ == "__main__":
    from fmigen import write_interface
    write_interface(HERE, "powertrain", DESCRIPTION, variables(), STEP)
