// samples/view/main.cpp: ibvr-view, the GLFW viewer. The runtime draws into the window's GL context
// exactly as it would into any host app: the viewer owns the window, the context, the clear colour
// and its own overlays (proxy wireframe, key-view cameras, stats), and calls ibvr_renderer_draw.
//
//   ibvr-view ASSET.olf [CAMERA] [--background R,G,B] [--screenshot FILE.png] [--clip A,B,C,D ...]
//
// Controls: left drag orbit, right/middle drag pan, wheel zoom, R reset, S screenshot, W proxy
// wireframe, C key-view cameras, H stats overlay, P clip-plane panel, D depth correction, Esc/Q quit.
//
// Re-cutting (assets baked with --editable): the clip panel places a plane; "Re-cut" runs
// ibvr::baker::recutAsset on a worker thread (it needs no GL), which hands back finished asset
// bytes; between two frames the main thread, which owns the GL context, opens them with
// ibvr_asset_open_memory, creates a renderer for them and drops the old pair.
#include "camera_convert.h"
#include "keep_libraries_mapped.h"
#include "orbit_camera.h"
#include "view_overlay.h"

#include <ibvr/formats/asset.h>
#include <ibvr/formats/asset_writer.h>
#include <ibvr/formats/asset_reader.h>
#include <ibvr/formats/rayslices.h>
#include <ibvr/ibvr.h>
#if IBVR_VIEW_RECUT
#include <ibvr/baker/recut.h>
#endif

#include <CLI/CLI.hpp>
#define GLFW_INCLUDE_NONE
#include <GLFW/glfw3.h>
#include <GLES3/gl3.h>
#include <imgui.h>
#include <backends/imgui_impl_glfw.h>
#include <backends/imgui_impl_opengl3.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <mutex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

namespace {

using ibvr::view::OrbitCamera;

int fail(const std::string& message) {
    std::fprintf(stderr, "ibvr-view: %s\n", message.c_str());
    return 1;
}

bool parseFloats(const std::string& text, int count, double* out) {
    std::stringstream ss(text);
    std::string item;
    int n = 0;
    while (std::getline(ss, item, ',')) {
        if (n == count) return false;
        char* end = nullptr;
        out[n] = std::strtod(item.c_str(), &end);
        if (item.empty() || *end != 0 || !std::isfinite(out[n])) return false;
        ++n;
    }
    return n == count;
}

struct Options {
    std::string asset;
    std::string eye, at, up, size, background = "0.1,0.1,0.12", screenshot;
    double fov = -1, ortho = 0;
    std::string gl = "auto";
    int texture_cap_mb = 0;
    bool no_vsync = false;
    std::vector<std::string> clips;
};

using Plane = std::array<double, 4>;

// A re-cut in flight: the worker writes progress and, last, the result; the main thread polls.
struct RecutJob {
    std::thread thread;
    std::atomic<bool> cancel{false}, finished{false};
    std::mutex mutex;  // guards stage, done, total
    std::string stage = "proxy";
    uint64_t done = 0, total = 1;
    std::vector<Plane> planes;
    std::vector<uint8_t> result;  // asset bytes (display-only: no ray slices)
    ibvr::formats::Status status;
    double seconds = 0;
};

// The clip-plane panel: the normal by two angles (or an axis preset), the offset from the centre
// of the asset's box along it, and which side is kept.
struct ClipPanel {
    bool open = false;
    bool use_plane = true;  // off: re-cut without planes (the unclipped asset)
    float azimuth = 0, elevation = 0;  // degrees; azimuth from +x toward +y, elevation toward +z
    float offset = 0;                  // world units from the box centre along the normal
    bool flip = false;                 // keep the other side
    double centre[3] = {0, 0, 0};
    double radius = 1;
    Plane plane() const {
        const double az = azimuth * M_PI / 180, el = elevation * M_PI / 180;
        const double n[3] = {std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el)};
        const double s = flip ? -1 : 1;
        const double d = -(n[0] * centre[0] + n[1] * centre[1] + n[2] * centre[2] + offset);
        return {s * n[0], s * n[1], s * n[2], s * d};
    }
};

