/* Annotated images: building them, reading dlib's imglab XML and the real-rubik JSON, writing
 * imglab XML. The XML reader is a strict subset of XML 1.0, enough for imglab files and safe on
 * hostile input: no DTD, no external anything, bounded nesting, every byte checked. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "internal.h"
#include "json.h"

#define XML_MAX_DEPTH 64
#define XML_MAX_ATTRIBUTES 64
#define TEXT_FIELD 32 /* label and kind, NUL included */
#define MAX_COORDINATE 1e9 /* larger coordinates are nonsense, and would print in e-notation */

/* ---- building ---------------------------------------------------------------------------- */

/* Arrays grow in powers of two from 4, and their capacity follows from their count, so the
 * public structs need no capacity fields: before adding element n, make room if n is 0 or a
 * power of two >= 4. */
static bool make_room(void **array, size_t n, size_t elem_size)
{
    if (n != 0 && (n < 4 || (n & (n - 1)) != 0))
        return true;
    size_t cap = n == 0 ? 4 : 2 * n, bytes;
    if (cap < n || !pf__mul_size(cap, elem_size, &bytes))
        return false;
    void *grown = realloc(*array, bytes);
    if (!grown)
        return false;
    *array = grown;
    return true;
}

void pf_annotations_free(pf_annotations *a)
{
    if (!a)
        return;
    for (size_t i = 0; i < a->n_images; i++) {
        free(a->images[i].file);
        free(a->images[i].objects);
    }
    free(a->images);
    free(a);
}

enum pf_status pf_annotations_new(pf_annotations **out)
{
    if (!out)
        return PF_ERR_NULL;
    *out = calloc(1, sizeof **out);
    return *out ? PF_OK : PF_ERR_NOMEM;
}

/* Copies a string of len bytes into a TEXT_FIELD field; false if it does not fit. */
static bool set_field(char field[TEXT_FIELD], const char *s, size_t len)
{
    if (len >= TEXT_FIELD)
        return false;
    memcpy(field, s, len);
    field[len] = '\0';
    return true;
}

static enum pf_status add_image(pf_annotations *a, const char *file, size_t file_len,
                                size_t width, size_t height, const char *kind, size_t kind_len,
                                size_t *index)
{
    pf_image_annotation image = {0};
    if (!set_field(image.kind, kind, kind_len))
        return PF_ERR_ARG;
    if (file_len == SIZE_MAX || !(image.file = malloc(file_len + 1)))
        return PF_ERR_NOMEM;
    memcpy(image.file, file, file_len);
    image.file[file_len] = '\0';
    image.width = width;
    image.height = height;
    void *images = a->images;
    if (!make_room(&images, a->n_images, sizeof image)) {
        free(image.file);
        return PF_ERR_NOMEM;
    }
    a->images = images;
    a->images[a->n_images] = image;
    if (index)
        *index = a->n_images;
    a->n_images++;
    return PF_OK;
}

enum pf_status pf_annotations_add_image(pf_annotations *a, const char *file, size_t width,
                                        size_t height, const char *kind, size_t *index)
{
    if (!a || !file)
        return PF_ERR_NULL;
    return add_image(a, file, strlen(file), width, height, kind ? kind : "",
                     kind ? strlen(kind) : 0, index);
}

static bool object_valid(const pf_object_annotation *o)
{
    if (o->n_parts > PF_MAX_PARTS || !memchr(o->label, '\0', sizeof o->label))
        return false;
    for (int k = 0; k < 4; k++)
        if (!isfinite(o->box[k]))
            return false;
    if (o->box[2] < 0 || o->box[3] < 0)
        return false;
    for (size_t i = 0; i < o->n_parts; i++)
        if (!isfinite(o->parts[i][0]) || !isfinite(o->parts[i][1]))
            return false;
    return true;
}

enum pf_status pf_annotations_add_object(pf_annotations *a, size_t image,
                                         const pf_object_annotation *object)
{
    if (!a || !object)
        return PF_ERR_NULL;
    if (image >= a->n_images)
        return PF_ERR_NOT_FOUND;
    if (!object_valid(object))
        return PF_ERR_ARG;
    pf_image_annotation *im = &a->images[image];
    void *objects = im->objects;
    if (!make_room(&objects, im->n_objects, sizeof *object))
        return PF_ERR_NOMEM;
    im->objects = objects;
    im->objects[im->n_objects++] = *object;
    return PF_OK;
}

/* ---- small text helpers ------------------------------------------------------------------ */

static bool is_space(char c)
{
    return c == ' ' || c == '\t' || c == '\n' || c == '\r';
}

static void trim(const char **s, size_t *len)
{
    while (*len > 0 && is_space(**s))
        (*s)++, (*len)--;
    while (*len > 0 && is_space((*s)[*len - 1]))
        (*len)--;
}

static bool span_is(const char *s, size_t len, const char *word)
{
    return strlen(word) == len && memcmp(s, word, len) == 0;
}

/* A non-negative integer-valued number up to max. */
static bool to_count(double v, double max, size_t *out)
{
    if (!(v >= 0 && v <= max) || v != floor(v))
        return false;
    *out = (size_t)v;
    return true;
}

