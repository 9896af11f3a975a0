/*
 * c_loop_master.c -- pus6's closed loop (scenario -> controller -> plant) run by a small C master
 * over the three native FMUs: the loop of pus6.fmi.master._master_loop (Gauss-Seidel) without Python,
 * to measure the real-time factor the FMUs reach in a C host. Compiled for FMI 2.0 co-simulation, or with
 * -DPUS6_FMI3 for the FMI 3.0 builds (the same loop and record: an FMI 3.0 array is one value reference).
 *
 *   c_loop_master SETUP STEPS H LIMIT OUT.csv
 *
 * SETUP is a text file written by benchmarks/c_loop_master.py, one item a line:
 *   fmu ROLE LIBRARY GUID          ROLE is scenario, controller or plant (all three required); GUID is the
 *                                  instantiation token in FMI 3.0
 *   real ROLE VR VALUE             a Real (Float64) parameter, set before initialisation
 *   integer ROLE VR VALUE          an Integer (Int32) parameter
 *   array ROLE VR N V1 ... VN      a Float64 array parameter of N values (FMI 3.0 only)
 *   refs GROUP N VR1 ... VRN       the value references of one signal group (names below): one per value in
 *                                  FMI 2.0, one per array of six in FMI 3.0
 * The groups and the columns of the record they fill or read (as pus6.fmi.master.RECORD_COLUMNS):
 *   plant_state (d, x, x_dot: 0-17), reference (x_d, x_d_dot, x_d_ddot, wrench: 18-41),
 *   ctrl_inputs (x, x_dot, x_d, x_d_dot, x_d_ddot <- 6-35), ctrl_outputs (tau, dq_hat, s: 42-59),
 *   plant_inputs (wrench, tau <- 36-47), plant_dq (dq: 60-65).
 * Per communication point k: plant state and reference are read; the loop stops if the pose
 * error exceeds LIMIT (m or rad; also NaN), as pus6's master does; the controller reads the
 * plant state and the reference and steps; the plant gets the forces and the wrench, dq is read;
 * plant and scenario step (not after the last point). STEPS + 1 rows are recorded in memory and
 * written to OUT.csv at the end (time, then the 66 columns, %.17g: exact).
 * Prints "rows R loop_s W setup_s S cpu_s C" (wall time of the loop and of the setup, CPU time of
 * the loop; the record's memory is touched before the loop, so its page faults are not counted) and, if the run failed, a line "failure ...". Exit code 0
 * if the run completed or stopped by the divergence test, 1 if an FMU call failed, 2 on bad use.
 */
#define _POSIX_C_SOURCE 199309L
#include <dlfcn.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#ifdef PUS6_FMI3
#include "fmi3Functions.h"
#define REFS_PER_VALUE 6 /* an FMI 3.0 array of six values has one value reference */
typedef fmi3Status Status;
typedef fmi3ValueReference Ref;
#define STATUS_WARNING fmi3Warning
#else
#include "fmi2Functions.h"
#define REFS_PER_VALUE 1
typedef fmi2Status Status;
typedef fmi2ValueReference Ref;
#define STATUS_WARNING fmi2Warning
#endif

#define COLUMNS 66
#define MAX_REFS 32
#define MAX_ARRAY 64
enum { SCENARIO, CONTROLLER, PLANT, N_ROLES };
static const char *ROLES[N_ROLES] = {"scenario", "controller", "plant"};
enum { PLANT_STATE, REFERENCE, CTRL_INPUTS, CTRL_OUTPUTS, PLANT_INPUTS, PLANT_DQ, N_GROUPS };
static const char *GROUPS[N_GROUPS] = {"plant_state", "reference", "ctrl_inputs", "ctrl_outputs", "plant_inputs",
                                       "plant_dq"};
static const int GROUP_SIZE[N_GROUPS] = {18, 24, 30, 18, 12, 6};

/* The value references of one signal group and their count. */
typedef struct {
    Ref vr[MAX_REFS];
    size_t n;
} Group;

