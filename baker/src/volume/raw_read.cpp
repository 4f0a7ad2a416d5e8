// baker/src/volume/raw_read.cpp: headerless raw volumes. Dims and type come from RawHints (CLI flags) or
// from the open-scivis naming NAME_XxYxZ_TYPE.raw (e.g. bonsai_256x256x256_uint8.raw). The file must
// hold exactly X*Y*Z*sizeof(TYPE) bytes (a size mismatch almost always means wrong dims or type);
// a ".raw.gz" file is inflated first. No origin: the box is centred on the world origin.
#include "volume_io.h"
#include "volume_text.h"

namespace ibvr::baker {

Status rawHintsFromFileName(const std::string& path, RawHints* out) {
    std::string base = path.substr(path.find_last_of('/') == std::string::npos ? 0 : path.find_last_of('/') + 1);
    std::string stem = base;
    if (detail::endsWith(stem, ".raw.gz"))
        stem.resize(stem.size() - 7);
    else if (detail::endsWith(stem, ".raw"))
        stem.resize(stem.size() - 4);
    auto parts = detail::split(stem, "_", false);
    const std::string expect = "expected NAME_XxYxZ_TYPE.raw, e.g. foo_256x256x128_uint8.raw";
    if (parts.size() < 3) return Status::error(path + ": file name: " + expect);
    ScalarType type;
    if (!parseScalarTypeName(std::string(parts.back()), &type))
        return Status::error(path + ": file name: unknown type " + detail::quoteForMessage(parts.back()) + " (" +
                             expect + ")");
    const std::string dims_text = detail::toLower(parts[parts.size() - 2]);  // split() views into it
    auto dims = detail::split(dims_text, "x", false);
    if (dims.size() != 3) return Status::error(path + ": file name: " + expect);
    RawHints h = *out;
    for (int a = 0; a < 3; ++a)
        if (!detail::parseInt64(dims[size_t(a)], &h.dims[size_t(a)]))
            return Status::error(path + ": file name: size " + detail::quoteForMessage(dims[size_t(a)]) +
                                 " is not an integer (" + expect + ")");
    h.type = type;
    h.have_dims = h.have_type = true;
    *out = h;
    return Status::success();
}

namespace detail {

Status readRaw(const std::string& path, const RawHints& hints, const VolumeLimits& limits,
               std::unique_ptr<Volume>* out) {
    PayloadLayout layout;
    layout.file_dims = hints.dims;
    layout.type = hints.type;
    layout.big_endian = hints.big_endian;
    for (int a = 0; a < 3; ++a) {
        layout.step[size_t(a)] = hints.spacing[size_t(a)];
        if (!(hints.spacing[size_t(a)] > 0))
            return errorAt(path, "spacing", "axis " + std::to_string(a) + " spacing must be positive");
    }
    if (Status s = checkDims(layout.file_dims, layout.type, limits, path, "dims"); !s.ok()) return s;
    std::unique_ptr<FileSource> file;
    if (Status s = FileSource::open(path, 0, "data", &file); !s.ok()) return s;
    const bool gz = detail::endsWith(path, ".gz");
    if (gz) {
        InflateSource inflated(file.get(), path, "data (gzip)");
        return decodePayload(inflated, layout, PayloadEncoding::Binary, true, path, "data (gzip)", limits, out);
    }
    const uint64_t expected = payloadBytes(layout);
    if (file->fileSize() != expected)
        return errorAt(path, "data",
                       "size mismatch: the file has " + std::to_string(file->fileSize()) + " bytes but " +
                           std::to_string(hints.dims[0]) + "x" + std::to_string(hints.dims[1]) + "x" +
                           std::to_string(hints.dims[2]) + " " + scalarTypeName(hints.type) + " needs " +
                           std::to_string(expected));
    return decodePayload(*file, layout, PayloadEncoding::Binary, true, path, "data", limits, out);
}

}  // namespace detail
}  // namespace ibvr::baker
