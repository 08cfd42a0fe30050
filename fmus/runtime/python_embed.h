/* Finding and starting a CPython for the FMU runtime (python_embed.c). No Python header is
 * included: every function is looked up at run time in whichever libpython is used, so one
 * binary serves every CPython 3.9 or newer. */
#ifndef HAPTICFMU_PYTHON_EMBED_H
#define HAPTICFMU_PYTHON_EMBED_H

#include <stddef.h>

typedef struct _object PyObject;

/* The CPython API the runtime calls, public functions only. */
typedef struct {
    int (*GILState_Ensure)(void);
    void (*GILState_Release)(int);
    void *(*GILState_GetThisThreadState)(void);
    void *(*Eval_SaveThread)(void);
    PyObject *(*Compile)(const char *source, const char *filename, int start);
    PyObject *(*EvalCode)(PyObject *code, PyObject *globals, PyObject *locals);
    PyObject *(*Dict_New)(void);
    PyObject *(*Eval_GetBuiltins)(void);
    int (*Dict_SetItemString)(PyObject *, const char *, PyObject *);
    PyObject *(*Dict_GetItemString)(PyObject *, const char *);
    PyObject *(*Object_GetAttrString)(PyObject *, const char *);
    PyObject *(*Object_CallObject)(PyObject *, PyObject *);
    PyObject *(*Object_CallMethod)(PyObject *, const char *, const char *, ...);
    PyObject *(*Object_CallFunction)(PyObject *, const char *, ...);
    PyObject *(*Object_Call)(PyObject *, PyObject *, PyObject *);
    int (*Object_IsTrue)(PyObject *);
    PyObject *(*Object_Str)(PyObject *);
    int (*Bytes_AsStringAndSize)(PyObject *, char **, long *);
    PyObject *(*Bytes_FromStringAndSize)(const char *, long);
    PyObject *(*Float_FromDouble)(double);
    PyObject *(*Tuple_Pack)(long, ...);
    const char *(*Unicode_AsUTF8)(PyObject *);
    void (*DecRef)(PyObject *);
    void (*Err_Fetch)(PyObject **, PyObject **, PyObject **);
    void (*Err_Clear)(void);
} PythonApi;

extern PythonApi py;

/* What python_start reports: a message for the FMI logger at the given fmi2Status. */
typedef void (*PythonReport)(void *context, int status, const char *message);

/* Start the process's Python, or join the one it already runs; once per process. Returns 1
 * when `py` is ready (the GIL released), 0 after reporting what was tried and why each
 * candidate did not fit. `builder_libpython` and `builder_minor` come from the FMU's manifest
 * (the Python it was built with; "" and -1 when unknown). */
int python_start(const char *builder_libpython, int builder_minor, PythonReport report,
                 void *context);

/* 1 if `path` is a directory. Not stat(): it needs GLIBC_2.33, above our 2.17 baseline
 * (src/orchestrator/supply/glibc_baseline.h). */
int is_directory(const char *path);

#endif
