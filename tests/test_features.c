/* The image, gradient and feature stages: the fast path against the reference definition,
 * the exact properties, and bad input. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "internal.h"
#include "partfit.h"

#define SENTINEL 12345.0f
#define TEST_RNG_SEED 0x9e3779b97f4a7c15ull
#include "rand.h"

static pf_image *random_image(size_t w, size_t h)
{
    pf_image *im;
    assert_int_equal(pf_image_new(w, h, &im), PF_OK);
    for (size_t y = 0; y < h; y++)
        for (size_t x = 0; x < w; x++)
            im->data[y * im->stride + x] = (float)urand();
    return im;
}

/* A rendered corner: a bright wedge between two edges meeting at (cx, cy), anti-aliased by
 * supersampling, on a darker background with a little noise. */
static pf_image *corner_image(size_t w, size_t h, double cx, double cy, double a0, double a1)
{
    pf_image *im;
    assert_int_equal(pf_image_new(w, h, &im), PF_OK);
    for (size_t y = 0; y < h; y++)
        for (size_t x = 0; x < w; x++) {
            int inside = 0;
            for (int s = 0; s < 16; s++) {
                double px = x + (s % 4 + 0.5) / 4 - 0.5 - cx, py = y + (s / 4 + 0.5) / 4 - 0.5 - cy;
                double t = atan2(py, px);
                double rel = fmod(t - a0 + 4 * M_PI, 2 * M_PI);
                inside += rel < fmod(a1 - a0 + 4 * M_PI, 2 * M_PI);
            }
            im->data[y * im->stride + x] = (float)(0.2 + 0.6 * inside / 16.0 + 0.02 * urand());
        }
    return im;
}

static pf_features *bank_of(enum pf_feature_kind kind)
{
    pf_feature_params p;
    pf_feature_params_default(&p);
    p.kind = kind;
    pf_features *f;
    assert_int_equal(pf_features_new(&p, &f), PF_OK);
    return f;
}

static double max_abs_diff(const float *a, const float *b, size_t n)
{
    double m = 0;
    for (size_t i = 0; i < n; i++)
        m = fmax(m, fabs((double)a[i] - b[i]));
    return m;
}

static double norm(const float *v, size_t n)
{
    double s = 0;
    for (size_t i = 0; i < n; i++)
        s += (double)v[i] * v[i];
    return sqrt(s);
}

/* ---- defaults and masks ----------------------------------------------------------------- */

static void test_default_dimension_is_277(void **state)
{
    (void)state;
    pf_features *f = bank_of(PF_FEAT_ORIENTED);
    assert_int_equal(pf_features_dim(f), 277);
    assert_int_equal(pf_features_params(f)->patch_size, 51);
    pf_features_free(f);
    assert_int_equal(pf_features_dim(NULL), 0);
    assert_null(pf_features_params(NULL));
    pf_features_free(NULL);
}

static void test_masks_are_normalised_and_inside_patch(void **state)
{
    (void)state;
    pf_features *f = bank_of(PF_FEAT_MAGNITUDE);
    const size_t P = 51, dim = pf_features_dim(f);
    float *m = malloc(P * P * sizeof(float));
    for (size_t j = 0; j < dim; j++) {
        assert_int_equal(pf_features_mask(f, j, m, P * P), PF_OK);
        double sum = 0, border = 0;
        for (size_t o = 0; o < P * P; o++) {
            assert_true(m[o] >= 0);
            sum += m[o];
            size_t x = o % P, y = o / P;
            if (x == 0 || y == 0 || x == P - 1 || y == P - 1)
                border += m[o];
        }
        /* Each mask is a mean of normalised kernels, and lies wholly inside the patch. */
        assert_true(fabs(sum - 1.0) < 1e-5);
        assert_true(border < 1e-3);
    }
    assert_int_equal(pf_features_mask(f, dim, m, P * P), PF_ERR_ARG);
    assert_int_equal(pf_features_mask(f, 0, m, P * P - 1), PF_ERR_SIZE);
    assert_int_equal(pf_features_mask(f, 0, NULL, P * P), PF_ERR_NULL);
    free(m);
    pf_features_free(f);
}

