/*
 * Synthetic scenes of boxes and cubes with their ground truth (see partfit.h).
 *
 * Two random streams drive a scene. The geometry stream decides everything the ground truth
 * depends on (the camera, the boxes, the impossible figures, the occluders) using only
 * arithmetic and sqrt, which IEEE 754 rounds the same everywhere, so corners and visibility
 * flags are identical on every platform. The appearance stream decides the rest (materials,
 * light, background, clutter, shadows, blur, noise, compression) and may use sin, exp and pow.
 *
 * Drawing is painter's order on a linear-light float canvas: background, clutter, shadows, a
 * depth-of-field blur, the objects from far to near, the occluders, then the camera's effects.
 * Every shape is a convex polygon (with rounded corners), an ellipse or a capsule, drawn with
 * anti-aliased coverage from its signed distance; faces and textures are evaluated per pixel
 * through the face's homography, with their own filtering from its Jacobian.
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "internal.h"

#define PI 3.14159265358979323846
#define MAX_VERTS 8
#define MAX_OCCLUDER_SHAPES 8
#define MAX_OCCLUDERS 3
#define MIN_FACE_COS 0.2 /* a visible face is at most ~78 degrees from facing the camera */

/* ---- random numbers: xoshiro256** seeded by splitmix64 ----------------------------------- */

typedef struct rng {
    uint64_t s[4];
} rng;

static uint64_t splitmix64(uint64_t *x)
{
    uint64_t z = (*x += 0x9e3779b97f4a7c15ull);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return z ^ (z >> 31);
}

static void rng_seed(rng *r, uint64_t seed, uint64_t stream)
{
    uint64_t x = seed ^ (stream * 0xd1b54a32d192ed03ull);
    for (int i = 0; i < 4; i++)
        r->s[i] = splitmix64(&x);
}

static uint64_t rotl(uint64_t x, int k)
{
    return (x << k) | (x >> (64 - k));
}

static uint64_t rng_next(rng *r)
{
    uint64_t *s = r->s;
    uint64_t result = rotl(s[1] * 5, 7) * 9, t = s[1] << 17;
    s[2] ^= s[0];
    s[3] ^= s[1];
    s[1] ^= s[2];
    s[0] ^= s[3];
    s[2] ^= t;
    s[3] = rotl(s[3], 45);
    return result;
}

static double rnd(rng *r) /* [0, 1) */
{
    return (double)(rng_next(r) >> 11) * (1.0 / 9007199254740992.0);
}

static double rnd_range(rng *r, double a, double b)
{
    return a + (b - a) * rnd(r);
}

static int rnd_int(rng *r, int n) /* 0 .. n-1 */
{
    return (int)(rnd(r) * n);
}

static bool chance(rng *r, double p)
{
    return rnd(r) < p;
}

/* Roughly normal (Irwin-Hall of four uniforms): no libm, fine for noise. Draws are made one
 * statement at a time everywhere in this file: C leaves the order of function arguments and
 * of an operator's operands open, and compilers differ (the WebAssembly test caught one). */
static double rnd_normal(rng *r)
{
    double sum = rnd(r);
    sum += rnd(r);
    sum += rnd(r);
    sum += rnd(r);
    return (sum - 2.0) * 1.7320508075688772;
}

/* Three draws, in order: in [lo0, hi0), [lo1, hi1), [lo2, hi2). */
static void rnd3(rng *r, double out[3], double lo0, double hi0, double lo1, double hi1, double lo2,
                 double hi2)
{
    out[0] = rnd_range(r, lo0, hi0);
    out[1] = rnd_range(r, lo1, hi1);
    out[2] = rnd_range(r, lo2, hi2);
}

/* A uniform direction in the plane, by rejection (sqrt only). */
static void rnd_dir2(rng *r, double *c, double *s)
{
    for (;;) {
        double x = 2 * rnd(r) - 1, y = 2 * rnd(r) - 1, q = x * x + y * y;
        if (q > 0.01 && q <= 1) {
            double n = sqrt(q);
            *c = x / n;
            *s = y / n;
            return;
        }
    }
}

/* ---- small geometry ---------------------------------------------------------------------- */

typedef struct vec3 {
    double x, y, z;
} vec3;

static vec3 v3(double x, double y, double z)
{
    vec3 v = {x, y, z};
    return v;
}
static vec3 vadd(vec3 a, vec3 b) { return v3(a.x + b.x, a.y + b.y, a.z + b.z); }
static vec3 vsub(vec3 a, vec3 b) { return v3(a.x - b.x, a.y - b.y, a.z - b.z); }
static vec3 vscale(vec3 a, double k) { return v3(a.x * k, a.y * k, a.z * k); }
static double vdot(vec3 a, vec3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
static vec3 vnorm(vec3 a)
{
    double n = sqrt(vdot(a, a));
    return n > 0 ? vscale(a, 1 / n) : a;
}

static vec3 vcross(vec3 a, vec3 b)
{
    return v3(a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x);
}

static double clampd(double v, double lo, double hi) /* NaN gives lo */
{
    return v > lo ? (v < hi ? v : hi) : lo;
}

static double cross2(const double a[2], const double b[2], const double c[2])
{
    return (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]);
}

static double dist2(const double a[2], const double b[2])
{
    return sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]));
}

/* Is the polygon strictly convex, with every turn the same way? */
static bool convex(const double (*p)[2], int n)
{
    double sign = 0;
    for (int i = 0; i < n; i++) {
        double c = cross2(p[i], p[(i + 1) % n], p[(i + 2) % n]);
        if (c == 0 || (sign != 0 && (c > 0) != (sign > 0)))
            return false;
        sign = c;
    }
    return true;
}

typedef struct camera {
    double f, cx, cy;
} camera;

static void project(const camera *c, vec3 p, double out[2])
{
    out[0] = c->cx + c->f * p.x / p.z;
    out[1] = c->cy + c->f * p.y / p.z;
}

/* ---- shapes: signed distance and anti-aliased filling ------------------------------------ */

enum shape_kind { SHAPE_POLYGON, SHAPE_ELLIPSE, SHAPE_CAPSULE };

typedef struct shape {
    enum shape_kind kind;
    int n;
    double p[MAX_VERTS][2]; /* polygon (inset by radius), or the capsule's two ends */
    double nx[MAX_VERTS], ny[MAX_VERTS], off[MAX_VERTS]; /* outward edge normals, offsets */
    double radius; /* polygon: corner rounding; capsule: half width */
    double ex, ey, ea, eb, ec, es; /* ellipse: centre, semi-axes, rotation cos and sin */
    double x0, y0, x1, y1;         /* bounds */
} shape;

static void polygon_edges(shape *s)
{
    double cx = 0, cy = 0;
    for (int i = 0; i < s->n; i++)
        cx += s->p[i][0] / s->n, cy += s->p[i][1] / s->n;
    for (int i = 0; i < s->n; i++) {
        const double *a = s->p[i], *b = s->p[(i + 1) % s->n];
        double dx = b[0] - a[0], dy = b[1] - a[1], len = sqrt(dx * dx + dy * dy);
        double nx = dy / len, ny = -dx / len;
        if (nx * (cx - a[0]) + ny * (cy - a[1]) > 0)
            nx = -nx, ny = -ny;
        s->nx[i] = nx;
        s->ny[i] = ny;
        s->off[i] = nx * a[0] + ny * a[1];
    }
}

/* A convex polygon with corners rounded by radius (capped so the polygon survives). False if
 * it is degenerate. */
static bool shape_polygon(shape *s, const double (*pts)[2], int n, double radius)
{
    if (n < 3 || n > MAX_VERTS || !convex(pts, n))
        return false;
    memset(s, 0, sizeof *s);
    s->kind = SHAPE_POLYGON;
    s->n = n;
    double min_edge = INFINITY;
    for (int i = 0; i < n; i++) {
        s->p[i][0] = pts[i][0];
        s->p[i][1] = pts[i][1];
        double e = dist2(pts[i], pts[(i + 1) % n]);
        min_edge = e < min_edge ? e : min_edge;
    }
    if (min_edge < 1e-6)
        return false;
    polygon_edges(s);
    s->x0 = s->y0 = INFINITY;
    s->x1 = s->y1 = -INFINITY;
    for (int i = 0; i < n; i++) {
        s->x0 = fmin(s->x0, pts[i][0]), s->x1 = fmax(s->x1, pts[i][0]);
        s->y0 = fmin(s->y0, pts[i][1]), s->y1 = fmax(s->y1, pts[i][1]);
    }
    radius = fmin(radius, 0.3 * min_edge);
    if (radius > 0) {
        /* Move every edge in by radius; the new corners are where neighbouring edges meet. */
        double q[MAX_VERTS][2];
        for (int i = 0; i < n; i++) {
            int h = (i + n - 1) % n;
            double a1 = s->nx[h], b1 = s->ny[h], c1 = s->off[h] - radius;
            double a2 = s->nx[i], b2 = s->ny[i], c2 = s->off[i] - radius;
            double det = a1 * b2 - a2 * b1;
            if (fabs(det) < 1e-9)
                return false;
            q[i][0] = (c1 * b2 - c2 * b1) / det;
            q[i][1] = (a1 * c2 - a2 * c1) / det;
        }
        if (!convex((const double(*)[2])q, n))
            return true; /* too small to round: keep it sharp */
        for (int i = 0; i < n; i++)
            s->p[i][0] = q[i][0], s->p[i][1] = q[i][1];
        polygon_edges(s);
        s->radius = radius;
    }
    return true;
}

static void shape_ellipse(shape *s, double x, double y, double a, double b, double c, double sn)
{
    memset(s, 0, sizeof *s);
    s->kind = SHAPE_ELLIPSE;
    s->ex = x, s->ey = y, s->ea = a, s->eb = b, s->ec = c, s->es = sn;
    double r = a > b ? a : b;
    s->x0 = x - r, s->x1 = x + r, s->y0 = y - r, s->y1 = y + r;
}

static void shape_capsule(shape *s, double x0, double y0, double x1, double y1, double half)
{
    memset(s, 0, sizeof *s);
    s->kind = SHAPE_CAPSULE;
    s->n = 2;
    s->p[0][0] = x0, s->p[0][1] = y0, s->p[1][0] = x1, s->p[1][1] = y1;
    s->radius = half;
    s->x0 = fmin(x0, x1) - half, s->x1 = fmax(x0, x1) + half;
    s->y0 = fmin(y0, y1) - half, s->y1 = fmax(y0, y1) + half;
}

static double segment_distance(const double a[2], const double b[2], double x, double y)
{
    double dx = b[0] - a[0], dy = b[1] - a[1], px = x - a[0], py = y - a[1];
    double len2 = dx * dx + dy * dy;
    double t = len2 > 0 ? clampd((px * dx + py * dy) / len2, 0, 1) : 0;
    double ex = px - t * dx, ey = py - t * dy;
    return sqrt(ex * ex + ey * ey);
}

/* Signed distance from (x, y) to the shape's boundary, negative inside (the ellipse's is a
 * first-order estimate; its sign is exact). */
static double shape_sd(const shape *s, double x, double y)
{
    if (s->kind == SHAPE_CAPSULE)
        return segment_distance(s->p[0], s->p[1], x, y) - s->radius;
    if (s->kind == SHAPE_ELLIPSE) {
        double dx = x - s->ex, dy = y - s->ey;
        double lx = (dx * s->ec + dy * s->es) / s->ea, ly = (-dx * s->es + dy * s->ec) / s->eb;
        double k = sqrt(lx * lx + ly * ly);
        if (k < 1e-9)
            return -fmin(s->ea, s->eb);
        double gx = lx / s->ea, gy = ly / s->eb, g = sqrt(gx * gx + gy * gy) / k;
        return (k - 1) / g;
    }
    double worst = -INFINITY;
    for (int i = 0; i < s->n; i++) {
        double d = s->nx[i] * x + s->ny[i] * y - s->off[i];
        worst = d > worst ? d : worst;
    }
    if (worst > 0) { /* outside: the distance to the nearest edge segment */
        double best = INFINITY;
        for (int i = 0; i < s->n; i++)
            if (s->nx[i] * x + s->ny[i] * y - s->off[i] > 0) {
                double d = segment_distance(s->p[i], s->p[(i + 1) % s->n], x, y);
                best = d < best ? d : best;
            }
        worst = best;
    }
    return worst - s->radius;
}

typedef struct canvas {
    size_t w, h;
    float *rgb; /* linear light, 3 floats a pixel */
} canvas;

typedef void (*shader_fn)(const void *ctx, double x, double y, float rgb[3]);

/* Paints the shape with the shader's colours: coverage rises from 0 to 1 over soft pixels
 * across the boundary (1 for anti-aliasing, more for soft shadows). */
static void fill_shape(canvas *cv, const shape *s, double soft, float opacity, shader_fn shade,
                       const void *ctx)
{
    double pad = soft + s->radius + 1;
    double fx0 = floor(s->x0 - pad), fx1 = ceil(s->x1 + pad);
    double fy0 = floor(s->y0 - pad), fy1 = ceil(s->y1 + pad);
    if (fx1 < 0 || fy1 < 0 || fx0 > (double)cv->w - 1 || fy0 > (double)cv->h - 1)
        return;
    size_t x0 = fx0 < 0 ? 0 : (size_t)fx0, y0 = fy0 < 0 ? 0 : (size_t)fy0;
    size_t x1 = fx1 > (double)cv->w - 1 ? cv->w - 1 : (size_t)fx1;
    size_t y1 = fy1 > (double)cv->h - 1 ? cv->h - 1 : (size_t)fy1;
    for (size_t y = y0; y <= y1; y++) {
        float *row = cv->rgb + y * cv->w * 3;
        for (size_t x = x0; x <= x1; x++) {
            double a = 0.5 - shape_sd(s, (double)x, (double)y) / soft;
            if (a <= 0)
                continue;
            float alpha = (float)(a > 1 ? 1 : a) * opacity, col[3];
            shade(ctx, (double)x, (double)y, col);
            float *px = row + x * 3;
            for (int c = 0; c < 3; c++)
                px[c] += alpha * (col[c] - px[c]);
        }
    }
}

