/* Shape models: the object, its score, the ideal cube, the gauge and cube labels. Files are in
 * shape_io.c, EM learning in shape_learn.c. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "internal.h"
#include "shape.h"

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

/* A point counts as "off" the span fixed so far in the gauge's rotation when it is this far
 * from it, in whitened units (where points lie about sqrt(dim) from the centroid). */
#define GAUGE_OFF 0.5

static bool desc_name_ok(const char *name)
{
    size_t len = 0;
    while (len < 32 && name[len])
        len++;
    if (len == 0 || len == 32)
        return false;
    for (size_t i = 0; i < len; i++)
        if (name[i] <= ' ' || name[i] > '~')
            return false;
    return true;
}

/* Centred second moments of the points; false if they are affinely dependent. */
static bool moments(size_t dim, size_t m, const double (*x)[3], double c[3], double C[3][3])
{
    memset(C, 0, sizeof(double[3][3]));
    c[0] = c[1] = c[2] = 0;
    for (size_t j = 0; j < m; j++)
        for (size_t a = 0; a < dim; a++)
            c[a] += x[j][a] / (double)m;
    for (size_t j = 0; j < m; j++)
        for (size_t a = 0; a < dim; a++)
            for (size_t b = 0; b < dim; b++)
                C[a][b] += (x[j][a] - c[a]) * (x[j][b] - c[b]) / (double)m;
    double tr = 0;
    for (size_t a = 0; a < dim; a++)
        tr += C[a][a];
    if (!(tr > 0))
        return false;
    double lmin = pf__sym_eig_min(dim, (const double(*)[3])C);
    return lmin > 1e-10 * tr;
}

bool pf__shape_gauge(size_t dim, size_t m, double (*x)[3], double T[3][3], double c[3])
{
    double C[3][3];
    if (!moments(dim, m, (const double(*)[3])x, c, C))
        return false;
    /* Whitening by the Cholesky factor: C = R^T R, y = R^-T (x - c) has identity moments. */
    double R[3][3] = {{0}};
    for (size_t i = 0; i < dim; i++) {
        for (size_t j = i; j < dim; j++) {
            double v = C[i][j];
            for (size_t k = 0; k < i; k++)
                v -= R[k][i] * R[k][j];
            if (i == j) {
                if (!(v > 0))
                    return false;
                R[i][i] = sqrt(v);
            } else {
                R[i][j] = v / R[i][i];
            }
        }
    }
    /* Rinv_T = R^-T, lower triangular, by forward substitution on the identity. */
    double W[3][3] = {{0}};
    for (size_t col = 0; col < dim; col++)
        for (size_t i = 0; i < dim; i++) {
            double v = i == col ? 1 : 0;
            for (size_t k = 0; k < i; k++)
                v -= R[k][i] * W[k][col];
            W[i][col] = v / R[i][i];
        }
    double y[PF_MAX_PARTS][3];
    for (size_t j = 0; j < m; j++)
        for (size_t a = 0; a < 3; a++) {
            y[j][a] = 0;
            for (size_t b = 0; b < dim; b++)
                y[j][a] += W[a][b] * (x[j][b] - c[b]);
        }
    /* Rotation: Gram-Schmidt on the first points that stand off the span so far. */
    double Q[3][3] = {{0}};
    size_t found = 0;
    for (size_t j = 0; j < m && found < dim; j++) {
        double v[3] = {y[j][0], y[j][1], y[j][2]};
        for (size_t k = 0; k < found; k++) {
            double d = v[0] * Q[k][0] + v[1] * Q[k][1] + v[2] * Q[k][2];
            for (size_t a = 0; a < 3; a++)
                v[a] -= d * Q[k][a];
        }
        double len = sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
        if (len > GAUGE_OFF || (found == dim - 1 && len > 1e-6)) {
            for (size_t a = 0; a < 3; a++)
                Q[found][a] = v[a] / len;
            found++;
        }
    }
    if (found < dim) {
        /* No point stands off enough (a tiny model): complete the basis from the axes. */
        for (size_t e = 0; e < dim && found < dim; e++) {
            double v[3] = {0, 0, 0};
            v[e] = 1;
            for (size_t k = 0; k < found; k++) {
                double d = v[0] * Q[k][0] + v[1] * Q[k][1] + v[2] * Q[k][2];
                for (size_t a = 0; a < 3; a++)
                    v[a] -= d * Q[k][a];
            }
            double len = sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
            if (len > 0.5) {
                for (size_t a = 0; a < 3; a++)
                    Q[found][a] = v[a] / len;
                found++;
            }
        }
    }
    for (size_t a = 0; a < dim; a++)
        for (size_t b = 0; b < dim; b++) {
            T[a][b] = 0;
            for (size_t k = 0; k < dim; k++)
                T[a][b] += Q[a][k] * W[k][b];
        }
    for (size_t j = 0; j < m; j++) {
        double v[3] = {0, 0, 0};
        for (size_t a = 0; a < dim; a++)
            for (size_t k = 0; k < dim; k++)
                v[a] += Q[a][k] * y[j][k];
        memcpy(x[j], v, sizeof v);
    }
    return true;
}

