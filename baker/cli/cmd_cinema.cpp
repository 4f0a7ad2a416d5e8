// baker/cli/cmd_cinema.cpp: `ibvr-bake cinema ASSET.olf -o DIR.cdb`: the asset's key views as a
// Cinema Spec D database (ibvr/baker/cinema.h: data.csv with phi, theta, the camera and FILE, one
// RGBA PNG per key view). The directory appears whole or not at all.
#include "command.h"
#include "common_options.h"
#include "interrupt.h"

#include <ibvr/baker/cinema.h>

#include <cstdio>
#include <memory>
#include <string>

namespace ibvr::cli {
namespace {

struct CinemaOptions {
    std::string asset, out;
    unsigned threads = 0;
};

int runCinema(const CinemaOptions& o) {
    const double t0 = nowSeconds();
    if (o.threads > 4096) return fail("--threads: at most 4096");
    OutputCleanup cleanup;
    baker::CinemaParams p;
    p.threads = o.threads;
    p.before_write = [&cleanup](const std::string& path) { cleanup.addFile(path); };
    std::unique_ptr<ProgressBar> views;
    p.progress = [&](uint64_t done, uint64_t total) {
        if (!views) views = std::make_unique<ProgressBar>("cinema", total);
        views->update(done);
    };
    baker::CinemaReport report;
    const formats::Status s = baker::writeCinemaDatabase(o.asset, o.out, p, &report);
    if (views) views->finish();
    if (!s.ok()) return fail(s);
    cleanup.keep();
    std::fprintf(stderr, "cinema: %u key views -> %s (data.csv + %.2f MB of PNG, %.2f s)\n", report.views,
                 o.out.c_str(), double(report.image_bytes) / 1e6, nowSeconds() - t0);
    return 0;
}

IBVR_BAKE_COMMAND("cinema", "an asset's key views as a Cinema Spec D database (data.csv + PNGs)", 72,
                  [](CLI::App& sub) -> std::function<int()> {
                      auto o = std::make_shared<CinemaOptions>();
                      sub.add_option("ASSET", o->asset, "the .olf asset")->required();
                      sub.add_option("--threads", o->threads, "worker threads for the PNGs (default: all cores)");
                      addOutputOption(sub, &o->out, "output database directory (DIR.cdb); replaced if it is one");
                      return [o] { return runCinema(*o); };
                  });

}  // namespace
}  // namespace ibvr::cli
