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

/* An FMU state, in memory (fmi2GetFMUstate) and serialised (fmi2SerializeFMUstate), is a StateHeader
 * (fmi2_layer.h) followed by the ModelData bytes; it is used only if its header is this FMU's
 * (bad_header) and its fields pass bad_data. In memory, the instance keeps the list of the states it
 * handed out (own_state): a pointer not in it is refused without being read. */
static const char STATE_MAGIC[8] = {'p', 'u', 's', '6', 'S', 'T', 'A', 'T'};

typedef struct {
    StateHeader header;
    ModelData data;
} StoredState;

#define STATE_SIZE (sizeof(StateHeader) + sizeof(ModelData))

/* A state in memory is laid out as a serialised one; the identifier and the GUID fit their fields
 * with a NUL to spare (else this does not compile). */
typedef char layout_as_serialised[offsetof(StoredState, data) == sizeof(StateHeader) ? 1 : -1];
typedef char identifier_fits[sizeof(MODEL_IDENTIFIER_STRING) < sizeof(((StateHeader *)0)->identifier) ? 1 : -1];
typedef char guid_fits[sizeof(MODEL_GUID) < sizeof(((StateHeader *)0)->guid) ? 1 : -1];

static const char *const PHASE_NAMES[] = {"instantiated", "initialisation mode", "step complete",
                                          "step failed", "terminated", "error", "event mode",
                                          "continuous-time mode"};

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

/* Log an error and put the instance in the error state. */
static void vfail(ModelInstance *m, const char *fmt, va_list args) {
    vlog(m, fmi2Error, "logStatusError", fmt, args);
    m->phase = PHASE_ERROR;
}

#if defined(__GNUC__)
#define PRINTF_LIKE __attribute__((format(printf, 2, 3)))
#else
#define PRINTF_LIKE
#endif

/* vfail; returns fmi2Error. */
static fmi2Status fail(ModelInstance *m, const char *fmt, ...) PRINTF_LIKE;
static fmi2Status fail(ModelInstance *m, const char *fmt, ...) {
    va_list args;
    va_start(args, fmt);
    vfail(m, fmt, args);
    va_end(args);
    return fmi2Error;
}

/* vfail; returns 1: for the checks of an FMU state a host hands back. */
static int refuse(ModelInstance *m, const char *fmt, ...) PRINTF_LIKE;
static int refuse(ModelInstance *m, const char *fmt, ...) {
    va_list args;
    va_start(args, fmt);
    vfail(m, fmt, args);
    va_end(args);
    return 1;
}

/* fmi2Error for a call the current state does not allow (the state is left as it is). */
static int allowed(ModelInstance *m, const char *function, unsigned mask) {
    if (mask & (1u << m->phase)) return 1;
    log_message(m, fmi2Error, "logStatusError", "%s is not allowed in state '%s' (FMI 2.0 section 4.2.4)",
                function, PHASE_NAMES[m->phase]);
    return 0;
}

#define S(p) (1u << (p))
/* The two states of Model Exchange after initialisation (never entered by a co-simulation instance). */
#define ME_STATES (S(PHASE_EVENT_MODE) | S(PHASE_CONTINUOUS_TIME))
#define ANY_STATE (S(PHASE_INSTANTIATED) | S(PHASE_INITIALIZATION) | S(PHASE_STEP_COMPLETE) | \
                   S(PHASE_STEP_FAILED) | S(PHASE_TERMINATED) | S(PHASE_ERROR) | ME_STATES)
#define GET_STATES (S(PHASE_INITIALIZATION) | S(PHASE_STEP_COMPLETE) | S(PHASE_STEP_FAILED) | \
                    S(PHASE_TERMINATED) | S(PHASE_ERROR) | ME_STATES)
#define SET_STATES (S(PHASE_INSTANTIATED) | S(PHASE_INITIALIZATION) | S(PHASE_STEP_COMPLETE) | ME_STATES)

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

