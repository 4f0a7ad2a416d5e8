// tests/baker/test_volume_formats.cpp: the MetaImage, NIfTI-1 and raw readers on files the tests
// write themselves, including placement (origin, flips) and bad input.
#include <ibvr/baker/volume.h>

#include "test_util.h"
#include "volume_test_util.h"

#include <gtest/gtest.h>

#include <memory>
#include <string>

namespace {

using namespace ibvr::baker;
using ibvr::test::compress;
using ibvr::test::NiftiHeader;
using ibvr::test::valueBytes;

float at(const Volume& v, int64_t x, int64_t y, int64_t z) {
    float f = 0;
    EXPECT_TRUE(v.readBox(x, y, z, 1, 1, 1, &f).ok());
    return f;
}

// 4 x 3 x 2 voxels, value = i + 4 j + 12 k - 5, as T.
template <typename T>
std::string grid(bool big) {
    std::string s;
    for (int k = 0; k < 2; ++k)
        for (int j = 0; j < 3; ++j)
            for (int i = 0; i < 4; ++i) s += valueBytes(T(i + 4 * j + 12 * k - 5), big);
    return s;
}
double expected(int64_t i, int64_t j, int64_t k) { return double(i + 4 * j + 12 * k - 5); }

class FormatTest : public ::testing::Test {
protected:
    void SetUp() override { dir = ibvr::test::makeTempDir("formats"); }
    std::string write(const std::string& name, const std::string& bytes) {
        std::string p = dir + "/" + name;
        ibvr::test::writeFileBytes(p, bytes);
        return p;
    }
    std::unique_ptr<Volume> mustLoad(const std::string& p, const RawHints* hints = nullptr) {
        std::unique_ptr<Volume> v;
        Status s = loadVolume(p, &v, {}, hints);
        EXPECT_TRUE(s.ok()) << s.message;
        return v;
    }
    void expectError(const std::string& p, const std::string& field, const std::string& problem = "",
                     const RawHints* hints = nullptr) {
        std::unique_ptr<Volume> v;
        Status s = loadVolume(p, &v, {}, hints);
        ASSERT_FALSE(s.ok()) << p;
        EXPECT_NE(s.message.find(p), std::string::npos) << s.message;
        EXPECT_NE(s.message.find(field), std::string::npos) << field << " not in: " << s.message;
        if (!problem.empty()) {
            EXPECT_NE(s.message.find(problem), std::string::npos) << problem << " not in: " << s.message;
        }
    }
    std::string dir;
};

void expectGrid(const Volume& v) {
    ASSERT_EQ(v.info().dims, (std::array<int64_t, 3>{4, 3, 2}));
    for (int k = 0; k < 2; ++k)
        for (int j = 0; j < 3; ++j)
            for (int i = 0; i < 4; ++i) ASSERT_EQ(at(v, i, j, k), float(expected(i, j, k)));
    EXPECT_EQ(v.info().value_min, -5);
    EXPECT_EQ(v.info().value_max, 18);
}

std::string mhd(const std::string& type, const std::string& extra, const std::string& data_file) {
    return "ObjectType = Image\nNDims = 3\nDimSize = 4 3 2\nElementType = " + type + "\n" + extra +
           "ElementDataFile = " + data_file + "\n";
}

TEST_F(FormatTest, MetaImageDetachedRawAndZraw) {
    write("m.raw", grid<int16_t>(false));
    std::string p = write("m.mhd", mhd("MET_SHORT",
                                       "ElementSpacing = 0.5 1 2\nOffset = 1 2 3\nBinaryData = True\n"
                                       "BinaryDataByteOrderMSB = False\n",
                                       "m.raw"));
    auto v = mustLoad(p);
    ASSERT_TRUE(v);
    expectGrid(*v);
    EXPECT_EQ(v->info().source_type, ScalarType::Int16);
    EXPECT_EQ(v->info().spacing, (std::array<double, 3>{0.5, 1, 2}));
    EXPECT_EQ(v->info().origin, (std::array<double, 3>{1, 2, 3}));

    write("m.zraw", compress(grid<uint16_t>(true), 15));  // zlib wrapper, as MetaIO writes
    p = write("mz.mhd", mhd("MET_USHORT", "CompressedData = True\nElementByteOrderMSB = True\n", "m.zraw"));
    std::unique_ptr<Volume> z;
    ASSERT_TRUE(loadVolume(p, &z).ok());
    // uint16 cannot hold -5: the pattern wraps, so check against the uint16 values.
    EXPECT_EQ(at(*z, 0, 0, 0), float(uint16_t(-5)));
    EXPECT_EQ(at(*z, 3, 2, 1), 18.f);
    // No Offset: centred.
    EXPECT_DOUBLE_EQ(z->info().origin[0], -1.5);
}

TEST_F(FormatTest, MetaImageLocalDataAndFlip) {
    std::string p =
        write("local.mha", mhd("MET_FLOAT", "TransformMatrix = -1 0 0 0 1 0 0 0 1\nOffset = 10 0 0\n", "LOCAL") +
                               grid<float>(false));
    auto v = mustLoad(p);
    ASSERT_TRUE(v);
    // Axis 0 runs along -x: the grid now starts at x = 10 - 3 and is mirrored.
    EXPECT_DOUBLE_EQ(v->info().origin[0], 7);
    EXPECT_EQ(at(*v, 0, 0, 0), float(expected(3, 0, 0)));
    EXPECT_EQ(at(*v, 3, 1, 1), float(expected(0, 1, 1)));
    std::string mem = mhd("MET_UCHAR", "", "LOCAL") + grid<uint8_t>(false);
    std::unique_ptr<Volume> m;
    EXPECT_TRUE(parseVolumeFromMemory(mem.data(), mem.size(), "mem.mha", VolumeFormat::Auto, &m).ok());
}

TEST_F(FormatTest, MetaImageErrors) {
    expectError(write("e1.mhd", mhd("MET_LONG_LONG", "", "x.raw")), "ElementType", "unsupported");
    expectError(write("e2.mhd", mhd("MET_UCHAR", "", "nothere.raw")), "ElementDataFile", "missing");
    expectError(write("e3.mhd", "NDims = 2\nDimSize = 4 3\nElementType = MET_UCHAR\nElementDataFile = LOCAL\n"),
                "NDims");
    expectError(write("e4.mha", mhd("MET_UCHAR", "", "LOCAL") + "short"), "data", "size mismatch");
    expectError(write("e5.mhd", mhd("MET_UCHAR", "TransformMatrix = 0.7 0.7 0 -0.7 0.7 0 0 0 1\n", "LOCAL")),
                "TransformMatrix", "not axis-aligned");
    expectError(write("e6.mhd", "NDims = 3\nDimSize = 4 3 2\nElementType = MET_UCHAR\n"), "ElementDataFile", "missing");
    expectError(write("e7.mhd", mhd("MET_UCHAR", "", "../up.raw")), "ElementDataFile", "beside");
    expectError(write("e8.mhd", mhd("MET_UCHAR", "ElementNumberOfChannels = 3\n", "LOCAL")), "ElementNumberOfChannels");
}

template <typename T>
std::string niftiFile(NiftiHeader h, bool big) {
    return h.bytes(big) + grid<T>(big);
}

TEST_F(FormatTest, NiftiBothByteOrdersAndTypes) {
    struct Case {
        int16_t datatype, bitpix;
        ScalarType type;
    };
    for (bool big : {false, true}) {
        NiftiHeader h;
        h.datatype = 4, h.bitpix = 16;
        std::string p = write(big ? "be.nii" : "le.nii", niftiFile<int16_t>(h, big));
        auto v = mustLoad(p);
        ASSERT_TRUE(v);
        expectGrid(*v);
        EXPECT_EQ(v->info().source_type, ScalarType::Int16);
    }
    NiftiHeader f;
    f.datatype = 16, f.bitpix = 32;
    auto v = mustLoad(write("f.nii", niftiFile<float>(f, false)));
    ASSERT_TRUE(v);
    expectGrid(*v);
    NiftiHeader d;
    d.datatype = 64, d.bitpix = 64;
    v = mustLoad(write("d.nii.gz", compress(niftiFile<double>(d, true))));
    ASSERT_TRUE(v);
    expectGrid(*v);
    NiftiHeader i8;
    i8.datatype = 256;
    v = mustLoad(write("i8.nii", niftiFile<int8_t>(i8, false)));
    ASSERT_TRUE(v);
    expectGrid(*v);
}

TEST_F(FormatTest, NiftiPixdimScalingAndForms) {
    NiftiHeader h;
    h.pixdim[1] = 0.5f, h.pixdim[2] = 2.0f, h.pixdim[3] = 3.0f;
    h.scl_slope = 2.0f, h.scl_inter = 1.0f;
    h.datatype = 4, h.bitpix = 16;
    auto v = mustLoad(write("scaled.nii", niftiFile<int16_t>(h, false)));
    ASSERT_TRUE(v);
    EXPECT_EQ(v->info().spacing, (std::array<double, 3>{0.5, 2, 3}));
    EXPECT_EQ(at(*v, 0, 0, 0), float(2 * -5 + 1));
    EXPECT_EQ(v->info().value_max, float(2 * 18 + 1));
    EXPECT_DOUBLE_EQ(v->info().origin[0], -0.75);  // no form: centred

    // sform with a flipped x axis and an origin.
    NiftiHeader s;
    s.datatype = 4, s.bitpix = 16;
    s.sform_code = 1;
    s.srow[0][0] = -2, s.srow[0][3] = 10;
    s.srow[1][1] = 1, s.srow[1][3] = 20;
    s.srow[2][2] = 4, s.srow[2][3] = 30;
    v = mustLoad(write("sform.nii", niftiFile<int16_t>(s, false)));
    ASSERT_TRUE(v);
    EXPECT_EQ(v->info().spacing, (std::array<double, 3>{2, 1, 4}));
    EXPECT_EQ(v->info().origin, (std::array<double, 3>{10 - 6, 20, 30}));
    EXPECT_EQ(at(*v, 0, 0, 0), float(expected(3, 0, 0)));

    // qform: 180 degrees about z (quatern_d = 1) flips x and y; qoffset is the origin.
    NiftiHeader q;
    q.datatype = 4, q.bitpix = 16;
    q.qform_code = 1;
    q.quatern[2] = 1.0f;
    q.qoffset[0] = 5, q.qoffset[1] = 6, q.qoffset[2] = 7;
    v = mustLoad(write("qform.nii", niftiFile<int16_t>(q, false)));
    ASSERT_TRUE(v);
    EXPECT_EQ(v->info().origin, (std::array<double, 3>{5 - 3, 6 - 2, 7}));
    EXPECT_EQ(at(*v, 0, 0, 0), float(expected(3, 2, 0)));
}

TEST_F(FormatTest, NiftiErrors) {
    NiftiHeader h;
    h.datatype = 128, h.bitpix = 24;
    expectError(write("rgb.nii", h.bytes(false) + std::string(72, '\0')), "datatype");
    NiftiHeader b;
    b.bitpix = 16;
    expectError(write("bitpix.nii", b.bytes(false) + std::string(24, '\0')), "bitpix");
    NiftiHeader four;
    four.dim[0] = 4, four.dim[4] = 2;
    expectError(write("t.nii", four.bytes(false) + std::string(48, '\0')), "dim[4]");
    NiftiHeader ok;
    expectError(write("trunc.nii", ok.bytes(false) + std::string(10, '\0')), "data", "size mismatch");
    std::string gz = compress(niftiFile<uint8_t>(ok, false));
    expectError(write("trunc.nii.gz", gz.substr(0, gz.size() - 12)), "gzip", "truncated");
    NiftiHeader rot;
    rot.sform_code = 1;
    rot.srow[0][1] = 0.5f;
    expectError(write("rot.nii", niftiFile<uint8_t>(rot, false)), "sform", "not axis-aligned");
    NiftiHeader off;
    off.vox_offset = 1e9f;
    expectError(write("off.nii", niftiFile<uint8_t>(off, false)), "vox_offset");
    std::string junk = ok.bytes(false);
    junk[0] = 7;
    expectError(write("junk.nii", junk), "sizeof_hdr");
    NiftiHeader huge;
    huge.dim[1] = 32767, huge.dim[2] = 32767, huge.dim[3] = 32767;
    expectError(write("huge.nii", huge.bytes(false)), "dim", "limit");
}

TEST_F(FormatTest, NiftiPairHdrImg) {
    NiftiHeader h;
    h.magic = "ni1";
    h.vox_offset = 0;
    std::string hdr = h.bytes(false).substr(0, 348);
    write("pair.img", grid<uint8_t>(false));
    auto v = mustLoad(write("pair.hdr", hdr));
    ASSERT_TRUE(v);
    EXPECT_EQ(at(*v, 3, 2, 1), float(uint8_t(18)));
}

TEST_F(FormatTest, RawFromNameAndHints) {
    std::string p = write("vol_4x3x2_int16.raw", grid<int16_t>(false));
    auto v = mustLoad(p);
    ASSERT_TRUE(v);
    expectGrid(*v);
    EXPECT_DOUBLE_EQ(v->info().origin[0], -1.5);  // centred

    RawHints hints;
    hints.dims = {4, 3, 2};
    hints.type = ScalarType::Float32;
    hints.big_endian = true;
    hints.spacing = {2, 2, 2};
    hints.have_dims = hints.have_type = true;
    p = write("anything.bin", grid<float>(true));
    v = mustLoad(p, &hints);
    ASSERT_TRUE(v);
    expectGrid(*v);
    EXPECT_DOUBLE_EQ(v->info().spacing[1], 2);

    RawHints named;
    ASSERT_TRUE(rawHintsFromFileName("/x/bonsai_256x256x128_uint8.raw", &named).ok());
    EXPECT_EQ(named.dims, (std::array<int64_t, 3>{256, 256, 128}));
    EXPECT_EQ(named.type, ScalarType::UInt8);
    ASSERT_TRUE(rawHintsFromFileName("my_long_name_10x20x30_float32.raw", &named).ok());
    EXPECT_EQ(named.type, ScalarType::Float32);
    EXPECT_FALSE(rawHintsFromFileName("plain.raw", &named).ok());
    EXPECT_FALSE(rawHintsFromFileName("a_10x20_uint8.raw", &named).ok());
    Status s = rawHintsFromFileName("a_10x20x5_complex.raw", &named);
    EXPECT_FALSE(s.ok());
    EXPECT_NE(s.message.find("unknown type"), std::string::npos) << s.message;
}

TEST_F(FormatTest, RawErrors) {
    expectError(write("v_4x3x2_int16.raw", grid<int16_t>(false) + "xx"), "data", "size mismatch");
    expectError(write("noname.raw", "abc"), "file name");
    expectError(write("big_40000x2x2_uint8.raw", "abc"), "dims", "limit");
}

}  // namespace
