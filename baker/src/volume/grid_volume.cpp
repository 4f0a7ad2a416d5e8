// baker/src/volume/grid_volume.cpp: volumes read in place from a mapped file or a scratch buffer
// (grid_volume.h).
#include "grid_volume.h"

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cmath>
#include <csetjmp>
#include <csignal>
#include <cstring>
#include <limits>
#include <mutex>
#include <stdexcept>
#include <thread>
#include <vector>

namespace ibvr::baker::detail {

// ---- SIGBUS guard ---------------------------------------------------------------------------------

namespace {

thread_local sigjmp_buf* t_jump = nullptr;
struct sigaction g_previous {};
std::once_flag g_install_once;

void onSigbus(int sig, siginfo_t* info, void* context) {
    if (t_jump) siglongjmp(*t_jump, 1);
    // Not a guarded read: behave as if this handler were not there.
    if (g_previous.sa_flags & SA_SIGINFO) {
        if (g_previous.sa_sigaction) g_previous.sa_sigaction(sig, info, context);
        return;
    }
    if (g_previous.sa_handler == SIG_IGN) return;
    if (g_previous.sa_handler == SIG_DFL) {
        std::signal(SIGBUS, SIG_DFL);
        std::raise(SIGBUS);
        return;
    }
    g_previous.sa_handler(sig);
}

void installSigbusHandler() {
    struct sigaction sa {};
    sa.sa_sigaction = onSigbus;
    // SA_NODEFER: siglongjmp leaves the handler without restoring the mask (sigsetjmp(.., 0) saves
    // none, to keep guarded reads free of system calls), so SIGBUS must not be blocked inside it.
    sa.sa_flags = SA_SIGINFO | SA_NODEFER | SA_ONSTACK;
    sigemptyset(&sa.sa_mask);
    ::sigaction(SIGBUS, &sa, &g_previous);
}

}  // namespace

// ---- FileMapping ----------------------------------------------------------------------------------

FileMapping::~FileMapping() {
    if (m_data) ::munmap(m_data, size_t(m_size));
}

Status FileMapping::open(const std::string& path, const std::string& field, std::shared_ptr<FileMapping>* out) {
    const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd < 0) return errorAt(path, field, std::string("cannot open: ") + std::strerror(errno));
    struct stat st {};
    if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
        ::close(fd);
        return errorAt(path, field, "not a regular file");
    }
    std::shared_ptr<FileMapping> m(new FileMapping());
    m->m_path = path;
    m->m_size = uint64_t(st.st_size);
    if (m->m_size > 0) {
        void* p = ::mmap(nullptr, size_t(m->m_size), PROT_READ, MAP_SHARED, fd, 0);
        const int e = errno;
        ::close(fd);
        if (p == MAP_FAILED) return errorAt(path, field, std::string("cannot map: ") + std::strerror(e));
        m->m_data = static_cast<uint8_t*>(p);
    } else {
        ::close(fd);
    }
    *out = std::move(m);
    return Status::success();
}

// ---- Layout ---------------------------------------------------------------------------------------

GridLayout gridLayoutFor(const PayloadLayout& layout, bool host_big_endian) {
    GridLayout g;
    g.type = layout.type;
    g.swap = scalarTypeSize(layout.type) > 1 && layout.big_endian != host_big_endian;
    g.scale = layout.scale;
    g.offset = layout.offset;
    int64_t file_stride = 1;
    for (int a = 0; a < 3; ++a) {
        const int w = layout.world_axis[size_t(a)];
        if (layout.step[size_t(a)] < 0) {
            g.first += (layout.file_dims[size_t(a)] - 1) * file_stride;
            g.stride[size_t(w)] = -file_stride;
        } else {
            g.stride[size_t(w)] = file_stride;
        }
        file_stride *= layout.file_dims[size_t(a)];
    }
    return g;
}

// ---- GridVolume -----------------------------------------------------------------------------------

GridVolume::GridVolume(VolumeInfo info, std::shared_ptr<FileMapping> file, uint64_t offset, const GridLayout& layout)
    : m_info(std::move(info)), m_file(std::move(file)), m_layout(layout) {
    m_base = m_file->data() + offset;
    m_info.storage = VolumeStorage::Mapped;
}

