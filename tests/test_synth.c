/* Synthetic scenes: determinism, the corners' geometry (a true projected box, the documented
 * order), that the pixels put the corners where the truth says, visibility, scene kinds, the
 * pixel formats and bad arguments. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "partfit.h"

typedef struct render {
    size_t w, h;
    uint8_t *rgb;
    pf_synth_truth truth;
} render;

static pf_synth_params small_params(void)
{
    pf_synth_params p;
    pf_synth_params_default(&p);
    p.width = 320;
    p.height = 240;
    return p;
}

static render draw(const pf_synth_params *p, uint64_t seed)
{
    render r = {p->width, p->height, malloc(p->width * p->height * 3), {0}};
    assert_non_null(r.rgb);
    assert_int_equal(pf_synth_render(p, seed, PF_RGB8, r.rgb, p->width * 3, &r.truth), PF_OK);
    return r;
}

static double cross(const double a[2], const double b[2], const double c[2])
{
    return (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]);
}

/* ---- geometry checked independently of the renderer ------------------------------------- */

static void line_through(const double p[3], const double q[3], double l[3])
{
    l[0] = p[1] * q[2] - p[2] * q[1];
    l[1] = p[2] * q[0] - p[0] * q[2];
    l[2] = p[0] * q[1] - p[1] * q[0];
    double n = sqrt(l[0] * l[0] + l[1] * l[1] + l[2] * l[2]);
    for (int i = 0; i < 3; i++)
        l[i] /= n;
}

static double det3(const double a[3], const double b[3], const double c[3])
{
    return a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0]) +
           a[2] * (b[0] * c[1] - b[1] * c[0]);
}

/* A box's picture under any perspective camera: the three visible edges of each direction
 * meet in one vanishing point. Returns the worst |det| of the three line triples (0 for a
 * true box), reading corners 1, 3, 5 (odd) or 2, 4, 6 as the front vertex's neighbours, and in
 * *outline the same for the outline alone (front vertex from its vanishing points). */
static double vanishing_defect(const pf_synth_object *o, int odd, double *outline)
{
    double h[7][3], c[2] = {0, 0};
    for (int i = 0; i < 7; i++)
        c[0] += o->corners[i][0] / 7, c[1] += o->corners[i][1] / 7;
    for (int i = 0; i < 7; i++) {
        int k = i == 0 ? 0 : 1 + (i - 1 + 1 - odd + 6) % 6;
        h[i][0] = (o->corners[k][0] - c[0]) / o->size;
        h[i][1] = (o->corners[k][1] - c[1]) / o->size;
        h[i][2] = 1;
    }
    static const int cls[3][3][2] = {{{0, 1}, {3, 2}, {5, 6}}, {{0, 3}, {1, 2}, {5, 4}},
                                     {{0, 5}, {3, 4}, {1, 6}}};
    double worst = 0, through[3][3];
    for (int k = 0; k < 3; k++) {
        double l[3][3], vp[3];
        for (int e = 0; e < 3; e++)
            line_through(h[cls[k][e][0]], h[cls[k][e][1]], l[e]);
        worst = fmax(worst, fabs(det3(l[0], l[1], l[2])));
        line_through(l[1], l[2], vp);
        line_through(h[cls[k][0][1]], vp, through[k]);
    }
    *outline = fabs(det3(through[0], through[1], through[2]));
    return worst;
}

