/* The weighted affine fit: exact recovery, an independent least-squares solve, invariance,
 * degenerate configurations and bad input. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "partfit.h"

#define TEST_RNG_SEED 0x853c49e6748fea9bull
#include "rand.h"

#define M 7

static void random_model(size_t dim, double *x)
{
    for (size_t j = 0; j < M * dim; j++)
        x[j] = 2 * urand() - 1;
}

/* A random map: rotation, anisotropic scale, shear and translation (3D: a random camera). */
static void random_map(size_t dim, double A[2][4])
{
    double t = 2 * M_PI * urand(), s = 20 + 200 * urand();
    memset(A, 0, sizeof(double[2][4]));
    A[0][0] = s * cos(t);
    A[0][1] = -s * sin(t) * (0.5 + urand());
    A[1][0] = s * sin(t);
    A[1][1] = s * cos(t) * (0.5 + urand());
    A[0][1] += 0.3 * s * (urand() - 0.5);
    if (dim == 3) {
        A[0][2] = s * nrand();
        A[1][2] = s * nrand();
    }
    A[0][dim] = 1000 * (urand() - 0.5);
    A[1][dim] = 1000 * (urand() - 0.5);
}

static void apply(size_t dim, const double A[2][4], const double *x, double *z)
{
    for (size_t j = 0; j < M; j++)
        for (size_t r = 0; r < 2; r++) {
            double v = A[r][dim];
            for (size_t c = 0; c < dim; c++)
                v += A[r][c] * x[j * dim + c];
            z[2 * j + r] = v;
        }
}

static double map_scale(size_t dim, const double A[2][4])
{
    double s = 0;
    for (size_t r = 0; r < 2; r++)
        for (size_t c = 0; c <= dim; c++)
            s = fmax(s, fabs(A[r][c]));
    return s;
}

/* A mask with k missing points. */
static void random_mask(unsigned char *obs, int k)
{
    memset(obs, 1, M);
    while (k > 0) {
        int j = (int)(urand() * M);
        if (obs[j]) {
            obs[j] = 0;
            k--;
        }
    }
}

static void test_exact_recovery(void **state)
{
    (void)state;
    for (size_t dim = 2; dim <= 3; dim++)
        for (int trial = 0; trial < 400; trial++) {
            double x[M * 3], z[M * 2], A[2][4];
            unsigned char obs[M];
            random_model(dim, x);
            random_map(dim, A);
            apply(dim, A, x, z);
            random_mask(obs, trial % 4);
            pf_affine_result r;
            assert_int_equal(pf_affine_fit(dim, M, x, z, obs, NULL, &r), PF_OK);
            double s = map_scale(dim, A);
            for (size_t row = 0; row < 2; row++)
                for (size_t c = 0; c <= dim; c++)
                    assert_true(fabs(r.map[row][c] - A[row][c]) <= 1e-9 * s);
            assert_int_equal(r.n_observed, (size_t)(M - trial % 4));
            assert_true(r.residual <= 1e-18 * s * s * M);
            assert_true(r.chi2 <= 1e-16);
        }
}

/* Gaussian elimination with partial pivoting on the homogeneous normal equations: the paper's
 * W = S X^T (X S X^T)^-1, A = Z W, without any of the library's centring or scaling. */
