/* model_null.c -- hooks that do nothing (see model_null.h). */
#include "fmi2_layer.h"

fmi2Status model_initialise(ModelInstance *m) {
    (void)m;
    return fmi2OK;
}

fmi2Status model_do_step(ModelInstance *m, double t, double h) {
    (void)m;
    (void)t;
    (void)h;
    return fmi2OK;
}

int model_check_state(const ModelData *data, char *why, size_t size) {
    (void)data;
    (void)why;
    (void)size;
    return 0;
}

void model_update_outputs(ModelInstance *m) { (void)m; }
