/* The weighted affine fit: the paper's closed form A = Z S X^T (X S X^T)^-1, solved by
 * Cholesky on centred, scaled points (see partfit.h). */
#include <math.h>
#include <string.h>

#include "internal.h"
#include "shape.h"

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

/* Relative pivot below which the observed model points count as affinely dependent, and the
 * singular value ratio below which a map counts as rank-deficient. */
#define RANK_EPS 1e-10
#define MAP_RANK_EPS 1e-9

/* In-place Cholesky a = R^T R of a d x d symmetric matrix (upper triangle used, R written
 * there). False when a pivot falls below eps times the trace: dependent points. */
static bool cholesky(size_t d, double a[3][3], double eps)
{
    double trace = 0;
    for (size_t i = 0; i < d; i++)
        trace += a[i][i];
    if (!(trace > 0))
        return false;
    for (size_t i = 0; i < d; i++) {
        double p = a[i][i];
        for (size_t k = 0; k < i; k++)
            p -= a[k][i] * a[k][i];
        if (!(p > eps * trace))
            return false;
        p = sqrt(p);
        a[i][i] = p;
        for (size_t j = i + 1; j < d; j++) {
            double v = a[i][j];
            for (size_t k = 0; k < i; k++)
                v -= a[k][i] * a[k][j];
            a[i][j] = v / p;
        }
    }
    return true;
}

/* Solves R^T R y = b in place (R from cholesky). */
static void cholesky_solve(size_t d, const double r[3][3], double b[3])
{
    for (size_t i = 0; i < d; i++) {
        double v = b[i];
        for (size_t k = 0; k < i; k++)
            v -= r[k][i] * b[k];
        b[i] = v / r[i][i];
    }
    for (size_t i = d; i-- > 0;) {
        double v = b[i];
        for (size_t k = i + 1; k < d; k++)
            v -= r[i][k] * b[k];
        b[i] = v / r[i][i];
    }
}

double pf__sym_eig_min(size_t d, const double a[3][3])
{
    if (d == 1)
        return a[0][0];
    if (d == 2) {
        double m = 0.5 * (a[0][0] + a[1][1]), h = 0.5 * (a[0][0] - a[1][1]);
        return m - hypot(h, a[0][1]);
    }
    /* 3x3: the trigonometric solution of the characteristic cubic (Smith 1961). */
    double p1 = a[0][1] * a[0][1] + a[0][2] * a[0][2] + a[1][2] * a[1][2];
    double q = (a[0][0] + a[1][1] + a[2][2]) / 3;
    double d0 = a[0][0] - q, d1 = a[1][1] - q, d2 = a[2][2] - q;
    double p2 = d0 * d0 + d1 * d1 + d2 * d2 + 2 * p1;
    if (p2 <= 0)
        return q;
    double p = sqrt(p2 / 6);
    double b00 = d0 / p, b11 = d1 / p, b22 = d2 / p;
    double b01 = a[0][1] / p, b02 = a[0][2] / p, b12 = a[1][2] / p;
    double det = b00 * (b11 * b22 - b12 * b12) - b01 * (b01 * b22 - b12 * b02) +
                 b02 * (b01 * b12 - b11 * b02);
    double r = det / 2;
    double phi = r <= -1 ? M_PI / 3 : r >= 1 ? 0 : acos(r) / 3;
    return q + 2 * p * cos(phi + 2 * M_PI / 3);
}

/* Singular values of the 2 x d linear part, from |L|_F^2 and sigma_1 sigma_2. */
static void singular_values(size_t dim, const double L[2][3], double sv[2], double *area)
{
    double fro2, prod = pf__map_area(dim, L, &fro2);
    double sum = sqrt(fro2 + 2 * prod), diff2 = fro2 - 2 * prod;
    double diff = diff2 > 0 ? sqrt(diff2) : 0;
    sv[0] = 0.5 * (sum + diff);
    sv[1] = sv[0] > 0 ? prod / sv[0] : 0;
    *area = prod;
}

