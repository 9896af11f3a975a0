/*
 * model_controller.c -- the native Pus6Controller FMU: every controller_kind of the Python FMU.
 *
 * The kinds are those of pus6.control.registry.CONTROLLER_KINDS, in its order, as the generated
 * controller_config.h lists them (pus6/codegen/headers.py): each with the rules of its gain
 * parameters and, but for the digital ADE-NFTSM, its continuous law. The digital ADE-NFTSM
 * (PUS6_KIND_DIGITAL_ADE_NFTSM): the law of pus6.control.DigitalAdeNftsm.sample (all three digital
 * ingredients on, gains from pus6.control.design_gains). Every other kind: its continuous law held
 * by the zero-order hold (pus6.control.Controller.sample), an adaptive one's estimate advanced by
 * one explicit-Euler step. Every kind may carry the force limit (pus6.control.ForceLimited).
 * Every formula in C is generated from pus6's kernels (controller_generated.c, see
 * pus6/codegen/controller.py), every rule, limit and table from its Python definitions
 * (controller_config.h, mechanism_rules.h). Written here by hand: the loops over those tables (the
 * gain checks with pus6's messages, the call of a kind's law), and the two Newton loops of the
 * digital law around the generated steps, which stop at the same iterate as
 * pus6.control.kernels.reaching_target and acceleration_for (same maximum counts, same exit on
 * convergence).
 *
 * Feedback (parameter feedback): 0 the state inputs x, x_dot; 1 the encoder readings d_meas, as
 * pus6.hardware.PoseEstimator: a delay line of delay_samples steps, the pose by the generated
 * Newton step of pus6.hardware.sensing_kernels repeated with the exits of
 * pus6.model.kinematics.forward_kinematics_newton (from the previous pose; no continuation fallback
 * here: a reading Newton cannot place fails the step), the rate by the generated filtered
 * backward difference. Every law reads the pose and rate it uses from the outputs x_meas and
 * x_dot_meas.
 *
 * Safety supervisor (parameter supervisor = 1, pus6.safety.Supervised, docs/safety.md): before
 * the law, the generated supervise_sample (pus6.safety.supervisor.supervise_sample: the look-ahead
 * stop from the reference inputs, the sliders and kappa at the measured pose and at the stop, the
 * checks, the latched trip, the reference to track; a stop starts from the reference's state at
 * the trip); the law tracks the
 * outputs x_d_used, x_d_dot_used, x_d_ddot_used (the reference inputs until a trip, then the
 * stop); after it the forces before the limit go into the status for the next step's force
 * check, and the generated supervisor_outputs give supervisor_state ... trip_value.
 *
 * Assistance (parameter assistance_mode 1 transparent, 2 assist-as-needed, and assistance_sync; docs/assistance.md):
 * before the supervisor, pus6.interaction.sample.assisted_reference by generated steps: the interaction force
 * from the F/T reading f_meas or the previous dq_hat and the child's pose (assistance_force_<source>_<map>), the
 * normative gait on the reference inputs (assistance_clock) or, with sync, at the phase the estimator reads off
 * the child's pose (assistance_ramp, assistance_sync), and the admittance's step (assistance_<mode>; position
 * mode: the normative gait itself) give the reference the supervisor and the law take; its parameters checked
 * by the generated PUS6_ASSISTANCE_RULES, its arrays from the generated assistance_law.
 *
 * An FMU state a host hands back (model_check_state): its kind, flags, force limits and delay line
 * must be those the parameters give, its indices within the line, its readings, pose and rate finite; the
 * assistance's mode and source those of the parameters, its reference and gain finite.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2_layer.h"
#include "casadi_call.h"
#include "controller_generated.h"
#include "mechanism_constants.h"
#include "mechanism_rules.h"
#include "mechanism_checks.h"
#include "controller_config.h"

#define R(name) (m->data.real + VR_##name)

/* ---------------------------------------------------------------------- parameters */
/* `v` as Python's repr writes a float (the shortest digits that read back as `v`, exponent
 * form below 1e-4 and from 1e16), as pus6's messages show values. */
static const char *float_text(char *text, size_t size, double v) {
    char digits[40];
    int p, exponent, decimals;
    if (!isfinite(v)) {
        snprintf(text, size, "%s", isnan(v) ? "nan" : v > 0.0 ? "inf" : "-inf");
        return text;
    }
    for (p = 1; p < 17; p++) {
        snprintf(digits, sizeof digits, "%.*e", p - 1, v);
        if (strtod(digits, NULL) == v) break;
    }
    snprintf(digits, sizeof digits, "%.*e", p - 1, v);
    exponent = atoi(strchr(digits, 'e') + 1);
    if (exponent < -4 || exponent >= 16) {
        snprintf(text, size, "%s", digits);
        return text;
    }
    decimals = p - 1 - exponent;
    if (decimals > 0)
        snprintf(text, size, "%.*f", decimals, v);
    else
        snprintf(text, size, "%.0f.0", v); /* a whole number: Python writes "900.0" */
    return text;
}

/* One rule of pus6's gain validation (Pus6GainRule of controller_config.h): every element finite and within
 * the bounds, then, with `other`, greater than that parameter's element; pus6's message for the first that
 * is not. 0 if all are. */
static int check_rule(ModelInstance *m, const Pus6GainRule *rule) {
    const double *v = m->data.real + rule->vr;
    char value[40], other[40];
    int i;
    for (i = 0; i < 6; i++) {
        float_text(value, sizeof value, v[i]);
        if (!isfinite(v[i])) {
            log_message(m, fmi2Error, "logStatusError", "parameter %s[%d] must be finite, got %s", rule->name, i + 1,
                        value);
            return 1;
        }
        if (!(rule->lower_inclusive ? v[i] >= rule->lower : v[i] > rule->lower)) {
            log_message(m, fmi2Error, "logStatusError", "parameter %s[%d] must be %s %g, got %s", rule->name, i + 1,
                        rule->lower_inclusive ? ">=" : ">", rule->lower, value);
            return 1;
        }
        if (!(rule->upper_inclusive ? v[i] <= rule->upper : v[i] < rule->upper)) {
            log_message(m, fmi2Error, "logStatusError", "parameter %s[%d] must be %s %g, got %s", rule->name, i + 1,
                        rule->upper_inclusive ? "<=" : "<", rule->upper, value);
            return 1;
        }
    }
    for (i = 0; rule->other && i < 6; i++) {
        double w = m->data.real[rule->other_vr + i];
        if (v[i] > w) continue;
        log_message(m, fmi2Error, "logStatusError", "%s must be greater than %s on every axis (%s); %s[%d] = %s <= %s[%d] = %s",
                    rule->gain, rule->other_gain, rule->why, rule->name, i + 1, float_text(value, sizeof value, v[i]),
                    rule->other, i + 1, float_text(other, sizeof other, w));
        return 1;
    }
    return 0;
}

