/* SVM models inside the core: shared by svm.c (files, exact mode) and svm_fast.c. */
#ifndef PF_SVM_H
#define PF_SVM_H

#include <stdbool.h>
#include <stddef.h>

#include "internal.h"

/* Support vectors side by side in the interleaved matrices: a block is PF__SVM_BLOCK SVs,
 * stored feature-major, [feature][lane], so one vector load reads one feature of many SVs. */
#define PF__SVM_BLOCK 16
/* libsvm 3.37 keeps ten density marks for one-class probabilities. */
#define PF__SVM_MARKS 10

struct pf__svm_fast; /* svm_fast.c */

struct pf_svm_model {
    enum pf_svm_type type;
    enum pf_svm_kernel kernel;
    int degree;
    double gamma, coef0;
    size_t nr_class, l, n_pairs; /* n_pairs = nr_class (nr_class - 1) / 2 */

    /* As in the file; optional arrays are NULL when the file has none. */
    double *rho;            /* n_pairs */
    int *label, *nsv;       /* nr_class */
    double *prob_a, *prob_b; /* n_pairs */
    double *marks;          /* PF__SVM_MARKS */
    double *coef;           /* nr_class - 1 rows of l: coef[m * l + i] */
    size_t *sv_begin;       /* l + 1: SV i is nodes[sv_begin[i] .. sv_begin[i + 1]) */
    pf_svm_node *nodes;
    size_t *class_start;    /* nr_class + 1 (classification only): class c's SVs */

    int max_index;          /* largest feature index in any SV, 0 if none */
    bool has_index0;        /* some SV uses feature 0 */

    /* Exact mode's dense copy: features base .. max_index as `width` columns of blocks
     * [ceil(l / PF__SVM_BLOCK)][width][PF__SVM_BLOCK], zero where an SV lacks a feature and
     * in padding lanes. use_dense is false for very sparse models, which use the merge. */
    bool use_dense;
    int base;
    size_t width, n_blocks;
    double *dense;
    void *dense_alloc;

    struct pf__svm_fast *fast; /* NULL when fast mode is unavailable */
};

/* Allocates n bytes aligned to 64 into *aligned; returns the pointer to free (NULL on
 * failure or n == 0). */
void *pf__aligned_alloc(size_t n, void **aligned);

/* Fast mode's data for a loaded model: PF_OK with *out = NULL when the model does not fit
 * fast mode (too sparse, values beyond float range), PF_ERR_NOMEM on failure. */
enum pf_status pf__svm_fast_new(const pf_svm_model *model, struct pf__svm_fast **out);
void pf__svm_fast_free(struct pf__svm_fast *fast);

/* Fast mode's kernel variants (svm_fast.c), for the tests and benchmarks: variant v in
 * 0 .. count - 1 has a name ("avx512", "avx2", "portable": widest first; then "q16", the
 * integer one) and is usable when this CPU runs it. A model takes the first usable one when
 * it is loaded; pf__svm_fast_set_variant() switches it to another (false, and no change, if v
 * is not usable, the model has no fast mode or memory runs out). Not for use while other
 * threads predict with the model. pf__svm_fast_variant() is count for a model without fast
 * mode. */
size_t pf__svm_fast_variant_count(void);
const char *pf__svm_fast_variant_name(size_t v);
size_t pf__svm_fast_variant_named(const char *name); /* count when there is none */
bool pf__svm_fast_variant_usable(size_t v);
size_t pf__svm_fast_variant(const pf_svm_model *model);
bool pf__svm_fast_set_variant(pf_svm_model *model, size_t v);

/* A model the library owns (a detector's) switched to the fastest variant whose precision
 * suffices to rank and classify (heatmaps, part types): q16 where it is the faster one
 * (WebAssembly), else unchanged. PF_ERR_NOMEM leaves it unchanged. */
enum pf_status pf__svm_fast_for_ranking(pf_svm_model *model);

#endif
