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
 */
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2_layer.h"

static const VariableInfo VARIABLES[N_VARIABLES] = MODEL_VARIABLE_TABLE;

/* Tag of an FMU state and of a serialised one: states from another FMU are rejected. */
static const char STATE_MAGIC[8] = {'p', 'u', 's', '6', 'f', 'm', 'u', '1'};

typedef struct {
    char magic[8];
    ModelData data;
} StoredState;

#define SERIAL_HEADER_SIZE (sizeof(STATE_MAGIC) + sizeof(MODEL_GUID))
#define SERIAL_SIZE (SERIAL_HEADER_SIZE + sizeof(ModelData))

static const char *const PHASE_NAMES[] = {"instantiated", "initialisation mode", "step complete",
                                          "step failed", "terminated", "error"};

const VariableInfo *variable_info(fmi2ValueReference vr) { return &VARIABLES[vr]; }

/* ---------------------------------------------------------------------------------- logging */

static const char *status_category(fmi2Status status) {
    switch (status) {
    case fmi2Warning: return "logStatusWarning";
    case fmi2Discard: return "logStatusDiscard";
    case fmi2Error: return "logStatusError";
    case fmi2Fatal: return "logStatusFatal";
    default: return "logAll";
    }
}

static void vlog(ModelInstance *m, fmi2Status status, const char *category, const char *fmt, va_list args) {
    char text[1024], escaped[2048];
    size_t i, j = 0;
    if (m->callbacks.logger == NULL || (status == fmi2OK && !m->logging_on)) return;
    vsnprintf(text, sizeof text, fmt, args);
    /* The host's logger treats the message as a printf format: escape '%'. */
    for (i = 0; text[i] != '\0' && j + 2 < sizeof escaped; i++) {
        if (text[i] == '%') escaped[j++] = '%';
        escaped[j++] = text[i];
    }
    escaped[j] = '\0';
    m->callbacks.logger(m->callbacks.componentEnvironment, m->instance_name, status,
                        category ? category : status_category(status), escaped);
}

void log_message(ModelInstance *m, fmi2Status status, const char *category, const char *fmt, ...) {
    va_list args;
    va_start(args, fmt);
    vlog(m, status, category, fmt, args);
    va_end(args);
}

/* Log an error and put the instance in the error state; returns fmi2Error. */
static fmi2Status fail(ModelInstance *m, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 2, 3)))
#endif
    ;
static fmi2Status fail(ModelInstance *m, const char *fmt, ...) {
    va_list args;
    va_start(args, fmt);
    vlog(m, fmi2Error, "logStatusError", fmt, args);
    va_end(args);
    m->phase = PHASE_ERROR;
    return fmi2Error;
}

/* fmi2Error for a call the current state does not allow (the state is left as it is). */
static int allowed(ModelInstance *m, const char *function, unsigned mask) {
    if (mask & (1u << m->phase)) return 1;
    log_message(m, fmi2Error, "logStatusError", "%s is not allowed in state '%s' (FMI 2.0 section 4.2.4)",
                function, PHASE_NAMES[m->phase]);
    return 0;
}

#define S(p) (1u << (p))
#define ANY_STATE (S(PHASE_INSTANTIATED) | S(PHASE_INITIALIZATION) | S(PHASE_STEP_COMPLETE) | \
                   S(PHASE_STEP_FAILED) | S(PHASE_TERMINATED) | S(PHASE_ERROR))
#define GET_STATES (S(PHASE_INITIALIZATION) | S(PHASE_STEP_COMPLETE) | S(PHASE_STEP_FAILED) | \
                    S(PHASE_TERMINATED) | S(PHASE_ERROR))
#define SET_STATES (S(PHASE_INSTANTIATED) | S(PHASE_INITIALIZATION) | S(PHASE_STEP_COMPLETE))

/* ------------------------------------------------------------------------- instance set-up */

static void apply_start_values(ModelInstance *m) {
    fmi2ValueReference vr;
    memset(&m->data, 0, sizeof m->data);
    for (vr = 0; vr < N_VARIABLES; vr++) {
        if (!VARIABLES[vr].has_start) continue;
        if (VARIABLES[vr].type == VAR_REAL) m->data.real[vr] = VARIABLES[vr].start;
        else m->data.integer[vr] = (int)VARIABLES[vr].start;
    }
    m->outputs_valid = 0;
    m->phase = PHASE_INSTANTIATED;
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
    } else if (fmuType != fmi2CoSimulation) {
        log_message(m, fmi2Error, "logStatusError",
                    "fmi2Instantiate: %s supports co-simulation only (fmuType = %d, expected fmi2CoSimulation)",
                    MODEL_IDENTIFIER_STRING, (int)fmuType);
    } else if (fmuGUID == NULL || strcmp(fmuGUID, MODEL_GUID) != 0) {
        log_message(m, fmi2Error, "logStatusError",
                    "fmi2Instantiate: GUID %s does not match this binary's %s (a modelDescription.xml from another "
                    "build?)", fmuGUID ? fmuGUID : "(null)", MODEL_GUID);
    } else {
        apply_start_values(m);
        return m;
    }
    free(m->instance_name);
    free(m);
    return NULL;
}

