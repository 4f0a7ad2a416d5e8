// baker/src/raycast/raycast.cpp: the emission-absorption ray caster (truth renders and ray slices).
// What the images mean is specified in ibvr/baker/raycast.h; this file is the how:
// - pixels are independent: tiles of 16x16 are handed to `threads` workers through an atomic
//   counter, and each pixel's value depends on nothing but its ray, hence the same bytes for any
//   thread count and no seams between tiles;
// - along a ray, the lattice is walked brick by brick (8^3 cells, bricked copy with a one-node
//   apron): per brick one exit computation, then the SIMD loop of trilinear fetch + table lookup +
//   front-to-back compositing inside ~3 KB of voxels (raycast_simd.h), the next brick prefetched;
//   empty bricks are jumped over, far from visible ones many at a time;
// - ray slices: each ray is cut at the slice planes into segments, every segment composited front
//   to back in the same single walk, then folded back to front (slice k = head_k over segment k
//   over slice k+1 without its head), so all slices cost one pass plus one sample per plane.
#include <ibvr/baker/raycast.h>

#include "raycast_bricks.h"
#include "raycast_kernel.h"
#include "raycast_simd.h"

#include <hwy/cache_control.h>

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

using detail::BrickedVolume;
using detail::ClassificationTable;
using detail::kBrickCells;

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr uint32_t kTile = 16;
constexpr uint64_t kMaxOutputPixels = uint64_t(1) << 30;  // slices * width * height
constexpr double kMaxSamplesPerRay = double(1 << 24);

// Premultiplied colour and transmittance of a composited stretch of ray.
struct Accum {
    float c[3] = {0, 0, 0};
    float t = 1;
};

// front over back
Accum over(const Accum& front, const Accum& back) {
    Accum r;
    for (int k = 0; k < 3; ++k) r.c[k] = front.c[k] + front.t * back.c[k];
    r.t = front.t * back.t;
    return r;
}

enum class Classify { Table, Exact };

class RayCasterImpl final : public RayCaster {
public:
    Status init(const Volume& volume, const TransferFunction& tf, const RenderParams& params);
    Status renderTruth(const formats::Camera& camera, formats::ImageRGBA* out, RenderStats* stats) override;
    Status renderSlices(const formats::Camera& camera, const std::vector<double>& depths,
                        std::vector<formats::ImageRGBA>* out, RenderStats* stats,
                        std::vector<formats::ImageRGBA>* fronts) override;
    double step() const override { return m_step; }
    uint64_t brickBytes() const override { return m_vol.storage.size(); }
    bool bricksInScratchFile() const override { return m_vol.storage.fileBacked(); }
    void setProgress(std::function<void(uint64_t, uint64_t)> progress) override {
        m_params.progress = std::move(progress);
    }

private:
    struct Ray {
        double o[3], d[3];               // world, |d| = 1
        double ov[3], dv[3], inv_dv[3];  // voxel coordinates
        double anchor = 0;               // t of lattice sample 0 (box entry, or 0 inside the box)
        double t0 = 0, t1 = 0;           // kept interval (box, t >= 0, clip planes)
        int64_t j_end = 0;               // lattice samples j < j_end lie in [anchor, t1)
    };
    struct PixelScratch {
        std::vector<double> bound;   // per slice: where its integral starts
        std::vector<int64_t> first;  // per slice: first lattice sample at or after bound
        std::vector<Accum> head, segment;
    };

