/* The version-neutral core of hapticfmu's FMU runtime (hapticfmu_runtime.c), as its FMI entry
 * layers see it: fmi2_entry.c (FMI 2.0) and fmi3_entry.c (FMI 3.0) are each compiled with it
 * into an FMU's binary. A layer translates its version's calls into these and never touches
 * Python; everything that crosses into the slave is here, checked once for both versions.
 *
 * Every function taking a call name uses it in the messages it logs ("fmi2GetReal: ...").
 * Statuses are FMI's numbers, which FMI 2 and FMI 3 share (OK 0 ... Fatal 4). */
#ifndef HAPTICFMU_RUNTIME_H
#define HAPTICFMU_RUNTIME_H

#include <limits.h>
#include <stddef.h>
#include "python_embed.h"

enum { STATUS_OK = 0, STATUS_WARNING = 1, STATUS_DISCARD = 2, STATUS_ERROR = 3, STATUS_FATAL = 4 };

typedef unsigned int ValueReference; /* fmi2ValueReference, fmi3ValueReference */
typedef struct Instance Instance;

/* How a layer tells its host a message of an instance, at an FMI status. */
typedef void (*HostLog)(const Instance *inst, int status, const char *category, const char *text);

struct Instance {
    unsigned magic;
    char name[256];
    char resources[PATH_MAX];
    char guid[256];     /* FMI 2's guid, FMI 3's instantiationToken */
    HostLog host_log;
    const void *host;   /* what host_log needs (the layer's callbacks) */
    const char *made_by; /* the layer's instantiate call, in messages about making the slave */
    int logging;
    PyObject *slave;
    PyObject *step;     /* bound do_step */
    PyObject *refresh;  /* bound _refresh */
    double *u, *y;      /* the slave's input and output buffers */
    signed char *valid; /* [0] nonzero: y holds the current outputs; [1]: log pending */
    long n_map;         /* in_slot/out_slot are indexed by value reference */
    long *in_slot, *out_slot;
};

typedef struct {
    char guid[256];
    char libpython[PATH_MAX];
    int minor;
    long time_vr; /* FMI 3: the value reference of the independent variable; -1 if none */
} Manifest;

/* A new instance of `size` bytes (a layer's struct may begin with an Instance), not yet live:
 * its logger works, nothing else. NULL when out of memory. */
Instance *instance_new(size_t size, const char *made_by, const char *name, int logging,
                       HostLog host_log, const void *host);
/* Start the slave of the FMU whose resources are the directory `resources` (`given`: as the
 * host gave it, for messages; NULL resources: not a directory), if `token` is its manifest's
 * GUID: 1 and the instance is live (the manifest in *manifest), or 0 with the reason logged
 * (then free it). */
int instance_start(Instance *inst, const char *resources, const char *given, const char *token,
                   int visible, Manifest *manifest);
/* Release a live or new instance's slave and memory; any other handle is left alone. */
void instance_free(void *handle);
/* The live instance behind a handle, or NULL (the reason logged, or on stderr for a handle
 * that is no instance). */
Instance *instance_live(void *handle, const char *call);
/* Log an error of `call` (inst may be NULL: then on stderr). */
void instance_fail(const Instance *inst, const char *call, const char *why);
/* Log "hapticfmu: what[: detail]" at fmi Error. */
void instance_report(const Instance *inst, const char *what, const char *detail);
/* "call: not supported by this FMU", fmi Error; `handle` need not be an instance. */
int instance_unsupported(void *handle, const char *call);

int instance_setup(Instance *inst, const char *call, double start, int stop_defined,
                   double stop);
int instance_enter_initialization(Instance *inst, const char *call);
int instance_exit_initialization(Instance *inst, const char *call);
int instance_terminate(Instance *inst, const char *call);
/* A new slave in place of the old one (fmi Error for a handle that is no instance); after a
 * failure the instance refuses every call but a reset and instance_free. */
int instance_reset(void *handle);
/* The slave's time: its start time, then the end of its last step (FMI 3's `time`). */
int instance_time(Instance *inst, const char *call, double *t);
/* fmi Discard when the slave's do_step returned False. */
int instance_step(Instance *inst, const char *call, double t, double h);

/* Values by value reference: reals (double), integers (int32) and booleans (int: 0 or 1). */
int instance_get_reals(Instance *inst, const char *call, const ValueReference r[], size_t n,
                       double v[]);
int instance_set_reals(Instance *inst, const char *call, const ValueReference r[], size_t n,
                       const double v[]);
int instance_get_integers(Instance *inst, const char *call, const ValueReference r[], size_t n,
                          int v[]);
int instance_set_integers(Instance *inst, const char *call, const ValueReference r[], size_t n,
                          const int v[]);
int instance_get_booleans(Instance *inst, const char *call, const ValueReference r[], size_t n,
                          int v[]);
int instance_set_booleans(Instance *inst, const char *call, const ValueReference r[], size_t n,
                          const int v[]);
/* 1 if n values may be read at r and v (none null when n > 0, not absurdly many), else 0
 * with the reason logged. */
int instance_arrays_given(const Instance *inst, const char *call, size_t n, const void *r,
                          const void *v);

/* FMU state: an opaque SavedState holding the slave's declared, versioned bytes (see the
 * core). Get overwrites a state given back in *s; Deserialize checks the bytes whole first. */
typedef struct SavedState SavedState;
int instance_state_get(Instance *inst, const char *call, SavedState **s);
int instance_state_set(Instance *inst, const char *call, const SavedState *s);
int instance_state_free(Instance *inst, const char *call, SavedState **s);
int instance_state_size(Instance *inst, const char *call, const SavedState *s, size_t *n);
int instance_state_serialize(Instance *inst, const char *call, const SavedState *s, char *out,
                             size_t n);
int instance_state_deserialize(Instance *inst, const char *call, const char *in, size_t n,
                               SavedState **s);

/* "file:///a/b%20c" -> "/a/b c"; 0 if empty or too long. */
int resources_path(const char *uri, char *out, size_t size);

#endif
