// baker/src/raycast/raycast.cpp: the emission-absorption ray caster (truth renders and ray slices).
// What the images mean is specified in ibvr/baker/raycast.h; this file and raycast_walk.cpp (one
// ray) are the how:
// - pixels are independent: tiles of 16x16 are handed to `threads` workers through an atomic
//   counter, and each pixel's value depends on nothing but its ray, hence the same bytes for any
//   thread count and no seams between tiles; a tile is rendered into the worker's own buffer and
//   copied into the images at its end (no cache line written by two threads);
// - along a ray, the bricks are walked (8^3 cells, bricked copy with a one-node apron): a stretch
//   of consecutive visible bricks is prefetched and then composited in one call of the SIMD loop
//   of trilinear fetch + table lookup + front-to-back compositing (raycast_simd.h), each sample in
//   the brick its position falls in (samplePosition, raycast_kernel.h); empty bricks are jumped
//   over, far from visible ones many at a time;
// - ray slices: each ray is cut at the slice planes into segments, every segment composited front
//   to back in the same single walk, then folded back to front (slice k = head_k over segment k
//   over slice k+1 without its head), so all slices cost one pass plus one sample per plane.
#include <ibvr/baker/raycast.h>

#include "raycast_bricks.h"
#include "raycast_impl.h"

#include <ibvr/formats/camera_model.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <limits>
#include <mutex>
#include <new>
#include <numbers>
#include <string>
#include <system_error>
#include <thread>

