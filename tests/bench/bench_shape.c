/* Shape model figures: fit speed, EM time, and how well the score tells possible cubes from
 * impossible ones (ROC AUC) for 2D and 3D models, with how the models cover viewpoints. */
#include <math.h>
#include <stdbool.h>
#include <stdlib.h>
#include <string.h>

#include "bench.h"
#include "partfit.h"

#define TEST_RNG_SEED 0x6a09e667f3bcc908ull
#include "../rand.h"

static pf_shape *load_or_ideal(const char *path, size_t dim)
{
    pf_shape *s;
    if (pf_shape_load_file(path, &s) == PF_OK)
        return s;
    fprintf(stderr, "bench_shape: %s not found, using the ideal cube\n", path);
    return pf_shape_cube(dim, &s) == PF_OK ? s : NULL;
}

/* 7-point fits: the closed form alone, and the model's score. */
static void fit_speed(void)
{
    enum { N = 1 << 12 };
    static double model[7 * 2], pts[N][14], w[7];
    for (int j = 0; j < 14; j++)
        model[j] = 2 * urand() - 1;
    for (int j = 0; j < 7; j++)
        w[j] = 1 + urand();
    for (int k = 0; k < N; k++)
        for (int j = 0; j < 14; j++)
            pts[k][j] = 100 * model[j] + 50 + nrand();
    pf_affine_result r;
    double sink = 0, t0 = bench_now_ms();
    long count = 0;
    while (bench_now_ms() - t0 < 300)
        for (int k = 0; k < N; k++, count++) {
            pf_affine_fit(2, 7, model, pts[k], NULL, w, &r);
            sink += r.chi2;
        }
    double fits = count / ((bench_now_ms() - t0) * 1e-3);
    pf_shape *cube;
    pf_shape_cube(2, &cube);
    pf_shape_result sr;
    t0 = bench_now_ms();
    count = 0;
    while (bench_now_ms() - t0 < 300)
        for (int k = 0; k < N; k++, count++) {
            pf_shape_fit(cube, pts[k], NULL, &sr);
            sink += sr.affine.chi2;
        }
    double scores = count / ((bench_now_ms() - t0) * 1e-3);
    pf_shape_free(cube);
    bench_print("shape.fits_per_s", fits);
    bench_print("shape.scores_per_s", scores);
    if (sink == 12345)
        printf("\n");
}

/* EM on 1000 examples of a known model (the cube template, noise, a tenth of the points
 * missing), from the factorisation's start. */
static void em_time(void)
{
    pf_shape *cube;
    pf_shape_cube(2, &cube);
    pf_shape_desc d;
    pf_shape_describe(cube, &d);
    pf_shape_free(cube);
    enum { N = 1000 };
    static pf_object_annotation ex[N];
    for (int i = 0; i < N; i++) {
        double t = 2 * M_PI * urand(), s = 30 + 100 * urand(), k = 0.7 + 0.6 * urand();
        double A[2][3] = {{s * cos(t), -s * k * sin(t), 300}, {s * sin(t), s * k * cos(t), 200}};
        double scale = sqrt(s * s * k);
        memset(&ex[i], 0, sizeof ex[i]);
        ex[i].n_parts = 7;
        for (int j = 0; j < 7; j++) {
            for (int r = 0; r < 2; r++)
                ex[i].parts[j][r] = A[r][0] * d.points[j][0] + A[r][1] * d.points[j][1] +
                                    A[r][2] + scale * (j ? 0.03 : 0.06) * nrand();
            ex[i].visible[j] = urand() > 0.1;
        }
    }
    pf_shape_learn_params p;
    pf_shape_learn_params_default(&p);
    pf_shape_learn_info info;
    memset(&info, 0, sizeof info);
    pf_shape *learnt;
    double t0 = bench_now_ms();
    if (pf_shape_learn(ex, N, &p, NULL, &learnt, &info) != PF_OK)
        return;
    double ms = bench_now_ms() - t0;
    pf_shape_free(learnt);
    bench_print("shape.em_1000_ms", ms);
    bench_print("shape.em_1000_iterations", info.iterations);
}