static int check_rules(ModelInstance *m, const Pus6GainRule *rules, int n) {
    int k;
    for (k = 0; k < n; k++)
        if (check_rule(m, &rules[k])) return 1;
    return 0;
}

/* ---------------------------------------------------------------------- the law's loops */
static int reaching(ModelInstance *m, const double *s, const double *hg, double *sigma) {
    int i, it;
    for (i = 0; i < 6; i++) {
        double value, a, b, outside, u, target, converged = 0.0;
        const double *in_start[] = {&s[i], &hg[i], &R(digital_k1)[i], &m->data.state.k3[i], &R(digital_k4)[i],
                                    &R(digital_delta)[i]};
        double *out_start[] = {&value, &a, &b, &outside, &u, &target};
        if (PUS6_CALL(reaching_start, in_start, out_start)) return 1;
        if (outside != 0.0) {
            for (it = 0; it < PUS6_REACHING_ITERATIONS; it++) {
                double u_next;
                const double *in[] = {&u, &a, &b, &R(digital_k1)[i], &target};
                double *out[] = {&u_next, &converged};
                if (PUS6_CALL(reaching_newton_step, in, out)) return 1;
                u = u_next;
                if (converged != 0.0) break;
            }
        }
        {
            const double *in[] = {&value, &u, &s[i], &outside};
            double *out[] = {&sigma[i]};
            if (PUS6_CALL(reaching_finish, in, out)) return 1;
        }
    }
    return 0;
}

/* The safeguarded Newton loop of pus6.control.kernels.acceleration_for on axis i from its start (w, tol, lo, hi). */
static int acceleration_newton(ModelInstance *m, int i, const double *e1, const double *e2, double h,
                               const double *target, double w, double tol, double lo, double hi, double *w_out) {
    const double *gains[] = {&R(digital_r1)[i], &R(digital_r2)[i], &R(digital_phi1)[i], &R(digital_phi2)[i]};
    double converged = 0.0;
    int it;
    for (it = 0; it < PUS6_ACCELERATION_ITERATIONS; it++) {
        double w_next, lo_next, hi_next;
        const double *in[] = {&w, &lo, &hi, &e1[i], &e2[i], &h, target, &tol, gains[0], gains[1], gains[2], gains[3]};
        double *out[] = {&w_next, &lo_next, &hi_next, &converged};
        if (PUS6_CALL(acceleration_newton_step, in, out)) return 1;
        w = w_next;
        lo = lo_next;
        hi = hi_next;
        if (converged != 0.0) break;
    }
    *w_out = w;
    return 0;
}

/* pus6.control.kernels.acceleration_for for the targets s (into w_eq) and sigma (into w) on each axis: both
 * start from the surface at w = 0, which the generated acceleration_starts computes once for both. */
static int accelerations(ModelInstance *m, const double *e1, const double *e2, double h, const double *s,
                         const double *sigma, double *w_eq, double *w) {
    int i;
    for (i = 0; i < 6; i++) {
        double start[2][4];
        const double *in[] = {&e1[i], &e2[i], &h, &s[i], &sigma[i], &R(digital_r1)[i], &R(digital_r2)[i],
                              &R(digital_phi1)[i], &R(digital_phi2)[i]};
        double *out[] = {&start[0][0], &start[0][1], &start[0][2], &start[0][3],
                         &start[1][0], &start[1][1], &start[1][2], &start[1][3]};
        if (PUS6_CALL(acceleration_starts, in, out) ||
            acceleration_newton(m, i, e1, e2, h, &s[i], start[0][0], start[0][1], start[0][2], start[0][3], &w_eq[i]) ||
            acceleration_newton(m, i, e1, e2, h, &sigma[i], start[1][0], start[1][1], start[1][2], start[1][3], &w[i]))
            return 1;
    }
    return 0;
}

/* ---------------------------------------------------------------------- the digital ADE-NFTSM */
/* The pole placement of pus6.control.DigitalAdeNftsmParameters.for_period (after the gains and the
 * design values, checked by the kind's rules). */
static fmi2Status digital_initialise(ModelInstance *m) {
    double K[6];
    int i;
    char text[40];
    if (!(*R(period) > 0.0)) {
        log_message(m, fmi2Error, "logStatusError", "parameter period must be positive, got %s",
                    float_text(text, sizeof text, *R(period)));
        return fmi2Error;
    }
    {
        const double *in[] = {R(period), R(digital_bandwidth), R(digital_damping), R(digital_r2), R(digital_phi2),
                              R(digital_k1), R(digital_k4), R(digital_delta)};
        double *out[] = {m->data.state.k3, m->data.state.k2, K};
        if (PUS6_CALL(digital_design, in, out)) return fmi2Error;
    }
    for (i = 0; i < 6; i++) {
        if (!(m->data.state.k3[i] > 0.0)) {
            log_message(m, fmi2Error, "logStatusError",
                        "poles at digital_bandwidth[%d] = %g rad/s, digital_damping[%d] = %g need a linear reaching gain "
                        "K = %g below k4 delta^(k1-1): k3 would be %g (<= 0); raise the damping or lower k4",
                        i + 1, R(digital_bandwidth)[i], i + 1, R(digital_damping)[i], K[i], m->data.state.k3[i]);
            return fmi2Error;
        }
    }
    return fmi2OK;
}

