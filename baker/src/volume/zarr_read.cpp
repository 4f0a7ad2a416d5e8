// baker/src/volume/zarr_read.cpp: the OME-Zarr reader (NGFF 0.4 multiscales over Zarr v2 arrays), after
// the NGFF 0.4 specification and the Zarr v2 storage specification. Safe for untrusted input.
//
// VOLUME is the image's directory (NAME.zarr, or any directory whose .zattrs holds "multiscales").
// Read:
//   .zattrs: multiscales[0] (a file with several images reads the first); "version" "0.4" when
//     given; "axes" of 3 to 5 entries, the last three the space axes z, y, x in that order (x
//     fastest), any before them a time ("t") or channel ("c") axis of size 1; datasets[K].path for
//     --resolution-level K (0 = the first listed, full resolution by NGFF's rule); the dataset's
//     coordinateTransformations (a "scale", then optionally a "translation"), then the
//     multiscales-level ones if any. Voxel (i, j, k) sits at translation + (i, j, k) * scale,
//     node-centred (NGFF: the translation is voxel 0's centre). A negative scale flips the axis as
//     NRRD's negative space directions do. Units ("unit") are taken as written, not converted.
//   .zarray: zarr_format 2; shape; chunks (edge chunks are stored full-size and cropped); dtype
//     |i1 |u1 <i2 <u2 <i4 <u4 <f4 <f8 and the big-endian ones (>i2 ... >f8); compressor null, zlib,
//     gzip, zstd or blosc (any of the codecs the system's c-blosc 1.21 was built with, shuffle or
//     not); fill_value a number, "NaN", "Infinity", "-Infinity" or null (read as 0); order "C";
//     filters null or []; dimension_separator "." or "/". A chunk file that is absent is the fill
//     value throughout (zarr's write_empty_chunks=False leaves such chunks out).
//   .zgroup, when present: zarr_format 2.
// Refused, each with one line "<file>: <field>: <problem>": order "F", any filter, other dtypes and
// codecs, a time/channel axis longer than 1, axes not ending in z, y, x, a transformation given by
// "path", a level out of range, a dataset path leaving the image's directory, --array, and a
// chunk that decodes to anything but exactly its size (named by its file). Caps before allocation:
// .zattrs/.zarray at most VolumeLimits::max_header_bytes, the grid by checkDims, a decoded chunk
// at most kZarrMaxChunkBytes and max_voxels elements, at most kZarrMaxChunks chunks, a chunk file at most a little more
// than its decoded size. Files are opened non-blocking and must be regular files (a FIFO cannot hang a read).
//
// Storage: the grid in its own type in one ScratchBuffer (anonymous memory up to the scratch limit,
// an unlinked file beyond), read in place by a GridVolume; chunks are decoded a few at a time (one
// chunk buffer per worker thread) and copied, cropped, into it.
#include "zarr_read.h"

#include "grid_volume.h"
#include "volume_text.h"

#include <blosc.h>
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>
#include <zstd.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <limits>
#include <mutex>
#include <thread>

