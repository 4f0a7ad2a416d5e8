// runtime/src/gl_state.h: the host's GL state that create and draw change, saved before and restored
// after, so that the renderer leaves the host's context as it found it.
#pragma once

#include "gl_api.h"

namespace ibvr::runtime {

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

// The pixel-unpack parameters uploads depend on (SavedGlState::unpack, in this order).
inline constexpr GLenum kUnpackParams[6] = {GL_UNPACK_ALIGNMENT,   GL_UNPACK_ROW_LENGTH, GL_UNPACK_IMAGE_HEIGHT,
                                            GL_UNPACK_SKIP_PIXELS, GL_UNPACK_SKIP_ROWS,  GL_UNPACK_SKIP_IMAGES};

// Bindings (program, vertex array, buffers, textures and samplers of units 0-2, active unit) and the
// unpack parameters: what create changes.
void saveBindings(const GlApi& gl, SavedGlState* s);
void restoreBindings(const GlApi& gl, const SavedGlState& s);

// The bindings and everything else a draw changes: capabilities, blending, depth, viewport,
// framebuffers, masks and clear values.
void saveDrawState(const GlApi& gl, SavedGlState* s);
// What drawing into the offscreen target changes (framebuffers, scissor, stencil, colour mask, clear
// values); undone before compositing and at the end.
void restoreTargetState(const GlApi& gl, const SavedGlState& s);
// Everything saveDrawState saved; the viewport only when `viewport_changed`.
void restoreDrawState(const GlApi& gl, const SavedGlState& s, bool viewport_changed);

// Saves the draw state on construction and restores it however the scope is left (an exception
// from an allocation included).
class StateGuard {
public:
    explicit StateGuard(const GlApi& gl) : m_gl(gl) { saveDrawState(gl, &saved); }
    ~StateGuard() { restoreDrawState(m_gl, saved, viewport_changed); }
    StateGuard(const StateGuard&) = delete;
    StateGuard& operator=(const StateGuard&) = delete;

    SavedGlState saved;
    bool viewport_changed = false;  // set once the draw sets the viewport

private:
    const GlApi& m_gl;
};

}  // namespace ibvr::runtime
