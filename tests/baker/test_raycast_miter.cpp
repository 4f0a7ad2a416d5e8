// tests/baker/test_raycast_miter.cpp: ibvr's ray caster against teem-miter (the seed paper's
// renderer) on the peers' phantom, and scripts/miter_to_rayslices.sh read back as a ray-slice set.
// Small cases (64^3 phantom, <= 96x96) so CI can run them: `ctest -R Miter`. Skipped when
// teem-miter, /usr/bin/python3 or the reference scripts (test::peersDir) are missing. Comparison conditions as in
// bench/compare_truth.sh: same NRRD (space directions + origin), same TF file, same camera and
// step, first sample on the plane, no shading, no early termination; PSNR over black, RGB.
#include <ibvr/baker/raycast.h>
#include <ibvr/formats/rayslices.h>

#include "test_util.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

namespace {

namespace fs = std::filesystem;
using namespace ibvr;

using test::peersDir;

bool haveMiter() {
    return std::system("command -v teem-miter >/dev/null 2>&1") == 0 && fs::exists("/usr/bin/python3") &&
           fs::exists(peersDir() + "/miter_render.sh");
}

#define IBVR_REQUIRE_MITER() \
    if (!haveMiter()) GTEST_SKIP() << "teem-miter, /usr/bin/python3 or " << peersDir() << " missing"

int run(const std::string& cmd) { return std::system((cmd + " >/dev/null 2>&1").c_str()); }

// A float NRRD image "C W H" (miter's .premult.nrrd) read through the volume loader.
formats::ImageRGBA readPremultNrrd(const std::string& path) {
    std::unique_ptr<baker::Volume> v;
    formats::Status s = baker::loadVolume(path, &v);
    EXPECT_TRUE(s.ok()) << s.message;
    formats::ImageRGBA img;
    if (!s.ok()) return img;
    const auto& d = v->info().dims;
    EXPECT_EQ(d[0], 4);
    img.width = uint32_t(d[1]);
    img.height = uint32_t(d[2]);
    img.rgba.resize(size_t(4) * img.width * img.height);
    EXPECT_TRUE(v->readBox(0, 0, 0, d[0], d[1], d[2], img.rgba.data()).ok());
    return img;
}

double psnrRgb(const formats::ImageRGBA& a, const formats::ImageRGBA& b) {
    EXPECT_EQ(a.width, b.width);
    EXPECT_EQ(a.height, b.height);
    if (a.rgba.size() != b.rgba.size()) return 0;
    double se = 0;
    size_t n = 0;
    for (size_t i = 0; i < a.rgba.size(); ++i) {
        if (i % 4 == 3) continue;
        const double d = double(a.rgba[i]) - double(b.rgba[i]);
        se += d * d;
        ++n;
    }
    return se == 0 ? INFINITY : 10 * std::log10(double(n) / se);
}

formats::Camera phantomCamera(uint32_t w, uint32_t h) {
    formats::Camera c;
    c.eye[0] = 0;
    c.eye[1] = -5;
    c.eye[2] = 2;
    c.at[0] = c.at[1] = c.at[2] = 0;
    c.up[0] = c.up[1] = 0;
    c.up[2] = 1;
    c.fov_deg = 30;
    c.width = w;
    c.height = h;
    return c;
}

struct Phantom {
    std::string dir, volume, tf;
    std::unique_ptr<baker::Volume> vol;
    std::unique_ptr<baker::RayCaster> caster;
};

void makePhantom(Phantom* p, double step) {
    p->dir = test::makeTempDir("miter");
    p->volume = p->dir + "/ph64.nrrd";
    p->tf = peersDir() + "/phantom_tf.txt";
    ASSERT_EQ(run("/usr/bin/python3 " + peersDir() + "/make_phantom.py --size 64 " + p->volume), 0);
    ASSERT_TRUE(baker::loadVolume(p->volume, &p->vol).ok());
    baker::TransferFunction tf;
    formats::Status s = baker::loadTransferFunction(p->tf, p->vol->info(), &tf);
    ASSERT_TRUE(s.ok()) << s.message;
    baker::RenderParams params;
    params.step = step;
    params.termination_transmittance = 0;  // miter runs with -n1 1.0
    s = baker::RayCaster::create(*p->vol, tf, params, &p->caster);
    ASSERT_TRUE(s.ok()) << s.message;
}

TEST(RayCastMiter, FullRenderAgreesWithTeemMiter) {
    IBVR_REQUIRE_MITER();
    Phantom p;
    makePhantom(&p, 0.01);
    ASSERT_TRUE(p.caster);
    ASSERT_EQ(run(peersDir() + "/miter_render.sh -i " + p.volume + " -tf " + p.tf + " -o " + p.dir +
                  "/m -eye 0 -5 2 -at 0 0 0 -up 0 0 1 -fov 30 -size 96 96 -step 0.01 -nt 1 -keep-raw 0"),
              0);
    const formats::ImageRGBA miter = readPremultNrrd(p.dir + "/m.premult.nrrd");
    formats::ImageRGBA ours;
    ASSERT_TRUE(p.caster->renderTruth(phantomCamera(96, 96), &ours, nullptr).ok());
    const double db = psnrRgb(miter, ours);
    std::printf("full render vs teem-miter: %.2f dB\n", db);
    EXPECT_GE(db, 50.0);
}

TEST(RayCastMiter, RaySlicesAgreeWithTeemMiter) {
    IBVR_REQUIRE_MITER();
    Phantom p;
    makePhantom(&p, 0.01);
    ASSERT_TRUE(p.caster);
    ASSERT_EQ(run(peersDir() + "/miter_rayslices.sh -i " + p.volume + " -tf " + p.tf + " -o " + p.dir +
                  "/rs -eye 0 -5 2 -at 0 0 0 -up 0 0 1 -fov 30 -size 64 64 -step 0.01 -nt 1 -n 4 -sheet 0 -keep-raw 0"),
              0);
    const formats::Camera cam = phantomCamera(64, 64);
    std::vector<formats::ImageRGBA> ours;
    ASSERT_TRUE(p.caster->renderSlices(cam, baker::evenSliceDepths(p.vol->info(), cam, 4), &ours, nullptr).ok());
    for (int k = 0; k < 4; ++k) {
        char name[64];
        std::snprintf(name, sizeof name, "/rs_k%02d.premult.nrrd", k);
        const double db = psnrRgb(readPremultNrrd(p.dir + name), ours[size_t(k)]);
        std::printf("slice %d vs teem-miter: %.2f dB\n", k, db);
        EXPECT_GE(db, 50.0) << "slice " << k;
    }
}

TEST(RayCastMiter, MiterToRaySlicesReadsBackAsARaySliceSet) {
    IBVR_REQUIRE_MITER();
    Phantom p;
    makePhantom(&p, 0.01);
    ASSERT_TRUE(p.caster);
    const std::string out = p.dir + "/set";
    ASSERT_EQ(run("IBVR_PEERS=" + peersDir() + " " + std::string(IBVR_SOURCE_DIR) +
                  "/scripts/miter_to_rayslices.sh -i " + p.volume + " -tf " + p.tf + " -o " + out +
                  " -eye 0 -5 2 -at 0 0 0 -up 0 0 1 -fov 30 -size 48 40 -n 3 -step 0.01"),
              0);
    formats::RaySliceSet set;
    formats::Status s = formats::readRaySliceSet(out, &set);
    ASSERT_TRUE(s.ok()) << s.message;
    ASSERT_EQ(set.views.size(), 1u);
    const formats::RaySliceSetView& view = set.views[0];
    EXPECT_EQ(view.camera.width, 48u);
    EXPECT_EQ(view.camera.height, 40u);
    EXPECT_DOUBLE_EQ(view.camera.fov_deg, 30.0);
    ASSERT_EQ(view.slices.size(), 3u);
    const std::vector<double> depths = baker::evenSliceDepths(p.vol->info(), view.camera, 3);
    std::vector<formats::ImageRGBA> ours;
    ASSERT_TRUE(p.caster->renderSlices(view.camera, depths, &ours, nullptr).ok());
    for (size_t k = 0; k < 3; ++k) {
        EXPECT_NEAR(view.slices[k].depth, depths[k], 1e-6);
        formats::ImageRGBA img;
        s = formats::readSliceImage(out, set, 0, k, &img);
        ASSERT_TRUE(s.ok()) << s.message;
        // 8-bit straight colour costs precision where alpha is small; the slices still agree.
        EXPECT_GE(psnrRgb(img, ours[k]), 45.0) << "slice " << k;
    }
}

}  // namespace
