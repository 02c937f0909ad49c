/* VanDerPol: x0' = x1, x1' = mu (1 - x0^2) x1 - x0 (Model Exchange only, no events).
 * VRs: time=0, x0=1, der(x0)=2, x1=3, der(x1)=4, mu=5. */
#define ME_IDENTIFIER "VanDerPol"
#define ME_GUID "{6c7a1b62-2f0e-4c3a-9b8e-bb0a11ce0002}"
#define ME_NR 6
#define ME_NI 0
#define ME_NX 2
#define ME_NZ 0
static const int ME_STATE_VR[ME_NX] = {1, 3};
#include "tf_me2.h"

static void me_start(MeInst *m) {
    m->r[1] = 2.0;
    m->r[3] = 0.0;
    m->r[5] = 1.0;
}
static void me_initialize(MeInst *m) { (void)m; }
static void me_derivatives(MeInst *m, double *dx) {
    double x0 = m->r[1], x1 = m->r[3];
    dx[0] = x1;
    dx[1] = m->r[5] * (1.0 - x0 * x0) * x1 - x0;
}
static void me_indicators(MeInst *m, double *z) { (void)m; (void)z; }
static void me_outputs(MeInst *m) {
    double dx[2];
    me_derivatives(m, dx);
    m->r[2] = dx[0];
    m->r[4] = dx[1];
}
static void me_event(MeInst *m, fmi2EventInfo *ev) { (void)m; (void)ev; }
static int me_step_event(MeInst *m) { (void)m; return 0; }
