/*
 * Training the corner detector with libsvm: positives at annotated corners, negatives from the
 * rest of the image (random, on strong edges, near misses, and hard negatives mined from the
 * heatmap of an earlier round), C and gamma by cross-validation on a grid, and a linear
 * prefilter for the heatmap's cascade.
 */
#include <libsvm/svm.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "train.h"

void pf_corner_sampling_default(pf_corner_sampling *s)
{
    s->jitter = 1;
    s->neg_random = 40;
    s->neg_edge = 40;
    s->neg_near = 3;
    s->neg_inside = 30;
    s->min_distance = 6;
    s->near_min = 3.5;
    s->near_max = 9;
    s->augment = 1;
    s->seed = 1;
}

void pf_corner_training_default(pf_corner_training *t)
{
    pf_corner_sampling_default(&t->sampling);
    t->C = 0;
    t->gamma = 0;
    t->folds = 5;
    t->cv_subsample = 3000;
    t->loo_subsample = 600;
    t->hard_rounds = 1;
    t->hard_per_image = 15;
    t->max_examples = 9000;
    t->prefilter_recall = 0.995;
    t->log = NULL;
}

/* ---- random numbers (splitmix64: the same sequence everywhere) --------------------------- */

static uint64_t next_u64(uint64_t *state)
{
    uint64_t z = (*state += 0x9e3779b97f4a7c15ull);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return z ^ (z >> 31);
}

static double uniform(uint64_t *state)
{
    return (double)(next_u64(state) >> 11) / 9007199254740992.0;
}

/* ---- sample sets ------------------------------------------------------------------------ */

void pf_sample_set_free(pf_sample_set *set)
{
    free(set->x);
    free(set->y);
    memset(set, 0, sizeof *set);
}

static enum pf_status set_reserve(pf_sample_set *set, size_t more)
{
    if (set->n + more <= set->cap)
        return PF_OK;
    size_t cap = set->cap ? set->cap : 1024;
    while (cap < set->n + more)
        cap *= 2;
    float *x = realloc(set->x, cap * set->dim * sizeof(float));
    if (!x)
        return PF_ERR_NOMEM;
    set->x = x;
    double *y = realloc(set->y, cap * sizeof(double));
    if (!y)
        return PF_ERR_NOMEM;
    set->y = y;
    set->cap = cap;
    return PF_OK;
}

enum pf_status pf_sample_set_add(pf_sample_set *set, const float *x, double label)
{
    enum pf_status s = set_reserve(set, 1);
    if (s != PF_OK)
        return s;
    memcpy(set->x + set->n * set->dim, x, set->dim * sizeof *x);
    set->y[set->n++] = label;
    return PF_OK;
}

static enum pf_status set_add(pf_sample_set *set, const pf_feature_map *map, size_t x, size_t y,
                              double label)
{
    enum pf_status s = set_reserve(set, 1);
    if (s != PF_OK)
        return s;
    s = pf_feature_map_at(map, x, y, set->x + set->n * set->dim, set->dim);
    if (s != PF_OK)
        return s;
    set->y[set->n++] = label;
    return PF_OK;
}

enum pf_status pf_sample_set_write_libsvm(const pf_sample_set *set, FILE *out)
{
    for (size_t i = 0; i < set->n; i++) {
        fprintf(out, "%g", set->y[i]);
        const float *x = set->x + i * set->dim;
        for (size_t j = 0; j < set->dim; j++)
            if (x[j] != 0)
                fprintf(out, " %zu:%.8g", j + 1, (double)x[j]);
        fputc('\n', out);
    }
    return ferror(out) ? PF_ERR_IO : PF_OK;
}

/* ---- sampling an image ------------------------------------------------------------------ */

/* Distance from (x, y) to the nearest of n points (infinity when there are none). */
static double nearest(const double *pts, size_t n, double x, double y)
{
    double best = INFINITY;
    for (size_t i = 0; i < n; i++)
        best = fmin(best, hypot(pts[2 * i] - x, pts[2 * i + 1] - y));
    return best;
}

