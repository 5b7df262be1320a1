/*
 * The C side of the WebAssembly build (make wasm): a few entry points over the core that take
 * flat buffers and give results as JSON text, so that wasm/partfit.js needs no knowledge of the
 * core's struct layouts. Not part of the native library.
 */
#include <emscripten.h>
#include <malloc.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "partfit.h"

#define EXPORT EMSCRIPTEN_KEEPALIVE

/* What JS calls (with _malloc, _free and a few pf_ functions the Makefile exports). */
EXPORT const char *pfw_option_names(void);
EXPORT int pfw_detect(const pf_detector *detector, const uint8_t *rgba, size_t width,
                      size_t height, const double *opts, const double *track, size_t track_len,
                      double margin, int refresh, double *window_out, pf_detections **out);
EXPORT char *pfw_detections_json(const pf_detections *r);
EXPORT int pfw_heatmap_values(const pf_detections *r, float *out, size_t capacity);
EXPORT int pfw_heatmap_rgba(const pf_detections *r, double lo, double hi, uint8_t *out,
                            size_t capacity);
EXPORT char *pfw_detector_json(const pf_detector *detector);
EXPORT int pfw_synth(double seed, size_t width, size_t height, unsigned effects, uint8_t *pixels,
                     char **truth_json);
EXPORT size_t pfw_heap_in_use(void);
EXPORT size_t pfw_max_threads(void);

/* Threads a detection may use: the threaded build's pool of workers and the caller's thread.
 * A thread beyond the pool would need a new worker, which starts only once the caller's thread
 * returns to its event loop - never, while it waits for the levels: more are not asked for. */
#ifdef PFW_THREAD_POOL
#define MAX_THREADS (PFW_THREAD_POOL + 1)
#else
#define MAX_THREADS 1
#endif

EXPORT size_t pfw_max_threads(void) { return MAX_THREADS; }

/* ---- a growing text buffer -------------------------------------------------------------- */

typedef struct {
    char *text;
    size_t len, cap;
    int failed; /* out of memory at some point: the text is incomplete */
} text_buf;

static void put_text(text_buf *b, const char *s, size_t n)
{
    if (b->failed)
        return;
    if (b->len + n + 1 > b->cap) {
        size_t cap = b->cap ? b->cap : 1024;
        while (cap < b->len + n + 1)
            cap *= 2;
        char *grown = realloc(b->text, cap);
        if (!grown) {
            b->failed = 1;
            return;
        }
        b->text = grown;
        b->cap = cap;
    }
    memcpy(b->text + b->len, s, n);
    b->len += n;
    b->text[b->len] = '\0';
}

static void put_str(text_buf *b, const char *s) { put_text(b, s, strlen(s)); }

/* A JSON number that reads back to the same double; null for NaN and infinities. */
static void put_num(text_buf *b, double v)
{
    char s[32];
    if (!isfinite(v))
        put_str(b, "null");
    else {
        int n = snprintf(s, sizeof s, "%.17g", v);
        put_text(b, s, (size_t)n);
    }
}

static void put_fmt(text_buf *b, const char *fmt, ...)
{
    char s[128];
    va_list ap;
    va_start(ap, fmt);
    int n = vsnprintf(s, sizeof s, fmt, ap);
    va_end(ap);
    if (n > 0)
        put_text(b, s, (size_t)n < sizeof s ? (size_t)n : sizeof s - 1);
}

/* A JSON string of printable ASCII (model names); anything else becomes '?'. */
static void put_name(text_buf *b, const char *s, size_t max)
{
    put_str(b, "\"");
    for (size_t i = 0; i < max && s[i]; i++) {
        char c = s[i];
        if (c == '"' || c == '\\')
            put_text(b, "\\", 1);
        put_text(b, (c >= 32 && c < 127) ? &c : "?", 1);
    }
    put_str(b, "\"");
}

/* The finished text for the caller to free(), or NULL when memory ran out. */
static char *finish(text_buf *b)
{
    if (b->failed) {
        free(b->text);
        return NULL;
    }
    return b->text;
}

