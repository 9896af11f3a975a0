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
 *
 * With drives = 1 the plant runs the drive model of pus6.hardware.actuation (docs/actuation.md) between tau
 * and the sliders, in co-simulation only: each step is pus6.hardware.actuation_kernels.advance, the substeps of
 * the generated plant_drive_step_<map> (drive_substep) with the current loop's output from drive_stage_lags at
 * the stage times, as many as drive_step_limit at the pose allows (pose_substeps), the end stops checked after
 * each; the current loop starts at the first step's saturated tau (DriveState.start). The drive functions are
 * generated from pus6's kernels (pus6/codegen/drives.py); what is written here is the loop around them.
 *
 * With child_body = 1 a child's pelvis (state: the outputs y, y_dot) is coupled to the platform by the harness
 * (docs/fmu.md): each communication step is one RK4 step of the generated plant_child_step_<map>
 * (pus6.interaction.kernels.coupled_rk4) under the inputs child_wanted_* and child_strength, and dq takes the
 * harness's wrench (plant_harness_wrench_<map>) as part of the external wrench. Co-simulation, drives = 0 only.
 */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "fmi2_layer.h"
#include "casadi_call.h"
#include "mechanism_constants.h"
#include "mechanism_rules.h"
#include "plant_generated.h"
#include "drive_constants.h"
#include "child_rules.h"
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

/* ---------------------------------------------------------------------- drives */
/* A drive_* limit, bandwidth or end stop as pus6.hardware.Actuation holds it: PUS6_NO_DRIVE_LIMIT and an end stop
 * at |value| >= PUS6_UNBOUNDED_STROKE are none (infinite). */
static double drive_limit(double value) { return value == PUS6_NO_DRIVE_LIMIT ? INFINITY : value; }
static double drive_stop(double value) { return fabs(value) >= PUS6_UNBOUNDED_STROKE ? copysign(INFINITY, value) : value; }

/* The drive model of the parameters `real` into `s` (chain, time constant, peak force, end stops): what
 * model_initialise sets up and model_check_state compares. Nonzero if a generated call failed. */
static int drive_setup(const double *real, ModelState *s) {
    double speed_limit[6], bandwidth = drive_limit(real[VR_drive_current_loop_bandwidth]);
    const double *chain_in[] = {s->drive_force_limit, speed_limit, real + VR_drive_speed_limit_gain,
                                real + VR_drive_coulomb_friction, real + VR_drive_viscous_friction,
                                real + VR_drive_friction_velocity};
    const double *bandwidth_in[] = {&bandwidth};
    double *chain_out[] = {s->drive_chain}, *time_out[] = {&s->drive_time_constant};
    int i;
    for (i = 0; i < 6; i++) {
        s->drive_force_limit[i] = drive_limit(real[VR_drive_force_limit + i]);
        speed_limit[i] = drive_limit(real[VR_drive_speed_limit + i]);
    }
    s->drive_stroke[0] = drive_stop(real[VR_drive_stroke_min]);
    s->drive_stroke[1] = drive_stop(real[VR_drive_stroke_max]);
    return PUS6_CALL(drive_chain, chain_in, chain_out) | PUS6_CALL(drive_time_constant, bandwidth_in, time_out);
}

/* The checks of pus6.hardware.Actuation, naming the parameter: limits, bandwidth and friction >= 0 (none:
 * PUS6_NO_DRIVE_LIMIT),
 * gain and friction velocity > 0, stroke_min < stroke_max; and the drives only in co-simulation. */
