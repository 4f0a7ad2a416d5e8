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

#include <ibvr/formats/asset_writer.h>

#include <algorithm>
#include <cmath>
#include <vector>

namespace ibvr::baker {
namespace {

using formats::ImageRGBA;

// The 1-D interpolation from `texels` texels to n * texels finer pixels: fine pixel i reads texels
// lo[i] and hi[i] (c0 and c0 + 1, clamped) with weights 1 - w_hi[i] and w_hi[i], at
// c = (i + 0.5) / n - 0.5 texels (c0 = floor(c), w_hi = c - c0).
struct Taps {
    std::vector<uint32_t> lo, hi;  // per fine pixel
    std::vector<double> w_hi;      // weight of hi (lo has 1 - w_hi)

    Taps(uint32_t texels, uint32_t n) : lo(size_t(texels) * n), hi(lo.size()), w_hi(lo.size()) {
        for (uint32_t i = 0; i < texels * n; ++i) {
            const double c = (double(i) + 0.5) / double(n) - 0.5;
            const double c0 = std::floor(c);
            const int64_t a = int64_t(c0);
            lo[i] = uint32_t(std::clamp<int64_t>(a, 0, int64_t(texels) - 1));
            hi[i] = uint32_t(std::clamp<int64_t>(a + 1, 0, int64_t(texels) - 1));
            w_hi[i] = c - c0;
        }
    }
};

// The least-squares fit along one axis: the normal equations A = U^T U of the interpolation.
struct Axis {
    uint32_t texels = 0, n = 1;
    Taps taps;
    // The Thomas factorisation of A: its off-diagonal, c' and the pivots.
    std::vector<double> off, cp, denom;

    Axis(uint32_t texels_, uint32_t n_) : texels(texels_), n(n_), taps(texels_, n_) {
        std::vector<double> d(texels, 0.0), e(texels, 0.0);  // e[t]: A(t, t + 1)
        for (uint32_t i = 0; i < texels * n; ++i) {
            const uint32_t lo = taps.lo[i], hi = taps.hi[i];
            const double f = taps.w_hi[i];
            if (lo == hi) {
                d[lo] += 1.0;
            } else {
                d[lo] += (1.0 - f) * (1.0 - f);
                d[hi] += f * f;
                e[lo] += (1.0 - f) * f;  // hi = lo + 1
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
            scratch[taps.lo[i]] += (1.0 - taps.w_hi[i]) * v;
            scratch[taps.hi[i]] += taps.w_hi[i] * v;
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

namespace {

// The texels of a stored key view as values over its whole frame (0 outside the crop).
std::vector<float> storedValues(const formats::KeyViewImage& k, const uint8_t* bytes) {
    std::vector<float> v(size_t(k.width) * k.height * 4, 0.0f);
    for (uint32_t y = 0; y < k.crop_h; ++y)
        for (uint32_t x = 0; x < k.crop_w; ++x)
            for (int c = 0; c < 4; ++c) {
                const uint8_t b = bytes[(size_t(y) * k.crop_w + x) * 4 + size_t(c)];
                v[((size_t(k.crop_y) + y) * k.width + k.crop_x + x) * 4 + size_t(c)] =
                    k.signed_texels ? std::max(float(int8_t(b)) / 127.0f, -1.0f) : float(b) / 255.0f;
            }
    return v;
}

// The fine pixels whose bilinear taps can reach the crop [x0, x1) x [y0, y1) of a w x h texel grid
// (n-times-finer pixels; outside them every tap reads a texel outside the crop).
struct FineRegion {
    uint32_t x0, x1, y0, y1;
};
FineRegion reach(const formats::KeyViewImage& k, uint32_t n) {
    const auto lo = [n](uint32_t t) { return t > 0 ? (t - 1) * n : 0u; };
    return {lo(k.crop_x), std::min((k.crop_x + k.crop_w + 1) * n, k.width * n), lo(k.crop_y),
            std::min((k.crop_y + k.crop_h + 1) * n, k.height * n)};
}

// The sum over the fine pixels of `r` and the four channels of (U texels - fine)^2, or of
// (U texels)^2 without `fine`: U the bilinear interpolation of the w x h texels at the centres of
// the n-times-finer pixels (edge texels clamped, as the fit and a lookup have it), per axis `tx`
// and `ty` (Taps(w, n), Taps(h, n)).
double interpolatedSquare(const std::vector<float>& texels, uint32_t w, const Taps& tx, const Taps& ty,
                          const FineRegion& r, const formats::ImageRGBA* fine) {
    const size_t fw = tx.lo.size();
    double sum = 0.0;
    for (uint32_t fy = r.y0; fy < r.y1; ++fy) {
        const float* r0 = &texels[size_t(ty.lo[fy]) * w * 4];
        const float* r1 = &texels[size_t(ty.hi[fy]) * w * 4];
        const double wy = ty.w_hi[fy];
        for (uint32_t fx = r.x0; fx < r.x1; ++fx) {
            const size_t a = size_t(tx.lo[fx]) * 4, b = size_t(tx.hi[fx]) * 4;
            const double wx = tx.w_hi[fx];
            for (int c = 0; c < 4; ++c) {
                const double top = r0[a + size_t(c)] * (1 - wx) + r0[b + size_t(c)] * wx;
                const double bot = r1[a + size_t(c)] * (1 - wx) + r1[b + size_t(c)] * wx;
                double d = top * (1 - wy) + bot * wy;
                if (fine) d -= double(fine->rgba[(size_t(fy) * fw + fx) * 4 + size_t(c)]);
                sum += d * d;
            }
        }
    }
    return sum;
}

}  // namespace

uint32_t chooseColourStep(const ImageRGBA& fine, uint32_t n, const formats::KeyViewImage& stored) {
    if (n < 2 || stored.crop_w == 0 || stored.crop_h == 0 || fine.width != stored.width * n ||
        fine.height != stored.height * n)
        return 1;
    // Both errors are sums over the same frame. The rounding's is 0 beyond the crop's reach; there
    // the resampling error is the finer render's own square (the interpolated texels are 0).
    const FineRegion r = reach(stored, n);
    double outside = 0.0;
    for (uint32_t y = 0; y < fine.height; ++y)
        for (uint32_t x = 0; x < fine.width; ++x) {
            if (y >= r.y0 && y < r.y1 && x >= r.x0 && x < r.x1) continue;
            for (int c = 0; c < 4; ++c) outside += std::pow(double(fine.rgba[(size_t(y) * fine.width + x) * 4 + c]), 2);
        }
    const Taps tx(stored.width, n), ty(stored.height, n);
    const std::vector<float> x = storedValues(stored, stored.rgba.data());
    const double budget = kAutoColourShare * (outside + interpolatedSquare(x, stored.width, tx, ty, r, &fine));
    uint32_t best = 1;
    for (uint32_t q = 2; q <= kMaxAutoColourStep; ++q) {
        std::vector<uint8_t> bytes(stored.rgba.begin(), stored.rgba.end());
        formats::quantiseColour(bytes.data(), bytes.size() / 4, q, stored.signed_texels);
        std::vector<float> d = storedValues(stored, bytes.data());
        for (size_t i = 0; i < d.size(); ++i) d[i] -= x[i];
        if (interpolatedSquare(d, stored.width, tx, ty, r, nullptr) > budget) break;
        best = q;
    }
    return best;
}

}  // namespace ibvr::baker
