/*
 * fmi2_layer.c -- FMI 2.0 co-simulation functions of pus6's native FMUs (see fmi2_layer.h and
 * README.md). Model-independent: everything model-specific comes from config.h and the hooks.
 *
 * Rules implemented (FMI 2.0.x, sections 2.1 and 4.2.4):
 *  - the co-simulation state machine: a call in a state where the standard does not allow it
 *    returns fmi2Error with a message and changes nothing;
 *  - fmi2Set*: inputs in every state before a step may be taken; fixed parameters only
 *    before fmi2ExitInitializationMode; outputs never; NaN and inf are rejected;
 *  - fmi2Error from any function puts the instance in the error state, from which
 *    fmi2Reset, fmi2SetFMUstate and fmi2FreeInstance recover;
 *  - no global mutable data: instances are independent.
 *
 * What the FMI 3.0 layer (fmi3_layer.c) shares with this one is in layer_common.h.
 */
#include "fmi2_layer.h"

#define LAYER_PREFIX "fmi2"
#define LAYER_RULES "FMI 2.0 section 4.2.4"
#include "layer_common.h"

/* The FMI 2.0 logger treats the message as a printf format: '%' is escaped. */
static void emit(ModelInstance *m, fmi2Status status, const char *category, const char *text) {
    char escaped[2048];
    size_t i, j = 0;
    if (m->callbacks.logger == NULL) return;
    for (i = 0; text[i] != '\0' && j + 2 < sizeof escaped; i++) {
        if (text[i] == '%') escaped[j++] = '%';
        escaped[j++] = text[i];
    }
    escaped[j] = '\0';
    m->callbacks.logger(m->callbacks.componentEnvironment, m->instance_name, status, category, escaped);
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }

const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
    ModelInstance *m;
    (void)fmuResourceLocation;
    (void)visible;
    if (functions == NULL) return NULL;
    m = (ModelInstance *)calloc(1, sizeof *m);
    if (m == NULL) return NULL;
    m->callbacks = *functions;
    m->logging_on = loggingOn != fmi2False;
    m->instance_name = (char *)malloc(strlen(instanceName ? instanceName : "") + 1);
    if (m->instance_name == NULL) {
        free(m);
        return NULL;
    }
    strcpy(m->instance_name, instanceName ? instanceName : "");
    if (instanceName == NULL || instanceName[0] == '\0') {
        log_message(m, fmi2Error, "logStatusError", "fmi2Instantiate: the instance name must not be empty");
#ifdef PUS6_MODEL_EXCHANGE
    } else if (fmuType != fmi2CoSimulation && fmuType != fmi2ModelExchange) {
        log_message(m, fmi2Error, "logStatusError",
                    "fmi2Instantiate: fmuType = %d is neither fmi2ModelExchange nor fmi2CoSimulation", (int)fmuType);
#else
    } else if (fmuType != fmi2CoSimulation) {
        log_message(m, fmi2Error, "logStatusError",
                    "fmi2Instantiate: %s supports co-simulation only (fmuType = %d, expected fmi2CoSimulation)",
                    MODEL_IDENTIFIER_STRING, (int)fmuType);
#endif
    } else if (fmuGUID == NULL || strcmp(fmuGUID, MODEL_GUID) != 0) {
        log_message(m, fmi2Error, "logStatusError",
                    "fmi2Instantiate: GUID %s does not match this binary's %s (a modelDescription.xml from another "
                    "build?)", fmuGUID ? fmuGUID : "(null)", MODEL_GUID);
    } else {
        apply_start_values(m);
        m->model_exchange = fmuType == fmi2ModelExchange;
        return m;
    }
    free(m->instance_name);
    free(m);
    return NULL;
}

