/*
 * SVM models in libsvm's text format, and exact-mode inference.
 *
 * Exact mode must give libsvm's bits, so every kernel value is summed in libsvm's order with
 * the same double operations; what changes is how many are in flight. libsvm merges the
 * sparse index lists of the input and one SV at a time, a serial chain of adds. Here the
 * SVs also sit in a dense, zero-filled matrix, 16 SVs side by side, and each SIMD lane runs
 * one SV's chain. The zero fill changes no bit: for the RBF kernel an index only one side
 * has contributes v * v in libsvm and (v - 0)^2 or (0 - v)^2 here, the same value; an index
 * neither side has adds (0 - 0)^2 = +0, and adding +0 to a sum that is >= 0 changes nothing.
 * For x.s a missing side makes the product +-0, and the sum, which starts at +0 and can never
 * become -0 under round-to-nearest, is unchanged. Finite inputs are required for that
 * argument (inf * 0 is NaN), so non-finite inputs and very sparse models take the merge.
 */
#include <locale.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "svm.h"

static const char *const svm_type_names[] = {"c_svc", "nu_svc", "one_class", "epsilon_svr",
                                             "nu_svr"};
static const char *const kernel_names[] = {"linear", "polynomial", "rbf", "sigmoid",
                                           "precomputed"};

void *pf__aligned_alloc(size_t n, void **aligned)
{
    *aligned = NULL;
    if (n == 0 || n > SIZE_MAX - 64)
        return NULL;
    void *raw = malloc(n + 64);
    if (raw)
        *aligned = (void *)(((uintptr_t)raw + 63) & ~(uintptr_t)63);
    return raw;
}

static bool is_classifier(enum pf_svm_type type)
{
    return type == PF_SVM_C_SVC || type == PF_SVM_NU_SVC;
}

/* ---- numbers, whatever the C locale --------------------------------------------------------- */

/* The C library reads and writes the current locale's decimal point; model files use '.'. */
static const char *locale_point(void)
{
    const struct lconv *lc = localeconv();
    return lc && lc->decimal_point && lc->decimal_point[0] ? lc->decimal_point : ".";
}

#define MAX_NUMBER_TOKEN 64

/* A whole token as a finite double, read as strtod() reads it in the "C" locale (libsvm
 * reads with strtod / %lf in that locale, so the same text gives the same bits). */
