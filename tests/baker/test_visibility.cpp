// tests/baker/test_visibility.cpp: per-vertex key-view visibility against a known occluder.
#include <ibvr/baker/proxy.h>
#include <ibvr/baker/visibility.h>

#include <gtest/gtest.h>

using namespace ibvr;
using namespace ibvr::baker;

namespace {

formats::Camera camAt(double ex, double ey, double ez) {
    formats::Camera c;
    c.eye[0] = ex;
    c.eye[1] = ey;
    c.eye[2] = ez;
    c.at[0] = 0;
    c.at[1] = 0;
    c.at[2] = 0;
    c.up[0] = 0;
    c.up[1] = 1;
    c.up[2] = 0;
    c.fov_deg = 40;
    c.width = 64;
    c.height = 64;
    return c;
}

void addSquare(Mesh* m, double half, double z) {
    const uint32_t b = uint32_t(m->positions.size());
    m->positions.push_back({-half, -half, z});
    m->positions.push_back({half, -half, z});
    m->positions.push_back({half, half, z});
    m->positions.push_back({-half, half, z});
    m->triangles.push_back({b, b + 1, b + 2});
    m->triangles.push_back({b, b + 2, b + 3});
}

}  // namespace

TEST(Visibility, VerticesBehindAnOccluderAreHiddenAndSeenFromTheSide) {
    // Big square at z = 1 in front of a small square at z = 0 (camera on +z).
    Mesh m;
    addSquare(&m, 1.0, 1.0);  // vertices 0..3 (occluder)
    addSquare(&m, 0.3, 0.0);  // vertices 4..7 (behind it from the front)
    const std::vector<formats::Camera> cams = {camAt(0, 0, 6), camAt(8, 0, 0.5), camAt(0, 0, -6)};
    VisibilityParams p;
    formats::Visibility vis = computeVisibility(m, m, cams, p);
    ASSERT_EQ(vis.view_count, 3u);
    ASSERT_EQ(vis.words_per_vertex, 1u);
    for (uint32_t v = 0; v < 4; ++v) EXPECT_TRUE(vis.visible(v, 0)) << v;
    for (uint32_t v = 4; v < 8; ++v) {
        EXPECT_FALSE(vis.visible(v, 0)) << v;  // occluded from the front
        EXPECT_TRUE(vis.visible(v, 1)) << v;   // seen from the side, past the occluder's edge
        EXPECT_TRUE(vis.visible(v, 2)) << v;   // from behind, the small square is in front
    }
    // From behind, the big square's corners lie outside the small square's shadow: still seen.
    for (uint32_t v = 0; v < 4; ++v) EXPECT_TRUE(vis.visible(v, 2)) << v;
}

TEST(Visibility, OutsideTheFrustumIsNotVisibleAndThreadsDoNotMatter) {
    Mesh m;
    addSquare(&m, 0.2, 0.0);
    m.positions.push_back({50, 0, 0});  // far outside the 40 degree view
    std::vector<formats::Camera> cams;
    for (int i = 0; i < 70; ++i) cams.push_back(camAt(0.01 * i, 0, 6));  // 70 views: two words per vertex
    VisibilityParams one;
    one.threads = 1;
    VisibilityParams many;
    many.threads = 3;
    auto a = computeVisibility(m, m, cams, one);
    auto b = computeVisibility(m, m, cams, many);
    EXPECT_EQ(a.words_per_vertex, 2u);
    EXPECT_EQ(a.bits, b.bits);
    for (uint32_t v = 0; v < 4; ++v)
        for (uint32_t k = 0; k < 70; ++k) EXPECT_TRUE(a.visible(v, k));
    for (uint32_t k = 0; k < 70; ++k) EXPECT_FALSE(a.visible(4, k));
}
