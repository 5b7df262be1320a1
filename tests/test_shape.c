/* Shape models: the object and its score, model files, EM learning (2D and 3D), cube labels. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>
#include <math.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "partfit.h"

#define TEST_RNG_SEED 0x2545f4914f6cdd1dull
#include "rand.h"

/* A random map of a model: a 2D affine map, or an affine camera (a rotation's first two rows,
 * scaled unevenly), with translation. */
static void random_map(size_t dim, double A[2][4])
{
    double s = 30 + 150 * urand();
    memset(A, 0, sizeof(double[2][4]));
    if (dim == 2) {
        double t = 2 * M_PI * urand(), k = 0.6 + 0.8 * urand(), sh = 0.4 * (urand() - 0.5);
        A[0][0] = s * cos(t);
        A[0][1] = s * (-sin(t) * k + sh);
        A[1][0] = s * sin(t);
        A[1][1] = s * cos(t) * k;
    } else {
        /* A random rotation from a random unit quaternion. */
        double q[4], n = 0;
        for (int i = 0; i < 4; i++) {
            q[i] = nrand();
            n += q[i] * q[i];
        }
        n = sqrt(n);
        double w = q[0] / n, x = q[1] / n, y = q[2] / n, z = q[3] / n;
        double R[2][3] = {{1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)},
                          {2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)}};
        double k = 0.7 + 0.6 * urand();
        for (int c = 0; c < 3; c++) {
            A[0][c] = s * R[0][c];
            A[1][c] = s * k * R[1][c];
        }
    }
    A[0][dim] = 500 * urand();
    A[1][dim] = 500 * urand();
}

static double area_scale(size_t dim, const double A[2][4])
{
    double g00 = 0, g01 = 0, g11 = 0;
    for (size_t c = 0; c < dim; c++) {
        g00 += A[0][c] * A[0][c];
        g01 += A[0][c] * A[1][c];
        g11 += A[1][c] * A[1][c];
    }
    return sqrt(sqrt(g00 * g11 - g01 * g01));
}

/* An example of the model's noise model: z_j = A x_j + scale(A) sigma_j e_j. */
static void make_example(const pf_shape_desc *d, const double *sigma, double missing,
                         pf_object_annotation *o)
{
    double A[2][4];
    random_map(d->dim, A);
    double s = area_scale(d->dim, A);
    memset(o, 0, sizeof *o);
    o->n_parts = d->n_points;
    for (size_t j = 0; j < d->n_points; j++) {
        for (size_t r = 0; r < 2; r++) {
            double v = A[r][d->dim];
            for (size_t c = 0; c < d->dim; c++)
                v += A[r][c] * d->points[j][c];
            o->parts[j][r] = v + s * sigma[j] * nrand();
        }
        o->visible[j] = urand() >= missing;
    }
}

static void random_desc(size_t dim, size_t m, pf_shape_desc *d)
{
    memset(d, 0, sizeof *d);
    strcpy(d->name, "test");
    d->dim = dim;
    d->n_points = m;
    for (size_t j = 0; j < m; j++) {
        for (size_t c = 0; c < dim; c++)
            d->points[j][c] = 2 * urand() - 1;
        d->variance[j] = 0.001;
        d->type[j] = -1;
    }
    for (size_t j = m; j < PF_MAX_PARTS; j++)
        d->type[j] = -1;
    d->missing_penalty = 3;
    d->orientation[0] = 0;
    d->orientation[1] = 1;
    d->orientation[2] = 2;
    d->orientation_sign = 0;
    assert_int_equal(pf_shape_desc_gauge(d), PF_OK);
}

/* The best affine map from points a to points b (least squares), and the largest error. */
static double align_error(size_t dim, size_t m, const double (*a)[3], const double (*b)[3],
                          double *det)
{
    /* Normal equations for each output coordinate, (dim + 1) unknowns. */
    size_t n = dim + 1;
    double G[3][4];
    for (size_t out = 0; out < dim; out++) {
        double N[4][5] = {{0}};
        for (size_t j = 0; j < m; j++) {
            double h[4] = {a[j][0], a[j][1], a[j][2], 1};
            h[dim] = 1;
            for (size_t p = 0; p < n; p++) {
                for (size_t q = 0; q < n; q++)
                    N[p][q] += h[p] * h[q];
                N[p][n] += h[p] * b[j][out];
            }
        }
        for (size_t p = 0; p < n; p++)
            for (size_t r = p + 1; r < n; r++) {
                double f = N[r][p] / N[p][p];
                for (size_t q = p; q <= n; q++)
                    N[r][q] -= f * N[p][q];
            }
        for (size_t p = n; p-- > 0;) {
            double v = N[p][n];
            for (size_t q = p + 1; q < n; q++)
                v -= N[p][q] * G[out][q];
            G[out][p] = v / N[p][p];
        }
    }
    *det = dim == 2 ? G[0][0] * G[1][1] - G[0][1] * G[1][0]
                    : G[0][0] * (G[1][1] * G[2][2] - G[1][2] * G[2][1]) -
                          G[0][1] * (G[1][0] * G[2][2] - G[1][2] * G[2][0]) +
                          G[0][2] * (G[1][0] * G[2][1] - G[1][1] * G[2][0]);
    double worst = 0;
    for (size_t j = 0; j < m; j++) {
        double e = 0;
        for (size_t out = 0; out < dim; out++) {
            double v = G[out][dim];
            for (size_t c = 0; c < dim; c++)
                v += G[out][c] * a[j][c];
            e += (v - b[j][out]) * (v - b[j][out]);
        }
        worst = fmax(worst, sqrt(e));
    }
    return worst;
}