static void shade_solid(const void *ctx, double x, double y, float rgb[3])
{
    (void)x, (void)y;
    memcpy(rgb, ctx, 3 * sizeof(float));
}

/* ---- noise and materials ----------------------------------------------------------------- */

static uint32_t hash3(int32_t x, int32_t y, uint32_t seed)
{
    uint32_t h = (uint32_t)x * 0x8da6b343u ^ (uint32_t)y * 0xd8163841u ^ seed * 0xcb1ab31fu;
    h ^= h >> 15;
    h *= 0x2c1b3c6du;
    h ^= h >> 12;
    h *= 0x297a2d39u;
    h ^= h >> 15;
    return h;
}

static double hash01(int32_t x, int32_t y, uint32_t seed)
{
    return (hash3(x, y, seed) >> 8) * (1.0 / 16777216.0);
}

static double value_noise(double x, double y, uint32_t seed)
{
    double fx = floor(x), fy = floor(y);
    int32_t ix = (int32_t)fx, iy = (int32_t)fy;
    double tx = x - fx, ty = y - fy;
    tx = tx * tx * (3 - 2 * tx);
    ty = ty * ty * (3 - 2 * ty);
    double a = hash01(ix, iy, seed), b = hash01(ix + 1, iy, seed);
    double c = hash01(ix, iy + 1, seed), d = hash01(ix + 1, iy + 1, seed);
    return a + (b - a) * tx + (c - a) * ty + (a - b - c + d) * tx * ty;
}

/* Fractal noise in [0, 1]; octaves finer than the pixel footprint (in the same units) fade to
 * their mean, which is what filtering them would give. */
static double fbm(double x, double y, uint32_t seed, int octaves, double footprint)
{
    double sum = 0, norm = 0, amp = 1, freq = 1;
    for (int o = 0; o < octaves; o++) {
        double fade = clampd(2 - 2 * freq * footprint, 0, 1);
        sum += amp * (fade * value_noise(x * freq, y * freq, seed + (uint32_t)o * 101u) +
                      (1 - fade) * 0.5);
        norm += amp;
        amp *= 0.5;
        freq *= 2.03;
    }
    return sum / norm;
}

static double smoothstep(double a, double b, double x)
{
    double t = clampd((x - a) / (b - a), 0, 1);
    return t * t * (3 - 2 * t);
}

static void mix3(float out[3], const float a[3], const float b[3], double t)
{
    for (int c = 0; c < 3; c++)
        out[c] = (float)(a[c] + (b[c] - a[c]) * t);
}

enum material_kind {
    MAT_FLAT,
    MAT_NOISE,
    MAT_WOOD,
    MAT_PLAID,
    MAT_TILES,
    MAT_STRIPES,
    MAT_CHECKER,
    MAT_CARDBOARD,
    MAT_PRINT,
    MAT_GRADIENT,
    MAT_STICKERS,
    MAT_KINDS
};

#define MAX_GRID 5

typedef struct material {
    enum material_kind kind;
    float c0[3], c1[3], c2[3]; /* linear RGB */
    double scale;              /* feature size, in texture units (about pixels) */
    double dc, ds;             /* orientation */
    double contrast;
    double gloss, shininess;
    uint32_t seed;
    /* stickers, in face coordinates (u, v in [0, 1]) */
    int grid;
    double gap, round;
    float cells[MAX_GRID * MAX_GRID][3];
    int logo; /* the centre sticker carries a disc */
    float sticker_gloss;
} material;

/* The texture footprint: texture units a pixel, from J = d(s,t)/d(x,y). */
static double footprint(const double J[4])
{
    double a = J[0] * J[0] + J[2] * J[2], b = J[1] * J[1] + J[3] * J[3];
    return sqrt(a > b ? a : b);
}

/* A band of half-width hw around every multiple of period, anti-aliased: 1 on it, 0 off it. */
static double band(double a, double period, double hw, double fp)
{
    double m = a / period - floor(a / period);
    double d = fmin(m, 1 - m) * period;
    return clampd((hw - d) / (fp + 1e-9) + 0.5, 0, 1) * clampd(1.5 - fp / (2 * period), 0, 1) +
           (1 - clampd(1.5 - fp / (2 * period), 0, 1)) * clampd(2 * hw / period, 0, 1);
}

/* Print: lines of "words" made of "letters", fading to grey when too fine to resolve. */
static double print_ink(double s, double t, double line, uint32_t seed, double fp)
{
    double row = floor(t / line), local = t / line - row;
    if (hash01((int32_t)row, 7, seed) < 0.25)
        return 0; /* a blank line */
    double in_row = smoothstep(0.15, 0.15 + fp / line, local) *
                    (1 - smoothstep(0.7 - fp / line, 0.7, local));
    double letter = line * 0.55;
    double word = floor(s / (letter * 5.3) + hash01((int32_t)row, 3, seed) * 10);
    double in_word = hash01((int32_t)word, (int32_t)row, seed) < 0.8 ? 1 : 0;
    double lpos = s / letter - floor(s / letter);
    double glyph = hash01((int32_t)floor(s / letter), (int32_t)row, seed + 5) < 0.85 ? 1 : 0;
    double ink = in_row * in_word * glyph * (lpos > 0.12 && lpos < 0.82 ? 1 : 0);
    double fade = clampd(2 - 2 * fp / (letter * 0.4), 0, 1);
    return fade * ink + (1 - fade) * 0.35 * in_row;
}

static void material_eval(const material *m, double s, double t, const double J[4], float out[3])
{
    double fp = footprint(J);
    double a = s * m->dc + t * m->ds, b = -s * m->ds + t * m->dc;
    switch (m->kind) {
    case MAT_FLAT: {
        if (m->contrast == 0) {
            memcpy(out, m->c0, 3 * sizeof(float));
            return;
        }
        double n = fbm(s / (m->scale * 8), t / (m->scale * 8), m->seed, 3, fp / (m->scale * 8));
        for (int c = 0; c < 3; c++)
            out[c] = (float)(m->c0[c] * (1 + m->contrast * 0.3 * (n - 0.5)));
        return;
    }
    case MAT_NOISE: {
        double n = fbm(s / m->scale, t / m->scale, m->seed, 5, fp / m->scale);
        mix3(out, m->c0, m->c1, clampd(0.5 + (n - 0.5) * 2.2 * m->contrast, 0, 1));
        return;
    }
    case MAT_WOOD: {
        double plank_w = m->scale * 7;
        double plank = floor(b / plank_w);
        double warp = 3 * fbm(a / (m->scale * 25), b / (m->scale * 3) + plank * 13.1, m->seed, 3,
                              fp / (m->scale * 3));
        double rings = 0.5 + 0.5 * sin(2 * PI * (b / (m->scale * 1.3) + warp));
        double fade = clampd(2 - 2 * fp / (m->scale * 1.3), 0, 1);
        rings = fade * rings * rings + (1 - fade) * 0.4;
        double fine = fbm(a / (m->scale * 6), b / (m->scale * 0.4), m->seed + 9, 3,
                          fp / (m->scale * 0.4));
        double tint = 0.85 + 0.3 * hash01((int32_t)plank, 1, m->seed);
        float base[3];
        mix3(base, m->c0, m->c1, clampd(0.55 * rings + 0.45 * fine, 0, 1));
        double seam = band(b, plank_w, 0.6, fp) * m->contrast;
        for (int c = 0; c < 3; c++)
            out[c] = (float)(base[c] * tint * (1 - 0.6 * seam));
        return;
    }
    case MAT_PLAID: {
        double p = m->scale * 6;
        double wide = fmax(band(a, p, m->scale * 0.9, fp), band(b, p, m->scale * 0.9, fp));
        double thin = fmax(band(a + p / 2, p, m->scale * 0.15, fp),
                           band(b + p / 2, p, m->scale * 0.15, fp));
        double n = fbm(s / 3, t / 3, m->seed, 2, fp / 3);
        float base[3];
        mix3(base, m->c0, m->c1, wide * m->contrast);
        mix3(out, base, m->c2, thin * 0.8 * m->contrast);
        for (int c = 0; c < 3; c++)
            out[c] *= (float)(0.9 + 0.2 * n);
        return;
    }
    case MAT_TILES: {
        double size = m->scale * 8;
        double grout = fmax(band(a, size, m->scale * 0.25, fp), band(b, size, m->scale * 0.25, fp));
        double v = hash01((int32_t)floor(a / size), (int32_t)floor(b / size), m->seed);
        double n = fbm(s / m->scale, t / m->scale, m->seed + 3, 3, fp / m->scale);
        float tile[3];
        for (int c = 0; c < 3; c++)
            tile[c] = (float)(m->c0[c] * (0.9 + 0.15 * v + 0.1 * (n - 0.5)));
        mix3(out, tile, m->c1, grout * m->contrast);
        return;
    }
    case MAT_STRIPES: {
        double v = 0.5 + 0.5 * sin(2 * PI * a / m->scale / 2);
        double fade = clampd(2 - 2 * fp / (m->scale * 0.7), 0, 1);
        v = fade * smoothstep(0.35, 0.65, v) + (1 - fade) * 0.5;
        mix3(out, m->c0, m->c1, v * m->contrast);
        return;
    }
    case MAT_CHECKER: {
        double sa = sin(PI * a / (m->scale * 3)), sb = sin(PI * b / (m->scale * 3));
        double v = clampd(0.5 + 0.5 * sa * sb * m->scale * 3 / (PI * (fp + 1e-9)), 0, 1);
        mix3(out, m->c0, m->c1, v * m->contrast);
        return;
    }
    case MAT_CARDBOARD: {
        double k = m->scale * 0.7;
        double n = fbm(s / k, t / k, m->seed, 4, fp / k);
        double corrugation = band(a, m->scale * 1.2, m->scale * 0.2, fp) * 0.08;
        for (int c = 0; c < 3; c++)
            out[c] = (float)(m->c0[c] * (0.88 + 0.25 * n - corrugation));
        double tape = band(b, m->scale * 40, m->scale * 3 * m->contrast, fp); /* tape strips */
        if (tape > 0)
            mix3(out, out, m->c2, tape * 0.7);
        return;
    }
    case MAT_PRINT: {
        double ink = print_ink(a, b, m->scale * 2.2, m->seed, fp);
        double n = fbm(s / m->scale, t / m->scale, m->seed + 1, 2, fp / m->scale);
        float paper[3];
        for (int c = 0; c < 3; c++)
            paper[c] = (float)(m->c0[c] * (0.95 + 0.1 * n));
        mix3(out, paper, m->c1, ink * m->contrast);
        return;
    }
    case MAT_GRADIENT: {
        double g = clampd(0.5 + a / (m->scale * 200), 0, 1);
        double n = fbm(s / (m->scale * 10), t / (m->scale * 10), m->seed, 3, fp / (m->scale * 10));
        mix3(out, m->c0, m->c1, g);
        for (int c = 0; c < 3; c++)
            out[c] *= (float)(1 + m->contrast * 0.25 * (n - 0.5));
        return;
    }
    case MAT_STICKERS: /* handled by the face shader: it needs face coordinates */
    case MAT_KINDS:
        break;
    }
    memcpy(out, m->c0, 3 * sizeof(float));
}

/* The sticker grid at face coordinates (u, v): the albedo, and how much of it is sticker (for
 * the gloss). Distances are turned into pixels through the Jacobian J = d(u,v)/d(x,y). */
static double stickers_eval(const material *m, double u, double v, const double J[4], float out[3])
{
    int N = m->grid;
    double cu = clampd(u, 0, 0.999999) * N, cv = clampd(v, 0, 0.999999) * N;
    int iu = (int)cu, iv = (int)cv;
    double qx = cu - iu - 0.5, qy = cv - iv - 0.5;
    double half = 0.5 - m->gap / 2, r = m->round;
    double dx = fabs(qx) - (half - r), dy = fabs(qy) - (half - r);
    double ox = dx > 0 ? dx : 0, oy = dy > 0 ? dy : 0;
    double sd = sqrt(ox * ox + oy * oy) + fmin(fmax(dx, dy), 0) - r; /* cell units */
    double gx, gy;                                                  /* its gradient */
    if (dx > 0 && dy > 0) {
        double l = sqrt(dx * dx + dy * dy);
        gx = dx / l, gy = dy / l;
    } else if (dx > dy) {
        gx = 1, gy = 0;
    } else {
        gx = 0, gy = 1;
    }
    gx = qx < 0 ? -gx : gx;
    gy = qy < 0 ? -gy : gy;
    /* d(sd)/d(pixel) = J^T grad, in face units (a cell is 1/N of the face). */
    double px = (gx * J[0] + gy * J[2]) * N, py = (gx * J[1] + gy * J[3]) * N;
    double per_px = sqrt(px * px + py * py) + 1e-12;
    double cover = clampd(0.5 - sd / per_px, 0, 1);
    const float *colour = m->cells[iv * N + iu];
    float sticker[3];
    double n = value_noise(u * 40, v * 40, m->seed);
    for (int c = 0; c < 3; c++)
        sticker[c] = (float)(colour[c] * (0.94 + 0.12 * n));
    if (m->logo && iu == N / 2 && iv == N / 2 && (N & 1)) {
        double rd = sqrt(qx * qx + qy * qy) - 0.28;
        double logo = clampd(0.5 - rd / per_px, 0, 1);
        mix3(sticker, sticker, m->c2, logo);
    }
    mix3(out, m->c0, sticker, cover);
    return cover;
}

/* ---- light and faces --------------------------------------------------------------------- */

typedef struct light {
    vec3 dir;          /* towards the light */
    vec3 up;           /* towards the sky */
    double diffuse, ambient, sky;
    float colour[3];
} light;

