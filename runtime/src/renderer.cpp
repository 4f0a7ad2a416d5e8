// runtime/src/renderer.cpp: ibvr_renderer: per-frame ULR view selection on the CPU, BSP ordering,
// key-view residency (texture-array slots, LRU, streaming from zstd frames) and the GL draw.
//
// Frame outline (ibvr_renderer_draw):
//  1. The eye is recovered from the host's matrices (a point, or a direction for orthographic).
//  2. The BSP tree gives the nodes back to front; back-facing triangles are culled on the CPU (the
//     key views hold the whole ray behind the front surface, so back faces must not add to it).
//  3. Each vertex of a front-facing triangle gets its k <= 3 best visible views and ULR weights;
//     each triangle blends the union of its corners' views (<= 9), the corner weights of a view the
//     corner does not use being 0, so a view fades out across the triangle instead of popping.
//  4. Views the frame needs are made resident (decoded from their zstd frame and uploaded into a
//     slot of the texture array), then a few predicted views are prefetched.
//  5. One glDrawArrays of unshared corners per view-count bucket (kViewBuckets: the triangles that
//     blend at most 3, 4, 6 and 9 views, each with a program of that many varyings). The vertex
//     shader projects each corner into each of its triangle's key views (3x4 rows per slot,
//     fetched from a float texture); the interpolated homogeneous coordinates give an exact
//     projective lookup per fragment; the fragment shader blends the premultiplied key-view
//     samples and renormalises.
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
#include "asset_impl.h"
#include "bsp_order.h"
#include "camera_math.h"
#include "depth_fill.h"
#include "gl_api.h"
#include "host.h"
#include "slot_cache.h"
#include "ulr.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <new>
#include <string>

using namespace ibvr::runtime;
namespace formats = ibvr::formats;

namespace {

// Rows texture (RGBA32F), in two parts. Static, texel rows [0, R): kRowTexels texels per slot: the
// 3 projective rows (x, y, w) and the code row: dot(code row, (X, 1)) is the depth-slot code a key
// pixel showing content at X holds (the depth row (N, -N.eye) mapped through the slot's code range;
// zero: the view has no depth plane). Per frame, texel rows [R, 2R), depth correction only: one
// texel per slot at (slot % kSlotsPerRow, R + slot / kSlotsPerRow): the projective rows and the
// code row applied to the eye (E, 1), or to the direction towards the viewer (D, 0) when
// orthographic, from which the fragment shader gets the key-image and code gradients along its
// ray without fetching the rows. 512 x 4 = 2048 texels wide is ES 3's minimum GL_MAX_TEXTURE_SIZE.
// The shaders spell both numbers out.
constexpr uint32_t kSlotsPerRow = 512;
constexpr uint32_t kRowTexels = 4;
constexpr int32_t kDefaultPrefetch = 2;
// Most search steps of the depth-corrected lookup (see kDepthFragmentShader). Measured at rings:6:4
// (12 novel views midway between key views, 256^2, PSNR against `ibvr-bake truth`), steps 1 / 2 /
// 4 / 6: chest, ct-skin, 512^2 key views 33.86 / 34.01 / 34.68 / 34.69 dB; head, ct-bone, 512^2
// keys 33.93 / 34.08 / 34.29 / 34.33 dB; with 256^2 keys the head gains 0.07 dB and the ct-bone
// chest 0.05 dB from 2 to 4 (uncorrected chest: 21.56 dB). A fragment leaves the search once a
// fixed-point step stays on its depth texel, so 4 steps cost about what 2 did on llvmpipe.
constexpr int kDepthIterations = 4;
constexpr uint32_t kMaxSelectionAttempts = 8;
// Programs by the number of views a triangle blends (MAX_VIEWS of the shaders): a triangle is drawn
// by the smallest that holds its view count. Most triangles blend only their corners' common 3
// views, a quarter or so 4, few more (measured on the CT head and chest assets at 512^2: 50-91% of
// the fragments 3, 7-43% 4, under 8% 5 or more), and llvmpipe interpolates every varying of every
// fragment whether the shader reads it or not: one 9-view program for all made bench_runtime's
// synthetic 512^2 frame take 30-31 ms against 21 ms with the buckets. The last bucket must be
// kMaxViewsPerTriangle.
constexpr uint32_t kViewBuckets[] = {3, 4, 6, kMaxViewsPerTriangle};
constexpr uint32_t kBucketCount = uint32_t(sizeof(kViewBuckets) / sizeof(kViewBuckets[0]));
static_assert(kViewBuckets[kBucketCount - 1] == kMaxViewsPerTriangle, "the last bucket holds every triangle");
uint32_t bucketOf(uint32_t count) {
    uint32_t b = 0;
    while (kViewBuckets[b] < count) ++b;
    return b;
}

// One unshared triangle corner as the vertex shader reads it.
struct Corner {
    float pos[3];
    float weight[kMaxViewsPerTriangle];
    uint16_t slot[kMaxViewsPerTriangle];
    uint16_t count;  // views used by the triangle: the fragment loop's bound
};
static_assert(sizeof(Corner) == 68, "Corner layout is part of the vertex format");

const char* kVertexShader = R"GLSL(
uniform mat4 u_mvp;
uniform highp sampler2D u_rows;
layout(location = 0) in vec3 a_pos;
layout(location = 1) in vec4 a_w0;
layout(location = 2) in vec4 a_w1;
layout(location = 3) in float a_w2;
layout(location = 4) in uvec4 a_s0;
layout(location = 5) in uvec4 a_s1;
layout(location = 6) in uint a_s2;
layout(location = 7) in uint a_count;
out vec4 v_h[MAX_VIEWS];
flat out uvec4 v_s0;
flat out uvec4 v_s1;
flat out uint v_s2;
flat out int v_count;
out vec3 v_pos;
vec3 project(uint s, vec4 p) {
    ivec2 b = ivec2(int(s % 512u) * 4, int(s / 512u));
    return vec3(dot(texelFetch(u_rows, b, 0), p), dot(texelFetch(u_rows, b + ivec2(1, 0), 0), p),
                dot(texelFetch(u_rows, b + ivec2(2, 0), 0), p));
}
void main() {
    vec4 p = vec4(a_pos, 1.0);
    gl_Position = u_mvp * p;
    v_pos = a_pos;
    float w[9] = float[9](a_w0.x, a_w0.y, a_w0.z, a_w0.w, a_w1.x, a_w1.y, a_w1.z, a_w1.w, a_w2);
    uint s[9] = uint[9](a_s0.x, a_s0.y, a_s0.z, a_s0.w, a_s1.x, a_s1.y, a_s1.z, a_s1.w, a_s2);
    for (int i = 0; i < MAX_VIEWS; ++i) v_h[i] = vec4(w[i] > 0.0 ? project(s[i], p) : vec3(0.0), w[i]);
    v_count = int(a_count);
    v_s0 = a_s0;
    v_s1 = a_s1;
    v_s2 = a_s2;
}
)GLSL";

// ADD_VIEWS (buildDrawProgram) calls addView for views 0 .. MAX_VIEWS-1, view k under
// `if (v_count > k)`: a straight line of calls with constant indices rather than a loop. llvmpipe
// runs both sides of a branch under a mask, so the ifs skip nothing, but each bucket's program has
// about as many views as its triangles use, and unrolled by hand the depth-correcting shader's
// frame was 12% faster (its loop body is too big for the compiler to unroll, and a loop that is
// not unrolled indexes v_h[] and s[] indirectly).
const char* kFragmentShader = R"GLSL(
uniform highp sampler2DArray u_views;
in vec4 v_h[MAX_VIEWS];
flat in uvec4 v_s0;
flat in uvec4 v_s1;
flat in uint v_s2;
flat in int v_count;
layout(location = 0) out vec4 o_color;
vec4 acc;
float wsum;
void addView(vec4 h, uint slot) {
    // h.z <= 0: behind the key camera, the view has nothing to say about this fragment.
    if (h.w > 0.0 && h.z > 0.0) {
        acc += h.w * texture(u_views, vec3(h.xy / h.z, float(slot)));
        wsum += h.w;
    }
}
void main() {
    uint s[9] = uint[9](v_s0.x, v_s0.y, v_s0.z, v_s0.w, v_s1.x, v_s1.y, v_s1.z, v_s1.w, v_s2);
    acc = vec4(0.0);
    wsum = 0.0;
    ADD_VIEWS
    if (wsum <= 0.0) discard;
    o_color = acc / wsum;
}
)GLSL";

