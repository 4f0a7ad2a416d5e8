// ibvr/formats/rayslices.h: the ray-slice set directory (formats/RAYSLICES.md is normative).
// A directory with views.json and PNG images (RGBA, 8 or 16 bit, straight alpha, linear values).
// Slice k of a view is the emission-absorption integral from the image-aligned plane at depth
// d_k (along N from the eye) to the back of the volume.
//
// The reader is safe for untrusted input: views.json and every PNG are size-capped before
// allocation, file names may not leave the directory, and every error names file, field, problem.
// The writer writes each file atomically (temporary + rename) and views.json last.
#pragma once

#include <ibvr/formats/asset.h>
#include <ibvr/formats/camera.h>

#include <span>
#include <string>
#include <vector>

namespace ibvr::formats {

// Linear RGBA image in float, PREMULTIPLIED, row 0 = top. Used in memory by the baker.
struct ImageRGBA {
    uint32_t width = 0, height = 0;
    std::vector<float> rgba;  // width * height * 4
};

struct SliceRecord {
    double depth = 0.0;  // along N from the eye
    std::string file;    // relative to the set's directory
    // Optional (RAYSLICES.md §2.1): the front slice, the integral from the eye to the plane.
    // Every slice of a view has one, or none does.
    std::string front;
};

struct RaySliceSetView {
    Camera camera;
    std::vector<SliceRecord> slices;  // depth strictly increasing
    // Optional, only with front slices (RAYSLICES.md §2.2): the view's box content depth, an 8-bit
    // RGBA PNG holding each pixel's float32 bytes, most significant in R.
    std::string content_depth;
};

struct RaySliceSet {
    std::string metadata_json = "{}";  // free-form: generator, volume, tf, step
    std::vector<RaySliceSetView> views;
};

struct RaySliceLimits {
    uint64_t max_json_bytes = 64ull << 20;
    uint32_t max_views = kMaxViews;
    uint32_t max_slices_per_view = kMaxSlicesPerView;
    uint32_t max_image_pixels = kMaxViewPixels;
};

// Reads and validates dir/views.json (not the images).
Status readRaySliceSet(const std::string& dir, RaySliceSet* out, const RaySliceLimits& limits = {});
// Writes dir/views.json atomically. Validates the set first (same rules as the reader).
Status writeRaySliceSetJson(const std::string& dir, const RaySliceSet& set);

// Parses views.json text (what readRaySliceSet does after reading the file); `name` is used in
// messages only. Safe for untrusted input.
Status parseRaySliceSetJson(const std::string& text, const std::string& name, RaySliceSet* out,
                            const RaySliceLimits& limits = {});
// The views.json text for `set` (deterministic; what writeRaySliceSetJson writes).
Status rayslicesToJson(const RaySliceSet& set, std::string* out);
// Reads slice `slice` of view `view` of a set read from `dir`: the PNG, checked to have the size of
// the view's camera. Returns premultiplied float RGBA. For a view with front slices, slice K + k
// (K = its slice count) is front slice k.
Status readSliceImage(const std::string& dir, const RaySliceSet& set, size_t view, size_t slice, ImageRGBA* out,
                      const RaySliceLimits& limits = {});
// The file names of the layout every ibvr writer uses (RAYSLICES.md §4; a reader takes the names
// views.json gives, whatever they are):
std::string sliceFileName(size_t view, size_t slice);       // "view_NNNN/slice_KKK.png"
std::string frontSliceFileName(size_t view, size_t slice);  // "view_NNNN/front_KKK.png"
std::string contentDepthFileName(size_t view);              // "view_NNNN/content_depth.png"
// A view set's images (key views, `truth --views`, ibvr-render --views): "view_NNNN.<ext>".
std::string viewFileName(size_t view, const char* ext = "png");
// The keyviews stage's depth file beside view_NNNN.png, and its provenance file.
std::string keyViewDepthFileName(size_t view);  // "view_NNNN_depth.png"
constexpr const char* kKeyViewsMetadataFile = "keyviews.json";

// True when `file` is a name views.json may use: relative, components of [A-Za-z0-9._-] that are
// not "." or "..", ending in ".png" (RAYSLICES.md §4). Such a name cannot leave the directory.
bool isSafeRelativePngName(const std::string& file);

// A view set's views.json (the contract's `-o DIR` with a view set, and keyviews' output):
// each view's camera, plus its image file when `files` is not empty (one per camera).
std::string viewSetToJson(std::span<const Camera> cameras, const std::vector<std::string>& files = {});
Status writeViewSetJson(const std::string& dir, std::span<const Camera> cameras,
                        const std::vector<std::string>& files = {});

// PNG I/O. Writing converts premultiplied float to straight alpha, rounds (never truncates) to
// `bits` (8 or 16). Reading returns premultiplied float; 8/16-bit RGBA, RGB, gray, gray+alpha.
// `zlib_level` (0..9, deflate through libdeflate) trades size for speed: kPngSmall (level 6, per
// row the filter with the smallest sum of |residual|, as libpng's adaptive filtering) or kPngFast
// (level 1 and the Up filter on every row, faster to write and the cheapest to undo when reading,
// somewhat larger: for intermediate files such as slices and key views; docs/benchmarks.md).
// The pixels do not depend on it.
constexpr int kPngSmall = 6;
constexpr int kPngFast = 1;
// The alpha that reading gives back for alpha `a` written at `bits` (8 or 16): bit for bit
// PngSamples::premultiplied's and readPngRGBA's.
float pngStoredAlpha(float a, int bits);
// `durable`: as writeFileAtomic's (file_io.h).
Status writePngRGBA(const std::string& path, const ImageRGBA& image, int bits = 8, int zlib_level = kPngSmall,
                    bool durable = true);
Status readPngRGBA(const std::string& path, ImageRGBA* out, const RaySliceLimits& limits = {});
// The same from bytes in memory (`name` for messages). Safe for untrusted input: dimensions are
// capped by limits.max_image_pixels before any allocation, libpng errors become a Status.
Status readPngRGBAMemory(const uint8_t* data, size_t size, const std::string& name, ImageRGBA* out,
                         const RaySliceLimits& limits = {});
// The PNG bytes writePngRGBA writes (straight alpha, rounded to `bits`), without touching a file.
Status encodePngRGBA(const ImageRGBA& image, int bits, std::vector<uint8_t>* out, int zlib_level = kPngSmall);

// A PNG's samples as decoded, before conversion to float: RGBA (other colour types expanded as for
// readPngRGBA), STRAIGHT alpha, row 0 at the top, 8 or 16 bits per channel. Reading into the same
// object again reuses its buffers, and converting only the pixels one needs is what makes the
// keyviews stage fast (it reads 20 slices per view and uses one or two of them per pixel).
struct PngSamples {
    uint32_t width = 0, height = 0;
    int bits = 8;                // 8: rgba8 holds width*height*4 samples; 16: rgba16 does (host order)
    std::vector<uint8_t> rgba8;  // the vector not selected by `bits` is unused (it keeps its capacity)
    std::vector<uint16_t> rgba16;
    // Pixel i premultiplied in float: bit for bit what readPngRGBA returns for it.
    void premultiplied(size_t i, float out[4]) const {
        float v[4];
        if (bits == 8) {
            const float inv = 1.0f / 255.0f;
            for (int c = 0; c < 4; ++c) v[c] = float(rgba8[i * 4 + size_t(c)]) * inv;
        } else {
            const float inv = 1.0f / 65535.0f;
            for (int c = 0; c < 4; ++c) v[c] = float(rgba16[i * 4 + size_t(c)]) * inv;
        }
        for (int c = 0; c < 3; ++c) out[c] = v[c] * v[3];
        out[3] = v[3];
    }
};
// Writes the samples as they are (RGBA, 8 or 16 bit; no alpha conversion): for PNGs that carry
// data other than colour, such as depth files.
Status encodePngSamples(const PngSamples& samples, std::vector<uint8_t>* out, int zlib_level = kPngFast);
// Same checks and messages as readPngRGBA / readPngRGBAMemory.
Status readPngSamples(const std::string& path, PngSamples* out, const RaySliceLimits& limits = {});
Status readPngSamplesMemory(const uint8_t* data, size_t size, const std::string& name, PngSamples* out,
                            const RaySliceLimits& limits = {});
// Writes straight RGB composited over an opaque background (the contract's --over).
Status writePngOver(const std::string& path, const ImageRGBA& image, const float background[3]);

// Serialises cameras (the contract's views.json "cameras" list and `--views FILE.json` input).
std::string camerasToJson(std::span<const Camera> cameras);
Status camerasFromJson(const std::string& text, const std::string& name, std::vector<Camera>* out);

}  // namespace ibvr::formats
