/* Generic FMI 3.0 co-simulation layer: the FMI 3 counterpart of fmi2_cs.c.
 *
 * Compiled (instead of fmi2_cs.c) into the FMI 3.0 build of an FMU, fmus/<name>_fmi3/,
 * together with the very same model sources: <name>/sources/model.h, model_vars.h and
 * <name>.c. The model sees the interface declared in fmi2_cs.h (the Instance with its
 * ModelData d, fmu_log, fmu_check_range/positive, model_initialize, model_do_step); this
 * file maps the FMI 3.0 functions onto it:
 *
 *   FMI 2.0 Real / Integer / Boolean  ->  FMI 3.0 Float64 / Int32 / Boolean, with the
 *   same value references (d.r, d.i, d.b as in fmi2_cs.c); the FMI 3 independent variable
 *   `time` has the value reference after the last Boolean (VR_TIME) and reads d.time.
 *   instantiationToken = the FMI 2 GUID (MODEL_GUID).
 *
 * The behaviour is that of the FMI 2 layer: causality checks on set (fixed parameters
 * only before fmi3ExitInitializationMode), outputs computed on demand in initialization
 * mode, errors and warnings always logged (debug messages only with logging on), FMU
 * state as a byte copy of the model data, a non-finite-output guard after each step.
 * No event mode, no early return, no clocks, no arrays; every function of fmi3Functions.h
 * is exported, those of other interface types or features report an error.
 */
#include <math.h>
#include <stdarg.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "model.h" /* the model's state, model_vars.h and fmi2_cs.h (the model interface) */

#include "fmi3Functions.h"

#define FMU_API_PREFIX "fmi3"
#include "fmu_core.h" /* the part the FMI 2 and FMI 3 layers share */

#define SER3_MAGIC 0x33435452u /* "RTC3" */
#define VR_TIME ((fmi3ValueReference)(VR_BOOLEAN_BASE + N_BOOLEAN))

/* One FMI 3 instance. The model is handed &fmu->m and never looks past it; the layer
 * gets its own fields back with FMU3() (m is the first member). */
typedef struct {
    Instance m; /* m.cb (the FMI 2 callbacks) stays zero: FMI 3 has a logger only */
    fmi3InstanceEnvironment env;
    fmi3LogMessageCallback log_message;
} Fmu3;

#define FMU3(inst) ((Fmu3 *)(inst))

/* ---------------------------------------------------------------- the model interface */

void fmu_log(Instance *inst, fmi2Status status, const char *category, const char *fmt, ...) {
    char msg[2048];
    va_list ap;
    fmi3Status st;
    if (!inst || !FMU3(inst)->log_message) return;
    if (status == fmi2OK && !inst->logging_on) return;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    /* fmi2OK..fmi2Fatal and fmi3OK..fmi3Fatal have the same order */
    switch (status) {
    case fmi2OK: st = fmi3OK; break;
    case fmi2Warning: st = fmi3Warning; break;
    case fmi2Discard: st = fmi3Discard; break;
    case fmi2Fatal: st = fmi3Fatal; break;
    default: st = fmi3Error; break;
    }
    /* an FMI 3 message is plain text, not a format: no escaping of percent signs */
    FMU3(inst)->log_message(FMU3(inst)->env, st, category, msg);
}

/* ---------------------------------------------------------------- helpers */

/* Every variable is a scalar: one value per value reference. */
static int wrong_count(Instance *inst, const char *fn, size_t nvr, size_t nValues) {
    if (nvr == nValues) return 0;
    fmu_log(inst, fmi2Error, "logStatusError",
            "%s: %lu values for %lu value references; %s has no array variables", fn, (unsigned long)nValues,
            (unsigned long)nvr, MODEL_IDENTIFIER_STR);
    return 1;
}

static fmi3Status not_provided(fmi3Instance instance, const char *fn, const char *what) {
    fmu_log((Instance *)instance, fmi2Error, "logStatusError", "%s: %s", fn, what);
    return fmi3Error;
}

