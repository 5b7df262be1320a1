/* The detector: bundles (round trip, hostile files), detection on rendered scenes with the
 * shipped default model, sharing one detector between threads, bad input. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>
#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "partfit.h"
#include "svm.h" /* the SVMs' q16 variant */

#define TEST_RNG_SEED 0x6a09e667f3bcc909ull
#include "rand.h"

#define DEFAULT_MODEL "models/cube.pfd"

static char *read_all(const char *path, size_t *size)
{
    FILE *f = fopen(path, "rb");
    if (!f)
        return NULL;
    fseek(f, 0, SEEK_END);
    long n = ftell(f);
    fseek(f, 0, SEEK_SET);
    char *buf = malloc((size_t)n + 1);
    if (buf && fread(buf, 1, (size_t)n, f) != (size_t)n) {
        free(buf);
        buf = NULL;
    }
    fclose(f);
    *size = (size_t)n;
    return buf;
}

static pf_detector *load_default(void)
{
    pf_detector *d;
    assert_int_equal(pf_detector_load_file(DEFAULT_MODEL, &d), PF_OK);
    return d;
}

/* A rendered scene (pf_synth's defaults at this size) as RGB pixels, which the caller frees,
 * and a view of them. */
static uint8_t *rendered_scene(uint64_t seed, size_t width, size_t height, pf_image_view *view)
{
    pf_synth_params sp;
    pf_synth_params_default(&sp);
    sp.width = width;
    sp.height = height;
    uint8_t *px = malloc(width * height * 3);
    assert_non_null(px);
    pf_synth_truth truth;
    assert_int_equal(pf_synth_render(&sp, seed, PF_RGB8, px, width * 3, &truth), PF_OK);
    *view = (pf_image_view){px, width, height, width * 3, PF_RGB8};
    return px;
}

/* ---- bundles ---------------------------------------------------------------------------- */

static void test_bundle_round_trip(void **state)
{
    (void)state;
    size_t size;
    char *text = read_all(DEFAULT_MODEL, &size);
    assert_non_null(text);
    pf_detector *d;
    assert_int_equal(pf_detector_load_buffer(text, size, &d), PF_OK);
    /* Saving gives back the same bytes, through a buffer and through a file. */
    size_t need, written;
    assert_int_equal(pf_detector_save_size(d, &need), PF_OK);
    assert_int_equal(need, size);
    char *again = malloc(need);
    assert_int_equal(pf_detector_save_buffer(d, again, need - 1, &written), PF_ERR_SIZE);
    assert_int_equal(pf_detector_save_buffer(d, again, need, &written), PF_OK);
    assert_int_equal(written, size);
    assert_memory_equal(again, text, size);
    /* Rebuilt from its parts, it is the same detector. */
    pf_detector_desc desc;
    assert_int_equal(pf_detector_describe(d, &desc), PF_OK);
    assert_int_equal(desc.features.patch_size, 51);
    assert_true(desc.n_shapes >= 1);
    pf_detector *copy;
    assert_int_equal(pf_detector_new(&desc, &copy), PF_OK);
    assert_int_equal(pf_detector_save_buffer(copy, again, need, &written), PF_OK);
    assert_memory_equal(again, text, size);
    pf_detector_free(copy);
    free(again);
    pf_detector_free(d);
    pf_detector_free(NULL);
    free(text);
}

static void test_hostile_bundles(void **state)
{
    (void)state;
    size_t size;
    char *text = read_all(DEFAULT_MODEL, &size);
    assert_non_null(text);
    pf_detector *d = (pf_detector *)text;
    /* Every truncation fails cleanly (sampled: the file is large). */
    for (size_t cut = 0; cut < size; cut += 1 + cut / 7) {
        enum pf_status st = pf_detector_load_buffer(text, cut, &d);
        assert_int_not_equal(st, PF_OK);
        assert_null(d);
    }
    char *bad = malloc(size + 64);
    /* Not a bundle at all. */
    assert_int_equal(pf_detector_load_buffer("hello\n", 6, &d), PF_ERR_FORMAT);
    /* A section longer than the file, a negative and a non-integer count. */
    const char *sec = strstr(text, "section corner_svm ");
    assert_non_null(sec);
    size_t at = (size_t)(sec - text) + strlen("section corner_svm ");
    const char *counts[] = {"99999999999", "-5", "12.5", "1e400", "nan"};
    for (size_t k = 0; k < sizeof counts / sizeof counts[0]; k++) {
        size_t end = at;
        while (text[end] != '\n')
            end++;
        size_t n = 0;
        memcpy(bad, text, at);
        n = at;
        memcpy(bad + n, counts[k], strlen(counts[k]));
        n += strlen(counts[k]);
        memcpy(bad + n, text + end, size - end);
        n += size - end;
        assert_int_equal(pf_detector_load_buffer(bad, n, &d), PF_ERR_PARSE);
    }
    /* Feature parameters the SVM was not trained with: 20 directions give 127 dimensions. */
    const char *feat = strstr(text, "features ");
    assert_non_null(feat);
    size_t fa = (size_t)(feat - text), fe = fa;
    while (text[fe] != '\n')
        fe++;
    const char *other = "features 51 20 6 7 2 oriented";
    memcpy(bad, text, fa);
    memcpy(bad + fa, other, strlen(other));
    memcpy(bad + fa + strlen(other), text + fe, size - fe);
    assert_int_equal(pf_detector_load_buffer(bad, fa + strlen(other) + size - fe, &d), PF_ERR_MISMATCH);
    /* Garbage after the end, a byte flipped in the SVM's text. */
    memcpy(bad, text, size);
    memcpy(bad + size, "junk\n", 5);
    assert_int_equal(pf_detector_load_buffer(bad, size + 5, &d), PF_ERR_PARSE);
    memcpy(bad, text, size);
    char *sv = strstr(bad, "SV\n");
    assert_non_null(sv);
    sv[4] = 'x';
    assert_int_not_equal(pf_detector_load_buffer(bad, size, &d), PF_OK);
    assert_int_equal(pf_detector_load_buffer(NULL, 5, &d), PF_ERR_NULL);
    assert_int_equal(pf_detector_load_buffer(text, size, NULL), PF_ERR_NULL);
    assert_int_equal(pf_detector_load_file("/nonexistent/cube.pfd", &d), PF_ERR_IO);
    assert_int_equal(pf_detector_load_file("/tmp", &d), PF_ERR_IO); /* a directory */
    /* The fuzzer's find: a corner SVM using feature 0, which no descriptor has, loaded and
     * failed only at detection; it is refused when the bundle loads. */
    d = (pf_detector *)text;
    assert_int_equal(pf_detector_load_file("tests/data/bundle/fuzz-feature0.pfd", &d), PF_ERR_MISMATCH);
    assert_null(d);
    assert_int_equal(pf_detector_load_file("tests/fuzz/seeds/bundle/tiny.pfd", &d), PF_OK);
    pf_detector_free(d);
    assert_int_equal(pf_detector_load_file("tests/fuzz/seeds/bundle/tiny-rerank.pfd", &d), PF_OK);
    pf_detector_desc rd;
    pf_detector_describe(d, &rd);
    assert_non_null(rd.reranker);
    assert_int_equal(rd.rerank_pool, 8);
    pf_detector_free(d);
    free(bad);
    free(text);
}

/* ---- detection -------------------------------------------------------------------------- */

/* Mean distance of a detection's points to a truth object's corners, in pixels, under the best
 * of the rotations of the outline by two (the cube's 3-fold symmetry). */
static double corner_error(const pf_object *o, const pf_synth_object *t)
{
    double best = INFINITY;
    for (int r = 0; r < 6; r += 2) {
        double sum = 0;
        for (int j = 0; j < 7; j++) {
            int k = j == 0 ? 0 : 1 + (j - 1 + r) % 6;
            sum += hypot(o->points[j][0] - t->corners[k][0], o->points[j][1] - t->corners[k][1]);
        }
        best = fmin(best, sum / 7);
    }
    return best;
}

/* Every object a detection reports is a whole, scored, plausible one: finite points near the
 * image, at least dim + 1 observed, scores adding up, best first. */
static void check_objects(const pf_detections *r, size_t width, size_t height)
{
    for (size_t i = 0; i < r->n_objects; i++) {
        const pf_object *o = &r->objects[i];
        assert_int_equal(o->n_points, 7);
        assert_string_equal(o->model, "cube");
        size_t observed = 0;
        for (size_t j = 0; j < o->n_points; j++) {
            observed += o->observed[j];
            assert_true(isfinite(o->points[j][0]) && isfinite(o->points[j][1]));
            assert_true(o->points[j][0] > -0.5 * (double)width && o->points[j][0] < 1.5 * (double)width);
            assert_true(o->points[j][1] > -0.5 * (double)height && o->points[j][1] < 1.5 * (double)height);
        }
        assert_true(observed >= 4);
        assert_true(fabs(o->score - (o->shape_score + o->confidence)) < 1e-9 * (1 + fabs(o->score)));
        if (i > 0)
            assert_true(o->score <= r->objects[i - 1].score);
    }
}

/* Scenes of one whole box, rendered plainly: flat faces, no clutter, noise or blur. */
static void plain_single_cube(pf_synth_params *sp, size_t width, size_t height, double min_size)
{
    pf_synth_params_default(sp);
    sp->width = width;
    sp->height = height;
    sp->max_cubes = 1;
    sp->p_cut = 0;
    sp->p_empty = 0;
    sp->p_impossible = 0;
    sp->min_size = min_size;
    sp->effects = 0;
}

/* Cubes rendered plainly (flat faces, no clutter, noise or blur) are found where they are.
 * A regression bar, below what is measured (6 of these 12 scenes, 10 of 24 others at this
 * writing; the README's "End-to-end detection" gives the full-effect figures, which are far
 * lower): a detector whose levels, coordinates or search break finds none. */
static void test_detects_rendered_cubes(void **state)
{
    (void)state;
    pf_detector *d = load_default();
    pf_synth_params sp;
    plain_single_cube(&sp, 320, 240, 0.35);
    uint8_t *px = malloc(320 * 240 * 4);
    int found = 0, scenes = 0;
    /* Refining the corners moves what was found, never what is found. */
    pf_detect_options unrefined;
    pf_detect_options_default(&unrefined);
    unrefined.refine_radius = 0;
    double error = 0, error_unrefined = 0;
    for (uint64_t seed = 77000; seed < 77012; seed++) {
        pf_synth_truth truth;
        assert_int_equal(pf_synth_render(&sp, seed, PF_RGBA8, px, 320 * 4, &truth), PF_OK);
        pf_image_view v = {px, 320, 240, 320 * 4, PF_RGBA8};
        pf_detections *r, *r0;
        assert_int_equal(pf_detect(d, &v, NULL, &r), PF_OK);
        assert_int_equal(pf_detect(d, &v, &unrefined, &r0), PF_OK);
        scenes++;
        if (r->n_objects > 0 && corner_error(&r->objects[0], &truth.objects[0]) < 0.1 * truth.objects[0].size)
            found++;
        check_objects(r, 320, 240);
        assert_true(r->timing.total_ms >= r->timing.search_ms);
        assert_int_equal(r->n_objects, r0->n_objects);
        for (size_t k = 0; k < r->n_objects; k++) {
            assert_true(r->objects[k].score == r0->objects[k].score);
            assert_memory_equal(r->objects[k].observed, r0->objects[k].observed, 7);
        }
        if (r->n_objects > 0) {
            error += corner_error(&r->objects[0], &truth.objects[0]);
            error_unrefined += corner_error(&r0->objects[0], &truth.objects[0]);
            /* The heatmap kept is the best reported object's level's. */
            pf_detect_options keep;
            pf_detect_options_default(&keep);
            keep.keep_heatmap = 1;
            pf_detections *rk;
            assert_int_equal(pf_detect(d, &v, &keep, &rk), PF_OK);
            assert_int_equal(rk->n_objects, r->n_objects);
            assert_non_null(rk->heatmap);
            assert_true(rk->heatmap_scale == rk->objects[0].level_scale);
            pf_detections_free(rk);
        }
        pf_detections_free(r);
        pf_detections_free(r0);
    }
    print_message("rendered plain cubes found: %d of %d; mean corner error %.2f px refined, %.2f not\n",
                  found, scenes, error / scenes, error_unrefined / scenes);
    assert_true(found >= scenes / 3);
    assert_true(error < error_unrefined);
    free(px);
    pf_detector_free(d);
}