static int check_drive_parameters(ModelInstance *m) {
    static const char *const nonnegative[] = {"drive_force_limit", "drive_speed_limit", "drive_current_loop_bandwidth",
                                              "drive_coulomb_friction", "drive_viscous_friction"};
    const int first[] = {VR_drive_force_limit, VR_drive_speed_limit, VR_drive_current_loop_bandwidth,
                         VR_drive_coulomb_friction, VR_drive_viscous_friction};
    const int count[] = {N_drive_force_limit, N_drive_speed_limit, N_drive_current_loop_bandwidth,
                         N_drive_coulomb_friction, N_drive_viscous_friction};
    int drives = m->data.integer[VR_drives], k, i;
    if (drives != 0 && drives != 1) {
        log_message(m, fmi2Error, "logStatusError", "parameter drives must be 0 (ideal actuators) or 1 (the drive "
                    "model), got %d", drives);
        return 1;
    }
    if (drives && m->model_exchange) {
        log_message(m, fmi2Error, "logStatusError", "parameter drives = 1: the drive model (a current loop held over "
                    "each communication step, end stops checked after each substep) runs in co-simulation only; "
                    "instantiate Pus6Plant for co-simulation, or set drives = 0 (ideal actuators) for Model Exchange");
        return 1;
    }
    for (k = 0; k < 5; k++)
        for (i = 0; i < count[k]; i++)
            if (!(m->data.real[first[k] + i] >= 0.0)) {
                char element[16] = "";
                if (count[k] > 1) snprintf(element, sizeof element, "[%d]", i + 1);
                log_message(m, fmi2Error, "logStatusError", "parameter %s%s must be >= 0 (%g = none), got %.17g",
                            nonnegative[k], element, PUS6_NO_DRIVE_LIMIT, m->data.real[first[k] + i]);
                return 1;
            }
    if (!(*R(drive_speed_limit_gain) > 0.0) || !(*R(drive_friction_velocity) > 0.0)) {
        int gain = !(*R(drive_speed_limit_gain) > 0.0);
        log_message(m, fmi2Error, "logStatusError", "parameter %s must be > 0, got %.17g",
                    gain ? "drive_speed_limit_gain" : "drive_friction_velocity",
                    gain ? *R(drive_speed_limit_gain) : *R(drive_friction_velocity));
        return 1;
    }
    if (!(drive_stop(*R(drive_stroke_min)) < drive_stop(*R(drive_stroke_max)))) {
        log_message(m, fmi2Error, "logStatusError", "parameters drive_stroke_min = %.17g, drive_stroke_max = %.17g "
                    "must satisfy drive_stroke_min < drive_stroke_max", *R(drive_stroke_min), *R(drive_stroke_max));
        return 1;
    }
    return 0;
}

/* The first slider at or beyond an end stop (pus6.hardware.actuation_kernels.at_end_stop), its number 1..6 and
 * the stop in *upper (1) or *upper = 0; 0 if none. */
static int end_stop_reached(const ModelState *s, const double *d, int *upper) {
    int i;
    for (i = 0; i < 6; i++)
        if (d[i] <= s->drive_stroke[0] || d[i] >= s->drive_stroke[1]) {
            *upper = !(d[i] <= s->drive_stroke[0]);
            return i + 1;
        }
    return 0;
}

static void log_end_stop(ModelInstance *m, const double *x, const double *d, int slider, int upper, const char *when) {
    char pose[200];
    pus6_format_pose(x, pose, sizeof pose);
    log_message(m, fmi2Error, "logStatusError", "Pus6Plant: slider %d reached its %s end stop %g m (d = %.7g m)%s at "
                "pose %s", slider, upper ? "upper" : "lower", m->data.state.drive_stroke[upper], d[slider - 1], when,
                pose);
}

/* The current loop's output `elapsed` (s) after the communication point under the held saturated `target` (N). */
static int drive_lag_at(const ModelState *s, const double *target, double elapsed, double *lag) {
    const double *in[] = {s->drive_lag, target, &elapsed, &s->drive_time_constant};
    double *out[] = {lag};
    return PUS6_CALL(drive_lag, in, out);
}

/* The command saturated to the peak force (N) and the current loop's output at the communication point (before
 * the first step: the saturated command, DriveState.start). */
static int drive_sample(ModelInstance *m, double *target, double *lag) {
    ModelState *s = &m->data.state;
    const double *in[] = {R(tau), s->drive_force_limit};
    double *out[] = {target};
    int i, failed = PUS6_CALL(drive_saturate, in, out);
    if (!s->drive_started) {
        for (i = 0; i < 6; i++) lag[i] = target[i];
        return failed;
    }
    return failed | drive_lag_at(s, target, 0.0, lag);
}

