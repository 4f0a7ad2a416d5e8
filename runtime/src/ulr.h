// runtime/src/ulr.h: unstructured lumigraph weights (Buehler et al. 2001) for opacity light fields,
// without GL, so that tests can check them against closed forms.
//
// Per proxy vertex p and current eye E, each key view i that sees p (visibility bit) and whose frustum
// contains p gets a penalty
//     penalty_i = angle(C_i - p, E - p) + resolution_weight * max(0, 1 - |E - p| / |C_i - p|) + fov_i
// (angles in radians; for orthographic cameras the ray towards the camera is the constant -N, and
// the resolution term is 0). fov_i is 0 well inside the key view's image and rises smoothly to
// kFovPenalty over the outer kFovMargin of the image (half-width units); outside the image, or
// behind the camera, the view is not a candidate at all. With the k+1 smallest penalties sorted,
// thresh = penalty_k and
//     w~_i = (1 - penalty_i / thresh) / max(penalty_i, kEpsilon)   for i < k,   w_i = w~_i / sum w~
// The (1 - p/thresh) factor makes a view's weight reach 0 exactly when it becomes the (k+1)-th, so
// nothing pops when the set changes; the 1/p factor makes the weights epipole-consistent (an eye on
// a key camera's ray sees that key view alone). The resolution term is relative (scale-free) rather
// than Buehler's absolute distance difference so that one default works for any world unit.
#pragma once

#include "host.h"

#include <ibvr/formats/camera.h>

#include <cstdint>
#include <span>
#include <vector>

namespace ibvr::runtime {

inline constexpr uint32_t kMaxViewsPerVertex = 4;
// Views per vertex when the host leaves views_per_vertex 0 (ibvr.h): 4, the four key views around
// an eye between them, blended evenly (docs/benchmarks.md, "Four views per vertex as the default").
inline constexpr uint32_t kDefaultViewsPerVertex = 4;
inline constexpr uint32_t kMaxViewsPerTriangle = 3 * kMaxViewsPerVertex;
inline constexpr float kEpsilon = 1e-6f;
inline constexpr float kFovMargin = 0.05f;  // outer 5% of the half-image
inline constexpr float kFovPenalty = 1.0f;  // radians at the image border

// The resolution penalty's weight when the host leaves it 0 (ibvr_renderer_create_info): 0.3
// scored above 0.1 on every shared CT and MRI asset at novel views midway between key views, and
// the same with the eye nearer than the key views, where every key view is penalised alike
// (docs/benchmarks.md, "Blending weights").
inline constexpr float kDefaultResolutionWeight = 0.3f;

struct UlrParams {
    uint32_t k = kDefaultViewsPerVertex;                 // views blended per vertex, 1..kMaxViewsPerVertex
    float resolution_weight = kDefaultResolutionWeight;  // >= 0
};

// A key camera, precomputed for penalty evaluation.
struct KeyCamera {
    bool ortho = false;
    float eye[3] = {0, 0, 0};
    float n[3] = {0, 0, -1}, u[3] = {1, 0, 0}, v[3] = {0, 1, 0};
    float half_w = 1, half_h = 1;  // tan of the half angles (perspective) or half window size (ortho)
};

// False for degenerate cameras (eye == at, up parallel to N, fov out of (0, 180), zero size).
bool makeKeyCamera(const formats::Camera& camera, KeyCamera* out);

// The current eye: a point, or for orthographic projections a direction towards the viewer.
struct Eye {
    bool ortho = false;
    float pos[3] = {0, 0, 0};        // perspective
    float to_viewer[3] = {0, 0, 1};  // orthographic: unit vector from the scene towards the viewer
};

// Penalty of key view `cam` for vertex `p`; false when the view cannot serve the vertex (behind the
// key camera or outside its image).
bool ulrPenalty(const KeyCamera& cam, const float p[3], const Eye& eye, const UlrParams& params, float* penalty);

struct Candidate {
    uint32_t view;
    float penalty;
};

// Weights from the n best candidates sorted by ascending penalty (n <= k+1). Writes up to k views
// with weight > 0, weights summing to 1, and returns how many. With n <= k there is no (k+1)-th
// view to fade against: the weights are 1/penalty, normalised.
uint32_t ulrBlendWeights(const Candidate* best, uint32_t n, uint32_t k, uint32_t* out_views, float* out_weights);

// Per-vertex selection of the k best visible views with a per-frame bound that skips most views:
// views are visited by ascending angle seen from the centre c of the proxy's bounding sphere, and
// for a vertex at distance r from c, angle(C - p, E - p) >= angle(C - c, E - c) - asin(r/|C - c|)
// - asin(r/|E - c|) (triangle inequality on the sphere of directions), so the search stops as soon
// as that lower bound reaches the current (k+1)-th best penalty. The result is exact.
class ViewSelector {
public:
    // Tables on `host`'s allocator (null: malloc).
    explicit ViewSelector(const Host* host = nullptr)
        : m_cameras(HostAllocator<KeyCamera>(host)),
          m_dir(HostAllocator<float>(host)),
          m_dist(HostAllocator<float>(host)),
          m_order(HostAllocator<uint32_t>(host)),
          m_order_angle(HostAllocator<float>(host)),
          m_angle(HostAllocator<float>(host)) {}
    void init(std::span<const KeyCamera> cameras, const float centre[3], UlrParams params);
    const HostVector<KeyCamera>& cameras() const { return m_cameras; }
    const UlrParams& params() const { return m_params; }

    void beginFrame(const Eye& eye);
    // visibility_row: the vertex's visibility words (bit v = view v sees the vertex); excluded: one
    // byte per view, non-zero to leave the view out (e.g. it failed its checksum). Returns the number
    // of views written (<= k).
    uint32_t select(const float p[3], const uint64_t* visibility_row, const uint8_t* excluded, uint32_t* out_views,
                    float* out_weights) const;
    // Views in ascending order of their angle from the eye seen from the centre (valid after
    // beginFrame): the prefetch order.
    const HostVector<uint32_t>& frameOrder() const { return m_order; }
    // Angle between the directions of views a and b seen from the centre (fallback choice).
    float centreAngle(uint32_t a, uint32_t b) const;

private:
    HostVector<KeyCamera> m_cameras;
    HostVector<float> m_dir;   // 3 per view: unit direction from the centre towards the camera
    HostVector<float> m_dist;  // per view: |C - c| (infinite for orthographic cameras)
    float m_centre[3] = {0, 0, 0};
    float m_min_dist = 0;  // min over perspective cameras of |C - c|
    UlrParams m_params;
    Eye m_eye;
    float m_eye_dist = 0;          // |E - c|, infinite for orthographic eyes
    HostVector<uint32_t> m_order;  // views by ascending centre angle
    HostVector<float> m_order_angle;
    HostVector<float> m_angle;  // scratch of beginFrame
};

}  // namespace ibvr::runtime
