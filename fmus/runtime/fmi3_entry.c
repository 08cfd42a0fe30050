/* The FMI 3.0 co-simulation entry layer of hapticfmu's FMU runtime: each fmi3 function is a
 * translation into the version-neutral core (hapticfmu_runtime.h), which does the work, as for
 * FMI 2 (fmi2_entry.c).
 *
 * What FMI 3 adds is handled here: the independent variable `time` (its value reference is in
 * the manifest; the slave's time, which a restored state brings back too; it cannot be set),
 * an nValues argument that
 * must equal the number of value references (every variable is a scalar), fmi3Boolean as a
 * one-byte bool, the step's output flags (never an event, an early return or a request to
 * stop), the logger that takes the message as it is (not a format), and every function the
 * standard declares, those of no variable type or interface we have answering fmi3Error.
 * FMU state is the core's, as for FMI 2.
 * Co-simulation only, without Event Mode (hasEventMode="false"). */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "fmi3Functions.h"
#include "hapticfmu_runtime.h"

typedef struct {
    Instance core;
    fmi3InstanceEnvironment environment;
    fmi3LogMessageCallback log_message;
    long time_vr; /* the independent variable's value reference (-1: none) */
} Instance3;

static void tell_host(const Instance *inst, int status, const char *category, const char *text) {
    const Instance3 *self = (const Instance3 *)inst;
    if (self->log_message)
        self->log_message(self->environment, (fmi3Status)status, category, text);
    else
        fprintf(stderr, "%s\n", text);
}

const char *fmi3GetVersion(void) { return fmi3Version; }

static Instance3 *made(fmi3String name, fmi3Boolean logging, fmi3InstanceEnvironment env,
                       fmi3LogMessageCallback log_message) {
    Instance3 *self = (Instance3 *)instance_new(sizeof *self, "fmi3InstantiateCoSimulation",
                                                name, logging, tell_host, NULL);
    if (self) {
        self->environment = env;
        self->log_message = log_message;
        self->time_vr = -1;
    }
    return self;
}

/* The resources directory: FMI 3 passes a path with a trailing separator; a file: URI (what
 * FMI 2 passes) is taken too. NULL when there is none. */
static const char *resources_dir(const char *given, char *out, size_t size) {
    if (!given) return NULL;
    if (strncmp(given, "file:", 5) == 0) return resources_path(given, out, size) ? out : NULL;
    size_t n = strlen(given);
    if (n == 0 || n >= size) return NULL;
    memcpy(out, given, n + 1);
    while (n > 1 && out[n - 1] == '/') out[--n] = '\0';
    return out;
}

fmi3Instance fmi3InstantiateCoSimulation(
    fmi3String name, fmi3String token, fmi3String resources, fmi3Boolean visible,
    fmi3Boolean logging, fmi3Boolean eventModeUsed, fmi3Boolean earlyReturnAllowed,
    const fmi3ValueReference required[], size_t nRequired, fmi3InstanceEnvironment env,
    fmi3LogMessageCallback log_message, fmi3IntermediateUpdateCallback intermediateUpdate) {
    /* No event ever happens and no step returns early: Event Mode, early returns and
     * intermediate updates are never used, whatever the host offers. */
    (void)eventModeUsed;
    (void)earlyReturnAllowed;
    (void)required;
    (void)nRequired;
    (void)intermediateUpdate;
    Instance3 *self = made(name, logging, env, log_message);
    if (!self) return NULL;
    char path[PATH_MAX];
    Manifest manifest;
    if (instance_start(&self->core, resources_dir(resources, path, sizeof path), resources,
                       token, visible, &manifest)) {
        self->time_vr = manifest.time_vr;
        return self;
    }
    instance_free(self);
    return NULL;
}

