// tests/runtime/test_render.cpp: GL renders of synthetic light fields (EGL, headless) against
// closed-form images: a key view reproduced at its own camera, the mix of two views at their
// midpoint, compositing over the host's background, the host's depth buffer, GL state restoration,
// streaming under a texture cap, a key view corrupted in the file, and every view-count program
// giving the 9-view program's bytes.
#include <ibvr/formats/asset_reader.h>
#include "runtime_test_util.h"

#include <gtest/gtest.h>

#include <cstring>

using namespace ibvr::test;
namespace formats = ibvr::formats;

namespace {

TEST_F(GlTest, KeyViewReproducedAtItsOwnCamera) {
    const auto cams = threeCameras();
    const auto bytes = encode(makeQuadAsset(cams, quadPattern));
    AssetPtr asset = openAsset(bytes);
    ASSERT_TRUE(asset);
    RendererPtr r = makeRenderer(asset.get());
    ASSERT_TRUE(r);
    for (uint32_t k = 0; k < cams.size(); ++k) {
        const RenderResult out = renderWith(r.get(), asset.get(), cams[k]);
        ASSERT_EQ(out.result, IBVR_SUCCESS);
        // Expected: the key view itself (transparent off the quad).
        const Camera& c = cams[k];
        std::vector<uint8_t> expected(size_t(c.width) * c.height * 4, 0);
        for (uint32_t j = 0; j < c.height; ++j)
            for (uint32_t i = 0; i < c.width; ++i) {
                double hit[3];
                if (!pixelHitsPlaneZ0(c, i + 0.5, j + 0.5, hit) || std::fabs(hit[0]) > 1 || std::fabs(hit[1]) > 1)
                    continue;
                const auto p = quadPattern(k, hit);
                std::memcpy(&expected[(size_t(j) * c.width + i) * 4], p.data(), 4);
            }
        size_t over = 0;
        maxDiff(out.pixels, expected, 2, &over);
        if (getenv("IBVR_TEST_DEBUG"))
            for (size_t p = 0; p < expected.size(); p += 4)
                for (int ch = 0; ch < 4; ++ch)
                    if (std::abs(int(out.pixels[p + ch]) - int(expected[p + ch])) > 2) {
                        printf("view %u px %zu,%zu ch %d got %d want %d\n", k, (p / 4) % c.width, (p / 4) / c.width, ch,
                               out.pixels[p + ch], expected[p + ch]);
                        break;
                    }
        // Rasterisation and the key view's own coverage agree except at ties on the quad's edges.
        EXPECT_LE(over, size_t(4)) << "view " << k;
        EXPECT_GT(out.stats.triangles_drawn, 0u);
    }
}

TEST_F(GlTest, MidpointOfTwoViewsIsTheirMix) {
    // Orthographic key views 20 degrees either side of +z: from the bisector every vertex sees both
    // at the same angle, so the weights are exactly 1/2 everywhere.
    const double s = std::sin(20 * M_PI / 180) * 5, c5 = std::cos(20 * M_PI / 180) * 5;
    const std::vector<Camera> cams = {makeCamera({s, 0, c5}, {0, 0, 0}, {0, 1, 0}, 30, 48, 48, 3.0),
                                      makeCamera({-s, 0, c5}, {0, 0, 0}, {0, 1, 0}, 30, 48, 48, 3.0)};
    const auto shade = [](uint32_t view, const double*) {
        return view == 0 ? std::array<uint8_t, 4>{200, 0, 0, 255} : std::array<uint8_t, 4>{0, 0, 100, 255};
    };
    AssetPtr asset = openAsset(encode(makeQuadAsset(cams, shade)));
    RendererPtr r = makeRenderer(asset.get());
    ASSERT_TRUE(r);
    const Camera mid = makeCamera({0, 0, 5}, {0, 0, 0}, {0, 1, 0}, 30, 48, 48, 3.0);
    const RenderResult out = renderWith(r.get(), asset.get(), mid);
    ASSERT_EQ(out.result, IBVR_SUCCESS);
    // The quad covers the middle two thirds of the ortho window; check its interior.
    for (uint32_t j = 12; j < 36; ++j)
        for (uint32_t i = 12; i < 36; ++i) {
            const uint8_t* p = &out.pixels[(size_t(j) * 48 + i) * 4];
            ASSERT_NEAR(p[0], 100, 1) << i << "," << j;
            ASSERT_NEAR(p[1], 0, 1);
            ASSERT_NEAR(p[2], 50, 1);
            ASSERT_EQ(p[3], 255);
        }
    // Corners of the window lie off the quad: nothing drawn.
    EXPECT_EQ(out.pixels[3], 0);
}

// Four orthographic key views 20 degrees around +z (+x, -x, +y, -y) and a fifth 40 degrees off:
// from +z every vertex sees the four at the same angle. With 4 views per vertex they are blended
// 1/4 each (the fifth is the ULR threshold); with the default 3 the tie leaves the first three of
// them, 1/3 each. Each view is one flat colour, so the mix names the views and weights used.
TEST_F(GlTest, FourViewsPerVertexBlendTheFourAroundTheEyeEvenly) {
    const double s = std::sin(20 * M_PI / 180) * 5, c5 = std::cos(20 * M_PI / 180) * 5;
    const double s40 = std::sin(40 * M_PI / 180) * 5, c40 = std::cos(40 * M_PI / 180) * 5;
    const std::vector<Camera> cams = {makeCamera({s, 0, c5}, {0, 0, 0}, {0, 1, 0}, 30, 48, 48, 3.0),
                                      makeCamera({-s, 0, c5}, {0, 0, 0}, {0, 1, 0}, 30, 48, 48, 3.0),
                                      makeCamera({0, s, c5}, {0, 0, 0}, {1, 0, 0}, 30, 48, 48, 3.0),
                                      makeCamera({0, -s, c5}, {0, 0, 0}, {1, 0, 0}, 30, 48, 48, 3.0),
                                      makeCamera({s40, 0, c40}, {0, 0, 0}, {0, 1, 0}, 30, 48, 48, 3.0)};
    const std::array<std::array<uint8_t, 4>, 5> colour = {
        {{240, 0, 0, 255}, {0, 240, 0, 255}, {0, 0, 240, 255}, {120, 120, 120, 255}, {0, 0, 0, 255}}};
    const auto shade = [&](uint32_t view, const double*) { return colour[view]; };
    AssetPtr asset = openAsset(encode(makeQuadAsset(cams, shade)));
    const Camera mid = makeCamera({0, 0, 5}, {0, 0, 0}, {0, 1, 0}, 30, 48, 48, 3.0);
    for (uint32_t k : {4u, 3u}) {
        SCOPED_TRACE(k);
        RendererPtr r = makeRendererWithViews(asset.get(), k);
        ASSERT_TRUE(r);
        const RenderResult out = renderWith(r.get(), asset.get(), mid);
        ASSERT_EQ(out.result, IBVR_SUCCESS);
        // k = 4: (240 + 120) / 4 = 90 in red and green, (240 + 120) / 4 = 90 in blue;
        // k = 3: views 0, 1, 2: 80 each.
        const int want = k == 4 ? 90 : 80;
        for (uint32_t j = 12; j < 36; ++j)
            for (uint32_t i = 12; i < 36; ++i) {
                const uint8_t* p = &out.pixels[(size_t(j) * 48 + i) * 4];
                ASSERT_NEAR(p[0], want, 1) << i << "," << j;
                ASSERT_NEAR(p[1], want, 1) << i << "," << j;
                ASSERT_NEAR(p[2], want, 1) << i << "," << j;
                ASSERT_EQ(p[3], 255);
            }
    }
}

// Every key view shows the same surface texture (red and green follow the hit point), so wherever
// the quad is drawn its colour must be the texture at the pixel's point, whatever views and weights
// blend there. At kProgramEye the corners of many triangles use different views, so views fade out
// across triangles: a fading view must still be looked up where the fragment's point projects into
// it (its projection interpolated from all three corners), not towards the corner that does not
// use it.
TEST_F(GlTest, FadingViewsAreLookedUpWhereTheSurfacePointProjects) {
    const auto shade = [](uint32_t, const double* hit) {
        return std::array<uint8_t, 4>{uint8_t(std::lround((hit[0] + 1) * 100)),
                                      uint8_t(std::lround((hit[1] + 1) * 100)), 90, 255};
    };
    const formats::AssetData data = makeQuadAsset(programRingCameras(), shade, {.grid = 4});
    AssetPtr asset = openAsset(encode(data));
    for (uint32_t k : {3u, 2u}) {
        SCOPED_TRACE(k);
        RendererPtr r = makeRendererWithViews(asset.get(), k);
        ASSERT_TRUE(r);
        const RenderResult out = renderWith(r.get(), asset.get(), kProgramEye);
        ASSERT_EQ(out.result, IBVR_SUCCESS);
        size_t checked = 0;
        double worst = 0;
        for (uint32_t j = 0; j < kProgramEye.height; ++j)
            for (uint32_t i = 0; i < kProgramEye.width; ++i) {
                double hit[3];
                if (!pixelHitsPlaneZ0(kProgramEye, i + 0.5, j + 0.5, hit) || std::fabs(hit[0]) > 0.9 ||
                    std::fabs(hit[1]) > 0.9)
                    continue;
                const uint8_t* px = &out.pixels[(size_t(j) * kProgramEye.width + i) * 4];
                // Every blended view holds this point, opaque: so must the frame be (a view looked up
                // off the point's projection lands partly outside the quad).
                EXPECT_EQ(px[3], 255) << i << "," << j;
                if (px[3] < 128) continue;
                // Premultiplied: the colour over the alpha is the texture where the views hold it.
                const double a = px[3] / 255.0;
                worst = std::max(
                    {worst, std::fabs(px[0] / a - (hit[0] + 1) * 100), std::fabs(px[1] / a - (hit[1] + 1) * 100)});
                ++checked;
            }
        EXPECT_GT(checked, size_t(kProgramEye.width) * kProgramEye.height / 4);
        EXPECT_LT(worst, 4.0);
    }
}

// Triangles that blend 10 to 12 views (4 per vertex, corners that disagree) against a reference
// on the CPU. Each key view is one flat colour, so a fragment's colour is the perspective-correct
// barycentric mix of its corners' weighted mean colours (each corner's weights sum to 1): a weight
// or slot of views 9..11 read wrongly changes it. Pixels whose point some blended view does not see
// well inside its image (a key view is transparent outside the quad) are left out.
TEST_F(GlTest, TwelveViewTrianglesBlendEveryCornersViews) {
    namespace runtime = ibvr::runtime;
    const std::vector<Camera> cams = denseRingCameras();
    const auto colour = [](uint32_t view) {
        return std::array<double, 3>{double(3 * view), double(255 - 3 * view), double((view * 37) % 256)};
    };
    const auto shade = [&](uint32_t view, const double*) {
        const auto c = colour(view);
        return std::array<uint8_t, 4>{uint8_t(c[0]), uint8_t(c[1]), uint8_t(c[2]), 255};
    };
    const formats::AssetData data = makeQuadAsset(cams, shade, {.grid = 4});
    std::vector<runtime::KeyCamera> keys(cams.size());
    for (size_t k = 0; k < keys.size(); ++k) ASSERT_TRUE(runtime::makeKeyCamera(cams[k], &keys[k]));
    const float centre[3] = {0, 0, 0};
    runtime::UlrParams params;
    params.k = 4;
    runtime::ViewSelector sel;
    sel.init(keys, centre, params);
    runtime::Eye eye;
    for (int i = 0; i < 3; ++i) eye.pos[i] = float(kProgramEye.eye[i]);
    sel.beginFrame(eye);
    const std::vector<uint8_t> excluded(keys.size(), 0);
    // Per vertex: its views, and its weighted mean colour.
    std::vector<std::vector<uint32_t>> vviews(data.proxy.vertexCount());
    std::vector<std::array<double, 3>> mean(data.proxy.vertexCount());
    for (uint32_t v = 0; v < data.proxy.vertexCount(); ++v) {
        uint32_t views[runtime::kMaxViewsPerVertex];
        float w[runtime::kMaxViewsPerVertex];
        const uint32_t n = sel.select(&data.proxy.positions[size_t(v) * 3], &data.visibility.bits[size_t(v)],
                                      excluded.data(), views, w);
        vviews[v].assign(views, views + n);
        mean[v] = {0, 0, 0};
        for (uint32_t j = 0; j < n; ++j)
            for (int c = 0; c < 3; ++c) mean[v][size_t(c)] += w[j] * colour(views[j])[size_t(c)];
    }
    // Whether key view `view` sees point p at least 3 texels inside its image.
    const auto seesWell = [&](uint32_t view, const double* p) {
        const runtime::KeyCamera& k = keys[view];
        double d[3], z = 0, x = 0, y = 0;
        for (int i = 0; i < 3; ++i) d[i] = p[i] - k.eye[i];
        for (int i = 0; i < 3; ++i) z += d[i] * k.n[i], x += d[i] * k.u[i], y += d[i] * k.v[i];
        const double margin = 1.0 - 3.0 * 2.0 / 64.0;
        return z > 0 && std::fabs(x / (z * k.half_w)) < margin && std::fabs(y / (z * k.half_h)) < margin;
    };
    AssetPtr asset = openAsset(encode(data));
    RendererPtr r = makeRendererWithViews(asset.get(), 4);
    ASSERT_TRUE(r);
    const RenderResult out = renderWith(r.get(), asset.get(), kProgramEye);
    ASSERT_EQ(out.result, IBVR_SUCCESS);
    size_t checked = 0;
    for (uint32_t t = 0; t < data.proxy.triangleCount(); ++t) {
        const uint32_t* idx = &data.proxy.indices[size_t(t) * 3];
        std::vector<uint32_t> used;
        for (int c = 0; c < 3; ++c)
            for (uint32_t view : vviews[idx[c]])
                if (std::find(used.begin(), used.end(), view) == used.end()) used.push_back(view);
        if (used.size() <= 9) continue;
        const float* p0 = &data.proxy.positions[size_t(idx[0]) * 3];
        const float* p1 = &data.proxy.positions[size_t(idx[1]) * 3];
        const float* p2 = &data.proxy.positions[size_t(idx[2]) * 3];
        for (uint32_t j = 0; j < kProgramEye.height; ++j)
            for (uint32_t i = 0; i < kProgramEye.width; ++i) {
                double hit[3];
                // Away from the quad's border, where key-view lookups mix in the transparent outside.
                if (!pixelHitsPlaneZ0(kProgramEye, i + 0.5, j + 0.5, hit) || std::fabs(hit[0]) > 0.9 ||
                    std::fabs(hit[1]) > 0.9)
                    continue;
                // Barycentrics of the hit in the triangle (the quad lies in z = 0).
                const double d = (p1[1] - p2[1]) * (p0[0] - p2[0]) + (p2[0] - p1[0]) * (p0[1] - p2[1]);
                const double b0 = ((p1[1] - p2[1]) * (hit[0] - p2[0]) + (p2[0] - p1[0]) * (hit[1] - p2[1])) / d;
                const double b1 = ((p2[1] - p0[1]) * (hit[0] - p2[0]) + (p0[0] - p2[0]) * (hit[1] - p2[1])) / d;
                const double b2 = 1 - b0 - b1;
                if (std::min({b0, b1, b2}) < 0.02) continue;  // well inside: no edge pixels
                if (!std::all_of(used.begin(), used.end(), [&](uint32_t view) { return seesWell(view, hit); }))
                    continue;
                const uint8_t* px = &out.pixels[(size_t(j) * kProgramEye.width + i) * 4];
                ASSERT_EQ(px[3], 255) << "triangle " << t << " pixel " << i << "," << j;
                for (int c = 0; c < 3; ++c) {
                    const double want =
                        b0 * mean[idx[0]][size_t(c)] + b1 * mean[idx[1]][size_t(c)] + b2 * mean[idx[2]][size_t(c)];
                    ASSERT_NEAR(px[c], want, 2.0) << "triangle " << t << " pixel " << i << "," << j << " channel " << c;
                }
                ++checked;
            }
    }
    EXPECT_GT(checked, 50u);  // the scene has triangles past 9 views, and they cover pixels
}

// Two parallel quads facing +z: a translucent small one (|x|, |y| <= 0.5, z = 0) in front of an
// opaque large one (|x|, |y| <= 1, z = -0.5), the back one first in the single BSP node. Like a
// baked key view, each pixel holds what lies behind the FIRST quad its ray meets: `front` where it
// meets the small quad, `back` where it meets only the large one. With `depth_planes` each pixel
// also holds the depth (along its camera's view direction) of the quad it shows.
formats::AssetData makeTwoLayerAsset(const std::vector<Camera>& cams, std::array<uint8_t, 4> front,
                                     std::array<uint8_t, 4> back, bool depth_planes = false) {
    formats::AssetData a;
    a.metadata_json = R"({"generator":"ibvr runtime tests","volume":{"box_min":[-1,-1,-1],"box_max":[1,1,1]}})";
    a.cameras = cams;
    for (const auto& [half, z] : {std::pair{1.0, -0.5}, std::pair{0.5, 0.0}}) {
        const uint32_t base = a.proxy.vertexCount();
        for (const auto& [x, y] :
             {std::pair{-half, -half}, std::pair{half, -half}, std::pair{half, half}, std::pair{-half, half}})
            for (double c : {x, y, z}) a.proxy.positions.push_back(float(c));
        for (uint32_t i : {0u, 1u, 2u, 0u, 2u, 3u}) a.proxy.indices.push_back(base + i);
    }
    a.visibility.view_count = uint32_t(cams.size());
    a.visibility.words_per_vertex = 1;
    a.visibility.bits.assign(a.proxy.vertexCount(), (uint64_t(1) << cams.size()) - 1);
    formats::BspNode root;
    root.plane[2] = 1.0f;
    root.triangle_count = a.proxy.triangleCount();
    a.bsp.push_back(root);
    for (const Camera& c : cams) {
        formats::KeyViewImage img;
        img.width = img.crop_w = c.width;
        img.height = img.crop_h = c.height;
        img.rgba.assign(size_t(c.width) * c.height * 4, 0);
        if (depth_planes) img.depth.assign(size_t(c.width) * c.height, 0.0f);
        const double n[3] = {c.at[0] - c.eye[0], c.at[1] - c.eye[1], c.at[2] - c.eye[2]};
        const double nl = std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
        for (uint32_t j = 0; j < c.height; ++j)
            for (uint32_t i = 0; i < c.width; ++i) {
                double hit[3];
                const std::array<uint8_t, 4>* rgba = nullptr;
                if (pixelHitsPlaneZ(c, i + 0.5, j + 0.5, 0.0, hit) && std::fabs(hit[0]) <= 0.5 &&
                    std::fabs(hit[1]) <= 0.5)
                    rgba = &front;
                else if (pixelHitsPlaneZ(c, i + 0.5, j + 0.5, -0.5, hit) && std::fabs(hit[0]) <= 1 &&
                         std::fabs(hit[1]) <= 1)
                    rgba = &back;
                if (!rgba) continue;
                std::copy(rgba->begin(), rgba->end(), &img.rgba[(size_t(j) * c.width + i) * 4]);
                if (depth_planes) {
                    double z = 0;
                    for (int q = 0; q < 3; ++q) z += (hit[q] - c.eye[q]) * n[q] / nl;
                    img.depth[size_t(j) * c.width + i] = float(z);
                }
            }
        a.key_views.push_back(std::move(img));
    }
    return a;
}

// A disocclusion: key views 20 degrees either side of +z over the two quads, opaque, with depth
// planes; the eye looks straight down. Just beside the front quad's right edge the eye sees the
// back quad, and so does the right view, but the left one sees the front quad in front of that
// point: its walk cannot reach the ray's content and ends far from its own depth there. It must
// count (almost) nothing, so the pixel shows the back quad, not a half-and-half mix with the front
// one (kDepthResidualCodes). Likewise mirrored at the left edge; over the front quad both views
// agree.
TEST_F(GlTest, AViewThatCannotSeeTheRaysContentCountsLess) {
    const double s = std::sin(20 * M_PI / 180) * 5, c5 = std::cos(20 * M_PI / 180) * 5;
    const std::vector<Camera> cams = {makeCamera({s, 0, c5}, {0, 0, 0}, {0, 1, 0}, 30, 96, 96, 3.0),
                                      makeCamera({-s, 0, c5}, {0, 0, 0}, {0, 1, 0}, 30, 96, 96, 3.0)};
    AssetPtr asset = openAsset(encode(makeTwoLayerAsset(cams, {200, 0, 0, 255}, {0, 0, 200, 255}, true)));
    RendererPtr r = makeRenderer(asset.get());
    ASSERT_TRUE(r);
    const Camera eye = makeCamera({0, 0, 5}, {0, 0, 0}, {0, 1, 0}, 30, 96, 96, 3.0);
    const RenderResult out = renderWith(r.get(), asset.get(), eye);
    ASSERT_EQ(out.result, IBVR_SUCCESS);
    size_t beside = 0, over = 0;
    for (uint32_t j = 0; j < eye.height; ++j)
        for (uint32_t i = 0; i < eye.width; ++i) {
            double hit[3];
            if (!pixelHitsPlaneZ(eye, i + 0.5, j + 0.5, 0.0, hit) || std::fabs(hit[1]) > 0.4) continue;
            const double x = std::fabs(hit[0]);
            const uint8_t* p = &out.pixels[(size_t(j) * eye.width + i) * 4];
            if (x > 0.56 && x < 0.64) {  // the back quad; one view's sight of it is blocked
                EXPECT_LE(p[0], 6) << i << "," << j;
                EXPECT_GE(p[2], 194) << i << "," << j;
                ++beside;
            } else if (x < 0.4) {  // the front quad, seen by both
                EXPECT_GE(p[0], 194) << i << "," << j;
                EXPECT_LE(p[2], 6) << i << "," << j;
                ++over;
            }
        }
    EXPECT_GT(beside, 20u);
    EXPECT_GT(over, 100u);
}

TEST_F(GlTest, OnlyTheNearestProxyLayerContributesUnlessAllLayers) {
    const std::vector<Camera> cams = {makeCamera({0, 0, 5}, {0, 0, 0}, {0, 1, 0}, 30, 32, 32)};
    AssetPtr asset = openAsset(encode(makeTwoLayerAsset(cams, {100, 0, 0, 128}, {0, 0, 200, 255})));
    RendererPtr r = makeRenderer(asset.get());
    ASSERT_TRUE(r);
    ibvr::samples::OffscreenFramebuffer fb;
    std::string err;
    ASSERT_TRUE(fb.create(32, 32, &err)) << err;
    for (const uint32_t flags : {0u, uint32_t(IBVR_DRAW_ALL_LAYERS)}) {
        fb.bind();
        glClearColor(0, 0, 0, 0);
        glClearDepthf(1.0f);
        glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
        ibvr_view v = viewFor(asset.get(), cams[0]);
        v.flags = flags;
        ASSERT_EQ(ibvr_renderer_draw(r.get(), &v), IBVR_SUCCESS);
        const std::vector<uint8_t> px = fb.readTopDown();
        const uint8_t* centre = &px[(size_t(16) * 32 + 16) * 4];
        const uint8_t* rim = &px[(size_t(16) * 32 + 8) * 4];  // on the large quad only
        EXPECT_NEAR(rim[2], 200, 1) << "flags " << flags;
        EXPECT_NEAR(rim[3], 255, 1) << "flags " << flags;
        if (flags == 0) {
            // The key view's pixel already integrates everything behind the small quad.
            EXPECT_NEAR(centre[0], 100, 1);
            EXPECT_NEAR(centre[3], 128, 1);
        } else {
            // The seed paper's compositing: the back layer samples the same pixel, counted twice.
            const double k = 1 - 128.0 / 255;
            EXPECT_NEAR(centre[0], 100 + k * 100, 1.5);
            EXPECT_NEAR(centre[3], 128 + k * 128, 1.5);
        }
    }
    glBindFramebuffer(GL_FRAMEBUFFER, 0);
}

TEST_F(GlTest, CompositesPremultipliedOverHostBackground) {
    const auto cams = threeCameras(32, 32);
    const auto shade = [](uint32_t, const double*) { return std::array<uint8_t, 4>{96, 48, 0, 128}; };
    AssetPtr asset = openAsset(encode(makeQuadAsset(cams, shade)));
    RendererPtr r = makeRenderer(asset.get());
    ASSERT_TRUE(r);
    const RenderResult out = renderWith(r.get(), asset.get(), cams[0], {0.2f, 0.4f, 1.0f, 1.0f});
    ASSERT_EQ(out.result, IBVR_SUCCESS);
    // Centre pixel: src + (1 - a) * dst with a = 128/255.
    const uint8_t* p = &out.pixels[(size_t(16) * 32 + 16) * 4];
    const double k = 1 - 128.0 / 255;
    EXPECT_NEAR(p[0], 96 + k * 0.2 * 255, 1.5);
    EXPECT_NEAR(p[1], 48 + k * 0.4 * 255, 1.5);
    EXPECT_NEAR(p[2], 0 + k * 1.0 * 255, 1.5);
    EXPECT_NEAR(p[3], 128 + k * 255, 1.5);
    // A corner is off the quad: the background is untouched.
    EXPECT_NEAR(out.pixels[0], 0.2 * 255, 1);
    EXPECT_NEAR(out.pixels[2], 255, 1);
}

TEST_F(GlTest, HonoursHostDepthBufferWithoutWritingIt) {
    const auto cams = threeCameras(32, 32);
    const auto shade = [](uint32_t, const double*) { return std::array<uint8_t, 4>{255, 255, 255, 255}; };
    AssetPtr asset = openAsset(encode(makeQuadAsset(cams, shade)));
    RendererPtr r = makeRenderer(asset.get());
    ASSERT_TRUE(r);
    ibvr::samples::OffscreenFramebuffer fb;
    std::string err;
    ASSERT_TRUE(fb.create(32, 32, &err)) << err;
    fb.bind();
    glClearColor(0, 0, 0, 1);
    glClearDepthf(1.0f);
    glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
    // Host geometry in front of everything on the left half: depth 0 there.
    glEnable(GL_SCISSOR_TEST);
    glScissor(0, 0, 16, 32);
    glClearDepthf(0.0f);
    glClear(GL_DEPTH_BUFFER_BIT);
    glDisable(GL_SCISSOR_TEST);
    ibvr_view v = viewFor(asset.get(), cams[0]);
    ASSERT_EQ(ibvr_renderer_draw(r.get(), &v), IBVR_SUCCESS);
    std::vector<uint8_t> px = fb.readTopDown();
    EXPECT_EQ(px[(size_t(16) * 32 + 8) * 4], 0);     // left: hidden by the host's depth
    EXPECT_EQ(px[(size_t(16) * 32 + 24) * 4], 255);  // right: drawn
    // With IBVR_DRAW_NO_DEPTH_TEST the host's depth is ignored.
    glClearColor(0, 0, 0, 1);
    glClear(GL_COLOR_BUFFER_BIT);
    v.flags = IBVR_DRAW_NO_DEPTH_TEST;
    ASSERT_EQ(ibvr_renderer_draw(r.get(), &v), IBVR_SUCCESS);
    px = fb.readTopDown();
    EXPECT_EQ(px[(size_t(16) * 32 + 8) * 4], 255);  // depth test off: drawn over the host's geometry
    glBindFramebuffer(GL_FRAMEBUFFER, 0);
}

TEST_F(GlTest, DepthWriteFlagWritesProxyDepth) {
    // Without IBVR_DRAW_DEPTH_WRITE the depth buffer stays as the host cleared it (1.0) where the
    // proxy was drawn; with it, the proxy's depth (< 1) is written. ES cannot read depth back, so a
    // full-screen white pass at depth 1 with GL_EQUAL reveals where the depth is still 1.
    const auto cams = threeCameras(32, 32);
    const auto shade = [](uint32_t, const double*) { return std::array<uint8_t, 4>{0, 0, 0, 0}; };
    AssetPtr asset = openAsset(encode(makeQuadAsset(cams, shade)));
    RendererPtr r = makeRenderer(asset.get());
    ASSERT_TRUE(r);
    ibvr::samples::OffscreenFramebuffer fb;
    std::string err;
    ASSERT_TRUE(fb.create(32, 32, &err)) << err;
    for (uint32_t flags : {0u, unsigned(IBVR_DRAW_DEPTH_WRITE)}) {
        fb.bind();
        glClearColor(0, 0, 0, 0);
        glClearDepthf(1.0f);
        glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
        ibvr_view v = viewFor(asset.get(), cams[0]);
        v.flags = flags;
        ASSERT_EQ(ibvr_renderer_draw(r.get(), &v), IBVR_SUCCESS);
        // Host geometry drawn afterwards at the far plane, only where the depth is still 1.
        glEnable(GL_DEPTH_TEST);
        glDepthFunc(GL_EQUAL);
        glDepthMask(GL_FALSE);
        static const char* vs =
            "#version 300 es\nvoid main(){vec2 "
            "p=vec2(float((gl_VertexID&1)*4-1),float((gl_VertexID&2)*2-1));gl_Position=vec4(p,1.0,1.0);}";
        static const char* fs = "#version 300 es\nprecision mediump float;out vec4 o;void main(){o=vec4(1.0);}";
        GLuint prog = glCreateProgram();
        for (auto [type, src] : {std::pair{GL_VERTEX_SHADER, vs}, std::pair{GL_FRAGMENT_SHADER, fs}}) {
            GLuint sh = glCreateShader(type);
            glShaderSource(sh, 1, &src, nullptr);
            glCompileShader(sh);
            glAttachShader(prog, sh);
            glDeleteShader(sh);
        }
        glLinkProgram(prog);
        glUseProgram(prog);
        GLuint vao;
        glGenVertexArrays(1, &vao);
        glBindVertexArray(vao);
        glDrawArrays(GL_TRIANGLES, 0, 3);
        glBindVertexArray(0);
        glDeleteVertexArrays(1, &vao);
        glUseProgram(0);
        glDeleteProgram(prog);
        glDepthFunc(GL_LESS);
        glDepthMask(GL_TRUE);
        glDisable(GL_DEPTH_TEST);
        const std::vector<uint8_t> px = fb.readTopDown();
        const uint8_t centre = px[(size_t(16) * 32 + 16) * 4];
        if (flags == 0)
            EXPECT_EQ(centre, 255) << "depth was written without IBVR_DRAW_DEPTH_WRITE";
        else
            EXPECT_EQ(centre, 0) << "IBVR_DRAW_DEPTH_WRITE did not write the proxy's depth";
        EXPECT_EQ(px[0], 255);  // off the proxy the depth stays 1 in both cases
    }
    glBindFramebuffer(GL_FRAMEBUFFER, 0);
}

struct GlSnapshot {
    GLint ints[48] = {};
    GLboolean bools[12] = {};
    GLfloat floats[5] = {};
    bool operator==(const GlSnapshot& o) const {
        return std::memcmp(ints, o.ints, sizeof(ints)) == 0 && std::memcmp(bools, o.bools, sizeof(bools)) == 0 &&
               std::memcmp(floats, o.floats, sizeof(floats)) == 0;
    }
};

GlSnapshot snapshot() {
    GlSnapshot s;
    int n = 0;
    for (GLenum e : {GL_CURRENT_PROGRAM,
                     GL_VERTEX_ARRAY_BINDING,
                     GL_ARRAY_BUFFER_BINDING,
                     GL_ACTIVE_TEXTURE,
                     GL_PIXEL_UNPACK_BUFFER_BINDING,
                     GL_BLEND_SRC_RGB,
                     GL_BLEND_DST_RGB,
                     GL_BLEND_SRC_ALPHA,
                     GL_BLEND_DST_ALPHA,
                     GL_BLEND_EQUATION_RGB,
                     GL_BLEND_EQUATION_ALPHA,
                     GL_DEPTH_FUNC,
                     GL_UNPACK_ALIGNMENT,
                     GL_UNPACK_ROW_LENGTH,
                     GL_UNPACK_SKIP_ROWS,
                     GL_UNPACK_SKIP_PIXELS,
                     GL_UNPACK_IMAGE_HEIGHT,
                     GL_UNPACK_SKIP_IMAGES,
                     GL_DRAW_FRAMEBUFFER_BINDING,
                     GL_READ_FRAMEBUFFER_BINDING,
                     GL_ELEMENT_ARRAY_BUFFER_BINDING})
        glGetIntegerv(e, &s.ints[n++]);
    glGetIntegerv(GL_VIEWPORT, &s.ints[n]);
    n += 4;
    GLint active = 0;
    glGetIntegerv(GL_ACTIVE_TEXTURE, &active);
    for (int u = 0; u < 3; ++u) {
        glActiveTexture(GLenum(GL_TEXTURE0 + u));
        glGetIntegerv(GL_TEXTURE_BINDING_2D, &s.ints[n++]);
        glGetIntegerv(GL_TEXTURE_BINDING_2D_ARRAY, &s.ints[n++]);
        glGetIntegerv(GL_SAMPLER_BINDING, &s.ints[n++]);
    }
    glActiveTexture(GLenum(active));
    int b = 0;
    for (GLenum e :
         {GL_BLEND, GL_DEPTH_TEST, GL_CULL_FACE, GL_SAMPLE_ALPHA_TO_COVERAGE, GL_SCISSOR_TEST, GL_STENCIL_TEST})
        s.bools[b++] = glIsEnabled(e);
    glGetBooleanv(GL_DEPTH_WRITEMASK, &s.bools[b++]);
    glGetBooleanv(GL_COLOR_WRITEMASK, &s.bools[b]);
    glGetFloatv(GL_COLOR_CLEAR_VALUE, s.floats);
    glGetFloatv(GL_DEPTH_CLEAR_VALUE, &s.floats[4]);
    return s;
}

TEST_F(GlTest, RestoresTheGlStateItTouches) {
    const auto cams = threeCameras(32, 32);
    AssetPtr asset = openAsset(encode(makeQuadAsset(cams, quadPattern)));
    ibvr::samples::OffscreenFramebuffer fb;
    std::string err;
    ASSERT_TRUE(fb.create(32, 32, &err)) << err;
    fb.bind();
    // A host with unusual state everywhere the runtime goes.
    GLuint tex[4], buf[2], vao, sampler;
    glGenTextures(4, tex);
    glGenBuffers(2, buf);
    glGenVertexArrays(1, &vao);
    glGenSamplers(1, &sampler);
    glBindVertexArray(vao);
    glBindBuffer(GL_ARRAY_BUFFER, buf[0]);
    glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, buf[1]);
    glActiveTexture(GL_TEXTURE0);
    glBindTexture(GL_TEXTURE_2D, tex[0]);
    glBindTexture(GL_TEXTURE_2D_ARRAY, tex[1]);
    glBindSampler(0, sampler);
    glActiveTexture(GL_TEXTURE1);
    glBindTexture(GL_TEXTURE_2D, tex[2]);
    glBindTexture(GL_TEXTURE_2D_ARRAY, tex[3]);
    glActiveTexture(GL_TEXTURE2);
    glEnable(GL_CULL_FACE);
    glEnable(GL_BLEND);
    glBlendFuncSeparate(GL_SRC_COLOR, GL_DST_ALPHA, GL_ZERO, GL_CONSTANT_COLOR);
    glBlendEquationSeparate(GL_FUNC_SUBTRACT, GL_MAX);
    glDepthFunc(GL_GREATER);
    glDepthMask(GL_TRUE);
    glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
    glPixelStorei(GL_UNPACK_ROW_LENGTH, 7);
    glViewport(3, 4, 20, 21);
    glColorMask(GL_TRUE, GL_FALSE, GL_TRUE, GL_TRUE);
    glClearColor(0.25f, 0.5f, 0.75f, 0.125f);
    glClearDepthf(0.375f);
    glEnable(GL_SCISSOR_TEST);
    glScissor(1, 1, 30, 30);
    // Separate read and draw framebuffers: both bindings must come back.
    ibvr::samples::OffscreenFramebuffer read_fb;
    ASSERT_TRUE(read_fb.create(8, 8, &err)) << err;
    fb.bind();
    GLint read_name = 0;
    read_fb.bind();
    glGetIntegerv(GL_FRAMEBUFFER_BINDING, &read_name);
    fb.bind();
    glBindFramebuffer(GL_READ_FRAMEBUFFER, GLuint(read_name));
    glViewport(3, 4, 20, 21);
    const GlSnapshot before = snapshot();
    {
        RendererPtr r = makeRenderer(asset.get());
        ASSERT_TRUE(r);
        EXPECT_TRUE(snapshot() == before) << "ibvr_renderer_create changed the GL state";
        ibvr_view v = viewFor(asset.get(), cams[1]);
        v.viewport[0] = 0, v.viewport[1] = 0, v.viewport[2] = 32, v.viewport[3] = 32;
        ASSERT_EQ(ibvr_renderer_draw(r.get(), &v), IBVR_SUCCESS);
        EXPECT_TRUE(snapshot() == before) << "ibvr_renderer_draw changed the GL state";
        v.flags = IBVR_DRAW_ALL_LAYERS;
        ASSERT_EQ(ibvr_renderer_draw(r.get(), &v), IBVR_SUCCESS);
        EXPECT_TRUE(snapshot() == before) << "ibvr_renderer_draw (IBVR_DRAW_ALL_LAYERS) changed the GL state";
        GlSnapshot after = snapshot();
        for (int i = 0; i < 48; ++i) EXPECT_EQ(before.ints[i], after.ints[i]) << "int state " << i;
        for (int i = 0; i < 12; ++i) EXPECT_EQ(before.bools[i], after.bools[i]) << "bool state " << i;
        for (int i = 0; i < 5; ++i) EXPECT_EQ(before.floats[i], after.floats[i]) << "float state " << i;
    }
    glDisable(GL_CULL_FACE);
    glDisable(GL_BLEND);
    glDisable(GL_SCISSOR_TEST);
    glColorMask(GL_TRUE, GL_TRUE, GL_TRUE, GL_TRUE);
    glClearColor(0, 0, 0, 0);
    glClearDepthf(1.0f);
    glBlendFuncSeparate(GL_ONE, GL_ZERO, GL_ONE, GL_ZERO);
    glBlendEquationSeparate(GL_FUNC_ADD, GL_FUNC_ADD);
    glDepthFunc(GL_LESS);
    glPixelStorei(GL_UNPACK_ALIGNMENT, 4);
    glPixelStorei(GL_UNPACK_ROW_LENGTH, 0);
    glBindSampler(0, 0);
    glBindVertexArray(0);
    glDeleteSamplers(1, &sampler);
    glDeleteVertexArrays(1, &vao);
    glDeleteBuffers(2, buf);
    glDeleteTextures(4, tex);
    glActiveTexture(GL_TEXTURE0);
    glBindFramebuffer(GL_FRAMEBUFFER, 0);
}

