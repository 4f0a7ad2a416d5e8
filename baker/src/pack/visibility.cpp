// baker/src/pack/visibility.cpp: per-vertex key-view visibility (visibility.h).
#include <ibvr/baker/visibility.h>

#include <ibvr/baker/keyviews.h>
#include <ibvr/formats/camera_model.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <mutex>
#include <thread>

namespace ibvr::baker {

formats::Visibility computeVisibility(const Mesh& occluder, const Mesh& vertices,
                                      const std::vector<formats::Camera>& cameras, const VisibilityParams& params,
                                      const std::function<void(uint64_t, uint64_t)>& progress) {
    formats::Visibility vis;
    vis.view_count = uint32_t(cameras.size());
    vis.words_per_vertex = (vis.view_count + 63) / 64;
    const size_t nv = vertices.positions.size();
    vis.bits.assign(nv * vis.words_per_vertex, 0);
    unsigned threads = params.threads ? params.threads : std::max(1u, std::thread::hardware_concurrency());
    const size_t stride = std::max<uint32_t>(1, params.view_stride);
    const size_t owned =
        params.view_offset < cameras.size() ? (cameras.size() - params.view_offset - 1) / stride + 1 : 0;
    threads = unsigned(std::min<size_t>(threads, std::max<size_t>(owned, 1)));
    // Each view writes only its own bit, but bits of one word are shared across views: every thread
    // collects its views' bits per vertex word index and ORs them in under a lock per view batch.
    std::atomic<size_t> next{0}, done{0};
    std::mutex merge_mutex, progress_mutex;
    auto worker = [&] {
        DepthBuffer buf;
        std::vector<uint32_t> seen;
        for (;;) {
            const size_t j = next.fetch_add(1);
            if (j >= owned) break;
            const size_t v = params.view_offset + j * stride;
            const formats::Camera& cam = cameras[v];
            rasteriseDepth(cam, occluder, &buf);
            const formats::CameraFrame f = formats::cameraFrame(cam);
            seen.clear();
            for (size_t i = 0; i < nv; ++i) {
                double sx, sy, z;
                f.project(formats::toVec3(vertices.positions[i].data()), &sx, &sy, &z);
                if (!(z > 0) || !(sx >= 0) || !(sy >= 0) || !(sx <= double(cam.width)) || !(sy <= double(cam.height)))
                    continue;
                const int64_t pi = std::min<int64_t>(int64_t(sx), int64_t(cam.width) - 1);
                const int64_t pj = std::min<int64_t>(int64_t(sy), int64_t(cam.height) - 1);
                float deepest = 0;
                for (int64_t dj = -1; dj <= 1; ++dj)
                    for (int64_t di = -1; di <= 1; ++di) {
                        const int64_t x = pi + di, y = pj + dj;
                        if (x < 0 || y < 0 || x >= int64_t(cam.width) || y >= int64_t(cam.height)) {
                            deepest = std::numeric_limits<float>::infinity();
                            continue;
                        }
                        deepest = std::max(deepest, buf.depth[size_t(y) * cam.width + size_t(x)]);
                    }
                const double footprint = f.ortho ? 2.0 * f.half_h / cam.height : 2.0 * z * f.half_h / cam.height;
                const double tol = params.rel_tolerance * z + params.pixel_tolerance * footprint;
                if (z <= double(deepest) + tol) seen.push_back(uint32_t(i));
            }
            {
                std::lock_guard<std::mutex> lock(merge_mutex);
                const uint64_t bit = uint64_t(1) << (v % 64);
                for (uint32_t i : seen) vis.bits[size_t(i) * vis.words_per_vertex + v / 64] |= bit;
            }
            const size_t d = done.fetch_add(1) + 1;
            if (progress) {
                std::lock_guard<std::mutex> lock(progress_mutex);
                progress(d, owned);
            }
        }
    };
    std::vector<std::thread> pool;
    for (unsigned t = 1; t < threads; ++t) pool.emplace_back(worker);
    worker();
    for (auto& t : pool) t.join();
    return vis;
}

}  // namespace ibvr::baker
