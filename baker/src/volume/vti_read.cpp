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
//
// Caps, before any allocation: one markup token (a tag, a comment) at most max_header_bytes;
// at most kMaxElements elements, kMaxArrays pieces and kMaxArrays arrays in all; WholeExtent through checkDims; the
// header's byte count (uncompressed) or its blocks' total (compressed) must equal the array's
// expected bytes exactly; at most kMaxBlocks blocks, each at most kMaxBlockBytes decoded and at most
// its compressor's bound compressed; every block must decode to exactly its size.
#include "volume_io.h"
#include "volume_text.h"

#include <expat.h>
#include <lz4.h>
#include <zlib.h>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>
#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <vector>

namespace ibvr::baker::detail {

namespace {

constexpr size_t kMaxElements = 100000;
constexpr size_t kMaxArrays = 1024;
constexpr size_t kMaxDepth = 64;
constexpr size_t kMaxAttributeChars = 4096;
constexpr uint64_t kMaxBlocks = uint64_t(1) << 24;
constexpr uint64_t kMaxBlockBytes = uint64_t(1) << 26;
constexpr size_t kChunk = size_t(1) << 16;

// The input: the whole buffer (parsed from memory) or the file, read at any offset.
class VtiInput {
public:
    ~VtiInput() {
        if (m_fd >= 0) ::close(m_fd);
    }
    Status openFile(const std::string& path) {
        m_fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
        if (m_fd < 0) return errorAt(path, "file", std::string("cannot open: ") + std::strerror(errno));
        struct stat st {};
        if (::fstat(m_fd, &st) != 0 || !S_ISREG(st.st_mode)) return errorAt(path, "file", "not a regular file");
        m_size = uint64_t(st.st_size);
        m_path = path;
        return Status::success();
    }
    void openMemory(const uint8_t* data, size_t size) {
        m_data = data;
        m_size = size;
    }
    uint64_t size() const { return m_size; }
    bool isFile() const { return m_fd >= 0; }
    const std::string& path() const { return m_path; }
    // Reads up to n bytes at `offset` (fewer only at the end of the input).
    Status readAt(uint64_t offset, uint8_t* dst, size_t n, size_t* got, const std::string& name) const {
        *got = 0;
        if (offset >= m_size) return Status::success();
        n = size_t(std::min<uint64_t>(n, m_size - offset));
        if (m_fd < 0) {
            std::memcpy(dst, m_data + offset, n);
            *got = n;
            return Status::success();
        }
        while (*got < n) {
            ssize_t k = ::pread(m_fd, dst + *got, n - *got, off_t(offset + *got));
            if (k < 0 && errno == EINTR) continue;
            if (k < 0) return errorAt(name, "file", std::string("read error: ") + std::strerror(errno));
            if (k == 0) break;  // the file shrank
            *got += size_t(k);
        }
        return Status::success();
    }

private:
    int m_fd = -1;
    const uint8_t* m_data = nullptr;
    uint64_t m_size = 0;
    std::string m_path;
};

// Bytes [begin, end) of the input, in order.
class RangeSource final : public ByteSource {
public:
    RangeSource(const VtiInput& in, uint64_t begin, uint64_t end, std::string name)
        : m_in(in), m_pos(begin), m_end(std::min(end, in.size())), m_name(std::move(name)) {
        if (m_pos > m_end) m_pos = m_end;
    }
    Status read(uint8_t* dst, size_t n, size_t* got) override {
        n = size_t(std::min<uint64_t>(n, m_end - m_pos));
        if (Status s = m_in.readAt(m_pos, dst, n, got, m_name); !s.ok()) return s;
        m_pos += *got;
        return Status::success();
    }
    int64_t remaining() const override { return int64_t(m_end - m_pos); }
    bool backedByFile() const override { return m_in.isFile(); }

private:
    const VtiInput& m_in;
    uint64_t m_pos, m_end;
    std::string m_name;
};

// The value of each base64 character; -1 for the rest.
struct Base64Table {
    int8_t v[256];
    constexpr Base64Table() : v() {
        for (int c = 0; c < 256; ++c) v[c] = -1;
        for (int c = 'A'; c <= 'Z'; ++c) v[c] = int8_t(c - 'A');
        for (int c = 'a'; c <= 'z'; ++c) v[c] = int8_t(c - 'a' + 26);
        for (int c = '0'; c <= '9'; ++c) v[c] = int8_t(c - '0' + 52);
        v[int('+')] = 62;
        v[int('/')] = 63;
    }
    int operator[](uint8_t c) const { return v[c]; }
};
constexpr Base64Table kBase64{};

// Decodes base64 from `inner`, as a sequence of runs: a quartet with '=' padding ends a run and the
// next quartet starts another. Whitespace is skipped anywhere. With `stop_at_markup` ('<' ends the
// data: appended base64 runs up to </AppendedData>); otherwise any other character is an error.
class Base64Source final : public ByteSource {
public:
    Base64Source(ByteSource* inner, bool stop_at_markup, std::string name, std::string field)
        : m_inner(inner), m_stop_at_markup(stop_at_markup), m_name(std::move(name)), m_field(std::move(field)) {}
    Status read(uint8_t* dst, size_t n, size_t* got) override {
        *got = 0;
        while (*got < n) {
            if (m_out_pos < m_out_len) {
                dst[(*got)++] = m_out[m_out_pos++];
                continue;
            }
            if (m_ended) break;
            // Whole quartets of alphabet characters straight from the read-ahead; whitespace,
            // padding and errors take the careful path below.
            size_t k = *got;
            const uint8_t* p = m_in + m_in_pos;
            const uint8_t* const end = m_in + m_in_len;
            while (n - k >= 3 && end - p >= 4) {
                const int a = kBase64[p[0]], b = kBase64[p[1]], c = kBase64[p[2]], d = kBase64[p[3]];
                if ((a | b | c | d) < 0) break;
                const uint32_t w = uint32_t(a) << 18 | uint32_t(b) << 12 | uint32_t(c) << 6 | uint32_t(d);
                dst[k] = uint8_t(w >> 16);
                dst[k + 1] = uint8_t(w >> 8);
                dst[k + 2] = uint8_t(w);
                k += 3;
                p += 4;
            }
            m_chars += uint64_t(p - (m_in + m_in_pos));
            m_in_pos = size_t(p - m_in);
            *got = k;
            if (k == n) break;
            if (Status s = decodeQuartet(); !s.ok()) return s;
        }
        return Status::success();
    }
    // Four characters make at most three bytes.
    int64_t maxRemaining() const override {
        const int64_t inner = m_inner->maxRemaining();
        if (inner < 0) return -1;
        const int64_t in = inner + int64_t(m_in_len - m_in_pos);  // characters read ahead count too
        return in / 4 * 3 + 3 + int64_t(m_out_len - m_out_pos);
    }
    bool backedByFile() const override { return m_inner->backedByFile(); }

private:
    Status nextChar(int* c) {
        if (m_in_pos == m_in_len) {
            m_in_pos = 0;
            if (Status s = m_inner->read(m_in, sizeof m_in, &m_in_len); !s.ok()) return s;
            if (m_in_len == 0) {
                *c = -1;
                return Status::success();
            }
        }
        *c = m_in[m_in_pos++];
        ++m_chars;
        return Status::success();
    }
    static int value(int c) { return c >= 0 && c < 256 ? kBase64[uint8_t(c)] : -1; }
    Status decodeQuartet() {
        int v[4];
        int have = 0, pad = 0;
        while (have < 4) {
            int c = 0;
            if (Status s = nextChar(&c); !s.ok()) return s;
            if (c == ' ' || c == '\n' || c == '\r' || c == '\t') continue;
            if (c < 0 || (c == '<' && m_stop_at_markup)) {
                m_ended = true;
                if (have == 0) return Status::success();
                return errorAt(m_name, m_field, "the base64 data ends inside a group of 4 characters (truncated?)");
            }
            if (c == '=') {
                if (have < 2)
                    return errorAt(m_name, m_field, "misplaced '=' at base64 character " + std::to_string(m_chars));
                ++pad;
                v[have++] = 0;
                continue;
            }
            const int d = value(c);
            if (d < 0 || pad)
                return errorAt(m_name, m_field,
                               "character " + std::to_string(m_chars) + " of the base64 data, " +
                                   quoteForMessage(std::string(1, char(c))) + ", is not base64");
            v[have++] = d;
        }
        const uint32_t w = uint32_t(v[0]) << 18 | uint32_t(v[1]) << 12 | uint32_t(v[2]) << 6 | uint32_t(v[3]);
        m_out[0] = uint8_t(w >> 16);
        m_out[1] = uint8_t(w >> 8);
        m_out[2] = uint8_t(w);
        m_out_len = size_t(3 - pad);
        m_out_pos = 0;
        return Status::success();
    }

