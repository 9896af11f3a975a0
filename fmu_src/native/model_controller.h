/* model_controller.h -- state of the native controller FMU (model_controller.c). */
#ifndef MODEL_CONTROLLER_H
#define MODEL_CONTROLLER_H

/* Longest computation delay (samples) of feedback 1 (fmu_src/controller.py MAX_DELAY_SAMPLES). */
#define MAX_DELAY_SAMPLES 100

/* pus6.safety.kernels.STATUS_SIZE: the safety supervisor's status (checked by the tests). */
#define SUPERVISOR_STATUS_SIZE 24
/* pus6.safety.kernels.ST_FORCE: where the status keeps the forces of the last step. */
#define SUPERVISOR_FORCE 18

typedef struct {
    double estimate[6]; /* dq_hat (m/s2, rad/s2), the internal state of the digital ADE-NFTSM and of an
                           adaptive continuous law (zeros otherwise): the digital law's after the last
                           sample, an adaptive law's for the next one */
    double k3[6], k2[6];/* digital ADE-NFTSM: gains from the pole placement at initialisation */
    double limit[6];    /* force limits (N); inf = none */
    int exact;          /* 1: exact Euler-rate map, 0: the paper's */
    int kind;           /* controller_kind: a law ID of controller_config.h (pus6.control.registry) */
    int supervised;     /* parameter supervisor: 1 on */
    double supervisor[SUPERVISOR_STATUS_SIZE]; /* its status after the last step (pus6.safety.kernels) */
    /* feedback 1 (encoders, pus6.hardware.PoseEstimator): the delay line of the last
     * delay_samples + 1 readings (m) from index `head`, `count` of them; the pose (m, rad) and
     * rate (m/s, rad/s) of the reading that left the line last; the rate filter's gain. */
    int encoders, started, head, count, delay;
    double readings[MAX_DELAY_SAMPLES + 1][6];
    double pose[6], rate[6], gain;
} ModelState;

#endif
