// baker/dicom/dicom_headers.cpp: a DICOM file's headers into frame records (dicom_headers.h),
// through GDCM: the tags the reader asks for, their values checked (counts, numbers, sizes), and a
// multi-frame file's per-frame and shared functional groups (per-frame before shared before the top
// level). The rest of the reader is in baker/src/volume/dicom_read.cpp.
#include "dicom_headers.h"

#include "volume/volume_text.h"

#include <gdcmDataSet.h>
#include <gdcmReader.h>
#include <gdcmSequenceOfItems.h>
#include <gdcmTrace.h>
#include <gdcmTransferSyntax.h>

#include <algorithm>
#include <exception>
#include <mutex>
#include <set>
#include <string>
#include <vector>

namespace ibvr::baker::detail {

void quietGdcm() {
    static std::once_flag once;
    std::call_once(once, [] {
        gdcm::Trace::SetDebug(false);
        gdcm::Trace::SetWarning(false);
        gdcm::Trace::SetError(false);
    });
}

namespace {

const gdcm::Tag kTransferSyntax(0x0002, 0x0010);
const gdcm::Tag kSopClass(0x0008, 0x0016);
const gdcm::Tag kSeriesDescription(0x0008, 0x103e);
const gdcm::Tag kSeriesUid(0x0020, 0x000e);
const gdcm::Tag kPosition(0x0020, 0x0032);
const gdcm::Tag kOrientation(0x0020, 0x0037);
const gdcm::Tag kSamples(0x0028, 0x0002);
const gdcm::Tag kPhotometric(0x0028, 0x0004);
const gdcm::Tag kFrames(0x0028, 0x0008);
const gdcm::Tag kRows(0x0028, 0x0010);
const gdcm::Tag kColumns(0x0028, 0x0011);
const gdcm::Tag kPixelSpacing(0x0028, 0x0030);
const gdcm::Tag kBitsAllocated(0x0028, 0x0100);
const gdcm::Tag kBitsStored(0x0028, 0x0101);
const gdcm::Tag kHighBit(0x0028, 0x0102);
const gdcm::Tag kPixelRepresentation(0x0028, 0x0103);
const gdcm::Tag kIntercept(0x0028, 0x1052);
const gdcm::Tag kSlope(0x0028, 0x1053);
const gdcm::Tag kSharedGroups(0x5200, 0x9229);
const gdcm::Tag kPerFrameGroups(0x5200, 0x9230);
const gdcm::Tag kPixelMeasures(0x0028, 0x9110);
const gdcm::Tag kPlanePosition(0x0020, 0x9113);
const gdcm::Tag kPlaneOrientation(0x0020, 0x9116);
const gdcm::Tag kValueTransformation(0x0028, 0x9145);

const std::set<gdcm::Tag>& headerTags() {
    static const std::set<gdcm::Tag> tags = {kSopClass,    kSeriesDescription, kSeriesUid,           kPosition,
                                             kOrientation, kSamples,           kPhotometric,         kFrames,
                                             kRows,        kColumns,           kPixelSpacing,        kBitsAllocated,
                                             kBitsStored,  kHighBit,           kPixelRepresentation, kIntercept,
                                             kSlope,       kSharedGroups,      kPerFrameGroups};
    return tags;
}

// A string-valued element (UI, CS, LO, DS, IS) without padding; "" when absent or empty.
std::string stringValue(const gdcm::DataSet& ds, const gdcm::Tag& tag) {
    if (!ds.FindDataElement(tag)) return {};
    const gdcm::ByteValue* bv = ds.GetDataElement(tag).GetByteValue();
    if (!bv || !bv->GetPointer()) return {};
    const size_t n = std::min<size_t>(bv->GetLength(), 4096);  // no attribute we read is longer
    std::string s(bv->GetPointer(), n);
    while (!s.empty() && (s.back() == ' ' || s.back() == '\0')) s.pop_back();
    return std::string(trim(s));
}

// Backslash-separated decimal strings (DS): exactly `count` finite numbers.
Status decimals(const gdcm::DataSet& ds, const gdcm::Tag& tag, const char* field, size_t count,
                const std::string& where, double* out, bool* present) {
    *present = false;
    const std::string s = stringValue(ds, tag);
    if (s.empty()) return Status::success();
    const auto parts = split(s, "\\", false);
    if (parts.size() != count)
        return errorAt(
            where, field,
            quoteForMessage(s) + " has " + std::to_string(parts.size()) + " values, not " + std::to_string(count));
    for (size_t i = 0; i < count; ++i)
        if (!parseDouble(trim(parts[i]), &out[i]))
            return errorAt(where, field, quoteForMessage(s) + ": " + quoteForMessage(parts[i]) + " is not a number");
    *present = true;
    return Status::success();
}

// An unsigned short (US) element in the data set's byte order; -1 when absent.
int64_t ushortValue(const gdcm::DataSet& ds, const gdcm::Tag& tag, bool big_endian) {
    if (!ds.FindDataElement(tag)) return -1;
    const gdcm::ByteValue* bv = ds.GetDataElement(tag).GetByteValue();
    if (!bv || !bv->GetPointer() || bv->GetLength() < 2) return -1;
    const auto* p = reinterpret_cast<const uint8_t*>(bv->GetPointer());
    return big_endian ? int64_t(p[0]) << 8 | p[1] : int64_t(p[1]) << 8 | p[0];
}

// The first item's data set of a sequence inside `ds`, or nullptr.
const gdcm::DataSet* firstItem(const gdcm::DataSet& ds, const gdcm::Tag& tag,
                               std::vector<gdcm::SmartPointer<gdcm::SequenceOfItems>>* keep) {
    if (!ds.FindDataElement(tag)) return nullptr;
    gdcm::SmartPointer<gdcm::SequenceOfItems> sq = ds.GetDataElement(tag).GetValueAsSQ();
    if (!sq || sq->GetNumberOfItems() < 1) return nullptr;
    keep->push_back(sq);
    return &sq->GetItem(1).GetNestedDataSet();
}

// Geometry and rescale of one frame from the data sets that may carry them, first found wins.
Status frameGeometry(const std::vector<const gdcm::DataSet*>& position_sets,
                     const std::vector<const gdcm::DataSet*>& orientation_sets,
                     const std::vector<const gdcm::DataSet*>& spacing_sets,
                     const std::vector<const gdcm::DataSet*>& rescale_sets, DicomFrame* f) {
    const std::string where = f->where();
    for (const gdcm::DataSet* ds : position_sets) {
        if (!ds || f->have_position) continue;
        if (Status s =
                decimals(*ds, kPosition, "ImagePositionPatient", 3, where, f->position.data(), &f->have_position);
            !s.ok())
            return s;
    }
    for (const gdcm::DataSet* ds : orientation_sets) {
        if (!ds || f->have_orientation) continue;
        if (Status s = decimals(*ds, kOrientation, "ImageOrientationPatient", 6, where, f->orientation.data(),
                                &f->have_orientation);
            !s.ok())
            return s;
    }
    for (const gdcm::DataSet* ds : spacing_sets) {
        if (!ds || f->have_spacing) continue;
        if (Status s =
                decimals(*ds, kPixelSpacing, "PixelSpacing", 2, where, f->pixel_spacing.data(), &f->have_spacing);
            !s.ok())
            return s;
    }
    for (const gdcm::DataSet* ds : rescale_sets) {
        if (!ds) continue;
        bool have_slope = false, have_intercept = false;
        double slope = 1, intercept = 0;
        if (Status s = decimals(*ds, kSlope, "RescaleSlope", 1, where, &slope, &have_slope); !s.ok()) return s;
        if (Status s = decimals(*ds, kIntercept, "RescaleIntercept", 1, where, &intercept, &have_intercept); !s.ok())
            return s;
        if (have_slope || have_intercept) {
            f->slope = slope;
            f->intercept = intercept;
            break;
        }
    }
    return Status::success();
}

// The frame records of one file GDCM has read (headers only).
Status framesOf(const gdcm::File& file, const std::string& name, const VolumeLimits& limits,
                std::vector<DicomFrame>* out) {
    const gdcm::DataSet& ds = file.GetDataSet();
    DicomFrame base;
    base.file = name;
    base.transfer_syntax = stringValue(file.GetHeader(), kTransferSyntax);
    const gdcm::TransferSyntax ts(gdcm::TransferSyntax::GetTSType(base.transfer_syntax.c_str()));
    const bool big_endian = ts == gdcm::TransferSyntax::ExplicitVRBigEndian;
    base.series_uid = stringValue(ds, kSeriesUid);
    base.series_description = stringValue(ds, kSeriesDescription);
    base.rows = ushortValue(ds, kRows, big_endian);
    base.columns = ushortValue(ds, kColumns, big_endian);
    base.bits_allocated = int(ushortValue(ds, kBitsAllocated, big_endian));
    base.bits_stored = int(ushortValue(ds, kBitsStored, big_endian));
    base.high_bit = int(ushortValue(ds, kHighBit, big_endian));
    base.pixel_representation = int(ushortValue(ds, kPixelRepresentation, big_endian));
    base.samples_per_pixel = int(ushortValue(ds, kSamples, big_endian));
    if (base.samples_per_pixel < 0) base.samples_per_pixel = 1;
    base.photometric = stringValue(ds, kPhotometric);

    int64_t frames = 1;
    const std::string frames_text = stringValue(ds, kFrames);
    if (!frames_text.empty() && (!parseInt64(frames_text, &frames) || frames < 1))
        return errorAt(name, "NumberOfFrames", quoteForMessage(frames_text) + " is not a positive integer");
    if (frames > limits.max_dim)
        return errorAt(name, "NumberOfFrames",
                       std::to_string(frames) + " frames, more than the limit of " + std::to_string(limits.max_dim));
    base.frames_in_file = uint32_t(frames);

    std::vector<gdcm::SmartPointer<gdcm::SequenceOfItems>> keep;
    const gdcm::DataSet* shared = firstItem(ds, kSharedGroups, &keep);
    const gdcm::DataSet* shared_measures = shared ? firstItem(*shared, kPixelMeasures, &keep) : nullptr;
    const gdcm::DataSet* shared_orient = shared ? firstItem(*shared, kPlaneOrientation, &keep) : nullptr;
    const gdcm::DataSet* shared_rescale = shared ? firstItem(*shared, kValueTransformation, &keep) : nullptr;
    if (frames == 1 && !ds.FindDataElement(kPerFrameGroups)) {
        if (Status s = frameGeometry({&ds}, {&ds, shared_orient}, {&ds, shared_measures}, {&ds, shared_rescale}, &base);
            !s.ok())
            return s;
        out->push_back(base);
        return Status::success();
    }
    if (!ds.FindDataElement(kPerFrameGroups))
        return errorAt(name, "PerFrameFunctionalGroupsSequence",
                       "missing: a multi-frame file needs each frame's position (PlanePositionSequence)");
    gdcm::SmartPointer<gdcm::SequenceOfItems> per_frame = ds.GetDataElement(kPerFrameGroups).GetValueAsSQ();
    if (!per_frame || per_frame->GetNumberOfItems() != uint64_t(frames))
        return errorAt(name, "PerFrameFunctionalGroupsSequence",
                       std::to_string(per_frame ? per_frame->GetNumberOfItems() : 0) + " items for " +
                           std::to_string(frames) + " frames");
    for (int64_t i = 0; i < frames; ++i) {
        DicomFrame f = base;
        f.frame = uint32_t(i);
        const gdcm::DataSet& item = per_frame->GetItem(size_t(i) + 1).GetNestedDataSet();
        std::vector<gdcm::SmartPointer<gdcm::SequenceOfItems>> keep_frame;
        const gdcm::DataSet* position = firstItem(item, kPlanePosition, &keep_frame);
        const gdcm::DataSet* orient = firstItem(item, kPlaneOrientation, &keep_frame);
        const gdcm::DataSet* measures = firstItem(item, kPixelMeasures, &keep_frame);
        const gdcm::DataSet* rescale = firstItem(item, kValueTransformation, &keep_frame);
        if (Status s = frameGeometry({position}, {orient, shared_orient, &ds}, {measures, shared_measures, &ds},
                                     {rescale, shared_rescale, &ds}, &f);
            !s.ok())
            return s;
        out->push_back(std::move(f));
    }
    return Status::success();
}

}  // namespace

Status readDicomFrameHeaders(std::istream& is, const std::string& name, const VolumeLimits& limits, bool* not_dicom,
                             std::vector<DicomFrame>* out) {
    quietGdcm();
    *not_dicom = false;
    gdcm::Reader reader;
    reader.SetStream(is);
    bool ok = false;
    try {
        ok = reader.ReadSelectedTags(headerTags());
    } catch (const std::exception& e) {
        *not_dicom = true;
        return errorAt(name, "header", std::string("GDCM cannot read it: ") + e.what());
    }
    if (!ok) {
        *not_dicom = true;
        return errorAt(name, "header", "not a DICOM file GDCM can read (truncated or corrupt)");
    }
    try {
        return framesOf(reader.GetFile(), name, limits, out);
    } catch (const std::exception& e) {
        return errorAt(name, "header", std::string("GDCM cannot read it: ") + e.what());
    }
}

}  // namespace ibvr::baker::detail
