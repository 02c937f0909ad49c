/* brake FMU: pedal -> booster -> tandem master cylinder -> (proportioning valve, ABS valves)
 * -> wheel cylinders -> disc brake torque. See README.md. */
#include <math.h>
#include <string.h>

#include "model.h"
#include "rtutil.h"

#define R(name) (d->r[R_##name])
#define BAR 1.0e5

enum { ABS_APPLY = 0, ABS_HOLD = 1, ABS_DUMP = 2, ABS_REAPPLY = 3 };

/* booster output force for a pushrod (input) force: boosted by booster_ratio until the
 * assist reaches its vacuum limit (knee point), then force-for-force */
static double booster(const ModelData *d, double F_in) {
    double F = F_in - R(booster_threshold), assist;
    if (F <= 0.0) return 0.0;
    assist = (R(booster_ratio) - 1.0) * F;
    if (assist > R(booster_max_assist)) assist = R(booster_max_assist);
    return F + assist;
}

/* circuit (1 or 2) that feeds wheel i */
static int circuit_of(const ModelData *d, int i) {
    static const int ii[4] = {0, 0, 1, 1}, xx[4] = {0, 1, 1, 0};
    return d->i[I_split] == 1 ? xx[i] : ii[i];
}

static double piston_area(const ModelData *d, int i) {
    double dia = i < 2 ? R(piston_diameter_f) : R(piston_diameter_r);
    return 0.25 * M_PI * dia * dia;
}

static double brake_torque(const ModelData *d, int i, double p) {
    double mu = i < 2 ? R(pad_mu_f) : R(pad_mu_r), re = i < 2 ? R(r_eff_f) : R(r_eff_r);
    return (p > 0.0 ? p : 0.0) * piston_area(d, i) * mu * re * 2.0;
}

/* pressure the wheel would see with the ABS valves open: circuit pressure, through the
 * proportioning valve for the rear wheels */
static double inlet_pressure(const ModelData *d, int i) {
    double p = d->s.p_circ[circuit_of(d, i)];
    if (i >= 2) {
        double knee = R(pv_knee) * BAR;
        if (p > knee) p = knee + R(pv_ratio) * (p - knee);
    }
    /* the ESC's pump feeds the wheel's inlet valve with its own pressure (the changeover
     * valve shuts the master cylinder off when the pump's is higher); ABS still modulates */
    {
        double pe = d->r[R_esc_pressure_fl + i] * BAR, cap = d->r[R_esc_pressure_cap_fl + i] * BAR;
        if (p > cap) p = cap > 0.0 ? cap : 0.0;
        if (pe > p) p = pe;
    }
    return p;
}

static void master_cylinder(ModelData *d) {
    ModelState *S = &d->s;
    double A = 0.25 * M_PI * R(master_diameter) * R(master_diameter);
    double p;
    S->F_out = booster(d, R(pedal_force) > 0.0 ? R(pedal_force) * R(pedal_ratio) : 0.0);
    p = S->F_out / A;
    S->p_circ[0] = d->i[I_failed_circuit] == 1 ? 0.0 : p;
    S->p_circ[1] = d->i[I_failed_circuit] == 2 ? 0.0 : p;
}

static void write_outputs(ModelData *d) {
    ModelState *S = &d->s;
    double A = 0.25 * M_PI * R(master_diameter) * R(master_diameter), V = 0.0;
    int i, active = 0;
    for (i = 0; i < 4; i++) {
        double pc = S->p_circ[circuit_of(d, i)];
        double V0 = i < 2 ? R(caliper_volume_f) : R(caliper_volume_r);
        double C = i < 2 ? R(caliper_compliance_f) : R(caliper_compliance_r);
        d->r[R_brake_torque_fl + i] = brake_torque(d, i, S->p[i]);
        d->r[R_p_fl + i] = S->p[i] / BAR;
        d->i[I_abs_state_fl + i] = S->abs_state[i];
        if (S->abs_state[i] != ABS_APPLY) active = 1;
        /* fluid the master cylinder has pushed out (an intact circuit) */
        if (pc > 0.0) V += V0 * (1.0 - exp(-pc / (2.0 * BAR))) + C * pc;
    }
    R(p_master) = (S->p_circ[0] > S->p_circ[1] ? S->p_circ[0] : S->p_circ[1]) / BAR;
    R(p_circuit_1) = S->p_circ[0] / BAR;
    R(p_circuit_2) = S->p_circ[1] / BAR;
    R(booster_force) = S->F_out;
    /* a failed circuit lets its piston travel to the stop: the pedal goes further */
    R(pedal_travel) = R(pedal_ratio) * (R(free_travel) + V / A + (d->i[I_failed_circuit] ? 0.02 : 0.0) *
                                                                  (S->F_out > 0.0 ? 1.0 : 0.0));
    d->b[B_abs_active] = (active || S->abs_timer < 0.2) ? fmi2True : fmi2False;
}