void fmi2FreeInstance(fmi2Component c) {
    ModelInstance *m = (ModelInstance *)c;
    size_t i;
    if (m == NULL) return;
    for (i = 0; i < m->n_states; i++) free(m->states[i]);  /* the FMU states it handed out go with it */
    free(m->states);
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
    if (nCategories > 0 && categories == NULL) {
        log_message(m, fmi2Error, "logStatusError", "fmi2SetDebugLogging: categories is NULL for nCategories = %lu",
                    (unsigned long)nCategories);
        return fmi2Error;
    }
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
    /* The model sets its state up from zeros, whatever an FMU state restored before left there:
     * so an initialised state holds only what the model wrote (model_check_state relies on it). */
    memset(&m->data.state, 0, sizeof m->data.state);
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
    m->phase = m->model_exchange ? PHASE_EVENT_MODE : PHASE_STEP_COMPLETE;
    return status;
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

/* `field` (n bytes from a state's header, maybe not NUL-terminated) as printable text for a message. */
static const char *header_text(char *text, size_t size, const char *field, size_t n) {
    size_t i;
    for (i = 0; i < n && i + 1 < size && field[i] != '\0'; i++)
        text[i] = field[i] >= ' ' && field[i] <= '~' ? field[i] : '?';
    text[i] = '\0';
    return text;
}

static void write_header(StateHeader *header) {
    memset(header, 0, sizeof *header);
    memcpy(header->magic, STATE_MAGIC, sizeof STATE_MAGIC);
    header->version = PUS6_STATE_VERSION;
    header->header_size = (uint32_t)sizeof(StateHeader);
    header->size = (uint64_t)STATE_SIZE;
    memcpy(header->identifier, MODEL_IDENTIFIER_STRING, sizeof MODEL_IDENTIFIER_STRING);
    memcpy(header->guid, MODEL_GUID, sizeof MODEL_GUID);
}

/* 1 (with a message, the instance in the error state) unless `header` is one this FMU writes: its
 * tag, format version, model, build and size, checked in this order. */
static int bad_header(ModelInstance *m, const char *function, const StateHeader *header) {
    char identifier[sizeof header->identifier], guid[sizeof header->guid];
    StateHeader own;
    write_header(&own);
    if (memcmp(header->magic, STATE_MAGIC, sizeof STATE_MAGIC) != 0)
        return refuse(m, "%s: not an FMU state of a pus6 FMU (its first bytes are not the tag of one)", function);
    if (header->version != PUS6_STATE_VERSION)
        return refuse(m, "%s: an FMU state in format version %lu; this %s reads version %d", function,
                      (unsigned long)header->version, MODEL_IDENTIFIER_STRING, PUS6_STATE_VERSION);
    header_text(identifier, sizeof identifier, header->identifier, sizeof header->identifier);
    header_text(guid, sizeof guid, header->guid, sizeof header->guid);
    if (memcmp(header->identifier, own.identifier, sizeof own.identifier) != 0 ||
        memcmp(header->guid, own.guid, sizeof own.guid) != 0)
        return refuse(m, "%s: an FMU state of %s (GUID %s), not of this %s (GUID %s)", function, identifier, guid,
                      MODEL_IDENTIFIER_STRING, MODEL_GUID);
    if (header->header_size != own.header_size || header->size != own.size)
        return refuse(m, "%s: the FMU state's header gives %llu bytes (header %lu); this %s's states are %lu (header %lu)",
                      function, (unsigned long long)header->size, (unsigned long)header->header_size,
                      MODEL_IDENTIFIER_STRING, (unsigned long)STATE_SIZE, (unsigned long)sizeof(StateHeader));
    return 0;
}

/* 1 (with a message, the instance in the error state) unless `data` is a state this FMU can go on
 * from: the layer's fields, every Real parameter and input finite (as the set rules keep them),
 * then the model's own check (model_check_state). */
static int bad_data(ModelInstance *m, const char *function, const ModelData *data) {
    char why[512];
    fmi2ValueReference vr;
    if (data->initialised != 0 && data->initialised != 1)
        return refuse(m, "%s: refused FMU state of %s: initialised = %d (0 or 1)", function, MODEL_IDENTIFIER_STRING,
                      data->initialised);
    if (!isfinite(data->time))
        return refuse(m, "%s: refused FMU state of %s: its time is %g s", function, MODEL_IDENTIFIER_STRING,
                      data->time);
    for (vr = 0; vr < N_VARIABLES; vr++) {
        Causality causality = VARIABLES[vr].causality;
        if (VARIABLES[vr].type == VAR_REAL && (causality == CAUSALITY_PARAMETER || causality == CAUSALITY_INPUT) &&
            !isfinite(data->real[vr]))
            return refuse(m, "%s: refused FMU state of %s: %s %s = %g (values must be finite)", function,
                          MODEL_IDENTIFIER_STRING, causality == CAUSALITY_INPUT ? "input" : "parameter",
                          VARIABLES[vr].name, data->real[vr]);
    }
    if (model_check_state(data, why, sizeof why))
        return refuse(m, "%s: refused FMU state of %s: %s", function, MODEL_IDENTIFIER_STRING, why);
    return 0;
}

/* The state `s` if this instance handed it out and has not freed it, else NULL (with a message, the
 * instance in the error state). A pointer is looked up, never read, before it is known to be one. */
static StoredState *own_state(ModelInstance *m, const char *function, fmi2FMUstate s) {
    size_t i;
    if (s == NULL) {
        fail(m, "%s: the FMU state is NULL", function);
        return NULL;
    }
    for (i = 0; i < m->n_states; i++)
        if (m->states[i] == s) return (StoredState *)s;
    fail(m, "%s: %p is not an FMU state of this instance of %s (not returned by its fmi2GetFMUstate or "
         "fmi2DeSerializeFMUstate, or freed since; move a state between instances with fmi2SerializeFMUstate)",
         function, s, MODEL_IDENTIFIER_STRING);
    return NULL;
}

/* An own state with an intact header (a host may have written over the memory it was given). */
static StoredState *checked_state(ModelInstance *m, const char *function, fmi2FMUstate s) {
    StoredState *stored = own_state(m, function, s);
    return stored == NULL || bad_header(m, function, &stored->header) ? NULL : stored;
}

/* The state to write for fmi2GetFMUstate / fmi2DeSerializeFMUstate: *FMUstate itself if it is one of
 * this instance's, a new one (added to the instance's list) if it is NULL. */
static StoredState *target_state(ModelInstance *m, const char *function, fmi2FMUstate *FMUstate) {
    StoredState *stored;
    if (FMUstate == NULL) {
        fail(m, "%s: FMUstate is NULL", function);
        return NULL;
    }
    if (*FMUstate != NULL) return checked_state(m, function, *FMUstate);
    if (m->n_states == m->states_capacity) {
        size_t capacity = m->states_capacity ? 2 * m->states_capacity : 8;
        void **grown = (void **)realloc(m->states, capacity * sizeof *grown);
        if (grown == NULL) {
            fail(m, "%s: out of memory", function);
            return NULL;
        }
        m->states = grown;
        m->states_capacity = capacity;
    }
    stored = (StoredState *)calloc(1, sizeof *stored);
    if (stored == NULL) {
        fail(m, "%s: out of memory", function);
        return NULL;
    }
    write_header(&stored->header);
    m->states[m->n_states++] = stored;
    *FMUstate = stored;
    return stored;
}

/* After restoring data: the state it describes (stepComplete, or event mode for Model Exchange, if
 * initialised, else instantiated). */
static void restored(ModelInstance *m) {
    m->phase = !m->data.initialised ? PHASE_INSTANTIATED : m->model_exchange ? PHASE_EVENT_MODE : PHASE_STEP_COMPLETE;
    m->outputs_valid = 0;
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    ModelInstance *m = (ModelInstance *)c;
    StoredState *stored;
    if (m == NULL) return fmi2Error;
    if ((stored = target_state(m, "fmi2GetFMUstate", FMUstate)) == NULL) return fmi2Error;
    memcpy(&stored->data, &m->data, sizeof m->data);
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate) {
    ModelInstance *m = (ModelInstance *)c;
    StoredState *stored;
    if (m == NULL) return fmi2Error;
    if ((stored = checked_state(m, "fmi2SetFMUstate", FMUstate)) == NULL) return fmi2Error;
    if (bad_data(m, "fmi2SetFMUstate", &stored->data)) return fmi2Error;
    memcpy(&m->data, &stored->data, sizeof m->data);
    restored(m);
    return fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    ModelInstance *m = (ModelInstance *)c;
    size_t i;
    if (m == NULL) return fmi2Error;
    if (FMUstate == NULL || *FMUstate == NULL) return fmi2OK;
    if (own_state(m, "fmi2FreeFMUstate", *FMUstate) == NULL) return fmi2Error;
    for (i = 0; m->states[i] != *FMUstate; i++) continue;
    m->states[i] = m->states[--m->n_states];
    free(*FMUstate);
    *FMUstate = NULL;
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size) {
    ModelInstance *m = (ModelInstance *)c;
    if (m == NULL) return fmi2Error;
    if (checked_state(m, "fmi2SerializedFMUstateSize", FMUstate) == NULL) return fmi2Error;
    if (size == NULL) return fail(m, "fmi2SerializedFMUstateSize: size is NULL");
    *size = STATE_SIZE;
    return fmi2OK;
}

/* Layout: the StateHeader, then the ModelData bytes (STATE_SIZE bytes in all). */
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[], size_t size) {
    ModelInstance *m = (ModelInstance *)c;
    StoredState *stored;
    if (m == NULL) return fmi2Error;
    if ((stored = checked_state(m, "fmi2SerializeFMUstate", FMUstate)) == NULL) return fmi2Error;
    if (serializedState == NULL || size < STATE_SIZE)
        return fail(m, "fmi2SerializeFMUstate: buffer of %lu bytes%s, %lu needed", (unsigned long)size,
                    serializedState == NULL ? " at NULL" : "", (unsigned long)STATE_SIZE);
    memcpy(serializedState, &stored->header, sizeof stored->header);
    memcpy(serializedState + sizeof stored->header, &stored->data, sizeof stored->data);
    return fmi2OK;
}

