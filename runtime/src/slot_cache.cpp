// runtime/src/slot_cache.cpp: see slot_cache.h.
#include "slot_cache.h"

namespace ibvr::runtime {

void SlotCache::reset(uint32_t slot_count, uint32_t view_count) {
    m_slot_of_view.assign(view_count, kNone);
    m_view_of_slot.assign(slot_count, kNone);
    m_last_used.assign(slot_count, 0);
    m_resident = 0;
}

void SlotCache::grow(uint32_t slot_count) {
    if (slot_count <= slotCount()) return;
    m_view_of_slot.resize(slot_count, kNone);
    m_last_used.resize(slot_count, 0);
}

void SlotCache::touch(uint32_t view, uint64_t frame) {
    const int32_t s = m_slot_of_view[view];
    if (s != kNone) m_last_used[size_t(s)] = frame;
}

int32_t SlotCache::acquire(uint32_t view, uint64_t frame, int32_t* evicted) {
    *evicted = kNone;
    int32_t best = kNone;
    for (uint32_t s = 0; s < m_view_of_slot.size(); ++s) {
        if (m_view_of_slot[s] == kNone) {
            best = int32_t(s);
            break;
        }
        if (m_last_used[s] >= frame) continue;
        if (best == kNone || m_last_used[s] < m_last_used[size_t(best)]) best = int32_t(s);
    }
    if (best == kNone) return kNone;
    const int32_t old = m_view_of_slot[size_t(best)];
    if (old != kNone) {
        m_slot_of_view[size_t(old)] = kNone;
        *evicted = old;
    } else {
        ++m_resident;
    }
    m_view_of_slot[size_t(best)] = int32_t(view);
    m_slot_of_view[view] = best;
    m_last_used[size_t(best)] = frame;
    return best;
}

void SlotCache::release(uint32_t view) {
    const int32_t s = m_slot_of_view[view];
    if (s == kNone) return;
    m_slot_of_view[view] = kNone;
    m_view_of_slot[size_t(s)] = kNone;
    m_last_used[size_t(s)] = 0;
    --m_resident;
}

bool SlotCache::hasFreeOrEvictable(uint64_t frame) const {
    for (uint32_t s = 0; s < m_view_of_slot.size(); ++s)
        if (m_view_of_slot[s] == kNone || m_last_used[s] < frame) return true;
    return false;
}

}  // namespace ibvr::runtime