void fmi2FreeInstance(fmi2Component c) {
    ModelInstance *m = (ModelInstance *)c;
    if (m == NULL) return;
    free(m->instance_name);
    free(m);
}

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[]) {
    static const char *const known[] = {"logStatusWarning", "logStatusDiscard", "logStatusError",
                                        "logStatusFatal", "logAll"};
    ModelInstance *m = (ModelInstance *)c;
    size_t i, k;
    if (m == NULL) return fmi2Error;
    for (i = 0; i < nCategories; i++) {
        int found = 0;
        for (k = 0; k < sizeof known / sizeof known[0]; k++)
            if (categories[i] != NULL && strcmp(categories[i], known[k]) == 0) found = 1;
        if (!found) {
            log_message(m, fmi2Error, "logStatusError", "fmi2SetDebugLogging: unknown log category '%s'",
                        categories[i] ? categories[i] : "(null)");
            return fmi2Error;
        }
    }
    m->logging_on = loggingOn != fmi2False;
    return fmi2OK;
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    ModelInstance *m = (ModelInstance *)c;
    (void)toleranceDefined;
    (void)tolerance;
    if (m == NULL) return fmi2Error;
    if (!allowed(m, "fmi2SetupExperiment", S(PHASE_INSTANTIATED))) return fmi2Error;
    if (!isfinite(startTime)) return fail(m, "fmi2SetupExperiment: startTime is %g", startTime);
    if (stopTimeDefined && !(stopTime >= startTime))
        return fail(m, "fmi2SetupExperiment: stopTime %.17g is before startTime %.17g", stopTime, startTime);
    m->data.time = startTime;
    return fmi2OK;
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
    fmi2Status status;
    if (m == NULL) return fmi2Error;
    if (!allowed(m, "fmi2ExitInitializationMode", S(PHASE_INITIALIZATION))) return fmi2Error;
    status = model_initialise(m);
    m->outputs_valid = 0;
    if (status > fmi2Warning) {
        m->data.initialised = 0;
        m->phase = PHASE_ERROR;
        log_message(m, fmi2Error, "logStatusError", "%s: initialisation failed (see the message above)",
                    MODEL_IDENTIFIER_STRING);
        return fmi2Error;
    }
    m->data.initialised = 1;
    m->phase = PHASE_STEP_COMPLETE;
    return status;
}