static fmi3Instance co_simulation_only(fmi3String name, fmi3Boolean logging,
                                       fmi3InstanceEnvironment env,
                                       fmi3LogMessageCallback log_message) {
    Instance3 *self = made(name, logging, env, log_message);
    if (self) instance_report(&self->core, "this FMU supports co-simulation only", NULL);
    instance_free(self);
    return NULL;
}
fmi3Instance fmi3InstantiateModelExchange(fmi3String name, fmi3String token,
                                          fmi3String resources, fmi3Boolean visible,
                                          fmi3Boolean logging, fmi3InstanceEnvironment env,
                                          fmi3LogMessageCallback log_message) {
    (void)token;
    (void)resources;
    (void)visible;
    return co_simulation_only(name, logging, env, log_message);
}
fmi3Instance fmi3InstantiateScheduledExecution(
    fmi3String name, fmi3String token, fmi3String resources, fmi3Boolean visible,
    fmi3Boolean logging, fmi3InstanceEnvironment env, fmi3LogMessageCallback log_message,
    fmi3ClockUpdateCallback clockUpdate, fmi3LockPreemptionCallback lockPreemption,
    fmi3UnlockPreemptionCallback unlockPreemption) {
    (void)token;
    (void)resources;
    (void)visible;
    (void)clockUpdate;
    (void)lockPreemption;
    (void)unlockPreemption;
    return co_simulation_only(name, logging, env, log_message);
}

#define LIVE(self, c, call)                                   \
    Instance3 *self = (Instance3 *)instance_live(c, call);    \
    if (!self) return fmi3Error

void fmi3FreeInstance(fmi3Instance c) { instance_free(c); }

fmi3Status fmi3SetDebugLogging(fmi3Instance c, fmi3Boolean on, size_t n,
                               const fmi3String categories[]) {
    (void)n;
    (void)categories;
    LIVE(self, c, "fmi3SetDebugLogging");
    self->core.logging = on ? 1 : 0;
    return fmi3OK;
}

fmi3Status fmi3EnterInitializationMode(fmi3Instance c, fmi3Boolean toleranceDefined,
                                       fmi3Float64 tolerance, fmi3Float64 start,
                                       fmi3Boolean stopDefined, fmi3Float64 stop) {
    (void)toleranceDefined;
    (void)tolerance;
    const char *call = "fmi3EnterInitializationMode";
    LIVE(self, c, call);
    int status = instance_setup(&self->core, call, start, stopDefined, stop);
    if (status > STATUS_WARNING) return (fmi3Status)status;
    int entered = instance_enter_initialization(&self->core, call);
    return (fmi3Status)(entered > status ? entered : status);
}
fmi3Status fmi3ExitInitializationMode(fmi3Instance c) {
    LIVE(self, c, "fmi3ExitInitializationMode");
    return (fmi3Status)instance_exit_initialization(&self->core, "fmi3ExitInitializationMode");
}
/* Without Event Mode an instance is in Step Mode once initialized: nothing to do. */
fmi3Status fmi3EnterStepMode(fmi3Instance c) {
    LIVE(self, c, "fmi3EnterStepMode");
    (void)self;
    return fmi3OK;
}
fmi3Status fmi3Terminate(fmi3Instance c) {
    LIVE(self, c, "fmi3Terminate");
    return (fmi3Status)instance_terminate(&self->core, "fmi3Terminate");
}
fmi3Status fmi3Reset(fmi3Instance c) { return (fmi3Status)instance_reset(c); }

/* 1 if nValues is the number of value references (scalars only), else 0, logged. */
static int scalars(const Instance3 *self, const char *call, size_t n, size_t n_values) {
    if (n_values == n) return 1;
    char why[160];
    snprintf(why, sizeof why, "nValues %zu for %zu value references: every variable of this FMU "
             "is a scalar", n_values, n);
    instance_fail(&self->core, call, why);
    return 0;
}

static int mentions_time(const Instance3 *self, const fmi3ValueReference r[], size_t n) {
    if (self->time_vr < 0 || !r) return 0;
    for (size_t i = 0; i < n; i++)
        if ((long)r[i] == self->time_vr) return 1;
    return 0;
}

