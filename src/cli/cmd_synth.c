/* partfit synth: synthetic scenes with their ground truth, as PNG images and imglab XML. */
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "cli.h"

static const char synth_help[] =
    "usage: partfit synth --n N --seed S --out DIR [options]\n"
    "Renders N scenes of cubes and boxes into DIR/scene_00000.png, ... and writes their ground\n"
    "truth to DIR/annotations.xml (dlib imglab XML: one box a cube, parts 0-6 its corners, the\n"
    "front vertex first, then the outline counter-clockwise; hidden corners are left out).\n"
    "Scene i is pf_synth_render()'s seed S * 2^32 + i, so different seeds never share scenes.\n"
    "\n"
    "  --width W, --height H    image size (default 640 x 480)\n"
    "  --min-cubes A, --max-cubes B   boxes in a cube scene (default 1, 3)\n"
    "  --p-empty P, --p-impossible P  chances of the other scene kinds (default 0.1 each)\n"
    "  --min-size F, --max-size F     box size over the shorter side (default 0.15, 0.6)\n"
    "  --min-focal F, --max-focal F   focal length over the shorter side (default 0.9, 6)\n"
    "  --p-cut P        chance a box is cut by the frame (default 0.15)\n"
    "  --p-rubik P      chance a box is a Rubik-like cube (default 0.6)\n"
    "  --max-aspect A   longest over shortest side of other boxes (default 2.5)\n"
    "  --no LIST        effects to leave out, comma-separated: textures, shadows, bevels, edges,\n"
    "                   clutter, occluders, blur, noise, jpeg (or all)\n"
    "  --integer        write integer coordinates (dlib's own loader reads no others)\n"
    "  --sheet FILE     also draw a contact sheet of the scenes with their corners marked\n";

static const struct {
    const char *name;
    unsigned bit;
} effect_names[] = {
    {"textures", PF_SYNTH_TEXTURES}, {"shadows", PF_SYNTH_SHADOWS}, {"bevels", PF_SYNTH_BEVELS},
    {"edges", PF_SYNTH_EDGES},       {"clutter", PF_SYNTH_CLUTTER}, {"occluders", PF_SYNTH_OCCLUDERS},
    {"blur", PF_SYNTH_BLUR},         {"noise", PF_SYNTH_NOISE},     {"jpeg", PF_SYNTH_JPEG},
    {"all", PF_SYNTH_ALL},
};

static int parse_effects(const char *list, unsigned *off)
{
    char buf[256];
    if (strlen(list) >= sizeof buf)
        return -1;
    strcpy(buf, list);
    for (char *tok = strtok(buf, ","); tok; tok = strtok(NULL, ",")) {
        size_t i = 0, n = sizeof effect_names / sizeof effect_names[0];
        while (i < n && strcmp(tok, effect_names[i].name) != 0)
            i++;
        if (i == n)
            return -1;
        *off |= effect_names[i].bit;
    }
    return 0;
}

static int parse_double(const char *text, double *out)
{
    char *end;
    if (!text)
        return -1;
    *out = strtod(text, &end);
    return end != text && *end == '\0' ? 0 : -1;
}

static int parse_count(const char *text, unsigned long long max, unsigned long long *out)
{
    char *end;
    if (!text || text[0] == '-')
        return -1;
    errno = 0;
    *out = strtoull(text, &end, 10);
    return end != text && *end == '\0' && errno == 0 && *out <= max ? 0 : -1;
}

/* The scene drawn small on the sheet, with its corners: green visible, red hidden, the front
 * vertex larger, and the three edges from it. */
