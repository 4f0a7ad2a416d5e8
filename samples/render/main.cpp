// samples/render/main.cpp: ibvr-render, the headless renderer of ../shared/CONTRACT.md:
//     ibvr-render ASSET.olf (CAMERA | --views SPEC) [--over R,G,B] [--repeat N] -o OUT
// (plus --all-layers and --no-depth-correction, the IBVR_DRAW_* flags of the same names).
// It is also the smallest complete host of the runtime: an EGL context without a window
// (headless_egl.h), a framebuffer object, ibvr_renderer_draw, glReadPixels, PNG.
//
// View sets: SPEC gives the cameras the baker gives for the same SPEC (ibvr::baker::makeViewSet) for
// the volume box recorded in the asset's metadata (the first "volume" object with "dims",
// "spacing", "origin", or "box_min", "box_max"). A JSON camera file works without the metadata.
#include "camera_convert.h"
#include "headless_egl.h"

#include <ibvr/formats/file_write.h>
#include <ibvr/formats/rayslices.h>
#include <ibvr/ibvr.hpp>
#ifdef IBVR_RENDER_HAVE_BAKER
#include <ibvr/baker/views.h>
#endif

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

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

struct Options {
    std::string asset, out;
    std::string eye, at = "0,0,0", up = "0,0,1", views, size = "256x256", over;
    double fov = 30, ortho = 0;
    int repeat = 0;
    bool all_layers = false;
    bool no_depth_correction = false;
};

[[noreturn]] void die(const std::string& message) {
    std::fprintf(stderr, "ibvr-render: %s\n", message.c_str());
    std::exit(1);
}

bool parseList(const std::string& text, size_t n, double* out) {
    std::stringstream ss(text);
    std::string item;
    size_t i = 0;
    while (std::getline(ss, item, ',')) {
        if (i >= n) return false;
        char* end = nullptr;
        out[i] = std::strtod(item.c_str(), &end);
        if (item.empty() || *end != '\0' || !std::isfinite(out[i])) return false;
        ++i;
    }
    return i == n;
}

void parseSize(const std::string& text, uint32_t* w, uint32_t* h) {
    unsigned a = 0, b = 0;
    char x = 0, extra = 0;
    if (std::sscanf(text.c_str(), "%u%c%u%c", &a, &x, &b, &extra) != 3 || (x != 'x' && x != 'X') || a == 0 || b == 0 ||
        a > 16384 || b > 16384)
        die("--size: '" + text + "' is not WxH with 1 <= W, H <= 16384");
    *w = a;
    *h = b;
}

std::string readText(const std::string& path, size_t cap) {
    std::ifstream f(path, std::ios::binary);
    if (!f) die(path + ": cannot open");
    std::string s;
    s.resize(cap + 1);
    f.read(s.data(), std::streamsize(s.size()));
    s.resize(size_t(f.gcount()));
    if (s.size() > cap) die(path + ": larger than " + std::to_string(cap) + " bytes");
    return s;
}

// The first object named "volume" (depth-capped search) with the box in a form makeViewSet takes.
bool findVolumeBox(const nlohmann::json& j, int depth, double origin[3], double spacing[3], int64_t dims[3]) {
    if (depth > 8 || !j.is_object()) return false;
    if (auto it = j.find("volume"); it != j.end() && it->is_object()) {
        const nlohmann::json& v = *it;
        auto vec3 = [&](const char* key, double* out) {
            auto f = v.find(key);
            if (f == v.end() || !f->is_array() || f->size() != 3) return false;
            for (int i = 0; i < 3; ++i) {
                if (!(*f)[size_t(i)].is_number()) return false;
                out[i] = (*f)[size_t(i)].get<double>();
            }
            return true;
        };
        double d[3];
        if (vec3("dims", d) && vec3("spacing", spacing) && vec3("origin", origin)) {
            for (int i = 0; i < 3; ++i) dims[i] = int64_t(d[i]);
            return true;
        }
        double lo[3], hi[3];
        if (vec3("box_min", lo) && vec3("box_max", hi)) {
            // A two-voxel grid spanning the box has exactly that box.
            for (int i = 0; i < 3; ++i) {
                origin[i] = lo[i];
                spacing[i] = hi[i] - lo[i];
                dims[i] = 2;
            }
            return true;
        }
    }
    for (const auto& item : j.items())
        if (findVolumeBox(item.value(), depth + 1, origin, spacing, dims)) return true;
    return false;
}

