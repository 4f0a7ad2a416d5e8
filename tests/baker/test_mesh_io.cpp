// tests/baker/test_mesh_io.cpp: PLY/OBJ/OFF readers (valid files, every error case names the field,
// caps before allocation), the binary PLY writer round trip, and the fuzz corpus replay.
#include "test_util.h"

#include <ibvr/baker/mesh_io.h>
#include <ibvr/baker/proxy.h>

#include <gtest/gtest.h>

#include <cstring>
#include <filesystem>

using namespace ibvr;
using namespace ibvr::baker;

namespace {

Status parse(const std::string& text, Mesh* m, MeshFileFormat f = MeshFileFormat::Auto, MeshLimits limits = {}) {
    return parseMesh(reinterpret_cast<const uint8_t*>(text.data()), text.size(), "test.mesh", f, m, limits);
}

const char* kTetraPlyAscii =
    "ply\nformat ascii 1.0\ncomment made by hand\nelement vertex 4\nproperty float x\nproperty float y\n"
    "property float z\nproperty uchar red\nelement face 4\nproperty list uchar int vertex_indices\nend_header\n"
    "0 0 0 1\n1 0 0 2\n0 1 0 3\n0 0 1 4\n3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n";

}  // namespace

TEST(MeshIo, AsciiPlyTetrahedronIsClosedAndOutward) {
    Mesh m;
    Status s = parse(kTetraPlyAscii, &m);
    ASSERT_TRUE(s.ok()) << s.message;
    EXPECT_EQ(m.positions.size(), 4u);
    EXPECT_EQ(m.triangles.size(), 4u);
    EXPECT_TRUE(checkClosedManifold(m, "tetra").ok());
    EXPECT_NEAR(signedVolume(m), 1.0 / 6.0, 1e-12);
}

TEST(MeshIo, BinaryPlyRoundTripKeepsDoublesFlagsAndMetadata) {
    Mesh m = makeIcosphere({0.1, 0.2, 0.3}, 1.0 / 3.0, 80);
    m.face_flags.assign(m.triangles.size(), kFaceOuter);
    m.face_flags[3] = 0;
    m.metadata = R"({"kind":"test","x":0.1})";
    const std::string bytes = encodePly(m);
    Mesh back;
    Status s = parse(bytes, &back);
    ASSERT_TRUE(s.ok()) << s.message;
    EXPECT_EQ(back.positions, m.positions);  // bit-exact
    EXPECT_EQ(back.triangles, m.triangles);
    EXPECT_EQ(back.face_flags, m.face_flags);
    EXPECT_EQ(back.metadata, m.metadata);
    EXPECT_EQ(encodePly(back), bytes);
}

TEST(MeshIo, BigEndianPlyAndQuads) {
    // A unit square as one quad, big-endian float32 coordinates and uint16 indices.
    std::string h =
        "ply\nformat binary_big_endian 1.0\nelement vertex 4\nproperty float x\nproperty float y\n"
        "property float z\nelement face 1\nproperty list uchar ushort vertex_indices\nend_header\n";
    auto be32 = [&](float f) {
        uint32_t u;
        std::memcpy(&u, &f, 4);
        for (int k = 3; k >= 0; --k) h.push_back(char((u >> (8 * k)) & 0xff));
    };
    const float pts[4][3] = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}};
    for (const auto& p : pts)
        for (float c : p) be32(c);
    h.push_back(4);
    for (int i = 0; i < 4; ++i) {
        h.push_back(0);
        h.push_back(char(i));
    }
    Mesh m;
    Status s = parse(h, &m);
    ASSERT_TRUE(s.ok()) << s.message;
    ASSERT_EQ(m.triangles.size(), 2u);
    EXPECT_EQ(m.positions[2][0], 1.0);
    EXPECT_EQ(m.positions[2][1], 1.0);
}

TEST(MeshIo, ObjWithSlashesNegativeIndicesAndPolygons) {
    Mesh m;
    Status s = parse("# cube side\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvn 0 0 1\nf 1/1/1 2//1 3 -1\n", &m,
                     MeshFileFormat::Obj);
    ASSERT_TRUE(s.ok()) << s.message;
    ASSERT_EQ(m.triangles.size(), 2u);
    EXPECT_EQ(m.triangles[1][2], 3u);
}

TEST(MeshIo, OffWithColoursAndComments) {
    Mesh m;
    Status s = parse(
        "COFF\n# comment\n4 4 6\n0 0 0 255 0 0 255\n1 0 0 1 1 1 1\n0 1 0 1 1 1 1\n0 0 1 1 1 1 1\n"
        "3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3 255 0 0\n",
        &m);
    ASSERT_TRUE(s.ok()) << s.message;
    EXPECT_TRUE(checkClosedManifold(m, "off").ok());
}

