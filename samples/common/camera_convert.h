// samples/common/camera_convert.h: the runtime's C camera record (ibvr_camera) and the formats
// library's formats::Camera hold the same fields (formats/camera.h); samples convert between them here.
#pragma once

#include <ibvr/formats/camera.h>
#include <ibvr/ibvr.h>

namespace ibvr::samples {

inline ibvr_camera toIbvrCamera(const formats::Camera& c) {
    ibvr_camera out{};
    formats::copyCamera(c, &out);
    return out;
}

inline formats::Camera fromIbvrCamera(const ibvr_camera& c) {
    formats::Camera out;
    formats::copyCamera(c, &out);
    return out;
}

}  // namespace ibvr::samples
