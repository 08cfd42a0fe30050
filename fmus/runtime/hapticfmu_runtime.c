/* The FMI 2.0 co-simulation binary of every hapticfmu FMU on Linux: it runs the FMU's Python
 * slave (a ModelSlave of resources/hapticfmu_slave.py) in place of pythonfmu's C++ runtime.
 *
 * Why our own: pythonfmu 0.7.0's runtime needs libpython's symbols already global (a C host
 * fails with "undefined symbol: _Py_NoneStruct"), crashes when it re-imports a module it has
 * imported before (a refcount bug), finalizes Python at exit (numpy then aborts the host), and
 * costs ~2 us per call plus ~0.1 us per value building Python lists.
 *
 * One binary serves every FMU: what differs is in resources/. hapticfmu_runtime.txt (the
 * manifest) holds the GUID and the Python the FMU was built with; python_embed.c finds and
 * starts a Python (or joins the host's); hapticfmu_loader.py, imported under a name of the
 * FMU's own, loads the FMU's Python code privately and constructs the slave. Python is never
 * finalized. Every call takes the GIL with PyGILState_Ensure, so any host thread may call.
 *
 * Every contract with the slave is checked where it is crossed: the shared input, output and
 * "outputs valid" buffers (ModelSlave._fast_io) are validated before use and pinned by the
 * slave so they never move; fmi2SetReal of inputs is then a memory write and fmi2GetReal of
 * outputs calls Python only when the outputs are stale. Values that go through Python come back
 * checked in size. A failure is fmi2Error with the reason logged, never a crash. */
#define _GNU_SOURCE
#include <limits.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "fmi2Functions.h"
#include "python_embed.h"

#define MANIFEST "hapticfmu_runtime.txt"
#define MAGIC 0x68666d75u /* "hfmu": a live Instance */
#define PY_FILE_INPUT 257 /* Py_file_input */

typedef struct {
    unsigned magic;
    char name[256];
    char resources[PATH_MAX];
    char guid[256];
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

typedef struct {
    char guid[256];
    char libpython[PATH_MAX];
    int minor;
} Manifest;

/* The GIL for this thread. A thread Python has never seen gets a thread state that it keeps
 * (released, not deleted, after each call): made per call, it would cost ~17 us a call. A
 * thread with a state of its own (Python's, or one kept by another FMU) takes the GIL as is;
 * it may even hold it already (a host calling with the GIL held). */
static __thread int thread_state_kept;

static int gil_ensure(void) {
    if (!thread_state_kept) {
        thread_state_kept = 1;
        if (!py.GILState_GetThisThreadState()) {
            py.GILState_Ensure(); /* a state for this thread, its count never released */
            py.Eval_SaveThread();
        }
    }
    return py.GILState_Ensure();
}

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
    snprintf(message, sizeof message, "hapticfmu: %s%s%s", what, detail ? ": " : "",
             detail ? detail : "");
    log_text(cb, instance, fmi2Error, "logStatusError", message);
}

static void fail(const Instance *inst, const char *call, const char *why) {
    char line[2048];
    snprintf(line, sizeof line, "%s: %s", call, why);
    log_text(inst->cb, inst->name, fmi2Error, "logStatusError", line);
}

/* Log the pending Python exception as "call: Type: message" (the caller holds the GIL). */
static void log_python_error(const Instance *inst, const char *call) {
    PyObject *type = NULL, *value = NULL, *trace = NULL;
    py.Err_Fetch(&type, &value, &trace);
    PyObject *name = type ? py.Object_GetAttrString(type, "__name__") : NULL;
    PyObject *text = value ? py.Object_Str(value) : NULL;
    const char *type_name = name ? py.Unicode_AsUTF8(name) : NULL;
    const char *message = text ? py.Unicode_AsUTF8(text) : NULL;
    char line[2048];
    snprintf(line, sizeof line, "%s%s%s", type_name ? type_name : "error",
             message && *message ? ": " : "", message ? message : "");
    py.Err_Clear();
    fail(inst, call, line);
    PyObject *held[] = {name, text, type, value, trace};
    for (int i = 0; i < 5; i++) if (held[i]) py.DecRef(held[i]);
}

