// samples/render/main.cpp: ibvr-render, the headless renderer of the command-line contract (docs/cli.md):
//     ibvr-render ASSET.olf (CAMERA | --views SPEC) [--over R,G,B] [--repeat N] -o OUT
// (plus --all-layers, --no-depth-correction and --no-minify, the IBVR_DRAW_* flags of the same names).
// It is also the smallest complete host of the runtime: an EGL context without a window
// (headless_egl.h), a framebuffer object, ibvr_renderer_draw, glReadPixels, PNG.
//
// View sets: SPEC gives the cameras the baker gives for the same SPEC (formats/view_set.h) for the
// volume box recorded in the asset's metadata (formats/asset_metadata.h). A JSON camera file works
// without the metadata.
#include "camera_convert.h"
#include "camera_options.h"
#include "headless_egl.h"

#include <ibvr/formats/asset_metadata.h>
#include <ibvr/formats/file_write.h>
#include <ibvr/formats/rayslices.h>
#include <ibvr/formats/view_set.h>
#include <ibvr/ibvr.hpp>

#include <CLI/CLI.hpp>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace fs = std::filesystem;
using ibvr::formats::Camera;

namespace {

const ibvr::cli::CameraOptions kCameraDefaults = {.at = "0,0,0", .up = "0,0,1", .size = "256x256"};

struct Options {
    std::string asset, out, over, filter = "linear";
    ibvr::cli::CameraOptions camera = kCameraDefaults;
    int repeat = 0;
    uint32_t views_per_vertex = 0;
    float resolution_weight = 0;
    bool all_layers = false;
    bool no_depth_correction = false;
    bool no_minify = false;
};

[[noreturn]] void die(const std::string& message) {
    std::fprintf(stderr, "ibvr-render: %s\n", message.c_str());
    std::exit(1);
}

std::vector<Camera> resolveCameras(const Options& o, const ibvr::Asset& asset, bool* is_set) {
    const std::string& spec = o.camera.views;
    const bool camera_file = spec.size() > 5 && spec.substr(spec.size() - 5) == ".json";
    ibvr::formats::ViewBox box;
    const bool have_box = ibvr::formats::findVolumeBox(asset.metadataJson(), &box);
    if (!spec.empty() && !camera_file && !have_box)
        die(o.asset +
            ": metadata: no volume box (\"volume\" with dims/spacing/origin or box_min/box_max); "
            "--views SPEC needs it, a JSON camera file does not");
    std::vector<Camera> cams;
    if (ibvr::formats::Status s =
            ibvr::cli::resolveCameras(o.camera, have_box ? &box : nullptr, &cams, is_set, kCameraDefaults);
        !s.ok())
        die(s.message);
    return cams;
}

void writeTextAtomic(const std::string& path, const std::string& text) {
    // The formats library's atomic writer: temporary beside the target, fsync, rename.
    const ibvr::formats::Status st = ibvr::formats::writeFileAtomic(path, text.data(), text.size());
    if (!st.ok()) die(st.message);
}

}  // namespace