static void test_ray_masks_point_their_way(void **state)
{
    (void)state;
    pf_features *f = bank_of(PF_FEAT_MAGNITUDE);
    const pf_feature_params *p = pf_features_params(f);
    const size_t P = 51, h = 25;
    float *m = malloc(P * P * sizeof(float));
    for (int k = 0; k < p->n_directions; k += 5) {
        /* The outermost band of direction k: its centre of mass lies along the direction. */
        pf_features_mask(f, (size_t)k * p->n_bands + (size_t)(p->n_bands - 1), m, P * P);
        double sx = 0, sy = 0, s = 0;
        for (size_t o = 0; o < P * P; o++) {
            sx += m[o] * ((double)(o % P) - h);
            sy += m[o] * ((double)(o / P) - h);
            s += m[o];
        }
        double angle = 2 * M_PI * k / p->n_directions;
        double along = (sx * cos(angle) + sy * sin(angle)) / s;
        double across = (-sx * sin(angle) + sy * cos(angle)) / s;
        assert_true(along > 14);
        assert_true(fabs(across) < 1.0);
    }
    free(m);
    pf_features_free(f);
}

/* ---- fast path equals the reference ----------------------------------------------------- */

static void check_pixels_against_reference(pf_features *f, const pf_image *im, const size_t *xs,
                                           const size_t *ys, size_t n)
{
    const size_t dim = pf_features_dim(f);
    pf_feature_map *map;
    assert_int_equal(pf_feature_map_new(f, im, &map), PF_OK);
    float *ref = malloc(dim * sizeof(float)), *fast = malloc(dim * sizeof(float));
    double worst = 0;
    for (size_t i = 0; i < n; i++) {
        assert_int_equal(pf_features_reference(f, im, xs[i], ys[i], ref, dim), PF_OK);
        assert_int_equal(pf_feature_map_at(map, xs[i], ys[i], fast, dim), PF_OK);
        worst = fmax(worst, max_abs_diff(ref, fast, dim));
    }
    assert_true(worst <= 1e-4);
    free(ref);
    free(fast);
    pf_feature_map_free(map);
}

static void test_fast_equals_reference_random(void **state)
{
    (void)state;
    for (int kind = 0; kind < 2; kind++) {
        pf_features *f = bank_of((enum pf_feature_kind)kind);
        pf_image *im = random_image(97, 83);
        size_t xs[40], ys[40];
        for (int i = 0; i < 40; i++) {
            xs[i] = (size_t)(urand() * 97);
            ys[i] = (size_t)(urand() * 83);
        }
        check_pixels_against_reference(f, im, xs, ys, 40);
        pf_image_free(im);
        pf_features_free(f);
    }
}

static void test_fast_equals_reference_corners_and_borders(void **state)
{
    (void)state;
    for (int kind = 0; kind < 2; kind++) {
        pf_features *f = bank_of((enum pf_feature_kind)kind);
        pf_image *im = corner_image(120, 90, 60.3, 44.7, 0.4, 2.3);
        /* The corner itself, its neighbourhood, and every kind of border pixel. */
        size_t xs[] = {60, 61, 59, 70, 0, 119, 0, 119, 0, 60, 119, 60, 1, 24, 25, 26, 95, 94};
        size_t ys[] = {45, 44, 46, 40, 0, 0, 89, 89, 45, 0, 45, 89, 1, 24, 25, 26, 64, 65};
        check_pixels_against_reference(f, im, xs, ys, sizeof xs / sizeof xs[0]);
        pf_image_free(im);
        pf_features_free(f);
    }
}

/* Non-default banks: another patch size, blur and layout, without rings. */
static void test_fast_equals_reference_other_banks(void **state)
{
    (void)state;
    const pf_feature_params banks[] = {
        {31, 12, 3, 4, 1.3, PF_FEAT_ORIENTED},
        {21, 7, 2, 0, 0.7, PF_FEAT_MAGNITUDE},
        {51, 36, 4, 9, 2.0, PF_FEAT_ORIENTED},
    };
    for (size_t b = 0; b < sizeof banks / sizeof banks[0]; b++) {
        pf_features *f;
        assert_int_equal(pf_features_new(&banks[b], &f), PF_OK);
        pf_image *im = corner_image(70, 64, 30.5, 31.2, 1.1, 3.9);
        size_t xs[] = {30, 31, 0, 69, 10, 50, 35};
        size_t ys[] = {31, 30, 0, 63, 60, 5, 33};
        check_pixels_against_reference(f, im, xs, ys, 7);
        pf_image_free(im);
        pf_features_free(f);
    }
}

