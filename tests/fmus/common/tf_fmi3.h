/* tf_fmi3.h - the FMI 3.0 Co-Simulation functions of a test FMU.
 *
 * Include once, at the end of the model's source, after `static const TfModel TF_MODEL`.
 * Only Co-Simulation without Event Mode is provided (hasEventMode="false"). Model
 * Exchange, Scheduled Execution, clocks, binaries, configuration mode and derivatives
 * log and return fmi3Error; instantiating them returns NULL. Get/set take nValues = the
 * number of values of the value references given (an array counts its elements, row-major).
 */
#ifndef TF_FMI3_H
#define TF_FMI3_H

#if TF_FMI_VERSION != 3
#error "tf_fmi3.h needs TF_FMI_VERSION 3"
#endif

#define TF3_INST(i) ((TfInstance *)(i))

static fmi3Status tf3_unsupported(fmi3Instance instance, const char *fn) {
    if (!instance) return fmi3Error;
    TF_LOG(TF3_INST(instance), TF_ERROR, "%s: not supported by %s (a Co-Simulation FMU without this capability)",
           fn, TF_MODEL.model_identifier);
    return fmi3Error;
}

/* ------------------------------------------------------------------ common functions */

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn, size_t nCategories,
                               const fmi3String categories[]) {
    if (!instance) return fmi3Error;
    return (fmi3Status)tf_set_debug_logging(TF3_INST(instance), "fmi3SetDebugLogging", loggingOn,
                                            nCategories, categories);
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken,
                                          fmi3String resourcePath, fmi3Boolean visible,
                                          fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
                                          fmi3LogMessageCallback logMessage) {
    (void)instanceName; (void)instantiationToken; (void)resourcePath; (void)visible; (void)loggingOn;
    if (logMessage)
        logMessage(instanceEnvironment, fmi3Error, "logStatusError",
                   "fmi3InstantiateModelExchange: this FMU supports Co-Simulation only");
    return NULL;
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String instanceName, fmi3String instantiationToken,
                                         fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                         fmi3Boolean eventModeUsed, fmi3Boolean earlyReturnAllowed,
                                         const fmi3ValueReference requiredIntermediateVariables[],
                                         size_t nRequiredIntermediateVariables,
                                         fmi3InstanceEnvironment instanceEnvironment,
                                         fmi3LogMessageCallback logMessage,
                                         fmi3IntermediateUpdateCallback intermediateUpdate) {
    char msg[512];
    TfInstance *inst;
    (void)resourcePath; (void)visible; (void)earlyReturnAllowed; (void)requiredIntermediateVariables;
    (void)nRequiredIntermediateVariables; (void)intermediateUpdate;
    if (TF_MODEL.on_call) TF_MODEL.on_call("Instantiate");
    if (!instantiationToken || strcmp(instantiationToken, TF_MODEL.token) != 0) {
        if (logMessage) {
            snprintf(msg, sizeof msg, "fmi3InstantiateCoSimulation: instantiationToken \"%s\" does not match %s's \"%s\"",
                     instantiationToken ? instantiationToken : "(null)", TF_MODEL.model_identifier, TF_MODEL.token);
            logMessage(instanceEnvironment, fmi3Error, "logStatusError", msg);
        }
        return NULL;
    }
    if (eventModeUsed) {
        if (logMessage)
            logMessage(instanceEnvironment, fmi3Error, "logStatusError",
                       "fmi3InstantiateCoSimulation: this FMU has no Event Mode (hasEventMode=\"false\")");
        return NULL;
    }
    inst = tf_alloc(&TF_MODEL, instanceName, loggingOn);
    if (!inst) {
        if (logMessage)
            logMessage(instanceEnvironment, fmi3Error, "logStatusError", "fmi3InstantiateCoSimulation: out of memory");
        return NULL;
    }
    inst->log_message = logMessage;
    inst->log_env = instanceEnvironment;
    if (!tf_setup(inst)) {
        tf_free(inst);
        return NULL;
    }
    TF_LOG(inst, TF_OK, "fmi3InstantiateCoSimulation: instance of %s created", TF_MODEL.model_identifier);
    return inst;
}

