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
    PF_ERR_LIMIT,       /* a work limit the caller set was reached before the answer */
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

/* The descriptors of n candidates of the map's image, each at its nearest pixel (clamped to
 * the image): out[i * dim + j], out_len >= n * dim floats. Positions must be finite
 * (PF_ERR_ARG). What a detector's part-type SVM classifies, and is trained on. */
PF_API enum pf_status pf_feature_map_at_points(const pf_feature_map *map, const pf_candidate *c,
                                               size_t n, float *out, size_t out_len);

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
    unsigned char ignore;           /* imglab's ignore='1': neither a positive nor a negative */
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

/* ---- SVM models -------------------------------------------------------------------------- */

/*
 * SVM inference on models trained by libsvm (svm-train, or partfit's trainer) and kept in
 * libsvm's text model format, without libsvm: the core builds for WebAssembly.
 *
 * Formats: libsvm 3.24 (Debian's) and 3.37, whose one-class models may carry
 * "prob_density_marks". Every svm_type and kernel except the precomputed kernel, which is
 * refused with PF_ERR_UNSUPPORTED. A model that is malformed, truncated or hostile (huge or
 * negative counts, NaN or inf anywhere, SV indices not strictly increasing, a missing SV
 * section, trailing garbage) gives PF_ERR_PARSE. Saving writes the bytes svm_save_model()
 * writes (coefficients and parameters %.17g, SV values %.8g): a model libsvm saved comes back
 * byte for byte. Numbers are read and written with '.' whatever the C locale.
 *
 * Two ways to predict:
 *
 *   Exact mode (pf_svm_predict_values() and friends, double precision): the decision values,
 *   labels and probabilities are bit-identical to libsvm's svm_predict_values(),
 *   svm_predict() and svm_predict_probability() on the same model file and input, on the same
 *   machine (same C library exp() and tanh(); partfit is built without FMA contraction). It
 *   sums in libsvm's order, but many support vectors at a time in SIMD lanes.
 *
 *   Fast mode (pf_svm_fast_decision(), float32, dense batches, for heatmaps): SVs stored as a
 *   float matrix with precomputed norms (RBF: |x - s|^2 = |x|^2 + |s|^2 - 2 x.s), blocks of
 *   inputs x SVs in SIMD registers (AVX2 chosen at load time on x86-64, SIMD128 under
 *   Emscripten) and a float exp() accurate to a few ulp. Guarantee: wherever an exact decision
 *   value d satisfies |d| > 1e-4 * scale, with scale = |rho| + sum_i |coef_i K(x, s_i)|, the
 *   fast value has the same sign (so labels agree whenever every pairwise value is that
 *   clear); in practice fast values are within about 1e-6 * scale of exact ones. One
 *   exception: in WebAssembly a detector's own SVMs (those pf_detector_describe() hands out)
 *   take 16-bit integer dot products, twice as fast there, whose error can reach about
 *   sqrt(dim) / 46000 of |x| |s| in a dot product (README, "The q16 variant").
 *
 * Input vectors. Sparse: n (index, value) pairs, indices >= 0 and strictly increasing (no -1
 * terminator), values any double (non-finite values give what libsvm gives). Dense: x[j] is
 * feature j + 1 (libsvm indices start at 1), values finite (else PF_ERR_ARG); a dense vector
 * gives exactly what libsvm gives for the same features as sparse nodes. Vectors may be
 * shorter or longer than the model's dimension: missing features are 0, as in libsvm.
 *
 * A model is read-only once loaded: any number of threads may predict with it at once.
 */
enum pf_svm_type { /* libsvm's numbering */
    PF_SVM_C_SVC = 0,
    PF_SVM_NU_SVC = 1,
    PF_SVM_ONE_CLASS = 2,
    PF_SVM_EPSILON_SVR = 3,
    PF_SVM_NU_SVR = 4
};

enum pf_svm_kernel { /* libsvm's numbering */
    PF_SVM_LINEAR = 0,      /* x.s */
    PF_SVM_POLY = 1,        /* (gamma x.s + coef0)^degree */
    PF_SVM_RBF = 2,         /* exp(-gamma |x - s|^2) */
    PF_SVM_SIGMOID = 3,     /* tanh(gamma x.s + coef0) */
    PF_SVM_PRECOMPUTED = 4  /* never loaded: PF_ERR_UNSUPPORTED */
};

/* One sparse feature (the same members as libsvm's svm_node). */
typedef struct pf_svm_node {
    int index;
    double value;
} pf_svm_node;

typedef struct pf_svm_model pf_svm_model;

/* What a model is. Pointers point into the model and live as long as it. */
typedef struct pf_svm_info {
    enum pf_svm_type svm_type;
    enum pf_svm_kernel kernel;
    int degree;                 /* as in the file (0 unless polynomial) */
    double gamma, coef0;        /* as in the file (0 when the kernel has none) */
    size_t nr_class;            /* classes; 2 for one-class and regression, as libsvm */
    size_t n_sv;                /* support vectors (total_sv) */
    size_t n_decision_values;   /* nr_class (nr_class - 1) / 2 for C/nu-SVC, else 1 */
    size_t dim;                 /* the largest feature index in any SV (0 if none) */
    const int *labels;          /* nr_class labels in libsvm's order; NULL unless given */
    const int *sv_per_class;    /* nr_class counts (nr_sv); NULL unless given */
    int has_probability;        /* pf_svm_predict_probability() works: probA and probB
                                   (C/nu-SVC), or prob_density_marks (one-class, 3.37) */
    int has_svr_sigma;          /* regression with probA: the Laplace scale below */
    double svr_sigma;           /* what svm-predict -b 1 reports for regression */
    int fast_available;         /* fast mode works (the model fits a dense float matrix) */
} pf_svm_info;

/* Loading: the whole of a model file, or of a buffer of size bytes (need not end in NUL). */
PF_API enum pf_status pf_svm_load_file(const char *path, pf_svm_model **out);
PF_API enum pf_status pf_svm_load_buffer(const void *data, size_t size, pf_svm_model **out);
PF_API void pf_svm_free(pf_svm_model *model);
PF_API enum pf_status pf_svm_get_info(const pf_svm_model *model, pf_svm_info *out);

/* Saving in libsvm's format. pf_svm_save_size() gives the text's length in bytes;
 * pf_svm_save_buffer() writes it (no NUL) if capacity allows (else PF_ERR_SIZE, nothing
 * written) and sets *written. */
PF_API enum pf_status pf_svm_save_file(const pf_svm_model *model, const char *path);
PF_API enum pf_status pf_svm_save_size(const pf_svm_model *model, size_t *size);
PF_API enum pf_status pf_svm_save_buffer(const pf_svm_model *model, void *buffer,
                                         size_t capacity, size_t *written);

/* Exact mode. dec receives n_decision_values values (dec_len at least that, else
 * PF_ERR_SIZE) in libsvm's order: pairs (0,1), (0,2), ..., (1,2), ... of the label order, a
 * positive value voting for the first class of the pair. label (may be NULL in _values and
 * _probability) receives svm_predict()'s answer: the label voted for, +1 / -1 for one-class,
 * the value for regression. */
PF_API enum pf_status pf_svm_predict_values(const pf_svm_model *model, const pf_svm_node *x,
                                            size_t n, double *dec, size_t dec_len,
                                            double *label);
PF_API enum pf_status pf_svm_predict(const pf_svm_model *model, const pf_svm_node *x, size_t n,
                                     double *label);
/* svm_predict_probability(): prob receives nr_class probabilities in label order (Platt
 * sigmoids coupled pairwise) for C/nu-SVC, or 2 (normal, outlier) for a one-class model with
 * density marks; label the most probable class. PF_ERR_UNSUPPORTED without has_probability. */
PF_API enum pf_status pf_svm_predict_probability(const pf_svm_model *model,
                                                 const pf_svm_node *x, size_t n, double *prob,
                                                 size_t prob_len, double *label);
/* The same on dense input: x[j] is feature j + 1, dim values, all finite. */
PF_API enum pf_status pf_svm_predict_values_dense(const pf_svm_model *model, const double *x,
                                                  size_t dim, double *dec, size_t dec_len,
                                                  double *label);
PF_API enum pf_status pf_svm_predict_dense(const pf_svm_model *model, const double *x,
                                           size_t dim, double *label);
PF_API enum pf_status pf_svm_predict_probability_dense(const pf_svm_model *model,
                                                       const double *x, size_t dim,
                                                       double *prob, size_t prob_len,
                                                       double *label);
/* A batch of n dense vectors x[i * dim + j]: dec[i * n_decision_values + p] and labels[i]
 * (labels may be NULL), bit-identical to n calls of pf_svm_predict_values_dense() but faster,
 * as each block of SVs serves several inputs while it is in cache. */