/* pus6.control.DigitalAdeNftsm.sample: tau (before the limit) and the estimate it used. */
static fmi2Status digital_step(ModelInstance *m, double t, double h, double *tau, double *s, double *q) {
    double e1[6], e2[6], rho[6], gamma[6], hg[6], sigma[6], w_eq[6], w[6], parts[18];
    double period = *R(period);
    if (!(fabs(h - period) <= 1e-9 * fmax(fabs(h), fabs(period)))) {
        log_message(m, fmi2Error, "logStatusError",
                    "Pus6Controller step at t = %.9g s: the digital ADE-NFTSM was designed for h = %g s (parameter "
                    "period) but stepped with h = %g s", t, period, h);
        return fmi2Error;
    }
    {
        const double *in[] = {m->data.state.estimate, R(x_meas), R(x_dot_meas), R(x_d_used), R(x_d_dot_used), &h, R(digital_r1), R(digital_r2),
                              R(digital_phi1), R(digital_phi2), m->data.state.k2};
        double *out[] = {e1, e2, s, rho, gamma, hg, q};
        if (PUS6_CALL(digital_errors, in, out)) return fmi2Error;
    }
    if (reaching(m, s, hg, sigma) || accelerations(m, e1, e2, h, s, sigma, w_eq, w))
        return fmi2Error;
    {
        const double *in[] = {R(x_meas), R(x_dot_meas), R(x_d_ddot_used), w_eq, w, q, R(rail_points)};
        double *out[] = {tau, parts};
        if (m->data.state.exact ? PUS6_CALL(digital_forces_exact, in, out) : PUS6_CALL(digital_forces_paper, in, out))
            return fmi2Error;
    }
    return fmi2OK;
}

/* ---------------------------------------------------------------------- the continuous laws */
/* The kind's continuous law (Pus6Law of controller_config.h) at the sample: tau (before the limit), s and
 * the estimate it used; an adaptive law then advances its estimate by h times its derivative
 * (pus6.control.Controller.sample). Any step size, as the Python FMU. */
static fmi2Status continuous_step(ModelInstance *m, double h, double *tau, double *s, double *q) {
    const Pus6Law *law = PUS6_KINDS[m->data.state.kind].law;
    const double *in[5 + 1 + PUS6_MAX_LAW_GAINS + 1];
    double fixed[PUS6_MAX_LAW_GAINS][6], derivative[6];
    double *out[] = {tau, NULL, s, NULL, NULL, derivative}; /* tau, parts, s, e1, e2[, derivative] */
    int n = 0, n_out = law->estimate ? 6 : 5, i, k, failed;
    for (i = 0; i < 6; i++) q[i] = m->data.state.estimate[i];
    in[n++] = R(x_meas);
    in[n++] = R(x_dot_meas);
    in[n++] = R(x_d_used);
    in[n++] = R(x_d_dot_used);
    in[n++] = R(x_d_ddot_used);
    if (law->estimate) in[n++] = q;
    for (k = 0; k < law->n_gains; k++) {
        if (law->gains[k].vr >= 0) {
            in[n++] = m->data.real + law->gains[k].vr;
        } else {
            for (i = 0; i < 6; i++) fixed[k][i] = law->gains[k].value;
            in[n++] = fixed[k];
        }
    }
    in[n++] = R(rail_points);
    failed = m->data.state.exact ? pus6_call(law->exact, law->exact_work, in, n, out, n_out)
                                 : pus6_call(law->paper, law->paper_work, in, n, out, n_out);
    if (!failed && law->adaptive) {
        const double *in_step[] = {q, derivative, &h};
        double *out_step[] = {m->data.state.estimate};
        failed = PUS6_CALL(euler_step, in_step, out_step);
    }
    return failed ? fmi2Error : fmi2OK;
}

/* ---------------------------------------------------------------------- feedback 1 */
/* The parameters of feedback 1 as fmu_src/controller.py checks them; the rate filter's gain. */
static fmi2Status encoders_initialise(ModelInstance *m) {
    ModelState *st = &m->data.state;
    int feedback = m->data.integer[VR_feedback], delay = m->data.integer[VR_delay_samples];
    double cutoff = *R(rate_cutoff);
    char text[40];
    if (feedback != 0 && feedback != 1) {
        log_message(m, fmi2Error, "logStatusError", "parameter feedback must be 0 (state) or 1 (encoders), got %d",
                    feedback);
        return fmi2Error;
    }
    if (delay < 0 || delay > PUS6_MAX_DELAY_SAMPLES) {
        log_message(m, fmi2Error, "logStatusError", "parameter delay_samples must be 0..%d, got %d", PUS6_MAX_DELAY_SAMPLES,
                    delay);
        return fmi2Error;
    }
    if (!(isfinite(cutoff) && cutoff > 0.0)) {
        log_message(m, fmi2Error, "logStatusError", "parameter rate_cutoff must be a finite number > 0 (Hz), got %s",
                    float_text(text, sizeof text, cutoff));
        return fmi2Error;
    }
    st->encoders = feedback == 1;
    st->delay = delay;
    st->started = st->head = st->count = 0;
    {
        const double *in[] = {&cutoff, R(period)};
        double *out[] = {&st->gain};
        if (PUS6_CALL(filter_gain, in, out)) return fmi2Error;
    }
    return fmi2OK;
}

/* pus6.hardware.sensing.PoseEstimator._forward_kinematics without its continuation fallback:
 * Newton from `guess` with the exits of pus6.model.kinematics.forward_kinematics_newton. */
static fmi2Status forward_kinematics(ModelInstance *m, double t, const double *d, const double *guess, double *pose) {
    double x[6], x_next[6], residual = INFINITY;
    int i, it;
    for (i = 0; i < 6; i++) x[i] = guess[i];
    for (it = 0; it <= PUS6_FK_ITERATIONS; it++) {
        const double *in[] = {x, d, R(rail_points)};
        double *out[] = {x_next, &residual};
        if (PUS6_CALL(fk_newton_step, in, out)) return fmi2Error;
        if (!isfinite(residual) || residual <= PUS6_FK_TOLERANCE || it == PUS6_FK_ITERATIONS) break;
        for (i = 0; i < 6; i++) x[i] = x_next[i];
    }
    if (!(residual <= PUS6_FK_TOLERANCE)) {
        log_message(m, fmi2Error, "logStatusError",
                    "Pus6Controller step at t = %.9g s: sensing: the encoder readings give no pose: Newton's method "
                    "from the previous pose %s (residual %g m after %d steps; this FMU has no continuation fallback)",
                    t, isfinite(residual) ? "did not converge" : "left the workspace", residual, it);
        return fmi2Error;
    }
    for (i = 0; i < 6; i++) pose[i] = x[i];
    return fmi2OK;
}

