// runtime/src/view_buckets.h: the view-count buckets: a triangle blending n views is drawn by the
// program of the smallest bucket that holds n. No GL: the frame builder sorts triangles into the
// buckets, the shaders build one program per bucket.
#pragma once

#include "ulr.h"

#include <cstdint>

namespace ibvr::runtime {

// Programs by the number of views a triangle blends (MAX_VIEWS of the shaders): a triangle is drawn
// by the smallest that holds its view count. Most triangles blend only their corners' common 3
// views, a quarter or so 4, few more (measured on the CT head and chest assets at 512^2: 50-91% of
// the fragments 3, 7-43% 4, under 8% 5 or more), and llvmpipe interpolates every varying of every
// fragment whether the shader reads it or not: one 9-view program for all made bench_runtime's
// synthetic 512^2 frame take 30-31 ms against 21 ms with the buckets. The last bucket must be
// kMaxViewsPerTriangle.
inline constexpr uint32_t kViewBuckets[] = {3, 4, 6, kMaxViewsPerTriangle};
inline constexpr uint32_t kBucketCount = uint32_t(sizeof(kViewBuckets) / sizeof(kViewBuckets[0]));
static_assert(kViewBuckets[kBucketCount - 1] == kMaxViewsPerTriangle, "the last bucket holds every triangle");

// The bucket of a triangle blending `count` <= kMaxViewsPerTriangle views.
inline uint32_t bucketOf(uint32_t count) {
    uint32_t b = 0;
    while (kViewBuckets[b] < count) ++b;
    return b;
}

} // namespace ibvr::runtime
