/*
 * The correspondence search: the assignment of candidates to model points with the largest
 * objective F = beta sum conf + mu (k - dim - 1) - chi2 / 2 (partfit.h), by brute force (the
 * definition) or by an exact branch and bound. The bounds below work with F less its constant
 * mu (m - dim - 1): an observed point adds its confidence, a missing one -mu. Which model
 * points a candidate may be (its part type, the caller's allowed_points) is one mask a
 * candidate; where every mask holds every point the search is "untyped" and takes the
 * shortcuts of nested choices below.
 *
 * The branch and bound
 * --------------------
 * Candidates are ranked by confidence (ties by index). Every assignment is reached from one
 * "seed": walk its observed points in rank order and keep a point when its model point is
 * independent of those kept so far (farther than tau from their affine span, in model units),
 * until dim + 1 are kept. Points skipped on the way lie (within tau) in the span of the seed
 * members ranked above them. So the search
 *   1. picks seed members in rank order, each with a model point independent of the previous
 *      ones (phase 1), and
 *   2. completes the assignment (phase 2): a model point j that became dependent once the
 *      first u seed members were in may only take candidates ranked below member u; one
 *      still independent of the whole seed may take none (it is missing).
 * tau only decides which seed an assignment has, never whether it is found. With
 * seed_candidates, phase 1 picks members among that many first ranks only, which leaves out
 * exactly the assignments whose seed reaches further (the brute force checks the same).
 *
 * Bounds. Write P for the observed points assigned so far, C for any completion of it.
 *   Confidence: each undecided point adds at most beta times the best confidence it may still
 *   take, or -mu as missing (at most max_missing missing), whichever is larger - the
 *   candidates are in rank order, so this is exact bookkeeping, not a guess.
 *   Shape: the residual is a sum of non-negative terms, so for every map A,
 *     r_C(A) >= r_P(A) = r_P* + |(L - L_P*) M_P^1/2|_F^2 + W |t' - t'*|^2
 *                     >= r_P* + lambda |L - L_P*|_F^2,
 *   the exact expansion of a weighted least-squares residual around its minimum (M_P the
 *   centred weighted scatter of P's model points, lambda its smallest eigenvalue). The score
 *   divides by scale(A)^2 = sigma_1 sigma_2 <= ((sigma_1 + sigma_2) / 2)^2, and the mean of the
 *   singular values moves by at most |L - L_P*|_2 <= |L - L_P*|_F (Weyl). So with
 *   delta = |L_C - L_P*|_F and abar the mean singular value of L_P*, a completion that can still
 *   reach the best F so far (chi2_C <= 2 Gamma, Gamma = confidence bound - best) satisfies
 *     r_P* + lambda delta^2 <= r_C(A_C) <= 2 Gamma scale(A_C)^2 <= 2 Gamma (abar + delta)^2.
 *   If no delta >= 0 does, P is pruned; otherwise delta <= delta_max and every such completion
 *   has scale^2 <= S_max = (abar + delta_max)^2. Adding point j at image point z raises the
 *   least-squares residual by exactly w_j |z - A_P* x_j|^2 / (1 + w_j h_j) (h_j the leverage
 *   of x_j), so z must lie within
 *     |z - A_P* x_j|^2 <= (2 Gamma S_max - r_P*) (1 + w_j h_j) / w_j
 *   of where the partial map puts it: a disc, looked up in a grid. Likewise a partial map whose
 *   orientation triangle is turned the wrong way is pruned when delta_max |E|_2 is below the
 *   smallest singular value of the triangle's image (E its model edges): no completion can
 *   turn it back.
 *   The residual of what is added: splitting the fit's curvature among the K points a
 *   completion may add, r_{P+Q} - r_P = min_dA [|dA|_M^2 + sum_q w_q |e_q - dA x_q|^2]
 *   >= sum_q min_dA [|dA|_M^2 / K + w_q |e_q - dA x_q|^2] = sum_q w_q e_q^2 / (1 + K w_q h_q),
 *   so each undecided point is worth at most beta conf - w e^2 / (2 S_max (1 + K w h)) over the
 *   candidates in its disc. (Gamma, and so S_max, must come from the confidences alone:
 *   chi2 / 2 <= confidences - best.)
 * The passes: iterative deepening on F (pf_search), each pass looking only at assignments above
 * a floor, so the bounds have a good best to beat from the start.
 * Nodes are pruned only when their bound is below the best F so far by more than a relative
 * 1e-9, leaves are scored by the same function as the brute force, and ties compare
 * assignment vectors, so the result is the brute force's.
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "internal.h"
#include "shape.h"

#define TOL 1e-9
#define MISSING (-2)
#define UNDECIDED (-1)
/* Seed independence, relative to the model's RMS radius. */
#define TAU 0.2
#define CACHE_SIZE 4096 /* power of 2 */
/* The iterative deepening (pf_search): by default at most this many passes above the
 * threshold's, and never more than the cap. */
#define DEEPENING_PASSES 4
#define MAX_DEEPENING_PASSES 64

typedef struct cand {
    double x, y, conf;
    uint32_t points; /* bit j: it may be model point j (its part type, the caller's mask) */
    size_t index;    /* in the caller's array */
} cand;

typedef struct list {
    const size_t *item; /* ranks, ascending */
    size_t len;
} list;

typedef struct search {
    const pf_shape *shape;
    size_t dim, m, max_missing;
    double beta, mu, threshold, offset;
    double min_scale, max_scale; /* the map's mean singular value must lie between */
    bool scale_range;            /* whether that range excludes anything */
    double max_extent2;          /* observed candidates lie at most this far apart, squared */
    size_t seed_limit;           /* the first seed_members seed members rank below this */
    size_t seed_members;         /* 1..dim + 1 */
    bool count_only;             /* phase 1 only counts the seeds one member short */
    double prefixes;             /* that count */
    double count_cap;            /* counting stops above this */
    int (*accept)(const pf_detection *, void *);
    void *accept_user;
    int (*accept_near)(const double[2][3], double, void *);
    /* pf_search_params.min_rigidity, its frame and the frame's 2-norm (rounded up) */
    double min_rigidity, frame[3][3], frame_norm;
    double floor_F;      /* this pass looks only at assignments with F >= floor_F */
    size_t n;            /* active candidates, by rank */
    cand *c;
    unsigned char *used; /* by rank */
    size_t *compat;      /* m lists of the ranks each model point may take, ascending */
    size_t *compat_len;
    /* the grid of active candidates: cell_start[k]..cell_start[k + 1] in cell_item */
    double gx0, gy0, cell, inv_cell;
    size_t gw, gh;
    size_t *cell_start, *cell_item;
    size_t *pool; /* lists per depth: (m + 1) x m x n ranks */
    pf__subset *cache;       /* entries are valid where cache_used is set */
    unsigned char *cache_used;
    bool untyped;        /* every point may take every candidate */
    size_t kleft;        /* missing points still allowed, at the seed's last member */
    double tau;          /* in model units */
    double orient_norm;  /* |E|_2 of the orientation triangle's model edges */
    /* the best so far */
    bool have_best;
    double best_F;
    ptrdiff_t best[PF_MAX_PARTS]; /* caller indices, -1 missing */
    int best_assign[PF_MAX_PARTS]; /* ranks, as evaluated */
    double best_conf;
    double fits, leaves;
    double fits_before;  /* of the rounds before this one */
    double max_fits;     /* > 0: the caller's work limit (pf_search_params.max_fits) */
    bool over;           /* it was reached: everything returns */
} search;

/* Per-search-path state. */
typedef struct state {
    int assign[PF_MAX_PARTS]; /* rank, MISSING or UNDECIDED */
    size_t floor_rank[PF_MAX_PARTS]; /* candidates must rank above (index >) this; SIZE_MAX none */
    bool has_floor[PF_MAX_PARTS];
    size_t n_missing;
    double conf;            /* sum of assigned confidences, model-point order not needed here */
} state;

/* Could a map within delta (Frobenius norm) of linear part L be rigid enough? L F moves by
 * at most delta |F|_2 in the 2-norm, and so does each of its singular values (Weyl), so the
 * ratio is at most (small + eps) / (big - eps). */
static bool rigid_near(const search *s, const double L[2][3], double delta)
{
    double big, small;
    pf__frame_singular(s->dim, L, (const double(*)[3])s->frame, &big, &small);
    double eps = delta * s->frame_norm * (1 + 1e-9) + 1e-12 * big;
    return big <= eps || small + eps >= s->min_rigidity * (big - eps);
}

/* Whether a completion that may move the map by up to dmax from L can be accepted: the
 * rigidity bound and the caller's. */
static bool may_accept_near(const search *s, const double L[2][3], double dmax)
{
    double delta = dmax * (1 + 1e-9);
    return (s->min_rigidity <= 0 || rigid_near(s, L, delta)) &&
           (!s->accept_near || s->accept_near(L, delta, s->accept_user));
}

/* The rigidity bound's frame and its 2-norm: the square root of F^T F's largest eigenvalue
 * (the smallest of its negative), with a margin for rounding, and never above the Frobenius
 * norm (which bounds it too). False when the frame is not finite. */
static bool rigidity_setup(search *s, const pf_search_params *params)
{
    size_t d = s->dim;
    double neg[3][3] = {{0}}, f2 = 0;
    for (size_t a = 0; a < d; a++)
        for (size_t b = 0; b < d; b++) {
            if (!isfinite(params->rigid_frame[a][b]))
                return false;
            s->frame[a][b] = params->rigid_frame[a][b];
        }
    for (size_t a = 0; a < d; a++)
        for (size_t b = 0; b < d; b++)
            for (size_t k = 0; k < d; k++)
                neg[a][b] -= s->frame[k][a] * s->frame[k][b];
    for (size_t a = 0; a < d; a++)
        f2 -= neg[a][a];
    if (!isfinite(f2))
        return false;
    double top = -pf__sym_eig_min(d, (const double(*)[3])neg);
    s->min_rigidity = params->min_rigidity;
    s->frame_norm = fmin(sqrt(f2), sqrt(fmax(top, 0)) * (1 + 1e-9) + 1e-12 * sqrt(f2));
    return true;
}

static bool type_compatible(int cand_type, int point_type)
{
    return cand_type < 0 || point_type < 0 || cand_type == point_type;
}

static bool compatible(const cand *c, size_t j)
{
    return (c->points >> j) & 1;
}

/* Whether candidate r lies within max_extent of every candidate assign (ranks, or MISSING /
 * UNDECIDED) holds. */
static bool within_extent(const search *s, const int *assign, size_t r)
{
    if (s->max_extent2 == INFINITY)
        return true;
    const cand *c = &s->c[r];
    for (size_t j = 0; j < s->m; j++)
        if (assign[j] >= 0) {
            double dx = s->c[assign[j]].x - c->x, dy = s->c[assign[j]].y - c->y;
            if (dx * dx + dy * dy > s->max_extent2)
                return false;
        }
    return true;
}

