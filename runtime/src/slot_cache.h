// runtime/src/slot_cache.h: which key view lives in which texture-array slot, least recently used
// replacement. Pure bookkeeping, no GL, so residency policies are testable on their own.
#pragma once

#include "host.h"

#include <cstddef>
#include <cstdint>

namespace ibvr::runtime {

class SlotCache {
public:
    static constexpr int32_t kNone = -1;

    // Tables on `host`'s allocator (null: malloc).
    explicit SlotCache(const Host* host = nullptr)
        : m_slot_of_view(HostAllocator<int32_t>(host)),
          m_view_of_slot(HostAllocator<int32_t>(host)),
          m_last_used(HostAllocator<uint64_t>(host)) {}

    void reset(uint32_t slot_count, uint32_t view_count);
    // Appends free slots up to `slot_count` (no fewer than now); resident views keep their slots.
    void grow(uint32_t slot_count);
    uint32_t slotCount() const { return uint32_t(m_view_of_slot.size()); }
    uint32_t residentCount() const { return m_resident; }
    uint32_t freeCount() const { return slotCount() - m_resident; }

    int32_t slotOf(uint32_t view) const { return m_slot_of_view[view]; }
    int32_t viewOf(uint32_t slot) const { return m_view_of_slot[slot]; }
    // Marks the view's slot as used in frame `frame` (so it is not evicted for this frame's views).
    void touch(uint32_t view, uint64_t frame);
    // A slot for `view` (not resident): a free slot, else the least recently used one not used in
    // `frame`, whose view is evicted (returned through *evicted, or kNone). kNone if every slot is
    // in use this frame. The new slot counts as used in `frame`.
    int32_t acquire(uint32_t view, uint64_t frame, int32_t* evicted);
    // Frees the view's slot (e.g. its upload failed).
    void release(uint32_t view);
    bool hasFreeOrEvictable(uint64_t frame) const;

private:
    HostVector<int32_t> m_slot_of_view;
    HostVector<int32_t> m_view_of_slot;
    HostVector<uint64_t> m_last_used;  // per slot; 0 = never
    uint32_t m_resident = 0;
};

}  // namespace ibvr::runtime
