/* SVM inference against Debian's libsvm, linked in: models are trained in-process with
 * svm_train(), saved with svm_save_model(), and the saved file is loaded by both libsvm and
 * partfit; then decision values, labels and probabilities must agree bit for bit, and fast
 * mode must agree on every label whose decision is clear. Also the file format (both libsvm
 * versions, saving, hostile files) and bad calls. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>
#include <dirent.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <libsvm/svm.h>
#if defined(__x86_64__)
#include <xmmintrin.h> /* _mm_getcsr */
#endif

#include "partfit.h"
#include "svm.h" /* fast mode's kernel variants */

#ifndef SVM_DATA_DIR
#define SVM_DATA_DIR "tests/data/svm"
#endif

#define TEST_RNG_SEED 0x2545f4914f6cdd1dull
#include "rand.h"

static void quiet_print(const char *s)
{
    (void)s;
}

/* ---- data sets ----------------------------------------------------------------------------- */

/* Sparse vectors as libsvm wants them: rows of nodes ending in index -1. */
typedef struct dataset {
    size_t n, dim;
    double *y;
    struct svm_node **x;
    struct svm_node *pool;
} dataset;

static void dataset_free(dataset *d)
{
    free(d->y);
    free(d->x);
    free(d->pool);
    memset(d, 0, sizeof *d);
}

enum task { TASK_CLASSES, TASK_REGRESSION, TASK_DENSITY };

/* n points in dim features (indices first_index .. first_index + dim - 1), a feature missing
 * with probability `missing`. Classes are Gaussian blobs with labels in a scrambled order, so
 * that libsvm's label order (first seen) is not sorted; regression targets a smooth function
 * plus noise; density data is one blob. */
static dataset make_data(enum task task, size_t n, size_t dim, int n_classes, double missing,
                         int first_index)
{
    static const int class_labels[] = {3, -1, 7, 2, 5, 0};
    dataset d = {n, dim, calloc(n, sizeof(double)), calloc(n, sizeof(struct svm_node *)),
                 calloc(n * (dim + 1), sizeof(struct svm_node))};
    assert_non_null(d.y);
    assert_non_null(d.x);
    assert_non_null(d.pool);
    for (size_t i = 0; i < n; i++) {
        struct svm_node *row = d.pool + i * (dim + 1);
        d.x[i] = row;
        int c = (int)(urand() * n_classes);
        double target = 0;
        size_t k = 0;
        for (size_t j = 0; j < dim; j++) {
            double v = nrand();
            if (task == TASK_CLASSES)
                v = 0.6 * v + 0.8 * cos(1.7 * c + 2.3 * j);
            else if (task == TASK_REGRESSION)
                target += sin(v + j) / (1 + j);
            if (urand() < missing)
                continue;
            row[k].index = first_index + (int)j;
            row[k++].value = v;
        }
        row[k].index = -1;
        d.y[i] = task == TASK_CLASSES ? class_labels[c] : task == TASK_REGRESSION
                                                             ? target + 0.05 * nrand()
                                                             : 1;
    }
    return d;
}

static struct svm_parameter base_param(int svm_type, int kernel, size_t dim, int probability)
{
    struct svm_parameter p;
    memset(&p, 0, sizeof p);
    p.svm_type = svm_type;
    p.kernel_type = kernel;
    p.degree = 3;
    p.gamma = 1.0 / (double)dim;
    p.coef0 = kernel == SIGMOID ? -0.5 : 0.5;
    p.cache_size = 20;
    p.eps = 1e-3;
    p.C = 2;
    p.nu = 0.4;
    p.p = 0.1;
    p.shrinking = 1;
    p.probability = probability;
    return p;
}

/* ---- the two libraries on one saved model --------------------------------------------------- */

typedef struct pair_of_models {
    struct svm_model *ref; /* libsvm's, loaded from the file */
    pf_svm_model *pf;      /* partfit's, from the same file */
    pf_svm_info info;
    char path[64];
} pair_of_models;

static void save_and_load(struct svm_model *trained, pair_of_models *out)
{
    strcpy(out->path, "/tmp/partfit_svm_XXXXXX");
    int fd = mkstemp(out->path);
    assert_true(fd >= 0);
    close(fd);
    assert_int_equal(svm_save_model(out->path, trained), 0);
    out->ref = svm_load_model(out->path);
    assert_non_null(out->ref);
    assert_int_equal(pf_svm_load_file(out->path, &out->pf), PF_OK);
    assert_int_equal(pf_svm_get_info(out->pf, &out->info), PF_OK);
}

static void release(pair_of_models *m)
{
    svm_free_and_destroy_model(&m->ref);
    pf_svm_free(m->pf);
    remove(m->path);
}

static size_t count_nodes(const struct svm_node *x)
{
    size_t n = 0;
    while (x[n].index != -1)
        n++;
    return n;
}

/* partfit's nodes for a libsvm row. */
static pf_svm_node *to_pf(const struct svm_node *x, size_t *n)
{
    *n = count_nodes(x);
    pf_svm_node *y = calloc(*n + 1, sizeof *y);
    assert_non_null(y);
    for (size_t k = 0; k < *n; k++) {
        y[k].index = x[k].index;
        y[k].value = x[k].value;
    }
    return y;
}

/* The dense form of a row (feature j + 1 in [j]), zeros where the row has no feature;
 * NULL when the row uses feature 0, which dense input cannot express. */
static double *to_dense(const struct svm_node *x, size_t dim)
{
    double *v = calloc(dim ? dim : 1, sizeof *v);
    assert_non_null(v);
    for (size_t k = 0; x[k].index != -1; k++) {
        if (x[k].index == 0 || (size_t)x[k].index > dim) {
            free(v);
            return NULL;
        }
        v[x[k].index - 1] = x[k].value;
    }
    return v;
}

/* Compares one input through every exact-mode entry point, bit for bit. */
static void expect_identical(const pair_of_models *m, const struct svm_node *x, size_t dense_dim)
{
    const size_t n_dec = m->info.n_decision_values, k = m->info.nr_class;
    double ref_dec[64], pf_dec[64], ref_prob[16], pf_prob[16], pf_label, ref_label;
    assert_true(n_dec <= 64 && k <= 16);
    size_t n;
    pf_svm_node *y = to_pf(x, &n);

    ref_label = svm_predict_values(m->ref, x, ref_dec);
    assert_int_equal(pf_svm_predict_values(m->pf, y, n, pf_dec, n_dec, &pf_label), PF_OK);
    assert_memory_equal(ref_dec, pf_dec, n_dec * sizeof(double));
    assert_memory_equal(&ref_label, &pf_label, sizeof(double));
    ref_label = svm_predict(m->ref, x);
    assert_int_equal(pf_svm_predict(m->pf, y, n, &pf_label), PF_OK);
    assert_memory_equal(&ref_label, &pf_label, sizeof(double));
    if (m->info.has_probability) {
        ref_label = svm_predict_probability(m->ref, x, ref_prob);
        assert_int_equal(pf_svm_predict_probability(m->pf, y, n, pf_prob, k, &pf_label), PF_OK);
        assert_memory_equal(ref_prob, pf_prob, k * sizeof(double));
        assert_memory_equal(&ref_label, &pf_label, sizeof(double));
    }

    double *dense = to_dense(x, dense_dim);
    if (dense) {
        double label2;
        assert_int_equal(pf_svm_predict_values_dense(m->pf, dense, dense_dim, pf_dec, n_dec,
                                                     &label2), PF_OK);
        ref_label = svm_predict_values(m->ref, x, ref_dec);
        assert_memory_equal(ref_dec, pf_dec, n_dec * sizeof(double));
        assert_memory_equal(&ref_label, &label2, sizeof(double));
        assert_int_equal(pf_svm_predict_dense(m->pf, dense, dense_dim, &label2), PF_OK);
        assert_memory_equal(&ref_label, &label2, sizeof(double));
        if (m->info.has_probability) {
            ref_label = svm_predict_probability(m->ref, x, ref_prob);
            assert_int_equal(pf_svm_predict_probability_dense(m->pf, dense, dense_dim, pf_prob, k,
                                                              &label2), PF_OK);
            assert_memory_equal(ref_prob, pf_prob, k * sizeof(double));
            assert_memory_equal(&ref_label, &label2, sizeof(double));
        }
        free(dense);
    }
    free(y);
}

/* Inputs beyond the training distribution: empty, feature 0 only, features past the model's
 * dimension, large values, every feature present with explicit zeros. */
static void expect_identical_on_edges(const pair_of_models *m, size_t dim)
{
    struct svm_node x[64];
    assert_true(dim + 6 < 64);
    x[0].index = -1;
    expect_identical(m, x, dim + 4);
    x[0] = (struct svm_node){0, 0.75};
    x[1].index = -1;
    expect_identical(m, x, dim + 4);
    x[0] = (struct svm_node){1, -0.5};
    x[1] = (struct svm_node){(int)dim + 2, 1.25};
    x[2] = (struct svm_node){(int)dim + 4, -2.0};
    x[3].index = -1;
    expect_identical(m, x, dim + 4);
    for (size_t j = 0; j < dim; j++)
        x[j] = (struct svm_node){(int)j + 1, j % 3 == 0 ? 0.0 : 40.0 * nrand()};
    x[dim].index = -1;
    expect_identical(m, x, dim);
    expect_identical(m, x, dim + 3);
}

