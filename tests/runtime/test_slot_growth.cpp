// tests/runtime/test_slot_growth.cpp: key-view slots allocated as draws need them (the default)
// against every slot allocated at create (IBVR_RENDERER_ALLOCATE_ALL_SLOTS): the same bytes in every
// frame of an orbit that makes the arrays grow, colour and depth slots copied on the GPU or, where
// the GL cannot read a format back, decoded again; memory that follows the views drawn; the host's
// bindings kept across a growth; the query of the views a camera needs and the texture cap it
// gives; renderer flags and the create-info layout of 0.1.
#include "deep_asset.h"
#include "runtime_test_util.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>

using namespace ibvr::test;

namespace {

// 60 key views in rings of 12, 8 degrees apart, looking at the quad from above.
std::vector<Camera> coneOf60() { return coneCameras(60, 48); }

// Frame f of an orbit that starts between the two inner rings and sweeps outwards and around, so
// that it keeps needing views it has not used yet.
Camera orbitEye(int f) {
    const double az = f * 0.45, tilt = (10 + 2.5 * f) * M_PI / 180;
    return makeCamera({9 * std::sin(tilt) * std::cos(az), 9 * std::sin(tilt) * std::sin(az), 9 * std::cos(tilt)},
                      {0, 0, 0}, {0, 1, 0}, 20, 48, 48);
}

ibvr_renderer_create_info allocateAllInfo() {
    ibvr_renderer_create_info info{};
    info.struct_size = sizeof(info);
    info.flags = IBVR_RENDERER_ALLOCATE_ALL_SLOTS;
    return info;
}

// The driver's functions, except that no read framebuffer is complete: as on an OpenGL ES 3.0
// whose framebuffers cannot read a slot format back (an odd driver: RGBA8 and R8 are
// colour-renderable in every OpenGL ES 3.0).
GLenum GL_APIENTRY noReadbackStatus(GLenum target) {
    return target == GL_READ_FRAMEBUFFER ? GLenum(GL_FRAMEBUFFER_UNSUPPORTED) : glCheckFramebufferStatus(target);
}
ibvr_gl_proc noReadbackProcs(const char* name) {
    if (std::strcmp(name, "glCheckFramebufferStatus") == 0) return reinterpret_cast<ibvr_gl_proc>(&noReadbackStatus);
    return ibvr::samples::HeadlessGl::getProcAddress(name);
}

// A host framebuffer of `c`'s size, bound for drawing and reading, with host textures bound on
// units 0 to 2; draws `r` and checks that every one of those bindings is as it was.
struct HostScene {
    ibvr::samples::OffscreenFramebuffer fb;
    GLuint tex[3] = {0, 0, 0};

