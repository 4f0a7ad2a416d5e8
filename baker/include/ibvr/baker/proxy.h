// ibvr/baker/proxy.h: the proxy surface of the opacity light field.
//
// The iso proxy (buildIsoProxy) is a closed, manifold, outward-oriented triangle mesh just outside
// everything the transfer function shows:
//   1. marching cubes on the volume at the isovalue (hand-written, table-free tetrahedral variant;
//      marching.cpp), with the grid padded by one below-iso layer so surfaces close at the box faces.
//      A volume longer than `coarse_cells` voxels along its longest side is contoured coarsely
//      instead: voxels are grouped into blocks (about `coarse_cells` along that side), every node of
//      a block grid within reach of a visible voxel is set, and marching cubes of that 0/1 grid gives
//      a surface that strictly contains every point within one voxel of a visible voxel
//      (occupancy.cpp). Its cost follows the visible surface at the coarse resolution; the one pass
//      over every voxel (classification) is multithreaded and uses a table for integer data;
//   2. CGAL::alpha_wrap_3 of that triangle soup with alpha of two voxels and an offset of 0.3 voxel
//      (grown where step 4 needs it): the wrap is
//      watertight, 2-manifold, outer-only (closed interior shells are never reached by the wrapping
//      ball, so they vanish) and lies `offset` outside the isosurface;
//   3. edge-collapse simplification to `faces` (CGAL Surface_mesh_simplification, Lindstrom-Turk
//      placement bounded to stay near the wrap);
//   4. a containment check of every boundary voxel the TF shows (CGAL Side_of_triangle_mesh); any
//      voxel outside grows the offset by its distance and the wrap is redone.
// Clip planes (clipMesh) cut the proxy and cap the cut (CGAL PMP::clip with clip_volume), so the
// cap is part of the proxy and key views show the interior there.
#pragma once

#include <ibvr/baker/mesh.h>
#include <ibvr/baker/transfer_function.h>
#include <ibvr/baker/volume.h>

#include <array>
#include <functional>
#include <limits>
#include <string>
#include <vector>

