// baker/cli/cmd_merge.cpp: `ibvr-bake merge PART... -o ASSET.olf`: the asset from the N parts of a
// sharded bake (`bake --shard K/N`), given in any order (part.h). The bytes are those of the
// one-process bake with the same options. Parts from different bakes or options, a missing or
// duplicated shard and damaged parts are refused with one line naming the part and the field; the
// asset is written atomically and only once the merged bytes have been read back and checked.
#include "command.h"
#include "common_options.h"

#include <ibvr/baker/part.h>
#include <ibvr/formats/file_write.h>

#include <cstdio>
#include <memory>
#include <string>
#include <vector>

namespace ibvr::cli {
namespace {

struct MergeOptions {
    std::vector<std::string> parts;
    std::string out;
    unsigned threads = 0;
};

int runMerge(const MergeOptions& o) {
    const double t0 = nowSeconds();
    std::vector<baker::BakePart> parts(o.parts.size());
    {
        ProgressBar bar("read", o.parts.size());
        for (size_t i = 0; i < o.parts.size(); ++i) {
            if (formats::Status s = baker::readPart(o.parts[i], &parts[i]); !s.ok()) return fail(s);
            bar.update(i + 1);
        }
        bar.finish();
    }
    std::vector<uint8_t> bytes;
    baker::MergeReport report;
    {
        // A bake with --depth-from-views: the merge refines the depth planes from every part's views.
        StageProgress bar;
        baker::MergeOptions mo;
        mo.threads = o.threads;
        mo.progress = [cb = bar.callback()](uint64_t d, uint64_t n) { cb("depth", d, n); };
        const formats::Status s = baker::mergeParts(parts, o.parts, &bytes, {}, baker::MergeViews::Owner, &report, mo);
        bar.finish();
        if (!s.ok()) return fail(s);
    }
    if (formats::Status s = formats::writeFileAtomic(o.out, bytes.data(), bytes.size()); !s.ok()) return fail(s);
    std::fprintf(stderr, "merge: %zu parts of %u shards -> %s (%.2f MB, %.2f s)\n", parts.size(),
                 parts.empty() ? 0u : parts[0].shard.count, o.out.c_str(), double(bytes.size()) / 1e6,
                 nowSeconds() - t0);
    if (report.depth_from_views)
        std::fprintf(stderr, "  --depth-from-views: %llu texels took a new depth (%.2f s)\n",
                     (unsigned long long)report.depth_texels_moved, report.seconds_depth);
    return 0;
}

IBVR_BAKE_COMMAND("merge", "the asset from all parts of a sharded bake (bake --shard K/N), in any order", 61,
                  [](CLI::App& sub) -> std::function<int()> {
                      auto o = std::make_shared<MergeOptions>();
                      sub.add_option("PART", o->parts, "the parts (bake --shard K/N -o PART), any order")->required();
                      addOutputOption(sub, &o->out, "output asset (.olf)");
                      sub.add_option("--threads", o->threads,
                                     "worker threads for --depth-from-views bakes (0: all cores; never changes the "
                                     "bytes)");
                      return [o] { return runMerge(*o); };
                  });

}  // namespace
}  // namespace ibvr::cli
