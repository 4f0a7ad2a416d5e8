// ibvr/baker/recut.h: re-cutting an editable asset (one baked with `--editable`) with new clip
// planes, without the volume.
//
// An editable asset holds, besides what any asset holds, the ray slices of every key view (the
// optional RSLC sections, formats/SPEC.md §6.7) and the UNclipped outer proxy (META "editable",
// §6.8). A re-cut clips the outer proxy with the new planes (clipMesh, the same call the bake
// makes), recomposes every key view from the stored slices (rasteriseDepth + composeKeyView) and
// packs the result (packAsset, pack.h: BSP, visibility, metadata). The slices are stored exactly as the
// staged path's slice PNGs hold them (8-bit straight alpha) and the slice depths are recomputed from
// the recorded volume box, so re-cutting with planes P gives the same bytes as `bake --editable
// --clip P` with the same parameters (and, with keep_ray_slices = false, as `bake --clip P`).
#pragma once

#include <ibvr/baker/mesh.h>
#include <ibvr/formats/asset.h>
#include <ibvr/formats/asset_reader.h>
#include <ibvr/formats/asset_writer.h>
#include <ibvr/formats/rayslices.h>

#include <array>
#include <atomic>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

namespace ibvr::baker {

struct RecutParams {
    // Replace the asset's clip planes (keep A x + B y + C z + D >= 0); empty: the unclipped proxy.
    std::vector<std::array<double, 4>> clip;
    // true: the result is editable again (slices and outer proxy carried over); false: a display-only
    // asset, what `bake` without --editable would have written.
    bool keep_ray_slices = true;
    // false: key views without depth planes, as `bake --no-depth` writes them (the slices keep
    // their front slices, so a later re-cut can have them again).
    bool content_depth = true;
    int zstd_level = 0;    // 0: the level recorded in the asset's metadata (same bytes as the bake)
    unsigned threads = 0;  // 0: all cores; never changes the bytes
    // (stage, done, total) for "proxy", "keyviews", "bsp", "visibility", "depth" (an asset baked
    // with --depth-from-views), "encode"; called from the calling thread or, serialised, from workers.
    std::function<void(const char*, uint64_t, uint64_t)> progress;
    // Polled between views and stages; when it turns true the re-cut stops with "re-cut cancelled".
    const std::atomic<bool>* cancel = nullptr;
};

struct RecutReport {
    size_t views = 0;
    size_t proxy_triangles = 0;  // after clipping, before BSP splitting
    double seconds_proxy = 0, seconds_keyviews = 0, seconds_pack = 0, seconds_encode = 0;
    // An asset baked with --depth-from-views: its depth planes are refined again, as the bake did.
    double seconds_depth = 0;
    uint64_t depth_texels_moved = 0;
    double seconds_total = 0;
};

// The line that says what the depth pass of a re-cut did ("depth planes refined ... N texels took a
// new depth"), for `ibvr-bake recut` and the viewer; empty when the pass did not run.
std::string recutDepthSummary(const RecutReport& report);

// Why `reader`'s asset cannot be re-cut ("" when it can): no ray slices, or no outer proxy (baked
// before editable assets stored it).
std::string recutUnavailableReason(const formats::AssetReader& reader);

// Re-cuts an open asset into `out` (ready for writeAsset / encodeAsset). `name` (the asset's file)
// prefixes messages. The depth planes of an asset baked with --depth-from-views come out as
// composed, not refined: recutAssetBytes and recutAssetFile also run that pass, as the bake does.
formats::Status recutAsset(const formats::AssetReader& reader, const std::string& name, const RecutParams& params,
                           formats::AssetData* out, RecutReport* report);
// Re-cuts an open asset into the bytes of the asset (the depth pass included) that a viewer hands to
// ibvr_asset_open_memory.
formats::Status recutAssetEncoded(const formats::AssetReader& reader, const std::string& name,
                                  const RecutParams& params, std::vector<uint8_t>* out, RecutReport* report);
// Same from asset bytes to asset bytes. `name` is used in messages.
formats::Status recutAssetBytes(const uint8_t* data, size_t size, const std::string& name, const RecutParams& params,
                                std::vector<uint8_t>* out, RecutReport* report);
// File to file; the output is written atomically (nothing half-written on failure or cancel).
formats::Status recutAssetFile(const std::string& in_path, const std::string& out_path, const RecutParams& params,
                               RecutReport* report);

}  // namespace ibvr::baker
