// tests/formats/test_corpus_replay.cpp: replays each formats fuzz target's seed corpus (and any
// crash reproducer added there) through the same entry function the libFuzzer binary runs
// (ibvr/formats/testing/fuzz_entry.h), so the corpus guards against regressions in every build, without clang.
#include <ibvr/formats/asset_reader.h>
#include <ibvr/formats/testing/fuzz_entry.h>
#include "test_util.h"

#include <gtest/gtest.h>

#include <filesystem>

namespace fs = std::filesystem;

namespace {

size_t replay(const std::string& dir, void (*entry)(const uint8_t*, size_t)) {
    size_t n = 0;
    for (const auto& e : fs::recursive_directory_iterator(std::string(IBVR_TEST_SOURCE_DIR) + "/corpus/" + dir)) {
        if (!e.is_regular_file()) continue;
        const std::string bytes = ibvr::test::readFileBytes(e.path().string());
        SCOPED_TRACE(e.path().string());
        entry(reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size());
        // Every prefix too: the corpus is small, and truncation is the commonest damage.
        for (size_t len = 0; len < bytes.size(); len += 1 + bytes.size() / 64)
            entry(reinterpret_cast<const uint8_t*>(bytes.data()), len);
        ++n;
    }
    return n;
}

}  // namespace

TEST(CorpusReplay, Asset) { EXPECT_GE(replay("asset", ibvr::formats::fuzz::fuzzAsset), 3u); }
TEST(CorpusReplay, ViewsJson) { EXPECT_GE(replay("rayslices/views_json", ibvr::formats::fuzz::fuzzViewsJson), 3u); }
TEST(CorpusReplay, Png) { EXPECT_GE(replay("rayslices/png", ibvr::formats::fuzz::fuzzPng), 3u); }
TEST(CorpusReplay, DepthPng) { EXPECT_GE(replay("depth_png", ibvr::formats::fuzz::fuzzDepthPng), 2u); }
TEST(CorpusReplay, AssetMetadata) { EXPECT_GE(replay("metadata", ibvr::formats::fuzz::fuzzAssetMetadata), 2u); }
TEST(CorpusReplay, ProgressRecord) { EXPECT_GE(replay("progress", ibvr::formats::fuzz::fuzzProgressRecord), 2u); }

TEST(CorpusReplay, SideFileSeedsAreMeaningful) {
    const std::string dir = std::string(IBVR_TEST_SOURCE_DIR) + "/corpus/";
    ibvr::formats::EditableProxy e;
    EXPECT_TRUE(ibvr::formats::parseEditableMetadata(ibvr::test::readFileBytes(dir + "metadata/editable_sphere.json"),
                                                     "seed", &e)
                    .ok());
    EXPECT_FALSE(e.triangles.empty());
    ibvr::formats::ViewBox box;
    EXPECT_TRUE(ibvr::formats::findVolumeBox(ibvr::test::readFileBytes(dir + "metadata/plain_volume.json"), &box));
    ibvr::formats::ProgressRecord r;
    EXPECT_TRUE(ibvr::formats::parseProgressRecord(ibvr::test::readFileBytes(dir + "progress/slices_view_0000.json"),
                                                   "seed", &r)
                    .ok());
    const std::string d = ibvr::test::readFileBytes(dir + "depth_png/depth_4x3_8bit.bin");
    std::vector<float> depth;
    EXPECT_TRUE(ibvr::formats::decodeDepthPng(reinterpret_cast<const uint8_t*>(d.data()) + 2, d.size() - 2, "seed", 4,
                                              3, &depth)
                    .ok());
}

TEST(CorpusReplay, SeedsAreMeaningful) {
    // The seeds must reach the deep paths: the golden asset and a views.json must be accepted.
    ibvr::formats::AssetReader r;
    const std::string golden =
        ibvr::test::readFileBytes(std::string(IBVR_TEST_SOURCE_DIR) + "/corpus/asset/golden_tiny.olf");
    ASSERT_TRUE(r.openMemory(reinterpret_cast<const uint8_t*>(golden.data()), golden.size(), "golden").ok());
    EXPECT_TRUE(r.verify().ok());
    ibvr::formats::RaySliceSet set;
    EXPECT_TRUE(ibvr::formats::parseRaySliceSetJson(
                    ibvr::test::readFileBytes(std::string(IBVR_TEST_SOURCE_DIR) +
                                              "/corpus/rayslices/views_json/rayslices_views.json"),
                    "seed", &set)
                    .ok());
    // And the optional parts: depth planes beside the key views, front slices (in the asset and views.json).
    ibvr::formats::AssetReader d;
    const std::string depth =
        ibvr::test::readFileBytes(std::string(IBVR_TEST_SOURCE_DIR) + "/corpus/asset/depth_planes_front_slices.olf");
    ASSERT_TRUE(d.openMemory(reinterpret_cast<const uint8_t*>(depth.data()), depth.size(), "depth").ok());
    EXPECT_TRUE(d.verify().ok());
    ibvr::formats::KeyViewImage k;
    ASSERT_TRUE(d.decodeKeyView(0, &k).ok());
    EXPECT_FALSE(k.depth.empty());
    ibvr::formats::RaySliceView rs;
    ASSERT_TRUE(d.decodeRaySlices(0, &rs).ok());
    EXPECT_FALSE(rs.front_rgba.empty());
    // A depth plane with one code per 2x2 block (KVEW flags bit 1).
    ibvr::formats::AssetReader h;
    const std::string half =
        ibvr::test::readFileBytes(std::string(IBVR_TEST_SOURCE_DIR) + "/corpus/asset/depth_half.olf");
    ASSERT_TRUE(h.openMemory(reinterpret_cast<const uint8_t*>(half.data()), half.size(), "half").ok());
    EXPECT_TRUE(h.verify().ok());
    ASSERT_TRUE(h.decodeKeyView(0, &k).ok());
    EXPECT_FALSE(k.depth.empty());
    EXPECT_EQ(k.depth_scale, 2u);
    EXPECT_TRUE(ibvr::formats::parseRaySliceSetJson(
                    ibvr::test::readFileBytes(std::string(IBVR_TEST_SOURCE_DIR) +
                                              "/corpus/rayslices/views_json/rayslices_fronts.json"),
                    "seed", &set)
                    .ok());
    EXPECT_FALSE(set.views[0].slices[0].front.empty());
    EXPECT_FALSE(set.views[0].content_depth.empty());
}
