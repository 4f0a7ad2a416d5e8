// tests/runtime_alloc/test_host_allocator.cpp: everything the runtime allocates while it opens an
// asset and decodes key views comes from the host's allocator (ibvr.h, "Memory"): the file's bytes,
// the parsed sections, zstd's context and the decoded views. This binary replaces the global
// operator new and counts the calls made while the runtime works; it has its own executable so
// that the replacement touches no other test.
#include "../runtime/runtime_test_util.h"

#include <ibvr/ibvr.h>

#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <new>

namespace {

std::atomic<bool> g_counting{false};
std::atomic<size_t> g_global_news{0};

}  // namespace

// Under AddressSanitizer, libraries that bound to ASan's operator new before this replacement did
// (Mesa's LLVM) free through ours, i.e. free(): the same allocator, a "mismatch" only by how this
// test replaces new. Turn that one check off here; the environment's ASAN_OPTIONS still apply.
#if defined(__has_feature)
#if __has_feature(address_sanitizer)
#define IBVR_TEST_ASAN 1
#endif
#endif
#if defined(__SANITIZE_ADDRESS__)
#define IBVR_TEST_ASAN 1
#endif
#ifdef IBVR_TEST_ASAN
extern "C" const char* __asan_default_options() { return "alloc_dealloc_mismatch=0"; }
#endif

void* operator new(size_t size) {
    if (g_counting.load()) ++g_global_news;
    if (void* p = std::malloc(size ? size : 1)) return p;
    throw std::bad_alloc();
}
void* operator new[](size_t size) { return operator new(size); }
// The replacements pair malloc with free by construction; GCC cannot see that through `new`.
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, size_t) noexcept { std::free(p); }
void operator delete[](void* p, size_t) noexcept { std::free(p); }

using namespace ibvr::test;

TEST(HostAllocator, OpeningAnAssetAllocatesOnlyThroughTheHost) {
    const auto cams = threeCameras(32, 32);
    const auto bytes = encode(makeQuadAsset(cams, quadPattern));
    CountingAllocator counter;
    ibvr_asset_open_info oi{};
    oi.allocator = {CountingAllocator::alloc, CountingAllocator::release, &counter};
    ibvr_asset* asset = nullptr;
    ibvr_error err{};
    g_global_news = 0;
    g_counting = true;
    const ibvr_result r = ibvr_asset_open_memory(bytes.data(), bytes.size(),
                                                 "a-name-longer-than-any-small-string-buffer.olf", &oi, &asset, &err);
    ibvr_asset_info info{};
    ibvr_asset_get_info(asset, &info);
    ibvr_camera cam{};
    ibvr_asset_get_camera(asset, 1, &cam);
    g_counting = false;
    ASSERT_EQ(r, IBVR_SUCCESS) << err.message;
    EXPECT_EQ(g_global_news.load(), 0u) << "allocations outside the host's allocator";
    EXPECT_GT(counter.total, 3u);  // the asset, the reader, its bytes, sections, zstd
    ibvr_asset_destroy(asset);
    EXPECT_EQ(counter.live, 0u);
}

class HostAllocatorGl : public GlTest {};

// Six views on a cone around the quad's axis, so that views far apart in the ring share no neighbour.
std::vector<Camera> ringCameras(uint32_t w, uint32_t h) {
    std::vector<Camera> cams;
    for (int k = 0; k < 6; ++k) {
        const double a = k * 2 * M_PI / 6;
        cams.push_back(makeCamera({1.5 * std::cos(a), 1.5 * std::sin(a), 4.6}, {0, 0, 0}, {0, 1, 0}, 30, w, h));
    }
    return cams;
}

TEST_F(HostAllocatorGl, DrawingAllocatesOnlyThroughTheHost) {
    const auto cams = ringCameras(32, 32);
    const auto bytes = encode(makeQuadAsset(cams, quadPattern));
    CountingAllocator counter;
    ibvr_asset_open_info oi{};
    oi.allocator = {CountingAllocator::alloc, CountingAllocator::release, &counter};
    {
        AssetPtr asset = openAsset(bytes, &oi);
        ibvr_renderer_create_info ri{};
        ri.allocator = oi.allocator;
        ri.texture_memory_cap = 3 * 34 * 34 * 4;  // three slots for six views: going round streams views
        RendererPtr renderer = makeRenderer(asset.get(), &ri);
        ASSERT_TRUE(renderer);
        // The harness's framebuffers and the driver's first-draw work happen outside the count.
        for (const Camera& c : cams) ASSERT_EQ(renderWith(renderer.get(), asset.get(), c).result, IBVR_SUCCESS);
        ibvr::samples::OffscreenFramebuffer fb;
        std::string fb_err;
        ASSERT_TRUE(fb.create(32, 32, &fb_err)) << fb_err;
        fb.bind();
        uint32_t uploads = 0;
        for (const Camera& c : cams) {
            const ibvr_view view = viewFor(asset.get(), c);
            g_global_news = 0;
            g_counting = true;
            const ibvr_result r = ibvr_renderer_draw(renderer.get(), &view);
            g_counting = false;
            ASSERT_EQ(r, IBVR_SUCCESS);
            EXPECT_EQ(g_global_news.load(), 0u) << "allocations outside the host's allocator";
            ibvr_frame_stats stats{};
            ibvr_renderer_get_stats(renderer.get(), &stats);
            uploads += stats.uploads;
        }
        glBindFramebuffer(GL_FRAMEBUFFER, 0);
        EXPECT_GE(uploads, 3u);  // the counted draws decoded and uploaded key views
    }
    EXPECT_EQ(counter.live, 0u);
}
