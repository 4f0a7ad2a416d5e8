// ibvr/baker/bake.h: the one-command bake: volume -> proxy -> ray slices -> key views -> asset, in
// one process, calling the stages' own components (proxy.h, raycast.h, slice_writer.h, keyviews.h,
// pack.h) in order.
//
// Staged and one-shot agree byte for byte: `bake --keep-slices DIR` then `proxy`, `keyviews`, `pack`
// gives the same asset as `bake` with the same parameters. The one-shot path therefore quantises in
// memory exactly as the staged path's files do (8-bit straight-alpha PNG slices and key views, doubles
// in the proxy PLY, cameras through JSON) and both build the metadata with the same functions from the
// same facts. Nothing depends on thread order or on the clock.
#pragma once

#include <ibvr/baker/pack.h>
#include <ibvr/baker/part.h>
#include <ibvr/baker/proxy.h>
#include <ibvr/baker/raycast.h>
#include <ibvr/baker/volume.h>

#include <functional>
#include <string>
#include <vector>

namespace ibvr::baker {

inline constexpr uint32_t kMaxSupersample = 4;

struct BakeParams {
    std::string volume_path;
    VolumeSelection volume_select;  // --array / --level
    std::string tf_spec;            // empty: chosen from the data (defaultTransferFunction)
    std::string views_spec = "sphere:800";
    double fov_deg = 30.0;
    uint32_t width = 256, height = 256;
    int slices = 20;
    // Rays per key-view pixel along each axis: the slices and key views are rendered at supersample
    // times width and height and each key view (and its depth plane) is brought down to width x
    // height (`downsample`) before it is stored, so the asset holds the same number of texels.
    // 1..kMaxSupersample; not with `editable` (the stored slices would have to be rendered size).
    uint32_t supersample = 1;
    // How a supersampled key view comes down to width x height (supersample >= 2). Box: the mean
    // of each supersample^2 block (unsigned texels). Fit: the texels whose bilinear interpolation
    // is closest, in least squares, to the supersampled image (baker/src/bake/key_downsample.h, signed texels,
    // formats::KeyViewImage::signed_texels): what the runtime's bilinear lookups between texels
    // then show is the supersampled image at their sub-pixel phase, not a blur of it.
    enum class Downsample { Box, Fit };
    Downsample downsample = Downsample::Box;
    // With downsample Fit: each key view fitted also to renders from kFitAroundCameras cameras
    // around its own, through its depth plane (baker/src/bake/key_fit_around.h), for the cameras
    // between key views the light field serves. Needs content_depth; not with proxy clip planes.
    bool fit_around = false;
    // With downsample Fit: each key view fitted also, at its texel centres, to the key camera's
    // point-sampled render at width x height (the key view a bake without supersampling would
    // store; baker/src/bake/key_fit_around.h), so that cameras close to a key camera, which look its
    // view up near its texel centres, see what a point-sampled key view shows them. 1 / supersample^2
    // more rays.
    bool fit_centres = false;
    double step = 0.0;                  // <= 0: the ray caster's default
    ShadingParams shading;              // --shade: each key view lit by its own camera's headlight
    std::string proxy_spec = "sphere";  // "sphere", "iso" or a mesh file (docs/cli.md: why sphere)
    ProxyParams proxy;                  // iso, faces, clip (clip also applies to sphere / file)
    std::string keep_slices_dir;        // non-empty: also write the slices there (a slice set)
    // With keep_slices_dir: keep each view whose slices there check out against their progress
    // record (slice_writer.h) and read them back instead of rendering; render the others.
    bool resume = false;
    // Called with each path before the bake writes the file or creates the directory there (the
    // CLI registers it for clean-up).
    std::function<void(const std::string&)> before_write;
    bool editable = false;      // store the slices in the asset (recut.h)
    bool content_depth = true;  // depth planes beside the key views (keyviews.h; --no-depth: none)
    // The depth planes refined by the neighbouring key views once all are composed
    // (baker/src/bake/depth_from_views.h): by bakeAsset before it writes, or for a shard or a job
    // that balances its views at run time, by the merge (mergeParts), from the same stored views, so
    // the bytes are the same. An editable asset records it, and recut refines its recomposed views
    // the same way (recut.h).
    bool depth_from_views = false;
    unsigned threads = 0;
    // Which views this process renders (part.h); {0, 1}: all, i.e. the whole asset (bakeAsset).
    ShardSpec shard;
    // A job of several processes builds the proxy once (baker/cli/mpi_bake.cpp). With share_proxy set,
    // this process builds it and hands over the outcome, the proxy's PLY bytes and the editable
    // metadata (also on failure, so that no process waits for ever). With fetch_proxy set, it builds
    // none: between views it asks (wait false: answer at once, *ready false while it is not there
    // yet) and meanwhile renders its views' slices, which do not need the proxy. Not with
    // keep_slices_dir.
    std::function<void(const Status&, const std::string& ply, const std::string& editable_metadata)> share_proxy;
    std::function<Status(bool wait, std::string* ply, std::string* editable_metadata, bool* ready)> fetch_proxy;
    // With next_view set (a job that balances its views at run time, baker/cli/mpi_bake.cpp), this
    // process renders the views it hands out, in that order, until it returns false, instead of the
    // views `shard` owns; the part holds the views it rendered, and the visibility bits of all
    // views on shard 0 (none on the others). Merge such parts with MergeViews::AnyShard.
    std::function<bool(size_t views, size_t* view)> next_view;
    PackParams pack;
    // (stage, done, total) for "slices", "proxy", "keyviews", "bsp", "visibility", "write" ("encode"
    // instead of "write" for a part).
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
    // With pack.colour_step kColourStepAuto: how many key views took each step (index: the step; a
    // part counts its own views).
    std::vector<uint64_t> colour_steps;
    // With auto: each view's step, 0 for views not composed here (a job that balances its views
    // renders some twice; mpi_bake.cpp counts each view once from these).
    std::vector<uint8_t> colour_step_of_view;
    // With depth_from_views: the texels that took a new depth (bakeAsset; a part's merge counts them).
    uint64_t depth_texels_moved = 0;
};

// The preset bake uses without --tf: "ct-bone" for data whose range looks like CT Hounsfield units
// or 12-bit CT (value_max > 1000 or value_min < -500), else "generic" (range-relative).
std::string defaultTransferFunction(const VolumeInfo& info);

Status bakeAsset(const std::string& out_path, const BakeParams& params, BakeReport* report);

// The part of the bake that params.shard owns (part.h): every stage the asset needs, with only the
// shard's own views rendered, composed and compressed. Not with keep_slices_dir or resume.
Status bakePart(const BakeParams& params, BakePart* part, BakeReport* report);

}  // namespace ibvr::baker
