// baker/src/common/scratch.cpp: anonymous or file-backed scratch buffers (ibvr/baker/scratch.h).
#include <ibvr/baker/scratch.h>

#include <fcntl.h>
#include <sys/mman.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <mutex>
#include <utility>

namespace ibvr::baker {

namespace {

std::mutex g_mutex;
ScratchOptions g_options;
std::function<void(const std::string&)> g_reporter;

std::string directoryOf(const ScratchOptions& o) {
    if (!o.directory.empty()) return o.directory;
    const char* t = std::getenv("TMPDIR");
    return t && *t ? std::string(t) : std::string("/tmp");
}

std::string mib(uint64_t bytes) {
    const double m = double(bytes) / double(1 << 20);
    char buf[32];
    std::snprintf(buf, sizeof buf, m >= 1024 ? "%.1f GiB" : "%.1f MiB", m >= 1024 ? m / 1024 : m);
    return buf;
}

// An unlinked file in `dir`, open for reading and writing; -1 with errno set on failure.
int openUnlinked(const std::string& dir) {
#ifdef O_TMPFILE
    int fd = ::open(dir.c_str(), O_TMPFILE | O_RDWR | O_CLOEXEC, 0600);
    if (fd >= 0) return fd;
    if (errno != EOPNOTSUPP && errno != EISDIR && errno != EINVAL) return -1;
#endif
    std::string pattern = dir + "/ibvr-scratch-XXXXXX";
    int fd2 = ::mkstemp(pattern.data());
    if (fd2 < 0) return -1;
    ::unlink(pattern.c_str());
    ::fcntl(fd2, F_SETFD, FD_CLOEXEC);
    return fd2;
}

}  // namespace

void setScratchOptions(const ScratchOptions& options) {
    std::lock_guard<std::mutex> lock(g_mutex);
    g_options = options;
}

ScratchOptions scratchOptions() {
    std::lock_guard<std::mutex> lock(g_mutex);
    return g_options;
}

void setScratchReporter(std::function<void(const std::string&)> reporter) {
    std::lock_guard<std::mutex> lock(g_mutex);
    g_reporter = std::move(reporter);
}

ScratchBuffer::~ScratchBuffer() {
    if (m_data) ::munmap(m_data, size_t(m_mapped));
}

ScratchBuffer::ScratchBuffer(ScratchBuffer&& o) noexcept
    : m_data(std::exchange(o.m_data, nullptr)),
      m_size(std::exchange(o.m_size, 0)),
      m_mapped(std::exchange(o.m_mapped, 0)),
      m_file_backed(std::exchange(o.m_file_backed, false)) {}

ScratchBuffer& ScratchBuffer::operator=(ScratchBuffer&& o) noexcept {
    if (this != &o) {
        if (m_data) ::munmap(m_data, size_t(m_mapped));
        m_data = std::exchange(o.m_data, nullptr);
        m_size = std::exchange(o.m_size, 0);
        m_mapped = std::exchange(o.m_mapped, 0);
        m_file_backed = std::exchange(o.m_file_backed, false);
    }
    return *this;
}

formats::Status ScratchBuffer::create(uint64_t bytes, const std::string& what, ScratchBuffer* out) {
    *out = ScratchBuffer();
    const ScratchOptions options = scratchOptions();
    const uint64_t mapped = bytes ? bytes : 1;
    if (mapped > (uint64_t(1) << 47))
        return formats::Status::error(what + ": " + std::to_string(bytes) + " bytes is beyond any address space");
    ScratchBuffer b;
    b.m_size = bytes;
    b.m_mapped = mapped;
    if (bytes <= options.memory_limit) {
        void* p = ::mmap(nullptr, size_t(mapped), PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
        if (p == MAP_FAILED)
            return formats::Status::error(what + ": out of memory for " + mib(bytes) + " (" + std::strerror(errno) +
                                          ")");
        b.m_data = static_cast<uint8_t*>(p);
#ifdef MADV_HUGEPAGE
        // Transparent huge pages where the system allows them (madvise mode): the ray caster walks
        // the bricks in every direction, and 4 KiB pages made that a stream of TLB misses. Only a
        // hint: its failure changes nothing.
        if (mapped >= (uint64_t(2) << 20)) ::madvise(p, size_t(mapped), MADV_HUGEPAGE);
#endif
        *out = std::move(b);
        return formats::Status::success();
    }
    const std::string dir = directoryOf(options);
    const int fd = openUnlinked(dir);
    if (fd < 0)
        return formats::Status::error(what + ": scratch directory " + dir +
                                      ": cannot create a file: " + std::strerror(errno));
    // Reserve every block now: writing through the mapping must never meet a full disk (SIGBUS).
    if (const int e = ::posix_fallocate(fd, 0, off_t(mapped)); e != 0) {
        ::close(fd);
        return formats::Status::error(what + ": scratch directory " + dir + ": cannot reserve " + mib(bytes) + " (" +
                                      std::strerror(e) + ")");
    }
    void* p = ::mmap(nullptr, size_t(mapped), PROT_READ | PROT_WRITE, MAP_SHARED, fd, 0);
    const int map_errno = errno;
    ::close(fd);  // the mapping keeps the file alive until munmap
    if (p == MAP_FAILED)
        return formats::Status::error(what + ": scratch directory " + dir + ": cannot map " + mib(bytes) + " (" +
                                      std::strerror(map_errno) + ")");
    b.m_data = static_cast<uint8_t*>(p);
    b.m_file_backed = true;
    std::function<void(const std::string&)> reporter;
    {
        std::lock_guard<std::mutex> lock(g_mutex);
        reporter = g_reporter;
    }
    if (reporter)
        reporter("scratch: " + mib(bytes) + " for " + what + " in " + dir + " (an unlinked file, freed on exit)");
    *out = std::move(b);
    return formats::Status::success();
}

void ScratchBuffer::doneWriting() const {
    if (m_data && m_file_backed) ::madvise(m_data, size_t(m_mapped), MADV_RANDOM);
}

}  // namespace ibvr::baker
