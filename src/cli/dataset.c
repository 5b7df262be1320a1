/* Training images for the corner detector: annotated files and synthetic scenes, brought to
 * the training scale (cubes of about --size pixels). Shared by train-corners and features. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"
#include "dataset.h"

/* The longest distance between two of an object's visible parts: the size partfit's scale
 * rule uses everywhere (pf_synth's too). */
double cli_object_size(const double (*parts)[2], const unsigned char *visible, size_t n)
{
    double best = 0;
    for (size_t i = 0; i < n; i++)
        for (size_t j = i + 1; j < n; j++)
            if (visible[i] && visible[j])
                best = fmax(best, hypot(parts[i][0] - parts[j][0], parts[i][1] - parts[j][1]));
    return best;
}

static int add_image(cli_dataset *d, pf_image *intensity, const double *corners, size_t n_corners,
                     const double *avoid, size_t n_avoid, double cube_size)
{
    if (d->n == d->cap) {
        size_t cap = d->cap ? 2 * d->cap : 64;
        cli_dataset_item *items = realloc(d->items, cap * sizeof *items);
        if (!items)
            return -1;
        d->items = items;
        d->cap = cap;
    }
    cli_dataset_item *it = &d->items[d->n];
    memset(it, 0, sizeof *it);
    it->intensity = intensity;
    it->points = malloc((2 * (n_corners + n_avoid) + 2) * sizeof(double));
    if (!it->points)
        return -1;
    memcpy(it->points, corners, 2 * n_corners * sizeof(double));
    memcpy(it->points + 2 * n_corners, avoid, 2 * n_avoid * sizeof(double));
    it->n_corners = n_corners;
    it->n_avoid = n_avoid;
    it->cube_size = cube_size;
    d->n++;
    return 0;
}

/* Resizes by about `scale` and adds, the points mapped with the pixels (pixel centres to pixel
 * centres, by each axis' exact ratio). */
static int add_scaled(cli_dataset *d, pf_image *full, double scale, double *corners, size_t nc,
                      double *avoid, size_t na, double cube_size)
{
    size_t w = (size_t)lround((double)full->width * scale), h = (size_t)lround((double)full->height * scale);
    w = w ? w : 1;
    h = h ? h : 1;
    const double rx = (double)w / (double)full->width, ry = (double)h / (double)full->height;
    pf_image *small = full;
    if (w != full->width || h != full->height) {
        enum pf_status st = pf_image_resize(full, w, h, &small);
        pf_image_free(full);
        if (st != PF_OK) {
            fprintf(stderr, "partfit: resizing a training image: %s\n", pf_status_str(st));
            return -1;
        }
    }
    for (size_t i = 0; i < nc; i++) {
        corners[2 * i] = (corners[2 * i] + 0.5) * rx - 0.5;
        corners[2 * i + 1] = (corners[2 * i + 1] + 0.5) * ry - 0.5;
    }
    for (size_t i = 0; i < na; i++) {
        avoid[2 * i] = (avoid[2 * i] + 0.5) * rx - 0.5;
        avoid[2 * i + 1] = (avoid[2 * i + 1] + 0.5) * ry - 0.5;
    }
    return add_image(d, small, corners, nc, avoid, na, cube_size * rx);
}

/* The median of n values (sorted in place); 0 for none. */
static double median_of(double *v, size_t n)
{
    for (size_t a = 1; a < n; a++)
        for (size_t b = a; b > 0 && v[b - 1] > v[b]; b--) {
            double t = v[b];
            v[b] = v[b - 1];
            v[b - 1] = t;
        }
    return n ? v[n / 2] : 0;
}

/* "PATH" or "PATH:FIRST-LAST" (1-based, inclusive). */
static int parse_spec(const char *spec, char **path, size_t *first, size_t *last)
{
    const char *colon = strrchr(spec, ':');
    *first = 1;
    *last = (size_t)-1;
    size_t len = strlen(spec);
    if (colon) {
        unsigned long a, b;
        char tail;
        if (sscanf(colon + 1, "%lu-%lu%c", &a, &b, &tail) == 2 && a >= 1 && b >= a) {
            *first = a;
            *last = b;
            len = (size_t)(colon - spec);
        }
    }
    *path = malloc(len + 1);
    if (!*path)
        return -1;
    memcpy(*path, spec, len);
    (*path)[len] = '\0';
    return 0;
}