/* One substep of dt from (x, v, work, loss) under the current loop's output at its stage times (drive_stage_lags). */
static int drive_substep(ModelInstance *m, const double *target, double t0, double dt, const double *eps, double *x,
                         double *v, double *work, double *loss) {
    const ModelState *s = &m->data.state;
    double lag1[6], lag2[6], lag4[6];
    const double *lag_in[] = {s->drive_lag, target, &t0, &dt, &s->drive_time_constant};
    double *lag_out[] = {lag1, lag2, lag4};
    const double *in[] = {x, v, work, loss, lag1, lag2, lag4, R(wrench), s->drive_chain, R(rail_points), eps, &dt};
    double x_next[6], v_next[6], work_next[6], loss_next[6];
    double *out[] = {x_next, v_next, work_next, loss_next};
    int i, failed = PUS6_CALL(drive_stage_lags, lag_in, lag_out);
    failed |= s->exact ? PUS6_CALL(plant_drive_step_exact, in, out) : PUS6_CALL(plant_drive_step_paper, in, out);
    for (i = 0; i < 6; i++) failed |= !isfinite(x_next[i]) || !isfinite(v_next[i]);
    if (failed) return 1;
    for (i = 0; i < 6; i++) {
        x[i] = x_next[i];
        v[i] = v_next[i];
        work[i] = work_next[i];
        loss[i] = loss_next[i];
    }
    return 0;
}

/* A communication step under the drives (pus6.hardware.actuation.advance); the state and drive outputs are
 * stored only if it succeeds. */
static fmi2Status drive_step(ModelInstance *m, double t, double h, const double *eps) {
    ModelState *s = &m->data.state;
    double x[6], v[6], work[6], loss[6], target[6], start[6], limit = NAN, dt;
    const double *limit_in[] = {R(x), R(rail_points), eps, s->drive_chain, R(max_step)};
    double *limit_out[] = {&limit};
    long substeps, n;
    char why[512];
    int i, upper, slider;
    if (drive_sample(m, target, start) || PUS6_CALL(drive_step_limit, limit_in, limit_out) || !(limit > 0.0)) {
        log_message(m, fmi2Error, "logStatusError", "Pus6Plant step at t = %.9g s failed: the drives' substep at the "
                    "pose is %g s (generated drive functions)", t, limit);
        return fmi2Error;
    }
    substeps = substep_count(m, t, h, limit);
    if (substeps == 0) return fmi2Error;  /* more than PUS6_MAX_SUBSTEPS: refused with a message */
    for (i = 0; i < 6; i++) {
        x[i] = m->data.real[VR_x + i];
        v[i] = m->data.real[VR_x_dot + i];
        work[i] = m->data.real[VR_actuator_work + i];
        loss[i] = m->data.real[VR_friction_loss + i];
        s->drive_lag[i] = start[i];  /* the current loop at the communication point (started from the first step) */
    }
    s->drive_started = 1;
    dt = h / (double)substeps;
    for (n = 0; n < substeps; n++) {
        PoseMeasures o;
        char pose[200], when[96];
        if (drive_substep(m, target, (double)n * dt, dt, eps, x, v, work, loss)) {  /* x unchanged: its start */
            pus6_format_pose(x, pose, sizeof pose);
            log_message(m, fmi2Error, "logStatusError", "Pus6Plant step at t = %.9g s failed: the dynamics under the "
                        "drives met an unreachable or singular pose within %.3g s of pose %s (%s Euler-rate map)", t, dt,
                        pose, map_name(s->exact));
            return fmi2Error;
        }
        if (pus6_evaluate_pose(m, x, &o) == 0 && (slider = end_stop_reached(s, o.d, &upper)) != 0) {
            snprintf(when, sizeof when, " %.4g ms after the communication point t = %.9g s", (double)(n + 1) * dt * 1000.0,
                     t);
            log_end_stop(m, x, o.d, slider, upper, when);
            return fmi2Error;
        }
    }
    if (check_pose(m, x, v, s->exact, 1, why, sizeof why)) {
        log_message(m, fmi2Error, "logStatusError", "Pus6Plant step at t = %.9g s failed: %s", t, why);
        return fmi2Error;
    }
    if (drive_lag_at(s, target, h, s->drive_lag)) return fmi2Error;
    for (i = 0; i < 6; i++) {
        m->data.real[VR_x + i] = x[i];
        m->data.real[VR_x_dot + i] = v[i];
        m->data.real[VR_actuator_work + i] = work[i];
        m->data.real[VR_friction_loss + i] = loss[i];
    }
    return fmi2OK;
}

/* The drive outputs (PLANT_DRIVES) and dq with the acceleration (PLANT_DQ) under the drives at the current state
 * and inputs: pus6.hardware.actuation.at_sample and sample_uncertainty (against the nominal plant). */