fmi3Instance fmi3InstantiateScheduledExecution(fmi3String instanceName, fmi3String instantiationToken,
                                               fmi3String resourcePath, fmi3Boolean visible,
                                               fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
                                               fmi3LogMessageCallback logMessage,
                                               fmi3ClockUpdateCallback clockUpdate,
                                               fmi3LockPreemptionCallback lockPreemption,
                                               fmi3UnlockPreemptionCallback unlockPreemption) {
    (void)instanceName; (void)instantiationToken; (void)resourcePath; (void)visible; (void)loggingOn;
    (void)clockUpdate; (void)lockPreemption; (void)unlockPreemption;
    if (logMessage)
        logMessage(instanceEnvironment, fmi3Error, "logStatusError",
                   "fmi3InstantiateScheduledExecution: this FMU supports Co-Simulation only");
    return NULL;
}

void fmi3FreeInstance(fmi3Instance instance) { tf_free(TF3_INST(instance)); }

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined,
                                       fmi3Float64 tolerance, fmi3Float64 startTime,
                                       fmi3Boolean stopTimeDefined, fmi3Float64 stopTime) {
    TfInstance *inst = TF3_INST(instance);
    TfStatus s;
    (void)toleranceDefined;
    (void)tolerance;
    if (!inst) return fmi3Error;
    s = tf_allowed(inst, "fmi3EnterInitializationMode", TF_M(TF_MODE_INSTANTIATED));
    if (s != TF_OK) return (fmi3Status)s;
    if (!isfinite(startTime) || (stopTimeDefined && !(stopTime >= startTime))) {
        TF_LOG(inst, TF_ERROR, "fmi3EnterInitializationMode: invalid times (startTime=%g, stopTime=%g)",
               startTime, stopTime);
        return fmi3Error;
    }
    inst->start_time = startTime;
    inst->stop_time_defined = stopTimeDefined;
    inst->stop_time = stopTime;
    return (fmi3Status)tf_enter_init(inst, "fmi3EnterInitializationMode");
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance) {
    if (!instance) return fmi3Error;
    return (fmi3Status)tf_exit_init(TF3_INST(instance), "fmi3ExitInitializationMode");
}

fmi3Status fmi3EnterEventMode(fmi3Instance instance) {
    return tf3_unsupported(instance, "fmi3EnterEventMode");
}

fmi3Status fmi3Terminate(fmi3Instance instance) {
    if (!instance) return fmi3Error;
    return (fmi3Status)tf_terminate(TF3_INST(instance), "fmi3Terminate");
}

fmi3Status fmi3Reset(fmi3Instance instance) {
    if (!instance) return fmi3Error;
    return (fmi3Status)tf_reset(TF3_INST(instance), "fmi3Reset");
}

/* ------------------------------------------------------------------ get and set */

/* Number of values of the given variables (an array counts its elements); an unknown
 * value reference counts 1 (tf_lookup reports it). */
static size_t tf3_count(const TfInstance *inst, const fmi3ValueReference vr[], size_t nvr) {
    size_t i, total = 0;
    for (i = 0; i < nvr; i++)
        total += vr[i] < inst->model->nvars ? tf_elements(&inst->model->vars[vr[i]]) : 1;
    return total;
}

static TfStatus tf3_begin(TfInstance *inst, const char *fn, bool is_set, const fmi3ValueReference vr[],
                          size_t nvr, const void *values, size_t nValues) {
    size_t want;
    TfStatus s = tf_begin_access(inst, fn, is_set, nvr, vr, values);
    if (s != TF_OK) return s;
    want = tf3_count(inst, vr, nvr);
    if (nValues != want) {
        TF_LOG(inst, TF_ERROR, "%s: nValues=%u but the %u value reference(s) have %u value(s)",
               fn, (unsigned)nValues, (unsigned)nvr, (unsigned)want);
        return TF_ERROR;
    }
    return TF_OK;
}

