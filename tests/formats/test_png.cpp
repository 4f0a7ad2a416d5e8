// tests/formats/test_png.cpp: PNG I/O (formats/src/png_io.cpp): 8/16-bit round trips through
// straight alpha, rounding (never truncation), premultiplication, and hostile files.
#include "test_util.h"

#include <ibvr/formats/rayslices.h>

#include <gtest/gtest.h>
#include <zlib.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <set>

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
        for (int c = 0; c < 3; ++c)
            img.rgba[i * 4 + size_t(c)] = float((i * 53 + size_t(c) * 101) % (max + 1)) / float(max) * a;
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

// A PNG holding signature + IHDR with the given size (valid CRC), an IDAT with `idat` when that is
// not empty, and an empty IEND.
std::vector<uint8_t> headerOnlyPng(uint32_t w, uint32_t h, const std::vector<uint8_t>& idat = {}) {
    std::vector<uint8_t> png = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1A, '\n'};
    std::vector<uint8_t> chunk = {'I', 'H', 'D', 'R'};
    putU32BE(&chunk, w);
    putU32BE(&chunk, h);
    chunk.insert(chunk.end(), {8, 6, 0, 0, 0});
    putU32BE(&png, 13);
    png.insert(png.end(), chunk.begin(), chunk.end());
    putU32BE(&png, uint32_t(crc32(0, chunk.data(), uInt(chunk.size()))));
    if (!idat.empty()) {
        std::vector<uint8_t> body = {'I', 'D', 'A', 'T'};
        body.insert(body.end(), idat.begin(), idat.end());
        putU32BE(&png, uint32_t(idat.size()));
        png.insert(png.end(), body.begin(), body.end());
        putU32BE(&png, uint32_t(crc32(0, body.data(), uInt(body.size()))));
    }
    const uint8_t iend[] = {'I', 'E', 'N', 'D'};
    putU32BE(&png, 0);
    png.insert(png.end(), iend, iend + 4);
    putU32BE(&png, uint32_t(crc32(0, iend, 4)));
    return png;
}

}  // namespace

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
    // Within the cap, but a few dozen bytes cannot inflate to 8000x8000 pixels (deflate's 1032:1): refused
    // before a 256 MB buffer is allocated for them.
    std::vector<uint8_t> zeros(64, 0), z(128);
    uLongf zn = uLongf(z.size());
    ASSERT_EQ(compress2(z.data(), &zn, zeros.data(), uLong(zeros.size()), 9), Z_OK);
    z.resize(zn);
    std::vector<uint8_t> claims = headerOnlyPng(8000, 8000, z);
    s = readPngRGBAMemory(claims.data(), claims.size(), "t.png", &out);
    EXPECT_NE(
        s.message.find("t.png: field 'IDAT': " + std::to_string(claims.size()) + " bytes cannot hold 8000x8000 pixels"),
        std::string::npos)
        << s.message;
}

// ---- Fast decode path (libdeflate) against libpng, PngSamples, fast writing ----------------------
namespace {

// Noisy premultiplied content with smooth and flat parts, so libpng's adaptive writer uses every
// row filter type.
ImageRGBA mixedImage(uint32_t w, uint32_t h) {
    ImageRGBA img;
    img.width = w;
    img.height = h;
    img.rgba.resize(size_t(w) * h * 4);
    uint32_t seed = 12345;
    for (uint32_t y = 0; y < h; ++y)
        for (uint32_t x = 0; x < w; ++x) {
            seed = seed * 1664525u + 1013904223u;
            const float noise = float(seed >> 8) / float(1u << 24);
            const float a = y < h / 4 ? 0.0f : (y < h / 2 ? float(x) / float(w) : noise);
            float* p = &img.rgba[(size_t(y) * w + x) * 4];
            p[0] = a * (y % 3 == 0 ? noise : 0.5f);
            p[1] = a * float(y) / float(h);
            p[2] = a * (x % 2 ? 1.0f : noise);
            p[3] = a;
        }
    return img;
}

// The same PNG with a PLTE chunk (a suggested palette, allowed for RGBA) after IHDR: the fast path
// hands files with critical chunks other than IHDR/IDAT/IEND to libpng, which ignores it.
std::vector<uint8_t> withPalette(const std::vector<uint8_t>& png) {
    std::vector<uint8_t> out(png.begin(), png.begin() + 8 + 25);
    std::vector<uint8_t> chunk = {'P', 'L', 'T', 'E', 10, 20, 30};
    putU32BE(&out, 3);
    out.insert(out.end(), chunk.begin(), chunk.end());
    putU32BE(&out, uint32_t(crc32(0, chunk.data(), uInt(chunk.size()))));
    out.insert(out.end(), png.begin() + 8 + 25, png.end());
    return out;
}

}  // namespace

