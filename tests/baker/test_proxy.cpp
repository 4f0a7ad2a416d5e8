// tests/baker/test_proxy.cpp: marching cubes, the wrapped iso proxy (closed, manifold, outer-only,
// holds every visible voxel), the sphere proxy, clipping with caps, and user meshes.
#include "proxy_test_volumes.h"
#include "test_util.h"

#include <ibvr/baker/mesh_io.h>
#include <ibvr/baker/proxy.h>

#include <gtest/gtest.h>

#include <cmath>

using namespace ibvr;
using namespace ibvr::baker;

namespace {

size_t countOutsideBrute(const Mesh& m, const std::vector<std::array<double, 3>>& pts) {
    size_t n = 0;
    for (const auto& p : pts) n += pointInsideClosedMesh(m, p) ? 0 : 1;
    return n;
}

}  // namespace

TEST(MarchingCubes, BallIsClosedOutwardWithTheBallsVolume) {
    auto vol = test::makeVolume(33, test::ballField(0.7));
    Mesh m;
    ASSERT_TRUE(marchingCubes(*vol, 50.0, &m).ok());  // iso 50: radius 0.35
    EXPECT_TRUE(checkClosedManifold(m, "mc").ok()) << checkClosedManifold(m, "mc").message;
    const double expected = 4.0 / 3.0 * M_PI * std::pow(0.35, 3);
    EXPECT_NEAR(signedVolume(m), expected, 0.05 * expected);
}

TEST(MarchingCubes, SurfaceClosesAtTheBoxWhenTheDataTouchesIt) {
    // Everything above iso: the surface is the box itself (padding closes it).
    auto vol = test::makeVolume(9, [](double, double, double) { return 10.0f; });
    Mesh m;
    ASSERT_TRUE(marchingCubes(*vol, 5.0, &m).ok());
    EXPECT_TRUE(checkClosedManifold(m, "mc").ok()) << checkClosedManifold(m, "mc").message;
    // The box [-1, 1]^3 grown by at most a quarter voxel (0.0625) on every side.
    EXPECT_GT(signedVolume(m), 8.0);
    EXPECT_LT(signedVolume(m), std::pow(2.125, 3));
}

TEST(MarchingCubes, RejectsNonFiniteIso) {
    auto vol = test::makeVolume(5, test::ballField(0.5));
    Mesh m;
    EXPECT_FALSE(marchingCubes(*vol, NAN, &m).ok());
}

TEST(IsoProxy, ClosedManifoldOuterOnlyAndHoldsEveryVisibleVoxel) {
    // A thick visible shell (0.45 < r < 0.75) with a separate visible blob inside its cavity: the
    // outer-only proxy must be one closed component that holds both.
    auto vol = test::makeVolume(40, [](double x, double y, double z) {
        double r = std::sqrt(x * x + y * y + z * z);
        double shell = 100.0 * (1.0 - std::abs(r - 0.6) / 0.15);
        double blob = 100.0 * (1.0 - std::sqrt((x - 0.1) * (x - 0.1) + y * y + z * z) / 0.2);
        return float(std::max(shell, blob));
    });
    auto tf = test::stepTf(20, 30);
    ProxyParams params;
    params.faces = 600;
    Mesh proxy;
    ProxyReport report;
    Status s = buildIsoProxy(*vol, tf, params, &proxy, &report);
    ASSERT_TRUE(s.ok()) << s.message;
    EXPECT_TRUE(checkClosedManifold(proxy, "proxy").ok());
    bool self = true;
    EXPECT_TRUE(meshIsClosedManifoldCgal(proxy, &self));
    EXPECT_FALSE(self);
    EXPECT_EQ(test::meshComponents(proxy), 1u);
    EXPECT_LE(proxy.triangles.size(), 700u);
    EXPECT_NEAR(report.iso, tf.lowestVisibleValue(0.01), 1e-9);
    const auto visible = test::visibleVoxels(*vol, tf);
    ASSERT_GT(visible.size(), 1000u);
    EXPECT_EQ(report.visible_voxels, visible.size());
    EXPECT_EQ(countOutsideBrute(proxy, visible), 0u);
    for (size_t t = 0; t < proxy.triangles.size(); ++t) EXPECT_EQ(proxy.faceFlags(t), kFaceOuter);
    // "Just outside": no vertex farther than a few voxels from the visible shell's outer radius.
    const double voxel = 2.0 / 39;
    for (const auto& p : proxy.positions) {
        double r = std::sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2]);
        EXPECT_LT(r, 0.75 + 6 * voxel);
    }
}

