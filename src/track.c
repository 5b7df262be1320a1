/* Video: an object followed from frame to frame (pf_tracker). A policy over pf_detect and
 * pf_detect_options_track: where to look in the next frame, what to do when that look comes
 * back empty, and when to look at the whole frame for others. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "internal.h"

struct pf_tracker {
    const pf_detector *detector;
    pf_tracker_options options;
    pf_tracker_stats stats;
    size_t width, height;       /* the last frame's */
    int following;              /* an object is followed: last holds it */
    pf_object last;
    int moving;                 /* last was followed from the frame before: motion holds how */
    double motion[2];           /* it moved then (the mean shift of its points seen in both) */
    size_t since_whole;         /* frames since the last look at the whole frame */
};

void pf_tracker_options_default(pf_tracker_options *o)
{
    if (!o)
        return;
    o->margin = PF_TRACK_MARGIN;
    o->retry_scale = 2;
    o->predict = 0;
    o->refresh = 15;
}

static int options_valid(const pf_tracker_options *o)
{
    return o->margin > 0 && o->margin <= 1 &&
           (o->retry_scale == 0 || (o->retry_scale > 1 && o->retry_scale < 1e6)) &&
           (o->predict == 0 || o->predict == 1);
}

enum pf_status pf_tracker_new(const pf_detector *detector, const pf_tracker_options *options,
                              pf_tracker **out)
{
    if (!out)
        return PF_ERR_NULL;
    *out = NULL;
    if (!detector)
        return PF_ERR_NULL;
    pf_tracker_options o;
    if (options)
        o = *options;
    else
        pf_tracker_options_default(&o);
    if (!options_valid(&o))
        return PF_ERR_ARG; /* NaN too */
    pf_tracker *t = calloc(1, sizeof *t);
    if (!t)
        return PF_ERR_NOMEM;
    t->detector = detector;
    t->options = o;
    *out = t;
    return PF_OK;
}

void pf_tracker_free(pf_tracker *tracker)
{
    free(tracker);
}

void pf_tracker_reset(pf_tracker *tracker)
{
    if (!tracker)
        return;
    tracker->following = tracker->moving = 0;
    tracker->since_whole = 0;
}

enum pf_status pf_tracker_follow(pf_tracker *tracker, const pf_object *object, size_t width,
                                 size_t height)
{
    if (!tracker || !object)
        return PF_ERR_NULL;
    /* What pf_detect_options_track would refuse is refused now, not at the next frame. */
    pf_detect_options probe;
    pf_detect_options_default(&probe);
    enum pf_status st = pf_detect_options_track(tracker->detector, object, width, height,
                                                tracker->options.margin, &probe);
    if (st != PF_OK)
        return st;
    tracker->last = *object;
    tracker->following = 1;
    tracker->moving = 0;
    tracker->width = width;
    tracker->height = height;
    tracker->since_whole = 0;
    return PF_OK;
}

void pf_tracker_get_stats(const pf_tracker *tracker, pf_tracker_stats *stats)
{
    if (tracker && stats)
        *stats = tracker->stats;
}

/* The mean shift from a to b of the points observed in both; of all points when none is. */
static void mean_shift(const pf_object *a, const pf_object *b, double shift[2])
{
    double sx = 0, sy = 0;
    size_t n = 0;
    for (int pass = 0; pass < 2 && n == 0; pass++)
        for (size_t j = 0; j < a->n_points; j++)
            if (pass == 1 || (a->observed[j] && b->observed[j])) {
                sx += b->points[j][0] - a->points[j][0];
                sy += b->points[j][1] - a->points[j][1];
                n++;
            }
    shift[0] = n ? sx / (double)n : 0;
    shift[1] = n ? sy / (double)n : 0;
}

/* A look near where `near` is, `margin` around it. *out is NULL (and PF_OK) when the object
 * lies wholly off the frame: there is nothing to look at. */
