// fuzz/fuzz_part.cpp: libFuzzer target for the part files of a sharded bake (baker/part.h): the part
// reader and, for a part that reads, the merge of it alone (every check mergeParts makes of untrusted
// sections, the layout and the read-back of the merged bytes). Seed corpus: tests/corpus/part
// (replayed by tests/baker/test_part.cpp).
//   scripts/fuzz.sh --per-target 60 --targets part
#include <ibvr/baker/part.h>

#include <cstddef>
#include <cstdint>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    ibvr::baker::BakePart part;
    if (!ibvr::baker::decodePart(data, size, "fuzz", &part).ok()) return 0;
    std::vector<uint8_t> asset;
    (void)ibvr::baker::mergeParts({part}, {"fuzz"}, &asset);
    return 0;
}
