// baker/src/raycast/raycast_kernel.h: the per-sample arithmetic of the ray caster's scalar paths
// (sample positions, partial-step and gradient samples, exact classification, shading). The SIMD
// inner loop (raycast_simd.h) performs these same operations lane by lane, so all reconstruct the
// same values.
#pragma once

#include "raycast_bricks.h"
#include "raycast_simd.h"

#include <algorithm>
#include <cmath>

namespace ibvr::baker::detail {

// Trilinear interpolation inside one brick at brick-local coordinates (cells). Callers keep the
// position inside [0, 8]^3 up to rounding: truncation maps -0.0001 to cell 0 and the cell index
// is capped at 7, so a position a rounding error outside the brick extrapolates by that error
// from its face instead of reading outside the brick (no float clamps in the hot loop).
// The result is in stored units: the caller multiplies by BrickedVolume::scale (1 for float bricks,
// where the product is exact).
template <typename T>
inline float trilinear(const T* brick, float x, float y, float z) {
    // Integer clamps (cmov, no branches) keep every read inside the brick whatever the input.
    const int ix = std::max(0, std::min(int(x), kBrickCells - 1));
    const int iy = std::max(0, std::min(int(y), kBrickCells - 1));
    const int iz = std::max(0, std::min(int(z), kBrickCells - 1));
    const float fx = x - float(ix), fy = y - float(iy), fz = z - float(iz);
    const T* c = brick + ix + kBrickNodes * (iy + kBrickNodes * iz);
    constexpr int kY = kBrickNodes, kZ = kBrickNodes * kBrickNodes;
    auto at = [c](int i) { return float(c[i]); };
    const float c00 = at(0) + fx * (at(1) - at(0));
    const float c10 = at(kY) + fx * (at(kY + 1) - at(kY));
    const float c01 = at(kZ) + fx * (at(kZ + 1) - at(kZ));
    const float c11 = at(kZ + kY) + fx * (at(kZ + kY + 1) - at(kZ + kY));
    const float c0 = c00 + fy * (c10 - c00);
    const float c1 = c01 + fy * (c11 - c01);
    return c0 + fz * (c1 - c0);
}

// Where a ray's lattice samples lie, the same in every kernel. The samples come in blocks of
// kFrameBlock (block = j rounded down to a multiple of kFrameBlock). Each block has a frame: the
// block's first position, computed in double, its brick b (clamped into the grid) and the position
// relative to that brick's corner, in float. Sample j lies float(j - block) steps d from there; its
// brick is the one that float position falls in (clamped into the grid) and its coordinates are
// relative to that brick. So a sample's position depends on j alone, not on where a stretch of
// bricks or a slice begins, and float positions never stray further than one block from a double.
struct SampleFrame {
    int32_t b[3];
    float l[3];
};

inline SampleFrame sampleFrame(const RunParams& p, int64_t block) {
    SampleFrame f;
    const double t = p.anchor + double(block) * p.step;
    for (int a = 0; a < 3; ++a) {
        const double x = p.ov[a] + t * p.dv[a];
        f.b[a] = std::clamp(int32_t(std::floor(x / kBrickCells)), 0, p.bricks[a] - 1);
        f.l[a] = float(x - double(f.b[a]) * kBrickCells);
    }
    return f;
}

// Sample `i` of the block (i = j - block): its brick relative to the frame's (rel) and its
// brick-local coordinates (cells).
inline void samplePosition(const SampleFrame& f, const RunParams& p, int i, int32_t rel[3], float l[3]) {
    const float fi = float(i);
    for (int a = 0; a < 3; ++a) {
        const float x = f.l[a] + fi * p.d[a];
        const int32_t b = std::max(0, std::min(int32_t(std::floor(x * 0.125f)) + f.b[a], p.bricks[a] - 1));
        rel[a] = b - f.b[a];
        l[a] = x - float(rel[a] * kBrickCells);
    }
}

// Linear interpolation in the classification table at table coordinate u. Trilinear values lie
// in [0, size-1] up to rounding; the index is capped at size-1 (whose successor is a copy). The
// cap is taken in float before the conversion, so that any u (far outside, NaN) converts without
// overflow: the same index as capping the converted int, which the SIMD loop does (its conversion
// saturates).
inline void classify(const float* table, int last_index, float u, float out[4]) {
    const float top = float(last_index);
    const int i = int(u > 0.0f ? (u < top ? u : top) : 0.0f);
    const float f = u - float(i);
    const float* e = table + 4 * i;
    for (int c = 0; c < 4; ++c) out[c] = e[c] + f * (e[c + 4] - e[c]);
}

// The headlight of ShadingParams (raycast.h) applied to one premultiplied sample e (colour and
// opacity). `g`: the gradient; `flat`: the magnitude g0 in g's units below which the sample stays
// unshaded; `d`: the ray's unit direction (light and eye both lie back along it).
inline void shadeHeadlight(const ShadingParams& sp, double flat, const double g[3], const double d[3], float e[4]) {
    const double len = std::sqrt(g[0] * g[0] + g[1] * g[1] + g[2] * g[2]);
    if (!(len > flat)) return;                         // no normal (also a NaN length): unshaded
    const double w = std::min(1.0, len / flat - 1.0);  // 0 at g0, 1 from 2 g0 on (flat 0: 1)
    const double ndl = std::min(1.0, std::fabs(g[0] * d[0] + g[1] * d[1] + g[2] * d[2]) / len);
    const double k = double(sp.ambient) + double(sp.diffuse) * ndl;
    double spec = 0.0;
    if (sp.specular > 0.0f) {
        // An integer power (VTK's default 10, most presets) by squaring: a tenth of std::pow's time.
        const double power = double(sp.specular_power);
        if (power == std::floor(power) && power <= 128.0) {
            double base = ndl, acc = 1.0;
            for (unsigned n = unsigned(power); n; n >>= 1, base *= base)
                if (n & 1u) acc *= base;
            spec = double(sp.specular) * acc;
        } else {
            spec = double(sp.specular) * std::pow(ndl, power);
        }
    }
    for (int c = 0; c < 3; ++c) e[c] = float(double(e[c]) + w * (double(e[c]) * (k - 1.0) + spec * double(e[3])));
}

}  // namespace ibvr::baker::detail
