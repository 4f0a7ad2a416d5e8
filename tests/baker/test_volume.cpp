// tests/baker/test_volume.cpp: the NRRD reader and writer on files the tests write themselves:
// every type and alias, both byte orders, raw/gzip/ascii, detached headers, line/byte skip, space
// directions (negative and permuted), origins, and each kind of bad input with its message.
#include <ibvr/baker/nrrd_write.h>
#include <ibvr/baker/volume.h>

#include "test_util.h"
#include "volume_test_util.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <memory>
#include <string>

namespace {

using namespace ibvr::baker;
using ibvr::test::compress;
using ibvr::test::valueBytes;

// Voxel value of the test pattern at file index (i, j, k): distinct, signed where the type allows.
double pattern(int64_t i, int64_t j, int64_t k, ScalarType t) {
    double v = double(i + 3 * j + 7 * k);
    switch (t) {
        case ScalarType::Int8:
        case ScalarType::Int16:
        case ScalarType::Int32: return v - 20;
        case ScalarType::Float32:
        case ScalarType::Float64: return v * 0.25 - 3.5;
        default: return v;
    }
}

std::string payload(ScalarType t, bool big, int64_t nx, int64_t ny, int64_t nz) {
    return ibvr::test::typedPayload(t, big, nx, ny, nz,
                                    [t](int64_t i, int64_t j, int64_t k) { return pattern(i, j, k, t); });
}

std::string asciiPayload(ScalarType t, int64_t nx, int64_t ny, int64_t nz) {
    std::string out;
    for (int64_t k = 0; k < nz; ++k)
        for (int64_t j = 0; j < ny; ++j) {
            for (int64_t i = 0; i < nx; ++i) {
                char buf[32];
                std::snprintf(buf, sizeof buf, "%.17g ", pattern(i, j, k, t));
                out += buf;
            }
            out += "\n";
        }
    return out;
}

float at(const Volume& v, int64_t x, int64_t y, int64_t z) {
    float f = 0;
    EXPECT_TRUE(v.readBox(x, y, z, 1, 1, 1, &f).ok());
    return f;
}

class NrrdTest : public ::testing::Test {
protected:
    void SetUp() override { dir = ibvr::test::makeTempDir("nrrd"); }
    std::string write(const std::string& name, const std::string& bytes) {
        std::string p = dir + "/" + name;
        ibvr::test::writeFileBytes(p, bytes);
        return p;
    }
    Status load(const std::string& path, std::unique_ptr<Volume>* v, const VolumeLimits& limits = {}) {
        return loadVolume(path, v, limits);
    }
    // Loads and expects failure with a message naming `path` and `field`.
    void expectError(const std::string& path, const std::string& field, const std::string& problem = "",
                     const VolumeLimits& limits = {}) {
        std::unique_ptr<Volume> v;
        Status s = loadVolume(path, &v, limits);
        ASSERT_FALSE(s.ok()) << path;
        EXPECT_FALSE(v) << "a failed load must not hand out a volume";
        EXPECT_NE(s.message.find(path), std::string::npos) << s.message;
        EXPECT_NE(s.message.find(field), std::string::npos) << "field " << field << " not in: " << s.message;
        if (!problem.empty()) {
            EXPECT_NE(s.message.find(problem), std::string::npos) << problem << " not in: " << s.message;
        }
        EXPECT_EQ(s.message.find('\n'), std::string::npos) << "one line: " << s.message;
    }
    std::string dir;
};

constexpr int64_t kNx = 5, kNy = 4, kNz = 3;

std::string header(const std::string& type, const std::string& encoding, const std::string& endian,
                   const std::string& extra = "") {
    std::string h = "NRRD0004\n# test\ntype: " + type + "\ndimension: 3\nsizes: 5 4 3\nencoding: " + encoding + "\n";
    if (!endian.empty()) h += "endian: " + endian + "\n";
    return h + extra;
}

void expectPattern(const Volume& v, ScalarType t) {
    ASSERT_EQ(v.info().dims[0], kNx);
    ASSERT_EQ(v.info().dims[1], kNy);
    ASSERT_EQ(v.info().dims[2], kNz);
    EXPECT_EQ(v.info().source_type, t);
    for (int64_t k = 0; k < kNz; ++k)
        for (int64_t j = 0; j < kNy; ++j)
            for (int64_t i = 0; i < kNx; ++i) ASSERT_EQ(at(v, i, j, k), float(pattern(i, j, k, t))) << i << j << k;
    EXPECT_EQ(v.info().value_min, float(pattern(0, 0, 0, t)));
    EXPECT_EQ(v.info().value_max, float(pattern(kNx - 1, kNy - 1, kNz - 1, t)));
}

const ScalarType kAllTypes[] = {ScalarType::Int8,  ScalarType::UInt8,  ScalarType::Int16,   ScalarType::UInt16,
                                ScalarType::Int32, ScalarType::UInt32, ScalarType::Float32, ScalarType::Float64};

TEST_F(NrrdTest, EveryTypeEndianAndEncoding) {
    for (ScalarType t : kAllTypes) {
        for (bool big : {false, true}) {
            for (const char* enc : {"raw", "gzip", "ascii"}) {
                std::string body =
                    std::string(enc) == "ascii" ? asciiPayload(t, kNx, kNy, kNz) : payload(t, big, kNx, kNy, kNz);
                if (std::string(enc) == "gzip") body = compress(body);
                std::string p =
                    write(std::string("v_") + scalarTypeName(t) + (big ? "_be" : "_le") + "_" + enc + ".nrrd",
                          header(scalarTypeName(t), enc, big ? "big" : "little") + "\n" + body);
                std::unique_ptr<Volume> v;
                Status s = load(p, &v);
                ASSERT_TRUE(s.ok()) << s.message;
                SCOPED_TRACE(p);
                expectPattern(*v, t);
            }
        }
    }
}

TEST_F(NrrdTest, TypeAliases) {
    const std::pair<const char*, ScalarType> aliases[] = {
        {"uchar", ScalarType::UInt8},   {"unsigned char", ScalarType::UInt8},    {"signed char", ScalarType::Int8},
        {"short", ScalarType::Int16},   {"signed short int", ScalarType::Int16}, {"unsigned short", ScalarType::UInt16},
        {"ushort", ScalarType::UInt16}, {"int32_t", ScalarType::Int32},          {"unsigned int", ScalarType::UInt32},
        {"uint", ScalarType::UInt32},   {"float", ScalarType::Float32},          {"double", ScalarType::Float64},
    };
    for (auto& [alias, t] : aliases) {
        ScalarType parsed;
        ASSERT_TRUE(parseScalarTypeName(alias, &parsed)) << alias;
        EXPECT_EQ(parsed, t) << alias;
        std::string p = write("alias.nrrd", header(alias, "raw", "little") + "\n" + payload(t, false, kNx, kNy, kNz));
        std::unique_ptr<Volume> v;
        ASSERT_TRUE(load(p, &v).ok()) << alias;
        expectPattern(*v, t);
    }
    ScalarType t;
    EXPECT_FALSE(parseScalarTypeName("long long", &t));
    EXPECT_FALSE(parseScalarTypeName("uint64", &t));
}

TEST_F(NrrdTest, Uint8NeedsNoEndianButWiderTypesDo) {
    std::unique_ptr<Volume> v;
    EXPECT_TRUE(
        load(write("u8.nrrd", header("uint8", "raw", "") + "\n" + payload(ScalarType::UInt8, false, kNx, kNy, kNz)), &v)
            .ok());
    expectError(write("s16.nrrd", header("int16", "raw", "") + "\n" + payload(ScalarType::Int16, false, kNx, kNy, kNz)),
                "endian", "missing");
}

TEST_F(NrrdTest, SpacingsWithoutOriginAreCentred) {
    std::string p = write("sp.nrrd", header("uint8", "raw", "", "spacings: 2 0.5 3\n") + "\n" +
                                         payload(ScalarType::UInt8, false, kNx, kNy, kNz));
    std::unique_ptr<Volume> v;
    ASSERT_TRUE(load(p, &v).ok());
    const VolumeInfo& i = v->info();
    EXPECT_DOUBLE_EQ(i.spacing[0], 2);
    EXPECT_DOUBLE_EQ(i.spacing[1], 0.5);
    EXPECT_DOUBLE_EQ(i.spacing[2], 3);
    for (int a = 0; a < 3; ++a) EXPECT_NEAR(i.boxMin()[a] + i.boxMax()[a], 0.0, 1e-12) << "axis " << a;
    EXPECT_DOUBLE_EQ(i.origin[0], -4);  // (5-1)*2/2
}

TEST_F(NrrdTest, NoSpacingAtAllMeansUnitSpacingCentred) {
    std::string p =
        write("nosp.nrrd", header("uint8", "raw", "") + "\n" + payload(ScalarType::UInt8, false, kNx, kNy, kNz));
    std::unique_ptr<Volume> v;
    ASSERT_TRUE(load(p, &v).ok());
    EXPECT_DOUBLE_EQ(v->info().spacing[1], 1);
    EXPECT_DOUBLE_EQ(v->info().origin[1], -1.5);
}

TEST_F(NrrdTest, SpaceDirectionsAndOrigin) {
    std::string p = write("dirs.nrrd", header("uint8", "raw", "",
                                              "space: RAS\nspace directions: (2,0,0) (0,0.5,0) (0,0,3)\n"
                                              "space origin: (10,-20,30.5)\n") +
                                           "\n" + payload(ScalarType::UInt8, false, kNx, kNy, kNz));
    std::unique_ptr<Volume> v;
    ASSERT_TRUE(load(p, &v).ok());
    const VolumeInfo& i = v->info();
    EXPECT_DOUBLE_EQ(i.origin[0], 10);
    EXPECT_DOUBLE_EQ(i.origin[1], -20);
    EXPECT_DOUBLE_EQ(i.origin[2], 30.5);
    EXPECT_DOUBLE_EQ(i.spacing[0], 2);
    EXPECT_DOUBLE_EQ(i.spacing[1], 0.5);
    EXPECT_DOUBLE_EQ(i.spacing[2], 3);
    expectPattern(*v, ScalarType::UInt8);
}

// A negative direction flips the axis: every file voxel keeps its world position, spacing > 0.
TEST_F(NrrdTest, NegativeDirectionFlipsAxisKeepingWorldPositions) {
    const double o[3] = {1, 2, 3};
    const double d[3] = {-2, 0.5, -3};
    std::string p = write("neg.nrrd", header("int16", "raw", "little",
                                             "space dimension: 3\nspace directions: (-2,0,0) (0,0.5,0) (0,0,-3)\n"
                                             "space origin: (1,2,3)\n") +
                                          "\n" + payload(ScalarType::Int16, false, kNx, kNy, kNz));
    std::unique_ptr<Volume> v;
    ASSERT_TRUE(load(p, &v).ok());
    const VolumeInfo& info = v->info();
    for (int a = 0; a < 3; ++a) EXPECT_GT(info.spacing[a], 0);
    EXPECT_DOUBLE_EQ(info.origin[0], 1 - 2 * 4);
    EXPECT_DOUBLE_EQ(info.origin[2], 3 - 3 * 2);
    for (int64_t k = 0; k < kNz; ++k)
        for (int64_t j = 0; j < kNy; ++j)
            for (int64_t i = 0; i < kNx; ++i) {
                // World position of file voxel (i,j,k), then the output voxel sitting there.
                double w[3] = {o[0] + i * d[0], o[1] + j * d[1], o[2] + k * d[2]};
                int64_t idx[3];
                for (int a = 0; a < 3; ++a) {
                    double f = (w[a] - info.origin[a]) / info.spacing[a];
                    idx[a] = std::llround(f);
                    ASSERT_NEAR(f, double(idx[a]), 1e-9);
                }
                ASSERT_EQ(at(*v, idx[0], idx[1], idx[2]), float(pattern(i, j, k, ScalarType::Int16)));
            }
}

TEST_F(NrrdTest, PermutedAxes) {
    // File axis 0 runs along world y, axis 1 along world z, axis 2 along world x.
    std::string p = write(
        "perm.nrrd", header("uint8", "raw", "", "space directions: (0,1,0) (0,0,2) (3,0,0)\nspace origin: (0,0,0)\n") +
                         "\n" + payload(ScalarType::UInt8, false, kNx, kNy, kNz));
    std::unique_ptr<Volume> v;
    ASSERT_TRUE(load(p, &v).ok());
    const VolumeInfo& i = v->info();
    EXPECT_EQ(i.dims[0], kNz);
    EXPECT_EQ(i.dims[1], kNx);
    EXPECT_EQ(i.dims[2], kNy);
    EXPECT_DOUBLE_EQ(i.spacing[0], 3);
    EXPECT_DOUBLE_EQ(i.spacing[1], 1);
    EXPECT_DOUBLE_EQ(i.spacing[2], 2);
    for (int64_t k = 0; k < kNz; ++k)
        for (int64_t j = 0; j < kNy; ++j)
            for (int64_t a = 0; a < kNx; ++a) ASSERT_EQ(at(*v, k, a, j), float(pattern(a, j, k, ScalarType::UInt8)));
}

TEST_F(NrrdTest, DetachedHeaderRawAndGzip) {
    std::string raw = payload(ScalarType::UInt16, true, kNx, kNy, kNz);
    write("data.raw", raw);
    write("data.raw.gz", compress(raw));
    for (const char* spec : {"data.raw", "./data.raw"}) {
        std::string p = write("det.nhdr", header("uint16", "raw", "big", std::string("data file: ") + spec + "\n"));
        std::unique_ptr<Volume> v;
        Status s = load(p, &v);
        ASSERT_TRUE(s.ok()) << s.message;
        expectPattern(*v, ScalarType::UInt16);
    }
    std::string p = write("detgz.nhdr", header("uint16", "gzip", "big", "datafile: data.raw.gz\n"));
    std::unique_ptr<Volume> v;
    Status s = load(p, &v);
    ASSERT_TRUE(s.ok()) << s.message;
    expectPattern(*v, ScalarType::UInt16);
}

TEST_F(NrrdTest, DetachedDataFileMustBeBesideTheHeader) {
    std::filesystem::create_directories(dir + "/sub");
    std::string raw = payload(ScalarType::UInt8, false, kNx, kNy, kNz);
    write("sub/inner.raw", raw);
    write("beside.raw", raw);
    std::string sub = write("sub.nhdr", header("uint8", "raw", "", "data file: sub/inner.raw\n"));
    std::string up = write("sub/up.nhdr", header("uint8", "raw", "", "data file: ../beside.raw\n"));
    std::string abs = write("abs.nhdr", header("uint8", "raw", "", "data file: " + dir + "/beside.raw\n"));
    for (const std::string& p : {sub, up, abs}) expectError(p, "data file", "not a file beside the header");
    VolumeLimits remote;
    remote.allow_remote_data_files = true;
    for (const std::string& p : {sub, up, abs}) {
        std::unique_ptr<Volume> v;
        Status s = loadVolume(p, &v, remote);
        ASSERT_TRUE(s.ok()) << s.message;
        expectPattern(*v, ScalarType::UInt8);
    }
}

TEST_F(NrrdTest, MissingDataFile) {
    expectError(write("missing.nhdr", header("uint8", "raw", "", "data file: nothere.raw\n")), "data file", "missing");
    expectError(write("nodata.nhdr", header("uint8", "raw", "")), "data file", "missing");
}

TEST_F(NrrdTest, LineSkipAndByteSkip) {
    std::string raw = payload(ScalarType::Int16, false, kNx, kNy, kNz);
    write("skip.raw", "line one\nline two\nXYZ" + raw);
    std::string p =
        write("skip.nhdr", header("int16", "raw", "little", "data file: skip.raw\nline skip: 2\nbyte skip: 3\n"));
    std::unique_ptr<Volume> v;
    Status s = load(p, &v);
    ASSERT_TRUE(s.ok()) << s.message;
    expectPattern(*v, ScalarType::Int16);

    // byte skip -1: the data are the last bytes of the file, whatever precedes them.
    write("tail.raw", std::string(37, 'q') + raw);
    p = write("tail.nhdr", header("int16", "raw", "little", "data file: tail.raw\nbyte skip: -1\n"));
    s = load(p, &v);
    ASSERT_TRUE(s.ok()) << s.message;
    expectPattern(*v, ScalarType::Int16);

    // With gzip, byte skip applies to the decompressed stream (teem's rule); -1 is refused.
    write("skip.gz", compress(std::string(5, 'z') + raw));
    p = write("skipgz.nhdr", header("int16", "gzip", "little", "data file: skip.gz\nbyte skip: 5\n"));
    s = load(p, &v);
    ASSERT_TRUE(s.ok()) << s.message;
    expectPattern(*v, ScalarType::Int16);
    expectError(write("gzm1.nhdr", header("int16", "gzip", "little", "data file: skip.gz\nbyte skip: -1\n")),
                "byte skip");
}

TEST_F(NrrdTest, ErrorsNameFileFieldAndProblem) {
    const std::string good = payload(ScalarType::UInt8, false, kNx, kNy, kNz);
    expectError(write("short.nrrd", header("uint8", "raw", "") + "\n" + good.substr(0, good.size() - 1)), "data",
                "size mismatch");
    expectError(write("long.nrrd", header("uint8", "raw", "") + "\n" + good + "x"), "data", "size mismatch");
    // Regression: extra ascii values within the reader's read-ahead went unnoticed (the end check
    // started a fresh reader after the first had buffered them).
    expectError(write("longtxt.nrrd",
                      header("uint8", "ascii", "") + "\n" + asciiPayload(ScalarType::UInt8, kNx, kNy, kNz) + " 7\n"),
                "data (ascii)", "more than");
    expectError(write("type.nrrd", header("quaternion", "raw", "") + "\n" + good), "type", "unknown type");
    expectError(write("type64.nrrd", header("int64", "raw", "little") + "\n" + good), "type", "64-bit");
    std::string gz = compress(good);
    expectError(write("trunc.nrrd", header("uint8", "gzip", "") + "\n" + gz.substr(0, gz.size() / 2)), "gzip",
                "truncated");
    std::string bad = gz;
    bad[bad.size() / 2] = char(bad[bad.size() / 2] ^ 0x55);
    bad[bad.size() / 2 + 1] = char(bad[bad.size() / 2 + 1] ^ 0x55);
    {
        std::unique_ptr<Volume> v;
        Status s = load(write("corrupt.nrrd", header("uint8", "gzip", "") + "\n" + bad), &v);
        EXPECT_FALSE(s.ok());
        EXPECT_NE(s.message.find("gzip"), std::string::npos) << s.message;
    }
    expectError(write("gzshort.nrrd", header("uint8", "gzip", "") + "\n" + compress(good.substr(1))), "gzip",
                "size mismatch");
    // Headers that promise more than their data can hold are refused before the grid is allocated
    // (4 GiB of float here): raw by the bytes left, gzip by deflate's 1032:1, ascii by 2 bytes a value.
    const std::string big = "NRRD0004\ntype: float\ndimension: 3\nsizes: 1024 1024 1024\nendian: little\nencoding: ";
    expectError(write("bigraw.nrrd", big + "raw\n\n" + good), "data", "size mismatch: the data holds 60 bytes but");
    expectError(write("biggz.nrrd", big + "gzip\n\n" + gz), "data (gzip)", "size mismatch: the data holds at most");
    expectError(write("bigtxt.nrrd", big + "ascii\n\n1 2 3\n"), "data (ascii)", "as ascii needs at least 2147483647");
    expectError(write("enc.nrrd", header("uint8", "bzip2", "") + "\n" + good), "encoding", "not supported");
    expectError(write("dim.nrrd", "NRRD0004\ntype: uint8\ndimension: 4\nsizes: 1 5 4 3\nencoding: raw\n\n" + good),
                "dimension");
    expectError(write("sizes.nrrd", "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 5 4\nencoding: raw\n\n" + good),
                "sizes");
    expectError(write("nosize.nrrd", "NRRD0004\ntype: uint8\ndimension: 3\nencoding: raw\n\n" + good), "sizes",
                "missing");
    expectError(write("dup.nrrd", header("uint8", "raw", "", "type: uint8\n") + "\n" + good), "type", "twice");
    expectError(write("magic.nrrd", "NRRD0009\n" + header("uint8", "raw", "").substr(9) + "\n" + good), "magic");
    expectError(
        write("rot.nrrd", header("uint8", "raw", "", "space directions: (1,1,0) (0,1,0) (0,0,1)\n") + "\n" + good),
        "space directions", "not axis-aligned");
    expectError(
        write("same.nrrd", header("uint8", "raw", "", "space directions: (1,0,0) (2,0,0) (0,0,1)\n") + "\n" + good),
        "space directions", "two axes");
    expectError(
        write("none.nrrd", header("uint8", "raw", "", "space directions: none (0,1,0) (0,0,1)\n") + "\n" + good),
        "space directions", "none");
    expectError(write("zero.nrrd", header("uint8", "raw", "", "spacings: 1 0 1\n") + "\n" + good), "spacings", "zero");
    expectError(write("nan.nrrd", header("uint8", "raw", "", "spacings: 1 nan 1\n") + "\n" + good), "spacings");
    expectError(write("origin.nrrd", header("uint8", "raw", "", "space origin: (1,2)\n") + "\n" + good),
                "space origin");
    expectError(write("garbage.nrrd", header("uint8", "raw", "", "this is not a field\n") + "\n" + good),
                "header line");
    // Float data with a NaN: refused, naming the voxel.
    std::string fl = payload(ScalarType::Float32, false, kNx, kNy, kNz);
    float qnan = std::nanf("");
    std::memcpy(fl.data() + 4 * 7, &qnan, 4);
    expectError(write("nanvox.nrrd", header("float", "raw", "little") + "\n" + fl), "data", "NaN");
}

TEST_F(NrrdTest, AbsurdAndOverflowingDimsAreRefusedBeforeAllocating) {
    const std::string tail = "encoding: raw\n\n";
    expectError(write("huge.nrrd", "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 100000 100000 100000\n" + tail),
                "sizes", "limit");
    VolumeLimits loose;
    loose.max_dim = int64_t(1) << 62;
    loose.max_voxels = ~uint64_t(0);
    expectError(
        write("ovf.nrrd",
              "NRRD0004\ntype: double\ndimension: 3\nsizes: 4294967296 4294967296 4294967296\nendian: little\n" + tail),
        "sizes", "overflow", loose);
    expectError(write("many.nrrd", "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 30000 30000 30000\n" + tail), "sizes",
                "voxels");
    expectError(write("neg.nrrd", "NRRD0004\ntype: uint8\ndimension: 3\nsizes: -5 4 3\n" + tail), "sizes");
    expectError(write("one.nrrd", "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 5 4 1\n" + tail), "sizes", "at least 2");
    expectError(
        write("bigint.nrrd", "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 99999999999999999999999 4 3\n" + tail),
        "sizes", "not an integer");
}

TEST_F(NrrdTest, HeaderLengthIsCapped) {
    VolumeLimits small;
    small.max_header_bytes = 256;
    std::string h = header("uint8", "raw", "");
    for (int i = 0; i < 40; ++i) h += "# padding comment line\n";
    expectError(write("longhdr.nrrd", h + "\n" + payload(ScalarType::UInt8, false, kNx, kNy, kNz)), "header", "limit",
                small);
    // A header without an end and no data, longer than the limit.
    expectError(write("endless.nrrd", "NRRD0004\n" + std::string(5000, 'a')), "header", "limit", small);
}

TEST_F(NrrdTest, WriterRoundTripsWithPlacement) {
    VolumeInfo info;
    info.dims = {6, 5, 4};
    info.spacing = {0.5, 1.25, 2};
    info.origin = {-1, 2.5, 7};
    info.source_type = ScalarType::Int16;
    std::vector<float> vox(6 * 5 * 4);
    for (size_t i = 0; i < vox.size(); ++i) vox[i] = float(int(i * 37 % 1000) - 500);
    info.value_min = -500;
    info.value_max = 499;
    MemoryVolume mem(info, vox);
    for (bool gz : {true, false}) {
        for (bool big : {false, true}) {
            NrrdWriteOptions o;
            o.gzip = gz;
            o.big_endian = big;
            o.comment = "round\ntrip";
            std::string p = dir + "/rt.nrrd";
            ASSERT_TRUE(writeNrrd(p, mem, o).ok());
            std::unique_ptr<Volume> v;
            Status s = load(p, &v);
            ASSERT_TRUE(s.ok()) << s.message;
            const VolumeInfo& r = v->info();
            EXPECT_EQ(r.dims, info.dims);
            EXPECT_EQ(r.spacing, info.spacing);
            EXPECT_EQ(r.origin, info.origin);
            EXPECT_EQ(r.source_type, ScalarType::Int16);
            std::vector<float> got(vox.size());
            ASSERT_TRUE(v->readBox(0, 0, 0, r.dims[0], r.dims[1], r.dims[2], got.data()).ok());
            EXPECT_EQ(got, vox);
        }
    }
    // Conversion to a narrower type rounds to nearest and clamps.
    NrrdWriteOptions u8;
    u8.use_source_type = false;
    u8.type = ScalarType::UInt8;
    ASSERT_TRUE(writeNrrd(dir + "/u8.nrrd", mem, u8).ok());
    std::unique_ptr<Volume> v;
    ASSERT_TRUE(load(dir + "/u8.nrrd", &v).ok());
    EXPECT_EQ(v->info().value_min, 0);
    EXPECT_EQ(v->info().value_max, 255);
    // Nothing but the output is left in the directory (the temporary file was renamed).
    int files = 0;
    for (auto& e : std::filesystem::directory_iterator(dir))
        files += e.path().string().find(".tmp") == std::string::npos ? 1 : 100;
    EXPECT_EQ(files, 2);
}

TEST_F(NrrdTest, WriteFailureLeavesNothing) {
    VolumeInfo info;
    info.dims = {2, 2, 2};
    MemoryVolume mem(info, std::vector<float>(8, 1.f));
    Status s = writeNrrd(dir + "/no/such/dir/x.nrrd", mem);
    EXPECT_FALSE(s.ok());
    EXPECT_NE(s.message.find("x.nrrd"), std::string::npos) << s.message;
}

TEST_F(NrrdTest, ParseFromMemory) {
    std::string bytes =
        header("uint8", "gzip", "", "space directions: (1,0,0) (0,1,0) (0,0,1)\nspace origin: (0,0,0)\n") + "\n" +
        compress(payload(ScalarType::UInt8, false, kNx, kNy, kNz));
    std::unique_ptr<Volume> v;
    Status s = parseVolumeFromMemory(bytes.data(), bytes.size(), "mem", VolumeFormat::Auto, &v);
    ASSERT_TRUE(s.ok()) << s.message;
    expectPattern(*v, ScalarType::UInt8);
    std::string det = header("uint8", "raw", "", "data file: x.raw\n");
    s = parseVolumeFromMemory(det.data(), det.size(), "mem", VolumeFormat::Nrrd, &v);
    EXPECT_FALSE(s.ok());
    EXPECT_NE(s.message.find("mem: data file"), std::string::npos) << s.message;
    EXPECT_FALSE(parseVolumeFromMemory("hello", 5, "mem", VolumeFormat::Auto, &v).ok());
}

TEST_F(NrrdTest, ReadBoxCopiesSubBoxes) {
    std::string p =
        write("box.nrrd", header("uint8", "raw", "") + "\n" + payload(ScalarType::UInt8, false, kNx, kNy, kNz));
    std::unique_ptr<Volume> v;
    ASSERT_TRUE(load(p, &v).ok());
    std::vector<float> box(3 * 2 * 2);
    EXPECT_TRUE(v->readBox(1, 2, 1, 3, 2, 2, box.data()).ok());
    size_t n = 0;
    for (int k = 1; k < 3; ++k)
        for (int j = 2; j < 4; ++j)
            for (int i = 1; i < 4; ++i) EXPECT_EQ(box[n++], float(pattern(i, j, k, ScalarType::UInt8)));
    EXPECT_THROW(v->readBox(3, 0, 0, 3, 1, 1, box.data()), std::out_of_range);
}

TEST_F(NrrdTest, UnknownFormatAndMissingFile) {
    expectError(write("x.dat", "just some bytes that are no volume"), "format");
    std::unique_ptr<Volume> v;
    Status s = loadVolume(dir + "/absent.nrrd", &v);
    EXPECT_FALSE(s.ok());
    EXPECT_NE(s.message.find("absent.nrrd"), std::string::npos);
}

}  // namespace
