// bench/raycast_gl.h: the reference direct volume renderer for the runtime benchmarks: a GL ES 3.0
// fragment-shader ray caster marching a 3D texture (R8, trilinear) through a transfer-function
// texture (RGBA, 256 entries), emission-absorption, front to back with opacity correction for the
// step and early termination at alpha 0.99 (as GPU ray casters such as VTK's do). One full-screen
// triangle per frame; each fragment intersects its ray (from the same camera matrices the runtime
// uses) with the volume box. It exists to time ray casting on the same GL device as the light
// field, not as a product renderer.
#pragma once

#include <GLES3/gl3.h>

#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

namespace ibvr::bench {

class GlRayCaster {
public:
    GlRayCaster() = default;
    GlRayCaster(const GlRayCaster&) = delete;
    GlRayCaster& operator=(const GlRayCaster&) = delete;
    ~GlRayCaster() {
        if (m_program) glDeleteProgram(m_program);
        if (m_volume) glDeleteTextures(1, &m_volume);
        if (m_tf) glDeleteTextures(1, &m_tf);
        if (m_vao) glDeleteVertexArrays(1, &m_vao);
    }

    // `voxels`: n^3 bytes, x fastest, over the box [-1, 1]^3 (node-centred). `tf`: 256 RGBA8
    // entries, straight colour and the opacity of one sample at the reference step `tf_step`.
    bool init(uint32_t n, const std::vector<uint8_t>& voxels, const std::vector<uint8_t>& tf, float tf_step,
              std::string* error) {
        static const char* vs = R"(#version 300 es
uniform mat4 u_inv_vp;
out vec4 v_ndc;
void main() {
    vec2 p = vec2(float((gl_VertexID & 1) * 4 - 1), float((gl_VertexID & 2) * 2 - 1));
    v_ndc = vec4(p, 0.0, 1.0);
    gl_Position = vec4(p, 0.0, 1.0);
})";
        static const char* fs = R"(#version 300 es
precision highp float;
precision highp sampler3D;
uniform mat4 u_inv_vp;
uniform sampler3D u_volume;
uniform sampler2D u_tf;
uniform float u_step;      // world units
uniform float u_ref_step;  // the TF's reference step
uniform float u_n;         // voxels per axis
in vec4 v_ndc;
out vec4 o_color;
void main() {
    vec4 a = u_inv_vp * vec4(v_ndc.xy, -1.0, 1.0);
    vec4 b = u_inv_vp * vec4(v_ndc.xy, 1.0, 1.0);
    vec3 ro = a.xyz / a.w, rd = normalize(b.xyz / b.w - ro);
    vec3 inv = 1.0 / rd;
    vec3 t0 = (vec3(-1.0) - ro) * inv, t1 = (vec3(1.0) - ro) * inv;
    vec3 tmin = min(t0, t1), tmax = max(t0, t1);
    float tn = max(max(tmin.x, tmin.y), max(tmin.z, 0.0)), tf = min(min(tmax.x, tmax.y), tmax.z);
    vec4 acc = vec4(0.0);
    // Node-centred samples: world -1 is the centre of texel 0, +1 that of texel n-1.
    float scale = (u_n - 1.0) / u_n * 0.5, bias = 0.5;
    float exponent = u_step / u_ref_step;
    for (float t = tn; t <= tf && acc.a < 0.99; t += u_step) {
        vec3 p = ro + t * rd;
        float v = texture(u_volume, p * scale + bias).r;
        vec4 c = texture(u_tf, vec2(v * (255.0 / 256.0) + 0.5 / 256.0, 0.5));
        float alpha = 1.0 - pow(1.0 - c.a, exponent);
        acc += (1.0 - acc.a) * vec4(c.rgb * alpha, alpha);
    }
    o_color = acc;
})";
        m_program = link(vs, fs, error);
        if (!m_program) return false;
        m_n = n;
        m_ref_step = tf_step;
        glGenVertexArrays(1, &m_vao);
        glGenTextures(1, &m_volume);
        glBindTexture(GL_TEXTURE_3D, m_volume);
        glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
        glTexImage3D(GL_TEXTURE_3D, 0, GL_R8, GLsizei(n), GLsizei(n), GLsizei(n), 0, GL_RED, GL_UNSIGNED_BYTE,
                     voxels.data());
        for (GLenum p : {GL_TEXTURE_MIN_FILTER, GL_TEXTURE_MAG_FILTER}) glTexParameteri(GL_TEXTURE_3D, p, GL_LINEAR);
        for (GLenum p : {GL_TEXTURE_WRAP_S, GL_TEXTURE_WRAP_T, GL_TEXTURE_WRAP_R})
            glTexParameteri(GL_TEXTURE_3D, p, GL_CLAMP_TO_EDGE);
        glTexParameteri(GL_TEXTURE_3D, GL_TEXTURE_MAX_LEVEL, 0);
        glGenTextures(1, &m_tf);
        glBindTexture(GL_TEXTURE_2D, m_tf);
        glTexImage2D(GL_TEXTURE_2D, 0, GL_RGBA8, 256, 1, 0, GL_RGBA, GL_UNSIGNED_BYTE, tf.data());
        for (GLenum p : {GL_TEXTURE_MIN_FILTER, GL_TEXTURE_MAG_FILTER}) glTexParameteri(GL_TEXTURE_2D, p, GL_LINEAR);
        for (GLenum p : {GL_TEXTURE_WRAP_S, GL_TEXTURE_WRAP_T}) glTexParameteri(GL_TEXTURE_2D, p, GL_CLAMP_TO_EDGE);
        glPixelStorei(GL_UNPACK_ALIGNMENT, 4);
        if (glGetError() != GL_NO_ERROR) {
            *error = "GL error while uploading the volume";
            return false;
        }
        return true;
    }

    // Draws into the bound framebuffer; view and projection column-major. Step: half a voxel.
    void draw(const float view[16], const float projection[16]) const {
        float vp[16], inv[16];
        for (int c = 0; c < 4; ++c)
            for (int r = 0; r < 4; ++r) {
                double s = 0;
                for (int k = 0; k < 4; ++k) s += double(projection[k * 4 + r]) * view[c * 4 + k];
                vp[c * 4 + r] = float(s);
            }
        invert(vp, inv);
        glUseProgram(m_program);
        glUniformMatrix4fv(glGetUniformLocation(m_program, "u_inv_vp"), 1, GL_FALSE, inv);
        glUniform1f(glGetUniformLocation(m_program, "u_step"), 0.5f * 2.0f / float(m_n - 1));
        glUniform1f(glGetUniformLocation(m_program, "u_ref_step"), m_ref_step);
        glUniform1f(glGetUniformLocation(m_program, "u_n"), float(m_n));
        glUniform1i(glGetUniformLocation(m_program, "u_volume"), 0);
        glUniform1i(glGetUniformLocation(m_program, "u_tf"), 1);
        glActiveTexture(GL_TEXTURE0);
        glBindTexture(GL_TEXTURE_3D, m_volume);
        glActiveTexture(GL_TEXTURE1);
        glBindTexture(GL_TEXTURE_2D, m_tf);
        glActiveTexture(GL_TEXTURE0);
        glDisable(GL_DEPTH_TEST);
        glDisable(GL_BLEND);
        glBindVertexArray(m_vao);
        glDrawArrays(GL_TRIANGLES, 0, 3);
        glBindVertexArray(0);
        glUseProgram(0);
    }