    explicit HostScene(const Camera& c) {
        std::string err;
        EXPECT_TRUE(fb.create(c.width, c.height, &err)) << err;
        glGenTextures(3, tex);
        for (GLuint u = 0; u < 3; ++u) {
            glActiveTexture(GL_TEXTURE0 + u);
            glBindTexture(GL_TEXTURE_2D_ARRAY, tex[u]);
        }
        glActiveTexture(GL_TEXTURE1);
    }
    ~HostScene() {
        glDeleteTextures(3, tex);
        glActiveTexture(GL_TEXTURE0);
        glBindFramebuffer(GL_FRAMEBUFFER, 0);
    }
    RenderResult draw(ibvr_renderer* r, const ibvr_asset* asset, const Camera& c) {
        RenderResult out;
        fb.bind();
        GLint draw_fb = 0, read_fb = 0;
        glGetIntegerv(GL_DRAW_FRAMEBUFFER_BINDING, &draw_fb);
        glGetIntegerv(GL_READ_FRAMEBUFFER_BINDING, &read_fb);
        glClearColor(0, 0, 0, 0);
        glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
        ibvr_view v = viewFor(asset, c);
        v.flags = IBVR_DRAW_CHECK_GL_ERRORS;
        out.result = ibvr_renderer_draw(r, &v);
        out.stats.struct_size = sizeof(ibvr_frame_stats);
        ibvr_renderer_get_stats(r, &out.stats);
        GLint now = 0;
        glGetIntegerv(GL_DRAW_FRAMEBUFFER_BINDING, &now);
        EXPECT_EQ(now, draw_fb);
        glGetIntegerv(GL_READ_FRAMEBUFFER_BINDING, &now);
        EXPECT_EQ(now, read_fb);
        glGetIntegerv(GL_ACTIVE_TEXTURE, &now);
        EXPECT_EQ(now, GL_TEXTURE1);
        for (GLuint u = 0; u < 3; ++u) {
            glActiveTexture(GL_TEXTURE0 + u);
            glGetIntegerv(GL_TEXTURE_BINDING_2D_ARRAY, &now);
            EXPECT_EQ(GLuint(now), tex[u]) << "unit " << u;
        }
        glActiveTexture(GL_TEXTURE1);
        out.pixels = fb.readTopDown();
        return out;
    }
};

// Draws the orbit with a renderer made with `lazy_info` and one that allocates every slot at
// create: the same bytes every frame, while the lazy one's arrays grow, copying filled slots, and
// hold the views the frames have used, not all of them.
void expectGrowthMatchesAllocateAll(const ibvr::formats::AssetData& data, const ibvr_renderer_create_info* lazy_info) {
    AssetPtr asset = openAsset(encode(data));
    ASSERT_TRUE(asset);
    ibvr_asset_info ai{};
    ASSERT_EQ(ibvr_asset_get_info(asset.get(), &ai), IBVR_SUCCESS);
    // 3 views per vertex: with 4, the orbit below touches 54 of the cone's 60 views, and the last
    // growth by half fills all 60, so the test could not tell lazy slots from eager ones.
    ibvr_renderer_create_info all_info = allocateAllInfo(), lazy_copy{};
    if (lazy_info) lazy_copy = *lazy_info;
    all_info.views_per_vertex = lazy_copy.views_per_vertex = 3;
    RendererPtr lazy = makeRenderer(asset.get(), &lazy_copy);
    RendererPtr all = makeRenderer(asset.get(), &all_info);
    ASSERT_TRUE(lazy && all);
    HostScene scene(orbitEye(0));
    uint32_t last_slots = 0, last_resident = 0, growths_with_copies = 0;
    for (int f = 0; f < 16; ++f) {
        const Camera eye = orbitEye(f);
        const RenderResult a = scene.draw(all.get(), asset.get(), eye);
        const RenderResult b = scene.draw(lazy.get(), asset.get(), eye);
        ASSERT_EQ(a.result, IBVR_SUCCESS);
        ASSERT_EQ(b.result, IBVR_SUCCESS) << "frame " << f;
        EXPECT_EQ(a.stats.slot_count, 60u);
        EXPECT_EQ(b.stats.frame_complete, 1u) << "frame " << f;
        // Slots fit the crops seen so far: no more than the asset's whole-view slots.
        EXPECT_LE(b.stats.texture_bytes, uint64_t(b.stats.slot_count) * ai.key_view_slot_bytes);
        EXPECT_EQ(b.stats.texture_bytes % b.stats.slot_count, 0u);
        EXPECT_GE(b.stats.slot_count, last_slots) << "frame " << f;
        // A growth makes room for what was resident, what the frame wants and the prefetch after
        // it, or half again the arrays' size when that is more; the first frame the former.
        if (f == 0)
            EXPECT_EQ(b.stats.slot_count, b.stats.views_wanted + 2);
        else if (b.stats.slot_count > last_slots) {
            ++growths_with_copies;
            EXPECT_LE(b.stats.slot_count, std::max(last_resident + b.stats.views_wanted + 2, last_slots * 3 / 2))
                << "frame " << f;
        }
        last_slots = b.stats.slot_count;
        last_resident = b.stats.resident_views;
        // Until the lazy slots have seen the largest crop their texel size differs from the eager
        // ones' (which fit every crop), and texture coordinates with it in the last bits: one
        // level at a few pixels.
        size_t over = 0, differing = 0;
        maxDiff(a.pixels, b.pixels, 0, &differing);
        EXPECT_LE(maxDiff(a.pixels, b.pixels, 1, &over), 1)
            << "frame " << f << ": " << over << " pixels differ by more";
        EXPECT_LE(differing, a.pixels.size() / 4 / 200) << "frame " << f;
    }
    EXPECT_GE(growths_with_copies, 2u) << "the orbit should make filled arrays grow";
    // Memory follows the views the frames made resident, not the asset's 60.
    EXPECT_LT(last_slots, 60u) << last_resident << " resident";
    EXPECT_LE(last_slots, last_resident * 3 / 2 + 2);
}

}  // namespace

