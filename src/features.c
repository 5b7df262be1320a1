/*
 * Patch features: the gradient in a large patch projected onto a bank of blurred masks.
 *
 * Every mask is the blur of a few sample points (see partfit.h). Blurring is linear and the
 * kernel symmetric, so <blur(points), gradient> = <points, blur(gradient)>: the fast path blurs
 * the gradient channels of the whole image once and then each descriptor is sums of a few
 * hundred blurred values at fixed offsets, instead of 277 x 2601 multiply-adds. The reference
 * path takes the long way on purpose: it is the definition the fast path is tested against.
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "internal.h"

#define MAX_PATCH 255
#define MAX_DIRECTIONS 1024
#define LANES 16 /* pixels a fast-path chunk computes at once (the same on every target) */

struct pf_features {
    pf_feature_params params;
    int half, rho, max_radius; /* h, rho, R of partfit.h */
    size_t dim, n_rays, n_channels;
    float *kernel;       /* 2 rho + 1 taps */
    int *sample_dx;      /* [k * R + (r - 1)] */
    int *sample_dy;
    int *band_first;     /* radii of band b are band_first[b] .. band_first[b + 1] - 1 */
    int *ring_of_radius; /* [r - 1] */
    float *ray_scale;    /* [b]: 1 / samples in a ray band */
    float *ring_scale;   /* [i]: 1 / samples in a ring */
    float *steer;        /* [k * 3]: nx^2, 2 nx ny, ny^2 of direction k's normal */
    float *masks;        /* dim * patch^2, the explicit masks */
};

struct pf_feature_map {
    const pf_features *features; /* the bank must outlive the map */
    size_t width, height;        /* the image's */
    size_t padded_width, padded_height, margin;
    float *channels[3];          /* blurred channels, padded by margin zeros */
    float *magnitude;            /* blurred |g|: channels[0], or its own buffer (oriented) */
    ptrdiff_t *offsets;          /* [k * R + (r - 1)]: sample offsets in the padded buffer */
    /* With pf__feature_map_split(map, step): the same planes again with their columns split by
     * phase (column mod step, each phase a plane of split_width columns, one after another),
     * so that the pixels x, x + step, ... of a row lie side by side and a chunk computes
     * LANES of them at once. */
    size_t split_step, split_width;
    float *split_channels[3], *split_magnitude;
    ptrdiff_t *split_offsets;
};

/* The planes a chunk reads: the padded ones or their split copies. */
typedef struct planes {
    const float *channels[3], *magnitude;
    const ptrdiff_t *offsets;
} planes;

static planes padded_planes(const pf_feature_map *map)
{
    return (planes){{map->channels[0], map->channels[1], map->channels[2]}, map->magnitude,
                    map->offsets};
}

void pf_feature_params_default(pf_feature_params *params)
{
    if (!params)
        return;
    params->patch_size = 51;
    params->n_directions = 45;
    params->n_bands = 6;
    params->n_rings = 7;
    params->blur_sigma = 2.0;
    params->kind = PF_FEAT_ORIENTED;
}

static int blur_radius(double sigma)
{
    return (int)ceil(3.0 * sigma - 1e-9);
}

static enum pf_status check_params(const pf_feature_params *p)
{
    if (p->patch_size < 9 || p->patch_size > MAX_PATCH || p->patch_size % 2 == 0)
        return PF_ERR_ARG;
    if (!isfinite(p->blur_sigma) || p->blur_sigma <= 0 || p->blur_sigma > MAX_PATCH)
        return PF_ERR_ARG;
    int max_radius = (p->patch_size - 1) / 2 - blur_radius(p->blur_sigma);
    if (max_radius < 1)
        return PF_ERR_ARG;
    if (p->n_directions < 1 || p->n_directions > MAX_DIRECTIONS)
        return PF_ERR_ARG;
    if (p->n_bands < 1 || p->n_bands > max_radius || p->n_rings < 0 || p->n_rings > max_radius)
        return PF_ERR_ARG;
    if (p->kind != PF_FEAT_MAGNITUDE && p->kind != PF_FEAT_ORIENTED)
        return PF_ERR_ARG;
    return PF_OK;
}

/* Round to nearest with a tiny bias, so that a cos() one ulp off on another libm (Emscripten's)
 * cannot move a sample that sits on a .5 boundary. */
static int round_sample(double v)
{
    return (int)floor(v + 0.5 + 1e-9);
}

