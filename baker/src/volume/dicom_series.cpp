// baker/src/volume/dicom_series.cpp: the DICOM reader's series planner (planDicomSeries,
// dicom_read.h): from the frame records of a series' headers to the volume they make, apart from
// GDCM and the file system. It checks the frames agree (size, pixel format, orientation, spacing,
// rescale), orders them by ImagePositionPatient along the slice normal rowdir x coldir, refuses
// gaps, duplicates, uneven spacing, shear between slices and oblique orientations, and places the
// volume in patient LPS millimetres as written: voxel (i,j,k) at
// IPP_0 + i*colspacing*rowdir + j*rowspacing*coldir + k*dz*normal.
#include "dicom_read.h"

#include "volume_text.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

namespace ibvr::baker::detail {

namespace {

// The gap that counts as a missing slice (about 2x the spacing).
constexpr double kGapFactor = 1.5;
// Slice positions may differ from even spacing by this fraction of the spacing (scanners round
// positions to a few decimals); orientations must be axis-aligned to this, and agree across slices.
constexpr double kSpacingTolerance = 0.01;
constexpr double kOrientationTolerance = 1e-4;

double dot(const double* a, const double* b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

std::string vecText(const double* v, int n) {
    std::string s = "(";
    for (int i = 0; i < n; ++i) {
        char b[32];
        std::snprintf(b, sizeof b, "%s%g", i ? "," : "", v[i]);
        s += b;
    }
    return s + ")";
}

// The unit axis (0..2, sign) a direction runs along, if axis-aligned within the tolerance.
bool snapAxis(const double* v, int* axis, double* sign) {
    int w = 0;
    for (int c = 1; c < 3; ++c)
        if (std::fabs(v[c]) > std::fabs(v[w])) w = c;
    if (!(std::fabs(std::fabs(v[w]) - 1.0) <= kOrientationTolerance)) return false;
    for (int c = 0; c < 3; ++c)
        if (c != w && !(std::fabs(v[c]) <= kOrientationTolerance)) return false;
    *axis = w;
    *sign = v[w] < 0 ? -1.0 : 1.0;
    return true;
}

}  // namespace

Status planDicomSeries(const std::vector<DicomFrame>& frames, const std::string& name, const VolumeLimits& limits,
                       DicomPlan* out) {
    if (frames.empty()) return errorAt(name, "series", "no DICOM images");
    if (frames.size() < 2)
        return errorAt(frames[0].where(), "series",
                       "one slice; a volume needs at least 2 (give the directory of the whole series)");
    const DicomFrame& f0 = frames[0];
    const std::string w0 = f0.where();
    // The pixel format, from the first frame; every other frame must agree.
    if (f0.samples_per_pixel != 1)
        return errorAt(w0, "SamplesPerPixel",
                       std::to_string(f0.samples_per_pixel) + " (colour); only one sample per pixel is supported");
    if (f0.photometric != "MONOCHROME2" && f0.photometric != "MONOCHROME1")
        return errorAt(w0, "PhotometricInterpretation",
                       quoteForMessage(f0.photometric) + "; only MONOCHROME1 and MONOCHROME2 are supported");
    if (f0.bits_allocated != 8 && f0.bits_allocated != 16)
        return errorAt(w0, "BitsAllocated", std::to_string(f0.bits_allocated) + "; only 8 and 16 are supported");
    if (f0.bits_stored < 1 || f0.bits_stored > f0.bits_allocated)
        return errorAt(w0, "BitsStored",
                       std::to_string(f0.bits_stored) + " is not between 1 and BitsAllocated " +
                           std::to_string(f0.bits_allocated));
    if (f0.high_bit != f0.bits_stored - 1)
        return errorAt(
            w0, "HighBit",
            std::to_string(f0.high_bit) + " is not BitsStored - 1 (" + std::to_string(f0.bits_stored - 1) + ")");
    if (f0.pixel_representation != 0 && f0.pixel_representation != 1)
        return errorAt(w0, "PixelRepresentation", std::to_string(f0.pixel_representation) + " is neither 0 nor 1");
    if (f0.rows < 1 || f0.columns < 1) return errorAt(w0, f0.rows < 1 ? "Rows" : "Columns", "missing or zero");
    if (!f0.have_orientation) return errorAt(w0, "ImageOrientationPatient", "missing");
    if (!f0.have_spacing) return errorAt(w0, "PixelSpacing", "missing");
    for (int i = 0; i < 2; ++i)
        if (!(f0.pixel_spacing[size_t(i)] > 0) || !std::isfinite(f0.pixel_spacing[size_t(i)]))
            return errorAt(w0, "PixelSpacing", vecText(f0.pixel_spacing.data(), 2) + " is not positive");
    if (!(f0.slope != 0) || !std::isfinite(f0.slope) || !std::isfinite(f0.intercept))
        return errorAt(w0, "RescaleSlope", "slope " + std::to_string(f0.slope) + " is zero or not finite");
    const bool one_file = f0.frames_in_file > 1;
    for (const DicomFrame& f : frames) {
        const std::string w = f.where();
        auto differs = [&](const char* field, const std::string& a, const std::string& b) {
            return errorAt(w, field, a + " differs from " + b + " in " + w0 + " (all slices must agree)");
        };
        if ((f.frames_in_file > 1) != one_file || (one_file && f.file != f0.file))
            return errorAt(w, "NumberOfFrames",
                           "a series is either single-frame files or one multi-frame file; it mixes them with " + w0);
        if (!f.have_position) return errorAt(w, "ImagePositionPatient", "missing");
        if (!f.have_orientation) return errorAt(w, "ImageOrientationPatient", "missing");
        if (!f.have_spacing) return errorAt(w, "PixelSpacing", "missing");
        for (int i = 0; i < 3; ++i)
            if (!std::isfinite(f.position[size_t(i)])) return errorAt(w, "ImagePositionPatient", "not finite");
        if (f.rows != f0.rows) return differs("Rows", std::to_string(f.rows), std::to_string(f0.rows));
        if (f.columns != f0.columns) return differs("Columns", std::to_string(f.columns), std::to_string(f0.columns));
        if (f.samples_per_pixel != f0.samples_per_pixel)
            return differs("SamplesPerPixel", std::to_string(f.samples_per_pixel),
                           std::to_string(f0.samples_per_pixel));
        if (f.photometric != f0.photometric)
            return differs("PhotometricInterpretation", quoteForMessage(f.photometric),
                           quoteForMessage(f0.photometric));
        if (f.bits_allocated != f0.bits_allocated)
            return differs("BitsAllocated", std::to_string(f.bits_allocated), std::to_string(f0.bits_allocated));
        if (f.bits_stored != f0.bits_stored)
            return differs("BitsStored", std::to_string(f.bits_stored), std::to_string(f0.bits_stored));
        if (f.high_bit != f0.high_bit)
            return differs("HighBit", std::to_string(f.high_bit), std::to_string(f0.high_bit));
        if (f.pixel_representation != f0.pixel_representation)
            return differs("PixelRepresentation", std::to_string(f.pixel_representation),
                           std::to_string(f0.pixel_representation));
        for (int i = 0; i < 6; ++i)
            if (!(std::fabs(f.orientation[size_t(i)] - f0.orientation[size_t(i)]) <= kOrientationTolerance))
                return differs("ImageOrientationPatient", vecText(f.orientation.data(), 6),
                               vecText(f0.orientation.data(), 6));
        for (int i = 0; i < 2; ++i)
            if (!(std::fabs(f.pixel_spacing[size_t(i)] - f0.pixel_spacing[size_t(i)]) <=
                  1e-4 * f0.pixel_spacing[size_t(i)]))
                return differs("PixelSpacing", vecText(f.pixel_spacing.data(), 2), vecText(f0.pixel_spacing.data(), 2));
        if (f.slope != f0.slope) return differs("RescaleSlope", std::to_string(f.slope), std::to_string(f0.slope));
        if (f.intercept != f0.intercept)
            return differs("RescaleIntercept", std::to_string(f.intercept), std::to_string(f0.intercept));
    }

    // Orientation: axis-aligned row and column directions, the normal their cross product.
    int row_axis = 0, col_axis = 0;
    double row_sign = 1, col_sign = 1;
    if (!snapAxis(&f0.orientation[0], &row_axis, &row_sign) || !snapAxis(&f0.orientation[3], &col_axis, &col_sign) ||
        row_axis == col_axis)
        return errorAt(w0, "ImageOrientationPatient",
                       vecText(f0.orientation.data(), 6) +
                           " is oblique (not axis-aligned within 1e-4); only axial, coronal and sagittal series are "
                           "supported (resample it first)");
    double rowdir[3] = {0, 0, 0}, coldir[3] = {0, 0, 0}, normal[3];
    rowdir[row_axis] = row_sign;
    coldir[col_axis] = col_sign;
    normal[0] = rowdir[1] * coldir[2] - rowdir[2] * coldir[1];
    normal[1] = rowdir[2] * coldir[0] - rowdir[0] * coldir[2];
    normal[2] = rowdir[0] * coldir[1] - rowdir[1] * coldir[0];

    // Slice order along the normal; every slice on the same line (no shear between slices).
    const size_t n = frames.size();
    std::vector<double> along(n);
    for (size_t i = 0; i < n; ++i) along[i] = dot(frames[i].position.data(), normal);
    std::vector<size_t> order(n);
    for (size_t i = 0; i < n; ++i) order[i] = i;
    std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) { return along[a] < along[b]; });
    const double inplane_tol = 0.05 * std::min(f0.pixel_spacing[0], f0.pixel_spacing[1]);
    const DicomFrame& first = frames[order[0]];
    for (size_t i = 0; i < n; ++i) {
        const DicomFrame& f = frames[i];
        for (int c = 0; c < 3; ++c) {
            const double off = (f.position[size_t(c)] - along[i] * normal[c]) -
                               (first.position[size_t(c)] - along[order[0]] * normal[c]);
            if (!(std::fabs(off) <= inplane_tol))
                return errorAt(f.where(), "ImagePositionPatient",
                               vecText(f.position.data(), 3) + " is not on the line through " +
                                   vecText(first.position.data(), 3) + " (" + first.where() +
                                   ") along the slice normal " + vecText(normal, 3));
        }
    }
    double min_gap = 0;
    for (size_t k = 1; k < n; ++k) {
        const double gap = along[order[k]] - along[order[k - 1]];
        if (!(gap > 1e-6 * std::max(1.0, std::fabs(along[order[k]]))) || !std::isfinite(gap))
            return errorAt(frames[order[k]].where(), "ImagePositionPatient",
                           vecText(frames[order[k]].position.data(), 3) + " duplicates the position of " +
                               frames[order[k - 1]].where());
        if (k == 1 || gap < min_gap) min_gap = gap;
    }
    for (size_t k = 1; k < n; ++k) {
        const DicomFrame& a = frames[order[k - 1]];
        const DicomFrame& b = frames[order[k]];
        const double gap = along[order[k]] - along[order[k - 1]];
        char text[96];
        std::snprintf(text, sizeof text, "%g mm is %.2g times the smallest slice spacing %g mm", gap, gap / min_gap,
                      min_gap);
        if (gap > kGapFactor * min_gap)
            return errorAt(b.where(), "ImagePositionPatient",
                           "missing slice(s) between " + a.where() + " at " + vecText(a.position.data(), 3) + " and " +
                               b.where() + " at " + vecText(b.position.data(), 3) + ": the gap " + text);
        if (gap - min_gap > kSpacingTolerance * min_gap)
            return errorAt(b.where(), "ImagePositionPatient",
                           "unequal slice spacing: the gap from " + a.where() + " is " + text);
    }
    const double dz = (along[order[n - 1]] - along[order[0]]) / double(n - 1);