fmi2Status fmi2Terminate(fmi2Component c) {
    ModelInstance *m = (ModelInstance *)c;
    if (m == NULL) return fmi2Error;
    if (!allowed(m, "fmi2Terminate", S(PHASE_STEP_COMPLETE) | S(PHASE_STEP_FAILED))) return fmi2Error;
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

/* NULL-safe check of a value-reference array against the type; logs and returns 0 on error. */
static int check_references(ModelInstance *m, const char *function, const fmi2ValueReference vr[], size_t nvr,
                            VariableType type) {
    size_t i;
    if (nvr > 0 && vr == NULL) {
        fail(m, "%s: vr is NULL for nvr = %lu", function, (unsigned long)nvr);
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
static int settable(ModelInstance *m, const char *function, fmi2ValueReference vr) {
    const VariableInfo *v = &VARIABLES[vr];
    int ok;
    if (v->causality == CAUSALITY_INPUT) ok = 1;
    else if (v->causality == CAUSALITY_PARAMETER && v->variability == VARIABILITY_TUNABLE) ok = 1;
    else if (v->causality == CAUSALITY_PARAMETER && v->variability == VARIABILITY_FIXED)
        ok = m->phase == PHASE_INSTANTIATED || m->phase == PHASE_INITIALIZATION;
    else ok = 0;
    if (ok) return 1;
    if (v->causality == CAUSALITY_PARAMETER)
        fail(m, "%s: parameter %s is fixed; it can only be set before fmi2ExitInitializationMode", function,
             v->name);
    else
        fail(m, "%s: variable %s cannot be set (it is an %s)", function, v->name,
             v->causality == CAUSALITY_OUTPUT ? "output" : "internal variable");
    return 0;
}

/* The groups of outputs computed when read that a get of these value references needs. A model
 * whose header defines MODEL_OUTPUT_GROUP(vr) (a bit per group, 0 for a stored variable) has
 * each group computed only when one of its outputs is read (model_update_output_groups); one
 * that defines MODEL_COMPUTED_OUTPUT(vr) has all of them computed when any is read
 * (model_update_outputs); otherwise any read refreshes. */
static unsigned computed_groups(const fmi2ValueReference vr[], size_t nvr) {
    unsigned groups = 0;
    size_t i;
#if defined(MODEL_OUTPUT_GROUP)
    for (i = 0; i < nvr; i++) groups |= MODEL_OUTPUT_GROUP(vr[i]);
#elif defined(MODEL_COMPUTED_OUTPUT)
    for (i = 0; i < nvr; i++)
        if (MODEL_COMPUTED_OUTPUT(vr[i])) groups = 1u;
#else
    (void)vr;
    (void)i;
    groups = nvr > 0 ? 1u : 0u;
#endif
    return groups;
}

static void refresh_outputs(ModelInstance *m, unsigned groups) {
    unsigned missing = groups & ~m->outputs_valid;
    if (m->data.initialised && missing) {
#if defined(MODEL_OUTPUT_GROUP)
        model_update_output_groups(m, missing);
#else
        model_update_outputs(m);
#endif
        m->outputs_valid |= missing;
    }
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
    ModelInstance *m = (ModelInstance *)c;
    size_t i;
    if (m == NULL) return fmi2Error;
    if (!allowed(m, "fmi2GetReal", GET_STATES)) return fmi2Error;
    if (!check_references(m, "fmi2GetReal", vr, nvr, VAR_REAL)) return fmi2Error;
    refresh_outputs(m, computed_groups(vr, nvr));
    for (i = 0; i < nvr; i++) value[i] = m->data.real[vr[i]];
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[]) {
    ModelInstance *m = (ModelInstance *)c;
    size_t i;
    if (m == NULL) return fmi2Error;
    if (!allowed(m, "fmi2GetInteger", GET_STATES)) return fmi2Error;
    if (!check_references(m, "fmi2GetInteger", vr, nvr, VAR_INTEGER)) return fmi2Error;
    refresh_outputs(m, computed_groups(vr, nvr));
    for (i = 0; i < nvr; i++) value[i] = m->data.integer[vr[i]];
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[]) {
    ModelInstance *m = (ModelInstance *)c;
    size_t i;
    if (m == NULL) return fmi2Error;
    if (!allowed(m, "fmi2SetReal", SET_STATES)) return fmi2Error;
    if (!check_references(m, "fmi2SetReal", vr, nvr, VAR_REAL)) return fmi2Error;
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
    if (!check_references(m, "fmi2SetInteger", vr, nvr, VAR_INTEGER)) return fmi2Error;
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

static StoredState *as_state(ModelInstance *m, const char *function, fmi2FMUstate s) {
    StoredState *stored = (StoredState *)s;
    if (stored == NULL || memcmp(stored->magic, STATE_MAGIC, sizeof STATE_MAGIC) != 0) {
        fail(m, "%s: not an FMU state of %s", function, MODEL_IDENTIFIER_STRING);
        return NULL;
    }
    return stored;
}

/* After restoring data: the state it describes (stepComplete if initialised, else instantiated). */
static void restored(ModelInstance *m) {
    m->phase = m->data.initialised ? PHASE_STEP_COMPLETE : PHASE_INSTANTIATED;
    m->outputs_valid = 0;
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    ModelInstance *m = (ModelInstance *)c;
    StoredState *stored;
    if (m == NULL) return fmi2Error;
    if (FMUstate == NULL) return fail(m, "fmi2GetFMUstate: FMUstate is NULL");
    if (*FMUstate == NULL) {
        stored = (StoredState *)calloc(1, sizeof *stored);
        if (stored == NULL) return fail(m, "fmi2GetFMUstate: out of memory");
        memcpy(stored->magic, STATE_MAGIC, sizeof STATE_MAGIC);
        *FMUstate = stored;
    } else if ((stored = as_state(m, "fmi2GetFMUstate", *FMUstate)) == NULL) {
        return fmi2Error;
    }
    memcpy(&stored->data, &m->data, sizeof m->data);
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate) {
    ModelInstance *m = (ModelInstance *)c;
    StoredState *stored;
    if (m == NULL) return fmi2Error;
    if ((stored = as_state(m, "fmi2SetFMUstate", FMUstate)) == NULL) return fmi2Error;
    memcpy(&m->data, &stored->data, sizeof m->data);
    restored(m);
    return fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    ModelInstance *m = (ModelInstance *)c;
    if (m == NULL) return fmi2Error;
    if (FMUstate == NULL || *FMUstate == NULL) return fmi2OK;
    if (as_state(m, "fmi2FreeFMUstate", *FMUstate) == NULL) return fmi2Error;
    free(*FMUstate);
    *FMUstate = NULL;
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size) {
    ModelInstance *m = (ModelInstance *)c;
    if (m == NULL) return fmi2Error;
    if (as_state(m, "fmi2SerializedFMUstateSize", FMUstate) == NULL) return fmi2Error;
    if (size == NULL) return fail(m, "fmi2SerializedFMUstateSize: size is NULL");
    *size = SERIAL_SIZE;
    return fmi2OK;
}

/* Layout: STATE_MAGIC, MODEL_GUID with its terminating NUL, the ModelData bytes. */
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[], size_t size) {
    ModelInstance *m = (ModelInstance *)c;
    StoredState *stored;
    if (m == NULL) return fmi2Error;
    if ((stored = as_state(m, "fmi2SerializeFMUstate", FMUstate)) == NULL) return fmi2Error;
    if (serializedState == NULL || size < SERIAL_SIZE)
        return fail(m, "fmi2SerializeFMUstate: buffer of %lu bytes, %lu needed", (unsigned long)size,
                    (unsigned long)SERIAL_SIZE);
    memcpy(serializedState, STATE_MAGIC, sizeof STATE_MAGIC);
    memcpy(serializedState + sizeof STATE_MAGIC, MODEL_GUID, sizeof(MODEL_GUID));
    memcpy(serializedState + SERIAL_HEADER_SIZE, &stored->data, sizeof stored->data);
    return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *FMUstate) {
    ModelInstance *m = (ModelInstance *)c;
    StoredState *stored;
    if (m == NULL) return fmi2Error;
    if (FMUstate == NULL) return fail(m, "fmi2DeSerializeFMUstate: FMUstate is NULL");
    if (serializedState == NULL || size != SERIAL_SIZE ||
        memcmp(serializedState, STATE_MAGIC, sizeof STATE_MAGIC) != 0 ||
        memcmp(serializedState + sizeof STATE_MAGIC, MODEL_GUID, sizeof(MODEL_GUID)) != 0)
        return fail(m, "fmi2DeSerializeFMUstate: the %lu bytes are not a serialised state of this %s build "
                    "(GUID %s, %lu bytes)", (unsigned long)size, MODEL_IDENTIFIER_STRING, MODEL_GUID,
                    (unsigned long)SERIAL_SIZE);
    if (*FMUstate == NULL) {
        stored = (StoredState *)calloc(1, sizeof *stored);
        if (stored == NULL) return fail(m, "fmi2DeSerializeFMUstate: out of memory");
        memcpy(stored->magic, STATE_MAGIC, sizeof STATE_MAGIC);
        *FMUstate = stored;
    } else if ((stored = as_state(m, "fmi2DeSerializeFMUstate", *FMUstate)) == NULL) {
        return fmi2Error;
    }
    memcpy(&stored->data, serializedState + SERIAL_HEADER_SIZE, sizeof stored->data);
    return fmi2OK;
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[], size_t nUnknown,
                                        const fmi2ValueReference vKnown_ref[], size_t nKnown,
                                        const fmi2Real dvKnown[], fmi2Real dvUnknown[]) {
    ModelInstance *m = (ModelInstance *)c;
    (void)vUnknown_ref; (void)nUnknown; (void)vKnown_ref; (void)nKnown; (void)dvKnown; (void)dvUnknown;
    if (m == NULL) return fmi2Error;
    log_message(m, fmi2Error, "logStatusError", "fmi2GetDirectionalDerivative: %s provides no directional "
                "derivatives (providesDirectionalDerivative=\"false\")", MODEL_IDENTIFIER_STRING);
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
    ModelData before;
    fmi2Status status;
    double t = currentCommunicationPoint, h = communicationStepSize;
    (void)noSetFMUStatePriorToCurrentPoint;
    if (m == NULL) return fmi2Error;
    if (!allowed(m, "fmi2DoStep", S(PHASE_STEP_COMPLETE))) return fmi2Error;
    if (!isfinite(t) || !isfinite(h) || !(h > 0))
        return fail(m, "fmi2DoStep: currentCommunicationPoint = %g, communicationStepSize = %g (must be finite, "
                    "the step > 0)", t, h);
    if (fabs(t - m->data.time) > 1e-9 * fmax(1.0, fabs(t)))
        return fail(m, "fmi2DoStep: currentCommunicationPoint = %.17g s but the instance is at t = %.17g s", t,
                    m->data.time);
    memcpy(&before, &m->data, sizeof before);
    status = model_do_step(m, t, h);
    m->outputs_valid = 0;
    if (status == fmi2OK || status == fmi2Warning) {
        m->data.time = t + h;
        return status;
    }
    memcpy(&m->data, &before, sizeof before);  /* the state is unchanged after a failed step */
    if (status == fmi2Discard) {
        m->phase = PHASE_STEP_FAILED;
        return fmi2Discard;
    }
    m->phase = PHASE_ERROR;
    return fmi2Error;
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
