/* chassis FMU: 14-DOF passenger car with Magic Formula 5.2 tyres.
 *
 * Degrees of freedom: planar body motion (x, y, yaw) of the whole vehicle mass, heave,
 * roll and pitch of the sprung mass, vertical travel and spin of each wheel (14 DOF),
 * plus first-order transient slip (relaxation length) per tyre and direction.
 * Small-angle kinematics for roll and pitch. Integration: fixed substeps of
 * semi-implicit (symplectic) Euler; relaxation states with an implicit decay; brake and
 * rolling-resistance torques as Coulomb friction on the wheel (no sign chatter).
 * Axes: ISO 8855 (x forward, y left, z up); tyre forces in the ISO sign convention.
 * See README.md for the equations and limits.
 */
#include <math.h>
#include <string.h>

#include "model.h"
#include "rtutil.h"

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

#define R(name) (d->r[R_##name])
#define T(name) (pr[R_##name])
#define FL 0
#define FR 1
#define RL 2
#define RR 3

#define SIGMA_MIN 0.005 /* shortest relaxation length [m] */

static double sgn(double x) { return x >= 0.0 ? 1.0 : -1.0; }
static double clamp(double x, double lo, double hi) { return x < lo ? lo : (x > hi ? hi : x); }

/* ------------------------------------------------------------------ Magic Formula 5.2 */

typedef struct {
    double Fx, Fy, Mz; /* combined-slip forces and aligning moment */
    double sig_k, sig_a; /* relaxation lengths */
} TyreOut;

/* Steady-state MF 5.2 forces for load Fz, longitudinal slip kappa, slip angle alpha,
 * inclination gamma; mu scales LMUX/LMUY (road friction). */
