// ibvr/baker/raycast.h: the CPU emission-absorption ray caster that renders ground truth and ray
// slices (one pass along each ray yields every slice).
//
// Integration (docs/cli.md, "Conventions"): trilinear reconstruction, samples every `step` world units
// along each ray (default half the smallest voxel spacing), the first sample on the clip plane or
// box entry, opacity correction 1 - (1 - a)^(step/ref), no shading unless asked. Results are
// bit-identical for any thread count.
//
// Sampling, precisely (what every image of this renderer means):
// - The step is measured ALONG EACH RAY (as VTK does), not along the view direction N (miter's
//   -step). Every ray, perspective or orthographic, therefore integrates with the same step; miter
//   under-integrates off-axis rays by cos(theta), which at fov <= 30 is below the 8-bit floor.
// - Each ray carries a lattice of sample positions t_j = t_box + j*step, where t_box is where the
//   ray enters the volume's box (or 0 when the eye is inside it). A sample stands for the interval
//   [t_j, t_j + step) and is a left Riemann sum of point samples (no pre-integration).
// - Where a clip plane (or a ray-slice plane) cuts the ray after t_box, the first sample sits ON the
//   plane and stands for the shorter interval up to the next lattice point; the lattice continues
//   unchanged behind it. The last sample before the exit stands for the interval up to the exit.
//   A sample standing for w*step (0 < w <= 1) gets opacity 1 - (1 - a_step)^w, so every ray
//   integrates exactly its length inside the kept region.
// - Consequences: slice k of renderSlices equals renderTruth with the clip plane
//   slicePlane(camera, depths[k]) (same samples, same weights; up to float association, < 1e-6);
//   a slice whose plane lies before the box equals the full render; deeper slices never gain
//   opacity. Against miter (samples on planes near + k*step, full weights) the two Riemann sums
//   agree to second order in the step.
// - Early ray termination: a ray (a slice segment, for renderSlices) stops once its transmittance
//   drops below `termination_transmittance` (default 1e-4): the rest could add at most that much
//   to any channel, so results change by < 1e-4. Set it to 0 to integrate every sample.
// - Empty-space skipping: min-max bricks of 8^3 cells (incl. their shared face nodes) classified
//   through the lookup table; a brick is skipped only when every value trilinear interpolation can
//   produce inside it maps to zero opacity, so skipping never changes a single bit.
// - Classification: a dense table (default 4096 entries over the volume's value range) of the
//   opacity-corrected, premultiplied RGBA, linearly interpolated; `exact_classification`
//   evaluates the transfer function per sample instead (slow, for reference images and tests).
#pragma once

#include <ibvr/baker/transfer_function.h>
#include <ibvr/baker/volume.h>
#include <ibvr/formats/camera.h>
#include <ibvr/formats/rayslices.h>

#include <array>
#include <functional>
#include <memory>
#include <string>
#include <vector>

namespace ibvr::baker {

// Gradient (Phong) shading under a headlight, as VTK's and ParaView's volume mappers shade (docs/cli.md,
// "Shading", states the model exactly). Per sample of non-zero opacity, with C its premultiplied
// colour, a its opacity, g the central-difference gradient of the trilinear field one voxel apart
// along each axis in world units, n = g/|g|, and l = v = -(the ray's direction), two-sided:
//   shaded = C (ambient + diffuse |n.l|) + a specular |n.l|^specular_power
// (white light; the half vector of a headlight is l itself). Where |g| is near zero the normal is
// undefined and the sample keeps its unshaded colour C: below g0 = flat_gradient * (value range) /
// (smallest spacing) not shaded, above 2 g0 fully shaded, linear in between (no seam).
// Gradients read the whole field, not the clipped one, so a slice of a shaded view is the shaded
// truth clipped at its plane. Defaults are vtkVolumeProperty's.
struct ShadingParams {
    bool enabled = false;
    float ambient = 0.1f, diffuse = 0.7f, specular = 0.2f, specular_power = 10.0f;
    float flat_gradient = 1e-3f;
};

// The terms as the bake and the slice sets record them: a JSON object {"model": "headlight",
// "ambient", "diffuse", "specular", "specular_power", "flat_gradient"} as text.
std::string shadingToJson(const ShadingParams& shading);

struct RenderParams {
    double step = 0.0;                        // <= 0: half the smallest spacing
    unsigned threads = 0;                     // 0: all cores
    std::vector<std::array<double, 4>> clip;  // keep A x + B y + C z + D >= 0
    ShadingParams shading;                    // off by default
    // Progress callback: (done, total) work units; may be called from worker threads, serialised.
    std::function<void(uint64_t, uint64_t)> progress;

