/* tf_me3.h - the FMI 3.0 Model Exchange functions of a test FMU (ME only), included by
 * tf_me2.h when ME_FMI3 is defined: the model hooks are the same (see tf_me2.h); the
 * model's discrete update fills an fmi2EventInfo-shaped record defined here. Integer
 * variables are Int32. FMU state, directional derivatives, clocks and the types the
 * models have no variables of return fmi3Error. */
#ifndef TF_ME3_H
#define TF_ME3_H

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3Functions.h"

typedef struct {
    int newDiscreteStatesNeeded, terminateSimulation, nominalsOfContinuousStatesChanged, valuesOfContinuousStatesChanged;
} fmi2EventInfo;
#define fmi2True 1
#define fmi2False 0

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
    double next_time;
    int pending_step_event;
    int terminate;
    fmi3InstanceEnvironment env;
    fmi3LogMessageCallback log;
};

static fmi3Status me_unsupported(fmi3Instance c, const char *fn) {
    MeInst *m = (MeInst *)c;
    char text[256];
    if (m && m->log) {
        snprintf(text, sizeof text, "%s: not supported by %s (a Model Exchange test FMU)", fn, ME_IDENTIFIER);
        m->log(m->env, fmi3Error, "logStatusError", text);
    }
    return fmi3Error;
}

const char *fmi3GetVersion(void) { return fmi3Version; }
fmi3Status fmi3SetDebugLogging(fmi3Instance c, fmi3Boolean on, size_t n, const fmi3String cats[]) {
    (void)c; (void)on; (void)n; (void)cats;
    return fmi3OK;
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String name, fmi3String token, fmi3String res, fmi3Boolean visible,
                                          fmi3Boolean logging, fmi3InstanceEnvironment env, fmi3LogMessageCallback log) {
    (void)name; (void)res; (void)visible; (void)logging;
    if (!token || strcmp(token, ME_GUID) != 0) {
        if (log) log(env, fmi3Error, "logStatusError", "fmi3InstantiateModelExchange: instantiationToken mismatch");
        return NULL;
    }
    MeInst *m = (MeInst *)calloc(1, sizeof(MeInst));
    if (!m) return NULL;
    m->env = env;
    m->log = log;
    m->next_time = INFINITY;
    me_start(m);
    return m;
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String name, fmi3String token, fmi3String res, fmi3Boolean visible,
                                         fmi3Boolean logging, fmi3Boolean em, fmi3Boolean er,
                                         const fmi3ValueReference rv[], size_t nrv, fmi3InstanceEnvironment env,
                                         fmi3LogMessageCallback log, fmi3IntermediateUpdateCallback iu) {
    (void)name; (void)token; (void)res; (void)visible; (void)logging; (void)em; (void)er; (void)rv; (void)nrv; (void)iu;
    if (log) log(env, fmi3Error, "logStatusError", "fmi3InstantiateCoSimulation: " ME_IDENTIFIER " is Model Exchange only");
    return NULL;
}

void fmi3FreeInstance(fmi3Instance c) { free(c); }

fmi3Status fmi3EnterInitializationMode(fmi3Instance c, fmi3Boolean tolDef, fmi3Float64 tol, fmi3Float64 t0,
                                       fmi3Boolean stopDef, fmi3Float64 stop) {
    MeInst *m = (MeInst *)c;
    (void)tolDef; (void)tol; (void)stopDef; (void)stop;
    m->r[0] = t0;
    m->mode = ME_INIT;
    return fmi3OK;
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance c) {
    MeInst *m = (MeInst *)c;
    me_initialize(m);
    m->mode = ME_EVENT;
    return fmi3OK;
}

fmi3Status fmi3EnterEventMode(fmi3Instance c) { ((MeInst *)c)->mode = ME_EVENT; return fmi3OK; }
fmi3Status fmi3Terminate(fmi3Instance c) { ((MeInst *)c)->mode = ME_TERMINATED; return fmi3OK; }
fmi3Status fmi3Reset(fmi3Instance c) {
    MeInst *m = (MeInst *)c;
    memset(m->r, 0, sizeof m->r);
    memset(m->i, 0, sizeof m->i);
    m->mode = ME_INSTANTIATED;
    m->next_time = INFINITY;
    me_start(m);
    return fmi3OK;
}

fmi3Status fmi3GetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3Float64 v[], size_t nv) {
    MeInst *m = (MeInst *)c;
    (void)nv;
    me_outputs(m);
    for (size_t k = 0; k < n; k++) {
        if (vr[k] >= ME_NR) return me_unsupported(c, "fmi3GetFloat64 of an unknown value reference");
        v[k] = m->r[vr[k]];
    }
    return fmi3OK;
}

fmi3Status fmi3SetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const fmi3Float64 v[], size_t nv) {
    MeInst *m = (MeInst *)c;
    (void)nv;
    for (size_t k = 0; k < n; k++) {
        if (vr[k] == 0 || vr[k] >= ME_NR) return me_unsupported(c, "fmi3SetFloat64 of time or an unknown value reference");
        m->r[vr[k]] = v[k];
    }
    return fmi3OK;
}

