// tests/baker/test_raycast_shading.cpp: the headlight shading of ibvr/baker/raycast.h (ShadingParams)
// against closed forms (a sphere whose normals are known everywhere), its flat-field rule, and its
// invariants: slices of a shaded view are the shaded truth clipped at their planes, and a shaded bake's
// key views follow the shaded truth as closely as an unshaded bake's follow the unshaded one.
#include "bake_test_util.h"
#include "raycast_test_util.h"
#include "test_util.h"

#include <ibvr/baker/bake.h>
#include <ibvr/baker/raycast.h>
#include <ibvr/baker/volume.h>
#include <ibvr/formats/asset_reader.h>

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <memory>
#include <vector>

namespace {

using namespace raycast_test;

// A sphere of radius 18 in a 48^3 box as its signed distance R - |x - c|: |grad| = 1 everywhere but
// the centre, the normal is radial. Seen orthographically along +y through an opaque TF (the first
// sample inside stops the ray), pixel (x, z) at distance b from the axis shows the surface point
// whose normal makes cos = sqrt(1 - b^2/R^2) with the view direction.
struct SphereCase {
    static constexpr double kCentre = 23.5, kRadius = 18.0;
    std::unique_ptr<MemoryVolume> volume = makeVolume(
        48, [](double x, double y, double z) { return kRadius - std::hypot(x - kCentre, y - kCentre, z - kCentre); });
    Camera cam = orthoAlongY(kCentre, kCentre, 44, 44, 44);

