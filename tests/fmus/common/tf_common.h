/* tf_common.h - the shared core of rtcosim's own test FMUs.
 *
 * Every test FMU is one C translation unit:
 *
 *     #define TF_FMI_VERSION 2            (or 3)
 *     #include "tf_common.h"
 *     ... variable table, model hooks, `static const TfModel TF_MODEL = {...};`
 *     #include "tf_fmi2.h"                (or "tf_fmi3.h": the exported FMI functions)
 *
 * Everything but the FMI functions is `static`, so two test FMUs loaded into one
 * process can never bind to each other's internals.
 *
 * Conventions shared by all test FMUs:
 *  - value references are 0..n-1 and index the variable table; VR 0 is `time`
 *    (causality "independent");
 *  - an FMI 3 array variable (Float64 only) of n elements is its table entry (with
 *    `n` set) followed by n-1 TF_ELEMENT entries, one value slot per element in
 *    row-major order; the element slots' indices are value references the model
 *    description leaves out (the next variable's VR is the array's VR + n), so get/set
 *    of an element slot is refused, and FMU state and serialization need nothing more;
 *  - outputs are recomputed by the model's `calculate` hook before every get, so direct
 *    feedthrough always reflects the inputs set last;
 *  - messages with status warning or worse are always passed to the logger; plain
 *    information messages (category logEvents) only with debug logging on;
 *  - the FMU's time is the master's currentCommunicationPoint; a doStep whose
 *    currentCommunicationPoint differs from the end of the previous step (beyond
 *    1e-9 relative) is refused with an error, as it means the master lost track of time.
 */
#ifndef TF_COMMON_H
#define TF_COMMON_H

#ifndef _POSIX_C_SOURCE
#define _POSIX_C_SOURCE 200809L /* nanosleep */
#endif

#include <math.h>
#include <stdarg.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#if !defined(TF_FMI_VERSION)
#error "define TF_FMI_VERSION as 2 or 3 before including tf_common.h"
#elif TF_FMI_VERSION == 2
#include "fmi2Functions.h"
#elif TF_FMI_VERSION == 3
#include "fmi3Functions.h"
#else
#error "TF_FMI_VERSION must be 2 or 3"
#endif

/* Same numbering as fmi2Status and fmi3Status. */
typedef enum { TF_OK = 0, TF_WARNING = 1, TF_DISCARD = 2, TF_ERROR = 3, TF_FATAL = 4 } TfStatus;

/* FMI 2: Real = TF_F64, Integer = TF_I32, Boolean = TF_BOOL, String = TF_STR. */
typedef enum {
    TF_F64, TF_F32, TF_I8, TF_U8, TF_I16, TF_U16, TF_I32, TF_U32, TF_I64, TF_U64, TF_BOOL, TF_STR
} TfType;

/* TF_ELEMENT: a further element of the array entry before it (not a variable). */
typedef enum { TF_PARAMETER, TF_INPUT, TF_OUTPUT, TF_INDEPENDENT, TF_ELEMENT } TfCausality;
typedef enum { TF_FIXED, TF_TUNABLE, TF_DISCRETE, TF_CONTINUOUS } TfVariability;

typedef union {
    double f64;
    float f32;
    int8_t i8;
    uint8_t u8;
    int16_t i16;
    uint16_t u16;
    int32_t i32;
    uint32_t u32;
    int64_t i64;
    uint64_t u64;
    bool b;
    const char *s; /* in an instance: owned by the instance (malloc'ed copy) */
} TfValue;

typedef struct {
    unsigned vr; /* must equal the index in the table */
    const char *name;
    TfType type;
    TfCausality causality;
    TfVariability variability;
    TfValue start; /* as in modelDescription.xml; outputs without a start use 0 */
    unsigned n;    /* FMI 3 array: number of elements (this entry is the first); 0 or 1: scalar */
} TfVar;

/* Number of values a variable holds: its element count for an array, else 1. */
static size_t tf_elements(const TfVar *var) { return var->n > 1 ? var->n : 1; }

typedef enum {
    TF_MODE_INSTANTIATED, TF_MODE_INIT, TF_MODE_STEP, TF_MODE_TERMINATED, TF_MODE_ERROR, TF_MODE_FATAL
} TfMode;

