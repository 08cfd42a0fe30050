/* The FMI 2.0 co-simulation entry layer of hapticfmu's FMU runtime: each fmi2 function is a
 * translation into the version-neutral core (hapticfmu_runtime.h), which does the work. */
#include <stdio.h>
#include <stdlib.h>
#include "fmi2Functions.h"
#include "hapticfmu_runtime.h"

#define INSTANTIATE "fmi2Instantiate"

static void tell_host(const Instance *inst, int status, const char *category, const char *text) {
    const fmi2CallbackFunctions *cb = inst->host;
    if (!cb || !cb->logger) {
        fprintf(stderr, "%s\n", text);
        return;
    }
    /* The message is the format itself, its '%' doubled: hosts that cannot read variadic
     * arguments (ctypes callbacks, e.g. fmpy's) still see the text. */
    char format[16384];
    size_t j = 0;
    for (size_t i = 0; text[i] && j + 2 < sizeof format; i++) {
        if (text[i] == '%') format[j++] = '%';
        format[j++] = text[i];
    }
    format[j] = '\0';
    cb->logger(cb->componentEnvironment, inst->name, (fmi2Status)status, category, format);
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid,
                              fmi2String resources, const fmi2CallbackFunctions *cb,
                              fmi2Boolean visible, fmi2Boolean logging) {
    Instance *inst = instance_new(sizeof *inst, INSTANTIATE, name, logging, tell_host, cb);
    if (!inst) return NULL;
    if (type != fmi2CoSimulation) {
        instance_report(inst, "this FMU supports co-simulation only", NULL);
    } else {
        char path[PATH_MAX];
        int local = resources && resources_path(resources, path, sizeof path);
        if (instance_start(inst, local ? path : NULL, resources, guid, visible, &(Manifest){0}))
            return inst;
    }
    instance_free(inst);
    return NULL;
}

#define LIVE(inst, c, call)                     \
    Instance *inst = instance_live(c, call);    \
    if (!inst) return fmi2Error

void fmi2FreeInstance(fmi2Component c) { instance_free(c); }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String k[]) {
    (void)n;
    (void)k;
    LIVE(inst, c, "fmi2SetDebugLogging");
    inst->logging = on ? 1 : 0;
    return fmi2OK;
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean td, fmi2Real tol, fmi2Real t0,
                               fmi2Boolean sd, fmi2Real t1) {
    (void)td;
    (void)tol;
    LIVE(inst, c, "fmi2SetupExperiment");
    return (fmi2Status)instance_setup(inst, "fmi2SetupExperiment", t0, sd, t1);
}
fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    LIVE(inst, c, "fmi2EnterInitializationMode");
    return (fmi2Status)instance_enter_initialization(inst, "fmi2EnterInitializationMode");
}
fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    LIVE(inst, c, "fmi2ExitInitializationMode");
    return (fmi2Status)instance_exit_initialization(inst, "fmi2ExitInitializationMode");
}
fmi2Status fmi2Terminate(fmi2Component c) {
    LIVE(inst, c, "fmi2Terminate");
    return (fmi2Status)instance_terminate(inst, "fmi2Terminate");
}

fmi2Status fmi2Reset(fmi2Component c) { return (fmi2Status)instance_reset(c); }

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference r[], size_t n, fmi2Real v[]) {
    LIVE(inst, c, "fmi2GetReal");
    return (fmi2Status)instance_get_reals(inst, "fmi2GetReal", r, n, v);
}
fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference r[], size_t n,
                       const fmi2Real v[]) {
    LIVE(inst, c, "fmi2SetReal");
    return (fmi2Status)instance_set_reals(inst, "fmi2SetReal", r, n, v);
}
fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference r[], size_t n,
                          fmi2Integer v[]) {
    LIVE(inst, c, "fmi2GetInteger");
    return (fmi2Status)instance_get_integers(inst, "fmi2GetInteger", r, n, v);
}
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference r[], size_t n,
                          fmi2Boolean v[]) {
    LIVE(inst, c, "fmi2GetBoolean");
    return (fmi2Status)instance_get_booleans(inst, "fmi2GetBoolean", r, n, v);
}
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference r[], size_t n,
                          const fmi2Integer v[]) {
    LIVE(inst, c, "fmi2SetInteger");
    return (fmi2Status)instance_set_integers(inst, "fmi2SetInteger", r, n, v);
}
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference r[], size_t n,
                          const fmi2Boolean v[]) {
    LIVE(inst, c, "fmi2SetBoolean");
    return (fmi2Status)instance_set_booleans(inst, "fmi2SetBoolean", r, n, v);
}

