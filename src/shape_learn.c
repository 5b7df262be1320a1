/* Learning a shape model by EM on the marginal likelihood (the maps A_i integrated out, as
 * latent variables with a flat prior), with each example's scale and relabeling; see
 * partfit.h. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "internal.h"
#include "shape.h"

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

/* A floor that keeps a variance positive when a point's residuals vanish (model units). */
#define VAR_FLOOR 1e-12

typedef struct example {
    double z[PF_MAX_PARTS][2];        /* as given */
    unsigned char vis[PF_MAX_PARTS];
    int label;                        /* chosen relabeling */
    pf__affine fit;                   /* the posterior mean of A_i, with its scatter */
    double s2;                        /* s_i^2 */
    double loglik;                    /* L_i */
} example;

typedef struct learner {
    size_t dim, m, n;
    example *ex;
    const unsigned char *perm;       /* n_perm x m */
    size_t n_perm;
    double x[PF_MAX_PARTS][3];
    bool pinned[PF_MAX_PARTS];       /* the dim + 1 points that fix the affine frame */
    double var[PF_MAX_PARTS];
    int weighted;
} learner;

static const unsigned char *labels_of(const learner *L, int k, unsigned char *identity)
{
    return L->perm ? L->perm + (size_t)k * L->m : identity;
}

/* An example's points read through relabeling p. */
static void relabel(const learner *L, const example *e, const unsigned char *p,
                    double z[PF_MAX_PARTS][2], unsigned char vis[PF_MAX_PARTS])
{
    for (size_t j = 0; j < L->m; j++) {
        z[j][0] = e->z[p[j]][0];
        z[j][1] = e->z[p[j]][1];
        vis[j] = e->vis[p[j]];
    }
}

static double squared_residual(const learner *L, const pf__affine *f, const double z[2],
                               const double x[3])
{
    double e0 = z[0] - f->t[0], e1 = z[1] - f->t[1];
    for (size_t c = 0; c < L->dim; c++) {
        e0 -= f->L[0][c] * x[c];
        e1 -= f->L[1][c] * x[c];
    }
    return e0 * e0 + e1 * e1;
}

/* x~^T M^-1 x~ for the homogeneous model point (x, 1): the posterior variance of A x over s^2,
 * 1 / W + (x - xbar)^T Mc^-1 (x - xbar). */
static double leverage_h(const learner *L, const pf__affine *f, const double x[3])
{
    double dx[3] = {0, 0, 0}, q = 0;
    for (size_t a = 0; a < L->dim; a++)
        dx[a] = x[a] - f->centroid[a];
    for (size_t a = 0; a < L->dim; a++)
        for (size_t b = 0; b < L->dim; b++)
            q += dx[a] * f->scatter_inv[a][b] * dx[b];
    return 1 / f->weight_sum + (q > 0 ? q : 0);
}

/* log det of the homogeneous weighted scatter M = W det(Mc), from Mc^-1. */
static double log_det_scatter(const learner *L, const pf__affine *f)
{
    const double(*C)[3] = (const double(*)[3])f->scatter_inv;
    double det = L->dim == 2 ? C[0][0] * C[1][1] - C[0][1] * C[1][0]
                             : C[0][0] * (C[1][1] * C[2][2] - C[1][2] * C[2][1]) -
                                   C[0][1] * (C[1][0] * C[2][2] - C[1][2] * C[2][0]) +
                                   C[0][2] * (C[1][0] * C[2][1] - C[1][1] * C[2][0]);
    return log(f->weight_sum) - log(det);
}

/*
 * The marginal log-likelihood of one example, its A integrated out:
 *   L_i = -(k - dim - 1) log(2 pi s^2) - sum_j log sigma_j^2 - r / (2 s^2) - log det M,
 * r the weighted residual at the least-squares map (the posterior mean), maximised over s:
 * s^2 = r / (2 (k - dim - 1)). Returns L_i with s^2 in *s2.
 */
