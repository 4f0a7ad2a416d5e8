// runtime/src/renderer.cpp: ibvr_renderer, composed of the frame builder (the per-frame work that
// needs no GL), key-view residency, the programs and the GL state guard, and its C API.
//
// Frame outline (ibvr_renderer_draw):
//  1. The eye is recovered from the host's matrices (a point, or a direction for orthographic).
//  2. The BSP tree gives the nodes back to front; back-facing triangles are culled on the CPU (the
//     key views hold the whole ray behind the front surface, so back faces must not add to it).
//     (frame_builder.h)
//  3. Each vertex of a front-facing triangle gets its k best visible views (3 by default, at most
//     4) and ULR weights; each triangle blends the union of its corners' views (<= 3k), the corner weights of a view
//     the corner does not use being 0, so a view fades out across the triangle instead of popping. (frame_builder.h,
//     ulr.h)
//  4. Views the frame needs are made resident (decoded from their zstd frame and uploaded into a
//     slot of the texture array), then a few predicted views are prefetched. (residency.h)
//  5. One glDrawArrays of unshared corners per view-count bucket (kViewBuckets: the triangles that
//     blend at most 3, 4, 6, 9 and 12 views, each with a program of that many varyings; the corners
//     from frame_builder.h, the programs from shaders.h). The vertex shader projects each corner
//     into each of its triangle's key views (3x4 rows per slot, fetched from a float texture); the
//     interpolated homogeneous coordinates give an exact projective lookup per fragment; the
//     fragment shader blends the premultiplied key-view samples and renormalises.
//     Nearest layer (default): corners go front to back into the renderer's offscreen colour+depth
//     target with GL_LESS, so each pixel keeps the nearest front-facing proxy surface (a key-view
//     pixel integrates the whole ray behind the first surface; deeper layers would count it twice);
//     then one full-viewport triangle composites the target over the host's framebuffer, writing
//     the stored depth to gl_FragDepth so the host's depth test still applies.
//     IBVR_DRAW_ALL_LAYERS: corners go back to front straight into the host's framebuffer.
//     Depth correction (assets with depth planes, unless IBVR_DRAW_NO_DEPTH_CORRECTION): per view,
//     the fragment walks its eye ray behind the proxy point to where the key view's depth plane
//     says the pixel's content lies (kDepthIterations search steps) and samples the
//     key view there, so content deep behind the proxy (ribs behind a chest's skin) stops ghosting.
// The host's GL state is saved before and restored after (gl_state.h).
#include "asset_impl.h"
#include "camera_math.h"
#include "frame_builder.h"
#include "gl_api.h"
#include "gl_state.h"
#include "host.h"
#include "residency.h"
#include "shaders.h"
#include "slot_cache.h"
#include "struct_size.h"
#include "ulr.h"

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <new>
#include <string>
#include <vector>

using namespace ibvr::runtime;
namespace formats = ibvr::formats;

namespace {

// Every GL error flag set now, read (and so cleared), as "GL error 0x0500, GL error 0x0502"; "" for none.
std::string takePendingErrors(const GlApi& gl) {
    std::string pending;
    for (GLenum e = gl.glGetError(); e != GL_NO_ERROR; e = gl.glGetError()) {
        if (!pending.empty()) pending += ", ";
        pending += glErrorMessage(e);
        if (pending.size() > 200) break;  // a lost context can report for ever
    }
    return pending;
}

std::string hexBits(uint32_t bits) {
    char buf[16];
    std::snprintf(buf, sizeof buf, "0x%x", bits);
    return buf;
}

}  // namespace

namespace {

// Selection passes per frame: a view that fails to decode is excluded and the selection redone.
constexpr uint32_t kMaxSelectionAttempts = 8;

void multiply4(const float a[16], const float b[16], float out[16]) {
    for (int c = 0; c < 4; ++c)
        for (int r = 0; r < 4; ++r) {
            double s = 0;
            for (int k = 0; k < 4; ++k) s += double(a[k * 4 + r]) * double(b[c * 4 + k]);
            out[c * 4 + r] = float(s);
        }
}

}  // namespace

struct ibvr_renderer {
    explicit ibvr_renderer(const Host& h) : host(h), selector(&host), residency(host, gl), builder(&host) {}

    Host host;
    ibvr_asset* asset = nullptr;
    GlApi gl;
    bool gles = true;

