// formats/src/bytes.cpp: XXH64 and the crash-safe whole-file I/O of formats/.
#include "bytes.h"

#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <dirent.h>
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <limits>
#include <mutex>
#include <shared_mutex>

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

} // namespace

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

} // namespace detail

namespace {

std::string sysError(const std::string& path, const char* what) {
    return path + ": " + what + ": " + std::strerror(errno);
}

std::string dirOf(const std::string& path) {
    size_t slash = path.find_last_of('/');
    if (slash == std::string::npos) return ".";
    if (slash == 0) return "/";
    return path.substr(0, slash);
}

// haltAtomicWrites(): writers hold the lock shared from creating their temporary to renaming it;
// the halt takes it exclusively, so it returns only once every temporary is renamed or removed.
std::shared_mutex& writeLock() {
    static std::shared_mutex m;
    return m;
}
std::atomic<bool> g_halted{false};

Status interrupted(const std::string& path) { return Status::error(path + ": not written: interrupted"); }

bool pidIsGone(long pid) {
    if (pid <= 0 || pid == long(::getpid())) return false;
    return ::kill(pid_t(pid), 0) != 0 && errno == ESRCH;
}

std::string baseName(const std::string& path) {
    size_t slash = path.find_last_of('/');
    return slash == std::string::npos ? path : path.substr(slash + 1);
}

} // namespace

uint64_t checksumXxh64(const void* data, size_t size) { return detail::xxh64(data, size, 0); }

void haltAtomicWrites() {
    g_halted.store(true);
    std::unique_lock<std::shared_mutex> lock(writeLock());
}

bool isAtomicWriteTemporary(const std::string& name, long* pid) {
    // "<anything>.tmp-<digits>-<digits>" with <anything> non-empty.
    const size_t n = name.size();
    size_t i = n;
    while (i > 0 && name[i - 1] >= '0' && name[i - 1] <= '9') --i;
    if (i == n || i == 0 || name[i - 1] != '-') return false;
    const size_t dash = i - 1;
    size_t j = dash;
    while (j > 0 && name[j - 1] >= '0' && name[j - 1] <= '9') --j;
    if (j == dash || dash - j > 18 || j < 6 || name.compare(j - 5, 5, ".tmp-") != 0) return false;
    if (j - 5 == 0 || name[j - 6] == '/') return false;
    if (pid) *pid = std::stol(name.substr(j, dash - j));
    return true;
}

size_t removeStaleTemporaries(const std::string& path) {
    const std::string dir = dirOf(path), prefix = baseName(path) + ".tmp-";
    DIR* d = ::opendir(dir.c_str());
    if (!d) return 0;
    size_t removed = 0;
    while (const dirent* e = ::readdir(d)) {
        const std::string name = e->d_name;
        long pid = 0;
        if (name.compare(0, prefix.size(), prefix) != 0 || !isAtomicWriteTemporary(name, &pid)) continue;
        // Only "<path>.tmp-<pid>-<n>" itself, not the temporaries of "<path>.tmp-1-2" etc.
        if (name.find('-', prefix.size()) != name.find_last_of('-')) continue;
        if (pidIsGone(pid) && ::unlink((dir + "/" + name).c_str()) == 0) ++removed;
    }
    ::closedir(d);
    return removed;
}

size_t removeStaleTemporariesUnder(const std::string& dir) {
    DIR* d = ::opendir(dir.c_str());
    if (!d) return 0;
    size_t removed = 0;
    std::vector<std::string> subdirs;
    while (const dirent* e = ::readdir(d)) {
        const std::string name = e->d_name;
        if (name == "." || name == "..") continue;
        const std::string full = dir + "/" + name;
        struct stat st;
        if (::lstat(full.c_str(), &st) != 0) continue;
        long pid = 0;
        if (S_ISDIR(st.st_mode))
            subdirs.push_back(full);
        else if (S_ISREG(st.st_mode) && isAtomicWriteTemporary(name, &pid) && pidIsGone(pid) &&
                 ::unlink(full.c_str()) == 0)
            ++removed;
    }
    ::closedir(d);
    for (const std::string& s : subdirs) removed += removeStaleTemporariesUnder(s);
    return removed;
}