    DicomPlan plan;
    plan.order = order;
    plan.bits_stored = f0.bits_stored;
    plan.is_signed = f0.pixel_representation == 1;
    PayloadLayout& layout = plan.layout;
    layout.file_dims = {f0.columns, f0.rows, int64_t(n)};
    layout.type = f0.bits_allocated == 8 ? (plan.is_signed ? ScalarType::Int8 : ScalarType::UInt8)
                                         : (plan.is_signed ? ScalarType::Int16 : ScalarType::UInt16);
    if (Status s = checkDims(layout.file_dims, layout.type, limits, name, "Columns, Rows, slices"); !s.ok()) return s;
    double dirs[3][3];
    for (int c = 0; c < 3; ++c) {
        dirs[0][c] = rowdir[c] * f0.pixel_spacing[1];  // along a row: the column spacing
        dirs[1][c] = coldir[c] * f0.pixel_spacing[0];  // down a column: the row spacing
        dirs[2][c] = normal[c] * dz;
    }
    if (Status s = axisAlignedLayout(dirs, name, "ImageOrientationPatient", &layout); !s.ok()) return s;
    layout.have_origin = true;
    for (int c = 0; c < 3; ++c) layout.origin[size_t(c)] = first.position[size_t(c)];
    layout.scale = f0.slope;
    layout.offset = f0.intercept;
    *out = std::move(plan);
    return Status::success();
}

}  // namespace ibvr::baker::detail
