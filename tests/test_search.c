/* The correspondence search: the branch and bound against the brute force (the definition) on
 * random instances, invariance, part types, several objects, the count formula, bad input. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>
#include <math.h>
#include <stdbool.h>
#include <stdlib.h>
#include <string.h>

#include "partfit.h"

#define TEST_RNG_SEED 0xda3e39cb94b95bdbull
#include "rand.h"

/* Where most tests start: the ideal cube of a dimension, its description and (p not NULL) the
 * default search parameters. */
static void cube_setup(size_t dim, pf_shape **shape, pf_shape_desc *d, pf_search_params *p)
{
    assert_int_equal(pf_shape_cube(dim, shape), PF_OK);
    pf_shape_describe(*shape, d);
    if (p)
        pf_search_params_default(p);
}

/* A cube's corners under a random affine map (2D) or camera (3D), some missing, with noise,
 * candidates of higher confidence than the clutter around them (mostly), shuffled. Returns
 * the count; truth[k] is the model point of candidate k, -1 for clutter. */
static double clutter_mean = 0; /* clutter confidence N(clutter_mean, 0.7) */

static size_t instance(const pf_shape_desc *d, size_t n, int missing, double noise,
                       pf_candidate *c, int *truth, bool typed)
{
    double A[2][4] = {{0}}, s = 30 + 80 * urand(), t = 2 * M_PI * urand();
    A[0][0] = s * cos(t);
    A[0][1] = -s * sin(t) * (0.7 + 0.6 * urand());
    A[1][0] = s * sin(t);
    A[1][1] = s * cos(t);
    if (d->dim == 3) {
        A[0][2] = 0.4 * s * nrand();
        A[1][2] = 0.4 * s * nrand();
    }
    A[0][d->dim] = 320 + 60 * nrand();
    A[1][d->dim] = 240 + 60 * nrand();
    bool gone[PF_MAX_PARTS] = {false};
    for (int k = 0; k < missing;) {
        int j = (int)(urand() * (double)d->n_points);
        if (!gone[j]) {
            gone[j] = true;
            k++;
        }
    }
    size_t k = 0;
    for (size_t j = 0; j < d->n_points && k < n; j++) {
        if (gone[j])
            continue;
        double p[2];
        for (int r = 0; r < 2; r++) {
            p[r] = A[r][d->dim] + noise * s * nrand();
            for (size_t a = 0; a < d->dim; a++)
                p[r] += A[r][a] * d->points[j][a];
        }
        c[k] = (pf_candidate){p[0], p[1], 1 + 0.5 * nrand(), typed ? d->type[j] : -1};
        truth[k++] = (int)j;
    }
    while (k < n) {
        c[k] = (pf_candidate){640 * urand(), 480 * urand(), clutter_mean + 0.7 * nrand(),
                              typed ? (int)(urand() * 4) - 1 : -1};
        truth[k++] = -1;
    }
    for (size_t i = n; i-- > 1;) {
        size_t j = (size_t)(urand() * (double)(i + 1));
        pf_candidate tc = c[i];
        c[i] = c[j];
        c[j] = tc;
        int tt = truth[i];
        truth[i] = truth[j];
        truth[j] = tt;
    }
    return n;
}

static bool same_assignment(const pf_detection *a, const pf_detection *b, size_t m)
{
    for (size_t j = 0; j < m; j++)
        if (a->candidate[j] != b->candidate[j])
            return false;
    return true;
}

/* Fast against brute force on many instances (1000 in all, with the part types' test): the
 * same detections, to 1e-9, the same assignment unless two are tied. */
static void compare(size_t dim, int instances, size_t max_n, bool typed)
{
    pf_shape *shape;
    pf_shape_desc d;
    pf_search_params p;
    cube_setup(dim, &shape, &d, &p);
    int ties = 0, found = 0, truth_found = 0;
    for (int t = 0; t < instances; t++) {
        size_t n = 4 + (size_t)(urand() * (double)(max_n - 3)); /* 4..max_n */
        pf_candidate c[16];
        int truth[16];
        instance(&d, n, (int)(urand() * 4), 0.01 + 0.03 * urand(), c, truth, typed);
        p.threshold = t % 4 == 3 ? 5 + 20 * urand() : -INFINITY;
        p.max_missing = t % 7 == 6 ? 2 : 3;
        pf_detection brute[2], fast[2];
        size_t nb, nf;
        pf_search_stats sb, sf;
        p.exhaustive = 1;
        assert_int_equal(pf_search(shape, c, n, &p, brute, 2, &nb, &sb), PF_OK);
        p.exhaustive = 0;
        assert_int_equal(pf_search(shape, c, n, &p, fast, 2, &nf, &sf), PF_OK);
        assert_int_equal(nb, nf);
        assert_true(sf.fits >= sf.assignments);
        /* Deepening changes only the work: none, one pass or many give the same detections. */
        pf_detection other[2];
        size_t no;
        p.deepening_passes = t % 3 == 0 ? 0 : t % 3 == 1 ? 1 : 64;
        assert_int_equal(pf_search(shape, c, n, &p, other, 2, &no, NULL), PF_OK);
        p.deepening_passes = 4; /* the default */
        assert_int_equal(no, nf);
        for (size_t k = 0; k < nf; k++) {
            assert_true(other[k].objective == fast[k].objective);
            assert_true(same_assignment(&other[k], &fast[k], 7));
        }
        for (size_t k = 0; k < nb; k++) {
            assert_true(fabs(brute[k].objective - fast[k].objective) <=
                        1e-9 * (1 + fabs(brute[k].objective)));
            assert_true(brute[k].objective >= p.threshold);
            if (!same_assignment(&brute[k], &fast[k], 7)) {
                assert_true(brute[k].objective == fast[k].objective);
                ties++;
                break; /* what follows a tie may differ too */
            }
            /* The reported fit is of the reported assignment. */
            assert_true(fabs(fast[k].objective - (fast[k].confidence + fast[k].fit.score)) <=
                        1e-9 * (1 + fabs(fast[k].objective)));
            size_t missing = 0;
            for (int j = 0; j < 7; j++) {
                ptrdiff_t ci = fast[k].candidate[j];
                missing += ci < 0;
                if (ci >= 0 && typed)
                    assert_true(c[ci].type < 0 || c[ci].type == d.type[j]);
            }
            assert_true(missing <= p.max_missing);
        }
        found += nb > 0;
        if (nb > 0) { /* all of the object's corners, read any way round */
            bool all = true;
            for (int j = 0; j < 7; j++)
                if (fast[0].candidate[j] >= 0 && truth[fast[0].candidate[j]] < 0)
                    all = false;
            truth_found += all;
        }
    }
    print_message("      dim %zu%s: %d instances, %d with a detection, %d of them the true "
                  "object, %d tied\n",
                  dim, typed ? " typed" : "", instances, found, truth_found, ties);
    pf_shape_free(shape);
}

