/* esc FMU: electronic stability control ECU. Yaw control: the reference yaw rate of the
 * linear bicycle model r_ref = vx*delta/(L + K*vx^2), limited to mu_ref*g/vx; an error
 * beyond the deadband brakes one wheel to make the yaw moment that reduces it: the front
 * wheel on the outside of the yaw when the car yaws more than the reference (oversteer),
 * the rear wheel on the inside when it yaws less (understeer). Traction control: PI on
 * the larger drive slip of the rear (driven) wheels, as a reduction of the throttle.
 * While the driver brakes, once the yaw error has left the deadband (latched until the
 * pedal is released, so a straight stop is never touched), the yaw control limits the
 * pressure of one side instead (yaw-moment limitation).
 * See README.md. */
#include <math.h>
#include <string.h>

#include "model.h"
#include "rtutil.h"

#define R(name) (d->r[R_##name])
#define FL 0
#define FR 1
#define RL 2
#define RR 3

static void write_outputs(ModelData *d) {
    ModelState *S = &d->s;
    int i;
    for (i = 0; i < 4; i++) d->r[R_pressure_request_fl + i] = S->p_req[i];
    for (i = 0; i < 4; i++) d->r[R_pressure_cap_fl + i] = S->p_cap[i];
    R(torque_reduction) = S->reduction;
    R(yaw_rate_ref) = S->r_ref;
    R(yaw_rate_error) = S->e;
    d->b[B_esc_active] = S->esc_on ? fmi2True : fmi2False;
    d->b[B_tcs_active] = S->tcs_on ? fmi2True : fmi2False;
}

static void control(ModelData *d, double h) {
    ModelState *S = &d->s;
    const double v = R(vx), r = R(yaw_rate), L = R(wheelbase);
    double r_lim, e, de, db, excess, p;
    int i;
    for (i = 0; i < 4; i++) {
        S->p_req[i] = 0.0;
        S->p_cap[i] = R(p_cap_open);
    }
    S->esc_on = S->tcs_on = 0;
    if (!d->b[B_esc_enabled] || v < R(v_min)) {
        S->reduction = 0.0;
        S->tcs_int = 0.0;
        S->have_prev = 0;
        S->brake_int = 0.0;
        S->brake_latch = 0;
        S->r_ref = S->e = 0.0;
        return;
    }
    /* yaw control */
    r_lim = R(mu_ref) * R(g) / v;
    S->r_ref = rt_lag(S->have_prev ? S->r_ref : 0.0,
                      rt_clamp(v * R(delta_mean) / (L + R(understeer_gradient) * v * v), -r_lim, r_lim), R(ref_lag), h);
    e = r - S->r_ref;
    if (!S->brake_latch) S->brake_int = 0.0;
    de = S->have_prev ? (e - S->e_prev) / h : 0.0;
    S->e_prev = e;
    S->have_prev = 1;
    S->e = e;
    db = R(yaw_deadband) + R(yaw_deadband_ratio) * fabs(S->r_ref);
    if (!(fabs(r) > fabs(S->r_ref) && r * e > 0.0)) db *= R(understeer_deadband_factor);
    excess = fabs(e) - db;
    if (R(p_master) <= R(p_brake_min)) S->brake_latch = 0;
    else if (fabs(e) > R(brake_deadband_factor) * db) S->brake_latch = 1;
    if (S->brake_latch) {
        /* the driver brakes (on split friction the wheels sit at their ABS limits, where
         * more pressure does nothing): yaw-moment limitation instead, a PI on the yaw-rate
         * error (its integral: the heading error) that takes pressure off the side whose
         * braking turns the car (e > 0: the left side brakes harder than the right can
         * match), front and rear */
        double u, cap;
        S->brake_int = rt_clamp(S->brake_int + h * e, -1.0, 1.0);
        u = R(k_cap) * e + R(ki_cap) * S->brake_int;
        cap = rt_clamp(R(p_master) * (1.0 - fabs(u)), 0.0, R(p_cap_open));
        if (fabs(u) > 0.02) {
            int left = u > 0.0;
            S->p_cap[left ? FL : FR] = cap;
            S->p_cap[left ? RL : RR] = cap;
            S->esc_on = 1;
        }
    } else if (excess > 0.0) {
        /* e > 0: too much left (counter-clockwise) yaw -> brake a right wheel, and vice versa */
        int right = e > 0.0;
        int oversteer = fabs(r) > fabs(S->r_ref) && r * e > 0.0;
        int wheel = oversteer ? (right ? FR : FL) : (right ? RR : RL);
        p = R(kp_yaw) * excess + R(kd_yaw) * de * (e > 0.0 ? 1.0 : -1.0);
        p = rt_clamp(p, 0.0, R(p_max));
        S->p_req[wheel] = p;
        S->esc_on = p > 0.0;
    }
    /* traction control on the driven (rear) wheels */
    {
        double vref = v > 1.0 ? v : 1.0, slip = 0.0, over;
        for (i = RL; i <= RR; i++) {
            double s = (d->r[R_omega_fl + i] * R(wheel_radius) - v) / vref;
            if (s > slip) slip = s;
        }
        over = slip - R(tcs_slip);
        S->tcs_int = rt_clamp(S->tcs_int + h * R(ki_tcs) * over, 0.0, 1.0);
        S->reduction = rt_clamp(S->tcs_int + (over > 0.0 ? R(kp_tcs) * over : 0.0), 0.0, 1.0);
        S->tcs_on = S->reduction > 0.0;
    }
}

int model_initialize(Instance *inst) {
    static const int positive[] = {R_wheelbase, R_g, R_wheel_radius};
    static const int nonneg[] = {R_understeer_gradient, R_ref_lag, R_brake_deadband_factor, R_mu_ref, R_yaw_deadband, R_yaw_deadband_ratio, R_kp_yaw,
                                 R_kd_yaw, R_p_max, R_p_brake_min, R_k_cap, R_ki_cap, R_p_cap_open, R_v_min, R_tcs_slip, R_kp_tcs, R_ki_tcs};
    ModelData *d = &inst->d;
    ModelState *S = &d->s;
    int bad = 0, k;
    for (k = 0; k < (int)(sizeof positive / sizeof positive[0]); k++) bad |= fmu_check_positive(inst, positive[k]);
    for (k = 0; k < (int)(sizeof nonneg / sizeof nonneg[0]); k++) bad |= fmu_check_range(inst, nonneg[k], 0.0, 1e9);
    bad |= fmu_check_range(inst, R_understeer_deadband_factor, 1.0, 100.0);
    if (bad) return 1;
    memset(S, 0, sizeof *S);
    for (k = 0; k < 4; k++) S->p_cap[k] = R(p_cap_open);
    write_outputs(d);
    return 0;
}

int model_do_step(Instance *inst, double t, double h) {
    ModelData *d = &inst->d;
    (void)t;
    control(d, h);
    write_outputs(d);
    return 0;
}
