/* The Faulty model, built as FMI 2.0 (Faulty) and FMI 3.0 (Faulty3): y = u, and misbehaves on
 * request. The including source defines TF_FMI_VERSION, TF_NAME, TF_GUID.
 *
 * A doStep that starts at t >= fail_at (within 1e-9 relative) does, by `mode`:
 *   0  nothing unusual (any unknown mode too)
 *   1  logs "Faulty: failing on request at t=..." and returns Error
 *   2  returns Discard, not terminated (a plain discard: nothing computed; last successful
 *      time = the step's start)
 *   3  returns Fatal
 *   4  asks to end the simulation. FMI 2: fmi2Discard with fmi2Terminated = fmi2True and
 *      fmi2LastSuccessfulTime = the current communication point. FMI 3: completes the step,
 *      fmi3OK with terminateSimulation = fmi3True, lastSuccessfulTime = t + h
 *   5  segmentation fault (store through a NULL pointer)
 *   6  abort()
 *   7  never returns (sleeps in an endless loop)
 *   9  exit(3): the whole process ends, as a supplier FMU calling exit() ends it
 *  10  _exit(4): the same without exit handlers
 * mode 8 makes EnterInitializationMode (or, when set during initialization,
 * ExitInitializationMode) log an error and return Error.
 * Life-cycle calls misbehave by the environment variable FAULTY_LIFECYCLE="<call>:<how>"
 * (call: Instantiate, EnterInitializationMode, ExitInitializationMode, Terminate,
 * FreeInstance; how: hang, exit, segfault), read when the call starts: a parameter cannot
 * reach Instantiate.
 * mode and fail_at are tunable, so a test can arm the fault during the run.
 */
#include "tf_common.h"

#include <unistd.h> /* _exit (after tf_common.h, which sets the feature macros) */

#define NAME "Faulty" /* the same message texts in both versions */

enum { VR_TIME, VR_MODE, VR_FAIL_AT, VR_U, VR_Y, N_VARS };

static const TfVar VARS[N_VARS] = {
    {VR_TIME, "time", TF_F64, TF_INDEPENDENT, TF_CONTINUOUS, {.f64 = 0.0}},
    {VR_MODE, "mode", TF_I32, TF_PARAMETER, TF_TUNABLE, {.i32 = 0}},
    {VR_FAIL_AT, "fail_at", TF_F64, TF_PARAMETER, TF_TUNABLE, {.f64 = 1.0}},
    {VR_U, "u", TF_F64, TF_INPUT, TF_CONTINUOUS, {.f64 = 0.0}},
    {VR_Y, "y", TF_F64, TF_OUTPUT, TF_CONTINUOUS, {.f64 = 0.0}},
};

static void calculate(TfInstance *inst) { inst->v[VR_Y].f64 = inst->v[VR_U].f64; }

static TfStatus check_init(TfInstance *inst) {
    if (inst->v[VR_MODE].i32 == 8) {
        TF_LOG(inst, TF_ERROR, NAME ": failing initialization on request (mode %d)", (int)inst->v[VR_MODE].i32);
        return TF_ERROR;
    }
    return TF_OK;
}

static TfStatus do_step(TfInstance *inst, double t, double h, TfStepResult *result) {
    double fail_at = inst->v[VR_FAIL_AT].f64;
    if (t < fail_at - 1e-9 * fmax(1.0, fabs(fail_at))) return TF_OK;
    switch (inst->v[VR_MODE].i32) {
    case 1:
        TF_LOG(inst, TF_ERROR, NAME ": failing on request at t=%g", t);
        return TF_ERROR;
    case 2:
        TF_LOG(inst, TF_DISCARD, NAME ": discarding the step on request at t=%g", t);
        result->last_successful_time = t;
        return TF_DISCARD;
    case 3:
        TF_LOG(inst, TF_FATAL, NAME ": fatal failure on request at t=%g", t);
        return TF_FATAL;
    case 4: /* each version's own way of asking to end the simulation */
#if TF_FMI_VERSION == 3
        TF_LOG(inst, TF_OK, NAME ": requesting the end of the simulation at t=%g", t + h);
        result->terminate = true;
        return TF_OK; /* the step completed: lastSuccessfulTime = t + h */
#else
        (void)h;
        TF_LOG(inst, TF_OK, NAME ": requesting the end of the simulation at t=%g", t);
        result->terminate = true;
        result->last_successful_time = t;
        return TF_DISCARD;
#endif
    case 5:
        TF_LOG(inst, TF_WARNING, NAME ": crashing (segmentation fault) on request at t=%g", t);
        tf_segfault();
        return TF_FATAL;
    case 6:
        TF_LOG(inst, TF_WARNING, NAME ": aborting on request at t=%g", t);
        abort();
    case 7:
        TF_LOG(inst, TF_WARNING, NAME ": hanging on request at t=%g", t);
        tf_hang();
        return TF_FATAL;
    case 9:
        exit(3);
    case 10:
        _exit(4);
    default:
        return TF_OK;
    }
}

static void on_call(const char *call) {
    const char *fault = getenv("FAULTY_LIFECYCLE");
    size_t n = strlen(call);
    if (!fault || strncmp(fault, call, n) != 0 || fault[n] != ':') return;
    if (strcmp(fault + n + 1, "hang") == 0) tf_hang();
    if (strcmp(fault + n + 1, "exit") == 0) exit(5);
    if (strcmp(fault + n + 1, "segfault") == 0) tf_segfault();
}

static const TfModel TF_MODEL = {
    TF_NAME, TF_GUID, VARS, N_VARS, calculate, check_init, check_init, do_step, on_call,
};

#if TF_FMI_VERSION == 3
#include "tf_fmi3.h"
#else
#include "tf_fmi2.h"
#endif