static void shade(const light *L, const float albedo[3], vec3 n, vec3 view, double gloss,
                  double shininess, float out[3])
{
    double d = vdot(n, L->dir);
    double irr = L->ambient + L->sky * (0.5 + 0.5 * vdot(n, L->up)) + L->diffuse * (d > 0 ? d : 0);
    double spec = 0;
    if (gloss > 0 && d > 0) {
        double hn = vdot(n, vnorm(vadd(L->dir, view)));
        spec = hn > 0 ? gloss * L->diffuse * pow(hn, shininess) : 0;
    }
    for (int c = 0; c < 3; c++)
        out[c] = (float)((albedo[c] * irr + spec) * L->colour[c]);
}

/* A quad face mapped from the unit square: (0,0) -> q0, (1,0) -> q1, (1,1) -> q2, (0,1) -> q3. */
typedef struct face {
    double Hinv[9];            /* image -> (u, v), projective */
    double len_u, len_v;       /* edge lengths in pixels (texture units) */
    vec3 origin, eu, ev;       /* 3D point of (u, v): origin + u eu + v ev */
    int has_3d;
    vec3 normal, adj[4];       /* neighbours' normals across u = 0, u = 1, v = 0, v = 1 */
    double bevel_u, bevel_v;   /* rounded-edge width in u and v units (0: sharp) */
    const material *mat;
    const light *L;
} face;

/* The homography taking the unit square to the quad (Heckbert's construction). */
static bool square_to_quad(const double q[4][2], double H[9])
{
    double x0 = q[0][0], y0 = q[0][1], x1 = q[1][0], y1 = q[1][1];
    double x2 = q[2][0], y2 = q[2][1], x3 = q[3][0], y3 = q[3][1];
    double sx = x0 - x1 + x2 - x3, sy = y0 - y1 + y2 - y3;
    double dx1 = x1 - x2, dx2 = x3 - x2, dy1 = y1 - y2, dy2 = y3 - y2;
    double den = dx1 * dy2 - dx2 * dy1;
    if (fabs(den) < 1e-12)
        return false;
    double g = (sx * dy2 - dx2 * sy) / den, h = (dx1 * sy - sx * dy1) / den;
    H[0] = x1 - x0 + g * x1, H[1] = x3 - x0 + h * x3, H[2] = x0;
    H[3] = y1 - y0 + g * y1, H[4] = y3 - y0 + h * y3, H[5] = y0;
    H[6] = g, H[7] = h, H[8] = 1;
    return true;
}

static bool invert3(const double m[9], double out[9])
{
    double a = m[4] * m[8] - m[5] * m[7], b = m[5] * m[6] - m[3] * m[8];
    double c = m[3] * m[7] - m[4] * m[6];
    double det = m[0] * a + m[1] * b + m[2] * c;
    if (fabs(det) < 1e-15)
        return false;
    double k = 1 / det;
    out[0] = a * k;
    out[1] = (m[2] * m[7] - m[1] * m[8]) * k;
    out[2] = (m[1] * m[5] - m[2] * m[4]) * k;
    out[3] = b * k;
    out[4] = (m[0] * m[8] - m[2] * m[6]) * k;
    out[5] = (m[2] * m[3] - m[0] * m[5]) * k;
    out[6] = c * k;
    out[7] = (m[1] * m[6] - m[0] * m[7]) * k;
    out[8] = (m[0] * m[4] - m[1] * m[3]) * k;
    return true;
}

/* (u, v) of pixel (x, y) and the Jacobian d(u,v)/d(x,y). */
static void face_uv(const double *Hi, double x, double y, double *u, double *v, double J[4])
{
    double w = Hi[6] * x + Hi[7] * y + Hi[8];
    *u = (Hi[0] * x + Hi[1] * y + Hi[2]) / w;
    *v = (Hi[3] * x + Hi[4] * y + Hi[5]) / w;
    J[0] = (Hi[0] - *u * Hi[6]) / w, J[1] = (Hi[1] - *u * Hi[7]) / w;
    J[2] = (Hi[3] - *v * Hi[6]) / w, J[3] = (Hi[4] - *v * Hi[7]) / w;
}

static void shade_face(const void *ctx, double x, double y, float rgb[3])
{
    const face *f = ctx;
    double u, v, J[4];
    face_uv(f->Hinv, x, y, &u, &v, J);
    u = clampd(u, 0, 1);
    v = clampd(v, 0, 1);
    float albedo[3];
    double gloss = f->mat->gloss, shininess = f->mat->shininess;
    if (f->mat->kind == MAT_STICKERS) {
        double cover = stickers_eval(f->mat, u, v, J, albedo);
        gloss += cover * (f->mat->sticker_gloss - gloss);
    } else {
        double Jt[4] = {J[0] * f->len_u, J[1] * f->len_u, J[2] * f->len_v, J[3] * f->len_v};
        material_eval(f->mat, u * f->len_u, v * f->len_v, Jt, albedo);
    }
    /* Rounded edges: near an edge the normal turns towards the neighbour's, to halfway. */
    vec3 n = f->normal;
    if (f->bevel_u > 0) {
        double d[4] = {u / f->bevel_u, (1 - u) / f->bevel_u, v / f->bevel_v, (1 - v) / f->bevel_v};
        for (int e = 0; e < 4; e++)
            if (d[e] < 1) {
                double t = (1 - d[e]) * (1 - d[e]);
                n = vadd(n, vscale(f->adj[e], t));
            }
        n = vnorm(n);
    }
    vec3 view = v3(0, 0, -1);
    if (f->has_3d)
        view = vnorm(vscale(vadd(f->origin, vadd(vscale(f->eu, u), vscale(f->ev, v))), -1));
    shade(f->L, albedo, n, view, gloss, shininess, rgb);
}

/* ---- the boxes: geometry ----------------------------------------------------------------- */

typedef struct box3 {
    vec3 centre, axis[3];
    double half[3];
    int sign[3];          /* the visible face of each axis */
    int odd_axis[3];      /* corners 1, 3, 5 lie from the front vertex along these axes */
    vec3 corner3[7];      /* truth order */
    double corner2[7][2]; /* projected */
} box3;

static vec3 box_vertex(const box3 *b, const int s[3])
{
    vec3 p = b->centre;
    for (int i = 0; i < 3; i++)
        p = vadd(p, vscale(b->axis[i], s[i] * b->half[i]));
    return p;
}

/* The rotation of a unit quaternion, by rejection from the 4-ball (uniform, sqrt only). */
static void random_rotation(rng *r, vec3 axis[3])
{
    double w, x, y, z, q;
    do {
        w = 2 * rnd(r) - 1, x = 2 * rnd(r) - 1, y = 2 * rnd(r) - 1, z = 2 * rnd(r) - 1;
        q = w * w + x * x + y * y + z * z;
    } while (q > 1 || q < 1e-4);
    q = 1 / sqrt(q);
    w *= q, x *= q, y *= q, z *= q;
    axis[0] = v3(1 - 2 * (y * y + z * z), 2 * (x * y + w * z), 2 * (x * z - w * y));
    axis[1] = v3(2 * (x * y - w * z), 1 - 2 * (x * x + z * z), 2 * (y * z + w * x));
    axis[2] = v3(2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y));
}

/* A direction in space, uniform, by rejection from the ball (sqrt only). */
static vec3 rnd_dir3(rng *r)
{
    for (;;) {
        double d[3];
        rnd3(r, d, -1, 1, -1, 1, -1, 1);
        vec3 v = v3(d[0], d[1], d[2]);
        double q = vdot(v, v);
        if (q > 1e-4 && q <= 1)
            return vscale(v, 1 / sqrt(q));
    }
}

/* A box resting on a surface the camera looks down at, as most photographed boxes do: one
 * axis along the surface's normal (tipped a little), turned about it at random. In camera
 * coordinates (y down, z forward) the normal points up and back towards the camera. */
static void resting_rotation(rng *r, vec3 axis[3])
{
    double lean = rnd_range(r, -0.3, 0.3), down = rnd_range(r, 0.3, 3);
    vec3 up = vnorm(v3(lean, -1, -down));
    vec3 tip = rnd_dir3(r);
    double tip_size = rnd_range(r, 0, 0.12);
    up = vnorm(vadd(up, vscale(tip, tip_size)));
    vec3 g = rnd_dir3(r);
    vec3 e0 = vsub(g, vscale(up, vdot(g, up)));
    while (vdot(e0, e0) < 1e-6) { /* g along up: try another */
        g = rnd_dir3(r);
        e0 = vsub(g, vscale(up, vdot(g, up)));
    }
    e0 = vnorm(e0);
    int k = rnd_int(r, 3); /* which of the box's axes stands up */
    axis[k] = up;
    axis[(k + 1) % 3] = e0;
    axis[(k + 2) % 3] = vcross(up, e0);
}

/* The 7 corners in truth order, if the view is generic: three faces each at least
 * MIN_FACE_COS towards the camera, everything in front of it. */
static bool box_corners(box3 *b, const camera *cam)
{
    for (int i = 0; i < 3; i++) {
        vec3 n = b->axis[i];
        vec3 fc = vadd(b->centre, vscale(n, b->half[i]));
        double c = -vdot(n, fc) / sqrt(vdot(fc, fc));
        if (c >= MIN_FACE_COS) {
            b->sign[i] = 1;
            continue;
        }
        fc = vsub(b->centre, vscale(n, b->half[i]));
        c = vdot(n, fc) / sqrt(vdot(fc, fc));
        if (c < MIN_FACE_COS)
            return false;
        b->sign[i] = -1;
    }
    double hd = sqrt(b->half[0] * b->half[0] + b->half[1] * b->half[1] + b->half[2] * b->half[2]);
    if (b->centre.z - hd < 0.05 * b->centre.z) /* all of it well in front of the camera */
        return false;
    vec3 front = box_vertex(b, b->sign), nb[3];
    double f2[2], n2[3][2];
    project(cam, front, f2);
    for (int i = 0; i < 3; i++) {
        int s[3] = {b->sign[0], b->sign[1], b->sign[2]};
        s[i] = -s[i];
        nb[i] = box_vertex(b, s);
        project(cam, nb[i], n2[i]);
    }
    /* Corner 1: the topmost neighbour; then counter-clockwise on screen, which with y down is
     * a negative cross product. */
    int a = 0;
    for (int i = 1; i < 3; i++)
        if (n2[i][1] < n2[a][1] || (n2[i][1] == n2[a][1] && n2[i][0] < n2[a][0]))
            a = i;
    int o1 = (a + 1) % 3, o2 = (a + 2) % 3;
    int bb = cross2(f2, n2[a], n2[o1]) < 0 ? o1 : o2, c = 3 - a - bb;
    int order[3] = {a, bb, c};
    b->corner3[0] = front;
    for (int k = 0; k < 3; k++) {
        int i = order[k], j = order[(k + 1) % 3];
        int s[3] = {b->sign[0], b->sign[1], b->sign[2]};
        s[i] = -s[i];
        s[j] = -s[j];
        b->corner3[1 + 2 * k] = nb[i];
        b->corner3[2 + 2 * k] = box_vertex(b, s);
        b->odd_axis[k] = i;
    }
    for (int k = 0; k < 7; k++)
        project(cam, b->corner3[k], b->corner2[k]);
    return convex((const double(*)[2])b->corner2 + 1, 6);
}

static double corners_size(const double p[7][2])
{
    double best = 0;
    for (int i = 0; i < 7; i++)
        for (int j = i + 1; j < 7; j++) {
            double d = dist2(p[i], p[j]);
            best = d > best ? d : best;
        }
    return best;
}

/* Where a ray from the camera through pixel (x, y) enters the box, as a distance factor along
 * the ray; INFINITY if it misses. */
static double ray_enter(const box3 *b, const camera *cam, double x, double y)
{
    vec3 d = v3((x - cam->cx) / cam->f, (y - cam->cy) / cam->f, 1);
    double t0 = -INFINITY, t1 = INFINITY;
    for (int i = 0; i < 3; i++) {
        double o = -vdot(b->centre, b->axis[i]), dd = vdot(d, b->axis[i]);
        if (fabs(dd) < 1e-12) {
            if (fabs(o) > b->half[i])
                return INFINITY;
            continue;
        }
        double ta = (-b->half[i] - o) / dd, tb = (b->half[i] - o) / dd;
        if (ta > tb) {
            double t = ta;
            ta = tb, tb = t;
        }
        t0 = ta > t0 ? ta : t0;
        t1 = tb < t1 ? tb : t1;
    }
    return t0 <= t1 && t1 > 0 ? t0 : INFINITY;
}

/* ---- impossible figures ------------------------------------------------------------------ */

/* The normalised line through two homogeneous points. */
static void line_of(const double p[3], const double q[3], double l[3])
{
    l[0] = p[1] * q[2] - p[2] * q[1];
    l[1] = p[2] * q[0] - p[0] * q[2];
    l[2] = p[0] * q[1] - p[1] * q[0];
    double n = sqrt(l[0] * l[0] + l[1] * l[1] + l[2] * l[2]);
    if (n > 0)
        l[0] /= n, l[1] /= n, l[2] /= n;
}

static double det3(const double a[3], const double b[3], const double c[3])
{
    return a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0]) +
           a[2] * (b[0] * c[1] - b[1] * c[0]);
}

/* How far a figure's edges are from meeting in vanishing points, in one reading of it: odd
 * tells whether corners 1, 3, 5 (odd = 1) or 2, 4, 6 (odd = 0) end the front vertex's edges.
 * Points are in units of the figure's size about its centre; lines as unit 3-vectors, whose
 * determinant is 0 exactly when three lines meet (maybe at infinity). *full measures the
 * figure (the worst of its three edge directions), *outline the outline alone (the lines from
 * its vanishing points through corners 1, 3, 5 must meet, at the front vertex). */
