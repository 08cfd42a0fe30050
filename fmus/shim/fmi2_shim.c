/* The FMU binary hapticfmu ships on Linux: it lets a host that is not a Python process load a
 * pythonfmu FMU. pythonfmu's runtime (shipped beside it as RUNTIME) needs libpython's symbols
 * in the global namespace; a C host does not have them ("undefined symbol: _Py_NoneStruct").
 * On the first fmi2Instantiate this shim makes them available -- unless the host already has a
 * Python (then that one is used, as with stock pythonfmu) -- by loading the libpython the FMU
 * was built with (LIBPYTHON, fixed at build time) with RTLD_GLOBAL, then loads the runtime and
 * forwards every FMI 2 call to it. What it looked for is logged if it cannot be found.
 *
 * fmi2GetReal/fmi2SetReal of inputs and outputs do not go through the runtime: a hapticfmu
 * slave shares its input, output and "outputs valid" buffers (see ModelSlave._fast_io), so a
 * set is a memory write and a get calls Python only when the outputs are stale. pythonfmu's
 * runtime costs ~2 us a call plus ~0.1 us a value building Python lists; a closed loop makes
 * two such calls per component per step. */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <libgen.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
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

/* The few Python C-API functions the fast path uses, found at run time: this binary links no
 * libpython (a C host has none until load() brings it in). */
typedef struct _object PyObject;
static struct {
    int (*GILState_Ensure)(void);
    void (*GILState_Release)(int);
    PyObject *(*Import_ImportModule)(const char *);
    PyObject *(*Object_GetAttrString)(PyObject *, const char *);
    PyObject *(*Object_CallObject)(PyObject *, PyObject *);
    int (*Bytes_AsStringAndSize)(PyObject *, char **, long *);
    void (*DecRef)(PyObject *);
    void (*Err_Fetch)(PyObject **, PyObject **, PyObject **);
    void (*Err_Clear)(void);
    PyObject *(*Object_Str)(PyObject *);
    const char *(*Unicode_AsUTF8)(PyObject *);
    PyObject *(*Float_FromDouble)(double);
    PyObject *(*Tuple_Pack)(long, ...);
    PyObject *(*Object_Call)(PyObject *, PyObject *, PyObject *);
    int (*Object_IsTrue)(PyObject *);
    int (*IsInitialized)(void);
    PyObject *None;
} py;
static int py_resolved = 0;

/* What the host holds as fmi2Component: the runtime's instance and the shared buffers. */
typedef struct {
    fmi2Component inner;
    const fmi2CallbackFunctions *cb;
    char name[256];
    PyObject *refresh;  /* the slave's bound _refresh, NULL: no fast path */
    PyObject *step;     /* its bound do_step */
    double *u, *y;
    signed char *valid;
    long n_map;         /* in_slot/out_slot are indexed by value reference */
    long *in_slot, *out_slot;
} Instance;

#define INNER(c) ((c) ? ((Instance *)(c))->inner : NULL)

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
#define PY(field, symbol) \
    if (!(*(void **)&py.field = dlsym(RTLD_DEFAULT, symbol))) return 1;
    PY(GILState_Ensure, "PyGILState_Ensure") PY(GILState_Release, "PyGILState_Release")
    PY(Import_ImportModule, "PyImport_ImportModule")
    PY(Object_GetAttrString, "PyObject_GetAttrString")
    PY(Object_CallObject, "PyObject_CallObject")
    PY(Bytes_AsStringAndSize, "PyBytes_AsStringAndSize") PY(DecRef, "Py_DecRef")
    PY(Err_Fetch, "PyErr_Fetch") PY(Err_Clear, "PyErr_Clear") PY(Object_Str, "PyObject_Str")
    PY(Unicode_AsUTF8, "PyUnicode_AsUTF8") PY(Float_FromDouble, "PyFloat_FromDouble")
    PY(Tuple_Pack, "PyTuple_Pack") PY(Object_Call, "PyObject_Call")
    PY(Object_IsTrue, "PyObject_IsTrue") PY(None, "_Py_NoneStruct")
    PY(IsInitialized, "Py_IsInitialized")