static void drive_outputs(ModelInstance *m, const double *eps) {
    ModelState *s = &m->data.state;
    double target[6], lag[6];
    const double *in[] = {R(x), R(x_dot), R(tau), R(wrench), lag, s->drive_chain, R(rail_points), eps};
    double d_dot[6];  /* the output d_dot stays its group's (plant_d_dot_<map>) */
    double *out[] = {R(dq), s->x_ddot, R(tau_applied), R(friction), R(speed_limited), d_dot};
    int i;
    drive_sample(m, target, lag);
    if (s->exact) PUS6_CALL(plant_drive_outputs_exact, in, out);
    else PUS6_CALL(plant_drive_outputs_paper, in, out);
    for (i = 0; i < 6; i++) {
        m->data.real[VR_drive_lag + i] = lag[i];
        m->data.real[VR_x_ddot + i] = s->x_ddot[i];
    }
}

/* The drive outputs of ideal actuators: the sliders feel tau. */
static void ideal_drive_outputs(ModelInstance *m) {
    int i;
    for (i = 0; i < 6; i++) {
        m->data.real[VR_tau_applied + i] = m->data.real[VR_drive_lag + i] = m->data.real[VR_tau + i];
        m->data.real[VR_friction + i] = m->data.real[VR_speed_limited + i] = 0.0;
    }
}

/* ---------------------------------------------------------------------- the child's body */
/* The checks of the child_body parameters: 0 or 1, with drives = 0 in co-simulation only, and every element of the
 * harness_* and child_* arrays as child_rules.h (pus6.interaction.coupled.BODY_ARRAYS) demands. */
static int check_child_parameters(ModelInstance *m) {
    int body = m->data.integer[VR_child_body], k, i;
    if (body != 0 && body != 1) {
        log_message(m, fmi2Error, "logStatusError", "parameter child_body must be 0 (no child) or 1 (the child's "
                    "body), got %d", body);
        return 1;
    }
    if (!body) return 0;
    if (m->data.integer[VR_drives] || m->model_exchange) {
        log_message(m, fmi2Error, "logStatusError", "parameter child_body = 1 goes with drives = 0 in co-simulation "
                    "(drives = %d, %s)", m->data.integer[VR_drives], m->model_exchange ? "Model Exchange" :
                    "co-simulation");
        return 1;
    }
    for (k = 0; k < PUS6_N_BODY_RULES; k++) {
        const Pus6BodyRule *rule = &PUS6_BODY_RULES[k];
        for (i = 0; i < rule->size; i++) {
            double v = m->data.real[rule->vr + i];
            int ok = isfinite(v) && (rule->demand == PUS6_BODY_FINITE || v > 0.0 ||
                                     (rule->demand == PUS6_BODY_NON_NEGATIVE && v == 0.0));
            if (!ok) {
                log_message(m, fmi2Error, "logStatusError", "parameter %s[%d] must be %s and finite, got %.17g",
                            rule->name, i + 1, rule->words, v);
                return 1;
            }
        }
    }
    return 0;
}

/* The harness's wrench on the platform at the current state (N, N m; plant_harness_wrench_<map>). */
static int harness_wrench(ModelInstance *m, double *wrench) {
    const double *in[] = {R(x), R(x_dot), R(y), R(y_dot), R(harness_stiffness), R(harness_damping)};
    double *out[] = {wrench};
    return m->data.state.exact ? PUS6_CALL(plant_harness_wrench_exact, in, out)
                               : PUS6_CALL(plant_harness_wrench_paper, in, out);
}

/* The end of a step without the drives: the pose checks at (x, v), then x and x_dot stored (fmi2OK), or the
 * reason logged and nothing stored (fmi2Error). */
