// formats/src/bytes.cpp: XXH64 and the bounded whole-file read of the reader (file_read.h).
#include "bytes.h"

#include <ibvr/formats/file_read.h>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>
#include <cerrno>
#include <cstring>

#include <limits>

namespace ibvr::formats {
namespace detail {
namespace {

constexpr uint64_t kP1 = 0x9E3779B185EBCA87ull;
constexpr uint64_t kP2 = 0xC2B2AE3D27D4EB4Full;
constexpr uint64_t kP3 = 0x165667B19E3779F9ull;
constexpr uint64_t kP4 = 0x85EBCA77C2B2AE63ull;
constexpr uint64_t kP5 = 0x27D4EB2F165667C5ull;

inline uint64_t rotl(uint64_t x, int r) { return (x << r) | (x >> (64 - r)); }
inline uint64_t round(uint64_t acc, uint64_t input) { return rotl(acc + input * kP2, 31) * kP1; }
inline uint64_t mergeRound(uint64_t acc, uint64_t val) { return (acc ^ round(0, val)) * kP1 + kP4; }

}  // namespace

uint64_t xxh64(const void* data, size_t size, uint64_t seed) {
    const uint8_t* p = static_cast<const uint8_t*>(data);
    size_t left = size;
    uint64_t h;
    if (left >= 32) {
        uint64_t v1 = seed + kP1 + kP2, v2 = seed + kP2, v3 = seed, v4 = seed - kP1;
        do {
            v1 = round(v1, loadU64(p));
            v2 = round(v2, loadU64(p + 8));
            v3 = round(v3, loadU64(p + 16));
            v4 = round(v4, loadU64(p + 24));
            p += 32;
            left -= 32;
        } while (left >= 32);
        h = rotl(v1, 1) + rotl(v2, 7) + rotl(v3, 12) + rotl(v4, 18);
        h = mergeRound(h, v1);
        h = mergeRound(h, v2);
        h = mergeRound(h, v3);
        h = mergeRound(h, v4);
    } else {
        h = seed + kP5;
    }
    h += uint64_t(size);
    while (left >= 8) {
        h ^= round(0, loadU64(p));
        h = rotl(h, 27) * kP1 + kP4;
        p += 8;
        left -= 8;
    }
    if (left >= 4) {
        h ^= uint64_t(loadU32(p)) * kP1;
        h = rotl(h, 23) * kP2 + kP3;
        p += 4;
        left -= 4;
    }
    while (left > 0) {
        h ^= uint64_t(*p) * kP5;
        h = rotl(h, 11) * kP1;
        ++p;
        --left;
    }
    h ^= h >> 33;
    h *= kP2;
    h ^= h >> 29;
    h *= kP3;
    h ^= h >> 32;
    return h;
}

}  // namespace detail

namespace {

std::string sysError(const std::string& path, const char* what) {
    return path + ": " + what + ": " + std::strerror(errno);
}

}  // namespace

namespace detail {

Status openForPieces(const char* path, int* fd_out, uint64_t* size) {
    *fd_out = -1;
    const int fd = ::open(path, O_RDONLY | O_CLOEXEC);
    if (fd < 0) return Status::error(sysError(path, "cannot open"));
    struct stat st;
    if (::fstat(fd, &st) != 0) {
        Status s = Status::error(sysError(path, "cannot stat"));
        ::close(fd);
        return s;
    }
    if (!S_ISREG(st.st_mode)) {
        ::close(fd);
        return Status::error(std::string(path) + ": not a regular file");
    }
    *fd_out = fd;
    *size = uint64_t(st.st_size);
    return Status::success();
}

Status readPiece(int fd, uint64_t offset, size_t n, uint8_t* dst) {
    size_t done = 0;
    while (done < n) {
        const ssize_t r = ::pread(fd, dst + done, n - done, off_t(offset + done));
        if (r < 0 && errno == EINTR) continue;
        if (r < 0) return Status::error(std::string("read failed: ") + std::strerror(errno));
        if (r == 0)
            return Status::error("the file shrank since it was opened: " + std::to_string(n) + " bytes at offset " +
                                 std::to_string(offset) + " are no longer there (truncated)");
        done += size_t(r);
    }
    return Status::success();
}

void closePieces(int fd) {
    if (fd >= 0) ::close(fd);
}

}  // namespace detail

uint64_t checksumXxh64(const void* data, size_t size, uint64_t seed) { return detail::xxh64(data, size, seed); }

namespace {

template <typename Bytes>
Status readCapped(const char* path_cstr, uint64_t max_bytes, Bytes* out) {
    out->clear();
    int fd = ::open(path_cstr, O_RDONLY | O_CLOEXEC);
    // Only failures make a std::string of the path (for their messages).
    auto path = [path_cstr] { return std::string(path_cstr); };
    if (fd < 0) return Status::error(sysError(path(), "cannot open"));
    struct stat st;
    if (::fstat(fd, &st) != 0) {
        Status s = Status::error(sysError(path(), "cannot stat"));
        ::close(fd);
        return s;
    }
    if (!S_ISREG(st.st_mode)) {
        ::close(fd);
        return Status::error(path() + ": not a regular file");
    }
    uint64_t size = uint64_t(st.st_size);
    if (size > max_bytes || size > uint64_t(std::numeric_limits<size_t>::max() / 2)) {
        ::close(fd);
        return Status::error(path() + ": file size " + std::to_string(size) + " exceeds limit " +
                             std::to_string(max_bytes));
    }
    out->resize(size_t(size));
    size_t done = 0;
    while (done < size) {
        ssize_t n = ::read(fd, out->data() + done, size_t(size) - done);
        if (n < 0 && errno == EINTR) continue;
        if (n < 0) {
            Status s = Status::error(sysError(path(), "read failed"));
            ::close(fd);
            out->clear();
            return s;
        }
        if (n == 0) break;  // the file shrank while reading: report what is there, the caller checks sizes
        done += size_t(n);
    }
    out->resize(done);
    // A file that grew while reading is read only up to its size at open; one more byte tells.
    uint8_t extra;
    ssize_t more = ::read(fd, &extra, 1);
    ::close(fd);
    if (more > 0) return Status::error(path() + ": file changed while being read");
    return Status::success();
}

}  // namespace

Status readFileCapped(const std::string& path, uint64_t max_bytes, std::vector<uint8_t>* out) {
    return readCapped(path.c_str(), max_bytes, out);
}

Status readFileCapped(const char* path, uint64_t max_bytes, Vector<uint8_t>* out) {
    return readCapped(path, max_bytes, out);
}

}  // namespace ibvr::formats
