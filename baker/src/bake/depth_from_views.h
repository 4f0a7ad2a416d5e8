// baker/src/bake/depth_from_views.h: the key views' depth planes refined by what their neighbours
// show (bake --depth-from-views). Internal to the baker (bake.cpp, part.cpp, recut.cpp;
// tests/baker/test_bake.cpp).
//
// A key view's depth plane holds, per texel, the depth of the median of its ray's opacity. The
// runtime finds each key view's texel for a novel ray through that plane, so where the planes of
// neighbouring views put the same content at different depths (layered translucent tissue, where
// the median moves between views), the blend of the views misregisters it. This pass chooses, per
// texel, the depth at which the neighbouring key views agree best with the texel's colour: the
// plane-sweep test of multi-view stereo, over a small window, among depths a few depth-code steps
// around the median, and keeps the median unless a candidate matches clearly better.
// Measured in docs/benchmarks.md ("Depth planes from the neighbouring views").
#pragma once

#include <ibvr/formats/asset.h>
#include <ibvr/formats/asset_reader.h>
#include <ibvr/formats/asset_writer.h>
#include <ibvr/formats/status.h>

#include <atomic>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

namespace ibvr::baker {

struct DepthFromViewsParams {
    uint32_t neighbours = 4;  // the key views nearest in view direction that each texel is matched in
    uint32_t reach = 12;      // candidates: the depth moved by up to this many of its view's code steps
    uint32_t window = 1;      // the match summed over the (2 window + 1)^2 texels around each texel
    double accept = 0.9;      // a candidate replaces the depth when its mismatch is below accept x the depth's
    double min_alpha = 0.05;  // fainter texels keep their depth
    unsigned threads = 0;     // 0: all cores; never changes the result
    std::function<void(uint64_t done, uint64_t total)> progress;  // views done
    // Polled before each view; once it turns true the views left keep their depths (a caller that
    // cancels throws the result away: recut).
    const std::atomic<bool>* cancel = nullptr;
};

// Refines the depth of every key view that has one, in place (views[i] seen by cameras[i], as an
// asset holds them: cropped, signed or not). Each view is matched against the other views' colours
// as they were on entry, so the result does not depend on the order or the thread count. Returns
// how many texels took a new depth; `moved_per_view`, when given, gets the count of each view.
uint64_t refineDepthFromViews(const std::vector<formats::Camera>& cameras, std::vector<formats::KeyViewImage>* views,
                              const DepthFromViewsParams& params, std::vector<uint64_t>* moved_per_view = nullptr);

// The last step of every bake whose metadata asks for it (source.keyviews.depth_from_views): the sections
// of the whole asset (file order, as compressAssetSections or a merge makes them) laid out and read
// back under `limits`, every key view decoded as a reader sees it (colours rounded, depths in their
// 8-bit codes), refined, and each view that changed compressed again at zstd `level`. The
// one-process bake, the merge of a sharded bake and an MPI job all finish this way, from the same
// stored views, so the asset's bytes do not depend on how the bake was spread. Without the
// metadata field it changes nothing (*applied false). `name` names the asset in messages.
struct DepthFromViewsOutcome {
    bool applied = false;
    uint64_t texels_moved = 0;
    double seconds = 0;
};
formats::Status finishDepthFromViews(std::vector<formats::CompressedSection>* sections, int level,
                                     const formats::AssetLimits& limits, const std::string& name,
                                     const DepthFromViewsParams& params, DepthFromViewsOutcome* outcome);

}  // namespace ibvr::baker
