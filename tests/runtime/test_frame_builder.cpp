// tests/runtime/test_frame_builder.cpp: the renderer's per-frame work without GL (frame_builder.h)
// against closed forms: back-face culling and back-to-front order on cubes with and without a BSP,
// per-vertex views and weights against a brute-force ULR evaluation, the triangles' view unions and
// corner weights, their view buckets, the order of the corner runs, and views without a slot.
#include "../../runtime/src/frame_builder.h"
#include "../../runtime/src/slot_cache.h"
#include "../../runtime/src/ulr.h"
#include "runtime_test_util.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <set>
#include <vector>

using namespace ibvr::runtime;
using ibvr::test::makeCamera;
namespace formats = ibvr::formats;

namespace {

// An axis-aligned cube of half size h around `c`, outward-facing, appended to `m`: per face (axis
// a, sign s) 4 unshared vertices and 2 triangles, whose outward normal s * e_a and plane
// s * x_a = s * c_a + h are appended to `normals` and `offsets` (one per triangle).
void addCube(formats::ProxyMesh* m, const std::array<float, 3>& c, float h, std::vector<std::array<float, 3>>* normals,
             std::vector<float>* offsets) {
    for (int a = 0; a < 3; ++a)
        for (int s : {1, -1}) {
            const int u = (a + 1) % 3, v = (a + 2) % 3;  // e_u x e_v = e_a
            const uint32_t base = m->vertexCount();
            const int corner[4][2] = {{-1, -1}, {1, -1}, {1, 1}, {-1, 1}};  // counter-clockwise about +e_a
            for (const auto& q : corner) {
                std::array<float, 3> p = c;
                p[size_t(a)] += float(s) * h;
                p[size_t(u)] += float(q[0]) * h;
                p[size_t(v)] += float(q[1]) * h;
                m->positions.insert(m->positions.end(), p.begin(), p.end());
            }
            const uint32_t tris[2][3] = {{0, 1, 2}, {0, 2, 3}};
            for (const auto& t : tris) {
                for (int k = 0; k < 3; ++k) m->indices.push_back(base + t[s > 0 ? k : (3 - k) % 3]);
                std::array<float, 3> n = {0, 0, 0};
                n[size_t(a)] = float(s);
                normals->push_back(n);
                offsets->push_back(float(s) * c[size_t(a)] + h);
            }
        }
}

// Whether triangle t faces `eye` by its closed-form plane n.x = offset.
bool facesEye(const std::array<float, 3>& n, float offset, const Eye& eye) {
    if (eye.ortho) return n[0] * eye.to_viewer[0] + n[1] * eye.to_viewer[1] + n[2] * eye.to_viewer[2] > 0;
    return n[0] * eye.pos[0] + n[1] * eye.pos[1] + n[2] * eye.pos[2] > offset;
}

Eye pointEye(float x, float y, float z) {
    Eye e;
    e.pos[0] = x, e.pos[1] = y, e.pos[2] = z;
    return e;
}

Eye orthoEye(float x, float y, float z) {
    Eye e;
    e.ortho = true;
    const float l = std::sqrt(x * x + y * y + z * z);
    e.to_viewer[0] = x / l, e.to_viewer[1] = y / l, e.to_viewer[2] = z / l;
    return e;
}

std::vector<uint32_t> toVector(const HostVector<uint32_t>& v) { return std::vector<uint32_t>(v.begin(), v.end()); }

// The eyes of the culling and order tests: one beyond each face, beyond edges and corners, and
// orthographic ones.
std::vector<Eye> testEyes() {
    std::vector<Eye> eyes;
    for (int a = 0; a < 3; ++a)
        for (float s : {1.0f, -1.0f}) {
            float p[3] = {0.3f, -0.2f, 0.1f};
            p[a] = 9 * s;
            eyes.push_back(pointEye(p[0], p[1], p[2]));
        }
    eyes.push_back(pointEye(7, 5, -3));
    eyes.push_back(pointEye(-6, 8, 4));
    eyes.push_back(pointEye(0.5f, -7, 6));
    eyes.push_back(orthoEye(1, 0.2f, 0.1f));
    eyes.push_back(orthoEye(-1, 0.3f, -0.6f));
    eyes.push_back(orthoEye(0.1f, -0.2f, 1));
    return eyes;
}

TEST(FrameBuilder, TrianglePlanesAreTheOutwardPlanes) {
    formats::ProxyMesh m;
    std::vector<std::array<float, 3>> normals;
    std::vector<float> offsets;
    addCube(&m, {0.5f, -1, 2}, 1.5f, &normals, &offsets);
    Host host;
    FrameBuilder fb(&host);
    fb.init(m, 0);
    ASSERT_EQ(fb.trianglePlanes().size(), size_t(m.triangleCount()) * 4);
    for (uint32_t t = 0; t < m.triangleCount(); ++t) {
        const float* pl = &fb.trianglePlanes()[size_t(t) * 4];
        // (b - a) x (c - a) of a right triangle with legs 2h: length (2h)^2, along the outward normal.
        const float len = 4 * 1.5f * 1.5f;
        for (int i = 0; i < 3; ++i) EXPECT_FLOAT_EQ(pl[i], normals[t][size_t(i)] * len) << "triangle " << t;
        EXPECT_FLOAT_EQ(pl[3], -offsets[t] * len) << "triangle " << t;
    }
}

// Without a BSP: the front-facing triangles in index order.
TEST(FrameBuilder, CullsBackFacesWithoutBsp) {
    formats::ProxyMesh m;
    std::vector<std::array<float, 3>> normals;
    std::vector<float> offsets;
    addCube(&m, {0, 0, 0}, 1, &normals, &offsets);
    Host host;
    FrameBuilder fb(&host);
    fb.init(m, 0);
    for (const Eye& eye : testEyes()) {
        EXPECT_TRUE(fb.orderTriangles(m, {}, eye));
        std::vector<uint32_t> expected;
        for (uint32_t t = 0; t < m.triangleCount(); ++t)
            if (facesEye(normals[t], offsets[t], eye)) expected.push_back(t);
        EXPECT_EQ(toVector(fb.drawn()), expected);
        // An eye beyond one face sees that face alone; beyond a corner region, three faces.
        EXPECT_TRUE(expected.size() == 2 || expected.size() == 4 || expected.size() == 6);
    }
    // Eyes straight beyond a face: exactly its two triangles.
    fb.orderTriangles(m, {}, pointEye(0, 0, 5));
    EXPECT_EQ(toVector(fb.drawn()), (std::vector<uint32_t>{8, 9}));  // face (z, +): triangles 8, 9
    fb.orderTriangles(m, {}, pointEye(-5, 0, 0));
    EXPECT_EQ(toVector(fb.drawn()), (std::vector<uint32_t>{2, 3}));  // face (x, -)
}

// Two cubes A (x > 0, triangles 0-11) and B (x < 0, triangles 12-23) and their BSP: the root is the
// plane x = 0 (no triangles; A in front, B behind), each cube a chain of one node per triangle,
// each node's back child the next: a valid BSP of a convex cube, since every other face lies behind
// or on a face's plane. Back to front, the far cube's front faces come first, and within a chain
// the front-facing triangles come last to first.
TEST(FrameBuilder, BackToFrontWithBsp) {
    formats::ProxyMesh m;
    std::vector<std::array<float, 3>> normals;
    std::vector<float> offsets;
    addCube(&m, {3, 0, 0}, 1, &normals, &offsets);
    addCube(&m, {-3, 0.5f, 0}, 1, &normals, &offsets);
    std::vector<formats::BspNode> bsp(1 + m.triangleCount());
    bsp[0].plane[0] = 1;
    bsp[0].front = 1;
    bsp[0].back = 13;
    for (uint32_t t = 0; t < m.triangleCount(); ++t) {
        formats::BspNode& n = bsp[1 + t];
        for (int i = 0; i < 3; ++i) n.plane[i] = normals[t][size_t(i)];
        n.plane[3] = -offsets[t];
        n.first_triangle = t;
        n.triangle_count = 1;
        n.back = (t % 12 == 11) ? -1 : int32_t(t + 2);
    }
    Host host;
    FrameBuilder fb(&host);
    fb.init(m, 0);
    for (const Eye& eye : testEyes()) {
        ASSERT_TRUE(fb.orderTriangles(m, bsp, eye));
        const bool a_far = eye.ortho ? eye.to_viewer[0] < 0 : eye.pos[0] < 0;
        std::vector<uint32_t> expected;
        for (uint32_t cube : {a_far ? 0u : 1u, a_far ? 1u : 0u})
            for (uint32_t t = cube * 12 + 12; t-- > cube * 12;)
                if (facesEye(normals[t], offsets[t], eye)) expected.push_back(t);
        EXPECT_EQ(toVector(fb.drawn()), expected);
        // For eyes roughly along the x axis, where one cube hides part of the other: each triangle
        // of the cube drawn first is farther from the eye (summed squared distance of its corners,
        // or depth along the viewing direction when orthographic) than each of the other cube's.
        const float* e = eye.ortho ? eye.to_viewer : eye.pos;
        if (std::fabs(e[0]) < 0.7f * std::sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2])) continue;
        const auto depth = [&](uint32_t t) {
            double d = 0;
            for (int c = 0; c < 3; ++c) {
                const float* p = &m.positions[size_t(m.indices[size_t(t) * 3 + size_t(c)]) * 3];
                for (int i = 0; i < 3; ++i)
                    d += eye.ortho ? -double(p[i]) * e[i] : (double(p[i]) - e[i]) * (double(p[i]) - e[i]);
            }
            return d;
        };
        for (size_t i = 0; i < expected.size(); ++i)
            for (size_t j = i + 1; j < expected.size(); ++j)
                if (expected[i] / 12 != expected[j] / 12) {
                    EXPECT_GT(depth(expected[i]), depth(expected[j]));
                }
    }
    // A tree that reaches a node twice is reported, and its triangles are drawn once.
    std::vector<formats::BspNode> shared = bsp;
    shared[0].back = 1;
    EXPECT_FALSE(fb.orderTriangles(m, shared, pointEye(9, 0.3f, 0.2f)));
    EXPECT_EQ(toVector(fb.drawn()), (std::vector<uint32_t>{1, 0}));  // face (x, +) of A
}

