/* partfit masks / partfit features: look at the feature stage. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"

/* Feature options shared by the commands that make a bank; returns 1 if argv[*i] was one. */
static int parse_feature_option(int argc, char **argv, int *i, pf_feature_params *p, int *bad)
{
    const char *opt = argv[*i];
    const char *val = *i + 1 < argc ? argv[*i + 1] : NULL;
    int *target = NULL;
    if (!strcmp(opt, "--patch"))
        target = &p->patch_size;
    else if (!strcmp(opt, "--directions"))
        target = &p->n_directions;
    else if (!strcmp(opt, "--bands"))
        target = &p->n_bands;
    else if (!strcmp(opt, "--rings"))
        target = &p->n_rings;
    else if (!strcmp(opt, "--blur") || !strcmp(opt, "--kind")) {
        if (!val) {
            *bad = 1;
            return 1;
        }
        if (!strcmp(opt, "--blur"))
            p->blur_sigma = atof(val);
        else if (!strcmp(val, "magnitude"))
            p->kind = PF_FEAT_MAGNITUDE;
        else if (!strcmp(val, "oriented"))
            p->kind = PF_FEAT_ORIENTED;
        else
            *bad = 1;
        (*i)++;
        return 1;
    } else
        return 0;
    if (!val) {
        *bad = 1;
        return 1;
    }
    *target = atoi(val);
    (*i)++;
    return 1;
}

static const char feature_options_help[] =
    "  --patch N        patch size (odd; default 51)\n"
    "  --directions N   ray directions (default 45)\n"
    "  --bands N        radial bands per ray (default 6)\n"
    "  --rings N        rings (default 7)\n"
    "  --blur S         blur sigma (default 2)\n"
    "  --kind K         magnitude (the paper's) or oriented (default)\n";

int cmd_masks(int argc, char **argv)
{
    pf_feature_params params;
    pf_feature_params_default(&params);
    const char *out_path = "masks.png";
    int bad = 0;
    for (int i = 1; i < argc; i++) {
        if (!strcmp(argv[i], "--help")) {
            printf("usage: partfit masks [--out masks.png] [feature options]\n"
                   "Draws every mask of the feature bank on a grid (the paper's Figure 2).\n%s",
                   feature_options_help);
            return 0;
        } else if (!strcmp(argv[i], "--out") && i + 1 < argc) {
            out_path = argv[++i];
        } else if (!parse_feature_option(argc, argv, &i, &params, &bad) || bad) {
            fprintf(stderr, "partfit masks: bad option '%s' (see --help)\n", argv[i]);
            return 2;
        }
    }
    pf_features *bank;
    enum pf_status status = pf_features_new(&params, &bank);
    if (status != PF_OK)
        return cli_fail("masks", "feature parameters", status);
    const size_t P = (size_t)params.patch_size, dim = pf_features_dim(bank);
    const size_t scale = 2, cell = P * scale + 4;
    const size_t cols = (size_t)ceil(sqrt((double)dim * 1.5)), rows = (dim + cols - 1) / cols;
    cli_image canvas;
    float *mask = malloc(P * P * sizeof(float));
    if (!mask || cli_image_alloc(&canvas, cols * cell, rows * cell, 3) != 0) {
        free(mask);
        pf_features_free(bank);
        fprintf(stderr, "partfit masks: out of memory\n");
        return 1;
    }
    memset(canvas.data, 40, canvas.width * canvas.height * 3);
    for (size_t j = 0; j < dim; j++) {
        pf_features_mask(bank, j, mask, P * P);
        float peak = 0;
        for (size_t o = 0; o < P * P; o++)
            peak = mask[o] > peak ? mask[o] : peak;
        size_t cx = (j % cols) * cell + 2, cy = (j / cols) * cell + 2;
        for (size_t y = 0; y < P * scale; y++)
            for (size_t x = 0; x < P * scale; x++) {
                float v = peak > 0 ? mask[(y / scale) * P + x / scale] / peak : 0;
                uint8_t *px = canvas.data + ((cy + y) * canvas.width + cx + x) * 3;
                /* A warm ramp: black, red, yellow, white. */
                px[0] = (uint8_t)(255 * fminf(1, 3 * v));
                px[1] = (uint8_t)(255 * fminf(1, fmaxf(0, 3 * v - 1)));
                px[2] = (uint8_t)(255 * fminf(1, fmaxf(0, 3 * v - 2)));
            }
    }
    int rc = cli_image_save(out_path, &canvas);
    if (rc == 0)
        printf("%zu masks (%zu x %zu) drawn to %s\n", dim, P, P, out_path);
    cli_image_release(&canvas);
    free(mask);
    pf_features_free(bank);
    return rc == 0 ? 0 : 1;
}

int cmd_features(int argc, char **argv)
{
    pf_feature_params params;
    pf_feature_params_default(&params);
    const char *image_path = NULL, *at = NULL;
    int reference = 0, bad = 0;
    for (int i = 1; i < argc; i++) {
        if (!strcmp(argv[i], "--help")) {
            printf("usage: partfit features IMAGE --at X,Y [--reference] [feature options]\n"
                   "Prints the descriptor of pixel (X, Y), one component a line.\n"
                   "  --reference      by the explicit masks (slow) instead of the fast path\n%s",
                   feature_options_help);
            return 0;
        } else if (!strcmp(argv[i], "--at") && i + 1 < argc) {
            at = argv[++i];
        } else if (!strcmp(argv[i], "--reference")) {
            reference = 1;
        } else if (argv[i][0] != '-' && !image_path) {
            image_path = argv[i];
        } else if (!parse_feature_option(argc, argv, &i, &params, &bad) || bad) {
            fprintf(stderr, "partfit features: bad option '%s' (see --help)\n", argv[i]);
            return 2;
        }
    }
    size_t x, y;
    if (!image_path || !at || cli_parse_xy(at, &x, &y) != 0) {
        fprintf(stderr, "usage: partfit features IMAGE --at X,Y (see --help)\n");
        return 2;
    }
    cli_image file;
    if (cli_image_load(image_path, &file) != 0)
        return 1;
    pf_image_view view = cli_image_view(&file);
    pf_image *intensity = NULL;
    pf_features *bank = NULL;
    pf_feature_map *map = NULL;
    float *desc = NULL;
    enum pf_status status = pf_intensity(&view, &intensity);
    const char *what = "image";
    if (status == PF_OK && (what = "feature parameters", status = pf_features_new(&params, &bank)) == PF_OK) {
        size_t dim = pf_features_dim(bank);
        desc = malloc(dim * sizeof(float));
        what = "descriptor";
        if (!desc)
            status = PF_ERR_NOMEM;
        else if (reference)
            status = pf_features_reference(bank, intensity, x, y, desc, dim);
        else if ((status = pf_feature_map_new(bank, intensity, &map)) == PF_OK)
            status = pf_feature_map_at(map, x, y, desc, dim);
        if (status == PF_OK)
            for (size_t j = 0; j < dim; j++)
                printf("%.7g\n", desc[j]);
    }
    int rc = status == PF_OK ? 0 : cli_fail("features", what, status);
    free(desc);
    pf_feature_map_free(map);
    pf_features_free(bank);
    pf_image_free(intensity);
    cli_image_release(&file);
    return rc;
}