/* rows() of a map at every step in steps[] equals the single-pixel path bit for bit, with spot
 * checks of the reference; split: each step's planes split first (pf__feature_map_split). */
static void check_rows(pf_features *f, const pf_image *im, const size_t *steps, size_t n_steps,
                       bool split)
{
    const size_t dim = pf_features_dim(f), w = im->width, h = im->height;
    pf_feature_map *map;
    assert_int_equal(pf_feature_map_new(f, im, &map), PF_OK);
    float *one = malloc(dim * sizeof(float)), *ref = malloc(dim * sizeof(float));
    for (size_t s = 0; s < n_steps; s++) {
        size_t step = steps[s], y0 = s % 3, y1 = h - (s % 2);
        size_t nx = (w + step - 1) / step, ny = (y1 - y0 + step - 1) / step;
        if (split)
            assert_int_equal(pf__feature_map_split(map, step), PF_OK);
        float *rows = malloc(nx * ny * dim * sizeof(float));
        assert_int_equal(pf_feature_map_rows(map, y0, y1, step, rows, nx * ny * dim), PF_OK);
        for (size_t iy = 0; iy < ny; iy++)
            for (size_t ix = 0; ix < nx; ix++) {
                size_t x = ix * step, y = y0 + iy * step;
                const float *got = rows + (iy * nx + ix) * dim;
                assert_int_equal(pf_feature_map_at(map, x, y, one, dim), PF_OK);
                assert_memory_equal(got, one, dim * sizeof(float));
                if ((ix * 7 + iy * 3) % 23 == 0) {
                    pf_features_reference(f, im, x, y, ref, dim);
                    assert_true(max_abs_diff(ref, got, dim) <= 1e-4);
                }
            }
        free(rows);
    }
    free(one);
    free(ref);
    pf_feature_map_free(map);
}

/* Every stride: rows() at step k equals the single-pixel path bit for bit. */
static void test_rows_every_stride(void **state)
{
    (void)state;
    pf_features *f = bank_of(PF_FEAT_ORIENTED);
    pf_image *im = corner_image(77, 60, 38.2, 29.9, 5.0, 0.9);
    const size_t steps[] = {1, 2, 3, 4, 5, 7, 8, 9, 15, 16, 17, 31, 76, 77, 100};
    check_rows(f, im, steps, sizeof steps / sizeof steps[0], false);
    pf_image_free(im);
    pf_features_free(f);
}

/* The heatmap's planes split by column phase give the same rows, bit for bit, at every step
 * they serve (2 to 16) and at those they leave to the padded planes (1, 17, 31), for each
 * kind of bank and one without rings; re-splitting for another step frees the last. */
static void test_rows_split_planes(void **state)
{
    (void)state;
    const size_t steps[] = {2, 3, 1, 4, 5, 7, 8, 17, 9, 15, 16, 31, 2};
    pf_image *im = corner_image(83, 57, 40.7, 26.1, 2.2, 4.4);
    for (int b = 0; b < 3; b++) {
        pf_feature_params p;
        pf_feature_params_default(&p);
        p.kind = b == 1 ? PF_FEAT_MAGNITUDE : PF_FEAT_ORIENTED;
        if (b == 2)
            p.n_rings = 0;
        pf_features *f;
        assert_int_equal(pf_features_new(&p, &f), PF_OK);
        check_rows(f, im, steps, sizeof steps / sizeof steps[0], true);
        pf_features_free(f);
    }
    pf_image_free(im);
}

static void test_unit_length_and_flat_patches(void **state)
{
    (void)state;
    pf_features *f = bank_of(PF_FEAT_ORIENTED);
    const size_t dim = pf_features_dim(f);
    pf_image *im = corner_image(64, 64, 32, 32, 0.2, 1.9);
    pf_feature_map *map;
    pf_feature_map_new(f, im, &map);
    float *v = malloc(dim * sizeof(float));
    for (size_t y = 0; y < 64; y += 9)
        for (size_t x = 0; x < 64; x += 7) {
            pf_feature_map_at(map, x, y, v, dim);
            assert_true(fabs(norm(v, dim) - 1.0) < 1e-5);
            pf_features_reference(f, im, x, y, v, dim);
            assert_true(fabs(norm(v, dim) - 1.0) < 1e-6);
        }
    pf_feature_map_free(map);
    pf_image_free(im);

    /* A flat image has no gradient: the defined result is the zero vector, never NaN. */
    pf_image *flat;
    pf_image_new(60, 60, &flat);
    for (size_t i = 0; i < 60 * 60; i++)
        flat->data[i] = 0.5f;
    pf_feature_map_new(f, flat, &map);
    for (size_t x = 0; x < 60; x += 13) {
        pf_feature_map_at(map, x, 30, v, dim);
        for (size_t j = 0; j < dim; j++)
            assert_true(v[j] == 0.0f);
        pf_features_reference(f, flat, x, 30, v, dim);
        for (size_t j = 0; j < dim; j++)
            assert_true(v[j] == 0.0f);
    }
    pf_feature_map_free(map);
    pf_image_free(flat);
    free(v);
    pf_features_free(f);
}

