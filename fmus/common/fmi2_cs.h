/* Generic FMI 2.0 co-simulation layer shared by the rtcosim example FMUs.
 *
 * An FMU provides, in its own sources/ folder:
 *   model_vars.h  made from modelDescription.xml at build time by fmus/common/fmigen.py
 *                 (build.json's "generate"; value references, start values), never committed
 *   model.h       defines `ModelState` (plain data: every byte of it is the model's
 *                 state, so memcpy is a complete FMU state snapshot), then includes
 *                 this header
 *   <name>.c      implements model_initialize() and model_do_step()
 *
 * Variables live in d.r[] (Real), d.i[] (Integer), d.b[] (Boolean), indexed with the
 * generated R_/I_/B_ macros. Outputs must be written by model_initialize() and at the
 * end of every model_do_step(): they are functions of the state only.
 */
#ifndef RTCOSIM_FMI2_CS_H
#define RTCOSIM_FMI2_CS_H

#include "fmi2Functions.h"

typedef enum {
    ST_INSTANTIATED = 0,
    ST_INITIALIZATION,
    ST_STEP,
    ST_TERMINATED,
    ST_ERROR
} InstanceState;

typedef struct {
    double r[N_REAL];
    fmi2Integer i[N_INTEGER_ALLOC];
    fmi2Boolean b[N_BOOLEAN_ALLOC];
    double time;
    ModelState s;
} ModelData;

typedef struct Instance {
    ModelData d;
    InstanceState state;
    int logging_on;
    int init_dirty; /* a value was set in initialization mode since the last model_initialize */
    char *name;
    fmi2CallbackFunctions cb;
    double start_time;
    double stop_time;
    int stop_time_defined;
} Instance;

/* Log through the environment's logger. Warnings and errors are always passed on;
 * fmi2OK messages only when debug logging is on. */
void fmu_log(Instance *inst, fmi2Status status, const char *category, const char *fmt, ...)
#ifdef __GNUC__
    __attribute__((format(printf, 4, 5)))
#endif
    ;

/* Check a Real parameter against a closed range; logs and returns 1 when outside.
 * (Both are defined in fmu_core.h, for the FMI 2 and FMI 3 layers alike.) */
int fmu_check_range(Instance *inst, int index, double lo, double hi);
/* Check a Real parameter is > 0 (strictly); logs and returns 1 when not. */
int fmu_check_positive(Instance *inst, int index);

/* Implemented by each model. Return 0 on success; on failure log the reason
 * (fmu_log with fmi2Error) and return nonzero. model_initialize validates the
 * parameters and sets the initial state and outputs; it may be called more than once. */
int model_initialize(Instance *inst);
int model_do_step(Instance *inst, double t, double h);

#endif