static double example_loglik(const learner *L, const pf__affine *f, const unsigned char *vis,
                             double *s2)
{
    double dof = (double)f->n_observed - (double)L->dim - 1, sum_log = 0;
    for (size_t j = 0; j < L->m; j++)
        if (vis[j])
            sum_log += log(L->var[j]);
    double s = f->residual / (2 * dof);
    if (!(s > 1e-300))
        s = 1e-300;
    *s2 = s;
    return -dof * log(2 * M_PI * s) - sum_log - dof - log_det_scatter(L, f);
}

/* The E-step, with each example's scale and relabeling chosen to maximise its L_i. An example
 * no labeling fits keeps its previous state. Returns the total. */
static double e_step(learner *L)
{
    unsigned char identity[PF_MAX_PARTS];
    double w[PF_MAX_PARTS];
    for (size_t j = 0; j < L->m; j++) {
        identity[j] = (unsigned char)j;
        w[j] = 1 / L->var[j];
    }
    int n_labels = L->perm ? (int)L->n_perm : 1;
    double total = 0;
    for (size_t i = 0; i < L->n; i++) {
        example *e = &L->ex[i];
        double best = -INFINITY;
        for (int k = 0; k < n_labels; k++) {
            double z[PF_MAX_PARTS][2];
            unsigned char vis[PF_MAX_PARTS];
            relabel(L, e, labels_of(L, k, identity), z, vis);
            pf__affine f;
            if (pf__affine_solve(L->dim, L->m, (const double(*)[3])L->x, (const double(*)[2])z,
                                 vis, w, PF__AFFINE_BOUNDS | PF__AFFINE_SINGULAR_MAP_OK,
                                 &f) != PF_OK)
                continue;
            double s2, ll = example_loglik(L, &f, vis, &s2);
            if (ll > best) {
                best = ll;
                e->label = k;
                e->fit = f;
                e->s2 = s2;
                e->loglik = ll;
            }
        }
        total += e->loglik;
    }
    return total;
}

/* The M-step for the model points (all but the pinned frame): with A_i ~ N(Ahat_i, s_i^2 C_i)
 * per row, C_i = M_i^-1, the expected squared residual of point j is
 *   |z - Ahat x~|^2 + 2 s_i^2 x~^T C_i x~,
 * quadratic in x: (sum_i Lhat^T Lhat / s^2 + 2 Cxx) x = sum_i Lhat^T (z - that) / s^2 - 2 Cx1,
 * with Cxx = Mc^-1 and Cx1 = -Mc^-1 xbar. A point seen in too few views stays where it is. */
static void m_step_points(learner *L)
{
    unsigned char identity[PF_MAX_PARTS];
    for (size_t j = 0; j < L->m; j++)
        identity[j] = (unsigned char)j;
    double G[PF_MAX_PARTS][3][3], b[PF_MAX_PARTS][3];
    memset(G, 0, sizeof G);
    memset(b, 0, sizeof b);
    size_t d = L->dim;
    for (size_t i = 0; i < L->n; i++) {
        const example *e = &L->ex[i];
        const unsigned char *p = labels_of(L, e->label, identity);
        const pf__affine *f = &e->fit;
        double cx1[3] = {0, 0, 0};
        for (size_t a = 0; a < d; a++)
            for (size_t c = 0; c < d; c++)
                cx1[a] -= f->scatter_inv[a][c] * f->centroid[c];
        for (size_t j = 0; j < L->m; j++) {
            if (!e->vis[p[j]] || L->pinned[j])
                continue;
            double r0 = e->z[p[j]][0] - f->t[0], r1 = e->z[p[j]][1] - f->t[1];
            for (size_t a = 0; a < d; a++) {
                for (size_t c = 0; c < d; c++)
                    G[j][a][c] += (f->L[0][a] * f->L[0][c] + f->L[1][a] * f->L[1][c]) / e->s2 +
                                  2 * f->scatter_inv[a][c];
                b[j][a] += (f->L[0][a] * r0 + f->L[1][a] * r1) / e->s2 - 2 * cx1[a];
            }
        }
    }
    for (size_t j = 0; j < L->m; j++) {
        if (L->pinned[j])
            continue;
        double R[3][3] = {{0}}, tr = 0;
        for (size_t a = 0; a < d; a++)
            tr += G[j][a][a];
        bool ok = tr > 0;
        for (size_t a = 0; a < d && ok; a++)
            for (size_t c = a; c < d && ok; c++) {
                double v = G[j][a][c];
                for (size_t k = 0; k < a; k++)
                    v -= R[k][a] * R[k][c];
                if (a == c) {
                    ok = v > 1e-10 * tr;
                    if (ok)
                        R[a][a] = sqrt(v);
                } else {
                    R[a][c] = v / R[a][a];
                }
            }
        if (!ok)
            continue;
        double y[3];
        for (size_t a = 0; a < d; a++) {
            double v = b[j][a];
            for (size_t k = 0; k < a; k++)
                v -= R[k][a] * y[k];
            y[a] = v / R[a][a];
        }
        for (size_t a = d; a-- > 0;) {
            double v = y[a];
            for (size_t k = a + 1; k < d; k++)
                v -= R[a][k] * y[k];
            y[a] = v / R[a][a];
        }
        for (size_t a = 0; a < d; a++)
            L->x[j][a] = y[a];
    }
}

