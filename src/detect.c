/*
 * The detector: a bundle of feature parameters, corner SVM, prefilter and shape models, and
 * pf_detect(), which runs the whole pipeline over an image pyramid.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "internal.h"
#include "shape.h"
#include "svm.h"

/* Levels run on threads where the C library has them; WebAssembly built without threads runs
 * them one after another. */
#if defined(__STDC_NO_THREADS__) || (defined(__EMSCRIPTEN__) && !defined(__EMSCRIPTEN_PTHREADS__))
#define PF_NO_THREADS 1
#else
#include <stdatomic.h>
#include <threads.h>
#endif

#define MAGIC "partfit-detector 1"
#define MAX_THREADS 64
#define MAX_UPSCALE 4.0
/* The candidates a tracking window's level takes at most (pf_detect_options_track). */
#define TRACK_CANDIDATES 22
/* What a level accepts, in training sizes, and the least edge ratio of a cube (see plausible). */
#define MIN_LEVEL_SIZE 0.55
#define MAX_LEVEL_SIZE 1.8
/* The search's scale range on a level, as map scale x model extent over the training size. */
#define SEARCH_SIZE_MIN 0.5
#define SEARCH_SIZE_MAX 2.4
#define MIN_EDGE_RATIO 0.12
/* Candidates this close to a level's edge (level pixels) are skipped: see pf_detect. */
#define BORDER 4
#define MIN_EDGE_ANGLE 0.26 /* radians, 15 degrees */

struct pf_detector {
    pf_feature_params feature_params;
    pf_features *bank;
    pf_svm_model *corner_svm, *prefilter;
    double prefilter_threshold, train_size, threshold;
    /* The re-ranker of a level's strongest peaks (may be NULL): see pf_detector_desc. */
    pf_svm_model *reranker;
    size_t rerank_pool;
    double rerank_context, rerank_scale, rerank_offset;
    /* The part-type SVM of the candidates (may be NULL): see pf_detector_desc. */
    pf_svm_model *type_svm;
    double type_margin;
    size_t n_shapes;
    pf_shape *shapes[PF_DETECTOR_MAX_SHAPES];
};

void pf_detector_free(pf_detector *d)
{
    if (!d)
        return;
    pf_features_free(d->bank);
    pf_svm_free(d->corner_svm);
    pf_svm_free(d->prefilter);
    pf_svm_free(d->reranker);
    pf_svm_free(d->type_svm);
    for (size_t i = 0; i < d->n_shapes; i++)
        pf_shape_free(d->shapes[i]);
    free(d);
}

/* Whether an SVM can score a bank's descriptors as parts: two classes, one of them label 1,
 * features within 1..dim (a feature 0 fits none), a fast mode (or, for the prefilter, linear). */
static int fits_bank(const pf_svm_model *m, size_t dim, int linear_ok)
{
    pf_svm_info info;
    pf_svm_get_info(m, &info);
    int has_part = info.labels && (info.labels[0] == 1 || info.labels[1] == 1);
    return (info.svm_type == PF_SVM_C_SVC || info.svm_type == PF_SVM_NU_SVC) &&
           info.nr_class == 2 && has_part && info.dim <= dim && !m->has_index0 &&
           (info.fast_available || (linear_ok && info.kernel == PF_SVM_LINEAR));
}

/* Whether the type SVM can type the candidates: a classifier of the bank's descriptors in fast
 * mode whose every label is the part type of some point of some shape model (a type no point
 * has would leave its candidates unusable; the corner SVM, labels 1 and -1, fails here). */
static int fits_types(const pf_detector *d, size_t dim)
{
    pf_svm_info info;
    pf_svm_get_info(d->type_svm, &info);
    if ((info.svm_type != PF_SVM_C_SVC && info.svm_type != PF_SVM_NU_SVC) || !info.labels ||
        info.nr_class < 2 || info.dim > dim || d->type_svm->has_index0 || !info.fast_available)
        return 0;
    for (size_t k = 0; k < info.nr_class; k++) {
        int used = 0;
        for (size_t s = 0; s < d->n_shapes && !used; s++) {
            pf_shape_desc sd;
            pf_shape_describe(d->shapes[s], &sd);
            for (size_t j = 0; j < sd.n_points; j++)
                used |= sd.type[j] >= 0 && sd.type[j] == info.labels[k];
        }
        if (!used)
            return 0;
    }
    return 1;
}

/* The checks every way of making a detector shares, once its parts are in place. */
static enum pf_status check_detector(pf_detector *d)
{
    if (!isfinite(d->prefilter_threshold) || isinf(d->threshold) ||
        !isfinite(d->train_size) || d->train_size < 8 || d->train_size > 4096)
        return PF_ERR_ARG;
    if (d->n_shapes == 0 || d->n_shapes > PF_DETECTOR_MAX_SHAPES)
        return PF_ERR_ARG;
    enum pf_status st = pf_features_new(&d->feature_params, &d->bank);
    if (st != PF_OK)
        return st;
    const size_t dim = pf_features_dim(d->bank);
    if (!fits_bank(d->corner_svm, dim, 0) || (d->prefilter && !fits_bank(d->prefilter, dim, 1)))
        return PF_ERR_MISMATCH;
    if (d->reranker) {
        if (d->rerank_pool == 0 || d->rerank_pool > PF_DETECTOR_MAX_RERANK_POOL ||
            !(d->rerank_context >= 1.05 && d->rerank_context <= 4) ||
            !(d->rerank_scale > 0) || !isfinite(d->rerank_scale) || !isfinite(d->rerank_offset))
            return PF_ERR_ARG;
        /* Its features are two descriptors: a model that uses none of the second (the corner
         * SVM given by mistake, say) was not trained on them. */
        pf_svm_info info;
        pf_svm_get_info(d->reranker, &info);
        if (!fits_bank(d->reranker, 2 * dim, 0) || info.dim <= dim)
            return PF_ERR_MISMATCH;
    }
    if (d->type_svm) {
        if (!(d->type_margin >= 0) || !isfinite(d->type_margin))
            return PF_ERR_ARG;
        if (!fits_types(d, dim))
            return PF_ERR_MISMATCH;
    }
    /* The detector ranks and classifies with its SVMs: in WebAssembly that takes 16-bit dot
     * products, twice as fast (svm_fast.c, the q16 variant). */
    pf_svm_model *const own[] = {d->corner_svm, d->prefilter, d->reranker, d->type_svm};
    for (size_t i = 0; i < sizeof own / sizeof own[0] && st == PF_OK; i++)
        if (own[i])
            st = pf__svm_fast_for_ranking(own[i]);
    return st;
}

/* A copy of a model through its own text, so a detector owns everything it holds. */
static enum pf_status copy_svm(const pf_svm_model *m, pf_svm_model **out)
{
    size_t size, written;
    enum pf_status st = pf_svm_save_size(m, &size);
    if (st != PF_OK)
        return st;
    char *text = malloc(size ? size : 1);
    if (!text)
        return PF_ERR_NOMEM;
    st = pf_svm_save_buffer(m, text, size, &written);
    if (st == PF_OK)
        st = pf_svm_load_buffer(text, written, out);
    free(text);
    return st;
}

static enum pf_status copy_shape(const pf_shape *s, pf_shape **out)
{
    size_t size, written;
    enum pf_status st = pf_shape_text_size(s, &size);
    if (st != PF_OK)
        return st;
    char *text = malloc(size + 1);
    if (!text)
        return PF_ERR_NOMEM;
    st = pf_shape_text(s, text, size + 1, &written);
    if (st == PF_OK)
        st = pf_shape_load_buffer(text, written, out);
    free(text);
    return st;
}

enum pf_status pf_detector_new(const pf_detector_desc *desc, pf_detector **out)
{
    if (!out)
        return PF_ERR_NULL;
    *out = NULL;
    if (!desc || !desc->corner_svm)
        return PF_ERR_NULL;
    if (desc->n_shapes == 0 || desc->n_shapes > PF_DETECTOR_MAX_SHAPES)
        return PF_ERR_ARG;
    pf_detector *d = calloc(1, sizeof *d);
    if (!d)
        return PF_ERR_NOMEM;
    d->feature_params = desc->features;
    d->prefilter_threshold = desc->prefilter_threshold;
    d->train_size = desc->train_size;
    d->threshold = desc->threshold;
    enum pf_status st = copy_svm(desc->corner_svm, &d->corner_svm);
    if (st == PF_OK && desc->prefilter)
        st = copy_svm(desc->prefilter, &d->prefilter);
    if (st == PF_OK && desc->reranker) {
        st = copy_svm(desc->reranker, &d->reranker);
        d->rerank_pool = desc->rerank_pool;
        d->rerank_context = desc->rerank_context;
        d->rerank_scale = desc->rerank_scale;
        d->rerank_offset = desc->rerank_offset;
    }
    if (st == PF_OK && desc->type_svm) {
        st = copy_svm(desc->type_svm, &d->type_svm);
        d->type_margin = desc->type_margin;
    }
    for (size_t i = 0; i < desc->n_shapes && st == PF_OK; i++) {
        if (!desc->shapes[i]) {
            st = PF_ERR_NULL;
            break;
        }
        if ((st = copy_shape(desc->shapes[i], &d->shapes[i])) == PF_OK)
            d->n_shapes++;
    }
    if (st == PF_OK)
        st = check_detector(d);
    if (st != PF_OK) {
        pf_detector_free(d);
        return st;
    }
    *out = d;
    return PF_OK;
}