PF_API enum pf_status pf_svm_predict_values_dense_batch(const pf_svm_model *model,
                                                        const double *x, size_t n, size_t dim,
                                                        double *dec, size_t dec_len,
                                                        double *labels);

/* Fast mode: n dense float vectors x[i * dim + j] (feature j + 1; finite, else PF_ERR_ARG)
 * into dec[i * n_decision_values + p], float; for two classes the single value, positive for
 * the first label of the model's label order. dec_len (in floats) at least n *
 * n_decision_values. Allocates nothing; PF_ERR_UNSUPPORTED unless fast_available. */
PF_API enum pf_status pf_svm_fast_decision(const pf_svm_model *model, const float *x, size_t n,
                                           size_t dim, float *dec, size_t dec_len);
/* Labels from n vectors' fast decision values, by svm_predict()'s rule (votes, the sign for
 * one-class, the value for regression). */
PF_API enum pf_status pf_svm_fast_labels(const pf_svm_model *model, const float *dec, size_t n,
                                         double *labels);
/* A cascade: fast decision values from only the n_sv support vectors of largest |coefficient|
 * (for several classes the largest over an SV's coefficients), n_sv <= n_sv of the model.
 * pf_svm_fast_bound() bounds, for an RBF model, how far the remaining SVs can move any
 * decision value: |full - partial| <= *bound (up to float rounding), as RBF kernel values lie
 * in [0, 1]. Other kernels: PF_ERR_UNSUPPORTED. */
PF_API enum pf_status pf_svm_fast_decision_partial(const pf_svm_model *model, size_t n_sv,
                                                   const float *x, size_t n, size_t dim,
                                                   float *dec, size_t dec_len);
PF_API enum pf_status pf_svm_fast_bound(const pf_svm_model *model, size_t n_sv, double *bound);

/* ---- annotation files -------------------------------------------------------------------- */

/*
 * Reading. pf_annotations_load_buffer() tells the format by its content:
 *   - dlib's imglab XML: <dataset><images><image file='..' [width='..' height='..']>
 *     <box top left width height [ignore='1']><label>cube</label><part name='0' x y/>...
 *     Part names must be indices "0" .. "31" (else PF_ERR_UNSUPPORTED); a part not written is
 *     missing (visible 0, at 0,0). n_parts is one more than the largest index, or the box's
 *     parts='N' attribute (partfit writes it) when that is larger. An image's kind='..'
 *     attribute (partfit's) fills kind. Other elements and attributes are skipped. Encoding:
 *     UTF-8, or ISO-8859-1 when declared so (dlib declares it, but writes file names as they are:
 *     a file declared ISO-8859-1 that is valid UTF-8 is read as UTF-8).
 *   - the real-rubik JSON: {"images": [{"file", "width", "height", "kind",
 *     "cubes": [{"corners": [[x, y] or null, ...], "visible": [true/false, ...]}]}]}; each cube
 *     becomes an object labelled "cube" with its corners in the file's order (no box). A null
 *     corner is missing; "visible" may be absent (all visible).
 * The XML reader is a strict subset of XML 1.0 (no DTDs, only the five predefined entities and
 * character references); the JSON reader is strict RFC 8259. Anything malformed, truncated, too
 * deep, with non-finite or out-of-range numbers, wrong types, missing required fields or invalid
 * UTF-8 gives PF_ERR_PARSE; a document of neither kind PF_ERR_FORMAT; one of more than
 * PF_ANNOTATIONS_MAX_BYTES PF_ERR_SIZE. Strings longer than their fields (label, kind: 31
 * bytes) give PF_ERR_UNSUPPORTED.
 */
#define PF_ANNOTATIONS_MAX_BYTES ((size_t)1 << 27)

PF_API enum pf_status pf_annotations_load_buffer(const void *data, size_t size,
                                                 pf_annotations **out);
PF_API enum pf_status pf_annotations_load_file(const char *path, pf_annotations **out);
/* Frees annotations made by the functions here (not ones the caller built by hand). */
PF_API void pf_annotations_free(pf_annotations *annotations);

/* Building: an empty set, then images and objects appended (copied). The arrays of a set from
 * these functions or a loader belong to the library: change values in place, never resize.
 * add_image copies file (not NULL) and kind (NULL for ""; at most 31 bytes, else PF_ERR_ARG)
 * and gives the new image's index (index may be NULL). add_object checks that the image exists
 * (PF_ERR_NOT_FOUND), that n_parts <= PF_MAX_PARTS, the label is terminated and the box and
 * parts finite (PF_ERR_ARG). */
PF_API enum pf_status pf_annotations_new(pf_annotations **out);
PF_API enum pf_status pf_annotations_add_image(pf_annotations *annotations, const char *file,
                                               size_t width, size_t height, const char *kind,
                                               size_t *index);
PF_API enum pf_status pf_annotations_add_object(pf_annotations *annotations, size_t image,
                                                const pf_object_annotation *object);

/* Writing imglab XML (UTF-8), which the reader above and dlib's imglab read. Only visible parts
 * are written (imglab has no place for a hidden part's position). Coordinates are written
 * exactly (the shortest decimal that reads back to the same double) unless flags has
 * PF_IMGLAB_INTEGER, which rounds them to the integers dlib's own loader insists on. Strings
 * must be UTF-8 without control characters other than tab and newline, numbers finite
 * (else PF_ERR_ARG, nothing written). _size gives the document's length in bytes; _buffer
 * writes it (no NUL) if capacity allows (else PF_ERR_SIZE, nothing written) and sets *written;
 * _file writes a file (on failure PF_ERR_IO and no file is left). */
#define PF_IMGLAB_INTEGER 1u
PF_API enum pf_status pf_annotations_imglab_size(const pf_annotations *annotations,
                                                 unsigned flags, size_t *size);
PF_API enum pf_status pf_annotations_imglab_buffer(const pf_annotations *annotations,
                                                   unsigned flags, void *buffer,
                                                   size_t capacity, size_t *written);
PF_API enum pf_status pf_annotations_save_imglab(const pf_annotations *annotations,
                                                 unsigned flags, const char *path);

/* ---- part heatmap and candidates --------------------------------------------------------- */

/*
 * The corner heatmap: every pixel's SVM margin (the paper's corner-heatmap), positive where the
 * SVM says "a part". The part SVM is any two-class model on the feature bank's descriptors;
 * params.part_label names its class that means "part" (the margin's sign follows it).
 *
 * Full heatmap: the model at every pixel (or every step-th pixel), in fast mode (float32) or
 * exact mode (libsvm's bits, slow: it is for checking).
 *
 * Cascade (the shortcut): a cheap prefilter model on the same descriptors scores every pixel
 * first - a linear model (one dot product a pixel) or a small RBF model such as a reduced-set
 * approximation of the full one (partfit reduce-svm: a few dozen vectors instead of
 * thousands); only pixels whose prefilter margin exceeds prefilter_threshold get the full
 * model. The rest are set to the lowest margin the image got from the full model (never above
 * any evaluated pixel), so a picture of the heatmap stays readable and no candidate comes from
 * them. `make bench` measures how many of the full heatmap's top-K candidates the cascade
 * keeps.
 */
typedef struct pf_heatmap_params {
    int part_label;                 /* the model's label meaning "part"; default 1 */
    int exact;                      /* 1: exact-mode SVM; default 0 (fast mode) */
    size_t step;                    /* 1 (default): every pixel; k: every k-th in x and y
                                       (k = 2 to 16: from a copy of the blurred planes
                                       split by column phase, so that only grid pixels are
                                       computed, for twice the planes' memory) */
    const pf_svm_model *prefilter;  /* optional two-class model for the cascade; default NULL */
    double prefilter_threshold;     /* pixels at or below it skip the full model; default 0 */
} pf_heatmap_params;

PF_API void pf_heatmap_params_default(pf_heatmap_params *params);

/* Statistics of one heatmap. */
typedef struct pf_heatmap_stats {
    size_t pixels;          /* pixels on the grid */
    size_t full_evaluated;  /* of those, how many the full model scored */
    double features_ms, prefilter_ms, svm_ms; /* wall-clock time of each part */
} pf_heatmap_stats;

/* The heatmap of an intensity image into *out: ceil(width / step) x ceil(height / step),
 * pixel (i, j) the margin at (i step, j step). stats may be NULL. PF_ERR_MISMATCH when the model
 * is not a two-class model with part_label among its labels, or expects more features than the
 * bank makes; PF_ERR_UNSUPPORTED when the prefilter is not a two-class model with part_label
 * that fast mode can run (or a linear one). */
PF_API enum pf_status pf_heatmap(const pf_features *features, const pf_svm_model *model,
                                 const pf_image *intensity, const pf_heatmap_params *params,
                                 pf_image **out, pf_heatmap_stats *stats);

