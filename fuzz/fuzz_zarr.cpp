// fuzz/fuzz_zarr.cpp: libFuzzer target for the OME-Zarr reader's byte-level parts (zarr_read.h): the
// NGFF 0.4 .zattrs, the Zarr v2 .zarray and the decoding of one chunk (raw, zlib, gzip, zstd, blosc),
// through parseZarrFromMemory, the entry the corpus replay uses (tests/baker/test_volume_zarr.cpp,
// ZarrCorpus). An input is .zattrs, NUL, .zarray, NUL, chunk bytes. Seeds: tests/corpus/zarr.
//   fuzz_zarr -max_total_time=30 tests/corpus/zarr
// The limits are tighter than the defaults so a chunk decodes in microseconds.
#include "volume/zarr_read.h"

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <vector>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    ibvr::baker::VolumeLimits limits;
    limits.max_voxels = 1u << 20;
    limits.max_header_bytes = 1u << 16;
    ibvr::baker::detail::ZarrArray array;
    std::vector<uint8_t> chunk;
    const ibvr::formats::Status s =
        ibvr::baker::detail::parseZarrFromMemory(data, size, "fuzz", limits, &array, &chunk);
    if (s.ok()) {
        // The chunk holds exactly its decoded size, within the caps.
        if (chunk.size() != array.chunk_bytes || array.chunk_bytes > ibvr::baker::detail::kZarrMaxChunkBytes)
            std::abort();
        if (array.fill.size() != ibvr::baker::scalarTypeSize(array.type)) std::abort();
    } else if (s.message.rfind("fuzz", 0) != 0 || s.message.find('\n') != std::string::npos) {
        std::abort();  // every message is one line naming the input
    }
    return 0;
}
