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
    ibvr_asset_source source{};       // ibvr_asset_open_source's, which the reader's ByteSource calls
    mutable std::mutex decode_mutex;  // the reader decodes from one thread at a time
    float bounds_min[3] = {0, 0, 0}, bounds_max[3] = {0, 0, 0};
    uint32_t max_view_width = 0, max_view_height = 0;
    // The key views carry depth planes (SPEC §6.6), decided at open from the first key view that
    // decodes with a non-empty crop (the baker writes them for all views or none): the renderer
    // then keeps an R8 depth slot beside each RGBA8 slot, for depth-corrected lookups.
    bool depth_planes = false;

    // The largest slot of the texture arrays: the largest view plus a transparent border texel
    // each side. The renderer's slots fit the views' crops (Residency), which is often much less.
    uint32_t slotWidth() const { return max_view_width + 2; }
    uint32_t slotHeight() const { return max_view_height + 2; }
    // GPU memory of a slot of w x h texels: RGBA8 colour plus, with depth planes, R8 depth codes.
    uint64_t slotBytesAt(uint32_t w, uint32_t h) const { return uint64_t(w) * h * (depth_planes ? 5 : 4); }
    uint64_t slotBytes() const { return slotBytesAt(slotWidth(), slotHeight()); }

    // Thread-safe decode of one key view.
    ibvr::formats::Status decodeKeyView(uint32_t index, ibvr::formats::KeyViewImage* out,
                                        const ibvr::formats::KeyViewDecode& what = {}) const {
        std::lock_guard<std::mutex> lock(decode_mutex);
        return reader.decodeKeyView(index, out, what);
    }
    // Thread-safe read of one key view's crop (x, y, w, h) from the start of its frame.
    ibvr::formats::Status keyViewHeader(uint32_t index, ibvr::formats::KeyViewHeader* out) const {
        std::lock_guard<std::mutex> lock(decode_mutex);
        return reader.keyViewHeader(index, out);
    }
    ibvr::formats::Status keyViewCrop(uint32_t index, uint32_t crop[4]) const {
        std::lock_guard<std::mutex> lock(decode_mutex);
        return reader.keyViewCrop(index, crop);
    }
};
