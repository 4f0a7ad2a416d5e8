// runtime/src/view_buckets.h: the view-count buckets: a triangle blending n views is drawn by the
// program of the smallest bucket that holds n. No GL: the frame builder sorts triangles into the
// buckets, the shaders build one program per bucket.
#pragma once

#include "ulr.h"

#include <cstdint>

namespace ibvr::runtime {

// Programs by the number of views a triangle blends (MAX_VIEWS of the shaders): a triangle is drawn
// by the smallest that holds its view count. Most triangles blend only their corners' common 3
// views, some 4, few more, and llvmpipe interpolates every varying of every fragment whether the
// shader reads it or not, so one 9-view program for all is much slower (docs/benchmarks.md,
// "Programs by view count"). 9 is the most with 3 views per vertex, 12 with 4 (the default). The last
// bucket must be kMaxViewsPerTriangle.
inline constexpr uint32_t kViewBuckets[] = {3, 4, 6, 9, kMaxViewsPerTriangle};
inline constexpr uint32_t kBucketCount = uint32_t(sizeof(kViewBuckets) / sizeof(kViewBuckets[0]));
static_assert(kViewBuckets[kBucketCount - 1] == kMaxViewsPerTriangle, "the last bucket holds every triangle");

// The bucket of a triangle blending `count` <= kMaxViewsPerTriangle views.
inline uint32_t bucketOf(uint32_t count) {
    uint32_t b = 0;
    while (kViewBuckets[b] < count) ++b;
    return b;
}

}  // namespace ibvr::runtime
