// fuzz/fuzz_vti.cpp: libFuzzer target for the VTK XML image data reader (baker/src/volume/vti_read.cpp:
// expat, ascii; vti_decode.cpp: base64 runs, VTK's block headers, zlib and lz4 blocks) through
// parseVolumeFromMemory with VolumeFormat::Vti, the entry the corpus replay test uses
// (tests/baker/test_corpus_volume.cpp).
// Seeds: tests/corpus/vti (written by tests/volumes/write_vti.py --corpus with VTK's own writer).
//   fuzz_vti -max_total_time=60 tests/corpus/vti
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
        ibvr::baker::parseVolumeFromMemory(data, size, "fuzz", ibvr::baker::VolumeFormat::Vti, &volume, limits);
    if (s.ok() != bool(volume)) std::abort();  // a volume exactly when the parse succeeds
    if (s.ok()) {
        const ibvr::baker::VolumeInfo& info = volume->info();
        if (info.voxelCount() > limits.max_voxels || !(info.value_min <= info.value_max)) std::abort();
        float corner = 0;
        (void)volume->readBox(info.dims[0] - 1, info.dims[1] - 1, info.dims[2] - 1, 1, 1, 1, &corner);
        if (corner < info.value_min || corner > info.value_max) std::abort();
    } else if (s.message.rfind("fuzz", 0) != 0 || s.message.find('\n') != std::string::npos) {
        std::abort();  // every message is one line naming the input
    }
    return 0;
}
