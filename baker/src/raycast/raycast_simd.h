// baker/src/raycast/raycast_simd.h: the ray caster's inner loop in SIMD (Google Highway, dispatched
// at run time to the best instruction set the CPU has: AVX-512, AVX2, SSE4, NEON, SVE, ...).
//
// One call composites a stretch of one ray's lattice samples, front to back, across as many bricks
// as the stretch crosses (the walk hands it the samples of consecutive bricks that are not
// skipped), in chunks of up to kRunChunk samples:
//   1. in vectors (lanes = samples): each sample's position (samplePosition in raycast_kernel.h:
//      a frame per block of kFrameBlock lattice samples, then float steps), its brick, cell and
//      fractions;
//   2. scalar loads of the cell's four (y, z) corner rows, 16 or 32 bits each for 8- or 16-bit
//      bricks (a node and its +x neighbour are adjacent): gathers would do the same, but on AMD CPUs they take about a
//      cycle per element, which made them slower than the scalar loop they replaced;
//   3. in vectors: the trilinear value, its classification-table coordinate, entry and fraction;
//   4. serial, one sample's four channels in one 128-bit vector: the table lerp of its RGBA and
//      front-to-back compositing,
//      skipping samples whose two table entries are transparent (exact: they change nothing),
//      stopping when the transmittance falls below the termination threshold.
//
// Bit-exact: each lane performs the operations of detail::samplePosition, detail::trilinear and
// detail::classify (raycast_kernel.h) and the compositing of raycast_walk.cpp in the same order with
// the same rounding (no fused multiply-add: these files are compiled with -ffp-contract=off), so
// every target gives the bytes of the scalar kernel and a bake gives the same asset on every CPU.
// The tests (tests/baker/test_raycast_simd.cpp) check each target the machine has against the
// scalar kernel.
#pragma once

#include <cstdint>

namespace ibvr::baker::detail {

constexpr int kRunChunk = 32;     // samples per chunk (at most)
constexpr int kFrameBlock = 128;  // lattice samples sharing a frame (samplePosition, raycast_kernel.h)

// A ray in voxel coordinates and what its samples are composited with. Lattice sample j lies at
// ov + (anchor + j step) dv; the bricks (bricks[0] x bricks[1] x bricks[2] of kBrickStride<T>
// values from the caller's storage) are those of BrickedVolume; table coordinate = scale * trilinear value;
// the classification table as (last_index + 1) entries of 8 floats: the entry's premultiplied RGBA
// and its difference to the next entry's (entry i + 1 minus entry i, as classify() subtracts them);
// the termination threshold eps.
struct RunParams {
    int32_t bricks[3] = {1, 1, 1};
    double ov[3] = {0, 0, 0}, dv[3] = {0, 0, 0};
    double anchor = 0, step = 1;
    float d[3] = {0, 0, 0};  // float(dv * step): one sample's step in cells
    float scale = 1;
    const float* table = nullptr;
    int last_index = 0;
    float eps = 0;
};

// Premultiplied colour and transmittance of a composited stretch of ray.
struct Accum {
    float c[3] = {0, 0, 0};
    float t = 1;
};

// Composites lattice samples j .. j + n - 1 behind acc = (r, g, b, transmittance) and returns how
// many it took (n, or fewer when the transmittance fell below eps). `storage`: the bricks.
int compositeRun(const RunParams& p, const uint8_t* storage, int64_t j, int n, float acc[4]);
int compositeRun(const RunParams& p, const uint16_t* storage, int64_t j, int n, float acc[4]);
int compositeRun(const RunParams& p, const float* storage, int64_t j, int n, float acc[4]);

// compositeRun for a stretch that crosses slice segments: each sample behind the accumulator of
// the segment that holds it (segment k: samples [cuts[k], cuts[k + 1]), into accs[k]), from
// segment *cur on (cuts[*cur] <= j; the stretch ends by the last segment's end). The samples are
// classified in chunks across the cuts; each segment's accumulator gets exactly what
// compositeRun of its part would give it. Stops when a segment's transmittance falls below eps;
// *cur is then that segment, else the segment of the last sample. Returns how many it took.
int compositeRunCut(const RunParams& p, const uint8_t* storage, int64_t j, int n, const int64_t* cuts, size_t* cur,
                    Accum* accs);
int compositeRunCut(const RunParams& p, const uint16_t* storage, int64_t j, int n, const int64_t* cuts, size_t* cur,
                    Accum* accs);
int compositeRunCut(const RunParams& p, const float* storage, int64_t j, int n, const int64_t* cuts, size_t* cur,
                    Accum* accs);

// The instruction set the dispatch chose on this CPU ("AVX3", "AVX2", "SSE4", "EMU128", ...).
const char* compositeRunTarget();

}  // namespace ibvr::baker::detail
