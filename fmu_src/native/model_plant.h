/* model_plant.h -- state of the native plant FMU (model_plant.c). */
#ifndef MODEL_PLANT_H
#define MODEL_PLANT_H

#include "drive_constants.h"

typedef struct {
    int exact;          /* 1: exact Euler-rate map (euler_rates = 0), 0: the paper's (1) */
    double x_ddot[6];   /* the acceleration at the current state and inputs that computing dq gave (m/s^2, rad/s^2):
                         * the first RK4 stage of the next step while the PLANT_DQ group is up to date (the layer's
                         * outputs_valid, cleared by every set, step, FMU state restored, reset and initialisation);
                         * with the drives not a first stage (their steps compute their own) */
    int d_pending;      /* 1: fmi2SetContinuousStates moved x and d does not follow yet (computed when d is read or
                         * the event indicators evaluate the pose: the PLANT_D group); 0: d is that of x */
    int child_body;     /* the parameter child_body: 1 the child's pelvis coupled by the harness (y, y_dot outputs) */
    /* The drive model (parameter drives = 1; model_plant.c "drives"): */
    int drives;                                  /* the parameter drives: 1 the drive model, 0 ideal actuators */
    int drive_started;                           /* 1 once the first step started the current loop */
    double drive_chain[PUS6_DRIVE_CHAIN_SIZE];   /* chain_vector of the drive_* parameters (an infinite limit: none) */
    double drive_time_constant;                  /* current-loop time constant (s), 0: no lag */
    double drive_force_limit[6];                 /* peak force (N), INFINITY: none */
    double drive_stroke[2];                      /* end stops (m), -/+INFINITY: none */
    double drive_lag[6];                         /* current-loop output at the communication point (N), once started */
} ModelState;

/* Without the drives, model_do_step writes x, x_dot and d only once the step and its pose check have succeeded
 * (the layer then needs no copy to undo a failed step); the drives' step writes its current loop before. */
#define MODEL_STEP_KEEPS_DATA_ON_FAILURE(m) (!(m)->data.state.drives)

/* The outputs computed when they are read (fmi2_layer.c), in five groups that are computed
 * only when one of their outputs is read: d_dot, dq (with the acceleration x_ddot, the derivative of
 * x_dot in Model Exchange), jacobian_condition, the drives' tau_applied, friction, speed_limited and
 * drive_lag, and d after fmi2SetContinuousStates (d_pending). The state outputs x, x_dot, d, actuator_work and
 * friction_loss are stored by every step (x and x_dot also by every fmi2SetContinuousStates in Model Exchange). */
#define PUS6_IN(vr, name) ((vr) >= VR_##name && (vr) < VR_##name + N_##name)
#define PLANT_D_DOT 1u
#define PLANT_DQ 2u
#define PLANT_CONDITION 4u
#define PLANT_DRIVES 8u
#define PLANT_D 16u
#define PUS6_DRIVE_OUTPUT(vr) \
    (PUS6_IN(vr, tau_applied) || PUS6_IN(vr, friction) || PUS6_IN(vr, speed_limited) || PUS6_IN(vr, drive_lag))
#define MODEL_OUTPUT_GROUP(vr) \
    (PUS6_IN(vr, d_dot) ? PLANT_D_DOT : (PUS6_IN(vr, dq) || PUS6_IN(vr, x_ddot)) ? PLANT_DQ : \
     (vr) == VR_jacobian_condition ? PLANT_CONDITION : PUS6_DRIVE_OUTPUT(vr) ? PLANT_DRIVES : \
     PUS6_IN(vr, d) ? PLANT_D : 0u)

#endif
