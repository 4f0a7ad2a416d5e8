// runtime/src/residency.h: key-view residency: which key views are in the texture-array slots
// (SlotCache, least recently used), decoding them from their zstd frames and uploading their
// colour, depth plane and projective rows, falling back to the nearest resident view when a view
// cannot be loaded this frame, and prefetching the views the next frames are likely to need.
// The slot arrays grow as frames need slots (unless all are allocated at create): a bigger array,
// the filled layers copied on the GPU (glCopyTexSubImage3D from a read framebuffer), or decoded
// again where a driver refuses the read framebuffer. Slots fit the crops of the views they
// hold (read from the start of each view's frame before it is loaded; the largest so far, rounded
// up to 8 texels, plus the border), not the whole view: a key view is transparent outside its crop.
#pragma once

#include "asset_impl.h"
#include "decode_ahead.h"
#include "gl_api.h"
#include "host.h"
#include "slot_cache.h"
#include "ulr.h"

#include <ibvr/ibvr.h>

#include <cstdint>
#include <optional>
#include <string>

namespace ibvr::runtime {

// Rows texture (RGBA32F), in two parts. Static, texel rows [0, R): kRowTexels texels per slot: the
// 3 projective rows (x, y, w) and the code row: dot(code row, (X, 1)) is the depth-slot code a key
// pixel showing content at X holds (the depth row (N, -N.eye) mapped through the slot's code range;
// zero: the view has no depth plane). Per frame, texel rows [R, 2R), depth correction only: one
// texel per slot at (slot % kSlotsPerRow, R + slot / kSlotsPerRow): the projective rows and the
// code row applied to the eye (E, 1), or to the direction towards the viewer (D, 0) when
// orthographic, from which the fragment shader gets the key-image and code gradients along its
// ray without fetching the rows. 512 x 4 = 2048 texels wide is ES 3's minimum GL_MAX_TEXTURE_SIZE.
// The shaders spell both numbers out.
inline constexpr uint32_t kSlotsPerRow = 512;
inline constexpr uint32_t kRowTexels = 4;
// Views prefetched per draw when the host leaves prefetch_per_draw 0.
inline constexpr int32_t kDefaultPrefetch = 2;

class Residency {
public:
    // `host` and `gl` belong to the renderer and outlive this object.
    Residency(const Host& host, const GlApi& gl);

    // At create, before any GL object: the most slots there may be (one per view, or what
    // texture_memory_cap bytes and GL_MAX_ARRAY_TEXTURE_LAYERS allow: then views stream), how many
    // to allocate now (`allocate_all`: all of them; else none, and draws grow the arrays) and the
    // CPU-side buffers. max_uploads: loads per draw before views fall back to resident ones (0:
    // unlimited); prefetch: views loaded ahead per draw. Empty string on success, else why the
    // asset's key views do not fit the GL (an IBVR_ERROR_LIMIT).
    // `threads`: a draw that loads many views may prepare them on a helper thread (DecodeAhead).
    std::string init(const ibvr_asset* asset, uint64_t texture_memory_cap, uint32_t max_uploads, int32_t prefetch,
                     bool allocate_all, bool threads);
    // At create, with the host's bindings saved: the colour and depth slot arrays (texture units 0
    // and 2; layers() of them) and the rows texture (unit 1, for every slot there may be). GL
    // errors are left for the caller to read.
    void createTextures();
    // Deletes the textures (at destruction; GL must be loaded).
    void release();

    // Step 4 of a frame: gives each view of `needed` (most important first) a slot in view_slots():
    // its own, loaded if it is not resident (the arrays grown first when the free slots are too
    // few), or, when no slot is free, the upload budget is spent or it fails, the nearest resident
    // view's. True when a view failed to decode: it is excluded from now on and the frame's
    // selection must be redone without it (view_slots() is then incomplete). Changes the texture
    // bindings of units 0 to 2 and the read framebuffer (the draw's state guard restores them).
    bool makeResident(const HostVector<uint32_t>& needed, uint64_t frame, const ViewSelector& selector,
                      ibvr_frame_stats* stats);
    // Loads up to the prefetch count of views in the selector's frame order that are not resident,
    // into free slots, or, once the arrays have all the slots they may have, slots no view of
    // `frame` uses. Prefetching never grows the arrays.
    void prefetch(uint64_t frame, const ViewSelector& selector, ibvr_frame_stats* stats);
    // The per-frame part of the rows texture for `eye` (see kSlotsPerRow), for every resident slot.
    void uploadEyeTexels(const Eye& eye);