/* ---- the XML reader ---------------------------------------------------------------------- */

typedef struct xml_attr {
    const char *name, *value; /* value decoded, in the reader's scratch buffer */
    size_t name_len, value_len;
} xml_attr;

/* What the reader tells its handler; each returns PF_OK or stops the parse with a status. */
typedef struct xml_handler {
    enum pf_status (*start)(void *ctx, const char *name, size_t len, const xml_attr *attrs,
                            size_t n_attrs);
    enum pf_status (*end)(void *ctx);
    enum pf_status (*text)(void *ctx, const char *s, size_t len);
    void *ctx;
} xml_handler;

typedef struct xml_reader {
    const char *s;
    size_t len, pos;
    char *scratch; /* decoded attribute values and references: never longer than the text */
    size_t scratch_used;
    struct {
        const char *name;
        size_t len;
    } stack[XML_MAX_DEPTH];
    size_t depth;
    const xml_handler *handler;
} xml_reader;

static bool xml_char_ok(uint32_t cp)
{
    return cp == 0x9 || cp == 0xa || cp == 0xd || (cp >= 0x20 && cp <= 0xd7ff) ||
           (cp >= 0xe000 && cp <= 0xfffd) || (cp >= 0x10000 && cp <= 0x10ffff);
}

/* Length of the valid XML character at r->pos, or 0. */
static size_t xml_char_at(const xml_reader *r, size_t pos)
{
    uint32_t cp;
    size_t n = pf__utf8_decode((const unsigned char *)r->s + pos, r->len - pos, &cp);
    return n && xml_char_ok(cp) ? n : 0;
}

static bool starts(const xml_reader *r, const char *word)
{
    size_t n = strlen(word);
    return r->len - r->pos >= n && memcmp(r->s + r->pos, word, n) == 0;
}

static void skip_xml_space(xml_reader *r)
{
    while (r->pos < r->len && is_space(r->s[r->pos]))
        r->pos++;
}

static bool name_start(unsigned char c)
{
    return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || c == '_' || c == ':' || c >= 0x80;
}

static bool name_char(unsigned char c)
{
    return name_start(c) || (c >= '0' && c <= '9') || c == '-' || c == '.';
}

/* A name at r->pos; its length, 0 if none. Non-ASCII bytes are taken as name characters once
 * the document is known to be valid UTF-8 (they are checked elsewhere). */
static size_t read_name(xml_reader *r)
{
    size_t start = r->pos;
    if (r->pos >= r->len || !name_start((unsigned char)r->s[r->pos]))
        return 0;
    while (r->pos < r->len && name_char((unsigned char)r->s[r->pos]))
        r->pos++;
    return r->pos - start;
}

/* The reference at r->pos ('&') decoded into out (room for 4 bytes); its length or 0. */
static size_t read_reference(xml_reader *r, char *out)
{
    static const struct {
        const char *name;
        char c;
    } named[] = {{"lt;", '<'}, {"gt;", '>'}, {"amp;", '&'}, {"quot;", '"'}, {"apos;", '\''}};
    r->pos++;
    for (size_t i = 0; i < sizeof named / sizeof named[0]; i++)
        if (starts(r, named[i].name)) {
            r->pos += strlen(named[i].name);
            out[0] = named[i].c;
            return 1;
        }
    if (r->pos >= r->len || r->s[r->pos] != '#')
        return 0;
    r->pos++;
    bool hex = r->pos < r->len && r->s[r->pos] == 'x';
    if (hex)
        r->pos++;
    uint32_t cp = 0;
    size_t digits = 0;
    for (; r->pos < r->len && r->s[r->pos] != ';'; r->pos++, digits++) {
        char c = r->s[r->pos];
        int d = c >= '0' && c <= '9' ? c - '0'
              : hex && c >= 'a' && c <= 'f' ? c - 'a' + 10
              : hex && c >= 'A' && c <= 'F' ? c - 'A' + 10 : -1;
        if (d < 0 || cp > 0x10ffff)
            return 0;
        cp = cp * (hex ? 16u : 10u) + (uint32_t)d;
    }
    if (r->pos >= r->len || digits == 0 || !xml_char_ok(cp))
        return 0;
    r->pos++; /* ';' */
    return pf__utf8_encode(cp, out);
}

/* An attribute value at r->pos (the quote), decoded into the scratch buffer. Literal tab,
 * newline and carriage return become spaces, as XML's attribute normalisation says. */
static bool read_attr_value(xml_reader *r, const char **value, size_t *len)
{
    if (r->pos >= r->len || (r->s[r->pos] != '"' && r->s[r->pos] != '\''))
        return false;
    char quote = r->s[r->pos++];
    char *out = r->scratch + r->scratch_used;
    size_t k = 0;
    for (;;) {
        if (r->pos >= r->len)
            return false;
        char c = r->s[r->pos];
        if (c == quote) {
            r->pos++;
            break;
        } else if (c == '<') {
            return false;
        } else if (c == '&') {
            size_t n = read_reference(r, out + k);
            if (n == 0)
                return false;
            k += n;
        } else {
            size_t n = xml_char_at(r, r->pos);
            if (n == 0)
                return false;
            if (n == 1 && is_space(c))
                out[k++] = ' ';
            else
                memcpy(out + k, r->s + r->pos, n), k += n;
            r->pos += n;
        }
    }
    *value = out;
    *len = k;
    r->scratch_used += k;
    return true;
}