/* Candidates from a heatmap: local maxima (no 8-neighbour higher) above threshold, greedy
 * non-maximum suppression (a peak within min_distance of a stronger kept one is dropped), the
 * strongest max_candidates, each refined to sub-pixel accuracy by fitting a parabola through
 * the peak and its neighbours along x and along y (the offset clamped to half a pixel).
 * Coordinates are in heatmap pixels times scale (pass the heatmap's step, or 1). Sorted by
 * confidence, strongest first; ties by position, so the result is deterministic. */
typedef struct pf_candidate_params {
    double threshold;       /* default 0: the SVM's own decision boundary */
    size_t max_candidates;  /* K; default 50 */
    double min_distance;    /* in heatmap pixels; default 3 */
    int subpixel;           /* default 1 */
    double scale;           /* default 1 */
    size_t border;          /* peaks this close to the edge (heatmap pixels) are skipped;
                               default 0 */
} pf_candidate_params;

PF_API void pf_candidate_params_default(pf_candidate_params *params);

/* Writes at most capacity candidates to out and their number to *count. */
PF_API enum pf_status pf_heatmap_candidates(const pf_image *heatmap,
                                            const pf_candidate_params *params,
                                            pf_candidate *out, size_t capacity, size_t *count);

/* Moves candidates onto the corner the image's edges point to, in place: the point q that
 * minimises sum_x w(x) (g(x) . (x - q))^2 over the pixels x within radius of the candidate
 * (g the gradient, pf_gradient(); w a Gaussian, exp(-|x - p|^2 / radius^2)), the point where
 * the lines of all the edges nearby meet (Foerstner's corner operator, the principle of
 * OpenCV's cornerSubPix), recentred up to iterations times. The heatmap's peaks are broad (the
 * SVM sees a blurred patch 51 pixels wide) and land 1 to 3 pixels off a corner; this puts them
 * within about a pixel. A candidate stays where it was when its window holds no corner (the
 * edges there are parallel or absent) or q lands farther than radius from it. Coordinates are
 * the gradient image's pixels. PF_ERR_NULL; PF_ERR_ARG for radius outside [1, 64], gradients
 * of different sizes or a non-finite candidate position. */
PF_API enum pf_status pf_candidates_refine(const pf_image *gx, const pf_image *gy, double radius,
                                           size_t iterations, pf_candidate *candidates,
                                           size_t n);

/* ---- synthetic scenes -------------------------------------------------------------------- */

/*
 * pf_synth_render() draws a photo-like scene of boxes and cubes with its ground truth, the same
 * for a seed on every platform (the corners and flags exactly; pixels up to the C library's
 * sin/exp/pow, which only shading and textures use).
 *
 * The scene: a camera with perspective of random strength (focal length between min_focal and
 * max_focal times the image's shorter side) looks at boxes under true 3D rotations (half of
 * them resting on a surface the camera looks down at, turned about its normal, the others at
 * any angle) chosen so that three faces show, none nearly edge-on (a generic view). Rubik-like
 * cubes (a 2x2 to 5x5
 * grid of rounded stickers on black, white or grey plastic, solved or scrambled, some with a
 * logo) and boxes of other proportions and finishes (paint, cardboard with print, wood, noise,
 * stripes), shaded by Lambert's law under a random directional light plus sky and ambient light,
 * with gloss, rounded edges and corners, dark edge lines on some; soft shadows; backgrounds of
 * wood, fabric, tiles, walls and gradients, with clutter (polygons, hexagons that are not cubes,
 * boxes showing one or two faces, lines, ellipses, print); occluders in front (hands, pens,
 * blobs); depth of field, blur, sensor noise, a colour cast, vignetting and JPEG's 8x8 block
 * compression.
 *
 * Scene kinds: PF_SYNTH_CUBE has min_cubes..max_cubes boxes; PF_SYNTH_EMPTY none; and
 * PF_SYNTH_IMPOSSIBLE one or two cube-like figures (three shaded quads around a front vertex)
 * whose corners are moved so that no box projects to them: the three edges of each direction
 * are far from meeting in one vanishing point, whichever way the outline is read. They are
 * reported with is_cube = 0 and must not count as cubes.
 *
 * Corner order, for every object: corners[0] is the front vertex, where the three visible
 * faces meet; corners[1..6] are the outline counter-clockwise as the image is seen (y down,
 * so the shoelace sum of x[i] y[i+1] - x[i+1] y[i] is negative). The odd ones, 1, 3 and 5, are
 * the ends of the three edges from the front vertex, 2, 4 and 6 the far corners of the faces,
 * and corner 1 is the topmost of 1, 3, 5 (the smallest y; the smaller x on a tie). Pixel
 * coordinates have their origin at the centre of the top-left pixel. A corner is visible when
 * it lies in the image (0 <= x <= width - 1, 0 <= y <= height - 1) and no occluder or nearer
 * box covers it; hidden corners keep their projected positions.
 */
#define PF_SYNTH_MAX_OBJECTS 8
#define PF_SYNTH_MAX_SIDE 4096

enum pf_synth_kind {
    PF_SYNTH_CUBE = 0,
    PF_SYNTH_EMPTY = 1,
    PF_SYNTH_IMPOSSIBLE = 2
};

/* Effects (pf_synth_params.effects); what is off is left out. */
#define PF_SYNTH_TEXTURES  0x001u /* face and background textures (else flat colours) */
#define PF_SYNTH_SHADOWS   0x002u /* soft shadows of the boxes */
#define PF_SYNTH_BEVELS    0x004u /* rounded edges and corners */
#define PF_SYNTH_EDGES     0x008u /* dark edge lines on some boxes */
#define PF_SYNTH_CLUTTER   0x010u /* background shapes, lines, other boxes, hexagons */
#define PF_SYNTH_OCCLUDERS 0x020u /* hands, pens and blobs in front */
#define PF_SYNTH_BLUR      0x040u /* depth of field and lens blur */
#define PF_SYNTH_NOISE     0x080u /* sensor noise, colour cast, vignetting */
#define PF_SYNTH_JPEG      0x100u /* JPEG-like 8x8 block compression */
#define PF_SYNTH_ALL       0x1ffu

typedef struct pf_synth_params {
    size_t width, height;       /* 16..PF_SYNTH_MAX_SIDE; default 640 x 480 */
    int min_cubes, max_cubes;   /* boxes in a cube scene, 1 <= min <= max <= 8; default 1, 3 */
    double p_empty;             /* chance of an empty scene; default 0.1 */
    double p_impossible;        /* chance of an impossible scene; default 0.1 (sum <= 1) */
    double min_size, max_size;  /* a box's size (longest distance between two of its 7
                                   corners) over the image's shorter side, 0.05..1.5,
                                   drawn uniformly; default 0.15, 0.6 (real-rubik-dev's
                                   cubes: 0.17 to 0.55, median 0.38) */
    double min_focal, max_focal;/* focal length over the shorter side, 0.5..50 (small: strong
                                   perspective); default 0.9, 6 */
    double p_cut;               /* chance a box straddles the frame's edge; default 0.15 */
    double p_rubik;             /* chance a box is a Rubik-like cube; default 0.6 */
    double max_aspect;          /* other boxes: longest side over shortest, 1..4; default 2.5 */
    unsigned effects;           /* PF_SYNTH_* bits; default PF_SYNTH_ALL */
} pf_synth_params;

typedef struct pf_synth_object {
    int is_cube;                /* 1 a box; 0 an impossible figure */
    double corners[7][2];       /* in the order above */
    unsigned char visible[7];
    double size;                /* longest distance between two of the 7 corners, pixels */
    double box[4];              /* x, y, width, height: the corners' bounds within the image */
} pf_synth_object;

typedef struct pf_synth_truth {
    enum pf_synth_kind kind;
    size_t n_objects;
    pf_synth_object objects[PF_SYNTH_MAX_OBJECTS];
} pf_synth_truth;

PF_API void pf_synth_params_default(pf_synth_params *params);

/* Renders the scene of a seed into the caller's pixels (PF_GRAY8, PF_RGB8 or PF_RGBA8 with
 * alpha 255; stride in bytes, at least width * bytes a pixel; height * stride bytes written)
 * and its ground truth into *truth. PF_ERR_ARG for parameters out of range or NaN, PF_ERR_FORMAT,
 * PF_ERR_SIZE, PF_ERR_NOMEM (it needs about 24 bytes a pixel while it works). */
PF_API enum pf_status pf_synth_render(const pf_synth_params *params, uint64_t seed,
                                      enum pf_pixel_format format, void *pixels, size_t stride,
                                      pf_synth_truth *truth);

