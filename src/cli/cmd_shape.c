/* partfit train-shape: learn a cube shape model by EM; partfit fit: the correspondence search on
 * candidates from any part detector. */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "cli.h"
#include "json.h"

/* ---- train-shape ------------------------------------------------------------------------ */

typedef struct examples {
    pf_object_annotation *items;
    size_t n, cap;
} examples;

static int add_example(examples *e, const pf_object_annotation *o)
{
    if (e->n == e->cap) {
        size_t cap = e->cap ? 2 * e->cap : 256;
        pf_object_annotation *grown = realloc(e->items, cap * sizeof *grown);
        if (!grown)
            return -1;
        e->items = grown;
        e->cap = cap;
    }
    e->items[e->n++] = *o;
    return 0;
}

/* "PATH" or "PATH:FIRST-LAST" (images counted from 1), as the other training commands take. */
static int add_annotations(examples *e, const char *spec, size_t *skipped)
{
    char path[4096];
    unsigned long first = 1, last = (unsigned long)-1;
    const char *colon = strrchr(spec, ':');
    size_t len = strlen(spec);
    char tail;
    if (colon && sscanf(colon + 1, "%lu-%lu%c", &first, &last, &tail) == 2 && first >= 1 &&
        last >= first)
        len = (size_t)(colon - spec);
    else
        first = 1, last = (unsigned long)-1;
    if (len >= sizeof path) {
        fprintf(stderr, "partfit train-shape: path too long\n");
        return -1;
    }
    memcpy(path, spec, len);
    path[len] = '\0';
    pf_annotations *ann;
    enum pf_status st = pf_annotations_load_file(path, &ann);
    if (st != PF_OK)
        return cli_fail("train-shape", path, st);
    int rc = 0;
    for (size_t i = first - 1; i < ann->n_images && i < last && rc == 0; i++)
        for (size_t k = 0; k < ann->images[i].n_objects && rc == 0; k++) {
            pf_object_annotation o = ann->images[i].objects[k];
            if (o.n_parts != 7 || !strcmp(o.label, "impossible")) {
                (*skipped)++;
                continue;
            }
            /* Hand labels start the outline anywhere and put the front vertex anywhere:
             * geometry fixes the front vertex and the direction, EM the start. */
            if (pf_cube_canonicalize(&o) != PF_OK) {
                (*skipped)++;
                continue;
            }
            rc = add_example(e, &o);
        }
    pf_annotations_free(ann);
    return rc;
}

/* n synthetic scenes' cubes, small images (only the corners are wanted), with the corners
 * hidden by the frame or by other boxes missing. */
static int add_synthetic(examples *e, size_t n, uint64_t seed, double min_focal, double max_focal)
{
    pf_synth_params sp;
    pf_synth_params_default(&sp);
    if (min_focal > 0)
        sp.min_focal = min_focal;
    if (max_focal > 0)
        sp.max_focal = max_focal;
    sp.width = 160;
    sp.height = 120;
    sp.effects = 0;
    sp.p_empty = 0;
    sp.p_impossible = 0;
    unsigned char *pixels = malloc(sp.width * sp.height);
    if (!pixels)
        return -1;
    int rc = 0;
    for (size_t i = 0; i < n && rc == 0; i++) {
        pf_synth_truth truth;
        enum pf_status st = pf_synth_render(&sp, seed + i, PF_GRAY8, pixels, sp.width, &truth);
        if (st != PF_OK) {
            rc = cli_fail("train-shape", "synthetic scene", st);
            break;
        }
        for (size_t k = 0; k < truth.n_objects && rc == 0; k++) {
            if (!truth.objects[k].is_cube)
                continue;
            pf_object_annotation o;
            memset(&o, 0, sizeof o);
            strcpy(o.label, "cube");
            o.n_parts = 7;
            memcpy(o.parts, truth.objects[k].corners, sizeof truth.objects[k].corners);
            memcpy(o.visible, truth.objects[k].visible, 7);
            rc = add_example(e, &o);
        }
    }
    free(pixels);
    return rc;
}