/* Skips to just after terminator, checking the characters on the way; false if it is missing.
 * Comments may not contain "--". */
static bool skip_past(xml_reader *r, const char *terminator, bool comment)
{
    size_t n = strlen(terminator);
    while (r->pos < r->len) {
        if (starts(r, terminator)) {
            r->pos += n;
            return true;
        }
        if (comment && starts(r, "--"))
            return false;
        size_t k = xml_char_at(r, r->pos);
        if (k == 0)
            return false;
        r->pos += k;
    }
    return false;
}

/* Comments and processing instructions (r->pos at '<'); 1 if one was skipped, 0 if none is
 * here, -1 if it is malformed. */
static int skip_misc(xml_reader *r)
{
    if (starts(r, "<!--")) {
        r->pos += 4;
        return skip_past(r, "-->", true) ? 1 : -1;
    }
    if (starts(r, "<?")) {
        r->pos += 2;
        if (read_name(r) == 0)
            return -1;
        return skip_past(r, "?>", false) ? 1 : -1;
    }
    return 0;
}

static enum pf_status read_start_tag(xml_reader *r)
{
    r->pos++; /* '<' */
    const char *name = r->s + r->pos;
    size_t name_len = read_name(r);
    if (name_len == 0)
        return PF_ERR_PARSE;
    xml_attr attrs[XML_MAX_ATTRIBUTES];
    size_t n = 0;
    r->scratch_used = 0;
    for (;;) {
        size_t before = r->pos;
        skip_xml_space(r);
        if (r->pos >= r->len)
            return PF_ERR_PARSE;
        if (r->s[r->pos] == '>' || starts(r, "/>"))
            break;
        if (r->pos == before) /* attributes are separated by space */
            return PF_ERR_PARSE;
        xml_attr a;
        a.name = r->s + r->pos;
        if ((a.name_len = read_name(r)) == 0)
            return PF_ERR_PARSE;
        skip_xml_space(r);
        if (r->pos >= r->len || r->s[r->pos] != '=')
            return PF_ERR_PARSE;
        r->pos++;
        skip_xml_space(r);
        if (!read_attr_value(r, &a.value, &a.value_len))
            return PF_ERR_PARSE;
        for (size_t i = 0; i < n; i++)
            if (attrs[i].name_len == a.name_len && !memcmp(attrs[i].name, a.name, a.name_len))
                return PF_ERR_PARSE; /* a duplicate attribute */
        if (n == XML_MAX_ATTRIBUTES)
            return PF_ERR_UNSUPPORTED;
        attrs[n++] = a;
    }
    bool empty = r->s[r->pos] == '/';
    r->pos += empty ? 2 : 1;
    if (r->depth == XML_MAX_DEPTH)
        return PF_ERR_PARSE;
    r->stack[r->depth].name = name;
    r->stack[r->depth].len = name_len;
    r->depth++;
    enum pf_status status = r->handler->start(r->handler->ctx, name, name_len, attrs, n);
    if (status == PF_OK && empty) {
        r->depth--;
        status = r->handler->end(r->handler->ctx);
    }
    return status;
}

static enum pf_status read_end_tag(xml_reader *r)
{
    r->pos += 2; /* "</" */
    const char *name = r->s + r->pos;
    size_t len = read_name(r);
    if (len == 0 || r->depth == 0 || len != r->stack[r->depth - 1].len ||
        memcmp(name, r->stack[r->depth - 1].name, len) != 0)
        return PF_ERR_PARSE;
    skip_xml_space(r);
    if (r->pos >= r->len || r->s[r->pos] != '>')
        return PF_ERR_PARSE;
    r->pos++;
    r->depth--;
    return r->handler->end(r->handler->ctx);
}

/* Character data up to the next '<' or '&'; "]]>" may not appear in it. */
static enum pf_status read_text(xml_reader *r)
{
    size_t start = r->pos;
    while (r->pos < r->len && r->s[r->pos] != '<' && r->s[r->pos] != '&') {
        if (starts(r, "]]>"))
            return PF_ERR_PARSE;
        size_t k = xml_char_at(r, r->pos);
        if (k == 0)
            return PF_ERR_PARSE;
        r->pos += k;
    }
    return r->handler->text(r->handler->ctx, r->s + start, r->pos - start);
}