/* Forward what the slave logged (ModelSlave._take_log: "status\x1fcategory\x1ftext\x1e"...). */
static void forward_log(const Instance *inst) {
    if (inst->valid && !inst->valid[1]) return; /* nothing logged since the last call */
    PyObject *records = py.Object_CallMethod(inst->slave, "_take_log", "i", inst->logging);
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
            int status = atoi(record);
            status = status < fmi2OK || status > fmi2Fatal ? fmi2Error : status;
            log_text(inst->cb, inst->name, (fmi2Status)status, category, text);
        }
        record = end + 1;
    }
    py.DecRef(records);
}

/* "file:///a/b%20c" -> "/a/b c"; 0 if empty or too long. */
static int resources_path(const char *uri, char *out, size_t size) {
    const char *p = uri;
    if (strncmp(p, "file://", 7) == 0) p += 7;
    else if (strncmp(p, "file:", 5) == 0) p += 5;
    if (strncmp(p, "localhost/", 10) == 0) p += 9;
    size_t j = 0;
    for (; *p; p++) {
        if (j + 1 >= size) return 0;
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

/* resources/hapticfmu_runtime.txt: "key value" lines (guid, python 3.X, libpython PATH). */
static int read_manifest(const char *resources, Manifest *m, char *why, size_t size) {
    char path[PATH_MAX + 64], line[PATH_MAX + 64];
    snprintf(path, sizeof path, "%s/" MANIFEST, resources);
    FILE *file = fopen(path, "r");
    if (!file) {
        snprintf(why, size, "cannot read %s", path);
        return 0;
    }
    memset(m, 0, sizeof *m);
    m->minor = -1;
    while (fgets(line, sizeof line, file)) {
        line[strcspn(line, "\r\n")] = '\0';
        char *value = strchr(line, ' ');
        if (line[0] == '#' || !value) continue;
        *value++ = '\0';
        if (strcmp(line, "guid") == 0) snprintf(m->guid, sizeof m->guid, "%s", value);
        else if (strcmp(line, "libpython") == 0)
            snprintf(m->libpython, sizeof m->libpython, "%s", value);
        else if (strcmp(line, "python") == 0 && sscanf(value, "3.%d", &m->minor) != 1)
            m->minor = -1;
    }
    fclose(file);
    if (!m->guid[0]) {
        snprintf(why, size, "%s has no guid line", path);
        return 0;
    }
    return 1;
}

/* The loader of the FMU's private package, once per process per GUID: resources/
 * hapticfmu_loader.py imported as _hapticfmu_fmu_<GUID> (see that file). */
/* Under one lock for every runtime copy in the process (a module's, made atomically): a
 * thread must not meet another's half-made loader. */
static const char BOOT[] =
    "import sys, threading, types\n"
    "def load(guid, resources):\n"
    "    shared = sys.modules.setdefault('_hapticfmu_runtime',\n"
    "                                    types.ModuleType('_hapticfmu_runtime'))\n"
    "    name = '_hapticfmu_fmu_' + ''.join(c for c in guid if c.isalnum())\n"
    "    with shared.__dict__.setdefault('lock', threading.RLock()):\n"
    "        module = sys.modules.get(name)\n"
    "        if module is None:\n"
    "            import importlib.util\n"
    "            path = resources + '/hapticfmu_loader.py'\n"
    "            spec = importlib.util.spec_from_file_location(name, path)\n"
    "            module = importlib.util.module_from_spec(spec)\n"
    "            sys.modules[name] = module\n"
    "            try:\n"
    "                spec.loader.exec_module(module)\n"
    "            except BaseException:\n"
    "                del sys.modules[name]\n"
    "                raise\n"
    "        return module\n";
static PyObject *boot_load; /* BOOT's load(), kept for the life of the process */

static PyObject *boot(void) {
    if (boot_load) return boot_load;
    PyObject *code = py.Compile(BOOT, "hapticfmu_runtime.c", PY_FILE_INPUT);
    PyObject *globals = code ? py.Dict_New() : NULL; /* never released: boot_load lives in it */
    PyObject *done = NULL;
    if (globals && py.Dict_SetItemString(globals, "__builtins__", py.Eval_GetBuiltins()) == 0)
        done = py.EvalCode(code, globals, globals);
    if (done) boot_load = py.Dict_GetItemString(globals, "load");
    PyObject *held[] = {done, code};
    for (int i = 0; i < 2; i++) if (held[i]) py.DecRef(held[i]);
    return boot_load;
}

/* Shared buffers and value-reference maps from ModelSlave._fast_io (int64: u, y, valid,
 * n_in, n_out, n_map, input vrs, output vrs), validated before a byte of them is used. */
static int attach_fast_io(Instance *inst) {
    PyObject *bytes = py.Object_CallMethod(inst->slave, "_fast_io", NULL);
    char *data;
    long size;
    if (!bytes || py.Bytes_AsStringAndSize(bytes, &data, &size) != 0) {
        log_python_error(inst, "fmi2Instantiate: ModelSlave._fast_io");
        if (bytes) py.DecRef(bytes);
        return 0;
    }
    const char *why = NULL;
    long long head[6];
    long n_in = 0, n_out = 0, n_map = 0;
    if (size < (long)sizeof head || size % 8) {
        why = "shorter than its header";
    } else {
        memcpy(head, data, sizeof head);
        n_in = (long)head[3], n_out = (long)head[4], n_map = (long)head[5];
        if (n_in < 0 || n_out < 0 || n_map < 0 || n_map > 1000000 || n_in > n_map ||
            n_out > n_map)
            why = "counts out of range";
        else if (size != (long)((6 + n_in + n_out) * 8))
            why = "its size does not match its counts";
        else if (!head[2] || (n_in && !head[0]) || (n_out && !head[1]))
            why = "a null buffer";
    }
    long long *refs = why ? NULL : calloc((size_t)(n_in + n_out) + 1, sizeof *refs);
    if (!why && !refs) why = "out of memory";
    if (refs) {
        memcpy(refs, data + sizeof head, (size_t)(n_in + n_out) * sizeof *refs);
        for (long i = 0; i < n_in + n_out && !why; i++)
            if (refs[i] < 0 || refs[i] >= n_map) why = "a value reference out of range";
    }
    if (!why && !(inst->in_slot = calloc((size_t)(2 * n_map + 1), sizeof(long))))
        why = "out of memory";
    if (!why) {
        inst->out_slot = inst->in_slot + n_map;
        for (long i = 0; i < 2 * n_map; i++) inst->in_slot[i] = -1;
        for (long i = 0; i < n_in; i++) inst->in_slot[refs[i]] = i;
        for (long i = 0; i < n_out; i++) inst->out_slot[refs[n_in + i]] = i;
        inst->u = (double *)(intptr_t)head[0];
        inst->y = (double *)(intptr_t)head[1];
        inst->valid = (signed char *)(intptr_t)head[2];
        inst->n_map = n_map;
    }
    free(refs);
    py.DecRef(bytes);
    if (why) {
        char line[256];
        snprintf(line, sizeof line, "the slave's shared buffers are malformed (%s)", why);
        fail(inst, "fmi2Instantiate", line);
    }
    return why == NULL;
}

static void release_slave(Instance *inst) {
    PyObject *held[] = {inst->refresh, inst->step, inst->slave};
    for (int i = 0; i < 3; i++) if (held[i]) py.DecRef(held[i]);
    inst->refresh = inst->step = inst->slave = NULL;
    free(inst->in_slot);
    inst->in_slot = inst->out_slot = NULL;
    inst->u = inst->y = NULL;
    inst->valid = NULL;
    inst->n_map = 0;
}

/* Construct the slave through the FMU's loader; the caller holds the GIL. */
static int create_slave(Instance *inst, fmi2Boolean visible) {
    PyObject *load = boot();
    PyObject *loader = load ? py.Object_CallFunction(load, "ss", inst->guid, inst->resources)
                            : NULL;
    if (loader) {
        inst->slave = py.Object_CallMethod(loader, "instantiate", "ssi", inst->resources,
                                           inst->name, (int)visible);
        py.DecRef(loader);
    }
    if (!inst->slave) {
        log_python_error(inst, "fmi2Instantiate");
        return 0;
    }
    inst->step = py.Object_GetAttrString(inst->slave, "do_step");
    inst->refresh = inst->step ? py.Object_GetAttrString(inst->slave, "_refresh") : NULL;
    if (!inst->refresh) {
        log_python_error(inst, "fmi2Instantiate");
        return 0;
    }
    if (!attach_fast_io(inst)) return 0;
    forward_log(inst);
    return 1;
}

static void python_report(void *context, int status, const char *message) {
    const Instance *inst = context;
    if (status == fmi2OK && !inst->logging) return;
    char line[8192];
    snprintf(line, sizeof line, "hapticfmu: %s", message);
    log_text(inst->cb, inst->name, (fmi2Status)status,
             status == fmi2OK ? "logAll" : "logStatusError", line);
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid,
                              fmi2String resources, const fmi2CallbackFunctions *cb,
                              fmi2Boolean visible, fmi2Boolean logging) {
    if (type != fmi2CoSimulation) {
        report(cb, name, "this FMU supports co-simulation only", NULL);
        return NULL;
    }
    Instance *inst = calloc(1, sizeof *inst);
    if (!inst) return NULL;
    snprintf(inst->name, sizeof inst->name, "%s", name ? name : "");
    inst->cb = cb;
    inst->logging = logging ? 1 : 0;
    Manifest manifest;
    char why[PATH_MAX + 128];
    if (!resources || !resources_path(resources, inst->resources, sizeof inst->resources) ||
        !is_directory(inst->resources)) {
        report(cb, name, "the resource location is not a directory",
               resources ? resources : "(null)");
    } else if (!read_manifest(inst->resources, &manifest, why, sizeof why)) {
        report(cb, name, why, NULL);
    } else if (!guid || strcmp(guid, manifest.guid) != 0) {
        snprintf(why, sizeof why, "GUID mismatch: this FMU is %s; the host passed %s",
                 manifest.guid, guid ? guid : "(null)");
        report(cb, name, why, NULL);
    } else if (python_start(manifest.libpython, manifest.minor, python_report, inst)) {
        snprintf(inst->guid, sizeof inst->guid, "%s", manifest.guid);
        int gil = gil_ensure();
        int ok = create_slave(inst, visible);
        if (!ok) release_slave(inst);
        py.GILState_Release(gil);
        if (ok) {
            inst->magic = MAGIC;
            return inst;
        }
    }
    free(inst);
    return NULL;
}

/* The instance behind a handle, or NULL (and fmi2Error) for a handle that is not one. */
static Instance *live(fmi2Component c, const char *call) {
    Instance *inst = c;
    if (!inst || inst->magic != MAGIC) {
        fprintf(stderr, "hapticfmu: %s: not an instance of this FMU\n", call);
        return NULL;
    }
    if (!inst->slave) {
        fail(inst, call, "the instance has no slave (its fmi2Reset failed)");
        return NULL;
    }
    return inst;
}
#define LIVE(inst, c, call)          \
    Instance *inst = live(c, call);  \
    if (!inst) return fmi2Error

void fmi2FreeInstance(fmi2Component c) {
    Instance *inst = c;
    if (!inst || inst->magic != MAGIC) return;
    int gil = gil_ensure();
    release_slave(inst);
    py.GILState_Release(gil);
    inst->magic = 0;
    free(inst);
}

/* A slave method call with the GIL held, its log forwarded; its result tells the status. */
#define CALL(inst, call, ...)                                                            \
    do {                                                                                 \
        int gil_ = gil_ensure();                                                 \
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
    LIVE(inst, c, "fmi2SetDebugLogging");
    inst->logging = on ? 1 : 0;
    return fmi2OK;
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean td, fmi2Real tol, fmi2Real t0,
                               fmi2Boolean sd, fmi2Real t1) {
    (void)td;
    (void)tol;
    LIVE(inst, c, "fmi2SetupExperiment");
    if (sd) CALL(inst, "fmi2SetupExperiment", "setup_experiment", "dd", t0, t1);
    CALL(inst, "fmi2SetupExperiment", "setup_experiment", "d", t0);
}
fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    LIVE(inst, c, "fmi2EnterInitializationMode");
    CALL(inst, "fmi2EnterInitializationMode", "enter_initialization_mode", NULL);
}
fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    LIVE(inst, c, "fmi2ExitInitializationMode");
    CALL(inst, "fmi2ExitInitializationMode", "exit_initialization_mode", NULL);
}
fmi2Status fmi2Terminate(fmi2Component c) {
    LIVE(inst, c, "fmi2Terminate");
    CALL(inst, "fmi2Terminate", "terminate", NULL);
}