TEST(IsoProxy, FailsClearlyWhenNothingIsVisible) {
    auto vol = test::makeVolume(9, test::ballField(0.5));
    auto tf = test::stepTf(500, 600);  // above every value
    ProxyParams params;
    params.iso = 550;
    Mesh proxy;
    Status s = buildIsoProxy(*vol, tf, params, &proxy, nullptr);
    EXPECT_FALSE(s.ok());
    EXPECT_NE(s.message.find("visible"), std::string::npos) << s.message;
}

TEST(Clip, CutIsCappedClosedAndManifold) {
    auto vol = test::makeVolume(33, test::ballField(0.8));
    auto tf = test::stepTf(20, 30);
    ProxyParams params;
    params.faces = 800;
    params.clip = {{1, 0, 0, -0.1}, {0, 1, 1, 0.2}};  // x >= 0.1 and y + z >= -0.2
    Mesh proxy;
    Status s = buildIsoProxy(*vol, tf, params, &proxy, nullptr);
    ASSERT_TRUE(s.ok()) << s.message;
    EXPECT_TRUE(checkClosedManifold(proxy, "clipped").ok()) << checkClosedManifold(proxy, "clipped").message;
    bool self = true;
    EXPECT_TRUE(meshIsClosedManifoldCgal(proxy, &self));
    EXPECT_FALSE(self);
    size_t caps = 0, outer = 0;
    for (const auto& p : proxy.positions) {
        EXPECT_GE(p[0] - 0.1, -1e-9);
        EXPECT_GE((p[1] + p[2]) / std::sqrt(2.0) + 0.2 / std::sqrt(2.0), -1e-9);
    }
    for (size_t t = 0; t < proxy.triangles.size(); ++t) {
        const auto& tri = proxy.triangles[t];
        if (proxy.faceFlags(t) & kFaceOuter) {
            ++outer;
            continue;
        }
        ++caps;
        // A cap lies in one of the planes and faces the removed side.
        const auto& a = proxy.positions[tri[0]];
        const auto& b = proxy.positions[tri[1]];
        const auto& c = proxy.positions[tri[2]];
        double e1[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]}, e2[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]};
        double n[3] = {e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2], e1[0] * e2[1] - e1[1] * e2[0]};
        bool on_x = std::abs(a[0] - 0.1) < 1e-9 && std::abs(b[0] - 0.1) < 1e-9 && std::abs(c[0] - 0.1) < 1e-9;
        if (on_x)
            EXPECT_LT(n[0], 0);
        else
            EXPECT_LT(n[1] + n[2], 0);
    }
    EXPECT_GT(caps, 0u);
    EXPECT_GT(outer, 0u);
    // The clipped proxy still holds every visible voxel of the kept half-spaces.
    std::vector<std::array<double, 3>> kept;
    for (const auto& p : test::visibleVoxels(*vol, tf))
        if (p[0] > 0.1 + 1e-6 && p[1] + p[2] > -0.2 + 1e-6) kept.push_back(p);
    ASSERT_FALSE(kept.empty());
    EXPECT_EQ(countOutsideBrute(proxy, kept), 0u);
}

TEST(Clip, PlaneThatRemovesEverythingIsAnError) {
    Mesh m = makeIcosphere({0, 0, 0}, 1.0, 80);
    Status s = clipMesh(&m, {{1, 0, 0, -5}});  // keeps x >= 5
    EXPECT_FALSE(s.ok());
    EXPECT_NE(s.message.find("removes the whole proxy"), std::string::npos) << s.message;
    Mesh z = makeIcosphere({0, 0, 0}, 1.0, 80);
    EXPECT_FALSE(clipMesh(&z, {{0, 0, 0, 1}}).ok());  // zero normal
}

