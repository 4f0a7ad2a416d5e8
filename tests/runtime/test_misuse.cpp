// tests/runtime/test_misuse.cpp: what ibvr.h promises for misuse and for GL errors (issue 19): the
// host's pending GL errors are neither taken nor reported as ibvr's, IBVR_DRAW_CHECK_GL_ERRORS names
// them as the host's, and every argument outside the documented range gets the documented result.
#include "runtime_test_util.h"

#include <ibvr/ibvr.hpp>

#include <gtest/gtest.h>

#include <string>
#include <vector>

namespace {

using namespace ibvr;
using test::AssetPtr;
using test::GlTest;
using test::RendererPtr;

struct Messages {
    std::vector<std::string> lines;
    static void fn(void* user, ibvr_log_level level, const char* msg) {
        if (level >= IBVR_LOG_WARNING) static_cast<Messages*>(user)->lines.push_back(msg);
    }
    bool any(const std::string& a, const std::string& b = "") const {
        for (const std::string& l : lines)
            if (l.find(a) != std::string::npos && l.find(b) != std::string::npos) return true;
        return false;
    }
};

struct Fixture {
    std::vector<formats::Camera> cams = test::threeCameras(32, 32);
    AssetPtr asset = test::openAsset(test::encode(test::makeQuadAsset(cams, test::quadPattern)));
    Messages log;
    RendererPtr renderer;
    Fixture() {
        ibvr_renderer_create_info ri{};
        ri.log = {Messages::fn, &log, IBVR_LOG_DEBUG};
        renderer = test::makeRenderer(asset.get(), &ri);
    }
    // One draw of key camera 1 into a fresh 32x32 framebuffer with `flags` and `viewport`.
    ibvr_result draw(uint32_t flags, std::array<int32_t, 4> viewport = {0, 0, 0, 0}, bool make_error = false) {
        samples::OffscreenFramebuffer fb;
        std::string err;
        EXPECT_TRUE(fb.create(32, 32, &err)) << err;
        fb.bind();
        glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
        ibvr_view v = test::viewFor(asset.get(), cams[1]);
        v.flags = flags;
        for (int i = 0; i < 4; ++i) v.viewport[i] = viewport[size_t(i)];
        if (make_error) glEnable(0x1234);  // the host's mistake: GL_INVALID_ENUM
        const ibvr_result r = ibvr_renderer_draw(renderer.get(), &v);
        last_error_after = glGetError();
        while (glGetError() != GL_NO_ERROR) {
        }
        glBindFramebuffer(GL_FRAMEBUFFER, 0);
        return r;
    }
    GLenum last_error_after = GL_NO_ERROR;
};

TEST_F(GlTest, TheHostsPendingGlErrorIsNeitherTakenNorCalledIbvrs) {
    Fixture f;
    ASSERT_TRUE(f.renderer);
    // Default: no glGetError in the draw; the host still finds its own error afterwards.
    EXPECT_EQ(f.draw(0, {0, 0, 0, 0}, true), IBVR_SUCCESS);
    EXPECT_EQ(f.last_error_after, GLenum(GL_INVALID_ENUM));
    // Checking: the pending error fails the draw, named as the host's; nothing is drawn.
    EXPECT_EQ(f.draw(IBVR_DRAW_CHECK_GL_ERRORS, {0, 0, 0, 0}, true), IBVR_ERROR_GL);
    EXPECT_TRUE(f.log.any("GL error 0x0500", "already pending when the draw was called (the host's"));
    // Checking with nothing pending: a clean draw.
    EXPECT_EQ(f.draw(IBVR_DRAW_CHECK_GL_ERRORS), IBVR_SUCCESS);
    EXPECT_EQ(f.last_error_after, GLenum(GL_NO_ERROR));
}

TEST_F(GlTest, CreateRefusesToStartOverTheHostsPendingError) {
    Fixture f;
    glEnable(0x1234);
    ibvr_renderer* r = nullptr;
    ibvr_error err{};
    EXPECT_EQ(ibvr_renderer_create(f.asset.get(), nullptr, &r, &err), IBVR_ERROR_GL);
    EXPECT_EQ(r, nullptr);
    const std::string m = err.message;
    EXPECT_NE(m.find("GL error 0x0500 was already pending"), std::string::npos) << m;
    EXPECT_NE(m.find("the host's, not ibvr's"), std::string::npos) << m;
    EXPECT_EQ(glGetError(), GLenum(GL_NO_ERROR));
    EXPECT_EQ(ibvr_renderer_create(f.asset.get(), nullptr, &r, &err), IBVR_SUCCESS) << err.message;
    ibvr_renderer_destroy(r);
}

TEST_F(GlTest, ViewsPerVertexOutsideOneToFourIsRefused) {
    Fixture f;
    for (uint32_t k : {5u, 7u, 1000u}) {
        ibvr_renderer_create_info ri{};
        ri.views_per_vertex = k;
        ibvr_renderer* r = nullptr;
        ibvr_error err{};
        EXPECT_EQ(ibvr_renderer_create(f.asset.get(), &ri, &r, &err), IBVR_ERROR_INVALID_ARGUMENT) << k;
        EXPECT_EQ(r, nullptr);
        EXPECT_NE(std::string(err.message).find("views_per_vertex"), std::string::npos) << err.message;
    }
    for (uint32_t k : {0u, 1u, 2u, 3u, 4u}) {
        ibvr_renderer_create_info ri{};
        ri.views_per_vertex = k;
        EXPECT_TRUE(test::makeRenderer(f.asset.get(), &ri)) << k;
    }
}

TEST_F(GlTest, DrawArgumentsOutsideTheHeaderGetTheDocumentedResult) {
    Fixture f;
    ASSERT_TRUE(f.renderer);
    EXPECT_EQ(f.draw(0x100), IBVR_ERROR_INVALID_ARGUMENT);
    EXPECT_TRUE(f.log.any("flags: unknown bits 0x100"));
    EXPECT_EQ(f.draw(0, {0, 0, -32, 32}), IBVR_ERROR_INVALID_ARGUMENT);
    EXPECT_EQ(f.draw(0, {0, 0, 32, -1}), IBVR_ERROR_INVALID_ARGUMENT);
    EXPECT_EQ(f.draw(0, {0, 0, 0, 32}), IBVR_ERROR_INVALID_ARGUMENT);
    EXPECT_TRUE(f.log.any("viewport: width and height must both be positive"));
    EXPECT_EQ(f.draw(0, {0, 0, 20000, 20000}), IBVR_ERROR_LIMIT);
    EXPECT_EQ(f.draw(IBVR_DRAW_ALL_LAYERS, {0, 0, 20000, 20000}), IBVR_ERROR_LIMIT);
    EXPECT_TRUE(f.log.any("viewport: 20000x20000 exceeds"));
    EXPECT_EQ(f.last_error_after, GLenum(GL_NO_ERROR));
    // Every documented flag together, and an explicit viewport, still draw.
    EXPECT_EQ(f.draw(IBVR_DRAW_KNOWN_FLAGS & ~IBVR_DRAW_NO_DEPTH_TEST, {0, 0, 32, 32}), IBVR_SUCCESS);
    EXPECT_EQ(f.draw(0, {0, 0, 32, 32}), IBVR_SUCCESS);
}

// The C++ wrapper reaches every renderer query and reports failures instead of dropping them.
TEST_F(GlTest, CppRendererWrapperCoversStatsAndUsedViews) {
    Fixture f;
    ibvr::Renderer r;
    std::string message;
    ASSERT_EQ(ibvr::Renderer::create(ibvr::Asset(), &r, &message), IBVR_ERROR_INVALID_ARGUMENT);
    EXPECT_FALSE(r);
    ibvr_asset* raw = f.asset.get();
    ibvr::Asset borrowed(raw);
    ASSERT_EQ(ibvr::Renderer::create(borrowed, &r, &message), IBVR_SUCCESS) << message;
    samples::OffscreenFramebuffer fb;
    std::string err;
    ASSERT_TRUE(fb.create(32, 32, &err)) << err;
    fb.bind();
    EXPECT_EQ(r.draw(test::viewFor(raw, f.cams[1])), IBVR_SUCCESS);
    glBindFramebuffer(GL_FRAMEBUFFER, 0);
    ibvr_frame_stats s{};
    ASSERT_EQ(r.stats(&s), IBVR_SUCCESS);
    EXPECT_EQ(s.frame_complete, 1u);
    EXPECT_GT(s.views_wanted, 0u);
    std::vector<uint32_t> used;
    ASSERT_EQ(r.usedViews(&used), IBVR_SUCCESS);
    EXPECT_EQ(used.size(), s.views_used);
    EXPECT_EQ(r.stats(nullptr), IBVR_ERROR_INVALID_ARGUMENT);
    r.reset();
    (void)borrowed.release();  // the fixture owns the asset
}

}  // namespace
