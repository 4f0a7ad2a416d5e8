// tests/runtime/test_runtime_math.cpp: the runtime's math without GL: ULR weights against closed
// forms, the pruned view search against brute force, camera and key-view texture matrices against
// the contract's pixel convention, eye recovery, BSP ordering, LRU slot bookkeeping and the fill of
// empty depth texels against a plain iterated dilation.
#include "../../runtime/src/bsp_order.h"
#include "../../runtime/src/camera_math.h"
#include "../../runtime/src/depth_fill.h"
#include "../../runtime/src/slot_cache.h"
#include "../../runtime/src/ulr.h"
#include "runtime_test_util.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

using namespace ibvr::runtime;
using ibvr::test::makeCamera;

namespace {

Candidate cand(uint32_t v, float p) { return {v, p}; }

TEST(UlrWeights, ClosedFormWithThreshold) {
    // Penalties 0.1, 0.2, 0.3 with the 4th at 0.4: w~ = (1 - p/0.4) / p = 7.5, 2.5, 0.8333.
    const Candidate best[4] = {cand(7, 0.1f), cand(3, 0.2f), cand(9, 0.3f), cand(1, 0.4f)};
    uint32_t views[3];
    float w[3];
    ASSERT_EQ(ulrBlendWeights(best, 4, 3, views, w), 3u);
    const double a = 7.5, b = 2.5, c = 0.25 / 0.3, s = a + b + c;
    EXPECT_EQ(views[0], 7u);
    EXPECT_EQ(views[1], 3u);
    EXPECT_EQ(views[2], 9u);
    EXPECT_NEAR(w[0], a / s, 1e-6);
    EXPECT_NEAR(w[1], b / s, 1e-6);
    EXPECT_NEAR(w[2], c / s, 1e-6);
}

TEST(UlrWeights, KthViewFadesToZeroContinuously) {
    // As the third penalty approaches the threshold its weight goes to 0 and the others' weights
    // approach the k=2 solution: no pop when the third view leaves the set.
    for (float third : {0.39f, 0.399f, 0.3999f}) {
        const Candidate best[4] = {cand(0, 0.1f), cand(1, 0.2f), cand(2, third), cand(3, 0.4f)};
        uint32_t views[3];
        float w[3];
        ASSERT_EQ(ulrBlendWeights(best, 4, 3, views, w), 3u);
        const double w2 = (0.4 - third) / (0.4 * third);
        EXPECT_NEAR(w[2], w2 / (10 + w2), 1e-5);
        EXPECT_NEAR(w[0], 7.5 / (10 + w2), 1e-5);
        EXPECT_LT(w[2], 2.6 * (0.4 - third) / third / 10 + 1e-6);  // -> 0 linearly at the threshold
    }
    const Candidate tie[4] = {cand(0, 0.1f), cand(1, 0.2f), cand(2, 0.4f), cand(3, 0.4f)};
    uint32_t views[3];
    float w[3];
    ASSERT_EQ(ulrBlendWeights(tie, 4, 3, views, w), 2u);
    EXPECT_NEAR(w[0], 0.75, 1e-6);
    EXPECT_NEAR(w[1], 0.25, 1e-6);
}

TEST(UlrWeights, EpipoleConsistent) {
    const Candidate best[4] = {cand(5, 0.0f), cand(1, 0.05f), cand(2, 0.06f), cand(3, 0.08f)};
    uint32_t views[3];
    float w[3];
    ASSERT_EQ(ulrBlendWeights(best, 4, 3, views, w), 3u);
    EXPECT_EQ(views[0], 5u);
    EXPECT_GT(w[0], 0.9999f);
}

TEST(UlrWeights, FewerCandidatesThanK) {
    const Candidate best[2] = {cand(0, 0.1f), cand(1, 0.3f)};
    uint32_t views[3];
    float w[3];
    ASSERT_EQ(ulrBlendWeights(best, 2, 3, views, w), 2u);
    EXPECT_NEAR(w[0], 0.75, 1e-6);  // 1/p normalised: 10 / (10 + 3.333)
    EXPECT_NEAR(w[1], 0.25, 1e-6);
    EXPECT_EQ(ulrBlendWeights(best, 0, 3, views, w), 0u);
}

TEST(UlrWeights, AllTiedGivesEqualWeights) {
    const Candidate best[4] = {cand(0, 0.2f), cand(1, 0.2f), cand(2, 0.2f), cand(3, 0.2f)};
    uint32_t views[3];
    float w[3];
    ASSERT_EQ(ulrBlendWeights(best, 4, 3, views, w), 3u);
    for (float x : w) EXPECT_NEAR(x, 1.0 / 3, 1e-6);
}

TEST(UlrPenalty, AngleResolutionAndFrustum) {
    KeyCamera cam;
    ASSERT_TRUE(makeKeyCamera(makeCamera({0, 0, 10}, {0, 0, 0}, {0, 1, 0}, 30, 64, 64), &cam));
    UlrParams params;
    params.resolution_weight = 0.5f;
    const float p[3] = {0, 0, 0};
    Eye eye;
    // Eye at 5 on a ray 30 degrees off: angle = pi/6, resolution = 0.5 * (1 - 5/10).
    eye.pos[0] = float(5 * std::sin(M_PI / 6));
    eye.pos[2] = float(5 * std::cos(M_PI / 6));
    float pen = 0;
    ASSERT_TRUE(ulrPenalty(cam, p, eye, params, &pen));
    EXPECT_NEAR(pen, M_PI / 6 + 0.25, 1e-5);
    // Eye farther than the key camera: no resolution penalty.
    eye.pos[0] = 0, eye.pos[2] = 20;
    ASSERT_TRUE(ulrPenalty(cam, p, eye, params, &pen));
    EXPECT_NEAR(pen, 0.0, 1e-6);
    // A vertex outside the key view's frustum (half-angle 15 degrees) is not a candidate.
    const float outside[3] = {4, 0, 0};
    EXPECT_FALSE(ulrPenalty(cam, outside, eye, params, &pen));
    const float behind[3] = {0, 0, 11};
    EXPECT_FALSE(ulrPenalty(cam, behind, eye, params, &pen));
    // Near the image border the field-of-view term rises smoothly (smoothstep over the outer 5%).
    const float edge = float(10 * std::tan(M_PI / 12));  // exactly at the border: e = 1
    const float near_edge[3] = {edge * 0.999f, 0, 0};
    eye.pos[0] = near_edge[0], eye.pos[1] = 0, eye.pos[2] = 20;
    ASSERT_TRUE(ulrPenalty(cam, near_edge, eye, params, &pen));
    EXPECT_GT(pen, 0.9f * kFovPenalty);
    const float inside[3] = {edge * 0.5f, 0, 0};
    eye.pos[0] = -inside[0], eye.pos[2] = 20;  // on the ray from the vertex through the key camera, farther
    ASSERT_TRUE(ulrPenalty(cam, inside, eye, params, &pen));
    EXPECT_NEAR(pen, 0.0, 1e-3);
}

TEST(UlrPenalty, OrthographicDirections) {
    KeyCamera cam;
    ASSERT_TRUE(makeKeyCamera(makeCamera({0, -10, 0}, {0, 0, 0}, {0, 0, 1}, 30, 32, 32, 4.0), &cam));
    Eye eye;
    eye.ortho = true;
    eye.to_viewer[0] = 0, eye.to_viewer[1] = float(-std::cos(0.3)), eye.to_viewer[2] = float(std::sin(0.3));
    float pen = 0;
    for (float x : {-1.0f, 0.0f, 1.5f}) {
        const float p[3] = {x, 0, 0.5f};
        ASSERT_TRUE(ulrPenalty(cam, p, eye, UlrParams{}, &pen));
        EXPECT_NEAR(pen, 0.3, 1e-5);  // the same angle for every vertex: no parallax
    }
}

// The pruned search must give exactly what visiting every view gives.
TEST(ViewSelector, PrunedSearchEqualsBruteForce) {
    std::mt19937 rng(7);
    std::uniform_real_distribution<float> u(-1, 1);
    std::vector<KeyCamera> cams;
    for (int i = 0; i < 200; ++i) {
        double d[3] = {u(rng), u(rng), u(rng)};
        const double l = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]) + 1e-9;
        const double r = 4 + 2 * (u(rng) + 1);
        KeyCamera c;
        ASSERT_TRUE(makeKeyCamera(
            makeCamera({d[0] / l * r, d[1] / l * r, d[2] / l * r}, {0, 0, 0},
                       std::fabs(d[2] / l) > 0.9 ? std::array<double, 3>{1, 0, 0} : std::array<double, 3>{0, 0, 1},
                       i % 7 == 0 ? 20 : 40, 64, 48, i % 11 == 0 ? 3.0 : 0.0),
            &c));
        cams.push_back(c);
    }
    const float centre[3] = {0, 0, 0};
    for (uint32_t k : {3u, 4u}) {
        UlrParams params;
        params.k = k;
        ViewSelector sel;
        sel.init(cams, centre, params);
        std::vector<uint64_t> vis(4);
        std::vector<uint8_t> excluded(cams.size(), 0);
        excluded[3] = 1;
        for (int trial = 0; trial < 200; ++trial) {
            Eye eye;
            eye.ortho = trial % 5 == 0;
            const float e[3] = {u(rng) * 8, u(rng) * 8, u(rng) * 8};
            const float el = std::sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2]);
            for (int a = 0; a < 3; ++a) {
                eye.pos[a] = e[a];
                eye.to_viewer[a] = e[a] / el;
            }
            sel.beginFrame(eye);
            for (auto& w : vis) w = (uint64_t(rng()) << 32) | rng();
            const float p[3] = {u(rng), u(rng), u(rng)};
            uint32_t views[kMaxViewsPerVertex], bviews[kMaxViewsPerVertex];
            float w[kMaxViewsPerVertex], bw[kMaxViewsPerVertex];
            const uint32_t n = sel.select(p, vis.data(), excluded.data(), views, w);
            // Brute force: the k + 1 best (the last one is the threshold).
            std::vector<Candidate> all;
            for (uint32_t v = 0; v < cams.size(); ++v) {
                float pen;
                if (!((vis[v >> 6] >> (v & 63)) & 1) || excluded[v]) continue;
                if (ulrPenalty(cams[v], p, eye, sel.params(), &pen)) all.push_back({v, pen});
            }
            std::sort(all.begin(), all.end(), [](const Candidate& a, const Candidate& b) {
                return a.penalty < b.penalty || (a.penalty == b.penalty && a.view < b.view);
            });
            const uint32_t bn =
                ulrBlendWeights(all.data(), uint32_t(std::min<size_t>(all.size(), k + 1)), k, bviews, bw);
            ASSERT_EQ(n, bn) << "k " << k << ", trial " << trial;
            for (uint32_t i = 0; i < n; ++i) {
                EXPECT_EQ(views[i], bviews[i]) << "k " << k << ", trial " << trial;
                EXPECT_FLOAT_EQ(w[i], bw[i]) << "k " << k << ", trial " << trial;
            }
        }
    }
}

