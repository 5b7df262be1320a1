/* The heatmap stage: margins agree with per-pixel SVM predictions in both modes, the cascade,
 * and candidates (peaks, suppression, sub-pixel refinement, order). */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>
#include <libsvm/svm.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "partfit.h"

static uint64_t rng_state = 7;
static double urand(void)
{
    uint64_t z = (rng_state += 0x9e3779b97f4a7c15ull);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return (double)((z ^ (z >> 31)) >> 11) / 9007199254740992.0;
}

/* Bright squares on a noisy background: their corners are the "parts". */
static pf_image *squares_image(size_t w, size_t h, size_t n, double *corners)
{
    pf_image *im;
    assert_int_equal(pf_image_new(w, h, &im), PF_OK);
    for (size_t i = 0; i < w * h; i++)
        im->data[i] = (float)(0.2 + 0.05 * urand());
    for (size_t s = 0; s < n; s++) {
        size_t x0 = 20 + (size_t)(urand() * (double)(w - 60)), y0 = 20 + (size_t)(urand() * (double)(h - 60));
        for (size_t y = y0; y < y0 + 24; y++)
            for (size_t x = x0; x < x0 + 24; x++)
                im->data[y * w + x] += 0.5f;
        corners[2 * s] = (double)x0;
        corners[2 * s + 1] = (double)y0;
    }
    return im;
}

static void quiet(const char *text)
{
    (void)text;
}

/* A small two-class RBF model (part label 1) trained with libsvm on descriptors of square
 * corners and of other pixels; saved to text and loaded back with partfit. kernel: RBF or
 * linear. */
static pf_svm_model *train_model(pf_features *f, int kernel, double c)
{
    const size_t dim = pf_features_dim(f), w = 160, h = 120;
    double corners[8];
    pf_image *im = squares_image(w, h, 4, corners);
    pf_feature_map *map;
    assert_int_equal(pf_feature_map_new(f, im, &map), PF_OK);
    enum { N = 120 };
    struct svm_problem prob;
    prob.l = N;
    prob.y = malloc(N * sizeof(double));
    prob.x = malloc(N * sizeof(struct svm_node *));
    struct svm_node *nodes = malloc(N * (dim + 1) * sizeof(struct svm_node));
    float *d = malloc(dim * sizeof(float));
    for (int i = 0; i < N; i++) {
        size_t x, y;
        if (i % 3 == 0) { /* a corner, give or take a pixel */
            x = (size_t)corners[2 * (i / 3 % 4)] + (size_t)(urand() * 2);
            y = (size_t)corners[2 * (i / 3 % 4) + 1] + (size_t)(urand() * 2);
        } else {
            x = (size_t)(urand() * (double)w);
            y = (size_t)(urand() * (double)h);
        }
        pf_feature_map_at(map, x, y, d, dim);
        prob.y[i] = i % 3 == 0 ? 1 : -1;
        prob.x[i] = nodes + (size_t)i * (dim + 1);
        for (size_t j = 0; j < dim; j++) {
            prob.x[i][j].index = (int)j + 1;
            prob.x[i][j].value = d[j];
        }
        prob.x[i][dim].index = -1;
    }
    struct svm_parameter param = {0};
    param.svm_type = C_SVC;
    param.kernel_type = kernel;
    param.gamma = 2;
    param.C = c;
    param.cache_size = 50;
    param.eps = 1e-3;
    param.shrinking = 1;
    svm_set_print_string_function(quiet);
    struct svm_model *model = svm_train(&prob, &param);
    char path[] = "/tmp/pf_test_heatmap_XXXXXX";
    int fd = mkstemp(path);
    assert_true(fd >= 0);
    assert_int_equal(svm_save_model(path, model), 0);
    pf_svm_model *out;
    assert_int_equal(pf_svm_load_file(path, &out), PF_OK);
    remove(path);
    svm_free_and_destroy_model(&model);
    free(nodes);
    free(prob.x);
    free(prob.y);
    free(d);
    pf_feature_map_free(map);
    pf_image_free(im);
    return out;
}

static pf_features *default_bank(void)
{
    pf_feature_params p;
    pf_feature_params_default(&p);
    pf_features *f;
    assert_int_equal(pf_features_new(&p, &f), PF_OK);
    return f;
}

