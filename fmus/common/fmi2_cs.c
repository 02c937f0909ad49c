/* Generic FMI 2.0 co-simulation layer (see fmi2_cs.h). Compiled into every FMU
 * together with that FMU's model.h/model_vars.h. */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "model.h"

#define FMU_API_PREFIX "fmi2"
#include "fmu_core.h" /* the part the FMI 2 and FMI 3 layers share */

#define SER_MAGIC 0x52544353u /* "RTCS" */

static void *fmu_calloc(Instance *inst, size_t n, size_t size) {
    if (inst && inst->cb.allocateMemory) return inst->cb.allocateMemory(n, size);
    return calloc(n, size);
}

static void fmu_free(Instance *inst, void *p) {
    if (!p) return;
    if (inst && inst->cb.freeMemory) inst->cb.freeMemory(p);
    else free(p);
}

void fmu_log(Instance *inst, fmi2Status status, const char *category, const char *fmt, ...) {
    char buf[1024], msg[2048];
    va_list ap;
    size_t i, j;
    if (!inst || !inst->cb.logger) return;
    if (status == fmi2OK && !inst->logging_on) return;
    va_start(ap, fmt);
    vsnprintf(buf, sizeof buf, fmt, ap);
    va_end(ap);
    /* the message is passed as the format string (loggers that format it and loggers that
     * do not both show it right), so a literal percent sign is doubled */
    for (i = 0, j = 0; buf[i] && j < sizeof msg - 2; i++) {
        msg[j++] = buf[i];
        if (buf[i] == '%') msg[j++] = '%';
    }
    msg[j] = 0;
    inst->cb.logger(inst->cb.componentEnvironment, inst->name ? inst->name : MODEL_IDENTIFIER_STR,
                    status, category, msg);
}

/* ---------------------------------------------------------------- common functions */

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[]) {
    Instance *inst = (Instance *)c;
    (void)nCategories;
    (void)categories;
    if (!inst) return fmi2Error;
    inst->logging_on = loggingOn ? 1 : 0;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
    Instance tmp, *inst;
    size_t n;
    (void)fmuResourceLocation;
    (void)visible;
    memset(&tmp, 0, sizeof tmp);
    if (functions) tmp.cb = *functions;
    tmp.name = (char *)(instanceName ? instanceName : MODEL_IDENTIFIER_STR);
    tmp.logging_on = 1;
    if (fmuType != fmi2CoSimulation) {
        fmu_log(&tmp, fmi2Error, "logStatusError", "%s supports co-simulation only", MODEL_IDENTIFIER_STR);
        return NULL;
    }
    if (!fmuGUID || strcmp(fmuGUID, MODEL_GUID) != 0) {
        fmu_log(&tmp, fmi2Error, "logStatusError", "GUID %s does not match this binary (%s)",
                fmuGUID ? fmuGUID : "(null)", MODEL_GUID);
        return NULL;
    }
    inst = (Instance *)fmu_calloc(&tmp, 1, sizeof(Instance));
    if (!inst) return NULL;
    inst->cb = tmp.cb;
    n = strlen(tmp.name) + 1;
    inst->name = (char *)fmu_calloc(inst, n, 1);
    if (inst->name) memcpy(inst->name, tmp.name, n);
    inst->logging_on = loggingOn ? 1 : 0;
    reset_data(inst);
    inst->state = ST_INSTANTIATED;
    return inst;
}

void fmi2FreeInstance(fmi2Component c) {
    Instance *inst = (Instance *)c;
    fmi2CallbackFunctions cb;
    if (!inst) return;
    cb = inst->cb;
    if (cb.freeMemory) {
        cb.freeMemory(inst->name);
        cb.freeMemory(inst);
    } else {
        free(inst->name);
        free(inst);
    }
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    Instance *inst = (Instance *)c;
    (void)toleranceDefined;
    (void)tolerance;
    if (wrong_state(inst, "fmi2SetupExperiment", IN_INST)) return fmi2Error;
    inst->start_time = startTime;
    inst->stop_time = stopTime;
    inst->stop_time_defined = stopTimeDefined ? 1 : 0;
    inst->d.time = startTime;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    Instance *inst = (Instance *)c;
    if (wrong_state(inst, "fmi2EnterInitializationMode", IN_INST)) return fmi2Error;
    inst->state = ST_INITIALIZATION;
    inst->d.time = inst->start_time;
    inst->init_dirty = 1;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    Instance *inst = (Instance *)c;
    if (wrong_state(inst, "fmi2ExitInitializationMode", IN_INIT)) return fmi2Error;
    return exit_initialization(inst) ? fmi2Error : fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c) {
    Instance *inst = (Instance *)c;
    if (wrong_state(inst, "fmi2Terminate", IN_STEP | IN_ERR)) return fmi2Error;
    inst->state = ST_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c) {
    Instance *inst = (Instance *)c;
    if (!inst) return fmi2Error;
    reset_data(inst);
    inst->state = ST_INSTANTIATED;
    return fmi2OK;
}

