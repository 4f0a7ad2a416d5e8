// tests/baker/test_demo_volume.cpp: the demo phantom (values of its structures, placement,
// determinism), its NRRD round trip, the "demo" preset on it, and `ibvr-bake demo-volume`.
#include "volume_test_util.h"

#include <ibvr/baker/demo_volume.h>
#include <ibvr/baker/nrrd_write.h>
#include <ibvr/baker/transfer_function.h>

#include "test_util.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <string>

namespace {

using namespace ibvr::baker;

float at(const Volume& v, int64_t x, int64_t y, int64_t z) {
    float f = 0;
    EXPECT_TRUE(v.readBox(x, y, z, 1, 1, 1, &f).ok());
    return f;
}

TEST(DemoVolume, StructuresHaveTheirValues) {
    const double outside[3] = {0.95, 0.95, 0.95};
    const double brain[3] = {0.0, -0.3, -0.4};
    const double ventricle[3] = {0.22, 0.0, 0.0};
    const double skull[3] = {0.0, 0.9, 0.0};
    const double frontal[3] = {0.0, 0.35, -0.15};
    const double lesion[3] = {0.0, 0.1, 0.25};
    EXPECT_EQ(demoPhantomValue(outside, 0), 0.0);
    EXPECT_NEAR(demoPhantomValue(brain, 0), 140, 1e-12);
    EXPECT_NEAR(demoPhantomValue(ventricle, 0), 0.0, 1e-12);
    EXPECT_NEAR(demoPhantomValue(skull, 0), 60, 1e-12);
    EXPECT_NEAR(demoPhantomValue(frontal, 0), 190, 1e-12);
    EXPECT_NEAR(demoPhantomValue(lesion, 0), 240, 1e-12);
    // Smoothing only acts near surfaces: deep inside, the value is the same.
    EXPECT_NEAR(demoPhantomValue(brain, 0.02), 140, 1e-12);
    // Across the skull's outer edge the value rises monotonically from 0 to 60 and never reaches
    // another structure's band.
    double prev = 0;
    for (double y = 0.95; y >= 0.88; y -= 0.001) {
        const double p[3] = {0, y, 0};
        const double v = demoPhantomValue(p, 0.03);
        EXPECT_GE(v, prev - 1e-12);
        EXPECT_LE(v, 60 + 1e-12);
        prev = v;
    }
}

TEST(DemoVolume, GridPlacementAndRange) {
    std::unique_ptr<Volume> v;
    ASSERT_TRUE(makeDemoVolume(64, &v).ok());
    const VolumeInfo& info = v->info();
    EXPECT_EQ(info.dims, (std::array<int64_t, 3>{64, 64, 64}));
    for (int a = 0; a < 3; ++a) {
        EXPECT_DOUBLE_EQ(info.spacing[a], kDemoBoxMm / 63);
        EXPECT_DOUBLE_EQ(info.boxMin()[a], -100);
        EXPECT_NEAR(info.boxMax()[a], 100, 1e-9);
    }
    EXPECT_EQ(info.value_min, 0);
    EXPECT_EQ(info.value_max, 240);
    EXPECT_EQ(info.source_type, ScalarType::UInt8);
    // Normalised (0, -0.3, -0.4) is brain: voxel round((p + 1) * 63 / 2).
    EXPECT_EQ(at(*v, 31, 22, 19), 140.f);
    EXPECT_EQ(at(*v, 0, 0, 0), 0.f);
    // The ventricles' tilts mirror each other: the ventricle centres are hollow (brain - 0.2 = 0).
    EXPECT_EQ(at(*v, 38, 31, 31), 0.f);  // normalised (0.206, -0.016, -0.016), right ventricle
    EXPECT_EQ(at(*v, 24, 31, 31), 0.f);  // left ventricle
}

TEST(DemoVolume, DeterministicAndRoundTripsThroughNrrd) {
    std::unique_ptr<Volume> a, b;
    ASSERT_TRUE(makeDemoVolume(40, &a).ok());
    ASSERT_TRUE(makeDemoVolume(40, &b).ok());
    EXPECT_EQ(ibvr::test::allVoxels(*a), ibvr::test::allVoxels(*b));
    std::string dir = ibvr::test::makeTempDir("demo");
    ASSERT_TRUE(writeNrrd(dir + "/demo.nrrd", *a).ok());
    std::unique_ptr<Volume> r;
    ASSERT_TRUE(loadVolume(dir + "/demo.nrrd", &r).ok());
    EXPECT_EQ(ibvr::test::allVoxels(*r), ibvr::test::allVoxels(*a));
    EXPECT_EQ(r->info().origin, a->info().origin);
    EXPECT_EQ(r->info().spacing, a->info().spacing);
    EXPECT_FALSE(makeDemoVolume(8, &r).ok());
    EXPECT_FALSE(makeDemoVolume(5000, &r).ok());
}

TEST(DemoVolume, DemoPresetShowsEachBandAndHidesTheEdges) {
    TransferFunction tf;
    ASSERT_TRUE(loadTransferFunction("demo", 0, 255, &tf).ok());
    EXPECT_EQ(tf.evaluateOpacity(0), 0.0);
    for (double band : {60.0, 140.0, 190.0, 240.0}) EXPECT_GT(tf.evaluateOpacity(band), 0.0) << band;
    for (double gap : {30.0, 100.0, 165.0, 215.0}) EXPECT_EQ(tf.evaluateOpacity(gap), 0.0) << gap;
    EXPECT_GT(tf.evaluateOpacity(240), 10 * tf.evaluateOpacity(140));
}

TEST(DemoVolume, CommandWritesTheVolume) {
    const std::string tool = ibvr::test::toolPath("ibvr-bake");
    if (!std::filesystem::exists(tool)) GTEST_SKIP() << "ibvr-bake not built";
    std::string dir = ibvr::test::makeTempDir("demo_cli");
    std::string out = dir + "/d.nrrd";
    std::string cmd = tool + " demo-volume --size 24 -o " + out + " 2>" + dir + "/err.txt";
    ASSERT_EQ(std::system(cmd.c_str()), 0) << ibvr::test::readFileBytes(dir + "/err.txt");
    std::unique_ptr<Volume> v, ref;
    ASSERT_TRUE(loadVolume(out, &v).ok());
    ASSERT_TRUE(makeDemoVolume(24, &ref).ok());
    EXPECT_EQ(ibvr::test::allVoxels(*v), ibvr::test::allVoxels(*ref));
    // Bad size: exit 1, one line naming the option, nothing written.
    cmd = tool + " demo-volume --size 3 -o " + dir + "/bad.nrrd 2>" + dir + "/err2.txt";
    EXPECT_NE(std::system(cmd.c_str()), 0);
    EXPECT_FALSE(std::filesystem::exists(dir + "/bad.nrrd"));
    EXPECT_NE(ibvr::test::readFileBytes(dir + "/err2.txt").find("--size"), std::string::npos);
}

}  // namespace
