// runtime/src/asset_impl.h: the ibvr_asset object behind the C handle.
#pragma once

#include "host.h"

#include <ibvr/formats/asset_reader.h>
#include <ibvr/ibvr.h>

#include <mutex>
#include <string>

struct ibvr_asset {
    explicit ibvr_asset(const ibvr::runtime::Host& h)
        : host(h), allocator(h.formatsAllocator()), name(ibvr::formats::AllocatorRef<char>(&allocator)) {}

    ibvr::runtime::Host host;
    // The host's allocator as the reader and decoded key views take it (formats/allocator.h).
    ibvr::formats::Allocator allocator;
    ibvr::formats::String name;  // file name as given, on the host's allocator
    std::string label() const { return std::string(name.data(), name.size()); }  // for messages
    ibvr::formats::AssetReader reader;
    mutable std::mutex decode_mutex;  // the reader decodes from one thread at a time
    float bounds_min[3] = {0, 0, 0}, bounds_max[3] = {0, 0, 0};
    uint32_t max_view_width = 0, max_view_height = 0;
    // The key views carry depth planes (SPEC §6.6), decided at open from the first key view that
    // decodes with a non-empty crop (the baker writes them for all views or none): the renderer
    // then keeps an R16F depth slot beside each RGBA8 slot, for depth-corrected lookups.
    bool depth_planes = false;

    // Slot size of the texture array: the largest view plus a transparent border texel each side.
    uint32_t slotWidth() const { return max_view_width + 2; }
    uint32_t slotHeight() const { return max_view_height + 2; }
    uint64_t colorSlotBytes() const { return uint64_t(slotWidth()) * slotHeight() * 4; }
    uint64_t depthSlotBytes() const { return depth_planes ? uint64_t(slotWidth()) * slotHeight() * 2 : 0; }
    // GPU memory of one slot: RGBA8 colour plus, with depth planes, R16F depth.
    uint64_t slotBytes() const { return colorSlotBytes() + depthSlotBytes(); }

    // Thread-safe decode of one key view.
    ibvr::formats::Status decodeKeyView(uint32_t index, ibvr::formats::KeyViewImage* out) const {
        std::lock_guard<std::mutex> lock(decode_mutex);
        return reader.decodeKeyView(index, out);
    }
};
