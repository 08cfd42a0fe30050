/* The FMI 2.0 co-simulation binary of every hapticfmu FMU on Linux: it runs the FMU's Python
 * slave (a ModelSlave of resources/hapticfmu_slave.py) in place of pythonfmu's C++ runtime.
 *
 * Why our own: pythonfmu 0.7.0's runtime needs libpython's symbols already global (a C host
 * fails with "undefined symbol: _Py_NoneStruct"), crashes when it re-imports a module it has
 * imported before (a refcount bug), finalizes Python at exit (numpy then aborts the host), and
 * costs ~2 us per call plus ~0.1 us per value building Python lists.
 *
 * Here: on the first fmi2Instantiate the library links no libpython; if the process has no
 * Python it loads the one the FMU was built with (LIBPYTHON, fixed at build time) with global
 * symbols, initializes it and releases the GIL; Python is never finalized. Every call takes the
 * GIL with PyGILState_Ensure, so any host thread may call. The slave shares its input, output
 * and "outputs valid" buffers (ModelSlave._fast_io): fmi2SetReal of inputs is a memory write,
 * fmi2GetReal of outputs calls Python only when the outputs are stale. What it looked for is
 * logged whenever something cannot be found. */
#define _GNU_SOURCE
#include <dlfcn.h>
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

/* The Python C-API functions used, found at run time (see load_python). */
typedef struct _object PyObject;
static struct {
    int (*IsInitialized)(void);
    void (*InitializeEx)(int);
    void *(*Eval_SaveThread)(void);
    int (*GILState_Ensure)(void);
    void (*GILState_Release)(int);
    PyObject *(*Import_ImportModule)(const char *);
    PyObject *(*Object_GetAttrString)(PyObject *, const char *);
    PyObject *(*Object_CallObject)(PyObject *, PyObject *);
    PyObject *(*Object_CallMethod)(PyObject *, const char *, const char *, ...);
    PyObject *(*Object_Call)(PyObject *, PyObject *, PyObject *);
    int (*Object_IsTrue)(PyObject *);
    PyObject *(*Object_Str)(PyObject *);
    int (*Bytes_AsStringAndSize)(PyObject *, char **, long *);
    PyObject *(*Float_FromDouble)(double);
    PyObject *(*Tuple_Pack)(long, ...);
    const char *(*Unicode_AsUTF8)(PyObject *);
    void (*DecRef)(PyObject *);
    void (*Err_Fetch)(PyObject **, PyObject **, PyObject **);
    void (*Err_Clear)(void);
    PyObject *None;
} py;
static int python_ready = 0;

typedef struct {
    char name[256];
    char resources[4096];
    const fmi2CallbackFunctions *cb;
    int logging;
    PyObject *slave;
    PyObject *step;     /* bound do_step */
    PyObject *refresh;  /* bound _refresh */
    double *u, *y;      /* the slave's input and output buffers */
    signed char *valid; /* [0] nonzero: y holds the current outputs; [1]: log pending */
    long n_map;         /* in_slot/out_slot are indexed by value reference */
    long *in_slot, *out_slot;
} Instance;

static void log_text(const fmi2CallbackFunctions *cb, fmi2String instance, fmi2Status status,
                     const char *category, const char *text) {
    /* The message is the format itself, its '%' doubled: hosts that cannot read variadic
     * arguments (ctypes callbacks, e.g. fmpy's) still see the text. */
    char format[16384];
    size_t j = 0;
    for (size_t i = 0; text[i] && j + 2 < sizeof format; i++) {
        if (text[i] == '%') format[j++] = '%';
        format[j++] = text[i];
    }
    format[j] = '\0';
    if (cb && cb->logger)
        cb->logger(cb->componentEnvironment, instance, status, category, format);
    else
        fprintf(stderr, "%s\n", text);
}

static void report(const fmi2CallbackFunctions *cb, fmi2String instance, const char *what,
                   const char *detail) {
    char message[8192];
    snprintf(message, sizeof message, "hapticfmu: %s: %s", what, detail ? detail : "");
    log_text(cb, instance, fmi2Fatal, "logStatusFatal", message);
}

/* Log the pending Python exception as "call: Type: message" (the caller holds the GIL). */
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
    log_text(inst->cb, inst->name, fmi2Error, "logStatusError", line);
    PyObject *held[] = {name, text, type, value, trace};
    for (int i = 0; i < 5; i++) if (held[i]) py.DecRef(held[i]);
}

