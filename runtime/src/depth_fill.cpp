// runtime/src/depth_fill.cpp: see depth_fill.h. Written by hand: a two-pass distance transform over
// a small grid is not worth a dependency.
//
// The ring-by-ring definition gives each empty block the largest code among the coded blocks
// nearest to it in the chessboard metric (by induction on the ring: a block of ring r has its
// nearest coded blocks at distance r, and one king's move towards any of them is a block of ring
// r - 1 that has it among its nearest). That is a distance transform that carries, with each
// distance, the largest code at it: the classic two raster passes (Rosenfeld and Pfaltz), a forward
// one over the upper-left neighbours and a backward one over the lower-right ones, which for the
// chessboard metric reach every block's nearest coded blocks along paths of their exact distance.
//
// Each block's (distance, code) is one key, distance * 2^16 + (0xffff - code), so that "nearer, or
// as near with a larger code" is the smaller key and one step costs + 2^16: a relaxation is a min.
// Each pass does a row in two sweeps: the three neighbours in the row before (independent across
// the row, so the compiler vectorises it), then the one before in the same row (a running min,
// 4 blocks per carried min).
//
// Blocks rather than texels: the fill takes less than half the time for a few hundredths of a dB
// (docs/benchmarks.md, "Filling texels without depth"; bench_runtime BM_DepthFill times it).
#include "depth_fill.h"

#include <algorithm>
#include <cstddef>
#include <cstdint>