/* ---------------------------------------------------------------- common functions */

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn, size_t nCategories,
                               const fmi3String categories[]) {
    Instance *inst = (Instance *)instance;
    (void)nCategories;
    (void)categories;
    if (!inst) return fmi3Error;
    inst->logging_on = loggingOn ? 1 : 0;
    return fmi3OK;
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String instanceName, fmi3String instantiationToken,
                                         fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                         fmi3Boolean eventModeUsed, fmi3Boolean earlyReturnAllowed,
                                         const fmi3ValueReference requiredIntermediateVariables[],
                                         size_t nRequiredIntermediateVariables,
                                         fmi3InstanceEnvironment instanceEnvironment,
                                         fmi3LogMessageCallback logMessage,
                                         fmi3IntermediateUpdateCallback intermediateUpdate) {
    Fmu3 probe, *fmu;
    const char *name = instanceName ? instanceName : MODEL_IDENTIFIER_STR;
    size_t n;
    (void)resourcePath;
    (void)visible;
    (void)earlyReturnAllowed; /* never returns early */
    (void)requiredIntermediateVariables;
    (void)nRequiredIntermediateVariables;
    (void)intermediateUpdate; /* providesIntermediateUpdate="false" */
    /* a stack instance to report the checks below */
    memset(&probe, 0, sizeof probe);
    probe.m.name = (char *)name;
    probe.m.logging_on = 1;
    probe.env = instanceEnvironment;
    probe.log_message = logMessage;
    if (!instantiationToken || strcmp(instantiationToken, MODEL_GUID) != 0) {
        fmu_log(&probe.m, fmi2Error, "logStatusError", "instantiationToken %s does not match this binary (%s)",
                instantiationToken ? instantiationToken : "(null)", MODEL_GUID);
        return NULL;
    }
    if (eventModeUsed) {
        fmu_log(&probe.m, fmi2Error, "logStatusError",
                "%s has no event mode (hasEventMode=\"false\"); instantiate it with eventModeUsed = false",
                MODEL_IDENTIFIER_STR);
        return NULL;
    }
    fmu = (Fmu3 *)calloc(1, sizeof(Fmu3));
    if (!fmu) {
        fmu_log(&probe.m, fmi2Error, "logStatusError", "out of memory");
        return NULL;
    }
    fmu->env = instanceEnvironment;
    fmu->log_message = logMessage;
    n = strlen(name) + 1;
    fmu->m.name = (char *)malloc(n);
    if (fmu->m.name) memcpy(fmu->m.name, name, n);
    fmu->m.logging_on = loggingOn ? 1 : 0;
    reset_data(&fmu->m);
    fmu->m.state = ST_INSTANTIATED;
    return fmu;
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken,
                                          fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                          fmi3InstanceEnvironment instanceEnvironment,
                                          fmi3LogMessageCallback logMessage) {
    (void)instanceName; (void)instantiationToken; (void)resourcePath; (void)visible; (void)loggingOn;
    if (logMessage)
        logMessage(instanceEnvironment, fmi3Error, "logStatusError",
                   MODEL_IDENTIFIER_STR " supports co-simulation only");
    return NULL;
}

fmi3Instance fmi3InstantiateScheduledExecution(fmi3String instanceName, fmi3String instantiationToken,
                                               fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                               fmi3InstanceEnvironment instanceEnvironment,
                                               fmi3LogMessageCallback logMessage, fmi3ClockUpdateCallback clockUpdate,
                                               fmi3LockPreemptionCallback lockPreemption,
                                               fmi3UnlockPreemptionCallback unlockPreemption) {
    (void)instanceName; (void)instantiationToken; (void)resourcePath; (void)visible; (void)loggingOn;
    (void)clockUpdate; (void)lockPreemption; (void)unlockPreemption;
    if (logMessage)
        logMessage(instanceEnvironment, fmi3Error, "logStatusError",
                   MODEL_IDENTIFIER_STR " supports co-simulation only");
    return NULL;
}

