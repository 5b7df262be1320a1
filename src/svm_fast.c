/*
 * Fast-mode SVM inference: float32, dense batches.
 *
 * The cost is a matrix product, the inputs X (n x dim) times the SVs S^T (dim x l): for the
 * RBF kernel |x - s|^2 = |x|^2 + |s|^2 - 2 x.s with the squared norms precomputed, and every
 * other kernel is a function of x.s. So it is computed as a GEMM is:
 *
 *   - the SVs are packed at load time in blocks of FAST_BLOCK (32), feature-major within a
 *     block ([block][feature][lane], 64-byte aligned), so that one vector load reads one
 *     feature of many SVs; they are ordered by decreasing |coefficient| so that a prefix of
 *     them is the cascade's cheap first stage;
 *   - the micro-kernel keeps a tile of R inputs x one panel (two vectors of SVs) of dot
 *     products in registers: each step over the features is two panel loads and R broadcast
 *     input features times both, 2 R fused multiply-adds. When all features are summed it
 *     turns the tile into kernel values and adds coefficient x kernel into one vector of
 *     partial sums an input. For RBF that is 16 vector operations a vector of 16 or 8 SVs
 *     (gamma folded into the norms, t = 2 gamma x.s - gamma (|x|^2 + |s|^2) one multiply-add,
 *     then a float exp(), under 1 ulp) against dim multiply-adds for its dot products;
 *   - a panel (32 SVs x dim, 35 kB at dim 277, at most) stays in L1 while every tile of a
 *     chunk of up to FAST_CHUNK inputs (L2) passes by it, so the SV matrix is read from
 *     memory once a chunk, and the next panel is prefetched meanwhile. A model's last few SVs
 *     may take half a panel (one vector).
 *
 * Variants of the kernel body below, one per instruction set, share that layout; each model
 * picks the widest this CPU runs when it is loaded (the tests can choose another):
 *   avx512    x86-64 with AVX-512F: 16 floats a vector, tiles of 8 inputs x 32 SVs (16
 *             accumulators);
 *   avx2      x86-64 with AVX2 + FMA: 8 floats, 6 inputs x 16 SVs (12 of the 16 registers);
 *   portable  any target, 16-byte vectors (SSE2, NEON, WebAssembly SIMD128 under
 *             Emscripten), 4 inputs x 8 SVs (8 accumulators, so that a JIT mapping SIMD128
 *             onto 16 x86 registers does not spill);
 *   q16       WebAssembly SIMD128 and SSE2 (the tests): the portable tiles with the dot
 *             products in 16-bit integers. SIMD128 has no fused multiply-add, so a float step
 *             costs a multiply and an add for 4 products, where i32x4.dot_i16x8_s (pmaddwd)
 *             sums 8 products in one: twice as fast. Each SV and each input is scaled to
 *             integers on its own, its largest entry to at most 32767 and its L2 norm to below
 *             sqrt(2^31), so that no dot product leaves int32 (|xq . sq| <= |xq| |sq|,
 *             Cauchy-Schwarz); the RBF path takes the norms of the rounded vectors, so that a
 *             distance is that of the vectors the integers stand for. Each entry moves by at
 *             most half a unit: the error bound that tests/test_svm.c checks, up to
 *             sqrt(dim) / 46000 of |x| |s| in a dot product (3.6e-4 at dim 277, for flat
 *             vectors; the heatmap's descriptors, measured: margins within 6e-4). Never a
 *             model's first choice; the detector takes it in WebAssembly, where it ranks
 *             and classifies with its SVMs (pf__svm_fast_for_ranking).
 * Within a variant an input's value is the same whatever batch it comes in and wherever in
 * the batch: every input goes through the same operations in the same order.
 *
 * Batches: from about 2 tiles (16 inputs with AVX-512) a call runs near full speed, and a
 * heatmap row (100 - 700 inputs) is as good as larger batches (within a few percent);
 * single inputs are several times slower an input, as the SVs are read for each call.
 */
#ifndef FAST_VARIANT /* ---- the file proper (the variant body is at the end) ---------- */

/* Fast mode may fuse multiply-adds (exact mode, in svm.c, must not). */
#if defined(__clang__)
#pragma clang fp contract(fast)
#elif defined(__GNUC__)
#pragma GCC optimize("fp-contract=fast")
#endif

#include <float.h>
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "svm.h"

/* The x86-64 variants need GCC's or clang's target attributes (any OS: no ifunc). */
#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__)) && !defined(__EMSCRIPTEN__)
#define FAST_X86 1
#include <immintrin.h>
#else
#define FAST_X86 0
#endif
#if defined(__wasm_simd128__)
#include <wasm_simd128.h>
#endif

#define FAST_BLOCK 32  /* SVs a packed block: one AVX-512 panel, two AVX2, four portable */
#define FAST_CHUNK 384 /* inputs sharing a pass over the SVs (a multiple of every tile) */

/* false: out of memory (the q16 variant's scaled inputs) */
typedef bool fast_batch_fn(const struct pf__svm_fast *f, size_t n_use, const float *x,
                           size_t n, size_t dim, float *dec);

/* The q16 variant: on WebAssembly SIMD128, and on x86-64 (SSE2) for the tests. */
#if defined(__wasm_simd128__) || (FAST_X86 && defined(__SSE2__))
#define FAST_HAVE_Q16 1
#else
#define FAST_HAVE_Q16 0
#endif