/* "cube", "empty", "impossible"; "unknown" otherwise. */
PF_API const char *pf_synth_kind_name(enum pf_synth_kind kind);

/* Appends a scene to a set of annotations: an image (file, size, the kind's name) with one
 * object a truth object, labelled "cube" or "impossible", its box and its 7 corners as parts
 * (hidden ones with visible 0). */
PF_API enum pf_status pf_synth_annotate(const pf_synth_truth *truth, const char *file,
                                        size_t width, size_t height,
                                        pf_annotations *annotations);

/* ---- affine fit (affine.c) --------------------------------------------------------------- */

/*
 * The weighted maximum-likelihood affine map of the paper (its equations 2 and 3). Model points
 * x_j (dim = 2 or 3 coordinates each), image points z_j, a mask v_j (1 = observed) and weights
 * s_j > 0 (inverse variances). With X the (dim + 1) x m matrix of homogeneous model points, Z the
 * 2 x m matrix of image points (zero columns for the missing ones) and S = diag(v_j s_j):
 *
 *     W = S X^T (X S X^T)^-1,    A = Z W,
 *
 * the minimiser of  residual(A) = sum_j v_j s_j |z_j - A [x_j; 1]|^2.  A is 2 x (dim + 1): in 2D
 * a 6-parameter affine map, in 3D an 8-parameter affine camera.
 *
 * It is computed without forming an inverse: both point sets are centred on their weighted
 * centroids (which separates the translation) and scaled to unit RMS, then the dim x dim normal
 * equations are solved by Cholesky. PF_ERR_DEGENERATE when fewer than dim + 1 points are observed,
 * when the observed model points are affinely dependent (collinear in 2D, coplanar in 3D: a
 * Cholesky pivot below 1e-10 of the trace), or when the fitted map is rank-deficient (the
 * observed image points collinear or coincident: smaller singular value below 1e-9 of the
 * larger).
 *
 * Invariance. Let sigma_1 >= sigma_2 be the singular values of A's linear part and
 * scale = sqrt(sigma_1 sigma_2) (the square root of the area ratio for a 2D map). Moving all image
 * points by a similarity (translation, rotation, scale k) multiplies the residual by k^2 and
 * scale by k, so chi2 = residual / scale^2 is invariant: the residual measured in model units.
 */
typedef struct pf_affine_result {
    size_t dim;            /* 2 or 3 */
    size_t n_observed;
    double map[2][4];      /* A: image = map[r][0..dim-1] . x + map[r][dim]; the rest 0 */
    double residual;       /* sum_j v_j s_j |z_j - A x_j|^2 at the fitted A */
    double singular[2];    /* sigma_1 >= sigma_2 of A's linear part */
    double scale;          /* sqrt(sigma_1 sigma_2) */
    double chi2;           /* residual / scale^2 */
    double log_likelihood; /* of the paper's noise model, z_j = A x_j + e_j, e_j ~ N(0, I / s_j):
                              sum_j v_j (log(s_j / 2 pi) - s_j |z_j - A x_j|^2 / 2) */
} pf_affine_result;

/* model: m x dim doubles (point j at model[j * dim]); points: m x 2 doubles; observed: m flags
 * (NULL = all observed); weights: m values s_j (NULL = all 1). m <= PF_MAX_PARTS. Values of
 * missing points are not read. PF_ERR_NULL, PF_ERR_ARG (dim not 2 or 3, a non-finite value,
 * a weight <= 0), PF_ERR_SIZE (m), PF_ERR_DEGENERATE. No allocation. */
PF_API enum pf_status pf_affine_fit(size_t dim, size_t m, const double *model,
                                    const double *points, const unsigned char *observed,
                                    const double *weights, pf_affine_result *out);

/* ---- shape models (shape.c) -------------------------------------------------------------- */

/*
 * A shape model: m points x_j in 2D (a template seen from one viewpoint, mapped to the image by
 * a 2D affine map) or 3D (mapped by an affine camera, so one model covers every viewpoint and,
 * as any box is an affine image of a cube, every proportion), each with a variance sigma_j^2,
 * a part type and, for the whole model, a missing-point penalty mu and an orientation rule.
 *
 * Noise model: z_j = A x_j + scale(A) e_j, e_j ~ N(0, sigma_j^2 I): the noise is relative to
 * the object's size in the image, so sigma_j is in model units.
 *
 * The shape score of a fit of k observed points (weights s_j = 1 / sigma_j^2):
 *
 *     score = mu (k - dim - 1) - chi2 / 2,     chi2 = residual / scale(A)^2   (pf_affine_result)
 *
 * It is invariant to translating, rotating and scaling the image points. It is a log-likelihood
 * ratio of the model against clutter: any dim + 1 points fit exactly, and each point beyond
 * them that lands exactly where the model puts it is worth mu, less chi2 / 2 for how far off it
 * is; a missing point is worth nothing. mu is the prior for each missing point,
 *
 *     mu = log(a / (2 pi sigma^2)) + log((1 - q) / q),
 *
 * the log-odds of a point landing within the model's noise rather than anywhere on the
 * object's area a (in model units: clutter spread uniformly over it), plus the log-odds q of a
 * point being missing (sigma^2 the geometric mean of the variances); so fits with different
 * numbers of missing points compare. A fit whose map turns the orientation triangle (model
 * points a, b, c) the other way than orientation_sign says is not an image of the model: its
 * score is -INFINITY; likewise for each further rule in more_orientations. (For cubes: the
 * triangle 0, 1, 2 is counter-clockwise on screen, sign -1, which tells a view of the front
 * vertex from its mirror image; the triangles 0, 3, 4 and 0, 5, 6 likewise, so that the three
 * edges from the front vertex point three ways - the front vertex inside the outline, as it is
 * in every view that shows three faces - and no flat grid of points, such as a Rubik's cube's
 * stickers, passes for a box.)
 *
 * The gauge. The model is defined only up to an affine map of its points (with the inverse map
 * folded into every A). Learned models are put in this gauge: centroid at the origin, second
 * moments the identity (sum_j x_j x_j^T = m I), then rotated so that the first point off the
 * origin lies on the +x axis, the next one off that line in the upper half plane (y > 0) and,
 * in 3D, the next one off that plane at z > 0. Variances are in these units.
 *
 * Cube models: 7 points, 0 the front vertex (the corner where three faces meet, inside the
 * outline), 1..6 the outline counter-clockwise on screen, 1 3 5 joined to the front vertex by an
 * edge, 2 4 6 not. Part types: 0 front vertex (three edges meet, a Y), 1 joined outline
 * corner (an arrow), 2 far outline corner (an L). The 3D cube is 0, a, a+b, b, b+c, c, c+a for
 * edge vectors a, b, c.
 */
typedef struct pf_shape pf_shape;

#define PF_SHAPE_MAX_ORIENTATIONS 4

typedef struct pf_shape_desc {
    char name[32];                   /* e.g. "cube"; NUL-terminated, printable, no spaces */
    size_t dim;                      /* 2 or 3 */
    size_t n_points;                 /* dim + 2 .. PF_MAX_PARTS */
    double points[PF_MAX_PARTS][3];  /* unused coordinates 0 */
    double variance[PF_MAX_PARTS];   /* sigma_j^2 > 0, in model units */
    int type[PF_MAX_PARTS];          /* part type >= 0, or -1 = any */
    double missing_penalty;          /* mu >= 0 */
    int orientation[3];              /* three distinct model points */
    int orientation_sign;            /* -1 or +1: the required sign; 0 = none */
    size_t n_more_orientations;      /* further rules of the same kind, all required */
    int more_orientations[PF_SHAPE_MAX_ORIENTATIONS - 1][4]; /* points a, b, c, sign -1/+1 */
} pf_shape_desc;

/* A model from a description (checked: PF_ERR_ARG, PF_ERR_SIZE; the model points must not be
 * affinely dependent: PF_ERR_DEGENERATE). The description is copied. */
PF_API enum pf_status pf_shape_new(const pf_shape_desc *desc, pf_shape **out);
PF_API void pf_shape_free(pf_shape *shape);
/* The description of a model (a copy). */
PF_API enum pf_status pf_shape_describe(const pf_shape *shape, pf_shape_desc *out);

/* Puts a description's points in the gauge (above) in place; the variances are left as they
 * are. PF_ERR_DEGENERATE for affinely dependent points. */
PF_API enum pf_status pf_shape_desc_gauge(pf_shape_desc *desc);

/* The ideal cube: in 3D a unit cube's 7 visible corners, in 2D their isometric view, put in
 * the gauge, with variance 0.0025 per point, the cube's types and orientation, and mu for the
 * isometric view's area with a tenth of the points missing (8.15). */
PF_API enum pf_status pf_shape_cube(size_t dim, pf_shape **out);