static void draw_thumbnail(cli_image *sheet, const cli_image *scene, const pf_synth_truth *t,
                           size_t ox, size_t oy, size_t tw, size_t th)
{
    double sx = (double)scene->width / (double)tw, sy = (double)scene->height / (double)th;
    for (size_t y = 0; y < th; y++)
        for (size_t x = 0; x < tw; x++) {
            size_t px = (size_t)((double)x * sx), py = (size_t)((double)y * sy);
            memcpy(sheet->data + ((oy + y) * sheet->width + ox + x) * 3,
                   scene->data + (py * scene->width + px) * 3, 3);
        }
    for (size_t i = 0; i < t->n_objects; i++) {
        const pf_synth_object *o = &t->objects[i];
        uint32_t colour = o->is_cube ? 0x40ff40 : 0xff40ff;
        for (int k = 1; k < 7; k += 2)
            cli_draw_line(sheet, ox + o->corners[0][0] / sx, oy + o->corners[0][1] / sy,
                          ox + o->corners[k][0] / sx, oy + o->corners[k][1] / sy, 0xffff00, 1);
        for (int k = 0; k < 7; k++) {
            double x = ox + o->corners[k][0] / sx, y = oy + o->corners[k][1] / sy;
            if (x < ox || y < oy || x >= ox + tw || y >= oy + th)
                continue;
            cli_draw_circle(sheet, x, y, k == 0 ? 4 : 3, o->visible[k] ? colour : 0xff2020, 1);
            if (k == 1)
                cli_draw_text(sheet, x + 3, y - 3, "1", 0.35, 0xffffff);
        }
    }
    char label[32];
    snprintf(label, sizeof label, "%s", pf_synth_kind_name(t->kind));
    cli_draw_text(sheet, ox + 4, oy + 14, label, 0.4, 0xffffff);
}