static int far_from_parts(const pf_corner_image *im, double min_distance, double x, double y)
{
    return nearest(im->corners, im->n_corners, x, y) >= min_distance &&
           nearest(im->avoid, im->n_avoid, x, y) >= min_distance;
}

/* The k-th smallest of n floats (destroys the order of v). */
static float select_kth(float *v, size_t n, size_t k)
{
    size_t lo = 0, hi = n - 1;
    while (lo < hi) {
        float pivot = v[(lo + hi) / 2];
        size_t i = lo, j = hi;
        while (i <= j) {
            while (v[i] < pivot)
                i++;
            while (v[j] > pivot)
                j--;
            if (i <= j) {
                float t = v[i];
                v[i] = v[j];
                v[j] = t;
                i++;
                if (j == 0)
                    break;
                j--;
            }
        }
        if (k <= j)
            hi = j;
        else if (k >= i)
            lo = i;
        else
            break;
    }
    return v[k];
}

static enum pf_status sample_one(const pf_features *bank, const pf_corner_image *im,
                                 const pf_corner_sampling *s, uint64_t *rng, pf_sample_set *set)
{
    const pf_image *I = im->intensity;
    const size_t w = I->width, h = I->height;
    pf_feature_map *map = NULL;
    pf_image *gx = NULL, *gy = NULL;
    float *mag = NULL;
    enum pf_status st = pf_feature_map_new(bank, I, &map);
    if (st == PF_OK)
        st = pf_gradient(I, &gx, &gy);
    if (st == PF_OK && !(mag = malloc(w * h * sizeof(float))))
        st = PF_ERR_NOMEM;
    /* Positives. */
    for (size_t c = 0; c < im->n_corners && st == PF_OK; c++) {
        static const int offsets[5][2] = {{0, 0}, {1, 0}, {-1, 0}, {0, 1}, {0, -1}};
        for (int k = 0; k < (s->jitter ? 5 : 1) && st == PF_OK; k++) {
            long x = lround(im->corners[2 * c]) + offsets[k][0];
            long y = lround(im->corners[2 * c + 1]) + offsets[k][1];
            if (x >= 0 && y >= 0 && (size_t)x < w && (size_t)y < h)
                st = set_add(set, map, (size_t)x, (size_t)y, 1);
        }
    }
    /* Random negatives. */
    for (size_t k = 0, tries = 0; k < s->neg_random && tries < 50 * s->neg_random && st == PF_OK;
         tries++) {
        double x = floor(uniform(rng) * (double)w), y = floor(uniform(rng) * (double)h);
        if (far_from_parts(im, s->min_distance, x, y)) {
            st = set_add(set, map, (size_t)x, (size_t)y, -1);
            k++;
        }
    }
    /* Negatives on strong gradients: the top tenth of the image's magnitudes. */
    if (st == PF_OK && s->neg_edge > 0) {
        for (size_t i = 0; i < w * h; i++)
            mag[i] = hypotf(gx->data[i], gy->data[i]);
        float *tmp = malloc(w * h * sizeof(float));
        if (!tmp)
            st = PF_ERR_NOMEM;
        else {
            memcpy(tmp, mag, w * h * sizeof(float));
            float cut = select_kth(tmp, w * h, w * h * 9 / 10);
            free(tmp);
            for (size_t k = 0, tries = 0; k < s->neg_edge && tries < 200 * s->neg_edge && st == PF_OK;
                 tries++) {
                size_t i = (size_t)(uniform(rng) * (double)(w * h));
                double x = (double)(i % w), y = (double)(i / w);
                if (mag[i] > cut && mag[i] > 0 && far_from_parts(im, s->min_distance, x, y)) {
                    st = set_add(set, map, i % w, i / w, -1);
                    k++;
                }
            }
        }
    }
    /* Near misses: a ring around each corner, still clear of every corner. */
    for (size_t c = 0; c < im->n_corners && st == PF_OK; c++)
        for (size_t k = 0, tries = 0; k < s->neg_near && tries < 20 * s->neg_near && st == PF_OK;
             tries++) {
            double a = 2 * 3.14159265358979 * uniform(rng);
            double r = s->near_min + (s->near_max - s->near_min) * uniform(rng);
            double x = round(im->corners[2 * c] + r * cos(a)), y = round(im->corners[2 * c + 1] + r * sin(a));
            if (x < 0 || y < 0 || x >= (double)w || y >= (double)h ||
                !far_from_parts(im, s->near_min, x, y))
                continue;
            st = set_add(set, map, (size_t)x, (size_t)y, -1);
            k++;
        }
    /* Inside cubes: convex combinations of three corners close enough to be one cube's (a cube
     * is convex, and its size is the largest distance between two of its corners). */
    const double reach = 1.05 * im->cube_size;
    for (size_t k = 0, tries = 0; im->n_corners >= 3 && reach > 0 && k < s->neg_inside &&
                                  tries < 50 * s->neg_inside && st == PF_OK;
         tries++) {
        size_t a = (size_t)(uniform(rng) * (double)im->n_corners);
        size_t b = (size_t)(uniform(rng) * (double)im->n_corners);
        size_t c = (size_t)(uniform(rng) * (double)im->n_corners);
        const double *p = im->corners;
        if (a == b || b == c || a == c ||
            hypot(p[2 * a] - p[2 * b], p[2 * a + 1] - p[2 * b + 1]) > reach ||
            hypot(p[2 * a] - p[2 * c], p[2 * a + 1] - p[2 * c + 1]) > reach ||
            hypot(p[2 * b] - p[2 * c], p[2 * b + 1] - p[2 * c + 1]) > reach)
            continue;
        double u = uniform(rng), v = uniform(rng), t = uniform(rng), sum = u + v + t;
        double x = round((u * p[2 * a] + v * p[2 * b] + t * p[2 * c]) / sum);
        double y = round((u * p[2 * a + 1] + v * p[2 * b + 1] + t * p[2 * c + 1]) / sum);
        if (x < 0 || y < 0 || x >= (double)I->width || y >= (double)I->height ||
            !far_from_parts(im, s->min_distance, x, y))
            continue;
        st = set_add(set, map, (size_t)x, (size_t)y, -1);
        k++;
    }
    free(mag);
    pf_image_free(gx);
    pf_image_free(gy);
    pf_feature_map_free(map);
    return st;
}

