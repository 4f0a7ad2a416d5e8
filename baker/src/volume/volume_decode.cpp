// baker/src/volume/volume_decode.cpp: the payload decoder shared by the NRRD, MetaImage, NIfTI and raw
// readers (volume_io.h, decodePayload). Raw data in a file is mapped, compressed data from a file is
// inflated once into a scratch buffer (GridVolume reads both in place); ascii data and data parsed
// from memory stream through a fixed 1 MiB buffer, each value written straight into its place in
// the float grid (axis flips and permutations folded into the write strides).
#include "grid_volume.h"
#include "volume_io.h"
#include "volume_text.h"

#include <sys/mman.h>
#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>

namespace ibvr::baker::detail {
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

Status readAscii(NumberReader& reader, const PayloadLayout& layout, const VolumeInfo& info, bool scaled,
                 const std::string& name, const std::string& field, Placement* pl_out) {
    Placement& pl = *pl_out;
    const uint64_t voxels = info.voxelCount();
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

// With `require_end`: the source must hold nothing after the payload. `ascii` is the reader the
// values came through (it has read ahead of them).
Status checkEnd(ByteSource& src, NumberReader* ascii, const PayloadLayout& layout, PayloadEncoding encoding,
                const VolumeInfo& info, const std::string& name, const std::string& field) {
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
        NumberReader& reader = *ascii;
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

Status placedVolumeInfo(const PayloadLayout& layout, const std::string& name, const std::string& field,
                        VolumeInfo* out) {
    return placedInfo(layout, name, field, out);
}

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
    // One reader for the values and the end check: it reads ahead of the values it returns.
    std::unique_ptr<NumberReader> ascii;
    if (encoding == PayloadEncoding::Ascii) ascii = std::make_unique<NumberReader>(src);
    if (Status s = encoding == PayloadEncoding::Binary ? readBinary(src, layout, info, scaled, name, field, &pl)
                                                       : readAscii(*ascii, layout, info, scaled, name, field, &pl);
        !s.ok())
        return s;
    if (require_end)
        if (Status s = checkEnd(src, ascii.get(), layout, encoding, info, name, field); !s.ok()) return s;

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
