// formats/src/png_io.cpp: RGBA PNG read/write for ray slices, key views and rendered images.
// In memory: float, PREMULTIPLIED, linear. In the file: straight alpha as PNG defines, 8 or 16 bit,
// values linear (no gamma is applied in either direction; gAMA/sRGB/iCCP chunks are ignored).
//
// libpng reports errors by longjmp. To keep that well-defined in C++, every libpng call runs inside
// a small function whose frame holds only trivially destructible objects; buffers are allocated
// outside those frames (after the header has been read and its dimensions capped) and passed in as
// raw pointers.
#include <ibvr/formats/file_io.h>
#include <ibvr/formats/rayslices.h>

#include <png.h>

#include <algorithm>
#include <cmath>
#include <csetjmp>
#include <cstdlib>
#include <cstring>
#include <limits>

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
    int bit_depth;       // after transforms: 8 or 16
    size_t row_bytes;    // after transforms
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

// ---- Writing ------------------------------------------------------------------------------------

struct MemorySink {
    uint8_t* data;
    size_t size;
    size_t capacity;
};

void writeToMemory(png_structp png, png_bytep in, size_t n) {
    auto* sink = static_cast<MemorySink*>(png_get_io_ptr(png));
    if (n > sink->capacity - sink->size) {
        size_t want = std::max(sink->capacity * 2, sink->size + n);
        void* grown = std::realloc(sink->data, want);
        if (!grown) png_error(png, "out of memory");
        sink->data = static_cast<uint8_t*>(grown);
        sink->capacity = want;
    }
    std::memcpy(sink->data + sink->size, in, n);
    sink->size += n;
}

void flushMemory(png_structp) {}

bool pngWriteAll(png_structp png, png_infop info, MemorySink* sink, uint32_t w, uint32_t h, int bits, int color,
                 png_bytepp rows) {
    if (setjmp(png_jmpbuf(png))) return false;
    png_set_write_fn(png, sink, writeToMemory, flushMemory);
    png_set_IHDR(png, info, w, h, bits, color, PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT,
                 PNG_FILTER_TYPE_DEFAULT);
    png_write_info(png, info);
    png_write_image(png, rows);
    png_write_end(png, info);
    return true;
}

// Rounds (never truncates) v in [0, 1] to an integer in [0, max]; NaN and negatives become 0.
inline uint32_t quantize(float v, uint32_t max) {
    if (!(v > 0.0f)) return 0;
    if (v >= 1.0f) return max;
    return uint32_t(std::floor(double(v) * max + 0.5));
}

Status encodeRows(const std::string& name, const std::vector<uint8_t>& pixels, uint32_t w, uint32_t h, int bits,
                  int color, std::vector<uint8_t>* out) {
    const size_t row_bytes = pixels.size() / (h ? h : 1);
    std::vector<png_bytep> rows(h);
    for (uint32_t y = 0; y < h; ++y) rows[y] = const_cast<png_bytep>(pixels.data() + size_t(y) * row_bytes);
    PngErrorState st{};
    png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, &st, pngError, pngWarning);
    if (!png) return Status::error(name + ": cannot create a libpng writer");
    png_infop info = png_create_info_struct(png);
    if (!info) {
        png_destroy_write_struct(&png, nullptr);
        return Status::error(name + ": cannot create a libpng writer");
    }
    MemorySink sink{nullptr, 0, 0};
    const bool ok = pngWriteAll(png, info, &sink, w, h, bits, color, rows.data());
    png_destroy_write_struct(&png, &info);
    if (!ok) {
        std::free(sink.data);
        return Status::error(name + ": PNG encoding failed: " + st.message);
    }
    out->assign(sink.data, sink.data + sink.size);
    std::free(sink.data);
    return Status::success();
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

} // namespace

Status encodePngRGBA(const ImageRGBA& image, int bits, std::vector<uint8_t>* out) {
    if (bits != 8 && bits != 16) return Status::error("PNG: bit depth " + std::to_string(bits) + " is not 8 or 16");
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
    return encodeRows("PNG", pixels, image.width, image.height, bits, PNG_COLOR_TYPE_RGB_ALPHA, out);
}

