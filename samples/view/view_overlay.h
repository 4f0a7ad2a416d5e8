// samples/view/view_overlay.h: the viewer's own GL drawing on top of the light field: the proxy as
// a wireframe, the key-view cameras as small frusta (the ones the runtime is blending highlighted),
// and the clip plane being placed (a translucent quad with its outline and the kept side's normal).
// Host-side code (it is not part of the runtime): it shows how a host draws its own content in the
// same context around ibvr_renderer_draw.
#pragma once

#include <ibvr/ibvr.h>

#include <GLES3/gl3.h>

#include <cstdint>
#include <string>
#include <vector>

namespace ibvr::view {

class Overlay {
public:
    std::string glsl_version = "#version 300 es";

    // Builds the wireframe and camera glyphs from the asset through the C API, as any host would.
    bool init(const ibvr_asset* asset, std::string* error);
    // view/projection: column-major float[16]. used_views: key views blended in the last frame.
    void draw(const float view[16], const float projection[16], bool wireframe, bool cameras,
              const std::vector<uint32_t>& used_views);
    // A clip plane A x + B y + C z + D >= 0 (kept side), drawn as a square of half-size `half`
    // centred on the point of the plane nearest to `centre`, with a normal toward the kept side.
    void drawPlane(const float view[16], const float projection[16], const double plane[4], const double centre[3],
                   double half);
    void destroy();

private:
    void begin(const float view[16], const float projection[16]);

    GLuint m_program = 0;
    GLint m_mvp_location = -1, m_alpha_location = -1;
    GLuint m_vao = 0, m_vbo = 0;
    std::vector<float> m_wire;          // xyz rgb per vertex, GL_LINES
    std::vector<float> m_camera_lines;  // per camera: 16 vertices (8 lines), xyz only
    uint32_t m_camera_count = 0;
    std::vector<float> m_scratch;
};

}  // namespace ibvr::view
