/*
 * fmi3_layer.c -- FMI 3.0 functions of pus6's native FMUs (see fmi3_layer.h and README.md):
 * co-simulation for every model, Model Exchange where config.h defines PUS6_MODEL_EXCHANGE.
 * Model-independent, and calling the same hooks as fmi2_layer.c; what both share (logging, the
 * phase rules, start values, the set rules, FMU states, the checked step, the continuous-state calls)
 * is in layer_common.h.
 *
 * What differs from FMI 2.0:
 *  - value references name whole variables: a get or set of an array moves all its elements
 *    (MODEL_FMI3_SIZES), and nValues must be the total;
 *  - Reals are Float64 and Integers Int32; every other type (and Clocks) has no variable;
 *  - fmi3EnterInitializationMode takes the experiment (there is no fmi3SetupExperiment);
 *  - fmi3DoStep reports no event, no early return and the time reached; event mode in co-simulation,
 *    clocks, scheduled execution, configuration mode and adjoint derivatives are not offered
 *    (hasEventMode="false"): those functions return fmi3Error with a message;
 *  - Model Exchange: fmi3UpdateDiscreteStates takes the place of fmi2NewDiscreteStates.
 */
#include "fmi3_layer.h"

#define LAYER_PREFIX "fmi3"
#define LAYER_RULES "FMI 3.0 state machine"
#include "layer_common.h"

/* The hooks return fmi2Status; fmi3Status has the same values (else this does not compile). */
typedef char same_status_values[(int)fmi3OK == (int)fmi2OK && (int)fmi3Warning == (int)fmi2Warning &&
                                (int)fmi3Discard == (int)fmi2Discard && (int)fmi3Error == (int)fmi2Error &&
                                (int)fmi3Fatal == (int)fmi2Fatal ? 1 : -1];

static const unsigned SIZES[N_VARIABLES] = MODEL_FMI3_SIZES;

/* The FMI 3.0 logger takes the message as it is (not a format). */
static void emit(ModelInstance *m, fmi2Status status, const char *category, const char *text) {
    if (m->log_callback != NULL) m->log_callback(m->environment, (fmi3Status)status, category, text);
}

#define INSTANCE ModelInstance *m = (ModelInstance *)instance; if (m == NULL) return fmi3Error
#define RETURN(status) return (fmi3Status)(status)

/* ------------------------------------------------------------------------- instance set-up */

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn, size_t nCategories,
                               const fmi3String categories[]) {
    INSTANCE;
    RETURN(set_debug_logging(m, "fmi3SetDebugLogging", loggingOn != fmi3False, nCategories, categories));
}

/* A new instance (model_exchange: 1 for Model Exchange, 0 for co-simulation), or NULL after a message. */
static ModelInstance *instantiate(const char *function, fmi3String instanceName, fmi3String instantiationToken,
                                  fmi3Boolean loggingOn, fmi3InstanceEnvironment environment,
                                  fmi3LogMessageCallback logMessage, int model_exchange) {
    ModelInstance *m = (ModelInstance *)calloc(1, sizeof *m);
    const char *name = instanceName ? instanceName : "";
    if (m == NULL) return NULL;
    m->log_callback = logMessage;
    m->environment = environment;
    m->logging_on = loggingOn != fmi3False;
    m->instance_name = (char *)malloc(strlen(name) + 1);
    if (m->instance_name == NULL) {
        free(m);
        return NULL;
    }
    strcpy(m->instance_name, name);
    if (name[0] == '\0') {
        log_message(m, fmi2Error, "logStatusError", "%s: the instance name must not be empty", function);
    } else if (instantiationToken == NULL || strcmp(instantiationToken, MODEL_GUID) != 0) {
        log_message(m, fmi2Error, "logStatusError",
                    "%s: instantiationToken %s does not match this binary's %s (a modelDescription.xml from another "
                    "build?)", function, instantiationToken ? instantiationToken : "(null)", MODEL_GUID);
    } else {
        apply_start_values(m);
        m->model_exchange = model_exchange;
        return m;
    }
    free_instance(m);
    return NULL;
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken,
                                          fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                          fmi3InstanceEnvironment instanceEnvironment,
                                          fmi3LogMessageCallback logMessage) {
    (void)resourcePath;
    (void)visible;
#ifdef PUS6_MODEL_EXCHANGE
    return instantiate("fmi3InstantiateModelExchange", instanceName, instantiationToken, loggingOn,
                       instanceEnvironment, logMessage, 1);
#else
    (void)instanceName;
    (void)instantiationToken;
    (void)loggingOn;
    if (logMessage != NULL)
        logMessage(instanceEnvironment, fmi3Error, "logStatusError",
                   "fmi3InstantiateModelExchange: " MODEL_IDENTIFIER_STRING " offers co-simulation only");
    return NULL;
#endif
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String instanceName, fmi3String instantiationToken,
                                         fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                         fmi3Boolean eventModeUsed, fmi3Boolean earlyReturnAllowed,
                                         const fmi3ValueReference requiredIntermediateVariables[],
                                         size_t nRequiredIntermediateVariables,
                                         fmi3InstanceEnvironment instanceEnvironment,
                                         fmi3LogMessageCallback logMessage,
                                         fmi3IntermediateUpdateCallback intermediateUpdate) {
    ModelInstance *m;
    (void)resourcePath;
    (void)visible;
    (void)earlyReturnAllowed;  /* a step never returns early */
    (void)requiredIntermediateVariables;
    (void)intermediateUpdate;  /* providesIntermediateUpdate="false" */
    m = instantiate("fmi3InstantiateCoSimulation", instanceName, instantiationToken, loggingOn, instanceEnvironment,
                    logMessage, 0);
    if (m != NULL && (eventModeUsed != fmi3False || nRequiredIntermediateVariables > 0)) {
        log_message(m, fmi2Error, "logStatusError",
                    "fmi3InstantiateCoSimulation: %s has no event mode and no intermediate variables in co-simulation "
                    "(hasEventMode=\"false\"; eventModeUsed = %d, nRequiredIntermediateVariables = %lu)",
                    MODEL_IDENTIFIER_STRING, (int)eventModeUsed, (unsigned long)nRequiredIntermediateVariables);
        free_instance(m);
        return NULL;
    }
    return m;
}