    ViewSelector selector;
    Residency residency;
    FrameBuilder builder;
    uint64_t frame = 0;              // draws with a valid view so far
    uint32_t slot_size_version = 0;  // of the slot size the programs' uniforms hold
    float centre[3] = {0, 0, 0};     // of the asset's bounds
    // The key views' texel size at the asset's centre (the median over its key cameras; world
    // units), against which a frame's pixel size tells whether the key views are minified.
    double key_texel = 0;
    float footprint = 0;  // this frame's footprint taps' offset in key texels (u_footprint); 0: not minified
    bool logged_bsp_problem = false;

    // GL objects.
    ProgramSet programs;
    GLuint vao = 0, vbo = 0;  // the corners, as the light-field programs read them
    // Nearest-layer target (created at the first draw that needs it, resized with the viewport).
    GLuint target_fbo = 0, target_color = 0, target_depth = 0;
    int32_t target_w = 0, target_h = 0;

    ibvr_frame_stats stats{};

    ~ibvr_renderer() {
        if (gl.glDeleteProgram) {
            programs.release(gl);
            if (vao) gl.glDeleteVertexArrays(1, &vao);
            if (vbo) gl.glDeleteBuffers(1, &vbo);
            residency.release();
            if (target_fbo) gl.glDeleteFramebuffers(1, &target_fbo);
            if (target_color) gl.glDeleteTextures(1, &target_color);
            if (target_depth) gl.glDeleteTextures(1, &target_depth);
        }
    }

    const formats::AssetReader& reader() const { return asset->reader; }

    void createVertexArray();
    std::string ensureTarget(int32_t w, int32_t h);
    void selectAndMakeResident(const Eye& eye);
    const HostVector<uint32_t>& wantedViews(const Eye& eye);
    std::string drawCorners(const ibvr_view& v, const Eye& eye, const int32_t vp[4], const SavedGlState& saved);
    void drawRun(const DrawProgram& pr, uint32_t bucket, const float mvp[16], const Eye& eye, bool depth_corrected);
    void setHostDepthState(uint32_t flags);
    void composite(uint32_t flags, const int32_t vp[4], const SavedGlState& saved);
    ibvr_result draw(const ibvr_view& view);
};

// The vertex array of the corners (frame_builder.h's Corner) in vbo, at the programs' locations.
void ibvr_renderer::createVertexArray() {
    gl.glGenVertexArrays(1, &vao);
    gl.glGenBuffers(1, &vbo);
    gl.glBindVertexArray(vao);
    gl.glBindBuffer(GL_ARRAY_BUFFER, vbo);
    const GLsizei stride = sizeof(Corner);
    auto offset = [](size_t bytes) { return reinterpret_cast<const void*>(bytes); };
    for (GLuint loc = 0; loc < 8; ++loc) gl.glEnableVertexAttribArray(loc);
    gl.glVertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, stride, offset(offsetof(Corner, pos)));
    gl.glVertexAttribPointer(1, 4, GL_FLOAT, GL_FALSE, stride, offset(offsetof(Corner, weight)));
    gl.glVertexAttribPointer(2, 4, GL_FLOAT, GL_FALSE, stride, offset(offsetof(Corner, weight) + 16));
    gl.glVertexAttribPointer(3, 4, GL_FLOAT, GL_FALSE, stride, offset(offsetof(Corner, weight) + 32));
    gl.glVertexAttribIPointer(4, 4, GL_UNSIGNED_SHORT, stride, offset(offsetof(Corner, slot)));
    gl.glVertexAttribIPointer(5, 4, GL_UNSIGNED_SHORT, stride, offset(offsetof(Corner, slot) + 8));
    gl.glVertexAttribIPointer(6, 4, GL_UNSIGNED_SHORT, stride, offset(offsetof(Corner, slot) + 16));
    gl.glVertexAttribIPointer(7, 1, GL_UNSIGNED_SHORT, stride, offset(offsetof(Corner, count)));
}

