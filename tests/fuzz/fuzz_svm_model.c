/* libFuzzer harness for the SVM model parser (pf_svm_load_buffer). Whatever loads must
 * predict in every mode, give the same bits from sparse, dense and batch input, and save
 * text that loads again and saves to the same bytes. */
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "partfit.h"

static void check(int condition)
{
    if (!condition)
        abort();
}

#define MAX_DIM 40

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    pf_svm_model *m = NULL;
    enum pf_status status = pf_svm_load_buffer(data, size, &m);
    check(status == PF_OK || status == PF_ERR_PARSE || status == PF_ERR_UNSUPPORTED ||
          status == PF_ERR_NOMEM);
    if (status != PF_OK) {
        check(m == NULL);
        return 0;
    }
    pf_svm_info info;
    check(pf_svm_get_info(m, &info) == PF_OK);
    const size_t n_dec = info.n_decision_values;
    check(n_dec == (info.svm_type <= PF_SVM_NU_SVC ? info.nr_class * (info.nr_class - 1) / 2 : 1));

    /* One input three ways: sparse nodes with explicit zeros, dense values, a batch of one. */
    const size_t dim = (info.dim < MAX_DIM ? info.dim : MAX_DIM) + 2;
    pf_svm_node nodes[MAX_DIM + 2];
    double dense[2 * (MAX_DIM + 2)];
    for (size_t j = 0; j < dim; j++) {
        const double v = j % 3 == 2 ? 0.0 : (double)(int)(j * 7 % 5) - 1.75;
        nodes[j] = (pf_svm_node){(int)j + 1, v};
        dense[j] = dense[dim + j] = v;
    }
    double *dec = malloc(3 * (n_dec + 1) * sizeof *dec);
    check(dec != NULL);
    double *dec_dense = dec + n_dec + 1, *dec_batch = dec_dense + n_dec + 1;
    double label, label_dense, labels[2];
    check(pf_svm_predict_values(m, nodes, dim, dec, n_dec, &label) == PF_OK);
    check(pf_svm_predict_values_dense(m, dense, dim, dec_dense, n_dec, &label_dense) == PF_OK);
    check(memcmp(dec, dec_dense, n_dec * sizeof *dec) == 0);
    check(memcmp(&label, &label_dense, sizeof label) == 0);
    double *pair = malloc(2 * (n_dec + 1) * sizeof *pair);
    check(pair != NULL);
    check(pf_svm_predict_values_dense_batch(m, dense, 2, dim, pair, 2 * n_dec, labels) == PF_OK);
    memcpy(dec_batch, pair + n_dec, n_dec * sizeof *dec);
    check(memcmp(dec, pair, n_dec * sizeof *dec) == 0 && memcmp(dec, dec_batch, n_dec * sizeof *dec) == 0);
    check(memcmp(&label, &labels[0], sizeof label) == 0 && memcmp(&label, &labels[1], sizeof label) == 0);
    free(pair);
    check(pf_svm_predict(m, nodes, dim, &label_dense) == PF_OK);
    check(memcmp(&label, &label_dense, sizeof label) == 0);

    double *prob = malloc((info.nr_class + 2) * sizeof *prob);
    check(prob != NULL);
    status = pf_svm_predict_probability(m, nodes, dim, prob, info.nr_class + 2, &label);
    check(status == (info.has_probability ? PF_OK : PF_ERR_UNSUPPORTED));
    free(prob);

    if (info.fast_available) {
        float xf[2 * (MAX_DIM + 2)];
        for (size_t j = 0; j < 2 * dim; j++)
            xf[j] = (float)dense[j];
        float *fast = malloc(2 * (n_dec + 1) * sizeof *fast);
        double *fast_labels = malloc(2 * sizeof *fast_labels);
        check(fast && fast_labels);
        check(pf_svm_fast_decision(m, xf, 2, dim, fast, 2 * n_dec) == PF_OK);
        check(pf_svm_fast_labels(m, fast, 2, fast_labels) == PF_OK);
        if (info.n_sv > 0)
            check(pf_svm_fast_decision_partial(m, info.n_sv / 2, xf, 2, dim, fast, 2 * n_dec) == PF_OK);
        double bound;
        status = pf_svm_fast_bound(m, 0, &bound);
        check(status == (info.kernel == PF_SVM_RBF ? PF_OK : PF_ERR_UNSUPPORTED));
        free(fast);
        free(fast_labels);
    }
    free(dec);

    /* Saving: the text loads again and saves to the same bytes. */
    size_t text_size, written, again_size;
    check(pf_svm_save_size(m, &text_size) == PF_OK);
    char *text = malloc(text_size + 1);
    check(text != NULL);
    check(pf_svm_save_buffer(m, text, text_size, &written) == PF_OK && written == text_size);
    pf_svm_model *again;
    check(pf_svm_load_buffer(text, text_size, &again) == PF_OK);
    check(pf_svm_save_size(again, &again_size) == PF_OK && again_size == text_size);
    char *text2 = malloc(text_size + 1);
    check(text2 != NULL);
    check(pf_svm_save_buffer(again, text2, again_size, &written) == PF_OK);
    check(memcmp(text, text2, text_size) == 0);
    free(text);
    free(text2);
    pf_svm_free(again);
    pf_svm_free(m);
    return 0;
}