/* The best object's score on a 240 x 180 picture, every object checked: each reported one
 * rigid enough. */
static double best_score(const pf_detector *d, const pf_image_view *v, const pf_detect_options *o)
{
    pf_detections *r;
    assert_int_equal(pf_detect(d, v, o, &r), PF_OK);
    check_objects(r, 240, 180);
    for (size_t k = 0; k < r->n_objects; k++)
        assert_true(r->objects[k].rigidity >= o->min_rigidity && r->objects[k].rigidity <= 1);
    double best = r->n_objects ? r->objects[0].score : -INFINITY;
    pf_detections_free(r);
    return best;
}

/* A tighter rigidity or edge-support bar only removes assignments from the search, so the best
 * object's score can only fall as the bar rises, and extra candidates only add some, so it can
 * only rise with them; values out of range are refused. (With the search's rigidity bar below
 * the reported one, a fit between the two claims its corners and is dropped, and a wider search
 * may find such a fit where it found a cube before: the sweeps that widen the search set both
 * bars alike.) */
static void test_level_test_options(void **state)
{
    (void)state;
    pf_detector *d = load_default();
    pf_synth_params sp;
    plain_single_cube(&sp, 240, 180, 0.4);
    uint8_t *px = malloc(240 * 180 * 4);
    pf_synth_truth truth;
    assert_int_equal(pf_synth_render(&sp, 77100, PF_RGBA8, px, 240 * 4, &truth), PF_OK);
    pf_image_view v = {px, 240, 180, 240 * 4, PF_RGBA8};
    pf_detect_options o;
    pf_detect_options_default(&o);
    assert_true(o.min_rigidity > 0 && o.min_rigidity < 1);
    o.max_candidates = 12;
    double best[3];
    const double bars[3] = {0, 0.7, 0.95};
    for (int k = 0; k < 3; k++) {
        o.min_rigidity = bars[k];
        best[k] = best_score(d, &v, &o);
    }
    /* The best object's score can only fall as the bar rises: fewer assignments compete. */
    assert_true(best[0] >= best[1] && best[1] >= best[2]);
    /* Extra candidates only widen each level's search (the same seeds, more ways to complete
     * one): the best object's score can only rise with them. */
    pf_detect_options_default(&o);
    o.search_rigidity = o.min_rigidity;
    o.max_candidates = 10;
    const size_t extras[3] = {0, 6, 18};
    double extra_best[3];
    for (int k = 0; k < 3; k++) {
        o.extra_candidates = extras[k];
        extra_best[k] = best_score(d, &v, &o);
    }
    print_message("      best score with 0, 6, 18 extra candidates: %.2f %.2f %.2f\n", extra_best[0],
                  extra_best[1], extra_best[2]);
    assert_true(extra_best[0] <= extra_best[1] && extra_best[1] <= extra_best[2]);
    /* Likewise the edge support: 0 (off), the default, all nine edges. */
    pf_detect_options_default(&o);
    assert_true(o.min_edge_support > 0 && o.min_edge_support < 1);
    o.search_rigidity = o.min_rigidity;
    o.max_candidates = 12;
    const double edge_bars[3] = {0, 0.6, 1};
    double edge_best[3];
    for (int k = 0; k < 3; k++) {
        o.min_edge_support = edge_bars[k];
        edge_best[k] = best_score(d, &v, &o);
    }
    assert_true(edge_best[0] >= edge_best[1] && edge_best[1] >= edge_best[2]);
    o.min_rigidity = 1.5;
    pf_detections *r = NULL;
    assert_int_equal(pf_detect(d, &v, &o, &r), PF_ERR_ARG);
    assert_null(r);
    o.min_rigidity = NAN;
    assert_int_equal(pf_detect(d, &v, &o, &r), PF_ERR_ARG);
    o.min_rigidity = 0.7;
    o.min_edge_support = -0.1;
    assert_int_equal(pf_detect(d, &v, &o, &r), PF_ERR_ARG);
    o.min_edge_support = NAN;
    assert_int_equal(pf_detect(d, &v, &o, &r), PF_ERR_ARG);
    pf_detect_options_default(&o);
    o.search_rigidity = 1.5;
    assert_int_equal(pf_detect(d, &v, &o, &r), PF_ERR_ARG);
    o.search_rigidity = NAN;
    assert_int_equal(pf_detect(d, &v, &o, &r), PF_ERR_ARG);
    pf_detect_options_default(&o);
    o.seed_members = 5;
    assert_int_equal(pf_detect(d, &v, &o, &r), PF_ERR_ARG);
    pf_detect_options_default(&o);
    o.threads = 0;
    assert_int_equal(pf_detect(d, &v, &o, &r), PF_ERR_ARG);
    o.threads = 65;
    assert_int_equal(pf_detect(d, &v, &o, &r), PF_ERR_ARG);
    pf_detect_options_default(&o);
    o.max_search_fits = NAN;
    assert_int_equal(pf_detect(d, &v, &o, &r), PF_ERR_ARG);
    o.max_search_fits = -1;
    assert_int_equal(pf_detect(d, &v, &o, &r), PF_ERR_ARG);
    free(px);
    pf_detector_free(d);
}

typedef struct {
    const pf_detector *d;
    const pf_image_view *view;
    pf_detections *result;
    enum pf_status status;
} job;

static void *run_job(void *arg)
{
    job *j = arg;
    for (int k = 0; k < 2; k++) {
        pf_detections_free(j->result);
        j->status = pf_detect(j->d, j->view, NULL, &j->result);
    }
    return NULL;
}

/* One detector, four threads at once: each gets what a lone call gets. */
static void test_threads_share_a_detector(void **state)
{
    (void)state;
    pf_detector *d = load_default();
    pf_image_view v;
    uint8_t *px = rendered_scene(4242, 256, 192, &v);
    pf_detections *alone;
    assert_int_equal(pf_detect(d, &v, NULL, &alone), PF_OK);
    job jobs[4];
    pthread_t threads[4];
    for (int t = 0; t < 4; t++) {
        jobs[t] = (job){d, &v, NULL, PF_ERR_ARG};
        assert_int_equal(pthread_create(&threads[t], NULL, run_job, &jobs[t]), 0);
    }
    for (int t = 0; t < 4; t++) {
        pthread_join(threads[t], NULL);
        assert_int_equal(jobs[t].status, PF_OK);
        assert_int_equal(jobs[t].result->n_objects, alone->n_objects);
        assert_int_equal(jobs[t].result->n_candidates, alone->n_candidates);
        for (size_t k = 0; k < alone->n_objects; k++)
            assert_memory_equal(jobs[t].result->objects[k].points, alone->objects[k].points,
                                sizeof alone->objects[k].points);
        pf_detections_free(jobs[t].result);
    }
    pf_detections_free(alone);
    free(px);
    pf_detector_free(d);
}

/* Levels on several threads: the same result as on one, field for field, heatmap included. */
static void test_levels_on_threads(void **state)
{
    (void)state;
    pf_detector *d = load_default();
    size_t found = 0;
    for (int scene = 0; scene < 2; scene++) {
        pf_image_view v;
        uint8_t *px = rendered_scene(scene == 0 ? 23 : 4242, 640, 480, &v);
        pf_detect_options o;
        pf_detect_options_default(&o);
        o.keep_heatmap = 1;
        pf_detections *one;
        assert_int_equal(pf_detect(d, &v, &o, &one), PF_OK);
        found += one->n_objects;
        for (size_t t = 2; t <= 5; t += 3) {
            o.threads = t;
            pf_detections *many;
            assert_int_equal(pf_detect(d, &v, &o, &many), PF_OK);
            assert_int_equal(many->n_levels, one->n_levels);
            assert_int_equal(many->n_objects, one->n_objects);
            assert_int_equal(many->n_candidates, one->n_candidates);
            if (one->n_objects > 0)
                assert_memory_equal(many->objects, one->objects, one->n_objects * sizeof *one->objects);
            for (size_t k = 0; k < one->n_candidates; k++) { /* by field: structs have padding */
                const pf_candidate *a = &many->candidates[k], *b = &one->candidates[k];
                assert_true(a->x == b->x && a->y == b->y && a->confidence == b->confidence &&
                            a->type == b->type);
            }
            assert_non_null(many->heatmap);
            assert_true(many->heatmap_scale == one->heatmap_scale);
            assert_int_equal(many->heatmap->width, one->heatmap->width);
            for (size_t y = 0; y < one->heatmap->height; y++)
                assert_memory_equal(many->heatmap->data + y * many->heatmap->stride,
                                    one->heatmap->data + y * one->heatmap->stride,
                                    one->heatmap->width * sizeof(float));
            pf_detections_free(many);
        }
        pf_detections_free(one);
        free(px);
    }
    assert_true(found >= 1); /* the demo scene's cube: the comparison covers objects */
    /* A work limit too small for a level's search: an error, and no result. */
    {
        pf_image_view v;
        uint8_t *px = rendered_scene(23, 640, 480, &v);
        pf_detect_options o;
        pf_detect_options_default(&o);
        o.max_search_fits = 10;
        o.threads = 2;
        pf_detections *r = (pf_detections *)1;
        assert_int_equal(pf_detect(d, &v, &o, &r), PF_ERR_LIMIT);
        assert_null(r);
        free(px);
    }
    pf_detector_free(d);
}

/* The detector with its SVMs in the q16 variant (16-bit dot products: WebAssembly's choice,
 * pf__svm_fast_for_ranking) finds what it finds in float: the same objects, points within
 * 0.5 px and scores within 0.01, on scenes with cubes. */
static void test_q16_detector(void **state)
{
    (void)state;
    const size_t q16 = pf__svm_fast_variant_named("q16");
    if (q16 == pf__svm_fast_variant_count()) {
        print_message("no q16 variant on this target, not tested\n");
        return;
    }
    pf_detector *d = load_default(), *dq = load_default();
    pf_detector_desc desc;
    assert_int_equal(pf_detector_describe(dq, &desc), PF_OK);
    /* the detector's own copies (describe hands them out const) */
    pf_svm_model *const own[] = {(pf_svm_model *)(uintptr_t)desc.corner_svm,
                                 (pf_svm_model *)(uintptr_t)desc.prefilter,
                                 (pf_svm_model *)(uintptr_t)desc.type_svm};
    for (size_t i = 0; i < sizeof own / sizeof own[0]; i++)
        if (own[i])
            assert_true(pf__svm_fast_set_variant(own[i], q16));
    size_t found = 0;
    double worst_point = 0, worst_score = 0;
    const uint64_t seeds[] = {23, 9, 13, 4242}; /* cubes found in float: 1, 2, 1, 0 */
    for (size_t k = 0; k < sizeof seeds / sizeof seeds[0]; k++) {
        pf_image_view v;
        uint8_t *px = rendered_scene(seeds[k], 640, 480, &v);
        pf_detections *a, *b;
        assert_int_equal(pf_detect(d, &v, NULL, &a), PF_OK);
        assert_int_equal(pf_detect(dq, &v, NULL, &b), PF_OK);
        assert_int_equal(b->n_objects, a->n_objects);
        for (size_t i = 0; i < a->n_objects; i++) {
            const pf_object *x = &a->objects[i], *y = &b->objects[i];
            assert_string_equal(y->model, x->model);
            assert_int_equal(y->n_points, x->n_points);
            assert_memory_equal(y->observed, x->observed, x->n_points);
            worst_score = fmax(worst_score, fabs(y->score - x->score));
            for (size_t j = 0; j < x->n_points; j++)
                worst_point = fmax(worst_point, hypot(y->points[j][0] - x->points[j][0],
                                                      y->points[j][1] - x->points[j][1]));
        }
        found += a->n_objects;
        pf_detections_free(a);
        pf_detections_free(b);
        free(px);
    }
    print_message("q16 against float: %zu objects, points within %.3g px, scores within %.3g\n",
                  found, worst_point, worst_score);
    assert_true(found >= 4);
    assert_true(worst_point <= 0.5);
    assert_true(worst_score <= 0.01);
    pf_detector_free(d);
    pf_detector_free(dq);
}

