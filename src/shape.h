/* Private to the shape stages (affine.c, shape.c, search.c): the allocation-free affine solver
 * and the shape object's layout. Not installed. */
#ifndef PF_SHAPE_PRIVATE_H
#define PF_SHAPE_PRIVATE_H

#include <stdbool.h>
#include <math.h>
#include <stddef.h>
#include <stdint.h>

#include "partfit.h"

/* A weighted affine fit z_j ~ L x_j + t over the observed points (see pf_affine_fit). */
typedef struct pf__affine {
    size_t dim;            /* 2 or 3 */
    size_t n_observed;
    double L[2][3];        /* linear part; columns >= dim are 0 */
    double t[2];
    double weight_sum;     /* W = sum of the observed points' weights */
    double residual;       /* sum_j w_j |z_j - L x_j - t|^2 */
    double sv[2];          /* singular values of L, sv[0] >= sv[1] >= 0 */
    double area;           /* sv[0] sv[1]: the map's area scale squared */
    /* With PF__AFFINE_BOUNDS: what the search's bounds need. */
    double centroid[3];    /* weighted centroid of the observed model points */
    double scatter_inv[3][3]; /* inverse of their centred weighted scatter */
    double lambda_min;     /* smallest eigenvalue of that scatter */
} pf__affine;

enum {
    PF__AFFINE_BOUNDS = 1,         /* also fill centroid, scatter_inv, lambda_min */
    PF__AFFINE_SINGULAR_MAP_OK = 2 /* a rank-deficient map (collinear image points) is a fit */
};

/* The closed-form weighted fit. x: model points (dim used of 3), z: image points, observed:
 * NULL = all, w: weights (> 0, finite; checked by the callers). No allocation.
 * PF_ERR_DEGENERATE: fewer than dim + 1 observed points, observed model points affinely
 * dependent (collinear in 2D, coplanar in 3D), or, unless SINGULAR_MAP_OK, a rank-deficient
 * map. On failure *out is untouched. */
enum pf_status pf__affine_solve(size_t dim, size_t m, const double (*x)[3], const double (*z)[2],
                                const unsigned char *observed, const double *w, unsigned flags,
                                pf__affine *out);

/* Orientation of the image triangle of model points (a, b, c) under L: the sign of
 * cross(L (x_b - x_a), L (x_c - x_a)) in image coordinates (y down), with the 2x2 matrix's
 * smallest singular value in *margin (how far L is from flipping it). */
int pf__affine_orientation(const pf__affine *fit, const double xa[3], const double xb[3],
                           const double xc[3], double *margin);

/* Puts m points in the gauge (see partfit.h) in place: x' = T (x - c). False when they are
 * affinely dependent. */
bool pf__shape_gauge(size_t dim, size_t m, double (*x)[3], double T[3][3], double c[3]);

/* Area of the convex hull of n <= PF_MAX_PARTS points. */
double pf__hull_area(const double (*p)[2], size_t n);

/* The missing-point prior mu = log(area / (2 pi variance)) + log((1 - q) / q), q clamped to
 * [0.02, 0.5] (see partfit.h), never below 0. */
double pf__missing_prior(double area, double variance, double missing_rate);

/* sigma_1 sigma_2 of a 2 x dim linear part (|det| in 2D, the norm of the rows' cross product
 * in 3D, which keeps a small sigma_2 accurate), and |L|_F^2 into *fro2. */
static inline double pf__map_area(size_t dim, const double L[2][3], double *fro2)
{
    double f = 0;
    for (size_t r = 0; r < 2; r++)
        for (size_t c = 0; c < dim; c++)
            f += L[r][c] * L[r][c];
    *fro2 = f;
    if (dim == 2)
        return fabs(L[0][0] * L[1][1] - L[0][1] * L[1][0]);
    double cx = L[0][1] * L[1][2] - L[0][2] * L[1][1];
    double cy = L[0][2] * L[1][0] - L[0][0] * L[1][2];
    double cz = L[0][0] * L[1][1] - L[0][1] * L[1][0];
    return sqrt(cx * cx + cy * cy + cz * cz);
}

/* The singular values of L F, L a 2 x dim linear part and F dim x dim: a map's rigidity is
 * small / big, 1 for a scaled rigid view of F's columns (a cube's three edges). */
