// baker/src/raycast/raycast_bricks.cpp: builds the ray caster's bricked volume (with min-max per brick)
// and its classification table. See raycast_bricks.h for the layout.
#include "raycast_bricks.h"
#include "raycast_kernel.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>
#include <new>
#include <string>
#include <thread>

namespace ibvr::baker::detail {

float BrickedVolume::sample(const double p[3]) const {
    int32_t b[3];
    float l[3];
    // Generic samples (plane heads, gradients) may lie anywhere: clamp into the grid first.
    for (int a = 0; a < 3; ++a) {
        const double x = std::clamp(p[a], 0.0, double(nodes[a] - 1));
        b[a] = std::min(int32_t(x / kBrickCells), bricks[a] - 1);
        l[a] = float(x - double(b[a]) * kBrickCells);
    }
    return trilinear(brick(brickIndex(b[0], b[1], b[2])), l[0], l[1], l[2]);
}

Status buildBrickedVolume(const Volume& volume, uint32_t table_size, unsigned threads, BrickedVolume* out) {
    const VolumeInfo& info = volume.info();
    const std::string where = (info.source.empty() ? std::string("volume") : info.source) + ": dims: ";
    for (int a = 0; a < 3; ++a) {
        if (info.dims[a] < 2)
            return Status::error(where + "every axis needs at least 2 samples for a box to render (got " +
                                 std::to_string(info.dims[0]) + "x" + std::to_string(info.dims[1]) + "x" +
                                 std::to_string(info.dims[2]) + ")");
        if (info.dims[a] > (int64_t(1) << 20)) return Status::error(where + "absurdly large axis");
    }
    BrickedVolume& v = *out;
    v.nodes = info.dims;
    uint64_t brick_count = 1;
    for (int a = 0; a < 3; ++a) {
        v.bricks[a] = int32_t((info.dims[a] - 1 + kBrickCells - 1) / kBrickCells);
        brick_count *= uint64_t(v.bricks[a]);
    }
    // Cap before allocating: the bricked copy is ~1.4x the float volume.
    const uint64_t kMaxFloats = uint64_t(1) << 34;  // 64 GiB
    if (brick_count > kMaxFloats / kBrickFloats) return Status::error(where + "too large for the in-memory ray caster");
    try {
        v.data.reset(new float[size_t(brick_count) * kBrickFloats]);
        v.brick_min.assign(size_t(brick_count), 0.0f);
        v.brick_max.assign(size_t(brick_count), 0.0f);
    } catch (const std::bad_alloc&) {
        return Status::error(where + "out of memory for the bricked copy (" +
                             std::to_string(brick_count * kBrickFloats * 4 / (1 << 20)) + " MiB)");
    }

    const int64_t nx = info.dims[0], ny = info.dims[1], nz = info.dims[2];
    const unsigned workers = std::max(1u, std::min(threads, unsigned(v.bricks[2])));
    std::vector<std::vector<float>> slabs(workers);
    try {
        for (auto& s : slabs) s.resize(size_t(nx) * size_t(ny) * kBrickNodes);
    } catch (const std::bad_alloc&) {
        return Status::error(where + "out of memory for the read buffers");
    }
    std::vector<double> lo(workers, std::numeric_limits<double>::infinity());
    std::vector<double> hi(workers, -std::numeric_limits<double>::infinity());
    std::vector<uint8_t> saw_nonfinite(workers, 0);
    std::atomic<int32_t> next_row{0};

    // Pass 1: copy raw values into the bricks (one z row of bricks per task).
    auto copy_rows = [&](unsigned w) {
        std::vector<float>& slab = slabs[w];
        for (;;) {
            const int32_t bz = next_row.fetch_add(1);
            if (bz >= v.bricks[2]) break;
            const int64_t z0 = int64_t(bz) * kBrickCells;
            const int64_t zn = std::min<int64_t>(kBrickNodes, nz - z0);
            volume.readBox(0, 0, z0, nx, ny, zn, slab.data());
            for (size_t i = 0, n = size_t(nx * ny * zn); i < n; ++i) {
                const float x = slab[i];
                if (!std::isfinite(x)) {
                    saw_nonfinite[w] = 1;
                    continue;
                }
                lo[w] = std::min(lo[w], double(x));
                hi[w] = std::max(hi[w], double(x));
            }
            for (int32_t by = 0; by < v.bricks[1]; ++by) {
                for (int32_t bx = 0; bx < v.bricks[0]; ++bx) {
                    float* dst = v.data.get() + v.brickIndex(bx, by, bz) * kBrickFloats;
                    for (int lz = 0; lz < kBrickNodes; ++lz) {
                        const int64_t z = std::min<int64_t>(lz, zn - 1);
                        for (int ly = 0; ly < kBrickNodes; ++ly) {
                            const int64_t y = std::min<int64_t>(int64_t(by) * kBrickCells + ly, ny - 1);
                            const float* src = slab.data() + size_t((z * ny + y) * nx);
                            for (int lx = 0; lx < kBrickNodes; ++lx) {
                                const int64_t x = std::min<int64_t>(int64_t(bx) * kBrickCells + lx, nx - 1);
                                *dst++ = src[x];
                            }
                        }
                    }
                }
            }
        }
    };
    auto run = [&](auto&& fn) {
        std::vector<std::thread> pool;
        for (unsigned w = 1; w < workers; ++w) pool.emplace_back(fn, w);
        fn(0u);
        for (auto& t : pool) t.join();
    };
    run(copy_rows);

    double vmin = *std::min_element(lo.begin(), lo.end());
    double vmax = *std::max_element(hi.begin(), hi.end());
    if (!(vmin <= vmax)) vmin = vmax = 0.0;  // every value non-finite
    const bool nonfinite = std::find(saw_nonfinite.begin(), saw_nonfinite.end(), 1) != saw_nonfinite.end();
    v.value_min = vmin;
    v.value_max = vmax;
    v.to_table = vmax > vmin ? double(table_size - 1) / (vmax - vmin) : 0.0;

    // Pass 2: map to table coordinates (non-finite values become the minimum) and take min-max.
    std::atomic<size_t> next_brick{0};
    const size_t kChunk = 256;
    auto map_bricks = [&](unsigned) {
        for (;;) {
            const size_t b0 = next_brick.fetch_add(kChunk);
            if (b0 >= brick_count) break;
            for (size_t b = b0, b1 = std::min<size_t>(b0 + kChunk, brick_count); b < b1; ++b) {
                float* d = v.data.get() + b * kBrickFloats;
                float mn = std::numeric_limits<float>::infinity(), mx = -mn;
                for (int i = 0; i < kBrickNodes * kBrickNodes * kBrickNodes; ++i) {
                    const float x = d[i];
                    const float u = (nonfinite && !std::isfinite(x)) ? 0.0f : float((double(x) - vmin) * v.to_table);
                    d[i] = u;
                    mn = std::min(mn, u);
                    mx = std::max(mx, u);
                }
                std::fill(d + kBrickNodes * kBrickNodes * kBrickNodes, d + kBrickFloats, 0.0f);
                v.brick_min[b] = mn;
                v.brick_max[b] = mx;
            }
        }
    };
    run(map_bricks);
    return Status::success();
}

double correctOpacity(double a, double step_over_ref) {
    a = std::clamp(a, 0.0, 1.0);
    if (a >= 1.0) return 1.0;
    // 1 - (1-a)^x without cancellation for small a.
    return -std::expm1(step_over_ref * std::log1p(-a));
}

void buildClassificationTable(const TransferFunction& tf, const BrickedVolume& volume, double step, uint32_t size,
                              ClassificationTable* out) {
    out->size = size;
    out->rgba.assign(size_t(size + 1) * 4, 0.0f);
    const double ratio = step / tf.unit_distance;
    const double vmin = volume.value_min, vmax = volume.value_max;
    for (uint32_t i = 0; i < size; ++i) {
        const double value = vmin + (vmax - vmin) * double(i) / double(size - 1);
        float e[4];
        tf.evaluate(value, e);
        const double a = correctOpacity(e[3], ratio);
        float* dst = &out->rgba[size_t(i) * 4];
        dst[0] = float(e[0] * a);
        dst[1] = float(e[1] * a);
        dst[2] = float(e[2] * a);
        dst[3] = float(a);
    }
    std::copy_n(&out->rgba[size_t(size - 1) * 4], 4, &out->rgba[size_t(size) * 4]);
    out->nonzero_before.assign(size_t(size) + 2, 0);
    for (uint32_t i = 0; i <= size; ++i)
        out->nonzero_before[i + 1] = out->nonzero_before[i] + (out->rgba[size_t(i) * 4 + 3] > 0.0f ? 1u : 0u);
}

bool ClassificationTable::transparent(float lo, float hi) const {
    // Interpolation at u reads entries floor(u) and floor(u)+1; one more entry on either side
    // absorbs any rounding in the trilinear arithmetic.
    const int64_t last = int64_t(size);
    const int64_t i0 = std::clamp<int64_t>(int64_t(std::floor(lo)) - 1, 0, last);
    const int64_t i1 = std::clamp<int64_t>(int64_t(std::floor(hi)) + 2, 0, last);
    return nonzero_before[size_t(i1) + 1] == nonzero_before[size_t(i0)];
}

}  // namespace ibvr::baker::detail
