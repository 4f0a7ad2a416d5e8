// baker/src/raycast/raycast_bricks.cpp: builds the ray caster's bricked volume (with min-max per brick)
// and its classification table. See raycast_bricks.h for the layout.
#include "raycast_bricks.h"
#include "raycast_kernel.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstring>
#include <limits>
#include <new>
#include <string>
#include <thread>
#include <type_traits>

namespace ibvr::baker::detail {

// Two passes of the 26-neighbour chamfer, exact for the chessboard metric.
void chessboardDistance(const BrickedVolume& volume, const std::vector<uint8_t>& skip, std::vector<uint8_t>* out) {
    const int32_t nx = volume.bricks[0], ny = volume.bricks[1], nz = volume.bricks[2];
    std::vector<uint8_t>& dist = *out;
    dist.assign(skip.size(), 0);
    for (size_t b = 0; b < skip.size(); ++b) dist[b] = skip[b] ? 255 : 0;
    auto relax = [&](int32_t x, int32_t y, int32_t z, int sign) {
        uint8_t& d = dist[volume.brickIndex(x, y, z)];
        for (int dz = -1; dz <= 1; ++dz)
            for (int dy = -1; dy <= 1; ++dy)
                for (int dx = -1; dx <= 1; ++dx) {
                    // The 13 neighbours before (sign -1) or after (+1) this brick in scan order.
                    const int order = (dz * 3 + dy) * 3 + dx;
                    if (order == 0 || (order < 0) != (sign < 0)) continue;
                    const int32_t qx = x + dx, qy = y + dy, qz = z + dz;
                    if (qx < 0 || qy < 0 || qz < 0 || qx >= nx || qy >= ny || qz >= nz) continue;
                    const uint8_t q = dist[volume.brickIndex(qx, qy, qz)];
                    if (q + 1 < d) d = uint8_t(q + 1);
                }
    };
    for (int32_t z = 0; z < nz; ++z)
        for (int32_t y = 0; y < ny; ++y)
            for (int32_t x = 0; x < nx; ++x) relax(x, y, z, -1);
    for (int32_t z = nz; z-- > 0;)
        for (int32_t y = ny; y-- > 0;)
            for (int32_t x = nx; x-- > 0;) relax(x, y, z, +1);
}

size_t BrickedVolume::locate(const double p[3], float l[3]) const {
    int32_t b[3];
    // Generic samples (plane heads, gradients) may lie anywhere: clamp into the grid first.
    for (int a = 0; a < 3; ++a) {
        const double x = std::clamp(p[a], 0.0, double(nodes[a] - 1));
        b[a] = std::min(int32_t(x / kBrickCells), bricks[a] - 1);
        l[a] = float(x - double(b[a]) * kBrickCells);
    }
    return brickIndex(b[0], b[1], b[2]);
}

size_t BrickedVolume::brickOf(const double p[3]) const {
    float l[3];
    return locate(p, l);
}

float BrickedVolume::sample(const double p[3]) const {
    float l[3];
    const size_t i = locate(p, l);
    if (type == BrickType::UInt8) return scale * trilinear(brick<uint8_t>(i), l[0], l[1], l[2]);
    if (type == BrickType::UInt16) return scale * trilinear(brick<uint16_t>(i), l[0], l[1], l[2]);
    return scale * trilinear(brick<float>(i), l[0], l[1], l[2]);
}

namespace {

// Integer data whose stated range spans at most `span` can be stored as v - vmin exactly.
bool fitsInteger(const VolumeInfo& info, double span) {
    const bool small_integer = info.source_type == ScalarType::Int8 || info.source_type == ScalarType::UInt8 ||
                               info.source_type == ScalarType::Int16 || info.source_type == ScalarType::UInt16;
    return small_integer && std::isfinite(info.value_min) && std::isfinite(info.value_max) &&
           info.value_min <= info.value_max && std::floor(info.value_min) == info.value_min &&
           info.value_max - info.value_min <= span;
}

// The 9 nodes of a brick's row from a row of the slab (x0 on), the last node repeated past the grid.
template <typename T>
inline void copyRow(const T* src, int64_t x0, int64_t nx, bool inner, T* dst) {
    if (inner) {
        std::memcpy(dst, src + x0, kBrickNodes * sizeof(T));
        return;
    }
    for (int lx = 0; lx < kBrickNodes; ++lx) dst[lx] = src[std::min<int64_t>(x0 + lx, nx - 1)];
}

// Values v of an integer volume as the integers v - vmin of its bricks (T), false when one is not
// an integer in [vmin, vmax] (a stated range that is wrong). In float where that is exact (the
// range and the values below 2^24 in magnitude: the float slab holds such integers exactly), a loop
// the compiler vectorizes; in double otherwise.
template <typename T>
bool toIntegers(const float* slab, size_t n, double vmin, double vmax, std::vector<T>* out) {
    out->resize(n);
    T* q = out->data();
    constexpr double kExact = 16777216.0;  // 2^24
    if (std::fabs(vmin) < kExact && std::fabs(vmax) < kExact) {
        const float fmin = float(vmin), range = float(vmax - vmin);
        uint32_t bad = 0;
        for (size_t i = 0; i < n; ++i) {
            const float x = slab[i] - fmin;  // exact for the integers in range
            float c = x > 0.0f ? x : 0.0f;   // NaN -> 0, then compared unequal below
            c = c < range ? c : range;
            const int32_t k = int32_t(c);
            bad |= uint32_t(float(k) != x);
            q[i] = T(k);
        }
        return bad == 0;
    }
    for (size_t i = 0; i < n; ++i) {
        const double x = double(slab[i]) - vmin;
        if (!(x >= 0.0 && x <= vmax - vmin && x == std::floor(x))) return false;
        q[i] = T(x);
    }
    return true;
}

template <typename T>
struct Filler {
    const Volume& volume;
    BrickedVolume& v;
    unsigned workers;
    std::vector<std::vector<float>>& slabs;
    // Per worker, the slab as the bricks' integers (integer bricks only; unused for float).
    using Int = std::conditional_t<std::is_same_v<T, float>, uint8_t, T>;
    std::vector<std::vector<Int>> ints = std::vector<std::vector<Int>>(workers);

