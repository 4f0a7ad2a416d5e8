// ibvr/baker/cinema.h: an asset's key views as a Cinema database (cinemascience's Spec D), so that
// Cinema viewers and scripts that read image databases can browse what a bake holds.
//
// The database (docs/cli.md, "Cinema export"): DIR.cdb/data.csv, UTF-8 CSV after RFC 4180 (CRLF
// line ends, fields quoted only when they must be), a header row and one row per key view:
//   phi, theta       the key camera's direction from its look-at point, in degrees, as ParaView's
//                    Cinema export (VTK's web SphericalCamera) defines them around the up axis +z
//                    (the pole of ibvr's view sets): theta the elevation above the x-y plane in
//                    [-90, 90], phi the azimuth measured from +x turning clockwise seen from +z
//                    (VTK rotates the camera by -phi about the up axis), in [0, 360);
//   key_view         the key view's index in the asset (an integer);
//   eye_x .. up_z    the camera as the asset stores it (eye, at, up);
//   fov              full vertical field of view, degrees (0 for an orthographic camera);
//   ortho_height     full view height, world units (0 for a perspective camera);
//   FILE             last: the image, "image/view_NNNN.png" (8-bit RGBA, straight alpha, the key
//                    view's full size; transparent outside its crop).
// Every float is written with a decimal point (Spec D types a column by its values, and "30" would
// read as an integer). The directory appears whole or not at all: it is written beside OUT under a
// temporary name and renamed into place; an OUT that is already a Cinema database (it holds
// data.csv) is replaced, anything else at OUT is refused before any work.
#pragma once

#include <ibvr/formats/camera.h>
#include <ibvr/formats/status.h>

#include <cstdint>
#include <functional>
#include <span>
#include <string>
#include <vector>

namespace ibvr::baker {

// phi and theta (degrees) of a camera, as defined above.
void cinemaAngles(const formats::Camera& camera, double* phi, double* theta);

// A float as Spec D readers type it: shortest round-trip-safe digits with a decimal point.
std::string cinemaFloat(double value);

// data.csv for these cameras and image files (one each), CRLF line ends.
std::string cinemaCsv(std::span<const formats::Camera> cameras, const std::vector<std::string>& files);

struct CinemaParams {
    unsigned threads = 0;  // 0: all cores (PNG encoding)
    // (done, total) key views written; may be called from worker threads, serialised.
    std::function<void(uint64_t, uint64_t)> progress;
    // Called with each path before it is created (the CLI registers it for clean-up).
    std::function<void(const std::string&)> before_write;
};

struct CinemaReport {
    uint32_t views = 0;
    uint64_t image_bytes = 0;
};

// Reads `asset_path` (every key view decoded and checked) and writes the database at `out_dir`.
// Errors name the file and the problem; nothing is left at out_dir on failure.
formats::Status writeCinemaDatabase(const std::string& asset_path, const std::string& out_dir,
                                    const CinemaParams& params, CinemaReport* report);

}  // namespace ibvr::baker
