/* A C FMI 2 host that calls FMUs from several threads at once, for the tests and benchmarks.
 * usage: threads_host THREADS STEPS BINARY UNZIPDIR GUID [BINARY UNZIPDIR GUID ...]
 * Thread i loads FMU i % count (each FMU's binary once), instantiates it under a name of its
 * own at the same moment as the others (a barrier), takes STEPS steps of 1 ms, terminates and
 * frees. Then the main thread does the same alone, for comparison. Prints "thread I: ok US"
 * (microseconds per step) or "thread I: failed at CALL"; exits 0 only if every thread did.
 * With HOST_STATE=1 each thread also saves the FMU state half way, serializes and
 * deserializes it, restores it at the end and takes the second half again. */
#include <dlfcn.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include "fmi2Functions.h"

typedef struct {
    fmi2InstantiateTYPE *instantiate;
    fmi2SetupExperimentTYPE *setup;
    fmi2EnterInitializationModeTYPE *enter;
    fmi2ExitInitializationModeTYPE *exit_init;
    fmi2DoStepTYPE *step;
    fmi2TerminateTYPE *terminate;
    fmi2FreeInstanceTYPE *free_instance;
    fmi2GetFMUstateTYPE *get_state;
    fmi2SetFMUstateTYPE *set_state;
    fmi2FreeFMUstateTYPE *free_state;
    fmi2SerializedFMUstateSizeTYPE *state_size;
    fmi2SerializeFMUstateTYPE *serialize;
    fmi2DeSerializeFMUstateTYPE *deserialize;
    const char *dir, *guid;
} Fmu;

typedef struct {
    int index, steps;
    Fmu *fmu;
    const char *failed;
    double us_per_step;
} Job;

static pthread_barrier_t start;

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                   fmi2String category, fmi2String message, ...) {
    (void)env;
    (void)status;
    (void)category;
    fprintf(stderr, "[%s] %s\n", name ? name : "", message ? message : "");
}

static double now(void) {
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return t.tv_sec + 1e-9 * t.tv_nsec;
}

/* The state saved half way, through its bytes, and the second half again; NULL or what failed. */
static const char *restore_and_repeat(Fmu *f, fmi2Component c, fmi2FMUstate saved, int steps) {
    size_t size = 0;
    if (f->state_size(c, saved, &size) > fmi2Warning) return "fmi2SerializedFMUstateSize";
    fmi2Byte *bytes = malloc(size);
    fmi2FMUstate copy = NULL;
    if (f->serialize(c, saved, bytes, size) > fmi2Warning) return "fmi2SerializeFMUstate";
    if (f->deserialize(c, bytes, size, &copy) > fmi2Warning) return "fmi2DeSerializeFMUstate";
    free(bytes);
    if (f->set_state(c, copy) > fmi2Warning) return "fmi2SetFMUstate";
    if (f->free_state(c, &copy) > fmi2Warning || f->free_state(c, &saved) > fmi2Warning)
        return "fmi2FreeFMUstate";
    for (int k = steps / 2; k < steps; k++)
        if (f->step(c, k * 1e-3, 1e-3, fmi2True) > fmi2Warning) return "fmi2DoStep";
    return NULL;
}

