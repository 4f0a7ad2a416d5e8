// ibvr/formats/allocator.h: where the asset reader and its containers get memory. A host that
// embeds the runtime passes its allocator (ibvr_allocator) down to here, so every buffer the reader
// holds (the file's bytes, cameras, proxy, visibility, BSP, decoded key views) and zstd's
// decompression contexts come from the host. A null Allocator, the default, is malloc/free; the
// baker and the tools use that.
#pragma once

#include <cstddef>
#include <cstdlib>
#include <new>
#include <string>
#include <vector>

namespace ibvr::formats {

// The same contract as ibvr_allocator: alloc returns memory aligned to `alignment` (a power of two,
// at most 64) or null; free is never called with null.
struct Allocator {
    void* (*alloc)(void* user, size_t size, size_t alignment) = nullptr;
    void (*free)(void* user, void* ptr) = nullptr;
    void* user = nullptr;

    void* allocate(size_t size, size_t alignment) const {
        if (size == 0) size = 1;
        if (alloc) return alloc(user, size, alignment);
        if (alignment <= alignof(std::max_align_t)) return std::malloc(size);
        return std::aligned_alloc(alignment, (size + alignment - 1) / alignment * alignment);
    }
    void deallocate(void* p) const {
        if (!p) return;
        if (free)
            free(user, p);
        else
            std::free(p);
    }
};

// A standard-library allocator over an Allocator (by pointer; null: malloc/free). Containers that
// use it compare equal, and so share storage on moves, only when they use the same Allocator.
template <typename T>
class AllocatorRef {
public:
    using value_type = T;
    AllocatorRef() = default;
    explicit AllocatorRef(const Allocator* a) : m_alloc(a) {}
    template <typename U>
    AllocatorRef(const AllocatorRef<U>& other) : m_alloc(other.source()) {}

    T* allocate(size_t n) {
        if (n > size_t(-1) / sizeof(T)) throw std::bad_alloc();
        const size_t align = alignof(T) < 16 ? 16 : alignof(T);
        void* p = m_alloc ? m_alloc->allocate(n * sizeof(T), align) : Allocator{}.allocate(n * sizeof(T), align);
        if (!p) throw std::bad_alloc();
        return static_cast<T*>(p);
    }
    void deallocate(T* p, size_t) {
        if (m_alloc)
            m_alloc->deallocate(p);
        else
            Allocator{}.deallocate(p);
    }
    const Allocator* source() const { return m_alloc; }
    template <typename U>
    bool operator==(const AllocatorRef<U>& o) const {
        return m_alloc == o.source();
    }
    template <typename U>
    bool operator!=(const AllocatorRef<U>& o) const {
        return m_alloc != o.source();
    }

private:
    const Allocator* m_alloc = nullptr;
};

template <typename T>
using Vector = std::vector<T, AllocatorRef<T>>;
using String = std::basic_string<char, std::char_traits<char>, AllocatorRef<char>>;

}  // namespace ibvr::formats