void fmi3FreeInstance(fmi3Instance instance) {
    Fmu3 *fmu = (Fmu3 *)instance;
    if (!fmu) return;
    free(fmu->m.name);
    free(fmu);
}

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined, fmi3Float64 tolerance,
                                       fmi3Float64 startTime, fmi3Boolean stopTimeDefined, fmi3Float64 stopTime) {
    Instance *inst = (Instance *)instance;
    (void)toleranceDefined;
    (void)tolerance;
    if (wrong_state(inst, "fmi3EnterInitializationMode", IN_INST)) return fmi3Error;
    inst->start_time = startTime;
    inst->stop_time = stopTime;
    inst->stop_time_defined = stopTimeDefined ? 1 : 0;
    inst->d.time = startTime;
    inst->state = ST_INITIALIZATION;
    inst->init_dirty = 1;
    return fmi3OK;
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance) {
    Instance *inst = (Instance *)instance;
    if (wrong_state(inst, "fmi3ExitInitializationMode", IN_INIT)) return fmi3Error;
    return exit_initialization(inst) ? fmi3Error : fmi3OK;
}

fmi3Status fmi3EnterEventMode(fmi3Instance instance) {
    return not_provided(instance, "fmi3EnterEventMode", "the FMU has no event mode");
}

fmi3Status fmi3Terminate(fmi3Instance instance) {
    Instance *inst = (Instance *)instance;
    if (wrong_state(inst, "fmi3Terminate", IN_STEP | IN_ERR)) return fmi3Error;
    inst->state = ST_TERMINATED;
    return fmi3OK;
}

fmi3Status fmi3Reset(fmi3Instance instance) {
    Instance *inst = (Instance *)instance;
    if (!inst) return fmi3Error;
    reset_data(inst);
    inst->state = ST_INSTANTIATED;
    return fmi3OK;
}

/* ---------------------------------------------------------------- Float64, Int32, Boolean */

fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                          fmi3Float64 values[], size_t nValues) {
    Instance *inst = (Instance *)instance;
    size_t k;
    if (wrong_state(inst, "fmi3GetFloat64", IN_ANY)) return fmi3Error;
    if (wrong_count(inst, "fmi3GetFloat64", nValueReferences, nValues)) return fmi3Error;
    if (nValueReferences && refresh_outputs(inst)) return fmi3Error;
    for (k = 0; k < nValueReferences; k++) {
        fmi3ValueReference vr = valueReferences[k];
        if (vr == VR_TIME) {
            values[k] = inst->d.time;
        } else if (vr < (fmi3ValueReference)N_REAL) {
            values[k] = inst->d.r[vr];
        } else {
            fmu_log(inst, fmi2Error, "logStatusError", "fmi3GetFloat64: no Float64 with value reference %u", vr);
            return fmi3Error;
        }
    }
    return fmi3OK;
}

fmi3Status fmi3GetInt32(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                        fmi3Int32 values[], size_t nValues) {
    Instance *inst = (Instance *)instance;
    size_t k;
    if (wrong_state(inst, "fmi3GetInt32", IN_ANY)) return fmi3Error;
    if (wrong_count(inst, "fmi3GetInt32", nValueReferences, nValues)) return fmi3Error;
    if (nValueReferences && refresh_outputs(inst)) return fmi3Error;
    for (k = 0; k < nValueReferences; k++) {
        long idx = int_index(valueReferences[k]);
        if (idx < 0) {
            fmu_log(inst, fmi2Error, "logStatusError", "fmi3GetInt32: no Int32 with value reference %u",
                    valueReferences[k]);
            return fmi3Error;
        }
        values[k] = (fmi3Int32)inst->d.i[idx];
    }
    return fmi3OK;
}

fmi3Status fmi3GetBoolean(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                          fmi3Boolean values[], size_t nValues) {
    Instance *inst = (Instance *)instance;
    size_t k;
    if (wrong_state(inst, "fmi3GetBoolean", IN_ANY)) return fmi3Error;
    if (wrong_count(inst, "fmi3GetBoolean", nValueReferences, nValues)) return fmi3Error;
    if (nValueReferences && refresh_outputs(inst)) return fmi3Error;
    for (k = 0; k < nValueReferences; k++) {
        long idx = bool_index(valueReferences[k]);
        if (idx < 0) {
            fmu_log(inst, fmi2Error, "logStatusError", "fmi3GetBoolean: no Boolean with value reference %u",
                    valueReferences[k]);
            return fmi3Error;
        }
        values[k] = inst->d.b[idx] ? fmi3True : fmi3False;
    }
    return fmi3OK;
}

