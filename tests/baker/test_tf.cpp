// tests/baker/test_tf.cpp: transfer functions: ParaView presets and the peers' text format parsed
// and evaluated against hand values, ParaView's midpoint/sharpness, the opacity correction, the
// built-in presets (including the Hounsfield mapping), lowestVisibleValue and bad input.
#include <ibvr/baker/transfer_function.h>

#include "test_util.h"

#include <gtest/gtest.h>

#include <sys/stat.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <string>

namespace {

using namespace ibvr::baker;

const char* kPreset = R"([{
  "Name": "test", "ColorSpace": "RGB",
  "RGBPoints": [0, 0, 0, 0,  100, 1, 0.5, 0,  200, 0, 1, 1],
  "Points": [0, 0, 0.5, 0,  100, 0.8, 0.5, 0,  200, 0.2, 0.5, 0],
  "ScalarOpacityUnitDistance": 2.5
}])";

TEST(TransferFunction, ParaViewPresetEvaluatesPiecewiseLinear) {
    TransferFunction tf;
    Status s = parseTransferFunction(kPreset, "p.json", &tf);
    ASSERT_TRUE(s.ok()) << s.message;
    EXPECT_EQ(tf.name, "test");
    EXPECT_DOUBLE_EQ(tf.unit_distance, 2.5);
    float c[4];
    tf.evaluate(50, c);
    EXPECT_FLOAT_EQ(c[0], 0.5f);
    EXPECT_FLOAT_EQ(c[1], 0.25f);
    EXPECT_FLOAT_EQ(c[2], 0.0f);
    EXPECT_FLOAT_EQ(c[3], 0.4f);
    tf.evaluate(150, c);
    EXPECT_FLOAT_EQ(c[0], 0.5f);
    EXPECT_FLOAT_EQ(c[1], 0.75f);
    EXPECT_FLOAT_EQ(c[2], 0.5f);
    EXPECT_FLOAT_EQ(c[3], 0.5f);
    tf.evaluate(-10, c);  // clamped below
    EXPECT_FLOAT_EQ(c[3], 0.0f);
    tf.evaluate(1e9, c);  // clamped above
    EXPECT_FLOAT_EQ(c[1], 1.0f);
    EXPECT_FLOAT_EQ(c[3], 0.2f);
    tf.evaluate(std::nan(""), c);
    EXPECT_EQ(c[3], 0.0f);
}

TEST(TransferFunction, DefaultUnitDistanceAndSingleObject) {
    TransferFunction tf;
    ASSERT_TRUE(parseTransferFunction(R"({"RGBPoints": [0,1,1,1], "Points": [0,0.5,0.5,0]})", "o.json", &tf).ok());
    EXPECT_DOUBLE_EQ(tf.unit_distance, 1.0);
    float c[4];
    tf.evaluate(42, c);  // one point: constant
    EXPECT_FLOAT_EQ(c[3], 0.5f);
}

TEST(TransferFunction, MidpointAndSharpnessFollowParaView) {
    TransferFunction tf;
    tf.color = {{0, 1, 1, 1}};
    // Midpoint 0.25: the halfway value is reached a quarter of the way along.
    tf.opacity = {{0, 0, 0.25, 0}, {100, 1}};
    EXPECT_NEAR(tf.evaluateOpacity(25), 0.5, 1e-12);
    EXPECT_NEAR(tf.evaluateOpacity(12.5), 0.25, 1e-12);
    EXPECT_NEAR(tf.evaluateOpacity(62.5), 0.75, 1e-12);
    // Sharpness 1: a step at the midpoint.
    tf.opacity = {{0, 0, 0.5, 1.0}, {100, 1}};
    EXPECT_EQ(tf.evaluateOpacity(49.9), 0.0);
    EXPECT_EQ(tf.evaluateOpacity(50.1), 1.0);
    // Sharpness 0.5: symmetric S curve through the midpoint, flatter at the ends, monotone, in range.
    tf.opacity = {{0, 0, 0.5, 0.5}, {100, 1}};
    EXPECT_NEAR(tf.evaluateOpacity(50), 0.5, 1e-12);
    EXPECT_LT(tf.evaluateOpacity(10), 0.1);
    EXPECT_NEAR(tf.evaluateOpacity(10) + tf.evaluateOpacity(90), 1.0, 1e-12);
    double prev = -1;
    for (int x = 0; x <= 100; ++x) {
        double a = tf.evaluateOpacity(x);
        EXPECT_GE(a, prev);
        EXPECT_GE(a, 0.0);
        EXPECT_LE(a, 1.0);
        prev = a;
    }
    // Hand value from vtkPiecewiseFunction's formula: s = 0.25, sharpness 0.5 ->
    // s' = 0.5 * (0.5)^6 = 0.0078125; Hermite with tangent 0.5: h2 + (h3 + h4) * 0.5.
    const double sp = 0.0078125, ss = sp * sp, sss = ss * sp;
    const double want = (-2 * sss + 3 * ss) + 0.5 * ((sss - 2 * ss + sp) + (sss - ss));
    EXPECT_NEAR(tf.evaluateOpacity(25), want, 1e-12);
}

