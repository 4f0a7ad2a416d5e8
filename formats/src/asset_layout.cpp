// formats/src/asset_layout.cpp: section names, the row filter, and content validation shared by the
// .olf reader and writer (see asset_layout.h).
#include "asset_layout.h"

#include <ibvr/formats/camera_model.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <limits>

namespace ibvr::formats::detail {

const char* sectionTypeName(uint32_t type) {
    switch (type) {
        case kTypeMetadata: return "metadata";
        case kTypeCameras: return "cameras";
        case kTypeProxy: return "proxy";
        case kTypeVisibility: return "visibility";
        case kTypeBsp: return "bsp";
        case kTypeKeyView: return "key_view";
        case kTypeRaySlices: return "ray_slices";
        default: return "";
    }
}

std::string sectionLabel(uint32_t type, uint32_t index) {
    const char* name = sectionTypeName(type);
    if (!*name) {
        char buf[32];
        std::snprintf(buf, sizeof buf, "0x%08x", unsigned(type));
        return buf;
    }
    if (type == kTypeKeyView || type == kTypeRaySlices) return std::string(name) + "[" + std::to_string(index) + "]";
    return name;
}

// ---- Validation ---------------------------------------------------------------------------------
namespace {

std::string fieldError(const std::string& field, const std::string& problem) {
    return "field '" + field + "': " + problem;
}

}  // namespace

std::string validateCamera(const Camera& c, const AssetLimits& limits, const std::string& field) {
    if (const std::string why = cameraProblem(c); !why.empty()) {
        const size_t colon = why.find(": ");
        return fieldError(field + "." + why.substr(0, colon), why.substr(colon + 2));
    }
    if (uint64_t(c.width) * c.height > limits.max_view_pixels)
        return fieldError(field + ".width", std::to_string(c.width) + "x" + std::to_string(c.height) +
                                                " pixels exceed limit " + std::to_string(limits.max_view_pixels));
    return {};
}

std::string validateCamera(const Camera& c, const AssetLimits& limits, const char* list, size_t index) {
    if (cameraProblem(c).empty() && uint64_t(c.width) * c.height <= limits.max_view_pixels) return {};
    return validateCamera(c, limits, std::string(list) + "[" + std::to_string(index) + "]");
}

std::string validateProxy(const ProxyMesh& p, const AssetLimits& limits) {
    if (p.positions.size() % 3 != 0) return fieldError("positions", "length is not a multiple of 3");
    if (p.indices.size() % 3 != 0) return fieldError("indices", "length is not a multiple of 3");
    if (p.positions.size() / 3 > limits.max_vertices)
        return fieldError("vertex_count", std::to_string(p.positions.size() / 3) + " exceeds limit " +
                                              std::to_string(limits.max_vertices));
    if (p.indices.size() / 3 > limits.max_triangles)
        return fieldError("triangle_count", std::to_string(p.indices.size() / 3) + " exceeds limit " +
                                                std::to_string(limits.max_triangles));
    for (size_t i = 0; i < p.positions.size(); ++i)
        if (!std::isfinite(p.positions[i])) return fieldError("positions[" + std::to_string(i / 3) + "]", "not finite");
    const uint32_t vc = p.vertexCount();
    for (size_t i = 0; i < p.indices.size(); ++i)
        if (p.indices[i] >= vc)
            return fieldError("indices[" + std::to_string(i) + "]",
                              std::to_string(p.indices[i]) + " is not below vertex_count " + std::to_string(vc));
    return {};
}

std::string validateVisibility(const Visibility& v, uint32_t vertex_count, uint32_t view_count) {
    if (v.view_count != view_count)
        return fieldError("view_count", std::to_string(v.view_count) + " differs from the camera count " +
                                            std::to_string(view_count));
    uint32_t wpv = uint32_t((uint64_t(view_count) + 63) / 64);
    if (v.words_per_vertex != wpv)
        return fieldError("words_per_vertex",
                          std::to_string(v.words_per_vertex) + " is not ceil(view_count/64) = " + std::to_string(wpv));
    if (v.bits.size() != uint64_t(vertex_count) * wpv)
        return fieldError("bits", "holds " + std::to_string(v.bits.size()) + " words, expected vertex_count * " +
                                      "words_per_vertex = " + std::to_string(uint64_t(vertex_count) * wpv));
    if (view_count % 64 != 0 && wpv > 0) {
        const uint64_t unused = ~((uint64_t(1) << (view_count % 64)) - 1);
        for (uint64_t i = 0; i < vertex_count; ++i)
            if (v.bits[i * wpv + wpv - 1] & unused)
                return fieldError("bits[" + std::to_string(i) + "]", "has bits set beyond view_count");
    }
    return {};
}

std::string validateBsp(std::span<const BspNode> nodes, uint32_t triangle_count, const AssetLimits& limits,
                        const Allocator* allocator) {
    if (nodes.size() > limits.max_bsp_nodes)
        return fieldError("node_count",
                          std::to_string(nodes.size()) + " exceeds limit " + std::to_string(limits.max_bsp_nodes));
    if (nodes.empty()) {
        if (triangle_count != 0) return fieldError("node_count", "0, but the proxy has triangles");
        return {};
    }
    const uint32_t n = uint32_t(nodes.size());
    Vector<uint8_t> has_parent(n, 0, AllocatorRef<uint8_t>(allocator));
    Vector<std::pair<uint32_t, uint32_t>> ranges{AllocatorRef<std::pair<uint32_t, uint32_t>>(allocator)};
    ranges.reserve(n);
    for (uint32_t i = 0; i < n; ++i) {
        const BspNode& b = nodes[i];
        const auto node = [i] { return "nodes[" + std::to_string(i) + "]"; };
        for (int k = 0; k < 4; ++k)
            if (!std::isfinite(b.plane[k])) return fieldError(node() + ".plane", "not finite");
        if (b.front != -1 && b.front == b.back) return fieldError(node() + ".back", "equals front");
        for (int side = 0; side < 2; ++side) {
            const int32_t child = side == 0 ? b.front : b.back;
            const char* which = side == 0 ? ".front" : ".back";
            if (child == -1) continue;
            if (child < 0 || uint32_t(child) >= n)
                return fieldError(node() + which,
                                  std::to_string(child) + " is neither -1 nor a node index below " + std::to_string(n));
            if (child == 0 || has_parent[uint32_t(child)])
                return fieldError(node() + which, "node " + std::to_string(child) + " has more than one parent");
            has_parent[uint32_t(child)] = 1;
        }
        if (b.first_triangle > triangle_count || b.triangle_count > triangle_count - b.first_triangle)
            return fieldError(node() + ".triangle_count",
                              "range [" + std::to_string(b.first_triangle) + ", +" + std::to_string(b.triangle_count) +
                                  ") exceeds triangle_count " + std::to_string(triangle_count));
        if (b.triangle_count > 0) ranges.emplace_back(b.first_triangle, b.triangle_count);
    }
    // Every node but the root has exactly one parent and the root none; with n-1 parent links this
    // is a tree exactly when every node is reachable from the root (no cycles, no second root).
    Vector<uint32_t> stack(1, 0, AllocatorRef<uint32_t>(allocator));
    Vector<uint8_t> seen(n, 0, AllocatorRef<uint8_t>(allocator));
    uint32_t reached = 0;
    while (!stack.empty()) {
        uint32_t i = stack.back();
        stack.pop_back();
        if (seen[i]) return fieldError("nodes[" + std::to_string(i) + "]", "reached twice (cycle)");
        seen[i] = 1;
        ++reached;
        if (nodes[i].front >= 0) stack.push_back(uint32_t(nodes[i].front));
        if (nodes[i].back >= 0) stack.push_back(uint32_t(nodes[i].back));
    }
    if (reached != n) return fieldError("nodes", std::to_string(n - reached) + " node(s) not reachable from the root");
    std::sort(ranges.begin(), ranges.end());
    uint64_t next = 0;
    for (const auto& r : ranges) {
        if (r.first != next)
            return fieldError("triangle ranges", r.first < next
                                                     ? "triangle " + std::to_string(r.first) + " is in two nodes"
                                                     : "triangle " + std::to_string(next) + " is in no node");
        next = uint64_t(r.first) + r.second;
    }
    if (next != triangle_count)
        return fieldError("triangle ranges", "triangle " + std::to_string(next) + " is in no node");
    return {};
}

std::string validateKeyView(const KeyViewImage& k, const Camera& camera) {
    if (k.width != camera.width || k.height != camera.height)
        return fieldError("width", std::to_string(k.width) + "x" + std::to_string(k.height) +
                                       " differs from its camera's " + std::to_string(camera.width) + "x" +
                                       std::to_string(camera.height));
    if (k.crop_x > k.width || k.crop_w > k.width - k.crop_x)
        return fieldError("crop_w", "crop [" + std::to_string(k.crop_x) + ", +" + std::to_string(k.crop_w) +
                                        ") exceeds width " + std::to_string(k.width));
    if (k.crop_y > k.height || k.crop_h > k.height - k.crop_y)
        return fieldError("crop_h", "crop [" + std::to_string(k.crop_y) + ", +" + std::to_string(k.crop_h) +
                                        ") exceeds height " + std::to_string(k.height));
    if (k.rgba.size() != uint64_t(k.crop_w) * k.crop_h * 4)
        return fieldError("rgba", "holds " + std::to_string(k.rgba.size()) + " bytes, expected crop_w*crop_h*4 = " +
                                      std::to_string(uint64_t(k.crop_w) * k.crop_h * 4));
    if (!k.depth.empty() && k.depth.size() != uint64_t(k.crop_w) * k.crop_h)
        return fieldError("depth", "holds " + std::to_string(k.depth.size()) + " values, expected crop_w*crop_h = " +
                                       std::to_string(uint64_t(k.crop_w) * k.crop_h));
    for (float z : k.depth)
        if (!std::isfinite(z) || z < 0.0f) return fieldError("depth", "values must be finite and >= 0 (0: none)");
    if (k.depth_scale != 1 && k.depth_scale != 2)
        return fieldError("depth_scale", std::to_string(k.depth_scale) + " is not 1 or 2");
    return {};
}

std::string validateRaySliceView(const RaySliceView& r, const Camera& camera, const AssetLimits& limits) {
    if (r.depths.size() > limits.max_slices_per_view)
        return fieldError("slice_count", std::to_string(r.depths.size()) + " exceeds limit " +
                                             std::to_string(limits.max_slices_per_view));
    if (r.rgba.size() != r.depths.size())
        return fieldError("rgba",
                          std::to_string(r.rgba.size()) + " images for " + std::to_string(r.depths.size()) + " depths");
    for (size_t i = 0; i < r.depths.size(); ++i) {
        if (!std::isfinite(r.depths[i])) return fieldError("depths[" + std::to_string(i) + "]", "not finite");
        if (i > 0 && !(r.depths[i] > r.depths[i - 1]))
            return fieldError("depths[" + std::to_string(i) + "]", "not greater than the previous depth");
    }
    if (!r.front_rgba.empty() && r.front_rgba.size() != r.depths.size())
        return fieldError("front_rgba", std::to_string(r.front_rgba.size()) + " front images for " +
                                            std::to_string(r.depths.size()) + " depths");
    const uint64_t bytes = uint64_t(camera.width) * camera.height * 4;
    for (size_t i = 0; i < r.rgba.size(); ++i)
        if (r.rgba[i].size() != bytes)
            return fieldError("rgba[" + std::to_string(i) + "]",
                              "holds " + std::to_string(r.rgba[i].size()) +
                                  " bytes, expected width*height*4 = " + std::to_string(bytes));
    for (size_t i = 0; i < r.front_rgba.size(); ++i)
        if (r.front_rgba[i].size() != bytes)
            return fieldError("front_rgba[" + std::to_string(i) + "]",
                              "holds " + std::to_string(r.front_rgba[i].size()) +
                                  " bytes, expected width*height*4 = " + std::to_string(bytes));
    return {};
}

}  // namespace ibvr::formats::detail