/* The default pyramid: levels for cubes of 0.5625, 0.35 and 0.22 of the shorter side; max_size
 * 0.9 puts one level on top and leaves the others as they were (their candidates, which come
 * level by level, coarsest first, are the same). */
static void test_pyramid_levels(void **state)
{
    (void)state;
    pf_detector *d = load_default();
    pf_image_view v;
    uint8_t *px = rendered_scene(78, 640, 480, &v);
    pf_detect_options o;
    pf_detect_options_default(&o);
    pf_detections *usual, *larger;
    assert_int_equal(pf_detect(d, &v, &o, &usual), PF_OK);
    assert_int_equal(usual->n_levels, 3);
    o.max_size = 0.9;
    assert_int_equal(pf_detect(d, &v, &o, &larger), PF_OK);
    assert_int_equal(larger->n_levels, 4);
    assert_true(usual->n_candidates > 0 && larger->n_candidates > usual->n_candidates);
    const pf_candidate *finer = larger->candidates + (larger->n_candidates - usual->n_candidates);
    for (size_t k = 0; k < usual->n_candidates; k++) {
        assert_true(finer[k].x == usual->candidates[k].x && finer[k].y == usual->candidates[k].y);
        assert_true(finer[k].confidence == usual->candidates[k].confidence);
    }
    assert_int_equal(usual->pyramid_levels, 3);
    assert_int_equal(larger->pyramid_levels, 4);
    /* One level at a time (a whole look spread over frames), on a scene with a cube: the same
     * level, its candidates in the same order, and every object the whole pyramid reports
     * found on one of them. */
    pf_detections_free(usual);
    free(px);
    px = rendered_scene(73, 640, 480, &v);
    o.max_size = 0.5625;
    assert_int_equal(pf_detect(d, &v, &o, &usual), PF_OK);
    assert_true(usual->n_objects > 0);
    size_t at = 0, objects_found = 0;
    for (size_t level = 1; level <= 4; level++) {
        o.level = level;
        pf_detections *one;
        assert_int_equal(pf_detect(d, &v, &o, &one), PF_OK);
        assert_int_equal(one->pyramid_levels, 3);
        assert_int_equal(one->n_levels, level <= 3 ? 1 : 0); /* beyond the last: none */
        assert_true(at + one->n_candidates <= usual->n_candidates);
        for (size_t k = 0; k < one->n_candidates; k++) {
            const pf_candidate *a = &one->candidates[k], *b = &usual->candidates[at + k];
            assert_true(a->x == b->x && a->y == b->y && a->confidence == b->confidence && a->type == b->type);
        }
        at += one->n_candidates;
        for (size_t i = 0; i < usual->n_objects; i++)
            for (size_t q = 0; q < one->n_objects; q++)
                if (one->objects[q].score == usual->objects[i].score &&
                    !memcmp(one->objects[q].points, usual->objects[i].points, sizeof one->objects[q].points))
                    objects_found++;
        if (level > 3)
            assert_true(one->n_objects == 0 && one->n_candidates == 0);
        pf_detections_free(one);
    }
    assert_int_equal(at, usual->n_candidates);
    assert_int_equal(objects_found, usual->n_objects);
    o.level = 1001;
    pf_detections *bad = (pf_detections *)(void *)&o;
    assert_int_equal(pf_detect(d, &v, &o, &bad), PF_ERR_ARG);
    assert_null(bad);
    pf_detections_free(usual);
    pf_detections_free(larger);
    free(px);
    pf_detector_free(d);
}

/* pf_detector_level_candidates() gives what pf_detect finds on a level: on an image that is
 * itself the one level (sizes chosen so), the same candidates; and bad arguments refused. */
static void test_level_candidates(void **state)
{
    (void)state;
    pf_detector *d = load_default();
    pf_image_view v;
    uint8_t *px = rendered_scene(77, 320, 240, &v);
    pf_detect_options o;
    pf_detect_options_default(&o);
    o.min_size = o.max_size = 80.0 / 240; /* one level, at scale 1 */
    pf_detections *r;
    assert_int_equal(pf_detect(d, &v, &o, &r), PF_OK);
    assert_int_equal(r->n_levels, 1);
    pf_image *gray, *heat = NULL;
    assert_int_equal(pf_intensity(&v, &gray), PF_OK);
    size_t n = o.max_candidates + o.extra_candidates, got = 99;
    pf_candidate c[64];
    assert_int_equal(pf_detector_level_candidates(d, gray, &o, n, c, &got, &heat), PF_OK);
    assert_true(got > 0 && got <= n);
    assert_int_equal(got, r->n_candidates);
    for (size_t k = 0; k < got; k++) {
        assert_true(fabs(c[k].x - r->candidates[k].x) < 1e-9 && fabs(c[k].y - r->candidates[k].y) < 1e-9);
        assert_true(c[k].confidence == r->candidates[k].confidence);
        assert_true(c[k].confidence >= o.candidate_threshold);
        if (k > 0)
            assert_true(c[k].confidence <= c[k - 1].confidence);
    }
    assert_non_null(heat);
    assert_int_equal(heat->width, (v.width + o.step - 1) / o.step);
    pf_image_free(heat);
    assert_int_equal(pf_detector_level_candidates(d, gray, NULL, n, c, &got, NULL), PF_OK);
    assert_int_equal(pf_detector_level_candidates(NULL, gray, &o, n, c, &got, NULL), PF_ERR_NULL);
    assert_int_equal(pf_detector_level_candidates(d, NULL, &o, n, c, &got, NULL), PF_ERR_NULL);
    assert_int_equal(pf_detector_level_candidates(d, gray, &o, n, NULL, &got, NULL), PF_ERR_NULL);
    heat = (pf_image *)(void *)c;
    o.step = 0;
    assert_int_equal(pf_detector_level_candidates(d, gray, &o, n, c, &got, &heat), PF_ERR_ARG);
    assert_null(heat);
    pf_detections_free(r);
    pf_image_free(gray);
    free(px);
    pf_detector_free(d);
}

/* ---- windows and tracking --------------------------------------------------------------- */

/* A window restricts where candidates are taken, not what the levels hold there: on one
 * level, its heatmap is the whole image's cells within it, bit for bit, and its candidates
 * the whole image's within it (but near its edges, where a peak outside no longer suppresses
 * one inside); the whole image as a window changes nothing; windows beyond the image are
 * refused. */
static void test_detect_window(void **state)
{
    (void)state;
    pf_detector *d = load_default();
    pf_image_view v;
    uint8_t *px = rendered_scene(800004, 320, 240, &v);
    pf_detect_options o;
    pf_detect_options_default(&o);
    o.min_size = o.max_size = 0.3; /* one level, enlarged 1.11 times */
    o.keep_heatmap = 1;
    o.max_candidates = 2000;   /* every peak, */
    o.extra_candidates = 0;
    o.threshold = 1e9;         /* and no search */
    pf_detections *whole, *same;
    assert_int_equal(pf_detect(d, &v, &o, &whole), PF_OK);
    pf_detect_options all = o;
    all.roi_width = 320;
    all.roi_height = 240;
    assert_int_equal(pf_detect(d, &v, &all, &same), PF_OK);
    assert_int_equal(same->n_candidates, whole->n_candidates);
    for (size_t k = 0; k < whole->n_candidates; k++) { /* field by field: a struct has padding */
        const pf_candidate *a = &same->candidates[k], *b = &whole->candidates[k];
        assert_true(a->x == b->x && a->y == b->y && a->confidence == b->confidence && a->type == b->type);
    }
    assert_int_equal(same->heatmap->width, whole->heatmap->width);
    pf_detections_free(same);

    const size_t x0 = 37, y0 = 21, w = 201, h = 163;
    pf_detect_options in = o;
    in.roi_x = x0;
    in.roi_y = y0;
    in.roi_width = w;
    in.roi_height = h;
    pf_detections *rw;
    assert_int_equal(pf_detect(d, &v, &in, &rw), PF_OK);
    assert_int_equal(rw->n_levels, 1);
    assert_true(rw->heatmap_scale == whole->heatmap_scale);
    const pf_image *hw = rw->heatmap, *ha = whole->heatmap;
    assert_true(hw->width < ha->width && hw->height < ha->height);
    assert_true(rw->heatmap_x0 + hw->width <= ha->width && rw->heatmap_y0 + hw->height <= ha->height);
    for (size_t y = 0; y < hw->height; y++)
        assert_memory_equal(hw->data + y * hw->stride,
                            ha->data + (rw->heatmap_y0 + y) * ha->stride + rw->heatmap_x0,
                            hw->width * sizeof *hw->data);
    /* Its cells cover the window: the first lies within a cell of its corner. */
    const double s = rw->heatmap_scale, k = (double)rw->heatmap_step;
    double cx = (k * (double)rw->heatmap_x0 + 0.5) / s - 0.5, cy = (k * (double)rw->heatmap_y0 + 0.5) / s - 0.5;
    assert_true(cx >= (double)x0 - 0.5 && cx < (double)x0 + k / s);
    assert_true(cy >= (double)y0 - 0.5 && cy < (double)y0 + k / s);
    /* Candidates: the whole image's inside the window, away from its edges (their places to
     * rounding: level pixels counted from another origin), and only those. */
    const double edge = (o.min_distance + 1) / s;
    size_t inner = 0;
    for (size_t i = 0; i < whole->n_candidates; i++) {
        const pf_candidate *c = &whole->candidates[i];
        int inside = c->x >= (double)x0 + edge && c->x <= (double)(x0 + w - 1) - edge &&
                     c->y >= (double)y0 + edge && c->y <= (double)(y0 + h - 1) - edge;
        if (!inside)
            continue;
        inner++;
        int found = 0;
        for (size_t j = 0; j < rw->n_candidates && !found; j++)
            found = fabs(rw->candidates[j].x - c->x) < 1e-9 && fabs(rw->candidates[j].y - c->y) < 1e-9 &&
                    rw->candidates[j].confidence == c->confidence && rw->candidates[j].type == c->type;
        assert_true(found);
    }
    assert_true(inner > 10);
    for (size_t j = 0; j < rw->n_candidates; j++) {
        const pf_candidate *c = &rw->candidates[j];
        assert_true(c->x >= (double)x0 - 0.5 - 1 / s && c->x <= (double)(x0 + w) - 0.5 + 1 / s);
        assert_true(c->y >= (double)y0 - 0.5 - 1 / s && c->y <= (double)(y0 + h) - 0.5 + 1 / s);
    }
    assert_true(rw->n_candidates >= inner && rw->n_candidates < whole->n_candidates);
    /* Windows on levels on threads: the same (two levels here). */
    pf_detect_options two = in;
    two.min_size = 0.15;
    two.threads = 2;
    pf_detect_options one = two;
    one.threads = 1;
    pf_detections *r1, *r2;
    assert_int_equal(pf_detect(d, &v, &one, &r1), PF_OK);
    assert_int_equal(pf_detect(d, &v, &two, &r2), PF_OK);
    assert_int_equal(r1->n_levels, 2);
    assert_int_equal(r2->n_candidates, r1->n_candidates);
    for (size_t j = 0; j < r1->n_candidates; j++)
        assert_true(r2->candidates[j].x == r1->candidates[j].x && r2->candidates[j].confidence == r1->candidates[j].confidence);
    pf_detections_free(r1);
    pf_detections_free(r2);
    pf_detections_free(rw);
    pf_detections_free(whole);

    /* Beyond the image, or half-given: refused, nothing returned. */
    const size_t bad[][4] = {{0, 0, 321, 240}, {0, 0, 320, 241}, {320, 0, 1, 1}, {0, 240, 1, 1},
                             {100, 0, 221, 10}, {0, 0, 0, 10}, {0, 0, 10, 0}, {SIZE_MAX, 0, 2, 2},
                             {1, 1, SIZE_MAX, 2}};
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        pf_detect_options b = o;
        b.roi_x = bad[i][0];
        b.roi_y = bad[i][1];
        b.roi_width = bad[i][2];
        b.roi_height = bad[i][3];
        pf_detections *r = (pf_detections *)(void *)&b;
        assert_int_equal(pf_detect(d, &v, &b, &r), PF_ERR_ARG);
        assert_null(r);
    }
    /* A window too small for a patch on the level: looked at, nothing there. */
    pf_detect_options tiny = o;
    tiny.roi_x = 0;
    tiny.roi_y = 0;
    tiny.roi_width = tiny.roi_height = 2;
    pf_detections *r;
    assert_int_equal(pf_detect(d, &v, &tiny, &r), PF_OK);
    assert_true(r->n_candidates <= 4 && r->n_objects == 0);
    pf_detections_free(r);
    free(px);
    pf_detector_free(d);
}

