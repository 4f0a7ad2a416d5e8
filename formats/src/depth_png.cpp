// formats/src/depth_png.cpp: the depth-PNG layout (depth_png.h).
#include <ibvr/formats/depth_png.h>

#include <ibvr/formats/file_write.h>

#include <cmath>
#include <cstring>

namespace ibvr::formats {

namespace {

Status depthFromSamples(const PngSamples& png, const std::string& name, uint32_t width, uint32_t height,
                        std::vector<float>* depth) {
    if (png.width != width || png.height != height)
        return Status::error(name + ": a depth file must be " + std::to_string(width) + "x" + std::to_string(height) +
                             " (its view's size), not " + std::to_string(png.width) + "x" + std::to_string(png.height));
    depth->resize(size_t(width) * height);
    for (size_t i = 0; i < depth->size(); ++i) {
        // 8 bit: the float's four bytes, most significant first; 16 bit (the earlier layout): R and
        // G the high and low halves.
        const uint32_t bits = png.bits == 8
                                  ? (uint32_t(png.rgba8[i * 4]) << 24) | (uint32_t(png.rgba8[i * 4 + 1]) << 16) |
                                        (uint32_t(png.rgba8[i * 4 + 2]) << 8) | png.rgba8[i * 4 + 3]
                                  : (uint32_t(png.rgba16[i * 4]) << 16) | png.rgba16[i * 4 + 1];
        float z;
        std::memcpy(&z, &bits, 4);
        if (!std::isfinite(z) || z < 0.0f)
            return Status::error(name + ": pixel " + std::to_string(i) + ": depth is not a finite value >= 0");
        (*depth)[i] = z;
    }
    return Status::success();
}

}  // namespace

Status encodeDepthPng(uint32_t width, uint32_t height, const std::vector<float>& depth, std::vector<uint8_t>* out) {
    if (depth.size() != size_t(width) * height) return Status::error("depth: wrong size");
    PngSamples png;
    png.width = width;
    png.height = height;
    png.bits = 8;
    png.rgba8.resize(depth.size() * 4);
    for (size_t i = 0; i < depth.size(); ++i) {
        uint32_t bits;
        std::memcpy(&bits, &depth[i], 4);
        for (int b = 0; b < 4; ++b) png.rgba8[i * 4 + size_t(b)] = uint8_t(bits >> (24 - 8 * b));
    }
    return encodePngSamples(png, out, kPngFast);
}

Status writeDepthPng(const std::string& path, uint32_t width, uint32_t height, const std::vector<float>& depth,
                     bool durable) {
    std::vector<uint8_t> bytes;
    if (Status s = encodeDepthPng(width, height, depth, &bytes); !s.ok()) return Status::error(path + ": " + s.message);
    return writeFileAtomic(path, bytes.data(), bytes.size(), durable);
}

Status decodeDepthPng(const uint8_t* data, size_t size, const std::string& name, uint32_t width, uint32_t height,
                      std::vector<float>* depth, const RaySliceLimits& limits) {
    PngSamples png;
    if (Status s = readPngSamplesMemory(data, size, name, &png, limits); !s.ok()) return s;
    return depthFromSamples(png, name, width, height, depth);
}

Status readDepthPng(const std::string& path, uint32_t width, uint32_t height, std::vector<float>* depth,
                    const RaySliceLimits& limits) {
    PngSamples png;
    if (Status s = readPngSamples(path, &png, limits); !s.ok()) return s;
    return depthFromSamples(png, path, width, height, depth);
}

}  // namespace ibvr::formats
