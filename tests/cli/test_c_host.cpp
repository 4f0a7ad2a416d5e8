// tests/cli/test_c_host.cpp: samples/headless, the plain C host (its own EGL context and
// framebuffer), renders key views of a baked asset at their own cameras; ibvr-render at the same
// cameras over black writes the same pixels, byte for byte. The host is the one built in the tree,
// or $IBVR_C_HOST: scripts/test.sh points that at the same file built with nothing but
// `cc headless.c $(pkg-config --cflags --libs ibvr-runtime) -lEGL` against an install (static and
// shared), so the image check runs against the installed SDK too.
#include "cli_test_util.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace fs = std::filesystem;
using ibvr::test::run;
using ibvr::test::toolPath;

namespace {

struct Ppm {
    int width = 0, height = 0;
    std::vector<uint8_t> rgb;
};

bool readPpm(const std::string& path, Ppm* out) {
    std::ifstream f(path, std::ios::binary);
    std::string magic;
    int maxval = 0;
    if (!(f >> magic >> out->width >> out->height >> maxval) || magic != "P6" || maxval != 255 || out->width <= 0 ||
        out->height <= 0 || out->width > 8192 || out->height > 8192)
        return false;
    f.get();  // the one whitespace byte after the header
    out->rgb.resize(size_t(out->width) * out->height * 3);
    return bool(f.read(reinterpret_cast<char*>(out->rgb.data()), std::streamsize(out->rgb.size())));
}

std::string readText(const std::string& path) {
    std::ifstream f(path);
    std::stringstream s;
    s << f.rdbuf();
    return s.str();
}

}  // namespace

TEST(CHost, KeyViewImageEqualsIbvrRender) {
    const char* env = std::getenv("IBVR_C_HOST");
    const std::string host = env && *env ? env : toolPath("ibvr-headless");
    if (env && *env) {
        ASSERT_TRUE(fs::exists(host)) << "IBVR_C_HOST=" << host << " does not exist";
    }
    if (!fs::exists(host) || !fs::exists(toolPath("ibvr-render")) || !fs::exists(toolPath("ibvr-bake")))
        GTEST_SKIP() << "needs ibvr-headless (or $IBVR_C_HOST), ibvr-render and ibvr-bake";
    const std::string dir = ibvr::test::makeTempDir("c_host");
    const std::string vol = dir + "/demo.nrrd", asset = dir + "/demo.olf";
    ASSERT_EQ(run(toolPath("ibvr-bake") + " demo-volume --size 48 -o " + vol), 0);
    ASSERT_EQ(run(toolPath("ibvr-bake") + " bake " + vol +
                  " --views sphere:24 --slices 4 --size 96x80 --faces 2000 -o " + asset),
              0);
    for (int view : {0, 7, 23}) {
        const std::string tag = dir + "/v" + std::to_string(view);
        // Mesa unloads its driver in eglTerminate; what it still held is reported from "<unknown
        // module>" (tests/lsan.supp). The plain C host does not work around that as the C++ hosts do.
        ASSERT_EQ(std::system(("ASAN_OPTIONS=detect_leaks=0 " + host + " " + asset + " " + std::to_string(view) + " " +
                               tag + ".ppm > " + tag + ".txt 2> " + tag + ".err")
                                  .c_str()),
                  0)
            << readText(tag + ".err");
        // "view K: eye X,Y,Z at X,Y,Z up X,Y,Z fov F ortho O size WxH"
        std::istringstream line(readText(tag + ".txt"));
        std::string word, eye, at, up, size;
        double fov = 0, ortho = 0;
        line >> word >> word >> word >> eye >> word >> at >> word >> up >> word >> fov >> word >> ortho >> word >> size;
        ASSERT_FALSE(size.empty()) << readText(tag + ".txt");
        std::string cam = " --eye " + eye + " --at " + at + " --up " + up + " --size " + size;
        char num[64];
        std::snprintf(num, sizeof num, "%.17g", ortho > 0 ? ortho : fov);
        cam += (ortho > 0 ? " --ortho " : " --fov ") + std::string(num);
        ASSERT_EQ(run(toolPath("ibvr-render") + " " + asset + cam + " --over 0,0,0 -o " + tag + ".png"), 0) << cam;

        Ppm got;
        ASSERT_TRUE(readPpm(tag + ".ppm", &got)) << tag << ".ppm";
        ibvr::formats::ImageRGBA want;
        ASSERT_TRUE(ibvr::formats::readPngRGBA(tag + ".png", &want).ok());
        ASSERT_EQ(uint32_t(got.width), want.width);
        ASSERT_EQ(uint32_t(got.height), want.height);
        size_t differing = 0, lit = 0;
        for (size_t p = 0; p < size_t(got.width) * got.height; ++p) {
            bool any = false;
            for (int c = 0; c < 3; ++c) {
                const int w = int(std::lround(want.rgba[p * 4 + size_t(c)] * 255.0f));
                any |= w != int(got.rgb[p * 3 + size_t(c)]);
                lit += c == 0 && (got.rgb[p * 3] | got.rgb[p * 3 + 1] | got.rgb[p * 3 + 2]) != 0;
            }
            differing += any;
        }
        EXPECT_EQ(differing, 0u) << "view " << view << ": pixels differing from ibvr-render's";
        EXPECT_GT(lit, size_t(got.width) * got.height / 20) << "view " << view << ": the image is nearly empty";
    }
}

TEST(CHost, RefusesABadViewIndexAndABadAsset) {
    const char* env = std::getenv("IBVR_C_HOST");
    const std::string host = env && *env ? env : toolPath("ibvr-headless");
    if (env && *env) {
        ASSERT_TRUE(fs::exists(host)) << "IBVR_C_HOST=" << host << " does not exist";
    }
    if (!fs::exists(host)) GTEST_SKIP() << "needs ibvr-headless (or $IBVR_C_HOST)";
    const std::string dir = ibvr::test::makeTempDir("c_host_bad");
    ibvr::test::writeFileBytes(dir + "/bad.olf", "not an asset");
    EXPECT_EQ(run("ASAN_OPTIONS=detect_leaks=0 " + host + " " + dir + "/bad.olf 0 " + dir + "/x.ppm"), 1);
    EXPECT_EQ(run("ASAN_OPTIONS=detect_leaks=0 " + host + " " + dir + "/bad.olf x " + dir + "/x.ppm"), 1);
    EXPECT_FALSE(fs::exists(dir + "/x.ppm"));
}