static void test_fast_equals_brute_2d(void **state)
{
    (void)state;
    compare(2, 600, 9, false);
}

static void test_fast_equals_brute_3d(void **state)
{
    (void)state;
    compare(3, 250, 8, false);
}

static void test_part_types(void **state)
{
    (void)state;
    compare(2, 150, 9, true);
}

/* Brute force and the branch and bound with the same parameters: the same detections, the same
 * objectives to 1e-9, the same assignments up to a tie. Returns how many. */
static size_t brute_equals_fast(const pf_shape *shape, const pf_candidate *c, size_t n,
                                pf_search_params *p, pf_detection brute[2], pf_detection fast[2])
{
    size_t nb, nf;
    p->exhaustive = 1;
    assert_int_equal(pf_search(shape, c, n, p, brute, 2, &nb, NULL), PF_OK);
    p->exhaustive = 0;
    assert_int_equal(pf_search(shape, c, n, p, fast, 2, &nf, NULL), PF_OK);
    assert_int_equal(nb, nf);
    for (size_t k = 0; k < nb; k++) {
        assert_true(fabs(brute[k].objective - fast[k].objective) <=
                    1e-9 * (1 + fabs(brute[k].objective)));
        if (!same_assignment(&brute[k], &fast[k], 7))
            break; /* a tie: what follows may differ */
    }
    return nb;
}

/* Masks of the model points each candidate may be (pf_search_params.allowed_points): the
 * branch and bound finds what the brute force over the same masks finds and never breaks a
 * mask. Half the instances take a tracker's masks (points near where a moved copy of the
 * object put them), half random ones; masks of every point change nothing. */
static void test_allowed_points(void **state)
{
    (void)state;
    int restricted = 0;
    for (size_t dim = 2; dim <= 3; dim++) {
        pf_shape *shape;
        pf_shape_desc d;
        pf_search_params p;
        cube_setup(dim, &shape, &d, &p);
        for (int t = 0; t < 120; t++) {
            size_t n = 5 + (size_t)(urand() * (double)(dim == 2 ? 5 : 4)); /* 5..9 or 5..8 */
            pf_candidate c[16];
            int truth[16];
            uint32_t mask[16];
            instance(&d, n, (int)(urand() * 3), 0.02, c, truth, t % 5 == 4);
            if (t % 2 == 0) {
                /* Where the last frame had each point: a true candidate's own place moved a
                 * little; clutter anywhere. A candidate may be the points within the radius. */
                double last[PF_MAX_PARTS][2];
                for (size_t j = 0; j < d.n_points; j++) {
                    last[j][0] = 640 * urand();
                    last[j][1] = 480 * urand();
                }
                for (size_t k = 0; k < n; k++)
                    if (truth[k] >= 0) {
                        last[truth[k]][0] = c[k].x + 8 * nrand();
                        last[truth[k]][1] = c[k].y + 8 * nrand();
                    }
                const double radius = 20 + 40 * urand();
                for (size_t k = 0; k < n; k++) {
                    mask[k] = 0;
                    for (size_t j = 0; j < d.n_points; j++)
                        if (hypot(c[k].x - last[j][0], c[k].y - last[j][1]) <= radius)
                            mask[k] |= (uint32_t)1 << j;
                }
            } else {
                for (size_t k = 0; k < n; k++)
                    mask[k] = (uint32_t)(urand() * 128) | (urand() < 0.3 ? 0xffffff80u : 0);
            }
            p.threshold = t % 3 == 2 ? 5 + 10 * urand() : -INFINITY;
            p.allowed_points = mask;
            pf_detection brute[2], fast[2];
            size_t nb = brute_equals_fast(shape, c, n, &p, brute, fast);
            for (size_t k = 0; k < nb; k++)
                for (size_t j = 0; j < d.n_points; j++) {
                    ptrdiff_t ci = fast[k].candidate[j];
                    if (ci >= 0)
                        assert_true(mask[ci] >> j & 1);
                }
            /* Without the masks the optimum can only be as good or better. */
            pf_detection free_det[2];
            size_t nfree;
            p.allowed_points = NULL;
            p.exhaustive = 0;
            assert_int_equal(pf_search(shape, c, n, &p, free_det, 1, &nfree, NULL), PF_OK);
            if (nb > 0) {
                assert_int_equal(nfree, 1);
                assert_true(free_det[0].objective >= brute[0].objective - 1e-9);
                restricted += free_det[0].objective > brute[0].objective + 1e-9;
            }
            /* Every point allowed: the same as no masks. */
            for (size_t k = 0; k < n; k++)
                mask[k] = UINT32_MAX;
            p.allowed_points = mask;
            pf_detection all[2];
            size_t nall;
            assert_int_equal(pf_search(shape, c, n, &p, all, 1, &nall, NULL), PF_OK);
            assert_int_equal(nall, nfree);
            if (nall > 0) {
                assert_true(all[0].objective == free_det[0].objective);
                assert_true(same_assignment(&all[0], &free_det[0], 7));
            }
            p.allowed_points = NULL;
        }
        pf_shape_free(shape);
    }
    /* The masks did restrict: some optima were out of bounds. */
    assert_true(restricted > 20);
    print_message("      %d of 240 instances lost their unmasked optimum\n", restricted);
}

