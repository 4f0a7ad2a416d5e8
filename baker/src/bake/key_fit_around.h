// baker/src/bake/key_fit_around.h: fitted key views fitted for the cameras around them too
// (BakeParams::fit_around, `bake --fit-around`) and at their texel centres (BakeParams::fit_centres,
// `bake --fit-centres`). Internal to the baker (bake.cpp; tests/baker/test_fit_around.cpp).
//
// `--downsample fit` makes each key view the best stored image for bilinear lookups from its own
// camera at every sub-pixel phase. The light field looks it up from cameras up to the midway
// distance to its neighbours, through its depth plane, where layered translucent content it holds
// at one depth per texel shows parallax. Fitting the texels also to renders from a few cameras
// around the key camera, each render's pixel compared with the lookup where its ray meets the
// depth plane, lets the blend between key views register better on CT-like scans, and costs the
// precise ones a little (docs/benchmarks.md, "Key views fitted for the cameras around them, in the
// bake").
//
// A fitted key view matches its finer render at every sub-pixel phase but none exactly: at its own
// camera it is not the point-sampled image a key view without supersampling is, and the cameras
// near it, which look it up close to its texel centres, see that. Fitting the texel centres too, to
// the key camera's point-sampled render, takes most of that back.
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

// What refitKeyView fits a key view to beside the key camera's finer render.
struct KeyRefit {
    // BakeParams::fit_centres: the key camera's render at the key size, point-sampled (the key
    // view a bake without supersampling stores), compared with the texels at their centres, where
    // a lookup from the key camera itself reads them (weight kFitCentresShare n^2 per texel).
    const formats::ImageRGBA* centres = nullptr;
    // BakeParams::fit_around: renders at the key size from around_cameras (fitAroundCameras), each
    // pixel compared with the lookup at the point where its ray first reaches the depth that
    // `depth` (w x h, along the key camera's N; 0: none) holds under it, found in steps of a 254th
    // of the plane's depth range as the asset stores it (weight kFitAroundShare n^2 / (count of
    // around images) each). Ignored without a depth.
    const std::vector<formats::Camera>* around_cameras = nullptr;
    const std::vector<formats::ImageRGBA>* around = nullptr;
    const std::vector<float>* depth = nullptr;
};

// What the centres weigh against the key camera's finer render, per texel: kFitCentresShare times
// the weight of its n^2 pixels there (the smaller of the two shares docs/benchmarks.md tried, "Key
// views fitted at their centres too").
constexpr double kFitCentresShare = 0.125;

// Fits `key` (w x h premultiplied RGBA, as fitKeyView left it: the start and, for texels no sample
// reaches, the answer) in least squares to the bilinear lookups (edge texels clamped) of `fine`, n
// times the size, at its pixel centres (weight 1 each; fitKeyView's problem), and of what `extra`
// holds. The normal equations (nine neighbours per texel) are solved by conjugate gradients from
// `key`. The walks of the around renders run on up to `threads` threads (0: all cores), one render
// each; the result is the same for any count. Nothing changes when `extra` holds nothing usable.
void refitKeyView(const formats::Camera& key_camera, const formats::ImageRGBA& fine, uint32_t n, const KeyRefit& extra,
                  unsigned threads, formats::ImageRGBA* key);

}  // namespace ibvr::baker