static enum pf_status check_desc(const pf_shape_desc *d)
{
    if (d->dim != 2 && d->dim != 3)
        return PF_ERR_ARG;
    if (d->n_points < d->dim + 2 || d->n_points > PF_MAX_PARTS)
        return PF_ERR_SIZE;
    if (!desc_name_ok(d->name))
        return PF_ERR_ARG;
    if (!isfinite(d->missing_penalty) || d->missing_penalty < 0)
        return PF_ERR_ARG;
    if (d->orientation_sign < -1 || d->orientation_sign > 1)
        return PF_ERR_ARG;
    for (int k = 0; k < 3; k++) {
        if (d->orientation[k] < 0 || (size_t)d->orientation[k] >= d->n_points)
            return PF_ERR_ARG;
        for (int l = 0; l < k; l++)
            if (d->orientation[k] == d->orientation[l])
                return PF_ERR_ARG;
    }
    if (d->n_more_orientations > PF_SHAPE_MAX_ORIENTATIONS - 1)
        return PF_ERR_ARG;
    for (size_t r = 0; r < d->n_more_orientations; r++) {
        const int *rule = d->more_orientations[r];
        if (rule[3] != -1 && rule[3] != 1)
            return PF_ERR_ARG;
        for (int k = 0; k < 3; k++) {
            if (rule[k] < 0 || (size_t)rule[k] >= d->n_points)
                return PF_ERR_ARG;
            for (int l = 0; l < k; l++)
                if (rule[k] == rule[l])
                    return PF_ERR_ARG;
        }
    }
    for (size_t j = 0; j < d->n_points; j++) {
        for (size_t a = 0; a < 3; a++)
            if (!isfinite(d->points[j][a]) || (a >= d->dim && d->points[j][a] != 0))
                return PF_ERR_ARG;
        /* 1e-300: keeps 1 / variance finite. */
        if (!isfinite(d->variance[j]) || !(d->variance[j] > 1e-300) || d->type[j] < -1)
            return PF_ERR_ARG;
    }
    return PF_OK;
}

enum pf_status pf_shape_new(const pf_shape_desc *desc, pf_shape **out)
{
    if (!out)
        return PF_ERR_NULL;
    *out = NULL;
    if (!desc)
        return PF_ERR_NULL;
    enum pf_status status = check_desc(desc);
    if (status != PF_OK)
        return status;
    double c[3], C[3][3];
    if (!moments(desc->dim, desc->n_points, (const double(*)[3])desc->points, c, C))
        return PF_ERR_DEGENERATE;
    pf_shape *s = calloc(1, sizeof *s);
    if (!s)
        return PF_ERR_NOMEM;
    memcpy(s->name, desc->name, sizeof s->name);
    s->dim = desc->dim;
    s->m = desc->n_points;
    for (size_t j = 0; j < s->m; j++) {
        memcpy(s->x[j], desc->points[j], sizeof s->x[j]);
        s->variance[j] = desc->variance[j];
        s->weight[j] = 1.0 / desc->variance[j];
        s->type[j] = desc->type[j];
    }
    s->missing_penalty = desc->missing_penalty;
    memcpy(s->orient, desc->orientation, sizeof s->orient);
    s->orient_sign = desc->orientation_sign;
    s->n_more_orient = desc->n_more_orientations;
    memcpy(s->more_orient, desc->more_orientations, sizeof s->more_orient);
    status = pf__search_tables(s);
    if (status != PF_OK) {
        free(s);
        return status;
    }
    *out = s;
    return PF_OK;
}