static void mf52(const double *pr, double Fz, double kappa, double alpha, double gamma, double mu, TyreOut *o) {
    const double eps = 1e-6;
    const double Fz0 = T(FNOMIN) * T(LFZO);
    const double R0 = T(UNLOADED_RADIUS);
    double Fzc, dfz, lmux, lmuy;
    double gx, SHx, kx, Cx, mux, Dx, Ex, Kx, Bx, SVx, Fx0;
    double gy, SHy, ay, Cy, muy, Dy, Ey, xk, Ky, By, SVy, Fy0;
    double Bxa, Cxa, Exa, SHxa, as, Gxa0, Gxa, Fx;
    double Byk, Cyk, Eyk, SHyk, ksy, Gyk0, Gyk, DVyk, SVyk, Fy;
    double gz, SHt, at, Bt, Ct, Dt, Et, SHf, ar, Br, Dr, k2, at_eq, ar_eq, cosa, t, Mzr, s;
    double arg;

    if (!(Fz > 0.0)) {
        o->Fx = o->Fy = o->Mz = 0.0;
        o->sig_k = o->sig_a = SIGMA_MIN;
        return;
    }
    Fzc = Fz < T(FZMAX) ? Fz : T(FZMAX);
    dfz = (Fzc - Fz0) / Fz0;
    kappa = clamp(kappa, T(KPUMIN), T(KPUMAX));
    alpha = clamp(alpha, T(ALPMIN), T(ALPMAX));
    gamma = clamp(gamma, T(CAMMIN), T(CAMMAX));
    lmux = T(LMUX) * mu;
    lmuy = T(LMUY) * mu;

    /* longitudinal, pure slip */
    gx = gamma * T(LGAX);
    SHx = (T(PHX1) + T(PHX2) * dfz) * T(LHX);
    kx = kappa + SHx;
    Cx = T(PCX1) * T(LCX);
    mux = (T(PDX1) + T(PDX2) * dfz) * (1.0 - T(PDX3) * gx * gx) * lmux;
    Dx = mux * Fzc;
    Ex = (T(PEX1) + T(PEX2) * dfz + T(PEX3) * dfz * dfz) * (1.0 - T(PEX4) * sgn(kx)) * T(LEX);
    if (Ex > 1.0) Ex = 1.0;
    Kx = Fzc * (T(PKX1) + T(PKX2) * dfz) * exp(T(PKX3) * dfz) * T(LKX);
    Bx = Kx / (Cx * Dx + eps);
    SVx = Fzc * (T(PVX1) + T(PVX2) * dfz) * T(LVX) * lmux;
    arg = Bx * kx;
    Fx0 = Dx * sin(Cx * atan(arg - Ex * (arg - atan(arg)))) + SVx;

    /* lateral, pure slip */
    gy = gamma * T(LGAY);
    SHy = (T(PHY1) + T(PHY2) * dfz) * T(LHY) + T(PHY3) * gy;
    ay = alpha + SHy;
    Cy = T(PCY1) * T(LCY);
    muy = (T(PDY1) + T(PDY2) * dfz) * (1.0 - T(PDY3) * gy * gy) * lmuy;
    Dy = muy * Fzc;
    Ey = (T(PEY1) + T(PEY2) * dfz) * (1.0 - (T(PEY3) + T(PEY4) * gy) * sgn(ay)) * T(LEY);
    if (Ey > 1.0) Ey = 1.0;
    xk = Fzc / (T(PKY2) * Fz0);
    Ky = T(PKY1) * Fz0 * (2.0 * xk / (1.0 + xk * xk)) * (1.0 - T(PKY3) * fabs(gy)) * T(LKY);
    By = Ky / (Cy * Dy + eps);
    SVy = Fzc * ((T(PVY1) + T(PVY2) * dfz) * T(LVY) + (T(PVY3) + T(PVY4) * dfz) * gy) * lmuy;
    arg = By * ay;
    Fy0 = Dy * sin(Cy * atan(arg - Ey * (arg - atan(arg)))) + SVy;

    /* combined slip: longitudinal */
    Bxa = T(RBX1) / sqrt(1.0 + T(RBX2) * T(RBX2) * kappa * kappa) * T(LXAL);
    Cxa = T(RCX1);
    Exa = T(REX1) + T(REX2) * dfz;
    if (Exa > 1.0) Exa = 1.0;
    SHxa = T(RHX1);
    as = alpha + SHxa;
    arg = Bxa * SHxa;
    Gxa0 = cos(Cxa * atan(arg - Exa * (arg - atan(arg))));
    arg = Bxa * as;
    Gxa = cos(Cxa * atan(arg - Exa * (arg - atan(arg)))) / (fabs(Gxa0) > eps ? Gxa0 : eps);
    Fx = Gxa * Fx0;

    /* combined slip: lateral */
    Byk = T(RBY1) / sqrt(1.0 + T(RBY2) * T(RBY2) * (alpha - T(RBY3)) * (alpha - T(RBY3))) * T(LYKA);
    Cyk = T(RCY1);
    Eyk = T(REY1) + T(REY2) * dfz;
    if (Eyk > 1.0) Eyk = 1.0;
    SHyk = T(RHY1) + T(RHY2) * dfz;
    ksy = kappa + SHyk;
    arg = Byk * SHyk;
    Gyk0 = cos(Cyk * atan(arg - Eyk * (arg - atan(arg))));
    arg = Byk * ksy;
    Gyk = cos(Cyk * atan(arg - Eyk * (arg - atan(arg)))) / (fabs(Gyk0) > eps ? Gyk0 : eps);
    DVyk = muy * Fzc * (T(RVY1) + T(RVY2) * dfz + T(RVY3) * gamma) / sqrt(1.0 + T(RVY4) * T(RVY4) * alpha * alpha);
    SVyk = (DVyk != 0.0) ? DVyk * sin(T(RVY5) * atan(T(RVY6) * kappa)) * T(LVYKA) : 0.0;
    Fy = Gyk * Fy0 + SVyk;

    /* aligning moment (combined slip via equivalent slip angles) */
    gz = gamma * T(LGAZ);
    SHt = T(QHZ1) + T(QHZ2) * dfz + (T(QHZ3) + T(QHZ4) * dfz) * gz;
    at = alpha + SHt;
    Bt = (T(QBZ1) + T(QBZ2) * dfz + T(QBZ3) * dfz * dfz) * (1.0 + T(QBZ4) * gz + T(QBZ5) * fabs(gz)) * T(LKY) / T(LMUY);
    Ct = T(QCZ1);
    Dt = Fzc * (T(QDZ1) + T(QDZ2) * dfz) * (1.0 + T(QDZ3) * gz + T(QDZ4) * gz * gz) * (R0 / Fz0) * T(LTR);
    Et = (T(QEZ1) + T(QEZ2) * dfz + T(QEZ3) * dfz * dfz);
    if (T(QEZ4) != 0.0 || T(QEZ5) != 0.0)
        Et *= 1.0 + (T(QEZ4) + T(QEZ5) * gz) * (2.0 / M_PI) * atan(Bt * Ct * at);
    if (Et > 1.0) Et = 1.0;
    SHf = SHy + (fabs(Ky) > eps ? SVy / Ky : 0.0);
    ar = alpha + SHf;
    Br = T(QBZ9) * T(LKY) / T(LMUY) + T(QBZ10) * By * Cy;
    Dr = Fzc * ((T(QDZ6) + T(QDZ7) * dfz) * T(LRES) + (T(QDZ8) + T(QDZ9) * dfz) * gz) * R0 * lmuy;
    k2 = (fabs(Ky) > eps) ? (Kx / Ky) * (Kx / Ky) * kappa * kappa : 0.0;
    at_eq = sqrt(at * at + k2) * sgn(at);
    ar_eq = sqrt(ar * ar + k2) * sgn(ar);
    cosa = cos(alpha);
    arg = Bt * at_eq;
    t = Dt * cos(Ct * atan(arg - Et * (arg - atan(arg)))) * cosa;
    Mzr = (Dr != 0.0) ? Dr / sqrt(1.0 + Br * Br * ar_eq * ar_eq) * cosa : 0.0;
    s = (T(SSZ1) + T(SSZ2) * (Fy / Fz0) + (T(SSZ3) + T(SSZ4) * dfz) * gz) * R0 * T(LS);

    o->Fx = Fx;
    o->Fy = Fy;
    o->Mz = -t * (Fy - SVyk) + Mzr + s * Fx;

    /* relaxation lengths (MF 5.2), shortened in proportion to the secant slip stiffness
     * Fx0/(Kx*kappa) so that the carcass deflection sigma*kappa stays at the physical
     * F/k_carcass when the tyre slides (a linear relaxation length would store a
     * deflection of sigma at lock-up and spring the stopped car back by that much) */
    o->sig_k = Fzc * (T(PTX1) + T(PTX2) * dfz) * exp(-T(PTX3) * dfz) * (R0 / Fz0) * T(LSGKP);
    xk = Fzc / (T(PTY2) * Fz0);
    o->sig_a = T(PTY1) * (2.0 * xk / (1.0 + xk * xk)) * (1.0 - T(PKY3) * fabs(gy)) * R0 * T(LFZO) * T(LSGAL);
    if (fabs(kx) > 1e-4 && Kx > eps) o->sig_k *= clamp(fabs((Fx0 - SVx) / (Kx * kx)), 0.0, 1.0);
    if (fabs(ay) > 1e-4 && fabs(Ky) > eps) o->sig_a *= clamp(fabs((Fy0 - SVy) / (Ky * ay)), 0.0, 1.0);
    if (o->sig_k < SIGMA_MIN) o->sig_k = SIGMA_MIN;
    if (o->sig_a < SIGMA_MIN) o->sig_a = SIGMA_MIN;
}