static void check_order(const pf_synth_object *o)
{
    /* The outline is convex and counter-clockwise on screen (y down: negative turns), and the
     * front vertex is inside it. */
    double area = 0;
    for (int k = 0; k < 6; k++) {
        const double *a = o->corners[1 + k], *b = o->corners[1 + (k + 1) % 6];
        const double *c = o->corners[1 + (k + 2) % 6];
        assert_true(cross(a, b, c) < 0);
        assert_true(cross(a, b, o->corners[0]) < 0);
        area += a[0] * b[1] - b[0] * a[1];
    }
    assert_true(area < 0);
    /* Corner 1 is the topmost of 1, 3, 5. */
    assert_true(o->corners[1][1] <= o->corners[3][1] && o->corners[1][1] <= o->corners[5][1]);
    /* Size is the largest corner distance. */
    double best = 0;
    for (int i = 0; i < 7; i++)
        for (int j = i + 1; j < 7; j++)
            best = fmax(best, hypot(o->corners[i][0] - o->corners[j][0],
                                    o->corners[i][1] - o->corners[j][1]));
    assert_true(fabs(best - o->size) < 1e-9);
}

static void test_geometry(void **state)
{
    (void)state;
    pf_synth_params p = small_params();
    p.p_impossible = 0.3;
    size_t boxes = 0, figures = 0;
    for (uint64_t seed = 0; seed < 60; seed++) {
        render r = draw(&p, seed);
        for (size_t i = 0; i < r.truth.n_objects; i++) {
            const pf_synth_object *o = &r.truth.objects[i];
            check_order(o);
            double outline1, outline0;
            double full1 = vanishing_defect(o, 1, &outline1), full0 = vanishing_defect(o, 0, &outline0);
            if (o->is_cube) {
                /* The corners lie on a projected box: its edges meet where they should. */
                assert_true(full1 < 1e-9);
                assert_true(outline1 < 1e-9);
                boxes++;
            } else {
                /* No box, either way the outline is read. */
                assert_true(full1 > 0.3 && full0 > 0.3);
                assert_true(outline1 > 0.09 && outline0 > 0.09);
                figures++;
            }
            assert_int_equal(o->is_cube, r.truth.kind == PF_SYNTH_CUBE);
        }
        free(r.rgb);
    }
    assert_true(boxes > 60);
    assert_true(figures > 5);
}

/* ---- the pixels agree with the truth ----------------------------------------------------- */

static const uint8_t *pixel(const render *r, double x, double y)
{
    long px = lround(x), py = lround(y);
    return r->rgb + ((size_t)py * r->w + (size_t)px) * 3;
}

static int difference(const uint8_t *a, const uint8_t *b)
{
    int d = 0;
    for (int c = 0; c < 3; c++)
        d = abs(a[c] - b[c]) > d ? abs(a[c] - b[c]) : d;
    return d;
}

static int inside_outline(const pf_synth_object *o, double x, double y, double margin)
{
    for (int k = 0; k < 6; k++) {
        const double *a = o->corners[1 + k], *b = o->corners[1 + (k + 1) % 6];
        double len = hypot(b[0] - a[0], b[1] - a[1]);
        if (cross(a, b, (double[2]){x, y}) / len > -margin)
            return 0;
    }
    return 1;
}

/* With every effect off (flat faces, flat background, no clutter, blur, noise or compression),
 * each outline edge's pixels change where the truth puts the edge: 1.5 px inside and 4 px
 * inside look alike (the face), 1.5 px and 4 px outside look alike (the background), and the two
 * sides differ. A truth off by 2 px would break the first or second. */
