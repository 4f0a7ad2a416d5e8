// tests/baker/test_fit_around.cpp: key views fitted for the cameras around them too
// (baker/src/bake/key_fit_around.h, bake --fit-around): where the cameras lie, that the fit reads
// the around renders through the depth plane (a textured plane seen from around: consistent with
// the right depth, not with a wrong one), what they weigh, and the bake that uses it. And key views
// fitted at their texel centres too (bake --fit-centres): what the centres weigh, what they do
// beside an edge, and the bake that uses them.
#include "bake/key_downsample.h"
#include "bake/key_fit_around.h"
#include "bake_test_util.h"
#include "test_util.h"

#include <ibvr/baker/bake.h>
#include <ibvr/baker/part.h>
#include <ibvr/formats/asset_reader.h>
#include <ibvr/formats/camera_model.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>

using namespace ibvr;
using namespace ibvr::baker;

namespace {

constexpr double kDeg = M_PI / 180.0;

// A 3 x 3 grid of cameras 10 degrees apart in latitude and longitude, looking at the origin from
// 100 units; camera 4 in the middle.
std::vector<formats::Camera> gridCameras(uint32_t size) {
    std::vector<formats::Camera> out;
    for (int i = -1; i <= 1; ++i)
        for (int j = -1; j <= 1; ++j) {
            const double lat = 10.0 * i * kDeg, lon = (-90.0 + 10.0 * j) * kDeg;
            formats::Camera c;
            c.eye[0] = 100 * std::cos(lat) * std::cos(lon);
            c.eye[1] = 100 * std::cos(lat) * std::sin(lon);
            c.eye[2] = 100 * std::sin(lat);
            c.at[0] = c.at[1] = c.at[2] = 0;
            c.up[0] = c.up[1] = 0;
            c.up[2] = 1;
            c.fov_deg = 30;
            c.width = c.height = size;
            out.push_back(c);
        }
    return out;
}

glm::dvec3 direction(const formats::Camera& c) { return formats::unit(formats::toVec3(c.eye)); }

// A textured plane through the origin facing key camera `k`, seen from `c` at w x h (premultiplied
// RGBA, opaque): the colour varies along the key camera's U with a period of `period` world units.
formats::ImageRGBA planeImage(const formats::Camera& k, formats::Camera c, uint32_t w, uint32_t h, double period) {
    const formats::CameraFrame kf = formats::cameraFrame(k);
    c.width = w, c.height = h;
    const formats::CameraFrame f = formats::cameraFrame(c);
    const double plane = kf.depth(glm::dvec3(0.0));
    formats::ImageRGBA img;
    img.width = w, img.height = h;
    img.rgba.assign(size_t(w) * h * 4, 0.0f);
    for (uint32_t j = 0; j < h; ++j)
        for (uint32_t i = 0; i < w; ++i) {
            glm::dvec3 o, d;
            f.pixelRay(i, j, &o, &d);
            const double t = (plane - kf.depth(o)) / glm::dot(d, kf.n);
            const glm::dvec3 x = o + t * d;
            const double g = 0.5 + 0.4 * std::sin(2 * M_PI * glm::dot(x, kf.u) / period);
            float* p = &img.rgba[(size_t(j) * w + i) * 4];
            p[0] = float(g), p[1] = float(0.5 * g), p[2] = float(0.25 * g), p[3] = 1.0f;
        }
    return img;
}

// refitKeyView with around renders only.
void fitAround(const formats::Camera& key, const formats::ImageRGBA& fine, uint32_t n,
               const std::vector<formats::Camera>& cams, const std::vector<formats::ImageRGBA>& around,
               const std::vector<float>& depth, unsigned threads, formats::ImageRGBA* k) {
    KeyRefit extra;
    extra.around_cameras = &cams;
    extra.around = &around;
    extra.depth = &depth;
    refitKeyView(key, fine, n, extra, threads, k);
}

// Mean |a - b| over the texels at least `margin` from the border.
double meanDifference(const formats::ImageRGBA& a, const formats::ImageRGBA& b, uint32_t margin) {
    double sum = 0;
    size_t n = 0;
    for (uint32_t j = margin; j + margin < a.height; ++j)
        for (uint32_t i = margin; i + margin < a.width; ++i)
            for (int c = 0; c < 4; ++c, ++n)
                sum += std::fabs(double(a.rgba[(size_t(j) * a.width + i) * 4 + size_t(c)]) -
                                 double(b.rgba[(size_t(j) * b.width + i) * 4 + size_t(c)]));
    return sum / double(n);
}

}  // namespace