/* pus6.hardware.PoseEstimator.update with the reading d_meas: x_meas and x_dot_meas. */
static fmi2Status estimate(ModelInstance *m, double t, double h) {
    ModelState *st = &m->data.state;
    int capacity = st->delay + 1, full = st->count == capacity, i, slot;
    double period = *R(period);
    if (!(fabs(h - period) <= 1e-9 * fmax(h, period))) {
        log_message(m, fmi2Error, "logStatusError",
                    "Pus6Controller step at t = %.9g s: feedback 1 estimates rates at the period %g s, stepped with %g s",
                    t, period, h);
        return fmi2Error;
    }
    for (i = 0; i < 6; i++) {
        if (!isfinite(R(d_meas)[i]) || (!st->started && !isfinite(R(x_dot)[i]))) {
            int reading = !isfinite(R(d_meas)[i]);
            log_message(m, fmi2Error, "logStatusError", "Pus6Controller step at t = %.9g s: input %s[%d] is %g", t,
                        reading ? "d_meas" : "x_dot", i + 1, reading ? R(d_meas)[i] : R(x_dot)[i]);
            return fmi2Error;
        }
    }
    if (!st->started) {
        if (forward_kinematics(m, t, R(d_meas), R(home_pose), st->pose) != fmi2OK) return fmi2Error;
        for (i = 0; i < 6; i++) st->rate[i] = R(x_dot)[i];
        st->started = 1;
    }
    if (full) { /* the oldest reading leaves the line */
        st->head = (st->head + 1) % capacity;
        st->count--;
    }
    slot = (st->head + st->count) % capacity;
    for (i = 0; i < 6; i++) st->readings[slot][i] = R(d_meas)[i];
    st->count++;
    if (full) { /* the pose and rate of the reading of delay_samples steps ago */
        double pose[6], rate[6];
        if (forward_kinematics(m, t, st->readings[st->head], st->pose, pose) != fmi2OK) return fmi2Error;
        {
            const double *in[] = {pose, st->pose, st->rate, &st->gain, &period};
            double *out[] = {rate};
            if (PUS6_CALL(rate_filter_step, in, out)) return fmi2Error;
        }
        for (i = 0; i < 6; i++) {
            st->pose[i] = pose[i];
            st->rate[i] = rate[i];
        }
    }
    for (i = 0; i < 6; i++) {
        R(x_meas)[i] = st->pose[i];
        R(x_dot_meas)[i] = st->rate[i];
    }
    return fmi2OK;
}

/* A reference's pose, rate and acceleration (three 6-vectors) copied from `from` to `to`. */
static void copy_reference(double *const to[3], const double *const from[3]) {
    int k, i;
    for (k = 0; k < 3; k++)
        for (i = 0; i < 6; i++) to[k][i] = from[k][i];
}

/* ---------------------------------------------------------------------- safety supervisor */
#define SUP_RV(name) R(supervisor_##name)
/* The checks of pus6.safety.SupervisorLimits, in its order and with its messages (prefixed as
 * the Python FMU prefixes them): its LIMIT_RULES (the generated PUS6_SUPERVISOR_RULES of
 * controller_config.h), then the empty box and the empty stroke (the mechanism's). 0 if valid. */
/* The n rules of a table of pus6.safety.limits.LimitRule (Pus6LimitRule of controller_config.h), in order, with
 * its messages after `prefix`: every element's bounds, then each at_most relation. 0 if all hold. */
static int check_limit_rules(ModelInstance *m, const Pus6LimitRule *rules, int n, const char *prefix) {
    char text[40], other[40], index[16];
    int i, k;
    for (k = 0; k < n; k++) {
        const Pus6LimitRule *rule = &rules[k];
        for (i = 0; i < rule->size; i++) {
            double v = m->data.real[rule->vr + i];
            if (!isnan(v) && (!rule->finite || isfinite(v)) && (rule->strict ? v > rule->lower : v >= rule->lower) &&
                v <= rule->upper)
                continue;
            if (rule->axes && rule->size > 6) snprintf(index, sizeof index, "[%d,%d]", i / 6 + 1, i % 6 + 1);
            else if (rule->axes) snprintf(index, sizeof index, "[%d]", i + 1);
            else index[0] = '\0';
            log_message(m, fmi2Error, "logStatusError", "%s%s%s must be %s, got %s", prefix, rule->name, index,
                        rule->need, float_text(text, sizeof text, v));
            return 1;
        }
    }
    for (k = 0; k < n; k++) {
        const Pus6LimitRule *rule = &rules[k];
        double v = m->data.real[rule->vr], bound;
        if (rule->at_most_vr < 0) continue;
        bound = m->data.real[rule->at_most_vr];
        if (!(v > bound)) continue;
        log_message(m, fmi2Error, "logStatusError", "%s%s must be <= %s, got %s > %s", prefix, rule->name,
                    rule->at_most, float_text(text, sizeof text, v), float_text(other, sizeof other, bound));
        return 1;
    }
    return 0;
}

static int check_supervisor(ModelInstance *m) {
    const char *prefix = "supervisor parameters: ";
    int i;
    if (check_limit_rules(m, PUS6_SUPERVISOR_RULES, PUS6_N_SUPERVISOR_RULES, prefix)) return 1;
    for (i = 0; i < 6; i++) {
        double margin = SUP_RV(pose_margin)[i];
        if (SUP_RV(pose_max)[i] - margin - (SUP_RV(pose_min)[i] + margin) > 0.0) continue;
        log_message(m, fmi2Error, "logStatusError",
                    "%sthe workspace box is empty on axis %d: pose_min[%d] = %g, pose_max[%d] = %g with "
                    "pose_margin[%d] = %g", prefix, i + 1, i + 1, SUP_RV(pose_min)[i], i + 1, SUP_RV(pose_max)[i], i + 1,
                    margin);
        return 1;
    }
    if (!(*R(stroke_max) - *SUP_RV(stroke_margin) > *R(stroke_min) + *SUP_RV(stroke_margin))) {
        log_message(m, fmi2Error, "logStatusError",
                    "%sthe stroke is empty: stroke_min = %g m, stroke_max = %g m with stroke_margin = %g m", prefix,
                    *R(stroke_min), *R(stroke_max), *SUP_RV(stroke_margin));
        return 1;
    }
    return 0;
}

