// ibvr/baker/mesh.h: the baker's triangle mesh (double precision, indexed) and the checks every
// proxy must pass: closed, edge-manifold, vertex-manifold, consistently and outwardly oriented.
// The asset stores float positions (formats::ProxyMesh); the baker works in double so that CGAL,
// the BSP splitter and the rasteriser see exactly the same geometry before the final rounding.
#pragma once

#include <ibvr/formats/asset.h>

#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace ibvr::baker {

using formats::Status;

// Per-face flags (Mesh::face_flags).
// kFaceOuter: the space in front of this face (outside the mesh) holds nothing the transfer function
// shows, so along any ray that first hits this face the ray integral is constant from the eye up to
// the face. Faces of a wrapped isosurface and of the (box-cut) bounding sphere have it; the caps a
// clip plane adds do not (the slices still hold the clipped-away matter in front of a cap), nor do
// faces of a user mesh. Key views use it (keyviews.h) to take the exact front slice instead of interpolating.
constexpr uint8_t kFaceOuter = 1u;
// kFaceCap: the face closes a clip plane's cut. Beyond it (on its outer side) lies only clipped-away
// space: a ray that leaves the proxy through a cap never re-enters the kept half-space, so key views
// remove ("un-composite") what the slices hold behind it.
constexpr uint8_t kFaceCap = 2u;

struct Mesh {
    std::vector<std::array<double, 3>> positions;
    std::vector<std::array<uint32_t, 3>> triangles;  // counter-clockwise seen from outside
    std::vector<uint8_t> face_flags;                 // empty (all 0) or one per triangle
    // Provenance as one line of JSON (how the proxy was made); PLY carries it as "comment ibvr-meta".
    std::string metadata;

    size_t vertexCount() const { return positions.size(); }
    size_t triangleCount() const { return triangles.size(); }
    uint8_t faceFlags(size_t t) const { return t < face_flags.size() ? face_flags[t] : uint8_t(0); }
};

struct MeshBounds {
    std::array<double, 3> min{0, 0, 0}, max{0, 0, 0};
    bool empty = true;
};
MeshBounds meshBounds(const Mesh& mesh);

// Signed enclosed volume (positive for an outward-oriented closed mesh).
double signedVolume(const Mesh& mesh);

// Structural validation: indices in range, no degenerate (repeated-index) triangles, every edge
// shared by exactly two triangles with opposite directions (closed, edge-manifold, consistently
// oriented), the triangles around every vertex form one fan (vertex-manifold), and a positive
// enclosed volume (outward). `name` prefixes the message ("<name>: <field>: <problem>").
Status checkClosedManifold(const Mesh& mesh, const std::string& name);

// Reverses every triangle (used when a user mesh is consistently but inwardly oriented).
void flipOrientation(Mesh* mesh);

// Removes vertices no triangle references and renumbers (keeps the order of the rest).
void compactVertices(Mesh* mesh);

// Float copy for the asset (positions rounded to nearest float, indices as they are).
formats::ProxyMesh toProxyMesh(const Mesh& mesh);

// Exact-enough point containment for a closed mesh: a ray-parity test along a fixed irrational
// direction, with AABB-free brute force. Meant for tests and small meshes; the proxy builder uses
// CGAL's Side_of_triangle_mesh for the full containment check.
bool pointInsideClosedMesh(const Mesh& mesh, const std::array<double, 3>& p);

}  // namespace ibvr::baker