TEST(Png, FastPathDecodesExactlyWhatLibpngDecodes) {
    for (int bits : {8, 16})
        for (int level : {kPngSmall, kPngFast}) {
            std::vector<uint8_t> bytes;
            ASSERT_TRUE(encodePngRGBA(mixedImage(37, 29), bits, &bytes, level).ok());
            const std::vector<uint8_t> slow = withPalette(bytes);
            PngSamples a, b;
            ASSERT_TRUE(readPngSamplesMemory(bytes.data(), bytes.size(), "fast.png", &a).ok());
            Status s = readPngSamplesMemory(slow.data(), slow.size(), "slow.png", &b);
            ASSERT_TRUE(s.ok()) << s.message;
            EXPECT_EQ(a.width, 37u);
            EXPECT_EQ(a.height, 29u);
            EXPECT_EQ(a.bits, bits);
            EXPECT_EQ(b.bits, bits);
            if (bits == 8) {
                EXPECT_EQ(a.rgba8, b.rgba8) << "level " << level;
            } else {
                EXPECT_EQ(a.rgba16, b.rgba16) << "level " << level;
            }
            ImageRGBA fa, fb;
            ASSERT_TRUE(readPngRGBAMemory(bytes.data(), bytes.size(), "fast.png", &fa).ok());
            ASSERT_TRUE(readPngRGBAMemory(slow.data(), slow.size(), "slow.png", &fb).ok());
            EXPECT_EQ(fa.rgba, fb.rgba);
        }
}

TEST(Png, SamplesConvertBitForBitAsReadPngRGBA) {
    for (int bits : {8, 16}) {
        std::vector<uint8_t> bytes;
        ASSERT_TRUE(encodePngRGBA(mixedImage(16, 12), bits, &bytes).ok());
        PngSamples samples;
        ImageRGBA img;
        ASSERT_TRUE(readPngSamplesMemory(bytes.data(), bytes.size(), "t.png", &samples).ok());
        ASSERT_TRUE(readPngRGBAMemory(bytes.data(), bytes.size(), "t.png", &img).ok());
        for (size_t i = 0; i < size_t(16) * 12; ++i) {
            float p[4];
            samples.premultiplied(i, p);
            for (int c = 0; c < 4; ++c) ASSERT_EQ(p[c], img.rgba[i * 4 + size_t(c)]) << i;
        }
    }
}

TEST(Png, ReusedSamplesFollowTheFile) {
    std::vector<uint8_t> big, small;
    ASSERT_TRUE(encodePngRGBA(mixedImage(20, 20), 16, &big).ok());
    ASSERT_TRUE(encodePngRGBA(exactImage(3, 2, 255), 8, &small).ok());
    PngSamples s;
    ASSERT_TRUE(readPngSamplesMemory(big.data(), big.size(), "big.png", &s).ok());
    ASSERT_TRUE(readPngSamplesMemory(small.data(), small.size(), "small.png", &s).ok());
    EXPECT_EQ(s.width, 3u);
    EXPECT_EQ(s.height, 2u);
    EXPECT_EQ(s.bits, 8);
    EXPECT_EQ(s.rgba8.size(), size_t(3 * 2 * 4));
}

TEST(Png, FastPathRefusesWhatLibpngRefuses) {
    std::vector<uint8_t> bytes;
    ASSERT_TRUE(encodePngRGBA(mixedImage(24, 24), 8, &bytes).ok());
    PngSamples out;
    // A flipped bit inside IDAT: the chunk CRC no longer matches (libpng's error, not a wrong image).
    size_t idat = 8;
    while (std::memcmp(bytes.data() + idat + 4, "IDAT", 4) != 0)
        idat += 12 + ((size_t(bytes[idat]) << 24) | (size_t(bytes[idat + 1]) << 16) | (size_t(bytes[idat + 2]) << 8) |
                      bytes[idat + 3]);
    std::vector<uint8_t> bad = bytes;
    bad[idat + 8 + 5] ^= 0x10;
    Status s = readPngSamplesMemory(bad.data(), bad.size(), "bad.png", &out);
    EXPECT_FALSE(s.ok());
    EXPECT_NE(s.message.find("bad.png"), std::string::npos) << s.message;
    // Every truncation fails and names the file.
    for (size_t n = 0; n < bytes.size(); n += 7) {
        s = readPngSamplesMemory(bytes.data(), n, "cut.png", &out);
        EXPECT_FALSE(s.ok()) << n;
    }
    // Limits hold on the fast path too.
    RaySliceLimits tiny;
    tiny.max_image_pixels = 100;
    s = readPngSamplesMemory(bytes.data(), bytes.size(), "big.png", &out, tiny);
    EXPECT_FALSE(s.ok());
    EXPECT_NE(s.message.find("exceed"), std::string::npos) << s.message;
}

