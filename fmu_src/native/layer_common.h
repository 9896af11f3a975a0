/*
 * layer_common.h -- what the FMI 2.0 and FMI 3.0 layers of pus6's native FMUs share: the variable
 * table, logging, the phase rules, start values, the set rules, lazily computed outputs, FMU states
 * (header, checks, the instance's list), the checked step and the Model Exchange state calls.
 *
 * Included once by fmi2_layer.c or fmi3_layer.c (an FMU is built from one of them), after
 * "fmi2_layer.h"; everything here is static except the layer services of fmi2_layer.h
 * (log_message, substep_count, variable_info). The including layer defines, before the #include:
 *   LAYER_PREFIX   "fmi2" or "fmi3": the prefix of the function names in messages;
 *   LAYER_RULES    where the state machine is specified, for messages ("FMI 2.0 section 4.2.4");
 * and after it the function
 *   static void emit(ModelInstance *m, fmi2Status status, const char *category, const char *text);
 * which hands a formatted message to the host's logger (declared here).
 * Statuses are fmi2Status, the type of the model hooks; fmi3Status has the same values.
 */
#ifndef PUS6_LAYER_COMMON_H
#define PUS6_LAYER_COMMON_H

#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#if !defined(LAYER_PREFIX) || !defined(LAYER_RULES)
#error "define LAYER_PREFIX and LAYER_RULES before including layer_common.h"
#endif

static const VariableInfo VARIABLES[N_VARIABLES] = MODEL_VARIABLE_TABLE;

/* An FMU state, in memory (Get FMU state) and serialised (Serialize FMU state), is a StateHeader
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

static void emit(ModelInstance *m, fmi2Status status, const char *category, const char *text);

static void vlog(ModelInstance *m, fmi2Status status, const char *category, const char *fmt, va_list args) {
    char text[1024];
    if (status == fmi2OK && !m->logging_on) return;
    vsnprintf(text, sizeof text, fmt, args);
    emit(m, status, category ? category : status_category(status), text);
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
    log_message(m, fmi2Error, "logStatusError", "%s is not allowed in state '%s' (%s)", function,
                PHASE_NAMES[m->phase], LAYER_RULES);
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

/* fmi2SetDebugLogging / fmi3SetDebugLogging: logging on or off, for the known categories only. */
static fmi2Status set_debug_logging(ModelInstance *m, const char *function, int logging_on, size_t nCategories,
                                    const char *const categories[]) {
    static const char *const known[] = {"logStatusWarning", "logStatusDiscard", "logStatusError",
                                        "logStatusFatal", "logAll"};
    size_t i, k;
    if (nCategories > 0 && categories == NULL) {
        log_message(m, fmi2Error, "logStatusError", "%s: categories is NULL for nCategories = %lu", function,
                    (unsigned long)nCategories);
        return fmi2Error;
    }
    for (i = 0; i < nCategories; i++) {
        int found = 0;
        for (k = 0; k < sizeof known / sizeof known[0]; k++)
            if (categories[i] != NULL && strcmp(categories[i], known[k]) == 0) found = 1;
        if (!found) {
            log_message(m, fmi2Error, "logStatusError", "%s: unknown log category '%s'", function,
                        categories[i] ? categories[i] : "(null)");
            return fmi2Error;
        }
    }
    m->logging_on = logging_on;
    return fmi2OK;
}

/* Free an instance and the FMU states it handed out and still holds. */
static void free_instance(ModelInstance *m) {
    size_t i;
    if (m == NULL) return;
    for (i = 0; i < m->n_states; i++) free(m->states[i]);
    free(m->states);
    free(m->instance_name);
    free(m);
}

/* The experiment's start time (s), checked: finite, and not after a defined stop time. */
static fmi2Status set_start_time(ModelInstance *m, const char *function, double start, int stop_defined, double stop) {
    if (!isfinite(start)) return fail(m, "%s: startTime is %g", function, start);
    if (stop_defined && !(stop >= start))
        return fail(m, "%s: stopTime %.17g is before startTime %.17g", function, stop, start);
    m->data.time = start;
    return fmi2OK;
}

/* Leave initialisation mode: the model validates its parameters and sets its state up; then step mode
 * (co-simulation) or event mode (Model Exchange). */