/* A video: a 320 x 240 frame panning over a larger rendered scene, 4 px right and 3 down a
 * frame. The first frame's cube, found by pf_detect, is followed frame after frame through
 * pf_detect_options_track() alone - one level, a window around the last object, each point
 * near where it was - with its corners where the scene's truth has moved them; and into a
 * frame without it, where nothing is found. */
static void test_tracking(void **state)
{
    (void)state;
    pf_detector *d = load_default();
    enum { W = 400, H = 300, FRAMES = 12, DX = 4, DY = 3 };
    pf_synth_params sp;
    pf_synth_params_default(&sp);
    sp.width = W;
    sp.height = H;
    sp.max_cubes = 1;
    sp.p_empty = 0;
    sp.p_cut = 0;
    sp.p_impossible = 0;
    uint8_t *px = malloc(W * H * 3);
    assert_non_null(px);
    pf_synth_truth truth;
    /* The first seed whose first frame pf_detect finds the cube in. */
    pf_detections *last = NULL;
    uint64_t seed = 810000;
    for (; seed < 810040 && !last; seed++) {
        assert_int_equal(pf_synth_render(&sp, seed, PF_RGB8, px, W * 3, &truth), PF_OK);
        pf_image_view f = {px, 320, 240, W * 3, PF_RGB8};
        assert_int_equal(pf_detect(d, &f, NULL, &last), PF_OK);
        if (last->n_objects == 0 || corner_error(&last->objects[0], &truth.objects[0]) > 0.1 * truth.objects[0].size) {
            pf_detections_free(last);
            last = NULL;
        }
    }
    assert_non_null(last);
    int followed = 0;
    double error = 0, track_ms = 0, full_ms = last->timing.total_ms;
    for (int t = 1; t < FRAMES && last->n_objects > 0; t++) {
        const size_t ox = (size_t)(t * DX), oy = (size_t)(t * DY);
        pf_image_view f = {px + (oy * W + ox) * 3, 320, 240, W * 3, PF_RGB8};
        pf_detect_options o;
        pf_detect_options_default(&o);
        assert_int_equal(pf_detect_options_track(d, &last->objects[0], 320, 240, PF_TRACK_MARGIN, &o), PF_OK);
        /* The window holds the last object, on its level, with fewer candidates, each of its
         * points looked for near where it was. */
        assert_true(o.roi_width > 0 && o.roi_x + o.roi_width <= 320 && o.roi_y + o.roi_height <= 240);
        assert_true(o.min_size == o.max_size && o.max_candidates <= 22 && o.extra_candidates == 0);
        assert_int_equal(o.track_n_points, 7);
        /* The followed model's rigidity bar is set inside the detector, not on the options
         * (a bundle's other models keep theirs). */
        pf_detect_options defaults;
        pf_detect_options_default(&defaults);
        assert_true(o.track_radius == PF_TRACK_MARGIN * 240 &&
                    o.search_rigidity == defaults.search_rigidity);
        assert_true(memcmp(o.track_points, last->objects[0].points, 7 * sizeof o.track_points[0]) == 0);
        for (size_t j = 0; j < 7; j++) {
            double x = last->objects[0].points[j][0], y = last->objects[0].points[j][1];
            if (x >= 0 && x <= 319 && y >= 0 && y <= 239)
                assert_true(x >= (double)o.roi_x && x <= (double)(o.roi_x + o.roi_width - 1) &&
                            y >= (double)o.roi_y && y <= (double)(o.roi_y + o.roi_height - 1));
        }
        pf_detections *r;
        assert_int_equal(pf_detect(d, &f, &o, &r), PF_OK);
        assert_int_equal(r->n_levels, 1);
        track_ms += r->timing.total_ms;
        check_objects(r, 320, 240);
        {   /* One model, followed: its bar was min_rigidity already, so setting it changes
             * nothing. */
            pf_detect_options same = o;
            same.search_rigidity = same.min_rigidity;
            pf_detections *r2;
            assert_int_equal(pf_detect(d, &f, &same, &r2), PF_OK);
            assert_int_equal(r2->n_objects, r->n_objects);
            for (size_t k = 0; k < r->n_objects; k++) {
                assert_true(r2->objects[k].score == r->objects[k].score);
                assert_memory_equal(r2->objects[k].points, r->objects[k].points,
                                    sizeof r->objects[k].points);
            }
            pf_detections_free(r2);
        }
        pf_synth_object moved = truth.objects[0];
        for (int j = 0; j < 7; j++) {
            moved.corners[j][0] -= (double)ox;
            moved.corners[j][1] -= (double)oy;
        }
        if (r->n_objects > 0) {
            /* Each observed point came from a candidate within the radius of the same point
             * of the last frame (refinement moves it by at most its radius on the level). */
            const pf_object *now = &r->objects[0];
            const double reach = o.track_radius + o.refine_radius / now->level_scale + 1e-9;
            for (size_t j = 0; j < 7; j++)
                if (now->observed[j])
                    assert_true(hypot(now->points[j][0] - o.track_points[j][0],
                                      now->points[j][1] - o.track_points[j][1]) <= reach);
            assert_true(r->objects[0].level_scale == last->objects[0].level_scale);
            assert_true(r->objects[0].level_size == last->objects[0].level_size);
            double e = corner_error(&r->objects[0], &moved);
            if (e < 0.1 * truth.objects[0].size) {
                followed++;
                error += e;
            }
        }
        pf_detections_free(last);
        last = r;
    }
    print_message("tracked seed %llu: %d of %d frames followed, mean corner error %.2f px; "
                  "%.1f ms a frame against %.1f for the first's full detection\n",
                  (unsigned long long)(seed - 1), followed, FRAMES - 1, followed ? error / followed : 0,
                  track_ms / (FRAMES - 1), full_ms);
    assert_int_equal(followed, FRAMES - 1);

    /* The cube gone (an empty rendered frame): nothing is followed into it, though the
     * threshold is lower. */
    sp.p_empty = 1;
    assert_int_equal(pf_synth_render(&sp, 810100, PF_RGB8, px, W * 3, &truth), PF_OK);
    assert_int_equal(truth.n_objects, 0);
    pf_image_view gone = {px, 320, 240, W * 3, PF_RGB8};
    pf_detect_options og;
    pf_detect_options_default(&og);
    assert_int_equal(pf_detect_options_track(d, &last->objects[0], 320, 240, PF_TRACK_MARGIN, &og), PF_OK);
    pf_detections *none;
    assert_int_equal(pf_detect(d, &gone, &og, &none), PF_OK);
    assert_int_equal(none->n_objects, 0);
    pf_detections_free(none);

    /* Bad tracking fields refuse the options. */
    pf_detect_options bad_o = og;
    bad_o.track_n_points = PF_MAX_PARTS + 1;
    assert_int_equal(pf_detect(d, &gone, &bad_o, &none), PF_ERR_ARG);
    assert_null(none);
    bad_o = og;
    bad_o.track_radius = 0;
    assert_int_equal(pf_detect(d, &gone, &bad_o, &none), PF_ERR_ARG);
    bad_o = og;
    bad_o.track_points[6][0] = NAN;
    assert_int_equal(pf_detect(d, &gone, &bad_o, &none), PF_ERR_ARG);
    bad_o = og;
    bad_o.track_threshold = NAN;
    assert_int_equal(pf_detect(d, &gone, &bad_o, &none), PF_ERR_ARG);
    bad_o = og;
    memset(bad_o.track_model, 'x', sizeof bad_o.track_model); /* not terminated */
    assert_int_equal(pf_detect(d, &gone, &bad_o, &none), PF_ERR_ARG);
    pf_detections_free(last);

    /* Bad arguments. */
    pf_detect_options o;
    pf_detect_options_default(&o);
    pf_object ob;
    memset(&ob, 0, sizeof ob);
    ob.n_points = 7;
    ob.level_size = 80;
    for (int j = 0; j < 7; j++) {
        ob.points[j][0] = 100 + 10 * j;
        ob.points[j][1] = 80 + 5 * j;
    }
    assert_int_equal(pf_detect_options_track(d, &ob, 320, 240, 0.1, &o), PF_OK);
    assert_int_equal(o.roi_x, 100 - 24); /* 0.1 of the shorter side, 240 */
    assert_int_equal(o.roi_width, 60 + 2 * 24 + 1);
    assert_true(o.track_radius == 24);
    assert_int_equal(pf_detect_options_track(d, &ob, 320, 240, 0, &o), PF_ERR_ARG);
    assert_int_equal(pf_detect_options_track(d, &ob, 320, 240, 1.5, &o), PF_ERR_ARG);
    assert_int_equal(pf_detect_options_track(NULL, &ob, 320, 240, 0.5, &o), PF_ERR_NULL);
    assert_int_equal(pf_detect_options_track(d, NULL, 320, 240, 0.5, &o), PF_ERR_NULL);
    assert_int_equal(pf_detect_options_track(d, &ob, 320, 240, 0.5, NULL), PF_ERR_NULL);
    assert_int_equal(pf_detect_options_track(d, &ob, 0, 240, 0.5, &o), PF_ERR_SIZE);
    assert_int_equal(pf_detect_options_track(d, &ob, 320, 1u << 20, 0.5, &o), PF_ERR_SIZE);
    assert_int_equal(pf_detect_options_track(d, &ob, 320, 240, NAN, &o), PF_ERR_ARG);
    assert_int_equal(pf_detect_options_track(d, &ob, 320, 240, -1, &o), PF_ERR_ARG);
    pf_object bad = ob;
    bad.level_size = 0;
    assert_int_equal(pf_detect_options_track(d, &bad, 320, 240, 0.5, &o), PF_ERR_ARG);
    bad = ob;
    bad.points[3][1] = NAN;
    assert_int_equal(pf_detect_options_track(d, &bad, 320, 240, 0.5, &o), PF_ERR_ARG);
    bad = ob;
    bad.n_points = 0;
    assert_int_equal(pf_detect_options_track(d, &bad, 320, 240, 0.5, &o), PF_ERR_ARG);
    bad = ob;
    for (int j = 0; j < 7; j++)
        bad.points[j][0] += 1000; /* wholly right of the frame */
    assert_int_equal(pf_detect_options_track(d, &bad, 320, 240, 0.5, &o), PF_ERR_ARG);

    /* Hostile objects: random point counts (up to one too many), places (some far off the
     * frame, some not finite), level sizes and margins. The helper answers PF_OK or
     * PF_ERR_ARG, and with the options it accepts pf_detect runs and reports whole objects. */
    pf_image_view small = {px, 96, 72, W * 3, PF_RGB8};
    int accepted = 0;
    for (int t = 0; t < 200; t++) {
        pf_object h;
        memset(&h, 0, sizeof h);
        h.n_points = (size_t)(urand() * (PF_MAX_PARTS + 2));
        h.level_size = urand() < 0.1 ? -1 : urand() < 0.1 ? NAN : 5 + 300 * urand();
        for (size_t j = 0; j < PF_MAX_PARTS; j++)
            for (int k = 0; k < 2; k++) {
                double u = urand();
                h.points[j][k] = u < 0.003 ? NAN : u < 0.006 ? INFINITY : u < 0.01 ? 1e9 : -150 + 400 * urand();
            }
        double u = urand(), margin = u < 0.05 ? -0.1 : u < 0.1 ? 2 : u < 0.15 ? 0 : 0.01 + urand();
        pf_detect_options ho;
        pf_detect_options_default(&ho);
        enum pf_status hs = pf_detect_options_track(d, &h, 96, 72, margin, &ho);
        assert_true(hs == PF_OK || hs == PF_ERR_ARG);
        if (hs != PF_OK)
            continue;
        accepted++;
        assert_true(ho.roi_x + ho.roi_width <= 96 && ho.roi_y + ho.roi_height <= 72 && ho.roi_width > 0);
        pf_detections *hr;
        assert_int_equal(pf_detect(d, &small, &ho, &hr), PF_OK);
        check_objects(hr, 96, 72);
        pf_detections_free(hr);
    }
    print_message("      %d of 200 hostile objects accepted and detected with\n", accepted);
    assert_true(accepted >= 50);
    free(px);
    pf_detector_free(d);
}

