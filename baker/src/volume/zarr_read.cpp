// baker/src/volume/zarr_read.cpp: the OME-Zarr reader (NGFF 0.4 multiscales over Zarr v2 arrays), after
// the NGFF 0.4 specification and the Zarr v2 storage specification. Safe for untrusted input.
//
// VOLUME is the image's directory (NAME.zarr, or any directory whose .zattrs holds "multiscales").
// Read:
//   .zattrs: multiscales[0] (a file with several images reads the first); "version" "0.4" when
//     given; "axes" of 3 to 5 entries, the last three the space axes z, y, x in that order (x
//     fastest), any before them a time ("t") or channel ("c") axis of size 1; datasets[K].path for
//     --resolution-level K (0 = the first listed, full resolution by NGFF's rule); the dataset's
//     coordinateTransformations (a "scale", then optionally a "translation"), then the
//     multiscales-level ones if any. Voxel (i, j, k) sits at translation + (i, j, k) * scale,
//     node-centred (NGFF: the translation is voxel 0's centre). A negative scale flips the axis as
//     NRRD's negative space directions do. Units ("unit") are taken as written, not converted.
//   .zarray: zarr_format 2; shape; chunks (edge chunks are stored full-size and cropped); dtype
//     |i1 |u1 <i2 <u2 <i4 <u4 <f4 <f8 and the big-endian ones (>i2 ... >f8); compressor null, zlib,
//     gzip, zstd or blosc (any of the codecs the system's c-blosc 1.21 was built with, shuffle or
//     not); fill_value a number, "NaN", "Infinity", "-Infinity" or null (read as 0); order "C";
//     filters null or []; dimension_separator "." or "/". A chunk file that is absent is the fill
//     value throughout (zarr's write_empty_chunks=False leaves such chunks out).
//   .zgroup, when present: zarr_format 2.
// Refused, each with one line "<file>: <field>: <problem>": order "F", any filter, other dtypes and
// codecs, a time/channel axis longer than 1, axes not ending in z, y, x, a transformation given by
// "path", a level out of range, a dataset path leaving the image's directory, --array, and a
// chunk that decodes to anything but exactly its size (named by its file). Caps before allocation:
// .zattrs/.zarray at most VolumeLimits::max_header_bytes, the grid by checkDims, a decoded chunk
// at most kZarrMaxChunkBytes and max_voxels elements, at most kZarrMaxChunks chunks, a chunk file at most a little more
// than its decoded size. Files are opened non-blocking and must be regular files (a FIFO cannot hang a read).
//
// Storage: the grid in its own type in one ScratchBuffer (anonymous memory up to the scratch limit,
// an unlinked file beyond), read in place by a GridVolume; chunks are decoded a few at a time (one
// chunk buffer per worker thread) and copied, cropped, into it.
//
// This file reads the directory (the small metadata files, then every chunk, a few threads at a
// time) and builds the volume; parsing the metadata and decoding a chunk's bytes is
// zarr_parse.cpp's.
#include "zarr_read.h"

#include "grid_volume.h"
#include "volume_text.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <limits>
#include <mutex>
#include <thread>

namespace ibvr::baker::detail {

using Json = nlohmann::json;

// Reads a whole regular file of at most max_bytes. Non-blocking open: a FIFO or device in the
// image's directory is refused instead of blocking. *missing: the file does not exist.
Status readSmallFile(const std::string& path, const std::string& field, uint64_t max_bytes, std::string* out,
                     bool* missing) {
    if (missing) *missing = false;
    const int fd = ::open(path.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC);
    if (fd < 0) {
        const int e = errno;
        if (missing && (e == ENOENT || e == ENOTDIR)) {
            *missing = true;
            return Status::success();
        }
        return errorAt(path, field, std::string("cannot open: ") + std::strerror(e));
    }
    struct stat st {};
    if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
        ::close(fd);
        return errorAt(path, field, "not a regular file");
    }
    if (uint64_t(st.st_size) > max_bytes) {
        ::close(fd);
        return errorAt(path, field,
                       "the file is " + std::to_string(uint64_t(st.st_size)) + " bytes, more than the limit of " +
                           std::to_string(max_bytes));
    }
    out->resize(size_t(st.st_size));
    size_t done = 0;
    while (done < out->size()) {
        const ssize_t got = ::pread(fd, out->data() + done, out->size() - done, off_t(done));
        if (got < 0 && errno == EINTR) continue;
        if (got <= 0) break;
        done += size_t(got);
    }
    ::close(fd);
    if (done != out->size()) return errorAt(path, field, "read error (the file shrank while it was read?)");
    return Status::success();
}