TEST_F(GlTest, SlotsGrowAsFramesNeedThemWithTheImagesOfAllocatingAll) {
    expectGrowthMatchesAllocateAll(makeDeepAsset(coneOf60(), {}, 4), nullptr);                // colour and depth slots
    expectGrowthMatchesAllocateAll(withoutDepth(makeDeepAsset(coneOf60(), {}, 4)), nullptr);  // colour only
}

TEST_F(GlTest, SlotsGrowByDecodingAgainWhereTheGlCannotCopyThem) {
    ibvr_renderer_create_info info{};
    info.get_proc_address = noReadbackProcs;
    expectGrowthMatchesAllocateAll(makeDeepAsset(coneOf60(), {}, 4), &info);
    expectGrowthMatchesAllocateAll(withoutDepth(makeDeepAsset(coneOf60(), {}, 4)), &info);
}

TEST_F(GlTest, AllocateAllSlotsAllocatesAtCreate) {
    AssetPtr asset = openAsset(encode(makeDeepAsset(coneOf60(), {}, 4)));
    ibvr_asset_info ai{};
    ASSERT_EQ(ibvr_asset_get_info(asset.get(), &ai), IBVR_SUCCESS);
    const ibvr_renderer_create_info all_info = allocateAllInfo();
    RendererPtr all = makeRenderer(asset.get(), &all_info);
    ASSERT_TRUE(all);
    // Before the first draw nothing is resident, but every slot exists.
    const Camera eye = orbitEye(0);
    HostScene scene(eye);
    const RenderResult a = scene.draw(all.get(), asset.get(), eye);
    EXPECT_EQ(a.stats.slot_count, 60u);
    // Every slot, each fitted to the largest crop of the asset (peeked at create).
    EXPECT_EQ(a.stats.texture_bytes, fittedSlotTexels(makeDeepAsset(coneOf60(), {}, 4)) * 5 * 60);
    EXPECT_LT(a.stats.texture_bytes, ai.key_view_texture_bytes);
    // With a cap, what the cap allows.
    ibvr_renderer_create_info capped = allocateAllInfo();
    capped.texture_memory_cap = ai.key_view_slot_bytes * 7;
    RendererPtr c = makeRenderer(asset.get(), &capped);
    EXPECT_EQ(scene.draw(c.get(), asset.get(), eye).stats.slot_count, 7u);
}