/* Setters check every value reference before they change anything. */

fmi3Status fmi3SetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                          const fmi3Float64 values[], size_t nValues) {
    Instance *inst = (Instance *)instance;
    size_t k;
    if (wrong_state(inst, "fmi3SetFloat64", IN_INST | IN_INIT | IN_STEP)) return fmi3Error;
    if (wrong_count(inst, "fmi3SetFloat64", nValueReferences, nValues)) return fmi3Error;
    for (k = 0; k < nValueReferences; k++) {
        fmi3ValueReference vr = valueReferences[k];
        if (vr == VR_TIME) {
            fmu_log(inst, fmi2Error, "logStatusError", "fmi3SetFloat64: time is the independent variable and "
                                                       "cannot be set");
            return fmi3Error;
        }
        if (vr >= (fmi3ValueReference)N_REAL) {
            fmu_log(inst, fmi2Error, "logStatusError", "fmi3SetFloat64: no Float64 with value reference %u", vr);
            return fmi3Error;
        }
        if (!may_set(inst, "fmi3SetFloat64", REAL_KIND[vr], REAL_NAME[vr])) return fmi3Error;
    }
    for (k = 0; k < nValueReferences; k++) inst->d.r[valueReferences[k]] = values[k];
    if (nValueReferences) inst->init_dirty = 1;
    return fmi3OK;
}

fmi3Status fmi3SetInt32(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                        const fmi3Int32 values[], size_t nValues) {
    Instance *inst = (Instance *)instance;
    size_t k;
    if (wrong_state(inst, "fmi3SetInt32", IN_INST | IN_INIT | IN_STEP)) return fmi3Error;
    if (wrong_count(inst, "fmi3SetInt32", nValueReferences, nValues)) return fmi3Error;
    for (k = 0; k < nValueReferences; k++) {
        long idx = int_index(valueReferences[k]);
        if (idx < 0) {
            fmu_log(inst, fmi2Error, "logStatusError", "fmi3SetInt32: no Int32 with value reference %u",
                    valueReferences[k]);
            return fmi3Error;
        }
        if (!may_set(inst, "fmi3SetInt32", INTEGER_KIND[idx], INTEGER_NAME[idx])) return fmi3Error;
    }
    for (k = 0; k < nValueReferences; k++) inst->d.i[int_index(valueReferences[k])] = (fmi2Integer)values[k];
    if (nValueReferences) inst->init_dirty = 1;
    return fmi3OK;
}

fmi3Status fmi3SetBoolean(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                          const fmi3Boolean values[], size_t nValues) {
    Instance *inst = (Instance *)instance;
    size_t k;
    if (wrong_state(inst, "fmi3SetBoolean", IN_INST | IN_INIT | IN_STEP)) return fmi3Error;
    if (wrong_count(inst, "fmi3SetBoolean", nValueReferences, nValues)) return fmi3Error;
    for (k = 0; k < nValueReferences; k++) {
        long idx = bool_index(valueReferences[k]);
        if (idx < 0) {
            fmu_log(inst, fmi2Error, "logStatusError", "fmi3SetBoolean: no Boolean with value reference %u",
                    valueReferences[k]);
            return fmi3Error;
        }
        if (!may_set(inst, "fmi3SetBoolean", BOOLEAN_KIND[idx], BOOLEAN_NAME[idx])) return fmi3Error;
    }
    for (k = 0; k < nValueReferences; k++)
        inst->d.b[bool_index(valueReferences[k])] = values[k] ? fmi2True : fmi2False;
    if (nValueReferences) inst->init_dirty = 1;
    return fmi3OK;
}

/* ---------------------------------------------------------------- types the FMU has no variables of */

static fmi3Status no_variables(fmi3Instance instance, const char *fn, const char *type,
                               const fmi3ValueReference valueReferences[], size_t nValueReferences) {
    Instance *inst = (Instance *)instance;
    if (!inst) return fmi3Error;
    if (!nValueReferences) return fmi3OK;
    fmu_log(inst, fmi2Error, "logStatusError", "%s: %s has no %s variables (value reference %u)", fn,
            MODEL_IDENTIFIER_STR, type, valueReferences[0]);
    return fmi3Error;
}