fmi3Instance fmi3InstantiateScheduledExecution(fmi3String instanceName, fmi3String instantiationToken,
                                               fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                               fmi3InstanceEnvironment instanceEnvironment,
                                               fmi3LogMessageCallback logMessage, fmi3ClockUpdateCallback clockUpdate,
                                               fmi3LockPreemptionCallback lockPreemption,
                                               fmi3UnlockPreemptionCallback unlockPreemption) {
    (void)instanceName; (void)instantiationToken; (void)resourcePath; (void)visible; (void)loggingOn;
    (void)clockUpdate; (void)lockPreemption; (void)unlockPreemption;
    if (logMessage != NULL)
        logMessage(instanceEnvironment, fmi3Error, "logStatusError",
                   "fmi3InstantiateScheduledExecution: " MODEL_IDENTIFIER_STRING " offers no scheduled execution");
    return NULL;
}

void fmi3FreeInstance(fmi3Instance instance) { free_instance((ModelInstance *)instance); }

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined, fmi3Float64 tolerance,
                                       fmi3Float64 startTime, fmi3Boolean stopTimeDefined, fmi3Float64 stopTime) {
    fmi2Status status;
    INSTANCE;
    (void)toleranceDefined;
    (void)tolerance;
    if (!allowed(m, "fmi3EnterInitializationMode", S(PHASE_INSTANTIATED))) return fmi3Error;
    status = set_start_time(m, "fmi3EnterInitializationMode", startTime, stopTimeDefined != fmi3False, stopTime);
    if (status == fmi2OK) m->phase = PHASE_INITIALIZATION;
    RETURN(status);
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance) {
    INSTANCE;
    RETURN(exit_initialization(m, "fmi3ExitInitializationMode"));
}

fmi3Status fmi3EnterEventMode(fmi3Instance instance) {
    INSTANCE;
    if (!allowed(m, "fmi3EnterEventMode", ME_STATES)) return fmi3Error;  /* never in co-simulation */
    m->phase = PHASE_EVENT_MODE;
    return fmi3OK;
}

fmi3Status fmi3Terminate(fmi3Instance instance) {
    INSTANCE;
    if (!allowed(m, "fmi3Terminate", S(PHASE_STEP_COMPLETE) | S(PHASE_STEP_FAILED) | ME_STATES)) return fmi3Error;
    m->phase = PHASE_TERMINATED;
    return fmi3OK;
}

fmi3Status fmi3Reset(fmi3Instance instance) {
    INSTANCE;
    apply_start_values(m);
    return fmi3OK;
}

/* ------------------------------------------------------------------------------ get / set */

/* The number of values of the variables vr[0..nvr-1] of the type `type` (Float64: VAR_REAL, Int32:
 * VAR_INTEGER), or 0 with a message (the instance in the error state) if one is not the value reference
 * of such a variable, an array is NULL, or nValues is not that number. */
