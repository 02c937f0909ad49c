/* tf_me_core.h - the Model Exchange core that tf_me2.h (FMI 2.0) and tf_me3.h (FMI 3.0)
 * share: the model hooks, the instance, and every function whose body does not depend on
 * the FMI version. Included by those two headers only, after the FMI header and after
 * they define:
 *   ME_PREFIX             fmi2 / fmi3 (the exported functions are ME_PREFIX##Name)
 *   ME_STATUS, ME_OK      fmi2Status, fmi2OK / fmi3Status, fmi3OK
 *   ME_INSTANCE, ME_FLOAT fmi2Component, fmi2Real / fmi3Instance, fmi3Float64
 *   ME_DERIVATIVES_NAME   GetDerivatives / GetContinuousStateDerivatives
 *   ME_CALLBACKS          the struct members that hold the environment's logger
 *   fmi2EventInfo         (FMI 3 defines a record of that shape: the hooks fill it)
 * The including header defines me_unsupported(c, fn) (logs "fn: not supported", returns
 * an error), the instantiation and the functions whose signatures differ. */
#ifndef TF_ME_CORE_H
#define TF_ME_CORE_H

#include <math.h>
#include <string.h>

#define ME_CAT_(a, b) a##b
#define ME_CAT(a, b) ME_CAT_(a, b)
#define ME_API(name) ME_CAT(ME_PREFIX, name)
#define ME_STR_(x) #x
#define ME_STR(x) ME_STR_(x)
#define ME_NAME(name) ME_STR(ME_API(name)) /* "fmi2Name": the text of log messages */

typedef struct MeInst MeInst;
static void me_start(MeInst *m);
static void me_initialize(MeInst *m);
static void me_derivatives(MeInst *m, double *dx);
static void me_indicators(MeInst *m, double *z);
static void me_outputs(MeInst *m);
static void me_event(MeInst *m, fmi2EventInfo *ev);
static int me_step_event(MeInst *m);

enum { ME_INSTANTIATED, ME_INIT, ME_EVENT, ME_CONTINUOUS, ME_TERMINATED };

struct MeInst {
    double r[ME_NR];
    int i[ME_NI > 0 ? ME_NI : 1];
    int mode;
    double next_time; /* INFINITY: no time event */
    int pending_step_event;
    int terminate;
    ME_CALLBACKS
};

static ME_STATUS me_unsupported(ME_INSTANCE c, const char *fn);

/* The freshly instantiated (or reset) values: zeros, then the model's start values. */
static void me_start_values(MeInst *m) {
    memset(m->r, 0, sizeof m->r);
    memset(m->i, 0, sizeof m->i);
    m->mode = ME_INSTANTIATED;
    m->next_time = INFINITY;
    me_start(m);
}

/* Value access by VR (Reals 0..ME_NR-1, Integers ME_NR..ME_NR+ME_NI-1). Each returns 0 at
 * the first VR it refuses (the values before it are done), 1 when all were done. */
static int me_get_reals(MeInst *m, const unsigned int vr[], size_t n, double v[]) {
    me_outputs(m);
    for (size_t k = 0; k < n; k++) {
        if (vr[k] >= ME_NR) return 0;
        v[k] = m->r[vr[k]];
    }
    return 1;
}

static int me_set_reals(MeInst *m, const unsigned int vr[], size_t n, const double v[]) {
    for (size_t k = 0; k < n; k++) {
        if (vr[k] == 0 || vr[k] >= ME_NR) return 0; /* VR 0 is time: SetTime sets it */
        m->r[vr[k]] = v[k];
    }
    return 1;
}

static int me_get_ints(MeInst *m, const unsigned int vr[], size_t n, int v[]) {
    for (size_t k = 0; k < n; k++) {
        if (vr[k] < ME_NR || vr[k] >= ME_NR + ME_NI) return 0;
        v[k] = m->i[vr[k] - ME_NR];
    }
    return 1;
}

