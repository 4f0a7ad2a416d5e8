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

}  // namespace ibvr::formats