static void impossibility(const double pts[7][2], int odd, double *full_out, double *outline_out)
{
    double c[2] = {0, 0}, size = corners_size(pts), h[7][3];
    for (int i = 0; i < 7; i++)
        c[0] += pts[i][0] / 7, c[1] += pts[i][1] / 7;
    for (int i = 0; i < 7; i++)
        h[i][0] = (pts[i][0] - c[0]) / size, h[i][1] = (pts[i][1] - c[1]) / size, h[i][2] = 1;
    /* Outline indices 1..6 relabelled so that a, b, c = the edge ends. */
    int o[7];
    o[0] = 0;
    for (int k = 0; k < 6; k++)
        o[1 + k] = 1 + (k + 1 - odd + 6) % 6;
    /* Direction classes: edges F-O1, O3-O2, O5-O6 (a); F-O3, O1-O2, O5-O4 (b);
     * F-O5, O3-O4, O1-O6 (c). */
    static const int cls[3][3][2] = {{{0, 1}, {3, 2}, {5, 6}}, {{0, 3}, {1, 2}, {5, 4}},
                                     {{0, 5}, {3, 4}, {1, 6}}};
    double full = 0, outline;
    for (int k = 0; k < 3; k++) {
        double l[3][3];
        for (int e = 0; e < 3; e++)
            line_of(h[o[cls[k][e][0]]], h[o[cls[k][e][1]]], l[e]);
        full = fmax(full, fabs(det3(l[0], l[1], l[2])));
    }
    /* The outline's vanishing points, and the lines from them through O1, O3, O5. */
    double through[3][3];
    for (int k = 0; k < 3; k++) {
        double l1[3], l2[3], vp[3];
        line_of(h[o[cls[k][1][0]]], h[o[cls[k][1][1]]], l1);
        line_of(h[o[cls[k][2][0]]], h[o[cls[k][2][1]]], l2);
        line_of(l1, l2, vp); /* the meet of two lines is their cross product too */
        line_of(h[o[cls[k][0][1]]], vp, through[k]);
    }
    outline = fabs(det3(through[0], through[1], through[2]));
    *full_out = full;
    *outline_out = outline;
}

/* Clearly no box: both measures, in both readings, beyond what a true box's picture gives with
 * its corners off by 3% of its size (the 99th percentiles, measured on this renderer's boxes:
 * full 0.31, outline 0.07). */
static bool impossible_enough(const double pts[7][2])
{
    for (int odd = 0; odd < 2; odd++) {
        double full, outline;
        impossibility(pts, odd, &full, &outline);
        if (full < 0.35 || outline < 0.1)
            return false;
    }
    return true;
}

/* ---- parameters -------------------------------------------------------------------------- */

void pf_synth_params_default(pf_synth_params *p)
{
    if (!p)
        return;
    p->width = 640;
    p->height = 480;
    p->min_cubes = 1;
    p->max_cubes = 3;
    p->p_empty = 0.1;
    p->p_impossible = 0.1;
    p->min_size = 0.15;
    p->max_size = 0.6;
    p->min_focal = 0.9;
    p->max_focal = 6;
    p->p_cut = 0.15;
    p->p_rubik = 0.6;
    p->max_aspect = 2.5;
    p->effects = PF_SYNTH_ALL;
}

static bool in_range(double v, double lo, double hi)
{
    return v >= lo && v <= hi; /* false for NaN */
}

static enum pf_status check_params(const pf_synth_params *p)
{
    if (p->width < 16 || p->height < 16 || p->width > PF_SYNTH_MAX_SIDE ||
        p->height > PF_SYNTH_MAX_SIDE)
        return PF_ERR_SIZE;
    if (p->min_cubes < 1 || p->max_cubes > PF_SYNTH_MAX_OBJECTS || p->min_cubes > p->max_cubes ||
        !in_range(p->p_empty, 0, 1) || !in_range(p->p_impossible, 0, 1) ||
        !(p->p_empty + p->p_impossible <= 1) || !in_range(p->min_size, 0.05, 1.5) ||
        !in_range(p->max_size, p->min_size, 1.5) || !in_range(p->min_focal, 0.5, 50) ||
        !in_range(p->max_focal, p->min_focal, 50) || !in_range(p->p_cut, 0, 1) ||
        !in_range(p->p_rubik, 0, 1) || !in_range(p->max_aspect, 1, 4) ||
        (p->effects & ~PF_SYNTH_ALL) != 0)
        return PF_ERR_ARG;
    return PF_OK;
}

/* ---- the scene's geometry (the geometry stream only) ------------------------------------- */

typedef struct object {
    box3 box;          /* a box; for a figure, the box it was bent from (for its normals) */
    int is_cube, rubik;
    double p[7][2];    /* corners in truth order */
    shape outline;     /* unrounded, for what it hides */
} object;

typedef struct occluder {
    int kind; /* 0 hand, 1 pen, 2 blob */
    int n;
    shape parts[MAX_OCCLUDER_SHAPES];
} occluder;

typedef struct scene {
    const pf_synth_params *params;
    camera cam;
    enum pf_synth_kind kind;
    int n_objects, n_occluders;
    object obj[PF_SYNTH_MAX_OBJECTS];
    int order[PF_SYNTH_MAX_OBJECTS]; /* drawing order, far to near */
    occluder occ[MAX_OCCLUDERS];
} scene;

static double box_radius(const box3 *b)
{
    return sqrt(b->half[0] * b->half[0] + b->half[1] * b->half[1] + b->half[2] * b->half[2]);
}

/* Places one box of the given size (fraction of the shorter side); false if no place works. */
static bool place_box(scene *sc, rng *r, object *o)
{
    const pf_synth_params *p = sc->params;
    double W = (double)p->width, H = (double)p->height, side = W < H ? W : H;
    double target = rnd_range(r, p->min_size, p->max_size) * side;
    o->rubik = chance(r, p->p_rubik);
    box3 *b = &o->box;
    b->half[0] = b->half[1] = b->half[2] = 1;
    if (!o->rubik && chance(r, 0.6)) {
        b->half[1] = rnd_range(r, 1, p->max_aspect);
        b->half[2] = rnd_range(r, 1, p->max_aspect);
        if (chance(r, 0.5))
            b->half[1] = 1 / b->half[1];
        double m = b->half[1] < b->half[2] ? b->half[1] : b->half[2];
        m = m < 1 ? m : 1;
        double M = b->half[1] > b->half[2] ? b->half[1] : b->half[2];
        M = M > 1 ? M : 1;
        if (M / m > p->max_aspect) /* keep within the ratio */
            b->half[1] = b->half[2] = 1;
    }
    bool cut = chance(r, p->p_cut), resting = chance(r, 0.55);
    for (int attempt = 0; attempt < 40; attempt++) {
        double x, y;
        if (cut) {
            int edge = rnd_int(r, 4);
            double along = rnd(r), across = rnd_range(r, -0.3, 0.3) * target;
            x = edge == 0 ? across : edge == 1 ? W - 1 - across : along * (W - 1);
            y = edge == 2 ? across : edge == 3 ? H - 1 - across : along * (H - 1);
        } else {
            x = rnd_range(r, 0.3 * target, W - 1 - 0.3 * target);
            y = rnd_range(r, 0.3 * target, H - 1 - 0.3 * target);
        }
        double z = sc->cam.f * 2 * box_radius(b) / target * 0.75;
        if (resting)
            resting_rotation(r, b->axis);
        else
            random_rotation(r, b->axis);
        b->centre = v3((x - sc->cam.cx) * z / sc->cam.f, (y - sc->cam.cy) * z / sc->cam.f, z);
        if (!box_corners(b, &sc->cam))
            continue;
        z *= corners_size(b->corner2) / target; /* to the size asked for */
        b->centre = v3((x - sc->cam.cx) * z / sc->cam.f, (y - sc->cam.cy) * z / sc->cam.f, z);
        if (!box_corners(b, &sc->cam))
            continue;
        /* Solid boxes do not overlap: keep their bounding spheres apart. */
        bool clear = true;
        for (int i = 0; i < sc->n_objects; i++) {
            vec3 d = vsub(sc->obj[i].box.centre, b->centre);
            if (sqrt(vdot(d, d)) < box_radius(b) + box_radius(&sc->obj[i].box))
                clear = false;
        }
        if (!clear)
            continue;
        o->is_cube = 1;
        memcpy(o->p, b->corner2, sizeof o->p);
        return true;
    }
    return false;
}

/* Bends a box's picture until no box fits it (see impossibility()); false if it will not. */
static bool bend_figure(rng *r, object *o)
{
    double size = corners_size(o->box.corner2);
    /* Random bends mostly leave a picture some other box could make: many tries are needed
     * (a few percent pass), each a few hundred operations. */
    for (int attempt = 0; attempt < 3000; attempt++) {
        double q[7][2];
        memcpy(q, o->box.corner2, sizeof q);
        int moves = 2 + rnd_int(r, 3);
        for (int m = 0; m < moves; m++) {
            int k = rnd_int(r, 7);
            double c, s, len = rnd_range(r, 0.1, 0.3) * size;
            rnd_dir2(r, &c, &s);
            q[k][0] += c * len;
            q[k][1] += s * len;
        }
        /* Still a drawable figure: convex outline, front vertex inside, convex faces. */
        if (!convex((const double(*)[2])q + 1, 6) || cross2(q[1], q[2], q[3]) >= 0)
            continue;
        bool ok = true;
        for (int k = 0; k < 6 && ok; k++)
            ok = cross2(q[1 + k], q[1 + (k + 1) % 6], q[0]) < -1e-3 * size * size;
        for (int f = 0; f < 3 && ok; f++) {
            double quad[4][2];
            int idx[4] = {0, 1 + 2 * f, 2 + 2 * f, 1 + (2 * f + 2) % 6};
            for (int k = 0; k < 4; k++)
                quad[k][0] = q[idx[k]][0], quad[k][1] = q[idx[k]][1];
            ok = convex((const double(*)[2])quad, 4);
        }
        if (!ok || !impossible_enough((const double(*)[2])q))
            continue;
        /* Corner 1 is again the topmost of 1, 3, 5: turn the labels by two if need be. */
        int top = 0;
        for (int k = 1; k < 3; k++)
            if (q[1 + 2 * k][1] < q[1 + 2 * top][1] ||
                (q[1 + 2 * k][1] == q[1 + 2 * top][1] && q[1 + 2 * k][0] < q[1 + 2 * top][0]))
                top = k;
        o->p[0][0] = q[0][0], o->p[0][1] = q[0][1];
        for (int k = 0; k < 6; k++)
            memcpy(o->p[1 + k], q[1 + (k + 2 * top) % 6], sizeof o->p[0]);
        o->is_cube = 0;
        return true;
    }
    return false;
}

static void make_occluder(scene *sc, rng *r, occluder *oc)
{
    double W = (double)sc->params->width, H = (double)sc->params->height;
    double side = W < H ? W : H;
    double x = rnd(r) * W, y = rnd(r) * H;
    /* Most occluders sit over a box, as hands holding cubes do. */
    if (sc->n_objects > 0 && chance(r, 0.75)) {
        const object *o = &sc->obj[rnd_int(r, sc->n_objects)];
        int k = 1 + rnd_int(r, 6);
        double t = rnd_range(r, 0.2, 0.9);
        x = o->p[0][0] + (o->p[k][0] - o->p[0][0]) * (1 + t * 0.6);
        y = o->p[0][1] + (o->p[k][1] - o->p[0][1]) * (1 + t * 0.6);
    }
    double c, s;
    rnd_dir2(r, &c, &s);
    oc->kind = rnd_int(r, 3);
    oc->n = 0;
    if (oc->kind == 0) { /* a hand: palm and fingers, pointing along (c, s) */
        double palm = rnd_range(r, 0.1, 0.22) * side;
        double px = x - c * palm * 1.2, py = y - s * palm * 1.2;
        shape_ellipse(&oc->parts[oc->n++], px, py, palm, palm * 0.8, c, s);
        int fingers = 2 + rnd_int(r, 3);
        for (int i = 0; i < fingers; i++) {
            double off = (i - (fingers - 1) / 2.0) * palm * 0.42;
            double len = palm * rnd_range(r, 0.9, 1.5), wid = palm * 0.17;
            double bx = px + c * palm * 0.6 - s * off, by = py + s * palm * 0.6 + c * off;
            double bend = rnd_range(r, -0.3, 0.3);
            double dx = c - s * bend, dy = s + c * bend, dn = sqrt(dx * dx + dy * dy);
            shape_capsule(&oc->parts[oc->n++], bx, by, bx + dx / dn * len, by + dy / dn * len, wid);
        }
        double tx = px - s * palm * 0.9, ty = py + c * palm * 0.9;
        shape_capsule(&oc->parts[oc->n++], tx, ty, tx + (c - s) * palm * 0.7,
                      ty + (s + c) * palm * 0.7, palm * 0.2);
    } else if (oc->kind == 1) { /* a pen or a stick */
        double len = rnd_range(r, 0.3, 0.9) * side, wid = rnd_range(r, 0.008, 0.03) * side;
        shape_capsule(&oc->parts[oc->n++], x - c * len / 2, y - s * len / 2, x + c * len / 2,
                      y + s * len / 2, wid);
    } else { /* a blob: a rounded polygon */
        double rad = rnd_range(r, 0.06, 0.2) * side, pts[6][2];
        int n = 5 + rnd_int(r, 2);
        /* a regular polygon stretched, its corners from rotating (c, s) by 2 pi / n */
        double rc = 1, rs = 0, stepc = n == 5 ? 0.30901699437494745 : 0.5,
               steps = n == 5 ? 0.9510565162951535 : 0.8660254037844386;
        double stretch = rnd_range(r, 0.5, 1);
        for (int k = 0; k < n; k++) {
            double lx = rc * rad, ly = rs * rad * stretch;
            pts[k][0] = x + lx * c - ly * s;
            pts[k][1] = y + lx * s + ly * c;
            double nc = rc * stepc - rs * steps, ns = rc * steps + rs * stepc;
            rc = nc, rs = ns;
        }
        if (!shape_polygon(&oc->parts[oc->n], (const double(*)[2])pts, n, rad * 0.3))
            return;
        oc->n++;
    }
}

/* Is a > b, that is does a hide b where their outlines overlap? Decided by a ray through a
 * point of the overlap; false if they do not overlap (or are figures, which are flat). */