static void train_usage(FILE *to)
{
    fprintf(to,
            "usage: partfit train-shape --dim 2|3 --out FILE [--data ANN[:FIRST-LAST]]... [options]\n"
            "Learns a cube shape model by EM from annotated cubes (imglab XML or real-rubik JSON;\n"
            "7 corners: labels are put in partfit's order, the outline's start is learnt) and\n"
            "synthetic scenes.\n"
            "  --data ANN         annotations, images FIRST..LAST only (repeatable)\n"
            "  --synth N          N synthetic scenes from pf_synth (default 0)\n"
            "  --seed S           their first seed (default 1)\n"
            "  --focal MIN,MAX    their focal lengths over the shorter side (pf_synth's default\n"
            "                     0.9,6; smaller is stronger perspective)\n"
            "  --dim 2|3          a 2D template or a 3D model (affine camera)\n"
            "  --unweighted       one variance for all points (S = identity)\n"
            "  --iterations N     EM iterations at most (default 200)\n"
            "  --name NAME        the model's name (default cube)\n"
            "  --out FILE         the model file\n");
}

int cmd_train_shape(int argc, char **argv)
{
    const char *data[64], *out_path = NULL, *name = "cube";
    size_t n_data = 0, synth = 0;
    unsigned long long seed = 1;
    int dim = 0, iterations = 200, weighted = 1;
    double min_focal = 0, max_focal = 0;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i], *v = i + 1 < argc ? argv[i + 1] : NULL;
        if (!strcmp(a, "--help") || !strcmp(a, "-h")) {
            train_usage(stdout);
            return 0;
        } else if (!strcmp(a, "--unweighted")) {
            weighted = 0;
        } else if (v && !strcmp(a, "--data") && n_data < 64) {
            data[n_data++] = v, i++;
        } else if (v && !strcmp(a, "--synth")) {
            synth = strtoull(v, NULL, 10), i++;
        } else if (v && !strcmp(a, "--seed")) {
            seed = strtoull(v, NULL, 10), i++;
        } else if (v && !strcmp(a, "--focal")) {
            if (sscanf(v, "%lf,%lf", &min_focal, &max_focal) != 2 || !(min_focal >= 0.5) ||
                !(max_focal >= min_focal) || max_focal > 50) {
                fprintf(stderr, "partfit train-shape: --focal wants MIN,MAX with 0.5 <= MIN <= MAX <= 50\n");
                return 2;
            }
            i++;
        } else if (v && !strcmp(a, "--dim")) {
            dim = atoi(v), i++;
        } else if (v && !strcmp(a, "--iterations")) {
            iterations = atoi(v), i++;
        } else if (v && !strcmp(a, "--name")) {
            name = v, i++;
        } else if (v && !strcmp(a, "--out")) {
            out_path = v, i++;
        } else {
            fprintf(stderr, "partfit train-shape: bad option '%s'\n", a);
            train_usage(stderr);
            return 2;
        }
    }
    if ((dim != 2 && dim != 3) || !out_path || (n_data == 0 && synth == 0) || iterations < 1) {
        train_usage(stderr);
        return 2;
    }
    examples ex = {0};
    size_t skipped = 0;
    int rc = 0;
    for (size_t k = 0; k < n_data && rc == 0; k++)
        rc = add_annotations(&ex, data[k], &skipped);
    size_t from_files = ex.n;
    if (rc == 0 && synth > 0)
        rc = add_synthetic(&ex, synth, (uint64_t)seed, min_focal, max_focal);
    if (rc != 0) {
        free(ex.items);
        return 1;
    }
    pf_shape *init, *model = NULL;
    enum pf_status st = pf_shape_cube((size_t)dim, &init);
    pf_shape_learn_params p;
    pf_shape_learn_params_default(&p);
    p.dim = (size_t)dim;
    p.max_iterations = iterations;
    p.weighted = weighted;
    p.relabelings = pf_cube_relabelings();
    p.n_relabelings = PF_CUBE_RELABELINGS;
    p.name = name;
    pf_shape_learn_info info;
    memset(&info, 0, sizeof info);
    if (st == PF_OK)
        st = ex.n ? pf_shape_learn(ex.items, ex.n, &p, init, &model, &info) : PF_ERR_SIZE;
    pf_shape_free(init);
    free(ex.items);
    if (st != PF_OK)
        return cli_fail("train-shape", "learning", st);
    st = pf_shape_save_file(model, out_path);
    if (st != PF_OK) {
        pf_shape_free(model);
        return cli_fail("train-shape", out_path, st);
    }
    pf_shape_desc d;
    pf_shape_describe(model, &d);
    printf("%s: %zuD model of %zu points from %zu examples (%zu annotated, %zu synthetic; %zu "
           "used; %zu skipped), %d EM iterations%s, log-likelihood %.6g, mu %.4g\n",
           out_path, d.dim, d.n_points, from_files + (ex.n - from_files), from_files,
           ex.n - from_files, info.n_used, skipped, info.iterations,
           info.converged ? "" : " (not converged)", info.log_likelihood, d.missing_penalty);
    for (size_t j = 0; j < d.n_points; j++)
        printf("  point %zu: sigma %.4f\n", j, sqrt(d.variance[j]));
    pf_shape_free(model);
    return 0;
}