fmi3Status fmi3GetFloat64(fmi3Instance c, const fmi3ValueReference r[], size_t n,
                          fmi3Float64 v[], size_t n_values) {
    const char *call = "fmi3GetFloat64";
    LIVE(self, c, call);
    if (!scalars(self, call, n, n_values)) return fmi3Error;
    if (!mentions_time(self, r, n)) return (fmi3Status)instance_get_reals(&self->core, call, r, n, v);
    if (!instance_arrays_given(&self->core, call, n, r, v)) return fmi3Error;
    for (size_t i = 0; i < n; i++) { /* the time among other variables: one at a time */
        int status = STATUS_OK;
        if ((long)r[i] == self->time_vr) status = instance_time(&self->core, call, &v[i]);
        else status = instance_get_reals(&self->core, call, &r[i], 1, &v[i]);
        if (status > STATUS_WARNING) return (fmi3Status)status;
    }
    return fmi3OK;
}
fmi3Status fmi3SetFloat64(fmi3Instance c, const fmi3ValueReference r[], size_t n,
                          const fmi3Float64 v[], size_t n_values) {
    const char *call = "fmi3SetFloat64";
    LIVE(self, c, call);
    if (!scalars(self, call, n, n_values)) return fmi3Error;
    if (mentions_time(self, r, n)) {
        instance_fail(&self->core, call, "time is the independent variable: it cannot be set");
        return fmi3Error;
    }
    return (fmi3Status)instance_set_reals(&self->core, call, r, n, v);
}
fmi3Status fmi3GetInt32(fmi3Instance c, const fmi3ValueReference r[], size_t n,
                        fmi3Int32 v[], size_t n_values) {
    LIVE(self, c, "fmi3GetInt32");
    if (!scalars(self, "fmi3GetInt32", n, n_values)) return fmi3Error;
    return (fmi3Status)instance_get_integers(&self->core, "fmi3GetInt32", r, n, v);
}
fmi3Status fmi3SetInt32(fmi3Instance c, const fmi3ValueReference r[], size_t n,
                        const fmi3Int32 v[], size_t n_values) {
    LIVE(self, c, "fmi3SetInt32");
    if (!scalars(self, "fmi3SetInt32", n, n_values)) return fmi3Error;
    return (fmi3Status)instance_set_integers(&self->core, "fmi3SetInt32", r, n, v);
}

/* fmi3Boolean is a one-byte bool; the core's booleans are ints. */
static int *booleans(const Instance3 *self, const char *call, size_t n, const void *r,
                     const void *v) {
    if (!instance_arrays_given(&self->core, call, n, r, v)) return NULL;
    int *values = calloc(n + 1, sizeof *values);
    if (!values) instance_fail(&self->core, call, "out of memory");
    return values;
}
fmi3Status fmi3GetBoolean(fmi3Instance c, const fmi3ValueReference r[], size_t n,
                          fmi3Boolean v[], size_t n_values) {
    const char *call = "fmi3GetBoolean";
    LIVE(self, c, call);
    int *values = scalars(self, call, n, n_values) ? booleans(self, call, n, r, v) : NULL;
    if (!values) return fmi3Error;
    int status = instance_get_booleans(&self->core, call, r, n, values);
    for (size_t i = 0; status <= STATUS_WARNING && i < n; i++) v[i] = values[i] != 0;
    free(values);
    return (fmi3Status)status;
}
fmi3Status fmi3SetBoolean(fmi3Instance c, const fmi3ValueReference r[], size_t n,
                          const fmi3Boolean v[], size_t n_values) {
    const char *call = "fmi3SetBoolean";
    LIVE(self, c, call);
    int *values = scalars(self, call, n, n_values) ? booleans(self, call, n, r, v) : NULL;
    if (!values) return fmi3Error;
    for (size_t i = 0; i < n; i++) values[i] = v[i] ? 1 : 0;
    int status = instance_set_booleans(&self->core, call, r, n, values);
    free(values);
    return (fmi3Status)status;
}

fmi3Status fmi3DoStep(fmi3Instance c, fmi3Float64 t, fmi3Float64 h, fmi3Boolean noSet,
                      fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation,
                      fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime) {
    (void)noSet;
    LIVE(self, c, "fmi3DoStep");
    int status = instance_step(&self->core, "fmi3DoStep", t, h);
    if (eventHandlingNeeded) *eventHandlingNeeded = fmi3False;
    if (terminateSimulation) *terminateSimulation = fmi3False;
    if (earlyReturn) *earlyReturn = fmi3False;
    if (lastSuccessfulTime) *lastSuccessfulTime = status <= STATUS_WARNING ? t + h : t;
    return (fmi3Status)status;
}

/* FMU state: the core's, as for FMI 2 (the slave's declared, versioned bytes, its time among
 * them); canGetAndSetFMUState and canSerializeFMUState are true. */
