/* model_plant.h -- state of the native plant FMU (model_plant.c). */
#ifndef MODEL_PLANT_H
#define MODEL_PLANT_H

typedef struct {
    int exact;          /* 1: exact Euler-rate map (euler_rates = 0), 0: the paper's (1) */
    double x_ddot[6];   /* the acceleration at the current state and inputs that computing dq gave (m/s^2, rad/s^2):
                         * the first RK4 stage of the next step while the PLANT_DQ group is up to date (the layer's
                         * outputs_valid, cleared by every set, step, FMU state restored, reset and initialisation) */
} ModelState;

/* The outputs computed when they are read (fmi2_layer.c), in three groups that are computed
 * only when one of their outputs is read: d_dot, dq (with the acceleration x_ddot, the derivative of
 * x_dot in Model Exchange) and jacobian_condition. The state outputs x, x_dot and d are stored by every
 * step (and by every fmi2SetContinuousStates in Model Exchange). */
#define PUS6_IN(vr, name) ((vr) >= VR_##name && (vr) < VR_##name + N_##name)
#define PLANT_D_DOT 1u
#define PLANT_DQ 2u
#define PLANT_CONDITION 4u
#define MODEL_OUTPUT_GROUP(vr) \
    (PUS6_IN(vr, d_dot) ? PLANT_D_DOT : (PUS6_IN(vr, dq) || PUS6_IN(vr, x_ddot)) ? PLANT_DQ : (vr) == VR_jacobian_condition ? PLANT_CONDITION : 0u)

#endif