TEST(SphereProxy, IcosphereContainsItsSphereAndTheVisibleVoxels) {
    Mesh m = makeIcosphere({1, 2, 3}, 2.0, 1280);
    EXPECT_EQ(m.triangles.size(), 1280u);
    EXPECT_TRUE(checkClosedManifold(m, "ico").ok());
    // Every face plane is at least the radius from the centre: the polyhedron contains the sphere.
    for (const auto& t : m.triangles) {
        const auto& a = m.positions[t[0]];
        const auto& b = m.positions[t[1]];
        const auto& c = m.positions[t[2]];
        double e1[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]}, e2[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]};
        double n[3] = {e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2], e1[0] * e2[1] - e1[1] * e2[0]};
        double l = std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
        double d = (n[0] * (a[0] - 1) + n[1] * (a[1] - 2) + n[2] * (a[2] - 3)) / l;
        EXPECT_GE(d, 2.0 - 1e-9);
    }
    auto vol = test::makeVolume(25, test::ballField(0.5, 0.2, -0.1, 0.3));
    auto tf = test::stepTf(20, 30);
    ProxyParams params;
    params.faces = 300;
    Mesh proxy;
    ASSERT_TRUE(buildSphereProxy(*vol, tf, params, &proxy, nullptr).ok());
    EXPECT_GE(proxy.triangles.size(), 320u);  // the icosphere of 320, cut by the box planes
    EXPECT_EQ(countOutsideBrute(proxy, test::visibleVoxels(*vol, tf)), 0u);
}

// The sphere is cut to the box of the visible voxels, one voxel wider per axis, within the volume's
// box: a visible slab along the volume's bottom face gives a proxy no taller than the slab and lying
// on the face, every visible voxel inside, every face outer.
TEST(SphereProxy, CutToTheBoxOfTheVisibleVoxels) {
    const int n = 25;
    auto vol = test::makeVolume(n, [](double, double, double z) { return z < -0.6 ? 100.0f : 0.0f; });
    auto tf = test::stepTf(20, 30);
    const auto visible = test::visibleVoxels(*vol, tf);
    ASSERT_FALSE(visible.empty());
    const VolumeInfo& info = vol->info();
    double top = -1e30;
    for (const auto& p : visible) top = std::max(top, p[2]);
    ProxyParams params;
    params.faces = 1280;
    Mesh proxy;
    ASSERT_TRUE(buildSphereProxy(*vol, tf, params, &proxy, nullptr).ok());
    EXPECT_TRUE(checkClosedManifold(proxy, "proxy").ok());
    // The voxels of the bottom layer lie on the proxy's bottom face, so containment is "not
    // strictly outside" (CGAL's side test), not the brute parity test.
    double outside_by = 0;
    EXPECT_EQ(countPointsOutside(proxy, visible, &outside_by), 0u) << outside_by;
    const MeshBounds b = meshBounds(proxy);
    const auto box_lo = info.boxMin(), box_hi = info.boxMax();
    for (int a = 0; a < 3; ++a) {
        EXPECT_GE(b.min[a], box_lo[size_t(a)] - 1e-9) << "axis " << a;
        EXPECT_LE(b.max[a], box_hi[size_t(a)] + 1e-9) << "axis " << a;
    }
    EXPECT_NEAR(b.min[2], box_lo[2], 1e-9);  // on the volume's bottom face
    EXPECT_LE(b.max[2], top + info.spacing[2] + 1e-9);
    for (size_t t = 0; t < proxy.triangles.size(); ++t) EXPECT_EQ(proxy.faceFlags(t), kFaceOuter) << t;
}

