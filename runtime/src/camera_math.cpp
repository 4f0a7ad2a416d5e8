// runtime/src/camera_math.cpp: see camera_math.h.
#include "camera_math.h"

#include <ibvr/formats/camera_model.h>

#include <glm/gtc/type_ptr.hpp>

#include <cmath>

namespace ibvr::runtime {
namespace {

// The camera's frame (formats/camera_model.h), or false for a camera that rule refuses.
bool basisOf(const formats::Camera& c, formats::CameraFrame* f) {
    if (!formats::cameraProblem(c).empty()) return false;
    *f = formats::cameraFrame(c);
    return true;
}

}  // namespace

bool cameraMatrices(const formats::Camera& c, double near_z, double far_z, float view[16], float projection[16]) {
    formats::CameraFrame b;
    if (!basisOf(c, &b)) return false;
    if (!(far_z > near_z) || (!c.isOrtho() && !(near_z > 0)) || !std::isfinite(far_z) || !std::isfinite(near_z))
        return false;
    // Rows U, V, -N: GL's eye space looks down -Z.
    for (int i = 0; i < 3; ++i) {
        view[i * 4 + 0] = float(b.u[i]);
        view[i * 4 + 1] = float(b.v[i]);
        view[i * 4 + 2] = float(-b.n[i]);
        view[i * 4 + 3] = 0.0f;
    }
    view[12] = float(-glm::dot(b.u, b.eye));
    view[13] = float(-glm::dot(b.v, b.eye));
    view[14] = float(glm::dot(b.n, b.eye));
    view[15] = 1.0f;
    for (int i = 0; i < 16; ++i) projection[i] = 0.0f;
    if (c.isOrtho()) {
        projection[0] = float(1.0 / b.half_w);
        projection[5] = float(1.0 / b.half_h);
        projection[10] = float(-2.0 / (far_z - near_z));
        projection[14] = float(-(far_z + near_z) / (far_z - near_z));
        projection[15] = 1.0f;
    } else {
        projection[0] = float(1.0 / b.half_w);
        projection[5] = float(1.0 / b.half_h);
        projection[10] = float((far_z + near_z) / (near_z - far_z));
        projection[11] = -1.0f;
        projection[14] = float(2.0 * far_z * near_z / (near_z - far_z));
    }
    return true;
}

bool keyTextureRows(const formats::Camera& c, uint32_t crop_x, uint32_t crop_y, uint32_t slot_w, uint32_t slot_h,
                    float rows[12]) {
    formats::CameraFrame b;
    if (!basisOf(c, &b) || slot_w == 0 || slot_h == 0) return false;
    const double W = c.width, H = c.height, Sw = slot_w, Sh = slot_h;
    // Camera-space coefficients: s*w = ax * x + az * z (+ ac), t*w = by * y + bz * z (+ bc), w = z or 1.
    const double ax = W / (2 * b.half_w * Sw), by = -H / (2 * b.half_h * Sh);
    const double ks = (W / 2 + 1 - double(crop_x)) / Sw, kt = (H / 2 + 1 - double(crop_y)) / Sh;
    double r[3][4];
    const double ue = glm::dot(b.u, b.eye), ve = glm::dot(b.v, b.eye), ne = glm::dot(b.n, b.eye);
    if (c.isOrtho()) {
        for (int i = 0; i < 3; ++i) {
            r[0][i] = ax * b.u[i];
            r[1][i] = by * b.v[i];
            r[2][i] = 0;
        }
        r[0][3] = -ax * ue + ks;
        r[1][3] = -by * ve + kt;
        r[2][3] = 1;
    } else {
        for (int i = 0; i < 3; ++i) {
            r[0][i] = ax * b.u[i] + ks * b.n[i];
            r[1][i] = by * b.v[i] + kt * b.n[i];
            r[2][i] = b.n[i];
        }
        r[0][3] = -ax * ue - ks * ne;
        r[1][3] = -by * ve - kt * ne;
        r[2][3] = -ne;
    }
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 4; ++j) rows[i * 4 + j] = float(r[i][j]);
    return true;
}

bool keyDepthRow(const formats::Camera& c, float row[4]) {
    formats::CameraFrame b;
    if (!basisOf(c, &b)) return false;
    for (int i = 0; i < 3; ++i) row[i] = float(b.n[i]);
    row[3] = float(-glm::dot(b.n, b.eye));
    return true;
}