namespace ibvr::baker {

struct ProxyParams {
    double iso = std::numeric_limits<double>::quiet_NaN();  // NaN: auto (tf.lowestVisibleValue)
    double opacity_threshold = 0.01;                        // a voxel is visible when its TF opacity exceeds this
    uint32_t faces = 10000;                                 // target triangle count after simplification
    double alpha_voxels = 2.0;                              // wrap ball size, in units of the largest voxel spacing
    // Initial wrap offset, same unit. Small because the containment check below grows it wherever a
    // visible voxel would fall outside: every extra voxel of shell is parallax at novel views
    // (docs/benchmarks.md, "Bake settings").
    double offset_voxels = 0.3;
    // When the first wrap has more than 4x `faces` triangles, re-wrap once with alpha scaled so the
    // wrap has about `faces` (little simplification, so no chords through thin structures).
    bool adapt_alpha = true;
    int max_attempts = 4;  // containment retries (offset grows each time)
    // Volumes whose longest side spans more than this many voxels start the wrap from the coarse
    // occupancy grid (blocks of voxels about this many along the longest side) instead of marching
    // cubes of every voxel; 0: always every voxel. See the file comment.
    uint32_t coarse_cells = 128;
    unsigned threads = 0;                     // classification workers (0: all cores); the proxy is the same for any
    std::vector<std::array<double, 4>> clip;  // keep A x + B y + C z + D >= 0
    // (stage, done, total): stage is "mc", "wrap", "simplify", "check"
    std::function<void(const char*, uint64_t, uint64_t)> progress;
};

struct ProxyReport {
    double iso = 0;
    uint64_t visible_voxels = 0;
    uint64_t checked_voxels = 0;  // boundary voxels tested for containment
    uint64_t outside_voxels = 0;  // after the last attempt (0 unless every attempt failed)
    size_t mc_triangles = 0, wrap_triangles = 0, final_triangles = 0;
    double offset = 0;  // world units, of the accepted wrap
    double alpha = 0;   // world units, of the accepted wrap (after adapt_alpha)
    int attempts = 0;
    std::array<int64_t, 3> coarse_block{1, 1, 1};  // voxels per occupancy block ({1, 1, 1}: every voxel)
    double seconds_mc = 0, seconds_wrap = 0, seconds_simplify = 0, seconds_check = 0;
};

// Marching cubes of {value >= iso} over the whole grid, padded with a below-iso layer so the surface
// is closed at the box (where the data touches the box, the surface lies a quarter voxel outside it). Output is a
// triangle soup (shared vertices on cell edges), outward-oriented toward lower values; not guaranteed manifold at
// ambiguous cells (the wrap fixes that).
Status marchingCubes(const Volume& volume, double iso, Mesh* out);

// The iso proxy (see the file comment). Every face gets kFaceOuter; clip caps do not.
Status buildIsoProxy(const Volume& volume, const TransferFunction& tf, const ProxyParams& params, Mesh* out,
                     ProxyReport* report);

// The bounding sphere of the visible voxels (Ritter's sphere grown by one voxel diagonal), as an
// icosphere with about `faces` triangles (subdivision level chosen so it is not fewer than faces/4),
// vertices pushed out so the polyhedron (not just its vertices) contains the sphere; then cut to
// the visible voxels' bounding box grown by one voxel per axis, within the volume's box. Every
// face is an outer face (nothing visible lies in front of it).
Status buildSphereProxy(const Volume& volume, const TransferFunction& tf, const ProxyParams& params, Mesh* out,
                        ProxyReport* report);

// Icosahedron subdivided to about `faces` triangles (20 * 4^L closest in ratio), scaled so that the
// polyhedron contains the sphere (centre, radius): its nearest face plane lies at `radius`.
Mesh makeIcosphere(const std::array<double, 3>& centre, double radius, uint32_t faces);

// Reads a user mesh (PLY/OBJ/OFF), validates it (closed, manifold, consistently oriented; flipped
// when inward) and clips it. Errors name the file.
Status loadUserProxy(const std::string& path, const ProxyParams& params, Mesh* out);

// Cuts with every plane (keeps the >= 0 side) and closes each cut with a planar cap; cap faces get
// no kFaceOuter. The result is closed and manifold; an empty result is an error ("clip removes the
// whole proxy").
Status clipMesh(Mesh* mesh, const std::vector<std::array<double, 4>>& planes);

// CGAL's view of the same checks as checkClosedManifold plus self-intersection (slow; tests).
bool meshIsClosedManifoldCgal(const Mesh& mesh, bool* self_intersects);

// Signed-distance-free containment for many points: counts points strictly outside `mesh`, and the
// largest distance of one of them to the surface (CGAL AABB tree + Side_of_triangle_mesh).
uint64_t countPointsOutside(const Mesh& mesh, const std::vector<std::array<double, 3>>& points,
                            double* max_distance_outside);
// The same for `count` points produced on demand (point(i), i < count), so that a caller holding
// them compactly (voxel indices) never expands them all at once.
uint64_t countPointsOutside(const Mesh& mesh, size_t count, const std::function<std::array<double, 3>(size_t)>& point,
                            double* max_distance_outside);

// ---- Proxies from and for files ------------------------------------------------------------------

// Reads a proxy PLY/OBJ/OFF (keyviews, pack, bake's proxy FILE): closed and manifold, turned outward
// when inward; ibvr face flags and provenance are kept when the file has them.
Status loadProxyFile(const std::string& path, Mesh* out);

// Provenance of a proxy built from a volume (one line of JSON, stored in the PLY and the asset).
std::string proxyMetadata(const std::string& kind, const VolumeInfo& volume, const TransferFunction& tf,
                          const ProxyParams& params, const ProxyReport& report);

// Clips `outer` with `planes` (clipMesh; none: a copy) into `out`. With `metadata_follows_clip`
// (proxies the baker built: iso, sphere) the provenance's "clip" and "triangles" are rewritten as
// proxyMetadata would have written them for the clipped proxy; otherwise it is kept. The bake and
// recut both cut through here, so a re-cut gives the bytes of a bake with the same planes.
Status cutOuterProxy(const Mesh& outer, const std::vector<std::array<double, 4>>& planes, bool metadata_follows_clip,
                     Mesh* out);

// The proxy exactly as its PLY file gives it back (what the staged path sees): encodePly, parse,
// compact, check closed and manifold. `ply_bytes`: the size of that PLY.
Status roundTripThroughPly(Mesh* proxy, uint64_t* ply_bytes = nullptr);

}  // namespace ibvr::baker
