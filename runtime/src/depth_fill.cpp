// runtime/src/depth_fill.cpp: see depth_fill.h. Written by hand: a two-pass distance transform over
// a small grid is not worth a dependency.
//
// The ring-by-ring definition gives each empty texel the largest code among the coded texels
// nearest to it in the chessboard metric (by induction on the ring: a texel of ring r has its
// nearest coded texels at distance r, and one king's move towards any of them is a texel of ring
// r - 1 that has it among its nearest). That is a distance transform that carries, with each
// distance, the largest code at it: the classic two raster passes (Rosenfeld and Pfaltz), a forward
// one over the upper-left neighbours and a backward one over the lower-right ones, which for the
// chessboard metric reach every texel's nearest coded texels along paths of their exact distance.
// Two passes over the grid, 4 neighbours each, instead of a queue per ring: about 6 times faster.
#include "depth_fill.h"

#include <cstddef>

namespace ibvr::runtime {

namespace {

constexpr uint32_t kFar = 0xffffffffu;  // no coded texel reached yet

// (dist, code) of texel i improved by neighbour j: nearer, or as near with a larger code.
inline void relax(uint16_t* codes, uint32_t* dist, size_t i, size_t j) {
    if (dist[j] == kFar) return;
    const uint32_t d = dist[j] + 1;
    if (d < dist[i] || (d == dist[i] && codes[j] > codes[i])) {
        dist[i] = d;
        codes[i] = codes[j];
    }
}

}  // namespace

uint32_t fillEmptyDepthCodes(uint16_t* codes, uint32_t w, uint32_t h, uint32_t* dist) {
    const size_t n = size_t(w) * h;
    bool any = false;
    for (size_t i = 0; i < n; ++i) {
        dist[i] = codes[i] ? 0 : kFar;
        any = any || codes[i];
    }
    if (!any) return 0;
    // Coded texels keep distance 0 and their code: relax never lowers a distance below 1.
    for (uint32_t y = 0; y < h; ++y)
        for (uint32_t x = 0; x < w; ++x) {
            const size_t i = size_t(y) * w + x;
            if (dist[i] == 0) continue;
            if (x > 0) relax(codes, dist, i, i - 1);
            if (y > 0) {
                const size_t up = i - w;
                if (x > 0) relax(codes, dist, i, up - 1);
                relax(codes, dist, i, up);
                if (x + 1 < w) relax(codes, dist, i, up + 1);
            }
        }
    uint32_t rings = 0;
    for (uint32_t y = h; y-- > 0;)
        for (uint32_t x = w; x-- > 0;) {
            const size_t i = size_t(y) * w + x;
            if (dist[i] == 0) continue;
            if (x + 1 < w) relax(codes, dist, i, i + 1);
            if (y + 1 < h) {
                const size_t down = i + w;
                if (x + 1 < w) relax(codes, dist, i, down + 1);
                relax(codes, dist, i, down);
                if (x > 0) relax(codes, dist, i, down - 1);
            }
            if (dist[i] > rings) rings = dist[i];
        }
    return rings;
}

}  // namespace ibvr::runtime