/* The root element and what follows it; the document is valid UTF-8 by now. */
static enum pf_status xml_parse(xml_reader *r)
{
    enum pf_status status;
    if (r->len >= 3 && !memcmp(r->s, "\xef\xbb\xbf", 3))
        r->pos = 3;
    /* Prolog: declaration, comments, PIs, space; a DTD is refused. */
    for (;;) {
        skip_xml_space(r);
        if (r->pos >= r->len || r->s[r->pos] != '<')
            return PF_ERR_PARSE;
        if (starts(r, "<!DOCTYPE"))
            return PF_ERR_UNSUPPORTED;
        int misc = skip_misc(r);
        if (misc < 0)
            return PF_ERR_PARSE;
        if (misc == 0)
            break;
    }
    if ((status = read_start_tag(r)) != PF_OK)
        return status;
    while (r->depth > 0) {
        if (r->pos >= r->len)
            return PF_ERR_PARSE;
        if (r->s[r->pos] == '&') {
            char decoded[4];
            size_t n = read_reference(r, decoded);
            if (n == 0)
                return PF_ERR_PARSE;
            status = r->handler->text(r->handler->ctx, decoded, n);
        } else if (r->s[r->pos] != '<') {
            status = read_text(r);
        } else if (starts(r, "</")) {
            status = read_end_tag(r);
        } else if (starts(r, "<![CDATA[")) {
            r->pos += 9;
            size_t start = r->pos;
            if (!skip_past(r, "]]>", false))
                return PF_ERR_PARSE;
            status = r->handler->text(r->handler->ctx, r->s + start, r->pos - 3 - start);
        } else if (starts(r, "<!--") || starts(r, "<?")) {
            status = skip_misc(r) > 0 ? PF_OK : PF_ERR_PARSE;
        } else if (starts(r, "<!")) {
            status = PF_ERR_PARSE;
        } else {
            status = read_start_tag(r);
        }
        if (status != PF_OK)
            return status;
    }
    for (;;) {
        skip_xml_space(r);
        if (r->pos == r->len)
            return PF_OK;
        if (skip_misc(r) <= 0)
            return PF_ERR_PARSE;
    }
}

/* ---- imglab on the XML reader ------------------------------------------------------------ */

enum imglab_place { OTHER, DATASET, IMAGES, IMAGE, BOX, LABEL };

typedef struct imglab {
    pf_annotations *a;
    enum imglab_place stack[XML_MAX_DEPTH];
    size_t depth;
    pf_object_annotation box;
    size_t parts_attr; /* the box's parts='N' */
    char label[1024];  /* the label element's text, before trimming */
    size_t label_len;
} imglab;

static const xml_attr *find_attr(const xml_attr *attrs, size_t n, const char *name)
{
    for (size_t i = 0; i < n; i++)
        if (span_is(attrs[i].name, attrs[i].name_len, name))
            return &attrs[i];
    return NULL;
}

static bool attr_number(const xml_attr *a, double *out)
{
    const char *s = a->value;
    size_t len = a->value_len;
    trim(&s, &len);
    return pf__parse_number(s, len, out) && fabs(*out) <= MAX_COORDINATE;
}

static enum pf_status start_image(imglab *h, const xml_attr *attrs, size_t n)
{
    const xml_attr *file = find_attr(attrs, n, "file");
    const xml_attr *width = find_attr(attrs, n, "width");
    const xml_attr *height = find_attr(attrs, n, "height");
    const xml_attr *kind = find_attr(attrs, n, "kind");
    size_t w = 0, hgt = 0;
    double v;
    if (!file)
        return PF_ERR_PARSE;
    if (width && (!attr_number(width, &v) || !to_count(v, (double)UINT32_MAX, &w)))
        return PF_ERR_PARSE;
    if (height && (!attr_number(height, &v) || !to_count(v, (double)UINT32_MAX, &hgt)))
        return PF_ERR_PARSE;
    if (kind && kind->value_len >= TEXT_FIELD)
        return PF_ERR_UNSUPPORTED;
    enum pf_status status = add_image(h->a, file->value, file->value_len, w, hgt,
                                      kind ? kind->value : "", kind ? kind->value_len : 0, NULL);
    return status == PF_ERR_ARG ? PF_ERR_UNSUPPORTED : status;
}

static enum pf_status start_box(imglab *h, const xml_attr *attrs, size_t n)
{
    static const char *const sides[4] = {"left", "top", "width", "height"};
    memset(&h->box, 0, sizeof h->box);
    h->parts_attr = 0;
    h->label_len = 0;
    for (int k = 0; k < 4; k++) {
        const xml_attr *a = find_attr(attrs, n, sides[k]);
        if (!a || !attr_number(a, &h->box.box[k]) || (k >= 2 && h->box.box[k] < 0))
            return PF_ERR_PARSE;
    }
    const xml_attr *ignore = find_attr(attrs, n, "ignore");
    if (ignore) {
        const char *s = ignore->value;
        size_t len = ignore->value_len;
        trim(&s, &len);
        if (span_is(s, len, "1") || span_is(s, len, "true"))
            h->box.ignore = 1;
        else if (!span_is(s, len, "0") && !span_is(s, len, "false"))
            return PF_ERR_PARSE;
    }
    const xml_attr *parts = find_attr(attrs, n, "parts");
    double v;
    if (parts && (!attr_number(parts, &v) || !to_count(v, PF_MAX_PARTS, &h->parts_attr)))
        return PF_ERR_PARSE;
    return PF_OK;
}

