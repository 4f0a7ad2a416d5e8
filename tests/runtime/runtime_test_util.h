// tests/runtime/runtime_test_util.h: synthetic assets built in code (a subdivided quad proxy with
// analytic key views and known cameras), a shared headless EGL context, and image helpers.
#pragma once

#include <camera_convert.h>
#include <headless_egl.h>
#include "../../runtime/src/ulr.h"

#include <ibvr/formats/asset.h>
#include <ibvr/formats/asset_writer.h>
#include <ibvr/ibvr.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdlib>
#include <functional>
#include <memory>
#include <string>
#include <vector>

namespace ibvr::test {

using formats::Camera;

inline Camera makeCamera(std::array<double, 3> eye, std::array<double, 3> at, std::array<double, 3> up, double fov,
                         uint32_t w, uint32_t h, double ortho = 0) {
    Camera c;
    for (int i = 0; i < 3; ++i) {
        c.eye[i] = eye[i];
        c.at[i] = at[i];
        c.up[i] = up[i];
    }
    c.fov_deg = fov;
    c.ortho_height = ortho;
    c.width = w;
    c.height = h;
    return c;
}

// The samples' conversion (samples/common/camera_convert.h), under the name the tests use.
inline ibvr_camera toC(const Camera& c) { return samples::toIbvrCamera(c); }

// The world point where pixel (i, j) of `c` (contract convention) meets the plane z = plane_z, if it
// does in front of the camera.
inline bool pixelHitsPlaneZ(const Camera& c, double px, double py, double plane_z, double hit[3]) {
    double n[3] = {c.at[0] - c.eye[0], c.at[1] - c.eye[1], c.at[2] - c.eye[2]};
    double nl = std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
    for (double& x : n) x /= nl;
    double u[3] = {n[1] * c.up[2] - n[2] * c.up[1], n[2] * c.up[0] - n[0] * c.up[2], n[0] * c.up[1] - n[1] * c.up[0]};
    double ul = std::sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2]);
    for (double& x : u) x /= ul;
    double v[3] = {u[1] * n[2] - u[2] * n[1], u[2] * n[0] - u[0] * n[2], u[0] * n[1] - u[1] * n[0]};
    const double aspect = double(c.width) / c.height;
    const double sx = (2 * px / c.width - 1), sy = (1 - 2 * py / c.height);
    double origin[3], dir[3];
    if (c.isOrtho()) {
        for (int a = 0; a < 3; ++a) {
            origin[a] = c.eye[a] + sx * c.ortho_height / 2 * aspect * u[a] + sy * c.ortho_height / 2 * v[a];
            dir[a] = n[a];
        }
    } else {
        const double t = std::tan(c.fov_deg * M_PI / 360);
        for (int a = 0; a < 3; ++a) {
            origin[a] = c.eye[a];
            dir[a] = n[a] + sx * t * aspect * u[a] + sy * t * v[a];
        }
    }
    if (std::fabs(dir[2]) < 1e-12) return false;
    const double s = (plane_z - origin[2]) / dir[2];
    if (s <= 0) return false;
    for (int a = 0; a < 3; ++a) hit[a] = origin[a] + s * dir[a];
    return true;
}

inline bool pixelHitsPlaneZ0(const Camera& c, double px, double py, double hit[3]) {
    return pixelHitsPlaneZ(c, px, py, 0.0, hit);
}

// Premultiplied RGBA8 colour of key view `view` where its pixel ray meets the proxy at `hit`.
using KeyViewShader = std::function<std::array<uint8_t, 4>(uint32_t view, const double hit[3])>;

struct QuadAssetOptions {
    int grid = 8;      // the quad [-1,1]^2 x {0} is split into grid x grid cells
    bool crop = true;  // store only the bounding rectangle of the quad's pixels
};