static void independent_fit(size_t dim, const double *x, const double *z, const unsigned char *obs,
                            const double *w, double A[2][4])
{
    size_t d = dim + 1;
    double N[4][4] = {{0}}, R[2][4] = {{0}};
    for (size_t j = 0; j < M; j++) {
        if (!obs[j])
            continue;
        double h[4] = {0, 0, 0, 0};
        for (size_t c = 0; c < dim; c++)
            h[c] = x[j * dim + c];
        h[dim] = 1;
        for (size_t a = 0; a < d; a++) {
            for (size_t b = 0; b < d; b++)
                N[a][b] += w[j] * h[a] * h[b];
            R[0][a] += w[j] * z[2 * j] * h[a];
            R[1][a] += w[j] * z[2 * j + 1] * h[a];
        }
    }
    /* Solve N y = R[row]^T for each row (N symmetric). */
    for (size_t row = 0; row < 2; row++) {
        double a[4][5];
        for (size_t i = 0; i < d; i++) {
            for (size_t k = 0; k < d; k++)
                a[i][k] = N[i][k];
            a[i][d] = R[row][i];
        }
        for (size_t p = 0; p < d; p++) {
            size_t piv = p;
            for (size_t i = p + 1; i < d; i++)
                if (fabs(a[i][p]) > fabs(a[piv][p]))
                    piv = i;
            for (size_t k = 0; k <= d; k++) {
                double t = a[p][k];
                a[p][k] = a[piv][k];
                a[piv][k] = t;
            }
            for (size_t i = p + 1; i < d; i++) {
                double f = a[i][p] / a[p][p];
                for (size_t k = p; k <= d; k++)
                    a[i][k] -= f * a[p][k];
            }
        }
        for (size_t i = d; i-- > 0;) {
            double v = a[i][d];
            for (size_t k = i + 1; k < d; k++)
                v -= a[i][k] * A[row][k];
            A[row][i] = v / a[i][i];
        }
    }
}

static void test_independent_solve(void **state)
{
    (void)state;
    for (size_t dim = 2; dim <= 3; dim++)
        for (int trial = 0; trial < 400; trial++) {
            double x[M * 3], z[M * 2], A[2][4], w[M], B[2][4] = {{0}};
            unsigned char obs[M];
            random_model(dim, x);
            random_map(dim, A);
            apply(dim, A, x, z);
            double s = map_scale(dim, A);
            for (size_t j = 0; j < M; j++) {
                z[2 * j] += 0.05 * s * nrand();
                z[2 * j + 1] += 0.05 * s * nrand();
                w[j] = 0.1 + 10 * urand();
            }
            random_mask(obs, trial % (dim == 2 ? 4 : 3));
            pf_affine_result r;
            assert_int_equal(pf_affine_fit(dim, M, x, z, obs, w, &r), PF_OK);
            independent_fit(dim, x, z, obs, w, B);
            for (size_t row = 0; row < 2; row++)
                for (size_t c = 0; c <= dim; c++)
                    assert_true(fabs(r.map[row][c] - B[row][c]) <= 1e-9 * s);
            /* The residual, log-likelihood and scale from their definitions. */
            double res = 0, ll = 0;
            for (size_t j = 0; j < M; j++) {
                if (!obs[j])
                    continue;
                for (size_t row = 0; row < 2; row++) {
                    double v = B[row][dim];
                    for (size_t c = 0; c < dim; c++)
                        v += B[row][c] * x[j * dim + c];
                    double e = z[2 * j + row] - v;
                    res += w[j] * e * e;
                }
                ll += log(w[j] / (2 * M_PI));
            }
            ll -= res / 2;
            assert_true(fabs(r.residual - res) <= 1e-9 * res + 1e-12);
            assert_true(fabs(r.log_likelihood - ll) <= 1e-9 * fabs(ll) + 1e-9);
            double g00 = 0, g01 = 0, g11 = 0; /* B's linear part times its transpose */
            for (size_t c = 0; c < dim; c++) {
                g00 += B[0][c] * B[0][c];
                g01 += B[0][c] * B[1][c];
                g11 += B[1][c] * B[1][c];
            }
            double area = sqrt(g00 * g11 - g01 * g01);
            assert_true(fabs(r.scale * r.scale - area) <= 1e-9 * area);
            assert_true(fabs(r.chi2 - res / area) <= 1e-9 * r.chi2);
            assert_true(r.singular[0] >= r.singular[1]);
            assert_true(fabs(r.singular[0] * r.singular[1] - area) <= 1e-9 * area);
        }
}