void fmi2FreeInstance(fmi2Component c) { free_instance((ModelInstance *)c); }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[]) {
    ModelInstance *m = (ModelInstance *)c;
    return m == NULL ? fmi2Error : set_debug_logging(m, "fmi2SetDebugLogging", loggingOn != fmi2False, nCategories,
                                                     categories);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    ModelInstance *m = (ModelInstance *)c;
    (void)toleranceDefined;
    (void)tolerance;
    if (m == NULL) return fmi2Error;
    if (!allowed(m, "fmi2SetupExperiment", S(PHASE_INSTANTIATED))) return fmi2Error;
    return set_start_time(m, "fmi2SetupExperiment", startTime, stopTimeDefined != fmi2False, stopTime);
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    ModelInstance *m = (ModelInstance *)c;
    if (m == NULL) return fmi2Error;
    if (!allowed(m, "fmi2EnterInitializationMode", S(PHASE_INSTANTIATED))) return fmi2Error;
    m->phase = PHASE_INITIALIZATION;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    ModelInstance *m = (ModelInstance *)c;
    return m == NULL ? fmi2Error : exit_initialization(m, "fmi2ExitInitializationMode");
}

fmi2Status fmi2Terminate(fmi2Component c) {
    ModelInstance *m = (ModelInstance *)c;
    if (m == NULL) return fmi2Error;
    if (!allowed(m, "fmi2Terminate", S(PHASE_STEP_COMPLETE) | S(PHASE_STEP_FAILED) | ME_STATES)) return fmi2Error;
    m->phase = PHASE_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c) {
    ModelInstance *m = (ModelInstance *)c;
    if (m == NULL) return fmi2Error;
    apply_start_values(m);
    return fmi2OK;
}

/* ------------------------------------------------------------------------------ get / set */

/* NULL-safe check of a value-reference array (and of the value array) against the type; logs and
 * returns 0 on error. */
static int check_references(ModelInstance *m, const char *function, const fmi2ValueReference vr[], size_t nvr,
                            const void *value, VariableType type) {
    size_t i;
    if (nvr > 0 && (vr == NULL || value == NULL)) {
        fail(m, "%s: %s is NULL for nvr = %lu", function, vr == NULL ? "vr" : "value", (unsigned long)nvr);
        return 0;
    }
    for (i = 0; i < nvr; i++) {
        if (vr[i] >= N_VARIABLES) {
            fail(m, "%s: no variable with value reference %u (%s has 0 .. %d)", function, (unsigned)vr[i],
                 MODEL_IDENTIFIER_STRING, N_VARIABLES - 1);
            return 0;
        }
        if (VARIABLES[vr[i]].type != type) {
            fail(m, "%s: variable %s (value reference %u) is %s", function, VARIABLES[vr[i]].name,
                 (unsigned)vr[i], VARIABLES[vr[i]].type == VAR_REAL ? "a Real" : "an Integer");
            return 0;
        }
    }
    return 1;
}

/* May variable vr be set in the current state? (FMI 2.0 section 4.2.4, table of fmi2SetXXX.) */

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
    ModelInstance *m = (ModelInstance *)c;
    size_t i;
    if (m == NULL) return fmi2Error;
    if (!allowed(m, "fmi2GetReal", GET_STATES)) return fmi2Error;
    if (!check_references(m, "fmi2GetReal", vr, nvr, value, VAR_REAL)) return fmi2Error;
    refresh_outputs(m, computed_groups(vr, nvr));
    for (i = 0; i < nvr; i++) value[i] = m->data.real[vr[i]];
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[]) {
    ModelInstance *m = (ModelInstance *)c;
    size_t i;
    if (m == NULL) return fmi2Error;
    if (!allowed(m, "fmi2GetInteger", GET_STATES)) return fmi2Error;
    if (!check_references(m, "fmi2GetInteger", vr, nvr, value, VAR_INTEGER)) return fmi2Error;
    refresh_outputs(m, computed_groups(vr, nvr));
    for (i = 0; i < nvr; i++) value[i] = m->data.integer[vr[i]];
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[]) {
    ModelInstance *m = (ModelInstance *)c;
    size_t i;
    if (m == NULL) return fmi2Error;
    if (!allowed(m, "fmi2SetReal", SET_STATES)) return fmi2Error;
    if (!check_references(m, "fmi2SetReal", vr, nvr, value, VAR_REAL)) return fmi2Error;
    for (i = 0; i < nvr; i++) {  /* check everything first: a rejected call changes nothing */
        if (!settable(m, "fmi2SetReal", vr[i])) return fmi2Error;
        if (!isfinite(value[i]))
            return fail(m, "fmi2SetReal: %s %s = %g rejected (values must be finite)",
                        VARIABLES[vr[i]].causality == CAUSALITY_INPUT ? "input" : "parameter",
                        VARIABLES[vr[i]].name, value[i]);
    }
    for (i = 0; i < nvr; i++) m->data.real[vr[i]] = value[i];
    if (nvr > 0) m->outputs_valid = 0;
    return fmi2OK;
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[]) {
    ModelInstance *m = (ModelInstance *)c;
    size_t i;
    if (m == NULL) return fmi2Error;
    if (!allowed(m, "fmi2SetInteger", SET_STATES)) return fmi2Error;
    if (!check_references(m, "fmi2SetInteger", vr, nvr, value, VAR_INTEGER)) return fmi2Error;
    for (i = 0; i < nvr; i++)
        if (!settable(m, "fmi2SetInteger", vr[i])) return fmi2Error;
    for (i = 0; i < nvr; i++) m->data.integer[vr[i]] = value[i];
    if (nvr > 0) m->outputs_valid = 0;
    return fmi2OK;
}