/* ---- detection -------------------------------------------------------------------------- */

/* The detection options JS may set, in the order of the doubles pfw_detect() reads; NaN leaves
 * an option at its default. JS reads this list rather than repeating it. */
#define OPTION_LIST(X)                                                                       \
    X(min_size) X(max_size) X(level_ratio) X(max_candidates) X(candidate_threshold)           \
    X(min_distance) X(max_missing) X(threshold) X(confidence_weight) X(max_objects) X(step)      \
    X(cascade) X(exact) X(keep_heatmap) X(min_rigidity) X(min_edge_support) X(extra_candidates) \
    X(refine_radius) X(search_rigidity) X(seed_members) X(max_search_fits) X(threads)           \
    X(part_types) X(level) X(roi_x) X(roi_y) X(roi_width) X(roi_height)

#define OPTION_NAME(name) #name ","
#define OPTION_INDEX(name) OPT_##name,
enum { OPTION_LIST(OPTION_INDEX) OPT_COUNT };

EXPORT const char *pfw_option_names(void) { return OPTION_LIST(OPTION_NAME); }

/* A count option from a double: NaN keeps the default; anything not a whole number in range
 * becomes invalid, a value the core refuses with PF_ERR_ARG. */
static void set_count(size_t *field, double v, size_t invalid)
{
    if (!isnan(v))
        *field = (v >= 0 && v <= 1e6 && v == floor(v)) ? (size_t)v : invalid;
}

static void set_double(double *field, double v)
{
    if (!isnan(v))
        *field = v;
}

static void set_flag(int *field, double v)
{
    if (!isnan(v))
        *field = v != 0;
}

/* Runs pf_detect on RGBA pixels (width * 4 bytes a row) with the options in opts[OPT_COUNT].
 * The threshold's default is NaN (the bundle's), so a NaN there changes nothing either.
 * With track_len > 0, looks for the objects of the last frame in track (track_len doubles;
 * at most PF_TRACKER_MAX_FOLLOWED objects) as a pf_tracker following them does, within
 * margin (NaN: PF_TRACK_MARGIN): each near where it was, then farther; the whole frame when
 * none is found (with a level option, as pf_tracker's spread: that level, or a lost
 * object's). refresh: a whole look as well, first (with a level, the objects are looked for
 * beside it). window_out (5
 * doubles, may be NULL) gets the window of the look that gave the result (x, y, width,
 * height) and which look it was (enum pf_look). */
