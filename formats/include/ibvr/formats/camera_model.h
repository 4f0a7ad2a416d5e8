// ibvr/formats/camera_model.h: the camera convention, in one place (formats/SPEC.md §5 is normative;
// the ray slices, the rasteriser, the ray caster, the runtime's ULR weights and key-view texture
// lookups all use what is here).
//
//   N = (at - eye) / |at - eye|, U = (N x up) / |N x up|, V = U x N.
//   Pixel (i, j), j counted from the TOP row, looks through its centre: with
//     x = (2 (i + 0.5) / W - 1) * half_w,  y = (1 - 2 (j + 0.5) / H) * half_h,
//   a perspective ray leaves the eye along N + x U + y V (half_h = tan(fov / 2), half_w = half_h W/H),
//   an orthographic one leaves eye + x U + y V along N (half_h = ortho_height / 2).
//   Depth is measured along N from the eye; dot(dir, N) = 1 for the unnormalised perspective ray, so
//   its ray parameter is the depth.
//
// Unit vectors are v / |v| (a division, never v * (1 / |v|)): the stages' outputs are byte for byte
// what they were when each stage computed this itself, and they depend on the last bit.
#pragma once

#include <ibvr/formats/camera.h>

#include <glm/geometric.hpp>
#include <glm/vec3.hpp>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <string>

namespace ibvr::formats {

inline glm::dvec3 toVec3(const double v[3]) { return {v[0], v[1], v[2]}; }

// v / |v|; v itself when |v| is 0 or not finite.
inline glm::dvec3 unit(const glm::dvec3& v) {
    const double l = glm::length(v);
    return l > 0 && std::isfinite(l) ? v / l : v;
}

struct CameraFrame {
    glm::dvec3 eye{0, 0, 0};
    glm::dvec3 n{0, 0, -1}, u{1, 0, 0}, v{0, 1, 0};
    double half_w = 1, half_h = 1;  // perspective: tan of the half angles; orthographic: half the window
    bool ortho = false;
    uint32_t width = 1, height = 1;

    // Depth along N from the eye.
    double depth(const glm::dvec3& p) const { return glm::dot(p - eye, n); }

    // Image-plane coordinates (x, y) of pixel (i, j)'s centre (see above).
    void pixelPlane(uint32_t i, uint32_t j, double* x, double* y) const {
        *x = (2.0 * (double(i) + 0.5) / double(width) - 1.0) * half_w;
        *y = (1.0 - 2.0 * (double(j) + 0.5) / double(height)) * half_h;
    }

    // The ray through pixel (i, j)'s centre; `dir` is not normalised (dot(dir, N) = 1).
    void pixelRay(uint32_t i, uint32_t j, glm::dvec3* origin, glm::dvec3* dir) const {
        double x, y;
        pixelPlane(i, j, &x, &y);
        if (ortho) {
            *origin = eye + x * u + y * v;
            *dir = n;
        } else {
            *origin = eye;
            *dir = n + x * u + y * v;
        }
    }

    // Continuous screen position of `p` (pixel (i, j)'s centre is (i + 0.5, j + 0.5)) and its depth.
    // For a perspective camera only meaningful where the depth is > 0.
    void project(const glm::dvec3& p, double* sx, double* sy, double* z) const {
        const glm::dvec3 r = p - eye;
        const double zz = glm::dot(r, n);
        double x = glm::dot(r, u), y = glm::dot(r, v);
        if (!ortho) {
            x /= zz;
            y /= zz;
        }
        *sx = (x / half_w + 1.0) * 0.5 * width;
        *sy = (1.0 - y / half_h) * 0.5 * height;
        *z = zz;
    }
};

// The one validity rule for cameras: eye, at, up finite; at != eye; up not zero and not parallel to
// N (|(at - eye) x up| > 1e-9 |at - eye| |up|); ortho_height finite and >= 0; perspective fov in
// (0, 180); width and height > 0. Returns "" for a valid camera, else "<field>: <problem>" with the
// field one of eye, at, up, ortho_height, fov_deg, width, height.
inline std::string cameraProblem(const Camera& c) {
    for (int a = 0; a < 3; ++a) {
        if (!std::isfinite(c.eye[a])) return "eye: not finite";
        if (!std::isfinite(c.at[a])) return "at: not finite";
        if (!std::isfinite(c.up[a])) return "up: not finite";
    }
    const glm::dvec3 n = toVec3(c.at) - toVec3(c.eye), up = toVec3(c.up);
    const double nl = glm::length(n), ul = glm::length(up);
    if (!(nl > 0.0) || !std::isfinite(nl)) return "at: equals eye (no view direction)";
    if (!(ul > 0.0) || !std::isfinite(ul)) return "up: is the zero vector";
    if (!(glm::length(glm::cross(n, up)) > 1e-9 * nl * ul)) return "up: is parallel to the view direction";
    auto num = [](double x) {
        char buf[64];
        std::snprintf(buf, sizeof buf, "%.17g", x);
        return std::string(buf);
    };
    if (!std::isfinite(c.ortho_height) || c.ortho_height < 0.0)
        return "ortho_height: " + num(c.ortho_height) + " is not a finite value >= 0";
    if (!c.isOrtho() && !(c.fov_deg > 0.0 && c.fov_deg < 180.0))
        return "fov_deg: " + num(c.fov_deg) + " is not in (0, 180)";
    if (c.width == 0) return "width: is 0";
    if (c.height == 0) return "height: is 0";
    return {};
}

// The frame of a camera that cameraProblem() accepts (for others the result is unspecified).
inline CameraFrame cameraFrame(const Camera& c) {
    CameraFrame f;
    f.eye = toVec3(c.eye);
    f.n = unit(toVec3(c.at) - f.eye);
    f.u = unit(glm::cross(f.n, toVec3(c.up)));
    f.v = glm::cross(f.u, f.n);
    f.ortho = c.isOrtho();
    f.width = c.width;
    f.height = c.height;
    f.half_h = f.ortho ? c.ortho_height / 2 : std::tan(c.fov_deg * 3.14159265358979323846 / 360.0);
    f.half_w = f.half_h * (double(c.width) / double(c.height));
    return f;
}

}  // namespace ibvr::formats
