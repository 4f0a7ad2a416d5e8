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
// cannot decode, truncated files, deflated data sets, malformed element structures (the structure
// check, run before GDCM sees the bytes: GDCM asserts or crashes on some). Files that are not DICOM
// (README) and DICOM files without an image (DICOMDIR) are skipped, unless they carry the "DICM"
// preamble and still fail to read. Files are memory-mapped and read by GDCM from the mapping.
//
// This file holds the streams GDCM reads, the pixel decoding into the volume and the directory walk.
// Its parts elsewhere: the headers into frame records (dicom_headers.cpp), the element-structure
// check (dicom_structure.cpp), the
// child process GDCM runs in (dicom_isolate.cpp) and the series planner, which orders and places
// the slices from the frame records alone (dicom_series.cpp).
#include "dicom_read.h"

#include "dicom_gdcm.h"
#include "dicom_isolate.h"
#include "dicom_structure.h"
#include "grid_volume.h"
#include "volume_text.h"

#include <sys/stat.h>
#include <algorithm>
#include <cerrno>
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

// Files per series directory.
constexpr size_t kMaxSeriesFiles = 100000;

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

// The bytes of a file or of memory, their element structure checked (dicom_structure.h), as a stream
// for GDCM. *not_dicom: the bytes are not DICOM at all (empty, or the structure check failed
// without the DICM preamble to say they should be).
Status checkedStream(std::shared_ptr<FileMapping> map, const uint8_t* data, size_t size, const std::string& name,
                     bool* not_dicom, std::unique_ptr<BytesStream>* out) {
    *not_dicom = false;
    std::string ts;
    if (Status s = checkDicomStructure(data, size, name, &ts); !s.ok()) {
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

// GDCM's part (dicom_gdcm.h) is loaded here, in this process, before the child that runs it forks.
Status decodePixelsIsolated(std::istream& is, const DicomFrame& f, uint8_t* dst, uint64_t bytes) {
    const DicomGdcm* gdcm = nullptr;
    if (Status s = dicomGdcm(&gdcm); !s.ok()) return errorAt(f.file, "PixelData", s.message);
    return isolated(
        f.file, "PixelData", size_t(bytes), childMemoryCap(bytes),
        [&](uint8_t* out) { return gdcm->decode_pixels(is, f, out, bytes); },
        [&](const uint8_t* out, bool ok) {
            if (ok) std::memcpy(dst, out, size_t(bytes));
            return Status::success();
        });
}

// A frame record's fields through isolated()'s shared memory (PodWriter / PodReader,
// dicom_isolate.h): one list for both directions, so every DicomFrame field crosses, in one order.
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
// readDicomFrameHeaders in a child (isolated()): `input_bytes` is the file's size, which bounds what GDCM
// should need.
Status readHeadersIsolated(std::istream& is, const std::string& name, const VolumeLimits& limits, bool* not_dicom,
                           std::vector<DicomFrame>* out, uint64_t input_bytes) {
    const DicomGdcm* gdcm = nullptr;
    if (Status s = dicomGdcm(&gdcm); !s.ok()) return errorAt(name, "header", s.message);
    constexpr size_t kRecordsBytes = size_t(64) << 20;  // 64 MiB of frame records at most
    out->clear();
    *not_dicom = false;
    return isolated(
        name, "header", kRecordsBytes, childMemoryCap(input_bytes),
        [&](uint8_t* shared) {
            bool nd = false;
            std::vector<DicomFrame> frames;
            const Status st = gdcm->read_headers(is, name, limits, &nd, &frames);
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
