// runtime/src/shaders.h: the renderer's GL programs: one light-field program per view bucket
// (plain lookups, and depth-corrected ones for assets with depth planes) and the composite pass of
// the nearest-layer target. The GLSL itself is in shaders.cpp.
#pragma once

#include "gl_api.h"
#include "view_buckets.h"

#include <cstdint>
#include <string>

namespace ibvr::runtime {

// Most search steps of the depth-corrected lookup (see kDepthFragmentShader in shaders.cpp): past
// 4 the images stop improving (docs/benchmarks.md, "Depth-corrected lookups, search steps"). A
// fragment leaves the search once a step stays on its depth texel, so most take fewer.
inline constexpr int kDepthIterations = 4;

// How far, in depth codes (255 over a key view's depth range), a depth-corrected lookup may land
// from the depth its key view holds there before that view counts less: its weight is multiplied
// by exp(-(residual / kDepthResidualCodes)^2). A walk that ends far from its view's depth did not
// find the ray's content in that view (the view sees something else in front of it, or past it:
// a disocclusion). 32 codes, an eighth of the depth range, scored best of 4, 16, 32 and 64 (64
// about as well) on the shared CT and MRI heads (docs/benchmarks.md, "Views whose walk fails").
inline constexpr int kDepthResidualCodes = 32;

// A light-field program and its uniforms (-1: the program has none of that name).
struct DrawProgram {
    GLuint id = 0;
    GLint mvp = -1, rows = -1, views = -1, depths = -1, eye = -1, eye_row = -1, slot_size = -1;
    GLint footprint = -1;  // the footprint programs' tap offset (u_footprint); -1 in the others
};

// How the light-field programs look the key views up: one bilinear tap, a Catmull-Rom bicubic
// (IBVR_DRAW_CUBIC), or four bilinear taps over a pixel's footprint where the key views are
// minified (kMinifyFrom).
enum class LookupFilter { Bilinear, Cubic, Minify };

// The footprint filter is drawn where a pixel covers more than kMinifyFrom key texels across (at
// the asset's centre), with its taps kFootprintTaps times that many texels from the point, the
// footprint counted up to kMaxFootprint texels (beyond it the four taps would leave gaps).
inline constexpr float kMinifyFrom = 1.25f;
inline constexpr float kFootprintTaps = 0.25f;
inline constexpr float kMaxFootprint = 4.0f;

// Compiles one shader of `type` from the version header of the context (gles: GLSL ES 3.00, else
// GLSL 3.30 core), `defines`, `prelude`, `body` and `tail`. Empty string on success, else the log.
std::string compileShader(const GlApi& gl, bool gles, GLenum type, const char* defines, const char* body, GLuint* out,
                          const char* tail = "", const char* prelude = "");

// Compiles and links a program from two shader bodies (the fragment one after `fs_prelude` and
// followed by `fs_tail`). Empty string on success, else the log.
std::string linkProgram(const GlApi& gl, bool gles, const char* defines, const char* vs_body, const char* fs_body,
                        GLuint* out, const char* fs_tail = "", const char* fs_prelude = "");

// The light-field program of `max_views` views (MAX_VIEWS), plain or depth-corrected, and its
// uniform locations. Empty string on success.
// `filter`: how it looks the key views up (LookupFilter).
std::string buildDrawProgram(const GlApi& gl, bool gles, bool depth_corrected, LookupFilter filter, uint32_t max_views,
                             DrawProgram* out);

// Every program a renderer draws with.
struct ProgramSet {
    DrawProgram plain[kBucketCount];  // plain lookups, by view bucket
    DrawProgram depth[kBucketCount];  // depth-corrected (assets with depth planes), by view bucket
    // The same with bicubic lookups (IBVR_DRAW_CUBIC), built by the first draw that asks for them
    // (buildCubic): a renderer that never does compiles none of them.
    DrawProgram cubic_plain[kBucketCount];
    DrawProgram cubic_depth[kBucketCount];
    // The same with the footprint filter (minified key views), built by the first draw that needs it.
    DrawProgram minify_plain[kBucketCount];
    DrawProgram minify_depth[kBucketCount];
    // The composite pass: its program, uniforms and the empty vertex array it draws with.
    GLuint composite = 0, composite_vao = 0;
    GLint loc_color = -1, loc_depth = -1, loc_origin = -1;

    // Builds every program (the depth-corrected ones only with `depth_planes`) and the composite
    // pass's vertex array. Empty string on success, else what failed.
    std::string build(const GlApi& gl, bool gles, bool depth_planes);
    // The bicubic programs (the depth-corrected ones only with `depth_planes`). Empty on success.
    std::string buildCubic(const GlApi& gl, bool gles, bool depth_planes);
    // The footprint programs (the depth-corrected ones only with `depth_planes`). Empty on success.
    std::string buildMinify(const GlApi& gl, bool gles, bool depth_planes);
    // The light-field programs' uniforms that stay for the renderer's life: the texture units and,
    // for depth correction, the rows texture's layout and the slot size. Changes the current
    // program (create restores it).
    void setConstantUniforms(const GlApi& gl, uint32_t rows_per_part, uint32_t slot_w, uint32_t slot_h) const;
    void release(const GlApi& gl);
};

}  // namespace ibvr::runtime