/* Area under the ROC curve: the chance a possible set outscores an impossible one. */
static double auc(const double *pos, size_t np, const double *neg, size_t nn)
{
    double wins = 0;
    for (size_t i = 0; i < np; i++)
        for (size_t k = 0; k < nn; k++)
            wins += pos[i] > neg[k] ? 1 : pos[i] == neg[k] ? 0.5 : 0;
    return np && nn ? wins / ((double)np * (double)nn) : NAN;
}

static int by_value(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}

/*
 * Possible against impossible, on pf_synth's scenes (perspective, boxes of many proportions,
 * many viewpoints): every box with at least 5 of its 7 corners in view is a possible set (the
 * hidden ones missing); every impossible figure (corners moved so that the three edges of each
 * direction are far from meeting in a vanishing point) with all 7 corners in view is an
 * impossible set - with corners missing, what makes it impossible may be what is missing.
 * Then how well each model fits the possible sets: the median chi2 per observed point.
 */
static void possible_vs_impossible(void)
{
    pf_shape *models[4] = {load_or_ideal("models/cube2d.shape", 2),
                           load_or_ideal("models/cube3d.shape", 3), NULL, NULL};
    pf_shape_cube(2, &models[2]);
    pf_shape_cube(3, &models[3]);
    const char *names[4] = {"2d", "3d", "ideal_2d", "ideal_3d"};
    pf_synth_params sp;
    pf_synth_params_default(&sp);
    sp.width = 160;
    sp.height = 120;
    sp.effects = 0;
    sp.p_empty = 0;
    sp.p_impossible = 0.5;
    enum { SCENES = 2000, MAX = 3 * SCENES };
    static double pos[4][MAX], neg[4][MAX], chi[4][MAX];
    size_t np = 0, nn = 0;
    unsigned char *pixels = malloc(sp.width * sp.height);
    for (uint64_t seed = 0; seed < SCENES && np < MAX - 8 && nn < MAX - 8; seed++) {
        pf_synth_truth t;
        if (pf_synth_render(&sp, 1000000 + seed, PF_GRAY8, pixels, sp.width, &t) != PF_OK)
            continue;
        for (size_t k = 0; k < t.n_objects; k++) {
            const pf_synth_object *o = &t.objects[k];
            int seen = 0;
            for (int j = 0; j < 7; j++)
                seen += o->visible[j] != 0;
            if (o->is_cube ? seen < 5 : seen < 7)
                continue;
            for (int m = 0; m < 4; m++) {
                pf_shape_result r;
                double score = -INFINITY, chi2 = INFINITY;
                if (pf_shape_fit(models[m], &o->corners[0][0], o->visible, &r) == PF_OK) {
                    score = r.score;
                    chi2 = r.affine.chi2;
                }
                if (o->is_cube) {
                    pos[m][np] = score;
                    chi[m][np] = chi2 / seen;
                } else {
                    neg[m][nn] = score;
                }
            }
            o->is_cube ? np++ : nn++;
        }
    }
    free(pixels);
    bench_print("shape.auc_sets_possible", (double)np);
    bench_print("shape.auc_sets_impossible", (double)nn);
    for (int m = 0; m < 4; m++) {
        char name[64];
        snprintf(name, sizeof name, "shape.auc_%s", names[m]);
        bench_print(name, auc(pos[m], np, neg[m], nn));
        qsort(chi[m], np, sizeof chi[m][0], by_value);
        snprintf(name, sizeof name, "shape.view_chi2_per_point_%s", names[m]);
        bench_print(name, chi[m][np / 2]);
        pf_shape_free(models[m]);
    }
}

int main(void)
{
    fit_speed();
    em_time();
    possible_vs_impossible();
    return 0;
}
