// fuzz/fuzz_views_json.cpp: libFuzzer target; the body is ibvr::formats::fuzz::fuzzViewsJson
// (ibvr/formats/testing/fuzz_entry.h), which tests/formats/test_corpus_replay.cpp also runs over the seed
// corpus in tests/corpus/views_json/. Run: fuzz_views_json tests/corpus/views_json -max_total_time=60
#include <ibvr/formats/testing/fuzz_entry.h>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    ibvr::formats::fuzz::fuzzViewsJson(data, size);
    return 0;
}
