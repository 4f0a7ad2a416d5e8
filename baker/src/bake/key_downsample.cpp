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
// the n-times-finer pixels (edge texels clamped, as Axis above and a lookup have it).
double interpolatedSquare(const std::vector<float>& texels, uint32_t w, uint32_t h, uint32_t n, const FineRegion& r,
                          const formats::ImageRGBA* fine) {
    const uint32_t fw = w * n;
    const auto taps = [&](uint32_t i, uint32_t count, uint32_t* l, uint32_t* rt, float* fr) {
        const double c = (double(i) + 0.5) / double(n) - 0.5, c0 = std::floor(c);
        *l = uint32_t(std::clamp<int64_t>(int64_t(c0), 0, int64_t(count) - 1));
        *rt = uint32_t(std::clamp<int64_t>(int64_t(c0) + 1, 0, int64_t(count) - 1));
        *fr = float(c - c0);
    };
    std::vector<uint32_t> xl(fw), xr(fw);
    std::vector<float> xf(fw);
    for (uint32_t i = r.x0; i < r.x1; ++i) taps(i, w, &xl[i], &xr[i], &xf[i]);
    double sum = 0.0;
    for (uint32_t fy = r.y0; fy < r.y1; ++fy) {
        uint32_t y0, y1;
        float ty;
        taps(fy, h, &y0, &y1, &ty);
        const float* r0 = &texels[size_t(y0) * w * 4];
        const float* r1 = &texels[size_t(y1) * w * 4];
        for (uint32_t fx = r.x0; fx < r.x1; ++fx)
            for (int c = 0; c < 4; ++c) {
                const float t = xf[fx];
                const float top = r0[xl[fx] * 4 + uint32_t(c)] * (1 - t) + r0[xr[fx] * 4 + uint32_t(c)] * t;
                const float bot = r1[xl[fx] * 4 + uint32_t(c)] * (1 - t) + r1[xr[fx] * 4 + uint32_t(c)] * t;
                double d = double(top * (1 - ty) + bot * ty);
                if (fine) d -= double(fine->rgba[(size_t(fy) * fw + fx) * 4 + size_t(c)]);
                sum += d * d;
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
    const std::vector<float> x = storedValues(stored, stored.rgba.data());
    const double budget =
        kAutoColourShare * (outside + interpolatedSquare(x, stored.width, stored.height, n, r, &fine));
    uint32_t best = 1;
    for (uint32_t q = 2; q <= kMaxAutoColourStep; ++q) {
        std::vector<uint8_t> bytes(stored.rgba.begin(), stored.rgba.end());
        formats::quantiseColour(bytes.data(), bytes.size() / 4, q, stored.signed_texels);
        std::vector<float> d = storedValues(stored, bytes.data());
        for (size_t i = 0; i < d.size(); ++i) d[i] -= x[i];
        if (interpolatedSquare(d, stored.width, stored.height, n, r, nullptr) > budget) break;
        best = q;
    }
    return best;
}

}  // namespace ibvr::baker