static fmi2Status exit_initialization(ModelInstance *m, const char *function) {
    fmi2Status status;
    if (!allowed(m, function, S(PHASE_INITIALIZATION))) return fmi2Error;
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

/* ------------------------------------------------------------------------------ get / set */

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
        fail(m, "%s: parameter %s is fixed; it can only be set before %sExitInitializationMode", function,
             v->name, LAYER_PREFIX);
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
static StoredState *own_state(ModelInstance *m, const char *function, void *s) {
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
static StoredState *checked_state(ModelInstance *m, const char *function, void *s) {
    StoredState *stored = own_state(m, function, s);
    return stored == NULL || bad_header(m, function, &stored->header) ? NULL : stored;
}

/* The state to write for fmi2GetFMUstate / fmi2DeSerializeFMUstate: *FMUstate itself if it is one of
 * this instance's, a new one (added to the instance's list) if it is NULL. */
static StoredState *target_state(ModelInstance *m, const char *function, void **FMUstate) {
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

/* The bodies of the FMU-state functions of both versions (`function` names the caller in messages). */
static fmi2Status state_get(ModelInstance *m, const char *function, void **FMUstate) {
    StoredState *stored;
    if ((stored = target_state(m, function, FMUstate)) == NULL) return fmi2Error;
    memcpy(&stored->data, &m->data, sizeof m->data);
    return fmi2OK;
}

static fmi2Status state_set(ModelInstance *m, const char *function, void *FMUstate) {
    StoredState *stored;
    if ((stored = checked_state(m, function, FMUstate)) == NULL) return fmi2Error;
    if (bad_data(m, function, &stored->data)) return fmi2Error;
    memcpy(&m->data, &stored->data, sizeof m->data);
    restored(m);
    return fmi2OK;
}

static fmi2Status state_free(ModelInstance *m, const char *function, void **FMUstate) {
    size_t i;
    if (FMUstate == NULL || *FMUstate == NULL) return fmi2OK;
    if (own_state(m, function, *FMUstate) == NULL) return fmi2Error;
    for (i = 0; m->states[i] != *FMUstate; i++) continue;
    m->states[i] = m->states[--m->n_states];
    free(*FMUstate);
    *FMUstate = NULL;
    return fmi2OK;
}

static fmi2Status state_size(ModelInstance *m, const char *function, void *FMUstate, size_t *size) {
    if (checked_state(m, function, FMUstate) == NULL) return fmi2Error;
    if (size == NULL) return fail(m, "%s: size is NULL", function);
    *size = STATE_SIZE;
    return fmi2OK;
}

/* Layout: the StateHeader, then the ModelData bytes (STATE_SIZE bytes in all). */
static fmi2Status state_serialize(ModelInstance *m, const char *function, void *FMUstate, unsigned char *bytes,
                                  size_t size) {
    StoredState *stored;
    if ((stored = checked_state(m, function, FMUstate)) == NULL) return fmi2Error;
    if (bytes == NULL || size < STATE_SIZE)
        return fail(m, "%s: buffer of %lu bytes%s, %lu needed", function, (unsigned long)size,
                    bytes == NULL ? " at NULL" : "", (unsigned long)STATE_SIZE);
    memcpy(bytes, &stored->header, sizeof stored->header);
    memcpy(bytes + sizeof stored->header, &stored->data, sizeof stored->data);
    return fmi2OK;
}

/* The bytes are read only as far as their length and the header allow; every field is checked before
 * the state is written: a refused state leaves *FMUstate as it was. */
static fmi2Status state_deserialize(ModelInstance *m, const char *function, const unsigned char *bytes, size_t size,
                                    void **FMUstate) {
    StateHeader header;
    StoredState *stored;
    ModelData data;
    if (bytes == NULL) return fail(m, "%s: serializedState is NULL", function);
    if (size < sizeof header)
        return fail(m, "%s: %lu bytes are too few for an FMU state of %s (%lu bytes, truncated?)", function,
                    (unsigned long)size, MODEL_IDENTIFIER_STRING, (unsigned long)STATE_SIZE);
    memcpy(&header, bytes, sizeof header);
    if (bad_header(m, function, &header)) return fmi2Error;
    if (size != STATE_SIZE)
        return fail(m, "%s: %lu bytes given for an FMU state of %lu bytes (truncated or padded)", function,
                    (unsigned long)size, (unsigned long)STATE_SIZE);
    memcpy(&data, bytes + sizeof header, sizeof data);
    if (bad_data(m, function, &data)) return fmi2Error;
    if ((stored = target_state(m, function, FMUstate)) == NULL) return fmi2Error;
    memcpy(&stored->data, &data, sizeof data);
    return fmi2OK;
}

/* ------------------------------------------------------------------------------- stepping */

/* A model whose header defines MODEL_STEP_KEEPS_DATA_ON_FAILURE(m), nonzero where its model_do_step writes
 * nothing of m->data before it knows it succeeds, is stepped without the copy of m->data that a failed step
 * would be undone from (sizeof(ModelData), kilobytes, at every step). */
#ifndef MODEL_STEP_KEEPS_DATA_ON_FAILURE
#define MODEL_STEP_KEEPS_DATA_ON_FAILURE(m) 0
#endif

/* A co-simulation step from t by h (s), checked (finite, h > 0, t the instance's time); the model's data
 * as before the call after fmi2Discard (the instance then in "step failed") or fmi2Error. */
static fmi2Status checked_step(ModelInstance *m, const char *function, double t, double h) {
    ModelData before;
    fmi2Status status;
    int keeps = MODEL_STEP_KEEPS_DATA_ON_FAILURE(m);
    if (!allowed(m, function, S(PHASE_STEP_COMPLETE))) return fmi2Error;
    if (!isfinite(t) || !isfinite(h) || !(h > 0) || !isfinite(t + h))
        return fail(m, "%s: currentCommunicationPoint = %g, communicationStepSize = %g (must be finite, "
                    "the step > 0, their sum finite)", function, t, h);
    if (fabs(t - m->data.time) > 1e-9 * fmax(1.0, fabs(t)))
        return fail(m, "%s: currentCommunicationPoint = %.17g s but the instance is at t = %.17g s", function, t,
                    m->data.time);
    if (!keeps) memcpy(&before, &m->data, sizeof before);
    status = model_do_step(m, t, h);
    m->outputs_valid = 0;
    if (status == fmi2OK || status == fmi2Warning) {
        m->data.time = t + h;
        return status;
    }
    if (!keeps) memcpy(&m->data, &before, sizeof before);  /* the state is unchanged after a failed step */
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

#ifdef PUS6_MODEL_EXCHANGE
/* ------------------------------------------------------------------------- Model Exchange */
/* The host's solver integrates the continuous states; the model gives their derivatives and event
 * indicators, and stops the run where a state leaves the valid region. */

/* An fmi2Error from a model hook puts the instance in the error state. */
static fmi2Status settle(ModelInstance *m, fmi2Status status) {
    if (status > fmi2Warning) m->phase = PHASE_ERROR;
    return status;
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

static fmi2Status me_set_states(ModelInstance *m, const char *function, const double x[], size_t nx) {
    size_t i;
    if (!allowed(m, function, S(PHASE_CONTINUOUS_TIME))) return fmi2Error;
    if (!state_count_ok(m, function, x, nx)) return fmi2Error;
    for (i = 0; i < nx; i++)
        if (!isfinite(x[i]))
            return fail(m, "%s: state %lu = %g rejected (values must be finite)", function, (unsigned long)i + 1,
                        x[i]);
    model_set_states(m, x);
    m->outputs_valid = 0;
    return fmi2OK;
}

static fmi2Status me_get_states(ModelInstance *m, const char *function, double x[], size_t nx) {
    if (!allowed(m, function, ME_STATES | S(PHASE_TERMINATED) | S(PHASE_ERROR))) return fmi2Error;
    if (!state_count_ok(m, function, x, nx)) return fmi2Error;
    model_get_states(m, x);
    return fmi2OK;
}

static fmi2Status me_nominals(ModelInstance *m, const char *function, double x_nominal[], size_t nx) {
    size_t i;
    if (!allowed(m, function, S(PHASE_INSTANTIATED) | ME_STATES | S(PHASE_TERMINATED) | S(PHASE_ERROR)))
        return fmi2Error;
    if (!state_count_ok(m, function, x_nominal, nx)) return fmi2Error;
    for (i = 0; i < nx; i++) x_nominal[i] = 1.0;
    return fmi2OK;
}

static fmi2Status me_derivatives(ModelInstance *m, const char *function, double derivatives[], size_t nx) {
    if (!allowed(m, function, ME_STATES | S(PHASE_TERMINATED) | S(PHASE_ERROR))) return fmi2Error;
    if (!state_count_ok(m, function, derivatives, nx)) return fmi2Error;
    return settle(m, model_derivatives(m, derivatives));
}

static fmi2Status me_event_indicators(ModelInstance *m, const char *function, double indicators[], size_t ni) {
    if (!allowed(m, function, ME_STATES | S(PHASE_TERMINATED) | S(PHASE_ERROR))) return fmi2Error;
    if (ni != PUS6_N_EVENT_INDICATORS)
        return fail(m, "%s: %lu values for the %d event indicators of %s", function, (unsigned long)ni,
                    PUS6_N_EVENT_INDICATORS, MODEL_IDENTIFIER_STRING);
    if (indicators == NULL) return fail(m, "%s: the value array is NULL", function);
    return settle(m, model_event_indicators(m, indicators));
}

static fmi2Status me_set_time(ModelInstance *m, const char *function, double time) {
    if (!allowed(m, function, ME_STATES)) return fmi2Error;
    if (!isfinite(time)) return fail(m, "%s: time = %g (must be finite)", function, time);
    m->data.time = time;
    return fmi2OK;
}
#endif

#endif /* PUS6_LAYER_COMMON_H */