/* What a node must reach, in the units the bounds use: F without its constant part
 * mu (m - dim - 1), so that an observed point adds its confidence and a missing one -mu. */
static double bound_of(const search *s)
{
    return (s->have_best && s->best_F > s->floor_F ? s->best_F : s->floor_F) - s->offset;
}

static double tol_of(double bound)
{
    return isfinite(bound) ? TOL * (1 + fabs(bound)) : 0;
}

/* Whether the caller's work limit is reached (then, and ever after, every step returns). */
static bool over_limit(search *s)
{
    if (!s->over && s->max_fits > 0 && s->fits_before + s->fits > s->max_fits)
        s->over = true;
    return s->over;
}

/* ---- the objective, shared by both searches -------------------------------------------- */

/* F of a complete assignment (ranks, or MISSING). False when it has none. */
static bool evaluate(search *s, const int *assign, double *F, double *conf_sum)
{
    double z[PF_MAX_PARTS][2];
    unsigned char obs[PF_MAX_PARTS];
    double conf = 0, score;
    for (size_t j = 0; j < s->m; j++) {
        if (assign[j] >= 0 && !within_extent(s, assign, (size_t)assign[j]))
            return false;
        obs[j] = assign[j] >= 0;
        if (obs[j]) {
            const cand *c = &s->c[assign[j]];
            z[j][0] = c->x;
            z[j][1] = c->y;
            conf += c->conf;
        } else {
            z[j][0] = z[j][1] = 0;
        }
    }
    s->fits++;
    s->leaves++;
    double scale;
    if (pf__shape_score(s->shape, (const double(*)[2])z, obs, &score, &scale) != PF_OK ||
        !isfinite(score) || (s->scale_range && !(scale >= s->min_scale && scale <= s->max_scale)))
        return false;
    *F = s->beta * conf + score;
    *conf_sum = conf;
    return isfinite(*F);
}

static bool lex_less(const ptrdiff_t *a, const ptrdiff_t *b, size_t m)
{
    for (size_t j = 0; j < m; j++) {
        size_t x = a[j] < 0 ? SIZE_MAX : (size_t)a[j], y = b[j] < 0 ? SIZE_MAX : (size_t)b[j];
        if (x != y)
            return x < y;
    }
    return false;
}

/* An assignment (ranks, or MISSING) as the caller sees it: candidates by their indices, a
 * missing point where the fitted map puts it. */
static void make_detection(const search *s, const int *assign, double F, double conf,
                           pf_detection *det)
{
    memset(det, 0, sizeof *det);
    det->objective = F;
    det->confidence = conf;
    double z[PF_MAX_PARTS][2];
    unsigned char obs[PF_MAX_PARTS];
    for (size_t j = 0; j < s->m; j++) {
        obs[j] = assign[j] >= 0;
        z[j][0] = obs[j] ? s->c[assign[j]].x : 0;
        z[j][1] = obs[j] ? s->c[assign[j]].y : 0;
    }
    pf__shape_fit(s->shape, (const double(*)[2])z, obs, &det->fit); /* scored before */
    const pf_affine_result *a = &det->fit.affine;
    for (size_t j = 0; j < PF_MAX_PARTS; j++)
        det->candidate[j] = -1;
    for (size_t j = 0; j < s->m; j++) {
        if (obs[j]) {
            det->candidate[j] = (ptrdiff_t)s->c[assign[j]].index;
            det->points[j][0] = z[j][0];
            det->points[j][1] = z[j][1];
        } else {
            for (size_t row = 0; row < 2; row++) {
                double v = a->map[row][s->dim];
                for (size_t k = 0; k < s->dim; k++)
                    v += a->map[row][k] * s->shape->x[j][k];
                det->points[j][row] = v;
            }
        }
    }
}

static void leaf(search *s, const int *assign)
{
    double F, conf;
    if (!evaluate(s, assign, &F, &conf) || F < s->floor_F)
        return;
    ptrdiff_t v[PF_MAX_PARTS];
    for (size_t j = 0; j < s->m; j++)
        v[j] = assign[j] >= 0 ? (ptrdiff_t)s->c[assign[j]].index : -1;
    if (s->have_best && (F < s->best_F || (F == s->best_F && !lex_less(v, s->best, s->m))))
        return;
    if (s->accept || s->min_rigidity > 0) {
        /* Only for an assignment that would be the best: these tests are the costly part of
         * a leaf, and refusing one changes no bound. */
        pf_detection det;
        make_detection(s, assign, F, conf, &det);
        if (s->min_rigidity > 0 &&
            pf__rigidity(s->dim, (const double(*)[4])det.fit.affine.map,
                         (const double(*)[3])s->frame) < s->min_rigidity)
            return;
        if (s->accept && !s->accept(&det, s->accept_user))
            return;
    }
    s->have_best = true;
    s->best_F = F;
    memcpy(s->best, v, sizeof v);
    memcpy(s->best_assign, assign, s->m * sizeof *assign);
    s->best_conf = conf;
}

/* ---- brute force ---------------------------------------------------------------------- */

static bool seed_within(const search *s, const int *assign);

static void brute(search *s, int *assign, size_t j, size_t n_missing)
{
    if (over_limit(s))
        return;
    if (j == s->m) {
        if (seed_within(s, assign))
            leaf(s, assign);
        return;
    }
    for (size_t r = 0; r < s->n; r++) {
        if (s->used[r] || !compatible(&s->c[r], j))
            continue;
        s->used[r] = 1;
        assign[j] = (int)r;
        brute(s, assign, j + 1, n_missing);
        s->used[r] = 0;
    }
    if (n_missing < s->max_missing) {
        assign[j] = MISSING;
        brute(s, assign, j + 1, n_missing + 1);
    }
    assign[j] = UNDECIDED;
}

/* ---- bounds ---------------------------------------------------------------------------- */

/* The best total of the undecided points' contributions g (beta x best confidence, -INFINITY
 * when none may be taken), each replaceable by -mu while at most k_left are missing. */
static inline __attribute__((always_inline)) double completion(const double *g, size_t n,
                                                                size_t k_left, double mu)
{
    double gain[PF_MAX_PARTS], sum = 0;
    size_t n_gain = 0, impossible = 0;
    for (size_t i = 0; i < n; i++) {
        if (g[i] == -INFINITY) {
            impossible++;
            continue;
        }
        sum += g[i];
        if (-mu > g[i])
            gain[n_gain++] = -mu - g[i];
    }
    if (impossible > k_left)
        return -INFINITY;
    sum -= mu * (double)impossible;
    k_left -= impossible;
    /* Take the k_left largest gains. */
    for (size_t i = 0; i < n_gain && i < k_left; i++) {
        size_t best = i;
        for (size_t k = i + 1; k < n_gain; k++)
            if (gain[k] > gain[best])
                best = k;
        double t = gain[i];
        gain[i] = gain[best];
        gain[best] = t;
        sum += gain[i];
    }
    return sum;
}

/* The best confidence model point j may take above-floor in list l (unused), as beta x conf. */
static double cap_of(const search *s, list l)
{
    for (size_t k = 0; k < l.len; k++)
        if (!s->used[l.item[k]])
            return s->beta * s->c[l.item[k]].conf;
    return -INFINITY;
}

/* The ranks point j may take, ranked below floor (all when there is none). */
static list compat_after(const search *s, size_t j, bool has_floor, size_t floor_rank)
{
    const size_t *a = s->compat + j * s->n;
    size_t len = s->compat_len[j];
    if (!has_floor)
        return (list){a, len};
    size_t lo = 0, hi = len; /* first item > floor_rank */
    while (lo < hi) {
        size_t mid = (lo + hi) / 2;
        if (a[mid] <= floor_rank)
            lo = mid + 1;
        else
            hi = mid;
    }
    return (list){a + lo, len - lo};
}

/* ---- fits of model subsets (cached: the model part of a fit depends only on which points) - */

static void subset_fill(const pf_shape *shape, uint32_t mask, pf__subset *e)
{
    memset(e, 0, sizeof *e);
    e->mask = mask;
    double zero[PF_MAX_PARTS][2];
    unsigned char obs[PF_MAX_PARTS];
    for (size_t j = 0; j < shape->m; j++) {
        zero[j][0] = zero[j][1] = 0;
        obs[j] = (mask >> j) & 1u;
    }
    pf__affine f;
    e->ok = pf__affine_solve(shape->dim, shape->m, (const double(*)[3])shape->x,
                             (const double(*)[2])zero, obs, shape->weight,
                             PF__AFFINE_BOUNDS | PF__AFFINE_SINGULAR_MAP_OK, &f) == PF_OK;
    if (e->ok) {
        e->W = f.weight_sum;
        memcpy(e->xbar, f.centroid, sizeof e->xbar);
        memcpy(e->Minv, f.scatter_inv, sizeof e->Minv);
        /* A margin for rounding: a smaller lambda only widens the discs. */
        double tr = 0;
        for (size_t a = 0; a < shape->dim; a++)
            tr += 1 / e->Minv[a][a];
        e->lambda = f.lambda_min - 1e-12 * tr;
    }
}

/* Point j's cap below rank r, for r rising through a loop: *pos (from 0) follows r along j's
 * list instead of searching it anew (compat_after and cap_of in one). */
static double cap_after(const search *s, size_t j, size_t r, size_t *pos)
{
    const size_t *a = s->compat + j * s->n;
    size_t len = s->compat_len[j];
    while (*pos < len && a[*pos] <= r)
        ++*pos;
    return cap_of(s, (list){a + *pos, len - *pos});
}

/* completion() for an untyped search, with no candidate taken twice: n undecided points, point
 * i taking an unused candidate ranked below floor[i] (SIZE_MAX: anywhere), none the rank skip.
 * Their choices are nested sets (suffixes of the ranks), so candidates can be taken by
 * distinct points iff, in rank order, the i-th of them ranks below at least i + 1 floors
 * (Hall's condition). Taking candidates in rank order whenever that still holds is the
 * greedy of a matroid (the transversal one): its first p picks are the best p, so the best
 * total with any number missing is exact. It is at most completion() of the points' caps, and
 * often less: there every point counts the same best candidate. (With part types the sets are
 * not nested; a matching per candidate, and a bound distinct within each type, each cost the
 * detector's searches more than they saved.) */
static double distinct_completion(const search *s, const size_t *floor, size_t n, size_t skip,
                                  size_t k_left)
{
    size_t above[PF_MAX_PARTS]; /* floor + 1 (0 for none), ascending */
    for (size_t i = 0; i < n; i++) {
        size_t v = floor[i] == SIZE_MAX ? 0 : floor[i] + 1, k = i;
        for (; k > 0 && above[k - 1] > v; k--)
            above[k] = above[k - 1];
        above[k] = v;
    }
    double sum = 0;
    size_t taken = 0, open = 0; /* open: the points whose floor rank r is below */
    for (size_t r = n ? above[0] : s->n; r < s->n && taken < n; r++) {
        if (s->used[r] || r == skip)
            continue;
        double v = s->beta * s->c[r].conf;
        if (v <= -s->mu && taken + k_left >= n)
            break; /* missing is worth more, from here on */
        while (open < n && above[open] <= r)
            open++;
        if (taken < open) {
            sum += v;
            taken++;
        }
    }
    if (taken + k_left < n)
        return -INFINITY;
    return sum - s->mu * (double)(n - taken);
}