namespace ibvr::baker {

using detail::kInf;
using detail::RayCasterImpl;

namespace {

constexpr uint32_t kTile = 16;
constexpr size_t kTilePixels = size_t(kTile) * kTile;
// Floats from one image's tile to the next in a thread's scratch: a tile's RGBA and a cache line,
// so that the images of one pixel, written one after the other, do not all fall in one set of the
// L1 cache (a tile is 4 KiB).
constexpr size_t kTileStride = kTilePixels * 4 + 16;
constexpr uint64_t kMaxOutputPixels = uint64_t(1) << 30;  // slices * width * height
constexpr double kMaxSamplesPerRay = double(1 << 24);

}  // namespace

Status RayCasterImpl::init(const Volume& volume, const TransferFunction& tf, const RenderParams& params) {
    const VolumeInfo& info = volume.info();
    m_params = params;
    m_tf = tf;
    if (tf.color.empty() && tf.opacity.empty()) return Status::error(tf.name + ": transfer function: no points");
    if (!(tf.unit_distance > 0) || !std::isfinite(tf.unit_distance))
        return Status::error(tf.name + ": ScalarOpacityUnitDistance: must be a positive number");
    double min_spacing = kInf, diag2 = 0;
    for (int a = 0; a < 3; ++a) {
        if (!(info.spacing[a] > 0) || !std::isfinite(info.spacing[a]) || !std::isfinite(info.origin[a]))
            return Status::error(info.source + ": spacing/origin: must be finite, spacing positive");
        min_spacing = std::min(min_spacing, info.spacing[a]);
        m_origin[a] = info.origin[a];
        m_spacing[a] = info.spacing[a];
        m_box_min[a] = info.boxMin()[a];
        m_box_max[a] = info.boxMax()[a];
        diag2 += (m_box_max[a] - m_box_min[a]) * (m_box_max[a] - m_box_min[a]);
    }
    m_step = params.step > 0 ? params.step : 0.5 * min_spacing;
    m_inv_step = 1.0 / m_step;
    if (!std::isfinite(m_step)) return Status::paramError("step", "step: must be a finite number");
    if (std::sqrt(diag2) / m_step > kMaxSamplesPerRay)
        return Status::paramError("step", "step: " + std::to_string(m_step) +
                                              " is too small for this volume (more than " +
                                              std::to_string(int64_t(kMaxSamplesPerRay)) + " samples per ray)");
    for (const auto& p : params.clip) {
        const double nn = p[0] * p[0] + p[1] * p[1] + p[2] * p[2];
        if (!(nn > 0) || !std::isfinite(nn) || !std::isfinite(p[3]))
            return Status::paramError("clip", "clip: plane needs a finite, non-zero normal (A,B,C)");
    }
    if (params.table_size < 2 || params.table_size > (1u << 20))
        return Status::error("table_size: must be in [2, 2^20]");
    if (!(params.termination_transmittance >= 0 && params.termination_transmittance < 1))
        return Status::error("termination_transmittance: must be in [0, 1)");
    m_eps = float(params.termination_transmittance);
    {
        const ShadingParams& sp = params.shading;
        for (const auto& [name, v] :
             {std::pair{"ambient", sp.ambient}, std::pair{"diffuse", sp.diffuse}, std::pair{"specular", sp.specular},
              std::pair{"specular power", sp.specular_power}, std::pair{"flat gradient", sp.flat_gradient}})
            if (!(v >= 0.0f) || !std::isfinite(v))
                return Status::paramError("shading", std::string("shading: ") + name + " must be a finite number >= 0");
        // Table coordinates span (table_size - 1) over the value range.
        m_flat = double(sp.flat_gradient) * double(params.table_size - 1) / min_spacing;
    }
    m_threads = params.threads ? params.threads : std::max(1u, std::thread::hardware_concurrency());

    if (Status s = detail::buildBrickedVolume(volume, params.table_size, m_threads, &m_vol); !s.ok()) return s;
    detail::buildClassificationTable(tf, m_vol, m_step, params.table_size, &m_table);
    m_lerp_table = hwy::AllocateAligned<float>(size_t(m_table.size) * 8);
    if (!m_lerp_table) return Status::error("the classification table: out of memory");
    for (size_t i = 0; i < m_table.size; ++i)
        for (size_t c = 0; c < 4; ++c) {
            m_lerp_table[i * 8 + c] = m_table.rgba[i * 4 + c];
            m_lerp_table[i * 8 + 4 + c] = m_table.rgba[i * 4 + 4 + c] - m_table.rgba[i * 4 + c];
        }
    // Exact classification can be non-zero between two zero table entries, so only the table
    // path may skip bricks classified through the table.
    const bool skip = params.empty_space_skipping && !params.exact_classification;
    m_skip.assign(m_vol.brick_min.size(), 0);
    if (skip)
        for (size_t b = 0; b < m_skip.size(); ++b)
            m_skip[b] = m_table.transparent(m_vol.brick_min[b], m_vol.brick_max[b]) ? 1 : 0;
    detail::chessboardDistance(m_vol, m_skip, &m_dist);
    return Status::success();
}

RayCasterImpl::PixelScratch::PixelScratch(size_t slices, size_t pixels) {
    constexpr size_t kLine = 64;
    auto lines = [](size_t bytes) { return (bytes + kLine - 1) / kLine * kLine; };
    const size_t sizes[6] = {lines(slices * sizeof(double)),        lines((slices + 1) * sizeof(int64_t)),
                             lines((slices + 1) * sizeof(int64_t)), lines(slices * sizeof(Accum)),
                             lines(slices * sizeof(Accum)),         lines(pixels * 4 * sizeof(float))};
    size_t total = 0;
    for (size_t b : sizes) total += b;
    m_block.resize(total + 2 * kLine);  // a line of padding before and after
    unsigned char* at = m_block.data() + (kLine - reinterpret_cast<uintptr_t>(m_block.data()) % kLine);
    bound = new (at) double[slices];
    at += sizes[0];
    first = new (at) int64_t[slices + 1];
    at += sizes[1];
    cut = new (at) int64_t[slices + 1];
    at += sizes[2];
    head = new (at) Accum[slices];
    at += sizes[3];
    segment = new (at) Accum[slices];
    at += sizes[4];
    px = new (at) float[pixels * 4];
}

bool RayCasterImpl::setupRay(const double o[3], const double d[3], Ray* r) const {
    double tb0 = 0.0, tb1 = kInf;  // t >= 0: only what lies in front of the eye (plane)
    for (int a = 0; a < 3; ++a) {
        r->o[a] = o[a];
        r->d[a] = d[a];
        if (d[a] == 0.0) {
            if (o[a] < m_box_min[a] || o[a] > m_box_max[a]) return false;
            continue;
        }
        double ta = (m_box_min[a] - o[a]) / d[a], tb = (m_box_max[a] - o[a]) / d[a];
        if (ta > tb) std::swap(ta, tb);
        tb0 = std::max(tb0, ta);
        tb1 = std::min(tb1, tb);
    }
    if (!(tb0 < tb1)) return false;
    double t0 = tb0, t1 = tb1;
    for (const auto& p : m_params.clip) {
        const double f0 = p[0] * o[0] + p[1] * o[1] + p[2] * o[2] + p[3];
        const double f1 = p[0] * d[0] + p[1] * d[1] + p[2] * d[2];
        if (f1 == 0.0) {
            if (f0 < 0.0) return false;
        } else if (f1 > 0.0) {
            t0 = std::max(t0, -f0 / f1);
        } else {
            t1 = std::min(t1, -f0 / f1);
        }
    }
    if (!(t0 < t1)) return false;
    r->anchor = tb0;
    r->t0 = t0;
    r->t1 = t1;
    for (int a = 0; a < 3; ++a) {
        r->ov[a] = (o[a] - m_origin[a]) / m_spacing[a];
        r->dv[a] = d[a] / m_spacing[a];
        r->inv_dv[a] = r->dv[a] != 0.0 ? 1.0 / r->dv[a] : kInf;
    }
    r->j_end = firstLatticeAtOrAfter(*r, t1);
    return true;
}
Status RayCasterImpl::render(const formats::Camera& camera, const std::vector<double>* depths, bool fronts,
                             std::vector<formats::ImageRGBA>* out, RenderStats* stats) {
    const auto start = std::chrono::steady_clock::now();
    if (Status s = validateCamera(camera); !s.ok()) return s;
    std::vector<std::array<double, 4>> planes;
    if (depths) {
        if (depths->empty()) return Status::error("slice depths: need at least one");
        for (size_t k = 0; k < depths->size(); ++k) {
            if (!std::isfinite((*depths)[k])) return Status::error("slice depths: must be finite numbers");
            if (k > 0 && !((*depths)[k] > (*depths)[k - 1]))
                return Status::error("slice depths: must be strictly increasing");
            planes.push_back(slicePlane(camera, (*depths)[k]));
        }
    }
    const size_t k_count = depths ? depths->size() : 1;
    const size_t images = fronts ? 2 * k_count : k_count;
    const uint64_t pixels = uint64_t(camera.width) * camera.height;
    if (pixels * images > kMaxOutputPixels)
        return Status::error("slices x width x height: more than 2^30 output pixels");
    // The images the caller passes in are reused (a view set renders into the same memory view
    // after view: memory a process touches for the first time is slow on a virtual machine); every
    // pixel is written below, so they need no clearing.
    try {
        out->resize(images);
        for (auto& img : *out) {
            img.width = camera.width;
            img.height = camera.height;
            img.rgba.resize(size_t(pixels) * 4);
        }
    } catch (const std::bad_alloc&) {
        return Status::error("out of memory for the output images");
    }

    const formats::CameraFrame frame = formats::cameraFrame(camera);
    // Pixels whose rays cannot meet the box: outside the projection of its corners by more than a
    // pixel (a margin far above any rounding). Only when every corner is in front of the eye.
    double cull[4] = {-kInf, kInf, -kInf, kInf};  // x0, x1, y0, y1: pixel centres inside are cast
    {
        double lo_x = kInf, hi_x = -kInf, lo_y = kInf, hi_y = -kInf;
        bool in_front = true;
        for (int c = 0; c < 8; ++c) {
            const glm::dvec3 corner((c & 1 ? m_box_max : m_box_min)[0], (c & 2 ? m_box_max : m_box_min)[1],
                                    (c & 4 ? m_box_max : m_box_min)[2]);
            double sx, sy, z;
            frame.project(corner, &sx, &sy, &z);
            if (!frame.ortho && !(z > 0)) in_front = false;
            lo_x = std::min(lo_x, sx), hi_x = std::max(hi_x, sx), lo_y = std::min(lo_y, sy), hi_y = std::max(hi_y, sy);
        }
        if (in_front && std::isfinite(lo_x + hi_x + lo_y + hi_y)) {
            cull[0] = lo_x - 1.0, cull[1] = hi_x + 1.0, cull[2] = lo_y - 1.0, cull[3] = hi_y + 1.0;
        }
    }
    auto mayHit = [&cull](uint32_t x, uint32_t y) {
        const double cx = double(x) + 0.5, cy = double(y) + 0.5;
        return cx >= cull[0] && cx <= cull[1] && cy >= cull[2] && cy <= cull[3];
    };
    const uint32_t tiles_x = (camera.width + kTile - 1) / kTile, tiles_y = (camera.height + kTile - 1) / kTile;
    const uint64_t tile_count = uint64_t(tiles_x) * tiles_y;
    std::atomic<uint64_t> next_tile{0};
    std::atomic<uint64_t> done_tiles{0};
    std::atomic<uint64_t> total_samples{0};
    std::mutex progress_mutex;
    const auto& progress = m_params.progress;

    auto worker = [&]() {
        PixelScratch sc(k_count, images * kTileStride / 4);
        uint64_t samples = 0;
        auto finishTile = [&] {
            const uint64_t done = done_tiles.fetch_add(1) + 1;
            if (progress) {
                std::lock_guard<std::mutex> lock(progress_mutex);
                progress(done, tile_count);
            }
        };
        for (;;) {
            const uint64_t tile = next_tile.fetch_add(1);
            if (tile >= tile_count) break;
            const uint32_t x0 = uint32_t(tile % tiles_x) * kTile, y0 = uint32_t(tile / tiles_x) * kTile;
            const uint32_t x1 = std::min(x0 + kTile, camera.width), y1 = std::min(y0 + kTile, camera.height);
            // Pixels whose rays miss are cleared once the tile is done: in the output images at once
            // when no ray of the tile hits (writing every image's scratch pixel by pixel, the
            // images' tiles apart, cost more than the rays of a slice set's border tiles).
            bool missed[kTilePixels];
            bool any_hit = false;
            for (uint32_t y = y0; y < y1; ++y) {
                for (uint32_t x = x0; x < x1; ++x) {
                    float* const px = sc.px + (size_t(y - y0) * kTile + (x - x0)) * 4;
                    glm::dvec3 origin, dir;
                    Ray r;
                    bool hit = mayHit(x, y);
                    if (hit) {
                        frame.pixelRay(x, y, &origin, &dir);
                        if (!frame.ortho) dir = formats::unit(dir);
                        const double o[3] = {origin.x, origin.y, origin.z}, d[3] = {dir.x, dir.y, dir.z};
                        hit = setupRay(o, d, &r);
                    }
                    missed[size_t(y - y0) * kTile + (x - x0)] = !hit;
                    if (!hit) continue;
                    any_hit = true;
                    integrate(r, planes, fronts, &sc, px, kTileStride, &samples);
                }
            }
            if (!any_hit) {
                for (size_t k = 0; k < images; ++k)
                    for (uint32_t y = y0; y < y1; ++y)
                        std::fill_n(&(*out)[k].rgba[(size_t(y) * camera.width + x0) * 4], size_t(x1 - x0) * 4, 0.0f);
                finishTile();
                continue;
            }
            for (uint32_t y = y0; y < y1; ++y)  // transparent black
                for (uint32_t x = x0; x < x1; ++x)
                    if (missed[size_t(y - y0) * kTile + (x - x0)])
                        for (size_t k = 0; k < images; ++k)
                            std::fill_n(sc.px + k * kTileStride + (size_t(y - y0) * kTile + (x - x0)) * 4, 4, 0.0f);
            // The tile into the images, row by row: written pixel by pixel, the lines two threads'
            // tiles share (rows of neighbouring tiles meet inside a cache line) went back and forth.
            for (size_t k = 0; k < images; ++k)
                for (uint32_t y = y0; y < y1; ++y)
                    std::copy_n(sc.px + k * kTileStride + size_t(y - y0) * kTile * 4, size_t(x1 - x0) * 4,
                                &(*out)[k].rgba[(size_t(y) * camera.width + x0) * 4]);
            finishTile();
        }
        total_samples += samples;
    };
    const unsigned workers = unsigned(std::min<uint64_t>(m_threads, tile_count));
    std::vector<std::thread> pool;
    try {
        for (unsigned w = 1; w < workers; ++w) pool.emplace_back(worker);
    } catch (const std::system_error&) {
        // Fewer threads than asked only costs time; the result does not depend on the count.
    }
    worker();
    for (auto& t : pool) t.join();

    if (stats) {
        stats->rays = pixels;
        stats->samples = total_samples.load();
        stats->seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    }
    return Status::success();
}

Status RayCasterImpl::renderTruth(const formats::Camera& camera, formats::ImageRGBA* out, RenderStats* stats) {
    std::vector<formats::ImageRGBA> images(1);
    images[0] = std::move(*out);  // its memory is reused
    if (Status s = render(camera, nullptr, false, &images, stats); !s.ok()) return s;
    *out = std::move(images[0]);
    return Status::success();
}

Status RayCasterImpl::renderSlices(const formats::Camera& camera, const std::vector<double>& depths,
                                   std::vector<formats::ImageRGBA>* out, RenderStats* stats,
                                   std::vector<formats::ImageRGBA>* fronts) {
    if (fronts) {  // the front images of an earlier call go back in, so that their memory is reused
        out->resize(std::min(out->size(), depths.size()));
        for (formats::ImageRGBA& f : *fronts) out->push_back(std::move(f));
        fronts->clear();
    }
    if (Status s = render(camera, &depths, fronts != nullptr, out, stats); !s.ok()) return s;
    if (fronts) {
        fronts->assign(std::make_move_iterator(out->begin() + std::ptrdiff_t(depths.size())),
                       std::make_move_iterator(out->end()));
        out->resize(depths.size());
    }
    return Status::success();
}

Status RayCaster::create(const Volume& volume, const TransferFunction& tf, const RenderParams& params,
                         std::unique_ptr<RayCaster>* out) {
    auto impl = std::make_unique<RayCasterImpl>();
    if (Status s = impl->init(volume, tf, params); !s.ok()) return s;
    *out = std::move(impl);
    return Status::success();
}

}  // namespace ibvr::baker
