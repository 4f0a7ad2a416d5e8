// runtime/src/asset.cpp: the C API of ibvr_asset, versions, result strings and camera helpers.
#include "asset_impl.h"
#include "camera_math.h"
#include "struct_size.h"

#include <ibvr/formats/olf_layout.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <new>

using ibvr::runtime::fillOut;
using ibvr::runtime::Host;
using ibvr::runtime::knownStructSize;
using ibvr::runtime::readCreateInfo;
namespace formats = ibvr::formats;

namespace {

formats::Camera toFormats(const ibvr_camera& c) {
    formats::Camera out;
    formats::copyCamera(c, &out);
    return out;
}

formats::AssetLimits limitsOf(const ibvr_asset_open_info& info) {
    formats::AssetLimits limits;
    if (info.max_file_bytes) limits.max_file_bytes = info.max_file_bytes;
    if (info.max_views) limits.max_views = info.max_views;
    if (info.max_view_pixels) limits.max_view_pixels = info.max_view_pixels;
    if (info.max_triangles) limits.max_triangles = info.max_triangles;
    return limits;
}

// Derived data and the consistency checks the runtime relies on beyond the reader's own.
ibvr_result finishOpen(ibvr_asset* asset, ibvr_error* out_error) {
    const formats::AssetReader& r = asset->reader;
    const auto& cameras = r.cameras();
    if (r.keyViewCount() != cameras.size())
        return asset->host.fail(IBVR_ERROR_INVALID_ASSET,
                                asset->label() + ": key views: count " + std::to_string(r.keyViewCount()) +
                                    " differs from the camera count " + std::to_string(cameras.size()),
                                out_error);
    for (size_t i = 0; i < cameras.size(); ++i) {
        ibvr::runtime::KeyCamera k;
        if (!ibvr::runtime::makeKeyCamera(cameras[i], &k))
            return asset->host.fail(IBVR_ERROR_INVALID_ASSET,
                                    asset->label() + ": cameras: camera " + std::to_string(i) +
                                        ": degenerate (eye == at, up parallel to the view direction, bad fov or size)",
                                    out_error);
        asset->max_view_width = std::max(asset->max_view_width, cameras[i].width);
        asset->max_view_height = std::max(asset->max_view_height, cameras[i].height);
    }
    const auto& proxy = r.proxy();
    const auto& vis = r.visibility();
    if (proxy.vertexCount() > 0 &&
        (vis.view_count != cameras.size() || vis.bits.size() != size_t(proxy.vertexCount()) * vis.words_per_vertex ||
         uint64_t(vis.words_per_vertex) * 64 < vis.view_count))
        return asset->host.fail(IBVR_ERROR_INVALID_ASSET,
                                asset->label() + ": visibility: size does not match the vertex and view counts",
                                out_error);
    const uint32_t nv = proxy.vertexCount();
    for (size_t i = 0; i < proxy.indices.size(); ++i)
        if (proxy.indices[i] >= nv)
            return asset->host.fail(IBVR_ERROR_INVALID_ASSET,
                                    asset->label() + ": proxy: index " + std::to_string(i) + " out of range",
                                    out_error);
    float lo[3] = {0, 0, 0}, hi[3] = {0, 0, 0};
    for (uint32_t v = 0; v < nv; ++v)
        for (int a = 0; a < 3; ++a) {
            const float x = proxy.positions[size_t(v) * 3 + a];
            if (!std::isfinite(x))
                return asset->host.fail(IBVR_ERROR_INVALID_ASSET,
                                        asset->label() + ": proxy: vertex " + std::to_string(v) + " is not finite",
                                        out_error);
            lo[a] = v == 0 ? x : std::min(lo[a], x);
            hi[a] = v == 0 ? x : std::max(hi[a], x);
        }
    const uint64_t tri = proxy.triangleCount();
    for (size_t i = 0; i < r.bsp().size(); ++i) {
        const formats::BspNode& node = r.bsp()[i];
        const int64_t nodes = int64_t(r.bsp().size());
        if (uint64_t(node.first_triangle) > tri || uint64_t(node.triangle_count) > tri - node.first_triangle ||
            node.front >= nodes || node.back >= nodes || node.front < -1 || node.back < -1)
            return asset->host.fail(
                IBVR_ERROR_INVALID_ASSET,
                asset->label() + ": bsp: node " + std::to_string(i) + ": child or triangle range out of bounds",
                out_error);
    }
    std::copy(lo, lo + 3, asset->bounds_min);
    std::copy(hi, hi + 3, asset->bounds_max);
    // Depth planes: the flags of the first key view whose header (the first bytes of its frame,
    // SPEC §6.6) shows something. Views failing here are left to the renderer (which excludes
    // them); the probe gives up after a few such failures, and at the first view a streaming
    // source has not loaded (key view 0's start is in the bytes an open needs).
    constexpr uint32_t kMaxProbeFailures = 4;
    uint32_t failures = 0;
    for (uint32_t i = 0; i < r.keyViewCount() && failures < kMaxProbeFailures; ++i) {
        formats::KeyViewHeader h;
        const formats::Status st = r.keyViewHeader(i, &h);
        if (st.pending) break;
        if (!st.ok()) {
            ++failures;
            continue;
        }
        if (h.crop[2] == 0 || h.crop[3] == 0) continue;
        asset->depth_planes = (h.flags & formats::layout::kKeyViewFlagDepth) != 0;
        break;
    }
    return IBVR_SUCCESS;
}

template <typename OpenFn>
ibvr_result openCommon(const ibvr_asset_open_info* info_in, const char* name, ibvr_asset** out_asset,
                       ibvr_error* out_error, OpenFn&& open) {
    if (out_error) out_error->message[0] = '\0';
    if (!out_asset) {
        Host::setError(out_error, "ibvr_asset_open: out_asset is NULL");
        return IBVR_ERROR_INVALID_ARGUMENT;
    }
    *out_asset = nullptr;
    ibvr_asset_open_info info{};
    if (!readCreateInfo(info_in, "ibvr_asset_open", &info, out_error)) return IBVR_ERROR_INVALID_ARGUMENT;
    const Host host(info.allocator, info.log);
    return createObject(host, name, IBVR_ERROR_INVALID_ASSET, out_error, out_asset, [&](ibvr_asset* asset) {
        asset->name = name;
        const ibvr_result res = open(asset, limitsOf(info));
        return res == IBVR_SUCCESS ? finishOpen(asset, out_error) : res;
    });
}

}  // namespace

