// tests/baker/test_volume_vti.cpp: the VTK XML image data reader (baker/src/volume/vti_read.cpp) on
// files VTK itself wrote: tests/volumes/write_vti.py (vtkXMLImageDataWriter from python3-vtk9) turns a
// shared NRRD into a .vti of every mode (ascii, inline base64, appended raw and base64; none, zlib,
// lz4; UInt32 and UInt64 headers; both byte orders; an extent not at 0; flipped and permuted
// directions; two arrays). Each must load with exactly the NRRD's dims, spacing, origin, value range
// and voxels. Then the refusals and hostile edits of those files: one line naming file and field.
#include <ibvr/baker/volume.h>

#include "test_util.h"
#include "volume_test_util.h"

#include <gtest/gtest.h>

#include <sys/wait.h>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace {

using namespace ibvr::baker;
using ibvr::test::allVoxels;

const char* kCt = "ct_head_headsq_64x64x93_int16.nrrd";
const char* kMri = "mri_head_headmrvolume_48x62x42_uint8.nrrd";

// $IBVR_DATA/volumes/NAME; "" (the caller skips) only when IBVR_DATA is unset.
std::string sharedVolume(const char* name) {
    const char* data = std::getenv("IBVR_DATA");
    if (!data || !*data) return "";
    const std::string path = std::string(data) + "/volumes/" + name;
    EXPECT_TRUE(std::ifstream(path).good()) << path << " is missing from IBVR_DATA";
    return path;
}

// Runs tests/volumes/write_vti.py on `nrrd`; the directory it wrote, "" on failure (with a failure).
std::string writeVtis(const std::string& nrrd, const std::string& tag) {
    const std::string dir = ibvr::test::makeTempDir(tag);
    const std::string cmd = "/usr/bin/python3 " + std::string(IBVR_TEST_SOURCE_DIR) + "/volumes/write_vti.py " + nrrd +
                            " " + dir + " >" + dir + "/log.txt 2>&1";
    const int rc = std::system(cmd.c_str());
    EXPECT_TRUE(WIFEXITED(rc) && WEXITSTATUS(rc) == 0) << cmd << "\n" << ibvr::test::readFileBytes(dir + "/log.txt");
    return WIFEXITED(rc) && WEXITSTATUS(rc) == 0 ? dir : "";
}

// "NAME expectation" lines of modes.txt.
std::vector<std::pair<std::string, std::string>> modes(const std::string& dir) {
    std::vector<std::pair<std::string, std::string>> out;
    std::istringstream in(ibvr::test::readFileBytes(dir + "/modes.txt"));
    std::string name, what;
    while (in >> name >> what) out.emplace_back(name, what);
    return out;
}

std::unique_ptr<Volume> load(const std::string& path, const VolumeSelection& select = {}) {
    std::unique_ptr<Volume> v;
    const Status s = loadVolume(path, &v, {}, nullptr, select);
    EXPECT_TRUE(s.ok()) << s.message;
    return v;
}

// A refusal: one line that starts with the file and names the field.
void expectRefused(const std::string& path, const std::string& field, const VolumeSelection& select = {},
                   const std::string& also = "") {
    std::unique_ptr<Volume> v;
    const Status s = loadVolume(path, &v, {}, nullptr, select);
    ASSERT_FALSE(s.ok()) << path;
    EXPECT_FALSE(v);
    EXPECT_EQ(s.message.rfind(path + ": ", 0), 0u) << s.message;
    EXPECT_NE(s.message.find(field), std::string::npos) << "field " << field << " in: " << s.message;
    EXPECT_EQ(s.message.find('\n'), std::string::npos) << s.message;
    if (!also.empty()) {
        EXPECT_NE(s.message.find(also), std::string::npos) << also << " in: " << s.message;
    }
}

