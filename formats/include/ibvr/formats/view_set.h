// ibvr/formats/view_set.h: view sets (the command-line contract's `--views SPEC`, docs/cli.md) and the
// text forms of camera values. Every tool that takes a view set generates it here, so the same SPEC
// gives the same cameras in every command.
//
// Every generated view looks at the box centre C from eye = C + dist * d, d a unit direction, with
// dist = r / sin(a/2): r the radius of the box's bounding sphere (half its diagonal) and a the
// narrower of the vertical fov and the horizontal one (tan(h/2) = tan(fov/2) * W/H), so the whole
// sphere is in view. Directions use the volume's axes: latitude from the xy plane towards +z (the
// poles lie on the z axis), azimuth 0 on the -y side (eye at -y looking towards +y: the "front"
// view, +x to the right) and increasing counter-clockwise seen from +z (towards +x). Up is +z;
// within 1e-3 (about 0.06 degrees) of a pole, where z and the view direction are (nearly) parallel,
// up is +y instead (a top view then shows +x right, +y up).
//
//   rings:R:STEP   R rings of latitude STEP degrees apart, centred on the equator (latitudes
//                  (i - (R-1)/2) * STEP, i = 0..R-1, south to north), each with n = round(360/STEP)
//                  views at azimuths j * 360/n. rings:6:4 gives 6 * 90 = 540 views, the paper's set.
//   cone:HALF:STEP[:AXIS]  views within HALF degrees of a principal direction AXIS (+x, -x, +y, -y,
//                  +z, -z; default -y, the front view): the axis itself, then rings at angles
//                  k * STEP (k = 1.. while k*STEP <= HALF) from it, ring k holding
//                  max(1, round(360 * sin(k*STEP) / STEP)) views evenly spread in angle around the
//                  axis (so neighbours are about STEP degrees apart), starting towards +z (towards
//                  -y for the z axes).
//   sphere:N       N near-uniform views over the whole sphere (Fibonacci lattice, z_i = 1 - (2i+1)/N,
//                  azimuth i * golden angle, from the north pole down).
//   hemisphere:N   the same over the upper hemisphere z > 0 (z_i = 1 - (i + 0.5)/N).
//   FILE.json      a camera list (formats::camerasFromJson); cameras are taken as written,
//                  including their own size and fov.
// The same SPEC gives the same cameras in the same order. At most kMaxViews views.
#pragma once

#include <ibvr/formats/asset.h>
#include <ibvr/formats/camera.h>
#include <ibvr/formats/status.h>
#include <ibvr/formats/view_box.h>

#include <cstdint>
#include <string>
#include <vector>

namespace ibvr::formats {

struct ViewSetParams {
    double fov_deg = 30.0;
    uint32_t width = 256, height = 256;
};

// Errors name the parameters "views" (the spec), "fov_deg" and "size" (Status::param).
Status makeViewSet(const std::string& spec, const ViewBox& box, const ViewSetParams& params, std::vector<Camera>* out);

// The camera at unit direction `dir` (from the box centre towards the eye) as makeViewSet builds it.
Camera viewFromDirection(const double dir[3], const ViewBox& box, const ViewSetParams& params);
// Distance from the box centre at which the box's bounding sphere just fits the view.
double fitDistance(const ViewBox& box, const ViewSetParams& params);

// The text forms of camera values: "X,Y,Z", "WxH" (1..16384 each) and "A,B,C,D" (a plane with a
// non-zero normal). Messages start with `param`, the parameter's name (Status::param).
Status parseVec3(const std::string& text, const char* param, double out[3]);
Status parseSize(const std::string& text, uint32_t* w, uint32_t* h, const char* param = "size");
Status parsePlane(const std::string& text, double out[4], const char* param = "clip");

}  // namespace ibvr::formats