// The key texel and viewport pixel sizes that decide whether key views are minified.
TEST(CameraMatrices, KeyTexelAndPixelSizes) {
    const float origin[3] = {0, 0, 0}, behind[3] = {0, -20, 0};
    const auto persp = makeCamera({0, -10, 0}, {0, 0, 0}, {0, 0, 1}, 30, 512, 256);
    const double texel = 2 * 10 * std::tan(15 * M_PI / 180) / 256;
    EXPECT_NEAR(keyTexelSize(persp, origin), texel, 1e-9);
    EXPECT_EQ(keyTexelSize(persp, behind), 0.0);
    const auto ortho = makeCamera({0, -10, 0}, {0, 0, 0}, {0, 0, 1}, 0, 300, 200, 3.0);
    EXPECT_NEAR(keyTexelSize(ortho, origin), 3.0 / 200, 1e-12);
    float view[16], proj[16];
    ASSERT_TRUE(cameraMatrices(persp, 0.5, 50, view, proj));
    // Its own viewport: square pixels of the key texel's size; half the size: twice as large.
    EXPECT_NEAR(pixelSizeAt(view, proj, 512, 256, origin), texel, 1e-6);
    EXPECT_NEAR(pixelSizeAt(view, proj, 256, 128, origin), 2 * texel, 1e-6);
    // A viewport that stretches the image (256 x 256 for a 2:1 projection): the finer axis.
    EXPECT_NEAR(pixelSizeAt(view, proj, 256, 256, origin), texel, 1e-6);
    EXPECT_EQ(pixelSizeAt(view, proj, 512, 256, behind), 0.0);
    EXPECT_EQ(pixelSizeAt(view, proj, 0, 256, origin), 0.0);
    ASSERT_TRUE(cameraMatrices(ortho, 0.5, 50, view, proj));
    EXPECT_NEAR(pixelSizeAt(view, proj, 300, 200, origin), 3.0 / 200, 1e-6);
    EXPECT_NEAR(pixelSizeAt(view, proj, 150, 100, behind), 3.0 / 100, 1e-6);  // orthographic: any depth
}

