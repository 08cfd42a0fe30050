/* A minimal C FMI 3 co-simulation FMU for the tests: y = u, and fmi3DoStep returns fmi3OK with
 * terminateSimulation = true once t >= stop_time (value reference 1). Exercises the master's
 * handling of an FMU that asks to stop, which our FMUs never do. fmpy binds every fmi3
 * function, so those a co-simulation host never calls here are stubs answering fmi3Error. */
#include <stdlib.h>
#include "fmi3PlatformTypes.h"
#include "fmi3FunctionTypes.h"

#define EXPORT __attribute__((visibility("default")))

typedef struct {
    fmi3Float64 stop_time, u, time;
    fmi3InstanceEnvironment env;
    fmi3LogMessageCallback log;
} Instance;

EXPORT const char *fmi3GetVersion(void) { return "3.0"; }
EXPORT fmi3Instance fmi3InstantiateCoSimulation(
    fmi3String name, fmi3String token, fmi3String resources, fmi3Boolean visible,
    fmi3Boolean logging, fmi3Boolean eventModeUsed, fmi3Boolean earlyReturnAllowed,
    const fmi3ValueReference required[], size_t nRequired, fmi3InstanceEnvironment env,
    fmi3LogMessageCallback log, fmi3IntermediateUpdateCallback update) {
    Instance *inst = calloc(1, sizeof(Instance));
    inst->stop_time = 1e300;
    inst->env = env;
    inst->log = log;
    return inst;
}
EXPORT void fmi3FreeInstance(fmi3Instance c) { free(c); }
EXPORT fmi3Status fmi3EnterInitializationMode(fmi3Instance c, fmi3Boolean td, fmi3Float64 tol,
                                              fmi3Float64 t0, fmi3Boolean sd, fmi3Float64 t1) {
    ((Instance *)c)->time = t0;
    return fmi3OK;
}
EXPORT fmi3Status fmi3ExitInitializationMode(fmi3Instance c) { return fmi3OK; }
EXPORT fmi3Status fmi3Terminate(fmi3Instance c) { return fmi3OK; }
EXPORT fmi3Status fmi3Reset(fmi3Instance c) { return fmi3OK; }
EXPORT fmi3Status fmi3SetDebugLogging(fmi3Instance c, fmi3Boolean on, size_t n,
                                      const fmi3String k[]) { return fmi3OK; }
EXPORT fmi3Status fmi3GetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t n,
                                 fmi3Float64 v[], size_t nv) {
    Instance *inst = c;
    for (size_t i = 0; i < n; i++) /* vr 0 time, 1 stop_time, 2 u, 3 y = u */
        v[i] = vr[i] == 0 ? inst->time : vr[i] == 1 ? inst->stop_time : inst->u;
    return fmi3OK;
}
EXPORT fmi3Status fmi3SetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t n,
                                 const fmi3Float64 v[], size_t nv) {
    Instance *inst = c;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] == 1) inst->stop_time = v[i];
        else if (vr[i] == 2) inst->u = v[i];
        else return fmi3Error;
    }
    return fmi3OK;
}
EXPORT fmi3Status fmi3DoStep(fmi3Instance c, fmi3Float64 t, fmi3Float64 h, fmi3Boolean noSet,
                             fmi3Boolean *event, fmi3Boolean *terminate, fmi3Boolean *early,
                             fmi3Float64 *last) {
    Instance *inst = c;
    *event = *early = fmi3False;
    *terminate = t >= inst->stop_time - 1e-12;
    if (*terminate) inst->log(inst->env, fmi3OK, "logAll", "asked to stop");
    inst->time = *last = t + h;
    return fmi3OK;
}

#define STUB(name) EXPORT fmi3Status name(void) { return fmi3Error; }
STUB(fmi3InstantiateModelExchange) STUB(fmi3InstantiateScheduledExecution)
STUB(fmi3EnterEventMode) STUB(fmi3GetFloat32) STUB(fmi3GetInt8) STUB(fmi3GetUInt8)
STUB(fmi3GetInt16) STUB(fmi3GetUInt16) STUB(fmi3GetInt32) STUB(fmi3GetUInt32)
STUB(fmi3GetInt64) STUB(fmi3GetUInt64) STUB(fmi3GetBoolean) STUB(fmi3GetString)
STUB(fmi3GetBinary) STUB(fmi3GetClock) STUB(fmi3SetFloat32) STUB(fmi3SetInt8)
STUB(fmi3SetUInt8) STUB(fmi3SetInt16) STUB(fmi3SetUInt16) STUB(fmi3SetInt32)
STUB(fmi3SetUInt32) STUB(fmi3SetInt64) STUB(fmi3SetUInt64) STUB(fmi3SetBoolean)
STUB(fmi3SetString) STUB(fmi3SetBinary) STUB(fmi3SetClock)
STUB(fmi3GetNumberOfVariableDependencies) STUB(fmi3GetVariableDependencies)
STUB(fmi3GetFMUState) STUB(fmi3SetFMUState) STUB(fmi3FreeFMUState)
STUB(fmi3SerializedFMUStateSize) STUB(fmi3SerializeFMUState) STUB(fmi3DeserializeFMUState)
STUB(fmi3GetDirectionalDerivative) STUB(fmi3GetAdjointDerivative)
STUB(fmi3EnterConfigurationMode) STUB(fmi3ExitConfigurationMode) STUB(fmi3GetIntervalDecimal)
STUB(fmi3GetIntervalFraction) STUB(fmi3GetShiftDecimal) STUB(fmi3GetShiftFraction)
STUB(fmi3SetIntervalDecimal) STUB(fmi3SetIntervalFraction) STUB(fmi3SetShiftDecimal)
STUB(fmi3SetShiftFraction) STUB(fmi3EvaluateDiscreteStates) STUB(fmi3UpdateDiscreteStates)
STUB(fmi3EnterContinuousTimeMode) STUB(fmi3CompletedIntegratorStep) STUB(fmi3SetTime)
STUB(fmi3SetContinuousStates) STUB(fmi3GetContinuousStateDerivatives)
STUB(fmi3GetEventIndicators) STUB(fmi3GetContinuousStates)
STUB(fmi3GetNominalsOfContinuousStates) STUB(fmi3GetNumberOfEventIndicators)
STUB(fmi3GetNumberOfContinuousStates) STUB(fmi3EnterStepMode) STUB(fmi3GetOutputDerivatives)
STUB(fmi3ActivateModelPartition)