    // Stop a ray (or slice segment) when its transmittance falls below this (0: never).
    double termination_transmittance = 1e-4;
    // Skip min-max bricks whose values all map to zero opacity (never changes the result).
    bool empty_space_skipping = true;
    // Evaluate the transfer function per sample instead of the lookup table (reference mode).
    bool exact_classification = false;
    // Entries of the classification table over [value_min, value_max] (>= 2).
    uint32_t table_size = 4096;
};

struct RenderStats {
    uint64_t rays = 0;     // pixels rendered
    uint64_t samples = 0;  // samples evaluated (skipped empty space is not counted)
    double seconds = 0;    // wall time of the render call
};

// Prepared volume + TF (classification tables, min-max bricks for empty-space skipping, a
// cache-friendly layout). Build once, render many views. Render calls on one RayCaster must not
// overlap (each call uses all `threads` itself).
class RayCaster {
public:
    // Errors: empty or degenerate volume (fewer than 2 samples on an axis), bad step, bad TF
    // (no points, unit_distance <= 0), bad clip plane (zero normal), table_size < 2, shading terms
    // negative or not finite, out of memory.
    static Status create(const Volume& volume, const TransferFunction& tf, const RenderParams& params,
                         std::unique_ptr<RayCaster>* out);
    virtual ~RayCaster() = default;
    // Full integral for `camera` (premultiplied RGBA float). Both renders replace what `out` (and
    // `fronts`) held, reusing the memory of the images found there: a caller that renders view
    // after view into the same vectors touches no new memory.
    virtual Status renderTruth(const formats::Camera& camera, formats::ImageRGBA* out, RenderStats* stats) = 0;
    // Slice k = integral from the plane at depths[k] (along N from the eye) to the back; depths
    // strictly increasing. One pass per ray. With `fronts`, also front slice k = the integral from
    // the box (or eye) to the plane at depths[k], the rest of the ray: F_k over S_k is the full
    // render up to the one partial step on each plane that both count. Key views of clipped proxies
    // need them (keyviews.h): what lies in front of a clip plane cannot be told from S alone where
    // opaque matter lies behind it.
    virtual Status renderSlices(const formats::Camera& camera, const std::vector<double>& depths,
                                std::vector<formats::ImageRGBA>* out, RenderStats* stats,
                                std::vector<formats::ImageRGBA>* fronts = nullptr) = 0;
    // The step actually used (world units along each ray).
    virtual double step() const = 0;
    // The ray caster's copy of the volume (bricks of 8^3 cells with a one-node apron): its bytes,
    // 2 per node for integer data of at most 16 bits and 4 otherwise, and whether it lies in a
    // scratch file (ibvr/baker/scratch.h) rather than in memory.
    virtual uint64_t brickBytes() const = 0;
    virtual bool bricksInScratchFile() const = 0;
    // Replaces the progress callback given in RenderParams (for the following render calls).
    virtual void setProgress(std::function<void(uint64_t, uint64_t)> progress) = 0;
};

// The box's depth range [dmin, dmax] along N for `camera` (the extremes of the box corners' depths).
void depthRange(const VolumeInfo& volume, const formats::Camera& camera, double* dmin, double* dmax);
// d_k = dmin + k (dmax - dmin) / K, k = 0..K-1 (as miter_rayslices.sh -n K).
std::vector<double> evenSliceDepths(const VolumeInfo& volume, const formats::Camera& camera, int count);
// The clip plane (A, B, C, D) that keeps everything at depth >= `depth` along N from the eye; a
// truth render clipped by it equals the ray slice at `depth`.
std::array<double, 4> slicePlane(const formats::Camera& camera, double depth);
// Validates a camera for rendering (size 1..16384, finite, distinct eye/at, up not parallel to the
// view direction, fov in (0, 179)).
Status validateCamera(const formats::Camera& camera);

// Writes a premultiplied float image as a float32 little-endian .npy array (H x W x 4, row 0 =
// top) for reference comparisons; with `background` (RGB) the image is composited over it and
// written as H x W x 3. Atomic (temporary file + rename).
Status writeNpy(const std::string& path, const formats::ImageRGBA& image, const float* background = nullptr);

}  // namespace ibvr::baker
