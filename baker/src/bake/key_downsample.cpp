// baker/src/bake/key_downsample.cpp: supersampled key views brought down to their stored size, by a
// box filter or fitted for bilinear lookups (key_downsample.h).
//
// The runtime looks key views up bilinearly between their texels. A novel view's pixel falls at
// any sub-pixel phase of a key view, so what it can show is the bilinear interpolation of the
// stored texels there. Storing the point-sampled render (or its box-filtered supersampled render)
// and interpolating it blurs twice; storing instead the texels x whose interpolation U x is closest
// to a finer render T (n times the size, its pixels standing for the phases in between) minimises
// that error directly: x = argmin |U x - T|^2. U is separable (U = Uy (x) Ux, per axis the 1-D
// interpolation from texels to the finer pixels' centres), so the normal equations are too:
// x = Ay^-1 Uy^T T Ux Ax^-1 with A = U^T U per axis, a symmetric tridiagonal matrix (each fine pixel
// reads two neighbouring texels). Measured in docs/benchmarks.md ("Key views fitted for bilinear
// lookups"). Written by hand: a tridiagonal solve is twenty lines, and no Debian library we use has it.
#include "key_downsample.h"

#include <algorithm>
#include <cmath>
#include <vector>

namespace ibvr::baker {
namespace {

using formats::ImageRGBA;

// The 1-D interpolation from `texels` texels to n * texels finer pixels: fine pixel i reads texels
// c0 and c0 + 1 (clamped) with weights 1 - f and f, at c = (i + 0.5) / n - 0.5 texels.
struct Axis {
    uint32_t texels = 0, n = 1;
    std::vector<uint32_t> lo, hi;  // per fine pixel
    std::vector<double> w_hi;      // weight of hi (lo has 1 - w_hi)
    // The Thomas factorisation of A = U^T U: its off-diagonal, c' and the pivots.
    std::vector<double> off, cp, denom;

    Axis(uint32_t texels_, uint32_t n_) : texels(texels_), n(n_) {
        const uint32_t fine = texels * n;
        lo.resize(fine), hi.resize(fine), w_hi.resize(fine);
        std::vector<double> d(texels, 0.0), e(texels, 0.0);  // e[t]: A(t, t + 1)
        for (uint32_t i = 0; i < fine; ++i) {
            const double c = (double(i) + 0.5) / double(n) - 0.5;
            const double c0 = std::floor(c);
            const double f = c - c0;
            const int64_t a = int64_t(c0);
            lo[i] = uint32_t(std::clamp<int64_t>(a, 0, int64_t(texels) - 1));
            hi[i] = uint32_t(std::clamp<int64_t>(a + 1, 0, int64_t(texels) - 1));
            w_hi[i] = f;
            if (lo[i] == hi[i]) {
                d[lo[i]] += 1.0;
            } else {
                d[lo[i]] += (1.0 - f) * (1.0 - f);
                d[hi[i]] += f * f;
                e[lo[i]] += (1.0 - f) * f;  // hi = lo + 1
            }
        }
        // A is diagonally dominant for n >= 1 (every texel is read with weight > 1/2 by a fine
        // pixel next to it), so the factorisation needs no pivoting.
        cp.assign(texels, 0.0), denom.assign(texels, 0.0);
        for (uint32_t t = 0; t < texels; ++t) {
            const double sub = t > 0 ? e[t - 1] : 0.0;
            denom[t] = d[t] - (t > 0 ? sub * cp[t - 1] : 0.0);
            cp[t] = t + 1 < texels ? e[t] / denom[t] : 0.0;
        }
        off = std::move(e);
    }

    // rhs (texels values, strided) <- A^-1 U^T fine (fine values, strided).
    void solve(const double* fine, size_t fine_stride, double* out, size_t out_stride, double* scratch) const {
        std::fill(scratch, scratch + texels, 0.0);
        for (uint32_t i = 0; i < texels * n; ++i) {
            const double v = fine[size_t(i) * fine_stride];
            scratch[lo[i]] += (1.0 - w_hi[i]) * v;
            scratch[hi[i]] += w_hi[i] * v;
        }
        for (uint32_t t = 0; t < texels; ++t)  // forward sweep
            scratch[t] = (scratch[t] - (t > 0 ? off[t - 1] * scratch[t - 1] : 0.0)) / denom[t];
        for (uint32_t t = texels; t-- > 0;)  // back substitution
            if (t + 1 < texels) scratch[t] -= cp[t] * scratch[t + 1];
        for (uint32_t t = 0; t < texels; ++t) out[size_t(t) * out_stride] = scratch[t];
    }
};

}  // namespace

ImageRGBA fitKeyView(const ImageRGBA& image, uint32_t n) {
    ImageRGBA out;
    if (n == 0 || image.width % n || image.height % n) return out;
    out.width = image.width / n;
    out.height = image.height / n;
    out.rgba.assign(size_t(out.width) * out.height * 4, 0.0f);
    if (out.width == 0 || out.height == 0) return out;
    const Axis ax(out.width, n), ay(out.height, n);
    // Rows first (fine rows x coarse columns), then columns; one channel at a time in doubles.
    std::vector<double> fine(size_t(image.width) * image.height), half(size_t(out.width) * image.height),
        coarse(size_t(out.width) * out.height), scratch(std::max(out.width, out.height));
    for (int c = 0; c < 4; ++c) {
        for (size_t i = 0; i < fine.size(); ++i) fine[i] = double(image.rgba[i * 4 + size_t(c)]);
        for (uint32_t y = 0; y < image.height; ++y)
            ax.solve(&fine[size_t(y) * image.width], 1, &half[size_t(y) * out.width], 1, scratch.data());
        for (uint32_t x = 0; x < out.width; ++x) ay.solve(&half[x], out.width, &coarse[x], out.width, scratch.data());
        for (size_t i = 0; i < coarse.size(); ++i) out.rgba[i * 4 + size_t(c)] = float(coarse[i]);
    }
    return out;
}

void downsampleKeyView(uint32_t n, bool fit, ImageRGBA* key, std::vector<float>* depth) {
    const uint32_t w = key->width / n, h = key->height / n;
    ImageRGBA out;
    if (fit) {
        out = fitKeyView(*key, n);
    } else {
        out.width = w;
        out.height = h;
        out.rgba.assign(size_t(w) * h * 4, 0.0f);
    }
    std::vector<float> out_depth(depth ? size_t(w) * h : 0, 0.0f);
    const float inv = 1.0f / float(n * n);
    for (uint32_t y = 0; y < h; ++y)
        for (uint32_t x = 0; x < w; ++x) {
            const size_t o = size_t(y) * w + x;
            float best = -1.0f;
            for (uint32_t sy = y * n; sy < y * n + n; ++sy)
                for (uint32_t sx = x * n; sx < x * n + n; ++sx) {
                    const size_t i = size_t(sy) * key->width + sx;
                    if (!fit)
                        for (int c = 0; c < 4; ++c) out.rgba[o * 4 + size_t(c)] += key->rgba[i * 4 + size_t(c)];
                    if (depth && (*depth)[i] > 0.0f && key->rgba[i * 4 + 3] > best) {
                        best = key->rgba[i * 4 + 3];
                        out_depth[o] = (*depth)[i];
                    }
                }
            if (!fit)
                for (int c = 0; c < 4; ++c) out.rgba[o * 4 + size_t(c)] *= inv;
            else if (depth && !(out.rgba[o * 4 + 3] > 0.5f / 127.0f))
                out_depth[o] = 0.0f;
        }
    *key = std::move(out);
    if (depth) *depth = std::move(out_depth);
}

}  // namespace ibvr::baker
