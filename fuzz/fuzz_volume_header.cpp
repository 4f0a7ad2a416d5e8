// fuzz/fuzz_volume_header.cpp: libFuzzer target for the volume readers (NRRD, MetaImage, NIfTI-1,
// header and payload, raw/gzip/zlib/ascii) through parseVolumeFromMemory, the same entry the corpus
// replay test uses (tests/baker/test_corpus_volume.cpp). Seeds: tests/corpus/{nrrd,mhd,nifti}.
//   fuzz_volume_header -max_total_time=30 tests/corpus/nrrd tests/corpus/mhd tests/corpus/nifti
// The limits are tighter than the defaults so each input decodes in microseconds; the caps are the
// same code paths either way.
#include <ibvr/baker/volume.h>

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <memory>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    ibvr::baker::VolumeLimits limits;
    limits.max_voxels = 1u << 22;
    limits.max_header_bytes = 1u << 16;
    std::unique_ptr<ibvr::baker::Volume> volume;
    ibvr::formats::Status s =
        ibvr::baker::parseVolumeFromMemory(data, size, "fuzz", ibvr::baker::VolumeFormat::Auto, &volume, limits);
    if (s.ok() != bool(volume)) std::abort();  // a volume exactly when the parse succeeds
    if (s.ok()) {
        const ibvr::baker::VolumeInfo& info = volume->info();
        if (info.voxelCount() > limits.max_voxels || !(info.value_min <= info.value_max)) std::abort();
        float corner = 0;
        (void)volume->readBox(info.dims[0] - 1, info.dims[1] - 1, info.dims[2] - 1, 1, 1, 1, &corner);
        if (corner < info.value_min || corner > info.value_max) std::abort();
    } else if (s.message.rfind("fuzz", 0) != 0) {
        std::abort();  // every message names the input
    }
    return 0;
}
