// formats/src/png_io.cpp: RGBA PNG read/write for ray slices, key views and rendered images.
// In memory: float, PREMULTIPLIED, linear. In the file: straight alpha as PNG defines, 8 or 16 bit,
// values linear (no gamma is applied in either direction; gAMA/sRGB/iCCP chunks are ignored).
//
// libpng reports errors by longjmp. To keep that well-defined in C++, every libpng call runs inside
// a small function whose frame holds only trivially destructible objects; buffers are allocated
// outside those frames (after the header has been read and its dimensions capped) and passed in as
// raw pointers.
//
// Fast path: the PNGs this project writes (RGBA, 8 or 16 bit, not interlaced) are decoded with
// libdeflate, several times faster than zlib's inflate (the keyviews stage reads thousands of
// slices). It checks every chunk's CRC and the zlib Adler-32 as libpng does and hands every file it
// does not accept, for whatever reason, to libpng, so errors and other PNG kinds are libpng's.
#include <ibvr/formats/file_write.h>
#include <ibvr/formats/rayslices.h>

#include <libdeflate.h>
#include <png.h>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include <algorithm>
#include <bit>
#include <cmath>
#include <csetjmp>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <memory>

namespace ibvr::formats {
namespace {

struct PngErrorState {
    char message[256];
};

[[noreturn]] void pngError(png_structp png, png_const_charp msg) {
    auto* st = static_cast<PngErrorState*>(png_get_error_ptr(png));
    std::snprintf(st->message, sizeof st->message, "%s", msg ? msg : "libpng error");
    png_longjmp(png, 1);
}

void pngWarning(png_structp, png_const_charp) {
    // Warnings (bad ancillary chunk CRCs, unknown chunks) do not affect the pixels; stay silent.
}

// ---- Reading ------------------------------------------------------------------------------------

struct MemorySource {
    const uint8_t* data;
    size_t size;
    size_t pos;
};

void readFromMemory(png_structp png, png_bytep out, size_t n) {
    auto* src = static_cast<MemorySource*>(png_get_io_ptr(png));
    if (n > src->size - src->pos) png_error(png, "file is truncated");
    std::memcpy(out, src->data + src->pos, n);
    src->pos += n;
}

struct PngReadInfo {
    uint32_t width, height;
    int bit_depth;     // after transforms: 8 or 16
    size_t row_bytes;  // after transforms
};

// Reads the header and sets the transforms to RGBA at 8 or 16 bits. Only POD locals.
bool pngReadHeader(png_structp png, png_infop info, MemorySource* src, uint32_t max_side, PngReadInfo* out) {
    if (setjmp(png_jmpbuf(png))) return false;
    png_set_read_fn(png, src, readFromMemory);
    png_set_user_limits(png, max_side, max_side);
    png_set_keep_unknown_chunks(png, PNG_HANDLE_CHUNK_NEVER, nullptr, 0);
    png_read_info(png, info);
    png_uint_32 w = 0, h = 0;
    int depth = 0, color = 0, interlace = 0;
    png_get_IHDR(png, info, &w, &h, &depth, &color, &interlace, nullptr, nullptr);
    if (color == PNG_COLOR_TYPE_PALETTE) png_set_palette_to_rgb(png);
    if (color == PNG_COLOR_TYPE_GRAY && depth < 8) png_set_expand_gray_1_2_4_to_8(png);
    if (png_get_valid(png, info, PNG_INFO_tRNS)) png_set_tRNS_to_alpha(png);
    if (color == PNG_COLOR_TYPE_GRAY || color == PNG_COLOR_TYPE_GRAY_ALPHA) png_set_gray_to_rgb(png);
    const bool has_alpha = (color & PNG_COLOR_MASK_ALPHA) || png_get_valid(png, info, PNG_INFO_tRNS);
    if (!has_alpha) png_set_add_alpha(png, depth == 16 ? 0xFFFF : 0xFF, PNG_FILLER_AFTER);
    if (interlace != PNG_INTERLACE_NONE) png_set_interlace_handling(png);
    if (depth == 16 && std::endian::native == std::endian::little) png_set_swap(png);  // host-order uint16
    png_read_update_info(png, info);
    out->width = w;
    out->height = h;
    out->bit_depth = png_get_bit_depth(png, info);
    out->row_bytes = png_get_rowbytes(png, info);
    return true;
}

bool pngReadRows(png_structp png, png_infop info, png_bytepp rows) {
    if (setjmp(png_jmpbuf(png))) return false;
    png_read_image(png, rows);
    png_read_end(png, info);
    return true;
}

// ---- Fast path --------------------------------------------------------------------------------

inline uint32_t be32(const uint8_t* p) {
    return (uint32_t(p[0]) << 24) | (uint32_t(p[1]) << 16) | (uint32_t(p[2]) << 8) | p[3];
}

inline uint8_t paethPredictor(int a, int b, int c) {
    const int p = a + b - c, pa = std::abs(p - a), pb = std::abs(p - b), pc = std::abs(p - c);
    if (pa <= pb && pa <= pc) return uint8_t(a);
    return uint8_t(pb <= pc ? b : c);
}

#if defined(__SSE2__)
// Paeth reversal one pixel (4 or 8 bytes) at a time in 16-bit lanes: the bytes of a pixel are
// independent, only pixel to pixel is serial. Same result as paethPredictor per byte (ties: a, b).
inline __m128i loadPixel(const uint8_t* p, size_t bpp) {
    if (bpp == 8) return _mm_loadl_epi64(reinterpret_cast<const __m128i*>(p));
    int32_t v;
    std::memcpy(&v, p, 4);
    return _mm_cvtsi32_si128(v);
}
inline void storePixel(uint8_t* p, __m128i v, size_t bpp) {
    if (bpp == 8) {
        _mm_storel_epi64(reinterpret_cast<__m128i*>(p), v);
        return;
    }
    const int32_t x = _mm_cvtsi128_si32(v);
    std::memcpy(p, &x, 4);
}
void unpaethSse2(uint8_t* cur, const uint8_t* prev, size_t n, size_t bpp) {
    const __m128i zero = _mm_setzero_si128();
    __m128i a = zero, c = zero;  // left pixel (reconstructed) and upper-left, 16-bit lanes
    for (size_t x = 0; x + bpp <= n; x += bpp) {
        const __m128i b = _mm_unpacklo_epi8(loadPixel(prev + x, bpp), zero);
        const __m128i raw = _mm_unpacklo_epi8(loadPixel(cur + x, bpp), zero);
        // pa = |b - c|, pb = |a - c|, pc = |a + b - 2c|
        const __m128i bc = _mm_sub_epi16(b, c), ac = _mm_sub_epi16(a, c);
        const __m128i pa = _mm_max_epi16(bc, _mm_sub_epi16(zero, bc));
        const __m128i pb = _mm_max_epi16(ac, _mm_sub_epi16(zero, ac));
        const __m128i abc = _mm_add_epi16(ac, bc);
        const __m128i pc = _mm_max_epi16(abc, _mm_sub_epi16(zero, abc));
        // a when pa <= pb && pa <= pc; else b when pb <= pc; else c.
        const __m128i not_a = _mm_or_si128(_mm_cmpgt_epi16(pa, pb), _mm_cmpgt_epi16(pa, pc));
        const __m128i not_b = _mm_cmpgt_epi16(pb, pc);
        const __m128i bc_pick = _mm_or_si128(_mm_and_si128(not_b, c), _mm_andnot_si128(not_b, b));
        const __m128i pred = _mm_or_si128(_mm_and_si128(not_a, bc_pick), _mm_andnot_si128(not_a, a));
        const __m128i v = _mm_and_si128(_mm_add_epi16(raw, pred), _mm_set1_epi16(0xFF));
        storePixel(cur + x, _mm_packus_epi16(v, v), bpp);
        a = v;
        c = b;
    }
}
#endif

// Reverses PNG filter `type` on one row of `n` bytes, `bpp` bytes per pixel, `prev` the previous
// reconstructed row (nullptr for the first). Returns false for an unknown type.
bool unfilterRow(int type, uint8_t* cur, const uint8_t* prev, size_t n, size_t bpp) {
    switch (type) {
        case 0: return true;
        case 1:
            for (size_t x = bpp; x < n; ++x) cur[x] = uint8_t(cur[x] + cur[x - bpp]);
            return true;
        case 2:
            if (prev)
                for (size_t x = 0; x < n; ++x) cur[x] = uint8_t(cur[x] + prev[x]);
            return true;
        case 3:
            if (!prev) {
                for (size_t x = bpp; x < n; ++x) cur[x] = uint8_t(cur[x] + (cur[x - bpp] >> 1));
                return true;
            }
            for (size_t x = 0; x < bpp; ++x) cur[x] = uint8_t(cur[x] + (prev[x] >> 1));
            for (size_t x = bpp; x < n; ++x) cur[x] = uint8_t(cur[x] + ((cur[x - bpp] + prev[x]) >> 1));
            return true;
        case 4:
            if (!prev) {  // b = c = 0: Paeth picks a
                for (size_t x = bpp; x < n; ++x) cur[x] = uint8_t(cur[x] + cur[x - bpp]);
                return true;
            }
#if defined(__SSE2__)
            if (bpp == 4 || bpp == 8) {
                unpaethSse2(cur, prev, n, bpp);
                return true;
            }
#endif
            for (size_t x = 0; x < bpp; ++x) cur[x] = uint8_t(cur[x] + prev[x]);
            for (size_t x = bpp; x < n; ++x)
                cur[x] = uint8_t(cur[x] + paethPredictor(cur[x - bpp], prev[x], prev[x - bpp]));
            return true;
        default: return false;
    }
}

struct Inflater {
    libdeflate_decompressor* d = libdeflate_alloc_decompressor();
    ~Inflater() { libdeflate_free_decompressor(d); }
};

// Decodes `data` into `out` when it is a PNG the fast path takes: signature, IHDR (RGBA, 8 or 16
// bit, deflate, filter 0, not interlaced, within the limits), consecutive IDATs, IEND; ancillary
// chunks skipped; every CRC right; one zlib stream (Adler-32 right) of exactly the image's size; row
// filters 0..4. Anything else returns false and leaves the file to libpng.
bool decodeFast(const uint8_t* data, size_t size, const RaySliceLimits& limits, PngSamples* out) {
    thread_local Inflater inflater;
    thread_local std::vector<uint8_t> zdata, filtered;
    if (!inflater.d || size < 8 + 25 || std::memcmp(data + 12, "IHDR", 4) != 0 || be32(data + 8) != 13) return false;
    const uint32_t w = be32(data + 16), h = be32(data + 20);
    const int depth = data[24], color = data[25];
    if (w == 0 || h == 0 || w > 0x7FFFFFFFu || h > 0x7FFFFFFFu || color != 6 || (depth != 8 && depth != 16) ||
        data[26] != 0 || data[27] != 0 || data[28] != 0)
        return false;
    const uint64_t pixels = uint64_t(w) * h;
    if (pixels > limits.max_image_pixels || w > limits.max_image_pixels || h > limits.max_image_pixels) return false;
    zdata.clear();
    size_t pos = 8;
    bool seen_idat = false, idat_done = false, ended = false;
    while (!ended) {
        if (size - pos < 12) return false;
        const uint32_t len = be32(data + pos);
        if (len > 0x7FFFFFFFu || len > size - pos - 12) return false;
        const uint8_t* type = data + pos + 4;
        const uint8_t* body = data + pos + 8;
        for (int i = 0; i < 4; ++i)
            if (!((type[i] >= 'A' && type[i] <= 'Z') || (type[i] >= 'a' && type[i] <= 'z'))) return false;
        if (libdeflate_crc32(0, type, size_t(len) + 4) != be32(body + len)) return false;
        if (std::memcmp(type, "IDAT", 4) == 0) {
            if (idat_done) return false;
            seen_idat = true;
            zdata.insert(zdata.end(), body, body + len);
        } else {
            if (seen_idat) idat_done = true;
            if (std::memcmp(type, "IEND", 4) == 0) {
                if (len != 0) return false;
                ended = true;
            } else if (pos != 8 && !(type[0] & 0x20)) {
                return false;  // a critical chunk other than IHDR/IDAT/IEND (PLTE...): libpng's business
            } else if (pos != 8 && std::memcmp(type, "IHDR", 4) == 0) {
                return false;
            }
        }
        pos += 12 + size_t(len);
    }
    if (!seen_idat) return false;
    const size_t bpp = size_t(depth / 8) * 4;
    const size_t row = size_t(w) * bpp;
    const uint64_t raw_size = uint64_t(h) * (1 + row);
    // Large images are rare here and stay with libpng (no second full-size buffer); a stream that
    // cannot inflate to the image's size (deflate expands at most 1032:1) is libpng's to refuse.
    if (raw_size > (uint64_t(64) << 20) || raw_size / 1032 > zdata.size()) return false;
    filtered.resize(size_t(raw_size));
    size_t in_used = 0, out_used = 0;
    if (libdeflate_zlib_decompress_ex(inflater.d, zdata.data(), zdata.size(), filtered.data(), filtered.size(),
                                      &in_used, &out_used) != LIBDEFLATE_SUCCESS ||
        in_used != zdata.size() || out_used != filtered.size())
        return false;
    uint8_t* base = nullptr;
    if (depth == 8) {
        out->rgba8.resize(size_t(pixels) * 4);
        base = out->rgba8.data();
    } else {
        out->rgba16.resize(size_t(pixels) * 4);
        base = reinterpret_cast<uint8_t*>(out->rgba16.data());
    }
    // Unfilter in place, then copy each row out (16-bit: from big-endian, in the same pass).
    for (uint32_t y = 0; y < h; ++y) {
        uint8_t* cur = filtered.data() + size_t(y) * (1 + row) + 1;
        if (!unfilterRow(cur[-1], cur, y ? cur - 1 - row : nullptr, row, bpp)) return false;
        if (depth == 8) {
            std::memcpy(base + size_t(y) * row, cur, row);
        } else {
            uint16_t* dst = out->rgba16.data() + size_t(y) * w * 4;
            for (size_t i = 0; i < size_t(w) * 4; ++i) dst[i] = uint16_t((uint16_t(cur[2 * i]) << 8) | cur[2 * i + 1]);
        }
    }
    out->width = w;
    out->height = h;
    out->bits = depth;
    return true;
}

// ---- Writing ------------------------------------------------------------------------------------
// Written by hand with libdeflate (several times faster than libpng's zlib deflate at the same
// level and ratio; the slices stage writes tens of thousands of PNGs): signature, IHDR, the zlib
// stream in IDAT chunks, IEND. Row filters: kPngFast puts Up on every row (the cheapest for a reader
// to undo, for a few bytes more; docs/benchmarks.md);
// higher levels take, per row, the filter with the smallest sum of |residual| (signed bytes), the
// PNG spec's recommended heuristic (libpng's default too).

void putBe32(std::vector<uint8_t>* out, uint32_t v) {
    const uint8_t b[4] = {uint8_t(v >> 24), uint8_t(v >> 16), uint8_t(v >> 8), uint8_t(v)};
    out->insert(out->end(), b, b + 4);
}

void putChunk(std::vector<uint8_t>* out, const char type[4], const uint8_t* body, size_t len) {
    putBe32(out, uint32_t(len));
    const size_t at = out->size();
    out->insert(out->end(), type, type + 4);
    if (len) out->insert(out->end(), body, body + len);
    putBe32(out, uint32_t(libdeflate_crc32(0, out->data() + at, len + 4)));
}

// Filters row `cur` (n bytes; `prev` the row above or nullptr) with `type` into out[0..n). The
// loops have no branches inside, so the compiler vectorises them (Paeth included: its predictor
// reads only the unfiltered rows when encoding).
void filterRow(int type, const uint8_t* cur, const uint8_t* prev, size_t n, size_t bpp, uint8_t* out) {
    const size_t head = std::min(bpp, n);
    if (type == 0) {
        std::memcpy(out, cur, n);
        return;
    }
    if (type == 2 && prev) {
        for (size_t x = 0; x < n; ++x) out[x] = uint8_t(cur[x] - prev[x]);
        return;
    }
    if (type == 2) {
        std::memcpy(out, cur, n);
        return;
    }
    if (type == 1 || (type == 4 && !prev)) {  // Sub; Paeth on the first row (b = c = 0) is Sub
        for (size_t x = 0; x < head; ++x) out[x] = cur[x];
        for (size_t x = bpp; x < n; ++x) out[x] = uint8_t(cur[x] - cur[x - bpp]);
        return;
    }
    if (type == 3) {
        for (size_t x = 0; x < head; ++x) out[x] = uint8_t(cur[x] - ((prev ? prev[x] : 0) >> 1));
        if (prev)
            for (size_t x = bpp; x < n; ++x) out[x] = uint8_t(cur[x] - ((int(cur[x - bpp]) + int(prev[x])) >> 1));
        else
            for (size_t x = bpp; x < n; ++x) out[x] = uint8_t(cur[x] - (cur[x - bpp] >> 1));
        return;
    }
    for (size_t x = 0; x < head; ++x) out[x] = uint8_t(cur[x] - prev[x]);
    for (size_t x = bpp; x < n; ++x) {
        const int a = cur[x - bpp], b = prev[x], c = prev[x - bpp];
        const int pa = std::abs(b - c), pb = std::abs(a - c), pc = std::abs(a + b - 2 * c);
        const int pred = (pa <= pb && pa <= pc) ? a : (pb <= pc ? b : c);
        out[x] = uint8_t(cur[x] - pred);
    }
}

uint64_t residualCost(const uint8_t* f, size_t n) {
    uint64_t sum = 0;
    for (size_t x = 0; x < n; ++x) sum += uint64_t(f[x] < 128 ? f[x] : 256 - f[x]);
    return sum;
}

struct Deflater {
    int level = -1;
    libdeflate_compressor* c = nullptr;
    libdeflate_compressor* get(int want) {
        if (want != level) {
            libdeflate_free_compressor(c);
            c = libdeflate_alloc_compressor(want);
            level = c ? want : -1;
        }
        return c;
    }
    ~Deflater() { libdeflate_free_compressor(c); }
};

// pixels: h rows of packed samples (16-bit big-endian); color 2 (RGB) or 6 (RGBA).
Status encodeRows(const std::string& name, const std::vector<uint8_t>& pixels, uint32_t w, uint32_t h, int bits,
                  int color, int zlib_level, std::vector<uint8_t>* out) {
    const size_t channels = color == 6 ? 4 : 3;
    const size_t bpp = channels * size_t(bits / 8);
    const size_t row = size_t(w) * bpp;
    if (w == 0 || h == 0 || pixels.size() != row * h)
        return Status::error(name + ": PNG encoding: " + std::to_string(pixels.size()) + " bytes for " +
                             std::to_string(w) + "x" + std::to_string(h));
    if (w > 0x7FFFFFFFu || h > 0x7FFFFFFFu) return Status::error(name + ": PNG encoding: image too large");
    thread_local std::vector<uint8_t> raw, trial, zbuf;
    thread_local Deflater deflater;
    raw.resize((row + 1) * h);
    trial.resize(row);
    for (uint32_t y = 0; y < h; ++y) {
        const uint8_t* cur = pixels.data() + size_t(y) * row;
        const uint8_t* prev = y ? cur - row : nullptr;
        uint8_t* dst = raw.data() + size_t(y) * (row + 1);
        if (zlib_level <= kPngFast) {
            dst[0] = zlib_level == 0 ? 0 : 2;  // Up: the cheapest to undo
            filterRow(dst[0], cur, prev, row, bpp, dst + 1);
            continue;
        }
        uint64_t best = UINT64_MAX;
        for (int type = 0; type < 5; ++type) {
            filterRow(type, cur, prev, row, bpp, trial.data());
            const uint64_t cost = residualCost(trial.data(), row);
            if (cost < best) {
                best = cost;
                dst[0] = uint8_t(type);
                std::memcpy(dst + 1, trial.data(), row);
            }
        }
    }
    // libdeflate levels 1..12 (0: stored); zlib's 1..9 map to the same numbers.
    libdeflate_compressor* c = deflater.get(std::clamp(zlib_level, 0, 12));
    if (!c) return Status::error(name + ": PNG encoding: cannot create a compressor (out of memory)");
    zbuf.resize(libdeflate_zlib_compress_bound(c, raw.size()));
    const size_t zsize = libdeflate_zlib_compress(c, raw.data(), raw.size(), zbuf.data(), zbuf.size());
    if (zsize == 0) return Status::error(name + ": PNG encoding: compression failed");
    out->clear();
    out->reserve(zsize + 64 + (zsize >> 20) * 12);
    static const uint8_t signature[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1A, '\n'};
    out->insert(out->end(), signature, signature + 8);
    uint8_t ihdr[13] = {uint8_t(w >> 24),
                        uint8_t(w >> 16),
                        uint8_t(w >> 8),
                        uint8_t(w),
                        uint8_t(h >> 24),
                        uint8_t(h >> 16),
                        uint8_t(h >> 8),
                        uint8_t(h),
                        uint8_t(bits),
                        uint8_t(color),
                        0,
                        0,
                        0};
    putChunk(out, "IHDR", ihdr, sizeof ihdr);
    constexpr size_t kMaxIdat = size_t(1) << 30;
    for (size_t at = 0; at < zsize; at += kMaxIdat)
        putChunk(out, "IDAT", zbuf.data() + at, std::min(kMaxIdat, zsize - at));
    putChunk(out, "IEND", nullptr, 0);
    return Status::success();
}

// Rounds (never truncates) v in [0, 1] to an integer in [0, max]; NaN and negatives become 0.
inline uint32_t quantize(float v, uint32_t max) {
    if (!(v > 0.0f)) return 0;
    if (v >= 1.0f) return max;
    return uint32_t(double(v) * max + 0.5);  // floor: the value is positive (a call without SSE4.1)
}

Status checkImage(const std::string& name, const ImageRGBA& image) {
    if (image.width == 0 || image.height == 0)
        return Status::error(name + ": image is empty (" + std::to_string(image.width) + "x" +
                             std::to_string(image.height) + ")");
    if (image.rgba.size() != size_t(image.width) * image.height * 4)
        return Status::error(name + ": image holds " + std::to_string(image.rgba.size()) + " floats, expected " +
                             std::to_string(size_t(image.width) * image.height * 4));
    return Status::success();
}

}  // namespace

float pngStoredAlpha(float a, int bits) {
    const uint32_t max = bits == 8 ? 255u : 65535u;
    return float(quantize(a, max)) * (1.0f / float(max));
}

Status encodePngRGBA(const ImageRGBA& image, int bits, std::vector<uint8_t>* out, int zlib_level) {
    if (bits != 8 && bits != 16) return Status::error("PNG: bit depth " + std::to_string(bits) + " is not 8 or 16");
    if (zlib_level < 0 || zlib_level > 9)
        return Status::error("PNG: zlib level " + std::to_string(zlib_level) + " is not in 0..9");
    if (Status s = checkImage("PNG", image); !s.ok()) return s;
    const uint32_t max = bits == 8 ? 255u : 65535u;
    const size_t bytes_per = size_t(bits / 8);
    const size_t n = size_t(image.width) * image.height;
    std::vector<uint8_t> pixels(n * 4 * bytes_per);
    for (size_t i = 0; i < n; ++i) {
        const float* p = &image.rgba[i * 4];
        const float a = p[3];
        uint32_t q[4];
        for (int c = 0; c < 3; ++c) q[c] = a > 0.0f ? quantize(p[c] / a, max) : 0;
        q[3] = quantize(a, max);
        for (int c = 0; c < 4; ++c) {
            if (bits == 8) {
                pixels[i * 4 + size_t(c)] = uint8_t(q[c]);
            } else {  // PNG stores 16-bit samples big-endian
                pixels[(i * 4 + size_t(c)) * 2] = uint8_t(q[c] >> 8);
                pixels[(i * 4 + size_t(c)) * 2 + 1] = uint8_t(q[c]);
            }
        }
    }
    return encodeRows("PNG", pixels, image.width, image.height, bits, 6, zlib_level, out);
}

Status encodePngSamples(const PngSamples& samples, std::vector<uint8_t>* out, int zlib_level) {
    if (samples.bits != 8 && samples.bits != 16)
        return Status::error("PNG: bit depth " + std::to_string(samples.bits) + " is not 8 or 16");
    if (zlib_level < 0 || zlib_level > 9)
        return Status::error("PNG: zlib level " + std::to_string(zlib_level) + " is not in 0..9");
    const size_t n = size_t(samples.width) * samples.height * 4;
    if (n == 0 || (samples.bits == 8 ? samples.rgba8.size() : samples.rgba16.size()) != n)
        return Status::error("PNG: samples do not match " + std::to_string(samples.width) + "x" +
                             std::to_string(samples.height));
    if (samples.bits == 8)
        return encodeRows("PNG", samples.rgba8, samples.width, samples.height, 8, 6, zlib_level, out);
    std::vector<uint8_t> pixels(n * 2);
    for (size_t i = 0; i < n; ++i) {  // PNG stores 16-bit samples big-endian
        pixels[i * 2] = uint8_t(samples.rgba16[i] >> 8);
        pixels[i * 2 + 1] = uint8_t(samples.rgba16[i]);
    }
    return encodeRows("PNG", pixels, samples.width, samples.height, 16, 6, zlib_level, out);
}

Status writePngRGBA(const std::string& path, const ImageRGBA& image, int bits, int zlib_level, bool durable) {
    std::vector<uint8_t> bytes;
    if (Status s = encodePngRGBA(image, bits, &bytes, zlib_level); !s.ok())
        return Status::error(path + ": " + s.message);
    return writeFileAtomic(path, bytes.data(), bytes.size(), durable);
}

Status writePngOver(const std::string& path, const ImageRGBA& image, const float background[3]) {
    if (Status s = checkImage(path, image); !s.ok()) return s;
    const size_t n = size_t(image.width) * image.height;
    std::vector<uint8_t> pixels(n * 3);
    for (size_t i = 0; i < n; ++i) {
        const float* p = &image.rgba[i * 4];
        const float a = std::isfinite(p[3]) ? std::clamp(p[3], 0.0f, 1.0f) : 0.0f;
        for (int c = 0; c < 3; ++c)
            pixels[i * 3 + size_t(c)] = uint8_t(quantize(p[c] + (1.0f - a) * background[c], 255));
    }
    std::vector<uint8_t> bytes;
    if (Status s = encodeRows(path, pixels, image.width, image.height, 8, 2, kPngSmall, &bytes); !s.ok()) return s;
    return writeFileAtomic(path, bytes.data(), bytes.size());
}

Status readPngSamplesMemory(const uint8_t* data, size_t size, const std::string& name, PngSamples* out,
                            const RaySliceLimits& limits) {
    if (size < 8 || png_sig_cmp(data, 0, 8) != 0) return Status::error(name + ": not a PNG file (bad signature)");
    // IHDR is always the first chunk (PNG spec 5.6); refuse oversized images from its two fields
    // before libpng allocates anything for them.
    if (size >= 24 && std::memcmp(data + 12, "IHDR", 4) == 0) {
        auto be32 = [&](size_t at) {
            return (uint32_t(data[at]) << 24) | (uint32_t(data[at + 1]) << 16) | (uint32_t(data[at + 2]) << 8) |
                   data[at + 3];
        };
        const uint64_t w = be32(16), h = be32(20);
        if (w * h > limits.max_image_pixels)
            return Status::error(name + ": field 'IHDR': " + std::to_string(w) + "x" + std::to_string(h) +
                                 " pixels exceed limit " + std::to_string(limits.max_image_pixels));
    }
    if (decodeFast(data, size, limits, out)) return Status::success();
    PngErrorState st{};
    png_structp png = png_create_read_struct(PNG_LIBPNG_VER_STRING, &st, pngError, pngWarning);
    if (!png) return Status::error(name + ": cannot create a libpng reader");
    png_infop info = png_create_info_struct(png);
    if (!info) {
        png_destroy_read_struct(&png, nullptr, nullptr);
        return Status::error(name + ": cannot create a libpng reader");
    }
    MemorySource src{data, size, 0};
    // libpng's per-side limit; the product is capped below, before any pixel buffer exists.
    const uint32_t max_side = uint32_t(std::min<uint64_t>(limits.max_image_pixels, 0x7FFFFFFFu));
    PngReadInfo hdr{};
    if (!pngReadHeader(png, info, &src, max_side, &hdr)) {
        png_destroy_read_struct(&png, &info, nullptr);
        return Status::error(name + ": invalid PNG: " + st.message);
    }
    const uint64_t pixels = uint64_t(hdr.width) * hdr.height;
    const size_t expect_row = size_t(hdr.width) * 4 * size_t(hdr.bit_depth / 8);
    if (pixels > limits.max_image_pixels) {
        png_destroy_read_struct(&png, &info, nullptr);
        return Status::error(name + ": field 'IHDR': " + std::to_string(hdr.width) + "x" + std::to_string(hdr.height) +
                             " pixels exceed limit " + std::to_string(limits.max_image_pixels));
    }
    if ((hdr.bit_depth != 8 && hdr.bit_depth != 16) || hdr.row_bytes != expect_row) {
        png_destroy_read_struct(&png, &info, nullptr);
        return Status::error(name + ": unsupported PNG layout (bit depth " + std::to_string(hdr.bit_depth) + ")");
    }
    // Deflate expands at most 1032:1: a file too small to hold the filtered rows is refused before
    // the pixel buffer is allocated, so the allocation follows the bytes given, not the header.
    if (const uint64_t filtered = uint64_t(hdr.height) * (1 + uint64_t(expect_row)); filtered / 1032 > size) {
        png_destroy_read_struct(&png, &info, nullptr);
        return Status::error(name + ": field 'IDAT': " + std::to_string(size) + " bytes cannot hold " +
                             std::to_string(hdr.width) + "x" + std::to_string(hdr.height) +
                             " pixels (deflate expands at most 1032:1; file truncated?)");
    }
    // libpng writes the rows straight into the caller's (reused) buffer: no copy, no conversion.
    uint8_t* base = nullptr;
    if (hdr.bit_depth == 8) {
        out->rgba8.resize(size_t(pixels) * 4);
        base = out->rgba8.data();
    } else {
        out->rgba16.resize(size_t(pixels) * 4);
        base = reinterpret_cast<uint8_t*>(out->rgba16.data());
    }
    std::vector<png_bytep> rows(hdr.height);
    for (uint32_t y = 0; y < hdr.height; ++y) rows[y] = base + size_t(y) * hdr.row_bytes;
    const bool ok = pngReadRows(png, info, rows.data());
    png_destroy_read_struct(&png, &info, nullptr);
    if (!ok) {
        out->width = out->height = 0;
        return Status::error(name + ": invalid PNG: " + st.message);
    }
    out->width = hdr.width;
    out->height = hdr.height;
    out->bits = hdr.bit_depth;
    return Status::success();
}

Status readPngRGBAMemory(const uint8_t* data, size_t size, const std::string& name, ImageRGBA* out,
                         const RaySliceLimits& limits) {
    PngSamples samples;
    if (Status s = readPngSamplesMemory(data, size, name, &samples, limits); !s.ok()) return s;
    ImageRGBA img;
    img.width = samples.width;
    img.height = samples.height;
    const size_t pixels = size_t(samples.width) * samples.height;
    img.rgba.resize(pixels * 4);
    for (size_t i = 0; i < pixels; ++i) samples.premultiplied(i, &img.rgba[i * 4]);
    *out = std::move(img);
    return Status::success();
}

namespace {

// A PNG larger than 16 bytes per pixel of the largest allowed image plus 64 MiB of chunks is not
// one this project wrote or needs; refuse it before reading it into memory.
Status readPngFile(const std::string& path, const RaySliceLimits& limits, std::vector<uint8_t>* bytes) {
    const uint64_t cap = uint64_t(limits.max_image_pixels) * 16 + (64ull << 20);
    return readFileCapped(path, cap, bytes);
}

}  // namespace

Status readPngRGBA(const std::string& path, ImageRGBA* out, const RaySliceLimits& limits) {
    std::vector<uint8_t> bytes;
    if (Status s = readPngFile(path, limits, &bytes); !s.ok()) return s;
    return readPngRGBAMemory(bytes.data(), bytes.size(), path, out, limits);
}

Status readPngSamples(const std::string& path, PngSamples* out, const RaySliceLimits& limits) {
    thread_local std::vector<uint8_t> bytes;  // reused across calls: the keyviews stage reads thousands
    if (Status s = readPngFile(path, limits, &bytes); !s.ok()) return s;
    Status s = readPngSamplesMemory(bytes.data(), bytes.size(), path, out, limits);
    // Do not keep an unusually large file's buffer alive for the thread's lifetime.
    if (bytes.capacity() > (16u << 20)) std::vector<uint8_t>().swap(bytes);
    return s;
}

}  // namespace ibvr::formats
