// tests/cli/test_cli_vti.cpp: `ibvr-bake truth` of a shared NRRD and of the .vti files VTK's own writer
// makes from it (tests/volumes/write_vti.py) write byte-identical PNGs: the same volume read through
// the format renders the same bytes. Also --array through the CLI and a one-line refusal.
#include "cli_test_util.h"
#include "test_util.h"

#include <gtest/gtest.h>

#include <sys/wait.h>
#include <cstdlib>
#include <fstream>
#include <string>

namespace {

using namespace ibvr;

using Result = test::BakeResult;
using test::bake;

TEST(CliVti, TruthOfTheVtiAndOfTheNrrdAreTheSameBytes) {
    const char* data = std::getenv("IBVR_DATA");
    if (!data || !*data) GTEST_SKIP() << "IBVR_DATA not set";
    const std::string nrrd = std::string(data) + "/volumes/ct_head_headsq_64x64x93_int16.nrrd";
    ASSERT_TRUE(std::ifstream(nrrd).good()) << nrrd << " is missing from IBVR_DATA";
    const std::string dir = test::makeTempDir("cli_vti");
    const std::string script = "/usr/bin/python3 " + std::string(IBVR_TEST_SOURCE_DIR) + "/volumes/write_vti.py " +
                               nrrd + " " + dir + " >" + dir + "/log.txt 2>&1";
    const int rc = std::system(script.c_str());
    ASSERT_TRUE(WIFEXITED(rc) && WEXITSTATUS(rc) == 0) << test::readFileBytes(dir + "/log.txt");

    const std::string camera = " --tf ct-bone --eye 0,-600,200 --at 0,0,0 --up 0,0,1 --fov 30 --size 48x40 --threads 2";
    Result r = bake("truth " + nrrd + camera + " -o " + dir + "/nrrd.png", dir);
    ASSERT_EQ(r.code, 0) << r.err;
    const std::string want = test::readFileBytes(dir + "/nrrd.png");
    ASSERT_GT(want.size(), 100u);
    for (const char* mode :
         {"ascii", "binary", "binary_lz4_blocks", "appended_raw", "appended_raw_zlib", "appended_base64_lz4",
          "header64_binary_zlib", "bigendian_appended_raw_zlib", "two_arrays"}) {
        SCOPED_TRACE(mode);
        const std::string out = dir + "/" + mode + ".png";
        r = bake("truth " + dir + "/" + mode + ".vti" + camera + " -o " + out, dir);
        ASSERT_EQ(r.code, 0) << r.err;
        EXPECT_TRUE(test::readFileBytes(out) == want) << out << " differs from the NRRD's image";
    }
    // --array chooses among several point arrays.
    r = bake("truth " + dir + "/two_arrays_no_scalars.vti --array density" + camera + " -o " + dir + "/chosen.png",
             dir);
    ASSERT_EQ(r.code, 0) << r.err;
    EXPECT_TRUE(test::readFileBytes(dir + "/chosen.png") == want);
    // Without it: one line naming the file, the field and the arrays; nothing written.
    const std::string refused = dir + "/refused.png";
    r = bake("truth " + dir + "/two_arrays_no_scalars.vti" + camera + " -o " + refused, dir);
    EXPECT_NE(r.code, 0);
    EXPECT_NE(r.err.find(dir + "/two_arrays_no_scalars.vti: PointData: 2 arrays"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("--array"), std::string::npos) << r.err;
    EXPECT_FALSE(std::ifstream(refused).good());
}

}  // namespace
