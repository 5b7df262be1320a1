/* Private helpers shared by the core's stages. Not installed. */
#ifndef PF_INTERNAL_H
#define PF_INTERNAL_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "partfit.h"

/* a * b into *out; false (and *out untouched) when it overflows. */
static inline bool pf__mul_size(size_t a, size_t b, size_t *out)
{
    if (a != 0 && b > SIZE_MAX / a)
        return false;
    *out = a * b;
    return true;
}

/* a * b * c into *out; false when it overflows. */
static inline bool pf__mul3_size(size_t a, size_t b, size_t c, size_t *out)
{
    size_t ab;
    return pf__mul_size(a, b, &ab) && pf__mul_size(ab, c, out);
}

/* calloc of n elements of size bytes, NULL on overflow or failure. */
void *pf__calloc(size_t n, size_t size);
/* malloc of n elements of size bytes, NULL on overflow or failure. */
void *pf__malloc(size_t n, size_t size);

/* Wall-clock milliseconds from an arbitrary origin (C11 timespec_get), for stage timings. */
double pf__now_ms(void);

/* The whole of a file into a malloc'd buffer (*data, *size); PF_ERR_IO if it cannot be read,
 * PF_ERR_SIZE beyond max_bytes, PF_ERR_NOMEM. The buffer has one spare byte, set to NUL. */
enum pf_status pf__read_file(const char *path, size_t max_bytes, char **data, size_t *size);
/* Writes size bytes to path; PF_ERR_IO on any failure, and then no file is left. */
enum pf_status pf__write_file(const char *path, const void *data, size_t size);

/* Every pixel finite? (PF_GRAYF32 inputs and float images from the user.) */
bool pf__image_finite(const pf_image *image);

/* On x86-64 Linux with GCC a hot loop marked PF__CLONES is also built for AVX2 and the
 * variant chosen at load time (clang and Emscripten build the one portable variant). */
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__) && defined(__linux__)
#define PF__CLONES __attribute__((target_clones("avx2", "default")))
#else
#define PF__CLONES
#endif

#endif
