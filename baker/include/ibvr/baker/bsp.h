// ibvr/baker/bsp.h: a BSP tree over the proxy's triangles for back-to-front drawing (the runtime
// blends up to nine textures per triangle and needs them in painter's order).
//
// Each node's splitter is the plane of one of its triangles, chosen among a few evenly spaced
// candidates to minimise (splits * split_weight + |front - back|), counted on a sample of the node's
// triangles; triangles that straddle the plane are split (Sutherland-Hodgman, new vertices shared
// between the two triangles of a split edge). Planes are rounded to float BEFORE classifying, so the
// planes stored in formats::BspNode are exactly the ones the triangles were sorted against.
// The result is a new mesh (the post-split mesh the asset stores) whose triangles are ordered so that
// each node's coplanar triangles are contiguous, and the nodes (node 0 = root). Deterministic.
#pragma once

#include <ibvr/baker/mesh.h>
#include <ibvr/formats/asset.h>

#include <array>
#include <vector>

namespace ibvr::baker {

struct BspParams {
    // Tuned on the shared CT chest's 10k-triangle proxy (9998 -> 26180 triangles; 8 candidates on a
    // 256 sample gave 31746): building is cheap (0.3 s), every split is drawn every frame.
    uint32_t candidates = 64;  // splitter candidates per node
    uint32_t sample = 1024;    // triangles a candidate is scored on
    // One split costs this much imbalance. Heavier weights look cheaper per node but leave long
    // unbalanced chains whose planes cut more triangles further down (measured: more splits).
    double split_weight = 8.0;
    double epsilon = 1e-6;  // coplanarity, relative to the mesh's bounding box size
};

struct BspTree {
    Mesh mesh;                              // post-split triangles in node order
    std::vector<formats::BspNode> nodes;    // node 0 = root
    std::vector<uint32_t> source_triangle;  // per output triangle: the input triangle it came from
    size_t splits = 0;                      // input triangles that were split (counting each split)
};

Status buildBsp(const Mesh& mesh, const BspParams& params, BspTree* out);

// Triangle indices (into the BSP's mesh) back to front for `eye`.
void bspBackToFront(const std::vector<formats::BspNode>& nodes, const std::array<double, 3>& eye,
                    std::vector<uint32_t>* order);

}  // namespace ibvr::baker
