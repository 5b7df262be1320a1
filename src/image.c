/* Image views, library-owned float images, intensity and resampling. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "internal.h"

size_t pf_pixel_size(enum pf_pixel_format format)
{
    switch (format) {
    case PF_GRAY8: return 1;
    case PF_RGB8: return 3;
    case PF_RGBA8: return 4;
    case PF_GRAYF32: return sizeof(float);
    }
    return 0;
}

enum pf_status pf_image_view_check(const pf_image_view *view)
{
    size_t row_bytes, total;
    if (!view || !view->data)
        return PF_ERR_NULL;
    size_t pixel = pf_pixel_size(view->format);
    if (pixel == 0)
        return PF_ERR_FORMAT;
    if (view->width == 0 || view->height == 0 || view->width > PF_IMAGE_MAX_SIDE ||
        view->height > PF_IMAGE_MAX_SIDE)
        return PF_ERR_SIZE;
    if (!pf__mul_size(view->width, pixel, &row_bytes) || view->stride < row_bytes ||
        !pf__mul_size(view->height - 1, view->stride, &total) || total > SIZE_MAX - row_bytes)
        return PF_ERR_SIZE;
    /* A float view must be float-aligned to be read as floats. */
    if (view->format == PF_GRAYF32 &&
        (((uintptr_t)view->data % sizeof(float)) != 0 || view->stride % sizeof(float) != 0))
        return PF_ERR_FORMAT;
    return PF_OK;
}

enum pf_status pf_image_new(size_t width, size_t height, pf_image **out)
{
    if (!out)
        return PF_ERR_NULL;
    *out = NULL;
    if (width == 0 || height == 0 || width > PF_IMAGE_MAX_SIDE || height > PF_IMAGE_MAX_SIDE)
        return PF_ERR_SIZE;
    pf_image *image = malloc(sizeof *image);
    float *data = pf__calloc(width * height, sizeof(float)); /* sides are bounded: no overflow */
    if (!image || !data) {
        free(image);
        free(data);
        return PF_ERR_NOMEM;
    }
    image->width = width;
    image->height = height;
    image->stride = width;
    image->data = data;
    *out = image;
    return PF_OK;
}

void pf_image_free(pf_image *image)
{
    if (!image)
        return;
    free(image->data);
    free(image);
}

bool pf__image_finite(const pf_image *image)
{
    for (size_t y = 0; y < image->height; y++) {
        const float *row = image->data + y * image->stride;
        for (size_t x = 0; x < image->width; x++)
            if (!isfinite(row[x]))
                return false;
    }
    return true;
}

enum pf_status pf_intensity(const pf_image_view *view, pf_image **out)
{
    if (!out)
        return PF_ERR_NULL;
    *out = NULL;
    enum pf_status status = pf_image_view_check(view);
    if (status != PF_OK)
        return status;
    pf_image *image;
    status = pf_image_new(view->width, view->height, &image);
    if (status != PF_OK)
        return status;
    const float r_w = 0.299f / 255.0f, g_w = 0.587f / 255.0f, b_w = 0.114f / 255.0f;
    for (size_t y = 0; y < view->height; y++) {
        const uint8_t *src = (const uint8_t *)view->data + y * view->stride;
        float *dst = image->data + y * image->stride;
        switch (view->format) {
        case PF_GRAY8:
            for (size_t x = 0; x < view->width; x++)
                dst[x] = src[x] * (1.0f / 255.0f);
            break;
        case PF_RGB8:
        case PF_RGBA8: {
            size_t step = pf_pixel_size(view->format);
            for (size_t x = 0; x < view->width; x++, src += step)
                dst[x] = r_w * src[0] + g_w * src[1] + b_w * src[2];
            break;
        }
        case PF_GRAYF32:
            memcpy(dst, src, view->width * sizeof(float));
            break;
        }
    }
    if (view->format == PF_GRAYF32 && !pf__image_finite(image)) {
        pf_image_free(image);
        return PF_ERR_ARG;
    }
    *out = image;
    return PF_OK;
}

/* One axis of area resampling: output sample i covers source [i * scale, (i + 1) * scale). */
typedef struct {
    size_t first, count; /* source samples touched */
    size_t weights;      /* offset of its weights in the shared array */
} pf__span;

