// runtime/src/shaders.cpp: the GLSL of the light-field and composite passes, and how the programs
// are built from it (see shaders.h).
//
// The vertex shader projects each corner into each of its triangle's key views (3x4 rows per slot,
// fetched from the rows texture, residency.h); the interpolated homogeneous coordinates give an
// exact projective lookup per fragment; the fragment shader blends the premultiplied key-view
// samples and renormalises. Slot s's rows start at texel (s % 512 * 4, s / 512): the shaders spell
// out kSlotsPerRow and kRowTexels.
#include "shaders.h"

#include <cstdio>

namespace ibvr::runtime {
namespace {

const char* kVertexShader = R"GLSL(
uniform mat4 u_mvp;
uniform highp sampler2D u_rows;
layout(location = 0) in vec3 a_pos;
layout(location = 1) in vec4 a_w0;
layout(location = 2) in vec4 a_w1;
layout(location = 3) in vec4 a_w2;
layout(location = 4) in uvec4 a_s0;
layout(location = 5) in uvec4 a_s1;
layout(location = 6) in uvec4 a_s2;
layout(location = 7) in uint a_count;
out vec4 v_h[MAX_VIEWS];
flat out uvec4 v_s0;
flat out uvec4 v_s1;
flat out uvec4 v_s2;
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
    float w[12] = float[12](a_w0.x, a_w0.y, a_w0.z, a_w0.w, a_w1.x, a_w1.y, a_w1.z, a_w1.w, a_w2.x, a_w2.y, a_w2.z, a_w2.w);
    uint s[12] = uint[12](a_s0.x, a_s0.y, a_s0.z, a_s0.w, a_s1.x, a_s1.y, a_s1.z, a_s1.w, a_s2.x, a_s2.y, a_s2.z, a_s2.w);
    // Every view of the triangle is projected at every corner, also where the corner's weight of it
    // is 0 (a view fading out across the triangle): the fragment's key-image point is the
    // interpolation of all three corners' projections, so skipping one would pull the lookup
    // towards that corner.
    for (int i = 0; i < MAX_VIEWS; ++i) v_h[i] = vec4(i < int(a_count) ? project(s[i], p) : vec3(0.0), w[i]);
    v_count = int(a_count);
    v_s0 = a_s0;
    v_s1 = a_s1;
    v_s2 = a_s2;
}
)GLSL";

// The main() of both light-field fragment shaders, compiled after either: gather the views' slots,
// blend them (ADD_VIEWS), normalise, and clamp to a valid premultiplied colour (0 <= rgb <= a <= 1):
// fitted key views (signed texels) blend to values a little outside it beside edges. BEGIN_PIXEL
// is each shader's per-pixel set-up (it #defines it).
const char* kLightFieldMain = R"GLSL(
void main() {
    uint s[12] = uint[12](v_s0.x, v_s0.y, v_s0.z, v_s0.w, v_s1.x, v_s1.y, v_s1.z, v_s1.w, v_s2.x, v_s2.y, v_s2.z, v_s2.w);
    BEGIN_PIXEL
    acc = vec4(0.0);
    wsum = 0.0;
    ADD_VIEWS
    if (wsum <= 0.0) discard;
    vec4 c = acc / wsum;
    float a = clamp(c.a, 0.0, 1.0);
    o_color = vec4(clamp(c.rgb, vec3(0.0), vec3(a)), a);
}
)GLSL";