TEST(MeshIo, ErrorsNameTheFieldAndTheProblem) {
    struct Case {
        std::string text;
        std::string expect;
    };
    const std::string hdr =
        "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\n"
        "property float y\nproperty float z\nelement face 1\n"
        "property list uchar uint vertex_indices\nend_header\n";
    const std::vector<Case> cases = {
        {"ply\nformat ascii 2.0\nend_header\n", "format"},
        {"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nelement face 0\n"
         "property list uchar int vertex_indices\nend_header\n0\n",
         "x, y, z"},
        {"ply\nformat ascii 1.0\nelement vertex 99999999999\nproperty float x\nproperty float y\nproperty float z\n"
         "element face 0\nproperty list uchar int vertex_indices\nend_header\n",
         "exceeds the limit"},
        {hdr + std::string(10, '\0'), "truncated"},
        {"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
         "element face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n",
         "out of range"},
        {"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
         "element face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 nan\n0 1 0\n3 0 1 2\n",
         "finite"},
        {"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
         "element face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n200 0 1 2\n",
         "truncated"},
        {"OFF\n3 1 0\n0 0 0\n1 0 0\n", "truncated"},
        {"OFF\n-3 1 0\n", "non-negative"},
        {"OFF\n3 1\n0 0 0\n1 0 0\n0 1 0\n2 0 1\n", "corner count"},
        {"v 0 0 0\nv 1 0 0\nf 1 2 3\n", "out of range"},
        {"v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1 2 0\n", "bad vertex index"},
        {"v 1 2\n", "expected x y z"},
        {"# nothing\n", "no faces"},
    };
    for (const Case& c : cases) {
        Mesh m;
        Status s = parse(c.text, &m);
        EXPECT_FALSE(s.ok()) << c.text;
        EXPECT_NE(s.message.find("test.mesh"), std::string::npos) << s.message;
        EXPECT_NE(s.message.find(c.expect), std::string::npos) << "expected '" << c.expect << "' in: " << s.message;
        EXPECT_TRUE(m.positions.empty() && m.triangles.empty());
    }
}

TEST(MeshIo, PlyMagicIsChecked) {
    Mesh m;
    Status s = parse("plx\nformat ascii 1.0\n", &m, MeshFileFormat::Ply);
    EXPECT_FALSE(s.ok());
    EXPECT_NE(s.message.find("magic"), std::string::npos) << s.message;
}

TEST(MeshIo, LimitsAreCheckedBeforeAllocation) {
    MeshLimits limits;
    limits.max_vertices = 2;
    Mesh m;
    Status s = parse(kTetraPlyAscii, &m, MeshFileFormat::Auto, limits);
    EXPECT_FALSE(s.ok());
    EXPECT_NE(s.message.find("limit"), std::string::npos) << s.message;
    limits = {};
    limits.max_file_bytes = 10;
    EXPECT_FALSE(parse(kTetraPlyAscii, &m, MeshFileFormat::Auto, limits).ok());
    limits = {};
    limits.max_face_vertices = 3;
    EXPECT_FALSE(parse("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n", &m, MeshFileFormat::Obj, limits).ok());
}

TEST(MeshIo, ClosedManifoldCheckFindsEachDefect) {
    Mesh tetra;
    ASSERT_TRUE(parse(kTetraPlyAscii, &tetra).ok());
    Mesh flipped = tetra;
    std::swap(flipped.triangles[0][1], flipped.triangles[0][2]);
    EXPECT_NE(checkClosedManifold(flipped, "m").message.find("same direction"), std::string::npos);
    Mesh inward = tetra;
    flipOrientation(&inward);
    EXPECT_NE(checkClosedManifold(inward, "m").message.find("orientation"), std::string::npos);
    Mesh degenerate = tetra;
    degenerate.triangles[0] = {0, 0, 1};
    EXPECT_NE(checkClosedManifold(degenerate, "m").message.find("degenerate"), std::string::npos);
    // Two tetrahedra sharing one vertex: closed and edge-manifold, not vertex-manifold.
    Mesh bowtie = tetra;
    for (int k = 1; k < 4; ++k)
        bowtie.positions.push_back(
            {-tetra.positions[size_t(k)][0], -tetra.positions[size_t(k)][1], -tetra.positions[size_t(k)][2]});
    for (const auto& t : tetra.triangles) {
        std::array<uint32_t, 3> u{};
        for (int k = 0; k < 3; ++k) u[size_t(k)] = t[size_t(k)] == 0 ? 0 : t[size_t(k)] + 3;
        bowtie.triangles.push_back(u);
    }
    EXPECT_NE(checkClosedManifold(bowtie, "m").message.find("fan"), std::string::npos)
        << checkClosedManifold(bowtie, "m").message;
}