// The nearest-layer target at w x h: RGBA8 colour and 24-bit depth textures (sampled by the
// composite pass). Empty string on success. Leaves GL_TEXTURE0's 2D binding changed (the
// draw's state guard restores it) and the target's framebuffer bound.
std::string ibvr_renderer::ensureTarget(int32_t w, int32_t h) {
    if (!target_fbo) gl.glGenFramebuffers(1, &target_fbo);
    gl.glBindFramebuffer(GL_FRAMEBUFFER, target_fbo);
    if (w == target_w && h == target_h && target_color) return {};
    GLint max_size = 0;
    gl.glGetIntegerv(GL_MAX_TEXTURE_SIZE, &max_size);
    if (w > max_size || h > max_size)
        return "viewport " + std::to_string(w) + "x" + std::to_string(h) + " exceeds GL_MAX_TEXTURE_SIZE " +
               std::to_string(max_size) + " (draw with IBVR_DRAW_ALL_LAYERS)";
    gl.glActiveTexture(GL_TEXTURE0);
    for (GLuint* tex : {&target_color, &target_depth}) {
        if (!*tex) gl.glGenTextures(1, tex);
        gl.glBindTexture(GL_TEXTURE_2D, *tex);
        setTextureSampling(gl, GL_TEXTURE_2D, GL_NEAREST);
    }
    gl.glBindTexture(GL_TEXTURE_2D, target_color);
    gl.glTexImage2D(GL_TEXTURE_2D, 0, GL_RGBA8, w, h, 0, GL_RGBA, GL_UNSIGNED_BYTE, nullptr);
    gl.glBindTexture(GL_TEXTURE_2D, target_depth);
    gl.glTexImage2D(GL_TEXTURE_2D, 0, GL_DEPTH_COMPONENT24, w, h, 0, GL_DEPTH_COMPONENT, GL_UNSIGNED_INT, nullptr);
    gl.glFramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_TEXTURE_2D, target_color, 0);
    gl.glFramebufferTexture2D(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_TEXTURE_2D, target_depth, 0);
    const GLenum status = gl.glCheckFramebufferStatus(GL_FRAMEBUFFER);
    if (status != GL_FRAMEBUFFER_COMPLETE) {
        target_w = target_h = 0;
        return "offscreen target incomplete (status " + glHex(status) + ")";
    }
    target_w = w;
    target_h = h;
    return {};
}

// Steps 3 and 4: selection and residency; a view failing while streaming is excluded and the
// selection redone, so the frame uses the remaining views exactly as if it had never existed.
void ibvr_renderer::selectAndMakeResident(const Eye& eye) {
    const formats::ProxyMesh& proxy = reader().proxy();
    selector.beginFrame(eye);
    for (uint32_t attempt = 0; attempt < kMaxSelectionAttempts; ++attempt) {
        builder.selectViews(proxy, reader().visibility(), selector, residency.excluded());
        if (!residency.makeResident(builder.needed(), frame, selector, &stats)) break;
    }
    residency.prefetch(frame, selector, &stats);
}

// Steps 2 and 3 alone, for ibvr_renderer_query_views: the views a draw from `eye` selects. The next
// draw redoes both steps, so nothing it reads is left changed.
const HostVector<uint32_t>& ibvr_renderer::wantedViews(const Eye& eye) {
    builder.orderTriangles(reader().proxy(), reader().bsp(), eye);
    selector.beginFrame(eye);
    builder.selectViews(reader().proxy(), reader().visibility(), selector, residency.excluded());
    return builder.needed();
}

// One run of corners with its bucket's program. Uniforms are per program; those that do not change
// between frames were set once (ProgramSet::setConstantUniforms).
void ibvr_renderer::drawRun(const DrawProgram& pr, uint32_t bucket, const float mvp[16], const Eye& eye,
                            bool depth_corrected) {
    const size_t first = builder.runStart(bucket), end = builder.runStart(bucket + 1);
    if (end == first) return;
    gl.glUseProgram(pr.id);
    gl.glUniformMatrix4fv(pr.mvp, 1, GL_FALSE, mvp);
    if (pr.footprint >= 0) gl.glUniform1f(pr.footprint, footprint);
    if (depth_corrected) {
        if (eye.ortho)
            gl.glUniform4f(pr.eye, eye.to_viewer[0], eye.to_viewer[1], eye.to_viewer[2], 0.0f);
        else
            gl.glUniform4f(pr.eye, eye.pos[0], eye.pos[1], eye.pos[2], 1.0f);
    }
    gl.glDrawArrays(GL_TRIANGLES, GLint(first), GLsizei(end - first));
}

// The depth test and write the host asked for, for what lands in its framebuffer.
void ibvr_renderer::setHostDepthState(uint32_t flags) {
    if (flags & IBVR_DRAW_NO_DEPTH_TEST) {
        gl.glDisable(GL_DEPTH_TEST);
    } else {
        gl.glEnable(GL_DEPTH_TEST);
        gl.glDepthFunc(GL_LEQUAL);
    }
    gl.glDepthMask((flags & IBVR_DRAW_DEPTH_WRITE) ? GL_TRUE : GL_FALSE);
}