/* The model side of the fit of a set of points: from the model's table, or a small cache. */
static const pf__subset *subset_of(search *s, uint32_t mask, pf__subset *scratch)
{
    if (s->shape->subsets)
        return &s->shape->subsets[mask];
    uint32_t h = (mask * 2654435761u) & (CACHE_SIZE - 1);
    pf__subset *e = scratch;
    for (size_t probe = 0; probe < 16; probe++) {
        size_t k = (h + probe) & (CACHE_SIZE - 1);
        if (s->cache_used[k] && s->cache[k].mask == mask)
            return &s->cache[k];
        if (!s->cache_used[k]) {
            s->cache_used[k] = 1;
            e = &s->cache[k];
            break;
        }
    }
    subset_fill(s->shape, mask, e);
    return e;
}

/* The scale range's part in the bounds (see the top): every completion that can still win has
 * r + lambda delta^2 <= 2 Gamma scale^2 <= 2 Gamma max_scale^2 (scale^2 = sigma_1 sigma_2 is at
 * most the mean singular value squared), and its mean singular value within delta of abar.
 * Tightens *dmax and *smax; false when no completion can have a scale in range. */
static bool scale_range_bounds(const search *s, double lambda, double gamma, double abar,
                               double r, double *dmax, double *smax)
{
    if (isfinite(s->max_scale)) {
        double cap2 = s->max_scale * s->max_scale * (1 + 1e-9);
        double room = 2 * gamma * cap2 - r;
        if (room < 0)
            return false;
        /* (Comparisons, not fmin, which is a library call here; nothing is NaN.) */
        double reach = lambda > 0 ? sqrt(room / lambda) * (1 + 1e-9) : INFINITY;
        if (reach < *dmax)
            *dmax = reach;
        if (cap2 < *smax)
            *smax = cap2;
    }
    if (abar * (1 - 1e-9) - *dmax > s->max_scale * (1 + 1e-9) ||
        abar * (1 + 1e-9) + *dmax < s->min_scale * (1 - 1e-9))
        return false;
    return true;
}

/* The partial fit of the observed points of a state: L, t, residual, mean singular value. */
typedef struct pfit {
    const pf__subset *sub;
    double L[2][3], t[2], r, abar;
} pfit;

static bool partial_fit(search *s, const state *st, pfit *out, pf__subset *scratch)
{
    uint32_t mask = 0;
    for (size_t j = 0; j < s->m; j++)
        if (st->assign[j] >= 0)
            mask |= 1u << j;
    const pf__subset *sub = subset_of(s, mask, scratch);
    if (!sub->ok)
        return false;
    s->fits++;
    const pf_shape *sh = s->shape;
    size_t d = s->dim;
    double zbar[2] = {0, 0};
    for (size_t j = 0; j < s->m; j++)
        if (st->assign[j] >= 0) {
            const cand *c = &s->c[st->assign[j]];
            zbar[0] += sh->weight[j] * c->x;
            zbar[1] += sh->weight[j] * c->y;
        }
    zbar[0] /= sub->W;
    zbar[1] /= sub->W;
    double B[2][3] = {{0}};
    for (size_t j = 0; j < s->m; j++)
        if (st->assign[j] >= 0) {
            const cand *c = &s->c[st->assign[j]];
            double e0 = c->x - zbar[0], e1 = c->y - zbar[1];
            for (size_t a = 0; a < d; a++) {
                double dx = sh->x[j][a] - sub->xbar[a];
                B[0][a] += sh->weight[j] * e0 * dx;
                B[1][a] += sh->weight[j] * e1 * dx;
            }
        }
    for (size_t row = 0; row < 2; row++) {
        out->t[row] = zbar[row];
        for (size_t a = 0; a < 3; a++) {
            double v = 0;
            if (a < d)
                for (size_t k = 0; k < d; k++)
                    v += B[row][k] * sub->Minv[k][a];
            out->L[row][a] = v;
        }
        for (size_t a = 0; a < d; a++)
            out->t[row] -= out->L[row][a] * sub->xbar[a];
    }
    double r = 0;
    for (size_t j = 0; j < s->m; j++)
        if (st->assign[j] >= 0) {
            const cand *c = &s->c[st->assign[j]];
            double e0 = c->x - out->t[0], e1 = c->y - out->t[1];
            for (size_t a = 0; a < d; a++) {
                e0 -= out->L[0][a] * sh->x[j][a];
                e1 -= out->L[1][a] * sh->x[j][a];
            }
            r += sh->weight[j] * (e0 * e0 + e1 * e1);
        }
    double fro2, prod = pf__map_area(d, (const double(*)[3])out->L, &fro2);
    out->sub = sub;
    /* Margins for rounding: a smaller residual and a larger abar only widen the discs. */
    out->r = r * (1 - 1e-12);
    out->abar = 0.5 * sqrt(fro2 + 2 * prod) * (1 + 1e-12) + 1e-300;
    return true;
}

/* ---- phase 2: completing an assignment ------------------------------------------------- */

/* The grid cells a disc of rho2 around (px, py) touches, x0..x1 by y0..y1; false for none. A
 * candidate in the disc lies in one of them: the cells' bounds and the candidates' cells
 * (build_grid) are rounded differently, by an ulp, but every disc carries a relative margin
 * of 1e-9. Truncation equals floor wherever it matters (negatives clamp to 0). */
typedef struct cell_box {
    size_t x0, x1, y0, y1;
} cell_box;

static inline __attribute__((always_inline)) bool disc_cells(const search *s, double px,
                                                             double py, double rho2,
                                                             cell_box *b)
{
    double rho = sqrt(rho2);
    double fx0 = (px - rho - s->gx0) * s->inv_cell, fx1 = (px + rho - s->gx0) * s->inv_cell;
    double fy0 = (py - rho - s->gy0) * s->inv_cell, fy1 = (py + rho - s->gy0) * s->inv_cell;
    if (fx1 < 0 || fy1 < 0 || fx0 >= (double)s->gw || fy0 >= (double)s->gh)
        return false;
    b->x0 = fx0 < 0 ? 0 : (size_t)fx0;
    b->y0 = fy0 < 0 ? 0 : (size_t)fy0;
    b->x1 = fx1 >= (double)s->gw ? s->gw - 1 : (size_t)fx1;
    b->y1 = fy1 >= (double)s->gh ? s->gh - 1 : (size_t)fy1;
    return true;
}

static void gather_grid(const search *s, size_t j, list from, double px, double py, double rho2,
                        size_t *out, size_t *n_out)
{
    /* Which cells the disc touches; fall back to the list when that is not fewer. */
    cell_box b;
    if (!disc_cells(s, px, py, rho2, &b)) {
        *n_out = 0;
        return;
    }
    size_t n = 0;
    double cells = (double)(b.x1 - b.x0 + 1) * (double)(b.y1 - b.y0 + 1);
    size_t floor_rank = from.len ? from.item[0] : SIZE_MAX; /* items are > the real floor */
    if (cells * 2 >= (double)from.len) {
        for (size_t k = 0; k < from.len; k++) {
            const cand *c = &s->c[from.item[k]];
            double dx = c->x - px, dy = c->y - py;
            if (!s->used[from.item[k]] && dx * dx + dy * dy <= rho2)
                out[n++] = from.item[k];
        }
        *n_out = n;
        return;
    }
    for (size_t gy = b.y0; gy <= b.y1; gy++)
        for (size_t gx = b.x0; gx <= b.x1; gx++) {
            size_t k = gy * s->gw + gx;
            for (size_t q = s->cell_start[k]; q < s->cell_start[k + 1]; q++) {
                size_t rank = s->cell_item[q];
                if (rank < floor_rank || s->used[rank])
                    continue;
                const cand *c = &s->c[rank];
                double dx = c->x - px, dy = c->y - py;
                if (dx * dx + dy * dy <= rho2 && compatible(c, j))
                    out[n++] = rank;
            }
        }
    /* Back to rank order (the cells' items each are, so this is a merge of short runs). */
    for (size_t i = 1; i < n; i++)
        for (size_t k = i; k > 0 && out[k] < out[k - 1]; k--) {
            size_t t = out[k];
            out[k] = out[k - 1];
            out[k - 1] = t;
        }
    *n_out = n;
}

static void complete(search *s, state *st, list *lists, size_t depth, const pfit *fit);

