// tests/baker/test_keyviews.cpp: the depth rasteriser (coverage, watertightness, perspective-correct
// image-aligned depth, near clipping) and key-view interpolation against closed forms.
#include <ibvr/baker/keyviews.h>
#include <ibvr/baker/proxy.h>
#include <ibvr/formats/camera_model.h>

#include "test_util.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <random>

using namespace ibvr;
using namespace ibvr::baker;

namespace {

formats::Camera lookDownZ(uint32_t w, uint32_t h, double fov = 40) {
    formats::Camera c;
    c.eye[0] = 0;
    c.eye[1] = 0;
    c.eye[2] = 10;
    c.at[0] = 0;
    c.at[1] = 0;
    c.at[2] = 0;
    c.up[0] = 0;
    c.up[1] = 1;
    c.up[2] = 0;
    c.fov_deg = fov;
    c.width = w;
    c.height = h;
    return c;
}

// A jittered grid of triangles over [-s, s]^2 in the plane z = z0 (many shared edges).
Mesh jitteredPlane(double s, double z0, int n, unsigned seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> jit(-0.3, 0.3);
    Mesh m;
    for (int j = 0; j <= n; ++j)
        for (int i = 0; i <= n; ++i) {
            double x = -s + 2 * s * i / n, y = -s + 2 * s * j / n;
            if (i > 0 && i < n) x += jit(rng) * 2 * s / n;
            if (j > 0 && j < n) y += jit(rng) * 2 * s / n;
            m.positions.push_back({x, y, z0});
        }
    for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i) {
            uint32_t a = uint32_t(j * (n + 1) + i), b = a + 1, c = a + uint32_t(n + 1), d = c + 1;
            m.triangles.push_back({a, b, d});
            m.triangles.push_back({a, d, c});
        }
    return m;
}

}  // namespace

TEST(Raster, PlaneFacingTheCameraHasItsExactImageAlignedDepthAndNoCracks) {
    const auto cam = lookDownZ(64, 48);
    // Much larger than the view, so every pixel centre must be covered (a crack would show as inf).
    Mesh plane = jitteredPlane(20, 2.0, 37, 1);
    DepthBuffer buf;
    rasteriseDepth(cam, plane, &buf);
    for (size_t i = 0; i < buf.depth.size(); ++i) {
        ASSERT_NE(buf.triangle[i], UINT32_MAX) << "crack at pixel " << i;
        // Image-aligned depth: dot(P - eye, N) = 10 - 2 for every pixel, not the ray length.
        EXPECT_NEAR(buf.depth[i], 8.0, 1e-5);
    }
}

TEST(Raster, PixelCentresAndTopLeftRuleCountEachPixelOnce) {
    // Orthographic 8x8 view of width 8: pixel (i, j) centre at x = i - 3.5, y = 3.5 - j.
    formats::Camera cam = lookDownZ(8, 8);
    cam.ortho_height = 8;
    // Square [-2, 2] x [-1, 3]: centres x in {-1.5..1.5} (4), y in {-0.5..2.5} (4) -> 16 pixels. A second
    // square sharing the edge x = 2 on [2, 3] covers centres x = 2.5 only (4 more): the shared edge
    // hosts no centre, but a square [-2, 0] + [0, 2] split would: test that too.
    Mesh m;
    m.positions = {{-2, -1, 0}, {0, -1, 0}, {0, 3, 0}, {-2, 3, 0}, {2, -1, 0}, {2, 3, 0}};
    m.triangles = {{0, 1, 2}, {0, 2, 3}, {1, 4, 5}, {1, 5, 2}};
    DepthBuffer buf;
    rasteriseDepth(cam, m, &buf);
    size_t covered = 0;
    for (uint32_t j = 0; j < 8; ++j)
        for (uint32_t i = 0; i < 8; ++i) {
            double x = i - 3.5, y = 3.5 - j;
            bool inside = x > -2 && x < 2 && y > -1 && y < 3;
            EXPECT_EQ(buf.covered(i, j), inside) << i << "," << j;
            covered += buf.covered(i, j);
        }
    EXPECT_EQ(covered, 16u);
    // Pixel centres exactly on the square's edges: x = 0.5 edge through centres of column 4.
    Mesh edge;
    edge.positions = {{-4, -4, 0}, {0.5, -4, 0}, {0.5, 4, 0}, {-4, 4, 0}, {4, -4, 0}, {4, 4, 0}};
    edge.triangles = {{0, 1, 2}, {0, 2, 3}, {1, 4, 5}, {1, 5, 2}};
    rasteriseDepth(cam, edge, &buf);
    for (uint32_t j = 0; j < 8; ++j)
        for (uint32_t i = 0; i < 8; ++i) EXPECT_TRUE(buf.covered(i, j)) << i << "," << j;
}