// A scene for the selection tests: a cube and key cameras around it.
struct SelectionScene {
    formats::ProxyMesh mesh;
    std::vector<std::array<float, 3>> normals;
    std::vector<float> offsets;
    std::vector<KeyCamera> cams;
    formats::Visibility vis;
    std::vector<uint8_t> excluded;
    ViewSelector selector;
    Eye eye = pointEye(4.5f, 2.5f, 1.5f);

    explicit SelectionScene(uint32_t k = 3) {
        addCube(&mesh, {0, 0, 0}, 1, &normals, &offsets);
        // 40 cameras on a Fibonacci sphere of radius 5, looking at the centre.
        const uint32_t n = 40;
        for (uint32_t i = 0; i < n; ++i) {
            const double z = 1 - (2 * i + 1.0) / n, r = std::sqrt(1 - z * z), phi = i * 2.399963229728653;
            const std::array<double, 3> cam_eye = {5 * r * std::cos(phi), 5 * r * std::sin(phi), 5 * z};
            const std::array<double, 3> up =
                std::fabs(z) > 0.9 ? std::array<double, 3>{1, 0, 0} : std::array<double, 3>{0, 0, 1};
            KeyCamera c;
            EXPECT_TRUE(makeKeyCamera(makeCamera(cam_eye, {0, 0, 0}, up, 60, 64, 64), &c));
            cams.push_back(c);
        }
        // Every view sees every vertex but for a scattered fifth of the pairs.
        vis.view_count = n;
        vis.words_per_vertex = 1;
        vis.bits.assign(mesh.vertexCount(), 0);
        for (uint32_t v = 0; v < mesh.vertexCount(); ++v)
            for (uint32_t view = 0; view < n; ++view)
                if ((v * 7 + view * 3) % 5 != 0) vis.bits[v] |= uint64_t(1) << view;
        excluded.assign(n, 0);
        excluded[5] = 1;
        const float centre[3] = {0, 0, 0};
        UlrParams params;
        params.k = k;
        selector.init(cams, centre, params);
        selector.beginFrame(eye);
    }

