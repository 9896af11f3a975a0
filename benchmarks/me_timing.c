/*
 * me_timing.c -- the cost of one Model Exchange derivative evaluation of the native plant FMU (FMI 2.0)
 * against one call of the generated forward dynamics it is made of, both in C (no Python in the timing).
 *
 *   me_timing LIBRARY GUID TAU_VR REPEATS ROUNDS INPUTS
 *
 * Compiled by benchmarks/bench_fmi3.py together with the plant FMU's own sources/plant_generated.c
 * (included below, so that its static forward dynamics fd_exact is callable: -DPUS6_FD=casadi_fN names
 * it) and the FMU's compiler flags. LIBRARY is the FMU's binaries/linux64/Pus6Plant.so, instantiated as
 * fmi2ModelExchange with its default parameters (the paper's mechanism, exact Euler-rate map);
 * TAU_VR the value reference of tau[1] (tau[1..6] are TAU_VR .. TAU_VR + 5). INPUTS holds the numbers
 * x, x_dot, tau, wrench (6 each), packed (70), scale (3) -- the arguments of fd_exact --, eps (3) and the
 * plant's mechanism-parameter vector (the rest, as the FMU's parameters from rail_points on), the
 * arguments of the generated functions the FMU calls. Measured, each REPEATS calls ROUNDS times, the
 * calls alternating between two states (x[1] and x[1] + 1e-9 m), the measures one after the other in each
 * round: fd_exact; pose_measures and
 * plant_dq_exact (what the FMU's fmi2SetContinuousStates and fmi2GetDerivatives evaluate);
 * fmi2SetContinuousStates alone; fmi2SetContinuousStates + fmi2GetDerivatives (one derivative
 * evaluation of a host's solver). Prints, per measurement, "NAME best_us B median_us M" (µs per call,
 * the fastest and the median round), and "check D": the largest difference between the FMU's x_ddot
 * and fd_exact's at the state.
 * Exit code 0, 1 if an FMI call failed, 2 on bad use.
 */
#define _POSIX_C_SOURCE 199309L
#include <dlfcn.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "fmi2Functions.h"
#include "plant_generated.c"
#include "casadi_call.h"

#ifndef PUS6_FD
#error "compile with -DPUS6_FD=<the generated function of fd_exact>"
#endif

#define N_FD_INPUTS 97 /* x, x_dot, tau, wrench, packed, scale */
#define MAX_INPUTS 512
#define MAX_ROUNDS 100

typedef struct {
    void *library;
    fmi2Component c;
    fmi2SetRealTYPE *set_real;
    fmi2SetContinuousStatesTYPE *set_states;
    fmi2GetDerivativesTYPE *derivatives;
} Plant;

static double inputs[2][MAX_INPUTS]; /* the two states the calls alternate between */
static double sink;                /* keeps the results alive */

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...) {
    (void)env, (void)category;
    if (status != fmi2OK) fprintf(stderr, "%s: status %d: %s\n", name, (int)status, message);
}