fmi2Status fmi2Reset(fmi2Component c) {
    Instance *inst = c;
    if (!inst || inst->magic != MAGIC) return fmi2Error;
    int gil = gil_ensure();
    release_slave(inst);
    int ok = create_slave(inst, fmi2False);
    if (!ok) release_slave(inst);
    py.GILState_Release(gil);
    return ok ? fmi2OK : fmi2Error;
}

static int all_mapped(const Instance *inst, const long *slot, const fmi2ValueReference r[],
                      size_t n) {
    for (size_t i = 0; i < n; i++)
        if ((long)r[i] >= inst->n_map || slot[r[i]] < 0) return 0;
    return 1;
}

static int arrays_given(const Instance *inst, const char *call, size_t n, const void *r,
                        const void *v) {
    if (n && (!r || !v)) {
        fail(inst, call, "a null array");
        return 0;
    }
    if (n > (size_t)1 << 24) { /* more values than any FMU has variables */
        fail(inst, call, "too many values");
        return 0;
    }
    return 1;
}

/* Any other get or set: value references and values as bytes through ModelSlave._get_values
 * and _set_values ("r" Real, "i" Integer, "b" Boolean). */
static fmi2Status get_values(Instance *inst, const char *call, const char *kind,
                             const fmi2ValueReference r[], size_t n, void *out, size_t width) {
    int gil = gil_ensure();
    PyObject *refs = py.Bytes_FromStringAndSize((const char *)r, (long)(n * sizeof *r));
    PyObject *result = refs ? py.Object_CallMethod(inst->slave, "_get_values", "sO", kind,
                                                   refs) : NULL;
    fmi2Status status = fmi2Error;
    char *data;
    long size;
    if (!result || py.Bytes_AsStringAndSize(result, &data, &size) != 0) {
        log_python_error(inst, call);
    } else if ((size_t)size != n * width) {
        char why[128];
        snprintf(why, sizeof why, "the slave returned %ld bytes for %zu values", size, n);
        fail(inst, call, why);
    } else {
        memcpy(out, data, n * width);
        status = fmi2OK;
    }
    PyObject *held[] = {result, refs};
    for (int i = 0; i < 2; i++) if (held[i]) py.DecRef(held[i]);
    forward_log(inst);
    py.GILState_Release(gil);
    return status;
}

