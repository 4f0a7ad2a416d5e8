// runtime/src/decode_ahead.h: preparing key views for their slots (decode, layout at the slot's
// size, depth codes filled), on the drawing thread or, for a draw that loads many views at once,
// on a helper thread that runs only while that draw does.
//
// Why a helper: the first frame of an asset (or a jump to an unseen side) loads hundreds of views.
// Most of that draw is the GL driver creating the slot arrays (llvmpipe zero-fills them, and the
// first touch of fresh pages is slow on virtual machines) and zstd decoding the views; the two do
// not depend on each other, so the helper decodes and lays out the views, nearest first, while the
// drawing thread grows the arrays, and the drawing thread then only uploads. Nothing about what is
// drawn changes: the same views, the same bytes, the same order of uploads, the same failures.
//
// Threads: the helper is started by one draw and joined before that draw returns, so that the API's
// threading rules stay as they are (a renderer is used from one thread, callbacks come on the
// calling thread). It decodes through the asset's decode mutex and allocates nothing (its buffers
// are allocated, and the asset's decode buffers reserved, on the drawing thread before it starts),
// so the host's allocator is called from the drawing thread only. Where threads are not available
// (a browser build without pthreads, pthread_create failing) or the host set
// IBVR_RENDERER_NO_THREADS, the views are prepared on the drawing thread as they are uploaded.
#pragma once

#include "asset_impl.h"
#include "host.h"

#include <ibvr/formats/asset_reader.h>

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <mutex>
#include <optional>

namespace ibvr::runtime {

// What preparing one key view found; the slot's texels are in buffers the caller gave.
struct PreparedView {
    formats::Status status;  // not ok: why the view is left out (logged by the drawing thread)
    uint32_t crop_x = 0, crop_y = 0;
    bool depth = false;          // the depth buffer holds the view's codes, filled (a non-empty plane)
    bool stray_depth = false;    // the view has a depth plane but the slots keep none
    bool signed_texels = false;  // the colour bytes are s8 (formats::KeyViewImage::signed_texels)
    double depth_near = 0, depth_far = 0;
};

// Decodes key view `view` of `asset` into `img` (its vectors reused) and writes it as a slot of
// slot_w x slot_h texels: RGBA8 into `rgba` (slot_w * slot_h * 4 bytes) and, when `codes` is not
// null (the slots keep depth), the view's depth codes, their empty texels filled
// (fillEmptyDepthCodes, with `fill_scratch` of slot_w * slot_h), into `codes` (slot_w * slot_h).
// The crop sits at texel (1, 1) with a transparent border. Touches nothing but its arguments and
// the asset's decoder (behind its mutex), so it runs on any thread.
PreparedView prepareKeyView(const ibvr_asset& asset, uint32_t view, uint32_t slot_w, uint32_t slot_h,
                            formats::KeyViewImage* img, uint8_t* rgba, uint8_t* codes, uint32_t* fill_scratch);

// Writes a crop of w x h texels of `texel` bytes at (1, 1) of a slot of slot_w x slot_h texels,
// every other texel zero; each byte is written once.
void placeInSlot(const uint8_t* crop, uint32_t w, uint32_t h, size_t texel, uint32_t slot_w, uint32_t slot_h,
                 uint8_t* slot);

class DecodeAhead {
public:
    // Batches of fewer views are prepared on the drawing thread (a streaming draw's few uploads
    // would not repay starting a thread).
    static constexpr uint32_t kMinBatch = 8;  // ibvr.h says so (IBVR_RENDERER_NO_THREADS)
    // The most memory one batch's prepared slots take; a larger batch prepares its first views
    // ahead and the rest on the drawing thread.
    static constexpr uint64_t kMaxBatchBytes = uint64_t(128) << 20;

    explicit DecodeAhead(const Host& host);
    ~DecodeAhead();
    DecodeAhead(const DecodeAhead&) = delete;
    DecodeAhead& operator=(const DecodeAhead&) = delete;

    // Whether this thread may run on more than one CPU: on one (a process pinned to a core) the
    // helper is not used, as it would only take turns with the drawing thread and add its memory.
    static bool severalCpus();
    // For tests: the drawing thread leaves the first `n` views of every batch to the helper
    // (waits for them instead of taking them), so that a test sees the helper's work whatever the
    // timing. 0, the default, outside tests.
    static void leaveToHelperForTests(uint32_t n);

    // At create: the asset (its views' largest slot is full_w x full_h texels), whether its slots
    // keep depth, and whether a helper may be used at all. Reserves the helper's image and the
    // asset's decode buffers, so the helper never allocates. False when that allocation fails
    // (the renderer then prepares everything on the drawing thread).
    bool init(const ibvr_asset* asset, uint32_t full_w, uint32_t full_h, bool depth_slots, bool threads);

    // Starts preparing `views` (in that order) as slots of slot_w x slot_h texels on the helper.
    // Does nothing when threads are off, the batch is under kMinBatch, or its memory or the thread
    // cannot be had: take() then finds nothing and the caller prepares each view itself.
    void start(const uint32_t* views, uint32_t count, uint32_t slot_w, uint32_t slot_h);
    // The prepared slot of `view` at slot_w x slot_h, waiting for the helper if it is preparing
    // it; false when `view` is not in the running batch (or the slot size changed since it
    // started), or the helper has not reached it: the caller then prepares it itself (the helper
    // goes on with the views after it). Views are taken in the batch's order.
    struct Slot {
        const PreparedView* info;
        const uint8_t* rgba;
        const uint8_t* codes;  // null when the slots keep no depth
    };
    bool take(uint32_t view, uint32_t slot_w, uint32_t slot_h, Slot* out);
    // Stops the helper (views it has not reached are not prepared), joins it and frees the batch.
    void finish();
    // Views the helper prepared: in the running batch so far, and in every batch since init (for
    // tests, to see that the helper ran).
    uint32_t preparedSoFar();
    uint64_t preparedAhead() const { return m_prepared_total; }

private:
    static void* threadMain(void* self);
    void run();

    const Host& m_host;
    const ibvr_asset* m_asset = nullptr;
    bool m_threads = false;
    bool m_depth = false;
    std::optional<formats::KeyViewImage> m_img;  // the helper's, reserved for the largest view
    HostVector<uint32_t> m_fill_scratch;         // the helper's, for the largest slot
    HostVector<int32_t> m_index;                 // per view: its place in the batch, -1 if none
    HostVector<PreparedView> m_done;             // per place in the batch, once prepared by the helper

    // The running batch.
    bool m_running = false;
    [[maybe_unused]] uint64_t m_thread = 0;  // pthread_t, kept opaque here (unused without threads)
    uint32_t m_count = 0, m_slot_w = 0, m_slot_h = 0;
    uint8_t* m_pool = nullptr;  // m_count slots of RGBA (and depth codes), from the host's allocator
    size_t m_slot_bytes = 0;
    HostVector<uint32_t> m_batch_views;
    std::atomic<bool> m_stop{false};
    std::atomic<uint32_t> m_next{0};  // the first place neither thread has claimed
    std::mutex m_mutex;
    std::condition_variable m_ready_cv;
    HostVector<uint8_t> m_ready;  // per place: prepared by the helper (under m_mutex)
    uint32_t m_prepared = 0;      // places the helper prepared (under m_mutex)
    int64_t m_waiting = -1;       // the place the drawing thread waits for in take() (under m_mutex)
    uint64_t m_prepared_total = 0;
};

}  // namespace ibvr::runtime