    ByteSource* m_inner;
    bool m_stop_at_markup;
    std::string m_name, m_field;
    uint8_t m_in[1 << 14];
    size_t m_in_pos = 0, m_in_len = 0;
    uint64_t m_chars = 0;
    uint8_t m_out[3] = {0, 0, 0};
    size_t m_out_pos = 0, m_out_len = 0;
    bool m_ended = false;
};

enum class Compressor { None, ZLib, LZ4 };

// VTK's compressed blocks, read in order from `inner` and decoded one at a time.
class BlockSource final : public ByteSource {
public:
    BlockSource(ByteSource* inner, Compressor compressor, uint64_t block_bytes, uint64_t last_bytes,
                std::vector<uint64_t> compressed, std::string name, std::string field)
        : m_inner(inner),
          m_compressor(compressor),
          m_block_bytes(block_bytes),
          m_last_bytes(last_bytes),
          m_compressed(std::move(compressed)),
          m_name(std::move(name)),
          m_field(std::move(field)) {
        const uint64_t n = m_compressed.size();
        m_total = (n - 1) * m_block_bytes + m_last_bytes;
    }
    Status read(uint8_t* dst, size_t n, size_t* got) override {
        *got = 0;
        while (*got < n) {
            if (m_pos == m_len) {
                if (m_next == m_compressed.size()) break;
                if (Status s = decodeBlock(); !s.ok()) return s;
            }
            const size_t k = std::min(n - *got, m_len - m_pos);
            std::memcpy(dst + *got, m_block.data() + m_pos, k);
            m_pos += k;
            *got += k;
            m_done += k;
        }
        return Status::success();
    }
    int64_t remaining() const override { return int64_t(m_total - m_done); }
    bool backedByFile() const override { return m_inner->backedByFile(); }

private:
    Status decodeBlock() {
        const size_t i = m_next++;
        const uint64_t want = i + 1 == m_compressed.size() ? m_last_bytes : m_block_bytes;
        const uint64_t csize = m_compressed[i];
        const std::string block = "block " + std::to_string(i) + " of " + std::to_string(m_compressed.size());
        // Buffers grow only to what a block that passed the header checks may need.
        if (m_packed.size() < csize) m_packed.resize(size_t(csize));
        if (m_block.size() < want) m_block.resize(size_t(want));
        size_t got = 0, have = 0;
        while (have < csize) {
            if (Status s = m_inner->read(m_packed.data() + have, size_t(csize - have), &got); !s.ok()) return s;
            if (got == 0) break;
            have += got;
        }
        if (have < csize)
            return errorAt(m_name, m_field,
                           block + ": the data ends after " + std::to_string(have) + " of its " +
                               std::to_string(csize) + " compressed bytes");
        if (m_compressor == Compressor::ZLib) {
            uLongf out_len = uLongf(want);
            const int r = ::uncompress(m_block.data(), &out_len, m_packed.data(), uLong(csize));
            if (r != Z_OK)
                return errorAt(m_name, m_field,
                               block + ": zlib: " +
                                   (r == Z_BUF_ERROR ? std::string("decodes to more than its ") + std::to_string(want) +
                                                           " bytes (or is truncated)"
                                                     : std::string(r == Z_DATA_ERROR ? "corrupt data" : "error")));
            if (out_len != want)
                return errorAt(
                    m_name, m_field,
                    block + ": decodes to " + std::to_string(out_len) + " bytes, not " + std::to_string(want));
        } else {
            const int r = LZ4_decompress_safe(reinterpret_cast<const char*>(m_packed.data()),
                                              reinterpret_cast<char*>(m_block.data()), int(csize), int(want));
            if (r < 0 || uint64_t(r) != want)
                return errorAt(
                    m_name, m_field,
                    block + ": lz4: " +
                        (r < 0 ? std::string("corrupt data, or more than its ") + std::to_string(want) + " bytes"
                               : "decodes to " + std::to_string(r) + " bytes, not " + std::to_string(want)));
        }
        m_pos = 0;
        m_len = size_t(want);
        return Status::success();
    }

