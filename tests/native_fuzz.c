/*
 * native_fuzz.c -- a seeded fuzzer of pus6's native FMUs (tests/test_fmu_fuzz.py): random sequences
 * of FMI 2.0 co-simulation calls, legal and illegal, with random values, value references, FMU
 * states and byte strings, checked against the rules of the layer (fmu_src/native/fmi2_layer.c).
 *
 *   native_fuzz LIB.so DESC SEED FIRST COUNT TIMEOUT [FOREIGN.so FOREIGN_DESC]
 *
 * runs the sequences FIRST .. FIRST+COUNT-1 of SEED on the FMU binary LIB.so, described by the text
 * file DESC (written by the test: identifier, GUID, variables, plausible values, the state layout);
 * FOREIGN.so is another FMU whose states and bytes are handed to this one. Each sequence is
 * reproducible from (SEED, its number) alone. Before a sequence "seq N calls ..." (the counts so
 * far) is printed, so a crash is located and the counts before it are kept; a sequence still running after TIMEOUT s prints "HANG seq N" and exits with 3. A call
 * whose answer breaks the rules prints "VIOLATION ..." (with the sequence, call number, and the
 * FMU's last error message). The last line is "sequences S calls C errors E illegal I steps T
 * violations V" (T: the steps that succeeded).
 *
 * What is checked, for every call (a shadow of each instance's FMI state, time, `initialised` and
 * max_step is kept): a call the state machine does not allow, a bad value reference, a NaN/inf
 * value, a variable that cannot be set, a NULL pointer, a step that is not finite, not positive, not
 * at the instance's time or beyond the substep bound, an FMU state that is not this instance's (of
 * another FMU, another instance, freed, forged in memory, scribbled over) and bytes that are not a
 * serialised state of this FMU (truncated, padded, of another FMU, random, a header field changed)
 * must be answered with fmi2Error and an error message through the logger, and a refused state or
 * step must leave every variable as it was; legal calls must give the statuses the standard and
 * the layer document (fmi2OK for a get, a set, a state of this instance, ...). A state whose
 * contents (not header) were changed may be accepted or refused, but must never crash the FMU.
 */
#define _POSIX_C_SOURCE 200809L /* alarm, write, _exit */
#include <dlfcn.h>
#include <math.h>
#include <signal.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "fmi2Functions.h"

#define MAX_VARS 1024
#define MAX_HINTS 8
#define MAX_FIELDS 64
#define MAX_INSTANCES 3
#define MAX_HANDLES 16
#define MAX_BLOBS 8
#define ANY -1

enum { INSTANTIATED, INITIALIZATION, STEP_COMPLETE, STEP_FAILED, TERMINATED, ERROR_STATE };
#define BIT(p) (1u << (p))
#define GET_PHASES (BIT(INITIALIZATION) | BIT(STEP_COMPLETE) | BIT(STEP_FAILED) | BIT(TERMINATED) | BIT(ERROR_STATE))
#define SET_PHASES (BIT(INSTANTIATED) | BIT(INITIALIZATION) | BIT(STEP_COMPLETE))
#define STATUS_PHASES (BIT(STEP_COMPLETE) | BIT(STEP_FAILED) | BIT(TERMINATED))

/* ---------------------------------------------------------------------------- the FMU */
typedef struct {
    unsigned vr;
    char type, causality, variability; /* R/I; p(arameter) i(nput) o(utput) l(ocal) c(alculated); c f t d n */
    double start;
    int n_hints;
    double hints[MAX_HINTS];
} Var;

typedef struct {
    char identifier[128], guid[128];
    int model_exchange;  /* 1 if the FMU offers Model Exchange too: then only a type that is neither is wrong */
    int n_vars, n_steps, max_step_vr, n_int_fields, n_double_fields;
    Var vars[MAX_VARS];
    double steps[16];
    long max_substeps;
    size_t state_size, header_size, off_time, off_initialised, off_real, off_integer;
    size_t int_fields[MAX_FIELDS], double_fields[MAX_FIELDS];
    unsigned real_vrs[MAX_VARS], int_vrs[MAX_VARS];
    int n_reals, n_ints;
} Desc;

typedef struct {
    fmi2InstantiateTYPE *instantiate;
    fmi2FreeInstanceTYPE *free_instance;
    fmi2SetDebugLoggingTYPE *set_debug_logging;
    fmi2SetupExperimentTYPE *setup_experiment;
    fmi2EnterInitializationModeTYPE *enter_initialization;
    fmi2ExitInitializationModeTYPE *exit_initialization;
    fmi2TerminateTYPE *terminate;
    fmi2ResetTYPE *reset;
    fmi2GetRealTYPE *get_real;
    fmi2GetIntegerTYPE *get_integer;
    fmi2GetBooleanTYPE *get_boolean;
    fmi2GetStringTYPE *get_string;
    fmi2SetRealTYPE *set_real;
    fmi2SetIntegerTYPE *set_integer;
    fmi2SetBooleanTYPE *set_boolean;
    fmi2SetStringTYPE *set_string;
    fmi2GetFMUstateTYPE *get_state;
    fmi2SetFMUstateTYPE *set_state;
    fmi2FreeFMUstateTYPE *free_state;
    fmi2SerializedFMUstateSizeTYPE *serialized_size;
    fmi2SerializeFMUstateTYPE *serialize;
    fmi2DeSerializeFMUstateTYPE *deserialize;
    fmi2GetDirectionalDerivativeTYPE *directional_derivative;
    fmi2SetRealInputDerivativesTYPE *set_input_derivatives;
    fmi2GetRealOutputDerivativesTYPE *get_output_derivatives;
    fmi2DoStepTYPE *do_step;
    fmi2CancelStepTYPE *cancel_step;
    fmi2GetStatusTYPE *get_status;
    fmi2GetRealStatusTYPE *get_real_status;
    fmi2GetIntegerStatusTYPE *get_integer_status;
    fmi2GetBooleanStatusTYPE *get_boolean_status;
    fmi2GetStringStatusTYPE *get_string_status;
} Api;

typedef struct {
    void *lib;
    Api api;
    Desc desc;
} Fmu;

/* ---------------------------------------------------------------------------- one sequence */
typedef struct {
    fmi2Component c;
    int phase, initialised;
    double time, max_step;
} Shadow;

typedef struct {
    fmi2FMUstate s;
    int owner, alive, header_scribbled, data_scribbled;
} Handle;

typedef struct {
    fmi2Byte *bytes;
    size_t size;
    int suspect; /* serialised from a state whose contents the host wrote over */
} Blob;