static void test_heatmap_matches_per_pixel_predictions(void **state)
{
    (void)state;
    pf_features *f = default_bank();
    pf_svm_model *m = train_model(f, RBF, 10);
    const size_t dim = pf_features_dim(f), w = 90, h = 70;
    double corners[4];
    pf_image *im = squares_image(w, h, 2, corners);
    pf_heatmap_params hp;
    pf_heatmap_params_default(&hp);
    pf_image *fast, *exact;
    hp.step = 3; /* exact mode is slow: a grid keeps the test short */
    assert_int_equal(pf_heatmap(f, m, im, &hp, &fast, NULL), PF_OK);
    hp.exact = 1;
    assert_int_equal(pf_heatmap(f, m, im, &hp, &exact, NULL), PF_OK);
    assert_int_equal(exact->width, 30);
    assert_int_equal(exact->height, 24);

    pf_svm_info info;
    pf_svm_get_info(m, &info);
    int sign = info.labels[0] == 1 ? 1 : -1;
    pf_feature_map *map;
    pf_feature_map_new(f, im, &map);
    float *d = malloc(dim * sizeof(float));
    double *dd = malloc(dim * sizeof(double));
    size_t disagree = 0;
    for (size_t y = 0; y < exact->height; y++)
        for (size_t x = 0; x < exact->width; x++) {
            pf_feature_map_at(map, 3 * x, 3 * y, d, dim);
            for (size_t j = 0; j < dim; j++)
                dd[j] = d[j];
            double dec;
            pf_svm_predict_values_dense(m, dd, dim, &dec, 1, NULL);
            /* Exact mode is the SVM's own value (rounded to float by the heatmap image). */
            assert_true(exact->data[y * exact->stride + x] == (float)(sign * dec));
            double e = exact->data[y * exact->stride + x], q = fast->data[y * fast->stride + x];
            assert_true(fabs(e - q) < 1e-3 * (1 + fabs(e)));
            disagree += (e > 0) != (q > 0);
        }
    assert_true(disagree <= 1);
    free(d);
    free(dd);
    pf_feature_map_free(map);
    pf_image_free(fast);
    pf_image_free(exact);
    pf_image_free(im);
    pf_svm_free(m);
    pf_features_free(f);
}

static void test_cascade(void **state)
{
    (void)state;
    pf_features *f = default_bank();
    pf_svm_model *m = train_model(f, RBF, 10), *lin = train_model(f, LINEAR, 1);
    double corners[6];
    pf_image *im = squares_image(120, 100, 3, corners);
    pf_heatmap_params hp;
    pf_heatmap_params_default(&hp);
    pf_image *full, *cascade;
    pf_heatmap_stats st;
    assert_int_equal(pf_heatmap(f, m, im, &hp, &full, &st), PF_OK);
    assert_int_equal(st.full_evaluated, 120 * 100);

    /* A threshold no pixel fails: the cascade is the full heatmap. */
    hp.prefilter = lin;
    hp.prefilter_threshold = -1e30;
    assert_int_equal(pf_heatmap(f, m, im, &hp, &cascade, &st), PF_OK);
    assert_memory_equal(full->data, cascade->data, 120 * 100 * sizeof(float));
    pf_image_free(cascade);

    /* A real threshold: fewer pixels scored, those that were equal the full heatmap's, the
     * rest hold the lowest scored margin. */
    hp.prefilter_threshold = 0;
    assert_int_equal(pf_heatmap(f, m, im, &hp, &cascade, &st), PF_OK);
    assert_true(st.full_evaluated < st.pixels);
    float lowest = INFINITY, filler = NAN;
    size_t same = 0;
    for (size_t i = 0; i < 120 * 100; i++) {
        if (cascade->data[i] == full->data[i]) {
            same++;
            lowest = fminf(lowest, cascade->data[i]);
        } else if (isnan(filler)) {
            filler = cascade->data[i];
        } else {
            assert_true(cascade->data[i] == filler); /* one filler value */
        }
    }
    assert_true(same >= st.full_evaluated);
    assert_true(same < 120 * 100);
    assert_true(filler <= lowest);
    pf_image_free(cascade);

    /* An RBF prefilter works too: the model as its own prefilter, with the threshold at 0,
     * scores exactly the pixels the full heatmap puts above 0, and those agree. */
    hp.prefilter = m;
    hp.prefilter_threshold = 0;
    assert_int_equal(pf_heatmap(f, m, im, &hp, &cascade, &st), PF_OK);
    size_t above = 0;
    for (size_t i = 0; i < 120 * 100; i++)
        if (full->data[i] > 0) {
            above++;
            assert_true(cascade->data[i] == full->data[i]);
        }
    assert_int_equal(st.full_evaluated, above);
    pf_image_free(cascade);
    /* The main model's labels must include the part label, and the prefilter's too. */
    hp.part_label = -1;
    hp.prefilter = lin;
    assert_int_equal(pf_heatmap(f, m, im, &hp, &cascade, NULL), PF_OK); /* both have -1 */
    pf_image_free(cascade);
    hp.prefilter = NULL;
    hp.part_label = 7;
    assert_int_equal(pf_heatmap(f, m, im, &hp, &cascade, NULL), PF_ERR_MISMATCH);
    pf_image_free(full);
    pf_image_free(im);
    pf_svm_free(m);
    pf_svm_free(lin);
    pf_features_free(f);
}