/* The model text partfit writes must be the file libsvm wrote. */
static void expect_same_file(const pair_of_models *m)
{
    FILE *f = fopen(m->path, "rb");
    assert_non_null(f);
    static char original[1 << 20];
    size_t len = fread(original, 1, sizeof original, f);
    fclose(f);
    assert_true(len < sizeof original);
    size_t size, written;
    assert_int_equal(pf_svm_save_size(m->pf, &size), PF_OK);
    assert_int_equal(size, len);
    char *text = malloc(size);
    assert_non_null(text);
    assert_int_equal(pf_svm_save_buffer(m->pf, text, size, &written), PF_OK);
    assert_int_equal(written, size);
    assert_memory_equal(text, original, len);
    free(text);
}

/* The batch call on rows (feature 0 dropped, as dense input has none) in dense_dim columns,
 * against libsvm row by row. */
static void expect_batch_identical(const pair_of_models *m, struct svm_node *const *rows,
                                   size_t n, size_t dense_dim)
{
    const size_t n_dec = m->info.n_decision_values;
    double *x = calloc(n * dense_dim + 1, sizeof *x), *dec = malloc((n * n_dec + 1) * sizeof *dec);
    double *labels = malloc(n * sizeof *labels), *dec2 = malloc((n * n_dec + 1) * sizeof *dec2);
    struct svm_node *row = malloc((dense_dim + 1) * sizeof *row);
    assert_true(x && dec && labels && dec2 && row);
    for (size_t i = 0; i < n; i++)
        for (const struct svm_node *p = rows[i]; p->index != -1; p++)
            if (p->index >= 1 && (size_t)p->index <= dense_dim)
                x[i * dense_dim + p->index - 1] = p->value;
    assert_int_equal(pf_svm_predict_values_dense_batch(m->pf, x, n, dense_dim, dec, n * n_dec,
                                                       labels), PF_OK);
    assert_int_equal(pf_svm_predict_values_dense_batch(m->pf, x, n, dense_dim, dec2, n * n_dec,
                                                       NULL), PF_OK);
    assert_memory_equal(dec, dec2, n * n_dec * sizeof *dec);
    for (size_t i = 0; i < n; i++) {
        size_t k = 0;
        for (size_t j = 0; j < dense_dim; j++)
            if (x[i * dense_dim + j] != 0)
                row[k++] = (struct svm_node){(int)j + 1, x[i * dense_dim + j]};
        row[k].index = -1;
        double ref[64];
        const double label = svm_predict_values(m->ref, row, ref);
        assert_memory_equal(ref, dec + i * n_dec, n_dec * sizeof(double));
        assert_memory_equal(&label, &labels[i], sizeof label);
    }
    free(x);
    free(dec);
    free(dec2);
    free(labels);
    free(row);
}

/* One configuration: train, save, load both ways, compare on held-out and edge inputs. */
static void check_configuration(enum task task, int svm_type, int kernel, int n_classes,
                                int probability, int first_index)
{
    const size_t dim = 7, n_train = task == TASK_CLASSES ? 40 * (size_t)n_classes : 90;
    dataset train = make_data(task, n_train, dim, n_classes, 0.2, first_index);
    dataset test = make_data(task, 60, dim, n_classes, 0.3, first_index);
    struct svm_problem prob = {(int)train.n, train.y, train.x};
    struct svm_parameter param = base_param(svm_type, kernel, dim, probability);
    assert_null(svm_check_parameter(&prob, &param));
    srand(1); /* libsvm's cross-validation folds for probabilities use rand() */
    struct svm_model *trained = svm_train(&prob, &param);
    assert_non_null(trained);
    pair_of_models m;
    save_and_load(trained, &m);
    svm_free_and_destroy_model(&trained);

    assert_int_equal(m.info.svm_type, svm_type);
    assert_int_equal(m.info.kernel, kernel);
    assert_int_equal(m.info.n_sv, (size_t)svm_get_nr_sv(m.ref));
    assert_int_equal(m.info.nr_class, (size_t)svm_get_nr_class(m.ref));
    if (svm_type == C_SVC || svm_type == NU_SVC) {
        int labels[16];
        svm_get_labels(m.ref, labels);
        assert_memory_equal(labels, m.info.labels, m.info.nr_class * sizeof(int));
        assert_int_equal(m.info.has_probability, probability);
    } else
        assert_int_equal(m.info.has_svr_sigma, probability && svm_type != ONE_CLASS);
    for (size_t i = 0; i < test.n; i++)
        expect_identical(&m, test.x[i], dim + (size_t)first_index);
    for (size_t i = 0; i < 10; i++)
        expect_identical(&m, train.x[i], dim + (size_t)first_index);
    expect_identical_on_edges(&m, dim);
    /* batches of odd sizes, inputs shorter and longer than the model */
    expect_batch_identical(&m, test.x, 13, dim + 3);
    expect_batch_identical(&m, test.x + 13, 1, dim);
    expect_batch_identical(&m, test.x + 14, 8, dim - 2);
    expect_same_file(&m);
    release(&m);
    dataset_free(&train);
    dataset_free(&test);
}

static const int all_kernels[] = {LINEAR, POLY, RBF, SIGMOID};

static void test_exact_two_class(void **state)
{
    (void)state;
    for (int p = 0; p <= 1; p++)
        for (int k = 0; k < 4; k++)
            check_configuration(TASK_CLASSES, C_SVC, all_kernels[k], 2, p, 1);
}

static void test_exact_multi_class(void **state)
{
    (void)state;
    for (int p = 0; p <= 1; p++)
        for (int k = 0; k < 4; k++) {
            check_configuration(TASK_CLASSES, C_SVC, all_kernels[k], 5, p, 1);
            check_configuration(TASK_CLASSES, NU_SVC, all_kernels[k], 4, p, 1);
        }
    /* Feature 0 in the model (libsvm allows it), so the dense copy has a column 0. */
    check_configuration(TASK_CLASSES, C_SVC, RBF, 4, 1, 0);
    check_configuration(TASK_CLASSES, C_SVC, LINEAR, 4, 0, 0);
}

static void test_exact_one_class_and_regression(void **state)
{
    (void)state;
    for (int k = 0; k < 4; k++) {
        check_configuration(TASK_DENSITY, ONE_CLASS, all_kernels[k], 1, 0, 1);
        for (int p = 0; p <= 1; p++) {
            check_configuration(TASK_REGRESSION, EPSILON_SVR, all_kernels[k], 1, p, 1);
            check_configuration(TASK_REGRESSION, NU_SVR, all_kernels[k], 1, p, 1);
        }
    }
}

/* A text-like model, 40 000 features and a handful used by each vector: too sparse for the
 * dense copy, so exact mode takes the sparse merge (and fast mode is unavailable). */
static void test_exact_sparse_model(void **state)
{
    (void)state;
    const size_t n = 120, per_row = 6;
    for (int kernel = 0; kernel < 4; kernel++) {
        struct svm_node *pool = calloc(n * (per_row + 1), sizeof *pool);
        struct svm_node **rows = calloc(n, sizeof *rows);
        double *y = calloc(n, sizeof *y);
        for (size_t i = 0; i < n; i++) {
            rows[i] = pool + i * (per_row + 1);
            int index = 0;
            y[i] = i % 2 ? 1 : -1;
            for (size_t k = 0; k < per_row; k++) {
                index += 1 + (int)(urand() * 6000);
                rows[i][k] = (struct svm_node){index, y[i] * 0.3 + nrand()};
            }
            rows[i][per_row].index = -1;
        }
        struct svm_problem prob = {(int)n, y, rows};
        struct svm_parameter param = base_param(C_SVC, all_kernels[kernel], 10, 1);
        srand(1);
        struct svm_model *trained = svm_train(&prob, &param);
        pair_of_models m;
        save_and_load(trained, &m);
        svm_free_and_destroy_model(&trained);
        assert_false(m.info.fast_available);
        assert_true(m.info.dim > 10000);
        for (size_t i = 0; i < n; i += 3) {
            /* held out: shift the indices of a training row */
            struct svm_node x[16];
            size_t k = 0;
            for (; rows[i][k].index != -1; k++)
                x[k] = (struct svm_node){rows[i][k].index + (int)(k % 2), rows[i][k].value};
            x[k].index = -1;
            expect_identical(&m, x, 0);
            expect_identical(&m, rows[i], 0);
        }
        expect_batch_identical(&m, rows, 9, 20000);
        expect_same_file(&m);
        release(&m);
        free(pool);
        free(rows);
        free(y);
    }
}

/* Non-finite input values: partfit gives libsvm's answer (NaN and all), via the merge. */
static void test_exact_non_finite_input(void **state)
{
    (void)state;
    dataset train = make_data(TASK_CLASSES, 120, 5, 3, 0.0, 1);
    struct svm_problem prob = {(int)train.n, train.y, train.x};
    for (int k = 0; k < 4; k++) {
        struct svm_parameter param = base_param(C_SVC, all_kernels[k], 5, 1);
        srand(1);
        struct svm_model *trained = svm_train(&prob, &param);
        pair_of_models m;
        save_and_load(trained, &m);
        svm_free_and_destroy_model(&trained);
        const double odd[] = {INFINITY, -INFINITY, NAN, 1e308};
        for (int v = 0; v < 4; v++) {
            struct svm_node x[] = {{1, 0.5}, {3, odd[v]}, {9, odd[v]}, {-1, 0}};
            expect_identical(&m, x, 0);
        }
        /* dense input must be finite */
        double dense[5] = {0, 0, NAN, 0, 0}, dec[3] = {7, 7, 7}, label = 7;
        assert_int_equal(pf_svm_predict_values_dense(m.pf, dense, 5, dec, 3, &label), PF_ERR_ARG);
        assert_true(dec[0] == 7 && label == 7);
        release(&m);
    }
    dataset_free(&train);
}