static int me_set_ints(MeInst *m, const unsigned int vr[], size_t n, const int v[]) {
    for (size_t k = 0; k < n; k++) {
        if (vr[k] < ME_NR || vr[k] >= ME_NR + ME_NI) return 0;
        m->i[vr[k] - ME_NR] = v[k];
    }
    return 1;
}

/* One event iteration: the model's discrete update, then the next time event. */
static void me_update_discrete_states(MeInst *m, fmi2EventInfo *ev, int *next_defined, double *next_time) {
    ev->newDiscreteStatesNeeded = fmi2False;
    ev->terminateSimulation = fmi2False;
    ev->nominalsOfContinuousStatesChanged = fmi2False;
    ev->valuesOfContinuousStatesChanged = fmi2False;
    me_event(m, ev);
    *next_defined = isfinite(m->next_time) ? 1 : 0;
    *next_time = isfinite(m->next_time) ? m->next_time : 0.0;
    if (ev->terminateSimulation) m->terminate = 1;
}

/* ---- the functions with the same signature in FMI 2.0 and 3.0 ------------------------ */

void ME_API(FreeInstance)(ME_INSTANCE c) { free(c); }

ME_STATUS ME_API(ExitInitializationMode)(ME_INSTANCE c) {
    MeInst *m = (MeInst *)c;
    me_initialize(m);
    m->mode = ME_EVENT;
    return ME_OK;
}

ME_STATUS ME_API(Terminate)(ME_INSTANCE c) { ((MeInst *)c)->mode = ME_TERMINATED; return ME_OK; }

ME_STATUS ME_API(Reset)(ME_INSTANCE c) {
    me_start_values((MeInst *)c);
    return ME_OK;
}

ME_STATUS ME_API(EnterEventMode)(ME_INSTANCE c) { ((MeInst *)c)->mode = ME_EVENT; return ME_OK; }

ME_STATUS ME_API(EnterContinuousTimeMode)(ME_INSTANCE c) { ((MeInst *)c)->mode = ME_CONTINUOUS; return ME_OK; }

ME_STATUS ME_API(SetTime)(ME_INSTANCE c, ME_FLOAT t) { ((MeInst *)c)->r[0] = t; return ME_OK; }

ME_STATUS ME_API(SetContinuousStates)(ME_INSTANCE c, const ME_FLOAT x[], size_t nx) {
    MeInst *m = (MeInst *)c;
    if (nx != ME_NX) return me_unsupported(c, ME_NAME(SetContinuousStates) " with the wrong number of states");
    for (size_t k = 0; k < nx; k++) m->r[ME_STATE_VR[k]] = x[k];
    return ME_OK;
}

ME_STATUS ME_API(ME_DERIVATIVES_NAME)(ME_INSTANCE c, ME_FLOAT dx[], size_t nx) {
    if (nx != ME_NX) return me_unsupported(c, ME_NAME(ME_DERIVATIVES_NAME) " with the wrong number of states");
    me_derivatives((MeInst *)c, dx);
    return ME_OK;
}

ME_STATUS ME_API(GetEventIndicators)(ME_INSTANCE c, ME_FLOAT z[], size_t nz) {
    if (nz != ME_NZ) return me_unsupported(c, ME_NAME(GetEventIndicators) " with the wrong number of indicators");
    if (nz) me_indicators((MeInst *)c, z);
    return ME_OK;
}

ME_STATUS ME_API(GetContinuousStates)(ME_INSTANCE c, ME_FLOAT x[], size_t nx) {
    MeInst *m = (MeInst *)c;
    if (nx != ME_NX) return me_unsupported(c, ME_NAME(GetContinuousStates) " with the wrong number of states");
    for (size_t k = 0; k < nx; k++) x[k] = m->r[ME_STATE_VR[k]];
    return ME_OK;
}

ME_STATUS ME_API(GetNominalsOfContinuousStates)(ME_INSTANCE c, ME_FLOAT x[], size_t nx) {
    (void)c;
    for (size_t k = 0; k < nx; k++) x[k] = 1.0;
    return ME_OK;
}

#endif