#define TF_M(mode) (1u << (mode))
#define TF_ANY_BUT_FATAL (TF_M(TF_MODE_INSTANTIATED) | TF_M(TF_MODE_INIT) | TF_M(TF_MODE_STEP) | \
                          TF_M(TF_MODE_TERMINATED) | TF_M(TF_MODE_ERROR))

typedef struct TfInstance TfInstance;

/* What a do_step hook reports besides its status. */
typedef struct {
    bool terminate;              /* the FMU asks the master to end the simulation */
    double last_successful_time; /* preset to the step's start; used with TF_DISCARD */
    bool stopped_early;          /* with TF_OK: the step ended at last_successful_time, not t + h */
} TfStepResult;

typedef struct {
    const char *model_identifier;
    const char *token; /* FMI 2 guid / FMI 3 instantiationToken */
    const TfVar *vars;
    size_t nvars;
    /* Outputs from inputs, parameters and state; called before every get and at the
     * end of initialization (while the mode is still TF_MODE_INIT). Optional. */
    void (*calculate)(TfInstance *inst);
    TfStatus (*enter_init)(TfInstance *inst); /* optional */
    TfStatus (*exit_init)(TfInstance *inst);  /* optional; before the final calculate */
    /* One communication step from t to t+h; the core advances time. Optional. */
    TfStatus (*do_step)(TfInstance *inst, double t, double h, TfStepResult *result);
    /* Optional: called first in every life-cycle call with the call's name without its
     * fmi2/fmi3 prefix ("Instantiate", "EnterInitializationMode", "ExitInitializationMode",
     * "Terminate", "FreeInstance"), so a test FMU can misbehave in any of them. */
    void (*on_call)(const char *call);
} TfModel;

struct TfInstance {
    char *name;
    const TfModel *model;
    TfMode mode;
    bool logging_on;
    bool log_events; /* category logEvents enabled */
    double time;
    double start_time;
    double stop_time;
    bool stop_time_defined;
    bool terminate_requested;
    double last_successful_time;
    TfValue *v; /* nvars values, indexed by value reference */
#if TF_FMI_VERSION == 2
    fmi2CallbackLogger logger;
    fmi2ComponentEnvironment log_env;
#else
    fmi3LogMessageCallback log_message;
    fmi3InstanceEnvironment log_env;
#endif
};

/* ------------------------------------------------------------------ logging */

static const char *tf_category(TfStatus status) {
    switch (status) {
    case TF_OK: return "logEvents";
    case TF_WARNING: return "logStatusWarning";
    case TF_DISCARD: return "logStatusDiscard";
    case TF_ERROR: return "logStatusError";
    default: return "logStatusFatal";
    }
}

static bool tf_log_wanted(const TfInstance *inst, TfStatus status) {
    if (status >= TF_WARNING) return true;
    return inst->logging_on && inst->log_events;
}

#if TF_FMI_VERSION == 2
/* FMI 2's logger is printf-like: it gets the format and the arguments as they are. */
#define TF_LOG(inst, status, ...)                                                          \
    do {                                                                                   \
        TfInstance *tf_log_inst_ = (inst);                                                 \
        TfStatus tf_log_status_ = (status);                                                \
        if (tf_log_inst_->logger && tf_log_wanted(tf_log_inst_, tf_log_status_))           \
            tf_log_inst_->logger(tf_log_inst_->log_env, tf_log_inst_->name,                \
                                 (fmi2Status)tf_log_status_, tf_category(tf_log_status_),  \
                                 __VA_ARGS__);                                             \
    } while (0)
#else
/* FMI 3's logMessage takes a finished message. */
static void tf_log3(TfInstance *inst, TfStatus status, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));
static void tf_log3(TfInstance *inst, TfStatus status, const char *fmt, ...) {
    char buf[1024];
    va_list ap;
    if (!inst->log_message || !tf_log_wanted(inst, status)) return;
    va_start(ap, fmt);
    vsnprintf(buf, sizeof buf, fmt, ap);
    va_end(ap);
    inst->log_message(inst->log_env, (fmi3Status)status, tf_category(status), buf);
}
#define TF_LOG(inst, status, ...) tf_log3((inst), (status), __VA_ARGS__)
#endif

/* ------------------------------------------------------------------ helpers */