/* Forward what the slave logged (ModelSlave._take_log: "status\x1fcategory\x1ftext\x1e"...). */
static void forward_log(const Instance *inst) {
    if (inst->valid && !inst->valid[1]) return; /* nothing logged since the last call */
    PyObject *records = py.Object_CallMethod(inst->slave, "_take_log", "(i)", inst->logging);
    char *data;
    long size;
    if (!records || py.Bytes_AsStringAndSize(records, &data, &size) != 0) {
        py.Err_Clear();
        if (records) py.DecRef(records);
        return;
    }
    for (char *record = data; record < data + size;) {
        char *end = memchr(record, '\x1e', (size_t)(data + size - record));
        if (!end) break;
        *end = '\0';
        char *category = strchr(record, '\x1f');
        char *text = category ? strchr(category + 1, '\x1f') : NULL;
        if (text) {
            *category++ = '\0';
            *text++ = '\0';
            log_text(inst->cb, inst->name, (fmi2Status)atoi(record), category, text);
        }
        record = end + 1;
    }
    py.DecRef(records);
}

static int load_python(const fmi2CallbackFunctions *cb, fmi2String instance) {
    if (python_ready) return 1;
    if (!dlsym(RTLD_DEFAULT, "Py_IsInitialized")) { /* no Python in this process yet */
        if (!dlopen(LIBPYTHON, RTLD_NOW | RTLD_GLOBAL)) {
            report(cb, instance, "cannot load the Python library this FMU was built with, "
                   LIBPYTHON, dlerror());
            return 0;
        }
    }
#define PY(field, symbol)                                                          \
    if (!(*(void **)&py.field = dlsym(RTLD_DEFAULT, symbol))) {                    \
        report(cb, instance, "the Python library lacks " symbol, LIBPYTHON);       \
        return 0;                                                                  \
    }
    PY(IsInitialized, "Py_IsInitialized") PY(InitializeEx, "Py_InitializeEx")
    PY(Eval_SaveThread, "PyEval_SaveThread")
    PY(GILState_Ensure, "PyGILState_Ensure") PY(GILState_Release, "PyGILState_Release")
    PY(Import_ImportModule, "PyImport_ImportModule")
    PY(Object_GetAttrString, "PyObject_GetAttrString")
    PY(Object_CallObject, "PyObject_CallObject")
    /* The Py_ssize_t flavour: "y#" lengths are Py_ssize_t (PY_SSIZE_T_CLEAN). */
    if (!(*(void **)&py.Object_CallMethod = dlsym(RTLD_DEFAULT, "_PyObject_CallMethod_SizeT")))
        PY(Object_CallMethod, "PyObject_CallMethod")
    PY(Object_Call, "PyObject_Call") PY(Object_IsTrue, "PyObject_IsTrue")
    PY(Object_Str, "PyObject_Str") PY(Bytes_AsStringAndSize, "PyBytes_AsStringAndSize")
    PY(Float_FromDouble, "PyFloat_FromDouble") PY(Tuple_Pack, "PyTuple_Pack")
    PY(Unicode_AsUTF8, "PyUnicode_AsUTF8") PY(DecRef, "Py_DecRef")
    PY(Err_Fetch, "PyErr_Fetch") PY(Err_Clear, "PyErr_Clear") PY(None, "_Py_NoneStruct")
#undef PY
    if (!py.IsInitialized()) {
        py.InitializeEx(0);   /* no signal handlers: the host owns them */
        py.Eval_SaveThread(); /* release the GIL; every call takes it with GILState_Ensure */
    }
    python_ready = 1;
    return 1;
}

/* "file:///a/b%20c" -> "/a/b c". */
static int resources_path(const char *uri, char *out, size_t size) {
    const char *p = uri;
    if (strncmp(p, "file://", 7) == 0) p += 7;
    else if (strncmp(p, "file:", 5) == 0) p += 5;
    if (strncmp(p, "localhost/", 10) == 0) p += 9;
    size_t j = 0;
    for (; *p && j + 1 < size; p++) {
        if (p[0] == '%' && p[1] && p[2]) {
            char hex[3] = {p[1], p[2], 0};
            out[j++] = (char)strtol(hex, NULL, 16);
            p += 2;
        } else {
            out[j++] = *p;
        }
    }
    out[j] = '\0';
    while (j > 1 && out[j - 1] == '/') out[--j] = '\0';
    return j > 0;
}

/* Shared buffers and value-reference maps from ModelSlave._fast_io (int64: u, y, valid,
 * n_in, n_out, n_map, input vrs, output vrs); without them every call goes through Python. */
static void attach_fast_io(Instance *inst) {
    PyObject *bytes = py.Object_CallMethod(inst->slave, "_fast_io", NULL);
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
        }
    }
    py.Err_Clear();
    if (bytes) py.DecRef(bytes);
}

