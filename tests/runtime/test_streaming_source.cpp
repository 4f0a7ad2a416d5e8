// tests/runtime/test_streaming_source.cpp: an asset read through a host's source
// (ibvr_asset_open_source), as the web viewer streams one with range requests: the prefix an open
// needs, found step by step from the bytes themselves; key views whose bytes are not loaded yet are
// neither errors nor failures but pending (drawn from the nearest resident view, counted in
// views_pending); once loaded they draw exactly what a file gives; damaged or unreadable frames fail
// as they do from a file.
#include "deep_asset.h"
#include "runtime_test_util.h"

#include <ibvr/formats/asset_reader.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>
#include <string>
#include <thread>
#include <vector>

using namespace ibvr::test;

namespace {

// The asset's bytes, of which the test "loads" ranges; reads of bytes not loaded are pending.
struct SparseSource {
    std::vector<uint8_t> bytes;
    std::vector<uint8_t> loaded;          // per byte
    uint64_t fail_from = 0, fail_to = 0;  // reads overlapping [fail_from, fail_to) fail
    uint32_t reads = 0;
    std::thread::id owner = std::this_thread::get_id();
    bool other_thread = false;  // read was called on another thread than the one that made the source

    explicit SparseSource(std::vector<uint8_t> b) : bytes(std::move(b)), loaded(bytes.size(), 0) {}
    void load(uint64_t offset, uint64_t size) {
        std::fill(loaded.begin() + std::ptrdiff_t(offset), loaded.begin() + std::ptrdiff_t(offset + size), 1);
    }
    static ibvr_read_result read(void* user, uint64_t offset, size_t size, void* dst) {
        SparseSource& s = *static_cast<SparseSource*>(user);
        ++s.reads;
        if (std::this_thread::get_id() != s.owner) s.other_thread = true;
        if (offset < s.fail_to && offset + size > s.fail_from) return IBVR_READ_ERROR;
        for (uint64_t k = offset; k < offset + size; ++k)
            if (!s.loaded[size_t(k)]) return IBVR_READ_PENDING;
        std::memcpy(dst, s.bytes.data() + offset, size);
        return IBVR_READ_OK;
    }
    ibvr_asset_source source() {
        ibvr_asset_source src{};
        src.struct_size = sizeof(src);
        src.read = &SparseSource::read;
        src.user = this;
        src.size = bytes.size();
        return src;
    }
};

// Loads what ibvr_asset_open_prefix asks for, step by step; returns the steps.
int loadPrefix(SparseSource* s, uint64_t* prefix) {
    uint64_t have = 0, need = 0;
    int steps = 0;
    for (;;) {
        ibvr_error err{};
        EXPECT_EQ(ibvr_asset_open_prefix(s->bytes.data(), size_t(have), &need, &err), IBVR_SUCCESS) << err.message;
        if (need <= have || steps > 8) break;
        have = std::min<uint64_t>(need, s->bytes.size());
        s->load(0, have);
        ++steps;
    }
    *prefix = have;
    return steps;
}

struct Logged {
    std::vector<std::string> warnings;
    static void fn(void* user, ibvr_log_level level, const char* message) {
        if (level >= IBVR_LOG_WARNING) static_cast<Logged*>(user)->warnings.push_back(message);
    }
};

AssetPtr openFromSource(SparseSource* s, Logged* log, ibvr_result* result = nullptr, std::string* message = nullptr) {
    ibvr_asset_open_info oi{};
    oi.log = {&Logged::fn, log, IBVR_LOG_WARNING};
    const ibvr_asset_source src = s->source();
    ibvr_asset* a = nullptr;
    ibvr_error err{};
    const ibvr_result r = ibvr_asset_open_source(&src, "streamed.olf", &oi, &a, &err);
    if (result) *result = r;
    if (message) *message = err.message;
    return AssetPtr(a);
}

// An asset opened from a source holding just the prefix the open needs, and a renderer that logs
// (the renderer logs the views it leaves out) into `log`.
struct Streamed {
    AssetPtr asset;
    RendererPtr renderer;
};
Streamed openStreamed(SparseSource* s, Logged* log) {
    uint64_t prefix = 0;
    loadPrefix(s, &prefix);
    Streamed out;
    out.asset = openFromSource(s, log);
    if (!out.asset) return out;
    ibvr_renderer_create_info ri{};
    ri.log = {&Logged::fn, log, IBVR_LOG_WARNING};
    out.renderer = makeRenderer(out.asset.get(), &ri);
    return out;
}

Camera eyeAt(double az) {
    return makeCamera({2.2 * std::sin(0.3) * std::cos(az), 2.2 * std::sin(0.3) * std::sin(az), 2.2 * std::cos(0.3)},
                      {0, 0, 0}, {0, 1, 0}, 80, 48, 48);
}

}  // namespace

