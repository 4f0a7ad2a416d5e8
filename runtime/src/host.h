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
    Host(const ibvr_allocator& allocator, const ibvr_log_callback& log)
        : m_alloc{allocator.alloc, allocator.free, allocator.user}, m_log(log) {}

    void* allocate(size_t size, size_t alignment) const { return m_alloc.allocate(size, alignment); }
    void deallocate(void* ptr) const { m_alloc.deallocate(ptr); }

    // The host's allocator as the formats reader takes it (the asset's bytes, sections, zstd
    // contexts), and as the runtime's containers use it (HostAllocator).
    const formats::Allocator& allocator() const { return m_alloc; }
    formats::Allocator formatsAllocator() const { return m_alloc; }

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
    formats::Allocator m_alloc{};
    ibvr_log_callback m_log{};
};

// The standard-library allocator of the runtime's containers: formats::AllocatorRef over a Host's
// allocator (throws std::bad_alloc like std::allocator); a null Host is malloc/free (objects tests
// build on their own).
template <typename T>
class HostAllocator : public formats::AllocatorRef<T> {
public:
    HostAllocator() = default;
    explicit HostAllocator(const Host* host) : formats::AllocatorRef<T>(host ? &host->allocator() : nullptr) {}
    template <typename U>
    HostAllocator(const HostAllocator<U>& other) : formats::AllocatorRef<T>(other) {}
};

template <typename T>
using HostVector = std::vector<T, HostAllocator<T>>;

}  // namespace ibvr::runtime
