// baker/src/volume/grid_volume.h: a volume whose voxels stay in their file's type and layout, read
// where they lie: a memory-mapped file (uncompressed data) or a scratch buffer holding a compressed
// payload's decoded bytes (ibvr/baker/scratch.h). readBox converts to float on the fly, folding
// the byte order, the axis flips and permutations of the header (as strides) and NIfTI's
// scl_slope/scl_inter in; nothing of the grid is ever copied whole.
//
// A mapped file can shrink under the mapping (another process truncates it): touching a page past
// its new end raises SIGBUS. readBox guards every read of a file mapping: a SIGBUS inside it returns
// a Status naming the file instead of killing the process (a thread-local jump buffer and a
// process-wide handler that passes any other SIGBUS on to the previous handler).
#pragma once

#include "volume_io.h"

#include <ibvr/baker/scratch.h>

#include <memory>

namespace ibvr::baker::detail {

// Read-only mapping of a whole file.
class FileMapping {
public:
    ~FileMapping();
    static Status open(const std::string& path, const std::string& field, std::shared_ptr<FileMapping>* out);
    const uint8_t* data() const { return m_data; }
    uint64_t size() const { return m_size; }
    const std::string& path() const { return m_path; }

private:
    FileMapping() = default;
    uint8_t* m_data = nullptr;
    uint64_t m_size = 0;
    std::string m_path;
};

struct GridLayout {
    ScalarType type = ScalarType::UInt8;
    bool swap = false;                 // bytes in the other order than the host's
    std::array<int64_t, 3> stride{};   // elements between neighbours along placed axis x, y, z (signed)
    int64_t first = 0;                 // element index of placed voxel (0, 0, 0)
    double scale = 1.0, offset = 0.0;  // value = scale * stored + offset
};

// The strides that place a payload of `layout` (file order, axis 0 fastest) in the x-fastest grid.
GridLayout gridLayoutFor(const PayloadLayout& layout, bool host_big_endian);

class GridVolume final : public Volume {
public:
    // Over a mapped file, voxel data at byte `offset`.
    GridVolume(VolumeInfo info, std::shared_ptr<FileMapping> file, uint64_t offset, const GridLayout& layout);
    // Over a scratch buffer holding the payload's bytes as the file stores them.
    GridVolume(VolumeInfo info, ScratchBuffer buffer, const GridLayout& layout);

    const VolumeInfo& info() const override { return m_info; }
    Status readBox(int64_t x0, int64_t y0, int64_t z0, int64_t nx, int64_t ny, int64_t nz, float* dst) const override;
    // Scans every voxel once (`threads` workers) for value_min/value_max; refuses a non-finite value
    // with its position. `name`/`field` appear in messages.
    Status scanRange(unsigned threads, const std::string& name, const std::string& field);
    bool mapped() const { return m_file != nullptr; }

private:
    Status readRows(int64_t x0, int64_t y0, int64_t z0, int64_t nx, int64_t ny, int64_t nz, float* dst) const;
    VolumeInfo m_info;
    std::shared_ptr<FileMapping> m_file;
    ScratchBuffer m_buffer;
    const uint8_t* m_base = nullptr;  // byte of element index 0
    GridLayout m_layout;
};

}  // namespace ibvr::baker::detail
