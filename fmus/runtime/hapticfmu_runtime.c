/* The core of the co-simulation binary of every hapticfmu FMU on Linux, FMI 2.0 and FMI 3.0: it
 * runs the FMU's Python slave (a ModelSlave of resources/hapticfmu_slave.py) in place of
 * pythonfmu's C++ runtime. A version is an entry layer over this core (fmi2_entry.c,
 * fmi3_entry.c; hapticfmu_runtime.h is what they see): one binary per version, from one core.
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
 * slave so they never move; setting inputs is then a memory write and getting outputs calls
 * Python only when the outputs are stale. Values that go through Python come back checked in
 * size. A failure is an fmi Error with the reason logged, never a crash. */
#define _GNU_SOURCE
#include <limits.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "hapticfmu_runtime.h"

#define MANIFEST "hapticfmu_runtime.txt"
#define MAGIC 0x68666d75u /* "hfmu": a live Instance */
#define MAGIC_NEW 0x68666d6eu /* "hfmn": made, not (yet) live */
#define PY_FILE_INPUT 257 /* Py_file_input */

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

static void log_text(const Instance *inst, int status, const char *category, const char *text) {
    if (inst && inst->host_log)
        inst->host_log(inst, status, category, text);
    else
        fprintf(stderr, "%s\n", text);
}

void instance_report(const Instance *inst, const char *what, const char *detail) {
    char message[8192];
    snprintf(message, sizeof message, "hapticfmu: %s%s%s", what, detail ? ": " : "",
             detail ? detail : "");
    log_text(inst, STATUS_ERROR, "logStatusError", message);
}

void instance_fail(const Instance *inst, const char *call, const char *why) {
    char line[2048];
    snprintf(line, sizeof line, "%s: %s", call, why);
    log_text(inst, STATUS_ERROR, "logStatusError", line);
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
    instance_fail(inst, call, line);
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
            status = status < STATUS_OK || status > STATUS_FATAL ? STATUS_ERROR : status;
            log_text(inst, status, category, text);
        }
        record = end + 1;
    }
    py.DecRef(records);
}

