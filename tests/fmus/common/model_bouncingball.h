/* BouncingBall: a ball dropped from h0 under gravity g, bouncing with restitution e
 * (Model Exchange only). States h, v; event indicator z = h; at an impact (h <= 0 while
 * falling) v becomes -e*v, h a tiny positive value (the ball is just above the floor
 * again, so the indicator leaves the z <= 0 domain), impacts counts and t_impact keeps the
 * impact's time. Analytic impact times: t_1 = sqrt(2 h0 / g), t_k+1 = t_k + 2 e^k t_1.
 * VRs: time=0, h=1, der(h)=2, v=3, der(v)=4, g=5, e=6, h0=7, t_impact=8; impacts=9 (Integer). */
#include <float.h>
#ifndef ME_IDENTIFIER /* BouncingBall3 includes this file with its own identity */
#define ME_IDENTIFIER "BouncingBall"
#define ME_GUID "{6c7a1b62-2f0e-4c3a-9b8e-bb0a11ce0001}"
#endif
#define ME_NR 9
#define ME_NI 1
#define ME_NX 2
#define ME_NZ 1
static const int ME_STATE_VR[ME_NX] = {1, 3};
#include "tf_me2.h"

static void me_start(MeInst *m) {
    m->r[5] = 9.81;
    m->r[6] = 0.7;
    m->r[7] = 1.0;
    m->r[1] = m->r[7];
}
static void me_initialize(MeInst *m) {
    m->r[1] = m->r[7];
    m->r[3] = 0.0;
    m->r[8] = 0.0;
    m->i[0] = 0;
}
static void me_derivatives(MeInst *m, double *dx) {
    dx[0] = m->r[3];
    dx[1] = -m->r[5];
}
static void me_indicators(MeInst *m, double *z) { z[0] = m->r[1]; }
static void me_outputs(MeInst *m) {
    m->r[2] = m->r[3];
    m->r[4] = -m->r[5];
}
static void me_event(MeInst *m, fmi2EventInfo *ev) {
    if (m->mode == ME_INIT) return;
    if (m->r[1] <= 0.0 && m->r[3] < 0.0) {
        m->r[1] = DBL_MIN;
        m->r[3] = -m->r[6] * m->r[3];
        m->r[8] = m->r[0];
        m->i[0] += 1;
        ev->valuesOfContinuousStatesChanged = fmi2True;
    }
}
static int me_step_event(MeInst *m) { (void)m; return 0; }
