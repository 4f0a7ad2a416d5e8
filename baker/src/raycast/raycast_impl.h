// baker/src/raycast/raycast_impl.h: the ray caster's implementation class, shared by its two
// sources (private to the baker): raycast.cpp prepares the volume and drives the tiles and threads
// of a render, raycast_walk.cpp integrates one ray (the brick walk, the per-sample kernels, the
// slice segments). ibvr/baker/raycast.h says what the images mean; raycast.cpp's header says how.
#pragma once

#include "raycast_bricks.h"
#include "raycast_simd.h"

#include <ibvr/baker/raycast.h>

#include <hwy/aligned_allocator.h>

#include <array>
#include <cstdint>
#include <functional>
#include <limits>
#include <vector>

namespace ibvr::baker::detail {

inline constexpr double kInf = std::numeric_limits<double>::infinity();

// front over back
inline Accum over(const Accum& front, const Accum& back) {
    Accum r;
    for (int k = 0; k < 3; ++k) r.c[k] = front.c[k] + front.t * back.c[k];
    r.t = front.t * back.t;
    return r;
}

enum class Classify { Table, Exact };

class RayCasterImpl final : public RayCaster {
public:
    Status init(const Volume& volume, const TransferFunction& tf, const RenderParams& params);
    Status renderTruth(const formats::Camera& camera, formats::ImageRGBA* out, RenderStats* stats) override;
    Status renderSlices(const formats::Camera& camera, const std::vector<double>& depths,
                        std::vector<formats::ImageRGBA>* out, RenderStats* stats,
                        std::vector<formats::ImageRGBA>* fronts) override;
    double step() const override { return m_step; }
    uint64_t brickBytes() const override { return m_vol.storage.size(); }
    bool bricksInScratchFile() const override { return m_vol.storage.fileBacked(); }
    void setProgress(std::function<void(uint64_t, uint64_t)> progress) override {
        m_params.progress = std::move(progress);
    }

private:
    struct Ray {
        double o[3], d[3];               // world, |d| = 1
        double ov[3], dv[3], inv_dv[3];  // voxel coordinates
        double anchor = 0;               // t of lattice sample 0 (box entry, or 0 inside the box)
        double t0 = 0, t1 = 0;           // kept interval (box, t >= 0, clip planes)
        int64_t j_end = 0;               // lattice samples j < j_end lie in [anchor, t1)
    };
    // A render thread's per-pixel scratch, in one block whose arrays sit on cache lines of their
    // own: small blocks that two threads allocate from one heap arena can lie side by side, and
    // the scratch every pixel writes then bounced one line between the cores (a render was 10 %
    // slower or not depending on the heap's layout, e.g. on the length of the paths given).
    class PixelScratch {
    public:
        PixelScratch(size_t slices, size_t pixels);
        PixelScratch(const PixelScratch&) = delete;
        PixelScratch& operator=(const PixelScratch&) = delete;
        double* bound = nullptr;   // per slice: where its integral starts
        int64_t* first = nullptr;  // per slice: first lattice sample at or after bound; then the ray's end
        int64_t* cut = nullptr;    // per slice and the end: where march's segments start
        Accum* head = nullptr;     // per slice
        Accum* segment = nullptr;  // per slice
        float* px = nullptr;       // RGBA of `pixels` pixels (a tile in each image)

    private:
        std::vector<unsigned char> m_block;
    };