/* "file:///a/b%20c" -> "/a/b c"; 0 if empty or too long. */
int resources_path(const char *uri, char *out, size_t size) {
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

/* "123" -> 123; -1 unless all digits and a 32-bit value reference. */
static long value_reference(const char *text) {
    long value = 0;
    for (const char *p = text; *p; p++) {
        if (*p < '0' || *p > '9' || value > 429496729L) return -1;
        value = value * 10 + (*p - '0');
    }
    return *text && value <= 4294967295L ? value : -1;
}

/* resources/hapticfmu_runtime.txt: "key value" lines (guid, python 3.X, libpython PATH, and
 * for FMI 3 time VR: the independent variable's value reference). */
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
    m->time_vr = -1;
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
        else if (strcmp(line, "time") == 0)
            m->time_vr = value_reference(value);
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
        char call[128];
        snprintf(call, sizeof call, "%s: ModelSlave._fast_io", inst->made_by);
        log_python_error(inst, call);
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
        instance_fail(inst, inst->made_by, line);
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
static int create_slave(Instance *inst, int visible) {
    PyObject *load = boot();
    PyObject *loader = load ? py.Object_CallFunction(load, "ss", inst->guid, inst->resources)
                            : NULL;
    if (loader) {
        inst->slave = py.Object_CallMethod(loader, "instantiate", "ssi", inst->resources,
                                           inst->name, (int)visible);
        py.DecRef(loader);
    }
    if (!inst->slave) {
        log_python_error(inst, inst->made_by);
        return 0;
    }
    inst->step = py.Object_GetAttrString(inst->slave, "do_step");
    inst->refresh = inst->step ? py.Object_GetAttrString(inst->slave, "_refresh") : NULL;
    if (!inst->refresh) {
        log_python_error(inst, inst->made_by);
        return 0;
    }
    if (!attach_fast_io(inst)) return 0;
    forward_log(inst);
    return 1;
}


static void python_report(void *context, int status, const char *message) {
    const Instance *inst = context;
    if (status == STATUS_OK && !inst->logging) return;
    char line[8192];
    snprintf(line, sizeof line, "hapticfmu: %s", message);
    log_text(inst, status, status == STATUS_OK ? "logAll" : "logStatusError", line);
}

Instance *instance_new(size_t size, const char *made_by, const char *name, int logging,
                       HostLog host_log, const void *host) {
    Instance *inst = size >= sizeof *inst ? calloc(1, size) : NULL;
    if (!inst) return NULL;
    snprintf(inst->name, sizeof inst->name, "%s", name ? name : "");
    inst->made_by = made_by;
    inst->host_log = host_log;
    inst->host = host;
    inst->logging = logging ? 1 : 0;
    inst->magic = MAGIC_NEW;
    return inst;
}

int instance_start(Instance *inst, const char *resources, const char *given, const char *token,
                   int visible, Manifest *manifest) {
    char why[PATH_MAX + 128];
    if (!resources || snprintf(inst->resources, sizeof inst->resources, "%s", resources) >=
                          (int)sizeof inst->resources ||
        !is_directory(inst->resources)) {
        instance_report(inst, "the resource location is not a directory",
                        given ? given : "(null)");
    } else if (!read_manifest(inst->resources, manifest, why, sizeof why)) {
        instance_report(inst, why, NULL);
    } else if (!token || strcmp(token, manifest->guid) != 0) {
        snprintf(why, sizeof why, "GUID mismatch: this FMU is %s; the host passed %s",
                 manifest->guid, token ? token : "(null)");
        instance_report(inst, why, NULL);
    } else if (python_start(manifest->libpython, manifest->minor, python_report, inst)) {
        snprintf(inst->guid, sizeof inst->guid, "%s", manifest->guid);
        int gil = gil_ensure();
        int ok = create_slave(inst, visible);
        if (!ok) release_slave(inst);
        py.GILState_Release(gil);
        if (ok) {
            inst->magic = MAGIC;
            return 1;
        }
    }
    return 0;
}

Instance *instance_live(void *handle, const char *call) {
    Instance *inst = handle;
    if (!inst || inst->magic != MAGIC) {
        fprintf(stderr, "hapticfmu: %s: not an instance of this FMU\n", call);
        return NULL;
    }
    if (!inst->slave) {
        instance_fail(inst, call, "the instance has no slave (its reset failed)");
        return NULL;
    }
    return inst;
}

void instance_free(void *handle) {
    Instance *inst = handle;
    if (!inst || (inst->magic != MAGIC && inst->magic != MAGIC_NEW)) return;
    if (inst->magic == MAGIC) {
        int gil = gil_ensure();
        release_slave(inst);
        py.GILState_Release(gil);
    }
    inst->magic = 0;
    free(inst);
}

/* A slave method call with the GIL held, its log forwarded; its result tells the status. */
#define CALL(inst, call, ...)                                                            \
    do {                                                                                 \
        int gil_ = gil_ensure();                                                         \
        PyObject *result_ = py.Object_CallMethod((inst)->slave, __VA_ARGS__);            \
        int status_ = STATUS_OK;                                                         \
        if (!result_) {                                                                  \
            log_python_error((inst), call);                                              \
            status_ = STATUS_ERROR;                                                      \
        } else {                                                                         \
            py.DecRef(result_);                                                          \
        }                                                                                \
        forward_log(inst);                                                               \
        py.GILState_Release(gil_);                                                       \
        return status_;                                                                  \
    } while (0)

int instance_setup(Instance *inst, const char *call, double start, int stop_defined,
                   double stop) {
    if (stop_defined) CALL(inst, call, "setup_experiment", "dd", start, stop);
    CALL(inst, call, "setup_experiment", "d", start);
}
int instance_enter_initialization(Instance *inst, const char *call) {
    CALL(inst, call, "enter_initialization_mode", NULL);
}
int instance_exit_initialization(Instance *inst, const char *call) {
    CALL(inst, call, "exit_initialization_mode", NULL);
}
int instance_terminate(Instance *inst, const char *call) {
    CALL(inst, call, "terminate", NULL);
}

int instance_reset(void *handle) {
    Instance *inst = handle;
    if (!inst || inst->magic != MAGIC) return STATUS_ERROR;
    int gil = gil_ensure();
    release_slave(inst);
    int ok = create_slave(inst, 0);
    if (!ok) release_slave(inst);
    py.GILState_Release(gil);
    return ok ? STATUS_OK : STATUS_ERROR;
}

static int all_mapped(const Instance *inst, const long *slot, const ValueReference r[],
                      size_t n) {
    for (size_t i = 0; i < n; i++)
        if ((long)r[i] >= inst->n_map || slot[r[i]] < 0) return 0;
    return 1;
}

int instance_arrays_given(const Instance *inst, const char *call, size_t n, const void *r,
                          const void *v) {
    if (n && (!r || !v)) {
        instance_fail(inst, call, "a null array");
        return 0;
    }
    if (n > (size_t)1 << 24) { /* more values than any FMU has variables */
        instance_fail(inst, call, "too many values");
        return 0;
    }
    return 1;
}

/* Any other get or set: value references and values as bytes through ModelSlave._get_values
 * and _set_values ("r" Real, "i" Integer, "b" Boolean). */
static int get_values(Instance *inst, const char *call, const char *kind,
                      const ValueReference r[], size_t n, void *out, size_t width) {
    int gil = gil_ensure();
    PyObject *refs = py.Bytes_FromStringAndSize((const char *)r, (long)(n * sizeof *r));
    PyObject *result = refs ? py.Object_CallMethod(inst->slave, "_get_values", "sO", kind,
                                                   refs) : NULL;
    int status = STATUS_ERROR;
    char *data;
    long size;
    if (!result || py.Bytes_AsStringAndSize(result, &data, &size) != 0) {
        log_python_error(inst, call);
    } else if ((size_t)size != n * width) {
        char why[128];
        snprintf(why, sizeof why, "the slave returned %ld bytes for %zu values", size, n);
        instance_fail(inst, call, why);
    } else {
        memcpy(out, data, n * width);
        status = STATUS_OK;
    }
    PyObject *held[] = {result, refs};
    for (int i = 0; i < 2; i++) if (held[i]) py.DecRef(held[i]);
    forward_log(inst);
    py.GILState_Release(gil);
    return status;
}

static int set_values(Instance *inst, const char *call, const char *kind,
                      const ValueReference r[], size_t n, const void *in, size_t width) {
    int gil = gil_ensure();
    PyObject *refs = py.Bytes_FromStringAndSize((const char *)r, (long)(n * sizeof *r));
    PyObject *values = refs ? py.Bytes_FromStringAndSize((const char *)in, (long)(n * width))
                            : NULL;
    PyObject *result = values ? py.Object_CallMethod(inst->slave, "_set_values", "sOO", kind,
                                                     refs, values) : NULL;
    int status = STATUS_OK;
    if (!result) {
        log_python_error(inst, call);
        status = STATUS_ERROR;
    }
    PyObject *held[] = {result, values, refs};
    for (int i = 0; i < 3; i++) if (held[i]) py.DecRef(held[i]);
    forward_log(inst);
    py.GILState_Release(gil);
    return status;
}

int instance_get_reals(Instance *inst, const char *call, const ValueReference r[], size_t n,
                       double v[]) {
    if (!instance_arrays_given(inst, call, n, r, v)) return STATUS_ERROR;
    if (!all_mapped(inst, inst->out_slot, r, n))
        return get_values(inst, call, "r", r, n, v, sizeof *v);
    if (!inst->valid[0]) {
        int gil = gil_ensure();
        PyObject *done = py.Object_CallObject(inst->refresh, NULL);
        if (!done) log_python_error(inst, call);
        else py.DecRef(done);
        forward_log(inst);
        py.GILState_Release(gil);
        if (!done) return STATUS_ERROR;
    }
    for (size_t i = 0; i < n; i++) v[i] = inst->y[inst->out_slot[r[i]]];
    return STATUS_OK;
}
int instance_set_reals(Instance *inst, const char *call, const ValueReference r[], size_t n,
                       const double v[]) {
    if (!instance_arrays_given(inst, call, n, r, v)) return STATUS_ERROR;
    if (!all_mapped(inst, inst->in_slot, r, n))
        return set_values(inst, call, "r", r, n, v, sizeof *v);
    for (size_t i = 0; i < n; i++) inst->u[inst->in_slot[r[i]]] = v[i];
    inst->valid[0] = 0;
    return STATUS_OK;
}
int instance_get_integers(Instance *inst, const char *call, const ValueReference r[], size_t n,
                          int v[]) {
    if (!instance_arrays_given(inst, call, n, r, v)) return STATUS_ERROR;
    return get_values(inst, call, "i", r, n, v, sizeof *v);
}
int instance_set_integers(Instance *inst, const char *call, const ValueReference r[], size_t n,
                          const int v[]) {
    if (!instance_arrays_given(inst, call, n, r, v)) return STATUS_ERROR;
    return set_values(inst, call, "i", r, n, v, sizeof *v);
}
int instance_get_booleans(Instance *inst, const char *call, const ValueReference r[], size_t n,
                          int v[]) {
    if (!instance_arrays_given(inst, call, n, r, v)) return STATUS_ERROR;
    return get_values(inst, call, "b", r, n, v, sizeof *v);
}
int instance_set_booleans(Instance *inst, const char *call, const ValueReference r[], size_t n,
                          const int v[]) {
    if (!instance_arrays_given(inst, call, n, r, v)) return STATUS_ERROR;
    return set_values(inst, call, "b", r, n, v, sizeof *v);
}

int instance_unsupported(void *handle, const char *call) {
    Instance *inst = handle;
    char line[256];
    snprintf(line, sizeof line, "%s: not supported by this FMU", call);
    log_text(inst && inst->magic == MAGIC ? inst : NULL, STATUS_ERROR, "logStatusError", line);
    return STATUS_ERROR;
}

int instance_time(Instance *inst, const char *call, double *t) {
    int gil = gil_ensure();
    PyObject *bytes = py.Object_CallMethod(inst->slave, "_time", NULL);
    char *data;
    long size;
    int status = STATUS_ERROR;
    if (!bytes || py.Bytes_AsStringAndSize(bytes, &data, &size) != 0)
        log_python_error(inst, call);
    else if (size != (long)sizeof *t)
        instance_fail(inst, call, "the slave's time is not one double");
    else {
        memcpy(t, data, sizeof *t);
        status = STATUS_OK;
    }
    if (bytes) py.DecRef(bytes);
    forward_log(inst);
    py.GILState_Release(gil);
    return status;
}

int instance_step(Instance *inst, const char *call, double t, double h) {
    int gil = gil_ensure();
    PyObject *tt = py.Float_FromDouble(t), *hh = py.Float_FromDouble(h);
    PyObject *args = (tt && hh) ? py.Tuple_Pack(2, tt, hh) : NULL;
    PyObject *done = args ? py.Object_Call(inst->step, args, NULL) : NULL;
    int status = STATUS_OK;
    if (!done) {
        log_python_error(inst, call);
        status = STATUS_ERROR;
    } else {
        int stepped = py.Object_IsTrue(done);
        if (stepped < 0) {
            log_python_error(inst, call);
            status = STATUS_ERROR;
        } else if (!stepped) {
            status = STATUS_DISCARD; /* do_step returned False */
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
 * and fmi3Status), the GIL taken in each (hapticfmu_runtime.h). */
#define STATE_MAGIC 0x68667374u /* "hfst": a live SavedState */

struct SavedState {
    unsigned magic;
    size_t size;
    char bytes[];
};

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
        instance_fail(inst, call, s ? "not an FMU state of this FMU (or one already freed)"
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

int instance_state_get(Instance *inst, const char *call, SavedState **s) {
    if (!s) {
        instance_fail(inst, call, "a null pointer for the FMU state");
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
        if (!made) instance_fail(inst, call, "out of memory");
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

int instance_state_set(Instance *inst, const char *call, const SavedState *s) {
    if (!state_is_ours(inst, call, s)) return STATUS_ERROR;
    int gil = gil_ensure();
    PyObject *done = state_call(inst, call, "_set_state", s->bytes, s->size);
    inst->valid[0] = 0; /* whatever the outcome: the outputs are computed afresh */
    if (done) py.DecRef(done);
    forward_log(inst);
    py.GILState_Release(gil);
    return done ? STATUS_OK : STATUS_ERROR;
}

int instance_state_free(Instance *inst, const char *call, SavedState **s) {
    if (!s || !*s) return STATUS_OK;
    if (!state_is_ours(inst, call, *s)) return STATUS_ERROR;
    (*s)->magic = 0;
    free(*s);
    *s = NULL;
    return STATUS_OK;
}

int instance_state_size(Instance *inst, const char *call, const SavedState *s, size_t *n) {
    if (!state_is_ours(inst, call, s)) return STATUS_ERROR;
    if (!n) {
        instance_fail(inst, call, "a null pointer for the size");
        return STATUS_ERROR;
    }
    *n = s->size;
    return STATUS_OK;
}

int instance_state_serialize(Instance *inst, const char *call, const SavedState *s, char *out,
                             size_t n) {
    if (!state_is_ours(inst, call, s)) return STATUS_ERROR;
    if (!out || n < s->size) {
        char why[128];
        snprintf(why, sizeof why, "a buffer of %zu bytes for a state of %zu", out ? n : 0,
                 s->size);
        instance_fail(inst, call, why);
        return STATUS_ERROR;
    }
    memcpy(out, s->bytes, s->size);
    return STATUS_OK;
}

int instance_state_deserialize(Instance *inst, const char *call, const char *in, size_t n,
                               SavedState **s) {
    if (!s || (n && !in)) {
        instance_fail(inst, call, "a null pointer");
        return STATUS_ERROR;
    }
    if (n > (size_t)1 << 30) {
        instance_fail(inst, call, "more bytes than any state of this FMU");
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
        instance_fail(inst, call, "out of memory");
        return STATUS_ERROR;
    }
    *s = made;
    return STATUS_OK;
}
/* ---- end of FMU state ------------------------------------------------------------------ */
