// tests/baker/test_volume_shared.cpp: the eight shared real volumes ($IBVR_DATA/volumes) load with
// the dims, type, spacing and value range of MANIFEST.tsv, and their decoded voxels, written back
// in the file's type, hash to the manifest's SHA-256 (so decoding is bit-exact).
#include <ibvr/baker/volume.h>

#include "test_util.h"

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace {

using namespace ibvr::baker;

// Compact SHA-256 (FIPS 180-4), enough to check decoded payloads against the manifest.
class Sha256 {
public:
    void update(const uint8_t* p, size_t n) {
        m_len += n;
        while (n > 0) {
            size_t k = std::min(n, size_t(64) - m_fill);
            std::memcpy(m_block + m_fill, p, k);
            m_fill += k, p += k, n -= k;
            if (m_fill == 64) compress(), m_fill = 0;
        }
    }
    std::string hex() {
        uint64_t bits = m_len * 8;
        uint8_t pad = 0x80;
        update(&pad, 1);
        uint8_t zero = 0;
        while (m_fill != 56) update(&zero, 1);
        uint8_t len[8];
        for (int i = 0; i < 8; ++i) len[i] = uint8_t(bits >> (56 - 8 * i));
        update(len, 8);
        std::string s;
        char buf[9];
        for (uint32_t h : m_h) std::snprintf(buf, sizeof buf, "%08x", h), s += buf;
        return s;
    }

private:
    static uint32_t rotr(uint32_t x, int n) { return (x >> n) | (x << (32 - n)); }
    void compress() {
        static const uint32_t k[64] = {
            0x428a2f98, 0x71374491, 0xb5c0fbcf, 0xe9b5dba5, 0x3956c25b, 0x59f111f1, 0x923f82a4, 0xab1c5ed5,
            0xd807aa98, 0x12835b01, 0x243185be, 0x550c7dc3, 0x72be5d74, 0x80deb1fe, 0x9bdc06a7, 0xc19bf174,
            0xe49b69c1, 0xefbe4786, 0x0fc19dc6, 0x240ca1cc, 0x2de92c6f, 0x4a7484aa, 0x5cb0a9dc, 0x76f988da,
            0x983e5152, 0xa831c66d, 0xb00327c8, 0xbf597fc7, 0xc6e00bf3, 0xd5a79147, 0x06ca6351, 0x14292967,
            0x27b70a85, 0x2e1b2138, 0x4d2c6dfc, 0x53380d13, 0x650a7354, 0x766a0abb, 0x81c2c92e, 0x92722c85,
            0xa2bfe8a1, 0xa81a664b, 0xc24b8b70, 0xc76c51a3, 0xd192e819, 0xd6990624, 0xf40e3585, 0x106aa070,
            0x19a4c116, 0x1e376c08, 0x2748774c, 0x34b0bcb5, 0x391c0cb3, 0x4ed8aa4a, 0x5b9cca4f, 0x682e6ff3,
            0x748f82ee, 0x78a5636f, 0x84c87814, 0x8cc70208, 0x90befffa, 0xa4506ceb, 0xbef9a3f7, 0xc67178f2};
        uint32_t w[64];
        for (int i = 0; i < 16; ++i)
            w[i] = uint32_t(m_block[4 * i]) << 24 | uint32_t(m_block[4 * i + 1]) << 16 |
                   uint32_t(m_block[4 * i + 2]) << 8 | m_block[4 * i + 3];
        for (int i = 16; i < 64; ++i) {
            uint32_t s0 = rotr(w[i - 15], 7) ^ rotr(w[i - 15], 18) ^ (w[i - 15] >> 3);
            uint32_t s1 = rotr(w[i - 2], 17) ^ rotr(w[i - 2], 19) ^ (w[i - 2] >> 10);
            w[i] = w[i - 16] + s0 + w[i - 7] + s1;
        }
        uint32_t a = m_h[0], b = m_h[1], c = m_h[2], d = m_h[3], e = m_h[4], f = m_h[5], g = m_h[6], h = m_h[7];
        for (int i = 0; i < 64; ++i) {
            uint32_t t1 = h + (rotr(e, 6) ^ rotr(e, 11) ^ rotr(e, 25)) + ((e & f) ^ (~e & g)) + k[i] + w[i];
            uint32_t t2 = (rotr(a, 2) ^ rotr(a, 13) ^ rotr(a, 22)) + ((a & b) ^ (a & c) ^ (b & c));
            h = g, g = f, f = e, e = d + t1, d = c, c = b, b = a, a = t1 + t2;
        }
        m_h[0] += a, m_h[1] += b, m_h[2] += c, m_h[3] += d, m_h[4] += e, m_h[5] += f, m_h[6] += g, m_h[7] += h;
    }
    uint32_t m_h[8] = {0x6a09e667, 0xbb67ae85, 0x3c6ef372, 0xa54ff53a, 0x510e527f, 0x9b05688c, 0x1f83d9ab, 0x5be0cd19};
    uint8_t m_block[64] = {};
    size_t m_fill = 0;
    uint64_t m_len = 0;
};

TEST(Sha256, KnownVectors) {
    Sha256 a;
    EXPECT_EQ(a.hex(), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
    Sha256 b;
    b.update(reinterpret_cast<const uint8_t*>("abc"), 3);
    EXPECT_EQ(b.hex(), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
}

// The decoded voxels written back little-endian in `type`, hashed.
std::string voxelSha(const Volume& v, ScalarType type) {
    Sha256 h;
    std::vector<uint8_t> buf;
    const auto& d = v.info().dims;
    std::vector<float> plane(size_t(d[0] * d[1]));
    for (int64_t z = 0; z < d[2]; ++z) {
        EXPECT_TRUE(v.readBox(0, 0, z, d[0], d[1], 1, plane.data()).ok());
        for (float f : plane) {
            uint8_t b[4];
            size_t n = scalarTypeSize(type);
            switch (type) {
                case ScalarType::UInt8: b[0] = uint8_t(f); break;
                case ScalarType::Int16: {
                    int16_t s = int16_t(f);
                    std::memcpy(b, &s, 2);
                    break;
                }
                case ScalarType::Float32: std::memcpy(b, &f, 4); break;
                default: ADD_FAILURE() << "manifest type not handled"; return {};
            }
            buf.insert(buf.end(), b, b + n);
            if (buf.size() >= (1u << 20)) h.update(buf.data(), buf.size()), buf.clear();
        }
    }
    h.update(buf.data(), buf.size());
    return h.hex();
}

struct ManifestRow {
    std::string file, type, sha;
    std::array<int64_t, 3> dims;
    std::array<double, 3> spacing;
    double min, max;
};

std::vector<ManifestRow> readManifest(const std::string& path) {
    std::vector<ManifestRow> rows;
    std::ifstream f(path);
    std::string line;
    while (std::getline(f, line)) {
        if (line.empty() || line[0] == '#' || line.rfind("file\t", 0) == 0) continue;
        std::vector<std::string> col;
        std::stringstream ss(line);
        std::string c;
        while (std::getline(ss, c, '\t')) col.push_back(c);
        if (col.size() < 8) continue;
        ManifestRow r;
        r.file = col[0];
        std::stringstream d(col[1]), s(col[3]);
        d >> r.dims[0] >> r.dims[1] >> r.dims[2];
        s >> r.spacing[0] >> r.spacing[1] >> r.spacing[2];
        r.type = col[2];
        r.min = std::stod(col[5]);
        r.max = std::stod(col[6]);
        r.sha = col[7];
        rows.push_back(r);
    }
    return rows;
}

TEST(SharedVolumes, MatchManifest) {
    IBVR_REQUIRE_VOLUME(any, "ct_head_headsq_64x64x93_int16.nrrd");
    const std::string manifest = any.substr(0, any.find_last_of('/')) + "/MANIFEST.tsv";
    auto rows = readManifest(manifest);
    ASSERT_EQ(rows.size(), 8u) << manifest;
    for (const ManifestRow& r : rows) {
        SCOPED_TRACE(r.file);
        std::string path = ibvr::test::dataVolume(r.file);
        ASSERT_FALSE(path.empty());
        std::unique_ptr<Volume> v;
        Status s = loadVolume(path, &v);
        ASSERT_TRUE(s.ok()) << s.message;
        const VolumeInfo& info = v->info();
        EXPECT_EQ(info.dims, r.dims);
        for (int a = 0; a < 3; ++a) EXPECT_NEAR(info.spacing[a], r.spacing[a], 1e-9 * r.spacing[a]);
        EXPECT_NEAR(info.value_min, r.min, 1e-4 * std::max(1.0, std::fabs(r.max)));
        EXPECT_NEAR(info.value_max, r.max, 1e-4 * std::max(1.0, std::fabs(r.max)));
        ScalarType t;
        ASSERT_TRUE(parseScalarTypeName(r.type, &t));
        EXPECT_EQ(info.source_type, t);
        // No origin in these files: the box is centred on the world origin.
        for (int a = 0; a < 3; ++a) EXPECT_NEAR(info.boxMin()[a] + info.boxMax()[a], 0.0, 1e-9);
        EXPECT_EQ(voxelSha(*v, t), r.sha);
    }
}

}  // namespace
