/* Heatmap and detector benchmarks, with the shipped default model: the corner heatmap of a
 * 640x480 scene in full and through the cascade (and how many of the full heatmap's top-K
 * candidates the cascade keeps), and pf_detect() on 640x480 scenes and on them at 320x240;
 * one thread. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "bench.h"
#include "partfit.h"

#define MODEL "models/cube.pfd"
#define K 50

static int compare_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}


/* Whether two detections are one object: every point within 2 px. */
static int same_object(const pf_object *a, const pf_object *b)
{
    if (a->n_points != b->n_points)
        return 0;
    for (size_t j = 0; j < a->n_points; j++)
        if (hypot(a->points[j][0] - b->points[j][0], a->points[j][1] - b->points[j][1]) > 2)
            return 0;
    return 1;
}

/* A 640x480 scene from pf_synth as RGB bytes. */
static uint8_t *scene(uint64_t seed, pf_synth_truth *truth)
{
    pf_synth_params sp;
    pf_synth_params_default(&sp);
    uint8_t *px = malloc(640 * 480 * 3);
    if (!px || pf_synth_render(&sp, seed, PF_RGB8, px, 640 * 3, truth) != PF_OK)
        exit(1);
    return px;
}

int main(void)
{
    pf_detector *det;
    if (pf_detector_load_file(MODEL, &det) != PF_OK) {
        fprintf(stderr, "bench_detect: cannot load %s\n", MODEL);
        return 1;
    }
    pf_detector_desc desc;
    pf_detector_describe(det, &desc);
    pf_features *bank;
    pf_features_new(&desc.features, &bank);
    pf_svm_info info;
    pf_svm_get_info(desc.corner_svm, &info);
    bench_print("heatmap.model_svs", (double)info.n_sv);
    if (desc.prefilter) {
        pf_svm_get_info(desc.prefilter, &info);
        bench_print("heatmap.prefilter_svs", (double)info.n_sv);
    }

    /* Heatmaps: full and cascade on the same scenes; the cascade's recall of the full top-K. */
    const int n_heat = 3;
    double full_ms = 0, short_ms = 0, recall = 0, passed = 0;
    for (int s = 0; s < n_heat; s++) {
        pf_synth_truth truth;
        uint8_t *px = scene(500 + (uint64_t)s, &truth);
        pf_image_view v = {px, 640, 480, 640 * 3, PF_RGB8};
        pf_image *gray, *hf, *hc;
        pf_intensity(&v, &gray);
        pf_heatmap_params hp;
        pf_heatmap_params_default(&hp);
        double t0 = bench_now_ms();
        pf_heatmap(bank, desc.corner_svm, gray, &hp, &hf, NULL);
        double t1 = bench_now_ms();
        hp.prefilter = desc.prefilter;
        hp.prefilter_threshold = desc.prefilter_threshold;
        pf_heatmap_stats st;
        pf_heatmap(bank, desc.corner_svm, gray, &hp, &hc, &st);
        double t2 = bench_now_ms();
        full_ms += t1 - t0;
        short_ms += t2 - t1;
        passed += (double)st.full_evaluated / (double)st.pixels;
        pf_candidate_params cp;
        pf_candidate_params_default(&cp);
        cp.threshold = -INFINITY;
        cp.max_candidates = K;
        cp.subpixel = 0;
        pf_candidate cf[K], cc[K];
        size_t nf, nc;
        pf_heatmap_candidates(hf, &cp, cf, K, &nf);
        pf_heatmap_candidates(hc, &cp, cc, K, &nc);
        size_t kept = 0;
        for (size_t i = 0; i < nf; i++)
            for (size_t j = 0; j < nc; j++)
                if (cf[i].x == cc[j].x && cf[i].y == cc[j].y) {
                    kept++;
                    break;
                }
        recall += nf ? (double)kept / (double)nf : 1;
        pf_image_free(hf);
        pf_image_free(hc);
        pf_image_free(gray);
        free(px);
    }
    bench_print("heatmap.full_vga_ms", full_ms / n_heat);
    bench_print("heatmap.vga_ms", short_ms / n_heat);
    bench_print("heatmap.shortcut_speedup", full_ms / short_ms);
    bench_print("heatmap.shortcut_recall", recall / n_heat);
    bench_print("heatmap.shortcut_pixels_scored", passed / n_heat);

    /* The detector end to end on 640x480 scenes: median and worst over several, one thread;
     * then the same scenes with the levels on two threads (wall time, side by side); and with
     * the candidates untyped, at the same K and at the K of 12 detection had before the part
     * types. */
    enum { N_DET = 9 };
    double times[N_DET], times2[N_DET], untyped[N_DET], untyped12[N_DET], stage[5] = {0};
    double search_untyped = 0, qvga[N_DET], qvga_search = 0, qvga_levels = 0;
    /* Tracking at 320x240 (a video's next frame, here the same one): the best object looked
     * for again on its level, in the window pf_detect_options_track() gives; the frames'
     * full detections beside, the same scenes. */
    double track[N_DET], track_full[N_DET], track_search = 0, track_pixels = 0;
    size_t n_track = 0, track_again = 0;
    pf_detect_options two, plain, plain12;
    pf_detect_options_default(&two);
    two.threads = 2;
    pf_detect_options_default(&plain);
    plain.part_types = 0;
    plain12 = plain;
    plain12.max_candidates = 12;
    plain12.extra_candidates = 18;
    for (int s = 0; s < N_DET; s++) {
        pf_synth_truth truth;
        uint8_t *px = scene(600 + (uint64_t)s, &truth);
        pf_image_view v = {px, 640, 480, 640 * 3, PF_RGB8};
        pf_detections *r;
        double t0 = bench_now_ms();
        if (pf_detect(det, &v, &two, &r) != PF_OK)
            return 1;
        times2[s] = bench_now_ms() - t0;
        pf_detections_free(r);
        t0 = bench_now_ms();
        if (pf_detect(det, &v, NULL, &r) != PF_OK)
            return 1;
        times[s] = bench_now_ms() - t0;
        stage[0] += r->timing.features_ms;
        stage[1] += r->timing.svm_ms;
        stage[2] += r->timing.candidates_ms;
        stage[3] += r->timing.search_ms;
        stage[4] += r->n_levels;
        pf_detections_free(r);
        t0 = bench_now_ms();
        if (pf_detect(det, &v, &plain, &r) != PF_OK)
            return 1;
        untyped[s] = bench_now_ms() - t0;
        search_untyped += r->timing.search_ms;
        pf_detections_free(r);
        t0 = bench_now_ms();
        if (pf_detect(det, &v, &plain12, &r) != PF_OK)
            return 1;
        untyped12[s] = bench_now_ms() - t0;
        pf_detections_free(r);
        /* The scene at 320x240, as the demo page's webcam path sends its frames. */
        pf_image *gray, *small;
        if (pf_intensity(&v, &gray) != PF_OK || pf_image_resize(gray, 320, 240, &small) != PF_OK)
            return 1;
        pf_image_view q = {small->data, 320, 240, small->stride * sizeof(float), PF_GRAYF32};
        t0 = bench_now_ms();
        if (pf_detect(det, &q, NULL, &r) != PF_OK)
            return 1;
        qvga[s] = bench_now_ms() - t0;
        qvga_search += r->timing.search_ms;
        qvga_levels += (double)r->n_levels;
        if (r->n_objects > 0) {
            pf_detect_options to;
            pf_detect_options_default(&to);
            pf_detections *again;
            if (pf_detect_options_track(det, &r->objects[0], 320, 240, PF_TRACK_MARGIN, &to) != PF_OK)
                return 1;
            t0 = bench_now_ms();
            if (pf_detect(det, &q, &to, &again) != PF_OK)
                return 1;
            track[n_track] = bench_now_ms() - t0;
            track_full[n_track++] = qvga[s];
            track_search += again->timing.search_ms;
            track_pixels += (double)(to.roi_width * to.roi_height) / (320.0 * 240.0);
            track_again += again->n_objects > 0 && same_object(&again->objects[0], &r->objects[0]);
            pf_detections_free(again);
        }
        pf_detections_free(r);
        pf_image_free(small);
        pf_image_free(gray);
        free(px);
    }
    qsort(times, N_DET, sizeof times[0], compare_double);
    bench_print("detect.vga_ms", times[N_DET / 2]);
    bench_print("detect.vga_worst_ms", times[N_DET - 1]);
    bench_print("detect.vga_features_ms", stage[0] / N_DET);
    bench_print("detect.vga_svm_ms", stage[1] / N_DET);
    bench_print("detect.vga_candidates_ms", stage[2] / N_DET);
    bench_print("detect.vga_search_ms", stage[3] / N_DET);
    bench_print("detect.vga_levels", stage[4] / N_DET);
    qsort(times2, N_DET, sizeof times2[0], compare_double);
    bench_print("detect.vga_2threads_ms", times2[N_DET / 2]);
    bench_print("detect.threads_speedup", times[N_DET / 2] / times2[N_DET / 2]);
    qsort(untyped, N_DET, sizeof untyped[0], compare_double);
    qsort(untyped12, N_DET, sizeof untyped12[0], compare_double);
    bench_print("detect.vga_untyped_ms", untyped[N_DET / 2]);
    bench_print("detect.vga_untyped_search_ms", search_untyped / N_DET);
    bench_print("detect.types_search_speedup", search_untyped / stage[3]);
    bench_print("detect.vga_untyped_k12_ms", untyped12[N_DET / 2]);
    /* What the page's frame rate is up against: the same scenes at 320x240 (their levels
     * enlarged for cubes of a fifth of the frame), natively, one thread. */
    qsort(qvga, N_DET, sizeof qvga[0], compare_double);
    bench_print("detect.qvga_ms", qvga[N_DET / 2]);
    bench_print("detect.qvga_search_ms", qvga_search / N_DET);
    bench_print("detect.qvga_levels", qvga_levels / N_DET);
    if (n_track > 0) {
        qsort(track, n_track, sizeof track[0], compare_double);
        qsort(track_full, n_track, sizeof track_full[0], compare_double);
        bench_print("detect.track_scenes", (double)n_track);
        bench_print("detect.qvga_track_ms", track[n_track / 2]);
        bench_print("detect.qvga_track_search_ms", track_search / (double)n_track);
        bench_print("detect.track_window_pixels", track_pixels / (double)n_track);
        bench_print("detect.track_speedup", track_full[n_track / 2] / track[n_track / 2]);
        bench_print("detect.track_found_again", (double)track_again / (double)n_track);
    }
    pf_features_free(bank);
    pf_detector_free(det);
    return 0;
}
