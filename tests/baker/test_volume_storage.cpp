// tests/baker/test_volume_storage.cpp: where voxels live (volume.h, "Storage"; scratch.h). A mapped
// file and a decoded scratch copy must read exactly what the float decoder reads, for every type,
// byte order, flip and permutation; scratch files leave nothing on disk; the hostile cases of issue
// 18 (a data file shorter than its sizes, a file truncated while mapped, a full disk while the
// cache fills) are errors, never crashes; the ray caster's 16-bit bricks and its scratch-file bricks
// render what its float bricks render.
#include <ibvr/baker/raycast.h>
#include <ibvr/baker/scratch.h>
#include <ibvr/baker/volume.h>

#include "test_util.h"
#include "volume_test_util.h"

#include <gtest/gtest.h>

#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <csignal>
#include <filesystem>
#include <memory>
#include <string>

namespace {

using namespace ibvr::baker;
using ibvr::test::allVoxels;
using ibvr::test::compress;
using ibvr::test::valueBytes;

// Restores the process-wide scratch settings after a test changes them.
struct ScratchGuard {
    ScratchOptions saved = scratchOptions();
    ~ScratchGuard() {
        setScratchOptions(saved);
        setScratchReporter(nullptr);
    }
};

size_t entriesIn(const std::string& dir) {
    size_t n = 0;
    for (const auto& e : std::filesystem::directory_iterator(dir)) {
        (void)e;
        ++n;
    }
    return n;
}

double value(int64_t i, int64_t j, int64_t k, ScalarType t) {
    const double v = double((i * 7 + j * 13 + k * 29) % 61);
    switch (t) {
        case ScalarType::Int8:
        case ScalarType::Int16:
        case ScalarType::Int32: return v - 30;
        case ScalarType::Float32:
        case ScalarType::Float64: return v * 0.5 - 7.25;
        default: return v;
    }
}

std::string payload(ScalarType t, bool big, const std::array<int64_t, 3>& d) {
    return ibvr::test::typedPayload(t, big, d[0], d[1], d[2],
                                    [t](int64_t i, int64_t j, int64_t k) { return value(i, j, k, t); });
}

struct Case {
    ScalarType type;
    bool big;
    const char* directions;  // NRRD space directions, or "" for spacings
};

std::string header(const Case& c, const std::array<int64_t, 3>& d, const std::string& encoding,
                   const std::string& data_file) {
    std::string h = "NRRD0004\ntype: " + std::string(scalarTypeName(c.type)) +
                    "\ndimension: 3\nsizes: " + std::to_string(d[0]) + " " + std::to_string(d[1]) + " " +
                    std::to_string(d[2]) + "\n";
    if (*c.directions)
        h += "space dimension: 3\nspace directions: " + std::string(c.directions) + "\nspace origin: (1,2,3)\n";
    else
        h += "spacings: 0.5 1 2\n";
    h += std::string("endian: ") + (c.big ? "big" : "little") + "\nencoding: " + encoding + "\n";
    if (!data_file.empty()) h += "data file: " + data_file + "\n";
    return h;
}

class VolumeStorageTest : public ::testing::Test {
protected:
    void SetUp() override { dir = ibvr::test::makeTempDir("storage"); }
    std::string write(const std::string& name, const std::string& bytes) {
        const std::string p = dir + "/" + name;
        ibvr::test::writeFileBytes(p, bytes);
        return p;
    }
    std::string dir;
    ScratchGuard guard;
};

const Case kCases[] = {
    {ScalarType::UInt8, false, ""},
    {ScalarType::Int8, false, "(-0.5,0,0) (0,1,0) (0,0,2)"},
    {ScalarType::Int16, true, "(0,1,0) (0,0,-2) (0.5,0,0)"},
    {ScalarType::UInt16, false, "(0,0,2) (-0.5,0,0) (0,-1,0)"},
    {ScalarType::Int32, true, ""},
    {ScalarType::UInt32, false, "(0,-1,0) (0.5,0,0) (0,0,2)"},
    {ScalarType::Float32, true, "(0,0,-2) (0,1,0) (-0.5,0,0)"},
    {ScalarType::Float64, false, "(0.5,0,0) (0,0,2) (0,1,0)"},
};

// The same file read three ways: mapped (raw data file), decoded (gzip data file), and by the
// float decoder (the attached form parsed from memory) gives the same info and voxels.
TEST_F(VolumeStorageTest, MappedAndDecodedReadWhatTheDecoderReads) {
    const std::array<int64_t, 3> d{5, 4, 3};
    for (const Case& c : kCases) {
        SCOPED_TRACE(std::string(scalarTypeName(c.type)) + (c.big ? " big " : " little ") + c.directions);
        const std::string raw = payload(c.type, c.big, d);
        std::unique_ptr<Volume> reference, mapped, decoded;
        const std::string attached = header(c, d, "raw", "") + "\n" + raw;
        ASSERT_TRUE(
            parseVolumeFromMemory(attached.data(), attached.size(), "mem", VolumeFormat::Nrrd, &reference).ok());
        EXPECT_EQ(reference->info().storage, VolumeStorage::Memory);

        write("m.raw", raw);
        const std::string mh = write("m.nhdr", header(c, d, "raw", "m.raw"));
        Status s = loadVolume(mh, &mapped);
        ASSERT_TRUE(s.ok()) << s.message;
        EXPECT_EQ(mapped->info().storage, VolumeStorage::Mapped);

        write("g.raw.gz", compress(raw));
        const std::string gh = write("g.nhdr", header(c, d, "gzip", "g.raw.gz"));
        s = loadVolume(gh, &decoded);
        ASSERT_TRUE(s.ok()) << s.message;
        EXPECT_EQ(decoded->info().storage, VolumeStorage::DecodedMemory);

        for (const Volume* v : {mapped.get(), decoded.get()}) {
            EXPECT_EQ(v->info().dims, reference->info().dims);
            EXPECT_EQ(v->info().spacing, reference->info().spacing);
            EXPECT_EQ(v->info().origin, reference->info().origin);
            EXPECT_EQ(v->info().value_min, reference->info().value_min);
            EXPECT_EQ(v->info().value_max, reference->info().value_max);
            EXPECT_EQ(allVoxels(*v), allVoxels(*reference));
            // A box off the corner reads the same values as the whole grid does there.
            const auto& rd = v->info().dims;
            std::vector<float> box(size_t(2 * 2 * 2)), all = allVoxels(*v);
            ASSERT_TRUE(v->readBox(rd[0] - 2, rd[1] - 2, rd[2] - 2, 2, 2, 2, box.data()).ok());
            EXPECT_EQ(box[7], all.back());
        }
    }
}

TEST_F(VolumeStorageTest, NiftiScaleIsAppliedToMappedVoxels) {
    ibvr::test::NiftiHeader n;  // 4x3x2
    n.datatype = 4;             // int16
    n.bitpix = 16;
    n.scl_slope = 0.5f;
    n.scl_inter = -3.0f;
    n.magic = "ni1";  // a .hdr/.img pair: the .img is mapped
    n.vox_offset = 0;
    std::string body;
    for (int i = 0; i < 24; ++i) body += valueBytes(int16_t(i * 3 - 10), false);
    const std::string path = write("s.hdr", n.bytes(false).substr(0, 348));
    write("s.img", body);
    std::unique_ptr<Volume> v;
    Status s = loadVolume(path, &v);
    ASSERT_TRUE(s.ok()) << s.message;
    EXPECT_EQ(v->info().storage, VolumeStorage::Mapped);
    const std::vector<float> all = allVoxels(*v);
    for (int i = 0; i < 24; ++i) EXPECT_FLOAT_EQ(all[size_t(i)], 0.5f * float(i * 3 - 10) - 3.0f) << i;
    EXPECT_FLOAT_EQ(float(v->info().value_min), 0.5f * -10 - 3);
}

// Past ScratchOptions::memory_limit the decoded payload is a file in the scratch directory, which
// is unlinked from the start: the directory stays empty while the volume lives and after.
TEST_F(VolumeStorageTest, LargeDecodedPayloadGoesToAnUnlinkedScratchFile) {
    const std::string scratch = dir + "/scratch";
    std::filesystem::create_directories(scratch);
    setScratchOptions({scratch, 0});
    std::vector<std::string> lines;
    setScratchReporter([&](const std::string& l) { lines.push_back(l); });
    const std::array<int64_t, 3> d{16, 9, 7};
    const Case c{ScalarType::Int16, true, "(0,1,0) (0,0,-2) (0.5,0,0)"};
    const std::string raw = payload(c.type, c.big, d);
    write("g.raw.gz", compress(raw));
    const std::string gh = write("g.nhdr", header(c, d, "gzip", "g.raw.gz"));
    {
        std::unique_ptr<Volume> v, reference;
        Status s = loadVolume(gh, &v);
        ASSERT_TRUE(s.ok()) << s.message;
        EXPECT_EQ(v->info().storage, VolumeStorage::DecodedFile);
        EXPECT_EQ(entriesIn(scratch), 0u) << "a scratch file must have no name";
        ASSERT_EQ(lines.size(), 1u);
        EXPECT_NE(lines[0].find(scratch), std::string::npos) << lines[0];
        EXPECT_NE(lines[0].find("g.raw.gz"), std::string::npos) << lines[0];
        const std::string attached = header(c, d, "raw", "") + "\n" + raw;
        ASSERT_TRUE(parseVolumeFromMemory(attached.data(), attached.size(), "m", VolumeFormat::Nrrd, &reference).ok());
        EXPECT_EQ(allVoxels(*v), allVoxels(*reference));
    }
    EXPECT_EQ(entriesIn(scratch), 0u);
}

TEST_F(VolumeStorageTest, MissingScratchDirectoryIsAnErrorNamingIt) {
    setScratchOptions({dir + "/no/such/dir", 0});
    const std::array<int64_t, 3> d{4, 4, 4};
    const Case c{ScalarType::UInt8, false, ""};
    write("g.raw.gz", compress(payload(c.type, c.big, d)));
    const std::string gh = write("g.nhdr", header(c, d, "gzip", "g.raw.gz"));
    std::unique_ptr<Volume> v;
    const Status s = loadVolume(gh, &v);
    ASSERT_FALSE(s.ok());
    EXPECT_FALSE(v);
    EXPECT_NE(s.message.find(dir + "/no/such/dir"), std::string::npos) << s.message;
    EXPECT_NE(s.message.find("g.raw.gz"), std::string::npos) << s.message;
}

// A full disk (here: a file-size limit, which fails the same reservation) while the cache fills is
// one clear error; in a child process, so the limit does not touch the rest of the suite.
TEST_F(VolumeStorageTest, FullDiskWhileFillingTheCacheIsAnError) {
    const std::string scratch = dir + "/scratch";
    std::filesystem::create_directories(scratch);
    const std::array<int64_t, 3> d{64, 64, 64};
    const Case c{ScalarType::UInt16, false, ""};
    write("g.raw.gz", compress(payload(c.type, c.big, d)));
    const std::string gh = write("g.nhdr", header(c, d, "gzip", "g.raw.gz"));
    const pid_t pid = fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
        std::signal(SIGXFSZ, SIG_IGN);
        struct rlimit rl {
            64 << 10, 64 << 10
        };
        if (setrlimit(RLIMIT_FSIZE, &rl) != 0) _exit(3);
        setScratchOptions({scratch, 0});
        std::unique_ptr<Volume> v;
        const Status s = loadVolume(gh, &v);
        const bool named = s.message.find(scratch) != std::string::npos &&
                           s.message.find("cannot reserve") != std::string::npos &&
                           s.message.find("g.raw.gz") != std::string::npos;
        _exit(!s.ok() && !v && named ? 0 : 1);
    }
    int status = 0;
    ASSERT_EQ(waitpid(pid, &status, 0), pid);
    ASSERT_TRUE(WIFEXITED(status)) << "the child crashed (signal " << WTERMSIG(status) << ")";
    EXPECT_EQ(WEXITSTATUS(status), 0);
    EXPECT_EQ(entriesIn(scratch), 0u);
}

