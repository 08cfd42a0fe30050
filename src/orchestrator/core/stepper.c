/* The master's hot path in C: one plan of FMI calls (orchestrator.core.plans) per call from Python.
 *
 * From Python every FMI call is a ctypes call (~0.8 us of argument conversion and GIL
 * hand-over) and every connection a ctypes array copy; a 6-DOF point makes 17 calls and ~50
 * copies. Here a whole plan is one ctypes call. The calls, their order, their arguments and
 * the status check are the Python loop's (Loop.run), which stays the reference and fallback.
 * A call is of FMI 2 or FMI 3 (its kind): the same calls with FMI 3's extra arguments.
 */
#include <math.h>
#include <stdarg.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef unsigned int vr_t; /* fmi2ValueReference, fmi3ValueReference */
typedef int (*values_fn)(void *, const vr_t *, size_t, double *); /* fmi2GetReal/SetReal */
typedef int (*step_fn)(void *, double, double, int);              /* fmi2DoStep */
/* fmi3GetFloat64/SetFloat64 (nValues last), fmi3DoStep (its outputs last) */
typedef int (*values3_fn)(void *, const vr_t *, size_t, double *, size_t);
typedef int (*step3_fn)(void *, double, double, bool, bool *, bool *, bool *, double *);

enum { VALUES2, STEP2, VALUES3, STEP3 }; /* a call's kind */

typedef struct {
    double *destination;
    const double *source;
} Copy;

typedef struct {
    void *function;
    void *handle;
    const vr_t *vr;
    size_t n;
    double *values;
    double step;        /* a step's size; 0 for a get or a set */
    size_t first_copy;  /* this call's copies: copies[first_copy .. first_copy + n_copies) */
    size_t n_copies;
    int kind;
    bool *event, *terminate, *early; /* STEP3: fmi3DoStep's outputs */
    double *last;
} Call;

static int call(const Call *c, double t) {
    switch (c->kind) {
    case STEP2:
        return ((step_fn)c->function)(c->handle, t, c->step, 1);
    case VALUES3:
        return ((values3_fn)c->function)(c->handle, c->vr, c->n, c->values, c->n);
    case STEP3:
        return ((step3_fn)c->function)(c->handle, t, c->step, true, c->event, c->terminate,
                                       c->early, c->last);
    default:
        return ((values_fn)c->function)(c->handle, c->vr, c->n, c->values);
    }
}

#define WARNING 1 /* fmi2Warning: a status above it stops the run */

/* Make calls[0 .. n), each after its copies, at time t. Returns -1, or the index of the
 * first call whose status exceeded fmi2Warning or that asked to terminate the simulation
 * (fmi3DoStep's terminateSimulation), the status in *status; no call after it. */
__attribute__((visibility("default"))) long hapticfmu_run(const Call *calls, size_t n,
                                                          const Copy *copies, double t,
                                                          int *status) {
    for (size_t i = 0; i < n; i++) {
        const Call *c = &calls[i];
        for (size_t j = c->first_copy; j < c->first_copy + c->n_copies; j++)
            *copies[j].destination = *copies[j].source;
        int s = call(c, t);
        if (s > WARNING || (c->kind == STEP3 && *c->terminate)) {
            *status = s;
            return (long)i;
        }
    }
    return -1;
}

/* A recorder's block, filled a row [k, signals...] per point kept. */
typedef struct {
    double *block;
    size_t width; /* 1 + n_signals */
    size_t count; /* rows in the block */
    size_t rows;  /* rows filled */
} Tap;

/* One point's resolve plan, its divergence test and, optionally, the row kept. */
typedef struct {
    const Call *calls;
    size_t n;
    const Copy *copies;
    const double *signals;
    size_t n_signals;
    double bound;
    Tap *tap; /* NULL: no row kept */
    int status;
} Point;

enum { KEPT = -1, OUT_OF_BOUND = -2, BLOCK_FULL = -3 };

static int within(const double *values, size_t n, double bound) {
    for (size_t i = 0; i < n; i++)
        if (!(fabs(values[i]) <= bound)) return 0;
    return 1;
}

/* Resolve point k at time t: the plan, then every output finite and within the bound, then
 * its row into the tap. Returns KEPT, OUT_OF_BOUND (no row kept), BLOCK_FULL (kept, and the
 * tap's last row filled), or the index of the failing call (its status in p->status). */
__attribute__((visibility("default"))) long hapticfmu_point(Point *p, double t, double k) {
    long failed = hapticfmu_run(p->calls, p->n, p->copies, t, &p->status);
    if (failed >= 0) return failed;
    if (!within(p->signals, p->n_signals, p->bound)) return OUT_OF_BOUND;
    Tap *tap = p->tap;
    if (!tap) return KEPT;
    double *row = tap->block + tap->rows * tap->width;
    row[0] = k;
    memcpy(row + 1, p->signals, p->n_signals * sizeof *p->signals);
    return ++tap->rows == tap->count ? BLOCK_FULL : KEPT;
}

/* 1 if every value is finite and |value| <= bound (NaN fails), else 0. */
__attribute__((visibility("default"))) int hapticfmu_within(const double *values, size_t n,
                                                            double bound) {
    return within(values, n, bound);
}

/* The FMI logger the master gives its FMUs (orchestrator.core.fmu). A message is a printf format
 * (FMI 2.0, 2.1.5) whose arguments a ctypes callback cannot read: formatted here, the text
 * goes on to the instance's own Python logger, which componentEnvironment is. */
typedef void (*text_logger)(const char *instance, int status, const char *category,
                            const char *text);

__attribute__((visibility("default"))) void hapticfmu_log(void *environment, const char *instance,
                                                          int status, const char *category,
                                                          const char *format, ...) {
    va_list args, again;
    va_start(args, format);
    va_copy(again, args);
    int n = format ? vsnprintf(NULL, 0, format, args) : -1;
    char *text = n >= 0 ? malloc((size_t)n + 1) : NULL;
    if (text) vsnprintf(text, (size_t)n + 1, format, again);
    va_end(again);
    va_end(args);
    ((text_logger)environment)(instance, status, category, text ? text : format);
    free(text);
}
