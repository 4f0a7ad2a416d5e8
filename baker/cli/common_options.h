// baker/cli/common_options.h: the option groups several subcommands share (camera or view set,
// transfer function, clip planes), parsed the same way everywhere (docs/cli.md). The camera options
// themselves are those of every ibvr command line (samples/common/camera_options.h).
#pragma once

#include "camera_options.h"
#include "command.h"

#include <ibvr/baker/proxy.h>
#include <ibvr/baker/raycast.h>
#include <ibvr/baker/transfer_function.h>
#include <ibvr/baker/volume.h>
#include <ibvr/formats/view_set.h>

#include <array>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace ibvr::cli {

void addClipOption(CLI::App& app, std::vector<std::string>* clips);

// What `pack` and `bake` share: the zstd level and the resolution of the depth planes.
struct PackOptions {
    int level = 19;
    unsigned depth_scale = 1;  // baker::PackParams::depth_scale
    unsigned colour_step = 1;  // baker::PackParams::colour_step (--quantize; auto: kColourStepAuto, bake only)
};
void addPackOptions(CLI::App& app, PackOptions* opts);
// Empty when the values are valid, else the message for the user.
std::string checkPackOptions(const PackOptions& opts);
formats::Status parseClips(const std::vector<std::string>& clips, std::vector<std::array<double, 4>>* out);

// What `bake` and `proxy` share: the shape of the iso proxy and the clip planes that cut it.
struct ProxyShapeOptions {
    std::string iso = "auto";
    uint32_t faces = 10000;
    double alpha_voxels = baker::ProxyParams{}.alpha_voxels, offset_voxels = baker::ProxyParams{}.offset_voxels;
    std::vector<std::string> clips;
};
void addProxyShapeOptions(CLI::App& app, ProxyShapeOptions* opts);
// Into the proxy parameters; errors name the flag.
formats::Status toProxyParams(const ProxyShapeOptions& opts, baker::ProxyParams* out);

// VOLUME (the positional argument) and --array / --resolution-level, which pick the data of an input
// that holds several (baker::VolumeSelection); with `level_alias`, --level too (not for `bake`,
// whose --level is the zstd level).
void addVolumeOptions(CLI::App& app, std::string* volume, baker::VolumeSelection* select, bool level_alias);

// --shade and the headlight's terms (--ambient, --diffuse, --specular, --specular-power; defaults
// vtkVolumeProperty's); the terms without --shade are refused.
struct ShadingOptions {
    bool shade = false;
    std::optional<float> ambient, diffuse, specular, specular_power;
};
void addShadingOptions(CLI::App& app, ShadingOptions* opts);
formats::Status toShadingParams(const ShadingOptions& opts, baker::ShadingParams* out);

// -o/--output, required.
void addOutputOption(CLI::App& app, std::string* out, const char* help);

// What `truth` and `slices` share: the volume, the TF, the cameras, clip planes and the ray caster's
// switches. addRenderOptions registers them; prepareRender loads and checks them.
struct RenderOptions {
    std::string volume, tf;
    baker::VolumeSelection select;
    CameraOptions camera = {.size = "256x256"};
    std::vector<std::string> clips;
    double step = 0;
    unsigned threads = 0;
    ShadingOptions shading;
    bool no_skip = false, no_termination = false, exact_tf = false;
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

}  // namespace ibvr::cli