int main(int argc, char** argv) {
    Options o;
    CLI::App app{"ibvr-render: render an opacity light field asset headless (EGL) to PNG"};
    app.add_option("asset", o.asset, "ASSET.olf")->required();
    ibvr::cli::addCameraOptions(app, &o.camera);
    app.add_option("--over", o.over, "composite over this opaque background R,G,B in [0,1]; writes RGB");
    app.add_flag(
        "--all-layers", o.all_layers,
        "composite every front-facing proxy layer back to front (the seed paper's method) instead of the nearest");
    app.add_flag("--no-depth-correction", o.no_depth_correction,
                 "sample the key views where the eye ray meets the proxy, ignoring the asset's depth planes");
    app.add_flag("--no-minify", o.no_minify,
                 "where key views are minified (a pixel over more than 1.25 key texels), one bilinear tap per "
                 "view instead of four over the pixel's footprint (IBVR_DRAW_NO_MINIFY)");
    app.add_option("--filter", o.filter,
                   "key-view lookups: linear (bilinear) or cubic (Catmull-Rom bicubic, IBVR_DRAW_CUBIC)")
        ->check(CLI::IsMember({"linear", "cubic"}))
        ->capture_default_str();
    app.add_option("--views-per-vertex", o.views_per_vertex,
                   "key views blended per proxy vertex, 1..4 (default 4: the four around the eye; 3 is about 20 % "
                   "faster, docs/benchmarks.md)")
        ->check(CLI::Range(1u, 4u));
    app.add_option("--resolution-weight", o.resolution_weight,
                   "ULR resolution penalty weight relative to the angle penalty in radians (default 0.3; "
                   "negative: none)");
    app.add_option("--repeat", o.repeat, "render each frame N more times and print ms_per_frame=<mean>")
        ->check(CLI::NonNegativeNumber);
    app.add_option("-o,--out", o.out, "output PNG (one camera) or directory (view set)")->required();
    try {
        app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
        return app.exit(e);
    }
    float background[3] = {0, 0, 0};
    if (!o.over.empty()) {
        double bg[3];
        if (!ibvr::formats::parseVec3(o.over, "over", bg).ok() || bg[0] < 0 || bg[0] > 1 || bg[1] < 0 || bg[1] > 1 ||
            bg[2] < 0 || bg[2] > 1)
            die("--over: '" + o.over + "' is not R,G,B in [0,1]");
        for (int i = 0; i < 3; ++i) background[i] = float(bg[i]);
    }

    ibvr::Asset asset;
    std::string message;
    if (ibvr::Asset::openFile(o.asset, &asset, &message) != IBVR_SUCCESS) die(message);
    bool is_set = false;
    const std::vector<Camera> cams = resolveCameras(o, asset, &is_set);
    if (is_set) {
        std::error_code ec;
        fs::create_directories(o.out, ec);
        if (ec) die(o.out + ": " + ec.message());
    }

    ibvr::samples::HeadlessGl gl;
    if (!gl.init(&message)) die(message);
    ibvr_renderer_create_info info{};
    info.get_proc_address = ibvr::samples::HeadlessGl::getProcAddress;
    info.views_per_vertex = o.views_per_vertex;
    info.resolution_weight = o.resolution_weight;
    ibvr::Renderer renderer;
    if (ibvr::Renderer::create(asset, &renderer, &message, &info) != IBVR_SUCCESS) die(o.asset + ": " + message);

    double timed_ms = 0;
    uint64_t timed_frames = 0;
    for (size_t k = 0; k < cams.size(); ++k) {
        const Camera& c = cams[k];
        ibvr::samples::OffscreenFramebuffer fb;
        if (!fb.create(c.width, c.height, &message)) die(message);
        ibvr_camera cc = ibvr::samples::toIbvrCamera(c);
        ibvr_view view{};
        if (o.all_layers) view.flags |= IBVR_DRAW_ALL_LAYERS;
        if (o.no_depth_correction) view.flags |= IBVR_DRAW_NO_DEPTH_CORRECTION;
        if (o.filter == "cubic") view.flags |= IBVR_DRAW_CUBIC;
        if (o.no_minify) view.flags |= IBVR_DRAW_NO_MINIFY;
        double near_z = 0, far_z = 0;
        if (ibvr_asset_depth_range(asset.get(), &cc, &near_z, &far_z) != IBVR_SUCCESS ||
            ibvr_camera_matrices(&cc, near_z, far_z, view.view, view.projection) != IBVR_SUCCESS)
            die("camera " + std::to_string(k) + ": degenerate (eye == at or up parallel to the view direction)");
        auto frame = [&] {
            fb.bind();
            glClearColor(0, 0, 0, 0);
            glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
            if (renderer.draw(view) != IBVR_SUCCESS) die(o.asset + ": drawing failed (GL error)");
        };
        frame();
        const std::vector<uint8_t> px = fb.readTopDown();
        for (int r = 0; r < o.repeat; ++r) {
            const auto t0 = std::chrono::steady_clock::now();
            frame();
            glFinish();
            timed_ms += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
            ++timed_frames;
        }
        ibvr::formats::ImageRGBA img;
        img.width = c.width;
        img.height = c.height;
        img.rgba.resize(px.size());
        for (size_t i = 0; i < px.size(); ++i) img.rgba[i] = float(px[i]) / 255.0f;
        char name[32];
        std::snprintf(name, sizeof name, "view_%04zu.png", k);
        const std::string path = is_set ? (fs::path(o.out) / name).string() : o.out;
        const ibvr::formats::Status st = o.over.empty() ? ibvr::formats::writePngRGBA(path, img)
                                                        : ibvr::formats::writePngOver(path, img, background);
        if (!st.ok()) die(st.message);
    }
    if (is_set) writeTextAtomic((fs::path(o.out) / "views.json").string(), ibvr::formats::camerasToJson(cams));
    if (o.repeat > 0) std::printf("ms_per_frame=%.3f\n", timed_ms / double(timed_frames));
    return 0;
}