Status writePngRGBA(const std::string& path, const ImageRGBA& image, int bits) {
    std::vector<uint8_t> bytes;
    if (Status s = encodePngRGBA(image, bits, &bytes); !s.ok()) return Status::error(path + ": " + s.message);
    return writeFileAtomic(path, bytes.data(), bytes.size());
}

Status writePngOver(const std::string& path, const ImageRGBA& image, const float background[3]) {
    if (Status s = checkImage(path, image); !s.ok()) return s;
    const size_t n = size_t(image.width) * image.height;
    std::vector<uint8_t> pixels(n * 3);
    for (size_t i = 0; i < n; ++i) {
        const float* p = &image.rgba[i * 4];
        const float a = std::isfinite(p[3]) ? std::clamp(p[3], 0.0f, 1.0f) : 0.0f;
        for (int c = 0; c < 3; ++c) pixels[i * 3 + size_t(c)] = uint8_t(quantize(p[c] + (1.0f - a) * background[c], 255));
    }
    std::vector<uint8_t> bytes;
    if (Status s = encodeRows(path, pixels, image.width, image.height, 8, PNG_COLOR_TYPE_RGB, &bytes); !s.ok())
        return s;
    return writeFileAtomic(path, bytes.data(), bytes.size());
}

Status readPngRGBAMemory(const uint8_t* data, size_t size, const std::string& name, ImageRGBA* out,
                         const RaySliceLimits& limits) {
    if (size < 8 || png_sig_cmp(data, 0, 8) != 0) return Status::error(name + ": not a PNG file (bad signature)");
    // IHDR is always the first chunk (PNG spec 5.6); refuse oversized images from its two fields
    // before libpng allocates anything for them.
    if (size >= 24 && std::memcmp(data + 12, "IHDR", 4) == 0) {
        auto be32 = [&](size_t at) {
            return (uint32_t(data[at]) << 24) | (uint32_t(data[at + 1]) << 16) | (uint32_t(data[at + 2]) << 8) | data[at + 3];
        };
        const uint64_t w = be32(16), h = be32(20);
        if (w * h > limits.max_image_pixels)
            return Status::error(name + ": field 'IHDR': " + std::to_string(w) + "x" + std::to_string(h) +
                                 " pixels exceed limit " + std::to_string(limits.max_image_pixels));
    }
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
    std::vector<uint8_t> buffer(size_t(pixels) * 4 * size_t(hdr.bit_depth / 8));
    std::vector<png_bytep> rows(hdr.height);
    for (uint32_t y = 0; y < hdr.height; ++y) rows[y] = buffer.data() + size_t(y) * hdr.row_bytes;
    const bool ok = pngReadRows(png, info, rows.data());
    png_destroy_read_struct(&png, &info, nullptr);
    if (!ok) return Status::error(name + ": invalid PNG: " + st.message);

    ImageRGBA img;
    img.width = hdr.width;
    img.height = hdr.height;
    img.rgba.resize(size_t(pixels) * 4);
    const float inv = hdr.bit_depth == 8 ? 1.0f / 255.0f : 1.0f / 65535.0f;
    for (size_t i = 0; i < size_t(pixels); ++i) {
        float v[4];
        for (int c = 0; c < 4; ++c) {
            const size_t k = i * 4 + size_t(c);
            const uint32_t q = hdr.bit_depth == 8 ? buffer[k] : (uint32_t(buffer[2 * k]) << 8) | buffer[2 * k + 1];
            v[c] = float(q) * inv;
        }
        for (int c = 0; c < 3; ++c) img.rgba[i * 4 + size_t(c)] = v[c] * v[3];
        img.rgba[i * 4 + 3] = v[3];
    }
    *out = std::move(img);
    return Status::success();
}

Status readPngRGBA(const std::string& path, ImageRGBA* out, const RaySliceLimits& limits) {
    // A PNG larger than 16 bytes per pixel of the largest allowed image plus 64 MiB of chunks is not
    // one this project wrote or needs; refuse it before reading it into memory.
    const uint64_t cap = uint64_t(limits.max_image_pixels) * 16 + (64ull << 20);
    std::vector<uint8_t> bytes;
    if (Status s = readFileCapped(path, cap, &bytes); !s.ok()) return s;
    return readPngRGBAMemory(bytes.data(), bytes.size(), path, out, limits);
}

} // namespace ibvr::formats
