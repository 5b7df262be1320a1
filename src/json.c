/* A strict JSON reader (see json.h), and the UTF-8 and number helpers the text readers share. */
#include <locale.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "internal.h"
#include "json.h"

/* Values live in one array in document order: a container's children follow it directly, and
 * a value's next sibling is span values further on. */
struct pf__json {
    size_t span;  /* values in this subtree, itself included */
    size_t count; /* children */
    const char *key;
    const char *str;
    size_t str_len;
    double number;
    unsigned char type;
    bool boolean;
    bool last; /* no next sibling */
};

struct pf__json_doc {
    pf__json *values;
    size_t n_values, cap_values;
    char *strings; /* every decoded string fits: see parse_string */
    size_t strings_used;
};

typedef struct parser {
    const unsigned char *s;
    size_t len, pos;
    size_t max_depth;
    pf__json_doc *doc;
    enum pf_status error;
} parser;

/* ---- UTF-8 ------------------------------------------------------------------------------ */

size_t pf__utf8_decode(const unsigned char *s, size_t n, uint32_t *code_point)
{
    if (n == 0)
        return 0;
    unsigned char c = s[0];
    size_t len;
    uint32_t cp, min;
    if (c < 0x80) {
        *code_point = c;
        return 1;
    } else if (c >= 0xc2 && c <= 0xdf) {
        len = 2, cp = c & 0x1fu, min = 0x80;
    } else if (c >= 0xe0 && c <= 0xef) {
        len = 3, cp = c & 0x0fu, min = 0x800;
    } else if (c >= 0xf0 && c <= 0xf4) {
        len = 4, cp = c & 0x07u, min = 0x10000;
    } else {
        return 0; /* a continuation byte, an overlong lead (c0, c1) or beyond U+10FFFF */
    }
    if (n < len)
        return 0;
    for (size_t i = 1; i < len; i++) {
        if ((s[i] & 0xc0) != 0x80)
            return 0;
        cp = (cp << 6) | (s[i] & 0x3fu);
    }
    if (cp < min || cp > 0x10ffff || (cp >= 0xd800 && cp <= 0xdfff))
        return 0;
    *code_point = cp;
    return len;
}

size_t pf__utf8_encode(uint32_t cp, char *out)
{
    if (cp < 0x80) {
        out[0] = (char)cp;
        return 1;
    } else if (cp < 0x800) {
        out[0] = (char)(0xc0 | (cp >> 6));
        out[1] = (char)(0x80 | (cp & 0x3f));
        return 2;
    } else if (cp < 0x10000) {
        out[0] = (char)(0xe0 | (cp >> 12));
        out[1] = (char)(0x80 | ((cp >> 6) & 0x3f));
        out[2] = (char)(0x80 | (cp & 0x3f));
        return 3;
    }
    out[0] = (char)(0xf0 | (cp >> 18));
    out[1] = (char)(0x80 | ((cp >> 12) & 0x3f));
    out[2] = (char)(0x80 | ((cp >> 6) & 0x3f));
    out[3] = (char)(0x80 | (cp & 0x3f));
    return 4;
}

bool pf__utf8_valid(const char *s, size_t n)
{
    const unsigned char *u = (const unsigned char *)s;
    uint32_t cp;
    for (size_t i = 0; i < n;) {
        size_t k = pf__utf8_decode(u + i, n - i, &cp);
        if (k == 0)
            return false;
        i += k;
    }
    return true;
}

/* ---- numbers ---------------------------------------------------------------------------- */

/* Length of the JSON number at s[0..n), or 0 if it does not start with one. */
static size_t number_token(const char *s, size_t n)
{
    size_t i = 0;
    if (i < n && s[i] == '-')
        i++;
    if (i < n && s[i] == '0')
        i++;
    else if (i < n && s[i] >= '1' && s[i] <= '9')
        while (i < n && s[i] >= '0' && s[i] <= '9')
            i++;
    else
        return 0;
    if (i < n && s[i] == '.') {
        size_t start = ++i;
        while (i < n && s[i] >= '0' && s[i] <= '9')
            i++;
        if (i == start)
            return 0;
    }
    if (i < n && (s[i] == 'e' || s[i] == 'E')) {
        i++;
        if (i < n && (s[i] == '+' || s[i] == '-'))
            i++;
        size_t start = i;
        while (i < n && s[i] >= '0' && s[i] <= '9')
            i++;
        if (i == start)
            return 0;
    }
    return i;
}