/* Undecided points' lists at a node: inherited, or from the floors at the root. */
static void node(search *s, state *st, list *parent, size_t depth)
{
    if (over_limit(s))
        return;
    size_t m = s->m;
    size_t undecided[PF_MAX_PARTS], nu = 0;
    for (size_t j = 0; j < m; j++)
        if (st->assign[j] == UNDECIDED)
            undecided[nu++] = j;
    if (nu == 0) {
        leaf(s, st->assign);
        return;
    }
    list lists[PF_MAX_PARTS];
    for (size_t i = 0; i < nu; i++) {
        size_t j = undecided[i];
        lists[j] = parent ? parent[j] : compat_after(s, j, st->has_floor[j], st->floor_rank[j]);
    }
    double bound = bound_of(s), tol = tol_of(bound);
    double g[PF_MAX_PARTS], value[PF_MAX_PARTS];
    for (size_t i = 0; i < nu; i++)
        g[i] = cap_of(s, lists[undecided[i]]);
    size_t k_left = s->max_missing - st->n_missing;
    double base = s->beta * st->conf - s->mu * (double)st->n_missing;
    double ub = base + completion(g, nu, k_left, s->mu);
    /* Untyped and straight from a seed, the lists are the ranks below the floors. */
    double distinct = INFINITY;
    if (s->untyped && !parent) {
        size_t floor[PF_MAX_PARTS];
        for (size_t i = 0; i < nu; i++)
            floor[i] = st->has_floor[undecided[i]] ? st->floor_rank[undecided[i]] : SIZE_MAX;
        distinct = base + distinct_completion(s, floor, nu, SIZE_MAX, k_left);
        if (distinct < ub)
            ub = distinct;
    }
    if (ub < bound - tol)
        return;

    /* Geometry, when the partial fit exists and there is a finite best to beat. */
    pfit f;
    pf__subset scratch;
    if (isfinite(bound) && partial_fit(s, st, &f, &scratch)) {
        double gamma = ub - bound + tol;
        double lambda = f.sub->lambda, abar = f.abar, r = f.r;
        int round = -1;
again:
        round++;
        double smax = INFINITY, dmax = INFINITY;
        if (lambda > 2 * gamma) {
            double a = lambda - 2 * gamma;
            double disc = lambda * (2 * gamma * abar * abar - r) + 2 * gamma * r;
            if (disc < 0)
                return; /* no completion reaches the best */
            dmax = (2 * gamma * abar + sqrt(disc)) / a;
            smax = (abar + dmax) * (abar + dmax);
        }
        if (s->scale_range && !scale_range_bounds(s, lambda, gamma, abar, r, &dmax, &smax))
            return;
        if (s->shape->orient_sign != 0 && isfinite(dmax)) {
            pf__affine pa;
            memset(&pa, 0, sizeof pa);
            pa.dim = s->dim;
            memcpy(pa.L, f.L, sizeof pa.L);
            double margin;
            const pf_shape *sh = s->shape;
            int o = pf__affine_orientation(&pa, sh->x[sh->orient[0]], sh->x[sh->orient[1]],
                                           sh->x[sh->orient[2]], &margin);
            if (o != sh->orient_sign && dmax * s->orient_norm * (1 + 1e-9) < margin)
                return;
        }
        if (isfinite(dmax) && !may_accept_near(s, (const double(*)[3])f.L, dmax))
            return;
        if (isfinite(smax)) {
            double budget = 2 * gamma * smax - r;
            if (budget < 0)
                budget = 0;
            const pf__subset *sub = f.sub;
            for (size_t i = 0; i < nu; i++) {
                size_t j = undecided[i];
                const double *x = s->shape->x[j];
                double px = f.t[0], py = f.t[1], dx[3] = {0, 0, 0}, q = 0;
                for (size_t a = 0; a < s->dim; a++) {
                    px += f.L[0][a] * x[a];
                    py += f.L[1][a] * x[a];
                    dx[a] = x[a] - sub->xbar[a];
                }
                for (size_t a = 0; a < s->dim; a++)
                    for (size_t b = 0; b < s->dim; b++)
                        q += dx[a] * sub->Minv[a][b] * dx[b];
                double w = s->shape->weight[j];
                double h = 1 / sub->W + (q > 0 ? q : 0);
                double rho2 = budget * (1 + w * h) / w * (1 + 1e-9);
                size_t *out = s->pool + (depth * m + j) * s->n, n_out;
                gather_grid(s, j, lists[j], px, py, rho2, out, &n_out);
                lists[j] = (list){out, n_out};
                /* What the point may add at most: the completion adds at most nu points, each
                 * raising the residual by w e^2 / (1 + nu w h) at least (the fit's curvature
                 * shared among them: r_{P+Q} - r_P >= sum_q min_dA [|dA|_M^2 / nu +
                 * w_q |e_q - dA x_q|^2]), its chi2 by that over S_max at least. */
                double pen = w / (2 * smax * (1 + (double)nu * w * h)) * (1 - 1e-9);
                double best = -INFINITY;
                for (size_t k = 0; k < n_out; k++) {
                    const cand *c = &s->c[out[k]];
                    if (s->beta * c->conf <= best)
                        break; /* in rank order */
                    double ex = c->x - px, ey = c->y - py;
                    double v = s->beta * c->conf - pen * (ex * ex + ey * ey);
                    if (!s->used[out[k]] && v > best)
                        best = v;
                }
                value[i] = best;
            }
            if (base - r / (2 * smax) + completion(value, nu, k_left, s->mu) < bound - tol)
                return;
            /* Less slack in the confidences (the slack that bounds the scale must come from
             * them alone): filter the lists again. */
            for (size_t i = 0; i < nu; i++)
                g[i] = cap_of(s, lists[undecided[i]]);
            ub = base + completion(g, nu, k_left, s->mu);
            if (distinct < ub)
                ub = distinct;
            if (ub < bound - tol)
                return;
            if (round == 0 && ub - bound + tol < 0.5 * gamma) {
                gamma = ub - bound + tol;
                goto again;
            }
        }
        complete(s, st, lists, depth, &f);
        return;
    }
    complete(s, st, lists, depth, NULL);
}

/* What a node's partial fit says of the child that observes point j at a candidate z: adding
 * j with weight w moves the weighted least-squares map by a rank-one update, whose linear part
 * is L' = L + kappa (z - A x_j) (M^-1 (x_j - xbar))^T with kappa = w / (1 + w h), and raises
 * the residual to exactly r + kappa |z - A x_j|^2. So the child's first test in node() - can
 * any completion still reach the best, scale-wise - is taken here, without its own fit. */
typedef struct child_test {
    bool on;
    double px, py, kappa, md[3], lambda;
} child_test;

static child_test child_test_of(search *s, const state *st, const pfit *fit, size_t j)
{
    child_test ct;
    memset(&ct, 0, sizeof ct);
    if (!fit)
        return ct;
    uint32_t mask = 1u << j;
    for (size_t q = 0; q < s->m; q++)
        if (st->assign[q] >= 0)
            mask |= 1u << q;
    pf__subset scratch;
    const pf__subset *child = subset_of(s, mask, &scratch);
    const pf__subset *sub = fit->sub;
    if (!child->ok)
        return ct;
    const double *x = s->shape->x[j];
    double dx[3] = {0, 0, 0}, q = 0;
    ct.px = fit->t[0];
    ct.py = fit->t[1];
    for (size_t a = 0; a < s->dim; a++) {
        ct.px += fit->L[0][a] * x[a];
        ct.py += fit->L[1][a] * x[a];
        dx[a] = x[a] - sub->xbar[a];
    }
    for (size_t a = 0; a < s->dim; a++) {
        for (size_t b = 0; b < s->dim; b++)
            ct.md[a] += sub->Minv[a][b] * dx[b];
        q += dx[a] * ct.md[a];
    }
    double w = s->shape->weight[j], h = 1 / sub->W + (q > 0 ? q : 0);
    ct.kappa = w / (1 + w * h);
    ct.lambda = child->lambda;
    ct.on = true;
    return ct;
}

/* False when the child observing the point at c cannot reach the best: node()'s scale test
 * with the child's residual and map, and a slack gamma at least the child's. */
static bool child_may_win(search *s, const child_test *ct, const pfit *fit, const cand *c,
                          double gamma)
{
    if (!ct->on || !(ct->lambda > 2 * gamma))
        return true;
    s->fits++; /* the child's map, by the update */
    double ex = c->x - ct->px, ey = c->y - ct->py;
    double L[2][3];
    for (size_t a = 0; a < 3; a++) {
        L[0][a] = fit->L[0][a] + ct->kappa * ex * ct->md[a];
        L[1][a] = fit->L[1][a] + ct->kappa * ey * ct->md[a];
    }
    double fro2, prod = pf__map_area(s->dim, (const double(*)[3])L, &fro2);
    /* Margins as partial_fit's, wider: a smaller residual and a larger abar only let more
     * children through. */
    double abar = 0.5 * sqrt(fro2 + 2 * prod) * (1 + 1e-9) + 1e-300;
    double r = (fit->r + ct->kappa * (ex * ex + ey * ey)) * (1 - 1e-9);
    double lambda = ct->lambda;
    return lambda * (2 * gamma * abar * abar - r) + 2 * gamma * r >= 0;
}

/* Branches on the undecided point with the fewest choices. */
static void complete(search *s, state *st, list *lists, size_t depth, const pfit *fit)
{
    size_t m = s->m, best_j = m, best_len = SIZE_MAX;
    for (size_t j = 0; j < m; j++)
        if (st->assign[j] == UNDECIDED && lists[j].len < best_len) {
            best_len = lists[j].len;
            best_j = j;
        }
    size_t j = best_j;
    list l = lists[j];
    size_t k_left = s->max_missing - st->n_missing;
    /* The bound without j, to price each choice for it. */
    double g[PF_MAX_PARTS];
    size_t nu = 0;
    for (size_t i = 0; i < m; i++)
        if (st->assign[i] == UNDECIDED && i != j)
            g[nu++] = cap_of(s, lists[i]);
    child_test ct = child_test_of(s, st, fit, j);
    for (size_t k = 0; k < l.len; k++) {
        size_t rank = l.item[k];
        if (s->used[rank] || !within_extent(s, st->assign, rank))
            continue;
        double bound = bound_of(s), tol = tol_of(bound);
        double ub = s->beta * (st->conf + s->c[rank].conf) - s->mu * (double)st->n_missing +
                    completion(g, nu, k_left, s->mu);
        if (ub < bound - tol)
            break; /* the rest have lower confidence */
        if (!child_may_win(s, &ct, fit, &s->c[rank], ub - bound + tol))
            continue;
        if (over_limit(s))
            return;
        s->used[rank] = 1;
        st->assign[j] = (int)rank;
        st->conf += s->c[rank].conf;
        node(s, st, lists, depth + 1);
        st->conf -= s->c[rank].conf;
        st->assign[j] = UNDECIDED;
        s->used[rank] = 0;
        /* Other points' caps may have been taken by this rank: recompute. */
        nu = 0;
        for (size_t i = 0; i < m; i++)
            if (st->assign[i] == UNDECIDED && i != j)
                g[nu++] = cap_of(s, lists[i]);
    }
    if (k_left > 0) {
        double bound = bound_of(s), tol = tol_of(bound);
        double ub = s->beta * st->conf - s->mu * (double)(st->n_missing + 1) +
                    completion(g, nu, k_left - 1, s->mu);
        if (ub >= bound - tol) {
            st->assign[j] = MISSING;
            st->n_missing++;
            node(s, st, lists, depth + 1);
            st->n_missing--;
            st->assign[j] = UNDECIDED;
        }
    }
}

/* ---- phase 1: seeds ------------------------------------------------------------------- */

typedef struct seed {
    size_t t;                    /* members */
    size_t rank[4];
    size_t point[4];
    double basis[3][3];          /* orthonormal directions of the members' span */
    size_t n_basis;
    size_t level[PF_MAX_PARTS];  /* prefix length a point became dependent at; 0 = not yet */
} seed;

/* Model point j less the first member, less its part in the members' span, into v; its length. */
static double off_span(const search *s, const seed *sd, size_t j, double v[3])
{
    const double *o = s->shape->x[sd->point[0]], *x = s->shape->x[j];
    for (size_t a = 0; a < 3; a++)
        v[a] = x[a] - o[a];
    for (size_t k = 0; k < sd->n_basis; k++) {
        double p = v[0] * sd->basis[k][0] + v[1] * sd->basis[k][1] + v[2] * sd->basis[k][2];
        for (size_t a = 0; a < 3; a++)
            v[a] -= p * sd->basis[k][a];
    }
    return sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
}

static double distance_to_span(const search *s, const seed *sd, size_t j)
{
    double v[3];
    return off_span(s, sd, j, v);
}

