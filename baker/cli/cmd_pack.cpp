// baker/cli/cmd_pack.cpp: `ibvr-bake pack KEYVIEWDIR --proxy PROXY.ply -o ASSET.olf`: BSP, per-vertex
// visibility and the cropped premultiplied key views into one .olf (bake.h, formats/SPEC.md).
#include "command.h"
#include "common_options.h"

#include <ibvr/baker/bake.h>
#include <ibvr/formats/asset_writer.h>

#include <sys/stat.h>
#include <cstdio>
#include <memory>

namespace ibvr::cli {
namespace {

struct PackCommandOptions {
    std::string dir, proxy, out;
    unsigned threads = 0;
    PackOptions pack;
};

int runPack(const PackCommandOptions& o) {
    const double t0 = nowSeconds();
    if (const std::string e = checkPackOptions(o.pack); !e.empty()) return fail(e);
    if (o.pack.colour_step == baker::kColourStepAuto)
        return fail(
            "--quantize: auto only with bake --supersample 2 or more (it weighs each key view against the "
            "finer render it was brought down from)");
    baker::PackInput input;
    if (formats::Status s = baker::loadProxyFile(o.proxy, &input.proxy); !s.ok()) return fail(s);
    {
        ProgressBar bar("read", 1);
        formats::Status s =
            baker::readKeyViewDir(o.dir, o.threads, &input, [&](uint64_t d, uint64_t) { bar.update(d); });
        bar.finish();
        if (!s.ok()) return fail(s);
    }
    const double t1 = nowSeconds();
    baker::PackParams params;
    params.threads = o.threads;
    params.zstd_level = o.pack.level;
    params.depth_scale = o.pack.depth_scale;
    params.colour_step = o.pack.colour_step;
    StageProgress bar;
    params.progress = bar.callback();
    formats::AssetData asset;
    baker::PackStats stats;
    if (formats::Status s = baker::packAsset(input, params, &asset, &stats); !s.ok()) return fail(s);
    bar.finish();
    const double t2 = nowSeconds();
    if (formats::Status s = formats::writeAsset(o.out, asset, o.pack.level); !s.ok()) return fail(s);
    struct stat st {};
    const double mb = ::stat(o.out.c_str(), &st) == 0 ? double(st.st_size) / 1e6 : 0;
    std::fprintf(stderr,
                 "pack: %zu views, %zu triangles (%zu BSP nodes, %zu splits), %zu vertices; read %.2fs, bsp %.2fs, "
                 "visibility %.2fs, encode+write %.2fs -> %s (%.2f MB)\n",
                 asset.cameras.size(), stats.triangles, stats.bsp_nodes, stats.bsp_splits, stats.vertices, t1 - t0,
                 stats.seconds_bsp, stats.seconds_visibility, nowSeconds() - t2, o.out.c_str(), mb);
    return 0;
}

IBVR_BAKE_COMMAND("pack", "pack key views + proxy (BSP, visibility) into an .olf asset", 50,
                  [](CLI::App& sub) -> std::function<int()> {
                      auto o = std::make_shared<PackCommandOptions>();
                      sub.add_option("KEYVIEWDIR", o->dir, "key view directory (from ibvr-bake keyviews)")->required();
                      sub.add_option("--proxy", o->proxy, "the proxy the key views were made with")->required();
                      sub.add_option("--threads", o->threads, "worker threads (0: all cores; never changes the bytes)");
                      addPackOptions(sub, &o->pack);
                      addOutputOption(sub, &o->out, "output asset (.olf, written atomically)");
                      return [o] { return runPack(*o); };
                  });

}  // namespace
}  // namespace ibvr::cli