TEST(FitAround, CamerasCircleTheKeyCameraInsideTheSquaresOfItsNeighbours) {
    const std::vector<formats::Camera> grid = gridCameras(32);
    const std::vector<formats::Camera> around = fitAroundCameras(grid, 4);
    ASSERT_EQ(around.size(), kFitAroundCameras);
    const glm::dvec3 d = direction(grid[4]);
    std::vector<glm::dvec3> offsets;
    for (const formats::Camera& a : around) {
        // The key camera's look-at point, up, field of view, size and distance; the eye turned by
        // 1/sqrt(2) of the 10 degrees to the nearest camera.
        for (int i = 0; i < 3; ++i) {
            EXPECT_EQ(a.at[i], grid[4].at[i]);
            EXPECT_EQ(a.up[i], grid[4].up[i]);
        }
        EXPECT_EQ(a.fov_deg, 30.0);
        EXPECT_EQ(a.width, 32u);
        EXPECT_NEAR(glm::length(formats::toVec3(a.eye)), 100.0, 1e-9);
        const glm::dvec3 e = direction(a);
        EXPECT_NEAR(std::acos(glm::dot(e, d)) / kDeg, 10.0 * kFitAroundRadius, 1e-6);
        // None at the centre of a square of four grid cameras (the farthest a camera gets from them).
        for (int si : {-1, 1})
            for (int sj : {-1, 1}) {
                const glm::dvec3 centre =
                    formats::unit(direction(grid[size_t(4 + 3 * si + sj)]) + direction(grid[4]) +
                                  direction(grid[size_t(4 + 3 * si)]) + direction(grid[size_t(4 + sj)]));
                EXPECT_GT(std::acos(std::min(1.0, glm::dot(e, centre))) / kDeg, 1.0);
            }
        offsets.push_back(e - glm::dot(e, d) * d);
    }
    // Evenly round the circle: 45 degrees between neighbours.
    for (size_t k = 0; k < offsets.size(); ++k) {
        const glm::dvec3 a = formats::unit(offsets[k]), b = formats::unit(offsets[(k + 1) % offsets.size()]);
        EXPECT_NEAR(std::acos(std::min(1.0, glm::dot(a, b))) / kDeg, 45.0, 1e-6) << k;
    }
    EXPECT_TRUE(fitAroundCameras({grid[4]}, 0).empty()) << "no other camera: no circle";
    EXPECT_TRUE(fitAroundCameras(grid, 9).empty());
}

// The fit reads each around render where its rays meet the depth plane. A textured plane seen from
// around, with the plane's own depth, tells the fit what the key camera's render already does: the
// key view stays close to the plain fit. With a depth plane 20 % short of it, the around renders
// land beside their texels and pull the key view away. Without a depth or without around renders,
// nothing changes.
TEST(FitAround, LooksTheAroundRendersUpThroughTheDepthPlane) {
    const uint32_t w = 32, n = 2;
    const std::vector<formats::Camera> grid = gridCameras(w);
    const formats::Camera& key = grid[4];
    const double period = 12.0;  // world units; a texel is about 1.7 units at the plane
    const formats::ImageRGBA fine = planeImage(key, key, w * n, w * n, period);
    const formats::ImageRGBA plain = fitKeyView(fine, n);
    std::vector<formats::Camera> cams = fitAroundCameras(grid, 4);
    // One camera: a wrong depth shifts its lookups one way, which the others would average out.
    cams.resize(1);
    std::vector<formats::ImageRGBA> around;
    for (const formats::Camera& c : cams) around.push_back(planeImage(key, c, w, w, period));
    const double plane = formats::cameraFrame(key).depth(glm::dvec3(0.0));

    formats::ImageRGBA right = plain;
    fitAround(key, fine, n, cams, around, std::vector<float>(size_t(w) * w, float(plane)), 1, &right);
    formats::ImageRGBA wrong = plain;
    fitAround(key, fine, n, cams, around, std::vector<float>(size_t(w) * w, float(0.8 * plane)), 2, &wrong);
    const double right_diff = meanDifference(right, plain, 4), wrong_diff = meanDifference(wrong, plain, 4);
    EXPECT_LT(right_diff, 0.004) << "the right depth: the around renders agree with the key camera's";
    EXPECT_GT(wrong_diff, 4.0 * right_diff) << right_diff << " " << wrong_diff;
    EXPECT_GT(wrong_diff, 0.01) << right_diff << " " << wrong_diff;

    formats::ImageRGBA same = plain;
    fitAround(key, fine, n, cams, around, std::vector<float>(size_t(w) * w, 0.0f), 1, &same);
    EXPECT_TRUE(same.rgba == plain.rgba) << "no depth: unchanged";
    fitAround(key, fine, n, {}, {}, std::vector<float>(size_t(w) * w, float(plane)), 1, &same);
    EXPECT_TRUE(same.rgba == plain.rgba) << "no around renders: unchanged";
}