/* The largest distance between two of a detection's observed candidates. */
static double observed_span(const pf_detection *det)
{
    double span = 0;
    for (size_t i = 0; i < 7; i++)
        for (size_t j = i + 1; j < 7; j++)
            if (det->candidate[i] >= 0 && det->candidate[j] >= 0)
                span = fmax(span, hypot(det->points[i][0] - det->points[j][0],
                                        det->points[i][1] - det->points[j][1]));
    return span;
}

static int refuse_odd_front(const pf_detection *det, void *user)
{
    int *calls = user;
    ++*calls;
    return det->candidate[0] < 0 || det->candidate[0] % 2 == 0;
}

/* The scale range, the extent and the caller's test restrict the objective's domain; the branch and bound
 * still finds what brute force over that domain finds, and everything it returns is inside. */
static void test_scale_range_and_accept(void **state)
{
    (void)state;
    for (size_t dim = 2; dim <= 3; dim++) {
        pf_shape *shape;
        pf_shape_desc d;
        cube_setup(dim, &shape, &d, NULL);
        int changed = 0, instances = dim == 2 ? 200 : 80;
        for (int t = 0; t < instances; t++) {
            size_t n = 5 + (size_t)(urand() * (dim == 2 ? 4 : 3));
            pf_candidate c[16];
            int truth[16];
            instance(&d, n, (int)(urand() * 3), 0.01 + 0.03 * urand(), c, truth, false);
            pf_search_params p;
            pf_search_params_default(&p);
            p.threshold = -INFINITY;
            pf_detection free_best;
            size_t n_free;
            assert_int_equal(pf_search(shape, c, n, &p, &free_best, 1, &n_free, NULL), PF_OK);
            if (n_free == 0)
                continue;
            double scale = 0.5 * (free_best.fit.affine.singular[0] + free_best.fit.affine.singular[1]);
            p.min_scale = scale * (0.5 + 0.7 * urand());
            p.max_scale = p.min_scale * (1 + 1.5 * urand());
            if (t % 3 == 0) /* observed candidates at most a fraction of the free best's span apart */
                p.max_extent = observed_span(&free_best) * (0.6 + 0.5 * urand());
            int calls = 0;
            if (t % 2) {
                p.accept = refuse_odd_front;
                p.accept_user = &calls;
            }
            pf_detection brute[2], fast[2];
            size_t nb = brute_equals_fast(shape, c, n, &p, brute, fast);
            if (t % 2 && nb > 0)
                assert_true(calls > 0); /* what it returns, it has asked about */
            for (size_t k = 0; k < nb; k++) { /* everything returned is inside the domain */
                const pf_affine_result *a = &fast[k].fit.affine;
                double s = 0.5 * (a->singular[0] + a->singular[1]);
                assert_true(s >= p.min_scale * (1 - 1e-9) && s <= p.max_scale * (1 + 1e-9));
                assert_true(observed_span(&fast[k]) <= p.max_extent);
                if (t % 2)
                    assert_true(fast[k].candidate[0] < 0 || fast[k].candidate[0] % 2 == 0);
            }
            changed += nb == 0 || !same_assignment(&brute[0], &free_best, 7);
        }
        /* The restrictions bite: many instances lose their unrestricted best. */
        print_message("      dim %zu: %d of %d instances changed by the restrictions\n", dim,
                      changed, instances);
        assert_true(changed > instances / 10);
        pf_search_params p;
        pf_search_params_default(&p);
        pf_detection det;
        size_t nd;
        pf_candidate one = {0, 0, 1, -1};
        p.min_scale = 2;
        p.max_scale = 1;
        assert_int_equal(pf_search(shape, &one, 1, &p, &det, 1, &nd, NULL), PF_ERR_ARG);
        p.min_scale = NAN;
        p.max_scale = 1;
        assert_int_equal(pf_search(shape, &one, 1, &p, &det, 1, &nd, NULL), PF_ERR_ARG);
        p.min_scale = -1;
        assert_int_equal(pf_search(shape, &one, 1, &p, &det, 1, &nd, NULL), PF_ERR_ARG);
        pf_search_params_default(&p);
        p.max_extent = 0;
        assert_int_equal(pf_search(shape, &one, 1, &p, &det, 1, &nd, NULL), PF_ERR_ARG);
        p.max_extent = NAN;
        assert_int_equal(pf_search(shape, &one, 1, &p, &det, 1, &nd, NULL), PF_ERR_ARG);
        pf_shape_free(shape);
    }
}