/* No String variables. */
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference r[], size_t n,
                         fmi2String v[]) {
    (void)r;
    (void)v;
    return n ? (fmi2Status)instance_unsupported(c, "fmi2GetString") : fmi2OK;
}
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference r[], size_t n,
                         const fmi2String v[]) {
    (void)r;
    (void)v;
    return n ? (fmi2Status)instance_unsupported(c, "fmi2SetString") : fmi2OK;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSet) {
    (void)noSet;
    LIVE(inst, c, "fmi2DoStep");
    return (fmi2Status)instance_step(inst, "fmi2DoStep", t, h);
}

#define UNSUPPORTED(c, call) return (fmi2Status)instance_unsupported(c, call)

/* FMU state: the core's (the slave's declared, versioned bytes; see hapticfmu_runtime.c). */
fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) {
    LIVE(inst, c, "fmi2GetFMUstate");
    return (fmi2Status)instance_state_get(inst, "fmi2GetFMUstate", (SavedState **)s);
}
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) {
    LIVE(inst, c, "fmi2SetFMUstate");
    return (fmi2Status)instance_state_set(inst, "fmi2SetFMUstate", s);
}
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) {
    LIVE(inst, c, "fmi2FreeFMUstate");
    return (fmi2Status)instance_state_free(inst, "fmi2FreeFMUstate", (SavedState **)s);
}
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *n) {
    LIVE(inst, c, "fmi2SerializedFMUstateSize");
    return (fmi2Status)instance_state_size(inst, "fmi2SerializedFMUstateSize", s, n);
}
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n) {
    LIVE(inst, c, "fmi2SerializeFMUstate");
    return (fmi2Status)instance_state_serialize(inst, "fmi2SerializeFMUstate", s, (char *)b, n);
}
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n,
                                   fmi2FMUstate *s) {
    LIVE(inst, c, "fmi2DeSerializeFMUstate");
    return (fmi2Status)instance_state_deserialize(inst, "fmi2DeSerializeFMUstate",
                                                  (const char *)b, n, (SavedState **)s);
}

/* providesDirectionalDerivative and canInterpolateInputs are false in every model
 * description; asynchronous steps are unused. */
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[],
                                        size_t nu, const fmi2ValueReference z[], size_t nz,
                                        const fmi2Real dz[], fmi2Real du[]) {
    (void)u;
    (void)nu;
    (void)z;
    (void)nz;
    (void)dz;
    (void)du;
    UNSUPPORTED(c, "fmi2GetDirectionalDerivative");
}
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference r[], size_t n,
                                       const fmi2Integer o[], const fmi2Real v[]) {
    (void)r;
    (void)n;
    (void)o;
    (void)v;
    UNSUPPORTED(c, "fmi2SetRealInputDerivatives");
}
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference r[],
                                        size_t n, const fmi2Integer o[], fmi2Real v[]) {
    (void)r;
    (void)n;
    (void)o;
    (void)v;
    UNSUPPORTED(c, "fmi2GetRealOutputDerivatives");
}
fmi2Status fmi2CancelStep(fmi2Component c) { UNSUPPORTED(c, "fmi2CancelStep"); }
fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind k, fmi2Status *v) {
    (void)c;
    (void)k;
    (void)v;
    return fmi2Discard; /* only defined after fmi2DoStep returned fmi2Pending: never */
}
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind k, fmi2Real *v) {
    (void)c;
    (void)k;
    (void)v;
    return fmi2Discard;
}
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind k, fmi2Integer *v) {
    (void)c;
    (void)k;
    (void)v;
    return fmi2Discard;
}
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind k, fmi2Boolean *v) {
    (void)c;
    (void)k;
    (void)v;
    return fmi2Discard;
}
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind k, fmi2String *v) {
    (void)c;
    (void)k;
    (void)v;
    return fmi2Discard;
}