// What the around renders weigh: a key camera that sees nothing (a transparent render, key view 0)
// and around renders of one flat colour C meet in between, at kFitAroundShare / (1 + share) of C
// inside the view (each texel reads about one around pixel per render, and n^2 of the key's).
TEST(FitAround, AroundRendersWeighTheirShareAgainstTheKeyCamerasRender) {
    const uint32_t w = 32, n = 2;
    const std::vector<formats::Camera> grid = gridCameras(w);
    const formats::Camera& key = grid[4];
    formats::ImageRGBA fine;
    fine.width = fine.height = w * n;
    fine.rgba.assign(size_t(w * n) * (w * n) * 4, 0.0f);
    formats::ImageRGBA k = fitKeyView(fine, n);
    const std::vector<formats::Camera> cams = fitAroundCameras(grid, 4);
    const float colour[4] = {0.3f, 0.2f, 0.1f, 0.5f};
    std::vector<formats::ImageRGBA> around(cams.size());
    for (formats::ImageRGBA& a : around) {
        a.width = a.height = w;
        a.rgba.resize(size_t(w) * w * 4);
        for (size_t i = 0; i < a.rgba.size(); ++i) a.rgba[i] = colour[i % 4];
    }
    const double plane = formats::cameraFrame(key).depth(glm::dvec3(0.0));
    fitAround(key, fine, n, cams, around, std::vector<float>(size_t(w) * w, float(plane)), 0, &k);
    const double expect = kFitAroundShare / (1.0 + kFitAroundShare);
    for (uint32_t j = 8; j < 24; j += 3)
        for (uint32_t i = 8; i < 24; i += 3)
            for (int c = 0; c < 4; ++c)
                EXPECT_NEAR(k.rgba[(size_t(j) * w + i) * 4 + size_t(c)] / colour[c], expect, 0.05 * expect)
                    << i << ", " << j << ", channel " << c;
}

