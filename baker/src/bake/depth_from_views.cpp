// baker/src/bake/depth_from_views.cpp: depth planes refined by the neighbouring key views
// (depth_from_views.h). Written by hand: a plane sweep over a few candidate depths per texel, with
// the asset's own camera model; no library we use has it.
#include "depth_from_views.h"

#include "../common/clock.h"
#include "../common/metadata_json.h"
#include "../common/parallel_for.h"

#include <ibvr/formats/camera_model.h>
#include <ibvr/formats/olf_layout.h>

#include <zstd.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <limits>
#include <mutex>
#include <string>
#include <string_view>
#include <thread>

namespace ibvr::baker {
namespace {

using formats::KeyViewImage;
using formats::Status;

// A key view's texel (x, y) of its whole frame, RGBA as the runtime reads it (0 outside the crop).
inline void texel(const KeyViewImage& k, int x, int y, float* out) {
    const int cx = x - int(k.crop_x), cy = y - int(k.crop_y);
    if (cx < 0 || cy < 0 || cx >= int(k.crop_w) || cy >= int(k.crop_h)) {
        out[0] = out[1] = out[2] = out[3] = 0.0f;
        return;
    }
    const uint8_t* p = &k.rgba[(size_t(cy) * k.crop_w + size_t(cx)) * 4];
    for (int c = 0; c < 4; ++c)
        out[c] = k.signed_texels ? std::max(float(int8_t(p[c])) / 127.0f, -1.0f) : float(p[c]) / 255.0f;
}

// The bilinear lookup of key view k at continuous screen position (sx, sy) (texel (i, j)'s centre at
// (i + 0.5, j + 0.5)); false where the lookup leaves the frame.
inline bool lookup(const KeyViewImage& k, double sx, double sy, float* out) {
    const double x = sx - 0.5, y = sy - 0.5;
    if (!(x >= 0.0) || !(y >= 0.0) || x > double(k.width) - 1.0 || y > double(k.height) - 1.0) return false;
    const int x0 = std::max(0, std::min(int(x), int(k.width) - 2));  // x1 = x0 + 1 below, clamped
    const int y0 = std::max(0, std::min(int(y), int(k.height) - 2));
    const float fx = float(x - x0), fy = float(y - y0);
    float a[4], b[4], c[4], d[4];
    texel(k, x0, y0, a);
    texel(k, std::min(x0 + 1, int(k.width) - 1), y0, b);
    texel(k, x0, std::min(y0 + 1, int(k.height) - 1), c);
    texel(k, std::min(x0 + 1, int(k.width) - 1), std::min(y0 + 1, int(k.height) - 1), d);
    for (int i = 0; i < 4; ++i) {
        const float top = a[i] + (b[i] - a[i]) * fx, bot = c[i] + (d[i] - c[i]) * fx;
        out[i] = top + (bot - top) * fy;
    }
    return true;
}

// The key views nearest to view v in direction (largest dot product of the view directions).
std::vector<uint32_t> nearestViews(const std::vector<formats::CameraFrame>& frames, size_t v, uint32_t count) {
    std::vector<std::pair<double, uint32_t>> d;
    d.reserve(frames.size());
    for (size_t u = 0; u < frames.size(); ++u)
        if (u != v) d.push_back({-glm::dot(frames[v].n, frames[u].n), uint32_t(u)});
    const size_t k = std::min<size_t>(count, d.size());
    std::partial_sort(d.begin(), d.begin() + ptrdiff_t(k), d.end());
    std::vector<uint32_t> out;
    for (size_t i = 0; i < k; ++i) out.push_back(d[i].second);
    return out;
}

// One view's new depths (per crop texel), or empty when none changes; *changed counts them.
std::vector<float> refineView(const std::vector<formats::CameraFrame>& frames, const std::vector<KeyViewImage>& views,
                              size_t v, const DepthFromViewsParams& p, uint64_t* changed) {
    const KeyViewImage& k = views[v];
    const size_t n = size_t(k.crop_w) * k.crop_h;
    float near = 0, far = 0;
    if (k.depth.size() != n || n == 0 || !formats::keyViewDepthRange(k.depth.data(), n, &near, &far) || !(far > near))
        return {};
    const double step = (double(far) - double(near)) / 254.0;  // one depth code (SPEC §6.6)
    const std::vector<uint32_t> others = nearestViews(frames, v, p.neighbours);
    const formats::CameraFrame& f = frames[v];
    constexpr float kNone = std::numeric_limits<float>::infinity();
    // Which texels take part: a depth, enough opacity. Their own colours.
    // Their rays, once for every candidate depth.
    std::vector<float> own(n * 4);
    std::vector<uint8_t> active(n, 0);
    std::vector<glm::dvec3> origins(n), dirs(n);
    for (uint32_t y = 0; y < k.crop_h; ++y)
        for (uint32_t x = 0; x < k.crop_w; ++x) {
            const size_t i = size_t(y) * k.crop_w + x;
            texel(k, int(x + k.crop_x), int(y + k.crop_y), &own[i * 4]);
            active[i] = k.depth[i] > 0.0f && std::isfinite(k.depth[i]) && own[i * 4 + 3] >= p.min_alpha;
            if (active[i]) f.pixelRay(x + k.crop_x, y + k.crop_y, &origins[i], &dirs[i]);
        }
    std::vector<float> cost(n), sum(n), best(n, kNone), at_depth(n, kNone);
    std::vector<int> best_shift(n, 0);
    const int reach = int(p.reach), w = int(p.window);
    for (int s = -reach; s <= reach; ++s) {
        // Per texel: the mean squared mismatch of its colour with the neighbours' at its depth + s steps.
        for (uint32_t y = 0; y < k.crop_h; ++y)
            for (uint32_t x = 0; x < k.crop_w; ++x) {
                const size_t i = size_t(y) * k.crop_w + x;
                cost[i] = kNone;
                if (!active[i]) continue;
                const double d = double(k.depth[i]) + double(s) * step;
                if (!(d > 0.0)) continue;
                const glm::dvec3 point = origins[i] + d * dirs[i];
                double e = 0.0;
                int seen = 0;
                for (uint32_t u : others) {
                    double sx, sy, z;
                    frames[u].project(point, &sx, &sy, &z);
                    float c[4];
                    if (!(z > 0.0) || !lookup(views[u], sx, sy, c)) continue;
                    for (int ch = 0; ch < 4; ++ch)
                        e += double(c[ch] - own[i * 4 + ch]) * double(c[ch] - own[i * 4 + ch]);
                    ++seen;
                }
                if (seen) cost[i] = float(e / seen);
            }
        // Summed over the window (the texels of it that have a cost), then kept where it is the best.
        for (uint32_t y = 0; y < k.crop_h; ++y)
            for (uint32_t x = 0; x < k.crop_w; ++x) {
                const size_t i = size_t(y) * k.crop_w + x;
                if (cost[i] == kNone) {
                    sum[i] = kNone;
                    continue;
                }
                double e = 0.0;
                int m = 0;
                for (int dy = -w; dy <= w; ++dy)
                    for (int dx = -w; dx <= w; ++dx) {
                        const int xx = int(x) + dx, yy = int(y) + dy;
                        if (xx < 0 || yy < 0 || xx >= int(k.crop_w) || yy >= int(k.crop_h)) continue;
                        const float c = cost[size_t(yy) * k.crop_w + size_t(xx)];
                        if (c != kNone) e += double(c), ++m;
                    }
                sum[i] = float(e / m);
            }
        for (size_t i = 0; i < n; ++i) {
            if (sum[i] == kNone) continue;
            if (s == 0) at_depth[i] = sum[i];
            if (sum[i] < best[i]) best[i] = sum[i], best_shift[i] = s;
        }
    }
    std::vector<float> out(k.depth.begin(), k.depth.end());
    uint64_t moved = 0;
    for (size_t i = 0; i < n; ++i)
        if (best_shift[i] != 0 && at_depth[i] != kNone && double(best[i]) < p.accept * double(at_depth[i])) {
            out[i] = float(double(k.depth[i]) + double(best_shift[i]) * step);
            ++moved;
        }
    *changed = moved;
    if (!moved) return {};
    return out;
}

}  // namespace

uint64_t refineDepthFromViews(const std::vector<formats::Camera>& cameras, std::vector<KeyViewImage>* views,
                              const DepthFromViewsParams& params, std::vector<uint64_t>* moved_per_view) {
    const size_t count = std::min(cameras.size(), views->size());
    if (moved_per_view) moved_per_view->assign(views->size(), 0);
    if (count < 2) return 0;
    std::vector<formats::CameraFrame> frames(count);
    for (size_t v = 0; v < count; ++v) frames[v] = formats::cameraFrame(cameras[v]);
    std::vector<std::vector<float>> refined(count);
    std::vector<uint64_t> changed(count, 0);
    std::atomic<size_t> done{0};
    std::mutex progress_lock;
    detail::parallelFor(count, params.threads, [&](size_t v) {
        if (params.cancel && params.cancel->load()) return;
        refined[v] = refineView(frames, *views, v, params, &changed[v]);
        const size_t d = done.fetch_add(1) + 1;
        if (params.progress) {
            std::lock_guard<std::mutex> lock(progress_lock);
            params.progress(d, count);
        }
    });
    uint64_t total = 0;
    for (size_t v = 0; v < count; ++v) {
        if (!refined[v].empty()) std::copy(refined[v].begin(), refined[v].end(), (*views)[v].depth.begin());
        total += changed[v];
        if (moved_per_view) (*moved_per_view)[v] = changed[v];
    }
    return total;
}

formats::Status finishDepthFromViews(std::vector<formats::CompressedSection>* sections, int level,
                                     const formats::AssetLimits& limits, const std::string& name,
                                     const DepthFromViewsParams& params, DepthFromViewsOutcome* outcome) {
    *outcome = DepthFromViewsOutcome{};
    const double t0 = detail::seconds();
    // The metadata alone, before the layout below copies every section: does it ask for the pass?
    // (The reader decodes the same frame, so its metadata is this text.)
    const auto asks = [&](std::string_view text) {
        nlohmann::json meta;
        if (!detail::parseUntrusted(text, &meta) || !meta.is_object()) return false;
        const auto src = meta.find("source");  // {"source": {"keyviews": {...}}}, as the bake writes it
        if (src == meta.end() || !src->is_object()) return false;
        const auto kv = src->find("keyviews");
        if (kv == src->end() || !kv->is_object()) return false;
        const auto flag = kv->find("depth_from_views");
        return flag != kv->end() && flag->is_boolean() && flag->get<bool>();
    };
    const auto meta = std::find_if(sections->begin(), sections->end(), [](const formats::CompressedSection& c) {
        return c.type == formats::layout::kTypeMetadata;
    });
    if (meta == sections->end() || meta->decoded_size > limits.max_section_bytes ||
        ZSTD_getFrameContentSize(meta->frame.data(), meta->frame.size()) != meta->decoded_size)
        return Status::success();  // the read-back judges it
    std::string text(size_t(meta->decoded_size), '\0');
    const size_t got = ZSTD_decompress(text.data(), text.size(), meta->frame.data(), meta->frame.size());
    if (ZSTD_isError(got) || got != text.size() || !asks(text)) return Status::success();

    std::vector<uint8_t> bytes;
    if (Status s = formats::layoutAsset(*sections, &bytes); !s.ok()) return s;
    formats::AssetReader reader;
    if (Status s = reader.openMemory(bytes.data(), bytes.size(), name, limits); !s.ok()) return s;

    std::vector<KeyViewImage> views(reader.keyViewCount());
    for (uint32_t v = 0; v < views.size(); ++v) {
        if (Status s = reader.decodeKeyView(v, &views[v]); !s.ok()) return s;
        views[v].depth_code.clear();  // the writer reads `depth`
    }
    const std::vector<formats::Camera> cameras(reader.cameras().begin(), reader.cameras().end());
    std::vector<uint64_t> moved;
    outcome->texels_moved = refineDepthFromViews(cameras, &views, params, &moved);
    outcome->applied = true;

    // The views that changed, compressed again (several at a time: zstd's frames do not depend on
    // the thread that makes them), in place of their sections.
    std::vector<size_t> at(views.size(), SIZE_MAX);
    for (size_t i = 0; i < sections->size(); ++i) {
        const formats::CompressedSection& c = (*sections)[i];
        if (c.type == formats::layout::kTypeKeyView && c.index < at.size()) at[c.index] = i;
    }
    std::atomic<size_t> next{0};
    std::mutex error_lock;
    Status error = Status::success();
    auto work = [&] {
        formats::ViewSectionCompressor compressor(level);
        for (size_t v; (v = next.fetch_add(1)) < views.size();) {
            if (!moved[v] || at[v] == SIZE_MAX) continue;
            formats::CompressedSection c;
            if (Status s = compressor.keyView(views[v], uint32_t(v), &c); !s.ok()) {
                std::lock_guard<std::mutex> lock(error_lock);
                error = s;
                return;
            }
            views[v] = KeyViewImage{};  // done with it
            (*sections)[at[v]] = std::move(c);
        }
    };
    const unsigned threads =
        std::max(1u, std::min<unsigned>(params.threads ? params.threads : std::thread::hardware_concurrency(),
                                        unsigned(std::max<size_t>(1, views.size()))));
    std::vector<std::thread> pool;
    for (unsigned t = 1; t < threads; ++t) pool.emplace_back(work);
    work();
    for (auto& t : pool) t.join();
    if (!error.ok()) return error;
    outcome->seconds = detail::seconds() - t0;
    return Status::success();
}

}  // namespace ibvr::baker