// What both light-field fragment shaders declare, and LOOKUP, compiled before either body.
const char* kFragmentPrelude = R"GLSL(
uniform highp sampler2DArray u_views;
in vec4 v_h[MAX_VIEWS];
flat in uvec4 v_s0;
flat in uvec4 v_s1;
flat in uvec4 v_s2;
flat in int v_count;
layout(location = 0) out vec4 o_color;
vec4 acc;
float wsum;
// LOOKUP(uv, layer): the key view at uv. Bilinear, or with CUBIC a Catmull-Rom bicubic in five
// bilinear taps: the middle two taps of each axis merged into one (their weights are both
// non-negative), the four corner taps of the 3 x 3 left out and the rest renormalised (the corners'
// weights sum to 0.25 fx (1 - fx) fy (1 - fy), at most 1/64; nine taps measured no better and 12 %
// slower, docs/benchmarks.md). The result is clamped back to a valid premultiplied colour
// (0 <= rgb <= a <= 1): the negative lobes may overshoot at edges. With MINIFY (a key texel smaller
// than a pixel) the mean of four bilinear taps u_footprint texels from uv along each axis of the key
// view: a box over the pixel's footprint there (the key and novel views see the surface from a few
// degrees apart, so its footprint is close to an axis-aligned square of u_footprint * 4 texels).
#if defined(MINIFY)
uniform float u_footprint;
vec4 lookupFootprint(vec2 uv, float layer) {
    vec2 d = vec2(u_footprint) / vec2(textureSize(u_views, 0).xy);
    return 0.25 * (texture(u_views, vec3(uv - d, layer)) + texture(u_views, vec3(uv + vec2(d.x, -d.y), layer)) +
                   texture(u_views, vec3(uv + vec2(-d.x, d.y), layer)) + texture(u_views, vec3(uv + d, layer)));
}
#define LOOKUP(uv, layer) lookupFootprint(uv, layer)
#elif defined(CUBIC)
vec4 lookupCubic(vec2 uv, float layer) {
    vec2 size = vec2(textureSize(u_views, 0).xy);
    vec2 p = uv * size;
    vec2 t1 = floor(p - 0.5) + 0.5;
    vec2 f = p - t1;
    vec2 w0 = f * (-0.5 + f * (1.0 - 0.5 * f));
    vec2 w1 = 1.0 + f * f * (-2.5 + 1.5 * f);
    vec2 w2 = f * (0.5 + f * (2.0 - 1.5 * f));
    vec2 w3 = f * f * (-0.5 + 0.5 * f);
    vec2 w12 = w1 + w2;
    vec2 c0 = (t1 - 1.0) / size, c3 = (t1 + 2.0) / size, c12 = (t1 + w2 / w12) / size;
    vec4 r = texture(u_views, vec3(c12.x, c0.y, layer)) * (w12.x * w0.y) +
             texture(u_views, vec3(c0.x, c12.y, layer)) * (w0.x * w12.y) +
             texture(u_views, vec3(c12.x, c12.y, layer)) * (w12.x * w12.y) +
             texture(u_views, vec3(c3.x, c12.y, layer)) * (w3.x * w12.y) +
             texture(u_views, vec3(c12.x, c3.y, layer)) * (w12.x * w3.y);
    r /= w12.x * w0.y + w0.x * w12.y + w12.x * w12.y + w3.x * w12.y + w12.x * w3.y;
    float a = clamp(r.a, 0.0, 1.0);
    return vec4(clamp(r.rgb, vec3(0.0), vec3(a)), a);
}
#define LOOKUP(uv, layer) lookupCubic(uv, layer)
#else
#define LOOKUP(uv, layer) texture(u_views, vec3(uv, layer))
#endif
)GLSL";

// ADD_VIEWS (buildDrawProgram) calls addView for views 0 .. MAX_VIEWS-1, view k under
// `if (v_count > k)`: a straight line of calls with constant indices rather than a loop. llvmpipe
// runs both sides of a branch under a mask, so the ifs skip nothing, but each bucket's program has
// about as many views as its triangles use, and unrolled by hand the depth-correcting shader's
// frame is faster (docs/benchmarks.md, "Programs by view count"): its loop body is too big for the
// compiler to unroll, and a loop that is not unrolled indexes v_h[] and s[] indirectly.
const char* kFragmentShader = R"GLSL(
void addView(vec4 h, uint slot) {
    // h.z <= 0: behind the key camera, the view has nothing to say about this fragment.
    if (h.w > 0.0 && h.z > 0.0) {
        acc += h.w * LOOKUP(h.xy / h.z, float(slot));
        wsum += h.w;
    }
}
#define BEGIN_PIXEL
)GLSL";

