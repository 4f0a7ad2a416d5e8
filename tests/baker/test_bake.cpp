// tests/baker/test_bake.cpp: packing and the one-shot bake: deterministic bytes (any thread count),
// staged (keep-slices -> proxy -> keyviews -> pack) == one-shot with a clip plane, the in-memory PNG
// quantisation matches the files, crop rectangles.
#include "bake/depth_from_views.h"
#include "bake/key_downsample.h"
#include "bake_test_util.h"
#include "proxy_test_volumes.h"
#include "test_util.h"

#include <ibvr/baker/bake.h>
#include <ibvr/baker/keyviews.h>
#include <ibvr/baker/mesh_io.h>
#include <ibvr/baker/nrrd_write.h>
#include <ibvr/baker/part.h>
#include <ibvr/baker/raycast.h>
#include <ibvr/baker/volume.h>
#include <ibvr/formats/asset_reader.h>
#include <ibvr/formats/asset_writer.h>
#include <ibvr/formats/camera_model.h>
#include <ibvr/formats/depth_png.h>
#include <ibvr/formats/olf_layout.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>

#include <filesystem>
#include <random>

using namespace ibvr;
using namespace ibvr::baker;
using ibvr::test::smallBake;
using ibvr::test::writeBallVolume;

TEST(Bake, QuantisationMatchesThePngRoundTrip) {
    std::mt19937 rng(5);
    std::uniform_real_distribution<float> u(0, 1);
    formats::ImageRGBA img;
    img.width = 61;
    img.height = 17;
    for (size_t i = 0; i < size_t(img.width) * img.height; ++i) {
        float a = i % 7 == 0 ? 0.0f : u(rng);
        img.rgba.insert(img.rgba.end(), {u(rng) * a, u(rng) * a, u(rng) * a, a});
    }
    std::vector<uint8_t> png;
    ASSERT_TRUE(formats::encodePngRGBA(img, 8, &png).ok());
    formats::ImageRGBA decoded;
    ASSERT_TRUE(formats::readPngRGBAMemory(png.data(), png.size(), "mem", &decoded).ok());
    quantizeLikePng8(&img);
    EXPECT_EQ(img.rgba, decoded.rgba);  // bit-identical, or staged and one-shot bakes would differ
}

TEST(Bake, KeyViewCropIsTheTightRectangle) {
    formats::ImageRGBA img;
    img.width = 10;
    img.height = 8;
    img.rgba.assign(10 * 8 * 4, 0.0f);
    auto set = [&](int x, int y, float a) { img.rgba[size_t(y * 10 + x) * 4 + 3] = a; };
    set(2, 3, 0.5f);
    set(6, 5, 1.0f);
    set(8, 0, 0.001f);  // rounds to 0: not part of the crop
    formats::KeyViewImage kv = toKeyViewImage(img);
    EXPECT_EQ(kv.crop_x, 2u);
    EXPECT_EQ(kv.crop_y, 3u);
    EXPECT_EQ(kv.crop_w, 5u);
    EXPECT_EQ(kv.crop_h, 3u);
    ASSERT_EQ(kv.rgba.size(), 5u * 3u * 4u);
    EXPECT_EQ(kv.rgba[3], 128);  // (2,3): 0.5 -> 128 (rounded, not truncated)
    EXPECT_EQ(kv.rgba[(2 * 5 + 4) * 4 + 3], 255);
    formats::ImageRGBA empty = img;
    std::fill(empty.rgba.begin(), empty.rgba.end(), 0.0f);
    kv = toKeyViewImage(empty);
    EXPECT_EQ(kv.crop_w, 0u);
    EXPECT_TRUE(kv.rgba.empty());
}

TEST(Bake, SameBytesTwiceAndForAnyThreadCount) {
    const std::string dir = test::makeTempDir("bake_det");
    const std::string vol = writeBallVolume(dir);
    BakeParams p = smallBake(vol);
    p.threads = 1;
    BakeReport r1;
    Status s = bakeAsset(dir + "/a.olf", p, &r1);
    ASSERT_TRUE(s.ok()) << s.message;
    p.threads = 2;
    ASSERT_TRUE(bakeAsset(dir + "/b.olf", p, nullptr).ok());
    const std::string a = test::readFileBytes(dir + "/a.olf"), b = test::readFileBytes(dir + "/b.olf");
    ASSERT_FALSE(a.empty());
    EXPECT_EQ(a, b);
    formats::AssetReader reader;
    ASSERT_TRUE(reader.openFile(dir + "/a.olf").ok());
    EXPECT_TRUE(reader.verify().ok());
    EXPECT_EQ(reader.keyViewCount(), 6u);
    EXPECT_EQ(reader.visibility().view_count, 6u);
    EXPECT_FALSE(reader.bsp().empty());
    EXPECT_NE(reader.metadataJson().find("\"tool\""), std::string::npos);
    // Every key view holds something (the ball fills the middle of every view).
    for (uint32_t v = 0; v < 6; ++v) {
        formats::KeyViewImage kv;
        ASSERT_TRUE(reader.decodeKeyView(v, &kv).ok());
        EXPECT_GT(kv.crop_w, 0u);
    }
    // With more than one thread each view is composed while the next renders (bakeViews): the
    // same bytes as one thread, also where composing does more (editable slices; fitted key views
    // with the colour step chosen per view) and for a part, whose sections compress as composed.
    for (int variant = 0; variant < 2; ++variant) {
        BakeParams q = smallBake(vol);
        q.views_spec = "sphere:9";
        if (variant == 0) q.editable = true;
        if (variant == 1) {
            q.supersample = 2;
            q.downsample = BakeParams::Downsample::Fit;
            q.pack.colour_step = kColourStepAuto;
        }
        std::string one;
        for (unsigned threads : {1u, 2u, 3u}) {
            q.threads = threads;
            const std::string out = dir + "/v" + std::to_string(variant) + "_" + std::to_string(threads) + ".olf";
            s = bakeAsset(out, q, nullptr);
            ASSERT_TRUE(s.ok()) << s.message;
            if (threads == 1) one = test::readFileBytes(out);
            EXPECT_EQ(test::readFileBytes(out), one) << variant << ", " << threads << " threads";
        }
        BakePart part;
        ASSERT_TRUE(bakePart(q, &part, nullptr).ok());
        std::vector<uint8_t> merged;
        ASSERT_TRUE(mergeParts({part}, {"part"}, &merged).ok());
        EXPECT_EQ(std::string(merged.begin(), merged.end()), one) << variant << ", a part";
    }
}

