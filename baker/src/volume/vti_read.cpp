// baker/src/volume/vti_read.cpp: the VTK XML image data reader (.vti, as vtkXMLImageDataWriter writes
// it), without VTK: expat for the XML, zlib and lz4 for the compressed blocks. Safe for untrusted input.
//
// Read: <VTKFile type="ImageData"> with byte_order LittleEndian / BigEndian, header_type UInt32 (also
// when absent, as VTK before file version 1.0 writes) or UInt64, compressor none,
// vtkZLibDataCompressor or vtkLZ4DataCompressor; <ImageData> WholeExtent, Origin (absent: 0 0 0, as
// VTK reads it), Spacing (absent: 1 1 1) and an axis-aligned Direction (flips and permutations; absent:
// identity); one <Piece> whose Extent equals WholeExtent; the point data array that PointData's
// Scalars attribute names, the only point data array, or the one --array names (VolumeSelection);
// DataArray types Int8..UInt32, Float32, Float64 with NumberOfComponents 1, format ascii, binary
// (inline base64) or appended (AppendedData encoding base64 or raw, at the DataArray's offset).
// Point (i,j,k) of the extent sits at Origin + Direction * ((i,j,k) * Spacing), node-centred, so an
// extent that does not start at 0 moves the box.
//
// Refused, each with one line naming the file and the field: other VTKFile types (PImageData, ...),
// several pieces, cell data (ibvr volumes are node-centred), vectors, Int64/UInt64/String/Bit
// arrays, vtkLZMADataCompressor, oblique directions, DOCTYPEs, --resolution-level.
//
// How it reads: expat parses the XML in 64 KiB chunks, up to the <AppendedData> start tag when there
// is one (raw appended bytes are not XML), keeping the attributes it needs and the byte range of each
// DataArray's text, never the text itself. The chosen array's bytes are then decoded from that range
// (or from the appended data at its offset) as a stream: base64, then VTK's block header, then each
// block inflated (zlib) or decoded (lz4) into a block-sized buffer, straight into decodePayload.
// Uncompressed raw appended data in a file is memory-mapped where it lies; any other binary data from a
// file is decoded once into a scratch buffer in its own type; ascii (and anything parsed from memory)
// becomes a float MemoryVolume. Inline base64 is decoded as a sequence of runs (a run ends at its '='
// padding) because VTK encodes a compressed array's header and its blocks as separate runs.
// This file walks the XML and places the volume; the decoders (the input at any offset, base64,
// VTK's header and blocks) are vti_decode.cpp's.
//
// Caps, before any allocation: one markup token (a tag, a comment) at most max_header_bytes;
// at most kMaxElements elements, kMaxArrays pieces and kMaxArrays arrays in all; WholeExtent through checkDims; the
// header's byte count (uncompressed) or its blocks' total (compressed) must equal the array's
// expected bytes exactly; at most kMaxBlocks blocks, each at most kMaxBlockBytes decoded and at most
// its compressor's bound compressed (vti_decode.cpp); every block must decode to exactly its size.
#include "volume_io.h"
#include "volume_text.h"
#include "vti_decode.h"

#include <expat.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <vector>

