// ibvr/baker/bake.h: packing key views + proxy into an .olf asset, and the one-command bake.
//
// Staged and one-shot agree byte for byte: `bake --keep-slices DIR` then `proxy`, `keyviews`, `pack`
// gives the same asset as `bake` with the same parameters. The one-shot path therefore quantises in
// memory exactly as the staged path's files do (8-bit straight-alpha PNG slices and key views, doubles
// in the proxy PLY, cameras through JSON) and both build the metadata with the same functions from the
// same facts. Nothing depends on thread order or on the clock.
#pragma once

#include <ibvr/baker/bsp.h>
#include <ibvr/baker/mesh.h>
#include <ibvr/baker/proxy.h>
#include <ibvr/baker/visibility.h>
#include <ibvr/baker/volume.h>
#include <ibvr/baker/transfer_function.h>
#include <ibvr/formats/asset.h>
#include <ibvr/formats/asset_writer.h>
#include <ibvr/formats/rayslices.h>

#include <functional>
#include <string>
#include <vector>

namespace ibvr::baker {

// What a PNG round trip at 8 bits does to a premultiplied float image (formats::encodePngRGBA then
// readPngRGBAMemory), computed in memory with the same arithmetic.
void quantizeLikePng8(formats::ImageRGBA* image);

// Premultiplied float -> the asset's premultiplied RGBA8 with the tightest crop rectangle around the
// non-zero pixels (an empty view stores a 0 x 0 crop).
// With `depth` (one per pixel, 0: none), the content depth of the crop's pixels goes with it
// (0 where the pixel is transparent; none at all when no pixel has one).
formats::KeyViewImage toKeyViewImage(const formats::ImageRGBA& image, const std::vector<float>* depth = nullptr);
// Reads a proxy PLY/OBJ/OFF for keyviews/pack/bake --proxy FILE: closed, manifold, turned outward
// when inward; keeps ibvr face flags and provenance when the file has them.
Status loadProxyFile(const std::string& path, Mesh* out);

// Provenance of a proxy built from a volume (one line of JSON, stored in the PLY and the asset).
std::string proxyMetadata(const std::string& kind, const VolumeInfo& volume, const TransferFunction& tf,
                          const ProxyParams& params, const ProxyReport& report);
// Provenance of a ray-slice set made by the baker (views.json "metadata").
std::string sliceMetadata(const VolumeInfo& volume, const TransferFunction& tf, const std::string& views_spec,
                          int slices, double step);

struct PackParams {
    int zstd_level = 19;
    // Depth planes (SPEC §6.6): 1 stores one code per pixel; 2 one per 2x2 block (the depth of its
    // most opaque pixel), about a third of the bytes. Key-view colour is unaffected. 1 is the
    // default since the runtime fills the texels without depth (runtime/src/depth_fill.h): at
    // rings:6:4, 256^2, it scores 0.4 dB more PSNR on the CT head and chest (0.3 dB less on the
    // tooth) for a 13-18% larger asset.
    uint32_t depth_scale = 1;
    unsigned threads = 0;
    BspParams bsp;
    VisibilityParams visibility;
    std::function<void(const char*, uint64_t, uint64_t)> progress;  // stage "bsp", "visibility", "encode"
};

struct PackInput {
    std::vector<formats::Camera> cameras;
    std::vector<formats::KeyViewImage> key_views;  // one per camera
    Mesh proxy;                                    // closed proxy (before BSP splitting)
    std::string keyviews_metadata = "{}";          // keyviewsMetadata(): the slice set's and the stage's
    std::vector<formats::RaySliceView> ray_slices; // optional (--editable): 8-bit straight alpha (recut.h)
    std::string editable_metadata;                 // with ray_slices: META "editable" (recut.h editableMetadata)
};

struct PackStats {
    size_t bsp_nodes = 0, bsp_splits = 0, triangles = 0, vertices = 0;
    double seconds_bsp = 0, seconds_visibility = 0;
};

// BSP, visibility of the post-split vertices, metadata; fills an AssetData ready for writeAsset.
Status packAsset(const PackInput& input, const PackParams& params, formats::AssetData* out, PackStats* stats);

// The keyviews stage's metadata (DIR/keyviews.json "metadata" and what the one-shot bake uses).
std::string keyviewsMetadata(const std::string& slices_metadata);
// Writes DIR/keyviews.json (atomic) next to views.json: the slice set's metadata carried forward.
Status writeKeyViewsMetadata(const std::string& dir, const std::string& slices_metadata);
// Reads a keyviews directory (views.json cameras, view PNGs, keyviews.json) into a PackInput.
Status readKeyViewDir(const std::string& dir, unsigned threads, PackInput* out,
                      const std::function<void(uint64_t, uint64_t)>& progress = {});

// ---- One-shot bake -----------------------------------------------------------------------------

struct BakeParams {
    std::string volume_path;
    std::string tf_spec;             // empty: chosen from the data (defaultTransferFunction)
    std::string views_spec = "sphere:800";
    double fov_deg = 30.0;
    uint32_t width = 256, height = 256;
    int slices = 20;
    double step = 0.0;               // <= 0: the ray caster's default
    std::string proxy_spec = "iso";  // "iso", "sphere" or a mesh file
    ProxyParams proxy;               // iso, faces, clip (clip also applies to sphere / file)
    std::string keep_slices_dir;     // non-empty: also write the slices there (a slice set)
    // With keep_slices_dir: keep each view whose slices there check out against their progress
    // record (slice_progress.h) and read them back instead of rendering; render the others.
    bool resume = false;
    // Called with each path before the bake writes the file or creates the directory there (the
    // CLI registers it for clean-up).
    std::function<void(const std::string&)> before_write;
    bool editable = false;           // store the slices in the asset
    bool content_depth = true;       // depth planes beside the key views (keyviews.h; --no-depth: none)
    unsigned threads = 0;
    PackParams pack;
    // (stage, done, total) for "slices", "proxy", "keyviews", "bsp", "visibility", "write".
    std::function<void(const char*, uint64_t, uint64_t)> progress;
};

struct BakeStageReport {
    std::string name;
    double seconds = 0;
    uint64_t bytes = 0;  // what the stage produced (in memory or on disk)
};

struct BakeReport {
    std::vector<BakeStageReport> stages;
    std::string tf_name;
    size_t views = 0;
    ProxyReport proxy;
    PackStats pack;
    uint64_t asset_bytes = 0;
};

// The preset bake uses without --tf: "ct-bone" for data whose range looks like CT Hounsfield units
// or 12-bit CT (value_max > 1000 or value_min < -500), else "generic" (range-relative).
std::string defaultTransferFunction(const VolumeInfo& info);

Status bakeAsset(const std::string& out_path, const BakeParams& params, BakeReport* report);

} // namespace ibvr::baker