enum pf_status pf_detector_describe(const pf_detector *d, pf_detector_desc *out)
{
    if (!d || !out)
        return PF_ERR_NULL;
    memset(out, 0, sizeof *out);
    out->features = d->feature_params;
    out->corner_svm = d->corner_svm;
    out->prefilter = d->prefilter;
    out->prefilter_threshold = d->prefilter_threshold;
    out->train_size = d->train_size;
    out->threshold = d->threshold;
    out->reranker = d->reranker;
    out->rerank_pool = d->rerank_pool;
    out->rerank_context = d->rerank_context;
    out->rerank_scale = d->rerank_scale;
    out->rerank_offset = d->rerank_offset;
    out->type_svm = d->type_svm;
    out->type_margin = d->type_margin;
    out->n_shapes = d->n_shapes;
    for (size_t i = 0; i < d->n_shapes; i++)
        out->shapes[i] = d->shapes[i];
    return PF_OK;
}

/* ---- the bundle's text ------------------------------------------------------------------ */

typedef struct {
    const char *p, *end;
} reader;

/* The next line without its newline; 0 at the end of the buffer. */
static int read_line(reader *r, const char **line, size_t *len)
{
    if (r->p >= r->end)
        return 0;
    const char *nl = memchr(r->p, '\n', (size_t)(r->end - r->p));
    const char *stop = nl ? nl : r->end;
    *line = r->p;
    *len = (size_t)(stop - r->p);
    r->p = nl ? nl + 1 : r->end;
    return 1;
}

/* A line as a NUL-terminated copy in buf (at most cap - 1 bytes, else -1). */
static int copy_line(const char *line, size_t len, char *buf, size_t cap)
{
    if (len >= cap)
        return -1;
    memcpy(buf, line, len);
    buf[len] = '\0';
    if (memchr(buf, '\0', len)) /* an embedded NUL is never valid here */
        return -1;
    return 0;
}

/* A finite number from the whole token, in the C locale's format ('.' decimal point). */
static int parse_number(const char *tok, double *out)
{
    char *end;
    if (!tok || !*tok)
        return -1;
    double v = strtod(tok, &end);
    if (*end != '\0' || !isfinite(v))
        return -1;
    *out = v;
    return 0;
}

static int parse_int_token(const char *tok, int *out)
{
    char *end;
    if (!tok || !*tok)
        return -1;
    long v = strtol(tok, &end, 10);
    if (*end != '\0' || v < -1000000 || v > 1000000)
        return -1;
    *out = (int)v;
    return 0;
}

/* Splits buf in place into at most max tokens separated by spaces; returns the count. */
static size_t split(char *buf, char **tok, size_t max)
{
    size_t n = 0;
    char *p = buf;
    while (*p) {
        while (*p == ' ' || *p == '\t' || *p == '\r')
            *p++ = '\0';
        if (!*p)
            break;
        if (n == max)
            return max + 1;
        tok[n++] = p;
        while (*p && *p != ' ' && *p != '\t' && *p != '\r')
            p++;
    }
    return n;
}

static enum pf_status parse_bundle(const char *data, size_t size, pf_detector *d)
{
    reader r = {data, data + size};
    const char *line;
    size_t len;
    char buf[256], *tok[10];
    if (!read_line(&r, &line, &len) || copy_line(line, len, buf, sizeof buf) != 0)
        return PF_ERR_PARSE;
    if (len > 0 && buf[len - 1] == '\r')
        buf[len - 1] = '\0';
    if (strcmp(buf, MAGIC) != 0)
        return PF_ERR_FORMAT;
    int have_features = 0, have_size = 0, have_pre = 0, have_threshold = 0, have_rerank = 0, have_types = 0;
    int ended = 0;
    while (!ended && read_line(&r, &line, &len)) {
        if (copy_line(line, len, buf, sizeof buf) != 0)
            return PF_ERR_PARSE;
        if (buf[0] == '#' && !d->corner_svm && d->n_shapes == 0)
            continue;
        size_t n = split(buf, tok, 8);
        if (n == 0)
            continue;
        if (n > 8)
            return PF_ERR_PARSE;
        if (!strcmp(tok[0], "features") && n == 7 && !have_features) {
            pf_feature_params *fp = &d->feature_params;
            if (parse_int_token(tok[1], &fp->patch_size) || parse_int_token(tok[2], &fp->n_directions) ||
                parse_int_token(tok[3], &fp->n_bands) || parse_int_token(tok[4], &fp->n_rings) ||
                parse_number(tok[5], &fp->blur_sigma))
                return PF_ERR_PARSE;
            if (!strcmp(tok[6], "oriented"))
                fp->kind = PF_FEAT_ORIENTED;
            else if (!strcmp(tok[6], "magnitude"))
                fp->kind = PF_FEAT_MAGNITUDE;
            else
                return PF_ERR_PARSE;
            have_features = 1;
        } else if (!strcmp(tok[0], "train_size") && n == 2 && !have_size) {
            if (parse_number(tok[1], &d->train_size))
                return PF_ERR_PARSE;
            have_size = 1;
        } else if (!strcmp(tok[0], "prefilter_threshold") && n == 2 && !have_pre) {
            if (parse_number(tok[1], &d->prefilter_threshold))
                return PF_ERR_PARSE;
            have_pre = 1;
        } else if (!strcmp(tok[0], "rerank") && n == 5 && !have_rerank) {
            double pool;
            if (parse_number(tok[1], &pool) || !(pool >= 1 && pool <= PF_DETECTOR_MAX_RERANK_POOL) ||
                pool != floor(pool) || parse_number(tok[2], &d->rerank_context) ||
                parse_number(tok[3], &d->rerank_scale) || parse_number(tok[4], &d->rerank_offset))
                return PF_ERR_PARSE;
            d->rerank_pool = (size_t)pool;
            have_rerank = 1;
        } else if (!strcmp(tok[0], "types") && n == 2 && !have_types) {
            if (parse_number(tok[1], &d->type_margin))
                return PF_ERR_PARSE;
            have_types = 1;
        } else if (!strcmp(tok[0], "threshold") && n == 2 && !have_threshold) {
            if (parse_number(tok[1], &d->threshold))
                return PF_ERR_PARSE;
            have_threshold = 1;
        } else if (!strcmp(tok[0], "section") && n == 3) {
            double bytes;
            if (parse_number(tok[2], &bytes) || bytes < 0 || bytes != floor(bytes) ||
                bytes > (double)(r.end - r.p))
                return PF_ERR_PARSE;
            const char *body = r.p;
            size_t body_len = (size_t)bytes;
            r.p += body_len;
            /* The body ends the line it is on. */
            if (r.p < r.end) {
                if (*r.p != '\n')
                    return PF_ERR_PARSE;
                r.p++;
            }
            enum pf_status st;
            if (!strcmp(tok[1], "corner_svm") && !d->corner_svm) {
                st = pf_svm_load_buffer(body, body_len, &d->corner_svm);
            } else if (!strcmp(tok[1], "prefilter_svm") && !d->prefilter) {
                st = pf_svm_load_buffer(body, body_len, &d->prefilter);
            } else if (!strcmp(tok[1], "rerank_svm") && !d->reranker) {
                st = pf_svm_load_buffer(body, body_len, &d->reranker);
            } else if (!strcmp(tok[1], "type_svm") && !d->type_svm) {
                st = pf_svm_load_buffer(body, body_len, &d->type_svm);
            } else if (!strcmp(tok[1], "shape") && d->n_shapes < PF_DETECTOR_MAX_SHAPES) {
                st = pf_shape_load_buffer(body, body_len, &d->shapes[d->n_shapes]);
                if (st == PF_OK)
                    d->n_shapes++;
            } else {
                return PF_ERR_PARSE;
            }
            if (st != PF_OK)
                return st == PF_ERR_NOMEM ? st : PF_ERR_PARSE;
        } else if (!strcmp(tok[0], "end") && n == 1) {
            ended = 1;
        } else {
            return PF_ERR_PARSE;
        }
    }
    /* Everything required, and nothing after the end but blank space. */
    if (!ended || !have_features || !have_size || !d->corner_svm || d->n_shapes == 0 ||
        (d->prefilter && !have_pre) || !d->reranker != !have_rerank || !d->type_svm != !have_types)
        return PF_ERR_PARSE;
    for (; r.p < r.end; r.p++)
        if (*r.p != '\n' && *r.p != ' ' && *r.p != '\t' && *r.p != '\r')
            return PF_ERR_PARSE;
    if (!have_threshold)
        d->threshold = NAN; /* the search's own default */
    return PF_OK;
}

enum pf_status pf_detector_load_buffer(const void *data, size_t size, pf_detector **out)
{
    if (!out)
        return PF_ERR_NULL;
    *out = NULL;
    if (!data)
        return PF_ERR_NULL;
    pf_detector *d = calloc(1, sizeof *d);
    if (!d)
        return PF_ERR_NOMEM;
    enum pf_status st = parse_bundle(data, size, d);
    if (st == PF_OK)
        st = check_detector(d);
    if (st != PF_OK) {
        pf_detector_free(d);
        return st;
    }
    *out = d;
    return PF_OK;
}