static bool parse_double(const char *tok, size_t len, double *out)
{
    if (len == 0 || len > MAX_NUMBER_TOKEN)
        return false;
    const char *point = locale_point();
    const size_t point_len = strlen(point);
    char buf[MAX_NUMBER_TOKEN * 8 + 1];
    size_t n = 0;
    for (size_t i = 0; i < len; i++) {
        char c = tok[i];
        bool ok = (c >= '0' && c <= '9') || (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') ||
                  c == '+' || c == '-' || c == '.';
        if (!ok)
            return false; /* also what the locale might take as a decimal point */
        if (c == '.' && point_len <= 8) {
            memcpy(buf + n, point, point_len);
            n += point_len;
        } else
            buf[n++] = c;
    }
    buf[n] = '\0';
    char *end;
    double v = strtod(buf, &end);
    if (end != buf + n || !isfinite(v))
        return false;
    *out = v;
    return true;
}

/* A whole token as an int: optional sign, decimal digits. */
static bool parse_int(const char *tok, size_t len, int *out)
{
    size_t i = 0;
    bool negative = false;
    if (len > 0 && (tok[0] == '+' || tok[0] == '-')) {
        negative = tok[0] == '-';
        i = 1;
    }
    if (i == len)
        return false;
    long long v = 0;
    for (; i < len; i++) {
        if (tok[i] < '0' || tok[i] > '9')
            return false;
        v = v * 10 + (tok[i] - '0');
        if (v > (long long)INT32_MAX + 1)
            return false;
    }
    if (negative)
        v = -v;
    if (v > INT32_MAX || v < INT32_MIN)
        return false;
    *out = (int)v;
    return true;
}

/* ---- parsing ------------------------------------------------------------------------------ */

struct cursor {
    const char *p, *end;
};

static bool is_blank(char c)
{
    return c == ' ' || c == '\t' || c == '\r';
}

static bool is_space(char c)
{
    return is_blank(c) || c == '\n' || c == '\v' || c == '\f';
}

/* The next whitespace-separated token (the header is free-form, as fscanf reads it). */
static bool next_token(struct cursor *c, const char **tok, size_t *len)
{
    while (c->p < c->end && is_space(*c->p))
        c->p++;
    if (c->p == c->end)
        return false;
    *tok = c->p;
    while (c->p < c->end && !is_space(*c->p))
        c->p++;
    *len = (size_t)(c->p - *tok);
    return true;
}

static bool token_is(const char *tok, size_t len, const char *word)
{
    return strlen(word) == len && memcmp(tok, word, len) == 0;
}

/* n numbers cannot take fewer than 2 n - 1 bytes: refuse counts the text cannot hold before
 * allocating for them. */
static bool fits_remaining(const struct cursor *c, size_t n)
{
    return n <= (size_t)(c->end - c->p) / 2 + 1;
}

static enum pf_status read_doubles(struct cursor *c, size_t n, double **out)
{
    if (!fits_remaining(c, n))
        return PF_ERR_PARSE;
    double *v = pf__malloc(n ? n : 1, sizeof *v);
    if (!v)
        return PF_ERR_NOMEM;
    for (size_t i = 0; i < n; i++) {
        const char *tok;
        size_t len;
        if (!next_token(c, &tok, &len) || !parse_double(tok, len, &v[i])) {
            free(v);
            return PF_ERR_PARSE;
        }
    }
    *out = v;
    return PF_OK;
}

static enum pf_status read_ints(struct cursor *c, size_t n, int **out)
{
    if (!fits_remaining(c, n))
        return PF_ERR_PARSE;
    int *v = pf__malloc(n ? n : 1, sizeof *v);
    if (!v)
        return PF_ERR_NOMEM;
    for (size_t i = 0; i < n; i++) {
        const char *tok;
        size_t len;
        if (!next_token(c, &tok, &len) || !parse_int(tok, len, &v[i])) {
            free(v);
            return PF_ERR_PARSE;
        }
    }
    *out = v;
    return PF_OK;
}

enum header_key {
    KEY_SVM_TYPE, KEY_KERNEL, KEY_DEGREE, KEY_GAMMA, KEY_COEF0, KEY_NR_CLASS, KEY_TOTAL_SV,
    KEY_RHO, KEY_LABEL, KEY_PROB_A, KEY_PROB_B, KEY_MARKS, KEY_NR_SV, KEY_SV, KEY_COUNT
};
static const char *const header_keys[KEY_COUNT] = {
    "svm_type", "kernel_type", "degree", "gamma", "coef0", "nr_class", "total_sv",
    "rho", "label", "probA", "probB", "prob_density_marks", "nr_sv", "SV"};

static void free_contents(pf_svm_model *m)
{
    free(m->rho);
    free(m->label);
    free(m->nsv);
    free(m->prob_a);
    free(m->prob_b);
    free(m->marks);
    free(m->coef);
    free(m->sv_begin);
    free(m->nodes);
    free(m->class_start);
    free(m->dense_alloc);
    pf__svm_fast_free(m->fast);
}

static int table_index(const char *const *table, size_t count, const char *tok, size_t len)
{
    for (size_t i = 0; i < count; i++)
        if (token_is(tok, len, table[i]))
            return (int)i;
    return -1;
}

/* The header, up to and including the "SV" line. Keys may come in any order and at most
 * once; arrays sized by nr_class must follow it. */
static enum pf_status parse_header(struct cursor *c, pf_svm_model *m)
{
    bool seen[KEY_COUNT] = {false};
    for (;;) {
        const char *tok, *val;
        size_t len, vlen;
        if (!next_token(c, &tok, &len))
            return PF_ERR_PARSE; /* no SV section */
        int key = table_index(header_keys, KEY_COUNT, tok, len);
        if (key < 0 || seen[key])
            return PF_ERR_PARSE;
        seen[key] = true;
        if (key >= KEY_RHO && key <= KEY_NR_SV && key != KEY_MARKS && !seen[KEY_NR_CLASS])
            return PF_ERR_PARSE;
        enum pf_status status = PF_OK;
        int iv;
        switch ((enum header_key)key) {
        case KEY_SVM_TYPE:
        case KEY_KERNEL: {
            if (!next_token(c, &val, &vlen))
                return PF_ERR_PARSE;
            int i = key == KEY_SVM_TYPE ? table_index(svm_type_names, 5, val, vlen)
                                        : table_index(kernel_names, 5, val, vlen);
            if (i < 0)
                return PF_ERR_PARSE;
            if (key == KEY_SVM_TYPE)
                m->type = (enum pf_svm_type)i;
            else if (i == PF_SVM_PRECOMPUTED)
                return PF_ERR_UNSUPPORTED;
            else
                m->kernel = (enum pf_svm_kernel)i;
            break;
        }
        case KEY_DEGREE:
            if (!next_token(c, &val, &vlen) || !parse_int(val, vlen, &m->degree))
                return PF_ERR_PARSE;
            break;
        case KEY_GAMMA:
        case KEY_COEF0:
            if (!next_token(c, &val, &vlen) ||
                !parse_double(val, vlen, key == KEY_GAMMA ? &m->gamma : &m->coef0))
                return PF_ERR_PARSE;
            break;
        case KEY_NR_CLASS:
        case KEY_TOTAL_SV:
            if (!next_token(c, &val, &vlen) || !parse_int(val, vlen, &iv) ||
                iv < (key == KEY_NR_CLASS ? 1 : 0))
                return PF_ERR_PARSE;
            if (key == KEY_NR_CLASS) {
                m->nr_class = (size_t)iv;
                /* rho must list n_pairs numbers: refuse what the text cannot hold. */
                size_t twice_pairs;
                if (m->nr_class > (size_t)(c->end - c->p) + 2 ||
                    !pf__mul_size(m->nr_class, m->nr_class - 1, &twice_pairs))
                    return PF_ERR_PARSE;
                m->n_pairs = twice_pairs / 2;
            } else
                m->l = (size_t)iv;
            break;
        case KEY_RHO: status = read_doubles(c, m->n_pairs, &m->rho); break;
        case KEY_PROB_A: status = read_doubles(c, m->n_pairs, &m->prob_a); break;
        case KEY_PROB_B: status = read_doubles(c, m->n_pairs, &m->prob_b); break;
        case KEY_MARKS: status = read_doubles(c, PF__SVM_MARKS, &m->marks); break;
        case KEY_LABEL: status = read_ints(c, m->nr_class, &m->label); break;
        case KEY_NR_SV: status = read_ints(c, m->nr_class, &m->nsv); break;
        case KEY_SV:
            /* The rest of the "SV" line must be empty. */
            while (c->p < c->end && is_blank(*c->p))
                c->p++;
            if (c->p < c->end && *c->p != '\n')
                return PF_ERR_PARSE;
            if (c->p < c->end)
                c->p++;
            break;
        case KEY_COUNT: break;
        }
        if (status != PF_OK)
            return status;
        if (key == KEY_SV)
            break;
    }
    if (!seen[KEY_SVM_TYPE] || !seen[KEY_KERNEL] || !seen[KEY_NR_CLASS] || !seen[KEY_TOTAL_SV] ||
        !seen[KEY_RHO])
        return PF_ERR_PARSE;
    if (is_classifier(m->type)) {
        if (!m->label || !m->nsv)
            return PF_ERR_PARSE;
    } else if (m->nr_class != 2)
        return PF_ERR_PARSE;
    if (m->nsv) {
        size_t total = 0;
        for (size_t i = 0; i < m->nr_class; i++) {
            if (m->nsv[i] < 0 || (size_t)m->nsv[i] > m->l - total)
                return PF_ERR_PARSE;
            total += (size_t)m->nsv[i];
        }
        if (total != m->l)
            return PF_ERR_PARSE;
    }
    const bool needs_gamma = m->kernel != PF_SVM_LINEAR;
    const bool needs_coef0 = m->kernel == PF_SVM_POLY || m->kernel == PF_SVM_SIGMOID;
    if ((needs_gamma && !seen[KEY_GAMMA]) || (needs_coef0 && !seen[KEY_COEF0]) ||
        (m->kernel == PF_SVM_POLY && !seen[KEY_DEGREE]))
        return PF_ERR_PARSE;
    return PF_OK;
}

/* One "index:value" token: index decimal digits, >= 0. */
static bool parse_feature(const char *tok, size_t len, pf_svm_node *node)
{
    const char *colon = memchr(tok, ':', len);
    if (!colon || colon == tok)
        return false;
    const size_t ilen = (size_t)(colon - tok);
    if (tok[0] < '0' || tok[0] > '9' || !parse_int(tok, ilen, &node->index) || node->index < 0)
        return false;
    return parse_double(colon + 1, len - ilen - 1, &node->value);
}

/* The SV section: l lines of nr_class - 1 coefficients then strictly increasing
 * index:value features; nothing but whitespace after them. */
static enum pf_status parse_svs(struct cursor *c, pf_svm_model *m)
{
    const size_t l = m->l, rows = m->nr_class - 1;
    size_t n_coef, colons = 0;
    if (l > (size_t)(c->end - c->p) + 1 || !pf__mul_size(rows, l, &n_coef) ||
        !fits_remaining(c, n_coef))
        return PF_ERR_PARSE;
    for (const char *q = c->p; q < c->end; q++)
        colons += *q == ':';
    m->coef = pf__malloc(n_coef ? n_coef : 1, sizeof *m->coef);
    m->sv_begin = pf__malloc(l + 1, sizeof *m->sv_begin);
    m->nodes = pf__malloc(colons ? colons : 1, sizeof *m->nodes);
    if (!m->coef || !m->sv_begin || !m->nodes)
        return PF_ERR_NOMEM;
    size_t n_nodes = 0;
    for (size_t i = 0; i < l; i++) {
        if (c->p == c->end)
            return PF_ERR_PARSE; /* truncated */
        const char *eol = memchr(c->p, '\n', (size_t)(c->end - c->p));
        struct cursor line = {c->p, eol ? eol : c->end};
        c->p = eol ? eol + 1 : c->end;
        m->sv_begin[i] = n_nodes;
        size_t field = 0;
        int previous = -1;
        for (;;) {
            while (line.p < line.end && is_blank(*line.p))
                line.p++;
            if (line.p == line.end)
                break;
            const char *tok = line.p;
            while (line.p < line.end && !is_blank(*line.p))
                line.p++;
            const size_t len = (size_t)(line.p - tok);
            if (field < rows) {
                if (!parse_double(tok, len, &m->coef[field * l + i]))
                    return PF_ERR_PARSE;
            } else {
                pf_svm_node *node = &m->nodes[n_nodes];
                if (n_nodes == colons || !parse_feature(tok, len, node) || node->index <= previous)
                    return PF_ERR_PARSE;
                previous = node->index;
                n_nodes++;
            }
            field++;
        }
        if (field < rows)
            return PF_ERR_PARSE;
    }
    m->sv_begin[l] = n_nodes;
    for (; c->p < c->end; c->p++)
        if (!is_space(*c->p))
            return PF_ERR_PARSE;
    return PF_OK;
}

/* What prediction needs beyond the file's contents: class offsets and the dense copy. */
static enum pf_status prepare(pf_svm_model *m)
{
    const size_t l = m->l, n_nodes = m->sv_begin[l];
    if (m->nsv) {
        m->class_start = pf__malloc(m->nr_class + 1, sizeof *m->class_start);
        if (!m->class_start)
            return PF_ERR_NOMEM;
        m->class_start[0] = 0;
        for (size_t c = 0; c < m->nr_class; c++)
            m->class_start[c + 1] = m->class_start[c] + (size_t)m->nsv[c];
    }
    for (size_t k = 0; k < n_nodes; k++) {
        if (m->nodes[k].index > m->max_index)
            m->max_index = m->nodes[k].index;
        if (m->nodes[k].index == 0)
            m->has_index0 = true;
    }
    m->base = m->has_index0 ? 0 : 1;
    m->width = (size_t)m->max_index + 1 - (size_t)m->base;
    m->n_blocks = (l + PF__SVM_BLOCK - 1) / PF__SVM_BLOCK;
    /* Dense only where it is not much bigger than the sparse form: the merge is as exact,
     * and a hostile file must not make the loader allocate far more than its own size. */
    size_t cells;
    m->use_dense = pf__mul3_size(m->n_blocks * PF__SVM_BLOCK, m->width, 1, &cells) &&
                   cells / 8 <= n_nodes + 8192;
    if (m->use_dense) {
        size_t bytes;
        if (!pf__mul_size(cells ? cells : 1, sizeof(double), &bytes))
            return PF_ERR_NOMEM;
        m->dense_alloc = pf__aligned_alloc(bytes, (void **)&m->dense);
        if (!m->dense_alloc)
            return PF_ERR_NOMEM;
        memset(m->dense, 0, bytes);
        for (size_t i = 0; i < l; i++) {
            double *column0 = m->dense + (i / PF__SVM_BLOCK) * m->width * PF__SVM_BLOCK +
                              i % PF__SVM_BLOCK;
            for (size_t k = m->sv_begin[i]; k < m->sv_begin[i + 1]; k++)
                column0[(size_t)(m->nodes[k].index - m->base) * PF__SVM_BLOCK] = m->nodes[k].value;
        }
    }
    return pf__svm_fast_new(m, &m->fast);
}

enum pf_status pf_svm_load_buffer(const void *data, size_t size, pf_svm_model **out)
{
    if (!out)
        return PF_ERR_NULL;
    *out = NULL;
    if (!data)
        return PF_ERR_NULL;
    if (size == 0)
        return PF_ERR_PARSE;
    pf_svm_model *m = calloc(1, sizeof *m);
    if (!m)
        return PF_ERR_NOMEM;
    struct cursor c = {(const char *)data, (const char *)data + size};
    enum pf_status status = parse_header(&c, m);
    if (status == PF_OK)
        status = parse_svs(&c, m);
    if (status == PF_OK)
        status = prepare(m);
    if (status != PF_OK) {
        free_contents(m);
        free(m);
        return status;
    }
    *out = m;
    return PF_OK;
}

enum pf_status pf_svm_load_file(const char *path, pf_svm_model **out)
{
    if (!out)
        return PF_ERR_NULL;
    *out = NULL;
    if (!path)
        return PF_ERR_NULL;
    char *buf;
    size_t len;
    enum pf_status status = pf__read_file(path, SIZE_MAX / 2, &buf, &len);
    if (status != PF_OK)
        return status;
    status = pf_svm_load_buffer(buf, len, out);
    free(buf);
    return status;
}

void pf_svm_free(pf_svm_model *model)
{
    if (!model)
        return;
    free_contents(model);
    free(model);
}

enum pf_status pf_svm_get_info(const pf_svm_model *m, pf_svm_info *out)
{
    if (!m || !out)
        return PF_ERR_NULL;
    pf_svm_info info;
    memset(&info, 0, sizeof info);
    info.svm_type = m->type;
    info.kernel = m->kernel;
    info.degree = m->degree;
    info.gamma = m->gamma;
    info.coef0 = m->coef0;
    info.nr_class = m->nr_class;
    info.n_sv = m->l;
    info.n_decision_values = is_classifier(m->type) ? m->n_pairs : 1;
    info.dim = (size_t)m->max_index;
    info.labels = m->label;
    info.sv_per_class = m->nsv;
    info.has_probability = (is_classifier(m->type) && m->prob_a && m->prob_b) ||
                           (m->type == PF_SVM_ONE_CLASS && m->marks);
    info.has_svr_sigma = !is_classifier(m->type) && m->type != PF_SVM_ONE_CLASS && m->prob_a;
    info.svr_sigma = info.has_svr_sigma ? m->prob_a[0] : 0.0;
    info.fast_available = m->fast != NULL;
    *out = info;
    return PF_OK;
}

/* ---- saving ------------------------------------------------------------------------------- */

/* Counts when buf is NULL, so one routine both sizes and writes the text. */
struct writer {
    char *buf;
    size_t len;
};

static void put(struct writer *w, const char *s, size_t n)
{
    if (w->buf)
        memcpy(w->buf + w->len, s, n);
    w->len += n;
}

static void put_str(struct writer *w, const char *s)
{
    put(w, s, strlen(s));
}

/* printf with the locale's decimal point turned back into '.'. */
static void put_number(struct writer *w, const char *format, double v)
{
    char buf[96], fixed[96];
    int n = snprintf(buf, sizeof buf, format, v);
    if (n < 0 || (size_t)n >= sizeof buf)
        n = 0;
    const char *point = locale_point();
    const size_t point_len = strlen(point);
    size_t k = 0;
    for (int i = 0; i < n;) {
        if (point_len && strncmp(buf + i, point, point_len) == 0) {
            fixed[k++] = '.';
            i += (int)point_len;
        } else
            fixed[k++] = buf[i++];
    }
    put(w, fixed, k);
}

static void put_int(struct writer *w, const char *format, int v)
{
    char buf[32];
    int n = snprintf(buf, sizeof buf, format, v);
    if (n > 0 && (size_t)n < sizeof buf)
        put(w, buf, (size_t)n);
}

static void put_doubles(struct writer *w, const char *key, const double *v, size_t n)
{
    put_str(w, key);
    for (size_t i = 0; i < n; i++)
        put_number(w, " %.17g", v[i]);
    put_str(w, "\n");
}

static void put_ints(struct writer *w, const char *key, const int *v, size_t n)
{
    put_str(w, key);
    for (size_t i = 0; i < n; i++)
        put_int(w, " %d", v[i]);
    put_str(w, "\n");
}

/* The text svm_save_model() writes, line for line. */
static void write_model(const pf_svm_model *m, struct writer *w)
{
    put_str(w, "svm_type ");
    put_str(w, svm_type_names[m->type]);
    put_str(w, "\nkernel_type ");
    put_str(w, kernel_names[m->kernel]);
    put_str(w, "\n");
    if (m->kernel == PF_SVM_POLY)
        put_int(w, "degree %d\n", m->degree);
    if (m->kernel != PF_SVM_LINEAR)
        put_number(w, "gamma %.17g\n", m->gamma);
    if (m->kernel == PF_SVM_POLY || m->kernel == PF_SVM_SIGMOID)
        put_number(w, "coef0 %.17g\n", m->coef0);
    put_int(w, "nr_class %d\n", (int)m->nr_class);
    put_int(w, "total_sv %d\n", (int)m->l);
    put_doubles(w, "rho", m->rho, m->n_pairs);
    if (m->label)
        put_ints(w, "label", m->label, m->nr_class);
    if (m->prob_a)
        put_doubles(w, "probA", m->prob_a, m->n_pairs);
    if (m->prob_b)
        put_doubles(w, "probB", m->prob_b, m->n_pairs);
    if (m->marks)
        put_doubles(w, "prob_density_marks", m->marks, PF__SVM_MARKS);
    if (m->nsv)
        put_ints(w, "nr_sv", m->nsv, m->nr_class);
    put_str(w, "SV\n");
    for (size_t i = 0; i < m->l; i++) {
        for (size_t r = 0; r + 1 < m->nr_class; r++)
            put_number(w, "%.17g ", m->coef[r * m->l + i]);
        for (size_t k = m->sv_begin[i]; k < m->sv_begin[i + 1]; k++) {
            put_int(w, "%d:", m->nodes[k].index);
            put_number(w, "%.8g ", m->nodes[k].value);
        }
        put_str(w, "\n");
    }
}

enum pf_status pf_svm_save_size(const pf_svm_model *model, size_t *size)
{
    if (!model || !size)
        return PF_ERR_NULL;
    struct writer w = {NULL, 0};
    write_model(model, &w);
    *size = w.len;
    return PF_OK;
}

enum pf_status pf_svm_save_buffer(const pf_svm_model *model, void *buffer, size_t capacity,
                                  size_t *written)
{
    if (!model || !buffer || !written)
        return PF_ERR_NULL;
    size_t need;
    pf_svm_save_size(model, &need);
    if (capacity < need)
        return PF_ERR_SIZE;
    struct writer w = {buffer, 0};
    write_model(model, &w);
    *written = w.len;
    return PF_OK;
}

enum pf_status pf_svm_save_file(const pf_svm_model *model, const char *path)
{
    if (!model || !path)
        return PF_ERR_NULL;
    size_t need;
    pf_svm_save_size(model, &need);
    char *text = malloc(need ? need : 1);
    if (!text)
        return PF_ERR_NOMEM;
    struct writer w = {text, 0};
    write_model(model, &w);
    enum pf_status status = pf__write_file(path, text, need);
    free(text);
    return status;
}

/* ---- exact mode: kernel values ------------------------------------------------------------ */

/* libsvm's integer power by squaring, the same multiplications in the same order. */
static double powi(double base, int times)
{
    double tmp = base, ret = 1.0;
    for (int t = times; t > 0; t /= 2) {
        if (t % 2 == 1)
            ret *= tmp;
        tmp = tmp * tmp;
    }
    return ret;
}

/* The kernel from libsvm's inner sum: |x - s|^2 for RBF, x.s otherwise. */
static double finish_kernel(const pf_svm_model *m, double sum)
{
    switch (m->kernel) {
    case PF_SVM_RBF: return exp(-m->gamma * sum);
    case PF_SVM_POLY: return powi(m->gamma * sum + m->coef0, m->degree);
    case PF_SVM_SIGMOID: return tanh(m->gamma * sum + m->coef0);
    default: return sum;
    }
}

/* libsvm's dot over two sorted sparse lists: products only where both have the index. */
static double sparse_dot(const pf_svm_node *x, size_t nx, const pf_svm_node *y, size_t ny)
{
    double sum = 0;
    size_t i = 0, j = 0;
    while (i < nx && j < ny) {
        if (x[i].index == y[j].index)
            sum += x[i].value * y[j].value, i++, j++;
        else if (x[i].index > y[j].index)
            j++;
        else
            i++;
    }
    return sum;
}

/* libsvm's |x - y|^2 over two sorted sparse lists, in the merge order. */
static double sparse_distance2(const pf_svm_node *x, size_t nx, const pf_svm_node *y, size_t ny)
{
    double sum = 0;
    size_t i = 0, j = 0;
    while (i < nx && j < ny) {
        if (x[i].index == y[j].index) {
            double d = x[i].value - y[j].value;
            sum += d * d;
            i++, j++;
        } else if (x[i].index > y[j].index) {
            sum += y[j].value * y[j].value;
            j++;
        } else {
            sum += x[i].value * x[i].value;
            i++;
        }
    }
    for (; i < nx; i++)
        sum += x[i].value * x[i].value;
    for (; j < ny; j++)
        sum += y[j].value * y[j].value;
    return sum;
}

static void merge_kernels(const pf_svm_model *m, const pf_svm_node *x, size_t n, double *kvalue)
{
    for (size_t i = 0; i < m->l; i++) {
        const pf_svm_node *sv = m->nodes + m->sv_begin[i];
        const size_t ns = m->sv_begin[i + 1] - m->sv_begin[i];
        double sum = m->kernel == PF_SVM_RBF ? sparse_distance2(x, n, sv, ns)
                                             : sparse_dot(x, n, sv, ns);
        kvalue[i] = finish_kernel(m, sum);
    }
}

typedef double v4d __attribute__((vector_size(4 * sizeof(double))));
typedef double v4d_unaligned __attribute__((vector_size(4 * sizeof(double)), aligned(8), may_alias));
#define LOAD4D(p) (*(const v4d_unaligned *)(p))

/* Sums of one block of 16 SVs against one input, four 4-lane chains: the RBF chain starts at
 * the input's head (its own terms before the first column), adds (x_c - s_c)^2 column by
 * column, then its tail terms t_k = x_k^2 of features past the last column; other kernels add
 * x_c s_c. Each lane does exactly the operations libsvm does for its SV, in the same order. */
#define BLOCK_CHAINS(x, a0, a1, a2, a3)                                                         \
    do {                                                                                       \
        const v4d xc = {(x)[c], (x)[c], (x)[c], (x)[c]};                                       \
        if (rbf) {                                                                             \
            const v4d d0 = xc - s0, d1 = xc - s1, d2 = xc - s2, d3 = xc - s3;                  \
            a0 += d0 * d0;                                                                     \
            a1 += d1 * d1;                                                                     \
            a2 += d2 * d2;                                                                     \
            a3 += d3 * d3;                                                                     \
        } else {                                                                               \
            a0 += xc * s0;                                                                     \
            a1 += xc * s1;                                                                     \
            a2 += xc * s2;                                                                     \
            a3 += xc * s3;                                                                     \
        }                                                                                      \
    } while (0)

#define BLOCK_TAIL(g, a0, a1, a2, a3)                                                           \
    do {                                                                                       \
        for (size_t k = 0; rbf && k < n_tail; k++) {                                           \
            const double tk = tails[(g) * n_tail + k];                                         \
            const v4d t = {tk, tk, tk, tk};                                                    \
            a0 += t;                                                                           \
            a1 += t;                                                                           \
            a2 += t;                                                                           \
            a3 += t;                                                                           \
        }                                                                                      \
        double *out = sums + (g) * n_sums + b * PF__SVM_BLOCK;                                 \
        memcpy(out, &a0, sizeof a0);                                                           \
        memcpy(out + 4, &a1, sizeof a1);                                                       \
        memcpy(out + 8, &a2, sizeof a2);                                                       \
        memcpy(out + 12, &a3, sizeof a3);                                                      \
    } while (0)

/* Inner sums of every SV block against `count` dense inputs (width columns each); a block
 * stays in cache while every input uses it, and two inputs at a time share each load of it.
 * sums[g * n_blocks * 16 + i] receives SV i's sum for input g. */
PF__CLONES static void dense_sums(const double *dense, size_t n_blocks, size_t width,
                                  const double *columns, size_t count, bool rbf,
                                  const double *heads, const double *tails, size_t n_tail,
                                  double *sums)
{
    const size_t n_sums = n_blocks * PF__SVM_BLOCK;
    for (size_t b = 0; b < n_blocks; b++) {
        const double *block = dense + b * width * PF__SVM_BLOCK;
        size_t g = 0;
        for (; g + 2 <= count; g += 2) {
            const double *x = columns + g * width, *y = x + width;
            const double hx = rbf ? heads[g] : 0.0, hy = rbf ? heads[g + 1] : 0.0;
            v4d a0 = {hx, hx, hx, hx}, a1 = a0, a2 = a0, a3 = a0;
            v4d b0 = {hy, hy, hy, hy}, b1 = b0, b2 = b0, b3 = b0;
            const double *s = block;
            for (size_t c = 0; c < width; c++, s += PF__SVM_BLOCK) {
                const v4d s0 = LOAD4D(s), s1 = LOAD4D(s + 4), s2 = LOAD4D(s + 8), s3 = LOAD4D(s + 12);
                BLOCK_CHAINS(x, a0, a1, a2, a3);
                BLOCK_CHAINS(y, b0, b1, b2, b3);
            }
            BLOCK_TAIL(g, a0, a1, a2, a3);
            BLOCK_TAIL(g + 1, b0, b1, b2, b3);
        }
        if (g < count) {
            const double *x = columns + g * width;
            const double hx = rbf ? heads[g] : 0.0;
            v4d a0 = {hx, hx, hx, hx}, a1 = a0, a2 = a0, a3 = a0;
            const double *s = block;
            for (size_t c = 0; c < width; c++, s += PF__SVM_BLOCK) {
                const v4d s0 = LOAD4D(s), s1 = LOAD4D(s + 4), s2 = LOAD4D(s + 8), s3 = LOAD4D(s + 12);
                BLOCK_CHAINS(x, a0, a1, a2, a3);
            }
            BLOCK_TAIL(g, a0, a1, a2, a3);
        }
    }
}

/* An input as the library sees it: sparse nodes, or dense values (feature j + 1 = x[j]). */
struct input {
    const pf_svm_node *nodes;
    size_t n;
    const double *dense;
};

static enum pf_status check_input(const struct input *in, bool *finite)
{
    *finite = true;
    if (in->nodes) {
        int previous = -1;
        for (size_t k = 0; k < in->n; k++) {
            if (in->nodes[k].index <= previous)
                return PF_ERR_ARG;
            previous = in->nodes[k].index;
            if (!isfinite(in->nodes[k].value))
                *finite = false;
        }
    } else
        for (size_t k = 0; k < in->n; k++)
            if (!isfinite(in->dense[k]))
                return PF_ERR_ARG;
    return PF_OK;
}

/* Per-call memory: kernel values, the dense input, its tail, nodes for a dense input the
 * merge needs, decision values, votes and the coupling's matrices. */
struct workspace {
    double *kvalue, *column, *tail, *dec, *pairwise, *q, *qp, *prob;
    pf_svm_node *nodes;
    size_t *votes;
    void *block;
};

static enum pf_status workspace_new(const pf_svm_model *m, size_t n_input, bool probability,
                                    struct workspace *w)
{
    memset(w, 0, sizeof *w);
    const size_t k = m->nr_class;
    size_t kk = 0;
    if (probability && !pf__mul_size(k, k, &kk))
        return PF_ERR_NOMEM;
    const size_t n_sums = m->n_blocks * PF__SVM_BLOCK;
    /* doubles: kvalue, column, tail, dec, pairwise, q, qp, prob */
    /* only the dense path needs the input as columns: a sparse model's width can be INT_MAX */
    size_t counts[8] = {n_sums > m->l ? n_sums : m->l, m->use_dense ? m->width : 0, n_input,
                        m->n_pairs + 1,
                        kk, kk, probability ? k : 0, probability ? k : 0};
    size_t total = 0;
    for (int i = 0; i < 8; i++) {
        if (counts[i] > SIZE_MAX / 64 - total)
            return PF_ERR_NOMEM;
        total += counts[i];
    }
    size_t bytes, node_bytes, vote_bytes;
    if (!pf__mul_size(total, sizeof(double), &bytes) ||
        !pf__mul_size(n_input, sizeof(pf_svm_node), &node_bytes) ||
        !pf__mul_size(k, sizeof(size_t), &vote_bytes) || node_bytes > SIZE_MAX / 4 - bytes ||
        vote_bytes > SIZE_MAX / 4 - bytes - node_bytes)
        return PF_ERR_NOMEM;
    char *block = malloc(bytes + node_bytes + vote_bytes + 1);
    if (!block)
        return PF_ERR_NOMEM;
    double *p = (double *)(void *)block;
    double **slots[8] = {&w->kvalue, &w->column, &w->tail, &w->dec,
                         &w->pairwise, &w->q, &w->qp, &w->prob};
    for (int i = 0; i < 8; i++) {
        *slots[i] = p;
        p += counts[i];
    }
    w->nodes = (pf_svm_node *)(void *)(block + bytes);
    w->votes = (size_t *)(void *)(block + bytes + node_bytes);
    w->block = block;
    return PF_OK;
}

/* Every SV's kernel value with the input, as libsvm's Kernel::k_function gives it. */
static void kernel_values(const pf_svm_model *m, const struct input *in, bool finite,
                          struct workspace *w)
{
    if (m->use_dense && finite) {
        memset(w->column, 0, m->width * sizeof(double));
        double head = 0.0;
        size_t n_tail = 0;
        for (size_t k = 0; k < in->n; k++) {
            const long index = in->nodes ? in->nodes[k].index : (long)k + 1;
            const double v = in->nodes ? in->nodes[k].value : in->dense[k];
            if (index < m->base)
                head += v * v; /* only feature 0, when no SV has it */
            else if (index > m->max_index)
                w->tail[n_tail++] = v * v;
            else
                w->column[index - m->base] = v;
        }
        if (m->n_blocks)
            dense_sums(m->dense, m->n_blocks, m->width, w->column, 1, m->kernel == PF_SVM_RBF,
                       &head, w->tail, n_tail, w->kvalue);
        for (size_t i = 0; i < m->l; i++)
            w->kvalue[i] = finish_kernel(m, w->kvalue[i]);
        return;
    }
    const pf_svm_node *x = in->nodes;
    size_t n = in->n;
    if (!x) {
        /* Finite dense values as nodes; zeros can be left out without changing a bit. */
        n = 0;
        for (size_t k = 0; k < in->n; k++)
            if (in->dense[k] != 0.0) {
                w->nodes[n].index = (int)(k + 1);
                w->nodes[n++].value = in->dense[k];
            }
        x = w->nodes;
    }
    merge_kernels(m, x, n, w->kvalue);
}

/* ---- exact mode: decisions and probabilities ---------------------------------------------- */

/* svm_predict_values() from the kernel values: dec[] and the label. */
static double decide(const pf_svm_model *m, const double *kvalue, double *dec, size_t *votes)
{
    const size_t l = m->l;
    if (!is_classifier(m->type)) {
        double sum = 0;
        for (size_t i = 0; i < l; i++)
            sum += m->coef[i] * kvalue[i];
        sum -= m->rho[0];
        dec[0] = sum;
        if (m->type == PF_SVM_ONE_CLASS)
            return sum > 0 ? 1 : -1;
        return sum;
    }
    const size_t k = m->nr_class;
    memset(votes, 0, k * sizeof *votes);
    size_t p = 0;
    for (size_t i = 0; i < k; i++)
        for (size_t j = i + 1; j < k; j++, p++) {
            double sum = 0;
            const double *coef1 = m->coef + (j - 1) * l, *coef2 = m->coef + i * l;
            for (size_t s = m->class_start[i]; s < m->class_start[i + 1]; s++)
                sum += coef1[s] * kvalue[s];
            for (size_t s = m->class_start[j]; s < m->class_start[j + 1]; s++)
                sum += coef2[s] * kvalue[s];
            sum -= m->rho[p];
            dec[p] = sum;
            if (dec[p] > 0)
                ++votes[i];
            else
                ++votes[j];
        }
    size_t best = 0;
    for (size_t i = 1; i < k; i++)
        if (votes[i] > votes[best])
            best = i;
    return m->label[best];
}

/* Platt's sigmoid, written as libsvm does to avoid cancellation in 1 - p. */
static double sigmoid_predict(double dec, double a, double b)
{
    double f = dec * a + b;
    if (f >= 0)
        return exp(-f) / (1.0 + exp(-f));
    return 1.0 / (1 + exp(f));
}

/* Pairwise coupling, method 2 of Wu, Lin and Weng, with libsvm's iteration and stopping
 * rule: r is k x k pairwise probabilities, p receives k probabilities. */
static void couple(size_t k, const double *r, double *p, double *q, double *qp)
{
    const size_t max_iter = k > 100 ? k : 100;
    const double eps = 0.005 / (double)k;
    for (size_t t = 0; t < k; t++) {
        p[t] = 1.0 / (double)k;
        q[t * k + t] = 0;
        for (size_t j = 0; j < t; j++) {
            q[t * k + t] += r[j * k + t] * r[j * k + t];
            q[t * k + j] = q[j * k + t];
        }
        for (size_t j = t + 1; j < k; j++) {
            q[t * k + t] += r[j * k + t] * r[j * k + t];
            q[t * k + j] = -r[j * k + t] * r[t * k + j];
        }
    }
    for (size_t iter = 0; iter < max_iter; iter++) {
        double pqp = 0;
        for (size_t t = 0; t < k; t++) {
            qp[t] = 0;
            for (size_t j = 0; j < k; j++)
                qp[t] += q[t * k + j] * p[j];
            pqp += p[t] * qp[t];
        }
        double max_error = 0;
        for (size_t t = 0; t < k; t++) {
            double error = fabs(qp[t] - pqp);
            if (error > max_error)
                max_error = error;
        }
        if (max_error < eps)
            break;
        for (size_t t = 0; t < k; t++) {
            double diff = (-qp[t] + pqp) / q[t * k + t];
            p[t] += diff;
            pqp = (pqp + diff * (diff * q[t * k + t] + 2 * qp[t])) / (1 + diff) / (1 + diff);
            for (size_t j = 0; j < k; j++) {
                qp[j] = (qp[j] + diff * q[t * k + j]) / (1 + diff);
                p[j] /= (1 + diff);
            }
        }
    }
}

/* svm_predict_probability() for C/nu-SVC; returns the label of the most probable class. */
static double classify_probability(const pf_svm_model *m, const double *dec, struct workspace *w)
{
    const size_t k = m->nr_class;
    const double min_prob = 1e-7;
    double *r = w->pairwise;
    size_t p = 0;
    for (size_t i = 0; i < k; i++)
        for (size_t j = i + 1; j < k; j++, p++) {
            double s = sigmoid_predict(dec[p], m->prob_a[p], m->prob_b[p]);
            s = s > min_prob ? s : min_prob; /* libsvm's max() then min(), NaN and all */
            s = s < 1 - min_prob ? s : 1 - min_prob;
            r[i * k + j] = s;
            r[j * k + i] = 1 - s;
        }
    if (k == 2) {
        w->prob[0] = r[0 * k + 1];
        w->prob[1] = r[1 * k + 0];
    } else
        couple(k, r, w->prob, w->q, w->qp);
    size_t best = 0;
    for (size_t i = 1; i < k; i++)
        if (w->prob[i] > w->prob[best])
            best = i;
    return m->label[best];
}

/* libsvm 3.37's one-class probability: the density mark bracket the decision value falls in. */
static double one_class_probability(const pf_svm_model *m, double dec)
{
    const double *marks = m->marks;
    if (dec < marks[0])
        return 0.001;
    if (dec > marks[PF__SVM_MARKS - 1])
        return 0.999;
    for (int i = 1; i < PF__SVM_MARKS; i++)
        if (dec < marks[i])
            return (double)i / PF__SVM_MARKS;
    return 0.0;
}

enum predict_kind { PREDICT_VALUES, PREDICT_PROBABILITY };

static enum pf_status predict(const pf_svm_model *m, const struct input *in, double *dec,
                              size_t dec_len, double *prob, size_t prob_len, double *label,
                              enum predict_kind kind)
{
    if (!m || (in->n && !in->nodes && !in->dense))
        return PF_ERR_NULL;
    const size_t n_dec = is_classifier(m->type) ? m->n_pairs : 1;
    size_t n_prob = 0;
    if (kind == PREDICT_PROBABILITY) {
        if (is_classifier(m->type) && m->prob_a && m->prob_b)
            n_prob = m->nr_class;
        else if (m->type == PF_SVM_ONE_CLASS && m->marks)
            n_prob = 2;
        else
            return PF_ERR_UNSUPPORTED;
        if (!prob)
            return PF_ERR_NULL;
        if (prob_len < n_prob)
            return PF_ERR_SIZE;
    }
    if (dec && dec_len < n_dec)
        return PF_ERR_SIZE;
    bool finite;
    enum pf_status status = check_input(in, &finite);
    if (status != PF_OK)
        return status;
    struct workspace w;
    status = workspace_new(m, in->n, kind == PREDICT_PROBABILITY, &w);
    if (status != PF_OK)
        return status;
    kernel_values(m, in, finite, &w);
    double result = decide(m, w.kvalue, w.dec, w.votes);
    if (kind == PREDICT_PROBABILITY) {
        if (is_classifier(m->type))
            result = classify_probability(m, w.dec, &w);
        else {
            w.prob[0] = one_class_probability(m, w.dec[0]);
            w.prob[1] = 1 - w.prob[0];
        }
        memcpy(prob, w.prob, n_prob * sizeof *prob);
    }
    if (dec)
        memcpy(dec, w.dec, n_dec * sizeof *dec);
    if (label)
        *label = result;
    free(w.block);
    return PF_OK;
}

enum pf_status pf_svm_predict_values(const pf_svm_model *model, const pf_svm_node *x, size_t n,
                                     double *dec, size_t dec_len, double *label)
{
    if (!dec && model && (!is_classifier(model->type) || model->n_pairs > 0))
        return PF_ERR_NULL;
    const struct input in = {x, n, NULL};
    return predict(model, &in, dec, dec_len, NULL, 0, label, PREDICT_VALUES);
}

enum pf_status pf_svm_predict(const pf_svm_model *model, const pf_svm_node *x, size_t n,
                              double *label)
{
    if (!label)
        return PF_ERR_NULL;
    const struct input in = {x, n, NULL};
    return predict(model, &in, NULL, 0, NULL, 0, label, PREDICT_VALUES);
}

enum pf_status pf_svm_predict_probability(const pf_svm_model *model, const pf_svm_node *x,
                                          size_t n, double *prob, size_t prob_len, double *label)
{
    const struct input in = {x, n, NULL};
    return predict(model, &in, NULL, 0, prob, prob_len, label, PREDICT_PROBABILITY);
}

/* A dense input is told apart from a sparse one by nodes == NULL; an empty dense input needs
 * no values, so any pointer (even NULL) will do. */
static struct input dense_input(const double *x, size_t dim)
{
    static const double none = 0.0;
    const struct input in = {NULL, dim, x ? x : (dim ? NULL : &none)};
    return in;
}

enum pf_status pf_svm_predict_values_dense(const pf_svm_model *model, const double *x,
                                           size_t dim, double *dec, size_t dec_len,
                                           double *label)
{
    if (!dec && model && (!is_classifier(model->type) || model->n_pairs > 0))
        return PF_ERR_NULL;
    const struct input in = dense_input(x, dim);
    return predict(model, &in, dec, dec_len, NULL, 0, label, PREDICT_VALUES);
}

enum pf_status pf_svm_predict_dense(const pf_svm_model *model, const double *x, size_t dim,
                                    double *label)
{
    if (!label)
        return PF_ERR_NULL;
    const struct input in = dense_input(x, dim);
    return predict(model, &in, NULL, 0, NULL, 0, label, PREDICT_VALUES);
}

enum pf_status pf_svm_predict_probability_dense(const pf_svm_model *model, const double *x,
                                                size_t dim, double *prob, size_t prob_len,
                                                double *label)
{
    const struct input in = dense_input(x, dim);
    return predict(model, &in, NULL, 0, prob, prob_len, label, PREDICT_PROBABILITY);
}

/* Inputs a batch shares each SV block among (their columns and sums stay in cache too). */
#define BATCH_GROUP 8

enum pf_status pf_svm_predict_values_dense_batch(const pf_svm_model *m, const double *x,
                                                 size_t n, size_t dim, double *dec,
                                                 size_t dec_len, double *labels)
{
    if (!m)
        return PF_ERR_NULL;
    const size_t n_dec = is_classifier(m->type) ? m->n_pairs : 1;
    size_t cells, outputs;
    if (!pf__mul_size(n, dim, &cells) || !pf__mul_size(n, n_dec, &outputs))
        return PF_ERR_SIZE;
    if ((cells && !x) || (outputs && !dec))
        return PF_ERR_NULL;
    if (dec_len < outputs)
        return PF_ERR_SIZE;
    for (size_t k = 0; k < cells; k++)
        if (!isfinite(x[k]))
            return PF_ERR_ARG;
    if (n == 0)
        return PF_OK;
    struct workspace w;
    enum pf_status status = workspace_new(m, dim, false, &w);
    if (status != PF_OK)
        return status;
    const size_t n_tail = dim > (size_t)m->max_index ? dim - (size_t)m->max_index : 0;
    const size_t n_sums = m->n_blocks * PF__SVM_BLOCK;
    double *group = NULL;
    if (m->use_dense) {
        size_t per_input = m->width + n_tail + (n_sums > m->l ? n_sums : m->l) + 1, total;
        if (!pf__mul_size(per_input, BATCH_GROUP, &total) ||
            !(group = pf__malloc(total, sizeof *group))) {
            free(w.block);
            return PF_ERR_NOMEM;
        }
    }
    double *result = labels ? labels : w.dec; /* a place for labels nobody asked for */
    if (!dec)
        dec = w.dec; /* no decision values at all (a one-class classifier): nothing lands */
    for (size_t i0 = 0; i0 < n; i0 += BATCH_GROUP) {
        const size_t count = n - i0 < BATCH_GROUP ? n - i0 : BATCH_GROUP;
        if (!m->use_dense) {
            for (size_t g = 0; g < count; g++) {
                const struct input in = {NULL, dim, x + (i0 + g) * dim};
                kernel_values(m, &in, true, &w);
                result[labels ? i0 + g : 0] = decide(m, w.kvalue, dec + (i0 + g) * n_dec, w.votes);
            }
            continue;
        }
        double *columns = group, *tails = columns + BATCH_GROUP * m->width;
        double *heads = tails + BATCH_GROUP * n_tail, *sums = heads + BATCH_GROUP;
        memset(columns, 0, count * m->width * sizeof *columns);
        for (size_t g = 0; g < count; g++) {
            const double *v = x + (i0 + g) * dim;
            heads[g] = 0.0; /* dense inputs have no feature 0 */
            for (size_t j = 0; j < dim; j++) {
                if (j + 1 > (size_t)m->max_index)
                    tails[g * n_tail + (j - (size_t)m->max_index)] = v[j] * v[j];
                else
                    columns[g * m->width + (j + 1 - (size_t)m->base)] = v[j];
            }
        }
        if (m->n_blocks)
            dense_sums(m->dense, m->n_blocks, m->width, columns, count, m->kernel == PF_SVM_RBF,
                       heads, tails, n_tail, sums);
        for (size_t g = 0; g < count; g++) {
            double *kvalue = sums + g * n_sums;
            for (size_t i = 0; i < m->l; i++)
                kvalue[i] = finish_kernel(m, kvalue[i]);
            result[labels ? i0 + g : 0] = decide(m, kvalue, dec + (i0 + g) * n_dec, w.votes);
        }
    }
    free(group);
    free(w.block);
    return PF_OK;
}
