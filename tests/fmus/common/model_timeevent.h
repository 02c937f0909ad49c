/* TimeEvent: x' = u before t_switch, x' = -u from t_switch on (a time event, announced
 * through nextEventTime); at the time event t_stop the FMU asks to terminate the
 * simulation; the first completedIntegratorStep at or after step_event_at asks for event
 * mode (a step event), which step_events counts. Model Exchange only.
 * VRs: time=0, u=1 input, x=2 state, der(x)=3, t_switch=4, t_stop=5, step_event_at=6;
 * Integers switched=7, step_events=8. */
#ifndef ME_IDENTIFIER /* TimeEvent3 includes this file with its own identity */
#define ME_IDENTIFIER "TimeEvent"
#define ME_GUID "{6c7a1b62-2f0e-4c3a-9b8e-bb0a11ce0003}"
#endif
#define ME_NR 7
#define ME_NI 2
#define ME_NX 1
#define ME_NZ 0
static const int ME_STATE_VR[ME_NX] = {2};
#include "tf_me2.h"

static void me_start(MeInst *m) {
    m->r[1] = 1.0;
    m->r[4] = 0.35;
    m->r[5] = 1e300;
    m->r[6] = 1e300;
}
static void me_next_time(MeInst *m) {
    double next = m->i[0] ? m->r[5] : (m->r[4] < m->r[5] ? m->r[4] : m->r[5]);
    m->next_time = next < 1e299 ? next : INFINITY;
}
static void me_initialize(MeInst *m) {
    m->r[2] = 0.0;
    m->i[0] = m->r[0] >= m->r[4];
    m->i[1] = 0;
    me_next_time(m);
}
static void me_derivatives(MeInst *m, double *dx) { dx[0] = m->i[0] ? -m->r[1] : m->r[1]; }
static void me_indicators(MeInst *m, double *z) { (void)m; (void)z; }
static void me_outputs(MeInst *m) { m->r[3] = m->i[0] ? -m->r[1] : m->r[1]; }
static void me_event(MeInst *m, fmi2EventInfo *ev) {
    if (!m->i[0] && m->r[0] >= m->r[4]) m->i[0] = 1;
    if (m->pending_step_event) {
        m->pending_step_event = 0;
        m->i[1] += 1;
    }
    if (m->r[0] >= m->r[5]) ev->terminateSimulation = fmi2True;
    me_next_time(m);
}
static int me_step_event(MeInst *m) {
    if (m->r[0] >= m->r[6] && m->i[1] == 0 && !m->pending_step_event) {
        m->pending_step_event = 1;
        return 1;
    }
    return 0;
}