/* A test of the map alone, as the detector's rigidity: the linear part's singular values (of
 * its 2 x dim matrix) no further apart than a ratio. */
typedef struct {
    double bar;
    int near_calls, near_refused;
} ratio_rule;

static void linear_singular(const double (*L)[3], double *big, double *small)
{
    double p = 0, q = 0, c = 0;
    for (int a = 0; a < 3; a++) {
        p += L[0][a] * L[0][a];
        q += L[0][a] * L[1][a];
        c += L[1][a] * L[1][a];
    }
    double mid = 0.5 * (p + c), half = hypot(0.5 * (p - c), q);
    *big = sqrt(mid + half);
    *small = mid - half > 0 ? sqrt(mid - half) : 0;
}

static int ratio_accept(const pf_detection *det, void *user)
{
    const ratio_rule *rule = user;
    double L[2][3] = {{0}}, big, small;
    for (int r = 0; r < 2; r++)
        for (size_t a = 0; a < det->fit.affine.dim; a++)
            L[r][a] = det->fit.affine.map[r][a];
    linear_singular((const double(*)[3])L, &big, &small);
    return big > 0 && small >= rule->bar * big;
}

/* Weyl: each singular value moves by at most the change's 2-norm, at most delta. */
static int ratio_accept_near(const double L[2][3], double delta, void *user)
{
    ratio_rule *rule = user;
    double big, small;
    linear_singular(L, &big, &small);
    rule->near_calls++;
    int ok = big <= delta || small + delta >= rule->bar * (big - delta);
    rule->near_refused += !ok;
    return ok;
}

/* accept_near prunes by the caller's test and the search stays exact: the brute force (which
 * never asks it) and the branch and bound agree; with accept_near the search does less. */
static void test_accept_near(void **state)
{
    (void)state;
    for (size_t dim = 2; dim <= 3; dim++) {
        pf_shape *shape;
        pf_shape_desc d;
        cube_setup(dim, &shape, &d, NULL);
        int changed = 0, refused = 0, instances = dim == 2 ? 120 : 60;
        double fits_near = 0, fits_plain = 0;
        for (int t = 0; t < instances; t++) {
            size_t n = 6 + (size_t)(urand() * (dim == 2 ? 3 : 2));
            pf_candidate c[16];
            int truth[16];
            instance(&d, n, (int)(urand() * 3), 0.01 + 0.03 * urand(), c, truth, false);
            pf_search_params p;
            pf_search_params_default(&p);
            p.threshold = t % 2 ? -INFINITY : NAN;
            pf_detection free_best;
            size_t n_free;
            assert_int_equal(pf_search(shape, c, n, &p, &free_best, 1, &n_free, NULL), PF_OK);
            ratio_rule rule = {0.4 + 0.55 * urand(), 0, 0};
            p.accept = ratio_accept;
            p.accept_user = &rule;
            pf_detection plain[2];
            size_t np;
            pf_search_stats st;
            assert_int_equal(pf_search(shape, c, n, &p, plain, 2, &np, &st), PF_OK);
            fits_plain += st.fits;
            p.accept_near = ratio_accept_near;
            pf_detection brute[2], fast[2];
            size_t nb = brute_equals_fast(shape, c, n, &p, brute, fast);
            assert_int_equal(nb, np);
            assert_int_equal(pf_search(shape, c, n, &p, fast, 2, &np, &st), PF_OK);
            fits_near += st.fits;
            for (size_t k = 0; k < nb; k++)
                assert_true(ratio_accept(&fast[k], &rule));
            changed += n_free > 0 && (nb == 0 || !same_assignment(&brute[0], &free_best, 7));
            refused += rule.near_refused > 0;
        }
        print_message("      dim %zu: %d of %d instances changed by the test, %d pruned by "
                      "accept_near; fits %.0f with it, %.0f without\n",
                      dim, changed, instances, refused, fits_near, fits_plain);
        assert_true(changed > 0 && refused > 0);
        assert_true(fits_near <= fits_plain);
        pf_shape_free(shape);
    }
}

/* pf_search_params.min_rigidity: the ratio of the singular values of L F, by the test's own
 * arithmetic. */
static double frame_rigidity(const pf_detection *det, const double F[3][3])
{
    double N[2][3] = {{0}}, big, small;
    size_t dim = det->fit.affine.dim;
    for (int r = 0; r < 2; r++)
        for (size_t e = 0; e < dim; e++)
            for (size_t k = 0; k < dim; k++)
                N[r][e] += det->fit.affine.map[r][k] * F[k][e];
    linear_singular((const double(*)[3])N, &big, &small);
    return big > 0 ? small / big : 0;
}

typedef struct {
    double bar;
    const double (*frame)[3];
} frame_rule;

static int frame_accept(const pf_detection *det, void *user)
{
    const frame_rule *rule = user;
    return frame_rigidity(det, rule->frame) >= rule->bar;
}