static void release_slave(Instance *inst) {
    PyObject *held[] = {inst->refresh, inst->step, inst->slave};
    for (int i = 0; i < 3; i++) if (held[i]) py.DecRef(held[i]);
    inst->refresh = inst->step = inst->slave = NULL;
    free(inst->in_slot);
    inst->in_slot = inst->out_slot = NULL;
    inst->n_map = 0;
}

/* sys.path.insert(0, dir), or with add = 0 sys.path.remove(dir). The resources are on the path
 * only while the slave is constructed (its packages are imported by then): sys.path does not
 * grow with every reset, and processes the host spawns later import no FMU's bundled copies. */
static int resources_on_path(const char *dir, int add) {
    PyObject *sys = py.Import_ImportModule("sys");
    PyObject *sys_path = sys ? py.Object_GetAttrString(sys, "path") : NULL;
    PyObject *done = !sys_path ? NULL
                     : add ? py.Object_CallMethod(sys_path, "insert", "(is)", 0, dir)
                           : py.Object_CallMethod(sys_path, "remove", "(s)", dir);
    PyObject *held[] = {done, sys_path, sys};
    for (int i = 0; i < 3; i++) if (held[i]) py.DecRef(held[i]);
    if (!done && !add) py.Err_Clear();  /* the slave took it off itself: nothing to undo */
    return done != NULL;
}

/* Construct the slave (hapticfmu_slave.instantiate); the caller holds the GIL. */
static int create_slave(Instance *inst, fmi2Boolean visible) {
    char path[4200];
    snprintf(path, sizeof path, "%s/slavemodule.txt", inst->resources);
    FILE *file = fopen(path, "r");
    char module[256] = "";
    if (!file || !fgets(module, sizeof module, file)) {
        if (file) fclose(file);
        report(inst->cb, inst->name, "cannot read the slave module's name from", path);
        return 0;
    }
    fclose(file);
    module[strcspn(module, "\r\n")] = '\0';
    int on_path = resources_on_path(inst->resources, 1);
    PyObject *adapter = on_path ? py.Import_ImportModule("hapticfmu_slave") : NULL;
    if (!adapter) {
        log_python_error(inst, "fmi2Instantiate");
        report(inst->cb, inst->name, "cannot import hapticfmu_slave from", inst->resources);
        if (on_path) resources_on_path(inst->resources, 0);
        return 0;
    }
    inst->slave = py.Object_CallMethod(adapter, "instantiate", "(sssi)", module, inst->name,
                                       inst->resources, (int)visible);
    py.DecRef(adapter);
    if (!inst->slave) log_python_error(inst, "fmi2Instantiate");
    resources_on_path(inst->resources, 0);
    if (!inst->slave) return 0;
    inst->step = py.Object_GetAttrString(inst->slave, "do_step");
    inst->refresh = py.Object_GetAttrString(inst->slave, "_refresh");
    if (!inst->step || !inst->refresh) {
        log_python_error(inst, "fmi2Instantiate");
        return 0;
    }
    attach_fast_io(inst);
    forward_log(inst);
    return 1;
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid,
                              fmi2String resources, const fmi2CallbackFunctions *cb,
                              fmi2Boolean visible, fmi2Boolean logging) {
    if (!guid || strcmp(guid, GUID) != 0) {
        report(cb, name, "GUID mismatch: the modelDescription.xml given is not this binary's, "
               "which expects " GUID "; the host passed", guid ? guid : "(null)");
        return NULL;
    }
    if (type != fmi2CoSimulation) {
        report(cb, name, "this FMU supports co-simulation only", "");
        return NULL;
    }
    if (!load_python(cb, name)) return NULL;
    Instance *inst = calloc(1, sizeof *inst);
    if (!inst) return NULL;
    snprintf(inst->name, sizeof inst->name, "%s", name ? name : "");
    inst->cb = cb;
    inst->logging = logging ? 1 : 0;
    if (!resources || !resources_path(resources, inst->resources, sizeof inst->resources)) {
        report(cb, name, "no resource location given", resources ? resources : "(null)");
        free(inst);
        return NULL;
    }
    int gil = py.GILState_Ensure();
    int ok = create_slave(inst, visible);
    if (!ok) release_slave(inst);
    py.GILState_Release(gil);
    if (!ok) {
        free(inst);
        return NULL;
    }
    return inst;
}

void fmi2FreeInstance(fmi2Component c) {
    if (!c) return;
    int gil = py.GILState_Ensure();
    release_slave(c);
    py.GILState_Release(gil);
    free(c);
}

