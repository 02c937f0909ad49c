/* track FMU: ISO 3888 cone track. The gate geometry follows the standards' tables from
 * the vehicle width w; the body outline (four corners from the chassis, joined by straight
 * edges) is clipped to each gated section's X range and its extreme Y compared with the
 * section's cone lines. See README.md. */
#include <math.h>
#include <string.h>

#include "model.h"
#include "rtutil.h"

#define R(name) (d->r[R_##name])
#define NOT_REACHED 10.0

/* section lengths [m], gated sections 1, 3, 5 (0-based indices 0, 2, 4) */
static const double LEN_3888_1[6] = {15.0, 30.0, 25.0, 25.0, 15.0, 15.0};
static const double LEN_3888_2[5] = {12.0, 13.5, 11.0, 12.5, 12.0};

static void geometry(ModelData *d) {
    ModelState *S = &d->s;
    const double w = R(vehicle_width), yr1 = R(y_right);
    const double *len = d->i[I_layout] == 2 ? LEN_3888_2 : LEN_3888_1;
    double x = R(x_start), xs[6];
    int k;
    for (k = 0; k < 5; k++) {
        xs[k] = x;
        x += len[k];
    }
    xs[5] = x;
    for (k = 0; k < 3; k++) {
        S->xa[k] = xs[2 * k];
        S->xb[k] = xs[2 * k] + len[2 * k];
    }
    /* section 1: 1.1*w + 0.25 wide, its right-hand line at y_right */
    S->yr[0] = yr1;
    S->yl[0] = yr1 + 1.1 * w + 0.25;
    if (d->i[I_layout] == 2) {
        /* ISO 3888-2: section 3 (w + 1) begins 1 m left of section 1's left line; section 5
         * 1.3*w + 0.25 (at least 3 m) on section 1's right-hand line */
        S->yr[1] = S->yl[0] + 1.0;
        S->yl[1] = S->yr[1] + w + 1.0;
        S->yr[2] = yr1;
        S->yl[2] = yr1 + fmax(1.3 * w + 0.25, 3.0);
    } else {
        /* ISO 3888-1: section 3 (1.2*w + 0.25) offset 3.5 m (right-hand line to right-hand
         * line); section 5 (1.3*w + 0.25) on section 1's right-hand line */
        S->yr[1] = yr1 + 3.5;
        S->yl[1] = S->yr[1] + 1.2 * w + 0.25;
        S->yr[2] = yr1;
        S->yl[2] = yr1 + 1.3 * w + 0.25;
    }
}

/* clearance of segment (x0,y0)-(x1,y1) clipped to [xa, xb] to the band [yr, yl]; 1e9 if
 * the segment does not reach the section */
static double segment_clearance(double x0, double y0, double x1, double y1, double xa, double xb, double yr,
                                double yl) {
    double lo = fmin(x0, x1), hi = fmax(x0, x1), c = 1e9, ya, yb, a, b;
    if (hi < xa || lo > xb) return c;
    a = fmax(lo, xa);
    b = fmin(hi, xb);
    if (hi - lo < 1e-12) {
        ya = y0;
        yb = y1;
    } else {
        ya = y0 + (y1 - y0) * (a - x0) / (x1 - x0);
        yb = y0 + (y1 - y0) * (b - x0) / (x1 - x0);
    }
    c = fmin(fmin(ya - yr, yl - ya), fmin(yb - yr, yl - yb));
    return c;
}

static void observe(ModelData *d) {
    ModelState *S = &d->s;
    /* outline: fl-fr (front), fr-rr (right), rr-rl (rear), rl-fl (left) */
    static const int edge[4][2] = {{0, 1}, {1, 3}, {3, 2}, {2, 0}};
    int k, e, hit = 0;
    for (k = 0; k < 3; k++) {
        double c = 1e9;
        for (e = 0; e < 4; e++) {
            int a = edge[e][0], b = edge[e][1];
            c = fmin(c, segment_clearance(d->r[R_corner_x_fl + 2 * a], d->r[R_corner_y_fl + 2 * a],
                                          d->r[R_corner_x_fl + 2 * b], d->r[R_corner_y_fl + 2 * b], S->xa[k],
                                          S->xb[k], S->yr[k], S->yl[k]));
        }
        if (c < S->clear[k]) S->clear[k] = c;
        if (S->clear[k] < 0.0) hit++;
    }
    for (k = 0; k < 3; k++) {
        d->r[R_gate1_clearance + k] = S->clear[k];
        d->r[R_gate1_right + 4 * k] = S->yr[k];
        d->r[R_gate1_left + 4 * k] = S->yl[k];
        d->r[R_gate1_x_start + 4 * k] = S->xa[k];
        d->r[R_gate1_x_end + 4 * k] = S->xb[k];
    }
    d->i[I_cones_hit] = hit;
}

int model_initialize(Instance *inst) {
    ModelData *d = &inst->d;
    ModelState *S = &d->s;
    int bad = fmu_check_positive(inst, R_vehicle_width), k;
    if (d->i[I_layout] < 1 || d->i[I_layout] > 2) {
        fmu_log(inst, fmi2Error, "logStatusError", "layout = %d: use 1 (ISO 3888-1) or 2 (ISO 3888-2)",
                (int)d->i[I_layout]);
        bad = 1;
    }
    if (bad) return 1;
    memset(S, 0, sizeof *S);
    geometry(d);
    for (k = 0; k < 3; k++) S->clear[k] = NOT_REACHED;
    observe(d);
    return 0;
}

int model_do_step(Instance *inst, double t, double h) {
    (void)t;
    (void)h;
    observe(&inst->d);
    return 0;
}