namespace ibvr::runtime {

namespace {

constexpr uint32_t kStep = 1u << 16;
// No coded block reached yet. Keys only ever decrease from here, so key + kStep cannot overflow;
// reached blocks have keys below 2^16 * 2^14 < kFar (grid sides < 2^15 texels).
constexpr uint32_t kFar = 0x80000000u;

// row[x] = min(row[x], min(prev[x-1], prev[x], prev[x+1]) + one step), over the row's width w.
void relaxFromRow(uint32_t* row, const uint32_t* prev, uint32_t w) {
    if (w == 1) {
        row[0] = std::min(row[0], prev[0] + kStep);
        return;
    }
    row[0] = std::min(row[0], std::min(prev[0], prev[1]) + kStep);
    for (uint32_t x = 1; x + 1 < w; ++x)
        row[x] = std::min(row[x], std::min(std::min(prev[x - 1], prev[x]), prev[x + 1]) + kStep);
    row[w - 1] = std::min(row[w - 1], std::min(prev[w - 2], prev[w - 1]) + kStep);
}

// row[x] = min over j <= x of row[j] + (x - j) steps, as x steps + the running min of row[j] - j
// steps: the carried dependency is one min per 4 texels.
void forwardScan(uint32_t* row, uint32_t w) {
    int64_t run = INT64_MAX;
    uint32_t x = 0;
    for (; x + 4 <= w; x += 4) {
        const int64_t s = int64_t(x) * kStep;
        const int64_t a = int64_t(row[x]) - s, b = std::min(a, int64_t(row[x + 1]) - s - kStep);
        const int64_t c = std::min(b, int64_t(row[x + 2]) - s - 2 * kStep);
        const int64_t d = std::min(c, int64_t(row[x + 3]) - s - 3 * kStep);
        row[x] = uint32_t(std::min(run, a) + s);
        row[x + 1] = uint32_t(std::min(run, b) + s + kStep);
        row[x + 2] = uint32_t(std::min(run, c) + s + 2 * kStep);
        row[x + 3] = uint32_t(std::min(run, d) + s + 3 * kStep);
        run = std::min(run, d);
    }
    for (; x < w; ++x) {
        run = std::min(run, int64_t(row[x]) - int64_t(x) * kStep);
        row[x] = uint32_t(run + int64_t(x) * kStep);
    }
}

// row[x] = min over j >= x of row[j] + (j - x) steps (forwardScan mirrored).
void backwardScan(uint32_t* row, uint32_t w) {
    int64_t run = INT64_MAX;
    uint32_t x = w;
    for (; x >= 4; x -= 4) {
        const int64_t s = int64_t(x - 1) * kStep;  // texel x - 1 is the first of this block
        const int64_t a = int64_t(row[x - 1]) + s, b = std::min(a, int64_t(row[x - 2]) + s - kStep);
        const int64_t c = std::min(b, int64_t(row[x - 3]) + s - 2 * kStep);
        const int64_t d = std::min(c, int64_t(row[x - 4]) + s - 3 * kStep);
        row[x - 1] = uint32_t(std::min(run, a) - s);
        row[x - 2] = uint32_t(std::min(run, b) - s + kStep);
        row[x - 3] = uint32_t(std::min(run, c) - s + 2 * kStep);
        row[x - 4] = uint32_t(std::min(run, d) - s + 3 * kStep);
        run = std::min(run, d);
    }
    for (; x-- > 0;) {
        run = std::min(run, int64_t(row[x]) + int64_t(x) * kStep);
        row[x] = uint32_t(run - int64_t(x) * kStep);
    }
}

// The two passes over a bw x bh grid of keys; returns the largest distance.
uint32_t transform(uint32_t* key, uint32_t bw, uint32_t bh) {
    for (uint32_t y = 0; y < bh; ++y) {
        uint32_t* row = key + size_t(y) * bw;
        if (y > 0) relaxFromRow(row, row - bw, bw);
        forwardScan(row, bw);
    }
    uint32_t far_key = 0;
    for (uint32_t y = bh; y-- > 0;) {
        uint32_t* row = key + size_t(y) * bw;
        if (y + 1 < bh) relaxFromRow(row, row + bw, bw);
        backwardScan(row, bw);
        for (uint32_t x = 0; x < bw; ++x) far_key = std::max(far_key, row[x]);
    }
    return far_key / kStep;
}

template <typename Code>
uint32_t fillCodes(Code* codes, uint32_t w, uint32_t h, uint32_t* key) {
    if (w == 0 || h == 0 || w >= 0x8000 || h >= 0x8000) return 0;
    const uint32_t bw = (w + 1) / 2, bh = (h + 1) / 2;
    Code any = 0;
    for (uint32_t by = 0; by < bh; ++by) {
        const Code* r0 = codes + size_t(2 * by) * w;
        const Code* r1 = 2 * by + 1 < h ? r0 + w : r0;
        uint32_t* k = key + size_t(by) * bw;
        for (uint32_t bx = 0; bx < w / 2; ++bx) {
            const Code c = std::max(std::max(r0[2 * bx], r0[2 * bx + 1]), std::max(r1[2 * bx], r1[2 * bx + 1]));
            any |= c;
            k[bx] = c ? uint32_t(0xffff - c) : kFar;
        }
        if (w & 1) {
            const Code c = std::max(r0[w - 1], r1[w - 1]);
            any |= c;
            k[bw - 1] = c ? uint32_t(0xffff - c) : kFar;
        }
    }
    if (!any) return 0;
    const uint32_t rings = transform(key, bw, bh);
    for (uint32_t y = 0; y < h; ++y) {
        Code* row = codes + size_t(y) * w;
        const uint32_t* k = key + size_t(y / 2) * bw;
        for (uint32_t x = 0; x < w; ++x) {
            const Code fill = Code(0xffff - (k[x / 2] & 0xffff));
            row[x] = row[x] ? row[x] : fill;
        }
    }
    return rings;
}

}  // namespace

uint32_t fillEmptyDepthCodes(uint16_t* codes, uint32_t w, uint32_t h, uint32_t* scratch) {
    return fillCodes(codes, w, h, scratch);
}
uint32_t fillEmptyDepthCodes(uint8_t* codes, uint32_t w, uint32_t h, uint32_t* scratch) {
    return fillCodes(codes, w, h, scratch);
}

}  // namespace ibvr::runtime