TEST(Raster, NearestSurfaceWinsAndSlantedDepthIsPerspectiveCorrect) {
    const auto cam = lookDownZ(32, 32, 60);
    Mesh m = jitteredPlane(30, 0.0, 4, 2);
    // Tilt it: z = 0.25 x (a slanted plane), and add a closer small square at z = 5.
    for (auto& p : m.positions) p[2] = 0.25 * p[0];
    const uint32_t base = uint32_t(m.positions.size());
    m.positions.push_back({-0.5, -0.5, 5});
    m.positions.push_back({0.5, -0.5, 5});
    m.positions.push_back({0.5, 0.5, 5});
    m.positions.push_back({-0.5, 0.5, 5});
    m.triangles.push_back({base, base + 1, base + 2});
    m.triangles.push_back({base, base + 2, base + 3});
    DepthBuffer buf;
    rasteriseDepth(cam, m, &buf);
    const formats::CameraFrame f = formats::cameraFrame(cam);
    for (uint32_t j = 0; j < 32; ++j)
        for (uint32_t i = 0; i < 32; ++i) {
            // Ray through the pixel centre (camera.h): dir = N + u U + v V with N = -z.
            double u = (2 * (i + 0.5) / 32 - 1) * f.half_h, v = (1 - 2 * (j + 0.5) / 32) * f.half_h;
            // P = eye + t (0,0,-1) + t u U + t v V; here U = +x, V = +y; depth along N is t.
            double t_small = 5.0;  // plane z = 5
            double x_small = t_small * u, y_small = t_small * v;
            double expect;
            if (std::abs(x_small) < 0.5 && std::abs(y_small) < 0.5) {
                expect = t_small;
            } else {
                // 10 - t = 0.25 * t * u  ->  t = 10 / (1 + 0.25 u)
                expect = 10.0 / (1.0 + 0.25 * u);
            }
            if (std::abs(std::abs(x_small) - 0.5) < 0.02 || std::abs(std::abs(y_small) - 0.5) < 0.02) continue;
            EXPECT_NEAR(buf.depth[size_t(j) * 32 + i], expect, 1e-4 * expect) << i << "," << j;
        }
}

TEST(Raster, TrianglesCrossingTheEyePlaneAreClipped) {
    const auto cam = lookDownZ(16, 16, 90);
    // A huge triangle from behind the eye to far in front: the part in front still covers the view.
    Mesh m;
    m.positions = {{-100, -60, 11}, {100, -60, 11}, {0, 100, -5}};  // plane z = 5 - 0.1 y
    m.triangles = {{0, 1, 2}};
    DepthBuffer buf;
    rasteriseDepth(cam, m, &buf);
    size_t covered = 0;
    for (size_t i = 0; i < buf.depth.size(); ++i)
        if (buf.triangle[i] != UINT32_MAX) {
            ++covered;
            EXPECT_GT(buf.depth[i], 0.0f);
            EXPECT_LT(buf.depth[i], 16.0f);
        }
    EXPECT_GT(covered, 0u);
}

namespace {

// Builds a 4x1 depth buffer by hand: pixel 0 uncovered, pixels 1..3 at the given depths on triangle t.
DepthBuffer handBuffer(float d1, float d2, float d3, uint32_t tri = 0) {
    DepthBuffer b;
    b.width = 4;
    b.height = 1;
    b.depth = {INFINITY, d1, d2, d3};
    b.triangle = {UINT32_MAX, tri, tri, tri};
    return b;
}

formats::ImageRGBA constant(float r, float g, float b, float a) {
    formats::ImageRGBA img;
    img.width = 4;
    img.height = 1;
    // Sized up front: GCC 12 reports a false -Wstringop-overflow for repeated initializer-list inserts.
    img.rgba.resize(16);
    for (int i = 0; i < 4; ++i) {
        img.rgba[4 * i + 0] = r;
        img.rgba[4 * i + 1] = g;
        img.rgba[4 * i + 2] = b;
        img.rgba[4 * i + 3] = a;
    }
    return img;
}

}  // namespace