#undef PY
    py_resolved = 1;
    return 1;
}

/* hapticfmu_slave.claim(): the ModelSlave constructed since the last claim, or None. Called
 * before fmi2Instantiate (to drop any other) and after it; the caller holds the GIL. */
static PyObject *claim_slave(void) {
    PyObject *module = py.Import_ImportModule("hapticfmu_slave"), *claim = NULL, *slave = NULL;
    if (module) claim = py.Object_GetAttrString(module, "claim");
    if (claim) slave = py.Object_CallObject(claim, NULL);
    if (claim) py.DecRef(claim);
    if (module) py.DecRef(module);
    if (!slave) py.Err_Clear();
    if (slave == py.None) {
        py.DecRef(slave);
        slave = NULL;
    }
    return slave;
}

/* Attach the slave to the fast path; any failure leaves the instance on the runtime's path,
 * which is slower but the same. */
static void attach_fast_io(Instance *inst) {
    int gil = py.GILState_Ensure();
    PyObject *slave = claim_slave(), *io = NULL, *bytes = NULL;
    if (slave) io = py.Object_GetAttrString(slave, "_fast_io");
    if (io) bytes = py.Object_CallObject(io, NULL);
    char *data;
    long size;
    if (bytes && py.Bytes_AsStringAndSize(bytes, &data, &size) == 0 && size >= 6 * 8) {
        long long *f = (long long *)data;
        long n_in = (long)f[3], n_out = (long)f[4], n_map = (long)f[5];
        if (size == (long)((6 + n_in + n_out) * 8) &&
            (inst->in_slot = calloc((size_t)(2 * n_map + 1), sizeof(long)))) {
            inst->out_slot = inst->in_slot + n_map;
            for (long i = 0; i < 2 * n_map; i++) inst->in_slot[i] = -1;
            for (long i = 0; i < n_in; i++) inst->in_slot[f[6 + i]] = i;
            for (long i = 0; i < n_out; i++) inst->out_slot[f[6 + n_in + i]] = i;
            inst->u = (double *)(intptr_t)f[0];
            inst->y = (double *)(intptr_t)f[1];
            inst->valid = (signed char *)(intptr_t)f[2];
            inst->n_map = n_map;
            inst->step = py.Object_GetAttrString(slave, "do_step");
            inst->refresh = inst->step ? py.Object_GetAttrString(slave, "_refresh") : NULL;
        }
    }
    if (!inst->refresh) py.Err_Clear();
    PyObject *held[] = {bytes, io, slave};
    for (int i = 0; i < 3; i++) if (held[i]) py.DecRef(held[i]);
    py.GILState_Release(gil);
}

/* Log the pending Python exception as "Type: message" (the caller holds the GIL). */
static void log_python_error(const Instance *inst, const char *call) {
    PyObject *type, *value, *trace;
    py.Err_Fetch(&type, &value, &trace);
    PyObject *name = type ? py.Object_GetAttrString(type, "__name__") : NULL;
    PyObject *text = value ? py.Object_Str(value) : NULL;
    const char *type_name = name ? py.Unicode_AsUTF8(name) : NULL;
    const char *message = text ? py.Unicode_AsUTF8(text) : NULL;
    char line[2048];
    snprintf(line, sizeof line, "%s: %s: %s", call, type_name ? type_name : "error",
             message ? message : "");
    py.Err_Clear();
    if (inst->cb && inst->cb->logger) {
        char format[4096];  /* '%' doubled, as in report() */
        size_t j = 0;
        for (size_t i = 0; line[i] && j + 2 < sizeof format; i++) {
            if (line[i] == '%') format[j++] = '%';
            format[j++] = line[i];
        }
        format[j] = '\0';
        inst->cb->logger(inst->cb->componentEnvironment, inst->name, fmi2Error,
                         "logStatusError", format);
    }
    PyObject *held[] = {name, text, type, value, trace};
    for (int i = 0; i < 5; i++) if (held[i]) py.DecRef(held[i]);
}

