// tests/baker/bake_test_util.h: the small bake of the bake and recut tests (a two-ball volume,
// six views, 40x32, four slices).
#pragma once

#include "proxy_test_volumes.h"

#include <ibvr/baker/bake.h>
#include <ibvr/baker/nrrd_write.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>

namespace ibvr::test {

inline std::string writeBallVolume(const std::string& dir) {
    auto vol = makeVolume(24, [](double x, double y, double z) {
        double a = 100.0 * (1.0 - std::sqrt(x * x + y * y + z * z) / 0.8);
        double b = 100.0 * (1.0 - std::sqrt((x - 0.4) * (x - 0.4) + (y + 0.3) * (y + 0.3) + z * z) / 0.35);
        return float(std::max(a, b) * 2.0);
    });
    const std::string path = dir + "/ball.nrrd";
    EXPECT_TRUE(baker::writeNrrd(path, *vol).ok());
    return path;
}

inline baker::BakeParams smallBake(const std::string& volume) {
    baker::BakeParams p;
    p.volume_path = volume;
    p.tf_spec = "generic";
    p.views_spec = "sphere:6";
    p.width = 40;
    p.height = 32;
    p.slices = 4;
    p.proxy.faces = 300;
    return p;
}

}  // namespace ibvr::test