static void test_similarity_invariance(void **state)
{
    (void)state;
    for (size_t dim = 2; dim <= 3; dim++)
        for (int trial = 0; trial < 200; trial++) {
            double x[M * 3], z[M * 2], z2[M * 2], A[2][4], w[M];
            unsigned char obs[M];
            random_model(dim, x);
            random_map(dim, A);
            apply(dim, A, x, z);
            double s = map_scale(dim, A);
            for (size_t j = 0; j < 2 * M; j++)
                z[j] += 0.03 * s * nrand();
            for (size_t j = 0; j < M; j++)
                w[j] = 0.5 + urand();
            random_mask(obs, trial % 3);
            double t = 2 * M_PI * urand(), k = exp(4 * (urand() - 0.5));
            double tx = 1e4 * (urand() - 0.5), ty = 1e4 * (urand() - 0.5);
            for (size_t j = 0; j < M; j++) {
                z2[2 * j] = k * (cos(t) * z[2 * j] - sin(t) * z[2 * j + 1]) + tx;
                z2[2 * j + 1] = k * (sin(t) * z[2 * j] + cos(t) * z[2 * j + 1]) + ty;
            }
            pf_affine_result a, b;
            assert_int_equal(pf_affine_fit(dim, M, x, z, obs, w, &a), PF_OK);
            assert_int_equal(pf_affine_fit(dim, M, x, z2, obs, w, &b), PF_OK);
            assert_true(a.chi2 > 0);
            assert_true(fabs(a.chi2 - b.chi2) <= 1e-8 * a.chi2);
            assert_true(fabs(b.residual - k * k * a.residual) <= 1e-8 * b.residual);
            assert_true(fabs(b.scale - k * a.scale) <= 1e-9 * b.scale);
        }
}

/* Far from the origin, the centred and scaled solve keeps its accuracy. */
static void test_large_coordinates(void **state)
{
    (void)state;
    double x[M * 2], z[M * 2], A[2][4];
    random_model(2, x);
    for (size_t j = 0; j < M * 2; j++)
        x[j] = 1e5 + x[j];
    random_map(2, A);
    A[0][2] = 3e6;
    A[1][2] = -2e6;
    apply(2, A, x, z);
    pf_affine_result r;
    assert_int_equal(pf_affine_fit(2, M, x, z, NULL, NULL, &r), PF_OK);
    for (size_t row = 0; row < 2; row++)
        for (size_t c = 0; c < 2; c++)
            assert_true(fabs(r.map[row][c] - A[row][c]) <= 1e-7 * map_scale(2, A));
    assert_true(r.chi2 < 1e-10);
}

static void test_degenerate(void **state)
{
    (void)state;
    double x2[M * 2], x3[M * 3], z[M * 2], A[2][4];
    unsigned char obs[M];
    pf_affine_result r, sentinel;
    memset(&sentinel, 0x5a, sizeof sentinel);
    random_model(2, x2);
    random_model(3, x3);
    random_map(2, A);
    apply(2, A, x2, z);
    /* Too few points: dim of them. */
    memset(obs, 0, M);
    obs[1] = obs[4] = 1;
    r = sentinel;
    assert_int_equal(pf_affine_fit(2, M, x2, z, obs, NULL, &r), PF_ERR_DEGENERATE);
    assert_memory_equal(&r, &sentinel, sizeof r);
    obs[5] = 1;
    assert_int_equal(pf_affine_fit(3, M, x3, z, obs, NULL, &r), PF_ERR_DEGENERATE);
    /* Collinear model points in 2D. */
    for (size_t j = 0; j < M; j++) {
        double t = urand();
        x2[2 * j] = 1 + 2 * t;
        x2[2 * j + 1] = -3 + 5 * t;
    }
    r = sentinel;
    assert_int_equal(pf_affine_fit(2, M, x2, z, NULL, NULL, &r), PF_ERR_DEGENERATE);
    assert_memory_equal(&r, &sentinel, sizeof r);
    /* Nearly collinear: 1e-13 off the line is still degenerate, 1e-3 is not. */
    x2[3] += 1e-13;
    assert_int_equal(pf_affine_fit(2, M, x2, z, NULL, NULL, &r), PF_ERR_DEGENERATE);
    x2[3] += 1e-3;
    assert_int_equal(pf_affine_fit(2, M, x2, z, NULL, NULL, &r), PF_OK);
    /* Coplanar model points in 3D. */
    random_model(3, x3);
    for (size_t j = 0; j < M; j++)
        x3[3 * j + 2] = 0.5 * x3[3 * j] - x3[3 * j + 1] + 2;
    assert_int_equal(pf_affine_fit(3, M, x3, z, NULL, NULL, &r), PF_ERR_DEGENERATE);
    /* Collinear image points: a rank-deficient map. */
    random_model(2, x2);
    for (size_t j = 0; j < M; j++) {
        z[2 * j] = 5 + 3 * x2[2 * j] + x2[2 * j + 1];
        z[2 * j + 1] = 7 - 6 * x2[2 * j] - 2 * x2[2 * j + 1];
    }
    assert_int_equal(pf_affine_fit(2, M, x2, z, NULL, NULL, &r), PF_ERR_DEGENERATE);
    /* All image points the same. */
    for (size_t j = 0; j < M; j++)
        z[2 * j] = z[2 * j + 1] = 4;
    assert_int_equal(pf_affine_fit(2, M, x2, z, NULL, NULL, &r), PF_ERR_DEGENERATE);
}

