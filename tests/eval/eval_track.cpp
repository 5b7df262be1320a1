// make eval, video: a cube followed from one frame to the next (pf_detect_options_track)
// against the next frame detected whole. Frames are 320 x 240 views of a 400 x 300 rendered
// scene (held-out seeds), the second moved by d pixels right or left and d up or down: a
// pan. For each scene whose first frame's best detection is a cube (the PCK rule of
// eval_detect: 5 of its visible corners within 0.1 x its box's larger side, any order), the
// second frame detected whole and tracked from that detection; a detection of the second is
// right by the same rule against the moved truth. And the cube gone: the same detection
// tracked into the frame of another scene (seed + 100000), where any object reported that is
// not one of that scene's cubes is a false track. One thread.
// Then videos: from the same first frames, SEQ_FRAMES - 1 more of a pan of v pixels a frame
// each way that turns back at the scene's edges, through pf_tracker with each of its
// policies; a frame counts where 5 of the cube's corners are in view, and is right where one
// of the tracker's objects is that cube, false where one is no cube of the scene. And of every
// cube in view in those frames (the scenes' others too), the share one of the objects is.
//   eval_track [--model FILE] [--scenes N] [--shift D]... [--speed V]...   (default 400
//   scenes, shifts 4, 8, 16 and 24: the last beyond PF_TRACK_MARGIN's 29 px; speeds 8 and 24)
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <vector>

#include "partfit.h"

enum { SCENE_W = 400, SCENE_H = 300, FRAME_W = 320, FRAME_H = 240, ORIGIN_X = 40, ORIGIN_Y = 30,
       SEQ_FRAMES = 8 };

static double now_ms()
{
    using namespace std::chrono;
    return duration<double, std::milli>(steady_clock::now().time_since_epoch()).count();
}

static bool in_frame(const pf_synth_object &c, int j, double ox, double oy)
{
    const double x = c.corners[j][0] - ox, y = c.corners[j][1] - oy;
    return c.visible[j] && x >= 0 && y >= 0 && x <= FRAME_W - 1 && y <= FRAME_H - 1;
}

// Whether the cube has 5 corners in the frame whose origin is (ox, oy): one the PCK rule can
// find.
static bool findable(const pf_synth_object &c, double ox, double oy)
{
    int n = 0;
    for (int j = 0; j < 7; j++)
        n += in_frame(c, j, ox, oy);
    return c.is_cube && n >= 5;
}

// Whether the object is one of the scene's cubes, the frame's origin at (ox, oy): 5 of the
// cube's visible corners each near a distinct point of the object. With only (a cube's
// index), that cube only.
static bool right(const pf_object &o, const pf_synth_truth &t, double ox, double oy, int only = -1)
{
    for (size_t i = 0; i < t.n_objects; i++) {
        const pf_synth_object &c = t.objects[i];
        if (!c.is_cube || (only >= 0 && (size_t)only != i))
            continue;
        const double tol = 0.1 * std::fmax(c.box[2], c.box[3]);
        bool used[PF_MAX_PARTS] = {false};
        int hits = 0;
        for (int j = 0; j < 7; j++) {
            if (!c.visible[j])
                continue;
            int best = -1;
            double best_d = tol;
            for (size_t q = 0; q < o.n_points; q++) {
                double d = std::hypot(o.points[q][0] + ox - c.corners[j][0], o.points[q][1] + oy - c.corners[j][1]);
                if (!used[q] && d <= best_d) {
                    best = (int)q;
                    best_d = d;
                }
            }
            if (best >= 0) {
                used[best] = true;
                hits++;
            }
        }
        if (hits >= 5)
            return true;
    }
    return false;
}

// Which cube of the scene the object is (-1: none).
static int which(const pf_object &o, const pf_synth_truth &t, double ox, double oy)
{
    for (size_t i = 0; i < t.n_objects; i++)
        if (right(o, t, ox, oy, (int)i))
            return (int)i;
    return -1;
}

