// tests/formats/test_cli_verify.cpp: `ibvr-bake verify` and `inspect --json` as the contract states
// them (exit codes, one line on stderr, the cameras list). Skipped when ibvr-bake is not built
// (IBVR_BUILD_BAKER=OFF); the library behaviour behind them is covered in test_asset.cpp.
#include "test_util.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <sys/wait.h>
#include <algorithm>
#include <cstdlib>
#include <filesystem>

namespace {

struct ToolRun {
    int code;
    std::string out, err;
};

ToolRun runTool(const std::string& args, const std::string& dir) {
    const std::string out = dir + "/stdout", err = dir + "/stderr";
    // Built with append(): g++ 12's -Wrestrict misfires on long operator+ chains at -O3.
    std::string cmd = "'";
    cmd.append(ibvr::test::toolPath("ibvr-bake")).append("' ").append(args);
    cmd.append(" >'").append(out).append("' 2>'").append(err).append("'");
    const int status = std::system(cmd.c_str());
    return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, ibvr::test::readFileBytes(out),
            ibvr::test::readFileBytes(err)};
}

bool haveTool() { return std::filesystem::exists(ibvr::test::toolPath("ibvr-bake")); }

const std::string kGolden = std::string(IBVR_SOURCE_DIR) + "/formats/golden/tiny.olf";

}  // namespace

TEST(CliVerify, IntactDamagedTruncatedAndExtended) {
    if (!haveTool()) GTEST_SKIP() << "ibvr-bake not built";
    const std::string dir = ibvr::test::makeTempDir("cli_verify");
    ToolRun r = runTool("verify '" + kGolden + "'", dir);
    EXPECT_EQ(r.code, 0) << r.err;
    EXPECT_NE(r.out.find("OK"), std::string::npos);
    const std::string bytes = ibvr::test::readFileBytes(kGolden);
    struct Case {
        const char* name;
        std::string content;
        const char* expect;
    };
    std::string extended = bytes;
    extended.push_back('\0');
    std::string flipped = bytes;
    flipped[bytes.size() / 2] = char(flipped[bytes.size() / 2] ^ 0x10);
    const Case cases[] = {
        {"flipped.olf", flipped, "section '"},
        {"truncated.olf", bytes.substr(0, bytes.size() - 1), "truncated"},
        {"extended.olf", extended, "trailing bytes"},
        {"empty.olf", std::string(), "header"},
    };
    for (const Case& c : cases) {
        const std::string path = dir + "/" + c.name;
        ibvr::test::writeFileBytes(path, c.content);
        r = runTool("verify '" + path + "'", dir);
        EXPECT_EQ(r.code, 1) << c.name;
        const std::string prefix = std::string("ibvr-bake: ").append(path).append(": ");
        EXPECT_EQ(r.err.rfind(prefix, 0), 0u) << r.err;
        EXPECT_NE(r.err.find(c.expect), std::string::npos) << r.err;
        EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << "one line: " << r.err;
    }
}

TEST(CliInspect, JsonListsMetadataCamerasAndSections) {
    if (!haveTool()) GTEST_SKIP() << "ibvr-bake not built";
    const std::string dir = ibvr::test::makeTempDir("cli_inspect");
    ToolRun r = runTool("inspect --json '" + kGolden + "'", dir);
    ASSERT_EQ(r.code, 0) << r.err;
    const nlohmann::json j = nlohmann::json::parse(r.out);
    EXPECT_EQ(j["metadata"]["generator"], "ibvr golden");
    ASSERT_EQ(j["cameras"].size(), 2u);
    EXPECT_EQ(j["cameras"][0]["fov_deg"], 30.0);
    EXPECT_EQ(j["cameras"][0]["width"], 8);
    EXPECT_EQ(j["cameras"][1]["ortho_height"], 2.5);
    EXPECT_EQ(j["cameras"][0]["eye"][1], -5.0);
    EXPECT_EQ(j["sections"].size(), 9u);
    r = runTool("inspect '" + kGolden + "'", dir);
    EXPECT_EQ(r.code, 0);
    EXPECT_NE(r.out.find("key views          2"), std::string::npos) << r.out;
}