static int check_variables(ModelInstance *m, const char *function, const fmi3ValueReference vr[], size_t nvr,
                           const void *values, size_t nValues, VariableType type) {
    size_t i, total = 0;
    if (nvr > 0 && (vr == NULL || values == NULL)) {
        fail(m, "%s: %s is NULL for nValueReferences = %lu", function, vr == NULL ? "valueReferences" : "values",
             (unsigned long)nvr);
        return 0;
    }
    for (i = 0; i < nvr; i++) {
        if (vr[i] >= N_VARIABLES || SIZES[vr[i]] == 0) {
            fail(m, "%s: no variable with value reference %u in %s", function, (unsigned)vr[i],
                 MODEL_IDENTIFIER_STRING);
            return 0;
        }
        if (VARIABLES[vr[i]].type != type) {
            fail(m, "%s: variable %s (value reference %u) is %s", function, VARIABLES[vr[i]].name, (unsigned)vr[i],
                 VARIABLES[vr[i]].type == VAR_REAL ? "a Float64" : "an Int32");
            return 0;
        }
        total += SIZES[vr[i]];
    }
    if (total != nValues) {
        fail(m, "%s: nValues = %lu, but the %lu variable(s) have %lu value(s)", function, (unsigned long)nValues,
             (unsigned long)nvr, (unsigned long)total);
        return 0;
    }
    return 1;
}

/* Bring what a get of vr[] reads up to date (the lazily computed groups, time, the event indicators). */
static fmi2Status refresh(ModelInstance *m, const fmi3ValueReference vr[], size_t nvr) {
    unsigned groups = 0, k;
    size_t i;
    for (i = 0; i < nvr; i++)
        for (k = 0; k < SIZES[vr[i]]; k++) {
            fmi2ValueReference element = vr[i] + k;
            groups |= computed_groups(&element, 1);
        }
    refresh_outputs(m, groups);
    m->data.real[VR_time] = m->data.time;  /* the independent variable */
#ifdef PUS6_MODEL_EXCHANGE
    for (i = 0; i < nvr; i++)
        if (vr[i] == VR_event_indicators && m->data.initialised)
            return settle(m, model_event_indicators(m, &m->data.real[VR_event_indicators]));
#endif
    return fmi2OK;
}

fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                          fmi3Float64 values[], size_t nValues) {
    size_t i, j = 0;
    unsigned k;
    fmi2Status status;
    INSTANCE;
    if (!allowed(m, "fmi3GetFloat64", GET_STATES)) return fmi3Error;
    if (!check_variables(m, "fmi3GetFloat64", valueReferences, nValueReferences, values, nValues, VAR_REAL))
        return fmi3Error;
    if ((status = refresh(m, valueReferences, nValueReferences)) > fmi2Warning) RETURN(status);
    for (i = 0; i < nValueReferences; i++)
        for (k = 0; k < SIZES[valueReferences[i]]; k++) values[j++] = m->data.real[valueReferences[i] + k];
    return fmi3OK;
}

fmi3Status fmi3GetInt32(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                        fmi3Int32 values[], size_t nValues) {
    size_t i, j = 0;
    unsigned k;
    fmi2Status status;
    INSTANCE;
    if (!allowed(m, "fmi3GetInt32", GET_STATES)) return fmi3Error;
    if (!check_variables(m, "fmi3GetInt32", valueReferences, nValueReferences, values, nValues, VAR_INTEGER))
        return fmi3Error;
    if ((status = refresh(m, valueReferences, nValueReferences)) > fmi2Warning) RETURN(status);
    for (i = 0; i < nValueReferences; i++)
        for (k = 0; k < SIZES[valueReferences[i]]; k++) values[j++] = m->data.integer[valueReferences[i] + k];
    return fmi3OK;
}

fmi3Status fmi3SetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                          const fmi3Float64 values[], size_t nValues) {
    size_t i, j = 0;
    unsigned k;
    INSTANCE;
    if (!allowed(m, "fmi3SetFloat64", SET_STATES)) return fmi3Error;
    if (!check_variables(m, "fmi3SetFloat64", valueReferences, nValueReferences, values, nValues, VAR_REAL))
        return fmi3Error;
    for (i = 0; i < nValueReferences; i++) {  /* check everything first: a rejected call changes nothing */
        if (!settable(m, "fmi3SetFloat64", valueReferences[i])) return fmi3Error;
        for (k = 0; k < SIZES[valueReferences[i]]; k++, j++)
            if (!isfinite(values[j]))
                return (fmi3Status)fail(m, "fmi3SetFloat64: %s %s = %g rejected (values must be finite)",
                                        VARIABLES[valueReferences[i]].causality == CAUSALITY_INPUT ? "input"
                                                                                                   : "parameter",
                                        VARIABLES[valueReferences[i] + k].name, values[j]);
    }
    for (i = 0, j = 0; i < nValueReferences; i++)
        for (k = 0; k < SIZES[valueReferences[i]]; k++) m->data.real[valueReferences[i] + k] = values[j++];
    if (nValueReferences > 0) m->outputs_valid = 0;
    return fmi3OK;
}

