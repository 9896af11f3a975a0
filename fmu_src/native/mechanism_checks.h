/*
 * mechanism_checks.h -- the checks of pus6.Mechanism and pus6.MechanismParameters shared by the
 * native plant and controller FMUs (both carry the mechanism parameters, with the same names).
 *
 * check_mechanism_parameters: the rules of pus6.MechanismParameters, a loop over the table of
 * the generated mechanism_rules.h (pus6/codegen/headers.py), with messages naming the parameter
 * and its value. check_pose: reach, leg and Euler singularity, conditioning limit
 * (pus6.model.conditioning.condition_within) and stroke of a pose, from the generated functions pose_measures
 * and pose_condition (pose_reach alone without the limits)
 * (pus6/codegen/plant.py) and the limits in mechanism_constants.h (pus6/codegen/headers.py, from pus6's
 * constants). Included by model_plant.c and model_controller.c after fmi2_layer.h,
 * casadi_call.h, mechanism_constants.h, mechanism_rules.h and their generated header; a model that records the slider positions
 * defines PUS6_STORE_SLIDER_POSITIONS(m, d) before including it.
 */
#ifndef PUS6_MECHANISM_CHECKS_H
#define PUS6_MECHANISM_CHECKS_H

#include <math.h>
#include <stdio.h>

#ifndef PUS6_STORE_SLIDER_POSITIONS
#define PUS6_STORE_SLIDER_POSITIONS(m, d) ((void)(m), (void)(d))
#endif

#define PUS6_R(name) (m->data.real + VR_##name)

/* Slider positions and health measures of pose x (the generated pose_measures). */
typedef struct {
    double d[6], kappa_bound, radicand[6], transmission[6];
} PoseMeasures;

static int pus6_evaluate_pose(ModelInstance *m, const double *x, PoseMeasures *p) {
    const double *in[] = {x, PUS6_R(rail_points)};
    double *out[] = {p->d, &p->kappa_bound, p->radicand, p->transmission};
    return PUS6_CALL(pose_measures, in, out);
}

/* The reach and leg measures alone (the checks without the limits need no more). */
static int pus6_evaluate_reach(ModelInstance *m, const double *x, PoseMeasures *p) {
    const double *in[] = {x, PUS6_R(rail_points)};
    double *out[] = {p->radicand, p->transmission};
    return PUS6_CALL(pose_reach, in, out);
}

/* pus6.model.conditioning.condition_within(J_inv, L, PUS6_CONDITION_LIMIT): 1 if kappa <= the limit.
 * The cheap bound decides alone when it is clearly below the limit; otherwise the homogenised
 * condition number itself (generated pose_condition) does, and is stored in *kappa. */
static int pus6_condition_within(ModelInstance *m, const double *x, const PoseMeasures *p, double *kappa) {
    const double *in[] = {x, PUS6_R(rail_points)};
    double *out[] = {kappa};
    *kappa = p->kappa_bound;
    if (p->kappa_bound <= PUS6_BOUND_MARGIN * PUS6_CONDITION_LIMIT) return 1;
    if (PUS6_CALL(pose_condition, in, out) != 0) *kappa = NAN;
    return *kappa <= PUS6_CONDITION_LIMIT;
}

static void pus6_format_pose(const double *x, char *text, size_t size) {
    snprintf(text, size, "[%.6g, %.6g, %.6g, %.6g, %.6g, %.6g]", x[0], x[1], x[2], x[3], x[4], x[5]);
}

/* The checks of pus6.Mechanism at a pose: 0 if it is valid, else a message in `why`. */
/* 0 if pose x (with rate x_dot) passes, else a message in `why`. Always: finite state, reach,
 * leg and (exact map) Euler singularity, as pus6.Mechanism's pose check; with `limits` also the
 * conditioning limit and the stroke, as the plant's step (pus6.Mechanism.integrate_held and
 * inverse_kinematics). */
