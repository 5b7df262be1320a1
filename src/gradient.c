/* The image gradient: the Sobel pair scaled by 1/8, edge pixels repeated outside. */
#include "internal.h"

static enum pf_status check_intensity(const pf_image *image)
{
    if (!image || !image->data)
        return PF_ERR_NULL;
    if (image->width == 0 || image->height == 0 || image->stride < image->width)
        return PF_ERR_SIZE;
    return PF_OK;
}

/* The operator on three rows (above, here, below) at columns xl, x, xr. Written once so the
 * whole-image path and the single-pixel path (the features' reference) cannot drift apart. */
static inline void sobel(const float *up, const float *mid, const float *down, size_t xl,
                         size_t x, size_t xr, float *gx, float *gy)
{
    float right = up[xr] + 2.0f * mid[xr] + down[xr];
    float left = up[xl] + 2.0f * mid[xl] + down[xl];
    float below = down[xl] + 2.0f * down[x] + down[xr];
    float above = up[xl] + 2.0f * up[x] + up[xr];
    *gx = (right - left) * 0.125f;
    *gy = (below - above) * 0.125f;
}

static inline void rows_around(const pf_image *im, size_t y, const float **up, const float **mid,
                               const float **down)
{
    *mid = im->data + y * im->stride;
    *up = y > 0 ? *mid - im->stride : *mid;
    *down = y + 1 < im->height ? *mid + im->stride : *mid;
}

enum pf_status pf_gradient_at(const pf_image *intensity, size_t x, size_t y, float *gx, float *gy)
{
    enum pf_status status = check_intensity(intensity);
    if (status != PF_OK)
        return status;
    if (!gx || !gy)
        return PF_ERR_NULL;
    if (x >= intensity->width || y >= intensity->height)
        return PF_ERR_ARG;
    const float *up, *mid, *down;
    rows_around(intensity, y, &up, &mid, &down);
    size_t xl = x > 0 ? x - 1 : x, xr = x + 1 < intensity->width ? x + 1 : x;
    sobel(up, mid, down, xl, x, xr, gx, gy);
    return PF_OK;
}

enum pf_status pf_gradient(const pf_image *intensity, pf_image **gx_out, pf_image **gy_out)
{
    if (!gx_out || !gy_out)
        return PF_ERR_NULL;
    *gx_out = *gy_out = NULL;
    enum pf_status status = check_intensity(intensity);
    if (status != PF_OK)
        return status;
    size_t w = intensity->width, h = intensity->height;
    pf_image *gx, *gy = NULL;
    status = pf_image_new(w, h, &gx);
    if (status == PF_OK)
        status = pf_image_new(w, h, &gy);
    if (status != PF_OK) {
        pf_image_free(gx);
        return status;
    }
    for (size_t y = 0; y < h; y++) {
        const float *up, *mid, *down;
        rows_around(intensity, y, &up, &mid, &down);
        float *ox = gx->data + y * gx->stride, *oy = gy->data + y * gy->stride;
        sobel(up, mid, down, 0, 0, w > 1 ? 1 : 0, &ox[0], &oy[0]);
        for (size_t x = 1; x + 1 < w; x++)
            sobel(up, mid, down, x - 1, x, x + 1, &ox[x], &oy[x]);
        if (w > 1)
            sobel(up, mid, down, w - 2, w - 1, w - 1, &ox[w - 1], &oy[w - 1]);
    }
    *gx_out = gx;
    *gy_out = gy;
    return PF_OK;
}