/* ---- fit -------------------------------------------------------------------------------- */

/* All of a stream, NUL-terminated; at most limit bytes. NULL on failure (message printed). */
static char *read_all(FILE *f, size_t limit, size_t *len)
{
    size_t cap = 1 << 16, n = 0;
    char *buf = malloc(cap + 1);
    while (buf) {
        size_t got = fread(buf + n, 1, cap - n, f);
        n += got;
        if (n < cap) {
            if (ferror(f)) {
                fprintf(stderr, "partfit fit: cannot read the input: %s\n", strerror(errno));
                free(buf);
                return NULL;
            }
            break;
        }
        if (cap >= limit) {
            fprintf(stderr, "partfit fit: input larger than %zu bytes\n", limit);
            free(buf);
            return NULL;
        }
        cap *= 2;
        char *grown = realloc(buf, cap + 1);
        if (!grown)
            free(buf);
        buf = grown;
    }
    if (!buf) {
        fprintf(stderr, "partfit fit: out of memory\n");
        return NULL;
    }
    buf[n] = '\0';
    *len = n;
    return buf;
}

/* {"candidates": [[x, y, confidence(, type)], ...]} into a new array; -1 with a message. */
static int parse_candidates(const char *text, size_t len, pf_candidate **out, size_t *n_out)
{
    pf__json_doc *doc;
    enum pf_status st = pf__json_parse(text, len, PF__JSON_DEFAULT_DEPTH, &doc);
    if (st != PF_OK) {
        fprintf(stderr, "partfit fit: the input is not JSON: %s\n", pf_status_str(st));
        return -1;
    }
    const pf__json *list = pf__json_get(pf__json_root(doc), "candidates");
    if (pf__json_type_of(list) != PF__JSON_ARRAY) {
        fprintf(stderr, "partfit fit: expected {\"candidates\": [[x, y, confidence], ...]}\n");
        pf__json_free(doc);
        return -1;
    }
    size_t n = pf__json_count(list), k = 0;
    pf_candidate *c = malloc((n ? n : 1) * sizeof *c);
    if (!c) {
        pf__json_free(doc);
        fprintf(stderr, "partfit fit: out of memory\n");
        return -1;
    }
    for (const pf__json *e = pf__json_child(list); e; e = pf__json_next(e), k++) {
        size_t fields = pf__json_count(e);
        double v[4] = {0, 0, 0, -1};
        bool ok = pf__json_type_of(e) == PF__JSON_ARRAY && (fields == 3 || fields == 4);
        size_t f = 0;
        for (const pf__json *x = pf__json_child(e); ok && x; x = pf__json_next(x), f++)
            ok = pf__json_number(x, &v[f]);
        if (ok && fields == 4)
            ok = v[3] == floor(v[3]) && v[3] >= -1 && v[3] <= 1e6;
        if (!ok) {
            fprintf(stderr,
                    "partfit fit: candidate %zu: expected [x, y, confidence] or [x, y, "
                    "confidence, type] (type an integer >= -1)\n",
                    k);
            free(c);
            pf__json_free(doc);
            return -1;
        }
        c[k] = (pf_candidate){v[0], v[1], v[2], (int)v[3]};
    }
    pf__json_free(doc);
    *out = c;
    *n_out = n;
    return 0;
}

