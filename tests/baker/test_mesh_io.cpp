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

} // namespace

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
    std::string h = "ply\nformat binary_big_endian 1.0\nelement vertex 4\nproperty float x\nproperty float y\n"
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
    Status s = parse("COFF\n# comment\n4 4 6\n0 0 0 255 0 0 255\n1 0 0 1 1 1 1\n0 1 0 1 1 1 1\n0 0 1 1 1 1 1\n"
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
    const std::string hdr = "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\n"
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
        bowtie.positions.push_back({-tetra.positions[size_t(k)][0], -tetra.positions[size_t(k)][1],
                                    -tetra.positions[size_t(k)][2]});
    for (const auto& t : tetra.triangles) {
        std::array<uint32_t, 3> u{};
        for (int k = 0; k < 3; ++k) u[size_t(k)] = t[size_t(k)] == 0 ? 0 : t[size_t(k)] + 3;
        bowtie.triangles.push_back(u);
    }
    EXPECT_NE(checkClosedManifold(bowtie, "m").message.find("fan"), std::string::npos)
        << checkClosedManifold(bowtie, "m").message;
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
