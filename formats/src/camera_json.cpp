// formats/src/camera_json.cpp: camera lists as JSON (views.json of view sets and ray-slice sets,
// `--views FILE.json`). Field names follow docs/cli.md and formats/RAYSLICES.md §3.
#include "asset_layout.h"
#include "json_util.h"

#include <ibvr/formats/rayslices.h>

#include <cmath>
#include <limits>

namespace ibvr::formats {

namespace detail {

namespace {
struct DepthExceeded {};
}  // namespace

bool parseJsonGuarded(std::string_view text, nlohmann::json* out, std::string* error) {
    try {
        *out = nlohmann::json::parse(text.begin(), text.end(),
                                     [](int depth, nlohmann::json::parse_event_t, nlohmann::json&) {
                                         if (depth > kMaxJsonDepth) throw DepthExceeded{};
                                         return true;
                                     });
        return true;
    } catch (const DepthExceeded&) {
        *error = "JSON nests deeper than " + std::to_string(kMaxJsonDepth) + " levels";
    } catch (const nlohmann::json::exception& e) {
        *error = std::string("invalid JSON: ") + e.what();
    }
    return false;
}

nlohmann::json cameraToJsonObject(const Camera& c) {
    nlohmann::json j;
    j["eye"] = {c.eye[0], c.eye[1], c.eye[2]};
    j["at"] = {c.at[0], c.at[1], c.at[2]};
    j["up"] = {c.up[0], c.up[1], c.up[2]};
    if (c.isOrtho())
        j["ortho_height"] = c.ortho_height;
    else
        j["fov_deg"] = c.fov_deg;
    j["width"] = c.width;
    j["height"] = c.height;
    return j;
}

namespace {

std::string vec3(const nlohmann::json& j, const char* key, const std::string& field, double out[3]) {
    const std::string f = field + "." + key;
    auto it = j.find(key);
    if (it == j.end()) return "field '" + f + "': missing";
    if (!it->is_array() || it->size() != 3) return "field '" + f + "': not an array of 3 numbers";
    for (size_t i = 0; i < 3; ++i) {
        if (!(*it)[i].is_number()) return "field '" + f + "': not an array of 3 numbers";
        out[i] = (*it)[i].get<double>();
    }
    return {};
}

std::string positiveInt(const nlohmann::json& j, const char* key, const std::string& field, uint32_t* out) {
    const std::string f = field + "." + key;
    auto it = j.find(key);
    if (it == j.end()) return "field '" + f + "': missing";
    if (!it->is_number_integer()) return "field '" + f + "': not an integer";
    if (it->is_number_unsigned()) {
        uint64_t v = it->get<uint64_t>();
        if (v == 0 || v > std::numeric_limits<uint32_t>::max())
            return "field '" + f + "': " + std::to_string(v) + " is out of range";
        *out = uint32_t(v);
        return {};
    }
    return "field '" + f + "': " + std::to_string(it->get<int64_t>()) + " is not positive";
}

}  // namespace

std::string cameraFromJsonObject(const nlohmann::json& j, const std::string& field, uint64_t max_pixels, Camera* out) {
    if (!j.is_object()) return "field '" + field + "': not an object";
    Camera c;
    for (auto [key, dst] : {std::pair<const char*, double*>{"eye", c.eye}, {"at", c.at}, {"up", c.up}})
        if (std::string e = vec3(j, key, field, dst); !e.empty()) return e;
    const bool has_fov = j.contains("fov_deg"), has_ortho = j.contains("ortho_height");
    if (has_fov == has_ortho)
        return "field '" + field + "': needs exactly one of 'fov_deg' (perspective) and 'ortho_height' (orthographic)";
    const char* key = has_fov ? "fov_deg" : "ortho_height";
    const nlohmann::json& v = j[key];
    if (!v.is_number()) return "field '" + field + "." + key + "': not a number";
    if (has_fov) {
        c.fov_deg = v.get<double>();
        c.ortho_height = 0.0;
    } else {
        c.ortho_height = v.get<double>();
        if (!(c.ortho_height > 0.0)) return "field '" + field + ".ortho_height': must be > 0";
    }
    if (std::string e = positiveInt(j, "width", field, &c.width); !e.empty()) return e;
    if (std::string e = positiveInt(j, "height", field, &c.height); !e.empty()) return e;
    AssetLimits limits;
    limits.max_view_pixels = uint32_t(std::min<uint64_t>(max_pixels, std::numeric_limits<uint32_t>::max()));
    if (std::string e = validateCamera(c, limits, field); !e.empty()) return e;
    *out = c;
    return {};
}

}  // namespace detail

std::string camerasToJson(std::span<const Camera> cameras) {
    nlohmann::json list = nlohmann::json::array();
    for (const Camera& c : cameras) list.push_back(detail::cameraToJsonObject(c));
    nlohmann::json doc;
    doc["format"] = "ibvr-views";
    doc["version"] = 1;
    doc["views"] = std::move(list);
    return doc.dump(2) + "\n";
}

Status camerasFromJson(const std::string& text, const std::string& name, std::vector<Camera>* out) {
    nlohmann::json doc;
    std::string error;
    if (!detail::parseJsonGuarded(text, &doc, &error)) return Status::error(name + ": " + error);
    const nlohmann::json* list = &doc;
    std::string base;
    if (doc.is_object()) {
        if (doc.contains("views")) {
            list = &doc["views"];
            base = "views";
        } else if (doc.contains("cameras")) {
            list = &doc["cameras"];
            base = "cameras";
        } else {
            return Status::error(name +
                                 ": field 'views': missing (expected a list of cameras, or an object with "
                                 "'views' or 'cameras')");
        }
    }
    if (!list->is_array())
        return Status::error(name + ": field '" + (base.empty() ? "(top level)" : base) + "': not a list");
    if (list->empty())
        return Status::error(name + ": field '" + (base.empty() ? "(top level)" : base) + "': no cameras");
    const AssetLimits limits;
    if (list->size() > limits.max_views)
        return Status::error(name + ": field '" + base + "': " + std::to_string(list->size()) +
                             " cameras exceed limit " + std::to_string(limits.max_views));
    std::vector<Camera> cams(list->size());
    for (size_t i = 0; i < list->size(); ++i) {
        std::string e = detail::cameraFromJsonObject((*list)[i], base + "[" + std::to_string(i) + "]",
                                                     limits.max_view_pixels, &cams[i]);
        if (!e.empty()) return Status::error(name + ": " + e);
    }
    *out = std::move(cams);
    return Status::success();
}

}  // namespace ibvr::formats
