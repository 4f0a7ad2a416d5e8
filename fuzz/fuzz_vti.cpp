// fuzz/fuzz_vti.cpp: libFuzzer target for the VTK XML image data reader (baker/src/volume/vti_read.cpp:
// expat, ascii; vti_decode.cpp: base64 runs, VTK's block headers, zlib and lz4 blocks) through
// parseVolumeFromMemory with VolumeFormat::Vti (fuzz_volume.h holds the entry and the checks; every
// message must also be one line). Seeds: tests/corpus/vti (written by tests/volumes/write_vti.py
// --corpus with VTK's own writer).
//   fuzz_vti -max_total_time=60 tests/corpus/vti
#include "fuzz_volume.h"

#include <cstddef>
#include <cstdint>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    return ibvr::fuzz::fuzzVolumeFromMemory(data, size, ibvr::baker::VolumeFormat::Vti, true);
}