    // Pass 1: copies raw values into the bricks, one z row of bricks per task. For integer bricks
    // it also stores v - vmin and the per-brick min-max; false when a value is not an integer in
    // [vmin, vmax] (a volume whose stated range is wrong: the caller falls back to float bricks).
    Status run(bool* fits, double* lo_out, double* hi_out, bool* nonfinite_out) {
        const int64_t nx = v.nodes[0], ny = v.nodes[1], nz = v.nodes[2];
        const double vmin = v.value_min, vmax = v.value_max;
        std::vector<double> lo(workers, std::numeric_limits<double>::infinity());
        std::vector<double> hi(workers, -std::numeric_limits<double>::infinity());
        std::vector<uint8_t> saw_nonfinite(workers, 0), misfit(workers, 0);
        std::vector<Status> status(workers, Status::success());
        std::atomic<int32_t> next_row{0};
        std::atomic<bool> stop{false};
        // One task per z row of bricks; inside it, one read per x row of bricks (the 9 x 9 node
        // rows they share): a buffer of nx * 81 floats that stays in cache, where whole z slabs
        // of nodes cost fresh memory (on some VMs first touches dominate this stage).
        auto copy_rows = [&](unsigned w) {
            std::vector<float>& slab = slabs[w];
            for (;;) {
                const int32_t bz = next_row.fetch_add(1);
                if (bz >= v.bricks[2] || stop) break;
                const int64_t z0 = int64_t(bz) * kBrickCells;
                const int64_t zn = std::min<int64_t>(kBrickNodes, nz - z0);
                for (int32_t by = 0; by < v.bricks[1] && !stop; ++by) {
                    const int64_t y0 = int64_t(by) * kBrickCells;
                    const int64_t yn = std::min<int64_t>(kBrickNodes, ny - y0);
                    if (Status s = volume.readBox(0, y0, z0, nx, yn, zn, slab.data()); !s.ok()) {
                        status[w] = s;
                        stop = true;
                        break;
                    }
                    const size_t n = size_t(nx * yn * zn);
                    if constexpr (std::is_same_v<T, float>) {
                        for (size_t i = 0; i < n; ++i) {
                            const float x = slab[i];
                            if (!std::isfinite(x)) {
                                saw_nonfinite[w] = 1;
                                continue;
                            }
                            lo[w] = std::min(lo[w], double(x));
                            hi[w] = std::max(hi[w], double(x));
                        }
                    } else {
                        if (!toIntegers(slab.data(), n, vmin, vmax, &ints[w])) {
                            misfit[w] = 1;
                            stop = true;
                            break;
                        }
                    }
                    for (int32_t bx = 0; bx < v.bricks[0]; ++bx) {
                        const size_t index = v.brickIndex(bx, by, bz);
                        T* const first = const_cast<T*>(v.brick<T>(index));
                        T* dst = first;
                        const int64_t x0 = int64_t(bx) * kBrickCells;
                        const bool inner = x0 + kBrickNodes <= nx;  // no node past the grid in x
                        for (int lz = 0; lz < kBrickNodes; ++lz) {
                            const int64_t z = std::min<int64_t>(lz, zn - 1);
                            for (int ly = 0; ly < kBrickNodes; ++ly) {
                                const int64_t y = std::min<int64_t>(ly, yn - 1);
                                const size_t row = size_t((z * yn + y) * nx);
                                if constexpr (std::is_same_v<T, float>) {
                                    copyRow(slab.data() + row, x0, nx, inner, dst);
                                } else {
                                    copyRow(ints[w].data() + row, x0, nx, inner, dst);
                                }
                                dst += kBrickNodes;
                            }
                        }
                        std::fill(first + kBrickNodes * kBrickNodes * kBrickNodes, first + kBrickStride<T>, T(0));
                        if constexpr (!std::is_same_v<T, float>) {
                            // Min-max of the 9^3 integers: a reduction the compiler vectorizes.
                            T mn = std::numeric_limits<T>::max(), mx = 0;
                            for (int i = 0; i < kBrickNodes * kBrickNodes * kBrickNodes; ++i) {
                                mn = std::min(mn, first[i]);
                                mx = std::max(mx, first[i]);
                            }
                            v.brick_min[index] = float(double(mn) * v.to_table);
                            v.brick_max[index] = float(double(mx) * v.to_table);
                        }
                    }
                }
            }
        };
        std::vector<std::thread> pool;
        for (unsigned w = 1; w < workers; ++w) pool.emplace_back(copy_rows, w);
        copy_rows(0u);
        for (auto& t : pool) t.join();
        for (const Status& s : status)
            if (!s.ok()) return s;
        *fits = std::find(misfit.begin(), misfit.end(), 1) == misfit.end();
        *lo_out = *std::min_element(lo.begin(), lo.end());
        *hi_out = *std::max_element(hi.begin(), hi.end());
        *nonfinite_out = std::find(saw_nonfinite.begin(), saw_nonfinite.end(), 1) != saw_nonfinite.end();
        return Status::success();
    }
};

}  // namespace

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
    // Cap before allocating: the bricked copy is ~1.4x the voxels (1, 2 or 4 bytes each).
    const uint64_t kMaxValues = uint64_t(1) << 40;
    if (brick_count > kMaxValues / kBrickValues) return Status::error(where + "too large for the ray caster");
    try {
        v.brick_min.assign(size_t(brick_count), 0.0f);
        v.brick_max.assign(size_t(brick_count), 0.0f);
    } catch (const std::bad_alloc&) {
        return Status::error(where + "out of memory for the brick min-max tables");
    }

