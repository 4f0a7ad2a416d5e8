// tests/formats/png_test.cpp: PNG I/O (formats/src/png_io.cpp): 8/16-bit round trips through
// straight alpha, rounding (never truncation), premultiplication, and hostile files.
#include "test_util.h"

#include <ibvr/formats/rayslices.h>

#include <gtest/gtest.h>
#include <zlib.h>

#include <cmath>
#include <filesystem>

using namespace ibvr::formats;

namespace {

// An image whose straight values are exact multiples of 1/max, premultiplied in float.
ImageRGBA exactImage(uint32_t w, uint32_t h, uint32_t max) {
    ImageRGBA img;
    img.width = w;
    img.height = h;
    img.rgba.resize(size_t(w) * h * 4);
    for (size_t i = 0; i < size_t(w) * h; ++i) {
        const float a = float((i * 37 + 11) % (max + 1)) / float(max);
        for (int c = 0; c < 3; ++c) img.rgba[i * 4 + size_t(c)] = float((i * 53 + size_t(c) * 101) % (max + 1)) / float(max) * a;
        img.rgba[i * 4 + 3] = a;
    }
    return img;
}

ImageRGBA onePixel(float r, float g, float b, float a) {
    ImageRGBA img;
    img.width = img.height = 1;
    img.rgba = {r, g, b, a};
    return img;
}

ImageRGBA roundTrip(const ImageRGBA& img, int bits) {
    std::vector<uint8_t> bytes;
    Status s = encodePngRGBA(img, bits, &bytes);
    EXPECT_TRUE(s.ok()) << s.message;
    ImageRGBA out;
    s = readPngRGBAMemory(bytes.data(), bytes.size(), "t.png", &out);
    EXPECT_TRUE(s.ok()) << s.message;
    return out;
}

void putU32BE(std::vector<uint8_t>* v, uint32_t x) {
    for (int i = 3; i >= 0; --i) v->push_back(uint8_t(x >> (8 * i)));
}

// A PNG holding just signature + IHDR with the given size (valid CRC) and an empty IEND.
std::vector<uint8_t> headerOnlyPng(uint32_t w, uint32_t h) {
    std::vector<uint8_t> png = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1A, '\n'};
    std::vector<uint8_t> chunk = {'I', 'H', 'D', 'R'};
    putU32BE(&chunk, w);
    putU32BE(&chunk, h);
    chunk.insert(chunk.end(), {8, 6, 0, 0, 0});
    putU32BE(&png, 13);
    png.insert(png.end(), chunk.begin(), chunk.end());
    putU32BE(&png, uint32_t(crc32(0, chunk.data(), uInt(chunk.size()))));
    const uint8_t iend[] = {'I', 'E', 'N', 'D'};
    putU32BE(&png, 0);
    png.insert(png.end(), iend, iend + 4);
    putU32BE(&png, uint32_t(crc32(0, iend, 4)));
    return png;
}

} // namespace

TEST(Png, RoundTrip8BitIsExactForRepresentableValues) {
    const ImageRGBA in = exactImage(13, 7, 255);
    const ImageRGBA out = roundTrip(in, 8);
    ASSERT_EQ(out.width, 13u);
    ASSERT_EQ(out.height, 7u);
    for (size_t i = 0; i < in.rgba.size(); ++i) ASSERT_NEAR(out.rgba[i], in.rgba[i], 1e-6f) << i;
}

TEST(Png, RoundTrip16BitIsExactForRepresentableValues) {
    const ImageRGBA in = exactImage(9, 5, 65535);
    const ImageRGBA out = roundTrip(in, 16);
    for (size_t i = 0; i < in.rgba.size(); ++i) ASSERT_NEAR(out.rgba[i], in.rgba[i], 1e-7f) << i;
}

TEST(Png, SixteenBitsKeepWhatEightBitsLose) {
    const ImageRGBA in = onePixel(0.3f, 0.1234f, 0.9f, 1.0f);
    const ImageRGBA o8 = roundTrip(in, 8), o16 = roundTrip(in, 16);
    EXPECT_GT(std::fabs(o8.rgba[1] - 0.1234f), 1e-4f);
    EXPECT_NEAR(o16.rgba[1], 0.1234f, 0.5f / 65535.0f + 1e-7f);
}

TEST(Png, WritingRoundsAndNeverTruncates) {
    // 0.7/255 rounds up to 1 (truncation would give 0); 0.4/255 rounds down to 0; 254.5/255 -> 255.
    ImageRGBA out = roundTrip(onePixel(0.7f / 255, 0.4f / 255, 254.6f / 255, 1.0f), 8);
    EXPECT_FLOAT_EQ(out.rgba[0] * 255, 1.0f);
    EXPECT_FLOAT_EQ(out.rgba[1] * 255, 0.0f);
    EXPECT_FLOAT_EQ(out.rgba[2] * 255, 255.0f);
    out = roundTrip(onePixel(0.7f / 65535, 0.2f / 65535, 1.0f, 1.0f), 16);
    EXPECT_FLOAT_EQ(out.rgba[0] * 65535, 1.0f);
    EXPECT_FLOAT_EQ(out.rgba[1] * 65535, 0.0f);
    // Alpha rounds the same way.
    out = roundTrip(onePixel(0, 0, 0, 0.6f / 255), 8);
    EXPECT_FLOAT_EQ(out.rgba[3] * 255, 1.0f);
}