/* ---------------------------------------------------------------- get / set */

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
    Instance *inst = (Instance *)c;
    size_t k;
    if (wrong_state(inst, "fmi2GetReal", IN_ANY)) return fmi2Error;
    if (nvr && refresh_outputs(inst)) return fmi2Error;
    for (k = 0; k < nvr; k++) {
        if (vr[k] >= N_REAL) {
            fmu_log(inst, fmi2Error, "logStatusError", "fmi2GetReal: no Real with value reference %u", vr[k]);
            return fmi2Error;
        }
        value[k] = inst->d.r[vr[k]];
    }
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[]) {
    Instance *inst = (Instance *)c;
    size_t k;
    if (wrong_state(inst, "fmi2GetInteger", IN_ANY)) return fmi2Error;
    if (nvr && refresh_outputs(inst)) return fmi2Error;
    for (k = 0; k < nvr; k++) {
        long idx = int_index(vr[k]);
        if (idx < 0) {
            fmu_log(inst, fmi2Error, "logStatusError", "fmi2GetInteger: no Integer with value reference %u", vr[k]);
            return fmi2Error;
        }
        value[k] = inst->d.i[idx];
    }
    return fmi2OK;
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[]) {
    Instance *inst = (Instance *)c;
    size_t k;
    if (wrong_state(inst, "fmi2GetBoolean", IN_ANY)) return fmi2Error;
    if (nvr && refresh_outputs(inst)) return fmi2Error;
    for (k = 0; k < nvr; k++) {
        long idx = bool_index(vr[k]);
        if (idx < 0) {
            fmu_log(inst, fmi2Error, "logStatusError", "fmi2GetBoolean: no Boolean with value reference %u", vr[k]);
            return fmi2Error;
        }
        value[k] = inst->d.b[idx];
    }
    return fmi2OK;
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[]) {
    Instance *inst = (Instance *)c;
    (void)vr;
    (void)value;
    if (!inst) return fmi2Error;
    if (nvr) {
        fmu_log(inst, fmi2Error, "logStatusError", "%s has no String variables", MODEL_IDENTIFIER_STR);
        return fmi2Error;
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[]) {
    Instance *inst = (Instance *)c;
    size_t k;
    if (wrong_state(inst, "fmi2SetReal", IN_INST | IN_INIT | IN_STEP)) return fmi2Error;
    for (k = 0; k < nvr; k++) {
        if (vr[k] >= N_REAL) {
            fmu_log(inst, fmi2Error, "logStatusError", "fmi2SetReal: no Real with value reference %u", vr[k]);
            return fmi2Error;
        }
        if (!may_set(inst, "fmi2SetReal", REAL_KIND[vr[k]], REAL_NAME[vr[k]])) return fmi2Error;
        inst->d.r[vr[k]] = value[k];
    }
    if (nvr) inst->init_dirty = 1;
    return fmi2OK;
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[]) {
    Instance *inst = (Instance *)c;
    size_t k;
    if (wrong_state(inst, "fmi2SetInteger", IN_INST | IN_INIT | IN_STEP)) return fmi2Error;
    for (k = 0; k < nvr; k++) {
        long idx = int_index(vr[k]);
        if (idx < 0) {
            fmu_log(inst, fmi2Error, "logStatusError", "fmi2SetInteger: no Integer with value reference %u", vr[k]);
            return fmi2Error;
        }
        if (!may_set(inst, "fmi2SetInteger", INTEGER_KIND[idx], INTEGER_NAME[idx])) return fmi2Error;
        inst->d.i[idx] = value[k];
    }
    if (nvr) inst->init_dirty = 1;
    return fmi2OK;
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[]) {
    Instance *inst = (Instance *)c;
    size_t k;
    if (wrong_state(inst, "fmi2SetBoolean", IN_INST | IN_INIT | IN_STEP)) return fmi2Error;
    for (k = 0; k < nvr; k++) {
        long idx = bool_index(vr[k]);
        if (idx < 0) {
            fmu_log(inst, fmi2Error, "logStatusError", "fmi2SetBoolean: no Boolean with value reference %u", vr[k]);
            return fmi2Error;
        }
        if (!may_set(inst, "fmi2SetBoolean", BOOLEAN_KIND[idx], BOOLEAN_NAME[idx])) return fmi2Error;
        inst->d.b[idx] = value[k] ? fmi2True : fmi2False;
    }
    if (nvr) inst->init_dirty = 1;
    return fmi2OK;
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[]) {
    return fmi2GetString(c, vr, nvr, (fmi2String *)value);
}

/* ---------------------------------------------------------------- FMU state */

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    Instance *inst = (Instance *)c;
    ModelData *snap;
    if (wrong_state(inst, "fmi2GetFMUstate", IN_INIT | IN_STEP | IN_TERM | IN_ERR)) return fmi2Error;
    if (!FMUstate) return fmi2Error;
    snap = (ModelData *)*FMUstate;
    if (!snap) {
        snap = (ModelData *)fmu_calloc(inst, 1, sizeof(ModelData));
        if (!snap) {
            fmu_log(inst, fmi2Error, "logStatusError", "fmi2GetFMUstate: out of memory");
            return fmi2Error;
        }
    }
    memcpy(snap, &inst->d, sizeof(ModelData));
    *FMUstate = snap;
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate) {
    Instance *inst = (Instance *)c;
    if (wrong_state(inst, "fmi2SetFMUstate", IN_INIT | IN_STEP | IN_TERM | IN_ERR)) return fmi2Error;
    if (!FMUstate) {
        fmu_log(inst, fmi2Error, "logStatusError", "fmi2SetFMUstate: null state");
        return fmi2Error;
    }
    restore_state(inst, FMUstate);
    return fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    Instance *inst = (Instance *)c;
    if (!inst || !FMUstate) return fmi2Error;
    fmu_free(inst, *FMUstate);
    *FMUstate = NULL;
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size) {
    (void)FMUstate;
    if (!c || !size) return fmi2Error;
    *size = SERIALIZED_STATE_BYTES;
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[], size_t size) {
    Instance *inst = (Instance *)c;
    if (!inst || !FMUstate) return fmi2Error;
    if (size < SERIALIZED_STATE_BYTES) {
        fmu_log(inst, fmi2Error, "logStatusError", "fmi2SerializeFMUstate: buffer too small");
        return fmi2Error;
    }
    serialize_state((unsigned char *)serializedState, SER_MAGIC, FMUstate);
    return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *FMUstate) {
    Instance *inst = (Instance *)c;
    ModelData *snap;
    if (!inst || !FMUstate) return fmi2Error;
    if (size != SERIALIZED_STATE_BYTES) {
        fmu_log(inst, fmi2Error, "logStatusError", "fmi2DeSerializeFMUstate: size %lu does not match",
                (unsigned long)size);
        return fmi2Error;
    }
    if (!is_serialized_state((const unsigned char *)serializedState, SER_MAGIC)) {
        fmu_log(inst, fmi2Error, "logStatusError", "fmi2DeSerializeFMUstate: not a state of %s",
                MODEL_IDENTIFIER_STR);
        return fmi2Error;
    }
    snap = (ModelData *)(*FMUstate ? *FMUstate : fmu_calloc(inst, 1, sizeof(ModelData)));
    if (!snap) return fmi2Error;
    deserialize_state((const unsigned char *)serializedState, snap);
    *FMUstate = snap;
    return fmi2OK;
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[], size_t nUnknown,
                                        const fmi2ValueReference vKnown_ref[], size_t nKnown,
                                        const fmi2Real dvKnown[], fmi2Real dvUnknown[]) {
    (void)vUnknown_ref; (void)nUnknown; (void)vKnown_ref; (void)nKnown; (void)dvKnown; (void)dvUnknown;
    fmu_log((Instance *)c, fmi2Error, "logStatusError", "directional derivatives are not provided");
    return fmi2Error;
}

