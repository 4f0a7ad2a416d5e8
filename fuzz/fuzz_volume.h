// fuzz/fuzz_volume.h: the entry point the volume-reader targets share (fuzz_volume_header.cpp,
// fuzz_vti.cpp): one input parsed through parseVolumeFromMemory, the entry the corpus replay test
// uses (tests/baker/test_corpus_volume.cpp), and the reader's contract checked on the result. A
// broken contract aborts, which libFuzzer reports as a crash.
// The limits are tighter than the defaults so each input decodes in microseconds; the caps are the
// same code paths either way.
#pragma once

#include <ibvr/baker/volume.h>

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <memory>
#include <string>

namespace ibvr::fuzz {

// Parses `data` as `format` and checks: a volume exactly when the parse succeeds, within the voxel
// limit, its range ordered and holding the far corner's value; otherwise a message naming the input
// ("fuzz"), on one line too when `one_line_messages` (the newer readers promise that; the older
// targets never asked it of theirs).
inline int fuzzVolumeFromMemory(const uint8_t* data, size_t size, ibvr::baker::VolumeFormat format,
                                bool one_line_messages) {
    ibvr::baker::VolumeLimits limits;
    limits.max_voxels = 1u << 22;
    limits.max_header_bytes = 1u << 16;
    std::unique_ptr<ibvr::baker::Volume> volume;
    ibvr::formats::Status s = ibvr::baker::parseVolumeFromMemory(data, size, "fuzz", format, &volume, limits);
    if (s.ok() != bool(volume)) std::abort();  // a volume exactly when the parse succeeds
    if (s.ok()) {
        const ibvr::baker::VolumeInfo& info = volume->info();
        if (info.voxelCount() > limits.max_voxels || !(info.value_min <= info.value_max)) std::abort();
        float corner = 0;
        (void)volume->readBox(info.dims[0] - 1, info.dims[1] - 1, info.dims[2] - 1, 1, 1, 1, &corner);
        if (corner < info.value_min || corner > info.value_max) std::abort();
    } else if (s.message.rfind("fuzz", 0) != 0 || (one_line_messages && s.message.find('\n') != std::string::npos)) {
        std::abort();  // every message names the input (and is one line, where asked)
    }
    return 0;
}

}  // namespace ibvr::fuzz