TEST(Png, FileHoldsStraightAlphaMemoryHoldsPremultiplied) {
    // Premultiplied (0.25, 0, 0, 0.5) is straight red 0.5: the file stores 128 (0.5*255 rounded).
    std::vector<uint8_t> bytes;
    ASSERT_TRUE(encodePngRGBA(onePixel(0.25f, 0, 0, 0.5f), 8, &bytes).ok());
    const ImageRGBA out = roundTrip(onePixel(0.25f, 0, 0, 0.5f), 8);
    EXPECT_NEAR(out.rgba[0], (128.0f / 255) * (128.0f / 255), 1e-6f);
    EXPECT_NEAR(out.rgba[3], 128.0f / 255, 1e-6f);
}

TEST(Png, OutOfRangeAndNanAreClamped) {
    const ImageRGBA out = roundTrip(onePixel(NAN, 2.0f, -1.0f, 1.5f), 8);
    EXPECT_EQ(out.rgba[0], 0.0f);
    EXPECT_EQ(out.rgba[1], 1.0f);
    EXPECT_EQ(out.rgba[2], 0.0f);
    EXPECT_EQ(out.rgba[3], 1.0f);
    const ImageRGBA zero = roundTrip(onePixel(0.5f, 0.5f, 0.5f, 0.0f), 8);
    for (float v : zero.rgba) EXPECT_EQ(v, 0.0f);
}

TEST(Png, WriteOverCompositesAndReadsBackOpaque) {
    const std::string dir = ibvr::test::makeTempDir("png_over");
    const float bg[3] = {1.0f, 0.0f, 0.5f};
    ASSERT_TRUE(writePngOver(dir + "/o.png", onePixel(0.25f, 0.25f, 0.0f, 0.5f), bg).ok());
    ImageRGBA out;
    Status s = readPngRGBA(dir + "/o.png", &out);
    ASSERT_TRUE(s.ok()) << s.message;
    EXPECT_NEAR(out.rgba[0], 191.0f / 255, 1e-6f);  // 0.25 + 0.5*1 = 0.75 -> 191.25 -> 191
    EXPECT_NEAR(out.rgba[1], 64.0f / 255, 1e-6f);   // 0.25 -> 63.75 -> 64
    EXPECT_NEAR(out.rgba[2], 64.0f / 255, 1e-6f);   // 0.25 -> 64
    EXPECT_EQ(out.rgba[3], 1.0f);                   // RGB file: opaque
}

TEST(Png, WriteAndReadFile) {
    const std::string dir = ibvr::test::makeTempDir("png_file");
    const ImageRGBA in = exactImage(4, 3, 255);
    ASSERT_TRUE(writePngRGBA(dir + "/a.png", in, 8).ok());
    ImageRGBA out;
    ASSERT_TRUE(readPngRGBA(dir + "/a.png", &out).ok());
    EXPECT_EQ(out.width, 4u);
    size_t files = 0;
    for (const auto& e : std::filesystem::directory_iterator(dir)) (void)e, ++files;
    EXPECT_EQ(files, 1u) << "temporary left behind";
    Status s = readPngRGBA(dir + "/missing.png", &out);
    EXPECT_FALSE(s.ok());
    EXPECT_NE(s.message.find("missing.png"), std::string::npos);
}

TEST(Png, WriterRejectsBadInput) {
    ImageRGBA img = onePixel(0, 0, 0, 1);
    std::vector<uint8_t> bytes;
    EXPECT_FALSE(encodePngRGBA(img, 12, &bytes).ok());
    img.rgba.pop_back();
    EXPECT_FALSE(encodePngRGBA(img, 8, &bytes).ok());
    ImageRGBA empty;
    EXPECT_FALSE(encodePngRGBA(empty, 8, &bytes).ok());
}

TEST(Png, HostileFilesAreRejectedWithoutCrashing) {
    ImageRGBA out;
    std::vector<uint8_t> bytes;
    ASSERT_TRUE(encodePngRGBA(exactImage(16, 16, 255), 8, &bytes).ok());
    for (size_t n = 0; n < bytes.size(); n += 7) {
        Status s = readPngRGBAMemory(bytes.data(), n, "t.png", &out);
        ASSERT_FALSE(s.ok()) << "truncated at " << n;
        ASSERT_EQ(s.message.rfind("t.png: ", 0), 0u) << s.message;
    }
    std::vector<uint8_t> bad = bytes;
    bad[1] = 'Q';
    EXPECT_NE(readPngRGBAMemory(bad.data(), bad.size(), "t.png", &out).message.find("signature"), std::string::npos);
    // Dimensions far beyond the cap: refused from the header, before any allocation.
    std::vector<uint8_t> huge = headerOnlyPng(100000, 100000);
    Status s = readPngRGBAMemory(huge.data(), huge.size(), "t.png", &out);
    EXPECT_NE(s.message.find("t.png: field 'IHDR': 100000x100000 pixels exceed limit"), std::string::npos) << s.message;
    RaySliceLimits small;
    small.max_image_pixels = 100;
    std::vector<uint8_t> mid = headerOnlyPng(20, 20);
    s = readPngRGBAMemory(mid.data(), mid.size(), "t.png", &out, small);
    EXPECT_NE(s.message.find("exceed limit 100"), std::string::npos) << s.message;
    // A header with no image data.
    std::vector<uint8_t> tiny = headerOnlyPng(2, 2);
    EXPECT_FALSE(readPngRGBAMemory(tiny.data(), tiny.size(), "t.png", &out).ok());
}