void pf_shape_free(pf_shape *shape)
{
    if (!shape)
        return;
    free(shape->subsets);
    free(shape->tuples);
    free(shape->dependents);
    free(shape);
}

enum pf_status pf_shape_describe(const pf_shape *shape, pf_shape_desc *out)
{
    if (!shape || !out)
        return PF_ERR_NULL;
    pf_shape_desc d;
    memset(&d, 0, sizeof d);
    memcpy(d.name, shape->name, sizeof d.name);
    d.dim = shape->dim;
    d.n_points = shape->m;
    for (size_t j = 0; j < shape->m; j++) {
        memcpy(d.points[j], shape->x[j], sizeof d.points[j]);
        d.variance[j] = shape->variance[j];
        d.type[j] = shape->type[j];
    }
    for (size_t j = shape->m; j < PF_MAX_PARTS; j++)
        d.type[j] = -1;
    d.missing_penalty = shape->missing_penalty;
    memcpy(d.orientation, shape->orient, sizeof d.orientation);
    d.orientation_sign = shape->orient_sign;
    d.n_more_orientations = shape->n_more_orient;
    memcpy(d.more_orientations, shape->more_orient, sizeof d.more_orientations);
    *out = d;
    return PF_OK;
}

enum pf_status pf_shape_desc_gauge(pf_shape_desc *desc)
{
    if (!desc)
        return PF_ERR_NULL;
    if (desc->dim != 2 && desc->dim != 3)
        return PF_ERR_ARG;
    if (desc->n_points < desc->dim + 1 || desc->n_points > PF_MAX_PARTS)
        return PF_ERR_SIZE;
    for (size_t j = 0; j < desc->n_points; j++)
        for (size_t a = 0; a < 3; a++)
            if (!isfinite(desc->points[j][a]))
                return PF_ERR_ARG;
    double x[PF_MAX_PARTS][3], T[3][3], c[3];
    memcpy(x, desc->points, desc->n_points * sizeof x[0]);
    if (!pf__shape_gauge(desc->dim, desc->n_points, x, T, c))
        return PF_ERR_DEGENERATE;
    memcpy(desc->points, x, desc->n_points * sizeof x[0]);
    return PF_OK;
}

double pf__hull_area(const double (*p)[2], size_t n)
{
    /* Monotone chain on a sorted copy; n <= PF_MAX_PARTS. */
    double q[PF_MAX_PARTS][2], h[2 * PF_MAX_PARTS + 1][2];
    if (n < 3 || n > PF_MAX_PARTS)
        return 0;
    memcpy(q, p, n * sizeof q[0]);
    for (size_t i = 1; i < n; i++)
        for (size_t k = i; k > 0 && (q[k][0] < q[k - 1][0] ||
                                     (q[k][0] == q[k - 1][0] && q[k][1] < q[k - 1][1]));
             k--) {
            double t0 = q[k][0], t1 = q[k][1];
            q[k][0] = q[k - 1][0];
            q[k][1] = q[k - 1][1];
            q[k - 1][0] = t0;
            q[k - 1][1] = t1;
        }
    size_t k = 0;
    for (int pass = 0; pass < 2; pass++) {
        size_t floor_k = k;
        for (size_t i = 0; i < n; i++) {
            const double *v = q[pass == 0 ? i : n - 1 - i];
            while (k >= floor_k + 2 &&
                   (h[k - 1][0] - h[k - 2][0]) * (v[1] - h[k - 2][1]) -
                           (h[k - 1][1] - h[k - 2][1]) * (v[0] - h[k - 2][0]) <= 0)
                k--;
            h[k][0] = v[0];
            h[k][1] = v[1];
            k++;
        }
        k--; /* the last point starts the other chain */
    }
    double area = 0;
    for (size_t i = 0; i < k; i++)
        area += h[i][0] * h[(i + 1) % k][1] - h[(i + 1) % k][0] * h[i][1];
    return fabs(area) / 2;
}

