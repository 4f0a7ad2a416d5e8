// runtime/src/frame_builder.cpp: see frame_builder.h.
#include "frame_builder.h"

#include "bsp_order.h"
#include "camera_math.h"
#include "slot_cache.h"

#include <algorithm>
#include <cstring>

namespace ibvr::runtime {

FrameBuilder::FrameBuilder(const Host* host)
    : m_tri_planes(HostAllocator<float>(host)),
      m_v_stamp(HostAllocator<uint64_t>(host)),
      m_v_count(HostAllocator<uint8_t>(host)),
      m_v_views(HostAllocator<uint32_t>(host)),
      m_v_weights(HostAllocator<float>(host)),
      m_node_order(HostAllocator<uint32_t>(host)),
      m_bsp_stack(HostAllocator<int64_t>(host)),
      m_bsp_seen(HostAllocator<uint8_t>(host)),
      m_drawn(HostAllocator<uint32_t>(host)),
      m_tri_views(HostAllocator<uint32_t>(host)),
      m_tri_weights(HostAllocator<float>(host)),
      m_tri_count(HostAllocator<uint8_t>(host)),
      m_tri_bucket(HostAllocator<uint8_t>(host)),
      m_importance(HostAllocator<float>(host)),
      m_importance_stamp(HostAllocator<uint64_t>(host)),
      m_needed(HostAllocator<uint32_t>(host)),
      m_used_frame(HostAllocator<uint64_t>(host)),
      m_corners(HostAllocator<Corner>(host)) {}

void FrameBuilder::init(const formats::ProxyMesh& proxy, uint32_t view_count) {
    const uint32_t nv = proxy.vertexCount(), nt = proxy.triangleCount();
    m_importance.assign(view_count, 0.0f);
    m_importance_stamp.assign(view_count, 0);
    m_used_frame.assign(view_count, 0);
    m_v_stamp.assign(nv, 0);
    m_v_count.assign(nv, 0);
    m_v_views.assign(size_t(nv) * kMaxViewsPerVertex, 0);
    m_v_weights.assign(size_t(nv) * kMaxViewsPerVertex, 0.0f);
    m_tri_planes.resize(size_t(nt) * 4);
    for (uint32_t t = 0; t < nt; ++t) {
        const float* a = &proxy.positions[size_t(proxy.indices[size_t(t) * 3 + 0]) * 3];
        const float* b = &proxy.positions[size_t(proxy.indices[size_t(t) * 3 + 1]) * 3];
        const float* c = &proxy.positions[size_t(proxy.indices[size_t(t) * 3 + 2]) * 3];
        const double e1[3] = {double(b[0]) - a[0], double(b[1]) - a[1], double(b[2]) - a[2]};
        const double e2[3] = {double(c[0]) - a[0], double(c[1]) - a[1], double(c[2]) - a[2]};
        const double n[3] = {e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2],
                             e1[0] * e2[1] - e1[1] * e2[0]};
        float* pl = &m_tri_planes[size_t(t) * 4];
        for (int i = 0; i < 3; ++i) pl[i] = float(n[i]);
        pl[3] = float(-(n[0] * a[0] + n[1] * a[1] + n[2] * a[2]));
    }
}

bool FrameBuilder::orderTriangles(const formats::ProxyMesh& proxy, std::span<const formats::BspNode> bsp,
                                  const Eye& eye) {
    double eye_h[4];
    eyeHomogeneous(eye, eye_h);
    m_drawn.clear();
    // Back faces are culled: the key views hold the whole ray behind the front surface, so a back
    // face must not add to it.
    auto addTriangle = [&](uint32_t t) {
        const float* pl = &m_tri_planes[size_t(t) * 4];
        const double side =
            double(pl[0]) * eye_h[0] + double(pl[1]) * eye_h[1] + double(pl[2]) * eye_h[2] + double(pl[3]) * eye_h[3];
        if (side > 0) m_drawn.push_back(t);
    };
    if (bsp.empty()) {
        for (uint32_t t = 0; t < proxy.triangleCount(); ++t) addTriangle(t);
        return true;
    }
    const bool ok = bspBackToFront(bsp, eye_h, &m_node_order, &m_bsp_stack, &m_bsp_seen);
    for (uint32_t n : m_node_order) {
        const formats::BspNode& node = bsp[n];
        for (uint32_t t = node.first_triangle; t < node.first_triangle + node.triangle_count; ++t) addTriangle(t);
    }
    return ok;
}

