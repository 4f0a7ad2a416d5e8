// baker/src/volume/nrrd_write.cpp: the attached-header NRRD writer (see nrrd_write.h).
#include <ibvr/baker/nrrd_write.h>
#include <ibvr/formats/file_write.h>

#include <zlib.h>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>
#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>

namespace ibvr::baker {

namespace {

std::string fmt(double v) {
    char buf[40];
    std::snprintf(buf, sizeof buf, "%.17g", v);
    return buf;
}

template <typename T>
void storeAs(float v, bool big_endian, std::string* out) {
    T t;
    if constexpr (std::is_integral_v<T>) {
        double r = std::nearbyint(double(v));
        r = std::fmin(std::fmax(r, double(std::numeric_limits<T>::min())), double(std::numeric_limits<T>::max()));
        t = T(r);
    } else {
        t = T(v);
    }
    uint8_t b[sizeof(T)];
    std::memcpy(b, &t, sizeof(T));
    const uint16_t one = 1;
    uint8_t host_little;
    std::memcpy(&host_little, &one, 1);
    if (bool(host_little) == big_endian)
        for (size_t i = 0; i < sizeof(T) / 2; ++i) std::swap(b[i], b[sizeof(T) - 1 - i]);
    out->append(reinterpret_cast<const char*>(b), sizeof(T));
}

void appendValues(ScalarType t, const float* v, size_t n, bool big_endian, std::string* out) {
    for (size_t i = 0; i < n; ++i) {
        switch (t) {
            case ScalarType::Int8: storeAs<int8_t>(v[i], big_endian, out); break;
            case ScalarType::UInt8: storeAs<uint8_t>(v[i], big_endian, out); break;
            case ScalarType::Int16: storeAs<int16_t>(v[i], big_endian, out); break;
            case ScalarType::UInt16: storeAs<uint16_t>(v[i], big_endian, out); break;
            case ScalarType::Int32: storeAs<int32_t>(v[i], big_endian, out); break;
            case ScalarType::UInt32: storeAs<uint32_t>(v[i], big_endian, out); break;
            case ScalarType::Float32: storeAs<float>(v[i], big_endian, out); break;
            case ScalarType::Float64: storeAs<double>(v[i], big_endian, out); break;
        }
    }
}

}  // namespace

Status encodeNrrd(const Volume& volume, const NrrdWriteOptions& o, std::string* out) {
    const VolumeInfo& info = volume.info();
    const ScalarType type = o.use_source_type ? info.source_type : o.type;
    std::string comment = o.comment;
    for (char& c : comment)
        if (c == '\n' || c == '\r') c = ' ';
    std::string h = "NRRD0004\n";
    h += "# Complete NRRD file format specification at:\n# http://teem.sourceforge.net/nrrd/format.html\n";
    if (!comment.empty()) h += "# " + comment + "\n";
    h += std::string("type: ") + scalarTypeName(type) + "\n";
    h += "dimension: 3\nspace: 3D-right-handed\n";
    h += "sizes: " + std::to_string(info.dims[0]) + " " + std::to_string(info.dims[1]) + " " +
         std::to_string(info.dims[2]) + "\n";
    h += "space directions: (" + fmt(info.spacing[0]) + ",0,0) (0," + fmt(info.spacing[1]) + ",0) (0,0," +
         fmt(info.spacing[2]) + ")\n";
    h += "kinds: domain domain domain\ncenters: node node node\n";
    if (scalarTypeSize(type) > 1) h += std::string("endian: ") + (o.big_endian ? "big" : "little") + "\n";
    h += std::string("encoding: ") + (o.gzip ? "gzip" : "raw") + "\n";
    h += "space origin: (" + fmt(info.origin[0]) + "," + fmt(info.origin[1]) + "," + fmt(info.origin[2]) + ")\n\n";

    // Convert and compress a few slices at a time, so a big volume never needs a full byte copy
    // beside the compressed one.
    const int64_t nx = info.dims[0], ny = info.dims[1], nz = info.dims[2];
    std::vector<float> slab(size_t(nx * ny));
    std::string raw;
    *out = h;
    z_stream zs{};
    if (o.gzip) {
        // 15 + 16: gzip wrapper, which NRRD's "gzip" encoding means.
        if (deflateInit2(&zs, o.gzip_level, Z_DEFLATED, 15 + 16, 8, Z_DEFAULT_STRATEGY) != Z_OK)
            return Status::error("nrrd writer: zlib initialisation failed");
    }
    std::vector<unsigned char> zbuf(1 << 16);
    for (int64_t z = 0; z < nz; ++z) {
        if (Status s = volume.readBox(0, 0, z, nx, ny, 1, slab.data()); !s.ok()) return s;
        raw.clear();
        appendValues(type, slab.data(), slab.size(), o.big_endian, &raw);
        if (!o.gzip) {
            out->append(raw);
            continue;
        }
        // zlib counts in 32-bit units: feed a slab in pieces of at most 1 GiB.
        size_t fed = 0;
        do {
            size_t piece = std::min<size_t>(raw.size() - fed, size_t(1) << 30);
            zs.next_in = reinterpret_cast<Bytef*>(raw.data() + fed);
            zs.avail_in = uInt(piece);
            fed += piece;
            const int flush = (z + 1 == nz && fed == raw.size()) ? Z_FINISH : Z_NO_FLUSH;
            int r = Z_OK;
            do {
                zs.next_out = zbuf.data();
                zs.avail_out = uInt(zbuf.size());
                r = deflate(&zs, flush);
                if (r == Z_STREAM_ERROR) {
                    deflateEnd(&zs);
                    return Status::error("nrrd writer: zlib deflate failed");
                }
                out->append(reinterpret_cast<const char*>(zbuf.data()), zbuf.size() - zs.avail_out);
            } while (zs.avail_out == 0 || (flush == Z_FINISH && r != Z_STREAM_END));
        } while (fed < raw.size());
    }
    if (o.gzip) deflateEnd(&zs);
    return Status::success();
}

// The same atomic write as every other ibvr output (formats/file_io.h): one temporary naming
// scheme, so a stale one is recognised and removed, and halted on SIGINT / SIGTERM like the rest.
Status writeFileAtomic(const std::string& path, const std::string& bytes) {
    return formats::writeFileAtomic(path, bytes.data(), bytes.size());
}

Status writeNrrd(const std::string& path, const Volume& volume, const NrrdWriteOptions& options) {
    std::string bytes;
    if (Status s = encodeNrrd(volume, options, &bytes); !s.ok()) return Status::error(path + ": " + s.message);
    return writeFileAtomic(path, bytes);
}

}  // namespace ibvr::baker
