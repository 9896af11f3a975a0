/*
 * model_plant.c -- the native Pus6Plant FMU: the 6-PUS mechanism with modelling error.
 *
 * The same model as fmu_src/plant.py, with the physics in C generated from pus6's kernels
 * (plant_generated.c, see pus6/codegen/plant.py): between communication points the state is
 * advanced by ceil(h / max_step) steps of pus6.model.dynamics.rk4_step under the held tau and
 * wrench (Mechanism.integrate_held; a step that would need more than PUS6_MAX_SUBSTEPS of them
 * is refused); the outputs d_dot, dq and jacobian_condition are evaluated when read, each group
 * only when one of its outputs is read (dq depends directly on the inputs tau and wrench). Computing dq
 * computes the acceleration at the current state and inputs; a step that follows with nothing set in
 * between takes it as its first RK4 stage (one dynamics evaluation of four saved, same bits). What is
 * written here by hand is the FMU's bookkeeping: parameter checks with messages (those of
 * pus6.MechanismParameters from the generated mechanism_rules.h), the substep loop, the pose checks of
 * pus6.Mechanism (reach, leg and Euler singularity, conditioning limit, stroke) and the check of an
 * FMU state a host hands back (model_check_state).
 */
#include <math.h>
#include <stdio.h>

#include "fmi2_layer.h"
#include "casadi_call.h"
#include "mechanism_constants.h"
#include "mechanism_rules.h"
#include "plant_generated.h"
/* check_pose stores the slider positions d of a valid pose (an output of the plant). */
#define PUS6_STORE_SLIDER_POSITIONS(m, d) \
    do {                                   \
        int k_;                            \
        for (k_ = 0; k_ < 6; k_++) (m)->data.real[VR_d + k_] = (d)[k_]; \
    } while (0)
#include "mechanism_checks.h"

#define R(name) (m->data.real + VR_##name)

static const char *map_name(int exact) { return exact ? "exact" : "paper"; }

static double eps_vector(ModelInstance *m, int k) {
    return m->data.real[k == 0 ? VR_eps_M : k == 1 ? VR_eps_C : VR_eps_G];
}

/* ---------------------------------------------------------------------- parameters */
static int check_plant_parameters(ModelInstance *m) {
    int euler = m->data.integer[VR_euler_rates];
    if (euler != 0 && euler != 1) {
        log_message(m, fmi2Error, "logStatusError", "parameter euler_rates must be 0 (exact) or 1 (paper), got %d", euler);
        return 1;
    }
    if (!(*R(max_step) > 0.0)) {
        log_message(m, fmi2Error, "logStatusError", "parameter max_step must be positive, got %.17g", *R(max_step));
        return 1;
    }
    return 0;
}

/* ---------------------------------------------------------------------- hooks */
fmi2Status model_initialise(ModelInstance *m) {
    char why[512];
    double zero[6] = {0, 0, 0, 0, 0, 0};
    int i;
    if (check_plant_parameters(m) || check_mechanism_parameters(m)) return fmi2Error;
    m->data.state.exact = m->data.integer[VR_euler_rates] == 0;
    if (check_pose(m, R(home_pose), zero, m->data.state.exact, 1, why, sizeof why)) {
        log_message(m, fmi2Error, "logStatusError", "parameter home_pose: %s", why);
        return fmi2Error;
    }
    if (check_pose(m, R(x0), R(x_dot0), m->data.state.exact, 1, why, sizeof why)) {
        log_message(m, fmi2Error, "logStatusError", "initial state x0, x_dot0: %s", why);
        return fmi2Error;
    }
    for (i = 0; i < 6; i++) {
        m->data.real[VR_x + i] = m->data.real[VR_x0 + i];
        m->data.real[VR_x_dot + i] = m->data.real[VR_x_dot0 + i];
    }
    return check_pose(m, R(x), R(x_dot), m->data.state.exact, 1, why, sizeof why) ? fmi2Error : fmi2OK;
}

/* One RK4 step of length dt (s) from (x, v) under the held inputs into (x_next, v_next); from the stored
 * first-stage acceleration m->data.state.x_ddot if `known`. Nonzero if the generated call failed. */
static int plant_rk4_step(ModelInstance *m, const double *x, const double *v, int known, const double *eps, double dt,
                    double *x_next, double *v_next) {
    double *out[] = {x_next, v_next};
    int exact = m->data.state.exact;
    if (known) {
        const double *in[] = {x, v, m->data.state.x_ddot, R(tau), R(wrench), R(rail_points), eps, &dt};
        return exact ? PUS6_CALL(plant_step_from_exact, in, out) : PUS6_CALL(plant_step_from_paper, in, out);
    } else {
        const double *in[] = {x, v, R(tau), R(wrench), R(rail_points), eps, &dt};
        return exact ? PUS6_CALL(plant_step_exact, in, out) : PUS6_CALL(plant_step_paper, in, out);
    }
}

