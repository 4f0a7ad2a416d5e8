// tests/runtime/test_filters.cpp: the key-view reconstruction filters (bilinear by default,
// Catmull-Rom bicubic with IBVR_DRAW_CUBIC) against closed forms, rendered with EGL, headless. One
// orthographic key view looks straight down at the quad z = 0 (16 x 16 texels over [-1, 1]^2), so
// every novel pixel shows exactly that view filtered at the point where its ray meets the quad: a
// sharp edge magnified 4 x, and a checkerboard of translucent premultiplied colours seen
// obliquely, each compared with a reference filter computed here on the key view's bytes. The two
// filters' expected images differ by far more than the tolerance, so neither can silently fall
// back to the other. Also: no filter makes a colour brighter than its opacity allows (rgb <= alpha,
// the premultiplied invariant), at an edge where the cubic's negative lobes overshoot; and an
// opaque red disc blended from three key views over a white host framebuffer keeps full red at
// every pixel of its silhouette (colour and opacity filtered, blended and composited alike: no dark
// or bright fringe), with each compositing path. And where the key view is minified, the footprint
// filter (four bilinear taps, the default there) against its closed form, and IBVR_DRAW_NO_MINIFY
// against the bilinear one, on a checkerboard of single texels that one tap aliases.
#include "runtime_test_util.h"

#include <gtest/gtest.h>

#include <cmath>

using namespace ibvr::test;

