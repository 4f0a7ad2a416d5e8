// baker/cli/cmd_slices.cpp: `ibvr-bake slices` renders a ray-slice set (formats/RAYSLICES.md):
// per view, slice k is the integral from the image-aligned plane at depth d_k to the back of the
// volume, all slices of a view from one pass along each ray.
//   ibvr-bake slices VOLUME --tf TF (CAMERA | --views SPEC) (--slices N | --slice-depths D1,D2,...)
//                    [--step S] [--threads N] [--clip ...] [--bits 8|16] [--npy] [--resume] -o DIR
// Writes DIR/view_NNNN/slice_KKK.png (RGBA, straight alpha) and, unless --no-front-slices, the front
// slices DIR/view_NNNN/front_KKK.png (the ray up to the plane; RAYSLICES.md §2.1, what key views of
// clipped proxies need), after each view its progress record
// DIR/progress/view_NNNN.json (formats/RAYSLICES.md §7), and DIR/views.json (last).
// Default depths: d_k = dmin + k (dmax - dmin)/N over the box's depth range, as miter_rayslices.sh.
// A failed or interrupted run removes what it wrote, unless --resume: then complete views stay, and
// the next --resume run keeps each one whose record and files check out and renders the rest.
#include "command.h"
#include "common_options.h"
#include "interrupt.h"

#include <ibvr/baker/bake.h>
#include <ibvr/baker/keyviews.h>
#include <ibvr/baker/raycast.h>
#include <ibvr/baker/slice_writer.h>
#include <ibvr/formats/depth_png.h>
#include <ibvr/formats/file_write.h>
#include <ibvr/formats/rayslices.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <string>
#include <system_error>
#include <thread>
#include <vector>