GridVolume::GridVolume(VolumeInfo info, ScratchBuffer buffer, const GridLayout& layout)
    : m_info(std::move(info)), m_buffer(std::move(buffer)), m_layout(layout) {
    m_base = m_buffer.data();
    m_info.storage = m_buffer.fileBacked() ? VolumeStorage::DecodedFile : VolumeStorage::DecodedMemory;
}

namespace {

template <typename T>
T loadSwapped(const uint8_t* p) {
    uint8_t b[sizeof(T)];
    for (size_t i = 0; i < sizeof(T); ++i) b[i] = p[sizeof(T) - 1 - i];
    T v;
    std::memcpy(&v, b, sizeof(T));
    return v;
}

// One row of n values starting at element `e`, `step` elements apart.
template <typename T>
void convertRow(const uint8_t* base, int64_t e, int64_t step, int64_t n, const GridLayout& g, float* dst) {
    const bool scaled = !(g.scale == 1.0 && g.offset == 0.0);
    if (step == 1 && !g.swap && !scaled) {
        const uint8_t* p = base + e * int64_t(sizeof(T));
        for (int64_t i = 0; i < n; ++i) {
            T v;
            std::memcpy(&v, p + i * int64_t(sizeof(T)), sizeof(T));
            dst[i] = float(v);
        }
        return;
    }
    for (int64_t i = 0; i < n; ++i) {
        const uint8_t* p = base + (e + i * step) * int64_t(sizeof(T));
        T v;
        if (g.swap)
            v = loadSwapped<T>(p);
        else
            std::memcpy(&v, p, sizeof(T));
        dst[i] = scaled ? float(g.scale * double(v) + g.offset) : float(v);
    }
}

}  // namespace

Status GridVolume::readRows(int64_t x0, int64_t y0, int64_t z0, int64_t nx, int64_t ny, int64_t nz, float* dst) const {
    const GridLayout& g = m_layout;
    for (int64_t z = 0; z < nz; ++z) {
        for (int64_t y = 0; y < ny; ++y) {
            const int64_t e = g.first + x0 * g.stride[0] + (y0 + y) * g.stride[1] + (z0 + z) * g.stride[2];
            switch (g.type) {
                case ScalarType::Int8: convertRow<int8_t>(m_base, e, g.stride[0], nx, g, dst); break;
                case ScalarType::UInt8: convertRow<uint8_t>(m_base, e, g.stride[0], nx, g, dst); break;
                case ScalarType::Int16: convertRow<int16_t>(m_base, e, g.stride[0], nx, g, dst); break;
                case ScalarType::UInt16: convertRow<uint16_t>(m_base, e, g.stride[0], nx, g, dst); break;
                case ScalarType::Int32: convertRow<int32_t>(m_base, e, g.stride[0], nx, g, dst); break;
                case ScalarType::UInt32: convertRow<uint32_t>(m_base, e, g.stride[0], nx, g, dst); break;
                case ScalarType::Float32: convertRow<float>(m_base, e, g.stride[0], nx, g, dst); break;
                case ScalarType::Float64: convertRow<double>(m_base, e, g.stride[0], nx, g, dst); break;
            }
            dst += nx;
        }
    }
    return Status::success();
}

Status GridVolume::readBox(int64_t x0, int64_t y0, int64_t z0, int64_t nx, int64_t ny, int64_t nz, float* dst) const {
    const auto& d = m_info.dims;
    if (x0 < 0 || y0 < 0 || z0 < 0 || nx < 0 || ny < 0 || nz < 0 || nx > d[0] - x0 || ny > d[1] - y0 || nz > d[2] - z0)
        throw std::out_of_range("GridVolume::readBox: box outside the grid");
    std::call_once(g_install_once, installSigbusHandler);
    sigjmp_buf jump;
    sigjmp_buf* const outer = t_jump;
    if (sigsetjmp(jump, 0) != 0) {
        t_jump = outer;
        const std::string what = m_file ? m_file->path() : m_info.source + " (scratch copy)";
        return errorAt(what, "data",
                       "the data could not be read where it is mapped (SIGBUS: the file was truncated or "
                       "changed under the bake, or the disk failed)");
    }
    t_jump = &jump;
    (void)readRows(x0, y0, z0, nx, ny, nz, dst);
    t_jump = outer;
    return Status::success();
}