/* ---- fast mode ----------------------------------------------------------------------------- */

/* For each decision value of an input: |rho| + sum |coef K|, the scale its rounding error is
 * measured against (K computed here in double; this only sets the tolerance). */
static void decision_scales(const struct svm_model *ref, const double *x, size_t dim, double *scale)
{
    const int l = ref->l, k = ref->nr_class;
    double *kv = calloc((size_t)l, sizeof *kv);
    assert_non_null(kv);
    for (int i = 0; i < l; i++) {
        double dot = 0, d2 = 0;
        double *s = calloc(dim + 1, sizeof *s);
        for (const struct svm_node *p = ref->SV[i]; p->index != -1; p++) {
            if (p->index >= 1 && (size_t)p->index <= dim)
                s[p->index - 1] = p->value;
            else
                d2 += p->value * p->value;
        }
        for (size_t j = 0; j < dim; j++)
            dot += x[j] * s[j], d2 += (x[j] - s[j]) * (x[j] - s[j]);
        free(s);
        const struct svm_parameter *pa = &ref->param;
        kv[i] = pa->kernel_type == RBF ? exp(-pa->gamma * d2)
                : pa->kernel_type == POLY ? pow(pa->gamma * dot + pa->coef0, pa->degree)
                : pa->kernel_type == SIGMOID ? tanh(pa->gamma * dot + pa->coef0) : dot;
    }
    if (ref->param.svm_type != C_SVC && ref->param.svm_type != NU_SVC) {
        scale[0] = fabs(ref->rho[0]);
        for (int i = 0; i < l; i++)
            scale[0] += fabs(ref->sv_coef[0][i] * kv[i]);
    } else {
        int p = 0, start[16];
        start[0] = 0;
        for (int c = 1; c < k; c++)
            start[c] = start[c - 1] + ref->nSV[c - 1];
        for (int i = 0; i < k; i++)
            for (int j = i + 1; j < k; j++, p++) {
                scale[p] = fabs(ref->rho[p]);
                for (int s = 0; s < ref->nSV[i]; s++)
                    scale[p] += fabs(ref->sv_coef[j - 1][start[i] + s] * kv[start[i] + s]);
                for (int s = 0; s < ref->nSV[j]; s++)
                    scale[p] += fabs(ref->sv_coef[i][start[j] + s] * kv[start[j] + s]);
            }
    }
    free(kv);
}

typedef struct fast_report {
    size_t values, unclear, labels_compared;
    double worst; /* max |fast - exact| / scale */
} fast_report;

/* Fast mode on n float vectors against exact mode on the same (float) values. */
static void compare_fast(const pair_of_models *m, const float *xf, size_t n, size_t dim,
                         fast_report *rep)
{
    const size_t n_dec = m->info.n_decision_values;
    float *fast = malloc(n * n_dec * sizeof *fast);
    double *labels = malloc(n * sizeof *labels);
    double *x = malloc(dim * sizeof *x), *exact = malloc(n_dec * sizeof *exact);
    double *scale = malloc(n_dec * sizeof *scale);
    assert_int_equal(pf_svm_fast_decision(m->pf, xf, n, dim, fast, n * n_dec), PF_OK);
    assert_int_equal(pf_svm_fast_labels(m->pf, fast, n, labels), PF_OK);
    for (size_t i = 0; i < n; i++) {
        for (size_t j = 0; j < dim; j++)
            x[j] = xf[i * dim + j];
        double label;
        assert_int_equal(pf_svm_predict_values_dense(m->pf, x, dim, exact, n_dec, &label), PF_OK);
        decision_scales(m->ref, x, dim, scale);
        int clear = 1;
        for (size_t p = 0; p < n_dec; p++) {
            const double err = fabs((double)fast[i * n_dec + p] - exact[p]) / scale[p];
            if (err > rep->worst)
                rep->worst = err;
            assert_true(err <= 1e-4);
            rep->values++;
            if (fabs(exact[p]) > 1e-4 * scale[p])
                assert_int_equal(fast[i * n_dec + p] > 0, exact[p] > 0);
            else {
                rep->unclear++;
                clear = 0;
            }
        }
        if (m->info.svm_type == PF_SVM_EPSILON_SVR || m->info.svm_type == PF_SVM_NU_SVR)
            continue;
        if (clear) {
            assert_true(labels[i] == label);
            rep->labels_compared++;
        }
    }
    free(fast);
    free(labels);
    free(x);
    free(exact);
    free(scale);
}

static float *random_floats(size_t n, size_t dim, int unit)
{
    float *x = malloc(n * dim * sizeof *x);
    assert_non_null(x);
    for (size_t i = 0; i < n; i++) {
        double s = 0;
        for (size_t j = 0; j < dim; j++) {
            double v = 0.6 * nrand() + 0.8 * cos(1.7 * (double)(i % 5) + 2.3 * (double)j);
            x[i * dim + j] = (float)v;
            s += v * v;
        }
        if (unit)
            for (size_t j = 0; j < dim; j++)
                x[i * dim + j] = (float)(x[i * dim + j] / sqrt(s));
    }
    return x;
}

/* Every type and kernel, fast against exact. */
static void test_fast_matches_exact(void **state)
{
    (void)state;
    const size_t dim = 7;
    const struct {
        enum task task;
        int type, classes;
    } configs[] = {{TASK_CLASSES, C_SVC, 2}, {TASK_CLASSES, C_SVC, 5}, {TASK_CLASSES, NU_SVC, 3},
                   {TASK_DENSITY, ONE_CLASS, 1}, {TASK_REGRESSION, EPSILON_SVR, 1},
                   {TASK_REGRESSION, NU_SVR, 1}};
    static const char *const names[] = {"C-SVC 2 classes", "C-SVC 5 classes", "nu-SVC 3 classes",
                                        "one-class", "epsilon-SVR", "nu-SVR"};
    fast_report total = {0};
    for (size_t c = 0; c < sizeof configs / sizeof configs[0]; c++) {
        fast_report part = {0};
        for (int k = 0; k < 4; k++) {
            dataset train = make_data(configs[c].task, 150, dim, configs[c].classes, 0.0, 1);
            struct svm_problem prob = {(int)train.n, train.y, train.x};
            struct svm_parameter param = base_param(configs[c].type, all_kernels[k], dim, 0);
            struct svm_model *trained = svm_train(&prob, &param);
            pair_of_models m;
            save_and_load(trained, &m);
            svm_free_and_destroy_model(&trained);
            assert_true(m.info.fast_available);
            /* inputs shorter and longer than the model's dimension, and odd batch sizes;
             * every kernel variant this CPU runs */
            for (size_t d = dim - 2; d <= dim + 2; d += 2) {
                float *x = random_floats(37, d, 0);
                for (size_t v = 0; v < pf__svm_fast_variant_count(); v++)
                    if (pf__svm_fast_set_variant(m.pf, v))
                        compare_fast(&m, x, 37, d, &part);
                free(x);
            }
            release(&m);
            dataset_free(&train);
        }
        print_message("  %-17s (4 kernels): %4zu values, %3zu below 1e-4 x scale, worst %.2g\n",
                      names[c], part.values, part.unclear, part.worst);
        total.values += part.values;
        total.unclear += part.unclear;
        total.labels_compared += part.labels_compared;
        total.worst = part.worst > total.worst ? part.worst : total.worst;
    }
    print_message("fast vs exact, all types and kernels, every usable kernel variant: %zu "
                  "decision values, %zu below 1e-4 x scale, %zu labels equal, worst "
                  "|fast - exact| = %.2g x scale\n",
                  total.values, total.unclear, total.labels_compared, total.worst);
}

