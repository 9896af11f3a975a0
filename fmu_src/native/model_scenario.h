/* model_scenario.h -- state of the native scenario FMU (model_scenario.c). */
#ifndef MODEL_SCENARIO_H
#define MODEL_SCENARIO_H

typedef struct {
    int initialised_case;  /* the case the outputs are computed for (1, 2 or 0) */
} ModelState;

#endif