/* A slave method call with the GIL held, its log forwarded; its result tells the status. */
#define CALL(inst, call, ...)                                                            \
    do {                                                                                 \
        int gil_ = py.GILState_Ensure();                                                 \
        PyObject *result_ = py.Object_CallMethod((inst)->slave, __VA_ARGS__);            \
        fmi2Status status_ = fmi2OK;                                                     \
        if (!result_) {                                                                  \
            log_python_error((inst), call);                                              \
            status_ = fmi2Error;                                                         \
        } else {                                                                         \
            py.DecRef(result_);                                                          \
        }                                                                                \
        forward_log(inst);                                                               \
        py.GILState_Release(gil_);                                                       \
        return status_;                                                                  \
    } while (0)

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String k[]) {
    (void)n;
    (void)k;
    ((Instance *)c)->logging = on ? 1 : 0;
    return fmi2OK;
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean td, fmi2Real tol, fmi2Real t0,
                               fmi2Boolean sd, fmi2Real t1) {
    (void)td;
    (void)tol;
    Instance *inst = c;
    if (sd) CALL(inst, "fmi2SetupExperiment", "setup_experiment", "(dd)", t0, t1);
    CALL(inst, "fmi2SetupExperiment", "setup_experiment", "(d)", t0);
}
fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    CALL((Instance *)c, "fmi2EnterInitializationMode", "enter_initialization_mode", NULL);
}
fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    CALL((Instance *)c, "fmi2ExitInitializationMode", "exit_initialization_mode", NULL);
}
fmi2Status fmi2Terminate(fmi2Component c) {
    CALL((Instance *)c, "fmi2Terminate", "terminate", NULL);
}

fmi2Status fmi2Reset(fmi2Component c) {
    Instance *inst = c;
    int gil = py.GILState_Ensure();
    release_slave(inst);
    int ok = create_slave(inst, fmi2False);
    py.GILState_Release(gil);
    return ok ? fmi2OK : fmi2Error;
}

static int all_mapped(const Instance *inst, const long *slot, const fmi2ValueReference r[],
                      size_t n) {
    if (!inst->n_map) return 0;
    for (size_t i = 0; i < n; i++)
        if ((long)r[i] >= inst->n_map || slot[r[i]] < 0) return 0;
    return 1;
}

/* Any other get or set: value references and values as bytes through ModelSlave._get_values
 * and _set_values ("r" Real, "i" Integer, "b" Boolean). */
static fmi2Status get_values(Instance *inst, const char *call, const char *kind,
                             const fmi2ValueReference r[], size_t n, void *out, size_t width) {
    int gil = py.GILState_Ensure();
    PyObject *result = py.Object_CallMethod(inst->slave, "_get_values", "(sy#)", kind,
                                            (const char *)r, (long)(n * sizeof *r));
    fmi2Status status = fmi2OK;
    char *data;
    long size;
    if (!result || py.Bytes_AsStringAndSize(result, &data, &size) != 0 ||
        (size_t)size != n * width) {
        log_python_error(inst, call);
        status = fmi2Error;
    } else {
        memcpy(out, data, n * width);
    }
    if (result) py.DecRef(result);
    forward_log(inst);
    py.GILState_Release(gil);
    return status;
}

static fmi2Status set_values(Instance *inst, const char *call, const char *kind,
                             const fmi2ValueReference r[], size_t n, const void *in,
                             size_t width) {
    int gil = py.GILState_Ensure();
    PyObject *result = py.Object_CallMethod(inst->slave, "_set_values", "(sy#y#)", kind,
                                            (const char *)r, (long)(n * sizeof *r),
                                            (const char *)in, (long)(n * width));
    fmi2Status status = fmi2OK;
    if (!result) {
        log_python_error(inst, call);
        status = fmi2Error;
    } else {
        py.DecRef(result);
    }
    forward_log(inst);
    py.GILState_Release(gil);
    return status;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference r[], size_t n, fmi2Real v[]) {
    Instance *inst = c;
    if (!all_mapped(inst, inst->out_slot, r, n))
        return get_values(inst, "fmi2GetReal", "r", r, n, v, sizeof *v);
    if (!*inst->valid) {
        int gil = py.GILState_Ensure();
        PyObject *done = py.Object_CallObject(inst->refresh, NULL);
        if (!done) log_python_error(inst, "fmi2GetReal");
        else py.DecRef(done);
        py.GILState_Release(gil);
        if (!done) return fmi2Error;
    }
    for (size_t i = 0; i < n; i++) v[i] = inst->y[inst->out_slot[r[i]]];
    return fmi2OK;
}
fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference r[], size_t n,
                       const fmi2Real v[]) {
    Instance *inst = c;
    if (!all_mapped(inst, inst->in_slot, r, n))
        return set_values(inst, "fmi2SetReal", "r", r, n, v, sizeof *v);
    for (size_t i = 0; i < n; i++) inst->u[inst->in_slot[r[i]]] = v[i];
    *inst->valid = 0;
    return fmi2OK;
}
fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference r[], size_t n,
                          fmi2Integer v[]) {
    return get_values(c, "fmi2GetInteger", "i", r, n, v, sizeof *v);
}
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference r[], size_t n,
                          fmi2Boolean v[]) {
    return get_values(c, "fmi2GetBoolean", "b", r, n, v, sizeof *v);
}
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference r[], size_t n,
                          const fmi2Integer v[]) {
    return set_values(c, "fmi2SetInteger", "i", r, n, v, sizeof *v);
}
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference r[], size_t n,
                          const fmi2Boolean v[]) {
    return set_values(c, "fmi2SetBoolean", "b", r, n, v, sizeof *v);
}

