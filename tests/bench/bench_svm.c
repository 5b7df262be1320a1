/* SVM inference: libsvm's svm_predict_values() against partfit's exact mode (one call a
 * vector, and one batch call) and fast mode on the
 * same RBF model (277 dimensions, 1200 support vectors, two classes) and the same vectors,
 * one thread. The model is generated directly in libsvm's format (prediction time does not
 * depend on how the coefficients were found) and loaded by both libraries from one file.
 *
 * Then fast mode alone as the heatmap calls it, a batch of one image row at a time, for
 * models of 300 and 2000 SVs and batches of 100, 300 and 700 vectors: nanoseconds per
 * SV x vector and GFLOP/s, counting the 2 x dim flops of each SV x vector dot product (the
 * kernel function and the sum are not counted). */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include <libsvm/svm.h>

#include "bench.h"
#include "partfit.h"
#include "svm.h" /* fast mode's variants */

#define DIM 277
#define N_SV 1200
#define N_VECTORS 1000
#define FAST_REPEATS 20
#define GRID_VECTORS 2100 /* a multiple of every grid batch size */
#define GRID_RUNS 15

static uint64_t rng_state = 0x853c49e6748fea9bull;
static double urand(void)
{
    uint64_t z = (rng_state += 0x9e3779b97f4a7c15ull);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return (double)((z ^ (z >> 31)) >> 11) / 9007199254740992.0;
}

static double gauss(void)
{
    return sqrt(-2 * log(urand() + 1e-300)) * cos(6.283185307179586 * urand());
}

/* A unit vector near one of two class means, like corner / non-corner descriptors. */
static void descriptor(const double *mean, double *v)
{
    double s = 0;
    for (int j = 0; j < DIM; j++) {
        v[j] = mean[j] + 0.5 * gauss();
        s += v[j] * v[j];
    }
    for (int j = 0; j < DIM; j++)
        v[j] /= sqrt(s);
}

/* An RBF model of n_sv SVs, half near each mean, in libsvm's format. */
static int write_model(FILE *f, double means[2][DIM], int n_sv)
{
    double v[DIM];
    fprintf(f, "svm_type c_svc\nkernel_type rbf\ngamma 5\nnr_class 2\ntotal_sv %d\n"
               "rho 0.125\nlabel 1 -1\nnr_sv %d %d\nSV\n", n_sv, n_sv / 2, n_sv - n_sv / 2);
    for (int i = 0; i < n_sv; i++) {
        descriptor(means[i < n_sv / 2 ? 0 : 1], v);
        fprintf(f, "%.17g ", (i < n_sv / 2 ? 1 : -1) * (0.05 + 2 * urand()));
        for (int j = 0; j < DIM; j++)
            fprintf(f, "%d:%.8g ", j + 1, v[j]);
        fprintf(f, "\n");
    }
    return ferror(f) ? -1 : 0;
}

/* This thread's CPU time in ms: the grid's runs are short, and other work on the machine
 * (the benchmarks run while people build) only takes the CPU away between them. */
static double thread_cpu_ms(void)
{
    struct timespec t;
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
    return t.tv_sec * 1e3 + t.tv_nsec * 1e-6;
}

/* Fast mode on GRID_VECTORS vectors in calls of `batch`, the fastest of GRID_RUNS runs in
 * CPU time: ns per SV x vector. The values must not depend on the batch: each vector's
 * arithmetic is the same wherever it falls in a batch. */
static double fast_grid_ns(const pf_svm_model *model, int n_sv, const float *x, size_t batch,
                           float *dec, const float *dec_ref, int *mismatches)
{
    double best = INFINITY;
    for (int run = 0; run < GRID_RUNS; run++) {
        const double t0 = thread_cpu_ms();
        for (size_t i = 0; i < GRID_VECTORS; i += batch)
            pf_svm_fast_decision(model, x + i * DIM, batch, DIM, dec + i, batch);
        const double ms = thread_cpu_ms() - t0;
        best = ms < best ? ms : best;
    }
    if (dec_ref)
        *mismatches += memcmp(dec, dec_ref, GRID_VECTORS * sizeof *dec) != 0;
    return 1e6 * best / ((double)GRID_VECTORS * n_sv);
}