struct Viewer {
    GLFWwindow* window = nullptr;
    ibvr_asset* asset = nullptr;
    ibvr_renderer* renderer = nullptr;
    ibvr::view::Overlay overlay;
    OrbitCamera camera, home;
    double min_distance = 0.01, max_distance = 1e6;
    float background[3] = {0.1f, 0.1f, 0.12f};
    bool show_wireframe = false, show_cameras = false, show_stats = true;
    bool depth_correction = true;  // off: IBVR_DRAW_NO_DEPTH_CORRECTION (compare the ghosting)
    bool dragging_orbit = false, dragging_pan = false;
    double last_x = 0, last_y = 0;
    int screenshot_counter = 0;
    bool want_screenshot = false;
    std::string screenshot_path;
    std::string gl_description;
    double last_draw_ms = 0;
    ibvr_asset_info info{};
    // Re-cutting: the editable asset as opened (the worker reads it while a job runs, the main thread
    // only when none does), why re-cutting is off ("" when it is on), the job and its outcome.
    std::string asset_name;
    ibvr::formats::AssetReader source;
    std::string recut_unavailable;
    ClipPanel clip;
    std::unique_ptr<RecutJob> job;
    std::vector<Plane> planes;  // of the asset now shown (after a re-cut)
    double last_recut_seconds = -1;
    std::string recut_error;
    ibvr_renderer_create_info rinfo{};
};

std::string nextScreenshotName(Viewer& v) {
    for (;;) {
        char name[64];
        std::snprintf(name, sizeof name, "ibvr-view-%04d.png", v.screenshot_counter++);
        if (!std::filesystem::exists(name)) return name;
    }
}

// Reads back the default framebuffer (RGB over the opaque background) and writes it as PNG.
bool saveScreenshot(int width, int height, const std::string& path, std::string* error) {
    std::vector<uint8_t> pixels(size_t(width) * size_t(height) * 4);
    glPixelStorei(GL_PACK_ALIGNMENT, 1);
    glReadPixels(0, 0, width, height, GL_RGBA, GL_UNSIGNED_BYTE, pixels.data());
    ibvr::formats::ImageRGBA image;
    image.width = uint32_t(width);
    image.height = uint32_t(height);
    image.rgba.resize(pixels.size());
    for (int j = 0; j < height; ++j) {
        // GL's row 0 is the bottom; the image's row 0 is the top.
        const uint8_t* src = &pixels[size_t(height - 1 - j) * size_t(width) * 4];
        float* dst = &image.rgba[size_t(j) * size_t(width) * 4];
        for (int i = 0; i < width; ++i) {
            for (int c = 0; c < 3; ++c) dst[4 * i + c] = float(src[4 * i + c]) / 255.0f;
            dst[4 * i + 3] = 1.0f;  // the window is opaque: the background is already in
        }
    }
    const float black[3] = {0, 0, 0};
    ibvr::formats::Status s = ibvr::formats::writePngOver(path, image, black);
    if (!s.ok()) *error = s.message;
    return s.ok();
}

void onScroll(GLFWwindow* w, double, double dy) {
    auto* v = static_cast<Viewer*>(glfwGetWindowUserPointer(w));
    if (ImGui::GetIO().WantCaptureMouse) return;
    v->camera = ibvr::view::zoom(v->camera, dy, v->min_distance, v->max_distance);
}

void onMouseButton(GLFWwindow* w, int button, int action, int) {
    auto* v = static_cast<Viewer*>(glfwGetWindowUserPointer(w));
    if (action == GLFW_PRESS && ImGui::GetIO().WantCaptureMouse) return;
    glfwGetCursorPos(w, &v->last_x, &v->last_y);
    bool down = action == GLFW_PRESS;
    if (button == GLFW_MOUSE_BUTTON_LEFT) v->dragging_orbit = down;
    if (button == GLFW_MOUSE_BUTTON_RIGHT || button == GLFW_MOUSE_BUTTON_MIDDLE) v->dragging_pan = down;
}

void onCursor(GLFWwindow* w, double x, double y) {
    auto* v = static_cast<Viewer*>(glfwGetWindowUserPointer(w));
    double dx = x - v->last_x, dy = y - v->last_y;
    v->last_x = x;
    v->last_y = y;
    if (v->dragging_orbit) v->camera = ibvr::view::orbit(v->camera, dx, dy);
    if (v->dragging_pan) {
        int ww = 0, wh = 0;
        glfwGetWindowSize(w, &ww, &wh);  // cursor deltas are in window (not framebuffer) units
        v->camera = ibvr::view::pan(v->camera, dx, dy, double(std::max(wh, 1)));
    }
}

void onKey(GLFWwindow* w, int key, int, int action, int) {
    auto* v = static_cast<Viewer*>(glfwGetWindowUserPointer(w));
    if (action != GLFW_PRESS || ImGui::GetIO().WantCaptureKeyboard) return;
    switch (key) {
    case GLFW_KEY_R: v->camera = v->home; break;
    case GLFW_KEY_S: v->want_screenshot = true; v->screenshot_path = nextScreenshotName(*v); break;
    case GLFW_KEY_W: v->show_wireframe = !v->show_wireframe; break;
    case GLFW_KEY_C: v->show_cameras = !v->show_cameras; break;
    case GLFW_KEY_H: v->show_stats = !v->show_stats; break;
    case GLFW_KEY_P: v->clip.open = !v->clip.open; break;
    case GLFW_KEY_D: v->depth_correction = !v->depth_correction; break;
    case GLFW_KEY_ESCAPE:
    case GLFW_KEY_Q: glfwSetWindowShouldClose(w, GLFW_TRUE); break;
    default: break;
    }
}

