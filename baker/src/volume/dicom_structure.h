// baker/src/volume/dicom_structure.h: the DICOM reader's check of a file's element structure (private
// to the baker), run on the bytes before GDCM sees them (dicom_structure.cpp says why), and the
// "DICM" preamble test the reader also uses to tell a damaged DICOM file from a file that is not one.
#pragma once

#include "volume_io.h"

#include <cstddef>
#include <cstdint>
#include <string>

namespace ibvr::baker::detail {

// True when the bytes carry the DICOM preamble: 128 bytes, then "DICM".
bool hasDicmPreamble(const uint8_t* b, size_t n);

// Walks the element structure of a DICOM file's bytes (File Meta Information, then the data set:
// tags, VRs, lengths, sequences, items, encapsulated and RLE fragments, values uninterpreted) and
// refuses, in one line naming `name` and the byte, any length that does not fit what encloses it
// and anything GDCM is known to assert or crash on. *transfer_syntax receives the File Meta
// Information's TransferSyntaxUID ("" without one).
Status checkDicomStructure(const uint8_t* data, size_t size, const std::string& name, std::string* transfer_syntax);

}  // namespace ibvr::baker::detail
