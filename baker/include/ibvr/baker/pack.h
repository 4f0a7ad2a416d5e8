// ibvr/baker/pack.h: packing key views and the proxy into an asset (AssetData, ready for
// formats::writeAsset): the BSP, per-vertex visibility, the metadata, and the conversions of the
// bake's float images into what the asset stores. `ibvr-bake pack`, the one-shot bake and recut all
// go through packAsset, so the three give the same bytes for the same inputs.
//
// The conversions quantise in memory exactly as the staged path's files do (8-bit straight-alpha
// PNG slices and key views), so the staged and the one-shot bake agree byte for byte.
#pragma once

#include <ibvr/baker/bsp.h>
#include <ibvr/baker/mesh.h>
#include <ibvr/baker/visibility.h>
#include <ibvr/formats/asset.h>
#include <ibvr/formats/rayslices.h>

#include <functional>
#include <string>
#include <vector>

namespace ibvr::baker {

constexpr uint32_t kColourStepAuto = 0;

struct PackParams {
    int zstd_level = 19;
    // Depth planes (SPEC §6.6): 1 stores one code per pixel; 2 one per 2x2 block (the depth of its
    // most opaque pixel), about a third of the bytes. Key-view colour is unaffected. The trade is
    // measured in docs/benchmarks.md ("depth scale").
    uint32_t depth_scale = 1;
    // Key-view colour (formats::KeyViewImage::colour_step): 1 lossless; Q in 2..64 rounds each
    // premultiplied channel to a multiple of Q (lossy, fewer bytes; docs/benchmarks.md, "Quantised
    // key views"). kColourStepAuto (bake --supersample 2 or more only): each key view keeps the step
    // the bake chose for it (chooseColourStep), recorded in the metadata as "auto".
    uint32_t colour_step = 1;
    unsigned threads = 0;
    BspParams bsp;
    VisibilityParams visibility;
    std::function<void(const char*, uint64_t, uint64_t)> progress;  // stage "bsp", "visibility", "encode"
};

struct PackInput {
    std::vector<formats::Camera> cameras;
    std::vector<formats::KeyViewImage> key_views;   // one per camera
    Mesh proxy;                                     // closed proxy (before BSP splitting)
    std::string keyviews_metadata = "{}";           // keyviewsMetadata() (keyviews.h): the slices' and the stage's
    std::vector<formats::RaySliceView> ray_slices;  // optional (editable): 8-bit straight alpha (raySliceBytes)
    std::string editable_metadata;                  // with ray_slices: META "editable" (editableMetadata)
};

struct PackStats {
    size_t bsp_nodes = 0, bsp_splits = 0, triangles = 0, vertices = 0;
    double seconds_bsp = 0, seconds_visibility = 0;
};

// BSP, visibility of the post-split vertices, metadata; fills an AssetData ready for writeAsset.
Status packAsset(const PackInput& input, const PackParams& params, formats::AssetData* out, PackStats* stats);

// Reads a keyviews directory (views.json cameras, the view PNGs and depth files, keyviews.json)
// into a PackInput (all but the proxy).
Status readKeyViewDir(const std::string& dir, unsigned threads, PackInput* out,
                      const std::function<void(uint64_t, uint64_t)>& progress = {});

// ---- The bake's images as the asset stores them -------------------------------------------------

// How packAsset stores a key view: its depth plane (when it has one) at params.depth_scale, its
// colour at params.colour_step, unless that is kColourStepAuto (the view keeps the step the bake
// chose). For the paths that encode views before packAsset (parts, views balanced at run time).
void setKeyViewStorage(const PackParams& params, formats::KeyViewImage* k);

// What a PNG round trip at 8 bits does to a premultiplied float image (formats::encodePngRGBA then
// readPngRGBAMemory), computed in memory with the same arithmetic.
void quantizeLikePng8(formats::ImageRGBA* image);

// Premultiplied float -> the asset's premultiplied RGBA8 with the tightest crop rectangle around the
// non-zero pixels (an empty view stores a 0 x 0 crop). With `depth` (one per pixel, 0: none), the
// content depth of the crop's pixels goes with it (0 where the pixel is transparent; none at all
// when no pixel has one). With `signed_texels` (a fitted view, baker/src/bake/key_downsample.h) the texels are s8,
// round(127 v) within [-127, 127] (formats::KeyViewImage::signed_texels), and a pixel is
// transparent, for its depth, where its alpha is not above 0.
formats::KeyViewImage toKeyViewImage(const formats::ImageRGBA& image, const std::vector<float>* depth = nullptr,
                                     bool signed_texels = false);

// An RSLC image from a slice as the bake holds it (premultiplied float, after quantizeLikePng8): the
// 8-bit straight-alpha bytes its PNG would hold.
std::vector<uint8_t> raySliceBytes(const formats::ImageRGBA& slice);
// The inverse, with the arithmetic of quantizeLikePng8 / the PNG reader: premultiplied float.
void raySliceImage(const uint8_t* rgba8, uint32_t width, uint32_t height, formats::ImageRGBA* out);
// The same for a rectangle of the image (rect_w x rect_h bytes of RGBA at x0, y0); every pixel
// outside it is what a zero alpha byte gives, (0, 0, 0, 0).
void raySliceImageRect(const uint8_t* rgba8, uint32_t x0, uint32_t y0, uint32_t rect_w, uint32_t rect_h, uint32_t width,
                       uint32_t height, formats::ImageRGBA* out);

// The META "editable" object (formats/editable.h) for an asset whose unclipped proxy is `outer`.
// `metadata_follows_clip`: the proxy's provenance is rewritten for each re-cut's planes (proxies
// the baker built) or kept (user meshes).
std::string editableMetadata(const Mesh& outer, bool metadata_follows_clip);

}  // namespace ibvr::baker