/* The seed's independence threshold tau, in model units. */
static double seed_tau(const pf_shape *shape)
{
    double rms = 0, cen[3] = {0, 0, 0};
    for (size_t j = 0; j < shape->m; j++)
        for (size_t a = 0; a < 3; a++)
            cen[a] += shape->x[j][a] / (double)shape->m;
    for (size_t j = 0; j < shape->m; j++)
        for (size_t a = 0; a < 3; a++)
            rms += (shape->x[j][a] - cen[a]) * (shape->x[j][a] - cen[a]) / (double)shape->m;
    return TAU * sqrt(rms);
}

/* Where the model's table of span dependents holds the members' points p_1 .. p_t (t <= dim):
 * the tables of t = 1, 2, ... one after another, each by the points' base-m digits. */
static size_t dependents_key(size_t m, const size_t *points, size_t t)
{
    size_t offset = 0, key = 0, power = 1;
    for (size_t u = 1; u < t; u++) {
        power *= m;
        offset += power;
    }
    for (size_t k = 0; k < t; k++)
        key = key * m + points[k];
    return offset + key;
}

/* The model points within tau of the span of the seed's members, as a mask: from the model's
 * table, else computed. */
static uint32_t span_dependents(const search *s, const seed *sd)
{
    if (s->shape->dependents)
        return s->shape->dependents[dependents_key(s->m, sd->point, sd->t)];
    uint32_t mask = 0;
    for (size_t q = 0; q < s->m; q++)
        if (distance_to_span(s, sd, q) <= s->tau)
            mask |= 1u << q;
    return mask;
}

/* The cap of a point already dependent on the seed: it may only take candidates ranked below
 * the member it became dependent at. */
static double dependent_cap(const search *s, const seed *sd, size_t j)
{
    return cap_of(s, compat_after(s, j, true, sd->rank[sd->level[j] - 1]));
}

/* Floors for a state from the seed: dependent points rank below the member they became
 * dependent at, the others below the last member. */
static void seed_floors(const search *s, const seed *sd, state *st)
{
    for (size_t j = 0; j < s->m; j++) {
        if (st->assign[j] != UNDECIDED)
            continue;
        size_t u = sd->level[j] ? sd->level[j] : sd->t;
        st->has_floor[j] = u > 0;
        st->floor_rank[j] = u > 0 ? sd->rank[u - 1] : 0;
    }
}

static void add_member(const search *s, seed *sd, size_t rank, size_t j)
{
    sd->rank[sd->t] = rank;
    sd->point[sd->t] = j;
    sd->t++;
    if (sd->t > 1 && !s->shape->dependents) { /* the basis is only for span_dependents */
        double v[3], len = off_span(s, sd, j, v);
        for (size_t a = 0; a < 3; a++)
            sd->basis[sd->n_basis][a] = v[a] / len;
        sd->n_basis++;
    }
}

/* Where the seed's member number t (from 0) must rank below. */
static size_t member_limit(const search *s, size_t t)
{
    return t < s->seed_members ? s->seed_limit : s->n;
}

/* Whether an assignment's seed (see the top) has its first seed_members members among the first
 * seed_limit ranks. */
static bool seed_within(const search *s, const int *assign)
{
    if (s->seed_limit >= s->n)
        return true;
    seed sd;
    memset(&sd, 0, sizeof sd);
    unsigned char seen[PF_MAX_PARTS] = {0};
    while (sd.t < s->seed_members) {
        size_t j_next = s->m; /* the next observed point in rank order */
        for (size_t j = 0; j < s->m; j++)
            if (assign[j] >= 0 && !seen[j] && (j_next == s->m || assign[j] < assign[j_next]))
                j_next = j;
        if (j_next == s->m)
            break;
        seen[j_next] = 1;
        if (sd.t > 0 && (span_dependents(s, &sd) >> j_next & 1u))
            continue; /* dependent: not a member */
        if ((size_t)assign[j_next] >= s->seed_limit)
            return false;
        add_member(s, &sd, (size_t)assign[j_next], j_next);
    }
    return true;
}

/* ---- the first look at a complete seed ------------------------------------------------- */

/* Inverse of a d x d matrix (d <= 3) by cofactors; false if singular. */
static bool invert(size_t d, const double a[3][3], double out[3][3])
{
    if (d == 2) {
        double det = a[0][0] * a[1][1] - a[0][1] * a[1][0];
        if (det == 0)
            return false;
        out[0][0] = a[1][1] / det;
        out[0][1] = -a[0][1] / det;
        out[1][0] = -a[1][0] / det;
        out[1][1] = a[0][0] / det;
        return true;
    }
    double c00 = a[1][1] * a[2][2] - a[1][2] * a[2][1], c01 = a[1][2] * a[2][0] - a[1][0] * a[2][2];
    double c02 = a[1][0] * a[2][1] - a[1][1] * a[2][0];
    double det = a[0][0] * c00 + a[0][1] * c01 + a[0][2] * c02;
    if (det == 0)
        return false;
    out[0][0] = c00 / det;
    out[1][0] = c01 / det;
    out[2][0] = c02 / det;
    out[0][1] = (a[0][2] * a[2][1] - a[0][1] * a[2][2]) / det;
    out[1][1] = (a[0][0] * a[2][2] - a[0][2] * a[2][0]) / det;
    out[2][1] = (a[0][1] * a[2][0] - a[0][0] * a[2][1]) / det;
    out[0][2] = (a[0][1] * a[1][2] - a[0][2] * a[1][1]) / det;
    out[1][2] = (a[0][2] * a[1][0] - a[0][0] * a[1][2]) / det;
    out[2][2] = (a[0][0] * a[1][1] - a[0][1] * a[1][0]) / det;
    return true;
}

static void tuple_fill(const pf_shape *sh, const size_t *points, pf__tuple *tp)
{
    size_t d = sh->dim;
    memset(tp, 0, sizeof *tp);
    uint32_t mask = 0;
    for (size_t k = 0; k <= d; k++) {
        if (mask & (1u << points[k]))
            return; /* a point twice */
        mask |= 1u << points[k];
    }
    const double *o = sh->x[points[0]];
    double E[3][3] = {{0}};
    for (size_t a = 0; a < d; a++)
        for (size_t k = 0; k < d; k++)
            E[a][k] = sh->x[points[k + 1]][a] - o[a];
    const pf__subset *sub = &sh->subsets[mask];
    if (!sub->ok || !invert(d, (const double(*)[3])E, tp->Einv))
        return; /* ok stays false: the generic path decides */
    tp->ok = true;
    tp->lambda = sub->lambda;
    for (size_t j = 0; j < sh->m; j++) {
        double dx[3] = {0, 0, 0}, h = 0;
        for (size_t a = 0; a < d; a++) {
            tp->coef[j][a] = 0;
            for (size_t k = 0; k < d; k++)
                tp->coef[j][a] += tp->Einv[a][k] * (sh->x[j][k] - o[k]);
            dx[a] = sh->x[j][a] - sub->xbar[a];
        }
        for (size_t a = 0; a < d; a++)
            for (size_t b = 0; b < d; b++)
                h += dx[a] * sub->Minv[a][b] * dx[b];
        h = 1 / sub->W + (h > 0 ? h : 0);
        tp->q[j] = (1 + sh->weight[j] * h) / sh->weight[j];
    }
    const double *oa = sh->x[sh->orient[0]];
    for (size_t a = 0; a < d; a++)
        for (size_t col = 0; col < 2; col++) {
            double v = 0;
            for (size_t k = 0; k < d; k++)
                v += tp->Einv[a][k] * (sh->x[sh->orient[1 + col]][k] - oa[k]);
            tp->G[a][col] = v;
        }
}

/* The table of span_dependents(): for every seed of independent members, the points within tau
 * of their span, found as the search would (the same bases, in the same order). */
static void dependents_fill(const pf_shape *shape, uint32_t *table)
{
    search tmp;
    memset(&tmp, 0, sizeof tmp);
    tmp.shape = shape; /* without its table yet: add_member builds the bases */
    tmp.m = shape->m;
    tmp.tau = seed_tau(shape);
    size_t m = shape->m, count = 1;
    for (size_t t = 1; t <= shape->dim; t++) {
        count *= m;
        for (size_t key = 0; key < count; key++) {
            seed sd;
            memset(&sd, 0, sizeof sd);
            size_t points[4], rest = key;
            for (size_t k = t; k-- > 0;) {
                points[k] = rest % m;
                rest /= m;
            }
            bool independent = true;
            for (size_t k = 0; k < t && independent; k++) {
                independent = k == 0 || !(span_dependents(&tmp, &sd) >> points[k] & 1u);
                if (independent)
                    add_member(&tmp, &sd, 0, points[k]);
            }
            /* Seeds the search never makes (a member in the span of those before) stay 0. */
            table[dependents_key(m, points, t)] =
                independent ? span_dependents(&tmp, &sd) : 0;
        }
    }
}

enum pf_status pf__search_tables(pf_shape *shape)
{
    shape->subsets = NULL;
    shape->tuples = NULL;
    shape->dependents = NULL;
    if (shape->m > PF__TUPLE_MAX_M)
        return PF_OK;
    size_t n_sub = (size_t)1 << shape->m, n_tup = 1;
    for (size_t k = 0; k <= shape->dim; k++)
        n_tup *= shape->m;
    size_t n_dep = dependents_key(shape->m, (size_t[4]){0}, shape->dim + 1); /* all of t <= dim */
    shape->subsets = pf__malloc(n_sub, sizeof *shape->subsets);
    shape->tuples = pf__malloc(n_tup, sizeof *shape->tuples);
    uint32_t *dependents = pf__malloc(n_dep, sizeof *dependents);
    if (!shape->subsets || !shape->tuples || !dependents) {
        free(shape->subsets);
        free(shape->tuples);
        free(dependents);
        shape->subsets = NULL;
        shape->tuples = NULL;
        return PF_ERR_NOMEM;
    }
    for (size_t mask = 0; mask < n_sub; mask++)
        subset_fill(shape, (uint32_t)mask, &shape->subsets[mask]);
    for (size_t key = 0; key < n_tup; key++) {
        size_t points[4], rest = key;
        for (size_t k = shape->dim + 1; k-- > 0;) {
            points[k] = rest % shape->m;
            rest /= shape->m;
        }
        tuple_fill(shape, points, &shape->tuples[key]);
    }
    dependents_fill(shape, dependents);
    shape->dependents = dependents;
    return PF_OK;
}

static const pf__tuple *tuple_of(const search *s, const size_t *points)
{
    if (!s->shape->tuples)
        return NULL;
    size_t key = 0;
    for (size_t k = 0; k <= s->dim; k++)
        key = key * s->m + points[k];
    return &s->shape->tuples[key];
}

/* The most point j may add within the disc of rho2 around (px, py), over the candidates
 * ranked below floor_rank: beta conf - pen |z - (px, py)|^2, and beta conf alone into *cap;
 * -INFINITY for both if there is none. */
