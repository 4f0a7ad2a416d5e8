// tests/runtime/test_decode_ahead.cpp: the helper that prepares a draw's key views ahead
// (runtime/src/decode_ahead.h) gives exactly the slots, depth codes and failures that preparing
// them on the drawing thread gives, whichever thread prepared which view; a batch stopped early
// or a helper that is off leaves the drawing thread to prepare everything; and a renderer draws the
// same bytes, with the same statistics, with and without IBVR_RENDERER_NO_THREADS.
#include "../../runtime/src/decode_ahead.h"
#include "deep_asset.h"
#include "runtime_test_util.h"

#include <ibvr/formats/asset_reader.h>

#include <gtest/gtest.h>

#include <sched.h>
#include <chrono>
#include <thread>
#include <vector>

using namespace ibvr::test;
using ibvr::runtime::DecodeAhead;
using ibvr::runtime::PreparedView;
using ibvr::runtime::prepareKeyView;

namespace {

// The asset's bytes with key view `view`'s stored frame damaged (a byte in its middle flipped).
std::vector<uint8_t> damageKeyView(std::vector<uint8_t> bytes, uint32_t view) {
    ibvr::formats::AssetReader r;
    EXPECT_TRUE(r.openMemory(bytes.data(), bytes.size(), "damaged.olf").ok());
    for (const auto& s : r.sections())
        if (s.name == "key_view[" + std::to_string(view) + "]") bytes[size_t(s.offset + s.stored_size / 2)] ^= 0x5a;
    return bytes;
}

struct Sync {
    PreparedView p;
    std::vector<uint8_t> rgba, codes;
};

// Prepares `view` on this thread, as the drawing thread does.
Sync prepareHere(const ibvr_asset& asset, uint32_t view, uint32_t w, uint32_t h) {
    Sync s;
    ibvr::formats::KeyViewImage img;
    std::vector<uint32_t> scratch(size_t(w) * h);
    s.rgba.assign(size_t(w) * h * 4, 0xcd);
    s.codes.assign(size_t(w) * h, 0xcd);
    s.p = prepareKeyView(asset, view, w, h, &img, s.rgba.data(), asset.depth_planes ? s.codes.data() : nullptr,
                         scratch.data());
    return s;
}

// Starts a batch of every view in reverse order, lets the helper get going, then takes the views
// in batch order: each, whoever prepared it, equals the drawing thread's own preparation.
void expectHelperMatchesDrawingThread(const std::vector<uint8_t>& bytes, uint32_t damaged) {
    AssetPtr asset = openAsset(bytes);
    ASSERT_TRUE(asset);
    if (!DecodeAhead::severalCpus()) GTEST_SKIP() << "this process may run on one CPU only: no helper";
    const ibvr_asset& a = *asset;
    const uint32_t w = a.slotWidth(), h = a.slotHeight();
    const uint32_t n = uint32_t(a.reader.cameras().size());
    DecodeAhead ahead(a.host);
    ASSERT_TRUE(ahead.init(&a, w, h, a.depth_planes, true));
    std::vector<uint32_t> views;
    for (uint32_t v = n; v-- > 0;) views.push_back(v);
    ahead.start(views.data(), n, w, h);
    for (int i = 0; i < 1000 && ahead.preparedSoFar() < 2; ++i)
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
    ASSERT_GE(ahead.preparedSoFar(), 2u) << "the helper did not run";
    uint32_t taken = 0;
    for (uint32_t v : views) {
        const Sync want = prepareHere(a, v, w, h);
        DecodeAhead::Slot got;
        if (!ahead.take(v, w, h, &got)) continue;  // the drawing thread's to prepare
        ++taken;
        ASSERT_EQ(got.info->status.ok(), want.p.status.ok()) << "view " << v;
        EXPECT_EQ(got.info->status.message, want.p.status.message) << "view " << v;
        if (v == damaged) {
            EXPECT_FALSE(got.info->status.ok());
            EXPECT_NE(got.info->status.message.find("key_view[" + std::to_string(v) + "]"), std::string::npos)
                << got.info->status.message;
        }
        if (!want.p.status.ok()) continue;
        EXPECT_EQ(got.info->crop_x, want.p.crop_x);
        EXPECT_EQ(got.info->crop_y, want.p.crop_y);
        EXPECT_EQ(got.info->depth, want.p.depth) << "view " << v;
        EXPECT_EQ(got.info->depth_near, want.p.depth_near);
        EXPECT_EQ(got.info->depth_far, want.p.depth_far);
        EXPECT_TRUE(std::equal(want.rgba.begin(), want.rgba.end(), got.rgba)) << "view " << v;
        if (a.depth_planes && want.p.depth) {
            EXPECT_TRUE(std::equal(want.codes.begin(), want.codes.end(), got.codes)) << "view " << v;
        }
    }
    EXPECT_GE(taken, 2u);
    ahead.finish();
    EXPECT_EQ(ahead.preparedAhead(), taken);  // what the helper prepared was all taken in order
    DecodeAhead::Slot none;
    EXPECT_FALSE(ahead.take(views[0], w, h, &none)) << "nothing is taken after finish";
}

}  // namespace