// The nearest-layer target over the host's framebuffer, with the host's scissor, stencil and mask.
void ibvr_renderer::composite(uint32_t flags, const int32_t vp[4], const SavedGlState& saved) {
    restoreTargetState(gl, saved);
    gl.glViewport(vp[0], vp[1], vp[2], vp[3]);
    gl.glEnable(GL_BLEND);
    setHostDepthState(flags);
    gl.glUseProgram(programs.composite);
    gl.glUniform1i(programs.loc_color, 0);
    gl.glUniform1i(programs.loc_depth, 1);
    gl.glUniform2i(programs.loc_origin, vp[0], vp[1]);
    gl.glActiveTexture(GL_TEXTURE0);
    gl.glBindTexture(GL_TEXTURE_2D, target_color);
    gl.glActiveTexture(GL_TEXTURE1);
    gl.glBindTexture(GL_TEXTURE_2D, target_depth);
    gl.glBindVertexArray(programs.composite_vao);
    gl.glDrawArrays(GL_TRIANGLES, 0, 3);
}

// Step 5 for the builder's corners, into viewport `vp`. Empty string on success.
std::string ibvr_renderer::drawCorners(const ibvr_view& v, const Eye& eye, const int32_t vp[4],
                                       const SavedGlState& saved) {
    const bool all_layers = (v.flags & IBVR_DRAW_ALL_LAYERS) != 0;
    float mvp[16];
    multiply4(v.projection, v.view, mvp);
    if (!all_layers) {
        const std::string err = ensureTarget(vp[2], vp[3]);
        if (!err.empty()) return err;
        gl.glViewport(0, 0, vp[2], vp[3]);
        gl.glDisable(GL_SCISSOR_TEST);
        gl.glDisable(GL_STENCIL_TEST);
        gl.glColorMask(GL_TRUE, GL_TRUE, GL_TRUE, GL_TRUE);
        gl.glDepthMask(GL_TRUE);
        gl.glClearColor(0, 0, 0, 0);
        gl.glClearDepthf(1);
        gl.glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
    } else {
        gl.glViewport(vp[0], vp[1], vp[2], vp[3]);
    }
    const bool depth_corrected = residency.depthsTexture() && !(v.flags & IBVR_DRAW_NO_DEPTH_CORRECTION);
    // Minified key views (a pixel covers more than kMinifyFrom key texels at the asset's centre):
    // the footprint filter, whatever IBVR_DRAW_CUBIC asks, unless the host turned it off. Fitted
    // (signed) key views are made for bilinear lookups: IBVR_DRAW_CUBIC does not apply to them.
    const double texels_per_pixel =
        key_texel > 0 ? pixelSizeAt(v.view, v.projection, vp[2], vp[3], centre) / key_texel : 0;
    const bool minify = !(v.flags & IBVR_DRAW_NO_MINIFY) && texels_per_pixel > kMinifyFrom;
    footprint = minify ? kFootprintTaps * float(std::min(texels_per_pixel, double(kMaxFootprint))) : 0.0f;
    const bool cubic = !minify && !residency.signedTexels() && (v.flags & IBVR_DRAW_CUBIC) != 0;
    if ((cubic && !programs.cubic_plain[0].id) || (minify && !programs.minify_plain[0].id)) {
        const std::string err = cubic ? programs.buildCubic(gl, gles, asset->depth_planes)
                                      : programs.buildMinify(gl, gles, asset->depth_planes);
        if (!err.empty()) return err;
        programs.setConstantUniforms(gl, residency.rowsPerPart(), residency.slotWidth(), residency.slotHeight());
    }
    const DrawProgram* kind = minify  ? (depth_corrected ? programs.minify_depth : programs.minify_plain)
                              : cubic ? (depth_corrected ? programs.cubic_depth : programs.cubic_plain)
                                      : (depth_corrected ? programs.depth : programs.plain);
    if (depth_corrected) {
        residency.uploadEyeTexels(eye);
        gl.glActiveTexture(GL_TEXTURE2);
        gl.glBindTexture(GL_TEXTURE_2D_ARRAY, residency.depthsTexture());
        gl.glBindSampler(2, 0);
    }
    gl.glActiveTexture(GL_TEXTURE0);
    gl.glBindTexture(GL_TEXTURE_2D_ARRAY, residency.viewsTexture());
    gl.glBindSampler(0, 0);
    gl.glActiveTexture(GL_TEXTURE1);
    gl.glBindTexture(GL_TEXTURE_2D, residency.rowsTexture());
    gl.glBindSampler(1, 0);
    gl.glBindVertexArray(vao);
    gl.glBindBuffer(GL_ARRAY_BUFFER, vbo);
    const HostVector<Corner>& corners = builder.corners();
    gl.glBufferData(GL_ARRAY_BUFFER, GLsizeiptr(corners.size() * sizeof(Corner)), corners.data(), GL_STREAM_DRAW);
    gl.glBlendFuncSeparate(GL_ONE, GL_ONE_MINUS_SRC_ALPHA, GL_ONE, GL_ONE_MINUS_SRC_ALPHA);
    gl.glBlendEquationSeparate(GL_FUNC_ADD, GL_FUNC_ADD);
    gl.glDisable(GL_CULL_FACE);
    gl.glDisable(GL_SAMPLE_ALPHA_TO_COVERAGE);
    if (all_layers) {
        gl.glEnable(GL_BLEND);
        setHostDepthState(v.flags);
        drawRun(kind[kBucketCount - 1], kBucketCount - 1, mvp, eye, depth_corrected);
    } else {
        gl.glDisable(GL_BLEND);
        gl.glEnable(GL_DEPTH_TEST);
        gl.glDepthFunc(GL_LESS);
        for (uint32_t b = 0; b < kBucketCount; ++b) drawRun(kind[b], b, mvp, eye, depth_corrected);
        composite(v.flags, vp, saved);
    }
    return {};
}