enum pf_status pf_detector_load_file(const char *path, pf_detector **out)
{
    if (!out)
        return PF_ERR_NULL;
    *out = NULL;
    if (!path)
        return PF_ERR_NULL;
    char *data;
    size_t size;
    enum pf_status st = pf__read_file(path, 1u << 28, &data, &size);
    if (st != PF_OK)
        return st;
    st = pf_detector_load_buffer(data, size, out);
    free(data);
    return st;
}

/* The bundle's text into buf (when not NULL) and its length into *len. */
static enum pf_status write_bundle(const pf_detector *d, char *buf, size_t *len)
{
    size_t pos = 0;
    char head[512];
    const pf_feature_params *fp = &d->feature_params;
    int n = snprintf(head, sizeof head,
                     MAGIC "\nfeatures %d %d %d %d %.17g %s\ntrain_size %.17g\n"
                           "prefilter_threshold %.17g\n",
                     fp->patch_size, fp->n_directions, fp->n_bands, fp->n_rings, fp->blur_sigma,
                     fp->kind == PF_FEAT_ORIENTED ? "oriented" : "magnitude", d->train_size,
                     d->prefilter_threshold);
    if (n >= 0 && (size_t)n < sizeof head && !isnan(d->threshold))
        n += snprintf(head + n, sizeof head - (size_t)n, "threshold %.17g\n", d->threshold);
    if (n >= 0 && (size_t)n < sizeof head && d->reranker)
        n += snprintf(head + n, sizeof head - (size_t)n, "rerank %zu %.17g %.17g %.17g\n",
                      d->rerank_pool, d->rerank_context, d->rerank_scale, d->rerank_offset);
    if (n >= 0 && (size_t)n < sizeof head && d->type_svm)
        n += snprintf(head + n, sizeof head - (size_t)n, "types %.17g\n", d->type_margin);
    if (n < 0 || (size_t)n >= sizeof head)
        return PF_ERR_ARG;
    if (buf)
        memcpy(buf, head, (size_t)n);
    pos += (size_t)n;
    enum { N_SVMS = 4 };
    static const char *const svm_sections[N_SVMS] = {"corner_svm", "prefilter_svm", "rerank_svm",
                                                     "type_svm"};
    const pf_svm_model *const svms[N_SVMS] = {d->corner_svm, d->prefilter, d->reranker, d->type_svm};
    for (size_t part = 0; part < N_SVMS + d->n_shapes; part++) {
        const pf_svm_model *m = part < N_SVMS ? svms[part] : NULL;
        if (part > 0 && part < N_SVMS && !m)
            continue;
        size_t body = 0, written;
        enum pf_status st = m ? pf_svm_save_size(m, &body) : pf_shape_text_size(d->shapes[part - N_SVMS], &body);
        if (st != PF_OK)
            return st;
        if (part < N_SVMS)
            n = snprintf(head, sizeof head, "section %s %zu\n", svm_sections[part], body);
        else
            n = snprintf(head, sizeof head, "section shape %zu\n", body);
        if (buf)
            memcpy(buf + pos, head, (size_t)n);
        pos += (size_t)n;
        if (buf) {
            if (m)
                st = pf_svm_save_buffer(m, buf + pos, body, &written);
            else {
                /* pf_shape_text writes a NUL after the text: give it the byte after. */
                char *tmp = malloc(body + 1);
                if (!tmp)
                    return PF_ERR_NOMEM;
                st = pf_shape_text(d->shapes[part - N_SVMS], tmp, body + 1, &written);
                memcpy(buf + pos, tmp, body);
                free(tmp);
            }
            if (st != PF_OK)
                return st;
            buf[pos + body] = '\n';
        }
        pos += body + 1;
    }
    if (buf)
        memcpy(buf + pos, "end\n", 4);
    pos += 4;
    *len = pos;
    return PF_OK;
}

enum pf_status pf_detector_save_size(const pf_detector *d, size_t *size)
{
    if (!d || !size)
        return PF_ERR_NULL;
    return write_bundle(d, NULL, size);
}

enum pf_status pf_detector_save_buffer(const pf_detector *d, void *buffer, size_t capacity,
                                       size_t *written)
{
    if (!d || !buffer || !written)
        return PF_ERR_NULL;
    size_t size;
    enum pf_status st = write_bundle(d, NULL, &size);
    if (st != PF_OK)
        return st;
    if (size > capacity)
        return PF_ERR_SIZE;
    st = write_bundle(d, buffer, &size);
    if (st == PF_OK)
        *written = size;
    return st;
}

enum pf_status pf_detector_save_file(const pf_detector *d, const char *path)
{
    if (!d || !path)
        return PF_ERR_NULL;
    size_t size, written;
    enum pf_status st = pf_detector_save_size(d, &size);
    if (st != PF_OK)
        return st;
    char *buf = malloc(size);
    if (!buf)
        return PF_ERR_NOMEM;
    st = pf_detector_save_buffer(d, buf, size, &written);
    if (st == PF_OK)
        st = pf__write_file(path, buf, written);
    free(buf);
    return st;
}

/* ---- detection -------------------------------------------------------------------------- */

void pf_detect_options_default(pf_detect_options *o)
{
    if (!o)
        return;
    /* Cubes up to about 0.7 of the shorter side (the coarsest level, 0.9 / 1.6, sees them up to
     * 1.26 times its training size). The next level up, for cubes of 0.9, found nothing in any
     * scene or photo make eval has (their cubes are 0.17 to 0.55) and cost a quarter of the
     * search: its level is about 120 x 90 pixels, where any four candidates make a cube of a
     * size it accepts. max_size 0.9 asks for it. */
    o->min_size = 0.2;
    o->max_size = 0.5625;
    o->level_ratio = 1.6;
    o->max_candidates = 18;
    o->extra_candidates = 20;
    o->seed_members = 0;
    o->candidate_threshold = -0.5;
    o->min_distance = 3;
    o->max_missing = 3;
    o->threshold = NAN;
    o->confidence_weight = 1;
    o->max_objects = 8;
    o->step = 2;
    o->cascade = 1;
    o->exact = 0;
    o->part_types = 1;
    o->keep_heatmap = 0;
    o->min_rigidity = 0.9;
    o->search_rigidity = 0.7;
    o->min_edge_support = 0.6;
    o->refine_radius = 3;
    o->threads = 1;
    o->max_search_fits = 0;
    o->level = 0;
    o->roi_x = o->roi_y = o->roi_width = o->roi_height = 0;
    o->track_n_points = 0;
    memset(o->track_points, 0, sizeof o->track_points);
    o->track_radius = 0;
    o->track_threshold = PF_TRACK_THRESHOLD;
    memset(o->track_model, 0, sizeof o->track_model);
}

void pf_detections_free(pf_detections *r)
{
    if (!r)
        return;
    free(r->objects);
    free(r->candidates);
    pf_image_free(r->heatmap);
    free(r);
}

static enum pf_status check_options(const pf_detect_options *o)
{
    if (!(o->min_size > 0) || !(o->max_size >= o->min_size) || o->max_size > 100 ||
        !(o->level_ratio > 1.01) || o->level_ratio > 100 || o->max_candidates == 0 ||
        o->max_candidates > 10000 || o->extra_candidates > 10000 || o->seed_members > 4 ||
        isnan(o->candidate_threshold) || !isfinite(o->min_distance) ||
        o->min_distance < 0 || !(o->confidence_weight >= 0) || !isfinite(o->confidence_weight) ||
        o->max_objects == 0 || o->max_objects > 1000 || o->max_missing > PF_MAX_PARTS ||
        o->step == 0 || o->step > 8 || !(o->min_rigidity >= 0 && o->min_rigidity <= 1) ||
        !(o->search_rigidity >= 0 && o->search_rigidity <= 1) ||
        !(o->min_edge_support >= 0 && o->min_edge_support <= 1) ||
        !(o->refine_radius == 0 || (o->refine_radius >= 1 && o->refine_radius <= 64)) ||
        o->threads == 0 || o->threads > MAX_THREADS || !(o->max_search_fits >= 0) ||
        o->level > 1000 ||
        o->track_n_points > PF_MAX_PARTS ||
        (o->track_n_points > 0 && !(o->track_radius > 0 && o->track_radius < 1e7)) ||
        isnan(o->track_threshold) || o->track_threshold == INFINITY ||
        !memchr(o->track_model, 0, sizeof o->track_model))
        return PF_ERR_ARG;
    for (size_t j = 0; j < o->track_n_points; j++)
        if (!(fabs(o->track_points[j][0]) < 1e7 && fabs(o->track_points[j][1]) < 1e7))
            return PF_ERR_ARG; /* NaN too */
    return PF_OK;
}

/* The caller's options, or the defaults (into *storage) when NULL, checked. */
static enum pf_status options_or_defaults(const pf_detect_options **options,
                                          pf_detect_options *storage)
{
    if (!*options) {
        pf_detect_options_default(storage);
        *options = storage;
    }
    return check_options(*options);
}

