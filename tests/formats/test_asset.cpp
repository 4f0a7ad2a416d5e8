// tests/formats/test_asset.cpp: the .olf reader and writer against formats/SPEC.md: round trips,
// golden bytes, corruption of every kind (truncation, any changed byte, trailing bytes), versions,
// hostile sizes and counts that pass every checksum, unknown sections, lazy per-view decoding.
#include "asset_test_util.h"
#include "test_util.h"

#include <ibvr/formats/testing/golden_asset.h>

#include <ibvr/formats/asset.h>
#include <ibvr/formats/asset_reader.h>
#include <ibvr/formats/asset_writer.h>
#include <ibvr/formats/file_write.h>

#include <gtest/gtest.h>

#include <zstd.h>
#include <limits>

#include <algorithm>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>

namespace fs = std::filesystem;
using namespace ibvr::formats;
using namespace ibvr::formats::layout;
using ibvr::test::assemble;
using ibvr::test::explode;
using ibvr::test::findSection;
using ibvr::test::openBytes;
using ibvr::test::RawSection;
using ibvr::test::resealHeader;

namespace {

std::vector<uint8_t> goldenBytes() {
    std::vector<uint8_t> b;
    Status s = encodeAsset(golden::tinyAsset(), &b);
    EXPECT_TRUE(s.ok()) << s.message;
    return b;
}

std::vector<uint8_t> committedGolden() {
    std::string s = ibvr::test::readFileBytes(std::string(IBVR_SOURCE_DIR) + "/formats/golden/tiny.olf");
    return std::vector<uint8_t>(s.begin(), s.end());
}

// The same bytes as a file (x.olf in a temporary directory made once).
std::string asFile(const std::vector<uint8_t>& bytes) {
    static const std::string dir = ibvr::test::makeTempDir("asset_file_source");
    const std::string path = dir + "/x.olf";
    ibvr::test::writeFileBytes(path, std::string(bytes.begin(), bytes.end()));
    return path;
}

// Opens, then verifies; the first failure's message, or "" when both succeed. Both sources are
// tried, memory (the whole asset at hand) and file (frames read when decoded), and must fail
// alike: the same message, the file's path in place of the name.
std::string openAndVerify(const std::vector<uint8_t>& bytes, const AssetLimits& limits = {}) {
    AssetReader r;
    Status s = openBytes(bytes, &r, limits);
    if (s.ok()) s = r.verify();
    const std::string path = asFile(bytes);
    AssetReader f;
    Status fs = f.openFile(path, limits);
    if (fs.ok()) fs = f.verify();
    std::string file_message = fs.message;
    if (file_message.rfind(path, 0) == 0) file_message = "x.olf" + file_message.substr(path.size());
    EXPECT_EQ(s.ok(), fs.ok());
    EXPECT_EQ(s.message, file_message);
    return s.ok() ? std::string() : s.message;
}

uint8_t* entryField(std::vector<uint8_t>* f, size_t entry, size_t field) {
    return f->data() + kHeaderSize + entry * kEntrySize + field;
}

// Index of the first table entry of `type`.
size_t entryOf(const std::vector<uint8_t>& f, uint32_t type, uint32_t index = 0) {
    const uint32_t count = loadU32(f.data() + kHdrSectionCount);
    for (size_t i = 0; i < count; ++i) {
        const uint8_t* e = f.data() + kHeaderSize + i * kEntrySize;
        if (loadU32(e + kEntType) == type && loadU32(e + kEntIndex) == index) return i;
    }
    ADD_FAILURE() << "no entry";
    return 0;
}

}  // namespace

// ---- Round trips and golden bytes ---------------------------------------------------------------

TEST(Asset, RoundTripPreservesEveryField) {
    const AssetData in = golden::tinyAsset();
    std::vector<uint8_t> bytes = goldenBytes();
    AssetReader r;
    Status s = openBytes(bytes, &r);
    ASSERT_TRUE(s.ok()) << s.message;
    EXPECT_EQ(r.majorVersion(), 1u);
    EXPECT_EQ(r.minorVersion(), 0u);
    EXPECT_EQ(r.fileSize(), bytes.size());
    EXPECT_EQ(r.keyViewCount(), 2u);
    EXPECT_TRUE(r.hasRaySlices());
    ASSERT_TRUE(r.verify().ok());
    AssetData out;
    ASSERT_TRUE(r.decodeAll(&out).ok());
    ibvr::test::expectEqual(in, out);
}

TEST(Asset, RoundTripWithoutRaySlicesAndEmptyCrop) {
    AssetData in = golden::tinyAsset();
    in.ray_slices.clear();
    in.key_views[1].crop_w = 0;  // a view that sees nothing stores no pixels
    in.key_views[1].crop_h = 0;
    in.key_views[1].rgba.clear();
    std::vector<uint8_t> bytes;
    ASSERT_TRUE(encodeAsset(in, &bytes, 3).ok());
    AssetReader r;
    ASSERT_TRUE(openBytes(bytes, &r).ok());
    EXPECT_FALSE(r.hasRaySlices());
    ASSERT_TRUE(r.verify().ok());
    AssetData out;
    ASSERT_TRUE(r.decodeAll(&out).ok());
    ibvr::test::expectEqual(in, out);
    RaySliceView none;
    Status s = r.decodeRaySlices(0, &none);
    EXPECT_FALSE(s.ok());
    EXPECT_NE(s.message.find("no ray slices"), std::string::npos) << s.message;
}

TEST(Asset, KeyViewDepthAndFrontSlicesRoundTrip) {
    AssetData in = golden::tinyAsset();
    KeyViewImage& k = in.key_views[0];
    const size_t n = size_t(k.crop_w) * k.crop_h;
    ASSERT_GT(n, 2u);
    k.depth.assign(n, 0.0f);
    for (size_t i = 1; i < n; ++i) k.depth[i] = 100.0f + 3.5f * float(i % 7) + (i == n - 1 ? 250.0f : 0.0f);
    for (RaySliceView& r : in.ray_slices) r.front_rgba = r.rgba;  // any bytes: the format keeps them
    std::vector<uint8_t> bytes;
    ASSERT_TRUE(encodeAsset(in, &bytes, 3).ok());
    AssetReader r;
    ASSERT_TRUE(openBytes(bytes, &r).ok());
    ASSERT_TRUE(r.verify().ok());
    KeyViewImage out;
    ASSERT_TRUE(r.decodeKeyView(0, &out).ok());
    ASSERT_EQ(out.depth.size(), n);
    // 8 bits over [near, far]: exact at both ends, within (far - near) / 508 elsewhere; 0 stays none.
    const float near = 100.0f, far = 100.0f + 3.5f * 6 + 250.0f;
    EXPECT_EQ(out.depth[0], 0.0f);
    for (size_t i = 1; i < n; ++i) EXPECT_NEAR(out.depth[i], k.depth[i], (far - near) / 508.0f * 1.01f) << i;
    KeyViewImage other;
    ASSERT_TRUE(r.decodeKeyView(1, &other).ok());
    EXPECT_TRUE(other.depth.empty());  // a view without depth next to one with
    RaySliceView rs;
    ASSERT_TRUE(r.decodeRaySlices(0, &rs).ok());
    EXPECT_EQ(rs.front_rgba, in.ray_slices[0].rgba);
    // Negative or non-finite depths are refused by the writer.
    k.depth[1] = -1.0f;
    EXPECT_FALSE(encodeAsset(in, &bytes, 3).ok());
    k.depth[1] = std::numeric_limits<float>::quiet_NaN();
    EXPECT_FALSE(encodeAsset(in, &bytes, 3).ok());
}