static void test_edges_where_truth_says(void **state)
{
    (void)state;
    pf_synth_params p = small_params();
    p.effects = 0;
    p.p_empty = p.p_impossible = 0;
    p.p_cut = 0;
    size_t edges = 0, face_same = 0, outside_same = 0, sides_differ = 0;
    for (uint64_t seed = 100; seed < 160; seed++) {
        render r = draw(&p, seed);
        for (size_t i = 0; i < r.truth.n_objects; i++) {
            const pf_synth_object *o = &r.truth.objects[i];
            for (int k = 0; k < 6; k++) {
                int a_i = 1 + k, b_i = 1 + (k + 1) % 6;
                const double *a = o->corners[a_i], *b = o->corners[b_i];
                double len = hypot(b[0] - a[0], b[1] - a[1]);
                if (!o->visible[a_i] || !o->visible[b_i] || len < 16)
                    continue;
                /* outward normal: the outline turns negatively, so outward is to the left of
                 * a->b in y-down coordinates */
                double nx = (b[1] - a[1]) / len, ny = -(b[0] - a[0]) / len;
                double mx = (a[0] + b[0]) / 2, my = (a[1] + b[1]) / 2;
                double pts[4][2] = {{mx - 1.5 * nx, my - 1.5 * ny}, {mx - 4 * nx, my - 4 * ny},
                                    {mx + 1.5 * nx, my + 1.5 * ny}, {mx + 4 * nx, my + 4 * ny}};
                int usable = 1;
                for (int q = 0; q < 4 && usable; q++) {
                    usable = pts[q][0] >= 0 && pts[q][1] >= 0 && pts[q][0] <= (double)r.w - 1 &&
                             pts[q][1] <= (double)r.h - 1;
                    for (size_t j = 0; j < r.truth.n_objects && usable; j++)
                        if (j != i)
                            usable = !inside_outline(&r.truth.objects[j], pts[q][0], pts[q][1], -6);
                }
                if (!usable)
                    continue;
                edges++;
                face_same += difference(pixel(&r, pts[0][0], pts[0][1]), pixel(&r, pts[1][0], pts[1][1])) <= 8;
                outside_same += difference(pixel(&r, pts[2][0], pts[2][1]), pixel(&r, pts[3][0], pts[3][1])) <= 8;
                sides_differ += difference(pixel(&r, pts[0][0], pts[0][1]), pixel(&r, pts[2][0], pts[2][1])) >= 12;
            }
        }
        free(r.rgb);
    }
    assert_true(edges > 150);
    assert_true(face_same >= edges * 97 / 100);
    assert_true(outside_same >= edges * 97 / 100);
    assert_true(sides_differ >= edges * 95 / 100);
}

/* ---- visibility -------------------------------------------------------------------------- */

static void test_visibility_cut_by_frame(void **state)
{
    (void)state;
    pf_synth_params p = small_params();
    p.p_cut = 1;
    p.min_cubes = p.max_cubes = 1;
    p.p_empty = p.p_impossible = 0;
    p.effects = PF_SYNTH_ALL & ~PF_SYNTH_OCCLUDERS;
    size_t outside = 0, total = 0;
    for (uint64_t seed = 0; seed < 40; seed++) {
        render r = draw(&p, seed);
        assert_int_equal(r.truth.n_objects, 1);
        const pf_synth_object *o = &r.truth.objects[0];
        for (int k = 0; k < 7; k++) {
            int in = o->corners[k][0] >= 0 && o->corners[k][1] >= 0 &&
                     o->corners[k][0] <= (double)r.w - 1 && o->corners[k][1] <= (double)r.h - 1;
            /* one box and nothing in front: visible exactly when in the image */
            assert_int_equal(o->visible[k], in);
            outside += !in;
            total++;
        }
        /* the box lies within the image */
        assert_true(o->box[0] >= 0 && o->box[1] >= 0 && o->box[2] >= 0 && o->box[3] >= 0);
        assert_true(o->box[0] + o->box[2] <= (double)r.w - 1 + 1e-9);
        assert_true(o->box[1] + o->box[3] <= (double)r.h - 1 + 1e-9);
        free(r.rgb);
    }
    assert_true(outside > total / 10); /* the frame did cut them */
}

