// make eval, the detector end to end: detection recall and precision, median corner error
// and time per image, on held-out synthetic scenes of every kind the renderer makes (cubes,
// empty scenes, impossible figures) and on real photos.
//
// A detection is right when at least 5 of a true cube's visible corners lie within 0.1 x the
// larger side of the cube's bounding box of its points (the PCK rule used for SUN Primitive
// cuboids), corners matched one to one, nearest first, whatever order either side lists them
// in. Each true cube is matched at most once, detections best first.
//
// A cube with fewer than 5 corners in view (cut by the frame, hidden behind another) can be
// found by no detection under that rule, so it is left out of recall ("don't care", as
// PASCAL VOC's difficult objects and KITTI's DontCare regions are): a detection that matches
// every visible corner of such a cube (at least 3) counts neither as right nor as false.
// recall_all_boxes keeps every box in the count, as the figures before did.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "real_photos.h"

struct Cube {
    std::vector<std::pair<double, double>> corners; // visible ones
    double tolerance;
    bool findable() const { return corners.size() >= 5; }
};

// Corners of the cube within tolerance of the detection's points, one to one.
static int matched(const pf_object &o, const Cube &c, std::vector<double> *errors)
{
    std::vector<std::pair<double, std::pair<int, int>>> pairs;
    for (size_t i = 0; i < c.corners.size(); i++)
        for (size_t j = 0; j < o.n_points; j++) {
            double d = std::hypot(o.points[j][0] - c.corners[i].first, o.points[j][1] - c.corners[i].second);
            if (d <= c.tolerance)
                pairs.push_back({d, {(int)i, (int)j}});
        }
    std::sort(pairs.begin(), pairs.end());
    std::vector<bool> ui(c.corners.size()), uj(o.n_points);
    int n = 0;
    std::vector<double> errs;
    for (auto &p : pairs)
        if (!ui[p.second.first] && !uj[p.second.second]) {
            ui[p.second.first] = uj[p.second.second] = true;
            n++;
            errs.push_back(p.first);
        }
    if (errors && n >= 5)
        errors->insert(errors->end(), errs.begin(), errs.end());
    return n;
}

static Cube make_cube(const double (*pts)[2], const unsigned char *vis, size_t n)
{
    Cube c;
    double x0 = 1e30, y0 = 1e30, x1 = -1e30, y1 = -1e30;
    for (size_t k = 0; k < n; k++) {
        x0 = std::min(x0, pts[k][0]);
        y0 = std::min(y0, pts[k][1]);
        x1 = std::max(x1, pts[k][0]);
        y1 = std::max(y1, pts[k][1]);
        if (vis[k])
            c.corners.push_back({pts[k][0], pts[k][1]});
    }
    c.tolerance = 0.1 * std::max(x1 - x0, y1 - y0);
    return c;
}

struct Tally {
    int cubes = 0, boxes = 0, detections = 0, right = 0, ignored = 0, images = 0;
    // cubes: the findable ones; boxes: all; right: cubes found; ignored: on unfindable cubes
    std::vector<double> errors, ms;
};

static void score(const pf_detections *r, const std::vector<Cube> &cubes, Tally &t, double ms)
{
    t.images++;
    t.ms.push_back(ms);
    t.boxes += (int)cubes.size();
    for (const Cube &c : cubes)
        t.cubes += c.findable();
    std::vector<bool> used(cubes.size());
    for (size_t k = 0; k < r->n_objects; k++) {
        int best = -1, best_n = 4;
        for (size_t c = 0; c < cubes.size(); c++) {
            if (used[c] || !cubes[c].findable())
                continue;
            int n = matched(r->objects[k], cubes[c], NULL);
            if (n > best_n) {
                best_n = n;
                best = (int)c;
            }
        }
        if (best >= 0) {
            used[best] = true;
            t.detections++;
            t.right++;
            matched(r->objects[k], cubes[best], &t.errors);
            continue;
        }
        bool on_unfindable = false;
        for (size_t c = 0; c < cubes.size() && !on_unfindable; c++)
            if (!used[c] && !cubes[c].findable() && cubes[c].corners.size() >= 3 &&
                matched(r->objects[k], cubes[c], NULL) == (int)cubes[c].corners.size()) {
                used[c] = true;
                on_unfindable = true;
            }
        if (on_unfindable)
            t.ignored++;
        else
            t.detections++;
    }
}

static double median(std::vector<double> v)
{
    if (v.empty())
        return NAN;
    std::sort(v.begin(), v.end());
    return v[v.size() / 2];
}

// The figures' prefix: "detect", or "detect_NAME" with --name (another bundle side by side).
static std::string prefix = "detect";

static void report(const char *set, const Tally &t)
{
    const char *p = prefix.c_str();
    printf("%s.%s.images %d\n", p, set, t.images);
    printf("%s.%s.cubes %d\n", p, set, t.cubes);
    printf("%s.%s.boxes_all %d\n", p, set, t.boxes);
    printf("%s.%s.recall %.4f\n", p, set, t.cubes ? (double)t.right / t.cubes : 0);
    printf("%s.%s.recall_all_boxes %.4f\n", p, set, t.boxes ? (double)t.right / t.boxes : 0);
    printf("%s.%s.ignored_detections %d\n", p, set, t.ignored);
    printf("%s.%s.precision %.4f\n", p, set, t.detections ? (double)t.right / t.detections : 1);
    printf("%s.%s.false_detections_per_image %.4f\n", p, set, t.images ? (double)(t.detections - t.right) / t.images : 0);
    printf("%s.%s.median_corner_error_px %.3f\n", p, set, median(t.errors));
    printf("%s.%s.median_ms_per_image %.1f\n", p, set, median(t.ms));
    fflush(stdout);
}