/* The heatmap's case: unit 277-dimensional descriptors, a two-class RBF model. */
static void test_fast_heatmap_case(void **state)
{
    (void)state;
    const size_t dim = 277, n_train = 400, n_test = 500;
    float *xf = random_floats(n_train, dim, 1);
    struct svm_node *pool = calloc(n_train * (dim + 1), sizeof *pool);
    struct svm_node **rows = calloc(n_train, sizeof *rows);
    double *y = calloc(n_train, sizeof *y);
    for (size_t i = 0; i < n_train; i++) {
        rows[i] = pool + i * (dim + 1);
        for (size_t j = 0; j < dim; j++)
            rows[i][j] = (struct svm_node){(int)j + 1, xf[i * dim + j]};
        rows[i][dim].index = -1;
        y[i] = i % 5 < 2 ? 1 : -1;
    }
    struct svm_problem prob = {(int)n_train, y, rows};
    struct svm_parameter param = base_param(C_SVC, RBF, dim, 0);
    param.gamma = 5; /* the paper's */
    struct svm_model *trained = svm_train(&prob, &param);
    pair_of_models m;
    save_and_load(trained, &m);
    svm_free_and_destroy_model(&trained);
    float *test = random_floats(n_test, dim, 1);
    const size_t chosen = pf__svm_fast_variant(m.pf);
    for (size_t v = 0; v < pf__svm_fast_variant_count(); v++) {
        if (!pf__svm_fast_set_variant(m.pf, v))
            continue;
        fast_report rep = {0};
        compare_fast(&m, test, n_test, dim, &rep);
        print_message("heatmap case (277-d unit vectors, RBF gamma 5, %zu SVs, %s): %zu of %zu "
                      "decision values below 1e-4 x scale, worst |fast - exact| = %.2g x "
                      "scale\n", m.info.n_sv, pf__svm_fast_variant_name(v), rep.unclear,
                      rep.values, rep.worst);
        assert_int_equal(rep.labels_compared + rep.unclear, n_test);
    }
    assert_true(pf__svm_fast_set_variant(m.pf, chosen));

    /* The cascade: a prefix of the SVs, and how far the rest can move the value. */
    float *full = malloc(n_test * sizeof *full), *part = malloc(n_test * sizeof *part);
    assert_int_equal(pf_svm_fast_decision(m.pf, test, n_test, dim, full, n_test), PF_OK);
    assert_int_equal(pf_svm_fast_decision_partial(m.pf, m.info.n_sv, test, n_test, dim, part,
                                                  n_test), PF_OK);
    assert_memory_equal(full, part, n_test * sizeof(float));
    double coef_sum = 0;
    for (int i = 0; i < m.ref->l; i++)
        coef_sum += fabs(m.ref->sv_coef[0][i]);
    double bound;
    assert_int_equal(pf_svm_fast_bound(m.pf, 0, &bound), PF_OK);
    assert_true(fabs(bound - coef_sum) <= 1e-9 * coef_sum);
    assert_int_equal(pf_svm_fast_bound(m.pf, m.info.n_sv, &bound), PF_OK);
    assert_true(bound == 0);
    double previous = coef_sum;
    const size_t prefixes[] = {0, 1, 7, 16, 17, 50, m.info.n_sv / 2, m.info.n_sv - 1};
    for (size_t t = 0; t < sizeof prefixes / sizeof prefixes[0]; t++) {
        const size_t k = prefixes[t];
        assert_int_equal(pf_svm_fast_decision_partial(m.pf, k, test, n_test, dim, part, n_test),
                         PF_OK);
        assert_int_equal(pf_svm_fast_bound(m.pf, k, &bound), PF_OK);
        assert_true(bound <= previous);
        previous = bound;
        for (size_t i = 0; i < n_test; i++)
            assert_true(fabs((double)full[i] - part[i]) <= bound + 1e-5 * (coef_sum + 1));
        if (k == 0)
            for (size_t i = 0; i < n_test; i++)
                assert_true(part[i] == (float)-m.ref->rho[0]);
    }
    free(full);
    free(part);
    free(test);
    release(&m);
    free(xf);
    free(pool);
    free(rows);
    free(y);
}

/* A two-class model of the given SVs (kernel: libsvm's kernel lines, "kernel_type rbf\ngamma 5"
 * say) in libsvm's format, loaded by both. */
static void model_of(const char *kernel, const float *sv, size_t n_sv, size_t dim,
                     pair_of_models *m)
{
    strcpy(m->path, "/tmp/partfit_svm_XXXXXX");
    int fd = mkstemp(m->path);
    assert_true(fd >= 0);
    FILE *f = fdopen(fd, "w");
    assert_non_null(f);
    fprintf(f, "svm_type c_svc\n%s\nnr_class 2\ntotal_sv %zu\nrho 0.125\nlabel 1 -1\n"
               "nr_sv %zu %zu\nSV\n", kernel, n_sv, n_sv / 2, n_sv - n_sv / 2);
    for (size_t i = 0; i < n_sv; i++) {
        fprintf(f, "%.17g", (i < n_sv / 2 ? 1 : -1) * (0.05 + 2 * urand()));
        for (size_t j = 0; j < dim; j++)
            fprintf(f, " %zu:%.9g", j + 1, sv[i * dim + j]);
        fprintf(f, "\n");
    }
    assert_int_equal(fclose(f), 0);
    m->ref = svm_load_model(m->path);
    assert_non_null(m->ref);
    assert_int_equal(pf_svm_load_file(m->path, &m->pf), PF_OK);
    assert_int_equal(pf_svm_get_info(m->pf, &m->info), PF_OK);
}

/* A two-class RBF model of n_sv unit SVs. */
static void rbf_model(size_t n_sv, size_t dim, double gamma, pair_of_models *m)
{
    float *sv = random_floats(n_sv, dim, 1);
    char kernel[64];
    snprintf(kernel, sizeof kernel, "kernel_type rbf\ngamma %g", gamma);
    model_of(kernel, sv, n_sv, dim, m);
    free(sv);
}

/* Fast mode's kernel variants (AVX-512, AVX2, portable: each one this CPU runs) against exact
 * mode, on the heatmap's case with SV counts that leave partial panels of SVs, batches that
 * span several chunks and end in partial tiles; an input's value must not depend on the batch
 * it comes in, and prefixes (the cascade) must agree across variants. */
static void test_fast_variants(void **state)
{
    (void)state;
    const size_t dim = 277, n = 850; /* chunks of 384, 384, 82: a partial chunk, partial tiles */
    /* panels of 32: 10 and a few, 1 and a half, a few; then kernel values of 1e-12 and far
     * below (fast mode flushes those below FLT_MIN to 0) */
    const size_t n_svs[] = {333, 40, 7, 100};
    const double gammas[] = {5, 5, 5, 40};
    const size_t count = pf__svm_fast_variant_count();
    float *x = random_floats(n, dim, 1);
    float *all = malloc(count * n * sizeof *all), *dec = malloc(n * sizeof *dec);
    assert_non_null(all);
    assert_non_null(dec);
    size_t tested = 0;
    for (size_t k = 0; k < sizeof n_svs / sizeof n_svs[0]; k++) {
        pair_of_models m;
        rbf_model(n_svs[k], dim, gammas[k], &m);
        assert_true(m.info.fast_available);
        /* a model takes the widest variant this CPU runs */
        size_t widest = 0;
        while (!pf__svm_fast_variant_usable(widest))
            widest++;
        assert_int_equal(pf__svm_fast_variant(m.pf), widest);
        double coef_sum = fabs(m.ref->rho[0]);
        for (int i = 0; i < m.ref->l; i++)
            coef_sum += fabs(m.ref->sv_coef[0][i]);
        for (size_t v = 0; v < count; v++) {
            if (!pf__svm_fast_set_variant(m.pf, v)) {
                if (k == 0)
                    print_message("  variant %s: this CPU does not run it, not tested\n",
                                  pf__svm_fast_variant_name(v));
                continue;
            }
            assert_int_equal(pf__svm_fast_variant(m.pf), v);
            fast_report rep = {0};
            compare_fast(&m, x, n, dim, &rep);
            print_message("  variant %-8s: %3zu SVs, gamma %3g: %zu values, %zu below 1e-4 x "
                          "scale, worst |fast - exact| = %.2g x scale\n",
                          pf__svm_fast_variant_name(v), m.info.n_sv, gammas[k], rep.values,
                          rep.unclear, rep.worst);
            tested += k == 0;
            /* the same bits whatever the batch; the floating-point mode left as it was */
            float *ref = all + v * n;
#if defined(__x86_64__)
            const unsigned int csr = _mm_getcsr();
#endif
            assert_int_equal(pf_svm_fast_decision(m.pf, x, n, dim, ref, n), PF_OK);
#if defined(__x86_64__)
            assert_int_equal(_mm_getcsr(), csr);
#endif
            const size_t batches[] = {1, 5, 13, 100, 193};
            for (size_t b = 0; b < sizeof batches / sizeof batches[0]; b++) {
                for (size_t i = 0; i < n; i += batches[b]) {
                    const size_t len = n - i < batches[b] ? n - i : batches[b];
                    assert_int_equal(pf_svm_fast_decision(m.pf, x + i * dim, len, dim, dec + i,
                                                          len), PF_OK);
                }
                assert_memory_equal(dec, ref, n * sizeof *dec);
            }
            /* prefixes: within rounding of the first variant's, and within the bound */
            const size_t prefixes[] = {0, 1, 15, 16, 17, 31, 32, 33, 48, n_svs[k] - 1};
            float *full = ref;
            for (size_t t = 0; t < sizeof prefixes / sizeof prefixes[0]; t++) {
                const size_t p = prefixes[t] < n_svs[k] ? prefixes[t] : n_svs[k];
                float *part = malloc(n * sizeof *part), *first = malloc(n * sizeof *first);
                assert_non_null(part);
                assert_non_null(first);
                double bound;
                assert_int_equal(pf_svm_fast_bound(m.pf, p, &bound), PF_OK);
                assert_int_equal(pf_svm_fast_decision_partial(m.pf, p, x, n, dim, part, n),
                                 PF_OK);
                assert_true(pf__svm_fast_set_variant(m.pf, widest));
                assert_int_equal(pf_svm_fast_decision_partial(m.pf, p, x, n, dim, first, n),
                                 PF_OK);
                assert_true(pf__svm_fast_set_variant(m.pf, v));
                for (size_t i = 0; i < n; i++) {
                    assert_true(fabs((double)part[i] - first[i]) <= 1e-5 * coef_sum);
                    assert_true(fabs((double)full[i] - part[i]) <= bound + 1e-5 * coef_sum);
                }
                free(part);
                free(first);
            }
        }
        /* the variants agree with each other */
        for (size_t v = 1; v < count; v++)
            if (pf__svm_fast_variant_usable(v))
                for (size_t i = 0; i < n; i++)
                    assert_true(fabs((double)all[v * n + i] - all[widest * n + i]) <=
                                1e-5 * coef_sum);
        release(&m);
    }
    print_message("fast-mode kernel variants tested: %zu of %zu\n", tested, count);
    assert_true(tested >= 1);
    /* bad variant numbers change nothing */
    assert_false(pf__svm_fast_set_variant(NULL, 0));
    assert_null(pf__svm_fast_variant_name(count));
    assert_false(pf__svm_fast_variant_usable(count));
    assert_int_equal(pf__svm_fast_variant(NULL), count);
    free(x);
    free(all);
    free(dec);
}

