/* fmu_core.h - what the FMI 2.0 layer (fmi2_cs.c) and the FMI 3.0 layer (fmi3_cs.c) share:
 * the instance's states, the model data's start values, the outputs of Initialization
 * Mode, the causality check of a set, value-reference lookup, leaving Initialization Mode,
 * restoring and (de)serializing an FMU state, and the step with its divergence guard.
 *
 * Included by exactly one of those two files in each FMU (so the non-static
 * fmu_check_range/positive of fmi2_cs.h are defined once), after model.h and after it
 * defines FMU_API_PREFIX ("fmi2" / "fmi3": the function names in messages). Each layer
 * defines fmu_log itself: the messages go to its own version's logger.
 */
#ifndef RTCOSIM_FMU_CORE_H
#define RTCOSIM_FMU_CORE_H

#include <math.h>
#include <stdint.h>
#include <string.h>

#define IN_INST (1 << ST_INSTANTIATED)
#define IN_INIT (1 << ST_INITIALIZATION)
#define IN_STEP (1 << ST_STEP)
#define IN_TERM (1 << ST_TERMINATED)
#define IN_ERR (1 << ST_ERROR)
#define IN_ANY (IN_INST | IN_INIT | IN_STEP | IN_TERM | IN_ERR)

static const char *const STATE_NAME[] = {"Instantiated", "Initialization Mode", "Step Mode", "Terminated",
                                         "an error state"};

/* Nonzero (and logged) when `fn` is not allowed in the instance's current state. */
static int wrong_state(Instance *inst, const char *fn, int allowed) {
    if (!inst) return 1;
    if ((1 << inst->state) & allowed) return 0;
    fmu_log(inst, fmi2Error, "logStatusError", "%s must not be called in %s", fn, STATE_NAME[inst->state]);
    return 1;
}

int fmu_check_range(Instance *inst, int index, double lo, double hi) {
    double v = inst->d.r[index];
    if (v >= lo && v <= hi) return 0; /* a NaN fails both */
    fmu_log(inst, fmi2Error, "logStatusError", "parameter %s = %g is outside its valid range [%g, %g]",
            REAL_NAME[index], v, lo, hi);
    return 1;
}

int fmu_check_positive(Instance *inst, int index) {
    double v = inst->d.r[index];
    if (v > 0.0 && !isinf(v)) return 0;
    fmu_log(inst, fmi2Error, "logStatusError", "parameter %s = %g must be positive and finite", REAL_NAME[index], v);
    return 1;
}

/* The data of a fresh (or reset) instance: the start values, the rest zero. */
static void reset_data(Instance *inst) {
    int k;
    memset(&inst->d, 0, sizeof inst->d);
    for (k = 0; k < N_REAL; k++) inst->d.r[k] = REAL_START[k];
    for (k = 0; k < N_INTEGER; k++) inst->d.i[k] = INTEGER_START[k];
    for (k = 0; k < N_BOOLEAN; k++) inst->d.b[k] = BOOLEAN_START[k] ? fmi2True : fmi2False;
    inst->init_dirty = 1;
}

/* In Initialization Mode the outputs follow from the parameters: recompute them when a
 * value was set since the last model_initialize. */
static int refresh_outputs(Instance *inst) {
    if (inst->state != ST_INITIALIZATION || !inst->init_dirty) return 0;
    if (model_initialize(inst) != 0) return 1;
    inst->init_dirty = 0;
    return 0;
}

/* Whether `fn` may set the variable `name` of causality kind `kind` now (logged when not). */
static int may_set(Instance *inst, const char *fn, int kind, const char *name) {
    if (kind == KIND_OUTPUT || kind == KIND_LOCAL) {
        fmu_log(inst, fmi2Error, "logStatusError", "%s: %s is not an input or parameter and cannot be set", fn, name);
        return 0;
    }
    if (kind == KIND_FIXED && inst->state != ST_INSTANTIATED && inst->state != ST_INITIALIZATION) {
        fmu_log(inst, fmi2Error, "logStatusError",
                "%s: fixed parameter %s can only be set before " FMU_API_PREFIX "ExitInitializationMode", fn, name);
        return 0;
    }
    return 1;
}