/* ---- the object and the score ---------------------------------------------------------- */

static void test_new_and_describe(void **state)
{
    (void)state;
    pf_shape_desc d, back;
    random_desc(2, 7, &d);
    pf_shape *s = (pf_shape *)&d; /* a sentinel that must be overwritten */
    assert_int_equal(pf_shape_new(&d, &s), PF_OK);
    assert_int_equal(pf_shape_describe(s, &back), PF_OK);
    assert_memory_equal(&d, &back, sizeof d);
    pf_shape_free(s);
    pf_shape_free(NULL);

    /* Every check, with *out NULL on failure. */
    pf_shape_desc bad;
#define EXPECT(change, status)                                                                    \
    do {                                                                                          \
        bad = d;                                                                                  \
        change;                                                                                   \
        pf_shape *o = (pf_shape *)&bad;                                                           \
        assert_int_equal(pf_shape_new(&bad, &o), status);                                         \
        assert_null(o);                                                                           \
    } while (0)
    EXPECT(bad.dim = 4, PF_ERR_ARG);
    EXPECT(bad.dim = 1, PF_ERR_ARG);
    EXPECT(bad.n_points = 3, PF_ERR_SIZE);
    EXPECT(bad.n_points = PF_MAX_PARTS + 1, PF_ERR_SIZE);
    EXPECT(bad.name[0] = 0, PF_ERR_ARG);
    EXPECT(strcpy(bad.name, "two words"), PF_ERR_ARG);
    EXPECT(memset(bad.name, 'a', sizeof bad.name), PF_ERR_ARG);
    EXPECT(bad.variance[3] = 0, PF_ERR_ARG);
    EXPECT(bad.variance[3] = NAN, PF_ERR_ARG);
    EXPECT(bad.points[2][1] = INFINITY, PF_ERR_ARG);
    EXPECT(bad.points[2][2] = 1, PF_ERR_ARG); /* a z in 2D */
    EXPECT(bad.type[1] = -2, PF_ERR_ARG);
    EXPECT(bad.missing_penalty = -1, PF_ERR_ARG);
    EXPECT(bad.missing_penalty = NAN, PF_ERR_ARG);
    EXPECT(bad.orientation[2] = 7, PF_ERR_ARG);
    EXPECT(bad.orientation[2] = 0, PF_ERR_ARG);
    EXPECT(bad.orientation_sign = 2, PF_ERR_ARG);
    bad = d;
    for (size_t j = 0; j < 7; j++)
        bad.points[j][1] = 2 * bad.points[j][0] + 1;
    pf_shape *o;
    assert_int_equal(pf_shape_new(&bad, &o), PF_ERR_DEGENERATE);
    assert_null(o);
    assert_int_equal(pf_shape_new(NULL, &o), PF_ERR_NULL);
    assert_int_equal(pf_shape_new(&d, NULL), PF_ERR_NULL);
    assert_int_equal(pf_shape_describe(NULL, &back), PF_ERR_NULL);
}

static void test_gauge(void **state)
{
    (void)state;
    for (size_t dim = 2; dim <= 3; dim++) {
        pf_shape_desc d;
        random_desc(dim, 9, &d);
        double c[3] = {0, 0, 0}, C[3][3] = {{0}};
        for (size_t j = 0; j < 9; j++)
            for (size_t a = 0; a < dim; a++) {
                c[a] += d.points[j][a];
                for (size_t b = 0; b < dim; b++)
                    C[a][b] += d.points[j][a] * d.points[j][b];
            }
        for (size_t a = 0; a < dim; a++) {
            assert_true(fabs(c[a]) < 1e-12);
            for (size_t b = 0; b < dim; b++)
                assert_true(fabs(C[a][b] - (a == b ? 9 : 0)) < 1e-12);
        }
        /* The rotation: a point on +x, the next one off it at y > 0. */
        assert_true(fabs(d.points[0][1]) < 1e-12 || fabs(d.points[0][0]) < 0.5);
        /* Idempotent. */
        pf_shape_desc again = d;
        assert_int_equal(pf_shape_desc_gauge(&again), PF_OK);
        for (size_t j = 0; j < 9; j++)
            for (size_t a = 0; a < 3; a++)
                assert_true(fabs(again.points[j][a] - d.points[j][a]) < 1e-12);
    }
}