static void test_scaling_the_image_changes_nothing(void **state)
{
    (void)state;
    for (int kind = 0; kind < 2; kind++) {
        pf_features *f = bank_of((enum pf_feature_kind)kind);
        const size_t dim = pf_features_dim(f), w = 70, h = 66;
        pf_image *a = corner_image(w, h, 35.5, 30.2, 2.0, 4.4), *b, *c;
        pf_image_new(w, h, &b);
        pf_image_new(w, h, &c);
        for (size_t i = 0; i < w * h; i++) {
            b->data[i] = a->data[i] * 8.0f;  /* a power of two: every step is exact */
            c->data[i] = a->data[i] * 3.7f;  /* any other constant: equal to rounding */
        }
        pf_feature_map *ma, *mb, *mc;
        pf_feature_map_new(f, a, &ma);
        pf_feature_map_new(f, b, &mb);
        pf_feature_map_new(f, c, &mc);
        float *va = malloc(dim * sizeof(float)), *vb = malloc(dim * sizeof(float));
        for (size_t y = 0; y < h; y += 11)
            for (size_t x = 0; x < w; x += 6) {
                pf_feature_map_at(ma, x, y, va, dim);
                pf_feature_map_at(mb, x, y, vb, dim);
                assert_memory_equal(va, vb, dim * sizeof(float));
                pf_feature_map_at(mc, x, y, vb, dim);
                assert_true(max_abs_diff(va, vb, dim) < 1e-6);
                pf_features_reference(f, a, x, y, va, dim);
                pf_features_reference(f, b, x, y, vb, dim);
                assert_memory_equal(va, vb, dim * sizeof(float));
            }
        free(va);
        free(vb);
        pf_feature_map_free(ma);
        pf_feature_map_free(mb);
        pf_feature_map_free(mc);
        pf_image_free(a);
        pf_image_free(b);
        pf_image_free(c);
        pf_features_free(f);
    }
}

/* The oriented kind sees which way edges run: an edge along ray k lights ray k up, not the ray
 * at right angles to it; the magnitude kind cannot tell them apart at the same distance. */
static void test_oriented_masks_see_edge_direction(void **state)
{
    (void)state;
    pf_features *f = bank_of(PF_FEAT_ORIENTED);
    const pf_feature_params *p = pf_features_params(f);
    const size_t dim = pf_features_dim(f);
    /* A horizontal edge through the centre: it runs along direction 0 (and its opposite). */
    pf_image *im;
    pf_image_new(80, 80, &im);
    for (size_t y = 0; y < 80; y++)
        for (size_t x = 0; x < 80; x++)
            im->data[y * 80 + x] = y < 40 ? 0.2f : 0.8f;
    float *v = malloc(dim * sizeof(float));
    pf_features_reference(f, im, 40, 40, v, dim);
    size_t quarter = (size_t)p->n_directions / 4; /* close to 90 degrees */
    for (int b = 1; b < p->n_bands; b++)
        assert_true(v[b] > 4 * v[quarter * (size_t)p->n_bands + (size_t)b] + 1e-3);
    free(v);
    pf_image_free(im);
    pf_features_free(f);
}

/* ---- images, intensity, gradient -------------------------------------------------------- */