static fmi2Status set_values(Instance *inst, const char *call, const char *kind,
                             const fmi2ValueReference r[], size_t n, const void *in,
                             size_t width) {
    int gil = gil_ensure();
    PyObject *refs = py.Bytes_FromStringAndSize((const char *)r, (long)(n * sizeof *r));
    PyObject *values = refs ? py.Bytes_FromStringAndSize((const char *)in, (long)(n * width))
                            : NULL;
    PyObject *result = values ? py.Object_CallMethod(inst->slave, "_set_values", "sOO", kind,
                                                     refs, values) : NULL;
    fmi2Status status = fmi2OK;
    if (!result) {
        log_python_error(inst, call);
        status = fmi2Error;
    }
    PyObject *held[] = {result, values, refs};
    for (int i = 0; i < 3; i++) if (held[i]) py.DecRef(held[i]);
    forward_log(inst);
    py.GILState_Release(gil);
    return status;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference r[], size_t n, fmi2Real v[]) {
    LIVE(inst, c, "fmi2GetReal");
    if (!arrays_given(inst, "fmi2GetReal", n, r, v)) return fmi2Error;
    if (!all_mapped(inst, inst->out_slot, r, n))
        return get_values(inst, "fmi2GetReal", "r", r, n, v, sizeof *v);
    if (!inst->valid[0]) {
        int gil = gil_ensure();
        PyObject *done = py.Object_CallObject(inst->refresh, NULL);
        if (!done) log_python_error(inst, "fmi2GetReal");
        else py.DecRef(done);
        forward_log(inst);
        py.GILState_Release(gil);
        if (!done) return fmi2Error;
    }
    for (size_t i = 0; i < n; i++) v[i] = inst->y[inst->out_slot[r[i]]];
    return fmi2OK;
}
fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference r[], size_t n,
                       const fmi2Real v[]) {
    LIVE(inst, c, "fmi2SetReal");
    if (!arrays_given(inst, "fmi2SetReal", n, r, v)) return fmi2Error;
    if (!all_mapped(inst, inst->in_slot, r, n))
        return set_values(inst, "fmi2SetReal", "r", r, n, v, sizeof *v);
    for (size_t i = 0; i < n; i++) inst->u[inst->in_slot[r[i]]] = v[i];
    inst->valid[0] = 0;
    return fmi2OK;
}
fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference r[], size_t n,
                          fmi2Integer v[]) {
    LIVE(inst, c, "fmi2GetInteger");
    if (!arrays_given(inst, "fmi2GetInteger", n, r, v)) return fmi2Error;
    return get_values(inst, "fmi2GetInteger", "i", r, n, v, sizeof *v);
}
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference r[], size_t n,
                          fmi2Boolean v[]) {
    LIVE(inst, c, "fmi2GetBoolean");
    if (!arrays_given(inst, "fmi2GetBoolean", n, r, v)) return fmi2Error;
    return get_values(inst, "fmi2GetBoolean", "b", r, n, v, sizeof *v);
}
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference r[], size_t n,
                          const fmi2Integer v[]) {
    LIVE(inst, c, "fmi2SetInteger");
    if (!arrays_given(inst, "fmi2SetInteger", n, r, v)) return fmi2Error;
    return set_values(inst, "fmi2SetInteger", "i", r, n, v, sizeof *v);
}
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference r[], size_t n,
                          const fmi2Boolean v[]) {
    LIVE(inst, c, "fmi2SetBoolean");
    if (!arrays_given(inst, "fmi2SetBoolean", n, r, v)) return fmi2Error;
    return set_values(inst, "fmi2SetBoolean", "b", r, n, v, sizeof *v);
}