// kFragmentShader with depth-corrected lookups. Per view, the novel ray is X(t) = P + t * dir (t = 0
// at the proxy point P; dir = P - eye, or the viewing direction when orthographic); everything in
// the key views lies behind the proxy, so t >= 0. The key-image point and the expected depth code
// are affine in X, so both are their values at P (the interpolated v_h; the code row at P) plus t
// times their change along dir, which the per-frame eye texel gives. Each step reads the code the
// key-view texel under X holds and moves X to where the ray has that depth; the first step is the
// fixed-point step, later ones secant steps (exact for planar content, where fixed-point steps
// only converge geometrically: measured on a key view 44 degrees off the content plane, 2 secant
// steps left 14 pixels off against 46 for 3 fixed-point steps). Texels that show nothing carry the
// depth of the content nearest to them (uploadDepth, depth_fill.h), so the walk crosses them; code 0
// (no depth) is then never read in a view that is walked, and stops the walk as a guard. A step
// behind the key camera stops it too. Views without a depth plane (zero code row) sample at P as
// kFragmentShader does.
const char* kDepthFragmentShader = R"GLSL(
uniform highp sampler2DArray u_views;
uniform highp sampler2D u_rows;
uniform highp sampler2DArray u_depths;
uniform vec4 u_eye;     // (eye, 1) perspective; (towards the viewer, 0) orthographic
uniform int u_eye_row;  // first texel row of the per-frame part of u_rows
uniform ivec2 u_slot_size;  // texels per slot of u_depths
in vec4 v_h[MAX_VIEWS];
in vec3 v_pos;
flat in uvec4 v_s0;
flat in uvec4 v_s1;
flat in uint v_s2;
flat in int v_count;
layout(location = 0) out vec4 o_color;
const int kIterations = DEPTH_ITERATIONS;
float dir_len;
vec2 size;
vec4 acc;
float wsum;
void addView(vec4 h, uint slot) {
    if (h.w > 0.0 && h.z > 0.0) {
        float layer = float(slot);
        vec3 q = h.xyz;
        vec4 crow = texelFetch(u_rows, ivec2(int(slot % 512u) * 4 + 3, int(slot / 512u)), 0);
        if (crow != vec4(0.0)) {
            vec4 pe = texelFetch(u_rows, ivec2(int(slot % 512u), u_eye_row + int(slot / 512u)), 0);
            float cp = dot(crow, vec4(v_pos, 1.0));  // code of P
            float dc = u_eye.w * cp - pe.w;          // code gained per unit t
            // Grazing rays (the key view sees the novel ray nearly end-on) are not walked.
            if (dc > 1e-3 * length(crow.xyz) * dir_len) {
                vec3 qd = u_eye.w * h.xyz - pe.xyz;  // key-image point gained per unit t
                float t = 0.0, t_prev = 0.0, g_prev = 0.0;
                for (int k = 0; k < kIterations; ++k) {
                    vec2 uv = q.xy / q.z;
                    float code = texture(u_depths, vec3(uv, layer)).r;
                    if (code <= 0.0) break;
                    float g = max((code - cp) / dc, 0.0);  // where the ray has that depth
                    float next = g;
                    if (k > 0 && abs(t - t_prev) > 1e-6 * max(t, 1.0)) {
                        // Secant on g(t) = t; the slope is clamped so a depth edge between the
                        // two samples can at most halve or double the fixed-point step.
                        float slope = clamp((g - g_prev) / (t - t_prev), -1.0, 0.5);
                        next = max(t + (g - t) / (1.0 - slope), 0.0);
                    }
                    vec3 q_next = h.xyz + next * qd;
                    if (q_next.z <= 0.0) break;
                    t_prev = t;
                    g_prev = g;
                    t = next;
                    q = q_next;
                    // A fixed-point step (t = g) that stays on the same nearest-filtered depth
                    // texel: the next step would read the same code and stay, so the walk is done.
                    // (After a secant step t != g, and the next step would still move to g.)
                    if (next == g && floor(q.xy / q.z * size) == floor(uv * size)) break;
                }
            }
        }
        acc += h.w * texture(u_views, vec3(q.xy / q.z, layer));
        wsum += h.w;
    }
}
void main() {
    uint s[9] = uint[9](v_s0.x, v_s0.y, v_s0.z, v_s0.w, v_s1.x, v_s1.y, v_s1.z, v_s1.w, v_s2);
    dir_len = length(u_eye.w > 0.0 ? v_pos - u_eye.xyz : u_eye.xyz);
    size = vec2(u_slot_size);
    acc = vec4(0.0);
    wsum = 0.0;
    ADD_VIEWS
    if (wsum <= 0.0) discard;
    o_color = acc / wsum;
}
)GLSL";

// The nearest-layer target composited over the host's framebuffer: one triangle covering the viewport.
const char* kCompositeVertexShader = R"GLSL(
void main() {
    gl_Position = vec4(float((gl_VertexID & 1) << 2) - 1.0, float((gl_VertexID & 2) << 1) - 1.0, 0.0, 1.0);
}
)GLSL";

const char* kCompositeFragmentShader = R"GLSL(
uniform highp sampler2D u_color;
uniform highp sampler2D u_depth;
uniform ivec2 u_origin;
layout(location = 0) out vec4 o_color;
void main() {
    ivec2 p = ivec2(gl_FragCoord.xy) - u_origin;
    float d = texelFetch(u_depth, p, 0).r;
    if (d >= 1.0) discard;  // cleared: no proxy surface at this pixel
    gl_FragDepth = d;
    o_color = texelFetch(u_color, p, 0);
}
)GLSL";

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

// The GL state draw and create change, captured before and restored after.
struct SavedGlState {
    GLint program = 0, vao = 0, array_buffer = 0, active_texture = 0, unpack_buffer = 0;
    GLint tex_array[3] = {0, 0, 0}, tex_2d[3] = {0, 0, 0}, sampler[3] = {0, 0, 0};
    GLint unpack[6] = {0, 0, 0, 0, 0, 0};
    GLboolean blend = 0, depth_test = 0, cull_face = 0, alpha_to_coverage = 0, depth_mask = 0;
    GLint blend_src_rgb = 0, blend_dst_rgb = 0, blend_src_a = 0, blend_dst_a = 0, blend_eq_rgb = 0, blend_eq_a = 0;
    GLint depth_func = 0;
    GLint viewport[4] = {0, 0, 0, 0};
    GLint draw_fb = 0, read_fb = 0;
    GLboolean scissor_test = 0, stencil_test = 0, color_mask[4] = {1, 1, 1, 1};
    GLfloat clear_color[4] = {0, 0, 0, 0}, clear_depth = 1;
};

constexpr GLenum kUnpackParams[6] = {GL_UNPACK_ALIGNMENT,   GL_UNPACK_ROW_LENGTH, GL_UNPACK_IMAGE_HEIGHT,
                                     GL_UNPACK_SKIP_PIXELS, GL_UNPACK_SKIP_ROWS,  GL_UNPACK_SKIP_IMAGES};

void saveBindings(const GlApi& gl, SavedGlState* s) {
    gl.glGetIntegerv(GL_CURRENT_PROGRAM, &s->program);
    gl.glGetIntegerv(GL_VERTEX_ARRAY_BINDING, &s->vao);
    gl.glGetIntegerv(GL_ARRAY_BUFFER_BINDING, &s->array_buffer);
    gl.glGetIntegerv(GL_ACTIVE_TEXTURE, &s->active_texture);
    gl.glGetIntegerv(GL_PIXEL_UNPACK_BUFFER_BINDING, &s->unpack_buffer);
    for (int u = 0; u < 3; ++u) {
        gl.glActiveTexture(GLenum(GL_TEXTURE0 + u));
        gl.glGetIntegerv(GL_TEXTURE_BINDING_2D_ARRAY, &s->tex_array[u]);
        gl.glGetIntegerv(GL_TEXTURE_BINDING_2D, &s->tex_2d[u]);
        gl.glGetIntegerv(GL_SAMPLER_BINDING, &s->sampler[u]);
    }
    for (int i = 0; i < 6; ++i) gl.glGetIntegerv(kUnpackParams[i], &s->unpack[i]);
}

void restoreBindings(const GlApi& gl, const SavedGlState& s) {
    for (int u = 0; u < 3; ++u) {
        gl.glActiveTexture(GLenum(GL_TEXTURE0 + u));
        gl.glBindTexture(GL_TEXTURE_2D_ARRAY, GLuint(s.tex_array[u]));
        gl.glBindTexture(GL_TEXTURE_2D, GLuint(s.tex_2d[u]));
        gl.glBindSampler(GLuint(u), GLuint(s.sampler[u]));
    }
    gl.glActiveTexture(GLenum(s.active_texture));
    gl.glBindBuffer(GL_PIXEL_UNPACK_BUFFER, GLuint(s.unpack_buffer));
    for (int i = 0; i < 6; ++i) gl.glPixelStorei(kUnpackParams[i], s.unpack[i]);
    gl.glUseProgram(GLuint(s.program));
    gl.glBindVertexArray(GLuint(s.vao));
    gl.glBindBuffer(GL_ARRAY_BUFFER, GLuint(s.array_buffer));
}