// kFragmentShader with depth-corrected lookups. Per view, the novel ray is X(t) = P + t * dir (t = 0
// at the proxy point P; dir = P - eye, or the viewing direction when orthographic); everything in
// the key views lies behind the proxy, so t >= 0. The key-image point and the expected depth code
// are affine in X, so both are their values at P (the interpolated v_h; the code row at P) plus t
// times their change along dir, which the per-frame eye texel gives. Each step reads the code the
// key-view texel under X holds and moves X to where the ray has that depth; the first step is the
// fixed-point step, later ones secant steps (exact for planar content, where fixed-point steps
// only converge geometrically; docs/benchmarks.md, "Depth-corrected lookups"). Texels that show nothing carry the
// depth of the content nearest to them (uploadDepth, depth_fill.h), so the walk crosses them; code 0
// (no depth) is then never read in a view that is walked, and stops the walk as a guard. A step
// behind the key camera stops it too. Views without a depth plane (zero code row) sample at P as
// kFragmentShader does. A walked view whose walk ends far from the depth it holds there (more than
// about DEPTH_RESIDUAL_CODES codes: it sees something else in front of the ray's content, or past
// it) has its weight scaled down by exp(-(residual / DEPTH_RESIDUAL_CODES)^2), at least 1e-4 so
// that where every view fails their blend keeps its proportions.
const char* kDepthFragmentShader = R"GLSL(
uniform highp sampler2D u_rows;
uniform highp sampler2DArray u_depths;
uniform vec4 u_eye;     // (eye, 1) perspective; (towards the viewer, 0) orthographic
uniform int u_eye_row;  // first texel row of the per-frame part of u_rows
uniform ivec2 u_slot_size;  // texels per slot of u_depths
in vec3 v_pos;
const int kIterations = DEPTH_ITERATIONS;
float dir_len;
vec2 size;
void addView(vec4 h, uint slot) {
    if (h.w > 0.0 && h.z > 0.0) {
        float layer = float(slot);
        vec3 q = h.xyz;
        float t = 0.0, cp = 0.0, dc = 0.0, wv = h.w;
        float code_end = -1.0;  // the code of the depth texel under q, once read there; -1: not read
        bool walked = false;
        vec4 crow = texelFetch(u_rows, ivec2(int(slot % 512u) * 4 + 3, int(slot / 512u)), 0);
        if (crow != vec4(0.0)) {
            vec4 pe = texelFetch(u_rows, ivec2(int(slot % 512u), u_eye_row + int(slot / 512u)), 0);
            cp = dot(crow, vec4(v_pos, 1.0));  // code of P
            dc = u_eye.w * cp - pe.w;          // code gained per unit t
            // Grazing rays (the key view sees the novel ray nearly end-on) are not walked.
            if (dc > 1e-3 * length(crow.xyz) * dir_len) {
                walked = true;
                vec3 qd = u_eye.w * h.xyz - pe.xyz;  // key-image point gained per unit t
                float t_prev = 0.0, g_prev = 0.0;
                for (int k = 0; k < kIterations; ++k) {
                    vec2 uv = q.xy / q.z;
                    float code = texture(u_depths, vec3(uv, layer)).r;
                    code_end = code;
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
                    bool same_texel = floor(q.xy / q.z * size) == floor(uv * size);
                    if (!same_texel) code_end = -1.0;
                    // A fixed-point step (t = g) that stays on the same nearest-filtered depth
                    // texel: the next step would read the same code and stay, so the walk is done.
                    // (After a secant step t != g, and the next step would still move to g.)
                    if (next == g && same_texel) break;
                }
            }
        }
        if (walked) {
            // Where the walk ended, the depth the view holds against the ray's: far apart, the
            // view did not find the ray's content and counts less (kDepthResidualCodes). Most
            // walks end on the texel they last read, so the code is at hand.
            float code = code_end >= 0.0 ? code_end : texture(u_depths, vec3(q.xy / q.z, layer)).r;
            if (code > 0.0) {
                float r = (code - (cp + dc * t)) * (255.0 / float(DEPTH_RESIDUAL_CODES));
                wv *= max(exp(-r * r), 1e-4);
            }
        }
        acc += wv * LOOKUP(q.xy / q.z, layer);
        wsum += wv;
    }
}
#define BEGIN_PIXEL dir_len = length(u_eye.w > 0.0 ? v_pos - u_eye.xyz : u_eye.xyz); size = vec2(u_slot_size);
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

}  // namespace