static void test_heatmap_bad_input(void **state)
{
    (void)state;
    pf_features *f = default_bank();
    pf_svm_model *m = train_model(f, RBF, 10);
    pf_heatmap_params hp;
    pf_heatmap_params_default(&hp);
    pf_image *small, *out = (pf_image *)&hp;
    pf_image_new(30, 30, &small);
    assert_int_equal(pf_heatmap(f, m, small, &hp, &out, NULL), PF_ERR_SIZE);
    assert_null(out);
    assert_int_equal(pf_heatmap(NULL, m, small, &hp, &out, NULL), PF_ERR_NULL);
    assert_int_equal(pf_heatmap(f, NULL, small, &hp, &out, NULL), PF_ERR_NULL);
    assert_int_equal(pf_heatmap(f, m, small, &hp, NULL, NULL), PF_ERR_NULL);
    hp.step = 0;
    assert_int_equal(pf_heatmap(f, m, small, &hp, &out, NULL), PF_ERR_ARG);
    pf_heatmap_params_default(&hp);
    hp.prefilter_threshold = NAN;
    assert_int_equal(pf_heatmap(f, m, small, &hp, &out, NULL), PF_ERR_ARG);

    /* A bank with fewer dimensions than the model expects. */
    pf_feature_params p;
    pf_feature_params_default(&p);
    p.n_rings = 0;
    pf_features *f2;
    pf_features_new(&p, &f2);
    pf_image *im;
    pf_image_new(60, 60, &im);
    pf_heatmap_params_default(&hp);
    assert_int_equal(pf_heatmap(f2, m, im, &hp, &out, NULL), PF_ERR_MISMATCH);
    pf_image_free(im);
    pf_image_free(small);
    pf_features_free(f2);
    pf_svm_free(m);
    pf_features_free(f);
}

/* ---- candidates ------------------------------------------------------------------------- */

static pf_image *blobs(size_t w, size_t h, const double *xy, const double *height, size_t n)
{
    pf_image *im;
    pf_image_new(w, h, &im);
    for (size_t y = 0; y < h; y++)
        for (size_t x = 0; x < w; x++) {
            double v = -1;
            for (size_t i = 0; i < n; i++) {
                double dx = x - xy[2 * i], dy = y - xy[2 * i + 1];
                v = fmax(v, height[i] - 0.05 * (dx * dx + dy * dy)); /* parabolic caps */
            }
            im->data[y * w + x] = (float)v;
        }
    return im;
}