static enum pf_status start_part(imglab *h, const xml_attr *attrs, size_t n)
{
    const xml_attr *name = find_attr(attrs, n, "name");
    const xml_attr *x = find_attr(attrs, n, "x"), *y = find_attr(attrs, n, "y");
    double px, py;
    if (!name || !x || !y || !attr_number(x, &px) || !attr_number(y, &py))
        return PF_ERR_PARSE;
    size_t index = 0;
    if (name->value_len == 0 || name->value_len > 3)
        return name->value_len == 0 ? PF_ERR_PARSE : PF_ERR_UNSUPPORTED;
    for (size_t i = 0; i < name->value_len; i++) {
        char c = name->value[i];
        if (c < '0' || c > '9')
            return PF_ERR_UNSUPPORTED; /* a named landmark ("nose"): not an index */
        index = index * 10 + (size_t)(c - '0');
    }
    if (index >= PF_MAX_PARTS)
        return PF_ERR_UNSUPPORTED;
    if (h->box.visible[index])
        return PF_ERR_PARSE; /* the same part twice, which dlib refuses too */
    h->box.visible[index] = 1;
    h->box.parts[index][0] = px;
    h->box.parts[index][1] = py;
    if (index + 1 > h->box.n_parts)
        h->box.n_parts = index + 1;
    return PF_OK;
}

static enum pf_status imglab_start(void *ctx, const char *name, size_t len,
                                   const xml_attr *attrs, size_t n)
{
    imglab *h = ctx;
    enum imglab_place parent = h->depth ? h->stack[h->depth - 1] : OTHER, place = OTHER;
    enum pf_status status = PF_OK;
    if (h->depth == 0) {
        if (!span_is(name, len, "dataset"))
            return PF_ERR_FORMAT;
        place = DATASET;
    } else if (parent == DATASET && span_is(name, len, "images")) {
        place = IMAGES;
    } else if (parent == IMAGES && span_is(name, len, "image")) {
        place = IMAGE;
        status = start_image(h, attrs, n);
    } else if (parent == IMAGE && span_is(name, len, "box")) {
        place = BOX;
        status = start_box(h, attrs, n);
    } else if (parent == BOX && span_is(name, len, "label")) {
        place = LABEL;
        h->label_len = 0;
    } else if (parent == BOX && span_is(name, len, "part")) {
        status = start_part(h, attrs, n);
    }
    h->stack[h->depth++] = place; /* the reader bounds the depth */
    return status;
}

static enum pf_status imglab_end(void *ctx)
{
    imglab *h = ctx;
    enum imglab_place place = h->stack[--h->depth];
    if (place == LABEL) {
        const char *s = h->label;
        size_t len = h->label_len;
        trim(&s, &len);
        if (!set_field(h->box.label, s, len))
            return PF_ERR_UNSUPPORTED;
    } else if (place == BOX) {
        if (h->parts_attr > h->box.n_parts)
            h->box.n_parts = h->parts_attr;
        return pf_annotations_add_object(h->a, h->a->n_images - 1, &h->box);
    }
    return PF_OK;
}

static enum pf_status imglab_text(void *ctx, const char *s, size_t len)
{
    imglab *h = ctx;
    if (h->depth == 0 || h->stack[h->depth - 1] != LABEL)
        return PF_OK;
    if (len > sizeof h->label - h->label_len)
        return PF_ERR_UNSUPPORTED;
    memcpy(h->label + h->label_len, s, len);
    h->label_len += len;
    return PF_OK;
}

/* The encoding named by an XML declaration at the start of the text: 0 UTF-8 (or none),
 * 1 ISO-8859-1, -1 another. Only looks; the parser checks the declaration's syntax. */
static int declared_encoding(const char *s, size_t len)
{
    size_t pos = len >= 3 && !memcmp(s, "\xef\xbb\xbf", 3) ? 3 : 0;
    if (len - pos < 6 || memcmp(s + pos, "<?xml", 5) != 0 || !is_space(s[pos + 5]))
        return 0;
    size_t end = pos;
    while (end + 1 < len && !(s[end] == '?' && s[end + 1] == '>'))
        end++;
    for (size_t i = pos; i + 8 <= end; i++) {
        if (memcmp(s + i, "encoding", 8) != 0)
            continue;
        size_t j = i + 8;
        while (j < end && (is_space(s[j]) || s[j] == '='))
            j++;
        if (j >= end || (s[j] != '"' && s[j] != '\''))
            return -1;
        size_t start = ++j;
        while (j < end && s[j] != s[start - 1])
            j++;
        char name[16] = {0};
        if (j - start >= sizeof name)
            return -1;
        for (size_t k = start; k < j; k++)
            name[k - start] = (char)(s[k] >= 'A' && s[k] <= 'Z' ? s[k] - 'A' + 'a' : s[k]);
        if (!strcmp(name, "utf-8") || !strcmp(name, "utf8") || !strcmp(name, "us-ascii") ||
            !strcmp(name, "ascii"))
            return 0;
        if (!strcmp(name, "iso-8859-1") || !strcmp(name, "iso8859-1") ||
            !strcmp(name, "latin1") || !strcmp(name, "latin-1") || !strcmp(name, "iso_8859-1"))
            return 1;
        return -1;
    }
    return 0;
}

