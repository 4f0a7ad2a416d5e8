// fuzz/fuzz_asset_metadata.cpp: libFuzzer target; the body is ibvr::formats::fuzz::fuzzAssetMetadata
// (ibvr/formats/testing/fuzz_entry.h), which tests/formats/test_corpus_replay.cpp also runs over the seed
// corpus in tests/corpus/metadata/. Run: scripts/fuzz.sh --per-target 60 --targets asset_metadata
#include <ibvr/formats/testing/fuzz_entry.h>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    ibvr::formats::fuzz::fuzzAssetMetadata(data, size);
    return 0;
}
