// baker/src/volume/volume_source.cpp: the byte sources the volume readers read through (memory, file,
// zlib/gzip inflate) and the skips of their headers (volume_io.h).
#include "volume_io.h"

#include <zlib.h>

#include <sys/stat.h>
#include <algorithm>
#include <cerrno>
#include <cstring>

namespace ibvr::baker::detail {

// ---- Sources --------------------------------------------------------------------------------------

Status SpanSource::read(uint8_t* dst, size_t n, size_t* got) {
    size_t k = std::min(n, m_size - m_pos);
    if (k) std::memcpy(dst, m_data + m_pos, k);
    m_pos += k;
    *got = k;
    return Status::success();
}

FileSource::~FileSource() {
    if (m_file) std::fclose(m_file);
}

Status FileSource::open(const std::string& path, uint64_t offset, const std::string& field,
                        std::unique_ptr<FileSource>* out) {
    std::unique_ptr<FileSource> s(new FileSource());
    s->m_path = path;
    s->m_field = field;
    s->m_file = std::fopen(path.c_str(), "rb");
    if (!s->m_file) return errorAt(path, field, std::string("cannot open: ") + std::strerror(errno));
    struct stat st {};
    if (::fstat(::fileno(s->m_file), &st) != 0 || !S_ISREG(st.st_mode))
        return errorAt(path, field, "not a regular file");
    s->m_size = uint64_t(st.st_size);
    if (offset > s->m_size)
        return errorAt(path, field,
                       "data would start at byte " + std::to_string(offset) + " but the file has only " +
                           std::to_string(s->m_size) + " bytes");
    if (offset && ::fseeko(s->m_file, off_t(offset), SEEK_SET) != 0) return errorAt(path, field, "seek failed");
    s->m_pos = offset;
    *out = std::move(s);
    return Status::success();
}

Status FileSource::read(uint8_t* dst, size_t n, size_t* got) {
    size_t k = n ? std::fread(dst, 1, n, m_file) : 0;
    if (k < n && std::ferror(m_file)) return errorAt(m_path, m_field, "read error");
    m_pos += k;
    *got = k;
    return Status::success();
}

struct InflateSource::State {
    z_stream zs{};
    bool initialised = false;
    bool ended = false;
    bool inner_eof = false;
    uint64_t members = 0;
    uint8_t in[1 << 16];
};

InflateSource::InflateSource(ByteSource* inner, std::string name, std::string field)
    : m_state(std::make_unique<State>()), m_inner(inner), m_name(std::move(name)), m_field(std::move(field)) {}

InflateSource::~InflateSource() {
    if (m_state->initialised) inflateEnd(&m_state->zs);
}

Status InflateSource::read(uint8_t* dst, size_t n, size_t* got) {
    State& s = *m_state;
    *got = 0;
    if (s.ended || n == 0) return Status::success();
    if (!s.initialised) {
        // 15 + 32: accept a zlib or a gzip wrapper (NRRD writes gzip, MetaImage's .zraw is zlib).
        if (inflateInit2(&s.zs, 15 + 32) != Z_OK) return errorAt(m_name, m_field, "zlib initialisation failed");
        s.initialised = true;
    }
    auto refill = [&]() -> Status {
        // Keep unread bytes at the front so a two-byte look-ahead for another member works.
        size_t keep = s.zs.avail_in;
        if (keep) std::memmove(s.in, s.zs.next_in, keep);
        size_t g = 0;
        if (!s.inner_eof) {
            if (Status st = m_inner->read(s.in + keep, sizeof s.in - keep, &g); !st.ok()) return st;
            if (g == 0) s.inner_eof = true;
        }
        s.zs.next_in = s.in;
        s.zs.avail_in = uInt(keep + g);
        return Status::success();
    };
    // zlib's avail_out is 32-bit: feed large requests in pieces.
    size_t done = 0;
    while (done < n && !s.ended) {
        size_t chunk = std::min<size_t>(n - done, 1u << 30);
        s.zs.next_out = dst + done;
        s.zs.avail_out = uInt(chunk);
        while (s.zs.avail_out > 0) {
            if (s.zs.avail_in == 0) {
                if (Status st = refill(); !st.ok()) return st;
                if (s.zs.avail_in == 0)
                    return errorAt(m_name, m_field,
                                   "truncated gzip/zlib stream (the data ends before the stream does)");
            }
            int r = inflate(&s.zs, Z_NO_FLUSH);
            if (r == Z_STREAM_END) {
                ++s.members;
                if (s.zs.avail_in < 2 && !s.inner_eof) {
                    if (Status st = refill(); !st.ok()) return st;
                }
                if (s.zs.avail_in >= 2 && s.zs.next_in[0] == 0x1f && s.zs.next_in[1] == 0x8b) {
                    inflateReset(&s.zs);  // another gzip member follows (concatenated .gz)
                    continue;
                }
                s.ended = true;
                break;
            }
            if (r == Z_BUF_ERROR) {
                if (s.zs.avail_in == 0 && s.inner_eof)
                    return errorAt(m_name, m_field,
                                   "truncated gzip/zlib stream (the data ends before the stream does)");
                continue;
            }
            if (r != Z_OK) {
                std::string msg = s.zs.msg ? s.zs.msg : "error " + std::to_string(r);
                return errorAt(m_name, m_field, "corrupt gzip/zlib data (zlib: " + msg + ")");
            }
        }
        done += chunk - s.zs.avail_out;
    }
    *got = done;
    return Status::success();
}

int64_t InflateSource::maxRemaining() const {
    if (m_state->ended) return 0;
    const int64_t inner = m_inner->maxRemaining();
    if (inner < 0) return -1;
    constexpr int64_t kMaxDeflateRatio = 1032;
    const int64_t in = inner + int64_t(m_state->zs.avail_in);
    return in > INT64_MAX / kMaxDeflateRatio ? INT64_MAX : in * kMaxDeflateRatio;
}

Status skipBytes(ByteSource& src, uint64_t n, const std::string& name, const std::string& field) {
    uint8_t buf[1 << 14];
    while (n > 0) {
        size_t want = size_t(std::min<uint64_t>(n, sizeof buf)), got = 0;
        if (Status s = src.read(buf, want, &got); !s.ok()) return s;
        if (got == 0) return errorAt(name, field, "data ends before the bytes to skip do");
        n -= got;
    }
    return Status::success();
}

Status skipLines(ByteSource& src, uint64_t n, const std::string& name, const std::string& field) {
    while (n > 0) {
        uint8_t c = 0;
        size_t got = 0;
        if (Status s = src.read(&c, 1, &got); !s.ok()) return s;
        if (got == 0) return errorAt(name, field, "data ends before the lines to skip do");
        if (c == '\n') --n;
    }
    return Status::success();
}

}  // namespace ibvr::baker::detail