struct pf__svm_fast {
    size_t l, n_blocks, dim;  /* dim: features 1..dim are the matrix columns */
    size_t n_dec, rows;       /* decision values; coefficients an SV (nr_class - 1) */
    bool multi;               /* several decision values: coefficients go through pair_of */
    enum pf_svm_kernel kernel;
    int degree;
    float gamma, coef0;
    float *sv;                /* [n_blocks][dim][FAST_BLOCK], in sorted order */
    float *norm;              /* [n_blocks * FAST_BLOCK]: |s|^2 */
    float *coef;              /* single: [n_blocks * BLOCK]; multi: [n_blocks * BLOCK][rows] */
    size_t *cls;              /* multi: class of each sorted SV */
    size_t *pair_of;          /* multi: [class * rows + row] -> decision value index */
    size_t *order;            /* sorted position -> the model's SV index */
    float *rho;               /* n_dec */
    void *sv_alloc;
    size_t variant;           /* index into variants[] */
    /* the q16 variant, made when a model first takes it: the SVs as integers,
     * [n_blocks][pairs][FAST_BLOCK][2] (features 2p and 2p + 1 side by side, as
     * i32x4.dot_i16x8_s pairs them), and 1 / each SV's scale */
    size_t pairs;             /* (dim + 1) / 2 */
    int16_t *svq;
    float *svq_inv;           /* [n_blocks * FAST_BLOCK], 0 in padding lanes */
    float *svq_norm;          /* |s|^2 of the SV the integers stand for, likewise */
    void *svq_alloc;
};