bool isZarrDirectory(const std::string& path, const VolumeLimits& limits) {
    std::string p = path;
    while (p.size() > 1 && p.back() == '/') p.pop_back();
    if (endsWith(p, ".zarr")) return true;
    std::string text;
    bool missing = false;
    if (!readSmallFile(p + "/.zattrs", ".zattrs", limits.max_header_bytes, &text, &missing).ok() || missing)
        return false;
    return text.find("\"multiscales\"") != std::string::npos;
}

namespace {

// Decodes every chunk of `a` (stored under `dir`) into `grid` (x fastest, the file's byte order).
Status decodeAllChunks(const ZarrArray& a, const std::string& dir, uint8_t* grid) {
    const size_t elem = scalarTypeSize(a.type);
    const int64_t nx = a.dims[0], ny = a.dims[1];
    const int64_t chx = a.chunk_dims[0], chy = a.chunk_dims[1], chz = a.chunk_dims[2];
    const uint64_t total = uint64_t(a.chunk_count[0]) * uint64_t(a.chunk_count[1]) * uint64_t(a.chunk_count[2]);
    // A stored chunk is at most a little larger than its decoded bytes (zlib, zstd and blosc all
    // bound their expansion well below this); an uncompressed one is exactly its size.
    const uint64_t max_file = a.codec == ZarrCodec::None ? a.chunk_bytes : a.chunk_bytes + a.chunk_bytes / 16 + 4096;
    // One fill row (the widest a chunk writes), for chunks that are not stored.
    std::vector<uint8_t> fill_row(size_t(chx) * elem);
    for (int64_t i = 0; i < chx; ++i) std::memcpy(fill_row.data() + size_t(i) * elem, a.fill.data(), elem);

    unsigned workers = std::max(1u, std::min(4u, std::thread::hardware_concurrency()));
    // Keep the chunk buffers of all workers within about 1 GiB.
    workers = unsigned(std::max<uint64_t>(1, std::min<uint64_t>(workers, (uint64_t(1) << 30) / (2 * max_file + 1))));
    workers = unsigned(std::min<uint64_t>(workers, total));
    std::atomic<uint64_t> next{0};
    std::atomic<bool> stop{false};
    std::mutex error_mutex;
    uint64_t error_index = std::numeric_limits<uint64_t>::max();
    Status error = Status::success();

    auto work = [&]() {
        std::string stored;
        std::vector<uint8_t> chunk(size_t(a.chunk_bytes));
        for (;;) {
            if (stop) break;
            const uint64_t i = next.fetch_add(1);
            if (i >= total) break;
            const int64_t cx = int64_t(i % uint64_t(a.chunk_count[0]));
            const int64_t cy = int64_t((i / uint64_t(a.chunk_count[0])) % uint64_t(a.chunk_count[1]));
            const int64_t cz = int64_t(i / (uint64_t(a.chunk_count[0]) * uint64_t(a.chunk_count[1])));
            const std::string file = dir + "/" + zarrChunkKey(a, cx, cy, cz);
            bool missing = false;
            Status s = readSmallFile(file, "chunk", max_file, &stored, &missing);
            if (!s.ok() && s.message.find("more than the limit") != std::string::npos)
                s = errorAt(file, "chunk",
                            "the file is larger than a " + chunkShapeText(a) + " chunk of " +
                                std::to_string(a.chunk_bytes) + " bytes can be stored " + zarrCodecName(a.codec) +
                                " (at most " + std::to_string(max_file) + " bytes)");
            if (s.ok() && !missing)
                s = decodeZarrChunk(a, reinterpret_cast<const uint8_t*>(stored.data()), stored.size(), file,
                                    chunk.data());
            if (!s.ok()) {
                std::lock_guard<std::mutex> lock(error_mutex);
                // Chunks are claimed in order, so the lowest failing one is the same on every run.
                if (i < error_index) error_index = i, error = s;
                stop = true;
                break;
            }
            const int64_t x0 = cx * chx, y0 = cy * chy, z0 = cz * chz;
            const int64_t ex = std::min(chx, nx - x0), ey = std::min(chy, ny - y0), ez = std::min(chz, a.dims[2] - z0);
            for (int64_t z = 0; z < ez; ++z)
                for (int64_t y = 0; y < ey; ++y) {
                    uint8_t* d = grid + size_t(((z0 + z) * ny + (y0 + y)) * nx + x0) * elem;
                    const uint8_t* src = missing ? fill_row.data() : chunk.data() + size_t((z * chy + y) * chx) * elem;
                    std::memcpy(d, src, size_t(ex) * elem);
                }
        }
    };
    std::vector<std::thread> pool;
    for (unsigned w = 1; w < workers; ++w) pool.emplace_back(work);
    work();
    for (auto& t : pool) t.join();
    return error;
}

}  // namespace