    bool setupRay(const double o[3], const double d[3], Ray* r) const;
    int64_t firstLatticeAtOrAfter(const Ray& r, double t) const;
    template <typename T, Classify kMode, bool kShade>
    void march(const Ray& r, int64_t ja, int64_t jb, Accum* acc, uint64_t* samples) const;
    // Composites the n samples of `brick` from local position l stepping d per sample into acc
    // (colour c, transmittance t), stopping early below the termination threshold; returns how
    // many were taken.
    template <typename T, Classify kMode, bool kShade>
    int compositeRun(const Ray& r, const int32_t b[3], const T* brick, const float l[3], const float d[3], int n,
                     Accum* acc) const;
    template <Classify kMode, bool kShade>
    void classifyAt(const Ray& r, const double p[3], float u, float e[4]) const;
    void partialSample(const Ray& r, double t, double weight, Accum* acc, uint64_t* samples) const;
    void shade(const Ray& r, const double p[3], float e[4]) const;
    // shade() for a sample at brick-local (x, y, z) of brick b: the gradient's fetches that stay in
    // the brick read it directly (the same values BrickedVolume::sample gives there), the others
    // through sample().
    template <typename T>
    void shadeInBrick(const Ray& r, const int32_t b[3], const T* brick, float x, float y, float z, float e[4]) const;
    // Writes slice k at out + k * out_stride; with `fronts`, front slice k at out + (K + k) * out_stride.
    void integrate(const Ray& r, const std::vector<std::array<double, 4>>& planes, bool fronts, PixelScratch* s,
                   float* out, size_t out_stride, uint64_t* samples) const;
    // K images (K = depths->size(), or 1 for truth), then with `fronts` K front slices.
    Status render(const formats::Camera& camera, const std::vector<double>* depths, bool fronts,
                  std::vector<formats::ImageRGBA>* out, RenderStats* stats);

    BrickedVolume m_vol;
    ClassificationTable m_table;
    // The table as the SIMD loop reads it: per entry its RGBA and the difference to the next
    // entry's (8 floats; the differences are the subtractions classify() makes, so exact).
    std::vector<float> m_lerp_table;
    TransferFunction m_tf;
    RenderParams m_params;
    std::vector<uint8_t> m_skip;  // per brick: 1 = transparent, skip it
    // Per brick: the chessboard distance (in bricks, at most 255) to the nearest brick that is not
    // skipped; from a brick at distance d the walk leaps over the (2d - 1)^3 bricks around it.
    std::vector<uint8_t> m_dist;
    double m_step = 0;
    double m_flat = 0;  // ShadingParams::flat_gradient's g0 in table coordinates per world unit
    double m_box_min[3], m_box_max[3], m_origin[3], m_spacing[3];
    unsigned m_threads = 1;
    float m_eps = 0;
};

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
    m_lerp_table.assign(size_t(m_table.size) * 8, 0.0f);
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

int64_t RayCasterImpl::firstLatticeAtOrAfter(const Ray& r, double t) const {
    // ceil() of the quotient, then corrected against the lattice positions as they are computed
    // everywhere else (anchor + j*step), so the answer is exact for those positions.
    int64_t j = std::max<int64_t>(0, int64_t(std::ceil((t - r.anchor) / m_step)));
    while (j > 0 && r.anchor + double(j - 1) * m_step >= t) --j;
    while (r.anchor + double(j) * m_step < t) ++j;
    return j;
}

template <Classify kMode, bool kShade>
void RayCasterImpl::classifyAt(const Ray& r, const double p[3], float u, float e[4]) const {
    if constexpr (kMode == Classify::Table) {
        detail::classify(m_table.rgba.data(), int(m_table.size) - 1, u, e);
    } else {
        const double value = m_vol.to_table > 0 ? m_vol.value_min + double(u) / m_vol.to_table : m_vol.value_min;
        float tf[4];
        m_tf.evaluate(value, tf);
        const double a = detail::correctOpacity(tf[3], m_step / m_tf.unit_distance);
        for (int c = 0; c < 3; ++c) e[c] = float(tf[c] * a);
        e[3] = float(a);
    }
    if constexpr (kShade) {
        if (e[3] > 0.0f) shade(r, p, e);
    }
}

