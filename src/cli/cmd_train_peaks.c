/* partfit train-reranker and train-types: SVMs of a level's peaks, trained with libsvm.
 *
 * The corner SVM learns corners against random, edge and sticker points; on a level, though,
 * the corners compete with that level's other peaks, and the search wants to know which
 * corner a peak is. So these learn from the peaks themselves: each cube of a rendered scene on
 * a level where it measures the training size (as the detector's nearest level would show
 * it), that level's strongest peaks as the detector finds them, each matched to the nearest
 * of the cube's corners in view within 6% of the size.
 *
 *   train-reranker: every peak, labelled a corner (1) or not (-1), described by
 *                   pf_rerank_features() (the level's descriptor and a coarser one's);
 *   train-types:    the peaks that are corners, labelled with their model point's part type
 *                   (the bundle's first shape model), described by the level's descriptor
 *                   (pf_feature_map_at_points), as the detector classifies its candidates. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../train/train.h"
#include "cli.h"

typedef struct peak_training {
    const char *cmd, *model_path, *out;
    size_t n_synth, pool;
    unsigned long long seed;
    double context, C, gamma; /* context: the re-ranker's; 0 for types */
    int folds;
} peak_training;

typedef struct peak_context {
    const peak_training *t;
    const pf_detector *det;
    double train_size;
    const pf_features *bank;
    int types[7];             /* each cube corner's part type (train-types) */
} peak_context;

/* The peaks of one cube's level, labelled, into s: the level's candidates as pf_detect finds
 * them (its defaults). */
static enum pf_status cube_samples(const peak_context *pc, const pf_image *gray,
                                   const pf_synth_object *ob, pf_sample_set *s)
{
    const size_t pool = pc->t->pool;
    double scale = cli_cube_level_scale(ob->corners, ob->visible, pc->train_size, gray->width, gray->height);
    if (scale == 0)
        return PF_OK;
    size_t w = (size_t)lround((double)gray->width * scale), h = (size_t)lround((double)gray->height * scale);
    pf_image *level = NULL;
    pf_feature_map *map = NULL;
    pf_candidate *c = malloc(pool * sizeof *c);
    float *x = malloc(pool * s->dim * sizeof *x);
    enum pf_status st = c && x ? pf_image_resize(gray, w, h, &level) : PF_ERR_NOMEM;
    size_t nc = 0;
    if (st == PF_OK)
        st = pf_detector_level_candidates(pc->det, level, NULL, pool, c, &nc, NULL);
    if (st == PF_OK && pc->t->context > 0)
        st = pf_rerank_features(pc->bank, level, pc->t->context, c, nc, x, pool * s->dim);
    if (st == PF_OK && pc->t->context == 0)
        st = pf_feature_map_new(pc->bank, level, &map);
    if (st == PF_OK && map)
        st = pf_feature_map_at_points(map, c, nc, x, pool * s->dim);
    const double tolerance = 0.06 * pc->train_size;
    for (size_t k = 0; k < nc && st == PF_OK; k++) {
        int nearest = -1;
        double best = tolerance;
        for (int j = 0; j < 7; j++) {
            double cx = (ob->corners[j][0] + 0.5) * scale - 0.5, cy = (ob->corners[j][1] + 0.5) * scale - 0.5;
            double dist = hypot(c[k].x - cx, c[k].y - cy);
            if (ob->visible[j] && dist <= best) {
                best = dist;
                nearest = j;
            }
        }
        if (pc->t->context > 0)
            st = pf_sample_set_add(s, x + k * s->dim, nearest >= 0 ? 1 : -1);
        else if (nearest >= 0)
            st = pf_sample_set_add(s, x + k * s->dim, pc->types[nearest]);
    }
    pf_feature_map_free(map);
    pf_image_free(level);
    free(c);
    free(x);
    return st;
}

