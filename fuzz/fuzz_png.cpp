// fuzz/fuzz_png.cpp: libFuzzer target; the body is ibvr::formats::fuzz::fuzzPng
// (ibvr/formats/testing/fuzz_entry.h), which tests/formats/test_corpus_replay.cpp also runs over the seed
// corpus in tests/corpus/png/. Run: fuzz_png tests/corpus/png -max_total_time=60
#include <ibvr/formats/testing/fuzz_entry.h>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    ibvr::formats::fuzz::fuzzPng(data, size);
    return 0;
}
