/*
 * partfit - find objects in images by their parts.
 *
 * The pipeline, one section of this header per stage:
 *   image -> intensity -> gradient -> patch features (a bank of blurred masks)
 *         -> part SVM (a margin heatmap) -> candidates
 *         -> shape model (weighted affine MLE) -> exact correspondence search -> detections
 *
 * Conventions (as in quirc, libdeflate, VLFeat):
 *   - Every function that can fail returns an enum pf_status; PF_OK is 0.
 *     pf_status_str() gives a sentence for any status.
 *   - Objects are opaque, made by pf_x_new(..., &out) and released by pf_x_free(), which
 *     accepts NULL. On failure *out is set to NULL and nothing is left allocated.
 *   - Inputs are const and stay the caller's; the library keeps no pointer to them unless a
 *     function says so. Results are plain structs.
 *   - Sizes are size_t and are checked for overflow. The library never prints, never exits
 *     and never asserts on user input.
 *   - A function that fails writes nothing to its outputs, unless it says otherwise.
 */
#ifndef PARTFIT_H
#define PARTFIT_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#if defined(PF_BUILDING_LIBRARY) && defined(__GNUC__)
#define PF_API __attribute__((visibility("default")))
#else
#define PF_API
#endif

/* ---- version and status ----------------------------------------------------------------- */

#define PF_VERSION_MAJOR 0
#define PF_VERSION_MINOR 1
#define PF_VERSION_PATCH 0
#define PF_VERSION_STRING "0.1.0"

/* The library's version string, "MAJOR.MINOR.PATCH" (may differ from the header's). */
PF_API const char *pf_version(void);

enum pf_status {
    PF_OK = 0,
    PF_ERR_NULL,        /* a required pointer argument is NULL */
    PF_ERR_ARG,         /* an argument is out of its documented range (or NaN) */
    PF_ERR_SIZE,        /* a size is zero, too large, overflows, or does not fit */
    PF_ERR_NOMEM,       /* out of memory */
    PF_ERR_FORMAT,      /* unknown pixel format or wrong kind of data */
    PF_ERR_PARSE,       /* a file or buffer is malformed, truncated or hostile */
    PF_ERR_IO,          /* a file could not be opened, read or written */
    PF_ERR_UNSUPPORTED, /* well-formed but not supported (e.g. a precomputed-kernel SVM) */
    PF_ERR_DEGENERATE,  /* too few points, or a degenerate (e.g. collinear) configuration */
    PF_ERR_MISMATCH,    /* parts that must agree do not (e.g. feature dimension vs model) */
    PF_ERR_NOT_FOUND,   /* a requested item does not exist */
    PF_STATUS_COUNT_    /* not a status: the number of them */
};

/* A short English sentence for a status; never NULL, also for unknown values. */
PF_API const char *pf_status_str(enum pf_status status);

/* ---- images ------------------------------------------------------------------------------ */

enum pf_pixel_format {
    PF_GRAY8 = 0, /* 1 byte a pixel */
    PF_RGB8,      /* 3 bytes a pixel, R G B */
    PF_RGBA8,     /* 4 bytes a pixel, R G B A (alpha is ignored) */
    PF_GRAYF32    /* 1 float a pixel, any finite range */
};

/* A view of the caller's pixels: row y starts at (const uint8_t *)data + y * stride.
 * stride is in bytes and must be at least width * bytes_per_pixel. */
typedef struct pf_image_view {
    const void *data;
    size_t width, height, stride;
    enum pf_pixel_format format;
} pf_image_view;

/* A library-owned single-channel float image. Pixel (x, y) is data[y * stride + x];
 * stride is in floats. Made by pf_image_new() and friends, freed by pf_image_free(). */
typedef struct pf_image {
    size_t width, height, stride;
    float *data;
} pf_image;

/* Bytes a pixel of a format, 0 for an unknown format. */
PF_API size_t pf_pixel_size(enum pf_pixel_format format);

/* Checks a view: non-NULL data, known format, non-zero sizes, stride >= row bytes, and that
 * height * stride fits in size_t. PF_OK, PF_ERR_NULL, PF_ERR_FORMAT or PF_ERR_SIZE. */
PF_API enum pf_status pf_image_view_check(const pf_image_view *view);

/* A zero-filled width x height image. Sizes up to PF_IMAGE_MAX_SIDE a side. */
#define PF_IMAGE_MAX_SIDE ((size_t)1 << 16)
PF_API enum pf_status pf_image_new(size_t width, size_t height, pf_image **out);
PF_API void pf_image_free(pf_image *image);