/* Renders the scenes, gathers the samples and trains. */
static int train_peaks(const peak_training *t)
{
    pf_detector *det = NULL;
    enum pf_status st = pf_detector_load_file(t->model_path, &det);
    if (st != PF_OK)
        return cli_fail(t->cmd, t->model_path, st);
    pf_detector_desc desc;
    pf_detector_describe(det, &desc);
    peak_context pc = {t, det, desc.train_size, NULL, {0}};
    if (t->context == 0) {
        pf_shape_desc sd;
        pf_shape_describe(desc.shapes[0], &sd);
        for (size_t j = 0; j < 7; j++)
            pc.types[j] = sd.type[j];
        if (sd.n_points != 7 || strcmp(sd.name, "cube") != 0) {
            fprintf(stderr, "partfit %s: %s: the first shape model is not a 7-point cube\n", t->cmd,
                    t->model_path);
            pf_detector_free(det);
            return 1;
        }
    }
    pf_features *bank = NULL;
    st = pf_features_new(&desc.features, &bank);
    pc.bank = bank;
    pf_sample_set s = {0, 0, bank ? (t->context > 0 ? 2 : 1) * pf_features_dim(bank) : 0, NULL, NULL};
    pf_synth_params sp;
    pf_synth_params_default(&sp);
    uint8_t *px = st == PF_OK ? malloc(sp.width * sp.height * 3) : NULL;
    if (st == PF_OK && !px)
        st = PF_ERR_NOMEM;
    for (size_t i = 0; i < t->n_synth && st == PF_OK; i++) {
        pf_synth_truth truth;
        pf_image *gray = NULL;
        st = pf_synth_render(&sp, t->seed + i, PF_RGB8, px, sp.width * 3, &truth);
        pf_image_view view = {px, sp.width, sp.height, sp.width * 3, PF_RGB8};
        if (st == PF_OK)
            st = pf_intensity(&view, &gray);
        for (size_t o = 0; o < truth.n_objects && st == PF_OK; o++)
            if (truth.objects[o].is_cube)
                st = cube_samples(&pc, gray, &truth.objects[o], &s);
        pf_image_free(gray);
    }
    free(px);
    size_t n_sv = 0;
    double accuracy = NAN;
    if (st == PF_OK) {
        /* What was gathered, by label. */
        fprintf(stderr, "%s: %zu peaks:", t->cmd, s.n);
        for (int label = -1; label < PF_MAX_PARTS; label++) {
            size_t count = 0;
            for (size_t i = 0; i < s.n; i++)
                count += s.y[i] == label;
            if (count)
                fprintf(stderr, " %zu labelled %d", count, label);
        }
        fprintf(stderr, "\n");
        st = pf_train_balanced_rbf(&s, t->C, t->gamma, t->folds, t->out, &n_sv, &accuracy);
    }
    int rc = st == PF_OK ? 0 : cli_fail(t->cmd, st == PF_ERR_IO ? t->out : "training", st);
    if (rc == 0 && t->folds > 0)
        fprintf(stderr, "%s: %d-fold cross-validated accuracy %.3f\n", t->cmd, t->folds, accuracy);
    if (rc == 0)
        fprintf(stderr, "wrote %s (%zu SVs)\n", t->out, n_sv);
    pf_sample_set_free(&s);
    pf_features_free(bank);
    pf_detector_free(det);
    return rc;
}

/* The options both commands take; 1 if argv[*i] was one (and consumed), 0 if not. */
static int common_option(int argc, char **argv, int *i, peak_training *t)
{
    const char *a = argv[*i];
    if (*i + 1 >= argc)
        return 0;
    const char *v = argv[*i + 1];
    if (!strcmp(a, "--model"))
        t->model_path = v;
    else if (!strcmp(a, "--synth"))
        t->n_synth = strtoul(v, NULL, 10);
    else if (!strcmp(a, "--synth-seed"))
        t->seed = strtoull(v, NULL, 10);
    else if (!strcmp(a, "--pool"))
        t->pool = strtoul(v, NULL, 10);
    else if (!strcmp(a, "--C"))
        t->C = atof(v);
    else if (!strcmp(a, "--gamma"))
        t->gamma = atof(v);
    else if (!strcmp(a, "--folds"))
        t->folds = atoi(v);
    else if (!strcmp(a, "--out"))
        t->out = v;
    else
        return 0;
    ++*i;
    return 1;
}

