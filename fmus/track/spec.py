"""Interface of the track FMU: an ISO 3888 cone track (double lane change, part 1, or
obstacle avoidance, part 2) with the gate widths computed from the vehicle width; it
watches the vehicle's body outline and reports the smallest clearance to each gated
section's cone lines."""
from __future__ import annotations

import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "common"))
from fmigen import IN, OUT, OUTI, P, PI  # noqa: E402

STEP = 0.001
CORNERS = ("fl", "fr", "rl", "rr")
GATES = (1, 3, 5)


def variables():
    v = []
    for w in CORNERS:
        v.append(IN(f"corner_x_{w}", 0.0, "m", f"global X of the body's {w} corner (from the chassis)"))
        v.append(IN(f"corner_y_{w}", 0.0, "m", f"global Y of the body's {w} corner (from the chassis)"))
    for k in GATES:
        v.append(OUT(f"gate{k}_clearance", "m", f"smallest distance so far of the body outline inside section {k} to its cone lines (negative: a cone hit; 10 before the car reaches it)"))
    for k in GATES:
        v.append(OUT(f"gate{k}_right", "m", f"Y of section {k}'s right-hand cone line"))
        v.append(OUT(f"gate{k}_left", "m", f"Y of section {k}'s left-hand cone line"))
        v.append(OUT(f"gate{k}_x_start", "m", f"X where section {k} begins"))
        v.append(OUT(f"gate{k}_x_end", "m", f"X where section {k} ends"))
    v.append(OUTI("cones_hit", "number of gated sections whose cone lines the body has crossed"))
    v += [
        PI("layout", 1, "1: ISO 3888-1 double lane change, 2: ISO 3888-2 obstacle avoidance", min=1, max=2),
        P("x_start", 20.0, "m", "X of the start of section 1 (the track entry)"),
        P("y_right", -1.104, "m", "Y of section 1's right-hand cone line; 1.1*width+0.25 wide to its left (default: section 1 centred on Y = 0 for a 1.78 m car)"),
        P("vehicle_width", 1.78, "m", "overall vehicle width the gate widths are computed from (the chassis' body_width)", min=0.0),
    ]
    return v


DESCRIPTION = ("ISO 3888 cone track (part 1 double lane change, part 2 obstacle avoidance): gate widths from "
               "the vehicle width, smallest clearance of the body outline to each gated section's cone lines")

if __name__ == "__main__":
    from fmigen import write_interface
    write_interface(HERE, "track", DESCRIPTION, variables(), STEP)