TEST(KeyView, InterpolatesPremultipliedAndLinearlyBetweenBracketingSlices) {
    Mesh m;  // one triangle, no flags (a cap or user mesh): interpolation
    m.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
    m.triangles = {{0, 1, 2}};
    const std::vector<double> depths = {1.0, 2.0, 4.0};
    auto s0 = constant(0.8f, 0.4f, 0.2f, 0.9f), s1 = constant(0.4f, 0.2f, 0.1f, 0.5f), s2 = constant(0.1f, 0, 0, 0.1f);
    std::vector<const formats::ImageRGBA*> slices = {&s0, &s1, &s2};
    // Depths: 1.25 (between 0 and 1, t = 0.25), 3.0 (between 1 and 2, t = 0.5), 0.5 (before slice 0).
    DepthBuffer buf = handBuffer(1.25f, 3.0f, 0.5f);
    formats::ImageRGBA out;
    ASSERT_TRUE(composeKeyView(buf, m, depths, slices, KeyViewParams{}, &out).ok());
    for (int c = 0; c < 4; ++c) EXPECT_EQ(out.rgba[size_t(c)], 0.0f);  // uncovered -> transparent
    const float e1[4] = {0.8f + 0.25f * (0.4f - 0.8f), 0.4f + 0.25f * (0.2f - 0.4f), 0.2f + 0.25f * (0.1f - 0.2f),
                         0.9f + 0.25f * (0.5f - 0.9f)};
    const float e2[4] = {0.25f, 0.1f, 0.05f, 0.3f};
    for (int c = 0; c < 4; ++c) {
        EXPECT_NEAR(out.rgba[4 + size_t(c)], e1[c], 1e-6);
        EXPECT_NEAR(out.rgba[8 + size_t(c)], e2[c], 1e-6);
        EXPECT_EQ(out.rgba[12 + size_t(c)], s0.rgba[size_t(c)]);  // before the first: slice 0
    }
    // Behind the last slice: the last slice; exactly on a slice depth: that slice.
    buf = handBuffer(9.0f, 2.0f, 4.0f);
    ASSERT_TRUE(composeKeyView(buf, m, depths, slices, KeyViewParams{}, &out).ok());
    for (int c = 0; c < 4; ++c) {
        EXPECT_EQ(out.rgba[4 + size_t(c)], s2.rgba[size_t(c)]);
        EXPECT_EQ(out.rgba[8 + size_t(c)], s1.rgba[size_t(c)]);
        EXPECT_EQ(out.rgba[12 + size_t(c)], s2.rgba[size_t(c)]);
    }
}

TEST(KeyView, OuterFacesTakeTheExactFrontSliceAndOneSliceIsMasked) {
    Mesh m;
    m.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
    m.triangles = {{0, 1, 2}};
    m.face_flags = {kFaceOuter};
    const std::vector<double> depths = {1.0, 2.0};
    auto s0 = constant(0.5f, 0.5f, 0.5f, 0.5f), s1 = constant(0.1f, 0.1f, 0.1f, 0.1f);
    std::vector<const formats::ImageRGBA*> slices = {&s0, &s1};
    DepthBuffer buf = handBuffer(1.9f, 1.0f, 2.5f);
    formats::ImageRGBA out;
    ASSERT_TRUE(composeKeyView(buf, m, depths, slices, KeyViewParams{}, &out).ok());
    EXPECT_EQ(out.rgba[4], 0.5f);  // in front of the surface nothing is visible: S(d) = S(d_0)
    EXPECT_EQ(out.rgba[8], 0.5f);
    EXPECT_EQ(out.rgba[12], 0.1f);  // behind the last: the last
    KeyViewParams paper;
    paper.exact_outer_faces = false;
    ASSERT_TRUE(composeKeyView(buf, m, depths, slices, paper, &out).ok());
    EXPECT_NEAR(out.rgba[4], 0.5f + 0.9f * (0.1f - 0.5f), 1e-6);
    // One slice: the slice masked by the proxy.
    std::vector<const formats::ImageRGBA*> one = {&s1};
    ASSERT_TRUE(composeKeyView(buf, m, {1.5}, one, paper, &out).ok());
    EXPECT_EQ(out.rgba[0], 0.0f);
    for (int p = 1; p < 4; ++p) EXPECT_EQ(out.rgba[size_t(p) * 4 + 3], 0.1f);
}

TEST(KeyView, RejectsMismatchedInputs) {
    Mesh m;
    DepthBuffer buf = handBuffer(1, 1, 1);
    auto s0 = constant(0, 0, 0, 0);
    formats::ImageRGBA wrong;
    wrong.width = 3;
    wrong.height = 1;
    wrong.rgba.resize(12);
    formats::ImageRGBA out;
    std::vector<const formats::ImageRGBA*> a = {&s0, &wrong};
    EXPECT_FALSE(composeKeyView(buf, m, {1, 2}, a, KeyViewParams{}, &out).ok());
    std::vector<const formats::ImageRGBA*> b = {&s0, &s0};
    EXPECT_FALSE(composeKeyView(buf, m, {2, 1}, b, KeyViewParams{}, &out).ok());
    std::vector<const formats::ImageRGBA*> c = {&s0, &s0, &s0};
    EXPECT_FALSE(composeKeyView(buf, m, {1}, c, KeyViewParams{}, &out).ok());  // neither K nor 2K images
    EXPECT_TRUE(composeKeyView(buf, m, {1}, b, KeyViewParams{}, &out).ok());   // a slice and its front slice
}