TEST(TransferFunction, OpacityCorrection) {
    EXPECT_DOUBLE_EQ(correctedOpacity(0.5, 1.0, 1.0), 0.5);
    EXPECT_DOUBLE_EQ(correctedOpacity(0.5, 2.0, 1.0), 0.75);
    EXPECT_NEAR(correctedOpacity(0.75, 0.5, 1.0), 0.5, 1e-15);
    EXPECT_EQ(correctedOpacity(0.0, 3.0, 1.0), 0.0);
    EXPECT_EQ(correctedOpacity(1.0, 0.1, 1.0), 1.0);
    // Two half steps compose to one full step.
    double h = correctedOpacity(0.3, 0.005, 0.01);
    EXPECT_NEAR(1 - (1 - h) * (1 - h), 0.3, 1e-14);
}

TEST(TransferFunction, PeersTextFormat) {
    const std::string text = "# comment\nref 0.02\n0 0 0 0 0\n30 0.2 0.4 1.0 0.0 # inline\n60 0.2 0.4 1.0 0.01\n";
    TransferFunction tf;
    Status s = parseTransferFunction(text, "t.txt", &tf);
    ASSERT_TRUE(s.ok()) << s.message;
    EXPECT_DOUBLE_EQ(tf.unit_distance, 0.02);
    float c[4];
    tf.evaluate(45, c);
    EXPECT_FLOAT_EQ(c[2], 1.0f);
    EXPECT_FLOAT_EQ(c[3], 0.005f);
    TransferFunction noref;
    ASSERT_TRUE(parseTransferFunction("0 0 0 0 0\n1 1 1 1 1\n", "n.txt", &noref).ok());
    EXPECT_DOUBLE_EQ(noref.unit_distance, 0.01);  // tf.py's default
}

TEST(TransferFunction, SharedPhantomTf) {
    const std::string path = ibvr::test::peersDir() + "/phantom_tf.txt";
    if (ibvr::test::readFileBytes(path).empty()) GTEST_SKIP() << path << " not available";
    TransferFunction tf;
    Status s = loadTransferFunction(path, 0, 255, &tf);
    ASSERT_TRUE(s.ok()) << s.message;
    EXPECT_DOUBLE_EQ(tf.unit_distance, 0.01);
    ASSERT_EQ(tf.opacity.size(), 10u);
    float c[4];
    tf.evaluate(240, c);  // between 230 (1,.1,.1,.3) and 255 (1,1,1,.4)
    EXPECT_NEAR(c[1], 0.1 + 0.9 * 10 / 25, 1e-6);
    EXPECT_NEAR(c[3], 0.3 + 0.1 * 10 / 25, 1e-6);
    EXPECT_NEAR(tf.lowestVisibleValue(0.005), 30 + 30 * 0.5, 1e-9);
}

TEST(TransferFunction, JsonRoundTrip) {
    TransferFunction tf;
    ASSERT_TRUE(parseTransferFunction(kPreset, "p.json", &tf).ok());
    tf.opacity[1].midpoint = 0.3;
    tf.opacity[1].sharpness = 0.2;
    TransferFunction back;
    Status s = parseTransferFunction(tf.toJson(), "back.json", &back);
    ASSERT_TRUE(s.ok()) << s.message;
    EXPECT_EQ(back.name, tf.name);
    EXPECT_EQ(back.unit_distance, tf.unit_distance);
    ASSERT_EQ(back.opacity.size(), tf.opacity.size());
    for (double x = -5; x < 210; x += 3.7) EXPECT_EQ(back.evaluateOpacity(x), tf.evaluateOpacity(x)) << x;
}