#define NO_GETTER(TYPE)                                                                                         \
    fmi3Status fmi3Get##TYPE(fmi3Instance instance, const fmi3ValueReference valueReferences[],                 \
                             size_t nValueReferences, fmi3##TYPE values[], size_t nValues) {                    \
        (void)values;                                                                                           \
        (void)nValues;                                                                                          \
        return no_variables(instance, "fmi3Get" #TYPE, #TYPE, valueReferences, nValueReferences);               \
    }
#define NO_SETTER(TYPE)                                                                                         \
    fmi3Status fmi3Set##TYPE(fmi3Instance instance, const fmi3ValueReference valueReferences[],                 \
                             size_t nValueReferences, const fmi3##TYPE values[], size_t nValues) {              \
        (void)values;                                                                                           \
        (void)nValues;                                                                                          \
        return no_variables(instance, "fmi3Set" #TYPE, #TYPE, valueReferences, nValueReferences);               \
    }
#define NO_VARIABLES(TYPE) NO_GETTER(TYPE) NO_SETTER(TYPE)

NO_VARIABLES(Float32)
NO_VARIABLES(Int8)
NO_VARIABLES(UInt8)
NO_VARIABLES(Int16)
NO_VARIABLES(UInt16)
NO_VARIABLES(UInt32)
NO_VARIABLES(Int64)
NO_VARIABLES(UInt64)
NO_VARIABLES(String)

fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                         size_t valueSizes[], fmi3Binary values[], size_t nValues) {
    (void)valueSizes; (void)values; (void)nValues;
    return no_variables(instance, "fmi3GetBinary", "Binary", valueReferences, nValueReferences);
}

fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                         const size_t valueSizes[], const fmi3Binary values[], size_t nValues) {
    (void)valueSizes; (void)values; (void)nValues;
    return no_variables(instance, "fmi3SetBinary", "Binary", valueReferences, nValueReferences);
}

fmi3Status fmi3GetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                        fmi3Clock values[]) {
    (void)values;
    return no_variables(instance, "fmi3GetClock", "Clock", valueReferences, nValueReferences);
}

fmi3Status fmi3SetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                        const fmi3Clock values[]) {
    (void)values;
    return no_variables(instance, "fmi3SetClock", "Clock", valueReferences, nValueReferences);
}

/* ---------------------------------------------------------------- dependencies, derivatives */

fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance instance, fmi3ValueReference valueReference,
                                               size_t *nDependencies) {
    (void)valueReference; (void)nDependencies;
    return not_provided(instance, "fmi3GetNumberOfVariableDependencies",
                        "per-element dependencies are not provided; see the ModelStructure");
}

fmi3Status fmi3GetVariableDependencies(fmi3Instance instance, fmi3ValueReference dependent,
                                       size_t elementIndicesOfDependent[], fmi3ValueReference independents[],
                                       size_t elementIndicesOfIndependents[], fmi3DependencyKind dependencyKinds[],
                                       size_t nDependencies) {
    (void)dependent; (void)elementIndicesOfDependent; (void)independents; (void)elementIndicesOfIndependents;
    (void)dependencyKinds; (void)nDependencies;
    return not_provided(instance, "fmi3GetVariableDependencies",
                        "per-element dependencies are not provided; see the ModelStructure");
}

fmi3Status fmi3GetDirectionalDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[], size_t nUnknowns,
                                        const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[],
                                        size_t nSeed, fmi3Float64 sensitivity[], size_t nSensitivity) {
    (void)unknowns; (void)nUnknowns; (void)knowns; (void)nKnowns; (void)seed; (void)nSeed; (void)sensitivity;
    (void)nSensitivity;
    return not_provided(instance, "fmi3GetDirectionalDerivative", "directional derivatives are not provided");
}

