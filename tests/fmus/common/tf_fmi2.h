/* tf_fmi2.h - the FMI 2.0 Co-Simulation functions of a test FMU.
 *
 * Include once, at the end of the model's source, after `static const TfModel TF_MODEL`.
 * Model Exchange and the optional Co-Simulation features (asynchronous steps, input
 * derivatives, directional derivatives) are not provided: those functions log and
 * return fmi2Error.
 */
#ifndef TF_FMI2_H
#define TF_FMI2_H

#if TF_FMI_VERSION != 2
#error "tf_fmi2.h needs TF_FMI_VERSION 2"
#endif

#define TF2_INST(c) ((TfInstance *)(c))

static fmi2Status tf2_unsupported(fmi2Component c, const char *fn) {
    if (!c) return fmi2Error;
    TF_LOG(TF2_INST(c), TF_ERROR, "%s: not supported by %s (a Co-Simulation FMU without this capability)",
           fn, TF_MODEL.model_identifier);
    return fmi2Error;
}

/* ------------------------------------------------------------------ common functions */

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }

const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[]) {
    if (!c) return fmi2Error;
    return (fmi2Status)tf_set_debug_logging(TF2_INST(c), "fmi2SetDebugLogging", loggingOn != fmi2False,
                                            nCategories, categories);
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
    fmi2CallbackLogger logger = functions ? functions->logger : NULL;
    fmi2ComponentEnvironment env = functions ? functions->componentEnvironment : NULL;
    const char *name = instanceName ? instanceName : "";
    TfInstance *inst;
    (void)fmuResourceLocation;
    (void)visible;
    if (TF_MODEL.on_call) TF_MODEL.on_call("Instantiate");
    if (fmuType != fmi2CoSimulation) {
        if (logger)
            logger(env, name, fmi2Error, "logStatusError",
                   "fmi2Instantiate: %s is a Co-Simulation FMU; fmuType %d is not supported",
                   TF_MODEL.model_identifier, (int)fmuType);
        return NULL;
    }
    if (!fmuGUID || strcmp(fmuGUID, TF_MODEL.token) != 0) {
        if (logger)
            logger(env, name, fmi2Error, "logStatusError",
                   "fmi2Instantiate: GUID \"%s\" does not match %s's \"%s\"",
                   fmuGUID ? fmuGUID : "(null)", TF_MODEL.model_identifier, TF_MODEL.token);
        return NULL;
    }
    inst = tf_alloc(&TF_MODEL, name, loggingOn != fmi2False);
    if (!inst) {
        if (logger) logger(env, name, fmi2Error, "logStatusError", "fmi2Instantiate: out of memory");
        return NULL;
    }
    inst->logger = logger;
    inst->log_env = env;
    if (!tf_setup(inst)) {
        tf_free(inst);
        return NULL;
    }
    TF_LOG(inst, TF_OK, "fmi2Instantiate: instance of %s created", TF_MODEL.model_identifier);
    return inst;
}

void fmi2FreeInstance(fmi2Component c) { tf_free(TF2_INST(c)); }

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    TfInstance *inst = TF2_INST(c);
    TfStatus s;
    (void)toleranceDefined;
    (void)tolerance;
    if (!inst) return fmi2Error;
    s = tf_allowed(inst, "fmi2SetupExperiment", TF_M(TF_MODE_INSTANTIATED));
    if (s != TF_OK) return (fmi2Status)s;
    if (!isfinite(startTime) || (stopTimeDefined && !(stopTime >= startTime))) {
        TF_LOG(inst, TF_ERROR, "fmi2SetupExperiment: invalid times (startTime=%g, stopTime=%g)", startTime, stopTime);
        return fmi2Error;
    }
    inst->start_time = startTime;
    inst->time = startTime;
    inst->last_successful_time = startTime;
    inst->stop_time_defined = stopTimeDefined != fmi2False;
    inst->stop_time = stopTime;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    if (!c) return fmi2Error;
    return (fmi2Status)tf_enter_init(TF2_INST(c), "fmi2EnterInitializationMode");
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    if (!c) return fmi2Error;
    return (fmi2Status)tf_exit_init(TF2_INST(c), "fmi2ExitInitializationMode");
}

fmi2Status fmi2Terminate(fmi2Component c) {
    if (!c) return fmi2Error;
    return (fmi2Status)tf_terminate(TF2_INST(c), "fmi2Terminate");
}

fmi2Status fmi2Reset(fmi2Component c) {
    if (!c) return fmi2Error;
    return (fmi2Status)tf_reset(TF2_INST(c), "fmi2Reset");
}

/* ------------------------------------------------------------------ get and set */