/* Index into d.i / d.b of an Integer / Boolean value reference, or -1. */
static long int_index(unsigned int vr) {
    long idx = (long)vr - (long)VR_INTEGER_BASE;
    return idx >= 0 && idx < (long)N_INTEGER ? idx : -1;
}

static long bool_index(unsigned int vr) {
    long idx = (long)vr - (long)VR_BOOLEAN_BASE;
    return idx >= 0 && idx < (long)N_BOOLEAN ? idx : -1;
}

/* ExitInitializationMode: the model's initialization (parameter checks, initial state and
 * outputs), then Step Mode; nonzero (logged, error state) when the model refused. */
static int exit_initialization(Instance *inst) {
    if (model_initialize(inst) != 0) {
        fmu_log(inst, fmi2Error, "logStatusError", "initialization failed: see the messages above");
        inst->state = ST_ERROR;
        return 1;
    }
    inst->init_dirty = 0;
    inst->state = ST_STEP; /* co-simulation without event mode: straight into Step Mode */
    return 0;
}

/* SetFMUState: the snapshot's data back; a terminated or failed instance can step again. */
static void restore_state(Instance *inst, const void *snapshot) {
    memcpy(&inst->d, snapshot, sizeof(ModelData));
    if (inst->state == ST_TERMINATED || inst->state == ST_ERROR) inst->state = ST_STEP;
    inst->init_dirty = 0;
}

/* A serialized FMU state: a header {magic, sizeof(ModelData)} (the magic is the layer's, so a
 * state of the other FMI version or of another FMU is refused), then the model data's bytes. */
#define STATE_HEADER_BYTES (2 * sizeof(uint32_t))
#define SERIALIZED_STATE_BYTES (STATE_HEADER_BYTES + sizeof(ModelData))

static void serialize_state(unsigned char *out, uint32_t magic, const void *snapshot) {
    uint32_t header[2] = {magic, (uint32_t)sizeof(ModelData)};
    memcpy(out, header, sizeof header);
    memcpy(out + sizeof header, snapshot, sizeof(ModelData));
}

/* Whether `in` (SERIALIZED_STATE_BYTES long) is a state this layer serialized for this FMU. */
static int is_serialized_state(const unsigned char *in, uint32_t magic) {
    uint32_t header[2];
    memcpy(header, in, sizeof header);
    return header[0] == magic && header[1] == sizeof(ModelData);
}

static void deserialize_state(const unsigned char *in, void *snapshot) {
    memcpy(snapshot, in + STATE_HEADER_BYTES, sizeof(ModelData));
}

/* One step of size h from t (checked by the caller), called by `fn` (DoStep): the model's
 * step, then every Real must be finite. Nonzero (error state) when the model failed or
 * diverged; else the instance's time is t + h. */
static int step_model(Instance *inst, const char *fn, double t, double h) {
    int k;
    if (fabs(t - inst->d.time) > 1e-9 * (1.0 + fabs(inst->d.time)))
        fmu_log(inst, fmi2OK, "logAll", "%s at t=%.9g while the FMU is at t=%.9g", fn, t, inst->d.time);
    if (model_do_step(inst, t, h) != 0) {
        inst->state = ST_ERROR;
        return 1;
    }
    for (k = 0; k < N_REAL; k++) {
        if (!isfinite(inst->d.r[k])) {
            fmu_log(inst, fmi2Error, "logStatusError", "t=%.6f: %s became %g; the model diverged", t + h,
                    REAL_NAME[k], inst->d.r[k]);
            inst->state = ST_ERROR;
            return 1;
        }
    }
    inst->d.time = t + h;
    return 0;
}

#endif