    const SlotCache& slots() const { return m_slots; }
    // Per view: non-zero once it failed its checksum or decoding.
    const uint8_t* excluded() const { return m_excluded.data(); }
    // Per view: the slot this frame draws it from (resident or fallback), SlotCache::kNone for none.
    const int32_t* viewSlots() const { return m_view_slot.data(); }
    GLuint viewsTexture() const { return m_tex_views; }
    // Whether the views committed so far hold signed texels (fitted key views).
    bool signedTexels() const { return m_signed_texels; }
    GLuint rowsTexture() const { return m_tex_rows; }
    GLuint depthsTexture() const { return m_tex_depths; }  // 0 for assets without depth planes
    uint32_t rowsPerPart() const { return m_rows_per_part; }
    uint32_t slotWidth() const { return m_slot_w; }
    uint32_t slotHeight() const { return m_slot_h; }
    // Layers of the slot arrays (at least 1) and the GPU memory they take.
    uint32_t layers() const { return m_slots.slotCount() > 0 ? m_slots.slotCount() : 1u; }
    // GPU memory of the slots (the one-layer placeholder before the first is not counted).
    uint64_t textureBytes() const { return uint64_t(m_slots.slotCount()) * m_asset->slotBytesAt(m_slot_w, m_slot_h); }
    // Changes whenever the slots' texel size does (the programs take it as a uniform).
    uint32_t slotSizeVersion() const { return m_slot_size_version; }
    // The most slots the arrays may grow to.
    uint32_t maxSlots() const { return m_max_slots; }

private:
    enum class Upload { kOk, kFailed, kPending };
    int32_t load(uint32_t view, uint64_t frame, ibvr_frame_stats* stats, bool* failed);
    GLuint newSlotArray(GLenum unit, bool depth, uint32_t layers) const;
    bool copyLayers(GLuint from, GLuint to, uint32_t count, GLenum unit);
    bool grow(uint32_t wanted, uint32_t want_w, uint32_t want_h, ibvr_frame_stats* stats);
    bool fitCrop(uint32_t view, uint32_t* w, uint32_t* h);
    Upload upload(uint32_t view, int32_t slot, uint32_t* decoded_ahead = nullptr);
    Upload commit(uint32_t view, int32_t slot, const PreparedView& p, const uint8_t* rgba, const uint8_t* codes);
    void uploadDepth(const PreparedView& p, const uint8_t* codes, const formats::Camera& cam, int32_t slot,
                     float code_row[4]);
    int32_t nearestResidentSlot(uint32_t view, const ViewSelector& selector) const;

    const Host& m_host;
    const GlApi& m_gl;
    const ibvr_asset* m_asset = nullptr;
    uint32_t m_max_uploads = 0;  // 0: unlimited
    uint32_t m_max_slots = 0;    // what the cap and the GL allow; the arrays hold m_slots.slotCount()
    int32_t m_prefetch = kDefaultPrefetch;

    SlotCache m_slots;
    static constexpr uint16_t kUnknownCrop = 0xffff;  // above any view's size (8192 at most)
    HostVector<uint16_t> m_crop_w, m_crop_h;          // per view, once read (fitCrop)
    HostVector<uint8_t> m_excluded;
    HostVector<int32_t> m_view_slot;
    HostVector<uint8_t> m_pending;  // per view: its bytes were not loaded yet this frame (streaming source)
    // The key view being uploaded (when not prepared ahead), on the asset's allocator, reused so that decoding view
    // after view allocates nothing after the first few.
    std::optional<formats::KeyViewImage> m_img;
    HostVector<uint8_t> m_staging;        // one slot of RGBA8
    HostVector<uint8_t> m_depth_staging;  // one slot of R8 depth codes (assets with depth planes)
    HostVector<uint32_t> m_fill_scratch;  // of fillEmptyDepthCodes: one slot's texels
    HostVector<float> m_slot_rows;        // per slot: the static texels (kRowTexels * 4 floats)
    HostVector<float> m_eye_texels;       // the per-frame part, rows_per_part * kSlotsPerRow texels
    HostVector<uint32_t> m_batch;         // the views a draw loads, prepared ahead (DecodeAhead)
    DecodeAhead m_ahead;
    bool m_logged_slot_shortage = false;
    bool m_logged_stray_depth = false;
    // The key views' texels are signed (RGBA8_SNORM slots): set by the first view committed, as the
    // asset's other views must be (formats::KeyViewImage::signed_texels); until then RGBA8.
    bool m_signed_texels = false, m_committed_any = false;

    GLuint m_tex_views = 0, m_tex_rows = 0;
    GLuint m_copy_fbo = 0;                // the read framebuffer of copyLayers (created at the first growth)
    GLuint m_tex_depths = 0;              // the R8 depth slots (0 for assets without depth planes)
    uint32_t m_rows_per_part = 0;         // texel rows of each part of the rows texture
    uint32_t m_slot_w = 0, m_slot_h = 0;  // texels of a slot now
    uint32_t m_full_w = 0, m_full_h = 0;  // of a slot that holds the asset's largest view whole
    uint32_t m_slot_size_version = 0;
};

}  // namespace ibvr::runtime
