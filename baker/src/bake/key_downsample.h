// baker/src/bake/key_downsample.h: how the bake brings a supersampled key view down to its stored
// size (BakeParams::supersample, BakeParams::downsample): a box filter, or the least-squares fit
// for bilinear lookups. Internal to the baker (bake.cpp; tests/baker/test_bake.cpp).
#pragma once

#include <ibvr/formats/asset.h>
#include <ibvr/formats/rayslices.h>

#include <cstdint>
#include <vector>

namespace ibvr::baker {

// The key view whose bilinear interpolation best matches `image` (premultiplied RGBA, n times the
// size in each axis) in least squares: texel t of the result sits at the centre of image pixels
// [n t, n t + n), and each image pixel is compared with the bilinear interpolation of the result at
// its centre (edge texels clamped, as a lookup clamps). The normal equations are separable and
// tridiagonal per axis, so the fit is exact (Thomas algorithm, rows then columns); values may leave
// [0, 1] (the undershoot beside an edge that a bilinear lookup smooths back). n >= 1 (1: a copy);
// the image's size must be a multiple of n.
formats::ImageRGBA fitKeyView(const formats::ImageRGBA& image, uint32_t n);

// A supersampled key view brought down to 1/n of its size: box-filtered (the mean of each n x n
// block's premultiplied RGBA) or, with `fit`, fitted for bilinear lookups (fitKeyView). Its depth
// plane (0: none), when given, takes per block the depth of the block's most opaque pixel that has
// one (the first in row order on a tie), as the asset's half-resolution planes do (SPEC §6.6); a
// fitted texel without opacity keeps no depth (as toKeyViewImage stores it).
void downsampleKeyView(uint32_t n, bool fit, formats::ImageRGBA* key, std::vector<float>* depth);

// `bake --quantize auto` (PackParams::colour_step kColourStepAuto): the coarsest colour step, 1 to
// kMaxAutoColourStep, whose rounding (formats::quantiseColour, as the writer applies it) adds at most
// kAutoColourShare of the stored view's own resampling error. Both are measured where a lookup sees
// them: at the centres of the finer render's pixels (`fine`, n times the stored size, n >= 2, the
// image the view was brought down from), through the bilinear interpolation of the stored texels
// (edge texels clamped). The resampling error is |U x - fine|^2 for the stored texels x; the
// rounding's is |U (x_q - x)|^2. A coarse CT, whose key views miss a lot between their texels,
// takes a coarse step; a precise MRI keeps every bit. `stored` is the key view as the bake stores
// it (cropped bytes, signed or not).
constexpr uint32_t kMaxAutoColourStep = 4;
constexpr double kAutoColourShare = 0.25;  // at most 10 log10(1.25) = 0.97 dB at the key camera
uint32_t chooseColourStep(const formats::ImageRGBA& fine, uint32_t n, const formats::KeyViewImage& stored);

}  // namespace ibvr::baker
