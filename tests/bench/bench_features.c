/* Feature-stage benchmark: every pixel of a 640x480 image through the fast path, and the
 * reference path's per-pixel time on a crop of the same image, in one run. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "bench.h"
#include "partfit.h"

/* A busy test image: overlapping shaded rectangles and noise, so no patch is flat. */
static pf_image *test_image(size_t w, size_t h)
{
    pf_image *im;
    if (pf_image_new(w, h, &im) != PF_OK)
        exit(1);
    uint64_t s = 12345;
    for (size_t i = 0; i < w * h; i++) {
        s = s * 6364136223846793005ull + 1442695040888963407ull;
        im->data[i] = 0.3f + 0.05f * (float)((s >> 40) & 0xffff) / 65535.0f;
    }
    for (int r = 0; r < 40; r++) {
        size_t x0 = (size_t)(r * 97) % w, y0 = (size_t)(r * 61) % h;
        for (size_t y = y0; y < h && y < y0 + 90; y++)
            for (size_t x = x0; x < w && x < x0 + 120; x++)
                im->data[y * w + x] += 0.1f * (float)(r % 5) - 0.2f;
    }
    return im;
}

static double dense_ms(const pf_features *f, const pf_image *im, float *row)
{
    const size_t dim = pf_features_dim(f);
    double best = 1e30;
    for (int rep = 0; rep < 3; rep++) {
        double t0 = bench_now_ms();
        pf_feature_map *map;
        if (pf_feature_map_new(f, im, &map) != PF_OK)
            exit(1);
        for (size_t y = 0; y < im->height; y++)
            pf_feature_map_rows(map, y, y + 1, 1, row, im->width * dim);
        pf_feature_map_free(map);
        best = fmin(best, bench_now_ms() - t0);
    }
    return best;
}

int main(void)
{
    const size_t W = 640, H = 480;
    pf_image *im = test_image(W, H);
    for (int kind = 1; kind >= 0; kind--) {
        pf_feature_params p;
        pf_feature_params_default(&p);
        p.kind = (enum pf_feature_kind)kind;
        pf_features *f;
        pf_features_new(&p, &f);
        const size_t dim = pf_features_dim(f);
        float *row = malloc(W * dim * sizeof(float));
        double fast = dense_ms(f, im, row);
        double fast_per_px = fast / (double)(W * H);

        /* The reference on a 16 x 8 crop; and the same pixels from the fast path, compared. */
        pf_feature_map *map;
        pf_feature_map_new(f, im, &map);
        float *ref = malloc(dim * sizeof(float)), *got = malloc(dim * sizeof(float));
        double t0 = bench_now_ms(), worst = 0;
        size_t n = 0;
        for (size_t y = 200; y < 208; y++)
            for (size_t x = 300; x < 316; x++, n++)
                pf_features_reference(f, im, x, y, ref, dim);
        double ref_per_px = (bench_now_ms() - t0) / (double)n;
        for (size_t y = 200; y < 208; y++)
            for (size_t x = 300; x < 316; x++) {
                pf_features_reference(f, im, x, y, ref, dim);
                pf_feature_map_at(map, x, y, got, dim);
                for (size_t j = 0; j < dim; j++)
                    worst = fmax(worst, fabs((double)ref[j] - got[j]));
            }
        char name[96];
        const char *suffix = kind == PF_FEAT_ORIENTED ? "" : "_magnitude";
        snprintf(name, sizeof name, "features.dense_vga_ms%s", suffix);
        bench_print(name, fast);
        snprintf(name, sizeof name, "features.reference_us_per_px%s", suffix);
        bench_print(name, ref_per_px * 1e3);
        snprintf(name, sizeof name, "features.speedup_vs_reference%s", suffix);
        bench_print(name, ref_per_px / fast_per_px);
        snprintf(name, sizeof name, "features.max_abs_diff_vs_reference%s", suffix);
        bench_print(name, worst);
        free(ref);
        free(got);
        free(row);
        pf_feature_map_free(map);
        pf_features_free(f);
    }
    pf_image_free(im);
    return 0;
}