    // Brute force: every visible, not excluded view with a penalty, the k+1 best blended.
    uint32_t bruteForce(uint32_t vertex, uint32_t* views, float* weights) const {
        std::vector<Candidate> all;
        const float* p = &mesh.positions[size_t(vertex) * 3];
        for (uint32_t view = 0; view < cams.size(); ++view) {
            float pen;
            if (!vis.visible(vertex, view) || excluded[view]) continue;
            if (ulrPenalty(cams[view], p, eye, selector.params(), &pen)) all.push_back({view, pen});
        }
        std::sort(all.begin(), all.end(), [](const Candidate& a, const Candidate& b) {
            return a.penalty < b.penalty || (a.penalty == b.penalty && a.view < b.view);
        });
        const uint32_t k = selector.params().k;
        return ulrBlendWeights(all.data(), uint32_t(std::min<size_t>(all.size(), k + 1)), k, views, weights);
    }
};

TEST(FrameBuilder, VertexViewsEqualBruteForceUlr) {
    for (uint32_t k : {3u, 2u, 4u}) {
        SelectionScene s(k);
        Host host;
        FrameBuilder fb(&host);
        fb.init(s.mesh, uint32_t(s.cams.size()));
        fb.orderTriangles(s.mesh, {}, s.eye);
        ASSERT_EQ(fb.drawn().size(), 6u);  // faces +x, +y, +z
        fb.selectViews(s.mesh, s.vis, s.selector, s.excluded.data());
        for (uint32_t tri : fb.drawn())
            for (uint32_t c = 0; c < 3; ++c) {
                const uint32_t v = s.mesh.indices[size_t(tri) * 3 + c];
                uint32_t views[kMaxViewsPerVertex];
                float w[kMaxViewsPerVertex];
                const uint32_t n = s.bruteForce(v, views, w);
                ASSERT_EQ(fb.vertexViewCount(v), n) << "vertex " << v;
                EXPECT_GT(n, 0u);
                for (uint32_t j = 0; j < n; ++j) {
                    EXPECT_EQ(fb.vertexViews(v)[j], views[j]) << "vertex " << v;
                    EXPECT_FLOAT_EQ(fb.vertexWeights(v)[j], w[j]) << "vertex " << v;
                    EXPECT_NE(views[j], 5u);  // excluded
                    EXPECT_TRUE(s.vis.visible(v, views[j]));
                }
            }
    }
}