static bool in_front(const scene *sc, const object *a, const object *b)
{
    double best = INFINITY, at[2] = {0, 0};
    /* the point of a 17 x 17 grid over the common bounds deepest inside both outlines */
    const shape *sa = &a->outline, *sb = &b->outline;
    double x0 = fmax(sa->x0, sb->x0), x1 = fmin(sa->x1, sb->x1);
    double y0 = fmax(sa->y0, sb->y0), y1 = fmin(sa->y1, sb->y1);
    if (x0 >= x1 || y0 >= y1 || !a->is_cube || !b->is_cube)
        return false;
    for (int i = 0; i <= 16; i++)
        for (int j = 0; j <= 16; j++) {
            double x = x0 + (x1 - x0) * i / 16, y = y0 + (y1 - y0) * j / 16;
            double d = fmax(shape_sd(sa, x, y), shape_sd(sb, x, y));
            if (d < best)
                best = d, at[0] = x, at[1] = y;
        }
    if (best >= 0)
        return false;
    return ray_enter(&a->box, &sc->cam, at[0], at[1]) < ray_enter(&b->box, &sc->cam, at[0], at[1]);
}

static void build_geometry(scene *sc, uint64_t seed)
{
    const pf_synth_params *p = sc->params;
    rng r;
    rng_seed(&r, seed, 1);
    double side = (double)(p->width < p->height ? p->width : p->height);
    sc->cam.f = rnd_range(&r, p->min_focal, p->max_focal) * side;
    sc->cam.cx = ((double)p->width - 1) / 2;
    sc->cam.cy = ((double)p->height - 1) / 2;
    double k = rnd(&r);
    sc->kind = k < p->p_empty ? PF_SYNTH_EMPTY
             : k < p->p_empty + p->p_impossible ? PF_SYNTH_IMPOSSIBLE : PF_SYNTH_CUBE;
    int want = 0;
    if (sc->kind == PF_SYNTH_CUBE)
        want = p->min_cubes + rnd_int(&r, p->max_cubes - p->min_cubes + 1);
    else if (sc->kind == PF_SYNTH_IMPOSSIBLE)
        want = 1 + rnd_int(&r, 2);
    sc->n_objects = 0;
    for (int i = 0; i < want; i++) {
        object *o = &sc->obj[sc->n_objects];
        memset(o, 0, sizeof *o);
        if (!place_box(sc, &r, o))
            continue;
        if (sc->kind == PF_SYNTH_IMPOSSIBLE && !bend_figure(&r, o))
            continue;
        if (!shape_polygon(&o->outline, (const double(*)[2])o->p + 1, 6, 0))
            continue;
        sc->n_objects++;
    }
    /* Far to near by centre depth, then by what hides what where outlines overlap. */
    int n = sc->n_objects;
    for (int i = 0; i < n; i++)
        sc->order[i] = i;
    for (int i = 1; i < n; i++)
        for (int j = i; j > 0; j--) {
            int t = sc->order[j];
            if (sc->obj[t].box.centre.z <= sc->obj[sc->order[j - 1]].box.centre.z)
                break;
            sc->order[j] = sc->order[j - 1], sc->order[j - 1] = t;
        }
    for (int pass = 0; pass < n * n; pass++) {
        bool changed = false;
        for (int i = 0; i < n && !changed; i++)
            for (int j = i + 1; j < n && !changed; j++)
                if (in_front(sc, &sc->obj[sc->order[i]], &sc->obj[sc->order[j]])) {
                    int t = sc->order[i]; /* i must come after j */
                    memmove(sc->order + i, sc->order + i + 1, (size_t)(j - i) * sizeof(int));
                    sc->order[j] = t;
                    changed = true;
                }
        if (!changed)
            break;
    }
    sc->n_occluders = 0;
    if (p->effects & PF_SYNTH_OCCLUDERS) {
        int count = chance(&r, 0.4) ? 1 + rnd_int(&r, MAX_OCCLUDERS) : 0;
        for (int i = 0; i < count; i++) {
            make_occluder(sc, &r, &sc->occ[sc->n_occluders]);
            if (sc->occ[sc->n_occluders].n > 0)
                sc->n_occluders++;
        }
    }
}

static void fill_truth(const scene *sc, pf_synth_truth *t)
{
    memset(t, 0, sizeof *t);
    t->kind = sc->kind;
    t->n_objects = (size_t)sc->n_objects;
    double W = (double)sc->params->width, H = (double)sc->params->height;
    for (int rank = 0; rank < sc->n_objects; rank++) {
        int i = sc->order[rank];
        const object *o = &sc->obj[i];
        pf_synth_object *out = &t->objects[i];
        out->is_cube = o->is_cube;
        memcpy(out->corners, o->p, sizeof out->corners);
        out->size = corners_size(o->p);
        double x0 = INFINITY, y0 = INFINITY, x1 = -INFINITY, y1 = -INFINITY;
        for (int k = 0; k < 7; k++) {
            double x = o->p[k][0], y = o->p[k][1];
            bool vis = x >= 0 && x <= W - 1 && y >= 0 && y <= H - 1;
            for (int later = rank + 1; later < sc->n_objects && vis; later++)
                vis = shape_sd(&sc->obj[sc->order[later]].outline, x, y) >= 0;
            for (int c = 0; c < sc->n_occluders && vis; c++)
                for (int s = 0; s < sc->occ[c].n && vis; s++)
                    vis = shape_sd(&sc->occ[c].parts[s], x, y) >= 0;
            out->visible[k] = vis;
            x0 = fmin(x0, x), x1 = fmax(x1, x), y0 = fmin(y0, y), y1 = fmax(y1, y);
        }
        x0 = clampd(x0, 0, W - 1), x1 = clampd(x1, 0, W - 1);
        y0 = clampd(y0, 0, H - 1), y1 = clampd(y1, 0, H - 1);
        out->box[0] = x0, out->box[1] = y0, out->box[2] = x1 - x0, out->box[3] = y1 - y0;
    }
}

/* ---- appearance: colours and materials (the appearance stream) --------------------------- */

static float to_linear(double srgb)
{
    return (float)pow(clampd(srgb, 0, 1), 2.2);
}

static void colour_rgb(float out[3], double r, double g, double b)
{
    out[0] = to_linear(r), out[1] = to_linear(g), out[2] = to_linear(b);
}

/* A colour in sRGB from hue (0..1), saturation and value. */
static void colour_hsv(float out[3], double h, double s, double v)
{
    h = (h - floor(h)) * 6;
    int i = (int)h;
    double f = h - i, p = v * (1 - s), q = v * (1 - s * f), t = v * (1 - s * (1 - f));
    double rgb[6][3] = {{v, t, p}, {q, v, p}, {p, v, t}, {p, q, v}, {t, p, v}, {v, p, q}};
    colour_rgb(out, rgb[i % 6][0], rgb[i % 6][1], rgb[i % 6][2]);
}

/* A colour from hue, saturation and value ranges, drawn in that order. */
static void hsv_between(rng *r, float out[3], double h0, double h1, double s0, double s1, double v0,
                        double v1)
{
    double hsv[3];
    rnd3(r, hsv, h0, h1, s0, s1, v0, v1);
    colour_hsv(out, hsv[0], hsv[1], hsv[2]);
}

static void rgb_between(rng *r, float out[3], double r0, double r1, double g0, double g1, double b0,
                        double b1)
{
    double rgb[3];
    rnd3(r, rgb, r0, r1, g0, g1, b0, b1);
    colour_rgb(out, rgb[0], rgb[1], rgb[2]);
}

static void random_colour(rng *r, float out[3], double min_v, double max_v, double max_s)
{
    hsv_between(r, out, 0, 1, 0, max_s, min_v, max_v);
}

/* What rooms are made of: mostly whites, greys, beiges and browns, now and then a colour. */
static void room_colour(rng *r, float out[3])
{
    double k = rnd(r), warm = rnd_range(r, 0.05, 0.15);
    if (k < 0.35)
        hsv_between(r, out, warm, warm, 0, 0.12, 0.7, 0.97); /* white, cream */
    else if (k < 0.55)
        hsv_between(r, out, 0, 1, 0, 0.08, 0.25, 0.7); /* grey */
    else if (k < 0.75)
        hsv_between(r, out, warm, warm, 0.2, 0.55, 0.3, 0.85); /* beige, brown */
    else if (k < 0.88)
        hsv_between(r, out, 0, 1, 0, 0.2, 0.05, 0.25); /* dark */
    else
        hsv_between(r, out, 0, 1, 0.3, 0.8, 0.3, 0.9); /* a colour */
}

static void wood_colours(rng *r, material *m)
{
    double hue = rnd_range(r, 0.06, 0.11), v = rnd_range(r, 0.45, 0.9);
    colour_hsv(m->c0, hue, rnd_range(r, 0.3, 0.6), v);
    double v1 = v * rnd_range(r, 0.55, 0.8);
    hsv_between(r, m->c1, hue - 0.01, hue - 0.01, 0.45, 0.75, v1, v1);
}

static void random_material(rng *r, material *m, bool textured, bool background)
{
    memset(m, 0, sizeof *m);
    m->seed = (uint32_t)rng_next(r);
    rnd_dir2(r, &m->dc, &m->ds);
    m->scale = rnd_range(r, 2, 9);
    m->contrast = rnd_range(r, 0.4, 1);
    m->gloss = rnd_range(r, 0, 0.12);
    m->shininess = rnd_range(r, 8, 40);
    if (background) {
        room_colour(r, m->c0);
        room_colour(r, m->c1);
    } else {
        random_colour(r, m->c0, 0.25, 0.95, 0.8);
        random_colour(r, m->c1, 0.1, 0.95, 0.8);
    }
    random_colour(r, m->c2, 0.05, 0.5, 0.5);
    if (!textured) {
        m->kind = MAT_FLAT;
        m->contrast = 0;
        return;
    }
    double k = rnd(r);
    if (background) {
        m->kind = k < 0.25 ? MAT_WOOD : k < 0.38 ? MAT_PLAID : k < 0.5 ? MAT_TILES
                : k < 0.68 ? MAT_GRADIENT : k < 0.82 ? MAT_NOISE : k < 0.88 ? MAT_STRIPES
                : k < 0.92 ? MAT_CHECKER : k < 0.96 ? MAT_PRINT : MAT_FLAT;
    } else {
        m->kind = k < 0.3 ? MAT_FLAT : k < 0.45 ? MAT_CARDBOARD : k < 0.6 ? MAT_WOOD
                : k < 0.75 ? MAT_PRINT : k < 0.88 ? MAT_NOISE
                : k < 0.94 ? MAT_STRIPES : MAT_CHECKER;
    }
    switch (m->kind) {
    case MAT_NOISE: /* carpet, concrete, stone: not television snow */
        m->scale = rnd_range(r, background ? 3 : 2, 14);
        m->contrast = rnd_range(r, 0.2, 0.7);
        break;
    case MAT_WOOD:
        wood_colours(r, m);
        break;
    case MAT_PLAID:
        rgb_between(r, m->c0, 0.45, 0.65, 0.45, 0.65, 0.45, 0.7);
        colour_rgb(m->c1, 0.85, 0.85, 0.85);
        m->scale = rnd_range(r, 5, 14);
        break;
    case MAT_TILES:
        rgb_between(r, m->c0, 0.7, 0.95, 0.7, 0.95, 0.7, 0.95);
        rgb_between(r, m->c1, 0.3, 0.6, 0.3, 0.6, 0.3, 0.6);
        m->scale = rnd_range(r, 4, 16);
        break;
    case MAT_CARDBOARD:
        hsv_between(r, m->c0, 0.07, 0.1, 0.35, 0.55, 0.55, 0.8);
        colour_rgb(m->c2, 0.75, 0.6, 0.4);
        m->contrast = chance(r, 0.4) ? rnd_range(r, 0.5, 1.5) : 0;
        break;
    case MAT_PRINT:
        if (chance(r, 0.6))
            colour_rgb(m->c0, 0.92, 0.92, 0.9);
        random_colour(r, m->c1, 0.05, 0.5, 0.9);
        m->scale = rnd_range(r, 2, 6);
        break;
    case MAT_GRADIENT:
        room_colour(r, m->c0);
        memcpy(m->c1, m->c0, sizeof m->c1);
        for (int c = 0; c < 3; c++)
            m->c1[c] *= (float)rnd_range(r, 0.4, 1);
        m->scale = rnd_range(r, 1, 4);
        break;
    default:
        break;
    }
}

static void rubik_material(rng *r, material *m, int grid_choice)
{
    /* The six classic colours in sRGB, each cube's a little different. */
    static const double palette[6][3] = {{0.93, 0.93, 0.92}, {1.0, 0.83, 0.0}, {0.78, 0.04, 0.08},
                                         {1.0, 0.42, 0.0},   {0.0, 0.27, 0.75}, {0.0, 0.62, 0.27}};
    memset(m, 0, sizeof *m);
    m->kind = MAT_STICKERS;
    m->seed = (uint32_t)rng_next(r);
    m->grid = grid_choice;
    m->gap = rnd_range(r, 0.06, 0.18);
    m->round = rnd_range(r, 0.04, 0.2);
    m->gloss = rnd_range(r, 0.05, 0.2);
    m->sticker_gloss = (float)rnd_range(r, 0.15, 0.6);
    m->shininess = rnd_range(r, 15, 60);
    double body = rnd(r);
    if (body < 0.75)
        colour_rgb(m->c0, 0.05, 0.05, 0.06);
    else if (body < 0.9)
        colour_rgb(m->c0, 0.85, 0.85, 0.85);
    else
        colour_rgb(m->c0, 0.3, 0.3, 0.32);
    colour_rgb(m->c2, 0.8, 0.8, 0.8);
    m->logo = chance(r, 0.4);
    bool solved = chance(r, 0.5);
    int face_colour = rnd_int(r, 6);
    for (int i = 0; i < m->grid * m->grid; i++) {
        int c = solved ? face_colour : rnd_int(r, 6);
        double jitter = rnd_range(r, 0.9, 1.05);
        colour_rgb(m->cells[i], palette[c][0] * jitter, palette[c][1] * jitter,
                   palette[c][2] * jitter);
    }
}

