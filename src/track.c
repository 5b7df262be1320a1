/* Video: objects followed from frame to frame (pf_tracker). A policy over pf_detect and
 * pf_detect_options_track: where to look in the next frame, what to do when a look comes
 * back empty, and when to look at the whole frame for others. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "internal.h"

/* One object followed. */
typedef struct followed {
    pf_object object;           /* where it was last */
    int moving;                 /* it was followed from the frame before: motion holds how */
    double motion[2];           /* it moved then (the mean shift of its points seen in both) */
} followed;

struct pf_tracker {
    const pf_detector *detector;
    pf_tracker_options options;
    pf_tracker_stats stats;
    size_t width, height;       /* the last frame's */
    size_t n_followed;
    followed followed[PF_TRACKER_MAX_FOLLOWED];
    size_t since_whole;         /* frames since the last look at the whole frame */
    size_t next_level;          /* spread: the level the next whole look takes (from 1) */
};

void pf_tracker_options_default(pf_tracker_options *o)
{
    if (!o)
        return;
    o->margin = PF_TRACK_MARGIN;
    o->retry_scale = 2;
    o->predict = 0;
    o->refresh = 15;
    o->max_followed = 4;
    o->spread = 0;
}

static int options_valid(const pf_tracker_options *o)
{
    return o->margin > 0 && o->margin <= 1 &&
           (o->retry_scale == 0 || (o->retry_scale > 1 && o->retry_scale < 1e6)) &&
           (o->predict == 0 || o->predict == 1) && (o->spread == 0 || o->spread == 1) &&
           o->max_followed >= 1 &&
           o->max_followed <= PF_TRACKER_MAX_FOLLOWED;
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
    t->next_level = 1;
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
    tracker->n_followed = tracker->stats.n_followed = 0;
    tracker->since_whole = 0;
    tracker->next_level = 1;
}