/* pus6.safety.Supervised.supervise of the `reference` (pose, rate, acceleration: the reference inputs or the
 * assistance's): the new status in `next` and the reference the law tracks in the outputs x_d_used,
 * x_d_dot_used, x_d_ddot_used (a copy of `reference` when off). */
static fmi2Status supervise_step(ModelInstance *m, double t, double h, double reference[3][6], double *next) {
    double estop;
    if (!m->data.state.supervised) {
        double *const used[3] = {R(x_d_used), R(x_d_dot_used), R(x_d_ddot_used)};
        const double *const from[3] = {reference[0], reference[1], reference[2]};
        copy_reference(used, from);
        return fmi2OK;
    }
    estop = *R(estop) > 0.5 ? 1.0 : 0.0;
    {
        const double *in[] = {m->data.state.supervisor, &t, R(x_meas), R(x_dot_meas), reference[0], reference[1],
                              reference[2], &h, &estop, R(rail_points), SUP_RV(pose_min), SUP_RV(pose_max),
                              SUP_RV(pose_margin), SUP_RV(rate_max), SUP_RV(force_max), R(stroke_min), R(stroke_max),
                              SUP_RV(stroke_margin), SUP_RV(condition_max), SUP_RV(deceleration), SUP_RV(jerk_max),
                              SUP_RV(tracking_max), SUP_RV(tracking_rate_max), SUP_RV(saturation_force),
                              SUP_RV(saturation_time_max), SUP_RV(jump_allowance), SUP_RV(estimator_max),
                              SUP_RV(estimator_time_max)};
        double *out[] = {next, R(x_d_used), R(x_d_dot_used), R(x_d_ddot_used)};
        if (PUS6_CALL(supervise_sample, in, out)) return fmi2Error;
    }
    return fmi2OK;
}

/* After a successful step: keep the status with this step's forces (before the limit) and
 * report it (pus6.safety.kernels.supervisor_outputs). */
static fmi2Status supervisor_finish(ModelInstance *m, double t, double *next, const double *tau) {
    int i;
    if (!m->data.state.supervised) return fmi2OK;
    for (i = 0; i < 6; i++) next[PUS6_SUPERVISOR_FORCE + i] = tau[i];
    for (i = 0; i < PUS6_SUPERVISOR_STATUS_SIZE; i++) m->data.state.supervisor[i] = next[i];
    {
        const double *in[] = {m->data.state.supervisor, &t};
        double *out[] = {R(supervisor_state), R(trip_reason), R(trip_time), R(trip_index), R(trip_value)};
        if (PUS6_CALL(supervisor_outputs, in, out)) return fmi2Error;
    }
    return fmi2OK;
}

/* Parameter supervisor and its limits; a clear status and outputs. */
static fmi2Status supervisor_initialise(ModelInstance *m) {
    int supervisor = m->data.integer[VR_supervisor], i;
    if (supervisor != 0 && supervisor != 1) {
        log_message(m, fmi2Error, "logStatusError", "parameter supervisor must be 0 (off) or 1 (on), got %d", supervisor);
        return fmi2Error;
    }
    if (supervisor && check_supervisor(m)) return fmi2Error;
    m->data.state.supervised = supervisor;
    for (i = 0; i < PUS6_SUPERVISOR_STATUS_SIZE; i++) m->data.state.supervisor[i] = 0.0;
    *R(supervisor_state) = *R(trip_reason) = *R(trip_time) = *R(trip_index) = *R(trip_value) = 0.0;
    for (i = 0; i < 6; i++) R(x_d_used)[i] = R(x_d_dot_used)[i] = R(x_d_ddot_used)[i] = 0.0;
    return fmi2OK;
}

/* ---------------------------------------------------------------------- the assistance */
/* Parameters assistance_mode, assistance_force_source, assistance_sync and, with a mode or sync, the assistance_*
 * rules (pus6.interaction.assistance.FMU_RULES, as fmu_src/controller.py checks them); the generated
 * assistance_law and, with sync, the phase estimator's gains and start (phase 0 at the normative cadence). */
static fmi2Status assistance_initialise(ModelInstance *m) {
    ModelState *st = &m->data.state;
    int mode = m->data.integer[VR_assistance_mode], source = m->data.integer[VR_assistance_force_source];
    int sync = m->data.integer[VR_assistance_sync], i;
    if (mode < 0 || mode > PUS6_N_ASSISTANCE_MODES) {
        log_message(m, fmi2Error, "logStatusError", "parameter assistance_mode must be 0..%d, got %d",
                    PUS6_N_ASSISTANCE_MODES, mode);
        return fmi2Error;
    }
    if (source < 0 || source >= PUS6_N_FORCE_SOURCES) {
        log_message(m, fmi2Error, "logStatusError", "parameter assistance_force_source must be 0..%d, got %d",
                    PUS6_N_FORCE_SOURCES - 1, source);
        return fmi2Error;
    }
    if (sync != 0 && sync != 1) {
        log_message(m, fmi2Error, "logStatusError", "parameter assistance_sync must be 0 (off) or 1 (on), got %d", sync);
        return fmi2Error;
    }
    st->assist_mode = mode;
    st->assist_source = source;
    st->assist_sync = sync;
    st->assist_started = 0;
    st->assist_gain = st->phase = st->nu = st->k_phase = st->k_frequency = 0.0;
    for (i = 0; i < 6; i++)
        st->x_r[i] = st->x_r_dot[i] = st->assist_weights[i] = st->compliance[i] = st->assist_law[i] = 0.0;
    *R(assist_gain) = *R(robot_phase) = *R(robot_cadence) = 0.0;
    if (!mode && !sync) return fmi2OK;
    if (check_limit_rules(m, PUS6_ASSISTANCE_RULES, PUS6_N_ASSISTANCE_RULES, "assistance ")) return fmi2Error;
    {
        const double *in[] = {R(assistance_error_scale), R(assistance_harness_stiffness), R(assistance_forgetting),
                              R(assistance_learning), R(assistance_stride_time), R(assistance_gain_max), R(period)};
        double *out[] = {st->assist_weights, st->compliance, st->assist_law};
        if (PUS6_CALL(assistance_law, in, out)) return fmi2Error;
    }
    st->assist_gain = *R(assistance_gain_initial);
    if (sync) {
        const double zero = 0.0;
        const double *in_gains[] = {R(assistance_sync_bandwidth)}, *in_clock[] = {&zero, R(assistance_stride_time)};
        double *out_gains[] = {&st->k_phase, &st->k_frequency}, *out_clock[] = {&st->phase, &st->nu};
        if (PUS6_CALL(assistance_phase_gains, in_gains, out_gains) || PUS6_CALL(assistance_clock, in_clock, out_clock))
            return fmi2Error;
    }
    return fmi2OK;
}

