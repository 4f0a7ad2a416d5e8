// baker/src/volume/metaimage_read.cpp: the MetaImage reader (.mhd + data file, .mha with LOCAL data), after
// ITK's MetaIO. Safe for untrusted input.
//
// Read: NDims = 3, DimSize, ElementType (MET_CHAR, MET_UCHAR, MET_SHORT, MET_USHORT, MET_INT,
// MET_UINT, MET_FLOAT, MET_DOUBLE), ElementNumberOfChannels = 1, ElementSpacing (or ElementSize),
// Offset (or Origin / Position), TransformMatrix (or Rotation / Orientation; axis-aligned only, row
// i = direction of axis i as ITK writes it), BinaryData, BinaryDataByteOrderMSB /
// ElementByteOrderMSB, CompressedData (zlib or gzip), HeaderSize (-1 = data at the end of the file),
// ElementDataFile = LOCAL or one file beside the header (LIST and patterns are refused). Keys match
// case-sensitively, as MetaIO's do. Without an Offset the box is centred on the world origin.
#include "volume_io.h"
#include "volume_text.h"

#include <cmath>
#include <map>

namespace ibvr::baker::detail {

namespace {

using Fields = std::map<std::string, std::string>;

// The "Key = Value" lines up to ElementDataFile (MetaIO: always the last field; LOCAL data follows).
Status parseMetaHeader(const ReadRequest& req, Fields* fields, size_t* data_offset_out) {
    const std::string& name = req.name;
    Fields& f = *fields;
    size_t& data_offset = *data_offset_out;
    const uint64_t cap = req.limits->max_header_bytes;
    std::string_view all(reinterpret_cast<const char*>(req.bytes), req.size);
    size_t pos = 0;
    data_offset = 0;
    bool found_data_file = false;
    int line_no = 0;
    while (pos < all.size()) {
        if (pos > cap) return errorAt(name, "header", "longer than the limit of " + std::to_string(cap) + " bytes");
        size_t nl = all.find('\n', pos);
        if (nl == std::string_view::npos) {
            if (!req.whole)
                return errorAt(name, "header", "longer than the limit of " + std::to_string(cap) + " bytes");
            nl = all.size();
        }
        std::string_view line = all.substr(pos, nl - pos);
        pos = nl + 1 > all.size() ? all.size() : nl + 1;
        ++line_no;
        if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
        if (trim(line).empty()) continue;
        size_t eq = line.find('=');
        if (eq == std::string_view::npos)
            return errorAt(name, "header line " + std::to_string(line_no),
                           "not \"Key = Value\": " + quoteForMessage(line));
        std::string key(trim(line.substr(0, eq)));
        std::string value(trim(line.substr(eq + 1)));
        if (key.empty()) return errorAt(name, "header line " + std::to_string(line_no), "empty key");
        if (f.count(key)) return errorAt(name, key, "given twice");
        f[key] = value;
        if (key == "ElementDataFile") {
            found_data_file = true;
            data_offset = pos;
            break;
        }
    }
    if (!found_data_file) return errorAt(name, "ElementDataFile", "missing (it must be the header's last field)");
    return Status::success();
}

// What the header says about the voxels: type, sizes, spacing, axes, origin, byte order,
// compression and the bytes to skip before the data (-1: the data is the file's last bytes).
struct MetaLayout {
    PayloadLayout layout;
    bool compressed = false;
    int64_t header_size = 0;
};

Status metaLayout(const ReadRequest& req, Fields& f, MetaLayout* out) {
    const std::string& name = req.name;
    auto has = [&](const char* k) { return f.count(k) != 0; };
    auto first = [&](std::initializer_list<const char*> keys) -> const char* {
        for (const char* k : keys)
            if (has(k)) return k;
        return nullptr;
    };

    if (has("ObjectType") && toLower(f["ObjectType"]) != "image")
        return errorAt(name, "ObjectType", quoteForMessage(f["ObjectType"]) + " is not Image");
    if (!has("NDims")) return errorAt(name, "NDims", "missing");
    int64_t ndims = 0;
    if (!parseInt64(f["NDims"], &ndims) || ndims != 3)
        return errorAt(name, "NDims", quoteForMessage(f["NDims"]) + ": only 3-D images are supported");
    if (has("ElementNumberOfChannels")) {
        int64_t ch = 0;
        if (!parseInt64(f["ElementNumberOfChannels"], &ch) || ch != 1)
            return errorAt(
                name, "ElementNumberOfChannels",
                quoteForMessage(f["ElementNumberOfChannels"]) + ": only scalar (1-channel) images are supported");
    }
    PayloadLayout& layout = out->layout;
    if (!has("ElementType")) return errorAt(name, "ElementType", "missing");
    {
        static const std::pair<const char*, ScalarType> kTypes[] = {
            {"MET_CHAR", ScalarType::Int8},     {"MET_UCHAR", ScalarType::UInt8},    {"MET_SHORT", ScalarType::Int16},
            {"MET_USHORT", ScalarType::UInt16}, {"MET_INT", ScalarType::Int32},      {"MET_UINT", ScalarType::UInt32},
            {"MET_FLOAT", ScalarType::Float32}, {"MET_DOUBLE", ScalarType::Float64},
        };
        bool ok = false;
        for (auto& [n, t] : kTypes)
            if (f["ElementType"] == n) layout.type = t, ok = true;
        if (!ok) return errorAt(name, "ElementType", "unsupported element type " + quoteForMessage(f["ElementType"]));
    }
    if (!has("DimSize")) return errorAt(name, "DimSize", "missing");
    auto dims = split(f["DimSize"], " \t", true);
    if (dims.size() != 3) return errorAt(name, "DimSize", "needs 3 sizes, got " + std::to_string(dims.size()));
    for (int a = 0; a < 3; ++a)
        if (!parseInt64(dims[a], &layout.file_dims[a]))
            return errorAt(name, "DimSize",
                           "axis " + std::to_string(a) + " size " + quoteForMessage(dims[a]) + " is not an integer");
    if (Status s = checkDims(layout.file_dims, layout.type, *req.limits, name, "DimSize"); !s.ok()) return s;

    auto vec3 = [&](const char* key, double v[3]) -> Status {
        auto t = split(f[key], " \t", true);
        if (t.size() != 3) return errorAt(name, key, "needs 3 numbers, got " + std::to_string(t.size()));
        for (int a = 0; a < 3; ++a)
            if (!parseDouble(t[a], &v[a])) return errorAt(name, key, quoteForMessage(t[a]) + " is not a finite number");
        return Status::success();
    };
    auto boolean = [&](const char* key, bool* v) -> Status {
        std::string s = toLower(f[key]);
        if (s == "true" || s == "1")
            *v = true;
        else if (s == "false" || s == "0")
            *v = false;
        else
            return errorAt(name, key, quoteForMessage(f[key]) + " is neither True nor False");
        return Status::success();
    };

    double spacing[3] = {1, 1, 1};
    if (const char* k = first({"ElementSpacing", "ElementSize"})) {
        if (Status s = vec3(k, spacing); !s.ok()) return s;
        for (int a = 0; a < 3; ++a)
            if (spacing[a] == 0) return errorAt(name, k, "axis " + std::to_string(a) + " spacing is zero");
    }
    double dirs[3][3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
    if (const char* k = first({"TransformMatrix", "Rotation", "Orientation"})) {
        auto t = split(f[k], " \t", true);
        if (t.size() != 9) return errorAt(name, k, "needs 9 numbers, got " + std::to_string(t.size()));
        for (int i = 0; i < 9; ++i)
            if (!parseDouble(t[size_t(i)], &dirs[i / 3][i % 3]))
                return errorAt(name, k, quoteForMessage(t[size_t(i)]) + " is not a finite number");
        for (int a = 0; a < 3; ++a) {
            double n = std::sqrt(dirs[a][0] * dirs[a][0] + dirs[a][1] * dirs[a][1] + dirs[a][2] * dirs[a][2]);
            if (!(n > 0)) return errorAt(name, k, "row " + std::to_string(a) + " is zero");
            for (int c = 0; c < 3; ++c) dirs[a][c] = dirs[a][c] / n * spacing[a];
        }
        if (Status s = axisAlignedLayout(dirs, name, k, &layout); !s.ok()) return s;
    } else {
        for (int a = 0; a < 3; ++a) layout.step[a] = spacing[a];
    }
    if (const char* k = first({"Offset", "Origin", "Position"})) {
        double o[3];
        if (Status s = vec3(k, o); !s.ok()) return s;
        layout.have_origin = true;
        for (int c = 0; c < 3; ++c) layout.origin[c] = o[c];
    }
    bool binary = true, msb = false;
    bool& compressed = out->compressed;
    if (has("BinaryData"))
        if (Status s = boolean("BinaryData", &binary); !s.ok()) return s;
    if (!binary) return errorAt(name, "BinaryData", "ASCII MetaImage data is not supported");
    if (const char* k = first({"BinaryDataByteOrderMSB", "ElementByteOrderMSB"}))
        if (Status s = boolean(k, &msb); !s.ok()) return s;
    layout.big_endian = msb;
    if (has("CompressedData"))
        if (Status s = boolean("CompressedData", &compressed); !s.ok()) return s;
    int64_t& header_size = out->header_size;
    if (has("HeaderSize") && (!parseInt64(f["HeaderSize"], &header_size) || header_size < -1))
        return errorAt(name, "HeaderSize", quoteForMessage(f["HeaderSize"]) + " is not an integer >= -1");
    if (header_size == -1 && compressed)
        return errorAt(name, "HeaderSize", "-1 (data at the end of the file) cannot be used with compressed data");

    return Status::success();
}

}  // namespace

Status readMetaImage(const ReadRequest& req, std::unique_ptr<Volume>* out) {
    const std::string& name = req.name;
    Fields f;
    size_t data_offset = 0;
    if (Status s = parseMetaHeader(req, &f, &data_offset); !s.ok()) return s;
    MetaLayout ml;
    if (Status s = metaLayout(req, f, &ml); !s.ok()) return s;
    const PayloadLayout& layout = ml.layout;
    int64_t header_size = ml.header_size;
    const bool compressed = ml.compressed;
    std::unique_ptr<FileSource> file;
    std::unique_ptr<SpanSource> span;
    ByteSource* src = nullptr;
    std::string data_name = name;
    const std::string df = f["ElementDataFile"];
    if (df == "LOCAL") {
        if (req.whole) {
            span = std::make_unique<SpanSource>(req.bytes + data_offset, req.size - data_offset, !req.path.empty());
            src = span.get();
        } else {
            if (Status s = FileSource::open(req.path, data_offset, "ElementDataFile", &file); !s.ok()) return s;
            src = file.get();
        }
    } else {
        if (Status s = openDetachedData(req, df, "ElementDataFile", &file, &data_name); !s.ok()) return s;
        src = file.get();
    }
    const uint64_t expected = payloadBytes(layout);
    if (header_size == -1) {
        int64_t rem = src->remaining();
        if (rem < 0 || uint64_t(rem) < expected)
            return errorAt(data_name, "data",
                           "size mismatch: the data holds " + std::to_string(rem) + " bytes but " +
                               std::to_string(expected) + " are needed");
        header_size = int64_t(uint64_t(rem) - expected);
    }
    if (header_size > 0)
        if (Status s = skipBytes(*src, uint64_t(header_size), data_name, "HeaderSize"); !s.ok()) return s;
    if (compressed) {
        InflateSource inflated(src, data_name, "data (zlib)");
        return decodePayload(inflated, layout, PayloadEncoding::Binary, true, data_name, "data (zlib)", *req.limits,
                             out);
    }
    return decodePayload(*src, layout, PayloadEncoding::Binary, true, data_name, "data", *req.limits, out);
}

}  // namespace ibvr::baker::detail