TEST(DecodeAhead, PreparesWhatTheDrawingThreadWould) {
    const auto data = makeDeepAsset(coneCameras(60, 48), {}, 4);
    expectHelperMatchesDrawingThread(encode(data), ~0u);
    expectHelperMatchesDrawingThread(encode(withoutDepth(data)), ~0u);
    expectHelperMatchesDrawingThread(damageKeyView(encode(data), 20), 20);
}

TEST(DecodeAhead, StoppedEarlyOrOffLeavesTheViewsToTheDrawingThread) {
    AssetPtr asset = openAsset(encode(makeDeepAsset(coneCameras(60, 48), {}, 4)));
    ASSERT_TRUE(asset);
    const ibvr_asset& a = *asset;
    const uint32_t w = a.slotWidth(), h = a.slotHeight();
    std::vector<uint32_t> views(40);
    for (uint32_t i = 0; i < 40; ++i) views[i] = i;
    DecodeAhead::Slot s;
    {
        DecodeAhead ahead(a.host);
        ASSERT_TRUE(ahead.init(&a, w, h, a.depth_planes, true));
        ahead.start(views.data(), 40, w, h);
        ahead.finish();  // at once: the helper stops wherever it is
        EXPECT_FALSE(ahead.take(0, w, h, &s));
        EXPECT_LE(ahead.preparedAhead(), 40u);
        // A batch under the minimum, or at another slot size, is not taken from the helper.
        ahead.start(views.data(), DecodeAhead::kMinBatch - 1, w, h);
        EXPECT_FALSE(ahead.take(0, w, h, &s));
        ahead.start(views.data(), 40, w, h);
        EXPECT_FALSE(ahead.take(0, w + 8, h, &s));
    }  // destroyed while a batch runs: joined
    DecodeAhead off(a.host);
    ASSERT_TRUE(off.init(&a, w, h, a.depth_planes, false));
    off.start(views.data(), 40, w, h);
    for (uint32_t v : views) EXPECT_FALSE(off.take(v, w, h, &s));
    off.finish();
    EXPECT_EQ(off.preparedAhead(), 0u);
}

// A drawing thread pinned to one CPU gets no helper (it would only take turns with it).
TEST(DecodeAhead, NoHelperForAThreadOnOneCpu) {
    AssetPtr asset = openAsset(encode(makeDeepAsset(coneCameras(60, 48), {}, 4)));
    ASSERT_TRUE(asset);
    const ibvr_asset& a = *asset;
    bool several = true;
    uint64_t prepared = 1;
    std::thread pinned([&] {
        cpu_set_t one;
        CPU_ZERO(&one);
        CPU_SET(sched_getcpu() < 0 ? 0 : sched_getcpu(), &one);
        if (sched_setaffinity(0, sizeof one, &one) != 0) return;
        several = DecodeAhead::severalCpus();
        DecodeAhead ahead(a.host);
        if (!ahead.init(&a, a.slotWidth(), a.slotHeight(), a.depth_planes, true)) return;
        std::vector<uint32_t> views(40);
        for (uint32_t i = 0; i < 40; ++i) views[i] = i;
        ahead.start(views.data(), 40, a.slotWidth(), a.slotHeight());
        DecodeAhead::Slot s;
        for (uint32_t v : views) ahead.take(v, a.slotWidth(), a.slotHeight(), &s);
        ahead.finish();
        prepared = ahead.preparedAhead();
    });
    pinned.join();
    EXPECT_FALSE(several);
    EXPECT_EQ(prepared, 0u);
}

