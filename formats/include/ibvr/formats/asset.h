// ibvr/formats/asset.h: the .olf opacity light field asset in memory: what an asset holds, and the
// caps a reader checks. formats/SPEC.md is the normative byte layout; asset_reader.h reads it
// (ibvr_formats, all the runtime links) and asset_writer.h writes it (ibvr_formats_writer).
#pragma once

#include <ibvr/formats/allocator.h>
#include <ibvr/formats/camera.h>
#include <ibvr/formats/status.h>

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace ibvr::formats {

// The caps that hold across ibvr (the asset, ray-slice sets, view sets, the baker): one place each.
constexpr uint32_t kMaxViews = 1u << 16;      // key views of an asset, views of a set
constexpr uint32_t kMaxSlicesPerView = 1024;  // ray slices of one view
constexpr uint32_t kMaxViewPixels = 8192u * 8192u;

// Caps checked before any allocation (the reader refuses assets that exceed them).
struct AssetLimits {
    uint64_t max_file_bytes = 1ull << 34;  // 16 GiB
    uint32_t max_views = kMaxViews;
    uint32_t max_view_pixels = kMaxViewPixels;
    uint32_t max_vertices = 1u << 26;
    uint32_t max_triangles = 1u << 26;
    uint32_t max_bsp_nodes = 1u << 27;
    uint64_t max_section_bytes = 1ull << 33;           // decoded size of one section
    uint32_t max_sections = 2u * (1u << 16) + 64;      // a key view and a ray-slice section per view
    uint32_t max_slices_per_view = kMaxSlicesPerView;  // ray slices stored per key view
};

// Proxy mesh: float32 xyz positions (world space), uint32 triangle indices (counter-clockwise seen
// from outside, outward normals).
struct ProxyMesh {
    Vector<float> positions;   // 3 * vertex_count
    Vector<uint32_t> indices;  // 3 * triangle_count
    uint32_t vertexCount() const { return uint32_t(positions.size() / 3); }
    uint32_t triangleCount() const { return uint32_t(indices.size() / 3); }
};

// One BSP node over the proxy's triangles. The triangles of a node are those lying in its plane:
// indices[3*first_triangle .. 3*(first_triangle+triangle_count)). The plane is a*x+b*y+c*z+d = 0
// with the "front" half-space where the expression is > 0. Children are node indices or -1.
// Back-to-front for an eye E: if plane(E) > 0 draw back, node, front; else front, node, back.
struct BspNode {
    float plane[4] = {0, 0, 0, 0};
    int32_t front = -1;
    int32_t back = -1;
    uint32_t first_triangle = 0;
    uint32_t triangle_count = 0;
};

// Per-vertex key-view visibility: bit v of vertex i is set when key view v sees vertex i.
// Stored as words_per_vertex = ceil(view_count / 64) little-endian uint64 per vertex.
struct Visibility {
    uint32_t view_count = 0;
    uint32_t words_per_vertex = 0;
    Vector<uint64_t> bits;  // vertex_count * words_per_vertex
    bool visible(uint32_t vertex, uint32_t view) const {
        return (bits[size_t(vertex) * words_per_vertex + view / 64] >> (view % 64)) & 1u;
    }
};

// A key view: RGBA8, PREMULTIPLIED alpha, linear values, row 0 = top, width x height of its
// camera. Only the crop rectangle [x0, x0+crop_w) x [y0, y0+crop_h) is stored; outside it the view
// is transparent (0,0,0,0).
struct KeyViewImage {
    KeyViewImage() = default;
    // Empty, with its vectors on `allocator` (which must outlive them).
    explicit KeyViewImage(const Allocator* allocator)
        : rgba(AllocatorRef<uint8_t>(allocator)),
          depth(AllocatorRef<float>(allocator)),
          depth_code(AllocatorRef<uint8_t>(allocator)) {}

    uint32_t width = 0, height = 0;
    uint32_t crop_x = 0, crop_y = 0, crop_w = 0, crop_h = 0;
    Vector<uint8_t> rgba;  // crop_w * crop_h * 4
    // Optional (SPEC §6.6, flags bit 0): per crop pixel, the depth of what it shows (along the key
    // camera's N from its eye, world units: the median of its opacity), for depth-corrected
    // lookups; 0 where there is none. Empty, or crop_w * crop_h. Stored in 8 bits over
    // [min, max] of the view's depths, so a round trip changes values by up to (max - min) / 508.
    Vector<float> depth;
    // How the depth plane is stored (SPEC §6.6): 1, one code per pixel; 2 (flags bit 1), one code
    // per 2x2 block, the depth of the block's most opaque pixel that has one, which a reader gives
    // back to every pixel of the block with alpha > 0. `depth` is always per pixel: the writer
    // reduces it, the reader expands it (and sets this).
    uint32_t depth_scale = 1;
    // How the writer stores the colour: 1, as given; Q in 2..64, each premultiplied channel rounded
    // to a multiple of Q (alpha first, then each colour clamped to the rounded alpha, so 0 <= rgb
    // <= a still holds and transparent texels stay 0). Lossy, and smaller under zstd; readers see
    // ordinary RGBA8 and leave this 1 (docs/benchmarks.md, "Quantised key views").
    uint32_t colour_step = 1;
    // SPEC §6.6 flags bit 2: each byte of `rgba` is a two's-complement s8 standing for
    // max(s / 127, -1) (OpenGL's RGBA8_SNORM) instead of u / 255. Key views fitted for bilinear
    // lookups (`ibvr-bake bake --downsample fit`) hold small negative values beside edges; 0 is
    // still 0, so crops, borders and empty views mean what they mean for unsigned texels. Every
    // key view of an asset is signed or none is.
    bool signed_texels = false;
    // Set by the reader beside `depth` (writers ignore them): the stored codes per pixel, expanded
    // as `depth` is (0: none; q >= 1: depth_near + (q - 1) * (depth_far - depth_near) / 254), for
    // consumers that keep the 8 bits (the runtime uploads them as they are).
    Vector<uint8_t> depth_code;
    float depth_near = 0, depth_far = 0;
};

// Optional ray slices (for re-clipping without the volume): per view, slice depths and images
// (RGBA8 straight alpha, the bytes of the slice PNGs; full view size). SPEC.md §6.7, §6.8.
struct RaySliceView {
    std::vector<float> depths;
    std::vector<std::vector<uint8_t>> rgba;  // one full-size image per depth
    // Empty, or the front slices (RAYSLICES.md §2.1), one full-size image per depth (SPEC §6.7).
    std::vector<std::vector<uint8_t>> front_rgba;
};

// The range [near, far] of the depths in `depth` that are given (> 0 and finite); false when none is.
bool keyViewDepthRange(const float* depth, size_t count, float* near, float* far);

// Everything an asset holds, decoded.
struct AssetData {
    std::string metadata_json;    // source volume, dims, spacing, TF, bake params, tool version
    std::vector<Camera> cameras;  // one per key view
    ProxyMesh proxy;
    Visibility visibility;
    std::vector<BspNode> bsp;              // node 0 is the root (empty when no triangles)
    std::vector<KeyViewImage> key_views;   // one per camera
    std::vector<RaySliceView> ray_slices;  // empty, or one per camera
};

}  // namespace ibvr::formats