namespace ibvr::formats {

bool keyViewDepthRange(const float* depth, size_t count, float* near, float* far) {
    // Branch-free over the plane (most texels are 0 or a depth): non-depths map to +inf for the
    // minimum and 0 for the maximum.
    const float inf = std::numeric_limits<float>::infinity();
    float lo = inf, hi = 0.0f;
    for (size_t i = 0; i < count; ++i) {
        const float z = depth[i];
        const bool is_depth = z > 0.0f && z < inf;  // also false for NaN
        lo = std::min(lo, is_depth ? z : inf);
        hi = std::max(hi, is_depth ? z : 0.0f);
    }
    if (!(lo < inf)) return false;
    *near = lo;
    *far = hi;
    return true;
}

// ---- Row filter ---------------------------------------------------------------------------------
namespace {

inline uint8_t paeth(int a, int b, int c) {
    int p = a + b - c;
    int pa = std::abs(p - a), pb = std::abs(p - b), pc = std::abs(p - c);
    if (pa <= pb && pa <= pc) return uint8_t(a);
    if (pb <= pc) return uint8_t(b);
    return uint8_t(c);
}

// Predictor of byte x of a row for filter `type`, given the current row's reconstructed bytes
// `cur` and the previous row `prev` (null for row 0: all zero), on 4-byte pixels.
inline uint8_t predict(int type, const uint8_t* cur, const uint8_t* prev, size_t x) {
    int a = x >= 4 ? cur[x - 4] : 0;
    int b = prev ? prev[x] : 0;
    int c = prev && x >= 4 ? prev[x - 4] : 0;
    switch (type) {
        case 1: return uint8_t(a);
        case 2: return uint8_t(b);
        case 3: return uint8_t((a + b) >> 1);
        case 4: return paeth(a, b, c);
        default: return 0;
    }
}

}  // namespace

void filterRows(const uint8_t* rgba, uint32_t w, uint32_t h, std::vector<uint8_t>* out, RowFilterChoice choice) {
    const size_t row_bytes = size_t(w) * 4;
    if (choice == RowFilterChoice::None) {
        for (uint32_t y = 0; y < h; ++y) {
            out->push_back(0);
            out->insert(out->end(), rgba + size_t(y) * row_bytes, rgba + size_t(y + 1) * row_bytes);
        }
        return;
    }
    std::vector<uint8_t> zero(row_bytes, 0);
    std::vector<uint8_t> trial(row_bytes);
    for (uint32_t y = 0; y < h; ++y) {
        const uint8_t* cur = rgba + size_t(y) * row_bytes;
        const uint8_t* prev = y > 0 ? cur - row_bytes : zero.data();
        int best_type = 0;
        uint64_t best_cost = ~uint64_t(0);
        for (int type = 0; type <= 4; ++type) {
            uint64_t cost = 0;
            for (size_t x = 0; x < row_bytes; ++x) {
                int8_t r = int8_t(uint8_t(cur[x] - predict(type, cur, prev, x)));
                cost += uint64_t(r < 0 ? -int(r) : int(r));
            }
            if (cost < best_cost) {
                best_cost = cost;
                best_type = type;
            }
        }
        out->push_back(uint8_t(best_type));
        for (size_t x = 0; x < row_bytes; ++x) trial[x] = uint8_t(cur[x] - predict(best_type, cur, prev, x));
        out->insert(out->end(), trial.begin(), trial.end());
    }
}

// One loop per filter type (the row's type is fixed), so that None and Up vectorise and the others
// run without a switch per byte; each gives what predict() gives.
bool unfilterRows(const uint8_t* in, uint32_t w, uint32_t h, uint8_t* rgba, uint32_t* bad_row) {
    const size_t row_bytes = size_t(w) * 4;
    for (uint32_t y = 0; y < h; ++y) {
        const uint8_t* src = in + size_t(y) * (row_bytes + 1);
        const int type = src[0];
        if (type > 4) {
            *bad_row = y;
            return false;
        }
        ++src;
        uint8_t* cur = rgba + size_t(y) * row_bytes;
        const uint8_t* prev = y > 0 ? cur - row_bytes : nullptr;
        const size_t first = std::min<size_t>(4, row_bytes);             // bytes without a left neighbour
        switch (prev ? type : (type == 2 ? 0 : type == 4 ? 1 : type)) {  // row 0: Up is None, Paeth is Sub
            case 0: std::memcpy(cur, src, row_bytes); break;
            case 1:
                std::memcpy(cur, src, first);
                for (size_t x = 4; x < row_bytes; ++x) cur[x] = uint8_t(src[x] + cur[x - 4]);
                break;
            case 2:
                for (size_t x = 0; x < row_bytes; ++x) cur[x] = uint8_t(src[x] + prev[x]);
                break;
            case 3:
                if (!prev) {
                    std::memcpy(cur, src, first);
                    for (size_t x = 4; x < row_bytes; ++x) cur[x] = uint8_t(src[x] + (cur[x - 4] >> 1));
                    break;
                }
                for (size_t x = 0; x < first; ++x) cur[x] = uint8_t(src[x] + (prev[x] >> 1));
                for (size_t x = 4; x < row_bytes; ++x) cur[x] = uint8_t(src[x] + ((cur[x - 4] + prev[x]) >> 1));
                break;
            default:                                                                    // Paeth with a previous row
                for (size_t x = 0; x < first; ++x) cur[x] = uint8_t(src[x] + prev[x]);  // paeth(0, b, 0) = b
                for (size_t x = 4; x < row_bytes; ++x)
                    cur[x] = uint8_t(src[x] + paeth(cur[x - 4], prev[x], prev[x - 4]));
                break;
        }
    }
    return true;
}

}  // namespace ibvr::formats
