/* tf_me3.h - the FMI 3.0 Model Exchange functions of a test FMU (ME only), included by
 * tf_me2.h when ME_FMI3 is defined: the model hooks are the same (see tf_me2.h); the
 * model's discrete update fills an fmi2EventInfo-shaped record defined here; the
 * functions alike in both versions are in tf_me_core.h. Integer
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

#define ME_PREFIX fmi3
#define ME_STATUS fmi3Status
#define ME_OK fmi3OK
#define ME_INSTANCE fmi3Instance
#define ME_FLOAT fmi3Float64
#define ME_DERIVATIVES_NAME GetContinuousStateDerivatives
#define ME_CALLBACKS \
    fmi3InstanceEnvironment env; \
    fmi3LogMessageCallback log;
#include "tf_me_core.h" /* the hooks, the instance, the version-neutral functions */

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
    me_start_values(m);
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

fmi3Status fmi3EnterInitializationMode(fmi3Instance c, fmi3Boolean tolDef, fmi3Float64 tol, fmi3Float64 t0,
                                       fmi3Boolean stopDef, fmi3Float64 stop) {
    MeInst *m = (MeInst *)c;
    (void)tolDef; (void)tol; (void)stopDef; (void)stop;
    m->r[0] = t0;
    m->mode = ME_INIT;
    return fmi3OK;
}

fmi3Status fmi3GetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3Float64 v[], size_t nv) {
    (void)nv;
    if (!me_get_reals((MeInst *)c, vr, n, v)) return me_unsupported(c, "fmi3GetFloat64 of an unknown value reference");
    return fmi3OK;
}

fmi3Status fmi3SetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const fmi3Float64 v[], size_t nv) {
    (void)nv;
    if (!me_set_reals((MeInst *)c, vr, n, v)) return me_unsupported(c, "fmi3SetFloat64 of time or an unknown value reference");
    return fmi3OK;
}

fmi3Status fmi3GetInt32(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3Int32 v[], size_t nv) {
    (void)nv;
    if (!me_get_ints((MeInst *)c, vr, n, v)) return me_unsupported(c, "fmi3GetInt32 of an unknown value reference");
    return fmi3OK;
}

fmi3Status fmi3SetInt32(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const fmi3Int32 v[], size_t nv) {
    (void)nv;
    if (!me_set_ints((MeInst *)c, vr, n, v)) return me_unsupported(c, "fmi3SetInt32 of an unknown value reference");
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
    fmi2EventInfo ev;
    int defined;
    me_update_discrete_states((MeInst *)c, &ev, &defined, next_time);
    *again = ev.newDiscreteStatesNeeded != 0;
    *terminate = ev.terminateSimulation != 0;
    *nominals = ev.nominalsOfContinuousStatesChanged != 0;
    *values = ev.valuesOfContinuousStatesChanged != 0;
    *next_defined = defined ? fmi3True : fmi3False;
    return fmi3OK;
}

fmi3Status fmi3CompletedIntegratorStep(fmi3Instance c, fmi3Boolean noSetPrior, fmi3Boolean *enter,
                                       fmi3Boolean *terminate) {
    (void)noSetPrior;
    *enter = me_step_event((MeInst *)c) ? fmi3True : fmi3False;
    *terminate = fmi3False;
    return fmi3OK;
}

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance c, size_t *n) { (void)c; *n = ME_NZ; return fmi3OK; }
fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance c, size_t *n) { (void)c; *n = ME_NX; return fmi3OK; }

#endif