TEST(KeyView, WhatLiesBehindAClipCapIsUncomposited) {
    Mesh m;
    m.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
    m.triangles = {{0, 1, 2}};
    m.face_flags = {kFaceOuter};
    // Kept segment C (alpha 0.5, transmittance 0.5) in front of clipped-away matter B.
    const float C[4] = {0.3f, 0.2f, 0.1f, 0.5f}, B[4] = {0.2f, 0.2f, 0.2f, 0.4f};
    auto s0 = constant(C[0] + 0.5f * B[0], C[1] + 0.5f * B[1], C[2] + 0.5f * B[2], C[3] + 0.5f * B[3]);
    auto s1 = constant(B[0], B[1], B[2], B[3]);
    std::vector<const formats::ImageRGBA*> slices = {&s0, &s1};
    DepthBuffer buf = handBuffer(1.0f, 1.0f, 1.0f);
    buf.cap_exit = {INFINITY, 2.0f, INFINITY, 0.5f};  // pixel 2: no cap behind; pixel 3: exit before front (ignored)
    formats::ImageRGBA out;
    ASSERT_TRUE(composeKeyView(buf, m, {1.0, 2.0}, slices, KeyViewParams{}, &out).ok());
    for (int c = 0; c < 4; ++c) {
        EXPECT_NEAR(out.rgba[4 + size_t(c)], C[c], 1e-6);
        EXPECT_EQ(out.rgba[8 + size_t(c)], s0.rgba[size_t(c)]);
        EXPECT_EQ(out.rgba[12 + size_t(c)], s0.rgba[size_t(c)]);
    }
}

TEST(KeyView, FrontSlicesSeparateTheKeptPartFromOpaqueMatterBehind) {
    Mesh m;
    m.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
    m.triangles = {{0, 1, 2}};
    m.face_flags = {kFaceOuter};
    // Kept segment C between the proxy (depth 1) and the clip plane (depth 2), OPAQUE clipped-away
    // matter B behind: slice 0 = C over B has alpha 1, so the slices alone cannot tell C's alpha.
    const float C[4] = {0.3f, 0.2f, 0.1f, 0.5f}, B[4] = {0.6f, 0.6f, 0.6f, 1.0f};
    auto s0 = constant(C[0] + 0.5f * B[0], C[1] + 0.5f * B[1], C[2] + 0.5f * B[2], 1.0f);
    auto s1 = constant(B[0], B[1], B[2], B[3]);
    auto f0 = constant(0, 0, 0, 0);  // nothing in front of the proxy
    auto f1 = constant(C[0], C[1], C[2], C[3]);
    DepthBuffer buf = handBuffer(1.0f, 1.0f, 1.0f);
    buf.cap_exit = {INFINITY, 2.0f, INFINITY, INFINITY};
    formats::ImageRGBA out;
    // Without front slices: the documented fallback keeps slice 0 (B shows through).
    ASSERT_TRUE(composeKeyView(buf, m, {1.0, 2.0}, {&s0, &s1}, KeyViewParams{}, &out).ok());
    for (int c = 0; c < 4; ++c) EXPECT_EQ(out.rgba[4 + size_t(c)], s0.rgba[size_t(c)]);
    // With them: exactly C; pixels without a cap behind are unchanged.
    ASSERT_TRUE(composeKeyView(buf, m, {1.0, 2.0}, {&s0, &s1, &f0, &f1}, KeyViewParams{}, &out).ok());
    for (int c = 0; c < 4; ++c) {
        EXPECT_NEAR(out.rgba[4 + size_t(c)], C[c], 1e-6);
        EXPECT_EQ(out.rgba[8 + size_t(c)], s0.rgba[size_t(c)]);
    }
    // Halfway to the next plane: F(1.5) = (f0 + f1) / 2, and the kept part is that, as F(1) = f0 = 0.
    buf.cap_exit = {INFINITY, 1.5f, INFINITY, INFINITY};
    ASSERT_TRUE(composeKeyView(buf, m, {1.0, 2.0}, {&s0, &s1, &f0, &f1}, KeyViewParams{}, &out).ok());
    for (int c = 0; c < 4; ++c) EXPECT_NEAR(out.rgba[4 + size_t(c)], 0.5f * C[c], 1e-6);
    // Something faint in front of the proxy (F(1) = G, alpha 0.2) is taken off in front:
    // F(2) = G over C, kept = C.
    const float G[4] = {0.1f, 0.05f, 0.0f, 0.2f};
    auto g0 = constant(G[0], G[1], G[2], G[3]);
    auto g1 = constant(G[0] + 0.8f * C[0], G[1] + 0.8f * C[1], G[2] + 0.8f * C[2], G[3] + 0.8f * C[3]);
    buf.cap_exit = {INFINITY, 2.0f, INFINITY, INFINITY};
    ASSERT_TRUE(composeKeyView(buf, m, {1.0, 2.0}, {&s0, &s1, &g0, &g1}, KeyViewParams{}, &out).ok());
    for (int c = 0; c < 4; ++c) EXPECT_NEAR(out.rgba[4 + size_t(c)], C[c], 1e-6);
    // Past the last plane the front grows to the whole ray (f1 over s1) one slab later.
    buf.depth = {1.0f, 2.0f, 1.0f, 1.0f};
    buf.cap_exit = {INFINITY, 2.5f, INFINITY, INFINITY};
    ASSERT_TRUE(composeKeyView(buf, m, {1.0, 2.0}, {&s0, &s1, &f0, &f1}, KeyViewParams{}, &out).ok());
    // F(2) = C (alpha 0.5), F(2.5) = C + 0.5 (C over B - C) = C + 0.25 B; kept = (F(2.5) - F(2)) / 0.5.
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(out.rgba[4 + size_t(c)], 0.5f * B[c], 1e-6);
    EXPECT_NEAR(out.rgba[7], 1.0f - (1.0f - (C[3] + 0.25f * B[3])) / 0.5f, 1e-6);
}