fmi3Status fmi3SetInt32(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                        const fmi3Int32 values[], size_t nValues) {
    size_t i, j = 0;
    unsigned k;
    INSTANCE;
    if (!allowed(m, "fmi3SetInt32", SET_STATES)) return fmi3Error;
    if (!check_variables(m, "fmi3SetInt32", valueReferences, nValueReferences, values, nValues, VAR_INTEGER))
        return fmi3Error;
    for (i = 0; i < nValueReferences; i++)
        if (!settable(m, "fmi3SetInt32", valueReferences[i])) return fmi3Error;
    for (i = 0; i < nValueReferences; i++)
        for (k = 0; k < SIZES[valueReferences[i]]; k++) m->data.integer[valueReferences[i] + k] = values[j++];
    if (nValueReferences > 0) m->outputs_valid = 0;
    return fmi3OK;
}

/* The FMUs have Float64 and Int32 variables only: a reference in a get or set of another type is an error. */
static fmi3Status no_such_type(fmi3Instance instance, const char *function, const fmi3ValueReference vr[], size_t nvr,
                               unsigned mask) {
    INSTANCE;
    if (!allowed(m, function, mask)) return fmi3Error;
    if (nvr == 0) return fmi3OK;
    if (vr == NULL) RETURN(fail(m, "%s: valueReferences is NULL for nValueReferences = %lu", function,
                                (unsigned long)nvr));
    if (vr[0] < N_VARIABLES && SIZES[vr[0]] > 0)
        RETURN(fail(m, "%s: variable %s (value reference %u) is %s", function, VARIABLES[vr[0]].name,
                    (unsigned)vr[0], VARIABLES[vr[0]].type == VAR_REAL ? "a Float64" : "an Int32"));
    RETURN(fail(m, "%s: no variable with value reference %u in %s", function, (unsigned)vr[0],
                MODEL_IDENTIFIER_STRING));
}

#define NO_GET(type, ctype)                                                                                      \
    fmi3Status fmi3Get##type(fmi3Instance instance, const fmi3ValueReference valueReferences[],                  \
                             size_t nValueReferences, ctype values[], size_t nValues) {                          \
        (void)values; (void)nValues;                                                                             \
        return no_such_type(instance, "fmi3Get" #type, valueReferences, nValueReferences, GET_STATES);           \
    }
#define NO_SET(type, ctype)                                                                                      \
    fmi3Status fmi3Set##type(fmi3Instance instance, const fmi3ValueReference valueReferences[],                  \
                             size_t nValueReferences, const ctype values[], size_t nValues) {                    \
        (void)values; (void)nValues;                                                                             \
        return no_such_type(instance, "fmi3Set" #type, valueReferences, nValueReferences, SET_STATES);           \
    }
#define NO_GET_SET(type, ctype) NO_GET(type, ctype) NO_SET(type, ctype)

NO_GET_SET(Float32, fmi3Float32)
NO_GET_SET(Int8, fmi3Int8)
NO_GET_SET(UInt8, fmi3UInt8)
NO_GET_SET(Int16, fmi3Int16)
NO_GET_SET(UInt16, fmi3UInt16)
NO_GET_SET(UInt32, fmi3UInt32)
NO_GET_SET(Int64, fmi3Int64)
NO_GET_SET(UInt64, fmi3UInt64)
NO_GET_SET(Boolean, fmi3Boolean)
NO_GET(String, fmi3String)
NO_SET(String, fmi3String)

fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                         size_t valueSizes[], fmi3Binary values[], size_t nValues) {
    (void)valueSizes; (void)values; (void)nValues;
    return no_such_type(instance, "fmi3GetBinary", valueReferences, nValueReferences, GET_STATES);
}

fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                         const size_t valueSizes[], const fmi3Binary values[], size_t nValues) {
    (void)valueSizes; (void)values; (void)nValues;
    return no_such_type(instance, "fmi3SetBinary", valueReferences, nValueReferences, SET_STATES);
}

fmi3Status fmi3GetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                        fmi3Clock values[]) {
    (void)values;
    return no_such_type(instance, "fmi3GetClock", valueReferences, nValueReferences, GET_STATES);
}