#define TF3_GETTER(NAME, CTYPE, TFTYPE, FIELD)                                             \
    fmi3Status fmi3Get##NAME(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, \
                             CTYPE values[], size_t nValues) {                             \
        TfInstance *inst = TF3_INST(instance);                                             \
        size_t i, e, k;                                                                    \
        TfStatus s;                                                                        \
        if (!inst) return fmi3Error;                                                       \
        s = tf3_begin(inst, "fmi3Get" #NAME, false, vr, nvr, values, nValues);             \
        if (s != TF_OK) return (fmi3Status)s;                                              \
        for (i = 0; i < nvr; i++)                                                          \
            if (!tf_lookup(inst, "fmi3Get" #NAME, vr[i], TFTYPE)) return fmi3Error;        \
        for (i = 0, k = 0; i < nvr; i++)                                                   \
            for (e = 0; e < tf_elements(&inst->model->vars[vr[i]]); e++)                   \
                values[k++] = inst->v[vr[i] + e].FIELD;                                    \
        return fmi3OK;                                                                     \
    }

#define TF3_SETTER(NAME, CTYPE, TFTYPE, FIELD)                                             \
    fmi3Status fmi3Set##NAME(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, \
                             const CTYPE values[], size_t nValues) {                       \
        TfInstance *inst = TF3_INST(instance);                                             \
        size_t i, e, k;                                                                    \
        TfStatus s;                                                                        \
        if (!inst) return fmi3Error;                                                       \
        s = tf3_begin(inst, "fmi3Set" #NAME, true, vr, nvr, values, nValues);              \
        if (s != TF_OK) return (fmi3Status)s;                                              \
        for (i = 0; i < nvr; i++) {                                                        \
            const TfVar *var = tf_lookup(inst, "fmi3Set" #NAME, vr[i], TFTYPE);            \
            if (!var || !tf_settable(inst, "fmi3Set" #NAME, var)) return fmi3Error;        \
        }                                                                                  \
        for (i = 0, k = 0; i < nvr; i++)                                                   \
            for (e = 0; e < tf_elements(&inst->model->vars[vr[i]]); e++)                   \
                inst->v[vr[i] + e].FIELD = values[k++];                                    \
        return fmi3OK;                                                                     \
    }

TF3_GETTER(Float32, fmi3Float32, TF_F32, f32)
TF3_GETTER(Float64, fmi3Float64, TF_F64, f64)
TF3_GETTER(Int8, fmi3Int8, TF_I8, i8)
TF3_GETTER(UInt8, fmi3UInt8, TF_U8, u8)
TF3_GETTER(Int16, fmi3Int16, TF_I16, i16)
TF3_GETTER(UInt16, fmi3UInt16, TF_U16, u16)
TF3_GETTER(Int32, fmi3Int32, TF_I32, i32)
TF3_GETTER(UInt32, fmi3UInt32, TF_U32, u32)
TF3_GETTER(Int64, fmi3Int64, TF_I64, i64)
TF3_GETTER(UInt64, fmi3UInt64, TF_U64, u64)
TF3_GETTER(Boolean, fmi3Boolean, TF_BOOL, b)
TF3_GETTER(String, fmi3String, TF_STR, s)

TF3_SETTER(Float32, fmi3Float32, TF_F32, f32)
TF3_SETTER(Float64, fmi3Float64, TF_F64, f64)
TF3_SETTER(Int8, fmi3Int8, TF_I8, i8)
TF3_SETTER(UInt8, fmi3UInt8, TF_U8, u8)
TF3_SETTER(Int16, fmi3Int16, TF_I16, i16)
TF3_SETTER(UInt16, fmi3UInt16, TF_U16, u16)
TF3_SETTER(Int32, fmi3Int32, TF_I32, i32)
TF3_SETTER(UInt32, fmi3UInt32, TF_U32, u32)
TF3_SETTER(Int64, fmi3Int64, TF_I64, i64)
TF3_SETTER(UInt64, fmi3UInt64, TF_U64, u64)
TF3_SETTER(Boolean, fmi3Boolean, TF_BOOL, b)

fmi3Status fmi3SetString(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                         const fmi3String values[], size_t nValues) {
    TfInstance *inst = TF3_INST(instance);
    size_t i;
    TfStatus s;
    if (!inst) return fmi3Error;
    s = tf3_begin(inst, "fmi3SetString", true, vr, nvr, values, nValues);
    if (s != TF_OK) return (fmi3Status)s;
    for (i = 0; i < nvr; i++) {
        const TfVar *var = tf_lookup(inst, "fmi3SetString", vr[i], TF_STR);
        if (!var || !tf_settable(inst, "fmi3SetString", var)) return fmi3Error;
        if (!values[i]) {
            TF_LOG(inst, TF_ERROR, "fmi3SetString: NULL string for %s", var->name);
            return fmi3Error;
        }
    }
    for (i = 0; i < nvr; i++) {
        if (!tf_set_string(inst, vr[i], values[i])) {
            TF_LOG(inst, TF_ERROR, "fmi3SetString: out of memory");
            return fmi3Error;
        }
    }
    return fmi3OK;
}

/* No Binary or Clock variables: any value reference is wrong, none is fine. */
fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                         size_t valueSizes[], fmi3Binary values[], size_t nValues) {
    (void)vr; (void)valueSizes; (void)values; (void)nValues;
    if (instance && nvr == 0) return fmi3OK;
    return tf3_unsupported(instance, "fmi3GetBinary (no Binary variables)");
}

fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                         const size_t valueSizes[], const fmi3Binary values[], size_t nValues) {
    (void)vr; (void)valueSizes; (void)values; (void)nValues;
    if (instance && nvr == 0) return fmi3OK;
    return tf3_unsupported(instance, "fmi3SetBinary (no Binary variables)");
}

fmi3Status fmi3GetClock(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, fmi3Clock values[]) {
    (void)vr; (void)values;
    if (instance && nvr == 0) return fmi3OK;
    return tf3_unsupported(instance, "fmi3GetClock (no Clock variables)");
}

fmi3Status fmi3SetClock(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                        const fmi3Clock values[]) {
    (void)vr; (void)values;
    if (instance && nvr == 0) return fmi3OK;
    return tf3_unsupported(instance, "fmi3SetClock (no Clock variables)");
}

/* ------------------------------------------------------------------ dependencies */

fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance instance, fmi3ValueReference valueReference,
                                               size_t *nDependencies) {
    (void)valueReference; (void)nDependencies;
    return tf3_unsupported(instance, "fmi3GetNumberOfVariableDependencies");
}

fmi3Status fmi3GetVariableDependencies(fmi3Instance instance, fmi3ValueReference dependent,
                                       size_t elementIndicesOfDependent[], fmi3ValueReference independents[],
                                       size_t elementIndicesOfIndependents[],
                                       fmi3DependencyKind dependencyKinds[], size_t nDependencies) {
    (void)dependent; (void)elementIndicesOfDependent; (void)independents;
    (void)elementIndicesOfIndependents; (void)dependencyKinds; (void)nDependencies;
    return tf3_unsupported(instance, "fmi3GetVariableDependencies");
}

/* ------------------------------------------------------------------ FMU state */

fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState *FMUState) {
    if (!instance) return fmi3Error;
    return (fmi3Status)tf_state_get(TF3_INST(instance), "fmi3GetFMUState", (TfState **)FMUState);
}

fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState FMUState) {
    if (!instance) return fmi3Error;
    return (fmi3Status)tf_state_set(TF3_INST(instance), "fmi3SetFMUState", (const TfState *)FMUState);
}

fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState *FMUState) {
    if (!instance) return fmi3Error;
    if (!FMUState || !*FMUState) return fmi3OK;
    if (!tf_state_valid(TF3_INST(instance), "fmi3FreeFMUState", (const TfState *)*FMUState)) return fmi3Error;
    tf_state_free((TfState *)*FMUState);
    *FMUState = NULL;
    return fmi3OK;
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState FMUState, size_t *size) {
    TfInstance *inst = TF3_INST(instance);
    if (!inst) return fmi3Error;
    if (!size || !tf_state_valid(inst, "fmi3SerializedFMUStateSize", (const TfState *)FMUState))
        return fmi3Error;
    *size = tf_state_size((const TfState *)FMUState);
    return fmi3OK;
}

fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState FMUState, fmi3Byte serializedState[],
                                 size_t size) {
    if (!instance) return fmi3Error;
    return (fmi3Status)tf_state_serialize(TF3_INST(instance), "fmi3SerializeFMUState",
                                          (const TfState *)FMUState, serializedState, size);
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte serializedState[], size_t size,
                                   fmi3FMUState *FMUState) {
    if (!instance) return fmi3Error;
    return (fmi3Status)tf_state_deserialize(TF3_INST(instance), "fmi3DeserializeFMUState", serializedState,
                                            size, (TfState **)FMUState);
}

/* ------------------------------------------------------------------ derivatives */

fmi3Status fmi3GetDirectionalDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[],
                                        size_t nUnknowns, const fmi3ValueReference knowns[], size_t nKnowns,
                                        const fmi3Float64 seed[], size_t nSeed, fmi3Float64 sensitivity[],
                                        size_t nSensitivity) {
    (void)unknowns; (void)nUnknowns; (void)knowns; (void)nKnowns; (void)seed; (void)nSeed;
    (void)sensitivity; (void)nSensitivity;
    return tf3_unsupported(instance, "fmi3GetDirectionalDerivative");
}

fmi3Status fmi3GetAdjointDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[],
                                    size_t nUnknowns, const fmi3ValueReference knowns[], size_t nKnowns,
                                    const fmi3Float64 seed[], size_t nSeed, fmi3Float64 sensitivity[],
                                    size_t nSensitivity) {
    (void)unknowns; (void)nUnknowns; (void)knowns; (void)nKnowns; (void)seed; (void)nSeed;
    (void)sensitivity; (void)nSensitivity;
    return tf3_unsupported(instance, "fmi3GetAdjointDerivative");
}

