// baker/src/proxy/proxy_internal.h: the CGAL operations (proxy_cgal.cpp) behind proxy.h, declared without
// CGAL types so only one translation unit pays for CGAL's headers.
#pragma once

#include <ibvr/baker/proxy.h>

#include <array>
#include <cstdint>
#include <vector>

namespace ibvr::baker {

// CGAL::alpha_wrap_3 of a triangle soup: closed, 2-manifold, outward, `offset` outside the input.
Status alphaWrap(const Mesh& soup, double alpha, double offset, Mesh* out);
// Edge collapse to about `target_faces`, new vertices within `max_distance` of the input surface.
Status simplifyMesh(Mesh* mesh, uint32_t target_faces, double max_distance);
bool meshSelfIntersects(const Mesh& mesh);
// One plane, keeps plane . (x, 1) >= 0, closes the cut (flags are not carried; clipMesh restores them).
Status clipMeshCgal(Mesh* mesh, const std::array<double, 4>& plane);
// Remeshes the faces whose normal lies along an axis (the cuts of buildSphereProxy) to triangles of
// about `edge_length`, keeping the sharp rims around them in place (CGAL isotropic remeshing).
Status remeshFlatFacesCgal(Mesh* mesh, double edge_length);

// Total area of the mesh's triangles.
double meshArea(const Mesh& mesh);

// ---- The coarse occupancy grid (occupancy.cpp) --------------------------------------------------

// Voxels per block along each axis so that the longest world extent spans at most `max_cells`
// blocks (blocks about cubic in world units); {1, 1, 1} when the volume already fits, or for 0.
std::array<int64_t, 3> coarseBlockSize(const VolumeInfo& info, uint32_t max_cells);

// Which blocks of voxels hold a visible voxel, and whether one of those touches the block's low or
// high face along each axis (the ones whose one-voxel reach crosses into the next block).
struct CoarseOccupancy {
    static constexpr uint8_t kLow = 1, kHigh = 2, kAny = 64;  // face bits of axis a: << (2 a)
    std::array<int64_t, 3> block{1, 1, 1}, blocks{0, 0, 0};
    std::vector<uint8_t> flags;  // per block, x fastest
    // Per axis and voxel coordinate: its block and its face bits (already shifted for the axis).
    std::vector<int32_t> block_of[3];
    std::vector<uint8_t> face_bits[3];

    void reset(const VolumeInfo& info, const std::array<int64_t, 3>& block_size);
    void mark(int64_t x, int64_t y, int64_t z) {
        const size_t b =
            (size_t(block_of[2][size_t(z)]) * size_t(blocks[1]) + size_t(block_of[1][size_t(y)])) * size_t(blocks[0]) +
            size_t(block_of[0][size_t(x)]);
        flags[b] |= uint8_t(kAny | face_bits[0][size_t(x)] | face_bits[1][size_t(y)] | face_bits[2][size_t(z)]);
    }
};

// Marching cubes (at 0.5) of the 0/1 node grid the marked blocks set (occupancy.cpp explains why the
// surface strictly contains every point within one voxel of a visible voxel).
Status coarseOccupancySoup(const CoarseOccupancy& coarse, const VolumeInfo& info, Mesh* soup);

}  // namespace ibvr::baker
