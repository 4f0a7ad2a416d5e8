// samples/view/viewer.h: the state of ibvr-view and the functions of its parts: input and window
// (view_input.cpp), the ImGui panels (view_panels.cpp), re-cutting (view_recut.cpp) and the frame
// loop (main.cpp). Host-side code: the runtime sees only the GL context and ibvr_renderer_draw.
#pragma once

#include <orbit_camera.h>
#include "camera_options.h"
#include "view_overlay.h"

#include <ibvr/formats/asset_reader.h>
#include <ibvr/ibvr.h>

#include <array>
#include <atomic>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

struct GLFWwindow;

namespace ibvr::view {

struct Options {
    std::string asset;
    cli::CameraOptions camera;
    std::string background = "0.1,0.1,0.12", screenshot;
    std::string gl = "auto";
    int texture_cap_mb = 0;
    uint32_t views_per_vertex = 0;  // 0: the runtime's default (4)
    bool no_vsync = false;
    std::vector<std::string> clips;
};

using Plane = std::array<double, 4>;  // A x + B y + C z + D >= 0 is kept

// A re-cut in flight: the worker writes progress and, last, the result; the main thread polls.
struct RecutJob {
    std::thread thread;
    std::atomic<bool> cancel{false}, finished{false};
    std::mutex mutex;  // guards stage, done, total
    std::string stage = "proxy";
    uint64_t done = 0, total = 1;
    std::vector<Plane> planes;
    std::vector<uint8_t> result;  // asset bytes (display-only: no ray slices)
    formats::Status status;
    double seconds = 0;
    // An asset baked with --depth-from-views: what the re-cut's depth pass did (recutDepthSummary;
    // empty: there was none).
    std::string depth_summary;
};

// The clip-plane panel: the normal by two angles (or an axis preset), the offset from the centre
// of the asset's box along it, and which side is kept.
struct ClipPanel {
    bool open = false;
    bool use_plane = true;             // off: re-cut without planes (the unclipped asset)
    float azimuth = 0, elevation = 0;  // degrees; azimuth from +x toward +y, elevation toward +z
    float offset = 0;                  // world units from the box centre along the normal
    bool flip = false;                 // keep the other side
    double centre[3] = {0, 0, 0};
    double radius = 1;
    Plane plane() const;
};

struct Viewer {
    GLFWwindow* window = nullptr;
    ibvr_asset* asset = nullptr;
    ibvr_renderer* renderer = nullptr;
    ibvr_asset_info info{};
    ibvr_renderer_create_info rinfo{};  // kept: a re-cut creates its renderer the same way
    Overlay overlay;
    OrbitCamera camera, home;
    double min_distance = 0.01, max_distance = 1e6;
    float background[3] = {0.1f, 0.1f, 0.12f};
    bool show_wireframe = false, show_cameras = false, show_stats = true;
    bool depth_correction = true;  // off: IBVR_DRAW_NO_DEPTH_CORRECTION (compare the ghosting)
    bool cubic = false;            // IBVR_DRAW_CUBIC: bicubic key-view lookups
    bool dragging_orbit = false, dragging_pan = false;
    double last_x = 0, last_y = 0;
    int screenshot_counter = 0;
    bool want_screenshot = false;
    std::string screenshot_path;
    std::string gl_description;
    double last_draw_ms = 0;

    // Re-cutting. The runtime draws from the asset it opened; a re-cut needs the ray slices, which
    // only the formats reader decodes, so `source` opens the file a second time, and only when
    // re-cutting is first asked for (the clip panel, or --clip). The worker reads `source` while a
    // job runs, the main thread only when none does.
    std::string asset_name;
    bool source_checked = false;
    formats::AssetReader source;
    std::string recut_unavailable;  // why re-cutting is off ("" when it is on), once checked
    ClipPanel clip;
    std::unique_ptr<RecutJob> job;
    std::vector<Plane> planes;  // of the asset now shown (after a re-cut)
    double last_recut_seconds = -1;
    std::string recut_error;
};

// view_input.cpp
bool createWindow(const Options& o, int width, int height, Viewer* v, std::string* error);
void installCallbacks(Viewer* v);  // GLFW input, chained to Dear ImGui's
std::string nextScreenshotName(Viewer& v);
// Reads back the default framebuffer (RGB over the opaque background) and writes it as PNG.
bool saveScreenshot(int width, int height, const std::string& path, std::string* error);

// view_panels.cpp
std::string planesText(const std::vector<Plane>& planes);
void drawStatsWindow(Viewer& v, const ibvr_frame_stats& stats, double fps, double frame_ms);
void drawClipPanel(Viewer& v);

// view_recut.cpp
// Opens the re-cut source on first use and records why re-cutting is off, if it is.
void checkRecutSource(Viewer& v);
// Starts a re-cut of v.source on a worker thread (re-cutting must be available).
void startRecut(Viewer& v, std::vector<Plane> planes);
// Main thread, between frames: swaps a finished job's asset in (asset, renderer, overlays), or keeps
// the old one and records the error. False only when the viewer cannot go on.
bool finishRecut(Viewer& v);
// --clip: the same job as the panel's, run before the first frame (no window yet: the asset only).
formats::Status recutBeforeFirstFrame(Viewer& v, const std::vector<Plane>& planes);
// Waits for a running job after asking it to stop (it holds v.source).
void cancelRecut(Viewer& v);

}  // namespace ibvr::view