/* The M-step for the variances, at the new points: the expected squared residual of each
 * point over s_i^2, |z - Ahat x~|^2 / s^2 + 2 x~^T C x~, averaged (or pooled, unweighted). */
static void m_step_variances(learner *L)
{
    unsigned char identity[PF_MAX_PARTS];
    for (size_t j = 0; j < L->m; j++)
        identity[j] = (unsigned char)j;
    double sum[PF_MAX_PARTS] = {0}, count[PF_MAX_PARTS] = {0};
    for (size_t i = 0; i < L->n; i++) {
        const example *e = &L->ex[i];
        const unsigned char *p = labels_of(L, e->label, identity);
        for (size_t j = 0; j < L->m; j++)
            if (e->vis[p[j]]) {
                sum[j] += squared_residual(L, &e->fit, e->z[p[j]], L->x[j]) / e->s2 +
                          2 * leverage_h(L, &e->fit, L->x[j]);
                count[j] += 2;
            }
    }
    double all = 0, all_count = 0;
    for (size_t j = 0; j < L->m; j++) {
        all += sum[j];
        all_count += count[j];
    }
    for (size_t j = 0; j < L->m; j++) {
        double v = L->weighted ? (count[j] > 0 ? sum[j] / count[j] : L->var[j])
                               : (all_count > 0 ? all / all_count : L->var[j]);
        L->var[j] = v > VAR_FLOOR ? v : VAR_FLOOR;
    }
}

/* The frame: dim + 1 points spanning the model well, chosen greedily (the farthest from the
 * centroid, then the farthest from the span so far). */
static void choose_frame(learner *L)
{
    size_t d = L->dim, chosen[4];
    double c[3] = {0, 0, 0};
    for (size_t j = 0; j < L->m; j++)
        for (size_t a = 0; a < d; a++)
            c[a] += L->x[j][a] / (double)L->m;
    double basis[3][3];
    for (size_t k = 0; k <= d; k++) {
        size_t best = 0;
        double best_d = -1;
        for (size_t j = 0; j < L->m; j++) {
            bool used = false;
            for (size_t q = 0; q < k; q++)
                used |= chosen[q] == j;
            if (used)
                continue;
            const double *o = k == 0 ? c : L->x[chosen[0]];
            double v[3] = {0, 0, 0};
            for (size_t a = 0; a < d; a++)
                v[a] = L->x[j][a] - o[a];
            for (size_t q = 0; q + 1 < k; q++) {
                double pr = v[0] * basis[q][0] + v[1] * basis[q][1] + v[2] * basis[q][2];
                for (size_t a = 0; a < 3; a++)
                    v[a] -= pr * basis[q][a];
            }
            double len = sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
            if (len > best_d) {
                best_d = len;
                best = j;
            }
        }
        chosen[k] = best;
        if (k > 0) {
            double v[3] = {0, 0, 0};
            for (size_t a = 0; a < d; a++)
                v[a] = L->x[best][a] - L->x[chosen[0]][a];
            for (size_t q = 0; q + 1 < k; q++) {
                double pr = v[0] * basis[q][0] + v[1] * basis[q][1] + v[2] * basis[q][2];
                for (size_t a = 0; a < 3; a++)
                    v[a] -= pr * basis[q][a];
            }
            double len = sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
            for (size_t a = 0; a < 3; a++)
                basis[k - 1][a] = len > 0 ? v[a] / len : 0;
        }
    }
    memset(L->pinned, 0, sizeof L->pinned);
    for (size_t k = 0; k <= d; k++)
        L->pinned[chosen[k]] = true;
}

