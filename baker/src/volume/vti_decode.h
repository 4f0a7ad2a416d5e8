// baker/src/volume/vti_decode.h: the byte side of the .vti reader (private to the baker): the input
// read at any offset, byte ranges of it as sources, base64 in VTK's runs, and an array's binary data
// (VTK's header, then the bytes or its zlib / lz4 blocks) down to decodePayload. vti_read.cpp walks
// the XML, finds each array's byte range and calls these on it. Safe for untrusted input: every size
// a header states is checked against the caps and against what the input can hold before any
// allocation (vti_decode.cpp).
#pragma once

#include "volume_io.h"

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <utility>

namespace ibvr::baker::detail {

// The input: the whole buffer (parsed from memory) or the file, read at any offset.
class VtiInput {
public:
    ~VtiInput();
    Status openFile(const std::string& path);
    void openMemory(const uint8_t* data, size_t size) {
        m_data = data;
        m_size = size;
    }
    uint64_t size() const { return m_size; }
    bool isFile() const { return m_fd >= 0; }
    const std::string& path() const { return m_path; }
    // Reads up to n bytes at `offset` (fewer only at the end of the input).
    Status readAt(uint64_t offset, uint8_t* dst, size_t n, size_t* got, const std::string& name) const;

private:
    int m_fd = -1;
    const uint8_t* m_data = nullptr;
    uint64_t m_size = 0;
    std::string m_path;
};

// Bytes [begin, end) of the input, in order.
class VtiRangeSource final : public ByteSource {
public:
    VtiRangeSource(const VtiInput& in, uint64_t begin, uint64_t end, std::string name);
    Status read(uint8_t* dst, size_t n, size_t* got) override;
    int64_t remaining() const override { return int64_t(m_end - m_pos); }
    bool backedByFile() const override { return m_in.isFile(); }

private:
    const VtiInput& m_in;
    uint64_t m_pos, m_end;
    std::string m_name;
};

// Decodes base64 from `inner`, as a sequence of runs: a quartet with '=' padding ends a run and the
// next quartet starts another (VTK encodes a compressed array's header and its blocks as separate
// runs). Whitespace is skipped anywhere. With `stop_at_markup` ('<' ends the data: appended base64
// runs up to </AppendedData>); otherwise any other character is an error.
class VtiBase64Source final : public ByteSource {
public:
    VtiBase64Source(ByteSource* inner, bool stop_at_markup, std::string name, std::string field)
        : m_inner(inner), m_stop_at_markup(stop_at_markup), m_name(std::move(name)), m_field(std::move(field)) {}
    Status read(uint8_t* dst, size_t n, size_t* got) override;
    // Four characters make at most three bytes.
    int64_t maxRemaining() const override;
    bool backedByFile() const override { return m_inner->backedByFile(); }

private:
    Status nextChar(int* c);
    static int value(int c);
    Status decodeQuartet();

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

// VTKFile's compressor: none, vtkZLibDataCompressor or vtkLZ4DataCompressor.
enum class VtiCompressor { None, ZLib, LZ4 };

// Reads `count` header words (UInt32 or UInt64, in the file's byte order).
Status vtiHeaderWords(ByteSource& src, size_t word, bool big_endian, size_t count, uint64_t* out,
                      const std::string& name, const std::string& field, const char* what);

// The array's binary data from `src` (past base64, if any): VTK's header, then the bytes or blocks,
// decoded into *out as `layout` says. `word` is the header word's size (4 or 8); `require_end`: no
// byte may follow the data in `src` (inline data, whose range is exactly the array's).
Status readVtiBinaryArray(ByteSource& src, const PayloadLayout& layout, VtiCompressor compressor, size_t word,
                          bool require_end, const std::string& name, const std::string& field,
                          const VolumeLimits& limits, std::unique_ptr<Volume>* out);

}  // namespace ibvr::baker::detail
