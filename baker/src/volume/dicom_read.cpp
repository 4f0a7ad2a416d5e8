// baker/src/volume/dicom_read.cpp: the DICOM reader (a directory holding one series' slices, or one
// multi-frame file), through GDCM (the library ITK and Slicer build on; nothing of DICOM is parsed
// here by hand). Safe for untrusted input as far as GDCM is (see docs/cli.md, "DICOM").
//
// Read: per frame SeriesInstanceUID, Rows, Columns, SamplesPerPixel = 1, PhotometricInterpretation
// MONOCHROME2 or MONOCHROME1 (values as stored, no inversion, as ITK does), BitsAllocated 8 or 16,
// BitsStored <= BitsAllocated with HighBit = BitsStored - 1 (the bits above are masked off and a
// signed value is sign-extended), PixelRepresentation, ImagePositionPatient, ImageOrientationPatient,
// PixelSpacing (row spacing \ column spacing), RescaleSlope / RescaleIntercept (the same for every
// slice). A multi-frame file takes these per frame from its functional groups (PlanePosition,
// PlaneOrientation, PixelMeasures, PixelValueTransformation; per-frame before shared before the top
// level). Slices are ordered by ImagePositionPatient along the normal rowdir x coldir (never by file
// name or InstanceNumber); the slice spacing comes from the positions (never SliceThickness).
// Voxel (i,j,k) sits at IPP_0 + i*colspacing*rowdir + j*rowspacing*coldir + k*dz*normal in patient
// LPS millimetres, taken as written, folded into ibvr's axis-aligned placement (volume.h).
//
// Refused, each with one line naming the file and the field: several series in one directory (each
// named), unequal sizes, pixel formats, orientations, spacings or rescales, a missing slice (a gap
// in the positions), duplicate positions, oblique orientations, colour, transfer syntaxes GDCM
// cannot decode, truncated files, deflated data sets, malformed element structures (StructureCheck,
// run before GDCM sees the bytes: GDCM asserts or crashes on some). Files that are not DICOM
// (README) and DICOM files without an image (DICOMDIR) are skipped, unless they carry the "DICM"
// preamble and still fail to read. Files are memory-mapped and read by GDCM from the mapping.
#include "dicom_read.h"

#include "grid_volume.h"
#include "volume_text.h"

#include <gdcmDataSet.h>
#include <gdcmImage.h>
#include <gdcmImageReader.h>
#include <gdcmJPEG2000Codec.h>
#include <gdcmJPEGCodec.h>
#include <gdcmJPEGLSCodec.h>
#include <gdcmRAWCodec.h>
#include <gdcmRLECodec.h>
#include <gdcmReader.h>
#include <gdcmSequenceOfItems.h>
#include <gdcmTrace.h>
#include <gdcmTransferSyntax.h>

#include <sys/mman.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>
#include <algorithm>
#include <cerrno>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <map>
#include <mutex>
#include <set>
#include <sstream>
#include <streambuf>

namespace ibvr::baker::detail {

namespace {

// Files per series directory, and the gap that counts as a missing slice (about 2x the spacing).
constexpr size_t kMaxSeriesFiles = 100000;
constexpr double kGapFactor = 1.5;
// Slice positions may differ from even spacing by this fraction of the spacing (scanners round
// positions to a few decimals); orientations must be axis-aligned to this, and agree across slices.
constexpr double kSpacingTolerance = 0.01;
constexpr double kOrientationTolerance = 1e-4;

// GDCM reports through a process-wide trace on std::cerr; a reader gives Status lines instead.
void quietGdcm() {
    static std::once_flag once;
    std::call_once(once, [] {
        gdcm::Trace::SetDebug(false);
        gdcm::Trace::SetWarning(false);
        gdcm::Trace::SetError(false);
    });
}

// An istream over bytes in memory, seekable (GDCM seeks). As a file's stream buffer does, it lets a
// seek go past the end (tellg then says where; reads there find the end): GDCM skips a value it is
// not asked to read with a seek, and the position after it is how a truncated file shows.
class MemoryBuf final : public std::streambuf {
public:
    MemoryBuf(const uint8_t* data, size_t size) {
        char* p = const_cast<char*>(reinterpret_cast<const char*>(data));
        setg(p, p, p + size);
    }

protected:
    pos_type seekoff(off_type off, std::ios_base::seekdir dir, std::ios_base::openmode which) override {
        if (!(which & std::ios_base::in)) return pos_type(off_type(-1));
        const off_type here = m_beyond >= 0 ? m_beyond : off_type(gptr() - eback());
        const off_type base = dir == std::ios_base::beg ? 0 : dir == std::ios_base::cur ? here : egptr() - eback();
        if (off > 0 && base > std::numeric_limits<off_type>::max() - off) return pos_type(off_type(-1));
        return seekpos(pos_type(base + off), which);
    }
    pos_type seekpos(pos_type pos, std::ios_base::openmode which) override {
        const off_type p = off_type(pos);
        if (!(which & std::ios_base::in) || p < 0) return pos_type(off_type(-1));
        const off_type size = egptr() - eback();
        m_beyond = p > size ? p : -1;
        setg(eback(), eback() + std::min(p, size), egptr());
        return pos;
    }
    std::streamsize xsgetn(char* s, std::streamsize n) override {
        m_beyond = -1;
        return std::streambuf::xsgetn(s, n);
    }
    int_type underflow() override {
        m_beyond = -1;
        return traits_type::eof();
    }

private:
    off_type m_beyond = -1;  // a position past the end a seek went to
};

// An istream over a mapped file or bytes in memory (the mapping lives as long as the stream).
class BytesStream final : public std::istream {
public:
    BytesStream(std::shared_ptr<FileMapping> map, const uint8_t* data, size_t size)
        : std::istream(nullptr), m_map(std::move(map)), m_buf(data, size) {
        rdbuf(&m_buf);
    }

private:
    std::shared_ptr<FileMapping> m_map;
    MemoryBuf m_buf;
};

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

bool hasDicmPreamble(const uint8_t* b, size_t n) { return n >= 132 && std::memcmp(b + 128, "DICM", 4) == 0; }

// ---- The element structure, checked before GDCM sees the bytes ---------------------------------
//
// Debian's GDCM is built with assert() on, and asserts (aborts the process) on some malformed
// element structures; it also allocates a value's declared length before reading it (a 4 GiB
// length in a 1 KiB file is a 4 GiB allocation). So the bytes are first walked element by element
// (tag, VR, length; values are not interpreted): every length must fit in what encloses it,
// sequences and items must nest and end properly, and the File Meta Information must be what the
// standard says (explicit VR little endian, group 0002, no sequences). This does not read any
// attribute; GDCM still does all of that.
class StructureCheck {
public:
    StructureCheck(const uint8_t* data, size_t size, const std::string& name) : m_p(data), m_size(size), m_name(name) {}