EXPORT int pfw_detect(const pf_detector *detector, const uint8_t *rgba, size_t width,
                      size_t height, const double *opts, const double *track, size_t track_len,
                      double margin, int refresh, double *window_out, pf_detections **out)
{
    if (!out)
        return PF_ERR_NULL;
    *out = NULL;
    if (!opts || (track_len > 0 && !track))
        return PF_ERR_NULL;
    pf_detect_options o;
    pf_detect_options_default(&o);
    set_double(&o.min_size, opts[OPT_min_size]);
    set_double(&o.max_size, opts[OPT_max_size]);
    set_double(&o.level_ratio, opts[OPT_level_ratio]);
    set_count(&o.max_candidates, opts[OPT_max_candidates], 0);
    set_double(&o.candidate_threshold, opts[OPT_candidate_threshold]);
    set_double(&o.min_distance, opts[OPT_min_distance]);
    set_count(&o.max_missing, opts[OPT_max_missing], PF_MAX_PARTS + 1);
    set_double(&o.threshold, opts[OPT_threshold]);
    set_double(&o.confidence_weight, opts[OPT_confidence_weight]);
    set_count(&o.max_objects, opts[OPT_max_objects], 0);
    set_count(&o.step, opts[OPT_step], 0);
    set_flag(&o.cascade, opts[OPT_cascade]);
    set_flag(&o.exact, opts[OPT_exact]);
    set_flag(&o.keep_heatmap, opts[OPT_keep_heatmap]);
    set_double(&o.min_rigidity, opts[OPT_min_rigidity]);
    set_double(&o.min_edge_support, opts[OPT_min_edge_support]);
    set_count(&o.extra_candidates, opts[OPT_extra_candidates], SIZE_MAX);
    set_double(&o.refine_radius, opts[OPT_refine_radius]);
    set_double(&o.search_rigidity, opts[OPT_search_rigidity]);
    set_count(&o.seed_members, opts[OPT_seed_members], SIZE_MAX);
    set_double(&o.max_search_fits, opts[OPT_max_search_fits]);
    set_count(&o.threads, opts[OPT_threads], 0);
    set_flag(&o.part_types, opts[OPT_part_types]);
    set_count(&o.level, opts[OPT_level], SIZE_MAX);
    set_count(&o.roi_x, opts[OPT_roi_x], SIZE_MAX);
    set_count(&o.roi_y, opts[OPT_roi_y], SIZE_MAX);
    set_count(&o.roi_width, opts[OPT_roi_width], SIZE_MAX);
    set_count(&o.roi_height, opts[OPT_roi_height], SIZE_MAX);
    if (o.threads > MAX_THREADS && o.threads <= 64)
        o.threads = MAX_THREADS; /* the same result on fewer threads */
    size_t stride = width * 4;
    if (width != 0 && stride / 4 != width)
        return PF_ERR_SIZE;
    pf_image_view view = {rgba, width, height, stride, PF_RGBA8};
    double look = PF_LOOK_WHOLE;
    enum pf_status st;
    if (track_len > 0) {
        /* The objects of the last frame: for each, its point count, its level's size, then
         * its points, x then y. */
        pf_object last[PF_TRACKER_MAX_FOLLOWED];
        size_t n_last = 0;
        for (size_t at = 0; at < track_len; n_last++) {
            if (n_last == PF_TRACKER_MAX_FOLLOWED || track_len - at < 2)
                return PF_ERR_ARG;
            const double n = track[at];
            if (!(n >= 1 && n <= PF_MAX_PARTS && n == floor(n)) || (track_len - at - 2) / 2 < (size_t)n)
                return PF_ERR_ARG;
            pf_object *ob = &last[n_last];
            memset(ob, 0, sizeof *ob);
            ob->n_points = (size_t)n;
            ob->level_size = track[at + 1];
            for (size_t j = 0; j < ob->n_points; j++) {
                ob->points[j][0] = track[at + 2 + 2 * j];
                ob->points[j][1] = track[at + 3 + 2 * j];
            }
            at += 2 + 2 * ob->n_points;
        }
        /* One frame of a tracker's: the page's frames go to a pool of workers, so each call
         * stands alone (no motion to predict; the page decides when to refresh). */
        pf_tracker_options to;
        pf_tracker_options_default(&to);
        to.margin = isnan(margin) ? PF_TRACK_MARGIN : margin;
        to.predict = 0;
        to.refresh = refresh ? 1 : 0; /* this frame: a whole look as well */
        to.spread = o.level > 0;      /* the page keeps the levels' turn */
        to.max_followed = PF_TRACKER_MAX_FOLLOWED;
        pf_tracker *tracker;
        st = pf_tracker_new(detector, &to, &tracker);
        if (st != PF_OK)
            return st;
        st = pf_tracker_follow(tracker, last, n_last, width, height);
        if (st == PF_OK)
            st = pf_tracker_detect(tracker, &view, &o, out);
        pf_tracker_stats ts;
        pf_tracker_get_stats(tracker, &ts);
        pf_tracker_free(tracker);
        o.roi_x = ts.roi_x;
        o.roi_y = ts.roi_y;
        o.roi_width = ts.roi_width;
        o.roi_height = ts.roi_height;
        look = (double)ts.last_look;
    } else {
        st = pf_detect(detector, &view, &o, out);
    }
    if (window_out && st == PF_OK) {
        int whole = o.roi_width == 0 && o.roi_height == 0;
        window_out[0] = (double)o.roi_x;
        window_out[1] = (double)o.roi_y;
        window_out[2] = whole ? (double)width : (double)o.roi_width;
        window_out[3] = whole ? (double)height : (double)o.roi_height;
        window_out[4] = look;
    }
    return st;
}