// A triangle blends the union of its corners' views, in order of first use; a corner's weight of a
// view is its vertex's weight of it, 0 when the vertex does not use it; each corner's sum is 1.
// needed() is every view used, by descending summed weight.
TEST(FrameBuilder, TriangleViewUnionAndCornerWeights) {
    for (uint32_t k : {3u, 4u}) {
        SCOPED_TRACE(k);
        SelectionScene s(k);
        Host host;
        FrameBuilder fb(&host);
        fb.init(s.mesh, uint32_t(s.cams.size()));
        fb.orderTriangles(s.mesh, {}, s.eye);
        fb.selectViews(s.mesh, s.vis, s.selector, s.excluded.data());
        std::vector<double> importance(s.cams.size(), 0.0);
        std::set<uint32_t> used;
        uint32_t most = 0;
        for (size_t t = 0; t < fb.drawn().size(); ++t) {
            const uint32_t tri = fb.drawn()[t];
            std::vector<uint32_t> expected;
            for (uint32_t c = 0; c < 3; ++c) {
                const uint32_t v = s.mesh.indices[size_t(tri) * 3 + c];
                for (uint32_t j = 0; j < fb.vertexViewCount(v); ++j)
                    if (std::find(expected.begin(), expected.end(), fb.vertexViews(v)[j]) == expected.end())
                        expected.push_back(fb.vertexViews(v)[j]);
            }
            const uint32_t count = fb.triangleViewCount(t);
            ASSERT_EQ(count, expected.size()) << "triangle " << tri;
            ASSERT_LE(count, kMaxViewsPerTriangle);
            most = std::max(most, count);
            for (uint32_t j = 0; j < count; ++j) EXPECT_EQ(fb.triangleViews(t)[j], expected[j]);
            for (uint32_t c = 0; c < 3; ++c) {
                const uint32_t v = s.mesh.indices[size_t(tri) * 3 + c];
                double sum = 0;
                for (uint32_t j = 0; j < count; ++j) {
                    const uint32_t view = expected[j];
                    float w = 0;
                    for (uint32_t i = 0; i < fb.vertexViewCount(v); ++i)
                        if (fb.vertexViews(v)[i] == view) w = fb.vertexWeights(v)[i];
                    EXPECT_EQ(fb.cornerWeights(t, c)[j], w)
                        << "triangle " << tri << " corner " << c << " view " << view;
                    sum += fb.cornerWeights(t, c)[j];
                    importance[view] += w;
                    used.insert(view);
                }
                EXPECT_NEAR(sum, 1.0, 1e-5) << "triangle " << tri << " corner " << c;
            }
        }
        // The scene must make corners disagree, or the union is not exercised.
        EXPECT_GT(most, k);
        ASSERT_EQ(fb.needed().size(), used.size());
        EXPECT_EQ(std::set<uint32_t>(fb.needed().begin(), fb.needed().end()), used);
        for (size_t i = 0; i < fb.needed().size(); ++i) {
            const uint32_t view = fb.needed()[i];
            EXPECT_NEAR(fb.importance(view), importance[view], 1e-5);
            if (i > 0) {
                EXPECT_GE(fb.importance(fb.needed()[i - 1]), fb.importance(view));
            }
        }
    }
}

