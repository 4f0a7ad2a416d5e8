// baker/src/common/metadata_json.h: the JSON pieces of the provenance the baker records (in the
// proxy PLY, views.json and META): the volume object (whose box ibvr-render reads back through
// formats/asset_metadata.h), clip planes, and guarded parsing of metadata text. Private to the baker.
#pragma once

#include <ibvr/baker/raycast.h>
#include <ibvr/baker/volume.h>

#include <nlohmann/json.hpp>

#include <array>
#include <string>
#include <string_view>
#include <vector>

namespace ibvr::baker::detail {

// {"source", "dims", "spacing", "origin", "box_min", "box_max", "type", "value_range"}.
nlohmann::json volumeJson(const VolumeInfo& volume);
// {"model": "headlight", "ambient", "diffuse", "specular", "specular_power", "flat_gradient"}; only
// meaningful when shading is enabled (callers record it then, and nothing otherwise).
nlohmann::json shadingJson(const ShadingParams& shading);
nlohmann::json clipJson(const std::vector<std::array<double, 4>>& clip);
// `text` parsed, or `fallback` when it is not JSON.
nlohmann::json parseOr(const std::string& text, nlohmann::json fallback);
// Metadata is untrusted text: parsed with a nesting cap (dump() and destruction recurse).
bool parseUntrusted(std::string_view text, nlohmann::json* out);

}  // namespace ibvr::baker::detail