/* Intensity of a view as a float image. 8-bit formats map to [0, 1]; colour is reduced by
 * the Rec. 601 luma weights 0.299 R + 0.587 G + 0.114 B; PF_GRAYF32 is copied as it is
 * (a non-finite pixel gives PF_ERR_ARG). */
PF_API enum pf_status pf_intensity(const pf_image_view *view, pf_image **out);

/* A resampled copy (area averaging when shrinking, bilinear when enlarging), for pyramids. */
PF_API enum pf_status pf_image_resize(const pf_image *src, size_t width, size_t height,
                                      pf_image **out);

/* ---- gradient ---------------------------------------------------------------------------- */

/* The gradient operator is the 3x3 Sobel pair scaled by 1/8, so that a unit ramp gives a
 * gradient of 1:
 *   gx(x,y) = [ I(x+1,y-1) + 2 I(x+1,y) + I(x+1,y+1) - I(x-1,y-1) - 2 I(x-1,y) - I(x-1,y+1) ] / 8
 * and gy likewise with x and y exchanged (y grows downwards). Pixels outside the image
 * repeat the nearest edge pixel. Magnitude is hypot(gx, gy); orientation atan2(gy, gx). */
PF_API enum pf_status pf_gradient(const pf_image *intensity, pf_image **gx, pf_image **gy);

/* The same operator at one pixel (the features' reference path uses it). */
PF_API enum pf_status pf_gradient_at(const pf_image *intensity, size_t x, size_t y,
                                     float *gx, float *gy);

/* ---- patch features ---------------------------------------------------------------------- */

/*
 * The descriptor of a pixel p projects the gradient in the patch_size x patch_size patch
 * centred on p onto a bank of blurred geometric masks, then scales it to unit length.
 *
 * Mask geometry. Let h = (patch_size - 1) / 2, rho = ceil(3 blur_sigma) the radius of the
 * blur kernel k (a Gaussian of blur_sigma sampled at integer offsets, truncated at rho and
 * normalised to sum 1), and R = h - rho the largest sample radius, so that every blurred mask
 * lies wholly inside the patch. Sample points are s(k, r) = (round(r cos t_k), round(r sin t_k))
 * for directions t_k = 2 pi k / n_directions and radii r = 1..R (y grows downwards).
 *   - Ray masks ("edges running out from the centre"): for each direction k and radial band b
 *     (the radii r with floor((r - 1) n_bands / R) == b), the mean over the band's sample points.
 *   - Ring masks: for each ring i (the radii r with floor((r - 1) n_rings / R) == i), the mean
 *     over the sample points of every direction at those radii.
 * A mask is the blur of its sample points:  M_j(o) = (1/|S_j|) sum_{s in S_j} k(o_x - s_x) k(o_y - s_y).
 * Descriptor components are ordered rays first (direction-major: j = k n_bands + b), then rings.
 * pf_features_mask() returns M_j so it can be drawn.
 *
 * What the masks see (enum pf_feature_kind):
 *   - PF_FEAT_MAGNITUDE: every mask sees the gradient magnitude |g| (the paper's choice).
 *   - PF_FEAT_ORIENTED: a ray mask of direction t sees (g . n)^2 / |g| = |g| cos^2(angle between
 *     g and n), n = (-sin t, cos t) the ray's normal: the gradient of an edge running along the
 *     ray; ring masks see |g|. (0 where |g| = 0.)
 *
 * Border rule: the patch of a pixel near the border sees zero gradient outside the image (the
 * gradient inside is computed with the edge pixels repeated, see pf_gradient).
 *
 * Unit length: the descriptor is v / |v|; a patch with no gradient at all (v = 0) gives the
 * zero vector. Multiplying the image by a constant c > 0 leaves the descriptor unchanged.
 *
 * The image must be at least patch_size on each side (else PF_ERR_SIZE).
 */
enum pf_feature_kind {
    PF_FEAT_MAGNITUDE = 0,
    PF_FEAT_ORIENTED = 1
};

typedef struct pf_feature_params {
    int patch_size;          /* odd, >= 9; default 51 */
    int n_directions;        /* ray directions, >= 1; default 45 */
    int n_bands;             /* radial bands per ray, 1..R; default 6 */
    int n_rings;             /* rings, 0..R; default 7 */
    double blur_sigma;       /* > 0; default 2.0 (so rho = 6, R = 19 for patch 51) */
    enum pf_feature_kind kind; /* default PF_FEAT_ORIENTED */
} pf_feature_params;
/* Default: 45 x 6 rays + 7 rings = 277 masks, the paper's dimension. */