static void detach_fast_io(Instance *inst) {
    if (!inst->refresh && !inst->step) return;
    int gil = py.GILState_Ensure();
    if (inst->refresh) py.DecRef(inst->refresh);
    if (inst->step) py.DecRef(inst->step);
    py.GILState_Release(gil);
    inst->refresh = inst->step = NULL;
    free(inst->in_slot);
    inst->in_slot = inst->out_slot = NULL;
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
    Instance *inst = calloc(1, sizeof *inst);
    if (!inst) return NULL;
    if (py_resolved && py.IsInitialized()) {  /* forget a slave some other FMU made */
        int gil = py.GILState_Ensure();
        PyObject *stale = claim_slave();
        if (stale) py.DecRef(stale);
        py.GILState_Release(gil);
    }
    inst->inner = real.Instantiate(name, type, guid, resources, cb, visible, logging);
    if (!inst->inner) {
        free(inst);
        return NULL;
    }
    inst->cb = cb;
    snprintf(inst->name, sizeof inst->name, "%s", name ? name : "");
    if (py_resolved) attach_fast_io(inst);
    return inst;
}

void fmi2FreeInstance(fmi2Component c) {
    if (!c) return;
    Instance *inst = c;
    detach_fast_io(inst);
    real.FreeInstance(inst->inner);
    free(inst);
}

