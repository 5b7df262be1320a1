/* partfit masks / partfit features: look at the feature stage. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"
#include "dataset.h"

int cli_feature_option(int argc, char **argv, int *i, pf_feature_params *p, int *bad)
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

const char cli_feature_options_help[] =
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
                   cli_feature_options_help);
            return 0;
        } else if (!strcmp(argv[i], "--out") && i + 1 < argc) {
            out_path = argv[++i];
        } else if (!cli_feature_option(argc, argv, &i, &params, &bad) || bad) {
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

/* features --data ... --libsvm OUT: the sampled training vectors in libsvm's text format. */
static int write_training_vectors(const cli_dataset_options *data, const pf_feature_params *params,
                                  const char *out_path)
{
    pf_features *bank;
    enum pf_status st = pf_features_new(params, &bank);
    if (st != PF_OK)
        return cli_fail("features", "feature parameters", st);
    cli_dataset d;
    pf_corner_sampling sampling;
    pf_corner_sampling_default(&sampling);
    pf_sample_set set = {0};
    int rc = cli_dataset_load(data, &d);
    pf_corner_image *views = rc == 0 ? malloc(d.n * sizeof *views) : NULL;
    if (rc == 0 && views) {
        cli_dataset_views(&d, views);
        for (size_t i = 0; i < d.n && st == PF_OK; i++)
            st = pf_sample_image(bank, &views[i], &sampling, i, &set);
        FILE *out = st == PF_OK ? fopen(out_path, "w") : NULL;
        if (st != PF_OK)
            rc = cli_fail("features", "sampling", st);
        else if (!out) {
            fprintf(stderr, "partfit features: cannot write %s\n", out_path);
            rc = 1;
        } else {
            st = pf_sample_set_write_libsvm(&set, out);
            if (fclose(out) != 0 || st != PF_OK) {
                fprintf(stderr, "partfit features: writing %s failed\n", out_path);
                rc = 1;
            } else
                printf("%zu vectors of %zu features from %zu images written to %s\n", set.n,
                       set.dim, d.n, out_path);
        }
    } else
        rc = 1;
    free(views);
    pf_sample_set_free(&set);
    cli_dataset_free(&d);
    pf_features_free(bank);
    return rc;
}

int cmd_features(int argc, char **argv)
{
    pf_feature_params params;
    pf_feature_params_default(&params);
    const char *image_path = NULL, *at = NULL, *libsvm_out = NULL;
    int reference = 0, bad = 0;
    cli_dataset_options data;
    cli_dataset_options_default(&data);
    for (int i = 1; i < argc; i++) {
        if (!strcmp(argv[i], "--help")) {
            printf("usage: partfit features IMAGE --at X,Y [--reference] [feature options]\n"
                   "       partfit features --data ANNOTATIONS[:A-B] ... [--synth N] --libsvm OUT.txt\n"
                   "Prints the descriptor of pixel (X, Y), one component a line; or writes the\n"
                   "training vectors train-corners would sample (label 1 corner, -1 not) in\n"
                   "libsvm's format, for svm-train and grid.py.\n"
                   "  --reference      by the explicit masks (slow) instead of the fast path\n"
                   "  --size PX        (with --data) the cube size to sample at (default 80)\n%s",
                   cli_feature_options_help);
            return 0;
        } else if (cli_dataset_option(argc, argv, &i, &data)) {
        } else if (!strcmp(argv[i], "--libsvm") && i + 1 < argc) {
            libsvm_out = argv[++i];
        } else if (!strcmp(argv[i], "--at") && i + 1 < argc) {
            at = argv[++i];
        } else if (!strcmp(argv[i], "--reference")) {
            reference = 1;
        } else if (argv[i][0] != '-' && !image_path) {
            image_path = argv[i];
        } else if (!cli_feature_option(argc, argv, &i, &params, &bad) || bad) {
            fprintf(stderr, "partfit features: bad option '%s' (see --help)\n", argv[i]);
            return 2;
        }
    }
    if (libsvm_out)
        return write_training_vectors(&data, &params, libsvm_out);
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