static void test_score(void **state)
{
    (void)state;
    for (size_t dim = 2; dim <= 3; dim++) {
        pf_shape *cube;
        assert_int_equal(pf_shape_cube(dim, &cube), PF_OK);
        pf_shape_desc d;
        pf_shape_describe(cube, &d);
        assert_int_equal(d.n_points, 7);
        assert_true(fabs(d.missing_penalty - 8.153) < 1e-3);
        const double sigma[7] = {0.05, 0.05, 0.05, 0.05, 0.05, 0.05, 0.05};
        for (int trial = 0; trial < 100; trial++) {
            pf_object_annotation o;
            make_example(&d, sigma, 0, &o);
            unsigned char obs[7];
            memset(obs, 1, 7);
            for (int k = 0; k < trial % 3; k++)
                obs[(k * 3 + trial) % 7] = 0;
            size_t observed = 0;
            for (int j = 0; j < 7; j++)
                observed += obs[j];
            pf_shape_result r;
            assert_int_equal(pf_shape_fit(cube, &o.parts[0][0], obs, &r), PF_OK);
            /* The formula, with the fit the weighted affine fit. */
            double w[7], model[7 * 3];
            for (int j = 0; j < 7; j++) {
                w[j] = 1 / d.variance[j];
                for (size_t a = 0; a < dim; a++)
                    model[j * dim + a] = d.points[j][a];
            }
            pf_affine_result a;
            assert_int_equal(pf_affine_fit(dim, 7, model, &o.parts[0][0], obs, w, &a), PF_OK);
            assert_true(fabs(r.affine.chi2 - a.chi2) <= 1e-12 * a.chi2);
            assert_int_equal(r.n_missing, 7 - observed);
            if (isfinite(r.score))
                assert_true(fabs(r.score - (d.missing_penalty * ((double)observed - dim - 1) -
                                            a.chi2 / 2)) < 1e-9);
            /* Invariance: a similarity of the image points. */
            double z2[7][2], t = 6 * urand(), k = 0.1 + 5 * urand();
            for (int j = 0; j < 7; j++) {
                z2[j][0] = k * (cos(t) * o.parts[j][0] - sin(t) * o.parts[j][1]) + 77;
                z2[j][1] = k * (sin(t) * o.parts[j][0] + cos(t) * o.parts[j][1]) - 33;
            }
            pf_shape_result r2;
            assert_int_equal(pf_shape_fit(cube, &z2[0][0], obs, &r2), PF_OK);
            if (isfinite(r.score))
                assert_true(fabs(r.score - r2.score) <= 1e-8 * (1 + fabs(r.score)));
            else
                assert_false(isfinite(r2.score));
            /* The noise model's log-likelihood, an image density. */
            double ll = -a.chi2 / 2;
            for (int j = 0; j < 7; j++)
                if (obs[j])
                    ll += log(w[j] / (2 * M_PI * a.scale * a.scale));
            assert_true(fabs(r.log_likelihood - ll) < 1e-9 * (1 + fabs(ll)));
        }
        pf_shape_free(cube);
    }
}

/* The 2D cube model's orientation rule: its own view scores, the mirror image does not. */
static void test_orientation(void **state)
{
    (void)state;
    pf_shape *cube;
    assert_int_equal(pf_shape_cube(2, &cube), PF_OK);
    pf_shape_desc d;
    pf_shape_describe(cube, &d);
    /* The isometric view on screen: front vertex at the centre, outline counter-clockwise
     * (y down), point 1 at the bottom right. */
    double z[7][2] = {{100, 100}}, mirror[7][2];
    for (int k = 0; k < 6; k++) {
        double angle = M_PI / 6 - k * M_PI / 3; /* decreasing atan2: counter-clockwise */
        z[1 + k][0] = 100 + 50 * cos(angle);
        z[1 + k][1] = 100 + 50 * sin(angle);
    }
    for (int j = 0; j < 7; j++) {
        mirror[j][0] = 200 - z[j][0];
        mirror[j][1] = z[j][1];
    }
    pf_shape_result r;
    assert_int_equal(pf_shape_fit(cube, &z[0][0], NULL, &r), PF_OK);
    assert_true(isfinite(r.score));
    assert_int_equal(r.orientation, d.orientation_sign);
    assert_true(r.affine.chi2 < 1e-12);
    assert_int_equal(pf_shape_fit(cube, &mirror[0][0], NULL, &r), PF_OK);
    assert_false(isfinite(r.score));
    assert_true(r.affine.chi2 < 1e-12); /* a perfect fit, but of the mirror image */
    pf_shape_free(cube);

    double nan_z[7][2];
    memcpy(nan_z, z, sizeof z);
    nan_z[3][1] = NAN;
    assert_int_equal(pf_shape_cube(2, &cube), PF_OK);
    assert_int_equal(pf_shape_fit(cube, &nan_z[0][0], NULL, &r), PF_ERR_ARG);
    assert_int_equal(pf_shape_fit(NULL, &z[0][0], NULL, &r), PF_ERR_NULL);
    pf_shape_free(cube);
    assert_int_equal(pf_shape_cube(4, &cube), PF_ERR_ARG);
    assert_null(cube);
}

/* ---- files ----------------------------------------------------------------------------- */

static char *text_of(const pf_shape *s, size_t *len)
{
    size_t size, written;
    assert_int_equal(pf_shape_text_size(s, &size), PF_OK);
    char *buf = malloc(size + 1);
    assert_non_null(buf);
    assert_int_equal(pf_shape_text(s, buf, size + 1, &written), PF_OK);
    assert_int_equal(written, size);
    assert_int_equal(buf[size], '\0');
    char small[8];
    assert_int_equal(pf_shape_text(s, small, sizeof small, &written), PF_ERR_SIZE);
    *len = size;
    return buf;
}