/* ---- the re-ranker ---------------------------------------------------------------------- */

/* A detector from a description, with the status wanted; NULL when it is not PF_OK (and then
 * pf_detector_new must have set it NULL). */
static pf_detector *detector_from(const pf_detector_desc *desc, enum pf_status want)
{
    static char not_a_detector;
    pf_detector *d = (pf_detector *)(void *)&not_a_detector;
    assert_int_equal(pf_detector_new(desc, &d), want);
    if (want != PF_OK)
        assert_null(d);
    return d;
}

static pf_svm_model *svm_from_text(const char *text)
{
    pf_svm_model *m = NULL;
    assert_int_equal(pf_svm_load_buffer(text, strlen(text), &m), PF_OK);
    return m;
}

/* A detector's bundle text, checked to come back byte for byte through a buffer; *len its
 * length. The caller frees it. */
static char *round_trip(const pf_detector *d, size_t *len)
{
    size_t need, again_len;
    assert_int_equal(pf_detector_save_size(d, &need), PF_OK);
    char *text = malloc(need), *again = malloc(need);
    assert_int_equal(pf_detector_save_buffer(d, text, need, len), PF_OK);
    pf_detector *back;
    assert_int_equal(pf_detector_load_buffer(text, *len, &back), PF_OK);
    assert_int_equal(pf_detector_save_buffer(back, again, need, &again_len), PF_OK);
    assert_int_equal(again_len, *len);
    assert_memory_equal(again, text, *len);
    pf_detector_free(back);
    free(again);
    return text;
}

/* text (len bytes) with cut bytes at at replaced by insert, into out; the new length. */
static size_t splice(const char *text, size_t len, size_t at, size_t cut, const char *insert, char *out)
{
    size_t n = strlen(insert);
    memcpy(out, text, at);
    memcpy(out + at, insert, n);
    memcpy(out + at + n, text + at + cut, len - at - cut);
    return len - cut + n;
}

/* Where the line starting with prefix begins in text, and its length with the newline. */
static size_t line_at(const char *text, const char *prefix, size_t *line_len)
{
    const char *line = strstr(text, prefix);
    assert_non_null(line);
    *line_len = strcspn(line, "\n") + 1;
    return (size_t)(line - text);
}

/* A bundle refuses each of these lines in place of the one starting with prefix, and refuses
 * having none; and a bundle without the part (plain) refuses the line alone. */
static void refuses_lines(const char *text, size_t len, const char *prefix, const char *const *lines,
                          size_t n_lines, const pf_detector *plain, const char *lone)
{
    size_t line_len, at = line_at(text, prefix, &line_len), plain_len;
    assert_int_equal(pf_detector_save_size(plain, &plain_len), PF_OK);
    size_t cap = (len > plain_len ? len : plain_len) + 64;
    char *bad = malloc(cap), *plain_text = malloc(plain_len);
    pf_detector *back;
    assert_int_equal(pf_detector_load_buffer(bad, splice(text, len, at, line_len, "", bad), &back), PF_ERR_PARSE);
    for (size_t k = 0; k < n_lines; k++)
        assert_int_not_equal(pf_detector_load_buffer(bad, splice(text, len, at, line_len, lines[k], bad), &back),
                             PF_OK);
    assert_int_equal(pf_detector_save_buffer(plain, plain_text, plain_len, &plain_len), PF_OK);
    size_t th_len, th = line_at(plain_text, "threshold ", &th_len);
    assert_int_equal(pf_detector_load_buffer(bad, splice(plain_text, plain_len, th, 0, lone, bad), &back),
                     PF_ERR_PARSE);
    free(bad);
    free(plain_text);
}

/* A small two-class RBF model over the re-ranker's 2 x 277 features: support vectors on both
 * halves (the level's descriptor and the coarser one). max_index = 554, or 555 (too many). */
static pf_svm_model *small_reranker(int max_index, const char *labels)
{
    char text[1024];
    snprintf(text, sizeof text,
             "svm_type c_svc\nkernel_type rbf\ngamma 1\nnr_class 2\ntotal_sv 3\nrho 0.1\n"
             "label %s\nnr_sv 2 1\nSV\n"
             "1.5 1:0.2 30:0.3 300:0.25 %d:0.1\n0.5 5:0.4 200:0.2 400:0.3\n-2 10:0.3 290:0.3\n",
             labels, max_index);
    return svm_from_text(text);
}

static pf_detector *with_reranker(const pf_detector *base, const pf_svm_model *r, size_t pool,
                                  double context, double scale, double offset, enum pf_status want)
{
    pf_detector_desc desc;
    assert_int_equal(pf_detector_describe(base, &desc), PF_OK);
    desc.reranker = r;
    desc.rerank_pool = pool;
    desc.rerank_context = context;
    desc.rerank_scale = scale;
    desc.rerank_offset = offset;
    return detector_from(&desc, want);
}

/* ---- pf_tracker: frames of a pan over a rendered scene ---------------------------------- */

/* Frame t of a pan of (vx, vy) px a frame over a w-wide RGB scene: 320 x 240. */
static pf_image_view pan_frame(const uint8_t *px, size_t w, int t, int vx, int vy)
{
    pf_image_view f = {px + ((size_t)(t * vy) * w + (size_t)(t * vx)) * 3, 320, 240, w * 3, PF_RGB8};
    return f;
}

/* A pan's scenes: w x h, cubes in every one. */
static pf_synth_params pan_params(size_t w, size_t h)
{
    pf_synth_params sp;
    pf_synth_params_default(&sp);
    sp.width = w;
    sp.height = h;
    sp.p_empty = sp.p_impossible = 0;
    return sp;
}

/* A truth object as a frame whose origin is at (dx, dy) sees it. */
static pf_synth_object moved_by(const pf_synth_object *o, double dx, double dy)
{
    pf_synth_object m = *o;
    for (int j = 0; j < 7; j++) {
        m.corners[j][0] -= dx;
        m.corners[j][1] -= dy;
    }
    return m;
}

/* What a test wants of the whole look at a frame of a pan whose origin is at (dx, dy). */
typedef int (*pan_check)(const pf_detections *r, const pf_synth_truth *truth, int dx, int dy,
                         void *state);

/* The first seed in [from, to) whose scene passes check in each of a pan's frames, detected
 * whole (so that a whole look would do as well: what the tests compare is the looks); its
 * truth in *truth, its first frame's detections in *first. */
static uint64_t find_pan_scene(const pf_detector *d, const pf_synth_params *sp, uint8_t *px,
                               uint64_t from, uint64_t to, int frames, int vx, int vy,
                               pan_check check, void *state, pf_synth_truth *truth,
                               pf_detections **first)
{
    for (uint64_t seed = from; seed < to; seed++) {
        assert_int_equal(pf_synth_render(sp, seed, PF_RGB8, px, sp->width * 3, truth), PF_OK);
        int all = 1;
        *first = NULL;
        for (int t = 0; t < frames && all; t++) {
            pf_image_view f = pan_frame(px, sp->width, t, vx, vy);
            pf_detections *r;
            assert_int_equal(pf_detect(d, &f, NULL, &r), PF_OK);
            all = check(r, truth, t * vx, t * vy, state);
            if (all && t == 0)
                *first = r;
            else
                pf_detections_free(r);
        }
        if (all)
            return seed;
        pf_detections_free(*first);
    }
    fail_msg("no scene from %llu to %llu", (unsigned long long)from, (unsigned long long)to);
    return 0;
}

/* The scene's only cube is the best object, within a tenth of its size. */
static int best_is_the_cube(const pf_detections *r, const pf_synth_truth *truth, int dx, int dy,
                            void *state)
{
    (void)state;
    pf_synth_object moved = moved_by(&truth->objects[0], dx, dy);
    return r->n_objects > 0 && corner_error(&r->objects[0], &moved) < 0.1 * truth->objects[0].size;
}

/* pf_tracker on a pan faster than the margin: 24 px right and 18 down a frame (30 px, beyond
 * PF_TRACK_MARGIN's 28.8 at 320 x 240). A look where the cube was finds nothing; the
 * tracker's second look, twice as far, finds it; predicting, the motion keeps it in the first
 * look from the second frame on. */
