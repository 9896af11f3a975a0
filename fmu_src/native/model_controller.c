/*
 * model_controller.c -- the native Pus6Controller FMU: the digital ADE-NFTSM.
 *
 * The law of pus6.control.DigitalAdeNftsm.sample (all three digital ingredients on, gains
 * from pus6.control.design_gains), with every formula in C generated from
 * pus6.control.kernels (controller_generated.c, see pus6/codegen/controller.py). Written here
 * by hand: the parameter checks with messages (those of pus6's gain validation), and the
 * two Newton loops around the generated steps, which stop at the same iterate as
 * pus6.control.kernels.reaching_target and acceleration_for (same maximum counts, same exit
 * on convergence).
 */
#include <math.h>
#include <stdio.h>

#include "fmi2_layer.h"
#include "casadi_call.h"
#include "controller_generated.h"

/* pus6.control.kernels.REACHING_ITERATIONS and ACCELERATION_ITERATIONS (checked by the tests). */
#define REACHING_ITERATIONS 60
#define ACCELERATION_ITERATIONS 100
/* controller_kind of the digital ADE-NFTSM (fmu_src/controller.py KINDS). */
#define KIND_DIGITAL 0

#define R(name) (m->data.real + VR_##name)

/* ---------------------------------------------------------------------- parameters */
static int axis_range(ModelInstance *m, const char *name, const double *v, double lower, double upper) {
    int i;
    for (i = 0; i < 6; i++) {
        if (!(v[i] > lower && v[i] < upper)) {
            if (isinf(upper))
                log_message(m, fmi2Error, "logStatusError", "parameter %s[%d] must be > %g, got %.17g", name, i + 1, lower, v[i]);
            else
                log_message(m, fmi2Error, "logStatusError", "parameter %s[%d] must be in (%g, %g), got %.17g", name, i + 1,
                            lower, upper, v[i]);
            return 1;
        }
    }
    return 0;
}