static inline void pf__frame_singular(size_t dim, const double L[2][3], const double F[3][3],
                                      double *big, double *small)
{
    double N[2][3] = {{0}};
    for (size_t r = 0; r < 2; r++)
        for (size_t e = 0; e < dim; e++)
            for (size_t k = 0; k < dim; k++)
                N[r][e] += L[r][k] * F[k][e];
    double fro2, prod = pf__map_area(dim, (const double(*)[3])N, &fro2);
    double sum = sqrt(fro2 + 2 * prod), diff2 = fro2 - 2 * prod;
    *big = 0.5 * (sum + (diff2 > 0 ? sqrt(diff2) : 0));
    *small = *big > 0 ? prod / *big : 0;
}

/* The rigidity of a fitted map (pf_affine_result.map: its linear part, then the shift). */
static inline double pf__rigidity(size_t dim, const double map[2][4], const double F[3][3])
{
    double L[2][3] = {{0}}, big, small;
    for (size_t r = 0; r < 2; r++)
        for (size_t k = 0; k < dim; k++)
            L[r][k] = map[r][k];
    pf__frame_singular(dim, (const double(*)[3])L, F, &big, &small);
    return big > 0 && small > 0 ? small / big : 0;
}

/* Smallest eigenvalue of a symmetric d x d matrix, d <= 3 (closed forms). */
double pf__sym_eig_min(size_t d, const double a[3][3]);

/* What the search needs of a set of model points (by mask): their weighted fit's model side. */
typedef struct pf__subset {
    uint32_t mask;
    bool ok;
    double W, xbar[3], Minv[3][3], lambda;
} pf__subset;

/* Seeds' model points index a table when the model is small: m^(dim + 1) entries. */
#define PF__TUPLE_MAX_M 8

/* What a seed's model points give every seed with them, for the fast first look at a seed:
 * the seed's map interpolates its dim + 1 points, L = Zd Einv with Zd the image edges from the
 * first point; point j lands at z_1 + Zd coef_j. */
typedef struct pf__tuple {
    bool ok;
    double Einv[3][3];
    double lambda;      /* smallest eigenvalue of the seed points' weighted scatter */
    double G[3][2];     /* Einv times the orientation triangle's model edges */
    double coef[PF__TUPLE_MAX_M][3];
    double q[PF__TUPLE_MAX_M]; /* (1 + w_j h_j) / w_j */
} pf__tuple;

struct pf_shape {
    char name[32];
    size_t dim, m;
    double x[PF_MAX_PARTS][3];   /* points in the gauge (unused coordinates 0) */
    double variance[PF_MAX_PARTS];
    double weight[PF_MAX_PARTS]; /* 1 / variance */
    int type[PF_MAX_PARTS];
    double missing_penalty;
    int orient[3];
    int orient_sign;             /* 0: any orientation */
    size_t n_more_orient;        /* further rules, checked on every fit's score */
    int more_orient[PF_SHAPE_MAX_ORIENTATIONS - 1][4];
    /* The search's tables (search.c), for m <= PF__TUPLE_MAX_M; else NULL. */
    pf__subset *subsets;         /* 2^m, by mask */
    pf__tuple *tuples;           /* m^(dim + 1), by the points' base-m digits */
    uint32_t *dependents;        /* m + m^2 + ... + m^dim: the points in a seed's span */
};

/* The cube's rules beyond its first orientation triangle (0, 1, 2, whose sign must be set):
 * the triangles 0, 3, 4 and 0, 5, 6 turned the same way (see partfit.h). */
void pf__cube_hull_rules(pf_shape_desc *d);

/* Fills the search's tables of a model whose other fields are set; PF_ERR_NOMEM. */
enum pf_status pf__search_tables(pf_shape *shape);

/* The fit of a model (pf_shape_fit without the checks), and its score alone, computed by the
 * same arithmetic (the search ranks by the one and reports the other); mean_sv (may be NULL)
 * gets the mean of the fitted map's two singular values, its scale. */
enum pf_status pf__shape_fit(const pf_shape *shape, const double (*z)[2],
                             const unsigned char *observed, pf_shape_result *out);
enum pf_status pf__shape_score(const pf_shape *shape, const double (*z)[2],
                               const unsigned char *observed, double *score, double *mean_sv);

#endif