static void test_tracker(void **state)
{
    (void)state;
    pf_detector *d = load_default();
    enum { FRAMES = 5, VX = 24, VY = 18, W = 320 + VX * (FRAMES - 1), H = 240 + VY * (FRAMES - 1) };
    pf_synth_params sp = pan_params(W, H);
    sp.max_cubes = 1;
    sp.p_cut = 0;
    uint8_t *px = malloc((size_t)W * H * 3);
    assert_non_null(px);
    pf_synth_truth truth;
    /* From 811000 on the first such scene is 811055; the search starts near it to save time. */
    pf_detections *first;
    const uint64_t seed = find_pan_scene(d, &sp, px, 811050, 811100, FRAMES, VX, VY,
                                         best_is_the_cube, NULL, &truth, &first);

    /* The tracker with no second look, then the default (a second look), then predicting. */
    for (int policy = 0; policy < 3; policy++) {
        pf_tracker_options to;
        pf_tracker_options_default(&to);
        assert_int_equal(to.predict, 0);
        if (policy == 0)
            to.retry_scale = 0;
        if (policy == 2)
            to.predict = 1;
        pf_tracker *tr;
        assert_int_equal(pf_tracker_new(d, &to, &tr), PF_OK);
        assert_int_equal(pf_tracker_follow(tr, first->objects, 1, 320, 240), PF_OK);
        pf_object last = first->objects[0];
        int right = 0, tracked_frames = 0;
        for (int t = 1; t < FRAMES; t++) {
            pf_image_view f = pan_frame(px, W, t, VX, VY);
            pf_synth_object moved = moved_by(&truth.objects[0], t * VX, t * VY);
            pf_detections *r;
            assert_int_equal(pf_tracker_detect(tr, &f, NULL, &r), PF_OK);
            check_objects(r, 320, 240);
            pf_tracker_stats st;
            pf_tracker_get_stats(tr, &st);
            assert_int_equal(st.frames, (size_t)t);
            if (r->n_objects > 0 && corner_error(&r->objects[0], &moved) < 0.1 * truth.objects[0].size)
                right++;
            if (st.last_look != PF_LOOK_WHOLE) {
                /* Followed: the points keep their order, each moved by the pan. */
                tracked_frames++;
                for (size_t j = 0; j < 7; j++)
                    if (r->objects[0].observed[j])
                        assert_true(hypot(r->objects[0].points[j][0] - last.points[j][0] + VX,
                                          r->objects[0].points[j][1] - last.points[j][1] + VY) <
                                    0.1 * truth.objects[0].size);
            }
            if (r->n_objects > 0)
                last = r->objects[0];
            pf_detections_free(r);
        }
        pf_tracker_stats st;
        pf_tracker_get_stats(tr, &st);
        print_message("tracker (%s), seed %llu, 24 + 18 px a frame: %d of %d frames right, %zu whole, "
                      "%zu tracked and %zu second looks\n",
                      policy == 0 ? "no second look" : policy == 1 ? "default" : "predicting",
                      (unsigned long long)seed, right, FRAMES - 1, st.whole_looks,
                      st.tracked_looks, st.retried_looks);
        if (policy == 0) {
            /* Beyond the margin every look near the last place is empty: the whole frame each
             * time (which finds the cube, as chosen). */
            assert_int_equal(tracked_frames, 0);
            assert_int_equal(st.whole_looks, FRAMES - 1);
            assert_int_equal(right, FRAMES - 1);
        } else {
            /* Never the whole frame: a second look each time, or, predicting, only the first
             * time (the motion not known yet), then the predicted look. */
            assert_int_equal(right, FRAMES - 1);
            assert_int_equal(tracked_frames, FRAMES - 1);
            assert_int_equal(st.whole_looks, 0);
            assert_int_equal(st.tracked_looks, FRAMES - 1);
            assert_int_equal(st.retried_looks, policy == 1 ? FRAMES - 1 : 1);
            assert_true(st.last_look == (policy == 1 ? PF_LOOK_RETRIED : PF_LOOK_TRACKED));
        }
        if (policy == 1) {
            /* An error changes nothing; a frame of another size, then a reset, look whole. */
            pf_image_view bad = {NULL, 320, 240, W * 3, PF_RGB8};
            pf_detections *r = first;
            assert_int_not_equal(pf_tracker_detect(tr, &bad, NULL, &r), PF_OK);
            assert_null(r);
            pf_tracker_stats same;
            pf_tracker_get_stats(tr, &same);
            assert_memory_equal(&same, &st, sizeof st);
            pf_image_view other = {px, 300, 240, W * 3, PF_RGB8};
            assert_int_equal(pf_tracker_detect(tr, &other, NULL, &r), PF_OK);
            pf_detections_free(r);
            pf_tracker_get_stats(tr, &same);
            assert_true(same.last_look == PF_LOOK_WHOLE && same.whole_looks == 1 &&
                        same.tracked_looks == st.tracked_looks);
            pf_tracker_reset(tr);
            pf_image_view f0 = {px, 300, 240, W * 3, PF_RGB8};
            assert_int_equal(pf_tracker_detect(tr, &f0, NULL, &r), PF_OK);
            pf_detections_free(r);
            pf_tracker_get_stats(tr, &same);
            assert_true(same.whole_looks == 2 && same.tracked_looks == st.tracked_looks);
        }
        pf_tracker_free(tr);
    }

    /* refresh: the whole frame every 2nd frame at least, while following a still cube. */
    {
        pf_tracker_options to;
        pf_tracker_options_default(&to);
        to.refresh = 2;
        pf_tracker *tr;
        assert_int_equal(pf_tracker_new(d, &to, &tr), PF_OK);
        pf_image_view f = {px, 320, 240, W * 3, PF_RGB8};
        for (int t = 0; t < 6; t++) {
            pf_detections *r;
            assert_int_equal(pf_tracker_detect(tr, &f, NULL, &r), PF_OK);
            assert_true(r->n_objects > 0);
            pf_detections_free(r);
        }
        pf_tracker_stats st;
        pf_tracker_get_stats(tr, &st);
        assert_int_equal(st.whole_looks, 3);
        assert_int_equal(st.tracked_looks, 3);
        pf_tracker_free(tr);
    }

    /* Bad arguments. */
    pf_tracker *tr = (pf_tracker *)1;
    pf_tracker_options to;
    pf_tracker_options_default(&to);
    assert_int_equal(pf_tracker_new(NULL, &to, &tr), PF_ERR_NULL);
    assert_null(tr);
    assert_int_equal(pf_tracker_new(d, &to, NULL), PF_ERR_NULL);
    const double margins[][2] = {{0, 0}, {NAN, 0}, {1.5, 0}, {0.2, 0.5}, {0.2, 1}, {0.2, NAN}, {0.2, -2}, {0.2, INFINITY}};
    for (size_t k = 0; k < sizeof margins / sizeof margins[0]; k++) {
        pf_tracker_options b = to;
        b.margin = margins[k][0];
        b.retry_scale = margins[k][1];
        assert_int_equal(pf_tracker_new(d, &b, &tr), PF_ERR_ARG);
        assert_null(tr);
    }
    pf_tracker_options b = to;
    b.predict = 2;
    assert_int_equal(pf_tracker_new(d, &b, &tr), PF_ERR_ARG);
    b = to;
    b.max_followed = 0;
    assert_int_equal(pf_tracker_new(d, &b, &tr), PF_ERR_ARG);
    b.max_followed = PF_TRACKER_MAX_FOLLOWED + 1;
    assert_int_equal(pf_tracker_new(d, &b, &tr), PF_ERR_ARG);
    assert_int_equal(pf_tracker_new(d, NULL, &tr), PF_OK);
    pf_object ob = first->objects[0];
    ob.points[3][1] = NAN;
    assert_int_equal(pf_tracker_follow(tr, &ob, 1, 320, 240), PF_ERR_ARG);
    assert_int_equal(pf_tracker_follow(tr, NULL, 1, 320, 240), PF_ERR_NULL);
    assert_int_equal(pf_tracker_follow(tr, first->objects, 1, 0, 240), PF_ERR_SIZE);
    assert_int_equal(pf_tracker_follow(tr, NULL, 0, 0, 240), PF_ERR_SIZE);
    pf_detections *r = first;
    assert_int_equal(pf_tracker_detect(tr, NULL, NULL, &r), PF_ERR_NULL);
    assert_null(r);
    assert_int_equal(pf_tracker_detect(NULL, NULL, NULL, &r), PF_ERR_NULL);
    assert_int_equal(pf_tracker_detect(tr, NULL, NULL, NULL), PF_ERR_NULL);
    pf_tracker_stats st;
    pf_tracker_get_stats(tr, &st);
    assert_int_equal(st.frames, 0); /* refused follows changed nothing */
    pf_tracker_free(tr);
    pf_tracker_free(NULL);
    pf_tracker_reset(NULL);
    pf_tracker_get_stats(NULL, &st);
    pf_detections_free(first);
    free(px);
    pf_detector_free(d);
}

/* pf_tracker's spread: each whole look takes one pyramid level, the next in turn. On an empty
 * scene the levels go round (an error, or a frame of another size, does not move them on
 * wrongly); a still cube that the whole pyramid finds is found within as many frames as
 * there are levels, on the level pf_detect finds it on, and then followed. */
static void test_tracker_spread(void **state)
{
    (void)state;
    pf_detector *d = load_default();
    pf_synth_params sp = pan_params(320, 240);
    uint8_t *px = malloc((size_t)320 * 240 * 3);
    assert_non_null(px);
    pf_tracker_options to;
    pf_tracker_options_default(&to);
    assert_int_equal(to.spread, 0);
    to.spread = 1;
    pf_tracker *tr;
    assert_int_equal(pf_tracker_new(d, &to, &tr), PF_OK);

    sp.p_empty = 1;
    pf_synth_truth truth;
    uint8_t *empty_px = malloc((size_t)320 * 240 * 3);
    assert_non_null(empty_px);
    assert_int_equal(pf_synth_render(&sp, 813000, PF_RGB8, empty_px, 320 * 3, &truth), PF_OK);
    assert_int_equal(truth.n_objects, 0);
    const pf_image_view empty = {empty_px, 320, 240, 320 * 3, PF_RGB8};
    pf_image_view f = empty;
    const size_t want[] = {1, 2, 3, 1, 1, 2};
    for (size_t t = 0; t < sizeof want / sizeof want[0]; t++) {
        pf_detections *r;
        if (t == 4) {
            /* Another size starts the round again; an error leaves the tracker as it was. */
            pf_image_view smaller = {empty_px, 300, 240, 320 * 3, PF_RGB8};
            assert_int_equal(pf_tracker_detect(tr, &smaller, NULL, &r), PF_OK);
            pf_detections_free(r);
            pf_detect_options bad;
            pf_detect_options_default(&bad);
            bad.step = 0;
            assert_int_equal(pf_tracker_detect(tr, &f, &bad, &r), PF_ERR_ARG);
        }
        assert_int_equal(pf_tracker_detect(tr, &f, NULL, &r), PF_OK);
        pf_tracker_stats st;
        pf_tracker_get_stats(tr, &st);
        assert_int_equal(st.whole_level, want[t]);
        assert_true(st.last_look == PF_LOOK_WHOLE);
        assert_int_equal(r->n_levels, 1);
        assert_int_equal(r->pyramid_levels, 3);
        assert_int_equal(r->n_objects, 0);
        pf_detections_free(r);
    }
    pf_tracker_free(tr);

    /* A still cube, found by the whole pyramid on one of its levels: the first scene from
     * 811000 on whose cube is found on a later level than the first, the levels before it
     * finding nothing, so that the round is seen before it is found. */
    sp.p_empty = 0;
    sp.max_cubes = 1;
    sp.p_cut = 0;
    pf_detections *whole = NULL;
    uint64_t seed = 811000;
    size_t level = 0;
    f = (pf_image_view){px, 320, 240, 320 * 3, PF_RGB8};
    for (int earlier = 1; level < 2 || earlier;) {
        pf_detections_free(whole);
        seed = find_pan_scene(d, &sp, px, level ? seed + 1 : seed, 811100, 1, 0, 0, best_is_the_cube,
                              NULL, &truth, &whole);
        level = 0;
        earlier = 0;
        for (size_t k = 1; k <= 3 && !level; k++) {
            pf_detect_options o;
            pf_detect_options_default(&o);
            o.level = k;
            pf_detections *one;
            assert_int_equal(pf_detect(d, &f, &o, &one), PF_OK);
            if (one->n_objects > 0 && one->objects[0].score == whole->objects[0].score)
                level = k;
            else
                earlier += one->n_objects > 0;
            pf_detections_free(one);
        }
        assert_true(level >= 1); /* on one level, as test_pyramid_levels has it */
    }
    print_message("spread: seed %llu's cube is found on level %zu of 3\n", (unsigned long long)seed, level);
    assert_int_equal(pf_tracker_new(d, &to, &tr), PF_OK);
    for (size_t t = 1; t <= level + 2; t++) {
        pf_detections *r;
        assert_int_equal(pf_tracker_detect(tr, &f, NULL, &r), PF_OK);
        pf_tracker_stats st;
        pf_tracker_get_stats(tr, &st);
        if (t < level) {
            assert_true(st.last_look == PF_LOOK_WHOLE && st.whole_level == t);
        } else if (t == level) {
            /* The level that finds it: the whole pyramid's best object. */
            assert_true(st.last_look == PF_LOOK_WHOLE && st.whole_level == level);
            assert_true(r->n_objects > 0 && r->objects[0].score == whole->objects[0].score);
        } else {
            assert_true(st.last_look != PF_LOOK_WHOLE && st.whole_looks == level);
            assert_true(r->n_objects > 0 && best_is_the_cube(r, &truth, 0, 0, NULL));
        }
        pf_detections_free(r);
    }
    /* The cube gone: the whole look takes its level, and the round goes on after. */
    for (int k = 0; k < 2; k++) {
        pf_detections *r;
        assert_int_equal(pf_tracker_detect(tr, &empty, NULL, &r), PF_OK);
        pf_tracker_stats st;
        pf_tracker_get_stats(tr, &st);
        assert_true(st.last_look == PF_LOOK_WHOLE);
        assert_int_equal(st.whole_level, k == 0 ? level : level % 3 + 1);
        pf_detections_free(r);
    }
    pf_tracker_free(tr);
    /* Following it with a refresh every 2nd frame: each refresh takes the next level, and the
     * cube is looked for beside it, so that it is kept in every frame, once. */
    to.refresh = 2;
    assert_int_equal(pf_tracker_new(d, &to, &tr), PF_OK);
    assert_int_equal(pf_tracker_follow(tr, whole->objects, 1, 320, 240), PF_OK);
    for (size_t t = 1; t <= 6; t++) {
        pf_detections *r;
        assert_int_equal(pf_tracker_detect(tr, &f, NULL, &r), PF_OK);
        pf_tracker_stats st;
        pf_tracker_get_stats(tr, &st);
        assert_int_equal(st.whole_looks, t / 2);
        assert_int_equal(st.tracked_looks, t);
        if (t % 2 == 0)
            assert_int_equal(st.whole_level, t / 2);
        assert_true(best_is_the_cube(r, &truth, 0, 0, NULL));
        for (size_t q = 1; q < r->n_objects; q++)
            assert_true(corner_error(&r->objects[q], &truth.objects[0]) >= 0.1 * truth.objects[0].size);
        pf_detections_free(r);
    }
    pf_tracker_free(tr);
    to.refresh = 15;
    to.spread = 2;
    tr = (pf_tracker *)1;
    assert_int_equal(pf_tracker_new(d, &to, &tr), PF_ERR_ARG);
    assert_null(tr);
    pf_detections_free(whole);
    free(empty_px);
    free(px);
    pf_detector_free(d);
}

/* Which of the truth's cubes the object is (5 of its visible corners near the object's
 * points; frame origin ox, oy), or -1. */
