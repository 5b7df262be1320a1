/*
 * Fast-mode SVM inference: float32, dense batches.
 *
 * The SVs are kept as a float matrix in blocks of 16, feature-major within a block, with
 * their squared norms, so that for the RBF kernel |x - s|^2 = |x|^2 + |s|^2 - 2 x.s and the
 * whole cost is dot products: 4 inputs x 16 SVs of them at a time in 8 vector registers,
 * each step one broadcast input feature times two loads of 16 SV features. The SVs are
 * ordered by decreasing |coefficient| so that a prefix of them is the cascade's cheap first
 * stage. The exp() is a float polynomial, a few ulp from the true value.
 */
/* Fast mode may fuse multiply-adds (exact mode, in svm.c, must not): on x86-64 with GCC the
 * hot loop is also built for x86-64-v3 (AVX2 + FMA) and chosen at load time. */
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC optimize("fp-contract=fast")
#endif
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__) && defined(__linux__) && \
    __GNUC__ >= 12
#define FAST_CLONES __attribute__((target_clones("arch=x86-64-v3", "default")))
#else
#define FAST_CLONES PF__CLONES /* older GCC: AVX2 without FMA */
#endif

#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "svm.h"

#ifndef TILE
#define TILE 4 /* inputs a tile: 4 x 2 accumulators fit any target's registers */
#endif

struct pf__svm_fast {
    size_t l, n_blocks, dim;  /* dim: features 1..dim are the matrix columns */
    size_t n_dec, rows;       /* decision values; coefficients an SV (nr_class - 1) */
    bool multi;               /* several decision values: coefficients go through pair_of */
    enum pf_svm_kernel kernel;
    int degree;
    float gamma, coef0;
    float *sv;                /* [n_blocks][dim][PF__SVM_BLOCK], in sorted order */
    float *norm;              /* [n_blocks * PF__SVM_BLOCK]: |s|^2 */
    float *coef;              /* single: [n_blocks * BLOCK]; multi: [n_blocks * BLOCK][rows] */
    size_t *cls;              /* multi: class of each sorted SV */
    size_t *pair_of;          /* multi: [class * rows + row] -> decision value index */
    size_t *order;            /* sorted position -> the model's SV index */
    float *rho;               /* n_dec */
    void *sv_alloc;
};

void pf__svm_fast_free(struct pf__svm_fast *f)
{
    if (!f)
        return;
    free(f->sv_alloc);
    free(f->norm);
    free(f->coef);
    free(f->cls);
    free(f->pair_of);
    free(f->order);
    free(f->rho);
    free(f);
}

static bool fits_float(double v)
{
    return isfinite(v) && fabs(v) <= FLT_MAX;
}

struct ranked {
    double key;
    size_t index;
};

static int by_decreasing_key(const void *a, const void *b)
{
    const struct ranked *x = a, *y = b;
    if (x->key != y->key)
        return x->key > y->key ? -1 : 1;
    return x->index < y->index ? -1 : x->index > y->index;
}

/* An SV's class (classification) from the model's class offsets. */
static size_t class_of(const pf_svm_model *m, size_t i)
{
    size_t c = 0;
    while (m->class_start[c + 1] <= i)
        c++;
    return c;
}