void FrameBuilder::selectViews(const formats::ProxyMesh& proxy, const formats::Visibility& vis,
                               const ViewSelector& selector, const uint8_t* excluded) {
    ++m_stamp;
    const uint32_t k = selector.params().k;
    const size_t nd = m_drawn.size();
    m_tri_views.resize(nd * kMaxViewsPerTriangle);
    m_tri_weights.resize(nd * 3 * kMaxViewsPerTriangle);
    m_tri_count.resize(nd);
    m_needed.clear();
    for (size_t t = 0; t < nd; ++t) {
        const uint32_t tri = m_drawn[t];
        uint32_t* views = &m_tri_views[t * kMaxViewsPerTriangle];
        float* w = &m_tri_weights[t * 3 * kMaxViewsPerTriangle];
        std::fill(w, w + 3 * kMaxViewsPerTriangle, 0.0f);
        uint32_t count = 0;
        for (uint32_t c = 0; c < 3; ++c) {
            const uint32_t v = proxy.indices[size_t(tri) * 3 + c];
            if (m_v_stamp[v] != m_stamp) {  // a vertex shared by several triangles is selected once
                m_v_stamp[v] = m_stamp;
                m_v_count[v] = uint8_t(selector.select(
                    &proxy.positions[size_t(v) * 3], &vis.bits[size_t(v) * vis.words_per_vertex], excluded,
                    &m_v_views[size_t(v) * kMaxViewsPerVertex], &m_v_weights[size_t(v) * kMaxViewsPerVertex]));
            }
            for (uint32_t j = 0; j < m_v_count[v] && j < k; ++j) {
                const uint32_t view = m_v_views[size_t(v) * kMaxViewsPerVertex + j];
                uint32_t pos = 0;
                while (pos < count && views[pos] != view) ++pos;
                if (pos == count) views[count++] = view;
                const float wt = m_v_weights[size_t(v) * kMaxViewsPerVertex + j];
                w[c * kMaxViewsPerTriangle + pos] = wt;
                if (m_importance_stamp[view] != m_stamp) {
                    m_importance_stamp[view] = m_stamp;
                    m_importance[view] = 0;
                    m_needed.push_back(view);
                }
                m_importance[view] += wt;
            }
        }
        m_tri_count[t] = uint8_t(count);
    }
    std::sort(m_needed.begin(), m_needed.end(), [&](uint32_t a, uint32_t b) {
        return m_importance[a] > m_importance[b] || (m_importance[a] == m_importance[b] && a < b);
    });
}

void FrameBuilder::buildCorners(const formats::ProxyMesh& proxy, const int32_t* view_slot, bool all_layers,
                                uint64_t frame) {
    // Each bucket's corners are one contiguous run, drawn by its program. Nearest layer: front to
    // back (the reverse of the BSP order), so the depth test rejects early; the depth test makes the
    // result independent of the order between runs. All layers blend back to front, so there every
    // triangle goes into the last bucket, in BSP order.
    m_views_used = 0;
    std::fill(m_run_start, m_run_start + kBucketCount + 1, size_t(0));
    m_tri_bucket.resize(m_drawn.size());
    for (size_t t = 0; t < m_drawn.size(); ++t) {
        const uint32_t count = m_tri_count[t];
        bool any = false;
        for (uint32_t j = 0; j < count; ++j) {
            const uint32_t view = m_tri_views[t * kMaxViewsPerTriangle + j];
            if (view_slot[view] == SlotCache::kNone) continue;
            any = true;
            if (m_used_frame[view] != frame) {
                m_used_frame[view] = frame;
                ++m_views_used;
            }
        }
        m_tri_bucket[t] = uint8_t(!any ? kBucketCount : all_layers ? kBucketCount - 1 : bucketOf(count));
        if (any) m_run_start[m_tri_bucket[t] + 1] += 3;
    }
    for (uint32_t b = 0; b < kBucketCount; ++b) m_run_start[b + 1] += m_run_start[b];
    m_corners.resize(m_run_start[kBucketCount]);
    size_t run_end[kBucketCount];
    std::memcpy(run_end, m_run_start, sizeof(run_end));
    for (size_t q = 0; q < m_drawn.size(); ++q) {
        const size_t t = all_layers ? q : m_drawn.size() - 1 - q;
        if (m_tri_bucket[t] == kBucketCount) continue;
        const uint32_t count = m_tri_count[t];
        Corner proto{};
        proto.count = uint16_t(count);
        for (uint32_t j = 0; j < count; ++j) {
            const int32_t s = view_slot[m_tri_views[t * kMaxViewsPerTriangle + j]];
            proto.slot[j] = s == SlotCache::kNone ? 0 : uint16_t(s);
        }
        for (uint32_t c = 0; c < 3; ++c) {
            Corner& out = m_corners[run_end[m_tri_bucket[t]]++];
            out = proto;
            const uint32_t vi = proxy.indices[size_t(m_drawn[t]) * 3 + c];
            std::memcpy(out.pos, &proxy.positions[size_t(vi) * 3], sizeof(out.pos));
            for (uint32_t j = 0; j < count; ++j) {
                const uint32_t view = m_tri_views[t * kMaxViewsPerTriangle + j];
                out.weight[j] =
                    view_slot[view] == SlotCache::kNone ? 0.0f : m_tri_weights[(t * 3 + c) * kMaxViewsPerTriangle + j];
            }
        }
    }
}

}  // namespace ibvr::runtime