enum pf_status pf__affine_solve(size_t dim, size_t m, const double (*x)[3], const double (*z)[2],
                                const unsigned char *observed, const double *w, unsigned flags,
                                pf__affine *out)
{
    double W = 0, xc[3] = {0, 0, 0}, zc[2] = {0, 0};
    size_t k = 0;
    for (size_t j = 0; j < m; j++) {
        if (observed && !observed[j])
            continue;
        k++;
        W += w[j];
        for (size_t c = 0; c < dim; c++)
            xc[c] += w[j] * x[j][c];
        zc[0] += w[j] * z[j][0];
        zc[1] += w[j] * z[j][1];
    }
    if (k < dim + 1)
        return PF_ERR_DEGENERATE;
    for (size_t c = 0; c < dim; c++)
        xc[c] /= W;
    zc[0] /= W;
    zc[1] /= W;

    /* Centred scatter (model) and cross-scatter (image x model). */
    double M[3][3] = {{0}}, B[2][3] = {{0}}, zz = 0;
    for (size_t j = 0; j < m; j++) {
        if (observed && !observed[j])
            continue;
        double dx[3] = {0, 0, 0};
        for (size_t c = 0; c < dim; c++)
            dx[c] = x[j][c] - xc[c];
        double d0 = z[j][0] - zc[0], d1 = z[j][1] - zc[1];
        zz += w[j] * (d0 * d0 + d1 * d1);
        for (size_t a = 0; a < dim; a++) {
            for (size_t b = a; b < dim; b++)
                M[a][b] += w[j] * dx[a] * dx[b];
            B[0][a] += w[j] * d0 * dx[a];
            B[1][a] += w[j] * d1 * dx[a];
        }
    }
    /* Scale both sides to unit weighted RMS, so the pivot test and the solve see numbers near 1
     * whatever the units. */
    double tr = 0;
    for (size_t a = 0; a < dim; a++)
        tr += M[a][a];
    if (!(tr > 0))
        return PF_ERR_DEGENERATE;
    double sx = sqrt(tr / W), sz = zz > 0 ? sqrt(zz / W) : 1;
    double R[3][3];
    for (size_t a = 0; a < 3; a++)
        for (size_t b = 0; b < 3; b++)
            R[a][b] = b >= a ? M[a][b] / (sx * sx) : 0;
    double Mn[3][3];
    memcpy(Mn, R, sizeof Mn);
    if (!cholesky(dim, R, RANK_EPS))
        return PF_ERR_DEGENERATE;

    pf__affine f;
    memset(&f, 0, sizeof f);
    f.dim = dim;
    f.n_observed = k;
    f.weight_sum = W;
    for (size_t r = 0; r < 2; r++) {
        double b[3] = {0, 0, 0};
        for (size_t a = 0; a < dim; a++)
            b[a] = B[r][a] / (sx * sz);
        cholesky_solve(dim, (const double(*)[3])R, b); /* L_n M_n = B_n, M_n symmetric */
        for (size_t a = 0; a < dim; a++)
            f.L[r][a] = b[a] * sz / sx;
        f.t[r] = zc[r];
        for (size_t a = 0; a < dim; a++)
            f.t[r] -= f.L[r][a] * xc[a];
    }
    singular_values(dim, (const double(*)[3])f.L, f.sv, &f.area);
    if (!(flags & PF__AFFINE_SINGULAR_MAP_OK) && !(f.sv[1] > MAP_RANK_EPS * f.sv[0]))
        return PF_ERR_DEGENERATE;

    /* The residual from the residuals themselves (not from expanded sums, which cancel). */
    double res = 0;
    for (size_t j = 0; j < m; j++) {
        if (observed && !observed[j])
            continue;
        double e0 = z[j][0] - zc[0], e1 = z[j][1] - zc[1];
        for (size_t c = 0; c < dim; c++) {
            double dx = x[j][c] - xc[c];
            e0 -= f.L[0][c] * dx;
            e1 -= f.L[1][c] * dx;
        }
        res += w[j] * (e0 * e0 + e1 * e1);
    }
    f.residual = res;

    if (flags & PF__AFFINE_BOUNDS) {
        memcpy(f.centroid, xc, sizeof xc);
        for (size_t a = 0; a < dim; a++)
            for (size_t b = 0; b < a; b++)
                Mn[a][b] = Mn[b][a];
        f.lambda_min = pf__sym_eig_min(dim, (const double(*)[3])Mn) * sx * sx;
        for (size_t c = 0; c < dim; c++) {
            double e[3] = {0, 0, 0};
            e[c] = 1;
            cholesky_solve(dim, (const double(*)[3])R, e);
            for (size_t a = 0; a < dim; a++)
                f.scatter_inv[a][c] = e[a] / (sx * sx);
        }
    }
    *out = f;
    return PF_OK;
}

