/* A plain C FMI 3 host for the tests (c_host.c's twin): no Python in this process. It loads an
 * extracted FMU's binary, instantiates it for co-simulation without Event Mode, sets the given
 * inputs, takes N steps of H seconds and prints the given outputs and then the FMU's time (its
 * independent variable, value reference TIME_VR), one %.17g per line; it exits 0 only if
 * every call succeeded. What the FMU logs goes to stderr as "[category] message".
 * usage: c_host3 BINARY UNZIPDIR TOKEN N H IN_VRS IN_VALUES OUT_VRS TIME_VR [log]
 *        (comma lists, may be "-"; "log" instantiates with logging on) */
#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "fmi3Functions.h"

static void logger(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category,
                   fmi3String message) {
    (void)env;
    (void)status;
    fprintf(stderr, "[%s] %s\n", category ? category : "", message ? message : "");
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

#define LOAD(name) fmi3##name##TYPE *name = (fmi3##name##TYPE *)dlsym(lib, "fmi3" #name); \
    if (!name) { fprintf(stderr, "missing fmi3" #name "\n"); return 2; }
#define CHECK(call) if ((call) > fmi3Warning) { fprintf(stderr, "failed: " #call "\n"); return 5; }

int main(int argc, char **argv) {
    if (argc != 10 && argc != 11) { fprintf(stderr, "usage: c_host3 BINARY UNZIPDIR TOKEN N H IN_VRS IN_VALUES OUT_VRS TIME_VR [log]\n"); return 1; }
    fmi3Boolean logging = argc == 11 && strcmp(argv[10], "log") == 0;
    void *lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (!lib) { fprintf(stderr, "dlopen: %s\n", dlerror()); return 2; }
    LOAD(InstantiateCoSimulation) LOAD(EnterInitializationMode) LOAD(ExitInitializationMode)
    LOAD(SetFloat64) LOAD(GetFloat64) LOAD(DoStep) LOAD(Terminate) LOAD(FreeInstance)
    double in_vr[64], in_val[64], out_vr[64];
    size_t n_in = parse(argv[6], in_vr, 64), n_val = parse(argv[7], in_val, 64);
    size_t n_out = parse(argv[8], out_vr, 63);
    if (n_in != n_val) { fprintf(stderr, "inputs and values differ in number\n"); return 1; }
    fmi3ValueReference ivr[64], ovr[64];
    for (size_t i = 0; i < n_in; i++) ivr[i] = (fmi3ValueReference)in_vr[i];
    for (size_t i = 0; i < n_out; i++) ovr[i] = (fmi3ValueReference)out_vr[i];
    ovr[n_out] = (fmi3ValueReference)strtoul(argv[9], NULL, 10); /* the time, last */
    char resources[4096];
    snprintf(resources, sizeof resources, "%s/resources/", argv[2]);
    fmi3Instance c = InstantiateCoSimulation("host", argv[3], resources, fmi3False, logging,
                                             fmi3False, fmi3False, NULL, 0, NULL, logger, NULL);
    if (!c) { fprintf(stderr, "fmi3InstantiateCoSimulation returned NULL\n"); return 4; }
    CHECK(EnterInitializationMode(c, fmi3False, 0.0, 0.0, fmi3False, 0.0))
    CHECK(ExitInitializationMode(c))
    long n = atol(argv[4]);
    double h = strtod(argv[5], NULL);
    for (long k = 0; k < n; k++) {
        fmi3Boolean event, terminate, early;
        fmi3Float64 last;
        if (n_in) CHECK(SetFloat64(c, ivr, n_in, in_val, n_in))
        CHECK(DoStep(c, k * h, h, fmi3True, &event, &terminate, &early, &last))
        if (event || terminate || early || last != k * h + h) {
            fprintf(stderr, "fmi3DoStep: unexpected outputs at step %ld\n", k);
            return 6;
        }
    }
    double y[64];
    CHECK(GetFloat64(c, ovr, n_out + 1, y, n_out + 1))
    for (size_t i = 0; i <= n_out; i++) printf("%.17g\n", y[i]);
    CHECK(Terminate(c))
    FreeInstance(c);
    return 0;
}