static int common_checks(const peak_training *t)
{
    if (t->n_synth == 0 || t->pool == 0 || t->pool > PF_DETECTOR_MAX_RERANK_POOL || !(t->C > 0) ||
        !(t->gamma > 0) || t->folds < 0 || t->folds == 1) {
        fprintf(stderr, "partfit %s: --synth, --pool, --C and --gamma must be positive (pool at most %d), "
                        "--folds 0 or at least 2\n", t->cmd, PF_DETECTOR_MAX_RERANK_POOL);
        return 2;
    }
    return 0;
}

#define COMMON_HELP \
    "  --model FILE        the detector whose corner SVM finds the peaks (default models/cube.pfd)\n" \
    "  --synth N           rendered scenes (default %zu), seeds from --synth-seed (default %llu)\n" \
    "  --pool N            peaks a level (default 60)\n" \
    "  --C C --gamma G     the SVM's parameters (default %g and 1)\n" \
    "  --folds K           report the K-fold cross-validated accuracy first (default %d; 0 skips)\n" \
    "  --out FILE          the model (default %s)\n"

int cmd_train_reranker(int argc, char **argv)
{
    peak_training t = {"train-reranker", "models/cube.pfd", "rerank.model", 150, 60, 300000, 1.6, 4, 1, 0};
    for (int i = 1; i < argc; i++) {
        if (!strcmp(argv[i], "--help")) {
            printf("usage: partfit train-reranker [--model cube.pfd] [--synth N] --out rerank.model\n"
                   "Trains the re-ranker of the detector's candidates (libsvm C-SVC, RBF kernel; label 1 = a\n"
                   "cube's corner) on the strongest peaks of rendered scenes, each cube on a level where it\n"
                   "measures the bundle's training size. Bundle it with partfit bundle --reranker.\n" COMMON_HELP
                   "  --context C         the coarser descriptor's scale ratio (default 1.6)\n",
                   t.n_synth, t.seed, t.C, t.folds, t.out);
            return 0;
        } else if (common_option(argc, argv, &i, &t)) {
        } else if (i + 1 < argc && !strcmp(argv[i], "--context")) {
            t.context = atof(argv[++i]);
        } else {
            fprintf(stderr, "partfit train-reranker: bad option '%s' (see --help)\n", argv[i]);
            return 2;
        }
    }
    if (!(t.context >= 1.05 && t.context <= 4)) {
        fprintf(stderr, "partfit train-reranker: --context must be 1.05 to 4\n");
        return 2;
    }
    int rc = common_checks(&t);
    return rc ? rc : train_peaks(&t);
}

int cmd_train_types(int argc, char **argv)
{
    peak_training t = {"train-types", "models/cube.pfd", "types.model", 600, 60, 400000, 0, 16, 1, 5};
    for (int i = 1; i < argc; i++) {
        if (!strcmp(argv[i], "--help")) {
            printf("usage: partfit train-types [--model cube.pfd] [--synth N] --out types.model\n"
                   "Trains the part-type SVM of the detector's candidates (libsvm C-SVC, RBF kernel, one\n"
                   "class a part type of the bundle's cube model: 0 the front vertex, 1 a joined outline\n"
                   "corner, 2 a far one) on the strongest peaks of rendered scenes that lie on a cube's\n"
                   "corner, each cube on a level where it measures the bundle's training size. Bundle it\n"
                   "with partfit bundle --types.\n" COMMON_HELP,
                   t.n_synth, t.seed, t.C, t.folds, t.out);
            return 0;
        } else if (!common_option(argc, argv, &i, &t)) {
            fprintf(stderr, "partfit train-types: bad option '%s' (see --help)\n", argv[i]);
            return 2;
        }
    }
    int rc = common_checks(&t);
    return rc ? rc : train_peaks(&t);
}
