// tests/cli/test_viewer_screenshot.cpp: ibvr-view --screenshot under Xvfb gives the same picture as
// ibvr-render for the same camera and background (issue: samples, >= 40 dB), and the samples fail
// cleanly on a bad asset. Bakes a small asset of the demo volume with the real tools first.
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

bool haveViewerTools() {
    return fs::exists(toolPath("ibvr-view")) && fs::exists(toolPath("ibvr-render")) &&
           fs::exists(toolPath("ibvr-bake")) && run("command -v xvfb-run") == 0;
}

}  // namespace

TEST(ViewerSample, ScreenshotMatchesHeadlessRender) {
    if (!haveViewerTools()) GTEST_SKIP() << "needs ibvr-view, ibvr-render, ibvr-bake and xvfb-run";
    const std::string dir = ibvr::test::makeTempDir("viewer");
    const std::string vol = dir + "/demo.nrrd", asset = dir + "/demo.olf";
    ASSERT_EQ(run(toolPath("ibvr-bake") + " demo-volume --size 48 -o " + vol), 0);
    ASSERT_EQ(run(toolPath("ibvr-bake") + " bake " + vol +
                  " --views sphere:24 --slices 4 --size 96x96 --faces 2000 -o " + asset),
              0);
    const std::string cam = " --eye 300,-600,250 --at 0,0,0 --up 0,0,1 --fov 30 --size 160x120";
    ASSERT_EQ(run(toolPath("ibvr-render") + " " + asset + cam + " --over 0.2,0.3,0.4 -o " + dir + "/render.png"), 0);
    ASSERT_EQ(run("xvfb-run -a -s '-screen 0 640x480x24' " + toolPath("ibvr-view") + " " + asset + cam +
                  " --background 0.2,0.3,0.4 --screenshot " + dir + "/view.png"),
              0);
    double db = psnrRgb(dir + "/render.png", dir + "/view.png");
    EXPECT_GE(db, 40.0);
    // The picture is not just the background: the asset covers part of it.
    ibvr::formats::ImageRGBA img;
    ASSERT_TRUE(ibvr::formats::readPngRGBA(dir + "/view.png", &img).ok());
    size_t differing = 0;
    for (size_t i = 0; i < img.rgba.size(); i += 4)
        if (std::fabs(img.rgba[i] - 0.2f) > 0.02f || std::fabs(img.rgba[i + 2] - 0.4f) > 0.02f) ++differing;
    EXPECT_GT(differing, size_t(img.width * img.height / 50));
    // --views-per-vertex reaches the renderer. Two rings of key views 20 degrees apart and an eye
    // midway between four of them (latitude 0 between the rings at -10 and 10, azimuth 0 between
    // -10 and 10): there 4 views per vertex blend the four evenly and 3 cannot, so the pictures
    // differ, and the viewer's with 4 must be ibvr-render's with 4.
    const std::string rings = dir + "/rings.olf";
    ASSERT_EQ(run(toolPath("ibvr-bake") + " bake " + vol + " --views rings:2:20 --slices 4 --size 96x96 -o " + rings),
              0);
    const std::string mid = " --eye 669.21,0,0 --at 0,0,0 --up 0,0,1 --fov 30 --size 160x120";
    for (const char* k : {"3", "4"}) {
        ASSERT_EQ(run(toolPath("ibvr-render") + " " + rings + mid + " --over 0.2,0.3,0.4 --views-per-vertex " + k +
                      " -o " + dir + "/render" + k + ".png"),
                  0);
        ASSERT_EQ(
            run("xvfb-run -a -s '-screen 0 640x480x24' " + toolPath("ibvr-view") + " " + rings + mid +
                " --background 0.2,0.3,0.4 --views-per-vertex " + k + " --screenshot " + dir + "/view" + k + ".png"),
            0);
    }
    const double same = psnrRgb(dir + "/render4.png", dir + "/view4.png");
    const double other = psnrRgb(dir + "/render3.png", dir + "/view4.png");
    EXPECT_GE(same, 40.0);
    EXPECT_GT(same, other + 3.0) << "the viewer's 4-view picture is not nearer ibvr-render's 4-view one";
    EXPECT_GE(psnrRgb(dir + "/render3.png", dir + "/view3.png"), 40.0);
    EXPECT_NE(run(toolPath("ibvr-view") + " " + asset + " --views-per-vertex 5 --screenshot " + dir + "/bad.png"), 0);
    EXPECT_FALSE(fs::exists(dir + "/bad.png"));
}

TEST(ViewerSample, CorruptAssetFailsWithOneLine) {
    if (!fs::exists(toolPath("ibvr-view"))) GTEST_SKIP() << "ibvr-view not built";
    const std::string dir = ibvr::test::makeTempDir("viewer_bad");
    ibvr::test::writeFileBytes(dir + "/bad.olf", "not an asset at all");
    const std::string err = dir + "/err.txt";
    int rc =
        std::system((toolPath("ibvr-view") + " " + dir + "/bad.olf --screenshot " + dir + "/x.png 2>" + err).c_str());
    ASSERT_TRUE(WIFEXITED(rc));
    EXPECT_EQ(WEXITSTATUS(rc), 1);
    std::string text = ibvr::test::readFileBytes(err);
    EXPECT_NE(text.find("bad.olf"), std::string::npos) << text;
    EXPECT_EQ(std::count(text.begin(), text.end(), '\n'), 1) << text;
    EXPECT_FALSE(fs::exists(dir + "/x.png"));
    rc = std::system((toolPath("ibvr-view") + " " + dir + "/missing.olf 2>/dev/null").c_str());
    EXPECT_EQ(WEXITSTATUS(rc), 1);
}