void saveDrawState(const GlApi& gl, SavedGlState* s) {
    saveBindings(gl, s);
    s->blend = gl.glIsEnabled(GL_BLEND);
    s->depth_test = gl.glIsEnabled(GL_DEPTH_TEST);
    s->cull_face = gl.glIsEnabled(GL_CULL_FACE);
    s->alpha_to_coverage = gl.glIsEnabled(GL_SAMPLE_ALPHA_TO_COVERAGE);
    gl.glGetIntegerv(GL_BLEND_SRC_RGB, &s->blend_src_rgb);
    gl.glGetIntegerv(GL_BLEND_DST_RGB, &s->blend_dst_rgb);
    gl.glGetIntegerv(GL_BLEND_SRC_ALPHA, &s->blend_src_a);
    gl.glGetIntegerv(GL_BLEND_DST_ALPHA, &s->blend_dst_a);
    gl.glGetIntegerv(GL_BLEND_EQUATION_RGB, &s->blend_eq_rgb);
    gl.glGetIntegerv(GL_BLEND_EQUATION_ALPHA, &s->blend_eq_a);
    gl.glGetIntegerv(GL_DEPTH_FUNC, &s->depth_func);
    gl.glGetBooleanv(GL_DEPTH_WRITEMASK, &s->depth_mask);
    gl.glGetIntegerv(GL_VIEWPORT, s->viewport);
    gl.glGetIntegerv(GL_DRAW_FRAMEBUFFER_BINDING, &s->draw_fb);
    gl.glGetIntegerv(GL_READ_FRAMEBUFFER_BINDING, &s->read_fb);
    s->scissor_test = gl.glIsEnabled(GL_SCISSOR_TEST);
    s->stencil_test = gl.glIsEnabled(GL_STENCIL_TEST);
    gl.glGetBooleanv(GL_COLOR_WRITEMASK, s->color_mask);
    gl.glGetFloatv(GL_COLOR_CLEAR_VALUE, s->clear_color);
    gl.glGetFloatv(GL_DEPTH_CLEAR_VALUE, &s->clear_depth);
}

void setEnabled(const GlApi& gl, GLenum cap, GLboolean on) {
    if (on) gl.glEnable(cap);
    else gl.glDisable(cap);
}

// What drawing into the offscreen target changes; undone before compositing and at the end.
void restoreTargetState(const GlApi& gl, const SavedGlState& s) {
    gl.glBindFramebuffer(GL_DRAW_FRAMEBUFFER, GLuint(s.draw_fb));
    gl.glBindFramebuffer(GL_READ_FRAMEBUFFER, GLuint(s.read_fb));
    setEnabled(gl, GL_SCISSOR_TEST, s.scissor_test);
    setEnabled(gl, GL_STENCIL_TEST, s.stencil_test);
    gl.glColorMask(s.color_mask[0], s.color_mask[1], s.color_mask[2], s.color_mask[3]);
    gl.glClearColor(s.clear_color[0], s.clear_color[1], s.clear_color[2], s.clear_color[3]);
    gl.glClearDepthf(s.clear_depth);
}

void restoreDrawState(const GlApi& gl, const SavedGlState& s, bool viewport_changed) {
    restoreTargetState(gl, s);
    setEnabled(gl, GL_BLEND, s.blend);
    setEnabled(gl, GL_DEPTH_TEST, s.depth_test);
    setEnabled(gl, GL_CULL_FACE, s.cull_face);
    setEnabled(gl, GL_SAMPLE_ALPHA_TO_COVERAGE, s.alpha_to_coverage);
    gl.glBlendFuncSeparate(GLenum(s.blend_src_rgb), GLenum(s.blend_dst_rgb), GLenum(s.blend_src_a), GLenum(s.blend_dst_a));
    gl.glBlendEquationSeparate(GLenum(s.blend_eq_rgb), GLenum(s.blend_eq_a));
    gl.glDepthFunc(GLenum(s.depth_func));
    gl.glDepthMask(s.depth_mask);
    if (viewport_changed) gl.glViewport(s.viewport[0], s.viewport[1], s.viewport[2], s.viewport[3]);
    restoreBindings(gl, s);
}

} // namespace

struct ibvr_renderer {
    explicit ibvr_renderer(const Host& h)
        : host(h), excluded(HostAllocator<uint8_t>(&host)), tri_planes(HostAllocator<float>(&host)),
          v_stamp(HostAllocator<uint64_t>(&host)), v_count(HostAllocator<uint8_t>(&host)),
          v_views(HostAllocator<uint32_t>(&host)), v_weights(HostAllocator<float>(&host)),
          node_order(HostAllocator<uint32_t>(&host)), bsp_stack(HostAllocator<int64_t>(&host)),
          bsp_seen(HostAllocator<uint8_t>(&host)), drawn(HostAllocator<uint32_t>(&host)),
          tri_views(HostAllocator<uint32_t>(&host)), tri_weights(HostAllocator<float>(&host)),
          tri_count(HostAllocator<uint8_t>(&host)),
          tri_bucket(HostAllocator<uint8_t>(&host)), importance(HostAllocator<float>(&host)),
          importance_stamp(HostAllocator<uint64_t>(&host)), needed(HostAllocator<uint32_t>(&host)), used_frame(HostAllocator<uint64_t>(&host)),
          view_slot(HostAllocator<int32_t>(&host)), corners(HostAllocator<Corner>(&host)),
          staging(HostAllocator<uint8_t>(&host)), depth_staging(HostAllocator<uint16_t>(&host)),
          fill_scratch(HostAllocator<uint32_t>(&host)),
          slot_rows(HostAllocator<float>(&host)), eye_texels(HostAllocator<float>(&host)) {}

    Host host;
    ibvr_asset* asset = nullptr;
    GlApi gl;
    bool gles = true;

    // Policy.
    uint32_t max_uploads = 0;  // 0: unlimited
    int32_t prefetch = kDefaultPrefetch;

    ViewSelector selector;
    SlotCache slots;
    HostVector<uint8_t> excluded;   // per view: failed its checksum or decoding
    HostVector<float> tri_planes;   // per triangle: normal xyz and -n.v0 (unnormalised)

    // Per-frame scratch, kept to avoid allocations.
    uint64_t frame = 0;
    uint64_t stamp = 0;              // selection pass counter
    HostVector<uint64_t> v_stamp;    // per vertex: pass that filled v_views/v_weights
    HostVector<uint8_t> v_count;
    HostVector<uint32_t> v_views;    // kMaxViewsPerVertex per vertex
    HostVector<float> v_weights;
    HostVector<uint32_t> node_order;
    HostVector<int64_t> bsp_stack;
    HostVector<uint8_t> bsp_seen;
    HostVector<uint32_t> drawn;      // front-facing triangles, back to front
    HostVector<uint32_t> tri_views;  // kMaxViewsPerTriangle per drawn triangle
    HostVector<float> tri_weights;   // 3 corners x kMaxViewsPerTriangle per drawn triangle
    HostVector<uint8_t> tri_count;
    HostVector<uint8_t> tri_bucket;  // per drawn triangle: its program bucket, kBucketCount to skip
    HostVector<float> importance;    // per view: summed weight this frame
    HostVector<uint64_t> importance_stamp;
    HostVector<uint32_t> needed;
    HostVector<uint64_t> used_frame;  // per view: last frame it was counted in stats.views_used
    HostVector<int32_t> view_slot;   // per view: slot used this frame (resident or fallback), -1 none
    HostVector<Corner> corners;
    HostVector<uint8_t> staging;     // one slot of RGBA8
    HostVector<uint16_t> depth_staging;  // one slot of R16F depth codes (assets with depth planes)
    HostVector<uint32_t> fill_scratch;   // of fillEmptyDepthCodes: one slot's texels
    bool logged_bsp_problem = false;
    bool logged_slot_shortage = false;
    bool logged_stray_depth = false;

    // GL objects.
    // A light-field program and its uniforms (-1: the program has none of that name).
    struct DrawProgram {
        GLuint id = 0;
        GLint mvp = -1, rows = -1, views = -1, depths = -1, eye = -1, eye_row = -1, slot_size = -1;
    };
    DrawProgram programs[kBucketCount];        // plain lookups, by view bucket
    DrawProgram depth_programs[kBucketCount];  // depth-corrected (assets with depth planes)
    GLuint vao = 0, vbo = 0, tex_views = 0, tex_rows = 0;
    // Depth correction: the R16F depth slots (0 for assets without depth planes).
    GLuint tex_depths = 0;
    uint32_t rows_per_part = 0;      // texel rows of each part of the rows texture
    HostVector<float> slot_rows;     // per slot: the static texels (kRowTexels * 4 floats), on the CPU
    HostVector<float> eye_texels;    // the per-frame part, rows_per_part * kSlotsPerRow texels
    // Nearest-layer target (created at the first draw that needs it, resized with the viewport).
    GLuint composite_program = 0, composite_vao = 0, target_fbo = 0, target_color = 0, target_depth = 0;
    GLint loc_color = -1, loc_depth = -1, loc_origin = -1;
    int32_t target_w = 0, target_h = 0;
    uint32_t slot_w = 0, slot_h = 0;

    ibvr_frame_stats stats{};

