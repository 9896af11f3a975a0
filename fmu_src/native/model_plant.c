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
        int i;
        if (exact) PUS6_CALL(plant_dq_exact, in, out);
        else PUS6_CALL(plant_dq_paper, in, out);
        for (i = 0; i < 6; i++) m->data.real[VR_x_ddot + i] = m->data.state.x_ddot[i];
    }
    if (groups & PLANT_CONDITION) {
        const double *in[] = {R(x), R(rail_points)};
        double *out[] = {R(jacobian_condition)};
        PUS6_CALL(plant_condition, in, out);
    }
}

/* ---------------------------------------------------------------------- Model Exchange */
/* The continuous states are (x, x_dot); their derivatives (x_dot, x_ddot), x_ddot from the generated
 * forward dynamics (plant_dq_<map>, the CS step's first stage). */

void model_get_states(ModelInstance *m, double *states) {
    int i;
    for (i = 0; i < 6; i++) {
        states[i] = m->data.real[VR_x + i];
        states[6 + i] = m->data.real[VR_x_dot + i];
    }
}

void model_set_states(ModelInstance *m, const double *states) {
    PoseMeasures o;
    int i;
    for (i = 0; i < 6; i++) {
        m->data.real[VR_x + i] = states[i];
        m->data.real[VR_x_dot + i] = states[6 + i];
    }
    /* d, stored by every CS step, follows the state here (NaN where a leg cannot reach) */
    if (pus6_evaluate_pose(m, R(x), &o) == 0)
        for (i = 0; i < 6; i++) m->data.real[VR_d + i] = o.d[i];
}

fmi2Status model_derivatives(ModelInstance *m, double *derivatives) {
    int i, finite = 1;
    if (!(m->outputs_valid & PLANT_DQ)) {
        model_update_output_groups(m, PLANT_DQ);
        m->outputs_valid |= PLANT_DQ;
    }
    for (i = 0; i < 6; i++) {
        derivatives[i] = m->data.real[VR_x_dot + i];
        derivatives[6 + i] = m->data.state.x_ddot[i];
        finite &= isfinite(derivatives[6 + i]);
    }
    if (!finite) {
        char pose[200];
        pus6_format_pose(R(x), pose, sizeof pose);
        log_message(m, fmi2Error, "logStatusError", "Pus6Plant at t = %.9g s: the dynamics is not finite at pose %s "
                    "(unreachable or singular; %s Euler-rate map)", m->data.time, pose, map_name(m->data.state.exact));
        return fmi2Error;
    }
    return fmi2OK;
}

/* A boundary at `limit` of an indicator `value - limit` (or `limit - value`): 1 (never crossed) where the limit is
 * unbounded (|limit| >= PUS6_UNBOUNDED_STROKE), -1 (outside) where the value is not a number. */
static double indicator(double margin, int bounded) {
    if (!bounded) return 1.0;
    return isfinite(margin) ? margin : -1.0;
}

/* model_event_indicators writes 26 indicators: build.py's MODEL_EXCHANGE must say so (else this does not compile). */
typedef char event_indicators_counted[PUS6_N_EVENT_INDICATORS == 26 ? 1 : -1];

fmi2Status model_event_indicators(ModelInstance *m, double *z) {
    PoseMeasures o;
    double kappa = NAN, lo = *R(stroke_min), hi = *R(stroke_max);
    const double *in[] = {R(x), R(rail_points)};
    double *out[] = {&kappa};
    int i;
    if (pus6_evaluate_pose(m, R(x), &o) != 0 || PUS6_CALL(pose_condition, in, out) != 0) {
        log_message(m, fmi2Error, "logStatusError", "internal error: generated pose_measures or pose_condition failed");
        return fmi2Error;
    }
    /* The checks of check_pose as margins, positive inside the valid region (docs/fmu.md, "Model Exchange"). */
    for (i = 0; i < 6; i++) {
        z[i] = indicator(o.radicand[i], 1);                                                   /* reach of leg i */
        z[6 + i] = indicator(fabs(o.transmission[i]) - PUS6_TRANSMISSION_TOLERANCE, 1);      /* leg singularity */
        z[14 + i] = indicator(o.d[i] - lo, fabs(lo) < PUS6_UNBOUNDED_STROKE);                /* lower end of stroke */
        z[20 + i] = indicator(hi - o.d[i], fabs(hi) < PUS6_UNBOUNDED_STROKE);                /* upper end of stroke */
    }
    z[12] = indicator(fabs(cos(R(x)[4])) - PUS6_EULER_TOLERANCE, m->data.state.exact);       /* Euler-rate map */
    z[13] = indicator(PUS6_CONDITION_LIMIT - kappa, 1);                                       /* conditioning */
    return fmi2OK;
}

