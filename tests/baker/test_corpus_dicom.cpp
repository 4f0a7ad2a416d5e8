// tests/baker/test_corpus_dicom.cpp: replays the DICOM fuzz seed corpus (tests/corpus/dicom) through the
// fuzz target's entry point (fuzz/fuzz_dicom.cpp: one file from memory). Seeds named ok_* must read,
// bad_* must be refused with one line naming the seed; every other file (reproducers the fuzzer
// found) only has to come back without crashing.
#include <ibvr/baker/volume.h>

#include "test_util.h"
#include "volume/dicom_read.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

namespace {

namespace fs = std::filesystem;
using namespace ibvr::baker;

TEST(DicomCorpus, Replays) {
    const fs::path dir = fs::path(IBVR_TEST_SOURCE_DIR) / "corpus" / "dicom";
    std::vector<fs::path> files;
    for (auto& e : fs::directory_iterator(dir))
        if (e.is_regular_file() && e.path().extension() != ".py" && e.path().extension() != ".md")
            files.push_back(e.path());
    std::sort(files.begin(), files.end());
    ASSERT_FALSE(files.empty());
    VolumeLimits limits;  // the fuzz target's
    limits.max_voxels = 1u << 22;
    limits.max_dim = 4096;
    limits.max_header_bytes = 1u << 16;
    // Why each hand-made bad seed is refused (make_seeds.py).
    const std::map<std::string, std::string> why = {
        {"bad_frame_count.dcm", "PerFrameFunctionalGroupsSequence: 3 items for 4 frames"},
        {"bad_gap.dcm", "ImagePositionPatient: missing slice(s)"},
        {"bad_no_position.dcm", "frame 1: ImagePositionPatient: missing"},
        {"bad_oblique.dcm", "ImageOrientationPatient: (0.8,0.6,0,-0.6,0.8,0) is oblique"},
        {"bad_single_frame.dcm", "series: one slice"},
        {"bad_truncated.dcm", "PixelData: truncated"},
        // GDCM's JPEG-LS codec asserts (aborts) on it: the decoding process dies, the read fails.
        {"bad_fuzz_gdcm_jpegls_assert.dcm", "PixelData: GDCM died reading it (signal 6)"},
        // bad_fuzz_gdcm_big_endian_retry.dcm: GDCM re-reads it as big endian and asks for a 3 GB
        // value. The capped reading process cannot have it ("header: GDCM ran out of memory");
        // under AddressSanitizer, which caps nothing, GDCM gets it and the file is then refused
        // for what it holds (one slice). Either way a one-line refusal naming the seed.
    };
    int ok = 0, bad = 0;
    for (const fs::path& p : files) {
        const std::string name = p.filename().string();
        const std::string bytes = ibvr::test::readFileBytes(p.string());
        std::unique_ptr<Volume> v;
        const Status s =
            detail::readDicomMemory(reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size(), name, limits, &v);
        if (name.rfind("ok_", 0) == 0) {
            EXPECT_TRUE(s.ok()) << name << ": " << s.message;
        }
        if (name.rfind("bad_", 0) == 0) {
            EXPECT_FALSE(s.ok()) << name;
            EXPECT_EQ(s.message.rfind(name, 0), 0u) << s.message;
            EXPECT_EQ(s.message.find('\n'), std::string::npos) << s.message;
            if (why.count(name)) {
                EXPECT_NE(s.message.find(why.at(name)), std::string::npos) << s.message;
            }
        }
        if (s.ok()) {
            ++ok;
            EXPECT_EQ(v->info().dims, (std::array<int64_t, 3>{5, 4, 3})) << name;
            EXPECT_LE(v->info().value_min, v->info().value_max);
        } else {
            ++bad;
            EXPECT_FALSE(v);
        }
    }
    EXPECT_EQ(ok, 3);
    EXPECT_GT(bad, 0);
}

}  // namespace
