/* powertrain FMU: engine, torque converter with lock-up, 6-speed automatic, final drive,
 * open differential to the rear wheels. See README.md. */
#include <math.h>
#include <string.h>

#include "model.h"
#include "rtutil.h"

#define R(name) (d->r[R_##name])

enum { SEL_P = 0, SEL_R = 1, SEL_N = 2, SEL_D = 3 };

static const double WOT_RPM[] = {800, 1000, 1250, 1500, 2000, 3000, 4000, 4500, 5000, 5500, 6000, 6500, 7000};
#define N_WOT ((int)(sizeof WOT_RPM / sizeof WOT_RPM[0]))

/* converter capacity shape C(SR)/C(0), C = 1/K^2: K grows towards the coupling point and
 * the transmitted torque vanishes at speed ratio 1 */
static const double TC_SR[] = {0.0, 0.2, 0.4, 0.6, 0.7, 0.8, 0.85, 0.9, 0.95, 0.98, 1.0};
static const double TC_C[] = {1.0, 1.0, 0.971, 0.907, 0.849, 0.743, 0.661, 0.518, 0.289, 0.111, 0.0};
#define N_TC 11

/* BSFC map [g/kWh] over engine speed [rpm] x brake torque [N.m] (2.0 l turbo GDI class) */
static const double BSFC_RPM[] = {1000, 2000, 3000, 4000, 5000, 6000};
static const double BSFC_NM[] = {10, 25, 50, 100, 150, 200, 270};
static const double BSFC[6 * 7] = {
    900, 520, 390, 300, 270, 262, 265,
    950, 500, 370, 275, 250, 240, 245,
    1000, 510, 375, 280, 252, 242, 248,
    1080, 540, 395, 290, 260, 250, 258,
    1180, 580, 420, 305, 272, 262, 270,
    1300, 640, 460, 330, 290, 280, 290,
};

static double wot_torque(const ModelData *d, double rpm) {
    return rt_interp1(WOT_RPM, &d->r[R_wot_torque_800], N_WOT, rpm);
}

static double friction_torque(const ModelData *d, double rpm) {
    double n = fabs(rpm) / 1000.0;
    return -(R(friction_c0) + R(friction_c1) * n + R(friction_c2) * n * n);
}

static double gear_ratio(const ModelData *d, int gear) {
    if (gear == -1) return -R(gear_ratio_R);
    if (gear >= 1 && gear <= 6) return d->r[R_gear_ratio_1 + gear - 1];
    return 0.0;
}

static double up_speed(const ModelData *d, int gear, double thr) { /* gear -> gear+1, km/h */
    int k = 2 * (gear - 1);
    return d->r[R_up12_v0 + k] + (d->r[R_up12_v1 + k] - d->r[R_up12_v0 + k]) * thr;
}

static double down_speed(const ModelData *d, int gear, double thr) { /* gear -> gear-1, km/h */
    int k = 2 * (gear - 2);
    return d->r[R_dn21_v0 + k] + (d->r[R_dn21_v1 + k] - d->r[R_dn21_v0 + k]) * thr;
}

/* torque converter: pump torque Tp and turbine torque Tt for pump/turbine speeds [rad/s] */
static void converter(const ModelData *d, double wp, double wt, double *Tp, double *Tt) {
    double np = wp * RADS_TO_RPM, nt = wt * RADS_TO_RPM;
    double cst = 1.0 / (R(tc_k_stall) * R(tc_k_stall));
    if (np >= nt) {
        double sr = np > 1e-6 ? rt_clamp(nt / np, 0.0, 1.0) : 0.0;
        double srA = R(tc_coupling_sr);
        double tr = sr < srA ? 1.0 + (R(tc_tr_stall) - 1.0) * (1.0 - sr / srA) : 1.0;
        *Tp = cst * rt_interp1(TC_SR, TC_C, N_TC, sr) * np * fabs(np);
        *Tt = tr * *Tp;
    } else { /* overrun: the turbine drives the pump, torque ratio 1 */
        double sr = nt > 1e-6 ? rt_clamp(np / nt, 0.0, 1.0) : 0.0;
        *Tp = -cst * rt_interp1(TC_SR, TC_C, N_TC, sr) * nt * fabs(nt);
        *Tt = *Tp;
    }
}

