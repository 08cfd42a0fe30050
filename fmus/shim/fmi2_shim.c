/* The FMU binary hapticfmu ships on Linux: it lets a host that is not a Python process load a
 * pythonfmu FMU. pythonfmu's runtime (shipped beside it as RUNTIME) needs libpython's symbols
 * in the global namespace; a C host does not have them ("undefined symbol: _Py_NoneStruct").
 * On the first fmi2Instantiate this shim makes them available -- unless the host already has a
 * Python (then that one is used, as with stock pythonfmu) -- by loading the libpython the FMU
 * was built with (LIBPYTHON, fixed at build time) with RTLD_GLOBAL, then loads the runtime and
 * forwards every FMI 2 call to it. What it looked for is logged if it cannot be found. */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <libgen.h>
#include <stdio.h>
#include <string.h>
#include "fmi2Functions.h"

#ifndef LIBPYTHON
#error "build with -DLIBPYTHON=\"/path/to/libpython3.x.so\""
#endif
#ifndef GUID
#error "build with -DGUID=\"the modelDescription's guid\""
#endif
#define RUNTIME "pythonfmu-runtime.so"

#define FMI2_FUNCTIONS(X) \
    X(SetDebugLogging) X(Instantiate) X(FreeInstance) X(SetupExperiment) \
    X(EnterInitializationMode) X(ExitInitializationMode) X(Terminate) X(Reset) \
    X(GetReal) X(GetInteger) X(GetBoolean) X(GetString) \
    X(SetReal) X(SetInteger) X(SetBoolean) X(SetString) \
    X(GetFMUstate) X(SetFMUstate) X(FreeFMUstate) X(SerializedFMUstateSize) \
    X(SerializeFMUstate) X(DeSerializeFMUstate) X(GetDirectionalDerivative) \
    X(SetRealInputDerivatives) X(GetRealOutputDerivatives) X(DoStep) X(CancelStep) \
    X(GetStatus) X(GetRealStatus) X(GetIntegerStatus) X(GetBooleanStatus) X(GetStringStatus)

static struct {
#define FIELD(name) fmi2##name##TYPE *name;
    FMI2_FUNCTIONS(FIELD)
#undef FIELD
} real;
static void *runtime = NULL;

static void report(const fmi2CallbackFunctions *cb, fmi2String instance, const char *what,
                   const char *detail) {
    char message[2048], format[4096];
    snprintf(message, sizeof message, "hapticfmu: %s: %s", what, detail ? detail : "");
    /* The message is the format itself, its '%' doubled: hosts that cannot read variadic
     * arguments (ctypes callbacks, e.g. fmpy's) still see the text. */
    size_t j = 0;
    for (size_t i = 0; message[i] && j + 2 < sizeof format; i++) {
        if (message[i] == '%') format[j++] = '%';
        format[j++] = message[i];
    }
    format[j] = '\0';
    if (cb && cb->logger)
        cb->logger(cb->componentEnvironment, instance, fmi2Fatal, "logStatusFatal", format);
    else
        fprintf(stderr, "%s\n", message);
}