fmi3Status fmi3SetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                        const fmi3Clock values[]) {
    (void)values;
    return no_such_type(instance, "fmi3SetClock", valueReferences, nValueReferences, SET_STATES);
}

/* fmi3Error with a message naming what the FMU does not offer. */
static fmi3Status not_offered(fmi3Instance instance, const char *function, const char *why) {
    INSTANCE;
    RETURN(fail(m, "%s: %s %s", function, MODEL_IDENTIFIER_STRING, why));
}

fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance instance, fmi3ValueReference valueReference,
                                               size_t *nDependencies) {
    (void)valueReference; (void)nDependencies;
    return not_offered(instance, "fmi3GetNumberOfVariableDependencies",
                       "gives its dependencies in modelDescription.xml only (<ModelStructure>)");
}

fmi3Status fmi3GetVariableDependencies(fmi3Instance instance, fmi3ValueReference dependent,
                                       size_t elementIndicesOfDependent[], fmi3ValueReference independents[],
                                       size_t elementIndicesOfIndependents[], fmi3DependencyKind dependencyKinds[],
                                       size_t nDependencies) {
    (void)dependent; (void)elementIndicesOfDependent; (void)independents; (void)elementIndicesOfIndependents;
    (void)dependencyKinds; (void)nDependencies;
    return not_offered(instance, "fmi3GetVariableDependencies",
                       "gives its dependencies in modelDescription.xml only (<ModelStructure>)");
}

/* ------------------------------------------------------------------------------- FMU state */

fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState *FMUState) {
    INSTANCE;
    RETURN(state_get(m, "fmi3GetFMUState", FMUState));
}

fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState FMUState) {
    INSTANCE;
    RETURN(state_set(m, "fmi3SetFMUState", FMUState));
}

fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState *FMUState) {
    INSTANCE;
    RETURN(state_free(m, "fmi3FreeFMUState", FMUState));
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState FMUState, size_t *size) {
    INSTANCE;
    RETURN(state_size(m, "fmi3SerializedFMUStateSize", FMUState, size));
}

fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState FMUState, fmi3Byte serializedState[],
                                 size_t size) {
    INSTANCE;
    RETURN(state_serialize(m, "fmi3SerializeFMUState", FMUState, serializedState, size));
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte serializedState[], size_t size,
                                   fmi3FMUState *FMUState) {
    INSTANCE;
    RETURN(state_deserialize(m, "fmi3DeserializeFMUState", serializedState, size, FMUState));
}

/* ------------------------------------------------------------------------ partial derivatives */

#ifdef PUS6_MODEL_EXCHANGE
/* The element value references of the variables vr[0..n-1] into a new array (*scalars, *count of them), or
 * 0 with a message if one is not a Float64 variable. */
static int elements(ModelInstance *m, const char *what, const fmi3ValueReference vr[], size_t n,
                    fmi2ValueReference **scalars, size_t *count) {
    size_t i, j = 0;
    unsigned k;
    *scalars = NULL;
    *count = 0;
    for (i = 0; i < n; i++) {
        if (vr[i] >= N_VARIABLES || SIZES[vr[i]] == 0 || VARIABLES[vr[i]].type != VAR_REAL) {
            fail(m, "fmi3GetDirectionalDerivative: %s value reference %u is not a Float64 variable of %s", what,
                 (unsigned)vr[i], MODEL_IDENTIFIER_STRING);
            return 0;
        }
        *count += SIZES[vr[i]];
    }
    *scalars = (fmi2ValueReference *)malloc((*count > 0 ? *count : 1) * sizeof **scalars);
    if (*scalars == NULL) {
        fail(m, "fmi3GetDirectionalDerivative: out of memory");
        return 0;
    }
    for (i = 0; i < n; i++)
        for (k = 0; k < SIZES[vr[i]]; k++) (*scalars)[j++] = vr[i] + k;
    return 1;
}
#endif