namespace ibvr::baker::detail {

namespace {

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

// Reads a whole regular file of at most max_bytes. Non-blocking open: a FIFO or device in the
// image's directory is refused instead of blocking. *missing: the file does not exist.
Status readSmallFile(const std::string& path, const std::string& field, uint64_t max_bytes, std::string* out,
                     bool* missing = nullptr) {
    if (missing) *missing = false;
    const int fd = ::open(path.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC);
    if (fd < 0) {
        const int e = errno;
        if (missing && (e == ENOENT || e == ENOTDIR)) {
            *missing = true;
            return Status::success();
        }
        return errorAt(path, field, std::string("cannot open: ") + std::strerror(e));
    }
    struct stat st {};
    if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
        ::close(fd);
        return errorAt(path, field, "not a regular file");
    }
    if (uint64_t(st.st_size) > max_bytes) {
        ::close(fd);
        return errorAt(path, field,
                       "the file is " + std::to_string(uint64_t(st.st_size)) + " bytes, more than the limit of " +
                           std::to_string(max_bytes));
    }
    out->resize(size_t(st.st_size));
    size_t done = 0;
    while (done < out->size()) {
        const ssize_t got = ::pread(fd, out->data() + done, out->size() - done, off_t(done));
        if (got < 0 && errno == EINTR) continue;
        if (got <= 0) break;
        done += size_t(got);
    }
    ::close(fd);
    if (done != out->size()) return errorAt(path, field, "read error (the file shrank while it was read?)");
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

// ---- The reader over a directory ------------------------------------------------------------------

bool isZarrDirectory(const std::string& path, const VolumeLimits& limits) {
    std::string p = path;
    while (p.size() > 1 && p.back() == '/') p.pop_back();
    if (endsWith(p, ".zarr")) return true;
    std::string text;
    bool missing = false;
    if (!readSmallFile(p + "/.zattrs", ".zattrs", limits.max_header_bytes, &text, &missing).ok() || missing)
        return false;
    return text.find("\"multiscales\"") != std::string::npos;
}

namespace {

// Decodes every chunk of `a` (stored under `dir`) into `grid` (x fastest, the file's byte order).
Status decodeAllChunks(const ZarrArray& a, const std::string& dir, uint8_t* grid) {
    const size_t elem = scalarTypeSize(a.type);
    const int64_t nx = a.dims[0], ny = a.dims[1];
    const int64_t chx = a.chunk_dims[0], chy = a.chunk_dims[1], chz = a.chunk_dims[2];
    const uint64_t total = uint64_t(a.chunk_count[0]) * uint64_t(a.chunk_count[1]) * uint64_t(a.chunk_count[2]);
    // A stored chunk is at most a little larger than its decoded bytes (zlib, zstd and blosc all
    // bound their expansion well below this); an uncompressed one is exactly its size.
    const uint64_t max_file = a.codec == ZarrCodec::None ? a.chunk_bytes : a.chunk_bytes + a.chunk_bytes / 16 + 4096;
    // One fill row (the widest a chunk writes), for chunks that are not stored.
    std::vector<uint8_t> fill_row(size_t(chx) * elem);
    for (int64_t i = 0; i < chx; ++i) std::memcpy(fill_row.data() + size_t(i) * elem, a.fill.data(), elem);

    unsigned workers = std::max(1u, std::min(4u, std::thread::hardware_concurrency()));
    // Keep the chunk buffers of all workers within about 1 GiB.
    workers = unsigned(std::max<uint64_t>(1, std::min<uint64_t>(workers, (uint64_t(1) << 30) / (2 * max_file + 1))));
    workers = unsigned(std::min<uint64_t>(workers, total));
    std::atomic<uint64_t> next{0};
    std::atomic<bool> stop{false};
    std::mutex error_mutex;
    uint64_t error_index = std::numeric_limits<uint64_t>::max();
    Status error = Status::success();

    auto work = [&]() {
        std::string stored;
        std::vector<uint8_t> chunk(size_t(a.chunk_bytes));
        for (;;) {
            if (stop) break;
            const uint64_t i = next.fetch_add(1);
            if (i >= total) break;
            const int64_t cx = int64_t(i % uint64_t(a.chunk_count[0]));
            const int64_t cy = int64_t((i / uint64_t(a.chunk_count[0])) % uint64_t(a.chunk_count[1]));
            const int64_t cz = int64_t(i / (uint64_t(a.chunk_count[0]) * uint64_t(a.chunk_count[1])));
            const std::string file = dir + "/" + zarrChunkKey(a, cx, cy, cz);
            bool missing = false;
            Status s = readSmallFile(file, "chunk", max_file, &stored, &missing);
            if (!s.ok() && s.message.find("more than the limit") != std::string::npos)
                s = errorAt(file, "chunk",
                            "the file is larger than a " + chunkShapeText(a) + " chunk of " +
                                std::to_string(a.chunk_bytes) + " bytes can be stored " + zarrCodecName(a.codec) +
                                " (at most " + std::to_string(max_file) + " bytes)");
            if (s.ok() && !missing)
                s = decodeZarrChunk(a, reinterpret_cast<const uint8_t*>(stored.data()), stored.size(), file,
                                    chunk.data());
            if (!s.ok()) {
                std::lock_guard<std::mutex> lock(error_mutex);
                // Chunks are claimed in order, so the lowest failing one is the same on every run.
                if (i < error_index) error_index = i, error = s;
                stop = true;
                break;
            }
            const int64_t x0 = cx * chx, y0 = cy * chy, z0 = cz * chz;
            const int64_t ex = std::min(chx, nx - x0), ey = std::min(chy, ny - y0), ez = std::min(chz, a.dims[2] - z0);
            for (int64_t z = 0; z < ez; ++z)
                for (int64_t y = 0; y < ey; ++y) {
                    uint8_t* d = grid + size_t(((z0 + z) * ny + (y0 + y)) * nx + x0) * elem;
                    const uint8_t* src = missing ? fill_row.data() : chunk.data() + size_t((z * chy + y) * chx) * elem;
                    std::memcpy(d, src, size_t(ex) * elem);
                }
        }
    };
    std::vector<std::thread> pool;
    for (unsigned w = 1; w < workers; ++w) pool.emplace_back(work);
    work();
    for (auto& t : pool) t.join();
    return error;
}

}  // namespace

Status readZarr(const std::string& path_in, const VolumeLimits& limits, const VolumeSelection& select,
                std::unique_ptr<Volume>* out) {
    out->reset();
    std::string path = path_in;
    while (path.size() > 1 && path.back() == '/') path.pop_back();
    if (!select.array.empty())
        return errorAt(
            path, "--array",
            "an OME-Zarr image holds one array per resolution level; choose a level with --resolution-level");
    std::string text;
    bool missing = false;
    // .zgroup is optional; when present it must be a Zarr v2 group.
    if (Status s = readSmallFile(path + "/.zgroup", "zarr_format", limits.max_header_bytes, &text, &missing); !s.ok())
        return s;
    if (!missing) {
        Json group;
        if (Status s = parseJson(path + "/.zgroup", text, &group); !s.ok()) return s;
        int64_t v = 0;
        if (!group.contains("zarr_format") || !getInt(group["zarr_format"], &v) || v != 2)
            return errorAt(path + "/.zgroup", "zarr_format", "not 2: only Zarr v2 is supported");
    }
    const std::string attrs_name = path + "/.zattrs";
    if (Status s = readSmallFile(attrs_name, "multiscales", limits.max_header_bytes, &text); !s.ok()) return s;
    ZarrImage image;
    if (Status s = parseZarrAttrs(attrs_name, text, select.level, &image); !s.ok()) return s;
    const std::string array_dir = path + "/" + image.path;
    const std::string array_name = array_dir + "/.zarray";
    if (Status s = readSmallFile(array_name, "zarr_format", limits.max_header_bytes, &text, &missing); !s.ok())
        return s;
    if (missing)
        return errorAt(array_name, "file",
                       "missing: level " + std::to_string(select.level) + " (" + quoteForMessage(image.path) +
                           ") has no array metadata");
    ZarrArray array;
    if (Status s = parseZarrArray(array_name, text, image, limits, &array); !s.ok()) return s;

    PayloadLayout layout;
    layout.file_dims = array.dims;
    layout.type = array.type;
    layout.big_endian = array.big_endian;
    layout.have_origin = true;
    VolumeInfo info;
    info.source = path;
    info.source_type = array.type;
    info.dims = array.dims;
    for (int w = 0; w < 3; ++w) {
        const size_t a = size_t(w);
        layout.step[a] = image.scale[a];
        info.spacing[a] = std::fabs(image.scale[a]);
        // A negative scale flips the axis: the grid starts at the far end, every voxel keeps its place.
        info.origin[a] = image.translation[a] + (image.scale[a] < 0 ? double(array.dims[a] - 1) * image.scale[a] : 0.0);
        if (!std::isfinite(info.origin[a]) || !std::isfinite(info.spacing[a]))
            return errorAt(attrs_name, "coordinateTransformations", "the placement is not finite");
    }
    ScratchBuffer buffer;
    if (Status s = ScratchBuffer::create(payloadBytes(layout), "the decoded voxels of " + path, &buffer); !s.ok())
        return s;
    if (Status s = decodeAllChunks(array, array_dir, buffer.data()); !s.ok()) return s;
    buffer.doneWriting();
    auto volume =
        std::make_unique<GridVolume>(std::move(info), std::move(buffer), gridLayoutFor(layout, hostIsBigEndian()));
    if (Status s = volume->scanRange(0, path, "data"); !s.ok()) return s;
    *out = std::move(volume);
    return Status::success();
}

}  // namespace ibvr::baker::detail
