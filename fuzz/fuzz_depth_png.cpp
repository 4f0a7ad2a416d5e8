// fuzz/fuzz_depth_png.cpp: libFuzzer target; the body is ibvr::formats::fuzz::fuzzDepthPng
// (ibvr/formats/testing/fuzz_entry.h), which tests/formats/test_corpus_replay.cpp also runs over the seed
// corpus in tests/corpus/depth_png/. Run: scripts/fuzz.sh --per-target 60 --targets depth_png
#include <ibvr/formats/testing/fuzz_entry.h>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    ibvr::formats::fuzz::fuzzDepthPng(data, size);
    return 0;
}
