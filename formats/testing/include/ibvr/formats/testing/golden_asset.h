// ibvr/formats/testing/golden_asset.h: the content of the golden asset formats/golden/tiny.olf, built
// deterministically from integers so the generator (make_golden.cpp) and the tests
// (tests/formats/) agree on every value without reading any file. Changing anything here changes
// the golden bytes: rerun formats/golden/regenerate.sh and say why in the commit.
#pragma once

#include <ibvr/formats/asset.h>

#include <cstdint>

namespace ibvr::formats::golden {

// Two key views (one perspective, one orthographic) of a tetrahedron, 8x6 pixels, cropped key
// views, a two-node BSP tree, and two ray slices per view. Covers every section type of 1.0.
inline AssetData tinyAsset() {
    AssetData a;
    a.metadata_json =
        "{\"generator\":\"ibvr golden\",\"volume\":{\"file\":\"none\",\"dims\":[4,4,4],\"spacing\":[1,1,1]},"
        "\"transfer_function\":\"golden\",\"bake\":{\"views\":\"golden:2\",\"slices\":2},\"tool_version\":\"1.0\"}";
    auto set3 = [](double* v, double x, double y, double z) { v[0] = x, v[1] = y, v[2] = z; };
    Camera persp;
    set3(persp.eye, 0, -5, 2);
    set3(persp.at, 0, 0, 0);
    set3(persp.up, 0, 0, 1);
    persp.fov_deg = 30;
    persp.width = 8;
    persp.height = 6;
    Camera ortho = persp;
    set3(ortho.eye, 5, 0, 0);
    ortho.ortho_height = 2.5;
    a.cameras = {persp, ortho};

    a.proxy.positions = {1, 1, 1, -1, -1, 1, -1, 1, -1, 1, -1, -1};
    a.proxy.indices = {0, 1, 2, 0, 3, 1, 0, 2, 3, 1, 3, 2};

    a.visibility.view_count = 2;
    a.visibility.words_per_vertex = 1;
    a.visibility.bits = {0x3, 0x1, 0x2, 0x3};

    auto node = [](float a0, float a1, float a2, float a3, uint32_t first, uint32_t count) {
        BspNode n;
        n.plane[0] = a0, n.plane[1] = a1, n.plane[2] = a2, n.plane[3] = a3;
        n.first_triangle = first;
        n.triangle_count = count;
        return n;
    };
    BspNode root = node(0, 0, 1, -0.25f, 0, 1);
    root.front = -1;
    root.back = 1;
    const BspNode child = node(1, 0, 0, 0, 1, 3);
    a.bsp = {root, child};

    for (uint32_t v = 0; v < 2; ++v) {
        KeyViewImage k;
        k.width = 8;
        k.height = 6;
        k.crop_x = 1 + v;
        k.crop_y = 1;
        k.crop_w = 5;
        k.crop_h = 4;
        k.rgba.resize(size_t(k.crop_w) * k.crop_h * 4);
        for (uint32_t y = 0; y < k.crop_h; ++y)
            for (uint32_t x = 0; x < k.crop_w; ++x) {
                uint8_t* p = &k.rgba[(size_t(y) * k.crop_w + x) * 4];
                uint8_t alpha = uint8_t(40 * x + 30 * y + 17 * v);
                p[0] = uint8_t(alpha * (x + 1) / 6);  // premultiplied: colour <= alpha
                p[1] = uint8_t(alpha * (y + 1) / 5);
                p[2] = uint8_t(alpha / (v + 2));
                p[3] = alpha;
            }
        a.key_views.push_back(std::move(k));

        RaySliceView r;
        r.depths = {4.0f + float(v), 5.5f + float(v)};
        for (uint32_t s = 0; s < 2; ++s) {
            std::vector<uint8_t> img(8 * 6 * 4);
            for (size_t i = 0; i < 8 * 6; ++i) {
                uint8_t alpha = uint8_t((i * 5 + s * 60 + v * 3) % 256);
                img[i * 4 + 0] = uint8_t(alpha / 2);
                img[i * 4 + 1] = uint8_t(alpha / 3);
                img[i * 4 + 2] = uint8_t(alpha / 4);
                img[i * 4 + 3] = alpha;
            }
            r.rgba.push_back(std::move(img));
        }
        a.ray_slices.push_back(std::move(r));
    }
    return a;
}

}  // namespace ibvr::formats::golden
