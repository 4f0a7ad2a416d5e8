// tests/baker/test_raycast.cpp: the ray caster against closed forms and its own invariants
// (ibvr/baker/raycast.h states what an image means; these tests hold it to that).
#include "raycast_test_util.h"

#include <ibvr/baker/raycast.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <memory>
#include <numbers>
#include <vector>

namespace {

using namespace raycast_test;

// --- closed forms ------------------------------------------------------------------------------

// A uniform sphere (signed-distance field, sharp TF edge at 0): alpha = 1 - exp(-sigma * chord)
// with sigma = -ln(1 - a)/ref, premultiplied colour = rgb * alpha.
void checkSphere(const Camera& cam, double step) {
    const int n = 48;
    const double c[3] = {23.5, 23.5, 23.5}, radius = 18.0;
    auto vol =
        makeVolume(n, [&](double x, double y, double z) { return radius - std::hypot(x - c[0], y - c[1], z - c[2]); });
    const double a = 0.04, sigma = -std::log(1 - a);
    RenderParams p;
    p.step = step;
    p.termination_transmittance = 0;
    auto rc = makeCaster(*vol, stepTf(0.0, a), p);
    const ImageRGBA img = truth(*rc, cam);
    double worst = 0, sum = 0;
    int counted = 0;
    for (uint32_t j = 0; j < cam.height; ++j)
        for (uint32_t i = 0; i < cam.width; ++i) {
            double o[3], d[3];
            pixelRay(cam, i, j, o, d);
            const double b = lineDistance(c, o, d);
            const float* px = &img.rgba[(size_t(j) * cam.width + i) * 4];
            if (b > 0.9 * radius) {
                if (b > radius + 1.5) {
                    EXPECT_EQ(px[3], 0.0f) << "outside the sphere at " << i << "," << j;
                }
                continue;
            }
            const double chord = 2 * std::sqrt(radius * radius - b * b);
            const double expect = 1 - std::exp(-sigma * chord);
            const double err = std::fabs(px[3] - expect);
            worst = std::max(worst, err);
            sum += err;
            ++counted;
            // Premultiplied colour is exactly the TF colour times alpha for a uniform colour.
            EXPECT_NEAR(px[0], 1.0 * px[3], 1e-5);
            EXPECT_NEAR(px[1], 0.5 * px[3], 1e-5);
            EXPECT_NEAR(px[2], 0.25 * px[3], 1e-5);
        }
    ASSERT_GT(counted, int(cam.width * cam.height / 4));
    // Each end of the chord is resolved to within one step: |d alpha| <= 2 sigma step (1 - alpha).
    EXPECT_LT(worst, 2 * sigma * step + 2e-3);
    EXPECT_LT(sum / counted, 3e-3);
}

TEST(RayCast, UniformSphereOrthographic) { checkSphere(orthoAlongY(23.5, 23.5, 44, 40, 40), 0.5); }

TEST(RayCast, UniformSpherePerspective) {
    Camera cam = perspective(23.5, 23.5, 23.5, 80, 40, 40, 30);
    checkSphere(cam, 0.37);
}

// Opacity correction: a homogeneous box seen face-on has alpha = 1 - (1 - a)^(L/ref) for ANY step,
// because each sample's opacity is corrected for the length it stands for (incl. the last one).
TEST(RayCast, OpacityCorrectionIsExactForEveryStep) {
    const int n = 24;
    auto vol = makeVolume(
        n, [](double, double, double) { return 1.0; }, 0.5);  // box [0, 11.5]^3
    const double a = 0.1, ref = 0.8, length = 11.5;
    TransferFunction tf = stepTf(0.5, a, 0.02, ref);
    for (double step : {0.1, 0.25, 0.37, 0.8, 1.3}) {
        RenderParams p;
        p.step = step;
        p.termination_transmittance = 0;
        auto rc = makeCaster(*vol, tf, p);
        const ImageRGBA img = truth(*rc, orthoAlongY(5.75, 5.75, 8, 8, 8));
        const double expect = 1 - std::pow(1 - a, length / ref);
        for (size_t i = 3; i < img.rgba.size(); i += 4) ASSERT_NEAR(img.rgba[i], expect, 2e-6) << "step " << step;
        EXPECT_NEAR(img.rgba[0], expect, 2e-6);  // colour r = 1
    }
}

// --- ray slices -----------------------------------------------------------------------------------

TEST(RayCast, SliceBeforeTheBoxEqualsTheFullRender) {
    auto vol = blobs();
    RenderParams p;
    p.termination_transmittance = 0;
    auto rc = makeCaster(*vol, smoothTf(), p);
    const Camera cam = perspective(19.5, 19.5, 19.5, 90, 36, 32);
    double dmin, dmax;
    ibvr::baker::depthRange(vol->info(), cam, &dmin, &dmax);
    std::vector<ImageRGBA> slices;
    ASSERT_TRUE(
        rc->renderSlices(cam, {dmin - 5, dmin + 0.3 * (dmax - dmin), dmin + 0.6 * (dmax - dmin)}, &slices, nullptr)
            .ok());
    const ImageRGBA full = truth(*rc, cam);
    ASSERT_EQ(slices.size(), 3u);
    ASSERT_GT(alphaSum(full), 10.0);
    // Same samples, same weights; only the association of the composite differs.
    EXPECT_LT(maxAbsDiff(slices[0], full), 2e-6);
}

TEST(RayCast, SliceEqualsTruthClippedAtItsPlane) {
    auto vol = blobs();
    const Camera cam = perspective(19.5, 19.5, 19.5, 90, 32, 32);
    const auto depths = ibvr::baker::evenSliceDepths(vol->info(), cam, 5);
    RenderParams p;
    p.termination_transmittance = 0;
    p.step = 0.43;
    auto rc = makeCaster(*vol, smoothTf(), p);
    std::vector<ImageRGBA> slices;
    ASSERT_TRUE(rc->renderSlices(cam, depths, &slices, nullptr).ok());
    for (size_t k = 0; k < depths.size(); ++k) {
        RenderParams pk = p;
        pk.clip = {ibvr::baker::slicePlane(cam, depths[k])};
        auto rck = makeCaster(*vol, smoothTf(), pk);
        EXPECT_LT(maxAbsDiff(slices[k], truth(*rck, cam)), 2e-6) << "slice " << k;
    }
    EXPECT_GT(alphaSum(slices[1]), 1.0);
    EXPECT_EQ(alphaSum(slices[4]), alphaSum(slices[4]));  // finite
}

TEST(RayCast, FrontSlicesAreTheRayInFrontOfEachPlane) {
    auto vol = blobs();
    const Camera cam = perspective(19.5, 19.5, 19.5, 90, 32, 32);
    // Plane 0 inside the box: its front slice holds what lies before it, too.
    double dmin, dmax;
    ibvr::baker::depthRange(vol->info(), cam, &dmin, &dmax);
    const std::vector<double> depths = {dmin + 0.4 * (dmax - dmin), dmin + 0.55 * (dmax - dmin),
                                        dmin + 0.7 * (dmax - dmin)};
    RenderParams p;
    p.termination_transmittance = 0;
    p.step = 0.43;
    auto rc = makeCaster(*vol, smoothTf(), p);
    std::vector<ImageRGBA> slices, fronts, plain;
    ASSERT_TRUE(rc->renderSlices(cam, depths, &slices, nullptr, &fronts).ok());
    ASSERT_TRUE(rc->renderSlices(cam, depths, &plain, nullptr).ok());
    ASSERT_EQ(fronts.size(), depths.size());
    ASSERT_EQ(slices.size(), depths.size());
    const ImageRGBA full = truth(*rc, cam);
    // Steps whose opacity reaches this much can overlap at a plane: the TF's maximum per step.
    const double a_step = 1 - std::pow(1 - 0.5, p.step);
    for (size_t k = 0; k < depths.size(); ++k) {
        EXPECT_EQ(maxAbsDiff(slices[k], plain[k]), 0.0) << "the slices do not change with fronts";
        // The front slice is the truth clipped to the half-space in front of plane k, and front
        // over slice is the full render; both up to the one partial step each plane shares.
        RenderParams pk = p;
        const auto plane = ibvr::baker::slicePlane(cam, depths[k]);
        pk.clip = {{-plane[0], -plane[1], -plane[2], -plane[3]}};
        auto rck = makeCaster(*vol, smoothTf(), pk);
        EXPECT_LT(maxAbsDiff(fronts[k], truth(*rck, cam)), a_step) << "front " << k;
        ImageRGBA over = full;
        for (size_t i = 0; i < over.rgba.size(); i += 4)
            for (int c = 0; c < 4; ++c)
                over.rgba[i + size_t(c)] =
                    fronts[k].rgba[i + size_t(c)] + (1.0f - fronts[k].rgba[i + 3]) * slices[k].rgba[i + size_t(c)];
        EXPECT_LT(maxAbsDiff(over, full), a_step) << "front over slice " << k;
        if (k > 0) {
            EXPECT_GT(alphaSum(fronts[k]), alphaSum(fronts[k - 1]));
        }
    }
    EXPECT_GT(alphaSum(fronts[0]), 1.0);
}

TEST(RayCast, SlicesNeverGainOpacityWithDepth) {
    auto vol = blobs();
    const Camera cam = perspective(19.5, 19.5, 19.5, 90, 32, 32);
    const auto depths = ibvr::baker::evenSliceDepths(vol->info(), cam, 8);
    for (double step : {0.5, 0.21}) {
        RenderParams p;
        p.step = step;
        auto rc = makeCaster(*vol, smoothTf(), p);
        std::vector<ImageRGBA> s;
        ASSERT_TRUE(rc->renderSlices(cam, depths, &s, nullptr).ok());
        // The first sample sits ON each plane; a deeper slice can exceed a shallower one only
        // through that one head sample, whose opacity is below the TF's per-step maximum.
        const double a_max = 1 - std::pow(1 - 0.5, step);
        double total_gain = 0;
        for (size_t k = 0; k + 1 < s.size(); ++k)
            for (size_t i = 3; i < s[k].rgba.size(); i += 4) {
                const double gain = double(s[k + 1].rgba[i]) - s[k].rgba[i];
                ASSERT_LT(gain, a_max) << "slice " << k + 1 << " pixel " << i / 4;
                total_gain += std::max(0.0, gain);
            }
        EXPECT_LT(total_gain, 1e-2);
        EXPECT_GT(alphaSum(s[0]), alphaSum(s[4]));
        EXPECT_GT(alphaSum(s[4]), alphaSum(s[7]));
        EXPECT_EQ(alphaSum(s[7]), 0.0);  // the last plane is at the back: nothing left
    }
}

// --- sampling and convergence -------------------------------------------------------------------

TEST(RayCast, ConvergesAsTheStepShrinks) {
    auto vol = blobs(32);
    const Camera cam = perspective(15.5, 15.5, 15.5, 70, 24, 24);
    auto render = [&](double step) {
        RenderParams p;
        p.step = step;
        p.termination_transmittance = 0;
        auto rc = makeCaster(*vol, smoothTf(), p);
        return truth(*rc, cam);
    };
    const ImageRGBA ref = render(0.02);
    const double e1 = rmsDiff(render(0.8), ref), e2 = rmsDiff(render(0.4), ref), e3 = rmsDiff(render(0.2), ref);
    EXPECT_GT(e1, 0.0);
    EXPECT_LT(e2, 0.75 * e1);
    EXPECT_LT(e3, 0.75 * e2);
    EXPECT_LT(e3, 2e-3);
}

TEST(RayCast, TableClassificationMatchesExactEvaluation) {
    auto vol = blobs(32);
    const Camera cam = perspective(15.5, 15.5, 15.5, 70, 32, 32);
    RenderParams p;
    auto table = makeCaster(*vol, smoothTf(), p);
    p.exact_classification = true;
    auto exact = makeCaster(*vol, smoothTf(), p);
    const ImageRGBA a = truth(*table, cam), b = truth(*exact, cam);
    ASSERT_GT(alphaSum(a), 10.0);
    EXPECT_LT(maxAbsDiff(a, b), 2e-4);  // 8-bit output: 0.05 LSB
}

TEST(RayCast, EarlyTerminationChangesLessThanItsThreshold) {
    auto vol = makeVolume(32, [](double x, double, double) { return x / 31.0; });
    TransferFunction tf = smoothTf();
    tf.opacity = {{0.0, 0.3}, {1.0, 0.9}};  // opaque everywhere: rays terminate early
    const Camera cam = perspective(15.5, 15.5, 15.5, 70, 24, 24);
    RenderParams p;
    RenderStats with, without;
    auto on = makeCaster(*vol, tf, p);
    p.termination_transmittance = 0;
    auto off = makeCaster(*vol, tf, p);
    const ImageRGBA a = truth(*on, cam, &with), b = truth(*off, cam, &without);
    EXPECT_LT(maxAbsDiff(a, b), 1e-4);
    EXPECT_LT(with.samples * 2, without.samples);
}

// --- exactness: threads, skipping, tiles -----------------------------------------------------------

TEST(RayCast, SameBytesForAnyThreadCount) {
    auto vol = blobs();
    const Camera cam = perspective(19.5, 19.5, 19.5, 90, 53, 37);  // tiles do not divide the image
    std::vector<ImageRGBA> images;
    std::vector<std::vector<ImageRGBA>> slices;
    for (unsigned threads : {1u, 2u, 3u}) {
        RenderParams p;
        p.threads = threads;
        auto rc = makeCaster(*vol, smoothTf(), p);
        images.push_back(truth(*rc, cam));
        slices.emplace_back();
        ASSERT_TRUE(
            rc->renderSlices(cam, ibvr::baker::evenSliceDepths(vol->info(), cam, 4), &slices.back(), nullptr).ok());
    }
    for (size_t t = 1; t < images.size(); ++t) {
        EXPECT_EQ(0, std::memcmp(images[0].rgba.data(), images[t].rgba.data(), images[0].rgba.size() * 4));
        for (size_t k = 0; k < 4; ++k)
            EXPECT_EQ(0, std::memcmp(slices[0][k].rgba.data(), slices[t][k].rgba.data(), slices[0][k].rgba.size() * 4));
    }
}

TEST(RayCast, EmptySpaceSkippingChangesNothing) {
    // Sparse: two small blobs in a 64^3 box; most bricks are transparent.
    const int n = 64;
    auto vol = makeVolume(n, [](double x, double y, double z) {
        const double r1 = std::hypot(x - 20, y - 30, z - 25), r2 = std::hypot(x - 45, y - 40, z - 40);
        return std::max(std::exp(-r1 * r1 / 30.0), std::exp(-r2 * r2 / 50.0));
    });
    const Camera cam = perspective(31.5, 31.5, 31.5, 150, 40, 40);
    for (bool shading : {false, true}) {
        RenderParams p;
        p.shading.enabled = shading;
        RenderStats skip_stats, full_stats;
        auto skip = makeCaster(*vol, smoothTf(), p);
        p.empty_space_skipping = false;
        auto full = makeCaster(*vol, smoothTf(), p);
        const ImageRGBA a = truth(*skip, cam, &skip_stats), b = truth(*full, cam, &full_stats);
        ASSERT_GT(alphaSum(a), 5.0);
        EXPECT_EQ(0, std::memcmp(a.rgba.data(), b.rgba.data(), a.rgba.size() * 4));
        EXPECT_LT(skip_stats.samples * 4, full_stats.samples);
        std::vector<ImageRGBA> sa, sb;
        const auto depths = ibvr::baker::evenSliceDepths(vol->info(), cam, 6);
        ASSERT_TRUE(skip->renderSlices(cam, depths, &sa, nullptr).ok());
        ASSERT_TRUE(full->renderSlices(cam, depths, &sb, nullptr).ok());
        for (size_t k = 0; k < depths.size(); ++k)
            EXPECT_EQ(0, std::memcmp(sa[k].rgba.data(), sb[k].rgba.data(), sa[k].rgba.size() * 4));
    }
}

TEST(RayCast, NoSeamsAcrossBricks) {
    // A linear ramp has a linear trilinear reconstruction: along any row of an orthographic image
    // looking down z, alpha must vary smoothly even where rays cross brick faces (x = 8, 16, ...).
    auto vol = makeVolume(33, [](double x, double, double) { return x / 32.0; });
    TransferFunction tf = smoothTf();
    tf.opacity = {{0.0, 0.0}, {1.0, 0.05}};
    Camera cam;
    cam.eye[0] = 16;
    cam.eye[1] = 16;
    cam.eye[2] = 50;
    cam.at[0] = 16;
    cam.at[1] = 16;
    cam.at[2] = 0;
    cam.up[0] = 0;
    cam.up[1] = 1;
    cam.up[2] = 0;
    cam.ortho_height = 1;  // view 32 x 1 world units: x in [0, 32]
    cam.width = 128;
    cam.height = 4;
    auto rc = makeCaster(*vol, tf);
    const ImageRGBA img = truth(*rc, cam);
    // Second differences of a smooth monotone profile are tiny; a seam would show as a spike.
    for (uint32_t i = 2; i + 2 < cam.width; ++i) {
        const float* r = &img.rgba[(size_t(1) * cam.width) * 4];
        const double d2 = double(r[4 * (i + 1) + 3]) - 2.0 * r[4 * i + 3] + r[4 * (i - 1) + 3];
        EXPECT_LT(std::fabs(d2), 2e-4) << "column " << i;
    }
}

// --- cameras and clipping ---------------------------------------------------------------------

TEST(RayCast, DistantNarrowPerspectiveApproachesOrthographic) {
    auto vol = blobs(32);
    Camera ortho = orthoAlongY(15.5, 15.5, 34, 32, 32);
    ortho.eye[1] = -20;
    Camera persp = ortho;
    persp.ortho_height = 0;
    persp.eye[1] = -20000;
    // Same view height (34) at the volume's centre, 20015.5 away.
    persp.fov_deg = 2 * std::atan(17.0 / 20015.5) * 180 / std::numbers::pi;
    auto rc = makeCaster(*vol, smoothTf());
    const ImageRGBA a = truth(*rc, ortho), b = truth(*rc, persp);
    ASSERT_GT(alphaSum(a), 10.0);
    EXPECT_LT(maxAbsDiff(a, b), 5e-3);
    EXPECT_LT(rmsDiff(a, b), 5e-4);
    // And a close perspective view really differs (the test would notice a camera ignored).
    Camera near_cam = persp;
    near_cam.eye[1] = -40;
    near_cam.fov_deg = 2 * std::atan(17.0 / 55.5) * 180 / std::numbers::pi;
    EXPECT_GT(rmsDiff(a, truth(*rc, near_cam)), 5e-3);
}

TEST(RayCast, ClipPlaneKeepsItsHalfSpace) {
    const int n = 48;
    const double c[3] = {23.5, 23.5, 23.5}, radius = 18.0;
    auto vol =
        makeVolume(n, [&](double x, double y, double z) { return radius - std::hypot(x - c[0], y - c[1], z - c[2]); });
    const double a = 0.04, sigma = -std::log(1 - a);
    const Camera cam = orthoAlongY(23.5, 23.5, 44, 44, 44);
    RenderParams p;
    p.termination_transmittance = 0;
    p.step = 0.25;
    p.clip = {{1, 0, 0, -30.0}, {0, 0, 1, 0.0}};  // keep x >= 30 (and z >= 0: everything)
    auto rc = makeCaster(*vol, stepTf(0.0, a), p);
    const ImageRGBA img = truth(*rc, cam);
    int checked = 0;
    for (uint32_t j = 0; j < cam.height; ++j)
        for (uint32_t i = 0; i < cam.width; ++i) {
            double o[3], d[3];
            pixelRay(cam, i, j, o, d);
            const float alpha = img.rgba[(size_t(j) * cam.width + i) * 4 + 3];
            const double b = lineDistance(c, o, d);
            if (o[0] < 29.9) {
                EXPECT_EQ(alpha, 0.0f) << "clipped away at x=" << o[0];
            } else if (b < 0.9 * radius) {
                EXPECT_NEAR(alpha, 1 - std::exp(-sigma * 2 * std::sqrt(radius * radius - b * b)), 0.01);
                ++checked;
            }
        }
    EXPECT_GT(checked, 10);
    // A plane along the view direction cutting the sphere in half (keep y <= 23.5): chords halve.
    p.clip = {{0, -1, 0, 23.5}};
    auto half = makeCaster(*vol, stepTf(0.0, a), p);
    const ImageRGBA h = truth(*half, cam);
    const size_t centre = (size_t(22) * cam.width + 22) * 4 + 3;
    double o[3], d[3];
    pixelRay(cam, 22, 22, o, d);
    const double b = lineDistance(c, o, d);
    EXPECT_NEAR(h.rgba[centre], 1 - std::exp(-sigma * std::sqrt(radius * radius - b * b)), 0.01);
}

TEST(RayCast, ShadingDarkensSilhouettes) {
    const int n = 40;
    auto vol =
        makeVolume(n, [](double x, double y, double z) { return 15 - std::hypot(x - 19.5, y - 19.5, z - 19.5); });
    TransferFunction tf = stepTf(0.0, 0.9, 0.5);
    const Camera cam = orthoAlongY(19.5, 19.5, 36, 36, 36);
    RenderParams p;
    p.shading.enabled = true;
    p.shading.specular = 0;
    auto lit = makeCaster(*vol, tf, p);
    const ImageRGBA img = truth(*lit, cam);
    auto red = [&](uint32_t i, uint32_t j) { return img.rgba[(size_t(j) * cam.width + i) * 4]; };
    const double centre = red(18, 18), rim = red(18, 4);  // both nearly opaque, rim is grazing
    EXPECT_GT(centre, 0.6);
    EXPECT_LT(rim, 0.6 * centre);
    EXPECT_GT(rim, 0.05);
}

TEST(RayCast, RejectsBadInput) {
    auto vol = blobs(16);
    std::unique_ptr<RayCaster> rc;
    RenderParams p;
    p.clip = {{0, 0, 0, 1}};
    EXPECT_FALSE(RayCaster::create(*vol, smoothTf(), p, &rc).ok());
    TransferFunction bad = smoothTf();
    bad.unit_distance = 0;
    EXPECT_FALSE(RayCaster::create(*vol, bad, {}, &rc).ok());
    auto flat = makeVolume(1, [](double, double, double) { return 1.0; });
    EXPECT_FALSE(RayCaster::create(*flat, smoothTf(), {}, &rc).ok());
    RenderParams tiny;
    tiny.step = 1e-9;
    EXPECT_FALSE(RayCaster::create(*vol, smoothTf(), tiny, &rc).ok());

    ASSERT_TRUE(RayCaster::create(*vol, smoothTf(), {}, &rc).ok());
    Camera cam = perspective(7.5, 7.5, 7.5, 40, 8, 8);
    std::vector<ImageRGBA> out;
    EXPECT_FALSE(rc->renderSlices(cam, {3.0, 3.0}, &out, nullptr).ok());
    EXPECT_FALSE(rc->renderSlices(cam, {}, &out, nullptr).ok());
    Camera same = cam;
    for (int a = 0; a < 3; ++a) same.at[a] = same.eye[a];
    ImageRGBA img;
    EXPECT_FALSE(rc->renderTruth(same, &img, nullptr).ok());
    Camera parallel = cam;
    for (int a = 0; a < 3; ++a) parallel.up[a] = parallel.at[a] - parallel.eye[a];
    EXPECT_FALSE(rc->renderTruth(parallel, &img, nullptr).ok());
    Camera empty = cam;
    empty.width = 0;
    EXPECT_FALSE(rc->renderTruth(empty, &img, nullptr).ok());
}

TEST(RayCast, DepthRangeAndEvenDepths) {
    auto vol = makeVolume(11, [](double, double, double) { return 0.0; });  // box [0, 10]^3
    Camera cam;
    cam.eye[0] = 5;
    cam.eye[1] = -20;
    cam.eye[2] = 5;
    cam.at[0] = 5;
    cam.at[1] = 0;
    cam.at[2] = 5;
    cam.up[0] = 0;
    cam.up[1] = 0;
    cam.up[2] = 1;
    double dmin, dmax;
    ibvr::baker::depthRange(vol->info(), cam, &dmin, &dmax);
    EXPECT_DOUBLE_EQ(dmin, 20.0);
    EXPECT_DOUBLE_EQ(dmax, 30.0);
    const auto d = ibvr::baker::evenSliceDepths(vol->info(), cam, 4);
    ASSERT_EQ(d.size(), 4u);
    EXPECT_DOUBLE_EQ(d[0], 20.0);
    EXPECT_DOUBLE_EQ(d[1], 22.5);
    EXPECT_DOUBLE_EQ(d[3], 27.5);
    const auto plane = ibvr::baker::slicePlane(cam, 22.5);
    EXPECT_DOUBLE_EQ(plane[1], 1.0);
    EXPECT_DOUBLE_EQ(plane[3], -2.5);  // keeps y >= 2.5
}

}  // namespace