/* The bytes are read only as far as their length and the header allow; every field is checked before
 * the state is written: a refused state leaves *FMUstate as it was. */
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *FMUstate) {
    ModelInstance *m = (ModelInstance *)c;
    StateHeader header;
    StoredState *stored;
    ModelData data;
    if (m == NULL) return fmi2Error;
    if (serializedState == NULL) return fail(m, "fmi2DeSerializeFMUstate: serializedState is NULL");
    if (size < sizeof header)
        return fail(m, "fmi2DeSerializeFMUstate: %lu bytes are too few for an FMU state of %s (%lu bytes, truncated?)",
                    (unsigned long)size, MODEL_IDENTIFIER_STRING, (unsigned long)STATE_SIZE);
    memcpy(&header, serializedState, sizeof header);
    if (bad_header(m, "fmi2DeSerializeFMUstate", &header)) return fmi2Error;
    if (size != STATE_SIZE)
        return fail(m, "fmi2DeSerializeFMUstate: %lu bytes given for an FMU state of %lu bytes (truncated or padded)",
                    (unsigned long)size, (unsigned long)STATE_SIZE);
    memcpy(&data, serializedState + sizeof header, sizeof data);
    if (bad_data(m, "fmi2DeSerializeFMUstate", &data)) return fmi2Error;
    if ((stored = target_state(m, "fmi2DeSerializeFMUstate", FMUstate)) == NULL) return fmi2Error;
    memcpy(&stored->data, &data, sizeof data);
    return fmi2OK;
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
    ModelData before;
    fmi2Status status;
    double t = currentCommunicationPoint, h = communicationStepSize;
    (void)noSetFMUStatePriorToCurrentPoint;
    if (m == NULL) return fmi2Error;
    if (!allowed(m, "fmi2DoStep", S(PHASE_STEP_COMPLETE))) return fmi2Error;
    if (!isfinite(t) || !isfinite(h) || !(h > 0) || !isfinite(t + h))
        return fail(m, "fmi2DoStep: currentCommunicationPoint = %g, communicationStepSize = %g (must be finite, "
                    "the step > 0, their sum finite)", t, h);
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

long substep_count(ModelInstance *m, double t, double h, double max_step) {
    double ratio = h / max_step - 1e-9;
    if (!(ratio <= (double)PUS6_MAX_SUBSTEPS)) {  /* also NaN: checked before any conversion */
        log_message(m, fmi2Error, "logStatusError",
                    "%s step at t = %.9g s: communicationStepSize = %.9g s would need %.7g inner steps of at most "
                    "max_step = %g s; at most %ld are allowed in one step (take shorter communication steps)",
                    MODEL_IDENTIFIER_STRING, t, h, ceil(ratio), max_step, (long)PUS6_MAX_SUBSTEPS);
        return 0;
    }
    return ratio > 1.0 ? (long)ceil(ratio) : 1;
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

/* An fmi2Error from a model hook puts the instance in the error state. */
static fmi2Status settle(ModelInstance *m, fmi2Status status) {
    if (status > fmi2Warning) m->phase = PHASE_ERROR;
    return status;
}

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
    if (m == NULL) return fmi2Error;
    if (!allowed(m, "fmi2SetTime", ME_STATES)) return fmi2Error;
    if (!isfinite(time)) return fail(m, "fmi2SetTime: time = %g (must be finite)", time);
    m->data.time = time;
    return fmi2OK;
}

/* n must be the number of continuous states. */
static int state_count_ok(ModelInstance *m, const char *function, const void *values, size_t n) {
    if (n != PUS6_N_STATES) {
        fail(m, "%s: %lu values for the %d continuous states of %s", function, (unsigned long)n, PUS6_N_STATES,
             MODEL_IDENTIFIER_STRING);
        return 0;
    }
    if (values == NULL) {
        fail(m, "%s: the value array is NULL", function);
        return 0;
    }
    return 1;
}

fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx) {
    ModelInstance *m = (ModelInstance *)c;
    size_t i;
    if (m == NULL) return fmi2Error;
    if (!allowed(m, "fmi2SetContinuousStates", S(PHASE_CONTINUOUS_TIME))) return fmi2Error;
    if (!state_count_ok(m, "fmi2SetContinuousStates", x, nx)) return fmi2Error;
    for (i = 0; i < nx; i++)
        if (!isfinite(x[i]))
            return fail(m, "fmi2SetContinuousStates: state %lu = %g rejected (values must be finite)",
                        (unsigned long)i + 1, x[i]);
    model_set_states(m, x);
    m->outputs_valid = 0;
    return fmi2OK;
}

fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx) {
    ModelInstance *m = (ModelInstance *)c;
    if (m == NULL) return fmi2Error;
    if (!allowed(m, "fmi2GetContinuousStates", ME_STATES | S(PHASE_TERMINATED) | S(PHASE_ERROR))) return fmi2Error;
    if (!state_count_ok(m, "fmi2GetContinuousStates", x, nx)) return fmi2Error;
    model_get_states(m, x);
    return fmi2OK;
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x_nominal[], size_t nx) {
    ModelInstance *m = (ModelInstance *)c;
    size_t i;
    if (m == NULL) return fmi2Error;
    if (!allowed(m, "fmi2GetNominalsOfContinuousStates", S(PHASE_INSTANTIATED) | ME_STATES | S(PHASE_TERMINATED) |
                 S(PHASE_ERROR))) return fmi2Error;
    if (!state_count_ok(m, "fmi2GetNominalsOfContinuousStates", x_nominal, nx)) return fmi2Error;
    for (i = 0; i < nx; i++) x_nominal[i] = 1.0;
    return fmi2OK;
}

fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real derivatives[], size_t nx) {
    ModelInstance *m = (ModelInstance *)c;
    if (m == NULL) return fmi2Error;
    if (!allowed(m, "fmi2GetDerivatives", ME_STATES | S(PHASE_TERMINATED) | S(PHASE_ERROR))) return fmi2Error;
    if (!state_count_ok(m, "fmi2GetDerivatives", derivatives, nx)) return fmi2Error;
    return settle(m, model_derivatives(m, derivatives));
}

fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real eventIndicators[], size_t ni) {
    ModelInstance *m = (ModelInstance *)c;
    if (m == NULL) return fmi2Error;
    if (!allowed(m, "fmi2GetEventIndicators", ME_STATES | S(PHASE_TERMINATED) | S(PHASE_ERROR))) return fmi2Error;
    if (ni != PUS6_N_EVENT_INDICATORS)
        return fail(m, "fmi2GetEventIndicators: %lu values for the %d event indicators of %s", (unsigned long)ni,
                    PUS6_N_EVENT_INDICATORS, MODEL_IDENTIFIER_STRING);
    if (eventIndicators == NULL) return fail(m, "fmi2GetEventIndicators: the value array is NULL");
    return settle(m, model_event_indicators(m, eventIndicators));
}
#endif
