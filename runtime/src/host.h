// runtime/src/host.h: the host's allocator and log callback, carried by every runtime object, and
// the STL allocator adapter that routes the runtime's containers through the host's allocator.
#pragma once

#include <ibvr/formats/allocator.h>
#include <ibvr/ibvr.h>

#include <cstddef>
#include <cstdlib>
#include <cstring>
#include <new>
#include <string>
#include <utility>
#include <vector>

namespace ibvr::runtime {

class Host {
public:
    Host() = default;
    Host(const ibvr_allocator& allocator, const ibvr_log_callback& log) : m_allocator(allocator), m_log(log) {}

    void* allocate(size_t size, size_t alignment) const {
        if (size == 0) size = 1;
        if (m_allocator.alloc) return m_allocator.alloc(m_allocator.user, size, alignment);
        if (alignment <= alignof(std::max_align_t)) return std::malloc(size);
        return std::aligned_alloc(alignment, (size + alignment - 1) / alignment * alignment);
    }
    void deallocate(void* ptr) const {
        if (!ptr) return;
        if (m_allocator.free)
            m_allocator.free(m_allocator.user, ptr);
        else
            std::free(ptr);
    }

    // The same allocator for the formats reader (the asset's bytes, sections, zstd contexts).
    formats::Allocator formatsAllocator() const { return {m_allocator.alloc, m_allocator.free, m_allocator.user}; }

    void log(ibvr_log_level level, const std::string& message) const {
        if (m_log.fn && level >= m_log.min_level) m_log.fn(m_log.user, level, message.c_str());
    }

    // Logs an error, copies it into `out` (may be NULL) and returns `result`.
    ibvr_result fail(ibvr_result result, const std::string& message, ibvr_error* out) const {
        log(IBVR_LOG_ERROR, message);
        setError(out, message);
        return result;
    }

    static void setError(ibvr_error* out, const std::string& message) {
        if (!out) return;
        size_t n = message.size() < sizeof(out->message) - 1 ? message.size() : sizeof(out->message) - 1;
        std::memcpy(out->message, message.data(), n);
        out->message[n] = '\0';
    }

    // The allocator pair must be both set or both NULL.
    static bool validAllocator(const ibvr_allocator& a) { return (a.alloc == nullptr) == (a.free == nullptr); }

    // Constructs a T in memory from the host's allocator; nullptr when allocation fails.
    template <typename T, typename... Args>
    T* create(Args&&... args) const {
        void* mem = allocate(sizeof(T), alignof(T));
        if (!mem) return nullptr;
        try {
            return new (mem) T(std::forward<Args>(args)...);
        } catch (...) {
            deallocate(mem);
            throw;
        }
    }
    template <typename T>
    void destroy(T* object) const {
        if (!object) return;
        Host host = *this;  // the object may own the Host we were called on
        object->~T();
        host.deallocate(object);
    }

private:
    ibvr_allocator m_allocator{};
    ibvr_log_callback m_log{};
};

// std::allocator replacement backed by a Host (throws std::bad_alloc like std::allocator); a null
// Host is malloc/free (objects tests build on their own).
template <typename T>
class HostAllocator {
public:
    using value_type = T;
    HostAllocator() = default;
    explicit HostAllocator(const Host* host) : m_host(host) {}
    template <typename U>
    HostAllocator(const HostAllocator<U>& other) : m_host(other.host()) {}
    T* allocate(size_t n) {
        if (n > size_t(-1) / sizeof(T)) throw std::bad_alloc();
        void* p = (m_host ? *m_host : Host()).allocate(n * sizeof(T), alignof(T) < 16 ? 16 : alignof(T));
        if (!p) throw std::bad_alloc();
        return static_cast<T*>(p);
    }
    void deallocate(T* p, size_t) { (m_host ? *m_host : Host()).deallocate(p); }
    const Host* host() const { return m_host; }
    template <typename U>
    bool operator==(const HostAllocator<U>& o) const {
        return m_host == o.host();
    }

private:
    const Host* m_host = nullptr;
};

template <typename T>
using HostVector = std::vector<T, HostAllocator<T>>;

}  // namespace ibvr::runtime