void RayCasterImpl::shade(const Ray& r, const double p[3], float e[4]) const {
    // Central differences of the trilinear field one voxel apart (clamped into the grid), per
    // world unit, in table coordinates (m_flat is in the same units).
    double g[3];
    for (int a = 0; a < 3; ++a) {
        double q0[3] = {p[0], p[1], p[2]}, q1[3] = {p[0], p[1], p[2]};
        q0[a] -= 1.0;
        q1[a] += 1.0;
        g[a] = (double(m_vol.sample(q1)) - double(m_vol.sample(q0))) / (2.0 * m_spacing[a]);
    }
    detail::shadeHeadlight(m_params.shading, m_flat, g, r.d, e);
}

template <typename T>
void RayCasterImpl::shadeInBrick(const Ray& r, const int32_t b[3], const T* brick, float x, float y, float z,
                                 float e[4]) const {
    const float l[3] = {x, y, z};
    double g[3];
    for (int a = 0; a < 3; ++a) {
        float v[2];
        if (l[a] >= 1.0f && l[a] < float(kBrickCells - 1)) {
            // Both neighbours lie in cells of this brick: l +- 1 is what locate() computes there.
            for (int s = 0; s < 2; ++s) {
                float m[3] = {x, y, z};
                m[a] += s ? 1.0f : -1.0f;
                v[s] = m_vol.scale * detail::trilinear(brick, m[0], m[1], m[2]);
            }
        } else {
            for (int s = 0; s < 2; ++s) {
                double q[3] = {double(b[0]) * kBrickCells + double(x), double(b[1]) * kBrickCells + double(y),
                               double(b[2]) * kBrickCells + double(z)};
                q[a] += s ? 1.0 : -1.0;
                v[s] = m_vol.sample(q);
            }
        }
        g[a] = (double(v[1]) - double(v[0])) / (2.0 * m_spacing[a]);
    }
    detail::shadeHeadlight(m_params.shading, m_flat, g, r.d, e);
}

template <typename T, Classify kMode, bool kShade>
int RayCasterImpl::compositeRun(const Ray& r, const int32_t b[3], const T* brick, const float l[3], const float d[3],
                                int n, Accum* acc) const {
    const float scale = m_vol.scale;
    const float eps = m_eps;
    const float lx = l[0], ly = l[1], lz = l[2], dx = d[0], dy = d[1], dz = d[2];
    float c0 = acc->c[0], c1 = acc->c[1], c2 = acc->c[2], tr = acc->t;
    // One sample's premultiplied colour and opacity behind what is composited so far.
    auto over = [&](const float e[4]) {
        c0 += tr * e[0];
        c1 += tr * e[1];
        c2 += tr * e[2];
        tr *= 1.0f - e[3];
    };
    int i = 0;
    if constexpr (kMode == Classify::Table && !kShade) {
        // The common case, in SIMD (raycast_simd.h; bit-exact with the loop below).
        detail::RunParams p;
        p.scale = scale;
        std::copy_n(l, 3, p.l);
        std::copy_n(d, 3, p.d);
        p.table = m_lerp_table.data();
        p.last_index = int(m_table.size) - 1;
        p.eps = eps;
        float run[4] = {c0, c1, c2, tr};
        i = detail::compositeRun(brick, p, n, run);
        c0 = run[0], c1 = run[1], c2 = run[2], tr = run[3];
    } else {
        while (i < n) {
            const float fi = float(i);
            const float x = lx + fi * dx, y = ly + fi * dy, z = lz + fi * dz;
            const float u = scale * detail::trilinear(brick, x, y, z);
            float e[4];
            const double q[3] = {0, 0, 0};
            classifyAt<kMode, false>(r, q, u, e);
            if constexpr (kShade) {
                if (e[3] > 0.0f) shadeInBrick(r, b, brick, x, y, z, e);
            }
            over(e);
            ++i;
            if (tr < eps) break;
        }
    }
    acc->c[0] = c0;
    acc->c[1] = c1;
    acc->c[2] = c2;
    acc->t = tr;
    return i;
}