/* ---- the file format ------------------------------------------------------------------------ */

static char *read_file(const char *path, size_t *len)
{
    FILE *f = fopen(path, "rb");
    assert_non_null(f);
    static char buf[1 << 16];
    *len = fread(buf, 1, sizeof buf, f);
    fclose(f);
    char *copy = malloc(*len + 1);
    memcpy(copy, buf, *len);
    copy[*len] = '\0';
    return copy;
}

/* A 3.37 one-class model with prob_density_marks (made from a 3.24 model and 3.37's rule). */
/* The q16 variant's error bound: each entry of an input and of an SV moves by at most half a
 * unit of its scale, the scale set by its largest entry (to 32767) or its norm (to below
 * 46341, here 46000 to be safe): |e| <= eps = 0.5 sqrt(d) max(top / 32767, |v| / 46000). A dot
 * product moves by at most eps_x |s| + |x| eps_s + eps_x eps_s; a distance D by at most
 * eta = eps_x + eps_s, so e^(-gamma D^2) by at most gamma (2 D eta + eta^2) e^(-gamma
 * max(D - eta, 0)^2). Summed with |coef|, plus the float arithmetic's 1e-5 x scale. */
static double dot_of(const double *a, const double *b, size_t n)
{
    double sum = 0;
    for (size_t j = 0; j < n; j++)
        sum += a[j] * b[j];
    return sum;
}

static double q16_eps(const double *v, size_t d)
{
    double top = 0, norm = 0;
    for (size_t j = 0; j < d; j++) {
        top = fmax(top, fabs(v[j]));
        norm += v[j] * v[j];
    }
    return 0.5 * sqrt((double)d) * fmax(top / 32767, sqrt(norm) / 46000);
}

static void check_q16_bound(const pair_of_models *m, const float *xf, size_t n, size_t dim,
                            double *worst_share)
{
    const struct svm_model *ref = m->ref;
    const int rbf = ref->param.kernel_type == RBF;
    assert_true(rbf || ref->param.kernel_type == LINEAR);
    const size_t width = dim > (size_t)m->info.dim ? dim : (size_t)m->info.dim;
    float *fast = malloc(n * sizeof *fast);
    double *x = calloc(width, sizeof *x), *sv = calloc(width, sizeof *sv);
    assert_non_null(fast);
    assert_non_null(x);
    assert_non_null(sv);
    assert_int_equal(pf_svm_fast_decision(m->pf, xf, n, dim, fast, n), PF_OK);
    for (size_t i = 0; i < n; i++) {
        for (size_t j = 0; j < dim; j++)
            x[j] = xf[i * dim + j];
        double exact, label, scale;
        assert_int_equal(pf_svm_predict_values_dense(m->pf, x, dim, &exact, 1, &label), PF_OK);
        decision_scales(ref, x, dim, &scale);
        const double eps_x = q16_eps(x, dim), x_norm = sqrt(dot_of(x, x, width));
        double bound = 1e-5 * scale;
        for (int k = 0; k < ref->l; k++) {
            memset(sv, 0, width * sizeof *sv);
            for (const struct svm_node *p = ref->SV[k]; p->index != -1; p++)
                sv[p->index - 1] = p->value;
            const double eps_s = q16_eps(sv, (size_t)m->info.dim);
            double moved;
            if (rbf) {
                double d2 = 0;
                for (size_t j = 0; j < width; j++)
                    d2 += (x[j] - sv[j]) * (x[j] - sv[j]);
                const double dist = sqrt(d2), eta = eps_x + eps_s, g = ref->param.gamma;
                const double near = fmax(dist - eta, 0);
                moved = g * (2 * dist * eta + eta * eta) * exp(-g * near * near);
            } else {
                moved = eps_x * sqrt(dot_of(sv, sv, width)) + x_norm * eps_s + eps_x * eps_s;
            }
            bound += fabs(ref->sv_coef[0][k]) * moved;
        }
        const double err = fabs((double)fast[i] - exact);
        assert_true(err <= bound);
        *worst_share = fmax(*worst_share, err / bound);
    }
    free(fast);
    free(x);
    free(sv);
}

/* The q16 variant within its bound at its limits: vectors whose scale is set by their norm
 * (flat) or by their largest entry (one spike), large and small, each against itself (where
 * a dot product is largest: an int32 sum would overflow there first) and against its
 * negative; linear (the dot product itself) and RBF kernels; and on the heatmap's case. */
static void test_fast_q16_bound(void **state)
{
    (void)state;
    const size_t q16 = pf__svm_fast_variant_named("q16");
    if (q16 == pf__svm_fast_variant_count()) {
        print_message("no q16 variant on this target, not tested\n");
        return;
    }
    enum { DIM = 277, KINDS = 8 };
    float *x = calloc(2 * KINDS * DIM, sizeof *x);
    assert_non_null(x);
    for (size_t j = 0; j < DIM; j++) {
        float *v = x;
        v[0 * DIM + j] = 1 / sqrtf(DIM);                  /* flat, unit */
        v[1 * DIM + j] = j == 5 ? 1 : 0;                  /* one-hot */
        v[2 * DIM + j] = j == 9 ? 0.9f : 0.02f;           /* a spike over a floor */
        v[3 * DIM + j] = 1000;                            /* flat, large */
        v[4 * DIM + j] = 1e-3f * (j % 2 ? 1 : -1);        /* flat, small, signs alternating */
        v[5 * DIM + j] = j % 3 ? 0.05f : -0.05f;          /* flat, mixed signs */
        v[6 * DIM + j] = (float)(j + 1) / DIM;            /* a ramp */
        v[7 * DIM + j] = j < 2 ? 1e-3f : 30.0f / DIM;     /* flat but for a small start */
    }
    for (size_t k = 0; k < KINDS * DIM; k++)
        x[KINDS * DIM + k] = -x[k];
    const char *const kernels[] = {"kernel_type linear", "kernel_type rbf\ngamma 5",
                                   "kernel_type rbf\ngamma 0.0001"};
    const char *const names[] = {"linear", "RBF gamma 5", "RBF gamma 1e-4"};
    for (size_t k = 0; k < sizeof kernels / sizeof kernels[0]; k++) {
        pair_of_models m;
        model_of(kernels[k], x, KINDS, DIM, &m); /* the SVs: the first KINDS inputs */
        assert_true(pf__svm_fast_set_variant(m.pf, q16));
        double share = 0;
        check_q16_bound(&m, x, 2 * KINDS, DIM, &share);
        print_message("  q16 at its limits, %s: worst error %.2f of the bound\n", names[k],
                      share);
        release(&m);
    }
    free(x);
    /* unit descriptors, one model, inputs shorter and longer than it */
    pair_of_models m;
    rbf_model(300, DIM, 5, &m);
    assert_true(pf__svm_fast_set_variant(m.pf, q16));
    for (size_t d = DIM - 1; d <= DIM + 1; d++) {
        float *u = random_floats(200, d, 1);
        double share = 0;
        check_q16_bound(&m, u, 200, d, &share);
        print_message("  q16, 300 unit SVs, gamma 5, inputs of %zu: worst error %.2f of the "
                      "bound\n", d, share);
        free(u);
    }
    release(&m);
}

