/* The tests' and benchmarks' random numbers: splitmix64, so that no figure depends on the C
 * library's rand(), and Box-Muller normals. A file defines TEST_RNG_SEED (its own stream)
 * before including this; rng_state may be reset to replay a stream. */
#ifndef PARTFIT_TEST_RAND_H
#define PARTFIT_TEST_RAND_H

#include <math.h>
#include <stdint.h>

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

static uint64_t rng_state = TEST_RNG_SEED;

/* Uniform in [0, 1). */
static inline double urand(void)
{
    uint64_t z = (rng_state += 0x9e3779b97f4a7c15ull);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return (double)((z ^ (z >> 31)) >> 11) / 9007199254740992.0;
}

/* Standard normal. */
static inline double nrand(void)
{
    double u = urand() + 1e-300, v = urand();
    return sqrt(-2 * log(u)) * cos(2 * M_PI * v);
}

#endif
