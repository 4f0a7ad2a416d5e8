// samples/view/view_overlay.cpp: proxy wireframe and key-view camera glyphs (see view_overlay.h).
#include "view_overlay.h"

#include <ibvr/formats/camera_model.h>

#include <algorithm>
#include <cmath>
#include <set>
#include <utility>

namespace ibvr::view {

namespace {

GLuint compile(GLenum type, const std::string& src, std::string* error) {
    GLuint s = glCreateShader(type);
    const char* p = src.c_str();
    glShaderSource(s, 1, &p, nullptr);
    glCompileShader(s);
    GLint ok = 0;
    glGetShaderiv(s, GL_COMPILE_STATUS, &ok);
    if (!ok) {
        char log[1024] = {};
        glGetShaderInfoLog(s, sizeof log, nullptr, log);
        *error = std::string("shader: ") + log;
        glDeleteShader(s);
        return 0;
    }
    return s;
}

void multiply(const float a[16], const float b[16], float out[16]) {
    for (int c = 0; c < 4; ++c)
        for (int r = 0; r < 4; ++r) {
            float s = 0;
            for (int k = 0; k < 4; ++k) s += a[k * 4 + r] * b[c * 4 + k];
            out[c * 4 + r] = s;
        }
}

}  // namespace

bool Overlay::init(const ibvr_asset* asset, std::string* error) {
    const bool es = glsl_version.find("es") != std::string::npos;
    std::string header = glsl_version + "\n" + (es ? "precision highp float;\n" : "");
    std::string vs = header +
                     "layout(location = 0) in vec3 a_pos;\nlayout(location = 1) in vec3 a_color;\n"
                     "uniform mat4 u_mvp;\nout vec3 v_color;\n"
                     "void main() { v_color = a_color; gl_Position = u_mvp * vec4(a_pos, 1.0); }\n";
    std::string fs = header +
                     "in vec3 v_color;\nuniform float u_alpha;\nout vec4 o_color;\n"
                     "void main() { o_color = vec4(v_color, u_alpha); }\n";
    GLuint v = compile(GL_VERTEX_SHADER, vs, error);
    if (!v) return false;
    GLuint f = compile(GL_FRAGMENT_SHADER, fs, error);
    if (!f) {
        glDeleteShader(v);
        return false;
    }
    m_program = glCreateProgram();
    glAttachShader(m_program, v);
    glAttachShader(m_program, f);
    glLinkProgram(m_program);
    glDeleteShader(v);
    glDeleteShader(f);
    GLint ok = 0;
    glGetProgramiv(m_program, GL_LINK_STATUS, &ok);
    if (!ok) {
        *error = "overlay program failed to link";
        return false;
    }
    m_mvp_location = glGetUniformLocation(m_program, "u_mvp");
    m_alpha_location = glGetUniformLocation(m_program, "u_alpha");
    glGenVertexArrays(1, &m_vao);
    glGenBuffers(1, &m_vbo);

    // Unique edges of the proxy (init runs again when a re-cut swaps the asset).
    m_wire.clear();
    m_camera_lines.clear();
    ibvr_proxy_mesh mesh{};
    ibvr_asset_get_proxy(asset, &mesh);
    std::set<std::pair<uint32_t, uint32_t>> edges;
    for (size_t t = 0; t < size_t(mesh.triangle_count) * 3; t += 3)
        for (int e = 0; e < 3; ++e) {
            uint32_t a = mesh.indices[t + e], b = mesh.indices[t + (e + 1) % 3];
            edges.insert({std::min(a, b), std::max(a, b)});
        }
    m_wire.reserve(edges.size() * 12);
    for (auto [a, b] : edges)
        for (uint32_t i : {a, b}) {
            m_wire.insert(m_wire.end(), {mesh.positions[3 * i], mesh.positions[3 * i + 1], mesh.positions[3 * i + 2]});
            m_wire.insert(m_wire.end(), {0.2f, 0.9f, 0.4f});
        }

    // Camera glyphs: a frustum whose depth is a tenth of the eye's distance to its target.
    ibvr_asset_info info{};
    ibvr_asset_get_info(asset, &info);
    m_camera_count = info.view_count;
    for (uint32_t k = 0; k < info.view_count; ++k) {
        ibvr_camera cc{};
        ibvr_asset_get_camera(asset, k, &cc);
        formats::Camera c;
        formats::copyCamera(cc, &c);
        const formats::CameraFrame fr = formats::cameraFrame(c);
        const double depth = glm::length(formats::toVec3(c.at) - fr.eye) * 0.1;
        const double scale = fr.ortho ? 0.1 : depth;  // half extents of the glyph's far rectangle
        const glm::dvec3 centre = fr.eye + fr.n * depth;
        glm::vec3 corner[4];
        const int su[4] = {-1, 1, 1, -1}, sv[4] = {-1, -1, 1, 1};
        for (int q = 0; q < 4; ++q)
            corner[q] = glm::vec3(centre + fr.u * (fr.half_w * scale * su[q]) + fr.v * (fr.half_h * scale * sv[q]));
        const glm::vec3 eye(fr.eye);
        auto line = [&](const glm::vec3& a, const glm::vec3& b) {
            m_camera_lines.insert(m_camera_lines.end(), {a.x, a.y, a.z, b.x, b.y, b.z});
        };
        for (int q = 0; q < 4; ++q) line(eye, corner[q]);
        for (int q = 0; q < 4; ++q) line(corner[q], corner[(q + 1) % 4]);
    }
    return true;
}

// The program, its matrix and the xyz-rgb vertex layout, depth-tested against the light field's scene.
void Overlay::begin(const float view[16], const float projection[16]) {
    float mvp[16];
    multiply(projection, view, mvp);
    glUseProgram(m_program);
    glUniformMatrix4fv(m_mvp_location, 1, GL_FALSE, mvp);
    glBindVertexArray(m_vao);
    glBindBuffer(GL_ARRAY_BUFFER, m_vbo);
    glEnableVertexAttribArray(0);
    glVertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, 6 * sizeof(float), nullptr);
    glEnableVertexAttribArray(1);
    glVertexAttribPointer(1, 3, GL_FLOAT, GL_FALSE, 6 * sizeof(float), reinterpret_cast<void*>(3 * sizeof(float)));
    glEnable(GL_DEPTH_TEST);
    glDepthFunc(GL_LEQUAL);
}

