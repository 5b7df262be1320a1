// make eval, where the detector loses cubes: each cube on a pyramid level of its own, where it
// measures the training size (as the detector's nearest level would), with the detector's
// heatmap and candidates there. Two questions a cube must pass to be found:
//   - its corners among the level's strongest candidates (the detector's max_candidates +
//     extra_candidates, 30), within 6% of its size: the corner stage; and 4 of them among the
//     max_candidates strongest (12), which alone may seed an object;
//   - the objective of the labelled corners, with the heatmap's margins there, against the
//     detector's threshold: whether the shape model and the margins could report it at all,
//     were every corner found exactly. And the same for the corners that were found.
// And of the corners not found: how many the heatmap has a peak for within the tolerance, that
// peak's rank among all the level's peaks and its margin, against the found corners' margins.
// With a part-type SVM in the bundle: how many of the found corners take a type, and how many
// of those the right one (their model point's).
// Cubes with at least 5 corners in view; the labels' order is taken as the model's up to its
// relabelings (pf_cube_relabelings), the best of them.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "real_photos.h"

struct Setup {
    const pf_detector *det;
    pf_detector_desc desc;
    pf_features *bank;
    pf_detect_options opt;
    double threshold;
    size_t k;
    double tolerance;
};

struct Tally {
    int cubes = 0, visible = 0, found = 0, five_found = 0, four_seeds = 0, labelled_pass = 0, found_pass = 0;
    int visible_by_index[7] = {0}, found_by_index[7] = {0}, missed_with_peak = 0, typed = 0, typed_right = 0;
    std::vector<double> labelled_F, found_margins, missed_peak_margin, missed_peak_rank;
};

static double median(std::vector<double> v)
{
    if (v.empty())
        return NAN;
    std::sort(v.begin(), v.end());
    return v[v.size() / 2];
}

// The best objective over the model's relabelings of these points (observed: which count);
// *best_r (may be NULL) the relabeling that gives it.
static double objective(const pf_shape *shape, const double (*pts)[2], const unsigned char *observed,
                        const double *margin, double beta, int *best_r = NULL)
{
    const unsigned char *rel = pf_cube_relabelings();
    double best = -INFINITY;
    for (int r = 0; r < PF_CUBE_RELABELINGS; r++) {
        double p[7][2], conf = 0;
        unsigned char o[7];
        for (int j = 0; j < 7; j++) {
            int q = rel[r * 7 + j];
            p[j][0] = pts[q][0];
            p[j][1] = pts[q][1];
            o[j] = observed[q];
            conf += observed[q] ? margin[q] : 0;
        }
        pf_shape_result sr;
        if (pf_shape_fit(shape, &p[0][0], o, &sr) == PF_OK && std::isfinite(sr.score) &&
            sr.score + beta * conf > best) {
            best = sr.score + beta * conf;
            if (best_r)
                *best_r = r;
        }
    }
    return best;
}

