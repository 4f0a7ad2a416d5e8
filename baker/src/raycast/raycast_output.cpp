// baker/src/raycast/raycast_output.cpp: float reference images as .npy (numpy's format, which the
// comparison scripts read), so truth renders can be scored without 8-bit rounding.
#include <ibvr/baker/raycast.h>
#include <ibvr/formats/file_write.h>

#include <cstring>
#include <string>
#include <vector>

namespace ibvr::baker {

Status writeNpy(const std::string& path, const formats::ImageRGBA& image, const float* background) {
    const size_t pixels = size_t(image.width) * image.height;
    if (image.rgba.size() != pixels * 4) return Status::error(path + ": image: pixel buffer has the wrong size");
    const int channels = background ? 3 : 4;
    // NPY 1.0: magic, version, little-endian uint16 header length, then a Python dict literal
    // padded with spaces to a 64-byte boundary and ended by '\n'.
    std::string header = "{'descr': '<f4', 'fortran_order': False, 'shape': (" + std::to_string(image.height) + ", " +
                         std::to_string(image.width) + ", " + std::to_string(channels) + "), }";
    const size_t preamble = 10;
    while ((preamble + header.size() + 1) % 64 != 0) header += ' ';
    header += '\n';
    std::vector<uint8_t> bytes(preamble + header.size() + pixels * size_t(channels) * 4);
    const uint8_t magic[8] = {0x93, 'N', 'U', 'M', 'P', 'Y', 1, 0};
    std::memcpy(bytes.data(), magic, 8);
    bytes[8] = uint8_t(header.size() & 0xff);
    bytes[9] = uint8_t(header.size() >> 8);
    std::memcpy(bytes.data() + preamble, header.data(), header.size());
    uint8_t* dst = bytes.data() + preamble + header.size();
    for (size_t i = 0; i < pixels; ++i) {
        const float* px = &image.rgba[i * 4];
        for (int c = 0; c < channels; ++c) {
            const float v = background ? px[c] + (1.0f - px[3]) * background[c] : px[c];
            uint32_t u;
            std::memcpy(&u, &v, 4);
            for (int b = 0; b < 4; ++b) *dst++ = uint8_t(u >> (8 * b));  // little-endian on any host
        }
    }
    return formats::writeFileAtomic(path, bytes.data(), bytes.size());
}

}  // namespace ibvr::baker
