// ibvr/baker/demo_volume.h: the volume the project generates itself for its demo and tests: a head
// phantom on the ellipsoids of the 3-D Shepp-Logan phantom (Kak & Slaney's 3-D version, as
// tabulated in Schabel's phantom3d): skull, brain, two ventricles, a frontal structure and five
// small lesions, in normalised coordinates [-1,1]^3 (x left-right, y front-back, the long axis, z
// up). The normalised cube is scaled to a 200 mm box centred on the world origin ([-100, 100]^3
// mm, node-centred, spacing 200/(N-1)).
//
// Values (uint8) add up per ellipsoid, as in Shepp-Logan, but they are not its intensities: with the
// modified (Toft) intensities the skull's partial-volume edge sweeps through the brain and lesion
// values, so any transfer function that shows those also paints thin shells over the whole skull.
// Here every structure has a value band of its own and edges between touching structures cross no
// other band: air and ventricles 0, skull 60, brain 140, frontal structure 190, lesions 240. Edges
// are anti-aliased over one voxel (a smoothstep of the first-order signed distance to each
// ellipsoid) so renders show no staircase. The built-in transfer function "demo" is tuned on it.
//
// Deterministic: the same size gives the same voxels in every run (no threads, no randomness; the
// only libm calls are sqrt and the cos/sin of two fixed angles).
//
// Ventricle tilts: the two ventricles are rotated by -18 and +18 degrees about z, as in the 2-D
// phantom (Schabel's table adds a further 10 degree psi, which we leave out so the two ventricles
// mirror each other, as in the 2-D head).
#pragma once

#include <ibvr/baker/volume.h>

#include <memory>

namespace ibvr::baker {

constexpr int kDemoMinSize = 16;
constexpr int kDemoMaxSize = 1024;
constexpr double kDemoBoxMm = 200.0;

// size^3 voxels; size in [kDemoMinSize, kDemoMaxSize].
Status makeDemoVolume(int size, std::unique_ptr<Volume>* out);

// The phantom's value (0..255 scale, before clamping and rounding) at normalised position p in
// [-1,1]^3, with edges smoothed over `edge` normalised units (0: hard edges).
double demoPhantomValue(const double p[3], double edge);

}  // namespace ibvr::baker