    Status run(std::string* transfer_syntax) {
        size_t pos = hasDicmPreamble(m_p, m_size) ? 132 : 0;
        // File Meta Information: explicit VR little endian, group 0002 only.
        std::string ts;
        bool have_meta = false;
        while (m_size - pos >= 4 && u16(pos, false) == 0x0002) {
            have_meta = true;
            Element e;
            if (Status s = header(pos, m_size, true, false, &e); !s.ok()) return s;
            if (e.vr == "SQ" || e.undefined)
                return errorAt(m_name, "File Meta Information", "a sequence or undefined length in group 0002");
            if (e.element == 0x0010) {
                ts.assign(reinterpret_cast<const char*>(m_p + e.value), size_t(e.length));
                while (!ts.empty() && (ts.back() == '\0' || ts.back() == ' ')) ts.pop_back();
            }
            pos = e.value + size_t(e.length);
        }
        if (m_size - pos < 8)
            return errorAt(m_name, "data set", "missing or truncated (at byte " + std::to_string(pos) + ")");
        bool explicit_vr = true, big = false;
        if (have_meta) {
            if (ts == "1.2.840.10008.1.2") explicit_vr = false;
            if (ts == "1.2.840.10008.1.2.2") big = true;
            if (ts == "1.2.840.10008.1.2.1.99")
                return errorAt(m_name, "TransferSyntaxUID",
                               "deflated data sets are not read (inflate it first, e.g. gdcmconv --raw)");
        } else {
            // No meta header: GDCM guesses explicit or implicit VR from the first element.
            explicit_vr = m_size - pos >= 6 && validVr(m_p + pos + 4);
        }
        *transfer_syntax = ts;
        m_rle = ts == "1.2.840.10008.1.2.5";
        return dataSet(pos, m_size, explicit_vr, big, false, 0, nullptr);
    }

private:
    struct Element {
        uint16_t group = 0, element = 0;
        std::string vr;
        uint64_t length = 0;
        bool undefined = false;
        size_t value = 0;  // offset of the value
    };

    uint16_t u16(size_t at, bool big) const {
        return big ? uint16_t(m_p[at] << 8 | m_p[at + 1]) : uint16_t(m_p[at] | m_p[at + 1] << 8);
    }
    uint32_t u32(size_t at, bool big) const {
        return big ? uint32_t(m_p[at]) << 24 | uint32_t(m_p[at + 1]) << 16 | uint32_t(m_p[at + 2]) << 8 | m_p[at + 3]
                   : uint32_t(m_p[at + 3]) << 24 | uint32_t(m_p[at + 2]) << 16 | uint32_t(m_p[at + 1]) << 8 | m_p[at];
    }
    // The VRs of PS3.5 6.2 (GDCM stops or asserts on any other pair of letters).
    static bool validVr(const uint8_t* v) {
        static const char* const kVrs[] = {"AE", "AS", "AT", "CS", "DA", "DS", "DT", "FD", "FL", "IS", "LO", "LT",
                                           "OB", "OD", "OF", "OL", "OV", "OW", "PN", "SH", "SL", "SQ", "SS", "ST",
                                           "SV", "TM", "UC", "UI", "UL", "UN", "UR", "US", "UT", "UV"};
        for (const char* vr : kVrs)
            if (v[0] == vr[0] && v[1] == vr[1]) return true;
        return false;
    }
    static bool longVr(const std::string& vr) {
        for (const char* l : {"OB", "OD", "OF", "OL", "OV", "OW", "SQ", "SV", "UC", "UN", "UR", "UT", "UV"})
            if (vr == l) return true;
        return false;
    }
    std::string at(size_t pos, const Element* e = nullptr) const {
        char b[64];
        if (e)
            std::snprintf(b, sizeof b, "element (%04x,%04x) at byte %zu", e->group, e->element, pos);
        else
            std::snprintf(b, sizeof b, "byte %zu", pos);
        return b;
    }

