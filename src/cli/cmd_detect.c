/* partfit detect: pixels to cubes; partfit bundle: a detector file from its parts. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "cli.h"

#ifndef PF_DATADIR
#define PF_DATADIR "/usr/local/share/partfit"
#endif

static const char detect_usage[] =
    "usage: partfit detect [--model FILE] [--json] [--overlay OUT.png] [--heatmap OUT.png] IMAGE...\n"
    "Finds cubes: corner heatmap, candidates, exact shape search. With --json one JSON object\n"
    "a line per image on stdout; else a readable summary. Errors go to stderr (exit status 1).\n"
    "  --model FILE         a detector bundle (default: $PARTFIT_MODEL, ./models/cube.pfd, or\n"
    "                       the installed " PF_DATADIR "/cube.pfd)\n"
    "  --overlay OUT.png    the image with each cube's wireframe, corners and score\n"
    "  --heatmap OUT.png    the corner heatmap of the level that found the best cube\n"
    "                       (with several images, %d in either name is the image's number)\n"
    "  --threshold T        detection threshold on the search objective (default: the bundle's)\n"
    "  -K N                 candidates a pyramid level that may seed a cube (default 18)\n"
    "  --extra-candidates N weaker ones a level that may only complete one (default 20)\n"
    "  --seed-members N     how many of a cube's seed corners must be among the K (default\n"
    "                       all; 3 finds more cubes at about twice the search's time)\n"
    "  --max-missing N      corners a cube may miss (default 3)\n"
    "  --beta B             weight of the corners' SVM margins against the shape score (default 1)\n"
    "  --step N             heatmap grid step (default 2)\n"
    "  --min-rigidity R     least rigidity of a reported cube's fitted camera, 0..1 (default\n"
    "                       0.9; 0 accepts any affine camera, for boxes of other proportions)\n"
    "  --search-rigidity R  the search's own bar (default 0.7): fits between the two claim\n"
    "                       their corners and are not reported\n"
    "  --min-edge-support F the least fraction of a cube's nine edges the image must show\n"
    "                       (default 0.6; 0 skips the test)\n"
    "  --refine-radius R    a found cube's corners move onto where the edges nearby meet,\n"
    "                       within R level pixels (default 3; 0 keeps the heatmap's peaks)\n"
    "  --min-size F --max-size F   cube sizes searched, over the image's shorter side\n"
    "                       (default 0.2 and 0.5625: cubes up to about 0.7; 0.9 adds a\n"
    "                       level for larger ones)\n"
    "  --level N            only the N-th pyramid level (1 for the largest cubes; default\n"
    "                       every level)\n"
    "  --threads N          pyramid levels on up to N threads (default 1; the same result)\n"
    "  --window X,Y,W,H     candidates only in this window of each image, pixels (its\n"
    "                       margins those of the whole image's levels; sizes the image's)\n"
    "  --track              the images are a video's frames: each looks for the last one's\n"
    "                       cubes (up to 4), each one's corners near where they were, on its\n"
    "                       level (many times faster); then once more, twice as far; at the\n"
    "                       whole frame when none is found, when the last had none, and\n"
    "                       every 15th frame\n"
    "  --spread             with --track, each whole look takes one pyramid level: a lost\n"
    "                       cube's, else the next in turn (about a third of the time; a\n"
    "                       cube found up to three frames later)\n"
    "  --track-margin M     how far a corner may move from one frame to the next, M times\n"
    "                       the frame's shorter side (default 0.12)\n"
    "  --max-search-fits N  a level's search may evaluate at most N fits, else an error\n"
    "                       (default no limit; for bundles one does not trust)\n"
    "  --full               the full heatmap instead of the cascade\n"
    "  --exact              exact-mode SVM (libsvm's values; slow)\n"
    "  --no-types           candidates of any part type (the bundle's type SVM unused)\n"
    "  --quiet              no progress bar\n";

/* The bundle the tool uses when none is named. */
static const char *default_model(const char *argv0, char *buf, size_t cap)
{
    const char *env = getenv("PARTFIT_MODEL");
    if (env && *env)
        return env;
    if (access("models/cube.pfd", R_OK) == 0)
        return "models/cube.pfd";
    /* Beside the tool in a build tree: build/partfit -> models/cube.pfd. */
    const char *slash = strrchr(argv0, '/');
    if (slash && (size_t)(slash - argv0) + 32 < cap) {
        snprintf(buf, cap, "%.*s/../models/cube.pfd", (int)(slash - argv0), argv0);
        if (access(buf, R_OK) == 0)
            return buf;
    }
    return PF_DATADIR "/cube.pfd";
}

