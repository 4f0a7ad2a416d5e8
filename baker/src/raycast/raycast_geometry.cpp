// baker/src/raycast/raycast_geometry.cpp: the view geometry of ibvr/baker/raycast.h that every
// stage shares with the ray caster: a camera's depth range over the volume box, evenly spaced slice
// depths, the clip plane of a slice depth, and the camera checks.
#include <ibvr/baker/raycast.h>

#include <ibvr/formats/camera_model.h>

#include <algorithm>
#include <limits>
#include <string>

namespace ibvr::baker {

namespace {
constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr uint32_t kMaxImageSide = 16384;
}  // namespace

void depthRange(const VolumeInfo& volume, const formats::Camera& camera, double* dmin, double* dmax) {
    const formats::CameraFrame f = formats::cameraFrame(camera);
    const auto lo = volume.boxMin(), hi = volume.boxMax();
    *dmin = kInf;
    *dmax = -kInf;
    for (int c = 0; c < 8; ++c) {
        const double d = f.depth({(c & 1 ? hi : lo)[0], (c & 2 ? hi : lo)[1], (c & 4 ? hi : lo)[2]});
        *dmin = std::min(*dmin, d);
        *dmax = std::max(*dmax, d);
    }
}

std::vector<double> evenSliceDepths(const VolumeInfo& volume, const formats::Camera& camera, int count) {
    std::vector<double> out;
    if (count <= 0) return out;
    double dmin = 0, dmax = 0;
    depthRange(volume, camera, &dmin, &dmax);
    for (int k = 0; k < count; ++k) out.push_back(dmin + double(k) * (dmax - dmin) / double(count));
    return out;
}

std::array<double, 4> slicePlane(const formats::Camera& camera, double depth) {
    const formats::CameraFrame f = formats::cameraFrame(camera);
    return {f.n.x, f.n.y, f.n.z, -glm::dot(f.n, f.eye) - depth};
}

Status validateCamera(const formats::Camera& c) {
    if (c.width < 1 || c.height < 1 || c.width > kMaxImageSide || c.height > kMaxImageSide)
        return Status::error("camera: size: width and height must be in [1, 16384]");
    if (std::string why = formats::cameraProblem(c); !why.empty()) return Status::error("camera: " + why);
    if (!c.isOrtho() && !(c.fov_deg < 179)) return Status::error("camera: fov: must be in (0, 179) degrees");
    return Status::success();
}

}  // namespace ibvr::baker
