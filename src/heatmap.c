/*
 * The part heatmap (every pixel's SVM margin) and its candidates (peaks).
 *
 * Descriptors are made a row at a time and scored as they come, so the heatmap of a large
 * image needs the memory of one row of descriptors, not of the image's (340 MB at 640x480).
 */
#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "svm.h"

void pf_heatmap_params_default(pf_heatmap_params *params)
{
    if (!params)
        return;
    params->part_label = 1;
    params->exact = 0;
    params->step = 1;
    params->prefilter = NULL;
    params->prefilter_threshold = 0;
}

void pf_candidate_params_default(pf_candidate_params *params)
{
    if (!params)
        return;
    params->threshold = 0;
    params->max_candidates = 50;
    params->min_distance = 3;
    params->subpixel = 1;
    params->scale = 1;
    params->border = 0;
}

/* +1 or -1: the sign that makes a two-class model's decision value positive for part_label
 * (libsvm's value is positive for the first label of the model's order); 0 if the model is
 * not a two-class classifier with that label. */
static int part_sign(const pf_svm_model *m, int part_label)
{
    if ((m->type != PF_SVM_C_SVC && m->type != PF_SVM_NU_SVC) || m->nr_class != 2 || !m->label)
        return 0;
    if (m->label[0] == part_label)
        return 1;
    if (m->label[1] == part_label)
        return -1;
    return 0;
}

/* A linear two-class model collapsed to w . x - rho, w over features 1..dim (libsvm indices). */
static enum pf_status linear_weights(const pf_svm_model *m, int part_label, size_t dim,
                                     float **w_out, float *bias)
{
    int sign = part_sign(m, part_label);
    if (m->kernel != PF_SVM_LINEAR || sign == 0)
        return PF_ERR_UNSUPPORTED;
    if ((size_t)m->max_index > dim)
        return PF_ERR_MISMATCH;
    double *w = calloc(dim + 1, sizeof(double));
    float *wf = pf__malloc(dim, sizeof(float));
    if (!w || !wf) {
        free(w);
        free(wf);
        return PF_ERR_NOMEM;
    }
    for (size_t i = 0; i < m->l; i++)
        for (size_t k = m->sv_begin[i]; k < m->sv_begin[i + 1]; k++) {
            int index = m->nodes[k].index;
            if (index >= 1 && (size_t)index <= dim)
                w[index] += m->coef[i] * m->nodes[k].value;
        }
    for (size_t j = 0; j < dim; j++)
        wf[j] = (float)(sign * w[j + 1]);
    *bias = (float)(-sign * m->rho[0]);
    free(w);
    *w_out = wf;
    return PF_OK;
}

static enum pf_status exact_margins(const pf_svm_model *m, int sign, const float *desc, size_t n,
                                    size_t dim, double *scratch, float *out)
{
    for (size_t i = 0; i < n; i++) {
        for (size_t j = 0; j < dim; j++)
            scratch[j] = desc[i * dim + j];
        double dec;
        enum pf_status s = pf_svm_predict_values_dense(m, scratch, dim, &dec, 1, NULL);
        if (s != PF_OK)
            return s;
        out[i] = (float)(sign * dec);
    }
    return PF_OK;
}

enum pf_status pf_heatmap(const pf_features *features, const pf_svm_model *model,
                          const pf_image *intensity, const pf_heatmap_params *params,
                          pf_image **out, pf_heatmap_stats *stats)
{
    return pf__heatmap(features, model, intensity, params, out, stats, NULL);
}