/* Cyclic Jacobi eigen-decomposition of a symmetric n x n matrix (n <= PF_MAX_PARTS): values
 * into ev, vectors as columns of V. */
static void jacobi(size_t n, double a[PF_MAX_PARTS][PF_MAX_PARTS], double ev[PF_MAX_PARTS],
                   double V[PF_MAX_PARTS][PF_MAX_PARTS])
{
    for (size_t i = 0; i < n; i++)
        for (size_t j = 0; j < n; j++)
            V[i][j] = i == j;
    for (int sweep = 0; sweep < 100; sweep++) {
        double off = 0, diag = 0;
        for (size_t i = 0; i < n; i++) {
            diag += a[i][i] * a[i][i];
            for (size_t j = i + 1; j < n; j++)
                off += a[i][j] * a[i][j];
        }
        if (off <= 1e-30 * diag || off == 0)
            break;
        for (size_t p = 0; p < n; p++)
            for (size_t q = p + 1; q < n; q++) {
                if (a[p][q] == 0)
                    continue;
                double theta = (a[q][q] - a[p][p]) / (2 * a[p][q]);
                double t = (theta >= 0 ? 1 : -1) / (fabs(theta) + sqrt(theta * theta + 1));
                double c = 1 / sqrt(t * t + 1), s = t * c;
                for (size_t k = 0; k < n; k++) {
                    double akp = a[k][p], akq = a[k][q];
                    a[k][p] = c * akp - s * akq;
                    a[k][q] = s * akp + c * akq;
                }
                for (size_t k = 0; k < n; k++) {
                    double apk = a[p][k], aqk = a[q][k];
                    a[p][k] = c * apk - s * aqk;
                    a[q][k] = s * apk + c * aqk;
                }
                for (size_t k = 0; k < n; k++) {
                    double vkp = V[k][p], vkq = V[k][q];
                    V[k][p] = c * vkp - s * vkq;
                    V[k][q] = s * vkp + c * vkq;
                }
            }
    }
    for (size_t i = 0; i < n; i++)
        ev[i] = a[i][i];
}

/* The reported variances, in the units the score uses (the noise of point j in example i has
 * variance sigma_j^2 scale(A_i)^2), estimated without bias whatever the weights of the fits:
 * a fit's residual e = (I - H) eps, H the weighted hat matrix, so
 *   E[e_ij^2 / scale_i^2] = sum_k (I - H_i)_jk^2 sigma_k^2   (each coordinate),
 * and summing over the examples gives m linear equations in the m variances (one, pooled,
 * when unweighted). The first round weighs the points equally (every point keeps a fair share
 * of its noise in its residuals), the next ones refit with the variances of the last, which
 * makes the estimate efficient as they settle. */
