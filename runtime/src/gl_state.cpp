// runtime/src/gl_state.cpp: see gl_state.h.
#include "gl_state.h"

namespace ibvr::runtime {
namespace {

void setEnabled(const GlApi& gl, GLenum cap, GLboolean on) {
    if (on)
        gl.glEnable(cap);
    else
        gl.glDisable(cap);
}

}  // namespace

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
    gl.glBlendFuncSeparate(GLenum(s.blend_src_rgb), GLenum(s.blend_dst_rgb), GLenum(s.blend_src_a),
                           GLenum(s.blend_dst_a));
    gl.glBlendEquationSeparate(GLenum(s.blend_eq_rgb), GLenum(s.blend_eq_a));
    gl.glDepthFunc(GLenum(s.depth_func));
    gl.glDepthMask(s.depth_mask);
    if (viewport_changed) gl.glViewport(s.viewport[0], s.viewport[1], s.viewport[2], s.viewport[3]);
    restoreBindings(gl, s);
}

}  // namespace ibvr::runtime