TEST_F(GlTest, GetProcAddressPathMatchesLinkedPath) {
    const auto cams = threeCameras(32, 32);
    AssetPtr asset = openAsset(encode(makeQuadAsset(cams, quadPattern)));
    ibvr_renderer_create_info info{};
    info.get_proc_address = ibvr::samples::HeadlessGl::getProcAddress;
    RendererPtr a = makeRenderer(asset.get(), &info);
    RendererPtr b = makeRenderer(asset.get());
    ASSERT_TRUE(a && b);
    const Camera novel = makeCamera({0.5, -0.4, 4.8}, {0, 0, 0}, {0, 1, 0}, 30, 32, 32);
    EXPECT_EQ(renderWith(a.get(), asset.get(), novel).pixels, renderWith(b.get(), asset.get(), novel).pixels);
    // A loader that lacks a function fails creation with a message naming it.
    info.get_proc_address = [](const char* name) -> ibvr_gl_proc {
        return std::strcmp(name, "glTexImage3D") == 0 ? nullptr : ibvr::samples::HeadlessGl::getProcAddress(name);
    };
    ibvr_renderer* r = nullptr;
    ibvr_error err{};
    EXPECT_EQ(ibvr_renderer_create(asset.get(), &info, &r, &err), IBVR_ERROR_GL);
    EXPECT_EQ(r, nullptr);
    EXPECT_NE(std::string(err.message).find("glTexImage3D"), std::string::npos) << err.message;
}

