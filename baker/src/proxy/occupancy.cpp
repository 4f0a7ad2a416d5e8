// baker/src/proxy/occupancy.cpp: the conservative coarse occupancy grid behind the iso proxy of a large
// volume (proxy.h, "coarse"), and the triangle soup its marching cubes gives the wrap.
//
// Why it is conservative. A sample the ray caster reconstructs can be visible only inside a voxel
// cell one of whose corners is a visible voxel, i.e. within L-infinity distance 1 voxel of one. A
// visible voxel at x in block I (voxels [B I, B I + B)) reaches the cells from floor((x - 1) / B) to
// floor((x + 1) / B), whose corner nodes run from I - [x == B I] to I + 1 + [x == B I + B - 1]. Every
// such node is set to 1. Each point within one voxel of a visible voxel therefore lies in a coarse
// cell whose 8 corners are all 1, where the piecewise-linear field marching cubes contours is 1 > 0.5:
// strictly inside the extracted surface. Blocks keep their "touches the low / high face" bits per
// axis separately, which can only set more nodes, never fewer.
#include "proxy_internal.h"

#include <algorithm>
#include <cmath>

namespace ibvr::baker {

std::array<int64_t, 3> coarseBlockSize(const VolumeInfo& info, uint32_t max_cells) {
    std::array<int64_t, 3> block{1, 1, 1};
    if (max_cells == 0) return block;
    double extent = 0;
    for (int a = 0; a < 3; ++a) extent = std::max(extent, double(info.dims[a] - 1) * info.spacing[a]);
    const double cell = extent / double(max_cells);
    for (int a = 0; a < 3; ++a) {
        const double b = std::ceil(cell / info.spacing[a] - 1e-9);
        block[a] = std::clamp<int64_t>(int64_t(b), 1, std::max<int64_t>(1, info.dims[a]));
    }
    return block;
}

void CoarseOccupancy::reset(const VolumeInfo& info, const std::array<int64_t, 3>& block_size) {
    block = block_size;
    for (int a = 0; a < 3; ++a) {
        blocks[a] = (info.dims[a] + block[a] - 1) / block[a];
        block_of[a].resize(size_t(info.dims[a]));
        face_bits[a].resize(size_t(info.dims[a]));
        for (int64_t x = 0; x < info.dims[a]; ++x) {
            block_of[a][size_t(x)] = int32_t(x / block[a]);
            const int64_t r = x % block[a];
            face_bits[a][size_t(x)] =
                uint8_t((r == 0 ? kLow << (2 * a) : 0) | (r == block[a] - 1 ? kHigh << (2 * a) : 0));
        }
    }
    flags.assign(size_t(blocks[0] * blocks[1] * blocks[2]), 0);
}

double meshArea(const Mesh& mesh) {
    double area = 0;
    for (const auto& t : mesh.triangles) {
        const auto& a = mesh.positions[t[0]];
        const auto& b = mesh.positions[t[1]];
        const auto& c = mesh.positions[t[2]];
        const double e1[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]}, e2[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]};
        const double n[3] = {e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2],
                             e1[0] * e2[1] - e1[1] * e2[0]};
        area += 0.5 * std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
    }
    return area;
}

Status coarseOccupancySoup(const CoarseOccupancy& c, const VolumeInfo& info, Mesh* soup) {
    // Nodes N in [-2, blocks + 2]: marks land in [-1, blocks + 1], so the outermost layer stays 0 and
    // the surface closes at midpoints there.
    std::array<int64_t, 3> n{};
    for (int a = 0; a < 3; ++a) n[a] = c.blocks[a] + 5;
    std::vector<float> grid(size_t(n[0] * n[1] * n[2]), 0.0f);
    for (int64_t bz = 0; bz < c.blocks[2]; ++bz)
        for (int64_t by = 0; by < c.blocks[1]; ++by)
            for (int64_t bx = 0; bx < c.blocks[0]; ++bx) {
                const uint8_t f = c.flags[size_t((bz * c.blocks[1] + by) * c.blocks[0] + bx)];
                if (!(f & CoarseOccupancy::kAny)) continue;
                const int64_t b[3] = {bx, by, bz};
                int64_t lo[3], hi[3];
                for (int a = 0; a < 3; ++a) {
                    lo[a] = b[a] - ((f >> (2 * a)) & CoarseOccupancy::kLow ? 1 : 0) + 2;
                    hi[a] = b[a] + 1 + ((f >> (2 * a)) & CoarseOccupancy::kHigh ? 1 : 0) + 2;
                }
                for (int64_t z = lo[2]; z <= hi[2]; ++z)
                    for (int64_t y = lo[1]; y <= hi[1]; ++y)
                        std::fill_n(&grid[size_t((z * n[1] + y) * n[0] + lo[0])], size_t(hi[0] - lo[0] + 1), 1.0f);
            }
    VolumeInfo ci;
    ci.dims = n;
    for (int a = 0; a < 3; ++a) {
        ci.spacing[a] = double(c.block[a]) * info.spacing[a];
        ci.origin[a] = info.origin[a] - 2.0 * ci.spacing[a];
    }
    ci.value_min = 0;
    ci.value_max = 1;
    ci.source = info.source;
    const MemoryVolume coarse(ci, std::move(grid));
    return marchingCubes(coarse, 0.5, soup);
}

}  // namespace ibvr::baker
