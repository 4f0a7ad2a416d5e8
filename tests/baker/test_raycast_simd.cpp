// tests/baker/test_raycast_simd.cpp: the ray caster's SIMD inner loop (baker/src/raycast/
// raycast_simd.h) against the scalar kernel it replaced, on every instruction set this machine
// runs (Highway's targets, forced one at a time), bit for bit: the loop itself on random bricks,
// tables and rays, and whole renders (truth and slices, 8-bit, 16-bit and float bricks).
#include "raycast/raycast_kernel.h"
#include "raycast/raycast_simd.h"

#include <ibvr/baker/raycast.h>

#include <gtest/gtest.h>
#include <hwy/targets.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <memory>
#include <random>
#include <string>
#include <vector>

namespace {

using namespace ibvr::baker;
using ibvr::formats::Camera;
using ibvr::formats::ImageRGBA;

// Forces one Highway target for the dispatch while alive; 0 restores the CPU's best.
struct ForceTarget {
    explicit ForceTarget(int64_t target) { hwy::SetSupportedTargetsForTest(target); }
    ~ForceTarget() { hwy::SetSupportedTargetsForTest(0); }
};

std::vector<int64_t> targets() { return hwy::SupportedAndGeneratedTargets(); }

// A grid of bricks as BrickedVolume lays them out (raycast_bricks.h): nb[0] x nb[1] x nb[2] bricks of
// 9^3 nodes each, x fastest, cut from one grid of 8 nb + 1 nodes per axis (each brick repeats its
// neighbours' face nodes), so that a trilinear value is the same whichever brick computes it.
template <typename T>
struct Bricks {
    int32_t nb[3];
    std::vector<T> grid;     // the global nodes
    std::vector<T> storage;  // the bricks

