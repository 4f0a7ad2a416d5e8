// samples/view/main.cpp: ibvr-view, the GLFW viewer. The runtime draws into the window's GL context
// exactly as it would into any host app: the viewer owns the window, the context, the clear colour
// and its own overlays (proxy wireframe, key-view cameras, stats), and calls ibvr_renderer_draw.
//
//   ibvr-view ASSET.olf [CAMERA] [--background R,G,B] [--screenshot FILE.png] [--clip A,B,C,D ...]
//
// The parts: viewer.h (state), view_input.cpp (window, mouse, keys, screenshots), view_panels.cpp
// (ImGui panels), view_recut.cpp (re-cutting editable assets on a worker thread); here the command
// line, the start-up and the frame loop.
#include "camera_convert.h"
#include "keep_libraries_mapped.h"
#include "viewer.h"

#include <ibvr/formats/text_parse.h>
#include <ibvr/formats/view_set.h>

#include <CLI/CLI.hpp>
#define GLFW_INCLUDE_NONE
#include <GLES3/gl3.h>
#include <GLFW/glfw3.h>
#include <backends/imgui_impl_glfw.h>
#include <backends/imgui_impl_opengl3.h>
#include <imgui.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>

namespace {

using namespace ibvr::view;
using ibvr::formats::Status;

int fail(const std::string& message) {
    std::fprintf(stderr, "ibvr-view: %s\n", message.c_str());
    return 1;
}

const char* const kAbout =
    "ibvr-view: shows an opacity light field asset (.olf) in a window.\n"
    "  ibvr-view ASSET.olf [CAMERA] [--background R,G,B] [--screenshot FILE.png] [--clip A,B,C,D ...]\n"
    "CAMERA is --eye X,Y,Z --at X,Y,Z --up X,Y,Z [--fov DEG | --ortho H] [--size WxH];\n"
    "without it the view starts at the asset's first key camera.\n"
    "Controls: left drag orbit, right/middle drag pan, wheel zoom, R reset, S screenshot,\n"
    "W proxy wireframe, C key-view cameras (blended ones highlighted), H stats, P clip-plane panel,\n"
    "D depth correction (assets with depth planes), B bicubic key-view lookups, Esc quit.\n"
    "Assets baked with `ibvr-bake bake --editable` can be re-cut in the clip-plane panel (or with\n"
    "--clip, before the first frame); the stats overlay\n"
    "says how long the re-cut took.";

// 0: parsed; otherwise the exit code (--help, or a usage error already reported).
int parseOptions(int argc, char** argv, Options* o, bool* done) {
    CLI::App app{kAbout};
    app.add_option("asset", o->asset, "the .olf asset")->required();
    ibvr::cli::CameraOptionSet set;
    set.views = false;
    set.size_help = "window size WxH (default: the camera's, or 768x768)";
    ibvr::cli::addCameraOptions(app, &o->camera, set);
    app.add_option("--background", o->background, "background colour R,G,B in [0,1]")->capture_default_str();
    app.add_option("--screenshot", o->screenshot,
                   "render the first frame, save it as PNG (RGB over the background), exit");
    app.add_option("--gl", o->gl, "context: auto (GLES 3.0, else GL 3.3 core), es or core")->capture_default_str();
    app.add_option("--texture-cap-mb", o->texture_cap_mb, "GPU memory cap for key views in MB (0: all resident)");
    app.add_option("--views-per-vertex", o->views_per_vertex,
                   "key views blended per proxy vertex, 1..4 (default 4: the four around the eye; 3 is "
                   "about 20 % faster, docs/benchmarks.md)")
        ->check(CLI::Range(1u, 4u));
    app.add_flag("--no-vsync", o->no_vsync, "do not wait for vertical sync");
    app.add_option("--clip", o->clips,
                   "re-cut an --editable asset with the clip plane A,B,C,D (keeps A*x+B*y+C*z+D >= 0) before the "
                   "first frame; repeatable; write --clip=-1,0,0,0 when A < 0")
        ->allow_extra_args(false);
    *done = true;
    try {
        app.parse(argc, argv);
    } catch (const CLI::CallForHelp& e) {
        return app.exit(e);
    } catch (const CLI::ParseError& e) {
        return fail(e.what());
    }
    if (o->gl != "auto" && o->gl != "es" && o->gl != "core") return fail("--gl: must be auto, es or core");
    *done = false;
    return 0;
}

// Comma-separated numbers, exactly `count` of them, all finite.
bool parseFloats(const std::string& text, size_t count, double* out) {
    const std::vector<std::string_view> parts = ibvr::formats::text::split(text, ",", false);
    if (parts.size() != count) return false;
    for (size_t i = 0; i < count; ++i)
        if (!ibvr::formats::text::parseDouble(parts[i], &out[i])) return false;
    return true;
}

Status parseLooks(const Options& o, Viewer* v, std::vector<Plane>* planes) {
    double bg[3];
    if (!parseFloats(o.background, 3, bg))
        return Status::error("--background: expected R,G,B (three numbers in [0,1])");
    for (int i = 0; i < 3; ++i) v->background[i] = float(std::clamp(bg[i], 0.0, 1.0));
    for (const std::string& c : o.clips) {
        Plane p{};
        if (!parseFloats(c, 4, p.data()) || !(p[0] != 0 || p[1] != 0 || p[2] != 0))
            return Status::error("--clip: expected A,B,C,D (four numbers, A,B,C not all zero), got '" + c + "'");
        planes->push_back(p);
    }
    return Status::success();
}

// The camera given, else the asset's first key camera (with --fov/--ortho/--size applied).
Status startCamera(const Options& o, Viewer& v, ibvr::formats::Camera* start) {
    ibvr_camera first{};
    if (v.info.view_count == 0 || ibvr_asset_get_camera(v.asset, 0, &first) != IBVR_SUCCESS)
        return Status::error(v.asset_name + ": asset has no key views");
    uint32_t w = std::max(first.width, 768u), h = std::max(first.height, 768u);
    if (!o.camera.size.empty()) {
        if (Status s = ibvr::formats::parseSize(o.camera.size, &w, &h); !s.ok())
            return Status::error("--size: expected WxH, e.g. 512x512");
        if (w > 16384 || h > 16384) return Status::error("--size: at most 16384x16384");
    }
    if (ibvr::cli::hasCamera(o.camera)) {
        if (Status s = ibvr::cli::parseCamera(o.camera, w, h, start); !s.ok()) return s;
    } else {
        *start = ibvr::samples::fromIbvrCamera(first);
        start->width = w;
        start->height = h;
        if (o.camera.ortho > 0) start->ortho_height = o.camera.ortho;
        if (o.camera.fov > 0) start->fov_deg = o.camera.fov;
    }
    v.camera = v.home = fromCamera(*start);
    glm::dvec3 extent(0);
    for (int i = 0; i < 3; ++i) extent[i] = double(v.info.bounds_max[i]) - double(v.info.bounds_min[i]);
    const double radius = 0.5 * glm::length(extent);
    v.min_distance = std::max(radius * 0.05, 1e-6);
    v.max_distance = std::max(radius * 50.0, glm::length(v.camera.eye - v.camera.at) * 4);
    return Status::success();
}

// Opens the asset (before any window: a bad file fails fast and clearly), re-cuts it for --clip and
// places the start camera.
Status openAndFrame(const Options& o, Viewer& v, ibvr::formats::Camera* start) {
    std::vector<Plane> planes;
    if (Status s = parseLooks(o, &v, &planes); !s.ok()) return s;
    ibvr_error err{};
    if (ibvr_asset_open_file(o.asset.c_str(), nullptr, &v.asset, &err) != IBVR_SUCCESS)
        return Status::error(err.message);
    ibvr_asset_get_info(v.asset, &v.info);
    v.asset_name = o.asset;
    // The panel's plane moves through the asset's box, as the asset was opened.
    double r2 = 0;
    for (int i = 0; i < 3; ++i) {
        v.clip.centre[i] = 0.5 * (double(v.info.bounds_min[i]) + double(v.info.bounds_max[i]));
        r2 += std::pow(double(v.info.bounds_max[i]) - double(v.info.bounds_min[i]), 2);
    }
    v.clip.radius = std::max(0.5 * std::sqrt(r2), 1e-6);
    if (!planes.empty())
        if (Status s = recutBeforeFirstFrame(v, planes); !s.ok()) return s;
    return startCamera(o, v, start);
}

void initImGui(Viewer& v) {
    IMGUI_CHECKVERSION();
    ImGui::CreateContext();
    ImGui::GetIO().IniFilename = nullptr;
    ImGui::StyleColorsDark();
    float xscale = 1, yscale = 1;
    glfwGetWindowContentScale(v.window, &xscale, &yscale);
    if (xscale > 1) ImGui::GetStyle().ScaleAllSizes(xscale), ImGui::GetIO().FontGlobalScale = xscale;
    ImGui_ImplGlfw_InitForOpenGL(v.window, false);
    ImGui_ImplOpenGL3_Init(v.overlay.glsl_version.c_str());
    installCallbacks(&v);
}

Status createRenderer(const Options& o, Viewer& v) {
    ibvr_renderer_create_info& rinfo = v.rinfo;
    rinfo.struct_size = sizeof rinfo;
    rinfo.views_per_vertex = o.views_per_vertex;
    rinfo.get_proc_address = reinterpret_cast<ibvr_get_proc_address_fn>(glfwGetProcAddress);
    rinfo.texture_memory_cap = uint64_t(std::max(o.texture_cap_mb, 0)) << 20;
    // Interactive: never stall a frame on a burst of uploads; the screenshot wants the exact image.
    rinfo.max_uploads_per_draw = o.screenshot.empty() ? 8 : 0;
    rinfo.log.fn = [](void*, ibvr_log_level level, const char* message) {
        std::fprintf(stderr, "ibvr-view: %s: %s\n", level >= IBVR_LOG_ERROR ? "error" : "warning", message);
    };
    rinfo.log.min_level = IBVR_LOG_WARNING;
    ibvr_error err{};
    if (ibvr_renderer_create(v.asset, &rinfo, &v.renderer, &err) != IBVR_SUCCESS) return Status::error(err.message);
    if (std::string oerr; !v.overlay.init(v.asset, &oerr)) return Status::error("overlay: " + oerr);
    return Status::success();
}

// The host's part of a frame after the light field: overlays and panels.
void drawOverlays(Viewer& v, const ibvr_view& view, double fps, double frame_ms) {
    ibvr_frame_stats stats{};
    stats.struct_size = sizeof stats;
    ibvr_renderer_get_stats(v.renderer, &stats);
    std::vector<uint32_t> used(v.info.view_count);
    uint32_t used_count = 0;
    ibvr_renderer_get_used_views(v.renderer, used.data(), uint32_t(used.size()), &used_count);
    used.resize(std::min<uint32_t>(used_count, uint32_t(used.size())));
    v.overlay.draw(view.view, view.projection, v.show_wireframe, v.show_cameras, used);
    if (v.clip.open) checkRecutSource(v);
    if (v.clip.open && v.clip.use_plane && v.recut_unavailable.empty()) {
        const Plane p = v.clip.plane();
        v.overlay.drawPlane(view.view, view.projection, p.data(), v.clip.centre, v.clip.radius);
    }
    ImGui_ImplOpenGL3_NewFrame();
    ImGui_ImplGlfw_NewFrame();
    ImGui::NewFrame();
    if (v.show_stats) drawStatsWindow(v, stats, fps, frame_ms);
    if (v.clip.open) drawClipPanel(v);
    ImGui::Render();
    ImGui_ImplOpenGL3_RenderDrawData(ImGui::GetDrawData());
}

// One frame. Returns false when the loop ends (`*exit_code` says how).
bool frame(const Options& o, Viewer& v, double fps, double frame_ms, int* exit_code) {
    int fbw = 0, fbh = 0;
    glfwGetFramebufferSize(v.window, &fbw, &fbh);
    if (fbw <= 0 || fbh <= 0) {  // minimised
        glfwWaitEvents();
        return true;
    }
    glViewport(0, 0, fbw, fbh);
    glDisable(GL_SCISSOR_TEST);
    glClearColor(v.background[0], v.background[1], v.background[2], 1.0f);
    glClearDepthf(1.0f);
    glDepthMask(GL_TRUE);
    glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);