void Overlay::draw(const float view[16], const float projection[16], bool wireframe, bool cameras,
                   const std::vector<uint32_t>& used_views) {
    if (!m_program || (!wireframe && !cameras)) return;
    m_scratch.clear();
    if (wireframe) m_scratch = m_wire;
    if (cameras) {
        std::vector<bool> used(m_camera_count, false);
        for (uint32_t i : used_views)
            if (i < m_camera_count) used[i] = true;
        for (uint32_t c = 0; c < m_camera_count; ++c) {
            const float* p = &m_camera_lines[size_t(c) * 16 * 3];
            float r = used[c] ? 1.0f : 0.45f, g = used[c] ? 0.85f : 0.45f, b = used[c] ? 0.1f : 0.5f;
            for (int k = 0; k < 16; ++k)
                m_scratch.insert(m_scratch.end(), {p[3 * k], p[3 * k + 1], p[3 * k + 2], r, g, b});
        }
    }
    if (m_scratch.empty()) return;
    begin(view, projection);
    glUniform1f(m_alpha_location, 1.0f);
    glBufferData(GL_ARRAY_BUFFER, GLsizeiptr(m_scratch.size() * sizeof(float)), m_scratch.data(), GL_STREAM_DRAW);
    glDisable(GL_BLEND);
    glDrawArrays(GL_LINES, 0, GLsizei(m_scratch.size() / 6));
    glBindVertexArray(0);
    glUseProgram(0);
}

