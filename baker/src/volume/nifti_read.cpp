// baker/src/volume/nifti_read.cpp: the NIfTI-1 reader (.nii, .nii.gz, .hdr + .img pairs). Safe for untrusted
// input.
//
// Read: either byte order (told apart by sizeof_hdr = 348), magic "n+1" (single file, data at
// vox_offset) or "ni1" (header and .img beside it), dim[0] = 3 (or up to 7 with the extra dims 1),
// datatypes UINT8, INT8, INT16, UINT16, INT32, UINT32, FLOAT32, FLOAT64 (bitpix must agree), pixdim
// as spacing, scl_slope / scl_inter applied when the slope is non-zero. Placement: the sform when
// sform_code > 0, else the qform when qform_code > 0 (quaternion, qfac = pixdim[0]), each only if
// axis-aligned; with neither, spacing |pixdim| and the box centred on the world origin.
// Coordinates are the file's (RAS+) as written.
#include "volume_io.h"
#include "volume_text.h"

#include <cmath>
#include <cstring>

namespace ibvr::baker::detail {

namespace {

constexpr size_t kHeaderBytes = 348;

struct HeaderReader {
    const uint8_t* b;
    bool swap;
    int16_t i16(size_t o) const {
        uint16_t v = swap ? uint16_t(b[o] << 8 | b[o + 1]) : uint16_t(b[o] | b[o + 1] << 8);
        int16_t r;
        std::memcpy(&r, &v, 2);
        return r;
    }
    uint32_t u32(size_t o) const {
        return swap ? uint32_t(b[o]) << 24 | uint32_t(b[o + 1]) << 16 | uint32_t(b[o + 2]) << 8 | b[o + 3]
                    : uint32_t(b[o]) | uint32_t(b[o + 1]) << 8 | uint32_t(b[o + 2]) << 16 | uint32_t(b[o + 3]) << 24;
    }
    double f32(size_t o) const {
        uint32_t v = u32(o);
        float r;
        std::memcpy(&r, &v, 4);
        return double(r);
    }
};

}  // namespace

namespace {

// dim, datatype, bitpix and the byte order: the payload's type and sizes.
Status niftiType(const HeaderReader& h, const ReadRequest& req, PayloadLayout* out) {
    const std::string& name = req.name;
    PayloadLayout& layout = *out;
    const int ndim = h.i16(40);
    if (ndim < 3 || ndim > 7) return errorAt(name, "dim[0]", std::to_string(ndim) + ": a 3-D volume needs dim[0] = 3");
    for (int i = 4; i <= ndim; ++i)
        if (h.i16(size_t(40 + 2 * i)) != 1)
            return errorAt(name, "dim[" + std::to_string(i) + "]",
                           std::to_string(h.i16(size_t(40 + 2 * i))) + ": only a single 3-D volume is supported");
    for (int a = 0; a < 3; ++a) layout.file_dims[a] = h.i16(size_t(42 + 2 * a));
    const int datatype = h.i16(70);
    switch (datatype) {
        case 2: layout.type = ScalarType::UInt8; break;
        case 4: layout.type = ScalarType::Int16; break;
        case 8: layout.type = ScalarType::Int32; break;
        case 16: layout.type = ScalarType::Float32; break;
        case 64: layout.type = ScalarType::Float64; break;
        case 256: layout.type = ScalarType::Int8; break;
        case 512: layout.type = ScalarType::UInt16; break;
        case 768: layout.type = ScalarType::UInt32; break;
        default: return errorAt(name, "datatype", std::to_string(datatype) + " is not a supported scalar type");
    }
    const int bitpix = h.i16(72);
    if (bitpix != int(8 * scalarTypeSize(layout.type)))
        return errorAt(name, "bitpix", std::to_string(bitpix) + " does not match datatype " + std::to_string(datatype));
    if (Status s = checkDims(layout.file_dims, layout.type, *req.limits, name, "dim"); !s.ok()) return s;
    layout.big_endian = h.swap ? true : false;
    {
        // The file's byte order is the one sizeof_hdr reads in; the decoder wants it absolute.
        const uint16_t one = 1;
        uint8_t host_little;
        std::memcpy(&host_little, &one, 1);
        layout.big_endian = host_little ? h.swap : !h.swap;
    }

    return Status::success();
}

// The placement: sform (preferred) or qform when axis-aligned, else pixdim as spacing.
Status niftiPlacement(const HeaderReader& h, const std::string& name, const double pixdim[4], PayloadLayout* out) {
    PayloadLayout& layout = *out;
    const int qform_code = h.i16(252), sform_code = h.i16(254);
    double dirs[3][3];
    if (sform_code > 0) {
        for (int a = 0; a < 3; ++a)
            for (int r = 0; r < 3; ++r) dirs[a][r] = h.f32(size_t(280 + 16 * r + 4 * a));
        for (int r = 0; r < 3; ++r) layout.origin[r] = h.f32(size_t(280 + 16 * r + 12));
        if (Status s = axisAlignedLayout(dirs, name, "sform (srow_x/y/z)", &layout); !s.ok()) return s;
        layout.have_origin = true;
    } else if (qform_code > 0) {
        const double b = h.f32(256), c = h.f32(260), d = h.f32(264);
        const double a = std::sqrt(std::fmax(0.0, 1.0 - (b * b + c * c + d * d)));
        const double R[3][3] = {{a * a + b * b - c * c - d * d, 2 * (b * c - a * d), 2 * (b * d + a * c)},
                                {2 * (b * c + a * d), a * a + c * c - b * b - d * d, 2 * (c * d - a * b)},
                                {2 * (b * d - a * c), 2 * (c * d + a * b), a * a + d * d - b * b - c * c}};
        const double qfac = pixdim[0] < 0 ? -1.0 : 1.0;
        for (int ax = 0; ax < 3; ++ax)
            for (int r = 0; r < 3; ++r) dirs[ax][r] = R[r][ax] * pixdim[ax + 1] * (ax == 2 ? qfac : 1.0);
        for (int r = 0; r < 3; ++r) layout.origin[r] = h.f32(size_t(268 + 4 * r));
        if (Status s = axisAlignedLayout(dirs, name, "qform (quatern_b/c/d)", &layout); !s.ok()) return s;
        layout.have_origin = true;
    } else {
        for (int a = 0; a < 3; ++a) layout.step[a] = std::fabs(pixdim[a + 1]);
    }
    for (int r = 0; r < 3; ++r)
        if (!std::isfinite(layout.origin[r])) return errorAt(name, "qoffset/srow", "the origin is not finite");

    return Status::success();
}

}  // namespace

Status readNifti(const ReadRequest& req, std::unique_ptr<Volume>* out) {
    const std::string& name = req.name;
    std::unique_ptr<FileSource> file;
    std::unique_ptr<SpanSource> span;
    std::unique_ptr<InflateSource> inflated;
    ByteSource* src = nullptr;
    if (req.whole || req.path.empty()) {
        span = std::make_unique<SpanSource>(req.bytes, req.size, !req.path.empty());
        src = span.get();
    } else {
        if (Status s = FileSource::open(req.path, 0, "header", &file); !s.ok()) return s;
        src = file.get();
    }
    const bool gz = req.size >= 2 && req.bytes[0] == 0x1f && req.bytes[1] == 0x8b;
    if (gz) {
        inflated = std::make_unique<InflateSource>(src, name, "gzip");
        src = inflated.get();
    }
    uint8_t hdr[kHeaderBytes];
    size_t got = 0;
    if (Status s = src->read(hdr, kHeaderBytes, &got); !s.ok()) return s;
    if (got < kHeaderBytes)
        return errorAt(name, "header", "truncated: " + std::to_string(got) + " of the 348 header bytes");
    HeaderReader h{hdr, false};
    if (h.u32(0) != kHeaderBytes) {
        h.swap = true;
        if (h.u32(0) != kHeaderBytes)
            return errorAt(name, "sizeof_hdr", "not 348 in either byte order (not a NIfTI-1 file)");
    }
    const bool single = std::memcmp(hdr + 344, "n+1\0", 4) == 0;
    const bool pair = std::memcmp(hdr + 344, "ni1\0", 4) == 0;
    if (!single && !pair) {
        if (std::memcmp(hdr + 344, "n+2\0", 4) == 0 || std::memcmp(hdr + 4, "n+2", 3) == 0)
            return errorAt(name, "magic", "NIfTI-2 is not supported");
        return errorAt(name, "magic", "neither \"n+1\" nor \"ni1\" (an ANALYZE 7.5 file is not supported)");
    }
    PayloadLayout layout;
    if (Status s = niftiType(h, req, &layout); !s.ok()) return s;
    double pixdim[4];
    for (int i = 0; i < 4; ++i) pixdim[i] = h.f32(size_t(76 + 4 * i));
    for (int a = 1; a <= 3; ++a)
        if (!std::isfinite(pixdim[a]) || pixdim[a] == 0)
            return errorAt(name, "pixdim[" + std::to_string(a) + "]", "spacing is zero or not finite");
    const double vox_offset = h.f32(108);
    if (!std::isfinite(vox_offset) || vox_offset < 0 || (single && vox_offset < double(kHeaderBytes)) ||
        vox_offset > double(req.limits->max_header_bytes) || vox_offset != std::floor(vox_offset))
        return errorAt(name, "vox_offset",
                       std::to_string(vox_offset) + " is not a whole byte offset in [348, header limit]");
    const double slope = h.f32(112), inter = h.f32(116);
    if (std::isfinite(slope) && slope != 0) {
        layout.scale = slope;
        layout.offset = std::isfinite(inter) ? inter : 0.0;
    }

    if (Status s = niftiPlacement(h, name, pixdim, &layout); !s.ok()) return s;

    if (pair) {
        if (req.path.empty()) return errorAt(name, "magic", "\"ni1\" (header + .img pair) cannot be read from memory");
        if (gz) return errorAt(name, "magic", "a compressed .hdr of an .hdr/.img pair is not supported");
        std::string img = req.path;
        if (endsWith(img, ".hdr"))
            img = img.substr(0, img.size() - 4) + ".img";
        else
            return errorAt(name, "magic", "\"ni1\": the header file must end in .hdr so its .img can be found");
        std::unique_ptr<FileSource> data;
        if (Status s = FileSource::open(img, uint64_t(vox_offset), "data", &data); !s.ok()) return s;
        return decodePayload(*data, layout, PayloadEncoding::Binary, true, img, "data", *req.limits, out);
    }
    if (vox_offset > double(kHeaderBytes))
        if (Status s = skipBytes(*src, uint64_t(vox_offset) - kHeaderBytes, name, "vox_offset"); !s.ok()) return s;
    return decodePayload(*src, layout, PayloadEncoding::Binary, true, name, gz ? "data (gzip)" : "data", *req.limits,
                         out);
}

}  // namespace ibvr::baker::detail