// A light field of the quad z = 0, |x|, |y| <= 1 (normal +z), seen by `cameras`: key view pixels
// whose ray hits the quad take shade(view, hit), others are transparent. Every view sees every
// vertex; one BSP node holds every triangle.
inline formats::AssetData makeQuadAsset(const std::vector<Camera>& cameras, const KeyViewShader& shade,
                                        QuadAssetOptions opt = {}) {
    formats::AssetData a;
    a.metadata_json = R"({"generator":"ibvr runtime tests","volume":{"box_min":[-1,-1,-1],"box_max":[1,1,1]}})";
    a.cameras = cameras;
    const int g = opt.grid;
    for (int y = 0; y <= g; ++y)
        for (int x = 0; x <= g; ++x) {
            a.proxy.positions.push_back(float(-1.0 + 2.0 * x / g));
            a.proxy.positions.push_back(float(-1.0 + 2.0 * y / g));
            a.proxy.positions.push_back(0.0f);
        }
    for (int y = 0; y < g; ++y)
        for (int x = 0; x < g; ++x) {
            const uint32_t i0 = uint32_t(y * (g + 1) + x), i1 = i0 + 1, i2 = i0 + uint32_t(g + 1), i3 = i2 + 1;
            for (uint32_t i : {i0, i1, i3, i0, i3, i2}) a.proxy.indices.push_back(i);
        }
    const uint32_t nv = a.proxy.vertexCount();
    a.visibility.view_count = uint32_t(cameras.size());
    a.visibility.words_per_vertex = (a.visibility.view_count + 63) / 64;
    a.visibility.bits.assign(size_t(nv) * a.visibility.words_per_vertex, 0);
    for (uint32_t v = 0; v < nv; ++v)
        for (uint32_t k = 0; k < a.visibility.view_count; ++k)
            a.visibility.bits[size_t(v) * a.visibility.words_per_vertex + k / 64] |= uint64_t(1) << (k % 64);
    formats::BspNode root;
    root.plane[2] = 1.0f;
    root.triangle_count = a.proxy.triangleCount();
    a.bsp.push_back(root);
    for (uint32_t k = 0; k < cameras.size(); ++k) {
        const Camera& c = cameras[k];
        std::vector<uint8_t> full(size_t(c.width) * c.height * 4, 0);
        uint32_t x0 = c.width, y0 = c.height, x1 = 0, y1 = 0;
        for (uint32_t j = 0; j < c.height; ++j)
            for (uint32_t i = 0; i < c.width; ++i) {
                double hit[3];
                if (!pixelHitsPlaneZ0(c, i + 0.5, j + 0.5, hit) || std::fabs(hit[0]) > 1 || std::fabs(hit[1]) > 1)
                    continue;
                const auto rgba = shade(k, hit);
                std::copy(rgba.begin(), rgba.end(), &full[(size_t(j) * c.width + i) * 4]);
                x0 = std::min(x0, i), y0 = std::min(y0, j), x1 = std::max(x1, i + 1), y1 = std::max(y1, j + 1);
            }
        formats::KeyViewImage img;
        img.width = c.width;
        img.height = c.height;
        if (!opt.crop || x1 <= x0) x0 = 0, y0 = 0, x1 = c.width, y1 = c.height;
        img.crop_x = x0, img.crop_y = y0, img.crop_w = x1 - x0, img.crop_h = y1 - y0;
        img.rgba.resize(size_t(img.crop_w) * img.crop_h * 4);
        for (uint32_t j = 0; j < img.crop_h; ++j)
            std::copy(&full[((size_t(j) + y0) * c.width + x0) * 4], &full[((size_t(j) + y0) * c.width + x1) * 4],
                      &img.rgba[size_t(j) * img.crop_w * 4]);
        a.key_views.push_back(std::move(img));
    }
    return a;
}

// Opaque surface texture for makeQuadAsset: red and green follow the hit point, blue identifies the
// key view.
inline std::array<uint8_t, 4> quadPattern(uint32_t view, const double hit[3]) {
    return {uint8_t(std::lround((hit[0] + 1) / 2 * 255)), uint8_t(std::lround((hit[1] + 1) / 2 * 255)),
            uint8_t(40 + 60 * view), 255};
}

// n key cameras in rings of 12 (8 degrees apart in tilt, 8 units from the origin, fov 20), size x
// size pixels, looking at the quad from above: the streaming and slot tests' key views.
inline std::vector<Camera> coneCameras(uint32_t n, uint32_t size) {
    std::vector<Camera> cams;
    for (uint32_t i = 0; i < n; ++i) {
        const double ring = 1 + i / 12, az = (i % 12) * 2 * M_PI / 12 + ring * 0.3, tilt = ring * 8 * M_PI / 180;
        cams.push_back(
            makeCamera({8 * std::sin(tilt) * std::cos(az), 8 * std::sin(tilt) * std::sin(az), 8 * std::cos(tilt)},
                       {0, 0, 0}, {0, 1, 0}, 20, size, size));
    }
    return cams;
}