/* A file name for image i: the pattern with %d replaced, or as it is. */
static void name_for(const char *pattern, size_t i, char *buf, size_t cap)
{
    const char *p = strstr(pattern, "%d");
    if (!p)
        snprintf(buf, cap, "%s", pattern);
    else
        snprintf(buf, cap, "%.*s%zu%s", (int)(p - pattern), pattern, i, p + 2);
}

static void json_string(FILE *out, const char *s)
{
    fputc('"', out);
    for (; *s; s++) {
        unsigned char c = (unsigned char)*s;
        if (c == '"' || c == '\\')
            fprintf(out, "\\%c", c);
        else if (c < 0x20)
            fprintf(out, "\\u%04x", c);
        else
            fputc(c, out);
    }
    fputc('"', out);
}

/* The JSON layout of the end-to-end detector (one object, one line). */
void cli_print_detections_json(FILE *out, const char *image, size_t width, size_t height,
                               const pf_detections *r)
{
    fprintf(out, "{\"image\": ");
    if (image)
        json_string(out, image);
    else
        fprintf(out, "null");
    fprintf(out, ", \"width\": %zu, \"height\": %zu, \"detections\": [", width, height);
    for (size_t i = 0; i < r->n_objects; i++) {
        const pf_object *o = &r->objects[i];
        fprintf(out, "%s{\"model\": ", i ? ", " : "");
        json_string(out, o->model);
        fprintf(out, ", \"score\": %.6g, \"shape_score\": %.6g, \"confidence\": %.6g, ",
                o->score, o->shape_score, o->confidence);
        if (isfinite(o->rigidity))
            fprintf(out, "\"rigidity\": %.4f, \"points\": [", o->rigidity);
        else
            fprintf(out, "\"rigidity\": null, \"points\": [");
        for (size_t j = 0; j < o->n_points; j++)
            fprintf(out, "%s[%.2f, %.2f]", j ? ", " : "", o->points[j][0], o->points[j][1]);
        fprintf(out, "], \"observed\": [");
        for (size_t j = 0; j < o->n_points; j++)
            fprintf(out, "%s%s", j ? ", " : "", o->observed[j] ? "true" : "false");
        fprintf(out, "], \"map\": [");
        for (int r2 = 0; r2 < 2; r2++) {
            fprintf(out, "%s[", r2 ? ", " : "");
            for (size_t c = 0; c < o->map_cols; c++)
                fprintf(out, "%s%.6g", c ? ", " : "", o->map[r2][c]);
            fprintf(out, "]");
        }
        fprintf(out, "]}");
    }
    const pf_detect_timing *t = &r->timing;
    fprintf(out,
            "], \"timing_ms\": {\"features\": %.2f, \"svm\": %.2f, \"candidates\": %.2f, "
            "\"search\": %.2f, \"total\": %.2f}}\n",
            t->features_ms, t->svm_ms, t->candidates_ms, t->search_ms, t->total_ms);
}

/* A cube's wireframe: the outline 1..6, and the front vertex 0 joined to 1, 3 and 5. */
static const int cube_edges[9][2] = {{1, 2}, {2, 3}, {3, 4}, {4, 5}, {5, 6}, {6, 1},
                                     {0, 1}, {0, 3}, {0, 5}};