/* ------------------------------------------------------------------ configuration, clocks, events */

fmi3Status fmi3EnterConfigurationMode(fmi3Instance instance) {
    return tf3_unsupported(instance, "fmi3EnterConfigurationMode (no structural parameters)");
}

fmi3Status fmi3ExitConfigurationMode(fmi3Instance instance) {
    return tf3_unsupported(instance, "fmi3ExitConfigurationMode (no structural parameters)");
}

fmi3Status fmi3GetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                                  fmi3Float64 intervals[], fmi3IntervalQualifier qualifiers[]) {
    (void)vr; (void)nvr; (void)intervals; (void)qualifiers;
    return tf3_unsupported(instance, "fmi3GetIntervalDecimal (no clocks)");
}

fmi3Status fmi3GetIntervalFraction(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                                   fmi3UInt64 counters[], fmi3UInt64 resolutions[],
                                   fmi3IntervalQualifier qualifiers[]) {
    (void)vr; (void)nvr; (void)counters; (void)resolutions; (void)qualifiers;
    return tf3_unsupported(instance, "fmi3GetIntervalFraction (no clocks)");
}

fmi3Status fmi3GetShiftDecimal(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                               fmi3Float64 shifts[]) {
    (void)vr; (void)nvr; (void)shifts;
    return tf3_unsupported(instance, "fmi3GetShiftDecimal (no clocks)");
}

fmi3Status fmi3GetShiftFraction(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                                fmi3UInt64 counters[], fmi3UInt64 resolutions[]) {
    (void)vr; (void)nvr; (void)counters; (void)resolutions;
    return tf3_unsupported(instance, "fmi3GetShiftFraction (no clocks)");
}

fmi3Status fmi3SetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                                  const fmi3Float64 intervals[]) {
    (void)vr; (void)nvr; (void)intervals;
    return tf3_unsupported(instance, "fmi3SetIntervalDecimal (no clocks)");
}

fmi3Status fmi3SetIntervalFraction(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                                   const fmi3UInt64 counters[], const fmi3UInt64 resolutions[]) {
    (void)vr; (void)nvr; (void)counters; (void)resolutions;
    return tf3_unsupported(instance, "fmi3SetIntervalFraction (no clocks)");
}

fmi3Status fmi3SetShiftDecimal(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                               const fmi3Float64 shifts[]) {
    (void)vr; (void)nvr; (void)shifts;
    return tf3_unsupported(instance, "fmi3SetShiftDecimal (no clocks)");
}

fmi3Status fmi3SetShiftFraction(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                                const fmi3UInt64 counters[], const fmi3UInt64 resolutions[]) {
    (void)vr; (void)nvr; (void)counters; (void)resolutions;
    return tf3_unsupported(instance, "fmi3SetShiftFraction (no clocks)");
}

fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance instance) {
    return tf3_unsupported(instance, "fmi3EvaluateDiscreteStates");
}

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean *discreteStatesNeedUpdate,
                                    fmi3Boolean *terminateSimulation,
                                    fmi3Boolean *nominalsOfContinuousStatesChanged,
                                    fmi3Boolean *valuesOfContinuousStatesChanged,
                                    fmi3Boolean *nextEventTimeDefined, fmi3Float64 *nextEventTime) {
    (void)discreteStatesNeedUpdate; (void)terminateSimulation; (void)nominalsOfContinuousStatesChanged;
    (void)valuesOfContinuousStatesChanged; (void)nextEventTimeDefined; (void)nextEventTime;
    return tf3_unsupported(instance, "fmi3UpdateDiscreteStates (no Event Mode)");
}