    bool setupRay(const double o[3], const double d[3], Ray* r) const;
    int64_t firstLatticeAtOrAfter(const Ray& r, double t) const;
    // The ray as the sample kernels see it.
    detail::RunParams runParams(const Ray& r) const;
    // Composites lattice samples [cuts[k], cuts[k + 1]) of the ray into accs[k], each segment from
    // its own start, for k < segments (cuts non-decreasing): one walk over the bricks for all of
    // them (a slice set's segments), taken up again past each segment that turns opaque.
    template <typename T, Classify kMode, bool kShade>
    void march(const Ray& r, const detail::RunParams& p, const int64_t* cuts, size_t segments, Accum* accs,
               uint64_t* samples) const;
    // One walk of march from lattice sample ja, with *cur the segment holding ja: true when it
    // reached the last segment's end, false when segment *cur turned opaque.
    template <typename T, Classify kMode, bool kShade>
    bool marchFrom(const Ray& r, const detail::RunParams& p, const T* storage, int64_t ja, const int64_t* cuts,
                   size_t segments, size_t* cur, Accum* accs, uint64_t* count) const;
    // Composites lattice samples j .. j + n - 1 (the bricks they read: samplePosition in
    // raycast_kernel.h) into acc (colour c, transmittance t), stopping early below the
    // termination threshold; returns how many were taken. The scalar kernel, for shading and exact
    // classification (compositeStretch runs the rest in SIMD).
    template <typename T, Classify kMode, bool kShade>
    int compositeRun(const Ray& r, const detail::RunParams& p, const T* storage, int64_t j, int n, Accum* acc) const;
    // Lattice samples j .. j + n - 1, each into the segment of march's cuts that holds it, from
    // segment *cur on (detail::compositeRunCut's contract); returns how many were taken.
    template <typename T, Classify kMode, bool kShade>
    int compositeStretch(const Ray& r, const detail::RunParams& p, const T* storage, int64_t j, int n,
                         const int64_t* cuts, size_t* cur, Accum* accs) const;
    template <Classify kMode, bool kShade>
    void classifyAt(const Ray& r, const double p[3], float u, float e[4]) const;
    void partialSample(const Ray& r, double t, double weight, Accum* acc, uint64_t* samples) const;
    void shade(const Ray& r, const double p[3], float e[4]) const;
    // shade() for a sample at brick-local (x, y, z) of brick b: the gradient's fetches that stay in
    // the brick read it directly (the same values BrickedVolume::sample gives there), the others
    // through sample().
    template <typename T>
    void shadeInBrick(const Ray& r, const int32_t b[3], const T* brick, float x, float y, float z, float e[4]) const;
    // Writes slice k at out + k * out_stride; with `fronts`, front slice k at out + (K + k) * out_stride.
    void integrate(const Ray& r, const std::vector<std::array<double, 4>>& planes, bool fronts, PixelScratch* s,
                   float* out, size_t out_stride, uint64_t* samples) const;
    // K images (K = depths->size(), or 1 for truth), then with `fronts` K front slices.
    Status render(const formats::Camera& camera, const std::vector<double>* depths, bool fronts,
                  std::vector<formats::ImageRGBA>* out, RenderStats* stats);

    BrickedVolume m_vol;
    ClassificationTable m_table;
    // The table as the SIMD loop reads it: per entry its RGBA and the difference to the next
    // entry's (8 floats; the differences are the subtractions classify() makes, so exact).
    // 64-byte aligned, so that no 32-byte entry straddles two cache lines: with the vector's own
    // alignment (16 bytes) half of them did, depending on the heap, and a render took 10 % longer.
    hwy::AlignedFreeUniquePtr<float[]> m_lerp_table;
    TransferFunction m_tf;
    RenderParams m_params;
    std::vector<uint8_t> m_skip;  // per brick: 1 = transparent, skip it
    // Per brick: the chessboard distance (in bricks, at most 255) to the nearest brick that is not
    // skipped; from a brick at distance d the walk leaps over the (2d - 1)^3 bricks around it.
    std::vector<uint8_t> m_dist;
    double m_step = 0;
    double m_inv_step = 0;  // a first guess of lattice indices (firstLatticeAtOrAfter corrects it)
    double m_flat = 0;      // ShadingParams::flat_gradient's g0 in table coordinates per world unit
    double m_box_min[3], m_box_max[3], m_origin[3], m_spacing[3];
    unsigned m_threads = 1;
    float m_eps = 0;
};

}  // namespace ibvr::baker::detail