/* effective rolling radius (MF 5.2) */
static double rolling_radius(const double *pr, double Fz) {
    const double Fz0 = T(FNOMIN) * T(LFZO);
    const double Cz = T(VERTICAL_STIFFNESS);
    double fn = Fz > 0.0 ? Fz / Fz0 : 0.0;
    return T(UNLOADED_RADIUS) - (Fz0 / Cz) * (T(DREFF) * atan(T(BREFF) * fn) + T(FREFF) * fn);
}

/* ------------------------------------------------------------------ vehicle model */

#define ROAD_POINTS (R_road_z_left_00 - R_road_x_00)

/* road height under wheel i at the wheel's global X (left or right track by its side) */
static double road_height(const ModelData *d, const ModelState *S, int i) {
    double xg = S->X + S->xw[i] * cos(S->psi) - S->yw[i] * sin(S->psi);
    const double *xs = &d->r[R_road_x_00];
    return rt_interp1(xs, &d->r[S->yw[i] > 0.0 ? R_road_z_left_00 : R_road_z_right_00], ROAD_POINTS, xg);
}

typedef struct {
    double road[4], gam[4];
    double Fsus[4], s[4], Fz[4], Fxw[4], Fyw[4], Mz[4], Fxb[4], Fyb[4], Tfric[4], Re[4];
    double sk[4], sa[4];
    double udot, vdot, rdot, wdot, pdot, qdot, wudot[4];
    double ax, ay, rack_force;
} Forces;

static void wheel_velocity(const ModelState *S, const double *delta, int i, double *vcx, double *vcy) {
    double vx = S->u - S->r * S->yw[i];
    double vy = S->v + S->r * S->xw[i];
    double c = cos(delta[i]), sn = sin(delta[i]);
    *vcx = vx * c + vy * sn;
    *vcy = -vx * sn + vy * c;
}

