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

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSet) {
    (void)noSet;
    LIVE(inst, c, "fmi2DoStep");
    return (fmi2Status)instance_step(inst, "fmi2DoStep", t, h);
}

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

/* Every call this FMU does not support, in one place: an fmi2Error that logs "CALL: not
 * supported by this FMU". providesDirectionalDerivative and canInterpolateInputs are false in
 * every model description and asynchronous steps are unused. There are no String variables
 * (no values is fine). The status queries are defined only after fmi2DoStep returned
 * fmi2Pending, which it never does: fmi2Discard. Their parameters go unused by nature. */
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wunused-parameter"
#define UNSUPPORTED(name, params) \
    fmi2Status name params { return (fmi2Status)instance_unsupported(c, #name); }
#define NO_VARIABLES(name, params) \
    fmi2Status name params { return n ? (fmi2Status)instance_unsupported(c, #name) : fmi2OK; }
#define NO_STATUS(name, type) \
    fmi2Status name(fmi2Component c, const fmi2StatusKind k, type *v) { return fmi2Discard; }

UNSUPPORTED(fmi2GetDirectionalDerivative,
            (fmi2Component c, const fmi2ValueReference u[], size_t nu,
             const fmi2ValueReference z[], size_t nz, const fmi2Real dz[], fmi2Real du[]))
UNSUPPORTED(fmi2SetRealInputDerivatives, (fmi2Component c, const fmi2ValueReference r[],
                                          size_t n, const fmi2Integer o[], const fmi2Real v[]))
UNSUPPORTED(fmi2GetRealOutputDerivatives, (fmi2Component c, const fmi2ValueReference r[],
                                           size_t n, const fmi2Integer o[], fmi2Real v[]))
UNSUPPORTED(fmi2CancelStep, (fmi2Component c))
NO_VARIABLES(fmi2GetString,
             (fmi2Component c, const fmi2ValueReference r[], size_t n, fmi2String v[]))
NO_VARIABLES(fmi2SetString,
             (fmi2Component c, const fmi2ValueReference r[], size_t n, const fmi2String v[]))
NO_STATUS(fmi2GetStatus, fmi2Status)
NO_STATUS(fmi2GetRealStatus, fmi2Real)
NO_STATUS(fmi2GetIntegerStatus, fmi2Integer)
NO_STATUS(fmi2GetBooleanStatus, fmi2Boolean)
NO_STATUS(fmi2GetStringStatus, fmi2String)
#pragma GCC diagnostic pop
