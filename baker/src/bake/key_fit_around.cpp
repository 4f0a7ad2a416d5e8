// baker/src/bake/key_fit_around.cpp: fitted key views fitted for the cameras around them and at
// their texel centres too (key_fit_around.h). Written by hand: a sparse least-squares fit of bilinear lookups through a
// depth plane, with the asset's own camera model; no library we use has it (Eigen's conjugate
// gradients would do the solve, but the normal equations with nine neighbours per texel are
// simpler to keep in a band than to assemble as a general sparse matrix).
#include "key_fit_around.h"

#include "../common/parallel_for.h"

#include <ibvr/formats/camera_model.h>

#include <algorithm>
#include <cmath>
#include <limits>

namespace ibvr::baker {
namespace {

using formats::ImageRGBA;

glm::dvec3 lookDirection(const formats::Camera& c) {
    return formats::unit(formats::toVec3(c.eye) - formats::toVec3(c.at));
}

// The normal equations of a least-squares fit of bilinear lookups of a w x h image: per texel its
// row of the matrix as nine entries (neighbours (dx, dy) in -1..1, at (dy + 1) * 3 + dx + 1) and the
// right-hand side per channel.
struct NormalEquations {
    uint32_t w = 0, h = 0;
    std::vector<double> band, rhs;

    NormalEquations(uint32_t width, uint32_t height)
        : w(width), h(height), band(size_t(width) * height * 9, 0.0), rhs(size_t(width) * height * 4, 0.0) {}

    // A lookup at continuous texel coordinates (x, y) (texel (i, j)'s centre at (i, j); edge texels
    // clamped, as GL's CLAMP_TO_EDGE) that should read `target`, with weight `weight`.
    void add(double x, double y, double weight, const float* target) {
        const double fx0 = std::floor(x), fy0 = std::floor(y);
        const double fx = x - fx0, fy = y - fy0;
        const int64_t x0 = int64_t(fx0), y0 = int64_t(fy0);
        const auto clampX = [&](int64_t v) { return uint32_t(std::clamp<int64_t>(v, 0, int64_t(w) - 1)); };
        const auto clampY = [&](int64_t v) { return uint32_t(std::clamp<int64_t>(v, 0, int64_t(h) - 1)); };
        const uint32_t xs[2] = {clampX(x0), clampX(x0 + 1)}, ys[2] = {clampY(y0), clampY(y0 + 1)};
        const double bw[4] = {(1 - fx) * (1 - fy), fx * (1 - fy), (1 - fx) * fy, fx * fy};
        for (int p = 0; p < 4; ++p) {
            if (bw[p] == 0.0) continue;
            const uint32_t px = xs[p & 1], py = ys[p >> 1];
            const size_t i = size_t(py) * w + px;
            for (int q = 0; q < 4; ++q) {
                if (bw[q] == 0.0) continue;
                const uint32_t qx = xs[q & 1], qy = ys[q >> 1];
                // Clamped taps can coincide or sit one texel apart: always within the nine neighbours.
                band[i * 9 + size_t((int(qy) - int(py) + 1) * 3 + (int(qx) - int(px) + 1))] += weight * bw[p] * bw[q];
            }
            for (int c = 0; c < 4; ++c) rhs[i * 4 + size_t(c)] += weight * bw[p] * double(target[c]);
        }
    }