PF_API void pf_feature_params_default(pf_feature_params *params);

typedef struct pf_features pf_features;

/* A feature bank: checks the parameters (PF_ERR_ARG) and builds the masks. */
PF_API enum pf_status pf_features_new(const pf_feature_params *params, pf_features **out);
PF_API void pf_features_free(pf_features *features);
/* The descriptor dimension (number of masks); 0 for NULL. */
PF_API size_t pf_features_dim(const pf_features *features);
/* The parameters the bank was made with; NULL for NULL. */
PF_API const pf_feature_params *pf_features_params(const pf_features *features);
/* Mask j as patch_size * patch_size floats, row-major, centre at (h, h). */
PF_API enum pf_status pf_features_mask(const pf_features *features, size_t j, float *out,
                                       size_t out_len);

/* The reference path (the definition): the descriptor of pixel (x, y) of an intensity image by
 * explicit masks and plain dot products, in double precision. out has dim floats. */
PF_API enum pf_status pf_features_reference(const pf_features *features,
                                            const pf_image *intensity, size_t x, size_t y,
                                            float *out, size_t out_len);

/* The fast path. A feature map holds what the bank needs of one image (its blurred gradient
 * channels); it keeps no pointer to the image. Descriptors then come out a pixel, a row band
 * or the whole image at a time, equal to the reference's to float rounding. */
typedef struct pf_feature_map pf_feature_map;

PF_API enum pf_status pf_feature_map_new(const pf_features *features, const pf_image *intensity,
                                         pf_feature_map **out);
PF_API void pf_feature_map_free(pf_feature_map *map);

/* Descriptors of the pixels (x, y) with x = 0, step, 2 step, ... < width and
 * y = y0, y0 + step, ... < y1, row by row: out[((y - y0) / step * nx + x / step) * dim + j],
 * nx = ceil(width / step). out_len (in floats) must be at least the rows' count * nx * dim.
 * The map may be shared by threads: this function only reads it. */
PF_API enum pf_status pf_feature_map_rows(const pf_feature_map *map, size_t y0, size_t y1,
                                          size_t step, float *out, size_t out_len);

/* One pixel's descriptor from the map. */
PF_API enum pf_status pf_feature_map_at(const pf_feature_map *map, size_t x, size_t y,
                                        float *out, size_t out_len);

/* ---- candidates (shared by the heatmap, the search and the detector) --------------------- */

/* A candidate part: a peak of a part heatmap, or a point from the caller's own detector. */
typedef struct pf_candidate {
    double x, y;       /* pixel coordinates, origin at the top-left pixel's centre */
    double confidence; /* the part detector's score (an SVM margin: > 0 means "a part") */
    int type;          /* part type for multi-class detectors; -1 = any model point */
} pf_candidate;

/* ---- annotations ------------------------------------------------------------------------- */

/*
 * Annotated images: dlib's imglab XML (read and write; boxes with named parts, the parts'
 * names being their indices "0", "1", ...) and the JSON layout of the real-rubik data set
 * (read). For cubes the 7 parts are ordered: the front vertex where three faces meet, then the
 * outline corners counter-clockwise as seen on screen (y down).
 */
#define PF_MAX_PARTS 32

typedef struct pf_object_annotation {
    char label[32];                 /* e.g. "cube"; "" if none */
    double box[4];                  /* x, y, width, height; all 0 when not given */
    size_t n_parts;                 /* <= PF_MAX_PARTS */
    double parts[PF_MAX_PARTS][2];  /* x, y */
    unsigned char visible[PF_MAX_PARTS]; /* 0 = the part is missing (not seen or not labelled) */
} pf_object_annotation;

typedef struct pf_image_annotation {
    char *file;                     /* as written in the file (relative to it, usually) */
    size_t width, height;           /* 0 when not given */
    char kind[32];                  /* e.g. "cube", "empty", "impossible"; "" if none */
    size_t n_objects;
    pf_object_annotation *objects;
} pf_image_annotation;

typedef struct pf_annotations {
    size_t n_images;
    pf_image_annotation *images;
} pf_annotations;

/* ---- later stages ------------------------------------------------------------------------ */
/* SVM inference (svm.c), heatmap and candidates (heatmap.c), affine fit (affine.c), shape
 * models (shape.c), correspondence search (search.c), synthetic scenes (synth.c),
 * annotations (annotations.c) and the detector (detect.c) add their sections below. */

#ifdef __cplusplus
}
#endif

#endif /* PARTFIT_H */