    ByteSource* m_inner;
    Compressor m_compressor;
    uint64_t m_block_bytes, m_last_bytes;
    std::vector<uint64_t> m_compressed;
    std::string m_name, m_field;
    std::vector<uint8_t> m_packed, m_block;
    size_t m_next = 0, m_pos = 0, m_len = 0;
    uint64_t m_total = 0, m_done = 0;
};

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

// Reads `count` header words (UInt32 or UInt64, in the file's byte order).
Status headerWords(ByteSource& src, size_t word, bool big_endian, size_t count, uint64_t* out, const std::string& name,
                   const std::string& field, const char* what) {
    uint8_t b[8];
    for (size_t i = 0; i < count; ++i) {
        size_t got = 0, have = 0;
        while (have < word) {
            if (Status s = src.read(b + have, word - have, &got); !s.ok()) return s;
            if (got == 0) break;
            have += got;
        }
        if (have < word) return errorAt(name, field, std::string("the data ends inside its ") + what);
        uint64_t v = 0;
        for (size_t k = 0; k < word; ++k) v |= uint64_t(b[big_endian ? word - 1 - k : k]) << (8 * k);
        out[i] = v;
    }
    return Status::success();
}

// The array's binary data from `src` (past base64, if any): VTK's header, then the bytes or blocks.
Status readBinaryArray(ByteSource& src, const PayloadLayout& layout, Compressor compressor, size_t word,
                       bool require_end, const std::string& name, const std::string& field, const VolumeLimits& limits,
                       std::unique_ptr<Volume>* out) {
    const uint64_t expected = payloadBytes(layout);
    const std::string what = std::to_string(layout.file_dims[0]) + "x" + std::to_string(layout.file_dims[1]) + "x" +
                             std::to_string(layout.file_dims[2]) + " " + scalarTypeName(layout.type);
    if (compressor == Compressor::None) {
        uint64_t bytes = 0;
        if (Status s = headerWords(src, word, layout.big_endian, 1, &bytes, name, field, "header (byte count)");
            !s.ok())
            return s;
        if (bytes != expected)
            return errorAt(name, field,
                           "the header says " + std::to_string(bytes) + " bytes but " + what + " needs " +
                               std::to_string(expected));
        return decodePayload(src, layout, PayloadEncoding::Binary, require_end, name, field, limits, out);
    }
    uint64_t h[3];
    if (Status s = headerWords(src, word, layout.big_endian, 3, h, name, field, "compression header"); !s.ok())
        return s;
    const uint64_t blocks = h[0], block_bytes = h[1];
    uint64_t last_bytes = h[2];
    const std::string hfield = field + " compression header";
    if (blocks == 0)
        return errorAt(name, hfield, "0 blocks, but " + what + " needs " + std::to_string(expected) + " bytes");
    if (blocks > kMaxBlocks)
        return errorAt(name, hfield,
                       std::to_string(blocks) + " blocks, more than the limit of " + std::to_string(kMaxBlocks));
    if (block_bytes == 0 || block_bytes > kMaxBlockBytes)
        return errorAt(
            name, hfield,
            "block size " + std::to_string(block_bytes) + " is not between 1 and " + std::to_string(kMaxBlockBytes));
    if (last_bytes > block_bytes)
        return errorAt(name, hfield,
                       "the last block's size " + std::to_string(last_bytes) + " is more than the block size " +
                           std::to_string(block_bytes));
    if (last_bytes == 0) last_bytes = block_bytes;  // VTK: 0 = the last block is full
    // (blocks - 1) * block_bytes + last_bytes == expected, without overflow.
    if (blocks - 1 > expected / block_bytes || (blocks - 1) * block_bytes > expected ||
        expected - (blocks - 1) * block_bytes != last_bytes)
        return errorAt(name, hfield,
                       std::to_string(blocks) + " blocks of " + std::to_string(block_bytes) + " bytes (the last " +
                           std::to_string(last_bytes) + ") do not make the " + std::to_string(expected) + " bytes " +
                           what + " needs");
    // The table must fit in what the input holds before it is allocated.
    if (const int64_t most = src.maxRemaining(); most >= 0 && blocks > uint64_t(most) / word)
        return errorAt(
            name, hfield,
            std::to_string(blocks) + " block sizes do not fit in the " + std::to_string(most) + " bytes left");
    std::vector<uint64_t> sizes(static_cast<size_t>(blocks));
    if (Status s = headerWords(src, word, layout.big_endian, size_t(blocks), sizes.data(), name, field,
                               "compression header (block sizes)");
        !s.ok())
        return s;
    uint64_t total = 0;
    for (uint64_t i = 0; i < blocks; ++i) {
        const uint64_t want = i + 1 == blocks ? last_bytes : block_bytes;
        const uint64_t bound = compressor == Compressor::ZLib ? uint64_t(compressBound(uLong(want)))
                                                              : uint64_t(LZ4_compressBound(int(want)));
        if (sizes[i] == 0 || sizes[i] > bound)
            return errorAt(name, hfield,
                           "block " + std::to_string(i) + " is " + std::to_string(sizes[i]) +
                               " bytes compressed, not between 1 and the compressor's bound " + std::to_string(bound) +
                               " for " + std::to_string(want) + " bytes");
        total += sizes[i];
    }
    if (const int64_t most = src.maxRemaining(); most >= 0 && total > uint64_t(most))
        return errorAt(name, hfield,
                       "the blocks are " + std::to_string(total) + " bytes compressed but the data holds " +
                           (src.remaining() >= 0 ? "" : "at most ") + std::to_string(most));
    const std::string bfield = field + (compressor == Compressor::ZLib ? " (zlib)" : " (lz4)");
    BlockSource blocks_src(&src, compressor, block_bytes, last_bytes, std::move(sizes), name, bfield);
    if (Status s = decodePayload(blocks_src, layout, PayloadEncoding::Binary, true, name, bfield, limits, out); !s.ok())
        return s;
    if (require_end) {
        uint8_t extra[1];
        size_t got = 0;
        Status s = src.read(extra, 1, &got);
        if (s.ok() && got) s = errorAt(name, field, "data after the last compressed block");
        if (!s.ok()) {
            out->reset();  // nothing half-read is returned
            return s;
        }
    }
    return Status::success();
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
    Compressor compressor = Compressor::None;
    if (d.compressor == "vtkZLibDataCompressor")
        compressor = Compressor::ZLib;
    else if (d.compressor == "vtkLZ4DataCompressor")
        compressor = Compressor::LZ4;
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
        RangeSource text(in, arr->text_begin, arr->text_end, name);
        return decodePayload(text, layout, PayloadEncoding::Ascii, true, name, field, limits, out);
    }
    if (format == "binary") {
        RangeSource text(in, arr->text_begin, arr->text_end, name);
        Base64Source bytes(&text, false, name, field + " (base64)");
        return readBinaryArray(bytes, layout, compressor, word, true, name, field, limits, out);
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
        RangeSource text(in, start, in.size(), name);
        Base64Source bytes(&text, true, name, field + " (appended base64)");
        return readBinaryArray(bytes, layout, compressor, word, false, name, field, limits, out);
    }
    if (d.appended_encoding != "raw")
        return errorAt(name, "AppendedData encoding",
                       quoteForMessage(d.appended_encoding) + " is neither raw nor base64");
    if (compressor == Compressor::None && in.isFile()) {
        // Uncompressed raw bytes in a file: checked header, then mapped where they lie.
        RangeSource head(in, start, in.size(), name);
        uint64_t bytes = 0;
        if (Status s = headerWords(head, word, big_endian, 1, &bytes, name, field, "header (byte count)"); !s.ok())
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
    RangeSource bytes(in, start, in.size(), name);
    return readBinaryArray(bytes, layout, compressor, word, false, name, field, limits, out);
}

}  // namespace ibvr::baker::detail