Status readZarr(const std::string& path_in, const VolumeLimits& limits, const VolumeSelection& select,
                std::unique_ptr<Volume>* out) {
    out->reset();
    std::string path = path_in;
    while (path.size() > 1 && path.back() == '/') path.pop_back();
    if (!select.array.empty())
        return errorAt(
            path, "--array",
            "an OME-Zarr image holds one array per resolution level; choose a level with --resolution-level");
    std::string text;
    bool missing = false;
    // .zgroup is optional; when present it must be a Zarr v2 group.
    if (Status s = readSmallFile(path + "/.zgroup", "zarr_format", limits.max_header_bytes, &text, &missing); !s.ok())
        return s;
    if (!missing) {
        Json group;
        if (Status s = parseJson(path + "/.zgroup", text, &group); !s.ok()) return s;
        int64_t v = 0;
        if (!group.contains("zarr_format") || !getInt(group["zarr_format"], &v) || v != 2)
            return errorAt(path + "/.zgroup", "zarr_format", "not 2: only Zarr v2 is supported");
    }
    const std::string attrs_name = path + "/.zattrs";
    if (Status s = readSmallFile(attrs_name, "multiscales", limits.max_header_bytes, &text); !s.ok()) return s;
    ZarrImage image;
    if (Status s = parseZarrAttrs(attrs_name, text, select.level, &image); !s.ok()) return s;
    const std::string array_dir = path + "/" + image.path;
    const std::string array_name = array_dir + "/.zarray";
    if (Status s = readSmallFile(array_name, "zarr_format", limits.max_header_bytes, &text, &missing); !s.ok())
        return s;
    if (missing)
        return errorAt(array_name, "file",
                       "missing: level " + std::to_string(select.level) + " (" + quoteForMessage(image.path) +
                           ") has no array metadata");
    ZarrArray array;
    if (Status s = parseZarrArray(array_name, text, image, limits, &array); !s.ok()) return s;

    PayloadLayout layout;
    layout.file_dims = array.dims;
    layout.type = array.type;
    layout.big_endian = array.big_endian;
    layout.have_origin = true;
    VolumeInfo info;
    info.source = path;
    info.source_type = array.type;
    info.dims = array.dims;
    for (int w = 0; w < 3; ++w) {
        const size_t a = size_t(w);
        layout.step[a] = image.scale[a];
        info.spacing[a] = std::fabs(image.scale[a]);
        // A negative scale flips the axis: the grid starts at the far end, every voxel keeps its place.
        info.origin[a] = image.translation[a] + (image.scale[a] < 0 ? double(array.dims[a] - 1) * image.scale[a] : 0.0);
        if (!std::isfinite(info.origin[a]) || !std::isfinite(info.spacing[a]))
            return errorAt(attrs_name, "coordinateTransformations", "the placement is not finite");
    }
    ScratchBuffer buffer;
    if (Status s = ScratchBuffer::create(payloadBytes(layout), "the decoded voxels of " + path, &buffer); !s.ok())
        return s;
    if (Status s = decodeAllChunks(array, array_dir, buffer.data()); !s.ok()) return s;
    buffer.doneWriting();
    auto volume =
        std::make_unique<GridVolume>(std::move(info), std::move(buffer), gridLayoutFor(layout, hostIsBigEndian()));
    if (Status s = volume->scanRange(0, path, "data"); !s.ok()) return s;
    *out = std::move(volume);
    return Status::success();
}

}  // namespace ibvr::baker::detail