static int truth_cube(const pf_object *o, const pf_synth_truth *t, double ox, double oy)
{
    for (size_t i = 0; i < t->n_objects; i++) {
        const pf_synth_object *c = &t->objects[i];
        const double tol = 0.1 * c->size;
        int hits = 0;
        for (int j = 0; j < 7; j++)
            for (size_t q = 0; q < o->n_points && c->visible[j]; q++)
                if (hypot(o->points[q][0] + ox - c->corners[j][0], o->points[q][1] + oy - c->corners[j][1]) <= tol) {
                    hits++;
                    break;
                }
        if (c->is_cube && hits >= 5)
            return (int)i;
    }
    return -1;
}

/* The two best objects are two of the scene's cubes, the first frame's two (pair, which the
 * first frame sets). */
static int two_same_cubes(const pf_detections *r, const pf_synth_truth *truth, int dx, int dy,
                          void *state)
{
    int *pair = state;
    const int a = r->n_objects > 1 ? truth_cube(&r->objects[0], truth, dx, dy) : -1;
    const int b = r->n_objects > 1 ? truth_cube(&r->objects[1], truth, dx, dy) : -1;
    if (dx == 0 && dy == 0)
        pair[0] = a, pair[1] = b;
    return a >= 0 && b >= 0 && a != b && (a == pair[0] || a == pair[1]) && (b == pair[0] || b == pair[1]);
}

/* pf_tracker follows every cube of a frame (up to max_followed), each in its own look: a
 * scene whose whole looks find the same two cubes in every frame of its pan. */
static void test_tracker_several(void **state)
{
    (void)state;
    pf_detector *d = load_default();
    enum { FRAMES = 5, VX = 8, VY = 6, W = 320 + VX * (FRAMES - 1), H = 240 + VY * (FRAMES - 1) };
    pf_synth_params sp = pan_params(W, H);
    sp.min_cubes = 2;
    uint8_t *px = malloc((size_t)W * H * 3);
    assert_non_null(px);
    pf_synth_truth truth;
    /* From 812000 on the first such scene is 812277; the search starts near it to save time. */
    int pair[2] = {-1, -1};
    pf_detections *first;
    const uint64_t seed = find_pan_scene(d, &sp, px, 812270, 812600, FRAMES, VX, VY,
                                         two_same_cubes, pair, &truth, &first);
    for (size_t max = 1; max <= 4; max += 3) {
        pf_tracker_options to;
        pf_tracker_options_default(&to);
        assert_int_equal(to.max_followed, 4);
        to.max_followed = max;
        pf_tracker *tr;
        assert_int_equal(pf_tracker_new(d, &to, &tr), PF_OK);
        pf_detections *r;
        pf_image_view f0 = pan_frame(px, W, 0, VX, VY);
        assert_int_equal(pf_tracker_detect(tr, &f0, NULL, &r), PF_OK);
        assert_int_equal(r->n_objects, first->n_objects); /* a whole look: pf_detect's */
        pf_detections_free(r);
        size_t cubes_seen = 0;
        for (int t = 1; t < FRAMES; t++) {
            pf_image_view f = pan_frame(px, W, t, VX, VY);
            assert_int_equal(pf_tracker_detect(tr, &f, NULL, &r), PF_OK);
            check_objects(r, 320, 240);
            pf_tracker_stats st;
            pf_tracker_get_stats(tr, &st);
            assert_true(st.last_look != PF_LOOK_WHOLE);
            assert_true(r->n_objects <= max && st.n_followed == r->n_objects);
            /* Distinct cubes of the scene, best first. */
            int seen[PF_TRACKER_MAX_FOLLOWED];
            for (size_t i = 0; i < r->n_objects; i++) {
                seen[i] = truth_cube(&r->objects[i], &truth, t * VX, t * VY);
                for (size_t k = 0; k < i; k++)
                    assert_true(seen[i] < 0 || seen[i] != seen[k]);
                if (i > 0)
                    assert_true(r->objects[i - 1].score >= r->objects[i].score);
                cubes_seen += seen[i] >= 0;
            }
            pf_detections_free(r);
        }
        pf_tracker_stats st;
        pf_tracker_get_stats(tr, &st);
        print_message("tracker, seed %llu, following up to %zu: %zu cubes seen in %d frames, "
                      "%zu whole and %zu tracked looks\n", (unsigned long long)seed, max,
                      cubes_seen, FRAMES - 1, st.whole_looks, st.tracked_looks);
        assert_int_equal(st.whole_looks, 1); /* the first frame's */
        /* Each followed cube is kept in every frame: one a frame, or two. */
        assert_int_equal(cubes_seen, (size_t)(FRAMES - 1) * (max == 1 ? 1 : 2));
        pf_tracker_free(tr);
    }
    pf_detections_free(first);
    free(px);
    pf_detector_free(d);
}

/* A bundle with a re-ranker: round trip, checks, and what it does to the candidates. */
static void test_reranker(void **state)
{
    (void)state;
    pf_detector *base = load_default();
    pf_detector_desc bd;
    pf_detector_describe(base, &bd);
    pf_svm_model *r = small_reranker(554, "1 -1");
    pf_detector *d = with_reranker(base, r, 60, 1.6, 1, 0.7, PF_OK);
    /* Through a buffer and back: the same bytes, the same parameters. */
    size_t written;
    char *text = round_trip(d, &written);
    pf_detector *back;
    assert_int_equal(pf_detector_load_buffer(text, written, &back), PF_OK);
    pf_detector_desc desc;
    pf_detector_describe(back, &desc);
    assert_non_null(desc.reranker);
    assert_int_equal(desc.rerank_pool, 60);
    assert_true(desc.rerank_context == 1.6 && desc.rerank_scale == 1 && desc.rerank_offset == 0.7);
    pf_detector_free(back);
    /* Its line without its section, its section without its line, a bad pool: refused. */
    const char *pools[] = {"rerank 0 1.6 1 0.7\n", "rerank 12.5 1.6 1 0.7\n", "rerank 5000 1.6 1 0.7\n",
                           "rerank 60 1.6 1\n", "rerank 60 nan 1 0.7\n"};
    refuses_lines(text, written, "rerank 60 ", pools, sizeof pools / sizeof pools[0], base,
                  "rerank 60 1.6 1 0.7\n");
    /* A model wider than the features, or without the corner label; parameters out of range. */
    pf_svm_model *wide = small_reranker(555, "1 -1"), *unlabelled = small_reranker(554, "2 -1");
    with_reranker(base, wide, 60, 1.6, 1, 0, PF_ERR_MISMATCH);
    with_reranker(base, unlabelled, 60, 1.6, 1, 0, PF_ERR_MISMATCH);
    with_reranker(base, bd.corner_svm, 60, 1.6, 1, 0, PF_ERR_MISMATCH); /* one descriptor only */
    with_reranker(base, r, 0, 1.6, 1, 0, PF_ERR_ARG);
    with_reranker(base, r, PF_DETECTOR_MAX_RERANK_POOL + 1, 1.6, 1, 0, PF_ERR_ARG);
    with_reranker(base, r, 60, 1.0, 1, 0, PF_ERR_ARG);
    with_reranker(base, r, 60, NAN, 1, 0, PF_ERR_ARG);
    with_reranker(base, r, 60, 1.6, 0, 0, PF_ERR_ARG);
    with_reranker(base, r, 60, 1.6, 1, INFINITY, PF_ERR_ARG);

    /* Detection: at most the level's candidates, the re-ranker's order within each level, and
     * its calibration applied (offset and scale move every confidence alike); the same on
     * threads. */
    pf_image_view v;
    uint8_t *px = rendered_scene(23, 640, 480, &v);
    pf_detect_options o;
    pf_detect_options_default(&o);
    pf_detections *plain_r, *one, *shifted, *threaded;
    assert_int_equal(pf_detect(base, &v, &o, &plain_r), PF_OK);
    assert_int_equal(pf_detect(d, &v, &o, &one), PF_OK);
    pf_detector *d2 = with_reranker(base, r, 60, 1.6, 2, 5, PF_OK);
    assert_int_equal(pf_detect(d2, &v, &o, &shifted), PF_OK);
    o.threads = 3;
    assert_int_equal(pf_detect(d, &v, &o, &threaded), PF_OK);
    size_t per_level = o.max_candidates + o.extra_candidates;
    assert_true(one->n_candidates <= one->n_levels * per_level);
    assert_int_equal(shifted->n_candidates, one->n_candidates);
    assert_int_equal(threaded->n_candidates, one->n_candidates);
    int differs = one->n_candidates != plain_r->n_candidates;
    for (size_t k = 0; k < one->n_candidates; k++) {
        const pf_candidate *a = &one->candidates[k], *b = &shifted->candidates[k];
        assert_true(a->x == b->x && a->y == b->y);
        /* confidence = scale x decision + offset */
        assert_true(fabs((b->confidence - 5) - 2 * (a->confidence - 0.7)) < 1e-9 * (1 + fabs(b->confidence)));
        const pf_candidate *t = &threaded->candidates[k];
        assert_true(t->x == a->x && t->y == a->y && t->confidence == a->confidence);
        if (!differs)
            differs = a->x != plain_r->candidates[k].x || a->confidence != plain_r->candidates[k].confidence;
    }
    assert_true(differs);
    /* Within a level (consecutive runs), strongest first. */
    size_t descending = 0;
    for (size_t k = 1; k < one->n_candidates; k++)
        descending += one->candidates[k].confidence <= one->candidates[k - 1].confidence;
    assert_true(descending + one->n_levels >= one->n_candidates);
    check_objects(one, v.width, v.height);
    pf_detections_free(plain_r);
    pf_detections_free(one);
    pf_detections_free(shifted);
    pf_detections_free(threaded);

    /* The features themselves: the level's descriptor first, and bad arguments refused. */
    pf_features *bank;
    assert_int_equal(pf_features_new(&bd.features, &bank), PF_OK);
    size_t dim = pf_features_dim(bank);
    pf_image *gray;
    assert_int_equal(pf_intensity(&v, &gray), PF_OK);
    pf_candidate pts[2] = {{100.4, 200.6, 1, -1}, {-3, 1e4, 0, -1}};
    float *f = malloc(4 * dim * sizeof *f), *at = malloc(dim * sizeof *at);
    assert_int_equal(pf_rerank_features(bank, gray, 1.6, pts, 2, f, 4 * dim), PF_OK);
    pf_feature_map *map;
    assert_int_equal(pf_feature_map_new(bank, gray, &map), PF_OK);
    assert_int_equal(pf_feature_map_at(map, 100, 201, at, dim), PF_OK);
    assert_memory_equal(f, at, dim * sizeof *f);
    assert_int_equal(pf_feature_map_at(map, 0, gray->height - 1, at, dim), PF_OK); /* clamped */
    assert_memory_equal(f + 2 * dim, at, dim * sizeof *f);
    pf_feature_map_free(map);
    assert_int_equal(pf_rerank_features(bank, gray, 1.6, pts, 2, f, 4 * dim - 1), PF_ERR_SIZE);
    assert_int_equal(pf_rerank_features(bank, gray, 1.0, pts, 2, f, 4 * dim), PF_ERR_ARG);
    assert_int_equal(pf_rerank_features(NULL, gray, 1.6, pts, 2, f, 4 * dim), PF_ERR_NULL);
    assert_int_equal(pf_rerank_features(bank, gray, 1.6, NULL, 2, f, 4 * dim), PF_ERR_NULL);
    pts[1].x = NAN;
    assert_int_equal(pf_rerank_features(bank, gray, 1.6, pts, 2, f, 4 * dim), PF_ERR_ARG);
    assert_int_equal(pf_rerank_features(bank, gray, 1.6, pts, 0, NULL, 0), PF_OK);
    free(f);
    free(at);
    pf_image_free(gray);
    pf_features_free(bank);
    free(px);
    free(text);
    pf_svm_free(r);
    pf_svm_free(wide);
    pf_svm_free(unlabelled);
    pf_detector_free(d);
    pf_detector_free(d2);
    pf_detector_free(base);
}

/* ---- part types ------------------------------------------------------------------------- */

/* A small three-class RBF model over the level's descriptor (labels as given, max_index 277 or
 * more). */
static pf_svm_model *small_typer(const char *labels, int max_index)
{
    char text[1024];
    snprintf(text, sizeof text,
             "svm_type c_svc\nkernel_type rbf\ngamma 1\nnr_class 3\ntotal_sv 3\nrho 0.1 -0.2 0.05\n"
             "label %s\nnr_sv 1 1 1\nSV\n"
             "1 0.5 1:0.2 30:0.3 %d:0.1\n-1 0.7 5:0.4 200:0.2\n-0.5 -0.7 10:0.3 270:0.3\n",
             labels, max_index);
    return svm_from_text(text);
}

