// runtime/src/camera_math.h: camera matrices (contract convention), projective key-view texture
// matrices, and the eye recovered from the host's view and projection matrices. Pure math, no GL.
#pragma once

#include "ulr.h"

#include <ibvr/formats/camera.h>

namespace ibvr::runtime {

// Column-major view and projection matrices of `camera` with clip depths near_z, far_z (along N).
bool cameraMatrices(const formats::Camera& camera, double near_z, double far_z, float view[16], float projection[16]);

// Three rows (x, y, w) of the projective map from world points to texture coordinates of a key
// view stored in an array slot: (s, t) = (x/w, y/w) addresses the slot, slot_w x slot_h texels,
// whose texel (1 + i - crop_x, 1 + j - crop_y) holds key-view pixel (i, j) (j from the top; one
// transparent border texel around the crop). w > 0 exactly for points in front of the camera.
bool keyTextureRows(const formats::Camera& camera, uint32_t crop_x, uint32_t crop_y, uint32_t slot_w, uint32_t slot_h,
                    float rows[12]);

// The depth row of a key camera: dot(row, (X, 1)) is X's depth along its unit view direction N
// from its eye (the ray-slice and depth-plane convention, formats/SPEC.md §6.6).
bool keyDepthRow(const formats::Camera& camera, float row[4]);

// The eye of a view/projection pair: the centre of projection (null vector of the projection's
// x, y and w rows) taken to world space. Orthographic projections give a direction towards the
// viewer. False for a singular view matrix or a degenerate projection.
bool eyeFromMatrices(const float view[16], const float projection[16], Eye* out);

// The eye in homogeneous form: (pos, 1) for a point, (to_viewer, 0) for an orthographic eye. The
// side of a plane (a, b, c, d) the eye is on is the sign of the dot product.
void eyeHomogeneous(const Eye& eye, double out[4]);

}  // namespace ibvr::runtime