/* ---- appearance: drawing ----------------------------------------------------------------- */

typedef struct bg_shader {
    material mat;
    double H[9]; /* pixel -> texture coordinates (a perspective floor), or identity */
    const light *L;
    double shade_a, shade_b, shade_c; /* a light falloff across the image */
} bg_shader;

static void shade_background(const void *ctx, double x, double y, float rgb[3])
{
    const bg_shader *b = ctx;
    double s, t, J[4];
    face_uv(b->H, x, y, &s, &t, J);
    material_eval(&b->mat, s, t, J, rgb);
    double k = clampd(b->shade_a * x + b->shade_b * y + b->shade_c, 0.15, 2);
    for (int c = 0; c < 3; c++)
        rgb[c] *= (float)k;
}

static void identity_h(double H[9])
{
    memset(H, 0, 9 * sizeof(double));
    H[0] = H[4] = H[8] = 1;
}

/* A random perspective floor: texture coordinates of a plane seen at an angle. */
static void floor_h(rng *r, double W, double Hh, double out[9])
{
    double q[4][2], s = rnd_range(r, 0.6, 2.5);
    double tilt = rnd_range(r, 0, 0.6);
    q[0][0] = -W * tilt, q[0][1] = 0;
    q[1][0] = W * (1 + tilt), q[1][1] = 0;
    q[2][0] = W, q[2][1] = Hh;
    q[3][0] = 0, q[3][1] = Hh;
    double Hm[9], Hi[9];
    if (!square_to_quad((const double(*)[2])q, Hm) || !invert3(Hm, Hi)) {
        identity_h(out);
        return;
    }
    /* unit square -> texture units of about W * s pixels */
    for (int i = 0; i < 6; i++)
        Hi[i] *= W * s;
    memcpy(out, Hi, sizeof Hi);
}

static void draw_background(canvas *cv, rng *r, const light *L, bool textured)
{
    double W = (double)cv->w, H = (double)cv->h;
    bg_shader b;
    double full[4][2] = {{-2, -2}, {W + 1, -2}, {W + 1, H + 1}, {-2, H + 1}};
    shape all;
    shape_polygon(&all, (const double(*)[2])full, 4, 0);
    int regions = chance(r, 0.5) ? 2 : 1;
    for (int reg = 0; reg < regions; reg++) {
        random_material(r, &b.mat, textured, true);
        b.L = L;
        if (chance(r, 0.4))
            floor_h(r, W, H, b.H);
        else
            identity_h(b.H);
        double c, s;
        rnd_dir2(r, &c, &s);
        double fall = rnd_range(r, 0, 0.6) / (W > H ? W : H);
        b.shade_a = c * fall, b.shade_b = s * fall;
        b.shade_c = rnd_range(r, 0.6, 1.1) - b.shade_a * W / 2 - b.shade_b * H / 2;
        if (reg == 0) {
            fill_shape(cv, &all, 1, 1, shade_background, &b);
        } else {
            /* A second surface (a table on a floor, a wall behind): a half-plane. */
            double px = rnd(r) * W, py = rnd(r) * H, big = 4 * (W + H), q[4][2];
            rnd_dir2(r, &c, &s);
            q[0][0] = px - s * big, q[0][1] = py + c * big;
            q[1][0] = px + s * big, q[1][1] = py - c * big;
            q[2][0] = q[1][0] + c * big, q[2][1] = q[1][1] + s * big;
            q[3][0] = q[0][0] + c * big, q[3][1] = q[0][1] + s * big;
            shape half;
            if (shape_polygon(&half, (const double(*)[2])q, 4, 0))
                fill_shape(cv, &half, rnd_range(r, 1, 3), 1, shade_background, &b);
        }
    }
}

typedef struct flat_shader {
    material mat;
    double ox, oy;   /* texture origin */
    double gain_x, gain_y, gain_c; /* a shading gradient */
} flat_shader;

static void shade_flat(const void *ctx, double x, double y, float rgb[3])
{
    const flat_shader *f = ctx;
    double J[4] = {1, 0, 0, 1};
    material_eval(&f->mat, x - f->ox, y - f->oy, J, rgb);
    double k = clampd(f->gain_c + f->gain_x * (x - f->ox) + f->gain_y * (y - f->oy), 0.05, 2);
    for (int c = 0; c < 3; c++)
        rgb[c] *= (float)k;
}

static void random_flat(rng *r, flat_shader *f, bool textured, double x, double y, double size)
{
    random_material(r, &f->mat, textured && chance(r, 0.6), false);
    f->ox = x, f->oy = y;
    double c, s;
    rnd_dir2(r, &c, &s);
    double g = rnd_range(r, 0, 0.5) / (size + 1);
    f->gain_x = c * g, f->gain_y = s * g;
    f->gain_c = rnd_range(r, 0.5, 1.1);
}

static void draw_shape_shadow(canvas *cv, rng *r, const shape *s, const light *L, double size);

/* One piece of clutter: shapes that are not cubes but share their edges and corners. */
static void draw_clutter_item(canvas *cv, rng *r, const light *L, bool textured, bool shadows)
{
    double W = (double)cv->w, H = (double)cv->h, side = W < H ? W : H;
    double x = rnd_range(r, -0.1, 1.1) * W, y = rnd_range(r, -0.1, 1.1) * H;
    double u = rnd(r), size = side * (0.04 + 0.3 * u * u);
    double c, s;
    rnd_dir2(r, &c, &s);
    flat_shader f;
    random_flat(r, &f, textured, x, y, size);
    if (chance(r, 0.75)) /* mostly the colours of rooms, sometimes a product's */
        room_colour(r, f.mat.c0), room_colour(r, f.mat.c1);
    shape sh;
    double k = rnd(r);
    if (k < 0.15) { /* a convex polygon */
        int n = 3 + rnd_int(r, 4);
        double pts[MAX_VERTS][2], a = rnd(r) * 2 * PI, squash = rnd_range(r, 0.4, 1);
        for (int i = 0; i < n; i++) {
            a += 2 * PI / n * rnd_range(r, 0.7, 1.3);
            double lx = cos(a) * size, ly = sin(a) * size * squash;
            pts[i][0] = x + lx * c - ly * s, pts[i][1] = y + lx * s + ly * c;
        }
        if (!shape_polygon(&sh, (const double(*)[2])pts, n, chance(r, 0.3) ? size * 0.05 : 0))
            return;
    } else if (k < 0.23) { /* a hexagon that is not a cube: no front vertex, no inner edges */
        double pts[6][2], squash = rnd_range(r, 0.6, 1);
        for (int i = 0; i < 6; i++) {
            double a = PI / 3 * i, lx = cos(a) * size, ly = sin(a) * size * squash;
            pts[i][0] = x + lx * c - ly * s, pts[i][1] = y + lx * s + ly * c;
        }
        if (!shape_polygon(&sh, (const double(*)[2])pts, 6, chance(r, 0.3) ? size * 0.04 : 0))
            return;
        if (chance(r, 0.3)) { /* a ring inside: still no cube */
            if (shadows)
                draw_shape_shadow(cv, r, &sh, L, size);
            fill_shape(cv, &sh, 1, 1, shade_flat, &f);
            for (int i = 0; i < 6; i++)
                pts[i][0] = x + (pts[i][0] - x) * 0.6, pts[i][1] = y + (pts[i][1] - y) * 0.6;
            shape inner;
            random_flat(r, &f, textured, x, y, size);
            if (shape_polygon(&inner, (const double(*)[2])pts, 6, 0))
                fill_shape(cv, &inner, 1, 1, shade_flat, &f);
            return;
        }
    } else if (k < 0.33) { /* a plate, a mug, a lid: an ellipse with a rim */
        double squash = rnd_range(r, 0.3, 1);
        shape_ellipse(&sh, x, y, size, size * squash, c, s);
        if (shadows)
            draw_shape_shadow(cv, r, &sh, L, size);
        fill_shape(cv, &sh, 1, 1, shade_flat, &f);
        shape inner;
        double t = rnd_range(r, 0.6, 0.9);
        shape_ellipse(&inner, x + s * size * 0.05, y - c * size * 0.05, size * t,
                      size * squash * t, c, s);
        f.gain_c *= rnd_range(r, 0.6, 1.2);
        fill_shape(cv, &inner, 1, 1, shade_flat, &f);
        return;
    } else if (k < 0.41) { /* a cable or an edge: a few straight pieces */
        double wid = rnd_range(r, 0.5, 3.5), len = rnd_range(r, 0.1, 0.5) * side;
        int pieces = 1 + rnd_int(r, 4);
        float col[3];
        room_colour(r, col);
        for (int i = 0; i < pieces; i++) {
            double nx = x + c * len, ny = y + s * len;
            shape_capsule(&sh, x, y, nx, ny, wid);
            fill_shape(cv, &sh, 1, 1, shade_solid, col);
            x = nx, y = ny;
            double turn = rnd_range(r, -0.5, 0.5);
            double t = c * 0.9 - s * turn, u2 = s * 0.9 + c * turn, n = sqrt(t * t + u2 * u2);
            c = t / n, s = u2 / n;
        }
        return;
    } else if (k < 0.65) { /* a box showing one or two faces (seen level, or face on) */
        double h = size * rnd_range(r, 0.5, 1.5), wl = size * rnd_range(r, 0.3, 1.2);
        double wr = chance(r, 0.4) ? 0 : size * rnd_range(r, 0.3, 1.2);
        double sl = rnd_range(r, -0.25, 0.25), sr = rnd_range(r, -0.25, 0.25);
        /* in the box's frame: the near vertical edge from (0, -h/2) to (0, h/2) */
        double local[2][4][2] = {
            {{0, -h / 2}, {0, h / 2}, {-wl, h / 2 - sl * wl}, {-wl, -h / 2 + sl * wl * 0.7}},
            {{0, -h / 2}, {wr, -h / 2 + sr * wr * 0.7}, {wr, h / 2 - sr * wr}, {0, h / 2}}};
        double rc = 1, rs = rnd_range(r, -0.3, 0.3), rn = sqrt(rc * rc + rs * rs); /* upright */
        rc /= rn, rs /= rn;
        if (shadows) {
            double outline[6][2] = {{-wl, -h / 2 + sl * wl * 0.7}, {0, -h / 2},
                                    {wr, -h / 2 + sr * wr * 0.7},  {wr, h / 2 - sr * wr},
                                    {0, h / 2},                    {-wl, h / 2 - sl * wl}};
            for (int i = 0; i < 6; i++) {
                double lx = outline[i][0], ly = outline[i][1];
                outline[i][0] = x + lx * rc - ly * rs, outline[i][1] = y + lx * rs + ly * rc;
            }
            shape o;
            if (wr > 0 && shape_polygon(&o, (const double(*)[2])outline, 6, 0))
                draw_shape_shadow(cv, r, &o, L, size);
        }
        for (int face_i = 0; face_i < (wr > 0 ? 2 : 1); face_i++) {
            double pts[4][2];
            for (int i = 0; i < 4; i++) {
                double lx = local[face_i][i][0], ly = local[face_i][i][1];
                pts[i][0] = x + lx * rc - ly * rs, pts[i][1] = y + lx * rs + ly * rc;
            }
            shape q;
            if (shape_polygon(&q, (const double(*)[2])pts, 4, 0)) {
                f.gain_c = rnd_range(r, 0.3, 1.1);
                fill_shape(cv, &q, 1, 1, shade_flat, &f);
            }
        }
        return;
    } else if (k < 0.7) { /* a room corner: three surfaces meeting at a point, going out of view */
        double a[3], big = 3 * side, sum = 0;
        for (int i = 0; i < 3; i++)
            sum += a[i] = rnd_range(r, 0.7, 1.3);
        double angle = rnd(r) * 2 * PI;
        for (int i = 0; i < 3; i++) {
            double a1 = angle, a2 = angle + 2 * PI * a[i] / sum, mid = (a1 + a2) / 2;
            double pts[4][2] = {{x, y}, {x + cos(a1) * big, y + sin(a1) * big},
                                {x + cos(mid) * big * 2, y + sin(mid) * big * 2},
                                {x + cos(a2) * big, y + sin(a2) * big}};
            shape t;
            if (shape_polygon(&t, (const double(*)[2])pts, 4, 0)) {
                f.gain_c = rnd_range(r, 0.4, 1.1);
                fill_shape(cv, &t, 1, 1, shade_flat, &f);
            }
            angle = a2;
        }
        return;
    } else if (k < 0.85) { /* a sheet of print, a book */
        double w = size * rnd_range(r, 0.5, 1.5), h = size * rnd_range(r, 0.5, 1.5), pts[4][2];
        double lx[4] = {-w, w, w, -w}, ly[4] = {-h, -h, h, h};
        for (int i = 0; i < 4; i++)
            pts[i][0] = x + lx[i] * c - ly[i] * s, pts[i][1] = y + lx[i] * s + ly[i] * c;
        if (!shape_polygon(&sh, (const double(*)[2])pts, 4, chance(r, 0.5) ? size * 0.04 : 0))
            return;
        if (textured && chance(r, 0.7)) {
            f.mat.kind = MAT_PRINT;
            f.mat.dc = c, f.mat.ds = s;
            if (chance(r, 0.7))
                colour_rgb(f.mat.c0, 0.9, 0.9, 0.88);
            colour_rgb(f.mat.c1, 0.1, 0.1, 0.12);
            f.mat.contrast = 1;
            f.mat.scale = rnd_range(r, 1.5, 5);
        }
    } else { /* furniture: a large panel in perspective, with a handle */
        double w = side * rnd_range(r, 0.3, 1), h = side * rnd_range(r, 0.3, 1.2), pts[4][2];
        double skew = rnd_range(r, -0.2, 0.2);
        double lx[4] = {-w, w, w, -w}, ly[4] = {-h, -h * (1 + skew), h * (1 + skew), h};
        double rc = 1, rs = rnd_range(r, -0.15, 0.15), rn = sqrt(1 + rs * rs);
        rc /= rn, rs /= rn;
        for (int i = 0; i < 4; i++)
            pts[i][0] = x + lx[i] * rc - ly[i] * rs, pts[i][1] = y + lx[i] * rs + ly[i] * rc;
        if (!shape_polygon(&sh, (const double(*)[2])pts, 4, rnd_range(r, 0, 6)))
            return;
        if (chance(r, 0.5))
            f.mat.kind = textured ? (chance(r, 0.5) ? MAT_WOOD : MAT_GRADIENT) : MAT_FLAT;
        if (f.mat.kind == MAT_WOOD)
            wood_colours(r, &f.mat);
        fill_shape(cv, &sh, 1, 1, shade_flat, &f);
        if (chance(r, 0.6)) {
            double hx = x + w * 0.8 * rc, hy = y + w * 0.8 * rs;
            float col[3];
            room_colour(r, col);
            shape handle;
            shape_capsule(&handle, hx - rs * h * 0.15, hy + rc * h * 0.15, hx + rs * h * 0.15,
                          hy - rc * h * 0.15, rnd_range(r, 2, 6));
            fill_shape(cv, &handle, 1, 1, shade_solid, col);
        }
        return;
    }
    if (shadows && chance(r, 0.5))
        draw_shape_shadow(cv, r, &sh, L, size);
    fill_shape(cv, &sh, 1, 1, shade_flat, &f);
}

