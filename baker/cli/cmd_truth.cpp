// baker/cli/cmd_truth.cpp: `ibvr-bake truth` renders the full emission-absorption integral (the
// ground truth every later stage is measured against) for one camera or a view set.
//   ibvr-bake truth VOLUME --tf TF (CAMERA | --views SPEC) [--step S] [--threads N] [--clip ...]
//                   [--over R,G,B] [--format png8|png16|float] [--shade [--ambient A ...]] -o OUT
// One camera: OUT is the image. A view set: OUT is a directory with view_0000.png, ... and
// views.json (each view's camera and file). `--format float` writes float32 premultiplied RGBA
// .npy (H x W x 4, row 0 = top) for reference comparisons (numpy.load reads it).
#include "command.h"
#include "common_options.h"
#include "interrupt.h"

#include <ibvr/baker/raycast.h>
#include <ibvr/formats/rayslices.h>

#include <cstdio>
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

struct TruthOptions {
    RenderOptions render;
    std::string out, over, format = "png8";
};

Status checkOutputFile(const std::string& path) {
    const fs::path p(path);
    const fs::path dir = p.has_parent_path() ? p.parent_path() : fs::path(".");
    std::error_code ec;
    if (!fs::is_directory(dir, ec))
        return Status::error(path + ": output: directory " + dir.string() + " does not exist");
    if (fs::is_directory(p, ec)) return Status::error(path + ": output: is a directory (one camera writes one image)");
    return Status::success();
}

Status makeOutputDir(const std::string& path, OutputCleanup* cleanup) {
    std::error_code ec;
    if (fs::exists(path, ec) && !fs::is_directory(path, ec))
        return Status::error(path + ": output: exists and is not a directory (a view set writes a directory)");
    cleanup->createDirectories(path, ec);
    if (ec) return Status::error(path + ": output: cannot create directory: " + ec.message());
    return Status::success();
}

int runTruth(const TruthOptions& o) {
    if (o.format != "png8" && o.format != "png16" && o.format != "float")
        return fail("--format: must be png8, png16 or float (got \"" + o.format + "\")");
    float background[3] = {0, 0, 0};
    const bool over = !o.over.empty();
    if (over) {
        double bg[3];
        if (Status s = formats::parseVec3(o.over, "over", bg); !s.ok()) return fail(s);
        for (int c = 0; c < 3; ++c) {
            if (!(bg[c] >= 0 && bg[c] <= 1)) return fail("--over: components must be in [0, 1]");
            background[c] = float(bg[c]);
        }
        if (o.format == "png16") return fail("--over: writes 8-bit RGB PNG or float; not with --format png16");
    }
    PreparedRender prep;
    if (Status s = prepareRender(o.render, &prep); !s.ok()) return fail(s);
    const std::vector<formats::Camera>& cameras = prep.cameras;
    const bool is_view_set = prep.is_view_set;

    // Removes what this run wrote unless keep() is called: a failed or interrupted run leaves no
    // partial view set (and a one-camera run writes its image atomically, so none there either).
    OutputCleanup guard;
    std::vector<std::string> files;
    if (is_view_set) {
        if (Status s = makeOutputDir(o.out, &guard); !s.ok()) return fail(s);
        for (size_t v = 0; v < cameras.size(); ++v) {
            char name[32];
            std::snprintf(name, sizeof name, "view_%04zu.%s", v, o.format == "float" ? "npy" : "png");
            files.push_back(name);
        }
    } else if (Status s = checkOutputFile(o.out); !s.ok()) {
        return fail(s);
    }

    const double t_start = nowSeconds();
    std::unique_ptr<baker::RayCaster> caster;
    if (Status s = baker::RayCaster::create(*prep.volume, prep.tf, prep.params, &caster); !s.ok()) return fail(s);
    const double t_prepared = nowSeconds();

    const size_t views = cameras.size();
    ProgressBar bar("truth", views * 1000);
    size_t view = 0;
    caster->setProgress([&](uint64_t done, uint64_t total) { bar.update(view * 1000 + done * 1000 / total); });
    baker::RenderStats totals;
    // Each view's file is written on a thread of its own while the next view renders (a PNG at
    // the default level costs a few ms on one core, which would otherwise leave the others idle).
    struct Writer {
        std::thread thread;
        Status status;
        formats::ImageRGBA image;
        Status finish() {
            if (thread.joinable()) thread.join();
            return status;
        }
        ~Writer() { finish(); }
    } writer;
    auto writeImage = [&o, over, &background](const std::string& path, const formats::ImageRGBA& image) {
        if (o.format == "float") return baker::writeNpy(path, image, over ? background : nullptr);
        if (over) return formats::writePngOver(path, image, background);
        return formats::writePngRGBA(path, image, o.format == "png16" ? 16 : 8);
    };
    for (view = 0; view < views; ++view) {
        formats::ImageRGBA image;
        baker::RenderStats stats;
        if (Status s = caster->renderTruth(cameras[view], &image, &stats); !s.ok())
            return fail(o.render.volume + ": view " + std::to_string(view) + ": " + s.message);
        totals.rays += stats.rays;
        totals.samples += stats.samples;
        totals.seconds += stats.seconds;
        if (Status s = writer.finish(); !s.ok()) return fail(s);
        const std::string path = is_view_set ? (fs::path(o.out) / files[view]).string() : o.out;
        if (is_view_set) guard.addFile(path);
        writer.image = std::move(image);
        try {
            writer.thread =
                std::thread([&writer, &writeImage, path] { writer.status = writeImage(path, writer.image); });
        } catch (const std::system_error&) {
            writer.status = writeImage(path, writer.image);  // no thread to spare: write here
        }
    }
    if (Status s = writer.finish(); !s.ok()) return fail(s);
    bar.finish();
    if (is_view_set) {
        // views.json names PNG files only; float outputs are listed by camera, in file order.
        guard.addFile((fs::path(o.out) / "views.json").string());
        Status s = formats::writeViewSetJson(o.out, cameras, o.format == "float" ? std::vector<std::string>{} : files);
        if (!s.ok()) return fail(s);
    }
    guard.keep();
    printRenderSummary("truth", views, "", totals, t_prepared - t_start, caster->step());
    return 0;
}

IBVR_BAKE_COMMAND("truth", "render the full emission-absorption integral (ground truth)", 10, [](CLI::App& sub) {
    auto o = std::make_shared<TruthOptions>();
    addRenderOptions(sub, &o->render, [&] {
        sub.add_option("--over", o->over, "composite over this opaque background R,G,B (0..1) and write RGB");
        sub.add_option("--format", o->format, "png8, png16, or float (float32 premultiplied RGBA .npy, H x W x 4)")
            ->capture_default_str();
    });
    addOutputOption(sub, &o->out, "output image (one camera) or directory (view set)");
    return [o] { return runTruth(*o); };
});

}  // namespace
}  // namespace ibvr::cli