static void test_candidates_peaks_order_and_subpixel(void **state)
{
    (void)state;
    const double xy[] = {10.3, 12.8, 40.0, 30.0, 70.6, 15.2, 46.0, 36.0};
    const double height[] = {2.0, 3.0, 1.0, 2.5};
    pf_image *im = blobs(90, 50, xy, height, 4);
    pf_candidate_params cp;
    pf_candidate_params_default(&cp);
    pf_candidate c[10];
    size_t n;
    assert_int_equal(pf_heatmap_candidates(im, &cp, c, 10, &n), PF_OK);
    assert_int_equal(n, 4);
    assert_true(c[0].confidence >= c[1].confidence && c[1].confidence >= c[2].confidence);
    assert_true(fabs(c[0].x - 40.0) < 1e-6 && fabs(c[0].y - 30.0) < 1e-6);
    /* Sub-pixel: a parabola's vertex is recovered exactly from three samples. */
    int found = 0;
    for (size_t i = 0; i < n; i++)
        if (fabs(c[i].x - 10.3) < 1e-4 && fabs(c[i].y - 12.8) < 1e-4)
            found++;
    assert_int_equal(found, 1);
    for (size_t i = 0; i < n; i++)
        assert_int_equal(c[i].type, -1);

    /* Suppression: with min_distance 9 the weaker of the two peaks 8.5 px apart goes. */
    cp.min_distance = 9;
    assert_int_equal(pf_heatmap_candidates(im, &cp, c, 10, &n), PF_OK);
    assert_int_equal(n, 3);
    /* Threshold and K. */
    cp.threshold = 2.2;
    assert_int_equal(pf_heatmap_candidates(im, &cp, c, 10, &n), PF_OK);
    assert_int_equal(n, 1);
    cp.threshold = 0;
    cp.max_candidates = 2;
    assert_int_equal(pf_heatmap_candidates(im, &cp, c, 10, &n), PF_OK);
    assert_int_equal(n, 2);
    /* The capacity limits too, and scale maps to image pixels. */
    cp.max_candidates = 50;
    cp.scale = 2;
    cp.subpixel = 0;
    assert_int_equal(pf_heatmap_candidates(im, &cp, c, 1, &n), PF_OK);
    assert_int_equal(n, 1);
    assert_true(c[0].x == 80.0 && c[0].y == 60.0);
    pf_image_free(im);
}

#define PI 3.14159265358979323846

/* An image of one or two wedges meeting at (cx, cy), edges at the given angles (radians),
 * anti-aliased by 4 x 4 supersampling: intensity 0.2 outside, 0.9 in the first wedge
 * (a0..a1) and 0.5 in the second (a1..a2, when a2 > a1). */
static pf_image *wedges(size_t w, size_t h, double cx, double cy, double a0, double a1, double a2)
{
    pf_image *im;
    pf_image_new(w, h, &im);
    for (size_t y = 0; y < h; y++)
        for (size_t x = 0; x < w; x++) {
            double sum = 0;
            for (int k = 0; k < 16; k++) {
                double px = x - 0.375 + 0.25 * (k % 4) - cx, py = y - 0.375 + 0.25 * (k / 4) - cy;
                double t = atan2(py, px);
                while (t < a0)
                    t += 2 * PI;
                sum += t < a1 ? 0.9 : t < a2 ? 0.5 : 0.2;
            }
            im->data[y * im->stride + x] = (float)(sum / 16);
        }
    return im;
}