fmi3Status fmi3GetDirectionalDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[], size_t nUnknowns,
                                        const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[],
                                        size_t nSeed, fmi3Float64 sensitivity[], size_t nSensitivity) {
    INSTANCE;
#ifdef PUS6_MODEL_EXCHANGE
    if (m->model_exchange) {
        fmi2ValueReference *unknown = NULL, *known = NULL;
        size_t n_unknown, n_known;
        fmi2Status status = fmi2Error;
        if (!allowed(m, "fmi3GetDirectionalDerivative", S(PHASE_INITIALIZATION) | ME_STATES)) return fmi3Error;
        if ((nUnknowns > 0 && unknowns == NULL) || (nKnowns > 0 && knowns == NULL) ||
            (nSeed > 0 && seed == NULL) || (nSensitivity > 0 && sensitivity == NULL))
            RETURN(fail(m, "fmi3GetDirectionalDerivative: a reference or value array is NULL"));
        if (elements(m, "unknown", unknowns, nUnknowns, &unknown, &n_unknown) &&
            elements(m, "known", knowns, nKnowns, &known, &n_known)) {
            if (n_known != nSeed || n_unknown != nSensitivity)
                fail(m, "fmi3GetDirectionalDerivative: nSeed = %lu and nSensitivity = %lu, but the knowns have %lu "
                     "and the unknowns %lu values", (unsigned long)nSeed, (unsigned long)nSensitivity,
                     (unsigned long)n_known, (unsigned long)n_unknown);
            else
                status = model_directional_derivative(m, unknown, n_unknown, known, n_known, seed, sensitivity);
        }
        free(unknown);
        free(known);
        RETURN(status);
    }
#endif
    (void)unknowns; (void)nUnknowns; (void)knowns; (void)nKnowns; (void)seed; (void)nSeed; (void)sensitivity;
    (void)nSensitivity;
    RETURN(fail(m, "fmi3GetDirectionalDerivative: %s provides no directional derivatives in co-simulation",
                MODEL_IDENTIFIER_STRING));
}

fmi3Status fmi3GetAdjointDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[], size_t nUnknowns,
                                    const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[],
                                    size_t nSeed, fmi3Float64 sensitivity[], size_t nSensitivity) {
    (void)unknowns; (void)nUnknowns; (void)knowns; (void)nKnowns; (void)seed; (void)nSeed; (void)sensitivity;
    (void)nSensitivity;
    return not_offered(instance, "fmi3GetAdjointDerivative", "provides no adjoint derivatives "
                       "(providesAdjointDerivatives=\"false\")");
}

/* ----------------------------------------------------------- clocks and configuration mode */

fmi3Status fmi3EnterConfigurationMode(fmi3Instance instance) {
    return not_offered(instance, "fmi3EnterConfigurationMode", "has no structural parameters");
}

fmi3Status fmi3ExitConfigurationMode(fmi3Instance instance) {
    return not_offered(instance, "fmi3ExitConfigurationMode", "has no structural parameters");
}

#define NO_CLOCKS "has no clocks (the controller samples at its fixed communication step, period)"

fmi3Status fmi3GetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                  size_t nValueReferences, fmi3Float64 intervals[], fmi3IntervalQualifier qualifiers[]) {
    (void)valueReferences; (void)nValueReferences; (void)intervals; (void)qualifiers;
    return not_offered(instance, "fmi3GetIntervalDecimal", NO_CLOCKS);
}

fmi3Status fmi3GetIntervalFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                   size_t nValueReferences, fmi3UInt64 counters[], fmi3UInt64 resolutions[],
                                   fmi3IntervalQualifier qualifiers[]) {
    (void)valueReferences; (void)nValueReferences; (void)counters; (void)resolutions; (void)qualifiers;
    return not_offered(instance, "fmi3GetIntervalFraction", NO_CLOCKS);
}

fmi3Status fmi3GetShiftDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                               size_t nValueReferences, fmi3Float64 shifts[]) {
    (void)valueReferences; (void)nValueReferences; (void)shifts;
    return not_offered(instance, "fmi3GetShiftDecimal", NO_CLOCKS);
}

fmi3Status fmi3GetShiftFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                size_t nValueReferences, fmi3UInt64 counters[], fmi3UInt64 resolutions[]) {
    (void)valueReferences; (void)nValueReferences; (void)counters; (void)resolutions;
    return not_offered(instance, "fmi3GetShiftFraction", NO_CLOCKS);
}

fmi3Status fmi3SetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                  size_t nValueReferences, const fmi3Float64 intervals[]) {
    (void)valueReferences; (void)nValueReferences; (void)intervals;
    return not_offered(instance, "fmi3SetIntervalDecimal", NO_CLOCKS);
}

fmi3Status fmi3SetIntervalFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                   size_t nValueReferences, const fmi3UInt64 counters[],
                                   const fmi3UInt64 resolutions[]) {
    (void)valueReferences; (void)nValueReferences; (void)counters; (void)resolutions;
    return not_offered(instance, "fmi3SetIntervalFraction", NO_CLOCKS);
}

fmi3Status fmi3SetShiftDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                               size_t nValueReferences, const fmi3Float64 shifts[]) {
    (void)valueReferences; (void)nValueReferences; (void)shifts;
    return not_offered(instance, "fmi3SetShiftDecimal", NO_CLOCKS);
}

