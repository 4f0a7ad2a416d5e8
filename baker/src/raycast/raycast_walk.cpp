// baker/src/raycast/raycast_walk.cpp: one ray of the ray caster (raycast_impl.h): the lattice of
// sample positions, the walk over the bricks (3-D DDA with empty-space leaps), the stretches of
// samples through visible bricks (SIMD for the common case, raycast_simd.h), shading, the partial samples on
// planes, and the cut into slice segments folded back to front. Compiled, like raycast.cpp, with
// -ffp-contract=off (baker/CMakeLists.txt): the SIMD and scalar kernels must round alike.
#include "raycast_impl.h"
#include "raycast_kernel.h"
#include "raycast_simd.h"

#include <hwy/cache_control.h>

#include <algorithm>
#include <cmath>

namespace ibvr::baker::detail {

namespace {

// std::ceil for the walk's sample counts (finite, far inside int64): without SSE4.1 (this file's
// baseline), std::ceil is a library call, and the walk makes one per brick.
inline int64_t ceilToInt(double x) {
    const int64_t i = int64_t(x);  // towards zero: ceil for x <= 0, floor or x for x > 0
    return i + int64_t(double(i) < x);
}

}  // namespace

int64_t RayCasterImpl::firstLatticeAtOrAfter(const Ray& r, double t) const {
    // ceil() of the quotient (times the inverse: a division per plane and ray cost more), then
    // corrected against the lattice positions as they are computed everywhere else (anchor +
    // j*step), so the answer is exact for those positions.
    int64_t j = std::max<int64_t>(0, ceilToInt((t - r.anchor) * m_inv_step));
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
int RayCasterImpl::compositeRun(const Ray& r, const detail::RunParams& p, const T* storage, int64_t j, int n,
                                Accum* acc) const {
    const float scale = m_vol.scale;
    const float eps = m_eps;
    float c0 = acc->c[0], c1 = acc->c[1], c2 = acc->c[2], tr = acc->t;
    int i = 0;
    int64_t frame_block = -1;
    detail::SampleFrame f{};
    while (i < n) {
        const int64_t at = j + i, block = at - at % detail::kFrameBlock;
        if (block != frame_block) f = detail::sampleFrame(p, block), frame_block = block;
        int32_t rel[3];
        float l[3];
        detail::samplePosition(f, p, int(at - block), rel, l);
        const int32_t b[3] = {f.b[0] + rel[0], f.b[1] + rel[1], f.b[2] + rel[2]};
        const T* brick = storage + m_vol.brickIndex(b[0], b[1], b[2]) * detail::kBrickStride<T>;
        const float u = scale * detail::trilinear(brick, l[0], l[1], l[2]);
        float e[4];
        const double q[3] = {0, 0, 0};
        classifyAt<kMode, false>(r, q, u, e);
        if constexpr (kShade) {
            if (e[3] > 0.0f) shadeInBrick(r, b, brick, l[0], l[1], l[2], e);
        }
        c0 += tr * e[0];
        c1 += tr * e[1];
        c2 += tr * e[2];
        tr *= 1.0f - e[3];
        ++i;
        if (tr < eps) break;
    }
    *acc = Accum{{c0, c1, c2}, tr};
    return i;
}

template <typename T, Classify kMode, bool kShade>
int RayCasterImpl::compositeStretch(const Ray& r, const detail::RunParams& p, const T* storage, int64_t j, int n,
                                    const int64_t* cuts, size_t* cur, Accum* accs) const {
    if constexpr (kMode == Classify::Table && !kShade) {
        // The common case, in SIMD (raycast_simd.h; bit-exact with compositeRun's loop).
        while (cuts[*cur + 1] <= j) ++*cur;
        if (cuts[*cur + 1] >= j + n) {  // within one segment (a truth render's only one)
            Accum* acc = &accs[*cur];
            float run[4] = {acc->c[0], acc->c[1], acc->c[2], acc->t};
            const int i = detail::compositeRun(p, storage, j, n, run);
            *acc = Accum{{run[0], run[1], run[2]}, run[3]};
            return i;
        }
        return detail::compositeRunCut(p, storage, j, n, cuts, cur, accs);
    } else {
        int taken = 0;
        for (int64_t at = j, end = j + n; at < end;) {
            while (cuts[*cur + 1] <= at) ++*cur;
            const int64_t part_end = std::min(end, cuts[*cur + 1]);
            Accum* acc = &accs[*cur];
            taken += compositeRun<T, kMode, kShade>(r, p, storage, at, int(part_end - at), acc);
            if (acc->t < m_eps) break;
            at = part_end;
        }
        return taken;
    }
}

detail::RunParams RayCasterImpl::runParams(const Ray& r) const {
    detail::RunParams p;
    for (int a = 0; a < 3; ++a) {
        p.bricks[a] = m_vol.bricks[a];
        p.ov[a] = r.ov[a];
        p.dv[a] = r.dv[a];
        p.d[a] = float(r.dv[a] * m_step);
    }
    p.anchor = r.anchor;
    p.step = m_step;
    p.scale = m_vol.scale;
    p.table = m_lerp_table.get();
    p.last_index = int(m_table.size) - 1;
    p.eps = m_eps;
    return p;
}

template <typename T, Classify kMode, bool kShade>
void RayCasterImpl::march(const Ray& r, const detail::RunParams& p, const int64_t* cuts, size_t segments, Accum* accs,
                          uint64_t* samples) const {
    const T* storage = m_vol.brick<T>(0);
    uint64_t count = 0;
    // The walk starts at the first cut and again past each segment that turns opaque. Which
    // samples a segment takes does not depend on where the walk started (samplePosition places
    // them; marchFrom), so each segment is what a walk of its own would give.
    size_t cur = 0;  // the segment being composited
    for (int64_t ja = cuts[0];;) {
        while (cur < segments && cuts[cur + 1] <= ja) ++cur;
        if (cur >= segments) break;
        if (marchFrom<T, kMode, kShade>(r, p, storage, ja, cuts, segments, &cur, accs, &count)) break;
        ja = cuts[++cur];
    }
    *samples += count;
}

// One walk of march from lattice sample ja; true when it reached the end of the last segment,
// false when segment *cur turned opaque (the caller walks on from the next one).
template <typename T, Classify kMode, bool kShade>
bool RayCasterImpl::marchFrom(const Ray& r, const detail::RunParams& p, const T* storage, int64_t ja,
                              const int64_t* cuts, size_t segments, size_t* cur, Accum* accs, uint64_t* count) const {
    const double s = m_step;
    const int64_t jb = cuts[segments];
    const double t_last = r.anchor + double(jb) * s;
    // A stretch: the samples from run_j on in consecutive bricks that are not skipped, composited
    // in one call per segment it crosses when the walk reaches a skipped brick or the end (most of
    // a call's cost is its set-up, and a stretch spans about five bricks). Inside a stretch the
    // walk only notes where the last brick ends (t_run_end) and fetches the bricks ahead of their
    // use. A stretch longer than 4 kRunChunk samples is composited early, so that a ray that turns
    // opaque has not walked far ahead.
    const double stretch_t = 4.0 * detail::kRunChunk * s;
    bool in_run = false, opaque = false;
    int64_t run_j = ja;
    double t_run_end = -kInf;
    // Composites [run_j, the first sample at or past t_end), each sample into its segment, and
    // says whether a segment went opaque (then *cur is that segment).
    auto flush = [&](double t_end) {
        const int64_t je = t_end < t_last ? std::clamp<int64_t>(ceilToInt((t_end - r.anchor) / s), run_j, jb) : jb;
        if (je > run_j) {
            *count +=
                uint64_t(compositeStretch<T, kMode, kShade>(r, p, storage, run_j, int(je - run_j), cuts, cur, accs));
            opaque = accs[*cur].t < m_eps;
        }
        run_j = je;
        return opaque;
    };
    // 3-D DDA over the bricks (Amanatides & Woo): stepping over a transparent brick costs a
    // comparison and a multiply-add; from a transparent brick far from any visible one the walk
    // leaps (m_dist). The bricks only decide which samples are composited; where each sample lies
    // and which brick it reads is samplePosition's (raycast_kernel.h), whatever the walk's rounding.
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
            const double x = r.ov[a] + t * r.dv[a];
            b[a] = std::clamp(int32_t(std::floor(x / kBrickCells)), 0, m_vol.bricks[a] - 1);
            step_b[a] = r.dv[a] > 0 ? 1 : r.dv[a] < 0 ? -1 : 0;
            t_max[a] = exitAt(a, b[a]);
        }
    }
    const int64_t stride[3] = {int64_t(step_b[0]), int64_t(step_b[1]) * m_vol.bricks[0],
                               int64_t(step_b[2]) * m_vol.bricks[0] * m_vol.bricks[1]};
    int64_t bi = int64_t(m_vol.brickIndex(b[0], b[1], b[2]));
    double t_pending = -kInf;  // exit of the last transparent brick passed over
    double t_run_start = 0;    // where the stretch's first brick ends
    for (;;) {
        const int axis = t_max[0] < t_max[1] ? (t_max[0] < t_max[2] ? 0 : 2) : (t_max[1] < t_max[2] ? 1 : 2);
        const double t_exit = t_max[axis];
        if (!m_skip[size_t(bi)]) {
            if (!in_run) {
                // The stretch starts at the first sample past the last skipped brick: ceil() of
                // the exits is monotone along the walk, so computing it only for the last of a
                // run of skipped bricks gives the j a full walk would give.
                if (t_pending > -kInf) {
                    run_j = std::clamp<int64_t>(ceilToInt((t_pending - r.anchor) / s), run_j, jb);
                    t_pending = -kInf;
                }
                in_run = true;
                t_run_start = t_exit;
            }
            t_run_end = t_exit;
            // Loaded while the walk goes on to the stretch's next bricks: the compositing is
            // otherwise bound by the latency of each brick's first loads.
            const char* brick = reinterpret_cast<const char*>(m_vol.brick<T>(size_t(bi)));
            for (size_t at = 0; at < detail::kBrickStride<T> * sizeof(T); at += 64) hwy::Prefetch(brick + at);
            if (t_exit >= t_last) break;  // the stretch reaches the end
            if (t_exit - t_run_start > stretch_t) {
                if (flush(t_exit)) break;
                t_run_start = t_exit;
            }
        } else {
            if (in_run) {
                in_run = false;
                if (flush(t_run_end)) break;
            }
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
    if (in_run && !opaque) flush(t_run_end);
    return !opaque;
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
    const detail::RunParams p = runParams(r);
    auto typed = [&](auto tag, const int64_t* cuts, size_t n, Accum* accs) {
        using T = decltype(tag);
        if (exact)
            shaded ? march<T, Classify::Exact, true>(r, p, cuts, n, accs, samples)
                   : march<T, Classify::Exact, false>(r, p, cuts, n, accs, samples);
        else
            shaded ? march<T, Classify::Table, true>(r, p, cuts, n, accs, samples)
                   : march<T, Classify::Table, false>(r, p, cuts, n, accs, samples);
    };
    // One walk from front to back: per slice its head sample (ON the plane, standing for the
    // distance to the next lattice point) and its segment of lattice samples up to the next slice.
    const int64_t j_last = r.j_end - 1;  // stands for [t_last, t1): partial weight
    // Lattice samples [starts[k], starts[k + 1]) into segs[k] for k < n, the ray's last one with
    // its partial weight (cuts: n + 1 scratch).
    auto segments = [&](const int64_t* starts, size_t n, int64_t* cuts, Accum* segs) {
        for (size_t k = 0; k <= n; ++k) cuts[k] = std::min(starts[k], j_last);
        if (cuts[0] < cuts[n]) {
            switch (m_vol.type) {
                case detail::BrickType::UInt8: typed(uint8_t{}, cuts, n, segs); break;
                case detail::BrickType::UInt16: typed(uint16_t{}, cuts, n, segs); break;
                case detail::BrickType::Float: typed(float{}, cuts, n, segs); break;
            }
        }
        for (size_t k = 0; k < n; ++k)
            if (j_last >= starts[k] && j_last < starts[k + 1] && !(segs[k].t < m_eps)) {
                const double tl = r.anchor + double(j_last) * s;
                partialSample(r, tl, (r.t1 - tl) / s, &segs[k], samples);
            }
    };
    sc->first[k_count] = r.j_end;
    for (size_t k = 0; k < k_count; ++k) {
        const double b = sc->bound[k];
        const int64_t m = sc->first[k];
        Accum head;
        if (b < r.t1) {
            const double next = m < r.j_end ? r.anchor + double(m) * s : r.t1;
            partialSample(r, b, (next - b) / s, &head, samples);
        }
        sc->head[k] = head;
        sc->segment[k] = Accum{};
    }
    segments(sc->first, k_count, sc->cut, sc->segment);
    if (fronts) {
        // Front slice k = everything in front of plane k: what lies before plane 0 (nothing for
        // planes that start at the box, as evenSliceDepths' do), then head_j over segment_j for j < k.
        Accum front;
        const double b0 = sc->bound[0];
        if (!planes.empty() && b0 > r.t0) {
            const int64_t m0 = std::min(firstLatticeAtOrAfter(r, r.t0), r.j_end);
            const double next = m0 < r.j_end ? r.anchor + double(m0) * s : r.t1;
            partialSample(r, r.t0, (std::min(next, b0) - r.t0) / s, &front, samples);
            if (!(front.t < m_eps)) {
                const int64_t starts[2] = {m0, sc->first[0]};
                int64_t cuts[2];
                segments(starts, 1, cuts, &front);
            }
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

}  // namespace ibvr::baker::detail
