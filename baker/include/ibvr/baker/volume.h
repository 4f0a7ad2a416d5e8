// ibvr/baker/volume.h: scalar volumes and their readers (NRRD, MetaImage, NIfTI-1, raw, OME-Zarr, VTK .vti,
// DICOM).
// World placement (docs/cli.md, "World space"): voxel (i,j,k) sits at origin + (i*sx, j*sy, k*sz),
// node-centred; the box is [origin, origin + (N-1)*spacing]. A file without an origin is placed with
// its box centred on the world origin. Axis-aligned `space directions` are honoured (a negative
// direction is folded into the data order so spacing is always positive: the axis is flipped and
// the origin moved to the other end, so every voxel keeps its world position). A permutation of the
// axes (axis 0 along world y, say) is folded the same way. Coordinates are taken as written (no
// RAS/LPS conversion), exactly as teem's gage and the VTK peer script use them.
//
// Access goes through the Volume interface: consumers read boxes of voxels as float, never a raw
// pointer to the whole grid, so the voxels can stay where and as they are.
//
// Readers: safe for untrusted input. Every size is checked with overflow-safe arithmetic against
// VolumeLimits before anything is allocated or mapped; gzip/zlib payloads are inflated into a buffer
// of exactly the expected size, never more. Every failure is a Status whose message reads
// "<file>: <field>: <problem>".
//
// Supported (details in docs in each reader's source file):
//   NRRD (.nrrd attached, .nhdr detached): types int8..uint32, float, double and every NRRD alias
//     ("uchar", "unsigned short", "int32_t", ...); encodings raw, gzip and ascii; endian; `spacings`
//     or axis-aligned `space directions` + `space origin`; `line skip`, `byte skip` (-1 for raw);
//     `data file` naming one file beside the header (see VolumeLimits::allow_remote_data_files).
//   MetaImage (.mhd with .raw/.zraw beside it, .mha with LOCAL data): MET_CHAR..MET_DOUBLE,
//     CompressedData (zlib), ElementSpacing, Offset/Origin/Position, axis-aligned TransformMatrix.
//   NIfTI-1 (.nii, .nii.gz, .hdr+.img): both byte orders, uint8..uint32/int8/float/double,
//     pixdim as spacing, scl_slope/scl_inter applied, sform (preferred) or qform if axis-aligned.
//   Raw (.raw): dims/type from RawHints or from the name NAME_XxYxZ_TYPE.raw.
//   OME-Zarr (a .zarr directory, NGFF 0.4 over Zarr v2): multiscales[0], axes [t] [c] z y x with t/c
//     of size 1, level VolumeSelection::level, scale/translation (dataset, then multiscales-level);
//     dtypes |i1 |u1 <i2 <u2 <i4 <u4 <f4 <f8 and big-endian; compressors none, zlib, gzip, zstd,
//     blosc; fill_value for absent chunks; order C, no filters. Decoded chunk by chunk into a
//     scratch buffer in its own type (zarr_read.cpp has the full list of what is refused).
//   VTK XML image data (.vti, vtkXMLImageDataWriter's output; expat, zlib, lz4, no VTK): ascii,
//     inline base64 and appended raw/base64 data; no, zlib or lz4 compression; UInt32/UInt64 headers;
//     both byte orders; Int8..UInt32, Float32, Float64 scalars; WholeExtent + Origin + Spacing +
//     axis-aligned Direction; the active point scalars or VolumeSelection::array. Refused: several
//     pieces, cell data, vectors, 64-bit integers, LZMA, oblique directions (vti_read.cpp).
//   DICOM (through GDCM): a directory of one series' slices, or one (multi-frame) file with "DICM" at
//     byte 128; uint8/int8/uint16/int16, MONOCHROME1/2, Rescale Slope/Intercept applied, raw and
//     every compressed transfer syntax GDCM decodes. Slices ordered by ImagePositionPatient along the
//     slice normal, spacing from the positions; placed in patient LPS mm as written (docs/cli.md,
//     "DICOM inputs", also for how that relates to NRRD `space`). Axis-aligned orientations only.
//     Decoded once into a scratch buffer in the stored type (as compressed data below).
//
// Storage (docs/volumes.md, "Volumes larger than memory"): voxels keep their file's type.
//   - Uncompressed binary data in a file (raw NRRD attached or detached, MetaImage raw, .nii, .img,
//     .raw) is memory-mapped where it lies: loading costs one pass for the value range and no copy;
//     the pages are the kernel's page cache, not the process's memory.
//   - Compressed data in a file (gzip NRRD, .zraw, .nii.gz, .raw.gz) is inflated once into a scratch
//     buffer (ibvr/baker/scratch.h) of the payload's size in its own type: anonymous memory up to
//     ScratchOptions::memory_limit, an unlinked scratch file beyond it.
//   - Ascii data, and anything parsed from memory (parseVolumeFromMemory), is decoded into a float
//     MemoryVolume of at most VolumeLimits::max_voxels voxels.
//   A mapped file that is truncated while a bake reads it gives a Status from readBox (the SIGBUS is
//   caught), never a crash.
#pragma once