static int select_gear_for_speed(const ModelData *d, double v_kmh, double thr) {
    int g = 1;
    while (g < 6 && v_kmh > up_speed(d, g, thr)) g++;
    return g;
}

static void start_shift(Instance *inst, int to) {
    ModelData *d = &inst->d;
    ModelState *S = &d->s;
    fmu_log(inst, fmi2OK, "logEvents", "t=%.3f: shift %d -> %d at %.1f km/h", d->time, S->gear, to,
            R(vehicle_speed) * 3.6);
    S->gear_from = S->gear;
    S->gear = to;
    S->shift_t = R(shift_time);
    S->since_shift = 0.0;
}

/* discrete logic once per communication step: selector, shift schedule */
static void transmission_logic(Instance *inst, double thr, double v_kmh, double h) {
    ModelData *d = &inst->d;
    ModelState *S = &d->s;
    int sel = d->i[I_gear_selector];
    if (sel < SEL_P || sel > SEL_D) {
        if (sel != S->selector)
            fmu_log(inst, fmi2Warning, "logStatusWarning", "gear_selector = %d is not 0..3; treated as N", sel);
        sel = SEL_N;
    }
    if (sel != S->selector) {
        int to = sel == SEL_D ? select_gear_for_speed(d, fabs(v_kmh), 0.0) : (sel == SEL_R ? -1 : 0);
        if (S->gear == 0 && to != 0) S->engage = 0.0; /* garage shift: clutch fills */
        S->gear = to;
        S->gear_from = to;
        S->shift_t = 0.0;
        S->since_shift = 0.0;
        S->selector = sel;
        return;
    }
    if (S->shift_t > 0.0) {
        S->shift_t -= h;
        if (S->shift_t <= 0.0) S->shift_t = 0.0;
        return;
    }
    S->since_shift += h;
    if (sel == SEL_D) {
        if (S->gear < 6 && v_kmh > up_speed(d, S->gear, thr) && S->since_shift >= R(min_gear_hold))
            start_shift(inst, S->gear + 1);
        else if (S->gear > 1 && v_kmh < down_speed(d, S->gear, thr) && S->since_shift >= 0.25 * R(min_gear_hold))
            start_shift(inst, S->gear - 1);
    }
}

static double current_ratio(const ModelData *d) {
    const ModelState *S = &d->s;
    double ito = gear_ratio(d, S->gear);
    if (S->shift_t > 0.0 && S->gear_from != S->gear && S->gear_from != 0) {
        double s = 1.0 - S->shift_t / R(shift_time), ifrom = gear_ratio(d, S->gear_from);
        s = s * s * (3.0 - 2.0 * s);
        return ifrom + (ito - ifrom) * s;
    }
    return ito;
}

/* engine torque for speed we [rad/s], effective throttle and turbo state */
static double engine_torque(const ModelData *d, double we, double thr, double boost, double *Tdem_out,
                            double *bstar) {
    double rpm = we * RADS_TO_RPM;
    double Twot = wot_torque(d, rpm), Tf = friction_torque(d, rpm), Tna = R(na_fraction) * Twot;
    double Tdem = Tf + thr * (Twot - Tf);
    double Tavail = Tna + boost * (Twot - Tna);
    *Tdem_out = Tdem;
    *bstar = Twot - Tna > 1e-9 ? rt_clamp((Tdem - Tna) / (Twot - Tna), 0.0, 1.0) : 0.0;
    return Tdem < Tavail ? Tdem : Tavail;
}

