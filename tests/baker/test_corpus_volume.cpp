// tests/baker/test_corpus_volume.cpp: replays the fuzz seed corpora (tests/corpus/{nrrd,mhd,nifti,vti,tf})
// through the same entry points as fuzz/fuzz_volume_header.cpp, fuzz/fuzz_vti.cpp and fuzz/fuzz_tf.cpp. Seeds named
// ok_* must parse, bad_* must be refused with a message naming the seed; every other file (crash
// reproducers the fuzzers found) only has to come back without crashing.
#include <ibvr/baker/transfer_function.h>
#include <ibvr/baker/volume.h>

#include "test_util.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <string>
#include <vector>

namespace {

namespace fs = std::filesystem;
using namespace ibvr::baker;

std::vector<fs::path> seeds(const std::string& corpus) {
    std::vector<fs::path> out;
    fs::path dir = fs::path(IBVR_TEST_SOURCE_DIR) / "corpus" / corpus;
    if (!fs::is_directory(dir)) return out;
    for (auto& e : fs::directory_iterator(dir))
        if (e.is_regular_file() && e.path().filename().string()[0] != '.' && e.path().extension() != ".md" &&
            e.path().extension() != ".py")
            out.push_back(e.path());
    std::sort(out.begin(), out.end());
    return out;
}

// The limits the fuzz target uses, so replay and fuzzing take the same paths.
VolumeLimits fuzzLimits() {
    VolumeLimits l;
    l.max_voxels = 1u << 22;
    l.max_header_bytes = 1u << 16;
    return l;
}

void expectOutcome(const fs::path& p, const Status& s) {
    const std::string name = p.filename().string();
    if (name.rfind("ok_", 0) == 0) {
        EXPECT_TRUE(s.ok()) << name << ": " << s.message;
    }
    if (name.rfind("bad_", 0) == 0) {
        EXPECT_FALSE(s.ok()) << name;
        EXPECT_NE(s.message.find(name), std::string::npos) << s.message;
    }
}

class VolumeCorpus : public ::testing::TestWithParam<std::string> {};

TEST_P(VolumeCorpus, Replays) {
    auto files = seeds(GetParam());
    ASSERT_FALSE(files.empty()) << "no seeds in tests/corpus/" << GetParam();
    int ok = 0, bad = 0;
    for (const fs::path& p : files) {
        const std::string bytes = ibvr::test::readFileBytes(p.string());
        std::unique_ptr<Volume> v;
        Status s = parseVolumeFromMemory(bytes.data(), bytes.size(), p.filename().string(), VolumeFormat::Auto, &v,
                                         fuzzLimits());
        expectOutcome(p, s);
        if (s.ok()) {
            ++ok;
            EXPECT_LE(v->info().voxelCount(), fuzzLimits().max_voxels);
            EXPECT_LE(v->info().value_min, v->info().value_max);
        } else {
            ++bad;
            EXPECT_FALSE(v);
        }
    }
    EXPECT_GT(ok, 0) << "the corpus should hold valid seeds";
    EXPECT_GT(bad, 0) << "the corpus should hold invalid seeds";
}

INSTANTIATE_TEST_SUITE_P(Formats, VolumeCorpus, ::testing::Values("nrrd", "mhd", "nifti", "vti"));

TEST(TfCorpus, Replays) {
    auto files = seeds("tf");
    ASSERT_FALSE(files.empty());
    for (const fs::path& p : files) {
        TransferFunction tf;
        Status s = parseTransferFunction(ibvr::test::readFileBytes(p.string()), p.filename().string(), &tf);
        expectOutcome(p, s);
        if (s.ok()) {
            float rgba[4];
            tf.evaluate(0.5, rgba);
            for (float c : rgba) EXPECT_TRUE(c >= 0 && c <= 1) << p;
            TransferFunction back;
            EXPECT_TRUE(parseTransferFunction(tf.toJson(), "json", &back).ok()) << p;
        }
    }
}

}  // namespace
