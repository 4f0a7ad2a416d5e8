// ibvr/formats/camera.h: the camera record shared by the asset, the ray-slice set and every tool.
// Conventions (normative text in formats/SPEC.md §6.2 and formats/RAYSLICES.md §2, the same as
// docs/cli.md; formats/camera_model.h computes them): N = normalize(at - eye), U = normalize(N x up), V = U x N.
// fov_deg is the FULL vertical angle (perspective); ortho_height > 0 selects an orthographic camera
// whose view window is ortho_height world units high. Pixel (i, j), j counted from the TOP row,
// looks through its centre: u = (2(i+0.5)/W - 1) * tan(fov/2) * W/H, v = (1 - 2(j+0.5)/H) * tan(fov/2),
// dir = normalize(N + u U + v V). Depth is measured along N from the eye.
#pragma once
#include <cstdint>

namespace ibvr::formats {

struct Camera {
    double eye[3] = {0, 0, 0};
    double at[3] = {0, 0, -1};
    double up[3] = {0, 1, 0};
    double fov_deg = 30.0;      // used when ortho_height <= 0
    double ortho_height = 0.0;  // > 0: orthographic
    uint32_t width = 256;
    uint32_t height = 256;

    bool isOrtho() const { return ortho_height > 0.0; }
};

// Copies eye, at, up, fov_deg and ortho_height between records that name them alike (Camera, the
// runtime's C ibvr_camera, a viewer's orbit camera), and width and height when both have them.
template <typename From, typename To>
void copyCameraPose(const From& from, To* to) {
    for (int i = 0; i < 3; ++i) {
        to->eye[i] = from.eye[i];
        to->at[i] = from.at[i];
        to->up[i] = from.up[i];
    }
    to->fov_deg = from.fov_deg;
    to->ortho_height = from.ortho_height;
}
template <typename From, typename To>
void copyCamera(const From& from, To* to) {
    copyCameraPose(from, to);
    to->width = from.width;
    to->height = from.height;
}

}  // namespace ibvr::formats
