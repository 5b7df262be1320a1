// The real photos an eval reads, given as ANNOTATIONS[:FIRST-LAST] (images FIRST..LAST, from 1):
// each image loaded as RGB and handed to the caller with its annotation.
#ifndef PF_EVAL_REAL_PHOTOS_H
#define PF_EVAL_REAL_PHOTOS_H

#include <cstdio>
#include <string>

extern "C" {
#include "cli/cli.h"
}

// f(annotation, view) for each image; false (after saying why) when the annotations or an
// image cannot be read, or f returns false.
template <class F> static bool each_real_photo(const char *who, const std::string &spec, F f)
{
    std::string path = spec;
    size_t colon = spec.rfind(':'), first = 1, last = (size_t)-1;
    if (colon != std::string::npos && sscanf(spec.c_str() + colon + 1, "%zu-%zu", &first, &last) == 2)
        path = spec.substr(0, colon);
    pf_annotations *ann;
    if (pf_annotations_load_file(path.c_str(), &ann) != PF_OK) {
        fprintf(stderr, "%s: cannot load %s\n", who, path.c_str());
        return false;
    }
    std::string dir = path.substr(0, path.rfind('/') + 1);
    bool ok = true;
    for (size_t i = first - 1; ok && i < ann->n_images && i < last; i++) {
        const pf_image_annotation &ia = ann->images[i];
        cli_image img;
        if (cli_image_load((dir + ia.file).c_str(), &img) != 0) {
            fprintf(stderr, "%s: cannot read %s\n", who, (dir + ia.file).c_str());
            ok = false;
            break;
        }
        pf_image_view view = cli_image_view(&img);
        ok = f(ia, view);
        cli_image_release(&img);
    }
    pf_annotations_free(ann);
    return ok;
}

#endif
