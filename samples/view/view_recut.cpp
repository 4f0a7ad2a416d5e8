// samples/view/view_recut.cpp: re-cutting an editable asset from the viewer (viewer.h).
// ibvr::baker::recutAsset runs on a worker thread (it needs no GL) and hands back finished asset
// bytes; between two frames the main thread, which owns the GL context, opens them with
// ibvr_asset_open_memory, creates a renderer for them and drops the old pair.
#include "viewer.h"

#include <ibvr/formats/asset_writer.h>
#if IBVR_VIEW_RECUT
#include <ibvr/baker/recut.h>
#endif

#define GLFW_INCLUDE_NONE
#include <GLFW/glfw3.h>

#include <algorithm>
#include <chrono>
#include <cstdio>

namespace ibvr::view {

using formats::Status;

void checkRecutSource(Viewer& v) {
    if (v.source_checked) return;
    v.source_checked = true;
#if IBVR_VIEW_RECUT
    if (Status s = v.source.openFile(v.asset_name); !s.ok()) {
        v.recut_unavailable = s.message;
        return;
    }
    v.recut_unavailable = baker::recutUnavailableReason(v.source);
#else
    v.recut_unavailable = "this ibvr-view was built without the baker (IBVR_BUILD_BAKER=OFF)";
#endif
}

#if IBVR_VIEW_RECUT
namespace {

void runRecut(RecutJob* j, const formats::AssetReader* source, const std::string& name) {
    const auto t0 = std::chrono::steady_clock::now();
    baker::RecutParams p;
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
    std::vector<uint8_t> bytes;
    baker::RecutReport report;
    Status s = baker::recutAssetEncoded(*source, name, p, &bytes, &report);
    j->depth_summary = baker::recutDepthSummary(report);
    j->seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    j->status = s;
    j->result = std::move(bytes);
    j->finished = true;
    glfwPostEmptyEvent();  // wake a main loop that waits for events
}

}  // namespace
#endif

void startRecut(Viewer& v, std::vector<Plane> planes) {
#if IBVR_VIEW_RECUT
    auto job = std::make_unique<RecutJob>();
    job->planes = std::move(planes);
    job->thread = std::thread(runRecut, job.get(), &v.source, v.asset_name);
    v.recut_error.clear();
    v.job = std::move(job);
#else
    (void)v;
    (void)planes;
#endif
}

namespace {

// Takes a finished job's asset as the one shown; the renderer is made by the caller.
void adoptAsset(Viewer& v, ibvr_asset* asset, const RecutJob& job) {
    ibvr_asset_destroy(v.asset);
    v.asset = asset;
    v.info = ibvr_asset_info{};
    ibvr_asset_get_info(v.asset, &v.info);
    v.planes = job.planes;
    v.last_recut_seconds = job.seconds;
    std::fprintf(stderr, "ibvr-view: re-cut: %.1f s, clip planes: %s\n", job.seconds, planesText(v.planes).c_str());
    if (!job.depth_summary.empty()) std::fprintf(stderr, "ibvr-view: re-cut: %s\n", job.depth_summary.c_str());
}

}  // namespace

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
    const std::string name = v.asset_name + " (re-cut)";
    if (ibvr_asset_open_memory(job->result.data(), job->result.size(), name.c_str(), nullptr, &asset, &err) !=
        IBVR_SUCCESS) {
        v.recut_error = err.message;
        return true;
    }
    if (ibvr_renderer_create(asset, &v.rinfo, &renderer, &err) != IBVR_SUCCESS) {
        v.recut_error = err.message;
        ibvr_asset_destroy(asset);
        return true;
    }
    ibvr_renderer_destroy(v.renderer);
    v.renderer = renderer;
    adoptAsset(v, asset, *job);
    v.overlay.destroy();
    if (std::string oerr; !v.overlay.init(v.asset, &oerr)) {
        v.recut_error = "overlay: " + oerr;
        return false;
    }
    return true;
}

Status recutBeforeFirstFrame(Viewer& v, const std::vector<Plane>& planes) {
    checkRecutSource(v);
    if (!v.recut_unavailable.empty())
        return Status::error(v.asset_name + ": --clip: cannot re-cut: " + v.recut_unavailable);
    startRecut(v, planes);
    std::unique_ptr<RecutJob> job = std::move(v.job);
    job->thread.join();
    if (!job->status.ok()) return job->status;
    ibvr_asset* asset = nullptr;
    ibvr_error err{};
    const std::string name = v.asset_name + " (re-cut)";
    if (ibvr_asset_open_memory(job->result.data(), job->result.size(), name.c_str(), nullptr, &asset, &err) !=
        IBVR_SUCCESS)
        return Status::error(err.message);
    adoptAsset(v, asset, *job);
    return Status::success();
}

void cancelRecut(Viewer& v) {
    if (!v.job) return;
    v.job->cancel = true;
    v.job->thread.join();
    v.job.reset();
}

}  // namespace ibvr::view
