/*
 * model_plant.c -- the native Pus6Plant FMU: the 6-PUS mechanism with modelling error.
 *
 * The same model as fmu_src/plant.py, with the physics in C generated from pus6's kernels
 * (plant_generated.c, see pus6/codegen/plant.py): between communication points the state is
 * advanced by ceil(h / max_step) steps of pus6.dynamics.rk4_step under the held tau and
 * wrench (Mechanism.integrate_held); the outputs d_dot, dq and jacobian_condition are
 * evaluated when read (dq depends directly on the inputs tau and wrench). What is written
 * here by hand is the FMU's bookkeeping: parameter checks with messages (mirroring
 * pus6.MechanismParameters and the Python FMU), the substep loop and the pose checks of
 * pus6.Mechanism (reach, leg and Euler singularity, conditioning limit, stroke).
 */
#include <math.h>
#include <stdio.h>

#include "fmi2_layer.h"
#include "casadi_call.h"
#include "plant_constants.h"
#include "plant_generated.h"

/* FMU start value that stands for an unbounded stroke (fmu_src/common.py UNBOUNDED_STROKE). */
#define UNBOUNDED_STROKE 1e3

#define R(name) (m->data.real + VR_##name)

static const char *map_name(int exact) { return exact ? "exact" : "paper"; }

static double eps_vector(ModelInstance *m, int k) {
    return m->data.real[k == 0 ? VR_eps_M : k == 1 ? VR_eps_C : VR_eps_G];
}

/* Slider positions and health measures of pose x (the generated plant_pose). */
typedef struct {
    double d[6], kappa, radicand[6], transmission[6];
} PoseMeasures;

static int evaluate_pose(ModelInstance *m, const double *x, PoseMeasures *p) {
    const double *in[] = {x, R(rail_points)};
    double *out[] = {p->d, &p->kappa, p->radicand, p->transmission};
    return PUS6_CALL(plant_pose, in, out);
}

static void format_pose(const double *x, char *text, size_t size) {
    snprintf(text, size, "[%.6g, %.6g, %.6g, %.6g, %.6g, %.6g]", x[0], x[1], x[2], x[3], x[4], x[5]);
}

/* The checks of pus6.Mechanism at a pose: 0 if it is valid, else a message in `why`. */
static int check_pose(ModelInstance *m, const double *x, const double *x_dot, char *why, size_t size) {
    PoseMeasures o;
    char pose[200];
    int i;
    format_pose(x, pose, sizeof pose);
    for (i = 0; i < 6; i++) {
        if (!isfinite(x[i]) || !isfinite(x_dot[i])) {
            snprintf(why, size, "the state is not finite at pose %s (x[%d] = %g, x_dot[%d] = %g)", pose, i + 1, x[i],
                     i + 1, x_dot[i]);
            return 1;
        }
    }
    if (evaluate_pose(m, x, &o) != 0) {
        snprintf(why, size, "internal error: generated plant_pose failed");
        return 1;
    }
    for (i = 0; i < 6; i++) {
        if (!(o.radicand[i] >= 0.0)) {
            snprintf(why, size, "leg %d cannot reach pose %s (l^2 - |r_perp|^2 = %.6g m^2)", i + 1, pose, o.radicand[i]);
            return 1;
        }
    }
    for (i = 0; i < 6; i++) {
        if (fabs(o.transmission[i]) < PUS6_TRANSMISSION_TOLERANCE) {
            snprintf(why, size, "leg %d is singular at pose %s (e.s = %.3g)", i + 1, pose, o.transmission[i]);
            return 1;
        }
    }
    if (m->data.state.exact && fabs(cos(x[4])) < PUS6_EULER_TOLERANCE) {
        snprintf(why, size, "the Euler-rate map is singular at pose %s (cos(beta) = %.3g)", pose, cos(x[4]));
        return 1;
    }
    if (!(o.kappa <= PUS6_CONDITION_LIMIT)) {
        snprintf(why, size, "pose %s is beyond the conditioning limit: condition number %.4g > %g", pose, o.kappa,
                 PUS6_CONDITION_LIMIT);
        return 1;
    }
    for (i = 0; i < 6; i++) {
        double lo = *R(stroke_min), hi = *R(stroke_max);
        if ((fabs(lo) < UNBOUNDED_STROKE && o.d[i] < lo) || (fabs(hi) < UNBOUNDED_STROKE && o.d[i] > hi)) {
            snprintf(why, size, "slider %d leaves its stroke [%g, %g] m at pose %s (d = %.6g m)", i + 1, lo, hi, pose,
                     o.d[i]);
            return 1;
        }
    }
    for (i = 0; i < 6; i++) m->data.real[VR_d + i] = o.d[i];
    return 0;
}

