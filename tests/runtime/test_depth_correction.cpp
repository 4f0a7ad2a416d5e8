// tests/runtime/test_depth_correction.cpp: depth-corrected key-view lookups (EGL, headless) against
// closed forms. The proxy is the quad z = 0; the key views show a smooth pattern lying on the plane
// z = -kDepth behind it, and their depth planes say so. Seen from an oblique camera, the corrected
// draw must show the pattern where the eye's rays meet z = -kDepth; with IBVR_DRAW_NO_DEPTH_CORRECTION
// (or without depth planes) each key view is sampled where the ray meets the proxy, which for key
// views looking straight down shows the pattern where the rays meet z = 0. Also: an asset without
// depth planes draws the same bytes as the flag, the GL state comes back, a texture cap of a tenth
// gives the same images, views without a depth plane mixed with views with one, every view-count
// program giving the 9-view program's bytes, and content that ends inside the proxy.
#include "deep_asset.h"
#include "runtime_test_util.h"

#include <gtest/gtest.h>

#include <cstring>

using namespace ibvr::test;
namespace formats = ibvr::formats;

namespace {

// Orthographic key views looking straight down (distinct centres, so distinct cameras).
std::vector<Camera> downCameras() {
    return {makeCamera({0, 0, 3}, {0, 0, 0}, {0, 1, 0}, 0, 64, 64, 2.6),
            makeCamera({0.15, 0, 3}, {0.15, 0, 0}, {0, 1, 0}, 0, 64, 64, 2.6),
            makeCamera({0, 0.15, 3}, {0, 0.15, 0}, {0, 1, 0}, 0, 64, 64, 2.6)};
}

const Camera kOblique = makeCamera({1.6, -1.1, 3.0}, {0, 0, -0.2}, {0, 1, 0}, 34, 64, 64);

// Expected image of `c`: the pattern where each pixel's ray meets z = plane_z. Pixels whose rays
// meet z = 0 or z = -kDepth outside |x|, |y| <= 0.85 (edges of the content) are not checked.
struct Expected {
    std::vector<uint8_t> rgba;
    std::vector<uint8_t> mask;
};

Expected expectedImage(const Camera& c, double plane_z) {
    Expected e;
    e.rgba.assign(size_t(c.width) * c.height * 4, 0);
    e.mask.assign(size_t(c.width) * c.height, 0);
    for (uint32_t j = 0; j < c.height; ++j)
        for (uint32_t i = 0; i < c.width; ++i) {
            double p[3], x[3], at[3];
            if (!pixelHitsPlaneZ(c, i + 0.5, j + 0.5, 0, p) || !pixelHitsPlaneZ(c, i + 0.5, j + 0.5, -kDepth, x) ||
                !pixelHitsPlaneZ(c, i + 0.5, j + 0.5, plane_z, at))
                continue;
            if (std::max({std::fabs(p[0]), std::fabs(p[1]), std::fabs(x[0]), std::fabs(x[1])}) > 0.85) continue;
            const size_t q = size_t(j) * c.width + i;
            e.mask[q] = 1;
            const auto rgba = patternAt(at[0], at[1]);
            std::copy(rgba.begin(), rgba.end(), &e.rgba[q * 4]);
        }
    return e;
}

// Largest difference over the checked pixels and how many exceed `tol`.
int maskedDiff(const std::vector<uint8_t>& got, const Expected& e, int tol, size_t* over, size_t* checked) {
    int m = 0;
    *over = *checked = 0;
    for (size_t q = 0; q < e.mask.size(); ++q) {
        if (!e.mask[q]) continue;
        ++*checked;
        int pm = 0;
        for (int c = 0; c < 4; ++c) pm = std::max(pm, std::abs(int(got[q * 4 + c]) - int(e.rgba[q * 4 + c])));
        if (pm > tol) ++*over;
        m = std::max(m, pm);
    }
    return m;
}

constexpr int kTol = 10;  // bilinear key-view sampling of the pattern and 8-bit rounding

TEST(DepthCorrectionClosedForm, TheTwoExpectedImagesDiffer) {
    // Guards the tests below: the oblique camera sees the pattern shifted by about half a period.
    const Expected deep = expectedImage(kOblique, -kDepth), flat = expectedImage(kOblique, 0);
    size_t over = 0, checked = 0;
    maskedDiff(flat.rgba, deep, 60, &over, &checked);
    EXPECT_GT(checked, 600u);
    EXPECT_GT(over, checked / 3);
}

TEST_F(GlTest, CorrectedLookupsShowTheContentWhereTheEyeRaysMeetIt) {
    const auto cams = downCameras();
    AssetPtr asset = openAsset(encode(makeDeepAsset(cams)));
    ASSERT_TRUE(asset);
    RendererPtr r = makeRenderer(asset.get());
    ASSERT_TRUE(r);
    const RenderResult on = renderFlags(r.get(), asset.get(), kOblique, 0);
    const RenderResult off = renderFlags(r.get(), asset.get(), kOblique, IBVR_DRAW_NO_DEPTH_CORRECTION);
    ASSERT_EQ(on.result, IBVR_SUCCESS);
    ASSERT_EQ(off.result, IBVR_SUCCESS);
    size_t over = 0, checked = 0;
    const Expected deep = expectedImage(kOblique, -kDepth), flat = expectedImage(kOblique, 0);
    int m = maskedDiff(on.pixels, deep, kTol, &over, &checked);
    EXPECT_EQ(over, 0u) << "corrected: max diff " << m << " over " << checked << " pixels";
    m = maskedDiff(off.pixels, flat, kTol, &over, &checked);
    EXPECT_EQ(over, 0u) << "IBVR_DRAW_NO_DEPTH_CORRECTION: max diff " << m << " over " << checked << " pixels";
}

// The bicubic programs walk the depth planes as the bilinear ones do: the smooth pattern, where
// both filters agree to within the tolerance, shows where the eye's rays meet it.
TEST_F(GlTest, CubicCorrectedLookupsShowTheContentWhereTheEyeRaysMeetIt) {
    AssetPtr asset = openAsset(encode(makeDeepAsset(downCameras())));
    ASSERT_TRUE(asset);
    RendererPtr r = makeRenderer(asset.get());
    ASSERT_TRUE(r);
    const RenderResult on = renderFlags(r.get(), asset.get(), kOblique, IBVR_DRAW_CUBIC);
    const RenderResult off =
        renderFlags(r.get(), asset.get(), kOblique, IBVR_DRAW_CUBIC | IBVR_DRAW_NO_DEPTH_CORRECTION);
    ASSERT_EQ(on.result, IBVR_SUCCESS);
    ASSERT_EQ(off.result, IBVR_SUCCESS);
    size_t over = 0, checked = 0;
    int m = maskedDiff(on.pixels, expectedImage(kOblique, -kDepth), kTol, &over, &checked);
    EXPECT_EQ(over, 0u) << "cubic, corrected: max diff " << m << " over " << checked << " pixels";
    m = maskedDiff(off.pixels, expectedImage(kOblique, 0), kTol, &over, &checked);
    EXPECT_EQ(over, 0u) << "cubic, uncorrected: max diff " << m << " over " << checked << " pixels";
}

TEST_F(GlTest, ContentEdgesShowWhereTheEyeRaysMeetThem) {
    // The pattern ends at |x|, |y| = kEdge on z = -kDepth; the proxy (z = 0) reaches to 1. Where
    // the eye's ray (about 45 degrees off the key views) meets the proxy beyond the key views' content but the content
    // plane inside it, the key texel under the proxy point shows nothing: the walk must still go on to the content (the
    // filled depth, depth_fill.h), and a ray that meets the plane beyond the edge must come out transparent. A band
    // 0.08 wide (2 key texels) around the edge is not checked.
    constexpr double kEdge = 0.5, kBand = 0.08;
    const auto cams = downCameras();
    AssetPtr asset = openAsset(encode(makeDeepAsset(cams, {}, 8, kEdge)));
    ASSERT_TRUE(asset);
    RendererPtr r = makeRenderer(asset.get());
    ASSERT_TRUE(r);
    const Camera eye = makeCamera({2.4, -1.2, 2.4}, {0, 0, -0.2}, {0, 1, 0}, 40, 64, 64);
    const RenderResult on = renderFlags(r.get(), asset.get(), eye, 0);
    ASSERT_EQ(on.result, IBVR_SUCCESS);
    size_t checked_in = 0, checked_out = 0, wrong_in = 0, wrong_out = 0, walked_in = 0;
    int worst = 0;
    for (uint32_t j = 0; j < eye.height; ++j)
        for (uint32_t i = 0; i < eye.width; ++i) {
            double p[3], x[3];
            if (!pixelHitsPlaneZ(eye, i + 0.5, j + 0.5, 0, p) || !pixelHitsPlaneZ(eye, i + 0.5, j + 0.5, -kDepth, x) ||
                std::max(std::fabs(p[0]), std::fabs(p[1])) > 0.85)
                continue;
            const double d = std::max(std::fabs(x[0]), std::fabs(x[1]));
            if (std::fabs(d - kEdge) < kBand) continue;
            const uint8_t* got = &on.pixels[(size_t(j) * eye.width + i) * 4];
            const auto want = d < kEdge ? patternAt(x[0], x[1]) : std::array<uint8_t, 4>{0, 0, 0, 0};
            int m = 0;
            for (int c = 0; c < 4; ++c) m = std::max(m, std::abs(int(got[c]) - int(want[c])));
            worst = std::max(worst, m);
            if (d < kEdge) {
                ++checked_in;
                wrong_in += m > kTol;
                // The cases this test is about: the key texels under the proxy point show nothing.
                walked_in += std::max(std::fabs(p[0]), std::fabs(p[1])) > kEdge + 0.05;
            } else {
                ++checked_out;
                wrong_out += m > kTol;
            }
        }
    EXPECT_GT(checked_in, 200u);
    EXPECT_GT(checked_out, 200u);
    EXPECT_GT(walked_in, 50u) << "the eye must see content behind proxy points beyond the content";
    EXPECT_EQ(wrong_in, 0u) << "content: max diff " << worst << " over " << checked_in << " pixels";
    EXPECT_EQ(wrong_out, 0u) << "beyond the edge: max diff " << worst << " over " << checked_out << " pixels";
}

TEST_F(GlTest, PerspectiveTiltedKeyViewsConverge) {
    // Tilted perspective key views: the depth of z = -kDepth varies across each key image, so the
    // lookup needs the iterations; their blend must still land on the content.
    // About 25 degrees apart around the eye, so that uncorrected their samples land far apart.
    const std::vector<Camera> cams = {makeCamera({0.4, -0.3, 4.0}, {0, 0, 0}, {0, 1, 0}, 36, 64, 64),
                                      makeCamera({2.2, -0.8, 3.3}, {0, 0, 0}, {0, 1, 0}, 36, 64, 64),
                                      makeCamera({0.9, -2.2, 3.3}, {0, 0, 0}, {0, 1, 0}, 36, 64, 64),
                                      makeCamera({1.9, -1.9, 2.8}, {0, 0, 0}, {0, 1, 0}, 36, 64, 64)};
    AssetPtr asset = openAsset(encode(makeDeepAsset(cams)));
    ASSERT_TRUE(asset);
    RendererPtr r = makeRenderer(asset.get());
    ASSERT_TRUE(r);
    const Camera eye = makeCamera({1.3, -1.1, 3.4}, {0, 0, -0.2}, {0, 1, 0}, 34, 64, 64);
    const RenderResult on = renderFlags(r.get(), asset.get(), eye, 0);
    ASSERT_EQ(on.result, IBVR_SUCCESS);
    EXPECT_GT(on.stats.views_used, 1u);
    size_t over = 0, checked = 0;
    const int m = maskedDiff(on.pixels, expectedImage(eye, -kDepth), kTol, &over, &checked);
    // A few pixels (0.5% here) lie where the content the ray meets is outside some blended view's
    // image. (1.3% when the walk stopped on texels without depth; depth_fill.h.)
    EXPECT_LE(over, checked / 100) << "max diff " << m << " over " << checked << " pixels";
    // Uncorrected, the views disagree (ghosting): far from the content.
    const RenderResult off = renderFlags(r.get(), asset.get(), eye, IBVR_DRAW_NO_DEPTH_CORRECTION);
    maskedDiff(off.pixels, expectedImage(eye, -kDepth), kTol, &over, &checked);
    EXPECT_GT(over, checked / 2);
}

TEST_F(GlTest, WithoutDepthPlanesTheSameBytesAsTheFlag) {
    const auto cams = downCameras();
    const formats::AssetData deep = makeDeepAsset(cams);
    AssetPtr with = openAsset(encode(deep));
    AssetPtr without = openAsset(encode(withoutDepth(deep)));
    ASSERT_TRUE(with && without);
    ibvr_asset_info wi{}, ni{};
    ASSERT_EQ(ibvr_asset_get_info(with.get(), &wi), IBVR_SUCCESS);
    ASSERT_EQ(ibvr_asset_get_info(without.get(), &ni), IBVR_SUCCESS);
    EXPECT_EQ(ni.key_view_slot_bytes, uint64_t(66) * 66 * 4);
    EXPECT_EQ(wi.key_view_slot_bytes, uint64_t(66) * 66 * 5) << "RGBA8 plus R8 depth codes";
    RendererPtr rw = makeRenderer(with.get());
    RendererPtr rn = makeRenderer(without.get());
    ASSERT_TRUE(rw && rn);
    for (uint32_t flags : {0u, uint32_t(IBVR_DRAW_ALL_LAYERS)}) {
        const RenderResult a = renderFlags(rn.get(), without.get(), kOblique, flags);
        const RenderResult b = renderFlags(rn.get(), without.get(), kOblique, flags | IBVR_DRAW_NO_DEPTH_CORRECTION);
        const RenderResult c = renderFlags(rw.get(), with.get(), kOblique, flags | IBVR_DRAW_NO_DEPTH_CORRECTION);
        ASSERT_EQ(a.result, IBVR_SUCCESS);
        // Slots fit the crops (smaller than the 66 x 66 of a whole view and its border).
        EXPECT_EQ(a.stats.texture_bytes, fittedSlotTexels(deep) * 4 * 3);
        EXPECT_EQ(c.stats.texture_bytes, fittedSlotTexels(deep) * 5 * 3);
        EXPECT_LT(fittedSlotTexels(deep), uint64_t(66) * 66);
        EXPECT_TRUE(a.pixels == b.pixels) << "flags " << flags;
        EXPECT_TRUE(a.pixels == c.pixels) << "flags " << flags;
    }
}

TEST_F(GlTest, DepthCorrectionRestoresTheGlState) {
    const auto cams = downCameras();
    AssetPtr asset = openAsset(encode(makeDeepAsset(cams)));
    ASSERT_TRUE(asset);
    ibvr::samples::OffscreenFramebuffer fb;
    std::string err;
    ASSERT_TRUE(fb.create(64, 64, &err)) << err;
    fb.bind();
    GLuint tex[3], sampler;
    glGenTextures(3, tex);
    glGenSamplers(1, &sampler);
    glActiveTexture(GL_TEXTURE2);  // the unit the depth slots use
    glBindTexture(GL_TEXTURE_2D, tex[0]);
    glBindTexture(GL_TEXTURE_2D_ARRAY, tex[1]);
    glBindSampler(2, sampler);
    glActiveTexture(GL_TEXTURE1);
    glBindTexture(GL_TEXTURE_2D_ARRAY, tex[2]);
    glPixelStorei(GL_UNPACK_ALIGNMENT, 8);
    auto state = [] {
        std::vector<GLint> s;
        GLint v = 0;
        for (GLenum e : {GL_CURRENT_PROGRAM, GL_ACTIVE_TEXTURE, GL_UNPACK_ALIGNMENT, GL_VERTEX_ARRAY_BINDING}) {
            glGetIntegerv(e, &v);
            s.push_back(v);
        }
        GLint active = 0;
        glGetIntegerv(GL_ACTIVE_TEXTURE, &active);
        for (int u = 0; u < 4; ++u) {
            glActiveTexture(GLenum(GL_TEXTURE0 + u));
            for (GLenum e : {GL_TEXTURE_BINDING_2D, GL_TEXTURE_BINDING_2D_ARRAY, GL_SAMPLER_BINDING}) {
                glGetIntegerv(e, &v);
                s.push_back(v);
            }
        }
        glActiveTexture(GLenum(active));
        return s;
    };
    const std::vector<GLint> before = state();
    {
        RendererPtr r = makeRenderer(asset.get());
        ASSERT_TRUE(r);
        EXPECT_EQ(state(), before) << "ibvr_renderer_create changed the GL state";
        for (uint32_t flags : {0u, uint32_t(IBVR_DRAW_ALL_LAYERS), uint32_t(IBVR_DRAW_NO_DEPTH_CORRECTION)}) {
            ibvr_view v = viewFor(asset.get(), kOblique);
            v.viewport[2] = v.viewport[3] = 64;
            v.flags = flags;
            ASSERT_EQ(ibvr_renderer_draw(r.get(), &v), IBVR_SUCCESS);
            EXPECT_EQ(state(), before) << "ibvr_renderer_draw changed the GL state (flags " << flags << ")";
        }
    }
    glPixelStorei(GL_UNPACK_ALIGNMENT, 4);
    glBindSampler(2, 0);
    glDeleteSamplers(1, &sampler);
    glDeleteTextures(3, tex);
    glActiveTexture(GL_TEXTURE0);
    glBindFramebuffer(GL_FRAMEBUFFER, 0);
}

TEST_F(GlTest, DepthCorrectionTextureCapOfATenthGivesTheSameImages) {
    // The geometry of test_render's texture-cap test: 60 views in rings of 12, 8 degrees apart.
    const std::vector<Camera> cams = coneCameras(60, 48);
    AssetPtr asset = openAsset(encode(makeDeepAsset(cams, {}, 4)));
    ASSERT_TRUE(asset);
    ibvr_asset_info ai{};
    ASSERT_EQ(ibvr_asset_get_info(asset.get(), &ai), IBVR_SUCCESS);
    RendererPtr full = makeRenderer(asset.get());
    ibvr_renderer_create_info capped_info{};
    capped_info.texture_memory_cap = ai.key_view_texture_bytes / 10;
    RendererPtr capped = makeRenderer(asset.get(), &capped_info);
    ASSERT_TRUE(full && capped);
    uint32_t streamed = 0;
    for (int f = 0; f < 12; ++f) {
        const double az = f * 0.5, tilt = (10 + 2 * (f % 5)) * M_PI / 180;
        const Camera eye =
            makeCamera({9 * std::sin(tilt) * std::cos(az), 9 * std::sin(tilt) * std::sin(az), 9 * std::cos(tilt)},
                       {0, 0, 0}, {0, 1, 0}, 20, 48, 48);
        const RenderResult a = renderFlags(full.get(), asset.get(), eye, 0);
        const RenderResult b = renderFlags(capped.get(), asset.get(), eye, 0);
        const RenderResult c = renderFlags(full.get(), asset.get(), eye, IBVR_DRAW_NO_DEPTH_CORRECTION);
        ASSERT_EQ(b.result, IBVR_SUCCESS);
        EXPECT_FALSE(a.pixels == c.pixels) << "frame " << f << ": the correction changed nothing";
        EXPECT_EQ(b.stats.slot_count, 6u);
        EXPECT_LE(b.stats.texture_bytes, capped_info.texture_memory_cap);
        EXPECT_EQ(b.stats.fallbacks, 0u) << "frame " << f;
        size_t over = 0;
        EXPECT_EQ(maxDiff(a.pixels, b.pixels, 0, &over), 0) << "frame " << f << ": " << over << " pixels differ";
        if (f > 0) streamed += b.stats.uploads;
    }
    EXPECT_GT(streamed, 0u) << "the capped renderer never streamed";
}

TEST_F(GlTest, ViewsWithoutDepthPlanesMixWithViewsWithThem) {
    // One view per vertex, so each frame shows one key view: the first (with a depth plane)
    // tilted towards one eye, the second (without) tilted towards the other. The first must be
    // corrected, the second sampled at the proxy: for an orthographic key view that shows the
    // content where its own ray through the proxy point meets z = -kDepth.
    const std::vector<Camera> cams = {makeCamera({0.9, -0.6, 3}, {0, 0, 0}, {0, 1, 0}, 0, 64, 64, 3.2),
                                      makeCamera({-0.9, 0.6, 3}, {0, 0, 0}, {0, 1, 0}, 0, 64, 64, 3.2)};
    AssetPtr asset = openAsset(encode(makeDeepAsset(cams, {true, false})));
    ASSERT_TRUE(asset);
    ibvr_renderer_create_info info{};
    info.views_per_vertex = 1;
    RendererPtr r = makeRenderer(asset.get(), &info);
    ASSERT_TRUE(r);

    const Camera eye_a = makeCamera({1.4, -0.9, 3.0}, {0, 0, -0.2}, {0, 1, 0}, 34, 64, 64);
    const RenderResult a = renderFlags(r.get(), asset.get(), eye_a, 0);
    ASSERT_EQ(a.result, IBVR_SUCCESS);
    uint32_t used[4], n = 0;
    ASSERT_EQ(ibvr_renderer_get_used_views(r.get(), used, 4, &n), IBVR_SUCCESS);
    ASSERT_EQ(n, 1u);
    EXPECT_EQ(used[0], 0u);
    size_t over = 0, checked = 0;
    int m = maskedDiff(a.pixels, expectedImage(eye_a, -kDepth), kTol, &over, &checked);
    EXPECT_EQ(over, 0u) << "view with depth: max diff " << m << " over " << checked << " pixels";

    const Camera eye_b = makeCamera({-1.4, 0.9, 3.0}, {0, 0, -0.2}, {0, 1, 0}, 34, 64, 64);
    const RenderResult b = renderFlags(r.get(), asset.get(), eye_b, 0);
    ASSERT_EQ(b.result, IBVR_SUCCESS);
    ASSERT_EQ(ibvr_renderer_get_used_views(r.get(), used, 4, &n), IBVR_SUCCESS);
    ASSERT_EQ(n, 1u);
    EXPECT_EQ(used[0], 1u);
    // Expected: per pixel, the proxy point P, then P pushed along view 1's direction to z = -kDepth.
    Expected e = expectedImage(eye_b, 0);
    for (uint32_t j = 0; j < eye_b.height; ++j)
        for (uint32_t i = 0; i < eye_b.width; ++i) {
            const size_t q = size_t(j) * eye_b.width + i;
            double p[3];
            if (!e.mask[q] || !pixelHitsPlaneZ0(eye_b, i + 0.5, j + 0.5, p)) continue;
            const auto x = behind(cams[1], p);
            if (std::max(std::fabs(x[0]), std::fabs(x[1])) > 0.85) e.mask[q] = 0;
            const auto rgba = patternAt(x[0], x[1]);
            std::copy(rgba.begin(), rgba.end(), &e.rgba[q * 4]);
        }
    m = maskedDiff(b.pixels, e, kTol, &over, &checked);
    EXPECT_GT(checked, 300u);
    EXPECT_EQ(over, 0u) << "view without depth: max diff " << m << " over " << checked << " pixels";
}

// The depth-correcting programs, one per view count, against the 9-view one (expectProgramsAgree).
TEST_F(GlTest, EveryViewCountDepthProgramCorrectsLikeTheNineViewOne) {
    expectProgramsAgree(makeDeepAsset(programRingCameras(), {}, 12));
}

}  // namespace