void cli_draw_object(cli_image *canvas, const pf_object *o, int best)
{
    const uint32_t colour = best ? 0x30ff60 : 0xffd030;
    const double size = fmax(canvas->width, canvas->height);
    const int thick = size > 900 ? 3 : 2;
    if (o->n_points == 7)
        for (int e = 0; e < 9; e++) {
            const double *a = o->points[cube_edges[e][0]], *b = o->points[cube_edges[e][1]];
            cli_draw_line(canvas, a[0], a[1], b[0], b[1], colour, thick);
        }
    for (size_t j = 0; j < o->n_points; j++)
        cli_draw_circle(canvas, o->points[j][0], o->points[j][1], thick * 2.5, o->observed[j] ? 0xff3030 : 0xffffff,
                        o->observed[j] ? -1 : thick);
    char text[64];
    snprintf(text, sizeof text, "%s %.2f", o->model, o->score);
    double top = o->points[0][1], left = o->points[0][0];
    for (size_t j = 0; j < o->n_points; j++) {
        top = fmin(top, o->points[j][1]);
        left = fmin(left, o->points[j][0]);
    }
    cli_draw_text(canvas, left, top - 8 > 12 ? top - 8 : 12, text, size / 1200.0 + 0.3, colour);
}

/* The heatmap over the window it was computed in (the whole image without one). */
static void draw_heatmap_in_window(cli_image *canvas, const pf_detect_options *o, const pf_image *heat)
{
    if (o->roi_width == 0) {
        cli_draw_heatmap(canvas, heat, 0.65);
        return;
    }
    cli_image part;
    if (cli_image_alloc(&part, o->roi_width, o->roi_height, 3) != 0)
        return;
    for (int back = 0; back < 2; back++) {
        for (size_t y = 0; y < o->roi_height; y++) {
            uint8_t *whole = canvas->data + ((o->roi_y + y) * canvas->width + o->roi_x) * 3;
            uint8_t *window = part.data + y * o->roi_width * 3;
            if (back)
                memcpy(whole, window, o->roi_width * 3);
            else
                memcpy(window, whole, o->roi_width * 3);
        }
        if (!back)
            cli_draw_heatmap(&part, heat, 0.65);
    }
    cli_image_release(&part);
}

static void progress(size_t done, size_t total)
{
    const int width = 30;
    int filled = (int)(width * done / (total ? total : 1));
    fprintf(stderr, "\r[%.*s%*s] %zu/%zu", filled, "##############################", width - filled, "",
            done, total);
    if (done == total)
        fputc('\n', stderr);
    fflush(stderr);
}