void checkAllModes(const char* volume) {
    const std::string nrrd = sharedVolume(volume);
    if (nrrd.empty()) GTEST_SKIP() << "IBVR_DATA not set";
    const std::string dir = writeVtis(nrrd, "vti_modes");
    ASSERT_FALSE(dir.empty());
    const auto ref = load(nrrd);
    ASSERT_TRUE(ref);
    const VolumeInfo& ri = ref->info();
    const std::vector<float> rv = allVoxels(*ref);
    int checked = 0;
    for (const auto& [name, what] : modes(dir)) {
        if (what != "same" && what != "near") continue;
        SCOPED_TRACE(name);
        const auto v = load(dir + "/" + name + ".vti");
        ASSERT_TRUE(v);
        const VolumeInfo& vi = v->info();
        EXPECT_EQ(vi.dims, ri.dims);
        EXPECT_EQ(vi.source_type, ri.source_type);
        for (int a = 0; a < 3; ++a) {
            if (what == "same") {
                EXPECT_EQ(vi.spacing[a], ri.spacing[a]) << a;
                EXPECT_EQ(vi.origin[a], ri.origin[a]) << a;
            } else {  // the writer's origin went through a subtraction or addition and back
                EXPECT_NEAR(vi.spacing[a], ri.spacing[a], 1e-12) << a;
                EXPECT_NEAR(vi.origin[a], ri.origin[a], 1e-9) << a;
            }
        }
        EXPECT_EQ(vi.value_min, ri.value_min);
        EXPECT_EQ(vi.value_max, ri.value_max);
        EXPECT_TRUE(allVoxels(*v) == rv) << "voxels differ";
        ++checked;
    }
    EXPECT_GE(checked, 20);
}

TEST(Vti, EveryModeVtkWritesLoadsAsTheNrrdInt16) { checkAllModes(kCt); }
TEST(Vti, EveryModeVtkWritesLoadsAsTheNrrdUInt8) { checkAllModes(kMri); }

TEST(Vti, StorageFollowsTheEncoding) {
    const std::string nrrd = sharedVolume(kMri);
    if (nrrd.empty()) GTEST_SKIP() << "IBVR_DATA not set";
    const std::string dir = writeVtis(nrrd, "vti_storage");
    ASSERT_FALSE(dir.empty());
    // Raw uncompressed appended data is mapped where it lies; decoded binary data stays in its type.
    EXPECT_EQ(load(dir + "/appended_raw.vti")->info().storage, VolumeStorage::Mapped);
    EXPECT_EQ(load(dir + "/header64_appended_raw.vti")->info().storage, VolumeStorage::Mapped);
    EXPECT_EQ(load(dir + "/binary_zlib.vti")->info().storage, VolumeStorage::DecodedMemory);
    EXPECT_EQ(load(dir + "/appended_base64_lz4.vti")->info().storage, VolumeStorage::DecodedMemory);
    EXPECT_EQ(load(dir + "/binary.vti")->info().storage, VolumeStorage::DecodedMemory);
    EXPECT_EQ(load(dir + "/ascii.vti")->info().storage, VolumeStorage::Memory);
    // Sniffed without the extension, too.
    const std::string renamed = dir + "/binary_zlib.data";
    ibvr::test::writeFileBytes(renamed, ibvr::test::readFileBytes(dir + "/binary_zlib.vti"));
    EXPECT_TRUE(load(renamed));
}

TEST(Vti, ArraysAreChosenByScalarsOrArrayAndRefusedOtherwise) {
    const std::string nrrd = sharedVolume(kMri);
    if (nrrd.empty()) GTEST_SKIP() << "IBVR_DATA not set";
    const std::string dir = writeVtis(nrrd, "vti_arrays");
    ASSERT_FALSE(dir.empty());
    const auto ref = load(nrrd);
    const std::vector<float> rv = allVoxels(*ref);
    VolumeSelection twice;
    twice.array = "twice";
    const auto t = load(dir + "/two_arrays.vti", twice);
    ASSERT_TRUE(t);
    EXPECT_EQ(t->info().source_type, ScalarType::Float32);
    const std::vector<float> tv = allVoxels(*t);
    ASSERT_EQ(tv.size(), rv.size());
    for (size_t i = 0; i < rv.size(); ++i) ASSERT_EQ(tv[i], 2 * rv[i]) << i;
    VolumeSelection density;
    density.array = "density";
    EXPECT_TRUE(allVoxels(*load(dir + "/two_arrays_no_scalars.vti", density)) == rv);
    expectRefused(dir + "/two_arrays_no_scalars.vti", "PointData", {}, "\"twice\"");
    VolumeSelection missing;
    missing.array = "nothere";
    expectRefused(dir + "/two_arrays.vti", "--array", missing, "\"density\", \"twice\"");
    VolumeSelection level;
    level.level = 1;
    expectRefused(dir + "/binary.vti", "--resolution-level", level);
    expectRefused(dir + "/cell_data.vti", "CellData", {}, "node-centred");
    VolumeSelection cells;
    cells.array = "cells";
    expectRefused(dir + "/cell_data.vti", "--array", cells, "node-centred");
}

