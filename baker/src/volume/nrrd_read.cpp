// baker/src/volume/nrrd_read.cpp: the NRRD reader (attached .nrrd and detached .nhdr headers), after the
// NRRD0005 specification (teem.sourceforge.net/nrrd/format.html). Safe for untrusted input.
//
// What is read: `type` (every alias), `dimension: 3`, `sizes`, `endian`, `encoding` (raw, gzip/gz,
// ascii/text/txt), `spacings` or `space directions` (axis-aligned; see volume.h for flips and
// permutations), `space origin`, `data file` (one file; multi-file LIST / %d forms are refused),
// `line skip`, `byte skip` (-1 = the data is the last bytes of the file, raw encoding only; with gzip
// the skip applies to the decompressed stream, as in teem). Field names match case-insensitively
// with or without their blank ("data file" / "datafile"); `key:=value` pairs, comments and fields
// that do not affect the voxels or their placement (kinds, centers, labels, units, axis mins, ...)
// are accepted and ignored. Ignoring `axis mins`, `space` (RAS/LPS) and `centers` is deliberate: the
// peers (teem's gage, VTK) place voxels from space origin/directions alone, and so does ibvr.
// Without `space origin`, the box is centred on the world origin (docs/cli.md, "World space").
#include "volume_io.h"
#include "volume_text.h"

#include <cmath>
#include <map>