fmi3Status fmi3GetAdjointDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[], size_t nUnknowns,
                                    const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[],
                                    size_t nSeed, fmi3Float64 sensitivity[], size_t nSensitivity) {
    (void)unknowns; (void)nUnknowns; (void)knowns; (void)nKnowns; (void)seed; (void)nSeed; (void)sensitivity;
    (void)nSensitivity;
    return not_provided(instance, "fmi3GetAdjointDerivative", "adjoint derivatives are not provided");
}

/* ---------------------------------------------------------------- FMU state */

fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState *FMUState) {
    Instance *inst = (Instance *)instance;
    ModelData *snap;
    if (wrong_state(inst, "fmi3GetFMUState", IN_INIT | IN_STEP | IN_TERM | IN_ERR)) return fmi3Error;
    if (!FMUState) return fmi3Error;
    snap = (ModelData *)*FMUState; /* a state from an earlier call is overwritten in place */
    if (!snap) snap = (ModelData *)malloc(sizeof(ModelData));
    if (!snap) {
        fmu_log(inst, fmi2Error, "logStatusError", "fmi3GetFMUState: out of memory");
        return fmi3Error;
    }
    memcpy(snap, &inst->d, sizeof(ModelData));
    *FMUState = snap;
    return fmi3OK;
}

fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState FMUState) {
    Instance *inst = (Instance *)instance;
    if (wrong_state(inst, "fmi3SetFMUState", IN_INIT | IN_STEP | IN_TERM | IN_ERR)) return fmi3Error;
    if (!FMUState) {
        fmu_log(inst, fmi2Error, "logStatusError", "fmi3SetFMUState: null state");
        return fmi3Error;
    }
    restore_state(inst, FMUState);
    return fmi3OK;
}

fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState *FMUState) {
    if (!instance || !FMUState) return fmi3Error;
    free(*FMUState);
    *FMUState = NULL;
    return fmi3OK;
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState FMUState, size_t *size) {
    (void)FMUState;
    if (!instance || !size) return fmi3Error;
    *size = SERIALIZED_STATE_BYTES;
    return fmi3OK;
}

fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState FMUState, fmi3Byte serializedState[],
                                 size_t size) {
    Instance *inst = (Instance *)instance;
    if (!inst || !FMUState || !serializedState) return fmi3Error;
    if (size < SERIALIZED_STATE_BYTES) {
        fmu_log(inst, fmi2Error, "logStatusError", "fmi3SerializeFMUState: buffer of %lu bytes is too small (%lu)",
                (unsigned long)size, (unsigned long)SERIALIZED_STATE_BYTES);
        return fmi3Error;
    }
    serialize_state(serializedState, SER3_MAGIC, FMUState);
    return fmi3OK;
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte serializedState[], size_t size,
                                   fmi3FMUState *FMUState) {
    Instance *inst = (Instance *)instance;
    ModelData *snap;
    if (!inst || !FMUState || !serializedState) return fmi3Error;
    if (size != SERIALIZED_STATE_BYTES) {
        fmu_log(inst, fmi2Error, "logStatusError", "fmi3DeserializeFMUState: %lu bytes, a state of %s has %lu",
                (unsigned long)size, MODEL_IDENTIFIER_STR, (unsigned long)SERIALIZED_STATE_BYTES);
        return fmi3Error;
    }
    if (!is_serialized_state(serializedState, SER3_MAGIC)) {
        fmu_log(inst, fmi2Error, "logStatusError", "fmi3DeserializeFMUState: not a state of %s",
                MODEL_IDENTIFIER_STR);
        return fmi3Error;
    }
    snap = (ModelData *)(*FMUState ? *FMUState : malloc(sizeof(ModelData)));
    if (!snap) {
        fmu_log(inst, fmi2Error, "logStatusError", "fmi3DeserializeFMUState: out of memory");
        return fmi3Error;
    }
    deserialize_state(serializedState, snap);
    *FMUState = snap;
    return fmi3OK;
}

/* ---------------------------------------------------------------- configuration mode, clocks, events */

fmi3Status fmi3EnterConfigurationMode(fmi3Instance instance) {
    return not_provided(instance, "fmi3EnterConfigurationMode", "the FMU has no structural parameters");
}

fmi3Status fmi3ExitConfigurationMode(fmi3Instance instance) {
    return not_provided(instance, "fmi3ExitConfigurationMode", "the FMU has no structural parameters");
}

