// ibvr/baker/part.h: a bake spread over processes or machines. Views are independent, so shard K of
// N renders, composes and compresses the key views v with v % N == K (interleaved, so every shard
// gets views from every direction and the shards take about the same time); every shard also builds
// the proxy, the BSP and the metadata (deterministic, so all agree), and the visibility bits of its
// own views. The shard writes that as a PART; `mergeParts` lays out the asset from the N parts,
// given in any order: the same sections, hence exactly the bytes of the one-process bake with the
// same options (the zstd frames do not depend on which process made them).
//
// The part file (version 1, little-endian; written atomically):
//   "IBVRPART"  u32 version  u32 shard  u32 shards  u32 section_count  u64 header_size
//   header: JSON text (the bake's fingerprint: every option and input fact the bytes depend on,
//           and the zstd level)
//   section_count x { u32 type  u32 index  u32 flags  u32 0  u64 decoded_size  u64 frame_size  frame }
//   u64 xxh64 of every byte before it
// Sections: the shared ones (metadata, cameras, proxy, bsp), the shard's visibility (its views' bits
// only) and the key-view and ray-slice sections of its views, as formats/asset_writer.h compresses them.
//
// A job that balances its views at run time (mpirun, BakeParams::next_view) makes parts that hold
// whichever views their process rendered, the shared sections and the visibility on shard 0 only;
// those merge with MergeViews::AnyShard.
//
// Merging is safe for untrusted parts: every size is checked against the part's bytes and the
// asset limits, and parts from different bakes or options, a missing or duplicated shard, a view
// in the wrong part or a damaged frame are refused with one line naming the part and the field.
// The merged bytes are opened and every key view decoded (AssetReader) before anything is written.
#pragma once

#include <ibvr/formats/asset.h>
#include <ibvr/formats/asset_writer.h>
#include <ibvr/formats/status.h>

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

namespace ibvr::baker {

using formats::Status;

struct ShardSpec {
    uint32_t index = 0, count = 1;  // shard `index` of `count`
    bool owns(size_t view) const { return view % count == index; }
};

// "K/N" with 0 <= K < N <= 65536.
Status parseShardSpec(const std::string& text, ShardSpec* out);

struct BakePart {
    ShardSpec shard;
    std::string header;  // JSON: the bake's fingerprint ("zstd_level" among its fields)
    std::vector<formats::CompressedSection> sections;
};

Status encodePart(const BakePart& part, std::vector<uint8_t>* out);
// `name` appears in messages ("<name>: <field>: <problem>").
Status decodePart(const uint8_t* data, size_t size, const std::string& name, BakePart* out);
Status writePart(const std::string& path, const BakePart& part);
Status readPart(const std::string& path, BakePart* out);

// The asset from all N parts of one bake (any order); `names[i]` names parts[i] in messages. The
// decoded sizes the parts declare are capped by `limits` (max_section_bytes) before anything is
// allocated for them, and the merged asset is read back under the same limits.
// Which part may hold which view: Owner, the view's shard (v % N == K; part files, `merge`);
// AnyShard, any part, a view given by several parts must have the same bytes in each (a job that
// balanced its views at run time, BakeParams::next_view).
// A bake with depth_from_views (bake.h) leaves its parts' depth planes as composed; the merge
// refines them from all the views (as the one-process bake does before it writes, so the bytes are
// the same), on `threads` cores (0: all), calling `progress` per view, and says so in *report.
enum class MergeViews { Owner, AnyShard };
struct MergeReport {
    bool depth_from_views = false;  // the metadata asked for it and the merge refined the depth planes
    uint64_t depth_texels_moved = 0;
    double seconds_depth = 0;
};
struct MergeOptions {
    unsigned threads = 0;
    std::function<void(uint64_t done, uint64_t total)> progress;
};
Status mergeParts(const std::vector<BakePart>& parts, const std::vector<std::string>& names,
                  std::vector<uint8_t>* asset, const formats::AssetLimits& limits = {},
                  MergeViews views = MergeViews::Owner, MergeReport* report = nullptr,
                  const MergeOptions& options = {});

}  // namespace ibvr::baker