static double best_in_disc(const search *s, size_t j, size_t floor_rank, double px, double py,
                           double rho2, double pen, double *cap)
{
    *cap = -INFINITY;
    cell_box b;
    if (!disc_cells(s, px, py, rho2, &b))
        return -INFINITY;
    double best = -INFINITY;
    if ((double)(b.x1 - b.x0 + 1) * (double)(b.y1 - b.y0 + 1) * 2 >= (double)s->n) {
        list l = compat_after(s, j, true, floor_rank);
        for (size_t k = 0; k < l.len; k++) {
            const cand *c = &s->c[l.item[k]];
            if (s->beta * c->conf <= best)
                break; /* in rank order: no later one can do better */
            double dx = c->x - px, dy = c->y - py, e2 = dx * dx + dy * dy;
            if (s->used[l.item[k]] || e2 > rho2)
                continue;
            if (s->beta * c->conf > *cap)
                *cap = s->beta * c->conf;
            if (s->beta * c->conf - pen * e2 > best)
                best = s->beta * c->conf - pen * e2;
        }
        return best;
    }
    for (size_t gy = b.y0; gy <= b.y1; gy++)
        for (size_t gx = b.x0; gx <= b.x1; gx++) {
            size_t k = gy * s->gw + gx;
            for (size_t q = s->cell_start[k]; q < s->cell_start[k + 1]; q++) {
                size_t rank = s->cell_item[q];
                const cand *c = &s->c[rank];
                if (s->beta * c->conf <= best)
                    break; /* items are in rank order */
                if (rank <= floor_rank || s->used[rank])
                    continue;
                double dx = c->x - px, dy = c->y - py, e2 = dx * dx + dy * dy;
                if (e2 > rho2 || !compatible(c, j))
                    continue;
                if (s->beta * c->conf > *cap)
                    *cap = s->beta * c->conf;
                if (s->beta * c->conf - pen * e2 > best)
                    best = s->beta * c->conf - pen * e2;
            }
        }
    return best;
}

/* The last seed member's hypotheses: its model point j, the seed's tuple, the other points. */
typedef struct hyp {
    size_t j;
    bool prepared;
    const pf__tuple *tp;
    size_t n_others;
    size_t other[PF_MAX_PARTS];
    /* From prepare_hyp, what does not depend on the last member z = z1 + u: the parts of the
     * seed's map L and of the orientation triangle's image B that the other members make (u
     * adds u times the tuple's last row to each), each other point's predicted place less u
     * times its last coefficient, and its floor if it is dependent (SIZE_MAX: the last
     * member's rank). Summed in the order a whole product would be, so the same numbers. */
    const cand *z1;
    double L0[2][3], B0[2][2], P0[PF_MAX_PARTS][2];
    size_t floor_rank[PF_MAX_PARTS];
} hyp;

static void prepare_hyp(search *s, const seed *sd, hyp *h)
{
    size_t d = s->dim, points[4];
    for (size_t k = 0; k < d; k++)
        points[k] = sd->point[k];
    points[d] = h->j;
    h->prepared = true;
    h->tp = tuple_of(s, points);
    if (!h->tp || !h->tp->ok)
        return;
    const pf__tuple *tp = h->tp;
    const cand *z1 = h->z1 = &s->c[sd->rank[0]];
    double Zd[2][3] = {{0}};
    for (size_t k = 0; k + 1 < d; k++) {
        Zd[0][k] = s->c[sd->rank[k + 1]].x - z1->x;
        Zd[1][k] = s->c[sd->rank[k + 1]].y - z1->y;
    }
    for (size_t row = 0; row < 2; row++) {
        for (size_t a = 0; a < 3; a++) {
            double v = 0;
            if (a < d)
                for (size_t k = 0; k + 1 < d; k++)
                    v += Zd[row][k] * tp->Einv[k][a];
            h->L0[row][a] = v;
        }
        for (size_t col = 0; col < 2; col++) {
            double v = 0;
            for (size_t k = 0; k + 1 < d; k++)
                v += Zd[row][k] * tp->G[k][col];
            h->B0[row][col] = v;
        }
    }
    for (size_t i = 0; i < h->n_others; i++) {
        size_t q = h->other[i];
        double px = z1->x, py = z1->y;
        for (size_t k = 0; k + 1 < d; k++) {
            px += Zd[0][k] * tp->coef[q][k];
            py += Zd[1][k] * tp->coef[q][k];
        }
        h->P0[i][0] = px;
        h->P0[i][1] = py;
        size_t u = sd->level[q];
        h->floor_rank[i] = u > 0 ? sd->rank[u - 1] : SIZE_MAX;
    }
}

/* node()'s scale bounds for a complete seed, whose map interpolates its members (residual 0):
 * how far a completion that can still win may move the map (*dmax) and its largest scale
 * squared (*smax), INFINITY when unbounded; false when no completion's scale is in range. */
static inline __attribute__((always_inline)) bool seed_scale_bounds(const search *s,
                                                                    double lambda, double gamma,
                                                                    double abar, double *dmax,
                                                                    double *smax)
{
    *dmax = *smax = INFINITY;
    if (lambda > 2 * gamma) {
        *dmax = abar * (2 * gamma + sqrt(2 * gamma * lambda)) / (lambda - 2 * gamma);
        *smax = (abar + *dmax) * (abar + *dmax);
    }
    return !s->scale_range || scale_range_bounds(s, lambda, gamma, abar, 0, dmax, smax);
}

/* Can the seed completed by candidate r as hypothesis h still lead to an assignment at least as
 * good as the best? node()'s bounds at the seed, with its map interpolated from the tuple table
 * (L = Zd Einv, Zd the image edges from the first member z1; r at z1 + u) and each other
 * point's disc looked up in turn, stopping as soon as the bound falls short. g holds the
 * others' confidence caps (spoilt), base the members' part. True when it cannot tell (no
 * finite best, a loose fit). */
static bool seed_may_win(search *s, const seed *sd, hyp *h, size_t r, double base, double ub,
                         double *g)
{
    double bound = bound_of(s), tol = tol_of(bound);
    if (!isfinite(bound))
        return true;
    if (!h->prepared)
        prepare_hyp(s, sd, h);
    const pf__tuple *tp = h->tp;
    if (!tp || !tp->ok)
        return true;
    size_t d = s->dim, n_others = h->n_others;
    const cand *z1 = h->z1;
    const double u[2] = {s->c[r].x - z1->x, s->c[r].y - z1->y};
    s->fits++; /* the seed's interpolating map */
    double L[2][3] = {{0}};
    for (size_t row = 0; row < 2; row++)
        for (size_t a = 0; a < d; a++)
            L[row][a] = h->L0[row][a] + u[row] * tp->Einv[d - 1][a];
    double fro2, prod = pf__map_area(d, (const double(*)[3])L, &fro2);
    double abar = 0.5 * sqrt(fro2 + 2 * prod) * (1 + 1e-12) + 1e-300;
    double gamma = ub - bound + tol, lambda = tp->lambda, dmax, smax;
    if (!seed_scale_bounds(s, lambda, gamma, abar, &dmax, &smax))
        return false;
    if (!isfinite(smax))
        return true;
    if (s->shape->orient_sign != 0) {
        double B[2][2];
        for (size_t row = 0; row < 2; row++)
            for (size_t col = 0; col < 2; col++)
                B[row][col] = h->B0[row][col] + u[row] * tp->G[d - 1][col];
        double det = B[0][0] * B[1][1] - B[0][1] * B[1][0];
        int o = det > 0 ? 1 : det < 0 ? -1 : 0;
        if (o != s->shape->orient_sign) {
            double f2 = B[0][0] * B[0][0] + B[0][1] * B[0][1] + B[1][0] * B[1][0] + B[1][1] * B[1][1];
            double sum = sqrt(f2 + 2 * fabs(det)), diff2 = f2 - 2 * fabs(det);
            double big = 0.5 * (sum + (diff2 > 0 ? sqrt(diff2) : 0));
            double margin = big > 0 ? fabs(det) / big : 0;
            if (dmax * s->orient_norm * (1 + 1e-9) < margin)
                return false;
        }
    }
    if (isfinite(dmax) && !may_accept_near(s, (const double(*)[3])L, dmax))
        return false;
    double dmax_asked = dmax;
    double budget = 2 * gamma * smax * (1 + 1e-9);
    double K = (double)n_others, value[PF_MAX_PARTS];
    memcpy(value, g, n_others * sizeof *g);
    for (size_t i = 0; i < n_others; i++) {
        size_t q = h->other[i];
        double px = h->P0[i][0] + u[0] * tp->coef[q][d - 1];
        double py = h->P0[i][1] + u[1] * tp->coef[q][d - 1];
        /* Each point the completion adds raises the residual by at least w e^2 / (1 + K w h)
         * (the fit's curvature shared among the K points it may add), so its chi2 by that over
         * S_max at least (see node()). */
        double w = s->shape->weight[q], wh = w * tp->q[q] - 1, cap;
        double pen = w / (2 * smax * (1 + K * wh)) * (1 - 1e-9);
        size_t floor_rank = h->floor_rank[i] == SIZE_MAX ? r : h->floor_rank[i];
        value[i] = best_in_disc(s, q, floor_rank, px, py, budget * tp->q[q], pen, &cap);
        if (base + completion(value, n_others, s->kleft, s->mu) < bound - tol)
            return false;
        if (cap < g[i]) {
            /* Less slack in the confidences: a smaller scale bound and smaller discs for the
             * points still to look up (the ones looked up already were looked up in larger
             * ones, which errs on the safe side). The slack must come from the confidences
             * alone: chi2 / 2 <= confidences - bound. */
            g[i] = cap;
            double ub_caps = base + completion(g, n_others, s->kleft, s->mu);
            if (ub_caps < ub)
                ub = ub_caps; /* (the caller's may be the distinct bound, and lower) */
            if (ub < bound - tol)
                return false;
            gamma = ub - bound + tol;
            if (!seed_scale_bounds(s, lambda, gamma, abar, &dmax, &smax))
                return false;
            budget = 2 * gamma * smax * (1 + 1e-9);
        }
    }
    /* The look-ups may have narrowed how far a completion can move the map: ask again. */
    if (dmax < dmax_asked && !may_accept_near(s, (const double(*)[3])L, dmax))
        return false;
    return true;
}

/* distinct_completion() of the undecided points but j, one independent of the seed, when
 * candidate r joins the seed as j: the others independent rank below r, the dependent ones
 * below the member they became dependent at. (Untyped, which one j is does not matter.) */
static double others_distinct(const search *s, const state *st, const seed *sd, size_t r,
                              size_t j, size_t k_left)
{
    size_t floor[PF_MAX_PARTS], n = 0;
    for (size_t q = 0; q < s->m; q++)
        if (st->assign[q] == UNDECIDED && q != j)
            floor[n++] = sd->level[q] ? sd->rank[sd->level[q] - 1] : r;
    return distinct_completion(s, floor, n, r, k_left);
}

/* The seed's last member: every candidate ranked below the others, as every model point still
 * independent of them. */
