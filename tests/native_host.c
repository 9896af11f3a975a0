/*
 * native_host.c -- a small FMI co-simulation host of pus6's own, for memory checks (valgrind) and the win64
 * DLLs (wine) of the native FMUs: dlopen the binary, run several instances side by side, take, serialise,
 * restore and replay an FMU state, free everything. FMI 2.0; FMI 3.0 when compiled with -DPUS6_FMI3.
 *
 *   native_host LIB.so GUID INSTANCES STEPS H [VR | VR:N | VR=VALUE[,VALUE...] ...]
 *
 * Every instance is set up at t = 0 (the Real variables VR=VALUE set in initialisation mode) and
 * stepped STEPS times by H seconds; the Real variables VR are read after every step. Halfway through, instance 0's state is taken, serialised and
 * deserialised into instance 1 (if any); 10 steps are replayed from the restored state and must
 * give bit-identical values. Prints the final values of instance 0. Exit code 0 on success.
 * An FMI 3.0 array variable has one value reference for all its values: VR:N reads its N values,
 * VR=V1,...,VN sets them (FMI 2.0 takes one value per reference).
 */
#ifdef _WIN32
/* The win64 build (MinGW-w64) runs the FMU's DLL under wine in the tests. */
#include <windows.h>
#define dlopen(path, flags) ((void *)LoadLibraryA(path))
#define dlsym(lib, name) ((void *)GetProcAddress((HMODULE)(lib), name))
#define dlclose(lib) FreeLibrary((HMODULE)(lib))
#define dlerror() "LoadLibrary failed"
#else
#include <dlfcn.h>
#endif
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#ifdef PUS6_FMI3
#include "fmi3Functions.h"
typedef fmi3Instance Component;
typedef fmi3ValueReference ValueReference;
typedef fmi3Float64 Real;
typedef fmi3FMUState State;
typedef fmi3Byte Byte;
typedef fmi3Status Status;
#define STATUS_WARNING fmi3Warning
#define F(name) fmi3##name
#define INSTANTIATE fmi3InstantiateCoSimulation
#define GET_STATE fmi3GetFMUState
#define SET_STATE fmi3SetFMUState
#define FREE_STATE fmi3FreeFMUState
#define STATE_SIZE fmi3SerializedFMUStateSize
#define SERIALIZE fmi3SerializeFMUState
#define DESERIALIZE fmi3DeserializeFMUState
#define GET_REALS fmi3GetFloat64
#define SET_REALS fmi3SetFloat64
#else
#include "fmi2Functions.h"
typedef fmi2Component Component;
typedef fmi2ValueReference ValueReference;
typedef fmi2Real Real;
typedef fmi2FMUstate State;
typedef fmi2Byte Byte;
typedef fmi2Status Status;
#define STATUS_WARNING fmi2Warning
#define F(name) fmi2##name
#define INSTANTIATE fmi2Instantiate
#define GET_STATE fmi2GetFMUstate
#define SET_STATE fmi2SetFMUstate
#define FREE_STATE fmi2FreeFMUstate
#define STATE_SIZE fmi2SerializedFMUstateSize
#define SERIALIZE fmi2SerializeFMUstate
#define DESERIALIZE fmi2DeSerializeFMUstate
#define GET_REALS fmi2GetReal
#define SET_REALS fmi2SetReal
#endif

#define MAX_VR 64
#define MAX_INSTANCES 16

#ifdef PUS6_FMI3
static void logger(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category, fmi3String message) {
    (void)env;
    fprintf(stderr, "[%d %s] %s\n", (int)status, category, message);
}
/* The calls whose arguments differ between the versions (nv: the number of values). */
#define NEW_INSTANCE(name, token) INSTANTIATE(name, token, NULL, fmi3False, fmi3False, fmi3False, fmi3False, NULL, 0, \
                                              NULL, logger, NULL)
#define START(c) fmi3EnterInitializationMode(c, fmi3False, 0.0, 0.0, fmi3False, 0.0)
#define GET(c, vr, nvr, values, nv) GET_REALS(c, vr, nvr, values, nv)
#define SET(c, vr, nvr, values, nv) SET_REALS(c, vr, nvr, values, nv)
#define STEP(c, t, h) fmi3DoStep(c, t, h, fmi3True, &event, &terminate, &early, &reached)
#else
static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...) {
    va_list args;
    (void)env;
    fprintf(stderr, "[%s %d %s] ", name, (int)status, category);
    va_start(args, message);
    vfprintf(stderr, message, args);
    va_end(args);
    fputc('\n', stderr);
}
#define NEW_INSTANCE(name, token) INSTANTIATE(name, fmi2CoSimulation, token, "file:///nonexistent", &callbacks, \
                                              fmi2False, fmi2False)
#define START(c) (fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0) > STATUS_WARNING \
                  ? fmi2Error : fmi2EnterInitializationMode(c))
#define GET(c, vr, nvr, values, nv) GET_REALS(c, vr, nvr, values)
#define SET(c, vr, nvr, values, nv) SET_REALS(c, vr, nvr, values)
#define STEP(c, t, h) fmi2DoStep(c, t, h, fmi2True)
#endif