TEST_F(VolumeStorageTest, DataFileShorterThanItsSizesIsRefused) {
    const std::array<int64_t, 3> d{8, 8, 8};
    const Case c{ScalarType::Int16, false, ""};
    write("s.raw", payload(c.type, c.big, d).substr(0, 1000));
    const std::string h = write("s.nhdr", header(c, d, "raw", "s.raw"));
    std::unique_ptr<Volume> v;
    const Status s = loadVolume(h, &v);
    ASSERT_FALSE(s.ok());
    EXPECT_FALSE(v);
    EXPECT_NE(s.message.find("s.raw"), std::string::npos) << s.message;
    EXPECT_NE(s.message.find("size mismatch: the data holds 1000 bytes"), std::string::npos) << s.message;
}

// The 2^31-voxel limit is gone for volumes in files: a header of 2^32 voxels over a short file is
// refused for its size, not for its voxel count. In memory, the float limit stays.
TEST_F(VolumeStorageTest, NoVoxelLimitForFilesOnlyForMemory) {
    const std::array<int64_t, 3> d{4096, 4096, 256};
    const Case c{ScalarType::UInt8, false, ""};
    write("big.raw", std::string(100, '\0'));
    const std::string h = write("big.nhdr", header(c, d, "raw", "big.raw"));
    std::unique_ptr<Volume> v;
    Status s = loadVolume(h, &v);
    ASSERT_FALSE(s.ok());
    EXPECT_NE(s.message.find("size mismatch"), std::string::npos) << s.message;
    EXPECT_EQ(s.message.find("limit"), std::string::npos) << s.message;
    const std::string attached = header(c, d, "raw", "") + "\n" + std::string(100, '\0');
    s = parseVolumeFromMemory(attached.data(), attached.size(), "mem", VolumeFormat::Nrrd, &v);
    ASSERT_FALSE(s.ok());
    EXPECT_NE(s.message.find("limit"), std::string::npos) << s.message;
}