static void fit_usage(FILE *to)
{
    fprintf(to,
            "usage: partfit fit --shape FILE [--json] [options] < candidates.json\n"
            "Finds objects among part candidates from any detector, read as\n"
            "{\"candidates\": [[x, y, confidence], ...]} (a 4th element: the part type), by the\n"
            "exact correspondence search; prints them (--json: the layout of partfit detect).\n"
            "  --shape FILE        the shape model (models/cube2d.shape, models/cube3d.shape)\n"
            "  --in FILE           read the candidates from FILE, not stdin\n"
            "  --threshold T       least objective of a detection (default: twice the model's\n"
            "                      missing-point prior, two points of evidence)\n"
            "  --max-missing K     model points that may be missing (default 3)\n"
            "  --confidence-weight B  weight of the confidences (default 1)\n"
            "  --max-objects N     at most N detections (default 16)\n"
            "  --min-scale S --max-scale S  the fitted map's scale (mean singular value, image\n"
            "                      units a model unit) must lie between (default any)\n"
            "  --max-extent D      observed candidates of one object at most D apart (default any)\n"
            "  --min-rigidity R    3D cube models: the fitted camera times the cube's edges from\n"
            "                      its front vertex has singular values in a ratio >= R, as the\n"
            "                      detector requires (it searches with 0.7; default 0: off)\n"
            "  --seed-candidates N an object's seed must lie among the N most confident\n"
            "                      candidates; the rest may only complete one (default all)\n"
            "  --max-fits N        stop with an error after N fits (default no limit)\n"
            "  --deepening N       at most N deepening passes before the threshold's (default 4;\n"
            "                      0 suits inputs that mostly hold nothing; the same result)\n"
            "  --exhaustive        try every assignment (the definition; small inputs only)\n");
}

