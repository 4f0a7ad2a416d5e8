// tests/cli/test_cli_cinema.cpp: `ibvr-bake cinema ASSET.olf -o DIR.cdb` through the built tool: the
// database passes the Spec D rules of cinemascience's reference validator (tests/cinema/
// check_spec_d.py, Debian's Python), a second run replaces it, and bad input is one line with
// nothing written.
#include "cli_test_util.h"
#include "test_util.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <string>

namespace {

namespace fs = std::filesystem;
using namespace ibvr;

TEST(CliCinema, DatabasePassesSpecDAndIsReplacedWhole) {
    const test::Inputs in = test::makeInputs("cli_cinema");
    const std::string asset = in.dir + "/a.olf", db = in.dir + "/views.cdb", err = in.dir + "/err.txt";
    ASSERT_EQ(test::run(test::toolPath("ibvr-bake") + " bake " + in.volume + " --tf " + in.tf +
                            " --views rings:2:60 --size 24x24 --slices 3 --faces 400 -o " + asset,
                        err),
              0)
        << test::readFileBytes(err);
    for (int round = 0; round < 2; ++round) {
        ASSERT_EQ(test::run(test::toolPath("ibvr-bake") + " cinema " + asset + " -o " + db, err), 0)
            << test::readFileBytes(err);
        EXPECT_NE(test::readFileBytes(err).find("cinema: "), std::string::npos);
        const std::string check = "/usr/bin/python3 " + std::string(IBVR_TEST_SOURCE_DIR) + "/cinema/check_spec_d.py " +
                                  db + " > " + in.dir + "/check.txt 2>&1";
        EXPECT_EQ(test::run(check), 0) << test::readFileBytes(in.dir + "/check.txt");
    }
    size_t images = 0;
    for (const auto& e : fs::directory_iterator(db + "/image")) images += e.path().extension() == ".png";
    const std::string csv = test::readFileBytes(db + "/data.csv");
    EXPECT_EQ(images, size_t(std::count(csv.begin(), csv.end(), '\n')) - 1);
    EXPECT_GT(images, 4u);
}

TEST(CliCinema, BadInputIsOneLineAndWritesNothing) {
    const test::Inputs in = test::makeInputs("cli_cinema_bad");
    const std::string err = in.dir + "/err.txt";
    test::writeFileBytes(in.dir + "/junk.olf", "not an asset at all");
    fs::create_directories(in.dir + "/taken");
    for (const std::string& args : {in.dir + "/missing.olf -o " + in.dir + "/x.cdb",
                                    in.dir + "/junk.olf -o " + in.dir + "/x.cdb", in.dir + "/junk.olf"}) {
        EXPECT_NE(test::run(test::toolPath("ibvr-bake") + " cinema " + args, err), 0) << args;
        const std::string e = test::readFileBytes(err);
        EXPECT_EQ(std::count(e.begin(), e.end(), '\n'), 1) << e;
    }
    EXPECT_FALSE(fs::exists(in.dir + "/x.cdb"));
}

}  // namespace