private:
    static GLuint link(const char* vs, const char* fs, std::string* error) {
        GLuint p = glCreateProgram();
        for (auto [type, src] : {std::pair{GL_VERTEX_SHADER, vs}, std::pair{GL_FRAGMENT_SHADER, fs}}) {
            GLuint s = glCreateShader(type);
            glShaderSource(s, 1, &src, nullptr);
            glCompileShader(s);
            GLint ok = 0;
            glGetShaderiv(s, GL_COMPILE_STATUS, &ok);
            if (!ok) {
                char log[2048] = {0};
                glGetShaderInfoLog(s, sizeof(log) - 1, nullptr, log);
                *error = log;
                glDeleteShader(s);
                glDeleteProgram(p);
                return 0;
            }
            glAttachShader(p, s);
            glDeleteShader(s);
        }
        glLinkProgram(p);
        GLint ok = 0;
        glGetProgramiv(p, GL_LINK_STATUS, &ok);
        if (!ok) {
            *error = "ray caster link failed";
            glDeleteProgram(p);
            return 0;
        }
        return p;
    }
    static void invert(const float m[16], float out[16]) {
        // Gauss-Jordan with partial pivoting in double.
        double a[4][8];
        for (int r = 0; r < 4; ++r)
            for (int c = 0; c < 4; ++c) {
                a[r][c] = m[c * 4 + r];
                a[r][c + 4] = r == c ? 1 : 0;
            }
        for (int c = 0; c < 4; ++c) {
            int piv = c;
            for (int r = c + 1; r < 4; ++r)
                if (std::fabs(a[r][c]) > std::fabs(a[piv][c])) piv = r;
            for (int k = 0; k < 8; ++k) std::swap(a[c][k], a[piv][k]);
            const double d = a[c][c];
            for (int k = 0; k < 8; ++k) a[c][k] /= d;
            for (int r = 0; r < 4; ++r)
                if (r != c) {
                    const double f = a[r][c];
                    for (int k = 0; k < 8; ++k) a[r][k] -= f * a[c][k];
                }
        }
        for (int r = 0; r < 4; ++r)
            for (int c = 0; c < 4; ++c) out[c * 4 + r] = float(a[r][c + 4]);
    }

    GLuint m_program = 0, m_volume = 0, m_tf = 0, m_vao = 0;
    uint32_t m_n = 0;
    float m_ref_step = 1;
};

}  // namespace ibvr::bench
