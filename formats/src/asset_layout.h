// formats/src/asset_layout.h: section names and the validation of decoded content shared by the
// reader (which refuses bad assets) and the writer (which refuses to write what a reader would
// refuse), over the byte layout (olf_layout.h) and the row filter (row_filter.h). Private to formats/.
#pragma once

#include <ibvr/formats/asset.h>
#include <ibvr/formats/olf_layout.h>
#include <ibvr/formats/row_filter.h>

#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

namespace ibvr::formats::detail {

// The constants of the layout (olf_layout.h), here as they are in detail::.
using namespace ::ibvr::formats::layout;

// Returns the section's name as used in messages and by inspect ("key_view", ...), or "" if unknown.
const char* sectionTypeName(uint32_t type);
// "key_view[3]" for indexed types, the plain name otherwise; unknown types as "0x........".
std::string sectionLabel(uint32_t type, uint32_t index);

// "field '<field>': <value> exceeds limit <limit>", the message of every cap.
inline std::string overLimit(const char* field, uint64_t value, uint64_t limit) {
    return std::string("field '") + field + "': " + std::to_string(value) + " exceeds limit " + std::to_string(limit);
}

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

}  // namespace ibvr::formats::detail
