// baker/cli/cmd_slices.cpp: `ibvr-bake slices` renders a ray-slice set (formats/RAYSLICES.md):
// per view, slice k is the integral from the image-aligned plane at depth d_k to the back of the
// volume, all slices of a view from one pass along each ray.
//   ibvr-bake slices VOLUME --tf TF (CAMERA | --views SPEC) (--slices N | --slice-depths D1,D2,...)
//                    [--step S] [--threads N] [--clip ...] [--bits 8|16] [--npy] -o DIR
// Writes DIR/view_NNNN/slice_KKK.png (RGBA, straight alpha) and DIR/views.json (last).
// Default depths: d_k = dmin + k (dmax - dmin)/N over the box's depth range, as miter_rayslices.sh.
#include "command.h"
#include "common_options.h"

#include <ibvr/baker/raycast.h>
#include <ibvr/formats/rayslices.h>

#include <nlohmann/json.hpp>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <string>
#include <system_error>
#include <vector>

namespace ibvr::cli {
namespace {

namespace fs = std::filesystem;
using formats::Status;

constexpr int kMaxSlices = 1024;  // formats::RaySliceLimits::max_slices_per_view

struct SlicesOptions {
    RenderOptions render;
    std::string out, depths_text;
    int slices = 0;
    int bits = 16;
    bool npy = false;
};

// Removes what this run wrote unless keep() is called: a failed run leaves no partial set.
struct OutputGuard {
    std::vector<std::string> files, dirs;
    bool kept = false;
    void keep() { kept = true; }
    ~OutputGuard() {
        if (kept) return;
        std::error_code ec;
        for (const std::string& p : files) fs::remove(p, ec);
        for (auto it = dirs.rbegin(); it != dirs.rend(); ++it) fs::remove(*it, ec);  // only if empty
    }
};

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
        if (out->size() > size_t(kMaxSlices)) return Status::error("--slice-depths: more than 1024 depths");
        if (comma == std::string::npos) break;
        pos = comma + 1;
    }
    return Status::success();
}

int runSlices(const SlicesOptions& o) {
    const bool explicit_depths = !o.depths_text.empty();
    if (explicit_depths == (o.slices != 0)) return fail("give exactly one of --slices N and --slice-depths D1,D2,...");
    if (!explicit_depths && (o.slices < 1 || o.slices > kMaxSlices)) return fail("--slices: must be in [1, 1024]");
    std::vector<double> fixed_depths;
    if (explicit_depths) {
        if (Status s = parseDepths(o.depths_text, &fixed_depths); !s.ok()) return fail(s.message);
    }
    if (o.bits != 8 && o.bits != 16) return fail("--bits: must be 8 or 16");
    PreparedRender prep;
    if (Status s = prepareRender(o.render, &prep); !s.ok()) return fail(s.message);
    const std::vector<formats::Camera>& cameras = prep.cameras;
    const baker::TransferFunction& tf = prep.tf;

    std::error_code ec;
    if (fs::exists(o.out, ec) && !fs::is_directory(o.out, ec))
        return fail(o.out + ": output: exists and is not a directory");
    OutputGuard guard;
    if (!fs::exists(o.out, ec)) guard.dirs.push_back(o.out);
    fs::create_directories(o.out, ec);
    if (ec) return fail(o.out + ": output: cannot create directory: " + ec.message());

    const double t_start = nowSeconds();
    std::unique_ptr<baker::RayCaster> caster;
    if (Status s = baker::RayCaster::create(*prep.volume, tf, prep.params, &caster); !s.ok()) return fail(s.message);
    const double t_prepared = nowSeconds();

    formats::RaySliceSet set;
    nlohmann::json meta = {{"generator", std::string("ibvr-bake ") + IBVR_VERSION_STRING},
                           {"volume", fs::path(o.render.volume).filename().string()},
                           {"tf", tf.name.empty() ? o.render.tf : tf.name},
                           {"step", caster->step()},
                           {"step_along", "ray"},
                           {"shading", o.render.shade}};
    set.metadata_json = meta.dump();

    const size_t views = cameras.size();
    ProgressBar bar("slices", views * 1000);
    size_t view = 0;
    caster->setProgress([&](uint64_t done, uint64_t total) { bar.update(view * 1000 + done * 1000 / total); });
    baker::RenderStats totals;
    uint64_t images = 0;
    for (view = 0; view < views; ++view) {
        const formats::Camera& cam = cameras[view];
        const std::vector<double> depths =
            explicit_depths ? fixed_depths : baker::evenSliceDepths(prep.volume->info(), cam, o.slices);
        std::vector<formats::ImageRGBA> slices;
        baker::RenderStats stats;
        if (Status s = caster->renderSlices(cam, depths, &slices, &stats); !s.ok())
            return fail(o.render.volume + ": view " + std::to_string(view) + ": " + s.message);
        totals.rays += stats.rays;
        totals.samples += stats.samples;
        totals.seconds += stats.seconds;
        char dir_name[32];
        std::snprintf(dir_name, sizeof dir_name, "view_%04zu", view);
        const fs::path dir = fs::path(o.out) / dir_name;
        if (!fs::exists(dir, ec)) guard.dirs.push_back(dir.string());
        fs::create_directories(dir, ec);
        if (ec) return fail(dir.string() + ": output: cannot create directory: " + ec.message());
        formats::RaySliceSetView record;
        record.camera = cam;
        for (size_t k = 0; k < depths.size(); ++k) {
            char name[48];
            std::snprintf(name, sizeof name, "%s/slice_%03zu.png", dir_name, k);
            const std::string path = (fs::path(o.out) / name).string();
            if (Status s = formats::writePngRGBA(path, slices[k], o.bits); !s.ok()) return fail(s.message);
            guard.files.push_back(path);
            if (o.npy) {
                const std::string npy = path.substr(0, path.size() - 4) + ".npy";
                if (Status s = baker::writeNpy(npy, slices[k]); !s.ok()) return fail(s.message);
                guard.files.push_back(npy);
            }
            record.slices.push_back({depths[k], name});
            ++images;
        }
        set.views.push_back(std::move(record));
    }
    bar.finish();
    if (Status s = formats::writeRaySliceSetJson(o.out, set); !s.ok()) return fail(s.message);
    guard.keep();
    printRenderSummary("slices", views, ", " + std::to_string(images) + " slices", totals, t_prepared - t_start,
                       caster->step());
    return 0;
}

IBVR_BAKE_COMMAND("slices", "render ray slices (formats/RAYSLICES.md), one pass per ray", 20, [](CLI::App& sub) {
    auto o = std::make_shared<SlicesOptions>();
    addRenderOptions(sub, &o->render, [&] {
        sub.add_option("--slices", o->slices,
                       "N slices evenly spaced over the box's depth range: d_k = dmin + k (dmax-dmin)/N");
        sub.add_option("--slice-depths", o->depths_text,
                       "explicit depths D1,D2,... along the view direction (increasing)");
        sub.add_option("--bits", o->bits, "PNG bits per channel, 8 or 16")->capture_default_str();
        sub.add_flag("--npy", o->npy, "also write each slice as float32 premultiplied RGBA .npy beside its PNG");
    });
    sub.add_option("-o,--output", o->out, "output directory (the ray-slice set)")->required();
    return [o] { return runSlices(*o); };
});

} // namespace
} // namespace ibvr::cli