bool createWindow(const Options& o, int width, int height, Viewer* v, std::string* error) {
    glfwWindowHint(GLFW_SCALE_TO_MONITOR, GLFW_TRUE);
    glfwWindowHint(GLFW_SRGB_CAPABLE, GLFW_FALSE);
    glfwWindowHint(GLFW_ALPHA_BITS, 8);
    glfwWindowHint(GLFW_DEPTH_BITS, 24);
    if (!o.screenshot.empty()) glfwWindowHint(GLFW_RESIZABLE, GLFW_FALSE);
    struct Attempt { const char* name; int api, major, minor, profile; const char* glsl; };
    const Attempt attempts[] = {
        {"OpenGL ES 3.0", GLFW_OPENGL_ES_API, 3, 0, 0, "#version 300 es"},
        {"OpenGL 3.3 core", GLFW_OPENGL_API, 3, 3, GLFW_OPENGL_CORE_PROFILE, "#version 330 core"},
    };
    for (const Attempt& a : attempts) {
        if (o.gl == "es" && a.api != GLFW_OPENGL_ES_API) continue;
        if (o.gl == "core" && a.api != GLFW_OPENGL_API) continue;
        glfwWindowHint(GLFW_CLIENT_API, a.api);
        glfwWindowHint(GLFW_CONTEXT_VERSION_MAJOR, a.major);
        glfwWindowHint(GLFW_CONTEXT_VERSION_MINOR, a.minor);
        glfwWindowHint(GLFW_OPENGL_PROFILE, a.profile ? a.profile : GLFW_OPENGL_ANY_PROFILE);
        glfwWindowHint(GLFW_OPENGL_FORWARD_COMPAT, a.profile ? GLFW_TRUE : GLFW_FALSE);
        std::string title = "ibvr-view: " + std::filesystem::path(o.asset).filename().string();
        v->window = glfwCreateWindow(width, height, title.c_str(), nullptr, nullptr);
        if (!v->window) continue;
        glfwMakeContextCurrent(v->window);
        v->gl_description = std::string(a.name) + " (" + reinterpret_cast<const char*>(glGetString(GL_RENDERER)) + ")";
        v->overlay.glsl_version = a.glsl;
        return true;
    }
    const char* desc = nullptr;
    glfwGetError(&desc);
    *error = std::string("cannot create a GL window (") + (desc ? desc : "no GLES 3.0 or GL 3.3 context") + ")";
    return false;
}

std::string planesText(const std::vector<Plane>& planes) {
    if (planes.empty()) return "none";
    std::string out;
    for (const Plane& p : planes) {
        char buf[128];
        std::snprintf(buf, sizeof buf, "%s%.4g,%.4g,%.4g,%.4g", out.empty() ? "" : "  ", p[0], p[1], p[2], p[3]);
        out += buf;
    }
    return out;
}

void drawStatsWindow(Viewer& v, const ibvr_frame_stats& stats, double fps, double frame_ms) {
    ImGui::SetNextWindowPos(ImVec2(8, 8), ImGuiCond_Always);
    ImGui::SetNextWindowBgAlpha(0.6f);
    ImGui::Begin("stats", nullptr,
                 ImGuiWindowFlags_NoDecoration | ImGuiWindowFlags_AlwaysAutoResize | ImGuiWindowFlags_NoFocusOnAppearing |
                     ImGuiWindowFlags_NoNav | ImGuiWindowFlags_NoMove);
    ImGui::Text("%.1f fps  %.2f ms/frame  (ibvr draw %.2f ms)", fps, frame_ms, v.last_draw_ms);
    ImGui::Text("%s", v.gl_description.c_str());
    ImGui::Separator();
    ImGui::Text("views %u  vertices %u  triangles %u  bsp nodes %u", v.info.view_count, v.info.vertex_count,
                v.info.triangle_count, v.info.bsp_node_count);
    ImGui::Text("asset %.1f MB, key views %.1f MB on GPU if all resident", double(v.info.file_bytes) / 1e6,
                double(v.info.key_view_texture_bytes) / 1e6);
    ImGui::Text("drawn: %u triangles, %u views blended", stats.triangles_drawn, stats.views_used);
    if (v.last_recut_seconds >= 0)
        ImGui::Text("re-cut: %.1f s  (clip planes: %s)", v.last_recut_seconds, planesText(v.planes).c_str());
    else if (v.job)
        ImGui::TextUnformatted("re-cut: running...");
    ImGui::Text("resident %u / %u slots (%.1f MB)  uploads %u  fallbacks %u  failed %u", stats.resident_views,
                stats.slot_count, double(stats.texture_bytes) / 1e6, stats.uploads, stats.fallbacks,
                stats.failed_views);
    ImGui::Separator();
    ImGui::Checkbox("proxy wireframe (W)", &v.show_wireframe);
    ImGui::Checkbox("key-view cameras (C)", &v.show_cameras);
    ImGui::Checkbox("clip plane panel (P)", &v.clip.open);
    ImGui::Checkbox("depth correction (D)", &v.depth_correction);
    ImGui::ColorEdit3("background", v.background, ImGuiColorEditFlags_NoInputs);
    ImGui::TextDisabled("drag: orbit | right/middle drag: pan | wheel: zoom | R reset | S screenshot | P clip | H hide");
    ImGui::End();
}