/* An object's bounding box of its points. */
static void object_box(const pf_object *o, double box[4])
{
    box[0] = box[1] = INFINITY;
    box[2] = box[3] = -INFINITY;
    for (size_t i = 0; i < o->n_points; i++) {
        box[0] = fmin(box[0], o->points[i][0]);
        box[1] = fmin(box[1], o->points[i][1]);
        box[2] = fmax(box[2], o->points[i][0]);
        box[3] = fmax(box[3], o->points[i][1]);
    }
}

/* Intersection over union of two objects' boxes. */
static double overlap(const pf_object *a, const pf_object *b)
{
    double p[4], q[4];
    object_box(a, p);
    object_box(b, q);
    double iw = fmin(p[2], q[2]) - fmax(p[0], q[0]), ih = fmin(p[3], q[3]) - fmax(p[1], q[1]);
    if (iw <= 0 || ih <= 0)
        return 0;
    double inter = iw * ih;
    double ua = (p[2] - p[0]) * (p[3] - p[1]) + (q[2] - q[0]) * (q[3] - q[1]) - inter;
    return ua > 0 ? inter / ua : 0;
}

static int compare_objects(const void *a, const void *b)
{
    const pf_object *p = a, *q = b;
    if (p->score != q->score)
        return p->score > q->score ? -1 : 1;
    return (p->level_scale > q->level_scale) - (p->level_scale < q->level_scale);
}

/* Whether an object found on a level can be what that level looks for. A level is scaled for
 * objects of about the training size, so one much smaller or larger there is a coincidence of
 * corners (a sticker grid inside a cube, corners of different things), and it belongs to
 * another level if it is real. For cubes (7 points, the front vertex joined to 1, 3 and 5) a
 * box seen with one edge nearly vanishing is a flat grid, not a box. */
static int plausible(const pf_detection *det, size_t n_points, double train_size)
{
    double size = 0;
    for (size_t i = 0; i < n_points; i++)
        for (size_t j = i + 1; j < n_points; j++)
            size = fmax(size, hypot(det->points[i][0] - det->points[j][0],
                                    det->points[i][1] - det->points[j][1]));
    if (size < MIN_LEVEL_SIZE * train_size || size > MAX_LEVEL_SIZE * train_size)
        return 0;
    if (n_points == 7) {
        /* The front vertex's three edges (to corners 1, 3, 5): none nearly vanishing, and
         * pointing three ways, each angle between neighbours below 180 degrees - the front
         * vertex of a box with three faces showing lies inside its outline. */
        double shortest = INFINITY, longest = 0, angle[3];
        for (int k = 0; k < 3; k++) {
            double ex = det->points[2 * k + 1][0] - det->points[0][0];
            double ey = det->points[2 * k + 1][1] - det->points[0][1];
            double e = hypot(ex, ey);
            shortest = fmin(shortest, e);
            longest = fmax(longest, e);
            angle[k] = atan2(ey, ex);
        }
        if (shortest < MIN_EDGE_RATIO * longest)
            return 0;
        for (int a = 1; a < 3; a++) /* sort the three angles */
            for (int b = a; b > 0 && angle[b - 1] > angle[b]; b--) {
                double t = angle[b];
                angle[b] = angle[b - 1];
                angle[b - 1] = t;
            }
        const double pi = 3.14159265358979323846;
        double gaps[3] = {angle[1] - angle[0], angle[2] - angle[1], 2 * pi + angle[0] - angle[2]};
        for (int g = 0; g < 3; g++)
            if (gaps[g] < MIN_EDGE_ANGLE || gaps[g] > pi - MIN_EDGE_ANGLE)
                return 0;
    }
    return 1;
}

/* The longest distance between two of a model's points, in model units. */
static double model_extent(const pf_shape *shape)
{
    pf_shape_desc sd;
    pf_shape_describe(shape, &sd);
    double e = 0;
    for (size_t i = 0; i < sd.n_points; i++)
        for (size_t j = i + 1; j < sd.n_points; j++) {
            double dx = sd.points[i][0] - sd.points[j][0], dy = sd.points[i][1] - sd.points[j][1];
            double dz = sd.points[i][2] - sd.points[j][2];
            e = fmax(e, sqrt(dx * dx + dy * dy + dz * dz));
        }
    return e;
}

/* What the search accepts on a level: plausible objects and, for a 3D cube model, maps a
 * rigid camera could make. An affine camera also fits every parallelepiped (a sticker grid's
 * sub-box, corners of unrelated things lined up); a weak-perspective camera maps the cube's
 * three edge directions, orthonormal in space, to a 2 x 3 matrix with orthogonal rows of equal
 * length. Rigidity is the ratio of that matrix's singular values: 1 for a cube under any
 * rotation, lower for boxes of other proportions and for chance fits. */
typedef struct level_check {
    size_t n_points;
    double train_size;
    int has_frame;
    double frame[3][3]; /* columns: the model's edges from the front vertex to 1, 3 and 5 */
    /* Edge support (cube models): the level's gradient and its mean magnitude. */
    const pf_image *gx, *gy;
    double grad_mean, min_edge_support;
} level_check;

static double mean_magnitude(const pf_image *gx, const pf_image *gy)
{
    /* sqrt, not hypot: a float gradient's square cannot overflow a double, and hypot's care
     * cost 5% of a detection here. */
    double sum = 0;
    for (size_t y = 0; y < gx->height; y++)
        for (size_t x = 0; x < gx->width; x++) {
            double u = gx->data[y * gx->stride + x], v = gy->data[y * gy->stride + x];
            sum += sqrt(u * u + v * v);
        }
    return sum / ((double)gx->width * (double)gx->height);
}

/* A cube's nine visible edges: the outline and the front vertex's three. */
static const int CUBE_EDGES[9][2] = {{1, 2}, {2, 3}, {3, 4}, {4, 5}, {5, 6}, {6, 1}, {0, 1}, {0, 3}, {0, 5}};
#define EDGE_SAMPLES 9

/* The fraction of a cube's nine edges the image shows: an edge is shown when at most of the
 * points along its middle (a fifth to four fifths) the gradient runs across it (at least 0.7
 * of its magnitude across) and is strong (at least the level's mean magnitude). The search
 * fits corners only; this is the evidence between them. It rejects the other reading of a
 * cube's outline (the front vertex where the hidden corner would be, on a Rubik cube often a
 * sticker corner: its three edges would cross faces diagonally) and corners of unrelated
 * things that happen to fit. */
static double edge_support(const level_check *lc, const pf_detection *det)
{
    int shown = 0;
    for (int e = 0; e < 9; e++) {
        const double *p = det->points[CUBE_EDGES[e][0]], *q = det->points[CUBE_EDGES[e][1]];
        double dx = q[0] - p[0], dy = q[1] - p[1], len = hypot(dx, dy);
        if (!(len > 0))
            continue;
        double nx = -dy / len, ny = dx / len;
        int strong = 0;
        for (int k = 0; k < EDGE_SAMPLES; k++) {
            double t = 0.2 + 0.6 * k / (EDGE_SAMPLES - 1);
            double x = p[0] + t * dx, y = p[1] + t * dy;
            if (!(x >= 0 && y >= 0 && x <= (double)lc->gx->width - 1 && y <= (double)lc->gx->height - 1))
                continue;
            size_t ix = (size_t)lround(x), iy = (size_t)lround(y);
            double gx = lc->gx->data[iy * lc->gx->stride + ix], gy = lc->gy->data[iy * lc->gy->stride + ix];
            double across = fabs(gx * nx + gy * ny), mag = hypot(gx, gy);
            strong += across >= 0.7 * mag && across >= lc->grad_mean;
        }
        shown += 2 * strong > EDGE_SAMPLES;
    }
    return shown / 9.0;
}

static void level_check_init(level_check *lc, const pf_shape *shape, double train_size,
                             const pf_image *gx, const pf_image *gy, double grad_mean,
                             double min_edge_support)
{
    pf_shape_desc sd;
    pf_shape_describe(shape, &sd);
    memset(lc, 0, sizeof *lc);
    lc->n_points = sd.n_points;
    lc->train_size = train_size;
    lc->has_frame = sd.dim == 3 && sd.n_points == 7;
    lc->gx = gx;
    lc->gy = gy;
    lc->grad_mean = grad_mean;
    lc->min_edge_support = sd.n_points == 7 && gx && gy ? min_edge_support : 0;
    for (int a = 0; a < 3; a++)
        for (int e = 0; e < 3; e++)
            lc->frame[a][e] = sd.points[2 * e + 1][a] - sd.points[0][a];
}

/* The ratio of the singular values of the map's linear part times the cube's edge frame. */
static double rigidity(const level_check *lc, const pf_affine_result *a)
{
    return pf__rigidity(3, (const double(*)[4])a->map, (const double(*)[3])lc->frame);
}

/* The search's test of an assignment (its rigidity the search tests itself, min_rigidity). */
static int level_accepts(const pf_detection *det, void *user)
{
    const level_check *lc = user;
    if (!plausible(det, lc->n_points, lc->train_size))
        return 0;
    return lc->min_edge_support <= 0 || edge_support(lc, det) >= lc->min_edge_support;
}

/* Moves a detection's observed corners onto the corners their edges meet at and refits its map
 * (the missing points follow it). The search ranks assignments by the heatmap's peaks: refined
 * candidates fit clutter more tightly too, and measured worse there (make eval), but a found
 * object's corners land nearer the truth. Its score stays the search's. */
