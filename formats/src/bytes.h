// formats/src/bytes.h: the byte writer over the little-endian helpers of olf_layout.h and XXH64.
// Private to formats/ (the reader and writer never cast structs onto bytes; every field goes through
// these helpers, so the layout is independent of the host ABI).
#pragma once

#include <ibvr/formats/asset.h>
#include <ibvr/formats/file_read.h>
#include <ibvr/formats/olf_layout.h>

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

namespace ibvr::formats::detail {

// The little-endian loads and stores (olf_layout.h), here as they are in detail::.
using namespace ::ibvr::formats::layout;

// Appends little-endian values to a byte vector (the writer's serialiser).
class ByteWriter {
public:
    explicit ByteWriter(std::vector<uint8_t>* out) : m_out(out) {}
    void u32(uint32_t v) {
        put(4, [&](uint8_t* p) { storeU32(p, v); });
    }
    void u64(uint64_t v) {
        put(8, [&](uint8_t* p) { storeU64(p, v); });
    }
    void i32(int32_t v) {
        put(4, [&](uint8_t* p) { storeI32(p, v); });
    }
    void f32(float v) {
        put(4, [&](uint8_t* p) { storeF32(p, v); });
    }
    void f64(double v) {
        put(8, [&](uint8_t* p) { storeF64(p, v); });
    }
    void bytes(const void* data, size_t size) {
        const uint8_t* b = static_cast<const uint8_t*>(data);
        m_out->insert(m_out->end(), b, b + size);
    }

private:
    template <class F>
    void put(size_t n, F&& f) {
        size_t at = m_out->size();
        m_out->resize(at + n);
        f(m_out->data() + at);
    }
    std::vector<uint8_t>* m_out;
};

// XXH64 (Yann Collet's xxHash, 64-bit variant; algorithm as published in xxhash's
// doc/xxhash_spec.md). Written here because zstd does not export its copy publicly. formats/SPEC.md
// names it normatively; tests/formats check the reference test vectors.
uint64_t xxh64(const void* data, size_t size, uint64_t seed = 0);

// A file read in pieces (the asset reader's file source): opened read-only, close-on-exec, and
// refused unless it is a regular file; `size` is its size at open. Messages name `path`.
Status openForPieces(const char* path, int* fd, uint64_t* size);
// Reads exactly `n` bytes at `offset` (pread, retried on EINTR); a short read (the file shrank
// since it was opened) is an error that says so. The message names no file: callers add where.
Status readPiece(int fd, uint64_t offset, size_t n, uint8_t* dst);
void closePieces(int fd);

}  // namespace ibvr::formats::detail