int pf__affine_orientation(const pf__affine *fit, const double xa[3], const double xb[3],
                           const double xc[3], double *margin)
{
    double u[2] = {0, 0}, v[2] = {0, 0};
    for (size_t r = 0; r < 2; r++)
        for (size_t c = 0; c < fit->dim; c++) {
            u[r] += fit->L[r][c] * (xb[c] - xa[c]);
            v[r] += fit->L[r][c] * (xc[c] - xa[c]);
        }
    if (margin) {
        double m2[2][3] = {{u[0], v[0], 0}, {u[1], v[1], 0}};
        double sv[2], area;
        singular_values(2, (const double(*)[3])m2, sv, &area);
        *margin = sv[1];
    }
    double cross = u[0] * v[1] - u[1] * v[0];
    return cross > 0 ? 1 : cross < 0 ? -1 : 0;
}

enum pf_status pf_affine_fit(size_t dim, size_t m, const double *model, const double *points,
                             const unsigned char *observed, const double *weights,
                             pf_affine_result *out)
{
    if (!model || !points || !out)
        return PF_ERR_NULL;
    if (dim != 2 && dim != 3)
        return PF_ERR_ARG;
    if (m == 0 || m > PF_MAX_PARTS)
        return PF_ERR_SIZE;
    double x[PF_MAX_PARTS][3], z[PF_MAX_PARTS][2], w[PF_MAX_PARTS];
    for (size_t j = 0; j < m; j++) {
        if (observed && !observed[j]) {
            memset(x[j], 0, sizeof x[j]);
            z[j][0] = z[j][1] = 0;
            w[j] = 1;
            continue;
        }
        x[j][2] = 0;
        for (size_t c = 0; c < dim; c++)
            x[j][c] = model[j * dim + c];
        z[j][0] = points[2 * j];
        z[j][1] = points[2 * j + 1];
        w[j] = weights ? weights[j] : 1.0;
        if (!isfinite(x[j][0]) || !isfinite(x[j][1]) || !isfinite(x[j][2]) ||
            !isfinite(z[j][0]) || !isfinite(z[j][1]) || !isfinite(w[j]) || !(w[j] > 0))
            return PF_ERR_ARG;
    }
    pf__affine f;
    enum pf_status status = pf__affine_solve(dim, m, (const double(*)[3])x,
                                             (const double(*)[2])z, observed, w, 0, &f);
    if (status != PF_OK)
        return status;
    pf_affine_result r;
    memset(&r, 0, sizeof r);
    r.dim = dim;
    r.n_observed = f.n_observed;
    for (size_t row = 0; row < 2; row++) {
        for (size_t c = 0; c < dim; c++)
            r.map[row][c] = f.L[row][c];
        r.map[row][dim] = f.t[row];
    }
    r.residual = f.residual;
    r.singular[0] = f.sv[0];
    r.singular[1] = f.sv[1];
    r.scale = sqrt(f.area);
    r.chi2 = f.residual / f.area;
    double ll = -0.5 * f.residual;
    for (size_t j = 0; j < m; j++)
        if (!observed || observed[j])
            ll += log(w[j] / (2 * M_PI));
    r.log_likelihood = ll;
    *out = r;
    return PF_OK;
}