static void test_file_round_trip(void **state)
{
    (void)state;
    for (int k = 0; k < 4; k++) {
        pf_shape *s;
        pf_shape_desc d, back;
        if (k < 2) {
            assert_int_equal(pf_shape_cube(2 + (size_t)k, &s), PF_OK);
        } else {
            random_desc(2 + (size_t)k - 2, 5 + 9 * (size_t)k, &d);
            for (size_t j = 0; j < d.n_points; j++) {
                d.variance[j] = exp(nrand()) * 1e-3; /* numbers that need 17 digits */
                d.type[j] = (int)(urand() * 5) - 1;
            }
            d.missing_penalty = M_PI;
            d.orientation_sign = -1;
            assert_int_equal(pf_shape_new(&d, &s), PF_OK);
        }
        pf_shape_describe(s, &d);
        size_t len;
        char *text = text_of(s, &len);
        pf_shape *t;
        assert_int_equal(pf_shape_load_buffer(text, len, &t), PF_OK);
        pf_shape_describe(t, &back);
        assert_memory_equal(&d, &back, sizeof d);
        /* Through a file. */
        char path[] = "/tmp/partfit-shape-XXXXXX";
        int fd = mkstemp(path);
        assert_true(fd >= 0);
        close(fd);
        assert_int_equal(pf_shape_save_file(s, path), PF_OK);
        pf_shape *u;
        assert_int_equal(pf_shape_load_file(path, &u), PF_OK);
        pf_shape_describe(u, &back);
        assert_memory_equal(&d, &back, sizeof d);
        remove(path);
        pf_shape_free(u);
        pf_shape_free(t);
        pf_shape_free(s);
        free(text);
    }
    pf_shape *s;
    assert_int_equal(pf_shape_load_file("/nonexistent/cube.shape", &s), PF_ERR_IO);
    assert_null(s);
    assert_int_equal(pf_shape_cube(2, &s), PF_OK);
    assert_int_equal(pf_shape_save_file(s, "/nonexistent/dir/cube.shape"), PF_ERR_IO);
    pf_shape_free(s);
    /* A directory is no file; a valid model padded with comments past the 1 MiB the format
     * allows is refused as malformed, whether one byte or much more too large. */
    assert_int_equal(pf_shape_load_file("/tmp", &s), PF_ERR_IO);
    assert_null(s);
    assert_int_equal(pf_shape_cube(3, &s), PF_OK);
    size_t len;
    char *text = text_of(s, &len);
    pf_shape_free(s);
    const size_t limit = (size_t)1 << 20;
    for (size_t total = limit - 1; total <= limit + 1; total++)
        for (size_t big = 0; big < 2; big++) {
            size_t size = big ? 3 * limit : total;
            char path[] = "/tmp/partfit-shape-XXXXXX";
            int fd = mkstemp(path);
            assert_true(fd >= 0);
            FILE *f = fdopen(fd, "wb");
            assert_non_null(f);
            assert_int_equal(fwrite(text, 1, len, f), len);
            for (size_t k = len; k < size; k++)
                fputc(k + 1 == size || (k - len) % 64 == 63 ? '\n' : (k - len) % 64 == 0 ? '#' : 'x',
                      f);
            assert_int_equal(fclose(f), 0);
            enum pf_status want = size <= limit ? PF_OK : PF_ERR_PARSE;
            assert_int_equal(pf_shape_load_file(path, &s), want);
            if (want == PF_OK)
                pf_shape_free(s);
            else
                assert_null(s);
            remove(path);
        }
    free(text);
}

static const char valid[] = "partfit-shape 1\n"
                            "# a comment\n"
                            "name tri\n"
                            "dim 2\n"
                            "missing_penalty 2.5\n"
                            "orientation 0 1 2 1\n"
                            "points 4\n"
                            "point 0 0 0.01 -1\n"
                            "point 1 0 0.01 0\n"
                            "point 0 1 0.02 1\n"
                            "point 1 1 0.03 2\n";

static enum pf_status load(const char *text)
{
    pf_shape *s = (pf_shape *)&s;
    enum pf_status status = pf_shape_load_buffer(text, strlen(text), &s);
    if (status == PF_OK)
        pf_shape_free(s);
    else
        assert_null(s);
    return status;
}

/* The valid text with one line replaced (line k, 0-based), or removed (with == NULL). */
static char *with_line(int k, const char *with)
{
    static char out[4096];
    const char *p = valid;
    out[0] = 0;
    for (int i = 0; *p; i++) {
        const char *e = strchr(p, '\n');
        size_t n = (size_t)(e - p) + 1;
        if (i == k) {
            if (with) {
                strcat(out, with);
                strcat(out, "\n");
            }
        } else {
            strncat(out, p, n);
        }
        p += n;
    }
    return out;
}