static void refine_detection(const pf_image *gx, const pf_image *gy, double radius,
                             const pf_shape *shape, pf_detection *det)
{
    pf_shape_desc sd;
    pf_shape_describe(shape, &sd);
    pf_candidate c[PF_MAX_PARTS];
    double points[PF_MAX_PARTS][2];
    unsigned char observed[PF_MAX_PARTS];
    size_t k = 0;
    for (size_t j = 0; j < sd.n_points; j++) {
        observed[j] = det->candidate[j] >= 0;
        points[j][0] = det->points[j][0];
        points[j][1] = det->points[j][1];
        if (observed[j])
            c[k++] = (pf_candidate){points[j][0], points[j][1], 0, -1};
    }
    if (pf_candidates_refine(gx, gy, radius, 3, c, k) != PF_OK)
        return;
    k = 0;
    for (size_t j = 0; j < sd.n_points; j++)
        if (observed[j]) {
            points[j][0] = c[k].x;
            points[j][1] = c[k++].y;
        }
    pf_shape_result r;
    /* Degenerate, turned over or fitting the model worse (the edges nearby met at another
     * corner, a sticker's, say): keep what the search found. */
    if (pf_shape_fit(shape, &points[0][0], observed, &r) != PF_OK || !isfinite(r.score) ||
        r.affine.chi2 > det->fit.affine.chi2)
        return;
    memcpy(det->fit.affine.map, r.affine.map, sizeof r.affine.map);
    for (size_t j = 0; j < sd.n_points; j++)
        for (int row = 0; row < 2; row++) {
            double v = r.affine.map[row][sd.dim];
            for (size_t a = 0; a < sd.dim; a++)
                v += r.affine.map[row][a] * sd.points[j][a];
            det->points[j][row] = observed[j] ? points[j][row] : v;
        }
}

/* Pixel u of a level's part that starts at level pixel origin is image pixel
 * (u + origin + 0.5) / scale - 0.5 (level = image x scale). */
static double level_to_image(double u, double origin, double scale)
{
    return (u + origin + 0.5) / scale - 0.5;
}

/* A search detection on a level (or its part from level pixel ox, oy on), as an object in
 * image pixels. */
static void to_object(const pf_detection *det, const pf_shape *shape, double scale, double ox,
                      double oy, double rigid, pf_object *o)
{
    pf_shape_desc desc;
    pf_shape_describe(shape, &desc);
    memset(o, 0, sizeof *o);
    memcpy(o->model, desc.name, sizeof o->model);
    o->score = det->objective;
    o->shape_score = det->fit.score;
    o->confidence = det->confidence;
    o->n_points = desc.n_points;
    o->level_scale = scale;
    o->rigidity = rigid;
    /* Points go through level_to_image, an affine map, and so does the map. */
    for (size_t j = 0; j < desc.n_points; j++) {
        o->observed[j] = det->candidate[j] >= 0;
        o->points[j][0] = level_to_image(det->points[j][0], ox, scale);
        o->points[j][1] = level_to_image(det->points[j][1], oy, scale);
    }
    o->map_cols = desc.dim + 1;
    for (int r = 0; r < 2; r++) {
        for (size_t c = 0; c < desc.dim; c++)
            o->map[r][c] = det->fit.affine.map[r][c] / scale;
        o->map[r][desc.dim] = level_to_image(det->fit.affine.map[r][desc.dim], r ? oy : ox, scale);
    }
}

/* What every level of one call shares. */
typedef struct level_inputs {
    const pf_detector *d;
    const pf_detect_options *options;
    const pf_image *gray;
    double threshold;
} level_inputs;

/* One pyramid level's work, done by whichever thread takes it: its size, then what it found. */
typedef struct level_job {
    size_t w, h;        /* the level's size, and */
    double scale;       /* its exact ratio to the image */
    double size;        /* the objects it is for, image pixels */
    size_t cx, cy, cw, ch; /* the part of it computed (all of it without a window) */
    size_t cells[4];    /* with a window: the heatmap cells of the part within it (x0, y0, x1,
                           y1, the ends excluded); else 0, 0, SIZE_MAX, SIZE_MAX */
    size_t heat_x0, heat_y0; /* where the kept heatmap starts in the level's, cells */
    enum pf_status st;
    int done;           /* the level was processed (its heatmap computed) */
    pf_image *heat;
    pf_candidate *cand; /* in image pixels */
    size_t n_cand;
    pf_object *objects;
    size_t n_objects;
    double best;        /* the best reportable object's score, -INFINITY none */
    pf_detect_timing timing;
} level_job;

/* pf_rerank_features(), arguments checked, with the level's feature map when the caller has it
 * (level_map may be NULL: then it is made here). */
static enum pf_status rerank_features(const pf_features *bank, const pf_image *level,
                                      const pf_feature_map *level_map, double context,
                                      const pf_candidate *c, size_t n, float *out)
{
    const size_t dim = pf_features_dim(bank);
    size_t cw = (size_t)lround((double)level->width / context);
    size_t ch = (size_t)lround((double)level->height / context);
    pf_image *coarse = NULL;
    pf_feature_map *fm = NULL, *fc = NULL;
    enum pf_status st = pf_image_resize(level, cw ? cw : 1, ch ? ch : 1, &coarse);
    if (st == PF_OK && !level_map)
        st = pf_feature_map_new(bank, level, &fm);
    if (st == PF_OK)
        st = pf_feature_map_new(bank, coarse, &fc);
    /* The nearest pixel of each image (pixel centres at integers + 0.5 scale alike). */
    if (st == PF_OK)
        st = pf__feature_map_at_points(level_map ? level_map : fm, c, n, 1, out, 2 * dim);
    if (st == PF_OK)
        st = pf__feature_map_at_points(fc, c, n, 1 / context, out + dim, 2 * dim);
    pf_feature_map_free(fm);
    pf_feature_map_free(fc);
    pf_image_free(coarse);
    return st;
}

enum pf_status pf_rerank_features(const pf_features *bank, const pf_image *level, double context,
                                  const pf_candidate *c, size_t n, float *out, size_t out_len)
{
    if (!bank || !level || (n && (!c || !out)))
        return PF_ERR_NULL;
    size_t dim = pf_features_dim(bank);
    if (!(context >= 1.05 && context <= 4))
        return PF_ERR_ARG;
    if (n > SIZE_MAX / (2 * dim) || out_len < n * 2 * dim)
        return PF_ERR_SIZE;
    if (n == 0)
        return PF_OK;
    return rerank_features(bank, level, NULL, context, c, n, out);
}

/* Each candidate's part type from the bundle's type SVM: the class that wins every one of its
 * pairwise decisions by more than the margin, else -1 (any model point). A typed candidate may
 * only be a model point of its type, which prunes the search's seeds several times over; an
 * unsure one keeps every point open, so a margin trades the search's work for fewer corners
 * lost to a wrong type. */
static enum pf_status classify_types(const pf_detector *d, const pf_feature_map *map,
                                     pf_candidate *c, size_t n)
{
    if (n == 0)
        return PF_OK;
    pf_svm_info info;
    pf_svm_get_info(d->type_svm, &info);
    const size_t dim = pf_features_dim(d->bank), k = info.nr_class, pairs = info.n_decision_values;
    float *x = pf__malloc(n, dim * sizeof *x), *dec = pf__malloc(n, pairs * sizeof *dec);
    enum pf_status st = x && dec ? PF_OK : PF_ERR_NOMEM;
    if (st == PF_OK)
        st = pf_feature_map_at_points(map, c, n, x, n * dim);
    if (st == PF_OK)
        st = pf_svm_fast_decision(d->type_svm, x, n, dim, dec, n * pairs);
    for (size_t i = 0; i < n && st == PF_OK; i++) {
        const float *v = dec + i * pairs;
        c[i].type = -1;
        /* libsvm's pairs: (0,1), (0,2), ..., (1,2), ...; a positive value votes for the first. */
        for (size_t a = 0; a < k && c[i].type < 0; a++) {
            double least = INFINITY;
            for (size_t b = 0, p = 0; b < k; b++)
                for (size_t e = b + 1; e < k; e++, p++)
                    if (b == a || e == a)
                        least = fmin(least, b == a ? v[p] : -v[p]);
            if (least > d->type_margin)
                c[i].type = info.labels[a];
        }
    }
    free(x);
    free(dec);
    return st;
}