// A mapped file truncated under the reader: readBox returns an error naming the data file (the
// SIGBUS is caught), and so does everything built on it; the process goes on.
TEST_F(VolumeStorageTest, FileTruncatedWhileMappedIsAnErrorNotACrash) {
    const std::array<int64_t, 3> d{64, 64, 64};
    const Case c{ScalarType::UInt8, false, ""};
    const std::string data = write("t.raw", payload(c.type, c.big, d));
    const std::string h = write("t.nhdr", header(c, d, "raw", "t.raw"));
    std::unique_ptr<Volume> v;
    ASSERT_TRUE(loadVolume(h, &v).ok());
    ASSERT_EQ(v->info().storage, VolumeStorage::Mapped);
    ASSERT_EQ(::truncate(data.c_str(), 0), 0);
    std::vector<float> plane(64 * 64);
    Status s = v->readBox(0, 0, 40, 64, 64, 1, plane.data());
    ASSERT_FALSE(s.ok());
    EXPECT_NE(s.message.find("t.raw"), std::string::npos) << s.message;
    EXPECT_NE(s.message.find("SIGBUS"), std::string::npos) << s.message;
    TransferFunction tf;
    tf.name = "ramp";
    tf.color = {{0, 1, 1, 1}, {60, 1, 1, 1}};
    tf.opacity = {{0, 0}, {60, 1}};
    std::unique_ptr<RayCaster> rc;
    s = RayCaster::create(*v, tf, {}, &rc);
    ASSERT_FALSE(s.ok());
    EXPECT_NE(s.message.find("t.raw"), std::string::npos) << s.message;
    // Another SIGBUS-free read still works on a volume that was not truncated.
    write("u.raw", payload(c.type, c.big, d));
    const std::string h2 = write("u.nhdr", header(c, d, "raw", "u.raw"));
    ASSERT_TRUE(loadVolume(h2, &v).ok());
    EXPECT_TRUE(v->readBox(0, 0, 40, 64, 64, 1, plane.data()).ok());
}

