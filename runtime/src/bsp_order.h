// runtime/src/bsp_order.h: back-to-front order of the asset's BSP nodes for an eye. Pure, no GL.
#pragma once

#include <ibvr/formats/asset.h>

#include <cstdint>
#include <span>
#include <vector>

namespace ibvr::runtime {

// Replaces `out` by the node indices of the tree rooted at node 0, farthest first, for an eye given
// in homogeneous form (x, y, z, 1 for a point; dx, dy, dz, 0 for a viewer at infinity in direction
// d). Iterative (untrusted trees may be deep); a node reached twice or a child index out of range
// is skipped and reported by returning false (the order of the rest is still produced). `stack` and
// `seen` are scratch buffers kept by the caller so that a frame allocates nothing.
template <typename OutVec, typename StackVec, typename SeenVec>
bool bspBackToFront(std::span<const formats::BspNode> nodes, const double eye[4], OutVec* out, StackVec* stack,
                    SeenVec* seen) {
    out->clear();
    if (nodes.empty()) return true;
    const int64_t n = int64_t(nodes.size());
    seen->assign(nodes.size(), 0);
    stack->clear();
    bool ok = true;
    // Entries >= 0 expand a subtree; entries < 0 emit node (-entry - 1).
    stack->push_back(0);
    while (!stack->empty()) {
        const int64_t top = stack->back();
        stack->pop_back();
        if (top < 0) {
            out->push_back(uint32_t(-top - 1));
            continue;
        }
        if (top >= n || (*seen)[size_t(top)]) {
            ok = false;
            continue;
        }
        (*seen)[size_t(top)] = 1;
        const formats::BspNode& node = nodes[size_t(top)];
        const double side = double(node.plane[0]) * eye[0] + double(node.plane[1]) * eye[1] +
                            double(node.plane[2]) * eye[2] + double(node.plane[3]) * eye[3];
        // Eye in front: back subtree first, then the node, then the front subtree (pushed reversed).
        const int32_t first = side > 0 ? node.back : node.front;
        const int32_t last = side > 0 ? node.front : node.back;
        if (last >= 0) stack->push_back(last);
        stack->push_back(-top - 1);
        if (first >= 0) stack->push_back(first);
    }
    return ok;
}

}  // namespace ibvr::runtime