static fmi2Status unsupported(fmi2Component c, const char *call) {
    Instance *inst = c;
    char line[256];
    snprintf(line, sizeof line, "%s: not supported by this FMU", call);
    int ok = inst && inst->magic == MAGIC;
    log_text(ok ? inst->cb : NULL, ok ? inst->name : "", fmi2Error, "logStatusError", line);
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
    LIVE(inst, c, "fmi2DoStep");
    int gil = gil_ensure();
    PyObject *tt = py.Float_FromDouble(t), *hh = py.Float_FromDouble(h);
    PyObject *args = (tt && hh) ? py.Tuple_Pack(2, tt, hh) : NULL;
    PyObject *done = args ? py.Object_Call(inst->step, args, NULL) : NULL;
    fmi2Status status = fmi2OK;
    if (!done) {
        log_python_error(inst, "fmi2DoStep");
        status = fmi2Error;
    } else {
        int stepped = py.Object_IsTrue(done);
        if (stepped < 0) {
            log_python_error(inst, "fmi2DoStep");
            status = fmi2Error;
        } else if (!stepped) {
            status = fmi2Discard; /* do_step returned False */
        }
    }
    PyObject *held[] = {done, args, hh, tt};
    for (int i = 0; i < 4; i++) if (held[i]) py.DecRef(held[i]);
    forward_log(inst);
    py.GILState_Release(gil);
    return status;
}

