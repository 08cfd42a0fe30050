/* Finding and starting a CPython for the FMU runtime, whatever the host's environment.
 *
 * A Python host (fmpy, libcosimpy, ecospy) already runs an interpreter: the FMU joins it. Any
 * other host gets one started here, configured explicitly (PyConfig): its home is the prefix
 * of the library that was loaded, and it is isolated from PYTHONHOME, PYTHONPATH and the user
 * site-packages, so the result is the same under any PATH and under `env -i` (left to itself,
 * Python derives its home from PATH and can take another installation's standard library).
 * HAPTICFMU_PYTHON_USE_ENVIRONMENT=1 lets the environment in.
 *
 * The libpython, in this order (the first usable one wins):
 *   1. HAPTICFMU_PYTHON: a libpython3.X.so file, or a Python prefix holding one under lib*;
 *      when set, it is the only candidate;
 *   2. the library of the Python the FMU was built with (its manifest);
 *   3. the same version by soname, through the dynamic loader (LD_LIBRARY_PATH, ld.so.cache);
 *   4. other CPython 3 versions, 3.9 or newer, by soname, newest first.
 * A candidate is usable when it loads, is CPython 3.9 or newer and has its standard library
 * (lib/python3.X/os.py) in a directory above it. When none is, the FMI log names each
 * candidate and why it was passed over. */
#define _GNU_SOURCE
#include "python_embed.h"

#include <dlfcn.h>
#include <errno.h>
#include <glob.h>
#include <limits.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#define OLDEST_MINOR 9  /* the oldest CPython 3 our FMUs' Python code runs on */
#define NEWEST_MINOR 20 /* sonames are tried from here down */

PythonApi py;
static int ready = 0;
static char failure[8192]; /* why Python could not start: said again, never retried */
static pthread_mutex_t lock = PTHREAD_MUTEX_INITIALIZER;

/* PyConfig (3.9-3.13) is a struct whose layout changes with the minor version; these are the
 * offsets of the fields set here on LP64 Linux, read from each version's cpython/initconfig.h
 * (tests/fmu/test_python_embed.py checks them against every installed version's header). 3.14+
 * is configured by name (PEP 741), with no layout. */
static const struct { size_t home, program_name; } PYCONFIG_FIELDS[] = {
    {240, 112}, /* 3.9 */
    {256, 240}, /* 3.10 */
    {280, 264}, /* 3.11 */
    {288, 272}, /* 3.12 */
    {296, 280}, /* 3.13 */
};
#define PYCONFIG_INSTALL_SIGNAL_HANDLERS 16 /* the same offset in 3.9-3.13 */
#define PYCONFIG_SIZE 1024                  /* sizeof(PyConfig) is 392-448 bytes */
#define PYPRECONFIG_UTF8_MODE 28            /* PyPreConfig (40 bytes): the same in 3.9-3.13 */
#define PYPRECONFIG_SIZE 256

typedef struct {
    int type; /* 0 ok, 1 error, 2 exit */
    const char *func;
    const char *err_msg;
    int exitcode;
} PyStatus;

typedef struct {
    void *handle; /* for dlsym */
    char path[PATH_MAX];
    char home[PATH_MAX];
    char version[64];
    int minor;
} Library;

/* What was tried, for the log: "candidate: why not; candidate: why not; ...". */
typedef struct {
    char text[6000];
    size_t len;
} Trail;

static void note(Trail *trail, const char *format, ...) {
    if (trail->len + 3 >= sizeof trail->text) return;
    if (trail->len) {
        memcpy(trail->text + trail->len, "; ", 2);
        trail->len += 2;
    }
    va_list args;
    va_start(args, format);
    int n = vsnprintf(trail->text + trail->len, sizeof trail->text - trail->len, format, args);
    va_end(args);
    if (n > 0) trail->len += (size_t)n < sizeof trail->text - trail->len
                                 ? (size_t)n : sizeof trail->text - trail->len - 1;
}

int is_directory(const char *path) {
    char self[PATH_MAX + 2]; /* "path/." resolves only through a directory */
    return snprintf(self, sizeof self, "%s/.", path) < (int)sizeof self &&
           access(self, F_OK) == 0;
}

/* stat() is GLIBC_2.33: access() and is_directory() say as much (errno set when missing). */
static int is_file(const char *path) {
    return access(path, F_OK) == 0 && !is_directory(path);
}

/* The prefix whose lib/python3.X (or lib64/) holds the standard library, searched upwards from
 * the library's directory: /usr for /usr/lib/x86_64-linux-gnu/libpython3.11.so.1.0. */