TEST(Bake, KeyViewsCarryTheContentDepthUnlessAskedNot) {
    const std::string dir = test::makeTempDir("bake_depth");
    const std::string vol = writeBallVolume(dir);
    BakeParams p = smallBake(vol);
    ASSERT_TRUE(bakeAsset(dir + "/a.olf", p, nullptr).ok());
    p.content_depth = false;
    ASSERT_TRUE(bakeAsset(dir + "/b.olf", p, nullptr).ok());
    formats::AssetReader with, without;
    ASSERT_TRUE(with.openFile(dir + "/a.olf").ok());
    ASSERT_TRUE(without.openFile(dir + "/b.olf").ok());
    for (uint32_t v = 0; v < with.keyViewCount(); ++v) {
        formats::KeyViewImage a, b;
        ASSERT_TRUE(with.decodeKeyView(v, &a).ok());
        ASSERT_TRUE(without.decodeKeyView(v, &b).ok());
        EXPECT_EQ(a.rgba, b.rgba);  // the depth changes nothing else
        EXPECT_TRUE(b.depth.empty());
        ASSERT_EQ(a.depth.size(), size_t(a.crop_w) * a.crop_h);
        // The content lies inside the volume's depth range for this camera, behind the proxy.
        double dmin, dmax;
        const formats::Camera& cam = with.cameras()[v];
        std::unique_ptr<Volume> volume;
        ASSERT_TRUE(loadVolume(vol, &volume).ok());
        depthRange(volume->info(), cam, &dmin, &dmax);
        size_t with_depth = 0;
        for (size_t i = 0; i < a.depth.size(); ++i) {
            if (a.rgba[i * 4 + 3] == 0) continue;
            if (a.depth[i] > 0) ++with_depth;
            EXPECT_GE(a.depth[i], dmin - 1e-3) << "view " << v << " pixel " << i;
            EXPECT_LE(a.depth[i], dmax + 1e-3) << "view " << v << " pixel " << i;
        }
        EXPECT_GT(with_depth, a.depth.size() / 4) << "view " << v;
    }
}

// The one-shot bake renders with the transfer function truth, slices and proxy load: a
// range-relative preset (generic) takes the volume's smallest spacing as its reference step. The
// ball's spacing is far from 1, so a bake that loaded the preset with a 1-unit reference (as it
// once did) renders about ten times the opacity per sample.
TEST(Bake, OneShotSlicesAreWhatTruthRenders) {
    const std::string dir = test::makeTempDir("bake_tf_ref");
    const std::string vol = writeBallVolume(dir);
    BakeParams p = smallBake(vol);
    const std::string slices = dir + "/slices";
    std::filesystem::create_directories(slices);
    p.keep_slices_dir = slices;
    Status s = bakeAsset(dir + "/a.olf", p, nullptr);
    ASSERT_TRUE(s.ok()) << s.message;
    std::unique_ptr<Volume> volume;
    ASSERT_TRUE(loadVolume(vol, &volume).ok());
    ASSERT_GT(std::abs(volume->info().spacing[0] - 1.0), 0.5);
    TransferFunction tf;
    ASSERT_TRUE(loadTransferFunction("generic", volume->info(), &tf).ok());
    std::unique_ptr<RayCaster> rc;
    ASSERT_TRUE(RayCaster::create(*volume, tf, RenderParams{}, &rc).ok());
    formats::RaySliceSet kept;
    ASSERT_TRUE(formats::readRaySliceSet(slices, &kept).ok());
    ASSERT_FALSE(kept.views.empty());
    for (size_t v = 0; v < kept.views.size(); ++v) {
        // Slice 0 lies at the box's nearest depth: the whole ray, i.e. the truth image.
        formats::ImageRGBA slice0, full;
        ASSERT_TRUE(formats::readSliceImage(slices, kept, v, 0, &slice0).ok());
        ASSERT_TRUE(rc->renderTruth(kept.views[v].camera, &full, nullptr).ok());
        ASSERT_EQ(slice0.rgba.size(), full.rgba.size());
        double alpha = 0, worst = 0;
        for (size_t i = 0; i < full.rgba.size(); ++i) {
            worst = std::max(worst, double(std::abs(slice0.rgba[i] - full.rgba[i])));
            if (i % 4 == 3) alpha += full.rgba[i];
        }
        EXPECT_GT(alpha, 5.0) << "view " << v << " shows the ball";
        EXPECT_LT(worst, 3.0 / 255) << "view " << v << ": kept slice 0 against truth";
    }
}

// A full key view (crop applied) of an asset: RGBA8, width x height, transparent outside the crop.
std::vector<uint8_t> fullKeyView(const formats::KeyViewImage& k) {
    std::vector<uint8_t> out(size_t(k.width) * k.height * 4, 0);
    for (uint32_t y = 0; y < k.crop_h; ++y)
        for (uint32_t x = 0; x < k.crop_w * 4; ++x)
            out[(size_t(y + k.crop_y) * k.width + k.crop_x) * 4 + x] = k.rgba[size_t(y) * k.crop_w * 4 + x];
    return out;
}