int cli_dataset_add_file(cli_dataset *d, const char *spec, double target_size)
{
    char *path;
    size_t first, last;
    if (parse_spec(spec, &path, &first, &last) != 0)
        return -1;
    pf_annotations *ann;
    enum pf_status st = pf_annotations_load_file(path, &ann);
    if (st != PF_OK) {
        fprintf(stderr, "partfit: %s: %s\n", path, pf_status_str(st));
        free(path);
        return -1;
    }
    const char *slash = strrchr(path, '/');
    size_t dir_len = slash ? (size_t)(slash - path) + 1 : 0;
    int rc = 0;
    for (size_t i = first - 1; i < ann->n_images && i < last && rc == 0; i++) {
        const pf_image_annotation *ia = &ann->images[i];
        char *file = malloc(dir_len + strlen(ia->file) + 1);
        if (!file) {
            rc = -1;
            break;
        }
        if (ia->file[0] == '/')
            strcpy(file, ia->file);
        else {
            memcpy(file, path, dir_len);
            strcpy(file + dir_len, ia->file);
        }
        cli_image img;
        rc = cli_image_load(file, &img);
        free(file);
        if (rc != 0)
            break;
        pf_image_view view = cli_image_view(&img);
        pf_image *intensity;
        st = pf_intensity(&view, &intensity);
        cli_image_release(&img);
        if (st != PF_OK) {
            fprintf(stderr, "partfit: %s: %s\n", ia->file, pf_status_str(st));
            rc = -1;
            break;
        }
        /* Cube corners are positives; every other object's parts (impossible figures) and
         * hidden corners are kept clear of. */
        double corners[2 * PF_MAX_PARTS * 8], avoid[2 * PF_MAX_PARTS * 8];
        size_t nc = 0, na = 0;
        double sizes[64];
        size_t n_sizes = 0;
        for (size_t o = 0; o < ia->n_objects && o < 8; o++) {
            const pf_object_annotation *ob = &ia->objects[o];
            int is_cube = strcmp(ob->label, "impossible") != 0;
            for (size_t k = 0; k < ob->n_parts; k++) {
                double *dst = is_cube && ob->visible[k] ? &corners[2 * nc++] : &avoid[2 * na++];
                dst[0] = ob->parts[k][0];
                dst[1] = ob->parts[k][1];
            }
            double size = cli_object_size((const double(*)[2])ob->parts, ob->visible, ob->n_parts);
            if (is_cube && size > 0 && n_sizes < 64)
                sizes[n_sizes++] = size;
        }
        double scale = 1, median = median_of(sizes, n_sizes);
        if (target_size > 0 && median > 0)
            scale = target_size / median; /* the median cube size becomes the target size */
        rc = add_scaled(d, intensity, scale, corners, nc, avoid, na, median);
    }
    pf_annotations_free(ann);
    free(path);
    return rc;
}

