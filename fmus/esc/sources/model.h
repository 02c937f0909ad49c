/* esc FMU: model state (plain data, copied whole for FMU state snapshots). */
#ifndef ESC_MODEL_H
#define ESC_MODEL_H

#include "model_vars.h"

typedef struct {
    double e_prev;     /* last yaw-rate error (for its rate) */
    int have_prev;
    double tcs_int;
    double brake_int;
    int brake_latch;   /* the yaw error left the deadband during this brake application */  /* integral of the yaw-rate error while the driver brakes */    /* integral of the traction-control reduction */
    double p_req[4], p_cap[4], reduction, r_ref, e;
    int esc_on, tcs_on;
} ModelState;

#include "fmi2_cs.h"

#endif