static void abs_logic(Instance *inst, double h) {
    ModelData *d = &inst->d;
    ModelState *S = &d->s;
    double v = R(vx), rw = R(wheel_radius);
    int i, enabled = d->b[B_abs_enabled] && v > R(abs_min_speed);
    for (i = 0; i < 4; i++) {
        double w = d->r[R_omega_fl + i];
        double slip = (v - w * rw) / (v > 1.0 ? v : 1.0);
        double decel = S->have_prev ? -(w - S->omega_prev[i]) * rw / h : 0.0; /* circumferential */
        int st = S->abs_state[i], old = st;
        S->omega_prev[i] = w;
        if (!enabled) {
            st = ABS_APPLY;
        } else {
            if (st != ABS_DUMP && slip > R(abs_slip_dump)) {
                st = ABS_DUMP;
            } else {
                switch (st) {
                case ABS_APPLY:
                case ABS_REAPPLY:
                    if (decel > R(abs_decel_hold)) st = ABS_HOLD;
                    else if (st == ABS_REAPPLY && S->p[i] >= inlet_pressure(d, i) - 0.5 * BAR) st = ABS_APPLY;
                    break;
                case ABS_HOLD: /* build again when the wheel has recovered, or probe slowly after a while */
                    S->hold_t[i] += h;
                    if ((slip < R(abs_slip_apply) || S->hold_t[i] > R(abs_hold_time)) && decel < R(abs_decel_hold))
                        st = ABS_REAPPLY;
                    break;
                case ABS_DUMP:
                    if (decel < -R(abs_accel_hold) || slip < R(abs_slip_apply)) st = ABS_HOLD;
                    break;
                }
            }
        }
        if (st != old)
            fmu_log(inst, fmi2OK, "logEvents", "t=%.3f: ABS wheel %d: state %d -> %d (slip %.3f)", d->time, i, old,
                    st, slip);
        if (st != ABS_HOLD) S->hold_t[i] = 0.0;
        S->abs_state[i] = st;
    }
    S->have_prev = 1;
    S->abs_timer = enabled && (S->abs_state[0] || S->abs_state[1] || S->abs_state[2] || S->abs_state[3])
                       ? 0.0 : S->abs_timer + h;
}

static void hydraulics(ModelData *d, double h) {
    ModelState *S = &d->s;
    int i;
    for (i = 0; i < 4; i++) {
        double pin = inlet_pressure(d, i);
        switch (S->abs_state[i]) {
        case ABS_APPLY: /* the inlet valve open: follow the inlet pressure (it may also fall) */
            S->p[i] = rt_lag(S->p[i], pin, R(tau_apply), h);
            break;
        case ABS_HOLD:
            if (S->p[i] > pin) S->p[i] = pin; /* the inlet check valve lets pressure back */
            break;
        case ABS_DUMP:
            S->p[i] = rt_lag(S->p[i], 0.0, R(tau_dump), h);
            break;
        case ABS_REAPPLY: {
            double target = rt_lag(S->p[i], pin, R(tau_apply), h);
            double limit = S->p[i] + R(reapply_rate) * BAR * h;
            S->p[i] = target < limit ? target : limit;
            break;
        }
        }
        if (S->p[i] < 0.0) S->p[i] = 0.0;
    }
}

int model_initialize(Instance *inst) {
    static const int positive[] = {R_pedal_ratio, R_master_diameter, R_piston_diameter_f, R_piston_diameter_r,
                                   R_r_eff_f, R_r_eff_r, R_wheel_radius};
    static const int nonneg[] = {R_booster_max_assist, R_booster_threshold, R_pad_mu_f, R_pad_mu_r, R_pv_knee,
                                 R_tau_apply, R_tau_dump, R_reapply_rate, R_free_travel, R_caliper_volume_f,
                                 R_caliper_volume_r, R_caliper_compliance_f, R_caliper_compliance_r,
                                 R_abs_min_speed, R_abs_decel_hold, R_abs_accel_hold};
    ModelData *d = &inst->d;
    ModelState *S = &d->s;
    int bad = 0, k;
    for (k = 0; k < (int)(sizeof positive / sizeof positive[0]); k++) bad |= fmu_check_positive(inst, positive[k]);
    for (k = 0; k < (int)(sizeof nonneg / sizeof nonneg[0]); k++) bad |= fmu_check_range(inst, nonneg[k], 0.0, 1e9);
    bad |= fmu_check_range(inst, R_booster_ratio, 1.0, 50.0);
    bad |= fmu_check_range(inst, R_pv_ratio, 0.0, 1.0);
    bad |= fmu_check_range(inst, R_abs_slip_dump, 0.0, 1.0);
    bad |= fmu_check_range(inst, R_abs_slip_apply, 0.0, R(abs_slip_dump));
    if (d->i[I_split] < 0 || d->i[I_split] > 1) {
        fmu_log(inst, fmi2Error, "logStatusError", "split = %d: use 0 (front/rear) or 1 (diagonal)", (int)d->i[I_split]);
        bad = 1;
    }
    if (d->i[I_failed_circuit] < 0 || d->i[I_failed_circuit] > 2) {
        fmu_log(inst, fmi2Error, "logStatusError", "failed_circuit = %d: use 0, 1 or 2", (int)d->i[I_failed_circuit]);
        bad = 1;
    }
    if (bad) return 1;
    memset(S, 0, sizeof *S);
    S->abs_timer = 1.0;
    master_cylinder(d);
    for (k = 0; k < 4; k++) S->p[k] = inlet_pressure(d, k); /* start in equilibrium with the pedal */
    write_outputs(d);
    return 0;
}

int model_do_step(Instance *inst, double t, double h) {
    ModelData *d = &inst->d;
    (void)t;
    master_cylinder(d);
    abs_logic(inst, h);
    hydraulics(d, h);
    write_outputs(d);
    return 0;
}