// GL maps NDC x in [-1, 1] onto [0, W] in window coordinates, so pixel i's centre is at window
// x = i + 0.5; row j from the top is GL row H-1-j. The camera matrices must put the contract ray of
// pixel (i, j) there.
TEST(CameraMatrices, ContractPixelCentres) {
    for (double ortho : {0.0, 2.5}) {
        const auto cam = makeCamera({1, -4, 2}, {0.2, 0.1, -0.3}, {0, 0, 1}, 37, 40, 30, ortho);
        float view[16], proj[16];
        ASSERT_TRUE(cameraMatrices(cam, 0.5, 20, view, proj));
        for (auto [i, j] : {std::pair{0, 0}, std::pair{39, 29}, std::pair{17, 5}}) {
            double hit[3];
            // Any point on the pixel's ray: take where it meets z = 0.
            ASSERT_TRUE(ibvr::test::pixelHitsPlaneZ0(cam, i + 0.5, j + 0.5, hit));
            double eye_p[4], clip[4];
            for (int r = 0; r < 4; ++r)
                eye_p[r] = view[r] * hit[0] + view[4 + r] * hit[1] + view[8 + r] * hit[2] + view[12 + r];
            for (int r = 0; r < 4; ++r)
                clip[r] =
                    proj[r] * eye_p[0] + proj[4 + r] * eye_p[1] + proj[8 + r] * eye_p[2] + proj[12 + r] * eye_p[3];
            const double wx = (clip[0] / clip[3] + 1) / 2 * 40, wy = (clip[1] / clip[3] + 1) / 2 * 30;
            EXPECT_NEAR(wx, i + 0.5, 1e-4);
            EXPECT_NEAR(wy, (29 - j) + 0.5, 1e-4);
            EXPECT_GT(clip[3], 0);
        }
    }
}