static void test_file_hostile(void **state)
{
    (void)state;
    assert_int_equal(load(valid), PF_OK);
    /* Windows line ends, tabs, blank lines, no final newline. */
    assert_int_equal(load("partfit-shape 1\r\nname tri\r\n\r\ndim\t2\r\nmissing_penalty 2.5\r\n"
                          "orientation 0 1 2 1\r\npoints 4\r\npoint 0 0 0.01 -1\r\n"
                          "point 1 0 0.01 0\r\n  point 0 1 0.02 1\r\npoint 1 1 0.03 2"),
                     PF_OK);
    const char *lines[][2] = {
        {"0", "partfit-shape 2"},  {"0", "partfit-shape  1"}, {"0", "# comment first"},
        {"2", "name"},             {"2", "name a b"},         {"2", "name aaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaa"},
        {"3", "dim 4"},            {"3", "dim 2.5"},          {"3", "dim two"},
        {"3", "dims 2"},           {"4", "missing_penalty -1"}, {"4", "missing_penalty nan"},
        {"4", "missing_penalty 1e999"}, {"4", "missing_penalty 0x10"}, {"5", "orientation 0 1 2"},
        {"5", "orientation 0 1 9 1"}, {"5", "orientation 0 1 1 1"}, {"5", "orientation 0 1 2 2"},
        {"6", "points 3"},         {"6", "points 5"},         {"6", "points 33"},
        {"6", "points -1"},        {"7", "point 0 0 0 -1"},   {"7", "point 0 0 0.01"},
        {"7", "point 0 0 0.01 -1 5"}, {"7", "point 0 0 -0.01 -1"}, {"7", "point 0 0 0.01 -2"},
        {"7", "point 0 + 0.01 -1"}, {"7", "point 0 0 .01 -1"}, {"7", "point 0 0 0.01 1.5"},
        {"7", "pointy 0 0 0.01 -1"},      {"7", "point 0 0 0.01 6666666666666666666666666"},
        {"6", "points 1e300"},            {"5", "orientation 0 1 2 -1e30"},
    };
    for (size_t i = 0; i < sizeof lines / sizeof lines[0]; i++)
        assert_int_equal(load(with_line(atoi(lines[i][0]), lines[i][1])), PF_ERR_PARSE);
    for (int k = 0; k < 11; k++)
        if (k != 1) /* the comment may go */
            assert_int_equal(load(with_line(k, NULL)), PF_ERR_PARSE);
    /* Keys out of order, a line too many, a control character, a NUL, bad UTF-8. */
    assert_int_equal(load("partfit-shape 1\ndim 2\nname tri\nmissing_penalty 2.5\n"
                          "orientation 0 1 2 1\npoints 4\npoint 0 0 0.01 -1\npoint 1 0 0.01 0\n"
                          "point 0 1 0.02 1\npoint 1 1 0.03 2\n"),
                     PF_ERR_PARSE);
    char buf[4096];
    snprintf(buf, sizeof buf, "%spoint 2 2 0.01 0\n", valid);
    assert_int_equal(load(buf), PF_ERR_PARSE);
    snprintf(buf, sizeof buf, "%send\n", valid);
    assert_int_equal(load(buf), PF_ERR_PARSE);
    strcpy(buf, valid);
    buf[20] = '\x01';
    assert_int_equal(load(buf), PF_ERR_PARSE);
    strcpy(buf, valid);
    buf[22] = (char)0xff;
    assert_int_equal(load(buf), PF_ERR_PARSE);
    pf_shape *s;
    assert_int_equal(pf_shape_load_buffer(valid, sizeof valid, &s), PF_ERR_PARSE); /* the NUL */
    assert_int_equal(pf_shape_load_buffer(valid, 0, &s), PF_ERR_PARSE);
    assert_int_equal(pf_shape_load_buffer(NULL, 5, &s), PF_ERR_NULL);
    assert_int_equal(pf_shape_load_buffer(valid, 5, NULL), PF_ERR_NULL);
    /* Degenerate points: well formed, but no model. */
    assert_int_equal(load("partfit-shape 1\nname line\ndim 2\nmissing_penalty 1\n"
                          "orientation 0 1 2 0\npoints 4\npoint 0 0 0.01 -1\n"
                          "point 1 1 0.01 -1\npoint 2 2 0.01 -1\npoint 3 3 0.01 -1\n"),
                     PF_ERR_DEGENERATE);
    /* Every prefix: a clear status, never a crash. */
    for (size_t len = 1; len < strlen(valid); len++) {
        enum pf_status st = pf_shape_load_buffer(valid, len, &s);
        assert_true(st == PF_OK || st == PF_ERR_PARSE);
        if (st == PF_OK)
            pf_shape_free(s);
    }
}

/* ---- EM -------------------------------------------------------------------------------- */

/* A cube seen in many views, with noise per its model and missing corners; in 2D the front
 * vertex noisier than the outline (as the paper found), in 3D equal noise (what residuals
 * cannot tell apart there, see shape_learn.c, comes out pooled). */
