/* Prints the ground truth of synthetic scenes, one line a corner, so that builds on different
 * platforms (native, WebAssembly under node) can be compared: the corners must be identical.
 * Built by tests/cli/synth.sh, not by the Makefile. */
#include <stdio.h>
#include <stdlib.h>

#include "partfit.h"

int main(void)
{
    pf_synth_params p;
    pf_synth_params_default(&p);
    p.width = 160;
    p.height = 120;
    p.p_impossible = 0.25;
    unsigned char *pixels = malloc(p.width * p.height * 3);
    if (!pixels)
        return 1;
    for (uint64_t seed = 0; seed < 40; seed++) {
        pf_synth_truth t;
        if (pf_synth_render(&p, seed * 7919, PF_RGB8, pixels, p.width * 3, &t) != PF_OK)
            return 1;
        printf("scene %u %s %zu\n", (unsigned)seed, pf_synth_kind_name(t.kind), t.n_objects);
        for (size_t i = 0; i < t.n_objects; i++)
            for (int k = 0; k < 7; k++)
                printf("%zu %d %d %.17g %.17g %d\n", i, t.objects[i].is_cube, k, t.objects[i].corners[k][0],
                       t.objects[i].corners[k][1], t.objects[i].visible[k]);
    }
    free(pixels);
    return 0;
}