// Three cameras looking at the quad from slightly different places.
inline std::vector<Camera> threeCameras(uint32_t w = 64, uint32_t h = 48) {
    return {makeCamera({0, 0, 5}, {0, 0, 0}, {0, 1, 0}, 30, w, h),
            makeCamera({1.2, 0.3, 4.6}, {0.1, 0, 0}, {0, 1, 0}, 30, w, h),
            makeCamera({-0.8, -1.0, 4.7}, {0, 0.1, 0}, {0.2, 1, 0}, 32, w, h)};
}

// A host allocator (ibvr_allocator) that counts the runtime's allocations: `live` must return to 0.
struct CountingAllocator {
    size_t live = 0, total = 0;
    static void* alloc(void* user, size_t size, size_t alignment) {
        auto* self = static_cast<CountingAllocator*>(user);
        ++self->live;
        ++self->total;
        return std::aligned_alloc(alignment, (size + alignment - 1) / alignment * alignment);
    }
    static void release(void* user, void* p) {
        --static_cast<CountingAllocator*>(user)->live;
        std::free(p);
    }
};

// Texels of the slot the runtime gives key views of `a` once all are resident: the largest crop
// plus a one-texel border each side, each side rounded up to 8, at most the whole view plus border
// (residency.h).
inline uint64_t fittedSlotTexels(const formats::AssetData& a) {
    uint32_t w = 1, h = 1, full_w = 0, full_h = 0;
    for (const auto& k : a.key_views) {
        full_w = std::max(full_w, k.width + 2), full_h = std::max(full_h, k.height + 2);
        w = std::max(w, (k.crop_w + 2 + 7) / 8 * 8), h = std::max(h, (k.crop_h + 2 + 7) / 8 * 8);
    }
    return uint64_t(std::min(w, full_w)) * std::min(h, full_h);
}

inline std::vector<uint8_t> encode(const formats::AssetData& a) {
    std::vector<uint8_t> bytes;
    formats::Status st = formats::encodeAsset(a, &bytes, 3);
    EXPECT_TRUE(st.ok()) << st.message;
    return bytes;
}

struct AssetDeleter {
    void operator()(ibvr_asset* a) const { ibvr_asset_destroy(a); }
};
struct RendererDeleter {
    void operator()(ibvr_renderer* r) const { ibvr_renderer_destroy(r); }
};
using AssetPtr = std::unique_ptr<ibvr_asset, AssetDeleter>;
using RendererPtr = std::unique_ptr<ibvr_renderer, RendererDeleter>;

inline AssetPtr openAsset(const std::vector<uint8_t>& bytes, const ibvr_asset_open_info* info = nullptr) {
    ibvr_asset* asset = nullptr;
    ibvr_error err{};
    const ibvr_result r = ibvr_asset_open_memory(bytes.data(), bytes.size(), "test.olf", info, &asset, &err);
    EXPECT_EQ(r, IBVR_SUCCESS) << err.message;
    return AssetPtr(asset);
}

// One EGL context for the whole test binary (creating llvmpipe contexts is slow).
inline samples::HeadlessGl* sharedGl(std::string* why) {
    static std::unique_ptr<samples::HeadlessGl> gl;
    static std::string error;
    static bool tried = false;
    if (!tried) {
        tried = true;
        gl = std::make_unique<samples::HeadlessGl>();
        if (!gl->init(&error)) gl.reset();
    }
    *why = error;
    return gl.get();
}

// Fixture for tests that need GL: skips cleanly when EGL cannot give an ES 3 context.
class GlTest : public ::testing::Test {
protected:
    void SetUp() override {
        std::string why;
        if (!sharedGl(&why)) GTEST_SKIP() << "no headless OpenGL ES 3 context: " << why;
    }
};

// Renders `asset` from `camera` into a fresh framebuffer cleared to `clear` (straight RGBA in
// [0,1]); returns top-down RGBA8.
struct RenderResult {
    std::vector<uint8_t> pixels;
    ibvr_frame_stats stats{};
    ibvr_result result = IBVR_SUCCESS;
};

inline ibvr_view viewFor(const ibvr_asset* asset, const Camera& c) {
    ibvr_view v{};
    ibvr_camera cc = toC(c);
    double n = 0, f = 0;
    EXPECT_EQ(ibvr_asset_depth_range(asset, &cc, &n, &f), IBVR_SUCCESS);
    EXPECT_EQ(ibvr_camera_matrices(&cc, n, f, v.view, v.projection), IBVR_SUCCESS);
    return v;
}

