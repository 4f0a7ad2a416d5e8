// tests/baker/raycast_test_util.h: what the ray caster's tests share: analytic volumes, transfer
// functions with closed-form behaviour, cameras, and image comparisons.
#pragma once

#include <ibvr/baker/raycast.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <numbers>
#include <vector>

namespace raycast_test {

using ibvr::baker::MemoryVolume;
using ibvr::baker::RayCaster;
using ibvr::baker::RenderParams;
using ibvr::baker::RenderStats;
using ibvr::baker::TransferFunction;
using ibvr::baker::VolumeInfo;
using ibvr::formats::Camera;
using ibvr::formats::ImageRGBA;

// A volume on [0, n-1]^3 (unit spacing) whose value at node (i,j,k) is f(x, y, z) in world units.
template <class F>
inline std::unique_ptr<MemoryVolume> makeVolume(int n, F f, double spacing = 1.0) {
    VolumeInfo info;
    info.dims = {n, n, n};
    info.spacing = {spacing, spacing, spacing};
    info.origin = {0, 0, 0};
    info.source_type = ibvr::baker::ScalarType::Float32;
    info.source = "test-volume";
    std::vector<float> v(size_t(n) * n * n);
    float lo = 1e30f, hi = -1e30f;
    for (int z = 0; z < n; ++z)
        for (int y = 0; y < n; ++y)
            for (int x = 0; x < n; ++x) {
                const float value = float(f(x * spacing, y * spacing, z * spacing));
                v[(size_t(z) * n + y) * n + x] = value;
                lo = std::min(lo, value);
                hi = std::max(hi, value);
            }
    info.value_min = lo;
    info.value_max = hi;
    return std::make_unique<MemoryVolume>(info, std::move(v));
}

// Colour `rgb`, opacity 0 below `edge` and `a` from edge on (sharp ramp of width `ramp`).
inline TransferFunction stepTf(double edge, double a, double ramp = 0.02, double ref = 1.0, double lo = -1000,
                               double hi = 1000) {
    TransferFunction tf;
    tf.name = "step-tf";
    tf.color = {{lo, 1.0, 0.5, 0.25}, {hi, 1.0, 0.5, 0.25}};
    tf.opacity = {{lo, 0.0}, {edge - ramp, 0.0}, {edge, a}, {hi, a}};
    tf.unit_distance = ref;
    return tf;
}

// A smooth multi-colour TF over [0, 1] for invariance tests.
inline TransferFunction smoothTf(double ref = 1.0) {
    TransferFunction tf;
    tf.name = "smooth-tf";
    tf.color = {{0.0, 0.1, 0.2, 1.0}, {0.4, 0.2, 1.0, 0.3}, {0.7, 1.0, 0.8, 0.1}, {1.0, 1.0, 0.2, 0.2}};
    tf.opacity = {{0.0, 0.0}, {0.2, 0.0}, {0.45, 0.05}, {0.7, 0.2}, {1.0, 0.5}};
    tf.unit_distance = ref;
    return tf;
}

// Blobs of smoothly varying density in [0, 1] inside a 40^3 box, empty near the faces.
inline std::unique_ptr<MemoryVolume> blobs(int n = 40) {
    const double c = (n - 1) / 2.0;
    return makeVolume(n, [=](double x, double y, double z) {
        const double r1 = std::hypot(x - c, y - c, z - c) / (0.35 * n);
        const double r2 = std::hypot(x - 0.7 * n, y - 0.35 * n, z - 0.6 * n) / (0.15 * n);
        const double v = std::max(std::exp(-2.0 * r1 * r1), 0.95 * std::exp(-1.5 * r2 * r2));
        return v * (0.8 + 0.2 * std::sin(x * 0.5) * std::cos(y * 0.3));
    });
}

inline Camera perspective(double cx, double cy, double cz, double dist, uint32_t w, uint32_t h, double fov = 30) {
    Camera c;
    c.eye[0] = cx + 0.3 * dist;
    c.eye[1] = cy - dist;
    c.eye[2] = cz + 0.4 * dist;
    c.at[0] = cx;
    c.at[1] = cy;
    c.at[2] = cz;
    c.up[0] = 0;
    c.up[1] = 0;
    c.up[2] = 1;
    c.fov_deg = fov;
    c.width = w;
    c.height = h;
    return c;
}

inline Camera orthoAlongY(double cx, double cz, double height, uint32_t w, uint32_t h) {
    Camera c;
    c.eye[0] = cx;
    c.eye[1] = -10;
    c.eye[2] = cz;
    c.at[0] = cx;
    c.at[1] = 0;
    c.at[2] = cz;
    c.up[0] = 0;
    c.up[1] = 0;
    c.up[2] = 1;
    c.ortho_height = height;
    c.width = w;
    c.height = h;
    return c;
}

inline std::unique_ptr<RayCaster> makeCaster(const MemoryVolume& v, const TransferFunction& tf, RenderParams p = {}) {
    std::unique_ptr<RayCaster> rc;
    const ibvr::formats::Status s = RayCaster::create(v, tf, p, &rc);
    EXPECT_TRUE(s.ok()) << s.message;
    return rc;
}

inline ImageRGBA truth(RayCaster& rc, const Camera& c, RenderStats* stats = nullptr) {
    ImageRGBA img;
    const ibvr::formats::Status s = rc.renderTruth(c, &img, stats);
    EXPECT_TRUE(s.ok()) << s.message;
    return img;
}

inline double maxAbsDiff(const ImageRGBA& a, const ImageRGBA& b) {
    double m = 0;
    for (size_t i = 0; i < a.rgba.size(); ++i) m = std::max(m, std::fabs(double(a.rgba[i]) - double(b.rgba[i])));
    return m;
}

inline double rmsDiff(const ImageRGBA& a, const ImageRGBA& b) {
    double s = 0;
    for (size_t i = 0; i < a.rgba.size(); ++i) s += (double(a.rgba[i]) - b.rgba[i]) * (double(a.rgba[i]) - b.rgba[i]);
    return std::sqrt(s / double(a.rgba.size()));
}

inline double alphaSum(const ImageRGBA& a) {
    double s = 0;
    for (size_t i = 3; i < a.rgba.size(); i += 4) s += a.rgba[i];
    return s;
}

// Distance from point c to the line o + t d (|d| = 1).
inline double lineDistance(const double c[3], const double o[3], const double d[3]) {
    const double w[3] = {c[0] - o[0], c[1] - o[1], c[2] - o[2]};
    const double t = w[0] * d[0] + w[1] * d[1] + w[2] * d[2];
    const double p[3] = {w[0] - t * d[0], w[1] - t * d[1], w[2] - t * d[2]};
    return std::sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2]);
}