    ibvr_camera c = ibvr::samples::toIbvrCamera(toCamera(v.camera, uint32_t(fbw), uint32_t(fbh)));
    double znear = 0.01, zfar = 100;
    ibvr_asset_depth_range(v.asset, &c, &znear, &zfar);
    ibvr_view view{};
    if (!v.depth_correction) view.flags |= IBVR_DRAW_NO_DEPTH_CORRECTION;
    if (v.cubic) view.flags |= IBVR_DRAW_CUBIC;
    if (ibvr_camera_matrices(&c, znear, zfar, view.view, view.projection) != IBVR_SUCCESS) {
        v.camera = v.home;  // a degenerate camera can only come from extreme input; recover
        return true;
    }
    while (glGetError() != GL_NO_ERROR) {
    }
    const auto t0 = std::chrono::steady_clock::now();
    const ibvr_result r = ibvr_renderer_draw(v.renderer, &view);
    v.last_draw_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    if (r != IBVR_SUCCESS) {
        *exit_code = fail(std::string("draw failed: ") + ibvr_result_string(r));
        return false;
    }
    std::string error;
    if (!o.screenshot.empty()) {
        glFinish();
        if (!saveScreenshot(fbw, fbh, o.screenshot, &error)) *exit_code = fail(error);
        return false;
    }
    if (v.want_screenshot) {  // the light field over the background, without overlays
        v.want_screenshot = false;
        if (saveScreenshot(fbw, fbh, v.screenshot_path, &error))
            std::fprintf(stderr, "ibvr-view: saved %s\n", v.screenshot_path.c_str());
        else
            std::fprintf(stderr, "ibvr-view: %s\n", error.c_str());
    }
    drawOverlays(v, view, fps, frame_ms);
    glfwSwapBuffers(v.window);
    return true;
}