static void eval_forces(const ModelData *d, const double *delta, Forces *f) {
    const double *pr = d->r;
    const ModelState *S = &d->s;
    const int damp = d->b[B_damping_enabled] ? 1 : 0;
    const double g = R(g), ms = R(m_sprung), mu_road = R(mu) > 0.0 ? R(mu) : 0.0;
    const double Cz = T(VERTICAL_STIFFNESS), R0 = T(UNLOADED_RADIUS);
    const double ct = damp ? T(VERTICAL_DAMPING) : 0.0;
    const double vxlow = T(VXLOW);
    const double kbs = R(k_bump_stop), gap_b = R(bump_stop_travel), gap_r = R(rebound_stop_travel);
    const double L = R(lf) + R(lr);
    const double h = R(h_cg);
    double sdot[4], darb, Fx_sum = 0.0, Fy_sum = 0.0, Mz_sum = 0.0, Fyf, Fyr, Fxtot, drag, vabs;
    double mom_roll = 0.0, mom_pitch = 0.0, F_heave = 0.0, link[4], Mk = 0.0;
    int i;

    /* suspension: compression s (wheel up relative to body) and its rate */
    for (i = 0; i < 4; i++) {
        double zc = S->z - R(h_cg) + S->yw[i] * S->phi - S->xw[i] * S->theta;
        double wc = S->w + S->yw[i] * S->p - S->xw[i] * S->q;
        double F, c;
        f->s[i] = (S->zu[i] - S->zu0[i]) - zc;
        sdot[i] = S->wu[i] - wc;
        F = S->F0[i] + S->ks[i] * f->s[i];
        c = sdot[i] > 0.0 ? S->cb[i] : S->cr[i];
        if (damp) F += c * sdot[i];
        if (f->s[i] > gap_b) F += kbs * (f->s[i] - gap_b);
        if (f->s[i] < -gap_r) F -= kbs * (-gap_r - f->s[i]);
        f->Fsus[i] = F;
    }
    darb = R(k_arb_f) * (f->s[FL] - f->s[FR]);
    f->Fsus[FL] += darb;
    f->Fsus[FR] -= darb;
    darb = R(k_arb_r) * (f->s[RL] - f->s[RR]);
    f->Fsus[RL] += darb;
    f->Fsus[RR] -= darb;

    /* tyres */
    for (i = 0; i < 4; i++) {
        double zr = road_height(d, S, i), rho = R0 - (S->zu[i] - zr), Fz = 0.0, vcx, vcy, vsx, klow = 0.0, alpha;
        double gam, fade = 0.0, mu_w = d->r[R_mu_fl + i];
        TyreOut to;
        f->road[i] = zr;
        if (rho > 0.0) {
            Fz = Cz * rho - ct * S->wu[i];
            if (Fz < 0.0) Fz = 0.0;
        }
        f->Fz[i] = Fz;
        f->Re[i] = rolling_radius(pr, Fz);
        wheel_velocity(S, delta, i, &vcx, &vcy);
        vsx = vcx - f->Re[i] * S->om[i];
        alpha = atan(S->tana[i]);
        if (fabs(vcx) < vxlow) fade = 0.5 * (1.0 + cos(M_PI * fabs(vcx) / vxlow));
        /* inclination (ISO: positive top to the right, like positive roll): the wheel
         * follows the body's roll by the suspension's roll-camber ratio. Camber thrust
         * needs a rolling tyre: it fades out below VXLOW (no side force at standstill) */
        gam = (i < 2 ? R(roll_camber_f) : R(roll_camber_r)) * S->phi;
        f->gam[i] = gam;
        mf52(pr, Fz, S->kap[i], alpha, gam * (1.0 - fade), mu_road * (mu_w > 0.0 ? mu_w : 0.0), &to);
        if (damp && Fz > 0.0)
            klow = R(tyre_low_speed_damping) * fade * (Fz / (T(FNOMIN) * T(LFZO)));
        f->Fxw[i] = to.Fx - klow * vsx;
        f->Fyw[i] = to.Fy - klow * vcy;
        f->Mz[i] = to.Mz;
        f->sk[i] = to.sig_k;
        f->sa[i] = to.sig_a;
        {
            double vr = vcx / T(LONGVL);
            double My = R0 * Fz * (T(QSY1) + T(QSY2) * f->Fxw[i] / (T(FNOMIN) * T(LFZO)) + T(QSY3) * fabs(vr) +
                                   T(QSY4) * vr * vr * vr * vr) * T(LMY);
            double Tb = d->r[R_brake_torque_fl + i];
            f->Tfric[i] = (My > 0.0 ? My : 0.0) + (Tb > 0.0 ? Tb : 0.0);
        }
        {
            double c = cos(delta[i]), sn = sin(delta[i]);
            f->Fxb[i] = f->Fxw[i] * c - f->Fyw[i] * sn;
            f->Fyb[i] = f->Fxw[i] * sn + f->Fyw[i] * c;
        }
        Fx_sum += f->Fxb[i];
        Fy_sum += f->Fyb[i];
        Mz_sum += S->xw[i] * f->Fyb[i] - S->yw[i] * f->Fxb[i] + f->Mz[i];
    }

    /* planar motion of the whole vehicle */
    vabs = sqrt(S->u * S->u + S->v * S->v);
    drag = 0.5 * R(rho_air) * R(cd) * R(frontal_area) * vabs * S->u;
    Fxtot = Fx_sum - drag;
    f->ax = Fxtot / S->mtot;
    f->ay = Fy_sum / S->mtot;
    f->udot = f->ax + S->v * S->r;
    f->vdot = f->ay - S->u * S->r;
    f->rdot = Mz_sum / R(Izz);

    /* sprung mass: heave, roll, pitch */
    Fyf = f->Fyb[FL] + f->Fyb[FR];
    Fyr = f->Fyb[RL] + f->Fyb[RR];
    for (i = 0; i < 4; i++) {
        F_heave += f->Fsus[i];
        mom_roll += S->yw[i] * f->Fsus[i];
        mom_pitch -= S->xw[i] * f->Fsus[i];
    }
    mom_roll += (h - R(h_rc_f)) * Fyf + (h - R(h_rc_r)) * Fyr + ms * g * (h - S->h_rc_cg) * S->phi;
    mom_pitch += -(h - R(h_pc)) * Fx_sum + ms * g * (h - R(h_pc)) * S->theta;
    f->wdot = F_heave / ms - g;
    f->pdot = mom_roll / R(Ixx);
    f->qdot = mom_pitch / R(Iyy);

    /* wheels, vertical: tyre, suspension, gravity, geometric load transfer through the links */
    link[FL] = Fyf * R(h_rc_f) / R(track_f) + R(h_pc) * Fx_sum / (2.0 * L);
    link[FR] = -Fyf * R(h_rc_f) / R(track_f) + R(h_pc) * Fx_sum / (2.0 * L);
    link[RL] = Fyr * R(h_rc_r) / R(track_r) - R(h_pc) * Fx_sum / (2.0 * L);
    link[RR] = -Fyr * R(h_rc_r) / R(track_r) - R(h_pc) * Fx_sum / (2.0 * L);
    for (i = 0; i < 4; i++) f->wudot[i] = (f->Fz[i] - f->Fsus[i] + link[i]) / S->mu_m[i] - g;

    /* steering: moment about the kingpins, as a force on the rack */
    for (i = 0; i < 2; i++) Mk += f->Mz[i] - R(caster_trail) * f->Fyw[i];
    f->rack_force = Mk / R(steering_arm);
}