/* The built-in rigidity bound: the brute force over its domain and the branch and bound
 * agree, every detection is rigid enough, and it finds what the same test as the caller's
 * accept() finds, with fewer fits (it prunes; accept() alone cannot). Frames are the cube's
 * edges from its front vertex (3D) or random ones. */
static void test_min_rigidity(void **state)
{
    (void)state;
    for (size_t dim = 2; dim <= 3; dim++) {
        pf_shape *shape;
        pf_shape_desc d;
        cube_setup(dim, &shape, &d, NULL);
        int changed = 0, instances = dim == 2 ? 120 : 80;
        double fits_bound = 0, fits_accept = 0;
        for (int t = 0; t < instances; t++) {
            size_t n = 6 + (size_t)(urand() * (dim == 2 ? 3 : 2));
            pf_candidate c[16];
            int truth[16];
            instance(&d, n, (int)(urand() * 3), 0.01 + 0.03 * urand(), c, truth, t % 3 == 0);
            pf_search_params p;
            pf_search_params_default(&p);
            p.threshold = t % 2 ? -INFINITY : NAN;
            pf_detection free_best;
            size_t n_free;
            assert_int_equal(pf_search(shape, c, n, &p, &free_best, 1, &n_free, NULL), PF_OK);
            double F[3][3] = {{0}};
            for (size_t a = 0; a < dim; a++)
                for (size_t e = 0; e < dim; e++)
                    F[a][e] = dim == 3 && t % 2 ? d.points[2 * e + 1][a] - d.points[0][a]
                                                : (a == e) + 0.4 * nrand();
            p.min_rigidity = 0.4 + 0.55 * urand();
            memcpy(p.rigid_frame, F, sizeof F);
            pf_detection brute[2], fast[2];
            size_t nb = brute_equals_fast(shape, c, n, &p, brute, fast);
            pf_search_stats st;
            size_t nf;
            assert_int_equal(pf_search(shape, c, n, &p, fast, 2, &nf, &st), PF_OK);
            fits_bound += st.fits;
            for (size_t k = 0; k < nf; k++)
                assert_true(frame_rigidity(&fast[k], (const double(*)[3])F) >=
                            p.min_rigidity * (1 - 1e-12));
            frame_rule rule = {p.min_rigidity, (const double(*)[3])F};
            pf_search_params q;
            pf_search_params_default(&q);
            q.threshold = p.threshold;
            q.accept = frame_accept;
            q.accept_user = &rule;
            pf_detection by_accept[2];
            size_t na;
            assert_int_equal(pf_search(shape, c, n, &q, by_accept, 2, &na, &st), PF_OK);
            fits_accept += st.fits;
            assert_int_equal(na, nf);
            for (size_t k = 0; k < nf; k++) {
                assert_true(fabs(by_accept[k].objective - fast[k].objective) <=
                            1e-9 * (1 + fabs(fast[k].objective)));
                if (!same_assignment(&by_accept[k], &fast[k], 7))
                    break; /* a tie */
            }
            changed += n_free > 0 && (nb == 0 || !same_assignment(&brute[0], &free_best, 7));
        }
        print_message("      dim %zu: %d of %d instances changed by the bound; fits %.0f with "
                      "it, %.0f with the same test as accept()\n",
                      dim, changed, instances, fits_bound, fits_accept);
        assert_true(changed > 0);
        assert_true(fits_bound < fits_accept);
        pf_shape_free(shape);
    }
}

/* Seeds from the most confident candidates only: brute force over the same domain (every
 * assignment whose seed lies among them) finds what the branch and bound finds; a limit of n
 * or more is no limit. */
static void test_seed_candidates(void **state)
{
    (void)state;
    for (size_t dim = 2; dim <= 3; dim++) {
        pf_shape *shape;
        pf_shape_desc d;
        cube_setup(dim, &shape, &d, NULL);
        int changed = 0, widened = 0, instances = dim == 2 ? 150 : 60;
        for (int t = 0; t < instances; t++) {
            size_t n = 6 + (size_t)(urand() * (dim == 2 ? 4 : 3));
            pf_candidate c[16];
            int truth[16];
            instance(&d, n, (int)(urand() * 3), 0.01 + 0.03 * urand(), c, truth, false);
            pf_search_params p;
            pf_search_params_default(&p);
            p.threshold = -INFINITY;
            pf_detection all[2], limited[2], brute[2], fast[2];
            size_t na, nl;
            assert_int_equal(pf_search(shape, c, n, &p, all, 2, &na, NULL), PF_OK);
            p.seed_candidates = n + (size_t)(urand() * 3);
            assert_int_equal(pf_search(shape, c, n, &p, limited, 2, &nl, NULL), PF_OK);
            assert_int_equal(na, nl);
            for (size_t k = 0; k < na; k++)
                assert_true(same_assignment(&all[k], &limited[k], 7));
            p.seed_candidates = dim + 1 + (size_t)(urand() * (double)(n - dim - 1));
            size_t nb = brute_equals_fast(shape, c, n, &p, brute, fast);
            changed += na > 0 && (nb == 0 || !same_assignment(&brute[0], &all[0], 7));
            /* Only the seed's first members limited: a larger domain, the same agreement. */
            p.seed_members = 1 + (size_t)(urand() * (double)dim);
            pf_detection brute_m[2], fast_m[2];
            size_t nm = brute_equals_fast(shape, c, n, &p, brute_m, fast_m);
            assert_true(nm >= (nb > 0));
            if (nb > 0)
                assert_true(brute_m[0].objective >= brute[0].objective - 1e-9 * (1 + fabs(brute[0].objective)));
            widened += nm > 0 && (nb == 0 || brute_m[0].objective > brute[0].objective + 1e-9);
        }
        print_message("      dim %zu: %d of %d instances changed by the seed limit, %d widened by "
                      "limiting fewer members\n", dim, changed, instances, widened);
        assert_true(changed > 0);
        assert_true(widened > 0);
        pf_shape_free(shape);
    }
}

