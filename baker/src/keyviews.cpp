// baker/src/keyviews.cpp: key views from ray slices at the proxy's depth (keyviews.h), and the
// keyviews stage over a ray-slice directory.
#include <ibvr/baker/keyviews.h>

#include <ibvr/baker/bake.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <mutex>
#include <thread>

namespace ibvr::baker {

using formats::ImageRGBA;

Status composeKeyView(const DepthBuffer& depth, const Mesh& mesh, const std::vector<double>& depths,
                      const std::vector<const ImageRGBA*>& slices, const KeyViewParams& params, ImageRGBA* out) {
    if (slices.empty() || slices.size() != depths.size())
        return Status::error("key view: " + std::to_string(slices.size()) + " slices for " +
                             std::to_string(depths.size()) + " depths");
    const size_t n = size_t(depth.width) * depth.height;
    for (size_t k = 0; k < slices.size(); ++k) {
        if (slices[k]->width != depth.width || slices[k]->height != depth.height || slices[k]->rgba.size() != n * 4)
            return Status::error("key view: slice " + std::to_string(k) + " is " + std::to_string(slices[k]->width) +
                                 "x" + std::to_string(slices[k]->height) + ", the camera is " +
                                 std::to_string(depth.width) + "x" + std::to_string(depth.height));
        if (k > 0 && !(depths[k] > depths[k - 1]))
            return Status::error("key view: slice depths are not strictly increasing");
    }
    out->width = depth.width;
    out->height = depth.height;
    out->rgba.assign(n * 4, 0.0f);
    const size_t count = depths.size();
    const bool have_exit = depth.cap_exit.size() == n;
    // S(d) from the slices: linear between the bracketing slices; slice 0 before the first; past the
    // last, `fade` says whether to fade to transparent one slab later (the volume's far end for even
    // slices) or to hold the last slice.
    auto sample = [&](size_t i, double d, bool front_slice, bool fade, float o[4]) {
        const size_t k = size_t(std::upper_bound(depths.begin(), depths.end(), d) - depths.begin());
        if (k == 0 || (front_slice && k < count)) {
            const float* s = &slices[k == 0 ? 0 : k - 1]->rgba[i * 4];
            for (int c = 0; c < 4; ++c) o[c] = s[c];
            return;
        }
        const float* a = &slices[k - 1]->rgba[i * 4];
        if (k == count) {
            const double slab = count > 1 ? depths[count - 1] - depths[count - 2] : 0.0;
            const float keep = fade && slab > 0 ? float(std::max(0.0, 1.0 - (d - depths[count - 1]) / slab)) : 1.0f;
            for (int c = 0; c < 4; ++c) o[c] = a[c] * keep;
            return;
        }
        const float t = float((d - depths[k - 1]) / (depths[k] - depths[k - 1]));
        const float* b = &slices[k]->rgba[i * 4];
        for (int c = 0; c < 4; ++c) o[c] = a[c] + t * (b[c] - a[c]);
    };
    for (size_t i = 0; i < n; ++i) {
        const uint32_t tri = depth.triangle[i];
        if (tri == UINT32_MAX) continue;
        const double d = depth.depth[i];
        float* o = &out->rgba[i * 4];
        const bool outer = params.exact_outer_faces && (mesh.faceFlags(tri) & kFaceOuter);
        sample(i, d, outer, false, o);
        if (!have_exit || !(depth.cap_exit[i] > depth.depth[i]) || !std::isfinite(depth.cap_exit[i])) continue;
        float b[4];
        sample(i, depth.cap_exit[i], false, true, b);
        const float denom = 1.0f - b[3];
        if (!(denom > 1e-3f)) {
            // Opaque clipped-away matter behind: alpha cannot separate the kept part. Slices that agree
            // at the front and at the exit mean nothing kept lies between (transparent); otherwise the
            // kept part is itself (nearly) opaque and F stands.
            float diff = 0;
            for (int c = 0; c < 4; ++c) diff = std::max(diff, std::abs(o[c] - b[c]));
            if (diff < 4.0f / 255.0f)
                for (int c = 0; c < 4; ++c) o[c] = 0.0f;
            continue;
        }
        const float trans = std::clamp((1.0f - o[3]) / denom, 0.0f, 1.0f);
        for (int c = 0; c < 3; ++c) o[c] = std::max(0.0f, o[c] - trans * b[c]);
        o[3] = 1.0f - trans;
    }
    return Status::success();
}

Status buildKeyViewDir(const std::string& slice_dir, const Mesh& proxy, const std::string& out_dir, unsigned threads,
                       const KeyViewParams& params, const std::function<void(uint64_t, uint64_t)>& progress,
                       KeyViewStageStats* stats) {
    using clock = std::chrono::steady_clock;
    formats::RaySliceSet set;
    if (Status s = formats::readRaySliceSet(slice_dir, &set); !s.ok()) return s;
    const size_t views = set.views.size();
    if (threads == 0) threads = std::max(1u, std::thread::hardware_concurrency());
    threads = unsigned(std::min<size_t>(threads, std::max<size_t>(views, 1)));
    std::vector<Status> errors(views);
    std::vector<std::string> files(views);
    std::atomic<size_t> next{0}, done{0};
    std::atomic<bool> failed{false};
    std::mutex stats_mutex, progress_mutex;
    KeyViewStageStats total;
    auto worker = [&] {
        KeyViewStageStats local;
        std::vector<ImageRGBA> slices;
        DepthBuffer depth;
        ImageRGBA key;
        for (;;) {
            const size_t v = next.fetch_add(1);
            if (v >= views || failed.load()) break;
            const auto& view = set.views[v];
            auto t0 = clock::now();
            slices.resize(view.slices.size());
            std::vector<double> depths(view.slices.size());
            std::vector<const ImageRGBA*> ptrs(view.slices.size());
            Status s;
            for (size_t k = 0; k < view.slices.size() && s.ok(); ++k) {
                s = formats::readSliceImage(slice_dir, set, v, k, &slices[k]);
                depths[k] = view.slices[k].depth;
                ptrs[k] = &slices[k];
            }
            local.slices_read += view.slices.size();
            auto t1 = clock::now();
            if (s.ok()) {
                rasteriseDepth(view.camera, proxy, &depth);
                s = composeKeyView(depth, proxy, depths, ptrs, params, &key);
            }
            auto t2 = clock::now();
            char name[32];
            std::snprintf(name, sizeof name, "view_%04zu.png", v);
            files[v] = name;
            if (s.ok()) s = formats::writePngRGBA(out_dir + "/" + name, key, 8);
            auto t3 = clock::now();
            local.seconds_read += std::chrono::duration<double>(t1 - t0).count();
            local.seconds_compose += std::chrono::duration<double>(t2 - t1).count();
            local.seconds_write += std::chrono::duration<double>(t3 - t2).count();
            if (!s.ok()) {
                errors[v] = s;
                failed.store(true);
                break;
            }
            const size_t d = done.fetch_add(1) + 1;
            if (progress) {
                std::lock_guard<std::mutex> lock(progress_mutex);
                progress(d, views);
            }
        }
        std::lock_guard<std::mutex> lock(stats_mutex);
        total.slices_read += local.slices_read;
        total.seconds_read += local.seconds_read;
        total.seconds_compose += local.seconds_compose;
        total.seconds_write += local.seconds_write;
    };
    std::vector<std::thread> pool;
    for (unsigned t = 1; t < threads; ++t) pool.emplace_back(worker);
    worker();
    for (auto& t : pool) t.join();
    // Report the error of the lowest view index, so the message does not depend on thread timing.
    for (const Status& e : errors)
        if (!e.ok()) return e;
    std::vector<formats::Camera> cameras;
    cameras.reserve(views);
    for (const auto& v : set.views) cameras.push_back(v.camera);
    // keyviews.json carries the slice set's provenance to `pack`; views.json comes last, so a
    // directory with a views.json is complete.
    if (Status s = writeKeyViewsMetadata(out_dir, set.metadata_json); !s.ok()) return s;
    if (Status s = formats::writeViewSetJson(out_dir, cameras, files); !s.ok()) return s;
    total.views = uint32_t(views);
    if (stats) *stats = total;
    return Status::success();
}

} // namespace ibvr::baker