static void test_format_337_one_class(void **state)
{
    (void)state;
    const char *path = SVM_DATA_DIR "/one_class_3.37.model";
    size_t len;
    char *text = read_file(path, &len);
    pf_svm_model *m;
    assert_int_equal(pf_svm_load_buffer(text, len, &m), PF_OK);
    pf_svm_info info;
    pf_svm_get_info(m, &info);
    assert_int_equal(info.svm_type, PF_SVM_ONE_CLASS);
    assert_true(info.has_probability);
    assert_int_equal(info.n_sv, 16);

    /* Saving gives the file back, the marks line where 3.37 writes it. */
    size_t size, written;
    assert_int_equal(pf_svm_save_size(m, &size), PF_OK);
    char *again = malloc(size);
    assert_int_equal(pf_svm_save_buffer(m, again, size, &written), PF_OK);
    assert_int_equal(written, len);
    assert_memory_equal(again, text, len);
    free(again);

    /* Without the marks line it is a 3.24 file: libsvm 3.24 gives the decision values. */
    char *mark_line = strstr(text, "prob_density_marks");
    assert_non_null(mark_line);
    char *eol = strchr(mark_line, '\n');
    memmove(mark_line, eol + 1, strlen(eol + 1) + 1);
    char tmp[] = "/tmp/partfit_svm_oc_XXXXXX";
    int fd = mkstemp(tmp);
    assert_true(fd >= 0);
    assert_int_equal(write(fd, text, strlen(text)), (ssize_t)strlen(text));
    close(fd);
    struct svm_model *ref = svm_load_model(tmp);
    assert_non_null(ref);
    const double marks[10] = {-0.6428914693629646, -0.30774500018566875, -0.097900743584993677,
                              -0.036025480100725815, -0.0054255969944245752, 0.03437436606390154,
                              0.14288239358854971, 0.31441669682921369, 0.45558483068697231,
                              0.54620791255704848};
    int bins[12] = {0};
    for (int i = 0; i < 400; i++) {
        struct svm_node x[] = {{1, 2.4 * urand() - 1.2}, {2, 2.4 * urand() - 1.2},
                               {3, 2 * urand() - 1}, {-1, 0}};
        pf_svm_node y[3] = {{1, x[0].value}, {2, x[1].value}, {3, x[2].value}};
        double ref_dec, dec, label, prob[2];
        double ref_label = svm_predict_values(ref, x, &ref_dec);
        assert_int_equal(pf_svm_predict_values(m, y, 3, &dec, 1, &label), PF_OK);
        assert_memory_equal(&ref_dec, &dec, sizeof dec);
        assert_true(ref_label == label);
        assert_int_equal(pf_svm_predict_probability(m, y, 3, prob, 2, &label), PF_OK);
        /* 3.37: below the first mark 0.001, above the last 0.999, else i/10 for the first
         * mark i the value is under */
        double expected = 0;
        int bin = 0;
        if (dec < marks[0])
            expected = 0.001;
        else if (dec > marks[9])
            expected = 0.999, bin = 11;
        else
            for (int b = 1; b < 10; b++)
                if (dec < marks[b]) {
                    expected = b / 10.0, bin = b;
                    break;
                }
        bins[bin]++;
        assert_true(prob[0] == expected && prob[1] == 1 - expected);
        assert_true(label == ref_label);
    }
    int used = 0;
    for (int b = 0; b < 12; b++)
        used += bins[b] > 0;
    assert_true(used >= 6); /* the inputs reach many bins, not just the two ends */
    svm_free_and_destroy_model(&ref);
    remove(tmp);
    pf_svm_free(m);
    free(text);
}

static const char good_model[] =
    "svm_type c_svc\n"
    "kernel_type rbf\n"
    "gamma 0.5\n"
    "nr_class 2\n"
    "total_sv 3\n"
    "rho 0.25\n"
    "label 1 -1\n"
    "nr_sv 2 1\n"
    "SV\n"
    "1 1:0.5 3:-1 \n"
    "0.5 2:1 \n"
    "-1.5 1:-0.25 2:0.125 4:2 \n";

static enum pf_status load_text(const char *text)
{
    pf_svm_model *m = (pf_svm_model *)&m; /* must come back NULL on failure */
    enum pf_status status = pf_svm_load_buffer(text, strlen(text), &m);
    if (status != PF_OK)
        assert_null(m);
    pf_svm_free(m);
    return status;
}

/* good_model with one line replaced (the line starting with `key`) or removed (NULL). */
static enum pf_status load_with_line(const char *key, const char *line)
{
    char text[1024];
    const char *at = strstr(good_model, key);
    assert_non_null(at);
    const char *eol = strchr(at, '\n') + 1;
    snprintf(text, sizeof text, "%.*s%s%s", (int)(at - good_model), good_model, line ? line : "",
             eol);
    return load_text(text);
}

static void test_format_hostile(void **state)
{
    (void)state;
    assert_int_equal(load_text(good_model), PF_OK);
    static const struct {
        const char *key, *line;
        enum pf_status expect;
    } cases[] = {
        {"kernel_type", "kernel_type precomputed\n", PF_ERR_UNSUPPORTED},
        {"kernel_type", "kernel_type gaussian\n", PF_ERR_PARSE},
        {"svm_type", "svm_type c_svr\n", PF_ERR_PARSE},
        {"svm_type", NULL, PF_ERR_PARSE},
        {"gamma", NULL, PF_ERR_PARSE},
        {"gamma", "gamma nan\n", PF_ERR_PARSE},
        {"gamma", "gamma inf\n", PF_ERR_PARSE},
        {"gamma", "gamma 1e999\n", PF_ERR_PARSE},
        {"gamma", "gamma 0,5\n", PF_ERR_PARSE},
        {"gamma", "gamma 0x1p-1\n", PF_OK}, /* strtod's hex, as libsvm reads it */
        {"rho", "rho NaN\n", PF_ERR_PARSE},
        {"rho", "rho\n", PF_ERR_PARSE},
        {"rho", NULL, PF_ERR_PARSE},
        {"nr_class", "nr_class 2147483647\n", PF_ERR_PARSE},
        {"nr_class", "nr_class 99999999999\n", PF_ERR_PARSE},
        {"nr_class", "nr_class -1\n", PF_ERR_PARSE},
        {"nr_class", "nr_class 0\n", PF_ERR_PARSE},
        {"nr_class", "nr_class 3\n", PF_ERR_PARSE}, /* rho then lacks values */
        {"total_sv", "total_sv 2147483647\n", PF_ERR_PARSE},
        {"total_sv", "total_sv -3\n", PF_ERR_PARSE},
        {"total_sv", "total_sv 4\n", PF_ERR_PARSE},
        {"total_sv", "total_sv 2\n", PF_ERR_PARSE}, /* nr_sv sums to 3; one SV line left over */
        {"label", NULL, PF_ERR_PARSE},
        {"label", "label 1\n", PF_ERR_PARSE},
        {"nr_sv", "nr_sv 3 0\n", PF_OK},
        {"nr_sv", "nr_sv 2 2\n", PF_ERR_PARSE},
        {"nr_sv", "nr_sv 4 -1\n", PF_ERR_PARSE},
        {"nr_sv", "nr_sv 2147483647 2147483647\n", PF_ERR_PARSE},
        {"nr_sv", "nr_sv 2147483647 -2147483644\n", PF_ERR_PARSE},
        {"nr_sv", NULL, PF_ERR_PARSE},
        {"nr_sv", "nr_sv 2 1\nnr_sv 2 1\n", PF_ERR_PARSE}, /* twice */
        {"nr_sv", "nr_sv 2 1\nweights 1 1\n", PF_ERR_PARSE},
        {"nr_sv", "nr_sv 2 1\nprobA 1\n", PF_OK},
        {"nr_sv", "nr_sv 2 1\nprobA inf\n", PF_ERR_PARSE},
        {"SV", NULL, PF_ERR_PARSE},
        {"SV", "SV trailing\n", PF_ERR_PARSE},
        {"SV", "SV  \r\n", PF_OK},
        {"1 1:0.5", "1 3:-1 1:0.5\n", PF_ERR_PARSE},   /* indices out of order */
        {"1 1:0.5", "1 1:0.5 1:0.5\n", PF_ERR_PARSE},  /* repeated */
        {"1 1:0.5", "1 -1:0.5\n", PF_ERR_PARSE},
        {"1 1:0.5", "1 +1:0.5\n", PF_ERR_PARSE},
        {"1 1:0.5", "1 1:nan\n", PF_ERR_PARSE},
        {"1 1:0.5", "1 1:-inf\n", PF_ERR_PARSE},
        {"1 1:0.5", "inf 1:0.5\n", PF_ERR_PARSE},
        {"1 1:0.5", "1 1:\n", PF_ERR_PARSE},
        {"1 1:0.5", "1 :1\n", PF_ERR_PARSE},
        {"1 1:0.5", "1 1:2:3\n", PF_ERR_PARSE},
        {"1 1:0.5", "1 1 0.5\n", PF_ERR_PARSE},
        {"1 1:0.5", "1 99999999999:1\n", PF_ERR_PARSE},
        {"1 1:0.5", "1:0.5\n", PF_ERR_PARSE},          /* no coefficient */
        {"1 1:0.5", "\n", PF_ERR_PARSE},
        {"1 1:0.5", "1 0:0.5 2147483647:1\n", PF_OK},  /* feature 0 and the largest index */
        {"1 1:0.5", "1\t1:0.5\t3:-1\r\n", PF_OK},
        {"1 1:0.5", "1 1:0.5 3:-1\n\n\n", PF_ERR_PARSE}, /* an empty line where an SV goes */
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        enum pf_status got = load_with_line(cases[i].key, cases[i].line);
        if (got != cases[i].expect)
            print_error("case %zu (%s -> %s): got %s\n", i, cases[i].key,
                        cases[i].line ? cases[i].line : "(removed)", pf_status_str(got));
        assert_int_equal(got, cases[i].expect);
    }
    char text[1024];
    snprintf(text, sizeof text, "%s  \n\n", good_model);
    assert_int_equal(load_text(text), PF_OK); /* trailing whitespace is fine */
    snprintf(text, sizeof text, "%s1 1:1\n", good_model);
    assert_int_equal(load_text(text), PF_ERR_PARSE); /* an SV more than total_sv says */
    snprintf(text, sizeof text, "%sx", good_model);
    assert_int_equal(load_text(text), PF_ERR_PARSE);
    /* one-class and regression have exactly two "classes" */
    assert_int_equal(load_text("svm_type one_class\nkernel_type linear\nnr_class 3\ntotal_sv 0\n"
                               "rho 1 2 3\nSV\n"), PF_ERR_PARSE);
    assert_int_equal(load_text("svm_type epsilon_svr\nkernel_type linear\nnr_class 2\ntotal_sv 0\n"
                               "rho 0.5\nSV\n"), PF_OK);
    assert_int_equal(load_text("svm_type epsilon_svr\nkernel_type polynomial\ngamma 1\ncoef0 0\n"
                               "nr_class 2\ntotal_sv 0\nrho 0.5\nSV\n"), PF_ERR_PARSE); /* degree */
    /* arrays before nr_class */
    assert_int_equal(load_text("svm_type epsilon_svr\nkernel_type linear\nrho 0.5\nnr_class 2\n"
                               "total_sv 0\nSV\n"), PF_ERR_PARSE);
    /* a buffer that is not text at all, and NUL bytes inside one */
    const char binary[] = {'s', 'v', 'm', '_', 't', 'y', 'p', 'e', 0, 'c', '_', 's', 'v', 'c'};
    pf_svm_model *m;
    assert_int_equal(pf_svm_load_buffer(binary, sizeof binary, &m), PF_ERR_PARSE);
    assert_null(m);
    assert_int_equal(pf_svm_load_buffer(good_model, 0, &m), PF_ERR_PARSE);
    assert_int_equal(pf_svm_load_buffer(NULL, 10, &m), PF_ERR_NULL);
    assert_int_equal(pf_svm_load_buffer(good_model, 10, NULL), PF_ERR_NULL);
    assert_int_equal(pf_svm_load_file("/nonexistent/model", &m), PF_ERR_IO);
    assert_null(m);
    assert_int_equal(pf_svm_load_file("/tmp", &m), PF_ERR_IO); /* a directory */
    assert_null(m);
    assert_int_equal(pf_svm_load_file(NULL, &m), PF_ERR_NULL);
}

