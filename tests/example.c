/* The README's example, built against the installed library by tests/cli/install.sh: cubes in
 * a picture with the default detector, then in a video's next frame. The picture here is a rendered scene, the one make demo
 * uses (partfit synth --seed 23 renders pf_synth_render()'s seed 23 x 2^32 first); a program of
 * yours passes its own pixels. */
#include <partfit.h>
#include <stdio.h>
#include <stdlib.h>

int main(int argc, char **argv)
{
    const char *model = argc > 1 ? argv[1] : "models/cube.pfd";
    pf_detector *detector;
    enum pf_status status = pf_detector_load_file(model, &detector);
    if (status != PF_OK) {
        fprintf(stderr, "%s: %s\n", model, pf_status_str(status));
        return 1;
    }

    pf_synth_params scene;
    pf_synth_params_default(&scene); /* 640 x 480 */
    unsigned char *rgb = malloc(scene.width * scene.height * 3);
    pf_synth_truth truth;
    if (!rgb || pf_synth_render(&scene, (uint64_t)23 << 32, PF_RGB8, rgb, scene.width * 3, &truth) != PF_OK)
        return 1;
    pf_image_view view = {rgb, scene.width, scene.height, scene.width * 3, PF_RGB8};

    pf_detections *found;
    status = pf_detect(detector, &view, NULL, &found); /* NULL: the default options */
    if (status != PF_OK) {
        fprintf(stderr, "detect: %s\n", pf_status_str(status));
        return 1;
    }
    for (size_t i = 0; i < found->n_objects; i++) {
        const pf_object *o = &found->objects[i];
        printf("%s: score %.2f, rigidity %.3f\n", o->model, o->score, o->rigidity);
        for (size_t j = 0; j < o->n_points; j++)
            printf("  corner %zu at (%.1f, %.1f)%s\n", j, o->points[j][0], o->points[j][1],
                   o->observed[j] ? "" : " (predicted: not seen)");
    }
    printf("%zu objects in %.0f ms\n", found->n_objects, found->timing.total_ms);

    /* A video (here the same picture twice): a tracker looks at the whole frame first, then
     * for each cube near where it was, on its level. */
    pf_tracker_options to;
    pf_tracker_options_default(&to); /* to.spread = 1: whole looks a level at a time */
    pf_tracker *tracker;
    if (pf_tracker_new(detector, &to, &tracker) != PF_OK)
        return 1;
    for (int frame = 0; frame < 2; frame++) {
        pf_detections *next;
        if (pf_tracker_detect(tracker, &view, NULL, &next) != PF_OK)
            return 1;
        pf_tracker_stats stats;
        pf_tracker_get_stats(tracker, &stats);
        printf("frame %d: %zu cube%s, %s, in %.0f ms\n", frame, next->n_objects,
               next->n_objects == 1 ? "" : "s", stats.last_look == PF_LOOK_WHOLE ? "whole" : "followed",
               next->timing.total_ms);
        pf_detections_free(next);
    }
    pf_tracker_free(tracker);

    pf_detections_free(found);
    pf_detector_free(detector);
    free(rgb);
    return 0;
}