/* The normative gait of this step (pose, rate, acceleration) into x_n and the robot's phase and cadence outputs:
 * with sync, the gait at the estimator's phase (generated assistance_ramp and assistance_sync, the estimator
 * advanced), else the reference inputs on the clock (assistance_clock). */
static fmi2Status normative_gait(ModelInstance *m, double t, const double *y_est, double x_n[3][6]) {
    ModelState *st = &m->data.state;
    if (!st->assist_sync) {
        const double *in[] = {&t, R(assistance_stride_time)};
        double *out[] = {R(robot_phase), R(robot_cadence)};
        double *const to[3] = {x_n[0], x_n[1], x_n[2]};
        const double *const inputs[3] = {R(x_d), R(x_d_dot), R(x_d_ddot)};
        copy_reference(to, inputs);
        return PUS6_CALL(assistance_clock, in, out) ? fmi2Error : fmi2OK;
    }
    {
        const double cube = PUS6_RAMP_CUBE, square = PUS6_SQUARE;
        double r, r1, r2, phase, nu;
        const double *in_ramp[] = {&t, R(assistance_ramp_duration), &cube};
        double *out_ramp[] = {&r, &r1, &r2};
        const double *in[] = {&st->phase, &st->nu, y_est, R(assistance_gait_mean), &r, &r1, &r2,
                              R(assistance_cycle_real), R(assistance_cycle_imag), R(assistance_sync_weights),
                              &st->k_phase, &st->k_frequency, &square, R(period)};
        double *out[] = {x_n[0], x_n[1], x_n[2], &phase, &nu};
        if (PUS6_CALL(assistance_ramp, in_ramp, out_ramp) || PUS6_CALL(assistance_sync, in, out)) return fmi2Error;
        *R(robot_phase) = st->phase;
        *R(robot_cadence) = st->nu;
        st->phase = phase;
        st->nu = nu;
    }
    return fmi2OK;
}

/* pus6.interaction.sample.assisted_reference at sample time t: the reference the supervisor and the law take
 * (pose, rate, acceleration), from the F/T reading f_meas (or the previous step's dq_hat), the measured pose and
 * the normative gait (normative_gait); the assistance's state and outputs after it. Without a mode or sync, the
 * reference inputs. */
static fmi2Status assisted_reference(ModelInstance *m, double t, double reference[3][6]) {
    ModelState *st = &m->data.state;
    double vectors[30], force[6], y_est[6], x_n[3][6], x_r[6], x_r_dot[6], gain;
    double *const to[3] = {reference[0], reference[1], reference[2]};
    int i;
    if (!st->assist_mode && !st->assist_sync) {
        const double *const inputs[3] = {R(x_d), R(x_d_dot), R(x_d_ddot)};
        copy_reference(to, inputs);
        return fmi2OK;
    }
    for (i = 0; i < 6; i++) {
        if (isfinite(R(f_meas)[i])) continue;
        log_message(m, fmi2Error, "logStatusError", "Pus6Controller step at t = %.9g s: input f_meas[%d] is %g", t,
                    i + 1, R(f_meas)[i]);
        return fmi2Error;
    }
    if (!st->assist_started) {  /* the reference starts at the state inputs */
        for (i = 0; i < 12; i++) {
            const char *name = i < 6 ? "x" : "x_dot";
            double v = i < 6 ? R(x)[i] : R(x_dot)[i - 6];
            if (isfinite(v)) continue;
            log_message(m, fmi2Error, "logStatusError", "Pus6Controller step at t = %.9g s: input %s[%d] is %g", t,
                        name, i % 6 + 1, v);
            return fmi2Error;
        }
        for (i = 0; i < 6; i++) {
            st->x_r[i] = R(x)[i];
            st->x_r_dot[i] = R(x_dot)[i];
        }
        st->assist_started = 1;
    }
    {
        const Pus6Generated *f = &PUS6_ASSISTANCE_FORCES[st->assist_source][st->exact];
        const double *in[] = {R(x_meas), R(f_meas), R(dq_hat), st->compliance, R(rail_points)};
        double *out[] = {force, y_est};
        if (pus6_call(f->f, f->work, in, 5, out, 2)) return fmi2Error;
    }
    if (normative_gait(m, t, y_est, x_n) != fmi2OK) return fmi2Error;
    if (!st->assist_mode) {  /* position mode, synchronised: the normative gait at the child's phase */
        const double *const normative[3] = {x_n[0], x_n[1], x_n[2]};
        copy_reference(to, normative);
        *R(assist_gain) = st->assist_gain;
        return fmi2OK;
    }
    for (i = 0; i < 6; i++) {
        vectors[i] = R(assistance_admittance_mass)[i];
        vectors[6 + i] = R(assistance_admittance_damping)[i];
        vectors[12 + i] = R(assistance_field_stiffness)[i];
        vectors[18 + i] = R(assistance_field_damping)[i];
        vectors[24 + i] = st->assist_weights[i];
    }
    {
        const Pus6Generated *step = &PUS6_ASSISTANCE_STEPS[st->assist_mode - 1];
        const double *in[] = {&st->assist_gain, st->x_r, st->x_r_dot, x_n[0], x_n[1], y_est, force, vectors,
                              st->assist_law};
        double *out[] = {x_r, x_r_dot, reference[2], &gain};
        if (pus6_call(step->f, step->work, in, 9, out, 4)) return fmi2Error;
    }
    for (i = 0; i < 6; i++) {
        st->x_r[i] = reference[0][i] = x_r[i];
        st->x_r_dot[i] = reference[1][i] = x_r_dot[i];
    }
    st->assist_gain = *R(assist_gain) = gain;
    return fmi2OK;
}