/* Every prefix of a real model: a clear status, never a crash or a leak; one that stops
 * before the last SV line starts cannot load. */
static void test_format_truncated(void **state)
{
    (void)state;
    dataset train = make_data(TASK_CLASSES, 60, 4, 3, 0.1, 1);
    struct svm_problem prob = {(int)train.n, train.y, train.x};
    struct svm_parameter param = base_param(C_SVC, POLY, 4, 1);
    srand(1);
    struct svm_model *trained = svm_train(&prob, &param);
    pair_of_models m;
    save_and_load(trained, &m);
    svm_free_and_destroy_model(&trained);
    size_t len;
    char *text = read_file(m.path, &len);
    const char *last_line = text + len - 1;
    while (last_line > text && last_line[-1] != '\n')
        last_line--;
    size_t loaded = 0;
    for (size_t cut = 0; cut < len; cut++) {
        pf_svm_model *p = NULL;
        enum pf_status status = pf_svm_load_buffer(text, cut, &p);
        assert_true(status == PF_OK || status == PF_ERR_PARSE);
        if (status == PF_OK) {
            assert_true(text + cut > last_line);
            loaded++;
            double dec[3];
            pf_svm_node x[] = {{1, 0.5}, {2, -0.5}};
            assert_int_equal(pf_svm_predict_values(p, x, 2, dec, 3, NULL), PF_OK);
        } else
            assert_null(p);
        pf_svm_free(p);
    }
    assert_true(loaded > 0);
    free(text);
    release(&m);
    dataset_free(&train);
}

/* Deterministic byte mutations of real models: whatever loads can predict and round-trips. */
static void test_format_mutations(void **state)
{
    (void)state;
    dataset train = make_data(TASK_CLASSES, 50, 3, 3, 0.1, 1);
    struct svm_problem prob = {(int)train.n, train.y, train.x};
    struct svm_parameter param = base_param(C_SVC, RBF, 3, 1);
    srand(1);
    struct svm_model *trained = svm_train(&prob, &param);
    pair_of_models m;
    save_and_load(trained, &m);
    svm_free_and_destroy_model(&trained);
    size_t len;
    char *text = read_file(m.path, &len);
    static const char alphabet[] = "0123456789 \n:-+.eE\tnaif";
    size_t loaded = 0;
    for (int trial = 0; trial < 3000; trial++) {
        char *copy = malloc(len);
        memcpy(copy, text, len);
        int edits = 1 + (int)(urand() * 3);
        for (int e = 0; e < edits; e++)
            copy[(size_t)(urand() * len)] = alphabet[(size_t)(urand() * (sizeof alphabet - 1))];
        pf_svm_model *p;
        enum pf_status status = pf_svm_load_buffer(copy, len, &p);
        assert_true(status == PF_OK || status == PF_ERR_PARSE || status == PF_ERR_UNSUPPORTED);
        if (status == PF_OK) {
            loaded++;
            pf_svm_info info;
            pf_svm_get_info(p, &info);
            double dec[64], label;
            pf_svm_node x[] = {{1, 0.5}, {2, -0.5}, {5, 1}};
            if (info.n_decision_values <= 64)
                assert_int_equal(pf_svm_predict_values(p, x, 3, dec, 64, &label), PF_OK);
            size_t size, written;
            pf_svm_save_size(p, &size);
            char *saved = malloc(size + 1);
            assert_int_equal(pf_svm_save_buffer(p, saved, size, &written), PF_OK);
            pf_svm_model *q;
            assert_int_equal(pf_svm_load_buffer(saved, written, &q), PF_OK);
            size_t size2;
            pf_svm_save_size(q, &size2);
            assert_int_equal(size2, size);
            pf_svm_free(q);
            free(saved);
        }
        pf_svm_free(p);
        free(copy);
    }
    print_message("mutations: %zu of 3000 mutated models still loaded\n", loaded);
    free(text);
    release(&m);
    dataset_free(&train);
}

/* One fuzz regression file: a clear status, and if it loads, every prediction works. 0 if so. */
static int check_regression_file(const char *path)
{
    pf_svm_model *m;
    enum pf_status status = pf_svm_load_file(path, &m);
    if (status != PF_OK)
        return !(status == PF_ERR_PARSE || status == PF_ERR_UNSUPPORTED) || m != NULL;
    pf_svm_info info;
    pf_svm_get_info(m, &info);
    int bad = 0;
    pf_svm_node x[] = {{1, 0.5}, {3, -0.25}};
    double dense[3] = {0.5, 0, -0.25}, label, dec[64];
    bad |= pf_svm_predict(m, x, 2, &label) != PF_OK;
    if (info.n_decision_values <= 64) {
        bad |= pf_svm_predict_values_dense(m, dense, 3, dec, 64, &label) != PF_OK;
        bad |= pf_svm_predict_values_dense_batch(m, dense, 1, 3, dec, 64, &label) != PF_OK;
        if (info.fast_available) {
            float xf[3] = {0.5f, 0, -0.25f}, fdec[64];
            bad |= pf_svm_fast_decision(m, xf, 1, 3, fdec, 64) != PF_OK;
        }
    }
    pf_svm_free(m);
    return bad;
}

#if defined(__SANITIZE_ADDRESS__)
#define ADDRESS_LIMIT 0 /* AddressSanitizer reserves terabytes of shadow: no limit */
#else
#define ADDRESS_LIMIT ((rlim_t)1 << 30)
#endif

/* Inputs the fuzzer found troublesome, kept as files (tests/data/svm/fuzz-*): each must give
 * a clear status and, if it loads, predict. Each runs in a child process limited to 1 GB of
 * address space, as the fuzzer's memory limit was what they broke. */
static void test_format_fuzz_regressions(void **state)
{
    (void)state;
    DIR *dir = opendir(SVM_DATA_DIR);
    assert_non_null(dir);
    struct dirent *e;
    size_t files = 0;
    while ((e = readdir(dir))) {
        if (strncmp(e->d_name, "fuzz-", 5) != 0)
            continue;
        char path[512];
        snprintf(path, sizeof path, "%s/%s", SVM_DATA_DIR, e->d_name);
        pid_t child = fork();
        assert_true(child >= 0);
        if (child == 0) {
            if (ADDRESS_LIMIT) {
                struct rlimit limit = {ADDRESS_LIMIT, ADDRESS_LIMIT};
                setrlimit(RLIMIT_AS, &limit);
            }
            _exit(check_regression_file(path));
        }
        int wstatus;
        assert_int_equal(waitpid(child, &wstatus, 0), child);
        if (!WIFEXITED(wstatus) || WEXITSTATUS(wstatus) != 0)
            print_error("fuzz regression %s failed\n", e->d_name);
        assert_true(WIFEXITED(wstatus) && WEXITSTATUS(wstatus) == 0);
        files++;
    }
    closedir(dir);
    print_message("fuzz regressions: %zu files\n", files);
}

/* ---- saving -------------------------------------------------------------------------------- */