// --supersample 2: each stored key view is the 2 x 2 box filter of the view rendered at twice the
// size (the same proxy, slices and composition), at the asset's own size; the depth plane is kept.
TEST(Bake, SupersampledKeyViewsAreTheBoxFilteredLargerOnes) {
    const std::string dir = test::makeTempDir("bake_supersample");
    const std::string vol = writeBallVolume(dir);
    BakeParams p = smallBake(vol);
    p.supersample = 2;
    Status s = bakeAsset(dir + "/ss.olf", p, nullptr);
    ASSERT_TRUE(s.ok()) << s.message;
    BakeParams big = smallBake(vol);
    big.width *= 2;
    big.height *= 2;
    s = bakeAsset(dir + "/big.olf", big, nullptr);
    ASSERT_TRUE(s.ok()) << s.message;
    formats::AssetReader ss, large;
    ASSERT_TRUE(ss.openFile(dir + "/ss.olf").ok());
    ASSERT_TRUE(large.openFile(dir + "/big.olf").ok());
    ASSERT_EQ(ss.keyViewCount(), large.keyViewCount());
    size_t shown = 0;
    for (uint32_t v = 0; v < ss.keyViewCount(); ++v) {
        EXPECT_EQ(ss.cameras()[v].width, p.width);
        EXPECT_EQ(ss.cameras()[v].height, p.height);
        formats::KeyViewImage a, b;
        ASSERT_TRUE(ss.decodeKeyView(v, &a).ok());
        ASSERT_TRUE(large.decodeKeyView(v, &b).ok());
        ASSERT_EQ(a.width, p.width);
        ASSERT_EQ(b.width, 2 * p.width);
        EXPECT_FALSE(a.depth.empty());
        const std::vector<uint8_t> fa = fullKeyView(a), fb = fullKeyView(b);
        int worst = 0;
        for (uint32_t y = 0; y < p.height; ++y)
            for (uint32_t x = 0; x < p.width; ++x)
                for (int c = 0; c < 4; ++c) {
                    int sum = 0;
                    for (uint32_t dy = 0; dy < 2; ++dy)
                        for (uint32_t dx = 0; dx < 2; ++dx)
                            sum += fb[(size_t(2 * y + dy) * b.width + 2 * x + dx) * 4 + size_t(c)];
                    const int got = fa[(size_t(y) * a.width + x) * 4 + size_t(c)];
                    // The bake filters before quantising (as PNG 8 does: straight alpha, so a
                    // level or so per texel), the test after.
                    worst = std::max(worst, std::abs(4 * got - sum));
                    shown += c == 3 && got > 0;
                }
        EXPECT_LE(worst, 8) << "view " << v << ": 4 x stored against the sum of the 2 x 2 block";
    }
    EXPECT_GT(shown, 100u);
    // Not with an editable asset, and only 1..kMaxSupersample.
    p.editable = true;
    s = bakeAsset(dir + "/e.olf", p, nullptr);
    EXPECT_FALSE(s.ok());
    EXPECT_NE(s.message.find("supersample"), std::string::npos) << s.message;
    p.editable = false;
    p.supersample = kMaxSupersample + 1;
    s = bakeAsset(dir + "/f.olf", p, nullptr);
    EXPECT_FALSE(s.ok());
    EXPECT_NE(s.message.find("supersample"), std::string::npos) << s.message;
    EXPECT_FALSE(std::filesystem::exists(dir + "/e.olf"));
    EXPECT_FALSE(std::filesystem::exists(dir + "/f.olf"));
}

// The bilinear interpolation of a W x H image to n times its size, as fitKeyView models a key
// view's lookups: fine pixel i at texel coordinate (i + 0.5) / n - 0.5, edge texels clamped.
formats::ImageRGBA bilinearUp(const formats::ImageRGBA& x, uint32_t n) {
    formats::ImageRGBA out;
    out.width = x.width * n;
    out.height = x.height * n;
    out.rgba.assign(size_t(out.width) * out.height * 4, 0.0f);
    const auto tap = [n](uint32_t i, uint32_t size, uint32_t* lo, uint32_t* hi) {
        const double c = (i + 0.5) / n - 0.5, c0 = std::floor(c);
        *lo = uint32_t(std::clamp(c0, 0.0, double(size - 1)));
        *hi = uint32_t(std::clamp(c0 + 1, 0.0, double(size - 1)));
        return c - c0;
    };
    for (uint32_t j = 0; j < out.height; ++j)
        for (uint32_t i = 0; i < out.width; ++i) {
            uint32_t x0, x1, y0, y1;
            const double fx = tap(i, x.width, &x0, &x1), fy = tap(j, x.height, &y0, &y1);
            for (int c = 0; c < 4; ++c) {
                const auto at = [&](uint32_t xx, uint32_t yy) {
                    return double(x.rgba[(size_t(yy) * x.width + xx) * 4 + c]);
                };
                out.rgba[(size_t(j) * out.width + i) * 4 + c] =
                    float((1 - fy) * ((1 - fx) * at(x0, y0) + fx * at(x1, y0)) +
                          fy * ((1 - fx) * at(x0, y1) + fx * at(x1, y1)));
            }
        }
    return out;
}

// fitKeyView is the least-squares fit: an image that is itself a bilinear interpolation of W x H
// texels gives those texels back, and for any image the residual of the fit is orthogonal to every
// texel's interpolation kernel (the normal equations U^T (U x - T) = 0), at n = 2, 3 and 4 on a
// non-square image; n = 1 is a copy.
TEST(Bake, FitKeyViewSolvesTheLeastSquaresFit) {
    std::mt19937 rng(22);
    std::uniform_real_distribution<float> u(-0.3f, 1.2f);
    formats::ImageRGBA x;
    x.width = 11;
    x.height = 7;
    for (size_t i = 0; i < size_t(x.width) * x.height * 4; ++i) x.rgba.push_back(u(rng));
    for (uint32_t n : {2u, 3u, 4u}) {
        const formats::ImageRGBA fit = fitKeyView(bilinearUp(x, n), n);
        ASSERT_EQ(fit.width, x.width);
        ASSERT_EQ(fit.height, x.height);
        double worst = 0;
        for (size_t i = 0; i < x.rgba.size(); ++i) worst = std::max(worst, double(std::fabs(fit.rgba[i] - x.rgba[i])));
        EXPECT_LT(worst, 1e-4) << "n = " << n << ": the interpolated texels come back";
        formats::ImageRGBA t;
        t.width = x.width * n;
        t.height = x.height * n;
        for (size_t i = 0; i < size_t(t.width) * t.height * 4; ++i) t.rgba.push_back(u(rng));
        const formats::ImageRGBA x2 = fitKeyView(t, n), up = bilinearUp(x2, n);
        // U^T r per texel and channel, with r = U x - T: perturbing texel k by e changes the fine
        // image by e times its kernel, so U^T r is the residual dotted with bilinearUp of a unit texel.
        double worst_grad = 0;
        for (uint32_t k = 0; k < x.width * x.height; k += 5) {
            formats::ImageRGBA unit = x2;
            std::fill(unit.rgba.begin(), unit.rgba.end(), 0.0f);
            for (int c = 0; c < 4; ++c) unit.rgba[size_t(k) * 4 + c] = 1.0f;
            const formats::ImageRGBA kernel = bilinearUp(unit, n);
            for (int c = 0; c < 4; ++c) {
                double g = 0;
                for (size_t i = c; i < t.rgba.size(); i += 4) g += double(kernel.rgba[i]) * (up.rgba[i] - t.rgba[i]);
                worst_grad = std::max(worst_grad, std::fabs(g));
            }
        }
        EXPECT_LT(worst_grad, 1e-4) << "n = " << n << ": the normal equations hold";
        // And it is not the box filter: the box mean of a random image is not a fit.
        double box_gap = 0;
        for (uint32_t y = 0; y < x.height; ++y)
            for (uint32_t xx = 0; xx < x.width; ++xx) {
                double m = 0;
                for (uint32_t dy = 0; dy < n; ++dy)
                    for (uint32_t dx = 0; dx < n; ++dx) m += t.rgba[((size_t(y) * n + dy) * t.width + xx * n + dx) * 4];
                box_gap = std::max(box_gap, std::fabs(m / (n * n) - x2.rgba[(size_t(y) * x.width + xx) * 4]));
            }
        EXPECT_GT(box_gap, 0.05) << "n = " << n;
    }
    const formats::ImageRGBA same = fitKeyView(x, 1);
    EXPECT_EQ(same.rgba, x.rgba);
}

