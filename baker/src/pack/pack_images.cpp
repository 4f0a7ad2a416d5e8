// baker/src/pack/pack_images.cpp: the bake's float images as the asset stores them, and META
// "editable" (pack.h).
#include <ibvr/baker/pack.h>

#include <ibvr/formats/editable.h>

#include <algorithm>
#include <cmath>

namespace ibvr::baker {

using formats::ImageRGBA;

namespace {

// Same rounding as formats/src/png_io.cpp (round half up, never truncate; NaN and negatives to 0).
inline uint32_t quantize(float v, uint32_t max) {
    if (!(v > 0.0f)) return 0;
    if (v >= 1.0f) return max;
    return uint32_t(double(v) * max + 0.5);  // floor: the value is positive (a call without SSE4.1)
}

}  // namespace

void quantizeLikePng8(ImageRGBA* image) {
    const size_t n = image->rgba.size() / 4;
    const float inv = 1.0f / 255.0f;
    for (size_t i = 0; i < n; ++i) {
        float* p = &image->rgba[i * 4];
        const float a = p[3];
        if (!(a > 0.0f)) {  // what the rounding below gives, at once (most pixels of most slices)
            std::fill_n(p, 4, 0.0f);
            continue;
        }
        uint32_t q[4];
        for (int c = 0; c < 3; ++c) q[c] = quantize(p[c] / a, 255);
        q[3] = quantize(a, 255);
        float v[4];
        for (int c = 0; c < 4; ++c) v[c] = float(q[c]) * inv;
        for (int c = 0; c < 3; ++c) p[c] = v[c] * v[3];
        p[3] = v[3];
    }
}

formats::KeyViewImage toKeyViewImage(const ImageRGBA& image, const std::vector<float>* depth, bool signed_texels) {
    formats::KeyViewImage kv;
    kv.signed_texels = signed_texels;
    const auto toByte = [signed_texels](float v) {
        if (!signed_texels) return uint8_t(quantize(v, 255));
        const double s = std::isfinite(v) ? std::clamp(std::round(double(v) * 127.0), -127.0, 127.0) : 0.0;
        return uint8_t(int8_t(s));
    };
    kv.width = image.width;
    kv.height = image.height;
    const size_t n = size_t(image.width) * image.height;
    std::vector<uint8_t> full(n * 4);
    uint32_t x0 = image.width, y0 = image.height, x1 = 0, y1 = 0;
    for (uint32_t y = 0; y < image.height; ++y)
        for (uint32_t x = 0; x < image.width; ++x) {
            const size_t i = size_t(y) * image.width + x;
            bool any = false;
            for (int c = 0; c < 4; ++c) {
                full[i * 4 + size_t(c)] = toByte(image.rgba[i * 4 + size_t(c)]);
                any |= full[i * 4 + size_t(c)] != 0;
            }
            if (any) {
                x0 = std::min(x0, x);
                y0 = std::min(y0, y);
                x1 = std::max(x1, x + 1);
                y1 = std::max(y1, y + 1);
            }
        }
    if (x0 >= x1) return kv;  // transparent view: 0 x 0 crop
    kv.crop_x = x0;
    kv.crop_y = y0;
    kv.crop_w = x1 - x0;
    kv.crop_h = y1 - y0;
    kv.rgba.resize(size_t(kv.crop_w) * kv.crop_h * 4);
    for (uint32_t y = 0; y < kv.crop_h; ++y)
        std::copy_n(&full[(size_t(y0 + y) * image.width + x0) * 4], size_t(kv.crop_w) * 4,
                    &kv.rgba[size_t(y) * kv.crop_w * 4]);
    if (depth && depth->size() == n) {
        kv.depth.assign(size_t(kv.crop_w) * kv.crop_h, 0.0f);
        bool any = false;
        for (uint32_t y = 0; y < kv.crop_h; ++y)
            for (uint32_t x = 0; x < kv.crop_w; ++x) {
                const size_t src = size_t(y0 + y) * image.width + x0 + x, dst = size_t(y) * kv.crop_w + x;
                const uint8_t* p = &kv.rgba[dst * 4];
                const float z = (*depth)[src];
                const bool shows = signed_texels ? int8_t(p[3]) > 0 : (p[0] | p[1] | p[2] | p[3]) != 0;
                if (shows && z > 0.0f && std::isfinite(z)) {
                    kv.depth[dst] = z;
                    any = true;
                }
            }
        if (!any) kv.depth.clear();
    }
    return kv;
}

std::vector<uint8_t> raySliceBytes(const ImageRGBA& slice) {
    const size_t n = slice.rgba.size() / 4;
    std::vector<uint8_t> q(n * 4);
    for (size_t i = 0; i < n; ++i) {
        const float* p = &slice.rgba[i * 4];
        const float a = p[3];
        for (int c = 0; c < 3; ++c) q[i * 4 + size_t(c)] = a > 0.0f ? uint8_t(quantize(p[c] / a, 255)) : 0;
        q[i * 4 + 3] = uint8_t(quantize(a, 255));
    }
    return q;
}

void raySliceImage(const uint8_t* rgba8, uint32_t width, uint32_t height, ImageRGBA* out) {
    raySliceImageRect(rgba8, 0, 0, width, height, width, height, out);
}

void raySliceImageRect(const uint8_t* rgba8, uint32_t x0, uint32_t y0, uint32_t rect_w, uint32_t rect_h, uint32_t width,
                       uint32_t height, ImageRGBA* out) {
    out->width = width;
    out->height = height;
    const size_t values = size_t(width) * height * 4;
    if (x0 == 0 && y0 == 0 && rect_w == width && rect_h == height)
        out->rgba.resize(values);  // every value is written below
    else
        out->rgba.assign(values, 0.0f);
    const float inv = 1.0f / 255.0f;  // quantizeLikePng8's arithmetic
    for (uint32_t y = 0; y < rect_h; ++y)
        for (uint32_t x = 0; x < rect_w; ++x) {
            const uint8_t* q = rgba8 + (size_t(y) * rect_w + x) * 4;
            float* p = &out->rgba[((size_t(y0) + y) * width + x0 + x) * 4];
            float v[4];
            for (int c = 0; c < 4; ++c) v[c] = float(q[c]) * inv;
            for (int c = 0; c < 3; ++c) p[c] = v[c] * v[3];
            p[3] = v[3];
        }
}

std::string editableMetadata(const Mesh& outer, bool metadata_follows_clip) {
    formats::EditableProxy e;
    e.positions = outer.positions;
    e.triangles = outer.triangles;
    for (size_t t = 0; t < outer.triangles.size(); ++t) e.face_flags.push_back(outer.faceFlags(t));
    e.metadata = outer.metadata;
    e.metadata_follows_clip = metadata_follows_clip;
    return formats::encodeEditableMetadata(e);
}

}  // namespace ibvr::baker