enum pf_status pf_tracker_follow(pf_tracker *tracker, const pf_object *objects, size_t n,
                                 size_t width, size_t height)
{
    if (!tracker || (!objects && n > 0))
        return PF_ERR_NULL;
    if (n > tracker->options.max_followed)
        n = tracker->options.max_followed;
    /* What pf_detect_options_track would refuse is refused now, not at the next frame. */
    for (size_t i = 0; i < n; i++) {
        pf_detect_options probe;
        pf_detect_options_default(&probe);
        enum pf_status st = pf_detect_options_track(tracker->detector, &objects[i], width, height,
                                                    tracker->options.margin, &probe);
        if (st != PF_OK)
            return st;
    }
    if (n == 0 && (width == 0 || height == 0 || width > PF_IMAGE_MAX_SIDE || height > PF_IMAGE_MAX_SIDE))
        return PF_ERR_SIZE;
    memset(tracker->followed, 0, sizeof tracker->followed);
    for (size_t i = 0; i < n; i++)
        tracker->followed[i].object = objects[i];
    tracker->n_followed = tracker->stats.n_followed = n;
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

/* Whether two objects are one: 4 of b's points (or all, when it has fewer) each within a
 * tenth of a's size of one of a's. Two objects followed can come upon the same one. */
static int same_object(const pf_object *a, const pf_object *b)
{
    const double tol = 0.1 * a->level_size;
    size_t near = 0;
    for (size_t j = 0; j < b->n_points; j++)
        for (size_t k = 0; k < a->n_points; k++)
            if (hypot(b->points[j][0] - a->points[k][0], b->points[j][1] - a->points[k][1]) <= tol) {
                near++;
                break;
            }
    return near >= (b->n_points < 4 ? b->n_points : 4);
}

/* The looks near a followed object: where it should be, then farther around where it was.
 * *out: the detections of the look that found it, or NULL. */
static enum pf_status look_for(pf_tracker *t, const pf_image_view *frame,
                               const pf_detect_options *base, const followed *f,
                               pf_detect_options *used, enum pf_look *look, pf_detections **out)
{
    pf_object predicted = f->object; /* moved on as it moved last */
    if (t->options.predict && f->moving)
        for (size_t j = 0; j < predicted.n_points; j++) {
            predicted.points[j][0] += f->motion[0];
            predicted.points[j][1] += f->motion[1];
        }
    enum pf_status st = look_near(t, frame, base, &predicted, t->options.margin, used, out);
    t->stats.tracked_looks++;
    *look = PF_LOOK_TRACKED;
    /* Lost: once more around where it was, farther (a motion started, sped up or turned). */
    const double farther = fmin(1, t->options.retry_scale * t->options.margin);
    if (st == PF_OK && !found(*out) && farther > t->options.margin) {
        pf_detections_free(*out);
        st = look_near(t, frame, base, &f->object, farther, used, out);
        t->stats.retried_looks++;
        *look = PF_LOOK_RETRIED;
    }
    if (st != PF_OK || !found(*out)) {
        pf_detections_free(*out);
        *out = NULL;
    }
    return st;
}

/* The objects found by the looks, as one result: each look near a followed object gives its
 * best object (the one it followed), a whole look beside them (a refresh, spread) its every
 * object, best first, none twice, at most MERGED_MAX; every look's candidates, levels and
 * times; the heatmap of the best object's look. from[i] is the followed object that
 * objects[i] was found from, SIZE_MAX for a whole look's. */
#define MERGED_MAX (2 * PF_TRACKER_MAX_FOLLOWED)
typedef struct merged {
    pf_detections *r;
    size_t from[MERGED_MAX];
} merged;

/* Adds o, from `from`, to m->r (which has room for one more object): the better of it and an
 * object that is the same one, in score order; false when o is not kept. */
static int merge_object(merged *m, const pf_object *o, size_t from, size_t cap)
{
    pf_detections *r = m->r;
    const size_t size = sizeof r->objects[0];
    for (size_t i = 0; i < r->n_objects; i++)
        if (same_object(&r->objects[i], o) || same_object(o, &r->objects[i])) {
            if (r->objects[i].score >= o->score)
                return 0;
            memmove(&r->objects[i], &r->objects[i + 1], (r->n_objects - i - 1) * size);
            memmove(&m->from[i], &m->from[i + 1], (r->n_objects - i - 1) * sizeof m->from[0]);
            r->n_objects--;
            break;
        }
    size_t at = 0;
    while (at < r->n_objects && r->objects[at].score >= o->score)
        at++;
    if (at >= cap)
        return 0;
    if (r->n_objects == cap)
        r->n_objects--; /* the worst makes room */
    memmove(&r->objects[at + 1], &r->objects[at], (r->n_objects - at) * size);
    memmove(&m->from[at + 1], &m->from[at], (r->n_objects - at) * sizeof m->from[0]);
    r->objects[at] = *o;
    m->from[at] = from;
    r->n_objects++;
    return 1;
}

/* Merges a look's first n_take objects (from `from`) into m, at most cap objects in all. */
static enum pf_status merge(merged *m, pf_detections *look, size_t from, size_t n_take, size_t cap)
{
    pf_detections *r = m->r;
    if (!r && !(r = m->r = calloc(1, sizeof *r)))
        return PF_ERR_NOMEM;
    pf_candidate *cand = realloc(r->candidates, (r->n_candidates + look->n_candidates + 1) * sizeof *cand);
    if (!cand)
        return PF_ERR_NOMEM;
    r->candidates = cand;
    pf_object *objects = realloc(r->objects, (r->n_objects + n_take + 1) * sizeof *objects);
    if (!objects)
        return PF_ERR_NOMEM;
    r->objects = objects;
    memcpy(cand + r->n_candidates, look->candidates, look->n_candidates * sizeof *cand);
    r->n_candidates += look->n_candidates;
    r->n_levels += look->n_levels;
    if (look->pyramid_levels > r->pyramid_levels)
        r->pyramid_levels = look->pyramid_levels; /* a whole look's */
    pf_detect_timing *sum = &r->timing;
    const pf_detect_timing *one = &look->timing;
    sum->intensity_ms += one->intensity_ms;
    sum->features_ms += one->features_ms;
    sum->svm_ms += one->svm_ms;
    sum->candidates_ms += one->candidates_ms;
    sum->search_ms += one->search_ms;
    sum->total_ms += one->total_ms;
    for (size_t k = 0; k < n_take && k < look->n_objects; k++) {
        const double best = r->n_objects > 0 ? r->objects[0].score : -INFINITY;
        if (merge_object(m, &look->objects[k], from, cap) && r->objects[0].score > best &&
            look->heatmap) { /* the best object's */
            pf_image_free(r->heatmap);
            r->heatmap = look->heatmap;
            look->heatmap = NULL;
            r->heatmap_scale = look->heatmap_scale;
            r->heatmap_step = look->heatmap_step;
            r->heatmap_x0 = look->heatmap_x0;
            r->heatmap_y0 = look->heatmap_y0;
        }
    }
    return PF_OK;
}

/* A look at the whole frame: every level, or with spread one: the level `lost` (a followed
 * object no look found, or NULL) was on, else the options' level if they name one (a caller
 * that keeps the turn itself), else the next in turn. */
static enum pf_status look_whole(pf_tracker *t, const pf_image_view *frame,
                                 const pf_detect_options *base, const pf_object *lost,
                                 pf_detections **out)
{
    pf_detect_options o = *base;
    size_t lost_level = 0;
    if (t->options.spread) {
        if (frame->width != t->width || frame->height != t->height)
            t->next_level = 1; /* another pyramid */
        if (lost)
            lost_level = pf__pyramid_level_of(t->detector, base, frame->width, frame->height,
                                              lost->level_size);
        o.level = lost_level ? lost_level : base->level ? base->level : t->next_level;
    }
    enum pf_status st = pf_detect(t->detector, frame, &o, out);
    if (st != PF_OK)
        return st;
    t->stats.whole_looks++;
    t->stats.whole_level = o.level;
    if (t->options.spread && !lost_level)
        t->next_level = o.level < (*out)->pyramid_levels ? o.level + 1 : 1;
    return PF_OK;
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
    const pf_tracker_stats before = t->stats;
    const size_t level_before = t->next_level;
    const int following = t->n_followed > 0 && frame->width == t->width && frame->height == t->height;
    const int refresh = !following || (t->options.refresh > 0 && t->since_whole + 1 >= t->options.refresh);
    pf_detections *r = NULL;
    merged m = {NULL, {0}};
    enum pf_look look = PF_LOOK_WHOLE; /* the best object's look, and its options */
    pf_detect_options best_used = base;
    enum pf_status st = PF_OK;
    if (refresh)
        st = look_whole(t, frame, &base, NULL, &r);
    /* A refresh of one level (spread) does not stand for the objects followed: they are
     * looked for beside it. */
    const int beside = refresh && t->options.spread;
    int from_looks = 0; /* r is merged from the looks, m.from says where each object came from */
    if (st == PF_OK && following && (!found(r) || beside)) {
        for (size_t i = 0; i < t->n_followed && st == PF_OK; i++) {
            pf_detect_options used;
            enum pf_look kind;
            pf_detections *tried = NULL;
            st = look_for(t, frame, &base, &t->followed[i], &used, &kind, &tried);
            if (st == PF_OK && tried) {
                const double best = found(m.r) ? m.r->objects[0].score : -INFINITY;
                st = merge(&m, tried, i, 1, MERGED_MAX);
                if (st == PF_OK && m.r->objects[0].score > best) {
                    look = kind;
                    best_used = used;
                }
            }
            pf_detections_free(tried);
        }
        if (st == PF_OK && found(m.r)) {
            if (r) { /* the refresh's candidates and times, and (beside) its objects */
                const double best = m.r->objects[0].score;
                size_t cap = m.r->n_objects > base.max_objects ? m.r->n_objects : base.max_objects;
                st = merge(&m, r, SIZE_MAX, r->n_objects, cap < MERGED_MAX ? cap : MERGED_MAX);
                if (st == PF_OK && m.r->objects[0].score > best) {
                    look = PF_LOOK_WHOLE;
                    best_used = base;
                }
            }
            pf_detections_free(r);
            r = m.r;
            m.r = NULL;
            from_looks = 1;
        } else if (st == PF_OK && !r) {
            /* Every one lost: the whole frame, for them or for others (spread: on the level
             * of the best of them). */
            st = look_whole(t, frame, &base, &t->followed[0].object, &r);
        }
    }
    pf_detections_free(m.r);
    if (st != PF_OK) {
        pf_detections_free(r);
        t->stats = before;
        t->next_level = level_before;
        return st; /* the tracker as it was */
    }
    /* What the next frame follows. A whole look's objects may be read in another order than
     * those followed, so their motion is not known. */
    followed next[PF_TRACKER_MAX_FOLLOWED];
    size_t n_next = 0;
    for (size_t i = 0; i < r->n_objects && n_next < t->options.max_followed; i++) {
        followed *f = &next[n_next++];
        memset(f, 0, sizeof *f);
        f->object = r->objects[i];
        if (from_looks && m.from[i] != SIZE_MAX) {
            const pf_object *was = &t->followed[m.from[i]].object;
            f->moving = was->n_points == f->object.n_points && !strcmp(was->model, f->object.model);
            if (f->moving)
                mean_shift(was, &f->object, f->motion);
        }
    }
    memcpy(t->followed, next, n_next * sizeof next[0]);
    t->n_followed = n_next;
    t->width = frame->width;
    t->height = frame->height;
    t->since_whole = t->stats.whole_looks > before.whole_looks ? 0 : t->since_whole + 1;
    t->stats.frames++;
    t->stats.last_look = look;
    t->stats.n_followed = n_next;
    t->stats.roi_x = best_used.roi_x;
    t->stats.roi_y = best_used.roi_y;
    t->stats.roi_width = best_used.roi_width;
    t->stats.roi_height = best_used.roi_height;
    *out = r;
    return PF_OK;
}