// bake with fit_around: the metadata says so, the colours differ from the plain fit's, the bytes do
// not depend on the thread count, and a part merges to them. It needs downsample fit and the depth
// planes, and refuses clip planes, before any work.
TEST(FitAround, BakeFitsTheKeyViewsAroundAndSaysSo) {
    const std::string dir = test::makeTempDir("bake_fit_around");
    const std::string vol = test::writeBallVolume(dir);
    BakeParams p = test::smallBake(vol);
    p.views_spec = "rings:2:20";
    p.supersample = 2;
    p.downsample = BakeParams::Downsample::Fit;
    p.threads = 1;
    ASSERT_TRUE(bakeAsset(dir + "/fit.olf", p, nullptr).ok());
    p.fit_around = true;
    Status s = bakeAsset(dir + "/around1.olf", p, nullptr);
    ASSERT_TRUE(s.ok()) << s.message;
    p.threads = 2;
    ASSERT_TRUE(bakeAsset(dir + "/around2.olf", p, nullptr).ok());
    const std::string one = test::readFileBytes(dir + "/around1.olf");
    EXPECT_EQ(test::readFileBytes(dir + "/around2.olf"), one);
    BakePart part;
    ASSERT_TRUE(bakePart(p, &part, nullptr).ok());
    std::vector<uint8_t> merged;
    ASSERT_TRUE(mergeParts({part}, {"part"}, &merged).ok());
    EXPECT_EQ(std::string(merged.begin(), merged.end()), one) << "a part";

    formats::AssetReader fit, around;
    ASSERT_TRUE(fit.openFile(dir + "/fit.olf").ok());
    ASSERT_TRUE(around.openFile(dir + "/around1.olf").ok());
    EXPECT_NE(around.metadataJson().find("\"fit_around\": true"), std::string::npos) << around.metadataJson();
    EXPECT_EQ(fit.metadataJson().find("\"fit_around\""), std::string::npos) << fit.metadataJson();
    size_t differs = 0;
    for (uint32_t v = 0; v < fit.keyViewCount(); ++v) {
        formats::KeyViewImage a, b;
        ASSERT_TRUE(fit.decodeKeyView(v, &a).ok());
        ASSERT_TRUE(around.decodeKeyView(v, &b).ok());
        EXPECT_TRUE(b.signed_texels);
        differs += a.rgba != b.rgba;
    }
    EXPECT_EQ(differs, size_t(fit.keyViewCount())) << "every view is fitted around";

    BakeParams q = p;
    q.downsample = BakeParams::Downsample::Box;
    s = bakeAsset(dir + "/x.olf", q, nullptr);
    EXPECT_EQ(s.param, "fit_around") << s.message;
    q = p;
    q.content_depth = false;
    EXPECT_EQ(bakeAsset(dir + "/x.olf", q, nullptr).param, "fit_around");
    q = p;
    q.proxy.clip = {{0, 1, 0, 0}};
    EXPECT_EQ(bakeAsset(dir + "/x.olf", q, nullptr).param, "fit_around");
    EXPECT_FALSE(std::filesystem::exists(dir + "/x.olf"));
}

// The centres weigh kFitCentresShare against the finer render: a finer render of one flat colour A
// and centres of another, B, meet at (A + share B) / (1 + share) on every texel (each texel has n^2
// finer pixels and one centre; a flat image is what any bilinear lookup of a flat view reads).
TEST(FitCentres, CentresWeighTheirShareAgainstTheFinerRender) {
    const uint32_t w = 24, h = 16, n = 2;
    const float a[4] = {0.8f, 0.4f, 0.2f, 0.9f}, b[4] = {0.2f, 0.1f, 0.6f, 0.3f};
    formats::ImageRGBA fine, centres;
    fine.width = w * n, fine.height = h * n;
    centres.width = w, centres.height = h;
    for (size_t i = 0; i < size_t(w * n) * (h * n) * 4; ++i) fine.rgba.push_back(a[i % 4]);
    for (size_t i = 0; i < size_t(w) * h * 4; ++i) centres.rgba.push_back(b[i % 4]);
    formats::ImageRGBA k = fitKeyView(fine, n);
    KeyRefit extra;
    extra.centres = &centres;
    refitKeyView(gridCameras(w)[4], fine, n, extra, 1, &k);
    for (size_t i = 0; i < k.rgba.size(); ++i) {
        const double expect = (a[i % 4] + kFitCentresShare * b[i % 4]) / (1.0 + kFitCentresShare);
        ASSERT_NEAR(k.rgba[i], expect, 1e-4) << "texel " << i / 4 << ", channel " << i % 4;
    }
    // Centres of another size, or none: unchanged.
    formats::ImageRGBA same = fitKeyView(fine, n), plain = same;
    centres.width = w + 1;
    refitKeyView(gridCameras(w)[4], fine, n, extra, 1, &same);
    EXPECT_TRUE(same.rgba == plain.rgba);
    refitKeyView(gridCameras(w)[4], fine, n, KeyRefit{}, 1, &same);
    EXPECT_TRUE(same.rgba == plain.rgba);
}

