/* partfit: the command-line tool. Each subcommand lives in its own cmd_*.c file. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"

static const struct {
    const char *name;
    pf_cli_command run;
    const char *summary;
} commands[] = {
    {"detect", cmd_detect, "find cubes: detect [--model cube.pfd] [--json] [--overlay OUT.png] IMAGE..."},
    {"bundle", cmd_bundle, "a detector file from its parts: bundle --corner-svm M --shape S --out cube.pfd"},
    {"synth", cmd_synth, "synthetic scenes and their ground truth: synth --n N --seed S --out DIR"},
    {"masks", cmd_masks, "draw the feature bank's masks: masks [--out masks.png] [feature options]"},
    {"features", cmd_features, "one pixel's descriptor, or training vectors: features IMAGE --at X,Y | --data ANN --libsvm OUT"},
    {"heatmap", cmd_heatmap, "the corner heatmap and its candidates: heatmap IMAGE --model M --out heat.png"},
    {"reduce-svm", cmd_reduce_svm, "fewer vectors for an RBF SVM: reduce-svm --model IN --vectors N --out OUT"},
    {"train-shape", cmd_train_shape, "learn a cube shape model by EM: train-shape --data ANN --dim 2|3 --out cube.shape"},
    {"fit", cmd_fit, "objects among your own part candidates: fit --shape FILE --json < candidates.json"},
    {"train-corners", cmd_train_corners, "train the corner SVM with libsvm: train-corners --data ANN --out corner.model"},
    {"train-reranker", cmd_train_reranker, "train the detector's re-ranker of its peaks: train-reranker --out rerank.model"},
    {"train-types", cmd_train_types, "train the part-type SVM of the detector's candidates: train-types --out types.model"},
    {"svm-predict", cmd_svm_predict,
     "libsvm's svm-predict: svm-predict [-b 0|1] [-q] test_file model_file output_file"},
};

static void usage(FILE *to)
{
    fprintf(to, "partfit %s - find objects in images by their parts\n\nusage: partfit COMMAND [ARGS]\n\n",
            pf_version());
    for (size_t i = 0; i < sizeof commands / sizeof commands[0]; i++)
        fprintf(to, "  %-14s %s\n", commands[i].name, commands[i].summary);
    fprintf(to, "\n'partfit COMMAND --help' for a command's options.\n");
}

int main(int argc, char **argv)
{
    if (argc < 2 || !strcmp(argv[1], "--help") || !strcmp(argv[1], "-h") || !strcmp(argv[1], "help")) {
        usage(argc < 2 ? stderr : stdout);
        return argc < 2 ? 2 : 0;
    }
    if (!strcmp(argv[1], "--version")) {
        printf("partfit %s\n", pf_version());
        return 0;
    }
    for (size_t i = 0; i < sizeof commands / sizeof commands[0]; i++)
        if (!strcmp(argv[1], commands[i].name))
            return commands[i].run(argc - 1, argv + 1);
    fprintf(stderr, "partfit: unknown command '%s'\n\n", argv[1]);
    usage(stderr);
    return 2;
}