static int fast_grid(double means[2][DIM])
{
    static const int n_svs[] = {300, 2000};
    static const size_t batches[] = {100, 300, 700};
    float *x = malloc((size_t)GRID_VECTORS * DIM * sizeof *x);
    float *dec = malloc(GRID_VECTORS * sizeof *dec), *ref = malloc(GRID_VECTORS * sizeof *ref);
    if (!x || !dec || !ref)
        return 1;
    double v[DIM];
    for (size_t i = 0; i < GRID_VECTORS; i++) {
        descriptor(means[i % 2], v);
        for (int j = 0; j < DIM; j++)
            x[i * DIM + j] = (float)v[j];
    }
    int mismatches = 0;
    for (size_t m = 0; m < sizeof n_svs / sizeof n_svs[0]; m++) {
        char *text = NULL;
        size_t size = 0;
        FILE *f = open_memstream(&text, &size);
        if (!f || write_model(f, means, n_svs[m]) != 0 || fclose(f) != 0)
            return 1;
        pf_svm_model *model;
        const enum pf_status status = pf_svm_load_buffer(text, size, &model);
        free(text);
        if (status != PF_OK)
            return 1;
        pf_svm_fast_decision(model, x, GRID_VECTORS, DIM, ref, GRID_VECTORS);
        for (size_t b = 0; b < sizeof batches / sizeof batches[0]; b++) {
            const double ns = fast_grid_ns(model, n_svs[m], x, batches[b], dec, ref, &mismatches);
            char name[64];
            snprintf(name, sizeof name, "svm.fast_ns_per_sv_vector.sv%d_batch%zu", n_svs[m],
                     batches[b]);
            bench_print(name, ns);
            snprintf(name, sizeof name, "svm.fast_gflops.sv%d_batch%zu", n_svs[m], batches[b]);
            bench_print(name, 2.0 * DIM / ns);
        }
        /* every variant this CPU runs, at a heatmap row's batch (the one above is the first) */
        const size_t chosen = pf__svm_fast_variant(model);
        for (size_t k = 0; k < pf__svm_fast_variant_count(); k++) {
            if (k == chosen || !pf__svm_fast_set_variant(model, k))
                continue;
            const double ns = fast_grid_ns(model, n_svs[m], x, 300, dec, NULL, NULL);
            char name[64];
            snprintf(name, sizeof name, "svm.fast_gflops.%s.sv%d_batch300",
                     pf__svm_fast_variant_name(k), n_svs[m]);
            bench_print(name, 2.0 * DIM / ns);
        }
        pf_svm_free(model);
    }
    bench_print("svm.fast_batch_dependent_values", mismatches);
    free(x);
    free(dec);
    free(ref);
    return mismatches;
}