static void substep(Instance *inst, double dt, double thr, double w_out, int upshifting) {
    ModelData *d = &inst->d;
    ModelState *S = &d->s;
    const double Je = R(engine_inertia);
    double rpm = S->we * RADS_TO_RPM, e, thr_idle, thr_eff, Tdem, bstar, Te, tau, Tp, Tt, wt, ratio, Tc = 0.0;
    int connected = S->gear != 0 && !d->b[B_dyno_mode];

    /* idle speed control (PI, anti-windup), acting through the throttle */
    e = R(idle_speed) - rpm;
    thr_idle = rt_clamp(R(idle_kp) * e + S->idle_int, 0.0, 0.6);
    if (thr_idle > 0.0 && thr_idle < 0.6) S->idle_int += dt * R(idle_ki) * e;
    if (e < -200.0) S->idle_int -= dt * 1.0;
    S->idle_int = rt_clamp(S->idle_int, 0.0, 0.6);
    thr_eff = thr > thr_idle ? thr : thr_idle;

    /* rev limiter (fuel cut with hysteresis) */
    if (rpm > R(rev_limit)) S->rev_cut = 1;
    else if (rpm < R(rev_limit) - 150.0) S->rev_cut = 0;

    Te = engine_torque(d, S->we, thr_eff, S->boost, &Tdem, &bstar);
    if (S->rev_cut) Te = friction_torque(d, rpm);
    if (upshifting && Te > 0.0) Te *= 1.0 - R(shift_torque_reduction);
    tau = R(tau_turbo) * (rpm < 2500.0 ? 2500.0 / (rpm > 500.0 ? rpm : 500.0) : 1.0);
    S->boost = rt_lag(S->boost, bstar, tau, dt);

    /* fuel from the BSFC map (zero in overrun cut-off and at the rev limiter) */
    if (thr_eff > 0.0 && !S->rev_cut) {
        double Tb = Te > 10.0 ? Te : 10.0;
        S->fuel_flow = R(bsfc_scale) * rt_interp2(BSFC_RPM, 6, BSFC_NM, 7, BSFC, rpm, Tb) * Tb * S->we / 3.6e6;
    } else {
        S->fuel_flow = 0.0;
    }
    S->fuel_used += dt * S->fuel_flow;

    if (d->b[B_dyno_mode]) {
        S->we = R(dyno_speed) * RPM_TO_RADS;
        S->Te = Te;
        S->Tt = 0.0;
        S->Tout = 0.0;
        S->wt = 0.0;
        S->ratio = 0.0;
        return;
    }

    ratio = current_ratio(d);
    wt = connected ? ratio * R(final_drive) * w_out : S->wt_free;
    converter(d, S->we, wt, &Tp, &Tt);

    /* lock-up clutch: capacity controlled for a small slip, torque in the direction of slip */
    {
        int eligible = S->gear >= d->i[I_lockup_min_gear] && S->shift_t <= 0.0 && connected &&
                       R(vehicle_speed) > R(lockup_min_speed) && S->selector == SEL_D;
        double target = R(lockup_slip) * RPM_TO_RADS, ws = S->we - wt;
        S->lu = eligible ? (S->lu + dt / 0.3 < 1.0 ? S->lu + dt / 0.3 : 1.0)
                         : (S->lu - dt / 0.1 > 0.0 ? S->lu - dt / 0.1 : 0.0);
        if (S->lu > 0.0) {
            double eslip = fabs(ws) - target;
            double cap = rt_clamp(fabs(Te - Tp) + 4.0 * eslip + S->lu_int, 0.0, R(lockup_max_torque));
            S->lu_int = rt_clamp(S->lu_int + dt * 20.0 * eslip, -R(lockup_max_torque), R(lockup_max_torque));
            Tc = S->lu * cap * tanh(ws / (target > 0.1 ? target : 0.1));
        } else {
            S->lu_int = 0.0;
        }
    }

    /* engine (with the converter pump) */
    S->we += dt * (Te - Tp - Tc) / Je;
    if (S->we < 0.0) S->we = 0.0;

    if (!connected) { /* free turbine */
        S->wt_free += dt * (Tt - 0.02 * S->wt_free) / R(turbine_inertia);
        S->Tout = 0.0;
    } else {
        double Tin = Tt + Tc;
        double eta = Tin * wt >= 0.0 ? R(efficiency) : 1.0 / R(efficiency);
        S->engage = S->engage + dt / R(shift_time) < 1.0 ? S->engage + dt / R(shift_time) : 1.0;
        S->Tout = S->engage * Tin * ratio * R(final_drive) * eta;
        S->wt_free = wt;
    }
    S->Te = Te;
    S->Tt = Tt + Tc;
    S->wt = wt;
    S->ratio = ratio;
}