static void learn_known(size_t dim, size_t n)
{
    pf_shape_desc truth;
    pf_shape *cube;
    assert_int_equal(pf_shape_cube(dim, &cube), PF_OK);
    pf_shape_describe(cube, &truth);
    pf_shape_free(cube);
    double sigma[7];
    for (int j = 0; j < 7; j++) {
        sigma[j] = dim == 2 && j == 0 ? 0.06 : 0.03;
        truth.variance[j] = sigma[j] * sigma[j];
    }
    pf_object_annotation *ex = calloc(n, sizeof *ex);
    assert_non_null(ex);
    for (size_t i = 0; i < n; i++)
        make_example(&truth, sigma, 0.12, &ex[i]);
    pf_shape_learn_params p;
    pf_shape_learn_params_default(&p);
    p.dim = dim;
    double trace[200];
    pf_shape_learn_info info = {0};
    info.trace = trace;
    info.trace_capacity = 200;
    pf_shape *learnt;
    assert_int_equal(pf_shape_learn(ex, n, &p, NULL, &learnt, &info), PF_OK);
    assert_true(info.converged);
    assert_true(info.n_used > n * 8 / 10);
    /* The likelihood never decreases. */
    assert_true(info.trace_len >= 2);
    for (size_t k = 1; k < info.trace_len; k++)
        assert_true(trace[k] >= trace[k - 1] - 1e-9 * fabs(trace[k - 1]));
    assert_true(fabs(trace[info.trace_len - 1] - info.log_likelihood) < 1e-9 * fabs(trace[0]));
    pf_shape_desc d;
    pf_shape_describe(learnt, &d);
    /* The points up to the gauge within 1% of the model's size (its RMS radius). */
    double det, rms = sqrt((double)dim);
    double err = align_error(dim, 7, (const double(*)[3])d.points,
                             (const double(*)[3])truth.points, &det);
    print_message("      dim %zu: %d iterations, point error %.4f%% of the size, det %.5f\n", dim,
                  info.iterations, 100 * err / rms, det);
    assert_true(err < 0.01 * rms);
    /* Both whitened: the alignment is a rotation (or reflection), so variances compare. */
    assert_true(fabs(fabs(det) - 1) < 0.01);
    double worst = 0;
    for (int j = 0; j < 7; j++) {
        worst = fmax(worst, fabs(d.variance[j] / truth.variance[j] - 1));
    }
    print_message("      dim %zu: variances within %.2f%%\n", dim, 100 * worst);
    assert_true(worst < 0.10);
    pf_shape_free(learnt);
    free(ex);
}

static void test_learn_2d(void **state)
{
    (void)state;
    learn_known(2, 3000);
}

static void test_learn_3d(void **state)
{
    (void)state;
    learn_known(3, 3000);
}

/* Weighted S against S = identity on points of very different noise: the weighted model
 * explains new examples better (the paper's finding). */
static void test_weighted_beats_identity(void **state)
{
    (void)state;
    pf_shape_desc truth;
    random_desc(2, 7, &truth);
    const double sigma[7] = {0.12, 0.01, 0.01, 0.02, 0.01, 0.06, 0.01};
    size_t n = 400;
    pf_object_annotation *ex = calloc(2 * n, sizeof *ex);
    assert_non_null(ex);
    for (size_t i = 0; i < 2 * n; i++)
        make_example(&truth, sigma, 0, &ex[i]);
    pf_shape_learn_params p;
    pf_shape_learn_params_default(&p);
    pf_shape *weighted, *plain;
    assert_int_equal(pf_shape_learn(ex, n, &p, NULL, &weighted, NULL), PF_OK);
    p.weighted = 0;
    assert_int_equal(pf_shape_learn(ex, n, &p, NULL, &plain, NULL), PF_OK);
    pf_shape_desc dp;
    pf_shape_describe(plain, &dp);
    for (int j = 1; j < 7; j++)
        assert_true(dp.variance[j] == dp.variance[0]);
    double ll_w = 0, ll_p = 0;
    for (size_t i = n; i < 2 * n; i++) {
        pf_shape_result a, b;
        assert_int_equal(pf_shape_fit(weighted, &ex[i].parts[0][0], NULL, &a), PF_OK);
        assert_int_equal(pf_shape_fit(plain, &ex[i].parts[0][0], NULL, &b), PF_OK);
        ll_w += a.log_likelihood;
        ll_p += b.log_likelihood;
    }
    print_message("      held-out log-likelihood per example: weighted %.2f, identity %.2f\n",
                  ll_w / (double)n, ll_p / (double)n);
    assert_true(ll_w > ll_p + 1.0 * (double)n);
    pf_shape_free(weighted);
    pf_shape_free(plain);
    free(ex);
}