typedef struct pf_shape_result {
    pf_affine_result affine;  /* the fit with weights 1 / sigma_j^2 */
    size_t n_missing;
    int orientation;          /* sign of the fitted image of the orientation triangle */
    double score;             /* mu (k - dim - 1) - chi2 / 2, or -INFINITY (orientation) */
    double log_likelihood;    /* of the model's noise model, an image density:
                                 sum_j v_j (log(s_j / (2 pi scale^2))) - chi2 / 2 */
} pf_shape_result;

/* Fits a model to m = n_points image points (m x 2 doubles; observed: NULL = all). As
 * pf_affine_fit for errors. No allocation. */
PF_API enum pf_status pf_shape_fit(const pf_shape *shape, const double *points,
                                   const unsigned char *observed, pf_shape_result *out);

/*
 * Shape model files: UTF-8 text, one item a line, '#' starts a comment line, blank lines
 * allowed, fields separated by spaces or tabs, numbers in JSON's grammar. Version 1:
 *
 *     partfit-shape 1                 first line, exactly
 *     name cube
 *     dim 3
 *     missing_penalty 1
 *     orientation 0 1 2 -1            triangle and sign (-1, 0, +1)
 *     orientation 0 3 4 -1            optional further rules (up to 3), sign -1 or +1
 *     points 7                        then exactly that many lines:
 *     point X Y [Z] VARIANCE TYPE     (Z only when dim is 3)
 *
 * Every key once, in this order; anything else is PF_ERR_PARSE, as are values out of range.
 */
PF_API enum pf_status pf_shape_load_buffer(const void *data, size_t size, pf_shape **out);
PF_API enum pf_status pf_shape_load_file(const char *path, pf_shape **out);
/* The file's text: its length (without a NUL), then the text into a buffer (a NUL follows when
 * there is room), or into a file. Numbers are written so that they read back exactly. */
PF_API enum pf_status pf_shape_text_size(const pf_shape *shape, size_t *size);
PF_API enum pf_status pf_shape_text(const pf_shape *shape, char *buffer, size_t capacity,
                                    size_t *written);
PF_API enum pf_status pf_shape_save_file(const pf_shape *shape, const char *path);

/*
 * Learning a model by EM (the paper's section 3). Examples are annotated objects (n_parts = m,
 * visible flags for missing points), the maps A_i the latent variables, each example i's noise
 * scale s_i a free parameter. Maximising the likelihood over the maps themselves is degenerate
 * (with a variance per point the maps interpolate dim + 1 points exactly and their variances go
 * to 0), so the maps are integrated out (flat prior): with k_i observed points, r_i the weighted
 * residual of the least-squares map and M_i the homogeneous weighted scatter of the example's
 * model points, the marginal log-likelihood is
 *
 *   L = sum_i [ -(k_i - dim - 1) log(2 pi s_i^2) - sum_{j in i} log sigma_j^2
 *               - r_i / (2 s_i^2) - log det M_i ].
 *
 * Each iteration: the E-step (each example's posterior map, its best s_i and, when relabelings
 * are given, the one with the largest L_i), then the model points (each a quadratic in the
 * posterior), then the variances (or one shared variance when unweighted: S = identity up to
 * scale). Every step maximises L or its EM bound exactly, so L never decreases. The affine frame
 * is held by dim + 1 pinned points during EM, the gauge applied at the end. It stops when L
 * gains less than tolerance per example. Examples with fewer than dim + 2 observed points are
 * left out. The initial model is init (same m and dim) or else an affine factorisation
 * (Tomasi-Kanade: the top dim eigenvectors of the normalised, centred complete examples), which
 * needs dim + 1 complete examples.
 *
 * Reported variances are re-estimated for the score's noise model (noise over scale(A_i)),
 * unbiased whatever the fits' weights: with H_i a fit's hat matrix,
 * E[e_ij^2 / scale_i^2] = sum_k (I - H_i)_jk^2 sigma_k^2, m linear equations in the m variances
 * summed over the examples. Directions these equations determine poorly take the pooled
 * variance (for a 3D box, the joined against the far outline corners is never determined).
 * mu, unless given, is the prior above with a the mean area of the examples' convex hulls over
 * scale(A_i)^2 and q the fraction of points missing (clamped to [0.02, 0.5]).
 */
typedef struct pf_shape_learn_params {
    size_t dim;                        /* 2 or 3; default 2 */
    int max_iterations;                /* >= 1; default 200 */
    double tolerance;                  /* >= 0; default 1e-6 */
    int weighted;                      /* 1 (default): a variance per point; 0: one shared */
    const unsigned char *relabelings;  /* n_relabelings x m: relabeling k reads the example's
                                          point relabelings[k * m + j] as model point j
                                          (permutations); NULL = the labels as given */
    size_t n_relabelings;
    double missing_penalty;            /* the model's mu >= 0; default NAN: learnt (above) */
    const char *name;                  /* the model's name; default "shape" (or init's) */
} pf_shape_learn_params;

typedef struct pf_shape_learn_info {
    int iterations;
    int converged;          /* 1 if it stopped by the tolerance */
    size_t n_used;          /* examples used */
    double log_likelihood;  /* L at the end */
    double *trace;          /* optional, the caller's: L at the start, then after each
                               iteration */
    size_t trace_capacity;  /* entries trace has room for */
    size_t trace_len;       /* entries written */
    unsigned char *chosen;  /* optional, the caller's, n entries: the relabeling each example
                               took (255 for an example left out) */
} pf_shape_learn_info;

PF_API void pf_shape_learn_params_default(pf_shape_learn_params *params);
/* info may be NULL. PF_ERR_SIZE (n = 0, or m out of range), PF_ERR_MISMATCH (an example or
 * init of another size or dimension), PF_ERR_ARG, PF_ERR_DEGENERATE (too few usable examples,
 * or no initial model), PF_ERR_NOMEM. */
PF_API enum pf_status pf_shape_learn(const pf_object_annotation *examples, size_t n,
                                     const pf_shape_learn_params *params, const pf_shape *init,
                                     pf_shape **out, pf_shape_learn_info *info);

/* The 6 relabelings of a cube's outline (cyclic shifts 0..5 of points 1..6; point 0 stays),
 * 6 x 7 entries for pf_shape_learn_params.relabelings. The even shifts are the cube's 3-fold
 * symmetry; the odd ones exchange joined and far corners, for labels that start anywhere. */
#define PF_CUBE_RELABELINGS 6
PF_API const unsigned char *pf_cube_relabelings(void);

/* Puts 7 visible corners of a cube in partfit's order as far as geometry tells: the front
 * vertex is the one inside the convex hull of the others, the outline follows counter-clockwise
 * on screen starting at the corner with the smallest y (then smallest x). Which outline corners
 * are joined to the front vertex is left to the shape model (pf_cube_relabelings).
 * PF_ERR_ARG unless 7 visible finite parts; PF_ERR_DEGENERATE unless exactly one corner lies
 * strictly inside the hull of the others. */
PF_API enum pf_status pf_cube_canonicalize(pf_object_annotation *object);

/* ---- correspondence search (search.c) ---------------------------------------------------- */

/*
 * Which candidate is which model point. An assignment gives each model point j a distinct
 * candidate c(j) or marks it missing, at most max_missing missing and at least dim + 1 observed,
 * a candidate only where its type is -1, the point's type is -1, or they are equal. Its
 * objective (one formula):
 *
 *     F = beta * sum_{j observed} confidence(c(j))  +  score
 *       = beta * sum_{j observed} confidence(c(j))  +  mu (k - dim - 1)  -  chi2 / 2
 *
 * with score the shape score of the fit of the candidates' positions (pf_shape_fit; an
 * assignment whose fit fails (degenerate), is turned the wrong way, has a scale out of range or
 * is refused by the caller's accept() has none), k the observed points and beta =
 * confidence_weight (1 for confidences that are log-odds). The
 * search returns the assignment of the largest F if F >= threshold, ties going to the smallest
 * vector (c(0), c(1), ...) with a missing point counted as larger than any index; then again on
 * the candidates not yet used, up to capacity detections.
 *
 * exhaustive = 1 tries every assignment: the definition, for small n (pf_search_count).
 * exhaustive = 0 (the default) finds the same detections by branch and bound (see search.c
 * and the README): candidates in confidence order seed the map, which then confines every
 * further point to a disc around where the map puts it, with bounds that never discard an
 * assignment that could win.
 */
struct pf_detection;