int runLoop(const Options& o, Viewer& v) {
    int exit_code = 0;
    auto last = std::chrono::steady_clock::now();
    double fps = 0, frame_ms = 0;
    while (!glfwWindowShouldClose(v.window)) {
        glfwPollEvents();
        if (!finishRecut(v)) return fail(v.recut_error);  // a finished re-cut is swapped in between frames
        if (!frame(o, v, fps, frame_ms, &exit_code)) break;
        const auto now = std::chrono::steady_clock::now();
        const double dt = std::chrono::duration<double>(now - last).count();
        last = now;
        frame_ms = frame_ms == 0 ? dt * 1e3 : 0.9 * frame_ms + 0.1 * dt * 1e3;
        fps = frame_ms > 0 ? 1e3 / frame_ms : 0;
    }
    return exit_code;
}

}  // namespace

int main(int argc, char** argv) {
    Options o;
    bool done = false;
    if (const int rc = parseOptions(argc, argv, &o, &done); done) return rc;
    Viewer v;
    ibvr::formats::Camera start;
    if (Status s = openAndFrame(o, v, &start); !s.ok()) {
        ibvr_asset_destroy(v.asset);
        return fail(s.message);
    }
    if (!glfwInit()) {
        ibvr_asset_destroy(v.asset);
        const char* desc = nullptr;
        glfwGetError(&desc);
        return fail(std::string("cannot initialise GLFW (is there a display?): ") + (desc ? desc : "unknown error"));
    }
    std::string error;
    if (!createWindow(o, int(start.width), int(start.height), &v, &error)) {
        ibvr_asset_destroy(v.asset);
        ibvr::samples::keepLibrariesMappedForLeakCheck();  // glfwTerminate unloads libGL
        glfwTerminate();
        return fail(error);
    }
    glfwSwapInterval(o.no_vsync || !o.screenshot.empty() ? 0 : 1);
    initImGui(v);
    int exit_code = 0;
    if (Status s = createRenderer(o, v); !s.ok())
        exit_code = fail(s.message);
    else
        exit_code = runLoop(o, v);

    cancelRecut(v);  // quitting during a re-cut: stop it and wait (it holds v.source)
    v.overlay.destroy();
    ibvr_renderer_destroy(v.renderer);
    ImGui_ImplOpenGL3_Shutdown();
    ImGui_ImplGlfw_Shutdown();
    ImGui::DestroyContext();
    glfwDestroyWindow(v.window);
    ibvr::samples::keepLibrariesMappedForLeakCheck();  // glfwTerminate unloads libGL
    glfwTerminate();
    ibvr_asset_destroy(v.asset);
    return exit_code;
}
