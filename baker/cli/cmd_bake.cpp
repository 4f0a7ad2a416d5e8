// baker/cli/cmd_bake.cpp: `ibvr-bake bake VOLUME [--tf TF] [--views SPEC] [--slices N] [--size WxH]
// [--proxy iso|sphere|FILE] [--clip ...] [--shard K/N] -o ASSET.olf|PART`: every stage in one process
// (bake.h), or with --shard the part of shard K of N (part.h), slices
// kept in memory unless --keep-slices. Defaults (see --help) are what the quality targets were met with.
// The asset is written atomically at the end: a failed or interrupted bake leaves the previous file
// (or none). Kept slices this run wrote are removed on failure too, unless --resume, which keeps
// every complete view for the next --resume run (slice_progress.h).
#include "command.h"
#include "common_options.h"
#include "interrupt.h"
#include "mpi_bake.h"

#include <ibvr/baker/bake.h>
#include <ibvr/formats/file_write.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>

namespace ibvr::cli {
namespace {

struct BakeOptions {
    std::string volume, tf, views = "sphere:800", size = "256x256", proxy = "sphere", keep, out, shard;
    double fov = 30, step = 0;
    int slices = 20;
    unsigned supersample = 1;
    std::string downsample = "box";
    baker::VolumeSelection select;
    ShadingOptions shading;
    PackOptions pack;
    ProxyShapeOptions shape;
    unsigned threads = 0;
    bool editable = false, resume = false, no_depth = false, depth_from_views = false, fit_around = false,
         fit_centres = false;
    // --fitted, and which of the options it sets were given (those keep their value).
    bool fitted = false, supersample_given = false, downsample_given = false, quantize_given = false;
};

// --fitted: the fitted bake of docs/cli.md in one flag, as --supersample 2 --downsample fit --quantize
// auto --depth-from-views --fit-centres; an option of those given as well keeps its value, and the
// parts a given option rules out are left off (--downsample box: no fit of the centres; --no-depth:
// no depth pass). Empty, or the message for the user.
std::string applyFitted(BakeOptions* o) {
    if (!o->fitted) return "";
    if (o->editable)
        return "--fitted: not with --editable (the fitted bake renders finer than the key views, and an editable "
               "asset stores its slices at their size)";
    if (!o->supersample_given) o->supersample = 2;
    if (!o->downsample_given) o->downsample = "fit";
    if (!o->quantize_given && o->supersample >= 2) o->pack.colour_step = baker::kColourStepAuto;
    if (!o->no_depth) o->depth_from_views = true;
    if (o->downsample == "fit") o->fit_centres = true;
    return "";
}

int runBake(const BakeOptions& o) {
    const double t0 = nowSeconds();
    baker::BakeParams p;
    p.volume_path = o.volume;
    p.volume_select = o.select;
    p.tf_spec = o.tf;
    p.views_spec = o.views;
    p.fov_deg = o.fov;
    if (formats::Status s = formats::parseSize(o.size, &p.width, &p.height); !s.ok()) return fail(s);
    p.slices = o.slices;
    p.supersample = o.supersample;
    p.downsample = o.downsample == "fit" ? baker::BakeParams::Downsample::Fit : baker::BakeParams::Downsample::Box;
    p.step = o.step;
    if (formats::Status s = toShadingParams(o.shading, &p.shading); !s.ok()) return fail(s);
    p.proxy_spec = o.proxy;
    if (formats::Status s = toProxyParams(o.shape, &p.proxy); !s.ok()) return fail(s);
    p.keep_slices_dir = o.keep;
    p.resume = o.resume;
    if (o.resume && o.keep.empty())
        return fail("--resume: needs --keep-slices DIR (the kept slices are what a bake resumes from)");
    OutputCleanup cleanup;
    if (o.resume) {
        cleanup.keep();
        setInterruptNote("complete views kept in " + o.keep + "; run the same command again to continue");
    }
    p.before_write = [&cleanup](const std::string& path) { cleanup.addFile(path); };
    // Temporaries a killed earlier run left among the kept slices (main.cpp does the same for -o).
    if (!o.keep.empty()) formats::removeStaleTemporariesUnder(o.keep);
    p.editable = o.editable;
    p.content_depth = !o.no_depth;
    p.depth_from_views = o.depth_from_views;
    p.fit_around = o.fit_around;
    p.fit_centres = o.fit_centres;
    p.threads = o.threads;
    if (const std::string e = checkPackOptions(o.pack); !e.empty()) return fail(e);
    p.pack.zstd_level = o.pack.level;
    p.pack.depth_scale = o.pack.depth_scale;
    p.pack.colour_step = o.pack.colour_step;
    if (!o.shard.empty())
        if (formats::Status s = baker::parseShardSpec(o.shard, &p.shard); !s.ok()) return fail(s);
    auto summary = [&](const baker::BakeReport& report, uint64_t asset_bytes, unsigned ranks) {
        std::fprintf(stderr, "bake: %zu views%s, tf %s, proxy %zu triangles (%zu after BSP)\n", report.views,
                     !o.shard.empty() ? (" (the part of shard " + o.shard + ")").c_str()
                     : ranks > 1      ? (" over " + std::to_string(ranks) + " MPI ranks (rank 0's stages)").c_str()
                                      : "",
                     report.tf_name.c_str(), report.proxy.final_triangles, report.pack.triangles);
        std::fprintf(stderr, "  %-13s %9s %12s\n", "stage", "seconds", "MB");
        for (const auto& st : report.stages)
            std::fprintf(stderr, "  %-13s %9.2f %12.2f\n", st.name.c_str(), st.seconds, double(st.bytes) / 1e6);
        std::fprintf(stderr, "  %-13s %9.2f %12.2f  -> %s\n", "total", nowSeconds() - t0, double(asset_bytes) / 1e6,
                     o.out.c_str());
        if (o.depth_from_views && !o.shard.empty())
            std::fprintf(stderr, "  --depth-from-views: merge refines the depth planes from all the parts' views\n");
        else if (o.depth_from_views)
            std::fprintf(stderr, "  --depth-from-views: %llu texels took a new depth\n",
                         (unsigned long long)report.depth_texels_moved);
        if (!report.colour_steps.empty()) {
            std::string steps;
            for (size_t q = 1; q < report.colour_steps.size(); ++q)
                if (report.colour_steps[q])
                    steps += (steps.empty() ? "" : ", ") + std::to_string(report.colour_steps[q]) + " at step " +
                             std::to_string(q);
            std::fprintf(stderr, "  --quantize auto: key views %s\n", steps.empty() ? "none" : steps.c_str());
        }
    };
    StageProgress bar;
    p.progress = bar.callback();
    if (o.shard.empty() && launchedByMpiLauncher()) {
        cleanup.keep();  // rank 0 writes atomically; nothing else to remove
        return bakeOverMpi(p, o.out, summary);
    }
    baker::BakeReport report;
    formats::Status s;
    if (o.shard.empty()) {
        s = baker::bakeAsset(o.out, p, &report);
    } else {
        baker::BakePart part;
        s = baker::bakePart(p, &part, &report);
        if (s.ok()) s = baker::writePart(o.out, part);
        std::error_code ec;
        if (s.ok()) report.asset_bytes = uint64_t(std::filesystem::file_size(o.out, ec));
    }
    bar.finish();
    if (!s.ok()) return fail(s);
    cleanup.keep();
    summary(report, report.asset_bytes, 1);
    return 0;
}

IBVR_BAKE_COMMAND(
    "bake", "volume -> .olf asset (slices, proxy, key views, pack); --shard K/N or mpirun spread it", 60,
    [](CLI::App& sub) -> std::function<int()> {
        auto o = std::make_shared<BakeOptions>();
        addVolumeOptions(sub, &o->volume, &o->select, false);
        sub.add_option("--tf", o->tf,
                       "transfer function (file or preset); default: ct-bone for CT-like ranges, else generic");
        sub.add_option("--views", o->views,
                       "key views: rings:R:STEP, cone:HALF:STEP, sphere:N, hemisphere:N or a JSON file. Closer key "
                       "views blend better: on a CT head, key views 2 degrees apart instead of 4 (twice the views and "
                       "the bytes) gain about 2 dB (docs/embedding.md, \"Image quality\")")
            ->capture_default_str();
        sub.add_option("--fov", o->fov, "full vertical field of view of the key views (degrees)")
            ->capture_default_str();
        sub.add_option("--size", o->size, "key view size WxH")->capture_default_str();
        sub.add_option("--slices", o->slices, "ray slices per view (evenly over the box's depth range)")
            ->capture_default_str();
        sub.add_option("--supersample", o->supersample,
                       "N x N rays per key-view pixel, box-filtered down to --size before the key view is stored "
                       "(the same texels per key view; N^2 times the rays; not with --editable)")
            ->check(CLI::Range(1u, baker::kMaxSupersample))
            ->capture_default_str();
        sub.add_option(
               "--downsample", o->downsample,
               "how a supersampled key view comes down to --size: box (the mean of each N x N block) or fit "
               "(the texels whose bilinear interpolation best matches the finer render, stored signed: "
               "sharper novel views; with --quantize auto it keeps about the default's bytes, docs/cli.md; needs "
               "--supersample 2 or more)")
            ->check(CLI::IsMember({"box", "fit"}))
            ->capture_default_str();
        sub.add_flag("--fit-around", o->fit_around,
                     "with --downsample fit: fit each key view also to 8 renders from cameras around it (at the "
                     "distance of a square's centre from its nearest key view), through its depth plane: better "
                     "novel views of CT-like scans, a little worse of precise ones (8 more renders per view "
                     "at --size; not with --clip or --no-depth; docs/cli.md)");
        sub.add_flag("--fit-centres", o->fit_centres,
                     "with --downsample fit: fit each key view also, at its texel centres, to its camera's "
                     "point-sampled render at --size (the key view a bake without --supersample stores): better "
                     "novel views near the key cameras and between them (1/N^2 more rays; docs/cli.md)");
        sub.add_option("--step", o->step, "sampling step in world units (default: half the smallest spacing)");
        addShadingOptions(sub, &o->shading);
        sub.add_option("--proxy", o->proxy,
                       "proxy: sphere (bounding sphere of the visible voxels, cut to their bounding box), iso (wrapped "
                       "isosurface), or a mesh file")
            ->capture_default_str();
        addProxyShapeOptions(sub, &o->shape);
        sub.add_option("--keep-slices", o->keep, "also write the ray slices to this (existing) directory");
        sub.add_flag("--resume", o->resume,
                     "with --keep-slices: reuse each kept view whose progress record and files check "
                     "out, render the others");
        sub.add_flag("--editable", o->editable, "store the ray slices in the asset (re-clipping without the volume)");
        sub.add_flag("--no-depth", o->no_depth,
                     "no depth planes beside the key views (a smaller asset; the runtime then cannot "
                     "correct lookups for depth; docs/benchmarks.md)");
        sub.add_flag("--depth-from-views", o->depth_from_views,
                     "refine each depth plane by the neighbouring key views: per texel the depth, a few depth "
                     "steps around the opacity's median, at which they agree best with its colour (sharper "
                     "novel views where layered tissue misregisters; with --shard, merge refines them; an --editable "
                     "asset's recut refines them again; docs/cli.md)");
        sub.add_option("--threads", o->threads, "worker threads (0: all cores; never changes the bytes)");
        sub.add_option("--shard", o->shard,
                       "K/N: bake only the part shard K of N owns (views v with v % N == K) and write it as a "
                       "part to -o; `ibvr-bake merge` of all N parts gives this bake's exact bytes");
        addPackOptions(sub, &o->pack);
        sub.add_flag("--fitted", o->fitted,
                     "the fitted bake in one flag: --supersample 2 --downsample fit --quantize auto "
                     "--depth-from-views --fit-centres (sharper novel views at about the default's bytes, a bake "
                     "about 6 times as long; any of those given as well keeps its value; not with --editable; "
                     "docs/cli.md)");
        addOutputOption(sub, &o->out, "output asset (.olf), or the part with --shard");
        return [o, &sub] {
            o->supersample_given = sub.get_option("--supersample")->count() > 0;
            o->downsample_given = sub.get_option("--downsample")->count() > 0;
            o->quantize_given = sub.get_option("--quantize")->count() > 0;
            if (const std::string e = applyFitted(o.get()); !e.empty()) return fail(e);
            return runBake(*o);
        };
    });

}  // namespace
}  // namespace ibvr::cli