ibvr_result ibvr_renderer::draw(const ibvr_view& v) {
    if (v.flags & ~IBVR_DRAW_KNOWN_FLAGS)
        return host.fail(IBVR_ERROR_INVALID_ARGUMENT,
                         "ibvr_renderer_draw: flags: unknown bits " + hexBits(v.flags & ~IBVR_DRAW_KNOWN_FLAGS),
                         nullptr);
    const int32_t w = v.viewport[2], h = v.viewport[3];
    if (w < 0 || h < 0 || (w == 0) != (h == 0))
        return host.fail(IBVR_ERROR_INVALID_ARGUMENT,
                         "ibvr_renderer_draw: viewport: width and height must both be positive, or both 0 for the "
                         "host's viewport (got " +
                             std::to_string(w) + "x" + std::to_string(h) + ")",
                         nullptr);
    if (w > 0) {
        GLint dims[2] = {0, 0}, max_texture = 0;
        gl.glGetIntegerv(GL_MAX_VIEWPORT_DIMS, dims);
        gl.glGetIntegerv(GL_MAX_TEXTURE_SIZE, &max_texture);
        const bool all_layers = (v.flags & IBVR_DRAW_ALL_LAYERS) != 0;
        const GLint max_w = all_layers ? dims[0] : std::min(dims[0], max_texture);
        const GLint max_h = all_layers ? dims[1] : std::min(dims[1], max_texture);
        if (w > max_w || h > max_h)
            return host.fail(IBVR_ERROR_LIMIT,
                             "ibvr_renderer_draw: viewport: " + std::to_string(w) + "x" + std::to_string(h) +
                                 " exceeds this context's " + std::to_string(max_w) + "x" + std::to_string(max_h) +
                                 (all_layers ? " (GL_MAX_VIEWPORT_DIMS)"
                                             : " (GL_MAX_VIEWPORT_DIMS and GL_MAX_TEXTURE_SIZE, for the "
                                               "nearest-layer target)"),
                             nullptr);
    }
    const bool check_errors = (v.flags & IBVR_DRAW_CHECK_GL_ERRORS) != 0;
    if (check_errors) {
        if (const std::string pending = takePendingErrors(gl); !pending.empty())
            return host.fail(IBVR_ERROR_GL,
                             "ibvr_renderer_draw: " + pending +
                                 " was already pending when the draw was called (the host's, not ibvr's; "
                                 "nothing was drawn)",
                             nullptr);
    }
    Eye eye;
    if (!eyeFromMatrices(v.view, v.projection, &eye))
        return host.fail(IBVR_ERROR_INVALID_ARGUMENT, "ibvr_renderer_draw: view: singular view or projection matrix",
                         nullptr);
    ++frame;
    const SlotCache& slots = residency.slots();
    const uint32_t failed_before = stats.failed_views;
    stats = ibvr_frame_stats{};
    stats.failed_views = failed_before;
    auto countSlots = [&] {
        stats.slot_count = slots.slotCount();
        stats.texture_bytes = residency.textureBytes();
        stats.resident_views = slots.residentCount();
    };
    const formats::ProxyMesh& proxy = reader().proxy();
    if (proxy.triangleCount() == 0 || reader().cameras().empty()) {
        countSlots();
        stats.frame_complete = 1;  // nothing to want
        return IBVR_SUCCESS;
    }

    // 2. Back-to-front front-facing triangles.
    if (!builder.orderTriangles(proxy, reader().bsp(), eye) && !logged_bsp_problem) {
        logged_bsp_problem = true;
        host.log(IBVR_LOG_WARNING, asset->label() +
                                       ": bsp: the tree has a cycle or shared subtree; "
                                       "nodes reached twice are drawn once");
    }

    const bool set_viewport = v.viewport[2] > 0 && v.viewport[3] > 0;
    const bool all_layers = (v.flags & IBVR_DRAW_ALL_LAYERS) != 0;
    {
        StateGuard guard(gl);
        gl.glBindBuffer(GL_PIXEL_UNPACK_BUFFER, 0);
        for (GLenum p : kUnpackParams) gl.glPixelStorei(p, p == GL_UNPACK_ALIGNMENT ? 4 : 0);

        // 3 + 4. Selection and residency, then prefetch.
        selectAndMakeResident(eye);
        if (residency.slotSizeVersion() != slot_size_version) {  // the slots grew to fit larger crops
            slot_size_version = residency.slotSizeVersion();
            programs.setConstantUniforms(gl, residency.rowsPerPart(), residency.slotWidth(), residency.slotHeight());
        }

        // 5. Corners, then the draw.
        builder.buildCorners(proxy, residency.viewSlots(), all_layers, frame);
        const size_t nc = builder.corners().size();
        stats.views_used = builder.viewsUsed();
        stats.frame_complete = stats.views_missing == 0 ? 1u : 0u;
        stats.triangles_drawn = uint32_t(nc / 3);
        countSlots();

        int32_t vp[4] = {guard.saved.viewport[0], guard.saved.viewport[1], guard.saved.viewport[2],
                         guard.saved.viewport[3]};
        if (set_viewport) std::memcpy(vp, v.viewport, sizeof(vp));
        if (nc > 0 && (all_layers || (vp[2] > 0 && vp[3] > 0))) {  // else nothing to draw, or to draw into
            guard.viewport_changed = true;
            const std::string err = drawCorners(v, eye, vp, guard.saved);
            if (!err.empty()) return host.fail(IBVR_ERROR_GL, "ibvr_renderer_draw: " + err, nullptr);
        }
    }
    if (check_errors)
        if (const GLenum err = gl.glGetError(); err != GL_NO_ERROR)
            return host.fail(IBVR_ERROR_GL, "ibvr_renderer_draw: " + glErrorMessage(err) + " during the draw", nullptr);
    return IBVR_SUCCESS;
}

