// ibvr/formats/testing/fuzz_entry.h: the bodies of the formats fuzz targets, shared by the libFuzzer
// binaries (fuzz/fuzz_*.cpp) and the corpus-replay test (tests/formats/test_corpus_replay.cpp), so
// the seed corpus keeps guarding the same code without clang. Each entry accepts any bytes; it
// must return normally for every input, and aborts (a finding) only when a property that must hold
// for every accepted input is violated (e.g. a decoded asset that does not re-encode and re-read).
#pragma once

#include <ibvr/formats/asset.h>
#include <ibvr/formats/asset_metadata.h>
#include <ibvr/formats/asset_reader.h>
#include <ibvr/formats/asset_writer.h>
#include <ibvr/formats/depth_png.h>
#include <ibvr/formats/editable.h>
#include <ibvr/formats/file_read.h>
#include <ibvr/formats/olf_layout.h>
#include <ibvr/formats/progress_record.h>
#include <ibvr/formats/rayslices.h>

#include <zstd.h>

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

namespace ibvr::formats::fuzz {

[[noreturn]] inline void propertyFailed(const char* what, const std::string& detail) {
    std::fprintf(stderr, "fuzz property violated: %s: %s\n", what, detail.c_str());
    std::abort();
}

// Limits small enough that no input can make a fuzz run allocate more than ~100 MB.
inline AssetLimits fuzzAssetLimits() {
    AssetLimits l;
    l.max_file_bytes = 1u << 24;
    l.max_views = 256;
    l.max_view_pixels = 1u << 16;
    l.max_vertices = 1u << 16;
    l.max_triangles = 1u << 16;
    l.max_bsp_nodes = 1u << 16;
    l.max_section_bytes = 1u << 25;
    l.max_sections = 1024;
    l.max_slices_per_view = 16;
    return l;
}

// Open + verify + decode every key view (and read its crop alone: it must agree with the decode)
// and ray slice; an asset that decodes must re-encode, and
// the re-encoded bytes must open, verify and decode to the same content.
inline void fuzzAssetBytes(const uint8_t* data, size_t size) {
    AssetReader reader;
    if (!reader.openMemory(data, size, "fuzz.olf", fuzzAssetLimits()).ok()) return;
    const bool intact = reader.verify().ok();
    for (uint32_t v = 0; v < reader.keyViewCount(); ++v) {
        KeyViewImage k;
        uint32_t crop[4] = {};
        const bool peeked = reader.keyViewCrop(v, crop).ok();  // the first bytes only, unverified
        if (reader.decodeKeyView(v, &k).ok() &&
            (!peeked || crop[0] != k.crop_x || crop[1] != k.crop_y || crop[2] != k.crop_w || crop[3] != k.crop_h))
            propertyFailed("a key view that decodes has the crop its first bytes give", "keyViewCrop differs");
    }
    if (reader.hasRaySlices())
        for (uint32_t v = 0; v < reader.keyViewCount(); ++v) {
            RaySliceView r;
            (void)reader.decodeRaySlices(v, &r);
        }
    AssetData all;
    const bool decoded = reader.decodeAll(&all).ok();
    // verify() checks more than decoding does (unknown optional sections), never less.
    if (intact && !decoded) propertyFailed("a verified asset decodes", "verify ok, decodeAll failed");
    if (!decoded) return;
    std::vector<uint8_t> again;
    Status s = encodeAsset(all, &again, 1);
    if (!s.ok()) propertyFailed("a decoded asset re-encodes", s.message);
    AssetReader second;
    s = second.openMemory(again.data(), again.size(), "reencoded.olf", fuzzAssetLimits());
    if (!s.ok()) propertyFailed("a re-encoded asset opens", s.message);
    if (!(s = second.verify()).ok()) propertyFailed("a re-encoded asset verifies", s.message);
    AssetData back;
    if (!(s = second.decodeAll(&back)).ok()) propertyFailed("a re-encoded asset decodes", s.message);
    if (back.metadata_json != all.metadata_json || back.proxy.indices != all.proxy.indices ||
        back.visibility.bits != all.visibility.bits || back.key_views.size() != all.key_views.size())
        propertyFailed("re-encoding preserves content", "decoded content differs");
    for (size_t v = 0; v < all.key_views.size(); ++v)
        if (back.key_views[v].rgba != all.key_views[v].rgba)
            propertyFailed("re-encoding preserves key views", std::to_string(v));
}

// Recomputes every checksum of a (mutated) file where its table allows, so mutations reach the
// checks behind the checksums instead of stopping at them.
inline std::vector<uint8_t> reseal(const uint8_t* data, size_t size) {
    using namespace layout;
    std::vector<uint8_t> f(data, data + size);
    if (size < kHeaderSize) return f;
    const uint64_t count = loadU32(f.data() + kHdrSectionCount);
    const uint64_t entries = std::min<uint64_t>(count, (size - kHeaderSize) / kEntrySize);
    for (uint64_t i = 0; i < entries; ++i) {
        uint8_t* e = f.data() + kHeaderSize + i * kEntrySize;
        const uint64_t off = loadU64(e + kEntOffset), len = loadU64(e + kEntStoredSize);
        if (off <= size && len <= size - off) storeU64(e + kEntChecksum, checksumXxh64(f.data() + off, size_t(len)));
    }
    storeU64(f.data() + kHdrTableChecksum, checksumXxh64(f.data() + kHeaderSize, size_t(entries * kEntrySize)));
    storeU64(f.data() + kHdrChecksum, checksumXxh64(f.data(), kHdrChecksum));
    return f;
}

// Builds a canonical asset from framed sections — repeated [u32 type][u32 flags | index << 1]
// [u32 length][length bytes] — so the fuzzer mutates decoded payloads directly and reaches every
// section parser with valid checksums and zstd frames.
inline std::vector<uint8_t> assembleFramed(const uint8_t* data, size_t size) {
    using namespace layout;
    struct Raw {
        uint32_t type, flags, index;
        const uint8_t* p;
        size_t n;
    };
    std::vector<Raw> secs;
    ByteReader r(data, size);
    while (r.remaining() >= 12 && secs.size() < 64) {
        Raw s;
        s.type = r.u32();
        const uint32_t fi = r.u32();
        s.flags = fi & 1u;
        s.index = fi >> 1;
        const uint32_t length = r.u32();  // before remaining(): argument order is unspecified
        s.n = std::min<size_t>(length, r.remaining());
        r.take(s.n, &s.p);
        secs.push_back(s);
    }
    std::vector<std::vector<uint8_t>> frames(secs.size());
    for (size_t i = 0; i < secs.size(); ++i) {
        frames[i].resize(ZSTD_compressBound(secs[i].n));
        ZSTD_CCtx* c = ZSTD_createCCtx();
        ZSTD_CCtx_setParameter(c, ZSTD_c_compressionLevel, 1);
        ZSTD_CCtx_setParameter(c, ZSTD_c_checksumFlag, 1);
        const size_t n = ZSTD_compress2(c, frames[i].data(), frames[i].size(), secs[i].p, secs[i].n);
        ZSTD_freeCCtx(c);
        frames[i].resize(ZSTD_isError(n) ? 0 : n);
    }
    uint64_t end = kHeaderSize + secs.size() * kEntrySize;
    std::vector<uint64_t> offsets;
    for (const auto& fr : frames) {
        offsets.push_back(alignUp(end));
        end = offsets.back() + fr.size();
    }
    std::vector<uint8_t> f(size_t(alignUp(end)), 0);
    std::memcpy(f.data(), kIdentifier, sizeof kIdentifier);
    storeU16(f.data() + kHdrMajor, kMajorVersion);
    storeU64(f.data() + kHdrFileSize, f.size());
    storeU32(f.data() + kHdrSectionCount, uint32_t(secs.size()));
    storeU32(f.data() + kHdrEntrySize, uint32_t(kEntrySize));
    for (size_t i = 0; i < secs.size(); ++i) {
        uint8_t* e = f.data() + kHeaderSize + i * kEntrySize;
        storeU32(e + kEntType, secs[i].type);
        storeU32(e + kEntFlags, secs[i].flags);
        storeU64(e + kEntOffset, offsets[i]);
        storeU64(e + kEntStoredSize, frames[i].size());
        storeU64(e + kEntDecodedSize, secs[i].n);
        storeU32(e + kEntIndex, secs[i].index);
        if (!frames[i].empty()) std::memcpy(f.data() + offsets[i], frames[i].data(), frames[i].size());
    }
    return reseal(f.data(), f.size());
}

// The asset target: the bytes as given, the same bytes with their checksums repaired, and the
// bytes read as framed sections.
inline void fuzzAsset(const uint8_t* data, size_t size) {
    fuzzAssetBytes(data, size);
    const std::vector<uint8_t> resealed = reseal(data, size);
    fuzzAssetBytes(resealed.data(), resealed.size());
    const std::vector<uint8_t> framed = assembleFramed(data, size);
    fuzzAssetBytes(framed.data(), framed.size());
}

inline RaySliceLimits fuzzRaySliceLimits() {
    RaySliceLimits l;
    l.max_json_bytes = 1u << 20;
    l.max_views = 1024;
    l.max_slices_per_view = 256;
    l.max_image_pixels = 1u << 20;
    return l;
}

// views.json and camera lists: a set that parses must serialise and parse back to the same set.
inline void fuzzViewsJson(const uint8_t* data, size_t size) {
    const std::string text(reinterpret_cast<const char*>(data), size);
    std::vector<Camera> cams;
    if (camerasFromJson(text, "fuzz.json", &cams).ok()) {
        std::vector<Camera> again;
        Status s = camerasFromJson(camerasToJson(cams), "again.json", &again);
        if (!s.ok()) propertyFailed("camera list round trip", s.message);
        if (again.size() != cams.size()) propertyFailed("camera list round trip", "count differs");
    }
    RaySliceSet set;
    if (!parseRaySliceSetJson(text, "fuzz/views.json", &set, fuzzRaySliceLimits()).ok()) return;
    std::string out;
    Status s = rayslicesToJson(set, &out);
    if (!s.ok()) propertyFailed("a parsed set serialises", s.message);
    RaySliceSet back;
    s = parseRaySliceSetJson(out, "again/views.json", &back, fuzzRaySliceLimits());
    if (!s.ok()) propertyFailed("a serialised set parses", s.message);
    if (back.views.size() != set.views.size()) propertyFailed("set round trip", "view count differs");
    for (size_t i = 0; i < set.views.size(); ++i) {
        if (back.views[i].slices.size() != set.views[i].slices.size()) propertyFailed("set round trip", "slice count");
        for (size_t k = 0; k < set.views[i].slices.size(); ++k)
            if (back.views[i].slices[k].depth != set.views[i].slices[k].depth ||
                back.views[i].slices[k].file != set.views[i].slices[k].file)
                propertyFailed("set round trip", "slice differs");
    }
}

// PNG: any image that decodes must encode at 16 bits and decode to the same size.
inline void fuzzPng(const uint8_t* data, size_t size) {
    ImageRGBA img;
    if (!readPngRGBAMemory(data, size, "fuzz.png", &img, fuzzRaySliceLimits()).ok()) return;
    std::vector<uint8_t> bytes;
    Status s = encodePngRGBA(img, 16, &bytes);
    if (!s.ok()) propertyFailed("a decoded PNG re-encodes", s.message);
    ImageRGBA back;
    s = readPngRGBAMemory(bytes.data(), bytes.size(), "again.png", &back, fuzzRaySliceLimits());
    if (!s.ok()) propertyFailed("a re-encoded PNG decodes", s.message);
    if (back.width != img.width || back.height != img.height) propertyFailed("PNG round trip", "size differs");
}

// Depth PNGs (depth_png.h): the first two bytes pick the expected size (1..16 each, so the seeds'
// small images match); a depth plane that decodes must re-encode to one that decodes to the same
// values.
inline void fuzzDepthPng(const uint8_t* data, size_t size) {
    if (size < 2) return;
    const uint32_t w = 1 + data[0] % 16, h = 1 + data[1] % 16;
    std::vector<float> depth;
    if (!decodeDepthPng(data + 2, size - 2, "fuzz.png", w, h, &depth, fuzzRaySliceLimits()).ok()) return;
    std::vector<uint8_t> again;
    std::vector<float> back;
    if (!encodeDepthPng(w, h, depth, &again).ok() ||
        !decodeDepthPng(again.data(), again.size(), "again.png", w, h, &back).ok() || back != depth)
        propertyFailed("depth png", "a decoded depth plane does not round-trip");
}

// META text (asset_metadata.h, editable.h): the volume box search and the editable outer proxy; an
// editable object that parses must re-encode to one that parses to the same mesh.
inline void fuzzAssetMetadata(const uint8_t* data, size_t size) {
    const std::string text(reinterpret_cast<const char*>(data), size);
    ViewBox box;
    (void)findVolumeBox(text, &box);
    EditableProxy e;
    AssetLimits limits = fuzzAssetLimits();
    if (!parseEditableMetadata(text, "fuzz.olf", &e, limits).ok()) return;
    EditableProxy back;
    const std::string again = "{\"editable\":" + encodeEditableMetadata(e) + "}";
    if (!parseEditableMetadata(again, "again", &back, limits).ok() || back.positions != e.positions ||
        back.triangles != e.triangles || back.face_flags != e.face_flags || back.metadata != e.metadata)
        propertyFailed("editable", "a parsed outer proxy does not round-trip");
}

// Progress records (progress_record.h): a record that parses must re-encode to the same record.
inline void fuzzProgressRecord(const uint8_t* data, size_t size) {
    ProgressRecord r;
    if (!parseProgressRecord(std::string(reinterpret_cast<const char*>(data), size), "fuzz.json", &r).ok()) return;
    ProgressRecord back;
    if (!parseProgressRecord(encodeProgressRecord(r), "again", &back).ok() || back.run != r.run ||
        back.view != r.view || back.files.size() != r.files.size())
        propertyFailed("progress record", "a parsed record does not round-trip");
    for (size_t i = 0; i < r.files.size(); ++i)
        if (back.files[i].file != r.files[i].file || back.files[i].bytes != r.files[i].bytes ||
            back.files[i].xxh64 != r.files[i].xxh64 || !(back.files[i].depth == r.files[i].depth))
            propertyFailed("progress record", "file " + std::to_string(i) + " does not round-trip");
}

}  // namespace ibvr::formats::fuzz