void Overlay::drawPlane(const float view[16], const float projection[16], const double plane[4], const double centre[3],
                        double half) {
    if (!m_program) return;
    double n[3] = {plane[0], plane[1], plane[2]};
    const double len = std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
    if (!(len > 0)) return;
    for (double& x : n) x /= len;
    const double dist = (n[0] * centre[0] + n[1] * centre[1] + n[2] * centre[2]) + plane[3] / len;
    double p0[3], u[3], w[3];
    for (int i = 0; i < 3; ++i) p0[i] = centre[i] - dist * n[i];
    // Any vector not parallel to n gives the square's in-plane axes.
    const double a[3] = {std::fabs(n[0]) < 0.9 ? 1.0 : 0.0, std::fabs(n[0]) < 0.9 ? 0.0 : 1.0, 0.0};
    u[0] = n[1] * a[2] - n[2] * a[1], u[1] = n[2] * a[0] - n[0] * a[2], u[2] = n[0] * a[1] - n[1] * a[0];
    const double ul = std::sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2]);
    for (double& x : u) x /= ul;
    w[0] = n[1] * u[2] - n[2] * u[1], w[1] = n[2] * u[0] - n[0] * u[2], w[2] = n[0] * u[1] - n[1] * u[0];
    float corner[4][3];
    const int su[4] = {-1, 1, 1, -1}, sv[4] = {-1, -1, 1, 1};
    for (int k = 0; k < 4; ++k)
        for (int i = 0; i < 3; ++i) corner[k][i] = float(p0[i] + half * (su[k] * u[i] + sv[k] * w[i]));
    const float fill[3] = {1.0f, 0.55f, 0.1f};
    std::vector<float> tri, lines;
    for (int k : {0, 1, 2, 0, 2, 3})
        tri.insert(tri.end(), {corner[k][0], corner[k][1], corner[k][2], fill[0], fill[1], fill[2]});
    for (int k = 0; k < 4; ++k) {
        const int j = (k + 1) % 4;
        lines.insert(lines.end(), {corner[k][0], corner[k][1], corner[k][2], 1.0f, 0.8f, 0.3f});
        lines.insert(lines.end(), {corner[j][0], corner[j][1], corner[j][2], 1.0f, 0.8f, 0.3f});
    }
    // The normal points to the side that is kept.
    lines.insert(lines.end(), {float(p0[0]), float(p0[1]), float(p0[2]), 1.0f, 1.0f, 1.0f});
    lines.insert(lines.end(), {float(p0[0] + 0.3 * half * n[0]), float(p0[1] + 0.3 * half * n[1]),
                               float(p0[2] + 0.3 * half * n[2]), 1.0f, 1.0f, 1.0f});
    begin(view, projection);
    // Translucent fill over the light field, not hiding what lies behind it, then an opaque outline.
    glEnable(GL_BLEND);
    glBlendFunc(GL_SRC_ALPHA, GL_ONE_MINUS_SRC_ALPHA);
    glDepthMask(GL_FALSE);
    glUniform1f(m_alpha_location, 0.25f);
    glBufferData(GL_ARRAY_BUFFER, GLsizeiptr(tri.size() * sizeof(float)), tri.data(), GL_STREAM_DRAW);
    glDrawArrays(GL_TRIANGLES, 0, 6);
    glDepthMask(GL_TRUE);
    glDisable(GL_BLEND);
    glUniform1f(m_alpha_location, 1.0f);
    glBufferData(GL_ARRAY_BUFFER, GLsizeiptr(lines.size() * sizeof(float)), lines.data(), GL_STREAM_DRAW);
    glDrawArrays(GL_LINES, 0, GLsizei(lines.size() / 6));
    glBindVertexArray(0);
    glUseProgram(0);
}

void Overlay::destroy() {
    if (m_vbo) glDeleteBuffers(1, &m_vbo);
    if (m_vao) glDeleteVertexArrays(1, &m_vao);
    if (m_program) glDeleteProgram(m_program);
    m_vbo = m_vao = m_program = 0;
}

}  // namespace ibvr::view
