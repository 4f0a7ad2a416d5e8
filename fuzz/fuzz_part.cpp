// fuzz/fuzz_part.cpp: libFuzzer target for the part files of a sharded bake (baker/part.h): the part
// reader and, for a part that reads, the merge of it alone (every check mergeParts makes of untrusted
// sections, the layout and the read-back of the merged bytes). Each input is tried as given and with
// its trailing checksum recomputed, so mutations get past the checksum into the structure behind it.
// Seed corpus: tests/corpus/part (replayed by tests/baker/test_part.cpp). The section cap is
// tightened, as the other targets do, so that inputs cannot make the fuzzer spend its time on
// legitimate large allocations.
//   scripts/fuzz.sh --per-target 60 --targets part
#include <ibvr/baker/part.h>
#include <ibvr/formats/file_read.h>

#include <cstddef>
#include <cstdint>
#include <vector>

namespace {

void tryPart(const uint8_t* data, size_t size) {
    ibvr::baker::BakePart part;
    if (!ibvr::baker::decodePart(data, size, "fuzz", &part).ok()) return;
    ibvr::formats::AssetLimits limits;
    limits.max_section_bytes = 64u << 20;
    limits.max_file_bytes = 256u << 20;
    std::vector<uint8_t> asset;
    (void)ibvr::baker::mergeParts({part}, {"fuzz"}, &asset, limits);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    tryPart(data, size);
    if (size >= 8) {
        std::vector<uint8_t> fixed(data, data + size);
        const uint64_t sum = ibvr::formats::checksumXxh64(fixed.data(), size - 8);
        for (int i = 0; i < 8; ++i) fixed[size - 8 + size_t(i)] = uint8_t(sum >> (8 * i));
        tryPart(fixed.data(), fixed.size());
    }
    return 0;
}
