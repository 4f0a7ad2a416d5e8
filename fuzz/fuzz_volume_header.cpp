// fuzz/fuzz_volume_header.cpp: libFuzzer target for the volume readers (NRRD, MetaImage, NIfTI-1,
// header and payload, raw/gzip/zlib/ascii) through parseVolumeFromMemory with VolumeFormat::Auto
// (fuzz_volume.h holds the entry and the checks). Seeds: tests/corpus/{nrrd,mhd,nifti}.
//   fuzz_volume_header -max_total_time=30 tests/corpus/nrrd tests/corpus/mhd tests/corpus/nifti
#include "fuzz_volume.h"

#include <cstddef>
#include <cstdint>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    return ibvr::fuzz::fuzzVolumeFromMemory(data, size, ibvr::baker::VolumeFormat::Auto, false);
}