/* One of the 8 symmetries of the square: turn by 90 degrees `quarter` times, mirror first if
 * asked. Points move with the pixels. */
static enum pf_status transform_image(const pf_image *src, int quarter, int mirror,
                                      pf_image **out)
{
    const size_t w = src->width, h = src->height;
    const int swap = quarter & 1;
    pf_image *dst;
    enum pf_status st = pf_image_new(swap ? h : w, swap ? w : h, &dst);
    if (st != PF_OK)
        return st;
    for (size_t y = 0; y < h; y++)
        for (size_t x = 0; x < w; x++) {
            double px = (double)x, py = (double)y;
            if (mirror)
                px = (double)(w - 1) - px;
            size_t sw = w, sh = h;
            for (int q = 0; q < quarter; q++) { /* (x, y) -> (y, w - 1 - x), sides swap */
                double t = px;
                px = py;
                py = (double)(sw - 1) - t;
                size_t tmp = sw;
                sw = sh;
                sh = tmp;
            }
            dst->data[(size_t)py * dst->stride + (size_t)px] = src->data[y * src->stride + x];
        }
    *out = dst;
    return PF_OK;
}

static void transform_points(const double *in, size_t n, size_t w, size_t h, int quarter,
                             int mirror, double *out)
{
    for (size_t i = 0; i < n; i++) {
        double px = in[2 * i], py = in[2 * i + 1];
        size_t sw = w, sh = h;
        if (mirror)
            px = (double)(w - 1) - px;
        for (int q = 0; q < quarter; q++) {
            double t = px;
            px = py;
            py = (double)(sw - 1) - t;
            size_t tmp = sw;
            sw = sh;
            sh = tmp;
        }
        out[2 * i] = px;
        out[2 * i + 1] = py;
    }
}