static void *run(void *arg) {
    Job *job = arg;
    Fmu *f = job->fmu;
    char name[32], resources[4200];
    snprintf(name, sizeof name, "thread-%d", job->index);
    snprintf(resources, sizeof resources, "file://%s/resources", f->dir);
    fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
    if (job->index >= 0) pthread_barrier_wait(&start);
    fmi2Component c = f->instantiate(name, fmi2CoSimulation, f->guid, resources, &callbacks,
                                     fmi2False, fmi2False);
    if (!c) {
        job->failed = "fmi2Instantiate";
        return NULL;
    }
    if (f->setup(c, fmi2False, 0.0, 0.0, fmi2False, 0.0) > fmi2Warning ||
        f->enter(c) > fmi2Warning || f->exit_init(c) > fmi2Warning) {
        job->failed = "initialization";
        return NULL;
    }
    double t0 = now();
    const char *with_state = getenv("HOST_STATE");
    fmi2FMUstate saved = NULL;
    for (int k = 0; k < job->steps; k++) {
        if (with_state && k == job->steps / 2 && f->get_state(c, &saved) > fmi2Warning) {
            job->failed = "fmi2GetFMUstate";
            return NULL;
        }
        if (f->step(c, k * 1e-3, 1e-3, fmi2True) > fmi2Warning) {
            job->failed = "fmi2DoStep";
            return NULL;
        }
    }
    job->us_per_step = (now() - t0) / job->steps * 1e6;
    if (with_state && (job->failed = restore_and_repeat(f, c, saved, job->steps))) return NULL;
    if (f->terminate(c) > fmi2Warning) job->failed = "fmi2Terminate";
    f->free_instance(c);
    return NULL;
}

#define LOAD(field, name)                                                 \
    if (!(*(void **)&f->field = dlsym(lib, name))) {                      \
        fprintf(stderr, "missing %s\n", name);                            \
        return 2;                                                         \
    }

int main(int argc, char **argv) {
    if (argc < 6 || (argc - 3) % 3) {
        fprintf(stderr, "usage: threads_host THREADS STEPS BINARY UNZIPDIR GUID ...\n");
        return 1;
    }
    int threads = atoi(argv[1]), steps = atoi(argv[2]), count = (argc - 3) / 3;
    Fmu *fmus = calloc((size_t)count, sizeof *fmus);
    for (int i = 0; i < count; i++) {
        Fmu *f = &fmus[i];
        void *lib = dlopen(argv[3 + 3 * i], RTLD_NOW | RTLD_LOCAL);
        if (!lib) {
            fprintf(stderr, "dlopen: %s\n", dlerror());
            return 2;
        }
        LOAD(instantiate, "fmi2Instantiate") LOAD(setup, "fmi2SetupExperiment")
        LOAD(enter, "fmi2EnterInitializationMode") LOAD(exit_init, "fmi2ExitInitializationMode")
        LOAD(step, "fmi2DoStep") LOAD(terminate, "fmi2Terminate")
        LOAD(free_instance, "fmi2FreeInstance") LOAD(get_state, "fmi2GetFMUstate")
        LOAD(set_state, "fmi2SetFMUstate") LOAD(free_state, "fmi2FreeFMUstate")
        LOAD(state_size, "fmi2SerializedFMUstateSize") LOAD(serialize, "fmi2SerializeFMUstate")
        LOAD(deserialize, "fmi2DeSerializeFMUstate")
        f->dir = argv[4 + 3 * i];
        f->guid = argv[5 + 3 * i];
    }
    pthread_barrier_init(&start, NULL, (unsigned)threads);
    pthread_t *ids = calloc((size_t)threads, sizeof *ids);
    Job *jobs = calloc((size_t)threads + 1, sizeof *jobs);
    for (int i = 0; i < threads; i++) {
        jobs[i] = (Job){i, steps, &fmus[i % count], NULL, 0.0};
        pthread_create(&ids[i], NULL, run, &jobs[i]);
    }
    int ok = 1;
    for (int i = 0; i < threads; i++) {
        pthread_join(ids[i], NULL);
        if (jobs[i].failed) printf("thread %d: failed at %s\n", i, jobs[i].failed);
        else printf("thread %d: ok %.3f\n", i, jobs[i].us_per_step);
        ok &= !jobs[i].failed;
    }
    jobs[threads] = (Job){-1, steps, &fmus[0], NULL, 0.0}; /* the main thread, alone */
    run(&jobs[threads]);
    if (jobs[threads].failed) printf("main: failed at %s\n", jobs[threads].failed);
    else printf("main: ok %.3f\n", jobs[threads].us_per_step);
    ok &= !jobs[threads].failed;
    return ok ? 0 : 3;
}