void pf__svm_fast_free(struct pf__svm_fast *f)
{
    if (!f)
        return;
    free(f->sv_alloc);
    free(f->svq_alloc);
    free(f->svq_inv);
    free(f->svq_norm);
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

/* The q16 variant's scale of a vector of n entries (stride apart): its largest entry to at
 * most 32767 and its norm to at most Q16_NORM less the rounding of n entries, 0.5 sqrt(n),
 * so that the rounded vector's norm stays below sqrt(2^31) = 46340.95. */
#define Q16_NORM 46340.0
static double q16_scale(const float *v, size_t n, size_t stride)
{
    double top = 0;
    for (size_t j = 0; j < n; j++)
        top = fmax(top, fabs((double)v[j * stride]));
    if (top == 0)
        return 1;
    double sum = 0; /* of (v / top)^2, which cannot overflow */
    for (size_t j = 0; j < n; j++) {
        const double u = v[j * stride] / top;
        sum += u * u;
    }
    const double norm_limit = Q16_NORM - 0.5 * sqrt((double)n) - 1;
    return fmin(32767.0 / top, norm_limit / (top * sqrt(sum)));
}

static int16_t q16_round(float v, double scale)
{
    return (int16_t)lrint((double)v * scale); /* |v scale| <= 32767 by the scale's choice */
}

/* The SVs for the q16 variant, once a model (false: out of memory). */
static bool q16_pack(struct pf__svm_fast *f)
{
    if (f->svq)
        return true;
    const size_t slots = f->n_blocks * FAST_BLOCK, pairs = (f->dim + 1) / 2;
    size_t bytes;
    int16_t *svq;
    if (!pf__mul3_size(slots ? slots : 1, pairs ? 2 * pairs : 1, sizeof(int16_t), &bytes))
        return false;
    void *alloc = pf__aligned_alloc(bytes, (void **)&svq);
    float *inv = pf__calloc(slots ? slots : 1, sizeof *inv);
    float *norm = pf__calloc(slots ? slots : 1, sizeof *norm);
    if (!alloc || !inv || !norm) {
        free(alloc);
        free(inv);
        free(norm);
        return false;
    }
    memset(svq, 0, bytes);
    for (size_t s = 0; s < f->l; s++) {
        const float *column = f->sv + (s / FAST_BLOCK) * f->dim * FAST_BLOCK + s % FAST_BLOCK;
        int16_t *out = svq + (s / FAST_BLOCK) * pairs * FAST_BLOCK * 2 + (s % FAST_BLOCK) * 2;
        const double scale = q16_scale(column, f->dim, FAST_BLOCK);
        double rounded = 0;
        for (size_t j = 0; j < f->dim; j++) {
            const int16_t q = q16_round(column[j * FAST_BLOCK], scale);
            out[(j / 2) * FAST_BLOCK * 2 + j % 2] = q;
            rounded += (double)q * q;
        }
        inv[s] = (float)(1 / scale);
        norm[s] = (float)(rounded / (scale * scale));
    }
    f->pairs = pairs;
    f->svq = svq;
    f->svq_inv = inv;
    f->svq_norm = norm;
    f->svq_alloc = alloc;
    return true;
}

static size_t best_variant(void);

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
    f->n_blocks = (l + FAST_BLOCK - 1) / FAST_BLOCK;
    f->dim = (size_t)m->max_index;
    f->n_dec = classifier ? m->n_pairs : 1;
    f->rows = rows;
    f->multi = classifier && m->nr_class > 2;
    f->kernel = m->kernel;
    f->degree = m->degree;
    f->gamma = (float)m->gamma;
    f->coef0 = (float)m->coef0;
    f->variant = best_variant();
    const size_t slots = f->n_blocks * FAST_BLOCK;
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
        float *column0 = f->sv + (s / FAST_BLOCK) * f->dim * FAST_BLOCK + s % FAST_BLOCK;
        double norm = 0;
        for (size_t k = m->sv_begin[i]; k < m->sv_begin[i + 1]; k++) {
            const float v = (float)m->nodes[k].value;
            norm += (double)v * v;
            if (m->nodes[k].index > 0) /* dense inputs have no feature 0 */
                column0[(size_t)(m->nodes[k].index - 1) * FAST_BLOCK] = v;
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

/* ---- the variants ------------------------------------------------------------------------ */

#define ALWAYS_INLINE static inline __attribute__((always_inline))
#define FAST_CAT2(a, b) a##_##b
#define FAST_CAT(a, b) FAST_CAT2(a, b)

/* The multi-class scatter, shared: kernel values k[0 .. lanes) of the SVs from sorted
 * position first into one input's decision values. */
static void scatter_multi(const struct pf__svm_fast *f, size_t first, size_t lanes,
                          const float *k, float *out)
{
    for (size_t lane = 0; lane < lanes; lane++) {
        const size_t sv = first + lane;
        const size_t *pairs = f->pair_of + f->cls[sv] * f->rows;
        const float *coef = f->coef + sv * f->rows;
        for (size_t q = 0; q < f->rows; q++)
            out[pairs[q]] += coef[q] * k[lane];
    }
}

/* portable: generic 16-byte vectors, min / max by compare and select (SIMD128: pmin / pmax,
 * one instruction each) */
#define FAST_VARIANT portable
#define FAST_TARGET
#define FAST_FLUSH 0x8000u /* MXCSR FTZ (any SSE CPU) */
#define FAST_W 4
#define FAST_R 4
#define FAST_R_SMALL 4
#if defined(__wasm_simd128__)
#define FAST_MAX(a, b) ((vf)wasm_f32x4_pmax((v128_t)(a), (v128_t)(b)))
#define FAST_MIN(a, b) ((vf)wasm_f32x4_pmin((v128_t)(a), (v128_t)(b)))
#endif
#include "svm_fast.c"

#if FAST_HAVE_Q16
#define FAST_VARIANT q16
#define FAST_TARGET
#define FAST_FLUSH 0x8000u
#define FAST_W 4
#define FAST_R 4
#define FAST_R_SMALL 4
#define FAST_Q16 1
#if defined(__wasm_simd128__)
#define FAST_MAX(a, b) ((vf)wasm_f32x4_pmax((v128_t)(a), (v128_t)(b)))
#define FAST_MIN(a, b) ((vf)wasm_f32x4_pmin((v128_t)(a), (v128_t)(b)))
#define FAST_MADD(a, b) ((vi)wasm_i32x4_dot_i16x8((v128_t)(a), (v128_t)(b)))
#else
#define FAST_MADD(a, b) ((vi)_mm_madd_epi16((__m128i)(a), (__m128i)(b)))
#endif
#include "svm_fast.c"
#endif

#if FAST_X86
#define FAST_VARIANT avx2
#define FAST_TARGET __attribute__((target("avx2,fma")))
#define FAST_FLUSH 0x8040u /* MXCSR FTZ and DAZ */
#define FAST_W 8
#define FAST_R 6
#define FAST_R_SMALL 2
#define FAST_MAX(a, b) ((vf)_mm256_max_ps((__m256)(a), (__m256)(b)))
#define FAST_MIN(a, b) ((vf)_mm256_min_ps((__m256)(a), (__m256)(b)))
#include "svm_fast.c"

/* vscalefps: p 2^n in one instruction, and an underflow to 0 rather than a clamp at 2^-126 */
#define FAST_VARIANT avx512
#define FAST_TARGET __attribute__((target("avx512f,avx2,fma")))
#define FAST_FLUSH 0x8040u
#define FAST_W 16
#define FAST_R 8
#define FAST_R_SMALL 4
#define FAST_MAX(a, b) ((vf)_mm512_max_ps((__m512)(a), (__m512)(b)))
#define FAST_MIN(a, b) ((vf)_mm512_min_ps((__m512)(a), (__m512)(b)))
#define FAST_SCALE2(p, n) ((vf)_mm512_scalef_ps((__m512)(p), (__m512)(n)))
#include "svm_fast.c"

static bool has_avx2(void)
{
    __builtin_cpu_init();
    return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
}

static bool has_avx512(void)
{
    __builtin_cpu_init();
    return has_avx2() && __builtin_cpu_supports("avx512f");
}
#endif

static bool always(void)
{
    return true;
}

/* Widest first: a model takes the first one this CPU runs. */
static const struct {
    const char *name;
    fast_batch_fn *batch;
    bool (*all_finite)(const float *x, size_t count);
    bool (*usable)(void);
    bool q16; /* needs the SVs as integers */
} variants[] = {
#if FAST_X86
    {"avx512", fast_batch_avx512, all_finite_avx512, has_avx512, false},
    {"avx2", fast_batch_avx2, all_finite_avx2, has_avx2, false},
#endif
    {"portable", fast_batch_portable, all_finite_portable, always, false},
#if FAST_HAVE_Q16 /* never a model's first choice: less precise (pf__svm_fast_for_ranking) */
    {"q16", fast_batch_q16, all_finite_q16, always, true},
#endif
};
#define N_VARIANTS (sizeof variants / sizeof variants[0])

static size_t best_variant(void)
{
    size_t v = 0;
    while (!variants[v].usable())
        v++;
    return v;
}

size_t pf__svm_fast_variant_count(void)
{
    return N_VARIANTS;
}

const char *pf__svm_fast_variant_name(size_t v)
{
    return v < N_VARIANTS ? variants[v].name : NULL;
}

size_t pf__svm_fast_variant_named(const char *name)
{
    size_t v = 0;
    while (v < N_VARIANTS && strcmp(variants[v].name, name))
        v++;
    return v;
}

bool pf__svm_fast_variant_usable(size_t v)
{
    return v < N_VARIANTS && variants[v].usable();
}

size_t pf__svm_fast_variant(const pf_svm_model *model)
{
    return model && model->fast ? model->fast->variant : N_VARIANTS;
}

bool pf__svm_fast_set_variant(pf_svm_model *model, size_t v)
{
    if (!model || !model->fast || !pf__svm_fast_variant_usable(v) ||
        (variants[v].q16 && !q16_pack(model->fast)))
        return false;
    model->fast->variant = v;
    return true;
}

enum pf_status pf__svm_fast_for_ranking(pf_svm_model *model)
{
#if FAST_HAVE_Q16 && defined(__wasm_simd128__)
    if (!model->fast)
        return PF_OK;
    size_t v = 0;
    while (!variants[v].q16)
        v++;
    return pf__svm_fast_set_variant(model, v) ? PF_OK : PF_ERR_NOMEM; /* q16 is always usable */
#else
    (void)model;
    return PF_OK;
#endif
}

/* ---- the API ------------------------------------------------------------------------------ */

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
    if (!variants[f->variant].all_finite(x, cells))
        return PF_ERR_ARG;
    return variants[f->variant].batch(f, n_sv, x, n, dim, dec) ? PF_OK : PF_ERR_NOMEM;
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

#else /* ---- the kernel body, once per variant --------------------------------------------- */

/*
 * Set before including: FAST_VARIANT (the name suffix), FAST_TARGET (a target attribute or
 * nothing), FAST_W (floats a vector), FAST_R and FAST_R_SMALL (inputs a tile: the main tile
 * and the one for a chunk's last few inputs), optionally FAST_MAX / FAST_MIN (of two vectors,
 * lane by lane) and FAST_SCALE2 (p 2^n, n a vector of integral floats). A panel is two
 * vectors, 2 FAST_W SVs; FAST_BLOCK is whole panels.
 *
 * Every helper carries the variant's target attribute, so that nothing is lowered for a
 * narrower target before it is inlined (a vector built from a scalar, say, or a 64-byte
 * vector split in two); vectors go to helpers by pointer (GCC's ABI notes otherwise).
 */
#define N(name) FAST_CAT(name, FAST_VARIANT)
#define vf N(vf)
#define vu N(vu)
#define vi N(vi)
#define INLINE FAST_TARGET ALWAYS_INLINE
#define PANEL (2 * FAST_W)
/* Loops over a tile's rows are unrolled, so that the accumulators stay in registers (clang
 * otherwise keeps an array indexed by a loop variable in memory). */
#if defined(__clang__)
#define FAST_UNROLL _Pragma("clang loop unroll(full)")
#else
#define FAST_UNROLL _Pragma("GCC unroll 16")
#endif
#define LINE_FLOATS 16 /* a 64-byte cache line */
#define LINES ((PANEL + LINE_FLOATS - 1) / LINE_FLOATS) /* lines a panel's feature row */

typedef float vf __attribute__((vector_size(FAST_W * sizeof(float))));
typedef unsigned vu __attribute__((vector_size(FAST_W * sizeof(unsigned))));
typedef int vi __attribute__((vector_size(FAST_W * sizeof(int))));
typedef float N(vf_unaligned) __attribute__((vector_size(FAST_W * sizeof(float)), aligned(4),
                                             may_alias));

#ifndef FAST_MAX
#define FAST_SELECT(mask, a, b) ((vf)(((vi)(a) & (mask)) | ((vi)(b) & ~(mask))))
#define FAST_MAX(a, b) FAST_SELECT((a) < (b), (b), (a))
#define FAST_MIN(a, b) FAST_SELECT((a) < (b), (a), (b))
#endif
/* The smallest exponent e^t is taken at: where 2^n is still a normal float, or with
 * FAST_SCALE2 far enough below that the result underflows to 0. */
#ifdef FAST_SCALE2
#define EXP_LO (-104.0f)
#else
#define EXP_LO (-87.33f)
#endif
#define EXP_HI 88.0f

INLINE float N(sum)(const vf *v)
{
    float s[FAST_W];
    memcpy(s, v, sizeof s);
    for (int w = FAST_W / 2; w > 0; w /= 2)
        for (int h = 0; h < w; h++)
            s[h] += s[h + w];
    return s[0];
}

/* e^t in place for t in [EXP_LO, EXP_HI]: t = n ln2 + r with |r| <= ln2 / 2 (ln2 in two
 * parts, so n ln2 is nearly exact), e^r by a degree-6 polynomial fitted for the least
 * largest relative error on that interval (2e-8; with float rounding under 1 ulp over the
 * whole range), 2^n from the exponent bits. Adding 1.5 * 2^23 rounds t / ln2 to an integer n,
 * which then sits in the low bits of the sum's representation: shifted into the exponent
 * field they give 2^n directly. */
INLINE void N(exp_in_range)(vf *value)
{
    const float shifter = 12582912.0f;
    const vf t = *value;
    const vf shifted = t * 1.44269504f + shifter;
    const vf n = shifted - shifter;
    const vf r = (t - n * 0.693359375f) + n * 2.12194440e-4f;
    vf p = r * 1.383674215e-3f + 8.374898694e-3f;
    p = p * r + 4.166823253e-2f;
    p = p * r + 1.666641980e-1f;
    p = p * r + 4.999999106e-1f;
    p = p * r + 1.0f;
    p = p * r + 1.0f;
#ifdef FAST_SCALE2
    (void)shifted;
    *value = FAST_SCALE2(p, n);
#else
    const vu bits = ((vu)shifted << 23) + 0x3f800000u;
    *value = p * (vf)bits;
#endif
}

/* e^t in place, t clamped to [EXP_LO, EXP_HI]. */
INLINE void N(exp)(vf *value)
{
    const vf zero = {0};
    const vf t = FAST_MAX(*value, zero + EXP_LO);
    *value = FAST_MIN(t, zero + EXP_HI);
    N(exp_in_range)(value);
}

/* libsvm's powi, lane by lane, in place. */
INLINE void N(powi)(vf *value, int times)
{
    vf tmp = *value, ret = tmp * 0.0f + 1.0f;
    for (int t = times; t > 0; t /= 2) {
        if (t % 2 == 1)
            ret *= tmp;
        tmp = tmp * tmp;
    }
    *value = ret;
}

/* Kernel values in place of the dot products (RBF also needs the norms), any kernel. */
INLINE void N(kernel)(const struct pf__svm_fast *f, vf *value, float x_norm, const vf *s_norm)
{
    const vf dot = *value, zero = {0};
    switch (f->kernel) {
    case PF_SVM_RBF: {
        vf d2 = (*s_norm + x_norm) - dot * 2.0f;
        d2 = FAST_MAX(d2, zero); /* cancellation can dip below 0 */
        *value = d2 * -f->gamma;
        N(exp)(value);
        break;
    }
    case PF_SVM_POLY:
        *value = dot * f->gamma + f->coef0;
        N(powi)(value, f->degree);
        break;
    case PF_SVM_SIGMOID: {
        vf e = (dot * f->gamma + f->coef0) * 2.0f;
        N(exp)(&e);
        *value = 1.0f - 2.0f / (e + 1.0f); /* tanh */
        break;
    }
    default:
        break;
    }
}

INLINE float N(norm2)(const float *x, size_t dim)
{
    vf a = {0}, b = {0};
    size_t j = 0;
    for (; j + PANEL <= dim; j += PANEL) {
        const vf u = *(const N(vf_unaligned) *)(x + j);
        const vf v = *(const N(vf_unaligned) *)(x + j + FAST_W);
        a += u * u;
        b += v * v;
    }
    if (j + FAST_W <= dim) {
        const vf u = *(const N(vf_unaligned) *)(x + j);
        a += u * u;
        j += FAST_W;
    }
    const vf ab = a + b;
    float s = N(sum)(&ab);
    for (; j < dim; j++)
        s += x[j] * x[j];
    return s;
}

/* Every value finite? (v - v is +0 for a finite v and NaN otherwise.) */
FAST_TARGET static bool N(all_finite)(const float *x, size_t count)
{
    vi bad = {0};
    size_t j = 0;
    for (; j + FAST_W <= count; j += FAST_W) {
        const vf v = *(const N(vf_unaligned) *)(x + j);
        bad |= (vi)(v - v);
    }
    int any = 0;
    for (int h = 0; h < FAST_W; h++)
        any |= bad[h];
    for (; j < count; j++)
        any |= !isfinite(x[j]);
    return !any;
}

#ifdef FAST_Q16
/* An input as the q16 tiles' integers (features 0 .. d), with q16_scale's scale computed in
 * floats, vector by vector (as costly as a few SVs otherwise) unless the input's size is far
 * from 1. Returns 1 / the scale, and in *norm2 the squared norm of the input the integers
 * stand for (features 0 .. d; those beyond, up to dim, as they are), the RBF path's |x|^2. */
INLINE float N(q16_input)(const float *in, size_t d, size_t dim, int16_t *out, float *norm2)
{
    typedef short vs __attribute__((vector_size(FAST_W * sizeof(short))));
    const vf zero = {0};
    vf top = zero, squares = zero;
    size_t j = 0;
    for (; j + FAST_W <= d; j += FAST_W) {
        const vf v = *(const N(vf_unaligned) *)(in + j);
        top = FAST_MAX(top, (vf)((vi)v & 0x7fffffff));
        squares += v * v;
    }
    float t = 0, sum = N(sum)(&squares), beyond = 0;
    for (int h = 0; h < FAST_W; h++)
        t = top[h] > t ? top[h] : t;
    for (size_t k = j; k < d; k++) {
        t = fabsf(in[k]) > t ? fabsf(in[k]) : t;
        sum += in[k] * in[k];
    }
    for (size_t k = d; k < dim; k++)
        beyond += in[k] * in[k];
    if (!(t > 1e-15f && t < 1e15f)) { /* the sum of squares could leave float range */
        const double scale = q16_scale(in, d, 1);
        double rounded = 0;
        for (size_t k = 0; k < d; k++) {
            out[k] = q16_round(in[k], scale);
            rounded += (double)out[k] * out[k];
        }
        *norm2 = (float)(rounded / (scale * scale) + beyond);
        return (float)(1 / scale);
    }
    const float by_top = 32767.0f / t;
    const float by_norm = (float)(Q16_NORM - 0.5 * sqrt((double)d) - 1) / sqrtf(sum);
    const float scale = by_top < by_norm ? by_top : by_norm;
    const float shifter = 12582912.0f; /* 1.5 * 2^23: adding it rounds |v| < 2^22 to integers */
    squares = zero;
    for (j = 0; j + FAST_W <= d; j += FAST_W) {
        const vf v = *(const N(vf_unaligned) *)(in + j) * scale;
        const vf r = (v + shifter) - shifter;
        const vs q = __builtin_convertvector(__builtin_convertvector(r, vi), vs);
        memcpy(out + j, &q, sizeof q);
        squares += r * r;
    }
    float rounded = N(sum)(&squares);
    for (; j < d; j++) {
        out[j] = (int16_t)lrintf(in[j] * scale);
        rounded += (float)out[j] * out[j];
    }
    const float inv = 1 / scale;
    *norm2 = rounded * inv * inv + beyond;
    return inv;
}
#endif

/* A batch's chunk of inputs. The RBF path (two-class or one-value models) folds gamma into
 * the norms, so that t = -gamma |x - s|^2 is one multiply-add from the dot product:
 * t = 2 gamma x.s + (-gamma |s|^2 + -gamma |x|^2), clamped to [lo, hi] (to <= 0 for gamma >= 0,
 * as |x - s|^2 >= 0; cancellation could make it a hair above). */
struct N(chunk) {
    const struct pf__svm_fast *f;
    const float *x;      /* the chunk's first input */
    size_t dim, d;       /* the inputs' length; features used (<= the model's dim) */
    const float *x_norm; /* |x|^2 an input; the RBF path: -gamma |x|^2 */
    vf *tot;             /* single value: partial sums, a vector an input */
    float *dec;          /* the chunk's first decision value */
    float two_gamma, lo, hi;
#ifdef FAST_Q16
    const int16_t *xq;   /* the chunk's inputs as integers, one every 2 pairs entries */
    size_t pairs;        /* feature pairs used: (d + 1) / 2 */
    const float *x_inv;  /* 1 / an input's scale */
#endif
};

/* What a panel pass over a chunk needs. */
struct N(panel) {
    const float *sv;     /* the panel's first feature: [feature * FAST_BLOCK + lane] */
    size_t first;        /* sorted position of its first SV */
    size_t lanes;        /* SVs in use, <= PANEL */
    vf norm[2];          /* |s|^2; the RBF path: -gamma |s|^2 */
    vf coef[2];          /* single value: coefficients, 0 beyond lanes */
    vi live[2];          /* all ones in the lanes in use */
#ifdef FAST_Q16
    const int16_t *svq;  /* the panel's first feature pair: [pair * 2 FAST_BLOCK + 2 lane] */
    vf svq_inv[2];       /* 1 / the SVs' scales */
#endif
};

/* R inputs (first .. first + count of the chunk, the rest repeating the last) against one
 * panel, or with P = 1 its first half (a model's last few SVs): the dot products in P R
 * accumulators, then the kernel values into the partial sums (single value) or the decision
 * values (several). ahead is prefetched a feature row at a time. */
INLINE void N(tile)(const struct N(chunk) *ch, const struct N(panel) *pn, size_t first,
                    size_t count, const int R, const int P, const bool rbf, const float *ahead)
{
    vf acc[FAST_R][2];
#ifdef FAST_Q16
    (void)ahead;
    const int16_t *qrow[FAST_R];
    vi iacc[FAST_R][2];
    FAST_UNROLL
    for (int r = 0; r < R; r++) {
        qrow[r] = ch->xq + (first + ((size_t)r < count ? (size_t)r : count - 1)) * 2 * ch->pairs;
        iacc[r][0] = iacc[r][1] = (vi){0};
    }
    const int16_t *sq = pn->svq;
    for (size_t p = 0; p < ch->pairs; p++, sq += 2 * FAST_BLOCK) {
        vi s0, s1 = {0};
        memcpy(&s0, sq, sizeof s0);
        if (P == 2)
            memcpy(&s1, sq + 2 * FAST_W, sizeof s1);
        FAST_UNROLL
        for (int r = 0; r < R; r++) {
            int32_t pair; /* features 2p and 2p + 1, in every lane */
            memcpy(&pair, qrow[r] + 2 * p, sizeof pair);
            const vi xr = (vi){0} + pair;
            iacc[r][0] += FAST_MADD(xr, s0);
            if (P == 2)
                iacc[r][1] += FAST_MADD(xr, s1);
        }
    }
    FAST_UNROLL
    for (int r = 0; r < R; r++) {
        const float x_inv = ch->x_inv[first + ((size_t)r < count ? (size_t)r : count - 1)];
        acc[r][1] = (vf){0};
        FAST_UNROLL
        for (int h = 0; h < P; h++)
            acc[r][h] = __builtin_convertvector(iacc[r][h], vf) * (pn->svq_inv[h] * x_inv);
    }
#else
    const float *row[FAST_R];
    FAST_UNROLL
    for (int r = 0; r < R; r++) {
        row[r] = ch->x + (first + ((size_t)r < count ? (size_t)r : count - 1)) * ch->dim;
        acc[r][0] = acc[r][1] = (vf){0};
    }
    const float *s = pn->sv;
    for (size_t j = 0; j < ch->d; j++, s += FAST_BLOCK, ahead += FAST_BLOCK) {
        __builtin_prefetch(ahead);
        const vf s0 = *(const vf *)s;
        if (P == 1) {
            FAST_UNROLL
            for (int r = 0; r < R; r++)
                acc[r][0] += row[r][j] * s0;
            continue;
        }
        const vf s1 = *(const vf *)(s + FAST_W);
        FAST_UNROLL
        for (int r = 0; r < R; r++) {
            const float xr = row[r][j];
            acc[r][0] += xr * s0;
            acc[r][1] += xr * s1;
        }
    }
#endif
    if (rbf) {
        /* locals: the stores below could otherwise alias them */
        const vf zero = {0}, lo = zero + ch->lo, hi = zero + ch->hi;
        const vf norm0 = pn->norm[0], norm1 = pn->norm[1];
        const vf coef0 = pn->coef[0], coef1 = pn->coef[1];
        const float two_gamma = ch->two_gamma;
        const float *x_norm = ch->x_norm;
        vf *tot = ch->tot;
        FAST_UNROLL
        for (int r = 0; r < R; r++) {
            if ((size_t)r >= count)
                break;
            const size_t i = first + (size_t)r;
            vf t0 = acc[r][0] * two_gamma + (norm0 + x_norm[i]);
            t0 = FAST_MIN(FAST_MAX(t0, lo), hi);
            N(exp_in_range)(&t0);
            if (P == 1) {
                tot[i] += coef0 * t0;
                continue;
            }
            vf t1 = acc[r][1] * two_gamma + (norm1 + x_norm[i]);
            t1 = FAST_MIN(FAST_MAX(t1, lo), hi);
            N(exp_in_range)(&t1);
            tot[i] += coef0 * t0 + coef1 * t1;
        }
        return;
    }
    const struct pf__svm_fast *f = ch->f;
    FAST_UNROLL
    for (int r = 0; r < R; r++) {
        if ((size_t)r >= count)
            break;
        const size_t i = first + (size_t)r;
        FAST_UNROLL
        for (int h = 0; h < P; h++) {
            N(kernel)(f, &acc[r][h], ch->x_norm[i], &pn->norm[h]);
            if (pn->lanes < PANEL) /* no inf x 0 from a padding lane (polynomial overflow) */
                acc[r][h] = (vf)((vi)acc[r][h] & pn->live[h]);
        }
        if (!f->multi) {
            vf sum = pn->coef[0] * acc[r][0];
            if (P == 2)
                sum += pn->coef[1] * acc[r][1];
            ch->tot[i] += sum;
            continue;
        }
        float k[PANEL];
        memcpy(k, &acc[r][0], sizeof acc[r][0]);
        memcpy(k + FAST_W, &acc[r][1], sizeof acc[r][1]);
        scatter_multi(f, pn->first, pn->lanes, k, ch->dec + i * f->n_dec);
    }
}

/* The tiles as functions of their own, so that nothing from the loops around them competes
 * for registers with the accumulators. */
typedef void N(tile_fn)(const struct N(chunk) *ch, const struct N(panel) *pn, size_t first,
                        size_t count, const float *ahead);
#define FAST_TILE(name, R, COUNT, P, RBF)                                                      \
    FAST_TARGET __attribute__((noinline)) static void N(name)(                                 \
        const struct N(chunk) *ch, const struct N(panel) *pn, size_t first, size_t count,     \
        const float *ahead)                                                                    \
    {                                                                                          \
        (void)count;                                                                           \
        N(tile)(ch, pn, first, COUNT, R, P, RBF, ahead);                                       \
    }
FAST_TILE(tile_any, FAST_R, FAST_R, 2, false)
FAST_TILE(tile_any_few, FAST_R_SMALL, count, 2, false)
FAST_TILE(tile_any_one, 1, 1, 2, false)
FAST_TILE(tile_any_half, FAST_R, FAST_R, 1, false)
FAST_TILE(tile_any_half_few, FAST_R_SMALL, count, 1, false)
FAST_TILE(tile_any_half_one, 1, 1, 1, false)
FAST_TILE(tile_rbf, FAST_R, FAST_R, 2, true)
FAST_TILE(tile_rbf_few, FAST_R_SMALL, count, 2, true)
FAST_TILE(tile_rbf_one, 1, 1, 2, true)
FAST_TILE(tile_rbf_half, FAST_R, FAST_R, 1, true)
FAST_TILE(tile_rbf_half_few, FAST_R_SMALL, count, 1, true)
FAST_TILE(tile_rbf_half_one, 1, 1, 1, true)
#undef FAST_TILE

/* [rbf][half panel][tile: FAST_R inputs, up to FAST_R_SMALL, one] */
static N(tile_fn) *const N(tiles)[2][2][3] = {
    {{N(tile_any), N(tile_any_few), N(tile_any_one)},
     {N(tile_any_half), N(tile_any_half_few), N(tile_any_half_one)}},
    {{N(tile_rbf), N(tile_rbf_few), N(tile_rbf_one)},
     {N(tile_rbf_half), N(tile_rbf_half_few), N(tile_rbf_half_one)}},
};

/* Decision values of n inputs from the first n_use sorted SVs: chunk by chunk, each panel of
 * SVs against every tile of the chunk. */
FAST_TARGET static bool N(fast_batch)(const struct pf__svm_fast *f, size_t n_use,
                                      const float *x, size_t n, size_t dim, float *dec)
{
#ifdef FAST_Q16
    const size_t pairs = ((dim < f->dim ? dim : f->dim) + 1) / 2;
    int16_t *xq = pf__calloc((n < FAST_CHUNK ? n : FAST_CHUNK) * 2 * (pairs ? pairs : 1),
                             sizeof *xq);
    if (!xq)
        return false;
#endif
#if FAST_X86
    /* Results below FLT_MIN (kernel values of far SVs, their products) are flushed to 0 for
     * the call: computed in full they take microcode assists, several times slower. */
    const unsigned int csr = _mm_getcsr();
    _mm_setcsr(csr | FAST_FLUSH);
#endif
    const size_t n_panels = (n_use + PANEL - 1) / PANEL;
    const bool rbf = f->kernel == PF_SVM_RBF && !f->multi && fabsf(f->gamma) <= FLT_MAX / 4;
    const float x_scale = rbf ? -f->gamma : 1.0f;
    float x_norm[FAST_CHUNK];
    vf tot[FAST_CHUNK];
    struct N(chunk) ch = {.f = f, .x = x, .dim = dim, .d = dim < f->dim ? dim : f->dim,
                          .x_norm = x_norm, .tot = tot, .dec = dec, .two_gamma = 2 * f->gamma,
                          .lo = f->gamma >= 0 ? EXP_LO : 0, .hi = f->gamma >= 0 ? 0 : EXP_HI};
#ifdef FAST_Q16
    float x_inv[FAST_CHUNK];
    ch.pairs = pairs; /* as the buffer was sized */
    ch.x_inv = x_inv;
    ch.xq = xq;
#endif
    for (size_t i0 = 0; i0 < n; i0 += FAST_CHUNK) {
        const size_t c = n - i0 < FAST_CHUNK ? n - i0 : FAST_CHUNK;
        ch.x = x + i0 * dim;
        ch.dec = dec + i0 * f->n_dec;
#ifdef FAST_Q16
        for (size_t i = 0; i < c; i++) { /* an odd d's last pair stays (x, 0) */
            x_inv[i] = N(q16_input)(ch.x + i * dim, ch.d, dim, xq + i * 2 * pairs, &x_norm[i]);
            x_norm[i] *= x_scale;
        }
#endif
        for (size_t i = 0; i < c; i++) {
#ifndef FAST_Q16
            x_norm[i] = x_scale * N(norm2)(ch.x + i * dim, dim);
#endif
            tot[i] = (vf){0};
            if (f->multi)
                for (size_t p = 0; p < f->n_dec; p++)
                    ch.dec[i * f->n_dec + p] = -f->rho[p];
        }
        for (size_t q = 0; q < n_panels; q++) {
            struct N(panel) pn;
            pn.first = q * PANEL;
            pn.lanes = n_use - pn.first < PANEL ? n_use - pn.first : PANEL;
            pn.sv = f->sv + pn.first / FAST_BLOCK * f->dim * FAST_BLOCK + pn.first % FAST_BLOCK;
            float coef[PANEL] = {0};
            if (!f->multi)
                memcpy(coef, f->coef + pn.first, pn.lanes * sizeof(float));
#ifdef FAST_Q16
            pn.svq = f->svq + pn.first / FAST_BLOCK * f->pairs * FAST_BLOCK * 2 +
                     pn.first % FAST_BLOCK * 2;
#endif
            for (int h = 0; h < 2; h++) {
#ifdef FAST_Q16
                memcpy(&pn.svq_inv[h], f->svq_inv + pn.first + h * FAST_W,
                       sizeof pn.svq_inv[h]);
#endif
                memcpy(&pn.coef[h], coef + h * FAST_W, sizeof pn.coef[h]);
#ifdef FAST_Q16
                memcpy(&pn.norm[h], f->svq_norm + pn.first + h * FAST_W, sizeof pn.norm[h]);
#else
                memcpy(&pn.norm[h], f->norm + pn.first + h * FAST_W, sizeof pn.norm[h]);
#endif
                pn.norm[h] *= x_scale;
                for (int lane = 0; lane < FAST_W; lane++)
                    pn.live[h][lane] = (size_t)(h * FAST_W + lane) < pn.lanes ? -1 : 0;
            }
            /* The next panel (or the first, for the next chunk) is fetched into cache while
             * this one is in use: a line of each of its feature rows a tile, over its first
             * tiles; later tiles prefetch their own rows, which are in L1 already. */
            const size_t next = q + 1 < n_panels ? (q + 1) * PANEL : 0;
            const float *ahead =
                f->sv + next / FAST_BLOCK * f->dim * FAST_BLOCK + next % FAST_BLOCK;
            N(tile_fn) *const *fn = N(tiles)[rbf][pn.lanes <= FAST_W];
            size_t i = 0, t = 0;
            for (; i + FAST_R <= c; i += FAST_R, t++)
                fn[0](&ch, &pn, i, FAST_R, t < LINES ? ahead + t * LINE_FLOATS : pn.sv);
            for (; i < c; t++) { /* the last few: a single one costs a quarter of four */
                const size_t count = c - i < FAST_R_SMALL ? c - i : FAST_R_SMALL;
                fn[count == 1 ? 2 : 1](&ch, &pn, i, count,
                                       t < LINES ? ahead + t * LINE_FLOATS : pn.sv);
                i += count;
            }
        }
        if (!f->multi)
            for (size_t i = 0; i < c; i++)
                ch.dec[i] = N(sum)(&tot[i]) - f->rho[0];
    }
#if FAST_X86
    _mm_setcsr(csr);
#endif
#ifdef FAST_Q16
    free(xq);
#endif
    return true;
}

#undef N
#undef vf
#undef vu
#undef vi
#undef INLINE
#undef PANEL
#undef FAST_UNROLL
#undef LINE_FLOATS
#undef LINES
#undef EXP_LO
#undef EXP_HI
#undef FAST_SELECT
#undef FAST_MAX
#undef FAST_MIN
#undef FAST_SCALE2
#undef FAST_VARIANT
#undef FAST_TARGET
#undef FAST_FLUSH
#undef FAST_W
#undef FAST_R
#undef FAST_R_SMALL
#undef FAST_Q16
#undef FAST_MADD

#endif