int main(void)
{
    double means[2][DIM], v[DIM];
    for (int c = 0; c < 2; c++)
        for (int j = 0; j < DIM; j++)
            means[c][j] = fabs(gauss());

    char path[] = "/tmp/partfit_bench_svm_XXXXXX";
    int fd = mkstemp(path);
    FILE *f = fd >= 0 ? fdopen(fd, "w") : NULL;
    if (!f) {
        fprintf(stderr, "bench_svm: cannot write a temporary model\n");
        return 1;
    }
    write_model(f, means, N_SV);
    fclose(f);
    struct svm_model *ref = svm_load_model(path);
    pf_svm_model *model;
    enum pf_status status = pf_svm_load_file(path, &model);
    remove(path);
    if (!ref || status != PF_OK) {
        fprintf(stderr, "bench_svm: loading the model failed\n");
        return 1;
    }

    /* The vectors: libsvm's nodes, the same as partfit nodes, and as floats for fast mode. */
    struct svm_node *nodes = malloc((size_t)N_VECTORS * (DIM + 1) * sizeof *nodes);
    pf_svm_node *pf_nodes = malloc((size_t)N_VECTORS * DIM * sizeof *pf_nodes);
    float *floats = malloc((size_t)N_VECTORS * DIM * sizeof *floats);
    double *ref_dec = malloc(N_VECTORS * sizeof *ref_dec), *exact_dec = malloc(N_VECTORS * sizeof *exact_dec);
    float *fast_dec = malloc(N_VECTORS * sizeof *fast_dec);
    if (!nodes || !pf_nodes || !floats || !ref_dec || !exact_dec || !fast_dec)
        return 1;
    for (int i = 0; i < N_VECTORS; i++) {
        descriptor(means[i % 2], v);
        for (int j = 0; j < DIM; j++) {
            /* fast mode reads floats; give all three the same values */
            const float x = (float)v[j];
            nodes[i * (DIM + 1) + j] = (struct svm_node){j + 1, x};
            pf_nodes[i * DIM + j] = (pf_svm_node){j + 1, x};
            floats[i * DIM + j] = x;
        }
        nodes[i * (DIM + 1) + DIM].index = -1;
    }

    double t0 = bench_now_ms();
    for (int i = 0; i < N_VECTORS; i++)
        svm_predict_values(ref, nodes + i * (DIM + 1), &ref_dec[i]);
    const double libsvm_ms = bench_now_ms() - t0;

    t0 = bench_now_ms();
    for (int i = 0; i < N_VECTORS; i++)
        pf_svm_predict_values(model, pf_nodes + i * DIM, DIM, &exact_dec[i], 1, NULL);
    const double exact_ms = bench_now_ms() - t0;

    /* exact mode again, as one batch of dense vectors */
    double *dense = malloc((size_t)N_VECTORS * DIM * sizeof *dense);
    double *batch_dec = malloc(N_VECTORS * sizeof *batch_dec);
    if (!dense || !batch_dec)
        return 1;
    for (size_t k = 0; k < (size_t)N_VECTORS * DIM; k++)
        dense[k] = floats[k];
    t0 = bench_now_ms();
    pf_svm_predict_values_dense_batch(model, dense, N_VECTORS, DIM, batch_dec, N_VECTORS, NULL);
    const double batch_ms = bench_now_ms() - t0;

    t0 = bench_now_ms();
    for (int r = 0; r < FAST_REPEATS; r++)
        pf_svm_fast_decision(model, floats, N_VECTORS, DIM, fast_dec, N_VECTORS);
    const double fast_ms = (bench_now_ms() - t0) / FAST_REPEATS;

    /* What was timed must be right: exact mode bit for bit, fast mode on every clear sign. */
    int exact_mismatches = 0, sign_mismatches = 0;
    double worst = 0, coef_sum = 0.125;
    for (int i = 0; i < N_SV; i++)
        coef_sum += fabs(ref->sv_coef[0][i]);
    for (int i = 0; i < N_VECTORS; i++) {
        exact_mismatches += memcmp(&ref_dec[i], &exact_dec[i], sizeof(double)) != 0;
        exact_mismatches += memcmp(&ref_dec[i], &batch_dec[i], sizeof(double)) != 0;
        const double err = fabs(fast_dec[i] - exact_dec[i]) / coef_sum;
        worst = err > worst ? err : worst;
        sign_mismatches += fabs(exact_dec[i]) > 1e-4 * coef_sum && (fast_dec[i] > 0) != (exact_dec[i] > 0);
    }

    bench_print("svm.n_sv", N_SV);
    bench_print("svm.dim", DIM);
    bench_print("svm.libsvm_us_per_vector", 1e3 * libsvm_ms / N_VECTORS);
    /* exact mode's figure is the batch call (throughput); one call a vector is also shown */
    bench_print("svm.exact_us_per_vector", 1e3 * batch_ms / N_VECTORS);
    bench_print("svm.exact_single_call_us_per_vector", 1e3 * exact_ms / N_VECTORS);
    bench_print("svm.fast_us_per_vector", 1e3 * fast_ms / N_VECTORS);
    /* from the same timing: the dot products' 2 x dim flops an SV x vector */
    bench_print("svm.fast_gflops", 2.0 * DIM * N_SV * N_VECTORS / (fast_ms * 1e6));
    bench_print("svm.exact_speedup_vs_libsvm", libsvm_ms / batch_ms);
    bench_print("svm.exact_single_call_speedup_vs_libsvm", libsvm_ms / exact_ms);
    bench_print("svm.fast_speedup_vs_libsvm", libsvm_ms / fast_ms);
    bench_print("svm.exact_mismatches_vs_libsvm", exact_mismatches);
    bench_print("svm.fast_sign_mismatches", sign_mismatches);
    bench_print("svm.fast_max_error_over_coef_sum", worst);

    svm_free_and_destroy_model(&ref);
    pf_svm_free(model);
    free(nodes);
    free(pf_nodes);
    free(floats);
    free(ref_dec);
    free(exact_dec);
    free(fast_dec);
    free(dense);
    free(batch_dec);
    const int grid_failed = fast_grid(means);
    return exact_mismatches || sign_mismatches || grid_failed;
}
