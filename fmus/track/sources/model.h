/* track FMU: model state (plain data, copied whole for FMU state snapshots). */
#ifndef TRACK_MODEL_H
#define TRACK_MODEL_H

#include "model_vars.h"

typedef struct {
    double xa[3], xb[3], yr[3], yl[3]; /* gated sections 1, 3, 5: X range and cone lines */
    double clear[3];                   /* smallest clearance so far */
} ModelState;

#include "fmi2_cs.h"

#endif
