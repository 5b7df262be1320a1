/* Shape model files (format in partfit.h): a strict line reader and the writer. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "internal.h"
#include "json.h"
#include "shape.h"

/* Bigger than any valid file (32 points of short lines) by far; a bound for hostile input. */
#define MAX_FILE_BYTES (1u << 20)
#define MAX_FIELDS 8

typedef struct reader {
    const char *s;
    size_t len, pos;
} reader;

typedef struct line {
    size_t n;
    const char *field[MAX_FIELDS];
    size_t field_len[MAX_FIELDS];
} line;

/* The next line that is neither blank nor a comment, split into fields. False at the end or
 * for a line with too many fields or a control character. */
static bool next_line(reader *r, line *out, bool *bad)
{
    *bad = false;
    while (r->pos < r->len) {
        size_t start = r->pos, end = start;
        while (end < r->len && r->s[end] != '\n')
            end++;
        r->pos = end < r->len ? end + 1 : end;
        if (end > start && r->s[end - 1] == '\r')
            end--;
        for (size_t i = start; i < end; i++) {
            unsigned char c = (unsigned char)r->s[i];
            if ((c < 0x20 && c != '\t') || c == 0x7f) {
                *bad = true; /* anywhere, comments included */
                return false;
            }
        }
        line l = {0};
        size_t i = start;
        bool comment = false;
        while (i < end) {
            unsigned char c = (unsigned char)r->s[i];
            if (c == ' ' || c == '\t') {
                i++;
                continue;
            }
            if (c == '#' && l.n == 0) {
                comment = true;
                break;
            }
            size_t f = i;
            while (i < end && r->s[i] != ' ' && r->s[i] != '\t')
                i++;
            if (l.n == MAX_FIELDS) {
                *bad = true;
                return false;
            }
            l.field[l.n] = r->s + f;
            l.field_len[l.n] = i - f;
            l.n++;
        }
        if (comment || l.n == 0)
            continue;
        *out = l;
        return true;
    }
    return false;
}

static bool field_is(const line *l, size_t k, const char *word)
{
    return k < l->n && l->field_len[k] == strlen(word) && !memcmp(l->field[k], word, l->field_len[k]);
}

static bool field_number(const line *l, size_t k, double *out)
{
    return k < l->n && pf__parse_number(l->field[k], l->field_len[k], out);
}

static bool field_int(const line *l, size_t k, long lo, long hi, long *out)
{
    double v; /* the range first: a huge value does not fit in a long */
    if (!field_number(l, k, &v) || !(v >= (double)lo && v <= (double)hi) || v != floor(v))
        return false;
    *out = (long)v;
    return true;
}

/* "key value..." with exactly n_values values. */
static bool key_line(reader *r, const char *key, size_t n_values, line *l)
{
    bool bad;
    return next_line(r, l, &bad) && field_is(l, 0, key) && l->n == n_values + 1;
}

static enum pf_status parse(const char *s, size_t len, pf_shape_desc *d)
{
    reader r = {s, len, 0};
    line l;
    bool bad;
    memset(d, 0, sizeof *d);
    for (size_t j = 0; j < PF_MAX_PARTS; j++)
        d->type[j] = -1;
    /* The first line exactly, no comment before it. */
    size_t end = 0;
    while (end < len && s[end] != '\n')
        end++;
    size_t first = end > 0 && s[end - 1] == '\r' ? end - 1 : end;
    if (first != 15 || memcmp(s, "partfit-shape 1", 15) != 0)
        return PF_ERR_PARSE;
    r.pos = end < len ? end + 1 : end;

    if (!key_line(&r, "name", 1, &l) || l.field_len[1] >= sizeof d->name)
        return PF_ERR_PARSE;
    memcpy(d->name, l.field[1], l.field_len[1]);
    for (size_t i = 0; i < l.field_len[1]; i++)
        if ((unsigned char)d->name[i] > '~')
            return PF_ERR_PARSE;
    long v, w, x, y;
    if (!key_line(&r, "dim", 1, &l) || !field_int(&l, 1, 2, 3, &v))
        return PF_ERR_PARSE;
    d->dim = (size_t)v;
    if (!key_line(&r, "missing_penalty", 1, &l) || !field_number(&l, 1, &d->missing_penalty) ||
        d->missing_penalty < 0)
        return PF_ERR_PARSE;
    if (!key_line(&r, "orientation", 4, &l) || !field_int(&l, 1, 0, PF_MAX_PARTS - 1, &v) ||
        !field_int(&l, 2, 0, PF_MAX_PARTS - 1, &w) || !field_int(&l, 3, 0, PF_MAX_PARTS - 1, &x) ||
        !field_int(&l, 4, -1, 1, &y))
        return PF_ERR_PARSE;
    d->orientation[0] = (int)v;
    d->orientation[1] = (int)w;
    d->orientation[2] = (int)x;
    d->orientation_sign = (int)y;
    /* Further orientation rules, then the points. */
    for (;;) {
        if (!next_line(&r, &l, &bad))
            return PF_ERR_PARSE;
        if (!field_is(&l, 0, "orientation"))
            break;
        if (l.n != 5 || d->n_more_orientations == PF_SHAPE_MAX_ORIENTATIONS - 1 ||
            !field_int(&l, 1, 0, PF_MAX_PARTS - 1, &v) || !field_int(&l, 2, 0, PF_MAX_PARTS - 1, &w) ||
            !field_int(&l, 3, 0, PF_MAX_PARTS - 1, &x) || !field_int(&l, 4, -1, 1, &y) || y == 0)
            return PF_ERR_PARSE;
        int *rule = d->more_orientations[d->n_more_orientations++];
        rule[0] = (int)v;
        rule[1] = (int)w;
        rule[2] = (int)x;
        rule[3] = (int)y;
    }
    if (!field_is(&l, 0, "points") || l.n != 2 || !field_int(&l, 1, 1, PF_MAX_PARTS, &v))
        return PF_ERR_PARSE;
    d->n_points = (size_t)v;
    for (size_t j = 0; j < d->n_points; j++) {
        if (!key_line(&r, "point", d->dim + 2, &l))
            return PF_ERR_PARSE;
        for (size_t a = 0; a < d->dim; a++)
            if (!field_number(&l, 1 + a, &d->points[j][a]))
                return PF_ERR_PARSE;
        if (!field_number(&l, 1 + d->dim, &d->variance[j]) ||
            !field_int(&l, 2 + d->dim, -1, 1000000, &v))
            return PF_ERR_PARSE;
        d->type[j] = (int)v;
    }
    if (next_line(&r, &l, &bad) || bad)
        return PF_ERR_PARSE;
    return PF_OK;
}