enum pf_status pf__heatmap(const pf_features *features, const pf_svm_model *model,
                           const pf_image *intensity, const pf_heatmap_params *params,
                           pf_image **out, pf_heatmap_stats *stats, pf_feature_map **map_out)
{
    if (map_out)
        *map_out = NULL;
    if (!out)
        return PF_ERR_NULL;
    *out = NULL;
    if (!features || !model || !intensity || !params)
        return PF_ERR_NULL;
    if (params->step == 0 || !isfinite(params->prefilter_threshold))
        return PF_ERR_ARG;
    const size_t dim = pf_features_dim(features);
    const int sign = part_sign(model, params->part_label);
    if (sign == 0 || (size_t)model->max_index > dim || model->has_index0)
        return PF_ERR_MISMATCH;
    if (!params->exact && !model->fast)
        return PF_ERR_UNSUPPORTED;

    pf_heatmap_stats st = {0};
    double t0 = pf__now_ms();
    pf_feature_map *map = NULL;
    enum pf_status status = pf_feature_map_new(features, intensity, &map);
    if (status == PF_OK)
        status = pf__feature_map_split(map, params->step);
    if (status != PF_OK) {
        pf_feature_map_free(map);
        return status;
    }
    st.features_ms += pf__now_ms() - t0;

    const size_t step = params->step, nx = (intensity->width + step - 1) / step;
    const size_t ny = (intensity->height + step - 1) / step;
    pf_image *heat = NULL;
    float *w = NULL, bias = 0;
    float *row = pf__malloc(nx, dim * sizeof(float));
    float *margins = pf__malloc(nx, sizeof(float));
    unsigned char *passed = pf__malloc(nx, 1);
    double *scratch = pf__malloc(dim, sizeof(double));
    status = row && margins && passed && scratch ? PF_OK : PF_ERR_NOMEM;
    if (status == PF_OK)
        status = pf_image_new(nx, ny, &heat);
    if (status == PF_OK && params->prefilter && params->prefilter->kernel == PF_SVM_LINEAR)
        status = linear_weights(params->prefilter, params->part_label, dim, &w, &bias);

    /* A linear prefilter is one dot product a pixel; any other is scored in fast mode. */
    const int prefilter_linear = params->prefilter && params->prefilter->kernel == PF_SVM_LINEAR;
    const int pre_sign = params->prefilter ? part_sign(params->prefilter, params->part_label) : 0;
    if (status == PF_OK && params->prefilter && !prefilter_linear &&
        (pre_sign == 0 || !params->prefilter->fast || (size_t)params->prefilter->max_index > dim))
        status = PF_ERR_UNSUPPORTED;
    float lowest = FLT_MAX;
    for (size_t iy = 0; iy < ny && status == PF_OK; iy++) {
        t0 = pf__now_ms();
        status = pf_feature_map_rows(map, iy * step, iy * step + 1, step, row, nx * dim);
        double t1 = pf__now_ms();
        st.features_ms += t1 - t0;
        if (status != PF_OK)
            break;
        /* The cascade keeps the passing descriptors at the front of the row buffer. */
        size_t n = nx;
        if (params->prefilter) {
            if (!prefilter_linear) {
                status = pf_svm_fast_decision(params->prefilter, row, nx, dim, margins, nx);
                if (status != PF_OK)
                    break;
            }
            n = 0;
            for (size_t x = 0; x < nx; x++) {
                const float *d = row + x * dim;
                float score = bias;
                if (prefilter_linear)
                    for (size_t j = 0; j < dim; j++)
                        score += w[j] * d[j];
                else
                    score = pre_sign * margins[x];
                passed[x] = score > params->prefilter_threshold;
                if (passed[x]) {
                    if (n != x)
                        memcpy(row + n * dim, d, dim * sizeof(float));
                    n++;
                }
            }
        }
        double t2 = pf__now_ms();
        st.prefilter_ms += t2 - t1;
        if (n > 0) {
            if (params->exact)
                status = exact_margins(model, sign, row, n, dim, scratch, margins);
            else {
                status = pf_svm_fast_decision(model, row, n, dim, margins, n);
                if (sign < 0)
                    for (size_t i = 0; i < n; i++)
                        margins[i] = -margins[i];
            }
        }
        st.svm_ms += pf__now_ms() - t2;
        float *dst = heat->data + iy * heat->stride;
        for (size_t x = 0, k = 0; x < nx; x++) {
            if (params->prefilter && !passed[x]) {
                dst[x] = NAN; /* filled in below */
                continue;
            }
            dst[x] = margins[k++];
            lowest = fminf(lowest, dst[x]);
        }
        st.full_evaluated += n;
    }
    if (status == PF_OK && params->prefilter) {
        if (st.full_evaluated == 0)
            lowest = 0;
        for (size_t i = 0; i < nx * ny; i++)
            if (isnan(heat->data[i]))
                heat->data[i] = lowest;
    }
    st.pixels = nx * ny;
    if (status == PF_OK && map_out) {
        *map_out = map;
        map = NULL;
    }
    pf_feature_map_free(map);
    free(row);
    free(margins);
    free(passed);
    free(scratch);
    free(w);
    if (status != PF_OK) {
        pf_image_free(heat);
        return status;
    }
    if (stats)
        *stats = st;
    *out = heat;
    return PF_OK;
}