static double energy(const ModelData *d, const Forces *f) {
    const double *pr = d->r;
    const ModelState *S = &d->s;
    const double g = R(g), ms = R(m_sprung), h = R(h_cg), R0 = T(UNLOADED_RADIUS);
    const double kbs = R(k_bump_stop), gap_b = R(bump_stop_travel), gap_r = R(rebound_stop_travel);
    double E, ds;
    int i;
    E = 0.5 * S->mtot * (S->u * S->u + S->v * S->v) + 0.5 * R(Izz) * S->r * S->r;
    E += 0.5 * ms * S->w * S->w + 0.5 * R(Ixx) * S->p * S->p + 0.5 * R(Iyy) * S->q * S->q;
    E += ms * g * S->z;
    E -= 0.5 * ms * g * (h - S->h_rc_cg) * S->phi * S->phi + 0.5 * ms * g * (h - R(h_pc)) * S->theta * S->theta;
    for (i = 0; i < 4; i++) {
        double rho = R0 - (S->zu[i] - f->road[i]);
        double Iw = S->Iw[i] + (i >= RL ? clamp(d->r[R_driveline_inertia_rl + i - RL], 0.0, 1e3) : 0.0);
        E += 0.5 * S->mu_m[i] * S->wu[i] * S->wu[i] + 0.5 * Iw * S->om[i] * S->om[i];
        E += S->mu_m[i] * g * S->zu[i];
        E += S->F0[i] * f->s[i] + 0.5 * S->ks[i] * f->s[i] * f->s[i];
        if (f->s[i] > gap_b) E += 0.5 * kbs * (f->s[i] - gap_b) * (f->s[i] - gap_b);
        if (f->s[i] < -gap_r) E += 0.5 * kbs * (-gap_r - f->s[i]) * (-gap_r - f->s[i]);
        if (rho > 0.0) E += 0.5 * T(VERTICAL_STIFFNESS) * rho * rho;
    }
    ds = f->s[FL] - f->s[FR];
    E += 0.5 * R(k_arb_f) * ds * ds;
    ds = f->s[RL] - f->s[RR];
    E += 0.5 * R(k_arb_r) * ds * ds;
    return E;
}

