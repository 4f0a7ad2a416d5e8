// ibvr/formats/asset_reader.h: reading the .olf asset (ibvr_formats, the library the runtime links).
//
// Safe for untrusted input: it never crashes, hangs, reads out of bounds or allocates more than
// the caps in AssetLimits allow; every failure is a Status whose message names the file (as given
// by the caller), the section and the field. Key views are decoded lazily, one zstd frame each, so
// a caller can decode one view without touching the others. No global state; a reader may be used
// from one thread at a time, distinct readers from distinct threads.
//
// Memory: every buffer the reader holds (its copy of a memory source, or a file's header, table and
// last frame read; the parsed sections; scratch for decoding) and its zstd context come from the
// Allocator given at open (allocator.h; default: malloc). A decoded key view goes into the caller's KeyViewImage, with
// that object's allocator.
#pragma once

#include <ibvr/formats/allocator.h>
#include <ibvr/formats/asset.h>

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

namespace ibvr::formats {

// Section summary for inspect.
struct SectionInfo {
    uint32_t type = 0;
    std::string name;
    bool critical = false;
    uint64_t offset = 0, stored_size = 0, decoded_size = 0;
};

// What decodeKeyView fills beyond the colours, the crop and the depth codes.
struct KeyViewDecode {
    bool float_depth = true;  // KeyViewImage::depth (per pixel, world units)
};

class AssetReader {
public:
    AssetReader();
    ~AssetReader();
    AssetReader(AssetReader&&) noexcept;
    AssetReader& operator=(AssetReader&&) noexcept;
    AssetReader(const AssetReader&) = delete;
    AssetReader& operator=(const AssetReader&) = delete;

    // Parses and validates header, section table and the small sections (metadata, cameras, proxy,
    // visibility, BSP); key views and ray slices are validated for bounds but decoded on demand.
    // `name` is used in messages only. `allocator` serves everything the reader allocates until it
    // is destroyed or opens another asset.
    // openMemory copies `data`. openFile keeps the file open (close-on-exec) and reads only the
    // header, the table and the small sections at open, then each key view's frame when it is
    // decoded: memory and open time follow what is read, not the file's size. A file's key-view
    // and ray-slice frames are checked (checksum, content, the padding after them) when they are
    // read, so a file changed after open gives errors, never unverified pixels.
    Status openMemory(const uint8_t* data, size_t size, std::string_view name, const AssetLimits& limits = {},
                      const Allocator& allocator = {});
    Status openFile(std::string_view path, const AssetLimits& limits = {}, const Allocator& allocator = {});

    // Checks every checksum (header, table, every frame), the padding and the recorded file size.
    Status verify() const;

    uint32_t majorVersion() const;
    uint32_t minorVersion() const;
    uint64_t fileSize() const;
    std::string_view metadataJson() const;  // valid while the reader is and until it reopens
    const Vector<Camera>& cameras() const;
    const ProxyMesh& proxy() const;
    const Visibility& visibility() const;
    const Vector<BspNode>& bsp() const;
    std::vector<SectionInfo> sections() const;
    uint32_t keyViewCount() const;
    bool hasRaySlices() const;

    // Decodes key view `index` (its own zstd frame, checksum verified) into `out`, reusing its
    // vectors (they keep their allocator and capacity, so decoding view after view into one image
    // stops allocating). On failure `out` is left empty (no crop, no pixels). `what` may skip the
    // float depths for a consumer that keeps the 8-bit codes (depth_code, depth_near, depth_far).
    Status decodeKeyView(uint32_t index, KeyViewImage* out, const KeyViewDecode& what = {}) const;
    // The crop rectangle of key view `index` (x, y, w, h), from the first bytes of its frame
    // without decoding the rest (about a tenth of a decode's time) and without verifying the
    // frame's checksum: for sizing, not for trusting the pixels. Checked against the camera.
    Status keyViewCrop(uint32_t index, uint32_t crop[4]) const;
    // Sizes what decodeKeyView and keyViewCrop reuse (the zstd context, the buffers of the largest
    // key-view frame as read and as decoded), so that they allocate nothing afterwards: for a caller
    // that decodes on a thread of its own and keeps the allocator's calls on the thread that opened.
    Status reserveKeyViewDecode() const;
    Status decodeRaySlices(uint32_t index, RaySliceView* out) const;
    // Decodes everything into an AssetData (for tools and round-trip tests).
    Status decodeAll(AssetData* out) const;

private:
    struct Impl;
    struct ImplDeleter {
        void operator()(Impl* impl) const;
    };
    const Impl& impl() const;  // a moved-from reader behaves as one that opened nothing
    void reset(const Allocator& allocator);
    // `attach` sets up the source (the bytes of a memory open, the file of a file open) in the new
    // Impl, whose `name` is set; a plain callback, since std::function would allocate.
    using AttachSource = Status (*)(const void* context, Impl* impl);
    Status open(std::string_view name, const AssetLimits& limits, const Allocator& allocator, AttachSource attach,
                const void* context);
    std::unique_ptr<Impl, ImplDeleter> m_impl;
};

}  // namespace ibvr::formats