TEST(CameraMatrices, KeyTextureRowsHitTexelCentres) {
    for (double ortho : {0.0, 3.0}) {
        const auto cam = makeCamera({0.5, 3, 4}, {0, 0, 0}, {0, 1, 0}, 28, 50, 40, ortho);
        float rows[12];
        const uint32_t sw = 52, sh = 42;
        ASSERT_TRUE(keyTextureRows(cam, 0, 0, sw, sh, rows));
        for (auto [i, j] : {std::pair{0, 0}, std::pair{49, 39}, std::pair{20, 11}}) {
            double hit[3];
            ASSERT_TRUE(ibvr::test::pixelHitsPlaneZ0(cam, i + 0.5, j + 0.5, hit));
            double h[3];
            for (int r = 0; r < 3; ++r)
                h[r] = rows[r * 4] * hit[0] + rows[r * 4 + 1] * hit[1] + rows[r * 4 + 2] * hit[2] + rows[r * 4 + 3];
            ASSERT_GT(h[2], 0);
            // Texel (1 + i, 1 + j) of the slot (border of one), t counted from the slot's first row.
            EXPECT_NEAR(h[0] / h[2] * sw, 1 + i + 0.5, 1e-3);
            EXPECT_NEAR(h[1] / h[2] * sh, 1 + j + 0.5, 1e-3);
        }
    }
}

TEST(CameraMatrices, EyeRecoveredFromMatrices) {
    const auto persp = makeCamera({1, -4, 2}, {0, 0, 0}, {0, 0, 1}, 30, 64, 64);
    float view[16], proj[16];
    ASSERT_TRUE(cameraMatrices(persp, 0.1, 10, view, proj));
    Eye e;
    ASSERT_TRUE(eyeFromMatrices(view, proj, &e));
    EXPECT_FALSE(e.ortho);
    EXPECT_NEAR(e.pos[0], 1, 1e-4);
    EXPECT_NEAR(e.pos[1], -4, 1e-4);
    EXPECT_NEAR(e.pos[2], 2, 1e-4);
    const auto ortho = makeCamera({0, 0, 5}, {0, 0, 0}, {0, 1, 0}, 30, 64, 64, 2);
    ASSERT_TRUE(cameraMatrices(ortho, 0.1, 10, view, proj));
    ASSERT_TRUE(eyeFromMatrices(view, proj, &e));
    EXPECT_TRUE(e.ortho);
    EXPECT_NEAR(e.to_viewer[2], 1, 1e-5);
    const float zero[16] = {0};
    EXPECT_FALSE(eyeFromMatrices(zero, proj, &e));
}