/* The heatmap and candidates of one level (see the header); options already checked. */
static enum pf_status level_candidates(const pf_detector *d, const pf_image *level,
                                       const pf_detect_options *options, const size_t cells[4],
                                       size_t n, pf_candidate *out, size_t *n_out,
                                       pf_image **heatmap, pf_heatmap_stats *stats,
                                       pf_feature_map **map_out)
{
    pf_heatmap_params hp;
    pf_heatmap_params_default(&hp);
    hp.exact = options->exact;
    hp.step = options->step;
    if (options->cascade && d->prefilter) {
        hp.prefilter = d->prefilter;
        hp.prefilter_threshold = d->prefilter_threshold;
    }
    pf_image *heat = NULL;
    pf_feature_map *map = NULL;
    const int typed = d->type_svm && options->part_types;
    enum pf_status st = pf__heatmap(d->bank, d->corner_svm, level, &hp, &heat, stats,
                                    typed || map_out ? &map : NULL);
    if (st == PF_OK) {
        pf_candidate_params cp;
        pf_candidate_params_default(&cp);
        cp.threshold = options->candidate_threshold;
        cp.max_candidates = n;
        cp.min_distance = options->min_distance / (double)options->step;
        cp.scale = (double)options->step;
        /* Pixels near the edge see a patch largely outside the image: their margins are
         * extrapolation (on synthetic and real images alike the heatmap's strongest false
         * peaks lie within a pixel or two of the frame), and a corner right on the edge is
         * rare (cut cubes lose it). */
        cp.border = (BORDER + options->step - 1) / options->step;
        /* A window's candidates only within it. */
        const size_t all[4] = {0, 0, SIZE_MAX, SIZE_MAX};
        st = pf__heatmap_candidates_in(heat, &cp, cells ? cells : all, out, n, n_out);
    }
    if (st == PF_OK && typed) {
        double t0 = pf__now_ms();
        st = classify_types(d, map, out, *n_out);
        stats->svm_ms += pf__now_ms() - t0;
    }
    if (st == PF_OK && map_out) {
        *map_out = map;
        map = NULL;
    }
    pf_feature_map_free(map);
    if (st != PF_OK)
        *n_out = 0;
    if (st == PF_OK && heatmap)
        *heatmap = heat;
    else
        pf_image_free(heat);
    return st;
}

enum pf_status pf_detector_level_candidates(const pf_detector *d, const pf_image *level,
                                            const pf_detect_options *options, size_t n,
                                            pf_candidate *out, size_t *n_out, pf_image **heatmap)
{
    if (heatmap)
        *heatmap = NULL;
    if (!d || !level || !n_out || (n && !out))
        return PF_ERR_NULL;
    *n_out = 0;
    pf_detect_options defaults;
    enum pf_status st = options_or_defaults(&options, &defaults);
    if (st != PF_OK)
        return st;
    pf_heatmap_stats hs;
    return level_candidates(d, level, options, NULL, n, out, n_out, heatmap, &hs, NULL);
}

typedef struct ranked {
    pf_candidate c;
    size_t rank; /* before re-ranking: ties keep that order */
} ranked;

static int by_reranked(const void *a, const void *b)
{
    const ranked *p = a, *q = b;
    if (p->c.confidence != q->c.confidence)
        return p->c.confidence > q->c.confidence ? -1 : 1;
    return (p->rank > q->rank) - (p->rank < q->rank);
}

/* The level's candidates (strongest first) re-scored by the bundle's re-ranker; the best keep
 * of them stay, strongest first (see pf_detector_desc). */
static enum pf_status rerank(const pf_detector *d, const pf_image *level,
                             const pf_feature_map *level_map, pf_candidate *c, size_t *n, size_t keep)
{
    size_t nc = *n, dim2 = 2 * pf_features_dim(d->bank);
    if (nc == 0)
        return PF_OK;
    float *x = malloc(nc * dim2 * sizeof *x), *dec = malloc(nc * sizeof *dec);
    ranked *r = malloc(nc * sizeof *r);
    enum pf_status st = x && dec && r ? PF_OK : PF_ERR_NOMEM;
    if (st == PF_OK)
        st = rerank_features(d->bank, level, level_map, d->rerank_context, c, nc, x);
    if (st == PF_OK)
        st = pf_svm_fast_decision(d->reranker, x, nc, dim2, dec, nc);
    if (st == PF_OK) {
        pf_svm_info info;
        pf_svm_get_info(d->reranker, &info);
        double sign = info.labels[0] == 1 ? 1 : -1; /* the value votes for the first label */
        for (size_t i = 0; i < nc; i++) {
            r[i].c = c[i];
            r[i].c.confidence = d->rerank_scale * sign * (double)dec[i] + d->rerank_offset;
            r[i].rank = i;
        }
        qsort(r, nc, sizeof *r, by_reranked);
        *n = nc < keep ? nc : keep;
        for (size_t i = 0; i < *n; i++)
            c[i] = r[i].c;
    }
    free(x);
    free(dec);
    free(r);
    return st;
}

/* A window's heatmap, cut to its cells (the part's margin is there only for the patches). */
static enum pf_status keep_window_cells(level_job *job)
{
    const pf_image *h = job->heat;
    size_t x1 = job->cells[2] < h->width ? job->cells[2] : h->width;
    size_t y1 = job->cells[3] < h->height ? job->cells[3] : h->height;
    pf_image *cut = NULL;
    enum pf_status st = x1 > job->cells[0] && y1 > job->cells[1]
                            ? pf_image_new(x1 - job->cells[0], y1 - job->cells[1], &cut)
                            : PF_OK;
    if (st != PF_OK)
        return st;
    for (size_t y = 0; cut && y < cut->height; y++)
        memcpy(cut->data + y * cut->stride, h->data + (job->cells[1] + y) * h->stride + job->cells[0],
               cut->width * sizeof *cut->data);
    pf_image_free(job->heat);
    job->heat = cut;
    return PF_OK;
}

/* Whether the options follow an object of this shape model. */
static int tracks(const pf_detect_options *o, const pf_shape *shape)
{
    if (o->track_n_points == 0)
        return 0;
    pf_shape_desc sd;
    pf_shape_describe(shape, &sd);
    return sd.n_points == o->track_n_points && (!o->track_model[0] || !strcmp(o->track_model, sd.name));
}

/* Following an object: a candidate (level pixels of the job's part) may be the model points
 * whose place in the frame before lies within the radius. */
static void track_masks(const pf_detect_options *o, const level_job *job, const pf_candidate *c,
                        size_t n, uint32_t *masks)
{
    const double r2 = o->track_radius * o->track_radius;
    for (size_t i = 0; i < n; i++) {
        const double x = level_to_image(c[i].x, (double)job->cx, job->scale);
        const double y = level_to_image(c[i].y, (double)job->cy, job->scale);
        masks[i] = 0;
        for (size_t j = 0; j < o->track_n_points; j++) {
            const double dx = x - o->track_points[j][0], dy = y - o->track_points[j][1];
            if (dx * dx + dy * dy <= r2)
                masks[i] |= (uint32_t)1 << j;
        }
    }
}

