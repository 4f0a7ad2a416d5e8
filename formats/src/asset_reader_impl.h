// formats/src/asset_reader_impl.h: the reader's state (AssetReader::Impl), shared by the files of
// the reader: asset_reader.cpp (header, table, frames, opening, verifying) and asset_sections.cpp
// (the payload of each section kind).
#pragma once

#include <ibvr/formats/asset_reader.h>
#include "asset_layout.h"
#include "bytes.h"

#include <zstd.h>

#include <cstdio>
#include <string>

namespace ibvr::formats {

namespace detail {

struct Entry {
    uint32_t type = 0, flags = 0, index = 0;
    uint64_t offset = 0, stored_size = 0, decoded_size = 0, checksum = 0;
};

constexpr uint32_t kZstdMagic = 0xFD2FB528u;
constexpr int64_t kNone = -1;

inline std::string hex64(uint64_t v) {
    char buf[24];
    std::snprintf(buf, sizeof buf, "0x%016llx", static_cast<unsigned long long>(v));
    return buf;
}

// Leaves `k` without an image (no crop, no pixels), its buffers kept for the next decode.
inline void emptyKeyView(KeyViewImage* k) {
    k->width = k->height = k->crop_x = k->crop_y = k->crop_w = k->crop_h = 0;
    k->rgba.clear();
    k->depth.clear();
    k->depth_code.clear();
    k->depth_scale = 1;
    k->depth_near = k->depth_far = 0;
}

}  // namespace detail

struct AssetReader::Impl {
    // Everything below allocates from `allocator` (the Impl itself too: see ImplDeleter).
    explicit Impl(const Allocator& a)
        : allocator(a),
          name(ref<char>()),
          bytes(ref<uint8_t>()),
          entries(ref<detail::Entry>()),
          metadata(ref<char>()),
          cameras(ref<Camera>()),
          bsp(ref<BspNode>()),
          key_view_entry(ref<int64_t>()),
          ray_slice_entry(ref<int64_t>()),
          frame_buf(ref<uint8_t>()),
          payload_buf(ref<uint8_t>()) {
        proxy.positions = Vector<float>(ref<float>());
        proxy.indices = Vector<uint32_t>(ref<uint32_t>());
        visibility.bits = Vector<uint64_t>(ref<uint64_t>());
    }
    ~Impl() {
        if (dctx) ZSTD_freeDCtx(dctx);
        detail::closePieces(fd);
    }
    Impl(const Impl&) = delete;
    Impl& operator=(const Impl&) = delete;

    template <typename T>
    AllocatorRef<T> ref() const {
        return AllocatorRef<T>(&allocator);
    }

    Allocator allocator;
    String name;  // file name as given
    AssetLimits limits;
    // The source: a memory open keeps a copy of the whole asset in `bytes` (fd < 0); a file open
    // keeps the file open (fd) and `bytes` holds only the header and section table, every frame
    // being read when it is decoded (so opening costs the small sections, not the file's size).
    Vector<uint8_t> bytes;
    int fd = -1;
    ByteSource source;       // a host's source (openSource): read like the file, through the callback
    uint64_t file_size = 0;  // the source's size (the file's at open)
    bool open = false;
    uint16_t major = 0, minor = 0;
    Vector<detail::Entry> entries;
    String metadata;
    Vector<Camera> cameras;
    ProxyMesh proxy;
    Visibility visibility;
    Vector<BspNode> bsp;
    Vector<int64_t> key_view_entry;   // entry index per view
    Vector<int64_t> ray_slice_entry;  // entry index per view, kNone when absent
    // Created at the first decode, on the allocator; decodes are serialised (one thread at a time).
    mutable ZSTD_DCtx* dctx = nullptr;
    mutable Vector<uint8_t> frame_buf;    // a file source's frame as read (reused)
    mutable Vector<uint8_t> payload_buf;  // a key view's decoded payload (reused)

    bool whole() const { return fd < 0 && !source.read; }
    // `n` bytes at `offset` of the source into `dst`; `where` names the section for messages.
    Status readAt(uint64_t offset, size_t n, uint8_t* dst, const std::string& where) const;
    // The stored bytes of `e`: in place for a memory source, read into frame_buf for a file.
    Status frameBytes(const detail::Entry& e, const uint8_t** p) const;

    Status err(const std::string& where, const std::string& what) const {
        return Status::error(label() + ": " + where + ": " + what);
    }
    std::string label() const { return std::string(name.data(), name.size()); }  // for messages
    Status notOpen() const { return Status::error(label() + ": no asset open"); }
    Status sectionErr(const detail::Entry& e, const std::string& what) const {
        return err("section '" + detail::sectionLabel(e.type, e.index) + "'", what);
    }
    // Every key view is signed or none is (SPEC §6.6 flags bit 2), as the writer requires; verify()
    // and decodeAll() both hold key view `v` to key view 0's signing.
    Status checkSameSigning(uint32_t v, bool signed_texels, bool first_signed) const {
        if (signed_texels == first_signed) return Status::success();
        return err(
            "section 'key_view[" + std::to_string(v) + "]'",
            std::string("field 'flags': ") + (signed_texels ? "signed" : "unsigned") + " texels, unlike key view 0's");
    }

    Status parseHeaderAndTable();
    Status parseSections();
    Status decodeFrame(const detail::Entry& e, Vector<uint8_t>* out) const;
    Status parseCameras(const Vector<uint8_t>& p);
    Status parseProxy(const Vector<uint8_t>& p);
    Status parseVisibility(const Vector<uint8_t>& p);
    Status parseBsp(const Vector<uint8_t>& p);
    Status decodeKeyView(uint32_t index, KeyViewImage* out, const KeyViewDecode& what) const;
    Status decodeKeyViewInto(uint32_t index, KeyViewImage* out, const KeyViewDecode& what) const;
    Status keyViewHeader(uint32_t index, KeyViewHeader* out) const;
    Status makeDctx(const detail::Entry& e) const;
    Status decodeRaySlices(uint32_t index, RaySliceView* out) const;
};

}  // namespace ibvr::formats
