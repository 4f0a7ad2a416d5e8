// baker/cli/cmd_proxy.cpp: `ibvr-bake proxy VOLUME --tf TF [--iso auto|VALUE] [--faces N] [--clip ...]
// [--sphere] -o PROXY.ply`: the closed, manifold, outward proxy surface (proxy.h) as binary PLY.
#include "command.h"
#include "common_options.h"

#include <ibvr/baker/bake.h>
#include <ibvr/baker/mesh_io.h>
#include <ibvr/baker/proxy.h>

#include <cmath>
#include <cstdio>
#include <memory>

namespace ibvr::cli {
namespace {

struct ProxyOptions {
    std::string volume, tf, out;
    baker::VolumeSelection select;
    ProxyShapeOptions shape;
    bool sphere = false;
};

int runProxy(const ProxyOptions& o) {
    const double t0 = nowSeconds();
    std::unique_ptr<baker::Volume> volume;
    if (formats::Status s = baker::loadVolume(o.volume, &volume, {}, nullptr, o.select); !s.ok()) return fail(s);
    baker::TransferFunction tf;
    if (formats::Status s = baker::loadTransferFunction(o.tf, volume->info(), &tf); !s.ok()) return fail(s);
    baker::ProxyParams params;
    if (formats::Status s = toProxyParams(o.shape, &params); !s.ok()) return fail(s);
    ProgressBar bar("proxy", 4);
    params.progress = [&](const char* stage, uint64_t, uint64_t) {
        const std::string st = stage;
        bar.update(st == "mc" ? 1 : st == "wrap" ? 2 : st == "simplify" ? 3 : 4);
    };
    baker::Mesh mesh;
    baker::ProxyReport report;
    formats::Status s = o.sphere ? baker::buildSphereProxy(*volume, tf, params, &mesh, &report)
                                 : baker::buildIsoProxy(*volume, tf, params, &mesh, &report);
    bar.finish();
    if (!s.ok()) return fail(s);
    mesh.metadata = baker::proxyMetadata(o.sphere ? "sphere" : "iso", volume->info(), tf, params, report);
    if (formats::Status w = baker::writePly(o.out, mesh); !w.ok()) return fail(w.message);
    std::fprintf(
        stderr,
        "proxy: %zu triangles, %zu vertices, iso %g, alpha %g, offset %g, %llu visible voxels (%llu boundary checked, "
        "all inside), %d wrap attempt(s); mc %.2fs wrap %.2fs simplify %.2fs check %.2fs, total %.2fs -> %s\n",
        mesh.triangles.size(), mesh.positions.size(), report.iso, report.alpha, report.offset,
        (unsigned long long)report.visible_voxels, (unsigned long long)report.checked_voxels, report.attempts,
        report.seconds_mc, report.seconds_wrap, report.seconds_simplify, report.seconds_check, nowSeconds() - t0,
        o.out.c_str());
    return 0;
}

IBVR_BAKE_COMMAND(
    "proxy", "build the proxy surface (closed, manifold, outward PLY) from a volume and TF", 30,
    [](CLI::App& sub) -> std::function<int()> {
        auto o = std::make_shared<ProxyOptions>();
        addVolumeOptions(sub, &o->volume, &o->select, true);
        sub.add_option("--tf", o->tf, "transfer function: preset JSON file or built-in name")->required();
        addProxyShapeOptions(sub, &o->shape);
        sub.add_flag("--sphere", o->sphere,
                     "bounding sphere of the visible voxels, cut to their bounding box, instead of the isosurface");
        addOutputOption(sub, &o->out, "output PLY (binary, written atomically)");
        return [o] { return runProxy(*o); };
    });

}  // namespace
}  // namespace ibvr::cli