TEST(KeyView, FrontSlicesAreReadUpToWhereEachPixelEnds) {
    Mesh m;
    m.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
    m.triangles = {{0, 1, 2}};
    m.face_flags = {kFaceOuter};
    const std::vector<double> depths = {1.0, 2.0, 3.0, 4.0};
    DepthBuffer buf = handBuffer(1.5f, 1.5f, 1.5f);
    // No cap: the box content depth (computed: every front and the last slice, front 3 over slice 3
    // being the whole ray); of the slices, the one in front of the outer face.
    EXPECT_EQ(slicesUsed(buf, m, depths, KeyViewParams{}, true),
              (std::vector<bool>{true, false, false, true, true, true, true, true}));
    // With the slice set's content_depth file nothing but the slice in front of the face is read.
    EXPECT_EQ(slicesUsed(buf, m, depths, KeyViewParams{}, true, true),
              (std::vector<bool>{true, false, false, false, false, false, false, false}));
    // Rays 1..3 leave through a cap at 2.5: their content depth reads fronts up to the exit only
    // (slices 1, 2 and fronts 1, 2 bracket it; front 0 and slice 0 the outer face); ray 0 uses the
    // box content depth, given here, so nothing past the exit is read.
    buf.cap_exit = {INFINITY, 2.5f, 2.5f, 2.5f};
    EXPECT_EQ(slicesUsed(buf, m, depths, KeyViewParams{}, true, true),
              (std::vector<bool>{true, true, true, false, true, true, true, false}));
    // Not given, it is computed from every front and the last slice.
    EXPECT_EQ(slicesUsed(buf, m, depths, KeyViewParams{}, true),
              (std::vector<bool>{true, true, true, true, true, true, true, true}));
    // Without the content depth, only the exit through the cap reads fronts (and only one pixel has one).
    KeyViewParams no_depth;
    no_depth.content_depth = false;
    buf.cap_exit = {INFINITY, INFINITY, 2.5f, INFINITY};
    EXPECT_EQ(slicesUsed(buf, m, depths, no_depth, true),
              (std::vector<bool>{true, true, true, false, true, true, true, false}));
    buf.cap_exit.clear();
    EXPECT_EQ(slicesUsed(buf, m, depths, no_depth, true),
              (std::vector<bool>{true, false, false, false, false, false, false, false}));
}

