// tests/baker/proxy_test_volumes.h: small generated volumes and transfer functions shared by the
// proxy, key-view and bake tests (closed-form geometry, so expectations are exact).
#pragma once

#include <ibvr/baker/mesh.h>
#include <ibvr/baker/transfer_function.h>
#include <ibvr/baker/volume.h>

#include <cmath>
#include <functional>
#include <memory>
#include <vector>

namespace ibvr::test {

// n^3 grid over [-1, 1]^3 with value f(x, y, z).
inline std::unique_ptr<baker::MemoryVolume> makeVolume(int n, const std::function<float(double, double, double)>& f) {
    baker::VolumeInfo info;
    info.dims = {n, n, n};
    const double s = 2.0 / (n - 1);
    info.spacing = {s, s, s};
    info.origin = {-1, -1, -1};
    info.source = "generated";
    std::vector<float> v(size_t(n) * n * n);
    float lo = INFINITY, hi = -INFINITY;
    for (int z = 0; z < n; ++z)
        for (int y = 0; y < n; ++y)
            for (int x = 0; x < n; ++x) {
                float val = f(-1 + x * s, -1 + y * s, -1 + z * s);
                v[(size_t(z) * n + y) * n + x] = val;
                lo = std::min(lo, val);
                hi = std::max(hi, val);
            }
    info.value_min = lo;
    info.value_max = hi;
    return std::make_unique<baker::MemoryVolume>(info, std::move(v));
}

// A ball of radius r: value 100 at the centre falling linearly to 0 at radius r (and below 0 outside).
inline std::function<float(double, double, double)> ballField(double r, double cx = 0, double cy = 0, double cz = 0) {
    return [=](double x, double y, double z) {
        double d = std::sqrt((x - cx) * (x - cx) + (y - cy) * (y - cy) + (z - cz) * (z - cz));
        return float(100.0 * (1.0 - d / r));
    };
}

// Opacity 0 up to `lo`, `a` from `hi` up: the visible set is {value > lo} (threshold 0.01).
inline baker::TransferFunction stepTf(double lo, double hi, double a = 0.5) {
    baker::TransferFunction tf;
    tf.name = "test-step";
    tf.color = {{-1000, 1, 1, 1}, {1000, 1, 0.5, 0.25}};
    tf.opacity = {{-1000, 0}, {lo, 0}, {hi, a}, {1000, a}};
    tf.unit_distance = 0.05;
    return tf;
}

// Voxel centres whose TF opacity exceeds `threshold`.
inline std::vector<std::array<double, 3>> visibleVoxels(const baker::Volume& vol, const baker::TransferFunction& tf,
                                                        double threshold = 0.01) {
    const auto& info = vol.info();
    std::vector<float> all(info.voxelCount());
    if (!vol.readBox(0, 0, 0, info.dims[0], info.dims[1], info.dims[2], all.data()).ok()) return {};
    std::vector<std::array<double, 3>> out;
    for (int64_t z = 0; z < info.dims[2]; ++z)
        for (int64_t y = 0; y < info.dims[1]; ++y)
            for (int64_t x = 0; x < info.dims[0]; ++x) {
                float rgba[4];
                tf.evaluate(all[size_t((z * info.dims[1] + y) * info.dims[0] + x)], rgba);
                if (rgba[3] > threshold)
                    out.push_back({info.origin[0] + x * info.spacing[0], info.origin[1] + y * info.spacing[1],
                                   info.origin[2] + z * info.spacing[2]});
            }
    return out;
}

// Number of connected components (triangles sharing a vertex).
inline size_t meshComponents(const baker::Mesh& m) {
    std::vector<uint32_t> parent(m.positions.size());
    for (uint32_t i = 0; i < parent.size(); ++i) parent[i] = i;
    std::function<uint32_t(uint32_t)> find = [&](uint32_t i) {
        return parent[i] == i ? i : parent[i] = find(parent[i]);
    };
    for (const auto& t : m.triangles) {
        parent[find(t[1])] = find(t[0]);
        parent[find(t[2])] = find(t[0]);
    }
    std::vector<uint8_t> root(m.positions.size(), 0);
    for (const auto& t : m.triangles) root[find(t[0])] = 1;
    size_t n = 0;
    for (uint8_t r : root) n += r;
    return n;
}

}  // namespace ibvr::test