/* The explicit masks: each sample point stamps the 2D kernel, scaled by its mask's 1/|S|. */
static void build_masks(pf_features *f)
{
    const int P = f->params.patch_size, h = f->half, rho = f->rho, R = f->max_radius;
    const size_t area = (size_t)P * P;
    for (int k = 0; k < f->params.n_directions; k++)
        for (int r = 1; r <= R; r++) {
            int dx = f->sample_dx[k * R + r - 1], dy = f->sample_dy[k * R + r - 1];
            size_t targets[2];
            float scales[2];
            int n = 0;
            int b = 0;
            while (r >= f->band_first[b + 1])
                b++;
            targets[n] = (size_t)k * f->params.n_bands + b;
            scales[n++] = f->ray_scale[b];
            if (f->params.n_rings > 0) {
                int i = f->ring_of_radius[r - 1];
                targets[n] = f->n_rays + (size_t)i;
                scales[n++] = f->ring_scale[i];
            }
            for (int t = 0; t < n; t++) {
                float *m = f->masks + targets[t] * area;
                for (int v = -rho; v <= rho; v++)
                    for (int u = -rho; u <= rho; u++)
                        m[(size_t)(h + dy + v) * P + (h + dx + u)] +=
                            scales[t] * f->kernel[v + rho] * f->kernel[u + rho];
            }
        }
}

enum pf_status pf_features_new(const pf_feature_params *params, pf_features **out)
{
    if (!out)
        return PF_ERR_NULL;
    *out = NULL;
    if (!params)
        return PF_ERR_NULL;
    enum pf_status status = check_params(params);
    if (status != PF_OK)
        return status;

    pf_features *f = calloc(1, sizeof *f);
    if (!f)
        return PF_ERR_NOMEM;
    f->params = *params;
    f->half = (params->patch_size - 1) / 2;
    f->rho = blur_radius(params->blur_sigma);
    f->max_radius = f->half - f->rho;
    const int D = params->n_directions, R = f->max_radius, B = params->n_bands;
    f->n_rays = (size_t)D * B;
    f->dim = f->n_rays + (size_t)params->n_rings;
    f->n_channels = params->kind == PF_FEAT_ORIENTED ? 3 : 1;
    const size_t area = (size_t)params->patch_size * params->patch_size;

    f->kernel = pf__malloc(2 * (size_t)f->rho + 1, sizeof(float));
    f->sample_dx = pf__malloc((size_t)D * R, sizeof(int));
    f->sample_dy = pf__malloc((size_t)D * R, sizeof(int));
    f->band_first = pf__malloc((size_t)B + 1, sizeof(int));
    f->ring_of_radius = pf__malloc((size_t)R, sizeof(int));
    f->ray_scale = pf__malloc((size_t)B, sizeof(float));
    f->ring_scale = pf__calloc((size_t)params->n_rings + 1, sizeof(float));
    f->steer = pf__malloc((size_t)D * 3, sizeof(float));
    f->masks = pf__calloc(f->dim * area, sizeof(float));
    if (!f->kernel || !f->sample_dx || !f->sample_dy || !f->band_first || !f->ring_of_radius ||
        !f->ray_scale || !f->ring_scale || !f->steer || !f->masks) {
        pf_features_free(f);
        return PF_ERR_NOMEM;
    }

    double sum = 0;
    for (int t = -f->rho; t <= f->rho; t++)
        sum += exp(-(double)t * t / (2.0 * params->blur_sigma * params->blur_sigma));
    for (int t = -f->rho; t <= f->rho; t++)
        f->kernel[t + f->rho] =
            (float)(exp(-(double)t * t / (2.0 * params->blur_sigma * params->blur_sigma)) / sum);

    const double two_pi = 6.283185307179586476925286766559;
    for (int k = 0; k < D; k++) {
        double angle = two_pi * k / D, c = cos(angle), s = sin(angle);
        for (int r = 1; r <= R; r++) {
            f->sample_dx[k * R + r - 1] = round_sample(r * c);
            f->sample_dy[k * R + r - 1] = round_sample(r * s);
        }
        double nx = -s, ny = c;
        f->steer[3 * k + 0] = (float)(nx * nx);
        f->steer[3 * k + 1] = (float)(2.0 * nx * ny);
        f->steer[3 * k + 2] = (float)(ny * ny);
    }
    /* Band b holds the radii r with floor((r - 1) B / R) == b; likewise rings. */
    for (int b = 0; b <= B; b++)
        f->band_first[b] = R + 1;
    for (int r = R; r >= 1; r--)
        f->band_first[(r - 1) * B / R] = r;
    for (int b = 0; b < B; b++)
        f->ray_scale[b] = 1.0f / (float)(f->band_first[b + 1] - f->band_first[b]);
    if (params->n_rings > 0) {
        int *count = calloc((size_t)params->n_rings, sizeof(int));
        if (!count) {
            pf_features_free(f);
            return PF_ERR_NOMEM;
        }
        for (int r = 1; r <= R; r++) {
            f->ring_of_radius[r - 1] = (r - 1) * params->n_rings / R;
            count[f->ring_of_radius[r - 1]]++;
        }
        for (int i = 0; i < params->n_rings; i++)
            f->ring_scale[i] = 1.0f / (float)(count[i] * D);
        free(count);
    }
    build_masks(f);
    *out = f;
    return PF_OK;
}