enum pf_status pf_shape_load_buffer(const void *data, size_t size, pf_shape **out)
{
    if (!out)
        return PF_ERR_NULL;
    *out = NULL;
    if (!data)
        return PF_ERR_NULL;
    if (size == 0 || size > MAX_FILE_BYTES || memchr(data, '\0', size) ||
        !pf__utf8_valid(data, size))
        return PF_ERR_PARSE;
    pf_shape_desc d;
    enum pf_status status = parse(data, size, &d);
    if (status != PF_OK)
        return status;
    status = pf_shape_new(&d, out);
    /* Values a file may not hold are a malformed file, not a bad argument. */
    return status == PF_ERR_ARG || status == PF_ERR_SIZE ? PF_ERR_PARSE : status;
}

enum pf_status pf_shape_load_file(const char *path, pf_shape **out)
{
    if (!out)
        return PF_ERR_NULL;
    *out = NULL;
    if (!path)
        return PF_ERR_NULL;
    /* One byte beyond the limit: the buffer loader refuses what is too large. */
    char *buf;
    size_t len;
    enum pf_status status = pf__read_file(path, MAX_FILE_BYTES + 1, &buf, &len);
    if (status == PF_ERR_SIZE)
        return PF_ERR_PARSE; /* as pf_shape_load_buffer() calls a file that large */
    if (status != PF_OK)
        return status;
    status = pf_shape_load_buffer(buf, len, out);
    free(buf);
    return status;
}

/* ---- writing ----------------------------------------------------------------------------- */

typedef struct sink {
    char *buf;
    size_t cap, len;
} sink;

static void put(sink *s, const char *text)
{
    size_t n = strlen(text);
    if (s->buf && s->len + n <= s->cap)
        memcpy(s->buf + s->len, text, n);
    s->len += n;
}

static void put_number(sink *s, double v)
{
    char text[PF__NUMBER_CHARS];
    pf__format_number(v, text);
    put(s, " ");
    put(s, text);
}

static void put_int(sink *s, long v)
{
    char text[32];
    snprintf(text, sizeof text, " %ld", v);
    put(s, text);
}

static void write_text(const pf_shape *shape, sink *s)
{
    put(s, "partfit-shape 1\n# A partfit shape model: points in the gauge (centroid 0, second "
           "moments I),\n# variance in model units, part type (-1 any). See partfit.h.\nname ");
    put(s, shape->name);
    put(s, "\ndim");
    put_int(s, (long)shape->dim);
    put(s, "\nmissing_penalty");
    put_number(s, shape->missing_penalty);
    put(s, "\norientation");
    for (int k = 0; k < 3; k++)
        put_int(s, shape->orient[k]);
    put_int(s, shape->orient_sign);
    for (size_t r = 0; r < shape->n_more_orient; r++) {
        put(s, "\norientation");
        for (int k = 0; k < 4; k++)
            put_int(s, shape->more_orient[r][k]);
    }
    put(s, "\npoints");
    put_int(s, (long)shape->m);
    put(s, "\n");
    for (size_t j = 0; j < shape->m; j++) {
        put(s, "point");
        for (size_t a = 0; a < shape->dim; a++)
            put_number(s, shape->x[j][a]);
        put_number(s, shape->variance[j]);
        put_int(s, shape->type[j]);
        put(s, "\n");
    }
}

enum pf_status pf_shape_text_size(const pf_shape *shape, size_t *size)
{
    if (!shape || !size)
        return PF_ERR_NULL;
    sink s = {NULL, 0, 0};
    write_text(shape, &s);
    *size = s.len;
    return PF_OK;
}

enum pf_status pf_shape_text(const pf_shape *shape, char *buffer, size_t capacity,
                             size_t *written)
{
    size_t size;
    if (!shape || !buffer || !written)
        return PF_ERR_NULL;
    pf_shape_text_size(shape, &size);
    if (size > capacity)
        return PF_ERR_SIZE;
    sink s = {buffer, capacity, 0};
    write_text(shape, &s);
    if (s.len < capacity)
        buffer[s.len] = '\0';
    *written = s.len;
    return PF_OK;
}

enum pf_status pf_shape_save_file(const pf_shape *shape, const char *path)
{
    size_t size, written;
    if (!shape || !path)
        return PF_ERR_NULL;
    pf_shape_text_size(shape, &size);
    char *buf = malloc(size + 1);
    if (!buf)
        return PF_ERR_NOMEM;
    pf_shape_text(shape, buf, size + 1, &written);
    enum pf_status status = pf__write_file(path, buf, written);
    free(buf);
    return status;
}
