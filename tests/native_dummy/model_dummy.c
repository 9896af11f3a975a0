/* model_dummy.c -- test model of pus6's native FMI layer: x' = sign * gain * u, y = x + u. */
#include <math.h>
#include <stdio.h>

#include "fmi2_layer.h"

fmi2Status model_initialise(ModelInstance *m) {
    int i, sign = m->data.integer[VR_sign];
    if (sign != 1 && sign != -1) {
        log_message(m, fmi2Error, "logStatusError", "parameter sign must be 1 or -1, got %d", sign);
        return fmi2Error;
    }
    for (i = 0; i < N_x; i++) m->data.real[VR_x + i] = m->data.real[VR_x0 + i];
    m->data.state.steps = 0;
    return fmi2OK;
}

fmi2Status model_do_step(ModelInstance *m, double t, double h) {
    double *r = m->data.real;
    int i;
    for (i = 0; i < N_x; i++) {
        /* Written before the check on purpose: the layer must undo a discarded step. */
        r[VR_x + i] += m->data.integer[VR_sign] * r[VR_gain] * r[VR_u + i] * h;
        if (fabs(r[VR_x + i]) > r[VR_limit]) {
            log_message(m, fmi2Discard, "logStatusDiscard", "step at t = %g s: x[%d] = %g would leave |x| <= %g",
                        t, i + 1, r[VR_x + i], r[VR_limit]);
            return fmi2Discard;
        }
    }
    m->data.state.steps++;
    log_message(m, fmi2OK, "logAll", "step %ld done (100%% of it)", m->data.state.steps);
    return fmi2OK;
}

int model_check_state(const ModelData *data, char *why, size_t size) {
    int sign = data->integer[VR_sign];
    if (!data->initialised) return 0;
    if ((sign != 1 && sign != -1) || data->state.steps < 0) {
        snprintf(why, size, "parameter sign = %d (1 or -1), steps = %ld (>= 0)", sign, data->state.steps);
        return 1;
    }
    return 0;
}

void model_update_outputs(ModelInstance *m) {
    int i;
    for (i = 0; i < N_y; i++) m->data.real[VR_y + i] = m->data.real[VR_x + i] + m->data.real[VR_u + i];
}