void pf_features_free(pf_features *f)
{
    if (!f)
        return;
    free(f->kernel);
    free(f->sample_dx);
    free(f->sample_dy);
    free(f->band_first);
    free(f->ring_of_radius);
    free(f->ray_scale);
    free(f->ring_scale);
    free(f->steer);
    free(f->masks);
    free(f);
}

size_t pf_features_dim(const pf_features *f)
{
    return f ? f->dim : 0;
}

const pf_feature_params *pf_features_params(const pf_features *f)
{
    return f ? &f->params : NULL;
}

enum pf_status pf_features_mask(const pf_features *f, size_t j, float *out, size_t out_len)
{
    if (!f || !out)
        return PF_ERR_NULL;
    size_t area = (size_t)f->params.patch_size * f->params.patch_size;
    if (j >= f->dim)
        return PF_ERR_ARG;
    if (out_len < area)
        return PF_ERR_SIZE;
    memcpy(out, f->masks + j * area, area * sizeof(float));
    return PF_OK;
}

static enum pf_status check_image_for(const pf_features *f, const pf_image *im)
{
    if (!f || !im || !im->data)
        return PF_ERR_NULL;
    if (im->width == 0 || im->height == 0 || im->stride < im->width)
        return PF_ERR_SIZE;
    if (im->width < (size_t)f->params.patch_size || im->height < (size_t)f->params.patch_size)
        return PF_ERR_SIZE;
    return PF_OK;
}

/* Scales v to unit length in place; the zero vector stays zero. */
static void normalise_double(double *v, size_t n)
{
    double ss = 0;
    for (size_t j = 0; j < n; j++)
        ss += v[j] * v[j];
    if (ss > 0) {
        double inv = 1.0 / sqrt(ss);
        for (size_t j = 0; j < n; j++)
            v[j] *= inv;
    }
}

enum pf_status pf_features_reference(const pf_features *f, const pf_image *intensity, size_t x,
                                     size_t y, float *out, size_t out_len)
{
    enum pf_status status = check_image_for(f, intensity);
    if (status != PF_OK)
        return status;
    if (!out)
        return PF_ERR_NULL;
    if (x >= intensity->width || y >= intensity->height)
        return PF_ERR_ARG;
    if (out_len < f->dim)
        return PF_ERR_SIZE;
    const int P = f->params.patch_size, h = f->half;
    const size_t area = (size_t)P * P;
    /* The patch's channels: |g|, and for the oriented kind gx^2/|g|, gx gy/|g|, gy^2/|g|. */
    double *mag = calloc(area * 4 + f->dim, sizeof(double));
    if (!mag)
        return PF_ERR_NOMEM;
    double *cxx = mag + area, *cxy = cxx + area, *cyy = cxy + area, *v = cyy + area;
    for (int dy = -h; dy <= h; dy++)
        for (int dx = -h; dx <= h; dx++) {
            long long qx = (long long)x + dx, qy = (long long)y + dy;
            if (qx < 0 || qy < 0 || qx >= (long long)intensity->width ||
                qy >= (long long)intensity->height)
                continue; /* the border rule: zero gradient outside the image */
            float gxf, gyf;
            pf_gradient_at(intensity, (size_t)qx, (size_t)qy, &gxf, &gyf);
            double gx = gxf, gy = gyf, m = sqrt(gx * gx + gy * gy);
            size_t o = (size_t)(dy + h) * P + (size_t)(dx + h);
            mag[o] = m;
            if (m > 0) {
                cxx[o] = gx * gx / m;
                cxy[o] = gx * gy / m;
                cyy[o] = gy * gy / m;
            }
        }
    for (size_t j = 0; j < f->dim; j++) {
        const float *m = f->masks + j * area;
        double acc = 0;
        if (f->params.kind == PF_FEAT_ORIENTED && j < f->n_rays) {
            const float *w = f->steer + 3 * (j / (size_t)f->params.n_bands);
            for (size_t o = 0; o < area; o++)
                acc += m[o] * ((double)w[0] * cxx[o] + (double)w[1] * cxy[o] + (double)w[2] * cyy[o]);
        } else {
            for (size_t o = 0; o < area; o++)
                acc += m[o] * mag[o];
        }
        v[j] = acc;
    }
    normalise_double(v, f->dim);
    for (size_t j = 0; j < f->dim; j++)
        out[j] = (float)v[j];
    free(mag);
    return PF_OK;
}