enum pf_status pf_sample_image(const pf_features *bank, const pf_corner_image *image,
                               const pf_corner_sampling *sampling, uint64_t image_seed,
                               pf_sample_set *set)
{
    if (!bank || !image || !image->intensity || !sampling || !set)
        return PF_ERR_NULL;
    if (set->dim == 0)
        set->dim = pf_features_dim(bank);
    if (set->dim != pf_features_dim(bank))
        return PF_ERR_MISMATCH;
    uint64_t rng = sampling->seed * 0x9e3779b97f4a7c15ull + image_seed;
    if (!sampling->augment || image->fresh)
        return sample_one(bank, image, sampling, &rng, set);
    const size_t n_pts = image->n_corners + image->n_avoid;
    double *pts = malloc((2 * n_pts + 2) * sizeof(double));
    if (!pts)
        return PF_ERR_NOMEM;
    enum pf_status st = PF_OK;
    for (int v = 0; v < 8 && st == PF_OK; v++) {
        pf_image *t;
        st = transform_image(image->intensity, v & 3, v >> 2, &t);
        if (st != PF_OK)
            break;
        const size_t w = image->intensity->width, h = image->intensity->height;
        transform_points(image->corners, image->n_corners, w, h, v & 3, v >> 2, pts);
        transform_points(image->avoid, image->n_avoid, w, h, v & 3, v >> 2, pts + 2 * image->n_corners);
        pf_corner_image ti = {t, pts, image->n_corners, pts + 2 * image->n_corners, image->n_avoid,
                              0, image->cube_size};
        st = sample_one(bank, &ti, sampling, &rng, set);
        pf_image_free(t);
    }
    free(pts);
    return st;
}

/* ---- libsvm ----------------------------------------------------------------------------- */

static void quiet(const char *s)
{
    (void)s;
}

/* A libsvm problem over rows of a sample set (all of them when rows is NULL). */
typedef struct {
    struct svm_problem prob;
    struct svm_node *nodes;
} problem;

static void problem_free(problem *p)
{
    free(p->prob.y);
    free(p->prob.x);
    free(p->nodes);
}

static enum pf_status problem_make(const pf_sample_set *set, const size_t *rows, size_t n,
                                   problem *p)
{
    memset(p, 0, sizeof *p);
    size_t nnz = 0;
    for (size_t i = 0; i < n; i++) {
        const float *x = set->x + (rows ? rows[i] : i) * set->dim;
        for (size_t j = 0; j < set->dim; j++)
            nnz += x[j] != 0;
    }
    p->prob.l = (int)n;
    p->prob.y = malloc(n * sizeof(double));
    p->prob.x = malloc(n * sizeof(struct svm_node *));
    p->nodes = malloc((nnz + n) * sizeof(struct svm_node));
    if (!p->prob.y || !p->prob.x || !p->nodes) {
        problem_free(p);
        return PF_ERR_NOMEM;
    }
    struct svm_node *node = p->nodes;
    for (size_t i = 0; i < n; i++) {
        size_t r = rows ? rows[i] : i;
        const float *x = set->x + r * set->dim;
        p->prob.y[i] = set->y[r];
        p->prob.x[i] = node;
        for (size_t j = 0; j < set->dim; j++)
            if (x[j] != 0) {
                node->index = (int)j + 1;
                node->value = x[j];
                node++;
            }
        node->index = -1;
        node++;
    }
    return PF_OK;
}

static struct svm_parameter rbf_parameter(double C, double gamma)
{
    struct svm_parameter p;
    memset(&p, 0, sizeof p);
    p.svm_type = C_SVC;
    p.kernel_type = RBF;
    p.gamma = gamma;
    p.C = C;
    p.cache_size = 500;
    p.eps = 1e-3;
    p.shrinking = 1;
    return p;
}