static fmi2Status store_checked_state(ModelInstance *m, double t, const double *x, const double *v) {
    char why[512];
    int i;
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

/* One communication step of platform and child: one RK4 step of h (<= max_step) of plant_child_step_<map>; the
 * state (x, x_dot, y, y_dot) is stored only if it succeeds. */
static fmi2Status child_step(ModelInstance *m, double t, double h, const double *eps) {
    double wanted[54], x[6], v[6], y[6], w[6];
    const double *in[] = {R(x), R(x_dot), R(y), R(y_dot), R(tau), R(wrench), wanted, R(child_strength),
                          R(rail_points), eps, &h, R(harness_stiffness), R(harness_damping), R(child_mass),
                          R(child_stiffness), R(child_damping), R(child_sag)};
    double *out[] = {x, v, y, w};
    int i, j, failed;
    long substeps = substep_count(m, t, h, *R(max_step));
    if (substeps != 1) {  /* 0: more than PUS6_MAX_SUBSTEPS, refused with a message */
        if (substeps > 1)
            log_message(m, fmi2Error, "logStatusError", "Pus6Plant step at t = %.9g s refused: with child_body = 1 "
                        "the plant takes one coupled RK4 step per communication step: the step %.17g s must be <= "
                        "max_step = %g s", t, h, *R(max_step));
        return fmi2Error;
    }
    for (j = 0; j < 3; j++)  /* (stage, pose/rate/acceleration, axis), as pus6.interaction.coupled.WantedGait.step */
        for (i = 0; i < 6; i++) {
            wanted[18 * j + i] = R(child_wanted_pose)[6 * j + i];
            wanted[18 * j + 6 + i] = R(child_wanted_rate)[6 * j + i];
            wanted[18 * j + 12 + i] = R(child_wanted_acceleration)[6 * j + i];
        }
    failed = m->data.state.exact ? PUS6_CALL(plant_child_step_exact, in, out) : PUS6_CALL(plant_child_step_paper, in, out);
    for (i = 0; i < 6; i++) failed |= !isfinite(x[i]) || !isfinite(v[i]) || !isfinite(y[i]) || !isfinite(w[i]);
    if (failed) {
        char pose[200];
        pus6_format_pose(R(x), pose, sizeof pose);
        log_message(m, fmi2Error, "logStatusError", "Pus6Plant step at t = %.9g s failed: the coupled dynamics met an "
                    "unreachable or singular pose within %.3g s of pose %s (%s Euler-rate map)", t, h, pose,
                    map_name(m->data.state.exact));
        return fmi2Error;
    }
    if (store_checked_state(m, t, x, v) != fmi2OK) return fmi2Error;
    for (i = 0; i < 6; i++) {
        m->data.real[VR_y + i] = y[i];
        m->data.real[VR_y_dot + i] = w[i];
    }
    return fmi2OK;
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
    return check_drive_parameters(m) || check_child_parameters(m);
}

/* ---------------------------------------------------------------------- hooks */
/* The drive model of the parameters, and the start pose within its end stops (Drives.at_sample at the start). */
static fmi2Status initialise_drives(ModelInstance *m) {
    ModelState *s = &m->data.state;
    int slider, upper;
    s->drives = m->data.integer[VR_drives];
    s->drive_started = 0;
    if (!s->drives) return fmi2OK;
    if (drive_setup(m->data.real, s)) {
        log_message(m, fmi2Error, "logStatusError", "internal error: generated drive_chain or drive_time_constant failed");
        return fmi2Error;
    }
    if ((slider = end_stop_reached(s, R(d), &upper)) != 0) {
        log_end_stop(m, R(x), R(d), slider, upper, " at the start");
        return fmi2Error;
    }
    return fmi2OK;
}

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
        m->data.real[VR_actuator_work + i] = m->data.real[VR_friction_loss + i] = 0.0;
    }
    if (check_pose(m, R(x), R(x_dot), m->data.state.exact, 1, why, sizeof why)) return fmi2Error;
    m->data.state.child_body = m->data.integer[VR_child_body];
    for (i = 0; i < 6; i++) {  /* the child starts at its wanted pose and rate (row 1 of the inputs) */
        m->data.real[VR_y + i] = m->data.state.child_body ? R(child_wanted_pose)[i] : 0.0;
        m->data.real[VR_y_dot + i] = m->data.state.child_body ? R(child_wanted_rate)[i] : 0.0;
    }
    return initialise_drives(m);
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
    long substeps, k;
    double dt;
    int i;
    if (m->data.state.drives) return drive_step(m, t, h, eps);
    if (m->data.state.child_body) return child_step(m, t, h, eps);
    substeps = substep_count(m, t, h, *R(max_step));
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
    return store_checked_state(m, t, x, v);
}

/* The drives' part of a state handed back: the flags as the parameters set them, the drive model that of the
 * parameters, the current loop and the energies finite. */