namespace {

// Loads the GL functions and checks the context: OpenGL ES 3.0 or OpenGL 3.3 core.
ibvr_result loadGl(ibvr_renderer* r, const ibvr_renderer_create_info& info, ibvr_error* out_error) {
    const Host& host = r->host;
    std::string missing;
    if (!loadGlApi(info.get_proc_address, &r->gl, &missing)) {
        r->gl = GlApi{};  // nothing was created; the destructor must not call GL
        return host.fail(IBVR_ERROR_GL, "ibvr_renderer_create: get_proc_address: " + missing + " not found", out_error);
    }
    const char* version = reinterpret_cast<const char*>(r->gl.glGetString(GL_VERSION));
    if (!version) {
        r->gl = GlApi{};
        return host.fail(IBVR_ERROR_GL, "ibvr_renderer_create: no current GL context (glGetString(GL_VERSION) is NULL)",
                         out_error);
    }
    r->gles = std::strncmp(version, "OpenGL ES", 9) == 0;
    int major = 0, minor = 0;
    const char* p = version;
    while (*p && (*p < '0' || *p > '9')) ++p;
    if (std::sscanf(p, "%d.%d", &major, &minor) != 2 ||
        (r->gles ? major < 3 : (major < 3 || (major == 3 && minor < 3)))) {
        r->gl = GlApi{};
        return host.fail(IBVR_ERROR_GL,
                         std::string("ibvr_renderer_create: OpenGL ES 3.0 or OpenGL 3.3 core required, context is \"") +
                             version + "\"",
                         out_error);
    }
    // The host's pending errors are not taken silently: they fail the call, named as the host's
    // (glGetString above sets none). From here on every error is ibvr's.
    if (const std::string pending = takePendingErrors(r->gl); !pending.empty()) {
        r->gl = GlApi{};
        return host.fail(IBVR_ERROR_GL,
                         "ibvr_renderer_create: " + pending +
                             " was already pending when it was called (the host's, not ibvr's; read it with "
                             "glGetError first)",
                         out_error);
    }
    return IBVR_SUCCESS;
}

// The view selector over the asset's key cameras with the host's ULR parameters, and the frame
// builder over its proxy.
void initSelection(ibvr_renderer* r, const ibvr_renderer_create_info& info) {
    const ibvr_asset* asset = r->asset;
    const formats::AssetReader& rd = asset->reader;
    const uint32_t view_count = uint32_t(rd.cameras().size());
    HostVector<KeyCamera> cams(view_count, KeyCamera{}, HostAllocator<KeyCamera>(&r->host));
    for (uint32_t i = 0; i < view_count; ++i) makeKeyCamera(rd.cameras()[i], &cams[i]);  // validated at open
    UlrParams params;
    params.k = info.views_per_vertex == 0 ? kDefaultViewsPerVertex
                                          : std::clamp<uint32_t>(info.views_per_vertex, 1, kMaxViewsPerVertex);
    params.resolution_weight =
        info.resolution_weight == 0 ? kDefaultResolutionWeight : std::max(info.resolution_weight, 0.0f);
    for (int a = 0; a < 3; ++a) r->centre[a] = (asset->bounds_min[a] + asset->bounds_max[a]) / 2;
    const float* centre = r->centre;
    r->selector.init(std::move(cams), centre, params);
    r->builder.init(rd.proxy(), view_count);
    HostVector<double> texels(HostAllocator<double>(&r->host));
    texels.reserve(view_count);
    for (const formats::Camera& c : rd.cameras())
        if (const double t = keyTexelSize(c, centre); t > 0) texels.push_back(t);
    if (!texels.empty()) {
        std::nth_element(texels.begin(), texels.begin() + texels.size() / 2, texels.end());
        r->key_texel = texels[texels.size() / 2];
    }
}

// The programs, the corners' vertex array and the residency textures, with the host's bindings
// saved before and restored after. Empty string on success.
std::string createGlObjects(ibvr_renderer* r) {
    const GlApi& gl = r->gl;
    SavedGlState saved;
    saveBindings(gl, &saved);
    std::string err = r->programs.build(gl, r->gles, r->asset->depth_planes);
    if (err.empty()) {
        r->createVertexArray();
        r->residency.createTextures();
        r->programs.setConstantUniforms(gl, r->residency.rowsPerPart(), r->residency.slotWidth(),
                                        r->residency.slotHeight());
        r->slot_size_version = r->residency.slotSizeVersion();
        const GLenum e = gl.glGetError();
        if (e == GL_OUT_OF_MEMORY)
            err =
                "key-view texture array of " + std::to_string(r->residency.textureBytes()) + " bytes: GL_OUT_OF_MEMORY";
        else if (e != GL_NO_ERROR)
            err = glErrorMessage(e) + " while creating resources";
    }
    restoreBindings(gl, saved);
    return err;
}

ibvr_result createRenderer(ibvr_renderer* r, ibvr_asset* asset, const ibvr_renderer_create_info& info,
                           ibvr_error* out_error) {
    const Host& host = r->host;
    r->asset = asset;
    if (info.views_per_vertex > kMaxViewsPerVertex)
        return host.fail(IBVR_ERROR_INVALID_ARGUMENT,
                         "ibvr_renderer_create: views_per_vertex: " + std::to_string(info.views_per_vertex) +
                             " is not in 1..4 (0: 3)",
                         out_error);
    if (info.flags & ~IBVR_RENDERER_KNOWN_FLAGS)
        return host.fail(
            IBVR_ERROR_INVALID_ARGUMENT,
            "ibvr_renderer_create: flags: unknown bits " + hexBits(info.flags & ~IBVR_RENDERER_KNOWN_FLAGS), out_error);
    if (const ibvr_result res = loadGl(r, info, out_error); res != IBVR_SUCCESS) return res;
    const int32_t prefetch = info.prefetch_per_draw == 0 ? kDefaultPrefetch : std::max(info.prefetch_per_draw, 0);
    initSelection(r, info);
    std::string err = r->residency.init(asset, info.texture_memory_cap, info.max_uploads_per_draw, prefetch,
                                        (info.flags & IBVR_RENDERER_ALLOCATE_ALL_SLOTS) != 0,
                                        (info.flags & IBVR_RENDERER_NO_THREADS) == 0);
    if (!err.empty()) return host.fail(IBVR_ERROR_LIMIT, err, out_error);
    err = createGlObjects(r);
    if (!err.empty()) return host.fail(IBVR_ERROR_GL, "ibvr_renderer_create: " + err, out_error);
    return IBVR_SUCCESS;
}

}  // namespace

