// tests/baker/test_recut.cpp: `bake --editable` (ray slices and the outer proxy stored in the
// asset) and re-cutting it (recut.h): recut with planes P gives the bytes of `bake --clip P`, recut
// with no planes gives the unclipped bake, non-editable and damaged assets are refused clearly,
// cancellation stops it, and the stored slices are the bytes `--keep-slices` writes.
#include "bake_test_util.h"
#include "proxy_test_volumes.h"
#include "test_util.h"

#include <ibvr/baker/bake.h>
#include <ibvr/baker/nrrd_write.h>
#include <ibvr/baker/recut.h>
#include <ibvr/formats/asset_reader.h>
#include <ibvr/formats/asset_writer.h>

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <atomic>
#include <filesystem>
#include <random>

using namespace ibvr;
using namespace ibvr::baker;
using ibvr::test::smallBake;
using ibvr::test::writeBallVolume;

namespace {

const std::vector<std::array<double, 4>> kPlanes = {{1, 0.2, 0, 0.1}, {0, -0.3, 1, 0.25}};

// One editable bake (unclipped), shared by the tests: the bake is the slow part.
struct Baked {
    std::string dir, volume, editable;
};
const Baked& baked() {
    static Baked b = [] {
        Baked r;
        r.dir = test::makeTempDir("recut");
        r.volume = writeBallVolume(r.dir);
        r.editable = r.dir + "/editable.olf";
        BakeParams p = smallBake(r.volume);
        p.editable = true;
        Status s = bakeAsset(r.editable, p, nullptr);
        EXPECT_TRUE(s.ok()) << s.message;
        return r;
    }();
    return b;
}

std::string recutToFile(const std::string& in, const std::vector<std::array<double, 4>>& planes, bool keep,
                        const std::string& out) {
    RecutParams rp;
    rp.clip = planes;
    rp.keep_ray_slices = keep;
    rp.threads = 2;
    Status s = recutAssetFile(in, out, rp, nullptr);
    EXPECT_TRUE(s.ok()) << s.message;
    return test::readFileBytes(out);
}

}  // namespace

TEST(Recut, RaySliceBytesAreThePngBytes) {
    std::mt19937 rng(9);
    std::uniform_real_distribution<float> u(0, 1);
    formats::ImageRGBA img;
    img.width = 33;
    img.height = 9;
    for (size_t i = 0; i < size_t(img.width) * img.height; ++i) {
        float a = i % 5 == 0 ? 0.0f : u(rng);
        img.rgba.insert(img.rgba.end(), {u(rng) * a, u(rng) * a, u(rng) * a, a});
    }
    // Before and after the bake's PNG quantisation the stored bytes are the same, and they decode to
    // exactly what the PNG reader gives.
    const std::vector<uint8_t> before = raySliceBytes(img);
    quantizeLikePng8(&img);
    EXPECT_EQ(raySliceBytes(img), before);
    formats::ImageRGBA back;
    raySliceImage(before.data(), img.width, img.height, &back);
    EXPECT_EQ(back.rgba, img.rgba);
}