#if IBVR_VIEW_RECUT
// Starts a re-cut of v.source on a worker thread. The worker touches only the job and v.source.
void startRecut(Viewer& v, std::vector<Plane> planes) {
    auto job = std::make_unique<RecutJob>();
    job->planes = std::move(planes);
    RecutJob* j = job.get();
    const ibvr::formats::AssetReader* source = &v.source;
    const std::string name = v.asset_name;
    j->thread = std::thread([j, source, name] {
        const auto t0 = std::chrono::steady_clock::now();
        ibvr::baker::RecutParams p;
        p.clip = j->planes;
        p.keep_ray_slices = false;  // the viewer keeps the editable source; the result only shows
        p.zstd_level = 1;           // bytes that live only in memory: fastest
        p.cancel = &j->cancel;
        p.progress = [j](const char* stage, uint64_t d, uint64_t n) {
            std::lock_guard<std::mutex> lock(j->mutex);
            j->stage = stage;
            j->done = d;
            j->total = std::max<uint64_t>(n, 1);
        };
        ibvr::formats::AssetData asset;
        ibvr::formats::Status s = ibvr::baker::recutAsset(*source, name, p, &asset, nullptr);
        std::vector<uint8_t> bytes;
        if (s.ok()) {
            p.progress("encode", 0, 1);
            s = ibvr::formats::encodeAsset(asset, &bytes, 1);
        }
        j->seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        j->status = s;
        j->result = std::move(bytes);
        j->finished = true;
        glfwPostEmptyEvent();  // wake a main loop that waits for events
    });
    v.recut_error.clear();
    v.job = std::move(job);
}
#endif

// Main thread, between frames: takes a finished job's asset and swaps it in (asset, renderer,
// overlays), or keeps the old one and records the error. Returns false only when the GL side of
// the swap failed so badly that the viewer cannot go on.
bool finishRecut(Viewer& v) {
    if (!v.job || !v.job->finished) return true;
    std::unique_ptr<RecutJob> job = std::move(v.job);
    job->thread.join();
    if (!job->status.ok()) {
        v.recut_error = job->status.message;
        std::fprintf(stderr, "ibvr-view: re-cut: %s\n", job->status.message.c_str());
        return true;
    }
    ibvr_error err{};
    ibvr_asset* asset = nullptr;
    ibvr_renderer* renderer = nullptr;
    ibvr::formats::AssetReader reader;
    const std::string name = v.asset_name + " (re-cut)";
    if (ibvr_asset_open_memory(job->result.data(), job->result.size(), name.c_str(), nullptr, &asset, &err) !=
        IBVR_SUCCESS) {
        v.recut_error = err.message;
        return true;
    }
    if (ibvr::formats::Status s = reader.openMemory(job->result.data(), job->result.size(), name); !s.ok()) {
        v.recut_error = s.message;
        ibvr_asset_destroy(asset);
        return true;
    }
    if (v.window && ibvr_renderer_create(asset, &v.rinfo, &renderer, &err) != IBVR_SUCCESS) {
        v.recut_error = err.message;
        ibvr_asset_destroy(asset);
        return true;
    }
    if (v.renderer) ibvr_renderer_destroy(v.renderer);
    ibvr_asset_destroy(v.asset);
    v.asset = asset;
    v.renderer = renderer;
    ibvr_asset_get_info(v.asset, &v.info);
    v.planes = job->planes;
    v.last_recut_seconds = job->seconds;
    std::fprintf(stderr, "ibvr-view: re-cut: %.1f s, clip planes: %s\n", job->seconds, planesText(v.planes).c_str());
    if (v.window) {
        v.overlay.destroy();
        std::string oerr;
        if (!v.overlay.init(reader, &oerr)) {
            v.recut_error = "overlay: " + oerr;
            return false;
        }
    }
    return true;
}