#ifdef PUS6_FMI3
typedef struct {
    void *library;
    fmi3Instance c;
    fmi3InstantiateCoSimulationTYPE *instantiate;
    fmi3EnterInitializationModeTYPE *enter;
    fmi3ExitInitializationModeTYPE *exit_init;
    fmi3SetFloat64TYPE *set_real;
    fmi3SetInt32TYPE *set_integer;
    fmi3GetFloat64TYPE *get_real;
    fmi3DoStepTYPE *do_step;
    fmi3TerminateTYPE *terminate;
    fmi3FreeInstanceTYPE *free_instance;
} Unit;

/* Warnings and errors of the FMUs go to stderr (the FMUs are instantiated with logging off). */
static void logger(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category, fmi3String message) {
    (void)category;
    if (status != fmi3OK) fprintf(stderr, "%s: %s\n", (const char *)env, message);
}

static Status get_values(Unit *u, const Group *g, double *values, size_t n) {
    return u->get_real(u->c, g->vr, g->n, values, n);
}

static Status set_values(Unit *u, const Group *g, const double *values, size_t n) {
    return u->set_real(u->c, g->vr, g->n, values, n);
}

static Status set_parameter(Unit *u, int real, Ref vr, double value) {
    fmi3Int32 v = (fmi3Int32)value;
    return real ? u->set_real(u->c, &vr, 1, &value, 1) : u->set_integer(u->c, &vr, 1, &v, 1);
}

static Status set_array(Unit *u, Ref vr, const double *values, size_t n) {
    return u->set_real(u->c, &vr, 1, values, n);
}

static Status do_step(Unit *u, double t, double h) {
    fmi3Boolean event = fmi3False, terminate = fmi3False, early = fmi3False;
    fmi3Float64 last = t;
    return u->do_step(u->c, t, h, fmi3True, &event, &terminate, &early, &last);
}

static Status initialise(Unit *u) {
    Status status = u->enter(u->c, fmi3False, 0.0, 0.0, fmi3False, 0.0);
    return status > STATUS_WARNING ? status : u->exit_init(u->c);
}
#else
typedef struct {
    void *library;
    fmi2Component c;
    fmi2InstantiateTYPE *instantiate;
    fmi2SetupExperimentTYPE *setup;
    fmi2EnterInitializationModeTYPE *enter;
    fmi2ExitInitializationModeTYPE *exit_init;
    fmi2SetRealTYPE *set_real;
    fmi2SetIntegerTYPE *set_integer;
    fmi2GetRealTYPE *get_real;
    fmi2DoStepTYPE *do_step;
    fmi2TerminateTYPE *terminate;
    fmi2FreeInstanceTYPE *free_instance;
} Unit;

/* Warnings and errors of the FMUs go to stderr (the FMUs are instantiated with logging off). */
static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...) {
    va_list args;
    (void)env;
    (void)category;
    if (status == fmi2OK) return;
    va_start(args, message);
    fprintf(stderr, "%s: ", name);
    vfprintf(stderr, message, args);
    fputc('\n', stderr);
    va_end(args);
}

static Status get_values(Unit *u, const Group *g, double *values, size_t n) {
    (void)n; /* one reference per value */
    return u->get_real(u->c, g->vr, g->n, values);
}

static Status set_values(Unit *u, const Group *g, const double *values, size_t n) {
    (void)n;
    return u->set_real(u->c, g->vr, g->n, values);
}

static Status set_parameter(Unit *u, int real, Ref vr, double value) {
    fmi2Integer v = (fmi2Integer)value;
    return real ? u->set_real(u->c, &vr, 1, &value) : u->set_integer(u->c, &vr, 1, &v);
}

static Status set_array(Unit *u, Ref vr, const double *values, size_t n) {
    (void)u, (void)vr, (void)values, (void)n;
    fprintf(stderr, "array parameters are FMI 3.0 only (compile with -DPUS6_FMI3)\n");
    return fmi2Error;
}

