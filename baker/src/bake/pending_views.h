// baker/src/bake/pending_views.h: a rendered view (its slices, front slices, those at the stored
// size and renders around it) and the buffer where rendered views wait, as 8-bit bytes, for a proxy another process
// builds. Internal to the baker (bake.cpp).
#pragma once

#include <ibvr/baker/pack.h>
#include <ibvr/baker/scratch.h>
#include <ibvr/formats/rayslices.h>
#include <ibvr/formats/status.h>

#include <cstdint>
#include <cstring>
#include <utility>
#include <vector>

namespace ibvr::baker::detail {

using formats::ImageRGBA;
using formats::Status;

// One view's slices as the key view is composed from them (after quantizeLikePng8).
struct RenderedView {
    size_t view = 0;
    std::vector<double> depths;
    std::vector<ImageRGBA> slices, fronts;
    std::vector<ImageRGBA> around;  // with fit_around: the renders from fitAroundCameras, as quantised
    // With fit_centres: the slices and front slices at the stored size (at the same depths).
    std::vector<ImageRGBA> centre_slices, centre_fronts;
};

// Rendered views waiting for the proxy (a process that shares another's proxy renders its views'
// slices meanwhile), as the 8-bit straight-alpha bytes their PNGs would hold (bytesOfQuantized), and
// of each image only the rectangle around its pixels with a non-zero alpha byte (about a third of
// the bonsai's slices): raySliceImageRect gives back exactly the floats (quantizeLikePng8's
// arithmetic; a zero alpha byte decodes to zeros), so the key views composed later are the same.
// The bytes go to one buffer of at most `capacity` bytes, reserved at the first view
// (ScratchBuffer: 2 MiB pages where the system allows them, a file past --scratch-memory). Memory
// touched for the first time is slow on a virtual machine (about 2 ms per MB on the one
// docs/benchmarks.md describes), so what is not stored matters as much as the space.
class PendingViews {
public:
    explicit PendingViews(uint64_t capacity) : m_capacity(capacity) {}

    // False when the view does not fit (or no buffer could be had): the caller waits for the proxy.
    bool add(const RenderedView& r) {
        if (m_buffer.size() == 0 && !m_failed)
            m_failed = !ScratchBuffer::create(m_capacity, "views waiting for the proxy", &m_buffer).ok();
        if (m_failed) return false;
        Entry e{
            r.view, r.depths, {r.slices.size(), r.fronts.size(), r.centre_slices.size(), r.centre_fronts.size()}, {}};
        uint64_t at = m_used;
        for (const auto* set : {&r.slices, &r.fronts, &r.centre_slices, &r.centre_fronts, &r.around})
            for (const ImageRGBA& img : *set) {
                m_bytes.resize(img.rgba.size());
                bytesOfQuantized(img, m_bytes.data());
                Rect rect{img.width, img.height, 0, 0, 0, 0, at};
                cropToAlpha(m_bytes.data(), &rect);
                const uint64_t row = uint64_t(rect.w) * 4;
                if (at + row * rect.h > m_buffer.size()) return false;  // m_used unchanged: nothing kept
                for (uint32_t y = 0; y < rect.h; ++y)
                    std::memcpy(m_buffer.data() + at + y * row,
                                m_bytes.data() + ((size_t(rect.y0) + y) * img.width + rect.x0) * 4, size_t(row));
                at += row * rect.h;
                e.images.push_back(rect);
            }
        m_used = at;
        m_entries.push_back(std::move(e));
        return true;
    }
    size_t size() const { return m_entries.size(); }

    // Each waiting view as the float images it was, in the order added; then the buffer is released.
    template <typename F>
    Status drain(F&& compose) {
        RenderedView r;
        for (const Entry& e : m_entries) {
            r.view = e.view;
            r.depths = e.depths;
            std::vector<ImageRGBA>* sets[] = {&r.slices, &r.fronts, &r.centre_slices, &r.centre_fronts, &r.around};
            size_t counted = 0;
            for (size_t k = 0; k < 4; ++k) sets[k]->resize(e.counts[k]), counted += e.counts[k];
            r.around.resize(e.images.size() - counted);
            size_t set = 0, first = 0;  // the set image i belongs to, and that set's first image
            for (size_t i = 0; i < e.images.size(); ++i) {
                while (set < 4 && i - first >= e.counts[set]) first += e.counts[set++];
                const Rect& q = e.images[i];
                raySliceImageRect(m_buffer.data() + q.offset, q.x0, q.y0, q.w, q.h, q.width, q.height,
                                  &(*sets[set])[i - first]);
            }
            if (Status s = compose(r); !s.ok()) return s;
        }
        m_entries.clear();
        m_buffer = ScratchBuffer();
        m_used = 0;
        return Status::success();
    }

private:
    struct Rect {
        uint32_t width, height;  // the image's
        uint32_t x0, y0, w, h;   // the stored rectangle (w = h = 0: nothing but zeros)
        uint64_t offset;         // of its bytes in the buffer
    };
    struct Entry {
        size_t view;
        std::vector<double> depths;
        size_t counts[4];          // slices, fronts, centre slices, centre fronts
        std::vector<Rect> images;  // those, then the renders around the view
    };
    // raySliceBytes for an image that quantizeLikePng8 made (every one here): its values are
    // q_c/255 * q_a/255 and q_a/255 in float, so q_a = round(255 a) and q_c = round(255 c / a) are
    // within 1e-4 of integers, and float arithmetic without raySliceBytes' divisions and double
    // rounding recovers them exactly (pixels with a = 0 decode to zeros whatever their colour).
    static void bytesOfQuantized(const ImageRGBA& img, uint8_t* out) {
        const size_t n = img.rgba.size() / 4;
        const float* p = img.rgba.data();
        for (size_t i = 0; i < n; ++i) {
            const float a = p[i * 4 + 3];
            const float to = a > 0.0f ? 255.0f / a : 0.0f;
            for (int c = 0; c < 3; ++c) out[i * 4 + size_t(c)] = uint8_t(p[i * 4 + size_t(c)] * to + 0.5f);
            out[i * 4 + 3] = uint8_t(a * 255.0f + 0.5f);
        }
    }
    // The smallest rectangle holding every pixel whose alpha byte is not 0.
    static void cropToAlpha(const uint8_t* rgba8, Rect* r) {
        uint32_t x0 = r->width, x1 = 0, y0 = r->height, y1 = 0;
        for (uint32_t y = 0; y < r->height; ++y) {
            const uint8_t* row = rgba8 + size_t(y) * r->width * 4;
            uint32_t first = r->width, last = 0;
            for (uint32_t x = 0; x < r->width; ++x)
                if (row[size_t(x) * 4 + 3] != 0) {
                    first = std::min(first, x);
                    last = x;
                }
            if (first == r->width) continue;
            x0 = std::min(x0, first), x1 = std::max(x1, last + 1);
            y0 = std::min(y0, y), y1 = y + 1;
        }
        if (x1 <= x0) x0 = y0 = x1 = y1 = 0;
        r->x0 = x0, r->y0 = y0, r->w = x1 - x0, r->h = y1 - y0;
    }
    uint64_t m_capacity;
    ScratchBuffer m_buffer;
    uint64_t m_used = 0;
    bool m_failed = false;
    std::vector<uint8_t> m_bytes;  // one image's bytes before the crop
    std::vector<Entry> m_entries;
};

}  // namespace ibvr::baker::detail