/* ---- the fast path ---------------------------------------------------------------------- */

static void free_split(pf_feature_map *map)
{
    if (map->split_magnitude != map->split_channels[0])
        free(map->split_magnitude);
    for (int c = 0; c < 3; c++)
        free(map->split_channels[c]);
    free(map->split_offsets);
    map->split_step = 0;
    map->split_magnitude = map->split_channels[0] = map->split_channels[1] =
        map->split_channels[2] = NULL;
    map->split_offsets = NULL;
}

void pf_feature_map_free(pf_feature_map *map)
{
    if (!map)
        return;
    if (map->magnitude != map->channels[0])
        free(map->magnitude);
    for (int c = 0; c < 3; c++)
        free(map->channels[c]);
    free(map->offsets);
    free_split(map);
    free(map);
}

/* Separable blur of one padded channel, using tmp (same size) as scratch. Only values that a
 * sample can reach (within R of the image, i.e. at least rho from the buffer's edge) are made;
 * their kernel windows then lie inside the buffer. */
static void blur_channel(const pf_features *f, float *channel, float *tmp, size_t pw, size_t ph)
{
    const int rho = f->rho;
    const float *k = f->kernel;
    const size_t lo = (size_t)rho;
    memset(tmp, 0, pw * ph * sizeof(float));
    for (size_t y = 0; y < ph; y++) {
        const float *src = channel + y * pw;
        float *dst = tmp + y * pw;
        for (size_t x = lo; x + lo < pw; x++) {
            float acc = 0;
            for (int t = -rho; t <= rho; t++)
                acc += k[t + rho] * src[(ptrdiff_t)x + t];
            dst[x] = acc;
        }
    }
    memset(channel, 0, pw * ph * sizeof(float));
    for (size_t y = lo; y + lo < ph; y++) {
        float *dst = channel + y * pw;
        for (int t = -rho; t <= rho; t++) {
            const float *src = tmp + (size_t)((ptrdiff_t)y + t) * pw;
            const float w = k[t + rho];
            for (size_t x = 0; x < pw; x++)
                dst[x] += w * src[x];
        }
    }
}

enum pf_status pf_feature_map_new(const pf_features *f, const pf_image *intensity,
                                  pf_feature_map **out)
{
    if (!out)
        return PF_ERR_NULL;
    *out = NULL;
    enum pf_status status = check_image_for(f, intensity);
    if (status != PF_OK)
        return status;
    pf_feature_map *map = calloc(1, sizeof *map);
    if (!map)
        return PF_ERR_NOMEM;
    map->features = f;
    map->width = intensity->width;
    map->height = intensity->height;
    /* The margin holds every sample's blur window: R + rho = h; plus LANES so a chunk of pixels
     * that runs past the right edge still reads inside the buffer. */
    map->margin = (size_t)f->half;
    map->padded_width = map->width + 2 * map->margin + LANES;
    map->padded_height = map->height + 2 * map->margin;
    const size_t pw = map->padded_width, ph = map->padded_height, M = map->margin;
    const size_t n = pw * ph; /* sides are bounded by PF_IMAGE_MAX_SIDE: no overflow */

    pf_image *gx = NULL, *gy = NULL;
    float *tmp = pf__malloc(n, sizeof(float));
    map->offsets = pf__malloc((size_t)f->params.n_directions * f->max_radius, sizeof(ptrdiff_t));
    status = tmp && map->offsets ? PF_OK : PF_ERR_NOMEM;
    for (size_t c = 0; c < f->n_channels && status == PF_OK; c++)
        if (!(map->channels[c] = pf__calloc(n, sizeof(float))))
            status = PF_ERR_NOMEM;
    if (status == PF_OK)
        status = pf_gradient(intensity, &gx, &gy);
    if (status != PF_OK) {
        free(tmp);
        pf_feature_map_free(map);
        return status;
    }
    for (size_t y = 0; y < map->height; y++) {
        const float *rx = gx->data + y * gx->stride, *ry = gy->data + y * gy->stride;
        size_t row = (y + M) * pw + M;
        for (size_t x = 0; x < map->width; x++) {
            float m = sqrtf(rx[x] * rx[x] + ry[x] * ry[x]);
            if (f->n_channels == 1) {
                map->channels[0][row + x] = m;
            } else if (m > 0) {
                map->channels[0][row + x] = rx[x] * rx[x] / m;
                map->channels[1][row + x] = rx[x] * ry[x] / m;
                map->channels[2][row + x] = ry[x] * ry[x] / m;
            }
        }
    }
    pf_image_free(gx);
    pf_image_free(gy);
    for (size_t c = 0; c < f->n_channels; c++)
        blur_channel(f, map->channels[c], tmp, pw, ph);
    free(tmp);
    if (f->n_channels == 1) {
        map->magnitude = map->channels[0];
    } else if (f->params.n_rings > 0) {
        /* |g| = gx^2/|g| + gy^2/|g|, and the blur is linear: the rings' channel for free. */
        if (!(map->magnitude = pf__malloc(n, sizeof(float)))) {
            pf_feature_map_free(map);
            return PF_ERR_NOMEM;
        }
        for (size_t i = 0; i < n; i++)
            map->magnitude[i] = map->channels[0][i] + map->channels[2][i];
    }
    const int R = f->max_radius;
    for (int k = 0; k < f->params.n_directions; k++)
        for (int r = 1; r <= R; r++)
            map->offsets[k * R + r - 1] =
                (ptrdiff_t)f->sample_dy[k * R + r - 1] * (ptrdiff_t)pw + f->sample_dx[k * R + r - 1];
    *out = map;
    return PF_OK;
}

