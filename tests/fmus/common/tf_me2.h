/* tf_me2.h - the FMI 2.0 Model Exchange functions of a test FMU (ME only).
 *
 * A model source defines, then includes this header:
 *   ME_IDENTIFIER, ME_GUID      strings of the model description
 *   ME_NR, ME_NI                number of Real / Integer variables (Real VR 0 is time;
 *                               Integer VRs are numbered after the Reals: ME_NR .. ME_NR+ME_NI-1)
 *   ME_NX, ME_NZ                continuous states, event indicators
 *   static const int ME_STATE_VR[ME_NX]  the Real VR of each state (its derivative is computed)
 *   static void me_start(MeInst *m)                 start values into r[] / i[]
 *   static void me_initialize(MeInst *m)            at ExitInitializationMode (may set next_time)
 *   static void me_derivatives(MeInst *m, double *dx)
 *   static void me_indicators(MeInst *m, double *z)
 *   static void me_outputs(MeInst *m)               recompute outputs from states (before every get)
 *   static void me_event(MeInst *m, fmi2EventInfo *ev)  the discrete update of one event iteration
 *   static int  me_step_event(MeInst *m)            completedIntegratorStep: ask for event mode?
 *
 * The model hooks, the instance and the functions alike in FMI 2.0 and 3.0 are in
 * tf_me_core.h; this header adds the FMI 2.0 rest.
 * Only what the models need: no FMU state, no directional derivatives (those return
 * fmi2Error). With ME_FMI3 defined the same model builds as an FMI 3.0 Model Exchange FMU
 * (tf_me3.h; Integer VRs are Int32 there). Setting time-dependent values follows the FMI 2 state machine loosely:
 * states only in continuous-time mode, inputs and tunable parameters at any time.
 */
#ifdef ME_FMI3
#include "tf_me3.h" /* the same model hooks behind the FMI 3.0 Model Exchange functions */
#elif !defined(TF_ME2_H)
#define TF_ME2_H

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

#define ME_PREFIX fmi2
#define ME_STATUS fmi2Status
#define ME_OK fmi2OK
#define ME_INSTANCE fmi2Component
#define ME_FLOAT fmi2Real
#define ME_DERIVATIVES_NAME GetDerivatives
#define ME_CALLBACKS \
    fmi2CallbackFunctions cb; \
    char name[128];
#include "tf_me_core.h" /* the hooks, the instance, the version-neutral functions */

static void me_log(MeInst *m, fmi2Status st, const char *fmt, const char *fn) {
    if (m->cb.logger) m->cb.logger(m->cb.componentEnvironment, m->name, st, "logStatusError", fmt, fn, ME_IDENTIFIER);
}