fmi2Status model_check_continuous_state(ModelInstance *m) {
    char why[512];
    if (check_pose(m, R(x), R(x_dot), m->data.state.exact, 1, why, sizeof why) == 0) return fmi2OK;
    log_message(m, fmi2Error, "logStatusError", "Pus6Plant stopped at t = %.9g s: %s", m->data.time, why);
    return fmi2Error;
}

/* Position of a known (x, x_dot, tau, wrench) in the seed of plant_jvp_<map>, or -1. */
static int known_column(fmi2ValueReference vr) {
    if (vr >= VR_x && vr < VR_x + 6) return (int)(vr - VR_x);
    if (vr >= VR_x_dot && vr < VR_x_dot + 6) return 6 + (int)(vr - VR_x_dot);
    if (vr >= VR_tau && vr < VR_tau + 6) return 12 + (int)(vr - VR_tau);
    if (vr >= VR_wrench && vr < VR_wrench + 6) return 18 + (int)(vr - VR_wrench);
    return -1;
}

fmi2Status model_directional_derivative(ModelInstance *m, const fmi2ValueReference unknown[], size_t n_unknown,
                                        const fmi2ValueReference known[], size_t n_known, const double dv_known[],
                                        double dv_unknown[]) {
    double seed[24] = {0}, derivative[6], eps[3] = {eps_vector(m, 0), eps_vector(m, 1), eps_vector(m, 2)};
    const double *in[] = {R(x), R(x_dot), R(tau), R(wrench), R(rail_points), eps, seed};
    double *out[] = {derivative};
    size_t i, k;
    for (k = 0; k < n_known; k++) {
        int column = known_column(known[k]);
        if (column < 0) {
            log_message(m, fmi2Error, "logStatusError", "fmi2GetDirectionalDerivative: value reference %u is not a "
                        "state or an input of Pus6Plant (knowns: x, x_dot, tau, wrench)", (unsigned)known[k]);
            return fmi2Error;
        }
        seed[column] += dv_known[k];
    }
    for (i = 0; i < n_unknown; i++) {
        if (!(unknown[i] >= VR_x_dot && unknown[i] < VR_x_dot + 6) && !(unknown[i] >= VR_x_ddot && unknown[i] < VR_x_ddot + 6)) {
            log_message(m, fmi2Error, "logStatusError", "fmi2GetDirectionalDerivative: value reference %u is not a "
                        "state derivative of Pus6Plant (unknowns: x_dot, x_ddot)", (unsigned)unknown[i]);
            return fmi2Error;
        }
    }
    if (m->data.state.exact ? PUS6_CALL(plant_jvp_exact, in, out) : PUS6_CALL(plant_jvp_paper, in, out)) {
        log_message(m, fmi2Error, "logStatusError", "internal error: generated plant_jvp failed");
        return fmi2Error;
    }
    for (i = 0; i < n_unknown; i++)  /* der(x[j]) = x_dot[j]: its derivative along the seed is the seed's x_dot[j] */
        dv_unknown[i] = (unknown[i] >= VR_x_ddot && unknown[i] < VR_x_ddot + 6) ? derivative[unknown[i] - VR_x_ddot]
                                                                                 : seed[6 + (unknown[i] - VR_x_dot)];
    return fmi2OK;
}
