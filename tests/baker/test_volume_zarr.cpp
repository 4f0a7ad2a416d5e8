// tests/baker/test_volume_zarr.cpp: the OME-Zarr reader (baker/src/volume/zarr_read.cpp) on images the
// reference writer made from the shared NRRDs (tests/volumes/write_zarr.py): every compressor, chunks
// that do not divide the shape, "/" separators, big-endian data, t/c axes, two levels and unwritten
// fill chunks read back exactly the NRRD's grid, placement and values; hostile edits of those images
// are refused with one line naming the file and the field.
#include <ibvr/baker/scratch.h>
#include <ibvr/baker/volume.h>

#include "volume/zarr_read.h"
#include "zarr_test_util.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <sys/stat.h>
#include <algorithm>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <string>
#include <vector>

namespace {

namespace fs = std::filesystem;
using namespace ibvr::baker;
using ibvr::test::kZarrCt;
using ibvr::test::kZarrMri;

std::vector<float> allVoxels(const Volume& v) {
    const auto& d = v.info().dims;
    std::vector<float> out(size_t(d[0] * d[1] * d[2]));
    EXPECT_TRUE(v.readBox(0, 0, 0, d[0], d[1], d[2], out.data()).ok());
    return out;
}

void expectSameVolume(const Volume& zarr, const Volume& nrrd, const std::string& what) {
    const VolumeInfo &a = zarr.info(), &b = nrrd.info();
    EXPECT_EQ(a.dims, b.dims) << what;
    EXPECT_EQ(a.spacing, b.spacing) << what;  // exactly: the JSON holds the same doubles
    EXPECT_EQ(a.origin, b.origin) << what;
    EXPECT_EQ(a.source_type, b.source_type) << what;
    EXPECT_EQ(a.value_min, b.value_min) << what;
    EXPECT_EQ(a.value_max, b.value_max) << what;
    EXPECT_NE(a.storage, VolumeStorage::Mapped) << what;
    if (a.dims != b.dims) return;
    const std::vector<float> va = allVoxels(zarr), vb = allVoxels(nrrd);
    size_t differ = 0, first = 0;
    for (size_t i = 0; i < va.size(); ++i)
        if (va[i] != vb[i] && differ++ == 0) first = i;
    EXPECT_EQ(differ, 0u) << what << ": first at voxel " << first;
}

const char* kVariants[] = {"zlib",   "gzip",    "zstd", "raw",   "blosc_lz4", "blosc_zstd",
                           "nested", "msxform", "be",   "tczyx", "levels",    "sparse"};

TEST(VolumeZarr, EveryVariantReadsExactlyTheNrrd) {
    IBVR_REQUIRE_ZARR_IMAGES(z);
    for (const char* stem : {kZarrCt, kZarrMri}) {
        std::unique_ptr<Volume> nrrd;
        ASSERT_TRUE(loadVolume(z.nrrd(stem), &nrrd).ok());
        for (const char* variant : kVariants) {
            const std::string path = z.zarr(stem, variant);
            std::unique_ptr<Volume> v;
            const Status s = loadVolume(path, &v);
            ASSERT_TRUE(s.ok()) << s.message;
            EXPECT_EQ(v->info().source, path);
            expectSameVolume(*v, *nrrd, path);
        }
    }
}

TEST(VolumeZarr, SparseImageHasUnwrittenChunksReadAsTheFillValue) {
    IBVR_REQUIRE_ZARR_IMAGES(z);
    for (const char* stem : {kZarrCt, kZarrMri}) {
        const std::string dir = z.zarr(stem, "sparse") + "/0";
        size_t files = 0;
        for (auto& e : fs::directory_iterator(dir))
            if (e.path().filename().string()[0] != '.') ++files;
        ibvr::baker::detail::ZarrImage image;
        image.axes = {"z", "y", "x"};
        ibvr::baker::detail::ZarrArray array;
        const std::string zarray = ibvr::test::readFileBytes(dir + "/.zarray");
        ASSERT_TRUE(ibvr::baker::detail::parseZarrArray(dir + "/.zarray", zarray, image, {}, &array).ok());
        const auto& c = array.chunk_count;
        EXPECT_LT(files, size_t(c[0] * c[1] * c[2])) << dir << ": the test needs chunks that were not written";
    }
    // The MRI's fill value is 1 (its most common value), so a missing chunk is not read as zero.
    const nlohmann::json meta =
        nlohmann::json::parse(ibvr::test::readFileBytes(z.zarr(kZarrMri, "sparse") + "/0/.zarray"));
    EXPECT_EQ(meta["fill_value"], 1);
}

TEST(VolumeZarr, LevelOneIsEverySecondVoxelAtTwiceTheSpacing) {
    IBVR_REQUIRE_ZARR_IMAGES(z);
    for (const char* stem : {kZarrCt, kZarrMri}) {
        std::unique_ptr<Volume> nrrd, level1;
        ASSERT_TRUE(loadVolume(z.nrrd(stem), &nrrd).ok());
        VolumeSelection sel;
        sel.level = 1;
        const Status s = loadVolume(z.zarr(stem, "levels"), &level1, {}, nullptr, sel);
        ASSERT_TRUE(s.ok()) << s.message;
        const VolumeInfo &a = level1->info(), &b = nrrd->info();
        for (int i = 0; i < 3; ++i) {
            EXPECT_EQ(a.dims[i], (b.dims[i] + 1) / 2);
            EXPECT_EQ(a.spacing[i], 2 * b.spacing[i]);
            EXPECT_EQ(a.origin[i], b.origin[i]);
        }
        const std::vector<float> va = allVoxels(*level1), vb = allVoxels(*nrrd);
        size_t differ = 0;
        for (int64_t k = 0; k < a.dims[2]; ++k)
            for (int64_t j = 0; j < a.dims[1]; ++j)
                for (int64_t i = 0; i < a.dims[0]; ++i)
                    differ += va[size_t((k * a.dims[1] + j) * a.dims[0] + i)] !=
                              vb[size_t((2 * k * b.dims[1] + 2 * j) * b.dims[0] + 2 * i)];
        EXPECT_EQ(differ, 0u) << stem;
    }
}

TEST(VolumeZarr, DecodesIntoAScratchFileBeyondTheMemoryLimit) {
    IBVR_REQUIRE_ZARR_IMAGES(z);
    const ScratchOptions saved = scratchOptions();
    ScratchOptions o = saved;
    o.memory_limit = 0;  // every buffer file-backed
    setScratchOptions(o);
    std::unique_ptr<Volume> v, nrrd;
    const Status s = loadVolume(z.zarr(kZarrCt, "blosc_lz4"), &v);
    setScratchOptions(saved);
    ASSERT_TRUE(s.ok()) << s.message;
    EXPECT_EQ(v->info().storage, VolumeStorage::DecodedFile);
    ASSERT_TRUE(loadVolume(z.nrrd(kZarrCt), &nrrd).ok());
    expectSameVolume(*v, *nrrd, "file-backed");
}

TEST(VolumeZarr, OnlyTheFirstOfSeveralMultiscalesIsRead) {
    IBVR_REQUIRE_ZARR_IMAGES(z);
    const std::string dir = ibvr::test::makeTempDir("zarr_two") + "/two.zarr";
    fs::copy(z.zarr(kZarrCt, "zlib"), dir, fs::copy_options::recursive);
    nlohmann::json j = nlohmann::json::parse(ibvr::test::readFileBytes(dir + "/.zattrs"));
    j["multiscales"].push_back(nlohmann::json{{"broken", true}});
    ibvr::test::writeFileBytes(dir + "/.zattrs", j.dump());
    std::unique_ptr<Volume> v, nrrd;
    const Status s = loadVolume(dir, &v);
    ASSERT_TRUE(s.ok()) << s.message;
    ASSERT_TRUE(loadVolume(z.nrrd(kZarrCt), &nrrd).ok());
    expectSameVolume(*v, *nrrd, dir);
}

// ---- Hostile inputs -------------------------------------------------------------------------------

// A copy of a good image to break.
std::string copyImage(const ibvr::test::ZarrImages& z, const char* stem, const std::string& variant,
                      const std::string& tag) {
    const std::string dir = ibvr::test::makeTempDir("zarr_" + tag) + "/" + tag + ".zarr";
    fs::copy(z.zarr(stem, variant), dir, fs::copy_options::recursive);
    return dir;
}

void editJson(const std::string& path, const std::function<void(nlohmann::json&)>& edit) {
    nlohmann::json j = nlohmann::json::parse(ibvr::test::readFileBytes(path));
    edit(j);
    ibvr::test::writeFileBytes(path, j.dump());
}

// Loading fails with one line naming `file` (a path suffix) and `field`.
void expectRefused(const std::string& path, const std::string& file, const std::string& field,
                   const VolumeSelection& sel = {}, const VolumeLimits& limits = {}) {
    std::unique_ptr<Volume> v;
    const Status s = loadVolume(path, &v, limits, nullptr, sel);
    ASSERT_FALSE(s.ok()) << path;
    EXPECT_FALSE(v);
    EXPECT_EQ(s.message.find('\n'), std::string::npos) << s.message;
    EXPECT_NE(s.message.find(file + ": "), std::string::npos) << "wanted the file " << file << " in: " << s.message;
    EXPECT_NE(s.message.find(": " + field), std::string::npos) << "wanted the field " << field << " in: " << s.message;
}

TEST(VolumeZarr, AxesThatAreNotZyxAreRefused) {
    IBVR_REQUIRE_ZARR_IMAGES(z);
    const std::string dir = copyImage(z, kZarrCt, "zlib", "axes");
    editJson(dir + "/.zattrs", [](nlohmann::json& j) {
        auto& axes = j["multiscales"][0]["axes"];
        std::swap(axes[1]["name"], axes[2]["name"]);
    });
    expectRefused(dir, dir + "/.zattrs", "multiscales[0].axes[1].name");
}

TEST(VolumeZarr, ATimeAxisOfSizeTwoIsRefused) {
    IBVR_REQUIRE_ZARR_IMAGES(z);
    const std::string dir = copyImage(z, kZarrCt, "tczyx", "t2");
    editJson(dir + "/0/.zarray", [](nlohmann::json& j) { j["shape"][0] = 2; });
    expectRefused(dir, dir + "/0/.zarray", "shape[0]");
}

TEST(VolumeZarr, AChunkThatDecodesToTheWrongSizeIsRefusedByName) {
    IBVR_REQUIRE_ZARR_IMAGES(z);
    // The metadata claims larger chunks than the stored ones: chunk 0.0.0 records another size.
    const std::string dir = copyImage(z, kZarrCt, "zstd", "sizelie");
    editJson(dir + "/0/.zarray", [](nlohmann::json& j) { j["chunks"][2] = int(j["chunks"][2]) + 1; });
    expectRefused(dir, dir + "/0/0.0.0", "zstd");
    // Much smaller: the stored chunk is larger than any compressed chunk of that size, refused unread.
    editJson(dir + "/0/.zarray", [](nlohmann::json& j) { j["chunks"] = {8, 8, 8}; });
    expectRefused(dir, dir + "/0/0.0.0", "chunk");
    // An uncompressed chunk one byte short.
    const std::string raw = copyImage(z, kZarrCt, "raw", "short");
    const std::string chunk = raw + "/0/1.0.1";
    std::string bytes = ibvr::test::readFileBytes(chunk);
    bytes.pop_back();
    ibvr::test::writeFileBytes(chunk, bytes);
    expectRefused(raw, chunk, "uncompressed");
    // zlib data of another chunk size.
    const std::string zl = copyImage(z, kZarrMri, "zlib", "zlibsize");
    editJson(zl + "/0/.zarray", [](nlohmann::json& j) { j["chunks"][2] = int(j["chunks"][2]) + 1; });
    expectRefused(zl, zl + "/0/0.0.0", "zlib");
}

TEST(VolumeZarr, ACorruptBloscChunkIsRefusedByName) {
    IBVR_REQUIRE_ZARR_IMAGES(z);
    for (const char* variant : {"blosc_lz4", "blosc_zstd"}) {
        const std::string dir = copyImage(z, kZarrCt, variant, std::string("corrupt_") + variant);
        const std::string chunk = dir + "/0/0.1.0";
        std::string bytes = ibvr::test::readFileBytes(chunk);
        // Truncated: the header's compressed size no longer matches.
        ibvr::test::writeFileBytes(chunk, bytes.substr(0, bytes.size() / 2));
        expectRefused(dir, chunk, "blosc");
        // A header claiming another decoded size.
        bytes[4] = char(uint8_t(bytes[4]) ^ 0x40);
        ibvr::test::writeFileBytes(chunk, bytes);
        expectRefused(dir, chunk, "blosc");
        // Garbage in place of the compressed blocks (the header intact) is refused or, where the
        // codec cannot tell, decodes to the right size; it never crashes.
        bytes[4] = char(uint8_t(bytes[4]) ^ 0x40);
        for (size_t i = 16; i < bytes.size(); ++i) bytes[i] = char(0xff);
        ibvr::test::writeFileBytes(chunk, bytes);
        std::unique_ptr<Volume> v;
        (void)loadVolume(dir, &v);
    }
}

TEST(VolumeZarr, AHugeShapeIsRefusedBeforeAllocating) {
    IBVR_REQUIRE_ZARR_IMAGES(z);
    const std::string dir = copyImage(z, kZarrCt, "zlib", "huge");
    editJson(dir + "/0/.zarray", [](nlohmann::json& j) { j["shape"] = {30000, 30000, 30000}; });
    VolumeLimits limits;
    limits.max_payload_bytes = uint64_t(1) << 30;
    expectRefused(dir, dir + "/0/.zarray", "shape", {}, limits);
    editJson(dir + "/0/.zarray", [](nlohmann::json& j) { j["shape"] = {93, 64, int64_t(1) << 40}; });
    expectRefused(dir, dir + "/0/.zarray", "shape");
    editJson(dir + "/0/.zarray", [](nlohmann::json& j) {
        j["shape"] = {93, 64, 64};
        j["chunks"] = {100000, 100000, 100000};
    });
    expectRefused(dir, dir + "/0/.zarray", "chunks");
    // 1-voxel chunks over a 30000^2 x 20 grid: 18 million chunk files to open, refused unopened.
    editJson(dir + "/0/.zarray", [](nlohmann::json& j) {
        j["shape"] = {20, 30000, 30000};
        j["chunks"] = {1, 1, 1};
    });
    expectRefused(dir, dir + "/0/.zarray", "chunks");
}

TEST(VolumeZarr, AMissingZarrayIsRefused) {
    IBVR_REQUIRE_ZARR_IMAGES(z);
    const std::string dir = copyImage(z, kZarrCt, "zlib", "nozarray");
    fs::remove(dir + "/0/.zarray");
    expectRefused(dir, dir + "/0/.zarray", "file");
    fs::remove(dir + "/.zattrs");
    expectRefused(dir, dir + "/.zattrs", "multiscales");
}

TEST(VolumeZarr, ALevelOutOfRangeIsRefusedNamingTheLevels) {
    IBVR_REQUIRE_ZARR_IMAGES(z);
    VolumeSelection sel;
    sel.level = 2;
    const std::string path = z.zarr(kZarrCt, "levels");
    expectRefused(path, path + "/.zattrs", "--resolution-level", sel);
    std::unique_ptr<Volume> v;
    EXPECT_NE(loadVolume(path, &v, {}, nullptr, sel).message.find("2 levels (0..1)"), std::string::npos);
    sel.level = 1;
    expectRefused(z.zarr(kZarrCt, "zlib"), z.zarr(kZarrCt, "zlib") + "/.zattrs", "--resolution-level", sel);
    sel.level = 0;
    sel.array = "density";
    expectRefused(path, path, "--array", sel);
}

TEST(VolumeZarr, UnsupportedMetadataIsRefusedNamingTheField) {
    IBVR_REQUIRE_ZARR_IMAGES(z);
    struct Case {
        const char* tag;
        const char* field;
        std::function<void(nlohmann::json&)> edit;
    };
    const Case cases[] = {
        {"order", "order", [](nlohmann::json& j) { j["order"] = "F"; }},
        {"filters", "filters",
         [](nlohmann::json& j) {
             j["filters"] = {{{"id", "delta"}, {"dtype", "<i2"}}};
         }},
        {"dtype", "dtype", [](nlohmann::json& j) { j["dtype"] = "<i8"; }},
        {"dtype1", "dtype", [](nlohmann::json& j) { j["dtype"] = "|i2"; }},
        {"codec", "compressor.id",
         [](nlohmann::json& j) {
             j["compressor"] = {{"id", "lz4"}};
         }},
        {"sep", "dimension_separator", [](nlohmann::json& j) { j["dimension_separator"] = "-"; }},
        {"fill", "fill_value", [](nlohmann::json& j) { j["fill_value"] = 70000; }},
        {"fillnan", "fill_value", [](nlohmann::json& j) { j["fill_value"] = "NaN"; }},
        {"format", "zarr_format", [](nlohmann::json& j) { j["zarr_format"] = 3; }},
        {"rank", "shape",
         [](nlohmann::json& j) {
             j["shape"] = {93, 64};
         }},
        {"negchunk", "chunks[1]", [](nlohmann::json& j) { j["chunks"][1] = 0; }},
    };
    for (const Case& c : cases) {
        const std::string dir = copyImage(z, kZarrCt, "zlib", c.tag);
        editJson(dir + "/0/.zarray", c.edit);
        expectRefused(dir, dir + "/0/.zarray", c.field);
    }
    const Case attrs[] = {
        {"version", "multiscales[0].version", [](nlohmann::json& j) { j["multiscales"][0]["version"] = "0.3"; }},
        {"naxes", "multiscales[0].axes", [](nlohmann::json& j) { j["multiscales"][0]["axes"].erase(0); }},
        {"path", "multiscales[0].datasets[0].path",
         [](nlohmann::json& j) { j["multiscales"][0]["datasets"][0]["path"] = "../../etc"; }},
        {"zero", "multiscales[0].datasets[0].coordinateTransformations",
         [](nlohmann::json& j) { j["multiscales"][0]["datasets"][0]["coordinateTransformations"][0]["scale"][2] = 0; }},
        {"xform", "multiscales[0].datasets[0].coordinateTransformations[0].type",
         [](nlohmann::json& j) {
             auto& t = j["multiscales"][0]["datasets"][0]["coordinateTransformations"];
             std::swap(t[0], t[1]);
         }},
        {"json", "JSON", [](nlohmann::json& j) { j = nlohmann::json::array(); }},
    };
    for (const Case& c : attrs) {
        const std::string dir = copyImage(z, kZarrCt, "zlib", c.tag);
        editJson(dir + "/.zattrs", c.edit);
        expectRefused(dir, dir + "/.zattrs", c.field);
    }
}

TEST(VolumeZarr, AFifoInPlaceOfAChunkIsRefusedNotWaitedOn) {
    IBVR_REQUIRE_ZARR_IMAGES(z);
    const std::string dir = copyImage(z, kZarrCt, "zlib", "fifo");
    const std::string chunk = dir + "/0/0.0.0";
    fs::remove(chunk);
    ASSERT_EQ(::mkfifo(chunk.c_str(), 0600), 0);
    EXPECT_TRUE(ibvr::test::finishesWithin(20, [&] {
        std::unique_ptr<Volume> v;
        (void)loadVolume(dir, &v);
    }));
    expectRefused(dir, chunk, "chunk");
}

TEST(VolumeZarr, ADirectoryIsZarrByNameOrByItsZattrs) {
    IBVR_REQUIRE_ZARR_IMAGES(z);
    const std::string plain = ibvr::test::makeTempDir("zarr_rename") + "/image";
    fs::copy(z.zarr(kZarrMri, "zstd"), plain, fs::copy_options::recursive);
    std::unique_ptr<Volume> v;
    Status s = loadVolume(plain + "/", &v);
    EXPECT_TRUE(s.ok()) << s.message;
    const std::string empty = ibvr::test::makeTempDir("zarr_notzarr");
    s = loadVolume(empty, &v);
    EXPECT_FALSE(s.ok());
    // Any other directory is read as a DICOM series, which this one is not either.
    EXPECT_NE(s.message.find("no DICOM image files"), std::string::npos) << s.message;
}

// ---- The fuzz corpus -----------------------------------------------------------------------------

// tests/corpus/zarr through parseZarrFromMemory with fuzz/fuzz_zarr.cpp's limits: ok_* parse, bad_*
// are refused naming the seed, anything else (a reproducer the fuzzer found) only returns.
TEST(ZarrCorpus, Replays) {
    const fs::path dir = fs::path(IBVR_TEST_SOURCE_DIR) / "corpus" / "zarr";
    std::vector<fs::path> files;
    for (auto& e : fs::directory_iterator(dir))
        if (e.is_regular_file() && e.path().extension() != ".py" && e.path().extension() != ".md")
            files.push_back(e.path());
    std::sort(files.begin(), files.end());
    VolumeLimits limits;
    limits.max_voxels = 1u << 20;
    limits.max_header_bytes = 1u << 16;
    int ok = 0, bad = 0;
    for (const fs::path& p : files) {
        const std::string name = p.filename().string();
        const std::string bytes = ibvr::test::readFileBytes(p.string());
        ibvr::baker::detail::ZarrArray array;
        std::vector<uint8_t> chunk;
        const Status s = ibvr::baker::detail::parseZarrFromMemory(reinterpret_cast<const uint8_t*>(bytes.data()),
                                                                  bytes.size(), name, limits, &array, &chunk);
        if (name.rfind("ok_", 0) == 0) {
            EXPECT_TRUE(s.ok()) << name << ": " << s.message;
            EXPECT_EQ(chunk.size(), array.chunk_bytes) << name;
            ++ok;
        }
        if (name.rfind("bad_", 0) == 0) {
            EXPECT_FALSE(s.ok()) << name;
            EXPECT_EQ(s.message.rfind(name, 0), 0u) << s.message;
            EXPECT_EQ(s.message.find('\n'), std::string::npos) << s.message;
            ++bad;
        }
    }
    EXPECT_GT(ok, 0);
    EXPECT_GT(bad, 0);
}

TEST(ZarrCorpus, SeedsDecodeToTheirValues) {
    // ok_zstd_f4_be: numcodecs' zstd of big-endian floats in [0, 1), fill "NaN".
    const std::string bytes =
        ibvr::test::readFileBytes(std::string(IBVR_TEST_SOURCE_DIR) + "/corpus/zarr/ok_zstd_f4_be");
    ibvr::baker::detail::ZarrArray array;
    std::vector<uint8_t> chunk;
    ASSERT_TRUE(ibvr::baker::detail::parseZarrFromMemory(reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size(),
                                                         "ok_zstd_f4_be", {}, &array, &chunk)
                    .ok());
    EXPECT_TRUE(array.big_endian);
    EXPECT_EQ(array.type, ScalarType::Float32);
    EXPECT_EQ(array.codec, ibvr::baker::detail::ZarrCodec::Zstd);
    ASSERT_EQ(array.fill.size(), 4u);
    EXPECT_EQ(array.fill[0], 0x7f);  // big-endian quiet NaN
    EXPECT_EQ(array.fill[1], 0xc0);
    // Values from numpy's random() in [0, 1): every decoded big-endian float lies there.
    for (size_t i = 0; i + 4 <= chunk.size(); i += 4) {
        const uint32_t u = uint32_t(chunk[i]) << 24 | uint32_t(chunk[i + 1]) << 16 | uint32_t(chunk[i + 2]) << 8 |
                           uint32_t(chunk[i + 3]);
        float f;
        std::memcpy(&f, &u, 4);
        EXPECT_TRUE(f >= 0 && f < 1) << f;
    }
}

}  // namespace