namespace ibvr::baker::detail {

namespace {

constexpr size_t kMaxElements = 100000;
constexpr size_t kMaxArrays = 1024;
constexpr size_t kMaxDepth = 64;
constexpr size_t kMaxAttributeChars = 4096;
constexpr size_t kChunk = size_t(1) << 16;

// ---- The XML --------------------------------------------------------------------------------------

struct VtiArray {
    std::string name, type, format, components;
    bool have_offset = false;
    uint64_t offset = 0;
    uint64_t text_begin = 0, text_end = 0;  // input byte range of the element's text
};

struct VtiPiece {
    std::string extent;
    bool have_scalars = false;
    std::string scalars;
    std::vector<VtiArray> point, cell;
};

struct VtiDocument {
    bool have_file = false;
    std::string file_type, byte_order, header_type, compressor;
    bool have_image = false;
    std::string whole_extent, origin, spacing, direction;
    std::vector<VtiPiece> pieces;
    bool have_appended = false;
    std::string appended_encoding;
    uint64_t appended_tag_end = 0;  // byte after the <AppendedData ...> start tag
};

struct ParseState {
    XML_Parser parser = nullptr;
    const std::string* name = nullptr;
    VtiDocument doc;
    Status error = Status::success();
    std::vector<std::string> stack;
    size_t elements = 0, arrays = 0;
    uint64_t last_event_end = 0;     // input byte after the last event expat reported
    VtiArray* open_array = nullptr;  // the DataArray whose text is being read, at depth 5
    bool text_closed = false;        // a child element (VTK's <InformationKey>) ended its text
    bool stopped_at_appended = false;
};

void fail(ParseState& st, const std::string& field, const std::string& problem) {
    if (st.error.ok()) st.error = errorAt(*st.name, field, problem);
    XML_StopParser(st.parser, XML_FALSE);
}

void noteEvent(ParseState& st) {
    const XML_Index at = XML_GetCurrentByteIndex(st.parser);
    if (at >= 0) st.last_event_end = uint64_t(at) + uint64_t(XML_GetCurrentByteCount(st.parser));
}

// The attributes of an element that the reader uses; anything else is ignored, as VTK does.
bool takeAttrs(ParseState& st, const char* element, const char** attrs,
               std::initializer_list<std::pair<const char*, std::string*>> want,
               std::initializer_list<std::pair<const char*, bool*>> seen = {}) {
    for (const char** a = attrs; a[0]; a += 2) {
        for (auto& [key, dst] : want) {
            if (std::strcmp(a[0], key) != 0) continue;
            const size_t len = std::strlen(a[1]);
            if (len > kMaxAttributeChars) {
                fail(st, std::string(element) + " " + key,
                     std::to_string(len) + " characters, more than the limit of " + std::to_string(kMaxAttributeChars));
                return false;
            }
            dst->assign(a[1], len);
            for (auto& [skey, flag] : seen)
                if (std::strcmp(skey, key) == 0) *flag = true;
        }
    }
    return true;
}

void XMLCALL onStart(void* user, const char* el, const char** attrs) {
    ParseState& st = *static_cast<ParseState*>(user);
    if (!st.error.ok() || st.stopped_at_appended) return;  // expat may call on after XML_StopParser
    noteEvent(st);
    // VTK writes <InformationKey> children after an array's data: the data ends where they start.
    if (st.open_array && st.stack.size() == 5 && !st.text_closed) {
        const XML_Index at = XML_GetCurrentByteIndex(st.parser);
        if (at >= 0) st.open_array->text_end = uint64_t(at);
        st.text_closed = true;
    }
    if (++st.elements > kMaxElements) return fail(st, "XML", "more than " + std::to_string(kMaxElements) + " elements");
    if (st.stack.size() >= kMaxDepth) return fail(st, "XML", "nested deeper than " + std::to_string(kMaxDepth));
    const std::string parent = st.stack.empty() ? "" : st.stack.back();
    const std::string gparent = st.stack.size() >= 2 ? st.stack[st.stack.size() - 2] : "";
    st.stack.emplace_back(el);
    const std::string e = el;
    VtiDocument& d = st.doc;
    if (st.stack.size() == 1) {
        if (e != "VTKFile")
            return fail(st, "VTKFile", "the root element is <" + quoteForMessage(e) + ">, not <VTKFile>");
        d.have_file = true;
        takeAttrs(st, el, attrs,
                  {{"type", &d.file_type},
                   {"byte_order", &d.byte_order},
                   {"header_type", &d.header_type},
                   {"compressor", &d.compressor}});
        return;
    }
    // Only the elements at their place in VTK's layout count (depth 1 is <VTKFile>); a <Piece> under
    // an element of another name is not one, nor is anything under it.
    const size_t depth = st.stack.size();
    if (e == "ImageData" && depth == 2) {
        if (d.have_image) return fail(st, "ImageData", "given twice");
        d.have_image = true;
        takeAttrs(st, el, attrs,
                  {{"WholeExtent", &d.whole_extent},
                   {"Origin", &d.origin},
                   {"Spacing", &d.spacing},
                   {"Direction", &d.direction}});
    } else if (e == "Piece" && depth == 3 && parent == "ImageData") {
        if (d.pieces.size() >= kMaxArrays)
            return fail(st, "Piece", "more than " + std::to_string(kMaxArrays) + " pieces");
        d.pieces.emplace_back();
        takeAttrs(st, el, attrs, {{"Extent", &d.pieces.back().extent}});
    } else if (e == "PointData" && depth == 4 && parent == "Piece" && gparent == "ImageData") {
        VtiPiece& p = d.pieces.back();
        takeAttrs(st, el, attrs, {{"Scalars", &p.scalars}}, {{"Scalars", &p.have_scalars}});
    } else if (e == "DataArray" && depth == 5 && (parent == "PointData" || parent == "CellData") &&
               gparent == "Piece" && st.stack[1] == "ImageData") {
        VtiPiece& p = d.pieces.back();
        std::vector<VtiArray>& list = parent == "PointData" ? p.point : p.cell;
        // One count over every piece, so the attributes kept stay a few MiB whatever the file says.
        if (++st.arrays > kMaxArrays)
            return fail(st, parent + " DataArray", "more than " + std::to_string(kMaxArrays) + " arrays");
        list.emplace_back();
        VtiArray& a = list.back();
        std::string offset;
        if (!takeAttrs(st, el, attrs,
                       {{"Name", &a.name},
                        {"type", &a.type},
                        {"format", &a.format},
                        {"NumberOfComponents", &a.components},
                        {"offset", &offset}},
                       {{"offset", &a.have_offset}}))
            return;
        if (a.have_offset) {
            int64_t v = 0;
            if (!parseInt64(trim(offset), &v) || v < 0)
                return fail(st, "DataArray " + quoteForMessage(a.name) + " offset",
                            quoteForMessage(offset) + " is not an integer >= 0");
            a.offset = uint64_t(v);
        }
        a.text_begin = a.text_end = st.last_event_end;
        st.open_array = &a;
        st.text_closed = false;
    } else if (e == "AppendedData" && depth == 2) {
        d.have_appended = true;
        d.appended_tag_end = st.last_event_end;
        takeAttrs(st, el, attrs, {{"encoding", &d.appended_encoding}});
        // What follows may be raw bytes, which are not XML: stop here.
        st.stopped_at_appended = true;
        XML_StopParser(st.parser, XML_FALSE);
    }
}

void XMLCALL onEnd(void* user, const char* /*el*/) {
    ParseState& st = *static_cast<ParseState*>(user);
    if (!st.error.ok() || st.stopped_at_appended) return;
    const XML_Index at = XML_GetCurrentByteIndex(st.parser);
    if (st.open_array && st.stack.size() == 5) {
        if (!st.text_closed && at >= 0) st.open_array->text_end = uint64_t(at);
        st.open_array = nullptr;
    }
    noteEvent(st);
    if (!st.stack.empty()) st.stack.pop_back();
}

void XMLCALL onText(void* user, const XML_Char* /*s*/, int /*len*/) { noteEvent(*static_cast<ParseState*>(user)); }

void XMLCALL onDoctype(void* user, const XML_Char*, const XML_Char*, const XML_Char*, int) {
    fail(*static_cast<ParseState*>(user), "XML", "a DOCTYPE is not allowed in a .vti file");
}

Status parseXml(const ReadRequest& req, const VtiInput& in, VtiDocument* doc) {
    const std::string& name = req.name;
    ParseState st;
    st.name = &name;
    st.parser = XML_ParserCreate(nullptr);
    if (!st.parser) return errorAt(name, "XML", "cannot create the parser (out of memory)");
    struct Free {
        XML_Parser p;
        ~Free() { XML_ParserFree(p); }
    } free_parser{st.parser};
    XML_SetUserData(st.parser, &st);
    XML_SetElementHandler(st.parser, onStart, onEnd);
    XML_SetCharacterDataHandler(st.parser, onText);
    XML_SetStartDoctypeDeclHandler(st.parser, onDoctype);
    const uint64_t cap = req.limits->max_header_bytes;
    std::vector<uint8_t> buf(kChunk);
    uint64_t fed = 0;
    for (;;) {
        size_t got = 0;
        if (Status s = in.readAt(fed, buf.data(), buf.size(), &got, name); !s.ok()) return s;
        fed += got;
        const bool last = got < buf.size() || fed == in.size();
        const XML_Status r = XML_Parse(st.parser, reinterpret_cast<const char*>(buf.data()), int(got), last);
        if (!st.error.ok()) return st.error;
        if (st.stopped_at_appended) break;
        if (r != XML_STATUS_OK) {
            const XML_Error e = XML_GetErrorCode(st.parser);
            if (e == XML_ERROR_NO_ELEMENTS && !st.doc.have_file)
                return errorAt(name, "XML", "no XML elements (not a .vti file)");
            return errorAt(name, "XML",
                           std::string(XML_ErrorString(e)) + " at line " +
                               std::to_string(XML_GetCurrentLineNumber(st.parser)) + " (truncated or not XML?)");
        }
        if (fed - std::min(fed, st.last_event_end) > cap)
            return errorAt(name, "XML", "a tag or comment longer than the limit of " + std::to_string(cap) + " bytes");
        if (last) break;
    }
    *doc = std::move(st.doc);
    return Status::success();
}

// ---- Fields ---------------------------------------------------------------------------------------

Status numbers(const std::string& name, const std::string& field, const std::string& text, size_t count, double* out) {
    auto t = split(text, " \t\r\n", true);
    if (t.size() != count)
        return errorAt(name, field, "needs " + std::to_string(count) + " numbers, got " + std::to_string(t.size()));
    for (size_t i = 0; i < count; ++i)
        if (!parseDouble(t[i], &out[i])) return errorAt(name, field, quoteForMessage(t[i]) + " is not a finite number");
    return Status::success();
}

// An extent "x0 x1 y0 y1 z0 z1": VTK stores it in ints, so anything beyond 32 bits is refused.
Status extent(const std::string& name, const std::string& field, const std::string& text, int64_t out[6]) {
    auto t = split(text, " \t\r\n", true);
    if (t.size() != 6) return errorAt(name, field, "needs 6 integers, got " + std::to_string(t.size()));
    for (size_t i = 0; i < 6; ++i)
        if (!parseInt64(t[i], &out[i]) || out[i] < INT32_MIN || out[i] > INT32_MAX)
            return errorAt(name, field, quoteForMessage(t[i]) + " is not a 32-bit integer");
    return Status::success();
}

bool vtkType(const std::string& t, ScalarType* out) {
    static const std::pair<const char*, ScalarType> kTypes[] = {
        {"Int8", ScalarType::Int8},         {"UInt8", ScalarType::UInt8},     {"Int16", ScalarType::Int16},
        {"UInt16", ScalarType::UInt16},     {"Int32", ScalarType::Int32},     {"UInt32", ScalarType::UInt32},
        {"Float32", ScalarType::Float32},   {"Float64", ScalarType::Float64}, {"Char", ScalarType::Int8},
        {"UnsignedChar", ScalarType::UInt8}};
    for (auto& [n, v] : kTypes)
        if (t == n) return *out = v, true;
    return false;
}

std::string arrayNames(const std::vector<VtiArray>& list) {
    std::string out;
    for (const VtiArray& a : list) {
        if (!out.empty()) out += ", ";
        out += quoteForMessage(a.name);
        if (out.size() > 300) return out + ", ...";
    }
    return out;
}

Status chooseArray(const std::string& name, const VtiPiece& p, const VolumeSelection& select, const VtiArray** out) {
    auto find = [&](const std::vector<VtiArray>& list, const std::string& n) -> const VtiArray* {
        for (const VtiArray& a : list)
            if (a.name == n) return &a;
        return nullptr;
    };
    if (!select.array.empty()) {
        if ((*out = find(p.point, select.array))) return Status::success();
        if (find(p.cell, select.array))
            return errorAt(name, "--array",
                           quoteForMessage(select.array) +
                               " is cell data; ibvr volumes are node-centred, so only point data is read (point "
                               "arrays: " +
                               (p.point.empty() ? std::string("none") : arrayNames(p.point)) + ")");
        return errorAt(name, "--array",
                       "no point data array named " + quoteForMessage(select.array) +
                           " (point arrays: " + (p.point.empty() ? std::string("none") : arrayNames(p.point)) + ")");
    }
    if (p.have_scalars && !p.scalars.empty()) {
        if ((*out = find(p.point, p.scalars))) return Status::success();
        return errorAt(name, "PointData Scalars",
                       "names " + quoteForMessage(p.scalars) + ", which is not a point data array (point arrays: " +
                           (p.point.empty() ? std::string("none") : arrayNames(p.point)) + ")");
    }
    if (p.point.size() == 1) {
        *out = &p.point[0];
        return Status::success();
    }
    if (p.point.empty()) {
        if (!p.cell.empty())
            return errorAt(name, "CellData",
                           "the file holds only cell data (" + arrayNames(p.cell) +
                               "); ibvr volumes are node-centred, so only point data is read");
        return errorAt(name, "PointData", "no point data array");
    }
    return errorAt(name, "PointData",
                   std::to_string(p.point.size()) + " arrays and no Scalars attribute (" + arrayNames(p.point) +
                       "); choose one with --array NAME");
}

}  // namespace

bool looksLikeVti(const uint8_t* b, size_t n) {
    std::string_view head(reinterpret_cast<const char*>(b), n < 1024 ? n : 1024);
    const size_t p = head.find("<VTKFile");
    if (p == std::string_view::npos) return false;
    const size_t end = head.find('>', p);
    const std::string_view tag = head.substr(p, end == std::string_view::npos ? std::string_view::npos : end - p);
    return tag.find("type=\"ImageData\"") != std::string_view::npos ||
           tag.find("type='ImageData'") != std::string_view::npos;
}

Status readVti(const ReadRequest& req, std::unique_ptr<Volume>* out) {
    const std::string& name = req.name;
    const VolumeLimits& limits = *req.limits;
    const VolumeSelection no_selection;
    const VolumeSelection& select = req.select ? *req.select : no_selection;
    if (select.level != 0) return errorAt(name, "--resolution-level", ".vti files hold one resolution level");

    VtiInput in;
    if (!req.path.empty()) {
        if (Status s = in.openFile(req.path); !s.ok()) return s;
    } else {
        in.openMemory(req.bytes, req.size);
    }
    VtiDocument d;
    if (Status s = parseXml(req, in, &d); !s.ok()) return s;

    if (!d.have_file) return errorAt(name, "VTKFile", "missing");
    if (d.file_type != "ImageData")
        return errorAt(name, "VTKFile type",
                       quoteForMessage(d.file_type) + " is not ImageData (only serial image data, .vti, is read)");
    bool big_endian = false;
    if (d.byte_order == "BigEndian")
        big_endian = true;
    else if (d.byte_order != "LittleEndian" && !d.byte_order.empty())
        return errorAt(name, "VTKFile byte_order",
                       quoteForMessage(d.byte_order) + " is neither LittleEndian nor BigEndian");
    size_t word = 4;
    if (d.header_type == "UInt64")
        word = 8;
    else if (!d.header_type.empty() && d.header_type != "UInt32")
        return errorAt(name, "VTKFile header_type", quoteForMessage(d.header_type) + " is neither UInt32 nor UInt64");
    VtiCompressor compressor = VtiCompressor::None;
    if (d.compressor == "vtkZLibDataCompressor")
        compressor = VtiCompressor::ZLib;
    else if (d.compressor == "vtkLZ4DataCompressor")
        compressor = VtiCompressor::LZ4;
    else if (d.compressor == "vtkLZMADataCompressor")
        return errorAt(name, "VTKFile compressor",
                       "vtkLZMADataCompressor is not supported (write the file with zlib, lz4 or no compression)");
    else if (!d.compressor.empty())
        return errorAt(name, "VTKFile compressor",
                       quoteForMessage(d.compressor) + " is not a compressor this reader knows");

    if (!d.have_image) return errorAt(name, "ImageData", "missing");
    if (d.whole_extent.empty()) return errorAt(name, "ImageData WholeExtent", "missing");
    int64_t ext[6];
    if (Status s = extent(name, "ImageData WholeExtent", d.whole_extent, ext); !s.ok()) return s;
    PayloadLayout layout;
    for (int a = 0; a < 3; ++a) layout.file_dims[a] = ext[2 * a + 1] - ext[2 * a] + 1;
    // The sizes alone first (the type comes with the array); checked again with the type below.
    if (Status s = checkDims(layout.file_dims, ScalarType::UInt8, limits, name, "ImageData WholeExtent"); !s.ok())
        return s;

    if (d.pieces.empty()) return errorAt(name, "Piece", "missing");
    if (d.pieces.size() > 1)
        return errorAt(name, "Piece",
                       std::to_string(d.pieces.size()) +
                           " pieces; only files with one Piece are read (VTK's "
                           "default; join the pieces first)");
    const VtiPiece& piece = d.pieces[0];
    {
        int64_t pe[6];
        if (Status s = extent(name, "Piece Extent", piece.extent, pe); !s.ok()) return s;
        if (!std::equal(pe, pe + 6, ext))
            return errorAt(name, "Piece Extent",
                           quoteForMessage(piece.extent) + " is not the WholeExtent " +
                               quoteForMessage(d.whole_extent) + " (partial pieces are not read)");
    }
    const VtiArray* arr = nullptr;
    if (Status s = chooseArray(name, piece, select, &arr); !s.ok()) return s;
    const std::string field = "DataArray " + quoteForMessage(arr->name);
    if (!arr->components.empty() && trim(arr->components) != "1")
        return errorAt(name, field + " NumberOfComponents",
                       quoteForMessage(arr->components) + ": only scalar arrays (1 component) are read");
    if (!vtkType(arr->type, &layout.type))
        return errorAt(name, field + " type",
                       quoteForMessage(arr->type) +
                           " is not supported (Int8, UInt8, Int16, UInt16, Int32, UInt32, Float32, Float64)");
    if (Status s = checkDims(layout.file_dims, layout.type, limits, name, "ImageData WholeExtent"); !s.ok()) return s;
    layout.big_endian = big_endian;

    // Placement: point (i,j,k) at Origin + Direction * ((i,j,k) * Spacing), i from the extent's start.
    double origin[3] = {0, 0, 0}, spacing[3] = {1, 1, 1};
    double dir[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    if (!d.origin.empty())
        if (Status s = numbers(name, "ImageData Origin", d.origin, 3, origin); !s.ok()) return s;
    if (!d.spacing.empty())
        if (Status s = numbers(name, "ImageData Spacing", d.spacing, 3, spacing); !s.ok()) return s;
    if (!d.direction.empty())
        if (Status s = numbers(name, "ImageData Direction", d.direction, 9, dir); !s.ok()) return s;
    for (int a = 0; a < 3; ++a)
        if (spacing[a] == 0)
            return errorAt(name, "ImageData Spacing", "axis " + std::to_string(a) + " spacing is zero");
    double dirs[3][3];
    for (int a = 0; a < 3; ++a) {
        // Column a of the row-major Direction matrix is axis a's direction.
        const double n = std::sqrt(dir[a] * dir[a] + dir[3 + a] * dir[3 + a] + dir[6 + a] * dir[6 + a]);
        if (!(n > 0)) return errorAt(name, "ImageData Direction", "column " + std::to_string(a) + " is zero");
        for (int c = 0; c < 3; ++c) dirs[a][c] = dir[3 * c + a] / n * spacing[a];
    }
    if (Status s = axisAlignedLayout(dirs, name, "ImageData Direction", &layout); !s.ok()) return s;
    layout.have_origin = true;
    for (int c = 0; c < 3; ++c) {
        double v = origin[c];
        for (int a = 0; a < 3; ++a) v += dirs[a][c] * double(ext[2 * a]);
        layout.origin[c] = v;
        if (!std::isfinite(v)) return errorAt(name, "ImageData Origin", "the placed origin is not finite");
    }

    const std::string& format = arr->format;
    if (format == "ascii") {
        VtiRangeSource text(in, arr->text_begin, arr->text_end, name);
        return decodePayload(text, layout, PayloadEncoding::Ascii, true, name, field, limits, out);
    }
    if (format == "binary") {
        VtiRangeSource text(in, arr->text_begin, arr->text_end, name);
        VtiBase64Source bytes(&text, false, name, field + " (base64)");
        return readVtiBinaryArray(bytes, layout, compressor, word, true, name, field, limits, out);
    }
    if (format != "appended")
        return errorAt(name, field + " format", quoteForMessage(format) + " is not ascii, binary or appended");
    if (!arr->have_offset) return errorAt(name, field + " offset", "missing (the array is appended)");
    if (!d.have_appended)
        return errorAt(name, "AppendedData", "missing (the array " + quoteForMessage(arr->name) + " is appended)");
    // The appended data starts after the '_' that follows the start tag (whitespace before it).
    uint64_t base = d.appended_tag_end;
    for (;;) {
        uint8_t c = 0;
        size_t got = 0;
        if (Status s = in.readAt(base, &c, 1, &got, name); !s.ok()) return s;
        if (got == 0) return errorAt(name, "AppendedData", "the file ends before the '_' that starts the data");
        ++base;
        if (c == '_') break;
        if (c != ' ' && c != '\n' && c != '\r' && c != '\t')
            return errorAt(name, "AppendedData", "the data does not start with '_'");
        if (base - d.appended_tag_end > 4096) return errorAt(name, "AppendedData", "no '_' after the start tag");
    }
    if (arr->offset > in.size() - base)
        return errorAt(name, field + " offset",
                       std::to_string(arr->offset) + " is past the end of the appended data (" +
                           std::to_string(in.size() - base) + " bytes)");
    const uint64_t start = base + arr->offset;
    if (d.appended_encoding == "base64") {
        VtiRangeSource text(in, start, in.size(), name);
        VtiBase64Source bytes(&text, true, name, field + " (appended base64)");
        return readVtiBinaryArray(bytes, layout, compressor, word, false, name, field, limits, out);
    }
    if (d.appended_encoding != "raw")
        return errorAt(name, "AppendedData encoding",
                       quoteForMessage(d.appended_encoding) + " is neither raw nor base64");
    if (compressor == VtiCompressor::None && in.isFile()) {
        // Uncompressed raw bytes in a file: checked header, then mapped where they lie.
        VtiRangeSource head(in, start, in.size(), name);
        uint64_t bytes = 0;
        if (Status s = vtiHeaderWords(head, word, big_endian, 1, &bytes, name, field, "header (byte count)"); !s.ok())
            return s;
        if (bytes != payloadBytes(layout))
            return errorAt(name, field,
                           "the header says " + std::to_string(bytes) + " bytes but " +
                               std::to_string(layout.file_dims[0]) + "x" + std::to_string(layout.file_dims[1]) + "x" +
                               std::to_string(layout.file_dims[2]) + " " + scalarTypeName(layout.type) + " needs " +
                               std::to_string(payloadBytes(layout)));
        std::unique_ptr<FileSource> file;
        if (Status s = FileSource::open(in.path(), start + word, field, &file); !s.ok()) return s;
        return decodePayload(*file, layout, PayloadEncoding::Binary, false, name, field, limits, out);
    }
    VtiRangeSource bytes(in, start, in.size(), name);
    return readVtiBinaryArray(bytes, layout, compressor, word, false, name, field, limits, out);
}

}  // namespace ibvr::baker::detail
