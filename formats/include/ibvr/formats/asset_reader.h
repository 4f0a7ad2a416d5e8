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

// A source of the asset's bytes that the host reads for the reader: a file fetched over HTTP
// range requests, a cache, a browser's downloads. `read` copies `n` bytes at `offset` into `dst`
// and returns kOk, kPending when those bytes are not loaded yet (the reader's call then fails with
// Status::pending set and nothing changed; the host loads them and calls again), or kError.
// It is called from the thread that calls into the reader, during the call.
struct ByteSource {
    enum class Read { kOk, kPending, kError };
    Read (*read)(void* user, uint64_t offset, size_t n, uint8_t* dst) = nullptr;
    void* user = nullptr;
    uint64_t size = 0;  // the asset's size in bytes
};

// The first 32 bytes of a key view's payload (SPEC §6.6).
struct KeyViewHeader {
    uint32_t width = 0, height = 0;
    uint32_t crop[4] = {0, 0, 0, 0};  // x, y, w, h
    uint32_t flags = 0;               // bit 0: a depth plane follows the rows; bit 2: signed texels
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
    // Reads through `source` as openFile reads the file: the header, the table and the small
    // sections at open (a pending read there fails the open with Status::pending; openPrefix()
    // says which bytes it needs), each key view's frame when it is decoded. `name` is for messages.
    Status openSource(const ByteSource& source, std::string_view name, const AssetLimits& limits = {},
                      const Allocator& allocator = {});
    // The bytes [0, *need) an open reads, from the first `n` bytes of an asset: with fewer than the
    // 64-byte header, 64; with the header, through the section table; with the table, through the
    // small sections and the first 256 bytes of the first key view's frame (what the open's probe
    // of depth planes reads). A streaming host fetches that many, calls again, until *need <= n.
    // Errors name the field (damaged header or table), as an open would.
    static Status openPrefix(const uint8_t* data, size_t n, std::string_view name, uint64_t* need);
    // Where key view `index`'s frame lies in the asset: offset and bytes, the padding to the next
    // multiple of 64 included (what a decode reads).
    Status keyViewRange(uint32_t index, uint64_t* offset, uint64_t* size) const;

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
    // The same from the same bytes: the whole header (size, crop, flags), checked as a decode checks it.
    Status keyViewHeader(uint32_t index, KeyViewHeader* out) const;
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