    // The element header at pos, inside [.., end); its value must fit before end.
    Status header(size_t pos, size_t end, bool explicit_vr, bool big, Element* e) const {
        if (end - pos < 8)
            return errorAt(m_name, "data set", "truncated: an element header at " + at(pos) + " is cut off");
        e->group = u16(pos, big);
        e->element = u16(pos + 2, big);
        const bool item_tag = e->group == 0xfffe;
        if (explicit_vr && !item_tag) {
            if (!validVr(m_p + pos + 4))
                return errorAt(m_name, "data set", "the VR of " + at(pos, e) + " is not a DICOM VR");
            e->vr.assign(reinterpret_cast<const char*>(m_p + pos + 4), 2);
            if (longVr(e->vr)) {
                if (end - pos < 12)
                    return errorAt(m_name, "data set", "truncated: the header of " + at(pos, e) + " is cut off");
                e->length = u32(pos + 8, big);
                e->value = pos + 12;
            } else {
                e->length = u16(pos + 6, big);
                e->value = pos + 8;
            }
        } else {
            e->length = u32(pos + 4, big);
            e->value = pos + 8;
        }
        e->undefined = e->length == 0xffffffffu;
        if (!e->undefined && e->length > end - e->value)
            return errorAt(m_name, e->group == 0x7fe0 ? "PixelData" : "data set",
                           "truncated: " + at(pos, e) + " declares " + std::to_string(e->length) + " bytes but only " +
                               std::to_string(end - e->value) + " follow");
        return Status::success();
    }

    // Elements in [pos, end) (a defined length), or up to the delimiter `until` (undefined length,
    // *stop receives the offset after it).
    Status dataSet(size_t pos, size_t end, bool explicit_vr, bool big, bool delimited, int depth, size_t* stop) {
        if (depth > kMaxDepth) return errorAt(m_name, "data set", "sequences nested more than 16 deep");
        while (pos < end) {
            Element e;
            if (Status s = header(pos, end, explicit_vr, big, &e); !s.ok()) return s;
            if (e.group == 0xfffe) {
                if (delimited && e.element == 0xe00d) {  // item delimitation
                    *stop = e.value;
                    return Status::success();
                }
                return errorAt(m_name, "data set", "an item tag where an element belongs, " + at(pos, &e));
            }
            const bool sequence = e.vr == "SQ" || (!explicit_vr && knownSequence(e)) || (e.undefined && e.vr == "UN");
            if (e.undefined) {
                if (e.group == 0x7fe0 && e.element == 0x0010 && depth == 0) {
                    if (Status s = fragments(e.value, end, big, &pos); !s.ok()) return s;
                    continue;
                }
                if (!sequence && explicit_vr)
                    return errorAt(m_name, "data set", "undefined length on " + at(pos, &e) + " (VR " + e.vr + ")");
                // An undefined-length UN is implicit VR little endian inside (PS3.5 6.2.2).
                if (Status s = items(e.value, end, e.vr == "UN" ? false : explicit_vr, e.vr == "UN" ? false : big, true,
                                     depth + 1, &pos);
                    !s.ok())
                    return s;
                continue;
            }
            if (sequence) {
                size_t ignored = 0;
                if (Status s = items(e.value, e.value + size_t(e.length), explicit_vr, big, false, depth + 1, &ignored);
                    !s.ok())
                    return s;
            }
            pos = e.value + size_t(e.length);
        }
        if (delimited) return errorAt(m_name, "data set", "truncated: an item has no end (no item delimitation)");
        return Status::success();
    }

    // The items of a sequence in [pos, end) or up to its delimiter.
    Status items(size_t pos, size_t end, bool explicit_vr, bool big, bool delimited, int depth, size_t* stop) {
        while (pos < end) {
            Element e;
            if (Status s = header(pos, end, false, big, &e); !s.ok()) return s;
            if (e.group != 0xfffe)
                return errorAt(m_name, "data set", "a sequence holds " + at(pos, &e) + ", not an item");
            if (e.element == 0xe0dd && delimited) {
                *stop = e.value;
                return Status::success();
            }
            if (e.element != 0xe000) return errorAt(m_name, "data set", "unexpected " + at(pos, &e) + " in a sequence");
            if (e.undefined) {
                if (Status s = dataSet(e.value, end, explicit_vr, big, true, depth, &pos); !s.ok()) return s;
            } else {
                if (Status s = dataSet(e.value, e.value + size_t(e.length), explicit_vr, big, false, depth, nullptr);
                    !s.ok())
                    return s;
                pos = e.value + size_t(e.length);
            }
        }
        if (delimited)
            return errorAt(m_name, "data set", "truncated: a sequence has no end (no sequence delimitation)");
        return Status::success();
    }

