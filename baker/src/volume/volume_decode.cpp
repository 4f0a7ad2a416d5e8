// baker/src/volume/volume_decode.cpp: byte sources (memory, file, zlib/gzip) and the payload decoder shared
// by the NRRD, MetaImage, NIfTI and raw readers. The decoder streams through a fixed 1 MiB buffer
// and writes each value straight into its place in the float grid, folding axis flips and
// permutations into the write strides, so no second copy of the volume is ever held.
#include "grid_volume.h"
#include "volume_io.h"
#include "volume_text.h"

#include <zlib.h>

#include <sys/mman.h>
#include <sys/stat.h>
#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <limits>

namespace ibvr::baker::detail {

Status errorAt(const std::string& name, const std::string& field, const std::string& problem) {
    return Status::error(name + ": " + field + ": " + problem);
}

std::string nonFiniteVoxelProblem(uint64_t index, const std::array<int64_t, 3>& dims) {
    const uint64_t nx = uint64_t(dims[0]), ny = uint64_t(dims[1]);
    return "voxel (" + std::to_string(index % nx) + "," + std::to_string(index / nx % ny) + "," +
           std::to_string(index / nx / ny) +
           ") is NaN or infinite (or beyond float range); non-finite values are not supported";
}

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

// ---- Layout ---------------------------------------------------------------------------------------

Status checkDims(const std::array<int64_t, 3>& dims, ScalarType type, const VolumeLimits& limits,
                 const std::string& name, const std::string& field) {
    uint64_t voxels = 1;
    for (int a = 0; a < 3; ++a) {
        if (dims[a] < 2)
            return errorAt(name, field,
                           "axis " + std::to_string(a) + " has " + std::to_string(dims[a]) +
                               " samples; a volume needs at least 2 per axis");
        if (dims[a] > limits.max_dim)
            return errorAt(name, field,
                           "axis " + std::to_string(a) + " has " + std::to_string(dims[a]) +
                               " samples, more than the limit of " + std::to_string(limits.max_dim));
        if (mulOverflow(voxels, uint64_t(dims[a]), &voxels))
            return errorAt(name, field, "the voxel count overflows 64 bits");
    }
    uint64_t bytes = 0;
    if (mulOverflow(voxels, scalarTypeSize(type), &bytes)) return errorAt(name, field, "the payload size overflows");
    if (bytes > limits.max_payload_bytes)
        return errorAt(name, field,
                       std::to_string(dims[0]) + "x" + std::to_string(dims[1]) + "x" + std::to_string(dims[2]) + " = " +
                           std::to_string(voxels) + " voxels of " + scalarTypeName(type) + " = " +
                           std::to_string(bytes) + " bytes, more than the limit of " +
                           std::to_string(limits.max_payload_bytes) + " bytes");
    return Status::success();
}

uint64_t payloadBytes(const PayloadLayout& l) {
    return uint64_t(l.file_dims[0]) * uint64_t(l.file_dims[1]) * uint64_t(l.file_dims[2]) * scalarTypeSize(l.type);
}

Status axisAlignedLayout(const double dirs[3][3], const std::string& name, const std::string& field,
                         PayloadLayout* layout) {
    static const char* kAxisNames[3] = {"x", "y", "z"};
    bool used[3] = {false, false, false};
    for (int a = 0; a < 3; ++a) {
        const double* v = dirs[a];
        double norm = std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
        char vec_buf[96];
        std::snprintf(vec_buf, sizeof vec_buf, "(%g,%g,%g)", v[0], v[1], v[2]);
        const std::string vec = vec_buf;
        if (!std::isfinite(norm) || norm == 0)
            return errorAt(name, field, "axis " + std::to_string(a) + " direction " + vec + " is zero or not finite");
        int w = 0;
        for (int c = 1; c < 3; ++c)
            if (std::fabs(v[c]) > std::fabs(v[w])) w = c;
        for (int c = 0; c < 3; ++c) {
            // A relative tolerance absorbs the rounding of directions printed with few digits.
            if (c != w && std::fabs(v[c]) > 1e-6 * norm)
                return errorAt(name, field,
                               "axis " + std::to_string(a) + " direction " + vec +
                                   " is not axis-aligned (rotated volumes are not supported; resample them onto "
                                   "an axis-aligned grid first)");
        }
        if (used[w]) return errorAt(name, field, "two axes run along world " + std::string(kAxisNames[w]));
        used[w] = true;
        layout->world_axis[a] = w;
        layout->step[a] = v[w];
    }
    return Status::success();
}

Status resolveDataFile(const std::string& header_path, const std::string& data_name, const VolumeLimits& limits,
                       const std::string& field, std::string* out_path) {
    if (header_path.empty())
        return errorAt("", field, "");  // unreachable: in-memory callers refuse detached data first
    std::string dir;
    size_t slash = header_path.find_last_of('/');
    if (slash != std::string::npos) dir = header_path.substr(0, slash + 1);
    std::string name(trim(data_name));
    if (name.empty()) return errorAt(header_path, field, "empty file name");
    if (limits.allow_remote_data_files) {
        *out_path = name.front() == '/' ? name : dir + name;
    } else {
        std::string plain = name;
        while (startsWith(plain, "./")) plain = plain.substr(2);
        if (plain.empty() || plain == "." || plain == ".." || plain.find('/') != std::string::npos ||
            plain.find('\\') != std::string::npos)
            return errorAt(header_path, field,
                           quoteForMessage(name) +
                               " is not a file beside the header (only files in the header's own directory are "
                               "read unless remote data files are allowed)");
        *out_path = dir + plain;
    }
    struct stat st {};
    if (::stat(out_path->c_str(), &st) != 0)
        return errorAt(header_path, field,
                       "data file " + quoteForMessage(name) + " is missing (looked for " + *out_path + ")");
    if (!S_ISREG(st.st_mode))
        return errorAt(header_path, field, "data file " + quoteForMessage(name) + " is not a regular file");
    return Status::success();
}

Status openDetachedData(const ReadRequest& req, std::string_view value, const std::string& field,
                        std::unique_ptr<FileSource>* file, std::string* data_name) {
    const auto toks = split(value, " \t", true);
    if (!toks.empty() && (toks[0] == "LIST" || (toks.size() >= 3 && toks[0].find('%') != std::string_view::npos)))
        return errorAt(req.name, field,
                       "multi-file data (LIST or a %d pattern) is not supported; join the files first");
    if (req.path.empty())
        return errorAt(req.name, field,
                       "a detached header cannot be read from memory (it names " + quoteForMessage(value) + ")");
    std::string data_path;
    if (Status s = resolveDataFile(req.path, std::string(value), *req.limits, field, &data_path); !s.ok()) return s;
    if (Status s = FileSource::open(data_path, 0, "data", file); !s.ok()) return s;
    *data_name = data_path;
    return Status::success();
}

// ---- Decoding -------------------------------------------------------------------------------------

namespace {

// Where file voxel number e goes in the x-fastest output grid: strides per file axis, negative for
// flipped axes, chosen by the world axis each file axis runs along.
struct Placement {
    float* out = nullptr;
    int64_t n0 = 0, n1 = 0, n2 = 0;
    int64_t s0 = 0, s1 = 0, s2 = 0;
    int64_t base = 0;
    int64_t i0 = 0, i1 = 0, i2 = 0;
    int64_t pos = 0;

