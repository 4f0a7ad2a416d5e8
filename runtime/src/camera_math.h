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

// The world size of one texel of key camera `camera` at `point` (its height over its image rows at
// the point's depth along N; orthographic: the window height over the rows). 0 where the point is
// not in front of the camera or the camera is degenerate.
double keyTexelSize(const formats::Camera& camera, const float point[3]);

// The world size of one pixel of a w x h viewport at `point` for the host's view and projection
// (column-major): the smaller of a pixel's width and height there, so that a footprint filter
// blurs no more than the finer axis asks. 0 where the point is not in front of the eye (clip
// w <= 0) or the projection is degenerate.
double pixelSizeAt(const float view[16], const float projection[16], int32_t w, int32_t h, const float point[3]);

// The eye in homogeneous form: (pos, 1) for a point, (to_viewer, 0) for an orthographic eye. The
// side of a plane (a, b, c, d) the eye is on is the sign of the dot product.
void eyeHomogeneous(const Eye& eye, double out[4]);

}  // namespace ibvr::runtime
