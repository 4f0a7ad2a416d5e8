// baker/src/bake/key_fit_around.h: fitted key views fitted for the cameras around them too
// (BakeParams::fit_around, `bake --fit-around`). Internal to the baker (bake.cpp;
// tests/baker/test_bake.cpp).
//
// `--downsample fit` makes each key view the best stored image for bilinear lookups from its own
// camera at every sub-pixel phase. The light field looks it up from cameras up to the midway
// distance to its neighbours, through its depth plane, where layered translucent content it holds
// at one depth per texel shows parallax. Fitting the texels also to renders from a few cameras
// around the key camera, each render's pixel compared with the lookup where its ray meets the
// depth plane, lets the blend between key views register better on CT-like scans, and costs the
// precise ones a little (docs/benchmarks.md, "Key views fitted for the cameras around them, in the
// bake").
#pragma once

#include <ibvr/formats/camera.h>
#include <ibvr/formats/rayslices.h>

#include <cstdint>
#include <vector>

namespace ibvr::baker {

// Cameras per key view (on a circle around it) and what they weigh together against the key
// camera's own render: kFitAroundShare times its weight (the best of the shares the experiment in
// docs/benchmarks.md tried).
constexpr uint32_t kFitAroundCameras = 8;
constexpr double kFitAroundShare = 0.4;
// The circle's angular radius as a fraction of the angle from the key camera to its nearest key
// camera: 1/sqrt(2), the distance of the centre of a square of four key cameras.
constexpr double kFitAroundRadius = 0.70710678118654752;

// The kFitAroundCameras cameras around key camera v: its camera (size, field of view, look-at
// point and up) with the eye turned about the look-at point by kFitAroundRadius times the angle to
// the nearest other camera (in direction from its look-at point), at azimuths (k + 1/2) 45° from
// the direction towards that neighbour, so that none is the centre of a square of key cameras.
// Empty when there is no other camera or the directions are degenerate.
std::vector<formats::Camera> fitAroundCameras(const std::vector<formats::Camera>& cameras, size_t v);

// Fits `key` (w x h premultiplied RGBA, as fitKeyView left it: the start and, for texels no sample
// reaches, the answer) in least squares to the bilinear lookups (edge texels clamped) of
//  - `fine`, n times the size, at its pixel centres (weight 1 each; fitKeyView's problem), and
//  - each around[i] (a render at the key size from around_cameras[i]): each pixel at the point
//    where its ray first reaches the depth that `depth` (w x h, along the key camera's N; 0: none)
//    holds under it, found in steps of a 254th of the plane's depth range as the asset stores it
//    (weight kFitAroundShare n^2 / (count of around images) each).
// The normal equations (nine neighbours per texel) are solved by conjugate gradients from `key`.
// The walks run on up to `threads` threads (0: all cores), one render each; the result is the same
// for any count. Nothing changes without a depth or without around images.
void fitKeyViewAround(const formats::Camera& key_camera, const formats::ImageRGBA& fine, uint32_t n,
                      const std::vector<formats::Camera>& around_cameras, const std::vector<formats::ImageRGBA>& around,
                      const std::vector<float>& depth, unsigned threads, formats::ImageRGBA* key);

}  // namespace ibvr::baker