    // Encapsulated pixel data: items of defined length up to the sequence delimiter.
    Status fragments(size_t pos, size_t end, bool big, size_t* stop) const {
        bool first = true;  // the basic offset table
        while (pos < end) {
            Element e;
            if (Status s = header(pos, end, false, big, &e); !s.ok()) return s;
            if (e.group == 0xfffe && e.element == 0xe0dd) {
                *stop = e.value;
                return Status::success();
            }
            if (e.group != 0xfffe || e.element != 0xe000 || e.undefined)
                return errorAt(m_name, "PixelData",
                               "encapsulated pixel data holds " + at(pos, &e) + ", not a fragment");
            if (m_rle && !first)
                if (Status s = rleHeader(e.value, size_t(e.length)); !s.ok()) return s;
            first = false;
            pos = e.value + size_t(e.length);
        }
        return errorAt(m_name, "PixelData", "truncated: the encapsulated pixel data has no end");
    }

    // An RLE fragment's header (PS3.5 G.5): 1 to 15 segments, offsets from 64 on, ascending, inside the
    // fragment. GDCM's RLE decoder indexes its offset table by the segment count unchecked (a SEGV).
    Status rleHeader(size_t at_byte, size_t length) const {
        if (length < 64)
            return errorAt(m_name, "PixelData",
                           "an RLE fragment of " + std::to_string(length) + " bytes has no header");
        const uint32_t n = u32(at_byte, false);
        if (n < 1 || n > 15)
            return errorAt(m_name, "PixelData",
                           "an RLE fragment has " + std::to_string(n) + " segments (1 to 15 allowed)");
        uint32_t previous = 64;
        for (uint32_t k = 0; k < n; ++k) {
            const uint32_t off = u32(at_byte + 4 + 4 * k, false);
            if ((k == 0 && off != 64) || off < previous || off >= length)
                return errorAt(m_name, "PixelData",
                               "RLE segment " + std::to_string(k) + " offset " + std::to_string(off) +
                                   " is not in ascending order inside the " + std::to_string(length) +
                                   "-byte fragment");
            previous = off;
        }
        return Status::success();
    }

    // Sequences the reader looks into, recognised by tag where the VR is not written (implicit VR).
    static bool knownSequence(const Element& e) {
        const uint32_t t = uint32_t(e.group) << 16 | e.element;
        return t == 0x52009229 || t == 0x52009230 || t == 0x00289110 || t == 0x00209113 || t == 0x00209116 ||
               t == 0x00289145;
    }