// Depth planes with one code per 2x2 block (SPEC §6.6 flags bit 1): each block keeps the depth of
// its most opaque pixel that has one; every pixel of the block with alpha > 0 gets it back.
TEST(Asset, HalfResolutionDepthPlaneRoundTrips) {
    AssetData in = golden::tinyAsset();
    KeyViewImage& k = in.key_views[0];
    k.crop_x = k.crop_y = 0;
    k.crop_w = std::min(k.width, 5u);  // odd: the last block column is one pixel wide
    k.crop_h = std::min(k.height, 3u);
    ASSERT_EQ(k.crop_w, 5u);
    ASSERT_EQ(k.crop_h, 3u);
    const size_t n = 15;
    k.rgba.assign(n * 4, 0);
    k.depth.assign(n, 0.0f);
    for (size_t i = 0; i < n; ++i) {
        k.rgba[i * 4 + 3] = uint8_t(10 + 16 * ((i * 7) % 15));  // distinct alphas
        k.depth[i] = 100.0f + float(i);
    }
    k.rgba[1 * 4 + 3] = 0;  // block (0,0): pixels 0, 1, 5, 6; pixel 1 transparent
    k.depth[6] = 0.0f;      // pixel 6 has no depth although it is the most opaque of the block
    k.depth_scale = 2;
    std::vector<uint8_t> half_bytes, full_bytes;
    ASSERT_TRUE(encodeAsset(in, &half_bytes, 3).ok());
    AssetReader r;
    ASSERT_TRUE(openBytes(half_bytes, &r).ok());
    ASSERT_TRUE(r.verify().ok());
    KeyViewImage out;
    ASSERT_TRUE(r.decodeKeyView(0, &out).ok());
    EXPECT_EQ(out.depth_scale, 2u);
    EXPECT_EQ(out.rgba, k.rgba);
    ASSERT_EQ(out.depth.size(), n);
    // Expected, from the rule: per block the most opaque pixel with depth > 0.
    float lo = 1e30f, hi = 0;
    std::vector<float> expect(n, 0.0f);
    for (uint32_t by = 0; by < 2; ++by)
        for (uint32_t bx = 0; bx < 3; ++bx) {
            int best = -1;
            float z = 0;
            for (uint32_t y = 2 * by; y < std::min(2 * by + 2, 3u); ++y)
                for (uint32_t x = 2 * bx; x < std::min(2 * bx + 2, 5u); ++x) {
                    const size_t i = y * 5 + x;
                    if (k.depth[i] > 0 && k.rgba[i * 4 + 3] > best) best = k.rgba[i * 4 + 3], z = k.depth[i];
                }
            lo = std::min(lo, z);
            hi = std::max(hi, z);
            for (uint32_t y = 2 * by; y < std::min(2 * by + 2, 3u); ++y)
                for (uint32_t x = 2 * bx; x < std::min(2 * bx + 2, 5u); ++x)
                    expect[y * 5 + x] = k.rgba[(y * 5 + x) * 4 + 3] ? z : 0.0f;
        }
    EXPECT_EQ(out.depth[1], 0.0f);  // transparent: none
    EXPECT_GT(out.depth[6], 0.0f);  // no depth of its own, but alpha > 0: the block's
    EXPECT_NE(expect[0], k.depth[6]);
    for (size_t i = 0; i < n; ++i) EXPECT_NEAR(out.depth[i], expect[i], (hi - lo) / 508.0f * 1.01f) << i;
    // A third of the plane's bytes (6 codes instead of 15), and flag bit 1 alone is refused.
    k.depth_scale = 1;
    ASSERT_TRUE(encodeAsset(in, &full_bytes, 3).ok());
    AssetReader rf;
    ASSERT_TRUE(openBytes(full_bytes, &rf).ok());
    KeyViewImage full;
    ASSERT_TRUE(rf.decodeKeyView(0, &full).ok());
    EXPECT_EQ(full.depth_scale, 1u);
    auto sections = ibvr::test::explode(half_bytes);
    ibvr::test::RawSection* kv = ibvr::test::findSection(&sections, 0x5745564Bu, 0);
    ASSERT_NE(kv, nullptr);
    EXPECT_EQ(kv->raw.size(), 32 + 3 * (1 + 4 * 5) + 8 + 6u);
    kv->raw[28] = 0x02;
    const std::vector<uint8_t> bad = ibvr::test::assemble(sections);
    AssetReader rb;
    ASSERT_TRUE(openBytes(bad, &rb).ok());
    const Status s = rb.decodeKeyView(0, &out);
    EXPECT_FALSE(s.ok());
    EXPECT_NE(s.message.find("without bit 0"), std::string::npos) << s.message;
    k.depth_scale = 3;
    EXPECT_FALSE(encodeAsset(in, &full_bytes, 3).ok());
}

// colour_step: each premultiplied channel rounded to a multiple of the step, alpha first and the
// colours clamped to it, so the premultiplied invariant holds; the reader sees ordinary RGBA8.
TEST(Asset, QuantisedKeyViewColourRoundTrips) {
    // quantiseColour's closed form on a few pixels (step 8): 0 stays 0, halves round up, 255 is
    // the ceiling, and a colour rounded above the rounded alpha is clamped to it.
    uint8_t px[] = {0, 0, 0, 0, 3, 4, 5, 12, 250, 251, 252, 255, 100, 100, 100, 99, 9, 0, 0, 3};
    quantiseColour(px, 5, 8);
    const uint8_t want[] = {0, 0, 0, 0, 0, 8, 8, 16, 248, 248, 255, 255, 96, 96, 96, 96, 0, 0, 0, 0};
    for (size_t i = 0; i < sizeof px; ++i) EXPECT_EQ(int(px[i]), int(want[i])) << i;

    AssetData in = golden::tinyAsset();
    KeyViewImage& k = in.key_views[0];
    const size_t n = size_t(k.crop_w) * k.crop_h;
    ASSERT_GT(n, 4u);
    for (size_t i = 0; i < n; ++i) {
        const uint8_t a = uint8_t((i * 37) % 256);
        k.rgba[i * 4 + 3] = a;
        for (int c = 0; c < 3; ++c) k.rgba[i * 4 + c] = uint8_t(std::min<size_t>(a, (i * 13 + c * 71) % 256));
    }
    std::vector<uint8_t> lossless, lossy;
    ASSERT_TRUE(encodeAsset(in, &lossless, 3).ok());
    k.colour_step = 12;
    ASSERT_TRUE(encodeAsset(in, &lossy, 3).ok());
    AssetReader r;
    ASSERT_TRUE(openBytes(lossy, &r).ok());
    ASSERT_TRUE(r.verify().ok());
    KeyViewImage out;
    ASSERT_TRUE(r.decodeKeyView(0, &out).ok());
    EXPECT_EQ(out.colour_step, 1u) << "readers do not report it";
    std::vector<uint8_t> expect(k.rgba.begin(), k.rgba.end());
    quantiseColour(expect.data(), n, 12);
    ASSERT_EQ(out.rgba.size(), expect.size());
    EXPECT_TRUE(std::equal(expect.begin(), expect.end(), out.rgba.begin()));
    size_t changed = 0;
    for (size_t i = 0; i < n; ++i) {
        const uint8_t* p = &out.rgba[i * 4];
        EXPECT_TRUE(p[3] % 12 == 0 || p[3] == 255) << i;
        for (int c = 0; c < 3; ++c) {
            EXPECT_LE(p[c], p[3]) << i;
            EXPECT_LE(std::abs(int(p[c]) - int(k.rgba[i * 4 + c])), 12) << i;
        }
        changed += !std::equal(p, p + 4, &k.rgba[i * 4]);
    }
    EXPECT_GT(changed, n / 2) << "the step was applied";
    // Step 1 stores the colour as given.
    AssetReader rl;
    ASSERT_TRUE(openBytes(lossless, &rl).ok());
    ASSERT_TRUE(rl.decodeKeyView(0, &out).ok());
    EXPECT_TRUE(std::equal(k.rgba.begin(), k.rgba.end(), out.rgba.begin()));
}