TEST(FrameBuilder, BucketIsTheSmallestThatHoldsTheViewCount) {
    // The buckets of 1..12 views: {3, 4, 6, 9, 12}.
    const uint32_t expected[13] = {0, 0, 0, 0, 1, 2, 2, 3, 3, 3, 4, 4, 4};
    static_assert(kMaxViewsPerTriangle == 12);
    EXPECT_EQ(std::vector<uint32_t>(std::begin(kViewBuckets), std::end(kViewBuckets)),
              (std::vector<uint32_t>{3, 4, 6, 9, 12}));
    for (uint32_t n = 1; n <= kMaxViewsPerTriangle; ++n) EXPECT_EQ(bucketOf(n), expected[n]) << n << " views";

    SelectionScene s;
    Host host;
    FrameBuilder fb(&host);
    fb.init(s.mesh, uint32_t(s.cams.size()));
    fb.orderTriangles(s.mesh, {}, s.eye);
    fb.selectViews(s.mesh, s.vis, s.selector, s.excluded.data());
    const std::vector<int32_t> slots(s.cams.size(), 0);
    fb.buildCorners(s.mesh, slots.data(), false, 1);
    std::set<uint32_t> buckets;
    for (size_t t = 0; t < fb.drawn().size(); ++t) {
        const uint32_t n = fb.triangleViewCount(t);
        const uint32_t b = n <= 3 ? 0 : n <= 4 ? 1 : n <= 6 ? 2 : n <= 9 ? 3 : 4;
        EXPECT_EQ(fb.triangleBucket(t), b) << n << " views";
        buckets.insert(b);
    }
    EXPECT_GE(buckets.size(), 2u);  // the scene reaches past the first bucket
    // With 4 views per vertex, triangles reach past the 6-view bucket (this scene's corners share
    // too many views to pass 9; bucketOf's table above covers 10..12).
    {
        SelectionScene s4(4);
        FrameBuilder fb4(&host);
        fb4.init(s4.mesh, uint32_t(s4.cams.size()));
        fb4.orderTriangles(s4.mesh, {}, s4.eye);
        fb4.selectViews(s4.mesh, s4.vis, s4.selector, s4.excluded.data());
        fb4.buildCorners(s4.mesh, slots.data(), false, 1);
        uint32_t most = 0;
        for (size_t t = 0; t < fb4.drawn().size(); ++t) {
            const uint32_t n = fb4.triangleViewCount(t);
            most = std::max(most, n);
            EXPECT_EQ(fb4.triangleBucket(t), bucketOf(n));
            EXPECT_GE(kViewBuckets[fb4.triangleBucket(t)], n);
        }
        EXPECT_GT(most, 6u);
    }
    // All layers: every triangle in the last bucket.
    fb.buildCorners(s.mesh, slots.data(), true, 2);
    for (size_t t = 0; t < fb.drawn().size(); ++t) EXPECT_EQ(fb.triangleBucket(t), kBucketCount - 1);
}