    // The pixel's colour under `shading`, and the closed form's cosine there (< 0 off the sphere).
    ImageRGBA render(const ibvr::baker::ShadingParams& shading) const {
        RenderParams p;
        p.step = 0.125;
        p.shading = shading;
        // Opacity 1 per reference step from the surface inwards (TF colour 1, 0.5, 0.25).
        auto rc = makeCaster(*volume, stepTf(0.05, 1.0, 0.05, p.step), p);
        return truth(*rc, cam);
    }
    double cosine(uint32_t i, uint32_t j) const {
        double o[3], d[3];
        pixelRay(cam, i, j, o, d);
        const double c[3] = {kCentre, kCentre, kCentre};
        const double b = lineDistance(c, o, d);
        return b < kRadius ? std::sqrt(1 - b * b / (kRadius * kRadius)) : -1;
    }
};

TEST(Shading, DiffuseAndAmbientFollowTheSphereNormalClosedForm) {
    const SphereCase sc;
    ibvr::baker::ShadingParams sp;
    sp.enabled = true;
    sp.ambient = 0.1f;
    sp.diffuse = 0.7f;
    sp.specular = 0;
    const ImageRGBA img = sc.render(sp);
    int counted = 0;
    double worst = 0;
    for (uint32_t j = 0; j < sc.cam.height; ++j)
        for (uint32_t i = 0; i < sc.cam.width; ++i) {
            const double c = sc.cosine(i, j);
            if (c < 0.45) continue;  // near the rim the first sample's normal leaves the closed form
            const float* px = &img.rgba[(size_t(j) * sc.cam.width + i) * 4];
            ASSERT_NEAR(px[3], 1.0, 1e-3) << i << "," << j;
            // Premultiplied colour over an opaque sample: C (ambient + diffuse cos), C = (1, .5, .25).
            const double expect = 0.1 + 0.7 * c;
            worst = std::max(worst, std::fabs(px[0] - expect));
            EXPECT_NEAR(px[1], 0.5 * px[0], 1e-4);  // white light: hue kept
            EXPECT_NEAR(px[2], 0.25 * px[0], 1e-4);
            ++counted;
        }
    EXPECT_GT(counted, 300);
    EXPECT_LT(worst, 0.02);
}

TEST(Shading, SpecularIsAWhiteHighlightOfTheHeadlight) {
    const SphereCase sc;
    ibvr::baker::ShadingParams sp;
    sp.enabled = true;
    sp.ambient = 0;
    sp.diffuse = 0;
    sp.specular = 1;
    sp.specular_power = 10;
    const ImageRGBA img = sc.render(sp);
    int counted = 0;
    double worst = 0, brightest = 0;
    for (uint32_t j = 0; j < sc.cam.height; ++j)
        for (uint32_t i = 0; i < sc.cam.width; ++i) {
            const double c = sc.cosine(i, j);
            if (c < 0.45) continue;
            const float* px = &img.rgba[(size_t(j) * sc.cam.width + i) * 4];
            // Specular light is white and premultiplied by opacity: the same in every channel.
            const double expect = std::pow(c, 10.0);
            for (int k = 0; k < 3; ++k) worst = std::max(worst, std::fabs(px[k] - expect));
            brightest = std::max(brightest, double(px[0]));
            ++counted;
        }
    EXPECT_GT(counted, 300);
    EXPECT_LT(worst, 0.05);
    EXPECT_GT(brightest, 0.95);  // the highlight faces the eye
}

TEST(Shading, FlatFieldKeepsTheUnshadedColour) {
    // A slab: 1 below z = 30, 0 above, looked at along y. Rays through z < 27 see only a flat field
    // (zero gradient): their pixels must be the unshaded ones exactly. Near the slab's face the
    // gradient is large and shading changes the pixels.
    auto vol = makeVolume(40, [](double, double, double z) { return z < 30 ? 1.0 : 0.0; });
    const Camera cam = orthoAlongY(19.5, 19.5, 40, 40, 40);
    TransferFunction tf = stepTf(0.5, 0.05, 0.05, 1.0, 0.0, 1.0);
    RenderParams p;
    auto flat = makeCaster(*vol, tf, p);
    p.shading.enabled = true;
    auto lit = makeCaster(*vol, tf, p);
    const ImageRGBA a = truth(*flat, cam), b = truth(*lit, cam);
    int same = 0, changed = 0;
    for (uint32_t j = 0; j < cam.height; ++j) {
        const double z = 19.5 + (19.5 - j);  // pixel row j's height (40 rows over 40 units)
        for (uint32_t i = 2; i + 2 < cam.width; ++i) {
            const size_t at = (size_t(j) * cam.width + i) * 4;
            if (z < 27) {
                EXPECT_EQ(0, std::memcmp(&a.rgba[at], &b.rgba[at], 4 * sizeof(float))) << i << "," << j;
                ++same;
            } else if (z > 28.6 && z < 29.4 && b.rgba[at + 3] > 0.01f) {
                changed += std::fabs(a.rgba[at] - b.rgba[at]) > 1e-3f;
            }
        }
    }
    EXPECT_GT(same, 500);
    EXPECT_GT(changed, 20);
}

TEST(Shading, SliceEqualsShadedTruthClippedAtItsPlane) {
    auto vol = blobs();
    const Camera cam = perspective(19.5, 19.5, 19.5, 90, 32, 32);
    const auto depths = ibvr::baker::evenSliceDepths(vol->info(), cam, 5);
    RenderParams p;
    p.termination_transmittance = 0;
    p.step = 0.43;
    p.shading.enabled = true;
    auto rc = makeCaster(*vol, smoothTf(), p);
    std::vector<ImageRGBA> slices;
    ASSERT_TRUE(rc->renderSlices(cam, depths, &slices, nullptr).ok());
    RenderParams unlit = p;
    unlit.shading.enabled = false;
    std::vector<ImageRGBA> plain;
    ASSERT_TRUE(makeCaster(*vol, smoothTf(), unlit)->renderSlices(cam, depths, &plain, nullptr).ok());
    for (size_t k = 0; k < depths.size(); ++k) {
        RenderParams pk = p;
        pk.clip = {ibvr::baker::slicePlane(cam, depths[k])};
        auto rck = makeCaster(*vol, smoothTf(), pk);
        EXPECT_LT(maxAbsDiff(slices[k], truth(*rck, cam)), 2e-6) << "slice " << k;
    }
    EXPECT_GT(maxAbsDiff(slices[1], plain[1]), 0.02);  // shading reached the slices
}

TEST(Shading, SameBytesForAnyThreadCountAndWithoutSkipping) {
    auto vol = blobs();
    const Camera cam = perspective(19.5, 19.5, 19.5, 90, 40, 40);
    RenderParams p;
    p.shading.enabled = true;
    p.threads = 1;
    const ImageRGBA one = truth(*makeCaster(*vol, smoothTf(), p), cam);
    p.threads = 3;
    const ImageRGBA three = truth(*makeCaster(*vol, smoothTf(), p), cam);
    p.empty_space_skipping = false;
    const ImageRGBA full = truth(*makeCaster(*vol, smoothTf(), p), cam);
    EXPECT_EQ(0, std::memcmp(one.rgba.data(), three.rgba.data(), one.rgba.size() * sizeof(float)));
    EXPECT_EQ(0, std::memcmp(one.rgba.data(), full.rgba.data(), one.rgba.size() * sizeof(float)));
}

TEST(Shading, RejectsBadTerms) {
    auto vol = blobs(16);
    std::unique_ptr<RayCaster> rc;
    for (int term = 0; term < 5; ++term) {
        for (float bad : {-0.5f, std::nanf("")}) {
            RenderParams p;
            p.shading.enabled = true;
            float* f[] = {&p.shading.ambient, &p.shading.diffuse, &p.shading.specular, &p.shading.specular_power,
                          &p.shading.flat_gradient};
            *f[term] = bad;
            const ibvr::formats::Status s = RayCaster::create(*vol, smoothTf(), p, &rc);
            EXPECT_FALSE(s.ok()) << term;
            EXPECT_NE(s.message.find("shading"), std::string::npos) << s.message;
        }
    }
}

// Key views of a bake against the truth of their cameras (8-bit), the largest difference.
double worstKeyViewError(const std::string& asset, const ibvr::baker::BakeParams& p) {
    ibvr::formats::AssetReader reader;
    EXPECT_TRUE(reader.openFile(asset).ok());
    std::unique_ptr<ibvr::baker::Volume> volume;
    EXPECT_TRUE(ibvr::baker::loadVolume(p.volume_path, &volume).ok());
    TransferFunction tf;
    EXPECT_TRUE(ibvr::baker::loadTransferFunction(p.tf_spec, volume->info(), &tf).ok());
    RenderParams rp;
    rp.shading = p.shading;
    std::unique_ptr<RayCaster> rc;
    EXPECT_TRUE(RayCaster::create(*volume, tf, rp, &rc).ok());
    double worst = 0;
    for (uint32_t v = 0; v < reader.keyViewCount(); ++v) {
        ibvr::formats::KeyViewImage kv;
        EXPECT_TRUE(reader.decodeKeyView(v, &kv).ok());
        ImageRGBA t;
        EXPECT_TRUE(rc->renderTruth(reader.cameras()[v], &t, nullptr).ok());
        for (uint32_t y = 0; y < kv.crop_h; ++y)
            for (uint32_t x = 0; x < kv.crop_w; ++x)
                for (int c = 0; c < 4; ++c) {
                    const double got = kv.rgba[(size_t(y) * kv.crop_w + x) * 4 + size_t(c)] / 255.0;
                    const double want = t.rgba[(size_t(y + kv.crop_y) * t.width + x + kv.crop_x) * 4 + size_t(c)];
                    worst = std::max(worst, std::fabs(got - want));
                }
    }
    return worst;
}

TEST(Shading, ShadedBakeKeyViewsFollowTheShadedTruth) {
    const std::string dir = ibvr::test::makeTempDir("bake_shaded");
    ibvr::baker::BakeParams p = ibvr::test::smallBake(ibvr::test::writeBallVolume(dir));
    p.proxy_spec = "sphere";  // in front of everything: each key view is its view's whole ray
    ASSERT_TRUE(ibvr::baker::bakeAsset(dir + "/plain.olf", p, nullptr).ok());
    const double plain = worstKeyViewError(dir + "/plain.olf", p);
    p.shading.enabled = true;
    ibvr::formats::Status s = ibvr::baker::bakeAsset(dir + "/lit.olf", p, nullptr);
    ASSERT_TRUE(s.ok()) << s.message;
    const double lit = worstKeyViewError(dir + "/lit.olf", p);
    EXPECT_LT(lit, std::max(1.5 * plain, 3.0 / 255.0)) << "unshaded bake: " << plain;
    // The shaded key views are not the unshaded ones, and the asset says how they were lit.
    ibvr::baker::BakeParams unlit = p;
    unlit.shading.enabled = false;
    EXPECT_GT(worstKeyViewError(dir + "/lit.olf", unlit), 0.05);
    ibvr::formats::AssetReader reader;
    ASSERT_TRUE(reader.openFile(dir + "/lit.olf").ok());
    EXPECT_NE(reader.metadataJson().find("\"specular_power\""), std::string::npos);
}

}  // namespace
