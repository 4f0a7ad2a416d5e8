// baker/src/mesh/mesh_io.cpp: PLY (ascii, binary LE/BE), OBJ and OFF readers for user proxies, the
// binary PLY writer, and the baker's atomic file write. Readers are safe for untrusted input: caps
// are checked before allocation, reads are bounds-checked by subtraction, errors name the field.
#include <ibvr/baker/mesh_io.h>
#include <ibvr/formats/file_write.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <string_view>

namespace ibvr::baker {

namespace {

// ---- Text scanning ---------------------------------------------------------------------------

struct Cursor {
    const char* data;
    size_t size;
    size_t pos = 0;
    uint64_t line = 1;

    bool atEnd() const { return pos >= size; }
    // Next line without its terminator (handles \n, \r\n).
    std::string_view nextLine() {
        size_t start = pos;
        while (pos < size && data[pos] != '\n') ++pos;
        size_t end = pos;
        if (pos < size) ++pos;
        if (end > start && data[end - 1] == '\r') --end;
        ++line;
        return std::string_view(data + start, end - start);
    }
};

std::string_view trim(std::string_view s) {
    while (!s.empty() && (s.front() == ' ' || s.front() == '\t' || s.front() == '\r')) s.remove_prefix(1);
    while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r')) s.remove_suffix(1);
    return s;
}

// Splits on blanks into at most `max` tokens; returns false when there are more.
bool tokens(std::string_view s, std::vector<std::string_view>* out, size_t max) {
    out->clear();
    size_t i = 0;
    while (i < s.size()) {
        while (i < s.size() && (s[i] == ' ' || s[i] == '\t' || s[i] == '\r')) ++i;
        if (i >= s.size()) break;
        size_t j = i;
        while (j < s.size() && s[j] != ' ' && s[j] != '\t' && s[j] != '\r') ++j;
        if (out->size() >= max) return false;
        out->push_back(s.substr(i, j - i));
        i = j;
    }
    return true;
}

bool parseDouble(std::string_view s, double* v) {
    if (!s.empty() && s.front() == '+') s.remove_prefix(1);
    auto r = std::from_chars(s.data(), s.data() + s.size(), *v);
    return r.ec == std::errc() && r.ptr == s.data() + s.size();
}

bool parseInt(std::string_view s, int64_t* v) {
    if (!s.empty() && s.front() == '+') s.remove_prefix(1);
    auto r = std::from_chars(s.data(), s.data() + s.size(), *v);
    return r.ec == std::errc() && r.ptr == s.data() + s.size();
}

std::string where(const std::string& name, uint64_t line) { return name + ": line " + std::to_string(line); }

Status addPolygon(const std::vector<int64_t>& idx, const std::string& ctx, const MeshLimits& limits, Mesh* m) {
    if (idx.size() < 3) return Status::error(ctx + ": face: fewer than 3 vertices");
    const uint64_t nv = m->positions.size();
    for (int64_t i : idx)
        if (i < 0 || uint64_t(i) >= nv)
            return Status::error(ctx + ": face: vertex index " + std::to_string(i) + " out of range (" +
                                 std::to_string(nv) + " vertices)");
    if (m->triangles.size() + (idx.size() - 2) > limits.max_triangles)
        return Status::error(ctx + ": face: more than " + std::to_string(limits.max_triangles) + " triangles");
    for (size_t k = 1; k + 1 < idx.size(); ++k)
        m->triangles.push_back({uint32_t(idx[0]), uint32_t(idx[k]), uint32_t(idx[k + 1])});
    return Status::success();
}

// ---- OBJ -------------------------------------------------------------------------------------

Status parseObj(const char* data, size_t size, const std::string& name, const MeshLimits& limits, Mesh* out) {
    Cursor c{data, size};
    std::vector<std::string_view> tok;
    std::vector<int64_t> idx;
    while (!c.atEnd()) {
        uint64_t line = c.line;
        std::string_view l = trim(c.nextLine());
        if (l.empty() || l.front() == '#') continue;
        if (!tokens(l, &tok, size_t(limits.max_face_vertices) + 1))
            return Status::error(where(name, line) + ": too many values (more than " +
                                 std::to_string(limits.max_face_vertices) + " corners?)");
        if (tok[0] == "v") {
            if (tok.size() < 4 || tok.size() > 8) return Status::error(where(name, line) + ": v: expected x y z");
            if (out->positions.size() >= limits.max_vertices)
                return Status::error(where(name, line) + ": v: more than " + std::to_string(limits.max_vertices) +
                                     " vertices");
            std::array<double, 3> p{};
            for (int k = 0; k < 3; ++k)
                if (!parseDouble(tok[size_t(k) + 1], &p[size_t(k)]) || !std::isfinite(p[size_t(k)]))
                    return Status::error(where(name, line) + ": v: not a finite number");
            out->positions.push_back(p);
        } else if (tok[0] == "f") {
            idx.clear();
            for (size_t k = 1; k < tok.size(); ++k) {
                std::string_view t = tok[k];
                t = t.substr(0, t.find('/'));  // v, v/vt, v//vn, v/vt/vn
                int64_t i = 0;
                if (!parseInt(t, &i) || i == 0) return Status::error(where(name, line) + ": f: bad vertex index");
                // 1-based; negative counts back from the latest vertex.
                i = i > 0 ? i - 1 : int64_t(out->positions.size()) + i;
                idx.push_back(i);
            }
            if (Status s = addPolygon(idx, where(name, line), limits, out); !s.ok()) return s;
        }
        // vt, vn, o, g, s, usemtl, mtllib, l, p: not geometry of a closed surface; ignored.
    }
    return Status::success();
}

// ---- OFF -------------------------------------------------------------------------------------

Status parseOff(const char* data, size_t size, const std::string& name, const MeshLimits& limits, Mesh* out) {
    Cursor c{data, size};
    std::vector<std::string_view> tok;
    auto nextContent = [&](std::string_view* l, uint64_t* line) {
        while (!c.atEnd()) {
            *line = c.line;
            std::string_view s = c.nextLine();
            size_t hash = s.find('#');
            if (hash != std::string_view::npos) s = s.substr(0, hash);
            s = trim(s);
            if (!s.empty()) {
                *l = s;
                return true;
            }
        }
        return false;
    };
    std::string_view l;
    uint64_t line = 0;
    if (!nextContent(&l, &line)) return Status::error(name + ": header: empty file");
    // OFF, COFF, NOFF, CNOFF, STOFF...: the extra per-vertex values follow x y z and are ignored.
    if (l.size() < 3 || l.substr(l.size() - 3) != "OFF") {
        // "OFF nv nf ne" on one line is also seen in the wild.
        if (!tokens(l, &tok, 4) || tok.empty() || tok[0].size() < 3 || tok[0].substr(tok[0].size() - 3) != "OFF")
            return Status::error(name + ": header: not an OFF file (first line must end in OFF)");
        l = trim(l.substr(tok[0].size()));
    } else {
        if (!nextContent(&l, &line)) return Status::error(name + ": counts: missing");
    }
    if (!tokens(l, &tok, 3) || tok.size() < 2)
        return Status::error(where(name, line) + ": counts: expected nv nf [ne]");
    int64_t nv = 0, nf = 0;
    if (!parseInt(tok[0], &nv) || !parseInt(tok[1], &nf) || nv < 0 || nf < 0)
        return Status::error(where(name, line) + ": counts: not non-negative integers");
    if (uint64_t(nv) > limits.max_vertices)
        return Status::error(where(name, line) + ": vertex count " + std::to_string(nv) + " exceeds the limit " +
                             std::to_string(limits.max_vertices));
    if (uint64_t(nf) > limits.max_faces)
        return Status::error(where(name, line) + ": face count " + std::to_string(nf) + " exceeds the limit " +
                             std::to_string(limits.max_faces));
    // Each vertex line needs at least 6 bytes ("0 0 0\n"), each face 8: cap reservations by the file.
    out->positions.reserve(size_t(std::min<uint64_t>(uint64_t(nv), size / 6)));
    for (int64_t v = 0; v < nv; ++v) {
        if (!nextContent(&l, &line))
            return Status::error(name + ": vertex " + std::to_string(v) + ": missing (file truncated)");
        if (!tokens(l, &tok, 16) || tok.size() < 3)
            return Status::error(where(name, line) + ": vertex: expected x y z");
        std::array<double, 3> p{};
        for (int k = 0; k < 3; ++k)
            if (!parseDouble(tok[size_t(k)], &p[size_t(k)]) || !std::isfinite(p[size_t(k)]))
                return Status::error(where(name, line) + ": vertex: not a finite number");
        out->positions.push_back(p);
    }
    std::vector<int64_t> idx;
    out->triangles.reserve(size_t(std::min<uint64_t>(uint64_t(nf), size / 8)));
    for (int64_t f = 0; f < nf; ++f) {
        if (!nextContent(&l, &line))
            return Status::error(name + ": face " + std::to_string(f) + ": missing (file truncated)");
        if (!tokens(l, &tok, size_t(limits.max_face_vertices) + 8) || tok.empty())
            return Status::error(where(name, line) + ": face: too many values");
        int64_t n = 0;
        if (!parseInt(tok[0], &n) || n < 3 || uint64_t(n) > limits.max_face_vertices || size_t(n) + 1 > tok.size())
            return Status::error(where(name, line) + ": face: bad corner count");
        idx.clear();
        for (int64_t k = 0; k < n; ++k) {
            int64_t i = 0;
            if (!parseInt(tok[size_t(k) + 1], &i)) return Status::error(where(name, line) + ": face: bad vertex index");
            idx.push_back(i);
        }
        if (Status s = addPolygon(idx, where(name, line), limits, out); !s.ok()) return s;
    }
    return Status::success();
}

// ---- PLY -------------------------------------------------------------------------------------

enum class PlyType { Int8, UInt8, Int16, UInt16, Int32, UInt32, Float32, Float64 };

bool plyType(std::string_view s, PlyType* t) {
    static const struct {
        const char* a;
        const char* b;
        PlyType t;
    } kTypes[] = {{"char", "int8", PlyType::Int8},        {"uchar", "uint8", PlyType::UInt8},
                  {"short", "int16", PlyType::Int16},     {"ushort", "uint16", PlyType::UInt16},
                  {"int", "int32", PlyType::Int32},       {"uint", "uint32", PlyType::UInt32},
                  {"float", "float32", PlyType::Float32}, {"double", "float64", PlyType::Float64}};
    for (const auto& k : kTypes)
        if (s == k.a || s == k.b) {
            *t = k.t;
            return true;
        }
    return false;
}

size_t plySize(PlyType t) {
    switch (t) {
        case PlyType::Int8:
        case PlyType::UInt8: return 1;
        case PlyType::Int16:
        case PlyType::UInt16: return 2;
        case PlyType::Int32:
        case PlyType::UInt32:
        case PlyType::Float32: return 4;
        case PlyType::Float64: return 8;
    }
    return 1;
}

struct PlyProperty {
    std::string name;
    bool is_list = false;
    PlyType count_type = PlyType::UInt8;
    PlyType type = PlyType::Float32;
};

struct PlyElement {
    std::string name;
    uint64_t count = 0;
    std::vector<PlyProperty> props;
};

// Reads one binary value, bounds-checked; little or big endian.
struct BinReader {
    // The value of type T in `b` (host order, as read() arranges it).
    template <typename T>
    static double as(const uint8_t* b) {
        T x;
        std::memcpy(&x, b, sizeof x);
        return double(x);
    }