static int find_home(const char *library, int minor, char *home) {
    char dir[PATH_MAX], probe[PATH_MAX + 64];
    snprintf(dir, sizeof dir, "%s", library);
    for (int up = 0; up < 4; up++) {
        char *slash = strrchr(dir, '/');
        if (!slash) return 0;
        *slash = '\0';
        static const char *const libs[] = {"lib", "lib64"};
        for (int i = 0; i < 2; i++) {
            snprintf(probe, sizeof probe, "%s/%s/python3.%d/os.py", dir, libs[i], minor);
            if (is_file(probe)) {
                snprintf(home, PATH_MAX, "%s", dir[0] ? dir : "/");
                return 1;
            }
        }
    }
    return 0;
}

/* Fill `lib` from a loaded libpython: version, real path, home. */
static int describe(void *handle, Library *lib, Trail *trail, const char *name) {
    const char *(*get_version)(void) = (const char *(*)(void))dlsym(handle, "Py_GetVersion");
    if (!get_version) {
        note(trail, "%s: not a Python library (no Py_GetVersion)", name);
        return 0;
    }
    int major = 0, minor = 0;
    snprintf(lib->version, sizeof lib->version, "%s", get_version());
    lib->version[strcspn(lib->version, " ")] = '\0';
    if (sscanf(lib->version, "%d.%d", &major, &minor) != 2 || major != 3 ||
        minor < OLDEST_MINOR) {
        note(trail, "%s: Python %s (hapticfmu FMUs need CPython 3.%d or newer)", name,
             lib->version, OLDEST_MINOR);
        return 0;
    }
    if (strstr(get_version(), "free-threading")) { /* another PyConfig layout, no GIL */
        note(trail, "%s: a free-threaded CPython (hapticfmu FMUs need one with the GIL)",
             name);
        return 0;
    }
    lib->minor = minor;
    Dl_info info;
    if (!dladdr((void *)get_version, &info) || !info.dli_fname ||
        !realpath(info.dli_fname, lib->path))
        snprintf(lib->path, sizeof lib->path, "%s", name);
    return 1;
}

/* Load one candidate (a path, or a soname for the dynamic loader); 1 if usable. */
static int try_library(const char *name, int by_path, Library *lib, Trail *trail) {
    if (by_path && !is_file(name)) {
        note(trail, "%s: %s", name, errno == ENOENT || errno == 0 ? "no such file"
                                                                  : strerror(errno));
        return 0;
    }
    void *handle = dlopen(name, RTLD_NOW | RTLD_LOCAL);
    if (!handle) {
        note(trail, "%s", dlerror());
        return 0;
    }
    if (!describe(handle, lib, trail, name)) {
        dlclose(handle);
        return 0;
    }
    if (!find_home(lib->path, lib->minor, lib->home)) {
        note(trail, "%s: Python %s without its standard library (no lib/python3.%d/os.py "
             "above it)", lib->path, lib->version, lib->minor);
        dlclose(handle);
        return 0;
    }
    /* Extension modules (lib-dynload) resolve the interpreter's symbols globally. */
    if (!dlopen(lib->path, RTLD_NOW | RTLD_GLOBAL | RTLD_NOLOAD)) {
        note(trail, "%s", dlerror());
        dlclose(handle);
        return 0;
    }
    lib->handle = handle;
    return 1;
}

static int is_libpython(const char *path, int *minor) {
    const char *base = strrchr(path, '/');
    base = base ? base + 1 : path;
    int n = 0;
    return sscanf(base, "libpython3.%d.so%n", minor, &n) == 1 && n > 0;
}

/* HAPTICFMU_PYTHON names a library, or a prefix with libpython3.X.so* in a lib directory. */
static int try_override(const char *value, int builder_minor, Library *lib, Trail *trail) {
    if (!is_directory(value))
        return try_library(value, 1, lib, trail);
    char pattern[PATH_MAX + 64];
    glob_t found = {0};
    snprintf(pattern, sizeof pattern, "%s/lib*/libpython3.*.so*", value);
    glob(pattern, 0, NULL, &found);
    snprintf(pattern, sizeof pattern, "%s/lib/*/libpython3.*.so*", value);
    glob(pattern, GLOB_APPEND, NULL, &found);
    int ok = 0;
    /* the builder's version first, then newest first (older ones are named, not used) */
    for (int pass = 0; pass < 2 && !ok; pass++) {
        for (int minor = NEWEST_MINOR; minor >= 0 && !ok; minor--) {
            if ((pass == 0) != (minor == builder_minor)) continue;
            for (size_t i = 0; i < found.gl_pathc && !ok; i++) {
                int m;
                if (is_libpython(found.gl_pathv[i], &m) && m == minor)
                    ok = try_library(found.gl_pathv[i], 1, lib, trail);
            }
        }
    }
    if (!ok && found.gl_pathc == 0)
        note(trail, "%s: no lib*/libpython3.*.so* in this directory", value);
    globfree(&found);
    return ok;
}