// A sharp edge: the finer render is a disc's inside (1) and outside (0), sampled at the finer
// pixels' centres; the centres are the same disc sampled at the texel centres, as a key view without
// supersampling holds it. The plain fit reads the disc at its texel centres with an error the
// point-sampled view does not have (its over- and undershoot beside the edge); fitting the centres
// too takes more than half of that away, and costs the finer render's pixels far less than it gains.
TEST(FitCentres, ALookupAtTheTexelCentresComesCloserToThePointSamples) {
    const uint32_t w = 32, n = 2;
    const auto disc = [](double x, double y) { return (x - 15.3) * (x - 15.3) + (y - 16.6) * (y - 16.6) < 81.0; };
    formats::ImageRGBA fine, centres;
    fine.width = fine.height = w * n;
    centres.width = centres.height = w;
    for (uint32_t j = 0; j < w * n; ++j)
        for (uint32_t i = 0; i < w * n; ++i)
            for (int c = 0; c < 4; ++c)
                fine.rgba.push_back(disc((i + 0.5) / n - 0.5, (j + 0.5) / n - 0.5) ? 1.0f : 0.0f);
    for (uint32_t j = 0; j < w; ++j)
        for (uint32_t i = 0; i < w; ++i)
            for (int c = 0; c < 4; ++c) centres.rgba.push_back(disc(i, j) ? 1.0f : 0.0f);
    const formats::ImageRGBA plain = fitKeyView(fine, n);
    formats::ImageRGBA fitted = plain;
    KeyRefit extra;
    extra.centres = &centres;
    refitKeyView(gridCameras(w)[4], fine, n, extra, 1, &fitted);
    const auto centreError = [&](const formats::ImageRGBA& k) {
        double e = 0;
        for (size_t i = 0; i < k.rgba.size(); ++i) e += std::pow(double(k.rgba[i]) - double(centres.rgba[i]), 2);
        return e;
    };
    // The finer render's pixels through bilinear lookups (their centres at quarter-texel phases).
    const auto fineError = [&](const formats::ImageRGBA& k) {
        double e = 0;
        for (uint32_t j = 0; j < w * n; ++j)
            for (uint32_t i = 0; i < w * n; ++i) {
                const double x = (i + 0.5) / n - 0.5, y = (j + 0.5) / n - 0.5;
                const int x0 = std::clamp(int(std::floor(x)), 0, int(w) - 1),
                          y0 = std::clamp(int(std::floor(y)), 0, int(w) - 1);
                const int x1 = std::min(x0 + 1, int(w) - 1), y1 = std::min(y0 + 1, int(w) - 1);
                const double fx = std::clamp(x - x0, 0.0, 1.0), fy = std::clamp(y - y0, 0.0, 1.0);
                const auto at = [&](int xx, int yy) { return double(k.rgba[(size_t(yy) * w + xx) * 4]); };
                const double v = (1 - fy) * ((1 - fx) * at(x0, y0) + fx * at(x1, y0)) +
                                 fy * ((1 - fx) * at(x0, y1) + fx * at(x1, y1));
                e += std::pow(v - fine.rgba[(size_t(j) * w * n + i) * 4], 2) * 4;
            }
        return e;
    };
    const double plain_centres = centreError(plain), fitted_centres = centreError(fitted);
    const double plain_fine = fineError(plain), fitted_fine = fineError(fitted);
    ASSERT_GT(plain_centres, 1.0) << "the plain fit misses the point samples beside the edge";
    EXPECT_LT(fitted_centres, 0.5 * plain_centres) << plain_centres << " -> " << fitted_centres;
    EXPECT_GT(fitted_fine, plain_fine) << "the plain fit is the finer render's least-squares optimum";
    EXPECT_LT((fitted_fine - plain_fine) * n * n * kFitCentresShare, plain_centres - fitted_centres)
        << "fine " << plain_fine << " -> " << fitted_fine << ", centres " << plain_centres << " -> " << fitted_centres;
}

// A key view's full-frame texel (x, y) as the asset stores it, in [-1, 1] or [0, 1]; 0 outside its crop.
double storedTexel(const formats::KeyViewImage& k, uint32_t x, uint32_t y, int c) {
    if (x < k.crop_x || y < k.crop_y || x >= k.crop_x + k.crop_w || y >= k.crop_y + k.crop_h) return 0.0;
    const uint8_t b = k.rgba[(size_t(y - k.crop_y) * k.crop_w + (x - k.crop_x)) * 4 + size_t(c)];
    return k.signed_texels ? std::max(double(int8_t(b)) / 127.0, -1.0) : double(b) / 255.0;
}