static enum pf_status make_spans(size_t src_n, size_t dst_n, pf__span **spans_out,
                                 float **weights_out)
{
    double scale = (double)src_n / (double)dst_n;
    size_t max_taps = (size_t)ceil(scale) + 2;
    pf__span *spans = pf__malloc(dst_n, sizeof *spans);
    float *weights = pf__malloc(dst_n, max_taps * sizeof(float));
    if (!spans || !weights) {
        free(spans);
        free(weights);
        return PF_ERR_NOMEM;
    }
    for (size_t i = 0; i < dst_n; i++) {
        spans[i].weights = i * max_taps;
        if (scale >= 1.0) { /* shrinking: box filter over the covered interval */
            double lo = i * scale, hi = (i + 1) * scale;
            size_t first = (size_t)floor(lo), last = (size_t)ceil(hi);
            if (last > src_n)
                last = src_n;
            spans[i].first = first;
            spans[i].count = last - first;
            for (size_t s = first; s < last; s++) {
                double a = s > lo ? (double)s : lo, b = s + 1 < hi ? (double)(s + 1) : hi;
                weights[i * max_taps + (s - first)] = (float)((b - a) / scale);
            }
        } else { /* enlarging: bilinear between sample centres */
            double c = (i + 0.5) * scale - 0.5;
            if (c < 0)
                c = 0;
            size_t s0 = (size_t)floor(c);
            if (s0 >= src_n - 1) {
                spans[i].first = src_n - 1;
                spans[i].count = 1;
                weights[i * max_taps] = 1.0f;
            } else {
                float t = (float)(c - (double)s0);
                spans[i].first = s0;
                spans[i].count = 2;
                weights[i * max_taps] = 1.0f - t;
                weights[i * max_taps + 1] = t;
            }
        }
    }
    *spans_out = spans;
    *weights_out = weights;
    return PF_OK;
}

enum pf_status pf_image_resize(const pf_image *src, size_t width, size_t height, pf_image **out)
{
    return pf__image_resize_part(src, width, height, 0, 0, width, height, out);
}

enum pf_status pf__image_resize_part(const pf_image *src, size_t width, size_t height, size_t x0,
                                     size_t y0, size_t w, size_t h, pf_image **out)
{
    if (!out)
        return PF_ERR_NULL;
    *out = NULL;
    if (!src || !src->data)
        return PF_ERR_NULL;
    if (src->width == 0 || src->height == 0 || src->stride < src->width)
        return PF_ERR_SIZE;
    if (width == 0 || height == 0 || width > PF_IMAGE_MAX_SIDE || height > PF_IMAGE_MAX_SIDE ||
        w == 0 || h == 0 || x0 > width || w > width - x0 || y0 > height || h > height - y0)
        return PF_ERR_SIZE;
    pf_image *dst = NULL, *tmp = NULL;
    pf__span *xs = NULL, *ys = NULL;
    float *xw = NULL, *yw = NULL;
    enum pf_status status = make_spans(src->width, width, &xs, &xw);
    if (status == PF_OK)
        status = make_spans(src->height, height, &ys, &yw);
    /* The source rows the part's rows read, which the horizontal pass needs. */
    size_t row0 = 0, rows = 0;
    if (status == PF_OK) {
        row0 = ys[y0].first;
        rows = ys[y0 + h - 1].first + ys[y0 + h - 1].count - row0;
        status = pf_image_new(w, h, &dst);
    }
    if (status == PF_OK)
        status = pf_image_new(w, rows, &tmp);
    if (status != PF_OK)
        goto done;
    for (size_t y = 0; y < rows; y++) { /* horizontal pass into tmp */
        const float *s = src->data + (row0 + y) * src->stride;
        float *d = tmp->data + y * tmp->stride;
        for (size_t x = 0; x < w; x++) {
            const pf__span *span = &xs[x0 + x];
            float acc = 0;
            const float *wt = xw + span->weights;
            for (size_t t = 0; t < span->count; t++)
                acc += wt[t] * s[span->first + t];
            d[x] = acc;
        }
    }
    for (size_t y = 0; y < h; y++) { /* vertical pass into dst */
        float *d = dst->data + y * dst->stride;
        const pf__span *span = &ys[y0 + y];
        const float *wt = yw + span->weights;
        for (size_t t = 0; t < span->count; t++) {
            const float *s = tmp->data + (span->first - row0 + t) * tmp->stride;
            for (size_t x = 0; x < w; x++)
                d[x] += wt[t] * s[x];
        }
    }
done:
    pf_image_free(tmp);
    free(xs);
    free(xw);
    free(ys);
    free(yw);
    if (status != PF_OK) {
        pf_image_free(dst);
        return status;
    }
    *out = dst;
    return PF_OK;
}