namespace ibvr::cli {
namespace {

namespace fs = std::filesystem;
using formats::Status;

struct SlicesOptions {
    RenderOptions render;
    std::string out, depths_text;
    int slices = 0;
    int bits = 8;  // bake works at 8 too; 16 gave the same key views on the shared CT volumes
    bool npy = false, resume = false, no_fronts = false;
};

// false, or the headlight's terms (as the bake records them).
nlohmann::json shadingJson(const baker::ShadingParams& sp) {
    if (!sp.enabled) return false;
    return nlohmann::json::parse(baker::shadingToJson(sp));
}

// Everything the bytes of a slice run depend on, for its run id (slice_progress.h): the whole
// views.json the run will write (cameras, depths, names, metadata), the encoding, the render
// switches, the transfer function and the volume file.
std::string runParameters(const SlicesOptions& o, const PreparedRender& prep, const formats::RaySliceSet& planned) {
    std::string views_json;
    (void)formats::rayslicesToJson(planned, &views_json);
    nlohmann::json clip = nlohmann::json::array();
    for (const auto& c : prep.params.clip) clip.push_back({c[0], c[1], c[2], c[3]});
    const baker::RenderParams& p = prep.params;
    nlohmann::json j{{"command", "slices"},
                     {"views_json", views_json},
                     {"bits", o.bits},
                     {"npy", o.npy},
                     {"render",
                      {{"step", p.step},
                       {"clip", clip},
                       {"shading", shadingJson(p.shading)},
                       {"termination", p.termination_transmittance},
                       {"skip", p.empty_space_skipping},
                       {"exact", p.exact_classification},
                       {"table", p.table_size}}},
                     {"tf", prep.tf.toJson()},
                     {"volume", baker::volumeFingerprint(o.render.volume, prep.volume->info())}};
    return j.dump();
}

baker::SliceSetLayout layoutOf(const SlicesOptions& o) {
    baker::SliceSetLayout l;
    l.fronts = !o.no_fronts;
    l.content_depth = true;
    l.npy = o.npy;
    l.bits = o.bits;
    l.png_level = formats::kPngFast;  // quick to write and to read back, a few % larger than level 6
    return l;
}

Status parseDepths(const std::string& text, std::vector<double>* out) {
    out->clear();
    size_t pos = 0;
    while (pos <= text.size()) {
        const size_t comma = text.find(',', pos);
        const std::string item = text.substr(pos, comma == std::string::npos ? std::string::npos : comma - pos);
        char* end = nullptr;
        errno = 0;
        const double d = std::strtod(item.c_str(), &end);
        if (item.empty() || end != item.c_str() + item.size() || errno != 0 || !std::isfinite(d))
            return Status::error("--slice-depths: \"" + item + "\" is not a number");
        if (!out->empty() && !(d > out->back()))
            return Status::error("--slice-depths: depths must be strictly increasing");
        out->push_back(d);
        if (out->size() > formats::kMaxSlicesPerView)
            return Status::error("--slice-depths: more than " + std::to_string(formats::kMaxSlicesPerView) + " depths");
        if (comma == std::string::npos) break;
        pos = comma + 1;
    }
    return Status::success();
}

// The set planned from the options: cameras, depths (explicit or even), names and metadata.
formats::RaySliceSet planSet(const SlicesOptions& o, const PreparedRender& prep,
                             const std::vector<double>& fixed_depths, double step) {
    const nlohmann::json meta = {{"generator", std::string("ibvr-bake ") + IBVR_VERSION_STRING},
                                 {"volume", fs::path(o.render.volume).filename().string()},
                                 {"tf", prep.tf.name.empty() ? o.render.tf : prep.tf.name},
                                 {"step", step},
                                 {"step_along", "ray"},
                                 {"shading", shadingJson(prep.params.shading)}};
    std::vector<std::vector<double>> depths;
    for (const formats::Camera& c : prep.cameras)
        depths.push_back(fixed_depths.empty() ? baker::evenSliceDepths(prep.volume->info(), c, o.slices)
                                              : fixed_depths);
    return baker::planSliceSet(prep.cameras, depths, layoutOf(o), meta.dump());
}

int runSlices(const SlicesOptions& o) {
    const bool explicit_depths = !o.depths_text.empty();
    if (explicit_depths == (o.slices != 0)) return fail("give exactly one of --slices N and --slice-depths D1,D2,...");
    if (!explicit_depths && (o.slices < 1 || uint32_t(o.slices) > formats::kMaxSlicesPerView))
        return fail("--slices: must be in [1, " + std::to_string(formats::kMaxSlicesPerView) + "]");
    std::vector<double> fixed_depths;
    if (explicit_depths) {
        if (Status s = parseDepths(o.depths_text, &fixed_depths); !s.ok()) return fail(s);
    }
    if (o.bits != 8 && o.bits != 16) return fail("--bits: must be 8 or 16");
    PreparedRender prep;
    if (Status s = prepareRender(o.render, &prep); !s.ok()) return fail(s);

    std::error_code ec;
    if (fs::exists(o.out, ec) && !fs::is_directory(o.out, ec))
        return fail(o.out + ": output: exists and is not a directory");
    OutputCleanup cleanup;
    if (o.resume) {
        cleanup.keep();
        setInterruptNote("complete views kept in " + o.out + "; run the same command again to continue");
    }
    cleanup.createDirectories(o.out, ec);
    if (ec) return fail(o.out + ": output: cannot create directory: " + ec.message());

    const double t_start = nowSeconds();
    std::unique_ptr<baker::RayCaster> caster;
    if (Status s = baker::RayCaster::create(*prep.volume, prep.tf, prep.params, &caster); !s.ok()) return fail(s);
    const double t_prepared = nowSeconds();

    // The whole set is planned first: its views.json is part of the run id.
    formats::RaySliceSet set = planSet(o, prep, fixed_depths, caster->step());
    const std::string run_id = baker::sliceRunId(runParameters(o, prep, set));
    baker::SliceSetWriter writer(o.out, std::move(set), layoutOf(o), run_id, o.render.threads,
                                 [&cleanup](const std::string& path) { cleanup.addFile(path); });
    if (Status s = writer.prepare(); !s.ok()) return fail(s);

    const size_t views = writer.plan().views.size();
    ProgressBar bar("slices", views * 1000);
    size_t view = 0;
    caster->setProgress([&](uint64_t done, uint64_t total) { bar.update(view * 1000 + done * 1000 / total); });
    baker::RenderStats totals;
    uint64_t images = 0;
    size_t resumed = 0;
    for (view = 0; view < views; ++view) {
        const formats::RaySliceSetView& planned = writer.plan().views[view];
        images += planned.slices.size();
        if (o.resume) {
            std::string why;
            if (writer.checkView(view, &why)) {
                ++resumed;
                continue;
            }
            if (why != "no progress record")
                std::fprintf(stderr, "ibvr-bake: slices: view %zu: %s; rendering it again\n", view, why.c_str());
        }
        std::vector<double> depths;
        for (const formats::SliceRecord& r : planned.slices) depths.push_back(r.depth);
        std::vector<formats::ImageRGBA> slices, fronts;
        baker::RenderStats stats;
        if (Status s = caster->renderSlices(planned.camera, depths, &slices, &stats, o.no_fronts ? nullptr : &fronts);
            !s.ok())
            return fail(o.render.volume + ": view " + std::to_string(view) + ": " + s.message);
        totals.rays += stats.rays;
        totals.samples += stats.samples;
        totals.seconds += stats.seconds;
        if (Status s = writer.writeView(view, slices, fronts); !s.ok()) return fail(s);
    }
    bar.finish();
    if (Status s = writer.finish(); !s.ok()) return fail(s);
    cleanup.keep();
    std::string extra = ", " + std::to_string(images) + " slices";
    if (!o.no_fronts) extra += " + " + std::to_string(images) + " front slices";
    if (o.resume)
        extra += " (" + std::to_string(resumed) + " views checked and kept, " + std::to_string(views - resumed) +
                 " rendered)";
    printRenderSummary("slices", views, extra, totals, t_prepared - t_start, caster->step());
    return 0;
}

IBVR_BAKE_COMMAND("slices", "render ray slices (formats/RAYSLICES.md), one pass per ray", 20, [](CLI::App& sub) {
    auto o = std::make_shared<SlicesOptions>();
    addRenderOptions(sub, &o->render, [&] {
        sub.add_option("--slices", o->slices,
                       "N slices evenly spaced over the box's depth range: d_k = dmin + k (dmax-dmin)/N");
        sub.add_option("--slice-depths", o->depths_text,
                       "explicit depths D1,D2,... along the view direction (increasing)");
        sub.add_option("--bits", o->bits, "PNG bits per channel, 8 or 16 (16: twice the bytes to write and read)")
            ->capture_default_str();
        sub.add_flag("--npy", o->npy, "also write each slice as float32 premultiplied RGBA .npy beside its PNG");
        sub.add_flag("--no-front-slices", o->no_fronts,
                     "do not write the front slices view_NNNN/front_KKK.png (the ray in front of each plane; "
                     "key views of clipped proxies need them, RAYSLICES.md 2.1): half the files");
        sub.add_flag("--resume", o->resume,
                     "continue an interrupted run into DIR: keep each view whose progress record and files check "
                     "out, render the others (and keep complete views if this run fails too)");
    });
    addOutputOption(sub, &o->out, "output directory (the ray-slice set)");
    return [o] { return runSlices(*o); };
});

}  // namespace
}  // namespace ibvr::cli