static char *tf_strdup(const char *s) {
    size_t n;
    char *p;
    if (!s) s = "";
    n = strlen(s) + 1;
    p = (char *)malloc(n);
    if (p) memcpy(p, s, n);
    return p;
}

static const char *tf_mode_name(TfMode mode) {
    static const char *names[] = {"Instantiated", "Initialization Mode", "Step Mode",
                                  "Terminated", "Error", "Fatal"};
    return (unsigned)mode < sizeof names / sizeof names[0] ? names[mode] : "?";
}

static const char *tf_type_name(TfType type) {
#if TF_FMI_VERSION == 2
    switch (type) {
    case TF_F64: return "Real";
    case TF_I32: return "Integer";
    case TF_BOOL: return "Boolean";
    case TF_STR: return "String";
    default: return "?";
    }
#else
    static const char *names[] = {"Float64", "Float32", "Int8", "UInt8", "Int16", "UInt16",
                                  "Int32", "UInt32", "Int64", "UInt64", "Boolean", "String"};
    return (unsigned)type < sizeof names / sizeof names[0] ? names[type] : "?";
#endif
}

static void tf_free_strings(const TfModel *model, TfValue *v) {
    size_t i;
    for (i = 0; i < model->nvars; i++) {
        if (model->vars[i].type == TF_STR) {
            free((void *)v[i].s);
            v[i].s = NULL;
        }
    }
}

/* Deep copy of a value array (strings duplicated). false if out of memory. */
static bool tf_copy_values(const TfModel *model, TfValue *dst, const TfValue *src) {
    size_t i;
    bool ok = true;
    for (i = 0; i < model->nvars; i++) {
        if (model->vars[i].type == TF_STR) {
            dst[i].s = tf_strdup(src[i].s);
            if (!dst[i].s) ok = false;
        } else {
            dst[i] = src[i];
        }
    }
    return ok;
}

/* Replace a string variable's value by a copy of s. */
static bool tf_set_string(TfInstance *inst, unsigned vr, const char *s) {
    char *copy;
    if (inst->v[vr].s && s && strcmp(inst->v[vr].s, s) == 0) return true;
    copy = tf_strdup(s);
    if (!copy) return false;
    free((void *)inst->v[vr].s);
    inst->v[vr].s = copy;
    return true;
}

static bool tf_apply_start_values(TfInstance *inst) {
    size_t i;
    const TfModel *m = inst->model;
    tf_free_strings(m, inst->v);
    for (i = 0; i < m->nvars; i++) inst->v[i] = m->vars[i].start;
    for (i = 0; i < m->nvars; i++) {
        if (m->vars[i].type == TF_STR) inst->v[i].s = NULL;
    }
    for (i = 0; i < m->nvars; i++) {
        if (m->vars[i].type == TF_STR && !tf_set_string(inst, (unsigned)i, m->vars[i].start.s))
            return false;
    }
    return true;
}

/* ------------------------------------------------------------------ instance life cycle */

/* Allocates an instance; the front end sets the logger, then calls tf_setup. */
static TfInstance *tf_alloc(const TfModel *model, const char *name, bool logging_on) {
    TfInstance *inst = (TfInstance *)calloc(1, sizeof *inst);
    if (!inst) return NULL;
    inst->model = model;
    inst->name = tf_strdup(name);
    inst->v = (TfValue *)calloc(model->nvars ? model->nvars : 1, sizeof(TfValue));
    if (!inst->name || !inst->v) {
        free(inst->name);
        free(inst->v);
        free(inst);
        return NULL;
    }
    inst->logging_on = logging_on;
    inst->log_events = true;
    inst->mode = TF_MODE_INSTANTIATED;
    return inst;
}

static void tf_free(TfInstance *inst) {
    if (!inst) return;
    if (inst->model->on_call) inst->model->on_call("FreeInstance");
    tf_free_strings(inst->model, inst->v);
    free(inst->v);
    free(inst->name);
    free(inst);
}

static void tf_reset_fields(TfInstance *inst) {
    inst->mode = TF_MODE_INSTANTIATED;
    inst->time = 0.0;
    inst->start_time = 0.0;
    inst->stop_time = 0.0;
    inst->stop_time_defined = false;
    inst->terminate_requested = false;
    inst->last_successful_time = 0.0;
}