// A video's policy: pf_tracker's options, and what it gave.
struct Policy {
    const char *name;
    double retry;
    int predict;
    size_t max_followed;
    int spread = 0;             // whole looks one pyramid level at a time
    bool fresh = false;         // from the first frame, following nothing (else its cubes)
    int videos = 0, frames = 0, found_by_frame = 0, first_found = 0, right = 0, wrong = 0, cubes_in_view = 0, cubes_kept = 0;
    size_t whole = 0, looks = 0;
    double ms = 0;
};

struct Tally {
    int followed = 0, whole_right = 0, tracked_right = 0, tracked_none = 0;
    double whole_ms = 0, tracked_ms = 0, window_pixels = 0;
};

int main(int argc, char **argv)
{
    const char *model = "models/cube.pfd";
    int scenes = 400;
    std::vector<int> shifts, speeds;
    for (int i = 1; i < argc; i++) {
        if (!strcmp(argv[i], "--model") && i + 1 < argc)
            model = argv[++i];
        else if (!strcmp(argv[i], "--scenes") && i + 1 < argc)
            scenes = atoi(argv[++i]);
        else if (!strcmp(argv[i], "--shift") && i + 1 < argc)
            shifts.push_back(atoi(argv[++i]));
        else if (!strcmp(argv[i], "--speed") && i + 1 < argc)
            speeds.push_back(atoi(argv[++i]));
        else {
            fprintf(stderr, "usage: eval_track [--model FILE] [--scenes N] [--shift D]...\n");
            return 2;
        }
    }
    if (shifts.empty())
        shifts = {4, 8, 16, 24};
    if (speeds.empty())
        speeds = {8, 24};
    for (int v : speeds)
        if (v <= 0 || v > ORIGIN_Y) {
            fprintf(stderr, "eval_track: speeds from 1 to %d\n", ORIGIN_Y);
            return 2;
        }
    // The policies side by side: the plain follow (the look near where the cube was, the
    // whole frame when it finds nothing: the tracker without its second look), the tracker
    // (its defaults: a second look twice as far, up to 4 objects followed), the tracker
    // predicting the motion, and the tracker following one object only.
    std::vector<std::vector<Policy>> policies(speeds.size());
    for (auto &p : policies)
        p = {{"plain", 0, 0, 4}, {"tracker", 2, 0, 4}, {"predicting", 2, 1, 4}, {"one", 2, 0, 1},
             {"spread", 2, 0, 4, 1}, {"fresh", 2, 0, 4, 0, true}, {"fresh_spread", 2, 0, 4, 1, true}};
    for (int d : shifts)
        if (d < 0 || d > ORIGIN_Y) {
            fprintf(stderr, "eval_track: shifts from 0 to %d\n", ORIGIN_Y);
            return 2;
        }
    pf_detector *det;
    if (pf_detector_load_file(model, &det) != PF_OK) {
        fprintf(stderr, "eval_track: cannot load %s\n", model);
        return 1;
    }
    pf_synth_params sp;
    pf_synth_params_default(&sp);
    sp.width = SCENE_W;
    sp.height = SCENE_H;
    std::vector<uint8_t> px(SCENE_W * SCENE_H * 3), other(SCENE_W * SCENE_H * 3);
    std::vector<Tally> tally(shifts.size());
    int found_first = 0, gone_false = 0;
    for (int s = 0; s < scenes; s++) {
        pf_synth_truth truth;
        if (pf_synth_render(&sp, 800000 + (uint64_t)s, PF_RGB8, px.data(), SCENE_W * 3, &truth) != PF_OK)
            return 1;
        auto frame = [&](int x, int y) {
            return pf_image_view{px.data() + ((size_t)y * SCENE_W + (size_t)x) * 3, FRAME_W, FRAME_H, SCENE_W * 3, PF_RGB8};
        };
        pf_image_view first = frame(ORIGIN_X, ORIGIN_Y);
        pf_detections *r0;
        if (pf_detect(det, &first, nullptr, &r0) != PF_OK)
            return 1;
        if (r0->n_objects == 0 || !right(r0->objects[0], truth, ORIGIN_X, ORIGIN_Y)) {
            pf_detections_free(r0);
            continue;
        }
        found_first++;
        {
            pf_synth_truth other_truth;
            if (pf_synth_render(&sp, 900000 + (uint64_t)s, PF_RGB8, other.data(), SCENE_W * 3, &other_truth) != PF_OK)
                return 1;
            pf_image_view gone{other.data() + ((size_t)ORIGIN_Y * SCENE_W + ORIGIN_X) * 3, FRAME_W, FRAME_H, SCENE_W * 3, PF_RGB8};
            pf_detect_options o;
            pf_detect_options_default(&o);
            pf_detections *g;
            if (pf_detect_options_track(det, &r0->objects[0], FRAME_W, FRAME_H, PF_TRACK_MARGIN, &o) != PF_OK ||
                pf_detect(det, &gone, &o, &g) != PF_OK)
                return 1;
            for (size_t q = 0; q < g->n_objects; q++)
                gone_false += !right(g->objects[q], other_truth, ORIGIN_X, ORIGIN_Y);
            pf_detections_free(g);
        }
        for (size_t k = 0; k < shifts.size(); k++) {
            const int x = ORIGIN_X + (s & 1 ? shifts[k] : -shifts[k]), y = ORIGIN_Y + (s & 2 ? shifts[k] : -shifts[k]);
            pf_image_view next = frame(x, y);
            Tally &t = tally[k];
            pf_detections *whole, *tracked;
            double t0 = now_ms();
            if (pf_detect(det, &next, nullptr, &whole) != PF_OK)
                return 1;
            double t1 = now_ms();
            pf_detect_options o;
            pf_detect_options_default(&o);
            if (pf_detect_options_track(det, &r0->objects[0], FRAME_W, FRAME_H, PF_TRACK_MARGIN, &o) != PF_OK)
                return 1;
            double t2 = now_ms();
            if (pf_detect(det, &next, &o, &tracked) != PF_OK)
                return 1;
            double t3 = now_ms();
            t.followed++;
            t.whole_ms += t1 - t0;
            t.tracked_ms += t3 - t2;
            t.window_pixels += (double)(o.roi_width * o.roi_height) / (FRAME_W * FRAME_H);
            t.whole_right += whole->n_objects > 0 && right(whole->objects[0], truth, x, y);
            t.tracked_right += tracked->n_objects > 0 && right(tracked->objects[0], truth, x, y);
            t.tracked_none += tracked->n_objects == 0;
            pf_detections_free(whole);
            pf_detections_free(tracked);
        }
        const int cube = which(r0->objects[0], truth, ORIGIN_X, ORIGIN_Y);
        for (size_t k = 0; k < speeds.size(); k++)
            for (Policy &p : policies[k]) {
                pf_tracker_options to;
                pf_tracker_options_default(&to);
                to.retry_scale = p.retry;
                to.predict = p.predict;
                to.max_followed = p.max_followed;
                to.spread = p.spread;
                pf_tracker *tr;
                pf_detections *r;
                if (pf_tracker_new(det, &to, &tr) != PF_OK ||
                    (!p.fresh && pf_tracker_follow(tr, r0->objects, r0->n_objects, FRAME_W, FRAME_H) != PF_OK))
                    return 1;
                int x = ORIGIN_X, y = ORIGIN_Y, vx = s & 1 ? speeds[k] : -speeds[k], vy = s & 2 ? speeds[k] : -speeds[k];
                int first_right = SEQ_FRAMES; // the first frame the cube is right in
                for (int f = p.fresh ? 0 : 1; f < SEQ_FRAMES; f++) {
                    // The pan turns back at the scene's edges.
                    x += f > 0 ? vx : 0;
                    y += f > 0 ? vy : 0;
                    if (x < 0 || x > SCENE_W - FRAME_W) {
                        vx = -vx;
                        x += 2 * vx;
                    }
                    if (y < 0 || y > SCENE_H - FRAME_H) {
                        vy = -vy;
                        y += 2 * vy;
                    }
                    pf_image_view view = frame(x, y);
                    pf_tracker_stats before, after;
                    pf_tracker_get_stats(tr, &before);
                    double t0 = now_ms();
                    if (pf_tracker_detect(tr, &view, nullptr, &r) != PF_OK)
                        return 1;
                    double t1 = now_ms();
                    pf_tracker_get_stats(tr, &after);
                    if (findable(truth.objects[cube], x, y)) {
                        p.frames++;
                        p.ms += t1 - t0;
                        p.whole += after.whole_looks - before.whole_looks;
                        p.looks += after.whole_looks + after.tracked_looks + after.retried_looks -
                                   before.whole_looks - before.tracked_looks - before.retried_looks;
                        bool ok = false, wrong = false;
                        for (size_t q = 0; q < r->n_objects; q++) {
                            ok = ok || right(r->objects[q], truth, x, y, cube);
                            wrong = wrong || which(r->objects[q], truth, x, y) < 0;
                        }
                        p.right += ok;
                        p.wrong += wrong;
                        if (ok && first_right == SEQ_FRAMES)
                            first_right = f;
                    }
                    // Every cube in view, the first frame's best or not.
                    for (size_t i = 0; i < truth.n_objects; i++) {
                        if (!findable(truth.objects[i], x, y))
                            continue;
                        p.cubes_in_view++;
                        for (size_t q = 0; q < r->n_objects; q++)
                            if (right(r->objects[q], truth, x, y, (int)i)) {
                                p.cubes_kept++;
                                break;
                            }
                    }
                    pf_detections_free(r);
                }
                pf_tracker_free(tr);
                if (p.fresh) {
                    p.first_found += first_right;
                    p.found_by_frame += first_right < 3; // within three frames
                    p.videos++;
                }
            }
        pf_detections_free(r0);
    }
    printf("track.scenes %d\n", scenes);
    printf("track.first_frame_cubes %d\n", found_first);
    printf("track.gone_false_tracks %d\n", gone_false);
    for (size_t k = 0; k < shifts.size(); k++) {
        const Tally &t = tally[k];
        const double n = t.followed ? t.followed : 1;
        printf("track.shift%d.whole_right %.4f\n", shifts[k], t.whole_right / n);
        printf("track.shift%d.tracked_right %.4f\n", shifts[k], t.tracked_right / n);
        printf("track.shift%d.tracked_lost %.4f\n", shifts[k], t.tracked_none / n);
        printf("track.shift%d.whole_ms %.1f\n", shifts[k], t.whole_ms / n);
        printf("track.shift%d.tracked_ms %.1f\n", shifts[k], t.tracked_ms / n);
        printf("track.shift%d.speedup %.2f\n", shifts[k], t.tracked_ms > 0 ? t.whole_ms / t.tracked_ms : 0);
        printf("track.shift%d.window_pixels %.3f\n", shifts[k], t.window_pixels / n);
    }
    for (size_t k = 0; k < speeds.size(); k++)
        for (const Policy &p : policies[k]) {
            const double n = p.frames ? p.frames : 1;
            printf("track.video%d.%s.frames %d\n", speeds[k], p.name, p.frames);
            printf("track.video%d.%s.right %.4f\n", speeds[k], p.name, p.right / n);
            printf("track.video%d.%s.false %.4f\n", speeds[k], p.name, p.wrong / n);
            printf("track.video%d.%s.whole_looks %.3f\n", speeds[k], p.name, p.whole / n);
            printf("track.video%d.%s.looks %.3f\n", speeds[k], p.name, p.looks / n);
            printf("track.video%d.%s.ms %.1f\n", speeds[k], p.name, p.ms / n);
            printf("track.video%d.%s.cubes_in_view %d\n", speeds[k], p.name, p.cubes_in_view);
            if (p.fresh) {
                const double nv = p.videos ? p.videos : 1;
                printf("track.video%d.%s.first_right_frame %.3f\n", speeds[k], p.name, p.first_found / nv);
                printf("track.video%d.%s.right_within_3_frames %.4f\n", speeds[k], p.name, p.found_by_frame / nv);
            }
            printf("track.video%d.%s.cubes_kept %.4f\n", speeds[k], p.name,
                   p.cubes_in_view ? (double)p.cubes_kept / p.cubes_in_view : 0);
        }
    pf_detector_free(det);
    return 0;
}