static enum pf_status load_imglab(const char *text, size_t len, pf_annotations *a)
{
    char *latin1_as_utf8 = NULL;
    /* Valid UTF-8 is read as such whatever the declaration says (dlib declares ISO-8859-1 but
     * writes file names' bytes as they are). Otherwise it must be declared ISO-8859-1, whose
     * bytes are code points. */
    if (!pf__utf8_valid(text, len)) {
        int encoding = declared_encoding(text, len);
        if (encoding != 1)
            return encoding < 0 ? PF_ERR_UNSUPPORTED : PF_ERR_PARSE;
        size_t grown;
        if (!pf__mul_size(len, 2, &grown) || !(latin1_as_utf8 = malloc(grown + 1)))
            return PF_ERR_NOMEM;
        size_t k = 0;
        for (size_t i = 0; i < len; i++)
            k += pf__utf8_encode((unsigned char)text[i], latin1_as_utf8 + k);
        text = latin1_as_utf8;
        len = k;
    }
    enum pf_status status = PF_ERR_NOMEM;
    xml_reader *r = calloc(1, sizeof *r);
    imglab *h = calloc(1, sizeof *h);
    if (r && h && (r->scratch = malloc(len + 1))) {
        xml_handler handler = {imglab_start, imglab_end, imglab_text, h};
        h->a = a;
        r->s = text;
        r->len = len;
        r->handler = &handler;
        status = xml_parse(r);
    }
    if (r)
        free(r->scratch);
    free(r);
    free(h);
    free(latin1_as_utf8);
    return status;
}

/* ---- the real-rubik JSON ----------------------------------------------------------------- */

static enum pf_status json_cube(pf_annotations *a, const pf__json *cube)
{
    const pf__json *corners = pf__json_get(cube, "corners");
    const pf__json *visible = pf__json_get(cube, "visible");
    const pf__json *label = pf__json_get(cube, "label");
    if (pf__json_type_of(cube) != PF__JSON_OBJECT || pf__json_type_of(corners) != PF__JSON_ARRAY)
        return PF_ERR_PARSE;
    if (pf__json_count(corners) > PF_MAX_PARTS)
        return PF_ERR_UNSUPPORTED;
    if (visible && (pf__json_type_of(visible) != PF__JSON_ARRAY ||
                    pf__json_count(visible) != pf__json_count(corners)))
        return PF_ERR_PARSE;
    pf_object_annotation o = {0};
    if (label) {
        size_t len;
        const char *s = pf__json_string(label, &len);
        if (!s)
            return PF_ERR_PARSE;
        trim(&s, &len); /* as the imglab reader does: the same label either way */
        if (!set_field(o.label, s, len))
            return PF_ERR_UNSUPPORTED;
    } else {
        strcpy(o.label, "cube");
    }
    o.n_parts = pf__json_count(corners);
    const pf__json *c = pf__json_child(corners), *v = pf__json_child(visible);
    for (size_t i = 0; i < o.n_parts; i++, c = pf__json_next(c), v = pf__json_next(v)) {
        bool seen = true;
        if (v && !pf__json_bool(v, &seen))
            return PF_ERR_PARSE;
        if (pf__json_type_of(c) == PF__JSON_NULL)
            continue; /* no position: missing whatever "visible" says */
        double x, y;
        if (pf__json_type_of(c) != PF__JSON_ARRAY || pf__json_count(c) != 2 ||
            !pf__json_number(pf__json_at(c, 0), &x) || !pf__json_number(pf__json_at(c, 1), &y) ||
            fabs(x) > MAX_COORDINATE || fabs(y) > MAX_COORDINATE)
            return PF_ERR_PARSE;
        o.parts[i][0] = x;
        o.parts[i][1] = y;
        o.visible[i] = seen;
    }
    return pf_annotations_add_object(a, a->n_images - 1, &o);
}

static enum pf_status json_image(pf_annotations *a, const pf__json *image)
{
    const pf__json *file = pf__json_get(image, "file");
    const pf__json *width = pf__json_get(image, "width");
    const pf__json *height = pf__json_get(image, "height");
    const pf__json *kind = pf__json_get(image, "kind");
    const pf__json *cubes = pf__json_get(image, "cubes");
    size_t file_len, kind_len = 0, w = 0, h = 0;
    const char *file_s = pf__json_string(file, &file_len), *kind_s = "";
    double v;
    if (pf__json_type_of(image) != PF__JSON_OBJECT || !file_s)
        return PF_ERR_PARSE;
    if (width && (!pf__json_number(width, &v) || !to_count(v, (double)UINT32_MAX, &w)))
        return PF_ERR_PARSE;
    if (height && (!pf__json_number(height, &v) || !to_count(v, (double)UINT32_MAX, &h)))
        return PF_ERR_PARSE;
    if (kind && !(kind_s = pf__json_string(kind, &kind_len)))
        return PF_ERR_PARSE;
    if (kind_len >= TEXT_FIELD)
        return PF_ERR_UNSUPPORTED;
    if (cubes && pf__json_type_of(cubes) != PF__JSON_ARRAY)
        return PF_ERR_PARSE;
    enum pf_status status = add_image(a, file_s, file_len, w, h, kind_s, kind_len, NULL);
    for (const pf__json *c = pf__json_child(cubes); c && status == PF_OK; c = pf__json_next(c))
        status = json_cube(a, c);
    return status;
}

