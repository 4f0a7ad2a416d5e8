// runtime/src/residency.cpp: see residency.h.
#include "residency.h"

#include "camera_math.h"

#include <algorithm>
#include <cmath>
#include <cstring>

namespace ibvr::runtime {

Residency::Residency(const Host& host, const GlApi& gl)
    : m_host(host),
      m_gl(gl),
      m_slots(&host),
      m_crop_w(HostAllocator<uint16_t>(&host)),
      m_crop_h(HostAllocator<uint16_t>(&host)),
      m_excluded(HostAllocator<uint8_t>(&host)),
      m_view_slot(HostAllocator<int32_t>(&host)),
      m_pending(HostAllocator<uint8_t>(&host)),
      m_staging(HostAllocator<uint8_t>(&host)),
      m_depth_staging(HostAllocator<uint8_t>(&host)),
      m_fill_scratch(HostAllocator<uint32_t>(&host)),
      m_slot_rows(HostAllocator<float>(&host)),
      m_eye_texels(HostAllocator<float>(&host)),
      m_batch(HostAllocator<uint32_t>(&host)),
      m_ahead(host) {}

std::string Residency::init(const ibvr_asset* asset, uint64_t texture_memory_cap, uint32_t max_uploads,
                            int32_t prefetch, bool allocate_all, bool threads) {
    m_asset = asset;
    m_img.emplace(&asset->allocator);
    m_max_uploads = max_uploads;
    m_prefetch = prefetch;
    const uint32_t view_count = uint32_t(asset->reader.cameras().size());
    m_excluded.assign(view_count, 0);
    m_view_slot.assign(view_count, SlotCache::kNone);
    m_pending.assign(view_count, 0);
    m_batch.reserve(view_count);

    GLint max_layers = 0, max_size = 0;
    m_gl.glGetIntegerv(GL_MAX_ARRAY_TEXTURE_LAYERS, &max_layers);
    m_gl.glGetIntegerv(GL_MAX_TEXTURE_SIZE, &max_size);
    m_full_w = asset->slotWidth();
    m_full_h = asset->slotHeight();
    if (view_count > 0 && (m_full_w > uint32_t(max_size) || m_full_h > uint32_t(max_size)))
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
    m_max_slots = uint32_t(slot_count);
    m_slots.reset(allocate_all ? m_max_slots : 0u, view_count);
    m_crop_w.assign(view_count, kUnknownCrop);
    m_crop_h.assign(view_count, kUnknownCrop);
    m_slot_w = m_slot_h = 1;  // grown to fit the crops of the views made resident
    if (allocate_all)
        for (uint32_t v = 0; v < view_count; ++v) fitCrop(v, &m_slot_w, &m_slot_h);
    const size_t full_texels = size_t(m_full_w) * m_full_h;
    m_staging.resize(full_texels * 4);
    if (asset->depth_planes) {
        m_depth_staging.resize(full_texels);
        m_fill_scratch.resize(m_depth_staging.size());
        m_slot_rows.assign(size_t(slot_count) * kRowTexels * 4, 0.0f);  // for every slot there may be
        m_eye_texels.assign(size_t((slot_count + kSlotsPerRow - 1) / kSlotsPerRow) * kSlotsPerRow * 4, 0.0f);
    }
    // Without its buffers the helper stays off and every view is prepared on the drawing thread.
    // A host's source is read on the calling thread only (ibvr_asset_source), so no helper for it.
    if (!m_ahead.init(asset, m_full_w, m_full_h, asset->depth_planes, threads && view_count > 0 && !asset->source.read))
        m_ahead.init(asset, m_full_w, m_full_h, asset->depth_planes, false);
    return {};
}

// A slot array of `layers` layers bound on texture unit `unit`: key views (RGBA8, or RGBA8_SNORM
// for signed texels; LINEAR) or, for
// `depth`, their depth codes (R8, the asset's 8-bit codes as stored; NEAREST: a filtered code would
// blend a near and a far surface into a depth where neither lies; the zero border and
// CLAMP_TO_EDGE read "none" outside).
GLuint Residency::newSlotArray(GLenum unit, bool depth, uint32_t layers) const {
    const GlApi& gl = m_gl;
    GLuint tex = 0;
    gl.glActiveTexture(unit);
    gl.glGenTextures(1, &tex);
    gl.glBindTexture(GL_TEXTURE_2D_ARRAY, tex);
    setTextureSampling(gl, GL_TEXTURE_2D_ARRAY, depth ? GL_NEAREST : GL_LINEAR);
    const GLenum format = depth ? GL_R8 : m_signed_texels ? GL_RGBA8_SNORM : GL_RGBA8;
    gl.glTexImage3D(GL_TEXTURE_2D_ARRAY, 0, GLint(format), GLsizei(std::max(m_slot_w, 1u)),
                    GLsizei(std::max(m_slot_h, 1u)), GLsizei(std::max(layers, 1u)), 0, depth ? GL_RED : GL_RGBA,
                    !depth && m_signed_texels ? GL_BYTE : GL_UNSIGNED_BYTE, nullptr);
    return tex;
}

void Residency::createTextures() {
    const GlApi& gl = m_gl;
    m_tex_views = newSlotArray(GL_TEXTURE0, false, layers());
    // The rows texture has a place for every slot there may be, so it never grows (64 bytes a slot).
    gl.glActiveTexture(GL_TEXTURE1);
    gl.glGenTextures(1, &m_tex_rows);
    gl.glBindTexture(GL_TEXTURE_2D, m_tex_rows);
    setTextureSampling(gl, GL_TEXTURE_2D, GL_NEAREST);
    const uint32_t slots = std::max(m_max_slots, 1u);
    const uint32_t per_row = std::min(slots, kSlotsPerRow);
    m_rows_per_part = (slots + kSlotsPerRow - 1) / kSlotsPerRow;
    gl.glTexImage2D(GL_TEXTURE_2D, 0, GL_RGBA32F, GLsizei(per_row * kRowTexels),
                    GLsizei(m_rows_per_part * (m_asset->depth_planes ? 2 : 1)), 0, GL_RGBA, GL_FLOAT, nullptr);
    if (m_asset->depth_planes) m_tex_depths = newSlotArray(GL_TEXTURE2, true, layers());
}

void Residency::release() {
    if (m_tex_views) m_gl.glDeleteTextures(1, &m_tex_views);
    if (m_tex_rows) m_gl.glDeleteTextures(1, &m_tex_rows);
    if (m_tex_depths) m_gl.glDeleteTextures(1, &m_tex_depths);
    if (m_copy_fbo) m_gl.glDeleteFramebuffers(1, &m_copy_fbo);
    m_tex_views = m_tex_rows = m_tex_depths = m_copy_fbo = 0;
}

// Copies layers [0, count) of slot array `from` into `to` (bound on `unit`) through a read
// framebuffer. False, copying nothing, when the GL cannot read that format back (RGBA8 and R8 are
// colour-renderable in every OpenGL ES 3.0; RGBA8_SNORM is not, so signed slots are decoded again).
bool Residency::copyLayers(GLuint from, GLuint to, uint32_t count, GLenum unit) {
    const GlApi& gl = m_gl;
    if (!m_copy_fbo) gl.glGenFramebuffers(1, &m_copy_fbo);
    gl.glBindFramebuffer(GL_READ_FRAMEBUFFER, m_copy_fbo);
    gl.glActiveTexture(unit);
    gl.glBindTexture(GL_TEXTURE_2D_ARRAY, to);
    bool ok = true;
    for (uint32_t layer = 0; layer < count; ++layer) {
        gl.glFramebufferTextureLayer(GL_READ_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, from, 0, GLint(layer));
        if (layer == 0 && gl.glCheckFramebufferStatus(GL_READ_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE) {
            ok = false;
            break;
        }
        gl.glCopyTexSubImage3D(GL_TEXTURE_2D_ARRAY, 0, 0, 0, GLint(layer), 0, 0, GLsizei(m_slot_w), GLsizei(m_slot_h));
    }
    gl.glFramebufferTextureLayer(GL_READ_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, 0, 0, 0);
    return ok;
}

// Widens *w and *h (slot texels) to hold `view`'s crop and its border, rounded up to 8 texels (so
// that crops a little larger than those seen so far rarely resize the arrays), at most the full
// slot. The crop is read once from the start of the view's frame; when that fails the full slot
// is assumed and the view's decode reports the problem. False, changing nothing, when a streaming
// source has not loaded those bytes yet (the view cannot be loaded this frame).
bool Residency::fitCrop(uint32_t view, uint32_t* w, uint32_t* h) {
    if (m_crop_w[view] == kUnknownCrop) {
        uint32_t crop[4];
        const formats::Status st = m_asset->keyViewCrop(view, crop);
        if (st.pending) return false;
        m_crop_w[view] = uint16_t(st.ok() ? crop[2] : m_full_w - 2);
        m_crop_h[view] = uint16_t(st.ok() ? crop[3] : m_full_h - 2);
    }
    *w = std::max(*w, std::min(m_full_w, (uint32_t(m_crop_w[view]) + 2 + 7) / 8 * 8));
    *h = std::max(*h, std::min(m_full_h, (uint32_t(m_crop_h[view]) + 2 + 7) / 8 * 8));
    return true;
}

// Grows the slot arrays to at least `wanted` slots (by half their size at least, so that a slow
// orbit does not copy the arrays every frame; at most to maxSlots()) and to at least want_w x
// want_h texels a slot. The filled slots keep their places: copied on the GPU when only the slot
// count grows, else (slots resized, or a GL that cannot read the format back) decoded again. True
// when one of those decodes fails (the view is excluded, as in load()).
bool Residency::grow(uint32_t wanted, uint32_t want_w, uint32_t want_h, ibvr_frame_stats* stats) {
    const uint32_t now = m_slots.slotCount();
    uint32_t target = now;
    if (wanted > now && now < m_max_slots) target = std::min(m_max_slots, std::max(wanted, now + now / 2));
    const uint32_t w = std::max(m_slot_w, want_w), h = std::max(m_slot_h, want_h);
    const bool resized = w != m_slot_w || h != m_slot_h;
    if (target == 0 || (target == now && !resized)) return false;
    m_slot_w = w, m_slot_h = h;
    if (resized) ++m_slot_size_version;
    const GLuint views = newSlotArray(GL_TEXTURE0, false, target);
    const GLuint depths = m_tex_depths ? newSlotArray(GL_TEXTURE2, true, target) : 0;
    const bool copied = now == 0 || (!resized && copyLayers(m_tex_views, views, now, GL_TEXTURE0) &&
                                     (!depths || copyLayers(m_tex_depths, depths, now, GL_TEXTURE2)));
    m_gl.glDeleteTextures(1, &m_tex_views);
    m_tex_views = views;
    if (depths) {
        m_gl.glDeleteTextures(1, &m_tex_depths);
        m_tex_depths = depths;
    }
    m_slots.grow(target);
    if (copied) return false;
    bool failed = false;
    for (uint32_t slot = 0; slot < now; ++slot) {
        const int32_t view = m_slots.viewOf(slot);
        if (view == SlotCache::kNone) continue;
        const Upload u = upload(uint32_t(view), int32_t(slot));
        if (u == Upload::kOk) continue;
        m_slots.release(uint32_t(view));  // a view whose bytes the source dropped is just not resident
        if (u == Upload::kPending) continue;
        m_excluded[size_t(view)] = 1;
        ++stats->failed_views;
        failed = true;
    }
    return failed;
}

// Decodes key view `view` into slot `slot` (or takes it from the helper, which prepared it ahead).
// kFailed (and logs) when the view is bad, kPending when its bytes are not loaded yet.
Residency::Upload Residency::upload(uint32_t view, int32_t slot, uint32_t* decoded_ahead) {
    DecodeAhead::Slot ahead;
    if (m_ahead.take(view, m_slot_w, m_slot_h, &ahead)) {
        if (decoded_ahead) ++*decoded_ahead;
        return commit(view, slot, *ahead.info, ahead.rgba, ahead.codes);
    }
    uint8_t* codes = m_tex_depths ? m_depth_staging.data() : nullptr;
    const PreparedView p =
        prepareKeyView(*m_asset, view, m_slot_w, m_slot_h, &*m_img, m_staging.data(), codes, m_fill_scratch.data());
    return commit(view, slot, p, m_staging.data(), codes);
}

// Uploads a prepared view's slot: its colour, its depth codes (when it has a depth plane that
// holds depth) and its rows. kFailed (and logs) when preparing it failed, kPending (nothing
// uploaded) when its bytes were not loaded yet.
Residency::Upload Residency::commit(uint32_t view, int32_t slot, const PreparedView& p, const uint8_t* rgba,
                                    const uint8_t* codes) {
    const GlApi& gl = m_gl;
    if (p.status.pending) return Upload::kPending;
    if (!p.status.ok()) {
        const std::string why = p.status.message.empty()
                                    ? m_asset->label() + ": key view " + std::to_string(view) + ": out of memory"
                                    : p.status.message;
        m_host.log(IBVR_LOG_WARNING, why + " (key view left out)");
        return Upload::kFailed;
    }
    if (p.signed_texels != m_signed_texels) {
        if (m_committed_any) {
            m_host.log(IBVR_LOG_WARNING, m_asset->label() + ": key view " + std::to_string(view) + ": its texels are " +
                                             (p.signed_texels ? "signed" : "unsigned") +
                                             ", unlike the views before it (key view left out)");
            return Upload::kFailed;
        }
        // The first view says which the asset's are: no slot holds a view yet, so the array is
        // made again in that format.
        m_signed_texels = p.signed_texels;
        const GLuint views = newSlotArray(GL_TEXTURE0, false, layers());
        gl.glDeleteTextures(1, &m_tex_views);
        m_tex_views = views;
    }
    m_committed_any = true;
    const formats::Camera& cam = m_asset->reader.cameras()[view];
    gl.glActiveTexture(GL_TEXTURE0);
    gl.glBindTexture(GL_TEXTURE_2D_ARRAY, m_tex_views);
    gl.glTexSubImage3D(GL_TEXTURE_2D_ARRAY, 0, 0, 0, slot, GLsizei(m_slot_w), GLsizei(m_slot_h), 1, GL_RGBA,
                       m_signed_texels ? GL_BYTE : GL_UNSIGNED_BYTE, rgba);
    float rows[kRowTexels * 4] = {};
    keyTextureRows(cam, p.crop_x, p.crop_y, m_slot_w, m_slot_h, rows);
    if (p.depth) {
        uploadDepth(p, codes, cam, slot, &rows[12]);
    } else if (p.stray_depth && !m_logged_stray_depth) {
        m_logged_stray_depth = true;
        m_host.log(IBVR_LOG_INFO, m_asset->label() + ": key view " + std::to_string(view) +
                                      " has a depth plane but the asset's first key view has none: "
                                      "such views are drawn without depth correction");
    }
    gl.glActiveTexture(GL_TEXTURE1);
    gl.glBindTexture(GL_TEXTURE_2D, m_tex_rows);
    gl.glTexSubImage2D(GL_TEXTURE_2D, 0, GLint((uint32_t(slot) % kSlotsPerRow) * kRowTexels),
                       GLint(uint32_t(slot) / kSlotsPerRow), GLsizei(kRowTexels), 1, GL_RGBA, GL_FLOAT, rows);
    if (!m_slot_rows.empty()) std::memcpy(&m_slot_rows[size_t(slot) * kRowTexels * 4], rows, sizeof(rows));
    return Upload::kOk;
}

// Uploads the filled depth codes `codes` of a prepared view into depth slot `slot`: the asset's
// 8-bit codes as stored (R8 reads code q as q / 255; q >= 1 is the depth near + (q - 1) * step,
// step = (far - near) / 254, so the code of a depth z is (z - lo) / scale with lo = near - step and
// scale = 255 step, exactly), and writes the code row ((N, -N.eye) - (0, 0, 0, lo)) / scale to
// `code_row`. Texels without depth (transparent, outside the crop, the border) took the code of the
// content nearest to them when the view was prepared (fillEmptyDepthCodes).
void Residency::uploadDepth(const PreparedView& p, const uint8_t* codes, const formats::Camera& cam, int32_t slot,
                            float code_row[4]) {
    const GlApi& gl = m_gl;
    const double near_z = p.depth_near, far_z = p.depth_far;
    double step = (far_z - near_z) / 254.0;
    // One depth only (near = far): any step keeps it at code 1; one a thousandth of the depth.
    if (!(step > 0)) step = std::max(1e-3 * std::fabs(far_z), 1e-6) / 254.0;
    const double lo = near_z - step, scale = 255.0 * step;
    gl.glActiveTexture(GL_TEXTURE2);
    gl.glBindTexture(GL_TEXTURE_2D_ARRAY, m_tex_depths);
    gl.glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
    gl.glTexSubImage3D(GL_TEXTURE_2D_ARRAY, 0, 0, 0, slot, GLsizei(m_slot_w), GLsizei(m_slot_h), 1, GL_RED,
                       GL_UNSIGNED_BYTE, codes);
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
    const uint32_t per_row = std::min(std::max(m_max_slots, 1u), kSlotsPerRow);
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
    const Upload u = upload(view, s, &stats->decoded_ahead);
    if (u == Upload::kPending) {
        --stats->uploads;
        m_slots.release(view);
        m_pending[view] = 1;
        return SlotCache::kNone;
    }
    if (u == Upload::kFailed) {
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
    // Views whose bytes a streaming source has not loaded are skipped this frame (m_pending).
    uint32_t missing = 0, want_w = m_slot_w, want_h = m_slot_h;
    for (uint32_t view : needed) {
        m_pending[view] = 0;
        m_view_slot[view] = m_slots.slotOf(view);
        if (m_view_slot[view] != SlotCache::kNone) {
            m_slots.touch(view, frame);
        } else if (fitCrop(view, &want_w, &want_h)) {
            ++missing;
        } else {
            m_pending[view] = 1;
        }
    }
    // Slots large enough for what is missing, and room for it and the prefetch after it rather
    // than evicting views while the arrays may still grow.
    const bool room = missing <= m_slots.freeCount();
    const bool growing = !room || want_w > m_slot_w || want_h > m_slot_h;
    // When the arrays grow, the views this draw will load (the missing ones, most important first,
    // within the upload budget) are prepared on the helper while the driver creates the new arrays,
    // which is most of such a draw; without a growth there is little to overlap with (an upload
    // costs a fraction of a decode). The helper is joined before this returns, whatever happens.
    struct Joined {
        DecodeAhead& ahead;
        ~Joined() { ahead.finish(); }
    } joined{m_ahead};
    if (growing && missing >= DecodeAhead::kMinBatch) {
        m_batch.clear();
        const uint32_t budget =
            m_max_uploads == 0 ? missing : (stats->uploads < m_max_uploads ? m_max_uploads - stats->uploads : 0);
        for (uint32_t view : needed)
            if (m_view_slot[view] == SlotCache::kNone && !m_pending[view] && m_batch.size() < budget)
                m_batch.push_back(view);
        m_ahead.start(m_batch.data(), uint32_t(m_batch.size()), std::max(m_slot_w, want_w), std::max(m_slot_h, want_h));
    }
    if (growing &&
        grow(room ? 0u : m_slots.residentCount() + missing + uint32_t(std::max(m_prefetch, 0)), want_w, want_h, stats))
        return true;
    bool failed = false;
    for (uint32_t view : needed) {
        if (m_view_slot[view] != SlotCache::kNone || m_pending[view]) continue;
        const bool over_budget = m_max_uploads > 0 && stats->uploads >= m_max_uploads;
        if (over_budget && nearestResidentSlot(view, selector) != SlotCache::kNone) continue;  // fallback below
        m_view_slot[view] = load(view, frame, stats, &failed);
        if (m_view_slot[view] == SlotCache::kNone && !failed && !m_pending[view] && !m_logged_slot_shortage) {
            m_logged_slot_shortage = true;
            m_host.log(IBVR_LOG_WARNING, m_asset->label() + ": a frame needs more key views than the " +
                                             std::to_string(m_slots.slotCount()) +
                                             " slots the texture cap allows; the rest use the nearest resident views");
        }
    }
    if (failed) return true;
    stats->views_wanted = uint32_t(needed.size());
    stats->views_missing = stats->views_pending = 0;
    for (uint32_t view : needed) {
        if (m_view_slot[view] != SlotCache::kNone) continue;
        ++stats->views_missing;  // substituted below, or left out when nothing is resident
        if (m_pending[view]) ++stats->views_pending;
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
        const bool room =
            m_slots.freeCount() > 0 || (m_slots.slotCount() == m_max_slots && m_slots.hasFreeOrEvictable(frame));
        if (done >= m_prefetch || !room) break;
        if (m_excluded[view] || m_slots.slotOf(view) != SlotCache::kNone) continue;
        uint32_t w = m_slot_w, h = m_slot_h;
        if (!fitCrop(view, &w, &h)) continue;        // not loaded yet
        if (w > m_slot_w || h > m_slot_h) continue;  // the next frame that needs it resizes the slots
        if (load(view, frame, stats, &failed) != SlotCache::kNone) {
            ++done;
            ++stats->prefetched;
        }
    }
}

}  // namespace ibvr::runtime
