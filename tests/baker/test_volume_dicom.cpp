// tests/baker/test_volume_dicom.cpp: the DICOM reader (baker/src/volume/dicom_read.cpp) on series that
// pydicom and GDCM's gdcmconv wrote from the shared CT head (tests/volumes/write_dicom.py): the same
// voxels, dims, spacing and origin as the NRRD through every form (axial with shuffled names,
// coronal flipped with 12 bits stored, RLE, JPEG-LS, multi-frame), one-line refusals naming file
// and field, caps before allocation, and the geometry planner on hand-made frame records.
#include <ibvr/baker/volume.h>

#include "dicom_test_util.h"
#include "test_util.h"
#include "volume/dicom_read.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

namespace {

namespace fs = std::filesystem;
using namespace ibvr::baker;
using detail::DicomFrame;
using detail::DicomPlan;

std::vector<float> allVoxels(const Volume& v) {
    const auto& d = v.info().dims;
    std::vector<float> out(size_t(v.info().voxelCount()));
    EXPECT_TRUE(v.readBox(0, 0, 0, d[0], d[1], d[2], out.data()).ok());
    return out;
}

std::unique_ptr<Volume> mustLoad(const std::string& path) {
    std::unique_ptr<Volume> v;
    const Status s = loadVolume(path, &v);
    EXPECT_TRUE(s.ok()) << s.message;
    return v;
}

// The DICOM form holds the NRRD's voxels, in the NRRD's grid, placed at the series' origin.
void expectSameVolume(const Volume& dicom, const Volume& nrrd, double tolerance = 0) {
    const VolumeInfo& a = dicom.info();
    const VolumeInfo& b = nrrd.info();
    EXPECT_EQ(a.dims, b.dims);
    for (int i = 0; i < 3; ++i) {
        EXPECT_NEAR(a.spacing[size_t(i)], b.spacing[size_t(i)], tolerance) << "axis " << i;
        EXPECT_NEAR(a.origin[size_t(i)], b.origin[size_t(i)], tolerance) << "axis " << i;
    }
    EXPECT_EQ(a.value_min, b.value_min);
    EXPECT_EQ(a.value_max, b.value_max);
    EXPECT_EQ(a.source_type, ScalarType::Int16);
    if (a.dims != b.dims) return;
    const std::vector<float> x = allVoxels(dicom), y = allVoxels(nrrd);
    size_t differ = 0;
    for (size_t i = 0; i < x.size(); ++i) differ += x[i] != y[i];
    EXPECT_EQ(differ, 0u) << "of " << x.size() << " voxels";
}

TEST(VolumeDicom, AxialSeriesHoldsTheNrrdsVoxels) {
    IBVR_REQUIRE_DICOM(dir);
    IBVR_REQUIRE_VOLUME(shared, ibvr::test::kDicomSourceVolume);
    auto dicom = mustLoad(dir + "/ct");
    auto nrrd = mustLoad(dir + "/ct.nrrd");
    auto original = mustLoad(shared);
    ASSERT_TRUE(dicom && nrrd && original);
    expectSameVolume(*dicom, *nrrd);
    EXPECT_EQ(dicom->info().spacing, (std::array<double, 3>{3.2, 3.2, 1.5}));  // SliceThickness (99) ignored
    EXPECT_EQ(dicom->info().origin, (std::array<double, 3>{-100.8, -100.8, -69}));
    EXPECT_EQ(dicom->info().dims, (std::array<int64_t, 3>{64, 64, 93}));
    // The same voxels as the shared volume itself (which has no origin: only placement differs).
    EXPECT_EQ(allVoxels(*dicom), allVoxels(*original));
    EXPECT_EQ(dicom->info().value_min, original->info().value_min);
    EXPECT_EQ(dicom->info().value_max, original->info().value_max);
    // In a scratch buffer in its stored type, never a float copy.
    EXPECT_EQ(dicom->info().storage, VolumeStorage::DecodedMemory);
}

TEST(VolumeDicom, CoronalFlippedTwelveBitSeriesHoldsTheSameVoxels) {
    IBVR_REQUIRE_DICOM(dir);
    auto dicom = mustLoad(dir + "/coronal");
    auto nrrd = mustLoad(dir + "/ct.nrrd");
    ASSERT_TRUE(dicom && nrrd);
    // Rows run down patient z (flipped into the data order), slices along y, PixelSpacing 1.5\3.2;
    // stored HU - 2048 in 12 signed bits with the top 4 bits zero (sign extension needed).
    expectSameVolume(*dicom, *nrrd, 1e-9);
}

TEST(VolumeDicom, GdcmconvCompressedSeriesReadIdentically) {
    IBVR_REQUIRE_DICOM(dir);
    auto nrrd = mustLoad(dir + "/ct.nrrd");
    ASSERT_TRUE(nrrd);
    for (const char* form : {"rle", "jpegls"}) {
        SCOPED_TRACE(form);
        // gdcmconv really changed the transfer syntax (RLE 1.2.840.10008.1.2.5, JPEG-LS .4.80).
        const std::string any = fs::directory_iterator(dir + "/" + form)->path().string();
        const std::string bytes = ibvr::test::readFileBytes(any);
        EXPECT_NE(bytes.find(std::string(form) == "rle" ? "1.2.840.10008.1.2.5" : "1.2.840.10008.1.2.4.80"),
                  std::string::npos);
        auto dicom = mustLoad(dir + "/" + form);
        ASSERT_TRUE(dicom);
        expectSameVolume(*dicom, *nrrd);
    }
}

TEST(VolumeDicom, MultiFrameFileWithShuffledFramesHoldsTheSameVoxels) {
    IBVR_REQUIRE_DICOM(dir);
    auto dicom = mustLoad(dir + "/multiframe.dcm");
    auto nrrd = mustLoad(dir + "/ct.nrrd");
    ASSERT_TRUE(dicom && nrrd);
    expectSameVolume(*dicom, *nrrd);
    // From memory (the fuzz entry point) too.
    const std::string bytes = ibvr::test::readFileBytes(dir + "/multiframe.dcm");
    std::unique_ptr<Volume> mem;
    const Status s = detail::readDicomMemory(reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size(), "mf",
                                             VolumeLimits{}, &mem);
    ASSERT_TRUE(s.ok()) << s.message;
    expectSameVolume(*mem, *nrrd);
}

TEST(VolumeDicom, RefusalsAreOneLineNamingFileAndField) {
    IBVR_REQUIRE_DICOM(dir);
    struct Case {
        const char* dir;
        const char* field;
        const char* problem;
    };
    const Case cases[] = {
        {"bad_two_series", "SeriesInstanceUID", "2 series in one directory"},
        {"bad_missing", "ImagePositionPatient", "missing slice(s) between"},
        {"bad_unequal", "Columns", "differs"},
        {"bad_oblique", "ImageOrientationPatient", "oblique"},
        {"bad_duplicate", "ImagePositionPatient", "duplicates the position of"},
        {"bad_transfer_syntax", "TransferSyntaxUID", "1.2.840.10008.1.2.4.100\" cannot be decoded by GDCM"},
        {"bad_truncated", "PixelData", "truncated"},
        {"bad_rgb", "SamplesPerPixel", "3 (colour)"},
    };
    for (const Case& c : cases) {
        SCOPED_TRACE(c.dir);
        const std::string path = dir + "/" + c.dir;
        std::unique_ptr<Volume> v;
        const Status s = loadVolume(path, &v);
        ASSERT_FALSE(s.ok());
        EXPECT_FALSE(v);
        EXPECT_EQ(s.message.rfind(path, 0), 0u) << s.message;  // the directory or a file in it
        EXPECT_NE(s.message.find(": " + std::string(c.field) + ": "), std::string::npos) << s.message;
        EXPECT_NE(s.message.find(c.problem), std::string::npos) << s.message;
        EXPECT_EQ(s.message.find('\n'), std::string::npos) << s.message;
    }
    // Both series are named, with their descriptions and file counts.
    std::unique_ptr<Volume> v;
    const Status s = loadVolume(dir + "/bad_two_series", &v);
    EXPECT_NE(s.message.find("\"first\" with 6 files"), std::string::npos) << s.message;
    EXPECT_NE(s.message.find("\"second\" with 2 files"), std::string::npos) << s.message;
}

TEST(VolumeDicom, CapsAndSelectionsAreRefusedBeforeReadingPixels) {
    IBVR_REQUIRE_DICOM(dir);
    std::unique_ptr<Volume> v;
    VolumeLimits small;
    small.max_dim = 50;
    Status s = loadVolume(dir + "/ct", &v, small);
    EXPECT_FALSE(s.ok());
    EXPECT_NE(s.message.find("more than the limit of 50"), std::string::npos) << s.message;
    VolumeLimits bytes;
    bytes.max_payload_bytes = 100000;  // 64*64*93*2 = 761856
    bytes.max_header_bytes = 1000;
    s = loadVolume(dir + "/ct", &v, bytes);
    EXPECT_FALSE(s.ok());
    EXPECT_NE(s.message.find("more than the limit of 100000 bytes"), std::string::npos) << s.message;
    s = loadVolume(dir + "/multiframe.dcm", &v, bytes);  // the file itself is over the cap
    EXPECT_FALSE(s.ok());
    EXPECT_NE(s.message.find(": file: 767"), std::string::npos) << s.message;
    VolumeSelection select;
    select.array = "density";
    s = loadVolume(dir + "/ct", &v, {}, nullptr, select);
    EXPECT_FALSE(s.ok());
    EXPECT_NE(s.message.find("--array"), std::string::npos) << s.message;
}

TEST(VolumeDicom, OneSliceAndEmptyDirectoriesAreRefused) {
    IBVR_REQUIRE_DICOM(dir);
    const std::string one = fs::directory_iterator(dir + "/bad_missing")->path().string();
    std::unique_ptr<Volume> v;
    Status s = loadVolume(one, &v);
    EXPECT_FALSE(s.ok());
    EXPECT_NE(s.message.find(one + ": series: one slice"), std::string::npos) << s.message;
    const std::string empty = ibvr::test::makeTempDir("dicom_empty");
    ibvr::test::writeFileBytes(empty + "/README", "nothing here\n");
    s = loadVolume(empty, &v);
    EXPECT_FALSE(s.ok());
    EXPECT_NE(s.message.find(empty + ": directory: no DICOM image files (1 files, 1 of them skipped"),
              std::string::npos)
        << s.message;
}

// ---- The planner on frame records (no files) ------------------------------------------------------

DicomFrame frame(const std::string& file, double x, double y, double z) {
    DicomFrame f;
    f.file = file;
    f.rows = 4;
    f.columns = 3;
    f.bits_allocated = 16;
    f.bits_stored = 16;
    f.high_bit = 15;
    f.pixel_representation = 1;
    f.photometric = "MONOCHROME2";
    f.have_position = f.have_orientation = f.have_spacing = true;
    f.position = {x, y, z};
    f.orientation = {1, 0, 0, 0, 1, 0};
    f.pixel_spacing = {0.5, 0.25};  // rows 0.5 apart, columns 0.25 apart
    return f;
}

Status plan(const std::vector<DicomFrame>& frames, DicomPlan* out) {
    return detail::planDicomSeries(frames, "series", VolumeLimits{}, out);
}

TEST(VolumeDicomPlan, OrdersByPositionAlongTheNormalNotByName) {
    std::vector<DicomFrame> f = {frame("a", 1, 2, 9), frame("b", 1, 2, 3), frame("c", 1, 2, 6)};
    DicomPlan p;
    ASSERT_TRUE(plan(f, &p).ok());
    EXPECT_EQ(p.order, (std::vector<size_t>{1, 2, 0}));
    EXPECT_EQ(p.layout.file_dims, (std::array<int64_t, 3>{3, 4, 3}));
    EXPECT_EQ(p.layout.step, (std::array<double, 3>{0.25, 0.5, 3}));  // column spacing along a row
    EXPECT_EQ(p.layout.origin, (std::array<double, 3>{1, 2, 3}));
    EXPECT_EQ(p.layout.type, ScalarType::Int16);
}

TEST(VolumeDicomPlan, FlippedAndSagittalOrientationsPlaceEveryVoxel) {
    // Column direction -y: the rows run towards anterior; the normal is -z, so slices sort by -z.
    std::vector<DicomFrame> f = {frame("a", 0, 0, 0), frame("b", 0, 0, -2)};
    for (auto& x : f) x.orientation = {1, 0, 0, 0, -1, 0};
    DicomPlan p;
    ASSERT_TRUE(plan(f, &p).ok());
    EXPECT_EQ(p.order, (std::vector<size_t>{0, 1}));  // along -z: a (0) before b (2)
    EXPECT_EQ(p.layout.world_axis, (std::array<int, 3>{0, 1, 2}));
    EXPECT_EQ(p.layout.step, (std::array<double, 3>{0.25, -0.5, -2}));
    // Sagittal: rows along +y, columns along -z, normal = y x -z = -x.
    std::vector<DicomFrame> s = {frame("a", 5, 0, 0), frame("b", 4, 0, 0), frame("c", 3, 0, 0)};
    for (auto& x : s) x.orientation = {0, 1, 0, 0, 0, -1};
    ASSERT_TRUE(plan(s, &p).ok());
    EXPECT_EQ(p.order, (std::vector<size_t>{0, 1, 2}));
    EXPECT_EQ(p.layout.world_axis, (std::array<int, 3>{1, 2, 0}));
    EXPECT_EQ(p.layout.step, (std::array<double, 3>{0.25, -0.5, -1}));
}

TEST(VolumeDicomPlan, RefusesGapsDuplicatesShearUnevenAndDisagreement) {
    auto expectRefused = [](std::vector<DicomFrame> f, const std::string& text) {
        DicomPlan p;
        const Status s = plan(f, &p);
        EXPECT_FALSE(s.ok()) << text;
        EXPECT_NE(s.message.find(text), std::string::npos) << s.message;
    };
    expectRefused({frame("a", 0, 0, 0), frame("b", 0, 0, 1), frame("c", 0, 0, 3)},
                  "c: ImagePositionPatient: missing slice(s) between b at (0,0,1) and c at (0,0,3)");
    expectRefused({frame("a", 0, 0, 0), frame("b", 0, 0, 1), frame("c", 0, 0, 1)}, "duplicates the position of");
    expectRefused({frame("a", 0, 0, 0), frame("b", 0, 0, 1), frame("c", 0, 0, 2.2)}, "unequal slice spacing");
    expectRefused({frame("a", 0, 0, 0), frame("b", 3, 0, 1)}, "b: ImagePositionPatient: (3,0,1) is not on the line");
    auto rows = std::vector<DicomFrame>{frame("a", 0, 0, 0), frame("b", 0, 0, 1)};
    rows[1].rows = 5;
    expectRefused(rows, "b: Rows: 5 differs from 4 in a");
    auto slope = std::vector<DicomFrame>{frame("a", 0, 0, 0), frame("b", 0, 0, 1)};
    slope[1].slope = 2;
    expectRefused(slope, "b: RescaleSlope:");
    auto hb = std::vector<DicomFrame>{frame("a", 0, 0, 0), frame("b", 0, 0, 1)};
    for (auto& x : hb) x.high_bit = 11;
    expectRefused(hb, "a: HighBit: 11 is not BitsStored - 1");
    auto nearly = std::vector<DicomFrame>{frame("a", 0, 0, 0), frame("b", 0, 0, 1)};
    for (auto& x : nearly) x.orientation = {1, 0, 0, 0, 0.9999, 0.0141};
    expectRefused(nearly, "is oblique");
    expectRefused({frame("a", 0, 0, 0)}, "a: series: one slice");
}

}  // namespace