TEST_F(GlTest, QueryViewsNamesWhatADrawWantsAndChangesNothing) {
    AssetPtr asset = openAsset(encode(makeDeepAsset(coneOf60(), {}, 4)));
    RendererPtr r = makeRenderer(asset.get());
    ASSERT_TRUE(r);
    HostScene scene(orbitEye(0));
    for (int f : {0, 5, 11}) {
        const Camera eye = orbitEye(f);
        const ibvr_view v = viewFor(asset.get(), eye);
        uint32_t count = 0;
        ASSERT_EQ(ibvr_renderer_query_views(r.get(), &v, nullptr, 0, &count), IBVR_SUCCESS);
        ASSERT_GE(count, 2u);
        std::vector<uint32_t> wanted(count + 4, 0xdeadbeefu);
        uint32_t again = 0;
        ASSERT_EQ(ibvr_renderer_query_views(r.get(), &v, wanted.data(), count - 1, &again), IBVR_SUCCESS);
        EXPECT_EQ(again, count);
        EXPECT_EQ(wanted[count - 1], 0xdeadbeefu) << "wrote past capacity";
        ASSERT_EQ(ibvr_renderer_query_views(r.get(), &v, wanted.data(), count, &again), IBVR_SUCCESS);
        wanted.resize(count);

        // Asking changes neither the last draw's stats nor its used views.
        ibvr_frame_stats before{}, after{};
        before.struct_size = after.struct_size = sizeof(ibvr_frame_stats);
        std::vector<uint32_t> used_before(60), used_after(60);
        uint32_t nb = 0, na = 0;
        ASSERT_EQ(ibvr_renderer_get_stats(r.get(), &before), IBVR_SUCCESS);
        ASSERT_EQ(ibvr_renderer_get_used_views(r.get(), used_before.data(), 60, &nb), IBVR_SUCCESS);
        const ibvr_view other = viewFor(asset.get(), orbitEye(f + 3));
        ASSERT_EQ(ibvr_renderer_query_views(r.get(), &other, nullptr, 0, &na), IBVR_SUCCESS);
        ASSERT_EQ(ibvr_renderer_get_stats(r.get(), &after), IBVR_SUCCESS);
        ASSERT_EQ(ibvr_renderer_get_used_views(r.get(), used_after.data(), 60, &na), IBVR_SUCCESS);
        EXPECT_EQ(std::memcmp(&before, &after, sizeof before), 0);
        EXPECT_EQ(nb, na);
        EXPECT_EQ(used_before, used_after);

        // The draw at that camera wants and uses exactly those views.
        const RenderResult d = scene.draw(r.get(), asset.get(), eye);
        EXPECT_EQ(d.stats.views_wanted, count);
        std::vector<uint32_t> used(60);
        uint32_t n = 0;
        ASSERT_EQ(ibvr_renderer_get_used_views(r.get(), used.data(), 60, &n), IBVR_SUCCESS);
        used.resize(n);
        std::sort(wanted.begin(), wanted.end());
        EXPECT_EQ(wanted, used) << "frame " << f;
    }
}

TEST_F(GlTest, ACapOfTheQueriedCountKeepsTheFrameExact) {
    AssetPtr asset = openAsset(encode(makeDeepAsset(coneOf60(), {}, 4)));
    ibvr_asset_info ai{};
    ASSERT_EQ(ibvr_asset_get_info(asset.get(), &ai), IBVR_SUCCESS);
    RendererPtr probe = makeRenderer(asset.get());
    const Camera eye = orbitEye(6);
    const ibvr_view v = viewFor(asset.get(), eye);
    uint32_t count = 0;
    ASSERT_EQ(ibvr_renderer_query_views(probe.get(), &v, nullptr, 0, &count), IBVR_SUCCESS);
    ASSERT_GE(count, 2u);
    HostScene scene(eye);
    const RenderResult want = scene.draw(probe.get(), asset.get(), eye);
    for (uint32_t slots : {count - 1, count}) {
        ibvr_renderer_create_info info{};
        info.texture_memory_cap = ai.key_view_slot_bytes * slots;
        info.prefetch_per_draw = -1;
        RendererPtr r = makeRenderer(asset.get(), &info);
        const RenderResult got = scene.draw(r.get(), asset.get(), eye);
        ASSERT_EQ(got.result, IBVR_SUCCESS);
        EXPECT_EQ(got.stats.slot_count, slots);
        if (slots == count) {
            EXPECT_EQ(got.stats.frame_complete, 1u);
            EXPECT_EQ(got.pixels, want.pixels);
        } else {  // one view short: drawn from a substitute (ghosting), not a failure
            EXPECT_EQ(got.stats.frame_complete, 0u);
            EXPECT_EQ(got.stats.views_missing, 1u);
            EXPECT_NE(got.pixels, want.pixels);
        }
    }
}