static void unbiased_variances(learner *L)
{
    unsigned char identity[PF_MAX_PARTS];
    for (size_t j = 0; j < L->m; j++)
        identity[j] = (unsigned char)j;
    static double B[PF_MAX_PARTS][PF_MAX_PARTS];
    size_t m = L->m, d = L->dim;
    for (int round = 0; round < 3; round++) {
        double w[PF_MAX_PARTS], r[PF_MAX_PARTS] = {0};
        memset(B, 0, sizeof B);
        for (size_t j = 0; j < m; j++)
            w[j] = round == 0 ? 1 : 1 / L->var[j];
        for (size_t i = 0; i < L->n; i++) {
            example *e = &L->ex[i];
            double z[PF_MAX_PARTS][2];
            unsigned char vis[PF_MAX_PARTS];
            relabel(L, e, labels_of(L, e->label, identity), z, vis);
            pf__affine f;
            if (pf__affine_solve(d, m, (const double(*)[3])L->x, (const double(*)[2])z, vis, w,
                                 PF__AFFINE_BOUNDS, &f) != PF_OK)
                continue;
            double dx[PF_MAX_PARTS][3] = {{0}};
            for (size_t j = 0; j < m; j++)
                for (size_t a = 0; a < d; a++)
                    dx[j][a] = L->x[j][a] - f.centroid[a];
            for (size_t j = 0; j < m; j++) {
                if (!vis[j])
                    continue;
                r[j] += squared_residual(L, &f, z[j], L->x[j]) / (2 * f.area);
                for (size_t k = 0; k < m; k++) {
                    if (!vis[k])
                        continue;
                    double q = 1 / f.weight_sum;
                    for (size_t a = 0; a < d; a++)
                        for (size_t b = 0; b < d; b++)
                            q += dx[j][a] * f.scatter_inv[a][b] * dx[k][b];
                    double c = (j == k) - w[k] * q;
                    B[j][k] += c * c;
                }
            }
        }
        double v[PF_MAX_PARTS];
        if (!L->weighted) {
            double num = 0, den = 0;
            for (size_t j = 0; j < m; j++) {
                num += r[j];
                for (size_t k = 0; k < m; k++)
                    den += B[j][k];
            }
            for (size_t j = 0; j < m; j++)
                v[j] = den > 0 ? num / den : L->var[j];
        } else {
            /* Least squares in the directions the residuals determine well (eigenvalues of
             * the normal matrix above a tenth of the largest), the pooled variance in the
             * others. Residuals do not determine every combination of variances: a fit's hat
             * matrix depends on the model alone, so they show only the covariance of the
             * (m - dim - 1)-dimensional residual space. With a 3D model of 7 points that is 3
             * dimensions, 6 numbers for 7 variances: for a box, the joined against the far
             * outline corners is never determined (missing points only hint at it). */
            double num = 0, den = 0;
            static double N[PF_MAX_PARTS][PF_MAX_PARTS], V[PF_MAX_PARTS][PF_MAX_PARTS];
            double ev[PF_MAX_PARTS], g[PF_MAX_PARTS];
            for (size_t j = 0; j < m; j++) {
                num += r[j];
                for (size_t k = 0; k < m; k++)
                    den += B[j][k];
            }
            double pooled = den > 0 ? num / den : 1;
            for (size_t a = 0; a < m; a++) {
                g[a] = 0; /* B^T (r - B pooled) */
                for (size_t j = 0; j < m; j++) {
                    double rj = r[j];
                    for (size_t k = 0; k < m; k++)
                        rj -= B[j][k] * pooled;
                    g[a] += B[j][a] * rj;
                }
                for (size_t b = 0; b < m; b++) {
                    N[a][b] = 0;
                    for (size_t j = 0; j < m; j++)
                        N[a][b] += B[j][a] * B[j][b];
                }
            }
            jacobi(m, N, ev, V);
            double top = 0;
            for (size_t k = 0; k < m; k++)
                top = fmax(top, ev[k]);
            for (size_t a = 0; a < m; a++)
                v[a] = pooled;
            for (size_t k = 0; k < m; k++) {
                if (!(ev[k] > 0.1 * top))
                    continue;
                double c = 0;
                for (size_t a = 0; a < m; a++)
                    c += V[a][k] * g[a];
                for (size_t a = 0; a < m; a++)
                    v[a] += V[a][k] * c / ev[k];
            }
        }
        /* A variance far below the others is mostly sampling noise (a precise point's noise
         * hides under the others' in every residual), and the next round's weights would
         * then let the fits interpolate it: keep each above a 25th of the median. */
        double sorted[PF_MAX_PARTS];
        size_t k = 0;
        for (size_t j = 0; j < m; j++)
            if (isfinite(v[j]) && v[j] > 0)
                sorted[k++] = v[j];
        for (size_t a = 1; a < k; a++)
            for (size_t b = a; b > 0 && sorted[b] < sorted[b - 1]; b--) {
                double t = sorted[b];
                sorted[b] = sorted[b - 1];
                sorted[b - 1] = t;
            }
        double floor_v = k ? sorted[k / 2] / 25 : VAR_FLOOR;
        if (floor_v < VAR_FLOOR)
            floor_v = VAR_FLOOR;
        for (size_t j = 0; j < m; j++)
            L->var[j] = isfinite(v[j]) && v[j] > floor_v ? v[j] : floor_v;
    }
}