#define TF2_GET_BODY(FN, TFTYPE, ASSIGN)                                                   \
    TfInstance *inst = TF2_INST(c);                                                        \
    size_t i;                                                                              \
    TfStatus s;                                                                            \
    if (!inst) return fmi2Error;                                                           \
    s = tf_begin_access(inst, FN, false, nvr, vr, value);                                  \
    if (s != TF_OK) return (fmi2Status)s;                                                  \
    for (i = 0; i < nvr; i++)                                                              \
        if (!tf_lookup(inst, FN, vr[i], TFTYPE)) return fmi2Error;                         \
    for (i = 0; i < nvr; i++) { ASSIGN; }                                                  \
    return fmi2OK;

#define TF2_SET_BODY(FN, TFTYPE, ASSIGN)                                                   \
    TfInstance *inst = TF2_INST(c);                                                        \
    size_t i;                                                                              \
    TfStatus s;                                                                            \
    if (!inst) return fmi2Error;                                                           \
    s = tf_begin_access(inst, FN, true, nvr, vr, value);                                   \
    if (s != TF_OK) return (fmi2Status)s;                                                  \
    for (i = 0; i < nvr; i++) {                                                            \
        const TfVar *var = tf_lookup(inst, FN, vr[i], TFTYPE);                             \
        if (!var || !tf_settable(inst, FN, var)) return fmi2Error;                         \
    }                                                                                      \
    for (i = 0; i < nvr; i++) { ASSIGN; }                                                  \
    return fmi2OK;

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
    TF2_GET_BODY("fmi2GetReal", TF_F64, value[i] = inst->v[vr[i]].f64)
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[]) {
    TF2_GET_BODY("fmi2GetInteger", TF_I32, value[i] = inst->v[vr[i]].i32)
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[]) {
    TF2_GET_BODY("fmi2GetBoolean", TF_BOOL, value[i] = inst->v[vr[i]].b ? fmi2True : fmi2False)
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[]) {
    TF2_GET_BODY("fmi2GetString", TF_STR, value[i] = inst->v[vr[i]].s)
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[]) {
    TF2_SET_BODY("fmi2SetReal", TF_F64, inst->v[vr[i]].f64 = value[i])
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[]) {
    TF2_SET_BODY("fmi2SetInteger", TF_I32, inst->v[vr[i]].i32 = value[i])
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[]) {
    TF2_SET_BODY("fmi2SetBoolean", TF_BOOL, inst->v[vr[i]].b = value[i] != fmi2False)
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[]) {
    TfInstance *inst = TF2_INST(c);
    size_t i;
    TfStatus s;
    if (!inst) return fmi2Error;
    s = tf_begin_access(inst, "fmi2SetString", true, nvr, vr, value);
    if (s != TF_OK) return (fmi2Status)s;
    for (i = 0; i < nvr; i++) {
        const TfVar *var = tf_lookup(inst, "fmi2SetString", vr[i], TF_STR);
        if (!var || !tf_settable(inst, "fmi2SetString", var)) return fmi2Error;
        if (!value[i]) {
            TF_LOG(inst, TF_ERROR, "fmi2SetString: NULL string for %s", var->name);
            return fmi2Error;
        }
    }
    for (i = 0; i < nvr; i++) {
        if (!tf_set_string(inst, vr[i], value[i])) {
            TF_LOG(inst, TF_ERROR, "fmi2SetString: out of memory");
            return fmi2Error;
        }
    }
    return fmi2OK;
}

/* ------------------------------------------------------------------ FMU state */

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    if (!c) return fmi2Error;
    return (fmi2Status)tf_state_get(TF2_INST(c), "fmi2GetFMUstate", (TfState **)FMUstate);
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate) {
    if (!c) return fmi2Error;
    return (fmi2Status)tf_state_set(TF2_INST(c), "fmi2SetFMUstate", (const TfState *)FMUstate);
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    if (!c) return fmi2Error;
    if (!FMUstate || !*FMUstate) return fmi2OK;
    if (!tf_state_valid(TF2_INST(c), "fmi2FreeFMUstate", (const TfState *)*FMUstate)) return fmi2Error;
    tf_state_free((TfState *)*FMUstate);
    *FMUstate = NULL;
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size) {
    TfInstance *inst = TF2_INST(c);
    if (!inst) return fmi2Error;
    if (!size || !tf_state_valid(inst, "fmi2SerializedFMUstateSize", (const TfState *)FMUstate))
        return fmi2Error;
    *size = tf_state_size((const TfState *)FMUstate);
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[],
                                 size_t size) {
    if (!c) return fmi2Error;
    return (fmi2Status)tf_state_serialize(TF2_INST(c), "fmi2SerializeFMUstate", (const TfState *)FMUstate,
                                          (unsigned char *)serializedState, size);
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *FMUstate) {
    if (!c) return fmi2Error;
    return (fmi2Status)tf_state_deserialize(TF2_INST(c), "fmi2DeSerializeFMUstate",
                                            (const unsigned char *)serializedState, size,
                                            (TfState **)FMUstate);
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[],
                                        size_t nUnknown, const fmi2ValueReference vKnown_ref[],
                                        size_t nKnown, const fmi2Real dvKnown[], fmi2Real dvUnknown[]) {
    (void)vUnknown_ref; (void)nUnknown; (void)vKnown_ref; (void)nKnown; (void)dvKnown; (void)dvUnknown;
    return tf2_unsupported(c, "fmi2GetDirectionalDerivative");
}