// bake with fit_centres: the key views at their texel centres come closer to what a bake without
// supersampling stores (the point-sampled key view) than the plain fit's, also with a clip plane and
// without depth planes; the metadata says so; the bytes do not depend on the thread count, and a
// part merges to them. It needs downsample fit, before any work.
TEST(FitCentres, BakeFitsTheTexelCentresToThePointSampledKeyView) {
    const std::string dir = test::makeTempDir("bake_fit_centres");
    const std::string vol = test::writeBallVolume(dir);
    for (const bool clip : {false, true}) {
        SCOPED_TRACE(clip ? "clip" : "no clip");
        BakeParams p = test::smallBake(vol);
        p.views_spec = "rings:2:20";
        p.threads = 1;
        if (clip) p.proxy.clip = {{0.3, 1, 0, 0}};
        ASSERT_TRUE(bakeAsset(dir + "/point.olf", p, nullptr).ok());
        p.supersample = 2;
        p.downsample = BakeParams::Downsample::Fit;
        ASSERT_TRUE(bakeAsset(dir + "/fit.olf", p, nullptr).ok());
        p.fit_centres = true;
        Status s = bakeAsset(dir + "/centres1.olf", p, nullptr);
        ASSERT_TRUE(s.ok()) << s.message;
        p.threads = 2;
        ASSERT_TRUE(bakeAsset(dir + "/centres2.olf", p, nullptr).ok());
        const std::string one = test::readFileBytes(dir + "/centres1.olf");
        EXPECT_EQ(test::readFileBytes(dir + "/centres2.olf"), one);
        BakePart part;
        ASSERT_TRUE(bakePart(p, &part, nullptr).ok());
        std::vector<uint8_t> merged;
        ASSERT_TRUE(mergeParts({part}, {"part"}, &merged).ok());
        EXPECT_EQ(std::string(merged.begin(), merged.end()), one) << "a part";

        formats::AssetReader point, fit, centres;
        ASSERT_TRUE(point.openFile(dir + "/point.olf").ok());
        ASSERT_TRUE(fit.openFile(dir + "/fit.olf").ok());
        ASSERT_TRUE(centres.openFile(dir + "/centres1.olf").ok());
        EXPECT_NE(centres.metadataJson().find("\"fit_centres\": true"), std::string::npos);
        EXPECT_EQ(fit.metadataJson().find("\"fit_centres\""), std::string::npos);
        double fit_error = 0, centres_error = 0;
        size_t closer = 0;
        for (uint32_t v = 0; v < point.keyViewCount(); ++v) {
            formats::KeyViewImage a, b, c;
            ASSERT_TRUE(point.decodeKeyView(v, &a).ok());
            ASSERT_TRUE(fit.decodeKeyView(v, &b).ok());
            ASSERT_TRUE(centres.decodeKeyView(v, &c).ok());
            double eb = 0, ec = 0;
            for (uint32_t y = 0; y < a.height; ++y)
                for (uint32_t x = 0; x < a.width; ++x)
                    for (int ch = 0; ch < 4; ++ch) {
                        eb += std::pow(storedTexel(b, x, y, ch) - storedTexel(a, x, y, ch), 2);
                        ec += std::pow(storedTexel(c, x, y, ch) - storedTexel(a, x, y, ch), 2);
                    }
            closer += ec < eb;
            fit_error += eb, centres_error += ec;
        }
        EXPECT_EQ(closer, size_t(point.keyViewCount())) << "every view comes closer to the point-sampled one";
        EXPECT_LT(centres_error, 0.75 * fit_error) << fit_error << " -> " << centres_error;
    }
    BakeParams q = test::smallBake(vol);
    q.supersample = 2;
    q.fit_centres = true;
    EXPECT_EQ(bakeAsset(dir + "/x.olf", q, nullptr).param, "fit_centres");
    EXPECT_FALSE(std::filesystem::exists(dir + "/x.olf"));
}