/* Checks the variable table and applies the start values; false = unusable. */
static bool tf_setup(TfInstance *inst) {
    size_t i;
    const TfModel *m = inst->model;
    for (i = 0; i < m->nvars; i++) {
        if (m->vars[i].vr != i) {
            TF_LOG(inst, TF_ERROR, "%s: internal error: variable %s has value reference %u at index %u",
                   m->model_identifier, m->vars[i].name, m->vars[i].vr, (unsigned)i);
            return false;
        }
    }
    if (m->nvars == 0 || m->vars[0].causality != TF_INDEPENDENT || m->vars[0].type != TF_F64) {
        TF_LOG(inst, TF_ERROR, "%s: internal error: value reference 0 must be the Float64 time",
               m->model_identifier);
        return false;
    }
    for (i = 0; i < m->nvars; i++) { /* arrays: n-1 element entries of the same type follow */
        const TfVar *var = &m->vars[i];
        size_t k, n = tf_elements(var);
        bool bad = var->causality == TF_ELEMENT || (n > 1 && (TF_FMI_VERSION == 2 || var->type != TF_F64
                                                               || i + n > m->nvars));
        for (k = 1; !bad && k < n; k++)
            bad = m->vars[i + k].causality != TF_ELEMENT || m->vars[i + k].type != var->type;
        if (bad) {
            TF_LOG(inst, TF_ERROR, "%s: internal error: array variable table wrong at %s (value reference %u)",
                   m->model_identifier, var->name, var->vr);
            return false;
        }
        i += n - 1;
    }
    tf_reset_fields(inst);
    if (!tf_apply_start_values(inst)) {
        TF_LOG(inst, TF_ERROR, "%s: out of memory", m->model_identifier);
        return false;
    }
    return true;
}

/* Is `fn` allowed in the current mode? Logs and returns the status to give otherwise. */
static TfStatus tf_allowed(TfInstance *inst, const char *fn, unsigned mask) {
    if (mask & TF_M(inst->mode)) return TF_OK;
    if (inst->mode == TF_MODE_FATAL) {
        TF_LOG(inst, TF_FATAL, "%s: the instance is in a fatal state; only freeInstance is possible", fn);
        return TF_FATAL;
    }
    TF_LOG(inst, TF_ERROR, "%s: not allowed in %s", fn, tf_mode_name(inst->mode));
    return TF_ERROR;
}

static void tf_refresh(TfInstance *inst) {
    inst->v[0].f64 = inst->time;
    if (inst->model->calculate) inst->model->calculate(inst);
}

/* The variable with value reference vr if it exists and is of `type`; else logs, NULL. */
static const TfVar *tf_lookup(TfInstance *inst, const char *fn, unsigned vr, TfType type) {
    const TfVar *var;
    if (vr >= inst->model->nvars) {
        TF_LOG(inst, TF_ERROR, "%s: unknown value reference %u", fn, vr);
        return NULL;
    }
    var = &inst->model->vars[vr];
    if (var->causality == TF_ELEMENT) { /* inside an array: no variable has this VR */
        TF_LOG(inst, TF_ERROR, "%s: unknown value reference %u", fn, vr);
        return NULL;
    }
    if (var->type != type) {
        TF_LOG(inst, TF_ERROR, "%s: variable %s (value reference %u) is of type %s, not %s",
               fn, var->name, vr, tf_type_name(var->type), tf_type_name(type));
        return NULL;
    }
    return var;
}

static bool tf_settable(TfInstance *inst, const char *fn, const TfVar *var) {
    const char *why = NULL;
    switch (var->causality) {
    case TF_INPUT:
        if (inst->mode > TF_MODE_STEP) why = "inputs can be set before termination only";
        break;
    case TF_PARAMETER:
        if (var->variability == TF_TUNABLE) {
            if (inst->mode > TF_MODE_STEP) why = "parameters can be set before termination only";
        } else if (inst->mode > TF_MODE_INIT) {
            why = "it is a fixed parameter, settable only before the end of initialization";
        }
        break;
    case TF_OUTPUT: why = "it is an output"; break;
    default: why = "it is the independent variable"; break;
    }
    if (why) {
        TF_LOG(inst, TF_ERROR, "%s: cannot set %s in %s: %s", fn, var->name,
               tf_mode_name(inst->mode), why);
        return false;
    }
    return true;
}