// Signed texels (KVEW flags bit 2, fitted key views): the bytes round trip as written, the flag
// comes back, the half-resolution depth plane gives depth only to texels with alpha > 0 as s8, and
// a colour step rounds every channel in the signed domain without the alpha clamp.
TEST(Asset, SignedKeyViewTexelsRoundTrip) {
    const auto s8 = [](int v) { return uint8_t(int8_t(v)); };
    uint8_t px[] = {s8(-5), s8(-4), s8(3), s8(4), s8(-127), s8(126), s8(100), s8(-12)};
    quantiseColour(px, 2, 8, true);
    const int want[] = {-8, -8, 0, 8, -127, 127, 104, -16};  // halves away from 0, clamped to +-127
    for (size_t i = 0; i < sizeof px; ++i) EXPECT_EQ(int(int8_t(px[i])), want[i]) << i;

    AssetData in = golden::tinyAsset();
    KeyViewImage& k = in.key_views[0];
    const size_t n = size_t(k.crop_w) * k.crop_h;
    ASSERT_GT(n, 4u);
    k.signed_texels = true;
    for (size_t i = 0; i < n * 4; ++i) k.rgba[i] = uint8_t((i * 53 + 7) % 256);
    k.depth.assign(n, 0.0f);
    for (size_t i = 0; i < n; ++i) k.depth[i] = 1.0f + 0.01f * float(i);
    k.depth_scale = 2;
    std::vector<uint8_t> bytes;
    const Status mixed = encodeAsset(in, &bytes, 3);
    EXPECT_FALSE(mixed.ok()) << "every key view is signed or none is";
    EXPECT_NE(mixed.message.find("key_view[1]"), std::string::npos) << mixed.message;
    for (KeyViewImage& other : in.key_views) other.signed_texels = true;
    ASSERT_TRUE(encodeAsset(in, &bytes, 3).ok());
    AssetReader r;
    ASSERT_TRUE(openBytes(bytes, &r).ok());
    ASSERT_TRUE(r.verify().ok());
    KeyViewImage out;
    ASSERT_TRUE(r.decodeKeyView(0, &out).ok());
    EXPECT_TRUE(out.signed_texels);
    ASSERT_TRUE(std::equal(k.rgba.begin(), k.rgba.end(), out.rgba.begin()));
    KeyViewHeader h;
    ASSERT_TRUE(r.keyViewHeader(0, &h).ok());
    EXPECT_EQ(h.flags & 4u, 4u);
    ASSERT_EQ(out.depth_code.size(), n);
    size_t with = 0;
    for (size_t i = 0; i < n; ++i) {
        EXPECT_EQ(out.depth_code[i] != 0, int8_t(out.rgba[i * 4 + 3]) > 0) << i;
        with += out.depth_code[i] != 0;
    }
    EXPECT_GT(with, 0u);
    EXPECT_LT(with, n);
    ASSERT_TRUE(r.decodeKeyView(1, &out).ok());
    EXPECT_TRUE(out.signed_texels);
}

// A file whose key views are not all signed or all unsigned does not decode as a whole (the writer
// refuses to write one, so decodeAll must not hand one back; found by fuzz_asset), and does not
// verify either: verify() checks more than decodeAll, never less (fuzz_asset found that too).
TEST(Asset, MixedSignedKeyViewsDoNotDecodeAsAWhole) {
    AssetData in = golden::tinyAsset();
    ASSERT_GE(in.key_views.size(), 2u);
    std::vector<uint8_t> bytes;
    ASSERT_TRUE(encodeAsset(in, &bytes, 3).ok());
    auto sections = ibvr::test::explode(bytes);
    ibvr::test::RawSection* kv = ibvr::test::findSection(&sections, 0x5745564Bu, 0);
    ASSERT_NE(kv, nullptr);
    kv->raw[28] |= 0x04;  // view 0 signed, the others not
    const std::vector<uint8_t> mixed = ibvr::test::assemble(sections);
    AssetReader r;
    ASSERT_TRUE(openBytes(mixed, &r).ok());
    KeyViewImage k;
    ASSERT_TRUE(r.decodeKeyView(0, &k).ok());
    EXPECT_TRUE(k.signed_texels);
    AssetData all;
    const Status s = r.decodeAll(&all);
    EXPECT_FALSE(s.ok());
    EXPECT_NE(s.message.find("key_view[1]"), std::string::npos) << s.message;
    const Status v = r.verify();
    EXPECT_FALSE(v.ok());
    EXPECT_NE(v.message.find("key_view[1]': field 'flags': unsigned texels"), std::string::npos) << v.message;
}

TEST(Asset, UnknownKeyViewAndRaySliceFlagsAreRejected) {
    AssetData in = golden::tinyAsset();
    std::vector<uint8_t> bytes;
    ASSERT_TRUE(encodeAsset(in, &bytes, 3).ok());
    for (uint32_t type : {0x5745564Bu, 0x434C5352u}) {  // KVEW, RSLC
        auto sections = ibvr::test::explode(bytes);
        ibvr::test::RawSection* kv = ibvr::test::findSection(&sections, type, 0);
        ASSERT_NE(kv, nullptr);
        // KVEW flags: u32 at 28; RSLC flags: the high u16 at 14.
        const size_t at = type == 0x5745564Bu ? 28 : 15;
        kv->raw[at] |= type == 0x5745564Bu ? 0x08 : 0x02;  // KVEW bits 1 and 2: half-resolution depth, signed
        const std::vector<uint8_t> bad = ibvr::test::assemble(sections);
        AssetReader r;
        ASSERT_TRUE(openBytes(bad, &r).ok());
        KeyViewImage k;
        RaySliceView rs;
        const Status s = type == 0x5745564Bu ? r.decodeKeyView(0, &k) : r.decodeRaySlices(0, &rs);
        EXPECT_FALSE(s.ok());
        EXPECT_NE(s.message.find("field 'flags'"), std::string::npos) << s.message;
    }
}

TEST(Asset, LargerRoundTripWithManyViews) {
    // 70 views exercise a second visibility word per vertex and the parallel frame encoder.
    AssetData a = golden::tinyAsset();
    a.ray_slices.clear();
    const Camera base = a.cameras[0];
    const KeyViewImage kv = a.key_views[0];
    a.cameras.assign(70, base);
    a.key_views.assign(70, kv);
    for (size_t i = 0; i < 70; ++i) a.key_views[i].rgba[i % kv.rgba.size()] = uint8_t(i);
    a.visibility.view_count = 70;
    a.visibility.words_per_vertex = 2;
    a.visibility.bits = {~0ull, 0x3Full, 1, 0, 0, 0x20, 5, 1};
    std::vector<uint8_t> bytes;
    Status st = encodeAsset(a, &bytes, 1);
    ASSERT_TRUE(st.ok()) << st.message;
    AssetReader r;
    st = openBytes(bytes, &r);
    ASSERT_TRUE(st.ok()) << st.message;
    ASSERT_TRUE(r.verify().ok());
    EXPECT_TRUE(r.visibility().visible(0, 69));
    EXPECT_FALSE(r.visibility().visible(1, 6));
    EXPECT_TRUE(r.visibility().visible(2, 69));
    EXPECT_FALSE(r.visibility().visible(2, 0));
    EXPECT_TRUE(r.visibility().visible(3, 2));
    AssetData out;
    ASSERT_TRUE(r.decodeAll(&out).ok());
    ibvr::test::expectEqual(a, out);
}

TEST(Asset, EncodingIsDeterministic) {
    std::vector<uint8_t> a = goldenBytes(), b = goldenBytes();
    EXPECT_EQ(a, b);
}