/* ---- FMU state ------------------------------------------------------------------------
 * An FMUstate holds the bytes of ModelSlave._get_state: a declared, versioned layout (magic,
 * layout version, the FMU's identity, typed fields, a checksum; see docs/fmus.md), so
 * Get/Set and Serialize/DeSerialize are one code path, and a blob can hold no code. The slave
 * checks a state whole before it changes anything (fmi2DeSerializeFMUstate already), and
 * restores in place: the buffers this runtime points into stay where they are; the outputs
 * are computed afresh after a restore (valid[0] = 0). The core functions below serve every
 * FMI version's entry points: an Instance, a plain status (0 ok .. 4 fatal, as fmi2Status
 * and fmi3Status), the GIL taken in each. */
#define STATE_MAGIC 0x68667374u /* "hfst": a live SavedState */
enum { STATUS_OK = 0, STATUS_ERROR = 3 };

typedef struct {
    unsigned magic;
    size_t size;
    char bytes[];
} SavedState;

static SavedState *state_new(const char *bytes, size_t size) {
    SavedState *s = malloc(sizeof *s + size);
    if (!s) return NULL;
    s->magic = STATE_MAGIC;
    s->size = size;
    memcpy(s->bytes, bytes, size);
    return s;
}

static int state_is_ours(const Instance *inst, const char *call, const void *s) {
    if (!s || ((const SavedState *)s)->magic != STATE_MAGIC) {
        fail(inst, call, s ? "not an FMU state of this FMU (or one already freed)"
                           : "a null FMU state");
        return 0;
    }
    return 1;
}