/* ---- candidates ------------------------------------------------------------------------- */

typedef struct {
    float value;
    size_t x, y;
} peak;

/* Strongest first; ties by row, then column. */
static int compare_peaks(const void *a, const void *b)
{
    const peak *p = a, *q = b;
    if (p->value != q->value)
        return p->value > q->value ? -1 : 1;
    if (p->y != q->y)
        return p->y < q->y ? -1 : 1;
    return (p->x > q->x) - (p->x < q->x);
}

/* The vertex of the parabola through (-1, a), (0, b), (1, c), clamped to half a pixel. */
static double parabola_offset(double a, double b, double c)
{
    double curvature = a - 2 * b + c;
    if (!(curvature < 0))
        return 0;
    double t = 0.5 * (a - c) / curvature;
    return t > 0.5 ? 0.5 : t < -0.5 ? -0.5 : t;
}

enum pf_status pf_heatmap_candidates(const pf_image *heat, const pf_candidate_params *params,
                                     pf_candidate *out, size_t capacity, size_t *count)
{
    const size_t all[4] = {0, 0, SIZE_MAX, SIZE_MAX};
    return pf__heatmap_candidates_in(heat, params, all, out, capacity, count);
}

enum pf_status pf__heatmap_candidates_in(const pf_image *heat, const pf_candidate_params *params,
                                         const size_t cells[4], pf_candidate *out,
                                         size_t capacity, size_t *count)
{
    if (!heat || !heat->data || !params || !count || (!out && capacity > 0))
        return PF_ERR_NULL;
    if (heat->width == 0 || heat->height == 0 || heat->stride < heat->width)
        return PF_ERR_SIZE;
    if (isnan(params->threshold) || !isfinite(params->min_distance) || params->min_distance < 0 ||
        !isfinite(params->scale) || params->scale <= 0)
        return PF_ERR_ARG;
    const size_t w = heat->width, h = heat->height;
    const float *d = heat->data;
    const size_t stride = heat->stride;

    size_t n_peaks = 0, cap_peaks = 64;
    peak *peaks = malloc(cap_peaks * sizeof *peaks);
    if (!peaks)
        return PF_ERR_NOMEM;
    const size_t b = params->border;
    const size_t x_end = cells[2] < w - (b < w ? b : w) ? cells[2] : w - (b < w ? b : w);
    const size_t y_end = cells[3] < h - (b < h ? b : h) ? cells[3] : h - (b < h ? b : h);
    for (size_t y = cells[1] > b ? cells[1] : b; y < y_end; y++)
        for (size_t x = cells[0] > b ? cells[0] : b; x < x_end; x++) {
            float v = d[y * stride + x];
            if (!(v > params->threshold))
                continue;
            /* A local maximum: no neighbour higher, and on a plateau only its first pixel in
             * scan order counts, so plateaus give one peak. */
            int is_peak = 1;
            for (int dy = -1; dy <= 1 && is_peak; dy++)
                for (int dx = -1; dx <= 1; dx++) {
                    if ((dx == 0 && dy == 0) || (y == 0 && dy < 0) || (x == 0 && dx < 0) ||
                        (y + 1 == h && dy > 0) || (x + 1 == w && dx > 0))
                        continue;
                    float u = d[(y + dy) * stride + (x + dx)];
                    if (u > v || (u == v && (dy < 0 || (dy == 0 && dx < 0)))) {
                        is_peak = 0;
                        break;
                    }
                }
            if (!is_peak)
                continue;
            if (n_peaks == cap_peaks) {
                peak *grown = realloc(peaks, 2 * cap_peaks * sizeof *peaks);
                if (!grown) {
                    free(peaks);
                    return PF_ERR_NOMEM;
                }
                peaks = grown;
                cap_peaks *= 2;
            }
            peaks[n_peaks++] = (peak){v, x, y};
        }
    qsort(peaks, n_peaks, sizeof *peaks, compare_peaks);

    /* Greedy suppression; kept peaks are few (at most max_candidates), so a linear scan. */
    const double r2 = params->min_distance * params->min_distance;
    size_t kept = 0, limit = params->max_candidates < capacity ? params->max_candidates : capacity;
    for (size_t i = 0; i < n_peaks && kept < limit; i++) {
        int suppressed = 0;
        for (size_t k = 0; k < kept && !suppressed; k++) {
            double dx = (double)peaks[i].x - (double)peaks[k].x;
            double dy = (double)peaks[i].y - (double)peaks[k].y;
            suppressed = dx * dx + dy * dy < r2;
        }
        if (!suppressed)
            peaks[kept++] = peaks[i]; /* i >= kept: compacting in place is safe */
    }
    for (size_t k = 0; k < kept; k++) {
        const size_t x = peaks[k].x, y = peaks[k].y;
        const float *c = d + y * stride + x;
        double ox = 0, oy = 0;
        if (params->subpixel) {
            if (x > 0 && x + 1 < w)
                ox = parabola_offset(c[-1], c[0], c[1]);
            if (y > 0 && y + 1 < h)
                oy = parabola_offset(c[-(ptrdiff_t)stride], c[0], c[stride]);
        }
        out[k].x = (x + ox) * params->scale;
        out[k].y = (y + oy) * params->scale;
        out[k].confidence = peaks[k].value;
        out[k].type = -1;
    }
    free(peaks);
    *count = kept;
    return PF_OK;
}