namespace {

// Widens [*lo, *hi] by the values of v[0, n) and says whether any value is not finite (NaN or
// infinite; the range is then meaningless: the caller refuses the volume). On
// the values' bits as integers ordered like the floats (sign-magnitude to two's complement), so the
// compiler vectorizes the reduction (float min/max reductions it leaves scalar without fast-math).
bool floatRange(const float* v, size_t n, float* lo, float* hi) {
    // Float bits <-> integers ordered like the floats: negative values get their magnitude bits
    // flipped. The map is its own inverse.
    auto flip = [](int32_t b) { return b ^ ((b >> 31) & 0x7fffffff); };
    auto bits = [](float f) {
        int32_t b;
        std::memcpy(&b, &f, 4);
        return b;
    };
    int32_t kl = flip(bits(*lo)), kh = flip(bits(*hi));
    uint32_t special = 0;  // an exponent of all ones: infinite or NaN
    for (size_t i = 0; i < n; ++i) {
        const int32_t b = bits(v[i]), k = flip(b);
        special |= uint32_t((uint32_t(b) & 0x7f800000u) == 0x7f800000u);
        kl = std::min(kl, k);  // (with non-finite values the range is not used)
        kh = std::max(kh, k);
    }
    auto value = [&](int32_t k) {
        const int32_t b = flip(k);
        float f;
        std::memcpy(&f, &b, 4);
        return f;
    };
    *lo = value(kl);
    *hi = value(kh);
    return special != 0;
}

}  // namespace

Status GridVolume::scanRange(unsigned threads, const std::string& name, const std::string& field) {
    const int64_t nx = m_info.dims[0], ny = m_info.dims[1], nz = m_info.dims[2];
    if (threads == 0) threads = std::max(1u, std::thread::hardware_concurrency());
    threads = unsigned(std::min<int64_t>(threads, nz));
    // Reads of about 256 KiB (whole planes, at least one): a buffer that stays in cache, where
    // larger ones cost fresh memory (on some VMs first touches dominate this scan).
    const int64_t plane = nx * ny;
    const int64_t rows = std::max<int64_t>(1, std::min<int64_t>(nz, (int64_t(1) << 16) / std::max<int64_t>(1, plane)));
    struct Part {
        float lo = std::numeric_limits<float>::infinity(), hi = -std::numeric_limits<float>::infinity();
        int64_t bad = -1;  // first non-finite voxel (linear index), -1 none
        Status status = Status::success();
    };
    std::vector<Part> parts(threads);
    std::atomic<int64_t> next{0};
    std::atomic<bool> stop{false};
    auto work = [&](unsigned w) {
        Part& part = parts[w];
        std::vector<float> buf(size_t(plane * rows));
        for (;;) {
            const int64_t z0 = next.fetch_add(rows);
            if (z0 >= nz || stop) break;
            const int64_t n = std::min(rows, nz - z0);
            if (Status s = readBox(0, 0, z0, nx, ny, n, buf.data()); !s.ok()) {
                part.status = s;
                stop = true;
                break;
            }
            const size_t count = size_t(plane * n);
            float lo = part.lo, hi = part.hi;
            const bool non_finite = floatRange(buf.data(), count, &lo, &hi);
            part.lo = lo;
            part.hi = hi;
            if (non_finite) {
                for (size_t i = 0; i < count; ++i)
                    if (!std::isfinite(buf[i])) {
                        const int64_t at = z0 * plane + int64_t(i);
                        if (part.bad < 0 || at < part.bad) part.bad = at;
                        break;
                    }
            }
        }
    };
    std::vector<std::thread> pool;
    for (unsigned w = 1; w < threads; ++w) pool.emplace_back(work, w);
    work(0);
    for (auto& t : pool) t.join();
    float lo = std::numeric_limits<float>::infinity(), hi = -lo;
    int64_t bad = -1;
    for (const Part& p : parts) {
        if (!p.status.ok()) return p.status;
        lo = std::min(lo, p.lo);
        hi = std::max(hi, p.hi);
        if (p.bad >= 0 && (bad < 0 || p.bad < bad)) bad = p.bad;
    }
    if (bad >= 0) return errorAt(name, field, nonFiniteVoxelProblem(uint64_t(bad), m_info.dims));
    m_info.value_min = lo;
    m_info.value_max = hi;
    return Status::success();
}

}  // namespace ibvr::baker::detail