static void test_intensity_formats_and_stride(void **state)
{
    (void)state;
    uint8_t rgba[2 * 12] = {255, 0, 0, 9, 0, 255, 0, 9, 0, 0, 255, 9, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0};
    rgba[12] = rgba[13] = rgba[14] = 255; /* second row, first pixel white */
    pf_image_view v = {rgba, 3, 2, 12, PF_RGBA8};
    pf_image *im;
    assert_int_equal(pf_intensity(&v, &im), PF_OK);
    assert_true(fabsf(im->data[0] - 0.299f) < 1e-6f);
    assert_true(fabsf(im->data[1] - 0.587f) < 1e-6f);
    assert_true(fabsf(im->data[2] - 0.114f) < 1e-6f);
    assert_true(fabsf(im->data[3] - 1.0f) < 1e-6f);
    pf_image_free(im);

    uint8_t rgb[2 * 10] = {10, 20, 30, 40, 50, 60, 0, 0, 0, 0, 1, 2, 3, 4, 5, 6, 0, 0, 0, 0};
    pf_image_view vr = {rgb, 2, 2, 10, PF_RGB8}; /* stride padded past the row */
    assert_int_equal(pf_intensity(&vr, &im), PF_OK);
    assert_true(fabsf(im->data[1] - (0.299f * 40 + 0.587f * 50 + 0.114f * 60) / 255) < 1e-6f);
    assert_true(fabsf(im->data[2] - (0.299f * 1 + 0.587f * 2 + 0.114f * 3) / 255) < 1e-6f);
    pf_image_free(im);

    uint8_t gray[6] = {0, 255, 51, 102, 7, 7};
    pf_image_view vg = {gray, 2, 2, 3, PF_GRAY8};
    assert_int_equal(pf_intensity(&vg, &im), PF_OK);
    assert_true(im->data[1] == 1.0f && fabsf(im->data[2] - 0.4f) < 1e-6f);
    pf_image_free(im);

    float fl[4] = {1.5f, -2.0f, 3.0f, 4.0f};
    pf_image_view vf = {fl, 2, 2, 8, PF_GRAYF32};
    assert_int_equal(pf_intensity(&vf, &im), PF_OK);
    assert_true(im->data[1] == -2.0f && im->data[3] == 4.0f);
    pf_image_free(im);
    fl[2] = NAN;
    im = (pf_image *)&fl; /* must be reset to NULL on failure */
    assert_int_equal(pf_intensity(&vf, &im), PF_ERR_ARG);
    assert_null(im);
}

static void test_gradient_operator(void **state)
{
    (void)state;
    pf_image *ramp;
    pf_image_new(9, 7, &ramp);
    for (size_t y = 0; y < 7; y++)
        for (size_t x = 0; x < 9; x++)
            ramp->data[y * 9 + x] = 2.0f * x + 0.5f * y;
    pf_image *gx, *gy;
    assert_int_equal(pf_gradient(ramp, &gx, &gy), PF_OK);
    for (size_t y = 1; y < 6; y++)
        for (size_t x = 1; x < 8; x++) {
            assert_true(fabsf(gx->data[y * 9 + x] - 2.0f) < 1e-5f);
            assert_true(fabsf(gy->data[y * 9 + x] - 0.5f) < 1e-5f);
        }
    /* At the border the edge pixel repeats: half the central difference. */
    assert_true(fabsf(gx->data[0] - 1.0f) < 1e-5f);
    assert_true(fabsf(gy->data[0] - 0.25f) < 1e-5f);
    for (size_t y = 0; y < 7; y++)
        for (size_t x = 0; x < 9; x++) {
            float a, b;
            assert_int_equal(pf_gradient_at(ramp, x, y, &a, &b), PF_OK);
            assert_true(a == gx->data[y * 9 + x] && b == gy->data[y * 9 + x]);
        }
    float a, b;
    assert_int_equal(pf_gradient_at(ramp, 9, 0, &a, &b), PF_ERR_ARG);
    assert_int_equal(pf_gradient_at(NULL, 0, 0, &a, &b), PF_ERR_NULL);
    pf_image_free(gx);
    pf_image_free(gy);
    pf_image_free(ramp);
}