// Key views from coneCameras with distinct colours, so any view substituted for another shows.
std::array<uint8_t, 4> viewColour(uint32_t view, const double* hit) {
    return {uint8_t((view * 53) % 256), uint8_t((view * 97 + 30) % 256), uint8_t(std::lround((hit[0] + 1) * 100)), 255};
}

TEST_F(GlTest, TextureCapOfATenthGivesTheSameImages) {
    const auto cams = coneCameras(60, 48);
    AssetPtr asset = openAsset(encode(makeQuadAsset(cams, viewColour, {4, true})));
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
        const RenderResult a = renderWith(full.get(), asset.get(), eye);
        const RenderResult b = renderWith(capped.get(), asset.get(), eye);
        ASSERT_EQ(b.result, IBVR_SUCCESS);
        EXPECT_EQ(b.stats.slot_count, 6u);
        EXPECT_LE(b.stats.resident_views, 6u);
        EXPECT_LE(b.stats.texture_bytes, capped_info.texture_memory_cap);
        EXPECT_EQ(b.stats.fallbacks, 0u) << "frame " << f;
        EXPECT_GT(a.stats.views_used, 1u);
        size_t over = 0;
        EXPECT_EQ(maxDiff(a.pixels, b.pixels, 0, &over), 0) << "frame " << f << ": " << over << " pixels differ";
        if (f > 0) streamed += b.stats.uploads;
    }
    EXPECT_GT(streamed, 0u) << "the capped renderer never streamed";
}

