// tests/baker/test_bsp.cpp: BSP back-to-front order checked directly against the painter's rule on
// interpenetrating triangles: along every ray, a triangle hit nearer the eye is drawn later.
#include <ibvr/baker/bsp.h>
#include <ibvr/baker/proxy.h>

#include <gtest/gtest.h>

#include <cmath>
#include <random>

using namespace ibvr;
using namespace ibvr::baker;

namespace {

using V3 = std::array<double, 3>;

V3 sub(const V3& a, const V3& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
V3 crossp(const V3& a, const V3& b) {
    return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
double dotp(const V3& a, const V3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

// Ray-triangle distance (Moller-Trumbore), or -1.
double hit(const V3& o, const V3& d, const V3& a, const V3& b, const V3& c) {
    V3 e1 = sub(b, a), e2 = sub(c, a), h = crossp(d, e2);
    double det = dotp(e1, h);
    if (std::abs(det) < 1e-14) return -1;
    V3 s = sub(o, a);
    double u = dotp(s, h) / det;
    if (u < 1e-9 || u > 1 - 1e-9) return -1;
    V3 q = crossp(s, e1);
    double v = dotp(d, q) / det;
    if (v < 1e-9 || u + v > 1 - 1e-9) return -1;
    double t = dotp(e2, q) / det;
    return t > 0 ? t : -1;
}

double area(const Mesh& m) {
    double s = 0;
    for (const auto& t : m.triangles) {
        V3 n = crossp(sub(m.positions[t[1]], m.positions[t[0]]), sub(m.positions[t[2]], m.positions[t[0]]));
        s += 0.5 * std::sqrt(dotp(n, n));
    }
    return s;
}

// Checks the painter's order for `eye` on rays through random points of every triangle.
void checkPainter(const BspTree& tree, const V3& eye, std::mt19937& rng, int rays_per_triangle) {
    std::vector<uint32_t> order;
    bspBackToFront(tree.nodes, eye, &order);
    ASSERT_EQ(order.size(), tree.mesh.triangles.size());
    std::vector<size_t> rank(order.size());
    for (size_t i = 0; i < order.size(); ++i) rank[order[i]] = i;
    std::uniform_real_distribution<double> u01(0, 1);
    const Mesh& m = tree.mesh;
    for (size_t t = 0; t < m.triangles.size(); ++t) {
        for (int r = 0; r < rays_per_triangle; ++r) {
            double a = u01(rng), b = u01(rng);
            if (a + b > 1) {
                a = 1 - a;
                b = 1 - b;
            }
            const V3& p0 = m.positions[m.triangles[t][0]];
            const V3& p1 = m.positions[m.triangles[t][1]];
            const V3& p2 = m.positions[m.triangles[t][2]];
            V3 target{p0[0] + a * (p1[0] - p0[0]) + b * (p2[0] - p0[0]),
                      p0[1] + a * (p1[1] - p0[1]) + b * (p2[1] - p0[1]),
                      p0[2] + a * (p1[2] - p0[2]) + b * (p2[2] - p0[2])};
            V3 d = sub(target, eye);
            std::vector<std::pair<double, size_t>> hits;
            for (size_t k = 0; k < m.triangles.size(); ++k) {
                double h = hit(eye, d, m.positions[m.triangles[k][0]], m.positions[m.triangles[k][1]],
                               m.positions[m.triangles[k][2]]);
                if (h > 0) hits.push_back({h, k});
            }
            std::sort(hits.begin(), hits.end());
            for (size_t i = 1; i < hits.size(); ++i) {
                if (hits[i].first - hits[i - 1].first < 1e-7) continue;  // touching pieces of one surface
                // hits[i - 1] is nearer: it must be drawn after hits[i].
                ASSERT_GT(rank[hits[i - 1].second], rank[hits[i].second])
                    << "triangle " << hits[i - 1].second << " (nearer) drawn before " << hits[i].second;
            }
        }
    }
}

}  // namespace

TEST(Bsp, RandomInterpenetratingTrianglesDrawBackToFront) {
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> u(-1, 1);
    Mesh m;
    for (int t = 0; t < 40; ++t) {
        V3 c{u(rng), u(rng), u(rng)};
        for (int k = 0; k < 3; ++k)
            m.positions.push_back({c[0] + 0.8 * u(rng), c[1] + 0.8 * u(rng), c[2] + 0.8 * u(rng)});
        m.triangles.push_back({uint32_t(3 * t), uint32_t(3 * t + 1), uint32_t(3 * t + 2)});
    }
    BspTree tree;
    ASSERT_TRUE(buildBsp(m, BspParams{}, &tree).ok());
    EXPECT_GT(tree.splits, 0u);  // they interpenetrate, so some must be split
    EXPECT_NEAR(area(tree.mesh), area(m), 1e-9 * area(m));
    // Node ranges partition the triangles.
    std::vector<int> owner(tree.mesh.triangles.size(), 0);
    for (const auto& n : tree.nodes)
        for (uint32_t i = 0; i < n.triangle_count; ++i) ++owner[n.first_triangle + i];
    for (int o : owner) EXPECT_EQ(o, 1);
    for (int e = 0; e < 25; ++e) {
        V3 dir{u(rng), u(rng), u(rng)};
        double l = std::sqrt(dotp(dir, dir));
        V3 eye{dir[0] / l * 4, dir[1] / l * 4, dir[2] / l * 4};
        checkPainter(tree, eye, rng, 6);
    }
}

TEST(Bsp, ClosedProxyStaysSmallAndOrdered) {
    // An icosphere and a smaller one poking through it: a few splits, order still exact.
    Mesh a = makeIcosphere({0, 0, 0}, 1.0, 320);
    Mesh b = makeIcosphere({0.9, 0.2, 0.1}, 0.5, 80);
    const uint32_t base = uint32_t(a.positions.size());
    a.positions.insert(a.positions.end(), b.positions.begin(), b.positions.end());
    for (auto t : b.triangles) a.triangles.push_back({t[0] + base, t[1] + base, t[2] + base});
    BspTree tree;
    ASSERT_TRUE(buildBsp(a, BspParams{}, &tree).ok());
    // Planes of each sphere cut the other near their intersection curve; the fragments stay bounded.
    EXPECT_LT(tree.mesh.triangles.size(), a.triangles.size() * 3);
    std::mt19937 rng(3);
    std::uniform_real_distribution<double> u(-1, 1);
    for (int e = 0; e < 6; ++e) {
        V3 eye{3 * u(rng), 3 * u(rng), 3 + u(rng)};
        checkPainter(tree, eye, rng, 2);
    }
    // Deterministic.
    BspTree again;
    ASSERT_TRUE(buildBsp(a, BspParams{}, &again).ok());
    EXPECT_EQ(again.mesh.positions, tree.mesh.positions);
    EXPECT_EQ(again.mesh.triangles, tree.mesh.triangles);
}