/* Call slave.method(bytes) with the GIL; its result (a new reference) or NULL, logged. */
static PyObject *state_call(Instance *inst, const char *call, const char *method,
                            const char *bytes, size_t size) {
    PyObject *arg = bytes ? py.Bytes_FromStringAndSize(bytes, (long)size) : NULL;
    PyObject *result = bytes ? (arg ? py.Object_CallMethod(inst->slave, method, "O", arg) : NULL)
                             : py.Object_CallMethod(inst->slave, method, NULL);
    if (!result) log_python_error(inst, call);
    if (arg) py.DecRef(arg);
    return result;
}

static int state_get(Instance *inst, const char *call, SavedState **s) {
    if (!s) {
        fail(inst, call, "a null pointer for the FMU state");
        return STATUS_ERROR;
    }
    if (*s && !state_is_ours(inst, call, *s)) return STATUS_ERROR;
    int gil = gil_ensure();
    PyObject *bytes = state_call(inst, call, "_get_state", NULL, 0);
    char *data;
    long size;
    SavedState *made = NULL;
    if (bytes && py.Bytes_AsStringAndSize(bytes, &data, &size) == 0) {
        made = state_new(data, (size_t)size);
        if (!made) fail(inst, call, "out of memory");
    } else if (bytes) {
        log_python_error(inst, call);
    }
    if (bytes) py.DecRef(bytes);
    forward_log(inst);
    py.GILState_Release(gil);
    if (!made) return STATUS_ERROR;
    if (*s) { /* a state given back to be overwritten (FMI 2.0, 2.1.8) */
        (*s)->magic = 0;
        free(*s);
    }
    *s = made;
    return STATUS_OK;
}