TEST(Vti, RefusesWhatItDoesNotRead) {
    const std::string nrrd = sharedVolume(kMri);
    if (nrrd.empty()) GTEST_SKIP() << "IBVR_DATA not set";
    const std::string dir = writeVtis(nrrd, "vti_refused");
    ASSERT_FALSE(dir.empty());
    expectRefused(dir + "/oblique.vti", "ImageData Direction", {}, "not axis-aligned");
    expectRefused(dir + "/lzma.vti", "VTKFile compressor", {}, "vtkLZMADataCompressor");
}

// Replaces the first `old` in the file's bytes; the test fails when it is not there.
std::string edited(const std::string& bytes, const std::string& old, const std::string& now) {
    const size_t p = bytes.find(old);
    EXPECT_NE(p, std::string::npos) << old;
    if (p == std::string::npos) return bytes;
    return bytes.substr(0, p) + now + bytes.substr(p + old.size());
}

TEST(Vti, HostileEditsOfRealFilesAreOneLineErrors) {
    const std::string nrrd = sharedVolume(kMri);
    if (nrrd.empty()) GTEST_SKIP() << "IBVR_DATA not set";
    const std::string dir = writeVtis(nrrd, "vti_hostile");
    ASSERT_FALSE(dir.empty());
    auto put = [&](const std::string& name, const std::string& bytes) {
        const std::string path = dir + "/" + name;
        ibvr::test::writeFileBytes(path, bytes);
        return path;
    };
    const std::string inline_zlib = ibvr::test::readFileBytes(dir + "/binary_zlib_blocks.vti");
    const std::string raw_zlib = ibvr::test::readFileBytes(dir + "/appended_raw_zlib.vti");
    const std::string raw = ibvr::test::readFileBytes(dir + "/appended_raw.vti");

    // Truncated anywhere: inside the XML, inside the base64, inside the raw blocks.
    for (const std::string* f : {&inline_zlib, &raw_zlib, &raw})
        for (int k = 1; k < 40; ++k) {
            SCOPED_TRACE(k);
            const size_t n = f->size() * size_t(k) / 40;
            std::unique_ptr<Volume> v;
            const std::string path = put("truncated.vti", f->substr(0, n));
            const Status s = loadVolume(path, &v);
            ASSERT_FALSE(s.ok()) << n;
            EXPECT_EQ(s.message.rfind(path + ": ", 0), 0u) << s.message;
            EXPECT_EQ(s.message.find('\n'), std::string::npos) << s.message;
        }
    // Bad base64: a character outside the alphabet in the middle of the inline data.
    {
        std::string b = inline_zlib;
        const size_t p = b.find("format=\"binary\"");
        ASSERT_NE(p, std::string::npos);
        const size_t q = b.find('>', p) + 200;
        b[q] = '*';
        expectRefused(put("bad_base64.vti", b), "DataArray \"density\" (base64)", {}, "not base64");
    }
    // The appended raw zlib array's header: [blocks, block size, last size, compressed sizes...].
    const size_t base = raw_zlib.find('_', raw_zlib.find("<AppendedData")) + 1;
    auto word = [&](const std::string& b, size_t i) {
        uint32_t v;
        std::memcpy(&v, b.data() + base + 4 * i, 4);
        return v;
    };
    auto setWord = [&](std::string b, size_t i, uint32_t v) {
        std::memcpy(b.data() + base + 4 * i, &v, 4);
        return b;
    };
    ASSERT_GE(word(raw_zlib, 0), 2u);  // several blocks
    expectRefused(put("block_size_lie.vti", setWord(raw_zlib, 1, word(raw_zlib, 1) * 2)), "compression header", {},
                  "do not make");
    expectRefused(put("last_size_lie.vti", setWord(raw_zlib, 2, word(raw_zlib, 2) - 1)), "compression header");
    expectRefused(put("block_count_lie.vti", setWord(raw_zlib, 0, 0x7fffffff)), "compression header");
    expectRefused(put("compressed_size_lie.vti", setWord(raw_zlib, 3, word(raw_zlib, 3) - 7)),
                  "DataArray \"density\" (zlib)", {}, "block 0");
    expectRefused(put("compressed_size_huge.vti", setWord(raw_zlib, 3, 0xfffffff0u)), "compression header");
    // Uncompressed raw: the byte count must be the array's.
    {
        const size_t rb = raw.find('_', raw.find("<AppendedData")) + 1;
        std::string b = raw;
        b[rb] = char(b[rb] + 1);
        expectRefused(put("byte_count_lie.vti", b), "DataArray \"density\"", {}, "the header says");
    }
    expectRefused(put("huge_extent.vti", edited(raw, "WholeExtent=\"0 47 0 61 0 41\"",
                                                "WholeExtent=\"0 2000000000 0 2000000000 0 2000000000\"")),
                  "ImageData WholeExtent");
    expectRefused(put("missing_array.vti", edited(raw, "Scalars=\"density\"", "Scalars=\"nothere\"")),
                  "PointData Scalars", {}, "nothere");
    expectRefused(
        put("oblique.vti", edited(raw, "Direction=\"1 0 0 0 1 0 0 0 1\"", "Direction=\"0.8 -0.6 0 0.6 0.8 0 0 0 1\"")),
        "ImageData Direction");
    expectRefused(put("offset_past_end.vti", edited(raw, "offset=\"0\"", "offset=\"99999999\"")),
                  "DataArray \"density\" offset");
    expectRefused(
        put("two_pieces.vti", edited(inline_zlib, "</Piece>", "</Piece><Piece Extent=\"0 1 0 1 0 1\"></Piece>")),
        "Piece", {}, "2 pieces");
    expectRefused(put("int64.vti", edited(raw, "type=\"UInt8\"", "type=\"Int64\"")), "DataArray \"density\" type");
    expectRefused(put("vector.vti", edited(raw, "type=\"UInt8\"", "type=\"UInt8\" NumberOfComponents=\"3\"")),
                  "NumberOfComponents");
    expectRefused(put("not_image.vti", edited(raw, "type=\"ImageData\"", "type=\"PImageData\"")), "VTKFile type");
    expectRefused(put("doctype.vti", "<?xml version=\"1.0\"?>\n<!DOCTYPE a [<!ENTITY x \"xx\">]>\n" + raw), "XML", {},
                  "DOCTYPE");
    // A tag longer than the header limit is refused while it streams in, not buffered.
    {
        VolumeLimits small;
        small.max_header_bytes = 1 << 12;
        const std::string path =
            put("long_tag.vti", edited(raw, "<ImageData ", "<ImageData junk=\"" + std::string(1 << 18, 'x') + "\" "));
        std::unique_ptr<Volume> v;
        const Status s = loadVolume(path, &v, small);
        ASSERT_FALSE(s.ok());
        EXPECT_NE(s.message.find(path + ": XML: a tag or comment longer than the limit"), std::string::npos)
            << s.message;
    }
}

