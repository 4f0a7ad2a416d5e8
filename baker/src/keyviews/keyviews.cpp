// baker/src/keyviews/keyviews.cpp: key views from ray slices at the proxy's depth (keyviews.h).
#include <ibvr/baker/keyviews.h>

#include <algorithm>
#include <cmath>
#include <type_traits>

namespace ibvr::baker {

using formats::ImageRGBA;

namespace {

// The checks composeKeyView makes; `size(k)` gives slice k's (width, height, float count) or, for a
// slice that was not read, nothing (it must then never be sampled; see slicesUsed). `count` is the
// number of images: one per depth, or two with front slices.
Status checkSlices(const DepthBuffer& depth, const std::vector<double>& depths, size_t count,
                   const std::function<bool(size_t, uint32_t*, uint32_t*, size_t*)>& size) {
    if (count == 0 || (count != depths.size() && count != 2 * depths.size()))
        return Status::error("key view: " + std::to_string(count) + " slices for " + std::to_string(depths.size()) +
                             " depths");
    const size_t n = size_t(depth.width) * depth.height;
    for (size_t k = 0; k < count; ++k) {
        uint32_t w = 0, h = 0;
        size_t floats = 0;
        if (size(k, &w, &h, &floats) && (w != depth.width || h != depth.height || floats != n * 4))
            return Status::error("key view: slice " + std::to_string(k) + " is " + std::to_string(w) + "x" +
                                 std::to_string(h) + ", the camera is " + std::to_string(depth.width) + "x" +
                                 std::to_string(depth.height));
        if (k > 0 && k < depths.size() && !(depths[k] > depths[k - 1]))
            return Status::error("key view: slice depths are not strictly increasing");
    }
    return Status::success();
}

// The key view, with `fetch(k, i, o)` giving pixel i of slice k premultiplied in o[4] (k < K: slice
// k; with `fronts`, K + k: front slice k). One body for slices in float (the one-shot bake) and PNG
// samples (the keyviews stage), so both give the same bits; slicesUsed runs it with a fetch that
// only records k.
// The slices of one view as functions of depth: S(d) (sample), F(d) (sampleFront) and the content
// depth, over `fetch(k, i, rgba)` (image k of pixel i: k < K slice k, K + k front slice k).
template <class Fetch>
struct SliceSampler {
    const std::vector<double>& depths;
    Fetch& fetch;
    size_t count;
    double slab;

    SliceSampler(const std::vector<double>& d, Fetch& f)
        : depths(d), fetch(f), count(d.size()), slab(d.size() > 1 ? d[d.size() - 1] - d[d.size() - 2] : 0.0) {}

    // S(d) from the slices: linear between the bracketing slices; slice 0 before the first; past
    // the last, `fade` says whether to fade to transparent one slab later (the volume's far end for
    // even slices) or to hold the last slice.
    void sample(size_t i, double d, bool front_slice, bool fade, float o[4]) const {
        const size_t k = size_t(std::upper_bound(depths.begin(), depths.end(), d) - depths.begin());
        if (k == 0 || (front_slice && k < count)) {
            fetch(k == 0 ? 0 : k - 1, i, o);
            return;
        }
        float a[4];
        fetch(k - 1, i, a);
        if (k == count) {
            const float keep = fade && slab > 0 ? float(std::max(0.0, 1.0 - (d - depths[count - 1]) / slab)) : 1.0f;
            for (int c = 0; c < 4; ++c) o[c] = a[c] * keep;
            return;
        }
        const float t = float((d - depths[k - 1]) / (depths[k] - depths[k - 1]));
        float b[4];
        fetch(k, i, b);
        for (int c = 0; c < 4; ++c) o[c] = a[c] + t * (b[c] - a[c]);
    }

    // F(d) from the front slices, the same way; past the last it grows to the whole ray (front over
    // slice of the last plane) one slab later.
    void sampleFront(size_t i, double d, bool front_slice, float o[4]) const {
        const size_t k = size_t(std::upper_bound(depths.begin(), depths.end(), d) - depths.begin());
        if (k == 0 || (front_slice && k < count)) {
            fetch(count + (k == 0 ? 0 : k - 1), i, o);
            return;
        }
        float a[4], b[4];
        fetch(count + k - 1, i, a);
        float t = 0;
        if (k == count) {
            float back[4];
            fetch(count - 1, i, back);
            for (int c = 0; c < 4; ++c) b[c] = a[c] + (1.0f - a[3]) * back[c];
            t = slab > 0 ? float(std::min(1.0, (d - depths[count - 1]) / slab)) : 1.0f;
        } else {
            fetch(count + k, i, b);
            t = float((d - depths[k - 1]) / (depths[k] - depths[k - 1]));
        }
        for (int c = 0; c < 4; ++c) o[c] = a[c] + t * (b[c] - a[c]);
    }