extern "C" {

ibvr_result ibvr_renderer_create(ibvr_asset* asset, const ibvr_renderer_create_info* info_in,
                                 ibvr_renderer** out_renderer, ibvr_error* out_error) {
    if (out_error) out_error->message[0] = '\0';
    if (!out_renderer) {
        Host::setError(out_error, "ibvr_renderer_create: out_renderer is NULL");
        return IBVR_ERROR_INVALID_ARGUMENT;
    }
    *out_renderer = nullptr;
    if (!asset) {
        Host::setError(out_error, "ibvr_renderer_create: asset is NULL");
        return IBVR_ERROR_INVALID_ARGUMENT;
    }
    ibvr_renderer_create_info info{};
    if (!readCreateInfo(info_in, "ibvr_renderer_create", &info, out_error)) return IBVR_ERROR_INVALID_ARGUMENT;
    const Host host(info.allocator, info.log);
    return createObject(host, "ibvr_renderer_create", IBVR_ERROR_GL, out_error, out_renderer,
                        [&](ibvr_renderer* r) { return createRenderer(r, asset, info, out_error); });
}

void ibvr_renderer_destroy(ibvr_renderer* renderer) {
    if (!renderer) return;
    Host host = renderer->host;
    host.destroy(renderer);
}

ibvr_result ibvr_renderer_draw(ibvr_renderer* renderer, const ibvr_view* view) {
    if (!renderer || !view) return IBVR_ERROR_INVALID_ARGUMENT;
    try {
        return renderer->draw(*view);
    } catch (const std::bad_alloc&) {
        return renderer->host.fail(IBVR_ERROR_OUT_OF_MEMORY, "ibvr_renderer_draw: out of memory", nullptr);
    }
}

ibvr_result ibvr_renderer_get_stats(const ibvr_renderer* renderer, ibvr_frame_stats* out_stats) {
    if (!renderer || !out_stats || !knownStructSize<ibvr_frame_stats>(out_stats->struct_size))
        return IBVR_ERROR_INVALID_ARGUMENT;
    fillOut(renderer->stats, out_stats);
    return IBVR_SUCCESS;
}

ibvr_result ibvr_renderer_get_used_views(const ibvr_renderer* renderer, uint32_t* out_views, uint32_t capacity,
                                         uint32_t* out_count) {
    if (!renderer || !out_count || (capacity > 0 && !out_views)) return IBVR_ERROR_INVALID_ARGUMENT;
    uint32_t count = 0;
    // The views the last draw counted in stats.views_used.
    if (renderer->frame > 0) {
        const FrameBuilder& builder = renderer->builder;
        for (uint32_t v = 0; v < builder.viewCount(); ++v) {
            if (!builder.usedIn(v, renderer->frame)) continue;
            if (count < capacity) out_views[count] = v;
            ++count;
        }
    }
    *out_count = count;
    return IBVR_SUCCESS;
}

ibvr_result ibvr_renderer_query_views(ibvr_renderer* renderer, const ibvr_view* view, uint32_t* out_views,
                                      uint32_t capacity, uint32_t* out_count) {
    if (!renderer || !view || !out_count || (capacity > 0 && !out_views)) return IBVR_ERROR_INVALID_ARGUMENT;
    *out_count = 0;
    Eye eye;
    if (!eyeFromMatrices(view->view, view->projection, &eye))
        return renderer->host.fail(IBVR_ERROR_INVALID_ARGUMENT,
                                   "ibvr_renderer_query_views: view: singular view or projection matrix", nullptr);
    if (renderer->reader().proxy().triangleCount() == 0 || renderer->reader().cameras().empty()) return IBVR_SUCCESS;
    try {
        const HostVector<uint32_t>& wanted = renderer->wantedViews(eye);
        const uint32_t count = uint32_t(wanted.size());
        std::copy_n(wanted.begin(), std::min(count, capacity), out_views);
        *out_count = count;
    } catch (const std::bad_alloc&) {
        return renderer->host.fail(IBVR_ERROR_OUT_OF_MEMORY, "ibvr_renderer_query_views: out of memory", nullptr);
    }
    return IBVR_SUCCESS;
}

}  // extern "C"