TEST(Recut, EditableBakeStoresTheSlicesKeepSlicesWrites) {
    const std::string dir = test::makeTempDir("recut_keep");
    const std::string vol = writeBallVolume(dir);
    BakeParams p = smallBake(vol);
    p.editable = true;
    p.proxy.clip = kPlanes;
    const std::string slices = dir + "/slices";
    std::filesystem::create_directories(slices);
    p.keep_slices_dir = slices;
    Status s = bakeAsset(dir + "/e.olf", p, nullptr);
    ASSERT_TRUE(s.ok()) << s.message;
    formats::AssetReader reader;
    ASSERT_TRUE(reader.openFile(dir + "/e.olf").ok());
    EXPECT_TRUE(reader.verify().ok());
    ASSERT_TRUE(reader.hasRaySlices());
    EXPECT_EQ(recutUnavailableReason(reader), "");
    formats::RaySliceSet set;
    ASSERT_TRUE(formats::readRaySliceSet(slices, &set).ok());
    ASSERT_EQ(set.views.size(), reader.keyViewCount());
    for (uint32_t v = 0; v < reader.keyViewCount(); ++v) {
        formats::RaySliceView rv;
        ASSERT_TRUE(reader.decodeRaySlices(v, &rv).ok());
        ASSERT_EQ(rv.depths.size(), set.views[v].slices.size());
        for (size_t k = 0; k < rv.depths.size(); ++k) {
            EXPECT_EQ(rv.depths[k], float(set.views[v].slices[k].depth));
            formats::ImageRGBA png, stored;
            ASSERT_TRUE(formats::readPngRGBA(slices + "/" + set.views[v].slices[k].file, &png).ok());
            raySliceImage(rv.rgba[k].data(), png.width, png.height, &stored);
            ASSERT_EQ(stored.rgba, png.rgba) << "view " << v << " slice " << k;
        }
    }
    // The metadata records the unclipped outer proxy.
    nlohmann::json meta = nlohmann::json::parse(reader.metadataJson());
    ASSERT_TRUE(meta.contains("editable"));
    EXPECT_EQ(meta["editable"]["format"], 1);
    EXPECT_GT(meta["editable"]["outer_proxy"]["triangles"].get<size_t>(), 0u);
    EXPECT_TRUE(meta["pack"]["editable"].get<bool>());
}

TEST(Recut, RecutGivesTheBytesOfBakeClip) {
    const Baked& b = baked();
    const std::string dir = test::makeTempDir("recut_eq");
    BakeParams p = smallBake(b.volume);
    p.proxy.clip = kPlanes;
    p.editable = true;
    ASSERT_TRUE(bakeAsset(dir + "/bake_editable_clip.olf", p, nullptr).ok());
    p.editable = false;
    ASSERT_TRUE(bakeAsset(dir + "/bake_clip.olf", p, nullptr).ok());

    const std::string recut = recutToFile(b.editable, kPlanes, true, dir + "/recut.olf");
    const std::string want = test::readFileBytes(dir + "/bake_editable_clip.olf");
    ASSERT_FALSE(want.empty());
    EXPECT_EQ(recut.size(), want.size());
    EXPECT_TRUE(recut == want) << "recut --clip P differs from bake --editable --clip P";
    const std::string stripped = recutToFile(b.editable, kPlanes, false, dir + "/recut_strip.olf");
    EXPECT_TRUE(stripped == test::readFileBytes(dir + "/bake_clip.olf"))
        << "recut --strip-slices --clip P differs from bake --clip P";
    // Without depth planes, as bake --no-depth --clip P.
    p.content_depth = false;
    p.editable = true;
    ASSERT_TRUE(bakeAsset(dir + "/bake_nodepth_clip.olf", p, nullptr).ok());
    {
        RecutParams rp;
        rp.clip = kPlanes;
        rp.content_depth = false;
        ASSERT_TRUE(recutAssetFile(b.editable, dir + "/recut_nodepth.olf", rp, nullptr).ok());
        EXPECT_TRUE(test::readFileBytes(dir + "/recut_nodepth.olf") ==
                    test::readFileBytes(dir + "/bake_nodepth_clip.olf"))
            << "recut --no-depth --clip P differs from bake --editable --no-depth --clip P";
        EXPECT_FALSE(test::readFileBytes(dir + "/recut_nodepth.olf") == want);
    }
    // Depth planes per 2x2 pixels (not the default): the recut keeps the asset's scale.
    p.content_depth = true;
    p.pack.depth_scale = 2;
    ASSERT_TRUE(bakeAsset(dir + "/bake_half_clip.olf", p, nullptr).ok());
    p.proxy.clip.clear();
    ASSERT_TRUE(bakeAsset(dir + "/bake_half.olf", p, nullptr).ok());
    {
        const std::string half = recutToFile(dir + "/bake_half.olf", kPlanes, true, dir + "/recut_half.olf");
        EXPECT_TRUE(half == test::readFileBytes(dir + "/bake_half_clip.olf"))
            << "recut --clip P of a --depth-scale 2 bake differs from bake --editable --depth-scale 2 --clip P";
        EXPECT_FALSE(half == want);
    }
    // Quantised key-view colour (bake --quantize): the recut keeps the asset's step.
    p.pack.depth_scale = 1;
    p.pack.colour_step = 8;
    p.proxy.clip = kPlanes;
    ASSERT_TRUE(bakeAsset(dir + "/bake_q8_clip.olf", p, nullptr).ok());
    p.proxy.clip.clear();
    ASSERT_TRUE(bakeAsset(dir + "/bake_q8.olf", p, nullptr).ok());
    {
        const std::string q8 = recutToFile(dir + "/bake_q8.olf", kPlanes, true, dir + "/recut_q8.olf");
        EXPECT_TRUE(q8 == test::readFileBytes(dir + "/bake_q8_clip.olf"))
            << "recut --clip P of a --quantize 8 bake differs from bake --editable --quantize 8 --clip P";
        EXPECT_LT(q8.size(), want.size()) << "the quantised key views take fewer bytes";
    }
    // The clipped editable asset can be re-cut again: back to no planes gives the unclipped bake.
    const std::string unclipped = recutToFile(dir + "/recut.olf", {}, true, dir + "/unclipped.olf");
    EXPECT_TRUE(unclipped == test::readFileBytes(b.editable)) << "recut of a clipped asset without planes";
}