/* ---------------------------------------------------------------- co-simulation */

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[]) {
    (void)vr; (void)order; (void)value;
    if (!nvr) return fmi2OK;
    fmu_log((Instance *)c, fmi2Error, "logStatusError", "input derivatives are not supported");
    return fmi2Error;
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[]) {
    (void)vr; (void)order; (void)value;
    if (!nvr) return fmi2OK;
    fmu_log((Instance *)c, fmi2Error, "logStatusError", "output derivatives are not supported");
    return fmi2Error;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    Instance *inst = (Instance *)c;
    (void)noSetFMUStatePriorToCurrentPoint;
    if (wrong_state(inst, "fmi2DoStep", IN_STEP)) return fmi2Error;
    if (!(communicationStepSize > 0.0) || !isfinite(currentCommunicationPoint)) {
        fmu_log(inst, fmi2Error, "logStatusError", "fmi2DoStep: invalid step size %g", communicationStepSize);
        return fmi2Error;
    }
    return step_model(inst, "fmi2DoStep", currentCommunicationPoint, communicationStepSize) ? fmi2Error : fmi2OK;
}

fmi2Status fmi2CancelStep(fmi2Component c) {
    fmu_log((Instance *)c, fmi2Error, "logStatusError", "fmi2DoStep is synchronous; nothing to cancel");
    return fmi2Error;
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    (void)s;
    if (!c || !value) return fmi2Error;
    *value = fmi2OK;
    return fmi2Discard;
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    Instance *inst = (Instance *)c;
    if (!inst || !value) return fmi2Error;
    if (s == fmi2LastSuccessfulTime) {
        *value = inst->d.time;
        return fmi2OK;
    }
    return fmi2Discard;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) {
    (void)s; (void)value;
    return c ? fmi2Discard : fmi2Error;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    if (!c || !value) return fmi2Error;
    if (s == fmi2Terminated) {
        *value = fmi2False;
        return fmi2OK;
    }
    return fmi2Discard;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
    (void)s; (void)value;
    return c ? fmi2Discard : fmi2Error;
}

/* ---------------------------------------------------------------- model exchange (not supported) */
/* Co-simulation-only FMUs need not export the ME functions. */