static void run_level(const level_inputs *in, level_job *job)
{
    const pf_detector *d = in->d;
    const pf_detect_options *options = in->options;
    const pf_image *gray = in->gray;
    const double scale = job->scale;
    /* The max_candidates strongest may seed an object, extra_candidates more may complete one
     * (the search's cost grows with about the fourth power of the first and linearly with the
     * second). */
    const size_t n_level = options->max_candidates + options->extra_candidates;
    /* With a re-ranker, more peaks are scored and the best n_level of them kept. */
    const size_t n_pool = d->reranker && d->rerank_pool > n_level ? d->rerank_pool : n_level;
    job->best = -INFINITY;
    pf_image *level = NULL, *gx = NULL, *gy = NULL;
    pf_feature_map *level_map = NULL; /* the heatmap's, kept for the re-ranker */
    pf_detection *dets = malloc(options->max_objects * sizeof *dets);
    job->cand = malloc(n_pool * sizeof *job->cand);
    enum pf_status st = dets && job->cand ? PF_OK : PF_ERR_NOMEM;
    /* The level, or the part of it a window needs: the same pixels either way. */
    const int part = job->cw != job->w || job->ch != job->h;
    if (st == PF_OK && (part || job->w != gray->width || job->h != gray->height))
        st = pf__image_resize_part(gray, job->w, job->h, job->cx, job->cy, job->cw, job->ch, &level);
    const pf_image *img = level ? level : gray;
    double t1 = pf__now_ms();
    size_t n_cand = 0;
    if (st == PF_OK) {
        pf_heatmap_stats hs;
        st = level_candidates(d, img, options, part ? job->cells : NULL, n_pool, job->cand,
                              &n_cand, &job->heat, &hs, d->reranker ? &level_map : NULL);
        job->timing.features_ms += hs.features_ms;
        job->timing.svm_ms += hs.svm_ms + hs.prefilter_ms;
        job->timing.candidates_ms += pf__now_ms() - t1 - hs.features_ms - hs.svm_ms - hs.prefilter_ms;
        job->done = 1;
    }
    /* The level's gradient, for the edge support of what the search proposes and to refine
     * what it finds. */
    double grad_mean = 0;
    if (st == PF_OK && (options->min_edge_support > 0 || options->refine_radius > 0)) {
        st = pf_gradient(img, &gx, &gy);
        if (st == PF_OK)
            grad_mean = mean_magnitude(gx, gy);
    }
    if (st == PF_OK && d->reranker) {
        double t_rerank = pf__now_ms();
        st = rerank(d, img, level_map, job->cand, &n_cand, n_level);
        job->timing.svm_ms += pf__now_ms() - t_rerank;
    }
    pf_feature_map_free(level_map);
    pf_image_free(level);
    double t2 = pf__now_ms();
    size_t cap_objects = 0;
    uint32_t *masks = NULL; /* following an object: the model points each candidate may be */
    for (size_t s = 0; s < d->n_shapes && st == PF_OK; s++) {
        pf_search_params sp;
        pf_search_params_default(&sp);
        sp.max_missing = options->max_missing;
        sp.confidence_weight = options->confidence_weight;
        sp.threshold = in->threshold;
        /* The level looks for objects of about the training size: the map's scale times the
         * model's extent (about 1.1-1.25 times the image size of a cube, whose longest
         * visible diagonal is shorter than its space diagonal) within a margin of what
         * plausible() accepts. The search prunes by it. */
        double extent = model_extent(d->shapes[s]);
        sp.min_scale = SEARCH_SIZE_MIN * d->train_size / extent;
        sp.max_scale = SEARCH_SIZE_MAX * d->train_size / extent;
        /* plausible() refuses anything larger, observed corners included. */
        sp.max_extent = MAX_LEVEL_SIZE * d->train_size * (1 + 1e-9);
        sp.seed_candidates = options->max_candidates;
        /* A level mostly holds no object, and then deepening passes only add work: straight
         * to the threshold (make eval: a quarter less time an image, the same detections). */
        sp.deepening_passes = 0;
        sp.max_fits = options->max_search_fits;
        sp.seed_members = options->seed_members;
        /* The search's rigidity bar is lower than the reported objects': the best fit to a
         * level's corners claims them, and when it is not rigid enough to report, those
         * corners are not a cube; a bar as high inside the search would look further, among
         * less likely fits of the same corners, and find mostly chance ones. */
        /* A followed object's points are held near where they were, so a fit of them that
         * is not rigid enough to report is not worth claiming them with: its search bar is
         * the reported one (validation scenes, README "Video": with 0.7, 138 and 140 of 185
         * cubes followed at 8 and 16 px a frame; with 0.9, 169 and 153). */
        const int followed = tracks(options, d->shapes[s]);
        level_check lc;
        level_check_init(&lc, d->shapes[s], d->train_size, gx, gy, grad_mean,
                         options->min_edge_support);
        sp.accept = level_accepts;
        sp.accept_user = &lc;
        if (lc.has_frame) {
            sp.min_rigidity = followed ? options->min_rigidity
                                       : fmin(options->search_rigidity, options->min_rigidity);
            memcpy(sp.rigid_frame, lc.frame, sizeof sp.rigid_frame);
        }
        if (followed) {
            if (!masks && !(masks = malloc((n_cand ? n_cand : 1) * sizeof *masks))) {
                st = PF_ERR_NOMEM;
                break;
            }
            track_masks(options, job, job->cand, n_cand, masks);
            sp.allowed_points = masks;
            sp.threshold = fmin(sp.threshold, options->track_threshold);
        }
        size_t n_det = 0;
        st = pf_search(d->shapes[s], job->cand, n_cand, &sp, dets, options->max_objects, &n_det, NULL);
        if (st == PF_OK && n_det > 0) {
            pf_object *grown = realloc(job->objects, (cap_objects + n_det) * sizeof *grown);
            if (!grown) {
                st = PF_ERR_NOMEM;
                break;
            }
            job->objects = grown;
            cap_objects += n_det;
        }
        for (size_t k = 0; k < n_det && st == PF_OK; k++) {
            double rigid = lc.has_frame ? rigidity(&lc, &dets[k].fit.affine) : NAN;
            if (!(rigid < options->min_rigidity))
                job->best = fmax(job->best, dets[k].objective);
            if (options->refine_radius > 0)
                refine_detection(gx, gy, options->refine_radius, d->shapes[s], &dets[k]);
            pf_object *o = &job->objects[job->n_objects++];
            to_object(&dets[k], d->shapes[s], scale, (double)job->cx, (double)job->cy, rigid, o);
            o->level_size = job->size;
        }
    }
    /* The caller gets every level's candidates, in image pixels. */
    for (size_t i = 0; i < n_cand; i++) {
        job->cand[i].x = level_to_image(job->cand[i].x, (double)job->cx, scale);
        job->cand[i].y = level_to_image(job->cand[i].y, (double)job->cy, scale);
    }
    job->n_cand = st == PF_OK ? n_cand : 0;
    if (!options->keep_heatmap) { /* not kept to the merge: the levels' memory stays one's */
        pf_image_free(job->heat);
        job->heat = NULL;
    } else if (st == PF_OK && part) {
        st = keep_window_cells(job);
    }
    pf_image_free(gx);
    pf_image_free(gy);
    free(dets);
    free(masks);
    job->timing.search_ms += pf__now_ms() - t2;
    job->st = st;
}

/* Threads take levels in order, coarsest first (their searches cost the most). */
typedef struct level_queue {
    const level_inputs *in;
    level_job *jobs;
    size_t n;
#ifndef PF_NO_THREADS
    atomic_size_t next;
#else
    size_t next;
#endif
} level_queue;

static int level_worker(void *arg)
{
    level_queue *q = arg;
    for (;;) {
#ifndef PF_NO_THREADS
        size_t i = atomic_fetch_add(&q->next, 1);
#else
        size_t i = q->next++;
#endif
        if (i >= q->n)
            return 0;
        run_level(q->in, &q->jobs[i]);
    }
}

/* Runs every job, on up to n_threads threads (the caller's among them); with fewer when the
 * system gives no more, or none where there are no threads (WebAssembly without them). */
static void run_levels(const level_inputs *in, level_job *jobs, size_t n, size_t n_threads)
{
    level_queue q;
    q.in = in;
    q.jobs = jobs;
    q.n = n;
#ifndef PF_NO_THREADS
    atomic_init(&q.next, 0);
    thrd_t extra[MAX_THREADS];
    size_t started = 0, want = n_threads > 1 && n > 1 ? (n_threads < n ? n_threads : n) - 1 : 0;
    while (started < want && thrd_create(&extra[started], level_worker, &q) == thrd_success)
        started++;
    level_worker(&q);
    for (size_t t = 0; t < started; t++)
        thrd_join(extra[t], NULL);
#else
    q.next = 0;
    (void)n_threads;
    level_worker(&q);
#endif
}

/* The options' window lies within the view (or there is none). */
static enum pf_status check_window(const pf_image_view *view, const pf_detect_options *o)
{
    if (o->roi_width == 0 && o->roi_height == 0)
        return PF_OK;
    if (o->roi_width == 0 || o->roi_height == 0 || o->roi_x >= view->width ||
        o->roi_y >= view->height || o->roi_width > view->width - o->roi_x ||
        o->roi_height > view->height - o->roi_y)
        return PF_ERR_ARG;
    return PF_OK;
}

/* One axis of a window on a level of n pixels, its ratio to the image s: the window's first
 * and last level pixels (false when it holds none), and the part computed: those and `reach`
 * more each side, from a multiple of the heatmap's step so that the part's cells are the
 * level's; cells[0..1] the window's cells in the part, the end excluded. */
static int window_axis(size_t from, size_t count, double s, size_t n, size_t reach, size_t step,
                       size_t *part0, size_t *part_n, size_t cells[2])
{
    double lo = ceil(((double)from + 0.5) * s - 0.5), hi = floor(((double)(from + count) - 0.5) * s - 0.5);
    if (lo < 0)
        lo = 0;
    if (hi > (double)n - 1)
        hi = (double)n - 1;
    if (hi < lo)
        return 0;
    size_t u0 = (size_t)lo, u1 = (size_t)hi;
    size_t p0 = u0 > reach ? u0 - reach : 0;
    p0 -= p0 % step;
    size_t p1 = u1 + 1 + reach < n ? u1 + 1 + reach : n;
    *part0 = p0;
    *part_n = p1 - p0;
    cells[0] = (u0 - p0 + step - 1) / step;
    cells[1] = (u1 - p0) / step + 1;
    return 1;
}

enum pf_status pf_detect_options_track(const pf_detector *d, const pf_object *previous,
                                       size_t width, size_t height, double margin,
                                       pf_detect_options *options)
{
    if (!d || !previous || !options)
        return PF_ERR_NULL;
    if (width == 0 || height == 0 || width > PF_IMAGE_MAX_SIDE || height > PF_IMAGE_MAX_SIDE)
        return PF_ERR_SIZE;
    if (!(margin > 0 && margin <= 1) || previous->n_points == 0 ||
        previous->n_points > PF_MAX_PARTS || !(previous->level_size > 0) ||
        !isfinite(previous->level_size))
        return PF_ERR_ARG;
    for (size_t j = 0; j < previous->n_points; j++)
        if (!(fabs(previous->points[j][0]) < 1e7 && fabs(previous->points[j][1]) < 1e7))
            return PF_ERR_ARG; /* NaN too */
    double box[4];
    object_box(previous, box);
    /* How far a point may have moved: a fraction of the frame, not of the object, since a
     * camera's or a hand's motion does not scale with the object's size. */
    const double shorter = (double)(width < height ? width : height);
    const double grow = margin * shorter;
    /* Whole pixels whose centres lie in the grown box, cut to the image. */
    const double x0 = fmax(0, ceil(box[0] - grow)), y0 = fmax(0, ceil(box[1] - grow));
    const double x1 = fmin((double)width - 1, floor(box[2] + grow));
    const double y1 = fmin((double)height - 1, floor(box[3] + grow));
    if (x1 < x0 || y1 < y0)
        return PF_ERR_ARG;
    /* The level it was found on, the very same: sizes make levels (pf_detect). */
    const double size = previous->level_size / shorter;
    if (!(size > 0) || size > 100)
        return PF_ERR_ARG;
    options->roi_x = (size_t)x0;
    options->roi_y = (size_t)y0;
    options->roi_width = (size_t)(x1 - x0) + 1;
    options->roi_height = (size_t)(y1 - y0) + 1;
    options->min_size = options->max_size = size;
    options->level = 0; /* that one level */
    /* Each point is looked for only near where it was (run_level: its masks, threshold and
     * rigidity bar), so the search sees few assignments and every candidate may seed one. */
    options->track_n_points = previous->n_points;
    memcpy(options->track_points, previous->points, previous->n_points * sizeof previous->points[0]);
    options->track_radius = grow;
    memcpy(options->track_model, previous->model, sizeof options->track_model);
    options->track_model[sizeof options->track_model - 1] = 0;
    /* A window holds the object and little else: 22 candidates, all of which may seed, found
     * about as many cubes as 38 in two thirds of the time (README, "Video"). */
    const size_t total = options->max_candidates + options->extra_candidates;
    options->max_candidates = total < TRACK_CANDIDATES ? total : TRACK_CANDIDATES;
    options->extra_candidates = 0;
    return PF_OK;
}