// The corners of drawn triangle t, as buildCorners must write them for `slots`.
void expectCorners(const SelectionScene& s, const FrameBuilder& fb, const std::vector<int32_t>& slots, size_t t,
                   const Corner* corners) {
    const uint32_t tri = fb.drawn()[t], count = fb.triangleViewCount(t);
    for (uint32_t c = 0; c < 3; ++c) {
        const Corner& k = corners[c];
        const uint32_t v = s.mesh.indices[size_t(tri) * 3 + c];
        for (int i = 0; i < 3; ++i) EXPECT_EQ(k.pos[i], s.mesh.positions[size_t(v) * 3 + size_t(i)]);
        EXPECT_EQ(uint32_t(k.count), count);
        for (uint32_t j = 0; j < count; ++j) {
            const int32_t slot = slots[fb.triangleViews(t)[j]];
            EXPECT_EQ(k.slot[j], slot == SlotCache::kNone ? 0 : slot);
            EXPECT_EQ(k.weight[j], slot == SlotCache::kNone ? 0.0f : fb.cornerWeights(t, c)[j]);
        }
    }
}

// Nearest layer: each bucket's run holds its triangles front to back (the reverse of drawn()); all
// layers: one run in the last bucket, back to front.
TEST(FrameBuilder, CornerRunOrder) {
    SelectionScene s;
    Host host;
    FrameBuilder fb(&host);
    fb.init(s.mesh, uint32_t(s.cams.size()));
    fb.orderTriangles(s.mesh, {}, s.eye);
    fb.selectViews(s.mesh, s.vis, s.selector, s.excluded.data());
    std::vector<int32_t> slots(s.cams.size());
    for (size_t v = 0; v < slots.size(); ++v) slots[v] = int32_t(slots.size() - 1 - v);
    const size_t nd = fb.drawn().size();
    fb.buildCorners(s.mesh, slots.data(), false, 1);
    ASSERT_EQ(fb.corners().size(), nd * 3);
    EXPECT_EQ(fb.runStart(0), 0u);
    EXPECT_EQ(fb.runStart(kBucketCount), nd * 3);
    for (uint32_t b = 0; b < kBucketCount; ++b) {
        std::vector<size_t> expected;  // drawn triangles of bucket b, last drawn first
        for (size_t t = nd; t-- > 0;)
            if (fb.triangleBucket(t) == b) expected.push_back(t);
        ASSERT_EQ(fb.runStart(b + 1) - fb.runStart(b), expected.size() * 3) << "bucket " << b;
        for (size_t i = 0; i < expected.size(); ++i)
            expectCorners(s, fb, slots, expected[i], &fb.corners()[fb.runStart(b) + i * 3]);
    }
    fb.buildCorners(s.mesh, slots.data(), true, 2);
    ASSERT_EQ(fb.corners().size(), nd * 3);
    for (uint32_t b = 0; b < kBucketCount; ++b) EXPECT_EQ(fb.runStart(b), 0u);
    EXPECT_EQ(fb.runStart(kBucketCount), nd * 3);
    for (size_t t = 0; t < nd; ++t) expectCorners(s, fb, slots, t, &fb.corners()[t * 3]);
}

