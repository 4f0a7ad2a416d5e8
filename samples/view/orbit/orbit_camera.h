// samples/view/orbit_camera.h: the viewer's camera controls as pure functions (orbit, pan, zoom,
// reset), so they are testable without a window. The camera follows formats/camera.h: eye, at, up,
// full vertical fov; N = normalize(at - eye), U = normalize(N x up), V = U x N.
#pragma once

#include <ibvr/formats/camera.h>

#include <glm/glm.hpp>

namespace ibvr::view {

struct OrbitCamera {
    glm::dvec3 eye{0, -5, 0};
    glm::dvec3 at{0, 0, 0};
    glm::dvec3 up{0, 0, 1};  // world up; orbiting keeps it as the pseudo-up
    double fov_deg = 30;
    double ortho_height = 0;  // > 0: orthographic (zoom scales it)
};

// Degrees of rotation per pixel of drag.
constexpr double kOrbitDegPerPixel = 0.4;
// Elevation stays this far (degrees) from the poles so that N never becomes parallel to up.
constexpr double kPoleMarginDeg = 1.0;

// Left drag by (dx, dy) pixels: azimuth about `up` through `at`, then elevation about the right
// axis, clamped short of the poles. Distance to `at` is preserved exactly (up to rounding).
OrbitCamera orbit(const OrbitCamera& c, double dx_pixels, double dy_pixels);
// Right/middle drag: translates eye and at in the image plane so that the point under the cursor at
// the depth of `at` follows the cursor. viewport_height in pixels.
OrbitCamera pan(const OrbitCamera& c, double dx_pixels, double dy_pixels, double viewport_height);
// Wheel: `steps` > 0 zooms in. The distance (or ortho height) scales by 0.9^steps, clamped to
// [min_distance, max_distance].
OrbitCamera zoom(const OrbitCamera& c, double steps, double min_distance, double max_distance);

formats::Camera toCamera(const OrbitCamera& c, uint32_t width, uint32_t height);
OrbitCamera fromCamera(const formats::Camera& c);

}  // namespace ibvr::view