    static constexpr int kMaxDepth = 16;
    bool m_rle = false;
    const uint8_t* m_p;
    size_t m_size;
    const std::string& m_name;
};

// Reads the headers of a file or memory stream. *not_dicom: GDCM could not read it as DICOM at all.
Status readHeaders(std::istream& is, const std::string& name, const VolumeLimits& limits, bool* not_dicom,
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

// The bytes of a file or of memory, their element structure checked (StructureCheck), as a stream
// for GDCM. *not_dicom: the bytes are not DICOM at all (empty, or the structure check failed
// without the DICM preamble to say they should be).
Status checkedStream(std::shared_ptr<FileMapping> map, const uint8_t* data, size_t size, const std::string& name,
                     bool* not_dicom, std::unique_ptr<BytesStream>* out) {
    *not_dicom = false;
    std::string ts;
    if (Status s = StructureCheck(data, size, name).run(&ts); !s.ok()) {
        *not_dicom = !hasDicmPreamble(data, size);
        return s;
    }
    *out = std::make_unique<BytesStream>(std::move(map), data, size);
    return Status::success();
}

bool hasDicmPreambleOf(const std::string& path) {
    std::ifstream f(path, std::ios::binary);
    uint8_t head[132] = {};
    f.read(reinterpret_cast<char*>(head), sizeof head);
    return hasDicmPreamble(head, size_t(f.gcount()));
}

Status mappedStream(const std::string& path, bool* not_dicom, std::unique_ptr<BytesStream>* out) {
    std::shared_ptr<FileMapping> map;
    *not_dicom = false;
    if (Status s = FileMapping::open(path, "file", &map); !s.ok()) return s;
    if (map->size() == 0) {
        *not_dicom = true;
        return errorAt(path, "file", "empty");
    }
    const uint8_t* data = map->data();
    const size_t size = size_t(map->size());
    return checkedStream(std::move(map), data, size, path, not_dicom, out);
}

// Which GDCM codec decodes a transfer syntax; "" when none of them does.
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

#if defined(__SANITIZE_ADDRESS__)
#define IBVR_DICOM_ASAN 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define IBVR_DICOM_ASAN 1
#endif
#endif
#ifdef IBVR_DICOM_ASAN
#include <sanitizer/common_interface_defs.h>
#endif

// GDCM in a child process. GDCM, as Debian builds it, asserts (aborts) or crashes on some hostile
// input (a JPEG-LS stream larger than its frame), and re-reading a data set it failed to read as
// big endian it can allocate a value's 32-bit length (4 GiB) for a file of a kilobyte (both found by
// fuzz_dicom; tests/corpus/dicom_gdcm_findings). No check of ours foresees every such path, so each
// file's headers and pixels are read by a child process that writes its result into memory shared
// with this one: a child that dies is one line naming the file and the signal, never a dead bake,
// and the child's address space is capped (not under AddressSanitizer, whose shadow memory needs
// it all) so no length field makes it allocate without bound. One fork per file read, before the
// bake's own threads start; the cost is a fraction of a millisecond.
//
// `work` writes at most `capacity` bytes at the pointer it gets and returns its Status; `take` gets
// those bytes in this process and whether work succeeded (a failing work may still leave facts
// there), unless the child died; the result is work's error, or take's.
Status isolated(const std::string& file, const char* field, size_t capacity, uint64_t memory_cap,
                const std::function<Status(uint8_t*)>& work,
                const std::function<Status(const uint8_t*, bool ok)>& take) {
    constexpr size_t kMessage = 4096;  // the child's status line, after its output
    const size_t shared_size = capacity + kMessage;
    void* shared = ::mmap(nullptr, shared_size, PROT_READ | PROT_WRITE, MAP_SHARED | MAP_ANONYMOUS, -1, 0);
    if (shared == MAP_FAILED) return errorAt(file, field, "out of memory for the decoded data");
    struct Unmap {
        void* p;
        size_t n;
        ~Unmap() { ::munmap(p, n); }
    } unmap{shared, shared_size};
    uint8_t* output = static_cast<uint8_t*>(shared);
    char* message = reinterpret_cast<char*>(output + capacity);
    message[0] = 0;
    std::fflush(nullptr);
    const pid_t pid = ::fork();
    if (pid < 0) {  // no process to spare: do it here
        const Status st = work(output);
        const Status taken = take(output, st.ok());
        return st.ok() ? taken : st;
    }
    if (pid == 0) {
        // A crash here is the parent's error to report, not a crash of the process: no handler
        // (a sanitizer's or a fuzzer's) may report it or write it down as its own.
        for (int sig : {SIGABRT, SIGSEGV, SIGBUS, SIGFPE, SIGILL, SIGTRAP}) std::signal(sig, SIG_DFL);
#ifdef IBVR_DICOM_ASAN
        __sanitizer_set_death_callback([] { ::_exit(3); });
        (void)memory_cap;
#else
        struct rlimit rl;
        if (::getrlimit(RLIMIT_AS, &rl) == 0) {
            rl.rlim_cur = std::min<rlim_t>(rl.rlim_max, rlim_t(memory_cap));
            ::setrlimit(RLIMIT_AS, &rl);
        }
#endif
        Status st;
        try {
            st = work(output);
        } catch (...) {
            st = errorAt(file, field, "GDCM ran out of memory (corrupt or hostile lengths)");
        }
        const std::string m = st.ok() ? std::string("K") : "E" + st.message;
        std::memcpy(message, m.data(), std::min(m.size(), kMessage - 1));
        message[std::min(m.size(), kMessage - 1)] = 0;
        ::_exit(0);
    }
    int status = 0;
    while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
    }
    if (WIFSIGNALED(status))
        return errorAt(
            file, field,
            "GDCM died reading it (signal " + std::to_string(WTERMSIG(status)) + "): corrupt or hostile data");
    if (!WIFEXITED(status) || WEXITSTATUS(status) != 0 || (message[0] != 'K' && message[0] != 'E'))
        return errorAt(file, field, "GDCM's reading process failed (corrupt or hostile data)");
    const bool ok = message[0] == 'K';
    const Status taken = take(output, ok);
    return ok ? taken : Status::error(std::string(message + 1));
}

// The address space a child reading `bytes` of input may use: GDCM's copies of it and room for its
// codecs and tables.
uint64_t childMemoryCap(uint64_t bytes) {
    return std::min<uint64_t>(uint64_t(1) << 46, 4 * bytes + (uint64_t(1) << 30));
}

Status decodePixelsIsolated(std::istream& is, const DicomFrame& f, uint8_t* dst, uint64_t bytes) {
    return isolated(
        f.file, "PixelData", size_t(bytes), childMemoryCap(bytes),
        [&](uint8_t* out) { return decodePixels(is, f, out, bytes); },
        [&](const uint8_t* out, bool ok) {
            if (ok) std::memcpy(dst, out, size_t(bytes));
            return Status::success();
        });
}

// Frame records through the shared memory of isolated(): a count, then per record its fields
// (strings as a length and bytes), preceded by the not-DICOM flag.
class RecordWriter {
public:
    RecordWriter(uint8_t* p, size_t n) : m_p(p), m_end(p + n) {}
    template <typename T>
    void pod(const T& v) {
        bytes(&v, sizeof v);
    }
    void str(const std::string& v) {
        pod(uint32_t(v.size()));
        bytes(v.data(), v.size());
    }
    bool ok() const { return m_ok; }

private:
    void bytes(const void* d, size_t n) {
        if (!m_ok || n > size_t(m_end - m_p)) {
            m_ok = false;
            return;
        }
        std::memcpy(m_p, d, n);
        m_p += n;
    }
    uint8_t* m_p;
    uint8_t* m_end;
    bool m_ok = true;
};
class RecordReader {
public:
    RecordReader(const uint8_t* p, size_t n) : m_p(p), m_end(p + n) {}
    template <typename T>
    void pod(T* v) {
        bytes(v, sizeof *v);
    }
    void str(std::string* v) {
        uint32_t n = 0;
        pod(&n);
        if (!m_ok || n > size_t(m_end - m_p)) {
            m_ok = false;
            return;
        }
        v->assign(reinterpret_cast<const char*>(m_p), n);
        m_p += n;
    }
    bool ok() const { return m_ok; }

private:
    void bytes(void* d, size_t n) {
        if (!m_ok || n > size_t(m_end - m_p)) {
            m_ok = false;
            return;
        }
        std::memcpy(d, m_p, n);
        m_p += n;
    }
    const uint8_t* m_p;
    const uint8_t* m_end;
    bool m_ok = true;
};

template <typename IO, typename Frame>
void frameFields(IO& io, Frame& f) {
    io.str(f.file);
    io.pod(f.frame);
    io.pod(f.frames_in_file);
    io.str(f.series_uid);
    io.str(f.series_description);
    io.str(f.transfer_syntax);
    io.pod(f.rows);
    io.pod(f.columns);
    io.pod(f.bits_allocated);
    io.pod(f.bits_stored);
    io.pod(f.high_bit);
    io.pod(f.pixel_representation);
    io.pod(f.samples_per_pixel);
    io.str(f.photometric);
    io.pod(f.have_position);
    io.pod(f.have_orientation);
    io.pod(f.have_spacing);
    io.pod(f.position);
    io.pod(f.orientation);
    io.pod(f.pixel_spacing);
    io.pod(f.slope);
    io.pod(f.intercept);
}
struct PodWriter {  // RecordWriter's interface over const fields
    RecordWriter& w;
    template <typename T>
    void pod(const T& v) {
        w.pod(v);
    }
    void str(const std::string& v) { w.str(v); }
};
struct PodReader {
    RecordReader& r;
    template <typename T>
    void pod(T& v) {
        r.pod(&v);
    }
    void str(std::string& v) { r.str(&v); }
};

// readHeaders in a child (isolated()): `input_bytes` is the file's size, which bounds what GDCM
// should need.
Status readHeadersIsolated(std::istream& is, const std::string& name, const VolumeLimits& limits, bool* not_dicom,
                           std::vector<DicomFrame>* out, uint64_t input_bytes) {
    constexpr size_t kRecordsBytes = size_t(64) << 20;  // 64 MiB of frame records at most
    out->clear();
    *not_dicom = false;
    return isolated(
        name, "header", kRecordsBytes, childMemoryCap(input_bytes),
        [&](uint8_t* shared) {
            bool nd = false;
            std::vector<DicomFrame> frames;
            const Status st = readHeaders(is, name, limits, &nd, &frames);
            RecordWriter w(shared, kRecordsBytes);
            PodWriter pw{w};
            w.pod(uint8_t(nd ? 1 : 0));
            w.pod(uint64_t(frames.size()));
            for (const DicomFrame& f : frames) frameFields(pw, f);
            if (st.ok() && !w.ok()) return errorAt(name, "header", "too many frames to describe");
            return st;
        },
        [&](const uint8_t* shared, bool ok) {
            RecordReader r(shared, kRecordsBytes);
            PodReader pr{r};
            uint8_t nd = 0;
            uint64_t count = 0;
            r.pod(&nd);
            r.pod(&count);
            *not_dicom = nd != 0;
            if (!ok) return Status::success();
            if (!r.ok() || count > kRecordsBytes / 64)
                return errorAt(name, "header", "the reading process's records are damaged");
            out->resize(size_t(count));
            for (DicomFrame& f : *out) frameFields(pr, f);
            if (!r.ok()) return errorAt(name, "header", "the reading process's records are damaged");
            return Status::success();
        });
}

// Keeps the BitsStored low bits of each sample, sign-extended when signed (bits above HighBit may
// hold overlays or garbage; GDCM's raw codec leaves them to the caller).
void fixStoredBits(uint8_t* p, uint64_t samples, int bits_allocated, int bits_stored, bool is_signed) {
    if (bits_stored >= bits_allocated) return;
    const uint32_t mask = (1u << bits_stored) - 1, sign = 1u << (bits_stored - 1);
    auto fix = [&](uint32_t v) -> uint32_t {
        v &= mask;
        if (is_signed && (v & sign)) v |= ~mask;
        return v;
    };
    if (bits_allocated == 8) {
        for (uint64_t i = 0; i < samples; ++i) p[i] = uint8_t(fix(p[i]));
    } else {
        for (uint64_t i = 0; i < samples; ++i) {
            uint16_t v;
            std::memcpy(&v, p + 2 * i, 2);
            v = uint16_t(fix(v));
            std::memcpy(p + 2 * i, &v, 2);
        }
    }
}

// Puts slot k of the buffer (slices in file frame order) into slice order: slot k receives frame order[k].
Status permuteSlices(uint8_t* base, uint64_t slice_bytes, const std::vector<size_t>& frame_of_slot,
                     const std::string& name) {
    const size_t n = frame_of_slot.size();
    std::vector<char> done(n, 0);
    std::vector<uint8_t> tmp;
    try {
        tmp.resize(size_t(slice_bytes));
    } catch (const std::bad_alloc&) {
        return errorAt(name, "PixelData", "out of memory for one slice");
    }
    for (size_t start = 0; start < n; ++start) {
        if (done[start] || frame_of_slot[start] == start) continue;
        std::memcpy(tmp.data(), base + start * slice_bytes, size_t(slice_bytes));
        size_t j = start;
        for (;;) {
            done[j] = 1;
            const size_t src = frame_of_slot[j];
            if (src == start) {
                std::memcpy(base + j * slice_bytes, tmp.data(), size_t(slice_bytes));
                break;
            }
            std::memcpy(base + j * slice_bytes, base + src * slice_bytes, size_t(slice_bytes));
            j = src;
        }
    }
    return Status::success();
}

// The planned volume's voxels, decoded file by file into a scratch buffer; `open` gives each file's stream.
Status decodeSeries(const std::vector<DicomFrame>& frames, const DicomPlan& plan, const std::string& name,
                    const std::function<Status(const DicomFrame&, std::unique_ptr<std::istream>*)>& open,
                    std::unique_ptr<Volume>* out) {
    const PayloadLayout& layout = plan.layout;
    VolumeInfo info;
    if (Status s = placedVolumeInfo(layout, name, "ImagePositionPatient", &info); !s.ok()) return s;
    const uint64_t total = payloadBytes(layout);
    const uint64_t slice_bytes = total / uint64_t(layout.file_dims[2]);
    ScratchBuffer buffer;
    if (Status s = ScratchBuffer::create(total, "the decoded voxels of " + name, &buffer); !s.ok()) return s;
    const bool one_file = frames.front().frames_in_file > 1;
    if (one_file) {
        std::unique_ptr<std::istream> is;
        if (Status s = open(frames.front(), &is); !s.ok()) return s;
        if (Status s = decodePixelsIsolated(*is, frames.front(), buffer.data(), total); !s.ok()) return s;
        std::vector<size_t> frame_of_slot(plan.order.size());
        for (size_t k = 0; k < plan.order.size(); ++k) frame_of_slot[k] = frames[plan.order[k]].frame;
        if (Status s = permuteSlices(buffer.data(), slice_bytes, frame_of_slot, name); !s.ok()) return s;
    } else {
        for (size_t k = 0; k < plan.order.size(); ++k) {
            const DicomFrame& f = frames[plan.order[k]];
            std::unique_ptr<std::istream> is;
            if (Status s = open(f, &is); !s.ok()) return s;
            if (Status s = decodePixelsIsolated(*is, f, buffer.data() + k * slice_bytes, slice_bytes); !s.ok())
                return s;
        }
    }
    fixStoredBits(buffer.data(), total / scalarTypeSize(layout.type), int(scalarTypeSize(layout.type)) * 8,
                  plan.bits_stored, plan.is_signed);
    buffer.doneWriting();
    const bool host_big = [] {
        const uint16_t one = 1;
        uint8_t b;
        std::memcpy(&b, &one, 1);
        return b == 0;
    }();
    auto volume = std::make_unique<GridVolume>(std::move(info), std::move(buffer), gridLayoutFor(layout, host_big));
    if (Status s = volume->scanRange(0, name, "PixelData"); !s.ok()) return s;
    *out = std::move(volume);
    return Status::success();
}

}  // namespace

std::string DicomFrame::where() const { return frames_in_file > 1 ? file + " frame " + std::to_string(frame) : file; }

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

Status parseDicomHeaders(const uint8_t* data, size_t size, const std::string& name, const VolumeLimits& limits,
                         std::vector<DicomFrame>* out) {
    bool not_dicom = false;
    std::unique_ptr<BytesStream> is;
    if (Status s = checkedStream(nullptr, data, size, name, &not_dicom, &is); !s.ok()) return s;
    return readHeadersIsolated(*is, name, limits, &not_dicom, out, size);
}

Status readDicomMemory(const uint8_t* data, size_t size, const std::string& name, const VolumeLimits& limits,
                       std::unique_ptr<Volume>* out) {
    std::vector<DicomFrame> frames;
    if (Status s = parseDicomHeaders(data, size, name, limits, &frames); !s.ok()) return s;
    DicomPlan plan;
    if (Status s = planDicomSeries(frames, name, limits, &plan); !s.ok()) return s;
    const uint64_t voxels =
        uint64_t(plan.layout.file_dims[0]) * uint64_t(plan.layout.file_dims[1]) * uint64_t(plan.layout.file_dims[2]);
    if (voxels > limits.max_voxels)
        return errorAt(name, "Columns, Rows, slices",
                       std::to_string(voxels) + " voxels, more than the limit of " + std::to_string(limits.max_voxels) +
                           " for a volume parsed from memory");
    return decodeSeries(
        frames, plan, name,
        [&](const DicomFrame&, std::unique_ptr<std::istream>* is) {
            *is = std::make_unique<BytesStream>(nullptr, data, size);
            return Status::success();
        },
        out);
}

Status readDicom(const std::string& path, bool directory, const VolumeLimits& limits, std::unique_ptr<Volume>* out) {
    namespace fs = std::filesystem;
    // A file may hold the headers of a whole volume (multi-frame) but not more than the payload cap.
    uint64_t max_file = 0;
    if (addOverflow(limits.max_payload_bytes, limits.max_header_bytes, &max_file)) max_file = UINT64_MAX;
    std::vector<std::string> files;
    if (directory) {
        std::error_code ec;
        fs::directory_iterator it(path, ec), end;
        if (ec) return errorAt(path, "directory", "cannot list: " + ec.message());
        for (; it != end; it.increment(ec)) {
            if (ec) return errorAt(path, "directory", "cannot list: " + ec.message());
            std::error_code ec2;
            if (!it->is_regular_file(ec2)) continue;  // sub-directories, links to nowhere, sockets
            if (files.size() == kMaxSeriesFiles)
                return errorAt(path, "directory",
                               "more than " + std::to_string(kMaxSeriesFiles) +
                                   " files; a series directory holds one "
                                   "series' slices");
            files.push_back(it->path().string());
        }
        std::sort(files.begin(), files.end());  // deterministic messages; slice order comes from positions
    } else {
        files.push_back(path);
    }

    // Headers of every file, grouped by series.
    std::map<std::string, std::vector<DicomFrame>> series;
    std::map<std::string, std::string> description;
    size_t skipped = 0;
    for (const std::string& file : files) {
        struct stat st {};
        if (::stat(file.c_str(), &st) != 0)
            return errorAt(file, "file", std::string("cannot open: ") + std::strerror(errno));
        if (uint64_t(st.st_size) > max_file)
            return errorAt(file, "file",
                           std::to_string(st.st_size) + " bytes, more than the limit of " + std::to_string(max_file));
        std::vector<DicomFrame> frames;
        bool not_dicom = false;
        std::unique_ptr<BytesStream> is;
        Status s = mappedStream(file, &not_dicom, &is);
        if (s.ok()) {
            s = readHeadersIsolated(*is, file, limits, &not_dicom, &frames, uint64_t(st.st_size));
            if (!s.ok() && not_dicom && is) not_dicom = !hasDicmPreambleOf(file);
        }
        if (!s.ok()) {
            if (directory && not_dicom) {
                ++skipped;  // README, a thumbnail: not DICOM at all
                continue;
            }
            return s;
        }
        if (frames.empty() || frames[0].rows < 0 || frames[0].columns < 0) {
            if (directory) {
                ++skipped;  // DICOM without an image: DICOMDIR, a report
                continue;
            }
            return errorAt(file, "Rows", "missing: the file holds no image");
        }
        const std::string uid = frames[0].series_uid;
        if (!description.count(uid)) description[uid] = frames[0].series_description;
        auto& dst = series[uid];
        for (DicomFrame& f : frames) dst.push_back(std::move(f));
    }
    if (series.empty())
        return errorAt(path, "directory",
                       "no DICOM image files (" + std::to_string(files.size()) + " files, " + std::to_string(skipped) +
                           " of them skipped as not DICOM or not an image)");
    if (series.size() > 1) {
        std::string list;
        for (const auto& [uid, frames] : series) {
            std::set<std::string> names;
            for (const DicomFrame& f : frames) names.insert(f.file);
            if (!list.empty()) list += "; ";
            list += quoteForMessage(uid.empty() ? "(none)" : uid, 80) + " " +
                    quoteForMessage(description[uid].empty() ? "(no description)" : description[uid]) + " with " +
                    std::to_string(names.size()) + " file" + (names.size() == 1 ? "" : "s");
        }
        return errorAt(
            path, "SeriesInstanceUID",
            std::to_string(series.size()) + " series in one directory (give a directory holding one series): " + list);
    }
    const std::vector<DicomFrame>& frames = series.begin()->second;
    DicomPlan plan;
    if (Status s = planDicomSeries(frames, path, limits, &plan); !s.ok()) return s;
    return decodeSeries(
        frames, plan, path,
        [&](const DicomFrame& f, std::unique_ptr<std::istream>* is) {
            // Mapped and checked again: the file may have changed since its header was read.
            bool not_dicom = false;
            std::unique_ptr<BytesStream> stream;
            if (Status s = mappedStream(f.file, &not_dicom, &stream); !s.ok()) return s;
            *is = std::move(stream);
            return Status::success();
        },
        out);
}

}  // namespace ibvr::baker::detail
