// baker/src/volume/zarr_read.h: the pieces of the OME-Zarr (NGFF 0.4, Zarr v2) reader that work on
// bytes rather than files: the multiscales metadata (.zattrs), the array metadata (.zarray) and one
// chunk's decoding (zarr_parse.cpp). readZarr (volume_io.h, zarr_read.cpp) puts them together over
// a directory; the fuzz target (fuzz/fuzz_zarr.cpp) and the corpus replay call them on bytes from
// memory. Safe for untrusted input: every message reads "<name>: <field>: <problem>", every size is
// capped before allocation.
#pragma once

#include "volume_io.h"

#include <nlohmann/json_fwd.hpp>

#include <array>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace ibvr::baker::detail {

// What .zattrs says about one resolution level of multiscales[0].
struct ZarrImage {
    std::vector<std::string> axes;  // names, slowest first; the last three are z, y, x
    int levels = 0;                 // datasets in multiscales[0]
    int multiscales = 0;            // entries in "multiscales" (only the first is read)
    std::string path;               // datasets[level].path
    // World placement of the level, per world axis x, y, z: voxel (i, j, k) at
    // translation + (i, j, k) * scale (dataset transformations, then the multiscales-level ones).
    std::array<double, 3> scale{1, 1, 1};
    std::array<double, 3> translation{0, 0, 0};
};

enum class ZarrCodec { None, Zlib, Gzip, Zstd, Blosc };
const char* zarrCodecName(ZarrCodec c);

// What .zarray says about the array of one level.
struct ZarrArray {
    std::vector<int64_t> shape, chunks;  // every axis, slowest first (C order)
    ScalarType type = ScalarType::UInt8;
    bool big_endian = false;
    std::string dtype;  // as written, for messages
    ZarrCodec codec = ZarrCodec::None;
    std::string blosc_cname;                      // for messages only
    std::vector<uint8_t> fill;                    // one element in the file's byte order
    char separator = '.';                         // dimension_separator
    uint64_t chunk_bytes = 0;                     // a whole (uncropped) chunk, decoded
    std::array<int64_t, 3> dims{0, 0, 0};         // x, y, z sizes
    std::array<int64_t, 3> chunk_dims{0, 0, 0};   // x, y, z chunk sizes
    std::array<int64_t, 3> chunk_count{0, 0, 0};  // chunks along x, y, z
};

// The largest decoded chunk accepted (one is held per decoding thread).
constexpr uint64_t kZarrMaxChunkBytes = uint64_t(1) << 28;
// The most chunks an array may have (each is a file to open): 16.7 million, e.g. 64^3-voxel chunks
// of a 1 TiB uint8 grid.
constexpr uint64_t kZarrMaxChunks = uint64_t(1) << 24;

// Parses .zattrs text (`name` is its file name in messages) and picks level `level`.
Status parseZarrAttrs(const std::string& name, std::string_view text, int level, ZarrImage* out);
// Parses .zarray text against the axes of `image`: the last three axes' sizes are checked with
// checkDims, leading axes must have size 1, a chunk must decode to at most kZarrMaxChunkBytes and
// at most limits.max_voxels elements.
Status parseZarrArray(const std::string& name, std::string_view text, const ZarrImage& image,
                      const VolumeLimits& limits, ZarrArray* out);
// Decodes one stored chunk (`size` bytes at `data`) into dst, exactly array.chunk_bytes bytes in
// the file's byte order. A chunk that decodes to any other size is an error naming `chunk_name`.
Status decodeZarrChunk(const ZarrArray& array, const uint8_t* data, size_t size, const std::string& chunk_name,
                       uint8_t* dst);
// The chunk file name (key) of chunk (cx, cy, cz), leading axes at index 0.
std::string zarrChunkKey(const ZarrArray& array, int64_t cx, int64_t cy, int64_t cz);

// Helpers the reader's two files share (and its tests may call): zarr_parse.cpp defines the JSON and
// text ones and hostIsBigEndian, zarr_read.cpp readSmallFile.
// Parses JSON text that must be an object; a parse error is one line naming `name`.
Status parseJson(const std::string& name, std::string_view text, nlohmann::json* out);
// An integer JSON value that fits int64_t (not a float, not a larger unsigned).
bool getInt(const nlohmann::json& j, int64_t* out);
// "64x64x64 <u2": the chunk shape and dtype, for messages.
std::string chunkShapeText(const ZarrArray& a);
bool hostIsBigEndian();
// Reads a whole regular file of at most max_bytes. Non-blocking open: a FIFO or device in the
// image's directory is refused instead of blocking. *missing (when given): the file does not exist,
// which is then not an error.
Status readSmallFile(const std::string& path, const std::string& field, uint64_t max_bytes, std::string* out,
                     bool* missing = nullptr);

// The fuzzing entry point: `data` holds the .zattrs text, a NUL byte, the .zarray text, a NUL byte
// and the bytes of chunk (0, 0, 0); `name` appears in messages. Parses both metadata files (level
// 0) and decodes that chunk into a buffer of its size. *array_out, when given, receives the array.
Status parseZarrFromMemory(const uint8_t* data, size_t size, const std::string& name, const VolumeLimits& limits,
                           ZarrArray* array_out = nullptr, std::vector<uint8_t>* chunk_out = nullptr);

}  // namespace ibvr::baker::detail