static void write_outputs(ModelData *d, const Forces *f) {
    ModelState *S = &d->s;
    static const int om_idx[4] = {R_omega_fl, R_omega_fr, R_omega_rl, R_omega_rr};
    int i;
    R(x) = S->X;
    R(y) = S->Y;
    R(z) = S->z;
    R(psi) = S->psi;
    R(vx) = S->u;
    R(vy) = S->v;
    R(vz) = S->w;
    R(speed) = sqrt(S->u * S->u + S->v * S->v);
    R(ax) = f->ax;
    R(ay) = f->ay;
    R(yaw_rate) = S->r;
    R(roll) = S->phi;
    R(pitch) = S->theta;
    R(roll_rate) = S->p;
    R(pitch_rate) = S->q;
    R(beta) = atan2(S->v, fabs(S->u) > 1e-3 ? fabs(S->u) : 1e-3);
    R(distance) = S->dist;
    {
        /* body corners in plan view (yaw only) */
        static const double sx[4] = {1.0, 1.0, -1.0, -1.0}, sy[4] = {1.0, -1.0, 1.0, -1.0};
        double c = cos(S->psi), sn = sin(S->psi);
        for (i = 0; i < 4; i++) {
            double bx = sx[i] > 0.0 ? R(lf) + R(front_overhang) : -(R(lr) + R(rear_overhang));
            double by = 0.5 * sy[i] * R(body_width);
            d->r[R_corner_x_fl + 2 * i] = S->X + bx * c - by * sn;
            d->r[R_corner_y_fl + 2 * i] = S->Y + bx * sn + by * c;
        }
    }
    for (i = 0; i < 4; i++) {
        d->r[om_idx[i]] = S->om[i];
        d->r[R_kappa_fl + i] = S->kap[i];
        d->r[R_alpha_fl + i] = atan(S->tana[i]);
        d->r[R_Fx_fl + i] = f->Fxw[i];
        d->r[R_Fy_fl + i] = f->Fyw[i];
        d->r[R_Fz_fl + i] = f->Fz[i];
        d->r[R_Mz_fl + i] = f->Mz[i];
        d->r[R_susp_travel_fl + i] = f->s[i];
        d->r[R_gamma_fl + i] = f->gam[i];
        d->r[R_road_z_fl + i] = f->road[i];
    }
    R(rack_force) = f->rack_force;
    R(energy) = energy(d, f);
}

/* road-wheel angles: steering inputs plus roll steer and compliance steer. The compliance
 * acts on the tyre forces of the last evaluation (the carcass relaxation lags them anyway):
 * lateral force steers the front wheels out of the turn and the rear wheels into it, and
 * the moment about the kingpin (aligning moment minus caster trail * Fy) turns the front
 * wheels against the held rack. */
static void read_delta(const ModelData *d, double *delta) {
    const ModelState *S = &d->s;
    double phi = S->phi;
    int i;
    delta[FL] = d->r[R_delta_fl] - R(roll_steer_f) * phi;
    delta[FR] = d->r[R_delta_fr] - R(roll_steer_f) * phi;
    delta[RL] = R(roll_steer_r) * phi;
    delta[RR] = R(roll_steer_r) * phi;
    for (i = 0; i < 2; i++)
        delta[i] += -R(compliance_steer_f) * S->Fy[i] + R(kingpin_compliance) * (S->Mz[i] - R(caster_trail) * S->Fy[i]);
    for (i = 2; i < 4; i++) delta[i] += R(compliance_steer_r) * S->Fy[i];
}

/* one substep of semi-implicit Euler */
static void substep(ModelData *d, double dt) {
    ModelState *S = &d->s;
    const double *pr = d->r;
    double delta[4], c, sn;
    Forces f;
    int i;
    read_delta(d, delta);
    eval_forces(d, delta, &f);

    /* velocities */
    S->u += dt * f.udot;
    S->v += dt * f.vdot;
    S->r += dt * f.rdot;
    S->w += dt * f.wdot;
    S->p += dt * f.pdot;
    S->q += dt * f.qdot;
    for (i = 0; i < 4; i++) {
        double Td = d->r[R_drive_torque_fl + i];
        double wf, dw;
        S->wu[i] += dt * f.wudot[i];
        double Iw = S->Iw[i] + (i >= RL ? clamp(d->r[R_driveline_inertia_rl + i - RL], 0.0, 1e3) : 0.0);
        /* lever arm of Fx = the effective rolling radius Re that defines the slip
         * (vsx = vcx - Re*omega): the tyre then takes T*omega from the wheel and gives
         * Fx*vcx to the vehicle, the difference Fx*(Re*omega - vcx) = -Fx*vsx being the
         * slip power (>= 0: dissipated or stored in the carcass), never a gain */
        wf = S->om[i] + dt * (Td - f.Re[i] * f.Fxw[i]) / Iw;
        dw = dt * f.Tfric[i] / Iw;
        S->om[i] = fabs(wf) <= dw ? 0.0 : wf - (wf > 0.0 ? dw : -dw);
    }

    /* positions, with the new velocities */
    c = cos(S->psi);
    sn = sin(S->psi);
    S->X += dt * (S->u * c - S->v * sn);
    S->Y += dt * (S->u * sn + S->v * c);
    S->psi += dt * S->r;
    S->z += dt * S->w;
    S->phi += dt * S->p;
    S->theta += dt * S->q;
    for (i = 0; i < 4; i++) S->zu[i] += dt * S->wu[i];
    S->dist += dt * sqrt(S->u * S->u + S->v * S->v);

    /* transient slip (relaxation length), implicit in the decay term */
    for (i = 0; i < 4; i++) {
        double vcx, vcy, vsx, ak;
        wheel_velocity(S, delta, i, &vcx, &vcy);
        vsx = vcx - f.Re[i] * S->om[i];
        ak = dt * fabs(vcx);
        S->kap[i] = clamp((S->kap[i] - dt * vsx / f.sk[i]) / (1.0 + ak / f.sk[i]), T(KPUMIN), T(KPUMAX));
        S->tana[i] = clamp((S->tana[i] + dt * vcy / f.sa[i]) / (1.0 + ak / f.sa[i]), -20.0, 20.0);
    }

    for (i = 0; i < 4; i++) {
        S->Fx[i] = f.Fxw[i];
        S->Fy[i] = f.Fyw[i];
        S->Fz[i] = f.Fz[i];
        S->Mz[i] = f.Mz[i];
    }
    S->ax = f.ax;
    S->ay = f.ay;
    S->rack_force = f.rack_force;
}