/* The pyramid's levels, from the largest objects' to the smallest's: start with *size 0; each
 * call moves *size on to the next level's object size (image pixels) and gives its pixel
 * size, *w x *h; false after the last. Sizes too small for a patch, or enlarged beyond what
 * adds detail, make no level; one too large ends the pyramid. */
static bool next_level(const pf_detector *d, const pf_detect_options *o, size_t width,
                       size_t height, double *size, size_t *w, size_t *h)
{
    const double shorter = (double)(width < height ? width : height);
    const size_t patch = (size_t)d->feature_params.patch_size;
    for (*size = *size > 0 ? *size / o->level_ratio : o->max_size * shorter;
         *size >= o->min_size * shorter * 0.999; *size /= o->level_ratio) {
        const double scale = d->train_size / *size;
        if (scale > MAX_UPSCALE)
            continue; /* enlarging further adds no detail, only cost */
        *w = (size_t)lround((double)width * scale);
        *h = (size_t)lround((double)height * scale);
        if (*w < patch || *h < patch)
            continue;
        return *w <= PF_IMAGE_MAX_SIDE && *h <= PF_IMAGE_MAX_SIDE; /* else every finer too */
    }
    return false;
}

size_t pf__pyramid_level_of(const pf_detector *d, const pf_detect_options *o, size_t width,
                            size_t height, double level_size)
{
    if (check_options(o) != PF_OK)
        return 0; /* (a level ratio of 1 would never end) pf_detect says what is wrong */
    size_t index = 0, w, h;
    for (double size = 0; next_level(d, o, width, height, &size, &w, &h);) {
        index++;
        if (fabs(size - level_size) <= 1e-9 * size)
            return index;
    }
    return 0;
}

enum pf_status pf_detect(const pf_detector *d, const pf_image_view *view,
                         const pf_detect_options *options, pf_detections **out)
{
    if (!out)
        return PF_ERR_NULL;
    *out = NULL;
    if (!d || !view)
        return PF_ERR_NULL;
    pf_detect_options defaults;
    enum pf_status st = options_or_defaults(&options, &defaults);
    if (st != PF_OK)
        return st;
    st = pf_image_view_check(view);
    if (st == PF_OK)
        st = check_window(view, options);
    if (st != PF_OK)
        return st;
    const double t_start = pf__now_ms();
    pf_detections *res = calloc(1, sizeof *res);
    if (!res)
        return PF_ERR_NOMEM;
    pf_image *gray = NULL;
    st = pf_intensity(view, &gray);
    res->timing.intensity_ms = pf__now_ms() - t_start;
    if (st != PF_OK) {
        free(res);
        return st;
    }
    /* The caller's threshold, else the bundle's, else (NAN) the search's default. */
    const double threshold = isnan(options->threshold) ? d->threshold : options->threshold;
    const size_t patch = (size_t)d->feature_params.patch_size;
    /* A window's patches see half a patch beyond it (and the gradient a pixel more). */
    const size_t reach = patch / 2 + 2;
    const int windowed = options->roi_width > 0;

    /* The levels, from the largest objects (smallest scale) to the smallest. */
    level_job *jobs = NULL;
    size_t n_jobs = 0, cap_jobs = 0;
    size_t w, h;
    for (double size = 0; st == PF_OK && next_level(d, options, gray->width, gray->height, &size, &w, &h);) {
        res->pyramid_levels++;
        if (options->level > 0 && res->pyramid_levels != options->level)
            continue;
        if (n_jobs == cap_jobs) {
            size_t cap = cap_jobs ? 2 * cap_jobs : 8;
            level_job *grown = realloc(jobs, cap * sizeof *grown);
            if (!grown) {
                st = PF_ERR_NOMEM;
                break;
            }
            jobs = grown;
            cap_jobs = cap;
        }
        level_job *job = &jobs[n_jobs];
        memset(job, 0, sizeof *job);
        job->w = w;
        job->h = h;
        job->scale = (double)w / (double)gray->width; /* the exact ratio, x and y alike to rounding */
        job->size = size;
        job->cw = w;
        job->ch = h;
        job->cells[2] = job->cells[3] = SIZE_MAX;
        if (windowed) {
            size_t cx[2], cy[2];
            if (!window_axis(options->roi_x, options->roi_width, job->scale, w, reach, options->step,
                             &job->cx, &job->cw, cx) ||
                !window_axis(options->roi_y, options->roi_height, job->scale, h, reach, options->step,
                             &job->cy, &job->ch, cy) ||
                job->cw < patch || job->ch < patch)
                continue; /* the window holds too little of this level */
            job->cells[0] = cx[0];
            job->cells[1] = cy[0];
            job->cells[2] = cx[1];
            job->cells[3] = cy[1];
            job->heat_x0 = job->cx / options->step + cx[0];
            job->heat_y0 = job->cy / options->step + cy[0];
        }
        n_jobs++;
    }
    if (st == PF_OK)
        run_levels(&(level_inputs){d, options, gray, threshold}, jobs, n_jobs, options->threads);
    pf_image_free(gray);

    /* Gathered in level order, as one thread would have: the first error, every candidate,
     * the objects, and the heatmap of the level with the best reportable object (else the
     * finest). */
    size_t n_objects = 0, n_cand = 0;
    for (size_t i = 0; i < n_jobs && st == PF_OK; i++) {
        st = jobs[i].st;
        n_objects += jobs[i].n_objects;
        n_cand += jobs[i].n_cand;
    }
    pf_object *objects = NULL;
    if (st == PF_OK) {
        objects = malloc((n_objects > 0 ? n_objects : 1) * sizeof *objects);
        res->candidates = n_cand > 0 ? malloc(n_cand * sizeof *res->candidates) : NULL;
        if (!objects || (n_cand > 0 && !res->candidates))
            st = PF_ERR_NOMEM;
    }
    double best_score = -INFINITY;
    n_objects = 0;
    for (size_t i = 0; i < n_jobs; i++) {
        level_job *job = &jobs[i];
        res->n_levels += (size_t)job->done;
        res->timing.features_ms += job->timing.features_ms;
        res->timing.svm_ms += job->timing.svm_ms;
        res->timing.candidates_ms += job->timing.candidates_ms;
        res->timing.search_ms += job->timing.search_ms;
        if (st == PF_OK) {
            if (job->n_cand > 0)
                memcpy(res->candidates + res->n_candidates, job->cand, job->n_cand * sizeof *job->cand);
            res->n_candidates += job->n_cand;
            if (job->n_objects > 0)
                memcpy(objects + n_objects, job->objects, job->n_objects * sizeof *job->objects);
            n_objects += job->n_objects;
            if (options->keep_heatmap && job->heat && (job->best > best_score || best_score == -INFINITY)) {
                if (job->best > best_score)
                    best_score = job->best;
                pf_image_free(res->heatmap);
                res->heatmap = job->heat;
                res->heatmap_scale = job->scale;
                res->heatmap_step = options->step;
                res->heatmap_x0 = job->heat_x0;
                res->heatmap_y0 = job->heat_y0;
                job->heat = NULL;
            }
        }
        pf_image_free(job->heat);
        free(job->cand);
        free(job->objects);
    }
    free(jobs);
    if (st != PF_OK) {
        free(objects);
        pf_detections_free(res);
        return st;
    }
    /* Merge the levels: best first, an object overlapping a better one is dropped. Objects
     * not rigid enough to report take part (their corners are best explained by no cube, on
     * any level) and are dropped after. */
    qsort(objects, n_objects, sizeof *objects, compare_objects);
    size_t kept = 0;
    for (size_t i = 0; i < n_objects; i++) {
        int dup = 0;
        for (size_t k = 0; k < kept && !dup; k++)
            dup = overlap(&objects[i], &objects[k]) > 0.3;
        if (!dup)
            objects[kept++] = objects[i];
    }
    size_t reported = 0;
    for (size_t i = 0; i < kept && reported < options->max_objects; i++)
        if (!(objects[i].rigidity < options->min_rigidity)) /* NAN: no test */
            objects[reported++] = objects[i];
    kept = reported;
    res->objects = objects;
    res->n_objects = kept;
    res->timing.total_ms = pf__now_ms() - t_start;
    *out = res;
    return PF_OK;
}