TEST(UserProxy, InwardMeshIsFlippedOpenMeshIsRejected) {
    const std::string dir = test::makeTempDir("user_proxy");
    // A cube with every face wound inward.
    const std::string cube_in =
        "OFF\n8 12 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n0 0 1\n1 0 1\n1 1 1\n0 1 1\n"
        "3 0 1 2\n3 0 2 3\n3 4 6 5\n3 4 7 6\n3 0 4 5\n3 0 5 1\n3 1 5 6\n3 1 6 2\n3 2 6 7\n3 2 7 3\n3 3 7 4\n3 3 4 0\n";
    test::writeFileBytes(dir + "/cube.off", cube_in);
    Mesh m;
    Status s = loadUserProxy(dir + "/cube.off", ProxyParams{}, &m);
    ASSERT_TRUE(s.ok()) << s.message;
    EXPECT_NEAR(signedVolume(m), 1.0, 1e-12);
    // Drop the last face: a border appears.
    std::string open = cube_in;
    open.replace(open.find("8 12 0"), 6, "8 11 0");
    open.resize(open.size() - std::string("3 3 4 0\n").size());
    test::writeFileBytes(dir + "/open.off", open);
    s = loadUserProxy(dir + "/open.off", ProxyParams{}, &m);
    EXPECT_FALSE(s.ok());
    EXPECT_NE(s.message.find("open.off"), std::string::npos) << s.message;
    EXPECT_NE(s.message.find("not closed"), std::string::npos) << s.message;
    // Clipping a user mesh caps it.
    ProxyParams clip;
    clip.clip = {{0, 0, 1, -0.5}};
    s = loadUserProxy(dir + "/cube.off", clip, &m);
    ASSERT_TRUE(s.ok()) << s.message;
    EXPECT_NEAR(signedVolume(m), 0.5, 1e-9);
}

TEST(IsoProxy, SharedCtHeadProxyHoldsEveryVisibleVoxel) {
    IBVR_REQUIRE_VOLUME(path, "ct_head_headsq_64x64x93_int16.nrrd");
    std::unique_ptr<Volume> vol;
    ASSERT_TRUE(loadVolume(path, &vol).ok());
    TransferFunction tf;
    ASSERT_TRUE(loadTransferFunction("ct-bone", vol->info(), &tf).ok());
    ProxyParams params;
    params.faces = 3000;
    Mesh proxy;
    ProxyReport report;
    Status s = buildIsoProxy(*vol, tf, params, &proxy, &report);
    ASSERT_TRUE(s.ok()) << s.message;
    EXPECT_TRUE(checkClosedManifold(proxy, "head").ok());
    const auto visible = test::visibleVoxels(*vol, tf);
    double worst = 0;
    EXPECT_EQ(countPointsOutside(proxy, visible, &worst), 0u) << "worst " << worst;
    EXPECT_LE(proxy.triangles.size(), 3300u);
}

namespace {

// A 64^3 volume with what a coarse grid finds hardest: a visible shell around a cavity, a plate one
// voxel thick and a rod one voxel wide, each at arbitrary offsets to the blocks.
std::unique_ptr<MemoryVolume> coarseTestVolume() {
    const double voxel = 2.0 / 63;
    return test::makeVolume(64, [voxel](double x, double y, double z) {
        const double r = std::sqrt(x * x + y * y + z * z);
        double v = 100.0 * (1.0 - std::abs(r - 0.5) / 0.12);
        if (std::abs(x - 0.71) < 0.5 * voxel && std::abs(y) < 0.6 && std::abs(z) < 0.4) v = 100;                // plate
        if (std::abs(y + 0.73) < 0.5 * voxel && std::abs(z - 0.2) < 0.5 * voxel && std::abs(x) < 0.8) v = 100;  // rod
        return float(v);
    });
}

}  // namespace

