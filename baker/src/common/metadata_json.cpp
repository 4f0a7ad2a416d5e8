// baker/src/common/metadata_json.cpp: provenance JSON helpers (metadata_json.h).
#include "metadata_json.h"

namespace ibvr::baker::detail {

using nlohmann::json;

json volumeJson(const VolumeInfo& v) {
    const auto lo = v.boxMin(), hi = v.boxMax();
    return json{{"source", v.source},
                {"dims", {v.dims[0], v.dims[1], v.dims[2]}},
                {"spacing", {v.spacing[0], v.spacing[1], v.spacing[2]}},
                {"origin", {v.origin[0], v.origin[1], v.origin[2]}},
                {"box_min", {lo[0], lo[1], lo[2]}},
                {"box_max", {hi[0], hi[1], hi[2]}},
                {"type", scalarTypeName(v.source_type)},
                {"value_range", {v.value_min, v.value_max}}};
}

json shadingJson(const ShadingParams& s) {
    return {{"model", "headlight"},
            {"ambient", s.ambient},
            {"diffuse", s.diffuse},
            {"specular", s.specular},
            {"specular_power", s.specular_power},
            {"flat_gradient", s.flat_gradient}};
}

json clipJson(const std::vector<std::array<double, 4>>& clip) {
    json c = json::array();
    for (const auto& p : clip) c.push_back({p[0], p[1], p[2], p[3]});
    return c;
}

json parseOr(const std::string& text, json fallback) {
    json j = json::parse(text, nullptr, false);
    return j.is_discarded() ? fallback : j;
}

namespace {
struct TooDeep {};
}  // namespace

bool parseUntrusted(std::string_view text, json* out) {
    try {
        *out = json::parse(text.begin(), text.end(), [](int depth, json::parse_event_t, json&) {
            if (depth > 64) throw TooDeep{};
            return true;
        });
        return true;
    } catch (const TooDeep&) {
    } catch (const json::exception&) {
    }
    return false;
}

}  // namespace ibvr::baker::detail

namespace ibvr::baker {

std::string shadingToJson(const ShadingParams& shading) { return detail::shadingJson(shading).dump(); }

}  // namespace ibvr::baker
