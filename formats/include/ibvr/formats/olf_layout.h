// ibvr/formats/olf_layout.h: the byte layout of .olf 1.x as constants (formats/SPEC.md is normative;
// every constant is named there) and the little-endian loads and stores of its fields. For the
// reader and writer, and for tools and tests that inspect or craft files byte by byte; nothing here
// validates anything (asset_reader.h does).
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstring>

namespace ibvr::formats::layout {

// ---- File structure (SPEC.md §3, §4) ------------------------------------------------------------
constexpr uint8_t kIdentifier[12] = {0xAB, 'O', 'L', 'F', ' ', '1', '0', 0xBB, '\r', '\n', 0x1A, '\n'};
constexpr uint16_t kMajorVersion = 1;
constexpr uint16_t kMinorVersion = 0;
constexpr uint64_t kAlignment = 64;

// Header field offsets (SPEC.md §3).
constexpr size_t kHdrIdentifier = 0;
constexpr size_t kHdrMajor = 12;
constexpr size_t kHdrMinor = 14;
constexpr size_t kHdrFileSize = 16;
constexpr size_t kHdrSectionCount = 24;
constexpr size_t kHdrEntrySize = 28;
constexpr size_t kHdrTableChecksum = 32;
constexpr size_t kHdrReserved = 40;  // 16 bytes
constexpr size_t kHdrChecksum = 56;
constexpr size_t kHeaderSize = 64;
static_assert(kHdrIdentifier + sizeof(kIdentifier) == kHdrMajor);
static_assert(kHdrReserved + 16 == kHdrChecksum && kHdrChecksum + 8 == kHeaderSize);

// Section table entry field offsets (SPEC.md §4).
constexpr size_t kEntType = 0;
constexpr size_t kEntFlags = 4;
constexpr size_t kEntOffset = 8;
constexpr size_t kEntStoredSize = 16;
constexpr size_t kEntDecodedSize = 24;
constexpr size_t kEntChecksum = 32;
constexpr size_t kEntIndex = 40;
constexpr size_t kEntReserved = 44;  // 20 bytes
constexpr size_t kEntrySize = 64;
static_assert(kEntIndex + 4 == kEntReserved && kEntReserved + 20 == kEntrySize);
static_assert(kHeaderSize % kAlignment == 0 && kEntrySize % 8 == 0);

constexpr uint32_t kFlagCritical = 1u;

constexpr uint32_t fourcc(char a, char b, char c, char d) {
    return uint32_t(uint8_t(a)) | (uint32_t(uint8_t(b)) << 8) | (uint32_t(uint8_t(c)) << 16) |
           (uint32_t(uint8_t(d)) << 24);
}
constexpr uint32_t kTypeMetadata = fourcc('M', 'E', 'T', 'A');
constexpr uint32_t kTypeCameras = fourcc('C', 'A', 'M', 'S');
constexpr uint32_t kTypeProxy = fourcc('P', 'R', 'X', 'Y');
constexpr uint32_t kTypeVisibility = fourcc('V', 'I', 'S', 'B');
constexpr uint32_t kTypeBsp = fourcc('B', 'S', 'P', 'T');
constexpr uint32_t kTypeKeyView = fourcc('K', 'V', 'E', 'W');
constexpr uint32_t kTypeRaySlices = fourcc('R', 'S', 'L', 'C');

// Section payload layouts (decoded bytes; SPEC.md §6).
constexpr size_t kCamerasHeaderSize = 8;  // u32 count, u32 record_size
constexpr size_t kCameraRecordSize = 96;  // 3x3 f64 + 2 f64 + 2 u32
static_assert(9 * 8 + 2 * 8 + 2 * 4 == kCameraRecordSize);
constexpr size_t kProxyHeaderSize = 8;  // u32 vertex_count, u32 triangle_count
constexpr size_t kVisibilityHeaderSize = 16;
constexpr size_t kBspHeaderSize = 8;
constexpr size_t kBspNodeSize = 32;  // 4 f32 + 2 i32 + 2 u32
static_assert(4 * 4 + 2 * 4 + 2 * 4 == kBspNodeSize);
constexpr size_t kKeyViewHeaderSize = 32;      // 8 u32
constexpr size_t kRaySlicesHeaderSize = 16;    // 4 u32
constexpr uint32_t kFilterPngRows = 1;         // the only filter method of 1.0
constexpr uint32_t kRaySlicesFlagFronts = 1;   // RSLC flags bit 0: the front slices follow the slices
constexpr uint32_t kKeyViewFlagDepth = 1;      // KVEW flags bit 0: a depth plane follows the rows
constexpr uint32_t kKeyViewFlagDepthHalf = 2;  // KVEW flags bit 1: the depth plane has one code per 2x2 block
constexpr uint32_t kKeyViewFlagSigned = 4;     // KVEW flags bit 2: texels are signed (s8, value s / 127)

// Offsets of sections are multiples of kAlignment.
inline uint64_t alignUp(uint64_t v) { return (v + (kAlignment - 1)) & ~(kAlignment - 1); }

// ---- Little-endian fields (every field goes through these: the layout is independent of the ABI) --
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
    uint32_t u32() { return field<uint32_t>(4, loadU32); }
    uint64_t u64() { return field<uint64_t>(8, loadU64); }
    int32_t i32() { return field<int32_t>(4, loadI32); }
    float f32() { return field<float>(4, loadF32); }
    double f64() { return field<double>(8, loadF64); }
    size_t remaining() const { return m_size - m_pos; }
    size_t position() const { return m_pos; }
    bool ok() const { return m_ok; }

private:
    template <typename T>
    T field(size_t n, T (*load)(const uint8_t*)) {
        const uint8_t* p = nullptr;
        return take(n, &p) ? load(p) : T(0);
    }

    const uint8_t* m_data;
    size_t m_size;
    size_t m_pos = 0;
    bool m_ok = true;
};

}  // namespace ibvr::formats::layout