TEST(Asset, CommittedGoldenAssetDecodesToGoldenContent) {
    std::vector<uint8_t> committed = committedGolden();
    ASSERT_FALSE(committed.empty()) << "formats/golden/tiny.olf missing";
    EXPECT_LT(committed.size(), 50u * 1024);
    AssetReader r;
    Status s = openBytes(committed, &r);
    ASSERT_TRUE(s.ok()) << s.message;
    ASSERT_TRUE(r.verify().ok());
    AssetData out;
    ASSERT_TRUE(r.decodeAll(&out).ok());
    ibvr::test::expectEqual(golden::tinyAsset(), out);
}

// formats/golden/tiny_0_1.olf: the golden asset as 0.1 wrote it (one-shot key-view frames, before
// the writer ended their first block after the header): still read, with the same content.
TEST(Asset, AssetWrittenBy01StillDecodesToGoldenContent) {
    const std::string s = ibvr::test::readFileBytes(std::string(IBVR_SOURCE_DIR) + "/formats/golden/tiny_0_1.olf");
    ASSERT_FALSE(s.empty()) << "formats/golden/tiny_0_1.olf missing";
    const std::vector<uint8_t> old(s.begin(), s.end());
    EXPECT_NE(old, committedGolden());
    AssetReader r;
    ASSERT_TRUE(openBytes(old, &r).ok());
    ASSERT_TRUE(r.verify().ok());
    AssetData out;
    ASSERT_TRUE(r.decodeAll(&out).ok());
    ibvr::test::expectEqual(golden::tinyAsset(), out);
    for (uint32_t v = 0; v < r.keyViewCount(); ++v) {
        uint32_t crop[4];
        ASSERT_TRUE(r.keyViewCrop(v, crop).ok()) << v;
        EXPECT_EQ(crop[2], out.key_views[v].crop_w) << v;
        EXPECT_EQ(crop[3], out.key_views[v].crop_h) << v;
    }
}

TEST(Asset, WriterReproducesGoldenBytes) {
    std::ifstream v(std::string(IBVR_SOURCE_DIR) + "/formats/golden/tiny.olf.zstd-version");
    unsigned version = 0;
    v >> version;
    if (version != ZSTD_versionNumber())
        GTEST_SKIP() << "golden bytes were made with zstd " << version << ", this is " << ZSTD_versionNumber()
                     << "; compressed bytes differ between zstd versions (content is checked above)";
    EXPECT_EQ(goldenBytes(), committedGolden())
        << "the writer's bytes changed; if intended, run formats/golden/regenerate.sh";
}

TEST(Asset, WriteAssetWritesAtomicallyAndReplaces) {
    const std::string dir = ibvr::test::makeTempDir("asset_write");
    const std::string path = dir + "/a.olf";
    ibvr::test::writeFileBytes(path, "previous");
    ASSERT_TRUE(writeAsset(path, golden::tinyAsset()).ok());
    std::string bytes = ibvr::test::readFileBytes(path);
    EXPECT_EQ(std::vector<uint8_t>(bytes.begin(), bytes.end()), goldenBytes());
    AssetReader r;
    ASSERT_TRUE(r.openFile(path).ok());
    // A failed write (invalid data) leaves the previous file untouched and no temporary behind.
    AssetData bad = golden::tinyAsset();
    bad.key_views.pop_back();
    Status s = writeAsset(path, bad);
    EXPECT_FALSE(s.ok());
    EXPECT_NE(s.message.find("a.olf"), std::string::npos) << s.message;
    EXPECT_EQ(ibvr::test::readFileBytes(path), bytes);
    size_t entries = 0;
    for (const auto& e : fs::directory_iterator(dir)) (void)e, ++entries;
    EXPECT_EQ(entries, 1u);
}

// The many-files path (file_io.h): no fsync per file, still replaced whole; syncFileSystem then
// flushes them, and names the path it could not open.
TEST(Asset, DeferredDurabilityWritesStayAtomic) {
    const std::string dir = ibvr::test::makeTempDir("atomic_deferred");
    const std::string path = dir + "/f.bin";
    ibvr::test::writeFileBytes(path, "previous");
    const std::string data(100000, 'x');
    ASSERT_TRUE(writeFileAtomic(path, data.data(), data.size(), false).ok());
    EXPECT_EQ(ibvr::test::readFileBytes(path), data);
    size_t entries = 0;
    for (const auto& e : fs::directory_iterator(dir)) (void)e, ++entries;
    EXPECT_EQ(entries, 1u) << "no temporary left behind";
    EXPECT_TRUE(syncFileSystem(dir).ok());
    Status s = syncFileSystem(dir + "/missing");
    EXPECT_FALSE(s.ok());
    EXPECT_NE(s.message.find("missing"), std::string::npos) << s.message;
    s = writeFileAtomic(dir + "/no/such/dir.bin", data.data(), data.size(), false);
    EXPECT_FALSE(s.ok());
    EXPECT_NE(s.message.find("no/such/dir.bin"), std::string::npos) << s.message;
}

TEST(Asset, WriteIntoMissingDirectoryFailsCleanly) {
    const std::string dir = ibvr::test::makeTempDir("asset_nodir");
    Status s = writeAsset(dir + "/missing/a.olf", golden::tinyAsset());
    EXPECT_FALSE(s.ok());
    EXPECT_NE(s.message.find("missing/a.olf"), std::string::npos) << s.message;
    EXPECT_FALSE(fs::exists(dir + "/missing"));
}

TEST(Asset, OpenFileNamesTheMissingFile) {
    AssetReader r;
    Status s = r.openFile("/nonexistent/dir/x.olf");
    EXPECT_FALSE(s.ok());
    EXPECT_NE(s.message.find("/nonexistent/dir/x.olf"), std::string::npos) << s.message;
}

TEST(Asset, MovedFromReaderIsEmptyNotBroken) {
    std::vector<uint8_t> bytes = goldenBytes();
    AssetReader a;
    ASSERT_TRUE(openBytes(bytes, &a).ok());
    AssetReader b(std::move(a));
    EXPECT_EQ(b.keyViewCount(), 2u);
    EXPECT_EQ(a.keyViewCount(), 0u);  // NOLINT(bugprone-use-after-move): documented behaviour
    EXPECT_FALSE(a.verify().ok());
    KeyViewImage k;
    EXPECT_FALSE(a.decodeKeyView(0, &k).ok());
}

// ---- Corruption ---------------------------------------------------------------------------------

TEST(Asset, EveryTruncatedPrefixIsRejected) {
    std::vector<uint8_t> bytes = committedGolden();
    ASSERT_FALSE(bytes.empty());
    for (size_t n = 0; n < bytes.size(); ++n) {
        AssetReader r;
        Status s = r.openMemory(bytes.data(), n, "x.olf");
        ASSERT_FALSE(s.ok()) << "prefix of " << n << " bytes accepted";
        ASSERT_EQ(s.message.rfind("x.olf: ", 0), 0u) << s.message;
    }
}

TEST(Asset, EverySingleByteChangeIsRejectedByVerify) {
    const std::vector<uint8_t> bytes = committedGolden();
    ASSERT_FALSE(bytes.empty());
    for (size_t i = 0; i < bytes.size(); ++i) {
        for (uint8_t flip : {uint8_t(0x01), uint8_t(0x80), uint8_t(0xFF)}) {
            std::vector<uint8_t> c = bytes;
            c[i] ^= flip;
            ASSERT_NE(openAndVerify(c), "") << "change of byte " << i << " (xor " << int(flip) << ") not detected";
        }
    }
}

TEST(Asset, TrailingBytesAreRejected) {
    for (size_t extra : {size_t(1), size_t(64), size_t(1000)}) {
        std::vector<uint8_t> c = committedGolden();
        c.resize(c.size() + extra, 0);
        std::string m = openAndVerify(c);
        EXPECT_NE(m.find("trailing bytes"), std::string::npos) << m;
    }
}

TEST(Asset, TruncationMessageSaysTruncated) {
    std::vector<uint8_t> c = committedGolden();
    c.resize(c.size() - 100);
    std::string m = openAndVerify(c);
    EXPECT_NE(m.find("truncated"), std::string::npos) << m;
}