static void last_level(search *s, state *st, seed *sd)
{
    size_t m = s->m, d = s->dim;
    size_t start = sd->rank[d - 1] + 1, limit = member_limit(s, d), pos[PF_MAX_PARTS] = {0};
    if (start >= limit)
        return; /* no candidate left to complete the seed (a sixth of the prefixes) */
    s->kleft = s->max_missing - st->n_missing;
    /* Caps of the points already dependent, fixed for this level. */
    double fixed_cap[PF_MAX_PARTS];
    for (size_t q = 0; q < m; q++)
        if (st->assign[q] == UNDECIDED && sd->level[q])
            fixed_cap[q] = dependent_cap(s, sd, q);
    hyp H[PF_MAX_PARTS];
    size_t nh = 0;
    for (size_t j = 0; j < m; j++) {
        if (st->assign[j] != UNDECIDED || sd->level[j])
            continue;
        hyp *h = &H[nh++];
        h->j = j; /* only what is read: the arrays are long, and this runs per prefix */
        h->prepared = false;
        h->tp = NULL;
        h->n_others = 0;
        for (size_t q = 0; q < m; q++)
            if (st->assign[q] == UNDECIDED && q != j)
                h->other[h->n_others++] = q;
    }
    if (nh == 0)
        return;
    double base_miss = -s->mu * (double)st->n_missing;
    for (size_t r = start; r < limit && !over_limit(s); r++) {
        if (s->used[r] || !within_extent(s, st->assign, r))
            continue;
        double bound = bound_of(s), tol = tol_of(bound);
        double base = s->beta * (st->conf + s->c[r].conf) + base_miss;
        double ub_of[PF_MAX_PARTS], best_ub = -INFINITY;
        double g_all[PF_MAX_PARTS][PF_MAX_PARTS], after[PF_MAX_PARTS];
        /* Ranks below r are all free here (members rank above it). */
        double next = r + 1 < s->n ? s->beta * s->c[r + 1].conf : -INFINITY;
        for (size_t q = 0; q < m; q++)
            if (st->assign[q] == UNDECIDED && !sd->level[q])
                after[q] = s->untyped ? next : cap_after(s, q, r, &pos[q]);
        /* Untyped, the points independent of the seed are interchangeable: one distinct bound
         * serves every hypothesis. */
        double distinct =
            s->untyped ? base + others_distinct(s, st, sd, r, H[0].j, s->kleft) : INFINITY;
        for (size_t k = 0; k < nh; k++) {
            hyp *h = &H[k];
            double *g = g_all[k];
            for (size_t i = 0; i < h->n_others; i++) {
                size_t q = h->other[i];
                g[i] = sd->level[q] ? fixed_cap[q] : after[q];
            }
            ub_of[k] = base + completion(g, h->n_others, s->kleft, s->mu);
            if (distinct < ub_of[k])
                ub_of[k] = distinct;
            if (ub_of[k] > best_ub)
                best_ub = ub_of[k];
        }
        if (best_ub < bound - tol)
            break; /* candidates ranked lower only do worse */
        for (size_t k = 0; k < nh; k++) {
            hyp *h = &H[k];
            size_t j = h->j;
            if (ub_of[k] < bound_of(s) - tol_of(bound_of(s)) ||
                !compatible(&s->c[r], j))
                continue;
            if (!seed_may_win(s, sd, h, r, base, ub_of[k], g_all[k]))
                continue;
            seed saved = *sd;
            add_member(s, sd, r, j);
            for (size_t q = 0; q < m; q++)
                if (st->assign[q] == UNDECIDED && q != j && !sd->level[q])
                    sd->level[q] = sd->t; /* the full seed spans everything */
            s->used[r] = 1;
            st->assign[j] = (int)r;
            st->conf += s->c[r].conf;
            seed_floors(s, sd, st);
            node(s, st, NULL, 0);
            st->conf -= s->c[r].conf;
            st->assign[j] = UNDECIDED;
            s->used[r] = 0;
            *sd = saved;
            s->kleft = s->max_missing - st->n_missing;
        }
    }
}

static void seed_level(search *s, state *st, seed *sd)
{
    size_t m = s->m, d = s->dim, t = sd->t;
    /* Close the seed here: every point still independent is missing. */
    if (t >= 1 && !s->count_only) {
        size_t independent = 0;
        for (size_t j = 0; j < m; j++)
            independent += st->assign[j] == UNDECIDED && !sd->level[j];
        if (st->n_missing + independent <= s->max_missing) {
            seed_floors(s, sd, st);
            for (size_t j = 0; j < m; j++)
                if (st->assign[j] == UNDECIDED && !sd->level[j])
                    st->assign[j] = MISSING;
            size_t saved = st->n_missing;
            st->n_missing += independent;
            node(s, st, NULL, 0);
            st->n_missing = saved;
            for (size_t j = 0; j < m; j++)
                if (st->assign[j] == MISSING && !sd->level[j])
                    st->assign[j] = UNDECIDED;
        }
    }
    if (t == d) {
        if (s->count_only)
            s->prefixes++;
        else
            last_level(s, st, sd);
        return;
    }
    /* Caps of the points already dependent are fixed for this level. */
    double fixed_cap[PF_MAX_PARTS];
    size_t indep[PF_MAX_PARTS], n_indep = 0;
    for (size_t j = 0; j < m; j++) {
        if (st->assign[j] != UNDECIDED)
            continue;
        if (sd->level[j])
            fixed_cap[j] = dependent_cap(s, sd, j);
        else
            indep[n_indep++] = j;
    }
    size_t start = t == 0 ? 0 : sd->rank[t - 1] + 1, limit = member_limit(s, t);
    size_t pos[PF_MAX_PARTS] = {0};
    for (size_t r = start; r < limit && !over_limit(s); r++) {
        if (s->count_only && s->prefixes > s->count_cap)
            return;
        if (s->used[r] || !within_extent(s, st->assign, r))
            continue;
        /* Caps of the independent points below r (members are above r: all unused here). */
        double after[PF_MAX_PARTS];
        for (size_t i = 0; i < n_indep; i++)
            after[indep[i]] = cap_after(s, indep[i], r, &pos[i]);
        double bound = bound_of(s), tol = tol_of(bound);
        double best_ub = -INFINITY, ub_of[PF_MAX_PARTS];
        double base = s->beta * (st->conf + s->c[r].conf) - s->mu * (double)st->n_missing;
        size_t k_left = s->max_missing - st->n_missing;
        /* As in last_level: untyped, one distinct bound serves every point. */
        double distinct =
            s->untyped && n_indep ? base + others_distinct(s, st, sd, r, indep[0], k_left)
                                  : INFINITY;
        for (size_t i = 0; i < n_indep; i++) {
            size_t j = indep[i];
            double g[PF_MAX_PARTS];
            size_t ng = 0;
            for (size_t q = 0; q < m; q++)
                if (st->assign[q] == UNDECIDED && q != j)
                    g[ng++] = sd->level[q] ? fixed_cap[q] : after[q];
            double ub = base + completion(g, ng, k_left, s->mu);
            if (distinct < ub)
                ub = distinct;
            ub_of[j] = ub;
            if (ub > best_ub)
                best_ub = ub;
        }
        if (best_ub < bound - tol)
            break; /* candidates ranked lower only do worse */
        for (size_t i = 0; i < n_indep; i++) {
            size_t j = indep[i];
            if (ub_of[j] < bound_of(s) - tol_of(bound_of(s)) ||
                !compatible(&s->c[r], j))
                continue;
            seed saved = *sd;
            add_member(s, sd, r, j);
            uint32_t dependent = span_dependents(s, sd);
            for (size_t q = 0; q < m; q++)
                if (st->assign[q] == UNDECIDED && q != j && !sd->level[q] &&
                    (dependent >> q & 1u))
                    sd->level[q] = sd->t;
            s->used[r] = 1;
            st->assign[j] = (int)r;
            st->conf += s->c[r].conf;
            seed_level(s, st, sd);
            st->conf -= s->c[r].conf;
            st->assign[j] = UNDECIDED;
            s->used[r] = 0;
            *sd = saved;
        }
    }
}

/* ---- setting up a round ----------------------------------------------------------------- */

static int by_rank(const void *a, const void *b)
{
    const cand *x = a, *y = b;
    if (x->conf != y->conf)
        return x->conf > y->conf ? -1 : 1;
    return x->index < y->index ? -1 : x->index > y->index;
}

static void build_grid(search *s)
{
    double x0 = INFINITY, x1 = -INFINITY, y0 = INFINITY, y1 = -INFINITY;
    for (size_t r = 0; r < s->n; r++) {
        x0 = fmin(x0, s->c[r].x);
        x1 = fmax(x1, s->c[r].x);
        y0 = fmin(y0, s->c[r].y);
        y1 = fmax(y1, s->c[r].y);
    }
    double w = x1 - x0, h = y1 - y0, extent = fmax(w, h);
    if (!(extent > 0))
        extent = 1;
    /* About one candidate a cell. */
    size_t side = (size_t)ceil(sqrt((double)s->n));
    if (side < 1)
        side = 1;
    s->cell = extent / (double)side * (1 + 1e-9);
    s->inv_cell = 1 / s->cell;
    s->gx0 = x0;
    s->gy0 = y0;
    s->gw = (size_t)floor(w / s->cell) + 1;
    s->gh = (size_t)floor(h / s->cell) + 1;
    size_t cells = s->gw * s->gh;
    memset(s->cell_start, 0, (cells + 1) * sizeof *s->cell_start);
    for (size_t r = 0; r < s->n; r++) {
        size_t gx = (size_t)((s->c[r].x - x0) / s->cell), gy = (size_t)((s->c[r].y - y0) / s->cell);
        if (gx >= s->gw)
            gx = s->gw - 1;
        if (gy >= s->gh)
            gy = s->gh - 1;
        s->cell_start[gy * s->gw + gx + 1]++;
    }
    for (size_t k = 0; k < cells; k++)
        s->cell_start[k + 1] += s->cell_start[k];
    size_t *fill = s->pool; /* free at this point */
    memcpy(fill, s->cell_start, cells * sizeof *fill);
    for (size_t r = 0; r < s->n; r++) {
        size_t gx = (size_t)((s->c[r].x - x0) / s->cell), gy = (size_t)((s->c[r].y - y0) / s->cell);
        if (gx >= s->gw)
            gx = s->gw - 1;
        if (gy >= s->gh)
            gy = s->gh - 1;
        s->cell_item[fill[gy * s->gw + gx]++] = r;
    }
}

static void prepare_round(search *s)
{
    const uint32_t every = s->m < 32 ? ((uint32_t)1 << s->m) - 1 : UINT32_MAX;
    s->untyped = true;
    for (size_t r = 0; r < s->n; r++)
        s->untyped &= (s->c[r].points & every) == every;
    for (size_t j = 0; j < s->m; j++) {
        size_t k = 0;
        for (size_t r = 0; r < s->n; r++)
            if (compatible(&s->c[r], j))
                s->compat[j * s->n + k++] = r;
        s->compat_len[j] = k;
    }
    memset(s->used, 0, s->n);
    s->have_best = false;
}

