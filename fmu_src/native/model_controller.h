/* model_controller.h -- state of the native controller FMU (model_controller.c). */
#ifndef MODEL_CONTROLLER_H
#define MODEL_CONTROLLER_H

typedef struct {
    double estimate[6]; /* dq_hat after the last sample (m/s2, rad/s2): the internal state */
    double k3[6], k2[6];/* gains from the pole placement at initialisation */
    double limit[6];    /* force limits (N); inf = none */
    int exact;          /* 1: exact Euler-rate map, 0: the paper's */
} ModelState;

#endif