/* The result as JSON: objects, candidates, timings and the heatmap's size (its pixels come
 * from pfw_heatmap_values / pfw_heatmap_rgba). The caller frees the text; NULL if out of
 * memory. */
EXPORT char *pfw_detections_json(const pf_detections *r)
{
    if (!r)
        return NULL;
    text_buf b = {0};
    put_str(&b, "{\"objects\":[");
    for (size_t i = 0; i < r->n_objects; i++) {
        const pf_object *o = &r->objects[i];
        put_str(&b, i ? ",{\"model\":" : "{\"model\":");
        put_name(&b, o->model, sizeof o->model);
        put_str(&b, ",\"score\":");
        put_num(&b, o->score);
        put_str(&b, ",\"shapeScore\":");
        put_num(&b, o->shape_score);
        put_str(&b, ",\"confidence\":");
        put_num(&b, o->confidence);
        put_str(&b, ",\"rigidity\":");
        put_num(&b, o->rigidity);
        put_str(&b, ",\"levelScale\":");
        put_num(&b, o->level_scale);
        put_str(&b, ",\"levelSize\":");
        put_num(&b, o->level_size);
        put_str(&b, ",\"points\":[");
        for (size_t j = 0; j < o->n_points && j < PF_MAX_PARTS; j++) {
            put_str(&b, j ? ",[" : "[");
            put_num(&b, o->points[j][0]);
            put_str(&b, ",");
            put_num(&b, o->points[j][1]);
            put_str(&b, "]");
        }
        put_str(&b, "],\"observed\":[");
        for (size_t j = 0; j < o->n_points && j < PF_MAX_PARTS; j++)
            put_str(&b, o->observed[j] ? (j ? ",true" : "true") : (j ? ",false" : "false"));
        put_str(&b, "],\"map\":[");
        for (int row = 0; row < 2; row++) {
            put_str(&b, row ? ",[" : "[");
            for (size_t c = 0; c < o->map_cols && c < 4; c++) {
                if (c)
                    put_str(&b, ",");
                put_num(&b, o->map[row][c]);
            }
            put_str(&b, "]");
        }
        put_str(&b, "]}");
    }
    put_str(&b, "],\"candidates\":[");
    for (size_t i = 0; i < r->n_candidates; i++) {
        const pf_candidate *c = &r->candidates[i];
        put_str(&b, i ? ",{\"x\":" : "{\"x\":");
        put_num(&b, c->x);
        put_str(&b, ",\"y\":");
        put_num(&b, c->y);
        put_str(&b, ",\"confidence\":");
        put_num(&b, c->confidence);
        put_fmt(&b, ",\"type\":%d}", c->type);
    }
    const pf_detect_timing *t = &r->timing;
    put_str(&b, "],\"timings\":{\"intensity\":");
    put_num(&b, t->intensity_ms);
    put_str(&b, ",\"features\":");
    put_num(&b, t->features_ms);
    put_str(&b, ",\"svm\":");
    put_num(&b, t->svm_ms);
    put_str(&b, ",\"candidates\":");
    put_num(&b, t->candidates_ms);
    put_str(&b, ",\"search\":");
    put_num(&b, t->search_ms);
    put_str(&b, ",\"total\":");
    put_num(&b, t->total_ms);
    put_fmt(&b, "},\"levels\":%zu,\"pyramidLevels\":%zu,\"heatmap\":", r->n_levels,
            r->pyramid_levels);
    if (r->heatmap) {
        put_fmt(&b, "{\"width\":%zu,\"height\":%zu,\"step\":%zu,\"scale\":", r->heatmap->width,
                r->heatmap->height, r->heatmap_step);
        put_num(&b, r->heatmap_scale);
        put_fmt(&b, ",\"x0\":%zu,\"y0\":%zu}", r->heatmap_x0, r->heatmap_y0);
    } else
        put_str(&b, "null");
    put_str(&b, "}");
    return finish(&b);
}

