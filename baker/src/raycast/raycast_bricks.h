// baker/src/raycast/raycast_bricks.h: the ray caster's private volume layout and classification table.
//
// Layout: the grid of N-1 cells per axis is cut into bricks of 8^3 cells. Each brick stores its
// 9^3 nodes (its cells plus the shared face nodes of the next brick, i.e. a one-node apron), so
// every trilinear fetch of a sample inside a brick touches that brick's 1.5-3 KB only. Nodes past
// the grid's last node (partial bricks) repeat the edge node.
//
// Values: a sample's classification-table coordinate is u = (v - vmin) * (n-1)/(vmax - vmin), which
// trilinear interpolation commutes with (it is affine), so u is `scale` times the trilinear value of
// the stored nodes. Three storage types:
//   - UInt8: integer data whose range spans at most 255 (uint8 and int8 files, and any integer
//     file whose stated range is that narrow): each node stores v - vmin exactly, and
//     scale = (n-1)/(vmax - vmin). A quarter of the bytes of float, lossless: a ray's path of
//     bricks then fits the core's first-level cache, which the next ray of its tile reuses.
//   - UInt16: the same for integer data whose range fits 16 bits (int16 and uint16 files without
//     a NIfTI scale). Half the bytes of float, lossless.
//   - Float: everything else: each node stores u itself (scale = 1).
// An integer brick's trilinear value is the float arithmetic on the same integers whatever their
// width, so the three give the same samples for data that two of them can hold.
// The bricks live in a ScratchBuffer (ibvr/baker/scratch.h): anonymous memory up to the scratch
// memory limit, a mapped scratch file beyond it, so a volume larger than memory renders with the
// process's own memory bounded by the brick min-max tables and the read slabs.
//
// Min-max per brick (table coordinates) is over exactly the 9^3 nodes, which bound every trilinear
// value in it.
#pragma once

#include <ibvr/baker/raycast.h>
#include <ibvr/baker/scratch.h>

#include <array>
#include <cstdint>
#include <memory>
#include <vector>

namespace ibvr::baker::detail {

constexpr int kBrickCells = 8;
constexpr int kBrickNodes = kBrickCells + 1;
constexpr int kBrickValues = 736;  // 9^3 = 729, padded so a brick is a whole number of 64-byte lines
static_assert(kBrickValues >= kBrickNodes * kBrickNodes * kBrickNodes);
static_assert(kBrickValues * sizeof(float) % 64 == 0 && kBrickValues * sizeof(uint16_t) % 64 == 0);
// Values from one brick to the next for bricks of T: 8-bit bricks pad to 768 bytes (12 lines).
template <typename T>
constexpr size_t kBrickStride = sizeof(T) == 1 ? 768 : kBrickValues;
static_assert(kBrickStride<uint8_t> % 64 == 0 && kBrickStride<uint8_t> >= size_t(kBrickValues));

enum class BrickType { Float, UInt16, UInt8 };

struct BrickedVolume {
    std::array<int64_t, 3> nodes{0, 0, 0};   // grid nodes per axis
    std::array<int32_t, 3> bricks{0, 0, 0};  // bricks per axis
    BrickType type = BrickType::Float;
    // bricks * kBrickStride<T> values, x fastest inside a brick; the padding values are zero.
    ScratchBuffer storage;
    float scale = 1.0f;  // table coordinate = scale * stored value
    std::vector<float> brick_min, brick_max;
    double value_min = 0, value_max = 0;  // over all voxels
    double to_table = 0;                  // u = (v - value_min) * to_table

    size_t brickIndex(int32_t bx, int32_t by, int32_t bz) const {
        return (size_t(bz) * size_t(bricks[1]) + size_t(by)) * size_t(bricks[0]) + size_t(bx);
    }
    template <typename T>
    const T* brick(size_t index) const {
        return reinterpret_cast<const T*>(storage.data()) + index * kBrickStride<T>;
    }
    // Trilinear value (table coordinates) at voxel coordinates p, clamped into the grid. Uses the
    // same per-brick arithmetic as the ray caster's inner loop.
    float sample(const double p[3]) const;
    // The index of the brick sample(p) reads.
    size_t brickOf(const double p[3]) const;
    // That index, and p's position in the brick (cells).
    size_t locate(const double p[3], float l[3]) const;
};

// Per brick, the chessboard distance (in bricks, at most 255) to the nearest brick whose `skip` is
// 0 (0 for those): from a brick at distance d, the (2d - 1)^3 bricks around it are all skipped.
void chessboardDistance(const BrickedVolume& volume, const std::vector<uint8_t>& skip, std::vector<uint8_t>* out);

// Reads `volume` slab by slab (readBox) with `threads` workers into the bricked layout.
Status buildBrickedVolume(const Volume& volume, uint32_t table_size, unsigned threads, BrickedVolume* out);

// Opacity-corrected premultiplied RGBA per table entry for a given step:
// entry i is the TF at v_i = vmin + i (vmax - vmin)/(n-1): (r a_s, g a_s, b a_s, a_s) with
// a_s = 1 - (1 - a)^(step/ref). One extra entry repeats the last, so index n-1 interpolates safely.
struct ClassificationTable {
    uint32_t size = 0;
    std::vector<float> rgba;               // (size + 1) * 4
    std::vector<uint32_t> nonzero_before;  // nonzero_before[i] = #entries < i with a_s > 0 (size + 2)

    // True when every entry that interpolation at u in [lo, hi] can touch has zero opacity.
    bool transparent(float lo, float hi) const;
};

void buildClassificationTable(const TransferFunction& tf, const BrickedVolume& volume, double step, uint32_t size,
                              ClassificationTable* out);

// a_s for a reference-step opacity a (clamped to [0, 1]).
double correctOpacity(double a, double step_over_ref);

}  // namespace ibvr::baker::detail