// ---- The ray caster's bricks ----------------------------------------------------------------------

MemoryVolume integerVolume(ScalarType declared, double top = 900) {
    VolumeInfo info;
    info.dims = {37, 29, 23};
    info.spacing = {1, 1.25, 0.75};
    info.source_type = declared;
    info.source = "phantom";
    std::vector<float> vox(size_t(info.voxelCount()));
    size_t n = 0;
    for (int64_t k = 0; k < info.dims[2]; ++k)
        for (int64_t j = 0; j < info.dims[1]; ++j)
            for (int64_t i = 0; i < info.dims[0]; ++i) {
                const double r = std::hypot(double(i) - 18, double(j) - 14, double(k) - 11);
                vox[n++] = float(std::max(0.0, std::round(top - top / 15 * r)));
            }
    info.value_min = 0;
    info.value_max = top;
    return MemoryVolume(info, std::move(vox));
}

TransferFunction rampTf() {
    TransferFunction tf;
    tf.name = "ramp";
    tf.color = {{0, 0.2f, 0.4f, 1.0f}, {450, 1.0f, 0.6f, 0.2f}, {900, 1, 1, 1}};
    tf.opacity = {{0, 0}, {200, 0.05}, {900, 0.6}};
    tf.unit_distance = 1.0;
    return tf;
}

ibvr::formats::Camera camera() {
    ibvr::formats::Camera c;
    c.eye[0] = 60;
    c.eye[1] = -50;
    c.eye[2] = 40;
    c.at[0] = 18;
    c.at[1] = 17;
    c.at[2] = 8;
    c.up[0] = 0;
    c.up[1] = 0;
    c.up[2] = 1;
    c.fov_deg = 35;
    c.width = 48;
    c.height = 40;
    return c;
}