/* The initial model by affine factorisation of the complete examples: each one centred and
 * scaled to unit RMS gives two rows of a matrix of rank dim (noise aside), whose top dim
 * right singular vectors span the model. */
static bool factorise(learner *L)
{
    static double C[PF_MAX_PARTS][PF_MAX_PARTS], V[PF_MAX_PARTS][PF_MAX_PARTS];
    double ev[PF_MAX_PARTS];
    size_t m = L->m, complete = 0;
    memset(C, 0, sizeof C);
    for (size_t i = 0; i < L->n; i++) {
        const example *e = &L->ex[i];
        size_t k = 0;
        for (size_t j = 0; j < m; j++)
            k += e->vis[j] != 0;
        if (k != m)
            continue;
        complete++;
        double mean[2] = {0, 0}, rms = 0, row[2][PF_MAX_PARTS];
        for (size_t j = 0; j < m; j++) {
            mean[0] += e->z[j][0] / (double)m;
            mean[1] += e->z[j][1] / (double)m;
        }
        for (size_t j = 0; j < m; j++) {
            row[0][j] = e->z[j][0] - mean[0];
            row[1][j] = e->z[j][1] - mean[1];
            rms += row[0][j] * row[0][j] + row[1][j] * row[1][j];
        }
        if (!(rms > 0))
            continue;
        rms = sqrt(rms / (double)m);
        for (size_t r = 0; r < 2; r++)
            for (size_t a = 0; a < m; a++)
                for (size_t b = 0; b < m; b++)
                    C[a][b] += row[r][a] * row[r][b] / (rms * rms);
    }
    if (complete < L->dim + 1)
        return false;
    jacobi(m, C, ev, V);
    bool used[PF_MAX_PARTS] = {false};
    for (size_t a = 0; a < L->dim; a++) {
        size_t best = m;
        for (size_t k = 0; k < m; k++)
            if (!used[k] && (best == m || ev[k] > ev[best]))
                best = k;
        used[best] = true;
        double s = ev[best] > 0 ? sqrt(ev[best]) : 0;
        for (size_t j = 0; j < m; j++)
            L->x[j][a] = s * V[j][best];
    }
    for (size_t j = 0; j < m; j++) {
        for (size_t a = L->dim; a < 3; a++)
            L->x[j][a] = 0;
        L->var[j] = 1;
    }
    return true;
}

void pf_shape_learn_params_default(pf_shape_learn_params *params)
{
    if (!params)
        return;
    memset(params, 0, sizeof *params);
    params->dim = 2;
    params->max_iterations = 200;
    params->tolerance = 1e-6;
    params->weighted = 1;
    params->missing_penalty = NAN;
}

static enum pf_status check_params(const pf_shape_learn_params *p, size_t m)
{
    if (p->dim != 2 && p->dim != 3)
        return PF_ERR_ARG;
    if (p->max_iterations < 1 || !(p->tolerance >= 0) || !isfinite(p->tolerance) ||
        (!isnan(p->missing_penalty) && !(p->missing_penalty >= 0 && isfinite(p->missing_penalty))))
        return PF_ERR_ARG;
    if (p->n_relabelings > 0 && !p->relabelings)
        return PF_ERR_NULL;
    if (p->n_relabelings > 4096)
        return PF_ERR_SIZE;
    for (size_t k = 0; k < p->n_relabelings; k++) {
        bool seen[PF_MAX_PARTS] = {false};
        for (size_t j = 0; j < m; j++) {
            unsigned char v = p->relabelings[k * m + j];
            if (v >= m || seen[v])
                return PF_ERR_ARG;
            seen[v] = true;
        }
    }
    if (p->name) {
        size_t len = strlen(p->name);
        if (len == 0 || len >= 32)
            return PF_ERR_ARG;
        for (size_t i = 0; i < len; i++)
            if (p->name[i] <= ' ' || p->name[i] > '~')
                return PF_ERR_ARG;
    }
    return PF_OK;
}

