// ibvr/formats/asset_reader.h: reading the .olf asset (ibvr_formats, the library the runtime links).
//
// Safe for untrusted input: it never crashes, hangs, reads out of bounds or allocates more than
// the caps in AssetLimits allow; every failure is a Status whose message names the file (as given
// by the caller), the section and the field. Key views are decoded lazily, one zstd frame each, so
// a caller can decode one view without touching the others. No global state; a reader may be used
// from one thread at a time, distinct readers from distinct threads.
#pragma once

#include <ibvr/formats/asset.h>

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace ibvr::formats {

// Section summary for inspect.
struct SectionInfo {
    uint32_t type = 0;
    std::string name;
    bool critical = false;
    uint64_t offset = 0, stored_size = 0, decoded_size = 0;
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
    // `name` is used in messages only. The reader copies `data`.
    Status openMemory(const uint8_t* data, size_t size, const std::string& name,
                      const AssetLimits& limits = {});
    Status openFile(const std::string& path, const AssetLimits& limits = {});

    // Checks every checksum (header, table, every frame), the padding and the recorded file size.
    Status verify() const;

    uint32_t majorVersion() const;
    uint32_t minorVersion() const;
    uint64_t fileSize() const;
    const std::string& metadataJson() const;
    const std::vector<Camera>& cameras() const;
    const ProxyMesh& proxy() const;
    const Visibility& visibility() const;
    const std::vector<BspNode>& bsp() const;
    std::vector<SectionInfo> sections() const;
    uint32_t keyViewCount() const;
    bool hasRaySlices() const;

    // Decodes key view `index` (its own zstd frame, checksum verified).
    Status decodeKeyView(uint32_t index, KeyViewImage* out) const;
    Status decodeRaySlices(uint32_t index, RaySliceView* out) const;
    // Decodes everything into an AssetData (for tools and round-trip tests).
    Status decodeAll(AssetData* out) const;

private:
    struct Impl;
    const Impl& impl() const;  // a moved-from reader behaves as one that opened nothing
    std::unique_ptr<Impl> m_impl;
};

} // namespace ibvr::formats