template <typename T, Classify kMode, bool kShade>
void RayCasterImpl::march(const Ray& r, int64_t ja, int64_t jb, Accum* acc, uint64_t* samples) const {
    const double s = m_step;
    const float eps = m_eps;
    float c0 = acc->c[0], c1 = acc->c[1], c2 = acc->c[2], tr = acc->t;
    uint64_t count = 0;
    const float dx = float(r.dv[0] * s), dy = float(r.dv[1] * s), dz = float(r.dv[2] * s);
    if (ja >= jb) return;
    // 3-D DDA over the bricks (Amanatides & Woo): stepping over a transparent brick costs a
    // comparison and a multiply-add; only bricks with samples to composite pay for the setup
    // below, and from a transparent brick far from any visible one the walk leaps (m_dist).
    int32_t b[3], step_b[3];
    double t_max[3];
    // Where the ray leaves brick coordinate c along axis a (kInf for axes it does not move on):
    // computed from c every time, never accumulated, so a leap and a walk agree exactly.
    auto exitAt = [&r, &step_b](int a, int32_t c) {
        return step_b[a] > 0   ? (double(c + 1) * kBrickCells - r.ov[a]) * r.inv_dv[a]
               : step_b[a] < 0 ? (double(c) * kBrickCells - r.ov[a]) * r.inv_dv[a]
                               : kInf;
    };
    {
        const double t = r.anchor + double(ja) * s;
        for (int a = 0; a < 3; ++a) {
            const double p = r.ov[a] + t * r.dv[a];
            b[a] = std::clamp(int32_t(std::floor(p / kBrickCells)), 0, m_vol.bricks[a] - 1);
            step_b[a] = r.dv[a] > 0 ? 1 : r.dv[a] < 0 ? -1 : 0;
            t_max[a] = exitAt(a, b[a]);
        }
    }
    const double t_last = r.anchor + double(jb) * s;
    const int64_t stride[3] = {int64_t(step_b[0]), int64_t(step_b[1]) * m_vol.bricks[0],
                               int64_t(step_b[2]) * m_vol.bricks[0] * m_vol.bricks[1]};
    int64_t bi = int64_t(m_vol.brickIndex(b[0], b[1], b[2]));
    int64_t j = ja;
    double t_pending = -kInf;  // exit of the last transparent brick passed over
    for (;;) {
        const int axis = t_max[0] < t_max[1] ? (t_max[0] < t_max[2] ? 0 : 2) : (t_max[1] < t_max[2] ? 1 : 2);
        const double t_exit = t_max[axis];
        if (!m_skip[size_t(bi)]) {
            // Samples [j, je) lie in this brick: those before its exit. j continues from the
            // last brick passed; ceil() of the exits is monotone along the walk, so computing it
            // only for the last of a run of skipped bricks gives the j a full walk would give.
            if (t_pending > -kInf) {
                j = std::clamp<int64_t>(int64_t(std::ceil((t_pending - r.anchor) / s)), j, jb);
                t_pending = -kInf;
            }
            const int64_t je =
                t_exit < t_last ? std::clamp<int64_t>(int64_t(std::ceil((t_exit - r.anchor) / s)), j, jb) : jb;
            if (je > j) {
                const double t = r.anchor + double(j) * s;
                double p[3];
                for (int a = 0; a < 3; ++a) p[a] = r.ov[a] + t * r.dv[a];
                const T* brick = m_vol.brick<T>(size_t(bi));
                // The next brick of the walk, prefetched while this one is composited: the walk
                // is otherwise bound by the latency of each brick's first loads.
                if (const int32_t nb = b[axis] + step_b[axis]; nb >= 0 && nb < m_vol.bricks[axis]) {
                    const char* next = reinterpret_cast<const char*>(m_vol.brick<T>(size_t(bi + stride[axis])));
                    for (size_t at = 0; at < detail::kBrickValues * sizeof(T); at += 64) hwy::Prefetch(next + at);
                }
                const float lx = float(p[0] - double(b[0]) * kBrickCells);
                const float ly = float(p[1] - double(b[1]) * kBrickCells);
                const float lz = float(p[2] - double(b[2]) * kBrickCells);
                const float l[3] = {lx, ly, lz}, d[3] = {dx, dy, dz};
                Accum run{{c0, c1, c2}, tr};
                const int i = compositeRun<T, kMode, kShade>(r, b, brick, l, d, int(je - j), &run);
                c0 = run.c[0];
                c1 = run.c[1];
                c2 = run.c[2];
                tr = run.t;
                count += uint64_t(i);
                if (tr < eps) break;
            }
            j = je;
            if (j >= jb) break;
        } else {
            if (t_exit >= t_last) break;  // the rest of the ray lies in this transparent brick
            t_pending = t_exit;
            if (const int32_t reach = int32_t(m_dist[size_t(bi)]) - 1; reach >= 1) {
                // Every brick within `reach` of this one (chessboard) is transparent: leave that
                // cube at once. Per axis, the bricks crossed before the exit are those the walk
                // would step through (the same exitAt values), at most `reach` of them.
                double t_leave = kInf;
                for (int a = 0; a < 3; ++a) t_leave = std::min(t_leave, exitAt(a, b[a] + step_b[a] * reach));
                if (t_leave >= t_last) break;
                bool inside = true;
                for (int a = 0; a < 3; ++a) {
                    if (step_b[a] == 0) continue;
                    int32_t c = b[a];
                    for (int k = 0; k <= reach && exitAt(a, c) <= t_leave; ++k) c += step_b[a];
                    // Past the grid (rounding at the box faces): the ray is leaving the box, its
                    // last samples go to the edge brick as the walk's would.
                    if (c < 0 || c >= m_vol.bricks[a]) {
                        c = std::clamp(c, 0, m_vol.bricks[a] - 1);
                        inside = false;
                    }
                    b[a] = c;
                    t_max[a] = exitAt(a, c);
                }
                t_pending = t_leave;
                bi = int64_t(m_vol.brickIndex(b[0], b[1], b[2]));
                if (!inside)
                    for (int a = 0; a < 3; ++a)
                        if (step_b[a] != 0 && (b[a] + step_b[a] < 0 || b[a] + step_b[a] >= m_vol.bricks[a]))
                            t_max[a] = kInf;
                continue;
            }
        }
        // Next brick; leaving the grid (rounding at the box faces) keeps the last brick.
        const int32_t nb = b[axis] + step_b[axis];
        if (nb < 0 || nb >= m_vol.bricks[axis]) {
            t_max[axis] = kInf;
        } else {
            b[axis] = nb;
            bi += stride[axis];
            t_max[axis] = exitAt(axis, nb);
        }
    }
    acc->c[0] = c0;
    acc->c[1] = c1;
    acc->c[2] = c2;
    acc->t = tr;
    *samples += count;
}

