// samples/common/camera_convert.h: the runtime's C camera record (ibvr_camera) and the formats
// library's formats::Camera hold the same fields (formats/camera.h); samples convert between them here.
#pragma once

#include <ibvr/formats/camera.h>
#include <ibvr/ibvr.h>

namespace ibvr::samples {

inline ibvr_camera toIbvrCamera(const formats::Camera& c) {
    ibvr_camera out{};
    for (int i = 0; i < 3; ++i) {
        out.eye[i] = c.eye[i];
        out.at[i] = c.at[i];
        out.up[i] = c.up[i];
    }
    out.fov_deg = c.fov_deg;
    out.ortho_height = c.ortho_height;
    out.width = c.width;
    out.height = c.height;
    return out;
}

inline formats::Camera fromIbvrCamera(const ibvr_camera& c) {
    formats::Camera out;
    for (int i = 0; i < 3; ++i) {
        out.eye[i] = c.eye[i];
        out.at[i] = c.at[i];
        out.up[i] = c.up[i];
    }
    out.fov_deg = c.fov_deg;
    out.ortho_height = c.ortho_height;
    out.width = c.width;
    out.height = c.height;
    return out;
}

} // namespace ibvr::samples