static void write_outputs(ModelData *d) {
    ModelState *S = &d->s;
    double Trl = 0.5 * S->Tout, Trr = 0.5 * S->Tout;
    if (S->selector == SEL_P && !d->b[B_dyno_mode]) { /* park lock on the output shaft */
        double c = R(park_damping), Tm = R(park_max_torque);
        Trl += rt_clamp(-c * R(omega_rl), -Tm, Tm);
        Trr += rt_clamp(-c * R(omega_rr), -Tm, Tm);
    }
    R(drive_torque_fl) = 0.0;
    R(drive_torque_fr) = 0.0;
    R(drive_torque_rl) = Trl;
    R(drive_torque_rr) = Trr;
    {
        /* rotating inertia behind the differential, reflected to each wheel: half of the
         * carrier-side inertia (exact when both wheels turn at the same speed) */
        double ifd = R(final_drive), ig = d->b[B_dyno_mode] ? 0.0 : S->ratio;
        double J = 0.5 * (R(turbine_inertia) * ig * ig * ifd * ifd + R(output_inertia) * ifd * ifd);
        R(driveline_inertia_rl) = J;
        R(driveline_inertia_rr) = J;
    }
    R(engine_speed) = S->we * RADS_TO_RPM;
    R(engine_torque) = S->Te;
    R(turbine_speed) = S->wt * RADS_TO_RPM;
    R(converter_torque) = S->Tt;
    R(lockup) = S->lu;
    R(boost) = S->boost;
    R(fuel_flow) = S->fuel_flow;
    R(fuel_used) = S->fuel_used;
    d->i[I_gear] = S->gear;
    d->b[B_shifting] = S->shift_t > 0.0 ? fmi2True : fmi2False;
}

static int check_parameters(Instance *inst) {
    static const int positive[] = {R_engine_inertia, R_turbine_inertia, R_idle_speed, R_rev_limit, R_tc_k_stall,
                                   R_gear_ratio_1, R_gear_ratio_2, R_gear_ratio_3, R_gear_ratio_4, R_gear_ratio_5,
                                   R_gear_ratio_6, R_gear_ratio_R, R_final_drive, R_wheel_radius, R_shift_time};
    ModelData *d = &inst->d;
    int bad = 0, k;
    for (k = 0; k < (int)(sizeof positive / sizeof positive[0]); k++) bad |= fmu_check_positive(inst, positive[k]);
    for (k = 0; k < N_WOT; k++) bad |= fmu_check_range(inst, R_wot_torque_800 + k, 0.0, 5000.0);
    bad |= fmu_check_range(inst, R_efficiency, 0.01, 1.0);
    bad |= fmu_check_range(inst, R_na_fraction, 0.0, 1.0);
    bad |= fmu_check_range(inst, R_tc_tr_stall, 1.0, 5.0);
    bad |= fmu_check_range(inst, R_tc_coupling_sr, 0.1, 0.99);
    bad |= fmu_check_range(inst, R_shift_torque_reduction, 0.0, 1.0);
    bad |= fmu_check_range(inst, R_tau_turbo, 0.0, 10.0);
    bad |= fmu_check_range(inst, R_v0, 0.0, 100.0);
    if (!bad && R(rev_limit) <= R(idle_speed) + 500.0) {
        fmu_log(inst, fmi2Error, "logStatusError", "rev_limit = %g rpm must be well above idle_speed = %g rpm",
                R(rev_limit), R(idle_speed));
        bad = 1;
    }
    for (k = 1; k <= 5 && !bad; k++) {
        if (!(down_speed(d, k + 1, 0.0) < up_speed(d, k, 0.0)) || !(down_speed(d, k + 1, 1.0) < up_speed(d, k, 1.0))) {
            fmu_log(inst, fmi2Error, "logStatusError",
                    "shift schedule: the %d->%d downshift line must lie below the %d->%d upshift line", k + 1, k, k,
                    k + 1);
            bad = 1;
        }
        if (k < 5 && !(d->r[R_gear_ratio_1 + k] < d->r[R_gear_ratio_1 + k - 1])) {
            fmu_log(inst, fmi2Error, "logStatusError", "gear ratios must decrease from gear 1 to gear 6");
            bad = 1;
        }
    }
    return bad;
}