/* A soft shadow: the shape moved away from the light, blurred, darkening what is under it. */
static void draw_offset_shadow(canvas *cv, const shape *s, double dx, double dy, double soft,
                               float opacity)
{
    shape moved = *s;
    for (int i = 0; i < moved.n; i++)
        moved.p[i][0] += dx, moved.p[i][1] += dy;
    moved.ex += dx, moved.ey += dy;
    moved.x0 += dx, moved.x1 += dx, moved.y0 += dy, moved.y1 += dy;
    if (moved.kind == SHAPE_POLYGON)
        polygon_edges(&moved);
    const float black[3] = {0, 0, 0}; /* blending towards black by the opacity darkens */
    fill_shape(cv, &moved, soft, opacity, shade_solid, black);
}

static void draw_shape_shadow(canvas *cv, rng *r, const shape *s, const light *L, double size)
{
    double len = rnd_range(r, 0.03, 0.3) * size;
    double dx = -L->dir.x, dy = -L->dir.y, n = sqrt(dx * dx + dy * dy) + 1e-9;
    double soft = rnd_range(r, 0.04, 0.15) * size + 1, opacity = rnd_range(r, 0.15, 0.5);
    draw_offset_shadow(cv, s, dx / n * len, dy / n * len, soft, (float)opacity);
}

/* ---- appearance: the objects ------------------------------------------------------------- */

typedef struct look {
    material mats[3];     /* the visible faces: corners 0-1-2-3, 0-3-4-5, 0-5-6-1 */
    float body[3];        /* what shows at rounded corners and seams */
    double round_px;      /* silhouette corner radius */
    double bevel;         /* rounded-edge width as a fraction of the face */
    int edge_lines;
    double edge_width;
    float edge_colour[3];
} look;

static void random_look(rng *r, const object *o, look *lk, unsigned effects, double size)
{
    memset(lk, 0, sizeof *lk);
    bool textured = effects & PF_SYNTH_TEXTURES;
    if (o->rubik) {
        double g = rnd(r);
        int grid = g < 0.05 ? 2 : g < 0.9 ? 3 : g < 0.97 ? 4 : 5; /* as sold */
        for (int f = 0; f < 3; f++)
            rubik_material(r, &lk->mats[f], grid);
        /* one body colour and one finish for the whole cube */
        for (int f = 1; f < 3; f++) {
            memcpy(lk->mats[f].c0, lk->mats[0].c0, sizeof lk->mats[0].c0);
            lk->mats[f].gap = lk->mats[0].gap;
            lk->mats[f].round = lk->mats[0].round;
            lk->mats[f].sticker_gloss = lk->mats[0].sticker_gloss;
        }
        if (!textured)
            for (int f = 0; f < 3; f++) {
                lk->mats[f].kind = MAT_FLAT;
                lk->mats[f].contrast = 0;
                lk->mats[f].scale = 1;
                memcpy(lk->mats[f].c0, lk->mats[f].cells[0], sizeof lk->mats[f].c0);
            }
        memcpy(lk->body, lk->mats[0].c0, sizeof lk->body);
    } else {
        /* A box has one finish: the same material on every face, or print on some. */
        random_material(r, &lk->mats[0], textured, false);
        for (int f = 1; f < 3; f++) {
            lk->mats[f] = lk->mats[0];
            lk->mats[f].seed += (uint32_t)f * 7919u;
            if (chance(r, 0.5)) {
                double t = lk->mats[f].dc;
                lk->mats[f].dc = -lk->mats[f].ds, lk->mats[f].ds = t;
            }
            if (textured && chance(r, 0.25))
                random_material(r, &lk->mats[f], textured, false);
        }
        for (int c = 0; c < 3; c++)
            lk->body[c] = lk->mats[0].c0[c] * 0.8f;
    }
    if (effects & PF_SYNTH_BEVELS) {
        lk->round_px = rnd_range(r, 0, 0.04) * size;
        lk->bevel = rnd_range(r, 0.01, 0.06);
    }
    if ((effects & PF_SYNTH_EDGES) && chance(r, o->rubik ? 0.1 : 0.3)) {
        lk->edge_lines = 1;
        lk->edge_width = rnd_range(r, 0.4, 0.012 * size + 0.6);
        rgb_between(r, lk->edge_colour, 0, 0.2, 0, 0.2, 0, 0.2);
    }
}

/* Face f's quad in truth-corner indices: the front vertex, corner 1 + 2f, the far corner, the
 * next odd one. */
static void face_corners(int f, int idx[4])
{
    idx[0] = 0;
    idx[1] = 1 + 2 * f;
    idx[2] = 2 + 2 * f;
    idx[3] = 1 + (2 * f + 2) % 6;
}

static void draw_object(canvas *cv, const object *o, const look *lk, const light *L)
{
    const box3 *b = &o->box;
    double size = corners_size(o->p);
    /* The body first: what shows at the rounded corners and along the seams. */
    shape body;
    if (!shape_polygon(&body, (const double(*)[2])o->p + 1, 6, lk->round_px))
        return;
    vec3 mean = v3(0, 0, 0);
    for (int i = 0; i < 3; i++)
        mean = vadd(mean, vscale(b->axis[i], b->sign[i]));
    float body_col[3];
    shade(L, lk->body, vnorm(mean), v3(0, 0, -1), 0, 1, body_col);
    fill_shape(cv, &body, 1, 1, shade_solid, body_col);
    for (int f = 0; f < 3; f++) {
        int idx[4];
        face_corners(f, idx);
        double q[4][2], H[9];
        for (int k = 0; k < 4; k++)
            q[k][0] = o->p[idx[k]][0], q[k][1] = o->p[idx[k]][1];
        face fc;
        memset(&fc, 0, sizeof fc);
        if (!square_to_quad((const double(*)[2])q, H) || !invert3(H, fc.Hinv))
            continue;
        fc.len_u = dist2(q[0], q[1]);
        fc.len_v = dist2(q[0], q[3]);
        /* Face f spans the axes of corners 1+2f (u) and 1+(2f+2)%6 (v); its normal is the
         * third axis. */
        int au = b->odd_axis[f], av = b->odd_axis[(f + 1) % 3], an = 3 - au - av;
        fc.normal = vscale(b->axis[an], b->sign[an]);
        /* Across the edge u = 0 (from the front vertex along v) is the visible face whose
         * normal is u's axis; across u = 1 the hidden one opposite it; likewise for v. */
        fc.adj[0] = vscale(b->axis[au], b->sign[au]);
        fc.adj[1] = vscale(b->axis[au], -b->sign[au]);
        fc.adj[2] = vscale(b->axis[av], b->sign[av]);
        fc.adj[3] = vscale(b->axis[av], -b->sign[av]);
        if (o->is_cube) {
            fc.has_3d = 1;
            fc.origin = b->corner3[idx[0]];
            fc.eu = vsub(b->corner3[idx[1]], b->corner3[idx[0]]);
            fc.ev = vsub(b->corner3[idx[3]], b->corner3[idx[0]]);
        }
        double bev = lk->bevel * size;
        fc.bevel_u = fc.len_u > 0 ? fmin(0.3, bev / fc.len_u) : 0;
        fc.bevel_v = fc.len_v > 0 ? fmin(0.3, bev / fc.len_v) : 0;
        if (lk->bevel <= 0)
            fc.bevel_u = fc.bevel_v = 0;
        fc.mat = &lk->mats[f];
        fc.L = L;
        shape quad;
        if (shape_polygon(&quad, (const double(*)[2])q, 4, lk->round_px * 0.5))
            fill_shape(cv, &quad, 1, 1, shade_face, &fc);
    }
    if (lk->edge_lines) {
        static const int edges[9][2] = {{0, 1}, {0, 3}, {0, 5}, {1, 2}, {2, 3},
                                        {3, 4}, {4, 5}, {5, 6}, {6, 1}};
        for (int e = 0; e < 9; e++) {
            shape line;
            shape_capsule(&line, o->p[edges[e][0]][0], o->p[edges[e][0]][1], o->p[edges[e][1]][0],
                          o->p[edges[e][1]][1], lk->edge_width);
            fill_shape(cv, &line, 1, 0.9f, shade_solid, lk->edge_colour);
        }
    }
}

typedef struct skin_shader {
    float base[3];
    const shape *part;
    double thickness; /* how far in the rounded surface turns to face the camera */
    const light *L;
    uint32_t seed;
} skin_shader;

/* Fingers, palms, pens and blobs are rounded: the normal turns from facing the camera inside to
 * sideways at the outline, found from the shape's distance field. */
static void shade_skin(const void *ctx, double x, double y, float rgb[3])
{
    const skin_shader *s = ctx;
    double d = -shape_sd(s->part, x, y);
    double gx = shape_sd(s->part, x + 0.5, y) - shape_sd(s->part, x - 0.5, y);
    double gy = shape_sd(s->part, x, y + 0.5) - shape_sd(s->part, x, y - 0.5);
    double gn = sqrt(gx * gx + gy * gy) + 1e-12;
    double t = clampd(1 - d / s->thickness, 0, 1), side = sqrt(1 - (1 - t) * (1 - t)) * 0.9;
    vec3 n = vnorm(v3(gx / gn * side, gy / gn * side, -sqrt(1 - side * side)));
    float albedo[3];
    double noise = value_noise(x / 9, y / 9, s->seed);
    for (int c = 0; c < 3; c++)
        albedo[c] = (float)(s->base[c] * (0.93 + 0.14 * noise));
    shade(s->L, albedo, n, v3(0, 0, -1), 0.08, 12, rgb);
}

static void draw_occluder(canvas *cv, rng *r, const occluder *oc, const light *L, bool shadows)
{
    skin_shader sk;
    if (oc->kind == 0) /* skin */
        hsv_between(r, sk.base, 0.02, 0.08, 0.25, 0.55, 0.35, 0.95);
    else
        random_colour(r, sk.base, 0.1, 0.9, 0.8);
    sk.L = L;
    sk.seed = (uint32_t)rng_next(r);
    /* its shadow on what is behind it, all parts at once */
    if (shadows) {
        double len = rnd_range(r, 4, 20), dx = -L->dir.x, dy = -L->dir.y;
        double n = sqrt(dx * dx + dy * dy) + 1e-9;
        float opacity = (float)rnd_range(r, 0.15, 0.4);
        for (int i = 0; i < oc->n; i++)
            draw_offset_shadow(cv, &oc->parts[i], dx / n * len, dy / n * len, len * 0.8 + 1,
                               opacity);
    }
    for (int i = 0; i < oc->n; i++) {
        const shape *p = &oc->parts[i];
        sk.part = p;
        sk.thickness = p->kind == SHAPE_CAPSULE ? p->radius
                     : p->kind == SHAPE_ELLIPSE ? fmin(p->ea, p->eb)
                     : 0.3 * fmin(p->x1 - p->x0, p->y1 - p->y0) + p->radius;
        fill_shape(cv, p, 1, 1, shade_skin, &sk);
    }
}

/* ---- the camera's effects ---------------------------------------------------------------- */

static void gaussian_blur(canvas *cv, float *tmp, double sigma)
{
    if (sigma < 0.2)
        return;
    int rad = (int)ceil(3 * sigma);
    if (rad > 24)
        rad = 24;
    float k[49];
    double sum = 0;
    for (int i = -rad; i <= rad; i++)
        sum += k[i + rad] = (float)exp(-0.5 * i * i / (sigma * sigma));
    for (int i = 0; i <= 2 * rad; i++)
        k[i] = (float)(k[i] / sum);
    size_t W = cv->w, H = cv->h;
    /* rows into tmp, then columns back */
    for (size_t y = 0; y < H; y++) {
        const float *src = cv->rgb + y * W * 3;
        float *dst = tmp + y * W * 3;
        for (size_t x = 0; x < W; x++) {
            float acc[3] = {0, 0, 0};
            for (int i = -rad; i <= rad; i++) {
                long xx = (long)x + i;
                xx = xx < 0 ? 0 : xx >= (long)W ? (long)W - 1 : xx;
                const float *p = src + (size_t)xx * 3;
                for (int c = 0; c < 3; c++)
                    acc[c] += k[i + rad] * p[c];
            }
            memcpy(dst + x * 3, acc, sizeof acc);
        }
    }
    for (size_t y = 0; y < H; y++) {
        float *dst = cv->rgb + y * W * 3;
        for (size_t x = 0; x < W; x++) {
            float acc[3] = {0, 0, 0};
            for (int i = -rad; i <= rad; i++) {
                long yy = (long)y + i;
                yy = yy < 0 ? 0 : yy >= (long)H ? (long)H - 1 : yy;
                const float *p = tmp + ((size_t)yy * W + x) * 3;
                for (int c = 0; c < 3; c++)
                    acc[c] += k[i + rad] * p[c];
            }
            memcpy(dst + x * 3, acc, sizeof acc);
        }
    }
}

