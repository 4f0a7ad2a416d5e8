// ibvr/baker/visibility.h: which key views each proxy vertex sees (formats::Visibility bits).
//
// Vertex i sees view v when it projects inside the view's image (the frustum; depth > 0) and is not
// occluded in that view's depth buffer of the proxy (rasteriseDepth, the rasteriser key views use):
// its depth is at most the LARGEST buffer depth in the 3x3 pixels around its projection plus a
// tolerance. The neighbourhood maximum and the tolerance (relative `rel_tolerance` of the depth plus
// `pixel_tolerance` pixel footprints) keep vertices on silhouettes and creases visible from frame to
// frame instead of flickering with sub-pixel sampling; a vertex behind a real occluder is more than
// a few pixels' depth behind it and stays hidden.
#pragma once

#include <ibvr/baker/mesh.h>
#include <ibvr/formats/asset.h>
#include <ibvr/formats/camera.h>

#include <functional>
#include <vector>

namespace ibvr::baker {

struct VisibilityParams {
    double rel_tolerance = 1e-3;
    double pixel_tolerance = 2.0;
    unsigned threads = 0;  // 0: all cores; the result does not depend on it
    // Only views view_offset + k view_stride get their bits (a shard of a bake, part.h); the others
    // stay 0.
    uint32_t view_offset = 0, view_stride = 1;
};

// `occluder` is rasterised (normally the closed proxy before BSP splitting, so the buffer has no
// T-junction cracks); the bits are computed for the vertices of `vertices` (normally the post-split
// mesh, whose triangles lie on the occluder's surface).
formats::Visibility computeVisibility(const Mesh& occluder, const Mesh& vertices,
                                      const std::vector<formats::Camera>& cameras, const VisibilityParams& params,
                                      const std::function<void(uint64_t, uint64_t)>& progress = {});

}  // namespace ibvr::baker