enum pf_status pf__svm_fast_new(const pf_svm_model *m, struct pf__svm_fast **out)
{
    *out = NULL;
    const bool classifier = m->type == PF_SVM_C_SVC || m->type == PF_SVM_NU_SVC;
    const size_t rows = m->nr_class - 1, l = m->l;
    if (!m->use_dense || !fits_float(m->gamma) || !fits_float(m->coef0))
        return PF_OK;
    for (size_t k = 0; k < m->sv_begin[l]; k++)
        if (!fits_float(m->nodes[k].value))
            return PF_OK;
    for (size_t k = 0; k < rows * l; k++)
        if (!fits_float(m->coef[k]))
            return PF_OK;
    for (size_t p = 0; p < m->n_pairs; p++)
        if (!fits_float(m->rho[p]))
            return PF_OK;
    struct pf__svm_fast *f = calloc(1, sizeof *f);
    if (!f)
        return PF_ERR_NOMEM;
    f->l = l;
    f->n_blocks = m->n_blocks;
    f->dim = (size_t)m->max_index;
    f->n_dec = classifier ? m->n_pairs : 1;
    f->rows = rows;
    f->multi = classifier && m->nr_class > 2;
    f->kernel = m->kernel;
    f->degree = m->degree;
    f->gamma = (float)m->gamma;
    f->coef0 = (float)m->coef0;
    const size_t slots = f->n_blocks * PF__SVM_BLOCK;
    size_t cells, bytes;
    struct ranked *rank = pf__malloc(l ? l : 1, sizeof *rank);
    f->order = pf__malloc(l ? l : 1, sizeof *f->order);
    f->norm = pf__calloc(slots ? slots : 1, sizeof *f->norm);
    f->coef = pf__calloc(slots ? slots * (f->multi ? rows : 1) : 1, sizeof *f->coef);
    f->rho = pf__malloc(f->n_dec ? f->n_dec : 1, sizeof *f->rho);
    if (f->multi) {
        f->cls = pf__malloc(slots ? slots : 1, sizeof *f->cls);
        f->pair_of = pf__malloc(m->nr_class * rows, sizeof *f->pair_of);
    }
    bool ok = rank && f->order && f->norm && f->coef && f->rho &&
              (!f->multi || (f->cls && f->pair_of)) &&
              pf__mul3_size(slots ? slots : 1, f->dim ? f->dim : 1, sizeof(float), &bytes);
    if (ok) {
        f->sv_alloc = pf__aligned_alloc(bytes, (void **)&f->sv);
        ok = f->sv_alloc != NULL;
    }
    if (!ok) {
        free(rank);
        pf__svm_fast_free(f);
        return PF_ERR_NOMEM;
    }
    cells = bytes / sizeof(float);
    memset(f->sv, 0, cells * sizeof(float));

    for (size_t i = 0; i < l; i++) {
        double key = 0;
        for (size_t r = 0; r < rows; r++)
            key = fmax(key, fabs(m->coef[r * l + i]));
        rank[i].key = key;
        rank[i].index = i;
    }
    qsort(rank, l, sizeof *rank, by_decreasing_key);
    for (size_t s = 0; s < l; s++) {
        const size_t i = rank[s].index;
        f->order[s] = i;
        float *column0 = f->sv + (s / PF__SVM_BLOCK) * f->dim * PF__SVM_BLOCK + s % PF__SVM_BLOCK;
        double norm = 0;
        for (size_t k = m->sv_begin[i]; k < m->sv_begin[i + 1]; k++) {
            const float v = (float)m->nodes[k].value;
            norm += (double)v * v;
            if (m->nodes[k].index > 0) /* dense inputs have no feature 0 */
                column0[(size_t)(m->nodes[k].index - 1) * PF__SVM_BLOCK] = v;
        }
        f->norm[s] = norm <= FLT_MAX ? (float)norm : FLT_MAX;
        if (f->multi) {
            f->cls[s] = class_of(m, i);
            for (size_t r = 0; r < rows; r++)
                f->coef[s * rows + r] = (float)m->coef[r * l + i];
        } else if (rows > 0)
            f->coef[s] = (float)m->coef[i];
    }
    free(rank);
    if (f->multi) {
        /* libsvm's pairs: for (i, j), class i's SVs use coefficient row j - 1 and class j's
         * row i; so row r of class c belongs to the pair of c and d = r < c ? r : r + 1. */
        const size_t k = m->nr_class;
        for (size_t c = 0; c < k; c++)
            for (size_t r = 0; r < rows; r++) {
                const size_t d = r < c ? r : r + 1, i = c < d ? c : d, j = c < d ? d : c;
                f->pair_of[c * rows + r] = i * (2 * k - i - 1) / 2 + (j - i - 1);
            }
    }
    for (size_t p = 0; p < f->n_dec; p++)
        f->rho[p] = (float)m->rho[p];
    *out = f;
    return PF_OK;
}