int cmd_fit(int argc, char **argv)
{
    const char *shape_path = NULL, *in_path = NULL;
    int json = 0;
    size_t max_objects = 16;
    pf_search_params sp;
    pf_search_params_default(&sp);
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i], *v = i + 1 < argc ? argv[i + 1] : NULL;
        char *end = NULL;
        if (!strcmp(a, "--help") || !strcmp(a, "-h")) {
            fit_usage(stdout);
            return 0;
        } else if (!strcmp(a, "--json")) {
            json = 1;
        } else if (!strcmp(a, "--exhaustive")) {
            sp.exhaustive = 1;
        } else if (v && !strcmp(a, "--shape")) {
            shape_path = v, i++;
        } else if (v && !strcmp(a, "--in")) {
            in_path = v, i++;
        } else if (v && !strcmp(a, "--threshold")) {
            sp.threshold = strtod(v, &end), i++;
        } else if (v && !strcmp(a, "--max-missing")) {
            sp.max_missing = strtoull(v, &end, 10), i++;
        } else if (v && !strcmp(a, "--confidence-weight")) {
            sp.confidence_weight = strtod(v, &end), i++;
        } else if (v && !strcmp(a, "--max-objects")) {
            max_objects = strtoull(v, &end, 10), i++;
        } else if (v && !strcmp(a, "--min-scale")) {
            sp.min_scale = strtod(v, &end), i++;
        } else if (v && !strcmp(a, "--max-scale")) {
            sp.max_scale = strtod(v, &end), i++;
        } else if (v && !strcmp(a, "--max-extent")) {
            sp.max_extent = strtod(v, &end), i++;
        } else if (v && !strcmp(a, "--min-rigidity")) {
            sp.min_rigidity = strtod(v, &end), i++;
        } else if (v && !strcmp(a, "--seed-candidates")) {
            sp.seed_candidates = strtoull(v, &end, 10), i++;
        } else if (v && !strcmp(a, "--max-fits")) {
            sp.max_fits = strtod(v, &end), i++;
        } else if (v && !strcmp(a, "--deepening")) {
            sp.deepening_passes = strtoull(v, &end, 10), i++;
        } else {
            fprintf(stderr, "partfit fit: bad option '%s'\n", a);
            fit_usage(stderr);
            return 2;
        }
        if (end && (*end || end == v)) {
            fprintf(stderr, "partfit fit: bad value '%s' for %s\n", v, a);
            return 2;
        }
    }
    if (!shape_path || max_objects == 0 || max_objects > 10000) {
        fit_usage(stderr);
        return 2;
    }
    pf_shape *shape;
    enum pf_status st = pf_shape_load_file(shape_path, &shape);
    if (st != PF_OK)
        return cli_fail("fit", shape_path, st);
    if (sp.min_rigidity != 0) {
        pf_shape_desc d;
        pf_shape_describe(shape, &d);
        if (d.dim != 3 || d.n_points != 7) {
            fprintf(stderr, "partfit fit: --min-rigidity needs a 3D cube model (7 points)\n");
            pf_shape_free(shape);
            return 2;
        }
        for (int a = 0; a < 3; a++) /* the edges from the front vertex to corners 1, 3, 5 */
            for (int e = 0; e < 3; e++)
                sp.rigid_frame[a][e] = d.points[2 * e + 1][a] - d.points[0][a];
    }
    FILE *in = in_path ? fopen(in_path, "rb") : stdin;
    if (!in) {
        fprintf(stderr, "partfit fit: cannot open %s: %s\n", in_path, strerror(errno));
        pf_shape_free(shape);
        return 1;
    }
    size_t len, n;
    char *text = read_all(in, (size_t)1 << 28, &len);
    if (in != stdin)
        fclose(in);
    pf_candidate *cand = NULL;
    if (!text || parse_candidates(text, len, &cand, &n) != 0) {
        free(text);
        pf_shape_free(shape);
        return 1;
    }
    free(text);
    pf_detection *found = malloc(max_objects * sizeof *found);
    pf_object *objects = malloc(max_objects * sizeof *objects);
    size_t n_found = 0;
    pf_search_stats stats;
    struct timespec t0, t1;
    clock_gettime(CLOCK_MONOTONIC, &t0);
    st = found && objects ? pf_search(shape, cand, n, &sp, found, max_objects, &n_found, &stats)
                          : PF_ERR_NOMEM;
    clock_gettime(CLOCK_MONOTONIC, &t1);
    double ms = (t1.tv_sec - t0.tv_sec) * 1e3 + (t1.tv_nsec - t0.tv_nsec) * 1e-6;
    int rc = 0;
    if (st != PF_OK) {
        rc = cli_fail("fit", "search", st);
    } else {
        pf_shape_desc d;
        pf_shape_describe(shape, &d);
        for (size_t k = 0; k < n_found; k++) {
            pf_object *o = &objects[k];
            memset(o, 0, sizeof *o);
            memcpy(o->model, d.name, sizeof o->model);
            o->score = found[k].objective;
            o->shape_score = found[k].fit.score;
            o->confidence = found[k].confidence;
            o->rigidity = NAN; /* the search alone tests none */
            o->n_points = d.n_points;
            memcpy(o->points, found[k].points, sizeof o->points);
            for (size_t j = 0; j < d.n_points; j++)
                o->observed[j] = found[k].candidate[j] >= 0;
            o->map_cols = d.dim + 1;
            memcpy(o->map, found[k].fit.affine.map, sizeof o->map);
            o->level_scale = 1;
        }
        if (json) {
            pf_detections r;
            memset(&r, 0, sizeof r);
            r.n_objects = n_found;
            r.objects = objects;
            r.timing.search_ms = ms;
            r.timing.total_ms = ms;
            cli_print_detections_json(stdout, NULL, 0, 0, &r);
        } else {
            printf("%zu candidates, %zu detection%s, %.3f ms, %.0f fits\n", n, n_found,
                   n_found == 1 ? "" : "s", ms, stats.fits);
            for (size_t k = 0; k < n_found; k++) {
                printf("%s: objective %.4f (shape %.4f, confidence %.4f), candidates", d.name,
                       found[k].objective, found[k].fit.score, found[k].confidence);
                for (size_t j = 0; j < d.n_points; j++) {
                    if (found[k].candidate[j] >= 0)
                        printf(" %td", found[k].candidate[j]);
                    else
                        printf(" -");
                }
                printf("\n");
            }
        }
    }
    free(found);
    free(objects);
    free(cand);
    pf_shape_free(shape);
    return rc;
}
