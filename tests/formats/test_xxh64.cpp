// tests/formats/test_xxh64.cpp: the hand-written XXH64 (formats/src/bytes.cpp) against published
// test vectors and against zstd's own frame checksum (the low 32 bits of XXH64 of the content).
#include <ibvr/formats/file_read.h>
#include <ibvr/formats/olf_layout.h>

#include <gtest/gtest.h>
#include <zstd.h>

#include <string>
#include <vector>

using ibvr::formats::layout::loadU32;

namespace {
uint64_t xxh64(const void* data, size_t size, uint64_t seed = 0) {
    return ibvr::formats::checksumXxh64(data, size, seed);
}
}  // namespace

TEST(Xxh64, ReferenceVectors) {
    EXPECT_EQ(xxh64("", 0), 0xEF46DB3751D8E999ull);
    EXPECT_EQ(xxh64("a", 1), 0xD24EC4F1A98C6E5Bull);
    EXPECT_EQ(xxh64("abc", 3), 0x44BC2CF5AD770999ull);
    const std::string fox = "The quick brown fox jumps over the lazy dog";
    EXPECT_EQ(xxh64(fox.data(), fox.size()), 0x0B242D361FDA71BCull);
}

TEST(Xxh64, SeedChangesTheHash) { EXPECT_NE(xxh64("abc", 3, 0), xxh64("abc", 3, 1)); }

TEST(Xxh64, MatchesZstdFrameChecksumForEveryLengthPath) {
    // Lengths cover the <32-byte path, the stripe loop, and each tail (8-, 4-, 1-byte steps).
    std::vector<uint8_t> data(300);
    for (size_t i = 0; i < data.size(); ++i) data[i] = uint8_t(i * 131 + 7);
    ZSTD_CCtx* c = ZSTD_createCCtx();
    ZSTD_CCtx_setParameter(c, ZSTD_c_checksumFlag, 1);
    for (size_t n = 0; n <= data.size(); ++n) {
        std::vector<uint8_t> frame(ZSTD_compressBound(n));
        size_t r = ZSTD_compress2(c, frame.data(), frame.size(), data.data(), n);
        ASSERT_FALSE(ZSTD_isError(r));
        EXPECT_EQ(loadU32(frame.data() + r - 4), uint32_t(xxh64(data.data(), n))) << "length " << n;
    }
    ZSTD_freeCCtx(c);
}