    ~ibvr_renderer() {
        if (gl.glDeleteProgram) {
            for (uint32_t b = 0; b < kBucketCount; ++b) {
                if (programs[b].id) gl.glDeleteProgram(programs[b].id);
                if (depth_programs[b].id) gl.glDeleteProgram(depth_programs[b].id);
            }
            if (vao) gl.glDeleteVertexArrays(1, &vao);
            if (vbo) gl.glDeleteBuffers(1, &vbo);
            if (tex_views) gl.glDeleteTextures(1, &tex_views);
            if (tex_rows) gl.glDeleteTextures(1, &tex_rows);
            if (tex_depths) gl.glDeleteTextures(1, &tex_depths);
            if (composite_program) gl.glDeleteProgram(composite_program);
            if (composite_vao) gl.glDeleteVertexArrays(1, &composite_vao);
            if (target_fbo) gl.glDeleteFramebuffers(1, &target_fbo);
            if (target_color) gl.glDeleteTextures(1, &target_color);
            if (target_depth) gl.glDeleteTextures(1, &target_depth);
        }
    }

    const formats::AssetReader& reader() const { return asset->reader; }

    std::string compileShader(GLenum type, const char* body, GLuint* out) {
        const char* header = gles ? "#version 300 es\nprecision highp float;\nprecision highp int;\n"
                                  : "#version 330 core\n";
        const char* sources[2] = {header, body};
        GLuint s = gl.glCreateShader(type);
        if (!s) return "glCreateShader failed";
        gl.glShaderSource(s, 2, sources, nullptr);
        gl.glCompileShader(s);
        GLint ok = 0;
        gl.glGetShaderiv(s, GL_COMPILE_STATUS, &ok);
        if (!ok) {
            char log[2048] = {0};
            gl.glGetShaderInfoLog(s, sizeof(log) - 1, nullptr, log);
            gl.glDeleteShader(s);
            return std::string(type == GL_VERTEX_SHADER ? "vertex" : "fragment") + " shader: " + log;
        }
        *out = s;
        return {};
    }

    std::string linkProgram(const char* vs_body, const char* fs_body, GLuint* out) {
        GLuint vs = 0, fs = 0;
        std::string err = compileShader(GL_VERTEX_SHADER, vs_body, &vs);
        if (!err.empty()) return err;
        err = compileShader(GL_FRAGMENT_SHADER, fs_body, &fs);
        if (!err.empty()) {
            gl.glDeleteShader(vs);
            return err;
        }
        *out = gl.glCreateProgram();
        gl.glAttachShader(*out, vs);
        gl.glAttachShader(*out, fs);
        gl.glLinkProgram(*out);
        gl.glDeleteShader(vs);
        gl.glDeleteShader(fs);
        GLint ok = 0;
        gl.glGetProgramiv(*out, GL_LINK_STATUS, &ok);
        if (!ok) {
            char log[2048] = {0};
            gl.glGetProgramInfoLog(*out, sizeof(log) - 1, nullptr, log);
            return std::string("program link: ") + log;
        }
        return {};
    }

    std::string buildDrawProgram(const char* fs_body, uint32_t max_views, DrawProgram* out) {
        std::string defines = "#define MAX_VIEWS " + std::to_string(max_views) + "\n#define DEPTH_ITERATIONS " +
                              std::to_string(kDepthIterations) + "\n#define ADD_VIEWS addView(v_h[0], s[0]);";
        for (uint32_t k = 1; k < max_views; ++k)
            defines += " if (v_count > " + std::to_string(k) + ") addView(v_h[" + std::to_string(k) + "], s[" + std::to_string(k) + "]);";
        defines += "\n";
        const std::string vs = defines + kVertexShader, fs = defines + fs_body;
        std::string err = linkProgram(vs.c_str(), fs.c_str(), &out->id);
        if (!err.empty()) return err + " (" + std::to_string(max_views) + "-view program)";
        out->mvp = gl.glGetUniformLocation(out->id, "u_mvp");
        out->rows = gl.glGetUniformLocation(out->id, "u_rows");
        out->views = gl.glGetUniformLocation(out->id, "u_views");
        out->depths = gl.glGetUniformLocation(out->id, "u_depths");
        out->eye = gl.glGetUniformLocation(out->id, "u_eye");
        out->eye_row = gl.glGetUniformLocation(out->id, "u_eye_row");
        out->slot_size = gl.glGetUniformLocation(out->id, "u_slot_size");
        return {};
    }

    // The light-field programs' uniforms that stay for the renderer's life: the texture units and,
    // for depth correction, the rows texture's layout and the slot size. Changes the current program
    // (create's state guard restores it).
    void setConstantUniforms() {
        for (uint32_t b = 0; b < kBucketCount; ++b)
            for (const DrawProgram* pr : {&programs[b], &depth_programs[b]}) {
                if (!pr->id) continue;
                gl.glUseProgram(pr->id);
                gl.glUniform1i(pr->views, 0);
                gl.glUniform1i(pr->rows, 1);
                gl.glUniform1i(pr->depths, 2);  // -1 (ignored) in the plain programs
                gl.glUniform1i(pr->eye_row, GLint(rows_per_part));
                gl.glUniform2i(pr->slot_size, GLint(slot_w), GLint(slot_h));
            }
    }

    std::string buildProgram() {
        std::string err;
        for (uint32_t b = 0; b < kBucketCount && err.empty(); ++b) {
            err = buildDrawProgram(kFragmentShader, kViewBuckets[b], &programs[b]);
            if (err.empty() && asset->depth_planes) {
                err = buildDrawProgram(kDepthFragmentShader, kViewBuckets[b], &depth_programs[b]);
                if (!err.empty()) err = "depth-correcting " + err;
            }
        }
        if (!err.empty()) return err;
        err = linkProgram(kCompositeVertexShader, kCompositeFragmentShader, &composite_program);
        if (!err.empty()) return "composite " + err;
        loc_color = gl.glGetUniformLocation(composite_program, "u_color");
        loc_depth = gl.glGetUniformLocation(composite_program, "u_depth");
        loc_origin = gl.glGetUniformLocation(composite_program, "u_origin");
        gl.glGenVertexArrays(1, &composite_vao);
        return {};
    }