static int check_pose(ModelInstance *m, const double *x, const double *x_dot, int exact, int limits, char *why,
                      size_t size) {
    PoseMeasures o;
    double kappa;
    char pose[200];  /* the pose as text, written only for a message (snprintf costs more than the checks) */
    int i;
    for (i = 0; i < 6; i++) {
        if (!isfinite(x[i]) || !isfinite(x_dot[i])) {
            pus6_format_pose(x, pose, sizeof pose);
            snprintf(why, size, "the state is not finite at pose %s (x[%d] = %g, x_dot[%d] = %g)", pose, i + 1, x[i],
                     i + 1, x_dot[i]);
            return 1;
        }
    }
    if ((limits ? pus6_evaluate_pose(m, x, &o) : pus6_evaluate_reach(m, x, &o)) != 0) {
        snprintf(why, size, "internal error: generated %s failed", limits ? "pose_measures" : "pose_reach");
        return 1;
    }
    for (i = 0; i < 6; i++) {
        if (!(o.radicand[i] >= 0.0)) {
            pus6_format_pose(x, pose, sizeof pose);
            snprintf(why, size, "leg %d cannot reach pose %s (l^2 - |r_perp|^2 = %.6g m^2)", i + 1, pose, o.radicand[i]);
            return 1;
        }
    }
    for (i = 0; i < 6; i++) {
        if (fabs(o.transmission[i]) < PUS6_TRANSMISSION_TOLERANCE) {
            pus6_format_pose(x, pose, sizeof pose);
            snprintf(why, size, "leg %d is singular at pose %s (e.s = %.3g)", i + 1, pose, o.transmission[i]);
            return 1;
        }
    }
    if (exact && fabs(cos(x[4])) < PUS6_EULER_TOLERANCE) {
        pus6_format_pose(x, pose, sizeof pose);
        snprintf(why, size, "the Euler-rate map is singular at pose %s (cos(beta) = %.3g)", pose, cos(x[4]));
        return 1;
    }
    if (!limits) return 0;
    if (!pus6_condition_within(m, x, &o, &kappa)) {
        pus6_format_pose(x, pose, sizeof pose);
        snprintf(why, size, "pose %s is beyond the conditioning limit: condition number %.4g > %g", pose, kappa,
                 PUS6_CONDITION_LIMIT);
        return 1;
    }
    for (i = 0; i < 6; i++) {
        double lo = *PUS6_R(stroke_min), hi = *PUS6_R(stroke_max);
        if ((fabs(lo) < PUS6_UNBOUNDED_STROKE && o.d[i] < lo) || (fabs(hi) < PUS6_UNBOUNDED_STROKE && o.d[i] > hi)) {
            pus6_format_pose(x, pose, sizeof pose);
            snprintf(why, size, "slider %d leaves its stroke [%g, %g] m at pose %s (d = %.6g m)", i + 1, lo, hi, pose,
                     o.d[i]);
            return 1;
        }
    }
    PUS6_STORE_SLIDER_POSITIONS(m, o.d);
    return 0;
}

/* ---------------------------------------------------------------------- parameters */
/* Symmetric 3x3 matrix `A` (row-major) positive definite (strict: the leading principal minors > 0) or
 * positive semi-definite (every principal minor >= 0), Sylvester's criterion. */
static int pus6_definite(const double *A, int strict) {
    double minor2[3], det;
    minor2[0] = A[0] * A[4] - A[1] * A[3];
    minor2[1] = A[0] * A[8] - A[2] * A[6];
    minor2[2] = A[4] * A[8] - A[5] * A[7];
    det = A[0] * minor2[2] - A[1] * (A[3] * A[8] - A[5] * A[6]) + A[2] * (A[3] * A[7] - A[4] * A[6]);
    if (strict) return A[0] > 0 && minor2[0] > 0 && det > 0;
    return A[0] >= 0 && A[4] >= 0 && A[8] >= 0 && minor2[0] >= 0 && minor2[1] >= 0 && minor2[2] >= 0 && det >= 0;
}

/* An inertia matrix, as pus6.model.parameters checks one: symmetric, positive (semi-)definite, and its principal
 * moments meet the triangle inequality (largest <= sum of the others, i.e. (tr/2) E - I semi-definite). */