double pf__missing_prior(double area, double variance, double missing_rate)
{
    if (missing_rate < 0.02)
        missing_rate = 0.02;
    if (missing_rate > 0.5)
        missing_rate = 0.5;
    double mu = log(area / (2 * M_PI * variance)) + log((1 - missing_rate) / missing_rate);
    return isfinite(mu) && mu > 0 ? mu : 0;
}

/* The unit cube seen from the direction (1, 1, 1) by a camera with x right and y down: edge
 * b along the third axis and c along the second make the outline counter-clockwise on
 * screen. */
static void cube_points(size_t dim, double x[7][3])
{
    const double a[3] = {1, 0, 0}, b[3] = {0, 0, 1}, c[3] = {0, 1, 0};
    double p[7][3];
    for (int k = 0; k < 3; k++) {
        p[0][k] = 0;
        p[1][k] = a[k];
        p[2][k] = a[k] + b[k];
        p[3][k] = b[k];
        p[4][k] = b[k] + c[k];
        p[5][k] = c[k];
        p[6][k] = c[k] + a[k];
    }
    if (dim == 3) {
        memcpy(x, p, sizeof p);
        return;
    }
    const double right[3] = {1 / sqrt(2.0), -1 / sqrt(2.0), 0};
    const double down[3] = {1 / sqrt(6.0), 1 / sqrt(6.0), -2 / sqrt(6.0)};
    for (int j = 0; j < 7; j++) {
        x[j][0] = right[0] * p[j][0] + right[1] * p[j][1] + right[2] * p[j][2];
        x[j][1] = down[0] * p[j][0] + down[1] * p[j][1] + down[2] * p[j][2];
        x[j][2] = 0;
    }
}

static const int cube_types[7] = {0, 1, 2, 1, 2, 1, 2};

void pf__cube_hull_rules(pf_shape_desc *d)
{
    /* With 0, 1, 2 (0, a, a + b) turned one way, 0, 3, 4 (0, b, b + c) and 0, 5, 6 (0, c, c + a)
     * must turn the same way: then a, b and c point three ways around the front vertex. */
    static const int rules[2][3] = {{0, 3, 4}, {0, 5, 6}};
    d->n_more_orientations = 2;
    for (int r = 0; r < 2; r++) {
        for (int k = 0; k < 3; k++)
            d->more_orientations[r][k] = rules[r][k];
        d->more_orientations[r][3] = d->orientation_sign;
    }
}

enum pf_status pf_shape_cube(size_t dim, pf_shape **out)
{
    if (!out)
        return PF_ERR_NULL;
    *out = NULL;
    if (dim != 2 && dim != 3)
        return PF_ERR_ARG;
    pf_shape_desc d;
    memset(&d, 0, sizeof d);
    strcpy(d.name, "cube");
    d.dim = dim;
    d.n_points = 7;
    cube_points(dim, d.points);
    for (int j = 0; j < 7; j++) {
        d.variance[j] = 0.0025;
        d.type[j] = cube_types[j];
    }
    for (int j = 7; j < PF_MAX_PARTS; j++)
        d.type[j] = -1;
    /* The prior of the isometric view (the 2D model, in the gauge) with a tenth of the
     * corners missing; the same for the 3D cube, whose typical view it is. */
    pf_shape_desc v = d;
    v.dim = 2;
    cube_points(2, v.points);
    pf_shape_desc_gauge(&v);
    double flat[7][2];
    for (int j = 0; j < 7; j++) {
        flat[j][0] = v.points[j][0];
        flat[j][1] = v.points[j][1];
    }
    d.missing_penalty = pf__missing_prior(pf__hull_area((const double(*)[2])flat, 7), 0.0025, 0.1);
    d.orientation[0] = 0;
    d.orientation[1] = 1;
    d.orientation[2] = 2;
    d.orientation_sign = -1;
    pf__cube_hull_rules(&d);
    enum pf_status status = pf_shape_desc_gauge(&d);
    if (status != PF_OK)
        return status;
    return pf_shape_new(&d, out);
}