TEST(Recut, NoPlanesGivesTheUnclippedEditableBake) {
    const Baked& b = baked();
    const std::string dir = test::makeTempDir("recut_none");
    const std::string again = recutToFile(b.editable, {}, true, dir + "/again.olf");
    EXPECT_TRUE(again == test::readFileBytes(b.editable));
    // From bytes to bytes (the viewer's path), display-only: the proxy and key views of a plain bake.
    const std::string bytes = test::readFileBytes(b.editable);
    RecutParams rp;
    rp.keep_ray_slices = false;
    std::vector<uint8_t> out;
    RecutReport rep;
    Status s = recutAssetBytes(reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size(), "mem.olf", rp, &out, &rep);
    ASSERT_TRUE(s.ok()) << s.message;
    EXPECT_EQ(rep.views, 6u);
    formats::AssetReader r;
    ASSERT_TRUE(r.openMemory(out.data(), out.size(), "out").ok());
    EXPECT_FALSE(r.hasRaySlices());
    formats::AssetReader e;
    ASSERT_TRUE(e.openFile(b.editable).ok());
    EXPECT_EQ(r.proxy().positions, e.proxy().positions);
    EXPECT_EQ(r.proxy().indices, e.proxy().indices);
    for (uint32_t v = 0; v < r.keyViewCount(); ++v) {
        formats::KeyViewImage x, y;
        ASSERT_TRUE(r.decodeKeyView(v, &x).ok());
        ASSERT_TRUE(e.decodeKeyView(v, &y).ok());
        EXPECT_EQ(x.rgba, y.rgba) << "view " << v;
    }
}

TEST(Recut, NonEditableAssetIsRefused) {
    const Baked& b = baked();
    const std::string dir = test::makeTempDir("recut_plain");
    BakeParams p = smallBake(b.volume);
    ASSERT_TRUE(bakeAsset(dir + "/plain.olf", p, nullptr).ok());
    RecutParams rp;
    rp.clip = kPlanes;
    Status s = recutAssetFile(dir + "/plain.olf", dir + "/out.olf", rp, nullptr);
    ASSERT_FALSE(s.ok());
    EXPECT_NE(s.message.find("plain.olf"), std::string::npos) << s.message;
    EXPECT_NE(s.message.find("not editable"), std::string::npos) << s.message;
    EXPECT_NE(s.message.find("--editable"), std::string::npos) << s.message;
    EXPECT_FALSE(std::filesystem::exists(dir + "/out.olf"));
    formats::AssetReader r;
    ASSERT_TRUE(r.openFile(dir + "/plain.olf").ok());
    EXPECT_NE(recutUnavailableReason(r), "");
}