/* ---------------------------------------------------------------------- hooks */
fmi2Status model_initialise(ModelInstance *m) {
    int kind = m->data.integer[VR_controller_kind], euler = m->data.integer[VR_euler_rates], i;
    if (kind < 0 || kind >= PUS6_N_KINDS) {
        log_message(m, fmi2Error, "logStatusError", "parameter controller_kind must be 0..%d, got %d", PUS6_N_KINDS - 1,
                    kind);
        return fmi2Error;
    }
    if (euler != 0 && euler != 1) {
        log_message(m, fmi2Error, "logStatusError", "parameter euler_rates must be 0 (exact) or 1 (paper), got %d", euler);
        return fmi2Error;
    }
    if (check_mechanism_parameters(m)) return fmi2Error;  /* the nominal model, as pus6.Mechanism does */
    {
        char why[512];
        const double zero[6] = {0.0, 0.0, 0.0, 0.0, 0.0, 0.0};
        if (check_pose(m, R(home_pose), zero, euler == 0, 0, why, sizeof why)) {
            log_message(m, fmi2Error, "logStatusError", "parameter home_pose: %s", why);
            return fmi2Error;
        }
    }
    if (check_rules(m, PUS6_KINDS[kind].rules, PUS6_KINDS[kind].n_rules)) return fmi2Error;
    if (kind == PUS6_KIND_DIGITAL_ADE_NFTSM && digital_initialise(m) != fmi2OK) return fmi2Error;
    for (i = 0; i < 6; i++) {
        double limit = R(force_limit)[i];
        char text[40];
        if (!(limit >= 0.0)) {
            log_message(m, fmi2Error, "logStatusError", "parameter force_limit[%d] must be >= 0 (%g = none), got %s", i + 1,
                        PUS6_NO_FORCE_LIMIT, float_text(text, sizeof text, limit));
            return fmi2Error;
        }
        m->data.state.limit[i] = limit == PUS6_NO_FORCE_LIMIT ? INFINITY : limit;
        m->data.state.estimate[i] = 0.0;
        R(tau)[i] = R(dq_hat)[i] = R(s)[i] = R(x_meas)[i] = R(x_dot_meas)[i] = 0.0;
    }
    if (supervisor_initialise(m) != fmi2OK) return fmi2Error;
    if (encoders_initialise(m) != fmi2OK) return fmi2Error;
    if (assistance_initialise(m) != fmi2OK) return fmi2Error;
    m->data.state.exact = euler == 0;
    m->data.state.kind = kind;
    return fmi2OK;
}

/* One sample: the measured state, the assistance's reference, the supervisor, the law, the force limit, the
 * outputs. */
static fmi2Status sample(ModelInstance *m, double t, double h) {
    double tau[6], s[6], q[6], limited[6], clipped[6], next[PUS6_SUPERVISOR_STATUS_SIZE], reference[3][6];
    int i, failed = 0;
    char why[512];
    fmi2Status status;
    if (m->data.state.encoders) {
        if (estimate(m, t, h) != fmi2OK) return fmi2Error;
    } else {
        for (i = 0; i < 6; i++) {
            R(x_meas)[i] = R(x)[i];
            R(x_dot_meas)[i] = R(x_dot)[i];
        }
    }
    if (check_pose(m, R(x_meas), R(x_dot_meas), m->data.state.exact, 0, why, sizeof why)) {
        log_message(m, fmi2Error, "logStatusError", "Pus6Controller step at t = %.9g s: measured state: %s", t, why);
        return fmi2Error;
    }
    if (assisted_reference(m, t, reference) != fmi2OK || supervise_step(m, t, h, reference, next) != fmi2OK)
        return fmi2Error;
    status =
        m->data.state.kind == PUS6_KIND_DIGITAL_ADE_NFTSM ? digital_step(m, t, h, tau, s, q) : continuous_step(m, h, tau, s, q);
    if (status != fmi2OK) return status;
    for (i = 0; i < 6; i++) failed |= !isfinite(tau[i]);
    if (failed) {
        const double *x = R(x_meas);
        log_message(m, fmi2Error, "logStatusError",
                    "Pus6Controller step at t = %.9g s: the controller's model is unreachable or singular at the "
                    "measured pose [%.6g, %.6g, %.6g, %.6g, %.6g, %.6g]", t, x[0], x[1], x[2], x[3], x[4], x[5]);
        return fmi2Error;
    }
    {
        const double *in[] = {tau, m->data.state.limit};
        double *out[] = {limited, clipped};
        if (PUS6_CALL(clip_forces, in, out)) return fmi2Error;
    }
    for (i = 0; i < 6; i++) {
        R(tau)[i] = limited[i];
        R(dq_hat)[i] = q[i];
        R(s)[i] = s[i];
    }
    if (supervisor_finish(m, t, next, tau) != fmi2OK) return fmi2Error;
    if (m->data.state.kind == PUS6_KIND_DIGITAL_ADE_NFTSM)
        for (i = 0; i < 6; i++) m->data.state.estimate[i] = q[i];
    return fmi2OK;
}

/* What a sample without encoders and supervisor writes before it can still fail: the measured state and the
 * reference used (copies of the inputs), and an adaptive law's estimate. model_do_step puts them back after a
 * failure itself, so the layer needs no copy of the whole ModelData (MODEL_STEP_KEEPS_DATA_ON_FAILURE). */
static const int WRITTEN_BEFORE_FAILURE[] = {VR_x_meas, VR_x_dot_meas, VR_x_d_used, VR_x_d_dot_used, VR_x_d_ddot_used};
#define N_WRITTEN_BEFORE_FAILURE ((int)(sizeof WRITTEN_BEFORE_FAILURE / sizeof WRITTEN_BEFORE_FAILURE[0]))

