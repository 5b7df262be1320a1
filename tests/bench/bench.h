/* Shared helpers for the benchmarks: a monotonic clock and the "name value" output. */
#ifndef PF_BENCH_H
#define PF_BENCH_H

#include <stdio.h>
#include <time.h>

static inline double bench_now_ms(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return t.tv_sec * 1e3 + t.tv_nsec * 1e-6;
}

/* One figure a line, "name value"; make bench collects them into build/bench.txt. */
static inline void bench_print(const char *name, double value)
{
    printf("%s %.6g\n", name, value);
    fflush(stdout);
}

#endif