static int find_library(const char *builder_libpython, int builder_minor, Library *lib,
                        Trail *trail) {
    const char *override = getenv("HAPTICFMU_PYTHON");
    if (override && *override) {
        note(trail, "HAPTICFMU_PYTHON=%s", override);
        return try_override(override, builder_minor, lib, trail);
    }
    if (builder_libpython && *builder_libpython && try_library(builder_libpython, 1, lib, trail))
        return 1;
    char soname[64];
    if (builder_minor >= 0) {
        snprintf(soname, sizeof soname, "libpython3.%d.so.1.0", builder_minor);
        if (try_library(soname, 0, lib, trail)) return 1;
    }
    for (int minor = NEWEST_MINOR; minor >= OLDEST_MINOR; minor--) {
        if (minor == builder_minor) continue;
        snprintf(soname, sizeof soname, "libpython3.%d.so.1.0", minor);
        if (try_library(soname, 0, lib, trail)) return 1;
    }
    return 0;
}

/* A function of the loaded libpython, typed. */
#define SYMBOL(type, name) __typeof__((type)0) name = (type)dlsym(lib->handle, #name)

/* Python 3.14+: the configuration by name (PEP 741); "" or why it failed in `error`. */
static void initialize_by_name(const Library *lib, const char *program, int use_environment,
                               char *error, size_t size) {
    SYMBOL(void *(*)(void), PyInitConfig_Create);
    SYMBOL(void (*)(void *), PyInitConfig_Free);
    SYMBOL(int (*)(void *, const char *, long long), PyInitConfig_SetInt);
    SYMBOL(int (*)(void *, const char *, const char *), PyInitConfig_SetStr);
    SYMBOL(int (*)(void *, const char **), PyInitConfig_GetError);
    SYMBOL(int (*)(void *), Py_InitializeFromInitConfig);
    if (!PyInitConfig_Create || !PyInitConfig_Free || !PyInitConfig_SetInt ||
        !PyInitConfig_SetStr || !PyInitConfig_GetError || !Py_InitializeFromInitConfig) {
        snprintf(error, size, "Python %s lacks the PyInitConfig API", lib->version);
        return;
    }
    void *config = PyInitConfig_Create();
    if (!config) {
        snprintf(error, size, "PyInitConfig_Create failed");
        return;
    }
    int failed = PyInitConfig_SetStr(config, "home", lib->home) ||
                 (program[0] && PyInitConfig_SetStr(config, "program_name", program)) ||
                 PyInitConfig_SetInt(config, "install_signal_handlers", 0) ||
                 PyInitConfig_SetInt(config, "utf8_mode", 1) ||
                 (use_environment && (PyInitConfig_SetInt(config, "isolated", 0) ||
                                      PyInitConfig_SetInt(config, "use_environment", 1) ||
                                      PyInitConfig_SetInt(config, "user_site_directory", 1))) ||
                 Py_InitializeFromInitConfig(config) < 0;
    const char *message = NULL;
    if (failed && PyInitConfig_GetError(config, &message) && message)
        snprintf(error, size, "%s", message);
    else if (failed)
        snprintf(error, size, "Py_InitializeFromInitConfig failed");
    PyInitConfig_Free(config);
}

/* A failed PyStatus as "func: message" in `error`; whether it failed. */
static int status_failed(PyStatus status, char *error, size_t size) {
    if (status.type)
        snprintf(error, size, "%s%s%s", status.func ? status.func : "", status.func ? ": " : "",
                 status.err_msg ? status.err_msg : "failed");
    return status.type != 0;
}

/* UTF-8 mode: paths and text are UTF-8 whatever the host's locale (a C host that never
 * called setlocale would otherwise give Python an ASCII file system encoding). */