// One draw at camera c into a framebuffer of its own cleared to `clear`, with draw `flags`
// (IBVR_DRAW_*).
inline RenderResult renderWith(ibvr_renderer* renderer, const ibvr_asset* asset, const Camera& c,
                               std::array<float, 4> clear = {0, 0, 0, 0}, uint32_t flags = 0) {
    RenderResult out;
    samples::OffscreenFramebuffer fb;
    std::string err;
    EXPECT_TRUE(fb.create(c.width, c.height, &err)) << err;
    fb.bind();
    glClearColor(clear[0], clear[1], clear[2], clear[3]);
    glClearDepthf(1.0f);
    glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
    ibvr_view v = viewFor(asset, c);
    v.flags = flags;
    out.result = ibvr_renderer_draw(renderer, &v);
    out.stats.struct_size = sizeof(ibvr_frame_stats);
    ibvr_renderer_get_stats(renderer, &out.stats);
    out.pixels = fb.readTopDown();
    glBindFramebuffer(GL_FRAMEBUFFER, 0);
    return out;
}

// renderWith with draw `flags` (IBVR_DRAW_*), over a transparent clear.
inline RenderResult renderFlags(ibvr_renderer* r, const ibvr_asset* asset, const Camera& c, uint32_t flags) {
    return renderWith(r, asset, c, {0, 0, 0, 0}, flags);
}

inline RendererPtr makeRenderer(ibvr_asset* asset, const ibvr_renderer_create_info* info = nullptr) {
    ibvr_renderer* r = nullptr;
    ibvr_error err{};
    EXPECT_EQ(ibvr_renderer_create(asset, info, &r, &err), IBVR_SUCCESS) << err.message;
    return RendererPtr(r);
}

// makeRenderer blending `views_per_vertex` key views per vertex (ibvr_renderer_create_info).
inline RendererPtr makeRendererWithViews(ibvr_asset* asset, uint32_t views_per_vertex) {
    ibvr_renderer_create_info info{};
    info.struct_size = sizeof info;
    info.views_per_vertex = views_per_vertex;
    return makeRenderer(asset, &info);
}

// Largest per-channel difference and the count of pixels differing by more than `tol`.
inline int maxDiff(const std::vector<uint8_t>& a, const std::vector<uint8_t>& b, int tol, size_t* over) {
    int m = 0;
    *over = 0;
    for (size_t p = 0; p + 3 < a.size() && p + 3 < b.size(); p += 4) {
        int pm = 0;
        for (int c = 0; c < 4; ++c) pm = std::max(pm, std::abs(int(a[p + c]) - int(b[p + c])));
        if (pm > tol) ++*over;
        m = std::max(m, pm);
    }
    return m;
}

// 24 perspective key cameras on three rings 8 to 26 degrees off +z around the quad z = 0: seen
// from kProgramEye, neighbouring corners of a fine grid pick different views.
inline std::vector<Camera> programRingCameras() {
    std::vector<Camera> cams;
    for (int ring = 0; ring < 3; ++ring)
        for (int a = 0; a < 8; ++a) {
            const double tilt = (8 + 9 * ring) * M_PI / 180, az = (a * 45 + 20 * ring) * M_PI / 180;
            cams.push_back(
                makeCamera({4 * std::sin(tilt) * std::cos(az), 4 * std::sin(tilt) * std::sin(az), 4 * std::cos(tilt)},
                           {0, 0, 0}, {0, 1, 0}, 40, 64, 64));
        }
    return cams;
}
inline const Camera kProgramEye = makeCamera({0.3, -0.2, 2.2}, {0, 0, 0}, {0, 1, 0}, 60, 96, 96);

// 64 key cameras in 4 rings of 16, 5 to 20 degrees from +z, 4 units from the origin, fov 40, 64 x
// 64: dense enough that with 4 views per vertex the corners of a 4 x 4 quad's triangles seen from
// kProgramEye pick 10 to 12 views between them.
inline std::vector<Camera> denseRingCameras() {
    std::vector<Camera> cams;
    for (int ring = 0; ring < 4; ++ring)
        for (int a = 0; a < 16; ++a) {
            const double tilt = (5 + 5 * ring) * M_PI / 180, az = (a * 22.5 + 11 * ring) * M_PI / 180;
            cams.push_back(
                makeCamera({4 * std::sin(tilt) * std::cos(az), 4 * std::sin(tilt) * std::sin(az), 4 * std::cos(tilt)},
                           {0, 0, 0}, {0, 1, 0}, 40, 64, 64));
        }
    return cams;
}

