// make eval, corner stage: recall, precision and average precision of the corner heatmap's
// top-K candidates against annotated corners, on held-out synthetic scenes and real photos,
// with OpenCV's Harris and Shi-Tomasi detectors on the same images at the same K.
//
// Each image is brought to the training scale first (its median cube measures --size px, the
// scale the SVM was trained at); a candidate is right when it lies within the tolerance of a
// true corner not matched before, tolerances measured in the original image: 3 px, and 2% and
// 5% of the cube's size.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include <opencv2/imgproc.hpp>

extern "C" {
#include "cli/cli.h"
#include "cli/dataset.h"
}

struct Point { double x, y; };
struct Image {
    pf_image *work;            // at the training scale
    double scale;              // work = original * scale
    std::vector<Point> truth;  // visible cube corners, original pixels
    double cube_size;          // original pixels
};

static const int Ks[] = {10, 20, 30, 50, 100};

struct Tally {
    // [tolerance][K]
    double hits[3][5] = {}, truths = 0, shown[5] = {}; // one-to-one: hits = corners found
    double ap[3] = {};
    int images = 0;
};

static void score(const std::vector<Point> &cand, const Image &im, Tally &t)
{
    const double tol[3] = {3.0, 0.02 * im.cube_size, 0.05 * im.cube_size};
    t.images++;
    t.truths += im.truth.size();
    for (int k = 0; k < 3; k++) {
        std::vector<bool> used(im.truth.size(), false);
        std::vector<int> correct(cand.size(), 0);
        for (size_t c = 0; c < cand.size(); c++) {
            int best = -1;
            double bd = tol[k];
            for (size_t g = 0; g < im.truth.size(); g++) {
                double d = std::hypot(cand[c].x - im.truth[g].x, cand[c].y - im.truth[g].y);
                if (!used[g] && d <= bd) {
                    bd = d;
                    best = (int)g;
                }
            }
            if (best >= 0) {
                used[best] = true;
                correct[c] = 1;
            }
        }
        for (int ki = 0; ki < 5; ki++) {
            size_t n = std::min<size_t>(cand.size(), Ks[ki]);
            double h = 0;
            for (size_t c = 0; c < n; c++)
                h += correct[c];
            t.hits[k][ki] += h;
            if (k == 0)
                t.shown[ki] += n;
        }
        // Average precision over the ranked list (up to 100): mean precision at each hit,
        // over the number of true corners.
        double hits = 0, sum = 0;
        for (size_t c = 0; c < cand.size() && c < 100; c++)
            if (correct[c]) {
                hits++;
                sum += hits / (c + 1);
            }
        t.ap[k] += im.truth.empty() ? 0 : sum / im.truth.size();
    }
}

static void report(const char *set, const char *method, const Tally &t)
{
    const char *tn[3] = {"3px", "2pct", "5pct"};
    for (int k = 0; k < 3; k++) {
        for (int ki = 0; ki < 5; ki++) {
            printf("corners.%s.%s.recall_at_%d_%s %.4f\n", set, method, Ks[ki], tn[k],
                   t.truths ? t.hits[k][ki] / t.truths : 0);
            printf("corners.%s.%s.precision_at_%d_%s %.4f\n", set, method, Ks[ki], tn[k],
                   t.shown[ki] ? t.hits[k][ki] / t.shown[ki] : 0);
        }
        printf("corners.%s.%s.ap_%s %.4f\n", set, method, tn[k], t.images ? t.ap[k] / t.images : 0);
    }
    fflush(stdout);
}

static std::vector<Point> opencv_corners(const Image &im, bool harris)
{
    cv::Mat m((int)im.work->height, (int)im.work->width, CV_32F, im.work->data,
              im.work->stride * sizeof(float));
    std::vector<cv::Point2f> pts;
    cv::goodFeaturesToTrack(m, pts, 100, 1e-4, 3, cv::noArray(), 3, harris, 0.04);
    std::vector<Point> out;
    for (auto &p : pts)
        out.push_back({(p.x + 0.5) / im.scale - 0.5, (p.y + 0.5) / im.scale - 0.5});
    return out;
}

