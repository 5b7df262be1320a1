/* partfit heatmap: the corner heatmap of an image, drawn over it, and its candidates. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"

static const char usage_text[] =
    "usage: partfit heatmap IMAGE --model corner.model [--out heat.png] [--candidates K] [--json]\n"
    "Scores every pixel with the corner SVM (its margin: the paper's corner-heatmap), draws the\n"
    "heatmap over the image with the K strongest candidates marked, and with --json prints\n"
    "{\"candidates\": [[x, y, score], ...]} in the image's pixels.\n"
    "  --model FILE       the corner SVM (libsvm format)\n"
    "  --prefilter FILE   a linear prefilter for the cascade, with --threshold T\n"
    "  --scale S          resize the image by S first (default 1); coordinates stay the image's\n"
    "  --exact            exact-mode SVM (libsvm's values; slow)\n"
    "  --min-distance D   candidate suppression radius in pixels (default 3)\n";

/* A colour ramp for margins: blue below the decision boundary, through black at it, to red,
 * yellow and white above. */
static void ramp(float v, uint8_t *rgb)
{
    float t = v < -2 ? -2 : v > 2 ? 2 : v;
    if (t < 0) {
        rgb[0] = 0;
        rgb[1] = 0;
        rgb[2] = (uint8_t)(-t * 100);
    } else {
        rgb[0] = (uint8_t)fminf(255, 255 * t);
        rgb[1] = (uint8_t)fminf(255, fmaxf(0, 255 * (t - 1)));
        rgb[2] = (uint8_t)fminf(255, fmaxf(0, 255 * (t - 1.5f) * 2));
    }
}

void cli_draw_heatmap(cli_image *canvas, const pf_image *heat, double alpha)
{
    for (size_t y = 0; y < canvas->height; y++)
        for (size_t x = 0; x < canvas->width; x++) {
            size_t hx = x * heat->width / canvas->width, hy = y * heat->height / canvas->height;
            uint8_t c[3];
            ramp(heat->data[hy * heat->stride + hx], c);
            uint8_t *px = canvas->data + (y * canvas->width + x) * 3;
            for (int k = 0; k < 3; k++)
                px[k] = (uint8_t)((1 - alpha) * px[k] + alpha * c[k]);
        }
}

