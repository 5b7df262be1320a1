/*
 * A small, strict JSON reader (RFC 8259) for the core's and the tool's inputs. Private: not
 * installed, not part of the API.
 *
 * Strict means: exactly one value, UTF-8 only (a leading byte-order mark is skipped), no
 * comments, no trailing commas, no NaN or Infinity, numbers that overflow a double rejected,
 * strings without control characters, lone surrogates or NUL (\u0000), nesting at most
 * max_depth deep. Anything else is PF_ERR_PARSE.
 *
 * A document is one allocation of values plus one of strings; the values handed out point into
 * it and live until pf__json_free(). Members of an object keep the file's order; a duplicate key
 * is allowed and pf__json_get() finds the first.
 *
 *     pf__json_doc *doc;
 *     if (pf__json_parse(text, len, PF__JSON_DEFAULT_DEPTH, &doc) == PF_OK) {
 *         const pf__json *list = pf__json_get(pf__json_root(doc), "candidates");
 *         for (const pf__json *c = pf__json_child(list); c; c = pf__json_next(c)) ...
 *         pf__json_free(doc);
 *     }
 */
#ifndef PF_JSON_H
#define PF_JSON_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "partfit.h"

#define PF__JSON_DEFAULT_DEPTH 64
#define PF__JSON_MAX_DEPTH 1000 /* the parser recurses: a hard cap on what callers may ask */

typedef enum pf__json_type {
    PF__JSON_NULL = 0,
    PF__JSON_BOOL,
    PF__JSON_NUMBER,
    PF__JSON_STRING,
    PF__JSON_ARRAY,
    PF__JSON_OBJECT
} pf__json_type;

typedef struct pf__json pf__json;
typedef struct pf__json_doc pf__json_doc;

/* Parses len bytes (no terminating NUL needed). PF_ERR_NULL, PF_ERR_ARG (max_depth 0 or above
 * PF__JSON_MAX_DEPTH), PF_ERR_PARSE, PF_ERR_NOMEM; *out is NULL on failure. */
enum pf_status pf__json_parse(const void *text, size_t len, size_t max_depth, pf__json_doc **out);
void pf__json_free(pf__json_doc *doc);

const pf__json *pf__json_root(const pf__json_doc *doc);

/* Accessors accept NULL (giving NULL, 0 or false), so lookups can be chained. */
pf__json_type pf__json_type_of(const pf__json *value); /* PF__JSON_NULL for NULL */
size_t pf__json_count(const pf__json *value);  /* elements or members; 0 for scalars */
const pf__json *pf__json_child(const pf__json *value); /* first element or member value */
const pf__json *pf__json_next(const pf__json *value);  /* next sibling, NULL after the last */
const char *pf__json_key(const pf__json *member);      /* an object member's key, else NULL */
const pf__json *pf__json_get(const pf__json *object, const char *key);
const pf__json *pf__json_at(const pf__json *array, size_t index); /* O(index) */
bool pf__json_number(const pf__json *value, double *out);
bool pf__json_bool(const pf__json *value, bool *out);
/* A string's bytes, NUL-terminated (no NUL inside); *len may be NULL. NULL unless a string. */
const char *pf__json_string(const pf__json *value, size_t *len);

/* Shared with the other text readers. */

/* A number in JSON's grammar, exactly the len bytes at s, finite, into *out (independent of the
 * C locale). */
bool pf__parse_number(const char *s, size_t len, double *out);

/* The shortest decimal (15 to 17 significant digits) that pf__parse_number() reads back as v,
 * in JSON's grammar with '.' whatever the C locale; v must be finite. out has room for
 * PF__NUMBER_CHARS bytes; returns the length (a NUL follows). */
#define PF__NUMBER_CHARS 32
size_t pf__format_number(double v, char *out);

/* Decodes one UTF-8 character of the n >= 1 bytes at s: returns its length (1-4) and the code
 * point, or 0 for an invalid sequence (overlong, surrogate, above U+10FFFF, truncated). */
size_t pf__utf8_decode(const unsigned char *s, size_t n, uint32_t *code_point);
/* Encodes a code point (<= U+10FFFF, not a surrogate) into out[4]; returns its length. */
size_t pf__utf8_encode(uint32_t code_point, char *out);
/* Is the whole of s[0..n) valid UTF-8? */
bool pf__utf8_valid(const char *s, size_t n);

#endif
