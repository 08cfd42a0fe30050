/* The per-call cost of the FMI 2 and FMI 3 entry layers over the same core, with no Python in
 * the calls: a get of the wall's output while it is valid and a set of its two inputs, in this
 * thread's CPU time, the best of 7 runs of 1e6 calls each. Built and run by
 * master_overhead.py --fmi-versions. Usage: fmi_layers FMU2DIR FMU3DIR GUID TOKEN X V F (the
 * extracted twins of HapticWall.fmu, their GUID and token, the value references of x, v, F). */
#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include "fmi2Functions.h"
#include "fmi3Functions.h"
static void quiet(fmi2ComponentEnvironment e, fmi2String n, fmi2Status s, fmi2String c, fmi2String m, ...) {}
static double now(void) { struct timespec t; clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t); return t.tv_sec + 1e-9 * t.tv_nsec; }
int main(int argc, char **argv) {
    if (argc != 8) { printf("usage: fmi_layers FMU2DIR FMU3DIR GUID TOKEN X V F\n"); return 2; }
    char path[4096], res[4096];
    snprintf(path, sizeof path, "%s/binaries/linux64/HapticWall.so", argv[1]);
    void *l2 = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    snprintf(path, sizeof path, "%s/binaries/x86_64-linux/HapticWall.so", argv[2]);
    void *l3 = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!l2 || !l3) { printf("dlopen %s\n", dlerror()); return 1; }
    fmi2InstantiateTYPE *i2 = dlsym(l2, "fmi2Instantiate"); fmi2SetupExperimentTYPE *su2 = dlsym(l2, "fmi2SetupExperiment");
    fmi2EnterInitializationModeTYPE *en2 = dlsym(l2, "fmi2EnterInitializationMode"); fmi2ExitInitializationModeTYPE *ex2 = dlsym(l2, "fmi2ExitInitializationMode");
    fmi2GetRealTYPE *g2 = dlsym(l2, "fmi2GetReal"); fmi2SetRealTYPE *s2 = dlsym(l2, "fmi2SetReal");
    fmi3InstantiateCoSimulationTYPE *i3 = dlsym(l3, "fmi3InstantiateCoSimulation");
    fmi3EnterInitializationModeTYPE *en3 = dlsym(l3, "fmi3EnterInitializationMode"); fmi3ExitInitializationModeTYPE *ex3 = dlsym(l3, "fmi3ExitInitializationMode");
    fmi3GetFloat64TYPE *g3 = dlsym(l3, "fmi3GetFloat64"); fmi3SetFloat64TYPE *s3 = dlsym(l3, "fmi3SetFloat64");
    fmi2CallbackFunctions cb = {quiet, 0, 0, 0, 0};
    snprintf(res, sizeof res, "file://%s/resources", argv[1]);
    fmi2Component c2 = i2("w2", fmi2CoSimulation, argv[3], res, &cb, 0, 0);
    snprintf(res, sizeof res, "%s/resources/", argv[2]);
    fmi3Instance c3 = i3("w3", argv[4], res, 0, 0, 0, 0, NULL, 0, NULL, NULL, NULL);
    if (!c2 || !c3) { printf("instantiate failed\n"); return 1; }
    su2(c2, 0, 0, 0, 0, 0); en2(c2); ex2(c2); en3(c3, 0, 0, 0, 0, 0); ex3(c3);
    fmi2ValueReference in[2] = {(fmi2ValueReference)atoi(argv[5]), (fmi2ValueReference)atoi(argv[6])},
                       out[1] = {(fmi2ValueReference)atoi(argv[7])};
    double u[2] = {0.01, 0.2}, y[1];
    s2(c2, in, 2, u); s3(c3, in, 2, u, 2); g2(c2, out, 1, y); g3(c3, out, 1, y, 1);
    const long N = 1000000;
    for (int which = 0; which < 2; which++) {
        double best_get = 1e9, best_set = 1e9;
        for (int r = 0; r < 7; r++) {
            double t0 = now();
            for (long k = 0; k < N; k++) which ? g3(c3, out, 1, y, 1) : g2(c2, out, 1, y);
            double t1 = now();
            /* a set invalidates the outputs: set only (no get after), so no Python */
            for (long k = 0; k < N; k++) which ? s3(c3, in, 2, u, 2) : s2(c2, in, 2, u);
            double t2 = now();
            if (t1 - t0 < best_get) best_get = t1 - t0;
            if (t2 - t1 < best_set) best_set = t2 - t1;
            which ? g3(c3, out, 1, y, 1) : g2(c2, out, 1, y); /* valid again */
        }
        printf("FMI %d: get (1 output, valid) %.1f ns/call, set (2 inputs) %.1f ns/call\n", which ? 3 : 2, best_get / N * 1e9, best_set / N * 1e9);
    }
    return 0;
}