static int preinitialize(const Library *lib, int use_environment, char *error, size_t size) {
    SYMBOL(void (*)(void *), PyPreConfig_InitIsolatedConfig);
    SYMBOL(void (*)(void *), PyPreConfig_InitPythonConfig);
    SYMBOL(PyStatus (*)(const void *), Py_PreInitialize);
    if (!PyPreConfig_InitIsolatedConfig || !PyPreConfig_InitPythonConfig || !Py_PreInitialize) {
        snprintf(error, size, "Python %s lacks the PyConfig API", lib->version);
        return 0;
    }
    union {
        char bytes[PYPRECONFIG_SIZE];
        int align;
    } pre;
    memset(&pre, 0, sizeof pre);
    if (use_environment) PyPreConfig_InitPythonConfig(pre.bytes);
    else PyPreConfig_InitIsolatedConfig(pre.bytes);
    *(int *)(pre.bytes + PYPRECONFIG_UTF8_MODE) = 1;
    return !status_failed(Py_PreInitialize(pre.bytes), error, size);
}

/* Python 3.9-3.13: the PyConfig struct, by the offsets of its version; "" or why it failed. */
static void initialize_by_layout(const Library *lib, const char *program, int use_environment,
                                 char *error, size_t size) {
    SYMBOL(void (*)(void *), PyConfig_InitIsolatedConfig);
    SYMBOL(void (*)(void *), PyConfig_InitPythonConfig);
    SYMBOL(PyStatus (*)(void *, void *, const char *), PyConfig_SetBytesString);
    SYMBOL(PyStatus (*)(const void *), Py_InitializeFromConfig);
    SYMBOL(void (*)(void *), PyConfig_Clear);
    if (!PyConfig_InitIsolatedConfig || !PyConfig_InitPythonConfig ||
        !PyConfig_SetBytesString || !Py_InitializeFromConfig || !PyConfig_Clear) {
        snprintf(error, size, "Python %s lacks the PyConfig API", lib->version);
        return;
    }
    if (!preinitialize(lib, use_environment, error, size)) return;
    union {
        char bytes[PYCONFIG_SIZE];
        long double align;
    } config;
    memset(&config, 0, sizeof config);
    size_t home = PYCONFIG_FIELDS[lib->minor - OLDEST_MINOR].home;
    size_t program_name = PYCONFIG_FIELDS[lib->minor - OLDEST_MINOR].program_name;
    if (use_environment) {
        PyConfig_InitPythonConfig(config.bytes);
        *(int *)(config.bytes + PYCONFIG_INSTALL_SIGNAL_HANDLERS) = 0; /* the host's signals */
    } else {
        PyConfig_InitIsolatedConfig(config.bytes);
    }
    PyStatus status = PyConfig_SetBytesString(config.bytes, config.bytes + home, lib->home);
    if (!status.type && program[0])
        status = PyConfig_SetBytesString(config.bytes, config.bytes + program_name, program);
    if (!status.type) status = Py_InitializeFromConfig(config.bytes);
    status_failed(status, error, size);
    PyConfig_Clear(config.bytes);
}
#undef SYMBOL

/* Start the interpreter of `lib` with an explicit configuration; "" or why it failed. */
static void initialize(const Library *lib, char *error, size_t size) {
    int use_environment = getenv("HAPTICFMU_PYTHON_USE_ENVIRONMENT") &&
                          strcmp(getenv("HAPTICFMU_PYTHON_USE_ENVIRONMENT"), "1") == 0;
    char program[PATH_MAX + 32];
    snprintf(program, sizeof program, "%s/bin/python3.%d", lib->home, lib->minor);
    if (access(program, X_OK) != 0) program[0] = '\0';  /* sys.executable stays unknown */
    error[0] = '\0';
    if (lib->minor >= 14)
        initialize_by_name(lib, program, use_environment, error, size);
    else
        initialize_by_layout(lib, program, use_environment, error, size);
}