TEST(Asset, NonZeroPaddingIsRejected) {
    std::vector<uint8_t> c = goldenBytes();
    // The table ends at 64 + 9*64; the first payload starts there too, so find real padding:
    // the bytes after the metadata frame up to the next 64-byte boundary.
    const size_t e = entryOf(c, kTypeMetadata);
    const uint64_t end = loadU64(entryField(&c, e, kEntOffset)) + loadU64(entryField(&c, e, kEntStoredSize));
    ASSERT_NE(end % 64, 0u) << "golden layout changed: metadata frame ends on a boundary";
    c[size_t(end)] = 1;
    std::string m = openAndVerify(c);
    EXPECT_NE(m.find("padding after section 'metadata'"), std::string::npos) << m;
}

TEST(Asset, BadIdentifierIsRejected) {
    std::vector<uint8_t> c = committedGolden();
    c[0] = 0x2B;  // high bit stripped
    std::string m = openAndVerify(c);
    EXPECT_NE(m.find("field 'identifier'"), std::string::npos) << m;
    // A text-mode transfer that turns CR LF into LF.
    c = committedGolden();
    c.erase(c.begin() + 8);
    m = openAndVerify(c);
    EXPECT_NE(m.find("line endings"), std::string::npos) << m;
    // Not an asset at all.
    std::vector<uint8_t> png = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1A, '\n'};
    png.resize(200, 0);
    EXPECT_NE(openAndVerify(png).find("identifier"), std::string::npos);
}

TEST(Asset, NewerMajorVersionIsRejected) {
    std::vector<uint8_t> c = committedGolden();
    storeU16(c.data() + kHdrMajor, 2);
    resealHeader(&c);
    std::string m = openAndVerify(c);
    EXPECT_NE(m.find("field 'major_version': 2"), std::string::npos) << m;
    EXPECT_NE(m.find("newer reader"), std::string::npos) << m;
    storeU16(c.data() + kHdrMajor, 0);
    resealHeader(&c);
    EXPECT_NE(openAndVerify(c).find("major_version"), std::string::npos);
}

TEST(Asset, NewerMinorVersionIsAccepted) {
    std::vector<uint8_t> c = committedGolden();
    storeU16(c.data() + kHdrMinor, 7);
    resealHeader(&c);
    AssetReader r;
    Status s = openBytes(c, &r);
    ASSERT_TRUE(s.ok()) << s.message;
    EXPECT_EQ(r.minorVersion(), 7u);
    EXPECT_TRUE(r.verify().ok());
}

TEST(Asset, HeaderChecksumMismatchIsNamed) {
    std::vector<uint8_t> c = committedGolden();
    c[kHdrFileSize] ^= 1;  // not resealed
    std::string m = openAndVerify(c);
    EXPECT_NE(m.find("x.olf: header: field 'header_checksum'"), std::string::npos) << m;
}

// ---- Hostile sizes that pass the checksums ------------------------------------------------------

TEST(Asset, HostileTableSizesAreRejected) {
    const std::vector<uint8_t> base = committedGolden();
    struct Case {
        size_t field;
        uint64_t value;
        const char* expect;
    };
    const size_t cams = entryOf(base, kTypeCameras);
    const uint64_t cams_offset = loadU64(base.data() + kHeaderSize + cams * kEntrySize + kEntOffset);
    const Case cases[] = {
        {kEntStoredSize, 1ull << 63, "field 'stored_size': 9223372036854775808"},
        {kEntStoredSize, ~0ull, "runs past the end"},
        {kEntOffset, 1ull << 63, "field 'offset'"},
        {kEntOffset, ~0ull - 63, "field 'offset'"},
        {kEntOffset, base.size() + 64, "field 'offset'"},
        {kEntOffset, cams_offset - 64, "overlaps"},
        {kEntDecodedSize, 1ull << 63, "field 'decoded_size': 9223372036854775808 exceeds limit"},
    };
    for (const Case& k : cases) {
        std::vector<uint8_t> c = base;
        storeU64(entryField(&c, cams, k.field), k.value);
        resealHeader(&c);
        std::string m = openAndVerify(c);
        EXPECT_NE(m.find(k.expect), std::string::npos) << "field at " << k.field << " = " << k.value << ": " << m;
    }
}

TEST(Asset, HostileSectionCountIsRejected) {
    for (uint32_t count : {131137u, 0xFFFFFFFFu, 100u}) {
        std::vector<uint8_t> c = committedGolden();
        storeU32(c.data() + kHdrSectionCount, count);
        resealHeader(&c);
        std::string m = openAndVerify(c);
        EXPECT_NE(m.find("section_count"), std::string::npos) << count << ": " << m;
    }
    {  // one entry more than written: the payload bytes read as an entry do not form a valid one
        std::vector<uint8_t> c = committedGolden();
        storeU32(c.data() + kHdrSectionCount, loadU32(c.data() + kHdrSectionCount) + 1);
        resealHeader(&c);
        EXPECT_NE(openAndVerify(c), "");
    }
    std::vector<uint8_t> c = committedGolden();
    storeU64(c.data() + kHdrFileSize, 1ull << 63);
    resealHeader(&c);
    EXPECT_NE(openAndVerify(c).find("field 'file_size': 9223372036854775808 exceeds limit"), std::string::npos);
}

TEST(Asset, DecodedSizeDifferentFromFrameIsRejected) {
    std::vector<uint8_t> c = committedGolden();
    const size_t e = entryOf(c, kTypeProxy);
    storeU64(entryField(&c, e, kEntDecodedSize), loadU64(entryField(&c, e, kEntDecodedSize)) + 1);
    resealHeader(&c);
    std::string m = openAndVerify(c);
    EXPECT_NE(m.find("section 'proxy': field 'decoded_size'"), std::string::npos) << m;
}

TEST(Asset, CountsOverCapsAreRejectedWithSectionAndField) {
    const std::vector<RawSection> base = explode(committedGolden());
    {
        auto s = base;
        storeU32(findSection(&s, kTypeProxy)->raw.data(), 0xFFFFFFFFu);
        EXPECT_EQ(openAndVerify(assemble(s)),
                  "x.olf: section 'proxy': field 'vertex_count': 4294967295 exceeds limit 67108864");
    }
    {
        auto s = base;
        storeU32(findSection(&s, kTypeProxy)->raw.data() + 4, 0x7FFFFFFFu);
        EXPECT_NE(openAndVerify(assemble(s)).find("field 'triangle_count': 2147483647 exceeds limit"),
                  std::string::npos);
    }
    {
        auto s = base;
        storeU32(findSection(&s, kTypeCameras)->raw.data(), 0xFFFFFFFFu);
        EXPECT_NE(openAndVerify(assemble(s)).find("section 'cameras': field 'count': 4294967295 exceeds limit"),
                  std::string::npos);
    }
    {
        auto s = base;
        storeU32(findSection(&s, kTypeBsp)->raw.data(), 0xFFFFFFFFu);
        EXPECT_NE(openAndVerify(assemble(s)).find("section 'bsp': field 'node_count'"), std::string::npos);
    }
    {
        auto s = base;
        storeU32(findSection(&s, kTypeCameras)->raw.data() + 8 + 88, 100000);  // camera 0 width
        storeU32(findSection(&s, kTypeCameras)->raw.data() + 8 + 92, 100000);  // and height
        EXPECT_NE(openAndVerify(assemble(s)).find("field 'cameras[0].width'"), std::string::npos);
    }
    {
        // A count that fits the caps but not the payload.
        auto s = base;
        storeU32(findSection(&s, kTypeProxy)->raw.data(), 1000);
        EXPECT_NE(openAndVerify(assemble(s)).find("need"), std::string::npos);
    }
}