/* The heatmap's margins, width * height floats row by row, into out (room for capacity). */
EXPORT int pfw_heatmap_values(const pf_detections *r, float *out, size_t capacity)
{
    if (!r || !out)
        return PF_ERR_NULL;
    const pf_image *h = r->heatmap;
    if (!h)
        return PF_ERR_NOT_FOUND;
    if (h->height != 0 && h->width > capacity / h->height)
        return PF_ERR_SIZE;
    for (size_t y = 0; y < h->height; y++)
        memcpy(out + y * h->width, h->data + y * h->stride, h->width * sizeof *out);
    return PF_OK;
}

/* A colour for t in [0, 1]: dark violet through red and orange to pale yellow, as in the
 * perceptual "inferno" maps: brightness rises steadily, so strength reads at a glance. */
static void ramp(double t, uint8_t rgb[3])
{
    static const uint8_t stops[6][3] = {
        {20, 11, 52}, {101, 21, 110}, {180, 54, 87}, {237, 105, 37}, {251, 180, 26}, {252, 255, 164}};
    double u = t * 5;
    int k = (int)u;
    if (k >= 5)
        k = 4;
    double f = u - k;
    for (int c = 0; c < 3; c++)
        rgb[c] = (uint8_t)lround(stops[k][c] + f * (stops[k + 1][c] - stops[k][c]));
}

/* The heatmap as RGBA bytes ready for an ImageData (width * height * 4): margins at or below
 * lo transparent, rising to opaque pale yellow at hi and above. */
EXPORT int pfw_heatmap_rgba(const pf_detections *r, double lo, double hi, uint8_t *out,
                            size_t capacity)
{
    if (!r || !out)
        return PF_ERR_NULL;
    const pf_image *h = r->heatmap;
    if (!h)
        return PF_ERR_NOT_FOUND;
    if (!(hi > lo) || !isfinite(lo) || !isfinite(hi))
        return PF_ERR_ARG;
    if (h->height != 0 && h->width > capacity / 4 / h->height)
        return PF_ERR_SIZE;
    uint8_t lut[256][4];
    for (int i = 0; i < 256; i++) {
        double t = i / 255.0;
        ramp(t, lut[i]);
        /* Weak margins fade out, so the picture stays visible under the overlay. */
        lut[i][3] = (uint8_t)lround(255 * (i == 0 ? 0 : 0.25 + 0.75 * sqrt(t)));
    }
    const double k = 255 / (hi - lo);
    for (size_t y = 0; y < h->height; y++) {
        const float *row = h->data + y * h->stride;
        uint8_t *dst = out + y * h->width * 4;
        for (size_t x = 0; x < h->width; x++) {
            double v = (row[x] - lo) * k;
            int i = v <= 0 || v != v ? 0 : v >= 255 ? 255 : (int)v;
            memcpy(dst + 4 * x, lut[i], 4);
        }
    }
    return PF_OK;
}