namespace ibvr::baker::detail {

namespace {

enum class NrrdEncoding { Raw, Gzip, Ascii };

struct NrrdHeader {
    std::map<std::string, std::string> fields;     // normalised name -> value
    std::map<std::string, std::string> spellings;  // normalised name -> name as written (messages)
    size_t data_offset = 0;                        // bytes after the blank line (attached data)
    bool has_blank_line = false;
};

std::string normaliseField(std::string_view name) {
    std::string s;
    for (char c : toLower(name))
        if (c != ' ') s += c;
    if (s == "centerings") s = "centers";
    return s;
}

Status parseHeader(const ReadRequest& req, NrrdHeader* h) {
    const std::string& name = req.name;
    const uint64_t cap = req.limits->max_header_bytes;
    std::string_view all(reinterpret_cast<const char*>(req.bytes), req.size);
    if (all.size() < 8 || all.substr(0, 7) != "NRRD000" || all[7] < '1' || all[7] > '5')
        return errorAt(name, "magic", "not a NRRD file (expected \"NRRD0001\" .. \"NRRD0005\")");
    size_t pos = all.find('\n');
    if (pos == std::string_view::npos || pos > 9)
        return errorAt(name, "magic", "the first line must be the magic \"NRRD000N\" alone");
    ++pos;
    int line_no = 1;
    while (true) {
        if (pos > cap) return errorAt(name, "header", "longer than the limit of " + std::to_string(cap) + " bytes");
        if (pos >= all.size()) {
            if (!req.whole)
                return errorAt(name, "header", "longer than the limit of " + std::to_string(cap) + " bytes");
            h->data_offset = all.size();
            return Status::success();  // a detached header may end at end of file
        }
        size_t nl = all.find('\n', pos);
        if (nl == std::string_view::npos) {
            if (!req.whole || all.size() - pos > cap)
                return errorAt(name, "header", "longer than the limit of " + std::to_string(cap) + " bytes");
            nl = all.size();
        }
        if (nl > cap) return errorAt(name, "header", "longer than the limit of " + std::to_string(cap) + " bytes");
        std::string_view line = all.substr(pos, nl - pos);
        ++line_no;
        pos = nl + 1;
        if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
        if (line.empty()) {
            h->has_blank_line = true;
            h->data_offset = pos > all.size() ? all.size() : pos;
            return Status::success();
        }
        if (line.front() == '#') continue;
        size_t kv = line.find(":=");
        size_t colon = line.find(": ");
        if (kv != std::string_view::npos && (colon == std::string_view::npos || kv < colon))
            continue;  // key/value pair
        if (colon == std::string_view::npos) {
            // "field:" with an empty value at end of line is legal for a few fields (content).
            if (!line.empty() && line.back() == ':')
                colon = line.size() - 1;
            else
                return errorAt(name, "header line " + std::to_string(line_no),
                               "not \"field: value\": " + quoteForMessage(line));
        }
        std::string field = normaliseField(trim(line.substr(0, colon)));
        std::string value(trim(colon + 2 <= line.size() ? line.substr(colon + 2) : std::string_view()));
        if (field.empty()) return errorAt(name, "header line " + std::to_string(line_no), "empty field name");
        if (h->fields.count(field)) return errorAt(name, std::string(trim(line.substr(0, colon))), "given twice");
        h->fields[field] = value;
        h->spellings[field] = std::string(trim(line.substr(0, colon)));
    }
}

Status parseVector(std::string_view tok, const std::string& name, const std::string& field, int axis, double v[3]) {
    tok = trim(tok);
    std::string where = axis >= 0 ? "axis " + std::to_string(axis) + " " : "";
    if (tok.size() < 2 || tok.front() != '(' || tok.back() != ')')
        return errorAt(name, field, where + "vector " + quoteForMessage(tok) + " is not \"(x,y,z)\"");
    auto parts = split(tok.substr(1, tok.size() - 2), ",", false);
    if (parts.size() != 3)
        return errorAt(name, field,
                       where + "vector " + quoteForMessage(tok) + " has " + std::to_string(parts.size()) +
                           " components; only 3-D space is supported");
    for (int c = 0; c < 3; ++c)
        if (!parseDouble(parts[c], &v[c]))
            return errorAt(name, field,
                           where + "vector " + quoteForMessage(tok) + " has a component that is not a finite number");
    return Status::success();
}

// "(a,b,c) (d,e,f) none ..." split at blanks outside parentheses.
std::vector<std::string_view> splitVectors(std::string_view s) {
    std::vector<std::string_view> out;
    size_t i = 0;
    while (i < s.size()) {
        while (i < s.size() && (s[i] == ' ' || s[i] == '\t')) ++i;
        if (i >= s.size()) break;
        size_t start = i;
        int depth = 0;
        while (i < s.size() && (depth > 0 || (s[i] != ' ' && s[i] != '\t'))) {
            if (s[i] == '(')
                ++depth;
            else if (s[i] == ')')
                --depth;
            ++i;
        }
        out.push_back(s.substr(start, i - start));
    }
    return out;
}

// What the header says about the payload and its placement: type, sizes, encoding, endianness,
// spacings or space directions, space origin.
Status nrrdLayout(const NrrdHeader& h, const ReadRequest& req, PayloadLayout* out, NrrdEncoding* out_encoding) {
    const std::string& name = req.name;
    auto has = [&](const char* f) { return h.fields.count(f) != 0; };
    auto get = [&](const char* f) -> const std::string& { return h.fields.at(f); };
    PayloadLayout& layout = *out;
    NrrdEncoding& encoding = *out_encoding;
    for (const char* required : {"type", "dimension", "sizes", "encoding"})
        if (!has(required))
            return errorAt(name, required, "missing (a NRRD header needs type, dimension, sizes and encoding)");

    if (!parseScalarTypeName(get("type"), &layout.type)) {
        std::string t = toLower(get("type"));
        if (t == "block") return errorAt(name, "type", "\"block\" data is not a scalar volume");
        if (t.find("long") != std::string::npos || t.find("64") != std::string::npos)
            return errorAt(
                name, "type",
                quoteForMessage(get("type")) + ": 64-bit integers are not supported (convert to int32 or float)");
        return errorAt(name, "type", "unknown type " + quoteForMessage(get("type")));
    }
    int64_t dimension = 0;
    if (!parseInt64(get("dimension"), &dimension))
        return errorAt(name, "dimension", quoteForMessage(get("dimension")) + " is not an integer");
    if (dimension != 3)
        return errorAt(name, "dimension",
                       std::to_string(dimension) + " axes; only 3-D scalar volumes are supported (dimension: 3)");
    auto size_tokens = split(get("sizes"), " \t", true);
    if (size_tokens.size() != 3)
        return errorAt(name, "sizes", "needs 3 sizes, got " + std::to_string(size_tokens.size()));
    for (int a = 0; a < 3; ++a)
        if (!parseInt64(size_tokens[a], &layout.file_dims[a]))
            return errorAt(
                name, "sizes",
                "axis " + std::to_string(a) + " size " + quoteForMessage(size_tokens[a]) + " is not an integer");
    if (Status s = checkDims(layout.file_dims, layout.type, *req.limits, name, "sizes"); !s.ok()) return s;

    {
        std::string e = toLower(get("encoding"));
        if (e == "raw")
            encoding = NrrdEncoding::Raw;
        else if (e == "gzip" || e == "gz")
            encoding = NrrdEncoding::Gzip;
        else if (e == "ascii" || e == "text" || e == "txt")
            encoding = NrrdEncoding::Ascii;
        else if (e == "bzip2" || e == "bz2" || e == "hex" || e == "zrl")
            return errorAt(name, "encoding",
                           quoteForMessage(get("encoding")) + " is not supported (use raw, gzip or ascii)");
        else
            return errorAt(name, "encoding", "unknown encoding " + quoteForMessage(get("encoding")));
    }
    if (has("endian")) {
        std::string e = toLower(get("endian"));
        if (e == "little")
            layout.big_endian = false;
        else if (e == "big")
            layout.big_endian = true;
        else
            return errorAt(name, "endian", quoteForMessage(get("endian")) + " is neither little nor big");
    } else if (scalarTypeSize(layout.type) > 1 && encoding != NrrdEncoding::Ascii) {
        return errorAt(name, "endian", std::string("missing (required for ") + scalarTypeName(layout.type) + " data)");
    }

    // Placement: space directions (preferred) or spacings; space origin.
    if (has("spacedirections")) {
        auto toks = splitVectors(get("spacedirections"));
        if (toks.size() != 3)
            return errorAt(name, "space directions", "needs 3 vectors, got " + std::to_string(toks.size()));
        double dirs[3][3];
        for (int a = 0; a < 3; ++a) {
            if (toLower(toks[a]) == "none")
                return errorAt(name, "space directions",
                               "axis " + std::to_string(a) + " is \"none\"; all 3 axes must be spatial");
            if (Status s = parseVector(toks[a], name, "space directions", a, dirs[a]); !s.ok()) return s;
        }
        if (Status s = axisAlignedLayout(dirs, name, "space directions", &layout); !s.ok()) return s;
    } else if (has("spacings")) {
        auto toks = split(get("spacings"), " \t", true);
        if (toks.size() != 3) return errorAt(name, "spacings", "needs 3 spacings, got " + std::to_string(toks.size()));
        for (int a = 0; a < 3; ++a) {
            if (!parseDouble(toks[a], &layout.step[a]))
                return errorAt(
                    name, "spacings",
                    "axis " + std::to_string(a) + " spacing " + quoteForMessage(toks[a]) + " is not a finite number");
            if (layout.step[a] == 0) return errorAt(name, "spacings", "axis " + std::to_string(a) + " spacing is zero");
        }
    }
    if (has("spaceorigin")) {
        double o[3];
        if (Status s = parseVector(get("spaceorigin"), name, "space origin", -1, o); !s.ok()) return s;
        layout.have_origin = true;
        for (int c = 0; c < 3; ++c) layout.origin[c] = o[c];
    }

    return Status::success();
}

// `line skip` and `byte skip` (-1: the data is the file's last bytes, raw only).
Status nrrdSkips(const NrrdHeader& h, const std::string& name, NrrdEncoding encoding, int64_t* line_skip_out,
                 int64_t* byte_skip_out) {
    auto has = [&](const char* f) { return h.fields.count(f) != 0; };
    auto get = [&](const char* f) -> const std::string& { return h.fields.at(f); };
    int64_t& line_skip = *line_skip_out;
    int64_t& byte_skip = *byte_skip_out;
    if (has("lineskip") && (!parseInt64(get("lineskip"), &line_skip) || line_skip < 0))
        return errorAt(name, "line skip", quoteForMessage(get("lineskip")) + " is not a non-negative integer");
    if (has("byteskip") && (!parseInt64(get("byteskip"), &byte_skip) || byte_skip < -1))
        return errorAt(name, "byte skip", quoteForMessage(get("byteskip")) + " is not an integer >= -1");
    if (byte_skip == -1 && encoding != NrrdEncoding::Raw)
        return errorAt(name, "byte skip", "-1 (data at the end of the file) is only allowed with raw encoding");

    return Status::success();
}

// The data: attached after the blank line, or in a detached file. `src` points into `file` or
// `span`, whichever is set.
struct NrrdData {
    std::unique_ptr<FileSource> file;
    std::unique_ptr<SpanSource> span;
    ByteSource* src = nullptr;
    std::string name, field = "data";
};

Status openNrrdData(const NrrdHeader& h, const ReadRequest& req, NrrdData* d) {
    const std::string& name = req.name;
    auto has = [&](const char* f) { return h.fields.count(f) != 0; };
    auto get = [&](const char* f) -> const std::string& { return h.fields.at(f); };
    std::unique_ptr<FileSource>& file = d->file;
    std::unique_ptr<SpanSource>& span = d->span;
    ByteSource*& src = d->src;
    std::string& data_name = d->name;
    data_name = name;
    if (has("datafile")) {
        std::string df = get("datafile");
        if (Status s = openDetachedData(req, df, "data file", &file, &data_name); !s.ok()) return s;
        src = file.get();
    } else {
        if (!h.has_blank_line)
            return errorAt(name, "data file", "missing: the header has no data after it and names no data file");
        if (req.path.empty() || req.whole) {
            span = std::make_unique<SpanSource>(req.bytes + h.data_offset, req.size - h.data_offset, !req.path.empty());
            src = span.get();
        } else {
            if (Status s = FileSource::open(req.path, h.data_offset, "data", &file); !s.ok()) return s;
            src = file.get();
        }
    }
    return Status::success();
}

}  // namespace

Status readNrrd(const ReadRequest& req, std::unique_ptr<Volume>* out) {
    const std::string& name = req.name;
    NrrdHeader h;
    if (Status s = parseHeader(req, &h); !s.ok()) return s;
    PayloadLayout layout;
    NrrdEncoding encoding;
    if (Status s = nrrdLayout(h, req, &layout, &encoding); !s.ok()) return s;
    int64_t line_skip = 0, byte_skip = 0;
    if (Status s = nrrdSkips(h, name, encoding, &line_skip, &byte_skip); !s.ok()) return s;
    NrrdData data;
    if (Status s = openNrrdData(h, req, &data); !s.ok()) return s;
    ByteSource* src = data.src;
    const std::string& data_name = data.name;
    const std::string& data_field = data.field;
    if (line_skip > 0)
        if (Status s = skipLines(*src, uint64_t(line_skip), data_name, "line skip"); !s.ok()) return s;

    const uint64_t expected = payloadBytes(layout);
    if (encoding == NrrdEncoding::Raw) {
        uint64_t skip = uint64_t(byte_skip < 0 ? 0 : byte_skip);
        if (byte_skip == -1) {
            int64_t rem = src->remaining();
            if (rem < 0 || uint64_t(rem) < expected)
                return errorAt(data_name, data_field,
                               "size mismatch: the data holds " + std::to_string(rem) + " bytes but " +
                                   std::to_string(expected) + " are needed");
            skip = uint64_t(rem) - expected;
        }
        if (skip)
            if (Status s = skipBytes(*src, skip, data_name, "byte skip"); !s.ok()) return s;
        return decodePayload(*src, layout, PayloadEncoding::Binary, true, data_name, data_field, *req.limits, out);
    }
    if (encoding == NrrdEncoding::Gzip) {
        InflateSource inflated(src, data_name, data_field + " (gzip)");
        if (byte_skip > 0)
            if (Status s = skipBytes(inflated, uint64_t(byte_skip), data_name, "byte skip"); !s.ok()) return s;
        return decodePayload(inflated, layout, PayloadEncoding::Binary, true, data_name, data_field + " (gzip)",
                             *req.limits, out);
    }
    if (byte_skip > 0)
        if (Status s = skipBytes(*src, uint64_t(byte_skip), data_name, "byte skip"); !s.ok()) return s;
    return decodePayload(*src, layout, PayloadEncoding::Ascii, true, data_name, data_field + " (ascii)", *req.limits,
                         out);
}

}  // namespace ibvr::baker::detail