enum pf_status pf__feature_map_split(pf_feature_map *map, size_t step)
{
    if (step == map->split_step)
        return PF_OK;
    if (step < 2 || step > LANES)
        return PF_OK; /* the padded planes serve: a step of 1 reads them side by side */
    const pf_features *f = map->features;
    const size_t pw = map->padded_width, ph = map->padded_height, M = map->margin;
    /* Each phase's columns, and LANES more so a chunk past the right edge reads inside. */
    const size_t sw = (pw + step - 1) / step + LANES, phase = sw * ph, n = step * phase;
    /* The rings' own magnitude plane, if they have one (oriented maps with rings). */
    const bool own_magnitude = map->magnitude && map->magnitude != map->channels[0];
    const size_t n_planes = f->n_channels + own_magnitude;
    const float *from[4] = {map->channels[0], map->channels[1], map->channels[2], map->magnitude};
    float *to[4] = {NULL, NULL, NULL, NULL};
    ptrdiff_t *offsets = pf__malloc((size_t)f->params.n_directions * f->max_radius,
                                    sizeof *offsets);
    bool ok = offsets != NULL;
    for (size_t c = 0; c < n_planes && ok; c++)
        ok = (to[c] = pf__calloc(n, sizeof(float))) != NULL;
    if (!ok) {
        free(offsets);
        for (size_t c = 0; c < 4; c++)
            free(to[c]);
        return PF_ERR_NOMEM;
    }
    for (size_t c = 0; c < n_planes; c++)
        for (size_t y = 0; y < ph; y++)
            for (size_t p = 0; p < step; p++) {
                const float *src = from[c] + y * pw + p;
                float *dst = to[c] + p * phase + y * sw;
                for (size_t i = 0; p + i * step < pw; i++)
                    dst[i] = src[i * step];
            }
    /* A sample (dy, dx) of the pixel in padded column M + x, x a multiple of step, lies in
     * phase (M + dx) mod step at column (M + dx) / step + x / step (M + dx >= 0). */
    const int R = f->max_radius;
    for (int k = 0; k < f->params.n_directions; k++)
        for (int r = 1; r <= R; r++) {
            size_t a = (size_t)((ptrdiff_t)M + f->sample_dx[k * R + r - 1]);
            offsets[k * R + r - 1] = (ptrdiff_t)((a % step) * phase + a / step) +
                                     (ptrdiff_t)f->sample_dy[k * R + r - 1] * (ptrdiff_t)sw;
        }
    free_split(map);
    map->split_step = step;
    map->split_width = sw;
    map->split_offsets = offsets;
    for (size_t c = 0; c < f->n_channels; c++)
        map->split_channels[c] = to[c];
    map->split_magnitude = own_magnitude ? to[n_planes - 1] : map->magnitude ? to[0] : NULL;
    return PF_OK;
}

/* Vectors of 8 floats; a chunk of LANES pixels is NV of them side by side, which every
 * target handles well (AVX2 and AVX-512 as ymm registers, SSE and WebAssembly SIMD128 as
 * pairs). Each lane's arithmetic is the same whatever the vector width. */
typedef float v8 __attribute__((vector_size(8 * sizeof(float))));
typedef float v8_unaligned __attribute__((vector_size(8 * sizeof(float)), aligned(4), may_alias));
#define NV (LANES / 8)
#define LOAD8(p) (*(const v8_unaligned *)(p))
#define STORE8(p, v) memcpy((p), &(v), sizeof(v8))

