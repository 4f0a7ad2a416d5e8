// baker/dicom/dicom_gdcm.cpp: the DICOM reader's pixel decoding through GDCM, and the table of the
// GDCM module (libibvr_dicom.so, baker/src/volume/dicom_gdcm.h): this file and dicom_headers.cpp are
// all of ibvr that calls GDCM. The rest of the reader is baker/src/volume/dicom_read.cpp.
#include "volume/dicom_gdcm.h"
#include "dicom_headers.h"
#include "volume/volume_text.h"

#include <gdcmDataSet.h>
#include <gdcmImage.h>
#include <gdcmImageReader.h>
#include <gdcmJPEG2000Codec.h>
#include <gdcmJPEGCodec.h>
#include <gdcmJPEGLSCodec.h>
#include <gdcmRAWCodec.h>
#include <gdcmRLECodec.h>
#include <gdcmReader.h>
#include <gdcmTransferSyntax.h>

#include <exception>
#include <string>

namespace ibvr::baker::detail {

namespace {

// Whether one of GDCM's codecs decodes a transfer syntax.
bool canDecode(const gdcm::TransferSyntax& ts) {
    if (!ts.IsValid()) return false;
    gdcm::RAWCodec raw;
    gdcm::RLECodec rle;
    gdcm::JPEGCodec jpeg;
    gdcm::JPEGLSCodec jpegls;
    gdcm::JPEG2000Codec j2k;
    return raw.CanDecode(ts) || rle.CanDecode(ts) || jpeg.CanDecode(ts) || jpegls.CanDecode(ts) || j2k.CanDecode(ts);
}

std::string tsText(const std::string& uid) {
    const gdcm::TransferSyntax::TSType t = gdcm::TransferSyntax::GetTSType(uid.c_str());
    if (t == gdcm::TransferSyntax::TS_END) return quoteForMessage(uid) + " (a transfer syntax GDCM does not know)";
    const std::string text = gdcm::TransferSyntax::GetTSString(t);
    return quoteForMessage(uid) + (text == uid ? std::string() : " (" + text + ")");
}

// Decodes one file's pixels (all its frames) into dst, which holds exactly `bytes`.
Status decodePixels(std::istream& is, const DicomFrame& f, uint8_t* dst, uint64_t bytes) {
    quietGdcm();
    const gdcm::TransferSyntax ts(gdcm::TransferSyntax::GetTSType(f.transfer_syntax.c_str()));
    if (!f.transfer_syntax.empty() && !canDecode(ts))
        return errorAt(f.file, "TransferSyntaxUID", tsText(f.transfer_syntax) + " cannot be decoded by GDCM here");
    const gdcm::Tag pixel_tag(0x7fe0, 0x0010);
    try {
        // GDCM reads a file cut short inside native pixel data as if it were whole (a warning, zeros
        // for the rest): the element's declared end must lie inside the file.
        is.clear();
        is.seekg(0, std::ios::end);
        const std::streamoff size = is.tellg();
        is.seekg(0);
        gdcm::Reader lengths;
        lengths.SetStream(is);
        if (size < 0 || !lengths.ReadSelectedTags({pixel_tag}, false))
            return errorAt(f.file, "PixelData",
                           "GDCM cannot read the file up to its pixel data (truncated or corrupt)");
        if (!lengths.GetFile().GetDataSet().FindDataElement(pixel_tag)) return errorAt(f.file, "PixelData", "missing");
        const gdcm::VL vl = lengths.GetFile().GetDataSet().GetDataElement(pixel_tag).GetVL();
        if (!vl.IsUndefined()) {
            const std::streamoff end = is.tellg();
            if (uint64_t(vl) < bytes)
                return errorAt(f.file, "PixelData",
                               "holds " + std::to_string(uint64_t(vl)) + " bytes but " + std::to_string(f.columns) +
                                   "x" + std::to_string(f.rows) + "x" + std::to_string(f.frames_in_file) + " " +
                                   std::to_string(f.bits_allocated) + "-bit samples need " + std::to_string(bytes));
            if (end < 0 || end > size)
                return errorAt(f.file, "PixelData",
                               "truncated: the file ends at byte " + std::to_string(size) +
                                   " but its pixel data runs to byte " +
                                   (end < 0 ? std::string("?") : std::to_string(end)));
        }
    } catch (const std::exception& e) {
        return errorAt(f.file, "PixelData", std::string("GDCM failed: ") + e.what());
    }
    is.clear();
    is.seekg(0);
    gdcm::ImageReader reader;
    reader.SetStream(is);
    try {
        if (!reader.Read())
            return errorAt(
                f.file, "PixelData",
                "GDCM cannot read the image (truncated or corrupt; transfer syntax " + tsText(f.transfer_syntax) + ")");
        const gdcm::Image& img = reader.GetImage();
        const gdcm::PixelFormat& pf = img.GetPixelFormat();
        const unsigned* d = img.GetDimensions();
        const uint64_t frames = img.GetNumberOfDimensions() >= 3 ? d[2] : 1;
        if (int64_t(d[0]) != f.columns || int64_t(d[1]) != f.rows || frames != f.frames_in_file ||
            pf.GetBitsAllocated() != f.bits_allocated || pf.GetSamplesPerPixel() != 1 ||
            pf.GetPixelRepresentation() != f.pixel_representation)
            return errorAt(f.file, "PixelData",
                           "GDCM decodes " + std::to_string(d[0]) + "x" + std::to_string(d[1]) + "x" +
                               std::to_string(frames) + " " + std::to_string(pf.GetBitsAllocated()) +
                               "-bit samples, not what the header says");
        if (img.GetBufferLength() != bytes)
            return errorAt(f.file, "PixelData",
                           "GDCM's buffer holds " + std::to_string(img.GetBufferLength()) + " bytes, not " +
                               std::to_string(bytes));
        if (!img.GetBuffer(reinterpret_cast<char*>(dst)))
            return errorAt(f.file, "PixelData",
                           "GDCM cannot decode the pixel data (truncated or corrupt; transfer syntax " +
                               tsText(f.transfer_syntax) + ")");
    } catch (const std::exception& e) {
        return errorAt(f.file, "PixelData", std::string("GDCM failed: ") + e.what());
    }
    return Status::success();
}

}  // namespace

}  // namespace ibvr::baker::detail

extern "C" __attribute__((visibility("default"))) const ibvr::baker::detail::DicomGdcm* ibvr_dicom_gdcm(
    const char* build_tag) {
    using namespace ibvr::baker::detail;
    static const DicomGdcm table{&readDicomFrameHeaders, &decodePixels};
    return build_tag && dicomGdcmBuildTag() == build_tag ? &table : nullptr;
}