/* Common checks of a get/set call; refreshes the outputs for a get. */
static TfStatus tf_begin_access(TfInstance *inst, const char *fn, bool is_set, size_t nvr,
                                const void *vr, const void *values) {
    TfStatus s = tf_allowed(inst, fn,
                            is_set ? TF_M(TF_MODE_INSTANTIATED) | TF_M(TF_MODE_INIT) | TF_M(TF_MODE_STEP)
                                   : TF_ANY_BUT_FATAL);
    if (s != TF_OK) return s;
    if (nvr > 0 && (!vr || !values)) {
        TF_LOG(inst, TF_ERROR, "%s: NULL array argument", fn);
        return TF_ERROR;
    }
    if (!is_set) tf_refresh(inst);
    return TF_OK;
}

static TfStatus tf_enter_init(TfInstance *inst, const char *fn) {
    if (inst->model->on_call) inst->model->on_call("EnterInitializationMode");
    TfStatus s = tf_allowed(inst, fn, TF_M(TF_MODE_INSTANTIATED));
    if (s != TF_OK) return s;
    inst->mode = TF_MODE_INIT;
    inst->time = inst->start_time;
    inst->last_successful_time = inst->start_time;
    s = inst->model->enter_init ? inst->model->enter_init(inst) : TF_OK;
    if (s == TF_ERROR) inst->mode = TF_MODE_ERROR;
    if (s >= TF_FATAL) { inst->mode = TF_MODE_FATAL; s = TF_FATAL; }
    TF_LOG(inst, TF_OK, "%s: %s at t=%g", fn, s <= TF_WARNING ? "entered Initialization Mode" : "failed", inst->time);
    return s;
}

static TfStatus tf_exit_init(TfInstance *inst, const char *fn) {
    if (inst->model->on_call) inst->model->on_call("ExitInitializationMode");
    TfStatus s = tf_allowed(inst, fn, TF_M(TF_MODE_INIT));
    if (s != TF_OK) return s;
    s = inst->model->exit_init ? inst->model->exit_init(inst) : TF_OK;
    if (s == TF_ERROR) { inst->mode = TF_MODE_ERROR; return s; }
    if (s >= TF_FATAL) { inst->mode = TF_MODE_FATAL; return TF_FATAL; }
    tf_refresh(inst);
    inst->mode = TF_MODE_STEP;
    TF_LOG(inst, TF_OK, "%s: entered Step Mode at t=%g", fn, inst->time);
    return s;
}

static TfStatus tf_terminate(TfInstance *inst, const char *fn) {
    if (inst->model->on_call) inst->model->on_call("Terminate");
    TfStatus s = tf_allowed(inst, fn, TF_M(TF_MODE_INIT) | TF_M(TF_MODE_STEP) |
                                      TF_M(TF_MODE_TERMINATED) | TF_M(TF_MODE_ERROR));
    if (s != TF_OK) return s;
    inst->mode = TF_MODE_TERMINATED;
    TF_LOG(inst, TF_OK, "%s: terminated at t=%g", fn, inst->time);
    return TF_OK;
}

static TfStatus tf_reset(TfInstance *inst, const char *fn) {
    TfStatus s = tf_allowed(inst, fn, TF_ANY_BUT_FATAL);
    if (s != TF_OK) return s;
    tf_reset_fields(inst);
    if (!tf_apply_start_values(inst)) {
        TF_LOG(inst, TF_FATAL, "%s: out of memory", fn);
        inst->mode = TF_MODE_FATAL;
        return TF_FATAL;
    }
    TF_LOG(inst, TF_OK, "%s: reset to the instantiated state", fn);
    return TF_OK;
}

