// tests/formats/test_interchange.cpp: the small byte formats of the bake that live in formats/:
// META "editable" (exact little-endian bytes, strict parsing), progress records, the META volume
// box, and the depth PNG's bit-exact round trip.
#include <ibvr/formats/asset_metadata.h>
#include <ibvr/formats/depth_png.h>
#include <ibvr/formats/editable.h>
#include <ibvr/formats/progress_record.h>

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <string>

using namespace ibvr::formats;

namespace {

EditableProxy tetra() {
    EditableProxy e;
    e.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
    e.triangles = {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3}};
    e.face_flags = {1, 1, 2, 1};
    e.metadata = R"({"kind":"test"})";
    e.metadata_follows_clip = false;
    return e;
}

std::string wrap(const std::string& editable) { return "{\"editable\":" + editable + "}"; }

}  // namespace

TEST(Editable, BlobIsLittleEndianWhateverTheHost) {
    EditableProxy e;
    e.positions = {{1.0, -2.0, 0.5}};
    e.triangles = {{0, 0, 0}};
    e.face_flags = {7};
    const std::string text = encodeEditableMetadata(e);
    // 1.0 = 3ff0000000000000, -2.0 = c000000000000000, 0.5 = 3fe0000000000000, little-endian; then
    // three u32 zeros and the flag byte: base64 of those 37 bytes.
    EXPECT_NE(text.find("\"data\":\"AAAAAAAA8D8AAAAAAAAAwAAAAAAAAOA/AAAAAAAAAAAAAAAABw==\""), std::string::npos)
        << text;
}

TEST(Editable, RoundTripAndStrictParsing) {
    const EditableProxy e = tetra();
    const std::string text = wrap(encodeEditableMetadata(e));
    EditableProxy back;
    Status s = parseEditableMetadata(text, "a.olf", &back);
    ASSERT_TRUE(s.ok()) << s.message;
    EXPECT_EQ(back.positions, e.positions);
    EXPECT_EQ(back.triangles, e.triangles);
    EXPECT_EQ(back.face_flags, e.face_flags);
    EXPECT_EQ(back.metadata, e.metadata);
    EXPECT_FALSE(back.metadata_follows_clip);

    auto expectError = [](const std::string& meta, const std::string& needle) {
        EditableProxy out;
        Status st = parseEditableMetadata(meta, "a.olf", &out);
        EXPECT_FALSE(st.ok()) << meta;
        EXPECT_NE(st.message.find(needle), std::string::npos) << st.message;
        EXPECT_EQ(st.message.rfind("a.olf: ", 0), 0u) << st.message;
        EXPECT_TRUE(out.positions.empty());
    };
    expectError("{}", "has no 'editable' object");
    expectError("[1,2", "section 'metadata'");
    std::string bad_index = text;
    EditableProxy wrong = e;
    wrong.triangles[1][2] = 9;
    expectError(wrap(encodeEditableMetadata(wrong)), "an index is not below the vertex count");
    EditableProxy nan = e;
    nan.positions[2][1] = std::nan("");
    expectError(wrap(encodeEditableMetadata(nan)), "a position is not finite");
    std::string many = text;
    many.replace(many.find("\"vertices\":4"), 12, "\"vertices\":5");
    expectError(many, "base64 characters, expected");
    AssetLimits tight;
    tight.max_triangles = 3;
    EditableProxy out;
    EXPECT_NE(parseEditableMetadata(text, "a.olf", &out, tight).message.find("exceeds limit 3"), std::string::npos);
    std::string nonalpha = text;
    const size_t data = nonalpha.find("\"data\":\"") + 8;
    nonalpha[data + 3] = '*';
    expectError(nonalpha, "not valid base64");
}

TEST(ProgressRecords, RoundTripAndMalformed) {
    ProgressRecord r{"0123456789abcdef", 7, {{"view_0007/slice_000.png", 1.25, 100, 0xfedcba9876543210ull}}};
    const std::string text = encodeProgressRecord(r);
    EXPECT_EQ(text.back(), '\n');
    ProgressRecord back;
    ASSERT_TRUE(parseProgressRecord(text, "p.json", &back).ok());
    EXPECT_EQ(back.run, r.run);
    EXPECT_EQ(back.view, 7u);
    ASSERT_EQ(back.files.size(), 1u);
    EXPECT_EQ(back.files[0].xxh64, r.files[0].xxh64);
    EXPECT_EQ(back.files[0].depth, 1.25);
    for (const char* bad : {"", "{}", "[]", R"({"format":"ibvr-slice-progress","version":2,"files":[]})",
                            R"({"format":"ibvr-slice-progress","version":1,"run":"x","view":-1,"files":[]})"}) {
        Status s = parseProgressRecord(bad, "p.json", &back);
        EXPECT_FALSE(s.ok()) << bad;
        EXPECT_EQ(s.message.rfind("p.json: ", 0), 0u) << s.message;
    }
    std::string upper = text;
    upper.replace(upper.find("fedcba"), 6, "FEDCBA");
    EXPECT_NE(parseProgressRecord(upper, "p.json", &back).message.find("files[0]: malformed"), std::string::npos);
    EXPECT_EQ(progressRecordPath("out", 12), "out/progress/view_0012.json");
    EXPECT_EQ(progressRunId("abc").size(), 16u);
}

TEST(AssetMetadata, VolumeBoxFromEitherForm) {
    ViewBox b;
    ASSERT_TRUE(
        findVolumeBox(R"({"source":{"slices":{"volume":{"dims":[3,5,2],"spacing":[0.5,1,2],"origin":[1,2,3]}}}})", &b));
    EXPECT_EQ(b.lo[0], 1);
    EXPECT_EQ(b.hi[0], 2);  // 1 + (3 - 1) * 0.5
    EXPECT_EQ(b.hi[1], 6);
    EXPECT_EQ(b.hi[2], 5);
    ASSERT_TRUE(findVolumeBox(R"({"volume":{"box_min":[-1,-2,-3],"box_max":[1,2,3]}})", &b));
    EXPECT_EQ(b.lo[2], -3);
    EXPECT_EQ(b.hi[1], 2);
    EXPECT_FALSE(findVolumeBox(R"({"volume":{"dims":[3,5]}})", &b));
    EXPECT_FALSE(findVolumeBox("not json", &b));
    // Deeper than 8 levels is not searched.
    std::string deep = R"({"volume":{"box_min":[0,0,0],"box_max":[1,1,1]}})";
    for (int i = 0; i < 9; ++i) deep = "{\"a\":" + deep + "}";
    EXPECT_FALSE(findVolumeBox(deep, &b));
}

TEST(DepthPng, EveryFloatBitComesBack) {
    const std::vector<float> odd = {0.0f, 1.0f / 3.0f, 123456.789f, 5e-39f};
    std::vector<uint8_t> png;
    ASSERT_TRUE(encodeDepthPng(2, 2, odd, &png).ok());
    std::vector<float> back;
    ASSERT_TRUE(decodeDepthPng(png.data(), png.size(), "d.png", 2, 2, &back).ok());
    EXPECT_EQ(std::memcmp(back.data(), odd.data(), 16), 0);
    Status s = decodeDepthPng(png.data(), png.size(), "d.png", 3, 2, &back);
    EXPECT_NE(s.message.find("d.png: a depth file must be 3x2"), std::string::npos) << s.message;
    EXPECT_FALSE(encodeDepthPng(3, 2, odd, &png).ok());
}