int cmd_detect(int argc, char **argv)
{
    const char *model_path = NULL, *overlay = NULL, *heatmap = NULL;
    int json = 0, quiet = 0, track = 0, spread = 0;
    double track_margin = PF_TRACK_MARGIN;
    pf_detect_options opt;
    pf_detect_options_default(&opt);
    const char **images = malloc((size_t)argc * sizeof *images);
    size_t n_images = 0;
    if (!images)
        return 1;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        int v = i + 1 < argc;
        if (!strcmp(a, "--help")) {
            fputs(detect_usage, stdout);
            free(images);
            return 0;
        } else if (!strcmp(a, "--json")) {
            json = 1;
        } else if (!strcmp(a, "--quiet")) {
            quiet = 1;
        } else if (!strcmp(a, "--full")) {
            opt.cascade = 0;
        } else if (!strcmp(a, "--exact")) {
            opt.exact = 1;
        } else if (!strcmp(a, "--no-types")) {
            opt.part_types = 0;
        } else if (!strcmp(a, "--track")) {
            track = 1;
        } else if (!strcmp(a, "--spread")) {
            spread = 1;
        } else if (v && !strcmp(a, "--track-margin")) {
            track_margin = atof(argv[++i]);
        } else if (v && !strcmp(a, "--window")) {
            char end;
            if (sscanf(argv[++i], "%zu,%zu,%zu,%zu%c", &opt.roi_x, &opt.roi_y, &opt.roi_width,
                       &opt.roi_height, &end) != 4 || argv[i][0] == '-') {
                fprintf(stderr, "partfit detect: --window wants X,Y,W,H in pixels\n");
                free(images);
                return 2;
            }
        } else if (v && !strcmp(a, "--model")) {
            model_path = argv[++i];
        } else if (v && !strcmp(a, "--overlay")) {
            overlay = argv[++i];
        } else if (v && !strcmp(a, "--heatmap")) {
            heatmap = argv[++i];
        } else if (v && !strcmp(a, "--threshold")) {
            opt.threshold = atof(argv[++i]);
        } else if (v && !strcmp(a, "--beta")) {
            opt.confidence_weight = atof(argv[++i]);
        } else if (v && !strcmp(a, "--min-edge-support")) {
            opt.min_edge_support = atof(argv[++i]);
        } else if (v && !strcmp(a, "--refine-radius")) {
            opt.refine_radius = atof(argv[++i]);
        } else if (v && !strcmp(a, "--search-rigidity")) {
            opt.search_rigidity = atof(argv[++i]);
        } else if (v && !strcmp(a, "--min-rigidity")) {
            opt.min_rigidity = atof(argv[++i]);
        } else if (v && !strcmp(a, "--step")) {
            opt.step = strtoul(argv[++i], NULL, 10);
        } else if (v && !strcmp(a, "-K")) {
            opt.max_candidates = strtoul(argv[++i], NULL, 10);
        } else if (v && !strcmp(a, "--max-search-fits")) {
            opt.max_search_fits = atof(argv[++i]);
        } else if (v && !strcmp(a, "--level")) {
            opt.level = strtoul(argv[++i], NULL, 10);
        } else if (v && !strcmp(a, "--threads")) {
            opt.threads = strtoul(argv[++i], NULL, 10);
        } else if (v && !strcmp(a, "--seed-members")) {
            opt.seed_members = strtoul(argv[++i], NULL, 10);
        } else if (v && !strcmp(a, "--extra-candidates")) {
            opt.extra_candidates = strtoul(argv[++i], NULL, 10);
        } else if (v && !strcmp(a, "--max-missing")) {
            opt.max_missing = strtoul(argv[++i], NULL, 10);
        } else if (v && !strcmp(a, "--min-size")) {
            opt.min_size = atof(argv[++i]);
        } else if (v && !strcmp(a, "--max-size")) {
            opt.max_size = atof(argv[++i]);
        } else if (a[0] != '-' || !strcmp(a, "-")) {
            images[n_images++] = a;
        } else {
            fprintf(stderr, "partfit detect: bad option '%s' (see --help)\n", a);
            free(images);
            return 2;
        }
    }
    if (spread && !track) {
        fprintf(stderr, "partfit detect: --spread is for --track\n");
        free(images);
        return 2;
    }
    if (n_images == 0) {
        fprintf(stderr, "partfit detect: no image given (see --help)\n");
        free(images);
        return 2;
    }
    char buf[4096];
    if (!model_path)
        model_path = default_model(argv[0] ? argv[0] : "", buf, sizeof buf);
    pf_detector *det;
    enum pf_status st = pf_detector_load_file(model_path, &det);
    if (st != PF_OK) {
        free(images);
        return cli_fail("detect", model_path, st);
    }
    opt.keep_heatmap = heatmap != NULL;
    const int show_progress = !quiet && n_images > 1 && isatty(2);
    int failures = 0;
    /* With --track, the video's frames go through a tracker. */
    pf_tracker *tracker = NULL;
    if (track) {
        pf_tracker_options to;
        pf_tracker_options_default(&to);
        to.margin = track_margin;
        to.spread = spread;
        st = pf_tracker_new(det, &to, &tracker);
        if (st != PF_OK) {
            pf_detector_free(det);
            free(images);
            return cli_fail("detect", "--track-margin", st);
        }
    }
    for (size_t i = 0; i < n_images; i++) {
        cli_image img;
        if (cli_image_load(images[i], &img) != 0) {
            failures++;
            pf_tracker_reset(tracker); /* a frame missing: the next one starts again */
            continue;
        }
        pf_image_view view = cli_image_view(&img);
        pf_detect_options frame = opt;
        pf_detections *r = NULL;
        st = tracker ? pf_tracker_detect(tracker, &view, &opt, &r) : pf_detect(det, &view, &opt, &r);
        if (st != PF_OK) {
            cli_fail("detect", images[i], st);
            failures++;
            pf_tracker_reset(tracker);
            cli_image_release(&img);
            continue;
        }
        if (tracker) {
            /* Where the look that found these was made, for the heatmap. */
            pf_tracker_stats ts;
            pf_tracker_get_stats(tracker, &ts);
            frame.roi_x = ts.roi_x;
            frame.roi_y = ts.roi_y;
            frame.roi_width = ts.roi_width;
            frame.roi_height = ts.roi_height;
        }
        if (json) {
            cli_print_detections_json(stdout, images[i], img.width, img.height, r);
        } else {
            printf("%s: %zu cube%s (%zux%zu, %.0f ms)\n", images[i], r->n_objects,
                   r->n_objects == 1 ? "" : "s", img.width, img.height, r->timing.total_ms);
            for (size_t k = 0; k < r->n_objects; k++) {
                const pf_object *o = &r->objects[k];
                size_t seen = 0;
                for (size_t j = 0; j < o->n_points; j++)
                    seen += o->observed[j];
                printf("  %s score %.3f (shape %.3f, corners %.3f), %zu of %zu corners seen:", o->model,
                       o->score, o->shape_score, o->confidence, seen, o->n_points);
                for (size_t j = 0; j < o->n_points; j++)
                    printf(" (%.1f, %.1f)%s", o->points[j][0], o->points[j][1], o->observed[j] ? "" : "?");
                printf("\n");
            }
        }
        char name[4096];
        if (heatmap && r->heatmap) {
            cli_image canvas;
            if (cli_image_alloc(&canvas, img.width, img.height, 3) == 0) {
                memcpy(canvas.data, img.data, img.width * img.height * 3);
                draw_heatmap_in_window(&canvas, &frame, r->heatmap);
                name_for(heatmap, i, name, sizeof name);
                failures += cli_image_save(name, &canvas) != 0;
                cli_image_release(&canvas);
            }
        }
        if (overlay) {
            for (size_t k = r->n_objects; k-- > 0;)
                cli_draw_object(&img, &r->objects[k], k == 0);
            name_for(overlay, i, name, sizeof name);
            failures += cli_image_save(name, &img) != 0;
        }
        pf_detections_free(r);
        cli_image_release(&img);
        if (show_progress)
            progress(i + 1, n_images);
    }
    pf_tracker_free(tracker);
    pf_detector_free(det);
    free(images);
    return failures ? 1 : 0;
}