std::vector<Camera> resolveCameras(const Options& o, const ibvr::Asset& asset, bool* is_set) {
    uint32_t w = 0, h = 0;
    parseSize(o.size, &w, &h);
    std::vector<Camera> cams;
    const bool have_camera = !o.eye.empty();
    if (have_camera == !o.views.empty()) die("give either a camera (--eye ...) or --views SPEC");
    if (o.ortho < 0 || (o.ortho == 0 && !(o.fov > 0 && o.fov < 180))) die("--fov: must lie in (0, 180)");
    *is_set = !have_camera;
    if (have_camera) {
        Camera c;
        if (!parseList(o.eye, 3, c.eye)) die("--eye: '" + o.eye + "' is not X,Y,Z");
        if (!parseList(o.at, 3, c.at)) die("--at: '" + o.at + "' is not X,Y,Z");
        if (!parseList(o.up, 3, c.up)) die("--up: '" + o.up + "' is not X,Y,Z");
        c.fov_deg = o.fov;
        c.ortho_height = o.ortho;
        c.width = w;
        c.height = h;
        cams.push_back(c);
        return cams;
    }
    if (o.views.size() > 5 && o.views.substr(o.views.size() - 5) == ".json") {
        const std::string text = readText(o.views, 64u << 20);
        if (auto st = ibvr::formats::camerasFromJson(text, o.views, &cams); !st.ok()) die(st.message);
        return cams;
    }
#ifdef IBVR_RENDER_HAVE_BAKER
    const nlohmann::json meta = nlohmann::json::parse(asset.metadataJson(), nullptr, false);
    ibvr::baker::VolumeInfo vol;
    double origin[3], spacing[3];
    int64_t dims[3];
    if (meta.is_discarded() || !findVolumeBox(meta, 0, origin, spacing, dims))
        die(o.asset + ": metadata: no volume box (\"volume\" with dims/spacing/origin or box_min/box_max); "
                      "--views SPEC needs it, a JSON camera file does not");
    for (int i = 0; i < 3; ++i) {
        vol.origin[size_t(i)] = origin[i];
        vol.spacing[size_t(i)] = spacing[i];
        vol.dims[size_t(i)] = dims[i];
    }
    ibvr::baker::ViewSetParams params;
    params.fov_deg = o.fov;
    params.width = w;
    params.height = h;
    if (auto st = ibvr::baker::makeViewSet(o.views, vol, params, &cams); !st.ok()) die("--views: " + st.message);
    return cams;
#else
    (void)asset;
    die("--views: this build has no baker library; only a JSON camera file is accepted");
#endif
}

void writeTextAtomic(const std::string& path, const std::string& text) {
    // The formats library's atomic writer: temporary beside the target, fsync, rename.
    const ibvr::formats::Status st = ibvr::formats::writeFileAtomic(path, text.data(), text.size());
    if (!st.ok()) die(st.message);
}

} // namespace

int main(int argc, char** argv) {
    Options o;
    CLI::App app{"ibvr-render: render an opacity light field asset headless (EGL) to PNG"};
    app.add_option("asset", o.asset, "ASSET.olf")->required();
    app.add_option("--eye", o.eye, "camera position X,Y,Z");
    app.add_option("--at", o.at, "look-at point X,Y,Z (default 0,0,0)");
    app.add_option("--up", o.up, "up vector X,Y,Z (default 0,0,1)");
    app.add_option("--fov", o.fov, "full vertical field of view in degrees (default 30)");
    app.add_option("--ortho", o.ortho, "orthographic: full view height in world units");
    app.add_option("--size", o.size, "image size WxH (default 256x256)");
    app.add_option("--views", o.views, "view set: rings:R:STEP, cone:HALF:STEP, sphere:N, hemisphere:N or FILE.json");
    app.add_option("--over", o.over, "composite over this opaque background R,G,B in [0,1]; writes RGB");
    app.add_flag("--all-layers", o.all_layers,
                 "composite every front-facing proxy layer back to front (the seed paper's method) instead of the nearest");
    app.add_flag("--no-depth-correction", o.no_depth_correction,
                 "sample the key views where the eye ray meets the proxy, ignoring the asset's depth planes");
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
        if (!parseList(o.over, 3, bg) || bg[0] < 0 || bg[0] > 1 || bg[1] < 0 || bg[1] > 1 || bg[2] < 0 || bg[2] > 1)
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
