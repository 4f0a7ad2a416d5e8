// baker/cli/common_options.h: the option groups several subcommands share (camera or view set,
// transfer function, clip planes), parsed the same way everywhere per ../shared/CONTRACT.md.
#pragma once

#include "command.h"

#include <ibvr/baker/raycast.h>
#include <ibvr/baker/transfer_function.h>
#include <ibvr/baker/views.h>
#include <ibvr/baker/volume.h>

#include <array>
#include <functional>
#include <memory>
#include <string>
#include <vector>

namespace ibvr::cli {

struct CameraOptions {
    std::string eye, at, up;   // X,Y,Z
    std::string views;         // SPEC
    double fov = -1;           // full vertical angle; < 0: default (30)
    double ortho = 0;          // > 0: orthographic view height
    std::string size = "256x256";
};

// Adds --eye --at --up --fov --ortho --size --views. `require` demands a camera or a view set.
void addCameraOptions(CLI::App& app, CameraOptions* opts);
// Either one camera (CAMERA) or the view set; error when neither or both are given.
formats::Status resolveCameras(const CameraOptions& opts, const baker::VolumeInfo& volume,
                               std::vector<formats::Camera>* out, bool* is_view_set);

void addClipOption(CLI::App& app, std::vector<std::string>* clips);

// What `pack` and `bake` share: the zstd level and the resolution of the depth planes.
struct PackOptions {
    int level = 19;
    unsigned depth_scale = 1;  // baker::PackParams::depth_scale
};
void addPackOptions(CLI::App& app, PackOptions* opts);
// Empty when the values are valid, else the message for the user.
std::string checkPackOptions(const PackOptions& opts);
formats::Status parseClips(const std::vector<std::string>& clips, std::vector<std::array<double, 4>>* out);

// What `truth` and `slices` share: the volume, the TF, the cameras, clip planes and the ray caster's
// switches. addRenderOptions registers them; prepareRender loads and checks them.
struct RenderOptions {
    std::string volume, tf;
    CameraOptions camera;
    std::vector<std::string> clips;
    double step = 0;
    unsigned threads = 0;
    bool shade = false, no_skip = false, no_termination = false, exact_tf = false;
};

struct PreparedRender {
    std::unique_ptr<baker::Volume> volume;
    baker::TransferFunction tf;
    std::vector<formats::Camera> cameras;
    bool is_view_set = false;
    baker::RenderParams params;
};

// Adds VOLUME, --tf, the camera options and --clip; then, after `middle` (the command's own options,
// so --help lists them next to the camera), --step, --threads, --shade, --no-skip,
// --no-early-termination and --exact-tf.
void addRenderOptions(CLI::App& app, RenderOptions* opts, const std::function<void()>& middle);
formats::Status prepareRender(const RenderOptions& opts, PreparedRender* out);
// The closing summary line: "ibvr-bake CMD: V views[, extra], R rays, S samples, ... samples/s, step X".
void printRenderSummary(const char* command, size_t views, const std::string& extra, const baker::RenderStats& totals,
                        double setup_seconds, double step);

// True when stderr is a terminal (progress bars are drawn only then).
bool stderrIsTerminal();

// A progress bar with an ETA on stderr when it is a terminal; silent otherwise. Thread-safe.
class ProgressBar {
public:
    ProgressBar(std::string label, uint64_t total);
    ~ProgressBar();
    void update(uint64_t done);
    void finish();

private:
    std::string m_label;
    uint64_t m_total;
    double m_start;
    double m_last_draw = -1;
    bool m_tty;
    bool m_done = false;
};

// One ProgressBar per stage for the library's (stage, done, total) callbacks: a new stage name
// finishes the previous bar. `callback()` is what BakeParams/PackParams/RecutParams take.
class StageProgress {
public:
    std::function<void(const char*, uint64_t, uint64_t)> callback() {
        return [this](const char* stage, uint64_t done, uint64_t total) {
            if (m_current != stage) {
                if (m_bar) m_bar->finish();
                m_current = stage;
                m_bar = std::make_unique<ProgressBar>(stage, total);
            }
            m_bar->update(done);
        };
    }
    void finish() {
        if (m_bar) m_bar->finish();
    }

private:
    std::unique_ptr<ProgressBar> m_bar;
    std::string m_current;
};

double nowSeconds();

} // namespace ibvr::cli