TEST(Recut, DamagedOuterProxyAndBadPlanesAreRefused) {
    const Baked& b = baked();
    formats::AssetReader r;
    ASSERT_TRUE(r.openFile(b.editable).ok());
    formats::AssetData a;
    ASSERT_TRUE(r.decodeAll(&a).ok());
    nlohmann::json meta = nlohmann::json::parse(a.metadata_json);
    auto recutWith = [&](const nlohmann::json& m, const std::vector<std::array<double, 4>>& planes) {
        formats::AssetData d = a;
        d.metadata_json = m.dump(2);
        std::vector<uint8_t> bytes, out;
        EXPECT_TRUE(formats::encodeAsset(d, &bytes, 1).ok());
        RecutParams rp;
        rp.clip = planes;
        return recutAssetBytes(bytes.data(), bytes.size(), "damaged.olf", rp, &out, nullptr);
    };
    nlohmann::json m = meta;
    m["editable"]["outer_proxy"]["data"] = "!!!!";
    Status s = recutWith(m, {});
    ASSERT_FALSE(s.ok());
    EXPECT_NE(s.message.find("damaged.olf"), std::string::npos) << s.message;
    EXPECT_NE(s.message.find("editable.outer_proxy"), std::string::npos) << s.message;
    m = meta;
    m["editable"]["outer_proxy"]["vertices"] = uint64_t(1) << 40;
    s = recutWith(m, {});
    ASSERT_FALSE(s.ok());
    EXPECT_NE(s.message.find("exceeds limit"), std::string::npos) << s.message;
    m = meta;
    m["editable"]["format"] = 2;
    EXPECT_FALSE(recutWith(m, {}).ok());
    s = recutWith(meta, {{1, 0, 0, -100}});
    ASSERT_FALSE(s.ok());
    EXPECT_NE(s.message.find("removes the whole proxy"), std::string::npos) << s.message;
    s = recutWith(meta, {{0, 0, 0, 1}});
    ASSERT_FALSE(s.ok());
    EXPECT_NE(s.message.find("non-zero"), std::string::npos) << s.message;
}

TEST(Recut, CancelStopsAndWritesNothing) {
    const Baked& b = baked();
    const std::string dir = test::makeTempDir("recut_cancel");
    std::atomic<bool> cancel{false};
    RecutParams rp;
    rp.clip = kPlanes;
    rp.cancel = &cancel;
    rp.threads = 1;
    int calls = 0;
    rp.progress = [&](const char* stage, uint64_t d, uint64_t) {
        ++calls;
        if (std::string(stage) == "keyviews" && d >= 2) cancel = true;
    };
    Status s = recutAssetFile(b.editable, dir + "/out.olf", rp, nullptr);
    ASSERT_FALSE(s.ok());
    EXPECT_NE(s.message.find("cancelled"), std::string::npos) << s.message;
    EXPECT_GT(calls, 0);
    EXPECT_FALSE(std::filesystem::exists(dir + "/out.olf"));
}