/* One communication step. *terminate and *last_ok are always written. */
static TfStatus tf_do_step(TfInstance *inst, const char *fn, double t, double h,
                           bool *terminate, double *last_ok) {
    TfStepResult r;
    TfStatus s;
    *terminate = inst->terminate_requested;
    *last_ok = inst->time;
    s = tf_allowed(inst, fn, TF_M(TF_MODE_STEP));
    if (s != TF_OK) return s;
    if (inst->terminate_requested) {
        TF_LOG(inst, TF_ERROR, "%s: the FMU asked to end the simulation at t=%g; call terminate, not doStep",
               fn, inst->last_successful_time);
        return TF_ERROR;
    }
    if (!isfinite(t) || !isfinite(h) || h < 0.0) {
        TF_LOG(inst, TF_ERROR, "%s: invalid step (currentCommunicationPoint=%g, communicationStepSize=%g)",
               fn, t, h);
        return TF_ERROR;
    }
    if (fabs(t - inst->time) > 1e-9 * fmax(1.0, fabs(t))) {
        TF_LOG(inst, TF_ERROR, "%s: currentCommunicationPoint=%.17g but the FMU is at t=%.17g",
               fn, t, inst->time);
        return TF_ERROR;
    }
    inst->time = t;
    r.terminate = false;
    r.last_successful_time = t;
    r.stopped_early = false;
    s = inst->model->do_step ? inst->model->do_step(inst, t, h, &r) : TF_OK;
    switch (s) {
    case TF_OK:
    case TF_WARNING:
        inst->time = r.stopped_early ? r.last_successful_time : t + h;
        inst->last_successful_time = inst->time;
        inst->terminate_requested = r.terminate;
        break;
    case TF_DISCARD:
        inst->time = r.last_successful_time;
        inst->last_successful_time = r.last_successful_time;
        inst->terminate_requested = r.terminate;
        break;
    case TF_ERROR:
        inst->mode = TF_MODE_ERROR;
        break;
    default:
        inst->mode = TF_MODE_FATAL;
        s = TF_FATAL;
        break;
    }
    *terminate = inst->terminate_requested;
    *last_ok = inst->last_successful_time;
    return s;
}

static TfStatus tf_set_debug_logging(TfInstance *inst, const char *fn, bool on, size_t n,
                                     const char *const categories[]) {
    static const char *known[] = {"logEvents", "logStatusWarning", "logStatusDiscard",
                                  "logStatusError", "logStatusFatal"};
    size_t i, k;
    TfStatus s = tf_allowed(inst, fn, TF_ANY_BUT_FATAL);
    if (s != TF_OK) return s;
    if (n > 0 && !categories) {
        TF_LOG(inst, TF_ERROR, "%s: NULL categories", fn);
        return TF_ERROR;
    }
    for (i = 0; i < n; i++) {
        bool found = false;
        for (k = 0; k < sizeof known / sizeof known[0]; k++)
            if (categories[i] && strcmp(categories[i], known[k]) == 0) found = true;
        if (!found) {
            TF_LOG(inst, TF_ERROR, "%s: unknown log category \"%s\"", fn, categories[i] ? categories[i] : "(null)");
            return TF_ERROR;
        }
    }
    inst->logging_on = on;
    if (n == 0) {
        inst->log_events = true;
    } else {
        inst->log_events = false;
        for (i = 0; i < n; i++)
            if (strcmp(categories[i], "logEvents") == 0) inst->log_events = true;
    }
    return TF_OK;
}

/* ------------------------------------------------------------------ FMU state */

#define TF_STATE_MAGIC 0x54465331u /* "TFS1" */

typedef struct {
    uint32_t magic;
    const TfModel *model;
    TfMode mode;
    double time, start_time, stop_time, last_successful_time;
    bool stop_time_defined, terminate_requested;
    TfValue *v;
} TfState;

static void tf_state_free(TfState *st) {
    if (!st) return;
    if (st->v) {
        tf_free_strings(st->model, st->v);
        free(st->v);
    }
    st->magic = 0;
    free(st);
}

static TfState *tf_state_new(const TfModel *model) {
    TfState *st = (TfState *)calloc(1, sizeof *st);
    if (!st) return NULL;
    st->v = (TfValue *)calloc(model->nvars ? model->nvars : 1, sizeof(TfValue));
    if (!st->v) { free(st); return NULL; }
    st->magic = TF_STATE_MAGIC;
    st->model = model;
    return st;
}

static bool tf_state_valid(TfInstance *inst, const char *fn, const TfState *st) {
    if (!st || st->magic != TF_STATE_MAGIC || st->model != inst->model) {
        TF_LOG(inst, TF_ERROR, "%s: not an FMU state of this FMU", fn);
        return false;
    }
    return true;
}