int cmd_bundle(int argc, char **argv)
{
    pf_detector_desc desc;
    memset(&desc, 0, sizeof desc);
    pf_feature_params_default(&desc.features);
    desc.train_size = 80;
    desc.threshold = NAN; /* the search's default unless --threshold */
    const char *svm_path = NULL, *pre_path = NULL, *rerank_path = NULL, *types_path = NULL;
    const char *out = NULL;
    const char *shape_paths[PF_DETECTOR_MAX_SHAPES];
    desc.rerank_pool = 60;
    desc.rerank_context = 1.6;
    desc.rerank_scale = 1;
    desc.type_margin = 0.5;
    size_t n_shapes = 0;
    int bad = 0;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        int v = i + 1 < argc;
        if (!strcmp(a, "--help")) {
            printf("usage: partfit bundle --corner-svm M [--prefilter P --prefilter-threshold T]\n"
                   "       [--reranker R [--rerank-pool N] [--rerank-context C] [--rerank-scale A]\n"
                   "        [--rerank-offset B]] [--types Y [--type-margin M]]\n"
                   "       --shape S [--shape S2 ...] [--train-size PX] [--threshold T] --out cube.pfd\n"
                   "Puts a detector together: the corner SVM (and its cascade prefilter), the\n"
                   "feature parameters it was trained with (feature options), the cube size it\n"
                   "was trained at, and shape models. Checks that the parts fit together.\n"
                   "  --types Y           the part-type SVM of the candidates (partfit train-types)\n"
                   "  --type-margin M     a candidate takes a type when it wins by more (default 0.5)\n%s",
                   cli_feature_options_help);
            return 0;
        } else if (cli_feature_option(argc, argv, &i, &desc.features, &bad) && !bad) {
        } else if (v && !strcmp(a, "--corner-svm")) {
            svm_path = argv[++i];
        } else if (v && !strcmp(a, "--prefilter")) {
            pre_path = argv[++i];
        } else if (v && !strcmp(a, "--prefilter-threshold")) {
            desc.prefilter_threshold = atof(argv[++i]);
        } else if (v && !strcmp(a, "--reranker")) {
            rerank_path = argv[++i];
        } else if (v && !strcmp(a, "--rerank-pool")) {
            desc.rerank_pool = strtoul(argv[++i], NULL, 10);
        } else if (v && !strcmp(a, "--rerank-context")) {
            desc.rerank_context = atof(argv[++i]);
        } else if (v && !strcmp(a, "--rerank-scale")) {
            desc.rerank_scale = atof(argv[++i]);
        } else if (v && !strcmp(a, "--rerank-offset")) {
            desc.rerank_offset = atof(argv[++i]);
        } else if (v && !strcmp(a, "--types")) {
            types_path = argv[++i];
        } else if (v && !strcmp(a, "--type-margin")) {
            desc.type_margin = atof(argv[++i]);
        } else if (v && !strcmp(a, "--shape") && n_shapes < PF_DETECTOR_MAX_SHAPES) {
            shape_paths[n_shapes++] = argv[++i];
        } else if (v && !strcmp(a, "--train-size")) {
            desc.train_size = atof(argv[++i]);
        } else if (v && !strcmp(a, "--threshold")) {
            desc.threshold = atof(argv[++i]);
        } else if (v && !strcmp(a, "--out")) {
            out = argv[++i];
        } else {
            fprintf(stderr, "partfit bundle: bad option '%s' (see --help)\n", a);
            return 2;
        }
    }
    if (!svm_path || !out || n_shapes == 0) {
        fprintf(stderr, "partfit bundle: --corner-svm, --shape and --out are required (see --help)\n");
        return 2;
    }
    pf_svm_model *svm = NULL, *pre = NULL, *rerank = NULL, *types = NULL;
    pf_shape *shapes[PF_DETECTOR_MAX_SHAPES] = {0};
    pf_detector *det = NULL;
    const char *what = svm_path;
    enum pf_status st = pf_svm_load_file(svm_path, &svm);
    if (st == PF_OK && pre_path)
        st = pf_svm_load_file(what = pre_path, &pre);
    if (st == PF_OK && rerank_path)
        st = pf_svm_load_file(what = rerank_path, &rerank);
    if (st == PF_OK && types_path)
        st = pf_svm_load_file(what = types_path, &types);
    for (size_t k = 0; k < n_shapes && st == PF_OK; k++)
        st = pf_shape_load_file(what = shape_paths[k], &shapes[k]);
    if (st == PF_OK) {
        desc.corner_svm = svm;
        desc.prefilter = pre;
        desc.reranker = rerank;
        desc.type_svm = types;
        desc.n_shapes = n_shapes;
        for (size_t k = 0; k < n_shapes; k++)
            desc.shapes[k] = shapes[k];
        what = "the parts together";
        st = pf_detector_new(&desc, &det);
    }
    if (st == PF_OK)
        st = pf_detector_save_file(det, what = out);
    int rc = st == PF_OK ? 0 : cli_fail("bundle", what, st);
    if (rc == 0)
        printf("wrote %s\n", out);
    pf_detector_free(det);
    pf_svm_free(svm);
    pf_svm_free(pre);
    pf_svm_free(rerank);
    pf_svm_free(types);
    for (size_t k = 0; k < n_shapes; k++)
        pf_shape_free(shapes[k]);
    return rc;
}
