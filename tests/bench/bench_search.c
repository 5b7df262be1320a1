/* Correspondence search figures: for 10 to 200 candidates, the median and worst time, the fits
 * evaluated, and what trying every assignment would cost (the paper's formula). */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "bench.h"
#include "partfit.h"

#define TEST_RNG_SEED 0xbb67ae8584caa73bull
#include "../rand.h"

/*
 * An instance: the corners of one box of a pf_synth scene (perspective, any viewpoint and
 * proportions; corners out of view or behind other boxes missing, at least min_seen of the 7
 * in view), a pixel of noise, among
 * clutter spread over the 640 x 480 image. Confidences like a part detector's margins: the
 * box's corners N(1, 0.5), clutter N(clutter_mean, 0.7) - with clutter_mean -0.5 one in ten
 * clutter candidates passes 0.5; with 0 ("hard"), a quarter. Each candidate's type is left
 * as the index of the corner it is (-1 clutter), for run() to turn into a part type.
 */
static uint64_t scene_seed = 5000000;

static size_t instance(size_t n, double clutter_mean, int min_seen, pf_candidate *c)
{
    static unsigned char *pixels;
    uint64_t seed = scene_seed;
    pf_synth_params sp;
    pf_synth_params_default(&sp);
    sp.effects = 0;
    sp.p_empty = sp.p_impossible = 0;
    sp.min_cubes = sp.max_cubes = 1;
    if (!pixels)
        pixels = malloc(sp.width * sp.height);
    size_t k = 0;
    for (;;) {
        pf_synth_truth t;
        if (pf_synth_render(&sp, seed++, PF_GRAY8, pixels, sp.width, &t) != PF_OK ||
            t.n_objects == 0)
            continue;
        scene_seed = seed;
        const pf_synth_object *o = &t.objects[0];
        int seen = 0;
        for (int j = 0; j < 7; j++)
            seen += o->visible[j] != 0;
        if (seen < min_seen)
            continue;
        for (int j = 0; j < 7 && k < n; j++)
            if (o->visible[j])
                c[k++] = (pf_candidate){o->corners[j][0] + nrand(), o->corners[j][1] + nrand(),
                                        1 + 0.5 * nrand(), j};
        break;
    }
    while (k < n)
        c[k++] = (pf_candidate){640 * urand(), 480 * urand(), clutter_mean + 0.7 * nrand(), -1};
    for (size_t i = n; i-- > 1;) {
        size_t j = (size_t)(urand() * (double)(i + 1));
        pf_candidate t = c[i];
        c[i] = c[j];
        c[j] = t;
    }
    return n;
}

/*
 * Part types as the detector's type SVM gives them (make eval's eval_levels: 80% of the corners
 * typed, 91% of those rightly): a candidate is typed with chance 0.8, a corner rightly with
 * chance 0.91 (else one of the two other types), clutter as the cube's points are (the front
 * vertex 1 in 7, the others 3 in 7). From a stream of its own, so that typed runs replay the
 * untyped runs' instances.
 */
static uint64_t type_state = 0x3c6ef372fe94f82bull;

static double type_rand(void)
{
    uint64_t saved = rng_state;
    rng_state = type_state;
    double u = urand();
    type_state = rng_state;
    rng_state = saved;
    return u;
}

static int part_type(int corner)
{
    static const int corner_type[7] = {0, 1, 2, 1, 2, 1, 2}; /* the cube models' types */
    if (type_rand() >= 0.8)
        return -1;
    if (corner < 0) {
        double u = type_rand() * 7;
        return u < 1 ? 0 : u < 4 ? 1 : 2;
    }
    int t = corner_type[corner];
    return type_rand() < 0.91 ? t : (t + 1 + (type_rand() < 0.5)) % 3;
}

static int by_value(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}

static void run(const char *prefix, pf_shape *shape, double clutter_mean, int min_seen,
                int typed, int trials)
{
    const size_t sizes[] = {10, 20, 50, 100, 200};
    pf_search_params p;
    pf_search_params_default(&p);
    for (size_t s = 0; s < sizeof sizes / sizeof sizes[0]; s++) {
        size_t n = sizes[s];
        double *ms = malloc((size_t)trials * sizeof *ms), fits = 0;
        pf_candidate *c = malloc(n * sizeof *c);
        int found = 0;
        for (int t = 0; t < trials; t++) {
            instance(n, clutter_mean, min_seen, c);
            for (size_t i = 0; i < n; i++)
                c[i].type = typed ? part_type(c[i].type) : -1;
            pf_detection det;
            size_t nd;
            pf_search_stats st;
            double t0 = bench_now_ms();
            pf_search(shape, c, n, &p, &det, 1, &nd, &st);
            ms[t] = bench_now_ms() - t0;
            fits += st.fits;
            found += nd > 0;
        }
        qsort(ms, (size_t)trials, sizeof *ms, by_value);
        char name[96];
        snprintf(name, sizeof name, "%s.n%zu_median_ms", prefix, n);
        bench_print(name, ms[trials / 2]);
        snprintf(name, sizeof name, "%s.n%zu_worst_ms", prefix, n);
        bench_print(name, ms[trials - 1]);
        snprintf(name, sizeof name, "%s.n%zu_fits", prefix, n);
        bench_print(name, fits / trials);
        snprintf(name, sizeof name, "%s.n%zu_brute_force_count", prefix, n);
        bench_print(name, pf_search_count(7, n, p.max_missing));
        snprintf(name, sizeof name, "%s.n%zu_found", prefix, n);
        bench_print(name, (double)found / trials);
        free(ms);
        free(c);
    }
}

int main(void)
{
    pf_shape *s2, *s3;
    if (pf_shape_load_file("models/cube2d.shape", &s2) != PF_OK)
        pf_shape_cube(2, &s2);
    if (pf_shape_load_file("models/cube3d.shape", &s3) != PF_OK)
        pf_shape_cube(3, &s3);
    /* The shipped models; views with up to 2 corners hidden, then only complete views; the
     * 3D model; clutter as confident as a quarter of the corners. */
    uint64_t at_2d[2] = {scene_seed, rng_state};
    run("search", s2, -0.5, 5, 0, 20);
    run("search_complete", s2, -0.5, 7, 0, 20);
    uint64_t at_3d[2] = {scene_seed, rng_state};
    run("search3d", s3, -0.5, 5, 0, 20);
    run("search3d_complete", s3, -0.5, 7, 0, 20);
    run("search_hard", s2, 0, 5, 0, 10);
    /* The first and the third on the same instances, their candidates typed. */
    scene_seed = at_2d[0];
    rng_state = at_2d[1];
    run("search_typed", s2, -0.5, 5, 1, 20);
    scene_seed = at_3d[0];
    rng_state = at_3d[1];
    run("search3d_typed", s3, -0.5, 5, 1, 20);
    pf_shape_free(s2);
    pf_shape_free(s3);
    return 0;
}
