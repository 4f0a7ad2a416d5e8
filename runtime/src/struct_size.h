// runtime/src/struct_size.h: the struct_size rule of ibvr.h ("Conventions"). Every struct that crosses
// the API starts with uint32_t struct_size; 0 means the 0.1 layout. Only that layout exists so far;
// when fields are appended, the sizes of the older layouts join the list here and the readers below
// copy as much as the caller's layout holds.
#pragma once

#include <cstdint>
#include <string>

namespace ibvr::runtime {

template <typename T>
bool knownStructSize(uint32_t size) {
    return size == 0 || size == sizeof(T);
}

// "FUNCTION: NAME: struct_size S is not a layout this library knows (0 or N)".
template <typename T>
std::string structSizeMessage(const char* function, const char* name, uint32_t size) {
    return std::string(function) + ": " + name + ": struct_size " + std::to_string(size) +
           " is not a layout this library knows (0 or " + std::to_string(sizeof(T)) +
           "; a header newer than the library?)";
}

// Fills the caller's out struct with `value`, keeping the caller's struct_size.
template <typename T>
void fillOut(const T& value, T* out) {
    const uint32_t size = out->struct_size;
    *out = value;
    out->struct_size = size;
}

}  // namespace ibvr::runtime