TEST(KeyView, ContentDepthIsWhereHalfTheOpacityIsReached) {
    Mesh m;
    m.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
    m.triangles = {{0, 1, 2}};
    m.face_flags = {kFaceOuter};
    // Fronts from the eye: alpha 0 at planes 1 and 2, 0.8 at plane 3, 0.8 at 4 (all content in
    // [2, 3]): half of it (0.4) is reached at 2.5 for a pixel whose proxy lies at 1.5.
    auto s = constant(0.4f, 0.4f, 0.4f, 0.8f), none = constant(0, 0, 0, 0);
    auto f3 = constant(0.4f, 0.4f, 0.4f, 0.8f);
    std::vector<const formats::ImageRGBA*> slices = {&s, &s, &none, &none, &none, &none, &f3, &f3};
    DepthBuffer buf = handBuffer(1.5f, 2.0f, 1.5f);
    buf.cap_exit = {INFINITY, INFINITY, INFINITY, 2.75f};
    formats::ImageRGBA out;
    std::vector<float> depth;
    ASSERT_TRUE(composeKeyView(buf, m, {1.0, 2.0, 3.0, 4.0}, slices, KeyViewParams{}, &out, &depth).ok());
    ASSERT_EQ(depth.size(), 4u);
    EXPECT_EQ(depth[0], 0.0f);  // not covered
    EXPECT_NEAR(depth[1], 2.5f, 1e-6);
    EXPECT_NEAR(depth[2], 2.5f, 1e-6);
    // Cut at 2.75: the content up to there is [2, 2.75] (alpha 0.6 of it by then), half at 2.375.
    EXPECT_NEAR(depth[3], 2.375f, 1e-6);
    // Without front slices there is no content depth.
    ASSERT_TRUE(
        composeKeyView(buf, m, {1.0, 2.0, 3.0, 4.0}, {&s, &s, &none, &none}, KeyViewParams{}, &out, &depth).ok());
    EXPECT_TRUE(depth.empty());
}

// The box content depth (keyviews.h, RAYSLICES.md §2.2) against closed forms, and its use for
// outer faces without a cap exit.
TEST(KeyView, BoxContentDepthIsWhereHalfTheWholeRayIsReached) {
    const std::vector<double> depths = {1.0, 2.0, 3.0, 4.0};
    auto none = constant(0, 0, 0, 0);
    // Fronts 0, 0.2, 0.6, 0.6 and last slice 0.5: the whole ray 0.6 + 0.4 * 0.5 = 0.8, half of it
    // (0.4) reached halfway between planes 2 and 3.
    auto f1 = constant(0.1f, 0.1f, 0.1f, 0.2f), f2 = constant(0.3f, 0.3f, 0.3f, 0.6f);
    auto s3 = constant(0.25f, 0.25f, 0.25f, 0.5f);
    std::vector<const formats::ImageRGBA*> slices = {&none, &none, &none, &s3, &none, &f1, &f2, &f2};
    std::vector<float> box;
    boxContentDepth(depths, slices, 0, &box);
    ASSERT_EQ(box.size(), 4u);
    EXPECT_NEAR(box[1], 2.5f, 1e-6);
    // All content behind the last plane: fronts 0, 0, 0, 0.1 and slice 0.9 -> whole 0.91, half of it
    // reached on the way to one slab (1) past the last plane: 4 + (0.455 - 0.1) / (0.91 - 0.1).
    auto g3 = constant(0.05f, 0.05f, 0.05f, 0.1f), t3 = constant(0.45f, 0.45f, 0.45f, 0.9f);
    boxContentDepth(depths, {&none, &none, &none, &t3, &none, &none, &none, &g3}, 0, &box);
    EXPECT_NEAR(box[1], 4.0f + 0.355f / 0.81f, 1e-5);
    // Nothing visible: none (0). Without front slices: nothing at all.
    boxContentDepth(depths, {&none, &none, &none, &none, &none, &none, &none, &none}, 0, &box);
    EXPECT_EQ(box[1], 0.0f);
    boxContentDepth(depths, {&none, &none, &none, &none}, 0, &box);
    EXPECT_TRUE(box.empty());
    // As a PNG gives it back: from the stored (rounded) alphas.
    auto odd = constant(0.1f, 0.1f, 0.1f, 0.2001f);
    std::vector<float> exact, stored;
    boxContentDepth(depths, {&none, &none, &none, &s3, &none, &odd, &f2, &f2}, 0, &exact);
    boxContentDepth(depths, {&none, &none, &none, &s3, &none, &odd, &f2, &f2}, 8, &stored);
    EXPECT_NE(exact[1], stored[1]);
    const float half = 0.5f * (0.6f + 0.4f * 128.0f / 255);  // 0.5 is stored as 128 / 255
    EXPECT_NEAR(stored[1], 2.0f + (half - 51.0f / 255) / (153.0f / 255 - 51.0f / 255), 1e-5);

    // In the key view: an outer face in front of 2.5 takes it; one behind it (the proxy cuts into
    // the content) takes its own depth; a given box content depth is used as given.
    Mesh m;
    m.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
    m.triangles = {{0, 1, 2}};
    m.face_flags = {kFaceOuter};
    DepthBuffer buf = handBuffer(1.5f, 3.0f, 2.0f);
    formats::ImageRGBA out;
    std::vector<float> depth;
    ASSERT_TRUE(composeKeyView(buf, m, depths, slices, KeyViewParams{}, &out, &depth).ok());
    EXPECT_NEAR(depth[1], 2.5f, 1e-6);
    EXPECT_EQ(depth[2], 3.0f);
    EXPECT_NEAR(depth[3], 2.5f, 1e-6);
    const std::vector<float> given = {0.0f, 3.5f, 0.0f, 1.0f};
    ASSERT_TRUE(composeKeyView(buf, m, depths, slices, KeyViewParams{}, &out, &depth, &given).ok());
    EXPECT_EQ(depth[1], 3.5f);
    EXPECT_EQ(depth[2], 0.0f);  // none given: none
    EXPECT_EQ(depth[3], 2.0f);  // in front of the face: the face
    const std::vector<float> wrong(3, 1.0f);
    EXPECT_FALSE(composeKeyView(buf, m, depths, slices, KeyViewParams{}, &out, &depth, &wrong).ok());
}

