/* A plain C FMI 2 host for the tests: no Python in this process. It loads an extracted FMU's
 * binary, instantiates it, sets the given inputs, takes N steps of H seconds and prints the
 * given outputs, one %.17g per line; it exits 0 only if every call succeeded. What the FMU logs
 * goes to stderr as "[instance] message".
 * usage: c_host BINARY UNZIPDIR GUID N H IN_VRS IN_VALUES OUT_VRS [log]
 *        (comma lists, may be "-"; "log" instantiates with logging on)
 * With C_HOST_STATE=1 it also saves the FMU state at step N/2, serializes it, restores it
 * from the bytes and takes the second half again: the outputs must repeat to the bit (else
 * exit 6), and the bytes one short must be refused (else exit 7). */
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <stdint.h>
#include <string.h>
#include "fmi2Functions.h"

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                   fmi2String category, fmi2String message, ...) {
    va_list args;  /* FMI: the message is a printf format */
    va_start(args, message);
    fprintf(stderr, "[%s] ", name ? name : "");
    vfprintf(stderr, message ? message : "", args);
    fputc('\n', stderr);
    va_end(args);
}

static size_t parse(const char *text, double *out, size_t max) {
    size_t n = 0;
    if (strcmp(text, "-") == 0) return 0;
    char *copy = strdup(text), *save = NULL;
    for (char *tok = strtok_r(copy, ",", &save); tok && n < max; tok = strtok_r(NULL, ",", &save))
        out[n++] = strtod(tok, NULL);
    free(copy);
    return n;
}

#define LOAD(name) fmi2##name##TYPE *name = (fmi2##name##TYPE *)dlsym(lib, "fmi2" #name); \
    if (!name) { fprintf(stderr, "missing fmi2" #name "\n"); return 2; }
#define CHECK(call) if ((call) > fmi2Warning) { fprintf(stderr, "failed: " #call "\n"); return 5; }

int main(int argc, char **argv) {
    if (argc != 9 && argc != 10) { fprintf(stderr, "usage: c_host BINARY UNZIPDIR GUID N H IN_VRS IN_VALUES OUT_VRS [log]\n"); return 1; }
    fmi2Boolean logging = argc == 10 && strcmp(argv[9], "log") == 0;
    void *lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (!lib) { fprintf(stderr, "dlopen: %s\n", dlerror()); return 2; }
    LOAD(Instantiate) LOAD(SetupExperiment) LOAD(EnterInitializationMode)
    LOAD(ExitInitializationMode) LOAD(SetReal) LOAD(GetReal) LOAD(DoStep) LOAD(Terminate)
    LOAD(FreeInstance)
    double in_vr[64], in_val[64], out_vr[64];
    size_t n_in = parse(argv[6], in_vr, 64), n_val = parse(argv[7], in_val, 64);
    size_t n_out = parse(argv[8], out_vr, 64);
    if (n_in != n_val) { fprintf(stderr, "inputs and values differ in number\n"); return 1; }
    fmi2ValueReference ivr[64], ovr[64];
    for (size_t i = 0; i < n_in; i++) ivr[i] = (fmi2ValueReference)in_vr[i];
    for (size_t i = 0; i < n_out; i++) ovr[i] = (fmi2ValueReference)out_vr[i];
    fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
    char resources[4096];
    snprintf(resources, sizeof resources, "file://%s/resources", argv[2]);
    fmi2Component c = Instantiate("host", fmi2CoSimulation, argv[3], resources, &callbacks,
                                  fmi2False, logging);
    if (!c) { fprintf(stderr, "fmi2Instantiate returned NULL\n"); return 4; }
    CHECK(SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0))
    CHECK(EnterInitializationMode(c))
    CHECK(ExitInitializationMode(c))
    long n = atol(argv[4]);
    double h = strtod(argv[5], NULL);
    const char *state = getenv("C_HOST_STATE");
    int with_state = state && strcmp(state, "1") == 0;
    fmi2FMUstate saved = NULL;
    for (long k = 0; k < n; k++) {
        if (with_state && k == n / 2) {
            LOAD(GetFMUstate)
            CHECK(GetFMUstate(c, &saved))
        }
        if (n_in) CHECK(SetReal(c, ivr, n_in, in_val))
        CHECK(DoStep(c, k * h, h, fmi2True))
    }
    double y[64];
    CHECK(GetReal(c, ovr, n_out, y))
    if (with_state) {
        LOAD(SetFMUstate) LOAD(FreeFMUstate) LOAD(SerializedFMUstateSize)
        LOAD(SerializeFMUstate) LOAD(DeSerializeFMUstate)
        size_t size = 0;
        CHECK(SerializedFMUstateSize(c, saved, &size))
        fmi2Byte *bytes = malloc(size);
        CHECK(SerializeFMUstate(c, saved, bytes, size))
        CHECK(FreeFMUstate(c, &saved))
        fmi2FMUstate bad = NULL;
        if (DeSerializeFMUstate(c, bytes, size - 1, &bad) != fmi2Error || bad) return 7;
        CHECK(DeSerializeFMUstate(c, bytes, size, &saved))
        CHECK(SetFMUstate(c, saved))
        CHECK(FreeFMUstate(c, &saved))
        free(bytes);
        for (long k = n / 2; k < n; k++) {
            if (n_in) CHECK(SetReal(c, ivr, n_in, in_val))
            CHECK(DoStep(c, k * h, h, fmi2True))
        }
        double again[64];
        CHECK(GetReal(c, ovr, n_out, again))
        if (memcmp(y, again, n_out * sizeof *y)) { fprintf(stderr, "state: differs\n"); return 6; }
        fprintf(stderr, "state: %zu bytes, repeated\n", size);
    }
    for (size_t i = 0; i < n_out; i++) printf("%.17g\n", y[i]);
    CHECK(Terminate(c))
    FreeInstance(c);
    return 0;
}