TEST_F(GlTest, UploadBudgetFallsBackThenConverges) {
    const auto cams = coneCameras(60, 48);
    AssetPtr asset = openAsset(encode(makeQuadAsset(cams, viewColour, {4, true})));
    ibvr_renderer_create_info info{};
    info.max_uploads_per_draw = 1;
    info.prefetch_per_draw = -1;
    RendererPtr budget = makeRenderer(asset.get(), &info);
    RendererPtr exact = makeRenderer(asset.get());
    ASSERT_TRUE(budget && exact);
    const Camera a = makeCamera({0.5, 0.2, 8}, {0, 0, 0}, {0, 1, 0}, 20, 48, 48);
    const Camera b = makeCamera({-3.5, -2.0, 7}, {0, 0, 0}, {0, 1, 0}, 20, 48, 48);
    renderWith(budget.get(), asset.get(), a);
    RenderResult first_b = renderWith(budget.get(), asset.get(), b);
    EXPECT_LE(first_b.stats.uploads, 1u);
    EXPECT_GT(first_b.stats.fallbacks, 0u);  // the jump needs views that are not resident yet
    // The frame says it is not complete, and how much is missing of how much it wanted.
    EXPECT_EQ(first_b.stats.frame_complete, 0u);
    EXPECT_GT(first_b.stats.views_missing, 0u);
    EXPECT_GE(first_b.stats.views_wanted, first_b.stats.views_missing);
    EXPECT_EQ(first_b.stats.prefetched, 0u);  // prefetch is off
    const RenderResult ref = renderWith(exact.get(), asset.get(), b);
    EXPECT_EQ(ref.stats.frame_complete, 1u);
    EXPECT_EQ(ref.stats.views_missing, 0u);
    EXPECT_GT(ref.stats.views_wanted, 0u);
    const std::vector<uint8_t>& want = ref.pixels;
    // Complete frames are exact: the first frame that reports complete equals the unlimited one.
    RenderResult out;
    int complete_at = -1;
    for (int i = 0; i < 12; ++i) {
        out = renderWith(budget.get(), asset.get(), b);
        if (out.stats.frame_complete && complete_at < 0) {
            complete_at = i;
            EXPECT_EQ(out.pixels, want) << "frame " << i << " says complete";
        }
    }
    EXPECT_GE(complete_at, 0);
    EXPECT_EQ(out.stats.fallbacks, 0u);
    EXPECT_EQ(out.stats.views_wanted, ref.stats.views_wanted);
    EXPECT_EQ(out.pixels, want);
}