// --supersample 2 --downsample fit: the key views are stored signed, hold the negative values a
// fit leaves beside edges, and their bilinear interpolation matches the view rendered at twice the
// size more closely than the box-filtered key views' does. Fit needs supersample >= 2.
TEST(Bake, FittedKeyViewsMatchTheLargerRenderBetterThanBoxFiltered) {
    const std::string dir = test::makeTempDir("bake_fit");
    const std::string vol = writeBallVolume(dir);
    BakeParams p = smallBake(vol);
    p.supersample = 2;
    ASSERT_TRUE(bakeAsset(dir + "/box.olf", p, nullptr).ok());
    p.downsample = BakeParams::Downsample::Fit;
    Status s = bakeAsset(dir + "/fit.olf", p, nullptr);
    ASSERT_TRUE(s.ok()) << s.message;
    BakeParams big = smallBake(vol);
    big.width *= 2;
    big.height *= 2;
    ASSERT_TRUE(bakeAsset(dir + "/big.olf", big, nullptr).ok());
    formats::AssetReader fit, box, large;
    ASSERT_TRUE(fit.openFile(dir + "/fit.olf").ok());
    ASSERT_TRUE(box.openFile(dir + "/box.olf").ok());
    ASSERT_TRUE(large.openFile(dir + "/big.olf").ok());
    ASSERT_NE(fit.metadataJson().find("\"downsample\": \"fit\""), std::string::npos) << fit.metadataJson();
    double err_fit = 0, err_box = 0;
    size_t negative = 0;
    for (uint32_t v = 0; v < fit.keyViewCount(); ++v) {
        formats::KeyViewImage a, b, c;
        ASSERT_TRUE(fit.decodeKeyView(v, &a).ok());
        ASSERT_TRUE(box.decodeKeyView(v, &b).ok());
        ASSERT_TRUE(large.decodeKeyView(v, &c).ok());
        EXPECT_TRUE(a.signed_texels);
        EXPECT_FALSE(b.signed_texels);
        const std::vector<uint8_t> fa = fullKeyView(a), fb = fullKeyView(b), fc = fullKeyView(c);
        formats::ImageRGBA xa, xb;
        xa.width = xb.width = a.width;
        xa.height = xb.height = a.height;
        for (size_t i = 0; i < fa.size(); ++i) {
            xa.rgba.push_back(float(int8_t(fa[i])) / 127.0f);
            xb.rgba.push_back(float(fb[i]) / 255.0f);
            negative += int8_t(fa[i]) < 0;
        }
        const formats::ImageRGBA ua = bilinearUp(xa, 2), ub = bilinearUp(xb, 2);
        for (size_t i = 0; i < fc.size(); ++i) {
            const double want = fc[i] / 255.0;
            err_fit += std::pow(std::clamp(double(ua.rgba[i]), 0.0, 1.0) - want, 2);
            err_box += std::pow(double(ub.rgba[i]) - want, 2);
        }
    }
    EXPECT_GT(negative, 50u);
    EXPECT_LT(err_fit, 0.7 * err_box) << "fit " << err_fit << " against box " << err_box;
    p.supersample = 1;
    s = bakeAsset(dir + "/one.olf", p, nullptr);
    EXPECT_FALSE(s.ok());
    EXPECT_NE(s.message.find("downsample"), std::string::npos) << s.message;
    EXPECT_FALSE(std::filesystem::exists(dir + "/one.olf"));
}

// --quantize auto (chooseColourStep): a key view that its texels reproduce exactly keeps every
// bit, one whose finer render its bilinear interpolation cannot follow takes the coarsest step;
// signed (fitted) and unsigned (box) views alike. Without a finer render there is nothing to
// weigh, and the answer is 1.
TEST(Bake, AutoColourStepWeighsRoundingAgainstTheViewsOwnError) {
    const uint32_t w = 24, h = 16, n = 2;
    formats::ImageRGBA ramp;  // opaque, a smooth ramp in every colour channel
    ramp.width = w;
    ramp.height = h;
    for (uint32_t y = 0; y < h; ++y)
        for (uint32_t x = 0; x < w; ++x)
            ramp.rgba.insert(ramp.rgba.end(), {0.1f + 0.03f * float(x), 0.2f + 0.02f * float(y), 0.5f, 1.0f});
    const formats::ImageRGBA smooth = bilinearUp(ramp, n);
    formats::ImageRGBA checker;  // opaque, alternating per finer pixel: nothing bilinear can follow
    checker.width = w * n;
    checker.height = h * n;
    for (uint32_t y = 0; y < h * n; ++y)
        for (uint32_t x = 0; x < w * n; ++x) {
            const float v = ((x + y) & 1) ? 0.8f : 0.2f;
            checker.rgba.insert(checker.rgba.end(), {v, v, v, 1.0f});
        }
    for (bool fit : {true, false}) {
        formats::ImageRGBA a = smooth, b = checker;
        downsampleKeyView(n, fit, &a, nullptr);
        downsampleKeyView(n, fit, &b, nullptr);
        if (!fit) quantizeLikePng8(&a), quantizeLikePng8(&b);
        const formats::KeyViewImage ka = toKeyViewImage(a, nullptr, fit), kb = toKeyViewImage(b, nullptr, fit);
        EXPECT_EQ(chooseColourStep(smooth, n, ka), 1u) << (fit ? "fit" : "box");
        EXPECT_EQ(chooseColourStep(checker, n, kb), kMaxAutoColourStep) << (fit ? "fit" : "box");
        EXPECT_EQ(chooseColourStep(checker, 1, kb), 1u);
        EXPECT_EQ(chooseColourStep(smooth, n + 1, kb), 1u) << "the finer render's size does not match";
    }
}

