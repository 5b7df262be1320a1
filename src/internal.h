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

/* The index (from 1, pf_detect_options' level) of the pyramid level pf_detect makes for
 * objects of level_size pixels (pf_object's) in a width x height image under these options'
 * sizes; 0 when it makes none, or the options are out of range. */
size_t pf__pyramid_level_of(const pf_detector *d, const pf_detect_options *o, size_t width,
                            size_t height, double level_size);

/* The whole of a file into a malloc'd buffer (*data, *size); PF_ERR_IO if it cannot be read,
 * PF_ERR_SIZE beyond max_bytes, PF_ERR_NOMEM. The buffer has one spare byte, set to NUL. */
enum pf_status pf__read_file(const char *path, size_t max_bytes, char **data, size_t *size);
/* Writes size bytes to path; PF_ERR_IO on any failure, and then no file is left. */
enum pf_status pf__write_file(const char *path, const void *data, size_t size);

/* Pixels [x0, x0 + w) x [y0, y0 + h) of src resized to width x height: the same values as
 * pf_image_resize() gives there, for the cost of the part. */
enum pf_status pf__image_resize_part(const pf_image *src, size_t width, size_t height, size_t x0,
                                     size_t y0, size_t w, size_t h, pf_image **out);

/* pf_heatmap_candidates() taking peaks only in cells [x0, x1) x [y0, y1) (cells[4]; their
 * neighbours outside still count for what a peak is and where it lies). */
enum pf_status pf__heatmap_candidates_in(const pf_image *heat, const pf_candidate_params *params,
                                         const size_t cells[4], pf_candidate *out,
                                         size_t capacity, size_t *count);

/* Every pixel finite? (PF_GRAYF32 inputs and float images from the user.) */
bool pf__image_finite(const pf_image *image);

/* pf_heatmap(), and when map_out is not NULL the feature map it was made from (the caller's
 * to free; NULL on failure): the detector describes its candidates with it. */
enum pf_status pf__heatmap(const pf_features *features, const pf_svm_model *model,
                           const pf_image *intensity, const pf_heatmap_params *params,
                           pf_image **out, pf_heatmap_stats *stats, pf_feature_map **map_out);

/* Makes pf_feature_map_rows() at this step (2 to 16) compute its pixels side by side, from a
 * copy of the map's planes split by column phase: the same descriptors, about half the work
 * at step 2. Other steps, and maps not split, read the padded planes. PF_ERR_NOMEM leaves the
 * map as it was. */
enum pf_status pf__feature_map_split(pf_feature_map *map, size_t step);

/* The descriptors of n points, each at the pixel nearest to (x + 0.5) factor - 0.5 (the point
 * on an image resized by factor; clamped to the map's image), into out + i * stride. Points
 * must be finite (PF_ERR_ARG). */
enum pf_status pf__feature_map_at_points(const pf_feature_map *map, const pf_candidate *c,
                                         size_t n, double factor, float *out, size_t stride);

/* On x86-64 Linux with GCC a hot loop marked PF__CLONES is also built for AVX2 and the
 * variant chosen at load time (clang and Emscripten build the one portable variant). */
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__) && defined(__linux__)
#define PF__CLONES __attribute__((target_clones("avx2", "default")))
#else
#define PF__CLONES
#endif

#endif