typedef struct {
    uint64_t rng;
    Fmu *fmu, *foreign;
    Shadow inst[MAX_INSTANCES];
    int n_inst;
    Handle handles[MAX_HANDLES];
    int n_handles;
    Blob own[MAX_BLOBS]; /* exact serialisations of this FMU's states */
    int n_own;
    Blob foreign_bytes;
    fmi2FMUstate foreign_state; /* a state of the foreign FMU's instance */
    fmi2Component foreign_c;
    unsigned char *forged;       /* a heap block that looks like a state (valid header) but was never handed out */
    long sequence, call;
    int benign;
} Ctx;

static long total_calls, total_errors, total_illegal, total_violations, total_sequences, total_steps;
static int log_errors;
static char last_error[512];
static volatile long current_sequence;

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...) {
    va_list args;
    (void)env;
    (void)name;
    (void)category;
    va_start(args, message);
    if (status >= fmi2Error) {
        log_errors++;
        vsnprintf(last_error, sizeof last_error, message, args);
    }
    va_end(args);
}

static const fmi2CallbackFunctions CALLBACKS = {logger, calloc, free, NULL, NULL};

/* ---------------------------------------------------------------------------- random values */
static uint64_t next(Ctx *x) { /* splitmix64 */
    uint64_t z = (x->rng += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
}

static int below(Ctx *x, int n) { return n <= 0 ? 0 : (int)(next(x) % (uint64_t)n); }
static int chance(Ctx *x, double p) { return (double)(next(x) >> 11) * 0x1.0p-53 < p; }
static double uniform(Ctx *x) { return (double)(next(x) >> 11) * 0x1.0p-53; }

static double special_double(Ctx *x) {
    static const double values[] = {NAN, INFINITY, -INFINITY, 0.0, -0.0, -1.0, 1e300, -1e300, 1e-300, 5e-324,
                                    1.7976931348623157e308, 1e15, 1e20, -1e-3, 2.0, 1e6};
    return values[below(x, (int)(sizeof values / sizeof values[0]))];
}

static int special_int(Ctx *x) {
    static const int values[] = {0, 1, -1, 2, 3, 5, 7, 100, 101, 1000, -1000, 2147483647, -2147483647 - 1};
    return values[below(x, (int)(sizeof values / sizeof values[0]))];
}

static const Var *random_var(Ctx *x, char type) {
    const Desc *d = &x->fmu->desc;
    int n = type == 'R' ? d->n_reals : d->n_ints;
    unsigned vr = n ? (type == 'R' ? d->real_vrs : d->int_vrs)[below(x, n)] : 0;
    return n ? &d->vars[vr] : NULL;
}

/* A value for variable v: mostly plausible (a hint or the start, a little off), sometimes special. */
static double value_for(Ctx *x, const Var *v) {
    double base = v->n_hints ? v->hints[below(x, v->n_hints)] : v->start;
    if (!x->benign && chance(x, 0.25)) return v->type == 'R' ? special_double(x) : (double)special_int(x);
    if (v->type == 'I') return chance(x, 0.9) ? base : base + below(x, 5) - 2;
    return chance(x, 0.7) ? base : base * (1.0 + 1e-3 * (uniform(x) - 0.5)) + 1e-6 * (uniform(x) - 0.5);
}

static int settable(const Var *v, int phase) {
    if (v->causality == 'i') return 1;
    if (v->causality == 'p' && v->variability == 't') return 1;
    if (v->causality == 'p' && v->variability == 'f') return phase == INSTANTIATED || phase == INITIALIZATION;
    return 0;
}

/* ---------------------------------------------------------------------------- the oracle */
static void violation(Ctx *x, const char *function, const char *fmt, ...) {
    va_list args;
    total_violations++;
    printf("VIOLATION seq=%ld call=%ld %s: ", x->sequence, x->call, function);
    va_start(args, fmt);
    vprintf(fmt, args);
    va_end(args);
    printf(" | last error: %s\n", last_error);
    fflush(stdout);
}

static void begin(Ctx *x) {
    log_errors = 0;
    last_error[0] = '\0';
    x->call++;
    total_calls++;
}

/* Check a status against the expected one (ANY: whatever the model decides); an expected fmi2Error
 * must come with an error message when the instance exists. */
static fmi2Status expect(Ctx *x, const char *function, fmi2Status got, int want, int has_logger) {
    if (got == fmi2Error) total_errors++;
    if (want == fmi2Error) total_illegal++;
    if (want != ANY && (int)got != want) violation(x, function, "status %d, expected %d", (int)got, want);
    else if (want == fmi2Error && has_logger && log_errors == 0) violation(x, function, "fmi2Error without a message");
    if (got > fmi2Error) violation(x, function, "status %d (fatal or pending)", (int)got);
    return got;
}

/* The phase after a call: a call the state machine refuses changes nothing, other errors lead to
 * the error state. */
static void after(Shadow *s, fmi2Status got, int refused_by_phase) {
    if (got == fmi2Error && !refused_by_phase) s->phase = ERROR_STATE;
}

/* Every Real and Integer variable, for "a refused call changes nothing"; 0 if the phase allows no get. */
typedef struct {
    int taken;
    double reals[MAX_VARS];
    int ints[MAX_VARS];
} Snapshot;

static void snapshot(Ctx *x, Shadow *s, Snapshot *snap) {
    const Desc *d = &x->fmu->desc;
    snap->taken = 0;
    if (!(GET_PHASES & BIT(s->phase))) return;
    begin(x);
    if (expect(x, "fmi2GetReal(snapshot)", x->fmu->api.get_real(s->c, d->real_vrs, (size_t)d->n_reals, snap->reals),
               fmi2OK, 1) != fmi2OK) return;
    begin(x);
    if (expect(x, "fmi2GetInteger(snapshot)", x->fmu->api.get_integer(s->c, d->int_vrs, (size_t)d->n_ints, snap->ints),
               fmi2OK, 1) != fmi2OK) return;
    snap->taken = 1;
}

static void unchanged(Ctx *x, Shadow *s, const Snapshot *before, const char *function) {
    Snapshot now;
    const Desc *d = &x->fmu->desc;
    if (!before->taken) return;
    snapshot(x, s, &now);
    if (!now.taken) return;
    if (memcmp(before->reals, now.reals, sizeof(double) * (size_t)d->n_reals) != 0 ||
        memcmp(before->ints, now.ints, sizeof(int) * (size_t)d->n_ints) != 0)
        violation(x, function, "refused, but the instance's variables changed");
}

/* ---------------------------------------------------------------------------- set-up calls */
static void call_setup(Ctx *x, Shadow *s) {
    double start = x->benign || chance(x, 0.7) ? 0.0 : chance(x, 0.5) ? special_double(x) : uniform(x) * 10.0;
    int stop_defined = chance(x, 0.3);
    double stop = chance(x, 0.5) ? start + 10.0 : special_double(x);
    int want;
    if (s->phase != INSTANTIATED) want = fmi2Error;
    else if (!isfinite(start) || (stop_defined && !(stop >= start))) want = fmi2Error;
    else want = fmi2OK;
    begin(x);
    fmi2Status got = expect(x, "fmi2SetupExperiment",
                            x->fmu->api.setup_experiment(s->c, chance(x, 0.5), 1e-6, start, stop_defined, stop), want, 1);
    after(s, got, s->phase != INSTANTIATED);
    if (got == fmi2OK) s->time = start;
}

static void call_enter(Ctx *x, Shadow *s) {
    int allowed = s->phase == INSTANTIATED;
    begin(x);
    fmi2Status got = expect(x, "fmi2EnterInitializationMode", x->fmu->api.enter_initialization(s->c),
                            allowed ? fmi2OK : fmi2Error, 1);
    if (got == fmi2OK) s->phase = INITIALIZATION;
}

static void call_exit(Ctx *x, Shadow *s) {
    int allowed = s->phase == INITIALIZATION;
    begin(x);
    fmi2Status got = expect(x, "fmi2ExitInitializationMode", x->fmu->api.exit_initialization(s->c),
                            allowed ? ANY : fmi2Error, 1);
    if (!allowed) return;
    if (got <= fmi2Warning) {
        s->phase = STEP_COMPLETE;
        s->initialised = 1;
    } else {
        if (got != fmi2Error) violation(x, "fmi2ExitInitializationMode", "status %d", (int)got);
        s->phase = ERROR_STATE;
        s->initialised = 0;
    }
}

static void call_terminate(Ctx *x, Shadow *s) {
    int allowed = s->phase == STEP_COMPLETE || s->phase == STEP_FAILED;
    begin(x);
    if (expect(x, "fmi2Terminate", x->fmu->api.terminate(s->c), allowed ? fmi2OK : fmi2Error, 1) == fmi2OK)
        s->phase = TERMINATED;
}

static void reset_shadow(Ctx *x, Shadow *s) {
    s->phase = INSTANTIATED;
    s->initialised = 0;
    s->time = 0.0;
    s->max_step = x->fmu->desc.max_step_vr >= 0 ? x->fmu->desc.vars[x->fmu->desc.max_step_vr].start : 0.0;
}

static void call_reset(Ctx *x, Shadow *s) {
    begin(x);
    expect(x, "fmi2Reset", x->fmu->api.reset(s->c), fmi2OK, 1);
    reset_shadow(x, s);
}

static void call_logging(Ctx *x, Shadow *s) {
    static const char *const good[] = {"logStatusError", "logAll", "logStatusWarning"};
    const char *bad[] = {"logStatusError", "noSuchCategory"};
    int which = below(x, 4);
    size_t n = which == 0 ? 0 : which == 1 ? 3 : 2;
    const fmi2String *categories = which == 1 ? good : which == 2 ? bad : NULL;
    begin(x);
    expect(x, "fmi2SetDebugLogging", x->fmu->api.set_debug_logging(s->c, chance(x, 0.5), n, categories),
           which >= 2 ? fmi2Error : fmi2OK, 1);
}

/* ---------------------------------------------------------------------------- get and set */
/* Value references for a get or set of `type`: mostly right, sometimes of the other type, out of
 * range, or none. Returns the count; *bad tells whether any reference is wrong. */
static size_t pick_references(Ctx *x, char type, fmi2ValueReference *vr, int *bad) {
    const Desc *d = &x->fmu->desc;
    size_t n = (size_t)(1 + below(x, chance(x, 0.2) ? 40 : 6)), i;
    *bad = 0;
    for (i = 0; i < n; i++) {
        const Var *v = random_var(x, type);
        if (!x->benign && chance(x, 0.05)) {
            static const unsigned far[] = {0xFFFFFFFFu, 0x80000000u, 100000u};
            vr[i] = chance(x, 0.5) ? (unsigned)d->n_vars + (unsigned)below(x, 3) : far[below(x, 3)];
            *bad = 1;
        } else if (!x->benign && chance(x, 0.05)) {
            const Var *w = random_var(x, type == 'R' ? 'I' : 'R');
            if (w == NULL) continue;
            vr[i] = w->vr;
            *bad = 1;
        } else if (v != NULL) {
            vr[i] = v->vr;
        } else {
            vr[i] = (unsigned)d->n_vars;
            *bad = 1;
        }
    }
    return n;
}

static void call_get(Ctx *x, Shadow *s, char type) {
    fmi2ValueReference vr[64];
    double reals[64];
    int ints[64], bad, null_vr = !x->benign && chance(x, 0.03), null_value = !x->benign && chance(x, 0.03);
    size_t n = chance(x, 0.05) ? 0 : pick_references(x, type, vr, &bad);
    int allowed = (GET_PHASES & BIT(s->phase)) != 0, want;
    fmi2Status got;
    if (n == 0) bad = 0;
    want = !allowed || (n > 0 && (bad || null_vr || null_value)) ? fmi2Error : fmi2OK;
    begin(x);
    if (type == 'R')
        got = x->fmu->api.get_real(s->c, null_vr ? NULL : vr, n, null_value ? NULL : reals);
    else
        got = x->fmu->api.get_integer(s->c, null_vr ? NULL : vr, n, null_value ? NULL : ints);
    expect(x, type == 'R' ? "fmi2GetReal" : "fmi2GetInteger", got, want, 1);
    after(s, got, !allowed);
}

static void call_set(Ctx *x, Shadow *s, char type) {
    const Desc *d = &x->fmu->desc;
    fmi2ValueReference vr[64];
    double reals[64];
    int ints[64], bad, null_vr = !x->benign && chance(x, 0.03), i;
    size_t n = chance(x, 0.05) ? 0 : pick_references(x, type, vr, &bad);
    int allowed = (SET_PHASES & BIT(s->phase)) != 0, want;
    fmi2Status got;
    if (n == 0) bad = 0;
    for (i = 0; i < (int)n; i++) {
        const Var *v = vr[i] < (unsigned)d->n_vars ? &d->vars[vr[i]] : NULL;
        double value = v ? value_for(x, v) : 1.0;
        reals[i] = value;
        ints[i] = isfinite(value) && fabs(value) < 2147483647.0 ? (int)value : 0;
        if (v != NULL && !bad && (!settable(v, s->phase) || (type == 'R' && !isfinite(value)))) bad = 1;
    }
    want = !allowed || (n > 0 && (bad || null_vr)) ? fmi2Error : fmi2OK;
    begin(x);
    if (type == 'R') got = x->fmu->api.set_real(s->c, null_vr ? NULL : vr, n, reals);
    else got = x->fmu->api.set_integer(s->c, null_vr ? NULL : vr, n, ints);
    expect(x, type == 'R' ? "fmi2SetReal" : "fmi2SetInteger", got, want, 1);
    after(s, got, !allowed);
    for (i = 0; got == fmi2OK && i < (int)n; i++)
        if ((int)vr[i] == d->max_step_vr) s->max_step = reals[i];
}

/* Every variable of `type` with plausible values (hints), set in one call as a host would: those
 * the phase allows, each at one of its hints (a little off for a Real). */
static void call_set_hinted(Ctx *x, Shadow *s, char type) {
    const Desc *d = &x->fmu->desc;
    fmi2ValueReference vr[MAX_VARS];
    double reals[MAX_VARS];
    int ints[MAX_VARS], i, n = 0, finite = 1, allowed = (SET_PHASES & BIT(s->phase)) != 0;
    fmi2Status got;
    for (i = 0; i < d->n_vars; i++) {
        const Var *v = &d->vars[i];
        if (v->type != type || v->n_hints == 0 || !settable(v, s->phase) || chance(x, 0.02)) continue;
        vr[n] = v->vr;
        reals[n] = value_for(x, v);
        ints[n] = isfinite(reals[n]) && fabs(reals[n]) < 2147483647.0 ? (int)reals[n] : 0;
        finite = finite && isfinite(reals[n]);
        n++;
    }
    begin(x);
    got = type == 'R' ? x->fmu->api.set_real(s->c, vr, (size_t)n, reals)
                      : x->fmu->api.set_integer(s->c, vr, (size_t)n, ints);
    expect(x, "fmi2SetReal/Integer(hints)", got, allowed && (finite || type == 'I') ? fmi2OK : fmi2Error, 1);
    after(s, got, !allowed);
    for (i = 0; got == fmi2OK && i < n; i++)
        if ((int)vr[i] == d->max_step_vr) s->max_step = reals[i];
}

/* Boolean and String: the FMUs have none, so any reference is an error. */
static void call_no_such_type(Ctx *x, Shadow *s) {
    fmi2ValueReference vr[2] = {(unsigned)below(x, x->fmu->desc.n_vars + 2), 0};
    fmi2Boolean booleans[2];
    fmi2String strings[2] = {"a", "b"};
    size_t n = (size_t)below(x, 3);
    int which = below(x, 4), get = which < 2, allowed = ((get ? GET_PHASES : SET_PHASES) & BIT(s->phase)) != 0;
    fmi2Status got;
    begin(x);
    switch (which) {
    case 0: got = x->fmu->api.get_boolean(s->c, vr, n, booleans); break;
    case 1: got = x->fmu->api.get_string(s->c, vr, n, strings); break;
    case 2: got = x->fmu->api.set_boolean(s->c, vr, n, booleans); break;
    default: got = x->fmu->api.set_string(s->c, vr, n, strings); break;
    }
    expect(x, "fmi2Get/SetBoolean/String", got, allowed && n == 0 ? fmi2OK : fmi2Error, 1);
    after(s, got, !allowed);
}

static void call_unsupported(Ctx *x, Shadow *s) {
    fmi2ValueReference vr[1] = {0};
    fmi2Integer order[1] = {1};
    fmi2Real value[1] = {0.0};
    fmi2Status got;
    begin(x);
    switch (below(x, 4)) {
    case 0: got = x->fmu->api.directional_derivative(s->c, vr, 1, vr, 1, value, value); break;
    case 1: got = x->fmu->api.set_input_derivatives(s->c, vr, 1, order, value); break;
    case 2: got = x->fmu->api.get_output_derivatives(s->c, vr, 1, order, value); break;
    default: got = x->fmu->api.cancel_step(s->c); break;
    }
    expect(x, "unsupported function", got, fmi2Error, 1);
}

static void call_status(Ctx *x, Shadow *s) {
    fmi2Status status_value;
    fmi2Real real_value;
    fmi2Integer int_value;
    fmi2Boolean bool_value;
    fmi2String string_value;
    fmi2StatusKind kind = (fmi2StatusKind)below(x, 4);
    int allowed = (STATUS_PHASES & BIT(s->phase)) != 0, which = below(x, 5), want = fmi2Discard;
    fmi2Status got;
    begin(x);
    switch (which) {
    case 0: got = x->fmu->api.get_status(s->c, kind, &status_value); break;
    case 1:
        got = x->fmu->api.get_real_status(s->c, kind, &real_value);
        if (kind == fmi2LastSuccessfulTime) want = fmi2OK;
        break;
    case 2: got = x->fmu->api.get_integer_status(s->c, kind, &int_value); break;
    case 3:
        got = x->fmu->api.get_boolean_status(s->c, kind, &bool_value);
        if (kind == fmi2Terminated) want = fmi2OK;
        break;
    default: got = x->fmu->api.get_string_status(s->c, kind, &string_value); break;
    }
    expect(x, "fmi2Get*Status", got, allowed ? want : fmi2Error, 1);
    if (allowed && which == 1 && got == fmi2OK && real_value != s->time)
        violation(x, "fmi2GetRealStatus", "last successful time %.17g, the instance is at %.17g", real_value, s->time);
}

/* ---------------------------------------------------------------------------- stepping */
static void call_step(Ctx *x, Shadow *s) {
    const Desc *d = &x->fmu->desc;
    double h = d->n_steps ? d->steps[below(x, d->n_steps)] : 1e-3, t = s->time;
    int allowed = s->phase == STEP_COMPLETE, want = ANY, legal;
    Snapshot before;
    fmi2Status got;
    if (chance(x, x->benign ? 0.05 : 0.3)) h = chance(x, 0.2) ? -h : special_double(x);
    if (chance(x, x->benign ? 0.02 : 0.1)) t = chance(x, 0.5) ? t + 1.0 : special_double(x);
    else if (chance(x, 0.1)) t = t * (1.0 + 1e-12);
    legal = isfinite(t) && isfinite(h) && h > 0 && isfinite(t + h) && !(fabs(t - s->time) > 1e-9 * fmax(1.0, fabs(t)));
    if (!allowed || !legal) want = fmi2Error;
    else if (d->max_step_vr >= 0 && !(h / s->max_step - 1e-9 <= (double)d->max_substeps)) want = fmi2Error;
    if (allowed && chance(x, 0.3)) snapshot(x, s, &before);
    else before.taken = 0;
    begin(x);
    got = expect(x, "fmi2DoStep", x->fmu->api.do_step(s->c, t, h, chance(x, 0.5)), want, 1);
    if (!allowed) return;
    if (got <= fmi2Warning) {
        s->time = t + h;
        total_steps++;
        return;
    }
    s->phase = got == fmi2Discard ? STEP_FAILED : ERROR_STATE;
    unchanged(x, s, &before, "fmi2DoStep");
}

/* ---------------------------------------------------------------------------- FMU states */
static Handle *find_handle(Ctx *x, fmi2FMUstate s) {
    int i;
    for (i = 0; i < x->n_handles; i++)
        if (x->handles[i].alive && x->handles[i].s == s) return &x->handles[i];
    return NULL;
}

/* A state pointer to hand to instance `owner`, and whether it is one of its own live ones. */
static fmi2FMUstate pick_state(Ctx *x, int owner, int *own, Handle **handle) {
    int i, tries;
    *own = 0;
    *handle = NULL;
    for (tries = 0; tries < 4 && x->n_handles > 0; tries++) {
        Handle *h = &x->handles[below(x, x->n_handles)];
        if (!h->alive && find_handle(x, h->s) != NULL) continue; /* its address was reused */
        if (x->benign && (!h->alive || h->owner != owner)) continue;
        *own = h->alive && h->owner == owner;
        *handle = *own ? h : NULL;
        return h->s;
    }
    if (x->benign || chance(x, 0.3)) {
        for (i = 0; i < x->n_handles; i++)
            if (x->handles[i].alive && x->handles[i].owner == owner) {
                *own = 1;
                *handle = &x->handles[i];
                return x->handles[i].s;
            }
    }
    switch (below(x, 4)) {
    case 0: return NULL;
    case 1: return x->foreign_state;
    case 2: /* a copy of a real state (valid header) at an address never handed out */
        if (x->n_own) memcpy(x->forged, x->own[0].bytes, x->own[0].size);
        return x->forged;
    default: return (fmi2FMUstate)last_error; /* any other readable memory */
    }
}

/* The instance after it took the state at `memory` (laid out as a serialised state). */
static void restore_shadow(Ctx *x, Shadow *s, const unsigned char *memory) {
    const Desc *d = &x->fmu->desc;
    memcpy(&s->initialised, memory + d->off_initialised, sizeof s->initialised);
    memcpy(&s->time, memory + d->off_time, sizeof s->time);
    if (d->max_step_vr >= 0) memcpy(&s->max_step, memory + d->off_real + 8 * (size_t)d->max_step_vr, sizeof(double));
    s->phase = s->initialised ? STEP_COMPLETE : INSTANTIATED;
}

static Handle *new_handle(Ctx *x, fmi2FMUstate state, int owner) {
    Handle *h;
    int i;
    for (i = 0; i < x->n_handles; i++)
        if (!x->handles[i].alive) break;
    if (i == MAX_HANDLES) return NULL;
    if (i == x->n_handles) x->n_handles++;
    h = &x->handles[i];
    memset(h, 0, sizeof *h);
    h->s = state;
    h->owner = owner;
    h->alive = 1;
    return h;
}

static void call_get_state(Ctx *x, int k) {
    Shadow *s = &x->inst[k];
    int own = 0, full = x->n_handles >= MAX_HANDLES && find_handle(x, NULL) == NULL;
    Handle *handle = NULL;
    fmi2FMUstate state = NULL;
    int want = fmi2OK, null_pointer = !x->benign && chance(x, 0.03);
    fmi2Status got;
    if (chance(x, 0.3) || full) {
        state = pick_state(x, k, &own, &handle);
        if (state != NULL && (!own || handle->header_scribbled)) want = fmi2Error;
        if (state == NULL && full) return;
    }
    if (null_pointer) want = fmi2Error;
    begin(x);
    got = expect(x, "fmi2GetFMUstate", x->fmu->api.get_state(s->c, null_pointer ? NULL : &state), want, 1);
    after(s, got, 0);
    if (got != fmi2OK) return;
    if (handle == NULL && new_handle(x, state, k) == NULL) violation(x, "fmi2GetFMUstate", "no room for a state");
    if (handle != NULL) handle->data_scribbled = 0;
}

static void call_set_state(Ctx *x, int k) {
    Shadow *s = &x->inst[k];
    int own;
    Handle *handle;
    fmi2FMUstate state = pick_state(x, k, &own, &handle);
    int want = !own || handle->header_scribbled ? fmi2Error : handle->data_scribbled ? ANY : fmi2OK;
    Snapshot before;
    fmi2Status got;
    snapshot(x, s, &before);
    begin(x);
    got = expect(x, "fmi2SetFMUstate", x->fmu->api.set_state(s->c, state), want, 1);
    if (got == fmi2OK) restore_shadow(x, s, (const unsigned char *)state);
    if (got == fmi2Error) {
        after(s, got, 0);
        unchanged(x, s, &before, "fmi2SetFMUstate");
    }
}

static void call_free_state(Ctx *x, int k) {
    Shadow *s = &x->inst[k];
    int own, null_pointer = chance(x, 0.05);
    Handle *handle;
    fmi2FMUstate state = pick_state(x, k, &own, &handle);
    fmi2Status got;
    begin(x);
    got = x->fmu->api.free_state(s->c, null_pointer ? NULL : &state);
    expect(x, "fmi2FreeFMUstate", got, null_pointer || state == NULL || own ? fmi2OK : fmi2Error, 1);
    after(s, got, 0);
    if (got == fmi2OK && own && !null_pointer) {
        handle->alive = 0;
        if (state != NULL) violation(x, "fmi2FreeFMUstate", "did not set the state to NULL");
    }
}

static void keep_blob(Ctx *x, const fmi2Byte *bytes, size_t size, int suspect) {
    Blob *b = &x->own[x->n_own < MAX_BLOBS ? x->n_own++ : below(x, MAX_BLOBS)];
    free(b->bytes);
    b->bytes = (fmi2Byte *)malloc(size);
    memcpy(b->bytes, bytes, size);
    b->size = size;
    b->suspect = suspect;
}

static void call_serialize(Ctx *x, int k) {
    Shadow *s = &x->inst[k];
    const Desc *d = &x->fmu->desc;
    int own, valid, which = below(x, 5);
    Handle *handle;
    fmi2FMUstate state = pick_state(x, k, &own, &handle);
    size_t size = 0, length = which == 0 ? d->state_size - 1 : which == 1 ? d->state_size + 16 : d->state_size;
    fmi2Byte *buffer = (fmi2Byte *)malloc(d->state_size + 16);
    fmi2Status got;
    valid = own && !handle->header_scribbled;
    begin(x);
    got = expect(x, "fmi2SerializedFMUstateSize", x->fmu->api.serialized_size(s->c, state, &size),
                 valid ? fmi2OK : fmi2Error, 1);
    after(s, got, 0);
    if (got == fmi2OK && size != d->state_size)
        violation(x, "fmi2SerializedFMUstateSize", "%lu bytes, expected %lu", (unsigned long)size,
                  (unsigned long)d->state_size);
    begin(x);
    got = x->fmu->api.serialize(s->c, state, which == 4 ? NULL : buffer, length);
    expect(x, "fmi2SerializeFMUstate", got, valid && which != 0 && which != 4 ? fmi2OK : fmi2Error, 1);
    after(s, got, 0);
    if (got == fmi2OK) keep_blob(x, buffer, d->state_size, handle->data_scribbled);
    free(buffer);
}

/* Bytes to deserialise and whether they must be refused (1), must be accepted (0) or may be either
 * (ANY: the contents of a valid state changed). The caller frees *bytes. */
static int pick_bytes(Ctx *x, fmi2Byte **bytes, size_t *size) {
    const Desc *d = &x->fmu->desc;
    const Blob *b = x->n_own ? &x->own[below(x, x->n_own)] : NULL;
    int which = x->benign && chance(x, 0.6) ? 0 : below(x, 9); /* benign: mostly a state as it was */
    size_t i;
    if (b == NULL || which == 7) { /* random bytes */
        *size = (size_t)below(x, 2) ? d->state_size : (size_t)below(x, 4096);
        *bytes = (fmi2Byte *)malloc(*size + 1);
        for (i = 0; i < *size; i++) (*bytes)[i] = (fmi2Byte)next(x);
        return 1;
    }
    if (which == 8) { /* another FMU's state */
        if (x->foreign_bytes.bytes == NULL) return pick_bytes(x, bytes, size);
        *size = x->foreign_bytes.size;
        *bytes = (fmi2Byte *)malloc(*size);
        memcpy(*bytes, x->foreign_bytes.bytes, *size);
        return 1;
    }
    *size = b->size;
    *bytes = (fmi2Byte *)malloc(b->size + 64);
    memcpy(*bytes, b->bytes, b->size);
    switch (which) {
    case 0: return b->suspect ? ANY : 0;
    case 1: { /* truncated or padded */
        static const long cuts[] = {-1, -8, 8, 64};
        long cut = below(x, 3) ? cuts[below(x, 4)] : -1 - (long)below(x, (int)b->size);
        *size = (size_t)((long)b->size + cut);
        return 1;
    }
    case 2: { /* a header field changed: tag, version, sizes, identifier or GUID */
        size_t at = (size_t)below(x, (int)d->header_size);
        fmi2Byte was = (*bytes)[at];
        while ((*bytes)[at] == was) (*bytes)[at] = (fmi2Byte)next(x);
        return 1;
    }
    case 3: { /* a chosen int field (an index, a count, a flag, initialised) */
        size_t at = d->int_fields[below(x, d->n_int_fields)];
        int v = special_int(x);
        memcpy(*bytes + at, &v, sizeof v);
        return ANY;
    }
    case 4: { /* a chosen double field, or any aligned double of the data */
        size_t at = below(x, 2) && d->n_double_fields ? d->double_fields[below(x, d->n_double_fields)]
                                                      : d->header_size + 8 * (size_t)below(x, (int)((b->size - d->header_size) / 8));
        double v = special_double(x);
        memcpy(*bytes + at, &v, sizeof v);
        return ANY;
    }
    case 5: { /* a few random bytes of the data */
        int n = 1 + below(x, 8), j;
        for (j = 0; j < n; j++) (*bytes)[d->header_size + (size_t)below(x, (int)(b->size - d->header_size))] = (fmi2Byte)next(x);
        return ANY;
    }
    default: /* NULL */
        free(*bytes);
        *bytes = NULL;
        return 1;
    }
}

static void call_deserialize(Ctx *x, int k) {
    Shadow *s = &x->inst[k];
    fmi2Byte *bytes;
    size_t size;
    int refuse = pick_bytes(x, &bytes, &size), own = 1, null_pointer = !x->benign && chance(x, 0.03);
    Handle *handle = NULL;
    fmi2FMUstate state = NULL;
    Snapshot before;
    fmi2Status got;
    if (chance(x, 0.3)) {
        state = pick_state(x, k, &own, &handle);
        if (state != NULL && !own) refuse = 1;
        if (handle != NULL && handle->header_scribbled) refuse = 1;
    }
    if (state == NULL && x->n_handles >= MAX_HANDLES && find_handle(x, NULL) == NULL) {
        free(bytes);
        return;
    }
    if (null_pointer) refuse = 1;
    snapshot(x, s, &before);
    begin(x);
    got = x->fmu->api.deserialize(s->c, bytes, size, null_pointer ? NULL : &state);
    expect(x, "fmi2DeSerializeFMUstate", got, refuse == ANY ? ANY : refuse ? fmi2Error : fmi2OK, 1);
    after(s, got, 0);
    if (got != fmi2OK) unchanged(x, s, &before, "fmi2DeSerializeFMUstate");
    else if (handle != NULL) handle->data_scribbled = 0;
    else if (new_handle(x, state, k) == NULL) violation(x, "fmi2DeSerializeFMUstate", "no room for a state");
    free(bytes);
}

/* A host writing over a state it was given: a byte of the header (the state must then be refused)
 * or of the contents (it may be accepted or refused). */
static void scribble(Ctx *x, int k) {
    int own;
    Handle *handle;
    unsigned char *memory;
    pick_state(x, k, &own, &handle);
    if (!own) return;
    memory = (unsigned char *)handle->s;
    if (chance(x, 0.5)) {
        memory[below(x, 8)] ^= (unsigned char)(1 + below(x, 255)); /* the tag */
        handle->header_scribbled = 1;
    } else {
        memory[x->fmu->desc.int_fields[below(x, x->fmu->desc.n_int_fields)]] ^= (unsigned char)(1 + below(x, 255));
        handle->data_scribbled = 1;
    }
}

/* ---------------------------------------------------------------------------- instances */
/* fmi2Instantiate with a wrong argument must give NULL; then a good instance (NULL if that fails). */
static fmi2Component instantiate(Ctx *x, const Fmu *fmu, const char *name) {
    fmi2Component c;
    if (!x->benign && chance(x, 0.1)) {
        static const char *const guids[] = {"{00000000-0000-0000-0000-000000000000}", "", NULL};
        int which = below(x, 5);
        fmi2Type wrong_type = fmu->desc.model_exchange ? (fmi2Type)7 : fmi2ModelExchange;
        begin(x);
        c = fmu->api.instantiate(which == 0 ? "" : which == 1 ? NULL : name, which == 2 ? wrong_type : fmi2CoSimulation,
                                 which == 3 ? guids[below(x, 3)] : fmu->desc.guid, "file:///nonexistent",
                                 which == 4 ? NULL : &CALLBACKS, fmi2False, fmi2False);
        if (c != NULL) {
            violation(x, "fmi2Instantiate", "accepted a wrong argument (case %d)", which);
            fmu->api.free_instance(c);
        }
    }
    begin(x);
    c = fmu->api.instantiate(name, fmi2CoSimulation, fmu->desc.guid, "file:///nonexistent", &CALLBACKS, fmi2False,
                             chance(x, 0.2));
    if (c == NULL) violation(x, "fmi2Instantiate", "refused good arguments");
    return c;
}

/* Every function with a NULL instance: fmi2Error, no crash. */
static void null_instance_calls(Ctx *x) {
    const Api *a = &x->fmu->api;
    fmi2FMUstate state = NULL;
    fmi2ValueReference vr[1] = {0};
    fmi2Real r[1];
    fmi2Integer i[1];
    size_t size;
    fmi2Status status;
    const fmi2Status got[] = {
        a->set_debug_logging(NULL, fmi2True, 0, NULL), a->setup_experiment(NULL, fmi2False, 0, 0, fmi2False, 0),
        a->enter_initialization(NULL), a->exit_initialization(NULL), a->terminate(NULL), a->reset(NULL),
        a->get_real(NULL, vr, 1, r), a->get_integer(NULL, vr, 1, i), a->set_real(NULL, vr, 1, r),
        a->set_integer(NULL, vr, 1, i), a->get_state(NULL, &state), a->set_state(NULL, state),
        a->free_state(NULL, &state), a->serialized_size(NULL, state, &size), a->do_step(NULL, 0.0, 1e-3, fmi2True),
        a->get_status(NULL, fmi2DoStepStatus, &status), a->cancel_step(NULL),
    };
    size_t k;
    a->free_instance(NULL);
    for (k = 0; k < sizeof got / sizeof got[0]; k++) {
        begin(x);
        expect(x, "a NULL instance", got[k], fmi2Error, 0);
    }
}

/* The foreign FMU's instance, initialised with its start values, and one state of it: memory and bytes. */
static void foreign_state(Ctx *x) {
    const Api *a = &x->foreign->api;
    size_t size = 0;
    x->foreign_c = a->instantiate("foreign", fmi2CoSimulation, x->foreign->desc.guid, "file:///nonexistent", &CALLBACKS,
                                  fmi2False, fmi2False);
    if (x->foreign_c == NULL) return;
    a->setup_experiment(x->foreign_c, fmi2False, 0.0, 0.0, fmi2False, 0.0);
    a->enter_initialization(x->foreign_c);
    a->exit_initialization(x->foreign_c);
    if (a->get_state(x->foreign_c, &x->foreign_state) != fmi2OK) return;
    if (a->serialized_size(x->foreign_c, x->foreign_state, &size) != fmi2OK) return;
    x->foreign_bytes.bytes = (fmi2Byte *)malloc(size);
    x->foreign_bytes.size = size;
    if (a->serialize(x->foreign_c, x->foreign_state, x->foreign_bytes.bytes, size) != fmi2OK) x->foreign_bytes.size = 0;
}

/* ---------------------------------------------------------------------------- a sequence */
/* A benign sequence is mostly what a host does (set-up, plausible values, steps of the right size,
 * states taken and restored); a wild one calls anything with anything. */
static void benign_call(Ctx *x, int k) {
    Shadow *s = &x->inst[k];
    int r = below(x, 10);
    switch (s->phase) {
    case INSTANTIATED:
        if (r < 4) call_setup(x, s);
        else if (r < 7) call_set_hinted(x, s, 'I');
        else call_enter(x, s);
        return;
    case INITIALIZATION:
        if (r < 3) call_set_hinted(x, s, 'I');
        else if (r < 6) call_set_hinted(x, s, 'R');
        else call_exit(x, s);
        return;
    case STEP_COMPLETE:
        if (r < 4 || chance(x, 0.5)) call_step(x, s);
        else if (r < 5) call_set_hinted(x, s, 'R');
        else if (r < 6) call_get(x, s, 'R');
        else if (r < 7) call_get_state(x, k);
        else if (r < 8) call_serialize(x, k);
        else if (r < 9) call_deserialize(x, k);
        else call_set_state(x, k);
        return;
    default:
        if (r < 3) call_set_state(x, k);
        else if (r < 5) call_deserialize(x, k);
        else call_reset(x, s);
    }
}

static void wild_call(Ctx *x, int k) {
    Shadow *s = &x->inst[k];
    int r = below(x, 100);
    if (r < 2) call_setup(x, s);
    else if (r < 3) call_enter(x, s);
    else if (r < 4) call_set(x, s, 'I');
    else if (r < 6) call_exit(x, s);
    else if (r < 7) call_reset(x, s);
    else if (r < 8) call_terminate(x, s);
    else if (r < 9) call_logging(x, s);
    else if (r < 14) call_get(x, s, 'R');
    else if (r < 16) call_get(x, s, 'I');
    else if (r < 24) call_set(x, s, 'R');
    else if (r < 26) call_set_hinted(x, s, chance(x, 0.5) ? 'R' : 'I');
    else if (r < 28) call_set(x, s, 'I');
    else if (r < 30) call_no_such_type(x, s);
    else if (r < 45) call_step(x, s);
    else if (r < 47) call_unsupported(x, s);
    else if (r < 49) call_status(x, s);
    else if (r < 58) call_get_state(x, k);
    else if (r < 68) call_set_state(x, k);
    else if (r < 72) call_free_state(x, k);
    else if (r < 80) call_serialize(x, k);
    else if (r < 92) call_deserialize(x, k);
    else if (r < 94) scribble(x, k);
    else call_step(x, s);
}

static void one_call(Ctx *x) {
    int k = below(x, x->n_inst);
    if (x->benign && chance(x, 0.85)) benign_call(x, k);
    else wild_call(x, k);
}

static void run_sequence(Fmu *fmu, Fmu *foreign, uint64_t seed, long index) {
    Ctx x;
    int i, n;
    char name[32];
    memset(&x, 0, sizeof x);
    x.rng = seed ^ ((uint64_t)index * 0xD1B54A32D192ED03ull);
    x.fmu = fmu;
    x.foreign = foreign;
    x.sequence = index;
    x.benign = chance(&x, 0.5);
    x.forged = (unsigned char *)calloc(1, fmu->desc.state_size);
    if (foreign != NULL && chance(&x, 0.3)) foreign_state(&x);
    if (chance(&x, 0.05)) null_instance_calls(&x);
    x.n_inst = 1 + (chance(&x, 0.3) ? 1 + below(&x, MAX_INSTANCES - 1) : 0);
    for (i = 0; i < x.n_inst; i++) {
        snprintf(name, sizeof name, "fuzz%d", i);
        x.inst[i].c = instantiate(&x, fmu, name);
        reset_shadow(&x, &x.inst[i]);
        if (x.inst[i].c == NULL) x.n_inst = i;
    }
    n = x.benign ? 20 + below(&x, 100) : 5 + below(&x, 40);
    for (i = 0; i < n && x.n_inst > 0; i++) one_call(&x);
    for (i = 0; i < x.n_inst; i++) fmu->api.free_instance(x.inst[i].c); /* frees the states still held */
    if (x.foreign_c != NULL) foreign->api.free_instance(x.foreign_c);
    for (i = 0; i < x.n_own; i++) free(x.own[i].bytes);
    free(x.foreign_bytes.bytes);
    free(x.forged);
    total_sequences++;
}

/* ---------------------------------------------------------------------------- set-up */
static void parse_var(Desc *d, const char *line) {
    Var v;
    memset(&v, 0, sizeof v);
    if (sscanf(line, "var %u %c %c %c %lf", &v.vr, &v.type, &v.causality, &v.variability, &v.start) != 5 ||
        v.vr >= MAX_VARS)
        return;
    d->vars[v.vr] = v;
    if ((int)v.vr + 1 > d->n_vars) d->n_vars = (int)v.vr + 1;
    if (v.type == 'R') d->real_vrs[d->n_reals++] = v.vr;
    else d->int_vrs[d->n_ints++] = v.vr;
}

static void parse_hint(Desc *d, char *line) {
    unsigned vr;
    int used;
    char *p;
    if (sscanf(line, "hint %u%n", &vr, &used) != 1 || vr >= MAX_VARS) return;
    for (p = line + used; d->vars[vr].n_hints < MAX_HINTS;) {
        char *end;
        double v = strtod(p, &end);
        if (end == p) break;
        d->vars[vr].hints[d->vars[vr].n_hints++] = v;
        p = end;
    }
}

static int read_desc(const char *path, Desc *d) {
    char line[4096];
    FILE *f = fopen(path, "r");
    size_t at;
    if (f == NULL) return 1;
    memset(d, 0, sizeof *d);
    d->max_step_vr = -1;
    while (fgets(line, sizeof line, f)) {
        line[strcspn(line, "\n")] = '\0';
        if (sscanf(line, "identifier %127s", d->identifier) == 1) continue;
        if (sscanf(line, "guid %127s", d->guid) == 1) continue;
        if (sscanf(line, "modelexchange %d", &d->model_exchange) == 1) continue;
        if (strncmp(line, "var ", 4) == 0) parse_var(d, line);
        else if (strncmp(line, "hint ", 5) == 0) parse_hint(d, line);
        else if (sscanf(line, "step %lf", &d->steps[d->n_steps]) == 1 && d->n_steps < 15) d->n_steps++;
        else if (sscanf(line, "maxstep %d %ld", &d->max_step_vr, &d->max_substeps) == 2) continue;
        else if (sscanf(line, "layout %zu %zu %zu %zu %zu %zu", &d->state_size, &d->header_size, &d->off_time,
                        &d->off_initialised, &d->off_real, &d->off_integer) == 6) continue;
        else if (sscanf(line, "intfield %zu", &at) == 1 && d->n_int_fields < MAX_FIELDS) d->int_fields[d->n_int_fields++] = at;
        else if (sscanf(line, "doublefield %zu", &at) == 1 && d->n_double_fields < MAX_FIELDS)
            d->double_fields[d->n_double_fields++] = at;
    }
    fclose(f);
    return d->n_vars == 0 || d->state_size == 0 || d->n_int_fields == 0;
}

#define LOAD(field, name) \
    if ((f->api.field = (name##TYPE *)dlsym(f->lib, #name)) == NULL) return fprintf(stderr, "missing %s\n", #name), 1;

static int load(Fmu *f, const char *lib, const char *desc) {
    if (read_desc(desc, &f->desc)) return fprintf(stderr, "bad description %s\n", desc), 1;
    if ((f->lib = dlopen(lib, RTLD_NOW | RTLD_LOCAL)) == NULL) return fprintf(stderr, "dlopen: %s\n", dlerror()), 1;
    LOAD(instantiate, fmi2Instantiate) LOAD(free_instance, fmi2FreeInstance) LOAD(set_debug_logging, fmi2SetDebugLogging)
    LOAD(setup_experiment, fmi2SetupExperiment) LOAD(enter_initialization, fmi2EnterInitializationMode)
    LOAD(exit_initialization, fmi2ExitInitializationMode) LOAD(terminate, fmi2Terminate) LOAD(reset, fmi2Reset)
    LOAD(get_real, fmi2GetReal) LOAD(get_integer, fmi2GetInteger) LOAD(get_boolean, fmi2GetBoolean)
    LOAD(get_string, fmi2GetString) LOAD(set_real, fmi2SetReal) LOAD(set_integer, fmi2SetInteger)
    LOAD(set_boolean, fmi2SetBoolean) LOAD(set_string, fmi2SetString) LOAD(get_state, fmi2GetFMUstate)
    LOAD(set_state, fmi2SetFMUstate) LOAD(free_state, fmi2FreeFMUstate) LOAD(serialized_size, fmi2SerializedFMUstateSize)
    LOAD(serialize, fmi2SerializeFMUstate) LOAD(deserialize, fmi2DeSerializeFMUstate)
    LOAD(directional_derivative, fmi2GetDirectionalDerivative) LOAD(set_input_derivatives, fmi2SetRealInputDerivatives)
    LOAD(get_output_derivatives, fmi2GetRealOutputDerivatives) LOAD(do_step, fmi2DoStep) LOAD(cancel_step, fmi2CancelStep)
    LOAD(get_status, fmi2GetStatus) LOAD(get_real_status, fmi2GetRealStatus) LOAD(get_integer_status, fmi2GetIntegerStatus)
    LOAD(get_boolean_status, fmi2GetBooleanStatus) LOAD(get_string_status, fmi2GetStringStatus)
    return 0;
}

static void on_alarm(int signal_number) {
    char text[64];
    int n = snprintf(text, sizeof text, "HANG seq %ld\n", (long)current_sequence);
    (void)signal_number;
    if (write(STDOUT_FILENO, text, (size_t)n) < 0) _exit(4);
    _exit(3);
}

int main(int argc, char **argv) {
    static Fmu fmu, foreign;
    uint64_t seed;
    long first, count, k;
    unsigned timeout;
    if (argc != 7 && argc != 9) {
        fprintf(stderr, "usage: %s LIB DESC SEED FIRST COUNT TIMEOUT [FOREIGN_LIB FOREIGN_DESC]\n", argv[0]);
        return 2;
    }
    seed = strtoull(argv[3], NULL, 10);
    first = atol(argv[4]);
    count = atol(argv[5]);
    timeout = (unsigned)atoi(argv[6]);
    if (load(&fmu, argv[1], argv[2]) || (argc == 9 && load(&foreign, argv[7], argv[8]))) return 2;
    signal(SIGALRM, on_alarm);
    for (k = first; k < first + count; k++) {
        current_sequence = k;
        printf("seq %ld calls %ld errors %ld illegal %ld steps %ld violations %ld\n", k, total_calls, total_errors,
               total_illegal, total_steps, total_violations);
        fflush(stdout);
        alarm(timeout);
        run_sequence(&fmu, argc == 9 ? &foreign : NULL, seed, k);
    }
    alarm(0);
    printf("sequences %ld calls %ld errors %ld illegal %ld steps %ld violations %ld\n", total_sequences, total_calls,
           total_errors, total_illegal, total_steps, total_violations);
    dlclose(fmu.lib);
    if (argc == 9) dlclose(foreign.lib);
    return 0;
}