bool eyeFromMatrices(const float view[16], const float projection[16], Eye* out) {
    // Null vector of rows 0, 1, 3 of the projection: the generalised cross product of three 4-vectors.
    double r[3][4];
    const int rows[3] = {0, 1, 3};
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 4; ++j) r[i][j] = projection[j * 4 + rows[i]];
    auto det3 = [&](int a, int b, int c) {
        return r[0][a] * (r[1][b] * r[2][c] - r[1][c] * r[2][b]) - r[0][b] * (r[1][a] * r[2][c] - r[1][c] * r[2][a]) +
               r[0][c] * (r[1][a] * r[2][b] - r[1][b] * r[2][a]);
    };
    double ce[4] = {det3(1, 2, 3), -det3(0, 2, 3), det3(0, 1, 3), -det3(0, 1, 2)};
    // The eye in world space: the view matrix's inverse applied to it.
    const glm::dmat4 v = glm::dmat4(glm::make_mat4(view));
    const double det = glm::determinant(v);
    if (!(std::fabs(det) > 1e-300) || !std::isfinite(det)) return false;
    const glm::dvec4 cw = glm::inverse(v) * glm::dvec4(ce[0], ce[1], ce[2], ce[3]);
    const double len = std::sqrt(cw[0] * cw[0] + cw[1] * cw[1] + cw[2] * cw[2]);
    if (!(len > 0) && !(std::fabs(cw[3]) > 0)) return false;
    Eye e;
    if (std::fabs(cw[3]) > 1e-9 * len) {
        e.ortho = false;
        for (int i = 0; i < 3; ++i) e.pos[i] = float(cw[i] / cw[3]);
    } else {
        // Point at infinity: the viewer lies along +Z of eye space; orient the direction that way.
        const double sign = ce[2] >= 0 ? 1.0 : -1.0;
        e.ortho = true;
        for (int i = 0; i < 3; ++i) e.to_viewer[i] = float(sign * cw[i] / len);
    }
    for (int i = 0; i < 3; ++i)
        if (!std::isfinite(e.pos[i]) || !std::isfinite(e.to_viewer[i])) return false;
    *out = e;
    return true;
}

double keyTexelSize(const formats::Camera& camera, const float point[3]) {
    if (!formats::cameraProblem(camera).empty()) return 0;
    const formats::CameraFrame f = formats::cameraFrame(camera);
    double z = 1;
    if (!f.ortho) {
        z = 0;
        for (int i = 0; i < 3; ++i) z += (double(point[i]) - f.eye[i]) * f.n[i];
        if (!(z > 0)) return 0;
    }
    return 2.0 * f.half_h * z / double(camera.height);
}

double pixelSizeAt(const float view[16], const float projection[16], int32_t w, int32_t h, const float point[3]) {
    if (w <= 0 || h <= 0) return 0;
    const glm::dmat4 v = glm::dmat4(glm::make_mat4(view)), p = glm::dmat4(glm::make_mat4(projection));
    const glm::dvec4 clip = p * (v * glm::dvec4(point[0], point[1], point[2], 1.0));
    // NDC spans 2 over the viewport: a pixel is 2 / w of x_ndc = P00 x_view / w_clip (P01 and P02
    // are 0 for the projections hosts use; their row length covers a skewed one), likewise in y.
    const double sx = std::sqrt(p[0][0] * p[0][0] + p[1][0] * p[1][0] + p[2][0] * p[2][0]);
    const double sy = std::sqrt(p[0][1] * p[0][1] + p[1][1] * p[1][1] + p[2][1] * p[2][1]);
    if (!(clip.w > 0) || !(sx > 0) || !(sy > 0) || !std::isfinite(clip.w)) return 0;
    return std::min(2.0 * clip.w / (sx * double(w)), 2.0 * clip.w / (sy * double(h)));
}

void eyeHomogeneous(const Eye& eye, double out[4]) {
    out[0] = eye.ortho ? eye.to_viewer[0] : eye.pos[0];
    out[1] = eye.ortho ? eye.to_viewer[1] : eye.pos[1];
    out[2] = eye.ortho ? eye.to_viewer[2] : eye.pos[2];
    out[3] = eye.ortho ? 0.0 : 1.0;
}

}  // namespace ibvr::runtime