static double now(void) {
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

/* One call of the generated forward dynamics at state k (0 or 1) into x_ddot, with work arrays of the size the
 * FMU's own calls have (fmu_src/native/casadi_call.h; fd_exact has no _work function of its own). */
static int forward_dynamics(int k, double x_ddot[6]) {
    const casadi_real *arg[48] = {inputs[k], inputs[k] + 6, inputs[k] + 12, inputs[k] + 18, inputs[k] + 24,
                                  inputs[k] + 94};
    casadi_real *res[48] = {x_ddot};
    casadi_int iw[1024];
    casadi_real w[1024];
    return PUS6_FD(arg, res, iw, w, 0);
}

/* The generated pose_measures (d, kappa_bound, radicand, transmission) at state k. */
static int pose_measures_at(int k, double out_values[19]) {
    const double *in[] = {inputs[k], inputs[k] + N_FD_INPUTS + 3};
    double *out[] = {out_values, out_values + 6, out_values + 7, out_values + 13};
    return PUS6_CALL(pose_measures, in, out);
}

/* The generated plant_dq_exact (dq, x_ddot) at state k. */
static int plant_dq_at(int k, double out_values[12]) {
    const double *in[] = {inputs[k], inputs[k] + 6, inputs[k] + 12, inputs[k] + 18, inputs[k] + N_FD_INPUTS + 3,
                          inputs[k] + N_FD_INPUTS};
    double *out[] = {out_values, out_values + 6};
    return PUS6_CALL(plant_dq_exact, in, out);
}

/* The FMU's states (x, x_dot) of state k, and its derivatives there. */
static fmi2Status derivatives(Plant *p, int k, double dx[12]) {
    fmi2Status status = p->set_states(p->c, inputs[k], 12);
    return status > fmi2Warning ? status : p->derivatives(p->c, dx, 12);
}

static int compare(const void *a, const void *b) {
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

enum { FD, POSE, DQ, SET, SET_GET, N_MEASURES };
static const char *MEASURES[N_MEASURES] = {"fd_exact", "pose_measures", "plant_dq_exact", "fmi2SetContinuousStates",
                                           "fmi2SetContinuousStates+fmi2GetDerivatives"};

/* Seconds per call of `what` over `repeats` calls, or a negative number if a call failed. */
static double time_calls(Plant *p, int what, long repeats) {
    double result[19], start = now();
    long i;
    for (i = 0; i < repeats; i++) {
        int k = (int)(i & 1), failed;
        if (what == FD) failed = forward_dynamics(k, result + 6) != 0;
        else if (what == POSE) failed = pose_measures_at(k, result) != 0;
        else if (what == DQ) failed = plant_dq_at(k, result) != 0;
        else if (what == SET) failed = p->set_states(p->c, inputs[k], 12) > fmi2Warning;
        else failed = derivatives(p, k, result) > fmi2Warning;
        if (failed) {
            fprintf(stderr, "%s failed\n", MEASURES[what]);
            return -1.0;
        }
        sink += result[6];
    }
    return (now() - start) / (double)repeats;
}

/* Every measure `rounds` times, round by round (a busy moment of the machine falls on all of them);
 * prints a line per measure. */
static int measure_all(Plant *p, long repeats, int rounds) {
    static double seconds[N_MEASURES][MAX_ROUNDS];
    int r, what;
    for (r = 0; r < rounds; r++)
        for (what = 0; what < N_MEASURES; what++)
            if ((seconds[what][r] = time_calls(p, what, repeats)) < 0.0) return 1;
    for (what = 0; what < N_MEASURES; what++) {
        qsort(seconds[what], (size_t)rounds, sizeof seconds[what][0], compare);
        printf("%s best_us %.6f median_us %.6f\n", MEASURES[what], 1e6 * seconds[what][0],
               1e6 * seconds[what][rounds / 2]);
    }
    return 0;
}

#define SYMBOL(field, name)                                  \
    do {                                                     \
        *(void **)&p->field = dlsym(p->library, name);       \
        if (p->field == NULL) {                              \
            fprintf(stderr, "%s has no %s\n", path, name);    \
            return 1;                                        \
        }                                                    \
    } while (0)

/* Loads the plant, instantiates it for Model Exchange, sets tau and enters continuous-time mode. */
static int load(Plant *p, const char *path, const char *guid, fmi2ValueReference tau_vr) {
    static const fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
    fmi2InstantiateTYPE *instantiate;
    fmi2SetupExperimentTYPE *setup;
    fmi2EnterInitializationModeTYPE *enter;
    fmi2ExitInitializationModeTYPE *exit_init;
    fmi2NewDiscreteStatesTYPE *new_states;
    fmi2EnterContinuousTimeModeTYPE *continuous;
    fmi2EventInfo info;
    fmi2ValueReference tau[6];
    int i;
    p->library = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (p->library == NULL) {
        fprintf(stderr, "dlopen: %s\n", dlerror());
        return 1;
    }
    *(void **)&instantiate = dlsym(p->library, "fmi2Instantiate");
    *(void **)&setup = dlsym(p->library, "fmi2SetupExperiment");
    *(void **)&enter = dlsym(p->library, "fmi2EnterInitializationMode");
    *(void **)&exit_init = dlsym(p->library, "fmi2ExitInitializationMode");
    *(void **)&new_states = dlsym(p->library, "fmi2NewDiscreteStates");
    *(void **)&continuous = dlsym(p->library, "fmi2EnterContinuousTimeMode");
    SYMBOL(set_real, "fmi2SetReal");
    SYMBOL(set_states, "fmi2SetContinuousStates");
    SYMBOL(derivatives, "fmi2GetDerivatives");
    if (!instantiate || !setup || !enter || !exit_init || !new_states || !continuous) {
        fprintf(stderr, "%s lacks an FMI 2.0 Model Exchange function\n", path);
        return 1;
    }
    p->c = instantiate("plant", fmi2ModelExchange, guid, "file:///nonexistent", &callbacks, fmi2False, fmi2False);
    for (i = 0; i < 6; i++) tau[i] = tau_vr + (fmi2ValueReference)i;
    memset(&info, 0, sizeof info);
    if (p->c == NULL || setup(p->c, fmi2False, 0.0, 0.0, fmi2False, 0.0) > fmi2Warning ||
        enter(p->c) > fmi2Warning || exit_init(p->c) > fmi2Warning || new_states(p->c, &info) > fmi2Warning ||
        continuous(p->c) > fmi2Warning || p->set_real(p->c, tau, 6, inputs[0] + 12) > fmi2Warning) {
        fprintf(stderr, "instantiating and initialising %s for Model Exchange failed\n", path);
        return 1;
    }
    return 0;
}

int main(int argc, char **argv) {
    Plant plant;
    double fmu[12], direct[6], difference = 0.0;
    long repeats;
    int rounds, i, n = 0;
    FILE *f;
    if (argc != 7) {
        fprintf(stderr, "usage: %s LIBRARY GUID TAU_VR REPEATS ROUNDS INPUTS\n", argv[0]);
        return 2;
    }
    repeats = atol(argv[4]);
    rounds = atoi(argv[5]);
    f = fopen(argv[6], "r");
    if (repeats < 2 || rounds < 1 || rounds > MAX_ROUNDS || f == NULL) {
        fprintf(stderr, "REPEATS must be >= 2, ROUNDS 1 .. %d, INPUTS readable\n", MAX_ROUNDS);
        return 2;
    }
    while (n < MAX_INPUTS && fscanf(f, "%lf", &inputs[0][n]) == 1) n++;
    fclose(f);
    if (n <= N_FD_INPUTS + 3) {
        fprintf(stderr, "%s: %d numbers, not the %d arguments of fd_exact, eps and the mechanism\n", argv[6], n,
                N_FD_INPUTS + 3);
        return 2;
    }
    memcpy(inputs[1], inputs[0], sizeof inputs[0]);
    inputs[1][0] += 1e-9;
    memset(&plant, 0, sizeof plant);
    if (load(&plant, argv[1], argv[2], (fmi2ValueReference)atol(argv[3]))) return 1;
    if (derivatives(&plant, 0, fmu) > fmi2Warning || forward_dynamics(0, direct) != 0) return 1;
    for (i = 0; i < 6; i++) difference = fmax(difference, fabs(fmu[6 + i] - direct[i]));
    printf("check %.17g\n", difference);
    if (measure_all(&plant, repeats, rounds)) return 1;
    return sink == 12345.678; /* never: the results stay computed */
}