// Issue 16: an element with rows of no bytes made parsePly spin for ~9e18 rows. Both reproducers
// (ascii from the report, binary from fuzz_mesh) must be refused at once, naming the element.
TEST(MeshIo, ElementWithoutPropertiesIsRefusedNotLoopedOver) {
    for (const char* file : {"repro_empty_element_hang_ascii.ply", "repro_empty_element_hang_le.ply"}) {
        const std::string bytes = test::readFileBytes(std::string(IBVR_TEST_SOURCE_DIR) + "/corpus/mesh/" + file);
        ASSERT_FALSE(bytes.empty()) << file;
        ASSERT_TRUE(test::finishesWithin(10,
                                         [&] {
                                             Mesh m;
                                             Status s =
                                                 parse(bytes, &m, MeshFileFormat::Ply);  // as readMesh takes a .ply
                                             if (s.ok() || s.message.find("test.mesh: element ") == std::string::npos)
                                                 std::abort();
                                         }))
            << file << ": the reader hung or did not name the element";
        Mesh m;
        Status s = parse(bytes, &m, MeshFileFormat::Ply);
        EXPECT_FALSE(s.ok()) << file;
        EXPECT_NE(s.message.find("no properties"), std::string::npos) << s.message;
    }
}

// Rows are checked against the bytes after the header before any is read: counts that the body
// cannot hold fail with the element's name, in every format, whatever the caps allow.
TEST(MeshIo, ElementCountsMustFitTheBody) {
    const std::string head =
        "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\n"
        "property float y\nproperty float z\n";
    const std::string tri = std::string(36, '\0') + std::string("\x03\0\0\0\0\x01\0\0\0\x02\0\0\0", 13);
    Mesh m;
    // Counted lists: 1 byte per empty row at least, so 2^40 rows cannot fit in 49 bytes.
    std::string many = head +
                       "element extra 1099511627776\nproperty list uchar int l\nelement face 1\n"
                       "property list uchar int vertex_indices\nend_header\n" +
                       tri;
    Status s = parse(many, &m);
    ASSERT_FALSE(s.ok());
    EXPECT_NE(s.message.find("element extra: count 1099511627776 needs more than the 49 bytes"), std::string::npos)
        << s.message;
    // Overflow of count x row size is caught, not wrapped.
    std::string wrap = head +
                       "element extra 4611686018427387904\nproperty double a\nproperty double b\n"
                       "element face 1\nproperty list uchar int vertex_indices\nend_header\n" +
                       tri;
    s = parse(wrap, &m);
    ASSERT_FALSE(s.ok());
    EXPECT_NE(s.message.find("element extra"), std::string::npos) << s.message;
    // Ascii: one token of at least one character per property; a count of 0 needs nothing.
    std::string asc =
        "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
        "property float z\nelement none 0\nelement face 1\nproperty list uchar int vertex_indices\n"
        "end_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2";
    s = parse(asc, &m);
    EXPECT_TRUE(s.ok()) << s.message;  // the last token needs no separator after it
    std::string asc_short = asc;
    asc_short.replace(asc_short.find("vertex 3"), 8, "vertex 9");
    s = parse(asc_short, &m);
    ASSERT_FALSE(s.ok());
    EXPECT_NE(s.message.find("element vertex: count 9 needs more"), std::string::npos) << s.message;
}

// Replays tests/corpus/mesh (the fuzz_mesh seed corpus): every file parses or fails cleanly.
TEST(MeshIo, FuzzCorpusReplays) {
    namespace fs = std::filesystem;
    const fs::path dir = fs::path(IBVR_TEST_SOURCE_DIR) / "corpus" / "mesh";
    ASSERT_TRUE(fs::is_directory(dir)) << dir;
    size_t n = 0, ok = 0;
    for (const auto& e : fs::directory_iterator(dir)) {
        const std::string bytes = test::readFileBytes(e.path().string());
        Mesh m;
        Status s = parseMesh(reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size(), e.path().filename().string(),
                             MeshFileFormat::Auto, &m);
        ++n;
        if (s.ok()) {
            ++ok;
            (void)checkClosedManifold(m, "corpus");
        } else {
            EXPECT_FALSE(s.message.empty());
        }
    }
    EXPECT_GE(n, 8u);
    EXPECT_GE(ok, 3u);
}