/* ------------------------------------------------------------------ FMI entry points */

static int check_parameters(Instance *inst) {
    static const int positive[] = {
        R_m_sprung, R_m_unsprung_f, R_m_unsprung_r, R_Ixx, R_Iyy, R_Izz, R_lf, R_lr, R_track_f, R_track_r,
        R_h_cg, R_I_wheel_f, R_I_wheel_r, R_steering_arm, R_g, R_max_substep, R_FNOMIN, R_UNLOADED_RADIUS,
        R_VERTICAL_STIFFNESS, R_LONGVL, R_VXLOW, R_LFZO, R_PKY2, R_PTY2, R_PCX1, R_PCY1, R_PKX1, R_LMUY,
        R_FZMAX};
    static const int nonneg[] = {
        R_k_spring_f, R_k_spring_r, R_c_bump_f, R_c_rebound_f, R_c_bump_r, R_c_rebound_r, R_k_arb_f, R_k_arb_r,
        R_bump_stop_travel, R_rebound_stop_travel, R_k_bump_stop, R_rho_air, R_cd, R_frontal_area,
        R_tyre_low_speed_damping, R_VERTICAL_DAMPING, R_PDX1, R_PDY1, R_mu, R_compliance_steer_f,
        R_compliance_steer_r, R_kingpin_compliance, R_mu_fl, R_mu_fr, R_mu_rl, R_mu_rr, R_body_width,
        R_front_overhang, R_rear_overhang};
    ModelData *d = &inst->d;
    int bad = 0;
    size_t k;
    for (k = 0; k < sizeof positive / sizeof positive[0]; k++) bad |= fmu_check_positive(inst, positive[k]);
    for (k = 0; k < sizeof nonneg / sizeof nonneg[0]; k++) bad |= fmu_check_range(inst, nonneg[k], 0.0, 1e12);
    bad |= fmu_check_range(inst, R_max_substep, 1e-6, 0.002);
    bad |= fmu_check_range(inst, R_h_rc_f, -1.0, R(h_cg));
    bad |= fmu_check_range(inst, R_h_rc_r, -1.0, R(h_cg));
    bad |= fmu_check_range(inst, R_h_pc, -1.0, R(h_cg));
    if (!(d->r[R_PKY1] < 0.0)) {
        fmu_log(inst, fmi2Error, "logStatusError",
                "PKY1 = %g: the tyre file must use the ISO sign convention (negative cornering stiffness)",
                d->r[R_PKY1]);
        bad = 1;
    }
    if (!(R(KPUMIN) < R(KPUMAX)) || !(R(ALPMIN) < R(ALPMAX)) || !(R(CAMMIN) <= R(CAMMAX)) || !(R(FZMIN) < R(FZMAX))) {
        fmu_log(inst, fmi2Error, "logStatusError", "tyre ranges: each *MIN must be below its *MAX");
        bad = 1;
    }
    for (k = 1; k < ROAD_POINTS; k++)
        if (!(d->r[R_road_x_00 + k] > d->r[R_road_x_00 + k - 1])) {
            fmu_log(inst, fmi2Error, "logStatusError",
                    "road_x_%02d = %g: the road profile's breakpoints must increase (road_x_%02d = %g)", (int)k,
                    d->r[R_road_x_00 + k], (int)k - 1, d->r[R_road_x_00 + k - 1]);
            bad = 1;
            break;
        }
    if (d->i[I_FITTYP] != 6)
        fmu_log(inst, fmi2Warning, "logStatusWarning",
                "FITTYP = %d: only the MF 5.2 (FITTYP 6) coefficients are evaluated", (int)d->i[I_FITTYP]);
    if (!bad) {
        /* static tyre deflection must be a small part of the radius */
        double Fmax = 9.81 * (R(m_sprung) * 0.5 + R(m_unsprung_f) + R(m_unsprung_r));
        if (Fmax / R(VERTICAL_STIFFNESS) > 0.3 * R(UNLOADED_RADIUS)) {
            fmu_log(inst, fmi2Error, "logStatusError",
                    "VERTICAL_STIFFNESS = %g N/m is too low for this vehicle mass (static deflection above 30%% of the radius)",
                    R(VERTICAL_STIFFNESS));
            bad = 1;
        }
    }
    return bad;
}

