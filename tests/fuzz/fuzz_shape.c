/* libFuzzer harness for shape model files (pf_shape_load_buffer): whatever loads must write
 * back and read back the same, and fit and search without trouble. The input's tail, past the
 * first NUL, feeds the fit and the search as points and candidates. */
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "partfit.h"

static void check(int condition)
{
    if (!condition)
        abort();
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    const uint8_t *nul = memchr(data, 0, size);
    size_t text = nul ? (size_t)(nul - data) : size;
    pf_shape *s;
    enum pf_status st = pf_shape_load_buffer(data, text, &s);
    if (st != PF_OK) {
        check(s == NULL);
        return 0;
    }
    /* Round trip. */
    size_t len, written;
    check(pf_shape_text_size(s, &len) == PF_OK);
    char *buf = malloc(len + 1);
    check(buf != NULL);
    check(pf_shape_text(s, buf, len + 1, &written) == PF_OK && written == len);
    pf_shape *t;
    check(pf_shape_load_buffer(buf, len, &t) == PF_OK);
    pf_shape_desc a, b;
    pf_shape_describe(s, &a);
    pf_shape_describe(t, &b);
    check(memcmp(&a, &b, sizeof a) == 0);
    free(buf);
    pf_shape_free(t);
    /* The tail as doubles: points for a fit, then a few candidates for a search. */
    double v[64];
    size_t nv = 0;
    const uint8_t *p = nul ? nul + 1 : data + size, *end = data + size;
    while (nv < 64 && end - p >= 2) {
        v[nv++] = ((double)((p[0] << 8) | p[1]) - 32768) / 64;
        p += 2;
    }
    double pts[2 * PF_MAX_PARTS];
    for (size_t j = 0; j < 2 * a.n_points; j++)
        pts[j] = j < nv ? v[j] : (double)(j * 7 % 13);
    pf_shape_result r;
    st = pf_shape_fit(s, pts, NULL, &r);
    check(st == PF_OK || st == PF_ERR_DEGENERATE);
    if (st == PF_OK)
        check(!isnan(r.score) && r.affine.chi2 >= 0);
    pf_candidate c[8];
    size_t n = nv / 3 < 8 ? nv / 3 : 8;
    for (size_t k = 0; k < n; k++)
        c[k] = (pf_candidate){v[3 * k], v[3 * k + 1], v[3 * k + 2] / 100, -1};
    pf_search_params sp;
    pf_search_params_default(&sp);
    sp.threshold = -INFINITY;
    pf_detection det[1];
    size_t nd;
    check(pf_search(s, c, n, &sp, det, 1, &nd, NULL) == PF_OK);
    for (size_t k = 0; k < nd; k++)
        check(isfinite(det[k].objective));
    pf_shape_free(s);
    return 0;
}