TEST(TransferFunction, LowestVisibleValue) {
    TransferFunction tf;
    tf.opacity = {{0, 0}, {100, 1}};
    EXPECT_NEAR(tf.lowestVisibleValue(0.01), 1.0, 1e-9);
    tf.opacity = {{0, 0}, {50, 0}, {60, 0.5}};
    EXPECT_NEAR(tf.lowestVisibleValue(0.1), 52.0, 1e-9);
    tf.opacity = {{10, 0.2}, {20, 0.3}};
    EXPECT_EQ(tf.lowestVisibleValue(0.01), 10.0);
    tf.opacity = {{0, 0}, {10, 0.005}};
    EXPECT_TRUE(std::isnan(tf.lowestVisibleValue(0.01)));
    tf.opacity = {{0, 0, 0.5, 1.0}, {100, 1}};  // a step at 50
    EXPECT_NEAR(tf.lowestVisibleValue(0.01), 50.0, 1e-6);
}

void expectTfError(const std::string& text, const std::string& field, const std::string& problem = "") {
    TransferFunction tf;
    Status s = parseTransferFunction(text, "bad.json", &tf);
    ASSERT_FALSE(s.ok()) << text;
    EXPECT_NE(s.message.find("bad.json"), std::string::npos) << s.message;
    EXPECT_NE(s.message.find(field), std::string::npos) << field << " not in: " << s.message;
    if (!problem.empty()) {
        EXPECT_NE(s.message.find(problem), std::string::npos) << problem << " not in: " << s.message;
    }
}

TEST(TransferFunction, BadInput) {
    expectTfError("[{\"RGBPoints\": [0,0,0,0]}]", "Points", "missing");
    expectTfError("[{\"Points\": [0,0,0.5,0]}]", "RGBPoints", "missing");
    expectTfError("[{\"RGBPoints\": [0,0,0], \"Points\": [0,0,0.5,0]}]", "RGBPoints", "multiple of 4");
    expectTfError("[{\"RGBPoints\": [0,0,0,0, -1,0,0,0], \"Points\": [0,0,0.5,0]}]", "RGBPoints", "decreases");
    expectTfError("[{\"RGBPoints\": [0,2,0,0], \"Points\": [0,0,0.5,0]}]", "RGBPoints", "outside");
    expectTfError("[{\"RGBPoints\": [0,0,0,0], \"Points\": [0,1.5,0.5,0]}]", "Points", "opacity");
    expectTfError("[{\"RGBPoints\": [0,0,0,0], \"Points\": [0,1,1.5,0]}]", "Points", "midpoint");
    expectTfError("[{\"RGBPoints\": [0,0,\"x\",0], \"Points\": [0,1,0.5,0]}]", "RGBPoints", "not a number");
    expectTfError("[{\"ColorSpace\": \"Diverging\", \"RGBPoints\": [0,0,0,0], \"Points\": [0,1,0.5,0]}]", "ColorSpace");
    expectTfError("[{\"RGBPoints\": [0,0,0,0], \"Points\": [0,1,0.5,0], \"ScalarOpacityUnitDistance\": 0}]",
                  "ScalarOpacityUnitDistance");
    expectTfError("[{\"RGBPoints\": [0,0,0,0], \"Points\": [0,1,0.5,0]", "JSON");
    expectTfError("[]", "preset list", "empty");
    expectTfError(std::string(100, '[') + std::string(100, ']'), "JSON", "nested");
    expectTfError("0 0 0 0\n", "line 1");
    expectTfError("0 0 0 0 0\n0 1 1 1 1\n", "line 2", "increase");
    expectTfError("ref -1\n0 0 0 0 0\n1 1 1 1 1\n", "line 1");
    expectTfError("0 0 0 0 0\n", "points", "at least 2");
}

