// samples/common/camera_options.h: the camera options of every ibvr command line (ibvr-bake,
// ibvr-render, ibvr-view): --eye --at --up --fov --ortho --size and, where a command takes view sets,
// --views (docs/cli.md, "Camera" and "View sets"). Declared and checked here once, so the three
// programs take the same values the same way.
#pragma once

#include <ibvr/formats/camera.h>
#include <ibvr/formats/status.h>
#include <ibvr/formats/view_box.h>

#include <CLI/CLI.hpp>

#include <string>
#include <vector>

namespace ibvr::cli {

struct CameraOptions {
    std::string eye, at, up;  // X,Y,Z
    std::string views;        // SPEC
    double fov = -1;          // full vertical angle; < 0: 30
    double ortho = 0;         // > 0: orthographic view height
    std::string size;         // WxH; empty: the program's default
};

struct CameraOptionSet {
    bool views = true;  // register --views
    const char* size_help = "image size WxH in pixels";
};

// Registers the options into `o` (whose fields may hold the program's defaults, e.g. at = "0,0,0").
void addCameraOptions(CLI::App& app, CameraOptions* o, const CameraOptionSet& set = {});

// True when the command line gives a camera (any of --eye, --at, --up differs from `defaults`).
bool hasCamera(const CameraOptions& o, const CameraOptions& defaults = {});

// One camera from --eye --at --up --fov/--ortho at size w x h. Errors name the flag.
formats::Status parseCamera(const CameraOptions& o, uint32_t w, uint32_t h, formats::Camera* out);

// Either one camera (CAMERA) or the view set (--views; `box` frames it, and may be null when only a
// camera file is acceptable); an error when neither or both are given. `defaults` tells an option
// left at its default from one given.
formats::Status resolveCameras(const CameraOptions& o, const formats::ViewBox* box, std::vector<formats::Camera>* out,
                               bool* is_view_set, const CameraOptions& defaults = {});

}  // namespace ibvr::cli