    const uint8_t* data;
    size_t size;
    size_t pos;
    bool big;

    bool read(PlyType t, double* v) {
        size_t n = plySize(t);
        if (n > size - pos) return false;  // pos <= size always holds
        uint8_t b[8];
        for (size_t i = 0; i < n; ++i) b[i] = data[pos + (big ? n - 1 - i : i)];
        pos += n;
        switch (t) {
            case PlyType::Int8: *v = as<int8_t>(b); break;
            case PlyType::UInt8: *v = b[0]; break;
            case PlyType::Int16: *v = as<int16_t>(b); break;
            case PlyType::UInt16: *v = as<uint16_t>(b); break;
            case PlyType::Int32: *v = as<int32_t>(b); break;
            case PlyType::UInt32: *v = as<uint32_t>(b); break;
            case PlyType::Float32: *v = as<float>(b); break;
            case PlyType::Float64: *v = as<double>(b); break;
        }
        return true;
    }
};

// Ascii values are read token by token across lines.
struct AsciiReader {
    Cursor c;
    std::string_view line;
    size_t lpos = 0;
    uint64_t line_no = 0;

    bool next(std::string_view* tok) {
        for (;;) {
            while (lpos < line.size() && (line[lpos] == ' ' || line[lpos] == '\t')) ++lpos;
            if (lpos < line.size()) break;
            if (c.atEnd()) return false;
            line_no = c.line;
            line = trim(c.nextLine());
            lpos = 0;
        }
        size_t j = lpos;
        while (j < line.size() && line[j] != ' ' && line[j] != '\t') ++j;
        *tok = line.substr(lpos, j - lpos);
        lpos = j;
        return true;
    }
    bool read(double* v) {
        std::string_view t;
        return next(&t) && parseDouble(t, v);
    }
};

// The least number of bytes one row of `e` can take: binary, the sizes of its scalars and of its
// list counts (an empty list is its count alone); ascii, one token per property, each a character
// and a separator. Zero for an element without properties.
uint64_t plyMinRowBytes(const PlyElement& e, bool binary) {
    uint64_t n = 0;
    for (const PlyProperty& p : e.props) n += binary ? plySize(p.is_list ? p.count_type : p.type) : 2;
    return n;
}

// Bounds the body's work by its bytes before any row is read: every element's rows must fit in
// what follows the header, and an element with rows but no properties (rows of zero bytes, which
// no count could be checked against) is refused.
Status checkPlyBodyFits(const std::vector<PlyElement>& elements, bool binary, uint64_t remaining,
                        const std::string& name) {
    uint64_t need = 0;
    for (const PlyElement& e : elements) {
        if (e.count == 0) continue;
        const uint64_t row = plyMinRowBytes(e, binary);
        if (row == 0)
            return Status::error(name + ": element " + e.name + ": " + std::to_string(e.count) +
                                 " rows but no properties (a row of no bytes cannot be read)");
        uint64_t bytes = 0;
        // Ascii: the last token of the file needs no separator after it.
        if (__builtin_mul_overflow(e.count, row, &bytes) || __builtin_add_overflow(need, bytes, &need) ||
            need > remaining + (binary ? 0 : 1))
            return Status::error(name + ": element " + e.name + ": count " + std::to_string(e.count) +
                                 " needs more than the " + std::to_string(remaining) +
                                 " bytes after the header (file truncated or count wrong)");
    }
    return Status::success();
}

enum class PlyFormat { Ascii, Le, Be };

struct PlyHeader {
    PlyFormat format = PlyFormat::Ascii;
    std::vector<PlyElement> elements;
    size_t body = 0;  // offset of the first byte after end_header
};

// The header: format, elements and their properties, the ibvr provenance comment.
Status parsePlyHeader(const uint8_t* data, size_t size, const std::string& name, const MeshLimits& limits, PlyHeader* h,
                      std::string* metadata) {
    Cursor c{reinterpret_cast<const char*>(data), size};
    constexpr size_t kMaxHeader = 1 << 16;
    std::string_view l = trim(c.nextLine());
    if (l != "ply") return Status::error(name + ": header: missing 'ply' magic");
    PlyFormat fmt = PlyFormat::Ascii;
    bool have_format = false;
    std::vector<PlyElement> elements;
    std::vector<std::string_view> tok;
    for (;;) {
        if (c.atEnd() || c.pos > kMaxHeader) return Status::error(name + ": header: no end_header within 64 KiB");
        uint64_t line = c.line;
        l = trim(c.nextLine());
        if (l == "end_header") break;
        if (l.substr(0, 8) == "comment " || l == "comment" || l.substr(0, 9) == "obj_info ") {
            constexpr std::string_view kMeta = "comment ibvr-meta ";
            if (l.substr(0, kMeta.size()) == kMeta) *metadata = std::string(l.substr(kMeta.size()));
            continue;
        }
        if (l.empty()) continue;
        if (!tokens(l, &tok, 8) || tok.empty()) return Status::error(where(name, line) + ": header: malformed line");
        if (tok[0] == "format") {
            if (tok.size() != 3 || tok[2] != "1.0")
                return Status::error(where(name, line) + ": format: expected '<type> 1.0'");
            if (tok[1] == "ascii")
                fmt = PlyFormat::Ascii;
            else if (tok[1] == "binary_little_endian")
                fmt = PlyFormat::Le;
            else if (tok[1] == "binary_big_endian")
                fmt = PlyFormat::Be;
            else
                return Status::error(where(name, line) + ": format: unknown '" + std::string(tok[1]) + "'");
            have_format = true;
        } else if (tok[0] == "element") {
            int64_t n = 0;
            if (tok.size() != 3 || !parseInt(tok[2], &n) || n < 0)
                return Status::error(where(name, line) + ": element: expected 'element NAME COUNT'");
            if (elements.size() >= 64) return Status::error(where(name, line) + ": element: too many elements");
            elements.push_back({std::string(tok[1]), uint64_t(n), {}});
        } else if (tok[0] == "property") {
            if (elements.empty()) return Status::error(where(name, line) + ": property: before any element");
            if (elements.back().props.size() >= limits.max_properties)
                return Status::error(where(name, line) + ": property: more than " +
                                     std::to_string(limits.max_properties) + " properties");
            PlyProperty p;
            if (tok.size() == 5 && tok[1] == "list") {
                p.is_list = true;
                if (!plyType(tok[2], &p.count_type) || !plyType(tok[3], &p.type))
                    return Status::error(where(name, line) + ": property: unknown list type");
                if (p.count_type == PlyType::Float32 || p.count_type == PlyType::Float64)
                    return Status::error(where(name, line) + ": property: list count must be an integer type");
                p.name = std::string(tok[4]);
            } else if (tok.size() == 3) {
                if (!plyType(tok[1], &p.type))
                    return Status::error(where(name, line) + ": property: unknown type '" + std::string(tok[1]) + "'");
                p.name = std::string(tok[2]);
            } else {
                return Status::error(where(name, line) + ": property: malformed");
            }
            elements.back().props.push_back(p);
        } else {
            return Status::error(where(name, line) + ": header: unknown keyword '" + std::string(tok[0]) + "'");
        }
    }
    if (!have_format) return Status::error(name + ": format: missing");
    h->format = fmt;
    h->elements = std::move(elements);
    h->body = c.pos;
    return Status::success();
}

// Where the mesh is in the elements: the vertex and face elements and the properties read.
struct PlyLayout {
    const PlyElement* vertex_el = nullptr;
    const PlyElement* face_el = nullptr;
    int xyz[3] = {-1, -1, -1};
    int index_prop = -1, flags_prop = -1;
};

Status plyLayout(const std::vector<PlyElement>& elements, const std::string& name, const MeshLimits& limits,
                 PlyLayout* out) {
    const PlyElement*& vertex_el = out->vertex_el;
    const PlyElement*& face_el = out->face_el;
    for (const auto& e : elements) {
        if (e.name == "vertex") vertex_el = &e;
        if (e.name == "face") face_el = &e;
    }
    if (!vertex_el) return Status::error(name + ": element vertex: missing");
    if (!face_el) return Status::error(name + ": element face: missing");
    if (vertex_el->count > limits.max_vertices)
        return Status::error(name + ": element vertex: count " + std::to_string(vertex_el->count) +
                             " exceeds the limit " + std::to_string(limits.max_vertices));
    if (face_el->count > limits.max_faces)
        return Status::error(name + ": element face: count " + std::to_string(face_el->count) + " exceeds the limit " +
                             std::to_string(limits.max_faces));
    int* xyz = out->xyz;
    for (size_t i = 0; i < vertex_el->props.size(); ++i) {
        const auto& p = vertex_el->props[i];
        for (int k = 0; k < 3; ++k)
            if (!p.is_list && p.name == std::string(1, char('x' + k))) xyz[k] = int(i);
    }
    if (xyz[0] < 0 || xyz[1] < 0 || xyz[2] < 0)
        return Status::error(name + ": element vertex: needs properties x, y, z");
    int& index_prop = out->index_prop;
    int& flags_prop = out->flags_prop;
    for (size_t i = 0; i < face_el->props.size(); ++i) {
        const auto& p = face_el->props[i];
        if (p.is_list && (p.name == "vertex_indices" || p.name == "vertex_index")) index_prop = int(i);
        if (!p.is_list && p.name == "ibvr_flags") flags_prop = int(i);
    }
    if (index_prop < 0) return Status::error(name + ": element face: needs a list property vertex_indices");
    if (face_el->props[size_t(index_prop)].type == PlyType::Float32 ||
        face_el->props[size_t(index_prop)].type == PlyType::Float64)
        return Status::error(name + ": element face: vertex_indices must be an integer list");

    return Status::success();
}

// The rows of every element, reading the mesh's values into `out`. The body was checked to hold
// every row (checkPlyBodyFits), so the work is bounded by the bytes.
Status readPlyBody(const uint8_t* data, size_t size, const std::string& name, const MeshLimits& limits,
                   const PlyHeader& h, const PlyLayout& layout, Mesh* out) {
    const PlyFormat fmt = h.format;
    const std::vector<PlyElement>& elements = h.elements;
    const PlyElement* vertex_el = layout.vertex_el;
    const PlyElement* face_el = layout.face_el;
    const int* xyz = layout.xyz;
    const int index_prop = layout.index_prop, flags_prop = layout.flags_prop;
    const size_t body = h.body;
    const size_t remaining = size - body;
    if (Status s = checkPlyBodyFits(elements, fmt != PlyFormat::Ascii, remaining, name); !s.ok()) return s;
    // Every vertex needs at least 3 bytes (binary int8) or 6 (ascii); cap reservations by the file.
    out->positions.reserve(size_t(std::min<uint64_t>(vertex_el->count, remaining / 3)));
    out->triangles.reserve(size_t(std::min<uint64_t>(face_el->count, remaining / 4)));
    if (flags_prop >= 0) out->face_flags.reserve(size_t(std::min<uint64_t>(face_el->count, remaining / 4)));
    BinReader bin{data, size, body, fmt == PlyFormat::Be};
    AsciiReader asc{Cursor{reinterpret_cast<const char*>(data) + body, size - body}};
    auto readValue = [&](PlyType t, double* v) { return fmt == PlyFormat::Ascii ? asc.read(v) : bin.read(t, v); };
    std::vector<int64_t> idx;
    for (const auto& e : elements) {
        const bool is_vertex = &e == vertex_el, is_face = &e == face_el;
        for (uint64_t r = 0; r < e.count; ++r) {
            std::array<double, 3> p{};
            idx.clear();
            uint8_t flags = 0;
            for (size_t pi = 0; pi < e.props.size(); ++pi) {
                const auto& prop = e.props[pi];
                // Built only on failure: this runs once per property of every row.
                auto ctx = [&] {
                    return name + ": element " + e.name + " " + std::to_string(r) + ": property " + prop.name;
                };
                if (prop.is_list) {
                    double n = 0;
                    if (!readValue(prop.count_type, &n)) return Status::error(ctx() + ": truncated or not a number");
                    if (!(n >= 0) || n > limits.max_face_vertices || n != std::floor(n))
                        return Status::error(ctx() + ": list length " + std::to_string(n) + " is invalid or over " +
                                             std::to_string(limits.max_face_vertices));
                    for (uint32_t k = 0; k < uint32_t(n); ++k) {
                        double v = 0;
                        if (!readValue(prop.type, &v)) return Status::error(ctx() + ": truncated or not a number");
                        if (is_face && int(pi) == index_prop) {
                            if (v != std::floor(v) || v < 0 || v > 4294967295.0)
                                return Status::error(ctx() + ": vertex index is not a valid integer");
                            idx.push_back(int64_t(v));
                        }
                    }
                } else {
                    double v = 0;
                    if (!readValue(prop.type, &v)) return Status::error(ctx() + ": truncated or not a number");
                    if (is_vertex)
                        for (int k = 0; k < 3; ++k)
                            if (int(pi) == xyz[k]) {
                                if (!std::isfinite(v)) return Status::error(ctx() + ": not a finite number");
                                p[size_t(k)] = v;
                            }
                    if (is_face && int(pi) == flags_prop) flags = uint8_t(std::clamp(v, 0.0, 255.0));
                }
            }
            if (is_vertex) out->positions.push_back(p);
            if (is_face) {
                if (Status s = addPolygon(idx, name + ": element face " + std::to_string(r), limits, out); !s.ok())
                    return s;
                if (flags_prop >= 0)
                    for (size_t k = 2; k < idx.size(); ++k) out->face_flags.push_back(flags);
            }
        }
    }
    return Status::success();
}

Status parsePly(const uint8_t* data, size_t size, const std::string& name, const MeshLimits& limits, Mesh* out) {
    PlyHeader h;
    if (Status s = parsePlyHeader(data, size, name, limits, &h, &out->metadata); !s.ok()) return s;
    PlyLayout layout;
    if (Status s = plyLayout(h.elements, name, limits, &layout); !s.ok()) return s;
    return readPlyBody(data, size, name, limits, h, layout, out);
}

}  // namespace

Status parseMesh(const uint8_t* data, size_t size, const std::string& name, MeshFileFormat format, Mesh* out,
                 const MeshLimits& limits) {
    *out = Mesh{};
    if (size > limits.max_file_bytes)
        return Status::error(name + ": size: " + std::to_string(size) + " bytes exceeds the limit " +
                             std::to_string(limits.max_file_bytes));
    if (format == MeshFileFormat::Auto) {
        std::string_view head(reinterpret_cast<const char*>(data), std::min<size_t>(size, 16));
        size_t skip = 0;
        while (skip < head.size() &&
               (head[skip] == ' ' || head[skip] == '\t' || head[skip] == '\n' || head[skip] == '\r'))
            ++skip;
        head.remove_prefix(skip);
        if (head.substr(0, 3) == "ply")
            format = MeshFileFormat::Ply;
        else if (head.find("OFF") != std::string_view::npos && head.find("OFF") < 6)
            format = MeshFileFormat::Off;
        else
            format = MeshFileFormat::Obj;
    }
    Status s;
    switch (format) {
        case MeshFileFormat::Ply: s = parsePly(data, size, name, limits, out); break;
        case MeshFileFormat::Off: s = parseOff(reinterpret_cast<const char*>(data), size, name, limits, out); break;
        default: s = parseObj(reinterpret_cast<const char*>(data), size, name, limits, out); break;
    }
    if (!s.ok()) {
        *out = Mesh{};
        return s;
    }
    if (!out->face_flags.empty() && out->face_flags.size() != out->triangles.size()) out->face_flags.clear();
    if (out->triangles.empty()) return Status::error(name + ": faces: the mesh has no faces");
    return Status::success();
}

Status readMesh(const std::string& path, Mesh* out, const MeshLimits& limits) {
    std::vector<uint8_t> bytes;
    if (Status s = formats::readFileCapped(path, limits.max_file_bytes, &bytes); !s.ok()) return s;
    MeshFileFormat fmt = MeshFileFormat::Auto;
    std::string ext = path.size() >= 4 ? path.substr(path.size() - 4) : "";
    for (char& ch : ext) ch = char(std::tolower(static_cast<unsigned char>(ch)));
    if (ext == ".ply")
        fmt = MeshFileFormat::Ply;
    else if (ext == ".obj")
        fmt = MeshFileFormat::Obj;
    else if (ext == ".off")
        fmt = MeshFileFormat::Off;
    return parseMesh(bytes.data(), bytes.size(), path, fmt, out, limits);
}

std::string encodePly(const Mesh& mesh) {
    std::string out = "ply\nformat binary_little_endian 1.0\ncomment ibvr proxy (closed, manifold, outward)\n";
    // The provenance must stay one header line: drop any line break a caller left in it.
    if (!mesh.metadata.empty()) {
        std::string meta = mesh.metadata;
        std::replace(meta.begin(), meta.end(), '\n', ' ');
        std::replace(meta.begin(), meta.end(), '\r', ' ');
        out += "comment ibvr-meta " + meta + "\n";
    }
    out += "element vertex " + std::to_string(mesh.positions.size()) + "\n";
    out += "property double x\nproperty double y\nproperty double z\n";
    out += "element face " + std::to_string(mesh.triangles.size()) + "\n";
    out += "property list uchar uint vertex_indices\nproperty uchar ibvr_flags\nend_header\n";
    const size_t header = out.size();
    out.resize(header + mesh.positions.size() * 24 + mesh.triangles.size() * 14);
    char* p = out.data() + header;
    auto put = [&](const void* src, size_t n) {
        // The project targets little-endian hosts only (formats/SPEC.md); memcpy keeps it alias-safe.
        std::memcpy(p, src, n);
        p += n;
    };
    for (const auto& v : mesh.positions) put(v.data(), 24);
    for (size_t t = 0; t < mesh.triangles.size(); ++t) {
        uint8_t three = 3;
        put(&three, 1);
        put(mesh.triangles[t].data(), 12);
        uint8_t flags = mesh.faceFlags(t);
        put(&flags, 1);
    }
    return out;
}

Status writePly(const std::string& path, const Mesh& mesh) {
    std::string bytes = encodePly(mesh);
    return formats::writeFileAtomic(path, bytes.data(), bytes.size());
}

}  // namespace ibvr::baker