/* The same object after moving all the candidates by a similarity. */
static void test_invariance(void **state)
{
    (void)state;
    for (size_t dim = 2; dim <= 3; dim++) {
        pf_shape *shape;
        pf_shape_desc d;
        pf_search_params p;
        cube_setup(dim, &shape, &d, &p);
        int ties = 0;
        clutter_mean = -0.5;
        for (int t = 0; t < 50; t++) {
            pf_candidate c[40], moved[40];
            int truth[40];
            size_t n = 10 + (size_t)(urand() * 20);
            instance(&d, n, t % 2, 0.02, c, truth, false);
            double a = 2 * M_PI * urand(), k = 0.2 + 4 * urand(), tx = 1e3 * nrand(), ty = 1e3 * nrand();
            for (size_t i = 0; i < n; i++) {
                moved[i] = c[i];
                moved[i].x = k * (cos(a) * c[i].x - sin(a) * c[i].y) + tx;
                moved[i].y = k * (sin(a) * c[i].x + cos(a) * c[i].y) + ty;
            }
            pf_detection d1, d2;
            size_t n1, n2;
            assert_int_equal(pf_search(shape, c, n, &p, &d1, 1, &n1, NULL), PF_OK);
            assert_int_equal(pf_search(shape, moved, n, &p, &d2, 1, &n2, NULL), PF_OK);
            assert_int_equal(n1, n2);
            if (n1 == 0)
                continue;
            assert_true(fabs(d1.objective - d2.objective) <= 1e-8 * (1 + fabs(d1.objective)));
            /* The ideal cubes are symmetric (a turn by a third, for the 2D view also by a
             * sixth, is an affine map of the model), so assignments of the same object tie
             * exactly but for rounding, which moving the points changes: the same candidates,
             * maybe read another way round. */
            if (!same_assignment(&d1, &d2, 7)) {
                ties++;
                for (int j = 0; j < 7; j++) {
                    bool in = false;
                    for (int i = 0; i < 7; i++)
                        in |= d1.candidate[j] == d2.candidate[i];
                    assert_true(in);
                }
            }
        }
        print_message("      dim %zu: %d of 50 read another way round\n", dim, ties);
        clutter_mean = 0;
        pf_shape_free(shape);
    }
}

/* Two cubes: both found, sharing no candidate, best first; the same by brute force. */
static void test_two_objects(void **state)
{
    (void)state;
    pf_shape *shape;
    pf_shape_desc d;
    pf_search_params p;
    cube_setup(2, &shape, &d, &p);
    p.threshold = 20;
    for (int t = 0; t < 20; t++) {
        pf_candidate c[9];
        int truth[9];
        /* Two cubes of 7 corners, far apart, no clutter. */
        instance(&d, 7, 0, 0.01, c, truth, false);
        pf_candidate c2[7];
        int t2[7];
        instance(&d, 7, 0, 0.01, c2, t2, false);
        for (int i = 0; i < 7; i++)
            c2[i].x += 2000;
        pf_candidate all[14];
        memcpy(all, c, sizeof c[0] * 7);
        memcpy(all + 7, c2, sizeof c2);
        pf_detection det[3];
        size_t nd;
        assert_int_equal(pf_search(shape, all, 14, &p, det, 3, &nd, NULL), PF_OK);
        assert_int_equal(nd, 2);
        assert_true(det[0].objective >= det[1].objective);
        for (int j = 0; j < 7; j++)
            for (int k = 0; k < 7; k++)
                assert_true(det[0].candidate[j] != det[1].candidate[k] ||
                            det[0].candidate[j] < 0);
        bool first_left = det[0].candidate[0] < 7;
        for (int j = 0; j < 7; j++) {
            if (det[0].candidate[j] >= 0)
                assert_true((det[0].candidate[j] < 7) == first_left);
            if (det[1].candidate[j] >= 0)
                assert_true((det[1].candidate[j] < 7) != first_left);
        }
        /* The capacity bounds the detections. */
        assert_int_equal(pf_search(shape, all, 14, &p, det, 1, &nd, NULL), PF_OK);
        assert_int_equal(nd, 1);
    }
    pf_shape_free(shape);
}

/* A work limit: reached, the search says so and writes nothing; not reached, it changes
 * nothing. The search's own count of fits is the measure, so this is the same everywhere. */