static double cv_error(const problem *p, const struct svm_parameter *param, int folds)
{
    double *target = malloc((size_t)p->prob.l * sizeof(double));
    if (!target)
        return 1;
    svm_cross_validation(&p->prob, param, folds, target);
    size_t wrong = 0;
    for (int i = 0; i < p->prob.l; i++)
        wrong += target[i] != p->prob.y[i];
    free(target);
    return (double)wrong / p->prob.l;
}

enum pf_status pf_train_balanced_rbf(const pf_sample_set *set, double C, double gamma, int folds,
                                     const char *model_path, size_t *n_sv, double *cv_accuracy)
{
    /* The classes (labels are small integers) and their counts. */
    enum { MAX_CLASSES = 64 };
    int labels[MAX_CLASSES];
    double weights[MAX_CLASSES];
    size_t counts[MAX_CLASSES], k = 0, largest = 0;
    for (size_t i = 0; i < set->n; i++) {
        size_t c = 0;
        while (c < k && labels[c] != (int)set->y[i])
            c++;
        if (set->y[i] != floor(set->y[i]) || fabs(set->y[i]) > 1e6 || (c == k && k == MAX_CLASSES))
            return PF_ERR_ARG;
        if (c == k) {
            labels[k] = (int)set->y[i];
            counts[k++] = 0;
        }
        counts[c]++;
    }
    if (k < 2 || !(C > 0) || !(gamma > 0) || folds == 1 || folds < 0)
        return PF_ERR_ARG;
    for (size_t c = 0; c < k; c++)
        largest = counts[c] > largest ? counts[c] : largest;
    /* Each class weighs as much as the largest. */
    for (size_t c = 0; c < k; c++)
        weights[c] = (double)largest / (double)counts[c];
    problem p;
    enum pf_status st = problem_make(set, NULL, set->n, &p);
    if (st != PF_OK)
        return st;
    struct svm_parameter param = rbf_parameter(C, gamma);
    param.nr_weight = (int)k;
    param.weight_label = labels;
    param.weight = weights;
    svm_set_print_string_function(quiet);
    if (folds > 0 && cv_accuracy)
        *cv_accuracy = 1 - cv_error(&p, &param, folds);
    struct svm_model *m = svm_train(&p.prob, &param);
    if (!m)
        st = PF_ERR_NOMEM;
    else if (svm_save_model(model_path, m) != 0)
        st = PF_ERR_IO;
    if (m && n_sv)
        *n_sv = (size_t)svm_get_nr_sv(m);
    svm_free_and_destroy_model(&m);
    problem_free(&p);
    return st;
}

/* A random subset of n rows (all when n >= set->n), positives and negatives in proportion. */
static size_t *subsample(const pf_sample_set *set, size_t n, uint64_t *rng, size_t *count)
{
    size_t *rows = malloc(set->n * sizeof(size_t));
    if (!rows)
        return NULL;
    for (size_t i = 0; i < set->n; i++)
        rows[i] = i;
    for (size_t i = set->n; i > 1; i--) { /* Fisher-Yates */
        size_t j = (size_t)(uniform(rng) * (double)i);
        size_t t = rows[i - 1];
        rows[i - 1] = rows[j];
        rows[j] = t;
    }
    *count = n < set->n ? n : set->n;
    return rows;
}

static enum pf_status save_and_load(const struct svm_model *model, const char *path,
                                    pf_svm_model **out)
{
    if (svm_save_model(path, model) != 0)
        return PF_ERR_IO;
    return pf_svm_load_file(path, out);
}

/* The strongest heatmap peaks of each (unaugmented) image that lie clear of every part: the
 * current model's worst mistakes, to learn from in the next round. */