static void test_visibility_between_boxes(void **state)
{
    (void)state;
    pf_synth_params p = small_params();
    p.min_cubes = 3;
    p.max_cubes = 6;
    p.p_empty = p.p_impossible = 0;
    p.effects = PF_SYNTH_ALL & ~PF_SYNTH_OCCLUDERS;
    size_t hidden_by_box = 0;
    for (uint64_t seed = 0; seed < 40; seed++) {
        render r = draw(&p, seed);
        for (size_t i = 0; i < r.truth.n_objects; i++) {
            const pf_synth_object *o = &r.truth.objects[i];
            for (int k = 0; k < 7; k++) {
                double x = o->corners[k][0], y = o->corners[k][1];
                int in = x >= 0 && y >= 0 && x <= (double)r.w - 1 && y <= (double)r.h - 1;
                int covered = 0;
                for (size_t j = 0; j < r.truth.n_objects; j++)
                    covered |= j != i && inside_outline(&r.truth.objects[j], x, y, 1e-6);
                /* Hidden only by the frame or by another box over it; visible only inside. */
                if (o->visible[k])
                    assert_true(in);
                else
                    assert_true(!in || covered);
                hidden_by_box += in && !o->visible[k];
            }
        }
        free(r.rgb);
    }
    assert_true(hidden_by_box > 5);
}

/* ---- determinism and independence -------------------------------------------------------- */

static void test_deterministic(void **state)
{
    (void)state;
    pf_synth_params p = small_params();
    for (uint64_t seed = 7; seed < 10; seed++) {
        render a = draw(&p, seed), b = draw(&p, seed);
        assert_memory_equal(a.rgb, b.rgb, a.w * a.h * 3);
        assert_memory_equal(&a.truth, &b.truth, sizeof a.truth);
        render c = draw(&p, seed + 1000);
        assert_true(memcmp(a.rgb, c.rgb, a.w * a.h * 3) != 0);
        free(a.rgb);
        free(b.rgb);
        free(c.rgb);
    }
}

/* What the truth depends on comes from its own random stream: switching appearance effects
 * off changes the pixels but not one corner (occluders, which hide corners, aside). */
static void test_corners_independent_of_appearance(void **state)
{
    (void)state;
    pf_synth_params p = small_params(), q = small_params();
    p.effects = PF_SYNTH_ALL & ~PF_SYNTH_OCCLUDERS;
    q.effects = 0;
    for (uint64_t seed = 0; seed < 20; seed++) {
        render a = draw(&p, seed), b = draw(&q, seed);
        assert_int_equal(a.truth.kind, b.truth.kind);
        assert_int_equal(a.truth.n_objects, b.truth.n_objects);
        for (size_t i = 0; i < a.truth.n_objects; i++)
            assert_memory_equal(&a.truth.objects[i], &b.truth.objects[i], sizeof(pf_synth_object));
        assert_true(memcmp(a.rgb, b.rgb, a.w * a.h * 3) != 0);
        free(a.rgb);
        free(b.rgb);
    }
}

/* ---- scene kinds and parameters ---------------------------------------------------------- */

static void test_scene_kinds(void **state)
{
    (void)state;
    pf_synth_params p = small_params();
    size_t kinds[3] = {0, 0, 0};
    for (uint64_t seed = 0; seed < 200; seed++) {
        pf_synth_truth t;
        uint8_t *buf = malloc(p.width * p.height);
        assert_int_equal(pf_synth_render(&p, seed, PF_GRAY8, buf, p.width, &t), PF_OK);
        kinds[t.kind]++;
        if (t.kind == PF_SYNTH_EMPTY)
            assert_int_equal(t.n_objects, 0);
        if (t.kind == PF_SYNTH_IMPOSSIBLE)
            assert_true(t.n_objects >= 1 && t.n_objects <= 2);
        if (t.kind == PF_SYNTH_CUBE)
            assert_true(t.n_objects >= 1 && t.n_objects <= 3);
        free(buf);
    }
    /* 10% / 10% / 80% asked for */
    assert_true(kinds[PF_SYNTH_EMPTY] >= 8 && kinds[PF_SYNTH_EMPTY] <= 35);
    assert_true(kinds[PF_SYNTH_IMPOSSIBLE] >= 8 && kinds[PF_SYNTH_IMPOSSIBLE] <= 35);
    p.p_empty = 1;
    p.p_impossible = 0;
    render r = draw(&p, 3);
    assert_int_equal(r.truth.kind, PF_SYNTH_EMPTY);
    assert_int_equal(r.truth.n_objects, 0);
    free(r.rgb);
    assert_string_equal(pf_synth_kind_name(PF_SYNTH_CUBE), "cube");
    assert_string_equal(pf_synth_kind_name(PF_SYNTH_EMPTY), "empty");
    assert_string_equal(pf_synth_kind_name(PF_SYNTH_IMPOSSIBLE), "impossible");
    assert_string_equal(pf_synth_kind_name((enum pf_synth_kind)9), "unknown");
}

