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
#include <ibvr/baker/slice_progress.h>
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

constexpr int kMaxSlices = 1024;  // formats::RaySliceLimits::max_slices_per_view

struct SlicesOptions {
    RenderOptions render;
    std::string out, depths_text;
    int slices = 0;
    int bits = 8;  // bake works at 8 too; 16 gave the same key views on the shared CT volumes
    bool npy = false, resume = false, no_fronts = false;
};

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
                       {"shading", p.shading},
                       {"termination", p.termination_transmittance},
                       {"skip", p.empty_space_skipping},
                       {"exact", p.exact_classification},
                       {"table", p.table_size}}},
                     {"tf", prep.tf.toJson()},
                     {"volume", baker::volumeFingerprint(o.render.volume, prep.volume->info())}};
    return j.dump();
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
        if (Status s = parseDepths(o.depths_text, &fixed_depths); !s.ok()) return fail(s);
    }
    if (o.bits != 8 && o.bits != 16) return fail("--bits: must be 8 or 16");
    PreparedRender prep;
    if (Status s = prepareRender(o.render, &prep); !s.ok()) return fail(s);
    const std::vector<formats::Camera>& cameras = prep.cameras;
    const baker::TransferFunction& tf = prep.tf;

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
    if (Status s = baker::RayCaster::create(*prep.volume, tf, prep.params, &caster); !s.ok()) return fail(s);
    const double t_prepared = nowSeconds();

    // The whole set is planned first (cameras, depths, names): its views.json is part of the run id.
    formats::RaySliceSet set;
    nlohmann::json meta = {{"generator", std::string("ibvr-bake ") + IBVR_VERSION_STRING},
                           {"volume", fs::path(o.render.volume).filename().string()},
                           {"tf", tf.name.empty() ? o.render.tf : tf.name},
                           {"step", caster->step()},
                           {"step_along", "ray"},
                           {"shading", o.render.shade}};
    set.metadata_json = meta.dump();
    const size_t views = cameras.size();
    for (size_t v = 0; v < views; ++v) {
        formats::RaySliceSetView record;
        record.camera = cameras[v];
        const std::vector<double> depths =
            explicit_depths ? fixed_depths : baker::evenSliceDepths(prep.volume->info(), cameras[v], o.slices);
        for (size_t k = 0; k < depths.size(); ++k) {
            char name[64];
            std::snprintf(name, sizeof name, "view_%04zu/slice_%03zu.png", v, k);
            record.slices.push_back({depths[k], name, {}});
            if (!o.no_fronts) {
                std::snprintf(name, sizeof name, "view_%04zu/front_%03zu.png", v, k);
                record.slices.back().front = name;
            }
        }
        if (!o.no_fronts && !depths.empty()) {
            char name[64];
            std::snprintf(name, sizeof name, "view_%04zu/content_depth.png", v);
            record.content_depth = name;
        }
        set.views.push_back(std::move(record));
    }
    const baker::SliceProgress progress(o.out, baker::sliceRunId(runParameters(o, prep, set)));
    cleanup.createDirectories(progress.recordDir(), ec);
    if (ec) return fail(progress.recordDir() + ": output: cannot create directory: " + ec.message());

    ProgressBar bar("slices", views * 1000);
    size_t view = 0;
    caster->setProgress([&](uint64_t done, uint64_t total) { bar.update(view * 1000 + done * 1000 / total); });
    baker::RenderStats totals;
    uint64_t images = 0;
    size_t resumed = 0;
    for (view = 0; view < views; ++view) {
        const formats::RaySliceSetView& planned = set.views[view];
        const formats::Camera& cam = planned.camera;
        std::vector<baker::SliceFileEntry> expected;
        for (const formats::SliceRecord& r : planned.slices) {
            expected.push_back({r.file, r.depth});
            if (o.npy) expected.push_back({r.file.substr(0, r.file.size() - 4) + ".npy", r.depth});
            if (!r.front.empty()) expected.push_back({r.front, r.depth});
        }
        if (!planned.content_depth.empty()) expected.push_back({planned.content_depth, 0.0});
        images += planned.slices.size();
        if (o.resume) {
            std::string why;
            if (progress.check(view, expected, cam.width, cam.height, &why)) {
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
        if (Status s = caster->renderSlices(cam, depths, &slices, &stats, o.no_fronts ? nullptr : &fronts); !s.ok())
            return fail(o.render.volume + ": view " + std::to_string(view) + ": " + s.message);
        totals.rays += stats.rays;
        totals.samples += stats.samples;
        totals.seconds += stats.seconds;
        cleanup.createDirectories((fs::path(o.out) / fs::path(planned.slices[0].file).parent_path()).string(), ec);
        if (ec) return fail(o.out + ": output: cannot create directory: " + ec.message());
        // Encoding dominates writing (tens of thousands of PNGs): the view's images are encoded on
        // all threads, then written in order by this one (atomic writes, cleanup on failure). Fast
        // PNG (Up filter, deflate level 1): quick to write and to read back, a few % larger than level 6.
        const size_t count = depths.size();
        const size_t image_count = o.no_fronts ? count : 2 * count;
        std::vector<std::vector<uint8_t>> encoded(image_count);
        std::vector<Status> encode_status(image_count);
        {
            const unsigned hw = std::max(1u, std::thread::hardware_concurrency());
            const size_t workers = std::min<size_t>(image_count, o.render.threads ? o.render.threads : hw);
            std::atomic<size_t> next{0};
            auto encode = [&] {
                for (size_t i; (i = next.fetch_add(1)) < image_count;)
                    encode_status[i] = formats::encodePngRGBA(i < count ? slices[i] : fronts[i - count], o.bits, &encoded[i],
                                                              formats::kPngFast);
            };
            std::vector<std::thread> pool;
            for (size_t t = 1; t < workers; ++t) pool.emplace_back(encode);
            encode();
            for (auto& t : pool) t.join();
        }
        std::vector<baker::SliceFileEntry> written;
        std::vector<uint8_t> bytes;
        for (size_t k = 0; k < count; ++k) {
            const std::string& name = planned.slices[k].file;
            const std::string path = (fs::path(o.out) / name).string();
            if (!encode_status[k].ok()) return fail(path + ": " + encode_status[k].message);
            cleanup.addFile(path);
            if (Status s = formats::writeFileAtomic(path, encoded[k].data(), encoded[k].size(), false); !s.ok())
                return fail(s);
            written.push_back(baker::describeSliceFile(name, depths[k], encoded[k]));
            if (o.npy) {
                const std::string npy_name = name.substr(0, name.size() - 4) + ".npy";
                const std::string npy = path.substr(0, path.size() - 4) + ".npy";
                cleanup.addFile(npy);
                if (Status s = baker::writeNpy(npy, slices[k]); !s.ok()) return fail(s);
                if (Status s = formats::readFileCapped(npy, uint64_t(1) << 40, &bytes); !s.ok()) return fail(s);
                written.push_back(baker::describeSliceFile(npy_name, depths[k], bytes));
            }
            if (!o.no_fronts) {
                const std::string& front = planned.slices[k].front;
                const std::string front_path = (fs::path(o.out) / front).string();
                if (!encode_status[count + k].ok()) return fail(front_path + ": " + encode_status[count + k].message);
                cleanup.addFile(front_path);
                if (Status s = formats::writeFileAtomic(front_path, encoded[count + k].data(), encoded[count + k].size(),
                                                         false);
                    !s.ok())
                    return fail(s);
                written.push_back(baker::describeSliceFile(front, depths[k], encoded[count + k]));
            }
        }
        if (!planned.content_depth.empty()) {
            // The box content depth (keyviews.h), from the alphas the PNGs just written give back,
            // so that keyviews reads it instead of every front slice and gets the same key views.
            std::vector<const formats::ImageRGBA*> all;
            for (const auto& img : slices) all.push_back(&img);
            for (const auto& img : fronts) all.push_back(&img);
            std::vector<float> box;
            baker::boxContentDepth(depths, all, o.bits, &box);
            const std::string path = (fs::path(o.out) / planned.content_depth).string();
            cleanup.addFile(path);
            if (Status s = formats::encodeDepthPng(cam.width, cam.height, box, &bytes); !s.ok())
                return fail(path + ": " + s.message);
            if (Status s = formats::writeFileAtomic(path, bytes.data(), bytes.size(), false); !s.ok())
                return fail(s);
            written.push_back(baker::describeSliceFile(planned.content_depth, 0.0, bytes));
        }
        cleanup.addFile(progress.recordPath(view));
        if (Status s = progress.record(view, written); !s.ok()) return fail(s);
    }
    bar.finish();
    // The slices were written without a sync each (a resumed run checks every file's hash anyway);
    // views.json, the mark of a complete set, only after they are all on disk.
    if (Status s = formats::syncFileSystem(o.out); !s.ok()) return fail(s);
    cleanup.addFile((fs::path(o.out) / "views.json").string());
    if (Status s = formats::writeRaySliceSetJson(o.out, set); !s.ok()) return fail(s);
    cleanup.keep();
    std::string extra = ", " + std::to_string(images) + " slices";
    if (!o.no_fronts) extra += " + " + std::to_string(images) + " front slices";
    if (o.resume) extra += " (" + std::to_string(resumed) + " views checked and kept, " + std::to_string(views - resumed) +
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
        sub.add_option("--bits", o->bits, "PNG bits per channel, 8 or 16 (16: twice the bytes to write and read)")->capture_default_str();
        sub.add_flag("--npy", o->npy, "also write each slice as float32 premultiplied RGBA .npy beside its PNG");
        sub.add_flag("--no-front-slices", o->no_fronts,
                     "do not write the front slices view_NNNN/front_KKK.png (the ray in front of each plane; "
                     "key views of clipped proxies need them, RAYSLICES.md 2.1): half the files");
        sub.add_flag("--resume", o->resume,
                     "continue an interrupted run into DIR: keep each view whose progress record and files check "
                     "out, render the others (and keep complete views if this run fails too)");
    });
    sub.add_option("-o,--output", o->out, "output directory (the ray-slice set)")->required();
    return [o] { return runSlices(*o); };
});

} // namespace
} // namespace ibvr::cli
