// tests/cli/test_cli_zarr.cpp: `ibvr-bake truth` reads an OME-Zarr image (tests/volumes/write_zarr.py)
// exactly as it reads the NRRD it was written from: the same PNG bytes for every compressor and
// layout, --level 1 renders, and a broken image is one line on stderr with nothing written.
#include "cli_test_util.h"
#include "zarr_test_util.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <string>

namespace {

namespace fs = std::filesystem;
using ibvr::test::kZarrCt;
using ibvr::test::kZarrMri;

const char* kCamera = "--eye 0,-600,150 --at 0,0,0 --up 0,0,1 --fov 40 --size 64x48";

int truth(const std::string& volume, const std::string& extra, const std::string& out, const std::string& err) {
    return ibvr::test::run(ibvr::test::toolPath("ibvr-bake") + " truth " + volume + " --tf ct-bone " + kCamera + " " +
                               extra + " -o " + out,
                           err);
}

TEST(CliZarr, TruthOfTheZarrIsByteIdenticalToTruthOfTheNrrd) {
    IBVR_REQUIRE_ZARR_IMAGES(z);
    const std::string dir = ibvr::test::makeTempDir("cli_zarr_truth");
    for (const char* stem : {kZarrCt, kZarrMri}) {
        const std::string ref = dir + "/" + stem + "_nrrd.png";
        ASSERT_EQ(truth(z.nrrd(stem), "", ref, dir + "/err.txt"), 0) << ibvr::test::readFileBytes(dir + "/err.txt");
        const std::string ref_bytes = ibvr::test::readFileBytes(ref);
        ASSERT_FALSE(ref_bytes.empty());
        for (const char* variant : {"zlib", "gzip", "zstd", "raw", "blosc_lz4", "blosc_zstd", "nested", "msxform", "be",
                                    "tczyx", "levels", "sparse"}) {
            const std::string out = dir + "/" + stem + "_" + variant + ".png";
            ASSERT_EQ(truth(z.zarr(stem, variant), "", out, dir + "/err.txt"), 0)
                << variant << ": " << ibvr::test::readFileBytes(dir + "/err.txt");
            EXPECT_TRUE(ibvr::test::readFileBytes(out) == ref_bytes) << stem << " " << variant << ": PNGs differ";
        }
    }
}

TEST(CliZarr, LevelOneRendersAndABadLevelIsOneLine) {
    IBVR_REQUIRE_ZARR_IMAGES(z);
    const std::string dir = ibvr::test::makeTempDir("cli_zarr_level");
    const std::string image = z.zarr(kZarrCt, "levels");
    ASSERT_EQ(truth(image, "--level 1", dir + "/l1.png", dir + "/err.txt"), 0)
        << ibvr::test::readFileBytes(dir + "/err.txt");
    EXPECT_FALSE(ibvr::test::readFileBytes(dir + "/l1.png").empty());
    for (const std::string& extra : {std::string("--level 2"), std::string("--array density")}) {
        EXPECT_EQ(truth(image, extra, dir + "/never.png", dir + "/err.txt"), 1) << extra;
        const std::string err = ibvr::test::readFileBytes(dir + "/err.txt");
        EXPECT_EQ(std::count(err.begin(), err.end(), '\n'), 1) << err;
        EXPECT_NE(err.find(image), std::string::npos) << err;
    }
    // A chunk lost its bytes: named, nothing written.
    const std::string broken = dir + "/broken.zarr";
    fs::copy(z.zarr(kZarrCt, "blosc_lz4"), broken, fs::copy_options::recursive);
    ibvr::test::writeFileBytes(broken + "/0/0.0.0", "not blosc");
    EXPECT_EQ(truth(broken, "", dir + "/never.png", dir + "/err.txt"), 1);
    const std::string err = ibvr::test::readFileBytes(dir + "/err.txt");
    EXPECT_EQ(std::count(err.begin(), err.end(), '\n'), 1) << err;
    EXPECT_NE(err.find(broken + "/0/0.0.0: blosc: "), std::string::npos) << err;
    EXPECT_FALSE(fs::exists(dir + "/never.png"));
}

}  // namespace
