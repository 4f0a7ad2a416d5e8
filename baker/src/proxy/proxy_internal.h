// baker/src/proxy/proxy_internal.h: the CGAL operations (proxy_cgal.cpp) behind proxy.h, declared without
// CGAL types so only one translation unit pays for CGAL's headers.
#pragma once

#include <ibvr/baker/proxy.h>

namespace ibvr::baker {

// CGAL::alpha_wrap_3 of a triangle soup: closed, 2-manifold, outward, `offset` outside the input.
Status alphaWrap(const Mesh& soup, double alpha, double offset, Mesh* out);
// Edge collapse to about `target_faces`, new vertices within `max_distance` of the input surface.
Status simplifyMesh(Mesh* mesh, uint32_t target_faces, double max_distance);
bool meshSelfIntersects(const Mesh& mesh);
// One plane, keeps plane . (x, 1) >= 0, closes the cut (flags are not carried; clipMesh restores them).
Status clipMeshCgal(Mesh* mesh, const std::array<double, 4>& plane);

}  // namespace ibvr::baker
