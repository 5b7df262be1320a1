/* libFuzzer harness for detector bundles (pf_detector_load_buffer), which the demo page loads
 * from whatever a user picks: whatever loads must save, load again and save the same bytes,
 * and detect on a small image made of the input's tail without trouble. */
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
    pf_detector *d = (pf_detector *)1;
    enum pf_status st = pf_detector_load_buffer(data, text, &d);
    if (st != PF_OK) {
        check(d == NULL);
        return 0;
    }
    size_t len, len2;
    check(pf_detector_save_size(d, &len) == PF_OK && len > 0);
    char *buf = malloc(len), *buf2 = NULL;
    check(buf != NULL);
    check(pf_detector_save_buffer(d, buf, len, &len2) == PF_OK && len2 == len);
    pf_detector *e;
    check(pf_detector_load_buffer(buf, len, &e) == PF_OK);
    check(pf_detector_save_size(e, &len2) == PF_OK && len2 == len);
    buf2 = malloc(len);
    check(buf2 != NULL);
    check(pf_detector_save_buffer(e, buf2, len, &len2) == PF_OK && memcmp(buf, buf2, len) == 0);
    pf_detector_desc a;
    check(pf_detector_describe(e, &a) == PF_OK && a.n_shapes >= 1);
    /* A 32 x 32 gray image from the tail (repeated), detected with small options; a bundle's
     * patch may be larger than the image's levels, which is no error. */
    const uint8_t *tail = nul ? nul + 1 : NULL;
    size_t n_tail = nul ? size - text - 1 : 0;
    if (n_tail > 0 && a.features.patch_size <= 15) {
        uint8_t px[32 * 32];
        for (size_t i = 0; i < sizeof px; i++)
            px[i] = tail[i % n_tail];
        pf_image_view v = {px, 32, 32, 32, PF_GRAY8};
        pf_detect_options o;
        pf_detect_options_default(&o);
        o.max_candidates = 6;
        o.max_objects = 2;
        o.threads = 1 + tail[0] % 3; /* the levels on threads too */
        o.max_search_fits = 2e5;     /* a hostile model's search can take minutes */
        pf_detections *r = NULL;
        st = pf_detect(d, &v, &o, &r);
        check(st == PF_OK || st == PF_ERR_SIZE || st == PF_ERR_NOMEM || st == PF_ERR_LIMIT);
        check(st == PF_OK || r == NULL);
        if (st == PF_OK)
            for (size_t i = 0; i < r->n_objects; i++)
                check(r->objects[i].n_points >= 1);
        pf_detections_free(r);
    }
    free(buf);
    free(buf2);
    pf_detector_free(e);
    pf_detector_free(d);
    return 0;
}