// bake --supersample 2 --downsample fit --quantize auto: each key view is stored at one of the
// steps 1..kMaxAutoColourStep (its bytes are those of the bake at that step), the report counts the
// views per step, and the metadata says "auto". Smooth balls keep every bit; voxel noise, finer than
// a texel, takes a coarser step. Auto needs supersample >= 2.
TEST(Bake, AutoColourStepIsChosenPerViewAndRecorded) {
    const std::string dir = test::makeTempDir("bake_auto_step");
    // Voxel noise inside a ball: detail finer than a texel, which the key views cannot hold.
    auto noise = test::makeVolume(32, [](double x, double y, double z) {
        const uint32_t h = uint32_t(int((x + 1) * 16)) * 73856093u ^ uint32_t(int((y + 1) * 16)) * 19349663u ^
                           uint32_t(int((z + 1) * 16)) * 83492791u;
        return x * x + y * y + z * z < 0.6 ? float((h >> 8) % 200) : 0.0f;
    });
    const std::string noise_path = dir + "/noise.nrrd";
    ASSERT_TRUE(writeNrrd(noise_path, *noise).ok());
    for (const std::string& vol : {writeBallVolume(dir), noise_path}) {
        const bool noisy = vol == noise_path;
        BakeParams p = smallBake(vol);
        p.supersample = 2;
        p.downsample = BakeParams::Downsample::Fit;
        p.pack.colour_step = kColourStepAuto;
        BakeReport rep;
        Status s = bakeAsset(dir + "/auto.olf", p, &rep);
        ASSERT_TRUE(s.ok()) << s.message;
        formats::AssetReader autos;
        ASSERT_TRUE(autos.openFile(dir + "/auto.olf").ok());
        EXPECT_NE(autos.metadataJson().find("\"colour_step\": \"auto\""), std::string::npos) << autos.metadataJson();
        ASSERT_EQ(rep.colour_steps.size(), size_t(kMaxAutoColourStep) + 1);
        uint64_t counted = 0;
        for (uint64_t c : rep.colour_steps) counted += c;
        EXPECT_EQ(counted, autos.keyViewCount());
        EXPECT_EQ(rep.colour_steps[1], noisy ? 0u : autos.keyViewCount()) << vol;
        std::vector<formats::AssetReader> fixed(kMaxAutoColourStep + 1);
        for (uint32_t q = 1; q <= kMaxAutoColourStep; ++q) {
            p.pack.colour_step = q;
            const std::string path = dir + "/q" + std::to_string(q) + ".olf";
            ASSERT_TRUE(bakeAsset(path, p, nullptr).ok());
            ASSERT_TRUE(fixed[q].openFile(path).ok());
        }
        std::vector<uint64_t> found(kMaxAutoColourStep + 1, 0);
        for (uint32_t v = 0; v < autos.keyViewCount(); ++v) {
            formats::KeyViewImage a;
            ASSERT_TRUE(autos.decodeKeyView(v, &a).ok());
            uint32_t step = 0;  // the coarsest step whose bake stored the same bytes
            for (uint32_t q = kMaxAutoColourStep; q >= 1 && !step; --q) {
                formats::KeyViewImage b;
                ASSERT_TRUE(fixed[q].decodeKeyView(v, &b).ok());
                if (b.rgba == a.rgba) step = q;
            }
            ASSERT_NE(step, 0u) << vol << ": view " << v << " is not the bake of any step";
            found[step] += 1;
        }
        // A view whose rounding changes nothing at a coarser step matches that one too, so counted
        // from the coarsest step down the report never runs ahead of what was found.
        uint64_t coarser_found = 0, coarser_reported = 0;
        for (uint32_t q = kMaxAutoColourStep; q >= 1; --q) {
            coarser_found += found[q];
            coarser_reported += rep.colour_steps[q];
            EXPECT_LE(coarser_reported, coarser_found) << vol << ": step " << q;
        }
    }
    BakeParams p = smallBake(noise_path);
    p.pack.colour_step = kColourStepAuto;
    Status s = bakeAsset(dir + "/one.olf", p, nullptr);
    EXPECT_FALSE(s.ok());
    EXPECT_NE(s.message.find("colour_step"), std::string::npos) << s.message;
    EXPECT_FALSE(std::filesystem::exists(dir + "/one.olf"));
}

