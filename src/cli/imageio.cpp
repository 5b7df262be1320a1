// Image files and drawing for the command-line tool, through OpenCV. The library never
// needs this: it takes pixels in memory.
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "cli.h"

/* A colour in the channel order of cli_image buffers, which are RGB (not OpenCV's BGR). */
static cv::Scalar rgb_scalar(uint32_t rgb)
{
    return cv::Scalar((rgb >> 16) & 0xff, (rgb >> 8) & 0xff, rgb & 0xff);
}

static cv::Mat wrap(cli_image *image)
{
    int type = image->channels == 1 ? CV_8UC1 : image->channels == 3 ? CV_8UC3 : CV_8UC4;
    return cv::Mat((int)image->height, (int)image->width, type, image->data);
}

extern "C" int cli_image_alloc(cli_image *image, size_t width, size_t height, size_t channels)
{
    image->data = (uint8_t *)calloc(width * height, channels);
    image->width = width;
    image->height = height;
    image->channels = channels;
    return image->data ? 0 : -1;
}

extern "C" void cli_image_release(cli_image *image)
{
    free(image->data);
    image->data = NULL;
}

extern "C" pf_image_view cli_image_view(const cli_image *image)
{
    pf_image_view view;
    view.data = image->data;
    view.width = image->width;
    view.height = image->height;
    view.stride = image->width * image->channels;
    view.format = image->channels == 1 ? PF_GRAY8 : image->channels == 3 ? PF_RGB8 : PF_RGBA8;
    return view;
}

extern "C" int cli_image_load(const char *path, cli_image *out)
{
    cv::Mat bgr_image;
    try {
        bgr_image = cv::imread(path, cv::IMREAD_COLOR);
    } catch (const cv::Exception &e) {
        fprintf(stderr, "partfit: cannot read image %s: %s\n", path, e.what());
        return -1;
    }
    if (bgr_image.empty()) {
        fprintf(stderr, "partfit: cannot read image %s (missing, or not an image format OpenCV reads)\n",
                path);
        return -1;
    }
    if (cli_image_alloc(out, (size_t)bgr_image.cols, (size_t)bgr_image.rows, 3) != 0) {
        fprintf(stderr, "partfit: out of memory reading %s\n", path);
        return -1;
    }
    cv::Mat rgb = wrap(out);
    cv::cvtColor(bgr_image, rgb, cv::COLOR_BGR2RGB);
    return 0;
}

extern "C" int cli_image_save(const char *path, const cli_image *image)
{
    cv::Mat src = wrap(const_cast<cli_image *>(image)), file_order;
    if (image->channels == 3)
        cv::cvtColor(src, file_order, cv::COLOR_RGB2BGR);
    else if (image->channels == 4)
        cv::cvtColor(src, file_order, cv::COLOR_RGBA2BGRA);
    else
        file_order = src;
    bool ok = false;
    try {
        ok = cv::imwrite(path, file_order);
    } catch (const cv::Exception &e) {
        fprintf(stderr, "partfit: cannot write %s: %s\n", path, e.what());
        return -1;
    }
    if (!ok) {
        fprintf(stderr, "partfit: cannot write %s\n", path);
        return -1;
    }
    return 0;
}

extern "C" void cli_draw_line(cli_image *image, double x0, double y0, double x1, double y1,
                              uint32_t rgb, int thickness)
{
    cv::Mat m = wrap(image);
    const int shift = 4; // sub-pixel coordinates
    cv::line(m, cv::Point((int)lround(x0 * 16), (int)lround(y0 * 16)),
             cv::Point((int)lround(x1 * 16), (int)lround(y1 * 16)), rgb_scalar(rgb), thickness,
             cv::LINE_AA, shift);
}

extern "C" void cli_draw_circle(cli_image *image, double x, double y, double radius, uint32_t rgb,
                                int thickness)
{
    cv::Mat m = wrap(image);
    cv::circle(m, cv::Point((int)lround(x * 16), (int)lround(y * 16)), (int)lround(radius * 16),
               rgb_scalar(rgb), thickness < 0 ? cv::FILLED : thickness, cv::LINE_AA, 4);
}

extern "C" void cli_draw_text(cli_image *image, double x, double y, const char *text, double scale,
                              uint32_t rgb)
{
    cv::Mat m = wrap(image);
    cv::Point at((int)lround(x), (int)lround(y));
    cv::putText(m, text, at, cv::FONT_HERSHEY_SIMPLEX, scale, cv::Scalar(0, 0, 0),
                (int)(2 * scale + 2), cv::LINE_AA);
    cv::putText(m, text, at, cv::FONT_HERSHEY_SIMPLEX, scale, rgb_scalar(rgb), (int)(scale + 1),
                cv::LINE_AA);
}
