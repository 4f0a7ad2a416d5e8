// ibvr/baker/nrrd_write.h: writes a Volume as an attached-header NRRD (NRRD0004) that teem, VTK's
// peer script and ibvr's own reader place at the same world coordinates: `space: 3D-right-handed`,
// axis-aligned `space directions` from the spacing, `space origin` from the origin, node centring.
// Writes are atomic (temporary file beside the target, fsync, rename): a failure leaves the
// previous file or none.
#pragma once

#include <ibvr/baker/volume.h>

#include <string>

namespace ibvr::baker {

struct NrrdWriteOptions {
    bool gzip = true;  // encoding gzip (zlib level below) or raw
    int gzip_level = 6;
    ScalarType type = ScalarType::UInt8;
    bool use_source_type = true;  // write info().source_type instead of `type`
    bool big_endian = false;
    std::string comment;  // one "# ..." line (newlines are replaced by blanks)
};

// Encodes the volume (header + payload) in memory. Float voxels are converted to the chosen type by
// rounding to nearest and clamping to its range, so a volume read from a file of that type is
// written back bit-exactly.
Status encodeNrrd(const Volume& volume, const NrrdWriteOptions& options, std::string* out);
// encodeNrrd, then an atomic write to `path`. Errors name the path.
Status writeNrrd(const std::string& path, const Volume& volume, const NrrdWriteOptions& options = {});

// Atomic write of arbitrary bytes (temporary file in the same directory, fsync, rename).
Status writeFileAtomic(const std::string& path, const std::string& bytes);

}  // namespace ibvr::baker
