/* partfit svm-predict: a drop-in for libsvm's svm-predict (Debian's 3.24, and 3.37's one-class
 * probabilities), predicting with partfit's exact mode. The options, messages, output bytes
 * and the accuracy lines are libsvm's; so is the test file's syntax, read the way libsvm
 * reads it (strtok, strtol, strtod), so the same files are accepted and refused. */
#include <ctype.h>
#include <errno.h>
#include <limits.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"

static int usage(void)
{
    printf("Usage: svm-predict [options] test_file model_file output_file\n"
           "options:\n"
           "-b probability_estimates: whether to predict probability estimates, 0 or 1 (default 0); "
           "for one-class SVM only 0 is supported\n"
           "-q : quiet mode (no outputs)\n");
    return 1;
}

/* One line of any length, with its newline if it had one; NULL at the end of the file. */
static char *read_line(FILE *in, char **line, size_t *cap)
{
    if (!fgets(*line, (int)*cap, in))
        return NULL;
    while (!strrchr(*line, '\n')) {
        if (*cap > INT_MAX / 2)
            break;
        char *bigger = realloc(*line, *cap * 2);
        if (!bigger)
            break;
        *line = bigger;
        size_t len = strlen(*line);
        *cap *= 2;
        if (!fgets(*line + len, (int)(*cap - len), in))
            break;
    }
    return *line;
}

struct run {
    const pf_svm_model *model;
    pf_svm_info info;
    int probability, quiet;
};

#define INFO(run, ...) ((run)->quiet ? (void)0 : (void)printf(__VA_ARGS__))

/* Returns 0, or 1 after a message on stderr (predictions so far stay in the output). */
static int predict_file(const struct run *run, FILE *in, FILE *out)
{
    const pf_svm_info *info = &run->info;
    const int regression = info->svm_type == PF_SVM_EPSILON_SVR || info->svm_type == PF_SVM_NU_SVR;
    const int with_probabilities = run->probability &&
        (info->svm_type == PF_SVM_C_SVC || info->svm_type == PF_SVM_NU_SVC ||
         info->svm_type == PF_SVM_ONE_CLASS);
    if (run->probability) {
        if (regression)
            INFO(run, "Prob. model for test data: target value = predicted value + z,\n"
                      "z: Laplace distribution e^(-|z|/sigma)/(2sigma),sigma=%g\n",
                 info->svr_sigma);
        else if (info->svm_type == PF_SVM_ONE_CLASS)
            fprintf(out, "label normal outlier\n");
        else {
            fprintf(out, "labels");
            for (size_t j = 0; j < info->nr_class; j++)
                fprintf(out, " %d", info->labels[j]);
            fprintf(out, "\n");
        }
    }
    size_t cap = 1024, node_cap = 64;
    char *line = malloc(cap);
    pf_svm_node *x = malloc(node_cap * sizeof *x);
    double *prob = malloc((info->nr_class ? info->nr_class : 1) * sizeof *prob);
    int correct = 0, total = 0, failed = 0;
    double error = 0, sump = 0, sumt = 0, sumpp = 0, sumtt = 0, sumpt = 0;
    if (!line || !x || !prob) {
        fprintf(stderr, "partfit svm-predict: out of memory\n");
        failed = 1;
    }
    while (!failed && read_line(in, &line, &cap)) {
        char *endptr;
        size_t n = 0;
        int inst_max_index = -1; /* libsvm allows index 0 (precomputed kernels start there) */
        char *label = strtok(line, " \t\n");
        double target = label ? strtod(label, &endptr) : 0;
        if (!label || endptr == label || *endptr != '\0') {
            failed = 2;
            break;
        }
        for (;;) {
            char *idx = strtok(NULL, ":"), *val = strtok(NULL, " \t");
            if (!val)
                break;
            if (n == node_cap) {
                pf_svm_node *bigger = realloc(x, 2 * node_cap * sizeof *x);
                if (!bigger) {
                    failed = 1;
                    break;
                }
                x = bigger;
                node_cap *= 2;
            }
            errno = 0;
            x[n].index = (int)strtol(idx, &endptr, 10);
            if (endptr == idx || errno != 0 || *endptr != '\0' || x[n].index <= inst_max_index) {
                failed = 2;
                break;
            }
            inst_max_index = x[n].index;
            errno = 0;
            x[n].value = strtod(val, &endptr);
            if (endptr == val || errno != 0 || (*endptr != '\0' && !isspace((unsigned char)*endptr))) {
                failed = 2;
                break;
            }
            n++;
        }
        if (failed)
            break;
        double predicted;
        enum pf_status status;
        if (with_probabilities) {
            status = pf_svm_predict_probability(run->model, x, n, prob, info->nr_class, &predicted);
            if (status == PF_OK) {
                fprintf(out, "%g", predicted);
                for (size_t j = 0; j < info->nr_class; j++)
                    fprintf(out, " %g", prob[j]);
                fprintf(out, "\n");
            }
        } else {
            status = pf_svm_predict(run->model, x, n, &predicted);
            if (status == PF_OK)
                fprintf(out, "%.17g\n", predicted);
        }
        if (status != PF_OK) {
            cli_fail("svm-predict", "prediction", status);
            failed = 1;
            break;
        }
        if (predicted == target)
            ++correct;
        error += (predicted - target) * (predicted - target);
        sump += predicted;
        sumt += target;
        sumpp += predicted * predicted;
        sumtt += target * target;
        sumpt += predicted * target;
        ++total;
    }
    free(line);
    free(x);
    free(prob);
    if (failed == 2)
        fprintf(stderr, "Wrong input format at line %d\n", total + 1);
    if (failed)
        return 1;
    if (regression) {
        INFO(run, "Mean squared error = %g (regression)\n", error / total);
        INFO(run, "Squared correlation coefficient = %g (regression)\n",
             ((total * sumpt - sump * sumt) * (total * sumpt - sump * sumt)) /
                 ((total * sumpp - sump * sump) * (total * sumtt - sumt * sumt)));
    } else
        INFO(run, "Accuracy = %g%% (%d/%d) (classification)\n", (double)correct / total * 100,
             correct, total);
    return 0;
}