/* Capture into *io (a new state when *io is NULL, else the given one is overwritten). */
static TfStatus tf_state_get(TfInstance *inst, const char *fn, TfState **io) {
    TfState *st;
    TfStatus s = tf_allowed(inst, fn, TF_M(TF_MODE_INSTANTIATED) | TF_M(TF_MODE_INIT) |
                                      TF_M(TF_MODE_STEP) | TF_M(TF_MODE_TERMINATED));
    if (s != TF_OK) return s;
    if (!io) { TF_LOG(inst, TF_ERROR, "%s: NULL FMUState pointer", fn); return TF_ERROR; }
    if (*io) {
        if (!tf_state_valid(inst, fn, *io)) return TF_ERROR;
        st = *io;
        tf_free_strings(st->model, st->v);
    } else {
        st = tf_state_new(inst->model);
        if (!st) { TF_LOG(inst, TF_ERROR, "%s: out of memory", fn); return TF_ERROR; }
    }
    st->mode = inst->mode;
    st->time = inst->time;
    st->start_time = inst->start_time;
    st->stop_time = inst->stop_time;
    st->last_successful_time = inst->last_successful_time;
    st->stop_time_defined = inst->stop_time_defined;
    st->terminate_requested = inst->terminate_requested;
    if (!tf_copy_values(inst->model, st->v, inst->v)) {
        tf_state_free(st);
        *io = NULL;
        TF_LOG(inst, TF_ERROR, "%s: out of memory", fn);
        return TF_ERROR;
    }
    *io = st;
    return TF_OK;
}

static TfStatus tf_state_set(TfInstance *inst, const char *fn, const TfState *st) {
    TfValue *copy;
    TfStatus s = tf_allowed(inst, fn, TF_ANY_BUT_FATAL);
    if (s != TF_OK) return s;
    if (!tf_state_valid(inst, fn, st)) return TF_ERROR;
    copy = (TfValue *)calloc(inst->model->nvars ? inst->model->nvars : 1, sizeof(TfValue));
    if (!copy || !tf_copy_values(inst->model, copy, st->v)) {
        if (copy) { tf_free_strings(inst->model, copy); free(copy); }
        TF_LOG(inst, TF_ERROR, "%s: out of memory", fn);
        return TF_ERROR;
    }
    tf_free_strings(inst->model, inst->v);
    free(inst->v);
    inst->v = copy;
    inst->mode = st->mode;
    inst->time = st->time;
    inst->start_time = st->start_time;
    inst->stop_time = st->stop_time;
    inst->last_successful_time = st->last_successful_time;
    inst->stop_time_defined = st->stop_time_defined;
    inst->terminate_requested = st->terminate_requested;
    return TF_OK;
}

/* Serialized layout (native byte order): magic u32, nvars u32, mode u32, flags u32,
 * time, start_time, stop_time, last_successful_time (f64 each), then per variable
 * 8 bytes of value, or for a string u32 length + bytes (no terminator). */
static size_t tf_state_size(const TfState *st) {
    size_t i, n = 4 * 4 + 4 * 8;
    for (i = 0; i < st->model->nvars; i++)
        n += st->model->vars[i].type == TF_STR ? 4 + strlen(st->v[i].s ? st->v[i].s : "") : 8;
    return n;
}

static void tf_put(unsigned char **p, const void *src, size_t n) {
    memcpy(*p, src, n);
    *p += n;
}