// A view without a slot keeps its place with weight 0 at every corner and is not counted as used;
// a triangle none of whose views has a slot is not drawn.
TEST(FrameBuilder, ViewsWithoutSlot) {
    SelectionScene s;
    Host host;
    FrameBuilder fb(&host);
    fb.init(s.mesh, uint32_t(s.cams.size()));
    fb.orderTriangles(s.mesh, {}, s.eye);
    fb.selectViews(s.mesh, s.vis, s.selector, s.excluded.data());
    const size_t nd = fb.drawn().size();
    // The most important view and every third one lose their slot.
    const uint32_t top = fb.needed()[0];
    std::vector<int32_t> slots(s.cams.size());
    for (uint32_t v = 0; v < slots.size(); ++v) slots[v] = (v == top || v % 3 == 0) ? SlotCache::kNone : int32_t(v + 1);
    for (bool all_layers : {false, true}) {
        const uint64_t frame = all_layers ? 8 : 7;
        fb.buildCorners(s.mesh, slots.data(), all_layers, frame);
        std::set<uint32_t> used;
        size_t drawn = 0;
        for (size_t t = 0; t < nd; ++t) {
            bool any = false;
            for (uint32_t j = 0; j < fb.triangleViewCount(t); ++j)
                if (slots[fb.triangleViews(t)[j]] != SlotCache::kNone) {
                    any = true;
                    used.insert(fb.triangleViews(t)[j]);
                }
            drawn += any;
            if (!any) {
                EXPECT_EQ(fb.triangleBucket(t), kBucketCount);
            }
        }
        ASSERT_EQ(fb.corners().size(), drawn * 3);
        bool lost_one = false;
        for (const Corner& k : fb.corners())
            for (uint32_t j = 0; j < k.count; ++j) {
                // The slot is the view's + 1 here; 0 marks a view without one.
                if (k.slot[j] == 0) {
                    EXPECT_EQ(k.weight[j], 0.0f);
                    lost_one = true;
                } else {
                    EXPECT_NE(slots[k.slot[j] - 1u], SlotCache::kNone);
                }
            }
        EXPECT_TRUE(lost_one);
        EXPECT_EQ(fb.viewsUsed(), used.size());
        for (uint32_t v = 0; v < s.cams.size(); ++v) EXPECT_EQ(fb.usedIn(v, frame), used.count(v) == 1) << v;
        EXPECT_FALSE(fb.usedIn(top, frame));
    }
    // No slot at all: nothing to draw, nothing used.
    const std::vector<int32_t> none(s.cams.size(), SlotCache::kNone);
    fb.buildCorners(s.mesh, none.data(), false, 9);
    EXPECT_TRUE(fb.corners().empty());
    EXPECT_EQ(fb.viewsUsed(), 0u);
    for (uint32_t b = 0; b <= kBucketCount; ++b) EXPECT_EQ(fb.runStart(b), 0u);
    for (size_t t = 0; t < nd; ++t) EXPECT_EQ(fb.triangleBucket(t), kBucketCount);
}

}  // namespace