TEST(StreamingSource, ThePrefixAnOpenNeedsIsFoundFromTheBytes) {
    const std::vector<uint8_t> bytes = encode(makeDeepAsset(coneCameras(60, 48), {}, 4));
    SparseSource s(bytes);
    uint64_t prefix = 0;
    EXPECT_EQ(loadPrefix(&s, &prefix), 3);  // the header, the table, the small sections
    EXPECT_LT(prefix, bytes.size() / 3) << "the prefix should be a small part of the asset";
    // Without the small sections (only the header and the table) the open cannot read them.
    {
        SparseSource fewer(bytes);
        ibvr_error perr{};
        uint64_t table_end = 0, small_end = 0;
        ASSERT_EQ(ibvr_asset_open_prefix(bytes.data(), 64, &table_end, &perr), IBVR_SUCCESS);
        ASSERT_EQ(ibvr_asset_open_prefix(bytes.data(), size_t(table_end), &small_end, &perr), IBVR_SUCCESS);
        EXPECT_EQ(small_end, prefix);
        fewer.load(0, table_end);
        Logged log;
        ibvr_result r = IBVR_SUCCESS;
        std::string message;
        EXPECT_FALSE(openFromSource(&fewer, &log, &r, &message));
        EXPECT_EQ(r, IBVR_ERROR_NOT_LOADED);
        EXPECT_NE(message.find("streamed.olf"), std::string::npos) << message;
        EXPECT_NE(message.find("not loaded yet"), std::string::npos) << message;
    }
    Logged log;
    AssetPtr asset = openFromSource(&s, &log);
    ASSERT_TRUE(asset);
    EXPECT_TRUE(log.warnings.empty());
    ibvr_asset_info info{};
    ASSERT_EQ(ibvr_asset_get_info(asset.get(), &info), IBVR_SUCCESS);
    EXPECT_EQ(info.view_count, 60u);
    // Key-view ranges: in the file, after the prefix's small sections, 64-byte aligned, disjoint.
    uint64_t last_end = 0;
    for (uint32_t v = 0; v < info.view_count; ++v) {
        uint64_t off = 0, size = 0;
        ASSERT_EQ(ibvr_asset_key_view_range(asset.get(), v, &off, &size), IBVR_SUCCESS);
        EXPECT_EQ(off % 64, 0u);
        EXPECT_EQ((off + size) % 64, 0u);
        EXPECT_GE(off, last_end);
        EXPECT_LE(off + size, bytes.size());
        last_end = off + size;
    }
    uint64_t off = 0, size = 0;
    EXPECT_EQ(ibvr_asset_key_view_range(asset.get(), 60, &off, &size), IBVR_ERROR_INVALID_ARGUMENT);
    EXPECT_EQ(ibvr_asset_key_view_range(asset.get(), 0, nullptr, &size), IBVR_ERROR_INVALID_ARGUMENT);
    // Bytes that are no asset, and bad arguments.
    std::vector<uint8_t> junk(200, 0x41);
    ibvr_error err{};
    uint64_t need = 0;
    EXPECT_EQ(ibvr_asset_open_prefix(junk.data(), junk.size(), &need, &err), IBVR_ERROR_INVALID_ASSET);
    EXPECT_NE(std::string(err.message).find("identifier"), std::string::npos) << err.message;
    EXPECT_EQ(ibvr_asset_open_prefix(nullptr, 10, &need, nullptr), IBVR_ERROR_INVALID_ARGUMENT);
    EXPECT_EQ(ibvr_asset_open_prefix(junk.data(), 10, nullptr, nullptr), IBVR_ERROR_INVALID_ARGUMENT);
    ibvr_asset_source no_read{};
    ibvr_asset* a = nullptr;
    EXPECT_EQ(ibvr_asset_open_source(&no_read, "x", nullptr, &a, nullptr), IBVR_ERROR_INVALID_ARGUMENT);
    EXPECT_EQ(ibvr_asset_open_source(nullptr, "x", nullptr, &a, nullptr), IBVR_ERROR_INVALID_ARGUMENT);
}