static void test_bad_input(void **state)
{
    (void)state;
    double x[M * 3], z[M * 2], w[M], A[2][4];
    random_model(2, x);
    random_map(2, A);
    apply(2, A, x, z);
    for (size_t j = 0; j < M; j++)
        w[j] = 1;
    pf_affine_result r, sentinel;
    memset(&sentinel, 0x5a, sizeof sentinel);
    r = sentinel;
    assert_int_equal(pf_affine_fit(2, M, NULL, z, NULL, NULL, &r), PF_ERR_NULL);
    assert_int_equal(pf_affine_fit(2, M, x, NULL, NULL, NULL, &r), PF_ERR_NULL);
    assert_int_equal(pf_affine_fit(2, M, x, z, NULL, NULL, NULL), PF_ERR_NULL);
    assert_int_equal(pf_affine_fit(1, M, x, z, NULL, NULL, &r), PF_ERR_ARG);
    assert_int_equal(pf_affine_fit(4, M, x, z, NULL, NULL, &r), PF_ERR_ARG);
    assert_int_equal(pf_affine_fit(2, 0, x, z, NULL, NULL, &r), PF_ERR_SIZE);
    assert_int_equal(pf_affine_fit(2, PF_MAX_PARTS + 1, x, z, NULL, NULL, &r), PF_ERR_SIZE);
    assert_int_equal(pf_affine_fit(2, (size_t)-1, x, z, NULL, NULL, &r), PF_ERR_SIZE);
    w[2] = 0;
    assert_int_equal(pf_affine_fit(2, M, x, z, NULL, w, &r), PF_ERR_ARG);
    w[2] = -1;
    assert_int_equal(pf_affine_fit(2, M, x, z, NULL, w, &r), PF_ERR_ARG);
    w[2] = NAN;
    assert_int_equal(pf_affine_fit(2, M, x, z, NULL, w, &r), PF_ERR_ARG);
    w[2] = INFINITY;
    assert_int_equal(pf_affine_fit(2, M, x, z, NULL, w, &r), PF_ERR_ARG);
    w[2] = 1;
    z[3] = NAN;
    assert_int_equal(pf_affine_fit(2, M, x, z, NULL, w, &r), PF_ERR_ARG);
    z[3] = 1;
    x[5] = INFINITY;
    assert_int_equal(pf_affine_fit(2, M, x, z, NULL, w, &r), PF_ERR_ARG);
    assert_memory_equal(&r, &sentinel, sizeof r);
    /* A missing point's values are not read: NaN there is fine. */
    unsigned char obs[M];
    memset(obs, 1, M);
    obs[2] = 0;
    assert_int_equal(pf_affine_fit(2, M, x, z, obs, w, &r), PF_OK);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_exact_recovery),      cmocka_unit_test(test_independent_solve),
        cmocka_unit_test(test_similarity_invariance), cmocka_unit_test(test_large_coordinates),
        cmocka_unit_test(test_degenerate),          cmocka_unit_test(test_bad_input),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
