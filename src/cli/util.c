/* Small helpers every subcommand shares. */
#include <math.h>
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

double cli_cube_level_scale(const double (*corners)[2], const unsigned char *visible,
                            double train_size, size_t width, size_t height)
{
    int n_visible = 0;
    double size = 0;
    for (int a = 0; a < 7; a++) {
        n_visible += visible[a] != 0;
        for (int b = a + 1; b < 7; b++)
            size = fmax(size, hypot(corners[a][0] - corners[b][0], corners[a][1] - corners[b][1]));
    }
    double scale = train_size / size;
    if (n_visible < 5 || !(scale <= 4))
        return 0;
    if (lround((double)width * scale) < 16 || lround((double)height * scale) < 16)
        return 0;
    return scale;
}
