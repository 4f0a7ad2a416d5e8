// fuzz/fuzz_progress_record.cpp: libFuzzer target; the body is ibvr::formats::fuzz::fuzzProgressRecord
// (ibvr/formats/testing/fuzz_entry.h), which tests/formats/test_corpus_replay.cpp also runs over the seed
// corpus in tests/corpus/progress/. Run: scripts/fuzz.sh --per-target 60 --targets progress_record
#include <ibvr/formats/testing/fuzz_entry.h>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    ibvr::formats::fuzz::fuzzProgressRecord(data, size);
    return 0;
}
