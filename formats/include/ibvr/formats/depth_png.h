// ibvr/formats/depth_png.h: the depth-PNG layout (formats/RAYSLICES.md §2.2): a float32 per pixel
// in an 8-bit RGBA PNG, the float's four bytes with the most significant in R, so the value comes
// back exactly. Used for a slice set's content_depth files and the keyviews stage's
// DIR/view_NNNN_depth.png. The reader also takes the earlier 16-bit layout (R, G: high and low
// halves of the float's bits). Safe for untrusted input, as the PNG reader is.
#pragma once

#include <ibvr/formats/rayslices.h>
#include <ibvr/formats/status.h>

#include <cstdint>
#include <string>
#include <vector>

namespace ibvr::formats {

// The PNG bytes of `depth` (width * height values, row 0 at the top).
Status encodeDepthPng(uint32_t width, uint32_t height, const std::vector<float>& depth, std::vector<uint8_t>* out);
// Atomic write (file_write.h); `durable` as writeFileAtomic's.
Status writeDepthPng(const std::string& path, uint32_t width, uint32_t height, const std::vector<float>& depth,
                     bool durable = true);
// Decodes a depth PNG that must be width x height; every value must be finite and >= 0. `name`
// appears in messages.
Status decodeDepthPng(const uint8_t* data, size_t size, const std::string& name, uint32_t width, uint32_t height,
                      std::vector<float>* depth, const RaySliceLimits& limits = {});
Status readDepthPng(const std::string& path, uint32_t width, uint32_t height, std::vector<float>* depth,
                    const RaySliceLimits& limits = {});

}  // namespace ibvr::formats