// refineDepthFromViews on a textured plane seen by five views 10 degrees apart: depth planes put
// 8 depth steps behind it come back to it (within a step) where the texture shows; a plane of one
// colour gives the views nothing to agree on, and its depths stay; the thread count changes nothing.
namespace {

struct PlaneViews {
    std::vector<formats::Camera> cameras;
    std::vector<formats::KeyViewImage> views;
    std::vector<std::vector<float>> truth;  // per view, per texel: the plane's depth
};

PlaneViews planeViews(bool textured, double offset_steps) {
    PlaneViews out;
    const glm::dvec3 normal = glm::normalize(glm::dvec3(0, 1, 1));  // the plane through 0, tilted 45 degrees
    const double tilt[5][2] = {{0, 0}, {10, 0}, {-10, 0}, {0, 10}, {0, -10}};
    for (const auto& t : tilt) {
        formats::Camera c;
        const double ax = t[0] * M_PI / 180.0, ay = t[1] * M_PI / 180.0;
        c.eye[0] = 10 * std::sin(ax);
        c.eye[1] = 10 * std::sin(ay);
        c.eye[2] = 10 * std::cos(ax) * std::cos(ay);
        c.at[0] = c.at[1] = c.at[2] = 0;
        c.up[0] = 0, c.up[1] = 1, c.up[2] = 0;
        c.width = c.height = 64;
        c.fov_deg = 30;
        const formats::CameraFrame f = formats::cameraFrame(c);
        formats::KeyViewImage k;
        k.width = k.height = 64;
        k.crop_w = k.crop_h = 64;
        std::vector<float> depth(64 * 64), truth(64 * 64);
        for (uint32_t j = 0; j < 64; ++j)
            for (uint32_t i = 0; i < 64; ++i) {
                glm::dvec3 o, d;
                f.pixelRay(i, j, &o, &d);
                const double s = -glm::dot(o, normal) / glm::dot(d, normal);
                const glm::dvec3 hit = o + s * d;
                const double v =
                    textured ? 0.5 + 0.2 * std::sin(9.0 * hit.x) * std::cos(7.0 * hit.y) + 0.2 * std::sin(5.0 * hit.z)
                             : 0.6;
                const uint8_t b = uint8_t(std::lround(v * 255));
                k.rgba.insert(k.rgba.end(), {b, b, b, 255});
                truth[j * 64 + i] = float(f.depth(hit));
            }
        float near = 0, far = 0;
        formats::keyViewDepthRange(truth.data(), truth.size(), &near, &far);
        const double step = (double(far) - double(near)) / 254.0;
        for (size_t i = 0; i < depth.size(); ++i) depth[i] = float(truth[i] + offset_steps * step);
        k.depth.assign(depth.begin(), depth.end());
        out.cameras.push_back(c);
        out.views.push_back(std::move(k));
        out.truth.push_back(truth);
    }
    return out;
}

// The share of view 0's texels (away from its border) whose depth lies within `steps` of the plane.
double shareNearThePlane(const PlaneViews& p, double steps) {
    float near = 0, far = 0;
    formats::keyViewDepthRange(p.truth[0].data(), p.truth[0].size(), &near, &far);
    const double step = (double(far) - double(near)) / 254.0;
    size_t in = 0, all = 0;
    for (uint32_t j = 8; j < 56; ++j)
        for (uint32_t i = 8; i < 56; ++i, ++all)
            in += std::fabs(double(p.views[0].depth[j * 64 + i]) - double(p.truth[0][j * 64 + i])) <= steps * step;
    return double(in) / double(all);
}

}  // namespace

TEST(Bake, DepthFromViewsFindsTheDepthTheViewsAgreeOn) {
    PlaneViews p = planeViews(true, 8.0);
    EXPECT_EQ(shareNearThePlane(p, 1.0), 0.0);
    PlaneViews q = p;
    DepthFromViewsParams dp;
    dp.threads = 1;
    const uint64_t moved = refineDepthFromViews(p.cameras, &p.views, dp);
    EXPECT_GT(moved, 5u * 64 * 64 / 2);
    EXPECT_GT(shareNearThePlane(p, 1.0), 0.9);
    dp.threads = 3;
    EXPECT_EQ(refineDepthFromViews(q.cameras, &q.views, dp), moved);
    for (size_t v = 0; v < p.views.size(); ++v) EXPECT_TRUE(p.views[v].depth == q.views[v].depth) << "view " << v;

    PlaneViews flat = planeViews(false, 8.0);
    const std::vector<float> before(flat.views[0].depth.begin(), flat.views[0].depth.end());
    EXPECT_EQ(refineDepthFromViews(flat.cameras, &flat.views, dp), 0u);
    EXPECT_TRUE(std::equal(before.begin(), before.end(), flat.views[0].depth.begin()));
}

// bake with depth_from_views: the metadata says so, the report counts the texels that moved, and
// the depth planes differ from the same bake's without it (nothing else does). Two shards' parts
// merge to the same bytes, the merge refining what the one process refined. It needs the depth
// planes (editable bakes: tests/baker/test_recut.cpp).
TEST(Bake, DepthFromViewsRefinesTheBakesDepthPlanes) {
    const std::string dir = test::makeTempDir("bake_depth_from_views");
    auto noise = test::makeVolume(32, [](double x, double y, double z) {
        const uint32_t h = uint32_t(int((x + 1) * 8)) * 73856093u ^ uint32_t(int((y + 1) * 8)) * 19349663u ^
                           uint32_t(int((z + 1) * 8)) * 83492791u;
        return x * x + y * y + z * z < 0.6 ? float(40 + (h >> 8) % 160) : 0.0f;
    });
    const std::string vol = dir + "/noise.nrrd";
    ASSERT_TRUE(writeNrrd(vol, *noise).ok());
    BakeParams p = smallBake(vol);
    p.views_spec = "rings:3:10";
    ASSERT_TRUE(bakeAsset(dir + "/plain.olf", p, nullptr).ok());
    p.depth_from_views = true;
    BakeReport rep;
    Status s = bakeAsset(dir + "/refined.olf", p, &rep);
    ASSERT_TRUE(s.ok()) << s.message;
    EXPECT_GT(rep.depth_texels_moved, 0u);
    formats::AssetReader plain, refined;
    ASSERT_TRUE(plain.openFile(dir + "/plain.olf").ok());
    ASSERT_TRUE(refined.openFile(dir + "/refined.olf").ok());
    EXPECT_NE(refined.metadataJson().find("\"depth_from_views\": true"), std::string::npos) << refined.metadataJson();
    ASSERT_EQ(plain.keyViewCount(), refined.keyViewCount());
    size_t depth_differs = 0;
    for (uint32_t v = 0; v < plain.keyViewCount(); ++v) {
        formats::KeyViewImage a, b;
        ASSERT_TRUE(plain.decodeKeyView(v, &a).ok());
        ASSERT_TRUE(refined.decodeKeyView(v, &b).ok());
        EXPECT_TRUE(a.rgba == b.rgba) << "view " << v << ": the colours are the bake's";
        depth_differs += a.depth_code != b.depth_code;
    }
    EXPECT_GT(depth_differs, 0u);

    std::vector<BakePart> parts(2);
    for (uint32_t k = 0; k < 2; ++k) {
        BakeParams q = p;
        q.shard = {k, 2};
        ASSERT_TRUE(bakePart(q, &parts[k], nullptr).ok());
    }
    std::vector<uint8_t> merged;
    MergeReport mr;
    s = mergeParts({parts[1], parts[0]}, {"p1", "p0"}, &merged, {}, MergeViews::Owner, &mr);
    ASSERT_TRUE(s.ok()) << s.message;
    EXPECT_TRUE(mr.depth_from_views);
    EXPECT_EQ(mr.depth_texels_moved, rep.depth_texels_moved);
    EXPECT_TRUE(std::string(merged.begin(), merged.end()) == test::readFileBytes(dir + "/refined.olf"))
        << "the one-process bytes";
    BakeParams plain_p = p;
    plain_p.depth_from_views = false;
    for (uint32_t k = 0; k < 2; ++k) {
        plain_p.shard = {k, 2};
        ASSERT_TRUE(bakePart(plain_p, &parts[k], nullptr).ok());
    }
    ASSERT_TRUE(mergeParts(parts, {"q0", "q1"}, &merged, {}, MergeViews::Owner, &mr).ok());
    EXPECT_FALSE(mr.depth_from_views);
    EXPECT_TRUE(std::string(merged.begin(), merged.end()) == test::readFileBytes(dir + "/plain.olf"));

    BakeParams q = p;
    q.content_depth = false;
    s = bakeAsset(dir + "/bad.olf", q, nullptr);
    EXPECT_FALSE(s.ok());
    EXPECT_EQ(s.param, "depth_from_views") << s.message;
    EXPECT_FALSE(std::filesystem::exists(dir + "/bad.olf"));
}

