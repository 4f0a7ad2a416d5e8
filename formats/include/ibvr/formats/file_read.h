// ibvr/formats/file_read.h: the bounded whole-file read and the checksum every ibvr reader uses.
#pragma once

#include <ibvr/formats/allocator.h>
#include <ibvr/formats/status.h>

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace ibvr::formats {

// XXH64 of `size` bytes; seed 0 is the checksum the asset uses, also what resume records keep.
uint64_t checksumXxh64(const void* data, size_t size, uint64_t seed = 0);

// Reads the whole file at `path`, refusing (before allocating) a file larger than `max_bytes`.
Status readFileCapped(const std::string& path, uint64_t max_bytes, std::vector<uint8_t>* out);
// The same into a vector on an Allocator (allocator.h); allocates nothing else unless it fails.
Status readFileCapped(const char* path, uint64_t max_bytes, Vector<uint8_t>* out);

}  // namespace ibvr::formats
