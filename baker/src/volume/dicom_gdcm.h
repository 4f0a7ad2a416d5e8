// baker/src/volume/dicom_gdcm.h: the DICOM reader's GDCM part, a module of its own (private to the
// baker).
//
// GDCM builds its data dictionaries when its libraries are loaded (a static object in each of its
// translation units that include gdcmGlobal.h): about 28 ms of CPU and several MB before main(),
// which every run of ibvr-bake, and every rank of an MPI bake, paid whether it read DICOM or not.
// So the code that calls GDCM (baker/dicom/: the headers into frame records, the pixel decoding) is
// built as a module, libibvr_dicom.so, that the reader loads the first time it reads DICOM. The
// module is built with the baker from the same sources; its table is only taken from a module of
// the same version and record layout. Where it is looked for: IBVR_DICOM_MODULE (a path) if set;
// else lib/ibvr/ beside the directory of the running program (the build tree) and the install
// tree's library directory relative to its binary directory (install(...) in baker/CMakeLists.txt).
// Binaries that compile the GDCM part in (IBVR_DICOM_LINKED: the fuzz targets) skip the loading.
#pragma once

#include "dicom_read.h"

#include <cstdint>
#include <istream>
#include <string>
#include <vector>

namespace ibvr::baker::detail {

struct DicomGdcm {
    // readDicomFrameHeaders (baker/dicom/dicom_headers.h): a file's headers into frame records;
    // *not_dicom: GDCM could not read it as DICOM at all.
    Status (*read_headers)(std::istream& is, const std::string& name, const VolumeLimits& limits, bool* not_dicom,
                           std::vector<DicomFrame>* out);
    // Decodes one file's pixels (all its frames) into dst, which holds exactly `bytes`.
    Status (*decode_pixels)(std::istream& is, const DicomFrame& f, uint8_t* dst, uint64_t bytes);
};

// What the module and the reader must agree on: the version and the sizes of the records they pass.
inline std::string dicomGdcmBuildTag() {
    return std::string(IBVR_VERSION_STRING) + " frame " + std::to_string(sizeof(DicomFrame)) + " limits " +
           std::to_string(sizeof(VolumeLimits)) + " status " + std::to_string(sizeof(Status));
}

// The GDCM part, loaded once (thread-safe). The error (without a file name: callers add it) says
// which module files were tried and why each failed.
Status dicomGdcm(const DicomGdcm** out);

}  // namespace ibvr::baker::detail

// The module's one export: its table when `build_tag` is dicomGdcmBuildTag() as it was built, else null.
extern "C" const ibvr::baker::detail::DicomGdcm* ibvr_dicom_gdcm(const char* build_tag);