static void test_sizes_and_counts(void **state)
{
    (void)state;
    pf_synth_params p = small_params();
    p.min_size = 0.3;
    p.max_size = 0.4;
    p.min_cubes = p.max_cubes = 2;
    p.p_empty = p.p_impossible = 0;
    size_t n = 0;
    for (uint64_t seed = 0; seed < 20; seed++) {
        render r = draw(&p, seed);
        assert_true(r.truth.n_objects <= 2);
        for (size_t i = 0; i < r.truth.n_objects; i++, n++) {
            double s = r.truth.objects[i].size / 240.0;
            assert_true(s > 0.3 * 0.85 && s < 0.4 * 1.15);
        }
        free(r.rgb);
    }
    assert_true(n >= 36); /* two boxes nearly always find room */
}

static void test_formats_and_stride(void **state)
{
    (void)state;
    pf_synth_params p = small_params();
    size_t W = p.width, H = p.height;
    render rgb = draw(&p, 42);
    uint8_t *rgba = malloc(W * H * 4), *gray = malloc(W * H);
    pf_synth_truth t;
    assert_int_equal(pf_synth_render(&p, 42, PF_RGBA8, rgba, W * 4, &t), PF_OK);
    assert_memory_equal(&t, &rgb.truth, sizeof t);
    for (size_t i = 0; i < W * H; i++) {
        assert_memory_equal(rgba + i * 4, rgb.rgb + i * 3, 3);
        assert_int_equal(rgba[i * 4 + 3], 255);
    }
    assert_int_equal(pf_synth_render(&p, 42, PF_GRAY8, gray, W, &t), PF_OK);
    for (size_t i = 0; i < W * H; i++) {
        const uint8_t *c = rgb.rgb + i * 3;
        double luma = 0.299 * c[0] + 0.587 * c[1] + 0.114 * c[2];
        assert_true(fabs(gray[i] - luma) <= 0.51);
    }
    /* A wider stride: the padding stays as it was. */
    size_t stride = W * 3 + 13;
    uint8_t *padded = malloc(stride * H);
    memset(padded, 0xab, stride * H);
    assert_int_equal(pf_synth_render(&p, 42, PF_RGB8, padded, stride, &t), PF_OK);
    for (size_t y = 0; y < H; y++) {
        assert_memory_equal(padded + y * stride, rgb.rgb + y * W * 3, W * 3);
        for (size_t x = W * 3; x < stride; x++)
            assert_int_equal(padded[y * stride + x], 0xab);
    }
    free(padded);
    free(rgba);
    free(gray);
    free(rgb.rgb);
}

