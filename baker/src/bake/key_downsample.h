// baker/src/bake/key_downsample.h: how the bake brings a supersampled key view down to its stored
// size (BakeParams::supersample, BakeParams::downsample): a box filter, or the least-squares fit
// for bilinear lookups. Internal to the baker (bake.cpp; tests/baker/test_bake.cpp).
#pragma once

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

}  // namespace ibvr::baker