fmi3Status fmi3SetShiftFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                size_t nValueReferences, const fmi3UInt64 counters[], const fmi3UInt64 resolutions[]) {
    (void)valueReferences; (void)nValueReferences; (void)counters; (void)resolutions;
    return not_offered(instance, "fmi3SetShiftFraction", NO_CLOCKS);
}

fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance instance) {
    return not_offered(instance, "fmi3EvaluateDiscreteStates", NO_CLOCKS);
}

fmi3Status fmi3ActivateModelPartition(fmi3Instance instance, fmi3ValueReference clockReference,
                                      fmi3Float64 activationTime) {
    (void)clockReference; (void)activationTime;
    return not_offered(instance, "fmi3ActivateModelPartition", "offers no scheduled execution");
}

/* No discrete states: an event is a boundary of the valid region (model_check_continuous_state), where
 * the run ends. */
fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean *discreteStatesNeedUpdate,
                                    fmi3Boolean *terminateSimulation, fmi3Boolean *nominalsOfContinuousStatesChanged,
                                    fmi3Boolean *valuesOfContinuousStatesChanged, fmi3Boolean *nextEventTimeDefined,
                                    fmi3Float64 *nextEventTime) {
    fmi2Status status = fmi2OK;
    INSTANCE;
    if (!allowed(m, "fmi3UpdateDiscreteStates", S(PHASE_EVENT_MODE))) return fmi3Error;
    if (discreteStatesNeedUpdate == NULL || terminateSimulation == NULL || nominalsOfContinuousStatesChanged == NULL ||
        valuesOfContinuousStatesChanged == NULL || nextEventTimeDefined == NULL || nextEventTime == NULL)
        RETURN(fail(m, "fmi3UpdateDiscreteStates: an output argument is NULL"));
#ifdef PUS6_MODEL_EXCHANGE
    status = model_check_continuous_state(m);
#endif
    *discreteStatesNeedUpdate = fmi3False;
    *terminateSimulation = status > fmi2Warning ? fmi3True : fmi3False;
    *nominalsOfContinuousStatesChanged = fmi3False;
    *valuesOfContinuousStatesChanged = fmi3False;
    *nextEventTimeDefined = fmi3False;
    *nextEventTime = 0.0;
#ifdef PUS6_MODEL_EXCHANGE
    RETURN(settle(m, status));
#else
    RETURN(status);
#endif
}

/* ------------------------------------------------------------------------- co-simulation */

fmi3Status fmi3EnterStepMode(fmi3Instance instance) {
    return not_offered(instance, "fmi3EnterStepMode", "has no event mode in co-simulation (hasEventMode=\"false\")");
}

fmi3Status fmi3GetOutputDerivatives(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                    size_t nValueReferences, const fmi3Int32 orders[], fmi3Float64 values[],
                                    size_t nValues) {
    (void)valueReferences; (void)nValueReferences; (void)orders; (void)values; (void)nValues;
    return not_offered(instance, "fmi3GetOutputDerivatives",
                       "provides no output derivatives (maxOutputDerivativeOrder=\"0\")");
}

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint, fmi3Float64 communicationStepSize,
                      fmi3Boolean noSetFMUStatePriorToCurrentPoint, fmi3Boolean *eventHandlingNeeded,
                      fmi3Boolean *terminateSimulation, fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime) {
    fmi2Status status;
    INSTANCE;
    (void)noSetFMUStatePriorToCurrentPoint;
    if (eventHandlingNeeded == NULL || terminateSimulation == NULL || earlyReturn == NULL || lastSuccessfulTime == NULL)
        RETURN(fail(m, "fmi3DoStep: an output argument is NULL"));
    status = checked_step(m, "fmi3DoStep", currentCommunicationPoint, communicationStepSize);
    *eventHandlingNeeded = fmi3False;
    *terminateSimulation = fmi3False;
    *earlyReturn = fmi3False;
    *lastSuccessfulTime = m->data.time;
    RETURN(status);
}

#ifdef PUS6_MODEL_EXCHANGE
/* ------------------------------------------------------------------------- Model Exchange */

fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance instance) {
    INSTANCE;
    if (!allowed(m, "fmi3EnterContinuousTimeMode", S(PHASE_EVENT_MODE))) return fmi3Error;
    m->phase = PHASE_CONTINUOUS_TIME;
    return fmi3OK;
}

