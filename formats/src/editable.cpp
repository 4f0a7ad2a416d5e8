// formats/src/editable.cpp: META "editable" (editable.h): the outer proxy blob and its JSON.
#include <ibvr/formats/editable.h>

#include "bytes.h"
#include "json_util.h"

#include <cmath>
#include <cstring>

namespace ibvr::formats {

using nlohmann::json;

namespace {

constexpr char kBase64[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
constexpr size_t kVertexBytes = 24, kTriangleBytes = 13;  // 3 f64; 3 u32 + u8 flags

std::string base64Encode(const std::vector<uint8_t>& in) {
    std::string out;
    out.reserve((in.size() + 2) / 3 * 4);
    for (size_t i = 0; i < in.size(); i += 3) {
        const uint32_t n = uint32_t(in[i]) << 16 | (i + 1 < in.size() ? uint32_t(in[i + 1]) << 8 : 0u) |
                           (i + 2 < in.size() ? uint32_t(in[i + 2]) : 0u);
        out.push_back(kBase64[(n >> 18) & 63]);
        out.push_back(kBase64[(n >> 12) & 63]);
        out.push_back(i + 1 < in.size() ? kBase64[(n >> 6) & 63] : '=');
        out.push_back(i + 2 < in.size() ? kBase64[n & 63] : '=');
    }
    return out;
}

// Strict: length a multiple of 4, padding only at the end, nothing outside the alphabet.
bool base64Decode(const std::string& in, std::vector<uint8_t>* out) {
    if (in.size() % 4 != 0) return false;
    int8_t rev[256];
    std::memset(rev, -1, sizeof rev);
    for (int i = 0; i < 64; ++i) rev[uint8_t(kBase64[i])] = int8_t(i);
    out->clear();
    out->reserve(in.size() / 4 * 3);
    for (size_t i = 0; i < in.size(); i += 4) {
        const bool last = i + 4 == in.size();
        const int pad = last ? (in[i + 3] == '=') + (in[i + 2] == '=' && in[i + 3] == '=') : 0;
        uint32_t n = 0;
        for (int k = 0; k < 4; ++k) {
            const int8_t v = rev[uint8_t(in[i + size_t(k)])];
            if (k >= 4 - pad) {
                n <<= 6;
                continue;
            }
            if (v < 0) return false;
            n = n << 6 | uint32_t(v);
        }
        out->push_back(uint8_t(n >> 16));
        if (pad < 2) out->push_back(uint8_t(n >> 8));
        if (pad < 1) out->push_back(uint8_t(n));
    }
    return true;
}

std::vector<uint8_t> proxyBlob(const EditableProxy& m) {
    std::vector<uint8_t> b(m.positions.size() * kVertexBytes + m.triangles.size() * kTriangleBytes);
    uint8_t* p = b.data();
    for (const auto& v : m.positions)
        for (double c : v) {
            detail::storeF64(p, c);
            p += 8;
        }
    for (const auto& t : m.triangles)
        for (uint32_t c : t) {
            detail::storeU32(p, c);
            p += 4;
        }
    for (size_t t = 0; t < m.triangles.size(); ++t) *p++ = t < m.face_flags.size() ? m.face_flags[t] : 0;
    return b;
}

// The "vertices" or "triangles" count of outer_proxy, capped.
Status readCount(const json& o, const char* key, uint64_t cap, const std::string& where, uint64_t* v) {
    if (!o.contains(key) || !o[key].is_number_unsigned())
        return Status::error(where + "'" + key + "' is not a non-negative integer");
    *v = o[key].get<uint64_t>();
    if (*v > cap)
        return Status::error(where + "'" + key + "': " + std::to_string(*v) + " exceeds limit " + std::to_string(cap));
    return Status::success();
}

Status decodeBlob(const std::vector<uint8_t>& blob, uint64_t nv, uint64_t nt, const std::string& where,
                  EditableProxy* out) {
    out->positions.resize(size_t(nv));
    out->triangles.resize(size_t(nt));
    out->face_flags.resize(size_t(nt));
    const uint8_t* p = blob.data();
    for (auto& v : out->positions)
        for (double& c : v) {
            c = detail::loadF64(p);
            p += 8;
            if (!std::isfinite(c)) return Status::error(where + "a position is not finite");
        }
    for (auto& t : out->triangles)
        for (uint32_t& c : t) {
            c = detail::loadU32(p);
            p += 4;
            if (c >= nv) return Status::error(where + "an index is not below the vertex count");
        }
    for (auto& f : out->face_flags) f = *p++;
    return Status::success();
}

}  // namespace

std::string encodeEditableMetadata(const EditableProxy& proxy) {
    json o{{"vertices", proxy.positions.size()},
           {"triangles", proxy.triangles.size()},
           {"encoding", "base64 of little-endian f64 x,y,z per vertex, u32 a,b,c per triangle, u8 flags per triangle"},
           {"metadata", proxy.metadata},
           {"metadata_follows_clip", proxy.metadata_follows_clip},
           {"data", base64Encode(proxyBlob(proxy))}};
    json e{{"format", 1}, {"ray_slices", "rgba8 straight alpha"}, {"outer_proxy", o}};
    return e.dump();
}

Status parseEditableMetadata(std::string_view metadata_json, const std::string& name, EditableProxy* out,
                             const AssetLimits& limits) {
    *out = EditableProxy{};
    json meta;
    std::string why;
    if (!detail::parseJsonGuarded(metadata_json, &meta, &why))
        return Status::error(name + ": section 'metadata': " + why);
    if (!meta.is_object() || !meta.contains("editable") || !meta["editable"].is_object())
        return Status::error(name +
                             ": not editable: the metadata has no 'editable' object (re-bake with "
                             "ibvr-bake bake --editable)");
    const json& e = meta["editable"];
    if (!e.contains("format") || !e["format"].is_number_unsigned() || e["format"].get<uint64_t>() != 1)
        return Status::error(name + ": section 'metadata': field 'editable.format': not 1 (needs a newer ibvr-bake)");
    const std::string where = name + ": section 'metadata': field 'editable.outer_proxy': ";
    if (!e.contains("outer_proxy") || !e["outer_proxy"].is_object()) return Status::error(where + "missing");
    const json& o = e["outer_proxy"];
    uint64_t nv = 0, nt = 0;
    if (Status s = readCount(o, "vertices", limits.max_vertices, where, &nv); !s.ok()) return s;
    if (Status s = readCount(o, "triangles", limits.max_triangles, where, &nt); !s.ok()) return s;
    if (!o.contains("data") || !o["data"].is_string()) return Status::error(where + "'data' is not a string");
    const std::string& text = o["data"].get_ref<const std::string&>();
    const uint64_t bytes = nv * kVertexBytes + nt * kTriangleBytes;
    if (text.size() != (bytes + 2) / 3 * 4)
        return Status::error(where + "'data': " + std::to_string(text.size()) + " base64 characters, expected " +
                             std::to_string((bytes + 2) / 3 * 4) + " for the counts");
    std::vector<uint8_t> blob;
    if (!base64Decode(text, &blob) || blob.size() != bytes) return Status::error(where + "'data': not valid base64");
    if (Status s = decodeBlob(blob, nv, nt, where, out); !s.ok()) {
        *out = EditableProxy{};
        return s;
    }
    if (o.contains("metadata") && o["metadata"].is_string()) out->metadata = o["metadata"].get<std::string>();
    out->metadata_follows_clip = o.contains("metadata_follows_clip") && o["metadata_follows_clip"].is_boolean() &&
                                 o["metadata_follows_clip"].get<bool>();
    return Status::success();
}

}  // namespace ibvr::formats