static enum pf_status mine_hard_negatives(const pf_features *bank, const pf_svm_model *model,
                                          const pf_corner_image *images, size_t n_images,
                                          const pf_corner_training *t, pf_sample_set *set,
                                          size_t *added)
{
    pf_heatmap_params hp;
    pf_heatmap_params_default(&hp);
    hp.step = 2; /* a quarter of the cost; the mistakes are blobs wider than a pixel */
    pf_candidate_params cp;
    pf_candidate_params_default(&cp);
    cp.threshold = -1.0; /* inside the margin counts as a mistake worth learning */
    cp.scale = 2;
    cp.max_candidates = 4 * t->hard_per_image;
    cp.subpixel = 0;
    pf_candidate *cand = malloc(cp.max_candidates * sizeof *cand);
    if (!cand)
        return PF_ERR_NOMEM;
    enum pf_status st = PF_OK;
    *added = 0;
    for (size_t i = 0; i < n_images && st == PF_OK; i++) {
        pf_image *heat;
        st = pf_heatmap(bank, model, images[i].intensity, &hp, &heat, NULL);
        if (st != PF_OK)
            break;
        size_t n = 0;
        st = pf_heatmap_candidates(heat, &cp, cand, cp.max_candidates, &n);
        pf_image_free(heat);
        pf_feature_map *map = NULL;
        if (st == PF_OK)
            st = pf_feature_map_new(bank, images[i].intensity, &map);
        for (size_t k = 0, taken = 0; k < n && taken < t->hard_per_image && st == PF_OK; k++) {
            if (!far_from_parts(&images[i], t->sampling.min_distance, cand[k].x, cand[k].y))
                continue;
            st = set_add(set, map, (size_t)cand[k].x, (size_t)cand[k].y, -1);
            taken++;
            (*added)++;
        }
        pf_feature_map_free(map);
    }
    free(cand);
    return st;
}

/* Caps the set at cap examples: hard negatives (from hard_from on) are kept first, positives
 * take at most a third, and random negatives fill the rest; each group is thinned at random. */
static void cap_examples(pf_sample_set *set, size_t cap, size_t hard_from, uint64_t *rng)
{
    if (set->n <= cap)
        return;
    size_t pos = 0;
    for (size_t i = 0; i < hard_from; i++)
        pos += set->y[i] > 0;
    size_t hard = set->n - hard_from, easy = hard_from - pos;
    size_t keep_hard = hard < cap / 3 ? hard : cap / 3;
    size_t keep_pos = pos < cap / 3 ? pos : cap / 3;
    size_t room = cap - keep_hard - keep_pos;
    size_t keep_easy = easy < room ? easy : room;
    if (keep_easy < room && pos > keep_pos) /* too few negatives: give positives the room */
        keep_pos = pos < cap - keep_hard - keep_easy ? pos : cap - keep_hard - keep_easy;
    double p_pos = pos ? (double)keep_pos / (double)pos : 0;
    double p_easy = easy ? (double)keep_easy / (double)easy : 0;
    double p_hard = hard ? (double)keep_hard / (double)hard : 0;
    size_t out = 0;
    for (size_t i = 0; i < set->n; i++) {
        double p = i >= hard_from ? p_hard : set->y[i] > 0 ? p_pos : p_easy;
        if (p < 1 && uniform(rng) >= p)
            continue;
        if (out != i) {
            memmove(set->x + out * set->dim, set->x + i * set->dim, set->dim * sizeof(float));
            set->y[out] = set->y[i];
        }
        out++;
    }
    set->n = out;
}

static int compare_float(const void *a, const void *b)
{
    float x = *(const float *)a, y = *(const float *)b;
    return (x > y) - (x < y);
}