static int check_drive_state(const ModelData *data, char *why, size_t size) {
    const ModelState *s = &data->state;
    ModelState expected = *s;
    int i;
    if (s->drives != data->integer[VR_drives] || (s->drive_started != 0 && s->drive_started != 1)) {
        snprintf(why, size, "drives = %d, drive_started = %d but parameter drives = %d", s->drives, s->drive_started,
                 data->integer[VR_drives]);
        return 1;
    }
    if (!s->drives) return 0;
    if (drive_setup(data->real, &expected) ||
        memcmp(expected.drive_chain, s->drive_chain, sizeof s->drive_chain) != 0 ||
        memcmp(expected.drive_force_limit, s->drive_force_limit, sizeof s->drive_force_limit) != 0 ||
        memcmp(expected.drive_stroke, s->drive_stroke, sizeof s->drive_stroke) != 0 ||
        memcmp(&expected.drive_time_constant, &s->drive_time_constant, sizeof s->drive_time_constant) != 0) {
        snprintf(why, size, "the drive model differs from that of the drive_* parameters");
        return 1;
    }
    for (i = 0; i < 6; i++)
        if (!isfinite(s->drive_lag[i]) || !isfinite(data->real[VR_actuator_work + i]) ||
            !isfinite(data->real[VR_friction_loss + i])) {
            snprintf(why, size, "the drives' state is not finite: drive_lag[%d] = %g, actuator_work[%d] = %g, "
                     "friction_loss[%d] = %g", i + 1, s->drive_lag[i], i + 1, data->real[VR_actuator_work + i], i + 1,
                     data->real[VR_friction_loss + i]);
            return 1;
        }
    return 0;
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
        if (!isfinite(r[VR_y + i]) || !isfinite(r[VR_y_dot + i])) {
            snprintf(why, size, "the child's state is not finite: y[%d] = %g, y_dot[%d] = %g", i + 1, r[VR_y + i], i + 1,
                     r[VR_y_dot + i]);
            return 1;
        }
    }
    if (data->state.child_body != data->integer[VR_child_body]) {
        snprintf(why, size, "child_body = %d but parameter child_body = %d", data->state.child_body,
                 data->integer[VR_child_body]);
        return 1;
    }
    return check_drive_state(data, why, size);
}

/* d of the current x where fmi2SetContinuousStates left it pending (NaN where a leg cannot reach). */
static void store_pending_slider_positions(ModelInstance *m, const PoseMeasures *o) {
    int i;
    for (i = 0; i < 6; i++) m->data.real[VR_d + i] = o->d[i];
    m->data.state.d_pending = 0;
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
    if (m->data.state.drives && (groups & (PLANT_DQ | PLANT_DRIVES))) {
        drive_outputs(m, eps);  /* one generated call gives both groups: both are up to date */
        m->outputs_valid |= PLANT_DQ | PLANT_DRIVES;
    } else if (groups & PLANT_DRIVES) {
        ideal_drive_outputs(m);
    }
    if ((groups & PLANT_DQ) && !m->data.state.drives) {
        double wrench[6];  /* the input, plus the harness's wrench with the child's body */
        const double *in[] = {R(x), R(x_dot), R(tau), wrench, R(rail_points), eps};
        double *out[] = {R(dq), m->data.state.x_ddot};  /* the acceleration: the next step's first stage */
        int i;
        if (m->data.state.child_body) harness_wrench(m, wrench);
        for (i = 0; i < 6; i++) wrench[i] = m->data.state.child_body ? R(wrench)[i] + wrench[i] : R(wrench)[i];
        if (exact) PUS6_CALL(plant_dq_exact, in, out);
        else PUS6_CALL(plant_dq_paper, in, out);
        for (i = 0; i < 6; i++) m->data.real[VR_x_ddot + i] = m->data.state.x_ddot[i];
    }
    if (groups & PLANT_CONDITION) {
        const double *in[] = {R(x), R(rail_points)};
        double *out[] = {R(jacobian_condition)};
        PUS6_CALL(plant_condition, in, out);
    }
    if ((groups & PLANT_D) && m->data.state.d_pending) {
        PoseMeasures o;
        if (pus6_evaluate_pose(m, R(x), &o) == 0) store_pending_slider_positions(m, &o);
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
    int i;
    for (i = 0; i < 6; i++) {
        m->data.real[VR_x + i] = states[i];
        m->data.real[VR_x_dot + i] = states[6 + i];
    }
    /* d, stored by every CS step, follows the state when it is read (the PLANT_D group): a solver sets the states
     * far more often than a host reads d */
    m->data.state.d_pending = 1;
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
    if (m->data.state.d_pending) store_pending_slider_positions(m, &o);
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
