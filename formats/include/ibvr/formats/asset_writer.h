// ibvr/formats/asset_writer.h: writing the .olf asset (ibvr_formats_writer). Deterministic bytes for
// the same AssetData and level; the file is written atomically (file_write.h), so a failed or
// interrupted write leaves the previous file or none. The writer refuses what a reader would refuse.
#pragma once

#include <ibvr/formats/asset.h>

#include <cstdint>
#include <functional>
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

// Validates `asset` (as encodeAsset does) and compresses every section, in file order; with `want`,
// only the sections it accepts (type, index) are encoded and compressed.
Status compressAssetSections(const AssetData& asset, int level, std::vector<CompressedSection>* out,
                             const std::function<bool(uint32_t type, uint32_t index)>& want = {});
// Compresses one decoded payload as compressAssetSections does.
Status compressSection(uint32_t type, uint32_t index, uint32_t flags, const std::vector<uint8_t>& payload, int level,
                       CompressedSection* out);
// One view's sections as compressAssetSections makes them, one at a time with one reused zstd
// context (a process that renders views compresses each as it is done; validating the asset is the
// caller's). Not thread-safe: one per thread.
class ViewSectionCompressor {
public:
    explicit ViewSectionCompressor(int level);
    ~ViewSectionCompressor();
    ViewSectionCompressor(const ViewSectionCompressor&) = delete;
    ViewSectionCompressor& operator=(const ViewSectionCompressor&) = delete;
    Status keyView(const KeyViewImage& view, uint32_t index, CompressedSection* out);
    Status raySlices(const RaySliceView& slices, const Camera& camera, uint32_t index, CompressedSection* out);

private:
    Status compress(uint32_t type, uint32_t index, uint32_t flags, std::vector<uint8_t> payload,
                    CompressedSection* out);
    void* m_cctx = nullptr;  // ZSTD_CCtx
    int m_level = 0;
};
// The file from compressed sections given in file order (metadata, cameras, proxy, visibility, bsp,
// key views by index, ray slices by index): header, table, aligned payloads. It checks the order and
// the types, not the payloads: open the result with AssetReader to check those.
Status layoutAsset(const std::vector<CompressedSection>& sections, std::vector<uint8_t>* out);
// The decoded payload of a visibility section for `vis` over `vertex_count` vertices (SPEC §6.4).
// What the writer does to a key view's premultiplied RGBA8 pixels with KeyViewImage::colour_step
// = step (>= 2; below, nothing): alpha rounded to the nearest multiple of step (at most 255), then
// each colour channel rounded likewise and clamped to that alpha. With `signed_texels` (s8 bytes,
// KeyViewImage::signed_texels) every channel is rounded to the nearest multiple of step, halves away
// from 0, within [-127, 127], and nothing is clamped to alpha (a fitted view's colour may exceed it).
void quantiseColour(uint8_t* rgba, size_t pixels, uint32_t step, bool signed_texels = false);

std::vector<uint8_t> visibilityPayload(const Visibility& vis, uint32_t vertex_count);

}  // namespace ibvr::formats