TEST_F(GlTest, QueryViewsRefusesBadArguments) {
    AssetPtr asset = openAsset(encode(makeQuadAsset(threeCameras(32, 32), quadPattern)));
    RendererPtr r = makeRenderer(asset.get());
    ASSERT_TRUE(r);
    ibvr_view v = viewFor(asset.get(), threeCameras(32, 32)[0]);
    uint32_t count = 7, views[4];
    EXPECT_EQ(ibvr_renderer_query_views(nullptr, &v, nullptr, 0, &count), IBVR_ERROR_INVALID_ARGUMENT);
    EXPECT_EQ(ibvr_renderer_query_views(r.get(), nullptr, nullptr, 0, &count), IBVR_ERROR_INVALID_ARGUMENT);
    EXPECT_EQ(ibvr_renderer_query_views(r.get(), &v, nullptr, 0, nullptr), IBVR_ERROR_INVALID_ARGUMENT);
    EXPECT_EQ(ibvr_renderer_query_views(r.get(), &v, nullptr, 4, &count), IBVR_ERROR_INVALID_ARGUMENT);
    ibvr_view singular = v;
    std::fill(std::begin(singular.view), std::end(singular.view), 0.0f);
    EXPECT_EQ(ibvr_renderer_query_views(r.get(), &singular, views, 4, &count), IBVR_ERROR_INVALID_ARGUMENT);
    EXPECT_EQ(count, 0u);
    ASSERT_EQ(ibvr_renderer_query_views(r.get(), &v, views, 4, &count), IBVR_SUCCESS);
    EXPECT_GE(count, 1u);
}

TEST_F(GlTest, RendererFlagsAndTheFirstCreateInfoLayout) {
    AssetPtr asset = openAsset(encode(makeDeepAsset(coneOf60(), {}, 4)));
    ibvr_renderer_create_info info{};
    info.struct_size = sizeof(info);
    info.flags = 0x4u;
    ibvr_renderer* r = nullptr;
    ibvr_error err{};
    EXPECT_EQ(ibvr_renderer_create(asset.get(), &info, &r, &err), IBVR_ERROR_INVALID_ARGUMENT);
    EXPECT_EQ(r, nullptr);
    EXPECT_NE(std::string(err.message).find("flags: unknown bits 0x4"), std::string::npos) << err.message;

    // A host built against 0.1 passes the first layout (or 0): the bytes after it are not read.
    static_assert(IBVR_RENDERER_CREATE_INFO_SIZE_0_1 < sizeof(ibvr_renderer_create_info));
    const Camera eye = orbitEye(0);
    HostScene scene(eye);
    for (uint32_t size : {0u, uint32_t(IBVR_RENDERER_CREATE_INFO_SIZE_0_1)}) {
        std::vector<uint8_t> buf(sizeof(ibvr_renderer_create_info), 0xff);
        ibvr_renderer_create_info first{};
        first.struct_size = size;
        std::memcpy(buf.data(), &first, IBVR_RENDERER_CREATE_INFO_SIZE_0_1);
        ASSERT_EQ(
            ibvr_renderer_create(asset.get(), reinterpret_cast<const ibvr_renderer_create_info*>(buf.data()), &r, &err),
            IBVR_SUCCESS)
            << size << ": " << err.message;
        RendererPtr owned(r);
        EXPECT_LT(scene.draw(r, asset.get(), eye).stats.slot_count, 60u) << "flags read past the 0.1 layout";
    }
}