int cmd_heatmap(int argc, char **argv)
{
    const char *image_path = NULL, *model_path = NULL, *pre_path = NULL, *out_path = NULL;
    double threshold = 0, scale = 1, min_distance = 3;
    size_t k = 20;
    int json = 0, exact = 0, have_threshold = 0;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        int has_value = i + 1 < argc;
        if (!strcmp(a, "--help")) {
            fputs(usage_text, stdout);
            return 0;
        } else if (!strcmp(a, "--json")) {
            json = 1;
        } else if (!strcmp(a, "--exact")) {
            exact = 1;
        } else if (has_value && !strcmp(a, "--model")) {
            model_path = argv[++i];
        } else if (has_value && !strcmp(a, "--prefilter")) {
            pre_path = argv[++i];
        } else if (has_value && !strcmp(a, "--threshold")) {
            threshold = atof(argv[++i]);
            have_threshold = 1;
        } else if (has_value && !strcmp(a, "--out")) {
            out_path = argv[++i];
        } else if (has_value && !strcmp(a, "--candidates")) {
            k = strtoul(argv[++i], NULL, 10);
        } else if (has_value && !strcmp(a, "--scale")) {
            scale = atof(argv[++i]);
        } else if (has_value && !strcmp(a, "--min-distance")) {
            min_distance = atof(argv[++i]);
        } else if (a[0] != '-' && !image_path) {
            image_path = a;
        } else {
            fprintf(stderr, "partfit heatmap: bad option '%s' (see --help)\n", a);
            return 2;
        }
    }
    if (!image_path || !model_path || !(scale > 0) || (pre_path && !have_threshold)) {
        fprintf(stderr, "%s", usage_text);
        return 2;
    }
    cli_image file;
    if (cli_image_load(image_path, &file) != 0)
        return 1;
    pf_image_view view = cli_image_view(&file);
    pf_image *full = NULL, *work = NULL, *heat = NULL;
    pf_svm_model *model = NULL, *pre = NULL;
    pf_features *bank = NULL;
    pf_feature_params fp;
    pf_feature_params_default(&fp);
    const char *what = "image";
    enum pf_status st = pf_intensity(&view, &full);
    if (st == PF_OK) {
        size_t w = (size_t)lround(full->width * scale), h = (size_t)lround(full->height * scale);
        what = "resizing";
        st = scale == 1 ? PF_OK : pf_image_resize(full, w ? w : 1, h ? h : 1, &work);
        if (scale == 1) {
            work = full;
            full = NULL;
        }
    }
    if (st == PF_OK && (what = model_path, st = pf_svm_load_file(model_path, &model)) == PF_OK &&
        (!pre_path || (what = pre_path, st = pf_svm_load_file(pre_path, &pre)) == PF_OK) &&
        (what = "features", st = pf_features_new(&fp, &bank)) == PF_OK) {
        pf_heatmap_params hp;
        pf_heatmap_params_default(&hp);
        hp.exact = exact;
        hp.prefilter = pre;
        hp.prefilter_threshold = threshold;
        pf_heatmap_stats stats;
        what = "heatmap";
        st = pf_heatmap(bank, model, work, &hp, &heat, &stats);
        if (st == PF_OK && !json)
            fprintf(stderr, "heatmap %zux%zu: features %.1f ms, prefilter %.1f ms, svm %.1f ms (%zu of %zu pixels scored)\n",
                    heat->width, heat->height, stats.features_ms, stats.prefilter_ms, stats.svm_ms,
                    stats.full_evaluated, stats.pixels);
    }
    pf_candidate *cand = NULL;
    size_t n = 0;
    if (st == PF_OK) {
        pf_candidate_params cp;
        pf_candidate_params_default(&cp);
        cp.max_candidates = k;
        cp.min_distance = min_distance;
        cp.threshold = -1e30;
        cand = malloc((k ? k : 1) * sizeof *cand);
        what = "candidates";
        st = cand ? pf_heatmap_candidates(heat, &cp, cand, k, &n) : PF_ERR_NOMEM;
        /* Back to the image's pixels (pixel centres to pixel centres). */
        const double rx = (double)file.width / (double)heat->width;
        const double ry = (double)file.height / (double)heat->height;
        for (size_t i = 0; i < n; i++) {
            cand[i].x = (cand[i].x + 0.5) * rx - 0.5;
            cand[i].y = (cand[i].y + 0.5) * ry - 0.5;
        }
    }
    int rc = 0;
    if (st != PF_OK) {
        rc = cli_fail("heatmap", what, st);
    } else {
        if (json) {
            printf("{\"candidates\": [");
            for (size_t i = 0; i < n; i++)
                printf("%s[%.2f, %.2f, %.4f]", i ? ", " : "", cand[i].x, cand[i].y, cand[i].confidence);
            printf("]}\n");
        } else {
            for (size_t i = 0; i < n; i++)
                printf("%.2f %.2f %.4f\n", cand[i].x, cand[i].y, cand[i].confidence);
        }
        if (out_path) {
            cli_draw_heatmap(&file, heat, 0.6);
            for (size_t i = 0; i < n; i++) {
                cli_draw_circle(&file, cand[i].x, cand[i].y, 5, 0x00ff00, 2);
                char label[24];
                snprintf(label, sizeof label, "%zu", i + 1);
                cli_draw_text(&file, cand[i].x + 6, cand[i].y - 6, label, 0.4, 0x00ff00);
            }
            rc = cli_image_save(out_path, &file) != 0;
        }
    }
    free(cand);
    pf_image_free(full);
    pf_image_free(work);
    pf_image_free(heat);
    pf_svm_free(model);
    pf_svm_free(pre);
    pf_features_free(bank);
    cli_image_release(&file);
    return rc;
}
