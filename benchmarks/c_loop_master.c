/*
 * c_loop_master.c -- pus6's closed loop (scenario -> controller -> plant) run by a small C master
 * over the three native FMUs: the loop of pus6.fmi.master._master_loop (Gauss-Seidel) without Python,
 * to measure the real-time factor the FMUs reach in a C host.
 *
 *   c_loop_master SETUP STEPS H LIMIT OUT.csv
 *
 * SETUP is a text file written by benchmarks/c_loop_master.py, one item a line:
 *   fmu ROLE LIBRARY GUID          ROLE is scenario, controller or plant (all three required)
 *   real ROLE VR VALUE             a Real parameter, set before initialisation
 *   integer ROLE VR VALUE          an Integer parameter
 *   refs GROUP N VR1 ... VRN       the value references of one signal group (names below)
 * The groups and the columns of the record they fill or read (as pus6.fmi.master.RECORD_COLUMNS):
 *   plant_state (x, x_dot, d: 0-17), reference (x_d, x_d_dot, x_d_ddot, wrench: 18-41),
 *   ctrl_state (x, x_dot <- 0-11), ctrl_reference (<- 18-35), ctrl_outputs (tau, dq_hat, s: 42-59),
 *   plant_inputs (wrench, tau <- 36-47), plant_dq (dq: 60-65).
 * Per communication point k: plant state and reference are read; the loop stops if the pose
 * error exceeds LIMIT (m or rad; also NaN), as pus6's master does; the controller reads the
 * plant state and the reference and steps; the plant gets the forces and the wrench, dq is read;
 * plant and scenario step (not after the last point). STEPS + 1 rows are recorded in memory and
 * written to OUT.csv at the end (time, then the 66 columns, %.17g: exact).
 * Prints "rows R loop_s W setup_s S cpu_s C" (wall time of the loop and of the setup, CPU time of
 * the loop) and, if the run failed, a line "failure ...". Exit code 0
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

#include "fmi2Functions.h"

#define COLUMNS 66
#define MAX_REFS 32
enum { SCENARIO, CONTROLLER, PLANT, N_ROLES };
static const char *ROLES[N_ROLES] = {"scenario", "controller", "plant"};
enum { PLANT_STATE, REFERENCE, CTRL_STATE, CTRL_REFERENCE, CTRL_OUTPUTS, PLANT_INPUTS, PLANT_DQ, N_GROUPS };
static const char *GROUPS[N_GROUPS] = {"plant_state", "reference", "ctrl_state", "ctrl_reference",
                                       "ctrl_outputs", "plant_inputs", "plant_dq"};
static const int GROUP_SIZE[N_GROUPS] = {18, 24, 12, 18, 18, 12, 6};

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

static int load(Unit *u, const char *role, const char *path, const char *guid, const fmi2CallbackFunctions *callbacks) {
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
    u->c = u->instantiate(role, fmi2CoSimulation, guid, "file:///nonexistent", callbacks, fmi2False, fmi2False);
    if (u->c == NULL) {
        fprintf(stderr, "fmi2Instantiate failed for %s\n", role);
        return 1;
    }
    return 0;
}

/* Reads SETUP: loads and instantiates the FMUs, sets the parameters, fills the groups. */
static int read_setup(const char *file, Unit units[N_ROLES], fmi2ValueReference refs[N_GROUPS][MAX_REFS],
                      const fmi2CallbackFunctions *callbacks) {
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
            if (load(&units[role], a, path, guid, callbacks)) goto bad;
        } else if (strcmp(kind, "real") == 0 || strcmp(kind, "integer") == 0) {
            unsigned vr;
            double value;
            fmi2Status status;
            if (fscanf(f, "%63s %u %lf", a, &vr, &value) != 3 || (role = role_index(a)) < 0 || units[role].c == NULL)
                goto bad;
            if (kind[0] == 'r') {
                fmi2Real v = value;
                status = units[role].set_real(units[role].c, &vr, 1, &v);
            } else {
                fmi2Integer v = (fmi2Integer)value;
                status = units[role].set_integer(units[role].c, &vr, 1, &v);
            }
            if (status > fmi2Warning) {
                fprintf(stderr, "setting %s parameter %u = %g failed\n", a, vr, value);
                goto bad;
            }
        } else if (strcmp(kind, "refs") == 0) {
            int n, group = -1;
            if (fscanf(f, "%63s %d", a, &n) != 2) goto bad;
            for (i = 0; i < N_GROUPS; i++)
                if (strcmp(a, GROUPS[i]) == 0) group = i;
            if (group < 0 || n != GROUP_SIZE[group]) {
                fprintf(stderr, "group %s: unknown, or not %d references\n", a, group < 0 ? 0 : GROUP_SIZE[group]);
                goto bad;
            }
            for (i = 0; i < n; i++)
                if (fscanf(f, "%u", &refs[group][i]) != 1) goto bad;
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
    fmi2ValueReference refs[N_GROUPS][MAX_REFS];
    fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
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
    memset(units, 0, sizeof units);
    start = now();
    if (read_setup(argv[1], units, refs, &callbacks)) {
        rc = 2;
        goto done;
    }
    for (i = 0; i < N_ROLES; i++) {
        Unit *u = &units[i];
        if (u->setup(u->c, fmi2False, 0.0, 0.0, fmi2False, 0.0) > fmi2Warning || u->enter(u->c) > fmi2Warning ||
            u->exit_init(u->c) > fmi2Warning) {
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
    if ((call) > fmi2Warning) {                                                                \
        snprintf(failure, sizeof failure, "%s failed at t = %.9g s", what, t);                   \
        rc = 1;                                                                                \
        break;                                                                                 \
    }
        CALL("plant fmi2GetReal", p->get_real(p->c, refs[PLANT_STATE], 18, row));
        CALL("scenario fmi2GetReal", s->get_real(s->c, refs[REFERENCE], 24, row + 18));
        for (i = 0; i < 6; i++) {
            double e = fabs(row[i] - row[18 + i]);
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
        CALL("controller fmi2SetReal", c->set_real(c->c, refs[CTRL_STATE], 12, row));
        CALL("controller fmi2SetReal", c->set_real(c->c, refs[CTRL_REFERENCE], 18, row + 18));
        CALL("controller doStep", c->do_step(c->c, t, h, fmi2True));
        CALL("controller fmi2GetReal", c->get_real(c->c, refs[CTRL_OUTPUTS], 18, row + 42));
        CALL("plant fmi2SetReal", p->set_real(p->c, refs[PLANT_INPUTS], 12, row + 36));
        CALL("plant fmi2GetReal", p->get_real(p->c, refs[PLANT_DQ], 6, row + 60));
        rows = k + 1;
        if (k < steps) {
            CALL("plant doStep", p->do_step(p->c, t, h, fmi2True));
            CALL("scenario doStep", s->do_step(s->c, t, h, fmi2True));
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