fmi3Status fmi3GetInt32(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3Int32 v[], size_t nv) {
    MeInst *m = (MeInst *)c;
    (void)nv;
    for (size_t k = 0; k < n; k++) {
        if (vr[k] < ME_NR || vr[k] >= ME_NR + ME_NI) return me_unsupported(c, "fmi3GetInt32 of an unknown value reference");
        v[k] = m->i[vr[k] - ME_NR];
    }
    return fmi3OK;
}

fmi3Status fmi3SetInt32(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const fmi3Int32 v[], size_t nv) {
    MeInst *m = (MeInst *)c;
    (void)nv;
    for (size_t k = 0; k < n; k++) {
        if (vr[k] < ME_NR || vr[k] >= ME_NR + ME_NI) return me_unsupported(c, "fmi3SetInt32 of an unknown value reference");
        m->i[vr[k] - ME_NR] = v[k];
    }
    return fmi3OK;
}

#define ME3_NO_TYPE(T, CT)                                                                                      \
    fmi3Status fmi3Get##T(fmi3Instance c, const fmi3ValueReference vr[], size_t n, CT v[], size_t nv) {          \
        (void)vr; (void)v; (void)nv;                                                                            \
        return n ? me_unsupported(c, "fmi3Get" #T) : fmi3OK;                                                    \
    }                                                                                                           \
    fmi3Status fmi3Set##T(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const CT v[], size_t nv) {    \
        (void)vr; (void)v; (void)nv;                                                                            \
        return n ? me_unsupported(c, "fmi3Set" #T) : fmi3OK;                                                    \
    }
ME3_NO_TYPE(Float32, fmi3Float32)
ME3_NO_TYPE(Int8, fmi3Int8)
ME3_NO_TYPE(UInt8, fmi3UInt8)
ME3_NO_TYPE(Int16, fmi3Int16)
ME3_NO_TYPE(UInt16, fmi3UInt16)
ME3_NO_TYPE(UInt32, fmi3UInt32)
ME3_NO_TYPE(Int64, fmi3Int64)
ME3_NO_TYPE(UInt64, fmi3UInt64)
ME3_NO_TYPE(Boolean, fmi3Boolean)
ME3_NO_TYPE(String, fmi3String)

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance c, fmi3Boolean *again, fmi3Boolean *terminate,
                                    fmi3Boolean *nominals, fmi3Boolean *values, fmi3Boolean *next_defined,
                                    fmi3Float64 *next_time) {
    MeInst *m = (MeInst *)c;
    fmi2EventInfo ev = {0, 0, 0, 0};
    me_event(m, &ev);
    *again = ev.newDiscreteStatesNeeded != 0;
    *terminate = ev.terminateSimulation != 0;
    *nominals = ev.nominalsOfContinuousStatesChanged != 0;
    *values = ev.valuesOfContinuousStatesChanged != 0;
    *next_defined = isfinite(m->next_time) ? fmi3True : fmi3False;
    *next_time = isfinite(m->next_time) ? m->next_time : 0.0;
    return fmi3OK;
}

fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance c) { ((MeInst *)c)->mode = ME_CONTINUOUS; return fmi3OK; }

fmi3Status fmi3CompletedIntegratorStep(fmi3Instance c, fmi3Boolean noSetPrior, fmi3Boolean *enter,
                                       fmi3Boolean *terminate) {
    (void)noSetPrior;
    *enter = me_step_event((MeInst *)c) ? fmi3True : fmi3False;
    *terminate = fmi3False;
    return fmi3OK;
}

fmi3Status fmi3SetTime(fmi3Instance c, fmi3Float64 t) { ((MeInst *)c)->r[0] = t; return fmi3OK; }

fmi3Status fmi3SetContinuousStates(fmi3Instance c, const fmi3Float64 x[], size_t nx) {
    MeInst *m = (MeInst *)c;
    if (nx != ME_NX) return me_unsupported(c, "fmi3SetContinuousStates with the wrong number of states");
    for (size_t k = 0; k < nx; k++) m->r[ME_STATE_VR[k]] = x[k];
    return fmi3OK;
}

fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance c, fmi3Float64 dx[], size_t nx) {
    if (nx != ME_NX) return me_unsupported(c, "fmi3GetContinuousStateDerivatives with the wrong number of states");
    me_derivatives((MeInst *)c, dx);
    return fmi3OK;
}

fmi3Status fmi3GetEventIndicators(fmi3Instance c, fmi3Float64 z[], size_t nz) {
    if (nz != ME_NZ) return me_unsupported(c, "fmi3GetEventIndicators with the wrong number of indicators");
    if (nz) me_indicators((MeInst *)c, z);
    return fmi3OK;
}

fmi3Status fmi3GetContinuousStates(fmi3Instance c, fmi3Float64 x[], size_t nx) {
    MeInst *m = (MeInst *)c;
    if (nx != ME_NX) return me_unsupported(c, "fmi3GetContinuousStates with the wrong number of states");
    for (size_t k = 0; k < nx; k++) x[k] = m->r[ME_STATE_VR[k]];
    return fmi3OK;
}

fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance c, fmi3Float64 x[], size_t nx) {
    (void)c;
    for (size_t k = 0; k < nx; k++) x[k] = 1.0;
    return fmi3OK;
}

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance c, size_t *n) { (void)c; *n = ME_NZ; return fmi3OK; }
fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance c, size_t *n) { (void)c; *n = ME_NX; return fmi3OK; }

#endif