static fmi2Status me_unsupported(fmi2Component c, const char *fn) {
    if (c) me_log((MeInst *)c, fmi2Error, "%s: not supported by %s (a Model Exchange test FMU)", fn);
    return fmi2Error;
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }
fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cats[]) {
    (void)c; (void)on; (void)n; (void)cats;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String res,
                              const fmi2CallbackFunctions *f, fmi2Boolean visible, fmi2Boolean logging) {
    (void)res; (void)visible; (void)logging;
    if (type != fmi2ModelExchange || !guid || strcmp(guid, ME_GUID) != 0) {
        if (f && f->logger)
            f->logger(f->componentEnvironment, name ? name : "", fmi2Error, "logStatusError",
                      "fmi2Instantiate: %s is a Model Exchange FMU with GUID %s (asked: type %d, GUID %s)",
                      ME_IDENTIFIER, ME_GUID, (int)type, guid ? guid : "(null)");
        return NULL;
    }
    MeInst *m = (MeInst *)calloc(1, sizeof(MeInst));
    if (!m) return NULL;
    if (f) m->cb = *f;
    snprintf(m->name, sizeof m->name, "%s", name ? name : "");
    me_start_values(m);
    return m;
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tolDef, fmi2Real tol, fmi2Real t0, fmi2Boolean stopDef,
                               fmi2Real stop) {
    (void)tolDef; (void)tol; (void)stopDef; (void)stop;
    ((MeInst *)c)->r[0] = t0;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) { ((MeInst *)c)->mode = ME_INIT; return fmi2OK; }

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[]) {
    if (!me_get_reals((MeInst *)c, vr, n, v)) return me_unsupported(c, "fmi2GetReal of an unknown value reference");
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[]) {
    if (!me_get_ints((MeInst *)c, vr, n, v)) return me_unsupported(c, "fmi2GetInteger of an unknown value reference");
    return fmi2OK;
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[]) {
    (void)vr; (void)v;
    return n ? me_unsupported(c, "fmi2GetBoolean") : fmi2OK;
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[]) {
    (void)vr; (void)v;
    return n ? me_unsupported(c, "fmi2GetString") : fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real v[]) {
    if (!me_set_reals((MeInst *)c, vr, n, v))
        return me_unsupported(c, "fmi2SetReal of time or an unknown value reference");
    return fmi2OK;
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[]) {
    if (!me_set_ints((MeInst *)c, vr, n, v)) return me_unsupported(c, "fmi2SetInteger of an unknown value reference");
    return fmi2OK;
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[]) {
    (void)vr; (void)v;
    return n ? me_unsupported(c, "fmi2SetBoolean") : fmi2OK;
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[]) {
    (void)vr; (void)v;
    return n ? me_unsupported(c, "fmi2SetString") : fmi2OK;
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) { (void)s; return me_unsupported(c, "fmi2GetFMUstate"); }
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) { (void)s; return me_unsupported(c, "fmi2SetFMUstate"); }
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) { (void)s; return me_unsupported(c, "fmi2FreeFMUstate"); }
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *n) {
    (void)s; (void)n;
    return me_unsupported(c, "fmi2SerializedFMUstateSize");
}
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n) {
    (void)s; (void)b; (void)n;
    return me_unsupported(c, "fmi2SerializeFMUstate");
}
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n, fmi2FMUstate *s) {
    (void)s; (void)b; (void)n;
    return me_unsupported(c, "fmi2DeSerializeFMUstate");
}
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                        const fmi2ValueReference z[], size_t nz, const fmi2Real dv[], fmi2Real dz[]) {
    (void)u; (void)nu; (void)z; (void)nz; (void)dv; (void)dz;
    return me_unsupported(c, "fmi2GetDirectionalDerivative");
}

/* ---- Model Exchange ------------------------------------------------------------------ */

fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *ev) {
    me_update_discrete_states((MeInst *)c, ev, &ev->nextEventTimeDefined, &ev->nextEventTime);
    return fmi2OK;
}

fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean noSetPrior, fmi2Boolean *enterEventMode,
                                       fmi2Boolean *terminateSimulation) {
    MeInst *m = (MeInst *)c;
    (void)noSetPrior;
    *enterEventMode = me_step_event(m) ? fmi2True : fmi2False;
    *terminateSimulation = fmi2False;
    return fmi2OK;
}

/* Co-Simulation functions: exported (a complete FMI 2 binary), not supported. */
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer o[],
                                       const fmi2Real v[]) {
    (void)vr; (void)n; (void)o; (void)v;
    return me_unsupported(c, "fmi2SetRealInputDerivatives");
}
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer o[],
                                        fmi2Real v[]) {
    (void)vr; (void)n; (void)o; (void)v;
    return me_unsupported(c, "fmi2GetRealOutputDerivatives");
}
fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean nsp) {
    (void)t; (void)h; (void)nsp;
    return me_unsupported(c, "fmi2DoStep");
}
fmi2Status fmi2CancelStep(fmi2Component c) { return me_unsupported(c, "fmi2CancelStep"); }
fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *v) { (void)s; (void)v; return me_unsupported(c, "fmi2GetStatus"); }
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *v) { (void)s; (void)v; return me_unsupported(c, "fmi2GetRealStatus"); }
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *v) { (void)s; (void)v; return me_unsupported(c, "fmi2GetIntegerStatus"); }
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *v) { (void)s; (void)v; return me_unsupported(c, "fmi2GetBooleanStatus"); }
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *v) { (void)s; (void)v; return me_unsupported(c, "fmi2GetStringStatus"); }

#endif