    const int64_t nx = info.dims[0];
    const unsigned workers = std::max(1u, std::min(threads, unsigned(v.bricks[2])));
    std::vector<std::vector<float>> slabs(workers);
    try {
        for (auto& s : slabs) s.resize(size_t(nx) * kBrickNodes * kBrickNodes);
    } catch (const std::bad_alloc&) {
        return Status::error(where + "out of memory for the read buffers");
    }
    const std::string what =
        "the ray caster's bricks of " + (info.source.empty() ? std::string("a volume") : info.source);
    double lo = 0, hi = 0;
    bool nonfinite = false, fits = false;
    // Integer bricks, the narrowest that holds the stated range.
    auto integer = [&](auto tag, BrickType type, bool* filled) -> Status {
        using T = decltype(tag);
        *filled = false;
        v.type = type;
        v.value_min = info.value_min;
        v.value_max = info.value_max;
        v.to_table = v.value_max > v.value_min ? double(table_size - 1) / (v.value_max - v.value_min) : 0.0;
        v.scale = float(v.to_table);
        if (Status s = ScratchBuffer::create(brick_count * kBrickStride<T> * sizeof(T), what, &v.storage); !s.ok())
            return s;
        Filler<T> filler{volume, v, workers, slabs};
        if (Status s = filler.run(&fits, &lo, &hi, &nonfinite); !s.ok()) return s;
        if (fits) {
            v.storage.doneWriting();
            *filled = true;
            return Status::success();
        }
        v.storage = ScratchBuffer();  // the stated range was wrong: store floats instead
        return Status::success();
    };
    if (fitsInteger(info, 65535.0)) {
        bool filled = false;
        const Status s = fitsInteger(info, 255.0) ? integer(uint8_t{}, BrickType::UInt8, &filled)
                                                  : integer(uint16_t{}, BrickType::UInt16, &filled);
        if (!s.ok() || filled) return s;
    }
    v.type = BrickType::Float;
    v.scale = 1.0f;
    if (Status s = ScratchBuffer::create(brick_count * kBrickValues * sizeof(float), what, &v.storage); !s.ok())
        return s;
    Filler<float> filler{volume, v, workers, slabs};
    if (Status s = filler.run(&fits, &lo, &hi, &nonfinite); !s.ok()) return s;

    double vmin = lo, vmax = hi;
    if (!(vmin <= vmax)) vmin = vmax = 0.0;  // every value non-finite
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
                float* d = const_cast<float*>(v.brick<float>(b));
                float mn = std::numeric_limits<float>::infinity(), mx = -mn;
                for (int i = 0; i < kBrickNodes * kBrickNodes * kBrickNodes; ++i) {
                    const float x = d[i];
                    const float u = (nonfinite && !std::isfinite(x)) ? 0.0f : float((double(x) - vmin) * v.to_table);
                    d[i] = u;
                    mn = std::min(mn, u);
                    mx = std::max(mx, u);
                }
                v.brick_min[b] = mn;
                v.brick_max[b] = mx;
            }
        }
    };
    std::vector<std::thread> pool;
    for (unsigned w = 1; w < workers; ++w) pool.emplace_back(map_bricks, w);
    map_bricks(0u);
    for (auto& t : pool) t.join();
    v.storage.doneWriting();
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