static void test_save(void **state)
{
    (void)state;
    pf_svm_model *m;
    assert_int_equal(pf_svm_load_buffer(good_model, strlen(good_model), &m), PF_OK);
    size_t size, written = 12345;
    assert_int_equal(pf_svm_save_size(m, &size), PF_OK);
    char *buf = malloc(size + 8);
    memset(buf, '#', size + 8);
    assert_int_equal(pf_svm_save_buffer(m, buf, size - 1, &written), PF_ERR_SIZE);
    assert_int_equal(written, 12345);
    assert_true(buf[0] == '#');
    assert_int_equal(pf_svm_save_buffer(m, buf, size + 8, &written), PF_OK);
    assert_int_equal(written, size);
    assert_true(buf[size] == '#');
    /* libsvm's layout: %.17g parameters, %.8g values, a space after every SV field */
    const char *expect =
        "svm_type c_svc\nkernel_type rbf\ngamma 0.5\nnr_class 2\ntotal_sv 3\nrho 0.25\n"
        "label 1 -1\nnr_sv 2 1\nSV\n1 1:0.5 3:-1 \n0.5 2:1 \n-1.5 1:-0.25 2:0.125 4:2 \n";
    assert_int_equal(size, strlen(expect));
    assert_memory_equal(buf, expect, size);

    char path[] = "/tmp/partfit_svm_save_XXXXXX";
    int fd = mkstemp(path);
    close(fd);
    assert_int_equal(pf_svm_save_file(m, path), PF_OK);
    size_t len;
    char *text = read_file(path, &len);
    assert_int_equal(len, size);
    assert_memory_equal(text, expect, len);
    free(text);
    struct svm_model *ref = svm_load_model(path); /* and libsvm reads what partfit wrote */
    assert_non_null(ref);
    assert_int_equal(svm_get_nr_sv(ref), 3);
    svm_free_and_destroy_model(&ref);
    remove(path);
    assert_int_equal(pf_svm_save_file(m, "/nonexistent/dir/model"), PF_ERR_IO);
    assert_int_equal(pf_svm_save_file(NULL, path), PF_ERR_NULL);
    assert_int_equal(pf_svm_save_size(m, NULL), PF_ERR_NULL);
    assert_int_equal(pf_svm_save_buffer(m, NULL, 100, &written), PF_ERR_NULL);
    free(buf);
    pf_svm_free(m);
}

/* ---- bad calls ----------------------------------------------------------------------------- */

static void test_bad_calls(void **state)
{
    (void)state;
    pf_svm_model *m;
    assert_int_equal(pf_svm_load_buffer(good_model, strlen(good_model), &m), PF_OK);
    pf_svm_info info;
    assert_int_equal(pf_svm_get_info(m, &info), PF_OK);
    assert_int_equal(info.dim, 4);
    assert_int_equal(info.n_decision_values, 1);
    assert_false(info.has_probability);
    assert_int_equal(pf_svm_get_info(NULL, &info), PF_ERR_NULL);
    assert_int_equal(pf_svm_get_info(m, NULL), PF_ERR_NULL);

    pf_svm_node x[] = {{1, 0.5}, {3, 1}}, bad_order[] = {{3, 1}, {1, 0.5}},
                repeated[] = {{2, 1}, {2, 1}}, negative[] = {{-1, 1}};
    double dec = 99, label = 99, prob[2] = {99, 99};
    assert_int_equal(pf_svm_predict_values(NULL, x, 2, &dec, 1, &label), PF_ERR_NULL);
    assert_int_equal(pf_svm_predict_values(m, NULL, 2, &dec, 1, &label), PF_ERR_NULL);
    assert_int_equal(pf_svm_predict_values(m, x, 2, NULL, 1, &label), PF_ERR_NULL);
    assert_int_equal(pf_svm_predict_values(m, x, 2, &dec, 0, &label), PF_ERR_SIZE);
    assert_int_equal(pf_svm_predict_values(m, bad_order, 2, &dec, 1, &label), PF_ERR_ARG);
    assert_int_equal(pf_svm_predict_values(m, repeated, 2, &dec, 1, &label), PF_ERR_ARG);
    assert_int_equal(pf_svm_predict_values(m, negative, 1, &dec, 1, &label), PF_ERR_ARG);
    assert_int_equal(pf_svm_predict(m, x, 2, NULL), PF_ERR_NULL);
    assert_int_equal(pf_svm_predict_probability(m, x, 2, prob, 2, &label), PF_ERR_UNSUPPORTED);
    assert_true(dec == 99 && label == 99 && prob[0] == 99);
    /* an empty input is a valid (all-zero) vector */
    assert_int_equal(pf_svm_predict_values(m, NULL, 0, &dec, 1, &label), PF_OK);
    assert_int_equal(pf_svm_predict_dense(m, NULL, 0, &label), PF_OK);
    assert_int_equal(pf_svm_predict_dense(m, NULL, 3, &label), PF_ERR_NULL);
    double dense[4] = {0.5, 0, 1, INFINITY};
    dec = label = 99;
    assert_int_equal(pf_svm_predict_values_dense(m, dense, 4, &dec, 1, &label), PF_ERR_ARG);
    assert_true(dec == 99 && label == 99);

    double batch[8] = {0.5, 0, 1, 0, 0.5, 0, 1, NAN}, bdec[2] = {99, 99}, blabel[2] = {99, 99};
    assert_int_equal(pf_svm_predict_values_dense_batch(NULL, batch, 2, 4, bdec, 2, blabel),
                     PF_ERR_NULL);
    assert_int_equal(pf_svm_predict_values_dense_batch(m, NULL, 2, 4, bdec, 2, blabel), PF_ERR_NULL);
    assert_int_equal(pf_svm_predict_values_dense_batch(m, batch, 2, 4, NULL, 2, blabel), PF_ERR_NULL);
    assert_int_equal(pf_svm_predict_values_dense_batch(m, batch, 2, 4, bdec, 1, blabel), PF_ERR_SIZE);
    assert_int_equal(pf_svm_predict_values_dense_batch(m, batch, SIZE_MAX / 2, 4, bdec, 2, blabel),
                     PF_ERR_SIZE);
    assert_int_equal(pf_svm_predict_values_dense_batch(m, batch, 2, 4, bdec, 2, blabel), PF_ERR_ARG);
    assert_true(bdec[0] == 99 && bdec[1] == 99 && blabel[0] == 99 && blabel[1] == 99);
    assert_int_equal(pf_svm_predict_values_dense_batch(m, batch, 1, 4, bdec, 1, blabel), PF_OK);
    assert_int_equal(pf_svm_predict_values_dense_batch(m, NULL, 0, 4, NULL, 0, NULL), PF_OK);

    float xf[8] = {0.5f, 0, 1, 0, 0.5f, 0, 1, NAN}, out[2] = {99, 99};
    assert_int_equal(pf_svm_fast_decision(NULL, xf, 2, 4, out, 2), PF_ERR_NULL);
    assert_int_equal(pf_svm_fast_decision(m, NULL, 2, 4, out, 2), PF_ERR_NULL);
    assert_int_equal(pf_svm_fast_decision(m, xf, 2, 4, NULL, 2), PF_ERR_NULL);
    assert_int_equal(pf_svm_fast_decision(m, xf, 2, 4, out, 1), PF_ERR_SIZE);
    assert_int_equal(pf_svm_fast_decision(m, xf, 2, 0, out, 2), PF_ERR_SIZE);
    assert_int_equal(pf_svm_fast_decision(m, xf, SIZE_MAX / 2, 4, out, 2), PF_ERR_SIZE);
    assert_int_equal(pf_svm_fast_decision(m, xf, 2, 4, out, 2), PF_ERR_ARG); /* the NaN */
    assert_true(out[0] == 99 && out[1] == 99);
    assert_int_equal(pf_svm_fast_decision_partial(m, 4, xf, 1, 4, out, 2), PF_ERR_ARG);
    assert_int_equal(pf_svm_fast_decision(m, xf, 0, 4, out, 0), PF_OK); /* nothing to do */
    assert_int_equal(pf_svm_fast_decision(m, xf, 1, 4, out, 2), PF_OK);
    double flabel;
    assert_int_equal(pf_svm_fast_labels(m, out, 1, &flabel), PF_OK);
    assert_int_equal(pf_svm_fast_labels(m, NULL, 1, &flabel), PF_ERR_NULL);
    double bound;
    assert_int_equal(pf_svm_fast_bound(m, 4, &bound), PF_ERR_ARG);
    assert_int_equal(pf_svm_fast_bound(m, 0, NULL), PF_ERR_NULL);
    assert_int_equal(pf_svm_fast_bound(m, 0, &bound), PF_OK);
    assert_true(bound == 3.0); /* |1| + |0.5| + |-1.5| */
    pf_svm_free(m);
    pf_svm_free(NULL);

    /* fast mode needs a kernel bound for the cascade, and float-range values */
    static const char huge[] = "svm_type c_svc\nkernel_type linear\nnr_class 2\ntotal_sv 1\n"
                               "rho 0\nlabel 1 2\nnr_sv 1 0\nSV\n1 1:1e300\n";
    assert_int_equal(pf_svm_load_buffer(huge, strlen(huge), &m), PF_OK);
    pf_svm_get_info(m, &info);
    assert_false(info.fast_available);
    assert_int_equal(pf_svm_fast_decision(m, xf, 1, 4, out, 2), PF_ERR_UNSUPPORTED);
    assert_int_equal(pf_svm_fast_bound(m, 0, &bound), PF_ERR_UNSUPPORTED);
    pf_svm_free(m);
}

int main(void)
{
    svm_set_print_string_function(quiet_print);
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_exact_two_class),
        cmocka_unit_test(test_exact_multi_class),
        cmocka_unit_test(test_exact_one_class_and_regression),
        cmocka_unit_test(test_exact_sparse_model),
        cmocka_unit_test(test_exact_non_finite_input),
        cmocka_unit_test(test_fast_matches_exact),
        cmocka_unit_test(test_fast_heatmap_case),
        cmocka_unit_test(test_fast_variants),
        cmocka_unit_test(test_fast_q16_bound),
        cmocka_unit_test(test_format_337_one_class),
        cmocka_unit_test(test_format_hostile),
        cmocka_unit_test(test_format_truncated),
        cmocka_unit_test(test_format_mutations),
        cmocka_unit_test(test_format_fuzz_regressions),
        cmocka_unit_test(test_save),
        cmocka_unit_test(test_bad_calls),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