static int load(const fmi2CallbackFunctions *cb, fmi2String instance) {
    if (runtime) return 1;
    if (!dlsym(RTLD_DEFAULT, "Py_IsInitialized")) {  /* no Python in this process yet */
        if (!dlopen(LIBPYTHON, RTLD_NOW | RTLD_GLOBAL)) {
            report(cb, instance, "cannot load the Python library this FMU was built with, "
                   LIBPYTHON, dlerror());
            return 0;
        }
    }
    Dl_info self;
    if (!dladdr((void *)&load, &self) || !self.dli_fname) {
        report(cb, instance, "cannot locate the FMU's own binary", dlerror());
        return 0;
    }
    char path[4096];
    snprintf(path, sizeof path, "%s", self.dli_fname);
    char location[4096];
    snprintf(location, sizeof location, "%s/" RUNTIME, dirname(path));
    void *handle = dlopen(location, RTLD_NOW | RTLD_LOCAL);
    if (!handle) {
        report(cb, instance, "cannot load the pythonfmu runtime", dlerror());
        return 0;
    }
#define RESOLVE(name) \
    real.name = (fmi2##name##TYPE *)dlsym(handle, "fmi2" #name); \
    if (!real.name) { report(cb, instance, "the runtime lacks fmi2" #name, location); return 0; }
    FMI2_FUNCTIONS(RESOLVE)
#undef RESOLVE
    runtime = handle;
    return 1;
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid,
                              fmi2String resources, const fmi2CallbackFunctions *cb,
                              fmi2Boolean visible, fmi2Boolean logging) {
    if (!guid || strcmp(guid, GUID) != 0) {  /* pythonfmu's runtime would not check */
        report(cb, name, "GUID mismatch: the modelDescription.xml given is not this binary's, "
               "which expects " GUID "; the host passed", guid ? guid : "(null)");
        return NULL;
    }
    if (!load(cb, name)) return NULL;
    return real.Instantiate(name, type, guid, resources, cb, visible, logging);
}

void fmi2FreeInstance(fmi2Component c) { if (runtime) real.FreeInstance(c); }

/* Every other function receives a component, so the runtime is loaded by then. */
fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String k[]) {
    return real.SetDebugLogging(c, on, n, k);
}
fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean td, fmi2Real tol, fmi2Real t0,
                               fmi2Boolean sd, fmi2Real t1) {
    return real.SetupExperiment(c, td, tol, t0, sd, t1);
}
fmi2Status fmi2EnterInitializationMode(fmi2Component c) { return real.EnterInitializationMode(c); }
fmi2Status fmi2ExitInitializationMode(fmi2Component c) { return real.ExitInitializationMode(c); }
fmi2Status fmi2Terminate(fmi2Component c) { return real.Terminate(c); }
fmi2Status fmi2Reset(fmi2Component c) { return real.Reset(c); }
fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference r[], size_t n, fmi2Real v[]) {
    return real.GetReal(c, r, n, v);
}
fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference r[], size_t n,
                          fmi2Integer v[]) {
    return real.GetInteger(c, r, n, v);
}
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference r[], size_t n,
                          fmi2Boolean v[]) {
    return real.GetBoolean(c, r, n, v);
}
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference r[], size_t n,
                         fmi2String v[]) {
    return real.GetString(c, r, n, v);
}
fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference r[], size_t n,
                       const fmi2Real v[]) {
    return real.SetReal(c, r, n, v);
}
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference r[], size_t n,
                          const fmi2Integer v[]) {
    return real.SetInteger(c, r, n, v);
}
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference r[], size_t n,
                          const fmi2Boolean v[]) {
    return real.SetBoolean(c, r, n, v);
}
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference r[], size_t n,
                         const fmi2String v[]) {
    return real.SetString(c, r, n, v);
}
fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) { return real.GetFMUstate(c, s); }
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) { return real.SetFMUstate(c, s); }
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) { return real.FreeFMUstate(c, s); }
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *n) {
    return real.SerializedFMUstateSize(c, s, n);
}
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n) {
    return real.SerializeFMUstate(c, s, b, n);
}
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n,
                                   fmi2FMUstate *s) {
    return real.DeSerializeFMUstate(c, b, n, s);
}
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[],
                                        size_t nu, const fmi2ValueReference z[], size_t nz,
                                        const fmi2Real dz[], fmi2Real du[]) {
    return real.GetDirectionalDerivative(c, u, nu, z, nz, dz, du);
}
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference r[], size_t n,
                                       const fmi2Integer o[], const fmi2Real v[]) {
    return real.SetRealInputDerivatives(c, r, n, o, v);
}
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference r[],
                                        size_t n, const fmi2Integer o[], fmi2Real v[]) {
    return real.GetRealOutputDerivatives(c, r, n, o, v);
}
fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSet) {
    return real.DoStep(c, t, h, noSet);
}
fmi2Status fmi2CancelStep(fmi2Component c) { return real.CancelStep(c); }
fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind k, fmi2Status *v) {
    return real.GetStatus(c, k, v);
}
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind k, fmi2Real *v) {
    return real.GetRealStatus(c, k, v);
}
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind k, fmi2Integer *v) {
    return real.GetIntegerStatus(c, k, v);
}
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind k, fmi2Boolean *v) {
    return real.GetBooleanStatus(c, k, v);
}
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind k, fmi2String *v) {
    return real.GetStringStatus(c, k, v);
}