int cmd_synth(int argc, char **argv)
{
    pf_synth_params params;
    pf_synth_params_default(&params);
    unsigned long long n = 0, seed = 0, v = 0;
    int have_n = 0, have_seed = 0, integer = 0;
    const char *out_dir = NULL, *sheet_path = NULL;
    unsigned off = 0;
    for (int i = 1; i < argc; i++) {
        const char *opt = argv[i], *val = i + 1 < argc ? argv[i + 1] : NULL;
        double d;
        int bad = 0;
        if (!strcmp(opt, "--help")) {
            fputs(synth_help, stdout);
            return 0;
        } else if (!strcmp(opt, "--integer")) {
            integer = 1;
            continue;
        } else if (!val) {
            bad = 1;
        } else if (!strcmp(opt, "--n")) {
            bad = parse_count(val, 10000000, &n);
            have_n = 1;
        } else if (!strcmp(opt, "--seed")) {
            bad = parse_count(val, 0xffffffffull, &seed);
            have_seed = 1;
        } else if (!strcmp(opt, "--out")) {
            out_dir = val;
        } else if (!strcmp(opt, "--sheet")) {
            sheet_path = val;
        } else if (!strcmp(opt, "--no")) {
            bad = parse_effects(val, &off);
        } else if (!strcmp(opt, "--width") || !strcmp(opt, "--height")) {
            bad = parse_count(val, PF_SYNTH_MAX_SIDE, &v);
            *(!strcmp(opt, "--width") ? &params.width : &params.height) = (size_t)v;
        } else if (!strcmp(opt, "--min-cubes") || !strcmp(opt, "--max-cubes")) {
            bad = parse_count(val, PF_SYNTH_MAX_OBJECTS, &v);
            *(!strcmp(opt, "--min-cubes") ? &params.min_cubes : &params.max_cubes) = (int)v;
        } else if (!parse_double(val, &d)) {
            if (!strcmp(opt, "--p-empty"))
                params.p_empty = d;
            else if (!strcmp(opt, "--p-impossible"))
                params.p_impossible = d;
            else if (!strcmp(opt, "--min-size"))
                params.min_size = d;
            else if (!strcmp(opt, "--max-size"))
                params.max_size = d;
            else if (!strcmp(opt, "--min-focal"))
                params.min_focal = d;
            else if (!strcmp(opt, "--max-focal"))
                params.max_focal = d;
            else if (!strcmp(opt, "--p-cut"))
                params.p_cut = d;
            else if (!strcmp(opt, "--p-rubik"))
                params.p_rubik = d;
            else if (!strcmp(opt, "--max-aspect"))
                params.max_aspect = d;
            else
                bad = 1;
        } else {
            bad = 1;
        }
        if (bad) {
            fprintf(stderr, "partfit synth: bad option '%s'%s%s (see --help)\n", opt,
                    val ? " " : "", val ? val : "");
            return 2;
        }
        i++;
    }
    if (!have_n || !have_seed || !out_dir || n == 0) {
        fprintf(stderr, "partfit synth: --n N (at least 1), --seed S and --out DIR are needed (see --help)\n");
        return 2;
    }
    params.effects &= ~off;

    if (mkdir(out_dir, 0777) != 0 && errno != EEXIST) {
        fprintf(stderr, "partfit synth: cannot make %s: %s\n", out_dir, strerror(errno));
        return 1;
    }
    size_t cols = 1, tw = 0, th = 0;
    cli_image image = {0}, sheet = {0};
    pf_annotations *annotations = NULL;
    enum pf_status status = pf_annotations_new(&annotations);
    if (status != PF_OK)
        return cli_fail("synth", "annotations", status);
    if (cli_image_alloc(&image, params.width, params.height, 3) != 0) {
        pf_annotations_free(annotations);
        fprintf(stderr, "partfit synth: out of memory\n");
        return 1;
    }
    if (sheet_path) {
        cols = n < 6 ? (size_t)n : 6;
        tw = 320;
        th = (size_t)(320.0 * (double)params.height / (double)params.width + 0.5);
        size_t rows = ((size_t)n + cols - 1) / cols;
        if (n > 120 || cli_image_alloc(&sheet, cols * (tw + 4), rows * (th + 4), 3) != 0) {
            fprintf(stderr, "partfit synth: a sheet holds at most 120 scenes\n");
            cli_image_release(&image);
            pf_annotations_free(annotations);
            return 2;
        }
    }
    int rc = 0;
    size_t counts[3] = {0, 0, 0}, cubes = 0, corners = 0, visible = 0;
    for (unsigned long long i = 0; i < n && rc == 0; i++) {
        pf_synth_truth truth;
        uint64_t scene_seed = ((uint64_t)seed << 32) | (uint64_t)i;
        status = pf_synth_render(&params, scene_seed, PF_RGB8, image.data, image.width * 3, &truth);
        if (status != PF_OK) {
            rc = cli_fail("synth", "rendering", status);
            break;
        }
        char name[64], path[4096];
        snprintf(name, sizeof name, "scene_%05llu.png", i);
        if (snprintf(path, sizeof path, "%s/%s", out_dir, name) >= (int)sizeof path ||
            cli_image_save(path, &image) != 0) {
            rc = 1;
            break;
        }
        status = pf_synth_annotate(&truth, name, params.width, params.height, annotations);
        if (status != PF_OK) {
            rc = cli_fail("synth", "annotations", status);
            break;
        }
        counts[truth.kind]++;
        for (size_t k = 0; k < truth.n_objects; k++) {
            cubes += truth.objects[k].is_cube;
            for (int c = 0; c < 7; c++) {
                corners += truth.objects[k].is_cube;
                visible += truth.objects[k].is_cube && truth.objects[k].visible[c];
            }
        }
        if (sheet.data)
            draw_thumbnail(&sheet, &image, &truth, (size_t)(i % cols) * (tw + 4),
                           (size_t)(i / cols) * (th + 4), tw, th);
    }
    if (rc == 0) {
        char path[4096];
        snprintf(path, sizeof path, "%s/annotations.xml", out_dir);
        status = pf_annotations_save_imglab(annotations, integer ? PF_IMGLAB_INTEGER : 0, path);
        if (status != PF_OK)
            rc = cli_fail("synth", path, status);
    }
    if (rc == 0 && sheet.data && cli_image_save(sheet_path, &sheet) != 0)
        rc = 1;
    if (rc == 0)
        printf("%llu scenes (%zu cube, %zu empty, %zu impossible) with %zu boxes, %zu of their "
               "%zu corners visible, in %s/ (annotations.xml)\n",
               n, counts[0], counts[1], counts[2], cubes, visible, corners, out_dir);
    cli_image_release(&image);
    cli_image_release(&sheet);
    pf_annotations_free(annotations);
    return rc;
}