void drawClipPanel(Viewer& v) {
    ImGui::SetNextWindowPos(ImVec2(8, 200), ImGuiCond_FirstUseEver);
    ImGui::SetNextWindowBgAlpha(0.75f);
    if (!ImGui::Begin("clip plane (P)", &v.clip.open, ImGuiWindowFlags_AlwaysAutoResize)) {
        ImGui::End();
        return;
    }
    if (!v.recut_unavailable.empty()) {
        ImGui::TextWrapped("Re-cutting is off: %s", v.recut_unavailable.c_str());
        ImGui::End();
        return;
    }
    ClipPanel& c = v.clip;
    const bool busy = v.job != nullptr;
    ImGui::Checkbox("clip plane", &c.use_plane);
    if (c.use_plane) {
        struct Preset { const char* name; float az, el; };
        const Preset presets[] = {{"+X", 0, 0}, {"-X", 180, 0}, {"+Y", 90, 0}, {"-Y", -90, 0}, {"+Z", 0, 90}, {"-Z", 0, -90}};
        for (const Preset& p : presets) {
            if (ImGui::Button(p.name)) c.azimuth = p.az, c.elevation = p.el;
            ImGui::SameLine();
        }
        ImGui::TextUnformatted("normal");
        ImGui::SliderFloat("azimuth", &c.azimuth, -180, 180, "%.1f deg");
        ImGui::SliderFloat("elevation", &c.elevation, -90, 90, "%.1f deg");
        ImGui::SliderFloat("offset", &c.offset, float(-c.radius), float(c.radius), "%.3g");
        ImGui::Checkbox("keep the other side", &c.flip);
        const Plane p = c.plane();
        ImGui::Text("--clip=%.4g,%.4g,%.4g,%.4g", p[0], p[1], p[2], p[3]);
    }
    ImGui::BeginDisabled(busy);
    if (ImGui::Button(c.use_plane ? "Re-cut" : "Re-cut without planes")) {
#if IBVR_VIEW_RECUT
        startRecut(v, c.use_plane ? std::vector<Plane>{c.plane()} : std::vector<Plane>{});
#endif
    }
    ImGui::EndDisabled();
    if (busy) {
        std::string stage;
        uint64_t done = 0, total = 1;
        {
            std::lock_guard<std::mutex> lock(v.job->mutex);
            stage = v.job->stage;
            done = v.job->done;
            total = v.job->total;
        }
        char label[96];
        std::snprintf(label, sizeof label, "%s %llu/%llu", stage.c_str(), static_cast<unsigned long long>(done),
                      static_cast<unsigned long long>(total));
        ImGui::SameLine();
        if (ImGui::Button("Cancel")) v.job->cancel = true;
        ImGui::ProgressBar(float(double(done) / double(total)), ImVec2(260, 0), label);
    }
    ImGui::Text("shown: %s", planesText(v.planes).c_str());
    if (v.last_recut_seconds >= 0) ImGui::Text("last re-cut: %.1f s", v.last_recut_seconds);
    if (!v.recut_error.empty()) ImGui::TextWrapped("re-cut failed: %s", v.recut_error.c_str());
    ImGui::End();
}

} // namespace