TEST(Raster, CapPlanesGiveTheExitDepth) {
    // Unit cube z in [0, 1] seen from above (eye z = 10); its bottom face (z = 0) is a cap.
    Mesh m;
    m.positions = {{-1, -1, 0}, {1, -1, 0}, {1, 1, 0}, {-1, 1, 0}, {-1, -1, 1}, {1, -1, 1}, {1, 1, 1}, {-1, 1, 1}};
    m.triangles = {{0, 2, 1}, {0, 3, 2}, {4, 5, 6}, {4, 6, 7}, {0, 1, 5}, {0, 5, 4},
                   {1, 2, 6}, {1, 6, 5}, {2, 3, 7}, {2, 7, 6}, {3, 0, 4}, {3, 4, 7}};
    m.face_flags.assign(12, kFaceOuter);
    m.face_flags[0] = m.face_flags[1] = kFaceCap;
    formats::Camera cam = lookDownZ(16, 16);
    cam.ortho_height = 4;
    DepthBuffer buf;
    rasteriseDepth(cam, m, &buf);
    ASSERT_EQ(buf.cap_exit.size(), 256u);
    EXPECT_NEAR(buf.depth[8 * 16 + 8], 9.0f, 1e-5);
    EXPECT_NEAR(buf.cap_exit[8 * 16 + 8], 10.0f, 1e-5);
    // Seen from below, the cap is in front: no exit through it.
    cam.eye[2] = -10;
    rasteriseDepth(cam, m, &buf);
    EXPECT_NEAR(buf.depth[8 * 16 + 8], 10.0f, 1e-5);
    EXPECT_TRUE(std::isinf(buf.cap_exit[8 * 16 + 8]));
}

// ---- The keyviews stage's fast path: only the slices used, from PNG samples ----------------------

TEST(KeyView, SlicesUsedAreTheOnesTheComposeReads) {
    Mesh m;
    m.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
    m.triangles = {{0, 1, 2}};
    const std::vector<double> depths = {1.0, 2.0, 3.0, 4.0};
    DepthBuffer buf = handBuffer(1.5f, 2.5f, 0.5f);
    // Interpolation: 1.5 reads slices 0 and 1, 2.5 reads 1 and 2, 0.5 reads slice 0.
    EXPECT_EQ(slicesUsed(buf, m, depths, KeyViewParams{}), (std::vector<bool>{true, true, true, false}));
    // Outer faces read only the slice in front.
    m.face_flags = {kFaceOuter};
    EXPECT_EQ(slicesUsed(buf, m, depths, KeyViewParams{}), (std::vector<bool>{true, true, false, false}));
    // Behind the last slice: the last one.
    buf = handBuffer(9.0f, 9.0f, 9.0f);
    EXPECT_EQ(slicesUsed(buf, m, depths, KeyViewParams{}), (std::vector<bool>{false, false, false, true}));
    // A cap exit samples at its own depth too.
    buf = handBuffer(1.5f, 1.5f, 1.5f);
    buf.cap_exit = {INFINITY, 3.5f, INFINITY, INFINITY};
    EXPECT_EQ(slicesUsed(buf, m, depths, KeyViewParams{}), (std::vector<bool>{true, false, true, true}));
    // Nothing covered: nothing read.
    buf.triangle.assign(4, UINT32_MAX);
    EXPECT_EQ(slicesUsed(buf, m, depths, KeyViewParams{}), (std::vector<bool>(4, false)));
}