fmi2Status model_do_step(ModelInstance *m, double t, double h) {
    double saved[N_WRITTEN_BEFORE_FAILURE][6], estimate[6];
    fmi2Status status;
    int k, i;
    if (!MODEL_STEP_KEEPS_DATA_ON_FAILURE(m)) return sample(m, t, h);  /* the layer restores m->data */
    for (k = 0; k < N_WRITTEN_BEFORE_FAILURE; k++)
        for (i = 0; i < 6; i++) saved[k][i] = m->data.real[WRITTEN_BEFORE_FAILURE[k] + i];
    for (i = 0; i < 6; i++) estimate[i] = m->data.state.estimate[i];
    status = sample(m, t, h);
    if (status == fmi2OK || status == fmi2Warning) return status;
    for (k = 0; k < N_WRITTEN_BEFORE_FAILURE; k++)
        for (i = 0; i < 6; i++) m->data.real[WRITTEN_BEFORE_FAILURE[k] + i] = saved[k][i];
    for (i = 0; i < 6; i++) m->data.state.estimate[i] = estimate[i];
    return status;
}

/* ---------------------------------------------------------------------- a state handed back */
/* 1 with the reason unless the flag `value` is the one the parameter gives (`expected`). */
static int flag_differs(char *why, size_t size, const char *field, int value, int expected, const char *parameter,
                        int parameter_value) {
    if (value == expected) return 0;
    snprintf(why, size, "%s = %d but parameter %s = %d", field, value, parameter, parameter_value);
    return 1;
}

/* 1 with the reason unless the n doubles of `v` are finite. */
static int not_finite(char *why, size_t size, const char *field, const double *v, int n) {
    int i;
    for (i = 0; i < n; i++) {
        if (isfinite(v[i])) continue;
        snprintf(why, size, "%s[%d] = %g (must be finite)", field, i, v[i]);
        return 1;
    }
    return 0;
}

/* The law's fields of an initialised state: the kind, the map and the force limits (a NaN limit would
 * let any force through). */
static int bad_law_state(const ModelData *data, char *why, size_t size) {
    const ModelState *st = &data->state;
    const int *integer = data->integer;
    int i;
    if (st->kind < 0 || st->kind >= PUS6_N_KINDS || st->kind != integer[VR_controller_kind]) {
        snprintf(why, size, "kind = %d (0..%d, and parameter controller_kind = %d)", st->kind, PUS6_N_KINDS - 1,
                 integer[VR_controller_kind]);
        return 1;
    }
    if (flag_differs(why, size, "exact", st->exact, integer[VR_euler_rates] == 0, "euler_rates",
                     integer[VR_euler_rates]) ||
        flag_differs(why, size, "supervised", st->supervised, integer[VR_supervisor] == 1, "supervisor",
                     integer[VR_supervisor]))
        return 1;
    for (i = 0; i < 6; i++) {
        double limit = data->real[VR_force_limit + i];
        if (st->limit[i] == (limit == PUS6_NO_FORCE_LIMIT ? INFINITY : limit)) continue;
        snprintf(why, size, "limit[%d] = %g but parameter force_limit[%d] = %g", i, st->limit[i], i + 1, limit);
        return 1;
    }
    return 0;
}

/* The fields of feedback 1 (the delay line): every index and count within the line and, with the
 * encoders on, the readings, pose and rate finite (as every reading is, and every pose and rate a
 * step keeps). */
static int bad_encoder_state(const ModelData *data, char *why, size_t size) {
    const ModelState *st = &data->state;
    int feedback = data->integer[VR_feedback], delay = data->integer[VR_delay_samples];
    if (flag_differs(why, size, "encoders", st->encoders, feedback == 1, "feedback", feedback) ||
        flag_differs(why, size, "delay", st->delay, delay, "delay_samples", delay))
        return 1;
    if (st->delay < 0 || st->delay > PUS6_MAX_DELAY_SAMPLES || (st->started != 0 && st->started != 1)) {
        snprintf(why, size, "delay = %d (0..%d), started = %d (0 or 1)", st->delay, PUS6_MAX_DELAY_SAMPLES,
                 st->started);
        return 1;
    }
    if (st->head < 0 || st->head > st->delay || st->count < 0 || st->count > st->delay + 1) {
        snprintf(why, size, "delay line head = %d, count = %d outside 0..%d and 0..%d (delay = %d)", st->head,
                 st->count, st->delay, st->delay + 1, st->delay);
        return 1;
    }
    return st->encoders &&
           (not_finite(why, size, "readings", &st->readings[0][0], 6 * (PUS6_MAX_DELAY_SAMPLES + 1)) ||
            not_finite(why, size, "pose", st->pose, 6) || not_finite(why, size, "rate", st->rate, 6));
}

/* The fields of the assistance: its mode and source those the parameters give, the started flag 0 or 1 and,
 * with a mode, the reference, gain and initialisation's arrays finite (as every step keeps them). */
static int bad_assistance_state(const ModelData *data, char *why, size_t size) {
    const ModelState *st = &data->state;
    int mode = data->integer[VR_assistance_mode], source = data->integer[VR_assistance_force_source];
    int sync = data->integer[VR_assistance_sync];
    if (flag_differs(why, size, "assist_mode", st->assist_mode, mode, "assistance_mode", mode) ||
        flag_differs(why, size, "assist_source", st->assist_source, source, "assistance_force_source", source) ||
        flag_differs(why, size, "assist_sync", st->assist_sync, sync, "assistance_sync", sync))
        return 1;
    if (st->assist_started != 0 && st->assist_started != 1) {
        snprintf(why, size, "assist_started = %d (0 or 1)", st->assist_started);
        return 1;
    }
    if (st->assist_sync && (not_finite(why, size, "phase", &st->phase, 1) || not_finite(why, size, "nu", &st->nu, 1) ||
                            not_finite(why, size, "k_phase", &st->k_phase, 1) ||
                            not_finite(why, size, "k_frequency", &st->k_frequency, 1)))
        return 1;
    return (st->assist_mode || st->assist_sync) &&
           (not_finite(why, size, "x_r", st->x_r, 6) || not_finite(why, size, "x_r_dot", st->x_r_dot, 6) ||
            not_finite(why, size, "assist_gain", &st->assist_gain, 1) ||
            not_finite(why, size, "assist_weights", st->assist_weights, 6) ||
            not_finite(why, size, "compliance", st->compliance, 6) || not_finite(why, size, "assist_law", st->assist_law, 6));
}

int model_check_state(const ModelData *data, char *why, size_t size) {
    if (!data->initialised) return 0;  /* model_initialise sets the state up from the parameters */
    return bad_law_state(data, why, size) || bad_encoder_state(data, why, size) ||
           bad_assistance_state(data, why, size);
}

void model_update_outputs(ModelInstance *m) { (void)m; }
