/* chassis FMU: model state (plain data, copied whole for FMU state snapshots). */
#ifndef CHASSIS_MODEL_H
#define CHASSIS_MODEL_H

#include "model_vars.h"

typedef struct {
    /* planar motion: global position, heading; body-axis velocities, yaw rate */
    double X, Y, psi, u, v, r;
    /* sprung mass: CG height, heave velocity, roll, roll rate, pitch, pitch rate */
    double z, w, phi, p, theta, q;
    /* wheels: centre height, vertical velocity, spin speed; transient slips */
    double zu[4], wu[4], om[4], kap[4], tana[4];
    double dist;
    /* derived at initialization */
    double xw[4], yw[4], mu_m[4], Iw[4], F0[4], zu0[4], ks[4], cb[4], cr[4];
    double mtot, h_rc_cg;
    /* last evaluated quantities (outputs) */
    double Fx[4], Fy[4], Fz[4], Mz[4], ax, ay, rack_force;
    double road_z[4], gamma[4];
} ModelState;

#include "fmi2_cs.h"

#endif