/* ------------------------------------------------------------------ Model Exchange (not provided) */

fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance instance) {
    return tf3_unsupported(instance, "fmi3EnterContinuousTimeMode");
}

fmi3Status fmi3CompletedIntegratorStep(fmi3Instance instance, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi3Boolean *enterEventMode, fmi3Boolean *terminateSimulation) {
    (void)noSetFMUStatePriorToCurrentPoint; (void)enterEventMode; (void)terminateSimulation;
    return tf3_unsupported(instance, "fmi3CompletedIntegratorStep");
}

fmi3Status fmi3SetTime(fmi3Instance instance, fmi3Float64 time) {
    (void)time;
    return tf3_unsupported(instance, "fmi3SetTime");
}

fmi3Status fmi3SetContinuousStates(fmi3Instance instance, const fmi3Float64 continuousStates[],
                                   size_t nContinuousStates) {
    (void)continuousStates; (void)nContinuousStates;
    return tf3_unsupported(instance, "fmi3SetContinuousStates");
}

fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance instance, fmi3Float64 derivatives[],
                                             size_t nContinuousStates) {
    (void)derivatives; (void)nContinuousStates;
    return tf3_unsupported(instance, "fmi3GetContinuousStateDerivatives");
}

fmi3Status fmi3GetEventIndicators(fmi3Instance instance, fmi3Float64 eventIndicators[], size_t nEventIndicators) {
    (void)eventIndicators; (void)nEventIndicators;
    return tf3_unsupported(instance, "fmi3GetEventIndicators");
}

fmi3Status fmi3GetContinuousStates(fmi3Instance instance, fmi3Float64 continuousStates[],
                                   size_t nContinuousStates) {
    (void)continuousStates; (void)nContinuousStates;
    return tf3_unsupported(instance, "fmi3GetContinuousStates");
}

fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance instance, fmi3Float64 nominals[],
                                             size_t nContinuousStates) {
    (void)nominals; (void)nContinuousStates;
    return tf3_unsupported(instance, "fmi3GetNominalsOfContinuousStates");
}

/* The FMU has neither: answering 0 is true and harmless. */
fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t *nEventIndicators) {
    if (!instance || !nEventIndicators) return fmi3Error;
    *nEventIndicators = 0;
    return fmi3OK;
}

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t *nContinuousStates) {
    if (!instance || !nContinuousStates) return fmi3Error;
    *nContinuousStates = 0;
    return fmi3OK;
}

/* ------------------------------------------------------------------ Co-Simulation */

fmi3Status fmi3EnterStepMode(fmi3Instance instance) {
    TfInstance *inst = TF3_INST(instance);
    if (!inst) return fmi3Error;
    if (inst->mode == TF_MODE_STEP) return fmi3OK; /* already there: no Event Mode to leave */
    return (fmi3Status)tf_allowed(inst, "fmi3EnterStepMode", TF_M(TF_MODE_STEP));
}

fmi3Status fmi3GetOutputDerivatives(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                                    const fmi3Int32 orders[], fmi3Float64 values[], size_t nValues) {
    (void)vr; (void)orders; (void)values; (void)nValues;
    if (instance && nvr == 0) return fmi3OK;
    return tf3_unsupported(instance, "fmi3GetOutputDerivatives (maxOutputDerivativeOrder=0)");
}

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint,
                      fmi3Float64 communicationStepSize, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                      fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation,
                      fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime) {
    bool terminate;
    double last_ok;
    TfStatus s;
    (void)noSetFMUStatePriorToCurrentPoint;
    if (!instance) return fmi3Error;
    s = tf_do_step(TF3_INST(instance), "fmi3DoStep", currentCommunicationPoint, communicationStepSize,
                   &terminate, &last_ok);
    if (eventHandlingNeeded) *eventHandlingNeeded = fmi3False;
    if (earlyReturn) *earlyReturn = fmi3False;
    if (terminateSimulation) *terminateSimulation = terminate;
    if (lastSuccessfulTime) *lastSuccessfulTime = last_ok;
    return (fmi3Status)s;
}

fmi3Status fmi3ActivateModelPartition(fmi3Instance instance, fmi3ValueReference clockReference,
                                      fmi3Float64 activationTime) {
    (void)clockReference; (void)activationTime;
    return tf3_unsupported(instance, "fmi3ActivateModelPartition");
}

#endif /* TF_FMI3_H */
