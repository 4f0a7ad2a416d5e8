// baker/src/volume/dicom_read.h: the DICOM reader's parts that tests and the fuzz target reach (private
// to the baker): one frame's header as a record, and the series geometry and validation over those
// records, apart from GDCM and the file system, so hostile headers can be checked without files.
#pragma once

#include "volume_io.h"

#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace ibvr::baker::detail {

// What one image frame's header says: a single-frame file's top-level attributes, or one frame of a
// multi-frame file (its per-frame and shared functional groups, falling back to the top level).
struct DicomFrame {
    std::string file;  // for messages: the file's path, or the name given for bytes in memory
    uint32_t frame = 0;
    uint32_t frames_in_file = 1;
    std::string series_uid, series_description;
    std::string transfer_syntax;  // the UID as written
    int64_t rows = 0, columns = 0;
    int bits_allocated = 0, bits_stored = 0, high_bit = -1, pixel_representation = 0, samples_per_pixel = 1;
    std::string photometric;
    bool have_position = false, have_orientation = false, have_spacing = false;
    std::array<double, 3> position{0, 0, 0};              // ImagePositionPatient (mm, LPS)
    std::array<double, 6> orientation{0, 0, 0, 0, 0, 0};  // ImageOrientationPatient: row dir, column dir
    std::array<double, 2> pixel_spacing{0, 0};            // PixelSpacing: between rows \ between columns
    double slope = 1.0, intercept = 0.0;                  // RescaleSlope / RescaleIntercept
    // "<file>" or "<file> frame N" for messages.
    std::string where() const { return frames_in_file > 1 ? file + " frame " + std::to_string(frame) : file; }
};

// The volume a series' frames make.
struct DicomPlan {
    std::vector<size_t> order;  // frame records in slice order (ascending along the slice normal)
    PayloadLayout layout;       // file_dims = columns, rows, slices; placement in patient LPS mm
    int bits_stored = 16;
    bool is_signed = false;
};

// Checks a series' frames agree (sizes, pixel format, orientation, spacing, rescale), orders them by
// position along the slice normal and refuses gaps, duplicates, uneven spacing and oblique
// orientations. `name` names the series (its directory or file) in messages about the whole.
// Defined in dicom_series.cpp; the rest of this header in dicom_read.cpp.
Status planDicomSeries(const std::vector<DicomFrame>& frames, const std::string& name, const VolumeLimits& limits,
                       DicomPlan* out);

// Reads a DICOM file's headers from memory into frame records (one per frame).
Status parseDicomHeaders(const uint8_t* data, size_t size, const std::string& name, const VolumeLimits& limits,
                         std::vector<DicomFrame>* out);

// One DICOM file (normally multi-frame) held in memory: headers, geometry and pixels (the fuzz
// entry point). The volume lives in a scratch buffer of at most limits.max_voxels voxels.
Status readDicomMemory(const uint8_t* data, size_t size, const std::string& name, const VolumeLimits& limits,
                       std::unique_ptr<Volume>* out);

}  // namespace ibvr::baker::detail