/* Every other function receives a component, so the runtime is loaded by then. */
fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String k[]) {
    return real.SetDebugLogging(INNER(c), on, n, k);
}
fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean td, fmi2Real tol, fmi2Real t0,
                               fmi2Boolean sd, fmi2Real t1) {
    return real.SetupExperiment(INNER(c), td, tol, t0, sd, t1);
}
fmi2Status fmi2EnterInitializationMode(fmi2Component c) { return real.EnterInitializationMode(INNER(c)); }
fmi2Status fmi2ExitInitializationMode(fmi2Component c) { return real.ExitInitializationMode(INNER(c)); }
fmi2Status fmi2Terminate(fmi2Component c) { return real.Terminate(INNER(c)); }
/* pythonfmu's fmi2Reset constructs a new slave object: attach to that one. */
fmi2Status fmi2Reset(fmi2Component c) {
    Instance *inst = c;
    if (!inst) return fmi2Error;
    detach_fast_io(inst);
    if (py_resolved) {
        int gil = py.GILState_Ensure();
        PyObject *stale = claim_slave();
        if (stale) py.DecRef(stale);
        py.GILState_Release(gil);
    }
    fmi2Status status = real.Reset(inst->inner);
    if (status <= fmi2Warning && py_resolved) attach_fast_io(inst);
    return status;
}
static int all_mapped(const Instance *inst, const long *slot, const fmi2ValueReference r[],
                      size_t n) {
    if (!inst->refresh) return 0;
    for (size_t i = 0; i < n; i++)
        if ((long)r[i] >= inst->n_map || slot[r[i]] < 0) return 0;
    return 1;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference r[], size_t n, fmi2Real v[]) {
    Instance *inst = c;
    if (!all_mapped(inst, inst->out_slot, r, n)) return real.GetReal(inst->inner, r, n, v);
    if (!*inst->valid) {
        int gil = py.GILState_Ensure();
        PyObject *done = py.Object_CallObject(inst->refresh, NULL);
        if (!done) {
            log_python_error(inst, "fmi2GetReal");
            py.GILState_Release(gil);
            return fmi2Error;
        }
        py.DecRef(done);
        py.GILState_Release(gil);
    }
    for (size_t i = 0; i < n; i++) v[i] = inst->y[inst->out_slot[r[i]]];
    return fmi2OK;
}
fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference r[], size_t n,
                          fmi2Integer v[]) {
    return real.GetInteger(INNER(c), r, n, v);
}
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference r[], size_t n,
                          fmi2Boolean v[]) {
    return real.GetBoolean(INNER(c), r, n, v);
}
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference r[], size_t n,
                         fmi2String v[]) {
    return real.GetString(INNER(c), r, n, v);
}
fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference r[], size_t n,
                       const fmi2Real v[]) {
    Instance *inst = c;
    if (!all_mapped(inst, inst->in_slot, r, n)) return real.SetReal(inst->inner, r, n, v);
    for (size_t i = 0; i < n; i++) inst->u[inst->in_slot[r[i]]] = v[i];
    *inst->valid = 0;
    return fmi2OK;
}
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference r[], size_t n,
                          const fmi2Integer v[]) {
    return real.SetInteger(INNER(c), r, n, v);
}
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference r[], size_t n,
                          const fmi2Boolean v[]) {
    return real.SetBoolean(INNER(c), r, n, v);
}
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference r[], size_t n,
                         const fmi2String v[]) {
    return real.SetString(INNER(c), r, n, v);
}
fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) { return real.GetFMUstate(INNER(c), s); }
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) { return real.SetFMUstate(INNER(c), s); }
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) { return real.FreeFMUstate(INNER(c), s); }
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *n) {
    return real.SerializedFMUstateSize(INNER(c), s, n);
}
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n) {
    return real.SerializeFMUstate(INNER(c), s, b, n);
}
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n,
                                   fmi2FMUstate *s) {
    return real.DeSerializeFMUstate(INNER(c), b, n, s);
}
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[],
                                        size_t nu, const fmi2ValueReference z[], size_t nz,
                                        const fmi2Real dz[], fmi2Real du[]) {
    return real.GetDirectionalDerivative(INNER(c), u, nu, z, nz, dz, du);
}
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference r[], size_t n,
                                       const fmi2Integer o[], const fmi2Real v[]) {
    return real.SetRealInputDerivatives(INNER(c), r, n, o, v);
}
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference r[],
                                        size_t n, const fmi2Integer o[], fmi2Real v[]) {
    return real.GetRealOutputDerivatives(INNER(c), r, n, o, v);
}
fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSet) {
    Instance *inst = c;
    if (!inst || !inst->step) return real.DoStep(INNER(c), t, h, noSet);
    int gil = py.GILState_Ensure();
    PyObject *tt = py.Float_FromDouble(t), *hh = py.Float_FromDouble(h);
    PyObject *args = (tt && hh) ? py.Tuple_Pack(2, tt, hh) : NULL;
    PyObject *done = args ? py.Object_Call(inst->step, args, NULL) : NULL;
    fmi2Status status = fmi2OK;
    if (!done) {
        log_python_error(inst, "fmi2DoStep");
        status = fmi2Error;
    } else if (py.Object_IsTrue(done) != 1) {
        status = fmi2Discard;  /* do_step returned False, as pythonfmu reports it */
    }
    PyObject *held[] = {done, args, hh, tt};
    for (int i = 0; i < 4; i++) if (held[i]) py.DecRef(held[i]);
    py.GILState_Release(gil);
    return status;
}
fmi2Status fmi2CancelStep(fmi2Component c) { return real.CancelStep(INNER(c)); }
fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind k, fmi2Status *v) {
    return real.GetStatus(INNER(c), k, v);
}
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind k, fmi2Real *v) {
    return real.GetRealStatus(INNER(c), k, v);
}
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind k, fmi2Integer *v) {
    return real.GetIntegerStatus(INNER(c), k, v);
}
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind k, fmi2Boolean *v) {
    return real.GetBooleanStatus(INNER(c), k, v);
}
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind k, fmi2String *v) {
    return real.GetStringStatus(INNER(c), k, v);
}