/* How many seeds one member short phase 1 reaches with nothing found yet and floor F, or a
 * little more than cap once it is past it. */
static double count_prefixes(search *s, state *st, double floor_F, double cap)
{
    double saved = s->floor_F;
    s->floor_F = floor_F;
    s->count_only = true;
    s->prefixes = 0;
    s->count_cap = cap;
    seed sd;
    memset(&sd, 0, sizeof sd);
    seed_level(s, st, &sd);
    s->count_only = false;
    s->floor_F = saved;
    return s->prefixes;
}

void pf_search_params_default(pf_search_params *params)
{
    if (!params)
        return;
    params->max_missing = 3;
    params->confidence_weight = 1;
    params->threshold = NAN;
    params->exhaustive = 0;
    params->min_scale = 0;
    params->max_scale = INFINITY;
    params->max_extent = INFINITY;
    params->seed_candidates = 0;
    params->seed_members = 0;
    params->accept = NULL;
    params->accept_user = NULL;
    params->accept_near = NULL;
    params->min_rigidity = 0;
    for (size_t r = 0; r < 3; r++)
        for (size_t c = 0; c < 3; c++)
            params->rigid_frame[r][c] = r == c;
    params->deepening_passes = DEEPENING_PASSES;
    params->max_fits = 0;
    params->allowed_points = NULL;
}

double pf_search_count(size_t m, size_t n, size_t max_missing)
{
    double total = 0;
    for (size_t k = 0; k <= max_missing && k <= m; k++) {
        double choose = 1, perm = 1;
        for (size_t i = 0; i < k; i++)
            choose = choose * (double)(m - i) / (double)(i + 1);
        size_t taken = m - k;
        if (taken > n)
            continue;
        for (size_t i = 0; i < taken; i++)
            perm *= (double)(n - i);
        total += choose * perm;
    }
    return total;
}

/* Upper bounds on n so that the pool's (m + 1) m n ranks and the grid stay addressable. */
#define MAX_CANDIDATES ((size_t)1 << 24)

enum pf_status pf_search(const pf_shape *shape, const pf_candidate *candidates, size_t n,
                         const pf_search_params *params, pf_detection *detections,
                         size_t capacity, size_t *n_detections, pf_search_stats *stats)
{
    if (!shape || !params || !detections || !n_detections || (n > 0 && !candidates))
        return PF_ERR_NULL;
    if (capacity == 0 || n > MAX_CANDIDATES)
        return PF_ERR_SIZE;
    if (!(params->confidence_weight >= 0) || !isfinite(params->confidence_weight) ||
        params->threshold == INFINITY || !(params->min_scale >= 0) ||
        !(params->max_scale >= params->min_scale) || isinf(params->min_scale) ||
        !(params->max_extent > 0) || params->seed_members > 4 ||
        params->deepening_passes > MAX_DEEPENING_PASSES || !(params->max_fits >= 0) ||
        (params->exhaustive != 0 && params->exhaustive != 1) ||
        !(params->min_rigidity >= 0 && params->min_rigidity <= 1))
        return PF_ERR_ARG;
    for (size_t i = 0; i < n; i++)
        if (!isfinite(candidates[i].x) || !isfinite(candidates[i].y) ||
            !isfinite(candidates[i].confidence) || candidates[i].type < -1)
            return PF_ERR_ARG;

    search s;
    memset(&s, 0, sizeof s);
    s.shape = shape;
    s.dim = shape->dim;
    s.m = shape->m;
    s.max_missing = params->max_missing < s.m ? params->max_missing : s.m;
    s.beta = params->confidence_weight;
    s.min_scale = params->min_scale;
    s.max_scale = params->max_scale;
    s.scale_range = s.min_scale > 0 || isfinite(s.max_scale);
    s.max_extent2 = params->max_extent * params->max_extent; /* INFINITY stays */
    s.accept = params->accept;
    s.accept_user = params->accept_user;
    s.accept_near = params->accept ? params->accept_near : NULL;
    if (params->min_rigidity > 0 && !rigidity_setup(&s, params))
        return PF_ERR_ARG;
    s.max_fits = params->max_fits; /* INFINITY: no limit either */
    s.mu = shape->missing_penalty;
    s.offset = s.mu * ((double)s.m - (double)s.dim - 1);
    /* The default: two points beyond what any map fits, each fitting well. */
    s.threshold = isnan(params->threshold) ? 2 * shape->missing_penalty : params->threshold;
    s.tau = seed_tau(shape);
    {
        /* |E|_2 of the orientation triangle's edges (2 columns of dim rows). */
        const double *a = shape->x[shape->orient[0]], *b = shape->x[shape->orient[1]],
                     *c = shape->x[shape->orient[2]];
        double g00 = 0, g01 = 0, g11 = 0;
        for (size_t k = 0; k < 3; k++) {
            double u = b[k] - a[k], v = c[k] - a[k];
            g00 += u * u;
            g01 += u * v;
            g11 += v * v;
        }
        double mid = 0.5 * (g00 + g11), half = 0.5 * (g00 - g11);
        s.orient_norm = sqrt(mid + hypot(half, g01));
    }

    size_t cap_n = n > 0 ? n : 1, pool_len, cells = 0;
    if (!pf__mul3_size(s.m + 1, s.m, cap_n, &pool_len))
        return PF_ERR_SIZE;
    size_t side = (size_t)ceil(sqrt((double)cap_n));
    cells = (side + 2) * (side + 2);
    enum pf_status status = PF_ERR_NOMEM;
    s.c = pf__malloc(cap_n, sizeof *s.c);
    s.used = pf__calloc(cap_n, 1);
    s.compat = pf__malloc(s.m * cap_n, sizeof *s.compat);
    s.compat_len = pf__calloc(s.m, sizeof *s.compat_len);
    s.pool = pf__malloc(pool_len > cells ? pool_len : cells, sizeof *s.pool);
    s.cell_start = pf__malloc(cells + 1, sizeof *s.cell_start);
    s.cell_item = pf__malloc(cap_n, sizeof *s.cell_item);
    if (!shape->subsets) {
        s.cache = pf__malloc(CACHE_SIZE, sizeof *s.cache);
        s.cache_used = pf__calloc(CACHE_SIZE, 1);
    }
    unsigned char *taken = pf__calloc(cap_n, 1);
    /* The detections go to the caller only once the search is through: a limit reached
     * leaves its array as it was. Each takes a candidate, but for one with every point
     * missing, which could only repeat: room for n + 1 holds them all. */
    size_t room = capacity < cap_n + 1 ? capacity : cap_n + 1;
    pf_detection *found_det = pf__malloc(room, sizeof *found_det);
    if (!s.c || !s.used || !s.compat || !s.compat_len || !s.pool || !s.cell_start ||
        !s.cell_item || (!shape->subsets && (!s.cache || !s.cache_used)) || !taken || !found_det)
        goto done;
    size_t found = 0;
    double fits = 0, leaves = 0;
    while (found < capacity) {
        s.n = 0;
        for (size_t i = 0; i < n; i++) {
            if (taken[i])
                continue;
            uint32_t points = 0;
            for (size_t j = 0; j < s.m; j++)
                if (type_compatible(candidates[i].type, shape->type[j]) &&
                    (!params->allowed_points || (params->allowed_points[i] >> j & 1)))
                    points |= (uint32_t)1 << j;
            s.c[s.n++] = (cand){candidates[i].x, candidates[i].y, candidates[i].confidence, points, i};
        }
        qsort(s.c, s.n, sizeof *s.c, by_rank);
        prepare_round(&s);
        s.seed_limit = params->seed_candidates > 0 && params->seed_candidates < s.n
                           ? params->seed_candidates
                           : s.n;
        s.seed_members = params->seed_members > 0 && params->seed_members < s.dim + 1
                             ? params->seed_members
                             : s.dim + 1;
        s.fits_before = fits;
        s.fits = s.leaves = 0;
        if (s.n > 0) {
            state st;
            memset(&st, 0, sizeof st);
            for (size_t j = 0; j < s.m; j++)
                st.assign[j] = UNDECIDED;
            s.floor_F = s.threshold;
            if (params->exhaustive) {
                brute(&s, st.assign, 0, 0);
            } else {
                /* Iterative deepening on F: passes that look only at F >= top - 1, top - 2, ...
                 * (top: every point on its most confident candidate with no residual, which
                 * nothing beats), then one down to the threshold. A pass with a floor near the
                 * optimum prunes nearly as well as knowing it; the first pass that finds
                 * anything has explored every assignment above its floor, so it has the
                 * optimum. Deepening pays only while a pass looks at far fewer seeds than the
                 * threshold's pass would: a pass costs about the seeds one member short that
                 * phase 1 reaches (each leads to a look at every candidate that may complete
                 * it), so both are counted first, and once the floor's count is half the
                 * threshold's or more - lower floors prune no more - the pass goes straight
                 * to the threshold; so it does after deepening_passes passes. The counts are
                 * of the search's own steps: the passes are the same on every machine. */
                build_grid(&s);
                double top = s.offset;
                for (size_t j = 0; j < s.m && j < s.n; j++)
                    top += s.beta * s.c[j].conf;
                for (int pass = 0; !s.have_best; pass++) {
                    double floor_F = top - (pass + 1);
                    bool last = (size_t)pass >= params->deepening_passes || !(floor_F > s.threshold);
                    if (!last) {
                        double at_floor = count_prefixes(&s, &st, floor_F, INFINITY);
                        last = count_prefixes(&s, &st, s.threshold, 2 * at_floor) <= 2 * at_floor;
                    }
                    s.floor_F = last ? s.threshold : floor_F;
                    seed sd;
                    memset(&sd, 0, sizeof sd);
                    seed_level(&s, &st, &sd);
                    if (last)
                        break;
                }
            }
        }
        fits += s.fits;
        leaves += s.leaves;
        if (s.over) {
            status = PF_ERR_LIMIT;
            goto done;
        }
        if (!s.have_best || found == room)
            break;
        pf_detection *det = &found_det[found++];
        make_detection(&s, s.best_assign, s.best_F, s.best_conf, det);
        for (size_t j = 0; j < s.m; j++)
            if (s.best[j] >= 0)
                taken[s.best[j]] = 1;
    }
    if (found > 0)
        memcpy(detections, found_det, found * sizeof *found_det);
    *n_detections = found;
    if (stats) {
        stats->fits = fits;
        stats->assignments = leaves;
    }
    status = PF_OK;
done:
    free(s.c);
    free(s.used);
    free(s.compat);
    free(s.compat_len);
    free(s.pool);
    free(s.cell_start);
    free(s.cell_item);
    free(s.cache);
    free(s.cache_used);
    free(taken);
    free(found_det);
    return status;
}