static std::vector<Point> svm_corners(const Image &im, const pf_features *bank,
                                      const pf_svm_model *model, const pf_svm_model *pre,
                                      double threshold, size_t step)
{
    pf_heatmap_params hp;
    pf_heatmap_params_default(&hp);
    hp.step = step;
    hp.prefilter = pre;
    hp.prefilter_threshold = threshold;
    pf_image *heat;
    std::vector<Point> out;
    if (pf_heatmap(bank, model, im.work, &hp, &heat, NULL) != PF_OK)
        return out;
    pf_candidate_params cp;
    pf_candidate_params_default(&cp);
    cp.threshold = -1e30; // rank everything: K decides
    cp.max_candidates = 100;
    cp.scale = (double)step;
    cp.min_distance = 3.0 / (double)step;
    std::vector<pf_candidate> c(100);
    size_t n = 0;
    pf_heatmap_candidates(heat, &cp, c.data(), c.size(), &n);
    pf_image_free(heat);
    for (size_t i = 0; i < n; i++)
        out.push_back({(c[i].x + 0.5) / im.scale - 0.5, (c[i].y + 0.5) / im.scale - 0.5});
    return out;
}

int main(int argc, char **argv)
{
    const char *model_path = "models/corner.model", *pre_path = "models/corner.model.prefilter";
    double threshold = -1e30, size = 80;
    size_t step = 1;
    std::vector<std::string> real;
    size_t synth = 40;
    unsigned long long synth_seed = 900000;
    pf_feature_params fp;
    pf_feature_params_default(&fp);
    for (int i = 1; i + 1 < argc; i += 2) {
        std::string a = argv[i];
        int bad = 0, j = i;
        if (cli_feature_option(argc, argv, &j, &fp, &bad)) {
            if (bad)
                return 2;
            continue;
        }
        if (a == "--model") model_path = argv[i + 1];
        else if (a == "--prefilter") pre_path = argv[i + 1];
        else if (a == "--threshold") threshold = atof(argv[i + 1]);
        else if (a == "--real") real.push_back(argv[i + 1]);
        else if (a == "--synth") synth = strtoul(argv[i + 1], NULL, 10);
        else if (a == "--size") size = atof(argv[i + 1]);
        else if (a == "--step") step = strtoul(argv[i + 1], NULL, 10);
        else { fprintf(stderr, "eval_corners: unknown option %s\n", argv[i]); return 2; }
    }
    pf_svm_model *model = NULL, *pre = NULL;
    if (pf_svm_load_file(model_path, &model) != PF_OK) {
        fprintf(stderr, "eval_corners: cannot load %s\n", model_path);
        return 1;
    }
    if (threshold > -1e29 && pf_svm_load_file(pre_path, &pre) != PF_OK)
        pre = NULL;
    pf_features *bank;
    pf_features_new(&fp, &bank);

    struct Set { const char *name; cli_dataset_options opt; } sets[2];
    cli_dataset_options_default(&sets[0].opt);
    sets[0].name = "synthetic";
    sets[0].opt.synth = synth;
    sets[0].opt.synth_seed = synth_seed;
    sets[0].opt.size = 0; // measure in the rendered image; scaled below
    cli_dataset_options_default(&sets[1].opt);
    sets[1].name = "real";
    sets[1].opt.size = 0;
    for (auto &r : real)
        sets[1].opt.data[sets[1].opt.n_data++] = r.c_str();
    for (auto &s : sets) {
        if (s.opt.synth == 0 && s.opt.n_data == 0)
            continue;
        cli_dataset d;
        if (cli_dataset_load(&s.opt, &d) != 0)
            return 1;
        Tally ours, harris, shi;
        double ms = 0;
        for (size_t i = 0; i < d.n; i++) {
            const cli_dataset_item &it = d.items[i];
            Image im;
            for (size_t c = 0; c < it.n_corners; c++)
                im.truth.push_back({it.points[2 * c], it.points[2 * c + 1]});
            if (im.truth.size() < 2 || it.cube_size <= 0)
                continue; // an empty scene has no corners to find
            double cs = it.cube_size;
            im.cube_size = cs;
            im.scale = size / cs;
            size_t w = (size_t)std::lround(it.intensity->width * im.scale);
            size_t h = (size_t)std::lround(it.intensity->height * im.scale);
            im.scale = (double)w / it.intensity->width;
            if (pf_image_resize(it.intensity, w, h, &im.work) != PF_OK || w < 51 || h < 51)
                continue;
            auto t0 = std::chrono::steady_clock::now();
            score(svm_corners(im, bank, model, pre, threshold, step), im, ours);
            ms += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
            score(opencv_corners(im, true), im, harris);
            score(opencv_corners(im, false), im, shi);
            pf_image_free(im.work);
        }
        report(s.name, "svm", ours);
        report(s.name, "harris", harris);
        report(s.name, "shi_tomasi", shi);
        printf("corners.%s.svm_ms_per_image %.1f\n", s.name, ours.images ? ms / ours.images : 0);
        cli_dataset_free(&d);
    }
    pf_svm_free(model);
    pf_svm_free(pre);
    pf_features_free(bank);
    return 0;
}