namespace {

constexpr uint32_t kKeySize = 16;  // texels per side of the key view, 2 / 16 world units each

const Camera kKey = makeCamera({0, 0, 3}, {0, 0, 0}, {0, 1, 0}, 0, kKeySize, kKeySize, 2.0);

using Shade = std::function<std::array<uint8_t, 4>(double x, double y)>;

// The key view's bytes (row 0 at the top, y = +1), as makeQuadAsset stores them.
std::vector<uint8_t> keyTexels(const Shade& shade, uint32_t n = kKeySize) {
    std::vector<uint8_t> t(size_t(n) * n * 4);
    for (uint32_t j = 0; j < n; ++j)
        for (uint32_t i = 0; i < n; ++i) {
            const double x = -1 + (i + 0.5) * 2.0 / n, y = 1 - (j + 0.5) * 2.0 / n;
            const auto p = shade(x, y);
            std::copy(p.begin(), p.end(), &t[(size_t(j) * n + i) * 4]);
        }
    return t;
}

// Catmull-Rom weights of the taps at -1, 0, 1, 2 for a fraction f in [0, 1).
std::array<double, 4> catmullRom(double f) {
    return {f * (-0.5 + f * (1.0 - 0.5 * f)), 1.0 + f * f * (-2.5 + 1.5 * f), f * (0.5 + f * (2.0 - 1.5 * f)),
            f * f * (-0.5 + 0.5 * f)};
}

// The key view filtered at texel coordinates (u, v) (texel centres at integers; outside the view:
// transparent, as the slot's border is), in [0, 1] per channel, clamped as the shader clamps the
// cubic (0 <= rgb <= a <= 1).
std::array<double, 4> reference(const std::vector<uint8_t>& t, double u, double v, bool cubic, uint32_t n = kKeySize,
                                bool signed_texels = false) {
    const double fu = std::floor(u), fv = std::floor(v);
    const int iu = int(fu), iv = int(fv);
    std::array<double, 4> wu{}, wv{};
    int first = 0, taps = 2;
    if (cubic) {
        wu = catmullRom(u - fu), wv = catmullRom(v - fv), first = -1, taps = 4;
    } else {
        wu = {1 - (u - fu), u - fu, 0, 0}, wv = {1 - (v - fv), v - fv, 0, 0};
    }
    std::array<double, 4> r{};
    for (int b = 0; b < taps; ++b)
        for (int a = 0; a < taps; ++a) {
            const int x = iu + first + a, y = iv + first + b;
            if (x < 0 || y < 0 || x >= int(n) || y >= int(n)) continue;
            for (int c = 0; c < 4; ++c) {
                const uint8_t byte = t[(size_t(y) * n + x) * 4 + c];
                r[c] += wu[a] * wv[b] * (signed_texels ? std::max(int8_t(byte) / 127.0, -1.0) : byte / 255.0);
            }
        }
    r[3] = std::clamp(r[3], 0.0, 1.0);
    for (int c = 0; c < 3; ++c) r[c] = std::clamp(r[c], 0.0, r[3]);
    return r;
}

struct Expected {
    std::vector<uint8_t> rgba;
    std::vector<uint8_t> mask;  // pixels checked: their rays meet the quad well inside the view
};

Expected expected(const Camera& c, const std::vector<uint8_t>& texels, bool cubic, bool signed_texels = false) {
    Expected e;
    e.rgba.assign(size_t(c.width) * c.height * 4, 0);
    e.mask.assign(size_t(c.width) * c.height, 0);
    for (uint32_t j = 0; j < c.height; ++j)
        for (uint32_t i = 0; i < c.width; ++i) {
            double hit[3];
            if (!pixelHitsPlaneZ0(c, i + 0.5, j + 0.5, hit) || std::max(std::fabs(hit[0]), std::fabs(hit[1])) > 0.7)
                continue;
            const double u = (hit[0] + 1) * kKeySize / 2 - 0.5, v = (1 - hit[1]) * kKeySize / 2 - 0.5;
            const auto r = reference(texels, u, v, cubic, kKeySize, signed_texels);
            const size_t q = size_t(j) * c.width + i;
            e.mask[q] = 1;
            for (int ch = 0; ch < 4; ++ch) e.rgba[q * 4 + ch] = uint8_t(std::lround(r[ch] * 255));
        }
    return e;
}

// How many checked pixels differ by more than `tol` in some channel; `worst`: the largest difference.
size_t countOver(const std::vector<uint8_t>& got, const Expected& e, int tol, int* worst, size_t* checked) {
    size_t over = 0;
    *worst = 0;
    *checked = 0;
    for (size_t q = 0; q < e.mask.size(); ++q) {
        if (!e.mask[q]) continue;
        ++*checked;
        int m = 0;
        for (int c = 0; c < 4; ++c) m = std::max(m, std::abs(int(got[q * 4 + c]) - int(e.rgba[q * 4 + c])));
        *worst = std::max(*worst, m);
        over += m > tol;
    }
    return over;
}

// Renders `novel` with both filters and checks each against its closed form (at most 1% of the
// checked pixels beyond `tol`: 8-bit texture-filter weights), after checking that the two closed
// forms differ by more than `apart` at `min_apart` of the pixels or more.
void checkFilters(const Shade& shade, const Camera& novel, int tol, int apart, double min_apart) {
    const std::vector<uint8_t> texels = keyTexels(shade);
    AssetPtr asset =
        openAsset(encode(makeQuadAsset({kKey}, [&](uint32_t, const double* hit) { return shade(hit[0], hit[1]); })));
    ASSERT_TRUE(asset);
    RendererPtr r = makeRenderer(asset.get());
    ASSERT_TRUE(r);
    const Expected lin = expected(novel, texels, false), cub = expected(novel, texels, true);
    int worst = 0;
    size_t checked = 0;
    const size_t differ = countOver(lin.rgba, cub, apart, &worst, &checked);
    ASSERT_GT(checked, 400u);
    EXPECT_GE(double(differ), min_apart * double(checked)) << "the two filters' closed forms are too alike to tell";
    for (const bool cubic : {false, true}) {
        const RenderResult out = renderFlags(r.get(), asset.get(), novel, cubic ? IBVR_DRAW_CUBIC : 0);
        ASSERT_EQ(out.result, IBVR_SUCCESS);
        const size_t over = countOver(out.pixels, cubic ? cub : lin, tol, &worst, &checked);
        EXPECT_LE(double(over), 0.01 * double(checked))
            << (cubic ? "cubic" : "bilinear") << ": " << over << " of " << checked << " pixels off, worst " << worst;
        // The other filter's closed form does not match.
        const size_t other = countOver(out.pixels, cubic ? lin : cub, tol, &worst, &checked);
        EXPECT_GE(double(other), 0.5 * double(differ)) << (cubic ? "cubic" : "bilinear") << " looks like the other";
        for (size_t q = 0; q < out.pixels.size(); q += 4)
            for (int c = 0; c < 3; ++c)
                ASSERT_LE(out.pixels[q + c], out.pixels[q + 3])
                    << (cubic ? "cubic" : "bilinear") << ": pixel " << q / 4 << " brighter than its alpha";
    }
}

TEST_F(GlTest, FiltersMatchTheirClosedFormsAcrossASharpEdge) {
    // Opaque white left of x = 0, opaque dark grey right of it, magnified 4x at the key's own pose:
    // pixel centres fall at texel phases 1/8, 3/8, 5/8, 7/8.
    const Shade edge = [](double x, double) {
        return x < 0 ? std::array<uint8_t, 4>{255, 255, 255, 255} : std::array<uint8_t, 4>{40, 40, 40, 255};
    };
    const Camera novel = makeCamera({0, 0, 3}, {0, 0, 0}, {0, 1, 0}, 0, 4 * kKeySize, 4 * kKeySize, 2.0);
    // Beside the edge the closed forms differ by up to 0.06 of the contrast (about 13 levels).
    checkFilters(edge, novel, 2, 6, 0.06);
}

TEST_F(GlTest, FiltersMatchTheirClosedFormsOnAnObliqueCheckerboard) {
    // 2 x 2-texel cells of two translucent premultiplied colours, seen from 30 degrees off the key.
    // The first is as red as its opacity allows (r = a), so a negative lobe on the second (r < a)
    // makes r > a unless the filter clamps.
    const Shade board = [](double x, double y) {
        const bool odd = (int(std::floor((x + 1) * 4)) + int(std::floor((y + 1) * 4))) % 2;
        return odd ? std::array<uint8_t, 4>{200, 30, 30, 200} : std::array<uint8_t, 4>{0, 20, 60, 80};
    };
    const Camera novel = makeCamera({1.2, -0.9, 2.4}, {0, 0, 0}, {0, 1, 0}, 40, 64, 64);
    checkFilters(board, novel, 3, 6, 0.2);
}

TEST_F(GlTest, NoFringeAtSilhouettesOverAWhiteBackground) {
    // Premultiplied red over white is (1, 1 - a, 1 - a) for any coverage a: red stays 255 and green
    // equals blue wherever the silhouette is filtered, blended or composited. Filtering straight
    // colours, or multiplying by alpha twice anywhere, makes the silhouette's red fall (a dark fringe);
    // blending colour and opacity with different weights makes green and blue differ from 1 - a.
    const auto disc = [](uint32_t, const double* hit) {
        return hit[0] * hit[0] + hit[1] * hit[1] < 0.36 ? std::array<uint8_t, 4>{255, 0, 0, 255}
                                                        : std::array<uint8_t, 4>{0, 0, 0, 0};
    };
    const auto cams = threeCameras(40, 40);
    AssetPtr asset = openAsset(encode(makeQuadAsset(cams, disc)));
    ASSERT_TRUE(asset);
    RendererPtr r = makeRenderer(asset.get());
    ASSERT_TRUE(r);
    // Between the key views, magnified so that the silhouette spans several pixels.
    const Camera novel = makeCamera({0.4, -0.5, 3.8}, {0, 0, 0}, {0, 1, 0}, 30, 96, 96);
    for (const uint32_t flags : {0u, uint32_t(IBVR_DRAW_CUBIC), uint32_t(IBVR_DRAW_ALL_LAYERS),
                                 uint32_t(IBVR_DRAW_CUBIC | IBVR_DRAW_ALL_LAYERS)}) {
        const RenderResult over_white = renderWith(r.get(), asset.get(), novel, {1, 1, 1, 1}, flags);
        ASSERT_EQ(over_white.result, IBVR_SUCCESS);
        const std::vector<uint8_t>& px = over_white.pixels;
        size_t edge = 0, red = 0;
        for (size_t q = 0; q < px.size(); q += 4) {
            const int g = px[q + 1], b = px[q + 2];
            red += g < 128;
            if (g < 8 || g > 247) continue;  // inside the disc or outside it
            ++edge;
            EXPECT_GE(px[q], 253) << "flags " << flags << ": pixel " << q / 4 << " red " << int(px[q]) << " (fringe)";
            EXPECT_LE(std::abs(g - b), 2)
                << "flags " << flags << ": pixel " << q / 4 << " green " << g << " blue " << b;
        }
        EXPECT_GT(red, 1000u) << "flags " << flags << ": the disc is drawn";
        EXPECT_GT(edge, 40u) << "flags " << flags << ": its silhouette is filtered over several pixels";
    }
}

// The footprint filter's closed form: the mean of four bilinear taps `o` texels from (u, v) along
// each axis of the key view (shaders.cpp, lookupFootprint); o = 0 is the bilinear lookup itself.
std::array<double, 4> footprintReference(const std::vector<uint8_t>& t, uint32_t n, double u, double v, double o) {
    if (o == 0) return reference(t, u, v, false, n);
    std::array<double, 4> r{};
    for (const double du : {-o, o})
        for (const double dv : {-o, o}) {
            const auto q = reference(t, u + du, v + dv, false, n);
            for (int c = 0; c < 4; ++c) r[c] += q[c] / 4;
        }
    return r;
}

TEST_F(GlTest, MinifiedKeyViewsAreFilteredOverEachPixelsFootprint) {
    // Checkerboards of two translucent premultiplied colours in a 256^2 key view over [-1, 1]^2:
    // one bilinear tap per pixel of a smaller image picks cells by its phase (moire); the footprint
    // filter's four taps average them. Orthographic novel views straight down, turned 17 degrees
    // about the view axis (pixel centres at every phase of the key grid): pixels 2.6 key texels wide
    // over single-texel cells, and 5.2 texels wide (past the largest footprint the filter covers, 4
    // texels, so its taps stay 1 texel out) over cells of 2 texels, which those taps cancel.
    constexpr uint32_t kN = 256;
    const Camera key = makeCamera({0, 0, 3}, {0, 0, 0}, {0, 1, 0}, 0, kN, kN, 2.0);
    const double key_texel = 2.0 / kN;
    for (const auto& [texels_per_pixel, cell] : {std::pair{2.6, 1}, std::pair{5.2, 2}}) {
        const Shade board = [cell = cell](double x, double y) {
            const bool odd = (int(std::floor((x + 1) * kN / 2 / cell)) + int(std::floor((y + 1) * kN / 2 / cell))) % 2;
            return odd ? std::array<uint8_t, 4>{200, 30, 30, 200} : std::array<uint8_t, 4>{0, 60, 120, 140};
        };
        const std::vector<uint8_t> texels = keyTexels(board, kN);
        AssetPtr asset =
            openAsset(encode(makeQuadAsset({key}, [&](uint32_t, const double* hit) { return board(hit[0], hit[1]); })));
        ASSERT_TRUE(asset);
        RendererPtr r = makeRenderer(asset.get());
        ASSERT_TRUE(r);
        const uint32_t size = 96;
        const double height = texels_per_pixel * key_texel * size, turn = 17 * 3.14159265358979 / 180;
        const Camera novel =
            makeCamera({0, 0, 3}, {0, 0, 0}, {std::sin(turn), std::cos(turn), 0}, 0, size, size, height);
        const double o = 0.25 * std::min(texels_per_pixel, 4.0);
        Expected foot, lin;
        for (Expected* e : {&foot, &lin}) {
            e->rgba.assign(size_t(size) * size * 4, 0);
            e->mask.assign(size_t(size) * size, 0);
        }
        size_t checked = 0, apart = 0;
        for (uint32_t j = 0; j < size; ++j)
            for (uint32_t i = 0; i < size; ++i) {
                double hit[3];
                if (!pixelHitsPlaneZ0(novel, i + 0.5, j + 0.5, hit) ||
                    std::max(std::fabs(hit[0]), std::fabs(hit[1])) > 0.8)
                    continue;
                const double u = (hit[0] + 1) * kN / 2 - 0.5, v = (1 - hit[1]) * kN / 2 - 0.5;
                const size_t q = size_t(j) * size + i;
                const auto f = footprintReference(texels, kN, u, v, o), l = footprintReference(texels, kN, u, v, 0);
                int d = 0;
                for (int c = 0; c < 4; ++c) {
                    foot.rgba[q * 4 + c] = uint8_t(std::lround(f[c] * 255));
                    lin.rgba[q * 4 + c] = uint8_t(std::lround(l[c] * 255));
                    d = std::max(d, std::abs(int(foot.rgba[q * 4 + c]) - int(lin.rgba[q * 4 + c])));
                }
                foot.mask[q] = lin.mask[q] = 1;
                ++checked;
                apart += d > 12;
            }
        ASSERT_GT(checked, 1500u);
        EXPECT_GE(double(apart), 0.3 * double(checked)) << "one tap and four must differ to be told apart";
        for (const bool no_minify : {false, true}) {
            const RenderResult out = renderFlags(r.get(), asset.get(), novel, no_minify ? IBVR_DRAW_NO_MINIFY : 0);
            ASSERT_EQ(out.result, IBVR_SUCCESS);
            int worst = 0;
            size_t n = 0;
            const size_t over = countOver(out.pixels, no_minify ? lin : foot, 3, &worst, &n);
            EXPECT_LE(double(over), 0.01 * double(n))
                << texels_per_pixel << " texels per pixel, " << (no_minify ? "IBVR_DRAW_NO_MINIFY" : "footprint")
                << ": " << over << " of " << n << " pixels off, worst " << worst;
            const size_t other = countOver(out.pixels, no_minify ? foot : lin, 3, &worst, &n);
            EXPECT_GE(double(other), 0.5 * double(apart)) << texels_per_pixel << ": looks like the other filter";
            // IBVR_DRAW_CUBIC does not apply where the footprint filter does.
            if (!no_minify) {
                const RenderResult cubic = renderFlags(r.get(), asset.get(), novel, IBVR_DRAW_CUBIC);
                ASSERT_EQ(cubic.result, IBVR_SUCCESS);
                EXPECT_EQ(cubic.pixels, out.pixels) << texels_per_pixel;
            }
        }
    }
}

TEST_F(GlTest, SignedKeyViewsAreReadSignedAndClampedAfterTheBlend) {
    // A fitted key view (ibvr-bake bake --downsample fit) stores s8 texels, value s / 127: stripes
    // 2 texels wide of a bright translucent colour and of the small negative values a fit leaves
    // beside an edge, magnified 4 x at the key's own pose. Bilinear between them must cross zero
    // (read as unsigned, -30 would be 226 / 255) and be clamped to a valid premultiplied colour
    // after the blend. IBVR_DRAW_CUBIC does not apply to signed views.
    const auto s8 = [](int v) { return uint8_t(int8_t(v)); };
    const Shade stripes = [&](double x, double) {
        const bool bright = int(std::floor((x + 1) * kKeySize / 4)) % 2 == 0;
        return bright ? std::array<uint8_t, 4>{s8(110), s8(70), s8(20), s8(120)}
                      : std::array<uint8_t, 4>{s8(-30), s8(-12), s8(5), s8(-20)};
    };
    const std::vector<uint8_t> texels = keyTexels(stripes);
    ibvr::formats::AssetData data =
        makeQuadAsset({kKey}, [&](uint32_t, const double* hit) { return stripes(hit[0], hit[1]); });
    for (ibvr::formats::KeyViewImage& k : data.key_views) k.signed_texels = true;
    AssetPtr asset = openAsset(encode(data));
    ASSERT_TRUE(asset);
    RendererPtr r = makeRenderer(asset.get());
    ASSERT_TRUE(r);
    const Camera novel = makeCamera({0, 0, 3}, {0, 0, 0}, {0, 1, 0}, 0, 4 * kKeySize, 4 * kKeySize, 2.0);
    const Expected want = expected(novel, texels, false, true), as_unsigned = expected(novel, texels, false, false);
    int worst = 0;
    size_t checked = 0;
    const size_t differ = countOver(want.rgba, as_unsigned, 12, &worst, &checked);
    ASSERT_GT(checked, 1000u);
    ASSERT_GE(double(differ), 0.5 * double(checked)) << "signed and unsigned readings must differ to be told apart";
    size_t zero_alpha = 0, partial = 0;  // pixels the clamp sets to 0, pixels between 0 and the bright stripe
    for (size_t q = 0; q < want.mask.size(); ++q)
        if (want.mask[q])
            zero_alpha += want.rgba[q * 4 + 3] == 0, partial += want.rgba[q * 4 + 3] > 0 && want.rgba[q * 4 + 3] < 200;
    ASSERT_GT(zero_alpha, checked / 5);
    ASSERT_GT(partial, checked / 10);
    for (const uint32_t flags : {0u, uint32_t(IBVR_DRAW_CUBIC)}) {
        const RenderResult out = renderFlags(r.get(), asset.get(), novel, flags);
        ASSERT_EQ(out.result, IBVR_SUCCESS);
        const size_t over = countOver(out.pixels, want, 2, &worst, &checked);
        EXPECT_LE(double(over), 0.01 * double(checked)) << (flags ? "IBVR_DRAW_CUBIC" : "bilinear") << ": " << over
                                                        << " of " << checked << " pixels off, worst " << worst;
        for (size_t q = 0; q < out.pixels.size(); q += 4)
            for (int c = 0; c < 3; ++c) ASSERT_LE(out.pixels[q + c], out.pixels[q + 3]) << "pixel " << q / 4;
    }
}

}  // namespace
