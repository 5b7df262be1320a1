/* Small helpers every subcommand shares. */
#include <stdio.h>
#include <stdlib.h>

#include "cli.h"

int cli_fail(const char *cmd, const char *what, enum pf_status status)
{
    fprintf(stderr, "partfit %s: %s: %s\n", cmd, what, pf_status_str(status));
    return 1;
}

int cli_parse_xy(const char *text, size_t *x, size_t *y)
{
    char *end;
    if (!text || text[0] == '-')
        return -1;
    unsigned long long a = strtoull(text, &end, 10);
    if (end == text || *end != ',' || end[1] == '-')
        return -1;
    const char *second = end + 1;
    unsigned long long b = strtoull(second, &end, 10);
    if (end == second || *end != '\0')
        return -1;
    *x = (size_t)a;
    *y = (size_t)b;
    return 0;
}
