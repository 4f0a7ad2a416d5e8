// tests/formats/asset_test_util.h: low-level .olf surgery for the format tests. explode() splits a
// valid asset into its sections' decoded payloads, assemble() lays arbitrary sections out with
// correct checksums, so a test can craft a file that passes every checksum yet carries a hostile
// value, and check that the reader's bounds and caps (not its checksums) refuse it.
#pragma once

#include <ibvr/formats/asset.h>
#include <ibvr/formats/asset_reader.h>
#include <ibvr/formats/file_read.h>
#include <ibvr/formats/olf_layout.h>

#include <gtest/gtest.h>
#include <zstd.h>

#include <cstring>
#include <string>
#include <vector>

namespace ibvr::test {

struct RawSection {
    uint32_t type = 0, flags = 0, index = 0;
    std::vector<uint8_t> raw;
};

inline std::vector<RawSection> explode(const std::vector<uint8_t>& file) {
    using namespace formats::layout;
    std::vector<RawSection> out;
    const uint32_t count = loadU32(file.data() + kHdrSectionCount);
    for (uint32_t i = 0; i < count; ++i) {
        const uint8_t* e = file.data() + kHeaderSize + size_t(i) * kEntrySize;
        RawSection s;
        s.type = loadU32(e + kEntType);
        s.flags = loadU32(e + kEntFlags);
        s.index = loadU32(e + kEntIndex);
        s.raw.resize(size_t(loadU64(e + kEntDecodedSize)));
        size_t r = ZSTD_decompress(s.raw.data(), s.raw.size(), file.data() + loadU64(e + kEntOffset),
                                   size_t(loadU64(e + kEntStoredSize)));
        EXPECT_FALSE(ZSTD_isError(r));
        out.push_back(std::move(s));
    }
    return out;
}

// Recomputes the table and header checksums after a test changed header or table fields.
inline void resealHeader(std::vector<uint8_t>* file) {
    using namespace formats::layout;
    const uint32_t count = loadU32(file->data() + kHdrSectionCount);
    const size_t table = std::min<size_t>(size_t(count) * kEntrySize, file->size() - kHeaderSize);
    storeU64(file->data() + kHdrTableChecksum, formats::checksumXxh64(file->data() + kHeaderSize, table));
    storeU64(file->data() + kHdrChecksum, formats::checksumXxh64(file->data(), kHdrChecksum));
}

inline std::vector<uint8_t> assemble(const std::vector<RawSection>& sections, uint16_t minor = 0) {
    using namespace formats::layout;
    std::vector<std::vector<uint8_t>> frames;
    for (const RawSection& s : sections) {
        std::vector<uint8_t> f(ZSTD_compressBound(s.raw.size()));
        ZSTD_CCtx* c = ZSTD_createCCtx();
        ZSTD_CCtx_setParameter(c, ZSTD_c_checksumFlag, 1);
        size_t n = ZSTD_compress2(c, f.data(), f.size(), s.raw.data(), s.raw.size());
        ZSTD_freeCCtx(c);
        EXPECT_FALSE(ZSTD_isError(n));
        f.resize(n);
        frames.push_back(std::move(f));
    }
    uint64_t end = kHeaderSize + sections.size() * kEntrySize;
    std::vector<uint64_t> offsets;
    for (const auto& f : frames) {
        offsets.push_back(alignUp(end));
        end = offsets.back() + f.size();
    }
    std::vector<uint8_t> file(size_t(alignUp(end)), 0);
    std::memcpy(file.data(), kIdentifier, sizeof kIdentifier);
    storeU16(file.data() + kHdrMajor, kMajorVersion);
    storeU16(file.data() + kHdrMinor, minor);
    storeU64(file.data() + kHdrFileSize, file.size());
    storeU32(file.data() + kHdrSectionCount, uint32_t(sections.size()));
    storeU32(file.data() + kHdrEntrySize, uint32_t(kEntrySize));
    for (size_t i = 0; i < sections.size(); ++i) {
        uint8_t* e = file.data() + kHeaderSize + i * kEntrySize;
        storeU32(e + kEntType, sections[i].type);
        storeU32(e + kEntFlags, sections[i].flags);
        storeU64(e + kEntOffset, offsets[i]);
        storeU64(e + kEntStoredSize, frames[i].size());
        storeU64(e + kEntDecodedSize, sections[i].raw.size());
        storeU64(e + kEntChecksum, formats::checksumXxh64(frames[i].data(), frames[i].size()));
        storeU32(e + kEntIndex, sections[i].index);
        std::memcpy(file.data() + offsets[i], frames[i].data(), frames[i].size());
    }
    resealHeader(&file);
    return file;
}

inline RawSection* findSection(std::vector<RawSection>* sections, uint32_t type, uint32_t index = 0) {
    for (RawSection& s : *sections)
        if (s.type == type && s.index == index) return &s;
    ADD_FAILURE() << "no such section";
    return nullptr;
}

inline formats::Status openBytes(const std::vector<uint8_t>& bytes, formats::AssetReader* r,
                                 const formats::AssetLimits& limits = {}) {
    return r->openMemory(bytes.data(), bytes.size(), "x.olf", limits);
}

inline void expectEqual(const formats::AssetData& a, const formats::AssetData& b) {
    EXPECT_EQ(a.metadata_json, b.metadata_json);
    ASSERT_EQ(a.cameras.size(), b.cameras.size());
    for (size_t i = 0; i < a.cameras.size(); ++i) {
        EXPECT_EQ(0, std::memcmp(a.cameras[i].eye, b.cameras[i].eye, sizeof a.cameras[i].eye));
        EXPECT_EQ(0, std::memcmp(a.cameras[i].at, b.cameras[i].at, sizeof a.cameras[i].at));
        EXPECT_EQ(0, std::memcmp(a.cameras[i].up, b.cameras[i].up, sizeof a.cameras[i].up));
        EXPECT_EQ(a.cameras[i].fov_deg, b.cameras[i].fov_deg);
        EXPECT_EQ(a.cameras[i].ortho_height, b.cameras[i].ortho_height);
        EXPECT_EQ(a.cameras[i].width, b.cameras[i].width);
        EXPECT_EQ(a.cameras[i].height, b.cameras[i].height);
    }
    EXPECT_EQ(a.proxy.positions, b.proxy.positions);
    EXPECT_EQ(a.proxy.indices, b.proxy.indices);
    EXPECT_EQ(a.visibility.view_count, b.visibility.view_count);
    EXPECT_EQ(a.visibility.words_per_vertex, b.visibility.words_per_vertex);
    EXPECT_EQ(a.visibility.bits, b.visibility.bits);
    ASSERT_EQ(a.bsp.size(), b.bsp.size());
    for (size_t i = 0; i < a.bsp.size(); ++i) {
        EXPECT_EQ(0, std::memcmp(a.bsp[i].plane, b.bsp[i].plane, sizeof a.bsp[i].plane));
        EXPECT_EQ(a.bsp[i].front, b.bsp[i].front);
        EXPECT_EQ(a.bsp[i].back, b.bsp[i].back);
        EXPECT_EQ(a.bsp[i].first_triangle, b.bsp[i].first_triangle);
        EXPECT_EQ(a.bsp[i].triangle_count, b.bsp[i].triangle_count);
    }
    ASSERT_EQ(a.key_views.size(), b.key_views.size());
    for (size_t i = 0; i < a.key_views.size(); ++i) {
        const auto &x = a.key_views[i], &y = b.key_views[i];
        EXPECT_EQ(x.width, y.width);
        EXPECT_EQ(x.height, y.height);
        EXPECT_EQ(x.crop_x, y.crop_x);
        EXPECT_EQ(x.crop_y, y.crop_y);
        EXPECT_EQ(x.crop_w, y.crop_w);
        EXPECT_EQ(x.crop_h, y.crop_h);
        EXPECT_EQ(x.rgba, y.rgba);
    }
    ASSERT_EQ(a.ray_slices.size(), b.ray_slices.size());
    for (size_t i = 0; i < a.ray_slices.size(); ++i) {
        EXPECT_EQ(a.ray_slices[i].depths, b.ray_slices[i].depths);
        EXPECT_EQ(a.ray_slices[i].rgba, b.ray_slices[i].rgba);
    }
}

}  // namespace ibvr::test