int cli_dataset_add_synth(cli_dataset *d, size_t n, uint64_t seed, double target_size, int clutter)
{
    pf_synth_params sp;
    pf_synth_params_default(&sp);
    sp.width = 320;
    sp.height = 240;
    /* No clutter unless asked: its box-like shapes carry corners the truth does not list,
     * which are learnt (and mined) as negatives (measured worse: README, "How much the
     * training draw matters"). Cubes at about the target size, 0.75 to 1.3 times it. */
    if (!clutter)
        sp.effects &= ~PF_SYNTH_CLUTTER;
    if (target_size > 0) {
        sp.min_size = 0.75 * target_size / (double)sp.height;
        sp.max_size = 1.3 * target_size / (double)sp.height;
    }
    uint8_t *pixels = malloc(sp.width * sp.height);
    if (!pixels)
        return -1;
    int rc = 0;
    for (size_t i = 0; i < n && rc == 0; i++) {
        pf_synth_truth truth;
        enum pf_status st = pf_synth_render(&sp, seed + i, PF_GRAY8, pixels, sp.width, &truth);
        pf_image *intensity = NULL;
        pf_image_view view = {pixels, sp.width, sp.height, sp.width, PF_GRAY8};
        if (st == PF_OK)
            st = pf_intensity(&view, &intensity);
        if (st != PF_OK) {
            fprintf(stderr, "partfit: synthetic scene %zu: %s\n", i, pf_status_str(st));
            rc = -1;
            break;
        }
        double corners[2 * 7 * PF_SYNTH_MAX_OBJECTS], avoid[2 * 7 * PF_SYNTH_MAX_OBJECTS];
        double sizes[PF_SYNTH_MAX_OBJECTS];
        size_t nc = 0, na = 0, n_sizes = 0;
        for (size_t o = 0; o < truth.n_objects; o++) {
            if (truth.objects[o].is_cube)
                sizes[n_sizes++] = truth.objects[o].size;
            for (int k = 0; k < 7; k++) {
                int positive = truth.objects[o].is_cube && truth.objects[o].visible[k];
                double *dst = positive ? &corners[2 * nc++] : &avoid[2 * na++];
                dst[0] = truth.objects[o].corners[k][0];
                dst[1] = truth.objects[o].corners[k][1];
            }
        }
        rc = add_image(d, intensity, corners, nc, avoid, na, median_of(sizes, n_sizes));
        if (rc == 0)
            d->items[d->n - 1].synthetic = 1;
    }
    free(pixels);
    return rc;
}

size_t cli_dataset_views(const cli_dataset *d, pf_corner_image *out)
{
    for (size_t i = 0; i < d->n; i++) {
        const cli_dataset_item *it = &d->items[i];
        out[i].intensity = it->intensity;
        out[i].corners = it->points;
        out[i].n_corners = it->n_corners;
        out[i].avoid = it->points + 2 * it->n_corners;
        out[i].n_avoid = it->n_avoid;
        out[i].fresh = it->synthetic;
        out[i].cube_size = it->cube_size;
    }
    return d->n;
}

/* Options every command that reads training images shares; returns 1 if argv[*i] was one. */
int cli_dataset_option(int argc, char **argv, int *i, cli_dataset_options *o)
{
    const char *a = argv[*i], *v = *i + 1 < argc ? argv[*i + 1] : NULL;
    if (!strcmp(a, "--synth-clutter")) {
        o->synth_clutter = 1;
        return 1;
    }
    if (!v)
        return 0;
    if (!strcmp(a, "--data")) {
        if (o->n_data < sizeof o->data / sizeof o->data[0])
            o->data[o->n_data++] = v;
    } else if (!strcmp(a, "--synth"))
        o->synth = strtoul(v, NULL, 10);
    else if (!strcmp(a, "--synth-seed"))
        o->synth_seed = strtoull(v, NULL, 10);
    else if (!strcmp(a, "--size"))
        o->size = atof(v);
    else
        return 0;
    (*i)++;
    return 1;
}

int cli_dataset_load(const cli_dataset_options *o, cli_dataset *d)
{
    memset(d, 0, sizeof *d);
    for (size_t k = 0; k < o->n_data; k++)
        if (cli_dataset_add_file(d, o->data[k], o->size) != 0)
            return -1;
    if (o->synth > 0 &&
        cli_dataset_add_synth(d, o->synth, o->synth_seed, o->size, o->synth_clutter) != 0)
        return -1;
    if (d->n == 0) {
        fprintf(stderr, "partfit: no training images (give --data or --synth)\n");
        return -1;
    }
    return 0;
}

void cli_dataset_options_default(cli_dataset_options *o)
{
    memset(o, 0, sizeof *o);
    o->synth_seed = 1000;
    o->size = 80;
}

void cli_dataset_free(cli_dataset *d)
{
    for (size_t i = 0; i < d->n; i++) {
        pf_image_free(d->items[i].intensity);
        free(d->items[i].points);
    }
    free(d->items);
    memset(d, 0, sizeof *d);
}