TEST(KeyView, SamplesComposeBitForBitAsFloatSlices) {
    Mesh m;
    m.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
    m.triangles = {{0, 1, 2}, {0, 2, 1}};
    m.face_flags = {0, kFaceOuter};
    const std::vector<double> depths = {1.0, 2.0, 4.0};
    std::mt19937 rng(7);
    std::uniform_real_distribution<float> u(0.0f, 1.0f);
    for (int bits : {8, 16}) {
        std::vector<formats::ImageRGBA> floats(3);
        std::vector<formats::PngSamples> samples(3);
        for (int k = 0; k < 3; ++k) {
            formats::ImageRGBA img = constant(0, 0, 0, 0);
            for (int i = 0; i < 4; ++i) {
                const float a = u(rng);
                for (int c = 0; c < 3; ++c) img.rgba[size_t(4 * i + c)] = a * u(rng);
                img.rgba[size_t(4 * i + 3)] = a;
            }
            std::vector<uint8_t> png;
            ASSERT_TRUE(formats::encodePngRGBA(img, bits, &png).ok());
            ASSERT_TRUE(formats::readPngRGBAMemory(png.data(), png.size(), "s.png", &floats[size_t(k)]).ok());
            ASSERT_TRUE(formats::readPngSamplesMemory(png.data(), png.size(), "s.png", &samples[size_t(k)]).ok());
        }
        std::vector<const formats::ImageRGBA*> fp = {&floats[0], &floats[1], &floats[2]};
        std::vector<const formats::PngSamples*> sp = {&samples[0], &samples[1], &samples[2]};
        for (uint32_t tri : {0u, 1u}) {
            DepthBuffer buf = handBuffer(1.25f, 3.0f, 6.0f, tri);
            buf.cap_exit = {INFINITY, 1.75f, 4.5f, INFINITY};
            formats::ImageRGBA a, b;
            ASSERT_TRUE(composeKeyView(buf, m, depths, fp, KeyViewParams{}, &a).ok());
            ASSERT_TRUE(composeKeyViewSamples(buf, m, depths, sp, KeyViewParams{}, &b).ok());
            EXPECT_EQ(a.rgba, b.rgba) << bits << " bits, triangle " << tri;
        }
        // A slice that was not read but is needed is an error, never a read through null.
        std::vector<const formats::PngSamples*> missing = {&samples[0], nullptr, &samples[2]};
        formats::ImageRGBA out;
        DepthBuffer buf = handBuffer(1.25f, 1.25f, 1.25f);
        Status s = composeKeyViewSamples(buf, m, depths, missing, KeyViewParams{}, &out);
        EXPECT_FALSE(s.ok());
        EXPECT_NE(s.message.find("slice 1"), std::string::npos) << s.message;
        // ... and one that is not needed may be missing.
        buf = handBuffer(0.5f, 0.5f, 0.5f);
        EXPECT_TRUE(composeKeyViewSamples(buf, m, depths, missing, KeyViewParams{}, &out).ok());
    }
}

TEST(KeyView, StageReadsOnlyTheSlicesTheProxyUses) {
    const std::string dir = test::makeTempDir("keyviews_used");
    Mesh plane = jitteredPlane(6.0, 0.0, 4, 1);  // depth 10 from the camera, covers the view
    plane.face_flags.assign(plane.triangles.size(), kFaceOuter);
    formats::RaySliceSet set;
    formats::RaySliceSetView view;
    view.camera = lookDownZ(8, 8);
    const double depths[4] = {9.0, 9.5, 10.5, 11.0};
    // Names from a table: GCC 12 reports a false -Wrestrict for "s" + std::to_string(k) + ".png".
    const char* names[4] = {"s0.png", "s1.png", "s2.png", "s3.png"};
    for (int k = 0; k < 4; ++k) view.slices.push_back({depths[k], names[k]});
    set.views = {view};
    ASSERT_TRUE(formats::writeRaySliceSetJson(dir, set).ok());
    formats::ImageRGBA img;
    img.width = img.height = 8;
    img.rgba.assign(8 * 8 * 4, 0.25f);
    // Only s1.png (the slice in front of depth 10) exists.
    ASSERT_TRUE(formats::writePngRGBA(dir + "/s1.png", img, 8).ok());
    const std::string out = dir + "/keys";
    std::filesystem::create_directories(out);
    KeyViewStageStats st;
    Status s = buildKeyViewDir(dir, plane, out, 1, KeyViewParams{}, {}, &st);
    ASSERT_TRUE(s.ok()) << s.message;
    EXPECT_EQ(st.slices_read, 1u);
    EXPECT_EQ(st.slices_skipped, 3u);
    formats::ImageRGBA key, slice;
    ASSERT_TRUE(formats::readPngRGBA(out + "/view_0000.png", &key).ok());
    ASSERT_TRUE(formats::readPngRGBA(dir + "/s1.png", &slice).ok());
    EXPECT_EQ(key.rgba, slice.rgba);  // the outer plane covers every pixel: the front slice as is
    // Without the used slice the stage fails and names it.
    std::filesystem::remove(dir + "/s1.png");
    s = buildKeyViewDir(dir, plane, out, 1, KeyViewParams{}, {}, &st);
    EXPECT_FALSE(s.ok());
    EXPECT_NE(s.message.find("s1.png"), std::string::npos) << s.message;
}