TEST(CameraMatrices, RejectsDegenerateCameras) {
    float view[16], proj[16];
    EXPECT_FALSE(cameraMatrices(makeCamera({0, 0, 1}, {0, 0, 1}, {0, 1, 0}, 30, 8, 8), 0.1, 10, view, proj));
    EXPECT_FALSE(cameraMatrices(makeCamera({0, 0, 1}, {0, 0, 0}, {0, 0, 1}, 30, 8, 8), 0.1, 10, view, proj));
    EXPECT_FALSE(cameraMatrices(makeCamera({0, 0, 1}, {0, 0, 0}, {0, 1, 0}, 180, 8, 8), 0.1, 10, view, proj));
    EXPECT_FALSE(cameraMatrices(makeCamera({0, 0, 1}, {0, 0, 0}, {0, 1, 0}, 30, 8, 8), 0.0, 10, view, proj));
}

TEST(BspOrder, BackToFrontForBothSides) {
    // Root plane x = 0 with a front child (x > 0) and a back child (x < 0).
    std::vector<ibvr::formats::BspNode> nodes(3);
    nodes[0].plane[0] = 1;
    nodes[0].front = 1;
    nodes[0].back = 2;
    std::vector<uint32_t> order;
    std::vector<int64_t> stack;
    std::vector<uint8_t> seen;
    const double eye_front[4] = {5, 0, 0, 1}, eye_back[4] = {-5, 0, 0, 1}, dir_back[4] = {-1, 0, 0, 0};
    ASSERT_TRUE(bspBackToFront(nodes, eye_front, &order, &stack, &seen));
    EXPECT_EQ(order, (std::vector<uint32_t>{2, 0, 1}));
    ASSERT_TRUE(bspBackToFront(nodes, eye_back, &order, &stack, &seen));
    EXPECT_EQ(order, (std::vector<uint32_t>{1, 0, 2}));
    ASSERT_TRUE(bspBackToFront(nodes, dir_back, &order, &stack, &seen));
    EXPECT_EQ(order, (std::vector<uint32_t>{1, 0, 2}));
}

TEST(BspOrder, HostileTreesTerminate) {
    std::vector<ibvr::formats::BspNode> nodes(2);
    nodes[0].front = 1;
    nodes[1].front = 0;  // cycle
    nodes[1].back = 7;   // out of range
    std::vector<uint32_t> order;
    std::vector<int64_t> stack;
    std::vector<uint8_t> seen;
    const double eye[4] = {0, 0, 0, 1};
    EXPECT_FALSE(bspBackToFront(nodes, eye, &order, &stack, &seen));
    EXPECT_EQ(order.size(), 2u);
}

TEST(SlotCache, LeastRecentlyUsedAndFrameProtection) {
    SlotCache c;
    c.reset(2, 5);
    int32_t ev;
    EXPECT_EQ(c.acquire(0, 1, &ev), 0);
    EXPECT_EQ(ev, SlotCache::kNone);
    EXPECT_EQ(c.acquire(1, 1, &ev), 1);
    // Both slots are used in frame 1: nothing can be evicted for this frame.
    EXPECT_EQ(c.acquire(2, 1, &ev), SlotCache::kNone);
    EXPECT_FALSE(c.hasFreeOrEvictable(1));
    c.touch(0, 2);  // view 0 used in frame 2, view 1 not: view 1 is the LRU
    EXPECT_EQ(c.acquire(2, 2, &ev), 1);
    EXPECT_EQ(ev, 1);
    EXPECT_EQ(c.slotOf(1), SlotCache::kNone);
    EXPECT_EQ(c.slotOf(2), 1);
    c.release(2);
    EXPECT_EQ(c.residentCount(), 1u);
    EXPECT_EQ(c.acquire(4, 2, &ev), 1);
    EXPECT_EQ(ev, SlotCache::kNone);
}