/* ------------------------------------------------------------------ Model Exchange (not provided) */

fmi2Status fmi2EnterEventMode(fmi2Component c) { return tf2_unsupported(c, "fmi2EnterEventMode"); }

fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *eventInfo) {
    (void)eventInfo;
    return tf2_unsupported(c, "fmi2NewDiscreteStates");
}

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) {
    return tf2_unsupported(c, "fmi2EnterContinuousTimeMode");
}

fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi2Boolean *enterEventMode, fmi2Boolean *terminateSimulation) {
    (void)noSetFMUStatePriorToCurrentPoint; (void)enterEventMode; (void)terminateSimulation;
    return tf2_unsupported(c, "fmi2CompletedIntegratorStep");
}

fmi2Status fmi2SetTime(fmi2Component c, fmi2Real time) {
    (void)time;
    return tf2_unsupported(c, "fmi2SetTime");
}

fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx) {
    (void)x; (void)nx;
    return tf2_unsupported(c, "fmi2SetContinuousStates");
}

fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real derivatives[], size_t nx) {
    (void)derivatives; (void)nx;
    return tf2_unsupported(c, "fmi2GetDerivatives");
}

fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real eventIndicators[], size_t ni) {
    (void)eventIndicators; (void)ni;
    return tf2_unsupported(c, "fmi2GetEventIndicators");
}

fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx) {
    (void)x; (void)nx;
    return tf2_unsupported(c, "fmi2GetContinuousStates");
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x_nominal[], size_t nx) {
    (void)x_nominal; (void)nx;
    return tf2_unsupported(c, "fmi2GetNominalsOfContinuousStates");
}

/* ------------------------------------------------------------------ Co-Simulation */

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[]) {
    (void)vr; (void)order; (void)value;
    if (c && nvr == 0) return fmi2OK;
    return tf2_unsupported(c, "fmi2SetRealInputDerivatives");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[]) {
    (void)vr; (void)order; (void)value;
    if (c && nvr == 0) return fmi2OK;
    return tf2_unsupported(c, "fmi2GetRealOutputDerivatives");
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    bool terminate;
    double last_ok;
    (void)noSetFMUStatePriorToCurrentPoint;
    if (!c) return fmi2Error;
    return (fmi2Status)tf_do_step(TF2_INST(c), "fmi2DoStep", currentCommunicationPoint,
                                  communicationStepSize, &terminate, &last_ok);
}

fmi2Status fmi2CancelStep(fmi2Component c) {
    if (!c) return fmi2Error;
    TF_LOG(TF2_INST(c), TF_ERROR, "fmi2CancelStep: no asynchronous step is running (doStep never returns fmi2Pending)");
    return fmi2Error;
}

/* Per FMI 2.0: a status the slave cannot provide is answered with fmi2Discard. */
static fmi2Status tf2_status_unavailable(fmi2Component c, const char *fn, fmi2StatusKind s) {
    TF_LOG(TF2_INST(c), TF_OK, "%s: status kind %d is not provided", fn, (int)s);
    return fmi2Discard;
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    if (!c || !value) return fmi2Error;
    return tf2_status_unavailable(c, "fmi2GetStatus", s);
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    if (!c || !value) return fmi2Error;
    if (s == fmi2LastSuccessfulTime) {
        *value = TF2_INST(c)->last_successful_time;
        return fmi2OK;
    }
    return tf2_status_unavailable(c, "fmi2GetRealStatus", s);
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) {
    if (!c || !value) return fmi2Error;
    return tf2_status_unavailable(c, "fmi2GetIntegerStatus", s);
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    if (!c || !value) return fmi2Error;
    if (s == fmi2Terminated) {
        *value = TF2_INST(c)->terminate_requested ? fmi2True : fmi2False;
        return fmi2OK;
    }
    return tf2_status_unavailable(c, "fmi2GetBooleanStatus", s);
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
    if (!c || !value) return fmi2Error;
    return tf2_status_unavailable(c, "fmi2GetStringStatus", s);
}

#endif /* TF_FMI2_H */