static pf_detector *with_types(const pf_detector *base, const pf_svm_model *m, double margin,
                               enum pf_status want)
{
    pf_detector_desc desc;
    assert_int_equal(pf_detector_describe(base, &desc), PF_OK);
    desc.type_svm = m;
    desc.type_margin = margin;
    return detector_from(&desc, want);
}

/* The type rule, from exact decision values: the class that wins each of its pairwise
 * decisions by more than the margin. *close: some decision lies within 1e-4 of a bound, where
 * fast mode's floats may decide otherwise. */
static int type_by_rule(const pf_svm_model *m, const float *x, size_t dim, double margin, int *close)
{
    pf_svm_info info;
    pf_svm_get_info(m, &info);
    double xd[512], dec[64];
    for (size_t j = 0; j < dim; j++)
        xd[j] = x[j];
    assert_int_equal(pf_svm_predict_values_dense(m, xd, dim, dec, 64, NULL), PF_OK);
    size_t k = info.nr_class;
    for (size_t a = 0; a < k; a++) {
        double least = INFINITY;
        size_t p = 0;
        for (size_t b = 0; b < k; b++)
            for (size_t e = b + 1; e < k; e++, p++) {
                if (b == a)
                    least = fmin(least, dec[p]);
                if (e == a)
                    least = fmin(least, -dec[p]);
            }
        if (fabs(least - margin) < 1e-4)
            *close = 1;
        if (least > margin)
            return info.labels[a];
    }
    return -1;
}

/* The shipped bundle's part-type SVM, a bundle with another one: round trip, checks, the rule
 * each candidate's type follows, and that an SVM sure of nothing changes nothing. */
static void test_part_types(void **state)
{
    (void)state;
    pf_detector *typed = load_default();
    pf_detector_desc bd;
    pf_detector_describe(typed, &bd);
    assert_non_null(bd.type_svm);
    pf_detector *plain = with_types(typed, NULL, 0, PF_OK);
    pf_svm_model *small = small_typer("0 1 2", 277);
    pf_detector *d = with_types(plain, small, 0.25, PF_OK);

    /* Through a buffer and back: the same bytes and margin. */
    size_t written;
    char *text = round_trip(d, &written);
    pf_detector *back;
    assert_int_equal(pf_detector_load_buffer(text, written, &back), PF_OK);
    pf_detector_desc desc;
    pf_detector_describe(back, &desc);
    assert_non_null(desc.type_svm);
    assert_true(desc.type_margin == 0.25);
    pf_detector_free(back);
    /* Its line without its section, its section without its line, bad lines: refused. */
    const char *lines[] = {"types -1\n", "types nan\n", "types\n", "types 1 2\n", "types inf\n"};
    refuses_lines(text, written, "types 0.25\n", lines, sizeof lines / sizeof lines[0], plain, "types 0.5\n");
    assert_non_null(strstr(text, "section type_svm "));
    /* Margins out of range; models that cannot type the cube's points. */
    with_types(plain, small, -0.1, PF_ERR_ARG);
    with_types(plain, small, NAN, PF_ERR_ARG);
    with_types(plain, small, INFINITY, PF_ERR_ARG);
    pf_svm_model *odd = small_typer("0 1 7", 277), *wide = small_typer("0 1 2", 278);
    with_types(plain, odd, 0.5, PF_ERR_MISMATCH);         /* no cube point has type 7 */
    with_types(plain, wide, 0.5, PF_ERR_MISMATCH);        /* more features than the descriptor */
    with_types(plain, bd.corner_svm, 0.5, PF_ERR_MISMATCH); /* labels 1 and -1 */

    /* The shipped SVM on a level: each candidate's type follows the rule, computed here from
     * the descriptors and exact decision values; without types every candidate is any type,
     * at the same place with the same confidence. */
    pf_image_view v;
    uint8_t *px = rendered_scene(77, 320, 240, &v);
    pf_image *gray;
    assert_int_equal(pf_intensity(&v, &gray), PF_OK);
    pf_detect_options o;
    pf_detect_options_default(&o);
    size_t n = o.max_candidates + o.extra_candidates, got, got_any;
    assert_true(n <= 64);
    pf_candidate c[64], any[64];
    assert_int_equal(pf_detector_level_candidates(typed, gray, &o, n, c, &got, NULL), PF_OK);
    o.part_types = 0;
    assert_int_equal(pf_detector_level_candidates(typed, gray, &o, n, any, &got_any, NULL), PF_OK);
    o.part_types = 1;
    assert_int_equal(got, got_any);
    pf_features *bank;
    assert_int_equal(pf_features_new(&bd.features, &bank), PF_OK);
    size_t dim = pf_features_dim(bank);
    pf_feature_map *map;
    assert_int_equal(pf_feature_map_new(bank, gray, &map), PF_OK);
    float *x = malloc(n * dim * sizeof *x), *at = malloc(dim * sizeof *at);
    assert_int_equal(pf_feature_map_at_points(map, c, got, x, n * dim), PF_OK);
    size_t n_typed = 0, n_close = 0;
    for (size_t k = 0; k < got; k++) {
        assert_true(c[k].x == any[k].x && c[k].y == any[k].y && c[k].confidence == any[k].confidence);
        assert_int_equal(any[k].type, -1);
        int close = 0, want = type_by_rule(bd.type_svm, x + k * dim, dim, bd.type_margin, &close);
        if (close)
            n_close++;
        else
            assert_int_equal(c[k].type, want);
        n_typed += c[k].type >= 0;
    }
    assert_true(n_typed > 0 && n_close < got / 4 + 1);
    /* The descriptor at a point is the nearest pixel's, clamped to the image. */
    assert_int_equal(pf_feature_map_at(map, (size_t)lround(c[0].x), (size_t)lround(c[0].y), at, dim), PF_OK);
    assert_memory_equal(x, at, dim * sizeof *x);
    pf_candidate out[2] = {{-7.2, 1e9, 0, -1}, {0, 0, 0, -1}};
    assert_int_equal(pf_feature_map_at_points(map, out, 1, x, dim), PF_OK);
    assert_int_equal(pf_feature_map_at(map, 0, gray->height - 1, at, dim), PF_OK);
    assert_memory_equal(x, at, dim * sizeof *x);
    assert_int_equal(pf_feature_map_at_points(map, out, 2, x, 2 * dim - 1), PF_ERR_SIZE);
    assert_int_equal(pf_feature_map_at_points(NULL, out, 2, x, 2 * dim), PF_ERR_NULL);
    assert_int_equal(pf_feature_map_at_points(map, NULL, 2, x, 2 * dim), PF_ERR_NULL);
    assert_int_equal(pf_feature_map_at_points(map, out, 0, NULL, 0), PF_OK);
    out[1].y = NAN;
    assert_int_equal(pf_feature_map_at_points(map, out, 2, x, 2 * dim), PF_ERR_ARG);

    /* A type SVM sure of nothing (a huge margin) detects what no type SVM does, and what the
     * shipped bundle does with types turned off. */
    pf_detector *unsure = with_types(plain, bd.type_svm, 1e6, PF_OK);
    pf_detections *r_unsure, *r_plain, *r_off;
    assert_int_equal(pf_detect(unsure, &v, &o, &r_unsure), PF_OK);
    assert_int_equal(pf_detect(plain, &v, &o, &r_plain), PF_OK);
    o.part_types = 0;
    assert_int_equal(pf_detect(typed, &v, &o, &r_off), PF_OK);
    const pf_detections *rs[2] = {r_unsure, r_off};
    for (int i = 0; i < 2; i++) {
        assert_int_equal(rs[i]->n_objects, r_plain->n_objects);
        assert_int_equal(rs[i]->n_candidates, r_plain->n_candidates);
        for (size_t k = 0; k < r_plain->n_candidates; k++)
            assert_int_equal(rs[i]->candidates[k].type, -1);
        for (size_t k = 0; k < r_plain->n_objects; k++) {
            assert_true(rs[i]->objects[k].score == r_plain->objects[k].score);
            assert_memory_equal(rs[i]->objects[k].points, r_plain->objects[k].points,
                                sizeof r_plain->objects[k].points);
        }
    }
    pf_detections_free(r_unsure);
    pf_detections_free(r_plain);
    pf_detections_free(r_off);
    pf_detector_free(unsure);
    pf_feature_map_free(map);
    pf_features_free(bank);
    pf_image_free(gray);
    free(x);
    free(at);
    free(px);
    free(text);
    pf_svm_free(small);
    pf_svm_free(odd);
    pf_svm_free(wide);
    pf_detector_free(d);
    pf_detector_free(plain);
    pf_detector_free(typed);
}

static void test_detect_bad_input(void **state)
{
    (void)state;
    pf_detector *d = load_default();
    uint8_t px[64 * 64] = {0};
    pf_image_view v = {px, 64, 64, 64, PF_GRAY8};
    pf_detections *r = (pf_detections *)px;
    pf_detect_options o;
    pf_detect_options_default(&o);
    assert_int_equal(pf_detect(NULL, &v, &o, &r), PF_ERR_NULL);
    assert_null(r);
    assert_int_equal(pf_detect(d, NULL, &o, &r), PF_ERR_NULL);
    assert_int_equal(pf_detect(d, &v, &o, NULL), PF_ERR_NULL);
    pf_image_view bad = v;
    bad.stride = 10;
    assert_int_equal(pf_detect(d, &bad, &o, &r), PF_ERR_SIZE);
    bad = v;
    bad.format = (enum pf_pixel_format)42;
    assert_int_equal(pf_detect(d, &bad, &o, &r), PF_ERR_FORMAT);
    o.min_size = NAN;
    assert_int_equal(pf_detect(d, &v, &o, &r), PF_ERR_ARG);
    pf_detect_options_default(&o);
    o.level_ratio = 1;
    assert_int_equal(pf_detect(d, &v, &o, &r), PF_ERR_ARG);
    pf_detect_options_default(&o);
    o.max_candidates = 0;
    assert_int_equal(pf_detect(d, &v, &o, &r), PF_ERR_ARG);
    pf_detect_options_default(&o);
    o.extra_candidates = 10001;
    assert_int_equal(pf_detect(d, &v, &o, &r), PF_ERR_ARG);
    const double bad_radii[] = {0.5, -1, 65, NAN, INFINITY};
    for (size_t k = 0; k < sizeof bad_radii / sizeof *bad_radii; k++) {
        pf_detect_options_default(&o);
        o.refine_radius = bad_radii[k];
        assert_int_equal(pf_detect(d, &v, &o, &r), PF_ERR_ARG);
    }
    /* A flat image is fine: nothing in it. */
    pf_detect_options_default(&o);
    assert_int_equal(pf_detect(d, &v, &o, &r), PF_OK);
    assert_int_equal(r->n_objects, 0);
    pf_detections_free(r);
    /* An image too small for any pyramid level: no levels, no objects, no error. */
    pf_image_view tiny = {px, 8, 8, 8, PF_GRAY8};
    o.max_size = 0.2;
    assert_int_equal(pf_detect(d, &tiny, &o, &r), PF_OK);
    assert_int_equal(r->n_objects, 0);
    pf_detections_free(r);
    pf_detections_free(NULL);
    pf_detector_free(d);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_bundle_round_trip),
        cmocka_unit_test(test_hostile_bundles),
        cmocka_unit_test(test_detects_rendered_cubes),
        cmocka_unit_test(test_level_test_options),
        cmocka_unit_test(test_threads_share_a_detector),
        cmocka_unit_test(test_levels_on_threads),
        cmocka_unit_test(test_q16_detector),
        cmocka_unit_test(test_pyramid_levels),
        cmocka_unit_test(test_level_candidates),
        cmocka_unit_test(test_detect_window),
        cmocka_unit_test(test_tracking),
        cmocka_unit_test(test_tracker),
        cmocka_unit_test(test_tracker_several),
        cmocka_unit_test(test_tracker_spread),
        cmocka_unit_test(test_reranker),
        cmocka_unit_test(test_part_types),
        cmocka_unit_test(test_detect_bad_input),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