int model_initialize(Instance *inst) {
    ModelData *d = &inst->d;
    ModelState *S = &d->s;
    const double *pr = d->r;
    double L, g, ms, delta[4];
    Forces f;
    int i;
    if (check_parameters(inst)) return 1;
    memset(S, 0, sizeof *S);
    L = R(lf) + R(lr);
    g = R(g);
    ms = R(m_sprung);
    S->xw[FL] = S->xw[FR] = R(lf);
    S->xw[RL] = S->xw[RR] = -R(lr);
    S->yw[FL] = 0.5 * R(track_f);
    S->yw[FR] = -0.5 * R(track_f);
    S->yw[RL] = 0.5 * R(track_r);
    S->yw[RR] = -0.5 * R(track_r);
    for (i = 0; i < 4; i++) {
        int front = i < 2;
        S->mu_m[i] = front ? R(m_unsprung_f) : R(m_unsprung_r);
        S->Iw[i] = front ? R(I_wheel_f) : R(I_wheel_r);
        S->ks[i] = front ? R(k_spring_f) : R(k_spring_r);
        S->cb[i] = front ? R(c_bump_f) : R(c_bump_r);
        S->cr[i] = front ? R(c_rebound_f) : R(c_rebound_r);
        S->F0[i] = ms * g * (front ? R(lr) : R(lf)) / (2.0 * L);
        S->zu0[i] = T(UNLOADED_RADIUS) - (S->F0[i] + S->mu_m[i] * g) / T(VERTICAL_STIFFNESS);
        S->zu[i] = S->zu0[i];
    }
    S->mtot = ms + 2.0 * R(m_unsprung_f) + 2.0 * R(m_unsprung_r);
    S->h_rc_cg = R(h_rc_f) + (R(h_rc_r) - R(h_rc_f)) * R(lf) / L;
    S->X = R(x0);
    S->Y = R(y0);
    S->psi = R(psi0);
    S->u = R(vx0);
    S->z = R(h_cg) + R(heave0);
    S->phi = R(roll0);
    S->theta = R(pitch0);
    for (i = 0; i < 4; i++) {
        /* the static equilibrium is the flat-road one: the profile must be level at the start */
        static const char *names[4] = {"fl", "fr", "rl", "rr"};
        double zr = road_height(d, S, i);
        if (fabs(zr) > 1e-4) {
            const double *xs = &d->r[R_road_x_00];
            double xg = S->X + S->xw[i] * cos(S->psi) - S->yw[i] * sin(S->psi);
            int k = 0;
            const char *side = S->yw[i] > 0.0 ? "left" : "right";
            while (k < ROAD_POINTS - 2 && xg > xs[k + 1]) k++;
            fmu_log(inst, fmi2Error, "logStatusError",
                    "road_z_%s_%02d/road_z_%s_%02d: the road is %g m high under wheel %s at its start X = %g m; "
                    "the static equilibrium is the level one: make the profile 0 there",
                    side, k, side, k + 1, zr, names[i], xg);
            return 1;
        }
    }
    for (i = 0; i < 4; i++) S->om[i] = S->u / rolling_radius(pr, S->F0[i] + S->mu_m[i] * g);
    read_delta(d, delta);
    eval_forces(d, delta, &f);
    for (i = 0; i < 4; i++) {
        S->Fx[i] = f.Fxw[i];
        S->Fy[i] = f.Fyw[i];
        S->Fz[i] = f.Fz[i];
        S->Mz[i] = f.Mz[i];
    }
    write_outputs(d, &f);
    return 0;
}

int model_do_step(Instance *inst, double t, double h) {
    ModelData *d = &inst->d;
    int n = (int)ceil(h / R(max_substep) - 1e-9), k;
    double dt, delta[4];
    Forces f;
    (void)t;
    if (n < 1) n = 1;
    dt = h / n;
    for (k = 0; k < n; k++) substep(d, dt);
    /* the roll and pitch model is small-angle: a car rolling over (e.g. sliding sideways
     * on dry asphalt with its trailing wheels lifted) leaves it, say so instead of diverging */
    if (fabs(d->s.phi) > 0.35 || fabs(d->s.theta) > 0.35) {
        fmu_log(inst, fmi2Error, "logStatusError",
                "t=%.6f: body roll %.3f rad, pitch %.3f rad: beyond the small-angle model (wheel lift-off or "
                "rollover); the run is outside the chassis' validity", t + h, d->s.phi, d->s.theta);
        return 1;
    }
    /* outputs: forces at the end-of-step state */
    read_delta(d, delta);
    eval_forces(d, delta, &f);
    write_outputs(d, &f);
    return 0;
}
