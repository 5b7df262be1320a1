/* SVM inference: libsvm's svm_predict_values() against partfit's exact mode (one call a
 * vector, and one batch call) and fast mode on the
 * same RBF model (277 dimensions, 1200 support vectors, two classes) and the same vectors,
 * one thread. The model is generated directly in libsvm's format (prediction time does not
 * depend on how the coefficients were found) and loaded by both libraries from one file. */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include <libsvm/svm.h>

#include "bench.h"
#include "partfit.h"

#define DIM 277
#define N_SV 1200
#define N_VECTORS 1000
#define FAST_REPEATS 20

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
    fprintf(f, "svm_type c_svc\nkernel_type rbf\ngamma 5\nnr_class 2\ntotal_sv %d\n"
               "rho 0.125\nlabel 1 -1\nnr_sv %d %d\nSV\n", N_SV, N_SV / 2, N_SV / 2);
    for (int i = 0; i < N_SV; i++) {
        descriptor(means[i < N_SV / 2 ? 0 : 1], v);
        fprintf(f, "%.17g ", (i < N_SV / 2 ? 1 : -1) * (0.05 + 2 * urand()));
        for (int j = 0; j < DIM; j++)
            fprintf(f, "%d:%.8g ", j + 1, v[j]);
        fprintf(f, "\n");
    }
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
    return exact_mismatches || sign_mismatches;
}