fmi3Status fmi3GetFMUState(fmi3Instance c, fmi3FMUState *s) {
    LIVE(self, c, "fmi3GetFMUState");
    return (fmi3Status)instance_state_get(&self->core, "fmi3GetFMUState", (SavedState **)s);
}
fmi3Status fmi3SetFMUState(fmi3Instance c, fmi3FMUState s) {
    LIVE(self, c, "fmi3SetFMUState");
    return (fmi3Status)instance_state_set(&self->core, "fmi3SetFMUState", s);
}
fmi3Status fmi3FreeFMUState(fmi3Instance c, fmi3FMUState *s) {
    LIVE(self, c, "fmi3FreeFMUState");
    return (fmi3Status)instance_state_free(&self->core, "fmi3FreeFMUState", (SavedState **)s);
}
fmi3Status fmi3SerializedFMUStateSize(fmi3Instance c, fmi3FMUState s, size_t *size) {
    LIVE(self, c, "fmi3SerializedFMUStateSize");
    return (fmi3Status)instance_state_size(&self->core, "fmi3SerializedFMUStateSize", s, size);
}
fmi3Status fmi3SerializeFMUState(fmi3Instance c, fmi3FMUState s, fmi3Byte b[], size_t size) {
    LIVE(self, c, "fmi3SerializeFMUState");
    return (fmi3Status)instance_state_serialize(&self->core, "fmi3SerializeFMUState", s,
                                                (char *)b, size);
}
fmi3Status fmi3DeserializeFMUState(fmi3Instance c, const fmi3Byte b[], size_t size,
                                   fmi3FMUState *s) {
    LIVE(self, c, "fmi3DeserializeFMUState");
    return (fmi3Status)instance_state_deserialize(&self->core, "fmi3DeserializeFMUState",
                                                  (const char *)b, size, (SavedState **)s);
}

