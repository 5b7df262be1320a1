/* Training (links libsvm; not part of the core library). Used by the command-line tool. */
#ifndef PF_TRAIN_H
#define PF_TRAIN_H

#include <stdint.h>
#include <stdio.h>

#include "partfit.h"

#ifdef __cplusplus
extern "C" {
#endif

/* One training image for the corner detector: its intensity, already at the training scale,
 * the corners that are parts (positives) and points negatives must keep away from (hidden
 * corners, corners of impossible figures: corner-like, but not to be learnt either way). */
typedef struct pf_corner_image {
    const pf_image *intensity;
    const double *corners; /* 2 * n_corners */
    size_t n_corners;
    const double *avoid;   /* 2 * n_avoid */
    size_t n_avoid;
    int fresh;             /* 1: a rendered scene, varied enough not to need augmenting */
    double cube_size;      /* the median cube's size in pixels (0: unknown) */
} pf_corner_image;

typedef struct pf_corner_sampling {
    int jitter;               /* positives at each corner and its 4-neighbours (1) or alone (0) */
    size_t neg_random;        /* random pixels an image; default 40 */
    size_t neg_edge;          /* pixels on strong gradients; default 40 */
    size_t neg_near;          /* near misses around each corner; default 3 */
    size_t neg_inside;        /* points inside cubes (sticker corners, print: the corner-like
                                 things that are not cube corners); default 30 */
    double min_distance;      /* negatives at least this far from any corner; default 6 */
    double near_min, near_max;/* the ring of near misses; default 3.5 .. 9 */
    int augment;              /* 1: each image also turned by 90, 180, 270 degrees and mirrored */
    uint64_t seed;
} pf_corner_sampling;

void pf_corner_sampling_default(pf_corner_sampling *s);

/* A set of labelled descriptors (label +1 part, -1 background). */
typedef struct pf_sample_set {
    size_t n, cap, dim;
    float *x;     /* n * dim */
    double *y;    /* n */
} pf_sample_set;

void pf_sample_set_free(pf_sample_set *set);
/* Appends the descriptors of an image's sampled points (positives and negatives). */
enum pf_status pf_sample_image(const pf_features *bank, const pf_corner_image *image,
                               const pf_corner_sampling *sampling, uint64_t image_seed,
                               pf_sample_set *set);
/* Appends one vector (set->dim floats) with its label. */
enum pf_status pf_sample_set_add(pf_sample_set *set, const float *x, double label);
/* Writes a sample set in libsvm's text format ("label index:value ..."). */
enum pf_status pf_sample_set_write_libsvm(const pf_sample_set *set, FILE *out);

typedef struct pf_corner_training {
    pf_corner_sampling sampling;
    double C, gamma;          /* <= 0: chosen by cross-validation on the grids below */
    int folds;                /* k of k-fold cross-validation; default 5 */
    size_t cv_subsample;      /* examples the grid search uses; default 3000 */
    size_t loo_subsample;     /* examples of the leave-one-out estimate; 0 = skip; default 600 */
    int hard_rounds;          /* rounds of hard-negative mining; default 1 */
    size_t hard_per_image;    /* strongest false peaks added a round an image; default 15 */
    size_t max_examples;      /* cap on the final training set (SVs cost time); default 9000 */
    double prefilter_recall;  /* share of training positives the prefilter passes; default 0.995 */
    FILE *log;                /* progress and the report; NULL: quiet */
} pf_corner_training;

void pf_corner_training_default(pf_corner_training *t);

typedef struct pf_corner_report {
    size_t n_examples, n_positives, n_sv, n_sv_prefilter;
    double C, gamma;
    double cv_error;          /* k-fold error of the chosen parameters */
    double loo_error;         /* leave-one-out error on the subsample; < 0 if skipped */
    double train_error;
    double prefilter_threshold, prefilter_pass; /* its threshold, and share of negatives passing */
} pf_corner_report;

/* Trains the corner SVM (RBF C-SVC, label 1 = corner) and its linear prefilter, and writes them
 * to model_path and prefilter_path in libsvm's format. */
enum pf_status pf_train_corners(const pf_features *bank, const pf_corner_image *images,
                                size_t n_images, const pf_corner_training *training,
                                const char *model_path, const char *prefilter_path,
                                pf_corner_report *report);

/* Trains an RBF C-SVC (C, gamma) on a sample set whose labels are small integers (two classes
 * or more), each class weighed as much as the largest (by its count over its own), and writes
 * it to model_path; *n_sv its vectors. folds >= 2: *cv_accuracy (may be NULL) gets the k-fold
 * cross-validated accuracy of the same parameters first; 0 skips it. */
enum pf_status pf_train_balanced_rbf(const pf_sample_set *set, double C, double gamma, int folds,
                                     const char *model_path, size_t *n_sv, double *cv_accuracy);

/* A reduced-set approximation with n_vectors vectors of a two-class RBF model (libsvm's), saved
 * as a libsvm model to out_path (see reduce.c). dim: the features' count. */
struct svm_model;
enum pf_status pf_reduce_rbf(const struct svm_model *model, size_t dim, size_t n_vectors,
                             uint64_t seed, const char *out_path);

#ifdef __cplusplus
}
#endif

#endif
