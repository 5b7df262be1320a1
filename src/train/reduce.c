/*
 * Reduced-set approximations of an RBF SVM (Burges 1996; Schoelkopf et al., "Input space
 * versus feature space in kernel-based methods", 1999): the decision function
 * f(x) = sum_i a_i k(s_i, x) - rho with thousands of support vectors s_i is replaced by
 * g(x) = sum_k b_k k(z_k, x) - rho with a few dozen or hundred vectors z_k, chosen greedily:
 * each new z maximises the projection of what is left, |sum_j c_j k(x_j, z)|, by the
 * Gaussian kernel's fixed-point iteration z <- sum_j c_j k(x_j, z) x_j / sum_j c_j k(x_j, z),
 * and then all b are refitted by least squares in feature space, K_zz b = K_zs a.
 *
 * The result is an ordinary libsvm model (vectors with positive b listed under the first
 * class, negative under the second, as libsvm itself orders them), so every tool that reads
 * libsvm models reads it, and partfit's exact mode still agrees with libsvm on it.
 */
#include <libsvm/svm.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "train.h"

typedef struct {
    size_t n, dim;
    double *x;    /* n * dim */
    double *coef; /* n */
} expansion;

static double kernel(const double *a, const double *b, size_t dim, double gamma)
{
    double d2 = 0;
    for (size_t j = 0; j < dim; j++) {
        double t = a[j] - b[j];
        d2 += t * t;
    }
    return exp(-gamma * d2);
}

/* sum_j c_j k(x_j, z) over an expansion, and the fixed-point numerator into num (dim). */
static double project(const expansion *e, const double *z, double gamma, double *num)
{
    double sum = 0;
    if (num)
        memset(num, 0, e->dim * sizeof(double));
    for (size_t i = 0; i < e->n; i++) {
        double w = e->coef[i] * kernel(e->x + i * e->dim, z, e->dim, gamma);
        sum += w;
        if (num)
            for (size_t j = 0; j < e->dim; j++)
                num[j] += w * e->x[i * e->dim + j];
    }
    return sum;
}

/* Solves the symmetric positive definite system A x = b (n x n, A overwritten) by Cholesky
 * with a small ridge; 0 on success. */
static int solve_spd(double *A, double *b, size_t n)
{
    for (size_t i = 0; i < n; i++)
        A[i * n + i] += 1e-9;
    for (size_t j = 0; j < n; j++) {
        double d = A[j * n + j];
        for (size_t k = 0; k < j; k++)
            d -= A[j * n + k] * A[j * n + k];
        if (!(d > 0))
            return -1;
        d = sqrt(d);
        A[j * n + j] = d;
        for (size_t i = j + 1; i < n; i++) {
            double s = A[i * n + j];
            for (size_t k = 0; k < j; k++)
                s -= A[i * n + k] * A[j * n + k];
            A[i * n + j] = s / d;
        }
    }
    for (size_t i = 0; i < n; i++) { /* L y = b */
        double s = b[i];
        for (size_t k = 0; k < i; k++)
            s -= A[i * n + k] * b[k];
        b[i] = s / A[i * n + i];
    }
    for (size_t i = n; i-- > 0;) { /* L^T x = y */
        double s = b[i];
        for (size_t k = i + 1; k < n; k++)
            s -= A[k * n + i] * b[k];
        b[i] = s / A[i * n + i];
    }
    return 0;
}

static uint64_t next_u64(uint64_t *state)
{
    uint64_t z = (*state += 0x9e3779b97f4a7c15ull);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return z ^ (z >> 31);
}

/* The best new vector for what `residual` leaves: fixed-point iterations from support vectors
 * drawn by the weight of their coefficients, the one with the largest projection kept. */
static void best_vector(const expansion *residual, size_t n_sv, double gamma, uint64_t *rng,
                        double *z, double *work)
{
    const size_t dim = residual->dim;
    double best = -1, total = 0;
    double *cand = work, *num = work + dim;
    for (size_t i = 0; i < n_sv; i++)
        total += fabs(residual->coef[i]);
    for (int start = 0; start < 6; start++) {
        double u = (double)(next_u64(rng) >> 11) / 9007199254740992.0 * total;
        size_t pick = 0;
        while (pick + 1 < n_sv && (u -= fabs(residual->coef[pick])) > 0)
            pick++;
        memcpy(cand, residual->x + pick * dim, dim * sizeof(double));
        for (int it = 0; it < 30; it++) {
            double s = project(residual, cand, gamma, num);
            if (fabs(s) < 1e-12)
                break;
            double change = 0;
            for (size_t j = 0; j < dim; j++) {
                double next = num[j] / s;
                change += (next - cand[j]) * (next - cand[j]);
                cand[j] = next;
            }
            if (change < 1e-10)
                break;
        }
        double value = fabs(project(residual, cand, gamma, NULL));
        if (value > best) {
            best = value;
            memcpy(z, cand, dim * sizeof(double));
        }
    }
}