typedef struct pf_search_params {
    size_t max_missing;        /* default 3 */
    double confidence_weight;  /* beta >= 0; default 1 */
    double threshold;          /* default NAN: 2 mu (two points' evidence beyond the dim + 1
                                  any map fits); -INFINITY: the best assignment whatever it is */
    int exhaustive;            /* default 0 */
    double min_scale, max_scale; /* the fitted map's scale (mean of its two singular values,
                                    image units per model unit) must lie in this range, else
                                    the assignment has no fit; default 0, INFINITY. The
                                    detector sets it from the pyramid level: a known object
                                    size prunes most of the search */
    double max_extent;         /* observed candidates of one assignment lie at most this far
                                  apart (image units), else it has no fit; default INFINITY.
                                  The detector sets it from the largest object a level holds:
                                  far-apart candidates are never tried together */
    size_t seed_candidates;    /* > 0: an assignment counts only if its seed - its dim + 1 most
                                  confident observed candidates whose model points are
                                  independent (src/search.c) - lies among the seed_candidates
                                  most confident (of those still unused); the rest may complete
                                  an object but not found one. The work grows with about the
                                  fourth power of this number and only linearly with the rest.
                                  Default 0: all */
    size_t seed_members;       /* with seed_candidates: how many of the seed's members, most
                                  confident first, must lie among those; 0 (default) or
                                  dim + 1 or more: all of them, at most 4. A 3D model's seed
                                  has 4 members, and with 3 here objects whose fourth corner
                                  ranks lower are found too (the work grows with the number
                                  of candidates instead of the seed limit for that member) */
    /* Optional: the caller's test of an assignment (as the detection it would be); one it
     * refuses (returns 0) has no fit, like one turned the wrong way. Called only for an
     * assignment that would be the best so far; the search stays exact for the objective
     * restricted to accepted assignments. Default NULL: every assignment is accepted. */
    int (*accept)(const struct pf_detection *detection, void *user);
    void *accept_user;
    /* Optional, with accept: whether accept() could take an assignment whose map's linear part
     * (2 x dim, the rest 0) lies within delta of this one's (Frobenius norm); 0 says none, and
     * the search prunes every assignment the branch and bound knows to be that near (it asks
     * at partial fits, where the objective bounds how far completions move the map). It must
     * answer 1 whenever accept() might: the search stays exact only then. Default NULL. */
    int (*accept_near)(const double linear[2][3], double delta, void *user);
    /* Rigidity: > 0 counts only assignments whose map's linear part L (2 x dim) times
     * rigid_frame (dim x dim; its columns are model edges that a rigid view keeps orthogonal
     * and of one length, as the cube's three edges from its front vertex) has singular values
     * in at least this ratio (smaller / larger; at most 1). The search prunes by it exactly
     * at partial fits, as accept_near would (Weyl's inequality). Default 0: off. The
     * detector sets it for cube models (a frame that is not finite is refused). */
    double min_rigidity;
    double rigid_frame[3][3];  /* default the identity */
    size_t deepening_passes;   /* at most this many passes of iterative deepening before the one
                                  down to the threshold (each looks only above a floor nearer
                                  the best possible objective; the search stops them early when
                                  they cost nearly as much as that one); default 4. 0 goes
                                  straight to the threshold, which pays for searches that mostly
                                  find nothing (a detector's pyramid levels). At most 64. The
                                  result is the same: it changes only the work */
    double max_fits;           /* > 0: a search that would evaluate more fits than this (the
                                  count in pf_search_stats) stops and returns PF_ERR_LIMIT,
                                  writing nothing; the exact search's worst case grows like
                                  the brute force, and a caller facing models or candidates it
                                  does not control can bound its time. Default 0: no limit */
    const uint32_t *allowed_points; /* NULL (default), or one mask a candidate, which the caller
                                  keeps: bit j set when the candidate may be model point j (and
                                  its part type allows it). A tracker's prior, for one: each
                                  point only near where it was. The search stays exact for the
                                  assignments the masks allow */
} pf_search_params;

typedef struct pf_detection {
    double objective;                /* F */
    double confidence;               /* sum of the observed candidates' confidences */
    ptrdiff_t candidate[PF_MAX_PARTS]; /* index into the candidates; -1 = missing */
    double points[PF_MAX_PARTS][2];  /* the candidate's position; a missing point's from the map */
    pf_shape_result fit;             /* fit.score is the shape score */
} pf_detection;

typedef struct pf_search_stats {
    double fits;        /* affine fits evaluated (partial and complete) */
    double assignments; /* complete assignments scored */
} pf_search_stats;

PF_API void pf_search_params_default(pf_search_params *params);

/* candidates: n of them (finite x, y, confidence; type >= -1); detections: room for capacity;
 * stats may be NULL. PF_ERR_NULL, PF_ERR_ARG, PF_ERR_SIZE (capacity 0, n too large),
 * PF_ERR_NOMEM, PF_ERR_LIMIT (max_fits reached; nothing written). On success *n_detections
 * (possibly 0) of them are written, best first. */
PF_API enum pf_status pf_search(const pf_shape *shape, const pf_candidate *candidates, size_t n,
                                const pf_search_params *params, pf_detection *detections,
                                size_t capacity, size_t *n_detections, pf_search_stats *stats);

/* The assignments of m model points to n candidates with at most max_missing missing, by the
 * formula sum_{k=0..max_missing} C(m, k) P(n, m - k): what trying them all costs. */
PF_API double pf_search_count(size_t m, size_t n, size_t max_missing);

/* ---- the detector ------------------------------------------------------------------------ */

/*
 * Pixels to objects in one call. A detector bundle holds what detection needs: the feature
 * parameters, the corner SVM and its linear prefilter (libsvm's format), the size cubes were
 * trained at, and one or more shape models (each has a name, e.g. "cube"). It is read-only
 * once made: any number of threads may call pf_detect() with one detector at once.
 *
 * What pf_detect() does: the image's intensity; a pyramid of levels, each scaled so that
 * objects of a size between min_size and max_size (fractions of the image's shorter side) come
 * out at about the training size (images are enlarged at most 4 times); on each level the corner heatmap (the prefilter cascade unless
 * options.cascade is 0) and its strongest candidates (re-ranked when the bundle has a
 * re-ranker, below); the exact correspondence search of each
 * shape model over them, restricted to objects the level can hold: a map scale and an extent
 * near the training size, the front vertex's edges neither vanishing nor flat, and for cube
 * models a rigid camera (min_rigidity) and edges the level's gradient shows
 * (min_edge_support); objects from all levels merged (an object whose corners overlap a
 * better one's is dropped); objects scored below options.threshold dropped.
 *
 * The bundle file, "partfit-detector 1" (text; loaded from a file or a memory buffer):
 *
 *     partfit-detector 1
 *     features <patch> <directions> <bands> <rings> <blur> magnitude|oriented
 *     train_size <pixels>                 cube size (longest corner distance) at training
 *     prefilter_threshold <margin>
 *     threshold <objective>               the default detection threshold (optional: the
 *                                         search's default when absent)
 *     rerank <pool> <context> <scale> <offset>   the re-ranker's parameters (with its section)
 *     types <margin>                      the part-type SVM's margin (with its section)
 *     section corner_svm <bytes>          then exactly that many bytes: a libsvm model
 *     section prefilter_svm <bytes>       likewise (optional: no cascade without it)
 *     section rerank_svm <bytes>          likewise (optional: the re-ranker)
 *     section type_svm <bytes>            likewise (optional: the part types)
 *     section shape <bytes>               a partfit-shape file; one or more
 *     end
 *
 * Lines starting with '#' before the first section are comments. Loading checks that the corner
 * SVM is a two-class model with label 1 whose features fit the feature bank (PF_ERR_MISMATCH),
 * and everything else as the parts' own loaders do (PF_ERR_PARSE for a malformed bundle).
 *
 * The re-ranker: the corner SVM learns corners against random, edge and sticker points, but on
 * a level the corners compete with the level's other peaks. So a bundle may hold a second SVM,
 * trained on peaks (partfit train-reranker): it scores a level's rerank_pool strongest peaks
 * by their descriptor on the level and on the level rerank_context times coarser (2 x dim
 * features, the level's first), and the candidates are then the best by that score, with
 * confidence rerank_scale x its decision value + rerank_offset (the scale of the corner SVM's
 * margins, which the threshold is set for). Loading checks that the re-ranker is a two-class
 * model with label 1 over 2 x dim features that uses some of the second descriptor's
 * (PF_ERR_MISMATCH).
 *
 * The part types: a cube's corners do not look alike (the front vertex a Y junction, the
 * joined outline corners arrows, the far ones L's), and the search tries a typed candidate
 * only as a model point of its type. So a bundle may hold a classifier of a candidate's level
 * descriptor into the shape models' part types (partfit train-types); each level's candidates
 * take the class that wins every pairwise decision by more than the margin, else stay any
 * type (-1). Loading checks that each of its labels is the type of some shape point, that it
 * fits the feature bank and has a fast mode (PF_ERR_MISMATCH).
 */