/* A box of random proportions under a random affine camera, its corners in partfit's order. */
static void box_view(double z[7][2], double noise)
{
    pf_shape *cube;
    assert_int_equal(pf_shape_cube(3, &cube), PF_OK);
    pf_shape_desc d;
    pf_shape_describe(cube, &d);
    pf_shape_free(cube);
    /* The cube's own points scaled along random axes stay a box (an affine image). */
    double k[3] = {0.6 + 0.8 * urand(), 0.6 + 0.8 * urand(), 0.6 + 0.8 * urand()};
    for (int tries = 0;; tries++) {
        double A[2][4];
        random_map(3, A);
        for (int j = 0; j < 7; j++)
            for (int r = 0; r < 2; r++) {
                z[j][r] = A[r][3];
                for (int c = 0; c < 3; c++)
                    z[j][r] += A[r][c] * k[c] * d.points[j][c];
            }
        /* Keep views that show the front vertex (the model's orientation) with every face
         * well open: the three edges from it turn the same way, none nearly edge-on. */
        bool open = true;
        for (int e = 0; e < 3; e++) {
            const double *p = z[1 + 2 * e], *q = z[1 + 2 * ((e + 1) % 3)];
            double u0 = p[0] - z[0][0], u1 = p[1] - z[0][1];
            double v0 = q[0] - z[0][0], v1 = q[1] - z[0][1];
            double cross = u0 * v1 - u1 * v0;
            open &= cross * d.orientation_sign >
                    0.25 * sqrt((u0 * u0 + u1 * u1) * (v0 * v0 + v1 * v1));
        }
        if (open)
            break;
    }
    for (int j = 0; j < 7; j++)
        for (int r = 0; r < 2; r++)
            z[j][r] += noise * nrand();
}

static void test_relabelings(void **state)
{
    (void)state;
    const unsigned char *perm = pf_cube_relabelings();
    assert_non_null(perm);
    for (int k = 0; k < PF_CUBE_RELABELINGS; k++) {
        assert_int_equal(perm[k * 7], 0);
        for (int j = 1; j < 7; j++)
            assert_int_equal(perm[k * 7 + j], 1 + (j - 1 + k) % 6);
    }
    /* Views whose outline starts anywhere: EM with the relabelings puts them all in one
     * labelling, and the likelihood still never decreases. */
    size_t n = 300;
    pf_object_annotation *ex = calloc(n, sizeof *ex);
    int *shift = calloc(n, sizeof *shift);
    unsigned char *chosen = calloc(n, 1);
    assert_non_null(ex);
    for (size_t i = 0; i < n; i++) {
        double z[7][2];
        box_view(z, 0.5);
        shift[i] = (int)(urand() * 6);
        ex[i].n_parts = 7;
        for (int j = 0; j < 7; j++) {
            int from = j == 0 ? 0 : 1 + (j - 1 + shift[i]) % 6;
            ex[i].parts[j][0] = z[from][0];
            ex[i].parts[j][1] = z[from][1];
            ex[i].visible[j] = 1;
        }
    }
    pf_shape *init, *learnt;
    assert_int_equal(pf_shape_cube(3, &init), PF_OK);
    pf_shape_learn_params p;
    pf_shape_learn_params_default(&p);
    p.dim = 3;
    p.relabelings = perm;
    p.n_relabelings = PF_CUBE_RELABELINGS;
    double trace[200];
    pf_shape_learn_info info = {0};
    info.trace = trace;
    info.trace_capacity = 200;
    info.chosen = chosen;
    assert_int_equal(pf_shape_learn(ex, n, &p, init, &learnt, &info), PF_OK);
    for (size_t k = 1; k < info.trace_len; k++)
        assert_true(trace[k] >= trace[k - 1] - 1e-9 * fabs(trace[k - 1]));
    /* Every view is of its own box, and any box is an affine image of the cube: the even
     * shifts (a, b, c taken in another cyclic order) fit the 3D model alike. The odd ones do
     * not: joined corners are always read as joined. */
    for (size_t i = 0; i < n; i++)
        assert_int_equal((chosen[i] + shift[i]) % 2, 0);
    pf_shape_free(learnt);
    pf_shape_free(init);
    free(ex);
    free(shift);
    free(chosen);
}

