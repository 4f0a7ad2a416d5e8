// baker/cli/cmd_demo_volume.cpp: `ibvr-bake demo-volume` writes the project's own demo volume, the
// 3-D modified Shepp-Logan head phantom (baker/include/ibvr/baker/demo_volume.h), as a NRRD that
// every reader in the project and the peers (teem, VTK) place identically.
//   ibvr-bake demo-volume [--size N] [--raw] -o OUT.nrrd
// Render it with the built-in transfer function: `--tf demo`.
#include "command.h"
#include "common_options.h"

#include <ibvr/baker/demo_volume.h>
#include <ibvr/baker/nrrd_write.h>

#include <cstdio>
#include <memory>
#include <string>

namespace ibvr::cli {
namespace {

using formats::Status;

struct DemoOptions {
    int size = 128;
    bool raw = false;
    std::string out;
};

int runDemo(const DemoOptions& o) {
    const double t0 = nowSeconds();
    std::unique_ptr<baker::Volume> volume;
    if (Status s = baker::makeDemoVolume(o.size, &volume); !s.ok()) return fail(s);
    baker::NrrdWriteOptions w;
    w.gzip = !o.raw;
    w.comment = "ibvr-bake demo-volume: 3-D modified Shepp-Logan head phantom, box [-100,100]^3 mm; try --tf demo";
    if (Status s = baker::writeNrrd(o.out, *volume, w); !s.ok()) return fail(s);
    const baker::VolumeInfo& info = volume->info();
    std::fprintf(stderr,
                 "demo-volume: wrote %s: %lldx%lldx%lld uint8, spacing %.4g mm, box [%.4g, %.4g]^3 mm, values %g..%g, "
                 "%.2f s (render it with --tf demo)\n",
                 o.out.c_str(), (long long)info.dims[0], (long long)info.dims[1], (long long)info.dims[2],
                 info.spacing[0], info.origin[0], info.boxMax()[0], info.value_min, info.value_max, nowSeconds() - t0);
    return 0;
}

IBVR_BAKE_COMMAND("demo-volume", "write the built-in demo volume (3-D Shepp-Logan head phantom) as NRRD", 90,
                  [](CLI::App& sub) {
                      auto o = std::make_shared<DemoOptions>();
                      sub.add_option("--size", o->size, "samples per axis (16..1024)")->capture_default_str();
                      sub.add_flag("--raw", o->raw, "raw encoding instead of gzip");
                      addOutputOption(sub, &o->out, "output .nrrd file (written atomically)");
                      return [o] { return runDemo(*o); };
                  });

}  // namespace
}  // namespace ibvr::cli