int cmd_svm_predict(int argc, char **argv)
{
    struct run run = {NULL, {0}, 0, 0};
    int i;
    for (i = 1; i < argc; i++) {
        if (argv[i][0] != '-')
            break;
        ++i;
        switch (argv[i - 1][1]) {
        case 'b': {
            if (i >= argc)
                return usage();
            /* Debian's svm-predict reads -b with strtol and refuses what is not a number. */
            char *end;
            errno = 0;
            long v = strtol(argv[i], &end, 10);
            if ((errno == ERANGE && (v == LONG_MAX || v == LONG_MIN)) || (errno != 0 && v == 0)) {
                perror("error converting %s to int:");
                return usage();
            }
            if (*end != '\0')
                return usage();
            run.probability = (int)v;
            break;
        }
        case 'q':
            run.quiet = 1;
            i--;
            break;
        default:
            fprintf(stderr, "Unknown option: -%c\n", argv[i - 1][1]);
            return usage();
        }
    }
    if (i >= argc - 2)
        return usage();

    FILE *in = fopen(argv[i], "r");
    if (!in) {
        fprintf(stderr, "can't open input file %s\n", argv[i]);
        return 1;
    }
    FILE *out = fopen(argv[i + 2], "w");
    if (!out) {
        fprintf(stderr, "can't open output file %s\n", argv[i + 2]);
        fclose(in);
        return 1;
    }
    pf_svm_model *model;
    enum pf_status status = pf_svm_load_file(argv[i + 1], &model);
    int rc = 1;
    if (status != PF_OK) {
        fprintf(stderr, "can't open model file %s\n", argv[i + 1]);
        fprintf(stderr, "partfit svm-predict: %s\n", pf_status_str(status));
    } else {
        run.model = model;
        pf_svm_get_info(model, &run.info);
        const int supports = run.info.has_probability || run.info.has_svr_sigma;
        if (run.probability && !supports)
            fprintf(stderr, "Model does not support probabiliy estimates\n");
        else {
            if (!run.probability && supports)
                INFO(&run, "Model supports probability estimates, but disabled in prediction.\n");
            rc = predict_file(&run, in, out);
        }
    }
    pf_svm_free(model);
    fclose(in);
    if (fclose(out) != 0 && rc == 0) {
        fprintf(stderr, "partfit svm-predict: cannot write %s\n", argv[i + 2]);
        rc = 1;
    }
    return rc;
}