static void test_work_limit(void **state)
{
    (void)state;
    pf_shape *shape;
    pf_shape_desc d;
    pf_search_params p;
    cube_setup(3, &shape, &d, &p);
    pf_candidate c[30];
    int truth[30];
    for (int t = 0; t < 6; t++) {
        instance(&d, 30, t % 3, 0.02, c, truth, false);
        p.exhaustive = 0;
        p.max_fits = 0;
        pf_detection free_run[3], limited[3];
        size_t nf, nl;
        pf_search_stats sf, sl;
        assert_int_equal(pf_search(shape, c, 30, &p, free_run, 3, &nf, &sf), PF_OK);
        assert_true(sf.fits > 100);
        p.max_fits = sf.fits; /* just enough */
        assert_int_equal(pf_search(shape, c, 30, &p, limited, 3, &nl, &sl), PF_OK);
        assert_int_equal(nl, nf);
        assert_true(sl.fits == sf.fits);
        if (nf > 0)
            assert_memory_equal(limited, free_run, nf * sizeof free_run[0]);
        p.max_fits = sf.fits / 10; /* too little: nothing written */
        memset(limited, 0x5a, sizeof limited);
        nl = 77;
        pf_search_stats untouched = {-1, -1};
        assert_int_equal(pf_search(shape, c, 30, &p, limited, 3, &nl, &untouched), PF_ERR_LIMIT);
        assert_int_equal(nl, 77);
        assert_true(untouched.fits == -1);
        for (size_t k = 0; k < sizeof limited; k++)
            assert_int_equal(((unsigned char *)limited)[k], 0x5a);
    }
    /* The brute force counts the same way. */
    p.exhaustive = 1;
    p.max_fits = 1000;
    pf_detection one;
    size_t n1;
    assert_int_equal(pf_search(shape, c, 9, &p, &one, 1, &n1, NULL), PF_ERR_LIMIT);
    p.max_fits = NAN;
    assert_int_equal(pf_search(shape, c, 9, &p, &one, 1, &n1, NULL), PF_ERR_ARG);
    p.max_fits = -1;
    assert_int_equal(pf_search(shape, c, 9, &p, &one, 1, &n1, NULL), PF_ERR_ARG);
    assert_string_equal(pf_status_str(PF_ERR_LIMIT), "a work limit was reached before the answer");
    pf_shape_free(shape);
}

static void test_deterministic(void **state)
{
    (void)state;
    pf_shape *shape;
    pf_shape_desc d;
    pf_search_params p;
    cube_setup(2, &shape, &d, &p);
    pf_candidate c[30];
    int truth[30];
    instance(&d, 30, 1, 0.02, c, truth, false);
    pf_detection a[2], b[2];
    size_t na, nb;
    pf_search_stats sa, sb;
    assert_int_equal(pf_search(shape, c, 30, &p, a, 2, &na, &sa), PF_OK);
    assert_int_equal(pf_search(shape, c, 30, &p, b, 2, &nb, &sb), PF_OK);
    assert_int_equal(na, nb);
    assert_memory_equal(a, b, na * sizeof a[0]);
    assert_true(sa.fits == sb.fits && sa.assignments == sb.assignments);
    assert_true(sa.fits >= sa.assignments);
    /* Exact ties (a symmetric configuration) go to the smallest assignment vector. */
    pf_candidate sym[7];
    double z[7][2] = {{0, 0}};
    for (int k = 0; k < 6; k++) {
        z[1 + k][0] = 50 * cos(M_PI / 6 - k * M_PI / 3);
        z[1 + k][1] = 50 * sin(M_PI / 6 - k * M_PI / 3);
    }
    for (int i = 0; i < 7; i++)
        sym[i] = (pf_candidate){z[i][0], z[i][1], 1, -1};
    p.exhaustive = 1;
    assert_int_equal(pf_search(shape, sym, 7, &p, a, 1, &na, NULL), PF_OK);
    p.exhaustive = 0;
    assert_int_equal(pf_search(shape, sym, 7, &p, b, 1, &nb, NULL), PF_OK);
    assert_int_equal(na, 1);
    assert_true(fabs(a[0].objective - b[0].objective) < 1e-9 * fabs(a[0].objective));
    assert_int_equal(a[0].candidate[0], 0);
    pf_shape_free(shape);
}

static void test_count(void **state)
{
    (void)state;
    /* The paper's: 50 candidates, 7 corners, up to 3 missing. */
    double paper = 0;
    for (int k = 0; k <= 3; k++) {
        double choose = 1, perm = 1;
        for (int i = 0; i < k; i++)
            choose = choose * (7 - i) / (i + 1);
        for (int i = 0; i < 7 - k; i++)
            perm *= 50 - i;
        paper += choose * perm;
    }
    assert_true(fabs(pf_search_count(7, 50, 3) - paper) < 1e-9 * paper);
    assert_true(pf_search_count(7, 50, 3) > 5.8e11 && pf_search_count(7, 50, 3) < 6.0e11);
    /* Small cases by hand: 2 points, 3 candidates, 1 missing: 3*2 + 2*3 = 12. */
    assert_true(pf_search_count(2, 3, 1) == 12);
    assert_true(pf_search_count(3, 2, 0) == 0);
    assert_true(pf_search_count(3, 2, 1) == 6);
    /* The brute force scores exactly that many on an instance where every one is valid
     * enough to be fitted (it counts what it tries). */
    pf_shape *shape;
    assert_int_equal(pf_shape_cube(2, &shape), PF_OK);
    pf_candidate c[6];
    for (int i = 0; i < 6; i++)
        c[i] = (pf_candidate){100 * urand(), 100 * urand(), urand(), -1};
    pf_search_params p;
    pf_search_params_default(&p);
    p.exhaustive = 1;
    p.threshold = -INFINITY;
    pf_detection det;
    size_t nd;
    pf_search_stats st;
    assert_int_equal(pf_search(shape, c, 6, &p, &det, 1, &nd, &st), PF_OK);
    assert_true(st.assignments == pf_search_count(7, 6, 3));
    pf_shape_free(shape);
}