typedef struct pf_detector pf_detector;

/* The parts of a bundle, for pf_detector_new(); models are copied. */
#define PF_DETECTOR_MAX_SHAPES 4
#define PF_DETECTOR_MAX_RERANK_POOL 1024
typedef struct pf_detector_desc {
    pf_feature_params features;
    const pf_svm_model *corner_svm;
    const pf_svm_model *prefilter;  /* may be NULL */
    double prefilter_threshold;
    double train_size;              /* pixels */
    double threshold;               /* NAN: the search's default */
    const pf_svm_model *reranker;   /* may be NULL; then the rerank_ fields are ignored */
    size_t rerank_pool;             /* peaks re-ranked, 1..PF_DETECTOR_MAX_RERANK_POOL */
    double rerank_context;          /* the coarser descriptor's scale ratio, 1.05..4 */
    double rerank_scale, rerank_offset; /* confidence = scale x decision + offset; scale > 0 */
    const pf_svm_model *type_svm;   /* may be NULL: a classifier of a candidate's descriptor
                                       (pf_feature_map_at_points on its level) into part types,
                                       its labels the types of the shape models' points (each
                                       used by some point); fast mode. A candidate takes the
                                       class that wins each of its pairwise decisions by more
                                       than type_margin, else type -1 (any point) */
    double type_margin;             /* >= 0 */
    size_t n_shapes;                /* 1..PF_DETECTOR_MAX_SHAPES */
    const pf_shape *shapes[PF_DETECTOR_MAX_SHAPES];
} pf_detector_desc;

PF_API enum pf_status pf_detector_new(const pf_detector_desc *desc, pf_detector **out);
/* The re-ranker's features of n points of a level image (pf_intensity's, or resized from it):
 * each point's descriptor at its nearest pixel of the level, then at the nearest pixel of the
 * level resized context times smaller: out[i * 2 dim + j], out_len >= n * 2 dim floats. What
 * the detector scores its peaks by, and what a re-ranker is trained on. */
PF_API enum pf_status pf_rerank_features(const pf_features *bank, const pf_image *level,
                                         double context, const pf_candidate *c, size_t n,
                                         float *out, size_t out_len);
PF_API enum pf_status pf_detector_load_file(const char *path, pf_detector **out);
PF_API enum pf_status pf_detector_load_buffer(const void *data, size_t size, pf_detector **out);
PF_API void pf_detector_free(pf_detector *detector);
/* The bundle's text: _size its length; _buffer writes it (no NUL) if capacity allows (else
 * PF_ERR_SIZE) and sets *written; _file writes a file. */
PF_API enum pf_status pf_detector_save_size(const pf_detector *detector, size_t *size);
PF_API enum pf_status pf_detector_save_buffer(const pf_detector *detector, void *buffer,
                                              size_t capacity, size_t *written);
PF_API enum pf_status pf_detector_save_file(const pf_detector *detector, const char *path);
/* The feature parameters, training size and thresholds of a detector (pointers into it). */
PF_API enum pf_status pf_detector_describe(const pf_detector *detector, pf_detector_desc *out);

typedef struct pf_detect_options {
    double min_size, max_size;  /* object sizes searched, over the shorter side; default 0.2 and
                                   0.5625 (levels for 0.5625, 0.35 and 0.22, which find cubes
                                   up to about 0.7; 0.9 adds a level for larger ones) */
    double level_ratio;         /* scale ratio between pyramid levels, > 1; default 1.6 */
    size_t max_candidates;      /* K, candidates a level that may seed an object (the search's
                                   seed_candidates); default 18 (the search grows with about K^4;
                                   chosen for a bundle with a part-type SVM, which makes it
                                   several times cheaper: without one, 12 costs about as much) */
    size_t extra_candidates;    /* weaker candidates a level that may complete an object but not
                                   seed one (the search grows about linearly with them);
                                   default 20 */
    size_t seed_members;        /* how many of an object's seed corners must be among the K
                                   (the search's seed_members): 0 (default) all of them, 3 for
                                   the 3D cube finds objects whose fourth seed corner ranks
                                   lower too, at about twice the search's time */
    double candidate_threshold; /* the least heatmap margin of a candidate; default -0.5 */
    double min_distance;        /* candidate suppression radius, level pixels; default 3 */
    size_t max_missing;         /* model points an object may miss; default 3 */
    double threshold;           /* objects scored below are dropped; default NAN: the bundle's */
    double confidence_weight;   /* beta of the search objective; default 1 */
    size_t max_objects;         /* default 8 */
    size_t step;                /* heatmap grid step, level pixels; default 2 (candidates are
                                   refined to sub-pixel positions on it) */
    int cascade;                /* 1 (default): the prefilter cascade; 0: the full heatmap */
    int exact;                  /* 1: exact-mode SVM (slow); default 0 */
    int part_types;             /* 1 (default): candidates take part types from the bundle's
                                   type SVM, if it has one; 0: every candidate any type */
    int keep_heatmap;           /* 1: return the heatmap of the level of the best object */
    double min_rigidity;        /* 3D cube models: the least rigidity of a reported object's
                                   fitted camera, in [0, 1] (1: a weak-perspective view of a
                                   cube; boxes of other proportions and chance fits score
                                   lower); 0 accepts any affine camera; default 0.9 */
    double search_rigidity;     /* the search's own bar, in [0, 1]: a fit between it and
                                   min_rigidity is found, claims its corners, and is not
                                   reported (those corners are best explained by no cube);
                                   values above min_rigidity act as min_rigidity; default 0.7 */
    double min_edge_support;    /* 7-point cube models: the least fraction of the nine visible
                                   edges the image shows (gradient across the segment between
                                   the corners); default 0.6; 0 skips the test */
    double refine_radius;       /* a found object's observed corners are moved onto the corner
                                   their edges meet at (pf_candidates_refine) within this
                                   radius, level pixels, and its map refitted; default 3; 0
                                   leaves them at the heatmap's peaks */
    size_t threads;             /* pyramid levels are processed on up to this many threads, the
                                   caller's among them (1 to 64; default 1); the results are
                                   the same. Where threads cannot be made (WebAssembly without
                                   them) the levels run one after another */
    double max_search_fits;     /* > 0: each level's search may evaluate at most this many fits,
                                   else pf_detect returns PF_ERR_LIMIT (the search's max_fits);
                                   for bundles one does not trust. Default 0: no limit */
    size_t level;               /* 0 (default): every level of the pyramid; i >= 1: the i-th
                                   only (1 the largest objects'; pf_detections' pyramid_levels
                                   says how many there are), to spread a whole look over
                                   frames (pf_tracker_options' spread). Beyond the last: none */
    size_t roi_x, roi_y, roi_width, roi_height; /* a window of the image, in pixels: candidates
                                   are taken only within it, and each level's heatmap is
                                   computed only there and half a patch around (whose pixels
                                   its patches see): the same margins as the whole image's
                                   levels have there, for a fraction of the cost (a bundle's
                                   re-ranker sees that part only). Sizes stay
                                   the whole image's. Both sizes 0 (the default): the whole
                                   image; a window beyond the image is PF_ERR_ARG.
                                   pf_detect_options_track() sets it for a video's next frame */
    size_t track_n_points;      /* > 0: an object followed from the frame before (what
                                   pf_detect_options_track() sets): a shape model of this many
                                   points (and of track_model's name, unless "") looks for
                                   each point only within track_radius pixels of its place in
                                   track_points, the object's points (pf_search_params'
                                   allowed_points), reports what scores at least
                                   track_threshold where that is below threshold, and
                                   searches with min_rigidity as its rigidity bar. Other
                                   shape models of the bundle keep the options' rules.
                                   Default 0 */
    double track_points[PF_MAX_PARTS][2];
    double track_radius;
    double track_threshold;     /* default PF_TRACK_THRESHOLD */
    char track_model[32];
} pf_detect_options;

PF_API void pf_detect_options_default(pf_detect_options *options);

/* A detected object. Points are in the image's pixels (origin at the top-left pixel's
 * centre), one for every model point: the candidate's position where observed, where the
 * fitted map puts the model point where missing. */

typedef struct pf_object {
    char model[32];             /* the shape model's name */
    double score;               /* the search objective F (see pf_search) */
    double shape_score;         /* its shape part: -chi2 / 2 - mu n_missing */
    double confidence;          /* its corner part: the observed candidates' margins summed */
    size_t n_points;
    double points[PF_MAX_PARTS][2];
    unsigned char observed[PF_MAX_PARTS];
    size_t map_cols;            /* 3 for a 2D model (a 2x3 affine map), 4 for 3D (2x4 camera) */
    double map[2][4];           /* image point = map . [model point; 1], in image pixels */
    double level_scale;         /* the pyramid level it was found on (level = image x scale), */
    double level_size;          /* made for objects of this size, image pixels (what
                                   pf_detect_options_track() needs to find that level again) */
    double rigidity;            /* 3D cube models: the fitted camera's rigidity (min_rigidity);
                                   NAN for other models */
} pf_object;