static void test_learn_bad_input(void **state)
{
    (void)state;
    pf_shape_desc truth;
    random_desc(2, 7, &truth);
    const double sigma[7] = {0.02, 0.02, 0.02, 0.02, 0.02, 0.02, 0.02};
    pf_object_annotation ex[20];
    for (int i = 0; i < 20; i++)
        make_example(&truth, sigma, 0, &ex[i]);
    pf_shape_learn_params p;
    pf_shape_learn_params_default(&p);
    pf_shape *s = (pf_shape *)ex;
    assert_int_equal(pf_shape_learn(NULL, 20, &p, NULL, &s, NULL), PF_ERR_NULL);
    assert_null(s);
    assert_int_equal(pf_shape_learn(ex, 20, NULL, NULL, &s, NULL), PF_ERR_NULL);
    assert_int_equal(pf_shape_learn(ex, 20, &p, NULL, NULL, NULL), PF_ERR_NULL);
    assert_int_equal(pf_shape_learn(ex, 0, &p, NULL, &s, NULL), PF_ERR_SIZE);
    p.dim = 5;
    assert_int_equal(pf_shape_learn(ex, 20, &p, NULL, &s, NULL), PF_ERR_ARG);
    p.dim = 2;
    p.max_iterations = 0;
    assert_int_equal(pf_shape_learn(ex, 20, &p, NULL, &s, NULL), PF_ERR_ARG);
    p.max_iterations = 100;
    p.tolerance = NAN;
    assert_int_equal(pf_shape_learn(ex, 20, &p, NULL, &s, NULL), PF_ERR_ARG);
    p.tolerance = 1e-9;
    p.missing_penalty = -1;
    assert_int_equal(pf_shape_learn(ex, 20, &p, NULL, &s, NULL), PF_ERR_ARG);
    p.missing_penalty = NAN;
    unsigned char not_perm[7] = {0, 1, 2, 3, 4, 5, 5};
    p.relabelings = not_perm;
    p.n_relabelings = 1;
    assert_int_equal(pf_shape_learn(ex, 20, &p, NULL, &s, NULL), PF_ERR_ARG);
    p.relabelings = NULL;
    assert_int_equal(pf_shape_learn(ex, 20, &p, NULL, &s, NULL), PF_ERR_NULL);
    p.n_relabelings = 0;
    ex[3].n_parts = 6;
    assert_int_equal(pf_shape_learn(ex, 20, &p, NULL, &s, NULL), PF_ERR_MISMATCH);
    ex[3].n_parts = 7;
    ex[4].parts[2][1] = NAN;
    assert_int_equal(pf_shape_learn(ex, 20, &p, NULL, &s, NULL), PF_ERR_ARG);
    ex[4].visible[2] = 0; /* a missing point's value is not read */
    assert_int_equal(pf_shape_learn(ex, 20, &p, NULL, &s, NULL), PF_OK);
    pf_shape_free(s);
    pf_shape *cube3;
    assert_int_equal(pf_shape_cube(3, &cube3), PF_OK);
    assert_int_equal(pf_shape_learn(ex, 20, &p, cube3, &s, NULL), PF_ERR_MISMATCH);
    pf_shape_free(cube3);
    /* Too few points in every example, or no complete example to start from. */
    for (int i = 0; i < 20; i++)
        memset(ex[i].visible + 3, 0, 4);
    assert_int_equal(pf_shape_learn(ex, 20, &p, NULL, &s, NULL), PF_ERR_DEGENERATE);
    for (int i = 0; i < 20; i++)
        ex[i].visible[3] = 1;
    assert_int_equal(pf_shape_learn(ex, 20, &p, NULL, &s, NULL), PF_ERR_DEGENERATE);
    assert_null(s);
}

/* ---- cube labels ----------------------------------------------------------------------- */

static void test_canonicalize(void **state)
{
    (void)state;
    for (int trial = 0; trial < 300; trial++) {
        double z[7][2];
        box_view(z, 0);
        pf_object_annotation o;
        memset(&o, 0, sizeof o);
        o.n_parts = 7;
        int perm[7] = {0, 1, 2, 3, 4, 5, 6};
        for (int i = 6; i > 0; i--) {
            int j = (int)(urand() * (i + 1));
            int t = perm[i];
            perm[i] = perm[j];
            perm[j] = t;
        }
        for (int j = 0; j < 7; j++) {
            o.parts[j][0] = z[perm[j]][0];
            o.parts[j][1] = z[perm[j]][1];
            o.visible[j] = 1;
        }
        assert_int_equal(pf_cube_canonicalize(&o), PF_OK);
        assert_true(o.parts[0][0] == z[0][0] && o.parts[0][1] == z[0][1]);
        int s = -1;
        for (int k = 0; k < 6; k++)
            if (o.parts[1][0] == z[1 + k][0] && o.parts[1][1] == z[1 + k][1])
                s = k;
        assert_true(s >= 0);
        for (int i = 0; i < 6; i++) {
            assert_true(o.parts[1 + i][0] == z[1 + (i + s) % 6][0]);
            assert_true(o.parts[1 + i][1] == z[1 + (i + s) % 6][1]);
        }
        /* It starts at the topmost corner. */
        for (int i = 1; i < 6; i++)
            assert_true(o.parts[1 + i][1] >= o.parts[1][1]);
    }
    pf_object_annotation o;
    memset(&o, 0, sizeof o);
    o.n_parts = 7;
    for (int j = 0; j < 7; j++) { /* a convex heptagon: no front vertex */
        o.parts[j][0] = cos(2 * M_PI * j / 7);
        o.parts[j][1] = sin(2 * M_PI * j / 7);
        o.visible[j] = 1;
    }
    assert_int_equal(pf_cube_canonicalize(&o), PF_ERR_DEGENERATE);
    o.parts[0][0] = o.parts[1][0] = 0; /* two inside */
    o.parts[0][1] = 0.1;
    o.parts[1][1] = -0.1;
    assert_int_equal(pf_cube_canonicalize(&o), PF_ERR_DEGENERATE);
    o.visible[3] = 0;
    assert_int_equal(pf_cube_canonicalize(&o), PF_ERR_ARG);
    o.n_parts = 6;
    assert_int_equal(pf_cube_canonicalize(&o), PF_ERR_ARG);
    assert_int_equal(pf_cube_canonicalize(NULL), PF_ERR_NULL);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_new_and_describe),
        cmocka_unit_test(test_gauge),
        cmocka_unit_test(test_score),
        cmocka_unit_test(test_orientation),
        cmocka_unit_test(test_file_round_trip),
        cmocka_unit_test(test_file_hostile),
        cmocka_unit_test(test_learn_2d),
        cmocka_unit_test(test_learn_3d),
        cmocka_unit_test(test_weighted_beats_identity),
        cmocka_unit_test(test_relabelings),
        cmocka_unit_test(test_learn_bad_input),
        cmocka_unit_test(test_canonicalize),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