void RayCasterImpl::partialSample(const Ray& r, double t, double weight, Accum* acc, uint64_t* samples) const {
    if (!(weight > 0)) return;
    weight = std::min(weight, 1.0);
    double p[3];
    for (int a = 0; a < 3; ++a) p[a] = r.ov[a] + t * r.dv[a];
    // In a transparent brick the sample is transparent (its value lies in the brick's range):
    // known without reading the brick, which for a ray's first and last samples is a cache miss.
    if (m_skip[m_vol.brickOf(p)]) {
        ++*samples;
        return;
    }
    const float u = m_vol.sample(p);
    float e[4];
    const bool exact = m_params.exact_classification;
    if (m_params.shading.enabled)
        exact ? classifyAt<Classify::Exact, true>(r, p, u, e) : classifyAt<Classify::Table, true>(r, p, u, e);
    else
        exact ? classifyAt<Classify::Exact, false>(r, p, u, e) : classifyAt<Classify::Table, false>(r, p, u, e);
    ++*samples;
    if (!(e[3] > 0.0f)) return;
    // The sample stands for weight*step: a_w = 1 - (1 - a_step)^weight, colour scaled alike.
    const double a = std::min(double(e[3]), 1.0);
    const double aw = a >= 1.0 ? 1.0 : -std::expm1(weight * std::log1p(-a));
    const float scale = float(aw / a);
    for (int c = 0; c < 3; ++c) acc->c[c] += acc->t * e[c] * scale;
    acc->t *= float(1.0 - aw);
}

