"""Interface of the brake FMU: pedal, vacuum booster, tandem master cylinder (II or X
split), proportioning valve, wheel-pressure hydraulics, disc brakes, 4-channel ABS."""
from __future__ import annotations

import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "common"))
from fmigen import IN, INB, OUT, OUTB, OUTI, P, PI  # noqa: E402

STEP = 0.002
WHEELS = ("fl", "fr", "rl", "rr")


def variables():
    v = [IN("pedal_force", 0.0, "N", "driver's force on the brake pedal", min=0.0),
         INB("abs_enabled", True, "ABS switched on")]
    for w in WHEELS:
        v.append(IN(f"omega_{w}", 0.0, "rad/s", f"wheel speed {w} (from the chassis)"))
    v.append(IN("vx", 0.0, "m/s", "vehicle speed (from the chassis; the ABS reference speed)"))
    for w in WHEELS:
        v.append(IN(f"esc_pressure_cap_{w}", 1000.0, "bar", f"largest pressure the ESC lets wheel {w} have (its inlet valve shut above it; from the ESC)", min=0.0))
    for w in WHEELS:
        v.append(IN(f"esc_pressure_{w}", 0.0, "bar", f"pressure the ESC pump builds at wheel {w}, on top of the pedal's (from the ESC)", min=0.0))
    for w in WHEELS:
        v.append(OUT(f"brake_torque_{w}", "N.m", f"brake torque at wheel {w}: p*A_piston*mu_pad*r_eff*2"))
    for w in WHEELS:
        v.append(OUT(f"p_{w}", "bar", f"wheel-cylinder pressure {w}"))
    v += [
        OUT("p_master", "bar", "master-cylinder pressure (intact circuits)"),
        OUT("p_circuit_1", "bar", "pressure of circuit 1 (front in II split, FL+RR in X split)"),
        OUT("p_circuit_2", "bar", "pressure of circuit 2 (rear in II split, FR+RL in X split)"),
        OUT("booster_force", "N", "booster output (master-cylinder pushrod) force"),
        OUT("pedal_travel", "m", "pedal travel at the pedal pad"),
        OUTB("abs_active", "ABS is modulating at least one wheel"),
    ]
    for w in WHEELS:
        v.append(OUTI(f"abs_state_{w}", f"ABS valve state {w}: 0 apply, 1 hold, 2 dump, 3 reapply"))
    v += [
        P("pedal_ratio", 3.6, None, "pedal lever ratio (pushrod force / pedal force)", min=0.0),
        P("booster_ratio", 6.0, None, "boost ratio: booster output / input force below the knee point", min=1.0),
        P("booster_max_assist", 4200.0, "N", "largest assist force (vacuum run-out): the knee point", min=0.0),
        P("booster_threshold", 40.0, "N", "pushrod force before the booster responds (return springs)", min=0.0),
        P("master_diameter", 0.0238, "m", "master-cylinder bore (15/16 in)", min=0.0),
        PI("split", 0, "circuit split: 0 = front/rear (II), 1 = diagonal (X)", min=0, max=1),
        PI("failed_circuit", 0, "0 = intact, 1 or 2 = that circuit has lost its fluid", min=0, max=2),
        P("piston_diameter_f", 0.057, "m", "front caliper piston diameter (one piston, floating caliper)", min=0.0),
        P("piston_diameter_r", 0.040, "m", "rear caliper piston diameter", min=0.0),
        P("pad_mu_f", 0.40, None, "front pad friction coefficient", min=0.0),
        P("pad_mu_r", 0.38, None, "rear pad friction coefficient", min=0.0),
        P("r_eff_f", 0.128, "m", "front effective friction radius (312 mm disc)", min=0.0),
        P("r_eff_r", 0.125, "m", "rear effective friction radius (300 mm disc)", min=0.0),
        P("pv_knee", 40.0, "bar", "rear proportioning valve: knee pressure", min=0.0),
        P("pv_ratio", 0.5, None, "rear proportioning valve: pressure gain above the knee", min=0.0, max=1.0),
        P("tau_apply", 0.04, "s", "wheel-pressure build-up time constant", min=0.0),
        P("tau_dump", 0.015, "s", "ABS pressure release time constant", min=0.0),
        P("reapply_rate", 400.0, "bar/s", "ABS pressure rise rate in the reapply phase", min=0.0),
        P("free_travel", 0.003, "m", "pushrod free travel", min=0.0),
        P("caliper_volume_f", 0.5e-6, "m3", "front caliper fill volume (pad clearance)", min=0.0),
        P("caliper_volume_r", 0.3e-6, "m3", "rear caliper fill volume (pad clearance)", min=0.0),
        P("caliper_compliance_f", 0.023e-11, "m3/Pa", "front caliper and hose volume per pressure (0.023 cm3/bar)", min=0.0),
        P("caliper_compliance_r", 0.015e-11, "m3/Pa", "rear caliper and hose volume per pressure (0.015 cm3/bar)", min=0.0),
        P("wheel_radius", 0.307, "m", "rolling radius for the ABS wheel slip", min=0.0),
        P("abs_min_speed", 2.0, "m/s", "ABS inactive below this vehicle speed", min=0.0),
        P("abs_slip_dump", 0.16, None, "ABS: release pressure above this brake slip", min=0.0, max=1.0),
        P("abs_slip_apply", 0.06, None, "ABS: build pressure again below this brake slip", min=0.0, max=1.0),
        P("abs_decel_hold", 25.0, "m/s2", "ABS: hold pressure when the wheel circumference decelerates faster", min=0.0),
        P("abs_hold_time", 0.06, "s", "ABS: longest hold before the pressure is built again slowly", min=0.0),
        P("abs_accel_hold", 5.0, "m/s2", "ABS: stop releasing when the wheel circumference re-accelerates faster", min=0.0),
    ]
    return v


DESCRIPTION = ("Hydraulic brake system: pedal, vacuum booster with knee point, tandem master cylinder "
               "(front/rear or diagonal split), rear proportioning valve, disc brakes, 4-channel ABS "
               "with hold/dump/reapply valve states")

if __name__ == "__main__":
    from fmigen import write_interface
    write_interface(HERE, "brake", DESCRIPTION, variables(), STEP)
