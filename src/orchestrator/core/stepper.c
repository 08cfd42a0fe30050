/* The master's hot path in C: one plan of FMI calls (orchestrator.core.plans) per call from Python.
 *
 * From Python every FMI call is a ctypes call (~0.8 us of argument conversion and GIL
 * hand-over) and every connection a ctypes array copy; a 6-DOF point makes 17 calls and ~50
 * copies. Here a whole plan is one ctypes call: a point's resolve with its divergence test and
 * the recorders' rows, or the steps. The calls, their order, their arguments and the checks
 * are the Python reference's (orchestrator.core.hot_path), the fallback without a compiler.
 * A component of decimation n is called at the points k % n == 0.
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
    long long every; /* the component's decimation: the call is made at points k % every == 0 */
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

enum { WARNING = 1 }; /* fmi2Warning, fmi3Warning: a status above it stops the run */

/* Make the calls of calls[0 .. n) due at point k (each after its copies) at time t. Returns
 * -1, or the index of the first call whose status exceeded a warning or that asked to
 * terminate the simulation (fmi3DoStep's terminateSimulation), the status in *status; no
 * call after it. */
static long run(const Call *calls, size_t n, const Copy *copies, double t, long long k,
                int *status) {
    for (size_t i = 0; i < n; i++) {
        const Call *c = &calls[i];
        if (c->every != 1 && k % c->every) continue;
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

/* A recorder's block, filled a row [k, signals..., extra...] at every point k % every == 0. */
typedef struct {
    double *block;
    size_t width; /* 1 + n_signals + n_extra */
    size_t count; /* rows in the block */
    size_t rows;  /* rows filled */
    long long every;
    const double *extra; /* copied after the signals (the pacer's values), n_extra of them */
    size_t n_extra;
} Tap;

typedef struct {
    size_t index; /* into the signals */
    double limit; /* |signals[index]| <= limit */
} Limit;

/* One plan (a resolve or the steps), the divergence tests and the taps its points fill. */
typedef struct {
    const Call *calls;
    size_t n;
    const Copy *copies;
    const double *signals;
    size_t n_signals;
    double bound;
    const Limit *limits; /* an output's own bound (System.bounds) */
    size_t n_limits;
    Tap *const *taps;
    size_t n_taps;
    int status;
} Point;

enum { KEPT = -1, OUT_OF_BOUND = -2, BLOCK_FULL = -3 };

static int within(const Point *p) {
    for (size_t i = 0; i < p->n_signals; i++)
        if (!(fabs(p->signals[i]) <= p->bound)) return 0;
    for (size_t i = 0; i < p->n_limits; i++)
        if (fabs(p->signals[p->limits[i].index]) > p->limits[i].limit) return 0;
    return 1;
}

/* Resolve point k at time t: the plan's calls due, then every output finite and within its
 * bounds, then its row into each tap that keeps it. Returns KEPT, OUT_OF_BOUND (no row
 * kept), BLOCK_FULL (kept, and a tap's last row filled), or the index of the failing call
 * (its status in p->status). */
__attribute__((visibility("default"))) long hapticfmu_point(Point *p, double t, long long k) {
    long failed = run(p->calls, p->n, p->copies, t, k, &p->status);
    if (failed >= 0) return failed;
    if (!within(p)) return OUT_OF_BOUND;
    long outcome = KEPT;
    for (size_t i = 0; i < p->n_taps; i++) {
        Tap *tap = p->taps[i];
        if (tap->every != 1 && k % tap->every) continue;
        double *row = tap->block + tap->rows * tap->width;
        row[0] = (double)k;
        memcpy(row + 1, p->signals, p->n_signals * sizeof *p->signals);
        if (tap->n_extra)
            memcpy(row + 1 + p->n_signals, tap->extra, tap->n_extra * sizeof *tap->extra);
        if (++tap->rows == tap->count) outcome = BLOCK_FULL;
    }
    return outcome;
}

/* Step from point k at time t: the plan's calls due. Returns -1 or the failing call's index
 * (its status in p->status). */
__attribute__((visibility("default"))) long hapticfmu_step(Point *p, double t, long long k) {
    return run(p->calls, p->n, p->copies, t, k, &p->status);
}

/* The layout of every struct above and the constants, which stepper.py checks its ctypes
 * mirror against when it loads this library: sizes, offsets and values by name. */
typedef struct {
    const char *name;
    long long value;
} Layout;

#define SIZE(type) {#type, (long long)sizeof(type)}
#define FIELD(type, field) {#type "." #field, (long long)offsetof(type, field)}
#define CONSTANT(name) {#name, (long long)(name)}

static const Layout layout[] = {
    SIZE(Copy), FIELD(Copy, destination), FIELD(Copy, source),
    SIZE(Call), FIELD(Call, function), FIELD(Call, handle), FIELD(Call, vr), FIELD(Call, n),
    FIELD(Call, values), FIELD(Call, step), FIELD(Call, first_copy), FIELD(Call, n_copies),
    FIELD(Call, kind), FIELD(Call, event), FIELD(Call, terminate), FIELD(Call, early),
    FIELD(Call, last), FIELD(Call, every),
    SIZE(Tap), FIELD(Tap, block), FIELD(Tap, width), FIELD(Tap, count), FIELD(Tap, rows),
    FIELD(Tap, every), FIELD(Tap, extra), FIELD(Tap, n_extra),
    SIZE(Limit), FIELD(Limit, index), FIELD(Limit, limit),
    SIZE(Point), FIELD(Point, calls), FIELD(Point, n), FIELD(Point, copies),
    FIELD(Point, signals), FIELD(Point, n_signals), FIELD(Point, bound), FIELD(Point, limits),
    FIELD(Point, n_limits), FIELD(Point, taps), FIELD(Point, n_taps), FIELD(Point, status),
    CONSTANT(VALUES2), CONSTANT(STEP2), CONSTANT(VALUES3), CONSTANT(STEP3),
    CONSTANT(WARNING), CONSTANT(KEPT), CONSTANT(OUT_OF_BOUND), CONSTANT(BLOCK_FULL),
};

/* The layout table and, in *n, its length. */
__attribute__((visibility("default"))) const Layout *hapticfmu_layout(size_t *n) {
    *n = sizeof layout / sizeof layout[0];
    return layout;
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