fmi3Status fmi3GetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                  size_t nValueReferences, fmi3Float64 intervals[],
                                  fmi3IntervalQualifier qualifiers[]) {
    (void)intervals; (void)qualifiers;
    return no_variables(instance, "fmi3GetIntervalDecimal", "Clock", valueReferences, nValueReferences);
}

fmi3Status fmi3GetIntervalFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                   size_t nValueReferences, fmi3UInt64 counters[], fmi3UInt64 resolutions[],
                                   fmi3IntervalQualifier qualifiers[]) {
    (void)counters; (void)resolutions; (void)qualifiers;
    return no_variables(instance, "fmi3GetIntervalFraction", "Clock", valueReferences, nValueReferences);
}

fmi3Status fmi3GetShiftDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                               size_t nValueReferences, fmi3Float64 shifts[]) {
    (void)shifts;
    return no_variables(instance, "fmi3GetShiftDecimal", "Clock", valueReferences, nValueReferences);
}

fmi3Status fmi3GetShiftFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                size_t nValueReferences, fmi3UInt64 counters[], fmi3UInt64 resolutions[]) {
    (void)counters; (void)resolutions;
    return no_variables(instance, "fmi3GetShiftFraction", "Clock", valueReferences, nValueReferences);
}

fmi3Status fmi3SetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                  size_t nValueReferences, const fmi3Float64 intervals[]) {
    (void)intervals;
    return no_variables(instance, "fmi3SetIntervalDecimal", "Clock", valueReferences, nValueReferences);
}

fmi3Status fmi3SetIntervalFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                   size_t nValueReferences, const fmi3UInt64 counters[],
                                   const fmi3UInt64 resolutions[]) {
    (void)counters; (void)resolutions;
    return no_variables(instance, "fmi3SetIntervalFraction", "Clock", valueReferences, nValueReferences);
}

fmi3Status fmi3SetShiftDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                               size_t nValueReferences, const fmi3Float64 shifts[]) {
    (void)shifts;
    return no_variables(instance, "fmi3SetShiftDecimal", "Clock", valueReferences, nValueReferences);
}

fmi3Status fmi3SetShiftFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                size_t nValueReferences, const fmi3UInt64 counters[], const fmi3UInt64 resolutions[]) {
    (void)counters; (void)resolutions;
    return no_variables(instance, "fmi3SetShiftFraction", "Clock", valueReferences, nValueReferences);
}

fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance instance) {
    return not_provided(instance, "fmi3EvaluateDiscreteStates", "the FMU has no event mode");
}

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean *discreteStatesNeedUpdate,
                                    fmi3Boolean *terminateSimulation, fmi3Boolean *nominalsOfContinuousStatesChanged,
                                    fmi3Boolean *valuesOfContinuousStatesChanged, fmi3Boolean *nextEventTimeDefined,
                                    fmi3Float64 *nextEventTime) {
    (void)discreteStatesNeedUpdate; (void)terminateSimulation; (void)nominalsOfContinuousStatesChanged;
    (void)valuesOfContinuousStatesChanged; (void)nextEventTimeDefined; (void)nextEventTime;
    return not_provided(instance, "fmi3UpdateDiscreteStates", "the FMU has no event mode");
}

/* ---------------------------------------------------------------- model exchange (not supported) */

#define CO_SIMULATION_ONLY(FN) return not_provided(instance, #FN, MODEL_IDENTIFIER_STR " supports co-simulation only")

fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance instance) { CO_SIMULATION_ONLY(fmi3EnterContinuousTimeMode); }

fmi3Status fmi3CompletedIntegratorStep(fmi3Instance instance, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi3Boolean *enterEventMode, fmi3Boolean *terminateSimulation) {
    (void)noSetFMUStatePriorToCurrentPoint; (void)enterEventMode; (void)terminateSimulation;
    CO_SIMULATION_ONLY(fmi3CompletedIntegratorStep);
}

fmi3Status fmi3SetTime(fmi3Instance instance, fmi3Float64 time) {
    (void)time;
    CO_SIMULATION_ONLY(fmi3SetTime);
}

