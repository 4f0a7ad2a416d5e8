// runtime/src/ulr.cpp: ULR penalties, blending weights and the per-vertex view search.
#include "ulr.h"

#include <ibvr/formats/camera_model.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

namespace ibvr::runtime {
namespace {

constexpr float kInf = std::numeric_limits<float>::infinity();

inline float dot3(const float* a, const float* b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

// The unit direction from `p` towards the eye and its distance (infinite for an orthographic eye);
// false, leaving `dir` as it is, when `p` is the eye itself.
bool towardEye(const Eye& eye, const float p[3], float dir[3], float* dist) {
    if (eye.ortho) {
        for (int i = 0; i < 3; ++i) dir[i] = eye.to_viewer[i];
        *dist = kInf;
        return true;
    }
    const float q[3] = {eye.pos[0] - p[0], eye.pos[1] - p[1], eye.pos[2] - p[2]};
    *dist = std::sqrt(dot3(q, q));
    if (!(*dist > 0)) return false;
    for (int i = 0; i < 3; ++i) dir[i] = q[i] / *dist;
    return true;
}

inline float angleOf(float cosine) { return std::acos(std::clamp(cosine, -1.0f, 1.0f)); }

}  // namespace

bool makeKeyCamera(const formats::Camera& c, KeyCamera* out) {
    if (!formats::cameraProblem(c).empty()) return false;
    const formats::CameraFrame f = formats::cameraFrame(c);
    KeyCamera k;
    k.ortho = f.ortho;
    // In float, as the per-vertex search works; half_w from the float half_h, as it always was.
    k.half_h = float(f.half_h);
    k.half_w = float(double(k.half_h) * (double(c.width) / double(c.height)));
    for (int i = 0; i < 3; ++i) {
        k.eye[i] = float(f.eye[i]);
        k.n[i] = float(f.n[i]);
        k.u[i] = float(f.u[i]);
        k.v[i] = float(f.v[i]);
    }
    *out = k;
    return true;
}

bool ulrPenalty(const KeyCamera& cam, const float p[3], const Eye& eye, const UlrParams& params, float* penalty) {
    const float d[3] = {p[0] - cam.eye[0], p[1] - cam.eye[1], p[2] - cam.eye[2]};
    const float z = dot3(d, cam.n);
    float x = dot3(d, cam.u), y = dot3(d, cam.v);
    if (!cam.ortho) {
        if (!(z > 0)) return false;
        x /= z;
        y /= z;
    }
    // Position in the image in half-size units: |e| <= 1 inside.
    const float e = std::max(std::fabs(x) / cam.half_w, std::fabs(y) / cam.half_h);
    if (!(e <= 1.0f)) return false;
    float fov = 0;
    if (e > 1.0f - kFovMargin) {
        const float s = (e - (1.0f - kFovMargin)) / kFovMargin;
        fov = kFovPenalty * s * s * (3 - 2 * s);  // smoothstep: C1 at the margin's inner edge
    }

    // Rays from the vertex towards the key camera and towards the eye.
    float to_key[3], key_dist = kInf;
    if (cam.ortho) {
        for (int i = 0; i < 3; ++i) to_key[i] = -cam.n[i];
    } else {
        key_dist = std::sqrt(dot3(d, d));
        if (!(key_dist > 0)) {
            *penalty = fov;
            return true;
        }
        for (int i = 0; i < 3; ++i) to_key[i] = -d[i] / key_dist;
    }
    float to_eye[3], eye_dist = kInf;
    if (!towardEye(eye, p, to_eye, &eye_dist))
        for (int i = 0; i < 3; ++i) to_eye[i] = to_key[i];
    float pen = angleOf(dot3(to_key, to_eye)) + fov;
    if (!cam.ortho && !eye.ortho && params.resolution_weight > 0 && eye_dist < key_dist)
        pen += params.resolution_weight * (1.0f - eye_dist / key_dist);
    *penalty = pen;
    return true;
}

uint32_t ulrBlendWeights(const Candidate* best, uint32_t n, uint32_t k, uint32_t* out_views, float* out_weights) {
    if (n == 0 || k == 0) return 0;
    float w[kMaxViewsPerVertex + 1] = {};  // (GCC 12 at -O3 -fvisibility=hidden: maybe-uninitialized)
    uint32_t m = 0;
    float sum = 0;
    if (n <= k) {
        for (uint32_t i = 0; i < n; ++i) {
            w[i] = 1.0f / std::max(best[i].penalty, kEpsilon);
            sum += w[i];
        }
        m = n;
    } else {
        const float thresh = best[k].penalty;
        for (uint32_t i = 0; i < k; ++i) {
            w[i] = thresh > 0 ? (1.0f - best[i].penalty / thresh) / std::max(best[i].penalty, kEpsilon) : 0.0f;
            w[i] = std::max(w[i], 0.0f);
            sum += w[i];
        }
        m = k;
        if (!(sum > 0)) {
            // Every candidate ties with the threshold (e.g. an eye equidistant from k+1 views): the
            // limit of the formula is equal weights over the views tied at the minimum.
            sum = 0;
            for (uint32_t i = 0; i < k; ++i) {
                w[i] = best[i].penalty <= best[0].penalty ? 1.0f : 0.0f;
                sum += w[i];
            }
        }
    }
    uint32_t out = 0;
    for (uint32_t i = 0; i < m; ++i) {
        if (w[i] <= 0) continue;
        out_views[out] = best[i].view;
        out_weights[out] = w[i] / sum;
        ++out;
    }
    return out;
}

void ViewSelector::init(std::span<const KeyCamera> cameras, const float centre[3], UlrParams params) {
    m_cameras.assign(cameras.begin(), cameras.end());
    m_params = params;
    m_params.k = std::clamp<uint32_t>(m_params.k, 1, kMaxViewsPerVertex);
    m_params.resolution_weight = std::max(m_params.resolution_weight, 0.0f);
    for (int i = 0; i < 3; ++i) m_centre[i] = centre[i];
    const size_t n = m_cameras.size();
    m_dir.assign(3 * n, 0.0f);
    m_dist.assign(n, kInf);
    m_min_dist = kInf;
    for (size_t i = 0; i < n; ++i) {
        const KeyCamera& c = m_cameras[i];
        float* dir = &m_dir[3 * i];
        if (c.ortho) {
            for (int a = 0; a < 3; ++a) dir[a] = -c.n[a];
            continue;
        }
        const float d[3] = {c.eye[0] - centre[0], c.eye[1] - centre[1], c.eye[2] - centre[2]};
        const float len = std::sqrt(dot3(d, d));
        m_dist[i] = len;
        m_min_dist = std::min(m_min_dist, len);
        if (len > 0) {
            for (int a = 0; a < 3; ++a) dir[a] = d[a] / len;
        } else {
            for (int a = 0; a < 3; ++a) dir[a] = -c.n[a];
        }
    }
    m_order.resize(n);
    m_order_angle.resize(n);
}

void ViewSelector::beginFrame(const Eye& eye) {
    m_eye = eye;
    float b[3];
    if (!towardEye(eye, m_centre, b, &m_eye_dist)) b[0] = 0, b[1] = 0, b[2] = 1;
    const size_t n = m_cameras.size();
    HostVector<float>& angle = m_angle;
    angle.resize(n);
    for (size_t i = 0; i < n; ++i) angle[i] = angleOf(dot3(&m_dir[3 * i], b));
    std::iota(m_order.begin(), m_order.end(), 0u);
    std::sort(m_order.begin(), m_order.end(),
              [&](uint32_t x, uint32_t y) { return angle[x] < angle[y] || (angle[x] == angle[y] && x < y); });
    for (size_t i = 0; i < n; ++i) m_order_angle[i] = angle[m_order[i]];
}

uint32_t ViewSelector::select(const float p[3], const uint64_t* visibility_row, const uint8_t* excluded,
                              uint32_t* out_views, float* out_weights) const {
    const uint32_t k = m_params.k;
    const float r =
        std::sqrt((p[0] - m_centre[0]) * (p[0] - m_centre[0]) + (p[1] - m_centre[1]) * (p[1] - m_centre[1]) +
                  (p[2] - m_centre[2]) * (p[2] - m_centre[2]));
    // Parallax bound; without a valid bound (an eye or camera inside the vertex's sphere) every view
    // is visited.
    float slack = kInf;
    if (r < m_min_dist && r < m_eye_dist) {
        slack = (std::isinf(m_min_dist) ? 0.0f : std::asin(r / m_min_dist)) +
                (std::isinf(m_eye_dist) ? 0.0f : std::asin(r / m_eye_dist));
        slack += 1e-4f;  // float rounding of the angles
    }
    // Direction towards the eye, for the cheap angle test below.
    float b[3];
    if (m_eye.ortho) {
        for (int a = 0; a < 3; ++a) b[a] = m_eye.to_viewer[a];
    } else {
        const float q[3] = {m_eye.pos[0] - p[0], m_eye.pos[1] - p[1], m_eye.pos[2] - p[2]};
        const float ql = std::sqrt(dot3(q, q));
        for (int a = 0; a < 3; ++a) b[a] = ql > 0 ? q[a] / ql : 0.0f;
    }
    Candidate best[kMaxViewsPerVertex + 1];
    uint32_t count = 0;
    float cos_worst = -2;  // cos of the current (k+1)-th penalty once there are k+1 candidates
    const size_t n = m_order.size();
    for (size_t o = 0; o < n; ++o) {
        if (count == k + 1 && m_order_angle[o] - slack >= best[k].penalty) break;
        const uint32_t view = m_order[o];
        if (!((visibility_row[view >> 6] >> (view & 63)) & 1u)) continue;
        if (excluded && excluded[view]) continue;
        if (count == k + 1) {
            // penalty >= angle: a view whose angle alone reaches the threshold cannot enter.
            const KeyCamera& c = m_cameras[view];
            if (c.ortho) {
                if (-dot3(c.n, b) <= cos_worst) continue;
            } else {
                const float d[3] = {c.eye[0] - p[0], c.eye[1] - p[1], c.eye[2] - p[2]};
                if (dot3(d, b) <= cos_worst * std::sqrt(dot3(d, d))) continue;
            }
        }
        float pen;
        if (!ulrPenalty(m_cameras[view], p, m_eye, m_params, &pen)) continue;
        if (count == k + 1 && pen >= best[k].penalty) continue;
        uint32_t pos = count < k + 1 ? count++ : k;
        while (pos > 0 &&
               (best[pos - 1].penalty > pen || (best[pos - 1].penalty == pen && best[pos - 1].view > view))) {
            best[pos] = best[pos - 1];
            --pos;
        }
        best[pos] = {view, pen};
        if (count == k + 1) {
            // Slightly loosened so that float rounding never skips a view the exact test would keep.
            const float t = best[k].penalty + 1e-5f;
            cos_worst = t < 3.14159f ? std::cos(t) : -2.0f;
        }
    }
    return ulrBlendWeights(best, count, k, out_views, out_weights);
}

float ViewSelector::centreAngle(uint32_t a, uint32_t b) const { return angleOf(dot3(&m_dir[3 * a], &m_dir[3 * b])); }

}  // namespace ibvr::runtime
