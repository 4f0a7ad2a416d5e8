// baker/src/volume/zarr_parse.cpp: the byte-level half of the OME-Zarr reader (zarr_read.h): the
// NGFF 0.4 multiscales metadata (.zattrs), the Zarr v2 array metadata (.zarray), one chunk's
// decoding (raw, zlib, gzip, zstd, blosc), the chunk keys, and the fuzz entry over all three in
// memory. No file is opened here; zarr_read.cpp reads the directory and has the full list of what
// is read and refused. Safe for untrusted input: every size is capped before allocation.
#include "zarr_read.h"

#include "volume_text.h"

#include <blosc.h>
#include <zstd.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>

namespace ibvr::baker::detail {

using Json = nlohmann::json;

bool hostIsBigEndian() {
    const uint16_t one = 1;
    uint8_t b;
    std::memcpy(&b, &one, 1);
    return b == 0;
}

Status parseJson(const std::string& name, std::string_view text, Json* out) {
    try {
        *out = Json::parse(text.begin(), text.end());
    } catch (const Json::exception& e) {
        std::string what = e.what();
        // "[json.exception.parse_error.101] parse error at line 1, column 2: ..." without the tag.
        if (size_t p = what.find("] "); p != std::string::npos) what = what.substr(p + 2);
        return errorAt(name, "JSON", quoteForMessage(what, 160));
    }
    if (!out->is_object()) return errorAt(name, "JSON", "the top level is not an object");
    return Status::success();
}

bool getInt(const Json& j, int64_t* out) {
    if (j.is_number_unsigned()) {
        const uint64_t u = j.get<uint64_t>();
        if (u > uint64_t(std::numeric_limits<int64_t>::max())) return false;
        *out = int64_t(u);
        return true;
    }
    if (j.is_number_integer()) {
        *out = j.get<int64_t>();
        return true;
    }
    return false;
}

namespace {

bool getFinite(const Json& j, double* out) {
    if (!j.is_number()) return false;
    *out = j.get<double>();
    return std::isfinite(*out);
}

std::string jsonExcerpt(const Json& j) { return quoteForMessage(j.dump(), 60); }

// A list of coordinate transformations: a scale, then optionally a translation (NGFF 0.4).
Status parseTransforms(const std::string& name, const std::string& field, const Json& list, size_t n_axes,
                       std::vector<double>* scale, std::vector<double>* translation) {
    if (!list.is_array()) return errorAt(name, field, "not a list");
    if (list.empty() || list.size() > 2)
        return errorAt(name, field,
                       "needs a scale and at most a translation after it, got " + std::to_string(list.size()) +
                           " transformations");
    for (size_t t = 0; t < list.size(); ++t) {
        const std::string f = field + "[" + std::to_string(t) + "]";
        const Json& tr = list[t];
        if (!tr.is_object() || !tr.contains("type") || !tr["type"].is_string())
            return errorAt(name, f, "not an object with a \"type\"");
        const std::string type = tr["type"].get<std::string>();
        const char* want = t == 0 ? "scale" : "translation";
        if (type != want)
            return errorAt(name, f + ".type",
                           quoteForMessage(type) + ": transformation " + std::to_string(t) + " must be a " + want);
        if (tr.contains("path"))
            return errorAt(name, f + ".path", "transformations stored in a file are not supported");
        if (!tr.contains(want) || !tr[want].is_array())
            return errorAt(name, f + "." + want, "missing or not a list of numbers");
        const Json& v = tr[want];
        if (v.size() != n_axes)
            return errorAt(name, f + "." + want,
                           "has " + std::to_string(v.size()) + " numbers for " + std::to_string(n_axes) + " axes");
        std::vector<double>& dst = t == 0 ? *scale : *translation;
        dst.assign(n_axes, 0.0);
        for (size_t a = 0; a < n_axes; ++a)
            if (!getFinite(v[a], &dst[a]))
                return errorAt(name, f + "." + want, jsonExcerpt(v[a]) + " is not a finite number");
    }
    return Status::success();
}

struct DtypeInfo {
    const char* code;
    ScalarType type;
};
constexpr DtypeInfo kDtypes[] = {
    {"i1", ScalarType::Int8},  {"u1", ScalarType::UInt8},  {"i2", ScalarType::Int16},   {"u2", ScalarType::UInt16},
    {"i4", ScalarType::Int32}, {"u4", ScalarType::UInt32}, {"f4", ScalarType::Float32}, {"f8", ScalarType::Float64},
};

bool parseDtype(const std::string& s, ScalarType* type, bool* big_endian) {
    if (s.size() != 3) return false;
    const char order = s[0];
    for (const DtypeInfo& d : kDtypes) {
        if (s.compare(1, 2, d.code) != 0) continue;
        const bool one = scalarTypeSize(d.type) == 1;
        if (order == '|' && !one) return false;
        if (order != '|' && order != '<' && order != '>') return false;
        *type = d.type;
        *big_endian = order == '>' && !one;
        return true;
    }
    return false;
}

template <typename T>
void storeValue(T v, bool swap, uint8_t* out) {
    std::memcpy(out, &v, sizeof(T));
    if (swap) std::reverse(out, out + sizeof(T));
}

Status parseFill(const std::string& name, const Json& j, const ZarrArray& a, std::vector<uint8_t>* out) {
    const size_t elem = scalarTypeSize(a.type);
    const bool swap = elem > 1 && a.big_endian != hostIsBigEndian();
    out->assign(elem, 0);
    if (j.is_null()) return Status::success();
    const bool is_float = a.type == ScalarType::Float32 || a.type == ScalarType::Float64;
    if (is_float) {
        double v = 0;
        if (j.is_number()) {
            v = j.get<double>();
        } else if (j.is_string()) {
            const std::string s = j.get<std::string>();
            if (s == "NaN")
                v = std::numeric_limits<double>::quiet_NaN();
            else if (s == "Infinity")
                v = std::numeric_limits<double>::infinity();
            else if (s == "-Infinity")
                v = -std::numeric_limits<double>::infinity();
            else
                return errorAt(name, "fill_value", quoteForMessage(s) + " is not a number, \"NaN\" or \"Infinity\"");
        } else {
            return errorAt(name, "fill_value", jsonExcerpt(j) + " is not a number");
        }
        if (a.type == ScalarType::Float32)
            storeValue<float>(float(v), swap, out->data());
        else
            storeValue<double>(v, swap, out->data());
        return Status::success();
    }
    int64_t v = 0;
    if (!getInt(j, &v)) return errorAt(name, "fill_value", jsonExcerpt(j) + " is not an integer for " + a.dtype);
    int64_t lo = 0, hi = 0;
    switch (a.type) {
        case ScalarType::Int8: lo = INT8_MIN, hi = INT8_MAX; break;
        case ScalarType::UInt8: lo = 0, hi = UINT8_MAX; break;
        case ScalarType::Int16: lo = INT16_MIN, hi = INT16_MAX; break;
        case ScalarType::UInt16: lo = 0, hi = UINT16_MAX; break;
        case ScalarType::Int32: lo = INT32_MIN, hi = INT32_MAX; break;
        default: lo = 0, hi = UINT32_MAX; break;
    }
    if (v < lo || v > hi) return errorAt(name, "fill_value", std::to_string(v) + " does not fit " + a.dtype);
    switch (a.type) {
        case ScalarType::Int8: storeValue<int8_t>(int8_t(v), false, out->data()); break;
        case ScalarType::UInt8: storeValue<uint8_t>(uint8_t(v), false, out->data()); break;
        case ScalarType::Int16: storeValue<int16_t>(int16_t(v), swap, out->data()); break;
        case ScalarType::UInt16: storeValue<uint16_t>(uint16_t(v), swap, out->data()); break;
        case ScalarType::Int32: storeValue<int32_t>(int32_t(v), swap, out->data()); break;
        default: storeValue<uint32_t>(uint32_t(v), swap, out->data()); break;
    }
    return Status::success();
}

// A dataset path must stay inside the image's directory: relative, no "..", no empty components.
bool safeRelativePath(const std::string& p) {
    if (p.empty() || p.front() == '/' || p.size() > 1024) return false;
    for (std::string_view c : split(p, "/", false))
        if (c.empty() || c == "." || c == ".." || c.find('\0') != std::string_view::npos) return false;
    return true;
}

}  // namespace

std::string chunkShapeText(const ZarrArray& a) {
    std::string s;
    for (size_t i = 0; i < a.chunks.size(); ++i) {
        if (i) s.push_back('x');
        s.append(std::to_string(a.chunks[i]));
    }
    s.push_back(' ');
    s.append(a.dtype);
    return s;
}

const char* zarrCodecName(ZarrCodec c) {
    switch (c) {
        case ZarrCodec::None: return "uncompressed";
        case ZarrCodec::Zlib: return "zlib";
        case ZarrCodec::Gzip: return "gzip";
        case ZarrCodec::Zstd: return "zstd";
        case ZarrCodec::Blosc: return "blosc";
    }
    return "?";
}

Status parseZarrAttrs(const std::string& name, std::string_view text, int level, ZarrImage* out) {
    Json root;
    if (Status s = parseJson(name, text, &root); !s.ok()) return s;
    if (!root.contains("multiscales")) return errorAt(name, "multiscales", "missing: not an OME-Zarr image");
    const Json& ms_list = root["multiscales"];
    if (!ms_list.is_array() || ms_list.empty()) return errorAt(name, "multiscales", "not a non-empty list");
    out->multiscales = int(std::min<size_t>(ms_list.size(), 1 << 20));
    const Json& ms = ms_list[0];
    if (!ms.is_object()) return errorAt(name, "multiscales[0]", "not an object");
    if (ms.contains("version")) {
        const Json& v = ms["version"];
        if (!v.is_string() || v.get<std::string>() != "0.4")
            return errorAt(name, "multiscales[0].version", jsonExcerpt(v) + ": only NGFF 0.4 is supported");
    }
    // Axes.
    if (!ms.contains("axes") || !ms["axes"].is_array())
        return errorAt(name, "multiscales[0].axes", "missing or not a list");
    const Json& axes = ms["axes"];
    if (axes.size() < 3 || axes.size() > 5)
        return errorAt(name, "multiscales[0].axes",
                       std::to_string(axes.size()) + " axes; 3 to 5 are needed (optionally t and c, then z, y, x)");
    const size_t n = axes.size();
    out->axes.clear();
    for (size_t a = 0; a < n; ++a) {
        const std::string f = "multiscales[0].axes[" + std::to_string(a) + "]";
        const Json& ax = axes[a];
        if (!ax.is_object() || !ax.contains("name") || !ax["name"].is_string())
            return errorAt(name, f, "not an object with a \"name\"");
        const std::string an = ax["name"].get<std::string>();
        std::string type;
        if (ax.contains("type")) {
            if (!ax["type"].is_string()) return errorAt(name, f + ".type", "not a string");
            type = ax["type"].get<std::string>();
        }
        const size_t space_index = a + 3 >= n ? a + 3 - n : 3;  // 0, 1, 2 for the last three
        if (space_index < 3) {
            const char* want = space_index == 0 ? "z" : space_index == 1 ? "y" : "x";
            if (an != want)
                return errorAt(name, f + ".name",
                               quoteForMessage(an) + ": the last three axes must be z, y, x in that order; axis " +
                                   std::to_string(a) + " must be " + want);
            if (!type.empty() && type != "space")
                return errorAt(name, f + ".type", quoteForMessage(type) + ": axis " + an + " must be a space axis");
        } else {
            const bool time = type == "time" || (type.empty() && an == "t");
            const bool channel = type == "channel" || (type.empty() && an == "c");
            if (!time && !channel)
                return errorAt(
                    name, f,
                    quoteForMessage(an) + ": only a time (t) or channel (c) axis of size 1 may come before z, y, x");
        }
        out->axes.push_back(an);
    }
    // Datasets (levels).
    if (!ms.contains("datasets") || !ms["datasets"].is_array() || ms["datasets"].empty())
        return errorAt(name, "multiscales[0].datasets", "missing or not a non-empty list");
    const Json& ds_list = ms["datasets"];
    out->levels = int(std::min<size_t>(ds_list.size(), 1 << 20));
    if (level < 0 || size_t(level) >= ds_list.size())
        return errorAt(
            name, "--resolution-level",
            std::to_string(level) + " is out of range: the image has " + std::to_string(ds_list.size()) +
                (ds_list.size() == 1 ? " level (0)" : " levels (0.." + std::to_string(ds_list.size() - 1) + ")"));
    const std::string df = "multiscales[0].datasets[" + std::to_string(level) + "]";
    const Json& ds = ds_list[size_t(level)];
    if (!ds.is_object()) return errorAt(name, df, "not an object");
    if (!ds.contains("path") || !ds["path"].is_string()) return errorAt(name, df + ".path", "missing or not a string");
    out->path = ds["path"].get<std::string>();
    if (!safeRelativePath(out->path))
        return errorAt(name, df + ".path",
                       quoteForMessage(out->path) + " is not a relative path inside the image's directory");
    if (!ds.contains("coordinateTransformations"))
        return errorAt(name, df + ".coordinateTransformations", "missing (NGFF 0.4 requires a scale per dataset)");
    std::vector<double> scale, trans(n, 0.0);
    if (Status s = parseTransforms(name, df + ".coordinateTransformations", ds["coordinateTransformations"], n, &scale,
                                   &trans);
        !s.ok())
        return s;
    if (ms.contains("coordinateTransformations")) {
        std::vector<double> ms_scale, ms_trans(n, 0.0);
        if (Status s = parseTransforms(name, "multiscales[0].coordinateTransformations",
                                       ms["coordinateTransformations"], n, &ms_scale, &ms_trans);
            !s.ok())
            return s;
        for (size_t a = 0; a < n; ++a) {
            trans[a] = ms_scale[a] * trans[a] + ms_trans[a];
            scale[a] *= ms_scale[a];
        }
    }
    for (int w = 0; w < 3; ++w) {
        const size_t a = n - 1 - size_t(w);  // world x is the last axis
        if (!(scale[a] != 0) || !std::isfinite(scale[a]) || !std::isfinite(trans[a]))
            return errorAt(name, df + ".coordinateTransformations",
                           "axis " + out->axes[a] + ": the scale is zero or the placement is not finite");
        out->scale[size_t(w)] = scale[a];
        out->translation[size_t(w)] = trans[a];
    }
    return Status::success();
}

Status parseZarrArray(const std::string& name, std::string_view text, const ZarrImage& image,
                      const VolumeLimits& limits, ZarrArray* out) {
    Json root;
    if (Status s = parseJson(name, text, &root); !s.ok()) return s;
    ZarrArray& a = *out;
    a = ZarrArray{};
    if (!root.contains("zarr_format")) return errorAt(name, "zarr_format", "missing");
    if (int64_t v = 0; !getInt(root["zarr_format"], &v) || v != 2)
        return errorAt(name, "zarr_format", jsonExcerpt(root["zarr_format"]) + ": only Zarr v2 is supported");
    const size_t n = image.axes.size();
    auto intList = [&](const char* key, std::vector<int64_t>* v, int64_t least) -> Status {
        if (!root.contains(key) || !root[key].is_array()) return errorAt(name, key, "missing or not a list");
        const Json& l = root[key];
        if (l.size() != n)
            return errorAt(
                name, key,
                "has " + std::to_string(l.size()) + " entries but .zattrs lists " + std::to_string(n) + " axes");
        v->assign(n, 0);
        for (size_t i = 0; i < n; ++i)
            if (!getInt(l[i], &(*v)[i]) || (*v)[i] < least)
                return errorAt(name, std::string(key) + "[" + std::to_string(i) + "]",
                               jsonExcerpt(l[i]) + " is not an integer >= " + std::to_string(least));
        return Status::success();
    };
    if (Status s = intList("shape", &a.shape, 0); !s.ok()) return s;
    if (Status s = intList("chunks", &a.chunks, 1); !s.ok()) return s;
    // dtype
    if (!root.contains("dtype") || !root["dtype"].is_string())
        return errorAt(name, "dtype", "missing or not a string (structured dtypes are not supported)");
    a.dtype = root["dtype"].get<std::string>();
    if (!parseDtype(a.dtype, &a.type, &a.big_endian))
        return errorAt(
            name, "dtype",
            quoteForMessage(a.dtype) + " is not supported (|i1 |u1 <i2 <u2 <i4 <u4 <f4 <f8 or big-endian >i2 ... >f8)");
    // order, filters, dimension_separator
    if (!root.contains("order") || !root["order"].is_string()) return errorAt(name, "order", "missing or not a string");
    if (const std::string o = root["order"].get<std::string>(); o != "C")
        return errorAt(name, "order",
                       quoteForMessage(o) + ": only C order (last axis fastest) is supported" +
                           (o == "F" ? " (rewrite the array with order=\"C\")" : ""));
    if (root.contains("filters") && !root["filters"].is_null()) {
        const Json& fl = root["filters"];
        if (!fl.is_array()) return errorAt(name, "filters", "not null or a list");
        if (!fl.empty()) {
            std::string id = "?";
            if (fl[0].is_object() && fl[0].contains("id") && fl[0]["id"].is_string())
                id = fl[0]["id"].get<std::string>();
            return errorAt(name, "filters", "filter " + quoteForMessage(id) + ": filters are not supported");
        }
    }
    if (root.contains("dimension_separator")) {
        const Json& d = root["dimension_separator"];
        if (!d.is_string() || (d.get<std::string>() != "." && d.get<std::string>() != "/"))
            return errorAt(name, "dimension_separator", jsonExcerpt(d) + " is neither \".\" nor \"/\"");
        a.separator = d.get<std::string>()[0];
    }
    // compressor
    if (!root.contains("compressor")) return errorAt(name, "compressor", "missing (null for none)");
    if (const Json& c = root["compressor"]; !c.is_null()) {
        if (!c.is_object() || !c.contains("id") || !c["id"].is_string())
            return errorAt(name, "compressor", "not null or an object with an \"id\"");
        const std::string id = c["id"].get<std::string>();
        if (id == "zlib")
            a.codec = ZarrCodec::Zlib;
        else if (id == "gzip")
            a.codec = ZarrCodec::Gzip;
        else if (id == "zstd")
            a.codec = ZarrCodec::Zstd;
        else if (id == "blosc") {
            a.codec = ZarrCodec::Blosc;
            if (c.contains("cname") && c["cname"].is_string()) a.blosc_cname = c["cname"].get<std::string>();
        } else
            return errorAt(name, "compressor.id",
                           quoteForMessage(id) + " is not supported (zlib, gzip, zstd, blosc or null)");
    }
    // Sizes: leading axes of size 1, the grid against the limits, a chunk's bytes capped.
    for (size_t i = 0; i + 3 < n; ++i)
        if (a.shape[i] != 1)
            return errorAt(name, "shape[" + std::to_string(i) + "]",
                           "axis " + quoteForMessage(image.axes[i]) + " has " + std::to_string(a.shape[i]) +
                               " entries; only one time point and one channel can be read");
    for (int w = 0; w < 3; ++w) {
        a.dims[size_t(w)] = a.shape[n - 1 - size_t(w)];
        a.chunk_dims[size_t(w)] = a.chunks[n - 1 - size_t(w)];
    }
    if (Status s = checkDims(a.dims, a.type, limits, name, "shape"); !s.ok()) return s;
    uint64_t elems = 1;
    for (size_t i = 0; i < n; ++i)
        if (mulOverflow(elems, uint64_t(a.chunks[i]), &elems) || elems > limits.max_voxels ||
            elems > kZarrMaxChunkBytes)
            return errorAt(name, "chunks",
                           chunkShapeText(a) + ": a chunk is larger than the limit of " +
                               std::to_string(std::min<uint64_t>(limits.max_voxels, kZarrMaxChunkBytes)) + " elements");
    a.chunk_bytes = elems * scalarTypeSize(a.type);
    if (a.chunk_bytes > kZarrMaxChunkBytes)
        return errorAt(name, "chunks",
                       chunkShapeText(a) + ": a chunk is " + std::to_string(a.chunk_bytes) +
                           " bytes, more than the limit of " + std::to_string(kZarrMaxChunkBytes));
    uint64_t chunk_total = 1;
    for (int w = 0; w < 3; ++w) {
        a.chunk_count[size_t(w)] = (a.dims[size_t(w)] - 1) / a.chunk_dims[size_t(w)] + 1;
        chunk_total *= uint64_t(a.chunk_count[size_t(w)]);  // at most the voxel count: no overflow
    }
    // Each chunk is a file to open: tiny chunks over a huge grid would take days, not bytes.
    if (chunk_total > kZarrMaxChunks)
        return errorAt(name, "chunks",
                       chunkShapeText(a) + ": " + std::to_string(chunk_total) + " chunks, more than the limit of " +
                           std::to_string(kZarrMaxChunks));
    // fill_value (after dtype: its meaning depends on it). Missing is read as null.
    return parseFill(name, root.contains("fill_value") ? root["fill_value"] : Json(), a, &a.fill);
}

Status decodeZarrChunk(const ZarrArray& a, const uint8_t* data, size_t size, const std::string& chunk_name,
                       uint8_t* dst) {
    const uint64_t need = a.chunk_bytes;
    const char* codec = zarrCodecName(a.codec);
    auto sizeLie = [&](const std::string& got) {
        return errorAt(
            chunk_name, codec,
            "decodes to " + got + " bytes, but a " + chunkShapeText(a) + " chunk holds " + std::to_string(need));
    };
    switch (a.codec) {
        case ZarrCodec::None:
            if (size != need) return sizeLie(std::to_string(size));
            std::memcpy(dst, data, size);
            return Status::success();
        case ZarrCodec::Zlib:
        case ZarrCodec::Gzip: {
            SpanSource span(data, size);
            InflateSource inflate(&span, chunk_name, codec);
            size_t got = 0;
            if (Status s = inflate.read(dst, size_t(need), &got); !s.ok()) return s;
            if (got != need) return sizeLie(std::to_string(got));
            uint8_t extra = 0;
            if (Status s = inflate.read(&extra, 1, &got); !s.ok()) return s;
            if (got) return sizeLie("more than " + std::to_string(need));
            return Status::success();
        }
        case ZarrCodec::Zstd: {
            const unsigned long long content = ZSTD_getFrameContentSize(data, size);
            if (content == ZSTD_CONTENTSIZE_ERROR) return errorAt(chunk_name, codec, "not a zstd frame");
            if (content == ZSTD_CONTENTSIZE_UNKNOWN)
                return errorAt(chunk_name, codec, "the frame does not record its decoded size");
            if (content != need) return sizeLie(std::to_string(content));
            const size_t r = ZSTD_decompress(dst, size_t(need), data, size);
            if (ZSTD_isError(r)) return errorAt(chunk_name, codec, std::string("corrupt: ") + ZSTD_getErrorName(r));
            if (r != need) return sizeLie(std::to_string(r));
            return Status::success();
        }
        case ZarrCodec::Blosc: {
            size_t nbytes = 0;
            if (blosc_cbuffer_validate(data, size, &nbytes) != 0)
                return errorAt(chunk_name, codec, "not a valid blosc buffer (corrupt or truncated)");
            if (nbytes != need) return sizeLie(std::to_string(nbytes));
            size_t nb = 0, cbytes = 0, blocksize = 0;
            blosc_cbuffer_sizes(data, &nb, &cbytes, &blocksize);
            if (cbytes != size)
                return errorAt(chunk_name, codec,
                               "the header says " + std::to_string(cbytes) + " compressed bytes, the file holds " +
                                   std::to_string(size));
            const int r = blosc_decompress_ctx(data, dst, size_t(need), 1);
            if (r < 0)
                return errorAt(
                    chunk_name, codec,
                    "corrupt, or compressed with a codec this c-blosc lacks" +
                        (a.blosc_cname.empty() ? std::string() : " (" + quoteForMessage(a.blosc_cname) + ")") +
                        " (error " + std::to_string(r) + ")");
            if (uint64_t(r) != need) return sizeLie(std::to_string(r));
            return Status::success();
        }
    }
    return errorAt(chunk_name, codec, "unknown codec");
}

std::string zarrChunkKey(const ZarrArray& a, int64_t cx, int64_t cy, int64_t cz) {
    std::string key;
    for (size_t i = 0; i + 3 < a.shape.size(); ++i) {
        key.push_back('0');
        key.push_back(a.separator);
    }
    key.append(std::to_string(cz));
    key.push_back(a.separator);
    key.append(std::to_string(cy));
    key.push_back(a.separator);
    key.append(std::to_string(cx));
    return key;
}

Status parseZarrFromMemory(const uint8_t* data, size_t size, const std::string& name, const VolumeLimits& limits,
                           ZarrArray* array_out, std::vector<uint8_t>* chunk_out) {
    std::string_view all(reinterpret_cast<const char*>(data), size);
    const size_t p1 = all.find('\0');
    const size_t p2 = p1 == std::string_view::npos ? p1 : all.find('\0', p1 + 1);
    if (p2 == std::string_view::npos)
        return errorAt(name, "input", "needs .zattrs text, a NUL byte, .zarray text, a NUL byte, then a chunk");
    const std::string_view attrs = all.substr(0, p1), zarray = all.substr(p1 + 1, p2 - p1 - 1);
    if (attrs.size() > limits.max_header_bytes || zarray.size() > limits.max_header_bytes)
        return errorAt(name, "input", "metadata longer than the limit of " + std::to_string(limits.max_header_bytes));
    ZarrImage image;
    if (Status s = parseZarrAttrs(name + "/.zattrs", attrs, 0, &image); !s.ok()) return s;
    ZarrArray array;
    if (Status s = parseZarrArray(name + "/" + image.path + "/.zarray", zarray, image, limits, &array); !s.ok())
        return s;
    std::vector<uint8_t> chunk(size_t(array.chunk_bytes));
    if (Status s = decodeZarrChunk(array, data + p2 + 1, size - p2 - 1,
                                   name + "/" + image.path + "/" + zarrChunkKey(array, 0, 0, 0), chunk.data());
        !s.ok())
        return s;
    if (array_out) *array_out = std::move(array);
    if (chunk_out) *chunk_out = std::move(chunk);
    return Status::success();
}

}  // namespace ibvr::baker::detail
