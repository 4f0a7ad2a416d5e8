// ibvr/formats/asset_writer.h: writing the .olf asset (ibvr_formats_writer). Deterministic bytes for
// the same AssetData and level; the file is written atomically (file_write.h), so a failed or
// interrupted write leaves the previous file or none. The writer refuses what a reader would refuse.
#pragma once

#include <ibvr/formats/asset.h>

#include <cstdint>
#include <string>
#include <vector>

namespace ibvr::formats {

// Writes `asset` to `path` atomically. zstd level `level` (deterministic for a given level).
Status writeAsset(const std::string& path, const AssetData& asset, int level = 19);
// Serialises to bytes (same bytes writeAsset writes).
Status encodeAsset(const AssetData& asset, std::vector<uint8_t>* out, int level = 19);

// ---- The same bytes in two steps (a bake spread over processes) ---------------------------------
// encodeAsset is compressAssetSections then layoutAsset. A sharded bake compresses its own views'
// sections where it renders them and one process lays out the union: the frames are the same bytes
// whichever process made them, so the asset is the same file.

// One section as the file stores it: its table fields and its zstd frame.
struct CompressedSection {
    uint32_t type = 0, index = 0, flags = 0;  // SPEC §4 section table
    uint64_t decoded_size = 0;
    std::vector<uint8_t> frame;
};

// Validates `asset` (as encodeAsset does) and compresses every section, in file order.
Status compressAssetSections(const AssetData& asset, int level, std::vector<CompressedSection>* out);
// Compresses one decoded payload as compressAssetSections does.
Status compressSection(uint32_t type, uint32_t index, uint32_t flags, const std::vector<uint8_t>& payload, int level,
                       CompressedSection* out);
// The file from compressed sections given in file order (metadata, cameras, proxy, visibility, bsp,
// key views by index, ray slices by index): header, table, aligned payloads. It checks the order and
// the types, not the payloads: open the result with AssetReader to check those.
Status layoutAsset(const std::vector<CompressedSection>& sections, std::vector<uint8_t>* out);
// The decoded payload of a visibility section for `vis` over `vertex_count` vertices (SPEC §6.4).
std::vector<uint8_t> visibilityPayload(const Visibility& vis, uint32_t vertex_count);

}  // namespace ibvr::formats