/* The descriptors of LANES neighbouring pixels, the first at padded index base, into
 * out[j * LANES + lane] before normalisation. n_channels is a constant at each call site so
 * the compiler specialises the loops. Every sum runs in registers: rays direction by
 * direction, then rings radius by radius over the magnitude channel. */
static inline __attribute__((always_inline)) void chunk_kernel(const pf_features *f,
                                                               const planes *pl, size_t base,
                                                               float *out, size_t n_channels)
{
    const int R = f->max_radius, B = f->params.n_bands, D = f->params.n_directions;
    const float *c0 = pl->channels[0] + base;
    const float *c1 = n_channels == 3 ? pl->channels[1] + base : NULL;
    const float *c2 = n_channels == 3 ? pl->channels[2] + base : NULL;
    for (int k = 0; k < D; k++) {
        const ptrdiff_t *off = pl->offsets + (size_t)k * R;
        const float *steer = f->steer + 3 * k;
        for (int b = 0; b < B; b++) {
            v8 s0[NV] = {{0}}, s1[NV] = {{0}}, s2[NV] = {{0}};
            for (int r = f->band_first[b]; r < f->band_first[b + 1]; r++) {
                const ptrdiff_t o = off[r - 1];
                for (int h = 0; h < NV; h++) {
                    s0[h] += LOAD8(c0 + o + 8 * h);
                    if (n_channels == 3) {
                        s1[h] += LOAD8(c1 + o + 8 * h);
                        s2[h] += LOAD8(c2 + o + 8 * h);
                    }
                }
            }
            float *dst = out + ((size_t)k * B + b) * LANES;
            for (int h = 0; h < NV; h++) {
                v8 value = s0[h];
                if (n_channels == 3)
                    value = steer[0] * s0[h] + steer[1] * s1[h] + steer[2] * s2[h];
                value *= f->ray_scale[b];
                STORE8(dst + 8 * h, value);
            }
        }
    }
    const float *mag = pl->magnitude + base;
    for (int i = 0, r = 1; i < f->params.n_rings; i++) {
        v8 even[NV] = {{0}}, odd[NV] = {{0}}; /* two chains hide the add latency */
        for (; r <= R && f->ring_of_radius[r - 1] == i; r++) {
            const ptrdiff_t *off = pl->offsets + (size_t)(r - 1);
            int k = 0;
            for (; k + 1 < D; k += 2)
                for (int h = 0; h < NV; h++) {
                    even[h] += LOAD8(mag + off[(size_t)k * R] + 8 * h);
                    odd[h] += LOAD8(mag + off[(size_t)(k + 1) * R] + 8 * h);
                }
            if (k < D)
                for (int h = 0; h < NV; h++)
                    even[h] += LOAD8(mag + off[(size_t)k * R] + 8 * h);
        }
        float *dst = out + (f->n_rays + (size_t)i) * LANES;
        for (int h = 0; h < NV; h++) {
            v8 value = (even[h] + odd[h]) * f->ring_scale[i];
            STORE8(dst + 8 * h, value);
        }
    }
}

/* Scales every lane of a chunk to unit length (a zero lane stays zero), in place. */
static inline __attribute__((always_inline)) void normalise_chunk(float *chunk, size_t dim)
{
    v8 ss[NV] = {{0}};
    for (size_t j = 0; j < dim; j++)
        for (int h = 0; h < NV; h++) {
            v8 v = LOAD8(chunk + j * LANES + 8 * h);
            ss[h] += v * v;
        }
    float inv[LANES];
    for (int lane = 0; lane < LANES; lane++) {
        float s = ss[lane / 8][lane % 8];
        inv[lane] = s > 0 ? 1.0f / sqrtf(s) : 0.0f;
    }
    for (size_t j = 0; j < dim; j++)
        for (int h = 0; h < NV; h++) {
            v8 v = LOAD8(chunk + j * LANES + 8 * h) * LOAD8(inv + 8 * h);
            STORE8(chunk + j * LANES + 8 * h, v);
        }
}

/* Lane `lane` of a normalised chunk into desc[0..dim). */
static inline __attribute__((always_inline)) void emit_lane(const float *chunk, size_t dim,
                                                            size_t lane, float *desc)
{
    for (size_t j = 0; j < dim; j++)
        desc[j] = chunk[j * LANES + lane];
}

#ifdef __clang__
#define SHUFFLE(a, b, ...) __builtin_shufflevector(a, b, __VA_ARGS__)
#else
typedef int v8i __attribute__((vector_size(8 * sizeof(int))));
#define SHUFFLE(a, b, ...) __builtin_shuffle(a, b, (v8i){__VA_ARGS__})
#endif

