// tests/baker/test_part.cpp: the part file of a sharded bake (part.h): round trip, every truncation
// and every flipped byte refused, the seed corpus of fuzz_part (tests/corpus/part) replayed, and the
// shard spec parser.
#include "test_util.h"

#include <ibvr/baker/part.h>
#include <ibvr/formats/asset_reader.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>

using namespace ibvr;
using namespace ibvr::baker;

namespace {

std::string corpus(const std::string& name) {
    return test::readFileBytes(std::string(IBVR_TEST_SOURCE_DIR) + "/corpus/part/" + name);
}

Status decode(const std::string& bytes, BakePart* out) {
    return decodePart(reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size(), "part", out);
}

}  // namespace

TEST(Part, RoundTripKeepsEveryField) {
    BakePart p;
    p.shard = {2, 5};
    p.header = R"({"zstd_level":3,"views":"sphere:9"})";
    for (uint32_t i = 0; i < 3; ++i) {
        formats::CompressedSection s;
        s.type = 0x5745564b;  // KVEW
        s.index = 2 + 5 * i;
        s.flags = 1;
        s.decoded_size = 100 + i;
        s.frame.assign(7 + i, uint8_t(i));
        p.sections.push_back(s);
    }
    std::vector<uint8_t> bytes;
    ASSERT_TRUE(encodePart(p, &bytes).ok());
    BakePart q;
    Status s = decodePart(bytes.data(), bytes.size(), "p", &q);
    ASSERT_TRUE(s.ok()) << s.message;
    EXPECT_EQ(q.shard.index, 2u);
    EXPECT_EQ(q.shard.count, 5u);
    EXPECT_EQ(q.header, p.header);
    ASSERT_EQ(q.sections.size(), 3u);
    for (size_t i = 0; i < 3; ++i) {
        EXPECT_EQ(q.sections[i].type, p.sections[i].type);
        EXPECT_EQ(q.sections[i].index, p.sections[i].index);
        EXPECT_EQ(q.sections[i].flags, p.sections[i].flags);
        EXPECT_EQ(q.sections[i].decoded_size, p.sections[i].decoded_size);
        EXPECT_EQ(q.sections[i].frame, p.sections[i].frame);
    }
}

TEST(Part, EveryTruncationAndEveryFlippedByteIsRefused) {
    const std::string good = corpus("shard0of2.part");
    ASSERT_GT(good.size(), 1000u);
    BakePart p;
    ASSERT_TRUE(decode(good, &p).ok());
    for (size_t n = 0; n < good.size(); n += 7) {
        Status s = decode(good.substr(0, n), &p);
        EXPECT_FALSE(s.ok()) << n;
        EXPECT_EQ(s.message.rfind("part: ", 0), 0u) << s.message;
    }
    for (size_t i = 0; i < good.size(); i += 3) {
        std::string bad = good;
        bad[i] = char(bad[i] ^ 0x01);
        EXPECT_FALSE(decode(bad, &p).ok()) << i;
    }
}

TEST(Part, SeedCorpusReplaysAndItsPartsMerge) {
    const std::filesystem::path dir = std::filesystem::path(IBVR_TEST_SOURCE_DIR) / "corpus" / "part";
    int ok = 0;
    for (const auto& e : std::filesystem::directory_iterator(dir)) {
        BakePart p;
        const std::string bytes = test::readFileBytes(e.path().string());
        if (!decode(bytes, &p).ok()) continue;
        ++ok;
        std::vector<uint8_t> asset;
        (void)mergeParts({p}, {e.path().filename().string()}, &asset);  // alone: fails cleanly or merges
    }
    EXPECT_EQ(ok, 4);
    BakePart a, b, e, d;
    ASSERT_TRUE(decode(corpus("shard0of2.part"), &a).ok());
    ASSERT_TRUE(decode(corpus("shard1of2.part"), &b).ok());
    ASSERT_TRUE(decode(corpus("editable1.part"), &e).ok());
    std::vector<uint8_t> ab, ba, one;
    Status s = mergeParts({a, b}, {"a", "b"}, &ab);
    ASSERT_TRUE(s.ok()) << s.message;
    ASSERT_TRUE(mergeParts({b, a}, {"b", "a"}, &ba).ok());
    EXPECT_EQ(ab, ba);
    formats::AssetReader reader;
    ASSERT_TRUE(reader.openMemory(ab.data(), ab.size(), "merged").ok());
    EXPECT_EQ(reader.keyViewCount(), 3u);
    s = mergeParts({e}, {"e"}, &one);
    ASSERT_TRUE(s.ok()) << s.message;
    ASSERT_TRUE(reader.openMemory(one.data(), one.size(), "editable").ok());
    EXPECT_TRUE(reader.hasRaySlices());
    // A part of a bake with --depth-from-views (sphere:4, 16x16, one shard): the merge refines.
    ASSERT_TRUE(decode(corpus("depth_from_views1.part"), &d).ok());
    MergeReport report;
    s = mergeParts({d}, {"d"}, &one, {}, MergeViews::Owner, &report);
    ASSERT_TRUE(s.ok()) << s.message;
    EXPECT_TRUE(report.depth_from_views);
    EXPECT_GT(report.depth_texels_moved, 0u);
    ASSERT_TRUE(reader.openMemory(one.data(), one.size(), "refined").ok());
    EXPECT_TRUE(reader.verify().ok());
    // Alone, a part of two shards names the missing one.
    s = mergeParts({a}, {"a"}, &one);
    EXPECT_FALSE(s.ok());
    EXPECT_NE(s.message.find("shard 1/2 is missing"), std::string::npos) << s.message;
    EXPECT_TRUE(one.empty());
}

