/* partfit train-reranker: the detector's re-ranker of a level's peaks, trained with libsvm.
 *
 * The corner SVM learns corners against random, edge and sticker points; on a level, though,
 * the corners compete with that level's other peaks. So the re-ranker learns from the peaks
 * themselves: each cube of a rendered scene on a level where it measures the training size
 * (as the detector's nearest level would show it), that level's strongest peaks as the
 * detector finds them, each labelled a corner when it lies within 6% of the size of one of
 * the cube's corners in view, described by pf_rerank_features(). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../train/train.h"
#include "cli.h"

static const char usage_text[] =
    "usage: partfit train-reranker [--model cube.pfd] [--synth N] --out rerank.model\n"
    "Trains the re-ranker of the detector's candidates (libsvm C-SVC, RBF kernel; label 1 = a\n"
    "cube's corner) on the strongest peaks of rendered scenes, each cube on a level where it\n"
    "measures the bundle's training size. Bundle it with partfit bundle --reranker.\n"
    "  --model FILE        the detector whose corner SVM finds the peaks (default models/cube.pfd)\n"
    "  --synth N           rendered scenes (default 150), seeds from --synth-seed (default 300000)\n"
    "  --pool N            peaks a level (default 60)\n"
    "  --context C         the coarser descriptor's scale ratio (default 1.6)\n"
    "  --C C --gamma G     the SVM's parameters (default 4 and 1)\n"
    "  --out FILE          the model (default rerank.model)\n";

/* The peaks of one cube's level, labelled, into s: the level's candidates as pf_detect finds
 * them (its defaults). */
static enum pf_status cube_samples(const pf_detector *det, double train_size, const pf_features *bank,
                                   const pf_image *gray, const pf_synth_object *ob, size_t pool,
                                   double context, pf_sample_set *s)
{
    double scale = cli_cube_level_scale(ob->corners, ob->visible, train_size, gray->width, gray->height);
    if (scale == 0)
        return PF_OK;
    size_t w = (size_t)lround((double)gray->width * scale), h = (size_t)lround((double)gray->height * scale);
    pf_image *level = NULL;
    pf_candidate *c = malloc(pool * sizeof *c);
    float *x = malloc(pool * s->dim * sizeof *x);
    enum pf_status st = c && x ? pf_image_resize(gray, w, h, &level) : PF_ERR_NOMEM;
    size_t nc = 0;
    if (st == PF_OK)
        st = pf_detector_level_candidates(det, level, NULL, pool, c, &nc, NULL);
    if (st == PF_OK)
        st = pf_rerank_features(bank, level, context, c, nc, x, pool * s->dim);
    double tolerance = 0.06 * train_size;
    for (size_t k = 0; k < nc && st == PF_OK; k++) {
        double y = -1;
        for (int j = 0; j < 7; j++) {
            double cx = (ob->corners[j][0] + 0.5) * scale - 0.5, cy = (ob->corners[j][1] + 0.5) * scale - 0.5;
            if (ob->visible[j] && hypot(c[k].x - cx, c[k].y - cy) <= tolerance)
                y = 1;
        }
        st = pf_sample_set_add(s, x + k * s->dim, y);
    }
    pf_image_free(level);
    free(c);
    free(x);
    return st;
}

int cmd_train_reranker(int argc, char **argv)
{
    const char *model_path = "models/cube.pfd", *out = "rerank.model";
    size_t n_synth = 150, pool = 60;
    unsigned long long seed = 300000;
    double context = 1.6, C = 4, gamma = 1;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        int v = i + 1 < argc;
        if (!strcmp(a, "--help")) {
            printf("%s", usage_text);
            return 0;
        } else if (v && !strcmp(a, "--model")) {
            model_path = argv[++i];
        } else if (v && !strcmp(a, "--synth")) {
            n_synth = strtoul(argv[++i], NULL, 10);
        } else if (v && !strcmp(a, "--synth-seed")) {
            seed = strtoull(argv[++i], NULL, 10);
        } else if (v && !strcmp(a, "--pool")) {
            pool = strtoul(argv[++i], NULL, 10);
        } else if (v && !strcmp(a, "--context")) {
            context = atof(argv[++i]);
        } else if (v && !strcmp(a, "--C")) {
            C = atof(argv[++i]);
        } else if (v && !strcmp(a, "--gamma")) {
            gamma = atof(argv[++i]);
        } else if (v && !strcmp(a, "--out")) {
            out = argv[++i];
        } else {
            fprintf(stderr, "partfit train-reranker: bad option '%s' (see --help)\n", a);
            return 2;
        }
    }
    if (n_synth == 0 || pool == 0 || pool > PF_DETECTOR_MAX_RERANK_POOL || !(context >= 1.05 && context <= 4) ||
        !(C > 0) || !(gamma > 0)) {
        fprintf(stderr, "partfit train-reranker: --synth, --pool, --context, --C and --gamma must be positive "
                        "(pool at most %d, context 1.05 to 4)\n", PF_DETECTOR_MAX_RERANK_POOL);
        return 2;
    }
    pf_detector *det = NULL;
    enum pf_status st = pf_detector_load_file(model_path, &det);
    if (st != PF_OK)
        return cli_fail("train-reranker", model_path, st);
    pf_detector_desc desc;
    pf_detector_describe(det, &desc);
    pf_features *bank = NULL;
    st = pf_features_new(&desc.features, &bank);
    pf_sample_set s = {0, 0, bank ? 2 * pf_features_dim(bank) : 0, NULL, NULL};
    pf_synth_params sp;
    pf_synth_params_default(&sp);
    uint8_t *px = st == PF_OK ? malloc(sp.width * sp.height * 3) : NULL;
    if (st == PF_OK && !px)
        st = PF_ERR_NOMEM;
    for (size_t i = 0; i < n_synth && st == PF_OK; i++) {
        pf_synth_truth truth;
        pf_image *gray = NULL;
        st = pf_synth_render(&sp, seed + i, PF_RGB8, px, sp.width * 3, &truth);
        pf_image_view view = {px, sp.width, sp.height, sp.width * 3, PF_RGB8};
        if (st == PF_OK)
            st = pf_intensity(&view, &gray);
        for (size_t o = 0; o < truth.n_objects && st == PF_OK; o++)
            if (truth.objects[o].is_cube)
                st = cube_samples(det, desc.train_size, bank, gray, &truth.objects[o], pool, context, &s);
        pf_image_free(gray);
    }
    free(px);
    size_t positives = 0, n_sv = 0;
    for (size_t i = 0; i < s.n; i++)
        positives += s.y[i] > 0;
    if (st == PF_OK) {
        fprintf(stderr, "train-reranker: %zu peaks, %zu of them corners\n", s.n, positives);
        st = pf_train_balanced_rbf(&s, C, gamma, out, &n_sv);
    }
    int rc = st == PF_OK ? 0 : cli_fail("train-reranker", st == PF_ERR_IO ? out : "training", st);
    if (rc == 0)
        fprintf(stderr, "wrote %s (%zu SVs)\n", out, n_sv);
    pf_sample_set_free(&s);
    pf_features_free(bank);
    pf_detector_free(det);
    return rc;
}