namespace {

// Frame f of an orbit close over the quad (wide angle: its vertices see the eye from directions
// tens of degrees apart, so a frame selects many views) that keeps reaching views it has not used.
Camera orbit(int f) {
    const double az = f * 0.45, tilt = (10 + 2.5 * f) * M_PI / 180, d = 2.2;
    return makeCamera({d * std::sin(tilt) * std::cos(az), d * std::sin(tilt) * std::sin(az), d * std::cos(tilt)},
                      {0, 0, 0}, {0, 1, 0}, 80, 48, 48);
}

// Draws the orbit with the helper (default) and without it (IBVR_RENDERER_NO_THREADS): every
// frame the same bytes and statistics, except that the helper decoded some of the uploads.
// Returns the views the helper decoded.
uint32_t expectNoThreadsDrawsTheSame(const std::vector<uint8_t>& bytes, uint32_t expect_failed) {
    AssetPtr asset = openAsset(bytes);
    EXPECT_TRUE(asset);
    if (!asset) return 0;
    ibvr_renderer_create_info no_threads{};
    no_threads.struct_size = sizeof(no_threads);
    no_threads.flags = IBVR_RENDERER_NO_THREADS;
    RendererPtr with = makeRenderer(asset.get());
    RendererPtr without = makeRenderer(asset.get(), &no_threads);
    EXPECT_TRUE(with && without);
    if (!with || !without) return 0;
    uint32_t ahead = 0;
    for (int f = 0; f < 12; ++f) {
        const RenderResult a = renderWith(with.get(), asset.get(), orbit(f));
        const RenderResult b = renderWith(without.get(), asset.get(), orbit(f));
        EXPECT_EQ(a.result, IBVR_SUCCESS);
        EXPECT_EQ(b.result, IBVR_SUCCESS);
        EXPECT_EQ(a.pixels, b.pixels) << "frame " << f;
        EXPECT_EQ(a.stats.uploads, b.stats.uploads) << "frame " << f;
        EXPECT_EQ(a.stats.views_wanted, b.stats.views_wanted) << "frame " << f;
        EXPECT_EQ(a.stats.slot_count, b.stats.slot_count) << "frame " << f;
        EXPECT_EQ(a.stats.texture_bytes, b.stats.texture_bytes) << "frame " << f;
        EXPECT_EQ(a.stats.failed_views, b.stats.failed_views) << "frame " << f;
        EXPECT_EQ(a.stats.frame_complete, b.stats.frame_complete) << "frame " << f;
        EXPECT_EQ(b.stats.decoded_ahead, 0u);
        EXPECT_LE(a.stats.decoded_ahead, a.stats.uploads);
        if (f == 0) {
            EXPECT_GE(a.stats.uploads, DecodeAhead::kMinBatch) << "the first frame should load a batch";
            if (DecodeAhead::severalCpus()) {
                EXPECT_GE(a.stats.decoded_ahead, 3u) << "the first frame's batch did not use the helper";
            }
        }
        ahead += a.stats.decoded_ahead;
        if (f == 11) {
            EXPECT_EQ(a.stats.failed_views, expect_failed);
        }
    }
    return ahead;
}

}  // namespace

TEST_F(GlTest, NoThreadsDrawsTheSameBytes) {
    // Each batch's first 3 views from the helper, however the threads are scheduled.
    DecodeAhead::leaveToHelperForTests(3);
    struct Reset {
        ~Reset() { DecodeAhead::leaveToHelperForTests(0); }
    } reset;
    const auto data = makeDeepAsset(coneCameras(60, 48), {}, 4);
    uint32_t ahead = expectNoThreadsDrawsTheSame(encode(data), 0);
    ahead += expectNoThreadsDrawsTheSame(encode(withoutDepth(data)), 0);
    // A damaged view that the first frame wants: left out by both, at the same frame.
    AssetPtr probe = openAsset(encode(data));
    ibvr_renderer* r = nullptr;
    ASSERT_EQ(ibvr_renderer_create(probe.get(), nullptr, &r, nullptr), IBVR_SUCCESS);
    RendererPtr rp(r);
    ibvr_view v = viewFor(probe.get(), orbit(0));
    uint32_t wanted[64], count = 0;
    ASSERT_EQ(ibvr_renderer_query_views(r, &v, wanted, 64, &count), IBVR_SUCCESS);
    ASSERT_GE(count, 3u);
    ahead += expectNoThreadsDrawsTheSame(damageKeyView(encode(data), wanted[2]), 1);
    // Which thread decodes which view depends on timing (the drawing thread takes what the helper
    // has not reached), except for the first 3 of each batch here.
    if (DecodeAhead::severalCpus()) {
        EXPECT_GE(ahead, 3u * 3) << "the helper thread decoded too little";
    } else {
        EXPECT_EQ(ahead, 0u) << "one CPU: no helper";
    }
}