static enum pf_status load_json(const char *text, size_t len, pf_annotations *a)
{
    pf__json_doc *doc;
    enum pf_status status = pf__json_parse(text, len, PF__JSON_DEFAULT_DEPTH, &doc);
    if (status != PF_OK)
        return status;
    const pf__json *images = pf__json_get(pf__json_root(doc), "images");
    if (pf__json_type_of(images) != PF__JSON_ARRAY)
        status = pf__json_type_of(pf__json_root(doc)) == PF__JSON_OBJECT ? PF_ERR_PARSE
                                                                         : PF_ERR_FORMAT;
    for (const pf__json *im = pf__json_child(images); im && status == PF_OK; im = pf__json_next(im))
        status = json_image(a, im);
    pf__json_free(doc);
    return status;
}

/* ---- loading ----------------------------------------------------------------------------- */

enum pf_status pf_annotations_load_buffer(const void *data, size_t size, pf_annotations **out)
{
    if (!out)
        return PF_ERR_NULL;
    *out = NULL;
    if (!data)
        return PF_ERR_NULL;
    if (size > PF_ANNOTATIONS_MAX_BYTES)
        return PF_ERR_SIZE;
    const char *text = data;
    size_t pos = size >= 3 && !memcmp(text, "\xef\xbb\xbf", 3) ? 3 : 0;
    while (pos < size && is_space(text[pos]))
        pos++;
    if (pos == size)
        return size == 0 ? PF_ERR_FORMAT : PF_ERR_PARSE;
    if (text[pos] != '<' && text[pos] != '{')
        return PF_ERR_FORMAT;
    pf_annotations *a;
    enum pf_status status = pf_annotations_new(&a);
    if (status != PF_OK)
        return status;
    status = text[pos] == '<' ? load_imglab(text, size, a) : load_json(text, size, a);
    if (status != PF_OK) {
        pf_annotations_free(a);
        return status;
    }
    *out = a;
    return PF_OK;
}

enum pf_status pf_annotations_load_file(const char *path, pf_annotations **out)
{
    if (!out)
        return PF_ERR_NULL;
    *out = NULL;
    if (!path)
        return PF_ERR_NULL;
    /* One byte beyond the limit tells a file that is too large (the buffer loader says so). */
    char *buf;
    size_t len;
    enum pf_status status = pf__read_file(path, PF_ANNOTATIONS_MAX_BYTES + 1, &buf, &len);
    if (status != PF_OK)
        return status;
    status = pf_annotations_load_buffer(buf, len, out);
    free(buf);
    return status;
}

/* ---- writing imglab ---------------------------------------------------------------------- */

/* Output goes to a buffer (or only counted), or to a file. */
typedef struct sink {
    char *buf;
    size_t cap, len;
    FILE *file;
    bool failed;
} sink;

static void put(sink *s, const char *text, size_t n)
{
    if (s->file) {
        if (!s->failed && fwrite(text, 1, n, s->file) != n)
            s->failed = true;
    } else if (s->buf && s->len <= s->cap && n <= s->cap - s->len) {
        memcpy(s->buf + s->len, text, n);
    }
    if (s->len > SIZE_MAX - n)
        s->failed = true;
    else
        s->len += n;
}

static void puts_(sink *s, const char *text)
{
    put(s, text, strlen(text));
}

/* A string escaped for a single-quoted attribute or for text; false if XML cannot hold it. */
static bool put_escaped(sink *s, const char *text)
{
    size_t len = strlen(text);
    if (!pf__utf8_valid(text, len))
        return false;
    for (size_t i = 0; i < len; i++) {
        unsigned char c = (unsigned char)text[i];
        switch (c) {
        case '&': puts_(s, "&amp;"); break;
        case '<': puts_(s, "&lt;"); break;
        case '>': puts_(s, "&gt;"); break;
        case '\'': puts_(s, "&apos;"); break;
        case '"': puts_(s, "&quot;"); break;
        case '\t': puts_(s, "&#9;"); break; /* as references they survive normalisation */
        case '\n': puts_(s, "&#10;"); break;
        default:
            if (c < 0x20)
                return false;
            put(s, text + i, 1);
        }
    }
    return true;
}

static bool put_number(sink *s, double v, unsigned flags)
{
    char text[PF__NUMBER_CHARS];
    if (!isfinite(v) || fabs(v) > MAX_COORDINATE)
        return false;
    if (flags & PF_IMGLAB_INTEGER)
        v = floor(v + 0.5);
    put(s, text, pf__format_number(v == 0 ? 0 : v, text)); /* no "-0" */
    return true;
}

static bool put_attr_number(sink *s, const char *name, double v, unsigned flags)
{
    puts_(s, " ");
    puts_(s, name);
    puts_(s, "='");
    bool ok = put_number(s, v, flags);
    puts_(s, "'");
    return ok;
}