TEST(IsoProxy, CoarseGridHoldsEveryVisibleVoxelAndItsTrilinearReach) {
    auto vol = coarseTestVolume();
    auto tf = test::stepTf(20, 30);
    ProxyParams params;
    params.faces = 2000;
    params.coarse_cells = 16;  // blocks of 4 voxels
    Mesh proxy;
    ProxyReport report;
    Status s = buildIsoProxy(*vol, tf, params, &proxy, &report);
    ASSERT_TRUE(s.ok()) << s.message;
    EXPECT_EQ(report.coarse_block, (std::array<int64_t, 3>{4, 4, 4}));
    EXPECT_TRUE(checkClosedManifold(proxy, "proxy").ok());
    bool self = true;
    EXPECT_TRUE(meshIsClosedManifoldCgal(proxy, &self));
    EXPECT_FALSE(self);
    const auto visible = test::visibleVoxels(*vol, tf);
    ASSERT_GT(visible.size(), 1000u);
    EXPECT_EQ(report.visible_voxels, visible.size());
    // Every visible voxel, and every point a trilinear sample can be visible at (one voxel around
    // each visible voxel, the 26 neighbours' positions).
    const double voxel = vol->info().spacing[0];
    std::vector<std::array<double, 3>> reach;
    for (const auto& p : visible)
        for (int dz = -1; dz <= 1; ++dz)
            for (int dy = -1; dy <= 1; ++dy)
                for (int dx = -1; dx <= 1; ++dx)
                    reach.push_back({p[0] + dx * voxel, p[1] + dy * voxel, p[2] + dz * voxel});
    double worst = 0;
    EXPECT_EQ(countPointsOutside(proxy, reach, &worst), 0u) << "worst " << worst;
    // Provenance says the proxy was contoured coarsely.
    const std::string meta = proxyMetadata("iso", vol->info(), tf, params, report);
    EXPECT_NE(meta.find("\"coarse_block\":[4,4,4]"), std::string::npos) << meta;
    // Still "just outside": nothing farther out than the coarse cells' reach (block + 1 voxel + half
    // a block to the contour, plus the wrap's offset) from the outermost visible matter.
    double outer = 0;
    for (const auto& p : visible) outer = std::max(outer, std::abs(p[0]));
    double max_x = -1;
    for (const auto& p : proxy.positions) max_x = std::max(max_x, p[0]);
    EXPECT_LT(max_x, outer + (4 + 1 + 2 + 1) * voxel);
}

TEST(IsoProxy, CoarseProxyIsTheSameForAnyThreadCount) {
    auto vol = coarseTestVolume();
    auto tf = test::stepTf(20, 30);
    ProxyParams params;
    params.faces = 1500;
    params.coarse_cells = 20;
    Mesh a, b;
    params.threads = 1;
    ASSERT_TRUE(buildIsoProxy(*vol, tf, params, &a, nullptr).ok());
    params.threads = 3;
    ASSERT_TRUE(buildIsoProxy(*vol, tf, params, &b, nullptr).ok());
    EXPECT_EQ(a.positions, b.positions);
    EXPECT_EQ(a.triangles, b.triangles);
}

TEST(IsoProxy, IntegerDataClassifiesThroughItsTableExactlyAsThroughTheTransferFunction) {
    // The same integer values, once as uint8 data (table) and once as float data (the TF per voxel),
    // with TF breakpoints between integers: the same visible set, hence the same proxy.
    auto f = test::makeVolume(48, [](double x, double y, double z) {
        return float(std::round(std::clamp(127.5 * (1 + std::sin(3 * x) * std::cos(2 * y) - z * z), 0.0, 255.0)));
    });
    VolumeInfo info = f->info();
    info.source_type = ScalarType::UInt8;
    MemoryVolume u(info, f->voxels());
    info.source_type = ScalarType::Float32;
    MemoryVolume g(info, f->voxels());
    auto tf = test::stepTf(150.5, 160.25);
    ProxyParams params;
    params.faces = 1200;
    params.coarse_cells = 16;
    Mesh a, b;
    ProxyReport ra, rb;
    ASSERT_TRUE(buildIsoProxy(u, tf, params, &a, &ra).ok());
    ASSERT_TRUE(buildIsoProxy(g, tf, params, &b, &rb).ok());
    EXPECT_GT(ra.visible_voxels, 100u);
    EXPECT_EQ(ra.visible_voxels, rb.visible_voxels);
    EXPECT_EQ(ra.checked_voxels, rb.checked_voxels);
    EXPECT_EQ(a.positions, b.positions);
    EXPECT_EQ(a.triangles, b.triangles);
}
