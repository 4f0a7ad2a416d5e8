// baker/cli/common_options.cpp: shared option parsing and the terminal progress bar.
#include "common_options.h"

#include <map>

#include <unistd.h>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <mutex>

namespace ibvr::cli {

void addClipOption(CLI::App& app, std::vector<std::string>* clips) {
    // Repeatable; each occurrence takes exactly one A,B,C,D value (write --clip=-1,0,0,0 when A < 0).
    app.add_option("--clip", *clips, "clip plane A,B,C,D keeping A*x+B*y+C*z+D >= 0 (repeatable)")
        ->allow_extra_args(false);
}

void addProxyShapeOptions(CLI::App& app, ProxyShapeOptions* o) {
    app.add_option("--iso", o->iso, "isovalue of the iso proxy, or 'auto' (the lowest value the TF makes visible)")
        ->capture_default_str();
    app.add_option("--faces", o->faces, "proxy triangle target after simplification")->capture_default_str();
    app.add_option("--alpha", o->alpha_voxels, "iso proxy: wrap ball size in voxels (larger fills narrower gaps)")
        ->capture_default_str();
    app.add_option("--offset", o->offset_voxels,
                   "iso proxy: initial wrap offset outside the isosurface in voxels (grown where needed)")
        ->capture_default_str();
    addClipOption(app, &o->clips);
}

formats::Status toProxyParams(const ProxyShapeOptions& o, baker::ProxyParams* out) {
    using formats::Status;
    out->faces = o.faces;
    if (!(o.alpha_voxels > 0) || !(o.offset_voxels > 0) || !std::isfinite(o.alpha_voxels) ||
        !std::isfinite(o.offset_voxels))
        return Status::error("--alpha, --offset: must be positive (voxels)");
    out->alpha_voxels = o.alpha_voxels;
    out->offset_voxels = o.offset_voxels;
    if (o.iso != "auto") {
        char* end = nullptr;
        out->iso = std::strtod(o.iso.c_str(), &end);
        if (end == o.iso.c_str() || *end != 0 || !std::isfinite(out->iso))
            return Status::error("--iso: expected 'auto' or a finite number, got '" + o.iso + "'");
    }
    return parseClips(o.clips, &out->clip);
}

void addOutputOption(CLI::App& app, std::string* out, const char* help) {
    app.add_option("-o,--output", *out, help)->required();
}

void addPackOptions(CLI::App& app, PackOptions* o) {
    app.add_option("--level", o->level, "zstd level 1..22")->capture_default_str();
    app.add_option("--depth-scale", o->depth_scale,
                   "depth planes: 1 = one code per pixel, 2 = per 2x2 pixels (a third of their bytes; the "
                   "quality trade depends on the volume: docs/benchmarks.md)")
        ->capture_default_str();
    app.add_option("--quantize", o->colour_step,
                   "key-view colour: 1 lossless; Q in 2..64 rounds each premultiplied channel to a multiple of Q "
                   "(fewer bytes, lossy: on a CT head the blend of several views averages it out, 512x512 key views "
                   "at Q 12 taking the bytes of 256x256 lossless ones; on an MRI head Q 8 costs 1.2 dB; "
                   "docs/benchmarks.md \"Quantised key views\"); auto (bake --supersample 2 or more): per key "
                   "view the coarsest step up to 4 whose rounding adds at most a quarter of the view's own error "
                   "against the finer render, so coarse scans save bytes and precise ones keep them")
        ->transform(CLI::Validator(
            [](std::string& v) {  // auto: PackParams::kColourStepAuto (0), which is not a step to spell
                if (v == "0") return std::string("0 is not a step (1: lossless; or auto)");
                if (v == "auto") v = "0";
                return std::string();
            },
            ""))
        ->type_name("Q|auto")
        ->capture_default_str();
}

std::string checkPackOptions(const PackOptions& o) {
    if (o.level < 1 || o.level > 22) return "--level: must be in 1..22";
    if (o.depth_scale != 1 && o.depth_scale != 2) return "--depth-scale: must be 1 or 2";
    if (o.colour_step > 64) return "--quantize: must be auto or in 1..64";
    return {};
}

formats::Status parseClips(const std::vector<std::string>& clips, std::vector<std::array<double, 4>>* out) {
    out->clear();
    for (const std::string& c : clips) {
        std::array<double, 4> p{};
        if (formats::Status s = formats::parsePlane(c, p.data()); !s.ok()) return s;
        out->push_back(p);
    }
    return formats::Status::success();
}

void addVolumeOptions(CLI::App& app, std::string* volume, baker::VolumeSelection* select, bool level_alias) {
    app.add_option("volume", *volume,
                   "volume: .nrrd/.nhdr, .mhd/.mha, .nii[.gz], .raw, .vti or a DICOM file, a DICOM series "
                   "directory, or an OME-Zarr .zarr directory")
        ->required();
    app.add_option("--array", select->array, "the named data array of an input that holds several (.vti point data)");
    // `bake` (and `recut`) spend --level on the zstd level, so there only the long name selects.
    app.add_option(level_alias ? "--resolution-level,--level" : "--resolution-level", select->level,
                   "the resolution level of a multiscale input (0 = full resolution)")
        ->check(CLI::NonNegativeNumber);
}

void addShadingOptions(CLI::App& app, ShadingOptions* o) {
    app.add_flag("--shade", o->shade,
                 "gradient (Phong) shading under a headlight, as VTK/ParaView shade; off by default");
    const baker::ShadingParams d;
    auto term = [&](const char* flag, std::optional<float>* v, const char* what, float def) {
        char text[32];
        std::snprintf(text, sizeof text, "%g", double(def));
        app.add_option(flag, *v, std::string("with --shade: ") + what + " (default " + text + ")");
    };
    term("--ambient", &o->ambient, "ambient coefficient", d.ambient);
    term("--diffuse", &o->diffuse, "diffuse coefficient", d.diffuse);
    term("--specular", &o->specular, "specular coefficient", d.specular);
    term("--specular-power", &o->specular_power, "specular power", d.specular_power);
}

formats::Status toShadingParams(const ShadingOptions& o, baker::ShadingParams* out) {
    *out = baker::ShadingParams{};
    const std::pair<const char*, const std::optional<float>*> terms[] = {{"--ambient", &o.ambient},
                                                                         {"--diffuse", &o.diffuse},
                                                                         {"--specular", &o.specular},
                                                                         {"--specular-power", &o.specular_power}};
    for (const auto& [flag, v] : terms) {
        if (!v->has_value()) continue;
        if (!o.shade) return formats::Status::error(std::string(flag) + ": only with --shade");
        if (!(**v >= 0.0f) || !std::isfinite(**v))
            return formats::Status::error(std::string(flag) + ": must be a finite number >= 0");
    }
    out->enabled = o.shade;
    out->ambient = o.ambient.value_or(out->ambient);
    out->diffuse = o.diffuse.value_or(out->diffuse);
    out->specular = o.specular.value_or(out->specular);
    out->specular_power = o.specular_power.value_or(out->specular_power);
    return formats::Status::success();
}

void addRenderOptions(CLI::App& app, RenderOptions* o, const std::function<void()>& middle) {
    addVolumeOptions(app, &o->volume, &o->select, true);
    app.add_option("--tf", o->tf, "transfer function: ParaView preset .json, peers' text format, or a built-in name")
        ->required();
    addCameraOptions(app, &o->camera);
    addClipOption(app, &o->clips);
    if (middle) middle();
    app.add_option("--step", o->step,
                   "sample spacing along each ray, world units (default: half the smallest spacing)");
    app.add_option("--threads", o->threads, "worker threads (default: all cores; the result is the same for any)");
    addShadingOptions(app, &o->shading);
    app.add_flag("--no-skip", o->no_skip, "disable empty-space skipping (same result, slower; for checking)");
    app.add_flag("--no-early-termination", o->no_termination,
                 "integrate every sample (early termination changes results by < 1e-4)");
    app.add_flag("--exact-tf", o->exact_tf,
                 "evaluate the transfer function per sample instead of the 4096-entry table");
}

formats::Status prepareRender(const RenderOptions& o, PreparedRender* out) {
    using formats::Status;
    if (o.threads > 4096) return Status::error("--threads: at most 4096");
    if (o.step < 0) return Status::error("--step: must be positive");
    if (Status s = baker::loadVolume(o.volume, &out->volume, {}, nullptr, o.select); !s.ok()) return s;
    if (Status s = baker::loadTransferFunction(o.tf, out->volume->info(), &out->tf); !s.ok()) return s;
    const formats::ViewBox box = out->volume->info().viewBox();
    if (Status s = resolveCameras(o.camera, &box, &out->cameras, &out->is_view_set); !s.ok()) return s;
    if (Status s = parseClips(o.clips, &out->params.clip); !s.ok()) return s;
    out->params.step = o.step;
    out->params.threads = o.threads;
    if (Status s = toShadingParams(o.shading, &out->params.shading); !s.ok()) return s;
    out->params.empty_space_skipping = !o.no_skip;
    out->params.exact_classification = o.exact_tf;
    if (o.no_termination) out->params.termination_transmittance = 0;
    return Status::success();
}

void printRenderSummary(const char* command, size_t views, const std::string& extra, const baker::RenderStats& totals,
                        double setup_seconds, double step) {
    std::fprintf(stderr,
                 "ibvr-bake %s: %zu view%s%s, %llu rays, %llu samples, %.3f s rendering (+%.3f s setup), "
                 "%.3g samples/s, step %.6g\n",
                 command, views, views == 1 ? "" : "s", extra.c_str(), (unsigned long long)totals.rays,
                 (unsigned long long)totals.samples, totals.seconds, setup_seconds,
                 totals.seconds > 0 ? double(totals.samples) / totals.seconds : 0.0, step);
}

bool stderrIsTerminal() { return ::isatty(2) == 1; }

double nowSeconds() {
    using namespace std::chrono;
    return duration<double>(steady_clock::now().time_since_epoch()).count();
}

static std::mutex s_progress_mutex;

ProgressBar::ProgressBar(std::string label, uint64_t total)
    : m_label(std::move(label)), m_total(total ? total : 1), m_start(nowSeconds()), m_tty(stderrIsTerminal()) {}

ProgressBar::~ProgressBar() { finish(); }

void ProgressBar::update(uint64_t done) {
    if (!m_tty || m_done) return;
    std::lock_guard<std::mutex> lock(s_progress_mutex);
    double t = nowSeconds();
    if (done < m_total && t - m_last_draw < 0.1) return;
    m_last_draw = t;
    double f = double(done) / double(m_total);
    if (f > 1) f = 1;
    double elapsed = t - m_start;
    double eta = f > 0 ? elapsed * (1 - f) / f : 0;
    const int width = 30;
    int filled = int(f * width);
    char bar[width + 1];
    for (int i = 0; i < width; ++i) bar[i] = i < filled ? '#' : '-';
    bar[width] = 0;
    std::fprintf(stderr, "\r%-10s [%s] %5.1f%%  %6.1fs elapsed, eta %6.1fs ", m_label.c_str(), bar, f * 100.0, elapsed,
                 eta);
    std::fflush(stderr);
}

void ProgressBar::finish() {
    if (!m_tty || m_done) return;
    m_done = true;
    std::lock_guard<std::mutex> lock(s_progress_mutex);
    std::fprintf(stderr, "\r\033[K");
    std::fflush(stderr);
}

}  // namespace ibvr::cli