fmi2Status model_do_step(ModelInstance *m, double t, double h) {
    double x[6], v[6], x_next[6], v_next[6], eps[3] = {eps_vector(m, 0), eps_vector(m, 1), eps_vector(m, 2)};
    long substeps = substep_count(m, t, h, *R(max_step)), k;
    double dt;
    char why[512];
    int i;
    if (substeps == 0) return fmi2Error;  /* more than PUS6_MAX_SUBSTEPS: refused with a message */
    dt = h / (double)substeps;
    for (i = 0; i < 6; i++) {
        x[i] = m->data.real[VR_x + i];
        v[i] = m->data.real[VR_x_dot + i];
    }
    for (k = 0; k < substeps; k++) {
        /* The first step starts from the acceleration that reading dq computed at this state and these inputs,
         * if that group is still up to date: the same function of the same values, so the same bits. */
        int failed = plant_rk4_step(m, x, v, k == 0 && (m->outputs_valid & PLANT_DQ), eps, dt, x_next, v_next);
        for (i = 0; i < 6; i++) failed |= !isfinite(x_next[i]) || !isfinite(v_next[i]);
        if (failed) {
            char pose[200];
            pus6_format_pose(x, pose, sizeof pose);
            log_message(m, fmi2Error, "logStatusError",
                        "Pus6Plant step at t = %.9g s failed: the dynamics met an unreachable or singular pose within "
                        "%.3g s of pose %s (%s Euler-rate map)", t, dt, pose, map_name(m->data.state.exact));
            return fmi2Error;
        }
        for (i = 0; i < 6; i++) {
            x[i] = x_next[i];
            v[i] = v_next[i];
        }
    }
    if (check_pose(m, x, v, m->data.state.exact, 1, why, sizeof why)) {
        log_message(m, fmi2Error, "logStatusError", "Pus6Plant step at t = %.9g s failed: %s", t, why);
        return fmi2Error;
    }
    for (i = 0; i < 6; i++) {
        m->data.real[VR_x + i] = x[i];
        m->data.real[VR_x_dot + i] = v[i];
    }
    return fmi2OK;
}

int model_check_state(const ModelData *data, char *why, size_t size) {
    const double *r = data->real;
    int i;
    if (!data->initialised) return 0;  /* model_initialise sets the state up from the parameters */
    if (data->state.exact != (data->integer[VR_euler_rates] == 0)) {
        snprintf(why, size, "exact = %d but parameter euler_rates = %d", data->state.exact,
                 data->integer[VR_euler_rates]);
        return 1;
    }
    if (!(r[VR_max_step] > 0.0)) {
        snprintf(why, size, "parameter max_step = %g (must be positive)", r[VR_max_step]);
        return 1;
    }
    for (i = 0; i < 6; i++) {
        if (!isfinite(r[VR_x + i]) || !isfinite(r[VR_x_dot + i])) {
            snprintf(why, size, "the state is not finite: x[%d] = %g, x_dot[%d] = %g", i + 1, r[VR_x + i], i + 1,
                     r[VR_x_dot + i]);
            return 1;
        }
    }
    return 0;
}

void model_update_output_groups(ModelInstance *m, unsigned groups) {
    double eps[3] = {eps_vector(m, 0), eps_vector(m, 1), eps_vector(m, 2)};
    int exact = m->data.state.exact;
    if (groups & PLANT_D_DOT) {
        const double *in[] = {R(x), R(x_dot), R(rail_points)};
        double *out[] = {R(d_dot)};
        if (exact) PUS6_CALL(plant_d_dot_exact, in, out);
        else PUS6_CALL(plant_d_dot_paper, in, out);
    }
    if (groups & PLANT_DQ) {
        const double *in[] = {R(x), R(x_dot), R(tau), R(wrench), R(rail_points), eps};
        double *out[] = {R(dq), m->data.state.x_ddot};  /* the acceleration: the next step's first stage */
        if (exact) PUS6_CALL(plant_dq_exact, in, out);
        else PUS6_CALL(plant_dq_paper, in, out);
    }
    if (groups & PLANT_CONDITION) {
        const double *in[] = {R(x), R(rail_points)};
        double *out[] = {R(jacobian_condition)};
        PUS6_CALL(plant_condition, in, out);
    }
}