TEST(Png, FastWritingKeepsThePixels) {
    const ImageRGBA img = mixedImage(40, 30);
    std::vector<uint8_t> small, fast;
    ASSERT_TRUE(encodePngRGBA(img, 8, &small, kPngSmall).ok());
    ASSERT_TRUE(encodePngRGBA(img, 8, &fast, kPngFast).ok());
    EXPECT_NE(small, fast);
    ImageRGBA a, b;
    ASSERT_TRUE(readPngRGBAMemory(small.data(), small.size(), "a.png", &a).ok());
    ASSERT_TRUE(readPngRGBAMemory(fast.data(), fast.size(), "b.png", &b).ok());
    EXPECT_EQ(a.rgba, b.rgba);
    EXPECT_FALSE(encodePngRGBA(img, 8, &fast, 10).ok());
}

// The writer's row filters (png_io.cpp): kPngSmall picks per row, so mixed content uses several
// types, every one of which libpng must undo to the same pixels; kPngFast uses Up throughout.
TEST(Png, WriterFiltersAreValidForLibpng) {
    auto filterTypes = [](const std::vector<uint8_t>& png, uint32_t w, uint32_t h, size_t bpp) {
        std::vector<uint8_t> z;
        for (size_t at = 8; at + 12 <= png.size();) {
            const size_t len =
                (size_t(png[at]) << 24) | (size_t(png[at + 1]) << 16) | (size_t(png[at + 2]) << 8) | png[at + 3];
            if (std::memcmp(png.data() + at + 4, "IDAT", 4) == 0)
                z.insert(z.end(), png.begin() + long(at + 8), png.begin() + long(at + 8 + len));
            at += 12 + len;
        }
        std::vector<uint8_t> raw(size_t(h) * (1 + w * bpp));
        uLongf n = uLongf(raw.size());
        EXPECT_EQ(uncompress(raw.data(), &n, z.data(), uLong(z.size())), Z_OK);
        std::set<int> types;
        for (uint32_t y = 0; y < h; ++y) types.insert(raw[size_t(y) * (1 + w * bpp)]);
        return types;
    };
    for (int bits : {8, 16}) {
        const ImageRGBA img = mixedImage(64, 48);
        std::vector<uint8_t> small, fast;
        ASSERT_TRUE(encodePngRGBA(img, bits, &small, kPngSmall).ok());
        ASSERT_TRUE(encodePngRGBA(img, bits, &fast, kPngFast).ok());
        const size_t bpp = size_t(bits / 8) * 4;
        EXPECT_GE(filterTypes(small, 64, 48, bpp).size(), 3u) << bits;
        EXPECT_EQ(filterTypes(fast, 64, 48, bpp), (std::set<int>{2})) << bits;
        for (const auto* bytes : {&small, &fast}) {
            const std::vector<uint8_t> slow = withPalette(*bytes);  // decoded by libpng
            ImageRGBA a, b;
            ASSERT_TRUE(readPngRGBAMemory(slow.data(), slow.size(), "libpng.png", &a).ok());
            ASSERT_TRUE(readPngRGBAMemory(bytes->data(), bytes->size(), "fast.png", &b).ok());
            EXPECT_EQ(a.rgba, b.rgba);
        }
    }
}

// encodePngSamples writes data samples verbatim (no straight-alpha conversion): colour under a
// zero alpha survives, at 8 and 16 bits.
TEST(Png, SamplesAreWrittenVerbatim) {
    PngSamples s8;
    s8.width = 3;
    s8.height = 2;
    s8.bits = 8;
    s8.rgba8 = {1, 2, 3, 0, 255, 0, 7, 9, 10, 20, 30, 40, 0, 0, 0, 0, 200, 100, 50, 0, 9, 8, 7, 255};
    std::vector<uint8_t> bytes;
    ASSERT_TRUE(encodePngSamples(s8, &bytes).ok());
    PngSamples back;
    ASSERT_TRUE(readPngSamplesMemory(bytes.data(), bytes.size(), "s8.png", &back).ok());
    EXPECT_EQ(back.bits, 8);
    EXPECT_EQ(back.rgba8, s8.rgba8);
    PngSamples s16 = s8;
    s16.bits = 16;
    s16.rgba16.assign(s8.rgba8.begin(), s8.rgba8.end());
    s16.rgba16[0] = 65535;
    s16.rgba16[3] = 258;
    ASSERT_TRUE(encodePngSamples(s16, &bytes, kPngSmall).ok());
    ASSERT_TRUE(readPngSamplesMemory(bytes.data(), bytes.size(), "s16.png", &back).ok());
    EXPECT_EQ(back.bits, 16);
    EXPECT_EQ(back.rgba16, s16.rgba16);
    s8.rgba8.pop_back();
    EXPECT_FALSE(encodePngSamples(s8, &bytes).ok());
}
