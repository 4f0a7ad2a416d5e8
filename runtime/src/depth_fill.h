// runtime/src/depth_fill.h: fills the empty texels of a key view's depth slot before upload, so that
// the depth-corrected lookup can walk across them (shaders.cpp, kDepthFragmentShader).
//
// Why: a key-view texel that shows nothing has no depth. A walk that stopped on such a texel would
// sample the key view where it stood, which is wherever the novel ray met the proxy: near the key
// view's silhouette, and wherever the proxy lies well in front of the content, that sample is
// misregistered against the other views' samples, and their blend is blurred and too wide. With the
// content's depth carried outwards, the walk goes on to the depth the content has at its edge: a
// ray that meets content there lands on it, and one that misses lands beside it, on transparent
// texels, in every view alike. Carrying the farthest neighbouring depth scored better than the
// nearest or the mean, and filling every empty texel better than a band a few texels wide
// (docs/benchmarks.md, "Filling texels without depth").
#pragma once

#include <cstdint>

namespace ibvr::runtime {

// Gives every texel of the w x h grid `codes` that holds no code (0) one. The grid is cut into
// blocks of 2 x 2 texels (the resolution of depth planes stored with depth scale 2, formats/SPEC.md
// §6.6), each holding the largest code of its texels. Ring by ring outwards from the blocks that
// hold one, each block without a code takes the largest code among its 8 neighbours that held one
// before its ring; then each texel without a code takes its block's. Codes grow with depth: the
// asset's 8-bit codes (what the runtime uploads), or halves in (0, 1] compared as their bit
// patterns (which order as their values). `scratch` holds w * h entries. Returns the number of
// rings; a grid without codes stays as it is (0 rings), as does one with a side of 2^15 texels or
// more (larger than any GL texture a slot can be).
uint32_t fillEmptyDepthCodes(uint8_t* codes, uint32_t w, uint32_t h, uint32_t* scratch);
uint32_t fillEmptyDepthCodes(uint16_t* codes, uint32_t w, uint32_t h, uint32_t* scratch);

}  // namespace ibvr::runtime