void RayCasterImpl::integrate(const Ray& r, const std::vector<std::array<double, 4>>& planes, bool fronts,
                              PixelScratch* sc, float* out, size_t out_stride, uint64_t* samples) const {
    const size_t k_count = planes.empty() ? 1 : planes.size();
    const double s = m_step;
    for (size_t k = 0; k < k_count; ++k) {
        double b = r.t0;
        if (!planes.empty()) {
            // Same arithmetic as a clip plane in setupRay, so slice k == truth clipped at plane k.
            const auto& p = planes[k];
            const double f0 = p[0] * r.o[0] + p[1] * r.o[1] + p[2] * r.o[2] + p[3];
            const double f1 = p[0] * r.d[0] + p[1] * r.d[1] + p[2] * r.d[2];
            b = std::clamp(-f0 / f1, r.t0, r.t1);
        }
        sc->bound[k] = b;
        sc->first[k] = std::min(firstLatticeAtOrAfter(r, b), r.j_end);
    }
    const bool exact = m_params.exact_classification, shaded = m_params.shading.enabled;
    const bool wide = m_vol.type == detail::BrickType::UInt16;
    auto typed = [&](auto tag, int64_t ja, int64_t jb, Accum* acc) {
        using T = decltype(tag);
        if (exact)
            shaded ? march<T, Classify::Exact, true>(r, ja, jb, acc, samples)
                   : march<T, Classify::Exact, false>(r, ja, jb, acc, samples);
        else
            shaded ? march<T, Classify::Table, true>(r, ja, jb, acc, samples)
                   : march<T, Classify::Table, false>(r, ja, jb, acc, samples);
    };
    auto run = [&](int64_t ja, int64_t jb, Accum* acc) {
        if (ja >= jb) return;
        if (wide)
            typed(uint16_t{}, ja, jb, acc);
        else
            typed(float{}, ja, jb, acc);
    };
    // One walk from front to back: per slice its head sample (ON the plane, standing for the
    // distance to the next lattice point) and its segment of lattice samples up to the next slice.
    const int64_t j_last = r.j_end - 1;  // stands for [t_last, t1): partial weight
    // Lattice samples [m, m_next) into `seg`, the last one of the ray with its partial weight.
    auto segment = [&](int64_t m, int64_t m_next, Accum* seg) {
        run(m, std::min(m_next, j_last), seg);
        if (j_last >= m && j_last < m_next && !(seg->t < m_eps)) {
            const double tl = r.anchor + double(j_last) * s;
            partialSample(r, tl, (r.t1 - tl) / s, seg, samples);
        }
    };
    for (size_t k = 0; k < k_count; ++k) {
        const double b = sc->bound[k];
        const int64_t m = sc->first[k];
        const int64_t m_next = k + 1 < k_count ? sc->first[k + 1] : r.j_end;
        Accum head;
        if (b < r.t1) {
            const double next = m < r.j_end ? r.anchor + double(m) * s : r.t1;
            partialSample(r, b, (next - b) / s, &head, samples);
        }
        sc->head[k] = head;
        Accum seg;
        segment(m, m_next, &seg);
        sc->segment[k] = seg;
    }
    if (fronts) {
        // Front slice k = everything in front of plane k: what lies before plane 0 (nothing for
        // planes that start at the box, as evenSliceDepths' do), then head_j over segment_j for j < k.
        Accum front;
        const double b0 = sc->bound[0];
        if (!planes.empty() && b0 > r.t0) {
            const int64_t m0 = std::min(firstLatticeAtOrAfter(r, r.t0), r.j_end);
            const double next = m0 < r.j_end ? r.anchor + double(m0) * s : r.t1;
            partialSample(r, r.t0, (std::min(next, b0) - r.t0) / s, &front, samples);
            if (!(front.t < m_eps)) segment(m0, sc->first[0], &front);
        }
        for (size_t k = 0; k < k_count; ++k) {
            float* o = out + (k_count + k) * out_stride;
            o[0] = front.c[0];
            o[1] = front.c[1];
            o[2] = front.c[2];
            o[3] = 1.0f - front.t;
            front = over(over(front, sc->head[k]), sc->segment[k]);
        }
    }
    // Fold back to front: slice k = head_k over segment_k over (slice k+1 without its head).
    Accum behind;
    for (size_t k = k_count; k-- > 0;) {
        behind = over(sc->segment[k], behind);
        const Accum slice = over(sc->head[k], behind);
        float* o = out + k * out_stride;
        o[0] = slice.c[0];
        o[1] = slice.c[1];
        o[2] = slice.c[2];
        o[3] = 1.0f - slice.t;
    }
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
    try {
        out->assign(images, formats::ImageRGBA{});
        for (auto& img : *out) {
            img.width = camera.width;
            img.height = camera.height;
            img.rgba.assign(size_t(pixels) * 4, 0.0f);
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
        PixelScratch sc;
        sc.bound.resize(k_count);
        sc.first.resize(k_count);
        sc.head.resize(k_count);
        sc.segment.resize(k_count);
        std::vector<float> px(images * 4);
        uint64_t samples = 0;
        for (;;) {
            const uint64_t tile = next_tile.fetch_add(1);
            if (tile >= tile_count) break;
            const uint32_t x0 = uint32_t(tile % tiles_x) * kTile, y0 = uint32_t(tile / tiles_x) * kTile;
            const uint32_t x1 = std::min(x0 + kTile, camera.width), y1 = std::min(y0 + kTile, camera.height);
            for (uint32_t y = y0; y < y1; ++y) {
                for (uint32_t x = x0; x < x1; ++x) {
                    if (!mayHit(x, y)) continue;  // images start transparent black
                    glm::dvec3 origin, dir;
                    frame.pixelRay(x, y, &origin, &dir);
                    if (!frame.ortho) dir = formats::unit(dir);
                    const double o[3] = {origin.x, origin.y, origin.z}, d[3] = {dir.x, dir.y, dir.z};
                    Ray r;
                    if (!setupRay(o, d, &r)) continue;  // images start transparent black
                    integrate(r, planes, fronts, &sc, px.data(), 4, &samples);
                    const size_t at = (size_t(y) * camera.width + x) * 4;
                    for (size_t k = 0; k < images; ++k) std::copy_n(&px[k * 4], 4, &(*out)[k].rgba[at]);
                }
            }
            const uint64_t done = done_tiles.fetch_add(1) + 1;
            if (progress) {
                std::lock_guard<std::mutex> lock(progress_mutex);
                progress(done, tile_count);
            }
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
    std::vector<formats::ImageRGBA> images;
    if (Status s = render(camera, nullptr, false, &images, stats); !s.ok()) return s;
    *out = std::move(images[0]);
    return Status::success();
}

Status RayCasterImpl::renderSlices(const formats::Camera& camera, const std::vector<double>& depths,
                                   std::vector<formats::ImageRGBA>* out, RenderStats* stats,
                                   std::vector<formats::ImageRGBA>* fronts) {
    if (Status s = render(camera, &depths, fronts != nullptr, out, stats); !s.ok()) return s;
    if (fronts) {
        fronts->assign(std::make_move_iterator(out->begin() + std::ptrdiff_t(depths.size())),
                       std::make_move_iterator(out->end()));
        out->resize(depths.size());
    }
    return Status::success();
}

}  // namespace

Status RayCaster::create(const Volume& volume, const TransferFunction& tf, const RenderParams& params,
                         std::unique_ptr<RayCaster>* out) {
    auto impl = std::make_unique<RayCasterImpl>();
    if (Status s = impl->init(volume, tf, params); !s.ok()) return s;
    *out = std::move(impl);
    return Status::success();
}

}  // namespace ibvr::baker
