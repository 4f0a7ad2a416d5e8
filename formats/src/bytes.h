// formats/src/bytes.h: little-endian load/store helpers, XXH64, and the atomic file write shared by
// every writer in formats/. Private to formats/ (the reader and writer never cast structs onto bytes;
// every field goes through these helpers, so the layout is independent of the host's ABI).
#pragma once

#include <ibvr/formats/asset.h>
#include <ibvr/formats/file_read.h>

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

namespace ibvr::formats::detail {

inline uint16_t loadU16(const uint8_t* p) { return uint16_t(p[0] | (p[1] << 8)); }
inline uint32_t loadU32(const uint8_t* p) {
    return uint32_t(p[0]) | (uint32_t(p[1]) << 8) | (uint32_t(p[2]) << 16) | (uint32_t(p[3]) << 24);
}
inline uint64_t loadU64(const uint8_t* p) { return uint64_t(loadU32(p)) | (uint64_t(loadU32(p + 4)) << 32); }
inline int32_t loadI32(const uint8_t* p) { return int32_t(loadU32(p)); }
inline float loadF32(const uint8_t* p) {
    uint32_t u = loadU32(p);
    float f;
    std::memcpy(&f, &u, 4);
    return f;
}
inline double loadF64(const uint8_t* p) {
    uint64_t u = loadU64(p);
    double d;
    std::memcpy(&d, &u, 8);
    return d;
}

inline void storeU16(uint8_t* p, uint16_t v) {
    p[0] = uint8_t(v);
    p[1] = uint8_t(v >> 8);
}
inline void storeU32(uint8_t* p, uint32_t v) {
    for (int i = 0; i < 4; ++i) p[i] = uint8_t(v >> (8 * i));
}
inline void storeU64(uint8_t* p, uint64_t v) {
    for (int i = 0; i < 8; ++i) p[i] = uint8_t(v >> (8 * i));
}
inline void storeI32(uint8_t* p, int32_t v) { storeU32(p, uint32_t(v)); }
inline void storeF32(uint8_t* p, float f) {
    uint32_t u;
    std::memcpy(&u, &f, 4);
    storeU32(p, u);
}
inline void storeF64(uint8_t* p, double d) {
    uint64_t u;
    std::memcpy(&u, &d, 8);
    storeU64(p, u);
}

// Appends little-endian values to a byte vector (the writer's serialiser).
class ByteWriter {
public:
    explicit ByteWriter(std::vector<uint8_t>* out) : m_out(out) {}
    void u32(uint32_t v) { put(4, [&](uint8_t* p) { storeU32(p, v); }); }
    void u64(uint64_t v) { put(8, [&](uint8_t* p) { storeU64(p, v); }); }
    void i32(int32_t v) { put(4, [&](uint8_t* p) { storeI32(p, v); }); }
    void f32(float v) { put(4, [&](uint8_t* p) { storeF32(p, v); }); }
    void f64(double v) { put(8, [&](uint8_t* p) { storeF64(p, v); }); }
    void bytes(const void* data, size_t size) {
        const uint8_t* b = static_cast<const uint8_t*>(data);
        m_out->insert(m_out->end(), b, b + size);
    }

private:
    template <class F>
    void put(size_t n, F&& f) {
        size_t at = m_out->size();
        m_out->resize(at + n);
        f(m_out->data() + at);
    }
    std::vector<uint8_t>* m_out;
};

// Reads little-endian values from a bounded span. Every read checks the remaining length first,
// so a short payload can never be read past its end; callers check ok() once after a group of reads.
class ByteReader {
public:
    ByteReader(const uint8_t* data, size_t size) : m_data(data), m_size(size) {}
    bool take(size_t n, const uint8_t** p) {
        if (n > m_size - m_pos) {
            m_ok = false;
            return false;
        }
        *p = m_data + m_pos;
        m_pos += n;
        return true;
    }
    uint32_t u32() { const uint8_t* p; return take(4, &p) ? loadU32(p) : 0; }
    uint64_t u64() { const uint8_t* p; return take(8, &p) ? loadU64(p) : 0; }
    int32_t i32() { const uint8_t* p; return take(4, &p) ? loadI32(p) : 0; }
    float f32() { const uint8_t* p; return take(4, &p) ? loadF32(p) : 0.0f; }
    double f64() { const uint8_t* p; return take(8, &p) ? loadF64(p) : 0.0; }
    size_t remaining() const { return m_size - m_pos; }
    size_t position() const { return m_pos; }
    bool ok() const { return m_ok; }

private:
    const uint8_t* m_data;
    size_t m_size;
    size_t m_pos = 0;
    bool m_ok = true;
};

// XXH64 (Yann Collet's xxHash, 64-bit variant; algorithm as published in xxhash's
// doc/xxhash_spec.md). Written here because zstd does not export its copy publicly. formats/SPEC.md
// names it normatively; tests/formats check the reference test vectors.
uint64_t xxh64(const void* data, size_t size, uint64_t seed = 0);

} // namespace ibvr::formats::detail