/* The detector's defaults and parts, as JSON; the caller frees it. */
EXPORT char *pfw_detector_json(const pf_detector *detector)
{
    pf_detector_desc d;
    if (pf_detector_describe(detector, &d) != PF_OK)
        return NULL;
    text_buf b = {0};
    put_fmt(&b, "{\"features\":{\"patchSize\":%d,\"directions\":%d,\"bands\":%d,\"rings\":%d,"
                "\"blur\":",
            d.features.patch_size, d.features.n_directions, d.features.n_bands, d.features.n_rings);
    put_num(&b, d.features.blur_sigma);
    put_str(&b, d.features.kind == PF_FEAT_ORIENTED ? ",\"kind\":\"oriented\"}" : ",\"kind\":\"magnitude\"}");
    put_str(&b, ",\"trainSize\":");
    put_num(&b, d.train_size);
    /* The threshold detection uses by default: the bundle's, else the search's own (two
     * points' evidence, 2 mu, of the first model), so that a page can start from it. */
    double threshold = d.threshold;
    int from_bundle = !isnan(threshold);
    pf_shape_desc first;
    if (!from_bundle && pf_shape_describe(d.shapes[0], &first) == PF_OK)
        threshold = 2 * first.missing_penalty;
    put_str(&b, ",\"threshold\":");
    put_num(&b, threshold);
    put_fmt(&b, ",\"thresholdFromBundle\":%s", from_bundle ? "true" : "false");
    put_str(&b, ",\"prefilterThreshold\":");
    put_num(&b, d.prefilter_threshold);
    put_fmt(&b, ",\"cascade\":%s,\"models\":[", d.prefilter ? "true" : "false");
    for (size_t i = 0; i < d.n_shapes; i++) {
        pf_shape_desc s;
        if (pf_shape_describe(d.shapes[i], &s) != PF_OK)
            continue;
        put_str(&b, i ? ",{\"name\":" : "{\"name\":");
        put_name(&b, s.name, sizeof s.name);
        put_fmt(&b, ",\"points\":%zu,\"dim\":%zu}", s.n_points, s.dim);
    }
    put_str(&b, "]}");
    return finish(&b);
}

/* ---- synthetic scenes ------------------------------------------------------------------- */

/* Renders the scene of a seed (a whole number below 2^53: JS numbers are doubles) as RGBA
 * into pixels (width * height * 4 bytes) with the default parameters but the size and
 * effects; the ground truth comes back as JSON in *truth_json (the caller frees it). */
EXPORT int pfw_synth(double seed, size_t width, size_t height, unsigned effects, uint8_t *pixels,
                     char **truth_json)
{
    if (!pixels || !truth_json)
        return PF_ERR_NULL;
    *truth_json = NULL;
    if (!(seed >= 0 && seed < 9007199254740992.0 && seed == floor(seed)))
        return PF_ERR_ARG;
    pf_synth_params p;
    pf_synth_params_default(&p);
    p.width = width;
    p.height = height;
    p.effects = effects & PF_SYNTH_ALL;
    pf_synth_truth t;
    enum pf_status st = pf_synth_render(&p, (uint64_t)seed, PF_RGBA8, pixels, width * 4, &t);
    if (st != PF_OK)
        return st;
    text_buf b = {0};
    put_str(&b, "{\"kind\":");
    put_name(&b, pf_synth_kind_name(t.kind), 16);
    put_str(&b, ",\"objects\":[");
    for (size_t i = 0; i < t.n_objects; i++) {
        const pf_synth_object *o = &t.objects[i];
        put_fmt(&b, "%s{\"isCube\":%s,\"size\":", i ? "," : "", o->is_cube ? "true" : "false");
        put_num(&b, o->size);
        put_str(&b, ",\"corners\":[");
        for (int k = 0; k < 7; k++) {
            put_str(&b, k ? ",[" : "[");
            put_num(&b, o->corners[k][0]);
            put_str(&b, ",");
            put_num(&b, o->corners[k][1]);
            put_str(&b, "]");
        }
        put_str(&b, "],\"visible\":[");
        for (int k = 0; k < 7; k++)
            put_str(&b, o->visible[k] ? (k ? ",true" : "true") : (k ? ",false" : "false"));
        put_str(&b, "]}");
    }
    put_str(&b, "]}");
    *truth_json = finish(&b);
    return *truth_json ? PF_OK : PF_ERR_NOMEM;
}

/* ---- memory ----------------------------------------------------------------------------- */

/* Bytes malloc has handed out and not had back, for checking that memory stays flat. */
EXPORT size_t pfw_heap_in_use(void) { return (size_t)mallinfo().uordblks; }
