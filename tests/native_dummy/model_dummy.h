/* model_dummy.h -- state of the layer's test model (tests/native_dummy/dummy_slave.py). */
#ifndef MODEL_DUMMY_H
#define MODEL_DUMMY_H

typedef struct {
    long steps;         /* successful steps since initialisation */
} ModelState;

#endif
