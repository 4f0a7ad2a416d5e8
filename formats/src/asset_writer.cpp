// formats/src/asset_writer.cpp: serialises an AssetData to .olf 1.0 bytes (formats/SPEC.md) and
// writes them atomically. The bytes depend only on the AssetData, the zstd level and the zstd
// library version: sections in a fixed order, canonical offsets, zero padding, single-threaded zstd
// per frame (frames are compressed in parallel, but each frame's bytes do not depend on that).
#include <ibvr/formats/asset_writer.h>
#include <ibvr/formats/file_write.h>
#include "asset_layout.h"
#include "bytes.h"

#include <zstd.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstring>
#include <exception>
#include <mutex>
#include <span>
#include <thread>

namespace ibvr::formats {
namespace {

using namespace detail;

struct PendingSection {
    uint32_t type = 0;
    uint32_t index = 0;
    uint32_t flags = 0;
    std::vector<uint8_t> raw;     // decoded payload
    std::vector<uint8_t> stored;  // zstd frame
};

std::vector<uint8_t> encodeCameras(const std::vector<Camera>& cameras) {
    std::vector<uint8_t> out;
    out.reserve(kCamerasHeaderSize + cameras.size() * kCameraRecordSize);
    ByteWriter w(&out);
    w.u32(uint32_t(cameras.size()));
    w.u32(uint32_t(kCameraRecordSize));
    for (const Camera& c : cameras) {
        for (double v : c.eye) w.f64(v);
        for (double v : c.at) w.f64(v);
        for (double v : c.up) w.f64(v);
        w.f64(c.fov_deg);
        w.f64(c.ortho_height);
        w.u32(c.width);
        w.u32(c.height);
    }
    return out;
}

std::vector<uint8_t> encodeProxy(const ProxyMesh& p) {
    std::vector<uint8_t> out;
    out.reserve(kProxyHeaderSize + p.positions.size() * 4 + p.indices.size() * 4);
    ByteWriter w(&out);
    w.u32(p.vertexCount());
    w.u32(p.triangleCount());
    for (float v : p.positions) w.f32(v);
    for (uint32_t i : p.indices) w.u32(i);
    return out;
}

std::vector<uint8_t> encodeBsp(const std::vector<BspNode>& nodes) {
    std::vector<uint8_t> out;
    out.reserve(kBspHeaderSize + nodes.size() * kBspNodeSize);
    ByteWriter w(&out);
    w.u32(uint32_t(nodes.size()));
    w.u32(0);
    for (const BspNode& n : nodes) {
        for (float v : n.plane) w.f32(v);
        w.i32(n.front);
        w.i32(n.back);
        w.u32(n.first_triangle);
        w.u32(n.triangle_count);
    }
    return out;
}

// With depth_scale 2, the depth plane as stored (SPEC §6.6): per 2x2 block the depth of its most
// opaque pixel that has one (the first in row order on a tie; 0: none), (w + 1) / 2 x (h + 1) / 2.
std::vector<float> blockDepth(const KeyViewImage& k, uint32_t* w, uint32_t* h) {
    *w = (k.crop_w + 1) / 2;
    *h = (k.crop_h + 1) / 2;
    std::vector<float> out(size_t(*w) * *h, 0.0f);
    for (uint32_t by = 0; by < *h; ++by)
        for (uint32_t bx = 0; bx < *w; ++bx) {
            int best = -128;  // below every alpha, signed or not
            for (uint32_t y = 2 * by; y < std::min(2 * by + 2, k.crop_h); ++y)
                for (uint32_t x = 2 * bx; x < std::min(2 * bx + 2, k.crop_w); ++x) {
                    const size_t i = size_t(y) * k.crop_w + x;
                    const int a = k.signed_texels ? int(int8_t(k.rgba[i * 4 + 3])) : int(k.rgba[i * 4 + 3]);
                    if (k.depth[i] > 0.0f && a > best) {
                        best = a;
                        out[size_t(by) * *w + bx] = k.depth[i];
                    }
                }
        }
    return out;
}

}  // namespace

void quantiseColour(uint8_t* rgba, size_t pixels, uint32_t step, bool signed_texels) {
    if (step < 2) return;
    if (signed_texels) {
        const int q = int(step);
        for (size_t i = 0; i < pixels * 4; ++i) {
            const int v = int(int8_t(rgba[i]));
            const int r = (v >= 0 ? (v + q / 2) / q : -((-v + q / 2) / q)) * q;
            rgba[i] = uint8_t(int8_t(std::clamp(r, -127, 127)));
        }
        return;
    }
    const auto round = [step](int v) { return std::min(255, int((uint32_t(v) + step / 2) / step * step)); };
    for (size_t i = 0; i < pixels; ++i) {
        uint8_t* p = rgba + i * 4;
        const int a = round(p[3]);
        for (int c = 0; c < 3; ++c) p[c] = uint8_t(std::min(a, round(p[c])));
        p[3] = uint8_t(a);
    }
}

namespace {

std::vector<uint8_t> encodeKeyView(const KeyViewImage& k) {
    std::vector<uint8_t> out;
    const bool depth = !k.depth.empty();
    uint32_t dw = k.crop_w, dh = k.crop_h;
    const bool half = depth && k.depth_scale == 2;
    const std::vector<float> blocks = half ? blockDepth(k, &dw, &dh) : std::vector<float>();
    const std::span<const float> stored = half ? std::span<const float>(blocks) : std::span<const float>(k.depth);
    const size_t n = depth ? size_t(dw) * dh : 0;
    out.reserve(kKeyViewHeaderSize + filteredSize(k.crop_w, k.crop_h) + (depth ? 8 + n : 0));
    ByteWriter w(&out);
    const uint32_t flags = (depth ? kKeyViewFlagDepth : 0u) | (half ? kKeyViewFlagDepthHalf : 0u) |
                           (k.signed_texels ? kKeyViewFlagSigned : 0u);
    for (uint32_t v : {k.width, k.height, k.crop_x, k.crop_y, k.crop_w, k.crop_h, kFilterPngRows, flags}) w.u32(v);
    if (k.colour_step > 1) {
        std::vector<uint8_t> q(k.rgba.begin(), k.rgba.end());
        quantiseColour(q.data(), q.size() / 4, k.colour_step, k.signed_texels);
        filterRows(q.data(), k.crop_w, k.crop_h, &out, RowFilterChoice::None);
    } else {
        filterRows(k.rgba.data(), k.crop_w, k.crop_h, &out, RowFilterChoice::None);
    }
    if (!depth) return out;
    // The depth plane (§6.6): 8-bit codes over [near, far] (0: none), each row delta coded. Eight
    // bits are plenty: a depth error dz moves a lookup by dz tan(angle to the key view), a few
    // hundredths of dz at key-view spacings of a few degrees.
    float near = 0, far = 0;
    keyViewDepthRange(stored.data(), stored.size(), &near, &far);
    w.f32(near);
    w.f32(far);
    std::vector<uint8_t> q(n);
    const double scale = far > near ? 254.0 / (double(far) - double(near)) : 0.0;
    for (size_t i = 0; i < n; ++i) {
        const float z = stored[i];
        q[i] = z > 0.0f && std::isfinite(z) ? uint8_t(1 + std::lround((double(z) - near) * scale)) : 0;
    }
    const size_t base = out.size();
    out.resize(base + n);
    for (uint32_t y = 0; y < dh; ++y)
        for (uint32_t x = 0; x < dw; ++x) {
            const size_t i = size_t(y) * dw + x;
            out[base + i] = uint8_t(q[i] - (x > 0 ? q[i - 1] : 0));
        }
    return out;
}

std::vector<uint8_t> encodeRaySlices(const RaySliceView& r, const Camera& camera) {
    std::vector<uint8_t> out;
    out.reserve(kRaySlicesHeaderSize +
                r.depths.size() * (4 + (r.front_rgba.empty() ? 1 : 2) * filteredSize(camera.width, camera.height)));
    ByteWriter w(&out);
    w.u32(camera.width);
    w.u32(camera.height);
    w.u32(uint32_t(r.depths.size()));
    w.u32(kFilterPngRows | (r.front_rgba.empty() ? 0u : kRaySlicesFlagFronts << 16));
    for (float d : r.depths) w.f32(d);
    for (const auto& img : r.rgba) filterRows(img.data(), camera.width, camera.height, &out);
    for (const auto& img : r.front_rgba) filterRows(img.data(), camera.width, camera.height, &out);
    return out;
}

Status validateAsset(const AssetData& a) {
    const AssetLimits limits;  // refuse to write what a default reader refuses to read
    auto fail = [](const char* section, const std::string& what) {
        return Status::error(std::string("encodeAsset: section '") + section + "': " + what);
    };
    if (a.cameras.size() > limits.max_views)
        return fail("cameras", overLimit("count", a.cameras.size(), limits.max_views));
    for (size_t i = 0; i < a.cameras.size(); ++i) {
        std::string e = validateCamera(a.cameras[i], limits, "cameras[" + std::to_string(i) + "]");
        if (!e.empty()) return fail("cameras", e);
    }
    if (std::string e = validateProxy(a.proxy, limits); !e.empty()) return fail("proxy", e);
    if (std::string e = validateVisibility(a.visibility, a.proxy.vertexCount(), uint32_t(a.cameras.size())); !e.empty())
        return fail("visibility", e);
    if (std::string e = validateBsp(a.bsp, a.proxy.triangleCount(), limits); !e.empty()) return fail("bsp", e);
    if (a.key_views.size() != a.cameras.size())
        return fail("key_view", std::to_string(a.key_views.size()) + " key views for " +
                                    std::to_string(a.cameras.size()) + " cameras");
    for (size_t i = 0; i < a.key_views.size(); ++i)
        if (std::string e = validateKeyView(a.key_views[i], a.cameras[i]); !e.empty())
            return fail(("key_view[" + std::to_string(i) + "]").c_str(), e);
    for (size_t i = 1; i < a.key_views.size(); ++i)
        if (a.key_views[i].signed_texels != a.key_views[0].signed_texels)
            return fail(("key_view[" + std::to_string(i) + "]").c_str(),
                        std::string("texels are ") + (a.key_views[i].signed_texels ? "signed" : "unsigned") +
                            ", unlike key view 0's (every key view of an asset is signed or none is)");
    if (!a.ray_slices.empty() && a.ray_slices.size() != a.cameras.size())
        return fail("ray_slices", std::to_string(a.ray_slices.size()) + " ray-slice views for " +
                                      std::to_string(a.cameras.size()) + " cameras (need none or one each)");
    for (size_t i = 0; i < a.ray_slices.size(); ++i)
        if (std::string e = validateRaySliceView(a.ray_slices[i], a.cameras[i], limits); !e.empty())
            return fail(("ray_slices[" + std::to_string(i) + "]").c_str(), e);
    if (a.metadata_json.find('\0') != std::string::npos) return fail("metadata", "field 'text': contains a NUL byte");
    return Status::success();
}

// Makes one context with the file's frame parameters (checksum, content size, level).
ZSTD_CCtx* makeContext(int level) {
    ZSTD_CCtx* cctx = ZSTD_createCCtx();
    if (!cctx) return nullptr;
    ZSTD_CCtx_setParameter(cctx, ZSTD_c_compressionLevel, level);
    ZSTD_CCtx_setParameter(cctx, ZSTD_c_checksumFlag, 1);
    ZSTD_CCtx_setParameter(cctx, ZSTD_c_contentSizeFlag, 1);
    return cctx;
}

// One frame; its bytes depend only on the payload, its type and the level. A key view's frame
// ends its first block after the 32-byte header (formats/SPEC.md §6.6), so that a reader that
// wants only the crop (to size a texture before decoding) decodes 32 bytes, not a whole block.
std::string compressFrame(ZSTD_CCtx* cctx, const PendingSection& s, std::vector<uint8_t>* frame) {
    const size_t n = s.raw.size();
    const size_t head = s.type == kTypeKeyView && n > kKeyViewHeaderSize ? kKeyViewHeaderSize : 0;
    frame->resize(ZSTD_compressBound(n) + (head ? 64 : 0));  // the extra block's header and slack
    auto fail = [&](size_t r) {
        return "section '" + sectionLabel(s.type, s.index) + "': zstd: " + ZSTD_getErrorName(r);
    };
    if (!head) {
        const size_t r = ZSTD_compress2(cctx, frame->data(), frame->size(), s.raw.data(), n);
        if (ZSTD_isError(r)) return fail(r);
        frame->resize(r);
        return std::string();
    }
    ZSTD_CCtx_reset(cctx, ZSTD_reset_session_only);
    if (const size_t r = ZSTD_CCtx_setPledgedSrcSize(cctx, n); ZSTD_isError(r)) return fail(r);
    ZSTD_outBuffer out = {frame->data(), frame->size(), 0};
    ZSTD_inBuffer in = {s.raw.data(), head, 0};
    for (ZSTD_EndDirective mode : {ZSTD_e_flush, ZSTD_e_end}) {
        if (mode == ZSTD_e_end) in = {s.raw.data(), n, head};
        for (size_t left = 1; left != 0;) {
            left = ZSTD_compressStream2(cctx, &out, &in, mode);
            if (ZSTD_isError(left)) return fail(left);
            if (left != 0 && out.pos == out.size)
                return "section '" + sectionLabel(s.type, s.index) + "': zstd: output bound exceeded";
        }
    }
    frame->resize(out.pos);
    return std::string();
}

Status checkLevel(int level, const char* who) {
    if (level < 1 || level > ZSTD_maxCLevel())
        return Status::error(std::string(who) + ": zstd level " + std::to_string(level) + " is not in [1, " +
                             std::to_string(ZSTD_maxCLevel()) + "]");
    return Status::success();
}

// Compresses every section, several at a time. zstd's output for one frame does not depend on
// which thread makes it, so the bytes are the same for any thread count.
Status compressAll(std::vector<PendingSection>* sections, int level) {
    const size_t n = sections->size();
    unsigned threads = std::max(1u, std::min(std::thread::hardware_concurrency(), 8u));
    threads = unsigned(std::min<size_t>(threads, n));
    std::atomic<size_t> next{0};
    std::mutex error_mutex;
    std::string error;
    auto work = [&]() {
        ZSTD_CCtx* cctx = makeContext(level);
        if (!cctx) {
            std::lock_guard<std::mutex> lock(error_mutex);
            error = "encodeAsset: cannot create a zstd context";
            return;
        }
        try {
            for (size_t i = next++; i < n; i = next++) {
                PendingSection& s = (*sections)[i];
                if (std::string e = compressFrame(cctx, s, &s.stored); !e.empty()) {
                    std::lock_guard<std::mutex> lock(error_mutex);
                    error = "encodeAsset: " + e;
                    break;
                }
                s.raw = {};
            }
        } catch (const std::exception& e) {
            std::lock_guard<std::mutex> lock(error_mutex);
            error = std::string("encodeAsset: ") + e.what();
        }
        ZSTD_freeCCtx(cctx);
    };
    if (threads <= 1) {
        work();
    } else {
        std::vector<std::thread> pool;
        for (unsigned t = 0; t < threads; ++t) pool.emplace_back(work);
        for (auto& t : pool) t.join();
    }
    return error.empty() ? Status::success() : Status::error(error);
}

// Rank of a section type in the file order (layoutAsset).
int typeRank(uint32_t type) {
    switch (type) {
        case kTypeMetadata: return 0;
        case kTypeCameras: return 1;
        case kTypeProxy: return 2;
        case kTypeVisibility: return 3;
        case kTypeBsp: return 4;
        case kTypeKeyView: return 5;
        case kTypeRaySlices: return 6;
        default: return -1;
    }
}

}  // namespace

std::vector<uint8_t> visibilityPayload(const Visibility& v, uint32_t vertex_count) {
    std::vector<uint8_t> out;
    out.reserve(kVisibilityHeaderSize + v.bits.size() * 8);
    detail::ByteWriter w(&out);
    w.u32(vertex_count);
    w.u32(v.view_count);
    w.u32(v.words_per_vertex);
    w.u32(0);
    for (uint64_t b : v.bits) w.u64(b);
    return out;
}

Status compressAssetSections(const AssetData& asset, int level, std::vector<CompressedSection>* out,
                             const std::function<bool(uint32_t type, uint32_t index)>& want) {
    out->clear();
    if (Status s = checkLevel(level, "encodeAsset"); !s.ok()) return s;
    if (Status s = validateAsset(asset); !s.ok()) return s;

    std::vector<PendingSection> sections;
    auto add = [&](uint32_t type, uint32_t index, uint32_t flags, auto&& encode) {
        if (want && !want(type, index)) return;
        std::vector<uint8_t> raw = encode();
        PendingSection s;
        s.type = type;
        s.index = index;
        s.flags = flags;
        s.raw = std::move(raw);
        sections.push_back(std::move(s));
    };
    add(kTypeMetadata, 0, kFlagCritical,
        [&] { return std::vector<uint8_t>(asset.metadata_json.begin(), asset.metadata_json.end()); });
    add(kTypeCameras, 0, kFlagCritical, [&] { return encodeCameras(asset.cameras); });
    add(kTypeProxy, 0, kFlagCritical, [&] { return encodeProxy(asset.proxy); });
    add(kTypeVisibility, 0, kFlagCritical,
        [&] { return visibilityPayload(asset.visibility, asset.proxy.vertexCount()); });
    add(kTypeBsp, 0, kFlagCritical, [&] { return encodeBsp(asset.bsp); });
    for (size_t i = 0; i < asset.key_views.size(); ++i)
        add(kTypeKeyView, uint32_t(i), kFlagCritical, [&] { return encodeKeyView(asset.key_views[i]); });
    // Ray slices are optional: a reader that does not know them can still show the asset.
    for (size_t i = 0; i < asset.ray_slices.size(); ++i)
        add(kTypeRaySlices, uint32_t(i), 0, [&] { return encodeRaySlices(asset.ray_slices[i], asset.cameras[i]); });

    std::vector<uint64_t> decoded_sizes(sections.size());
    for (size_t i = 0; i < sections.size(); ++i) decoded_sizes[i] = sections[i].raw.size();
    if (Status s = compressAll(&sections, level); !s.ok()) return s;
    out->resize(sections.size());
    for (size_t i = 0; i < sections.size(); ++i) {
        CompressedSection& c = (*out)[i];
        c.type = sections[i].type;
        c.index = sections[i].index;
        c.flags = sections[i].flags;
        c.decoded_size = decoded_sizes[i];
        c.frame = std::move(sections[i].stored);
    }
    return Status::success();
}

Status compressSection(uint32_t type, uint32_t index, uint32_t flags, const std::vector<uint8_t>& payload, int level,
                       CompressedSection* out) {
    if (Status s = checkLevel(level, "compressSection"); !s.ok()) return s;
    ZSTD_CCtx* cctx = makeContext(level);
    if (!cctx) return Status::error("compressSection: cannot create a zstd context");
    PendingSection s;
    s.type = type;
    s.index = index;
    s.raw = payload;
    const std::string e = compressFrame(cctx, s, &out->frame);
    ZSTD_freeCCtx(cctx);
    if (!e.empty()) return Status::error("compressSection: " + e);
    out->type = type;
    out->index = index;
    out->flags = flags;
    out->decoded_size = payload.size();
    return Status::success();
}

Status layoutAsset(const std::vector<CompressedSection>& sections, std::vector<uint8_t>* out) {
    out->clear();
    // File order: each type in its rank, indices counting from 0 within the indexed types.
    int rank = -1;
    uint32_t next_index = 0;
    for (size_t i = 0; i < sections.size(); ++i) {
        const CompressedSection& s = sections[i];
        const int r = typeRank(s.type);
        const std::string where =
            "layoutAsset: section " + std::to_string(i) + " ('" + sectionLabel(s.type, s.index) + "')";
        if (r < 0) return Status::error(where + ": unknown type");
        if (r < rank || (r == rank && r < 5)) return Status::error(where + ": out of file order");
        if (r != rank) next_index = 0;
        if (s.index != (r >= 5 ? next_index : 0u)) return Status::error(where + ": index out of order");
        ++next_index;
        rank = r;
    }
    if (sections.size() > AssetLimits{}.max_sections) return Status::error("layoutAsset: too many sections");
    // Canonical layout: header, table, then each payload at the next multiple of 64.
    const uint64_t table_size = uint64_t(sections.size()) * kEntrySize;
    std::vector<uint64_t> offsets(sections.size());
    uint64_t end = kHeaderSize + table_size;
    for (size_t i = 0; i < sections.size(); ++i) {
        offsets[i] = alignUp(end);
        end = offsets[i] + sections[i].frame.size();
    }
    const uint64_t file_size = alignUp(end);
    out->assign(size_t(file_size), 0);
    uint8_t* base = out->data();

    for (size_t i = 0; i < sections.size(); ++i) {
        const CompressedSection& s = sections[i];
        uint8_t* e = base + kHeaderSize + i * kEntrySize;
        storeU32(e + kEntType, s.type);
        storeU32(e + kEntFlags, s.flags);
        storeU64(e + kEntOffset, offsets[i]);
        storeU64(e + kEntStoredSize, s.frame.size());
        storeU64(e + kEntDecodedSize, s.decoded_size);
        storeU64(e + kEntChecksum, xxh64(s.frame.data(), s.frame.size()));
        storeU32(e + kEntIndex, s.index);
        std::memcpy(base + offsets[i], s.frame.data(), s.frame.size());
    }
    std::memcpy(base + kHdrIdentifier, kIdentifier, sizeof(kIdentifier));
    storeU16(base + kHdrMajor, kMajorVersion);
    storeU16(base + kHdrMinor, kMinorVersion);
    storeU64(base + kHdrFileSize, file_size);
    storeU32(base + kHdrSectionCount, uint32_t(sections.size()));
    storeU32(base + kHdrEntrySize, uint32_t(kEntrySize));
    storeU64(base + kHdrTableChecksum, xxh64(base + kHeaderSize, size_t(table_size)));
    storeU64(base + kHdrChecksum, xxh64(base, kHdrChecksum));
    return Status::success();
}

Status encodeAsset(const AssetData& asset, std::vector<uint8_t>* out, int level) {
    out->clear();
    std::vector<CompressedSection> sections;
    if (Status s = compressAssetSections(asset, level, &sections); !s.ok()) return s;
    return layoutAsset(sections, out);
}

Status writeAsset(const std::string& path, const AssetData& asset, int level) {
    std::vector<uint8_t> bytes;
    if (Status s = encodeAsset(asset, &bytes, level); !s.ok()) return Status::error(path + ": " + s.message);
    return writeFileAtomic(path, bytes.data(), bytes.size());
}

ViewSectionCompressor::ViewSectionCompressor(int level) : m_level(level) {
    if (checkLevel(level, "ViewSectionCompressor").ok()) m_cctx = makeContext(level);
}

ViewSectionCompressor::~ViewSectionCompressor() { ZSTD_freeCCtx(static_cast<ZSTD_CCtx*>(m_cctx)); }

Status ViewSectionCompressor::compress(uint32_t type, uint32_t index, uint32_t flags, std::vector<uint8_t> payload,
                                       CompressedSection* out) {
    if (Status s = checkLevel(m_level, "ViewSectionCompressor"); !s.ok()) return s;
    if (!m_cctx) return Status::error("ViewSectionCompressor: cannot create a zstd context");
    PendingSection s;
    s.type = type;
    s.index = index;
    s.raw = std::move(payload);
    if (const std::string e = compressFrame(static_cast<ZSTD_CCtx*>(m_cctx), s, &out->frame); !e.empty())
        return Status::error("ViewSectionCompressor: " + e);
    out->type = type;
    out->index = index;
    out->flags = flags;
    out->decoded_size = s.raw.size();
    return Status::success();
}

Status ViewSectionCompressor::keyView(const KeyViewImage& view, uint32_t index, CompressedSection* out) {
    return compress(kTypeKeyView, index, kFlagCritical, encodeKeyView(view), out);
}

Status ViewSectionCompressor::raySlices(const RaySliceView& slices, const Camera& camera, uint32_t index,
                                        CompressedSection* out) {
    return compress(kTypeRaySlices, index, 0, encodeRaySlices(slices, camera), out);
}

}  // namespace ibvr::formats
