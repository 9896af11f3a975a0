/* model_null.h -- a model without behaviour, to put any FMU's model description through the native
 * build (config.h, compilation, packaging) in tests before its real model exists. */
#ifndef MODEL_NULL_H
#define MODEL_NULL_H

typedef struct {
    int unused;
} ModelState;

#endif
