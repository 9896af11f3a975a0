/*
 * fmi3_layer.h -- the hand-written FMI 3.0 layer of pus6's native FMUs (fmi3_layer.c), beside the
 * FMI 2.0 one (fmi2_layer.c). Both call the same model hooks (fmi2_layer.h, the contract of a model,
 * with FMI 2.0's C types in both builds) and share layer_common.h; see README.md.
 *
 * config.h of an FMI 3.0 build (fmu_src/native/build.py, fmi=3) defines besides what fmi2_layer.h
 * lists:
 *   PUS6_FMI_VERSION 3
 *   MODEL_FMI3_SIZES { n0, n1, ... }   one entry per internal value reference: the number of
 *       elements of the FMI 3.0 variable that starts there (1 for a scalar, 6 for x, 18 for
 *       rail_points), 0 for the other elements of an array. An FMI 3.0 value reference is the
 *       internal value reference of a variable's first element, so VR_x and N_x are as in FMI 2.0,
 *       and a get or set of an array moves its N_x values in row-major order.
 *   VR_time: the independent variable time (s), which FMI 3.0 declares (read: the instance's time).
 *   VR_event_indicators, N_event_indicators (Model Exchange): the local Float64 array of the event
 *       indicators that <ModelStructure><EventIndicator> names (read: model_event_indicators).
 */
#ifndef PUS6_FMI3_LAYER_H
#define PUS6_FMI3_LAYER_H

#include "fmi2_layer.h"

#if !defined(PUS6_FMI_VERSION) || PUS6_FMI_VERSION != 3
#error "fmi3_layer.h needs the config.h of an FMI 3.0 build (PUS6_FMI_VERSION 3)"
#endif

#endif /* PUS6_FMI3_LAYER_H */
