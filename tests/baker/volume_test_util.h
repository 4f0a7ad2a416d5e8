// tests/baker/volume_test_util.h: helpers for the volume-reader tests: typed payload bytes in either
// byte order, gzip/zlib compression, NIfTI-1 header assembly, and every voxel of a volume through
// readBox (the only way in: a loaded volume may be mapped, cached or in memory).
#pragma once

#include <ibvr/baker/volume.h>

#include <gtest/gtest.h>

#include <zlib.h>

#include <cstdint>
#include <cstring>
#include <stdexcept>
#include <string>
#include <vector>

namespace ibvr::test {

inline std::vector<float> allVoxels(const baker::Volume& v) {
    const auto& d = v.info().dims;
    std::vector<float> out(size_t(v.info().voxelCount()));
    const baker::Status s = v.readBox(0, 0, 0, d[0], d[1], d[2], out.data());
    EXPECT_TRUE(s.ok()) << s.message;
    return out;
}

// Little- or big-endian bytes of value v stored as T.
template <typename T>
std::string valueBytes(T v, bool big_endian) {
    std::string b(sizeof(T), '\0');
    std::memcpy(b.data(), &v, sizeof(T));
    if (big_endian) std::string(b.rbegin(), b.rend()).swap(b);  // tests run on little-endian hosts
    return b;
}

// The payload of an nx x ny x nz grid of type t (x fastest), voxel (i, j, k) = value(i, j, k) cast to t.
template <typename Value>
std::string typedPayload(baker::ScalarType t, bool big_endian, int64_t nx, int64_t ny, int64_t nz, Value value) {
    using baker::ScalarType;
    std::string out;
    for (int64_t k = 0; k < nz; ++k)
        for (int64_t j = 0; j < ny; ++j)
            for (int64_t i = 0; i < nx; ++i) {
                const double v = value(i, j, k);
                switch (t) {
                    case ScalarType::Int8: out += valueBytes(int8_t(v), big_endian); break;
                    case ScalarType::UInt8: out += valueBytes(uint8_t(v), big_endian); break;
                    case ScalarType::Int16: out += valueBytes(int16_t(v), big_endian); break;
                    case ScalarType::UInt16: out += valueBytes(uint16_t(v), big_endian); break;
                    case ScalarType::Int32: out += valueBytes(int32_t(v), big_endian); break;
                    case ScalarType::UInt32: out += valueBytes(uint32_t(v), big_endian); break;
                    case ScalarType::Float32: out += valueBytes(float(v), big_endian); break;
                    case ScalarType::Float64: out += valueBytes(double(v), big_endian); break;
                }
            }
    return out;
}

// gzip (wrapper = 31) or zlib (wrapper = 15) compression of `raw`.
inline std::string compress(const std::string& raw, int window_bits = 31) {
    z_stream zs{};
    if (deflateInit2(&zs, 6, Z_DEFLATED, window_bits, 8, Z_DEFAULT_STRATEGY) != Z_OK) throw std::runtime_error("zlib");
    std::string out(deflateBound(&zs, uLong(raw.size())) + 64, '\0');
    zs.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(raw.data()));
    zs.avail_in = uInt(raw.size());
    zs.next_out = reinterpret_cast<Bytef*>(out.data());
    zs.avail_out = uInt(out.size());
    if (deflate(&zs, Z_FINISH) != Z_STREAM_END) throw std::runtime_error("zlib");
    out.resize(zs.total_out);
    deflateEnd(&zs);
    return out;
}

// A NIfTI-1 header (348 bytes) + 4 extension bytes for "n+1" files, little or big endian.
struct NiftiHeader {
    int16_t dim[8] = {3, 4, 3, 2, 1, 1, 1, 1};
    int16_t datatype = 2, bitpix = 8;
    float pixdim[8] = {1, 1, 1, 1, 1, 1, 1, 1};
    float vox_offset = 352;
    float scl_slope = 0, scl_inter = 0;
    int16_t qform_code = 0, sform_code = 0;
    float quatern[3] = {0, 0, 0}, qoffset[3] = {0, 0, 0};
    float srow[3][4] = {{1, 0, 0, 0}, {0, 1, 0, 0}, {0, 0, 1, 0}};
    const char* magic = "n+1";

    std::string bytes(bool big_endian) const {
        std::string h(352, '\0');
        auto put = [&](size_t off, auto v) {
            std::string b = valueBytes(v, big_endian);
            std::memcpy(h.data() + off, b.data(), b.size());
        };
        put(0, int32_t(348));
        for (int i = 0; i < 8; ++i) put(size_t(40 + 2 * i), dim[i]);
        put(70, datatype);
        put(72, bitpix);
        for (int i = 0; i < 8; ++i) put(size_t(76 + 4 * i), pixdim[i]);
        put(108, vox_offset);
        put(112, scl_slope);
        put(116, scl_inter);
        put(252, qform_code);
        put(254, sform_code);
        for (int i = 0; i < 3; ++i) put(size_t(256 + 4 * i), quatern[i]);
        for (int i = 0; i < 3; ++i) put(size_t(268 + 4 * i), qoffset[i]);
        for (int r = 0; r < 3; ++r)
            for (int c = 0; c < 4; ++c) put(size_t(280 + 16 * r + 4 * c), srow[r][c]);
        std::memcpy(h.data() + 344, magic, std::strlen(magic) + 1);
        return h;
    }
};

}  // namespace ibvr::test