bool pf__parse_number(const char *s, size_t len, double *out)
{
    /* strtod reads the C locale's decimal point, so the '.' is swapped for it. Longer
     * numbers than this are not worth the trouble: no annotation needs 400 digits. */
    char buf[512];
    if (!s || len == 0 || number_token(s, len) != len)
        return false;
    const char *point = localeconv()->decimal_point;
    size_t point_len = point && point[0] ? strlen(point) : 1;
    if (point_len > 8 || len + point_len >= sizeof buf)
        return false;
    size_t k = 0;
    for (size_t i = 0; i < len; i++) {
        if (s[i] == '.' && point && point[0]) {
            memcpy(buf + k, point, point_len);
            k += point_len;
        } else {
            buf[k++] = s[i];
        }
    }
    buf[k] = '\0';
    char *end;
    double v = strtod(buf, &end);
    if (end != buf + k || !isfinite(v))
        return false;
    *out = v;
    return true;
}

size_t pf__format_number(double v, char *out)
{
    if (v == floor(v) && fabs(v) < 1e15) { /* integers: exact, no decimal point */
        long long i = (long long)v;
        char digits[24];
        size_t n = 0, k = 0;
        unsigned long long u = i < 0 ? (unsigned long long)-i : (unsigned long long)i;
        do
            digits[n++] = (char)('0' + u % 10);
        while ((u /= 10) > 0);
        if (i < 0 || (i == 0 && signbit(v)))
            out[k++] = '-';
        while (n > 0)
            out[k++] = digits[--n];
        out[k] = '\0';
        return k;
    }
    const char *point = localeconv()->decimal_point;
    for (int precision = 15;; precision++) {
        char text[64];
        int n = snprintf(text, sizeof text, "%.*g", precision, v);
        size_t k = 0;
        for (int i = 0; i < n && k + 1 < PF__NUMBER_CHARS;) {
            size_t point_len = point && point[0] ? strlen(point) : 0;
            if (point_len && !strncmp(text + i, point, point_len)) {
                out[k++] = '.';
                i += (int)point_len;
            } else {
                out[k++] = text[i++];
            }
        }
        out[k] = '\0';
        double back;
        if (precision == 17 || (pf__parse_number(out, k, &back) && back == v))
            return k;
    }
}

/* ---- the parser ------------------------------------------------------------------------- */

static void skip_space(parser *p)
{
    while (p->pos < p->len) {
        unsigned char c = p->s[p->pos];
        if (c != ' ' && c != '\t' && c != '\n' && c != '\r')
            break;
        p->pos++;
    }
}

static pf__json *new_value(parser *p, unsigned char type, const char *key)
{
    pf__json_doc *d = p->doc;
    if (d->n_values == d->cap_values) {
        size_t cap = d->cap_values ? d->cap_values * 2 : 64;
        size_t bytes;
        if (cap < d->cap_values || !pf__mul_size(cap, sizeof(pf__json), &bytes)) {
            p->error = PF_ERR_NOMEM;
            return NULL;
        }
        pf__json *grown = realloc(d->values, bytes);
        if (!grown) {
            p->error = PF_ERR_NOMEM;
            return NULL;
        }
        d->values = grown;
        d->cap_values = cap;
    }
    pf__json *v = &d->values[d->n_values++];
    memset(v, 0, sizeof *v);
    v->type = type;
    v->key = key;
    v->span = 1;
    v->last = true;
    return v;
}

static int hex_digit(unsigned char c)
{
    if (c >= '0' && c <= '9')
        return c - '0';
    if (c >= 'a' && c <= 'f')
        return c - 'a' + 10;
    if (c >= 'A' && c <= 'F')
        return c - 'A' + 10;
    return -1;
}

static bool read_hex4(parser *p, uint32_t *out)
{
    if (p->len - p->pos < 4)
        return false;
    uint32_t v = 0;
    for (int i = 0; i < 4; i++) {
        int d = hex_digit(p->s[p->pos + (size_t)i]);
        if (d < 0)
            return false;
        v = (v << 4) | (uint32_t)d;
    }
    p->pos += 4;
    *out = v;
    return true;
}

/* The string at p->pos (its opening quote) into the string pool. Decoding never lengthens
 * (an escape of 2, 6 or 12 bytes gives 1, at most 3, or 4 bytes), and the two quotes pay for
 * the terminating NUL, so a pool of the text's length + 1 holds every string. */