/* Every call this FMU does not support, in one place: an fmi3Error that logs "CALL: not
 * supported by this FMU". No per-element dependencies, derivatives, configuration mode,
 * clocks, events, Model Exchange or Scheduled Execution (all declared absent); for the types
 * it has no variable of, no values is fine. Their parameters go unused by nature. */
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wunused-parameter"
#define UNSUPPORTED(name, params) \
    fmi3Status name params { return (fmi3Status)instance_unsupported(c, #name); }
#define NO_VARIABLES(name, params) \
    fmi3Status name params { return n ? (fmi3Status)instance_unsupported(c, #name) : fmi3OK; }
#define NO_VALUES(Type, ctype)                                                          \
    NO_VARIABLES(fmi3Get##Type, (fmi3Instance c, const fmi3ValueReference r[], size_t n, \
                                 ctype v[], size_t nv))                                  \
    NO_VARIABLES(fmi3Set##Type, (fmi3Instance c, const fmi3ValueReference r[], size_t n, \
                                 const ctype v[], size_t nv))
#define DERIVATIVE(name)                                                                   \
    UNSUPPORTED(name, (fmi3Instance c, const fmi3ValueReference unknowns[], size_t nUnknowns, \
                       const fmi3ValueReference knowns[], size_t nKnowns,                  \
                       const fmi3Float64 seed[], size_t nSeed, fmi3Float64 sensitivity[],  \
                       size_t nSensitivity))
#define STATE_VECTOR(name, qualifier) \
    UNSUPPORTED(name, (fmi3Instance c, qualifier fmi3Float64 values[], size_t n))
#define MODE_CHANGE(name) UNSUPPORTED(name, (fmi3Instance c))

NO_VALUES(Float32, fmi3Float32)
NO_VALUES(Int8, fmi3Int8)
NO_VALUES(UInt8, fmi3UInt8)
NO_VALUES(Int16, fmi3Int16)
NO_VALUES(UInt16, fmi3UInt16)
NO_VALUES(UInt32, fmi3UInt32)
NO_VALUES(Int64, fmi3Int64)
NO_VALUES(UInt64, fmi3UInt64)
NO_VALUES(String, fmi3String)
NO_VARIABLES(fmi3GetBinary, (fmi3Instance c, const fmi3ValueReference r[], size_t n,
                             size_t sizes[], fmi3Binary v[], size_t nv))
NO_VARIABLES(fmi3SetBinary, (fmi3Instance c, const fmi3ValueReference r[], size_t n,
                             const size_t sizes[], const fmi3Binary v[], size_t nv))
NO_VARIABLES(fmi3GetClock,
             (fmi3Instance c, const fmi3ValueReference r[], size_t n, fmi3Clock v[]))
NO_VARIABLES(fmi3SetClock,
             (fmi3Instance c, const fmi3ValueReference r[], size_t n, const fmi3Clock v[]))

UNSUPPORTED(fmi3GetNumberOfVariableDependencies,
            (fmi3Instance c, fmi3ValueReference r, size_t *n))
UNSUPPORTED(fmi3GetVariableDependencies,
            (fmi3Instance c, fmi3ValueReference dependent, size_t elements[],
             fmi3ValueReference independents[], size_t independentElements[],
             fmi3DependencyKind kinds[], size_t n))
DERIVATIVE(fmi3GetDirectionalDerivative)
DERIVATIVE(fmi3GetAdjointDerivative)
UNSUPPORTED(fmi3GetOutputDerivatives,
            (fmi3Instance c, const fmi3ValueReference r[], size_t n, const fmi3Int32 orders[],
             fmi3Float64 v[], size_t nv))
MODE_CHANGE(fmi3EnterConfigurationMode)
MODE_CHANGE(fmi3ExitConfigurationMode)
MODE_CHANGE(fmi3EnterEventMode)
MODE_CHANGE(fmi3EvaluateDiscreteStates)
MODE_CHANGE(fmi3EnterContinuousTimeMode)
UNSUPPORTED(fmi3GetIntervalDecimal,
            (fmi3Instance c, const fmi3ValueReference r[], size_t n, fmi3Float64 intervals[],
             fmi3IntervalQualifier q[]))
UNSUPPORTED(fmi3GetIntervalFraction,
            (fmi3Instance c, const fmi3ValueReference r[], size_t n, fmi3UInt64 counters[],
             fmi3UInt64 resolutions[], fmi3IntervalQualifier q[]))
UNSUPPORTED(fmi3GetShiftDecimal,
            (fmi3Instance c, const fmi3ValueReference r[], size_t n, fmi3Float64 shifts[]))
UNSUPPORTED(fmi3GetShiftFraction,
            (fmi3Instance c, const fmi3ValueReference r[], size_t n, fmi3UInt64 counters[],
             fmi3UInt64 resolutions[]))
UNSUPPORTED(fmi3SetIntervalDecimal, (fmi3Instance c, const fmi3ValueReference r[], size_t n,
                                     const fmi3Float64 intervals[]))
UNSUPPORTED(fmi3SetIntervalFraction,
            (fmi3Instance c, const fmi3ValueReference r[], size_t n,
             const fmi3UInt64 counters[], const fmi3UInt64 resolutions[]))
UNSUPPORTED(fmi3SetShiftDecimal, (fmi3Instance c, const fmi3ValueReference r[], size_t n,
                                  const fmi3Float64 shifts[]))
UNSUPPORTED(fmi3SetShiftFraction,
            (fmi3Instance c, const fmi3ValueReference r[], size_t n,
             const fmi3UInt64 counters[], const fmi3UInt64 resolutions[]))
UNSUPPORTED(fmi3UpdateDiscreteStates,
            (fmi3Instance c, fmi3Boolean *needUpdate, fmi3Boolean *terminate,
             fmi3Boolean *nominalsChanged, fmi3Boolean *valuesChanged,
             fmi3Boolean *nextDefined, fmi3Float64 *next))
UNSUPPORTED(fmi3CompletedIntegratorStep, (fmi3Instance c, fmi3Boolean noSet,
                                          fmi3Boolean *enterEventMode, fmi3Boolean *terminate))
UNSUPPORTED(fmi3SetTime, (fmi3Instance c, fmi3Float64 time))
STATE_VECTOR(fmi3SetContinuousStates, const)
STATE_VECTOR(fmi3GetContinuousStateDerivatives, )
STATE_VECTOR(fmi3GetEventIndicators, )
STATE_VECTOR(fmi3GetContinuousStates, )
STATE_VECTOR(fmi3GetNominalsOfContinuousStates, )
UNSUPPORTED(fmi3GetNumberOfEventIndicators, (fmi3Instance c, size_t *n))
UNSUPPORTED(fmi3GetNumberOfContinuousStates, (fmi3Instance c, size_t *n))
UNSUPPORTED(fmi3ActivateModelPartition,
            (fmi3Instance c, fmi3ValueReference clock, fmi3Float64 activationTime))
#pragma GCC diagnostic pop
