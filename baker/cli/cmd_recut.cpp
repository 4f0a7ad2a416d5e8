// baker/cli/cmd_recut.cpp: `ibvr-bake recut ASSET.olf [--clip A,B,C,D ...] -o OUT.olf`: new clip
// planes for an asset baked with --editable, without the volume (recut.h). The planes replace the
// asset's; none gives the unclipped asset. Same bytes as `bake --editable --clip ...` (or, with
// --strip-slices, as `bake --clip ...`) with the same parameters.
#include "command.h"
#include "common_options.h"

#include <ibvr/baker/recut.h>

#include <sys/stat.h>
#include <cstdio>
#include <memory>

namespace ibvr::cli {
namespace {

struct RecutOptions {
    std::string asset, out;
    std::vector<std::string> clips;
    bool strip = false, no_depth = false;
    int level = 0;
    unsigned threads = 0;
};

int runRecut(const RecutOptions& o) {
    baker::RecutParams p;
    if (formats::Status s = parseClips(o.clips, &p.clip); !s.ok()) return fail(s);
    if (o.level != 0 && (o.level < 1 || o.level > 22)) return fail("--level: must be in 1..22");
    p.zstd_level = o.level;
    p.keep_ray_slices = !o.strip;
    p.content_depth = !o.no_depth;
    p.threads = o.threads;
    StageProgress bar;
    p.progress = bar.callback();
    baker::RecutReport r;
    formats::Status s = baker::recutAssetFile(o.asset, o.out, p, &r);
    bar.finish();
    if (!s.ok()) return fail(s);
    struct stat st {};
    const double mb = ::stat(o.out.c_str(), &st) == 0 ? double(st.st_size) / 1e6 : 0;
    std::fprintf(stderr,
                 "recut: %zu views, %zu clip planes, proxy %zu triangles; proxy %.2fs, keyviews %.2fs, pack %.2fs, "
                 "depth %.2fs, encode+write %.2fs, total %.2fs -> %s (%.2f MB)\n",
                 r.views, p.clip.size(), r.proxy_triangles, r.seconds_proxy, r.seconds_keyviews, r.seconds_pack,
                 r.seconds_depth, r.seconds_encode, r.seconds_total, o.out.c_str(), mb);
    if (const std::string depth = baker::recutDepthSummary(r); !depth.empty())
        std::fprintf(stderr, "  %s\n", depth.c_str());
    return 0;
}

IBVR_BAKE_COMMAND("recut", "new clip planes for an --editable asset, without the volume", 65,
                  [](CLI::App& sub) -> std::function<int()> {
                      auto o = std::make_shared<RecutOptions>();
                      sub.add_option("ASSET", o->asset, "asset baked with ibvr-bake bake --editable")->required();
                      addClipOption(sub, &o->clips);
                      sub.add_flag("--strip-slices", o->strip,
                                   "write a display-only asset (no ray slices; as bake without --editable)");
                      sub.add_flag("--no-depth", o->no_depth,
                                   "key views without depth planes (as bake --no-depth; the same bytes with it)");
                      sub.add_option("--level", o->level,
                                     "zstd level 1..22 (default: the level the asset was baked with)");
                      sub.add_option("--threads", o->threads, "worker threads (0: all cores; never changes the bytes)");
                      addOutputOption(sub, &o->out, "output asset (.olf, written atomically)");
                      sub.footer("The planes replace the asset's clip planes; without --clip the result is unclipped.");
                      return [o] { return runRecut(*o); };
                  });

}  // namespace
}  // namespace ibvr::cli