    int64_t nodes(int a) const { return int64_t(nb[a]) * detail::kBrickCells + 1; }
    T node(int64_t x, int64_t y, int64_t z) const { return grid[size_t((z * nodes(1) + y) * nodes(0) + x)]; }
    // Trilinear value of the global grid at voxel position (x, y, z), in double (clamped into the grid).
    double value(const double q[3]) const {
        int64_t i[3];
        double f[3];
        for (int a = 0; a < 3; ++a) {
            const double c = std::clamp(q[a], 0.0, double(nodes(a) - 1));
            i[a] = std::min<int64_t>(int64_t(c), nodes(a) - 2);
            f[a] = c - double(i[a]);
        }
        double v = 0;
        for (int k = 0; k < 8; ++k) {
            const int dx = k & 1, dy = (k >> 1) & 1, dz = k >> 2;
            const double w = (dx ? f[0] : 1 - f[0]) * (dy ? f[1] : 1 - f[1]) * (dz ? f[2] : 1 - f[2]);
            v += w * double(node(i[0] + dx, i[1] + dy, i[2] + dz));
        }
        return v;
    }
};

template <typename T>
Bricks<T> randomBricks(std::mt19937& rng, float range) {
    std::uniform_real_distribution<float> unit(0.0f, 1.0f);
    Bricks<T> b;
    for (int a = 0; a < 3; ++a) b.nb[a] = 1 + int(rng() % 3);
    b.grid.resize(size_t(b.nodes(0) * b.nodes(1) * b.nodes(2)));
    for (T& v : b.grid) v = T(std::floor(unit(rng) * range));
    const size_t stride = detail::kBrickStride<T>;
    b.storage.assign(size_t(b.nb[0]) * b.nb[1] * b.nb[2] * stride, T(0));
    for (int32_t bz = 0; bz < b.nb[2]; ++bz)
        for (int32_t by = 0; by < b.nb[1]; ++by)
            for (int32_t bx = 0; bx < b.nb[0]; ++bx) {
                T* brick = b.storage.data() + ((size_t(bz) * b.nb[1] + by) * b.nb[0] + bx) * stride;
                for (int z = 0; z < 9; ++z)
                    for (int y = 0; y < 9; ++y)
                        for (int x = 0; x < 9; ++x)
                            brick[x + 9 * (y + 9 * z)] = b.node(bx * 8 + x, by * 8 + y, bz * 8 + z);
            }
    return b;
}

// The scalar loop (samplePosition, trilinear, classify, composite every sample, stop below eps):
// what compositeRun must reproduce. `values`, when given, receives each sample's table coordinate.
template <typename T>
int scalarRun(const Bricks<T>& bricks, const detail::RunParams& p, const std::vector<float>& table, int64_t j, int n,
              float acc[4], std::vector<float>* values = nullptr) {
    float c0 = acc[0], c1 = acc[1], c2 = acc[2], tr = acc[3];
    int i = 0;
    while (i < n) {
        const int64_t at = j + i, block = at - at % detail::kFrameBlock;
        const detail::SampleFrame f = detail::sampleFrame(p, block);
        int32_t rel[3];
        float l[3];
        detail::samplePosition(f, p, int(at - block), rel, l);
        const size_t index =
            (size_t(f.b[2] + rel[2]) * p.bricks[1] + size_t(f.b[1] + rel[1])) * p.bricks[0] + size_t(f.b[0] + rel[0]);
        const T* brick = bricks.storage.data() + index * detail::kBrickStride<T>;
        const float u = p.scale * detail::trilinear(brick, l[0], l[1], l[2]);
        if (values) values->push_back(u);
        float e[4];
        detail::classify(table.data(), p.last_index, u, e);
        c0 += tr * e[0];
        c1 += tr * e[1];
        c2 += tr * e[2];
        tr *= 1.0f - e[3];
        ++i;
        if (tr < p.eps) break;
    }
    acc[0] = c0, acc[1] = c1, acc[2] = c2, acc[3] = tr;
    return i;
}

// The 8-float entries compositeRun reads (raycast_simd.h): RGBA and the difference to the next.
std::vector<float> lerpTable(const std::vector<float>& rgba, int size) {
    std::vector<float> out(size_t(size) * 8);
    for (int i = 0; i < size; ++i)
        for (int c = 0; c < 4; ++c) {
            out[size_t(i) * 8 + c] = rgba[size_t(i) * 4 + c];
            out[size_t(i) * 8 + 4 + c] = rgba[size_t(i) * 4 + 4 + c] - rgba[size_t(i) * 4 + c];
        }
    return out;
}

// A premultiplied table of `size` (+1 copy) entries with transparent stretches.
std::vector<float> randomTable(std::mt19937& rng, int size) {
    std::uniform_real_distribution<float> unit(0.0f, 1.0f);
    std::vector<float> t(size_t(size + 1) * 4, 0.0f);
    for (int i = 0; i < size; ++i) {
        const bool clear = (i / 7) % 3 == 0;  // every third run of 7 entries transparent
        const float a = clear ? 0.0f : unit(rng) * 0.4f;
        for (int c = 0; c < 3; ++c) t[size_t(i) * 4 + c] = unit(rng) * a;
        t[size_t(i) * 4 + 3] = a;
    }
    std::copy_n(&t[size_t(size - 1) * 4], 4, &t[size_t(size) * 4]);
    return t;
}

// A random ray through random bricks: positions start anywhere in (and a little outside) the
// grid, step up to 0.9 cells a sample per axis, and may leave the grid (clamped alike).
template <typename T>
detail::RunParams randomRay(std::mt19937& rng, const Bricks<T>& bricks, float scale, const std::vector<float>& lerp,
                            int size, float eps) {
    std::uniform_real_distribution<double> unit(0.0, 1.0);
    detail::RunParams p;
    for (int a = 0; a < 3; ++a) {
        p.bricks[a] = bricks.nb[a];
        p.ov[a] = (unit(rng) * 1.1 - 0.05) * double(bricks.nb[a] * detail::kBrickCells);
        p.dv[a] = unit(rng) - 0.5;
    }
    p.anchor = unit(rng) * 3.0 - 1.5;
    p.step = 0.3 + unit(rng) * 1.5;
    for (int a = 0; a < 3; ++a) p.d[a] = float(p.dv[a] * p.step);
    p.scale = scale;
    p.table = lerp.data();
    p.last_index = size - 1;
    p.eps = eps;
    return p;
}

// One random case of the comparisons below: a table, bricks spanning it (and a little past it, so
// the clamp of the entry is hit), a ray through them and a stretch of it (j anywhere in a block,
// n over several chunks and blocks). p points into lerp: moved, not copied.
template <typename T>
struct RandomStretch {
    std::vector<float> table, lerp;
    Bricks<T> bricks;
    detail::RunParams p;
    int64_t j = 0;
    int n = 0;
};

template <typename T>
RandomStretch<T> randomStretch(std::mt19937& rng, int k) {
    RandomStretch<T> c;
    const int size = 64 + int(rng() % 200);
    c.table = randomTable(rng, size);
    c.lerp = lerpTable(c.table, size);
    const float range = sizeof(T) == 2 ? 4000.0f : sizeof(T) == 1 ? 255.0f : float(size) * 1.1f;
    c.bricks = randomBricks<T>(rng, range);
    const float scale = sizeof(T) <= 2 ? float(size) * 1.05f / range : 1.0f;
    const float eps = k % 3 == 0 ? 0.0f : k % 3 == 1 ? 1e-4f : 0.3f;
    c.p = randomRay(rng, c.bricks, scale, c.lerp, size, eps);
    c.j = int64_t(rng() % 300);
    c.n = 1 + int(rng() % 300);
    return c;
}

template <typename T>
void compareRuns(int64_t target, std::mt19937& rng, int cases) {
    for (int k = 0; k < cases; ++k) {
        const RandomStretch<T> c = randomStretch<T>(rng, k);
        float want[4] = {0.01f * float(k % 5), 0.0f, 0.02f, 1.0f - 0.1f * float(k % 4)};
        float got[4] = {want[0], want[1], want[2], want[3]};
        const int want_n = scalarRun(c.bricks, c.p, c.table, c.j, c.n, want);
        const int got_n = detail::compositeRun(c.p, c.bricks.storage.data(), c.j, c.n, got);
        ASSERT_EQ(got_n, want_n) << hwy::TargetName(target) << " case " << k;
        ASSERT_EQ(0, std::memcmp(got, want, sizeof got))
            << hwy::TargetName(target) << " case " << k << ": " << got[0] << " " << got[1] << " " << got[2] << " "
            << got[3] << " vs " << want[0] << " " << want[1] << " " << want[2] << " " << want[3];
    }
}

// The scalar kernel's samples lie where the ray is: each sample's table coordinate is the
// trilinear value of the global grid at the ray's position in double, to float rounding, whichever
// brick and block frame it is computed in (a wrong brick, frame or local coordinate breaks this).
TEST(RaycastSimd, SamplesLieOnTheRayInTheRightBrick) {
    std::mt19937 rng(99);
    const std::vector<float> table = randomTable(rng, 256), lerp = lerpTable(table, 256);
    int checked = 0;
    for (int k = 0; k < 200; ++k) {
        const Bricks<uint16_t> bricks = randomBricks<uint16_t>(rng, 4000.0f);
        const float scale = 255.0f / 4000.0f;
        detail::RunParams p = randomRay(rng, bricks, scale, lerp, 256, 0.0f);
        const int64_t j = int64_t(rng() % 300);
        const int n = 1 + int(rng() % 300);
        // Sample j at a random point of the grid, the samples 0.02-0.1 cells apart: most stay inside.
        std::uniform_real_distribution<double> unit(0.0, 1.0);
        p.step = 0.02 + 0.08 * unit(rng);
        const double tj = p.anchor + double(j) * p.step;
        for (int a = 0; a < 3; ++a) {
            p.d[a] = float(p.dv[a] * p.step);
            p.ov[a] = unit(rng) * double(bricks.nodes(a) - 1) - tj * p.dv[a];
        }
        std::vector<float> values;
        float acc[4] = {0, 0, 0, 1};
        scalarRun(bricks, p, table, j, n, acc, &values);
        ASSERT_EQ(values.size(), size_t(n));
        for (int i = 0; i < n; ++i) {
            const double t = p.anchor + double(j + i) * p.step;
            double q[3];
            bool inside = true;
            for (int a = 0; a < 3; ++a) {
                q[a] = p.ov[a] + t * p.dv[a];
                inside = inside && q[a] >= 0.0 && q[a] <= double(bricks.nodes(a) - 1);
            }
            if (!inside) continue;  // outside the grid the kernel extrapolates from the edge cell
            const double want = double(scale) * bricks.value(q);
            ASSERT_NEAR(values[size_t(i)], want, 1e-3 * 255.0) << "case " << k << " sample " << j + i;
            ++checked;
        }
    }
    EXPECT_GT(checked, 10000);
}

// compositeRunCut against compositeRun of each segment's part: random cuts (empty segments
// among them) through random stretches, each segment's accumulator bit for bit, where each stops.
template <typename T>
void compareCutRuns(int64_t target, std::mt19937& rng, int cases) {
    for (int k = 0; k < cases; ++k) {
        const RandomStretch<T> c = randomStretch<T>(rng, k);
        const int64_t j = c.j;
        const int n = c.n;
        // Cuts: the first at or before j, then random steps (0 = an empty segment), past j + n.
        std::vector<int64_t> cuts = {j - int64_t(rng() % 3)};
        while (cuts.back() < j + n) cuts.push_back(cuts.back() + int64_t(rng() % 5 == 0 ? 0 : rng() % 40));
        const size_t segments = cuts.size() - 1;
        std::vector<detail::Accum> want(segments), got(segments);
        for (size_t s = 0; s < segments; ++s)
            want[s] = got[s] = detail::Accum{{0.01f * float(s % 3), 0.0f, 0.02f}, 1.0f - 0.05f * float(s % 4)};
        // Expected: each segment's part on its own, up to the first that turns opaque.
        int want_n = 0;
        size_t want_cur = 0;
        while (cuts[want_cur + 1] <= j) ++want_cur;
        for (int64_t at = j; at < j + n;) {
            while (cuts[want_cur + 1] <= at) ++want_cur;
            const int64_t end = std::min<int64_t>(j + n, cuts[want_cur + 1]);
            float acc[4] = {want[want_cur].c[0], want[want_cur].c[1], want[want_cur].c[2], want[want_cur].t};
            want_n += scalarRun(c.bricks, c.p, c.table, at, int(end - at), acc);
            want[want_cur] = detail::Accum{{acc[0], acc[1], acc[2]}, acc[3]};
            if (acc[3] < c.p.eps) break;
            at = end;
        }
        size_t cur = 0;
        const int got_n = detail::compositeRunCut(c.p, c.bricks.storage.data(), j, n, cuts.data(), &cur, got.data());
        ASSERT_EQ(got_n, want_n) << hwy::TargetName(target) << " case " << k;
        ASSERT_EQ(cur, want_cur) << hwy::TargetName(target) << " case " << k;
        for (size_t s = 0; s < segments; ++s)
            ASSERT_EQ(0, std::memcmp(&got[s], &want[s], sizeof(detail::Accum)))
                << hwy::TargetName(target) << " case " << k << " segment " << s << ": " << got[s].t << " vs "
                << want[s].t;
    }
}

TEST(RaycastSimd, EveryTargetCompositesBitForBitAsTheScalarKernel) {
    const std::vector<int64_t> all = targets();
    ASSERT_FALSE(all.empty());
#if HWY_ARCH_X86
    EXPECT_GE(all.size(), 2u) << "expected the baseline and at least one SIMD target on x86";
#endif
    std::string names;
    for (int64_t t : all) names += std::string(" ") + hwy::TargetName(t);
    std::printf("targets:%s\n", names.c_str());
    for (int64_t t : all) {
        ForceTarget force(t);
        EXPECT_STREQ(detail::compositeRunTarget(), hwy::TargetName(t));
        std::mt19937 rng(1234);
        compareRuns<uint8_t>(t, rng, 400);
        compareRuns<uint16_t>(t, rng, 400);
        compareRuns<float>(t, rng, 400);
        compareCutRuns<uint8_t>(t, rng, 300);
        compareCutRuns<uint16_t>(t, rng, 300);
        compareCutRuns<float>(t, rng, 300);
    }
}

// A volume with surfaces, empty space and a wide value range; 8-bit data gives 8-bit bricks, 16-bit
// data (a range past 255) 16-bit bricks, fractional data float bricks.
enum class Blobs { UInt8, UInt16, Float };
std::unique_ptr<MemoryVolume> blobs(Blobs kind) {
    const bool integer = kind != Blobs::Float;
    const double gain = kind == Blobs::UInt16 ? 40.0 : 1.0;
    const int n = 41;
    VolumeInfo info;
    info.dims = {n, n, n - 6};
    info.spacing = {1.0, 1.0, 1.5};
    info.origin = {-20, -20, -25};
    info.source_type = kind == Blobs::UInt8    ? ScalarType::UInt8
                       : kind == Blobs::UInt16 ? ScalarType::UInt16
                                               : ScalarType::Float32;
    info.source = "blobs";
    std::vector<float> v(size_t(n) * n * (n - 6));
    float lo = 1e30f, hi = -1e30f;
    for (int z = 0; z < n - 6; ++z)
        for (int y = 0; y < n; ++y)
            for (int x = 0; x < n; ++x) {
                const double r1 = std::hypot(x - 14.0, y - 20.0, z - 15.0),
                             r2 = std::hypot(x - 27.0, y - 24.0, z - 20.0);
                double f =
                    200.0 * std::exp(-r1 * r1 / 40.0) + 150.0 * std::exp(-r2 * r2 / 25.0) + 10.0 * std::sin(0.7 * x);
                f = std::max(0.0, std::min(255.0, f));
                const float value = integer ? float(std::round(f * gain)) : float(f) + 0.25f;
                v[(size_t(z) * n + y) * n + x] = value;
                lo = std::min(lo, value);
                hi = std::max(hi, value);
            }
    info.value_min = lo;
    info.value_max = hi;
    return std::make_unique<MemoryVolume>(info, std::move(v));
}

TEST(RaycastSimd, RendersAreTheSameOnEveryTarget) {
    TransferFunction tf;
    tf.name = "blobs";
    tf.color = {{0, 0.2, 0.8, 0.2}, {120, 0.9, 0.4, 0.1}, {255, 1.0, 1.0, 0.9}};
    tf.opacity = {{0, 0.0}, {40, 0.0}, {60, 0.08}, {150, 0.3}, {255, 0.6}};
    tf.unit_distance = 1.0;
    Camera cam;
    cam.eye[0] = 60, cam.eye[1] = -90, cam.eye[2] = 40;
    cam.at[0] = cam.at[1] = cam.at[2] = 0;
    cam.up[2] = 1;
    cam.fov_deg = 30;
    cam.width = 64, cam.height = 48;
    for (const Blobs kind : {Blobs::UInt8, Blobs::UInt16, Blobs::Float}) {
        const std::unique_ptr<MemoryVolume> vol = blobs(kind);
        const char* name = kind == Blobs::UInt8    ? " (8-bit bricks)"
                           : kind == Blobs::UInt16 ? " (16-bit bricks)"
                                                   : " (float bricks)";
        TransferFunction scaled = tf;  // the 16-bit blobs hold 40 times the values
        if (kind == Blobs::UInt16) {
            for (auto& c : scaled.color) c.x *= 40.0;
            for (auto& o : scaled.opacity) o.x *= 40.0;
        }
        std::vector<ImageRGBA> first_truth, first_slices;
        for (int64_t t : targets()) {
            ForceTarget force(t);
            RenderParams params;
            params.threads = 2;
            std::unique_ptr<RayCaster> rc;
            ASSERT_TRUE(RayCaster::create(*vol, scaled, params, &rc).ok());
            if (kind != Blobs::Float) {
                EXPECT_EQ(rc->brickBytes() % (kind == Blobs::UInt8 ? 768 : 736 * 2), 0u) << name;
            }
            ImageRGBA truth;
            ASSERT_TRUE(rc->renderTruth(cam, &truth, nullptr).ok());
            std::vector<ImageRGBA> slices;
            ASSERT_TRUE(rc->renderSlices(cam, evenSliceDepths(vol->info(), cam, 5), &slices, nullptr, nullptr).ok());
            float alpha = 0;
            for (size_t i = 3; i < truth.rgba.size(); i += 4) alpha = std::max(alpha, truth.rgba[i]);
            ASSERT_GT(alpha, 0.5f) << "the test volume should show something";
            if (first_truth.empty()) {
                first_truth = {truth};
                first_slices = slices;
                continue;
            }
            EXPECT_EQ(0, std::memcmp(truth.rgba.data(), first_truth[0].rgba.data(), truth.rgba.size() * sizeof(float)))
                << hwy::TargetName(t) << name;
            ASSERT_EQ(slices.size(), first_slices.size());
            for (size_t k = 0; k < slices.size(); ++k)
                EXPECT_EQ(0, std::memcmp(slices[k].rgba.data(), first_slices[k].rgba.data(),
                                         slices[k].rgba.size() * sizeof(float)))
                    << hwy::TargetName(t) << " slice " << k;
        }
    }
}

}  // namespace