/* All LANES lanes of a normalised chunk: desc[lane * dim + j]. Blocks of 8 components by 8
 * lanes are transposed in registers (the usual unpack / shuffle / permute network). */
static inline __attribute__((always_inline)) void emit_all(const float *chunk, size_t dim,
                                                           float *desc)
{
    size_t j = 0;
    for (; j + 8 <= dim; j += 8)
        for (int half = 0; half < LANES; half += 8) {
            const float *c = chunk + j * LANES + half;
#define ROW(i) LOAD8(c + (i) * LANES)
            v8 r0 = ROW(0), r1 = ROW(1), r2 = ROW(2), r3 = ROW(3);
            v8 r4 = ROW(4), r5 = ROW(5), r6 = ROW(6), r7 = ROW(7);
#undef ROW
#define LO(a, b) SHUFFLE(a, b, 0, 8, 1, 9, 4, 12, 5, 13)
#define HI(a, b) SHUFFLE(a, b, 2, 10, 3, 11, 6, 14, 7, 15)
#define LO2(a, b) SHUFFLE(a, b, 0, 1, 8, 9, 4, 5, 12, 13)
#define HI2(a, b) SHUFFLE(a, b, 2, 3, 10, 11, 6, 7, 14, 15)
#define LO4(a, b) SHUFFLE(a, b, 0, 1, 2, 3, 8, 9, 10, 11)
#define HI4(a, b) SHUFFLE(a, b, 4, 5, 6, 7, 12, 13, 14, 15)
            v8 t0 = LO(r0, r1), t1 = HI(r0, r1), t2 = LO(r2, r3), t3 = HI(r2, r3);
            v8 t4 = LO(r4, r5), t5 = HI(r4, r5), t6 = LO(r6, r7), t7 = HI(r6, r7);
            v8 u0 = LO2(t0, t2), u1 = HI2(t0, t2), u2 = LO2(t1, t3), u3 = HI2(t1, t3);
            v8 u4 = LO2(t4, t6), u5 = HI2(t4, t6), u6 = LO2(t5, t7), u7 = HI2(t5, t7);
            v8 o[8] = {LO4(u0, u4), LO4(u1, u5), LO4(u2, u6), LO4(u3, u7),
                       HI4(u0, u4), HI4(u1, u5), HI4(u2, u6), HI4(u3, u7)};
#undef LO
#undef HI
#undef LO2
#undef HI2
#undef LO4
#undef HI4
            for (int lane = 0; lane < 8; lane++)
                memcpy(desc + (size_t)(half + lane) * dim + j, &o[lane], sizeof(v8));
        }
    for (; j < dim; j++)
        for (int lane = 0; lane < LANES; lane++)
            desc[lane * dim + j] = chunk[j * LANES + lane];
}

/* One output row: the descriptors of (x, y) for x = 0, step, ... into row_out. Pixels are
 * computed a chunk at a time; with a step below LANES whole aligned chunks are computed and
 * the lanes on the grid kept, otherwise a chunk starts at each pixel and lane 0 is kept.
 * Either way a pixel's value does not depend on which chunk computed it. */
static inline __attribute__((always_inline)) void row_loop(const pf_feature_map *map, size_t y,
                                                           size_t step, float *row_out,
                                                           float *chunk, size_t n_channels)
{
    const pf_features *f = map->features;
    const size_t dim = f->dim;
    if (step > 1 && step == map->split_step) {
        /* Split planes: the row's grid pixels side by side, LANES of them a chunk. */
        const planes pl = {{map->split_channels[0], map->split_channels[1],
                            map->split_channels[2]}, map->split_magnitude, map->split_offsets};
        const size_t row_base = (y + map->margin) * map->split_width;
        const size_t nx = (map->width + step - 1) / step;
        for (size_t i0 = 0; i0 < nx; i0 += LANES) {
            chunk_kernel(f, &pl, row_base + i0, chunk, n_channels);
            normalise_chunk(chunk, dim);
            if (i0 + LANES <= nx)
                emit_all(chunk, dim, row_out + i0 * dim);
            else
                for (size_t i = i0; i < nx; i++)
                    emit_lane(chunk, dim, i - i0, row_out + i * dim);
        }
        return;
    }
    const planes pl = padded_planes(map);
    const size_t row_base = (y + map->margin) * map->padded_width + map->margin;
    if (step < LANES) {
        for (size_t x0 = 0; x0 < map->width; x0 += LANES) {
            size_t first = (x0 + step - 1) / step * step;
            if (first >= x0 + LANES || first >= map->width)
                continue;
            chunk_kernel(f, &pl, row_base + x0, chunk, n_channels);
            normalise_chunk(chunk, dim);
            if (step == 1 && x0 + LANES <= map->width) {
                emit_all(chunk, dim, row_out + x0 * dim);
                continue;
            }
            for (size_t x = first; x < x0 + LANES && x < map->width; x += step)
                emit_lane(chunk, dim, x - x0, row_out + (x / step) * dim);
        }
    } else {
        for (size_t x = 0; x < map->width; x += step) {
            chunk_kernel(f, &pl, row_base + x, chunk, n_channels);
            normalise_chunk(chunk, dim);
            emit_lane(chunk, dim, 0, row_out + (x / step) * dim);
        }
    }
}

