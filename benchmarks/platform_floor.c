/* The platform's floor for a 1 kHz paced loop, with no Python at all: SCHED_FIFO (where
 * permitted), memory locked, absolute deadlines (clock_nanosleep TIMER_ABSTIME), 80 us of busy
 * work a period. Whatever lateness this sees, the machine (its scheduler, its hypervisor)
 * imposes on any paced loop. Usage: platform_floor SECONDS; built and run by realtime.py. */
#include <sched.h>
#include <stdio.h>
#include <stdlib.h>
#include <sys/mman.h>
#include <time.h>

static long long now_ns(void) {
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return t.tv_sec * 1000000000LL + t.tv_nsec;
}

int main(int argc, char **argv) {
    struct sched_param fifo = {.sched_priority = 50};
    int realtime = sched_setscheduler(0, SCHED_FIFO, &fifo) == 0;
    mlockall(MCL_CURRENT | MCL_FUTURE);
    long steps = (long)((argc > 1 ? atof(argv[1]) : 60.0) * 1000);
    long long deadline = now_ns(), worst = 0;
    long over_half = 0, over_two = 0;
    for (long k = 0; k < steps; k++) {
        deadline += 1000000;
        struct timespec at = {deadline / 1000000000LL, deadline % 1000000000LL};
        clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &at, NULL);
        long long late = now_ns() - deadline;
        if (late > worst) worst = late;
        over_half += late > 500000;
        over_two += late > 2000000;
        for (long long start = now_ns(); now_ns() - start < 80000;) {
        }
    }
    printf("max %.3f ms; %ld of %ld steps later than 0.5 ms, %ld later than 2 ms [%s]\n",
           worst / 1e6, over_half, steps, over_two, realtime ? "SCHED_FIFO" : "SCHED_OTHER");
    return 0;
}