// The fill's definition, done the slow way: blocks of 2x2 texels taking their texels' largest code,
// whole-grid passes over the blocks, each block without a code taking the largest code of its 8
// neighbours as they were before the pass until a pass changes nothing, then every texel without
// a code taking its block's.
std::vector<uint16_t> fillByPasses(const std::vector<uint16_t>& g, uint32_t w, uint32_t h, uint32_t* passes) {
    const uint32_t bw = (w + 1) / 2, bh = (h + 1) / 2;
    std::vector<uint16_t> b(size_t(bw) * bh, 0);
    for (uint32_t y = 0; y < h; ++y)
        for (uint32_t x = 0; x < w; ++x) b[(y / 2) * bw + x / 2] = std::max(b[(y / 2) * bw + x / 2], g[y * w + x]);
    *passes = 0;
    for (;;) {
        std::vector<uint16_t> n = b;
        bool changed = false;
        for (uint32_t y = 0; y < bh; ++y)
            for (uint32_t x = 0; x < bw; ++x) {
                if (b[y * bw + x]) continue;
                uint16_t best = 0;
                for (int dy = -1; dy <= 1; ++dy)
                    for (int dx = -1; dx <= 1; ++dx) {
                        const int nx = int(x) + dx, ny = int(y) + dy;
                        if ((dx || dy) && nx >= 0 && ny >= 0 && nx < int(bw) && ny < int(bh))
                            best = std::max(best, b[size_t(ny) * bw + nx]);
                    }
                if (best) n[y * bw + x] = best, changed = true;
            }
        if (!changed) break;
        b.swap(n);
        ++*passes;
    }
    std::vector<uint16_t> out = g;
    for (uint32_t y = 0; y < h; ++y)
        for (uint32_t x = 0; x < w; ++x)
            if (!out[y * w + x]) out[y * w + x] = b[(y / 2) * bw + x / 2];
    return out;
}

uint32_t fill(std::vector<uint16_t>* g, uint32_t w, uint32_t h) {
    std::vector<uint32_t> scratch(size_t(w) * h);
    return fillEmptyDepthCodes(g->data(), w, h, scratch.data());
}

TEST(DepthFill, BlocksTakeTheFarthestCodeBeforeTheirRing) {
    // 7 x 1, blocks {0, 1} {2, 3} {4, 5} {6}: codes 0x3000 at x = 1 and 0x3800 at x = 4. x = 0 and
    // 5 take their block's code; the block {2, 3} (ring 1, between both) takes the larger, as does
    // the block {6}.
    std::vector<uint16_t> g = {0, 0x3000, 0, 0, 0x3800, 0, 0};
    EXPECT_EQ(fill(&g, 7, 1), 1u);
    EXPECT_EQ(g, (std::vector<uint16_t>{0x3000, 0x3000, 0x3800, 0x3800, 0x3800, 0x3800, 0x3800}));
    // 6 x 6 texels, 3 x 3 blocks, the two top corner blocks coded (by one texel each). Ring 1 is
    // the middle row's left and centre blocks, the top centre and the middle right: the left block
    // has only the small corner before it, the others the large one. Ring 2 (the bottom row) sees
    // the centre, so takes the large code.
    std::vector<uint16_t> c(36, 0);
    c[0] = 0x2000;
    c[5] = 0x3c00;
    EXPECT_EQ(fill(&c, 6, 6), 2u);
    const uint16_t want[3][3] = {{0x2000, 0x3c00, 0x3c00}, {0x2000, 0x3c00, 0x3c00}, {0x3c00, 0x3c00, 0x3c00}};
    for (uint32_t y = 0; y < 6; ++y)
        for (uint32_t x = 0; x < 6; ++x) EXPECT_EQ(c[y * 6 + x], want[y / 2][x / 2]) << x << ", " << y;
    // Nothing coded: nothing to spread.
    std::vector<uint16_t> e(12, 0);
    EXPECT_EQ(fill(&e, 4, 3), 0u);
    EXPECT_EQ(e, std::vector<uint16_t>(12, 0));
}

TEST(DepthFill, EqualsIteratedDilationOnRandomGrids) {
    std::mt19937 rng(7);
    for (int trial = 0; trial < 300; ++trial) {
        const uint32_t w = 1 + rng() % 60, h = 1 + rng() % 60;
        const double density = std::pow(10.0, -3.0 * double(rng() % 1000) / 1000.0);  // 1 to 0.001
        std::vector<uint16_t> g(size_t(w) * h, 0);
        for (uint16_t& v : g)
            if (double(rng() % 100000) / 100000 < density) v = uint16_t(0x1000 + rng() % 0x2c01);  // in (0, 1]
        uint32_t passes = 0;
        const std::vector<uint16_t> want = fillByPasses(g, w, h, &passes);
        std::vector<uint16_t> got = g;
        EXPECT_EQ(fill(&got, w, h), passes) << "trial " << trial;
        ASSERT_EQ(got, want) << "trial " << trial << ": " << w << " x " << h;
        const bool any = std::any_of(g.begin(), g.end(), [](uint16_t v) { return v != 0; });
        EXPECT_EQ(std::count(got.begin(), got.end(), uint16_t(0)), any ? 0 : long(g.size())) << "trial " << trial;
    }
}

}  // namespace
