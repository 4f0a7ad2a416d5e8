// fuzz/fuzz_dicom.cpp: libFuzzer target for the DICOM reader (baker/src/volume/dicom_read.cpp) on one
// file held in memory: GDCM's header reader, the per-frame records (functional groups), the series
// geometry and validation (planDicomSeries) and GDCM's pixel decoders (raw, RLE, JPEG, JPEG-LS,
// JPEG 2000), the same entry the corpus replay uses (tests/baker/test_corpus_dicom.cpp).
// Seeds: tests/corpus/dicom (multi-frame files).
//   fuzz_dicom -max_total_time=60 tests/corpus/dicom
// The limits are tighter than the defaults so each input decodes in microseconds.
#include "volume/dicom_read.h"

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <memory>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    ibvr::baker::VolumeLimits limits;
    limits.max_voxels = 1u << 22;
    limits.max_dim = 4096;
    limits.max_header_bytes = 1u << 16;
    std::unique_ptr<ibvr::baker::Volume> volume;
    ibvr::formats::Status s = ibvr::baker::detail::readDicomMemory(data, size, "fuzz", limits, &volume);
    if (s.ok() != bool(volume)) std::abort();  // a volume exactly when the read succeeds
    if (s.ok()) {
        const ibvr::baker::VolumeInfo& info = volume->info();
        if (info.voxelCount() > limits.max_voxels || !(info.value_min <= info.value_max)) std::abort();
        float corner = 0;
        if (!volume->readBox(info.dims[0] - 1, info.dims[1] - 1, info.dims[2] - 1, 1, 1, 1, &corner).ok()) std::abort();
        if (corner < info.value_min || corner > info.value_max) std::abort();
    } else if (s.message.rfind("fuzz", 0) != 0 || s.message.find('\n') != std::string::npos) {
        std::abort();  // every message is one line naming the input
    }
    return 0;
}
