// tests/cli/test_viewer_recut.cpp: re-cutting from the command line and in the viewer (issue 6:
// "when the asset was baked --editable, a clip plane can be placed in the viewer and the asset
// re-cut"). `ibvr-bake recut` gives the bytes of `bake --clip`, refuses a non-editable asset in one
// line, and `ibvr-view --clip P --screenshot` under Xvfb shows what ibvr-render shows for the
// asset `ibvr-bake recut --clip P` wrote (>= 40 dB).
#include "cli_test_util.h"
#include "test_util.h"

#include <ibvr/formats/rayslices.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <string>

namespace fs = std::filesystem;
using ibvr::test::toolPath;

namespace {

using ibvr::test::psnrRgb;
using ibvr::test::run;

const char* kBake = " --views sphere:24 --slices 4 --size 96x96 --faces 2000";
const char* kClip = " --clip=0.2,1,0.1,5";  // keeps the far half: the camera looks into the cut

// A small editable bake of the demo volume, shared by the tests.
struct Assets {
    std::string dir, volume, editable;
    bool ok = false;
};
const Assets& assets() {
    static Assets a = [] {
        Assets r;
        r.dir = ibvr::test::makeTempDir("viewer_recut");
        r.volume = r.dir + "/demo.nrrd";
        r.editable = r.dir + "/editable.olf";
        r.ok = run(toolPath("ibvr-bake") + " demo-volume --size 48 -o " + r.volume) == 0 &&
               run(toolPath("ibvr-bake") + " bake " + r.volume + kBake + " --editable -o " + r.editable) == 0;
        return r;
    }();
    return a;
}

// What the viewer tests run: the three tools and an X server for the window.
bool viewerToolsBuilt() {
    return fs::exists(toolPath("ibvr-view")) && fs::exists(toolPath("ibvr-render")) &&
           fs::exists(toolPath("ibvr-bake")) && run("command -v xvfb-run") == 0;
}

}  // namespace

TEST(RecutCli, RecutGivesTheBytesOfBakeClip) {
    if (!fs::exists(toolPath("ibvr-bake"))) GTEST_SKIP() << "ibvr-bake not built";
    const Assets& a = assets();
    ASSERT_TRUE(a.ok);
    const std::string dir = ibvr::test::makeTempDir("recut_cli");
    ASSERT_EQ(run(toolPath("ibvr-bake") + " bake " + a.volume + kBake + kClip + " --editable -o " + dir + "/be.olf"),
              0);
    ASSERT_EQ(run(toolPath("ibvr-bake") + " bake " + a.volume + kBake + kClip + " -o " + dir + "/b.olf"), 0);
    ASSERT_EQ(run(toolPath("ibvr-bake") + " recut " + a.editable + kClip + " -o " + dir + "/r.olf"), 0);
    ASSERT_EQ(run(toolPath("ibvr-bake") + " recut " + a.editable + kClip + " --strip-slices -o " + dir + "/rs.olf"), 0);
    ASSERT_EQ(run(toolPath("ibvr-bake") + " recut " + dir + "/r.olf -o " + dir + "/none.olf"), 0);
    const std::string be = ibvr::test::readFileBytes(dir + "/be.olf");
    ASSERT_FALSE(be.empty());
    EXPECT_TRUE(ibvr::test::readFileBytes(dir + "/r.olf") == be) << "recut --clip P != bake --editable --clip P";
    EXPECT_TRUE(ibvr::test::readFileBytes(dir + "/rs.olf") == ibvr::test::readFileBytes(dir + "/b.olf"))
        << "recut --strip-slices --clip P != bake --clip P";
    EXPECT_TRUE(ibvr::test::readFileBytes(dir + "/none.olf") == ibvr::test::readFileBytes(a.editable))
        << "recut without --clip != the unclipped editable bake";
    EXPECT_EQ(run(toolPath("ibvr-bake") + " verify " + dir + "/r.olf"), 0);
}

TEST(RecutCli, NonEditableAssetFailsWithOneLine) {
    if (!fs::exists(toolPath("ibvr-bake"))) GTEST_SKIP() << "ibvr-bake not built";
    const Assets& a = assets();
    ASSERT_TRUE(a.ok);
    const std::string dir = ibvr::test::makeTempDir("recut_cli_plain");
    ASSERT_EQ(run(toolPath("ibvr-bake") + " bake " + a.volume + kBake + " -o " + dir + "/plain.olf"), 0);
    const std::string err = dir + "/err.txt";
    EXPECT_EQ(run(toolPath("ibvr-bake") + " recut " + dir + "/plain.olf" + kClip + " -o " + dir + "/out.olf", err), 1);
    const std::string text = ibvr::test::readFileBytes(err);
    EXPECT_NE(text.find("plain.olf"), std::string::npos) << text;
    EXPECT_NE(text.find("not editable"), std::string::npos) << text;
    EXPECT_EQ(std::count(text.begin(), text.end(), '\n'), 1) << text;
    EXPECT_FALSE(fs::exists(dir + "/out.olf"));
    // The viewer refuses --clip on it the same way, before any window.
    EXPECT_EQ(run(toolPath("ibvr-view") + " " + dir + "/plain.olf" + kClip + " --screenshot " + dir + "/x.png", err),
              1);
    const std::string vtext = ibvr::test::readFileBytes(err);
    EXPECT_NE(vtext.find("--editable"), std::string::npos) << vtext;
    EXPECT_FALSE(fs::exists(dir + "/x.png"));
}