TEST_F(GlTest, PendingViewsLoadLaterAndThenDrawWhatAFileDraws) {
    const std::vector<uint8_t> bytes = encode(makeDeepAsset(coneCameras(60, 48), {}, 4));
    AssetPtr whole = openAsset(bytes);
    RendererPtr whole_r = makeRenderer(whole.get());
    SparseSource s(bytes);
    Logged log;
    Streamed st = openStreamed(&s, &log);
    ASSERT_TRUE(st.asset);
    AssetPtr& asset = st.asset;
    RendererPtr& r = st.renderer;
    ASSERT_TRUE(r && whole_r);
    const Camera eye = eyeAt(0.4);
    // Nothing loaded: every wanted view pending, nothing drawn, nothing failed.
    RenderResult first = renderWith(r.get(), asset.get(), eye);
    ASSERT_EQ(first.result, IBVR_SUCCESS);
    EXPECT_GT(first.stats.views_wanted, 3u);
    EXPECT_EQ(first.stats.views_pending, first.stats.views_wanted);
    EXPECT_EQ(first.stats.views_missing, first.stats.views_wanted);
    EXPECT_EQ(first.stats.frame_complete, 0u);
    EXPECT_EQ(first.stats.uploads, 0u);
    EXPECT_EQ(first.stats.failed_views, 0u);
    EXPECT_EQ(first.stats.resident_views, 0u);
    EXPECT_TRUE(log.warnings.empty());
    // The host loads the wanted views, nearest first: half of them, then the rest.
    ibvr_view v = viewFor(asset.get(), eye);
    std::vector<uint32_t> wanted(64);
    uint32_t count = 0;
    ASSERT_EQ(ibvr_renderer_query_views(r.get(), &v, wanted.data(), 64, &count), IBVR_SUCCESS);
    ASSERT_EQ(count, first.stats.views_wanted);
    for (uint32_t i = 0; i < count / 2; ++i) {
        uint64_t off = 0, size = 0;
        ASSERT_EQ(ibvr_asset_key_view_range(asset.get(), wanted[i], &off, &size), IBVR_SUCCESS);
        s.load(off, size);
    }
    RenderResult half = renderWith(r.get(), asset.get(), eye);
    EXPECT_EQ(half.stats.views_pending, count - count / 2);
    EXPECT_EQ(half.stats.resident_views, count / 2 + half.stats.prefetched);
    EXPECT_GT(half.stats.fallbacks, 0u);  // the pending ones drawn from resident neighbours
    EXPECT_EQ(half.stats.frame_complete, 0u);
    for (uint32_t i = count / 2; i < count; ++i) {
        uint64_t off = 0, size = 0;
        ASSERT_EQ(ibvr_asset_key_view_range(asset.get(), wanted[i], &off, &size), IBVR_SUCCESS);
        s.load(off, size);
    }
    RenderResult done = renderWith(r.get(), asset.get(), eye);
    EXPECT_EQ(done.stats.views_pending, 0u);
    EXPECT_EQ(done.stats.frame_complete, 1u);
    EXPECT_EQ(done.stats.failed_views, 0u);
    const RenderResult want = renderWith(whole_r.get(), whole.get(), eye);
    EXPECT_EQ(done.pixels, want.pixels) << "a streamed asset, once loaded, draws what the bytes in memory draw";
    EXPECT_TRUE(log.warnings.empty());
    EXPECT_EQ(done.stats.decoded_ahead, 0u);
    EXPECT_FALSE(s.other_thread) << "the source was read from a thread the host did not call from";
}

TEST_F(GlTest, StreamedFramesThatAreDamagedOrUnreadableFailAsFromAFile) {
    const std::vector<uint8_t> bytes = encode(makeDeepAsset(coneCameras(60, 48), {}, 4));
    const Camera eye = eyeAt(1.1);
    for (int mode = 0; mode < 2; ++mode) {
        SparseSource s(bytes);
        Logged log;
        Streamed st = openStreamed(&s, &log);
        ASSERT_TRUE(st.asset);
        AssetPtr& asset = st.asset;
        RendererPtr& r = st.renderer;
        ibvr_view v = viewFor(asset.get(), eye);
        std::vector<uint32_t> wanted(64);
        uint32_t count = 0;
        ASSERT_EQ(ibvr_renderer_query_views(r.get(), &v, wanted.data(), 64, &count), IBVR_SUCCESS);
        ASSERT_GE(count, 2u);
        uint64_t bad_off = 0, bad_size = 0;
        ASSERT_EQ(ibvr_asset_key_view_range(asset.get(), wanted[1], &bad_off, &bad_size), IBVR_SUCCESS);
        for (uint32_t i = 0; i < count; ++i) {
            uint64_t off = 0, size = 0;
            ibvr_asset_key_view_range(asset.get(), wanted[i], &off, &size);
            s.load(off, size);
        }
        if (mode == 0)
            s.bytes[size_t(bad_off + bad_size / 3)] ^= 0x20;  // damaged in transfer
        else
            s.fail_from = bad_off, s.fail_to = bad_off + bad_size;  // the host cannot read it
        const RenderResult out = renderWith(r.get(), asset.get(), eye);
        ASSERT_EQ(out.result, IBVR_SUCCESS);
        EXPECT_EQ(out.stats.failed_views, 1u) << "mode " << mode;
        ASSERT_EQ(log.warnings.size(), 1u) << "mode " << mode;
        EXPECT_NE(log.warnings[0].find("streamed.olf"), std::string::npos) << log.warnings[0];
        EXPECT_NE(log.warnings[0].find("key_view[" + std::to_string(wanted[1]) + "]"), std::string::npos)
            << log.warnings[0];
        EXPECT_NE(log.warnings[0].find(mode == 0 ? "checksum" : "failed"), std::string::npos) << log.warnings[0];
    }
}
