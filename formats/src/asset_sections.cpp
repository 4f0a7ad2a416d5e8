// formats/src/asset_sections.cpp: the payloads of the reader's sections (formats/SPEC.md §6):
// cameras, proxy, visibility and BSP at open, key views and ray slices on demand. Every count is
// checked against the limits and the bytes present before anything is allocated.
#include "asset_reader_impl.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>

namespace ibvr::formats {

using namespace detail;

Status AssetReader::Impl::parseCameras(const Vector<uint8_t>& p) {
    const Entry e{kTypeCameras};
    ByteReader r(p.data(), p.size());
    const uint32_t count = r.u32();
    const uint32_t record = r.u32();
    if (!r.ok()) return sectionErr(e, "field 'count': payload shorter than its 8-byte header");
    if (count > limits.max_views) return sectionErr(e, overLimit("count", count, limits.max_views));
    if (record != kCameraRecordSize)
        return sectionErr(
            e, "field 'record_size': " + std::to_string(record) + " is not " + std::to_string(kCameraRecordSize));
    if (r.remaining() != uint64_t(count) * kCameraRecordSize)
        return sectionErr(e, "field 'count': " + std::to_string(count) + " records need " +
                                 std::to_string(uint64_t(count) * kCameraRecordSize) + " bytes, payload has " +
                                 std::to_string(r.remaining()));
    cameras.resize(count);
    for (uint32_t i = 0; i < count; ++i) {
        Camera& c = cameras[i];
        for (double& v : c.eye) v = r.f64();
        for (double& v : c.at) v = r.f64();
        for (double& v : c.up) v = r.f64();
        c.fov_deg = r.f64();
        c.ortho_height = r.f64();
        c.width = r.u32();
        c.height = r.u32();
        if (std::string m = validateCamera(c, limits, "cameras", i); !m.empty()) return sectionErr(e, m);
    }
    return Status::success();
}

Status AssetReader::Impl::parseProxy(const Vector<uint8_t>& p) {
    const Entry e{kTypeProxy};
    ByteReader r(p.data(), p.size());
    const uint32_t vc = r.u32();
    const uint32_t tc = r.u32();
    if (!r.ok()) return sectionErr(e, "field 'vertex_count': payload shorter than its 8-byte header");
    if (vc > limits.max_vertices) return sectionErr(e, overLimit("vertex_count", vc, limits.max_vertices));
    if (tc > limits.max_triangles) return sectionErr(e, overLimit("triangle_count", tc, limits.max_triangles));
    const uint64_t need = uint64_t(vc) * 12 + uint64_t(tc) * 12;
    if (r.remaining() != need)
        return sectionErr(e, "field 'vertex_count': " + std::to_string(vc) + " vertices and " + std::to_string(tc) +
                                 " triangles need " + std::to_string(need) + " bytes, payload has " +
                                 std::to_string(r.remaining()));
    proxy.positions.resize(size_t(vc) * 3);
    proxy.indices.resize(size_t(tc) * 3);
    for (float& v : proxy.positions) v = r.f32();
    for (uint32_t& i : proxy.indices) i = r.u32();
    if (std::string m = validateProxy(proxy, limits); !m.empty()) return sectionErr(e, m);
    return Status::success();
}

Status AssetReader::Impl::parseVisibility(const Vector<uint8_t>& p) {
    const Entry e{kTypeVisibility};
    ByteReader r(p.data(), p.size());
    const uint32_t vc = r.u32();
    visibility.view_count = r.u32();
    visibility.words_per_vertex = r.u32();
    (void)r.u32();  // reserved
    if (!r.ok()) return sectionErr(e, "field 'vertex_count': payload shorter than its 16-byte header");
    if (vc != proxy.vertexCount())
        return sectionErr(e, "field 'vertex_count': " + std::to_string(vc) + " differs from the proxy's " +
                                 std::to_string(proxy.vertexCount()));
    if (visibility.view_count != cameras.size())
        return sectionErr(e, "field 'view_count': " + std::to_string(visibility.view_count) +
                                 " differs from the camera count " + std::to_string(cameras.size()));
    const uint32_t wpv = uint32_t((uint64_t(cameras.size()) + 63) / 64);
    if (visibility.words_per_vertex != wpv)
        return sectionErr(e, "field 'words_per_vertex': " + std::to_string(visibility.words_per_vertex) +
                                 " is not ceil(view_count/64) = " + std::to_string(wpv));
    const uint64_t need = uint64_t(vc) * wpv * 8;
    if (r.remaining() != need)
        return sectionErr(
            e, "field 'bits': need " + std::to_string(need) + " bytes, payload has " + std::to_string(r.remaining()));
    visibility.bits.resize(size_t(vc) * wpv);
    for (uint64_t& w : visibility.bits) w = r.u64();
    if (std::string m = validateVisibility(visibility, vc, uint32_t(cameras.size())); !m.empty())
        return sectionErr(e, m);
    return Status::success();
}

Status AssetReader::Impl::parseBsp(const Vector<uint8_t>& p) {
    const Entry e{kTypeBsp};
    ByteReader r(p.data(), p.size());
    const uint32_t count = r.u32();
    (void)r.u32();  // reserved
    if (!r.ok()) return sectionErr(e, "field 'node_count': payload shorter than its 8-byte header");
    if (count > limits.max_bsp_nodes) return sectionErr(e, overLimit("node_count", count, limits.max_bsp_nodes));
    if (r.remaining() != uint64_t(count) * kBspNodeSize)
        return sectionErr(e, "field 'node_count': " + std::to_string(count) + " nodes need " +
                                 std::to_string(uint64_t(count) * kBspNodeSize) + " bytes, payload has " +
                                 std::to_string(r.remaining()));
    bsp.resize(count);
    for (BspNode& n : bsp) {
        for (float& v : n.plane) v = r.f32();
        n.front = r.i32();
        n.back = r.i32();
        n.first_triangle = r.u32();
        n.triangle_count = r.u32();
    }
    if (std::string m = validateBsp(bsp, proxy.triangleCount(), limits, &allocator); !m.empty())
        return sectionErr(e, m);
    return Status::success();
}

// The first 32 bytes of the frame only, by streaming decompression into a 32-byte buffer, the
// frame's bytes given to zstd in pieces, a small one first: zstd decodes every block its input
// holds (into its window, even with the output full), so a piece that ends soon after the first
// block keeps it to that block. Writers end the first block after the header (SPEC §6.6), so the
// first 256 bytes hold it; for older frames, whose first block is up to 128 KiB, it starts
// again with the whole frame. No checksum is
// checked (the whole frame's decode does, before any pixel is used). The crop is checked against
// the camera as a decode checks it.
Status AssetReader::Impl::keyViewHeader(uint32_t index, KeyViewHeader* header) const {
    if (!open) return notOpen();
    if (index >= key_view_entry.size())
        return err("section 'key_view'", "index " + std::to_string(index) + " is not below the view count " +
                                             std::to_string(key_view_entry.size()));
    const Entry& e = entries[size_t(key_view_entry[index])];
    if (e.decoded_size < kKeyViewHeaderSize)
        return sectionErr(e, "field 'width': payload shorter than its 32-byte header");
    if (Status s = makeDctx(e); !s.ok()) return s;
    uint8_t head[kKeyViewHeaderSize];
    constexpr size_t kFirstPiece = 256, kPiece = 16 << 10;
    if (!whole()) frame_buf.resize(size_t(e.stored_size < kPiece ? e.stored_size : kPiece));
    ZSTD_outBuffer out = {head, sizeof head, 0};
    // Pass 0 gives zstd the first 256 bytes only; pass 1 (a frame whose first block is longer)
    // starts again with the whole frame (memory) or 16 KiB pieces (file).
    for (int pass = 0; pass < 2 && out.pos < out.size; ++pass) {
        const uint64_t limit = pass == 0 && e.stored_size > kFirstPiece ? kFirstPiece : e.stored_size;
        uint64_t read_to = 0;  // bytes of the frame given to zstd so far
        ZSTD_inBuffer in = {nullptr, 0, 0};
        out.pos = 0;
        ZSTD_DCtx_reset(dctx, ZSTD_reset_session_only);
        // Each call consumes input or fills output; stop when neither moves (a truncated frame).
        for (size_t in_before = size_t(-1), out_before = size_t(-1); out.pos < out.size;) {
            if (in.pos == in.size && read_to < limit) {
                const size_t n = size_t(whole() ? limit : std::min<uint64_t>(limit - read_to, kPiece));
                if (whole()) {
                    in = {bytes.data() + e.offset, n, 0};
                } else {
                    const std::string where = "section '" + sectionLabel(e.type, e.index) + "'";
                    if (Status s = readAt(e.offset + read_to, n, frame_buf.data(), where); !s.ok()) {
                        ZSTD_DCtx_reset(dctx, ZSTD_reset_session_only);
                        return s;
                    }
                    in = {frame_buf.data(), n, 0};
                }
                read_to += n;
                in_before = out_before = size_t(-1);
            }
            if (in.pos == in_before && out.pos == out_before) break;
            in_before = in.pos, out_before = out.pos;
            const size_t r = ZSTD_decompressStream(dctx, &out, &in);
            if (ZSTD_isError(r)) {
                ZSTD_DCtx_reset(dctx, ZSTD_reset_session_only);
                return sectionErr(e, std::string("payload: zstd: ") + ZSTD_getErrorName(r));
            }
            if (r == 0) break;  // the frame ended
        }
    }
    ZSTD_DCtx_reset(dctx, ZSTD_reset_session_only);
    if (out.pos < out.size) return sectionErr(e, "field 'width': payload shorter than its 32-byte header");
    ByteReader r(head, sizeof head);
    KeyViewHeader h;
    h.width = r.u32(), h.height = r.u32();
    uint32_t* crop = h.crop;
    crop[0] = r.u32(), crop[1] = r.u32(), crop[2] = r.u32(), crop[3] = r.u32();
    const uint32_t filter = r.u32();
    h.flags = r.u32();
    const uint32_t width = h.width, height = h.height;
    const Camera& cam = cameras[index];
    if (width != cam.width || height != cam.height)
        return sectionErr(e, "field 'width': " + std::to_string(width) + "x" + std::to_string(height) +
                                 " differs from its camera's " + std::to_string(cam.width) + "x" +
                                 std::to_string(cam.height));
    if (crop[0] > width || crop[2] > width - crop[0] || crop[1] > height || crop[3] > height - crop[1])
        return sectionErr(e, "field 'crop_w': crop " + std::to_string(crop[2]) + "x" + std::to_string(crop[3]) +
                                 " at " + std::to_string(crop[0]) + "," + std::to_string(crop[1]) + " exceeds " +
                                 std::to_string(width) + "x" + std::to_string(height));
    if (filter != kFilterPngRows)
        return sectionErr(e, "field 'filter': " + std::to_string(filter) + " is not a known filter method");
    if ((h.flags & ~(kKeyViewFlagDepth | kKeyViewFlagDepthHalf | kKeyViewFlagSigned)) != 0)
        return sectionErr(e, "field 'flags': " + std::to_string(h.flags) + " has unknown bits");
    *header = h;
    return Status::success();
}

Status AssetReader::Impl::decodeKeyView(uint32_t index, KeyViewImage* out, const KeyViewDecode& what) const {
    const Status s = decodeKeyViewInto(index, out, what);
    if (!s.ok()) emptyKeyView(out);  // no half-decoded image
    return s;
}

// Decodes into `out`'s own vectors, so a caller that decodes view after view into one image
// allocates (and the OS zero-fills) nothing after the first few.
Status AssetReader::Impl::decodeKeyViewInto(uint32_t index, KeyViewImage* out, const KeyViewDecode& what) const {
    if (!open) return notOpen();
    if (index >= key_view_entry.size())
        return err("section 'key_view'", "index " + std::to_string(index) + " is not below the view count " +
                                             std::to_string(key_view_entry.size()));
    const Entry& e = entries[size_t(key_view_entry[index])];
    Vector<uint8_t>& p = payload_buf;
    if (Status s = decodeFrame(e, &p); !s.ok()) return s;
    ByteReader r(p.data(), p.size());
    KeyViewImage& k = *out;
    k.depth_scale = 1;
    k.depth_near = k.depth_far = 0;
    k.width = r.u32();
    k.height = r.u32();
    k.crop_x = r.u32();
    k.crop_y = r.u32();
    k.crop_w = r.u32();
    k.crop_h = r.u32();
    const uint32_t filter = r.u32();
    const uint32_t flags = r.u32();
    if (!r.ok()) return sectionErr(e, "field 'width': payload shorter than its 32-byte header");
    if (filter != kFilterPngRows)
        return sectionErr(e, "field 'filter': " + std::to_string(filter) + " is not a known filter method");
    if ((flags & ~(kKeyViewFlagDepth | kKeyViewFlagDepthHalf | kKeyViewFlagSigned)) != 0)
        return sectionErr(e, "field 'flags': " + std::to_string(flags) + " has unknown bits");
    if ((flags & (kKeyViewFlagDepth | kKeyViewFlagDepthHalf)) == kKeyViewFlagDepthHalf)
        return sectionErr(e, "field 'flags': bit 1 (half-resolution depth) without bit 0 (depth plane)");
    const bool depth = (flags & kKeyViewFlagDepth) != 0;
    const bool half = (flags & kKeyViewFlagDepthHalf) != 0;
    k.signed_texels = (flags & kKeyViewFlagSigned) != 0;
    const Camera& cam = cameras[index];
    if (k.width != cam.width || k.height != cam.height)
        return sectionErr(e, "field 'width': " + std::to_string(k.width) + "x" + std::to_string(k.height) +
                                 " differs from its camera's " + std::to_string(cam.width) + "x" +
                                 std::to_string(cam.height));
    if (k.crop_x > k.width || k.crop_w > k.width - k.crop_x)
        return sectionErr(e, "field 'crop_w': crop [" + std::to_string(k.crop_x) + ", +" + std::to_string(k.crop_w) +
                                 ") exceeds width " + std::to_string(k.width));
    if (k.crop_y > k.height || k.crop_h > k.height - k.crop_y)
        return sectionErr(e, "field 'crop_h': crop [" + std::to_string(k.crop_y) + ", +" + std::to_string(k.crop_h) +
                                 ") exceeds height " + std::to_string(k.height));
    const uint64_t n = uint64_t(k.crop_w) * k.crop_h;
    const uint32_t dw = half ? (k.crop_w + 1) / 2 : k.crop_w, dh = half ? (k.crop_h + 1) / 2 : k.crop_h;
    const uint64_t need = filteredSize(k.crop_w, k.crop_h) + (depth ? 8 + uint64_t(dw) * dh : 0);
    if (r.remaining() != need)
        return sectionErr(e, "field 'decoded_size': crop " + std::to_string(k.crop_w) + "x" + std::to_string(k.crop_h) +
                                 (depth ? " with depth" : "") + " needs " + std::to_string(kKeyViewHeaderSize + need) +
                                 " bytes, payload has " + std::to_string(p.size()));
    k.rgba.resize(size_t(k.crop_w) * k.crop_h * 4);
    uint32_t bad_row = 0;
    if (!unfilterRows(p.data() + kKeyViewHeaderSize, k.crop_w, k.crop_h, k.rgba.data(), &bad_row))
        return sectionErr(e, "field 'row_filter': row " + std::to_string(bad_row) + " has an unknown filter type");
    k.depth.clear();
    k.depth_code.clear();
    if (depth) {
        ByteReader dr(p.data() + kKeyViewHeaderSize + filteredSize(k.crop_w, k.crop_h), 8);
        const float near = dr.f32(), far = dr.f32();
        if (!std::isfinite(near) || !std::isfinite(far) || far < near)
            return sectionErr(e, "field 'depth_range': [" + std::to_string(near) + ", " + std::to_string(far) +
                                     "] is not a finite range");
        const uint8_t* codes = p.data() + kKeyViewHeaderSize + filteredSize(k.crop_w, k.crop_h) + 8;
        const double step = (double(far) - double(near)) / 254.0;
        k.depth_near = near, k.depth_far = far;
        // Codes are stored as differences along each row (of pixels, or of 2x2 blocks).
        auto undelta = [&](uint8_t* dst) {
            for (uint32_t y = 0; y < dh; ++y) {
                uint8_t prev = 0;
                const uint8_t* src = codes + size_t(y) * dw;
                uint8_t* row = dst + size_t(y) * dw;
                for (uint32_t x = 0; x < dw; ++x) row[x] = prev = uint8_t(prev + src[x]);
            }
        };
        k.depth_code.resize(size_t(n));
        if (!half) {
            undelta(k.depth_code.data());
        } else {  // every pixel of a block with alpha > 0 takes the block's code
            const bool sgn = k.signed_texels;
            k.depth_scale = 2;
            Vector<uint8_t> stored(size_t(dw) * dh, 0, ref<uint8_t>());
            undelta(stored.data());
            for (uint32_t y = 0; y < k.crop_h; ++y)
                for (uint32_t x = 0; x < k.crop_w; ++x) {
                    const size_t i = size_t(y) * k.crop_w + x;
                    const uint8_t a = k.rgba[i * 4 + 3];
                    const bool content = sgn ? int8_t(a) > 0 : a != 0;
                    k.depth_code[i] = content ? stored[size_t(y / 2) * dw + x / 2] : 0;
                }
        }
        if (what.float_depth) {
            float value[256];
            value[0] = 0.0f;
            for (int q = 1; q < 256; ++q) value[q] = float(double(near) + double(q - 1) * step);
            k.depth.resize(size_t(n));
            for (size_t i = 0; i < size_t(n); ++i) k.depth[i] = value[k.depth_code[i]];
        }
    }
    return Status::success();
}

Status AssetReader::Impl::decodeRaySlices(uint32_t index, RaySliceView* out) const {
    if (!open) return notOpen();
    if (index >= ray_slice_entry.size() || ray_slice_entry[index] == kNone)
        return err("section 'ray_slices'", "the asset holds no ray slices for view " + std::to_string(index));
    const Entry& e = entries[size_t(ray_slice_entry[index])];
    Vector<uint8_t> p(ref<uint8_t>());
    if (Status s = decodeFrame(e, &p); !s.ok()) return s;
    ByteReader r(p.data(), p.size());
    const uint32_t w = r.u32(), h = r.u32(), count = r.u32(), word = r.u32();
    const uint32_t filter = word & 0xffffu, flags = word >> 16;
    if (!r.ok()) return sectionErr(e, "field 'width': payload shorter than its 16-byte header");
    const Camera& cam = cameras[index];
    if (w != cam.width || h != cam.height)
        return sectionErr(e, "field 'width': " + std::to_string(w) + "x" + std::to_string(h) +
                                 " differs from its camera's " + std::to_string(cam.width) + "x" +
                                 std::to_string(cam.height));
    if (filter != kFilterPngRows)
        return sectionErr(e, "field 'filter': " + std::to_string(filter) + " is not a known filter method");
    if ((flags & ~kRaySlicesFlagFronts) != 0)
        return sectionErr(e, "field 'flags': " + std::to_string(flags) + " has unknown bits");
    const uint32_t images = (flags & kRaySlicesFlagFronts) ? 2 : 1;
    if (count > limits.max_slices_per_view)
        return sectionErr(e, overLimit("slice_count", count, limits.max_slices_per_view));
    const uint64_t per_slice = filteredSize(w, h);
    if (r.remaining() != uint64_t(count) * (4 + images * per_slice))
        return sectionErr(e, "field 'slice_count': " + std::to_string(count) + " slices need " +
                                 std::to_string(kRaySlicesHeaderSize + uint64_t(count) * (4 + images * per_slice)) +
                                 " bytes, payload has " + std::to_string(p.size()));
    RaySliceView v;
    v.depths.resize(count);
    for (float& d : v.depths) d = r.f32();
    v.rgba.resize(count);
    if (images == 2) v.front_rgba.resize(count);
    const uint8_t* src = p.data() + r.position();
    for (uint32_t k = 0; k < images * count; ++k) {
        std::vector<uint8_t>& img = k < count ? v.rgba[k] : v.front_rgba[k - count];
        img.resize(size_t(w) * h * 4);
        uint32_t bad_row = 0;
        if (!unfilterRows(src + k * per_slice, w, h, img.data(), &bad_row))
            return sectionErr(e, "field 'row_filter': " + std::string(k < count ? "slice " : "front slice ") +
                                     std::to_string(k < count ? k : k - count) + " row " + std::to_string(bad_row) +
                                     " has an unknown filter type");
    }
    if (std::string m = validateRaySliceView(v, cam, limits); !m.empty()) return sectionErr(e, m);
    *out = std::move(v);
    return Status::success();
}

}  // namespace ibvr::formats
