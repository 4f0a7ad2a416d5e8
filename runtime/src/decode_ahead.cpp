// runtime/src/decode_ahead.cpp: see decode_ahead.h.
#include "decode_ahead.h"

#include "depth_fill.h"

#include <algorithm>
#include <cstring>
#include <new>
#include <string>

#if !defined(__EMSCRIPTEN__) || defined(__EMSCRIPTEN_PTHREADS__)
#define IBVR_HAVE_THREADS 1
#include <pthread.h>
#endif
#if defined(__linux__)
#include <sched.h>
#include <sys/mman.h>
#endif

namespace ibvr::runtime {

void placeInSlot(const uint8_t* crop, uint32_t w, uint32_t h, size_t texel, uint32_t slot_w, uint32_t slot_h,
                 uint8_t* slot) {
    const size_t stride = size_t(slot_w) * texel, row = size_t(w) * texel;
    std::memset(slot, 0, stride);
    for (uint32_t y = 0; y < h; ++y) {
        uint8_t* dst = slot + (size_t(y) + 1) * stride;
        std::memset(dst, 0, texel);
        std::memcpy(dst + texel, crop + size_t(y) * row, row);
        std::memset(dst + texel + row, 0, stride - texel - row);
    }
    std::memset(slot + (size_t(h) + 1) * stride, 0, (size_t(slot_h) - h - 1) * stride);
}

PreparedView prepareKeyView(const ibvr_asset& asset, uint32_t view, uint32_t slot_w, uint32_t slot_h,
                            formats::KeyViewImage* img_out, uint8_t* rgba, uint8_t* codes, uint32_t* fill_scratch) {
    PreparedView p;
    formats::KeyViewImage& img = *img_out;
    formats::KeyViewDecode what;
    what.float_depth = false;  // the slots take the 8-bit codes
    p.status = asset.decodeKeyView(view, &img, what);
    const formats::Camera& cam = asset.reader.cameras()[view];
    if (p.status.ok() &&
        (img.width != cam.width || img.height != cam.height || img.crop_x > img.width ||
         img.crop_w > img.width - img.crop_x || img.crop_y > img.height || img.crop_h > img.height - img.crop_y ||
         img.rgba.size() != size_t(img.crop_w) * img.crop_h * 4))
        p.status = formats::Status::error(asset.label() + ": key view " + std::to_string(view) +
                                          ": image size or crop does not match its camera");
    if (p.status.ok() && (img.crop_w + 2 > slot_w || img.crop_h + 2 > slot_h))
        p.status = formats::Status::error(asset.label() + ": key view " + std::to_string(view) + ": crop " +
                                          std::to_string(img.crop_w) + "x" + std::to_string(img.crop_h) +
                                          " is larger than its frame's header said");
    if (!p.status.ok()) return p;
    p.crop_x = img.crop_x, p.crop_y = img.crop_y;
    p.signed_texels = img.signed_texels;
    // The slot holds the view's crop at texel offset (1, 1) with a transparent border (and
    // transparent texels right of and below a crop smaller than the slot), so that bilinear
    // filtering at the crop's edges blends with transparency, exactly as the uncropped key view
    // would (outside its crop a key view is transparent), and CLAMP_TO_EDGE makes everything
    // outside transparent.
    placeInSlot(img.rgba.data(), img.crop_w, img.crop_h, 4, slot_w, slot_h, rgba);
    const size_t n = img.depth_code.size();
    if (n == 0 || n != size_t(img.crop_w) * img.crop_h) return p;
    if (!codes) {
        p.stray_depth = true;
        return p;
    }
    const uint8_t* q = img.depth_code.data();
    if (std::find_if(q, q + n, [](uint8_t c) { return c != 0; }) == q + n) return p;  // a plane of no depth
    placeInSlot(q, img.crop_w, img.crop_h, 1, slot_w, slot_h, codes);
    fillEmptyDepthCodes(codes, slot_w, slot_h, fill_scratch);
    p.depth = true;
    p.depth_near = img.depth_near, p.depth_far = img.depth_far;
    return p;
}

namespace {
std::atomic<uint32_t> g_leave_to_helper{0};
}  // namespace

void DecodeAhead::leaveToHelperForTests(uint32_t n) { g_leave_to_helper = n; }

bool DecodeAhead::severalCpus() {
#if defined(__linux__)
    cpu_set_t set;
    CPU_ZERO(&set);
    if (sched_getaffinity(0, sizeof set, &set) == 0) return CPU_COUNT(&set) > 1;
#endif
    return true;
}

DecodeAhead::DecodeAhead(const Host& host)
    : m_host(host),
      m_fill_scratch(HostAllocator<uint32_t>(&host)),
      m_index(HostAllocator<int32_t>(&host)),
      m_done(HostAllocator<PreparedView>(&host)),
      m_batch_views(HostAllocator<uint32_t>(&host)),
      m_ready(HostAllocator<uint8_t>(&host)) {}

DecodeAhead::~DecodeAhead() { finish(); }

bool DecodeAhead::init(const ibvr_asset* asset, uint32_t full_w, uint32_t full_h, bool depth_slots, bool threads) {
    m_asset = asset;
    m_depth = depth_slots;
    m_threads = false;
#if IBVR_HAVE_THREADS
    if (!threads || !severalCpus()) return true;
    const uint32_t views = uint32_t(asset->reader.cameras().size());
    try {
        m_img.emplace(&asset->allocator);
        m_img->rgba.reserve(size_t(asset->max_view_width) * asset->max_view_height * 4);
        if (depth_slots) m_img->depth_code.reserve(size_t(asset->max_view_width) * asset->max_view_height);
        if (depth_slots) m_fill_scratch.resize(size_t(full_w) * full_h);
        m_index.assign(views, -1);
        m_done.reserve(views);
        m_ready.reserve(views);
        m_batch_views.reserve(views);
    } catch (const std::bad_alloc&) {
        return false;
    }
    {
        std::lock_guard<std::mutex> lock(asset->decode_mutex);
        if (!asset->reader.reserveKeyViewDecode().ok()) return false;
    }
    m_threads = true;
#else
    (void)full_w, (void)full_h, (void)threads;
#endif
    return true;
}

void DecodeAhead::start(const uint32_t* views, uint32_t count, uint32_t slot_w, uint32_t slot_h) {
    finish();
#if IBVR_HAVE_THREADS
    if (!m_threads || count < kMinBatch) return;
    m_slot_bytes = size_t(slot_w) * slot_h * (m_depth ? 5 : 4);
    count = uint32_t(std::min<uint64_t>(count, kMaxBatchBytes / std::max<size_t>(m_slot_bytes, 1)));
    if (count < kMinBatch) return;
    const size_t bytes = size_t(count) * m_slot_bytes;
    m_pool = static_cast<uint8_t*>(m_host.allocate(bytes, 64));
    if (!m_pool) return;
#if defined(__linux__) && defined(MADV_HUGEPAGE)
    // The pool is written once and soon freed: in 2 MiB pages its first touch costs a few page
    // faults instead of one per 4 KiB (a hint; the kernel may ignore it).
    constexpr uintptr_t kHuge = uintptr_t(2) << 20;
    const uintptr_t lo = (uintptr_t(m_pool) + kHuge - 1) & ~(kHuge - 1),
                    hi = (uintptr_t(m_pool) + bytes) & ~(kHuge - 1);
    if (hi > lo) madvise(reinterpret_cast<void*>(lo), hi - lo, MADV_HUGEPAGE);
#endif
    try {
        m_batch_views.assign(views, views + count);
        m_done.assign(count, PreparedView{});
        m_ready.assign(count, 0);
    } catch (const std::bad_alloc&) {
        m_host.deallocate(m_pool);
        m_pool = nullptr;
        return;
    }
    m_count = count, m_slot_w = slot_w, m_slot_h = slot_h;
    m_prepared = 0;
    m_waiting = -1;
    m_next = 0;
    m_stop = false;
    pthread_t thread;
    if (pthread_create(&thread, nullptr, &DecodeAhead::threadMain, this) != 0) {
        m_host.deallocate(m_pool);
        m_pool = nullptr;
        m_count = 0;
        return;
    }
    static_assert(sizeof(pthread_t) <= sizeof(m_thread), "pthread_t must fit the opaque handle");
    std::memcpy(&m_thread, &thread, sizeof thread);
    for (uint32_t i = 0; i < count; ++i) m_index[m_batch_views[i]] = int32_t(i);
    m_running = true;
#else
    (void)views, (void)count, (void)slot_w, (void)slot_h;
#endif
}

void* DecodeAhead::threadMain(void* self) {
    static_cast<DecodeAhead*>(self)->run();
    return nullptr;
}

// The helper claims places in order; the drawing thread, once it has caught up, claims the ones
// the helper has not reached and prepares them itself (take() returns false), so the two finish a
// batch together instead of the drawing thread waiting for the helper's tail.
void DecodeAhead::run() {
    for (uint32_t i = m_next.fetch_add(1); i < m_count && !m_stop.load(std::memory_order_relaxed);
         i = m_next.fetch_add(1)) {
        uint8_t* rgba = m_pool + size_t(i) * m_slot_bytes;
        uint8_t* codes = m_depth ? rgba + size_t(m_slot_w) * m_slot_h * 4 : nullptr;
        PreparedView p;
        try {
            p = prepareKeyView(*m_asset, m_batch_views[i], m_slot_w, m_slot_h, &*m_img, rgba, codes,
                               m_fill_scratch.data());
        } catch (const std::bad_alloc&) {  // building a message failed: the view is refused all the same
            p.status.ok_ = false;
        }
        std::lock_guard<std::mutex> lock(m_mutex);
        m_done[i] = std::move(p);
        m_ready[i] = 1;
        ++m_prepared;
        if (m_waiting == int64_t(i)) m_ready_cv.notify_one();  // a wake-up costs a cross-CPU interrupt
    }
}

bool DecodeAhead::take(uint32_t view, uint32_t slot_w, uint32_t slot_h, Slot* out) {
    if (!m_running || view >= m_index.size() || m_index[view] < 0 || slot_w != m_slot_w || slot_h != m_slot_h)
        return false;
    const uint32_t i = uint32_t(m_index[view]);
    // Not claimed by the helper yet: the drawing thread takes it (and whatever the helper skipped
    // before it, which the drawing thread has passed).
    if (i >= g_leave_to_helper.load(std::memory_order_relaxed))
        for (uint32_t next = m_next.load(); next <= i;)
            if (m_next.compare_exchange_weak(next, i + 1)) return false;
    std::unique_lock<std::mutex> lock(m_mutex);
    m_waiting = int64_t(i);
    m_ready_cv.wait(lock, [&] { return m_ready[i] != 0; });
    m_waiting = -1;
    uint8_t* rgba = m_pool + size_t(i) * m_slot_bytes;
    *out = {&m_done[i], rgba, m_depth ? rgba + size_t(m_slot_w) * m_slot_h * 4 : nullptr};
    return true;
}

uint32_t DecodeAhead::preparedSoFar() {
    std::lock_guard<std::mutex> lock(m_mutex);
    return m_running ? m_prepared : 0;
}

void DecodeAhead::finish() {
    if (!m_running) return;
#if IBVR_HAVE_THREADS
    m_stop = true;
    pthread_t thread;
    std::memcpy(&thread, &m_thread, sizeof thread);
    pthread_join(thread, nullptr);
#endif
    m_prepared_total += m_prepared;
    for (uint32_t v : m_batch_views) m_index[v] = -1;
    m_batch_views.clear();
    m_done.clear();
    m_ready.clear();
    m_host.deallocate(m_pool);
    m_pool = nullptr;
    m_count = 0;
    m_running = false;
}

}  // namespace ibvr::runtime