TEST(Asset, CallerLimitsAreHonoured) {
    AssetLimits l;
    l.max_views = 1;
    EXPECT_NE(openAndVerify(committedGolden(), l).find("field 'count': 2 exceeds limit 1"), std::string::npos);
    l = {};
    l.max_file_bytes = 1000;
    EXPECT_NE(openAndVerify(committedGolden(), l).find("exceeds limit 1000"), std::string::npos);
    l = {};
    l.max_sections = 3;
    EXPECT_NE(openAndVerify(committedGolden(), l).find("section_count"), std::string::npos);
}

TEST(Asset, InconsistentContentIsRejected) {
    const std::vector<RawSection> base = explode(committedGolden());
    auto expectReject = [&](std::vector<RawSection> s, const std::string& expect) {
        std::string m = openAndVerify(assemble(s));
        EXPECT_NE(m.find(expect), std::string::npos) << "expected '" << expect << "', got: " << m;
    };
    {  // index past the vertex count
        auto s = base;
        storeU32(findSection(&s, kTypeProxy)->raw.data() + 8 + 4 * 12, 4);
        expectReject(s, "field 'indices[0]': 4 is not below vertex_count 4");
    }
    {  // BSP cycle: node 1's front points back at the root
        auto s = base;
        storeI32(findSection(&s, kTypeBsp)->raw.data() + 8 + 32 + 16, 0);
        expectReject(s, "section 'bsp': field 'nodes[1].front'");
    }
    {  // BSP child out of range
        auto s = base;
        storeI32(findSection(&s, kTypeBsp)->raw.data() + 8 + 20, 7);
        expectReject(s, "field 'nodes[0].back': 7 is neither -1 nor a node index");
    }
    {  // triangles covered twice
        auto s = base;
        storeU32(findSection(&s, kTypeBsp)->raw.data() + 8 + 32 + 24, 0);
        expectReject(s, "triangle ranges");
    }
    {  // visibility bits beyond view_count
        auto s = base;
        storeU64(findSection(&s, kTypeVisibility)->raw.data() + 16, 0x7);
        expectReject(s, "section 'visibility': field 'bits[0]': has bits set beyond view_count");
    }
    {  // a NaN position
        auto s = base;
        storeU32(findSection(&s, kTypeProxy)->raw.data() + 8, 0x7FC00000u);
        expectReject(s, "field 'positions[0]': not finite");
    }
    {  // degenerate camera
        auto s = base;
        uint8_t* cam = findSection(&s, kTypeCameras)->raw.data() + 8;
        for (int k = 0; k < 3; ++k) storeF64(cam + 24 + 8 * k, loadF64(cam + 8 * k));
        expectReject(s, "field 'cameras[0].at': equals eye");
    }
    {  // key view index past the camera count
        auto s = base;
        findSection(&s, kTypeKeyView, 1)->index = 2;
        expectReject(s, "section 'key_view[2]': field 'index': 2 is not below the camera count 2");
    }
    {  // a key view twice, the other missing
        auto s = base;
        findSection(&s, kTypeKeyView, 1)->index = 0;
        expectReject(s, "section 'key_view[0]': appears more than once");
    }
    {  // a required section missing
        auto s = base;
        s.erase(s.begin() + 4);  // bsp
        expectReject(s, "section 'bsp': missing");
    }
    {  // a singleton twice
        auto s = base;
        s.insert(s.begin() + 1, s[0]);
        expectReject(s, "section 'metadata': appears more than once");
    }
    {  // ray slices for only one view
        auto s = base;
        s.pop_back();
        expectReject(s, "present for 1 of 2 views");
    }
    {  // key view crop outside the image (found at decode, reported by verify)
        auto s = base;
        storeU32(findSection(&s, kTypeKeyView, 1)->raw.data() + 8, 7);  // crop_x 7 + crop_w 5 > 8
        expectReject(s, "section 'key_view[1]': field 'crop_w'");
    }
    {  // unknown row filter type
        auto s = base;
        findSection(&s, kTypeKeyView, 0)->raw[kKeyViewHeaderSize + 21] = 9;  // row 1's filter byte
        expectReject(s, "section 'key_view[0]': field 'row_filter': row 1");
    }
    {  // unknown filter method
        auto s = base;
        storeU32(findSection(&s, kTypeKeyView, 0)->raw.data() + 24, 2);
        expectReject(s, "field 'filter': 2 is not a known filter method");
    }
    {  // ray slice depths not increasing
        auto s = base;
        uint8_t* rs = findSection(&s, kTypeRaySlices, 0)->raw.data();
        storeF32(rs + 16 + 4, loadF32(rs + 16));
        expectReject(s, "section 'ray_slices[0]': field 'depths[1]': not greater");
    }
    {  // visibility for the wrong number of vertices
        auto s = base;
        storeU32(findSection(&s, kTypeVisibility)->raw.data(), 3);
        expectReject(s, "field 'vertex_count': 3 differs from the proxy's 4");
    }
}

// ---- Sections the reader does not know ----------------------------------------------------------

TEST(Asset, UnknownOptionalSectionIsSkipped) {
    auto s = explode(committedGolden());
    RawSection extra;
    extra.type = fourcc('X', 'T', 'R', 'A');
    extra.flags = 0;
    extra.raw = {1, 2, 3, 4, 5};
    s.insert(s.begin() + 2, extra);
    std::vector<uint8_t> bytes = assemble(s);
    AssetReader r;
    Status st = openBytes(bytes, &r);
    ASSERT_TRUE(st.ok()) << st.message;
    ASSERT_TRUE(r.verify().ok());
    AssetData out;
    ASSERT_TRUE(r.decodeAll(&out).ok());
    ibvr::test::expectEqual(golden::tinyAsset(), out);
    bool listed = false;
    for (const SectionInfo& i : r.sections()) listed |= i.type == extra.type && !i.critical;
    EXPECT_TRUE(listed);
    // The skipped section's bytes are still covered by verify.
    const size_t e = entryOf(bytes, extra.type);
    bytes[size_t(loadU64(entryField(&bytes, e, kEntOffset))) + 6] ^= 1;
    AssetReader r2;
    ASSERT_TRUE(openBytes(bytes, &r2).ok());
    st = r2.verify();
    EXPECT_FALSE(st.ok());
    EXPECT_NE(st.message.find("section '0x41525458': field 'checksum'"), std::string::npos) << st.message;
}

TEST(Asset, UnknownCriticalSectionIsRejected) {
    auto s = explode(committedGolden());
    RawSection extra;
    extra.type = fourcc('X', 'T', 'R', 'A');
    extra.flags = kFlagCritical;
    extra.raw = {1, 2, 3};
    s.push_back(extra);
    std::string m = openAndVerify(assemble(s));
    EXPECT_NE(m.find("unknown critical section"), std::string::npos) << m;
}

TEST(Asset, UnknownOptionalRaySlicesReaderStillShowsAsset) {
    // Ray slices are optional: clearing the critical bit of every other section is not allowed,
    // but an asset without ray slices needs nothing else.
    auto s = explode(committedGolden());
    for (const RawSection& r : s)
        EXPECT_EQ(r.flags & kFlagCritical, r.type == kTypeRaySlices ? 0u : kFlagCritical)
            << "type " << r.type << " index " << r.index;
}

// ---- Lazy decoding --------------------------------------------------------------------------------

TEST(Asset, OneKeyViewDecodesWithoutTheOthers) {
    std::vector<uint8_t> bytes = committedGolden();
    const size_t e = entryOf(bytes, kTypeKeyView, 0);
    const uint64_t off = loadU64(entryField(&bytes, e, kEntOffset));
    bytes[size_t(off) + 10] ^= 0x55;  // damage key view 0's frame only
    AssetReader r;
    Status s = openBytes(bytes, &r);
    ASSERT_TRUE(s.ok()) << "open must not decode key views: " << s.message;
    KeyViewImage k1;
    s = r.decodeKeyView(1, &k1);
    ASSERT_TRUE(s.ok()) << s.message;
    EXPECT_EQ(k1.rgba, golden::tinyAsset().key_views[1].rgba);
    KeyViewImage k0;
    s = r.decodeKeyView(0, &k0);
    EXPECT_FALSE(s.ok());
    EXPECT_NE(s.message.find("section 'key_view[0]': field 'checksum'"), std::string::npos) << s.message;
    EXPECT_FALSE(r.verify().ok());
    EXPECT_FALSE(r.decodeKeyView(2, &k0).ok());
}

