/* model_plant.h -- state of the native plant FMU (model_plant.c). */
#ifndef MODEL_PLANT_H
#define MODEL_PLANT_H

typedef struct {
    int exact;          /* 1: exact Euler-rate map (euler_rates = 0), 0: the paper's (1) */
} ModelState;

/* The outputs model_update_outputs computes when they are read (fmi2_layer.c): d_dot, dq and
 * jacobian_condition. The state outputs x, x_dot and d are stored by every step. */
#define PUS6_IN(vr, name) ((vr) >= VR_##name && (vr) < VR_##name + N_##name)
#define MODEL_COMPUTED_OUTPUT(vr) (PUS6_IN(vr, d_dot) || PUS6_IN(vr, dq) || (vr) == VR_jacobian_condition)

#endif