TEST(Bake, StagedPipelineGivesTheOneShotBytes) {
    const std::string dir = test::makeTempDir("bake_staged");
    const std::string vol = writeBallVolume(dir);
    BakeParams p = smallBake(vol);
    p.proxy_spec = "iso";               // what the staged `proxy` stage below builds
    p.proxy.clip = {{1, 0.2, 0, 0.1}};  // keep x + 0.2 y + 0.1 >= 0
    const std::string slices = dir + "/slices";
    std::filesystem::create_directories(slices);
    p.keep_slices_dir = slices;
    Status s = bakeAsset(dir + "/oneshot.olf", p, nullptr);
    ASSERT_TRUE(s.ok()) << s.message;

    // proxy --clip
    std::unique_ptr<Volume> volume;
    ASSERT_TRUE(loadVolume(vol, &volume).ok());
    TransferFunction tf;
    ASSERT_TRUE(loadTransferFunction("generic", volume->info(), &tf).ok());
    ProxyParams pp;
    pp.faces = 300;
    pp.clip = p.proxy.clip;
    Mesh proxy;
    ProxyReport report;
    ASSERT_TRUE(buildIsoProxy(*volume, tf, pp, &proxy, &report).ok());
    proxy.metadata = proxyMetadata("iso", volume->info(), tf, pp, report);
    ASSERT_TRUE(writePly(dir + "/proxy.ply", proxy).ok());
    // keyviews, first computing the content depth from the front slices: the kept set's own
    // content_depth files are left out of its views.json (they come back below).
    {
        formats::RaySliceSet kept;
        ASSERT_TRUE(formats::readRaySliceSet(slices, &kept).ok());
        for (auto& v : kept.views) {
            EXPECT_FALSE(v.content_depth.empty()) << "the bake keeps what `slices` writes";
            v.content_depth.clear();
        }
        ASSERT_TRUE(formats::writeRaySliceSetJson(slices, kept).ok());
    }
    Mesh loaded;
    ASSERT_TRUE(loadProxyFile(dir + "/proxy.ply", &loaded).ok());
    const std::string keys = dir + "/keys";
    std::filesystem::create_directories(keys);
    KeyViewStageStats computed;
    s = buildKeyViewDir(slices, loaded, keys, 2, KeyViewParams{}, {}, &computed);
    ASSERT_TRUE(s.ok()) << s.message;
    // pack
    PackInput input;
    ASSERT_TRUE(loadProxyFile(dir + "/proxy.ply", &input.proxy).ok());
    s = readKeyViewDir(keys, 2, &input);
    ASSERT_TRUE(s.ok()) << s.message;
    formats::AssetData asset;
    ASSERT_TRUE(packAsset(input, PackParams{}, &asset, nullptr).ok());
    ASSERT_TRUE(formats::writeAsset(dir + "/staged.olf", asset).ok());
    const std::string a = test::readFileBytes(dir + "/oneshot.olf"), b = test::readFileBytes(dir + "/staged.olf");
    ASSERT_FALSE(a.empty());
    EXPECT_EQ(a.size(), b.size());
    EXPECT_TRUE(a == b) << "staged and one-shot assets differ";

    // The same slices with a content_depth file per view (as `slices` writes them, RAYSLICES.md
    // §2.2): keyviews reads it instead of the front slices behind outer faces and writes the same
    // key views and depths, reading fewer slices.
    formats::RaySliceSet set;
    ASSERT_TRUE(formats::readRaySliceSet(slices, &set).ok());
    for (size_t v = 0; v < set.views.size(); ++v) {
        const size_t count = set.views[v].slices.size();
        std::vector<formats::ImageRGBA> images(2 * count);
        std::vector<const formats::ImageRGBA*> ptrs;
        std::vector<double> depths;
        for (size_t k = 0; k < 2 * count; ++k) {
            ASSERT_TRUE(formats::readSliceImage(slices, set, v, k, &images[k]).ok());
            ptrs.push_back(&images[k]);
        }
        for (const auto& r : set.views[v].slices) depths.push_back(r.depth);
        std::vector<float> box;
        boxContentDepth(depths, ptrs, 0, &box);
        set.views[v].content_depth = "box_" + std::to_string(v) + ".png";
        ASSERT_TRUE(formats::writeDepthPng(slices + "/" + set.views[v].content_depth, set.views[v].camera.width,
                                           set.views[v].camera.height, box)
                        .ok());
    }
    ASSERT_TRUE(formats::writeRaySliceSetJson(slices, set).ok());
    const std::string keys2 = dir + "/keys2";
    std::filesystem::create_directories(keys2);
    KeyViewStageStats with_file;
    s = buildKeyViewDir(slices, loaded, keys2, 2, KeyViewParams{}, {}, &with_file);
    ASSERT_TRUE(s.ok()) << s.message;
    size_t files = 0;
    for (const auto& e : std::filesystem::directory_iterator(keys)) {
        const std::string name = e.path().filename().string();
        EXPECT_EQ(test::readFileBytes(keys + "/" + name), test::readFileBytes(keys2 + "/" + name)) << name;
        ++files;
    }
    EXPECT_GT(files, 2 * set.views.size());  // key views and depth files
    EXPECT_LT(with_file.slices_read, computed.slices_read);
    // The depth file keeps every float bit; the earlier 16-bit layout (R, G: high, low halves) reads too.
    const std::vector<float> odd = {0.0f, 1.0f / 3.0f, 123456.789f, 5e-39f};
    ASSERT_TRUE(formats::writeDepthPng(dir + "/d.png", 2, 2, odd).ok());
    std::vector<float> back;
    ASSERT_TRUE(formats::readDepthPng(dir + "/d.png", 2, 2, &back).ok());
    EXPECT_EQ(std::memcmp(back.data(), odd.data(), 16), 0);
    formats::PngSamples old16;
    old16.width = old16.height = 2;
    old16.bits = 16;
    for (float z : odd) {
        uint32_t word;
        std::memcpy(&word, &z, 4);
        old16.rgba16.insert(old16.rgba16.end(), {uint16_t(word >> 16), uint16_t(word & 0xffff), 0, 65535});
    }
    std::vector<uint8_t> png;
    ASSERT_TRUE(formats::encodePngSamples(old16, &png).ok());
    test::writeFileBytes(dir + "/d16.png", std::string(png.begin(), png.end()));
    ASSERT_TRUE(formats::readDepthPng(dir + "/d16.png", 2, 2, &back).ok());
    EXPECT_EQ(std::memcmp(back.data(), odd.data(), 16), 0);
    EXPECT_FALSE(formats::readDepthPng(dir + "/d.png", 3, 2, &back).ok());
    // A broken content_depth file is an error naming it.
    test::writeFileBytes(slices + "/box_0.png", "not a png");
    s = buildKeyViewDir(slices, loaded, keys2, 2, KeyViewParams{}, {}, nullptr);
    EXPECT_FALSE(s.ok());
    EXPECT_NE(s.message.find("box_0.png"), std::string::npos) << s.message;
}