/* On x86-64 with GCC the row loops are also built for AVX2 and chosen at load time. */
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__) && defined(__linux__)
#define PF_CLONES __attribute__((target_clones("avx2", "default")))
#else
#define PF_CLONES
#endif

PF_CLONES static void row_oriented(const pf_feature_map *map, size_t y, size_t step,
                                   float *row_out, float *chunk)
{
    row_loop(map, y, step, row_out, chunk, 3);
}

PF_CLONES static void row_magnitude(const pf_feature_map *map, size_t y, size_t step,
                                    float *row_out, float *chunk)
{
    row_loop(map, y, step, row_out, chunk, 1);
}

enum pf_status pf_feature_map_rows(const pf_feature_map *map, size_t y0, size_t y1, size_t step,
                                   float *out, size_t out_len)
{
    if (!map || !out)
        return PF_ERR_NULL;
    if (step == 0 || y0 >= y1 || y1 > map->height)
        return PF_ERR_ARG;
    const pf_features *f = map->features;
    const size_t dim = f->dim, nx = (map->width + step - 1) / step;
    const size_t ny = (y1 - y0 + step - 1) / step;
    size_t need;
    if (!pf__mul3_size(nx, ny, dim, &need) || out_len < need)
        return PF_ERR_SIZE;
    float *chunk = pf__malloc(dim * LANES, sizeof(float));
    if (!chunk)
        return PF_ERR_NOMEM;
    for (size_t iy = 0; iy < ny; iy++)
        (f->n_channels == 3 ? row_oriented : row_magnitude)(map, y0 + iy * step, step,
                                                             out + iy * nx * dim, chunk);
    free(chunk);
    return PF_OK;
}

enum pf_status pf_feature_map_at(const pf_feature_map *map, size_t x, size_t y, float *out,
                                 size_t out_len)
{
    if (!map || !out)
        return PF_ERR_NULL;
    if (x >= map->width || y >= map->height)
        return PF_ERR_ARG;
    const pf_features *f = map->features;
    if (out_len < f->dim)
        return PF_ERR_SIZE;
    float *chunk = pf__malloc(f->dim * LANES, sizeof(float));
    if (!chunk)
        return PF_ERR_NOMEM;
    size_t base = (y + map->margin) * map->padded_width + map->margin + x;
    const planes pl = padded_planes(map);
    if (f->n_channels == 3)
        chunk_kernel(f, &pl, base, chunk, 3);
    else
        chunk_kernel(f, &pl, base, chunk, 1);
    normalise_chunk(chunk, f->dim);
    emit_lane(chunk, f->dim, 0, out);
    free(chunk);
    return PF_OK;
}

enum pf_status pf__feature_map_at_points(const pf_feature_map *map, const pf_candidate *c,
                                         size_t n, double factor, float *out, size_t stride)
{
    const double xmax = (double)map->width - 1, ymax = (double)map->height - 1;
    for (size_t i = 0; i < n; i++) {
        double x = (c[i].x + 0.5) * factor - 0.5, y = (c[i].y + 0.5) * factor - 0.5;
        if (!isfinite(x) || !isfinite(y))
            return PF_ERR_ARG;
        size_t ix = (size_t)lround(x < 0 ? 0 : x > xmax ? xmax : x);
        size_t iy = (size_t)lround(y < 0 ? 0 : y > ymax ? ymax : y);
        enum pf_status st = pf_feature_map_at(map, ix, iy, out + i * stride, map->features->dim);
        if (st != PF_OK)
            return st;
    }
    return PF_OK;
}

enum pf_status pf_feature_map_at_points(const pf_feature_map *map, const pf_candidate *c,
                                        size_t n, float *out, size_t out_len)
{
    if (!map || (n && (!c || !out)))
        return PF_ERR_NULL;
    size_t dim = map->features->dim, need;
    if (!pf__mul_size(n, dim, &need) || out_len < need)
        return PF_ERR_SIZE;
    return pf__feature_map_at_points(map, c, n, 1, out, dim);
}