fmi3Status fmi3SetContinuousStates(fmi3Instance instance, const fmi3Float64 continuousStates[],
                                   size_t nContinuousStates) {
    (void)continuousStates; (void)nContinuousStates;
    CO_SIMULATION_ONLY(fmi3SetContinuousStates);
}

fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance instance, fmi3Float64 derivatives[],
                                             size_t nContinuousStates) {
    (void)derivatives; (void)nContinuousStates;
    CO_SIMULATION_ONLY(fmi3GetContinuousStateDerivatives);
}

fmi3Status fmi3GetEventIndicators(fmi3Instance instance, fmi3Float64 eventIndicators[], size_t nEventIndicators) {
    (void)eventIndicators; (void)nEventIndicators;
    CO_SIMULATION_ONLY(fmi3GetEventIndicators);
}

fmi3Status fmi3GetContinuousStates(fmi3Instance instance, fmi3Float64 continuousStates[], size_t nContinuousStates) {
    (void)continuousStates; (void)nContinuousStates;
    CO_SIMULATION_ONLY(fmi3GetContinuousStates);
}

fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance instance, fmi3Float64 nominals[], size_t nContinuousStates) {
    (void)nominals; (void)nContinuousStates;
    CO_SIMULATION_ONLY(fmi3GetNominalsOfContinuousStates);
}

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t *nEventIndicators) {
    (void)nEventIndicators;
    CO_SIMULATION_ONLY(fmi3GetNumberOfEventIndicators);
}

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t *nContinuousStates) {
    (void)nContinuousStates;
    CO_SIMULATION_ONLY(fmi3GetNumberOfContinuousStates);
}

/* ---------------------------------------------------------------- co-simulation */

fmi3Status fmi3EnterStepMode(fmi3Instance instance) {
    return not_provided(instance, "fmi3EnterStepMode",
                        "the FMU has no event mode: it is in Step Mode after fmi3ExitInitializationMode");
}

fmi3Status fmi3GetOutputDerivatives(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                    size_t nValueReferences, const fmi3Int32 orders[], fmi3Float64 values[],
                                    size_t nValues) {
    (void)valueReferences; (void)orders; (void)values; (void)nValues;
    if (!instance) return fmi3Error;
    if (!nValueReferences) return fmi3OK;
    return not_provided(instance, "fmi3GetOutputDerivatives", "output derivatives are not provided "
                                                              "(maxOutputDerivativeOrder=\"0\")");
}

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint, fmi3Float64 communicationStepSize,
                      fmi3Boolean noSetFMUStatePriorToCurrentPoint, fmi3Boolean *eventHandlingNeeded,
                      fmi3Boolean *terminateSimulation, fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime) {
    Instance *inst = (Instance *)instance;
    const double t = currentCommunicationPoint, h = communicationStepSize;
    (void)noSetFMUStatePriorToCurrentPoint;
    /* the model never requests an event, the end of the simulation or an early return */
    if (eventHandlingNeeded) *eventHandlingNeeded = fmi3False;
    if (terminateSimulation) *terminateSimulation = fmi3False;
    if (earlyReturn) *earlyReturn = fmi3False;
    if (lastSuccessfulTime) *lastSuccessfulTime = inst ? inst->d.time : t;
    if (wrong_state(inst, "fmi3DoStep", IN_STEP)) return fmi3Error;
    if (!(h > 0.0) || !isfinite(h) || !isfinite(t)) {
        fmu_log(inst, fmi2Error, "logStatusError", "fmi3DoStep: invalid step from t=%g with size %g", t, h);
        return fmi3Error;
    }
    if (step_model(inst, "fmi3DoStep", t, h)) return fmi3Error;
    if (lastSuccessfulTime) *lastSuccessfulTime = inst->d.time;
    return fmi3OK;
}

/* ---------------------------------------------------------------- scheduled execution (not supported) */

fmi3Status fmi3ActivateModelPartition(fmi3Instance instance, fmi3ValueReference clockReference,
                                      fmi3Float64 activationTime) {
    (void)clockReference; (void)activationTime;
    CO_SIMULATION_ONLY(fmi3ActivateModelPartition);
}
