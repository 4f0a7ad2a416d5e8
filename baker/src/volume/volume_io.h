// baker/src/volume/volume_io.h: the machinery the volume readers share (private to the baker): byte
// sources (memory, file, zlib/gzip inflate), the axis layout a header describes, and the decoder
// that turns a payload into a MemoryVolume. Safe for untrusted input: sizes are checked against
// VolumeLimits with overflow-safe arithmetic before any allocation, and a source never yields more
// bytes than the caller asked for.
#pragma once

#include <ibvr/baker/volume.h>

#include <array>
#include <cstdint>
#include <cstdio>
#include <memory>
#include <string>
#include <string_view>

namespace ibvr::baker::detail {

// A sequential stream of bytes. read() fills up to n bytes; *got < n only at the end of the data.
class ByteSource {
public:
    virtual ~ByteSource() = default;
    virtual Status read(uint8_t* dst, size_t n, size_t* got) = 0;
    // Bytes left, when known (files, memory); -1 otherwise (inflated streams).
    virtual int64_t remaining() const { return -1; }
    // An upper bound on the bytes left, when one is known (remaining() where that is known); -1
    // otherwise. Lets a decoder refuse a payload the input cannot hold before allocating for it.
    virtual int64_t maxRemaining() const { return remaining(); }
    // The file this source reads as it is (no decoding in between), or nullptr.
    virtual const class FileSource* file() const { return nullptr; }
    // True when the bytes come from a file (possibly through a decoder), not from memory.
    virtual bool backedByFile() const { return file() != nullptr; }
};

// Bytes in memory; `from_file`: they are a file's (read whole because it is small), so a volume
// decoded from them is stored as a file's would be (volume.h, "Storage").
class SpanSource final : public ByteSource {
public:
    SpanSource(const uint8_t* data, size_t size, bool from_file = false)
        : m_data(data), m_size(size), m_from_file(from_file) {}
    Status read(uint8_t* dst, size_t n, size_t* got) override;
    int64_t remaining() const override { return int64_t(m_size - m_pos); }
    bool backedByFile() const override { return m_from_file; }

private:
    const uint8_t* m_data;
    size_t m_size;
    size_t m_pos = 0;
    bool m_from_file = false;
};

// Reads a file from `offset` on. `name` and `field` appear in messages.
class FileSource final : public ByteSource {
public:
    ~FileSource() override;
    static Status open(const std::string& path, uint64_t offset, const std::string& field,
                       std::unique_ptr<FileSource>* out);
    Status read(uint8_t* dst, size_t n, size_t* got) override;
    int64_t remaining() const override { return int64_t(m_size - m_pos); }
    const FileSource* file() const override { return this; }
    uint64_t fileSize() const { return m_size; }
    uint64_t position() const { return m_pos; }
    const std::string& path() const { return m_path; }

private:
    FileSource() = default;
    FILE* m_file = nullptr;
    std::string m_path, m_field;
    uint64_t m_size = 0, m_pos = 0;
};

// Inflates a zlib or gzip stream (auto-detected; concatenated gzip members are followed). Bytes after
// the last member that do not start another member are ignored, as gzip(1) does with a warning.
class InflateSource final : public ByteSource {
public:
    InflateSource(ByteSource* inner, std::string name, std::string field);
    ~InflateSource() override;
    Status read(uint8_t* dst, size_t n, size_t* got) override;
    // Deflate expands at most 1032:1, whatever the number of gzip members.
    int64_t maxRemaining() const override;
    bool backedByFile() const override { return m_inner->backedByFile(); }

private:
    struct State;
    std::unique_ptr<State> m_state;
    ByteSource* m_inner;
    std::string m_name, m_field;
};

// Skips exactly n bytes; error "<name>: <field>: ..." when the data ends first.
Status skipBytes(ByteSource& src, uint64_t n, const std::string& name, const std::string& field);
// Skips n lines (each ending in '\n').
Status skipLines(ByteSource& src, uint64_t n, const std::string& name, const std::string& field);

// What a header says about the payload and its placement in the world.
struct PayloadLayout {
    std::array<int64_t, 3> file_dims{0, 0, 0};  // sizes in file order (axis 0 fastest)
    ScalarType type = ScalarType::UInt8;
    bool big_endian = false;
    // File axis a runs along world axis world_axis[a] with signed world step step[a] per sample.
    std::array<int, 3> world_axis{0, 1, 2};
    std::array<double, 3> step{1, 1, 1};
    bool have_origin = false;
    std::array<double, 3> origin{0, 0, 0};  // world position of file voxel (0,0,0)
    double scale = 1.0, offset = 0.0;       // value = scale * stored + offset (NIfTI scl_*)
};

// Checks dims against the limits (each >= 2, <= max_dim, product * type size without overflow and
// <= max_payload_bytes). max_voxels is checked where a volume is decoded into memory. `field` names the header field
// the dims came from.
Status checkDims(const std::array<int64_t, 3>& dims, ScalarType type, const VolumeLimits& limits,
                 const std::string& name, const std::string& field);
// Expected payload bytes (dims must have passed checkDims).
uint64_t payloadBytes(const PayloadLayout& layout);

// The placed grid (dims, spacing, origin, type) a layout describes, flips and permutations folded in,
// as decodePayload places it; for readers that fill a ScratchBuffer themselves (DICOM).
Status placedVolumeInfo(const PayloadLayout& layout, const std::string& name, const std::string& field,
                        VolumeInfo* out);

enum class PayloadEncoding { Binary, Ascii };

// Decodes exactly payloadBytes(layout) bytes (Binary) or voxelCount numbers (Ascii) from `src`
// into a volume placed as the layout says: binary data straight from a file is memory-mapped
// (a GridVolume over the file), binary data decoded from a file (gzip/zlib) goes once into a
// scratch buffer read in place (GridVolume), and anything else (ascii, data parsed from memory)
// becomes a float MemoryVolume of at most limits.max_voxels. Fails on short data; with
// `require_end`, also when the source holds more bytes after the payload.
Status decodePayload(ByteSource& src, const PayloadLayout& layout, PayloadEncoding encoding, bool require_end,
                     const std::string& name, const std::string& field, const VolumeLimits& limits,
                     std::unique_ptr<Volume>* out);

// Checks a per-axis direction set is axis-aligned (each vector has one non-zero component, the
// three components distinct) and fills layout.world_axis / layout.step.
Status axisAlignedLayout(const double dirs[3][3], const std::string& name, const std::string& field,
                         PayloadLayout* layout);

// A data file named by a detached header: resolved beside `header_path`, refused outside its
// directory unless limits.allow_remote_data_files.
Status resolveDataFile(const std::string& header_path, const std::string& data_name, const VolumeLimits& limits,
                       const std::string& field, std::string* out_path);

// The data file a detached header names in `field` (`value` as written there), opened: refused for
// multi-file data (LIST, or a pattern with three or more tokens and a %), for a header parsed from
// memory, and as resolveDataFile refuses. `*data_name` becomes the data file's path.
struct ReadRequest;
Status openDetachedData(const ReadRequest& req, std::string_view value, const std::string& field,
                        std::unique_ptr<FileSource>* file, std::string* data_name);

// Per-format readers. `bytes` holds the start of the file (at most max_header_bytes for the text
// formats, the whole file for parse-from-memory); `path` is "" when parsing from memory (then any
// reference to another file is refused).
struct ReadRequest {
    std::string name;                // for messages (file path, or the caller's name)
    std::string path;                // "" when parsing from memory
    const uint8_t* bytes = nullptr;  // file prefix or the whole buffer
    size_t size = 0;
    bool whole = false;  // bytes holds the whole input
    const VolumeLimits* limits = nullptr;
    const VolumeSelection* select = nullptr;  // never null for loadVolume's requests
};
Status readNrrd(const ReadRequest& req, std::unique_ptr<Volume>* out);
Status readMetaImage(const ReadRequest& req, std::unique_ptr<Volume>* out);
Status readNifti(const ReadRequest& req, std::unique_ptr<Volume>* out);
// VTK XML image data (vti_read.cpp). Reads req.path itself (the prefix is only for sniffing); from
// memory when req.path is "". looksLikeVti: a <VTKFile ... type="ImageData"> tag near the start.
Status readVti(const ReadRequest& req, std::unique_ptr<Volume>* out);
bool looksLikeVti(const uint8_t* bytes, size_t size);
Status readRaw(const std::string& path, const RawHints& hints, const VolumeLimits& limits,
               std::unique_ptr<Volume>* out);
// OME-Zarr (NGFF 0.4, Zarr v2): `path` is the image's directory (zarr_read.cpp). isZarrDirectory:
// the directory's name ends in .zarr, or its .zattrs holds "multiscales".
bool isZarrDirectory(const std::string& path, const VolumeLimits& limits);
Status readZarr(const std::string& path, const VolumeLimits& limits, const VolumeSelection& select,
                std::unique_ptr<Volume>* out);
// DICOM (dicom_read.cpp): `path` is a directory of one series' slices, or one (multi-frame) file.
Status readDicom(const std::string& path, bool directory, const VolumeLimits& limits, std::unique_ptr<Volume>* out);

inline Status errorAt(const std::string& name, const std::string& field, const std::string& problem) {
    return Status::error(name + ": " + field + ": " + problem);
}
// The problem text for a non-finite voxel at linear index `index` (x fastest) of a grid of `dims`.
std::string nonFiniteVoxelProblem(uint64_t index, const std::array<int64_t, 3>& dims);

}  // namespace ibvr::baker::detail
