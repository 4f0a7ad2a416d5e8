// tests/cli/test_cli_dicom.cpp: `ibvr-bake truth` of the CT head as DICOM (a series directory in every
// form tests/volumes/write_dicom.py writes, and one multi-frame file) gives the very bytes of the
// same volume read from NRRD; a refused series is one line on stderr and writes nothing.
#include "cli_test_util.h"
#include "dicom_test_util.h"
#include "test_util.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <string>

namespace {

namespace fs = std::filesystem;

const char* kCamera = "--eye 250,-500,150 --at 0,0,0 --up 0,0,1 --fov 40 --size 64x48";

std::string tf(const std::string& dir) {
    const std::string path = dir + "/ct_tf.txt";
    std::ofstream(path) << "ref 1\n-1000 0 0 0 0\n200 0.8 0.5 0.3 0\n400 0.9 0.8 0.7 0.05\n3000 1 1 1 0.4\n";
    return path;
}

TEST(CliDicom, TruthOfEveryDicomFormIsByteIdenticalToTheNrrd) {
    IBVR_REQUIRE_DICOM(dir);
    const std::string out = ibvr::test::makeTempDir("cli_dicom");
    const std::string t = tf(out);
    const std::string bake = ibvr::test::toolPath("ibvr-bake");
    auto truth = [&](const std::string& input, const std::string& png) {
        const std::string err = out + "/" + png + ".err";
        const int rc =
            ibvr::test::run(bake + " truth " + input + " --tf " + t + " " + kCamera + " -o " + out + "/" + png, err);
        EXPECT_EQ(rc, 0) << input << ": " << ibvr::test::readFileBytes(err);
        return ibvr::test::readFileBytes(out + "/" + png);
    };
    const std::string reference = truth(dir + "/ct.nrrd", "nrrd.png");
    ASSERT_GT(reference.size(), 100u);
    // Not an empty picture: the head covers a good part of the image.
    ibvr::formats::ImageRGBA img;
    ASSERT_TRUE(ibvr::formats::readPngRGBA(out + "/nrrd.png", &img).ok());
    double alpha = 0;
    for (size_t i = 3; i < img.rgba.size(); i += 4) alpha += img.rgba[i];
    EXPECT_GT(alpha / double(img.width * img.height), 0.05);
    for (const char* form : {"ct", "coronal", "rle", "jpegls", "multiframe.dcm"}) {
        SCOPED_TRACE(form);
        EXPECT_TRUE(truth(dir + "/" + form, std::string(form) + ".png") == reference) << "PNG bytes differ";
    }
}

TEST(CliDicom, ARefusedSeriesIsOneLineAndWritesNothing) {
    IBVR_REQUIRE_DICOM(dir);
    const std::string out = ibvr::test::makeTempDir("cli_dicom_bad");
    const std::string err = out + "/err.txt";
    const int rc = ibvr::test::run(ibvr::test::toolPath("ibvr-bake") + " truth " + dir + "/bad_missing --tf " +
                                       tf(out) + " " + kCamera + " -o " + out + "/x.png",
                                   err);
    EXPECT_NE(rc, 0);
    const std::string text = ibvr::test::readFileBytes(err);
    EXPECT_NE(text.find(dir + "/bad_missing/"), std::string::npos) << text;
    EXPECT_NE(text.find(": ImagePositionPatient: missing slice(s)"), std::string::npos) << text;
    EXPECT_EQ(std::count(text.begin(), text.end(), '\n'), 1) << text;
    EXPECT_FALSE(fs::exists(out + "/x.png"));
}

// The GDCM part is a module loaded on first use (baker/src/volume/dicom_gdcm.h). Without it, or with
// a file that is not an ibvr DICOM module in its place, a DICOM input is one line naming the file
// and what was tried; nothing is written, and the other readers do not need it.
TEST(CliDicom, WithoutItsModuleDicomIsOneLineAndOtherFormatsStillRead) {
    const std::string out = ibvr::test::makeTempDir("cli_dicom_module");
    const std::string dcm = std::string(IBVR_TEST_SOURCE_DIR) + "/corpus/dicom/ok_multiframe_rle.dcm";
    const std::string nrrd = out + "/v.nrrd";
    {
        std::ofstream f(nrrd, std::ios::binary);
        f << "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 4 4 4\nencoding: raw\n\n" << std::string(64, '\x40');
    }
    const std::string bake = ibvr::test::toolPath("ibvr-bake");
    const std::string t = tf(out);
    const std::string not_module = out + "/libnot_a_module.so";
    fs::copy_file(bake, not_module);  // loadable by neither dlopen nor as a module
    for (const std::string& module : {out + "/nowhere/libibvr_dicom.so", not_module}) {
        SCOPED_TRACE(module);
        const std::string env = "IBVR_DICOM_MODULE=" + module + " ";
        const std::string err = out + "/err.txt";
        const int rc =
            ibvr::test::run(env + bake + " truth " + dcm + " --tf " + t + " " + kCamera + " -o " + out + "/x.png", err);
        EXPECT_NE(rc, 0);
        const std::string text = ibvr::test::readFileBytes(err);
        EXPECT_NE(text.find(dcm + ": header: DICOM support (GDCM) is not available"), std::string::npos) << text;
        EXPECT_NE(text.find(module), std::string::npos) << text;
        EXPECT_EQ(std::count(text.begin(), text.end(), '\n'), 1) << text;
        EXPECT_FALSE(fs::exists(out + "/x.png"));
        EXPECT_EQ(ibvr::test::run(
                      env + bake + " truth " + nrrd + " --tf " + t + " " + kCamera + " -o " + out + "/n.png", err),
                  0)
            << ibvr::test::readFileBytes(err);
    }
    // Found where the build put it (no IBVR_DICOM_MODULE): the same file reads.
    const std::string err = out + "/ok.txt";
    EXPECT_EQ(ibvr::test::run(bake + " truth " + dcm + " --tf " + t + " " + kCamera + " -o " + out + "/ok.png", err), 0)
        << ibvr::test::readFileBytes(err);
}

}  // namespace