TEST(ViewerRecut, ScreenshotAfterClipMatchesRenderOfRecut) {
    if (!viewerToolsBuilt()) GTEST_SKIP() << "needs ibvr-view, ibvr-render, ibvr-bake and xvfb-run";
    const Assets& a = assets();
    ASSERT_TRUE(a.ok);
    const std::string dir = ibvr::test::makeTempDir("viewer_recut_shot");
    ASSERT_EQ(run(toolPath("ibvr-bake") + " recut " + a.editable + kClip + " -o " + dir + "/recut.olf"), 0);
    const std::string cam = " --eye 300,-600,250 --at 0,0,0 --up 0,0,1 --fov 30 --size 160x120";
    ASSERT_EQ(
        run(toolPath("ibvr-render") + " " + dir + "/recut.olf" + cam + " --over 0.2,0.3,0.4 -o " + dir + "/render.png"),
        0);
    ASSERT_EQ(run(toolPath("ibvr-render") + " " + a.editable + cam + " --over 0.2,0.3,0.4 -o " + dir + "/whole.png"),
              0);
    const std::string err = dir + "/view_err.txt";
    ASSERT_EQ(run("xvfb-run -a -s '-screen 0 640x480x24' " + toolPath("ibvr-view") + " " + a.editable + cam + kClip +
                      " --background 0.2,0.3,0.4 --screenshot " + dir + "/view.png",
                  err),
              0)
        << ibvr::test::readFileBytes(err);
    EXPECT_GE(psnrRgb(dir + "/render.png", dir + "/view.png"), 40.0);
    // The cut shows: the unclipped asset looks different from the same camera.
    EXPECT_LT(psnrRgb(dir + "/whole.png", dir + "/view.png"), 35.0);
    EXPECT_NE(ibvr::test::readFileBytes(err).find("re-cut:"), std::string::npos);
}

// The viewer's re-cut of an asset baked --depth-from-views refines the depth planes again, as
// `ibvr-bake recut` does: the same texels take a new depth, and the screenshot shows what
// ibvr-render shows for the CLI's re-cut.
TEST(ViewerRecut, DepthFromViewsIsRefinedAsTheCliRecutDoes) {
    if (!viewerToolsBuilt()) GTEST_SKIP() << "needs ibvr-view, ibvr-render, ibvr-bake and xvfb-run";
    const Assets& a = assets();
    ASSERT_TRUE(a.ok);
    const std::string dir = ibvr::test::makeTempDir("viewer_recut_dfv");
    const std::string editable = dir + "/dfv.olf";
    ASSERT_EQ(
        run(toolPath("ibvr-bake") + " bake " + a.volume + kBake + " --editable --depth-from-views -o " + editable), 0);
    const std::string cli_err = dir + "/recut_err.txt";
    ASSERT_EQ(run(toolPath("ibvr-bake") + " recut " + editable + kClip + " -o " + dir + "/recut.olf", cli_err), 0);
    // "... (as baked): N texels took a new depth" from both.
    const auto moved = [](const std::string& text) {
        const std::string key = "(as baked): ";
        const size_t at = text.find(key);
        if (at == std::string::npos) return std::string();
        const size_t end = text.find(" texels", at);
        return end == std::string::npos ? std::string() : text.substr(at + key.size(), end - at - key.size());
    };
    const std::string cli_moved = moved(ibvr::test::readFileBytes(cli_err));
    ASSERT_FALSE(cli_moved.empty()) << ibvr::test::readFileBytes(cli_err);
    EXPECT_NE(cli_moved, "0");
    const std::string cam = " --eye 300,-600,250 --at 0,0,0 --up 0,0,1 --fov 30 --size 160x120";
    ASSERT_EQ(
        run(toolPath("ibvr-render") + " " + dir + "/recut.olf" + cam + " --over 0.2,0.3,0.4 -o " + dir + "/render.png"),
        0);
    const std::string err = dir + "/view_err.txt";
    ASSERT_EQ(run("xvfb-run -a -s '-screen 0 640x480x24' " + toolPath("ibvr-view") + " " + editable + cam + kClip +
                      " --background 0.2,0.3,0.4 --screenshot " + dir + "/view.png",
                  err),
              0)
        << ibvr::test::readFileBytes(err);
    const std::string view_text = ibvr::test::readFileBytes(err);
    EXPECT_EQ(moved(view_text), cli_moved) << view_text;
    EXPECT_GE(psnrRgb(dir + "/render.png", dir + "/view.png"), 40.0);
}
