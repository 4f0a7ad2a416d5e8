// formats/src/json_util.h: the camera <-> JSON mapping and guarded JSON parsing shared by
// camera_json.cpp and rayslices.cpp (formats/RAYSLICES.md §3 is normative). Private to formats/.
#pragma once

#include <ibvr/formats/camera.h>

#include <nlohmann/json.hpp>

#include <string>
#include <string_view>

namespace ibvr::formats::detail {

// Deepest nesting accepted in any JSON ibvr reads. nlohmann's dump() recurses, so unbounded nesting
// from an untrusted file would overflow the stack; real files nest 4 levels.
constexpr int kMaxJsonDepth = 64;

// Parses `text`; on failure returns false with a one-line reason in *error (position included).
bool parseJsonGuarded(std::string_view text, nlohmann::json* out, std::string* error);

// The camera's JSON object: eye, at, up, fov_deg (perspective) or ortho_height, width, height.
nlohmann::json cameraToJsonObject(const Camera& c);
// Reads and validates a camera object. `field` is the JSON path used in messages ("views[3]");
// `max_pixels` caps width*height. Returns "" or "field '<path>': <problem>".
std::string cameraFromJsonObject(const nlohmann::json& j, const std::string& field, uint64_t max_pixels, Camera* out);

}  // namespace ibvr::formats::detail