TEST(TransferFunction, BuiltinsLoadAndAdaptToTheData) {
    for (const std::string& name : builtinTransferFunctionNames()) {
        TransferFunction tf;
        Status s = loadTransferFunction(name, 0, 255, &tf);
        ASSERT_TRUE(s.ok()) << name << ": " << s.message;
        EXPECT_FALSE(tf.opacity.empty());
        EXPECT_FALSE(std::isnan(tf.lowestVisibleValue())) << name;
        TransferFunction back;
        EXPECT_TRUE(parseTransferFunction(tf.toJson(), name, &back).ok()) << name;
    }
    TransferFunction tf;
    Status s = loadTransferFunction("no-such-preset", 0, 1, &tf);
    ASSERT_FALSE(s.ok());
    EXPECT_NE(s.message.find("ct-skin"), std::string::npos) << "lists the built-ins: " << s.message;
    EXPECT_FALSE(loadTransferFunction("/no/such/file.json", 0, 1, &tf).ok());

    // A folder of a preset's name in the working folder does not hide the preset; a file does.
    {
        const std::string dir = ibvr::test::makeTempDir("tf_cwd");
        char old_cwd[4096];
        ASSERT_NE(::getcwd(old_cwd, sizeof(old_cwd)), nullptr);
        ASSERT_EQ(::chdir(dir.c_str()), 0);
        ASSERT_EQ(::mkdir("ct-bone", 0755), 0);
        Status folder = loadTransferFunction("ct-bone", 0, 255, &tf);
        EXPECT_TRUE(folder.ok()) << folder.message;
        EXPECT_EQ(tf.name, "ct-bone");
        FILE* f = std::fopen("generic", "w");
        ASSERT_NE(f, nullptr);
        std::fputs("not a transfer function", f);
        std::fclose(f);
        Status file = loadTransferFunction("generic", 0, 255, &tf);
        EXPECT_FALSE(file.ok()) << "a file of that name is read as the TF";
        ASSERT_EQ(::chdir(old_cwd), 0);
    }

    // Range-relative presets follow the data range and take the smallest spacing as reference.
    VolumeInfo info;
    info.value_min = 1000;
    info.value_max = 2000;
    info.spacing = {0.5, 0.25, 2};
    ASSERT_TRUE(loadTransferFunction("generic", info, &tf).ok());
    EXPECT_DOUBLE_EQ(tf.unit_distance, 0.25);
    EXPECT_EQ(tf.evaluateOpacity(1000), 0.0);
    EXPECT_GT(tf.evaluateOpacity(2000), 0.5);
    EXPECT_DOUBLE_EQ(tf.opacity.front().x, 1000);
    EXPECT_DOUBLE_EQ(tf.opacity.back().x, 2000);
    ASSERT_TRUE(loadTransferFunction("mri", info, &tf).ok());
    EXPECT_DOUBLE_EQ(tf.opacity.back().x, 2000);
}

TEST(TransferFunction, HounsfieldMapping) {
    double scale, offset;
    hounsfieldMapping(-1024, 3071, &scale, &offset);  // HU data
    EXPECT_EQ(scale, 1.0);
    EXPECT_EQ(offset, 0.0);
    hounsfieldMapping(0, 3926, &scale, &offset);  // the shared head CT: HU + 1024
    EXPECT_EQ(scale, 1.0);
    EXPECT_EQ(offset, 1024.0);
    hounsfieldMapping(0, 255, &scale, &offset);  // 8-bit: [-1024, 3071] over [0, 255]
    EXPECT_NEAR(-1024 * scale + offset, 0.0, 1e-12);
    EXPECT_NEAR(3071 * scale + offset, 255.0, 1e-12);

    TransferFunction skin;
    ASSERT_TRUE(loadTransferFunction("ct-skin", -1024, 3071, &skin).ok());
    EXPECT_NEAR(skin.evaluateOpacity(-500), 1.0, 1e-12);
    EXPECT_EQ(skin.evaluateOpacity(-1000), 0.0);
    ASSERT_TRUE(loadTransferFunction("ct-skin", 0, 3926, &skin).ok());
    EXPECT_NEAR(skin.evaluateOpacity(524), 1.0, 1e-12);
    EXPECT_EQ(skin.evaluateOpacity(24), 0.0);
    TransferFunction bone;
    ASSERT_TRUE(loadTransferFunction("ct_bone", 0, 3926, &bone).ok());
    EXPECT_NEAR(bone.evaluateOpacity(641 + 1024), 0.72, 1e-12);
    EXPECT_EQ(bone.evaluateOpacity(-16 + 1024), 0.0);
}

}  // namespace
