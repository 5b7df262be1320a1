/* Synthetic scenes and annotation files: how long a VGA scene takes to render, and how fast
 * imglab XML is written and read. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "bench.h"
#include "partfit.h"

int main(void)
{
    pf_synth_params p;
    pf_synth_params_default(&p);
    uint8_t *rgb = malloc(p.width * p.height * 3);
    pf_annotations *a;
    if (!rgb || pf_annotations_new(&a) != PF_OK)
        return 1;
    const int scenes = 20;
    double t0 = bench_now_ms();
    for (int i = 0; i < scenes; i++) {
        pf_synth_truth t;
        char name[32];
        if (pf_synth_render(&p, (uint64_t)i, PF_RGB8, rgb, p.width * 3, &t) != PF_OK)
            return 1;
        snprintf(name, sizeof name, "scene_%05d.png", i);
        if (pf_synth_annotate(&t, name, p.width, p.height, a) != PF_OK)
            return 1;
    }
    bench_print("synth.vga_ms", (bench_now_ms() - t0) / scenes);
    p.effects = 0;
    t0 = bench_now_ms();
    for (int i = 0; i < scenes; i++) {
        pf_synth_truth t;
        if (pf_synth_render(&p, (uint64_t)i, PF_RGB8, rgb, p.width * 3, &t) != PF_OK)
            return 1;
    }
    bench_print("synth.vga_no_effects_ms", (bench_now_ms() - t0) / scenes);

    /* A large set: the 20 scenes' objects repeated over 20000 images. */
    for (size_t i = scenes; i < 20000; i++) {
        const pf_image_annotation *src = &a->images[i % scenes];
        size_t index;
        if (pf_annotations_add_image(a, src->file, src->width, src->height, src->kind, &index) != PF_OK)
            return 1;
        for (size_t j = 0; j < a->images[i % scenes].n_objects; j++)
            if (pf_annotations_add_object(a, index, &a->images[i % scenes].objects[j]) != PF_OK)
                return 1;
    }
    size_t size, written;
    if (pf_annotations_imglab_size(a, 0, &size) != PF_OK)
        return 1;
    char *text = malloc(size);
    t0 = bench_now_ms();
    if (!text || pf_annotations_imglab_buffer(a, 0, text, size, &written) != PF_OK)
        return 1;
    double write_ms = bench_now_ms() - t0;
    pf_annotations *b;
    t0 = bench_now_ms();
    if (pf_annotations_load_buffer(text, written, &b) != PF_OK || b->n_images != a->n_images)
        return 1;
    double read_ms = bench_now_ms() - t0;
    bench_print("annotations.imglab_write_mb_s", (double)written / 1e6 / (write_ms / 1e3));
    bench_print("annotations.imglab_read_mb_s", (double)written / 1e6 / (read_ms / 1e3));
    pf_annotations_free(a);
    pf_annotations_free(b);
    free(text);
    free(rgb);
    return 0;
}
