/* Training images for the corner detector (see dataset.c). */
#ifndef PF_CLI_DATASET_H
#define PF_CLI_DATASET_H

#include "train/train.h"

typedef struct cli_dataset_item {
    pf_image *intensity;
    double *points; /* corners, then points to avoid */
    size_t n_corners, n_avoid;
    double cube_size; /* the median cube's size (longest corner distance), pixels; 0: none */
    int synthetic;    /* rendered by pf_synth */
} cli_dataset_item;

typedef struct cli_dataset {
    size_t n, cap;
    cli_dataset_item *items;
} cli_dataset;

/* The options of the commands that read training images: --data (repeatable), --synth,
 * --synth-seed, --synth-clutter, --size. */
typedef struct cli_dataset_options {
    const char *data[64];
    size_t n_data;
    size_t synth;
    uint64_t synth_seed;
    int synth_clutter; /* the scenes with pf_synth's clutter (default: without) */
    double size;
} cli_dataset_options;

void cli_dataset_options_default(cli_dataset_options *o);
int cli_dataset_option(int argc, char **argv, int *i, cli_dataset_options *o);
/* Loads everything the options name; 0 on success, else a message on stderr. */
int cli_dataset_load(const cli_dataset_options *o, cli_dataset *d);

/* An annotation file ("PATH" or "PATH:FIRST-LAST", images counted from 1), each image scaled so
 * that its median cube measures target_size pixels (0: as it is). 0 on success; on failure a
 * message on stderr. */
int cli_dataset_add_file(cli_dataset *d, const char *spec, double target_size);
/* n synthetic 320x240 scenes from pf_synth, seeds seed .. seed + n - 1, cubes near target_size,
 * with clutter or without. */
int cli_dataset_add_synth(cli_dataset *d, size_t n, uint64_t seed, double target_size, int clutter);
/* The items as the trainer's views (out holds d->n); returns d->n. */
size_t cli_dataset_views(const cli_dataset *d, pf_corner_image *out);
void cli_dataset_free(cli_dataset *d);
/* The longest distance between two visible parts. */
double cli_object_size(const double (*parts)[2], const unsigned char *visible, size_t n);

#endif