    void put(float v) {
        out[pos] = v;
        pos += s0;
        if (++i0 == n0) {
            i0 = 0;
            if (++i1 == n1) {
                i1 = 0;
                ++i2;
            }
            pos = base + i1 * s1 + i2 * s2;
        }
    }
};

template <typename T>
inline T loadValue(const uint8_t* p, bool swap) {
    uint8_t b[sizeof(T)];
    if (swap) {
        for (size_t i = 0; i < sizeof(T); ++i) b[i] = p[sizeof(T) - 1 - i];
    } else {
        std::memcpy(b, p, sizeof(T));
    }
    T v;
    std::memcpy(&v, b, sizeof(T));
    return v;
}

template <typename T>
void convert(const uint8_t* src, size_t count, bool swap, bool scaled, double scale, double offset, Placement* pl) {
    // Whole runs along file axis 0 at a time: the common case (no swap, no scaling, axis 0 along
    // world x unflipped) is a contiguous, vectorisable loop; the rest keeps the stride.
    size_t i = 0;
    while (i < count) {
        const size_t run = size_t(std::min<int64_t>(int64_t(count - i), pl->n0 - pl->i0));
        float* dst = pl->out + pl->pos;
        const uint8_t* p = src + i * sizeof(T);
        if (!swap && !scaled && pl->s0 == 1) {
            for (size_t k = 0; k < run; ++k) {
                T v;
                std::memcpy(&v, p + k * sizeof(T), sizeof(T));
                dst[k] = float(v);
            }
        } else {
            const int64_t s0 = pl->s0;
            for (size_t k = 0; k < run; ++k) {
                const double v = double(loadValue<T>(p + k * sizeof(T), swap));
                dst[int64_t(k) * s0] = float(scaled ? scale * v + offset : v);
            }
        }
        i += run;
        pl->i0 += int64_t(run);
        pl->pos += int64_t(run) * pl->s0;
        if (pl->i0 == pl->n0) {
            pl->i0 = 0;
            if (++pl->i1 == pl->n1) {
                pl->i1 = 0;
                ++pl->i2;
            }
            pl->pos = pl->base + pl->i1 * pl->s1 + pl->i2 * pl->s2;
        }
    }
}

void convertAny(ScalarType t, const uint8_t* src, size_t count, bool swap, bool scaled, double scale, double offset,
                Placement* pl) {
    switch (t) {
        case ScalarType::Int8: convert<int8_t>(src, count, false, scaled, scale, offset, pl); break;
        case ScalarType::UInt8: convert<uint8_t>(src, count, false, scaled, scale, offset, pl); break;
        case ScalarType::Int16: convert<int16_t>(src, count, swap, scaled, scale, offset, pl); break;
        case ScalarType::UInt16: convert<uint16_t>(src, count, swap, scaled, scale, offset, pl); break;
        case ScalarType::Int32: convert<int32_t>(src, count, swap, scaled, scale, offset, pl); break;
        case ScalarType::UInt32: convert<uint32_t>(src, count, swap, scaled, scale, offset, pl); break;
        case ScalarType::Float32: convert<float>(src, count, swap, scaled, scale, offset, pl); break;
        case ScalarType::Float64: convert<double>(src, count, swap, scaled, scale, offset, pl); break;
    }
}

// Asks for transparent huge pages on a large grid before it is first touched: with 4 KiB pages,
// faulting the grid in dominates a load (docs/benchmarks.md, "File encodings"). Advice only;
// failure changes nothing.
void adviseHugePages(void* p, size_t bytes) {
    const uintptr_t page = 4096;
    uintptr_t start = (reinterpret_cast<uintptr_t>(p) + page - 1) & ~(page - 1);
    uintptr_t end = (reinterpret_cast<uintptr_t>(p) + bytes) & ~(page - 1);
    if (bytes < (size_t(8) << 20) || end <= start) return;
#ifdef MADV_HUGEPAGE
    ::madvise(reinterpret_cast<void*>(start), size_t(end - start), MADV_HUGEPAGE);
#endif
}

bool hostIsBigEndian() {
    const uint16_t one = 1;
    uint8_t b;
    std::memcpy(&b, &one, 1);
    return b == 0;
}

// Reads whitespace-separated numbers (NRRD ascii encoding) from a source, a buffer at a time.
class NumberReader {
public:
    explicit NumberReader(ByteSource& src) : m_src(src) {}
    // 1: a number in *out; 0: end of data; -1: malformed token (in *bad).
    Status next(double* out, int* result, std::string* bad) {
        std::string token;
        for (;;) {
            if (m_pos == m_len) {
                if (Status s = fill(); !s.ok()) return s;
                if (m_len == 0) break;
            }
            char c = char(m_buf[m_pos++]);
            bool sep = c == ' ' || c == '\t' || c == '\n' || c == '\r' || c == ',' || c == '\f' || c == '\v';
            if (sep) {
                if (!token.empty()) break;
                continue;
            }
            if (token.size() == 64) {  // no number is that long; stop before the token grows unbounded
                *bad = token + "...";
                *result = -1;
                return Status::success();
            }
            token += c;
        }
        if (token.empty()) {
            *result = 0;
            return Status::success();
        }
        if (!parseDouble(token, out)) {
            *bad = token;
            *result = -1;
            return Status::success();
        }
        *result = 1;
        return Status::success();
    }

private:
    Status fill() {
        m_pos = 0;
        m_len = 0;
        return m_src.read(m_buf, sizeof m_buf, &m_len);
    }
    ByteSource& m_src;
    uint8_t m_buf[1 << 14];
    size_t m_pos = 0, m_len = 0;
};

}  // namespace

namespace {

// Where the voxels go in the world: the output grid's dims, spacing and origin (flipped and
// permuted axes folded in).
Status placedInfo(const PayloadLayout& layout, const std::string& name, const std::string& field, VolumeInfo* out) {
    VolumeInfo& info = *out;
    info.source = name;
    info.source_type = layout.type;
    std::array<int64_t, 3> out_dims{};
    for (int a = 0; a < 3; ++a) {
        int w = layout.world_axis[a];
        out_dims[w] = layout.file_dims[a];
        info.spacing[w] = std::fabs(layout.step[a]);
        if (!(info.spacing[w] > 0) || !std::isfinite(info.spacing[w]))
            return errorAt(name, field, "axis " + std::to_string(a) + " spacing is zero or not finite");
    }
    info.dims = out_dims;
    for (int a = 0; a < 3; ++a) {
        int w = layout.world_axis[a];
        double extent = double(layout.file_dims[a] - 1) * layout.step[a];
        if (layout.have_origin) {
            // A flipped axis keeps every voxel's world position: the grid now starts at the far end.
            info.origin[w] = layout.origin[w] + (layout.step[a] < 0 ? extent : 0.0);
        } else {
            info.origin[w] = -0.5 * std::fabs(extent);
        }
        if (!std::isfinite(info.origin[w])) return errorAt(name, field, "the origin is not finite");
    }

    return Status::success();
}

// The x-fastest output grid's write strides for the file's axes (Placement).
Placement placementFor(const PayloadLayout& layout, const std::array<int64_t, 3>& out_dims, float* grid) {
    const int64_t out_stride[3] = {1, out_dims[0], out_dims[0] * out_dims[1]};
    Placement pl;
    pl.out = grid;
    pl.n0 = layout.file_dims[0];
    pl.n1 = layout.file_dims[1];
    pl.n2 = layout.file_dims[2];
    int64_t* strides[3] = {&pl.s0, &pl.s1, &pl.s2};
    for (int a = 0; a < 3; ++a) {
        int64_t s = out_stride[layout.world_axis[a]];
        if (layout.step[a] < 0) {
            pl.base += (layout.file_dims[a] - 1) * s;
            s = -s;
        }
        *strides[a] = s;
    }
    pl.pos = pl.base;
    return pl;
}

Status readBinary(ByteSource& src, const PayloadLayout& layout, const VolumeInfo& info, bool scaled,
                  const std::string& name, const std::string& field, Placement* pl_out) {
    Placement& pl = *pl_out;
    const uint64_t voxels = info.voxelCount();
    const size_t elem = scalarTypeSize(layout.type);
    const bool swap = elem > 1 && layout.big_endian != hostIsBigEndian();
    const uint64_t total = voxels * elem;
    std::vector<uint8_t> buf(size_t(std::min<uint64_t>(total, (1u << 20) / elem * elem)));
    uint64_t done = 0;
    while (done < total) {
        size_t want = size_t(std::min<uint64_t>(buf.size(), total - done)), got = 0;
        if (Status s = src.read(buf.data(), want, &got); !s.ok()) return s;
        if (got < want) {
            // Count what else is there, for the message, without trusting the source's size.
            return errorAt(name, field,
                           "size mismatch: the data holds " + std::to_string(done + got) + " bytes but " +
                               std::to_string(info.dims[0]) + "x" + std::to_string(info.dims[1]) + "x" +
                               std::to_string(info.dims[2]) + " " + scalarTypeName(layout.type) + " needs " +
                               std::to_string(total));
        }
        convertAny(layout.type, buf.data(), got / elem, swap, scaled, layout.scale, layout.offset, &pl);
        done += got;
    }
    return Status::success();
}

Status readAscii(ByteSource& src, const PayloadLayout& layout, const VolumeInfo& info, bool scaled,
                 const std::string& name, const std::string& field, Placement* pl_out) {
    Placement& pl = *pl_out;
    const uint64_t voxels = info.voxelCount();
    NumberReader reader(src);
    for (uint64_t i = 0; i < voxels; ++i) {
        double v = 0;
        int r = 0;
        std::string bad;
        if (Status s = reader.next(&v, &r, &bad); !s.ok()) return s;
        if (r == 0)
            return errorAt(name, field,
                           "size mismatch: the ascii data holds " + std::to_string(i) + " values but " +
                               std::to_string(voxels) + " are needed");
        if (r < 0)
            return errorAt(name, field, "value " + std::to_string(i) + " is not a number: " + quoteForMessage(bad));
        pl.put(float(scaled ? layout.scale * v + layout.offset : v));
    }
    return Status::success();
}

// With `require_end`: the source must hold nothing after the payload.
Status checkEnd(ByteSource& src, const PayloadLayout& layout, PayloadEncoding encoding, const VolumeInfo& info,
                const std::string& name, const std::string& field) {
    const uint64_t voxels = info.voxelCount();
    uint8_t extra[1];
    size_t got = 0;
    if (encoding == PayloadEncoding::Binary) {
        if (Status s = src.read(extra, 1, &got); !s.ok()) return s;
        if (got)
            return errorAt(name, field,
                           "size mismatch: the data holds more than the " +
                               std::to_string(voxels * scalarTypeSize(layout.type)) + " bytes that " +
                               std::to_string(info.dims[0]) + "x" + std::to_string(info.dims[1]) + "x" +
                               std::to_string(info.dims[2]) + " " + scalarTypeName(layout.type) + " needs");
    } else {
        NumberReader reader(src);
        double v = 0;
        int r = 0;
        std::string bad;
        if (Status s = reader.next(&v, &r, &bad); !s.ok()) return s;
        if (r != 0) return errorAt(name, field, "size mismatch: more than " + std::to_string(voxels) + " ascii values");
    }
    return Status::success();
}

}  // namespace

namespace {

std::string dimsText(const VolumeInfo& info) {
    return std::to_string(info.dims[0]) + "x" + std::to_string(info.dims[1]) + "x" + std::to_string(info.dims[2]);
}

// Uncompressed data in a file: mapped where it lies, never copied.
Status mapPayload(const FileSource& file, const PayloadLayout& layout, bool require_end, VolumeInfo info,
                  const std::string& name, const std::string& field, std::unique_ptr<Volume>* out) {
    const uint64_t need = payloadBytes(layout);
    const uint64_t have = file.fileSize() - file.position();
    const std::string what = dimsText(info) + " " + scalarTypeName(layout.type);
    if (have < need)
        return errorAt(name, field,
                       "size mismatch: the data holds " + std::to_string(have) + " bytes but " + what + " needs " +
                           std::to_string(need));
    if (require_end && have > need)
        return errorAt(
            name, field,
            "size mismatch: the data holds more than the " + std::to_string(need) + " bytes that " + what + " needs");
    std::shared_ptr<FileMapping> mapping;
    if (Status s = FileMapping::open(file.path(), field, &mapping); !s.ok()) return s;
    // The file may have changed between the size check and the mapping.
    if (mapping->size() < file.position() + need)
        return errorAt(name, field, "the file shrank while it was being opened");
    auto volume = std::make_unique<GridVolume>(std::move(info), std::move(mapping), file.position(),
                                               gridLayoutFor(layout, hostIsBigEndian()));
    if (Status s = volume->scanRange(0, name, field); !s.ok()) return s;
    *out = std::move(volume);
    return Status::success();
}

// Compressed data from a file: decoded once into a scratch buffer (file-backed when large), as
// the file's bytes, then read in place like a mapped file.
Status cachePayload(ByteSource& src, const PayloadLayout& layout, bool require_end, VolumeInfo info,
                    const std::string& name, const std::string& field, std::unique_ptr<Volume>* out) {
    const uint64_t need = payloadBytes(layout);
    ScratchBuffer buffer;
    if (Status s = ScratchBuffer::create(need, "the decoded voxels of " + name, &buffer); !s.ok()) return s;
    uint64_t done = 0;
    while (done < need) {
        const size_t want = size_t(std::min<uint64_t>(need - done, uint64_t(1) << 24));
        size_t got = 0;
        if (Status s = src.read(buffer.data() + done, want, &got); !s.ok()) return s;
        done += got;
        if (got < want)
            return errorAt(name, field,
                           "size mismatch: the data holds " + std::to_string(done) + " bytes but " + dimsText(info) +
                               " " + scalarTypeName(layout.type) + " needs " + std::to_string(need));
    }
    if (require_end) {
        uint8_t extra[1];
        size_t got = 0;
        if (Status s = src.read(extra, 1, &got); !s.ok()) return s;
        if (got)
            return errorAt(name, field,
                           "size mismatch: the data holds more than the " + std::to_string(need) + " bytes that " +
                               dimsText(info) + " " + scalarTypeName(layout.type) + " needs");
    }
    buffer.doneWriting();
    auto volume =
        std::make_unique<GridVolume>(std::move(info), std::move(buffer), gridLayoutFor(layout, hostIsBigEndian()));
    if (Status s = volume->scanRange(0, name, field); !s.ok()) return s;
    *out = std::move(volume);
    return Status::success();
}

}  // namespace

Status decodePayload(ByteSource& src, const PayloadLayout& layout, PayloadEncoding encoding, bool require_end,
                     const std::string& name, const std::string& field, const VolumeLimits& limits,
                     std::unique_ptr<Volume>* out) {
    VolumeInfo info;
    if (Status s = placedInfo(layout, name, field, &info); !s.ok()) return s;
    const std::array<int64_t, 3> out_dims = info.dims;
    const uint64_t voxels = info.voxelCount();
    const bool to_memory = encoding == PayloadEncoding::Ascii || !src.backedByFile();
    if (to_memory && voxels > limits.max_voxels)
        return errorAt(name, field,
                       dimsText(info) + " = " + std::to_string(voxels) + " voxels, more than the limit of " +
                           std::to_string(limits.max_voxels) +
                           " for a volume decoded into memory (ascii, or parsed from memory)");
    // The input must be able to hold the payload before the grid is allocated for it: a header
    // that promises more voxels than its data can carry costs an error, not gigabytes.
    if (const int64_t most = src.maxRemaining(); most >= 0) {
        const uint64_t least = encoding == PayloadEncoding::Binary ? payloadBytes(layout) : 2 * voxels - 1;
        if (uint64_t(most) < least) {
            const bool exact = src.remaining() >= 0;
            return errorAt(name, field,
                           "size mismatch: the data holds " + std::string(exact ? "" : "at most ") +
                               std::to_string(most) + " bytes but " + std::to_string(info.dims[0]) + "x" +
                               std::to_string(info.dims[1]) + "x" + std::to_string(info.dims[2]) + " " +
                               scalarTypeName(layout.type) +
                               (encoding == PayloadEncoding::Binary ? " needs " : " as ascii needs at least ") +
                               std::to_string(least));
        }
    }
    if (encoding == PayloadEncoding::Binary) {
        if (const FileSource* file = src.file())
            return mapPayload(*file, layout, require_end, std::move(info), name, field, out);
        if (src.backedByFile()) return cachePayload(src, layout, require_end, std::move(info), name, field, out);
    }
    // Parsed from memory, or ascii: decoded into memory as float (max_voxels checked above).
    std::vector<float> grid;
    grid.reserve(static_cast<size_t>(voxels));
    adviseHugePages(grid.data(), grid.capacity() * sizeof(float));
    grid.resize(static_cast<size_t>(voxels));
    Placement pl = placementFor(layout, out_dims, grid.data());
    const bool scaled = !(layout.scale == 1.0 && layout.offset == 0.0);
    if (Status s = encoding == PayloadEncoding::Binary ? readBinary(src, layout, info, scaled, name, field, &pl)
                                                       : readAscii(src, layout, info, scaled, name, field, &pl);
        !s.ok())
        return s;
    if (require_end)
        if (Status s = checkEnd(src, layout, encoding, info, name, field); !s.ok()) return s;

    // Range and finiteness in one branch-free pass (vectorises); locate a bad voxel only if needed.
    float lo = grid[0], hi = grid[0];
    bool non_finite = false;
    for (float v : grid) {
        lo = std::min(lo, v);
        hi = std::max(hi, v);
        non_finite |= !(std::fabs(v) <= std::numeric_limits<float>::max());
    }
    if (non_finite)
        for (size_t i = 0; i < grid.size(); ++i)
            if (!std::isfinite(grid[i])) return errorAt(name, field, nonFiniteVoxelProblem(i, out_dims));
    info.value_min = lo;
    info.value_max = hi;
    *out = std::make_unique<MemoryVolume>(std::move(info), std::move(grid));
    return Status::success();
}

}  // namespace ibvr::baker::detail