enum pf_status pf_reduce_rbf(const struct svm_model *model, size_t dim, size_t n_vectors,
                             uint64_t seed, const char *out_path)
{
    if (!model || !out_path)
        return PF_ERR_NULL;
    if (model->param.kernel_type != RBF || model->nr_class != 2 || n_vectors == 0)
        return PF_ERR_UNSUPPORTED;
    const size_t n_sv = (size_t)model->l;
    const double gamma = model->param.gamma;
    if (n_vectors > n_sv)
        n_vectors = n_sv;
    /* The residual expansion: the SVs with their coefficients, then the chosen vectors with
     * minus their current weights. */
    expansion res = {n_sv, dim, NULL, NULL};
    res.x = calloc((n_sv + n_vectors) * dim, sizeof(double));
    res.coef = calloc(n_sv + n_vectors, sizeof(double));
    double *kzs = malloc(n_vectors * sizeof(double)), *kzz = malloc(n_vectors * n_vectors * sizeof(double));
    double *beta = malloc(n_vectors * sizeof(double)), *work = malloc(2 * dim * sizeof(double));
    double *kzs_all = malloc(n_vectors * sizeof(double));
    if (!res.x || !res.coef || !kzs || !kzz || !beta || !work || !kzs_all) {
        free(res.x), free(res.coef), free(kzs), free(kzz), free(beta), free(work), free(kzs_all);
        return PF_ERR_NOMEM;
    }
    for (size_t i = 0; i < n_sv; i++) {
        for (const struct svm_node *p = model->SV[i]; p->index != -1; p++)
            if (p->index >= 1 && (size_t)p->index <= dim)
                res.x[i * dim + (size_t)p->index - 1] = p->value;
        res.coef[i] = model->sv_coef[0][i];
    }
    const double *z = res.x + n_sv * dim;
    expansion original = {n_sv, dim, res.x, NULL};
    double *alpha = malloc(n_sv * sizeof(double));
    if (!alpha) {
        free(res.x), free(res.coef), free(kzs), free(kzz), free(beta), free(work), free(kzs_all);
        return PF_ERR_NOMEM;
    }
    memcpy(alpha, res.coef, n_sv * sizeof(double));
    original.coef = alpha;
    uint64_t rng = seed;
    enum pf_status st = PF_OK;
    for (size_t k = 0; k < n_vectors && st == PF_OK; k++) {
        double *zk = res.x + (n_sv + k) * dim;
        best_vector(&res, n_sv, gamma, &rng, zk, work);
        /* Refit every weight: K_zz b = K_zs a. */
        for (size_t a = 0; a <= k; a++) {
            kzs_all[a] = project(&original, z + a * dim, gamma, NULL);
            for (size_t b = 0; b <= k; b++)
                kzz[a * (k + 1) + b] = kernel(z + a * dim, z + b * dim, dim, gamma);
        }
        memcpy(beta, kzs_all, (k + 1) * sizeof(double));
        if (solve_spd(kzz, beta, k + 1) != 0) {
            /* The new vector repeats an old one: stop with what there is. */
            n_vectors = k;
            memcpy(beta, res.coef + n_sv, k * sizeof(double));
            for (size_t a = 0; a < k; a++)
                beta[a] = -beta[a];
            break;
        }
        for (size_t a = 0; a <= k; a++)
            res.coef[n_sv + a] = -beta[a];
        res.n = n_sv + k + 1;
    }
    /* Write it as a libsvm model: positive weights under the first class. */
    struct svm_model out;
    memset(&out, 0, sizeof out);
    out.param = model->param;
    out.nr_class = 2;
    out.l = (int)n_vectors;
    int label[2] = {model->label[0], model->label[1]}, nsv[2] = {0, 0};
    double rho = model->rho[0];
    out.label = label;
    out.nSV = nsv;
    out.rho = &rho;
    struct svm_node **sv = malloc((n_vectors ? n_vectors : 1) * sizeof *sv);
    struct svm_node *nodes = malloc((n_vectors * (dim + 1) + 1) * sizeof *nodes);
    double *coef = malloc((n_vectors ? n_vectors : 1) * sizeof(double));
    if (!sv || !nodes || !coef)
        st = PF_ERR_NOMEM;
    size_t at = 0;
    for (int pass = 0; pass < 2 && st == PF_OK; pass++)
        for (size_t k = 0; k < n_vectors; k++) {
            double b = beta[k];
            if ((pass == 0) != (b > 0))
                continue;
            sv[at] = nodes + at * (dim + 1);
            size_t q = 0;
            for (size_t j = 0; j < dim; j++)
                if (z[k * dim + j] != 0)
                    sv[at][q++] = (struct svm_node){(int)j + 1, z[k * dim + j]};
            sv[at][q].index = -1;
            coef[at++] = b;
            nsv[pass]++;
        }
    out.SV = sv;
    double *coef_rows[1] = {coef};
    out.sv_coef = coef_rows;
    if (st == PF_OK && svm_save_model(out_path, &out) != 0)
        st = PF_ERR_IO;
    free(sv), free(nodes), free(coef), free(alpha);
    free(res.x), free(res.coef), free(kzs), free(kzz), free(beta), free(work), free(kzs_all);
    return st;
}