/* The FMUs have no Boolean or String variables: any reference is an error. */
static fmi2Status no_such_type(ModelInstance *m, const char *function, const fmi2ValueReference vr[], size_t nvr,
                               unsigned mask) {
    if (m == NULL) return fmi2Error;
    if (!allowed(m, function, mask)) return fmi2Error;
    if (nvr == 0) return fmi2OK;
    if (vr == NULL) return fail(m, "%s: vr is NULL for nvr = %lu", function, (unsigned long)nvr);
    if (vr[0] < N_VARIABLES)
        return fail(m, "%s: variable %s (value reference %u) is %s", function, VARIABLES[vr[0]].name,
                    (unsigned)vr[0], VARIABLES[vr[0]].type == VAR_REAL ? "a Real" : "an Integer");
    return fail(m, "%s: no variable with value reference %u", function, (unsigned)vr[0]);
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[]) {
    (void)value;
    return no_such_type((ModelInstance *)c, "fmi2GetBoolean", vr, nvr, GET_STATES);
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[]) {
    (void)value;
    return no_such_type((ModelInstance *)c, "fmi2GetString", vr, nvr, GET_STATES);
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[]) {
    (void)value;
    return no_such_type((ModelInstance *)c, "fmi2SetBoolean", vr, nvr, SET_STATES);
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[]) {
    (void)value;
    return no_such_type((ModelInstance *)c, "fmi2SetString", vr, nvr, SET_STATES);
}


/* ------------------------------------------------------------------------------- FMU state */

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    ModelInstance *m = (ModelInstance *)c;
    return m == NULL ? fmi2Error : state_get(m, "fmi2GetFMUstate", FMUstate);
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate) {
    ModelInstance *m = (ModelInstance *)c;
    return m == NULL ? fmi2Error : state_set(m, "fmi2SetFMUstate", FMUstate);
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    ModelInstance *m = (ModelInstance *)c;
    return m == NULL ? fmi2Error : state_free(m, "fmi2FreeFMUstate", FMUstate);
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size) {
    ModelInstance *m = (ModelInstance *)c;
    return m == NULL ? fmi2Error : state_size(m, "fmi2SerializedFMUstateSize", FMUstate, size);
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[], size_t size) {
    ModelInstance *m = (ModelInstance *)c;
    return m == NULL ? fmi2Error
                     : state_serialize(m, "fmi2SerializeFMUstate", FMUstate, (unsigned char *)serializedState, size);
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *FMUstate) {
    ModelInstance *m = (ModelInstance *)c;
    return m == NULL ? fmi2Error
                     : state_deserialize(m, "fmi2DeSerializeFMUstate", (const unsigned char *)serializedState, size,
                                         FMUstate);
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[], size_t nUnknown,
                                        const fmi2ValueReference vKnown_ref[], size_t nKnown,
                                        const fmi2Real dvKnown[], fmi2Real dvUnknown[]) {
    ModelInstance *m = (ModelInstance *)c;
    if (m == NULL) return fmi2Error;
#ifdef PUS6_MODEL_EXCHANGE
    if (m->model_exchange) {
        if (!allowed(m, "fmi2GetDirectionalDerivative", S(PHASE_INITIALIZATION) | ME_STATES)) return fmi2Error;
        if ((nUnknown > 0 && (vUnknown_ref == NULL || dvUnknown == NULL)) ||
            (nKnown > 0 && (vKnown_ref == NULL || dvKnown == NULL)))
            return fail(m, "fmi2GetDirectionalDerivative: a reference or value array is NULL (nUnknown = %lu, "
                        "nKnown = %lu)", (unsigned long)nUnknown, (unsigned long)nKnown);
        return model_directional_derivative(m, vUnknown_ref, nUnknown, vKnown_ref, nKnown, dvKnown, dvUnknown);
    }
#endif
    (void)vUnknown_ref; (void)nUnknown; (void)vKnown_ref; (void)nKnown; (void)dvKnown; (void)dvUnknown;
    log_message(m, fmi2Error, "logStatusError", "fmi2GetDirectionalDerivative: %s provides no directional "
                "derivatives in co-simulation (providesDirectionalDerivative=\"false\")", MODEL_IDENTIFIER_STRING);
    return fmi2Error;
}