static bool write_object(sink *s, const pf_object_annotation *o, unsigned flags)
{
    if (!object_valid(o))
        return false;
    bool ok = true;
    puts_(s, "    <box");
    ok &= put_attr_number(s, "top", o->box[1], flags);
    ok &= put_attr_number(s, "left", o->box[0], flags);
    ok &= put_attr_number(s, "width", o->box[2], flags);
    ok &= put_attr_number(s, "height", o->box[3], flags);
    if (o->ignore)
        puts_(s, " ignore='1'");
    if (o->n_parts > 0)
        ok &= put_attr_number(s, "parts", (double)o->n_parts, 0);
    if (o->label[0] == '\0' && o->n_parts == 0) {
        puts_(s, "/>\n");
        return ok;
    }
    puts_(s, ">\n");
    if (o->label[0]) {
        puts_(s, "      <label>");
        ok &= put_escaped(s, o->label);
        puts_(s, "</label>\n");
    }
    for (size_t i = 0; i < o->n_parts; i++) {
        if (!o->visible[i])
            continue;
        char name[24];
        snprintf(name, sizeof name, "%zu", i);
        puts_(s, "      <part name='");
        puts_(s, name);
        puts_(s, "'");
        ok &= put_attr_number(s, "x", o->parts[i][0], flags);
        ok &= put_attr_number(s, "y", o->parts[i][1], flags);
        puts_(s, "/>\n");
    }
    puts_(s, "    </box>\n");
    return ok;
}

/* The whole document into the sink; PF_ERR_ARG if the annotations cannot be written. */
static enum pf_status write_imglab(sink *s, const pf_annotations *a, unsigned flags)
{
    bool ok = true;
    puts_(s, "<?xml version='1.0' encoding='UTF-8'?>\n<dataset>\n<name>partfit annotations</name>\n"
             "<comment>Written by partfit " PF_VERSION_STRING ".</comment>\n<images>\n");
    for (size_t i = 0; i < a->n_images && ok; i++) {
        const pf_image_annotation *im = &a->images[i];
        puts_(s, "  <image file='");
        ok &= im->file && put_escaped(s, im->file);
        puts_(s, "'");
        if (im->width > 0 && im->height > 0) {
            ok &= put_attr_number(s, "width", (double)im->width, 0);
            ok &= put_attr_number(s, "height", (double)im->height, 0);
        }
        ok &= memchr(im->kind, '\0', sizeof im->kind) != NULL;
        if (ok && im->kind[0]) {
            puts_(s, " kind='");
            ok &= put_escaped(s, im->kind);
            puts_(s, "'");
        }
        puts_(s, ">\n");
        ok &= im->n_objects == 0 || im->objects;
        for (size_t j = 0; j < im->n_objects && ok; j++)
            ok &= write_object(s, &im->objects[j], flags);
        puts_(s, "  </image>\n");
    }
    puts_(s, "</images>\n</dataset>\n");
    if (!ok)
        return PF_ERR_ARG;
    return s->failed ? (s->file ? PF_ERR_IO : PF_ERR_SIZE) : PF_OK;
}

static enum pf_status check_write_args(const pf_annotations *a, unsigned flags)
{
    if (!a)
        return PF_ERR_NULL;
    if ((flags & ~PF_IMGLAB_INTEGER) != 0 || (a->n_images > 0 && !a->images))
        return PF_ERR_ARG;
    return PF_OK;
}

enum pf_status pf_annotations_imglab_size(const pf_annotations *a, unsigned flags, size_t *size)
{
    enum pf_status status = check_write_args(a, flags);
    if (status != PF_OK || !size)
        return status != PF_OK ? status : PF_ERR_NULL;
    sink s = {0};
    if ((status = write_imglab(&s, a, flags)) == PF_OK)
        *size = s.len;
    return status;
}

enum pf_status pf_annotations_imglab_buffer(const pf_annotations *a, unsigned flags, void *buffer,
                                            size_t capacity, size_t *written)
{
    size_t size;
    if (!buffer || !written)
        return PF_ERR_NULL;
    enum pf_status status = pf_annotations_imglab_size(a, flags, &size);
    if (status != PF_OK)
        return status;
    if (size > capacity)
        return PF_ERR_SIZE;
    sink s = {buffer, capacity, 0, NULL, false};
    if ((status = write_imglab(&s, a, flags)) == PF_OK)
        *written = s.len;
    return status;
}

enum pf_status pf_annotations_save_imglab(const pf_annotations *a, unsigned flags,
                                          const char *path)
{
    size_t size;
    if (!path)
        return PF_ERR_NULL;
    enum pf_status status = pf_annotations_imglab_size(a, flags, &size); /* checks first */
    if (status != PF_OK)
        return status;
    FILE *f = fopen(path, "wb");
    if (!f)
        return PF_ERR_IO;
    sink s = {NULL, 0, 0, f, false};
    status = write_imglab(&s, a, flags);
    if (fclose(f) != 0 && status == PF_OK)
        status = PF_ERR_IO;
    if (status != PF_OK)
        remove(path);
    return status;
}
