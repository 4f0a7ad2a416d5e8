// runtime/src/frame_builder.h: everything a frame computes without GL: the front-facing triangles
// back to front, the ULR views and weights of their vertices and corners, the views the frame needs
// by importance, and the corners the light-field programs draw, in one run per view bucket. Takes
// plain data (the proxy, its visibility and BSP, a slot per view), so tests drive it without a
// context.
#pragma once

#include "host.h"
#include "ulr.h"
#include "view_buckets.h"

#include <ibvr/formats/asset.h>

#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

namespace ibvr::runtime {

// One unshared triangle corner as the vertex shader reads it.
struct Corner {
    float pos[3];
    float weight[kMaxViewsPerTriangle];
    uint16_t slot[kMaxViewsPerTriangle];
    uint16_t count;  // views used by the triangle: the fragment loop's bound
};
static_assert(sizeof(Corner) == 88, "Corner layout is part of the vertex format");

class FrameBuilder {
public:
    explicit FrameBuilder(const Host* host);

    // At create: the plane of each triangle of `proxy` and the per-vertex and per-view scratch
    // (`view_count` key views). The other calls take the same proxy.
    void init(const formats::ProxyMesh& proxy, uint32_t view_count);

    // Step 2: drawn() becomes the triangles whose front side faces `eye`, back to front: in the
    // order of bspBackToFront (bsp_order.h) over `bsp`, or in index order when `bsp` is empty (an
    // asset without a tree). False when the tree has a cycle or shared subtree: nodes reached twice
    // are drawn once.
    bool orderTriangles(const formats::ProxyMesh& proxy, std::span<const formats::BspNode> bsp, const Eye& eye);

    // Step 3, for the triangles of drawn(): each of their vertices gets its k best views and ULR
    // weights from `selector` (after its beginFrame; views with a non-zero `excluded` byte left out);
    // each triangle the union of its corners' views, a corner's weight of a view it does not use
    // being 0; needed() the views used, by descending summed weight (ties: ascending index). Each
    // call is a new pass: every vertex is selected again.
    void selectViews(const formats::ProxyMesh& proxy, const formats::Visibility& visibility,
                     const ViewSelector& selector, const uint8_t* excluded);

    // Step 5, after selectViews: the corners of the triangles that have a view with a slot
    // (`view_slot`, one per view, SlotCache::kNone for none); a view without one keeps its place in
    // the triangle with weight 0 and slot 0. Nearest layer: each bucket's run front to back (the
    // reverse of drawn()); `all_layers`: every triangle in the last bucket, back to front. Counts
    // viewsUsed(), the distinct views with a slot the drawn triangles use, and marks them as used in
    // `frame` (usedIn); `frame` must grow from call to call and start above 0.
    void buildCorners(const formats::ProxyMesh& proxy, const int32_t* view_slot, bool all_layers, uint64_t frame);

    // Per triangle of the proxy: normal (b - a) x (c - a) and -n.a, unnormalised.
    const HostVector<float>& trianglePlanes() const { return m_tri_planes; }
    // Front-facing triangles (proxy indices), back to front.
    const HostVector<uint32_t>& drawn() const { return m_drawn; }

    // Of a vertex of a drawn triangle, after selectViews: its views (<= kMaxViewsPerVertex) and weights.
    uint32_t vertexViewCount(uint32_t vertex) const { return m_v_count[vertex]; }
    const uint32_t* vertexViews(uint32_t vertex) const { return &m_v_views[size_t(vertex) * kMaxViewsPerVertex]; }
    const float* vertexWeights(uint32_t vertex) const { return &m_v_weights[size_t(vertex) * kMaxViewsPerVertex]; }

    // Of drawn triangle t (an index into drawn()), after selectViews: its views in order of first
    // use, corner c's weight of each, and how many there are.
    uint32_t triangleViewCount(size_t t) const { return m_tri_count[t]; }
    const uint32_t* triangleViews(size_t t) const { return &m_tri_views[t * kMaxViewsPerTriangle]; }
    const float* cornerWeights(size_t t, uint32_t c) const {
        return &m_tri_weights[(t * 3 + c) * kMaxViewsPerTriangle];
    }
    // After buildCorners: the bucket drawn triangle t is drawn in, kBucketCount when it is not drawn.
    uint32_t triangleBucket(size_t t) const { return m_tri_bucket[t]; }

    // The views the frame needs, most important first, and the summed weight of one of them.
    const HostVector<uint32_t>& needed() const { return m_needed; }
    float importance(uint32_t view) const { return m_importance[view]; }

    // After buildCorners: bucket b's corners are corners()[runStart(b), runStart(b + 1)).
    const HostVector<Corner>& corners() const { return m_corners; }
    size_t runStart(uint32_t bucket) const { return m_run_start[bucket]; }
    uint32_t viewsUsed() const { return m_views_used; }
    bool usedIn(uint32_t view, uint64_t frame) const { return m_used_frame[view] == frame; }
    uint32_t viewCount() const { return uint32_t(m_used_frame.size()); }

private:
    uint64_t m_stamp = 0;            // selection pass counter
    HostVector<float> m_tri_planes;  // 4 per proxy triangle
    HostVector<uint64_t> m_v_stamp;  // per vertex: pass that filled m_v_views / m_v_weights
    HostVector<uint8_t> m_v_count;
    HostVector<uint32_t> m_v_views;  // kMaxViewsPerVertex per vertex
    HostVector<float> m_v_weights;
    HostVector<uint32_t> m_node_order;
    HostVector<int64_t> m_bsp_stack;
    HostVector<uint8_t> m_bsp_seen;
    HostVector<uint32_t> m_drawn;
    HostVector<uint32_t> m_tri_views;  // kMaxViewsPerTriangle per drawn triangle
    HostVector<float> m_tri_weights;   // 3 corners x kMaxViewsPerTriangle per drawn triangle
    HostVector<uint8_t> m_tri_count;
    HostVector<uint8_t> m_tri_bucket;
    HostVector<float> m_importance;  // per view: summed weight this pass
    HostVector<uint64_t> m_importance_stamp;
    HostVector<uint32_t> m_needed;
    HostVector<uint64_t> m_used_frame;  // per view: last frame it was counted in viewsUsed
    HostVector<Corner> m_corners;
    size_t m_run_start[kBucketCount + 1] = {};
    uint32_t m_views_used = 0;
};

}  // namespace ibvr::runtime