/* ------------------------------------------------------------------------------- stepping */

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[]) {
    ModelInstance *m = (ModelInstance *)c;
    (void)vr; (void)nvr; (void)order; (void)value;
    if (m == NULL) return fmi2Error;
    log_message(m, fmi2Error, "logStatusError",
                "fmi2SetRealInputDerivatives: %s cannot interpolate inputs (canInterpolateInputs=\"false\")",
                MODEL_IDENTIFIER_STRING);
    return fmi2Error;
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[]) {
    ModelInstance *m = (ModelInstance *)c;
    (void)vr; (void)nvr; (void)order; (void)value;
    if (m == NULL) return fmi2Error;
    log_message(m, fmi2Error, "logStatusError",
                "fmi2GetRealOutputDerivatives: %s provides no output derivatives (maxOutputDerivativeOrder=0)",
                MODEL_IDENTIFIER_STRING);
    return fmi2Error;
}


fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    ModelInstance *m = (ModelInstance *)c;
    (void)noSetFMUStatePriorToCurrentPoint;
    return m == NULL ? fmi2Error : checked_step(m, "fmi2DoStep", currentCommunicationPoint, communicationStepSize);
}

fmi2Status fmi2CancelStep(fmi2Component c) {
    ModelInstance *m = (ModelInstance *)c;
    if (m == NULL) return fmi2Error;
    log_message(m, fmi2Error, "logStatusError",
                "fmi2CancelStep: %s never runs a step asynchronously (nothing to cancel)", MODEL_IDENTIFIER_STRING);
    return fmi2Error;
}

#define STATUS_STATES (S(PHASE_STEP_COMPLETE) | S(PHASE_STEP_FAILED) | S(PHASE_TERMINATED))

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    ModelInstance *m = (ModelInstance *)c;
    if (m == NULL) return fmi2Error;
    if (!allowed(m, "fmi2GetStatus", STATUS_STATES)) return fmi2Error;
    (void)s;
    (void)value;
    return fmi2Discard;  /* fmi2DoStepStatus / fmi2PendingStatus: no asynchronous steps */
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    ModelInstance *m = (ModelInstance *)c;
    if (m == NULL) return fmi2Error;
    if (!allowed(m, "fmi2GetRealStatus", STATUS_STATES)) return fmi2Error;
    if (s != fmi2LastSuccessfulTime || value == NULL) return fmi2Discard;
    *value = m->data.time;
    return fmi2OK;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) {
    ModelInstance *m = (ModelInstance *)c;
    (void)s;
    (void)value;
    if (m == NULL) return fmi2Error;
    if (!allowed(m, "fmi2GetIntegerStatus", STATUS_STATES)) return fmi2Error;
    return fmi2Discard;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    ModelInstance *m = (ModelInstance *)c;
    if (m == NULL) return fmi2Error;
    if (!allowed(m, "fmi2GetBooleanStatus", STATUS_STATES)) return fmi2Error;
    if (s != fmi2Terminated || value == NULL) return fmi2Discard;
    *value = fmi2False;  /* the FMUs never ask to end the simulation */
    return fmi2OK;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
    ModelInstance *m = (ModelInstance *)c;
    (void)s;
    (void)value;
    if (m == NULL) return fmi2Error;
    if (!allowed(m, "fmi2GetStringStatus", STATUS_STATES)) return fmi2Error;
    return fmi2Discard;
}

