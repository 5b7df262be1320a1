/* libFuzzer harness for the annotation readers: the imglab XML and real-rubik JSON loaders
 * (through pf_annotations_load_buffer) and the JSON reader on its own. Whatever loads must
 * write back as imglab and read back the same; the JSON tree must be walkable end to end. */
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "json.h"
#include "partfit.h"

static void check(int condition)
{
    if (!condition)
        abort();
}

static void walk(const pf__json *v, size_t depth)
{
    check(depth <= PF__JSON_DEFAULT_DEPTH);
    size_t n = 0;
    for (const pf__json *c = pf__json_child(v); c; c = pf__json_next(c), n++) {
        if (pf__json_type_of(v) == PF__JSON_OBJECT)
            check(pf__json_key(c) != NULL && pf__json_get(v, pf__json_key(c)) != NULL);
        walk(c, depth + 1);
    }
    check(n == pf__json_count(v));
    double number;
    size_t len;
    const char *s = pf__json_string(v, &len);
    if (s)
        check(strlen(s) == len && pf__utf8_valid(s, len));
    if (pf__json_number(v, &number))
        check(isfinite(number));
}

/* Written and read back: the same images, objects, labels and visible parts. */
static void round_trip(const pf_annotations *a)
{
    size_t size, written;
    enum pf_status status = pf_annotations_imglab_size(a, 0, &size);
    if (status == PF_ERR_ARG)
        return; /* a string XML cannot carry (a control character from a JSON escape) */
    check(status == PF_OK);
    char *text = malloc(size ? size : 1);
    check(text != NULL);
    check(pf_annotations_imglab_buffer(a, 0, text, size, &written) == PF_OK && written == size);
    pf_annotations *b;
    check(pf_annotations_load_buffer(text, size, &b) == PF_OK);
    check(a->n_images == b->n_images);
    for (size_t i = 0; i < a->n_images; i++) {
        const pf_image_annotation *x = &a->images[i], *y = &b->images[i];
        check(!strcmp(x->file, y->file) && !strcmp(x->kind, y->kind));
        if (x->width && x->height)
            check(x->width == y->width && x->height == y->height);
        check(x->n_objects == y->n_objects);
        for (size_t j = 0; j < x->n_objects; j++) {
            const pf_object_annotation *p = &x->objects[j], *q = &y->objects[j];
            check(!strcmp(p->label, q->label) && p->n_parts == q->n_parts &&
                  p->ignore == q->ignore && p->box[0] == q->box[0] && p->box[1] == q->box[1] &&
                  p->box[2] == q->box[2] && p->box[3] == q->box[3]);
            for (size_t k = 0; k < p->n_parts; k++) {
                check(p->visible[k] == q->visible[k]);
                if (p->visible[k])
                    check(p->parts[k][0] == q->parts[k][0] && p->parts[k][1] == q->parts[k][1]);
            }
        }
    }
    pf_annotations_free(b);
    free(text);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    pf_annotations *a;
    if (pf_annotations_load_buffer(data, size, &a) == PF_OK) {
        round_trip(a);
        pf_annotations_free(a);
    } else {
        check(a == NULL);
    }
    pf__json_doc *doc;
    if (pf__json_parse(data, size, PF__JSON_DEFAULT_DEPTH, &doc) == PF_OK) {
        walk(pf__json_root(doc), 1);
        pf__json_free(doc);
    } else {
        check(doc == NULL);
    }
    return 0;
}
