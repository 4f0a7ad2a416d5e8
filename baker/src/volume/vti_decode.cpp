// baker/src/volume/vti_decode.cpp: the .vti reader's decoders (vti_decode.h): the input at any
// offset, base64 runs, VTK's binary-array header and its compressed blocks. Safe for untrusted input.
//
// An array's binary data, after base64 where it is base64, is VTK's header, then the bytes: one
// header word (UInt32 or UInt64) holding the byte count when uncompressed; when compressed, the block
// count, the block size, the last block's size and each block's compressed size, then the blocks,
// each inflated (zlib) or decoded (lz4) in turn into a block-sized buffer, straight into
// decodePayload. Caps, before any allocation: the header's byte count (uncompressed) or its blocks'
// total (compressed) must equal the array's expected bytes exactly; at most kMaxBlocks blocks, each
// at most kMaxBlockBytes decoded and at most its compressor's bound compressed, and the table of
// block sizes and the blocks themselves must fit in what the input holds; every block must decode to
// exactly its size.
#include "vti_decode.h"

#include "volume_text.h"

#include <lz4.h>
#include <zlib.h>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>
#include <algorithm>
#include <cerrno>
#include <cstring>
#include <vector>

namespace ibvr::baker::detail {

namespace {

constexpr uint64_t kMaxBlocks = uint64_t(1) << 24;
constexpr uint64_t kMaxBlockBytes = uint64_t(1) << 26;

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

// VTK's compressed blocks, read in order from `inner` and decoded one at a time.
class BlockSource final : public ByteSource {
public:
    BlockSource(ByteSource* inner, VtiCompressor compressor, uint64_t block_bytes, uint64_t last_bytes,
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
        if (m_compressor == VtiCompressor::ZLib) {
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
    VtiCompressor m_compressor;
    uint64_t m_block_bytes, m_last_bytes;
    std::vector<uint64_t> m_compressed;
    std::string m_name, m_field;
    std::vector<uint8_t> m_packed, m_block;
    size_t m_next = 0, m_pos = 0, m_len = 0;
    uint64_t m_total = 0, m_done = 0;
};

}  // namespace

VtiInput::~VtiInput() {
    if (m_fd >= 0) ::close(m_fd);
}

Status VtiInput::openFile(const std::string& path) {
    m_fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    if (m_fd < 0) return errorAt(path, "file", std::string("cannot open: ") + std::strerror(errno));
    struct stat st {};
    if (::fstat(m_fd, &st) != 0 || !S_ISREG(st.st_mode)) return errorAt(path, "file", "not a regular file");
    m_size = uint64_t(st.st_size);
    m_path = path;
    return Status::success();
}

Status VtiInput::readAt(uint64_t offset, uint8_t* dst, size_t n, size_t* got, const std::string& name) const {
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

VtiRangeSource::VtiRangeSource(const VtiInput& in, uint64_t begin, uint64_t end, std::string name)
    : m_in(in), m_pos(begin), m_end(std::min(end, in.size())), m_name(std::move(name)) {
    if (m_pos > m_end) m_pos = m_end;
}

Status VtiRangeSource::read(uint8_t* dst, size_t n, size_t* got) {
    n = size_t(std::min<uint64_t>(n, m_end - m_pos));
    if (Status s = m_in.readAt(m_pos, dst, n, got, m_name); !s.ok()) return s;
    m_pos += *got;
    return Status::success();
}

Status VtiBase64Source::read(uint8_t* dst, size_t n, size_t* got) {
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

int64_t VtiBase64Source::maxRemaining() const {
    const int64_t inner = m_inner->maxRemaining();
    if (inner < 0) return -1;
    const int64_t in = inner + int64_t(m_in_len - m_in_pos);  // characters read ahead count too
    return in / 4 * 3 + 3 + int64_t(m_out_len - m_out_pos);
}

Status VtiBase64Source::nextChar(int* c) {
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

int VtiBase64Source::value(int c) { return c >= 0 && c < 256 ? kBase64[uint8_t(c)] : -1; }

Status VtiBase64Source::decodeQuartet() {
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

// Reads `count` header words (UInt32 or UInt64, in the file's byte order).
Status vtiHeaderWords(ByteSource& src, size_t word, bool big_endian, size_t count, uint64_t* out,
                      const std::string& name, const std::string& field, const char* what) {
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
Status readVtiBinaryArray(ByteSource& src, const PayloadLayout& layout, VtiCompressor compressor, size_t word,
                          bool require_end, const std::string& name, const std::string& field,
                          const VolumeLimits& limits, std::unique_ptr<Volume>* out) {
    const uint64_t expected = payloadBytes(layout);
    const std::string what = std::to_string(layout.file_dims[0]) + "x" + std::to_string(layout.file_dims[1]) + "x" +
                             std::to_string(layout.file_dims[2]) + " " + scalarTypeName(layout.type);
    if (compressor == VtiCompressor::None) {
        uint64_t bytes = 0;
        if (Status s = vtiHeaderWords(src, word, layout.big_endian, 1, &bytes, name, field, "header (byte count)");
            !s.ok())
            return s;
        if (bytes != expected)
            return errorAt(name, field,
                           "the header says " + std::to_string(bytes) + " bytes but " + what + " needs " +
                               std::to_string(expected));
        return decodePayload(src, layout, PayloadEncoding::Binary, require_end, name, field, limits, out);
    }
    uint64_t h[3];
    if (Status s = vtiHeaderWords(src, word, layout.big_endian, 3, h, name, field, "compression header"); !s.ok())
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
    if (Status s = vtiHeaderWords(src, word, layout.big_endian, size_t(blocks), sizes.data(), name, field,
                                  "compression header (block sizes)");
        !s.ok())
        return s;
    uint64_t total = 0;
    for (uint64_t i = 0; i < blocks; ++i) {
        const uint64_t want = i + 1 == blocks ? last_bytes : block_bytes;
        const uint64_t bound = compressor == VtiCompressor::ZLib ? uint64_t(compressBound(uLong(want)))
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
    const std::string bfield = field + (compressor == VtiCompressor::ZLib ? " (zlib)" : " (lz4)");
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

}  // namespace ibvr::baker::detail
