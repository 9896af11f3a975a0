/* model_plant.h -- state of the native plant FMU (model_plant.c). */
#ifndef MODEL_PLANT_H
#define MODEL_PLANT_H

typedef struct {
    int exact;          /* 1: exact Euler-rate map (euler_rates = 0), 0: the paper's (1) */
} ModelState;

#endif