/* ---- the kernels in float vectors --------------------------------------------------------- */

typedef float v8 __attribute__((vector_size(8 * sizeof(float))));
typedef float v8_unaligned __attribute__((vector_size(8 * sizeof(float)), aligned(4), may_alias));
typedef int v8i __attribute__((vector_size(8 * sizeof(int))));
#define LOAD8(p) (*(const v8_unaligned *)(p))
#define ALWAYS_INLINE static inline __attribute__((always_inline))

/* No helper below builds a vector from a scalar: GCC lowers such a constructor before it is
 * inlined into the AVX2 clone and makes a slow insert chain of it, while a scalar operand in
 * vector arithmetic becomes one broadcast. */

/* Helpers pass vectors by pointer, never by value: GCC notes an ABI change for by-value
 * 32-byte vectors on targets without AVX, however inlined. */
#define SELECT8(mask, a, b) ((v8)(((v8i)(a) & (mask)) | ((v8i)(b) & ~(mask))))
#define SUM8(v) ((((v)[0] + (v)[4]) + ((v)[1] + (v)[5])) + (((v)[2] + (v)[6]) + ((v)[3] + (v)[7])))

/* e^t in place: t = n ln2 + f with |f| <= ln2 / 2 (ln2 in two parts so n ln2 is nearly
 * exact), e^f by its Taylor series to degree 7 (truncation below 1e-8), 2^n from the exponent
 * bits. t is clamped to [-87, 88], where 2^n stays a normal float. */
ALWAYS_INLINE void exp8(v8 *value)
{
    const v8 zero = {0};
    v8 t = *value;
    t = SELECT8(t < -87.0f, zero - 87.0f, t);
    t = SELECT8(t > 88.0f, zero + 88.0f, t);
    const float shifter = 12582912.0f; /* 1.5 * 2^23: adding it rounds to an integer */
    const v8 n = (t * 1.44269504f + shifter) - shifter;
    const v8 f = (t - n * 0.693359375f) + n * 2.12194440e-4f;
    v8 p = f * (1.0f / 5040) + 1.0f / 720;
    p = p * f + 1.0f / 120;
    p = p * f + 1.0f / 24;
    p = p * f + 1.0f / 6;
    p = p * f + 0.5f;
    p = p * f + 1.0f;
    p = p * f + 1.0f;
    const v8i bits = (__builtin_convertvector(n, v8i) + 127) << 23;
    *value = p * (v8)bits;
}

/* libsvm's powi, lane by lane, in place. */
ALWAYS_INLINE void powi8(v8 *value, int times)
{
    v8 tmp = *value, ret = tmp * 0.0f + 1.0f;
    for (int t = times; t > 0; t /= 2) {
        if (t % 2 == 1)
            ret *= tmp;
        tmp = tmp * tmp;
    }
    *value = ret;
}

/* Kernel values in place of the dot products (RBF also needs the norms). */
ALWAYS_INLINE void kernel8(const struct pf__svm_fast *f, v8 *value, float x_norm,
                           const float *s_norms)
{
    const v8 dot = *value;
    switch (f->kernel) {
    case PF_SVM_RBF: {
        v8 d2 = (LOAD8(s_norms) + x_norm) - dot * 2.0f;
        d2 = SELECT8(d2 < 0.0f, d2 * 0.0f, d2); /* cancellation can dip below 0 */
        *value = d2 * -f->gamma;
        exp8(value);
        break;
    }
    case PF_SVM_POLY:
        *value = dot * f->gamma + f->coef0;
        powi8(value, f->degree);
        break;
    case PF_SVM_SIGMOID: {
        v8 e = (dot * f->gamma + f->coef0) * 2.0f;
        exp8(&e);
        *value = 1.0f - 2.0f / (e + 1.0f); /* tanh */
        break;
    }
    default:
        break;
    }
}