// ibvr_frame_stats grew after 0.1: a caller with the 0.1 layout (struct_size 0 or
// IBVR_FRAME_STATS_SIZE_0_1) gets exactly those bytes and nothing written past them.
TEST_F(GlTest, FrameStatsOfTheFirstLayoutAreFilledNoFurther) {
    const auto cams = threeCameras(32, 32);
    AssetPtr asset = openAsset(encode(makeQuadAsset(cams, quadPattern)));
    RendererPtr r = makeRenderer(asset.get());
    ASSERT_TRUE(r);
    const RenderResult full = renderWith(r.get(), asset.get(), cams[0]);
    EXPECT_EQ(full.stats.frame_complete, 1u);
    for (uint32_t size : {0u, IBVR_FRAME_STATS_SIZE_0_1}) {
        std::vector<uint8_t> buf(sizeof(ibvr_frame_stats) + 16, 0xab);
        std::memcpy(buf.data(), &size, sizeof size);
        ASSERT_EQ(ibvr_renderer_get_stats(r.get(), reinterpret_cast<ibvr_frame_stats*>(buf.data())), IBVR_SUCCESS);
        for (size_t i = IBVR_FRAME_STATS_SIZE_0_1; i < buf.size(); ++i)
            ASSERT_EQ(buf[i], 0xab) << size << " byte " << i;
        ibvr_frame_stats got{};
        std::memcpy(&got, buf.data(), IBVR_FRAME_STATS_SIZE_0_1);
        EXPECT_EQ(got.struct_size, size);
        EXPECT_EQ(got.views_used, full.stats.views_used);
        EXPECT_EQ(got.texture_bytes, full.stats.texture_bytes);
    }
    ibvr_frame_stats odd{};
    odd.struct_size = IBVR_FRAME_STATS_SIZE_0_1 + 4;
    EXPECT_EQ(ibvr_renderer_get_stats(r.get(), &odd), IBVR_ERROR_INVALID_ARGUMENT);
}

