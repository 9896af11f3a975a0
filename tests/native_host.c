/*
 * native_host.c -- a small FMI 2.0 co-simulation host of pus6's own, for memory checks (valgrind)
 * of the native FMUs: dlopen the binary, run several instances side by side, take, serialise,
 * restore and replay an FMU state, free everything.
 *
 *   native_host LIB.so GUID INSTANCES STEPS H [VR | VR=VALUE ...]
 *
 * Every instance is set up at t = 0 (the Real variables VR=VALUE set in initialisation mode) and
 * stepped STEPS times by H seconds; the Real variables VR are read after every step. Halfway through, instance 0's state is taken, serialised and
 * deserialised into instance 1 (if any); 10 steps are replayed from the restored state and must
 * give bit-identical values. Prints the final values of instance 0. Exit code 0 on success.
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

#include "fmi2Functions.h"

#define MAX_VR 64
#define MAX_INSTANCES 16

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

#define LOAD(name) name##TYPE *name = (name##TYPE *)dlsym(lib, #name); \
    if (name == NULL) { fprintf(stderr, "missing %s\n", #name); return 2; }
#define CHECK(call) do { fmi2Status s_ = (call); if (s_ > fmi2Warning) { \
    fprintf(stderr, "%s returned %d (line %d)\n", #call, (int)s_, __LINE__); goto fail; } } while (0)

int main(int argc, char **argv) {
    void *lib;
    fmi2Component c[MAX_INSTANCES] = {0};
    fmi2ValueReference vr[MAX_VR], set_vr[MAX_VR];
    fmi2Real set_value[MAX_VR];
    int nset = 0;
    fmi2Real values[MAX_VR], replay[MAX_VR];
    fmi2FMUstate state = NULL, copy = NULL;
    fmi2Byte *bytes = NULL;
    size_t size = 0;
    int n, steps, nvr, i, k, j, rc = 1;
    double h, t_state = 0.0;
    fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
    char name[32];

    if (argc < 6) {
        fprintf(stderr, "usage: %s LIB GUID INSTANCES STEPS H [VR ...]\n", argv[0]);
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
            set_vr[nset] = (fmi2ValueReference)ref;
            set_value[nset++] = atof(end + 1);
        } else {
            vr[nvr++] = (fmi2ValueReference)ref;
        }
    }
    if (n < 1 || n > MAX_INSTANCES || i < argc || steps < 20) {
        fprintf(stderr, "1..%d instances, at most %d value references, at least 20 steps\n", MAX_INSTANCES, MAX_VR);
        return 2;
    }
    lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (lib == NULL) {
        fprintf(stderr, "dlopen: %s\n", dlerror());
        return 2;
    }
    {
        LOAD(fmi2Instantiate) LOAD(fmi2SetupExperiment) LOAD(fmi2EnterInitializationMode)
        LOAD(fmi2ExitInitializationMode) LOAD(fmi2DoStep) LOAD(fmi2GetReal) LOAD(fmi2GetFMUstate)
        LOAD(fmi2SetFMUstate) LOAD(fmi2FreeFMUstate) LOAD(fmi2SerializedFMUstateSize)
        LOAD(fmi2SerializeFMUstate) LOAD(fmi2DeSerializeFMUstate) LOAD(fmi2Terminate) LOAD(fmi2FreeInstance)
        LOAD(fmi2Reset) LOAD(fmi2SetReal)

        for (i = 0; i < n; i++) {
            snprintf(name, sizeof name, "instance%d", i);
            c[i] = fmi2Instantiate(name, fmi2CoSimulation, argv[2], "file:///nonexistent", &callbacks, fmi2False,
                                   fmi2False);
            if (c[i] == NULL) {
                fprintf(stderr, "fmi2Instantiate failed for %s\n", name);
                goto fail;
            }
            CHECK(fmi2SetupExperiment(c[i], fmi2False, 0.0, 0.0, fmi2False, 0.0));
            CHECK(fmi2EnterInitializationMode(c[i]));
            CHECK(fmi2SetReal(c[i], set_vr, (size_t)nset, set_value));
            CHECK(fmi2ExitInitializationMode(c[i]));
        }
        for (k = 0; k < steps; k++) {
            for (i = 0; i < n; i++) {
                CHECK(fmi2DoStep(c[i], k * h, h, fmi2True));
                CHECK(fmi2GetReal(c[i], vr, (size_t)nvr, values));
            }
            if (k == steps / 2) {
                t_state = (k + 1) * h;
                CHECK(fmi2GetFMUstate(c[0], &state));
                CHECK(fmi2SerializedFMUstateSize(c[0], state, &size));
                bytes = (fmi2Byte *)malloc(size);
                CHECK(fmi2SerializeFMUstate(c[0], state, bytes, size));
                CHECK(fmi2DeSerializeFMUstate(c[n > 1 ? 1 : 0], bytes, size, &copy));
            }
        }
        /* Replay 10 steps from the state twice (once from the deserialised copy): same bits. */
        for (j = 0; j < 2; j++) {
            fmi2Component target = (j == 1 && n > 1) ? c[1] : c[0];
            CHECK(fmi2SetFMUstate(target, j == 0 ? state : copy));
            for (k = 0; k < 10; k++) CHECK(fmi2DoStep(target, t_state + k * h, h, fmi2True));
            CHECK(fmi2GetReal(target, vr, (size_t)nvr, j == 0 ? values : replay));
        }
        if (memcmp(values, replay, sizeof(fmi2Real) * (size_t)nvr) != 0) {
            fprintf(stderr, "replay from the deserialised state differs\n");
            goto fail;
        }
        CHECK(fmi2FreeFMUstate(c[0], &state));
        CHECK(fmi2FreeFMUstate(c[n > 1 ? 1 : 0], &copy));
        CHECK(fmi2Reset(c[0]));
        for (i = 0; i < nvr; i++) printf("%s%.17g", i ? " " : "", values[i]);
        printf("\n");
        rc = 0;
    fail:
        for (i = 0; i < n; i++)
            if (c[i] != NULL) {
                if (rc == 0 && i > 0) fmi2Terminate(c[i]);
                fmi2FreeInstance(c[i]);
            }
        free(bytes);
    }
    dlclose(lib);
    return rc;
}
