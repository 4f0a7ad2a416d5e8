// baker/cli/cmd_keyviews.cpp: `ibvr-bake keyviews SLICEDIR --proxy PROXY.ply -o DIR`: key views
// interpolated from the ray slices at the proxy's depth (keyviews.h), DIR/view_NNNN.png + views.json.
#include "command.h"
#include "common_options.h"

#include <ibvr/baker/bake.h>
#include <ibvr/baker/keyviews.h>

#include <sys/stat.h>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <memory>

namespace ibvr::cli {
namespace {

struct KeyViewOptions {
    std::string slices, proxy, out;
    unsigned threads = 0;
    bool no_depth = false;
};

int runKeyViews(const KeyViewOptions& o) {
    const double t0 = nowSeconds();
    baker::Mesh proxy;
    if (formats::Status s = baker::loadProxyFile(o.proxy, &proxy); !s.ok()) return fail(s);
    if (::mkdir(o.out.c_str(), 0755) != 0 && errno != EEXIST)
        return fail(o.out + ": cannot create the output directory: " + std::strerror(errno));
    ProgressBar bar("keyviews", 1);
    baker::KeyViewStageStats stats;
    baker::KeyViewParams params;
    params.content_depth = !o.no_depth;
    formats::Status s = baker::buildKeyViewDir(
        o.slices, proxy, o.out, o.threads, params,
        [&](uint64_t d, uint64_t n) {
            (void)n;
            bar.update(d);
        },
        &stats);
    bar.finish();
    if (!s.ok()) return fail(s);
    std::fprintf(stderr,
                 "keyviews: %u views from %llu slices in %.2fs (thread-seconds: read+decode %.2f, raster+compose %.2f, "
                 "encode+write %.2f) -> %s\n",
                 stats.views, (unsigned long long)stats.slices_read, nowSeconds() - t0, stats.seconds_read,
                 stats.seconds_compose, stats.seconds_write, o.out.c_str());
    return 0;
}

IBVR_BAKE_COMMAND(
    "keyviews", "interpolate key views from a ray-slice set at the proxy's depth", 40,
    [](CLI::App& sub) -> std::function<int()> {
        auto o = std::make_shared<KeyViewOptions>();
        sub.add_option("SLICEDIR", o->slices, "ray-slice set directory (views.json + PNGs)")->required();
        sub.add_option("--proxy", o->proxy, "proxy mesh (PLY, OBJ or OFF; closed and manifold)")->required();
        sub.add_option("--threads", o->threads, "worker threads (0: all cores)");
        sub.add_flag("--no-depth", o->no_depth,
                     "do not compute the content depth (view_NNNN_depth.png) from the front slices: "
                     "reads only the fronts clip caps need, about 2.5x faster with front slices, but "
                     "the asset gets no depth planes (no depth-corrected lookups; not what bake makes)");
        addOutputOption(sub, &o->out, "output directory (created if missing)");
        return [o] { return runKeyViews(*o); };
    });

}  // namespace
}  // namespace ibvr::cli