// Renders reuse the images they are given (raycast.h): whatever those held, from another camera,
// size or slice count, must not show through where the new view's rays miss the box or are culled.
TEST(RayCast, ReusedImagesHoldOnlyTheNewView) {
    auto vol = blobs();
    auto rc = makeCaster(*vol, smoothTf(), RenderParams{});
    const Camera near_cam = perspective(19.5, 19.5, 19.5, 40, 32, 32);  // the box fills the image
    const Camera far_cam = perspective(19.5, 19.5, 19.5, 200, 32, 32);  // most rays miss it
    ImageRGBA reused = truth(*rc, near_cam);
    ASSERT_GT(alphaSum(reused), 100.0);
    ASSERT_TRUE(rc->renderTruth(far_cam, &reused, nullptr).ok());
    const ImageRGBA fresh = truth(*rc, far_cam);
    EXPECT_EQ(reused.rgba, fresh.rgba);
    EXPECT_LT(alphaSum(fresh), 0.5 * alphaSum(truth(*rc, near_cam)));

    double dmin, dmax;
    ibvr::baker::depthRange(vol->info(), far_cam, &dmin, &dmax);
    const std::vector<double> three = {dmin + 0.2 * (dmax - dmin), dmin + 0.5 * (dmax - dmin),
                                       dmin + 0.8 * (dmax - dmin)};
    std::vector<ImageRGBA> slices, fronts, fresh_slices, fresh_fronts;
    ASSERT_TRUE(
        rc->renderSlices(near_cam, ibvr::baker::evenSliceDepths(vol->info(), near_cam, 5), &slices, nullptr, &fronts)
            .ok());
    ASSERT_TRUE(rc->renderSlices(far_cam, three, &slices, nullptr, &fronts).ok());
    ASSERT_TRUE(rc->renderSlices(far_cam, three, &fresh_slices, nullptr, &fresh_fronts).ok());
    ASSERT_EQ(slices.size(), 3u);
    ASSERT_EQ(fronts.size(), 3u);
    for (size_t k = 0; k < 3; ++k) {
        EXPECT_EQ(slices[k].rgba, fresh_slices[k].rgba) << "slice " << k;
        EXPECT_EQ(fronts[k].rgba, fresh_fronts[k].rgba) << "front " << k;
    }
}
