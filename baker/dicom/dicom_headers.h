// baker/dicom/dicom_headers.h: a DICOM file's headers, read by GDCM, as frame records (one per
// image frame; dicom_read.h): the attributes the reader uses, from the top level of a single-frame
// file or from a multi-frame file's functional groups. Private to the DICOM reader.
#pragma once
#include "volume/dicom_read.h"

#include <istream>
#include <string>
#include <vector>

namespace ibvr::baker::detail {

// Turns GDCM's process-wide trace on std::cerr off, once: a reader gives Status lines instead.
void quietGdcm();

// Reads the headers of a file or memory stream into `out`. *not_dicom: GDCM could not read it as
// DICOM at all.
Status readDicomFrameHeaders(std::istream& is, const std::string& name, const VolumeLimits& limits, bool* not_dicom,
                             std::vector<DicomFrame>* out);

}  // namespace ibvr::baker::detail