static void test_resize(void **state)
{
    (void)state;
    pf_image *im, *small, *big;
    pf_image_new(8, 6, &im);
    for (size_t i = 0; i < 48; i++)
        im->data[i] = (float)(i % 8 / 2 + 10 * (i / 16)); /* constant over 2x2 blocks */
    assert_int_equal(pf_image_resize(im, 4, 3, &small), PF_OK);
    for (size_t y = 0; y < 3; y++)
        for (size_t x = 0; x < 4; x++) {
            float want = 0;
            for (int dy = 0; dy < 2; dy++)
                for (int dx = 0; dx < 2; dx++)
                    want += im->data[(2 * y + dy) * 8 + 2 * x + dx] / 4;
            assert_true(fabsf(small->data[y * 4 + x] - want) < 1e-5f);
        }
    for (size_t i = 0; i < 48; i++)
        im->data[i] = 0.75f;
    assert_int_equal(pf_image_resize(im, 13, 11, &big), PF_OK);
    for (size_t i = 0; i < 13 * 11; i++)
        assert_true(fabsf(big->data[i] - 0.75f) < 1e-6f);
    pf_image_free(big);
    assert_int_equal(pf_image_resize(im, 0, 3, &big), PF_ERR_SIZE);
    assert_null(big);
    assert_int_equal(pf_image_resize(NULL, 3, 3, &big), PF_ERR_NULL);
    pf_image_free(small);
    pf_image_free(im);
}

/* ---- bad input -------------------------------------------------------------------------- */

static void test_bad_views(void **state)
{
    (void)state;
    uint8_t px[64] = {0};
    pf_image *out;
    pf_image_view v = {px, 4, 4, 4, PF_GRAY8};
    assert_int_equal(pf_image_view_check(&v), PF_OK);
    assert_int_equal(pf_image_view_check(NULL), PF_ERR_NULL);
    pf_image_view bad = v;
    bad.data = NULL;
    assert_int_equal(pf_intensity(&bad, &out), PF_ERR_NULL);
    assert_null(out);
    bad = v;
    bad.width = 0;
    assert_int_equal(pf_intensity(&bad, &out), PF_ERR_SIZE);
    bad = v;
    bad.height = 0;
    assert_int_equal(pf_intensity(&bad, &out), PF_ERR_SIZE);
    bad = v;
    bad.format = PF_RGB8; /* stride 4 < 4 * 3 bytes */
    assert_int_equal(pf_intensity(&bad, &out), PF_ERR_SIZE);
    bad = v;
    bad.format = (enum pf_pixel_format)99;
    assert_int_equal(pf_intensity(&bad, &out), PF_ERR_FORMAT);
    bad = v;
    bad.width = SIZE_MAX / 2; /* width * pixel size overflows, or exceeds the side limit */
    bad.stride = SIZE_MAX;
    assert_int_equal(pf_intensity(&bad, &out), PF_ERR_SIZE);
    bad = v;
    bad.height = 1u << 15;
    bad.stride = SIZE_MAX / 1000; /* height * stride overflows */
    assert_int_equal(pf_intensity(&bad, &out), PF_ERR_SIZE);
    bad = v;
    bad.width = PF_IMAGE_MAX_SIDE + 1;
    bad.stride = PF_IMAGE_MAX_SIDE + 1;
    assert_int_equal(pf_intensity(&bad, &out), PF_ERR_SIZE);
    assert_int_equal(pf_intensity(&v, NULL), PF_ERR_NULL);
    assert_int_equal(pf_image_new(0, 5, &out), PF_ERR_SIZE);
    assert_int_equal(pf_image_new(5, PF_IMAGE_MAX_SIDE + 1, &out), PF_ERR_SIZE);
    assert_null(out);
    pf_image_free(NULL);
}

static void test_bad_feature_params(void **state)
{
    (void)state;
    pf_feature_params p;
    pf_features *f = (pf_features *)&p;
    pf_feature_params_default(&p);
    p.patch_size = 50;
    assert_int_equal(pf_features_new(&p, &f), PF_ERR_ARG);
    assert_null(f);
    pf_feature_params_default(&p);
    p.blur_sigma = NAN;
    assert_int_equal(pf_features_new(&p, &f), PF_ERR_ARG);
    p.blur_sigma = -1;
    assert_int_equal(pf_features_new(&p, &f), PF_ERR_ARG);
    p.blur_sigma = 9; /* the blur alone fills the patch */
    assert_int_equal(pf_features_new(&p, &f), PF_ERR_ARG);
    pf_feature_params_default(&p);
    p.n_bands = 20; /* more bands than radii */
    assert_int_equal(pf_features_new(&p, &f), PF_ERR_ARG);
    pf_feature_params_default(&p);
    p.n_directions = 0;
    assert_int_equal(pf_features_new(&p, &f), PF_ERR_ARG);
    pf_feature_params_default(&p);
    p.kind = (enum pf_feature_kind)7;
    assert_int_equal(pf_features_new(&p, &f), PF_ERR_ARG);
    assert_int_equal(pf_features_new(NULL, &f), PF_ERR_NULL);
    assert_int_equal(pf_features_new(&p, NULL), PF_ERR_NULL);
}

