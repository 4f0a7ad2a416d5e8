// baker/src/volume/volume_layout.cpp: what a header's fields mean before any voxel is read (volume_io.h):
// the messages every reader gives, the dims and payload limits, axis-aligned placement, and the data
// file a detached header names.
#include "volume_io.h"
#include "volume_text.h"

#include <sys/stat.h>
#include <cmath>

namespace ibvr::baker::detail {

std::string nonFiniteVoxelProblem(uint64_t index, const std::array<int64_t, 3>& dims) {
    const uint64_t nx = uint64_t(dims[0]), ny = uint64_t(dims[1]);
    return "voxel (" + std::to_string(index % nx) + "," + std::to_string(index / nx % ny) + "," +
           std::to_string(index / nx / ny) +
           ") is NaN or infinite (or beyond float range); non-finite values are not supported";
}

// ---- Layout ---------------------------------------------------------------------------------------

Status checkDims(const std::array<int64_t, 3>& dims, ScalarType type, const VolumeLimits& limits,
                 const std::string& name, const std::string& field) {
    uint64_t voxels = 1;
    for (int a = 0; a < 3; ++a) {
        if (dims[a] < 2)
            return errorAt(name, field,
                           "axis " + std::to_string(a) + " has " + std::to_string(dims[a]) +
                               " samples; a volume needs at least 2 per axis");
        if (dims[a] > limits.max_dim)
            return errorAt(name, field,
                           "axis " + std::to_string(a) + " has " + std::to_string(dims[a]) +
                               " samples, more than the limit of " + std::to_string(limits.max_dim));
        if (mulOverflow(voxels, uint64_t(dims[a]), &voxels))
            return errorAt(name, field, "the voxel count overflows 64 bits");
    }
    uint64_t bytes = 0;
    if (mulOverflow(voxels, scalarTypeSize(type), &bytes)) return errorAt(name, field, "the payload size overflows");
    if (bytes > limits.max_payload_bytes)
        return errorAt(name, field,
                       std::to_string(dims[0]) + "x" + std::to_string(dims[1]) + "x" + std::to_string(dims[2]) + " = " +
                           std::to_string(voxels) + " voxels of " + scalarTypeName(type) + " = " +
                           std::to_string(bytes) + " bytes, more than the limit of " +
                           std::to_string(limits.max_payload_bytes) + " bytes");
    return Status::success();
}

uint64_t payloadBytes(const PayloadLayout& l) {
    return uint64_t(l.file_dims[0]) * uint64_t(l.file_dims[1]) * uint64_t(l.file_dims[2]) * scalarTypeSize(l.type);
}

Status axisAlignedLayout(const double dirs[3][3], const std::string& name, const std::string& field,
                         PayloadLayout* layout) {
    static const char* kAxisNames[3] = {"x", "y", "z"};
    bool used[3] = {false, false, false};
    for (int a = 0; a < 3; ++a) {
        const double* v = dirs[a];
        double norm = std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
        char vec_buf[96];
        std::snprintf(vec_buf, sizeof vec_buf, "(%g,%g,%g)", v[0], v[1], v[2]);
        const std::string vec = vec_buf;
        if (!std::isfinite(norm) || norm == 0)
            return errorAt(name, field, "axis " + std::to_string(a) + " direction " + vec + " is zero or not finite");
        int w = 0;
        for (int c = 1; c < 3; ++c)
            if (std::fabs(v[c]) > std::fabs(v[w])) w = c;
        for (int c = 0; c < 3; ++c) {
            // A relative tolerance absorbs the rounding of directions printed with few digits.
            if (c != w && std::fabs(v[c]) > 1e-6 * norm)
                return errorAt(name, field,
                               "axis " + std::to_string(a) + " direction " + vec +
                                   " is not axis-aligned (rotated volumes are not supported; resample them onto "
                                   "an axis-aligned grid first)");
        }
        if (used[w]) return errorAt(name, field, "two axes run along world " + std::string(kAxisNames[w]));
        used[w] = true;
        layout->world_axis[a] = w;
        layout->step[a] = v[w];
    }
    return Status::success();
}

Status resolveDataFile(const std::string& header_path, const std::string& data_name, const VolumeLimits& limits,
                       const std::string& field, std::string* out_path) {
    if (header_path.empty())
        return errorAt("", field, "");  // unreachable: in-memory callers refuse detached data first
    std::string dir;
    size_t slash = header_path.find_last_of('/');
    if (slash != std::string::npos) dir = header_path.substr(0, slash + 1);
    std::string name(trim(data_name));
    if (name.empty()) return errorAt(header_path, field, "empty file name");
    if (limits.allow_remote_data_files) {
        *out_path = name.front() == '/' ? name : dir + name;
    } else {
        std::string plain = name;
        while (startsWith(plain, "./")) plain = plain.substr(2);
        if (plain.empty() || plain == "." || plain == ".." || plain.find('/') != std::string::npos ||
            plain.find('\\') != std::string::npos)
            return errorAt(header_path, field,
                           quoteForMessage(name) +
                               " is not a file beside the header (only files in the header's own directory are "
                               "read unless remote data files are allowed)");
        *out_path = dir + plain;
    }
    struct stat st {};
    if (::stat(out_path->c_str(), &st) != 0)
        return errorAt(header_path, field,
                       "data file " + quoteForMessage(name) + " is missing (looked for " + *out_path + ")");
    if (!S_ISREG(st.st_mode))
        return errorAt(header_path, field, "data file " + quoteForMessage(name) + " is not a regular file");
    return Status::success();
}

Status openDetachedData(const ReadRequest& req, std::string_view value, const std::string& field,
                        std::unique_ptr<FileSource>* file, std::string* data_name) {
    const auto toks = split(value, " \t", true);
    if (!toks.empty() && (toks[0] == "LIST" || (toks.size() >= 3 && toks[0].find('%') != std::string_view::npos)))
        return errorAt(req.name, field,
                       "multi-file data (LIST or a %d pattern) is not supported; join the files first");
    if (req.path.empty())
        return errorAt(req.name, field,
                       "a detached header cannot be read from memory (it names " + quoteForMessage(value) + ")");
    std::string data_path;
    if (Status s = resolveDataFile(req.path, std::string(value), *req.limits, field, &data_path); !s.ok()) return s;
    if (Status s = FileSource::open(data_path, 0, "data", file); !s.ok()) return s;
    *data_name = data_path;
    return Status::success();
}

}  // namespace ibvr::baker::detail