ibvr::formats::ImageRGBA render(const Volume& v, bool shade = false) {
    RenderParams p;
    p.threads = 2;
    p.shading.enabled = shade;
    std::unique_ptr<RayCaster> rc;
    Status s = RayCaster::create(v, rampTf(), p, &rc);
    EXPECT_TRUE(s.ok()) << s.message;
    ibvr::formats::ImageRGBA img;
    if (rc) {
        EXPECT_TRUE(rc->renderTruth(camera(), &img, nullptr).ok());
    }
    return img;
}

// Integer and float bricks of the same voxels render the same images (to 2e-5), shaded and not.
void expectSameImages(const Volume& as_int, const Volume& as_float) {
    for (bool shade : {false, true}) {
        const auto ia = render(as_int, shade), ib = render(as_float, shade);
        ASSERT_EQ(ia.rgba.size(), ib.rgba.size());
        double worst = 0, sum = 0;
        for (size_t i = 0; i < ia.rgba.size(); ++i) {
            worst = std::max(worst, double(std::fabs(ia.rgba[i] - ib.rgba[i])));
            sum += ib.rgba[i];
        }
        EXPECT_GT(sum, 10.0) << "the phantom must be visible";
        EXPECT_LT(worst, 2e-5) << "shade " << shade;
    }
}

TEST(RayCasterBricks, SixteenBitBricksForSmallIntegersHalfTheBytesSameImage) {
    const MemoryVolume as_int = integerVolume(ScalarType::Int16), as_float = integerVolume(ScalarType::Float32);
    std::unique_ptr<RayCaster> a, b;
    ASSERT_TRUE(RayCaster::create(as_int, rampTf(), {}, &a).ok());
    ASSERT_TRUE(RayCaster::create(as_float, rampTf(), {}, &b).ok());
    EXPECT_EQ(a->brickBytes() * 2, b->brickBytes());
    expectSameImages(as_int, as_float);
}

// Integers whose range spans at most 255 (uint8 data, or any integer type that narrow): bricks of
// one byte a node, 768 bytes a brick against float's 736 * 4, and the float bricks' image.
TEST(RayCasterBricks, EightBitBricksForNarrowIntegersSameImage) {
    for (const ScalarType type : {ScalarType::UInt8, ScalarType::Int16}) {
        const MemoryVolume as_int = integerVolume(type, 255), as_float = integerVolume(ScalarType::Float32, 255);
        std::unique_ptr<RayCaster> a, b;
        ASSERT_TRUE(RayCaster::create(as_int, rampTf(), {}, &a).ok());
        ASSERT_TRUE(RayCaster::create(as_float, rampTf(), {}, &b).ok());
        SCOPED_TRACE(type == ScalarType::UInt8 ? "uint8" : "int16");
        EXPECT_EQ(a->brickBytes() * (736 * 4), b->brickBytes() * 768);
        expectSameImages(as_int, as_float);
    }
}

// A volume whose stated range is wrong (values outside it) still renders right: the integer path
// (8-bit here) notices and stores floats.
TEST(RayCasterBricks, WrongStatedRangeFallsBackToFloatBricks) {
    MemoryVolume good = integerVolume(ScalarType::Float32);
    VolumeInfo lie = good.info();
    lie.source_type = ScalarType::UInt8;
    lie.value_max = 255;  // the data goes to 900
    const MemoryVolume wrong(lie, good.voxels());
    std::unique_ptr<RayCaster> rc;
    ASSERT_TRUE(RayCaster::create(wrong, rampTf(), {}, &rc).ok());
    EXPECT_EQ(rc->brickBytes() % (736 * 4), 0u);
    EXPECT_EQ(render(wrong).rgba, render(good).rgba);
}

TEST(RayCasterBricks, ScratchFileBricksRenderTheSameBytes) {
    ScratchGuard guard;
    const std::string scratch = ibvr::test::makeTempDir("bricks");
    const MemoryVolume v = integerVolume(ScalarType::Int16);
    const auto in_memory = render(v);
    setScratchOptions({scratch, 0});
    std::unique_ptr<RayCaster> rc;
    ASSERT_TRUE(RayCaster::create(v, rampTf(), {}, &rc).ok());
    EXPECT_TRUE(rc->bricksInScratchFile());
    EXPECT_EQ(render(v).rgba, in_memory.rgba);
    rc.reset();
    EXPECT_EQ(entriesIn(scratch), 0u);
}

}  // namespace