static void test_bad_arguments(void **state)
{
    (void)state;
    pf_synth_params p = small_params();
    size_t W = p.width, H = p.height;
    uint8_t *buf = malloc(W * H * 3);
    memset(buf, 0x5a, W * H * 3);
    pf_synth_truth t, before;
    memset(&t, 0x77, sizeof t);
    before = t;
    assert_int_equal(pf_synth_render(NULL, 1, PF_RGB8, buf, W * 3, &t), PF_ERR_NULL);
    assert_int_equal(pf_synth_render(&p, 1, PF_RGB8, NULL, W * 3, &t), PF_ERR_NULL);
    assert_int_equal(pf_synth_render(&p, 1, PF_RGB8, buf, W * 3, NULL), PF_ERR_NULL);
    assert_int_equal(pf_synth_render(&p, 1, PF_GRAYF32, buf, W * 3, &t), PF_ERR_FORMAT);
    assert_int_equal(pf_synth_render(&p, 1, PF_RGB8, buf, W * 3 - 1, &t), PF_ERR_SIZE);
    struct {
        const char *what;
        pf_synth_params p;
        enum pf_status expected;
    } cases[20];
    size_t n = 0;
#define CASE(field, value, status)                                                              \
    do {                                                                                        \
        cases[n].what = #field " = " #value;                                                    \
        cases[n].p = small_params();                                                            \
        cases[n].p.field = value;                                                               \
        cases[n++].expected = status;                                                           \
    } while (0)
    CASE(width, 8, PF_ERR_SIZE);
    CASE(height, PF_SYNTH_MAX_SIDE + 1, PF_ERR_SIZE);
    CASE(min_cubes, 0, PF_ERR_ARG);
    CASE(max_cubes, PF_SYNTH_MAX_OBJECTS + 1, PF_ERR_ARG);
    CASE(min_cubes, 4, PF_ERR_ARG); /* above max_cubes 3 */
    CASE(p_empty, NAN, PF_ERR_ARG);
    CASE(p_empty, 0.95, PF_ERR_ARG); /* with p_impossible 0.1, more than 1 */
    CASE(p_impossible, -0.1, PF_ERR_ARG);
    CASE(min_size, 0.7, PF_ERR_ARG); /* above max_size */
    CASE(max_size, INFINITY, PF_ERR_ARG);
    CASE(min_focal, 0.1, PF_ERR_ARG);
    CASE(max_focal, NAN, PF_ERR_ARG);
    CASE(p_cut, 2, PF_ERR_ARG);
    CASE(p_rubik, NAN, PF_ERR_ARG);
    CASE(max_aspect, 0.5, PF_ERR_ARG);
    CASE(effects, 0x200u, PF_ERR_ARG);
#undef CASE
    for (size_t i = 0; i < n; i++) {
        enum pf_status got = pf_synth_render(&cases[i].p, 1, PF_RGB8, buf, W * 3, &t);
        if (got != cases[i].expected)
            fail_msg("%s: expected %d, got %d", cases[i].what, cases[i].expected, got);
    }
    /* Nothing was written by any failed call. */
    assert_memory_equal(&t, &before, sizeof t);
    for (size_t i = 0; i < W * H * 3; i++)
        assert_int_equal(buf[i], 0x5a);
    pf_synth_params_default(NULL);
    free(buf);
}

/* The corners of the parameter space render, and their boxes are still true boxes. */
static void test_extreme_parameters(void **state)
{
    (void)state;
    struct {
        size_t w, h;
        int min_cubes, max_cubes;
        double min_size, max_size, min_focal, max_focal, p_cut, max_aspect;
    } cases[] = {
        {16, 16, 1, 1, 0.05, 0.05, 0.5, 0.5, 0, 1},
        {16, 300, 8, 8, 1.5, 1.5, 0.5, 0.5, 1, 4},
        {300, 16, 8, 8, 0.05, 1.5, 50, 50, 1, 4},
        {400, 300, 8, 8, 0.05, 0.1, 0.5, 50, 0, 4},
        {400, 300, 1, 8, 1, 1.5, 0.5, 1, 0.5, 2},
    };
    for (size_t c = 0; c < sizeof cases / sizeof cases[0]; c++) {
        pf_synth_params p;
        pf_synth_params_default(&p);
        p.width = cases[c].w, p.height = cases[c].h;
        p.min_cubes = cases[c].min_cubes, p.max_cubes = cases[c].max_cubes;
        p.min_size = cases[c].min_size, p.max_size = cases[c].max_size;
        p.min_focal = cases[c].min_focal, p.max_focal = cases[c].max_focal;
        p.p_cut = cases[c].p_cut, p.max_aspect = cases[c].max_aspect;
        p.p_impossible = 0.3;
        for (uint64_t seed = 0; seed < 6; seed++) {
            render r = draw(&p, seed);
            assert_true(r.truth.n_objects <= (size_t)p.max_cubes);
            for (size_t i = 0; i < r.truth.n_objects; i++) {
                const pf_synth_object *o = &r.truth.objects[i];
                check_order(o);
                for (int k = 0; k < 7; k++)
                    assert_true(isfinite(o->corners[k][0]) && isfinite(o->corners[k][1]));
                double outline;
                if (o->is_cube)
                    assert_true(vanishing_defect(o, 1, &outline) < 1e-9 && outline < 1e-9);
            }
            free(r.rgb);
        }
    }
}

