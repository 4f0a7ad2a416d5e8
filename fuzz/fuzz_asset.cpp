// fuzz/fuzz_asset.cpp: libFuzzer target; the body is ibvr::formats::fuzz::fuzzAsset
// (ibvr/formats/testing/fuzz_entry.h), which tests/formats/test_corpus_replay.cpp also runs over the seed
// corpus in tests/corpus/asset/. Run: fuzz_asset tests/corpus/asset -max_total_time=60
#include <ibvr/formats/testing/fuzz_entry.h>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    ibvr::formats::fuzz::fuzzAsset(data, size);
    return 0;
}
