// formats/src/asset_layout.h: the byte layout of .olf 1.x (formats/SPEC.md is normative; every
// constant here is named there), the row filter of key views and ray slices, and the validation of
// decoded content shared by the reader (which refuses bad assets) and the writer (which refuses to
// write what a reader would refuse). Private to formats/.
#pragma once

#include <ibvr/formats/asset.h>

#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

namespace ibvr::formats::detail {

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
constexpr size_t kCamerasHeaderSize = 8;   // u32 count, u32 record_size
constexpr size_t kCameraRecordSize = 96;   // 3x3 f64 + 2 f64 + 2 u32
static_assert(9 * 8 + 2 * 8 + 2 * 4 == kCameraRecordSize);
constexpr size_t kProxyHeaderSize = 8;     // u32 vertex_count, u32 triangle_count
constexpr size_t kVisibilityHeaderSize = 16;
constexpr size_t kBspHeaderSize = 8;
constexpr size_t kBspNodeSize = 32;        // 4 f32 + 2 i32 + 2 u32
static_assert(4 * 4 + 2 * 4 + 2 * 4 == kBspNodeSize);
constexpr size_t kKeyViewHeaderSize = 32;  // 8 u32
constexpr size_t kRaySlicesHeaderSize = 16;  // 4 u32
constexpr uint32_t kFilterPngRows = 1;     // the only filter method of 1.0
constexpr uint32_t kRaySlicesFlagFronts = 1;  // RSLC flags bit 0: the front slices follow the slices
constexpr uint32_t kKeyViewFlagDepth = 1;     // KVEW flags bit 0: a depth plane follows the rows
constexpr uint32_t kKeyViewFlagDepthHalf = 2; // KVEW flags bit 1: the depth plane has one code per 2x2 block

// Returns the section's name as used in messages and by inspect ("key_view", ...), or "" if unknown.
const char* sectionTypeName(uint32_t type);
// "key_view[3]" for indexed types, the plain name otherwise; unknown types as "0x........".
std::string sectionLabel(uint32_t type, uint32_t index);

inline uint64_t alignUp(uint64_t v) { return (v + (kAlignment - 1)) & ~(kAlignment - 1); }

// ---- Row filter (SPEC.md §7): PNG's five filter types on 4-byte pixels --------------------------
// Filtered size of an image w x h: h * (1 + 4 w).
inline uint64_t filteredSize(uint64_t w, uint64_t h) { return h * (1 + 4 * w); }
// How the writer picks each row's filter type (both deterministic):
//  - MinAbsResidual: the minimum sum of absolute signed residuals (ties: lowest type), PNG's heuristic.
//  - None: type 0 on every row. Key views use it: zstd finds the repeats in their raw pixels that the
//    residuals hide, so they come out smaller than with MinAbsResidual (docs/benchmarks.md).
enum class RowFilterChoice { MinAbsResidual, None };
// Appends the filtered rows of `rgba` (w*h*4 bytes) to `out`.
void filterRows(const uint8_t* rgba, uint32_t w, uint32_t h, std::vector<uint8_t>* out,
                RowFilterChoice choice = RowFilterChoice::MinAbsResidual);
// Reverses filterRows from `in` (exactly filteredSize(w, h) bytes) into `rgba` (w*h*4 bytes).
// Returns false, with the bad row in *bad_row, when a row's filter type is not 0..4.
bool unfilterRows(const uint8_t* in, uint32_t w, uint32_t h, uint8_t* rgba, uint32_t* bad_row);

// ---- Content validation (shared by reader and writer) -------------------------------------------
// Each returns "" when valid, else "field '<field>': <problem>".
std::string validateCamera(const Camera& c, const AssetLimits& limits, const std::string& field);
// The same for element `index` of the list `list` ("cameras[3]"), naming it only on failure.
std::string validateCamera(const Camera& c, const AssetLimits& limits, const char* list, size_t index);
std::string validateProxy(const ProxyMesh& p, const AssetLimits& limits);
std::string validateVisibility(const Visibility& v, uint32_t vertex_count, uint32_t view_count);
// Scratch on `allocator` (null: malloc).
std::string validateBsp(std::span<const BspNode> nodes, uint32_t triangle_count, const AssetLimits& limits,
                        const Allocator* allocator = nullptr);
std::string validateKeyView(const KeyViewImage& k, const Camera& camera);
std::string validateRaySliceView(const RaySliceView& r, const Camera& camera, const AssetLimits& limits);

} // namespace ibvr::formats::detail
