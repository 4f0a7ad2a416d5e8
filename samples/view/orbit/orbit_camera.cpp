// samples/view/orbit_camera.cpp: orbit, pan and zoom for the viewer (see orbit_camera.h).
#include "orbit_camera.h"

#include <algorithm>
#include <cmath>

namespace ibvr::view {

namespace {

glm::dvec3 rotate(const glm::dvec3& v, const glm::dvec3& axis, double radians) {
    // Rodrigues' formula; axis must be unit length.
    double c = std::cos(radians), s = std::sin(radians);
    return v * c + glm::cross(axis, v) * s + axis * glm::dot(axis, v) * (1 - c);
}

}  // namespace

OrbitCamera orbit(const OrbitCamera& c, double dx, double dy) {
    OrbitCamera r = c;
    glm::dvec3 up = glm::normalize(c.up);
    glm::dvec3 offset = c.eye - c.at;
    double dist = glm::length(offset);
    if (dist <= 0) return r;
    // Dragging right moves the camera left around the target, so the object turns right.
    offset = rotate(offset, up, glm::radians(-dx * kOrbitDegPerPixel));
    // Elevation: angle between offset and the equator plane of `up`.
    double elev = std::asin(std::clamp(glm::dot(offset, up) / dist, -1.0, 1.0));
    double limit = glm::radians(90.0 - kPoleMarginDeg);
    double target = std::clamp(elev + glm::radians(dy * kOrbitDegPerPixel), -limit, limit);
    glm::dvec3 right = glm::cross(-offset, up);
    if (glm::length(right) > 0) {
        right = glm::normalize(right);
        offset = rotate(offset, right, -(target - elev));
    }
    r.eye = c.at + glm::normalize(offset) * dist;
    return r;
}

OrbitCamera pan(const OrbitCamera& c, double dx, double dy, double viewport_height) {
    OrbitCamera r = c;
    if (viewport_height <= 0) return r;
    glm::dvec3 n = glm::normalize(c.at - c.eye);
    glm::dvec3 u = glm::normalize(glm::cross(n, c.up));
    glm::dvec3 v = glm::cross(u, n);
    double view_height =
        c.ortho_height > 0 ? c.ortho_height : 2.0 * glm::length(c.at - c.eye) * std::tan(glm::radians(c.fov_deg) / 2);
    double world_per_pixel = view_height / viewport_height;
    // Content follows the cursor: moving the cursor right moves the camera left.
    glm::dvec3 delta = (-dx * u + dy * v) * world_per_pixel;
    r.eye += delta;
    r.at += delta;
    return r;
}

OrbitCamera zoom(const OrbitCamera& c, double steps, double min_distance, double max_distance) {
    OrbitCamera r = c;
    double f = std::pow(0.9, steps);
    if (c.ortho_height > 0) {
        r.ortho_height = std::clamp(c.ortho_height * f, min_distance, max_distance);
        return r;
    }
    glm::dvec3 offset = c.eye - c.at;
    double dist = glm::length(offset);
    if (dist <= 0) return r;
    double d = std::clamp(dist * f, min_distance, max_distance);
    r.eye = c.at + offset * (d / dist);
    return r;
}

formats::Camera toCamera(const OrbitCamera& c, uint32_t width, uint32_t height) {
    formats::Camera k;
    formats::copyCameraPose(c, &k);
    k.width = width;
    k.height = height;
    return k;
}

OrbitCamera fromCamera(const formats::Camera& k) {
    OrbitCamera c;
    formats::copyCameraPose(k, &c);
    return c;
}

}  // namespace ibvr::view