static int state_set(Instance *inst, const char *call, const SavedState *s) {
    if (!state_is_ours(inst, call, s)) return STATUS_ERROR;
    int gil = gil_ensure();
    PyObject *done = state_call(inst, call, "_set_state", s->bytes, s->size);
    inst->valid[0] = 0; /* whatever the outcome: the outputs are computed afresh */
    if (done) py.DecRef(done);
    forward_log(inst);
    py.GILState_Release(gil);
    return done ? STATUS_OK : STATUS_ERROR;
}

static int state_free(Instance *inst, const char *call, SavedState **s) {
    if (!s || !*s) return STATUS_OK;
    if (!state_is_ours(inst, call, *s)) return STATUS_ERROR;
    (*s)->magic = 0;
    free(*s);
    *s = NULL;
    return STATUS_OK;
}

static int state_size(Instance *inst, const char *call, const SavedState *s, size_t *n) {
    if (!state_is_ours(inst, call, s)) return STATUS_ERROR;
    if (!n) {
        fail(inst, call, "a null pointer for the size");
        return STATUS_ERROR;
    }
    *n = s->size;
    return STATUS_OK;
}

static int state_serialize(Instance *inst, const char *call, const SavedState *s, char *out,
                           size_t n) {
    if (!state_is_ours(inst, call, s)) return STATUS_ERROR;
    if (!out || n < s->size) {
        char why[128];
        snprintf(why, sizeof why, "a buffer of %zu bytes for a state of %zu", out ? n : 0,
                 s->size);
        fail(inst, call, why);
        return STATUS_ERROR;
    }
    memcpy(out, s->bytes, s->size);
    return STATUS_OK;
}

static int state_deserialize(Instance *inst, const char *call, const char *in, size_t n,
                             SavedState **s) {
    if (!s || (n && !in)) {
        fail(inst, call, "a null pointer");
        return STATUS_ERROR;
    }
    if (n > (size_t)1 << 30) {
        fail(inst, call, "more bytes than any state of this FMU");
        return STATUS_ERROR;
    }
    int gil = gil_ensure();
    PyObject *done = state_call(inst, call, "_check_state", in ? in : "", n);
    if (done) py.DecRef(done);
    forward_log(inst);
    py.GILState_Release(gil);
    if (!done) return STATUS_ERROR;
    SavedState *made = state_new(in ? in : "", n);
    if (!made) {
        fail(inst, call, "out of memory");
        return STATUS_ERROR;
    }
    *s = made;
    return STATUS_OK;
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) {
    LIVE(inst, c, "fmi2GetFMUstate");
    return (fmi2Status)state_get(inst, "fmi2GetFMUstate", (SavedState **)s);
}
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) {
    LIVE(inst, c, "fmi2SetFMUstate");
    return (fmi2Status)state_set(inst, "fmi2SetFMUstate", s);
}
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) {
    LIVE(inst, c, "fmi2FreeFMUstate");
    return (fmi2Status)state_free(inst, "fmi2FreeFMUstate", (SavedState **)s);
}
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *n) {
    LIVE(inst, c, "fmi2SerializedFMUstateSize");
    return (fmi2Status)state_size(inst, "fmi2SerializedFMUstateSize", s, n);
}
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n) {
    LIVE(inst, c, "fmi2SerializeFMUstate");
    return (fmi2Status)state_serialize(inst, "fmi2SerializeFMUstate", s, b, n);
}
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n,
                                   fmi2FMUstate *s) {
    LIVE(inst, c, "fmi2DeSerializeFMUstate");
    return (fmi2Status)state_deserialize(inst, "fmi2DeSerializeFMUstate", b, n,
                                         (SavedState **)s);
}
/* ---- end of FMU state ------------------------------------------------------------------ */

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
