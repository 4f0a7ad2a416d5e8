// ibvr/baker/transfer_function.h: 1D transfer functions (ParaView colour-map presets, the peers'
// text format, and built-in presets).
// Colour is emission colour (not premultiplied), piecewise linear in value (RGB space), clamped
// outside the points. Opacity a is the opacity of one sample at the reference step `unit_distance`
// (ParaView's ScalarOpacityUnitDistance, world units); for a step s it becomes 1 - (1 - a)^(s/ref)
// (correctedOpacity below). Between opacity points the value follows ParaView's piecewise function
// (vtkPiecewiseFunction): each point's midpoint and sharpness shape the segment to its right;
// midpoint 0.5 and sharpness 0 give plain linear interpolation.
//
// Parsers are safe for untrusted input: point counts and file sizes are capped, every number must
// be finite, x must not decrease, colours and opacities must lie in [0, 1]; errors name the file,
// the field and the problem.
//
// Formats accepted by parseTransferFunction / loadTransferFunction:
//   - ParaView preset JSON: a list whose first object has "RGBPoints" [x, r, g, b, ...] and
//     "Points" [x, opacity, midpoint, sharpness, ...] (a single object is accepted too);
//     optional "ScalarOpacityUnitDistance" (default 1.0 world unit, vtkVolumeProperty's default),
//     "ColorSpace" must be "RGB" when present (other interpolation spaces are refused, not guessed).
//   - The reference renderers' text format: lines "value r g b alpha", "ref X", '#'
//     comments; without a "ref" line the reference step is 0.01, the peers' default.
#pragma once

#include <ibvr/baker/volume.h>
#include <ibvr/formats/asset.h>

#include <string>
#include <vector>

namespace ibvr::baker {

using formats::Status;

struct TransferFunction {
    struct ColorPoint {
        double x, r, g, b;
    };
    struct OpacityPoint {
        double x, a;
        double midpoint = 0.5;   // ParaView: where in (0,1) of the segment the value is halfway
        double sharpness = 0.0;  // ParaView: 0 linear .. 1 step
    };
    std::string name;
    std::vector<ColorPoint> color;      // sorted by x (non-decreasing; equal x makes a jump)
    std::vector<OpacityPoint> opacity;  // sorted by x
    double unit_distance = 1.0;         // reference step (world units)

    // Emission colour and reference-step opacity at `value` (NaN gives 0,0,0,0).
    void evaluate(double value, float rgba[4]) const;
    double evaluateOpacity(double value) const;
    // Lowest value whose opacity exceeds `threshold` (for --iso auto); NaN if none. When the
    // function already exceeds it at its first point, that point's x (values below are visible too).
    double lowestVisibleValue(double threshold = 0.01) const;
    std::string toJson() const;  // a ParaView preset list with one entry
};

// 1 - (1 - a)^(step/ref): the opacity of one sample taken `step` world units apart.
double correctedOpacity(double a, double step, double ref);

// Parses a ParaView preset (JSON) or the peers' text format, chosen by content. `name` appears in
// error messages.
Status parseTransferFunction(const std::string& text, const std::string& name, TransferFunction* out);

// `spec` is a file path (*.json, *.txt, or any existing file) or a built-in preset name.
// value_min/max adapt the presets to the data (see builtinTransferFunctionNames); the reference step
// of range-relative presets (mri, generic) is 1 world unit here -- prefer the VolumeInfo overload.
Status loadTransferFunction(const std::string& spec, double value_min, double value_max, TransferFunction* out);
// As above; range-relative presets (mri, generic) take the volume's smallest spacing as their
// reference step, so they look alike whatever the volume's world size.
Status loadTransferFunction(const std::string& spec, const VolumeInfo& volume, TransferFunction* out);

// Built-in presets:
//   ct-skin, ct-bone  Hounsfield units (VTK's CT-Skin / CT-Bone presets, reference step 1 mm).
//                     Data whose range is not HU is mapped: min < -200 -> HU as is; min >= -200 and
//                     max > 1500 -> stored = HU + 1024 (the usual unsigned CT convention; the shared
//                     head CT, int16 0..3926, is read this way); otherwise (8-bit data) the HU window
//                     [-1024, 3071] is stretched over [value_min, value_max].
//   mri               soft tissue ramp over the data range (after the MR-Default preset).
//   generic           a ramp over the data range: transparent below 10 %, warm colours above.
//   demo              for the demo volume (demo_volume.h): skull 60, brain 140, frontal 190, lesions
//                     240 each in its own band; reference step 1.5625 world units (mm).
std::vector<std::string> builtinTransferFunctionNames();

// How ct-skin/ct-bone map Hounsfield units onto a volume with this value range:
// data = hu * scale + offset.
void hounsfieldMapping(double value_min, double value_max, double* scale, double* offset);

}  // namespace ibvr::baker
