/* partfit train-corners: the corner SVM and its prefilter, trained with libsvm. */
#include <libsvm/svm.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"
#include "dataset.h"

static const char usage_text[] =
    "usage: partfit train-corners --data ANNOTATIONS[:FIRST-LAST] ... [--synth N] --out corner.model\n"
    "Trains the corner SVM (libsvm C-SVC, RBF kernel; label 1 = corner) on descriptors of annotated\n"
    "corners and of negatives from the rest of each image, and a linear prefilter for the heatmap's\n"
    "cascade. Every image is first scaled so that its cubes measure --size pixels.\n"
    "  --data FILE[:A-B]   imglab XML or real-rubik JSON; images A..B only (from 1); repeatable\n"
    "  --synth N           also N synthetic scenes (pf_synth), seeds from --synth-seed (default 1000)\n"
    "  --synth-clutter     those scenes with pf_synth's clutter (default: without)\n"
    "  --size PX           the cube size to train at (default 80)\n"
    "  --out FILE          the model (default corner.model)\n"
    "  --prefilter-out F   the linear prefilter (default FILE with .prefilter appended)\n"
    "  --C C --gamma G     fix the SVM parameters (default: 5-fold cross-validation on a grid)\n"
    "  --rounds N          hard-negative mining rounds (default 1)\n"
    "  --max-examples N    cap on the training set (default 9000)\n"
    "  --loo N             leave-one-out estimate on N examples (default 600; 0 skips)\n"
    "  --no-augment        no turned and mirrored copies of the images\n"
    "  --seed S            sampling seed (default 1)\n"
    "  --quiet             no report\n";

int cmd_train_corners(int argc, char **argv)
{
    cli_dataset_options data;
    cli_dataset_options_default(&data);
    pf_feature_params fp;
    pf_feature_params_default(&fp);
    pf_corner_training t;
    pf_corner_training_default(&t);
    t.log = stderr;
    const char *out = "corner.model", *pre_out = NULL;
    int bad = 0;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i], *v = i + 1 < argc ? argv[i + 1] : NULL;
        if (!strcmp(a, "--help")) {
            printf("%s%s", usage_text, cli_feature_options_help);
            return 0;
        } else if (cli_dataset_option(argc, argv, &i, &data)) {
        } else if (cli_feature_option(argc, argv, &i, &fp, &bad) && !bad) {
        } else if (!strcmp(a, "--no-augment")) {
            t.sampling.augment = 0;
        } else if (!strcmp(a, "--quiet")) {
            t.log = NULL;
        } else if (v && !strcmp(a, "--out")) {
            out = argv[++i];
        } else if (v && !strcmp(a, "--prefilter-out")) {
            pre_out = argv[++i];
        } else if (v && !strcmp(a, "--C")) {
            t.C = atof(argv[++i]);
        } else if (v && !strcmp(a, "--gamma")) {
            t.gamma = atof(argv[++i]);
        } else if (v && !strcmp(a, "--rounds")) {
            t.hard_rounds = atoi(argv[++i]);
        } else if (v && !strcmp(a, "--max-examples")) {
            t.max_examples = strtoul(argv[++i], NULL, 10);
        } else if (v && !strcmp(a, "--loo")) {
            t.loo_subsample = strtoul(argv[++i], NULL, 10);
        } else if (v && !strcmp(a, "--seed")) {
            t.sampling.seed = strtoull(argv[++i], NULL, 10);
        } else {
            fprintf(stderr, "partfit train-corners: bad option '%s' (see --help)\n", a);
            return 2;
        }
    }
    char *pre_default = NULL;
    if (!pre_out) {
        pre_default = malloc(strlen(out) + 11);
        if (!pre_default)
            return 1;
        sprintf(pre_default, "%s.prefilter", out);
        pre_out = pre_default;
    }
    pf_features *bank;
    enum pf_status st = pf_features_new(&fp, &bank);
    if (st != PF_OK) {
        free(pre_default);
        return cli_fail("train-corners", "feature parameters", st);
    }
    cli_dataset d;
    int rc = cli_dataset_load(&data, &d);
    pf_corner_image *views = rc == 0 ? malloc(d.n * sizeof *views) : NULL;
    if (rc == 0 && views) {
        cli_dataset_views(&d, views);
        pf_corner_report report;
        st = pf_train_corners(bank, views, d.n, &t, out, pre_out, &report);
        if (st != PF_OK)
            rc = cli_fail("train-corners", "training", st);
        else if (t.log)
            fprintf(t.log, "wrote %s (%zu SVs) and %s (prefilter threshold %.6g)\n", out,
                    report.n_sv, pre_out, report.prefilter_threshold);
    } else if (rc == 0) {
        rc = 1;
    }
    free(views);
    cli_dataset_free(&d);
    pf_features_free(bank);
    free(pre_default);
    return rc != 0;
}

/* partfit reduce-svm: a reduced-set approximation of an RBF model. */
int cmd_reduce_svm(int argc, char **argv)
{
    const char *in = NULL, *out = NULL;
    size_t n = 100;
    for (int i = 1; i < argc; i++) {
        if (!strcmp(argv[i], "--help")) {
            printf("usage: partfit reduce-svm --model IN --vectors N --out OUT\n"
                   "Approximates a two-class RBF SVM by N vectors (the reduced-set method), written\n"
                   "as an ordinary libsvm model: fewer vectors, less time at every pixel.\n");
            return 0;
        } else if (i + 1 < argc && !strcmp(argv[i], "--model"))
            in = argv[++i];
        else if (i + 1 < argc && !strcmp(argv[i], "--out"))
            out = argv[++i];
        else if (i + 1 < argc && !strcmp(argv[i], "--vectors"))
            n = strtoul(argv[++i], NULL, 10);
        else {
            fprintf(stderr, "partfit reduce-svm: bad option '%s' (see --help)\n", argv[i]);
            return 2;
        }
    }
    if (!in || !out || n == 0) {
        fprintf(stderr, "usage: partfit reduce-svm --model IN --vectors N --out OUT\n");
        return 2;
    }
    pf_svm_model *check;
    enum pf_status st = pf_svm_load_file(in, &check); /* partfit's strict reader first */
    if (st != PF_OK)
        return cli_fail("reduce-svm", in, st);
    pf_svm_info info;
    pf_svm_get_info(check, &info);
    pf_svm_free(check);
    struct svm_model *model = svm_load_model(in);
    if (!model) {
        fprintf(stderr, "partfit reduce-svm: libsvm cannot read %s\n", in);
        return 1;
    }
    st = pf_reduce_rbf(model, info.dim, n, 1, out);
    svm_free_and_destroy_model(&model);
    if (st != PF_OK)
        return cli_fail("reduce-svm", "reducing", st);
    printf("%s: %zu support vectors reduced to %zu in %s\n", in, info.n_sv, n < info.n_sv ? n : info.n_sv, out);
    return 0;
}