static void test_bad_input(void **state)
{
    (void)state;
    pf_shape *shape;
    assert_int_equal(pf_shape_cube(2, &shape), PF_OK);
    pf_candidate c[8];
    for (int i = 0; i < 8; i++)
        c[i] = (pf_candidate){100 * urand(), 100 * urand(), urand(), -1};
    pf_search_params p;
    pf_search_params_default(&p);
    pf_detection det[2];
    size_t nd = 77;
    assert_int_equal(pf_search(NULL, c, 8, &p, det, 2, &nd, NULL), PF_ERR_NULL);
    assert_int_equal(pf_search(shape, NULL, 8, &p, det, 2, &nd, NULL), PF_ERR_NULL);
    assert_int_equal(pf_search(shape, c, 8, NULL, det, 2, &nd, NULL), PF_ERR_NULL);
    assert_int_equal(pf_search(shape, c, 8, &p, NULL, 2, &nd, NULL), PF_ERR_NULL);
    assert_int_equal(pf_search(shape, c, 8, &p, det, 2, NULL, NULL), PF_ERR_NULL);
    assert_int_equal(pf_search(shape, c, 8, &p, det, 0, &nd, NULL), PF_ERR_SIZE);
    assert_int_equal(pf_search(shape, c, (size_t)-1, &p, det, 2, &nd, NULL), PF_ERR_SIZE);
    assert_int_equal(nd, 77);
    pf_search_params q = p;
    q.confidence_weight = -1;
    assert_int_equal(pf_search(shape, c, 8, &q, det, 2, &nd, NULL), PF_ERR_ARG);
    q.confidence_weight = NAN;
    assert_int_equal(pf_search(shape, c, 8, &q, det, 2, &nd, NULL), PF_ERR_ARG);
    q = p;
    q.threshold = INFINITY;
    assert_int_equal(pf_search(shape, c, 8, &q, det, 2, &nd, NULL), PF_ERR_ARG);
    q = p;
    q.exhaustive = 2;
    assert_int_equal(pf_search(shape, c, 8, &q, det, 2, &nd, NULL), PF_ERR_ARG);
    q = p;
    q.seed_members = 5;
    assert_int_equal(pf_search(shape, c, 8, &q, det, 2, &nd, NULL), PF_ERR_ARG);
    q = p;
    q.deepening_passes = 65;
    assert_int_equal(pf_search(shape, c, 8, &q, det, 2, &nd, NULL), PF_ERR_ARG);
    q = p;
    q.min_rigidity = NAN;
    assert_int_equal(pf_search(shape, c, 8, &q, det, 2, &nd, NULL), PF_ERR_ARG);
    q.min_rigidity = 1.5;
    assert_int_equal(pf_search(shape, c, 8, &q, det, 2, &nd, NULL), PF_ERR_ARG);
    q.min_rigidity = -0.1;
    assert_int_equal(pf_search(shape, c, 8, &q, det, 2, &nd, NULL), PF_ERR_ARG);
    q.min_rigidity = 0.5;
    q.rigid_frame[1][0] = INFINITY;
    assert_int_equal(pf_search(shape, c, 8, &q, det, 2, &nd, NULL), PF_ERR_ARG);
    c[3].x = NAN;
    assert_int_equal(pf_search(shape, c, 8, &p, det, 2, &nd, NULL), PF_ERR_ARG);
    c[3].x = 5;
    c[4].confidence = INFINITY;
    assert_int_equal(pf_search(shape, c, 8, &p, det, 2, &nd, NULL), PF_ERR_ARG);
    c[4].confidence = 0;
    c[5].type = -2;
    assert_int_equal(pf_search(shape, c, 8, &p, det, 2, &nd, NULL), PF_ERR_ARG);
    assert_int_equal(nd, 77);
    c[5].type = -1;
    /* Nothing to find: no candidates, too few, or all in one spot. */
    assert_int_equal(pf_search(shape, c, 0, &p, det, 2, &nd, NULL), PF_OK);
    assert_int_equal(nd, 0);
    assert_int_equal(pf_search(shape, NULL, 0, &p, det, 2, &nd, NULL), PF_OK);
    assert_int_equal(nd, 0);
    assert_int_equal(pf_search(shape, c, 3, &p, det, 2, &nd, NULL), PF_OK);
    assert_int_equal(nd, 0);
    for (int i = 0; i < 8; i++)
        c[i].x = c[i].y = 10;
    p.threshold = -INFINITY;
    assert_int_equal(pf_search(shape, c, 8, &p, det, 2, &nd, NULL), PF_OK);
    assert_int_equal(nd, 0);
    pf_shape_free(shape);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_fast_equals_brute_2d), cmocka_unit_test(test_fast_equals_brute_3d),
        cmocka_unit_test(test_part_types),
        cmocka_unit_test(test_allowed_points),
        cmocka_unit_test(test_scale_range_and_accept),
        cmocka_unit_test(test_seed_candidates),
        cmocka_unit_test(test_accept_near),
        cmocka_unit_test(test_min_rigidity),
        cmocka_unit_test(test_invariance),
        cmocka_unit_test(test_two_objects),          cmocka_unit_test(test_deterministic),
        cmocka_unit_test(test_work_limit),
        cmocka_unit_test(test_count),                cmocka_unit_test(test_bad_input),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