// One cube: corners in image pixels (all 7, projected), which are in view.
static int cube(const Setup &s, const pf_image *gray, const double (*corners)[2],
                const unsigned char *visible, Tally &t)
{
    double scale = cli_cube_level_scale(corners, visible, s.desc.train_size, gray->width, gray->height);
    if (scale == 0)
        return 0;
    int n_visible = 0;
    for (int a = 0; a < 7; a++)
        n_visible += visible[a] != 0;
    size_t w = (size_t)std::lround((double)gray->width * scale), h = (size_t)std::lround((double)gray->height * scale);
    pf_image *level = NULL, *heat = NULL;
    if (pf_image_resize(gray, w, h, &level) != PF_OK)
        return 1;
    // Every peak of the level, strongest first (where the corners not found rank; not typed, as
    // that would classify every peak), and the detector's candidates: its s.k strongest, typed.
    pf_detect_options every = s.opt;
    every.candidate_threshold = -INFINITY;
    every.part_types = 0;
    size_t n_peaks = 0, nc = 0, cap = (size_t)w * h;
    std::vector<pf_candidate> peaks(cap), c(s.k);
    if (pf_detector_level_candidates(s.det, level, &every, cap, peaks.data(), &n_peaks, &heat) != PF_OK ||
        pf_detector_level_candidates(s.det, level, &s.opt, s.k, c.data(), &nc, NULL) != PF_OK)
        return 1;
    double at[7][2], found_at[7][2], label_margin[7], found_margin[7];
    unsigned char found[7];
    int n_found = 0, n_seeds = 0;
    std::vector<bool> taken(nc);
    for (int j = 0; j < 7; j++) {
        at[j][0] = (corners[j][0] + 0.5) * scale - 0.5;
        at[j][1] = (corners[j][1] + 0.5) * scale - 0.5;
        long hx = std::lround(at[j][0] / (double)s.opt.step), hy = std::lround(at[j][1] / (double)s.opt.step);
        hx = std::min(std::max(hx, 0L), (long)heat->width - 1);
        hy = std::min(std::max(hy, 0L), (long)heat->height - 1);
        label_margin[j] = heat->data[(size_t)hy * heat->stride + (size_t)hx];
        int best = -1;
        double best_d = s.tolerance * s.desc.train_size;
        for (size_t k = 0; k < nc; k++) {
            double d = std::hypot(c[k].x - at[j][0], c[k].y - at[j][1]);
            if (!taken[k] && d <= best_d) {
                best_d = d;
                best = (int)k;
            }
        }
        found[j] = visible[j] && best >= 0;
        for (size_t k = 0; visible[j] && k < nc && k < s.opt.max_candidates; k++)
            if (std::hypot(c[k].x - at[j][0], c[k].y - at[j][1]) <= s.tolerance * s.desc.train_size) {
                n_seeds++;
                break;
            }
        t.visible_by_index[j] += visible[j] != 0;
        t.found_by_index[j] += found[j];
        if (visible[j] && !found[j]) {
            for (size_t k = 0; k < n_peaks; k++)
                if (std::hypot(peaks[k].x - at[j][0], peaks[k].y - at[j][1]) <= s.tolerance * s.desc.train_size) {
                    t.missed_with_peak++;
                    t.missed_peak_rank.push_back((double)k + 1);
                    t.missed_peak_margin.push_back(peaks[k].confidence);
                    break;
                }
        }
        if (found[j]) {
            t.found_margins.push_back(c[best].confidence);
            taken[best] = true;
            found_at[j][0] = c[best].x;
            found_at[j][1] = c[best].y;
            found_margin[j] = c[best].confidence;
            n_found++;
        } else {
            found_at[j][0] = at[j][0];
            found_at[j][1] = at[j][1];
            found_margin[j] = 0;
        }
    }
    const pf_shape *shape = s.desc.shapes[0];
    double beta = s.opt.confidence_weight;
    int r = 0;
    double labelled = objective(shape, at, visible, label_margin, beta, &r);
    if (s.desc.type_svm) {
        // Label q is model point j where the relabeling maps j to q.
        pf_shape_desc sd;
        pf_shape_describe(shape, &sd);
        const unsigned char *rel = pf_cube_relabelings();
        for (int j = 0; j < 7; j++) {
            int q = rel[r * 7 + j];
            if (!found[q])
                continue;
            int type = -2;
            for (size_t k = 0; k < nc; k++)
                if (c[k].x == found_at[q][0] && c[k].y == found_at[q][1])
                    type = c[k].type;
            t.typed += type >= 0;
            t.typed_right += type >= 0 && type == sd.type[j];
        }
    }
    double with_found = n_found >= 4 ? objective(shape, found_at, found, found_margin, beta) : -INFINITY;
    t.cubes++;
    t.visible += n_visible;
    t.found += n_found;
    t.five_found += n_found >= 5;
    t.four_seeds += n_seeds >= 4;
    t.labelled_pass += labelled >= s.threshold;
    t.found_pass += with_found >= s.threshold;
    t.labelled_F.push_back(labelled);
    pf_image_free(heat);
    pf_image_free(level);
    return 0;
}

