// runtime/src/struct_size.h: the struct_size rule of ibvr.h ("Conventions"). Every struct that crosses
// the API starts with uint32_t struct_size; 0 means the 0.1 layout. ibvr_frame_stats and
// ibvr_renderer_create_info have grown once (firstLayoutSize); the readers below copy as much as the
// caller's layout holds.
#pragma once

#include "host.h"

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <string>

namespace ibvr::runtime {

// The size struct_size 0 stands for: the struct's first layout (0.1).
template <typename T>
constexpr uint32_t firstLayoutSize() {
    return uint32_t(sizeof(T));
}
template <>
constexpr uint32_t firstLayoutSize<ibvr_frame_stats>() {
    return IBVR_FRAME_STATS_SIZE_0_1;
}
template <>
constexpr uint32_t firstLayoutSize<ibvr_renderer_create_info>() {
    return uint32_t(IBVR_RENDERER_CREATE_INFO_SIZE_0_1);
}

template <typename T>
bool knownStructSize(uint32_t size) {
    return size == 0 || size == sizeof(T) || size == firstLayoutSize<T>();
}

// "FUNCTION: NAME: struct_size S is not a layout this library knows (0 or N)".
template <typename T>
std::string structSizeMessage(const char* function, const char* name, uint32_t size) {
    return std::string(function) + ": " + name + ": struct_size " + std::to_string(size) +
           " is not a layout this library knows (0 or " + std::to_string(sizeof(T)) +
           "; a header newer than the library?)";
}

// The create-info a call was given (NULL: the defaults), checked: a struct_size this library knows
// and an allocator with both functions or neither. Only the layout the caller's struct_size names
// is read; the fields after it keep their defaults (zero). False, with the message in `out_error`,
// otherwise.
template <typename Info>
bool readCreateInfo(const Info* in, const char* function, Info* out, ibvr_error* out_error) {
    if (in && !knownStructSize<Info>(in->struct_size)) {
        Host::setError(out_error, structSizeMessage<Info>(function, "info", in->struct_size));
        return false;
    }
    *out = Info{};
    if (in) {
        const uint32_t size = in->struct_size == 0 ? firstLayoutSize<Info>() : in->struct_size;
        std::memcpy(static_cast<void*>(out), in, std::min<size_t>(size, sizeof(Info)));
    }
    if (!Host::validAllocator(out->allocator)) {
        Host::setError(out_error, std::string(function) + ": allocator: alloc and free must both be set or both NULL");
        return false;
    }
    return true;
}

// Creates a T on `host` (T's constructor takes the Host) and runs `init(T*)`; on any failure (init's
// result, an allocation, an exception: `on_exception`) destroys it again and returns the failure,
// with messages that start with `what`. *out is set only on success.
template <typename T, typename Init>
ibvr_result createObject(const Host& host, const char* what, ibvr_result on_exception, ibvr_error* out_error, T** out,
                         Init&& init) {
    T* object = nullptr;
    try {
        object = host.create<T>(host);
        if (!object) return host.fail(IBVR_ERROR_OUT_OF_MEMORY, std::string(what) + ": out of memory", out_error);
        const ibvr_result res = init(object);
        if (res != IBVR_SUCCESS) {
            host.destroy(object);
            return res;
        }
    } catch (const std::bad_alloc&) {
        host.destroy(object);
        return host.fail(IBVR_ERROR_OUT_OF_MEMORY, std::string(what) + ": out of memory", out_error);
    } catch (const std::exception& e) {
        host.destroy(object);
        return host.fail(on_exception, std::string(what) + ": " + e.what(), out_error);
    }
    *out = object;
    return IBVR_SUCCESS;
}

// Fills the caller's out struct with `value` up to the layout its struct_size names (0: the first),
// never past it, keeping the caller's struct_size.
template <typename T>
void fillOut(const T& value, T* out) {
    const uint32_t size = out->struct_size;
    const size_t bytes = std::min<size_t>(size == 0 ? firstLayoutSize<T>() : size, sizeof(T));
    std::memcpy(static_cast<void*>(out), &value, bytes);
    out->struct_size = size;
}

}  // namespace ibvr::runtime