enum pf_status pf_train_corners(const pf_features *bank, const pf_corner_image *images,
                                size_t n_images, const pf_corner_training *t,
                                const char *model_path, const char *prefilter_path,
                                pf_corner_report *report)
{
    if (!bank || !images || !t || !model_path || !prefilter_path || !report)
        return PF_ERR_NULL;
    svm_set_print_string_function(quiet);
    memset(report, 0, sizeof *report);
    report->loo_error = -1;
    FILE *log = t->log;
    uint64_t rng = t->sampling.seed ^ 0x5eedull;
    pf_sample_set set = {0};
    enum pf_status st = PF_OK;
    for (size_t i = 0; i < n_images && st == PF_OK; i++)
        st = pf_sample_image(bank, &images[i], &t->sampling, i, &set);
    if (st != PF_OK) {
        pf_sample_set_free(&set);
        return st;
    }
    size_t hard_from = set.n;
    if (log)
        fprintf(log, "train-corners: %zu images, %zu examples sampled\n", n_images, set.n);
    cap_examples(&set, t->max_examples, hard_from, &rng);
    hard_from = set.n;

    /* C and gamma: k-fold cross-validation on a subsample, over a grid. */
    double C = t->C, gamma = t->gamma;
    problem p;
    size_t n_sub;
    size_t *rows = subsample(&set, t->cv_subsample, &rng, &n_sub);
    if (!rows || (st = problem_make(&set, rows, n_sub, &p)) != PF_OK) {
        free(rows);
        pf_sample_set_free(&set);
        return rows ? st : PF_ERR_NOMEM;
    }
    if (C <= 0 || gamma <= 0) {
        static const double Cs[] = {1, 4, 16, 64}, gammas[] = {0.5, 1.5, 5, 15};
        double best = 2;
        for (size_t a = 0; a < 4; a++)
            for (size_t b = 0; b < 4; b++) {
                if ((t->C > 0 && Cs[a] != t->C) || (t->gamma > 0 && gammas[b] != t->gamma))
                    continue;
                struct svm_parameter param = rbf_parameter(Cs[a], gammas[b]);
                double e = cv_error(&p, &param, t->folds);
                if (log)
                    fprintf(log, "  C %-4g gamma %-4g %d-fold error %.4f\n", Cs[a], gammas[b],
                            t->folds, e);
                if (e < best - 1e-12) {
                    best = e;
                    C = Cs[a];
                    gamma = gammas[b];
                }
            }
    }
    struct svm_parameter param = rbf_parameter(C, gamma);
    report->cv_error = cv_error(&p, &param, t->folds);
    problem_free(&p);
    if (t->loo_subsample > 0) {
        size_t n_loo = t->loo_subsample < n_sub ? t->loo_subsample : n_sub;
        if ((st = problem_make(&set, rows, n_loo, &p)) == PF_OK) {
            report->loo_error = cv_error(&p, &param, (int)n_loo);
            problem_free(&p);
        }
    }
    free(rows);
    report->C = C;
    report->gamma = gamma;
    if (log)
        fprintf(log, "  chosen C %g gamma %g: %d-fold error %.4f, leave-one-out %.4f (%zu examples)\n",
                C, gamma, t->folds, report->cv_error, report->loo_error,
                t->loo_subsample < n_sub ? t->loo_subsample : n_sub);

    /* Train, mine the heatmaps for hard negatives, train again. */
    /* A libsvm model points into its problem's vectors: the problem lives as long as it. */
    struct svm_model *model = NULL;
    problem model_p = {0};
    for (int round = 0; st == PF_OK; round++) {
        svm_free_and_destroy_model(&model);
        problem_free(&model_p);
        if ((st = problem_make(&set, NULL, set.n, &model_p)) != PF_OK)
            break;
        model = svm_train(&model_p.prob, &param);
        if (log)
            fprintf(log, "  round %d: %zu examples, %d support vectors\n", round, set.n,
                    svm_get_nr_sv(model));
        if (round >= t->hard_rounds)
            break;
        pf_svm_model *current;
        if ((st = save_and_load(model, model_path, &current)) != PF_OK)
            break;
        size_t added = 0;
        st = mine_hard_negatives(bank, current, images, n_images, t, &set, &added);
        pf_svm_free(current);
        if (log)
            fprintf(log, "  round %d: %zu hard negatives mined\n", round, added);
        cap_examples(&set, t->max_examples, hard_from, &rng);
    }
    if (st == PF_OK && svm_save_model(model_path, model) != 0)
        st = PF_ERR_IO;

    /* Report: training error, positives, SVs. */
    size_t wrong = 0, pos = 0;
    struct svm_node *x = malloc((set.dim + 1) * sizeof *x);
    float *pos_scores = malloc(set.n * sizeof(float));
    if (st == PF_OK && (!x || !pos_scores))
        st = PF_ERR_NOMEM;
    for (size_t i = 0; i < set.n && st == PF_OK; i++) {
        size_t k = 0;
        for (size_t j = 0; j < set.dim; j++)
            if (set.x[i * set.dim + j] != 0)
                x[k++] = (struct svm_node){(int)j + 1, set.x[i * set.dim + j]};
        x[k].index = -1;
        wrong += svm_predict(model, x) != set.y[i];
        pos += set.y[i] > 0;
    }
    report->n_examples = set.n;
    report->n_positives = pos;
    report->n_sv = model ? (size_t)svm_get_nr_sv(model) : 0;
    report->train_error = set.n ? (double)wrong / (double)set.n : 0;

    /* The linear prefilter, and its threshold: the margin that keeps prefilter_recall of the
     * training positives. */
    if (st == PF_OK && (st = problem_make(&set, NULL, set.n, &p)) == PF_OK) {
        struct svm_parameter lp = rbf_parameter(1, 0);
        lp.kernel_type = LINEAR;
        struct svm_model *linear = svm_train(&p.prob, &lp);
        report->n_sv_prefilter = (size_t)svm_get_nr_sv(linear);
        pf_svm_model *pre = NULL;
        st = save_and_load(linear, prefilter_path, &pre);
        svm_free_and_destroy_model(&linear);
        problem_free(&p);
        size_t n_pos = 0, n_neg = 0, neg_pass = 0;
        double dec;
        double *xd = malloc(set.dim * sizeof(double));
        float *neg_scores = malloc(set.n * sizeof(float));
        int first_is_part = 0;
        pf_svm_info info;
        if (st == PF_OK && (!xd || !neg_scores))
            st = PF_ERR_NOMEM;
        if (st == PF_OK) {
            pf_svm_get_info(pre, &info);
            first_is_part = info.labels[0] == 1;
        }
        for (size_t i = 0; i < set.n && st == PF_OK; i++) {
            for (size_t j = 0; j < set.dim; j++)
                xd[j] = set.x[i * set.dim + j];
            pf_svm_predict_values_dense(pre, xd, set.dim, &dec, 1, NULL);
            float margin = (float)(first_is_part ? dec : -dec);
            if (set.y[i] > 0)
                pos_scores[n_pos++] = margin;
            else
                neg_scores[n_neg++] = margin;
        }
        if (st == PF_OK && n_pos > 0) {
            qsort(pos_scores, n_pos, sizeof(float), compare_float);
            size_t k = (size_t)floor((1.0 - t->prefilter_recall) * (double)n_pos);
            /* Just below the k-th weakest positive, so that it passes ("> threshold"). */
            report->prefilter_threshold = (double)pos_scores[k] - 1e-6;
            for (size_t i = 0; i < n_neg; i++)
                neg_pass += neg_scores[i] > report->prefilter_threshold;
            report->prefilter_pass = n_neg ? (double)neg_pass / (double)n_neg : 0;
        }
        free(xd);
        free(neg_scores);
        pf_svm_free(pre);
    }
    if (log && st == PF_OK)
        fprintf(log,
                "  final: %zu examples (%zu positives), %zu SVs, training error %.4f; prefilter: "
                "threshold %.4f passes %.1f%% of training negatives\n",
                report->n_examples, report->n_positives, report->n_sv, report->train_error,
                report->prefilter_threshold, 100 * report->prefilter_pass);
    free(x);
    free(pos_scores);
    svm_free_and_destroy_model(&model);
    problem_free(&model_p);
    pf_sample_set_free(&set);
    return st;
}