/* The API table from `handle`; the name of the first missing function, or NULL. */
static const char *bind_api(void *handle) {
#define BIND(field, name)                                          \
    if (!(*(void **)&py.field = dlsym(handle, name))) return name;
    BIND(GILState_Ensure, "PyGILState_Ensure") BIND(GILState_Release, "PyGILState_Release")
    BIND(Compile, "Py_CompileString") BIND(EvalCode, "PyEval_EvalCode")
    BIND(Dict_New, "PyDict_New") BIND(Eval_GetBuiltins, "PyEval_GetBuiltins")
    BIND(Dict_SetItemString, "PyDict_SetItemString")
    BIND(Dict_GetItemString, "PyDict_GetItemString")
    BIND(Object_GetAttrString, "PyObject_GetAttrString")
    BIND(Object_CallObject, "PyObject_CallObject")
    BIND(Object_CallMethod, "PyObject_CallMethod")
    BIND(Object_CallFunction, "PyObject_CallFunction")
    BIND(Object_Call, "PyObject_Call") BIND(Object_IsTrue, "PyObject_IsTrue")
    BIND(Object_Str, "PyObject_Str") BIND(Bytes_AsStringAndSize, "PyBytes_AsStringAndSize")
    BIND(Bytes_FromStringAndSize, "PyBytes_FromStringAndSize")
    BIND(Float_FromDouble, "PyFloat_FromDouble") BIND(Tuple_Pack, "PyTuple_Pack")
    BIND(Unicode_AsUTF8, "PyUnicode_AsUTF8") BIND(DecRef, "Py_DecRef")
    BIND(Err_Fetch, "PyErr_Fetch") BIND(Err_Clear, "PyErr_Clear")
    BIND(GILState_GetThisThreadState, "PyGILState_GetThisThreadState")
    BIND(Eval_SaveThread, "PyEval_SaveThread")
#undef BIND
    return NULL;
}

typedef int (*IsInitialized)(void);

static int start_locked(const char *builder_libpython, int builder_minor, PythonReport report,
                        void *context) {
    Library lib;
    memset(&lib, 0, sizeof lib);
    Trail trail = {{0}, 0};
    IsInitialized is_initialized = (IsInitialized)dlsym(RTLD_DEFAULT, "Py_IsInitialized");
    if (is_initialized) { /* the host's own Python (or another FMU's) */
        lib.handle = RTLD_DEFAULT;
        if (!describe(RTLD_DEFAULT, &lib, &trail, "this process's Python")) {
            report(context, 3, trail.text);
            return 0;
        }
        if (!is_initialized() && !find_home(lib.path, lib.minor, lib.home)) {
            report(context, 3, "this process has a Python library that is not initialized "
                   "and has no standard library above it");
            return 0;
        }
    } else if (!find_library(builder_libpython, builder_minor, &lib, &trail)) {
        char message[sizeof trail.text + 256];
        snprintf(message, sizeof message, "no usable Python found; tried: %s. Set "
                 "HAPTICFMU_PYTHON to a libpython3.X.so or a Python prefix (CPython 3.%d or "
                 "newer, built with --enable-shared)", trail.text, OLDEST_MINOR);
        report(context, 3, message);
        return 0;
    }
    const char *missing = bind_api(lib.handle);
    if (missing) {
        char message[PATH_MAX + 128];
        snprintf(message, sizeof message, "%s (Python %s) lacks %s", lib.path, lib.version,
                 missing);
        report(context, 3, message);
        return 0;
    }
    is_initialized = (IsInitialized)dlsym(lib.handle, "Py_IsInitialized");
    if (is_initialized && is_initialized()) return 1;
    char error[1024];
    initialize(&lib, error, sizeof error);
    if (error[0]) { /* a Python that failed to start cannot be started again */
        snprintf(failure, sizeof failure, "Python %s from %s (home %s) failed to start: %s",
                 lib.version, lib.path, lib.home, error);
        report(context, 3, failure);
        return 0;
    }
    py.Eval_SaveThread(); /* release the GIL: every call takes it */
    char message[2 * PATH_MAX + 64];
    snprintf(message, sizeof message, "started Python %s from %s (home %s)", lib.version,
             lib.path, lib.home);
    report(context, 0, message);
    return 1;
}

int python_start(const char *builder_libpython, int builder_minor, PythonReport report,
                 void *context) {
    pthread_mutex_lock(&lock);
    if (!ready && failure[0]) {
        report(context, 3, failure);
    } else if (!ready) {
        IsInitialized running = (IsInitialized)dlsym(RTLD_DEFAULT, "Py_IsInitialized");
        if (running && running()) { /* joining a running Python needs no process lock */
            ready = start_locked(builder_libpython, builder_minor, report, context);
        } else {
            /* Every copy of this runtime in the process (one per FMU binary, each with its
             * own statics) starts Python under one lock they all share, stderr's stream
             * lock: two FMUs instantiated at once on two threads do not both initialize it,
             * and no lock outlives the process. */
            flockfile(stderr);
            ready = start_locked(builder_libpython, builder_minor, report, context);
            funlockfile(stderr);
        }
    }
    pthread_mutex_unlock(&lock);
    return ready;
}