Status writeFileAtomic(const std::string& path, const void* data, size_t size, bool durable) {
    std::shared_lock<std::shared_mutex> lock(writeLock());
    if (g_halted.load()) return interrupted(path);
    // The counter keeps concurrent writers in one process (e.g. parallel PNG writes) apart.
    static std::atomic<uint64_t> counter{0};
    std::string tmp = path + ".tmp-" + std::to_string(::getpid()) + "-" + std::to_string(counter++);
    int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
    if (fd < 0) return Status::error(sysError(path, "cannot create temporary file"));
    const uint8_t* p = static_cast<const uint8_t*>(data);
    size_t left = size;
    while (left > 0) {
        size_t chunk = left < (size_t(1) << 30) ? left : (size_t(1) << 30);
        ssize_t n = ::write(fd, p, chunk);
        if (n < 0 && errno == EINTR) continue;
        if (n <= 0) {
            if (n == 0) errno = ENOSPC;
            Status s = Status::error(sysError(path, "write failed"));
            ::close(fd);
            ::unlink(tmp.c_str());
            return s;
        }
        p += n;
        left -= size_t(n);
    }
    if (durable && ::fsync(fd) != 0) {
        Status s = Status::error(sysError(path, "fsync failed"));
        ::close(fd);
        ::unlink(tmp.c_str());
        return s;
    }
    if (::close(fd) != 0) {
        Status s = Status::error(sysError(path, "close failed"));
        ::unlink(tmp.c_str());
        return s;
    }
    if (g_halted.load()) {
        ::unlink(tmp.c_str());
        return interrupted(path);
    }
    if (::rename(tmp.c_str(), path.c_str()) != 0) {
        Status s = Status::error(sysError(path, "rename failed"));
        ::unlink(tmp.c_str());
        return s;
    }
    if (!durable) return Status::success();
    // Make the rename itself durable; a failure here does not un-write the file, so it is ignored.
    int dfd = ::open(dirOf(path).c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    if (dfd >= 0) {
        (void)::fsync(dfd);
        ::close(dfd);
    }
    return Status::success();
}

Status syncFileSystem(const std::string& path) {
    int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd < 0) return Status::error(sysError(path, "cannot open to sync"));
    const int rc = ::syncfs(fd);
    Status s = rc == 0 ? Status::success() : Status::error(sysError(path, "syncfs failed"));
    ::close(fd);
    return s;
}

Status readFileCapped(const std::string& path, uint64_t max_bytes, std::vector<uint8_t>* out) {
    out->clear();
    int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd < 0) return Status::error(sysError(path, "cannot open"));
    struct stat st;
    if (::fstat(fd, &st) != 0) {
        Status s = Status::error(sysError(path, "cannot stat"));
        ::close(fd);
        return s;
    }
    if (!S_ISREG(st.st_mode)) {
        ::close(fd);
        return Status::error(path + ": not a regular file");
    }
    uint64_t size = uint64_t(st.st_size);
    if (size > max_bytes || size > uint64_t(std::numeric_limits<size_t>::max() / 2)) {
        ::close(fd);
        return Status::error(path + ": file size " + std::to_string(size) + " exceeds limit " +
                             std::to_string(max_bytes));
    }
    out->resize(size_t(size));
    size_t done = 0;
    while (done < size) {
        ssize_t n = ::read(fd, out->data() + done, size_t(size) - done);
        if (n < 0 && errno == EINTR) continue;
        if (n < 0) {
            Status s = Status::error(sysError(path, "read failed"));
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
    if (more > 0) return Status::error(path + ": file changed while being read");
    return Status::success();
}

} // namespace ibvr::formats