// An editable bake with depth_from_views: recut refines the recomposed key views as the bake did, so
// that recut --clip P gives the bytes of bake --editable --depth-from-views --clip P (and, stripped,
// of the bake without --editable); the report counts the texels moved; recut --no-depth gives the
// bake without depth planes (nothing to refine, and its metadata does not claim the pass); a cancel
// during the pass writes nothing.
TEST(Recut, RecutRefinesTheDepthPlanesAsTheBakeDid) {
    const Baked& b = baked();
    const std::string dir = test::makeTempDir("recut_depth_from_views");
    BakeParams p = smallBake(b.volume);
    p.editable = true;
    p.depth_from_views = true;
    BakeReport unclipped_report;
    ASSERT_TRUE(bakeAsset(dir + "/dfv.olf", p, &unclipped_report).ok());
    ASSERT_GT(unclipped_report.depth_texels_moved, 0u) << "the pass has something to do here";
    p.proxy.clip = kPlanes;
    BakeReport clipped_report;
    ASSERT_TRUE(bakeAsset(dir + "/dfv_clip.olf", p, &clipped_report).ok());
    p.editable = false;
    ASSERT_TRUE(bakeAsset(dir + "/dfv_clip_plain.olf", p, nullptr).ok());
    p.editable = true;
    p.depth_from_views = false;
    ASSERT_TRUE(bakeAsset(dir + "/clip.olf", p, nullptr).ok());

    RecutParams rp;
    rp.clip = kPlanes;
    rp.threads = 2;
    RecutReport rep;
    ASSERT_TRUE(recutAssetFile(dir + "/dfv.olf", dir + "/recut.olf", rp, &rep).ok());
    const std::string want = test::readFileBytes(dir + "/dfv_clip.olf");
    EXPECT_TRUE(test::readFileBytes(dir + "/recut.olf") == want)
        << "recut --clip P differs from bake --editable --depth-from-views --clip P";
    EXPECT_FALSE(want == test::readFileBytes(dir + "/clip.olf")) << "the pass changes the clipped bake";
    EXPECT_EQ(rep.depth_texels_moved, clipped_report.depth_texels_moved);
    EXPECT_GT(rep.seconds_depth, 0.0);
    std::vector<uint8_t> bytes;
    const std::string editable = test::readFileBytes(dir + "/dfv.olf");
    ASSERT_TRUE(recutAssetBytes(reinterpret_cast<const uint8_t*>(editable.data()), editable.size(), "dfv.olf", rp,
                                &bytes, nullptr)
                    .ok());
    EXPECT_TRUE(std::string(bytes.begin(), bytes.end()) == want) << "recutAssetBytes";
    EXPECT_TRUE(recutToFile(dir + "/dfv.olf", kPlanes, false, dir + "/strip.olf") ==
                test::readFileBytes(dir + "/dfv_clip_plain.olf"))
        << "recut --strip-slices --clip P differs from bake --depth-from-views --clip P";
    // The unclipped bake is a fixed point: no planes give it back.
    EXPECT_TRUE(recutToFile(dir + "/recut.olf", {}, true, dir + "/back.olf") == editable);

    // --no-depth: as bake --editable --no-depth --clip P.
    p.content_depth = false;
    ASSERT_TRUE(bakeAsset(dir + "/nodepth_clip.olf", p, nullptr).ok());
    rp.content_depth = false;
    ASSERT_TRUE(recutAssetFile(dir + "/dfv.olf", dir + "/recut_nodepth.olf", rp, &rep).ok());
    EXPECT_TRUE(test::readFileBytes(dir + "/recut_nodepth.olf") == test::readFileBytes(dir + "/nodepth_clip.olf"));
    EXPECT_EQ(rep.depth_texels_moved, 0u);

    // A cancel in the depth pass.
    std::atomic<bool> cancel{false};
    rp.content_depth = true;
    rp.cancel = &cancel;
    rp.threads = 1;
    bool saw_depth = false;
    rp.progress = [&](const char* stage, uint64_t, uint64_t) {
        if (std::string(stage) == "depth") saw_depth = true, cancel = true;
    };
    Status s = recutAssetFile(dir + "/dfv.olf", dir + "/cancelled.olf", rp, nullptr);
    EXPECT_TRUE(saw_depth);
    ASSERT_FALSE(s.ok());
    EXPECT_NE(s.message.find("cancelled"), std::string::npos) << s.message;
    EXPECT_FALSE(std::filesystem::exists(dir + "/cancelled.olf"));
}