    // The nearest-layer target at w x h: RGBA8 colour and 24-bit depth textures (sampled by the
    // composite pass). Empty string on success. Leaves GL_TEXTURE0's 2D binding changed (the
    // draw's state guard restores it) and the target's framebuffer bound.
    std::string ensureTarget(int32_t w, int32_t h) {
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
            gl.glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
            gl.glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
            gl.glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
            gl.glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
            gl.glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAX_LEVEL, 0);
        }
        gl.glBindTexture(GL_TEXTURE_2D, target_color);
        gl.glTexImage2D(GL_TEXTURE_2D, 0, GL_RGBA8, w, h, 0, GL_RGBA, GL_UNSIGNED_BYTE, nullptr);
        gl.glBindTexture(GL_TEXTURE_2D, target_depth);
        gl.glTexImage2D(GL_TEXTURE_2D, 0, GL_DEPTH_COMPONENT24, w, h, 0, GL_DEPTH_COMPONENT, GL_UNSIGNED_INT, nullptr);
        gl.glFramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_TEXTURE_2D, target_color, 0);
        gl.glFramebufferTexture2D(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_TEXTURE_2D, target_depth, 0);
        const GLenum status = gl.glCheckFramebufferStatus(GL_FRAMEBUFFER);
        if (status != GL_FRAMEBUFFER_COMPLETE) {
            char b[16];
            std::snprintf(b, sizeof(b), "%04x", unsigned(status));
            target_w = target_h = 0;
            return std::string("offscreen target incomplete (status 0x") + b + ")";
        }
        target_w = w;
        target_h = h;
        return {};
    }

    // Decodes key view `view` into slot `slot`. False (and logs) when the view is bad.
    bool upload(uint32_t view, int32_t slot) {
        formats::KeyViewImage img;
        formats::Status st = asset->decodeKeyView(view, &img);
        const formats::Camera& cam = reader().cameras()[view];
        if (st.ok() && (img.width != cam.width || img.height != cam.height || img.crop_x > img.width ||
                        img.crop_w > img.width - img.crop_x || img.crop_y > img.height ||
                        img.crop_h > img.height - img.crop_y ||
                        img.rgba.size() != size_t(img.crop_w) * img.crop_h * 4))
            st = formats::Status::error(asset->name + ": key view " + std::to_string(view) +
                                        ": image size or crop does not match its camera");
        if (!st.ok()) {
            host.log(IBVR_LOG_WARNING, st.message + " (key view left out)");
            return false;
        }
        // The slot holds the whole view at texel offset (1, 1) with a transparent border, so that
        // bilinear filtering at the crop's and the image's edges blends with transparency, exactly
        // as the uncropped key view would, and CLAMP_TO_EDGE makes everything outside transparent.
        std::fill(staging.begin(), staging.end(), uint8_t(0));
        const size_t row_bytes = size_t(img.crop_w) * 4;
        for (uint32_t y = 0; y < img.crop_h; ++y)
            std::memcpy(&staging[((size_t(y) + 1 + img.crop_y) * slot_w + 1 + img.crop_x) * 4],
                        &img.rgba[size_t(y) * row_bytes], row_bytes);
        gl.glActiveTexture(GL_TEXTURE0);
        gl.glBindTexture(GL_TEXTURE_2D_ARRAY, tex_views);
        gl.glTexSubImage3D(GL_TEXTURE_2D_ARRAY, 0, 0, 0, slot, GLsizei(slot_w), GLsizei(slot_h), 1, GL_RGBA,
                           GL_UNSIGNED_BYTE, staging.data());
        float rows[kRowTexels * 4] = {};
        keyTextureRows(cam, 0, 0, slot_w, slot_h, rows);
        if (!img.depth.empty() && img.depth.size() == size_t(img.crop_w) * img.crop_h) {
            if (tex_depths) uploadDepth(img, cam, slot, &rows[12]);
            else if (!logged_stray_depth) {
                logged_stray_depth = true;
                host.log(IBVR_LOG_INFO, asset->name + ": key view " + std::to_string(view) +
                                            " has a depth plane but the asset's first key view has none: "
                                            "such views are drawn without depth correction");
            }
        }
        gl.glActiveTexture(GL_TEXTURE1);
        gl.glBindTexture(GL_TEXTURE_2D, tex_rows);
        gl.glTexSubImage2D(GL_TEXTURE_2D, 0, GLint((uint32_t(slot) % kSlotsPerRow) * kRowTexels),
                           GLint(uint32_t(slot) / kSlotsPerRow), GLsizei(kRowTexels), 1, GL_RGBA, GL_FLOAT, rows);
        if (!slot_rows.empty()) std::memcpy(&slot_rows[size_t(slot) * kRowTexels * 4], rows, sizeof(rows));
        return true;
    }

    // Uploads the depth plane of `img` into depth slot `slot` at the colour slot's texel layout, as
    // codes (depth - lo) / scale in (0, 1] (R16F: half the memory of R32F, 2^-11 of the view's
    // depth range), and writes the code row ((N, -N.eye) - (0, 0, 0, lo)) / scale to `code_row`.
    // Texels without depth (transparent, outside the crop, the border) take the code of the content
    // nearest to them (fillEmptyDepthCodes). Leaves the code row zero (no correction) when the plane
    // holds no depth. lo lies a little below the nearest depth so that every depth gets a code well
    // above 0 and a normal half.
    void uploadDepth(const formats::KeyViewImage& img, const formats::Camera& cam, int32_t slot, float code_row[4]) {
        float near_z = 0, far_z = 0;
        if (!formats::keyViewDepthRange(img.depth, &near_z, &far_z)) return;
        const double span = std::max(double(far_z) - near_z, 1e-3 * double(far_z));
        const double lo = double(near_z) - span / 1024, scale = double(far_z) - lo;
        std::fill(depth_staging.begin(), depth_staging.end(), uint16_t(0));
        for (uint32_t y = 0; y < img.crop_h; ++y)
            for (uint32_t x = 0; x < img.crop_w; ++x) {
                const float z = img.depth[size_t(y) * img.crop_w + x];
                if (!(z > 0 && std::isfinite(z))) continue;
                const double code = std::clamp((double(z) - lo) / scale, 1.0 / 2048, 1.0);
                depth_staging[(size_t(y) + 1 + img.crop_y) * slot_w + 1 + img.crop_x + x] = halfOf(float(code));
            }
        fillEmptyDepthCodes(depth_staging.data(), slot_w, slot_h, fill_scratch.data());
        gl.glActiveTexture(GL_TEXTURE2);
        gl.glBindTexture(GL_TEXTURE_2D_ARRAY, tex_depths);
        gl.glPixelStorei(GL_UNPACK_ALIGNMENT, 2);
        gl.glTexSubImage3D(GL_TEXTURE_2D_ARRAY, 0, 0, 0, slot, GLsizei(slot_w), GLsizei(slot_h), 1, GL_RED,
                           GL_HALF_FLOAT, depth_staging.data());
        gl.glPixelStorei(GL_UNPACK_ALIGNMENT, 4);
        float depth_row[4];
        if (!keyDepthRow(cam, depth_row)) return;  // cameras are validated at open
        for (int i = 0; i < 4; ++i) code_row[i] = float((double(depth_row[i]) - (i == 3 ? lo : 0.0)) / scale);
    }

    // The per-frame part of the rows texture for `eye` (see kSlotsPerRow), for every resident slot.
    void uploadEyeTexels(const Eye& eye) {
        const double e[4] = {eye.ortho ? eye.to_viewer[0] : eye.pos[0], eye.ortho ? eye.to_viewer[1] : eye.pos[1],
                             eye.ortho ? eye.to_viewer[2] : eye.pos[2], eye.ortho ? 0.0 : 1.0};
        std::fill(eye_texels.begin(), eye_texels.end(), 0.0f);
        for (uint32_t slot = 0; slot < slots.slotCount(); ++slot) {
            if (slots.viewOf(slot) == SlotCache::kNone) continue;
            const float* r = &slot_rows[size_t(slot) * kRowTexels * 4];
            for (uint32_t k = 0; k < kRowTexels; ++k)
                eye_texels[size_t(slot) * 4 + k] = float(double(r[k * 4]) * e[0] + double(r[k * 4 + 1]) * e[1] +
                                                         double(r[k * 4 + 2]) * e[2] + double(r[k * 4 + 3]) * e[3]);
        }
        const uint32_t per_row = std::min<uint32_t>(std::max<uint32_t>(slots.slotCount(), 1), kSlotsPerRow);
        gl.glActiveTexture(GL_TEXTURE1);
        gl.glBindTexture(GL_TEXTURE_2D, tex_rows);
        gl.glTexSubImage2D(GL_TEXTURE_2D, 0, 0, GLint(rows_per_part), GLsizei(per_row), GLsizei(rows_per_part), GL_RGBA,
                           GL_FLOAT, eye_texels.data());
    }

    // Loads `view` into a free or least recently used slot. Returns the slot, or kNone when every
    // slot is in use this frame or the view failed (then it is excluded from now on).
    int32_t load(uint32_t view, bool* failed) {
        int32_t evicted;
        const int32_t s = slots.acquire(view, frame, &evicted);
        if (s == SlotCache::kNone) return s;
        ++stats.uploads;
        if (!upload(view, s)) {
            slots.release(view);
            excluded[view] = 1;
            ++stats.failed_views;
            *failed = true;
            return SlotCache::kNone;
        }
        return s;
    }

    int32_t nearestResidentSlot(uint32_t view) const {
        int32_t best = SlotCache::kNone;
        float best_angle = 0;
        for (uint32_t s = 0; s < slots.slotCount(); ++s) {
            const int32_t v = slots.viewOf(s);
            if (v == SlotCache::kNone || excluded[size_t(v)]) continue;
            const float a = selector.centreAngle(view, uint32_t(v));
            if (best == SlotCache::kNone || a < best_angle) {
                best = int32_t(s);
                best_angle = a;
            }
        }
        return best;
    }

    // Steps 3 and 4 for the triangles in `drawn`. Returns true when a view failed and the selection
    // must be redone without it.
    bool selectAndMakeResident() {
        ++stamp;
        const formats::ProxyMesh& proxy = reader().proxy();
        const formats::Visibility& vis = reader().visibility();
        const uint32_t k = selector.params().k;
        const size_t nd = drawn.size();
        tri_views.resize(nd * kMaxViewsPerTriangle);
        tri_weights.resize(nd * 3 * kMaxViewsPerTriangle);
        tri_count.resize(nd);
        needed.clear();
        for (size_t t = 0; t < nd; ++t) {
            const uint32_t tri = drawn[t];
            uint32_t* views = &tri_views[t * kMaxViewsPerTriangle];
            float* w = &tri_weights[t * 3 * kMaxViewsPerTriangle];
            std::fill(w, w + 3 * kMaxViewsPerTriangle, 0.0f);
            uint32_t count = 0;
            for (uint32_t c = 0; c < 3; ++c) {
                const uint32_t v = proxy.indices[size_t(tri) * 3 + c];
                if (v_stamp[v] != stamp) {
                    v_stamp[v] = stamp;
                    v_count[v] = uint8_t(selector.select(&proxy.positions[size_t(v) * 3],
                                                         &vis.bits[size_t(v) * vis.words_per_vertex], excluded.data(),
                                                         &v_views[size_t(v) * kMaxViewsPerVertex],
                                                         &v_weights[size_t(v) * kMaxViewsPerVertex]));
                }
                for (uint32_t j = 0; j < v_count[v] && j < k; ++j) {
                    const uint32_t view = v_views[size_t(v) * kMaxViewsPerVertex + j];
                    uint32_t pos = 0;
                    while (pos < count && views[pos] != view) ++pos;
                    if (pos == count) views[count++] = view;
                    const float wt = v_weights[size_t(v) * kMaxViewsPerVertex + j];
                    w[c * kMaxViewsPerTriangle + pos] = wt;
                    if (importance_stamp[view] != stamp) {
                        importance_stamp[view] = stamp;
                        importance[view] = 0;
                        needed.push_back(view);
                    }
                    importance[view] += wt;
                }
            }
            tri_count[t] = uint8_t(count);
        }

        // Residency. Touch what is resident first so that loading never evicts a view this frame uses.
        std::sort(needed.begin(), needed.end(), [&](uint32_t a, uint32_t b) {
            return importance[a] > importance[b] || (importance[a] == importance[b] && a < b);
        });
        for (uint32_t view : needed) {
            view_slot[view] = slots.slotOf(view);
            if (view_slot[view] != SlotCache::kNone) slots.touch(view, frame);
        }
        bool failed = false;
        for (uint32_t view : needed) {
            if (view_slot[view] != SlotCache::kNone) continue;
            const bool over_budget = max_uploads > 0 && stats.uploads >= max_uploads;
            if (over_budget && nearestResidentSlot(view) != SlotCache::kNone) continue;  // fallback below
            view_slot[view] = load(view, &failed);
            if (view_slot[view] == SlotCache::kNone && !failed && !logged_slot_shortage) {
                logged_slot_shortage = true;
                host.log(IBVR_LOG_WARNING, asset->name + ": a frame needs more key views than the " +
                                               std::to_string(slots.slotCount()) +
                                               " slots the texture cap allows; the rest use the nearest resident views");
            }
        }
        if (failed) return true;
        for (uint32_t view : needed) {
            if (view_slot[view] != SlotCache::kNone) continue;
            view_slot[view] = nearestResidentSlot(view);
            if (view_slot[view] != SlotCache::kNone) {
                ++stats.fallbacks;
                slots.touch(uint32_t(slots.viewOf(uint32_t(view_slot[view]))), frame);
            }
        }
        return false;
    }

    void prefetchViews() {
        if (prefetch <= 0) return;
        int32_t done = 0;
        bool failed = false;
        for (uint32_t view : selector.frameOrder()) {
            if (done >= prefetch || !slots.hasFreeOrEvictable(frame)) break;
            if (excluded[view] || slots.slotOf(view) != SlotCache::kNone) continue;
            if (load(view, &failed) != SlotCache::kNone) ++done;
        }
    }

    ibvr_result draw(const ibvr_view& view);
};

