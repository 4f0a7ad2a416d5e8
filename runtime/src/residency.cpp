// runtime/src/residency.cpp: see residency.h.
#include "residency.h"

#include "camera_math.h"
#include "depth_fill.h"

#include <algorithm>
#include <cmath>
#include <cstring>

namespace ibvr::runtime {
namespace {

// IEEE half of a finite x in [2^-14, 1] (normal halves), rounded to nearest even. The depth codes
// are converted here rather than by the driver so every GL gives the same bits.
uint16_t halfOf(float x) {
    uint32_t bits;
    std::memcpy(&bits, &x, sizeof(bits));
    const uint32_t exponent = ((bits >> 23) & 0xffu) - 127u + 15u, mantissa = bits & 0x7fffffu;
    uint32_t h = (exponent << 10) | (mantissa >> 13);
    const uint32_t rest = mantissa & 0x1fffu;
    if (rest > 0x1000u || (rest == 0x1000u && (h & 1u))) ++h;  // a carry into the exponent is right
    return uint16_t(h);
}

}  // namespace

Residency::Residency(const Host& host, const GlApi& gl)
    : m_host(host),
      m_gl(gl),
      m_slots(&host),
      m_excluded(HostAllocator<uint8_t>(&host)),
      m_view_slot(HostAllocator<int32_t>(&host)),
      m_staging(HostAllocator<uint8_t>(&host)),
      m_depth_staging(HostAllocator<uint16_t>(&host)),
      m_fill_scratch(HostAllocator<uint32_t>(&host)),
      m_slot_rows(HostAllocator<float>(&host)),
      m_eye_texels(HostAllocator<float>(&host)) {}

std::string Residency::init(const ibvr_asset* asset, uint64_t texture_memory_cap, uint32_t max_uploads,
                            int32_t prefetch) {
    m_asset = asset;
    m_max_uploads = max_uploads;
    m_prefetch = prefetch;
    const uint32_t view_count = uint32_t(asset->reader.cameras().size());
    m_excluded.assign(view_count, 0);
    m_view_slot.assign(view_count, SlotCache::kNone);

    GLint max_layers = 0, max_size = 0;
    m_gl.glGetIntegerv(GL_MAX_ARRAY_TEXTURE_LAYERS, &max_layers);
    m_gl.glGetIntegerv(GL_MAX_TEXTURE_SIZE, &max_size);
    m_slot_w = asset->slotWidth();
    m_slot_h = asset->slotHeight();
    if (view_count > 0 && (m_slot_w > uint32_t(max_size) || m_slot_h > uint32_t(max_size)))
        return asset->label() + ": key views: " + std::to_string(asset->max_view_width) + "x" +
               std::to_string(asset->max_view_height) + " exceeds GL_MAX_TEXTURE_SIZE " + std::to_string(max_size);
    uint64_t slot_count = view_count;
    if (texture_memory_cap > 0 && view_count > 0)
        slot_count = std::clamp<uint64_t>(texture_memory_cap / asset->slotBytes(), 1, view_count);
    slot_count = std::min<uint64_t>(slot_count, uint64_t(std::max(max_layers, 1)));
    slot_count = std::min<uint64_t>(slot_count, 0xffffu);  // slot ids travel as uint16
    if (view_count == 0) slot_count = 0;
    if (slot_count < view_count)
        m_host.log(IBVR_LOG_INFO, asset->label() + ": " + std::to_string(slot_count) + " key-view slots for " +
                                      std::to_string(view_count) + " views: streaming");
    m_slots.reset(uint32_t(slot_count), view_count);
    m_staging.resize(size_t(asset->colorSlotBytes()));
    if (asset->depth_planes) {
        m_depth_staging.resize(size_t(asset->depthSlotBytes() / 2));
        m_fill_scratch.resize(m_depth_staging.size());
        m_slot_rows.assign(size_t(slot_count) * kRowTexels * 4, 0.0f);
        m_eye_texels.assign(size_t((slot_count + kSlotsPerRow - 1) / kSlotsPerRow) * kSlotsPerRow * 4, 0.0f);
    }
    return {};
}

void Residency::createTextures() {
    const GlApi& gl = m_gl;
    const GLsizei layers = GLsizei(this->layers());
    // One slot array (key views, or their depth planes) on texture unit `unit`.
    auto slotArray = [&](GLenum unit, GLuint* tex, GLint filter, GLenum internal, GLenum format, GLenum type) {
        gl.glActiveTexture(unit);
        gl.glGenTextures(1, tex);
        gl.glBindTexture(GL_TEXTURE_2D_ARRAY, *tex);
        setTextureSampling(gl, GL_TEXTURE_2D_ARRAY, filter);
        gl.glTexImage3D(GL_TEXTURE_2D_ARRAY, 0, GLint(internal), GLsizei(std::max(m_slot_w, 1u)),
                        GLsizei(std::max(m_slot_h, 1u)), layers, 0, format, type, nullptr);
    };
    slotArray(GL_TEXTURE0, &m_tex_views, GL_LINEAR, GL_RGBA8, GL_RGBA, GL_UNSIGNED_BYTE);

    gl.glActiveTexture(GL_TEXTURE1);
    gl.glGenTextures(1, &m_tex_rows);
    gl.glBindTexture(GL_TEXTURE_2D, m_tex_rows);
    setTextureSampling(gl, GL_TEXTURE_2D, GL_NEAREST);
    const uint32_t per_row = std::min<uint32_t>(std::max<uint32_t>(uint32_t(layers), 1), kSlotsPerRow);
    m_rows_per_part = std::max((uint32_t(layers) + kSlotsPerRow - 1) / kSlotsPerRow, 1u);
    gl.glTexImage2D(GL_TEXTURE_2D, 0, GL_RGBA32F, GLsizei(per_row * kRowTexels),
                    GLsizei(m_rows_per_part * (m_asset->depth_planes ? 2 : 1)), 0, GL_RGBA, GL_FLOAT, nullptr);

    if (m_asset->depth_planes) {
        // Depth codes: NEAREST (a filtered code would blend a near and a far surface into a
        // depth where neither lies); the zero border and CLAMP_TO_EDGE read "none" outside.
        slotArray(GL_TEXTURE2, &m_tex_depths, GL_NEAREST, GL_R16F, GL_RED, GL_HALF_FLOAT);
    }
}

void Residency::release() {
    if (m_tex_views) m_gl.glDeleteTextures(1, &m_tex_views);
    if (m_tex_rows) m_gl.glDeleteTextures(1, &m_tex_rows);
    if (m_tex_depths) m_gl.glDeleteTextures(1, &m_tex_depths);
    m_tex_views = m_tex_rows = m_tex_depths = 0;
}

// Decodes key view `view` into slot `slot`. False (and logs) when the view is bad.
bool Residency::upload(uint32_t view, int32_t slot) {
    const GlApi& gl = m_gl;
    formats::KeyViewImage img(&m_asset->allocator);
    formats::Status st = m_asset->decodeKeyView(view, &img);
    const formats::Camera& cam = m_asset->reader.cameras()[view];
    if (st.ok() && (img.width != cam.width || img.height != cam.height || img.crop_x > img.width ||
                    img.crop_w > img.width - img.crop_x || img.crop_y > img.height ||
                    img.crop_h > img.height - img.crop_y || img.rgba.size() != size_t(img.crop_w) * img.crop_h * 4))
        st = formats::Status::error(m_asset->label() + ": key view " + std::to_string(view) +
                                    ": image size or crop does not match its camera");
    if (!st.ok()) {
        m_host.log(IBVR_LOG_WARNING, st.message + " (key view left out)");
        return false;
    }
    // The slot holds the whole view at texel offset (1, 1) with a transparent border, so that
    // bilinear filtering at the crop's and the image's edges blends with transparency, exactly
    // as the uncropped key view would, and CLAMP_TO_EDGE makes everything outside transparent.
    std::fill(m_staging.begin(), m_staging.end(), uint8_t(0));
    const size_t row_bytes = size_t(img.crop_w) * 4;
    for (uint32_t y = 0; y < img.crop_h; ++y)
        std::memcpy(&m_staging[((size_t(y) + 1 + img.crop_y) * m_slot_w + 1 + img.crop_x) * 4],
                    &img.rgba[size_t(y) * row_bytes], row_bytes);
    gl.glActiveTexture(GL_TEXTURE0);
    gl.glBindTexture(GL_TEXTURE_2D_ARRAY, m_tex_views);
    gl.glTexSubImage3D(GL_TEXTURE_2D_ARRAY, 0, 0, 0, slot, GLsizei(m_slot_w), GLsizei(m_slot_h), 1, GL_RGBA,
                       GL_UNSIGNED_BYTE, m_staging.data());
    float rows[kRowTexels * 4] = {};
    keyTextureRows(cam, 0, 0, m_slot_w, m_slot_h, rows);
    if (!img.depth.empty() && img.depth.size() == size_t(img.crop_w) * img.crop_h) {
        if (m_tex_depths)
            uploadDepth(img, cam, slot, &rows[12]);
        else if (!m_logged_stray_depth) {
            m_logged_stray_depth = true;
            m_host.log(IBVR_LOG_INFO, m_asset->label() + ": key view " + std::to_string(view) +
                                          " has a depth plane but the asset's first key view has none: "
                                          "such views are drawn without depth correction");
        }
    }
    gl.glActiveTexture(GL_TEXTURE1);
    gl.glBindTexture(GL_TEXTURE_2D, m_tex_rows);
    gl.glTexSubImage2D(GL_TEXTURE_2D, 0, GLint((uint32_t(slot) % kSlotsPerRow) * kRowTexels),
                       GLint(uint32_t(slot) / kSlotsPerRow), GLsizei(kRowTexels), 1, GL_RGBA, GL_FLOAT, rows);
    if (!m_slot_rows.empty()) std::memcpy(&m_slot_rows[size_t(slot) * kRowTexels * 4], rows, sizeof(rows));
    return true;
}

// Uploads the depth plane of `img` into depth slot `slot` at the colour slot's texel layout, as
// codes (depth - lo) / scale in (0, 1] (R16F: half the memory of R32F, 2^-11 of the view's
// depth range), and writes the code row ((N, -N.eye) - (0, 0, 0, lo)) / scale to `code_row`.
// Texels without depth (transparent, outside the crop, the border) take the code of the content
// nearest to them (fillEmptyDepthCodes). Leaves the code row zero (no correction) when the plane
// holds no depth. lo lies a little below the nearest depth so that every depth gets a code well
// above 0 and a normal half.
void Residency::uploadDepth(const formats::KeyViewImage& img, const formats::Camera& cam, int32_t slot,
                            float code_row[4]) {
    const GlApi& gl = m_gl;
    float near_z = 0, far_z = 0;
    if (!formats::keyViewDepthRange(img.depth.data(), img.depth.size(), &near_z, &far_z)) return;
    const double span = std::max(double(far_z) - near_z, 1e-3 * double(far_z));
    const double lo = double(near_z) - span / 1024, scale = double(far_z) - lo;
    std::fill(m_depth_staging.begin(), m_depth_staging.end(), uint16_t(0));
    for (uint32_t y = 0; y < img.crop_h; ++y)
        for (uint32_t x = 0; x < img.crop_w; ++x) {
            const float z = img.depth[size_t(y) * img.crop_w + x];
            if (!(z > 0 && std::isfinite(z))) continue;
            const double code = std::clamp((double(z) - lo) / scale, 1.0 / 2048, 1.0);
            m_depth_staging[(size_t(y) + 1 + img.crop_y) * m_slot_w + 1 + img.crop_x + x] = halfOf(float(code));
        }
    fillEmptyDepthCodes(m_depth_staging.data(), m_slot_w, m_slot_h, m_fill_scratch.data());
    gl.glActiveTexture(GL_TEXTURE2);
    gl.glBindTexture(GL_TEXTURE_2D_ARRAY, m_tex_depths);
    gl.glPixelStorei(GL_UNPACK_ALIGNMENT, 2);
    gl.glTexSubImage3D(GL_TEXTURE_2D_ARRAY, 0, 0, 0, slot, GLsizei(m_slot_w), GLsizei(m_slot_h), 1, GL_RED,
                       GL_HALF_FLOAT, m_depth_staging.data());
    gl.glPixelStorei(GL_UNPACK_ALIGNMENT, 4);
    float depth_row[4];
    if (!keyDepthRow(cam, depth_row)) return;  // cameras are validated at open
    for (int i = 0; i < 4; ++i) code_row[i] = float((double(depth_row[i]) - (i == 3 ? lo : 0.0)) / scale);
}

void Residency::uploadEyeTexels(const Eye& eye) {
    double e[4];
    eyeHomogeneous(eye, e);
    std::fill(m_eye_texels.begin(), m_eye_texels.end(), 0.0f);
    for (uint32_t slot = 0; slot < m_slots.slotCount(); ++slot) {
        if (m_slots.viewOf(slot) == SlotCache::kNone) continue;
        const float* r = &m_slot_rows[size_t(slot) * kRowTexels * 4];
        for (uint32_t k = 0; k < kRowTexels; ++k)
            m_eye_texels[size_t(slot) * 4 + k] = float(double(r[k * 4]) * e[0] + double(r[k * 4 + 1]) * e[1] +
                                                       double(r[k * 4 + 2]) * e[2] + double(r[k * 4 + 3]) * e[3]);
    }
    const uint32_t per_row = std::min<uint32_t>(std::max<uint32_t>(m_slots.slotCount(), 1), kSlotsPerRow);
    m_gl.glActiveTexture(GL_TEXTURE1);
    m_gl.glBindTexture(GL_TEXTURE_2D, m_tex_rows);
    m_gl.glTexSubImage2D(GL_TEXTURE_2D, 0, 0, GLint(m_rows_per_part), GLsizei(per_row), GLsizei(m_rows_per_part),
                         GL_RGBA, GL_FLOAT, m_eye_texels.data());
}

// Loads `view` into a free or least recently used slot. Returns the slot, or kNone when every
// slot is in use this frame or the view failed (then it is excluded from now on).
int32_t Residency::load(uint32_t view, uint64_t frame, ibvr_frame_stats* stats, bool* failed) {
    int32_t evicted;
    const int32_t s = m_slots.acquire(view, frame, &evicted);
    if (s == SlotCache::kNone) return s;
    ++stats->uploads;
    if (!upload(view, s)) {
        m_slots.release(view);
        m_excluded[view] = 1;
        ++stats->failed_views;
        *failed = true;
        return SlotCache::kNone;
    }
    return s;
}

// The slot of the resident view whose direction from the proxy's centre is nearest to `view`'s.
int32_t Residency::nearestResidentSlot(uint32_t view, const ViewSelector& selector) const {
    int32_t best = SlotCache::kNone;
    float best_angle = 0;
    for (uint32_t s = 0; s < m_slots.slotCount(); ++s) {
        const int32_t v = m_slots.viewOf(s);
        if (v == SlotCache::kNone || m_excluded[size_t(v)]) continue;
        const float a = selector.centreAngle(view, uint32_t(v));
        if (best == SlotCache::kNone || a < best_angle) {
            best = int32_t(s);
            best_angle = a;
        }
    }
    return best;
}

bool Residency::makeResident(const HostVector<uint32_t>& needed, uint64_t frame, const ViewSelector& selector,
                             ibvr_frame_stats* stats) {
    // Touch what is resident first so that loading never evicts a view this frame uses.
    for (uint32_t view : needed) {
        m_view_slot[view] = m_slots.slotOf(view);
        if (m_view_slot[view] != SlotCache::kNone) m_slots.touch(view, frame);
    }
    bool failed = false;
    for (uint32_t view : needed) {
        if (m_view_slot[view] != SlotCache::kNone) continue;
        const bool over_budget = m_max_uploads > 0 && stats->uploads >= m_max_uploads;
        if (over_budget && nearestResidentSlot(view, selector) != SlotCache::kNone) continue;  // fallback below
        m_view_slot[view] = load(view, frame, stats, &failed);
        if (m_view_slot[view] == SlotCache::kNone && !failed && !m_logged_slot_shortage) {
            m_logged_slot_shortage = true;
            m_host.log(IBVR_LOG_WARNING, m_asset->label() + ": a frame needs more key views than the " +
                                             std::to_string(m_slots.slotCount()) +
                                             " slots the texture cap allows; the rest use the nearest resident views");
        }
    }
    if (failed) return true;
    stats->views_wanted = uint32_t(needed.size());
    stats->views_missing = 0;
    for (uint32_t view : needed) {
        if (m_view_slot[view] != SlotCache::kNone) continue;
        ++stats->views_missing;  // substituted below, or left out when nothing is resident
        m_view_slot[view] = nearestResidentSlot(view, selector);
        if (m_view_slot[view] != SlotCache::kNone) {
            ++stats->fallbacks;
            m_slots.touch(uint32_t(m_slots.viewOf(uint32_t(m_view_slot[view]))), frame);
        }
    }
    return false;
}

void Residency::prefetch(uint64_t frame, const ViewSelector& selector, ibvr_frame_stats* stats) {
    if (m_prefetch <= 0) return;
    int32_t done = 0;
    bool failed = false;
    for (uint32_t view : selector.frameOrder()) {
        if (done >= m_prefetch || !m_slots.hasFreeOrEvictable(frame)) break;
        if (m_excluded[view] || m_slots.slotOf(view) != SlotCache::kNone) continue;
        if (load(view, frame, stats, &failed) != SlotCache::kNone) {
            ++done;
            ++stats->prefetched;
        }
    }
}

}  // namespace ibvr::runtime