/* The fit and its score; the one place the score is computed. */
static enum pf_status core_fit(const pf_shape *shape, const double (*z)[2],
                               const unsigned char *observed, pf__affine *f, int *orientation,
                               double *score)
{
    enum pf_status status = pf__affine_solve(shape->dim, shape->m, (const double(*)[3])shape->x,
                                             z, observed, shape->weight, 0, f);
    if (status != PF_OK)
        return status;
    *orientation = pf__affine_orientation(f, shape->x[shape->orient[0]],
                                          shape->x[shape->orient[1]], shape->x[shape->orient[2]],
                                          NULL);
    int turned_wrong = shape->orient_sign != 0 && *orientation != shape->orient_sign;
    for (size_t r = 0; r < shape->n_more_orient && !turned_wrong; r++) {
        const int *rule = shape->more_orient[r];
        turned_wrong = pf__affine_orientation(f, shape->x[rule[0]], shape->x[rule[1]],
                                              shape->x[rule[2]], NULL) != rule[3];
    }
    if (turned_wrong)
        *score = -INFINITY;
    else
        *score = shape->missing_penalty * ((double)f->n_observed - (double)shape->dim - 1) -
                 0.5 * (f->residual / f->area);
    return PF_OK;
}

enum pf_status pf__shape_score(const pf_shape *shape, const double (*z)[2],
                               const unsigned char *observed, double *score, double *mean_sv)
{
    pf__affine f;
    int orientation;
    enum pf_status status = core_fit(shape, z, observed, &f, &orientation, score);
    if (status == PF_OK && mean_sv)
        *mean_sv = 0.5 * (f.sv[0] + f.sv[1]);
    return status;
}

enum pf_status pf__shape_fit(const pf_shape *shape, const double (*z)[2],
                             const unsigned char *observed, pf_shape_result *out)
{
    pf__affine f;
    pf_shape_result r;
    memset(&r, 0, sizeof r);
    enum pf_status status = core_fit(shape, z, observed, &f, &r.orientation, &r.score);
    if (status != PF_OK)
        return status;
    pf_affine_result *a = &r.affine;
    a->dim = shape->dim;
    a->n_observed = f.n_observed;
    for (size_t row = 0; row < 2; row++) {
        for (size_t c = 0; c < shape->dim; c++)
            a->map[row][c] = f.L[row][c];
        a->map[row][shape->dim] = f.t[row];
    }
    a->residual = f.residual;
    a->singular[0] = f.sv[0];
    a->singular[1] = f.sv[1];
    a->scale = sqrt(f.area);
    a->chi2 = f.residual / f.area;
    double ll_paper = -0.5 * f.residual, ll = -0.5 * a->chi2;
    for (size_t j = 0; j < shape->m; j++)
        if (!observed || observed[j]) {
            ll_paper += log(shape->weight[j] / (2 * M_PI));
            ll += log(shape->weight[j] / (2 * M_PI * f.area));
        }
    a->log_likelihood = ll_paper;
    r.log_likelihood = ll;
    r.n_missing = shape->m - f.n_observed;
    *out = r;
    return PF_OK;
}