int main(int argc, char** argv) {
    Options o;
    CLI::App app{"ibvr-view: shows an opacity light field asset (.olf) in a window.\n"
                 "  ibvr-view ASSET.olf [CAMERA] [--background R,G,B] [--screenshot FILE.png] [--clip A,B,C,D ...]\n"
                 "CAMERA is --eye X,Y,Z --at X,Y,Z --up X,Y,Z [--fov DEG | --ortho H] [--size WxH];\n"
                 "without it the view starts at the asset's first key camera.\n"
                 "Controls: left drag orbit, right/middle drag pan, wheel zoom, R reset, S screenshot,\n"
                 "W proxy wireframe, C key-view cameras (blended ones highlighted), H stats, P clip-plane panel,\n"
                 "D depth correction (assets with depth planes), "
                 "Esc quit. Assets baked with `ibvr-bake bake --editable` can be re-cut in the clip-plane panel\n"
                 "(or with --clip, before the first frame); the stats overlay says how long the re-cut took."};
    app.add_option("asset", o.asset, "the .olf asset")->required();
    app.add_option("--eye", o.eye, "camera position X,Y,Z");
    app.add_option("--at", o.at, "look-at point X,Y,Z");
    app.add_option("--up", o.up, "up vector X,Y,Z");
    app.add_option("--fov", o.fov, "full vertical field of view, degrees (default 30)");
    app.add_option("--ortho", o.ortho, "orthographic: full view height in world units");
    app.add_option("--size", o.size, "window size WxH (default: the camera's, or 768x768)");
    app.add_option("--background", o.background, "background colour R,G,B in [0,1]")->capture_default_str();
    app.add_option("--screenshot", o.screenshot, "render the first frame, save it as PNG (RGB over the background), exit");
    app.add_option("--gl", o.gl, "context: auto (GLES 3.0, else GL 3.3 core), es or core")->capture_default_str();
    app.add_option("--texture-cap-mb", o.texture_cap_mb, "GPU memory cap for key views in MB (0: all resident)");
    app.add_flag("--no-vsync", o.no_vsync, "do not wait for vertical sync");
    app.add_option("--clip", o.clips,
                   "re-cut an --editable asset with the clip plane A,B,C,D (keeps A*x+B*y+C*z+D >= 0) before the "
                   "first frame; repeatable; write --clip=-1,0,0,0 when A < 0")
        ->allow_extra_args(false);
    try {
        app.parse(argc, argv);
    } catch (const CLI::CallForHelp& e) {
        return app.exit(e);
    } catch (const CLI::ParseError& e) {
        return fail(e.what());
    }
    if (o.gl != "auto" && o.gl != "es" && o.gl != "core") return fail("--gl: must be auto, es or core");

    Viewer v;
    double bg[3];
    if (!parseFloats(o.background, 3, bg)) return fail("--background: expected R,G,B (three numbers in [0,1])");
    for (int i = 0; i < 3; ++i) v.background[i] = float(std::clamp(bg[i], 0.0, 1.0));

    std::vector<Plane> clip_planes;
    std::vector<uint8_t> overlay_bytes;
    for (const std::string& c : o.clips) {
        Plane p{};
        if (!parseFloats(c, 4, p.data()) || !(p[0] != 0 || p[1] != 0 || p[2] != 0))
            return fail("--clip: expected A,B,C,D (four numbers, A,B,C not all zero), got '" + c + "'");
        clip_planes.push_back(p);
    }

    // Open (and validate) the asset before any window exists: a bad file fails fast and clearly.
    ibvr_error err{};
    if (ibvr_asset_open_file(o.asset.c_str(), nullptr, &v.asset, &err) != IBVR_SUCCESS) return fail(err.message);
    ibvr_asset_get_info(v.asset, &v.info);
    v.asset_name = o.asset;
    // Proxy mesh and cameras for the overlays; for an editable asset also the re-cut's source.
    ibvr::formats::AssetReader& reader = v.source;
    if (ibvr::formats::Status s = reader.openFile(o.asset); !s.ok()) {
        ibvr_asset_destroy(v.asset);
        return fail(s.message);
    }
#if IBVR_VIEW_RECUT
    v.recut_unavailable = ibvr::baker::recutUnavailableReason(reader);
#else
    v.recut_unavailable = "this ibvr-view was built without the baker (IBVR_BUILD_BAKER=OFF)";
#endif
    {
        // The panel's plane moves through the asset's box, as the asset was opened.
        double r2 = 0;
        for (int i = 0; i < 3; ++i) {
            v.clip.centre[i] = 0.5 * (double(v.info.bounds_min[i]) + double(v.info.bounds_max[i]));
            r2 += std::pow(double(v.info.bounds_max[i]) - double(v.info.bounds_min[i]), 2);
        }
        v.clip.radius = std::max(0.5 * std::sqrt(r2), 1e-6);
    }
    if (!clip_planes.empty()) {
        if (!v.recut_unavailable.empty()) {
            ibvr_asset_destroy(v.asset);
            return fail(o.asset + ": --clip: cannot re-cut: " + v.recut_unavailable);
        }
#if IBVR_VIEW_RECUT
        // Before the first frame, on this thread: the same job the panel runs, waited for.
        startRecut(v, clip_planes);
        v.job->thread.join();
        if (!v.job->status.ok()) {
            const std::string message = v.job->status.message;
            v.job.reset();
            ibvr_asset_destroy(v.asset);
            return fail(message);
        }
        std::unique_ptr<RecutJob> job = std::move(v.job);
        // The window does not exist yet: swap the asset only; renderer and overlays are made below.
        ibvr_asset* asset = nullptr;
        if (ibvr_asset_open_memory(job->result.data(), job->result.size(), (o.asset + " (re-cut)").c_str(), nullptr,
                                   &asset, &err) != IBVR_SUCCESS) {
            ibvr_asset_destroy(v.asset);
            return fail(err.message);
        }
        ibvr_asset_destroy(v.asset);
        v.asset = asset;
        ibvr_asset_get_info(v.asset, &v.info);
        v.planes = job->planes;
        v.last_recut_seconds = job->seconds;
        std::fprintf(stderr, "ibvr-view: re-cut: %.1f s, clip planes: %s\n", job->seconds, planesText(v.planes).c_str());
        overlay_bytes = std::move(job->result);
#endif
    }
    ibvr::formats::AssetReader recut_reader;  // the overlays' view of a re-cut asset
    if (!overlay_bytes.empty()) {
        if (ibvr::formats::Status s = recut_reader.openMemory(overlay_bytes.data(), overlay_bytes.size(), o.asset);
            !s.ok()) {
            ibvr_asset_destroy(v.asset);
            return fail(s.message);
        }
        overlay_bytes = {};
    }
    const ibvr::formats::AssetReader& overlay_reader = recut_reader.keyViewCount() ? recut_reader : reader;

    // Camera: the one given, else the first key camera.
    ibvr_camera first{};
    if (v.info.view_count == 0 || ibvr_asset_get_camera(v.asset, 0, &first) != IBVR_SUCCESS) {
        ibvr_asset_destroy(v.asset);
        return fail(o.asset + ": asset has no key views");
    }
    ibvr::formats::Camera start = ibvr::samples::fromIbvrCamera(first);
    start.width = std::max(first.width, 768u);
    start.height = std::max(first.height, 768u);
    bool have_camera = !o.eye.empty() || !o.at.empty() || !o.up.empty();
    if (have_camera) {
        if (o.eye.empty() || o.at.empty() || o.up.empty()) {
            ibvr_asset_destroy(v.asset);
            return fail("a camera needs --eye, --at and --up");
        }
        if (!parseFloats(o.eye, 3, start.eye) || !parseFloats(o.at, 3, start.at) || !parseFloats(o.up, 3, start.up)) {
            ibvr_asset_destroy(v.asset);
            return fail("--eye/--at/--up: expected X,Y,Z");
        }
        start.ortho_height = o.ortho > 0 ? o.ortho : 0;
        start.fov_deg = o.fov > 0 ? o.fov : 30.0;
    } else {
        if (o.ortho > 0) start.ortho_height = o.ortho;
        if (o.fov > 0) start.fov_deg = o.fov;
    }
    if (!o.size.empty()) {
        unsigned w = 0, h = 0;
        char x = 0, extra = 0;
        if (std::sscanf(o.size.c_str(), "%u%c%u%c", &w, &x, &h, &extra) != 3 || x != 'x' || w == 0 || h == 0 ||
            w > 16384 || h > 16384) {
            ibvr_asset_destroy(v.asset);
            return fail("--size: expected WxH, e.g. 512x512");
        }
        start.width = w;
        start.height = h;
    }
    v.camera = v.home = ibvr::view::fromCamera(start);
    float lo[3], hi[3];
    std::copy(v.info.bounds_min, v.info.bounds_min + 3, lo);
    std::copy(v.info.bounds_max, v.info.bounds_max + 3, hi);
    double radius = 0.5 * std::sqrt(double(hi[0] - lo[0]) * (hi[0] - lo[0]) + double(hi[1] - lo[1]) * (hi[1] - lo[1]) +
                                    double(hi[2] - lo[2]) * (hi[2] - lo[2]));
    v.min_distance = std::max(radius * 0.05, 1e-6);
    v.max_distance = std::max(radius * 50.0, glm::length(v.camera.eye - v.camera.at) * 4);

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
    glfwSetWindowUserPointer(v.window, &v);

    IMGUI_CHECKVERSION();
    ImGui::CreateContext();
    ImGui::GetIO().IniFilename = nullptr;
    ImGui::StyleColorsDark();
    float xscale = 1, yscale = 1;
    glfwGetWindowContentScale(v.window, &xscale, &yscale);
    if (xscale > 1) ImGui::GetStyle().ScaleAllSizes(xscale), ImGui::GetIO().FontGlobalScale = xscale;
    ImGui_ImplGlfw_InitForOpenGL(v.window, false);
    ImGui_ImplOpenGL3_Init(v.overlay.glsl_version.c_str());
    // Our callbacks first, then ImGui's (installed with chaining off, so we forward explicitly).
    glfwSetScrollCallback(v.window, [](GLFWwindow* w, double x, double y) {
        ImGui_ImplGlfw_ScrollCallback(w, x, y);
        onScroll(w, x, y);
    });
    glfwSetMouseButtonCallback(v.window, [](GLFWwindow* w, int b, int a, int m) {
        ImGui_ImplGlfw_MouseButtonCallback(w, b, a, m);
        onMouseButton(w, b, a, m);
    });
    glfwSetCursorPosCallback(v.window, onCursor);  // ImGui 1.86 polls the cursor itself
    glfwSetKeyCallback(v.window, [](GLFWwindow* w, int k, int s, int a, int m) {
        ImGui_ImplGlfw_KeyCallback(w, k, s, a, m);
        onKey(w, k, s, a, m);
    });
    glfwSetCharCallback(v.window, ImGui_ImplGlfw_CharCallback);

    ibvr_renderer_create_info& rinfo = v.rinfo;  // kept: a re-cut creates a renderer the same way
    rinfo.get_proc_address = reinterpret_cast<ibvr_get_proc_address_fn>(glfwGetProcAddress);
    rinfo.texture_memory_cap = uint64_t(std::max(o.texture_cap_mb, 0)) << 20;
    // Interactive: never stall a frame on a burst of uploads; the screenshot wants the exact image.
    rinfo.max_uploads_per_draw = o.screenshot.empty() ? 8 : 0;
    rinfo.log.fn = [](void*, ibvr_log_level level, const char* message) {
        std::fprintf(stderr, "ibvr-view: %s: %s\n", level >= IBVR_LOG_ERROR ? "error" : "warning", message);
    };
    rinfo.log.min_level = IBVR_LOG_WARNING;
    int exit_code = 0;
    if (ibvr_renderer_create(v.asset, &rinfo, &v.renderer, &err) != IBVR_SUCCESS) {
        exit_code = fail(err.message);
    } else if (std::string oerr; !v.overlay.init(overlay_reader, &oerr)) {
        exit_code = fail("overlay: " + oerr);
    }

    auto last = std::chrono::steady_clock::now();
    double fps = 0, frame_ms = 0;
    while (exit_code == 0 && !glfwWindowShouldClose(v.window)) {
        glfwPollEvents();
        if (!finishRecut(v)) {  // a finished re-cut is swapped in between frames
            exit_code = fail(v.recut_error);
            break;
        }
        int fbw = 0, fbh = 0;
        glfwGetFramebufferSize(v.window, &fbw, &fbh);
        if (fbw <= 0 || fbh <= 0) {  // minimised
            glfwWaitEvents();
            continue;
        }
        glViewport(0, 0, fbw, fbh);
        glDisable(GL_SCISSOR_TEST);
        glClearColor(v.background[0], v.background[1], v.background[2], 1.0f);
        glClearDepthf(1.0f);
        glDepthMask(GL_TRUE);
        glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);

        ibvr::formats::Camera cam = ibvr::view::toCamera(v.camera, uint32_t(fbw), uint32_t(fbh));
        ibvr_camera c = ibvr::samples::toIbvrCamera(cam);
        double znear = 0.01, zfar = 100;
        ibvr_asset_depth_range(v.asset, &c, &znear, &zfar);
        ibvr_view view{};
        if (!v.depth_correction) view.flags |= IBVR_DRAW_NO_DEPTH_CORRECTION;
        if (ibvr_camera_matrices(&c, znear, zfar, view.view, view.projection) != IBVR_SUCCESS) {
            v.camera = v.home;  // a degenerate camera can only come from extreme input; recover
            continue;
        }
        while (glGetError() != GL_NO_ERROR) {
        }
        auto t0 = std::chrono::steady_clock::now();
        ibvr_result r = ibvr_renderer_draw(v.renderer, &view);
        v.last_draw_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
        if (r != IBVR_SUCCESS) {
            exit_code = fail(std::string("draw failed: ") + ibvr_result_string(r));
            break;
        }
        if (!o.screenshot.empty()) {
            glFinish();
            if (!saveScreenshot(fbw, fbh, o.screenshot, &error)) exit_code = fail(error);
            break;
        }
        if (v.want_screenshot) {  // the light field over the background, without overlays
            v.want_screenshot = false;
            if (saveScreenshot(fbw, fbh, v.screenshot_path, &error))
                std::fprintf(stderr, "ibvr-view: saved %s\n", v.screenshot_path.c_str());
            else
                std::fprintf(stderr, "ibvr-view: %s\n", error.c_str());
        }
        ibvr_frame_stats stats{};
        ibvr_renderer_get_stats(v.renderer, &stats);
        std::vector<uint32_t> used(v.info.view_count);
        uint32_t used_count = 0;
        ibvr_renderer_get_used_views(v.renderer, used.data(), uint32_t(used.size()), &used_count);
        used.resize(std::min<uint32_t>(used_count, uint32_t(used.size())));
        v.overlay.draw(view.view, view.projection, v.show_wireframe, v.show_cameras, used);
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
        glfwSwapBuffers(v.window);

        auto now = std::chrono::steady_clock::now();
        double dt = std::chrono::duration<double>(now - last).count();
        last = now;
        frame_ms = frame_ms == 0 ? dt * 1e3 : 0.9 * frame_ms + 0.1 * dt * 1e3;
        fps = frame_ms > 0 ? 1e3 / frame_ms : 0;
    }

    if (v.job) {  // quitting during a re-cut: stop it and wait (it holds v.source)
        v.job->cancel = true;
        v.job->thread.join();
        v.job.reset();
    }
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