/* One Foerstner step around (px, py): false when the window holds no corner. */
static int corner_step(const pf_image *gx, const pf_image *gy, double radius, double px,
                       double py, double *qx, double *qy)
{
    const double r2max = radius * radius;
    double a = 0, b = 0, c = 0, u = 0, v = 0;
    const ptrdiff_t x0 = (ptrdiff_t)floor(px - radius), x1 = (ptrdiff_t)ceil(px + radius);
    const ptrdiff_t y0 = (ptrdiff_t)floor(py - radius), y1 = (ptrdiff_t)ceil(py + radius);
    for (ptrdiff_t y = y0 < 0 ? 0 : y0; y <= y1 && y < (ptrdiff_t)gx->height; y++)
        for (ptrdiff_t x = x0 < 0 ? 0 : x0; x <= x1 && x < (ptrdiff_t)gx->width; x++) {
            const double dx = (double)x - px, dy = (double)y - py, d2 = dx * dx + dy * dy;
            if (d2 > r2max)
                continue;
            const double w = exp(-d2 / r2max);
            const double g0 = gx->data[(size_t)y * gx->stride + (size_t)x];
            const double g1 = gy->data[(size_t)y * gy->stride + (size_t)x];
            const double p = w * g0 * g0, q = w * g0 * g1, r = w * g1 * g1;
            a += p;
            b += q;
            c += r;
            u += p * (double)x + q * (double)y;
            v += q * (double)x + r * (double)y;
        }
    /* The structure tensor's eigenvalue ratio is above about 1e-3: edges of two directions. */
    const double det = a * c - b * b, tr = a + c;
    if (!(tr > 0) || !(det > 1e-3 * tr * tr))
        return 0;
    *qx = (c * u - b * v) / det;
    *qy = (a * v - b * u) / det;
    return 1;
}

enum pf_status pf_candidates_refine(const pf_image *gx, const pf_image *gy, double radius,
                                    size_t iterations, pf_candidate *candidates, size_t n)
{
    if (!gx || !gy || !gx->data || !gy->data || (n > 0 && !candidates))
        return PF_ERR_NULL;
    if (!(radius >= 1 && radius <= 64) || gx->width != gy->width || gx->height != gy->height ||
        gx->width == 0 || gx->height == 0)
        return PF_ERR_ARG;
    for (size_t i = 0; i < n; i++)
        if (!isfinite(candidates[i].x) || !isfinite(candidates[i].y))
            return PF_ERR_ARG;
    for (size_t i = 0; i < n; i++) {
        const double x = candidates[i].x, y = candidates[i].y;
        double px = x, py = y;
        for (size_t it = 0; it < iterations; it++) {
            double qx, qy;
            if (!corner_step(gx, gy, radius, px, py, &qx, &qy) || !(hypot(qx - x, qy - y) <= radius))
                break;
            px = qx;
            py = qy;
        }
        candidates[i].x = px;
        candidates[i].y = py;
    }
    return PF_OK;
}