static double now_ms()
{
    return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

int main(int argc, char **argv)
{
    const char *model = "models/cube.pfd";
    std::vector<std::string> real;
    size_t n_synth = 100;
    uint64_t seed = 800000;
    pf_detect_options opt;
    pf_detect_options_default(&opt);
    for (int i = 1; i + 1 < argc; i += 2) {
        std::string a = argv[i];
        if (a == "--model") model = argv[i + 1];
        else if (a == "--name") prefix = std::string("detect_") + argv[i + 1];
        else if (a == "--real") real.push_back(argv[i + 1]);
        else if (a == "--synth") n_synth = strtoul(argv[i + 1], NULL, 10);
        else if (a == "--seed") seed = strtoull(argv[i + 1], NULL, 10);
        else if (a == "--threshold") opt.threshold = atof(argv[i + 1]);
        else if (a == "-K") opt.max_candidates = strtoul(argv[i + 1], NULL, 10);
        else if (a == "--seed-members") opt.seed_members = strtoul(argv[i + 1], NULL, 10);
        else if (a == "--extra-candidates") opt.extra_candidates = strtoul(argv[i + 1], NULL, 10);
        else if (a == "--beta") opt.confidence_weight = atof(argv[i + 1]);
        else if (a == "--step") opt.step = strtoul(argv[i + 1], NULL, 10);
        else if (a == "--min-size") opt.min_size = atof(argv[i + 1]);
        else if (a == "--max-size") opt.max_size = atof(argv[i + 1]);
        else if (a == "--level-ratio") opt.level_ratio = atof(argv[i + 1]);
        else if (a == "--min-distance") opt.min_distance = atof(argv[i + 1]);
        else if (a == "--min-rigidity") opt.min_rigidity = atof(argv[i + 1]);
        else if (a == "--search-rigidity") opt.search_rigidity = atof(argv[i + 1]);
        else if (a == "--candidate-threshold") opt.candidate_threshold = atof(argv[i + 1]);
        else if (a == "--max-missing") opt.max_missing = strtoul(argv[i + 1], NULL, 10);
        else if (a == "--min-edge-support") opt.min_edge_support = atof(argv[i + 1]);
        else if (a == "--refine-radius") opt.refine_radius = atof(argv[i + 1]);
        else if (a == "--threads") opt.threads = strtoul(argv[i + 1], NULL, 10);
        else { fprintf(stderr, "eval_detect: unknown option %s\n", argv[i]); return 2; }
    }
    pf_detector *det;
    if (pf_detector_load_file(model, &det) != PF_OK) {
        fprintf(stderr, "eval_detect: cannot load %s\n", model);
        return 1;
    }
    // Synthetic: every kind, 640x480, seeds never used in training.
    if (n_synth > 0) {
        pf_synth_params sp;
        pf_synth_params_default(&sp);
        std::vector<uint8_t> px(sp.width * sp.height * 3);
        Tally all, empty, impossible;
        for (size_t i = 0; i < n_synth; i++) {
            pf_synth_truth truth;
            if (pf_synth_render(&sp, seed + i, PF_RGB8, px.data(), sp.width * 3, &truth) != PF_OK)
                return 1;
            std::vector<Cube> cubes;
            for (size_t o = 0; o < truth.n_objects; o++)
                if (truth.objects[o].is_cube)
                    cubes.push_back(make_cube(truth.objects[o].corners, truth.objects[o].visible, 7));
            pf_image_view v = {px.data(), sp.width, sp.height, sp.width * 3, PF_RGB8};
            pf_detections *r;
            double t0 = now_ms();
            if (pf_detect(det, &v, &opt, &r) != PF_OK)
                return 1;
            double ms = now_ms() - t0;
            score(r, cubes, all, ms);
            if (truth.kind == PF_SYNTH_EMPTY)
                score(r, cubes, empty, ms);
            if (truth.kind == PF_SYNTH_IMPOSSIBLE)
                score(r, cubes, impossible, ms);
            pf_detections_free(r);
        }
        report("synthetic", all);
        printf("%s.synthetic.empty_scene_false_detections_per_image %.4f\n", prefix.c_str(),
               empty.images ? (double)(empty.detections - empty.right) / empty.images : 0);
        printf("%s.synthetic.impossible_scene_false_detections_per_image %.4f\n", prefix.c_str(),
               impossible.images ? (double)(impossible.detections - impossible.right) / impossible.images : 0);
    }
    // Real photos: cubes as annotated.
    for (auto &spec : real) {
        Tally t;
        bool ok = each_real_photo("eval_detect", spec, [&](const pf_image_annotation &ia, const pf_image_view &v) {
            std::vector<Cube> cubes;
            for (size_t o = 0; o < ia.n_objects; o++)
                cubes.push_back(make_cube(ia.objects[o].parts, ia.objects[o].visible, ia.objects[o].n_parts));
            pf_detections *r;
            double t0 = now_ms();
            if (pf_detect(det, &v, &opt, &r) != PF_OK)
                return false;
            score(r, cubes, t, now_ms() - t0);
            pf_detections_free(r);
            return true;
        });
        if (!ok)
            return 1;
        report("real", t);
    }
    pf_detector_free(det);
    return 0;
}