static enum pf_status look_near(const pf_tracker *t, const pf_image_view *frame,
                                const pf_detect_options *base, const pf_object *near,
                                double margin, pf_detect_options *used, pf_detections **out)
{
    *out = NULL;
    *used = *base;
    enum pf_status st = pf_detect_options_track(t->detector, near, frame->width, frame->height,
                                                margin, used);
    if (st == PF_ERR_ARG)
        return PF_OK;
    return st == PF_OK ? pf_detect(t->detector, frame, used, out) : st;
}

static int found(const pf_detections *r)
{
    return r && r->n_objects > 0;
}

enum pf_status pf_tracker_detect(pf_tracker *t, const pf_image_view *frame,
                                 const pf_detect_options *options, pf_detections **out)
{
    if (!out)
        return PF_ERR_NULL;
    *out = NULL;
    if (!t || !frame)
        return PF_ERR_NULL;
    pf_detect_options base;
    if (options)
        base = *options;
    else
        pf_detect_options_default(&base);
    const int following = t->following && frame->width == t->width && frame->height == t->height;
    const int refresh = !following || (t->options.refresh > 0 && t->since_whole + 1 >= t->options.refresh);
    pf_detections *r = NULL, *tried = NULL;
    pf_detect_options near; /* the options of the last look near the object */
    enum pf_look look = PF_LOOK_WHOLE;
    size_t whole = 0, tracked = 0, retried = 0;
    enum pf_status st = PF_OK;
    if (refresh) {
        st = pf_detect(t->detector, frame, &base, &r);
        whole++;
    }
    if (st == PF_OK && following && !found(r)) {
        /* Where the object should be now: moved on as it moved last. */
        pf_object predicted = t->last;
        if (t->options.predict && t->moving)
            for (size_t j = 0; j < predicted.n_points; j++) {
                predicted.points[j][0] += t->motion[0];
                predicted.points[j][1] += t->motion[1];
            }
        st = look_near(t, frame, &base, &predicted, t->options.margin, &near, &tried);
        tracked++;
        look = PF_LOOK_TRACKED;
        /* Lost: once more around where it was, farther (a motion started, stopped or turned). */
        const double farther = fmin(1, t->options.retry_scale * t->options.margin);
        if (st == PF_OK && !found(tried) && farther > t->options.margin) {
            pf_detections_free(tried);
            st = look_near(t, frame, &base, &t->last, farther, &near, &tried);
            retried++;
            look = PF_LOOK_RETRIED;
        }
        if (st == PF_OK && found(tried)) {
            pf_detections_free(r);
            r = tried;
            tried = NULL;
        } else if (st == PF_OK && !r) {
            /* Lost for good: the whole frame, for it or for others. */
            st = pf_detect(t->detector, frame, &base, &r);
            whole++;
            look = PF_LOOK_WHOLE;
        } else {
            look = PF_LOOK_WHOLE;
        }
    }
    pf_detections_free(tried);
    if (st != PF_OK) {
        pf_detections_free(r);
        return st; /* the tracker as it was */
    }
    /* What the next frame follows. A whole look's best object may be read in another order
     * than the one followed, so its motion is not known. */
    const int was_followed = look != PF_LOOK_WHOLE && found(r) &&
                             r->objects[0].n_points == t->last.n_points &&
                             !strcmp(r->objects[0].model, t->last.model);
    if (found(r)) {
        if (was_followed)
            mean_shift(&t->last, &r->objects[0], t->motion);
        t->moving = was_followed;
        t->last = r->objects[0];
        t->following = 1;
    } else {
        t->following = t->moving = 0;
    }
    t->width = frame->width;
    t->height = frame->height;
    t->since_whole = whole ? 0 : t->since_whole + 1;
    t->stats.frames++;
    t->stats.whole_looks += whole;
    t->stats.tracked_looks += tracked;
    t->stats.retried_looks += retried;
    t->stats.last_look = look;
    const pf_detect_options *used = look == PF_LOOK_WHOLE ? &base : &near;
    t->stats.roi_x = used->roi_x;
    t->stats.roi_y = used->roi_y;
    t->stats.roi_width = used->roi_width;
    t->stats.roi_height = used->roi_height;
    *out = r;
    return PF_OK;
}