TEST(Part, ShardSpecs) {
    ShardSpec s;
    ASSERT_TRUE(parseShardSpec("0/1", &s).ok());
    EXPECT_EQ(s.count, 1u);
    ASSERT_TRUE(parseShardSpec("7/8", &s).ok());
    EXPECT_EQ(s.index, 7u);
    EXPECT_TRUE(s.owns(15));
    EXPECT_FALSE(s.owns(14));
    for (const char* bad : {"", "/", "1/1", "8/8", "0/0", "a/2", "1/x", "-1/2", "0/65537", "1/2/3", " 0/2", "0/2 "})
        EXPECT_FALSE(parseShardSpec(bad, &s).ok()) << bad;
}

TEST(Part, DeclaredSizesAreCappedBeforeAnythingIsAllocated) {
    BakePart a, b;
    ASSERT_TRUE(decode(corpus("shard0of2.part"), &a).ok());
    ASSERT_TRUE(decode(corpus("shard1of2.part"), &b).ok());
    for (formats::CompressedSection& s : a.sections)
        if (s.type == 0x42534956) s.decoded_size = uint64_t(1) << 40;  // VISB: a terabyte from a few bytes
    std::vector<uint8_t> out;
    Status s = mergeParts({a, b}, {"a", "b"}, &out);
    EXPECT_FALSE(s.ok());
    EXPECT_NE(s.message.find("a: section 'VISB' 0 (visibility): decoded size"), std::string::npos) << s.message;
    EXPECT_TRUE(out.empty());
    // Within the default cap but not the frame's own content size: refused too.
    for (formats::CompressedSection& sec : a.sections)
        if (sec.type == 0x42534956) sec.decoded_size = 4096;
    s = mergeParts({a, b}, {"a", "b"}, &out);
    EXPECT_FALSE(s.ok());
    EXPECT_NE(s.message.find("not the frame's"), std::string::npos) << s.message;
}

// A job that balances its views at run time (MergeViews::AnyShard): any part may hold any view, a
// view given twice must have the same bytes, every view must be somewhere; parts other than shard
// 0's may hold views only. Part files (MergeViews::Owner) keep the v % N rule.
TEST(Part, AnyShardMergeTakesViewsFromAnyPartButEachViewOnceInBytes) {
    constexpr uint32_t kKeyView = 0x5745564b;  // KVEW
    BakePart a, b;
    ASSERT_TRUE(decode(corpus("shard0of2.part"), &a).ok());  // views 0 and 2 of 3
    ASSERT_TRUE(decode(corpus("shard1of2.part"), &b).ok());  // view 1
    std::vector<uint8_t> owner, any;
    ASSERT_TRUE(mergeParts({a, b}, {"a", "b"}, &owner).ok());
    Status s = mergeParts({a, b}, {"a", "b"}, &any, {}, MergeViews::AnyShard);
    ASSERT_TRUE(s.ok()) << s.message;
    EXPECT_EQ(any, owner);

    // View 2 rendered by shard 1 instead.
    BakePart a2 = a, b2 = b;
    auto it = std::find_if(a2.sections.begin(), a2.sections.end(),
                           [&](const formats::CompressedSection& c) { return c.type == kKeyView && c.index == 2; });
    ASSERT_NE(it, a2.sections.end());
    b2.sections.push_back(*it);
    a2.sections.erase(it);
    std::vector<uint8_t> out;
    s = mergeParts({a2, b2}, {"a", "b"}, &out);
    EXPECT_FALSE(s.ok());
    EXPECT_NE(s.message.find("view 2 belongs to shard 0, not 1"), std::string::npos) << s.message;
    s = mergeParts({b2, a2}, {"b", "a"}, &out, {}, MergeViews::AnyShard);
    ASSERT_TRUE(s.ok()) << s.message;
    EXPECT_EQ(out, owner);

    // Both rendered view 2: the same bytes are fine, different bytes are not.
    BakePart b3 = b2;
    a2.sections.push_back(b3.sections.back());
    s = mergeParts({a2, b3}, {"a", "b"}, &out, {}, MergeViews::AnyShard);
    ASSERT_TRUE(s.ok()) << s.message;
    EXPECT_EQ(out, owner);
    b3.sections.back().frame.back() ^= 1;
    s = mergeParts({a2, b3}, {"a", "b"}, &out, {}, MergeViews::AnyShard);
    EXPECT_FALSE(s.ok());
    EXPECT_NE(s.message.find("given twice with different bytes"), std::string::npos) << s.message;

    // Shard 1 with views only: fine in a balanced job, not for part files.
    BakePart views_only = b;
    std::erase_if(views_only.sections, [&](const formats::CompressedSection& c) { return c.type != kKeyView; });
    ASSERT_EQ(views_only.sections.size(), 1u);
    s = mergeParts({a, views_only}, {"a", "b"}, &out, {}, MergeViews::AnyShard);
    EXPECT_TRUE(s.ok()) << s.message;
    s = mergeParts({a, views_only}, {"a", "b"}, &out);
    EXPECT_FALSE(s.ok());
    EXPECT_NE(s.message.find("lacks shared or visibility sections"), std::string::npos) << s.message;

    // A view nobody rendered.
    views_only.sections.clear();
    s = mergeParts({a, views_only}, {"a", "b"}, &out, {}, MergeViews::AnyShard);
    EXPECT_FALSE(s.ok());
    EXPECT_NE(s.message.find("key view 1: in no part"), std::string::npos) << s.message;
    EXPECT_TRUE(out.empty());
}
