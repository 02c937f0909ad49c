/* driver FMU: open-loop pass-through, or pure-pursuit path following with PI speed control.
 * See README.md. */
#include <math.h>
#include <string.h>

#include "model.h"
#include "rtutil.h"

#define R(name) (d->r[R_##name])

enum { PATH_LINE = 0, PATH_CIRCLE = 1, PATH_DLC = 2 };

/* lane-change centre line (ISO 3888-1 double lane change, ISO 3888-2 obstacle avoidance):
 * entry lane at 0 (section 1), half-cosine change-over (section 2) to the side lane at
 * dlc_offset (section 3), half-cosine change-back (section 4) to the exit lane at
 * dlc_exit_offset (section 5 onwards) */
static double dlc_y(const ModelData *d, double x) {
    double s = x - R(dlc_start), off = R(dlc_offset), ex = R(dlc_exit_offset);
    double s1 = R(dlc_len_1), s2 = s1 + R(dlc_len_2), s3 = s2 + R(dlc_len_3), s4 = s3 + R(dlc_len_4);
    if (s <= s1) return 0.0;
    if (s < s2) return off * 0.5 * (1.0 - cos(M_PI * (s - s1) / (s2 - s1)));
    if (s <= s3) return off;
    if (s < s4) return ex + (off - ex) * 0.5 * (1.0 + cos(M_PI * (s - s3) / (s4 - s3)));
    return ex;
}

static double line_y(const ModelData *d, double x) {
    return d->i[I_path] == PATH_DLC ? dlc_y(d, x) : R(path_offset);
}

/* preview (goal) point at distance ld ahead on the path; path error of the vehicle */
static void preview(const ModelData *d, double X, double Y, double ld, double *gx, double *gy, double *err) {
    if (d->i[I_path] == PATH_CIRCLE) {
        double Rc = R(path_radius), th = atan2(X, Rc - Y), tg = th + ld / Rc;
        *gx = Rc * sin(tg);
        *gy = Rc - Rc * cos(tg);
        *err = Rc - sqrt(X * X + (Y - Rc) * (Y - Rc));
    } else {
        double xg = X + ld, dy;
        int k;
        for (k = 0; k < 3; k++) {
            dy = line_y(d, xg) - Y;
            xg = X + sqrt(fmax(ld * ld - dy * dy, 0.25 * ld * ld));
        }
        *gx = xg;
        *gy = line_y(d, xg);
        *err = Y - line_y(d, X);
    }
}

static double pursuit_command(ModelData *d) {
    ModelState *S = &d->s;
    double X = R(x), Y = R(y), psi = R(psi), v = fabs(R(vx));
    double ld = fmax(R(preview_min), R(preview_time) * v), gx, gy, err, dx, dy, xl, yl, eta, delta;
    preview(d, X, Y, ld, &gx, &gy, &err);
    dx = gx - X;
    dy = gy - Y;
    xl = cos(psi) * dx + sin(psi) * dy;
    yl = -sin(psi) * dx + cos(psi) * dy;
    eta = atan2(yl, xl);
    /* pure pursuit: the arc through the goal point; the steer it needs on this car is
     * (L + K*v^2)*curvature, the driver's learned understeer K as a feed-forward gain */
    delta = atan(2.0 * R(wheelbase) * sin(eta) / hypot(dx, dy)) * (1.0 + R(understeer_comp) * v * v / R(wheelbase));
    S->gx = gx;
    S->gy = gy;
    S->err = err;
    return rt_clamp(R(steering_ratio) * delta, -R(steer_max), R(steer_max));
}

static void write_outputs(ModelData *d, double thr, double brake) {
    ModelState *S = &d->s;
    R(throttle) = rt_clamp(thr, 0.0, 1.0);
    R(brake_pedal_force) = brake > 0.0 ? brake : 0.0;
    R(steering_wheel_angle) = S->sw;
    R(path_error) = S->err;
    R(target_speed) = fmax(0.0, R(target_speed0) + R(target_accel) * S->time);
    R(path_x) = S->gx;
    R(path_y) = S->gy;
}

static void speed_control(ModelData *d, double h, double *thr, double *brake) {
    ModelState *S = &d->s;
    double vref = fmax(0.0, R(target_speed0) + R(target_accel) * S->time), e = vref - R(vx), u;
    *brake = 0.0;
    u = R(speed_kp) * e + S->speed_int;
    if (e < -0.5) { /* clearly too fast: lift off and brake */
        *brake = rt_clamp(R(brake_gain) * (-e - 0.5), 0.0, R(brake_max));
        S->speed_int = fmax(0.0, S->speed_int - h * 0.5);
        *thr = 0.0;
        return;
    }
    if ((u > 0.0 && u < 1.0) || (u >= 1.0 && e < 0.0) || (u <= 0.0 && e > 0.0))
        S->speed_int = rt_clamp(S->speed_int + h * R(speed_ki) * e, 0.0, 1.0);
    *thr = rt_clamp(u, 0.0, 1.0);
}

int model_initialize(Instance *inst) {
    static const int positive[] = {R_wheelbase, R_steering_ratio, R_steer_max, R_steer_rate_max, R_path_radius, R_dlc_len_2, R_dlc_len_4};
    ModelData *d = &inst->d;
    ModelState *S = &d->s;
    double thr = R(throttle_in), brake = R(brake_in);
    int bad = 0, k;
    for (k = 0; k < (int)(sizeof positive / sizeof positive[0]); k++) bad |= fmu_check_positive(inst, positive[k]);
    bad |= fmu_check_range(inst, R_preview_time, 0.0, 10.0);
    bad |= fmu_check_range(inst, R_driver_lag, 0.0, 2.0);
    if (d->i[I_path] < 0 || d->i[I_path] > 2) {
        fmu_log(inst, fmi2Error, "logStatusError", "path = %d: use 0 (line), 1 (circle) or 2 (lane change)",
                (int)d->i[I_path]);
        bad = 1;
    }
    if (bad) return 1;
    memset(S, 0, sizeof *S);
    S->sw = d->i[I_steer_mode] ? pursuit_command(d) : R(steering_in);
    if (d->i[I_speed_mode]) {
        /* start the integral at the throttle that holds the speed (aero + rolling, rough) */
        S->speed_int = rt_clamp(0.0003 * R(vx) * R(vx), 0.0, 0.5);
        speed_control(d, 0.0, &thr, &brake);
    }
    write_outputs(d, thr, brake);
    return 0;
}

int model_do_step(Instance *inst, double t, double h) {
    ModelData *d = &inst->d;
    ModelState *S = &d->s;
    double thr = R(throttle_in), brake = R(brake_in), cmd;
    (void)t;
    S->time += h;
    if (d->i[I_steer_mode]) {
        double step;
        cmd = pursuit_command(d);
        cmd = R(driver_lag) > 0.0 ? S->sw + (cmd - S->sw) * (1.0 - exp(-h / R(driver_lag))) : cmd;
        step = rt_clamp(cmd - S->sw, -R(steer_rate_max) * h, R(steer_rate_max) * h);
        S->sw += step;
    } else {
        S->sw = R(steering_in);
        S->err = 0.0;
    }
    if (d->i[I_speed_mode]) speed_control(d, h, &thr, &brake);
    write_outputs(d, thr, brake);
    return 0;
}