// The camera's ray through pixel (i, j), per formats/camera.h.
inline void pixelRay(const Camera& c, uint32_t i, uint32_t j, double o[3], double d[3]) {
    double n[3] = {c.at[0] - c.eye[0], c.at[1] - c.eye[1], c.at[2] - c.eye[2]};
    double ln = std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
    for (double& x : n) x /= ln;
    double u[3] = {n[1] * c.up[2] - n[2] * c.up[1], n[2] * c.up[0] - n[0] * c.up[2], n[0] * c.up[1] - n[1] * c.up[0]};
    ln = std::sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2]);
    for (double& x : u) x /= ln;
    const double v[3] = {u[1] * n[2] - u[2] * n[1], u[2] * n[0] - u[0] * n[2], u[0] * n[1] - u[1] * n[0]};
    const double half_h = c.isOrtho() ? c.ortho_height / 2 : std::tan(c.fov_deg * std::numbers::pi / 360);
    const double half_w = half_h * c.width / c.height;
    const double x = (2 * (i + 0.5) / c.width - 1) * half_w, y = (1 - 2 * (j + 0.5) / c.height) * half_h;
    for (int a = 0; a < 3; ++a) {
        o[a] = c.isOrtho() ? c.eye[a] + x * u[a] + y * v[a] : c.eye[a];
        d[a] = c.isOrtho() ? n[a] : n[a] + x * u[a] + y * v[a];
    }
    ln = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
    for (int a = 0; a < 3; ++a) d[a] /= ln;
}

}  // namespace raycast_test