ALWAYS_INLINE float norm2(const float *x, size_t dim)
{
    v8 a = {0}, b = {0};
    size_t j = 0;
    for (; j + 16 <= dim; j += 16) {
        const v8 u = LOAD8(x + j), v = LOAD8(x + j + 8);
        a += u * u;
        b += v * v;
    }
    const v8 ab = a + b;
    float s = SUM8(ab);
    for (; j < dim; j++)
        s += x[j] * x[j];
    return s;
}

/* Decision values of n inputs from the first n_use sorted SVs, TILE inputs at a time. */
FAST_CLONES static void fast_batch(const struct pf__svm_fast *f, size_t n_use, const float *x,
                                  size_t n, size_t dim, float *dec)
{
    const size_t d = dim < f->dim ? dim : f->dim;
    const size_t n_blocks = (n_use + PF__SVM_BLOCK - 1) / PF__SVM_BLOCK;
    for (size_t i0 = 0; i0 < n; i0 += TILE) {
        const size_t count = n - i0 < TILE ? n - i0 : TILE;
        const float *row[TILE];
        float x_norm[TILE];
        for (size_t r = 0; r < TILE; r++) {
            row[r] = x + (i0 + (r < count ? r : count - 1)) * dim; /* pad with a repeat */
            x_norm[r] = norm2(row[r], dim);
        }
        if (f->multi)
            for (size_t r = 0; r < count; r++)
                for (size_t p = 0; p < f->n_dec; p++)
                    dec[(i0 + r) * f->n_dec + p] = -f->rho[p];
        v8 total[TILE][2];
        for (size_t r = 0; r < TILE; r++)
            total[r][0] = total[r][1] = (v8){0};
        for (size_t b = 0; b < n_blocks; b++) {
            const float *s = f->sv + b * f->dim * PF__SVM_BLOCK;
            v8 acc[TILE][2];
            for (size_t r = 0; r < TILE; r++)
                acc[r][0] = acc[r][1] = (v8){0};
            for (size_t j = 0; j < d; j++, s += PF__SVM_BLOCK) {
                const v8 s0 = LOAD8(s), s1 = LOAD8(s + 8);
                for (size_t r = 0; r < TILE; r++) {
                    acc[r][0] += row[r][j] * s0;
                    acc[r][1] += row[r][j] * s1;
                }
            }
            const size_t lanes = n_use - b * PF__SVM_BLOCK < PF__SVM_BLOCK
                                     ? n_use - b * PF__SVM_BLOCK : PF__SVM_BLOCK;
            const float *norms = f->norm + b * PF__SVM_BLOCK;
            if (!f->multi) {
                float coef[PF__SVM_BLOCK] = {0};
                memcpy(coef, f->coef + b * PF__SVM_BLOCK, lanes * sizeof(float));
                for (size_t r = 0; r < TILE; r++)
                    for (int h = 0; h < 2; h++) {
                        kernel8(f, &acc[r][h], x_norm[r], norms + 8 * h);
                        total[r][h] += LOAD8(coef + 8 * h) * acc[r][h];
                    }
                continue;
            }
            for (size_t r = 0; r < count; r++) {
                float k[PF__SVM_BLOCK];
                for (int h = 0; h < 2; h++) {
                    kernel8(f, &acc[r][h], x_norm[r], norms + 8 * h);
                    memcpy(k + 8 * h, &acc[r][h], sizeof acc[r][h]);
                }
                float *out = dec + (i0 + r) * f->n_dec;
                for (size_t lane = 0; lane < lanes; lane++) {
                    const size_t sv = b * PF__SVM_BLOCK + lane;
                    const size_t *pairs = f->pair_of + f->cls[sv] * f->rows;
                    const float *coef = f->coef + sv * f->rows;
                    for (size_t q = 0; q < f->rows; q++)
                        out[pairs[q]] += coef[q] * k[lane];
                }
            }
        }
        if (!f->multi)
            for (size_t r = 0; r < count; r++) {
                const v8 both = total[r][0] + total[r][1];
                dec[(i0 + r) * f->n_dec] = SUM8(both) - f->rho[0];
            }
    }
}