int model_initialize(Instance *inst) {
    ModelData *d = &inst->d;
    ModelState *S = &d->s;
    double thr, Tdem, bstar, v_kmh;
    int sel;
    if (check_parameters(inst)) return 1;
    memset(S, 0, sizeof *S);
    thr = rt_clamp(R(throttle), 0.0, 1.0);
    sel = d->i[I_gear_selector];
    if (sel < SEL_P || sel > SEL_D) sel = SEL_N;
    S->selector = sel;
    S->engage = 1.0;
    S->since_shift = R(min_gear_hold);
    v_kmh = R(v0) * 3.6;
    S->gear = sel == SEL_D ? select_gear_for_speed(d, v_kmh, thr) : (sel == SEL_R ? -1 : 0);
    S->gear_from = S->gear;
    S->we = R(engine_speed0) * RPM_TO_RADS;
    R(vehicle_speed) = R(v0);
    if (d->b[B_dyno_mode]) {
        S->we = R(dyno_speed) * RPM_TO_RADS;
    } else if (S->gear != 0 && R(v0) > 0.0) {
        double wt = gear_ratio(d, S->gear) * R(final_drive) * R(v0) / R(wheel_radius);
        S->wt = S->wt_free = wt;
        if (wt > S->we) S->we = wt;
        if (S->gear >= d->i[I_lockup_min_gear] && R(v0) > R(lockup_min_speed) && sel == SEL_D) S->lu = 1.0;
    } else {
        S->wt_free = S->we;
    }
    S->Te = engine_torque(d, S->we, thr, 1.0, &Tdem, &bstar);
    S->boost = bstar; /* turbo at its steady state for the initial throttle */
    S->Te = engine_torque(d, S->we, thr, S->boost, &Tdem, &bstar);
    S->ratio = gear_ratio(d, S->gear);
    write_outputs(d);
    return 0;
}

int model_do_step(Instance *inst, double t, double h) {
    ModelData *d = &inst->d;
    ModelState *S = &d->s;
    double thr = rt_clamp(R(throttle), 0.0, 1.0);
    double w_out = 0.5 * (R(omega_rl) + R(omega_rr));
    double v = w_out * R(wheel_radius);
    int n = (int)ceil(h / 0.0005 - 1e-9), k, upshifting;
    (void)t;
    if (n < 1) n = 1;
    R(vehicle_speed) = v;
    transmission_logic(inst, thr, v * 3.6, h);
    upshifting = S->shift_t > 0.0 && S->gear > S->gear_from && S->gear_from > 0;
    /* traction control acts on the engine's torque request, not on the shift schedule */
    for (k = 0; k < n; k++)
        substep(inst, h / n, thr * (1.0 - rt_clamp(R(torque_reduction), 0.0, 1.0)), w_out, upshifting);
    write_outputs(d);
    return 0;
}
