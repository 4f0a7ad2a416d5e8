// ibvr/baker/keyviews.h: the proxy's depth seen by a key camera, and key views interpolated from
// ray slices at that depth.
//
// Rasteriser: half-space, pixel centres exactly as formats/camera.h (pixel (i, j), j from the top,
// samples (i + 0.5, j + 0.5)), top-left fill rule with edge functions evaluated in a canonical
// vertex order, so two triangles sharing an edge cover every pixel on it exactly once (a closed
// proxy shows no cracks). Depth is image-aligned: z = dot(P - eye, N), the ray-slice convention,
// interpolated perspective-correctly (1/z linear in screen space); triangles are clipped against a
// near plane, so a proxy reaching behind the eye is handled. The nearest surface wins (smallest z).
#pragma once

#include <ibvr/baker/mesh.h>
#include <ibvr/formats/camera.h>
#include <ibvr/formats/rayslices.h>

#include <cstdint>
#include <functional>
#include <limits>
#include <string>
#include <vector>

namespace ibvr::baker {

struct DepthBuffer {
    uint32_t width = 0, height = 0;
    std::vector<float> depth;        // +inf where no triangle covers the pixel centre
    std::vector<uint32_t> triangle;  // front-most triangle, UINT32_MAX where uncovered
    // Nearest depth at which the ray crosses a clip plane into clipped-away space; the planes are
    // recovered from the kFaceCap faces. +inf where it does not; empty when the mesh has no caps.
    std::vector<float> cap_exit;
    bool covered(uint32_t i, uint32_t j) const { return triangle[size_t(j) * width + i] != UINT32_MAX; }
};

void rasteriseDepth(const formats::Camera& camera, const Mesh& mesh, DepthBuffer* out);

// How key views treat the depth between slices.
//  - Faces with kFaceOuter (the space in front of them holds nothing visible): the integral from
//    any depth in front of the face equals the integral from the face, so the slice in front of the
//    proxy depth (d_k <= d) IS the exact value: it is used as is.
//  - Other faces (clip caps, user meshes): premultiplied linear interpolation between the slices
//    that bracket d, weight (d - d_k) / (d_{k+1} - d_k).
//  - Before the first slice: slice 0 (the integral cannot gain anything in front of the box).
//  - Behind the last slice: the last slice. The alternative, transparent, would erase every pixel
//    whose proxy point lies in the last slab although matter lies behind it; the last slice only
//    adds what lies between its plane and the proxy, which for an outer face is nothing.
//  - Where the ray crosses a clip plane into clipped-away space (DepthBuffer::cap_exit), everything
//    behind that point is clipped away, yet every slice still holds it. With S(d_front) = F and the slice value
//    at the exit B (same interpolation; past the last slice it fades to transparent one slab later),
//    F = C + T B for the kept segment's colour C and transmittance T, so T = (1 - F.a) / (1 - B.a)
//    and C = F - T B. Where B is opaque (1 - B.a <= 1e-3) alpha cannot separate them: F and B
//    agreeing to 4/255 means nothing kept lies in between (transparent), otherwise F stands.
//    With front slices (raycast.h; Fr(d) interpolated like S, past the last slice growing to the
//    whole ray one slab later), the kept segment is Fr(exit) without Fr(d) in front of it:
//    T = (1 - Fr(exit).a) / (1 - Fr(d).a), C = (Fr(exit) - Fr(d)) / (1 - Fr(d).a), well conditioned
//    because nothing visible lies in front of the proxy. That is used unless 1 - Fr(d).a is smaller
//    than 1 - B.a.
//  - With a single slice the key view is that slice masked by the proxy.
//  - Pixels the proxy does not cover are transparent.
struct KeyViewParams {
    bool exact_outer_faces = true;  // false: interpolate everywhere (the paper's rule, for comparison)
    // The keyviews stage (buildKeyViewDir) computes and writes the content depth when the slices
    // have fronts; false skips it (and reads only the fronts clip caps need).
    bool content_depth = true;
};

// `slices` premultiplied, all camera.width x camera.height, depths strictly increasing: one per
// depth, or one per depth followed by the front slices (2 K images).
// With front slices and `content_depth`, also the content depth per pixel (0: none; cleared
// without front slices), along N like the slices; it tells the runtime where along the eye ray the
// pixel's content lies (SPEC §6.6 depth plane):
//  - on a kFaceOuter face whose ray leaves no kept half-space (no cap exit): the box content depth
//    (boxContentDepth; `box_depth` when given, else computed from `slices`), or d where that lies
//    in front of the proxy's depth d. Nothing visible lies in front of such a face, so this is
//    where Fr reaches half of what it gains behind d, without reading the front slices behind d;
//  - elsewhere (caps, user meshes, rays that exit through a cap): where Fr's alpha, accumulated
//    from d, reaches half of what it gains up to the cap exit (or one slab past the last slice).
formats::Status composeKeyView(const DepthBuffer& depth, const Mesh& mesh, const std::vector<double>& depths,
                               const std::vector<const formats::ImageRGBA*>& slices, const KeyViewParams& params,
                               formats::ImageRGBA* out, std::vector<float>* content_depth = nullptr,
                               const std::vector<float>* box_depth = nullptr);

// The box content depth of a view (RAYSLICES.md §2.2, `content_depth`), from its K slices and K
// front slices (`slices`, 2 K images; else `out` is cleared): per pixel, where the front alpha
// from the box, piecewise linear through (d_k, Fr_k.a) and one slab past the last plane the whole
// ray's alpha, reaches half of the whole ray's; 0 where the whole ray's alpha is at most 1e-3.
// `png_bits` 8 or 16 computes it from the alphas a PNG of that depth gives back (the `slices`
// stage, so that keyviews finds what it would compute from the files); 0 takes them as they are.
void boxContentDepth(const std::vector<double>& depths, const std::vector<const formats::ImageRGBA*>& slices,
                     int png_bits, std::vector<float>* out);

// Which slices composeKeyView reads for this depth buffer (slice k is used when some covered pixel
// samples it): the others need not be decoded. With outer faces only the slice in front of each
// pixel's depth is read; a view the proxy misses uses none.
// With `fronts` the result has 2 K entries, the front slices after the slices (the content depth
// reads every front slice between a pixel's depth and its end; without params.content_depth only
// clip caps read fronts).
// `box_depth_given`: composeKeyViewSamples will get the box content depth (a slice set's
// content_depth file), so its inputs (all front slices and the last slice) need not be read.
std::vector<bool> slicesUsed(const DepthBuffer& depth, const Mesh& mesh, const std::vector<double>& depths,
                             const KeyViewParams& params, bool fronts = false, bool box_depth_given = false);

// composeKeyView from PNG samples (straight alpha, converted per used pixel): bit for bit the
// result of composeKeyView on the slices readPngRGBA gives. A null slice is one that was not read;
// an error if it is used (see slicesUsed).
formats::Status composeKeyViewSamples(const DepthBuffer& depth, const Mesh& mesh, const std::vector<double>& depths,
                                      const std::vector<const formats::PngSamples*>& slices,
                                      const KeyViewParams& params, formats::ImageRGBA* out,
                                      std::vector<float>* content_depth = nullptr,
                                      const std::vector<float>* box_depth = nullptr);

// The whole keyviews stage over a ray-slice directory (threads over views, deterministic output):
// per view rasterises `proxy`, reads the PNG slices it uses (slicesUsed; unused ones are not
// opened), composes and writes DIR/view_NNNN.png (fast zlib), then DIR/keyviews.json (the slice
// set's provenance, for pack) and, last, DIR/views.json (cameras). `progress(done, total)` is serialised.
struct KeyViewStageStats {
    uint32_t views = 0;
    uint64_t slices_read = 0, slices_skipped = 0;
    double seconds_read = 0, seconds_compose = 0, seconds_write = 0;  // summed over threads (compose: + raster)
};
// The keyviews stage's metadata (DIR/keyviews.json "metadata", and what the one-shot bake records
// for the same slices): the slice set's provenance carried forward.
std::string keyviewsMetadata(const std::string& slices_metadata);
// Writes DIR/keyviews.json (atomic) next to views.json.
formats::Status writeKeyViewsMetadata(const std::string& dir, const std::string& slices_metadata);

formats::Status buildKeyViewDir(const std::string& slice_dir, const Mesh& proxy, const std::string& out_dir,
                                unsigned threads, const KeyViewParams& params,
                                const std::function<void(uint64_t, uint64_t)>& progress, KeyViewStageStats* stats);

}  // namespace ibvr::baker
