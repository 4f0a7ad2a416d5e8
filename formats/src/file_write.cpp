// formats/src/file_write.cpp: the crash-safe whole-file write of every ibvr writer (file_write.h):
// atomic replacement, the halt on interruption, and the clean-up of temporaries whose writer died.
#include <ibvr/formats/file_write.h>

#include <dirent.h>
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>
#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstring>

#include <atomic>
#include <mutex>
#include <shared_mutex>
#include <vector>

namespace ibvr::formats {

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

}  // namespace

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

}  // namespace ibvr::formats