static int check_gains(ModelInstance *m) {
    int i;
    if (axis_range(m, "digital_r1", R(digital_r1), 0.0, INFINITY) || axis_range(m, "digital_r2", R(digital_r2), 0.0, INFINITY) ||
        axis_range(m, "digital_phi2", R(digital_phi2), 1.0, 2.0) || axis_range(m, "digital_phi1", R(digital_phi1), 1.0, INFINITY) ||
        axis_range(m, "digital_k1", R(digital_k1), 0.0, 1.0) || axis_range(m, "digital_delta", R(digital_delta), 0.0, 1.0) ||
        axis_range(m, "digital_k4", R(digital_k4), 0.0, INFINITY) ||
        axis_range(m, "digital_bandwidth", R(digital_bandwidth), 0.0, INFINITY) ||
        axis_range(m, "digital_damping", R(digital_damping), 0.0, INFINITY))
        return 1;
    for (i = 0; i < 6; i++) {
        if (!(R(digital_phi1)[i] > R(digital_phi2)[i])) {
            log_message(m, fmi2Error, "logStatusError",
                        "phi1 must be greater than phi2 on every axis (non-singular fast terminal surface); axis %d has "
                        "digital_phi1 = %.17g <= digital_phi2 = %.17g", i, R(digital_phi1)[i], R(digital_phi2)[i]);
            return 1;
        }
    }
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
            for (it = 0; it < REACHING_ITERATIONS; it++) {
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

static int acceleration(ModelInstance *m, const double *e1, const double *e2, double h, const double *target, double *w_out) {
    int i, it;
    for (i = 0; i < 6; i++) {
        double w, tol, lo, hi, converged = 0.0;
        const double *gains[] = {&R(digital_r1)[i], &R(digital_r2)[i], &R(digital_phi1)[i], &R(digital_phi2)[i]};
        const double *in_start[] = {&e1[i], &e2[i], &h, &target[i], gains[0], gains[1], gains[2], gains[3]};
        double *out_start[] = {&w, &tol, &lo, &hi};
        if (PUS6_CALL(acceleration_start, in_start, out_start)) return 1;
        for (it = 0; it < ACCELERATION_ITERATIONS; it++) {
            double w_next, lo_next, hi_next;
            const double *in[] = {&w, &lo, &hi, &e1[i], &e2[i], &h, &target[i], &tol, gains[0], gains[1], gains[2], gains[3]};
            double *out[] = {&w_next, &lo_next, &hi_next, &converged};
            if (PUS6_CALL(acceleration_newton_step, in, out)) return 1;
            w = w_next;
            lo = lo_next;
            hi = hi_next;
            if (converged != 0.0) break;
        }
        w_out[i] = w;
    }
    return 0;
}

/* ---------------------------------------------------------------------- hooks */
fmi2Status model_initialise(ModelInstance *m) {
    int kind = m->data.integer[VR_controller_kind], euler = m->data.integer[VR_euler_rates], i;
    double K[6];
    if (kind < 0 || kind > 4) {
        log_message(m, fmi2Error, "logStatusError", "parameter controller_kind must be 0..4, got %d", kind);
        return fmi2Error;
    }
    if (kind != KIND_DIGITAL) {
        log_message(m, fmi2Error, "logStatusError",
                    "parameter controller_kind = %d: the native controller FMU implements the digital ADE-NFTSM "
                    "(controller_kind = 0) only; use the Python FMU (build_fmu.py --kind python) for the other kinds", kind);
        return fmi2Error;
    }
    if (euler != 0 && euler != 1) {
        log_message(m, fmi2Error, "logStatusError", "parameter euler_rates must be 0 (exact) or 1 (paper), got %d", euler);
        return fmi2Error;
    }
    if (!(*R(period) > 0.0)) {
        log_message(m, fmi2Error, "logStatusError", "parameter period must be positive, got %.17g", *R(period));
        return fmi2Error;
    }
    for (i = 0; i < 6; i++) {
        double limit = R(force_limit)[i];
        if (!(limit >= 0.0)) {
            log_message(m, fmi2Error, "logStatusError", "parameter force_limit[%d] must be >= 0 (0 = none), got %.17g", i + 1, limit);
            return fmi2Error;
        }
        m->data.state.limit[i] = limit > 0.0 ? limit : INFINITY;
    }
    if (check_gains(m)) return fmi2Error;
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
        m->data.state.estimate[i] = 0.0;
        R(tau)[i] = R(dq_hat)[i] = R(s)[i] = 0.0;
    }
    m->data.state.exact = euler == 0;
    return fmi2OK;
}

fmi2Status model_do_step(ModelInstance *m, double t, double h) {
    double e1[6], e2[6], s[6], rho[6], gamma[6], hg[6], q[6], sigma[6], w_eq[6], w[6], tau[6], parts[18], clipped[6];
    double period = *R(period);
    int i;
    if (!(fabs(h - period) <= 1e-9 * fmax(fabs(h), fabs(period)))) {
        log_message(m, fmi2Error, "logStatusError",
                    "Pus6Controller step at t = %.9g s: the digital ADE-NFTSM was designed for h = %g s (parameter "
                    "period) but stepped with h = %g s", t, period, h);
        return fmi2Error;
    }
    {
        const double *in[] = {m->data.state.estimate, R(x), R(x_dot), R(x_d), R(x_d_dot), &h, R(digital_r1), R(digital_r2),
                              R(digital_phi1), R(digital_phi2), m->data.state.k2};
        double *out[] = {e1, e2, s, rho, gamma, hg, q};
        if (PUS6_CALL(digital_errors, in, out)) return fmi2Error;
    }
    if (reaching(m, s, hg, sigma) || acceleration(m, e1, e2, h, s, w_eq) || acceleration(m, e1, e2, h, sigma, w))
        return fmi2Error;
    {
        const double *in[] = {R(x), R(x_dot), R(x_d_ddot), w_eq, w, q, R(rail_points)};
        double *out[] = {tau, parts};
        int failed = m->data.state.exact ? PUS6_CALL(digital_forces_exact, in, out) : PUS6_CALL(digital_forces_paper, in, out);
        for (i = 0; i < 6; i++) failed |= !isfinite(tau[i]);
        if (failed) {
            const double *x = R(x);
            log_message(m, fmi2Error, "logStatusError",
                        "Pus6Controller step at t = %.9g s: the controller's model is unreachable or singular at the "
                        "measured pose [%.6g, %.6g, %.6g, %.6g, %.6g, %.6g]", t, x[0], x[1], x[2], x[3], x[4], x[5]);
            return fmi2Error;
        }
    }
    {
        double limited[6];
        const double *in[] = {tau, m->data.state.limit};
        double *out[] = {limited, clipped};
        if (PUS6_CALL(clip_forces, in, out)) return fmi2Error;
        for (i = 0; i < 6; i++) {
            R(tau)[i] = limited[i];
            R(dq_hat)[i] = q[i];
            R(s)[i] = s[i];
            m->data.state.estimate[i] = q[i];
        }
    }
    return fmi2OK;
}

void model_update_outputs(ModelInstance *m) { (void)m; }