enum pf_status pf_shape_learn(const pf_object_annotation *examples, size_t n,
                              const pf_shape_learn_params *params, const pf_shape *init,
                              pf_shape **out, pf_shape_learn_info *info)
{
    if (!out)
        return PF_ERR_NULL;
    *out = NULL;
    if (!examples || !params)
        return PF_ERR_NULL;
    if (n == 0)
        return PF_ERR_SIZE;
    size_t m = init ? init->m : examples[0].n_parts;
    if (m < params->dim + 2 || m > PF_MAX_PARTS)
        return PF_ERR_SIZE;
    if (init && init->dim != params->dim)
        return PF_ERR_MISMATCH;
    enum pf_status status = check_params(params, m);
    if (status != PF_OK)
        return status;
    if (info && info->trace_capacity > 0 && !info->trace)
        return PF_ERR_NULL;
    for (size_t i = 0; i < n; i++) {
        if (examples[i].n_parts != m)
            return PF_ERR_MISMATCH;
        for (size_t j = 0; j < m; j++)
            if (examples[i].visible[j] &&
                (!isfinite(examples[i].parts[j][0]) || !isfinite(examples[i].parts[j][1])))
                return PF_ERR_ARG;
    }

    learner L;
    memset(&L, 0, sizeof L);
    L.dim = params->dim;
    L.m = m;
    L.perm = params->n_relabelings ? params->relabelings : NULL;
    L.n_perm = params->n_relabelings;
    L.weighted = params->weighted;
    L.ex = pf__calloc(n, sizeof *L.ex);
    if (!L.ex)
        return PF_ERR_NOMEM;
    size_t *index = pf__malloc(n, sizeof *index); /* example -> row of L.ex, or n */
    if (!index) {
        free(L.ex);
        return PF_ERR_NOMEM;
    }
    for (size_t i = 0; i < n; i++) {
        size_t k = 0;
        for (size_t j = 0; j < m; j++)
            k += examples[i].visible[j] != 0;
        index[i] = n;
        if (k < L.dim + 2)
            continue; /* no residual left to learn the shape from */
        example *e = &L.ex[L.n];
        for (size_t j = 0; j < m; j++) {
            e->vis[j] = examples[i].visible[j] != 0;
            e->z[j][0] = e->vis[j] ? examples[i].parts[j][0] : 0;
            e->z[j][1] = e->vis[j] ? examples[i].parts[j][1] : 0;
        }
        index[i] = L.n++;
    }
    status = PF_ERR_DEGENERATE;
    if (L.n == 0)
        goto done;
    if (init) {
        memcpy(L.x, init->x, sizeof L.x);
        memcpy(L.var, init->variance, sizeof L.var);
    } else if (!factorise(&L)) {
        goto done;
    }
    double T[3][3], c[3];
    if (!pf__shape_gauge(L.dim, L.m, L.x, T, c))
        goto done;
    choose_frame(&L);
    if (!L.weighted) {
        double mean = 0;
        for (size_t j = 0; j < m; j++)
            mean += L.var[j] / (double)m;
        for (size_t j = 0; j < m; j++)
            L.var[j] = mean;
    }
    /* Every example needs a first fit; one that no labeling fits is dropped now, before the
     * likelihood is first counted. */
    for (size_t i = 0; i < L.n; i++)
        L.ex[i].loglik = NAN;
    e_step(&L);
    size_t kept = 0;
    for (size_t i = 0; i < n; i++) {
        if (index[i] == n)
            continue;
        if (isnan(L.ex[index[i]].loglik)) {
            index[i] = n;
            continue;
        }
        L.ex[kept] = L.ex[index[i]];
        index[i] = kept++;
    }
    L.n = kept;
    if (L.n == 0)
        goto done;

    int it = 0, converged = 0;
    size_t trace_len = 0;
    double ll = e_step(&L);
    if (info && trace_len < info->trace_capacity)
        info->trace[trace_len++] = ll;
    for (it = 1; it <= params->max_iterations; it++) {
        m_step_points(&L);
        m_step_variances(&L);
        double now = e_step(&L);
        if (info && trace_len < info->trace_capacity)
            info->trace[trace_len++] = now;
        bool stop = now - ll < params->tolerance * (double)L.n;
        ll = now;
        if (stop) {
            converged = 1;
            break;
        }
    }
    if (it > params->max_iterations)
        it = params->max_iterations;

    /* Into the gauge, then the variances the score uses, then the fits they give. */
    if (!pf__shape_gauge(L.dim, L.m, L.x, T, c))
        goto done;
    e_step(&L);
    unbiased_variances(&L);
    e_step(&L);

    /* The orientation rule from the data: the sign the maps give the triangle, if (nearly)
     * all agree. */
    pf_shape_desc d;
    memset(&d, 0, sizeof d);
    const char *name = params->name ? params->name : init ? init->name : "shape";
    memcpy(d.name, name, strlen(name));
    d.dim = L.dim;
    d.n_points = m;
    memcpy(d.points, L.x, sizeof d.points);
    memcpy(d.variance, L.var, sizeof d.variance);
    for (size_t j = 0; j < PF_MAX_PARTS; j++)
        d.type[j] = init && j < m ? init->type[j] : -1;
    d.missing_penalty = params->missing_penalty;
    if (isnan(d.missing_penalty)) {
        /* The prior from the data: the examples' area over their map's, the missing rate. */
        double area = 0, log_var = 0, missing = 0;
        for (size_t i = 0; i < L.n; i++) {
            double pts[PF_MAX_PARTS][2];
            size_t k = 0;
            for (size_t j = 0; j < m; j++)
                if (L.ex[i].vis[j]) {
                    pts[k][0] = L.ex[i].z[j][0];
                    pts[k][1] = L.ex[i].z[j][1];
                    k++;
                }
            area += pf__hull_area((const double(*)[2])pts, k) / L.ex[i].fit.area / (double)L.n;
        }
        for (size_t j = 0; j < m; j++)
            log_var += log(L.var[j]) / (double)m;
        for (size_t i = 0; i < n; i++)
            for (size_t j = 0; j < m; j++)
                missing += !examples[i].visible[j];
        d.missing_penalty = pf__missing_prior(area, exp(log_var), missing / ((double)n * (double)m));
    }
    if (init)
        memcpy(d.orientation, init->orient, sizeof d.orientation);
    else
        d.orientation[0] = 0, d.orientation[1] = 1, d.orientation[2] = 2;
    size_t positive = 0, negative = 0;
    for (size_t i = 0; i < L.n; i++) {
        int s = pf__affine_orientation(&L.ex[i].fit, L.x[d.orientation[0]],
                                       L.x[d.orientation[1]], L.x[d.orientation[2]], NULL);
        positive += s > 0;
        negative += s < 0;
    }
    d.orientation_sign = positive >= 0.95 * (double)L.n ? 1 : negative >= 0.95 * (double)L.n ? -1 : 0;
    /* The starting model's further rules carry over where the examples keep them too. */
    for (size_t r = 0; init && r < init->n_more_orient; r++) {
        const int *rule = init->more_orient[r];
        size_t agree = 0;
        for (size_t i = 0; i < L.n; i++)
            agree += pf__affine_orientation(&L.ex[i].fit, L.x[rule[0]], L.x[rule[1]], L.x[rule[2]],
                                            NULL) == rule[3];
        if (agree >= 0.95 * (double)L.n)
            memcpy(d.more_orientations[d.n_more_orientations++], rule, sizeof d.more_orientations[0]);
    }
    status = pf_shape_new(&d, out);
    if (status == PF_OK && info) {
        info->iterations = it;
        info->converged = converged;
        info->n_used = L.n;
        info->log_likelihood = ll;
        info->trace_len = trace_len;
        if (info->chosen)
            for (size_t i = 0; i < n; i++)
                info->chosen[i] = index[i] == n ? 255 : (unsigned char)L.ex[index[i]].label;
    }
done:
    free(index);
    free(L.ex);
    return status;
}
