/* MassSpring (FMI 2.0 Co-Simulation): a mass-spring-damper m x'' + c x' + k x = u, integrated
 * with the classical 4th-order Runge-Kutta method in `substeps` equal internal steps per
 * communication step, the input force u held over the step.
 *
 * It is the test FMU with a configurable, deterministic cost per step: the work is exactly
 * `substeps` RK4 steps of a 2-state linear system (no clock, no sleep), so its cost scales
 * from well under a microsecond to milliseconds per step, identically in every process, and
 * the result converges (4th order in h/substeps) to the analytic solution. */
#define TF_FMI_VERSION 2
#include "tf_common.h"

enum { VR_TIME, VR_U, VR_M, VR_C, VR_K, VR_X0, VR_V0, VR_SUBSTEPS, VR_X, VR_V, VR_F, N_VARS };

static const TfVar VARS[N_VARS] = {
    {VR_TIME, "time", TF_F64, TF_INDEPENDENT, TF_CONTINUOUS, {.f64 = 0.0}},
    {VR_U, "u", TF_F64, TF_INPUT, TF_CONTINUOUS, {.f64 = 0.0}},
    {VR_M, "m", TF_F64, TF_PARAMETER, TF_FIXED, {.f64 = 1.0}},
    {VR_C, "c", TF_F64, TF_PARAMETER, TF_FIXED, {.f64 = 0.4}},
    {VR_K, "k", TF_F64, TF_PARAMETER, TF_FIXED, {.f64 = 100.0}},
    {VR_X0, "x0", TF_F64, TF_PARAMETER, TF_FIXED, {.f64 = 1.0}},
    {VR_V0, "v0", TF_F64, TF_PARAMETER, TF_FIXED, {.f64 = 0.0}},
    {VR_SUBSTEPS, "substeps", TF_I32, TF_PARAMETER, TF_FIXED, {.i32 = 1}},
    {VR_X, "x", TF_F64, TF_OUTPUT, TF_CONTINUOUS, {.f64 = 0.0}},
    {VR_V, "v", TF_F64, TF_OUTPUT, TF_CONTINUOUS, {.f64 = 0.0}},
    {VR_F, "f", TF_F64, TF_OUTPUT, TF_CONTINUOUS, {.f64 = 0.0}},
};

static void calculate(TfInstance *inst) {
    /* Until the first step the state follows the parameters. */
    if (inst->mode == TF_MODE_INSTANTIATED || inst->mode == TF_MODE_INIT) {
        inst->v[VR_X].f64 = inst->v[VR_X0].f64;
        inst->v[VR_V].f64 = inst->v[VR_V0].f64;
    }
    /* the force the spring and damper pass on to their anchor: what couples one FMU to the next */
    inst->v[VR_F].f64 = inst->v[VR_K].f64 * inst->v[VR_X].f64 + inst->v[VR_C].f64 * inst->v[VR_V].f64;
}

static TfStatus exit_init(TfInstance *inst) {
    if (inst->v[VR_SUBSTEPS].i32 < 1) {
        TF_LOG(inst, TF_ERROR, "MassSpring: substeps must be at least 1, got %d", (int)inst->v[VR_SUBSTEPS].i32);
        return TF_ERROR;
    }
    if (!(inst->v[VR_M].f64 > 0.0)) {
        TF_LOG(inst, TF_ERROR, "MassSpring: the mass m must be positive, got %g", inst->v[VR_M].f64);
        return TF_ERROR;
    }
    return TF_OK;
}

static TfStatus do_step(TfInstance *inst, double t, double h, TfStepResult *result) {
    (void)t;
    (void)result;
    const int32_t n = inst->v[VR_SUBSTEPS].i32;
    const double m = inst->v[VR_M].f64, c = inst->v[VR_C].f64 / m, k = inst->v[VR_K].f64 / m;
    const double f = inst->v[VR_U].f64 / m, hs = h / (double)n;
    double x = inst->v[VR_X].f64, v = inst->v[VR_V].f64;
    for (int32_t i = 0; i < n; i++) {
        /* x' = v, v' = f - c v - k x */
        double k1x = v, k1v = f - c * v - k * x;
        double x2 = x + 0.5 * hs * k1x, v2 = v + 0.5 * hs * k1v;
        double k2x = v2, k2v = f - c * v2 - k * x2;
        double x3 = x + 0.5 * hs * k2x, v3 = v + 0.5 * hs * k2v;
        double k3x = v3, k3v = f - c * v3 - k * x3;
        double x4 = x + hs * k3x, v4 = v + hs * k3v;
        double k4x = v4, k4v = f - c * v4 - k * x4;
        x += hs / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x);
        v += hs / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
    }
    inst->v[VR_X].f64 = x;
    inst->v[VR_V].f64 = v;
    calculate(inst);
    return TF_OK;
}

static const TfModel TF_MODEL = {
    "MassSpring", "{fbee3d10-daad-4420-a46a-b88db6b914e4}", VARS, N_VARS, calculate, NULL, exit_init, do_step,
};

#include "tf_fmi2.h"