/* ---------------------------------------------------------------------- parameters */
static int positive(ModelInstance *m, const char *name, double value, int strict) {
    if (strict ? value > 0.0 : value >= 0.0) return 0;
    log_message(m, fmi2Error, "logStatusError", "parameter %s must be %s and finite, got %.17g", name,
                strict ? "positive" : "non-negative", value);
    return 1;
}

/* Symmetric, and positive definite (strict) or semi-definite: every principal minor. */
static int inertia(ModelInstance *m, const char *name, const double *I, int strict) {
    double scale = 1.0, minor2[3], det;
    int r, c;
    for (r = 0; r < 9; r++) scale = fmax(scale, fabs(I[r]));
    for (r = 0; r < 3; r++)
        for (c = 0; c < 3; c++)
            if (fabs(I[3 * r + c] - I[3 * c + r]) > 1e-12 * scale) {
                log_message(m, fmi2Error, "logStatusError", "parameter %s must be symmetric: [%d,%d] = %.17g but [%d,%d] = %.17g",
                            name, r + 1, c + 1, I[3 * r + c], c + 1, r + 1, I[3 * c + r]);
                return 1;
            }
    minor2[0] = I[0] * I[4] - I[1] * I[3];
    minor2[1] = I[0] * I[8] - I[2] * I[6];
    minor2[2] = I[4] * I[8] - I[5] * I[7];
    det = I[0] * minor2[2] - I[1] * (I[3] * I[8] - I[5] * I[6]) + I[2] * (I[3] * I[7] - I[4] * I[6]);
    if (strict ? !(I[0] > 0 && minor2[0] > 0 && det > 0)
               : !(I[0] >= 0 && I[4] >= 0 && I[8] >= 0 && minor2[0] >= 0 && minor2[1] >= 0 && minor2[2] >= 0 && det >= 0)) {
        log_message(m, fmi2Error, "logStatusError", "parameter %s must be positive %sdefinite, got [[%g, %g, %g], [%g, %g, %g], [%g, %g, %g]]",
                    name, strict ? "" : "semi-", I[0], I[1], I[2], I[3], I[4], I[5], I[6], I[7], I[8]);
        return 1;
    }
    return 0;
}

static int check_parameters(ModelInstance *m) {
    const double *s = R(rail_axis);
    double norm = sqrt(s[0] * s[0] + s[1] * s[1] + s[2] * s[2]);
    int euler = m->data.integer[VR_euler_rates];
    if (euler != 0 && euler != 1) {
        log_message(m, fmi2Error, "logStatusError", "parameter euler_rates must be 0 (exact) or 1 (paper), got %d", euler);
        return 1;
    }
    if (!(*R(max_step) > 0.0)) {
        log_message(m, fmi2Error, "logStatusError", "parameter max_step must be positive, got %.17g", *R(max_step));
        return 1;
    }
    if (positive(m, "link_length", *R(link_length), 1) || positive(m, "platform_mass", *R(platform_mass), 1) ||
        positive(m, "slider_mass", *R(slider_mass), 1) || positive(m, "link_mass", *R(link_mass), 1) ||
        positive(m, "link_inertia_transverse", *R(link_inertia_transverse), 1) ||
        positive(m, "link_inertia_axial", *R(link_inertia_axial), 0) || positive(m, "payload_mass", *R(payload_mass), 0) ||
        inertia(m, "platform_inertia", R(platform_inertia), 1) || inertia(m, "payload_inertia", R(payload_inertia), 0))
        return 1;
    if (fabs(norm - 1.0) > 1e-9) {
        log_message(m, fmi2Error, "logStatusError", "parameter rail_axis must be a unit vector, got norm %.17g", norm);
        return 1;
    }
    if (!(*R(stroke_min) < *R(stroke_max))) {
        log_message(m, fmi2Error, "logStatusError", "stroke limits must satisfy stroke_min < stroke_max, got %g, %g",
                    *R(stroke_min), *R(stroke_max));
        return 1;
    }
    return 0;
}