// ---- Writer input validation ----------------------------------------------------------------------

TEST(Asset, WriterRejectsInconsistentData) {
    auto expectFail = [](const AssetData& a, const std::string& expect) {
        std::vector<uint8_t> out;
        Status s = encodeAsset(a, &out);
        EXPECT_FALSE(s.ok());
        EXPECT_NE(s.message.find(expect), std::string::npos) << s.message;
        EXPECT_TRUE(out.empty());
    };
    AssetData a = golden::tinyAsset();
    a.key_views.pop_back();
    expectFail(a, "1 key views for 2 cameras");
    a = golden::tinyAsset();
    a.proxy.indices[5] = 99;
    expectFail(a, "indices[5]");
    a = golden::tinyAsset();
    a.key_views[0].rgba.pop_back();
    expectFail(a, "key_view[0]");
    a = golden::tinyAsset();
    a.visibility.words_per_vertex = 2;
    expectFail(a, "words_per_vertex");
    a = golden::tinyAsset();
    a.cameras[1].fov_deg = 180;
    a.cameras[1].ortho_height = 0;
    expectFail(a, "cameras[1].fov_deg");
    a = golden::tinyAsset();
    a.ray_slices[1].depths[1] = a.ray_slices[1].depths[0];
    expectFail(a, "ray_slices[1]");
    a = golden::tinyAsset();
    std::vector<uint8_t> out;
    EXPECT_FALSE(encodeAsset(a, &out, 0).ok());
    EXPECT_FALSE(encodeAsset(a, &out, 99).ok());
}

// keyViewCrop reads a view's crop from the first bytes of its frame: the crop decodeKeyView gives,
// also for a view whose payload spans several zstd blocks (over 128 KiB) and one that sees nothing.
TEST(Asset, KeyViewCropFromTheFrameStartEqualsTheDecode) {
    AssetData in = golden::tinyAsset();
    ASSERT_GE(in.key_views.size(), 2u);
    // View 1: a 300 x 200 crop of noise-like pixels in a 320 x 240 view (about 240 KB decoded).
    Camera& cam = in.cameras[1];
    cam.width = 320, cam.height = 240;
    KeyViewImage& big = in.key_views[1];
    big.width = 320, big.height = 240, big.crop_x = 7, big.crop_y = 21, big.crop_w = 300, big.crop_h = 200;
    big.depth.clear();
    big.rgba.resize(size_t(300) * 200 * 4);
    in.ray_slices.clear();                  // they would have to match the camera's new size
    KeyViewImage& empty = in.key_views[0];  // view 0 sees nothing
    empty.crop_x = empty.crop_y = empty.crop_w = empty.crop_h = 0;
    empty.rgba.clear();
    empty.depth.clear();
    uint32_t x = 12345;
    for (uint8_t& b : big.rgba) b = uint8_t((x = x * 1103515245u + 12345u) >> 24);
    std::vector<uint8_t> bytes;
    const Status enc = encodeAsset(in, &bytes, 3);
    ASSERT_TRUE(enc.ok()) << enc.message;
    AssetReader r;
    ASSERT_TRUE(openBytes(bytes, &r).ok());
    for (uint32_t v = 0; v < r.keyViewCount(); ++v) {
        uint32_t crop[4] = {9, 9, 9, 9};
        ASSERT_TRUE(r.keyViewCrop(v, crop).ok()) << v;
        KeyViewImage k;
        ASSERT_TRUE(r.decodeKeyView(v, &k).ok());
        EXPECT_EQ(crop[0], k.crop_x) << v;
        EXPECT_EQ(crop[1], k.crop_y) << v;
        EXPECT_EQ(crop[2], k.crop_w) << v;
        EXPECT_EQ(crop[3], k.crop_h) << v;
    }
    uint32_t crop[4];
    const Status s = r.keyViewCrop(r.keyViewCount(), crop);
    EXPECT_FALSE(s.ok());
    EXPECT_NE(s.message.find("not below the view count"), std::string::npos) << s.message;
    // Peeking leaves the reader's zstd context ready for whole decodes.
    KeyViewImage again;
    ASSERT_TRUE(r.decodeKeyView(1, &again).ok());
    EXPECT_EQ(again.rgba, big.rgba);

    // The writer ends a key view's first zstd block after its 32-byte header (SPEC §6.6): zstd
    // gives the header from the frame's first 256 bytes. Frames written before that (one-shot
    // ZSTD_compress2, first block up to 128 KiB) give the same crops, from memory and from a file.
    std::vector<CompressedSection> secs;
    ASSERT_TRUE(compressAssetSections(in, 3, &secs).ok());
    std::vector<CompressedSection> old = secs;
    ZSTD_CCtx* cctx = ZSTD_createCCtx();
    ZSTD_CCtx_setParameter(cctx, ZSTD_c_checksumFlag, 1);
    ZSTD_CCtx_setParameter(cctx, ZSTD_c_compressionLevel, 3);
    for (size_t i = 0; i < secs.size(); ++i) {
        if (secs[i].type != kTypeKeyView) continue;
        const std::vector<uint8_t>& frame = secs[i].frame;
        uint8_t head[32];
        ZSTD_DCtx* d = ZSTD_createDCtx();
        ZSTD_inBuffer fin = {frame.data(), std::min<size_t>(frame.size(), 256), 0};
        ZSTD_outBuffer fout = {head, sizeof head, 0};
        while (fout.pos < fout.size && fin.pos < fin.size && !ZSTD_isError(ZSTD_decompressStream(d, &fout, &fin))) {
        }
        ZSTD_freeDCtx(d);
        EXPECT_EQ(fout.pos, sizeof head) << "key view " << secs[i].index << ": header not in the first 256 bytes";
        std::vector<uint8_t> payload(size_t(secs[i].decoded_size));
        ASSERT_EQ(ZSTD_decompress(payload.data(), payload.size(), frame.data(), frame.size()), payload.size());
        std::vector<uint8_t>& one_shot = old[i].frame;
        one_shot.resize(ZSTD_compressBound(payload.size()));
        one_shot.resize(ZSTD_compress2(cctx, one_shot.data(), one_shot.size(), payload.data(), payload.size()));
    }
    ZSTD_freeCCtx(cctx);
    std::vector<uint8_t> old_bytes;
    ASSERT_TRUE(layoutAsset(old, &old_bytes).ok());
    AssetReader from_memory, from_file;
    ASSERT_TRUE(openBytes(old_bytes, &from_memory).ok());
    ASSERT_TRUE(from_file.openFile(asFile(old_bytes)).ok());
    ASSERT_TRUE(from_memory.verify().ok());
    for (uint32_t v = 0; v < r.keyViewCount(); ++v) {
        uint32_t want[4], got[4] = {9, 9, 9, 9}, got_file[4] = {9, 9, 9, 9};
        ASSERT_TRUE(r.keyViewCrop(v, want).ok());
        ASSERT_TRUE(from_memory.keyViewCrop(v, got).ok()) << v;
        ASSERT_TRUE(from_file.keyViewCrop(v, got_file).ok()) << v;
        EXPECT_TRUE(std::equal(want, want + 4, got)) << v;
        EXPECT_TRUE(std::equal(want, want + 4, got_file)) << v;
    }
}

// ---- The file source: frames read when decoded ---------------------------------------------------