static const char *parse_string(parser *p, size_t *len_out)
{
    pf__json_doc *d = p->doc;
    char *out = d->strings + d->strings_used;
    size_t k = 0;
    p->pos++; /* the quote */
    for (;;) {
        if (p->pos >= p->len)
            return NULL;
        unsigned char c = p->s[p->pos];
        if (c == '"') {
            p->pos++;
            break;
        } else if (c < 0x20) {
            return NULL;
        } else if (c == '\\') {
            if (p->pos + 1 >= p->len)
                return NULL;
            unsigned char e = p->s[p->pos + 1];
            p->pos += 2;
            uint32_t cp;
            switch (e) {
            case '"': out[k++] = '"'; break;
            case '\\': out[k++] = '\\'; break;
            case '/': out[k++] = '/'; break;
            case 'b': out[k++] = '\b'; break;
            case 'f': out[k++] = '\f'; break;
            case 'n': out[k++] = '\n'; break;
            case 'r': out[k++] = '\r'; break;
            case 't': out[k++] = '\t'; break;
            case 'u':
                if (!read_hex4(p, &cp))
                    return NULL;
                if (cp >= 0xd800 && cp <= 0xdbff) {
                    uint32_t low;
                    if (p->len - p->pos < 2 || p->s[p->pos] != '\\' || p->s[p->pos + 1] != 'u')
                        return NULL;
                    p->pos += 2;
                    if (!read_hex4(p, &low) || low < 0xdc00 || low > 0xdfff)
                        return NULL;
                    cp = 0x10000 + ((cp - 0xd800) << 10) + (low - 0xdc00);
                } else if ((cp >= 0xdc00 && cp <= 0xdfff) || cp == 0) {
                    return NULL; /* a lone low surrogate, or a NUL that C strings cannot hold */
                }
                k += pf__utf8_encode(cp, out + k);
                break;
            default:
                return NULL;
            }
        } else if (c < 0x80) {
            out[k++] = (char)c;
            p->pos++;
        } else {
            uint32_t cp;
            size_t n = pf__utf8_decode(p->s + p->pos, p->len - p->pos, &cp);
            if (n == 0)
                return NULL;
            memcpy(out + k, p->s + p->pos, n);
            k += n;
            p->pos += n;
        }
    }
    out[k] = '\0';
    d->strings_used += k + 1;
    *len_out = k;
    return out;
}

static bool match_word(parser *p, const char *word)
{
    size_t n = strlen(word);
    if (p->len - p->pos < n || memcmp(p->s + p->pos, word, n) != 0)
        return false;
    p->pos += n;
    return true;
}

/* One value at p->pos (space skipped); its index in the value array into *index. */
static bool parse_value(parser *p, const char *key, size_t depth, size_t *index);

static bool parse_container(parser *p, size_t self, bool object, size_t depth)
{
    char close = object ? '}' : ']';
    p->pos++;
    skip_space(p);
    if (p->pos < p->len && p->s[p->pos] == (unsigned char)close) {
        p->pos++;
        return true;
    }
    size_t previous = SIZE_MAX, count = 0;
    for (;;) {
        const char *key = NULL;
        if (object) {
            size_t key_len;
            if (p->pos >= p->len || p->s[p->pos] != '"' || !(key = parse_string(p, &key_len)))
                return false;
            skip_space(p);
            if (p->pos >= p->len || p->s[p->pos] != ':')
                return false;
            p->pos++;
            skip_space(p);
        }
        size_t child;
        if (!parse_value(p, key, depth + 1, &child))
            return false;
        if (previous != SIZE_MAX)
            p->doc->values[previous].last = false;
        previous = child;
        count++;
        skip_space(p);
        if (p->pos >= p->len)
            return false;
        unsigned char c = p->s[p->pos++];
        if (c == (unsigned char)close)
            break;
        if (c != ',')
            return false;
        skip_space(p);
    }
    pf__json *v = &p->doc->values[self];
    v->count = count;
    v->span = p->doc->n_values - self;
    return true;
}