#include <ibvr/formats/status.h>
#include <ibvr/formats/view_box.h>

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace ibvr::baker {

using formats::Status;

enum class ScalarType { Int8, UInt8, Int16, UInt16, Int32, UInt32, Float32, Float64 };
// NRRD-style canonical names: "int8", "uint8", ..., "float", "double".
const char* scalarTypeName(ScalarType t);
size_t scalarTypeSize(ScalarType t);
// Accepts the canonical names and the NRRD aliases ("uchar", "unsigned short", "int16_t", "float32",
// "float64", ...), case-insensitively. False for anything else.
bool parseScalarTypeName(const std::string& name, ScalarType* out);

// Where a volume's voxels are (see "Storage" above).
enum class VolumeStorage {
    Memory,         // float, in the process's memory
    Mapped,         // the file itself, memory-mapped
    DecodedMemory,  // a compressed payload decoded into anonymous memory
    DecodedFile,    // a compressed payload decoded into an unlinked scratch file
};
const char* volumeStorageName(VolumeStorage s);

struct VolumeInfo {
    std::array<int64_t, 3> dims{0, 0, 0};
    std::array<double, 3> spacing{1, 1, 1};
    std::array<double, 3> origin{0, 0, 0};
    ScalarType source_type = ScalarType::UInt8;
    double value_min = 0, value_max = 0;  // over all voxels
    std::string source;                   // file path or generator name
    VolumeStorage storage = VolumeStorage::Memory;

    std::array<double, 3> boxMin() const { return origin; }
    std::array<double, 3> boxMax() const {
        return {origin[0] + double(dims[0] - 1) * spacing[0], origin[1] + double(dims[1] - 1) * spacing[1],
                origin[2] + double(dims[2] - 1) * spacing[2]};
    }
    uint64_t voxelCount() const { return uint64_t(dims[0]) * uint64_t(dims[1]) * uint64_t(dims[2]); }
    // The box as view sets frame it (formats/view_set.h).
    formats::ViewBox viewBox() const {
        formats::ViewBox b;
        const auto lo = boxMin(), hi = boxMax();
        for (int a = 0; a < 3; ++a) {
            b.lo[a] = lo[size_t(a)];
            b.hi[a] = hi[size_t(a)];
        }
        return b;
    }
};

// Read-only voxel access. Implementations must be safe to call from several threads at once.
class Volume {
public:
    virtual ~Volume() = default;
    virtual const VolumeInfo& info() const = 0;
    // Copies voxels [x0, x0+nx) x [y0, y0+ny) x [z0, z0+nz) as float (x fastest) into dst.
    // The box must lie inside the grid (std::out_of_range otherwise). An error reading the storage
    // (a mapped file truncated under the reader) is the returned Status; dst is then unspecified.
    virtual Status readBox(int64_t x0, int64_t y0, int64_t z0, int64_t nx, int64_t ny, int64_t nz,
                           float* dst) const = 0;
};

// A volume held in memory as float.
class MemoryVolume final : public Volume {
public:
    MemoryVolume(VolumeInfo info, std::vector<float> voxels);
    const VolumeInfo& info() const override { return m_info; }
    Status readBox(int64_t x0, int64_t y0, int64_t z0, int64_t nx, int64_t ny, int64_t nz, float* dst) const override;
    const std::vector<float>& voxels() const { return m_voxels; }

private:
    VolumeInfo m_info;
    std::vector<float> m_voxels;
};

// What a reader accepts. A mapped volume is bounded by its file; a decoded (compressed) one by
// max_payload_bytes and by the scratch space (a full disk is an error, ibvr/baker/scratch.h).
struct VolumeLimits {
    int64_t max_dim = 1 << 15;                       // samples per axis
    uint64_t max_payload_bytes = uint64_t(1) << 42;  // 4 TiB: voxels * type size
    uint64_t max_voxels = 1ull << 31;                // only for volumes decoded into memory as float
    uint64_t max_header_bytes = 1 << 20;             // NRRD/MetaImage header text; NIfTI vox_offset
    // Detached headers (NRRD `data file`, MetaImage ElementDataFile) may only name a file in the
    // header's own directory (a plain name or "./name"); with this set, any relative or absolute
    // path is followed.
    bool allow_remote_data_files = false;
};

// Raw-file hints (flags or NAME_XxYxZ_TYPE.raw naming).
struct RawHints {
    std::array<int64_t, 3> dims{0, 0, 0};
    std::array<double, 3> spacing{1, 1, 1};
    ScalarType type = ScalarType::UInt8;
    bool big_endian = false;
    bool have_dims = false, have_type = false;
};

enum class VolumeFormat { Auto, Nrrd, MetaImage, Nifti, Raw, Vti };

// Which data of an input that holds several to read (the CLI's --array and --level). A selection
// that the input's format has no use for is refused, so a misspelt intent is not silently ignored.
struct VolumeSelection {
    std::string array;  // a named data array (VTK .vti point data); "" = the input's active scalars
    int level = 0;      // a resolution level (OME-Zarr multiscales); 0 = full resolution
    bool isDefault() const { return array.empty() && level == 0; }
};

// Loads any supported volume by extension/magic: .nrrd/.nhdr, .mhd/.mha, .nii/.nii.gz, .hdr, .vti, .raw,
// a DICOM file ("DICM" at byte 128), an OME-Zarr directory (`select.level` picks its resolution level,
// `select.array` a .vti array) or any other directory (a DICOM series).
// With `raw` given (dims and type set), the file is read as raw voxels whatever its name.
Status loadVolume(const std::string& path, std::unique_ptr<Volume>* out, const VolumeLimits& limits = {},
                  const RawHints* raw = nullptr, const VolumeSelection& select = {});

// Parses a volume held entirely in memory: an attached-header NRRD, a MetaImage with
// ElementDataFile = LOCAL, a single-file NIfTI-1 (optionally gzip-compressed) or a .vti. Headers that name
// a separate data file are refused (no file system access). `name` appears in messages. With
// VolumeFormat::Auto the format is chosen by magic bytes. This is the fuzzing entry point.
Status parseVolumeFromMemory(const void* data, size_t size, const std::string& name, VolumeFormat format,
                             std::unique_ptr<Volume>* out, const VolumeLimits& limits = {});

// Fills dims and type from a name like "foo_256x256x128_uint8.raw" (the open-scivis convention;
// the type token accepts the scalar type names above). Error when the name does not follow it.
Status rawHintsFromFileName(const std::string& path, RawHints* out);

}  // namespace ibvr::baker