/* JPEG's baseline quantisation tables (ITU T.81, Annex K) */
static const unsigned char luma_q[64] = {
    16, 11, 10, 16, 24, 40, 51, 61, 12, 12, 14, 19, 26, 58, 60, 55, 14, 13, 16, 24, 40, 57,
    69, 56, 14, 17, 22, 29, 51, 87, 80, 62, 18, 22, 37, 56, 68, 109, 103, 77, 24, 35, 55, 64,
    81, 104, 113, 92, 49, 64, 78, 87, 103, 121, 120, 101, 72, 92, 95, 98, 112, 100, 103, 99};
static const unsigned char chroma_q[64] = {
    17, 18, 24, 47, 99, 99, 99, 99, 18, 21, 26, 66, 99, 99, 99, 99, 24, 26, 56, 99, 99, 99,
    99, 99, 47, 66, 99, 99, 99, 99, 99, 99, 99, 99, 99, 99, 99, 99, 99, 99, 99, 99, 99, 99,
    99, 99, 99, 99, 99, 99, 99, 99, 99, 99, 99, 99, 99, 99, 99, 99, 99, 99, 99, 99};

/* One plane (w x h floats, 0..255) through an 8x8 DCT, quantisation and back. */
static void jpeg_plane(float *plane, size_t w, size_t h, const unsigned char *table, int quality)
{
    double scale = quality < 50 ? 50.0 / quality : 2 - quality / 50.0, basis[8][8], q[64];
    for (int i = 0; i < 64; i++)
        q[i] = clampd(floor(table[i] * scale + 0.5), 1, 255);
    for (int u = 0; u < 8; u++)
        for (int x = 0; x < 8; x++)
            basis[u][x] = (u == 0 ? sqrt(0.125) : 0.5) * cos((2 * x + 1) * u * PI / 16);
    for (size_t by = 0; by < h; by += 8)
        for (size_t bx = 0; bx < w; bx += 8) {
            double blk[8][8], tmp[8][8], co[8][8];
            for (int y = 0; y < 8; y++)
                for (int x = 0; x < 8; x++) {
                    size_t yy = by + (size_t)y < h ? by + (size_t)y : h - 1;
                    size_t xx = bx + (size_t)x < w ? bx + (size_t)x : w - 1;
                    blk[y][x] = plane[yy * w + xx] - 128;
                }
            for (int y = 0; y < 8; y++)
                for (int u = 0; u < 8; u++) {
                    double a = 0;
                    for (int x = 0; x < 8; x++)
                        a += basis[u][x] * blk[y][x];
                    tmp[y][u] = a;
                }
            for (int v = 0; v < 8; v++)
                for (int u = 0; u < 8; u++) {
                    double a = 0;
                    for (int y = 0; y < 8; y++)
                        a += basis[v][y] * tmp[y][u];
                    co[v][u] = floor(a / q[v * 8 + u] + 0.5) * q[v * 8 + u];
                }
            for (int v = 0; v < 8; v++)
                for (int x = 0; x < 8; x++) {
                    double a = 0;
                    for (int u = 0; u < 8; u++)
                        a += basis[u][x] * co[v][u];
                    tmp[v][x] = a;
                }
            for (int y = 0; y < 8; y++)
                for (int x = 0; x < 8; x++) {
                    double a = 0;
                    for (int v = 0; v < 8; v++)
                        a += basis[v][y] * tmp[v][x];
                    size_t yy = by + (size_t)y, xx = bx + (size_t)x;
                    if (yy < h && xx < w)
                        plane[yy * w + xx] = (float)(a + 128);
                }
        }
}

/* sRGB 0..255 in buf (3 floats a pixel) through JPEG with 4:2:0 chroma; work has room for
 * w * h * 3 / 2 floats. */
static void jpeg_like(float *buf, float *work, size_t w, size_t h, int quality)
{
    size_t cw = (w + 1) / 2, ch = (h + 1) / 2;
    float *Y = work, *Cb = work + w * h, *Cr = Cb + cw * ch;
    for (size_t i = 0; i < w * h; i++) {
        const float *p = buf + i * 3;
        Y[i] = 0.299f * p[0] + 0.587f * p[1] + 0.114f * p[2];
    }
    for (size_t y = 0; y < ch; y++)
        for (size_t x = 0; x < cw; x++) {
            double cb = 0, cr = 0;
            int n = 0;
            for (size_t dy = 0; dy < 2; dy++)
                for (size_t dx = 0; dx < 2; dx++) {
                    size_t yy = 2 * y + dy, xx = 2 * x + dx;
                    if (yy >= h || xx >= w)
                        continue;
                    const float *p = buf + (yy * w + xx) * 3;
                    cb += -0.168736 * p[0] - 0.331264 * p[1] + 0.5 * p[2] + 128;
                    cr += 0.5 * p[0] - 0.418688 * p[1] - 0.081312 * p[2] + 128;
                    n++;
                }
            Cb[y * cw + x] = (float)(cb / n);
            Cr[y * cw + x] = (float)(cr / n);
        }
    jpeg_plane(Y, w, h, luma_q, quality);
    jpeg_plane(Cb, cw, ch, chroma_q, quality);
    jpeg_plane(Cr, cw, ch, chroma_q, quality);
    for (size_t y = 0; y < h; y++)
        for (size_t x = 0; x < w; x++) {
            float yv = Y[y * w + x];
            float cb = Cb[(y / 2) * cw + x / 2] - 128, cr = Cr[(y / 2) * cw + x / 2] - 128;
            float *p = buf + (y * w + x) * 3;
            p[0] = yv + 1.402f * cr;
            p[1] = yv - 0.344136f * cb - 0.714136f * cr;
            p[2] = yv + 1.772f * cb;
        }
}

/* ---- rendering --------------------------------------------------------------------------- */

const char *pf_synth_kind_name(enum pf_synth_kind kind)
{
    switch (kind) {
    case PF_SYNTH_CUBE: return "cube";
    case PF_SYNTH_EMPTY: return "empty";
    case PF_SYNTH_IMPOSSIBLE: return "impossible";
    }
    return "unknown";
}

static void random_light(rng *r, light *L)
{
    /* From above and in front, mostly: y up is negative. */
    double d[3], u[3];
    rnd3(r, d, -1, 1, -1, 0.3, -1, 0.2);
    L->dir = vnorm(v3(d[0], d[1], d[2]));
    rnd3(r, u, -0.3, 0.3, 0, 0, -0.3, 0.3);
    L->up = vnorm(v3(u[0], -1, u[2]));
    L->diffuse = rnd_range(r, 0.5, 1.0);
    L->ambient = rnd_range(r, 0.08, 0.25);
    L->sky = rnd_range(r, 0.1, 0.35);
    double warm = rnd_range(r, -0.08, 0.08);
    L->colour[0] = (float)(1 + warm), L->colour[1] = 1, L->colour[2] = (float)(1 - warm);
}

enum pf_status pf_synth_render(const pf_synth_params *params, uint64_t seed,
                               enum pf_pixel_format format, void *pixels, size_t stride,
                               pf_synth_truth *truth)
{
    if (!params || !pixels || !truth)
        return PF_ERR_NULL;
    enum pf_status status = check_params(params);
    if (status != PF_OK)
        return status;
    if (format != PF_GRAY8 && format != PF_RGB8 && format != PF_RGBA8)
        return PF_ERR_FORMAT;
    size_t W = params->width, H = params->height, bpp = pf_pixel_size(format);
    if (stride < W * bpp)
        return PF_ERR_SIZE;
    canvas cv = {W, H, pf__calloc(W * H * 3, sizeof(float))};
    float *tmp = pf__malloc(W * H * 3, sizeof(float));
    scene *sc = calloc(1, sizeof *sc);
    if (!cv.rgb || !tmp || !sc) {
        free(cv.rgb);
        free(tmp);
        free(sc);
        return PF_ERR_NOMEM;
    }
    sc->params = params;
    build_geometry(sc, seed);

    rng r;
    rng_seed(&r, seed, 2);
    unsigned fx = params->effects;
    bool textured = fx & PF_SYNTH_TEXTURES;
    light L;
    random_light(&r, &L);
    draw_background(&cv, &r, &L, textured);
    if (fx & PF_SYNTH_CLUTTER) {
        int n = sc->kind == PF_SYNTH_CUBE ? rnd_int(&r, 9) : 3 + rnd_int(&r, 10);
        for (int i = 0; i < n; i++)
            draw_clutter_item(&cv, &r, &L, textured, fx & PF_SYNTH_SHADOWS);
    }
    look looks[PF_SYNTH_MAX_OBJECTS];
    for (int i = 0; i < sc->n_objects; i++)
        random_look(&r, &sc->obj[i], &looks[i], fx, corners_size(sc->obj[i].p));
    if (fx & PF_SYNTH_SHADOWS)
        for (int i = 0; i < sc->n_objects; i++) {
            const object *o = &sc->obj[sc->order[i]];
            double size = corners_size(o->p);
            draw_shape_shadow(&cv, &r, &o->outline, &L, size);
            /* where it stands: a tight dark contact shadow */
            draw_offset_shadow(&cv, &o->outline, 0, 0.01 * size, 0.03 * size + 1,
                               (float)rnd_range(&r, 0.1, 0.35));
        }
    if (fx & PF_SYNTH_BLUR)
        gaussian_blur(&cv, tmp, chance(&r, 0.5) ? rnd_range(&r, 0, 2.5) : 0);
    for (int i = 0; i < sc->n_objects; i++)
        draw_object(&cv, &sc->obj[sc->order[i]], &looks[sc->order[i]], &L);
    for (int i = 0; i < sc->n_occluders; i++)
        draw_occluder(&cv, &r, &sc->occ[i], &L, fx & PF_SYNTH_SHADOWS);
    if (fx & PF_SYNTH_BLUR)
        gaussian_blur(&cv, tmp, rnd_range(&r, 0.2, 1.3));

    /* Exposure, colour cast, vignetting; to sRGB 0..255; noise; compression. */
    double exposure = rnd_range(&r, 0.75, 1.35), cast[3] = {1, 1, 1}, vignette = 0;
    double noise_l = 0, noise_c = 0;
    if (fx & PF_SYNTH_NOISE) {
        for (int c = 0; c < 3; c++)
            cast[c] = rnd_range(&r, 0.9, 1.1);
        vignette = rnd_range(&r, 0, 0.5);
        noise_l = rnd_range(&r, 0, 6);
        noise_c = rnd_range(&r, 0, 3);
    }
    float lut[1025];
    for (int i = 0; i <= 1024; i++)
        lut[i] = (float)(255 * pow(i / 1024.0, 1 / 2.2));
    double cxh = (double)W / 2, cyh = (double)H / 2, rr = 1 / (cxh * cxh + cyh * cyh);
    for (size_t y = 0; y < H; y++)
        for (size_t x = 0; x < W; x++) {
            float *p = cv.rgb + (y * W + x) * 3;
            double dx = (double)x - cxh, dy = (double)y - cyh;
            double k = exposure * (1 - vignette * (dx * dx + dy * dy) * rr);
            double nl = noise_l * rnd_normal(&r);
            for (int c = 0; c < 3; c++) {
                double v = clampd(p[c] * k * cast[c], 0, 1) * 1024;
                int i = (int)v;
                double srgb = i >= 1024 ? lut[1024] : lut[i] + (lut[i + 1] - lut[i]) * (v - i);
                p[c] = (float)(srgb + nl + noise_c * rnd_normal(&r));
            }
        }
    if ((fx & PF_SYNTH_JPEG) && chance(&r, 0.8))
        jpeg_like(cv.rgb, tmp, W, H, (int)rnd_range(&r, 25, 95));

    for (size_t y = 0; y < H; y++) {
        uint8_t *row = (uint8_t *)pixels + y * stride;
        for (size_t x = 0; x < W; x++) {
            const float *p = cv.rgb + (y * W + x) * 3;
            uint8_t v[3];
            for (int c = 0; c < 3; c++)
                v[c] = (uint8_t)clampd(floor(p[c] + 0.5), 0, 255);
            if (format == PF_GRAY8) {
                double luma = 0.299 * v[0] + 0.587 * v[1] + 0.114 * v[2];
                row[x] = (uint8_t)clampd(floor(luma + 0.5), 0, 255);
            } else {
                uint8_t *o = row + x * bpp;
                o[0] = v[0], o[1] = v[1], o[2] = v[2];
                if (format == PF_RGBA8)
                    o[3] = 255;
            }
        }
    }
    fill_truth(sc, truth);
    free(cv.rgb);
    free(tmp);
    free(sc);
    return PF_OK;
}

enum pf_status pf_synth_annotate(const pf_synth_truth *truth, const char *file, size_t width,
                                 size_t height, pf_annotations *annotations)
{
    if (!truth || !file || !annotations)
        return PF_ERR_NULL;
    if (truth->n_objects > PF_SYNTH_MAX_OBJECTS)
        return PF_ERR_ARG;
    size_t index;
    enum pf_status status = pf_annotations_add_image(annotations, file, width, height,
                                                     pf_synth_kind_name(truth->kind), &index);
    for (size_t i = 0; i < truth->n_objects && status == PF_OK; i++) {
        const pf_synth_object *t = &truth->objects[i];
        pf_object_annotation o;
        memset(&o, 0, sizeof o);
        strcpy(o.label, t->is_cube ? "cube" : "impossible");
        memcpy(o.box, t->box, sizeof o.box);
        o.n_parts = 7;
        for (int k = 0; k < 7; k++) {
            o.parts[k][0] = t->corners[k][0];
            o.parts[k][1] = t->corners[k][1];
            o.visible[k] = t->visible[k];
        }
        status = pf_annotations_add_object(annotations, index, &o);
    }
    return status;
}