static void test_bad_feature_calls_write_nothing(void **state)
{
    (void)state;
    pf_features *f = bank_of(PF_FEAT_ORIENTED);
    const size_t dim = pf_features_dim(f);
    float *out = malloc(dim * 4 * sizeof(float));
    for (size_t j = 0; j < dim * 4; j++)
        out[j] = SENTINEL;
    pf_image *small = random_image(50, 80), *im = random_image(60, 60);
    pf_feature_map *map = (pf_feature_map *)out;
    /* A patch larger than the image. */
    assert_int_equal(pf_feature_map_new(f, small, &map), PF_ERR_SIZE);
    assert_null(map);
    assert_int_equal(pf_features_reference(f, small, 1, 1, out, dim), PF_ERR_SIZE);
    assert_int_equal(pf_features_reference(f, NULL, 1, 1, out, dim), PF_ERR_NULL);
    assert_int_equal(pf_features_reference(f, im, 60, 1, out, dim), PF_ERR_ARG);
    assert_int_equal(pf_features_reference(f, im, 1, 1, out, dim - 1), PF_ERR_SIZE);
    assert_int_equal(pf_feature_map_new(f, im, &map), PF_OK);
    assert_int_equal(pf_feature_map_at(map, 0, 60, out, dim), PF_ERR_ARG);
    assert_int_equal(pf_feature_map_at(map, 0, 0, out, dim - 1), PF_ERR_SIZE);
    assert_int_equal(pf_feature_map_rows(map, 0, 1, 1, out, 60 * dim - 1), PF_ERR_SIZE);
    assert_int_equal(pf_feature_map_rows(map, 5, 5, 1, out, dim * 4), PF_ERR_ARG);
    assert_int_equal(pf_feature_map_rows(map, 0, 61, 1, out, dim * 4), PF_ERR_ARG);
    assert_int_equal(pf_feature_map_rows(map, 0, 1, 0, out, dim * 4), PF_ERR_ARG);
    assert_int_equal(pf_feature_map_rows(NULL, 0, 1, 1, out, dim * 4), PF_ERR_NULL);
    assert_int_equal(pf_feature_map_rows(map, 0, 1, 1, NULL, dim * 4), PF_ERR_NULL);
    for (size_t j = 0; j < dim * 4; j++)
        assert_true(out[j] == SENTINEL);
    /* A huge step is fine: one pixel a row. */
    assert_int_equal(pf_feature_map_rows(map, 0, 1, SIZE_MAX, out, dim), PF_OK);
    assert_true(out[dim] == SENTINEL);
    pf_feature_map_free(map);
    pf_feature_map_free(NULL);
    pf_image_free(small);
    pf_image_free(im);
    free(out);
    pf_features_free(f);
}

static void test_status_strings(void **state)
{
    (void)state;
    for (int s = 0; s <= PF_STATUS_COUNT_ + 3; s++) {
        const char *text = pf_status_str((enum pf_status)s);
        assert_non_null(text);
        assert_true(strlen(text) > 3);
    }
    assert_string_equal(pf_status_str(PF_OK), "success");
    assert_string_equal(pf_version(), PF_VERSION_STRING);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_default_dimension_is_277),
        cmocka_unit_test(test_masks_are_normalised_and_inside_patch),
        cmocka_unit_test(test_ray_masks_point_their_way),
        cmocka_unit_test(test_fast_equals_reference_random),
        cmocka_unit_test(test_fast_equals_reference_corners_and_borders),
        cmocka_unit_test(test_fast_equals_reference_other_banks),
        cmocka_unit_test(test_rows_every_stride),
        cmocka_unit_test(test_rows_split_planes),
        cmocka_unit_test(test_unit_length_and_flat_patches),
        cmocka_unit_test(test_scaling_the_image_changes_nothing),
        cmocka_unit_test(test_oriented_masks_see_edge_direction),
        cmocka_unit_test(test_intensity_formats_and_stride),
        cmocka_unit_test(test_gradient_operator),
        cmocka_unit_test(test_resize),
        cmocka_unit_test(test_bad_views),
        cmocka_unit_test(test_bad_feature_params),
        cmocka_unit_test(test_bad_feature_calls_write_nothing),
        cmocka_unit_test(test_status_strings),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