    // The content depth (keyviews.h): where Fr's alpha, from d on, reaches half of what it gains up
    // to `end`. Fr is piecewise linear between d, the planes and `end`; every plane in between is
    // fetched whatever the values, so slicesUsed sees the same reads.
    float contentDepth(size_t i, double d, double end, bool outer) const {
        float f[4];
        sampleFront(i, d, outer, f);
        const float a0 = f[3];
        sampleFront(i, end, false, f);
        const float a1 = f[3];
        const float target = a0 + 0.5f * (a1 - a0);
        double x0 = d, found = 0;
        float f0 = a0;
        bool done = !(a1 - a0 > 1e-3f);
        for (size_t k = size_t(std::upper_bound(depths.begin(), depths.end(), d) - depths.begin());; ++k) {
            const bool last = k >= count || !(depths[k] < end);
            const double x1 = last ? end : depths[k];
            float f1 = a1;
            if (!last) {
                fetch(count + k, i, f);
                f1 = f[3];
            }
            if (!done && f1 >= target) {
                found = f1 > f0 ? x0 + double((target - f0) / (f1 - f0)) * (x1 - x0) : x0;
                done = true;
            }
            if (last) break;
            x0 = x1;
            f0 = f1;
        }
        return float(std::max(found, 0.0));
    }
};

// Where the ray leaves the kept half-spaces at `exit` behind the proxy depth d: the kept segment
// [d, exit] in `o` (holding S(d) on entry), from the front slices when they are better conditioned
// (nothing visible lies in front of the proxy), else from S(d) and S(exit).
template <class Sampler>
void keptSegment(const Sampler& smp, size_t i, double d, double exit, bool outer, bool fronts, float o[4]) {
    float b[4];
    smp.sample(i, exit, false, true, b);
    const float denom = 1.0f - b[3];
    if (fronts) {
        float fa[4], fb[4];
        smp.sampleFront(i, d, outer, fa);
        smp.sampleFront(i, exit, false, fb);
        const float in_front = 1.0f - fa[3];
        if (in_front > 1e-3f && in_front >= denom) {
            const float trans = std::clamp((1.0f - fb[3]) / in_front, 0.0f, 1.0f);
            for (int c = 0; c < 3; ++c) o[c] = std::max(0.0f, (fb[c] - fa[c]) / in_front);
            o[3] = 1.0f - trans;
            return;
        }
    }
    if (!(denom > 1e-3f)) {
        // Opaque clipped-away matter behind: alpha cannot separate the kept part. Slices that agree
        // at the front and at the exit mean nothing kept lies between (transparent); otherwise the
        // kept part is itself (nearly) opaque and F stands.
        float diff = 0;
        for (int c = 0; c < 4; ++c) diff = std::max(diff, std::abs(o[c] - b[c]));
        if (diff < 4.0f / 255.0f)
            for (int c = 0; c < 4; ++c) o[c] = 0.0f;
        return;
    }
    const float trans = std::clamp((1.0f - o[3]) / denom, 0.0f, 1.0f);
    for (int c = 0; c < 3; ++c) o[c] = std::max(0.0f, o[c] - trans * b[c]);
    o[3] = 1.0f - trans;
}

template <class Fetch>
void composeWith(const DepthBuffer& depth, const Mesh& mesh, const std::vector<double>& depths, bool fronts,
                 const KeyViewParams& params, Fetch&& fetch, float* out, float* out_depth = nullptr,
                 const float* box_depth = nullptr) {
    const size_t n = size_t(depth.width) * depth.height;
    const size_t count = depths.size();
    const bool have_exit = depth.cap_exit.size() == n;
    const SliceSampler<std::remove_reference_t<Fetch>> smp(depths, fetch);
    const double far_end = count > 0 ? depths[count - 1] + smp.slab : 0.0;
    for (size_t i = 0; i < n; ++i) {
        const uint32_t tri = depth.triangle[i];
        if (tri == UINT32_MAX) continue;
        const double d = depth.depth[i];
        float* o = &out[i * 4];
        const bool outer = params.exact_outer_faces && (mesh.faceFlags(tri) & kFaceOuter);
        smp.sample(i, d, outer, false, o);
        const bool exits = have_exit && depth.cap_exit[i] > depth.depth[i] && std::isfinite(depth.cap_exit[i]);
        if (fronts && out_depth) {
            // An outer face with nothing visible in front and the whole ray behind it kept: the
            // content depth seen from the box (boxContentDepth), no front slice read. Otherwise
            // from the proxy's depth on, up to the exit.
            if (box_depth && !exits && (mesh.faceFlags(tri) & kFaceOuter))
                out_depth[i] = box_depth[i] > 0.0f ? std::max(box_depth[i], float(d)) : 0.0f;
            else
                out_depth[i] = smp.contentDepth(i, d, exits ? double(depth.cap_exit[i]) : std::max(far_end, d), outer);
        }
        if (exits) keptSegment(smp, i, d, depth.cap_exit[i], outer, fronts, o);
    }
}

// boxContentDepth with `alpha(k, i)` the alpha of pixel i of image k (k < K: slice k; K + k: front
// slice k). The front alpha is piecewise linear through (d_k, Fr_k) and, one slab past the last
// plane, the whole ray Fr_{K-1} + (1 - Fr_{K-1}) S_{K-1} (sampleFront's rule).
template <class Alpha>
void boxDepthWith(const std::vector<double>& depths, size_t n, Alpha&& alpha, float* out) {
    const size_t count = depths.size();
    const double slab = count > 1 ? depths[count - 1] - depths[count - 2] : 0.0;
    const double far_end = depths[count - 1] + slab;
    for (size_t i = 0; i < n; ++i) {
        const float last = alpha(2 * count - 1, i);
        const float whole = last + (1.0f - last) * alpha(count - 1, i);
        out[i] = 0.0f;
        if (!(whole > 1e-3f)) continue;
        const float target = 0.5f * whole;
        double x0 = depths[0];
        float f0 = alpha(count, i);
        if (f0 >= target) {
            out[i] = float(x0);
            continue;
        }
        for (size_t k = 1; k <= count; ++k) {
            const double x1 = k < count ? depths[k] : far_end;
            const float f1 = k < count ? alpha(count + k, i) : whole;
            if (f1 >= target) {
                out[i] = float(f1 > f0 ? x0 + double((target - f0) / (f1 - f0)) * (x1 - x0) : x0);
                break;
            }
            x0 = x1;
            f0 = f1;
        }
    }
}

// The box content depth composeWith gets: null without a depth output; else `given`, which must
// match the camera, or, without one, `compute(n, scratch)` into `scratch`.
template <class Compute>
Status boxDepthInput(const DepthBuffer& depth, const float* depth_out, const std::vector<float>* given,
                     Compute&& compute, std::vector<float>* scratch, const float** in) {
    *in = nullptr;
    if (!depth_out) return Status::success();
    const size_t n = size_t(depth.width) * depth.height;
    if (!given) {
        scratch->resize(n);
        compute(n, scratch->data());
        *in = scratch->data();
        return Status::success();
    }
    if (given->size() != n) return Status::error("key view: the box content depth does not match the camera's size");
    *in = given->data();
    return Status::success();
}

// Sizes the key view (transparent) and, when asked for, the content depth (zeros; empty without
// front slices, which it comes from). Returns where composeWith writes the depth, or null.
float* prepareOutputs(const DepthBuffer& depth, bool fronts, ImageRGBA* out, std::vector<float>* content_depth) {
    const size_t n = size_t(depth.width) * depth.height;
    out->width = depth.width;
    out->height = depth.height;
    out->rgba.assign(n * 4, 0.0f);
    if (!content_depth) return nullptr;
    content_depth->assign(fronts ? n : 0, 0.0f);
    return fronts ? content_depth->data() : nullptr;
}

}  // namespace

Status composeKeyView(const DepthBuffer& depth, const Mesh& mesh, const std::vector<double>& depths,
                      const std::vector<const ImageRGBA*>& slices, const KeyViewParams& params, ImageRGBA* out,
                      std::vector<float>* content_depth, const std::vector<float>* box_depth) {
    if (Status s = checkSlices(depth, depths, slices.size(),
                               [&](size_t k, uint32_t* w, uint32_t* h, size_t* floats) {
                                   *w = slices[k]->width;
                                   *h = slices[k]->height;
                                   *floats = slices[k]->rgba.size();
                                   return true;
                               });
        !s.ok())
        return s;
    const bool fronts = slices.size() == 2 * depths.size();
    float* depth_out = prepareOutputs(depth, fronts, out, content_depth);
    std::vector<float> box;
    const float* box_in = nullptr;
    if (Status s = boxDepthInput(
            depth, depth_out, box_depth,
            [&](size_t n, float* o) {
                boxDepthWith(
                    depths, n, [&](size_t k, size_t i) { return slices[k]->rgba[i * 4 + 3]; }, o);
            },
            &box, &box_in);
        !s.ok())
        return s;
    composeWith(
        depth, mesh, depths, fronts, params,
        [&](size_t k, size_t i, float o[4]) {
            const float* s = &slices[k]->rgba[i * 4];
            for (int c = 0; c < 4; ++c) o[c] = s[c];
        },
        out->rgba.data(), depth_out, box_in);
    return Status::success();
}

void boxContentDepth(const std::vector<double>& depths, const std::vector<const ImageRGBA*>& slices, int png_bits,
                     std::vector<float>* out) {
    const size_t count = depths.size();
    if (count == 0 || slices.size() != 2 * count) {
        out->clear();
        return;
    }
    const size_t n = slices[0]->rgba.size() / 4;
    out->resize(n);
    boxDepthWith(
        depths, n,
        [&](size_t k, size_t i) {
            const float a = slices[k]->rgba[i * 4 + 3];
            return png_bits ? formats::pngStoredAlpha(a, png_bits) : a;
        },
        out->data());
}

std::vector<bool> slicesUsed(const DepthBuffer& depth, const Mesh& mesh, const std::vector<double>& depths,
                             const KeyViewParams& params, bool fronts, bool box_depth_given) {
    std::vector<bool> used(fronts ? 2 * depths.size() : depths.size(), false);
    if (depths.empty()) return used;
    // Only the indices matter; the recorded values are zeros and the output is scratch.
    const size_t n = size_t(depth.width) * depth.height;
    std::vector<float> scratch(n * 4), scratch_depth, scratch_box;
    if (fronts && params.content_depth) {
        scratch_depth.resize(n);
        scratch_box.resize(n);
        if (!box_depth_given) {  // boxContentDepth's inputs: every front slice and the last slice
            for (size_t k = depths.size(); k < used.size(); ++k) used[k] = true;
            used[depths.size() - 1] = true;
        }
    }
    composeWith(
        depth, mesh, depths, fronts, params,
        [&](size_t k, size_t, float o[4]) {
            used[k] = true;
            for (int c = 0; c < 4; ++c) o[c] = 0.0f;
        },
        scratch.data(), scratch_depth.empty() ? nullptr : scratch_depth.data(),
        scratch_box.empty() ? nullptr : scratch_box.data());
    return used;
}

Status composeKeyViewSamples(const DepthBuffer& depth, const Mesh& mesh, const std::vector<double>& depths,
                             const std::vector<const formats::PngSamples*>& slices, const KeyViewParams& params,
                             ImageRGBA* out, std::vector<float>* content_depth, const std::vector<float>* box_depth) {
    if (Status s = checkSlices(depth, depths, slices.size(),
                               [&](size_t k, uint32_t* w, uint32_t* h, size_t* floats) {
                                   if (!slices[k]) return false;
                                   *w = slices[k]->width;
                                   *h = slices[k]->height;
                                   *floats =
                                       (slices[k]->bits == 8 ? slices[k]->rgba8.size() : slices[k]->rgba16.size());
                                   return true;
                               });
        !s.ok())
        return s;
    size_t missing = SIZE_MAX;
    const bool fronts = slices.size() == 2 * depths.size();
    float* depth_out = prepareOutputs(depth, fronts, out, content_depth);
    auto fetch = [&](size_t k, size_t i, float o[4]) {
        if (slices[k]) {
            slices[k]->premultiplied(i, o);
        } else {
            missing = std::min(missing, k);
            for (int c = 0; c < 4; ++c) o[c] = 0.0f;
        }
    };
    std::vector<float> box;
    const float* box_in = nullptr;
    if (Status s = boxDepthInput(
            depth, depth_out, box_depth,
            [&](size_t n, float* o) {
                boxDepthWith(
                    depths, n,
                    [&](size_t k, size_t i) {
                        float v[4];
                        fetch(k, i, v);
                        return v[3];
                    },
                    o);
            },
            &box, &box_in);
        !s.ok())
        return s;
    composeWith(depth, mesh, depths, fronts, params, fetch, out->rgba.data(), depth_out, box_in);
    if (missing != SIZE_MAX)
        return Status::error("key view: slice " + std::to_string(missing) + " is needed but was not read");
    return Status::success();
}

}  // namespace ibvr::baker