/* ---- annotations from a scene ------------------------------------------------------------ */

static void test_annotate(void **state)
{
    (void)state;
    pf_synth_params p = small_params();
    p.p_cut = 1;
    p.p_impossible = 0.4;
    pf_annotations *a;
    assert_int_equal(pf_annotations_new(&a), PF_OK);
    pf_synth_truth truths[12];
    for (uint64_t seed = 0; seed < 12; seed++) {
        render r = draw(&p, seed);
        truths[seed] = r.truth;
        char name[32];
        snprintf(name, sizeof name, "scene_%02u.png", (unsigned)seed);
        assert_int_equal(pf_synth_annotate(&r.truth, name, r.w, r.h, a), PF_OK);
        free(r.rgb);
    }
    assert_int_equal(a->n_images, 12);
    size_t size, written;
    assert_int_equal(pf_annotations_imglab_size(a, 0, &size), PF_OK);
    char *text = malloc(size);
    assert_int_equal(pf_annotations_imglab_buffer(a, 0, text, size, &written), PF_OK);
    pf_annotations *b;
    assert_int_equal(pf_annotations_load_buffer(text, written, &b), PF_OK);
    for (size_t i = 0; i < 12; i++) {
        const pf_image_annotation *im = &b->images[i];
        assert_string_equal(im->kind, pf_synth_kind_name(truths[i].kind));
        assert_int_equal(im->width, 320);
        assert_int_equal(im->n_objects, truths[i].n_objects);
        for (size_t j = 0; j < im->n_objects; j++) {
            const pf_object_annotation *o = &im->objects[j];
            const pf_synth_object *t = &truths[i].objects[j];
            assert_string_equal(o->label, t->is_cube ? "cube" : "impossible");
            assert_int_equal(o->n_parts, 7);
            for (int k = 0; k < 7; k++) {
                assert_int_equal(o->visible[k], t->visible[k]);
                if (t->visible[k])
                    assert_true(o->parts[k][0] == t->corners[k][0] && o->parts[k][1] == t->corners[k][1]);
            }
            assert_memory_equal(o->box, t->box, sizeof o->box);
        }
    }
    assert_int_equal(pf_synth_annotate(NULL, "x", 1, 1, a), PF_ERR_NULL);
    assert_int_equal(pf_synth_annotate(&truths[0], NULL, 1, 1, a), PF_ERR_NULL);
    free(text);
    pf_annotations_free(a);
    pf_annotations_free(b);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_geometry),
        cmocka_unit_test(test_edges_where_truth_says),
        cmocka_unit_test(test_visibility_cut_by_frame),
        cmocka_unit_test(test_visibility_between_boxes),
        cmocka_unit_test(test_deterministic),
        cmocka_unit_test(test_corners_independent_of_appearance),
        cmocka_unit_test(test_scene_kinds),
        cmocka_unit_test(test_sizes_and_counts),
        cmocka_unit_test(test_formats_and_stride),
        cmocka_unit_test(test_bad_arguments),
        cmocka_unit_test(test_extreme_parameters),
        cmocka_unit_test(test_annotate),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