/* Every value finite? (v - v is +0 for a finite v and NaN otherwise.) */
static bool all_finite(const float *x, size_t count)
{
    v8i bad = {0};
    size_t j = 0;
    for (; j + 8 <= count; j += 8) {
        const v8 v = LOAD8(x + j);
        bad |= (v8i)(v - v);
    }
    int any = 0;
    for (int h = 0; h < 8; h++)
        any |= bad[h];
    for (; j < count; j++)
        any |= !isfinite(x[j]);
    return !any;
}

enum pf_status pf_svm_fast_decision_partial(const pf_svm_model *model, size_t n_sv,
                                            const float *x, size_t n, size_t dim, float *dec,
                                            size_t dec_len)
{
    if (!model || !x || !dec)
        return PF_ERR_NULL;
    const struct pf__svm_fast *f = model->fast;
    if (!f)
        return PF_ERR_UNSUPPORTED;
    if (n_sv > f->l)
        return PF_ERR_ARG;
    size_t cells, outputs;
    if (dim == 0 || !pf__mul_size(n, dim, &cells) || !pf__mul_size(n, f->n_dec, &outputs) ||
        dec_len < outputs)
        return PF_ERR_SIZE;
    if (n == 0 || f->n_dec == 0)
        return PF_OK;
    if (!all_finite(x, cells))
        return PF_ERR_ARG;
    fast_batch(f, n_sv, x, n, dim, dec);
    return PF_OK;
}

enum pf_status pf_svm_fast_decision(const pf_svm_model *model, const float *x, size_t n,
                                    size_t dim, float *dec, size_t dec_len)
{
    if (!model)
        return PF_ERR_NULL;
    return pf_svm_fast_decision_partial(model, model->fast ? model->fast->l : 0, x, n, dim, dec,
                                        dec_len);
}

enum pf_status pf_svm_fast_bound(const pf_svm_model *model, size_t n_sv, double *bound)
{
    if (!model || !bound)
        return PF_ERR_NULL;
    const struct pf__svm_fast *f = model->fast;
    if (!f || f->kernel != PF_SVM_RBF)
        return PF_ERR_UNSUPPORTED;
    if (n_sv > f->l)
        return PF_ERR_ARG;
    double *sum = pf__calloc(f->n_dec ? f->n_dec : 1, sizeof *sum);
    if (!sum)
        return PF_ERR_NOMEM;
    for (size_t s = n_sv; s < f->l; s++) {
        const size_t i = f->order[s];
        for (size_t r = 0; r < f->rows; r++) {
            const size_t p = f->multi ? f->pair_of[f->cls[s] * f->rows + r] : 0;
            sum[p] += fabs(model->coef[r * f->l + i]);
        }
    }
    double worst = 0;
    for (size_t p = 0; p < f->n_dec; p++)
        worst = fmax(worst, sum[p]);
    free(sum);
    *bound = worst;
    return PF_OK;
}

enum pf_status pf_svm_fast_labels(const pf_svm_model *model, const float *dec, size_t n,
                                  double *labels)
{
    if (!model || !dec || !labels)
        return PF_ERR_NULL;
    const bool classifier = model->type == PF_SVM_C_SVC || model->type == PF_SVM_NU_SVC;
    if (!classifier) {
        for (size_t i = 0; i < n; i++)
            labels[i] = model->type == PF_SVM_ONE_CLASS ? (dec[i] > 0 ? 1 : -1) : dec[i];
        return PF_OK;
    }
    const size_t k = model->nr_class, n_dec = model->n_pairs;
    size_t *votes = pf__malloc(k, sizeof *votes);
    if (!votes)
        return PF_ERR_NOMEM;
    for (size_t v = 0; v < n; v++) {
        memset(votes, 0, k * sizeof *votes);
        size_t p = 0;
        for (size_t i = 0; i < k; i++)
            for (size_t j = i + 1; j < k; j++, p++)
                ++votes[dec[v * n_dec + p] > 0 ? i : j];
        size_t best = 0;
        for (size_t i = 1; i < k; i++)
            if (votes[i] > votes[best])
                best = i;
        labels[v] = model->label[best];
    }
    free(votes);
    return PF_OK;
}