static void report(const char *set, const Tally &t)
{
    double n = t.cubes ? (double)t.cubes : 1;
    printf("levels.%s.cubes %d\n", set, t.cubes);
    printf("levels.%s.corner_recall %.4f\n", set, t.visible ? (double)t.found / t.visible : 0);
    printf("levels.%s.cubes_with_5_corners_found %.4f\n", set, t.five_found / n);
    printf("levels.%s.cubes_with_4_corners_among_seeds %.4f\n", set, t.four_seeds / n);
    printf("levels.%s.cubes_passing_at_labelled_corners %.4f\n", set, t.labelled_pass / n);
    printf("levels.%s.median_objective_at_labelled_corners %.2f\n", set, median(t.labelled_F));
    printf("levels.%s.cubes_passing_at_found_corners %.4f\n", set, t.found_pass / n);
    printf("levels.%s.corner_recall_by_index", set); // 0 the front vertex, 1 3 5 its edges' ends
    for (int j = 0; j < 7; j++)
        printf(" %.3f", t.visible_by_index[j] ? (double)t.found_by_index[j] / t.visible_by_index[j] : NAN);
    printf("\n");
    int missed = t.visible - t.found;
    printf("levels.%s.missed_corners_with_a_peak %.4f\n", set, missed ? (double)t.missed_with_peak / missed : NAN);
    printf("levels.%s.missed_corners_peak_median_rank %.0f\n", set, median(t.missed_peak_rank));
    printf("levels.%s.missed_corners_peak_median_margin %.3f\n", set, median(t.missed_peak_margin));
    printf("levels.%s.found_corners_median_margin %.3f\n", set, median(t.found_margins));
    if (t.typed) {
        printf("levels.%s.found_corners_typed %.4f\n", set, t.found ? (double)t.typed / t.found : NAN);
        printf("levels.%s.typed_corners_right %.4f\n", set, (double)t.typed_right / t.typed);
    }
    fflush(stdout);
}

int main(int argc, char **argv)
{
    const char *model = "models/cube.pfd";
    std::vector<std::string> real;
    size_t n_synth = 100;
    uint64_t seed = 800000; // eval_detect's held-out scenes
    for (int i = 1; i + 1 < argc; i += 2) {
        std::string a = argv[i];
        if (a == "--model") model = argv[i + 1];
        else if (a == "--real") real.push_back(argv[i + 1]);
        else if (a == "--synth") n_synth = strtoul(argv[i + 1], NULL, 10);
        else if (a == "--seed") seed = strtoull(argv[i + 1], NULL, 10);
        else { fprintf(stderr, "eval_levels: unknown option %s\n", argv[i]); return 2; }
    }
    pf_detector *det;
    if (pf_detector_load_file(model, &det) != PF_OK) {
        fprintf(stderr, "eval_levels: cannot load %s\n", model);
        return 1;
    }
    Setup s;
    s.det = det;
    pf_detector_describe(det, &s.desc);
    if (pf_features_new(&s.desc.features, &s.bank) != PF_OK)
        return 1;
    pf_detect_options_default(&s.opt);
    s.k = s.opt.max_candidates + s.opt.extra_candidates;
    s.tolerance = 0.06;
    pf_shape_desc sd;
    pf_shape_describe(s.desc.shapes[0], &sd);
    s.threshold = std::isnan(s.desc.threshold) ? 2 * sd.missing_penalty : s.desc.threshold;
    if (sd.n_points != 7) {
        fprintf(stderr, "eval_levels: the bundle's first shape is not a 7-corner cube\n");
        return 1;
    }

    if (n_synth > 0) {
        pf_synth_params sp;
        pf_synth_params_default(&sp);
        std::vector<uint8_t> px(sp.width * sp.height * 3);
        Tally t;
        for (size_t i = 0; i < n_synth; i++) {
            pf_synth_truth truth;
            if (pf_synth_render(&sp, seed + i, PF_RGB8, px.data(), sp.width * 3, &truth) != PF_OK)
                return 1;
            pf_image_view v = {px.data(), sp.width, sp.height, sp.width * 3, PF_RGB8};
            pf_image *gray;
            if (pf_intensity(&v, &gray) != PF_OK)
                return 1;
            for (size_t o = 0; o < truth.n_objects; o++)
                if (truth.objects[o].is_cube && cube(s, gray, truth.objects[o].corners, truth.objects[o].visible, t))
                    return 1;
            pf_image_free(gray);
        }
        report("synthetic", t);
    }
    for (auto &spec : real) {
        Tally t;
        bool ok = each_real_photo("eval_levels", spec, [&](const pf_image_annotation &ia, const pf_image_view &v) {
            pf_image *gray;
            if (pf_intensity(&v, &gray) != PF_OK)
                return false;
            bool fine = true;
            for (size_t o = 0; fine && o < ia.n_objects; o++) {
                // Labels in partfit's order where geometry tells (all 7 seen), else as given.
                pf_object_annotation ob = ia.objects[o];
                if (ob.n_parts != 7)
                    continue;
                pf_cube_canonicalize(&ob);
                fine = cube(s, gray, ob.parts, ob.visible, t) == 0;
            }
            pf_image_free(gray);
            return fine;
        });
        if (!ok)
            return 1;
        report("real", t);
    }
    pf_features_free(s.bank);
    pf_detector_free(det);
    return 0;
}