static TfStatus tf_state_serialize(TfInstance *inst, const char *fn, const TfState *st,
                                   unsigned char *buf, size_t size) {
    uint32_t u;
    size_t i;
    unsigned char *p = buf;
    TfStatus s = tf_allowed(inst, fn, TF_ANY_BUT_FATAL);
    if (s != TF_OK) return s;
    if (!tf_state_valid(inst, fn, st)) return TF_ERROR;
    if (!buf || size < tf_state_size(st)) {
        TF_LOG(inst, TF_ERROR, "%s: buffer of %u bytes is too small (%u needed)", fn,
               (unsigned)size, (unsigned)tf_state_size(st));
        return TF_ERROR;
    }
    u = TF_STATE_MAGIC; tf_put(&p, &u, 4);
    u = (uint32_t)st->model->nvars; tf_put(&p, &u, 4);
    u = (uint32_t)st->mode; tf_put(&p, &u, 4);
    u = (st->stop_time_defined ? 1u : 0u) | (st->terminate_requested ? 2u : 0u); tf_put(&p, &u, 4);
    tf_put(&p, &st->time, 8);
    tf_put(&p, &st->start_time, 8);
    tf_put(&p, &st->stop_time, 8);
    tf_put(&p, &st->last_successful_time, 8);
    for (i = 0; i < st->model->nvars; i++) {
        if (st->model->vars[i].type == TF_STR) {
            const char *str = st->v[i].s ? st->v[i].s : "";
            u = (uint32_t)strlen(str);
            tf_put(&p, &u, 4);
            tf_put(&p, str, u);
        } else {
            tf_put(&p, &st->v[i], 8);
        }
    }
    return TF_OK;
}

static TfStatus tf_state_deserialize(TfInstance *inst, const char *fn, const unsigned char *buf,
                                     size_t size, TfState **io) {
    uint32_t u, flags;
    size_t i, pos = 0;
    TfState *st;
    TfStatus s = tf_allowed(inst, fn, TF_ANY_BUT_FATAL);
    if (s != TF_OK) return s;
    if (!io || (!buf && size > 0)) { TF_LOG(inst, TF_ERROR, "%s: NULL argument", fn); return TF_ERROR; }
    if (*io && !tf_state_valid(inst, fn, *io)) return TF_ERROR;
#define TF_TAKE(dst, n)                                                                     \
    do {                                                                                   \
        if (pos + (n) > size) goto truncated;                                              \
        memcpy((dst), buf + pos, (n));                                                     \
        pos += (n);                                                                        \
    } while (0)
    st = tf_state_new(inst->model);
    if (!st) { TF_LOG(inst, TF_ERROR, "%s: out of memory", fn); return TF_ERROR; }
    TF_TAKE(&u, 4);
    if (u != TF_STATE_MAGIC) goto bad;
    TF_TAKE(&u, 4);
    if (u != inst->model->nvars) goto bad;
    TF_TAKE(&u, 4);
    if (u > TF_MODE_TERMINATED) goto bad;
    st->mode = (TfMode)u;
    TF_TAKE(&flags, 4);
    st->stop_time_defined = (flags & 1u) != 0;
    st->terminate_requested = (flags & 2u) != 0;
    TF_TAKE(&st->time, 8);
    TF_TAKE(&st->start_time, 8);
    TF_TAKE(&st->stop_time, 8);
    TF_TAKE(&st->last_successful_time, 8);
    for (i = 0; i < inst->model->nvars; i++) {
        if (inst->model->vars[i].type == TF_STR) {
            char *str;
            TF_TAKE(&u, 4);
            if (pos + u > size) goto truncated;
            str = (char *)malloc((size_t)u + 1);
            if (!str) { tf_state_free(st); TF_LOG(inst, TF_ERROR, "%s: out of memory", fn); return TF_ERROR; }
            memcpy(str, buf + pos, u);
            str[u] = '\0';
            pos += u;
            st->v[i].s = str;
        } else {
            TF_TAKE(&st->v[i], 8);
        }
    }
#undef TF_TAKE
    if (*io) tf_state_free(*io);
    *io = st;
    return TF_OK;
truncated:
    tf_state_free(st);
    TF_LOG(inst, TF_ERROR, "%s: serialized state is truncated", fn);
    return TF_ERROR;
bad:
    tf_state_free(st);
    TF_LOG(inst, TF_ERROR, "%s: not a serialized state of this FMU", fn);
    return TF_ERROR;
}

/* ------------------------------------------------------------------ for fault injection */

/* Crash with SIGSEGV: a store through a NULL pointer the compiler cannot see through. */
__attribute__((unused)) static void tf_segfault(void) {
    volatile int *volatile p = NULL;
    *p = 42;
}

/* Never return, without burning a CPU. */
__attribute__((unused)) static void tf_hang(void) {
    for (;;) {
        struct timespec ts = {0, 10 * 1000 * 1000};
        nanosleep(&ts, NULL);
    }
}

#endif /* TF_COMMON_H */