    // out = A x (four channels per texel).
    void multiply(const std::vector<double>& x, std::vector<double>* out) const {
        for (uint32_t py = 0; py < h; ++py)
            for (uint32_t px = 0; px < w; ++px) {
                const size_t i = size_t(py) * w + px;
                double s[4] = {0, 0, 0, 0};
                for (int dy = -1; dy <= 1; ++dy)
                    for (int dx = -1; dx <= 1; ++dx) {
                        const double a = band[i * 9 + size_t((dy + 1) * 3 + dx + 1)];
                        if (a == 0.0) continue;
                        const size_t j = size_t(int64_t(py) + dy) * w + size_t(int64_t(px) + dx);
                        for (int c = 0; c < 4; ++c) s[c] += a * x[j * 4 + size_t(c)];
                    }
                for (int c = 0; c < 4; ++c) (*out)[i * 4 + size_t(c)] = s[c];
            }
    }
};

// Jacobi-preconditioned conjugate gradients on each channel at once (each with its own step), from
// *x, until every channel's preconditioned residual falls by 1e-12 or after `iterations`.
void solve(const NormalEquations& a, std::vector<double>* x, int iterations) {
    const size_t n = x->size();
    std::vector<double> r(n), z(n), p(n), q(n), inv(n / 4);
    for (size_t i = 0; i < n / 4; ++i) inv[i] = a.band[i * 9 + 4] > 0 ? 1.0 / a.band[i * 9 + 4] : 0.0;
    a.multiply(*x, &q);
    double rz[4] = {0, 0, 0, 0}, first[4];
    for (size_t i = 0; i < n; ++i) {
        r[i] = a.rhs[i] - q[i];
        z[i] = r[i] * inv[i / 4];
        p[i] = z[i];
        rz[i % 4] += r[i] * z[i];
    }
    std::copy(rz, rz + 4, first);
    for (int it = 0; it < iterations; ++it) {
        bool done = true;
        for (int c = 0; c < 4; ++c) done = done && !(rz[c] > 1e-12 * first[c]);
        if (done) break;
        a.multiply(p, &q);
        double pq[4] = {0, 0, 0, 0}, step[4], next[4] = {0, 0, 0, 0};
        for (size_t i = 0; i < n; ++i) pq[i % 4] += p[i] * q[i];
        for (int c = 0; c < 4; ++c) step[c] = pq[c] > 0 ? rz[c] / pq[c] : 0.0;
        for (size_t i = 0; i < n; ++i) {
            (*x)[i] += step[i % 4] * p[i];
            r[i] -= step[i % 4] * q[i];
            z[i] = r[i] * inv[i / 4];
            next[i % 4] += r[i] * z[i];
        }
        for (size_t i = 0; i < n; ++i) p[i] = z[i] + (rz[i % 4] > 0 ? next[i % 4] / rz[i % 4] : 0.0) * p[i];
        std::copy(next, next + 4, rz);
    }
}

}  // namespace

std::vector<formats::Camera> fitAroundCameras(const std::vector<formats::Camera>& cameras, size_t v) {
    std::vector<formats::Camera> out;
    if (v >= cameras.size()) return out;
    const formats::Camera& c = cameras[v];
    const glm::dvec3 d = lookDirection(c);
    double best = -2.0;
    glm::dvec3 toward = d;
    for (size_t u = 0; u < cameras.size(); ++u) {
        if (u == v) continue;
        const glm::dvec3 du = lookDirection(cameras[u]);
        const double dot = glm::dot(du, d);
        if (dot > best && dot < 1.0 - 1e-12) best = dot, toward = du;  // not a camera in the same direction
    }
    if (!(best > -1.0)) return out;
    const glm::dvec3 side = toward - glm::dot(toward, d) * d;
    if (!(glm::length(side) > 1e-12)) return out;
    const glm::dvec3 a1 = formats::unit(side), a2 = glm::cross(d, a1);
    const double radius = kFitAroundRadius * std::acos(std::min(1.0, best));
    const glm::dvec3 at = formats::toVec3(c.at);
    const double distance = glm::length(formats::toVec3(c.eye) - at);
    for (uint32_t k = 0; k < kFitAroundCameras; ++k) {
        const double azimuth = (double(k) + 0.5) * 2.0 * M_PI / double(kFitAroundCameras);
        const glm::dvec3 dir =
            std::cos(radius) * d + std::sin(radius) * (std::cos(azimuth) * a1 + std::sin(azimuth) * a2);
        const glm::dvec3 eye = at + distance * dir;
        formats::Camera a = c;
        a.eye[0] = eye.x, a.eye[1] = eye.y, a.eye[2] = eye.z;
        out.push_back(a);
    }
    return out;
}

namespace {

// The around renders' samples (where their pixels look the key view up, and what they should read
// there), found on several threads and added to the equations in render order.
void addAroundSamples(const formats::Camera& key_camera, uint32_t n, const std::vector<formats::Camera>& around_cameras,
                      const std::vector<ImageRGBA>& around, const std::vector<float>& depth, unsigned threads,
                      NormalEquations* eq) {
    const uint32_t w = eq->w, h = eq->h;
    float near = std::numeric_limits<float>::infinity(), far = 0.0f;
    for (float z : depth)
        if (z > 0.0f && std::isfinite(z)) near = std::min(near, z), far = std::max(far, z);
    if (!(far > 0.0f)) return;
    // One depth code of the stored plane (SPEC §6.6); the walk's unit.
    double code = (double(far) - double(near)) / 254.0;
    if (!(code > 0.0)) code = std::max(1e-3 * double(far), 1e-6) / 254.0;

    // The texels that hold a depth: a ray is walked only where it projects inside their box.
    uint32_t bx0 = w, by0 = h, bx1 = 0, by1 = 0;
    for (uint32_t j = 0; j < h; ++j)
        for (uint32_t i = 0; i < w; ++i)
            if (depth[size_t(j) * w + i] > 0.0f)
                bx0 = std::min(bx0, i), bx1 = std::max(bx1, i + 1), by0 = std::min(by0, j), by1 = std::max(by1, j + 1);

    struct Sample {
        double x, y;
        const float* target;
    };
    const formats::CameraFrame kf = formats::cameraFrame(key_camera);
    std::vector<std::vector<Sample>> samples(around.size());
    detail::parallelFor(around.size(), threads, [&](size_t m) {
        const ImageRGBA& img = around[m];
        formats::Camera cam = around_cameras[m];
        cam.width = img.width;
        cam.height = img.height;
        const formats::CameraFrame af = formats::cameraFrame(cam);
        for (uint32_t j = 0; j < img.height; ++j)
            for (uint32_t i = 0; i < img.width; ++i) {
                glm::dvec3 o, dir;
                af.pixelRay(i, j, &o, &dir);
                // The ray's point at key depth z is base + z slope. Its key-image coordinates are
                // affine in t = 1 / z (perspective) or t = z (orthographic): sx = ax + bx t, sy = ay + by t.
                const double o_z = kf.depth(o), d_z = glm::dot(dir, kf.n);
                if (!(d_z > 1e-9 * glm::length(dir))) continue;
                const glm::dvec3 base = o - (o_z / d_z) * dir, slope = dir / d_z;
                const glm::dvec3 rb = base - kf.eye;
                const double bu = glm::dot(rb, kf.u), bv = glm::dot(rb, kf.v);
                const double su = glm::dot(slope, kf.u), sv = glm::dot(slope, kf.v);
                const double kx = 0.5 * double(w) / kf.half_w, ky = -0.5 * double(h) / kf.half_h;
                // Perspective: x / z = su + bu / z; orthographic: x = bu + su z.
                const double ax = 0.5 * double(w) + kx * (kf.ortho ? bu : su), bx = kx * (kf.ortho ? su : bu);
                const double ay = 0.5 * double(h) + ky * (kf.ortho ? bv : sv), by = ky * (kf.ortho ? sv : bv);
                const auto tOf = [&](double z) { return kf.ortho ? z : 1.0 / z; };
                const auto zOf = [&](double t) { return kf.ortho ? t : 1.0 / t; };
                double z_lo = double(near) - 2.0 * code, z_hi = double(far) + 2.0 * code;
                if (!kf.ortho) z_lo = std::max(z_lo, 1e-6 * z_hi);
                if (!(z_hi > z_lo)) continue;
                // [z_lo, z_hi] cut to where the ray projects inside the box of texels with a depth.
                double t0 = std::min(tOf(z_lo), tOf(z_hi)), t1 = std::max(tOf(z_lo), tOf(z_hi));
                const auto clip = [&](double a, double b, double lo, double hi) {  // lo <= a + b t <= hi
                    if (b == 0.0) {
                        if (a < lo || a > hi) t1 = t0 - 1.0;
                        return;
                    }
                    const double ta = (lo - a) / b, tb = (hi - a) / b;
                    t0 = std::max(t0, std::min(ta, tb));
                    t1 = std::min(t1, std::max(ta, tb));
                };
                clip(ax, bx, double(bx0), double(bx1));
                clip(ay, by, double(by0), double(by1));
                if (!(t1 >= t0)) continue;
                const double za = std::max(z_lo, std::min(zOf(t0), zOf(t1)) - 4.0 * code);
                const double zb = std::min(z_hi, std::max(zOf(t0), zOf(t1)) + 4.0 * code);
                const auto screen = [&](double z, double* sx, double* sy) {
                    const double t = tOf(z);
                    *sx = ax + bx * t;
                    *sy = ay + by * t;
                };
                // The depth the plane holds under the ray's point at key depth z (nearest texel, as
                // the runtime reads its depth codes); 0 outside the frame or where it holds none.
                const auto held = [&](double z) {
                    double sx, sy;
                    screen(z, &sx, &sy);
                    if (!(sx >= 0.0 && sy >= 0.0 && sx < double(w) && sy < double(h))) return 0.0f;
                    return depth[size_t(sy) * w + size_t(sx)];
                };
                // The first key depth, in steps of 4 codes and then of 1, at which the ray is at or
                // behind the depth held under it.
                const auto first = [&](double from, double to, double step) {
                    const double steps = std::ceil((to - from) / step - 1e-9);  // the last one at `to`
                    for (double k = 0; k <= steps; ++k) {
                        const double z = std::min(from + k * step, to);
                        const float held_z = held(z);
                        if (held_z > 0.0f && z >= double(held_z)) return z;
                    }
                    return -1.0;
                };
                const double coarse = first(za, zb, 4.0 * code);
                if (coarse < 0.0) continue;
                const double at = first(std::max(za, coarse - 4.0 * code), coarse, code);
                if (at < 0.0) continue;
                const double z = std::max(double(held(at)), at - code);  // within the last step
                double sx, sy;
                screen(z, &sx, &sy);
                samples[m].push_back({sx - 0.5, sy - 0.5, &img.rgba[(size_t(j) * img.width + i) * 4]});
            }
    });
    const double weight = kFitAroundShare * double(n) * double(n) / double(around.size());
    for (const std::vector<Sample>& list : samples)
        for (const Sample& q : list) eq->add(q.x, q.y, weight, q.target);
}

}  // namespace

void refitKeyView(const formats::Camera& key_camera, const ImageRGBA& fine, uint32_t n, const KeyRefit& extra,
                  unsigned threads, ImageRGBA* key) {
    const uint32_t w = key->width, h = key->height;
    const size_t texels = size_t(w) * h;
    if (n == 0 || fine.width != w * n || fine.height != h * n) return;
    const bool centres = extra.centres && extra.centres->width == w && extra.centres->height == h;
    const bool around = extra.around && extra.around_cameras && !extra.around->empty() &&
                        extra.around->size() == extra.around_cameras->size() && extra.depth &&
                        extra.depth->size() == texels &&
                        std::any_of(extra.depth->begin(), extra.depth->end(), [](float z) { return z > 0.0f; });
    if (!centres && !around) return;

    NormalEquations eq(w, h);
    for (uint32_t j = 0; j < fine.height; ++j)
        for (uint32_t i = 0; i < fine.width; ++i)
            eq.add((double(i) + 0.5) / double(n) - 0.5, (double(j) + 0.5) / double(n) - 0.5, 1.0,
                   &fine.rgba[(size_t(j) * fine.width + i) * 4]);
    if (centres) {
        const double weight = kFitCentresShare * double(n) * double(n);
        for (uint32_t j = 0; j < h; ++j)
            for (uint32_t i = 0; i < w; ++i)
                eq.add(double(i), double(j), weight, &extra.centres->rgba[(size_t(j) * w + i) * 4]);
    }
    if (around) addAroundSamples(key_camera, n, *extra.around_cameras, *extra.around, *extra.depth, threads, &eq);
    // A faint pull towards the plain fit keeps texels that no sample reaches where they are.
    constexpr double kHold = 1e-4;
    std::vector<double> x(texels * 4);
    for (size_t i = 0; i < texels * 4; ++i) x[i] = double(key->rgba[i]);
    for (size_t i = 0; i < texels; ++i) {
        eq.band[i * 9 + 4] += kHold;
        for (int c = 0; c < 4; ++c) eq.rhs[i * 4 + size_t(c)] += kHold * x[i * 4 + size_t(c)];
    }
    solve(eq, &x, 60);
    for (size_t i = 0; i < texels * 4; ++i) key->rgba[i] = std::isfinite(x[i]) ? float(x[i]) : key->rgba[i];
}

}  // namespace ibvr::baker