static Status do_step(Unit *u, double t, double h) { return u->do_step(u->c, t, h, fmi2True); }

static Status initialise(Unit *u) {
    Status status = u->setup(u->c, fmi2False, 0.0, 0.0, fmi2False, 0.0);
    if (status <= STATUS_WARNING) status = u->enter(u->c);
    return status > STATUS_WARNING ? status : u->exit_init(u->c);
}
#endif

static double clock_seconds(clockid_t clock) {
    struct timespec t;
    clock_gettime(clock, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

static double now(void) { return clock_seconds(CLOCK_MONOTONIC); }

static int role_index(const char *name) {
    int i;
    for (i = 0; i < N_ROLES; i++)
        if (strcmp(name, ROLES[i]) == 0) return i;
    fprintf(stderr, "unknown role %s\n", name);
    return -1;
}

#define SYMBOL(field, name)                                                     \
    do {                                                                        \
        *(void **)&u->field = dlsym(u->library, name);                          \
        if (u->field == NULL) {                                                 \
            fprintf(stderr, "%s has no %s\n", path, name);                       \
            return 1;                                                           \
        }                                                                       \
    } while (0)

#ifdef PUS6_FMI3
static int load(Unit *u, const char *role, const char *path, const char *guid) {
    u->library = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (u->library == NULL) {
        fprintf(stderr, "dlopen: %s\n", dlerror());
        return 1;
    }
    SYMBOL(instantiate, "fmi3InstantiateCoSimulation");
    SYMBOL(enter, "fmi3EnterInitializationMode");
    SYMBOL(exit_init, "fmi3ExitInitializationMode");
    SYMBOL(set_real, "fmi3SetFloat64");
    SYMBOL(set_integer, "fmi3SetInt32");
    SYMBOL(get_real, "fmi3GetFloat64");
    SYMBOL(do_step, "fmi3DoStep");
    SYMBOL(terminate, "fmi3Terminate");
    SYMBOL(free_instance, "fmi3FreeInstance");
    u->c = u->instantiate(role, guid, NULL, fmi3False, fmi3False, fmi3False, fmi3False, NULL, 0,
                          (fmi3InstanceEnvironment)ROLES[role_index(role)], logger, NULL);
    if (u->c == NULL) {
        fprintf(stderr, "fmi3InstantiateCoSimulation failed for %s\n", role);
        return 1;
    }
    return 0;
}
#else
static const fmi2CallbackFunctions CALLBACKS = {logger, calloc, free, NULL, NULL};

static int load(Unit *u, const char *role, const char *path, const char *guid) {
    u->library = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (u->library == NULL) {
        fprintf(stderr, "dlopen: %s\n", dlerror());
        return 1;
    }
    SYMBOL(instantiate, "fmi2Instantiate");
    SYMBOL(setup, "fmi2SetupExperiment");
    SYMBOL(enter, "fmi2EnterInitializationMode");
    SYMBOL(exit_init, "fmi2ExitInitializationMode");
    SYMBOL(set_real, "fmi2SetReal");
    SYMBOL(set_integer, "fmi2SetInteger");
    SYMBOL(get_real, "fmi2GetReal");
    SYMBOL(do_step, "fmi2DoStep");
    SYMBOL(terminate, "fmi2Terminate");
    SYMBOL(free_instance, "fmi2FreeInstance");
    u->c = u->instantiate(role, fmi2CoSimulation, guid, "file:///nonexistent", &CALLBACKS, fmi2False, fmi2False);
    if (u->c == NULL) {
        fprintf(stderr, "fmi2Instantiate failed for %s\n", role);
        return 1;
    }
    return 0;
}
#endif

/* Reads SETUP: loads and instantiates the FMUs, sets the parameters, fills the groups. */
static int read_setup(const char *file, Unit units[N_ROLES], Group refs[N_GROUPS]) {
    char kind[32], a[64], path[4096], guid[128];
    int have[N_GROUPS] = {0}, i, role;
    FILE *f = fopen(file, "r");
    if (f == NULL) {
        fprintf(stderr, "cannot open %s\n", file);
        return 1;
    }
    while (fscanf(f, "%31s", kind) == 1) {
        if (strcmp(kind, "fmu") == 0) {
            if (fscanf(f, "%63s %4095s %127s", a, path, guid) != 3 || (role = role_index(a)) < 0) goto bad;
            if (load(&units[role], a, path, guid)) goto bad;
        } else if (strcmp(kind, "real") == 0 || strcmp(kind, "integer") == 0) {
            unsigned vr;
            double value;
            if (fscanf(f, "%63s %u %lf", a, &vr, &value) != 3 || (role = role_index(a)) < 0 || units[role].c == NULL)
                goto bad;
            if (set_parameter(&units[role], kind[0] == 'r', vr, value) > STATUS_WARNING) {
                fprintf(stderr, "setting %s parameter %u = %g failed\n", a, vr, value);
                goto bad;
            }
        } else if (strcmp(kind, "array") == 0) {
            unsigned vr;
            int n;
            double values[MAX_ARRAY];
            if (fscanf(f, "%63s %u %d", a, &vr, &n) != 3 || (role = role_index(a)) < 0 || units[role].c == NULL ||
                n < 1 || n > MAX_ARRAY)
                goto bad;
            for (i = 0; i < n; i++)
                if (fscanf(f, "%lf", &values[i]) != 1) goto bad;
            if (set_array(&units[role], vr, values, (size_t)n) > STATUS_WARNING) {
                fprintf(stderr, "setting %s array parameter %u (%d values) failed\n", a, vr, n);
                goto bad;
            }
        } else if (strcmp(kind, "refs") == 0) {
            int n, group = -1;
            if (fscanf(f, "%63s %d", a, &n) != 2) goto bad;
            for (i = 0; i < N_GROUPS; i++)
                if (strcmp(a, GROUPS[i]) == 0) group = i;
            if (group < 0 || n * REFS_PER_VALUE != GROUP_SIZE[group]) {
                fprintf(stderr, "group %s: unknown, or not %d references\n", a,
                        group < 0 ? 0 : GROUP_SIZE[group] / REFS_PER_VALUE);
                goto bad;
            }
            for (i = 0; i < n; i++)
                if (fscanf(f, "%u", &refs[group].vr[i]) != 1) goto bad;
            refs[group].n = (size_t)n;
            have[group] = 1;
        } else {
            fprintf(stderr, "unknown setup item %s\n", kind);
            goto bad;
        }
    }
    fclose(f);
    for (i = 0; i < N_ROLES; i++)
        if (units[i].c == NULL) {
            fprintf(stderr, "setup names no %s FMU\n", ROLES[i]);
            return 1;
        }
    for (i = 0; i < N_GROUPS; i++)
        if (!have[i]) {
            fprintf(stderr, "setup has no refs %s\n", GROUPS[i]);
            return 1;
        }
    return 0;
bad:
    fclose(f);
    fprintf(stderr, "bad setup line in %s (item %s)\n", file, kind);
    return 1;
}

int main(int argc, char **argv) {
    Unit units[N_ROLES];
    Group refs[N_GROUPS];
    Unit *p = &units[PLANT], *c = &units[CONTROLLER], *s = &units[SCENARIO];
    double h, limit, start, loop_start, loop_end, cpu_start, cpu_end, *record;
    long steps, k, rows = 0;
    int i, rc = 0;
    char failure[256] = "";
    FILE *out;

    if (argc != 6) {
        fprintf(stderr, "usage: %s SETUP STEPS H LIMIT OUT.csv\n", argv[0]);
        return 2;
    }
    steps = atol(argv[2]);
    h = atof(argv[3]);
    limit = atof(argv[4]);
    if (steps < 1 || !(h > 0.0) || !(limit > 0.0)) {
        fprintf(stderr, "STEPS must be >= 1, H and LIMIT positive\n");
        return 2;
    }
    record = (double *)malloc(sizeof(double) * COLUMNS * (size_t)(steps + 1));
    if (record == NULL) {
        fprintf(stderr, "out of memory for %ld rows\n", steps + 1);
        return 2;
    }
    /* Touched here, before the timed loop: the first write of each page (a page fault, about 0.5 us per 1-ms step
     * spread over the loop) is the master's own cost, not the FMUs'. */
    memset(record, 0, sizeof(double) * COLUMNS * (size_t)(steps + 1));
    memset(units, 0, sizeof units);
    start = now();
    if (read_setup(argv[1], units, refs)) {
        rc = 2;
        goto done;
    }
    for (i = 0; i < N_ROLES; i++) {
        if (initialise(&units[i]) > STATUS_WARNING) {
            snprintf(failure, sizeof failure, "%s: initialisation failed", ROLES[i]);
            rc = 1;
            goto done;
        }
    }
    loop_start = now();
    cpu_start = clock_seconds(CLOCK_PROCESS_CPUTIME_ID);
    for (k = 0; k <= steps; k++) {
        double t = (double)k * h, *row = record + COLUMNS * k, error = 0.0;
        int diverged = 0;
#define CALL(what, call)                                                                       \
    if ((call) > STATUS_WARNING) {                                                             \
        snprintf(failure, sizeof failure, "%s failed at t = %.9g s", what, t);                   \
        rc = 1;                                                                                \
        break;                                                                                 \
    }
        CALL("plant get", get_values(p, &refs[PLANT_STATE], row, 18));
        CALL("scenario get", get_values(s, &refs[REFERENCE], row + 18, 24));
        for (i = 0; i < 6; i++) {
            double e = fabs(row[6 + i] - row[18 + i]);
            if (!(e <= limit)) { /* also NaN */
                diverged = 1;
                error = e;
            }
        }
        if (diverged) {
            snprintf(failure, sizeof failure, "pose error %.3g exceeded the divergence limit %g at t = %.9g s", error,
                     limit, t);
            break;
        }
        CALL("controller set", set_values(c, &refs[CTRL_INPUTS], row + 6, 30));
        CALL("controller doStep", do_step(c, t, h));
        CALL("controller get", get_values(c, &refs[CTRL_OUTPUTS], row + 42, 18));
        CALL("plant set", set_values(p, &refs[PLANT_INPUTS], row + 36, 12));
        CALL("plant get", get_values(p, &refs[PLANT_DQ], row + 60, 6));
        rows = k + 1;
        if (k < steps) {
            CALL("plant doStep", do_step(p, t, h));
            CALL("scenario doStep", do_step(s, t, h));
        }
#undef CALL
    }
    loop_end = now();
    cpu_end = clock_seconds(CLOCK_PROCESS_CPUTIME_ID);
    printf("rows %ld loop_s %.9f setup_s %.9f cpu_s %.9f\n", rows, loop_end - loop_start, loop_start - start,
           cpu_end - cpu_start);
    out = fopen(argv[5], "w");
    if (out == NULL) {
        fprintf(stderr, "cannot write %s\n", argv[5]);
        rc = 2;
        goto done;
    }
    fprintf(out, "time");
    for (i = 0; i < COLUMNS; i++) fprintf(out, ",c%d", i);
    fputc('\n', out);
    for (k = 0; k < rows; k++) {
        fprintf(out, "%.17g", (double)k * h);
        for (i = 0; i < COLUMNS; i++) fprintf(out, ",%.17g", record[COLUMNS * k + i]);
        fputc('\n', out);
    }
    fclose(out);
done:
    if (failure[0]) printf("failure %s\n", failure);
    for (i = 0; i < N_ROLES; i++)
        if (units[i].c != NULL) {
            units[i].terminate(units[i].c);
            units[i].free_instance(units[i].c);
        }
    for (i = 0; i < N_ROLES; i++)
        if (units[i].library != NULL) dlclose(units[i].library);
    free(record);
    return rc;
}
