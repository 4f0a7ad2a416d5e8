// baker/src/volume/volume.cpp: MemoryVolume, scalar type names, and the loadVolume / parseVolumeFromMemory
// dispatch (by extension, then by magic bytes) to the per-format readers.
#include "volume_io.h"
#include "volume_text.h"

#include <sys/stat.h>
#include <cerrno>
#include <cstring>
#include <stdexcept>

namespace ibvr::baker {

const char* scalarTypeName(ScalarType t) {
    switch (t) {
        case ScalarType::Int8: return "int8";
        case ScalarType::UInt8: return "uint8";
        case ScalarType::Int16: return "int16";
        case ScalarType::UInt16: return "uint16";
        case ScalarType::Int32: return "int32";
        case ScalarType::UInt32: return "uint32";
        case ScalarType::Float32: return "float";
        case ScalarType::Float64: return "double";
    }
    return "?";
}

const char* volumeStorageName(VolumeStorage s) {
    switch (s) {
        case VolumeStorage::Memory: return "in memory (float)";
        case VolumeStorage::Mapped: return "memory-mapped file";
        case VolumeStorage::DecodedMemory: return "decoded into memory";
        case VolumeStorage::DecodedFile: return "decoded into a scratch file";
    }
    return "?";
}

size_t scalarTypeSize(ScalarType t) {
    switch (t) {
        case ScalarType::Int8:
        case ScalarType::UInt8: return 1;
        case ScalarType::Int16:
        case ScalarType::UInt16: return 2;
        case ScalarType::Int32:
        case ScalarType::UInt32:
        case ScalarType::Float32: return 4;
        case ScalarType::Float64: return 8;
    }
    return 1;
}

bool parseScalarTypeName(const std::string& name, ScalarType* out) {
    // Every spelling NRRD0005 lists for these types, plus the open-scivis / numpy names.
    struct Alias {
        const char* name;
        ScalarType type;
    };
    static const Alias kAliases[] = {
        {"signed char", ScalarType::Int8},
        {"int8", ScalarType::Int8},
        {"int8_t", ScalarType::Int8},
        {"char", ScalarType::Int8},
        {"uchar", ScalarType::UInt8},
        {"unsigned char", ScalarType::UInt8},
        {"uint8", ScalarType::UInt8},
        {"uint8_t", ScalarType::UInt8},
        {"short", ScalarType::Int16},
        {"short int", ScalarType::Int16},
        {"signed short", ScalarType::Int16},
        {"signed short int", ScalarType::Int16},
        {"int16", ScalarType::Int16},
        {"int16_t", ScalarType::Int16},
        {"ushort", ScalarType::UInt16},
        {"unsigned short", ScalarType::UInt16},
        {"unsigned short int", ScalarType::UInt16},
        {"uint16", ScalarType::UInt16},
        {"uint16_t", ScalarType::UInt16},
        {"int", ScalarType::Int32},
        {"signed int", ScalarType::Int32},
        {"int32", ScalarType::Int32},
        {"int32_t", ScalarType::Int32},
        {"uint", ScalarType::UInt32},
        {"unsigned int", ScalarType::UInt32},
        {"uint32", ScalarType::UInt32},
        {"uint32_t", ScalarType::UInt32},
        {"float", ScalarType::Float32},
        {"float32", ScalarType::Float32},
        {"double", ScalarType::Float64},
        {"float64", ScalarType::Float64},
    };
    // Collapse runs of blanks so "unsigned  short" matches as NRRD readers do.
    std::string norm;
    for (char c : detail::toLower(detail::trim(name))) {
        if (c == ' ' || c == '\t') {
            if (!norm.empty() && norm.back() != ' ') norm += ' ';
        } else {
            norm += c;
        }
    }
    for (const Alias& a : kAliases) {
        if (norm == a.name) {
            *out = a.type;
            return true;
        }
    }
    return false;
}

MemoryVolume::MemoryVolume(VolumeInfo info, std::vector<float> voxels)
    : m_info(std::move(info)), m_voxels(std::move(voxels)) {
    if (m_voxels.size() != m_info.voxelCount())
        throw std::invalid_argument("MemoryVolume: voxel count does not match dims");
}

Status MemoryVolume::readBox(int64_t x0, int64_t y0, int64_t z0, int64_t nx, int64_t ny, int64_t nz, float* dst) const {
    const auto& d = m_info.dims;
    if (x0 < 0 || y0 < 0 || z0 < 0 || nx < 0 || ny < 0 || nz < 0 || nx > d[0] - x0 || ny > d[1] - y0 || nz > d[2] - z0)
        throw std::out_of_range("MemoryVolume::readBox: box outside the grid");
    for (int64_t z = 0; z < nz; ++z) {
        for (int64_t y = 0; y < ny; ++y) {
            const float* src =
                m_voxels.data() + (size_t(z0 + z) * size_t(d[1]) + size_t(y0 + y)) * size_t(d[0]) + size_t(x0);
            std::memcpy(dst, src, size_t(nx) * sizeof(float));
            dst += nx;
        }
    }
    return Status::success();
}

namespace {

using detail::ReadRequest;

bool looksLikeNrrd(const uint8_t* b, size_t n) { return n >= 7 && std::memcmp(b, "NRRD000", 7) == 0; }
bool looksLikeGzip(const uint8_t* b, size_t n) { return n >= 2 && b[0] == 0x1f && b[1] == 0x8b; }
bool looksLikeNifti(const uint8_t* b, size_t n) {
    if (n < 348) return false;
    uint32_t le = uint32_t(b[0]) | uint32_t(b[1]) << 8 | uint32_t(b[2]) << 16 | uint32_t(b[3]) << 24;
    uint32_t be = uint32_t(b[3]) | uint32_t(b[2]) << 8 | uint32_t(b[1]) << 16 | uint32_t(b[0]) << 24;
    return le == 348 || be == 348;
}
bool looksLikeDicom(const uint8_t* b, size_t n) { return n >= 132 && std::memcmp(b + 128, "DICM", 4) == 0; }
bool looksLikeMetaImage(const uint8_t* b, size_t n) {
    std::string_view head(reinterpret_cast<const char*>(b), n < 4096 ? n : 4096);
    for (const char* key : {"ObjectType", "NDims", "DimSize", "ElementType"}) {
        size_t p = head.find(key);
        if (p != std::string_view::npos && (p == 0 || head[p - 1] == '\n')) return true;
    }
    return false;
}

Status dispatch(VolumeFormat format, const ReadRequest& req, std::unique_ptr<Volume>* out) {
    switch (format) {
        case VolumeFormat::Nrrd: return detail::readNrrd(req, out);
        case VolumeFormat::MetaImage: return detail::readMetaImage(req, out);
        case VolumeFormat::Nifti: return detail::readNifti(req, out);
        case VolumeFormat::Vti: return detail::readVti(req, out);
        default: break;
    }
    return detail::errorAt(req.name, "format", "not a volume this reader knows");
}

// A selection the format has no use for (see VolumeSelection).
Status refuseSelection(const std::string& path, const char* formats, const VolumeSelection& select) {
    if (!select.array.empty())
        return detail::errorAt(path, "--array", std::string(formats) + " hold one array; there is nothing to select");
    if (select.level != 0)
        return detail::errorAt(path, "--resolution-level", std::string(formats) + " hold one resolution level");
    return Status::success();
}

VolumeFormat sniff(const uint8_t* b, size_t n) {
    if (looksLikeNrrd(b, n)) return VolumeFormat::Nrrd;
    if (looksLikeNifti(b, n) || looksLikeGzip(b, n)) return VolumeFormat::Nifti;
    if (looksLikeMetaImage(b, n)) return VolumeFormat::MetaImage;
    if (detail::looksLikeVti(b, n)) return VolumeFormat::Vti;
    return VolumeFormat::Auto;
}

}  // namespace

Status loadVolume(const std::string& path, std::unique_ptr<Volume>* out, const VolumeLimits& limits,
                  const RawHints* raw, const VolumeSelection& select) {
    out->reset();
    if (select.level < 0)
        return Status::error(path + ": --resolution-level: " + std::to_string(select.level) + " is negative");
    struct stat st {};
    if (::stat(path.c_str(), &st) != 0) return Status::error(path + ": cannot open: " + std::strerror(errno));
    if (S_ISDIR(st.st_mode) && detail::isZarrDirectory(path, limits))
        return detail::readZarr(path, limits, select, out);
    if (S_ISDIR(st.st_mode)) {  // a DICOM series (dicom_read.cpp)
        if (Status s = refuseSelection(path, "DICOM series", select); !s.ok()) return s;
        return detail::readDicom(path, true, limits, out);
    }
    if (!S_ISREG(st.st_mode)) return Status::error(path + ": not a regular file");

    const bool raw_ext = detail::endsWith(path, ".raw") || detail::endsWith(path, ".raw.gz");
    if ((raw && raw->have_dims && raw->have_type) || raw_ext) {
        RawHints hints;
        if (raw) hints = *raw;
        if (!hints.have_dims || !hints.have_type) {
            RawHints named;
            if (Status s = rawHintsFromFileName(path, &named); !s.ok()) {
                if (!raw_ext) return s;
                return Status::error(s.message + " (or give the dims and type explicitly)");
            }
            if (!hints.have_dims) hints.dims = named.dims, hints.have_dims = true;
            if (!hints.have_type) hints.type = named.type, hints.have_type = true;
        }
        if (Status s = refuseSelection(path, "raw volumes", select); !s.ok()) return s;
        return detail::readRaw(path, hints, limits, out);
    }

    // Headers are text capped at max_header_bytes; NIfTI needs its 348-byte header plus vox_offset,
    // which its reader streams itself. A prefix of that size is enough to sniff and parse.
    uint64_t want = limits.max_header_bytes + 1;
    if (want < 4096) want = 4096;
    std::string prefix;
    {
        FILE* f = std::fopen(path.c_str(), "rb");
        if (!f) return Status::error(path + ": cannot open: " + std::strerror(errno));
        uint64_t n = uint64_t(st.st_size) < want ? uint64_t(st.st_size) : want;
        prefix.resize(size_t(n));
        size_t got = n ? std::fread(prefix.data(), 1, size_t(n), f) : 0;
        std::fclose(f);
        if (got != n) return Status::error(path + ": read error");
    }
    ReadRequest req;
    req.name = path;
    req.path = path;
    req.bytes = reinterpret_cast<const uint8_t*>(prefix.data());
    req.size = prefix.size();
    req.whole = uint64_t(st.st_size) == prefix.size();
    req.limits = &limits;
    req.select = &select;

    if (looksLikeDicom(req.bytes, req.size)) {  // one DICOM file, normally multi-frame
        if (Status s = refuseSelection(path, "DICOM files", select); !s.ok()) return s;
        return detail::readDicom(path, false, limits, out);
    }
    VolumeFormat format = VolumeFormat::Auto;
    if (detail::endsWith(path, ".nrrd") || detail::endsWith(path, ".nhdr"))
        format = VolumeFormat::Nrrd;
    else if (detail::endsWith(path, ".mhd") || detail::endsWith(path, ".mha"))
        format = VolumeFormat::MetaImage;
    else if (detail::endsWith(path, ".nii") || detail::endsWith(path, ".nii.gz") || detail::endsWith(path, ".hdr"))
        format = VolumeFormat::Nifti;
    else if (detail::endsWith(path, ".vti"))
        format = VolumeFormat::Vti;
    else
        format = sniff(req.bytes, req.size);
    if (format == VolumeFormat::Auto)
        return Status::error(path +
                             ": format: unknown volume format (expected .nrrd, .nhdr, .mhd, .mha, .nii, .nii.gz, "
                             ".hdr, .vti, NAME_XxYxZ_TYPE.raw, a DICOM file, a DICOM series directory or an "
                             "OME-Zarr .zarr directory)");
    if (format == VolumeFormat::Vti) return detail::readVti(req, out);  // reads --array itself
    if (Status s = refuseSelection(path, "NRRD, MetaImage and NIfTI files", select); !s.ok()) return s;
    return dispatch(format, req, out);
}

Status parseVolumeFromMemory(const void* data, size_t size, const std::string& name, VolumeFormat format,
                             std::unique_ptr<Volume>* out, const VolumeLimits& limits) {
    out->reset();
    ReadRequest req;
    req.name = name;
    req.bytes = static_cast<const uint8_t*>(data);
    req.size = size;
    req.whole = true;
    req.limits = &limits;
    if (format == VolumeFormat::Raw)
        return Status::error(name + ": format: raw volumes need dims and a type (use loadVolume with RawHints)");
    if (format == VolumeFormat::Auto) format = sniff(req.bytes, req.size);
    if (format == VolumeFormat::Auto)
        return Status::error(name + ": format: not NRRD, MetaImage, NIfTI-1 or VTK image data (no known magic)");
    return dispatch(format, req, out);
}

}  // namespace ibvr::baker