fmi3Status fmi3CompletedIntegratorStep(fmi3Instance instance, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi3Boolean *enterEventMode, fmi3Boolean *terminateSimulation) {
    fmi2Status status;
    INSTANCE;
    (void)noSetFMUStatePriorToCurrentPoint;
    if (!allowed(m, "fmi3CompletedIntegratorStep", S(PHASE_CONTINUOUS_TIME))) return fmi3Error;
    if (enterEventMode == NULL || terminateSimulation == NULL)
        RETURN(fail(m, "fmi3CompletedIntegratorStep: enterEventMode or terminateSimulation is NULL"));
    status = model_check_continuous_state(m);  /* a host without event indicators stops after the step */
    *enterEventMode = fmi3False;
    *terminateSimulation = status > fmi2Warning ? fmi3True : fmi3False;
    RETURN(settle(m, status));
}

fmi3Status fmi3SetTime(fmi3Instance instance, fmi3Float64 time) {
    INSTANCE;
    RETURN(me_set_time(m, "fmi3SetTime", time));
}

fmi3Status fmi3SetContinuousStates(fmi3Instance instance, const fmi3Float64 continuousStates[],
                                   size_t nContinuousStates) {
    INSTANCE;
    RETURN(me_set_states(m, "fmi3SetContinuousStates", continuousStates, nContinuousStates));
}

fmi3Status fmi3GetContinuousStates(fmi3Instance instance, fmi3Float64 continuousStates[], size_t nContinuousStates) {
    INSTANCE;
    RETURN(me_get_states(m, "fmi3GetContinuousStates", continuousStates, nContinuousStates));
}

fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance instance, fmi3Float64 nominals[], size_t nContinuousStates) {
    INSTANCE;
    RETURN(me_nominals(m, "fmi3GetNominalsOfContinuousStates", nominals, nContinuousStates));
}

fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance instance, fmi3Float64 derivatives[],
                                             size_t nContinuousStates) {
    INSTANCE;
    RETURN(me_derivatives(m, "fmi3GetContinuousStateDerivatives", derivatives, nContinuousStates));
}

fmi3Status fmi3GetEventIndicators(fmi3Instance instance, fmi3Float64 eventIndicators[], size_t nEventIndicators) {
    INSTANCE;
    RETURN(me_event_indicators(m, "fmi3GetEventIndicators", eventIndicators, nEventIndicators));
}

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t *nEventIndicators) {
    INSTANCE;
    if (nEventIndicators == NULL) RETURN(fail(m, "fmi3GetNumberOfEventIndicators: nEventIndicators is NULL"));
    *nEventIndicators = PUS6_N_EVENT_INDICATORS;
    return fmi3OK;
}

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t *nContinuousStates) {
    INSTANCE;
    if (nContinuousStates == NULL) RETURN(fail(m, "fmi3GetNumberOfContinuousStates: nContinuousStates is NULL"));
    *nContinuousStates = PUS6_N_STATES;
    return fmi3OK;
}
#else
/* Co-simulation only: the Model Exchange functions exist (hosts load every FMI 3.0 function) and refuse. */
#define NO_ME "offers co-simulation only (no <ModelExchange>)"

fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance instance) {
    return not_offered(instance, "fmi3EnterContinuousTimeMode", NO_ME);
}

fmi3Status fmi3CompletedIntegratorStep(fmi3Instance instance, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi3Boolean *enterEventMode, fmi3Boolean *terminateSimulation) {
    (void)noSetFMUStatePriorToCurrentPoint; (void)enterEventMode; (void)terminateSimulation;
    return not_offered(instance, "fmi3CompletedIntegratorStep", NO_ME);
}

fmi3Status fmi3SetTime(fmi3Instance instance, fmi3Float64 time) {
    (void)time;
    return not_offered(instance, "fmi3SetTime", NO_ME);
}

#define NO_ME_ARRAY(name, qualifier)                                                                           \
    fmi3Status name(fmi3Instance instance, qualifier fmi3Float64 values[], size_t n) {                          \
        (void)values; (void)n;                                                                                 \
        return not_offered(instance, #name, NO_ME);                                                            \
    }
NO_ME_ARRAY(fmi3SetContinuousStates, const)
NO_ME_ARRAY(fmi3GetContinuousStates, )
NO_ME_ARRAY(fmi3GetNominalsOfContinuousStates, )
NO_ME_ARRAY(fmi3GetContinuousStateDerivatives, )
NO_ME_ARRAY(fmi3GetEventIndicators, )

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t *nEventIndicators) {
    (void)nEventIndicators;
    return not_offered(instance, "fmi3GetNumberOfEventIndicators", NO_ME);
}

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t *nContinuousStates) {
    (void)nContinuousStates;
    return not_offered(instance, "fmi3GetNumberOfContinuousStates", NO_ME);
}
#endif