struct LogCapture {
    std::vector<std::string> warnings;
    static void fn(void* user, ibvr_log_level level, const char* msg) {
        if (level >= IBVR_LOG_WARNING) static_cast<LogCapture*>(user)->warnings.push_back(msg);
    }
};

TEST_F(GlTest, CorruptKeyViewIsLoggedAndLeftOut) {
    const auto cams = threeCameras(40, 40);
    formats::AssetData data = makeQuadAsset(cams, quadPattern);
    std::vector<uint8_t> bytes = encode(data);
    // Flip a byte in the middle of key view 0's zstd frame: the file still opens (payloads are
    // checked when decoded), the view fails its checksum when it streams in.
    formats::AssetReader reader;
    ASSERT_TRUE(reader.openMemory(bytes.data(), bytes.size(), "x").ok());
    bool flipped = false;
    for (const auto& s : reader.sections())
        if (s.name == "key_view[0]") {
            bytes[size_t(s.offset + s.stored_size / 2)] ^= 0x5a;
            flipped = true;
        }
    ASSERT_TRUE(flipped);
    LogCapture log;
    ibvr_asset_open_info oi{};
    oi.log = {LogCapture::fn, &log, IBVR_LOG_DEBUG};
    AssetPtr asset = openAsset(bytes, &oi);
    ASSERT_TRUE(asset);
    ibvr_renderer_create_info ri{};
    ri.log = {LogCapture::fn, &log, IBVR_LOG_DEBUG};
    RendererPtr r = makeRenderer(asset.get(), &ri);
    ASSERT_TRUE(r);
    const RenderResult out = renderWith(r.get(), asset.get(), cams[0]);
    ASSERT_EQ(out.result, IBVR_SUCCESS);
    EXPECT_EQ(out.stats.failed_views, 1u);
    ASSERT_FALSE(log.warnings.empty());
    EXPECT_NE(log.warnings[0].find("key_view[0]"), std::string::npos) << log.warnings[0];
    // The frame is what an asset without view 0 gives: the same asset with view 0 invisible.
    for (auto& w : data.visibility.bits) w &= ~uint64_t(1);
    AssetPtr without = openAsset(encode(data));
    RendererPtr r2 = makeRenderer(without.get());
    EXPECT_EQ(out.pixels, renderWith(r2.get(), without.get(), cams[0]).pixels);
    EXPECT_GT(out.stats.triangles_drawn, 0u);
}