static void test_candidates_refine(void **state)
{
    (void)state;
    const double cx = 30.3, cy = 24.7;
    struct { double a0, a1, a2; } kinds[] = {
        {0.2, 1.5, 0},         /* an L: a right-ish angle */
        {-0.3, 0.9, 0},        /* a sharp one */
        {0.1, 2.2, 4.0},       /* a Y: three regions */
    };
    for (size_t k = 0; k < sizeof kinds / sizeof *kinds; k++) {
        pf_image *im = wedges(64, 52, cx, cy, kinds[k].a0, kinds[k].a1, kinds[k].a2), *gx, *gy;
        assert_int_equal(pf_gradient(im, &gx, &gy), PF_OK);
        /* Off by up to 2.5 pixels, as the heatmap's peaks are. */
        pf_candidate c[4] = {{cx + 2, cy - 1.5, 1.0, 3}, {cx - 1.2, cy + 2.1, 0.5, -1},
                             {cx + 0.4, cy + 0.3, 0.1, -1}, {cx - 2.5, cy, 0, -1}};
        assert_int_equal(pf_candidates_refine(gx, gy, 4, 3, c, 4), PF_OK);
        for (int i = 0; i < 4; i++)
            assert_true(hypot(c[i].x - cx, c[i].y - cy) < 0.35);
        assert_true(c[0].confidence == 1.0 && c[0].type == 3); /* only the position moves */
        pf_image_free(im);
        pf_image_free(gx);
        pf_image_free(gy);
    }
    /* A straight edge or a flat patch holds no corner: candidates stay put. */
    pf_image *edge = wedges(40, 40, 20, 20, 0, PI, 0), *gx, *gy;
    assert_int_equal(pf_gradient(edge, &gx, &gy), PF_OK);
    pf_candidate c[2] = {{20.5, 20.2, 0, -1}, {5.0, 5.0, 0, -1}}, keep[2];
    memcpy(keep, c, sizeof c);
    assert_int_equal(pf_candidates_refine(gx, gy, 4, 3, c, 2), PF_OK);
    assert_memory_equal(c, keep, sizeof c);
    /* Bad input changes nothing. */
    assert_int_equal(pf_candidates_refine(NULL, gy, 4, 3, c, 2), PF_ERR_NULL);
    assert_int_equal(pf_candidates_refine(gx, gy, 4, 3, NULL, 2), PF_ERR_NULL);
    assert_int_equal(pf_candidates_refine(gx, gy, 4, 3, NULL, 0), PF_OK); /* nothing to move */
    assert_int_equal(pf_candidates_refine(gx, gy, 0.5, 3, c, 2), PF_ERR_ARG);
    assert_int_equal(pf_candidates_refine(gx, gy, 65, 3, c, 2), PF_ERR_ARG);
    assert_int_equal(pf_candidates_refine(gx, gy, NAN, 3, c, 2), PF_ERR_ARG);
    pf_candidate bad[2] = {{20.5, 20.2, 0, -1}, {NAN, 5, 0, -1}};
    assert_int_equal(pf_candidates_refine(gx, gy, 4, 3, bad, 2), PF_ERR_ARG);
    assert_true(bad[0].x == 20.5 && bad[0].y == 20.2); /* checked before any moves */
    pf_image *small;
    pf_image_new(10, 40, &small);
    assert_int_equal(pf_candidates_refine(gx, small, 4, 3, c, 2), PF_ERR_ARG);
    assert_memory_equal(c, keep, sizeof c);
    pf_image_free(small);
    pf_image_free(edge);
    pf_image_free(gx);
    pf_image_free(gy);
}

static void test_candidates_plateaus_and_ties(void **state)
{
    (void)state;
    pf_image *im;
    pf_image_new(20, 10, &im);
    for (size_t i = 0; i < 200; i++)
        im->data[i] = -1;
    /* A 2x2 plateau gives one peak; two equal isolated peaks come out in scan order. */
    im->data[3 * 20 + 4] = im->data[3 * 20 + 5] = im->data[4 * 20 + 4] = im->data[4 * 20 + 5] = 1;
    im->data[8 * 20 + 15] = 1;
    im->data[1 * 20 + 15] = 1;
    pf_candidate_params cp;
    pf_candidate_params_default(&cp);
    cp.subpixel = 0;
    cp.min_distance = 0;
    pf_candidate c[10];
    size_t n;
    assert_int_equal(pf_heatmap_candidates(im, &cp, c, 10, &n), PF_OK);
    assert_int_equal(n, 3);
    assert_true(c[0].y == 1 && c[0].x == 15);
    assert_true(c[1].y == 3 && c[1].x == 4);
    assert_true(c[2].y == 8 && c[2].x == 15);
    /* Bad input. */
    assert_int_equal(pf_heatmap_candidates(NULL, &cp, c, 10, &n), PF_ERR_NULL);
    assert_int_equal(pf_heatmap_candidates(im, &cp, NULL, 10, &n), PF_ERR_NULL);
    assert_int_equal(pf_heatmap_candidates(im, &cp, NULL, 0, &n), PF_OK);
    assert_int_equal(n, 0);
    cp.min_distance = NAN;
    assert_int_equal(pf_heatmap_candidates(im, &cp, c, 10, &n), PF_ERR_ARG);
    pf_candidate_params_default(&cp);
    cp.scale = 0;
    assert_int_equal(pf_heatmap_candidates(im, &cp, c, 10, &n), PF_ERR_ARG);
    pf_image_free(im);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_heatmap_matches_per_pixel_predictions),
        cmocka_unit_test(test_cascade),
        cmocka_unit_test(test_heatmap_bad_input),
        cmocka_unit_test(test_candidates_peaks_order_and_subpixel),
        cmocka_unit_test(test_candidates_plateaus_and_ties),
        cmocka_unit_test(test_candidates_refine),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
