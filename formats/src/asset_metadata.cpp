// formats/src/asset_metadata.cpp: the volume box of an asset's META (asset_metadata.h).
#include <ibvr/formats/asset_metadata.h>

#include "json_util.h"

#include <cmath>

namespace ibvr::formats {

using nlohmann::json;

namespace {

bool vec3(const json& v, const char* key, double out[3]) {
    auto f = v.find(key);
    if (f == v.end() || !f->is_array() || f->size() != 3) return false;
    for (int i = 0; i < 3; ++i) {
        if (!(*f)[size_t(i)].is_number()) return false;
        out[i] = (*f)[size_t(i)].get<double>();
        if (!std::isfinite(out[i])) return false;
    }
    return true;
}

bool boxOf(const json& v, ViewBox* out) {
    double dims[3], spacing[3], origin[3];
    if (vec3(v, "dims", dims) && vec3(v, "spacing", spacing) && vec3(v, "origin", origin)) {
        for (int i = 0; i < 3; ++i) {
            out->lo[i] = origin[i];
            // As VolumeInfo::boxMax computes it: origin + (N - 1) * spacing, N an integer.
            out->hi[i] = origin[i] + double(int64_t(dims[i]) - 1) * spacing[i];
        }
        return true;
    }
    return vec3(v, "box_min", out->lo) && vec3(v, "box_max", out->hi);
}

bool search(const json& j, int depth, ViewBox* out) {
    if (depth > 8 || !j.is_object()) return false;
    if (auto it = j.find("volume"); it != j.end() && it->is_object() && boxOf(*it, out)) return true;
    for (const auto& item : j.items())
        if (search(item.value(), depth + 1, out)) return true;
    return false;
}

}  // namespace

bool findVolumeBox(std::string_view metadata_json, ViewBox* out) {
    json j;
    std::string why;
    if (!detail::parseJsonGuarded(metadata_json, &j, &why)) return false;
    return search(j, 0, out);
}

}  // namespace ibvr::formats