TEST_F(GlTest, CreateDrawDestroyCyclesReleaseEverything) {
    const auto cams = threeCameras(32, 32);
    const auto bytes = encode(makeQuadAsset(cams, quadPattern));
    CountingAllocator counter;
    for (int cycle = 0; cycle < 5; ++cycle) {
        ibvr_asset_open_info oi{};
        oi.allocator = {CountingAllocator::alloc, CountingAllocator::release, &counter};
        AssetPtr asset = openAsset(bytes, &oi);
        ibvr_renderer_create_info ri{};
        ri.allocator = oi.allocator;
        ri.texture_memory_cap = 1;  // one slot: exercises eviction too
        RendererPtr r = makeRenderer(asset.get(), &ri);
        ASSERT_TRUE(r);
        for (const Camera& c : cams) EXPECT_EQ(renderWith(r.get(), asset.get(), c).result, IBVR_SUCCESS);
    }
    EXPECT_GT(counter.total, 0u);
    EXPECT_EQ(counter.live, 0u);
    EXPECT_EQ(glGetError(), GLenum(GL_NO_ERROR));
}

}  // namespace

TEST_F(GlTest, UsedViewsListWhatTheLastDrawBlended) {
    // Orthographic key views 20 degrees either side of +z and one looking from -z that no vertex
    // sees (its visibility bits cleared): from the bisector exactly the first two are blended.
    const double s = std::sin(20 * M_PI / 180) * 5, c5 = std::cos(20 * M_PI / 180) * 5;
    const std::vector<Camera> cams = {makeCamera({s, 0, c5}, {0, 0, 0}, {0, 1, 0}, 30, 48, 48, 3.0),
                                      makeCamera({-s, 0, c5}, {0, 0, 0}, {0, 1, 0}, 30, 48, 48, 3.0),
                                      makeCamera({0, 0, -5}, {0, 0, 0}, {0, 1, 0}, 30, 48, 48, 3.0)};
    const auto shade = [](uint32_t, const double*) { return std::array<uint8_t, 4>{50, 50, 50, 255}; };
    formats::AssetData data = makeQuadAsset(cams, shade);
    for (uint64_t& word : data.visibility.bits) word &= ~uint64_t(4);
    AssetPtr asset = openAsset(encode(data));
    RendererPtr r = makeRenderer(asset.get());
    ASSERT_TRUE(r);
    uint32_t count = 99;
    ASSERT_EQ(ibvr_renderer_get_used_views(r.get(), nullptr, 0, &count), IBVR_SUCCESS);
    EXPECT_EQ(count, 0u);  // nothing drawn yet
    const RenderResult out =
        renderWith(r.get(), asset.get(), makeCamera({0, 0, 5}, {0, 0, 0}, {0, 1, 0}, 30, 48, 48, 3.0));
    ASSERT_EQ(out.result, IBVR_SUCCESS);
    uint32_t views[4] = {7, 7, 7, 7};
    ASSERT_EQ(ibvr_renderer_get_used_views(r.get(), views, 4, &count), IBVR_SUCCESS);
    EXPECT_EQ(count, out.stats.views_used);
    ASSERT_EQ(count, 2u);
    EXPECT_EQ(views[0], 0u);
    EXPECT_EQ(views[1], 1u);
    EXPECT_EQ(views[2], 7u);  // untouched past the count
    // A short buffer gets the first ones and the full count.
    uint32_t one = 7;
    ASSERT_EQ(ibvr_renderer_get_used_views(r.get(), &one, 1, &count), IBVR_SUCCESS);
    EXPECT_EQ(count, 2u);
    EXPECT_EQ(one, 0u);
    EXPECT_EQ(ibvr_renderer_get_used_views(r.get(), nullptr, 1, &count), IBVR_ERROR_INVALID_ARGUMENT);
    // Stats by the caller's layout: the current one, or refused (and untouched) for an unknown size.
    ibvr_frame_stats stats{};
    stats.struct_size = sizeof stats;
    ASSERT_EQ(ibvr_renderer_get_stats(r.get(), &stats), IBVR_SUCCESS);
    EXPECT_EQ(stats.views_used, 2u);
    EXPECT_EQ(stats.struct_size, sizeof stats);
    ibvr_frame_stats newer{};
    newer.struct_size = sizeof newer + 16;
    EXPECT_EQ(ibvr_renderer_get_stats(r.get(), &newer), IBVR_ERROR_INVALID_ARGUMENT);
    EXPECT_EQ(newer.views_used, 0u);
}

// Every view-count program against the 9-view one (runtime_test_util.h, expectProgramsAgree).
TEST_F(GlTest, EveryViewCountProgramBlendsLikeTheNineViewOne) {
    const auto shade = [](uint32_t view, const double* hit) {
        return std::array<uint8_t, 4>{uint8_t(20 + 9 * view), uint8_t(std::lround((hit[0] + 1) * 100)),
                                      uint8_t(std::lround((hit[1] + 1) * 100)), 255};
    };
    expectProgramsAgree(makeQuadAsset(programRingCameras(), shade, {.grid = 12}));
    // 4 views per vertex: dense cameras, so that some triangles need the 12-view program.
    expectProgramsAgree(makeQuadAsset(denseRingCameras(), shade, {.grid = 4}), 4);
}
