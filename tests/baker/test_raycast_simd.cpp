// tests/baker/test_raycast_simd.cpp: the ray caster's SIMD inner loop (baker/src/raycast/
// raycast_simd.h) against the scalar kernel it replaced, on every instruction set this machine
// runs (Highway's targets, forced one at a time), bit for bit: the loop itself on random bricks,
// tables and rays, and whole renders (truth and slices, 8-bit, 16-bit and float bricks).
#include "raycast/raycast_kernel.h"
#include "raycast/raycast_simd.h"

#include <ibvr/baker/raycast.h>

#include <gtest/gtest.h>
#include <hwy/targets.h>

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

// The scalar loop of raycast.cpp before the SIMD one (trilinear, classify, composite every
// sample, stop below eps): what compositeRun must reproduce.
template <typename T>
int scalarRun(const T* brick, float scale, const float l[3], const float d[3], int n, const std::vector<float>& table,
              int last_index, float eps, float acc[4]) {
    float c0 = acc[0], c1 = acc[1], c2 = acc[2], tr = acc[3];
    int i = 0;
    while (i < n) {
        const float fi = float(i);
        const float u = scale * detail::trilinear(brick, l[0] + fi * d[0], l[1] + fi * d[1], l[2] + fi * d[2]);
        float e[4];
        detail::classify(table.data(), last_index, u, e);
        c0 += tr * e[0];
        c1 += tr * e[1];
        c2 += tr * e[2];
        tr *= 1.0f - e[3];
        ++i;
        if (tr < eps) break;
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

template <typename T>
void compareRuns(int64_t target, std::mt19937& rng, int cases) {
    std::uniform_real_distribution<float> unit(0.0f, 1.0f);
    std::vector<T> brick(detail::kBrickStride<T>, T(0));
    for (int k = 0; k < cases; ++k) {
        const int size = 64 + int(rng() % 200);
        const std::vector<float> table = randomTable(rng, size);
        const std::vector<float> lerp = lerpTable(table, size);
        // Node values spanning the table (and a little past it, so the clamp of the entry is hit).
        const float range = sizeof(T) == 2 ? 4000.0f : sizeof(T) == 1 ? 255.0f : float(size) * 1.1f;
        for (int v = 0; v < detail::kBrickNodes * detail::kBrickNodes * detail::kBrickNodes; ++v)
            brick[size_t(v)] = T(std::floor(unit(rng) * range));
        const float scale = sizeof(T) <= 2 ? float(size) * 1.05f / range : 1.0f;
        float l[3], d[3];
        for (int a = 0; a < 3; ++a) {
            l[a] = unit(rng) * 8.0f;
            d[a] = (unit(rng) - 0.5f) * 0.9f;
        }
        const int n = 1 + int(rng() % 90);  // several chunks; positions may leave the brick (clamped alike)
        const float eps = k % 3 == 0 ? 0.0f : k % 3 == 1 ? 1e-4f : 0.3f;
        float want[4] = {0.01f * float(k % 5), 0.0f, 0.02f, 1.0f - 0.1f * float(k % 4)};
        float got[4] = {want[0], want[1], want[2], want[3]};
        const int want_n = scalarRun(brick.data(), scale, l, d, n, table, size - 1, eps, want);
        detail::RunParams p;
        p.scale = scale;
        std::copy_n(l, 3, p.l);
        std::copy_n(d, 3, p.d);
        p.table = lerp.data();
        p.last_index = size - 1;
        p.eps = eps;
        const int got_n = detail::compositeRun(brick.data(), p, n, got);
        ASSERT_EQ(got_n, want_n) << hwy::TargetName(target) << " case " << k;
        ASSERT_EQ(0, std::memcmp(got, want, sizeof got))
            << hwy::TargetName(target) << " case " << k << ": " << got[0] << " " << got[1] << " " << got[2] << " "
            << got[3] << " vs " << want[0] << " " << want[1] << " " << want[2] << " " << want[3];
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