/* ---------------------------------------------------------------------- hooks */
fmi2Status model_initialise(ModelInstance *m) {
    char why[512];
    double zero[6] = {0, 0, 0, 0, 0, 0};
    int i;
    if (check_parameters(m)) return fmi2Error;
    m->data.state.exact = m->data.integer[VR_euler_rates] == 0;
    if (check_pose(m, R(home_pose), zero, why, sizeof why)) {
        log_message(m, fmi2Error, "logStatusError", "parameter home_pose: %s", why);
        return fmi2Error;
    }
    if (check_pose(m, R(x0), R(x_dot0), why, sizeof why)) {
        log_message(m, fmi2Error, "logStatusError", "initial state x0, x_dot0: %s", why);
        return fmi2Error;
    }
    for (i = 0; i < 6; i++) {
        m->data.real[VR_x + i] = m->data.real[VR_x0 + i];
        m->data.real[VR_x_dot + i] = m->data.real[VR_x_dot0 + i];
    }
    return check_pose(m, R(x), R(x_dot), why, sizeof why) ? fmi2Error : fmi2OK;
}

fmi2Status model_do_step(ModelInstance *m, double t, double h) {
    double x[6], v[6], x_next[6], v_next[6], eps[3] = {eps_vector(m, 0), eps_vector(m, 1), eps_vector(m, 2)};
    double ratio = h / *R(max_step) - 1e-9, dt;
    long substeps = ratio > 1.0 ? (long)ceil(ratio) : 1, k;
    char why[512];
    int i;
    dt = h / (double)substeps;
    for (i = 0; i < 6; i++) {
        x[i] = m->data.real[VR_x + i];
        v[i] = m->data.real[VR_x_dot + i];
    }
    for (k = 0; k < substeps; k++) {
        const double *in[] = {x, v, R(tau), R(wrench), R(rail_points), eps, &dt};
        double *out[] = {x_next, v_next};
        int failed = m->data.state.exact ? PUS6_CALL(plant_step_exact, in, out) : PUS6_CALL(plant_step_paper, in, out);
        for (i = 0; i < 6; i++) failed |= !isfinite(x_next[i]) || !isfinite(v_next[i]);
        if (failed) {
            char pose[200];
            format_pose(x, pose, sizeof pose);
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
    if (check_pose(m, x, v, why, sizeof why)) {
        log_message(m, fmi2Error, "logStatusError", "Pus6Plant step at t = %.9g s failed: %s", t, why);
        return fmi2Error;
    }
    for (i = 0; i < 6; i++) {
        m->data.real[VR_x + i] = x[i];
        m->data.real[VR_x_dot + i] = v[i];
    }
    return fmi2OK;
}

void model_update_outputs(ModelInstance *m) {
    double eps[3] = {eps_vector(m, 0), eps_vector(m, 1), eps_vector(m, 2)};
    const double *in[] = {R(x), R(x_dot), R(tau), R(wrench), R(rail_points), eps};
    double *out[] = {R(d_dot), R(dq), R(jacobian_condition)};
    if (m->data.state.exact) PUS6_CALL(plant_outputs_exact, in, out);
    else PUS6_CALL(plant_outputs_paper, in, out);
}