static bool parse_value(parser *p, const char *key, size_t depth, size_t *index)
{
    if (p->pos >= p->len)
        return false;
    if (depth > p->max_depth)
        return false;
    size_t self = p->doc->n_values;
    unsigned char c = p->s[p->pos];
    pf__json *v;
    *index = self;
    switch (c) {
    case '{':
    case '[':
        if (!new_value(p, c == '{' ? PF__JSON_OBJECT : PF__JSON_ARRAY, key))
            return false;
        return parse_container(p, self, c == '{', depth);
    case '"': {
        size_t len;
        const char *s = parse_string(p, &len);
        if (!s || !(v = new_value(p, PF__JSON_STRING, key)))
            return false;
        v->str = s;
        v->str_len = len;
        return true;
    }
    case 't':
    case 'f':
    case 'n':
        if (match_word(p, "true") || match_word(p, "false")) {
            if (!(v = new_value(p, PF__JSON_BOOL, key)))
                return false;
            v->boolean = c == 't';
            return true;
        }
        if (!match_word(p, "null") || !new_value(p, PF__JSON_NULL, key))
            return false;
        return true;
    default: {
        size_t n = number_token((const char *)p->s + p->pos, p->len - p->pos);
        double number;
        if (n == 0 || !pf__parse_number((const char *)p->s + p->pos, n, &number))
            return false;
        p->pos += n;
        if (!(v = new_value(p, PF__JSON_NUMBER, key)))
            return false;
        v->number = number;
        return true;
    }
    }
}

void pf__json_free(pf__json_doc *doc)
{
    if (!doc)
        return;
    free(doc->values);
    free(doc->strings);
    free(doc);
}

enum pf_status pf__json_parse(const void *text, size_t len, size_t max_depth, pf__json_doc **out)
{
    if (!out)
        return PF_ERR_NULL;
    *out = NULL;
    if (!text && len > 0)
        return PF_ERR_NULL;
    if (max_depth == 0 || max_depth > PF__JSON_MAX_DEPTH)
        return PF_ERR_ARG;
    if (len == SIZE_MAX)
        return PF_ERR_SIZE;
    pf__json_doc *doc = calloc(1, sizeof *doc);
    if (!doc || !(doc->strings = malloc(len + 1))) {
        free(doc);
        return PF_ERR_NOMEM;
    }
    parser p = {text, len, 0, max_depth, doc, PF_ERR_PARSE};
    if (len >= 3 && p.s[0] == 0xef && p.s[1] == 0xbb && p.s[2] == 0xbf)
        p.pos = 3;
    skip_space(&p);
    size_t root;
    bool ok = parse_value(&p, NULL, 1, &root);
    if (ok) {
        skip_space(&p);
        ok = p.pos == p.len;
        p.error = PF_ERR_PARSE;
    }
    if (!ok) {
        pf__json_free(doc);
        return p.error;
    }
    *out = doc;
    return PF_OK;
}

/* ---- access ----------------------------------------------------------------------------- */

const pf__json *pf__json_root(const pf__json_doc *doc)
{
    return doc && doc->n_values ? &doc->values[0] : NULL;
}

pf__json_type pf__json_type_of(const pf__json *v)
{
    return v ? (pf__json_type)v->type : PF__JSON_NULL;
}

size_t pf__json_count(const pf__json *v)
{
    return v ? v->count : 0;
}

const pf__json *pf__json_child(const pf__json *v)
{
    return v && v->count ? v + 1 : NULL;
}

const pf__json *pf__json_next(const pf__json *v)
{
    return v && !v->last ? v + v->span : NULL;
}

const char *pf__json_key(const pf__json *v)
{
    return v ? v->key : NULL;
}

const pf__json *pf__json_get(const pf__json *object, const char *key)
{
    if (!object || object->type != PF__JSON_OBJECT || !key)
        return NULL;
    for (const pf__json *m = pf__json_child(object); m; m = pf__json_next(m))
        if (!strcmp(m->key, key))
            return m;
    return NULL;
}

const pf__json *pf__json_at(const pf__json *array, size_t index)
{
    if (!array || index >= array->count)
        return NULL;
    const pf__json *v = pf__json_child(array);
    while (index-- > 0)
        v = pf__json_next(v);
    return v;
}

bool pf__json_number(const pf__json *v, double *out)
{
    if (!v || v->type != PF__JSON_NUMBER)
        return false;
    *out = v->number;
    return true;
}

bool pf__json_bool(const pf__json *v, bool *out)
{
    if (!v || v->type != PF__JSON_BOOL)
        return false;
    *out = v->boolean;
    return true;
}

const char *pf__json_string(const pf__json *v, size_t *len)
{
    if (!v || v->type != PF__JSON_STRING)
        return NULL;
    if (len)
        *len = v->str_len;
    return v->str;
}