TEST(Bake, ClearErrorsBeforeAnyWork) {
    const std::string dir = test::makeTempDir("bake_err");
    const std::string vol = writeBallVolume(dir);
    BakeParams p = smallBake(vol);
    p.proxy.clip = {{1, 0, 0, -10}};  // removes everything
    Status s = bakeAsset(dir + "/x.olf", p, nullptr);
    EXPECT_FALSE(s.ok());
    EXPECT_NE(s.message.find("removes the whole proxy"), std::string::npos) << s.message;
    EXPECT_FALSE(std::filesystem::exists(dir + "/x.olf"));
    p = smallBake(vol);
    p.keep_slices_dir = dir + "/missing";
    EXPECT_FALSE(bakeAsset(dir + "/x.olf", p, nullptr).ok());
    p = smallBake(dir + "/nope.nrrd");
    s = bakeAsset(dir + "/x.olf", p, nullptr);
    EXPECT_FALSE(s.ok());
    EXPECT_NE(s.message.find("nope.nrrd"), std::string::npos) << s.message;
}

// A job that builds the proxy once (baker/cli/mpi_bake.cpp) in one process: shard 0 builds it and
// shares it; shard 1 renders while it is "not there yet", its views waiting in memory as 8-bit
// bytes (bake.cpp, PendingViews), and composes them when it arrives. Every view must have the bytes
// of the process that had the proxy from the start, whether it waited or not, and the merge must be
// the one-process asset.
TEST(Bake, ViewsWaitingForASharedProxyGiveTheBytesOfTheProcessThatBuiltIt) {
    const std::string dir = test::makeTempDir("bake_wait");
    const std::string vol = writeBallVolume(dir);
    BakeParams p = smallBake(vol);
    p.threads = 1;
    p.views_spec = "sphere:8";
    ASSERT_TRUE(bakeAsset(dir + "/one.olf", p, nullptr).ok());
    const size_t kViews = 8;
    auto every_view = [](size_t* at) {
        return [at](size_t views, size_t* v) {
            if (*at >= views) return false;
            *v = (*at)++;
            return true;
        };
    };
    for (const int not_ready_calls : {3, 1000}) {  // the proxy after three views; only when waited for
        SCOPED_TRACE(not_ready_calls);
        std::string ply, meta;
        size_t at0 = 0, at1 = 0;
        BakeParams a = p;
        a.shard = {0, 2};
        a.next_view = every_view(&at0);
        a.share_proxy = [&](const Status& s, const std::string& bytes, const std::string& m) {
            ASSERT_TRUE(s.ok()) << s.message;
            ply = bytes;
            meta = m;
        };
        BakePart built, waited;
        Status s = bakePart(a, &built, nullptr);
        ASSERT_TRUE(s.ok()) << s.message;
        ASSERT_FALSE(ply.empty());
        BakeParams b = p;
        b.shard = {1, 2};
        b.next_view = every_view(&at1);
        int calls = 0, waits = 0;
        b.fetch_proxy = [&](bool wait, std::string* out_ply, std::string* out_meta, bool* ready) {
            waits += wait ? 1 : 0;
            *ready = wait || ++calls > not_ready_calls;
            if (*ready) *out_ply = ply, *out_meta = meta;
            return Status::success();
        };
        s = bakePart(b, &waited, nullptr);
        ASSERT_TRUE(s.ok()) << s.message;
        EXPECT_EQ(waits, not_ready_calls > 100 ? 1 : 0);
        // Shard 1 of a balanced job holds its views only, each with shard 0's bytes.
        size_t compared = 0;
        for (const formats::CompressedSection& w : waited.sections) {
            ASSERT_EQ(w.type, formats::layout::kTypeKeyView);
            for (const formats::CompressedSection& c : built.sections)
                if (c.type == w.type && c.index == w.index) {
                    EXPECT_EQ(c.frame, w.frame) << "view " << w.index;
                    ++compared;
                }
        }
        EXPECT_EQ(compared, kViews);
        std::vector<uint8_t> merged;
        s = mergeParts({built, waited}, {"built", "waited"}, &merged, {}, MergeViews::AnyShard);
        ASSERT_TRUE(s.ok()) << s.message;
        const std::string one = test::readFileBytes(dir + "/one.olf");
        EXPECT_EQ(std::string(merged.begin(), merged.end()), one);
    }
}