TEST(Vti, ParsesFromMemoryIntoFloat) {
    const std::string bytes =
        "<VTKFile type=\"ImageData\" version=\"0.1\" byte_order=\"LittleEndian\">\n"
        "<ImageData WholeExtent=\"1 2 0 1 0 1\" Origin=\"10 0 0\" Spacing=\"2 1 1\">\n"
        "<Piece Extent=\"1 2 0 1 0 1\"><PointData Scalars=\"v\">\n"
        "<DataArray type=\"Float32\" Name=\"v\" format=\"ascii\">0 1 2 3 4 5 6 7.5</DataArray>\n"
        "</PointData><CellData></CellData></Piece></ImageData></VTKFile>\n";
    std::unique_ptr<Volume> v;
    const Status s = parseVolumeFromMemory(bytes.data(), bytes.size(), "mem", VolumeFormat::Auto, &v);
    ASSERT_TRUE(s.ok()) << s.message;
    EXPECT_EQ(v->info().origin[0], 12.0);  // the extent starts at 1: one 2-unit step from the origin
    EXPECT_EQ(v->info().value_max, 7.5);
    EXPECT_EQ(v->info().storage, VolumeStorage::Memory);
    const std::string bad = edited(bytes, "7.5", "7.5 8");
    EXPECT_FALSE(parseVolumeFromMemory(bad.data(), bad.size(), "mem", VolumeFormat::Vti, &v).ok());
}

}  // namespace
