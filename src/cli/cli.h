/* The partfit command-line tool: shared declarations. Not part of the library. */
#ifndef PF_CLI_H
#define PF_CLI_H

#include <stddef.h>
#include <stdio.h>
#include <stdint.h>

#include "partfit.h"

#ifdef __cplusplus
extern "C" {
#endif

/* One subcommand: argv[0] is its name. Returns the process exit status. */
typedef int (*pf_cli_command)(int argc, char **argv);

int cmd_masks(int argc, char **argv);
int cmd_features(int argc, char **argv);
int cmd_train_corners(int argc, char **argv);
int cmd_train_reranker(int argc, char **argv); /* cmd_train_peaks.c */
int cmd_train_types(int argc, char **argv);    /* cmd_train_peaks.c */
int cmd_heatmap(int argc, char **argv);
int cmd_reduce_svm(int argc, char **argv);
int cmd_detect(int argc, char **argv);
int cmd_bundle(int argc, char **argv);
int cmd_svm_predict(int argc, char **argv); /* cmd_svm_predict.c */
int cmd_synth(int argc, char **argv);       /* cmd_synth.c */
int cmd_train_shape(int argc, char **argv); /* cmd_shape.c */
int cmd_fit(int argc, char **argv);         /* cmd_shape.c */

/* An 8-bit image owned by the tool (interleaved, channels 1, 3 or 4; RGB order). */
typedef struct cli_image {
    uint8_t *data;
    size_t width, height, channels;
} cli_image;

/* Image files through OpenCV (imageio.cpp). 0 on success; on failure a message on stderr. */
int cli_image_load(const char *path, cli_image *out);        /* as RGB */
int cli_image_save(const char *path, const cli_image *image); /* by the file's extension */
int cli_image_alloc(cli_image *image, size_t width, size_t height, size_t channels);
void cli_image_release(cli_image *image);
pf_image_view cli_image_view(const cli_image *image);

/* Drawing on an RGB cli_image (OpenCV, anti-aliased). Colours are 0xRRGGBB. */
void cli_draw_line(cli_image *image, double x0, double y0, double x1, double y1, uint32_t rgb,
                   int thickness);
void cli_draw_circle(cli_image *image, double x, double y, double radius, uint32_t rgb,
                     int thickness); /* thickness < 0 fills */
void cli_draw_text(cli_image *image, double x, double y, const char *text, double scale,
                   uint32_t rgb);

/* Feature-bank options (--patch, --directions, --bands, --rings, --blur, --kind) into p:
 * returns 1 if argv[*i] was one (and advances *i past its value), setting *bad if its value is
 * missing or wrong. cli_feature_options_help describes them. */
int cli_feature_option(int argc, char **argv, int *i, pf_feature_params *p, int *bad);
extern const char cli_feature_options_help[];

/* Blends a heatmap (any size; stretched) over an RGB canvas with opacity alpha. */
void cli_draw_heatmap(cli_image *canvas, const pf_image *heat, double alpha);

/* Detections as one line of the end-to-end JSON layout (image may be NULL: null). */
void cli_print_detections_json(FILE *out, const char *image, size_t width, size_t height,
                               const pf_detections *detections);
/* An object's wireframe (cubes: outline and the front vertex's three edges), its corners
 * (observed filled, predicted hollow) and its score; best in green, others in yellow. */
void cli_draw_object(cli_image *canvas, const pf_object *object, int best);

/* Reports "partfit CMD: what: status sentence" on stderr and returns 1. */
int cli_fail(const char *cmd, const char *what, enum pf_status status);
/* Parses "X,Y" into two size_t values. 0 on success. */
int cli_parse_xy(const char *text, size_t *x, size_t *y);

/* The scale at which a cube (its 7 corners, which are in view) measures train_size, its
 * longest corner distance, as the detector's nearest level shows it; 0 when fewer than 5
 * corners are in view, when that would enlarge the image more than 4 times (the detector does
 * not) or make the level smaller than 16 pixels. For the tools that study one cube's level. */
double cli_cube_level_scale(const double (*corners)[2], const unsigned char *visible,
                            double train_size, size_t width, size_t height);

#ifdef __cplusplus
}
#endif

#endif