static int pus6_check_inertia(ModelInstance *m, const char *name, const double *I, int strict) {
    double scale = 1.0, half_trace, slack[9];
    int r, c;
    for (r = 0; r < 9; r++) scale = fmax(scale, fabs(I[r]));
    for (r = 0; r < 3; r++)
        for (c = 0; c < 3; c++)
            if (fabs(I[3 * r + c] - I[3 * c + r]) > PUS6_SYMMETRY_TOLERANCE * scale) {
                log_message(m, fmi2Error, "logStatusError", "parameter %s must be symmetric: [%d,%d] = %.17g but [%d,%d] = %.17g",
                            name, r + 1, c + 1, I[3 * r + c], c + 1, r + 1, I[3 * c + r]);
                return 1;
            }
    half_trace = 0.5 * (I[0] + I[4] + I[8] + PUS6_TRIANGLE_TOLERANCE * scale);
    for (r = 0; r < 9; r++) slack[r] = (r % 4 == 0 ? half_trace : 0.0) - I[r];
    if (!pus6_definite(I, strict)) {
        log_message(m, fmi2Error, "logStatusError", "parameter %s must be positive %sdefinite, got [[%g, %g, %g], [%g, %g, %g], "
                    "[%g, %g, %g]]", name, strict ? "" : "semi-", I[0], I[1], I[2], I[3], I[4], I[5], I[6], I[7], I[8]);
        return 1;
    }
    if (!pus6_definite(slack, 0)) {
        log_message(m, fmi2Error, "logStatusError", "parameter %s violates the triangle inequality of principal moments, got "
                    "[[%g, %g, %g], [%g, %g, %g], [%g, %g, %g]]", name, I[0], I[1], I[2], I[3], I[4], I[5], I[6], I[7], I[8]);
        return 1;
    }
    return 0;
}

/* One rule of mechanism_rules.h (pus6.model.parameters.MECHANISM_RULES): 0 if the
 * FMU's parameter meets it, else 1 with pus6's message naming the parameter and its value. */
static int pus6_check_mechanism_rule(ModelInstance *m, const Pus6MechanismRule *rule) {
    const double *v = m->data.real + rule->vr;
    double norm = 0.0;
    int i;
    switch (rule->demand) {
    case PUS6_DEMAND_POSITIVE:
    case PUS6_DEMAND_NON_NEGATIVE:
        if (isfinite(*v) && (rule->demand == PUS6_DEMAND_POSITIVE ? *v > 0.0 : *v >= 0.0)) return 0;
        log_message(m, fmi2Error, "logStatusError", "parameter %s must be %s and finite, got %.17g", rule->name,
                    rule->demand == PUS6_DEMAND_POSITIVE ? "positive" : "non-negative", *v);
        return 1;
    case PUS6_DEMAND_POSITIVE_DEFINITE:
    case PUS6_DEMAND_POSITIVE_SEMI_DEFINITE:
        return pus6_check_inertia(m, rule->name, v, rule->demand == PUS6_DEMAND_POSITIVE_DEFINITE);
    case PUS6_DEMAND_UNIT_VECTOR:
        for (i = 0; i < rule->size; i++) norm += v[i] * v[i];
        norm = sqrt(norm);
        if (fabs(norm - 1.0) <= PUS6_UNIT_TOLERANCE) return 0;
        log_message(m, fmi2Error, "logStatusError", "parameter %s must be a unit vector, got norm %.17g", rule->name, norm);
        return 1;
    case PUS6_DEMAND_BELOW:
        if (*v < m->data.real[rule->other_vr]) return 0;
        log_message(m, fmi2Error, "logStatusError", "%s must satisfy %s < %s, got %g, %g", rule->subject, rule->name,
                    rule->other, *v, m->data.real[rule->other_vr]);
        return 1;
    default:
        log_message(m, fmi2Error, "logStatusError", "internal error: parameter %s has an unknown rule %d", rule->name,
                    rule->demand);
        return 1;
    }
}

/* The checks of pus6.MechanismParameters on the FMU's mechanism parameters, in pus6's order (the reach of the
 * home pose is checked with check_pose). */
static int check_mechanism_parameters(ModelInstance *m) {
    int k;
    for (k = 0; k < PUS6_N_MECHANISM_RULES; k++)
        if (pus6_check_mechanism_rule(m, &PUS6_MECHANISM_RULES[k])) return 1;
    return 0;
}

#endif