typedef struct pf_detect_timing {
    double intensity_ms, features_ms, svm_ms, candidates_ms, search_ms, total_ms;
} pf_detect_timing;

typedef struct pf_detections {
    size_t n_objects;
    pf_object *objects;         /* best first */
    size_t n_candidates;
    pf_candidate *candidates;   /* every level's, in image pixels */
    pf_image *heatmap;          /* with keep_heatmap: a level's heatmap, else NULL */
    double heatmap_scale;       /* its level's scale s (level = image x s), and */
    size_t heatmap_step;        /* its step k, and its first cell's place in the whole level's
                                   heatmap (0, 0 but with a window, which gets its cells only): */
    size_t heatmap_x0, heatmap_y0; /* pixel (i, j) holds the margin at image pixel
                                   ((k (i + x0) + .5) / s - .5, (k (j + y0) + .5) / s - .5) */
    size_t n_levels;            /* levels looked at */
    size_t pyramid_levels;      /* levels this image's pyramid has for these sizes (what
                                   pf_detect_options' level counts; a window may leave some
                                   of them out) */
    pf_detect_timing timing;
} pf_detections;

/* Detects objects in a view; *out gets a result to free with pf_detections_free(). On an
 * error (PF_ERR_LIMIT among them, with max_search_fits) *out is NULL. */
PF_API enum pf_status pf_detect(const pf_detector *detector, const pf_image_view *image,
                                const pf_detect_options *options, pf_detections **out);
PF_API void pf_detections_free(pf_detections *detections);

/*
 * Video: options for looking again, in the next frame (width x height, as the last), for an
 * object pf_detect found in the last one: each of its points only near where it was, on the
 * pyramid level it was found on. margin (above 0, at most 1; PF_TRACK_MARGIN measured best)
 * is how far a point may have moved, a fraction of the frame's shorter side. options (the caller's, e.g.
 * its defaults) get:
 *   - a window (roi_*): the object's points' box grown by that much each side, cut to the
 *     image; min_size = max_size = the object's level (and level 0: that one);
 *   - the object's points and that radius (track_*): its model point j may only be a
 *     candidate within the radius of where point j was, so the search weighs readings of the
 *     same object only; it then reports what scores track_threshold (PF_TRACK_THRESHOLD,
 *     against the bundle's 10) and what is rigid enough for min_rigidity, and its search's
 *     rigidity bar is min_rigidity (not search_rigidity; other shape models of a bundle
 *     keep the options' threshold and bar);
 *   - 22 candidates at most, all of which may seed an object (max_candidates, and
 *     extra_candidates 0).
 * Everything else stays. One level of a window costs a fraction of the whole pyramid (make
 * bench: detect.track_speedup). What comes back is a detection of its own, its points in
 * the same order as the last one's: the caller decides when to look at the whole frame again
 * - when the object is lost, and now and then for new ones. PF_ERR_ARG when the object lies
 * wholly outside the frame or is not one pf_detect could give (its level_size not positive,
 * a point not finite).
 */
#define PF_TRACK_MARGIN 0.12
#define PF_TRACK_THRESHOLD 3.0
PF_API enum pf_status pf_detect_options_track(const pf_detector *detector,
                                              const pf_object *previous, size_t width,
                                              size_t height, double margin,
                                              pf_detect_options *options);

/*
 * Video, the whole policy: a tracker follows the objects of a video's frames (the best
 * max_followed of them).
 *   - A frame after one with objects looks for each as pf_detect_options_track() does,
 *     around where its points should be now: where they were (or, with predict, moved on by
 *     the shift they made between the two frames before, when it was followed between them).
 *   - When that look finds nothing, it looks once more around where the points were, farther
 *     (retry_scale; a motion that started or turned). Objects not found are dropped; when
 *     none is found, the whole frame is looked at.
 *   - Every refresh-th frame is looked at whole, for other objects; when that finds nothing
 *     the objects followed are looked for as above.
 *   - A frame of another size than the last starts again from the whole frame.
 * pf_tracker_detect() gives the detections of the looks that found something, as pf_detect
 * does: each look's best object (none twice: two followed objects that come upon the same
 * one give it once), best first; their candidates, levels and times; the heatmap of the best
 * object's look. Otherwise the whole frame's look's. options are the caller's (NULL: the
 * defaults), the following's fields set by the tracker. The detector must outlive the
 * tracker, which is one video's: one thread at a time. On an error nothing changes, *out is
 * NULL.
 */
#define PF_TRACKER_MAX_FOLLOWED 8
typedef struct pf_tracker pf_tracker;

typedef struct pf_tracker_options {
    double margin;              /* how far a point may move (pf_detect_options_track); default
                                   PF_TRACK_MARGIN */
    double retry_scale;         /* the second look's margin, around the last place, is this
                                   times margin (at most 1; none where that is not above
                                   margin): 0 for no second look, else above 1; default 2 */
    int predict;                /* 1: the motion of the frame before is predicted to go on;
                                   0 (default): points are looked for around where they were
                                   (make eval's panned videos: no more cubes kept with it) */
    size_t refresh;             /* a look at the whole frame every refresh frames at least
                                   (0: only when every object is lost); default 15 */
    size_t max_followed;        /* objects followed at most, 1 to PF_TRACKER_MAX_FOLLOWED; each
                                   costs a look a frame; default 4 */
    int spread;                 /* 1: a whole look takes one pyramid level (pf_detect_options'
                                   level): when every followed object is lost, the best one's;
                                   else the detect options' level if not 0, else the next one
                                   in turn (with three levels about a third
                                   of the cost, an object in view found up to three whole
                                   looks later), and a refresh also looks for the objects
                                   followed. 0 (default): every level each time */
} pf_tracker_options;

enum pf_look { PF_LOOK_WHOLE = 0, PF_LOOK_TRACKED, PF_LOOK_RETRIED };

typedef struct pf_tracker_stats {
    size_t frames;              /* frames detected */
    size_t whole_looks, tracked_looks, retried_looks; /* looks of each kind, over all frames */
    enum pf_look last_look;     /* which look the last frame's best object comes from, and */
    size_t roi_x, roi_y, roi_width, roi_height; /* its window (pf_detect_options' roi_*; a
                                   whole look's are the caller's options') */
    size_t n_followed;          /* objects followed into the next frame */
    size_t whole_level;         /* the level of the last whole look (from 1; 0: every level) */
} pf_tracker_stats;

PF_API void pf_tracker_options_default(pf_tracker_options *options);
/* PF_ERR_ARG for options out of range (NaN among them). */
PF_API enum pf_status pf_tracker_new(const pf_detector *detector,
                                     const pf_tracker_options *options, pf_tracker **out);
PF_API void pf_tracker_free(pf_tracker *tracker);
/* Forgets the objects followed (a cut in the video): the next frame is looked at whole. */
PF_API void pf_tracker_reset(pf_tracker *tracker);
/* Follows these objects (the first max_followed of them; those only; n 0: none, as after a
 * reset), found in a frame of width x height (pf_detect's, or the caller's own choice), from
 * the next frame on; PF_ERR_ARG (the tracker unchanged) when pf_detect_options_track()
 * refuses one. */
PF_API enum pf_status pf_tracker_follow(pf_tracker *tracker, const pf_object *objects,
                                        size_t n, size_t width, size_t height);
PF_API enum pf_status pf_tracker_detect(pf_tracker *tracker, const pf_image_view *frame,
                                        const pf_detect_options *options, pf_detections **out);
PF_API void pf_tracker_get_stats(const pf_tracker *tracker, pf_tracker_stats *stats);

/* What pf_detect finds on one level, for tools that look at a level of their own (training,
 * evaluation): the heatmap of a level image (pf_intensity's, resized) by the detector's corner
 * SVM (its cascade unless options->cascade is 0) and the n strongest candidates in it, in
 * level pixels, by the options' candidate threshold, spacing and step and the detector's
 * border; not re-ranked. options NULL: the defaults. *heatmap (heatmap may be NULL) gets the
 * heatmap, to free. */
PF_API enum pf_status pf_detector_level_candidates(const pf_detector *detector,
                                                   const pf_image *level,
                                                   const pf_detect_options *options, size_t n,
                                                   pf_candidate *out, size_t *n_out,
                                                   pf_image **heatmap);

#ifdef __cplusplus
}
#endif

#endif /* PARTFIT_H */