static fmi2Status unsupported(fmi2Component c, const char *call) {
    Instance *inst = c;
    char line[256];
    snprintf(line, sizeof line, "%s: not supported by this FMU", call);
    log_text(inst ? inst->cb : NULL, inst ? inst->name : "", fmi2Error, "logStatusError", line);
    return fmi2Error;
}

/* No String variables. */
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference r[], size_t n,
                         fmi2String v[]) {
    (void)r;
    (void)v;
    return n ? unsupported(c, "fmi2GetString") : fmi2OK;
}
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference r[], size_t n,
                         const fmi2String v[]) {
    (void)r;
    (void)v;
    return n ? unsupported(c, "fmi2SetString") : fmi2OK;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSet) {
    (void)noSet;
    Instance *inst = c;
    int gil = py.GILState_Ensure();
    PyObject *tt = py.Float_FromDouble(t), *hh = py.Float_FromDouble(h);
    PyObject *args = (tt && hh) ? py.Tuple_Pack(2, tt, hh) : NULL;
    PyObject *done = args ? py.Object_Call(inst->step, args, NULL) : NULL;
    fmi2Status status = fmi2OK;
    if (!done) {
        log_python_error(inst, "fmi2DoStep");
        status = fmi2Error;
    } else if (py.Object_IsTrue(done) != 1) {
        status = fmi2Discard; /* do_step returned False */
    }
    PyObject *held[] = {done, args, hh, tt};
    for (int i = 0; i < 4; i++) if (held[i]) py.DecRef(held[i]);
    forward_log(inst);
    py.GILState_Release(gil);
    return status;
}

/* canGetAndSetFMUstate, canSerializeFMUstate, providesDirectionalDerivative and
 * canInterpolateInputs are false in every model description; asynchronous steps are unused. */
fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) {
    (void)s;
    return unsupported(c, "fmi2GetFMUstate");
}
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) {
    (void)s;
    return unsupported(c, "fmi2SetFMUstate");
}
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) {
    (void)s;
    return unsupported(c, "fmi2FreeFMUstate");
}
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *n) {
    (void)s;
    (void)n;
    return unsupported(c, "fmi2SerializedFMUstateSize");
}
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n) {
    (void)s;
    (void)b;
    (void)n;
    return unsupported(c, "fmi2SerializeFMUstate");
}
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n,
                                   fmi2FMUstate *s) {
    (void)b;
    (void)n;
    (void)s;
    return unsupported(c, "fmi2DeSerializeFMUstate");
}
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[],
                                        size_t nu, const fmi2ValueReference z[], size_t nz,
                                        const fmi2Real dz[], fmi2Real du[]) {
    (void)u;
    (void)nu;
    (void)z;
    (void)nz;
    (void)dz;
    (void)du;
    return unsupported(c, "fmi2GetDirectionalDerivative");
}
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference r[], size_t n,
                                       const fmi2Integer o[], const fmi2Real v[]) {
    (void)r;
    (void)n;
    (void)o;
    (void)v;
    return unsupported(c, "fmi2SetRealInputDerivatives");
}
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference r[],
                                        size_t n, const fmi2Integer o[], fmi2Real v[]) {
    (void)r;
    (void)n;
    (void)o;
    (void)v;
    return unsupported(c, "fmi2GetRealOutputDerivatives");
}
fmi2Status fmi2CancelStep(fmi2Component c) { return unsupported(c, "fmi2CancelStep"); }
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