/* LOAD(f): the FMU's function f as a local variable of its own name (f may be a macro, expanded first). */
#define LOAD(name) LOAD_(name)
#define LOAD_(name) name##TYPE *name = (name##TYPE *)dlsym(lib, #name); \
    if (name == NULL) { fprintf(stderr, "missing %s\n", #name); return 2; }
#define CHECK(call) do { Status s_ = (call); if (s_ > STATUS_WARNING) { \
    fprintf(stderr, "%s returned %d (line %d)\n", #call, (int)s_, __LINE__); goto fail; } } while (0)

int main(int argc, char **argv) {
    void *lib;
    Component c[MAX_INSTANCES] = {0};
    ValueReference vr[MAX_VR], set_vr[MAX_VR];
    Real set_value[MAX_VR];
    int nset = 0, nset_values = 0, nvalues = 0;
    Real values[MAX_VR], replay[MAX_VR];
    State state = NULL, copy = NULL;
    Byte *bytes = NULL;
    size_t size = 0;
    int n, steps, nvr, i, k, j, rc = 1;
    double h, t_state = 0.0;
#ifdef PUS6_FMI3
    fmi3Boolean event, terminate, early;
    fmi3Float64 reached;
#else
    fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
#endif
    char name[32];

    if (argc < 6) {
        fprintf(stderr, "usage: %s LIB GUID INSTANCES STEPS H [VR | VR:N | VR=VALUE[,VALUE...] ...]\n", argv[0]);
        return 2;
    }
    n = atoi(argv[3]);
    steps = atoi(argv[4]);
    h = atof(argv[5]);
    nvr = 0;
    for (i = 6; i < argc && nvr < MAX_VR && nset < MAX_VR; i++) {
        char *end;
        unsigned long ref = strtoul(argv[i], &end, 10);
        if (*end == '=') {
            set_vr[nset++] = (ValueReference)ref;
            do set_value[nset_values++] = strtod(end + 1, &end);
            while (*end == ',' && nset_values < MAX_VR);
        } else {
            vr[nvr++] = (ValueReference)ref;
            nvalues += *end == ':' ? atoi(end + 1) : 1;
        }
    }
    if (n < 1 || n > MAX_INSTANCES || i < argc || steps < 20 || nvalues > MAX_VR) {
        fprintf(stderr, "1..%d instances, at most %d values, at least 20 steps\n", MAX_INSTANCES, MAX_VR);
        return 2;
    }
    lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (lib == NULL) {
        fprintf(stderr, "dlopen: %s\n", dlerror());
        return 2;
    }
    {
        LOAD(INSTANTIATE) LOAD(F(EnterInitializationMode)) LOAD(F(ExitInitializationMode)) LOAD(F(DoStep))
        LOAD(GET_REALS) LOAD(SET_REALS) LOAD(GET_STATE) LOAD(SET_STATE) LOAD(FREE_STATE) LOAD(STATE_SIZE)
        LOAD(SERIALIZE) LOAD(DESERIALIZE) LOAD(F(Terminate)) LOAD(F(FreeInstance)) LOAD(F(Reset))
#ifndef PUS6_FMI3
        LOAD(fmi2SetupExperiment)
#endif

        for (i = 0; i < n; i++) {
            snprintf(name, sizeof name, "instance%d", i);
            c[i] = NEW_INSTANCE(name, argv[2]);
            if (c[i] == NULL) {
                fprintf(stderr, "instantiation failed for %s\n", name);
                goto fail;
            }
            CHECK(START(c[i]));
            CHECK(SET(c[i], set_vr, (size_t)nset, set_value, (size_t)nset_values));
            CHECK(F(ExitInitializationMode)(c[i]));
        }
        for (k = 0; k < steps; k++) {
            for (i = 0; i < n; i++) {
                CHECK(STEP(c[i], k * h, h));
                CHECK(GET(c[i], vr, (size_t)nvr, values, (size_t)nvalues));
            }
            if (k == steps / 2) {
                t_state = (k + 1) * h;
                CHECK(GET_STATE(c[0], &state));
                CHECK(STATE_SIZE(c[0], state, &size));
                bytes = (Byte *)malloc(size);
                CHECK(SERIALIZE(c[0], state, bytes, size));
                CHECK(DESERIALIZE(c[n > 1 ? 1 : 0], bytes, size, &copy));
            }
        }
        /* Replay 10 steps from the state twice (once from the deserialised copy): same bits. */
        for (j = 0; j < 2; j++) {
            Component target = (j == 1 && n > 1) ? c[1] : c[0];
            CHECK(SET_STATE(target, j == 0 ? state : copy));
            for (k = 0; k < 10; k++) CHECK(STEP(target, t_state + k * h, h));
            CHECK(GET(target, vr, (size_t)nvr, j == 0 ? values : replay, (size_t)nvalues));
        }
        if (memcmp(values, replay, sizeof(Real) * (size_t)nvalues) != 0) {
            fprintf(stderr, "replay from the deserialised state differs\n");
            goto fail;
        }
        CHECK(FREE_STATE(c[0], &state));
        CHECK(FREE_STATE(c[n > 1 ? 1 : 0], &copy));
        CHECK(F(Reset)(c[0]));
        for (i = 0; i < nvalues; i++) printf("%s%.17g", i ? " " : "", values[i]);
        printf("\n");
        rc = 0;
    fail:
        for (i = 0; i < n; i++)
            if (c[i] != NULL) {
                if (rc == 0 && i > 0) F(Terminate)(c[i]);
                F(FreeInstance)(c[i]);
            }
        free(bytes);
    }
    dlclose(lib);
    return rc;
}