#ifdef PUS6_MODEL_EXCHANGE
/* ------------------------------------------------------------------------- Model Exchange */
/* FMI 2.0 section 3.2: the host's solver integrates the continuous states; the model gives their
 * derivatives and event indicators, and stops the run where a state leaves the valid region. */

fmi2Status fmi2EnterEventMode(fmi2Component c) {
    ModelInstance *m = (ModelInstance *)c;
    if (m == NULL) return fmi2Error;
    if (!allowed(m, "fmi2EnterEventMode", ME_STATES)) return fmi2Error;
    m->phase = PHASE_EVENT_MODE;
    return fmi2OK;
}

fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *eventInfo) {
    ModelInstance *m = (ModelInstance *)c;
    fmi2Status status;
    if (m == NULL) return fmi2Error;
    if (!allowed(m, "fmi2NewDiscreteStates", S(PHASE_EVENT_MODE))) return fmi2Error;
    if (eventInfo == NULL) return fail(m, "fmi2NewDiscreteStates: eventInfo is NULL");
    status = model_check_continuous_state(m);  /* no discrete states: an event is a boundary of the valid region */
    eventInfo->newDiscreteStatesNeeded = fmi2False;
    eventInfo->terminateSimulation = status > fmi2Warning ? fmi2True : fmi2False;
    eventInfo->nominalsOfContinuousStatesChanged = fmi2False;
    eventInfo->valuesOfContinuousStatesChanged = fmi2False;
    eventInfo->nextEventTimeDefined = fmi2False;
    eventInfo->nextEventTime = 0.0;
    return settle(m, status);
}

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) {
    ModelInstance *m = (ModelInstance *)c;
    if (m == NULL) return fmi2Error;
    if (!allowed(m, "fmi2EnterContinuousTimeMode", S(PHASE_EVENT_MODE))) return fmi2Error;
    m->phase = PHASE_CONTINUOUS_TIME;
    return fmi2OK;
}

fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi2Boolean *enterEventMode, fmi2Boolean *terminateSimulation) {
    ModelInstance *m = (ModelInstance *)c;
    fmi2Status status;
    (void)noSetFMUStatePriorToCurrentPoint;
    if (m == NULL) return fmi2Error;
    if (!allowed(m, "fmi2CompletedIntegratorStep", S(PHASE_CONTINUOUS_TIME))) return fmi2Error;
    if (enterEventMode == NULL || terminateSimulation == NULL)
        return fail(m, "fmi2CompletedIntegratorStep: enterEventMode or terminateSimulation is NULL");
    status = model_check_continuous_state(m);  /* a host without event indicators stops after the step */
    *enterEventMode = fmi2False;
    *terminateSimulation = status > fmi2Warning ? fmi2True : fmi2False;
    return settle(m, status);
}

fmi2Status fmi2SetTime(fmi2Component c, fmi2Real time) {
    ModelInstance *m = (ModelInstance *)c;
    return m == NULL ? fmi2Error : me_set_time(m, "fmi2SetTime", time);
}

fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx) {
    ModelInstance *m = (ModelInstance *)c;
    return m == NULL ? fmi2Error : me_set_states(m, "fmi2SetContinuousStates", x, nx);
}

fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx) {
    ModelInstance *m = (ModelInstance *)c;
    return m == NULL ? fmi2Error : me_get_states(m, "fmi2GetContinuousStates", x, nx);
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x_nominal[], size_t nx) {
    ModelInstance *m = (ModelInstance *)c;
    return m == NULL ? fmi2Error : me_nominals(m, "fmi2GetNominalsOfContinuousStates", x_nominal, nx);
}

fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real derivatives[], size_t nx) {
    ModelInstance *m = (ModelInstance *)c;
    return m == NULL ? fmi2Error : me_derivatives(m, "fmi2GetDerivatives", derivatives, nx);
}

fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real eventIndicators[], size_t ni) {
    ModelInstance *m = (ModelInstance *)c;
    return m == NULL ? fmi2Error : me_event_indicators(m, "fmi2GetEventIndicators", eventIndicators, ni);
}
#endif
