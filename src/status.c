/* Status strings, version, and the allocation helpers every stage shares. */
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "internal.h"

const char *pf_version(void)
{
    return PF_VERSION_STRING;
}

const char *pf_status_str(enum pf_status status)
{
    switch (status) {
    case PF_OK: return "success";
    case PF_ERR_NULL: return "a required pointer argument is NULL";
    case PF_ERR_ARG: return "an argument is out of range or not a finite number";
    case PF_ERR_SIZE: return "a size is zero, too large, overflows or does not fit";
    case PF_ERR_NOMEM: return "out of memory";
    case PF_ERR_FORMAT: return "unknown pixel format or wrong kind of data";
    case PF_ERR_PARSE: return "malformed, truncated or invalid file or buffer";
    case PF_ERR_IO: return "a file could not be opened, read or written";
    case PF_ERR_UNSUPPORTED: return "valid input that partfit does not support";
    case PF_ERR_DEGENERATE: return "too few points or a degenerate configuration";
    case PF_ERR_MISMATCH: return "parts that must agree do not (e.g. feature dimension and model)";
    case PF_ERR_NOT_FOUND: return "the requested item does not exist";
    case PF_ERR_LIMIT: return "a work limit was reached before the answer";
    case PF_STATUS_COUNT_: break;
    }
    return "unknown status";
}

void *pf__calloc(size_t n, size_t size)
{
    size_t bytes;
    if (!pf__mul_size(n, size, &bytes) || bytes == 0)
        return NULL;
    return calloc(n, size);
}

void *pf__malloc(size_t n, size_t size)
{
    size_t bytes;
    if (!pf__mul_size(n, size, &bytes) || bytes == 0)
        return NULL;
    return malloc(bytes);
}

double pf__now_ms(void)
{
    struct timespec t;
    if (timespec_get(&t, TIME_UTC) != TIME_UTC)
        return 0;
    return (double)t.tv_sec * 1e3 + (double)t.tv_nsec * 1e-6;
}

enum pf_status pf__read_file(const char *path, size_t max_bytes, char **data, size_t *size)
{
    FILE *f = fopen(path, "rb");
    if (!f)
        return PF_ERR_IO;
    size_t cap = 1 << 16, len = 0;
    char *buf = malloc(cap + 1);
    enum pf_status status = buf ? PF_OK : PF_ERR_NOMEM;
    while (status == PF_OK) {
        if (len == cap) {
            if (cap >= max_bytes) {
                status = PF_ERR_SIZE;
                break;
            }
            size_t bigger_cap = cap > max_bytes / 2 ? max_bytes : cap * 2;
            char *bigger = realloc(buf, bigger_cap + 1);
            if (!bigger) {
                status = PF_ERR_NOMEM;
                break;
            }
            buf = bigger;
            cap = bigger_cap;
        }
        size_t got = fread(buf + len, 1, cap - len, f);
        len += got;
        if (got == 0) {
            if (ferror(f))
                status = PF_ERR_IO;
            break;
        }
    }
    fclose(f);
    if (status != PF_OK) {
        free(buf);
        return status;
    }
    buf[len] = '\0';
    *data = buf;
    *size = len;
    return PF_OK;
}

enum pf_status pf__write_file(const char *path, const void *data, size_t size)
{
    FILE *f = fopen(path, "wb");
    if (!f)
        return PF_ERR_IO;
    size_t put = fwrite(data, 1, size, f);
    if (fclose(f) != 0 || put != size) {
        remove(path);
        return PF_ERR_IO;
    }
    return PF_OK;
}
