// tests/runtime/deep_asset.h: a light field whose content lies behind its proxy, with depth planes
// that say where: the quad z = 0 as proxy (runtime_test_util.h's makeQuadAsset), the key views
// showing a smooth pattern on the plane z = -kDepth. Used by the depth-correction tests (closed
// forms) and by the tests of growing slot arrays (a depth slot copied wrongly changes the image).
#pragma once

#include "runtime_test_util.h"

#include <array>
#include <cmath>
#include <vector>

namespace ibvr::test {

constexpr double kDepth = 0.5;   // the content lies on z = -kDepth
constexpr double kPeriod = 0.6;  // of the pattern, world units

inline std::array<uint8_t, 4> patternAt(double x, double y) {
    return {uint8_t(std::lround(127.5 + 127.5 * std::sin(2 * M_PI * x / kPeriod))),
            uint8_t(std::lround(127.5 + 127.5 * std::cos(2 * M_PI * y / kPeriod))), 128, 255};
}

// Unit view direction of `c`.
inline std::array<double, 3> viewDir(const Camera& c) {
    std::array<double, 3> n = {c.at[0] - c.eye[0], c.at[1] - c.eye[1], c.at[2] - c.eye[2]};
    const double l = std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
    for (double& x : n) x /= l;
    return n;
}

// Where the key ray of `c` through proxy point `hit` meets z = -kDepth.
inline std::array<double, 3> behind(const Camera& c, const double hit[3]) {
    std::array<double, 3> d = viewDir(c);
    if (!c.isOrtho())
        for (int a = 0; a < 3; ++a) d[a] = hit[a] - c.eye[a];
    const double s = (-kDepth - hit[2]) / d[2];
    return {hit[0] + s * d[0], hit[1] + s * d[1], hit[2] + s * d[2]};
}

// The quad asset with the pattern on z = -kDepth, within |x|, |y| <= edge there (transparent and
// without depth beyond); views listed in `with_depth` (all when empty) get their depth planes.
inline ibvr::formats::AssetData makeDeepAsset(const std::vector<Camera>& cams, std::vector<bool> with_depth = {},
                                              int grid = 8, double edge = 1e9) {
    auto inside = [edge](const std::array<double, 3>& x) { return std::max(std::fabs(x[0]), std::fabs(x[1])) <= edge; };
    ibvr::formats::AssetData a =
        makeQuadAsset(cams,
                      [&](uint32_t view, const double hit[3]) {
                          const auto x = behind(cams[view], hit);
                          return inside(x) ? patternAt(x[0], x[1]) : std::array<uint8_t, 4>{0, 0, 0, 0};
                      },
                      {grid, true});
    if (with_depth.empty()) with_depth.assign(cams.size(), true);
    for (size_t k = 0; k < cams.size(); ++k) {
        if (!with_depth[k]) continue;
        const Camera& c = cams[k];
        ibvr::formats::KeyViewImage& img = a.key_views[k];
        const auto n = viewDir(c);
        img.depth.assign(size_t(img.crop_w) * img.crop_h, 0.0f);
        for (uint32_t j = 0; j < img.crop_h; ++j)
            for (uint32_t i = 0; i < img.crop_w; ++i) {
                double hit[3];
                if (!pixelHitsPlaneZ0(c, img.crop_x + i + 0.5, img.crop_y + j + 0.5, hit) || std::fabs(hit[0]) > 1 ||
                    std::fabs(hit[1]) > 1)
                    continue;
                const auto x = behind(c, hit);
                if (!inside(x)) continue;
                double z = 0;
                for (int q = 0; q < 3; ++q) z += (x[q] - c.eye[q]) * n[q];
                img.depth[size_t(j) * img.crop_w + i] = float(z);
            }
    }
    return a;
}

inline ibvr::formats::AssetData withoutDepth(ibvr::formats::AssetData a) {
    for (auto& kv : a.key_views) kv.depth.clear();
    return a;
}

}  // namespace ibvr::test