// The renderer draws each triangle with the smallest program that holds its view count (3, 4, 6, 9
// or 12 views; view_buckets.h, kViewBuckets) and IBVR_DRAW_ALL_LAYERS draws every triangle with the
// 12-view program. For an asset of one flat layer the two must give the same bytes. First checks,
// with the runtime's own view selection, that the triangles' view counts do reach past 3, 4 and 6
// at kProgramEye, so that every program is exercised (past 9 too with 4 views per vertex).
inline void expectProgramsAgree(const formats::AssetData& data, uint32_t views_per_vertex = 3) {
    std::vector<runtime::KeyCamera> keys(data.cameras.size());
    for (size_t k = 0; k < keys.size(); ++k) ASSERT_TRUE(runtime::makeKeyCamera(data.cameras[k], &keys[k]));
    const float centre[3] = {0, 0, 0};
    runtime::ViewSelector sel;
    runtime::UlrParams params;
    params.k = views_per_vertex;
    sel.init(keys, centre, params);
    runtime::Eye eye;
    for (int i = 0; i < 3; ++i) eye.pos[i] = float(kProgramEye.eye[i]);
    sel.beginFrame(eye);
    const std::vector<uint8_t> excluded(keys.size(), 0);
    const uint32_t words = data.visibility.words_per_vertex;
    uint32_t above3 = 0, above4 = 0, above6 = 0, above9 = 0;
    for (uint32_t t = 0; t < data.proxy.triangleCount(); ++t) {
        std::vector<bool> seen(keys.size(), false);
        for (uint32_t c = 0; c < 3; ++c) {
            const uint32_t vi = data.proxy.indices[t * 3 + c];
            uint32_t views[runtime::kMaxViewsPerVertex];
            float weights[runtime::kMaxViewsPerVertex];
            const uint32_t n = sel.select(&data.proxy.positions[size_t(vi) * 3],
                                          &data.visibility.bits[size_t(vi) * words], excluded.data(), views, weights);
            for (uint32_t j = 0; j < n; ++j) seen[views[j]] = true;
        }
        const auto count = std::count(seen.begin(), seen.end(), true);
        above3 += count > 3, above4 += count > 4, above6 += count > 6, above9 += count > 9;
    }
    ASSERT_GT(above3, 0u) << "no triangle leaves the 3-view program";
    ASSERT_GT(above4, 0u) << "no triangle leaves the 4-view program";
    ASSERT_GT(above6, 0u) << "no triangle needs the 9-view program";
    if (views_per_vertex == 4) {
        ASSERT_GT(above9, 0u) << "no triangle needs the 12-view program";
    }

    AssetPtr asset = openAsset(encode(data));
    RendererPtr r = makeRendererWithViews(asset.get(), views_per_vertex);
    ASSERT_TRUE(r);
    samples::OffscreenFramebuffer fb;
    std::string err;
    ASSERT_TRUE(fb.create(kProgramEye.width, kProgramEye.height, &err)) << err;
    std::vector<uint8_t> images[2];
    for (int all = 0; all < 2; ++all) {
        fb.bind();
        glClearColor(0, 0, 0, 0);
        glClearDepthf(1.0f);
        glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
        ibvr_view v = viewFor(asset.get(), kProgramEye);
        v.flags = all ? IBVR_DRAW_ALL_LAYERS : 0;
        ASSERT_EQ(ibvr_renderer_draw(r.get(), &v), IBVR_SUCCESS);
        images[all] = fb.readTopDown();
    }
    glBindFramebuffer(GL_FRAMEBUFFER, 0);
    size_t covered = 0;
    for (size_t p = 3; p < images[0].size(); p += 4) covered += images[0][p] != 0;
    EXPECT_GT(covered, images[0].size() / 4 / 2);  // the quad fills most of the view
    size_t over = 0;
    EXPECT_EQ(maxDiff(images[0], images[1], 0, &over), 0) << over << " pixels differ";
}

}  // namespace ibvr::test