std::string compileShader(const GlApi& gl, bool gles, GLenum type, const char* defines, const char* body, GLuint* out,
                          const char* tail, const char* prelude) {
    const char* header =
        gles ? "#version 300 es\nprecision highp float;\nprecision highp int;\n" : "#version 330 core\n";
    const char* sources[5] = {header, defines, prelude, body, tail};
    GLuint s = gl.glCreateShader(type);
    if (!s) return "glCreateShader failed";
    gl.glShaderSource(s, 5, sources, nullptr);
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

std::string linkProgram(const GlApi& gl, bool gles, const char* defines, const char* vs_body, const char* fs_body,
                        GLuint* out, const char* fs_tail, const char* fs_prelude) {
    GLuint vs = 0, fs = 0;
    std::string err = compileShader(gl, gles, GL_VERTEX_SHADER, defines, vs_body, &vs);
    if (!err.empty()) return err;
    err = compileShader(gl, gles, GL_FRAGMENT_SHADER, defines, fs_body, &fs, fs_tail, fs_prelude);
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

std::string buildDrawProgram(const GlApi& gl, bool gles, bool depth_corrected, LookupFilter filter, uint32_t max_views,
                             DrawProgram* out) {
    // In a fixed buffer: creating a renderer allocates nothing outside the host's allocator.
    char defines[1024];
    int at = std::snprintf(defines, sizeof defines,
                           "#define MAX_VIEWS %u\n#define DEPTH_ITERATIONS %d\n#define DEPTH_RESIDUAL_CODES %d\n"
                           "#define ADD_VIEWS addView(v_h[0], s[0]);",
                           max_views, kDepthIterations, kDepthResidualCodes);
    for (uint32_t k = 1; k < max_views; ++k)
        at += std::snprintf(defines + at, sizeof defines - size_t(at), " if (v_count > %u) addView(v_h[%u], s[%u]);", k,
                            k, k);
    std::snprintf(defines + at, sizeof defines - size_t(at), "\n%s",
                  filter == LookupFilter::Cubic    ? "#define CUBIC\n"
                  : filter == LookupFilter::Minify ? "#define MINIFY\n"
                                                   : "");
    const char* fs = depth_corrected ? kDepthFragmentShader : kFragmentShader;
    std::string err = linkProgram(gl, gles, defines, kVertexShader, fs, &out->id, kLightFieldMain, kFragmentPrelude);
    if (!err.empty())
        return err + " (" + std::to_string(max_views) + "-view" +
               (filter == LookupFilter::Cubic    ? " bicubic"
                : filter == LookupFilter::Minify ? " footprint"
                                                 : "") +
               " program)";
    out->mvp = gl.glGetUniformLocation(out->id, "u_mvp");
    out->rows = gl.glGetUniformLocation(out->id, "u_rows");
    out->views = gl.glGetUniformLocation(out->id, "u_views");
    out->depths = gl.glGetUniformLocation(out->id, "u_depths");
    out->eye = gl.glGetUniformLocation(out->id, "u_eye");
    out->eye_row = gl.glGetUniformLocation(out->id, "u_eye_row");
    out->slot_size = gl.glGetUniformLocation(out->id, "u_slot_size");
    out->footprint = gl.glGetUniformLocation(out->id, "u_footprint");
    return {};
}

namespace {

// One light-field program per view bucket into plain[], and with `depth_planes` a depth-correcting
// one into depth[], looking the key views up with `filter`. Empty string on success.
std::string buildBuckets(const GlApi& gl, bool gles, bool depth_planes, LookupFilter filter, DrawProgram* plain,
                         DrawProgram* depth) {
    std::string err;
    for (uint32_t b = 0; b < kBucketCount && err.empty(); ++b) {
        err = buildDrawProgram(gl, gles, false, filter, kViewBuckets[b], &plain[b]);
        if (err.empty() && depth_planes) {
            err = buildDrawProgram(gl, gles, true, filter, kViewBuckets[b], &depth[b]);
            if (!err.empty()) err = "depth-correcting " + err;
        }
    }
    return err;
}

}  // namespace

std::string ProgramSet::build(const GlApi& gl, bool gles, bool depth_planes) {
    std::string err = buildBuckets(gl, gles, depth_planes, LookupFilter::Bilinear, plain, depth);
    if (!err.empty()) return err;
    err = linkProgram(gl, gles, "", kCompositeVertexShader, kCompositeFragmentShader, &composite);
    if (!err.empty()) return "composite " + err;
    loc_color = gl.glGetUniformLocation(composite, "u_color");
    loc_depth = gl.glGetUniformLocation(composite, "u_depth");
    loc_origin = gl.glGetUniformLocation(composite, "u_origin");
    gl.glGenVertexArrays(1, &composite_vao);
    return {};
}

std::string ProgramSet::buildCubic(const GlApi& gl, bool gles, bool depth_planes) {
    return buildBuckets(gl, gles, depth_planes, LookupFilter::Cubic, cubic_plain, cubic_depth);
}

std::string ProgramSet::buildMinify(const GlApi& gl, bool gles, bool depth_planes) {
    return buildBuckets(gl, gles, depth_planes, LookupFilter::Minify, minify_plain, minify_depth);
}

void ProgramSet::setConstantUniforms(const GlApi& gl, uint32_t rows_per_part, uint32_t slot_w, uint32_t slot_h) const {
    for (uint32_t b = 0; b < kBucketCount; ++b)
        for (const DrawProgram* pr :
             {&plain[b], &depth[b], &cubic_plain[b], &cubic_depth[b], &minify_plain[b], &minify_depth[b]}) {
            if (!pr->id) continue;
            gl.glUseProgram(pr->id);
            gl.glUniform1i(pr->views, 0);
            gl.glUniform1i(pr->rows, 1);
            gl.glUniform1i(pr->depths, 2);  // -1 (ignored) in the plain programs
            gl.glUniform1i(pr->eye_row, GLint(rows_per_part));
            gl.glUniform2i(pr->slot_size, GLint(slot_w), GLint(slot_h));
        }
}

void ProgramSet::release(const GlApi& gl) {
    for (uint32_t b = 0; b < kBucketCount; ++b) {
        for (const DrawProgram* pr :
             {&plain[b], &depth[b], &cubic_plain[b], &cubic_depth[b], &minify_plain[b], &minify_depth[b]})
            if (pr->id) gl.glDeleteProgram(pr->id);
    }
    if (composite) gl.glDeleteProgram(composite);
    if (composite_vao) gl.glDeleteVertexArrays(1, &composite_vao);
    *this = ProgramSet{};
}

}  // namespace ibvr::runtime
