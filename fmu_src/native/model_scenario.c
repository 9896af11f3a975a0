/*
 * model_scenario.c -- the native Pus6Scenario FMU: reference trajectory and disturbance.
 *
 * As fmu_src/scenario.py: case 1 and 2 are the built-in scenarios paper-case1/2, case 0 the
 * custom sinusoid-plus-step setting; the values come from scenario_generated.c, generated from
 * pus6.inputs.trajectories and pus6.inputs.disturbances (pus6/codegen/scenario.py). The outputs are
 * evaluated at each communication point t_k = k h, computed as k * h (the time the in-process
 * simulator uses) when t + h is within 1e-9 h of it.
 */
#include <math.h>
#include <stdio.h>

#include "fmi2_layer.h"
#include "casadi_call.h"
#include "scenario_generated.h"

#define R(name) (m->data.real + VR_##name)

static int publish(ModelInstance *m, double t) {
    double *out[] = {R(x_d), R(x_d_dot), R(x_d_ddot), R(wrench)};
    const double *at[] = {&t};
    switch (m->data.state.initialised_case) {
    case 1:
        return PUS6_CALL(scenario_case1, at, out);
    case 2:
        return PUS6_CALL(scenario_case2, at, out);
    default: {
        const double *in[] = {&t, R(offset), R(rate), R(amplitude), R(phase), R(wrench_amplitude), R(step_value),
                              R(omega), R(wrench_omega), R(step_start), R(step_end)};
        return PUS6_CALL(scenario_custom, in, out);
    }
    }
}

fmi2Status model_initialise(ModelInstance *m) {
    int which = m->data.integer[VR_case];
    if (which != 0 && which != 1 && which != 2) {
        log_message(m, fmi2Error, "logStatusError", "parameter case must be 0, 1 or 2, got %d", which);
        return fmi2Error;
    }
    if (which == 0 && !(*R(step_end) > *R(step_start))) {
        log_message(m, fmi2Error, "logStatusError", "step end (%.17g s) must be after its start (%.17g s)", *R(step_end),
                    *R(step_start));
        return fmi2Error;
    }
    m->data.state.initialised_case = which;
    return publish(m, 0.0) ? fmi2Error : fmi2OK;
}

fmi2Status model_do_step(ModelInstance *m, double t, double h) {
    double next = t + h, k = nearbyint(next / h);
    if (fabs(k * h - next) <= 1e-9 * h) next = k * h;
    if (publish(m, next)) {
        log_message(m, fmi2Error, "logStatusError", "internal error: the generated scenario function failed at t = %g s", next);
        return fmi2Error;
    }
    return fmi2OK;
}

int model_check_state(const ModelData *data, char *why, size_t size) {
    int which = data->state.initialised_case;
    if (!data->initialised) return 0;  /* model_initialise sets the state up from the parameters */
    if (which != data->integer[VR_case] || (which != 0 && which != 1 && which != 2)) {
        snprintf(why, size, "case %d (0, 1 or 2) but parameter case = %d", which, data->integer[VR_case]);
        return 1;
    }
    return 0;
}

void model_update_outputs(ModelInstance *m) { (void)m; }