namespace {

void multiply4(const float a[16], const float b[16], float out[16]) {
    for (int c = 0; c < 4; ++c)
        for (int r = 0; r < 4; ++r) {
            double s = 0;
            for (int k = 0; k < 4; ++k) s += double(a[k * 4 + r]) * double(b[c * 4 + k]);
            out[c * 4 + r] = float(s);
        }
}

} // namespace

ibvr_result ibvr_renderer::draw(const ibvr_view& v) {
    Eye eye;
    if (!eyeFromMatrices(v.view, v.projection, &eye))
        return host.fail(IBVR_ERROR_INVALID_ARGUMENT, "ibvr_renderer_draw: view: singular view or projection matrix", nullptr);
    ++frame;
    const uint32_t failed_before = stats.failed_views;
    stats = ibvr_frame_stats{};
    stats.failed_views = failed_before;
    stats.slot_count = slots.slotCount();
    stats.texture_bytes = asset->slotBytes() * slots.slotCount();
    const formats::ProxyMesh& proxy = reader().proxy();
    if (proxy.triangleCount() == 0 || reader().cameras().empty()) {
        stats.resident_views = slots.residentCount();
        return IBVR_SUCCESS;
    }

    // 2. Back-to-front front-facing triangles.
    const double eye_h[4] = {eye.ortho ? eye.to_viewer[0] : eye.pos[0], eye.ortho ? eye.to_viewer[1] : eye.pos[1],
                             eye.ortho ? eye.to_viewer[2] : eye.pos[2], eye.ortho ? 0.0 : 1.0};
    const auto& bsp = reader().bsp();
    drawn.clear();
    auto addTriangle = [&](uint32_t t) {
        const float* pl = &tri_planes[size_t(t) * 4];
        if (double(pl[0]) * eye_h[0] + double(pl[1]) * eye_h[1] + double(pl[2]) * eye_h[2] + double(pl[3]) * eye_h[3] > 0)
            drawn.push_back(t);
    };
    if (bsp.empty()) {
        for (uint32_t t = 0; t < proxy.triangleCount(); ++t) addTriangle(t);
    } else {
        if (!bspBackToFront(bsp, eye_h, &node_order, &bsp_stack, &bsp_seen) && !logged_bsp_problem) {
            logged_bsp_problem = true;
            host.log(IBVR_LOG_WARNING, asset->name + ": bsp: the tree has a cycle or shared subtree; "
                                                     "nodes reached twice are drawn once");
        }
        for (uint32_t n : node_order) {
            const formats::BspNode& node = bsp[n];
            for (uint32_t t = node.first_triangle; t < node.first_triangle + node.triangle_count; ++t) addTriangle(t);
        }
    }

    const bool set_viewport = v.viewport[2] > 0 && v.viewport[3] > 0;
    {
    // Restores the host's state however this scope is left (an exception from an allocation included).
    struct StateGuard {
        const GlApi& gl;
        SavedGlState saved;
        bool viewport_changed = false;
        ~StateGuard() { restoreDrawState(gl, saved, viewport_changed); }
    } guard{gl, {}};
    saveDrawState(gl, &guard.saved);
    gl.glBindBuffer(GL_PIXEL_UNPACK_BUFFER, 0);
    for (GLenum p : kUnpackParams) gl.glPixelStorei(p, p == GL_UNPACK_ALIGNMENT ? 4 : 0);

    // 3 + 4. Selection and residency; a view failing while streaming is excluded and the
    // selection redone, so the frame uses the remaining views exactly as if it had never existed.
    selector.beginFrame(eye);
    for (uint32_t attempt = 0; attempt < kMaxSelectionAttempts; ++attempt)
        if (!selectAndMakeResident()) break;
    prefetchViews();

    // 5. Corners.
    // Nearest layer: front to back (the reverse of the BSP order), so the depth test rejects early.
    // Each bucket's corners are one contiguous run, drawn by its program (nearest layer: the depth
    // test makes the result independent of the order between runs). All layers blend back to front,
    // so there every triangle goes into the last bucket, in BSP order.
    const bool all_layers = (v.flags & IBVR_DRAW_ALL_LAYERS) != 0;
    size_t run_start[kBucketCount + 1] = {};
    tri_bucket.resize(drawn.size());
    for (size_t t = 0; t < drawn.size(); ++t) {
        const uint32_t count = tri_count[t];
        bool any = false;
        for (uint32_t j = 0; j < count; ++j) {
            const uint32_t view = tri_views[t * kMaxViewsPerTriangle + j];
            if (view_slot[view] == SlotCache::kNone) continue;
            any = true;
            if (used_frame[view] != frame) {
                used_frame[view] = frame;
                ++stats.views_used;
            }
        }
        tri_bucket[t] = uint8_t(!any ? kBucketCount : all_layers ? kBucketCount - 1 : bucketOf(count));
        if (any) run_start[tri_bucket[t] + 1] += 3;
    }
    for (uint32_t b = 0; b < kBucketCount; ++b) run_start[b + 1] += run_start[b];
    const size_t nc = run_start[kBucketCount];
    corners.resize(nc);
    size_t run_end[kBucketCount];
    std::memcpy(run_end, run_start, sizeof(run_end));
    for (size_t q = 0; q < drawn.size(); ++q) {
        const size_t t = all_layers ? q : drawn.size() - 1 - q;
        if (tri_bucket[t] == kBucketCount) continue;
        const uint32_t count = tri_count[t];
        Corner proto{};
        proto.count = uint16_t(count);
        for (uint32_t j = 0; j < count; ++j) {
            const int32_t s = view_slot[tri_views[t * kMaxViewsPerTriangle + j]];
            proto.slot[j] = s == SlotCache::kNone ? 0 : uint16_t(s);
        }
        for (uint32_t c = 0; c < 3; ++c) {
            Corner& out = corners[run_end[tri_bucket[t]]++];
            out = proto;
            const uint32_t vi = proxy.indices[size_t(drawn[t]) * 3 + c];
            std::memcpy(out.pos, &proxy.positions[size_t(vi) * 3], sizeof(out.pos));
            for (uint32_t j = 0; j < count; ++j) {
                const uint32_t view = tri_views[t * kMaxViewsPerTriangle + j];
                out.weight[j] = view_slot[view] == SlotCache::kNone ? 0.0f
                                                                     : tri_weights[(t * 3 + c) * kMaxViewsPerTriangle + j];
            }
        }
    }
    stats.triangles_drawn = uint32_t(nc / 3);
    stats.resident_views = slots.residentCount();

    int32_t vp[4] = {guard.saved.viewport[0], guard.saved.viewport[1], guard.saved.viewport[2], guard.saved.viewport[3]};
    if (set_viewport) std::memcpy(vp, v.viewport, sizeof(vp));
    if (nc > 0 && (all_layers || (vp[2] > 0 && vp[3] > 0))) {  // else nothing to draw, or to draw into
        guard.viewport_changed = true;
        float mvp[16];
        multiply4(v.projection, v.view, mvp);
        if (!all_layers) {
            const std::string err = ensureTarget(vp[2], vp[3]);
            if (!err.empty()) return host.fail(IBVR_ERROR_GL, "ibvr_renderer_draw: " + err, nullptr);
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
        const bool depth_corrected = tex_depths && !(v.flags & IBVR_DRAW_NO_DEPTH_CORRECTION);
        const DrawProgram* kind = depth_corrected ? depth_programs : programs;
        if (depth_corrected) {
            uploadEyeTexels(eye);
            gl.glActiveTexture(GL_TEXTURE2);
            gl.glBindTexture(GL_TEXTURE_2D_ARRAY, tex_depths);
            gl.glBindSampler(2, 0);
        }
        // One run of corners with its bucket's program. Uniforms are per program; those that do
        // not change between frames were set once (setConstantUniforms).
        auto drawRun = [&](uint32_t b) {
            if (run_start[b + 1] == run_start[b]) return;
            const DrawProgram& pr = kind[b];
            gl.glUseProgram(pr.id);
            gl.glUniformMatrix4fv(pr.mvp, 1, GL_FALSE, mvp);
            if (depth_corrected) {
                if (eye.ortho) gl.glUniform4f(pr.eye, eye.to_viewer[0], eye.to_viewer[1], eye.to_viewer[2], 0.0f);
                else gl.glUniform4f(pr.eye, eye.pos[0], eye.pos[1], eye.pos[2], 1.0f);
            }
            gl.glDrawArrays(GL_TRIANGLES, GLint(run_start[b]), GLsizei(run_start[b + 1] - run_start[b]));
        };
        gl.glActiveTexture(GL_TEXTURE0);
        gl.glBindTexture(GL_TEXTURE_2D_ARRAY, tex_views);
        gl.glBindSampler(0, 0);
        gl.glActiveTexture(GL_TEXTURE1);
        gl.glBindTexture(GL_TEXTURE_2D, tex_rows);
        gl.glBindSampler(1, 0);
        gl.glBindVertexArray(vao);
        gl.glBindBuffer(GL_ARRAY_BUFFER, vbo);
        gl.glBufferData(GL_ARRAY_BUFFER, GLsizeiptr(nc * sizeof(Corner)), corners.data(), GL_STREAM_DRAW);
        gl.glBlendFuncSeparate(GL_ONE, GL_ONE_MINUS_SRC_ALPHA, GL_ONE, GL_ONE_MINUS_SRC_ALPHA);
        gl.glBlendEquationSeparate(GL_FUNC_ADD, GL_FUNC_ADD);
        gl.glDisable(GL_CULL_FACE);
        gl.glDisable(GL_SAMPLE_ALPHA_TO_COVERAGE);
        auto hostDepthState = [&] {
            if (v.flags & IBVR_DRAW_NO_DEPTH_TEST) {
                gl.glDisable(GL_DEPTH_TEST);
            } else {
                gl.glEnable(GL_DEPTH_TEST);
                gl.glDepthFunc(GL_LEQUAL);
            }
            gl.glDepthMask((v.flags & IBVR_DRAW_DEPTH_WRITE) ? GL_TRUE : GL_FALSE);
        };
        if (all_layers) {
            gl.glEnable(GL_BLEND);
            hostDepthState();
            drawRun(kBucketCount - 1);
        } else {
            gl.glDisable(GL_BLEND);
            gl.glEnable(GL_DEPTH_TEST);
            gl.glDepthFunc(GL_LESS);
            for (uint32_t b = 0; b < kBucketCount; ++b) drawRun(b);
            // Composite over the host's framebuffer with the host's scissor, stencil and mask.
            restoreTargetState(gl, guard.saved);
            gl.glViewport(vp[0], vp[1], vp[2], vp[3]);
            gl.glEnable(GL_BLEND);
            hostDepthState();
            gl.glUseProgram(composite_program);
            gl.glUniform1i(loc_color, 0);
            gl.glUniform1i(loc_depth, 1);
            gl.glUniform2i(loc_origin, vp[0], vp[1]);
            gl.glActiveTexture(GL_TEXTURE0);
            gl.glBindTexture(GL_TEXTURE_2D, target_color);
            gl.glActiveTexture(GL_TEXTURE1);
            gl.glBindTexture(GL_TEXTURE_2D, target_depth);
            gl.glBindVertexArray(composite_vao);
            gl.glDrawArrays(GL_TRIANGLES, 0, 3);
        }
    }
    }
    const GLenum err = gl.glGetError();
    if (err != GL_NO_ERROR)
        return host.fail(IBVR_ERROR_GL, "ibvr_renderer_draw: GL error 0x" + [&] {
            char b[16];
            std::snprintf(b, sizeof(b), "%04x", unsigned(err));
            return std::string(b);
        }(), nullptr);
    return IBVR_SUCCESS;
}

namespace {

ibvr_result createRenderer(ibvr_renderer* r, ibvr_asset* asset, const ibvr_renderer_create_info& info,
                           ibvr_error* out_error) {
    Host& host = r->host;
    r->asset = asset;
    std::string missing;
    if (!loadGlApi(info.get_proc_address, &r->gl, &missing)) {
        r->gl = GlApi{};  // nothing was created; the destructor must not call GL
        return host.fail(IBVR_ERROR_GL, "ibvr_renderer_create: get_proc_address: " + missing + " not found", out_error);
    }
    const GlApi& gl = r->gl;
    const char* version = reinterpret_cast<const char*>(gl.glGetString(GL_VERSION));
    if (!version) {
        r->gl = GlApi{};
        return host.fail(IBVR_ERROR_GL, "ibvr_renderer_create: no current GL context (glGetString(GL_VERSION) is NULL)",
                         out_error);
    }
    r->gles = std::strncmp(version, "OpenGL ES", 9) == 0;
    {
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
    }
    r->max_uploads = info.max_uploads_per_draw;
    r->prefetch = info.prefetch_per_draw == 0 ? kDefaultPrefetch : std::max(info.prefetch_per_draw, 0);

    const formats::AssetReader& rd = asset->reader;
    const uint32_t view_count = uint32_t(rd.cameras().size());
    const formats::ProxyMesh& proxy = rd.proxy();
    std::vector<KeyCamera> cams(view_count);
    for (uint32_t i = 0; i < view_count; ++i) makeKeyCamera(rd.cameras()[i], &cams[i]);  // validated at open
    UlrParams params;
    params.k = info.views_per_vertex == 0 ? 3u : std::clamp<uint32_t>(info.views_per_vertex, 1, kMaxViewsPerVertex);
    params.resolution_weight = info.resolution_weight == 0 ? 0.1f : std::max(info.resolution_weight, 0.0f);
    const float centre[3] = {(asset->bounds_min[0] + asset->bounds_max[0]) / 2,
                             (asset->bounds_min[1] + asset->bounds_max[1]) / 2,
                             (asset->bounds_min[2] + asset->bounds_max[2]) / 2};
    r->selector.init(std::move(cams), centre, params);

    const uint32_t nv = proxy.vertexCount(), nt = proxy.triangleCount();
    r->excluded.assign(view_count, 0);
    r->importance.assign(view_count, 0.0f);
    r->importance_stamp.assign(view_count, 0);
    r->used_frame.assign(view_count, 0);
    r->view_slot.assign(view_count, SlotCache::kNone);
    r->v_stamp.assign(nv, 0);
    r->v_count.assign(nv, 0);
    r->v_views.assign(size_t(nv) * kMaxViewsPerVertex, 0);
    r->v_weights.assign(size_t(nv) * kMaxViewsPerVertex, 0.0f);
    r->tri_planes.resize(size_t(nt) * 4);
    for (uint32_t t = 0; t < nt; ++t) {
        const float* a = &proxy.positions[size_t(proxy.indices[size_t(t) * 3 + 0]) * 3];
        const float* b = &proxy.positions[size_t(proxy.indices[size_t(t) * 3 + 1]) * 3];
        const float* c = &proxy.positions[size_t(proxy.indices[size_t(t) * 3 + 2]) * 3];
        const double e1[3] = {double(b[0]) - a[0], double(b[1]) - a[1], double(b[2]) - a[2]};
        const double e2[3] = {double(c[0]) - a[0], double(c[1]) - a[1], double(c[2]) - a[2]};
        const double n[3] = {e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2], e1[0] * e2[1] - e1[1] * e2[0]};
        float* pl = &r->tri_planes[size_t(t) * 4];
        for (int i = 0; i < 3; ++i) pl[i] = float(n[i]);
        pl[3] = float(-(n[0] * a[0] + n[1] * a[1] + n[2] * a[2]));
    }

    // Slots.
    GLint max_layers = 0, max_size = 0;
    gl.glGetIntegerv(GL_MAX_ARRAY_TEXTURE_LAYERS, &max_layers);
    gl.glGetIntegerv(GL_MAX_TEXTURE_SIZE, &max_size);
    r->slot_w = asset->slotWidth();
    r->slot_h = asset->slotHeight();
    if (view_count > 0 && (r->slot_w > uint32_t(max_size) || r->slot_h > uint32_t(max_size)))
        return host.fail(IBVR_ERROR_LIMIT,
                         asset->name + ": key views: " + std::to_string(asset->max_view_width) + "x" +
                             std::to_string(asset->max_view_height) + " exceeds GL_MAX_TEXTURE_SIZE " +
                             std::to_string(max_size),
                         out_error);
    uint64_t slot_count = view_count;
    if (info.texture_memory_cap > 0 && view_count > 0)
        slot_count = std::clamp<uint64_t>(info.texture_memory_cap / asset->slotBytes(), 1, view_count);
    slot_count = std::min<uint64_t>(slot_count, uint64_t(std::max(max_layers, 1)));
    slot_count = std::min<uint64_t>(slot_count, 0xffffu);  // slot ids travel as uint16
    if (view_count == 0) slot_count = 0;
    if (slot_count < view_count)
        host.log(IBVR_LOG_INFO, asset->name + ": " + std::to_string(slot_count) + " key-view slots for " +
                                    std::to_string(view_count) + " views: streaming");
    r->slots.reset(uint32_t(slot_count), view_count);
    r->staging.resize(size_t(asset->colorSlotBytes()));
    if (asset->depth_planes) {
        r->depth_staging.resize(size_t(asset->depthSlotBytes() / 2));
        r->fill_scratch.resize(r->depth_staging.size());
        r->slot_rows.assign(size_t(slot_count) * kRowTexels * 4, 0.0f);
        r->eye_texels.assign(size_t((slot_count + kSlotsPerRow - 1) / kSlotsPerRow) * kSlotsPerRow * 4, 0.0f);
    }

    SavedGlState saved;
    saveBindings(gl, &saved);
    while (gl.glGetError() != GL_NO_ERROR) {
    }
    std::string err = r->buildProgram();
    if (err.empty()) {
        gl.glGenVertexArrays(1, &r->vao);
        gl.glGenBuffers(1, &r->vbo);
        gl.glBindVertexArray(r->vao);
        gl.glBindBuffer(GL_ARRAY_BUFFER, r->vbo);
        const GLsizei stride = sizeof(Corner);
        auto offset = [](size_t bytes) { return reinterpret_cast<const void*>(bytes); };
        for (GLuint loc = 0; loc < 8; ++loc) gl.glEnableVertexAttribArray(loc);
        gl.glVertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, stride, offset(offsetof(Corner, pos)));
        gl.glVertexAttribPointer(1, 4, GL_FLOAT, GL_FALSE, stride, offset(offsetof(Corner, weight)));
        gl.glVertexAttribPointer(2, 4, GL_FLOAT, GL_FALSE, stride, offset(offsetof(Corner, weight) + 16));
        gl.glVertexAttribPointer(3, 1, GL_FLOAT, GL_FALSE, stride, offset(offsetof(Corner, weight) + 32));
        gl.glVertexAttribIPointer(4, 4, GL_UNSIGNED_SHORT, stride, offset(offsetof(Corner, slot)));
        gl.glVertexAttribIPointer(5, 4, GL_UNSIGNED_SHORT, stride, offset(offsetof(Corner, slot) + 8));
        gl.glVertexAttribIPointer(6, 1, GL_UNSIGNED_SHORT, stride, offset(offsetof(Corner, slot) + 16));
        gl.glVertexAttribIPointer(7, 1, GL_UNSIGNED_SHORT, stride, offset(offsetof(Corner, count)));

        const GLsizei layers = GLsizei(std::max<uint64_t>(slot_count, 1));
        // One slot array (key views, or their depth planes) on texture unit `unit`.
        auto slotArray = [&](GLenum unit, GLuint* tex, GLint filter, GLenum internal, GLenum format, GLenum type) {
            gl.glActiveTexture(unit);
            gl.glGenTextures(1, tex);
            gl.glBindTexture(GL_TEXTURE_2D_ARRAY, *tex);
            gl.glTexParameteri(GL_TEXTURE_2D_ARRAY, GL_TEXTURE_MIN_FILTER, filter);
            gl.glTexParameteri(GL_TEXTURE_2D_ARRAY, GL_TEXTURE_MAG_FILTER, filter);
            gl.glTexParameteri(GL_TEXTURE_2D_ARRAY, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
            gl.glTexParameteri(GL_TEXTURE_2D_ARRAY, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
            gl.glTexParameteri(GL_TEXTURE_2D_ARRAY, GL_TEXTURE_BASE_LEVEL, 0);
            gl.glTexParameteri(GL_TEXTURE_2D_ARRAY, GL_TEXTURE_MAX_LEVEL, 0);
            gl.glTexImage3D(GL_TEXTURE_2D_ARRAY, 0, GLint(internal), GLsizei(std::max(r->slot_w, 1u)),
                            GLsizei(std::max(r->slot_h, 1u)), layers, 0, format, type, nullptr);
        };
        slotArray(GL_TEXTURE0, &r->tex_views, GL_LINEAR, GL_RGBA8, GL_RGBA, GL_UNSIGNED_BYTE);

        gl.glActiveTexture(GL_TEXTURE1);
        gl.glGenTextures(1, &r->tex_rows);
        gl.glBindTexture(GL_TEXTURE_2D, r->tex_rows);
        gl.glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
        gl.glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
        gl.glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAX_LEVEL, 0);
        const uint32_t per_row = std::min<uint32_t>(std::max<uint32_t>(uint32_t(layers), 1), kSlotsPerRow);
        r->rows_per_part = std::max((uint32_t(layers) + kSlotsPerRow - 1) / kSlotsPerRow, 1u);
        gl.glTexImage2D(GL_TEXTURE_2D, 0, GL_RGBA32F, GLsizei(per_row * kRowTexels),
                        GLsizei(r->rows_per_part * (asset->depth_planes ? 2 : 1)), 0, GL_RGBA, GL_FLOAT, nullptr);

        if (asset->depth_planes) {
            // Depth codes: NEAREST (a filtered code would blend a near and a far surface into a
            // depth where neither lies); the zero border and CLAMP_TO_EDGE read "none" outside.
            slotArray(GL_TEXTURE2, &r->tex_depths, GL_NEAREST, GL_R16F, GL_RED, GL_HALF_FLOAT);
        }
        r->setConstantUniforms();
        const GLenum e = gl.glGetError();
        if (e == GL_OUT_OF_MEMORY)
            err = "key-view texture array of " + std::to_string(uint64_t(layers) * asset->slotBytes()) +
                  " bytes: GL_OUT_OF_MEMORY";
        else if (e != GL_NO_ERROR)
            err = "GL error 0x" + std::to_string(unsigned(e)) + " while creating resources";
    }
    restoreBindings(gl, saved);
    if (!err.empty()) return host.fail(IBVR_ERROR_GL, "ibvr_renderer_create: " + err, out_error);
    return IBVR_SUCCESS;
}

} // namespace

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
    const ibvr_renderer_create_info info = info_in ? *info_in : ibvr_renderer_create_info{};
    if (!Host::validAllocator(info.allocator)) {
        Host::setError(out_error, "ibvr_renderer_create: allocator: alloc and free must both be set or both NULL");
        return IBVR_ERROR_INVALID_ARGUMENT;
    }
    Host host(info.allocator, info.log);
    ibvr_renderer* r = nullptr;
    try {
        r = host.create<ibvr_renderer>(host);
        if (!r) return host.fail(IBVR_ERROR_OUT_OF_MEMORY, "ibvr_renderer_create: out of memory", out_error);
        const ibvr_result res = createRenderer(r, asset, info, out_error);
        if (res != IBVR_SUCCESS) {
            host.destroy(r);
            return res;
        }
    } catch (const std::bad_alloc&) {
        host.destroy(r);
        return host.fail(IBVR_ERROR_OUT_OF_MEMORY, "ibvr_renderer_create: out of memory", out_error);
    }
    *out_renderer = r;
    return IBVR_SUCCESS;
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
    if (!renderer || !out_stats) return IBVR_ERROR_INVALID_ARGUMENT;
    *out_stats = renderer->stats;
    return IBVR_SUCCESS;
}

ibvr_result ibvr_renderer_get_used_views(const ibvr_renderer* renderer, uint32_t* out_views, uint32_t capacity,
                                         uint32_t* out_count) {
    if (!renderer || !out_count || (capacity > 0 && !out_views)) return IBVR_ERROR_INVALID_ARGUMENT;
    uint32_t count = 0;
    // used_frame[v] == frame marks the views counted in stats.views_used by the last draw.
    if (renderer->frame > 0) {
        for (size_t v = 0; v < renderer->used_frame.size(); ++v) {
            if (renderer->used_frame[v] != renderer->frame) continue;
            if (count < capacity) out_views[count] = uint32_t(v);
            ++count;
        }
    }
    *out_count = count;
    return IBVR_SUCCESS;
}

} // extern "C"