extern "C" {

uint32_t ibvr_version(void) { return IBVR_VERSION; }

const char* ibvr_version_string(void) { return IBVR_VERSION_STRING; }

const char* ibvr_result_string(ibvr_result result) {
    switch (result) {
        case IBVR_SUCCESS: return "success";
        case IBVR_ERROR_INVALID_ARGUMENT: return "invalid argument";
        case IBVR_ERROR_OUT_OF_MEMORY: return "out of memory";
        case IBVR_ERROR_IO: return "i/o error";
        case IBVR_ERROR_INVALID_ASSET: return "invalid asset";
        case IBVR_ERROR_GL: return "OpenGL error";
        case IBVR_ERROR_LIMIT: return "limit exceeded";
        case IBVR_ERROR_NOT_LOADED: return "not loaded yet";
    }
    return "unknown result";
}

ibvr_result ibvr_camera_matrices(const ibvr_camera* camera, double near_z, double far_z, float view[16],
                                 float projection[16]) {
    if (!camera || !view || !projection) return IBVR_ERROR_INVALID_ARGUMENT;
    return ibvr::runtime::cameraMatrices(toFormats(*camera), near_z, far_z, view, projection)
               ? IBVR_SUCCESS
               : IBVR_ERROR_INVALID_ARGUMENT;
}

ibvr_result ibvr_asset_open_file(const char* path, const ibvr_asset_open_info* info, ibvr_asset** out_asset,
                                 ibvr_error* out_error) {
    if (!path) {
        if (out_asset) *out_asset = nullptr;
        Host::setError(out_error, "ibvr_asset_open_file: path is NULL");
        return IBVR_ERROR_INVALID_ARGUMENT;
    }
    return openCommon(info, path, out_asset, out_error, [&](ibvr_asset* asset, const formats::AssetLimits& limits) {
        // Tell "cannot read the file" (IBVR_ERROR_IO) apart from "the bytes are bad".
        std::FILE* f = std::fopen(path, "rb");
        if (!f) return asset->host.fail(IBVR_ERROR_IO, std::string(path) + ": " + std::strerror(errno), out_error);
        std::fclose(f);
        formats::Status st = asset->reader.openFile(path, limits, asset->allocator);
        if (!st.ok()) return asset->host.fail(IBVR_ERROR_INVALID_ASSET, st.message, out_error);
        return IBVR_SUCCESS;
    });
}

ibvr_result ibvr_asset_open_memory(const void* data, size_t size, const char* name, const ibvr_asset_open_info* info,
                                   ibvr_asset** out_asset, ibvr_error* out_error) {
    const char* label = name ? name : "<memory>";
    if (!data && size > 0) {
        if (out_asset) *out_asset = nullptr;
        Host::setError(out_error, std::string(label) + ": data is NULL");
        return IBVR_ERROR_INVALID_ARGUMENT;
    }
    return openCommon(info, label, out_asset, out_error, [&](ibvr_asset* asset, const formats::AssetLimits& limits) {
        static const uint8_t kEmpty = 0;
        formats::Status st = asset->reader.openMemory(data ? static_cast<const uint8_t*>(data) : &kEmpty, size, label,
                                                      limits, asset->allocator);
        if (!st.ok()) return asset->host.fail(IBVR_ERROR_INVALID_ASSET, st.message, out_error);
        return IBVR_SUCCESS;
    });
}

ibvr_result ibvr_asset_open_source(const ibvr_asset_source* source, const char* name, const ibvr_asset_open_info* info,
                                   ibvr_asset** out_asset, ibvr_error* out_error) {
    const char* label = name ? name : "<source>";
    if (!source || !source->read || (source->struct_size != 0 && source->struct_size != sizeof(ibvr_asset_source))) {
        if (out_asset) *out_asset = nullptr;
        Host::setError(out_error,
                       std::string(label) + (!source || !source->read ? ": source or its read function is NULL"
                                                                      : ": source: unknown struct_size"));
        return IBVR_ERROR_INVALID_ARGUMENT;
    }
    formats::ByteSource bs;
    bs.user = const_cast<ibvr_asset_source*>(source);  // copied below, into the asset
    bs.size = source->size;
    return openCommon(info, label, out_asset, out_error, [&](ibvr_asset* asset, const formats::AssetLimits& limits) {
        asset->source = *source;
        bs.user = &asset->source;
        bs.read = [](void* user, uint64_t offset, size_t n, uint8_t* dst) {
            const ibvr_asset_source& src = *static_cast<const ibvr_asset_source*>(user);
            switch (src.read(src.user, offset, n, dst)) {
                case IBVR_READ_OK: return formats::ByteSource::Read::kOk;
                case IBVR_READ_PENDING: return formats::ByteSource::Read::kPending;
                default: return formats::ByteSource::Read::kError;
            }
        };
        formats::Status st = asset->reader.openSource(bs, label, limits, asset->allocator);
        if (!st.ok())
            return asset->host.fail(st.pending ? IBVR_ERROR_NOT_LOADED : IBVR_ERROR_INVALID_ASSET, st.message,
                                    out_error);
        return IBVR_SUCCESS;
    });
}

ibvr_result ibvr_asset_open_prefix(const void* data, size_t size, uint64_t* out_needed, ibvr_error* out_error) {
    if (out_error) out_error->message[0] = '\0';
    if (!out_needed || (!data && size > 0)) {
        Host::setError(out_error, "ibvr_asset_open_prefix: out_needed is NULL, or data is NULL with size > 0");
        return IBVR_ERROR_INVALID_ARGUMENT;
    }
    const formats::Status st =
        formats::AssetReader::openPrefix(static_cast<const uint8_t*>(data), size, "<prefix>", out_needed);
    if (!st.ok()) {
        Host::setError(out_error, st.message);
        return IBVR_ERROR_INVALID_ASSET;
    }
    return IBVR_SUCCESS;
}

ibvr_result ibvr_asset_key_view_range(const ibvr_asset* asset, uint32_t index, uint64_t* out_offset,
                                      uint64_t* out_size) {
    if (!asset || !out_offset || !out_size) return IBVR_ERROR_INVALID_ARGUMENT;
    return asset->reader.keyViewRange(index, out_offset, out_size).ok() ? IBVR_SUCCESS : IBVR_ERROR_INVALID_ARGUMENT;
}

void ibvr_asset_destroy(ibvr_asset* asset) {
    if (!asset) return;
    Host host = asset->host;
    host.destroy(asset);
}

ibvr_result ibvr_asset_get_info(const ibvr_asset* asset, ibvr_asset_info* out) {
    if (!asset || !out || !knownStructSize<ibvr_asset_info>(out->struct_size)) return IBVR_ERROR_INVALID_ARGUMENT;
    const formats::AssetReader& r = asset->reader;
    ibvr_asset_info info{};
    info.format_major = r.majorVersion();
    info.format_minor = r.minorVersion();
    info.file_bytes = r.fileSize();
    info.view_count = uint32_t(r.cameras().size());
    info.vertex_count = r.proxy().vertexCount();
    info.triangle_count = r.proxy().triangleCount();
    info.bsp_node_count = uint32_t(r.bsp().size());
    for (int i = 0; i < 3; ++i) {
        info.bounds_min[i] = asset->bounds_min[i];
        info.bounds_max[i] = asset->bounds_max[i];
    }
    info.max_view_width = asset->max_view_width;
    info.max_view_height = asset->max_view_height;
    info.key_view_slot_bytes = info.view_count ? asset->slotBytes() : 0;
    info.key_view_texture_bytes = info.key_view_slot_bytes * info.view_count;
    fillOut(info, out);
    return IBVR_SUCCESS;
}

ibvr_result ibvr_asset_get_proxy(const ibvr_asset* asset, ibvr_proxy_mesh* out) {
    if (!asset || !out) return IBVR_ERROR_INVALID_ARGUMENT;
    const formats::ProxyMesh& mesh = asset->reader.proxy();
    ibvr_proxy_mesh m{};
    m.vertex_count = mesh.vertexCount();
    m.triangle_count = mesh.triangleCount();
    m.positions = m.vertex_count ? mesh.positions.data() : nullptr;
    m.indices = m.triangle_count ? mesh.indices.data() : nullptr;
    *out = m;
    return IBVR_SUCCESS;
}

ibvr_result ibvr_asset_get_camera(const ibvr_asset* asset, uint32_t index, ibvr_camera* out) {
    if (!asset || !out || index >= asset->reader.cameras().size()) return IBVR_ERROR_INVALID_ARGUMENT;
    ibvr_camera cam{};
    formats::copyCamera(asset->reader.cameras()[index], &cam);
    *out = cam;
    return IBVR_SUCCESS;
}

const char* ibvr_asset_metadata_json(const ibvr_asset* asset) {
    return asset ? asset->reader.metadataJson().data() : "";
}

ibvr_result ibvr_asset_depth_range(const ibvr_asset* asset, const ibvr_camera* camera, double* out_near,
                                   double* out_far) {
    if (!asset || !camera || !out_near || !out_far) return IBVR_ERROR_INVALID_ARGUMENT;
    double n[3] = {camera->at[0] - camera->eye[0], camera->at[1] - camera->eye[1], camera->at[2] - camera->eye[2]};
    const double len = std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
    if (!(len > 0) || !std::isfinite(len)) return IBVR_ERROR_INVALID_ARGUMENT;
    double lo = 0, hi = 0;
    for (int c = 0; c < 8; ++c) {
        double d = 0;
        for (int a = 0; a < 3; ++a) {
            const double x = (c >> a) & 1 ? asset->bounds_max[a] : asset->bounds_min[a];
            d += (x - camera->eye[a]) * n[a] / len;
        }
        lo = c == 0 ? d : std::min(lo, d);
        hi = c == 0 ? d : std::max(hi, d);
    }
    const double margin = 1e-3 * (hi - lo) + 1e-6 * (std::fabs(hi) + 1);
    lo -= margin;
    hi += margin;
    if (camera->ortho_height <= 0) {
        if (!(hi > 0)) hi = 1;  // the proxy is behind the camera: any valid range draws nothing
        lo = std::max(lo, hi * 1e-4);
    }
    *out_near = lo;
    *out_far = hi;
    return IBVR_SUCCESS;
}

}  // extern "C"