enum pf_status pf_shape_fit(const pf_shape *shape, const double *points,
                            const unsigned char *observed, pf_shape_result *out)
{
    if (!shape || !points || !out)
        return PF_ERR_NULL;
    double z[PF_MAX_PARTS][2];
    for (size_t j = 0; j < shape->m; j++) {
        if (observed && !observed[j]) {
            z[j][0] = z[j][1] = 0;
            continue;
        }
        z[j][0] = points[2 * j];
        z[j][1] = points[2 * j + 1];
        if (!isfinite(z[j][0]) || !isfinite(z[j][1]))
            return PF_ERR_ARG;
    }
    return pf__shape_fit(shape, (const double(*)[2])z, observed, out);
}

/* ---- cube labels ------------------------------------------------------------------------- */

static const unsigned char cube_shifts[PF_CUBE_RELABELINGS][7] = {
    {0, 1, 2, 3, 4, 5, 6}, {0, 2, 3, 4, 5, 6, 1}, {0, 3, 4, 5, 6, 1, 2},
    {0, 4, 5, 6, 1, 2, 3}, {0, 5, 6, 1, 2, 3, 4}, {0, 6, 1, 2, 3, 4, 5},
};

const unsigned char *pf_cube_relabelings(void)
{
    return &cube_shifts[0][0];
}

static double cross3(const double o[2], const double a[2], const double b[2])
{
    return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]);
}

enum pf_status pf_cube_canonicalize(pf_object_annotation *object)
{
    if (!object)
        return PF_ERR_NULL;
    if (object->n_parts != 7)
        return PF_ERR_ARG;
    for (int j = 0; j < 7; j++)
        if (!object->visible[j] || !isfinite(object->parts[j][0]) ||
            !isfinite(object->parts[j][1]))
            return PF_ERR_ARG;
    const double(*p)[2] = (const double(*)[2])object->parts;
    /* The front vertex: strictly inside the hull of the other six, i.e. inside one of the
     * triangles they form. Exactly one corner may qualify. */
    int front = -1;
    for (int f = 0; f < 7; f++) {
        bool inside = false;
        for (int a = 0; a < 7 && !inside; a++)
            for (int b = a + 1; b < 7 && !inside; b++)
                for (int c = b + 1; c < 7 && !inside; c++) {
                    if (a == f || b == f || c == f)
                        continue;
                    double s1 = cross3(p[a], p[b], p[f]), s2 = cross3(p[b], p[c], p[f]);
                    double s3 = cross3(p[c], p[a], p[f]);
                    inside = (s1 > 0 && s2 > 0 && s3 > 0) || (s1 < 0 && s2 < 0 && s3 < 0);
                }
        if (inside) {
            if (front >= 0)
                return PF_ERR_DEGENERATE;
            front = f;
        }
    }
    if (front < 0)
        return PF_ERR_DEGENERATE;
    /* The outline by angle around the front vertex. Counter-clockwise on screen with y down
     * is decreasing atan2(y, x). */
    int order[6], k = 0;
    double angle[7];
    for (int j = 0; j < 7; j++)
        if (j != front) {
            angle[j] = atan2(p[j][1] - p[front][1], p[j][0] - p[front][0]);
            order[k++] = j;
        }
    for (int i = 1; i < 6; i++)
        for (int l = i; l > 0 && angle[order[l]] > angle[order[l - 1]]; l--) {
            int t = order[l];
            order[l] = order[l - 1];
            order[l - 1] = t;
        }
    for (int i = 0; i < 6; i++)
        if (angle[order[i]] == angle[order[(i + 1) % 6]])
            return PF_ERR_DEGENERATE;
    /* Start at the topmost corner (smallest y, then smallest x). */
    int start = 0;
    for (int i = 1; i < 6; i++) {
        const double *q = p[order[i]], *s = p[order[start]];
        if (q[1] < s[1] || (q[1] == s[1] && q[0] < s[0]))
            start = i;
    }
    double out[7][2];
    out[0][0] = p[front][0];
    out[0][1] = p[front][1];
    for (int i = 0; i < 6; i++) {
        out[1 + i][0] = p[order[(start + i) % 6]][0];
        out[1 + i][1] = p[order[(start + i) % 6]][1];
    }
    memcpy(object->parts, out, sizeof out);
    return PF_OK;
}