namespace {

// An allocator that counts what is live and its peak (a size header before each block).
struct CountingHeap {
    size_t live = 0, peak = 0;
    static void* alloc(void* user, size_t size, size_t alignment) {
        auto* h = static_cast<CountingHeap*>(user);
        const size_t head = alignment > 16 ? alignment : 16;
        auto* raw = static_cast<uint8_t*>(std::aligned_alloc(head, (size + head + head - 1) / head * head));
        if (!raw) return nullptr;
        std::memcpy(raw + head - 16, &size, sizeof size);
        std::memcpy(raw + head - 8, &head, sizeof head);
        h->live += size;
        if (h->live > h->peak) h->peak = h->live;
        return raw + head;
    }
    static void free(void* user, void* p) {
        auto* h = static_cast<CountingHeap*>(user);
        auto* b = static_cast<uint8_t*>(p);
        size_t size, head;
        std::memcpy(&size, b - 16, sizeof size);
        std::memcpy(&head, b - 8, sizeof head);
        h->live -= size;
        std::free(b - head);
    }
    Allocator allocator() { return Allocator{alloc, free, this}; }
};

// `count` views of 200 x 150 noise (incompressible: about 120 KB a frame).
AssetData noiseAsset(size_t count) {
    AssetData a = golden::tinyAsset();
    a.ray_slices.clear();
    Camera cam = a.cameras[0];
    cam.width = 220, cam.height = 170;
    KeyViewImage kv = a.key_views[0];
    kv.width = 220, kv.height = 170, kv.crop_x = 10, kv.crop_y = 10, kv.crop_w = 200, kv.crop_h = 150;
    kv.depth.clear();
    kv.rgba.resize(size_t(200) * 150 * 4);
    a.cameras.assign(count, cam);
    a.key_views.assign(count, kv);
    uint32_t x = 777;
    for (KeyViewImage& k : a.key_views)
        for (uint8_t& b : k.rgba) b = uint8_t((x = x * 1103515245u + 12345u) >> 24);
    a.visibility.view_count = uint32_t(count);
    a.visibility.words_per_vertex = uint32_t((count + 63) / 64);
    a.visibility.bits.assign(size_t(a.proxy.positions.size() / 3) * a.visibility.words_per_vertex, 0);
    for (size_t i = 0; i < a.visibility.bits.size(); ++i) {
        const size_t first = (i % a.visibility.words_per_vertex) * 64;  // the views this word holds
        const size_t n = count - first < 64 ? count - first : 64;
        a.visibility.bits[i] = n == 64 ? ~0ull : (1ull << n) - 1;
    }
    return a;
}

}  // namespace

TEST(AssetFile, OpensWithoutReadingTheKeyViewsAndDecodesTheSame) {
    const AssetData in = noiseAsset(24);
    std::vector<uint8_t> bytes;
    const Status enc = encodeAsset(in, &bytes, 1);
    ASSERT_TRUE(enc.ok()) << enc.message;
    const std::string path = asFile(bytes);

    CountingHeap memory_heap, file_heap;
    AssetReader from_memory, from_file;
    ASSERT_TRUE(from_memory.openMemory(bytes.data(), bytes.size(), "x.olf", {}, memory_heap.allocator()).ok());
    const Status s = from_file.openFile(path, {}, file_heap.allocator());
    ASSERT_TRUE(s.ok()) << s.message;
    EXPECT_GE(memory_heap.peak, bytes.size());    // the copy of the whole asset
    EXPECT_LT(file_heap.peak, bytes.size() / 4);  // header, table, small sections, zstd context
    EXPECT_EQ(from_file.fileSize(), bytes.size());
    ASSERT_TRUE(from_file.verify().ok());
    AssetData out;
    ASSERT_TRUE(from_file.decodeAll(&out).ok());
    ibvr::test::expectEqual(in, out);
    // Crops from the frame's first pieces (a frame here is several 16 KiB pieces).
    for (uint32_t v = 0; v < from_file.keyViewCount(); ++v) {
        uint32_t crop[4] = {};
        ASSERT_TRUE(from_file.keyViewCrop(v, crop).ok()) << v;
        EXPECT_EQ(crop[0], 10u);
        EXPECT_EQ(crop[1], 10u);
        EXPECT_EQ(crop[2], 200u);
        EXPECT_EQ(crop[3], 150u);
    }
}

TEST(AssetFile, AFileChangedAfterOpenGivesErrorsNotPixels) {
    std::vector<uint8_t> bytes;
    const Status enc = encodeAsset(noiseAsset(3), &bytes, 1);
    ASSERT_TRUE(enc.ok()) << enc.message;
    const std::string path = asFile(bytes);
    AssetReader r;
    ASSERT_TRUE(r.openFile(path).ok());
    const auto sections = r.sections();
    const auto kv =
        std::find_if(sections.begin(), sections.end(), [](const SectionInfo& s) { return s.name == "key_view[2]"; });
    ASSERT_NE(kv, sections.end());
    // One byte of view 2 changed in place: its checksum fails; the others still decode.
    {
        std::fstream f(path, std::ios::in | std::ios::out | std::ios::binary);
        f.seekp(std::streamoff(kv->offset + kv->stored_size / 2));
        f.put(char(bytes[size_t(kv->offset + kv->stored_size / 2)] ^ 0x40));
    }
    KeyViewImage k;
    Status s = r.decodeKeyView(2, &k);
    EXPECT_FALSE(s.ok());
    EXPECT_NE(s.message.find("section 'key_view[2]': field 'checksum'"), std::string::npos) << s.message;
    EXPECT_TRUE(r.decodeKeyView(0, &k).ok());
    // Truncated under the reader: the missing frame is an error that says so.
    fs::resize_file(path, kv->offset + 10);
    s = r.decodeKeyView(2, &k);
    EXPECT_FALSE(s.ok());
    EXPECT_EQ(s.message.rfind(path + ": section 'key_view[2]': ", 0), 0u) << s.message;
    EXPECT_NE(s.message.find("truncated"), std::string::npos) << s.message;
    uint32_t crop[4];
    EXPECT_FALSE(r.keyViewCrop(2, crop).ok());
    EXPECT_FALSE(r.verify().ok());
}

TEST(AssetFile, ADirectoryIsNotAnAsset) {
    AssetReader r;
    const std::string dir = ibvr::test::makeTempDir("asset_dir");
    const Status s = r.openFile(dir);
    EXPECT_FALSE(s.ok());
    EXPECT_NE(s.message.find("not a regular file"), std::string::npos) << s.message;
}

TEST(AssetFile, PaddingAfterAKeyViewIsCheckedWhenTheViewIsRead) {
    std::vector<uint8_t> bytes;
    const Status enc = encodeAsset(noiseAsset(3), &bytes, 1);
    ASSERT_TRUE(enc.ok()) << enc.message;
    AssetReader probe;
    ASSERT_TRUE(openBytes(bytes, &probe).ok());
    uint32_t view = 3;
    uint64_t end = 0;
    for (const SectionInfo& s : probe.sections()) {
        if (s.name.rfind("key_view[", 0) != 0 || (s.offset + s.stored_size) % 64 == 0) continue;
        view = uint32_t(std::stoul(s.name.substr(9)));
        end = s.offset + s.stored_size;
        break;
    }
    ASSERT_LT(view, 3u) << "every key-view frame ends on a 64-byte boundary";
    bytes[size_t(end)] = 7;
    AssetReader r;
    ASSERT_TRUE(r.openFile(asFile(bytes)).ok());  // read when the view is
    KeyViewImage k;
    const Status s = r.decodeKeyView(view, &k);
    EXPECT_FALSE(s.ok());
    EXPECT_NE(s.message.find("padding after section 'key_view[" + std::to_string(view) + "]': byte " +
                             std::to_string(end) + " is not zero"),
              std::string::npos)
        << s.message;
    for (uint32_t v = 0; v < 3; ++v) {
        if (v != view) {
            EXPECT_TRUE(r.decodeKeyView(v, &k).ok()) << v;
        }
    }
}
